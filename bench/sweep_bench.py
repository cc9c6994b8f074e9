"""Benchmarks of `flexjoint sweep` (issue 12), side by side in one process:

1. per-run overhead of the sweep over the raw batch call: the same runs, one thread, as
   (a) fj_sim_create + fj_sim_run into preallocated buffers + fj_sim_destroy from C structs built
   beforehand (the raw floor), (b) the sweep's run_one with a cheap metric (max |e| after 2.5 s):
   spec expansion, configuration, handle, batch call, metric, row; (c) run_one with the issue's
   three metrics (the cost of the metrics themselves, u_hf_rms is a zero-phase filter);
   alternated in rounds, median per run;
2. GIL: raw batch calls in 1 and 2 threads (throughput ratio) and the sweep with 1 and 2 workers;
3. the 10,000-run Monte Carlo of the 20 s ADSC scenario (recommended configuration, +-30 % random
   plants, random noise seeds, the issue's metrics) with 2 workers, metrics only;
4. Dask LocalCluster (2 processes) 1,000 runs against the threaded sweep of the same runs: the same
   table (bit for bit, wall_time aside) and the overhead per run.

    PYTHONPATH=python FLEXJOINT_LIBRARY=... python bench/sweep_bench.py [--quick] [--json bench/results/sweep.json]
      [--markdown bench/sweep.md]

Prints the load average before and after: the machine is shared, read the ratios of the same run.
"""
from __future__ import annotations

import argparse
import ctypes
import json
import math
import os
import statistics
import sys
import threading
import time
from pathlib import Path

import flexjoint
from flexjoint import _lib
from flexjoint.sweep import parse_spec
from flexjoint.sweep.runner import _Buffers, run_one

MC_SPEC = {
    "base": "recommended",
    "random": {"n": 10000, "seed": 1, "plant.I": {"uniform": [0.7, 1.3]}, "plant.J": {"uniform": [0.7, 1.3]},
               "plant.K": {"uniform": [28.0, 52.0]}, "plant.Mgl": {"uniform": [3.5, 6.5]},
               "plant.noise_seed": {"integers": [1, 1000000]}},
    "metrics": {"max_abs_error": {"after": 2.5}, "rms_error": {"from": 10.0, "to": 20.0},
                "u_hf_rms": {"from": 10.0, "to": 19.5}},
}


def with_n(spec: dict, n: int, metrics: dict | None = None) -> dict:
    s = json.loads(json.dumps(spec))
    s["random"]["n"] = n
    if metrics is not None:
        s["metrics"] = metrics
    return s


CHEAP = {"max_abs_error": {"after": 2.5}}


def raw_runs(structs, n, buf):
    for c in structs:
        h = _lib.SimHandle()
        err = ctypes.create_string_buffer(512)
        st = _lib.fj_sim_create(c.buffer, _lib.CONFIG_SIZE, ctypes.byref(h), err, len(err))
        assert st == 0, err.value
        nv = ctypes.c_size_t()
        _lib.fj_sim_run(h, n, ctypes.byref(buf.struct), ctypes.sizeof(buf.struct), ctypes.byref(nv))
        _lib.fj_sim_destroy(h)


def load() -> list[float]:
    return [round(v, 2) for v in os.getloadavg()]


def cpu_model() -> str:
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return "unknown"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="small sizes (a smoke run, not a measurement)")
    ap.add_argument("--json", default=None, help="write the figures as JSON")
    ap.add_argument("--markdown", default=None, help="write the Markdown section")
    ap.add_argument("--rounds", type=int, default=None)
    ap.add_argument("--scale-runs", type=int, default=None, help="runs of the scaling measurement [600]")
    ap.add_argument("--per-round", type=int, default=None, help="runs per round of the overhead measurement [100]")
    args = ap.parse_args(argv)
    q = args.quick
    rounds = args.rounds or (2 if q else 7)
    per_round = args.per_round or (20 if q else 100)
    n_mc = 400 if q else 10000
    n_dask = 100 if q else 1000
    R: dict = {"date": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), "cpu": cpu_model(),
               "cores": len(os.sched_getaffinity(0)), "load_start": load(), "quick": q,
               "library": _lib.version(), "python": sys.version.split()[0]}
    log = lambda *a: print(*a, file=sys.stderr, flush=True)  # noqa: E731
    log(f"load average at start: {R['load_start']}")

    # -- 1. overhead over the raw batch call (one thread) -------------------------------------------------
    cheap = parse_spec(with_n(MC_SPEC, per_round * rounds, CHEAP))
    full = parse_spec(with_n(MC_SPEC, per_round * rounds))
    cfgs = [cheap.config(r) for r in range(cheap.n_runs)]
    structs = [c.to_c() for c in cfgs]
    n = cfgs[0].n_samples
    buf = _Buffers(("t", "x", "u", "y_ref"), n)
    raw_runs(structs[:5], n, buf)
    for r in range(5):
        run_one(cheap, r), run_one(full, r)
    times = {"raw": [], "sweep_cheap": [], "sweep_issue_metrics": []}
    for k in range(rounds):
        idx = range(k * per_round, (k + 1) * per_round)
        for name in (("raw", "sweep_cheap", "sweep_issue_metrics") if k % 2 == 0 else
                     ("sweep_issue_metrics", "sweep_cheap", "raw")):
            t0 = time.perf_counter()
            if name == "raw":
                raw_runs([structs[i] for i in idx], n, buf)
            else:
                sp = cheap if name == "sweep_cheap" else full
                for i in idx:
                    run_one(sp, i)
            times[name].append((time.perf_counter() - t0) / per_round)
    med = {k: statistics.median(v) for k, v in times.items()}
    R["per_run_ms"] = {k: v * 1e3 for k, v in med.items()}
    R["per_run_rounds_ms"] = {k: [x * 1e3 for x in v] for k, v in times.items()}
    R["overhead_cheap"] = med["sweep_cheap"] / med["raw"] - 1
    R["overhead_issue_metrics"] = med["sweep_issue_metrics"] / med["raw"] - 1
    log(f"per run: raw {med['raw'] * 1e3:.3f} ms, sweep (cheap metric) {med['sweep_cheap'] * 1e3:.3f} ms "
        f"(+{100 * R['overhead_cheap']:.1f} %), with the issue's metrics {med['sweep_issue_metrics'] * 1e3:.3f} ms")

    # -- 2. scaling: raw calls in threads, the sweep with 1 and 2 workers -----------------------------------
    def raw_threads(k, structs_all):
        parts = [structs_all[i::k] for i in range(k)]
        bufs = [_Buffers(("t", "x", "u", "y_ref"), n) for _ in range(k)]
        th = [threading.Thread(target=raw_runs, args=(parts[i], n, bufs[i])) for i in range(k)]
        t0 = time.perf_counter()
        [t.start() for t in th]
        [t.join() for t in th]
        return time.perf_counter() - t0

    n_scale = args.scale_runs or (100 if q else 600)
    sc_structs = structs[:n_scale] if len(structs) >= n_scale else (structs * (n_scale // len(structs) + 1))[:n_scale]
    scale_spec = with_n(MC_SPEC, n_scale)
    sc = {"raw_1": [], "raw_2": [], "sweep_1": [], "sweep_2": []}
    for k in range(3 if not q else 1):
        order = ["raw_1", "raw_2", "sweep_1", "sweep_2"] if k % 2 == 0 else ["sweep_2", "sweep_1", "raw_2", "raw_1"]
        for name in order:
            if name.startswith("raw"):
                sc[name].append(raw_threads(int(name[-1]), sc_structs))
            else:
                res = flexjoint.sweep(scale_spec, workers=int(name[-1]), quiet=True)
                sc[name].append(res.seconds)
    scm = {k: statistics.median(v) for k, v in sc.items()}
    R["scaling"] = {"runs": n_scale, "seconds": scm, "raw_speedup_2_vs_1": scm["raw_1"] / scm["raw_2"],
                    "sweep_speedup_2_vs_1": scm["sweep_1"] / scm["sweep_2"],
                    "sweep_runs_per_s": {k: n_scale / scm[k] for k in ("sweep_1", "sweep_2")}}
    log(f"scaling ({n_scale} runs): raw 2 threads {R['scaling']['raw_speedup_2_vs_1']:.2f}x of 1, sweep 2 workers "
        f"{R['scaling']['sweep_speedup_2_vs_1']:.2f}x of 1")

    # -- 3. 10,000-run Monte Carlo, 2 workers, metrics only ---------------------------------------------------------
    cpu0 = time.process_time()
    mc = flexjoint.sweep(with_n(MC_SPEC, n_mc), workers=2, quiet=True)
    R["monte_carlo"] = {"runs": n_mc, "seconds": mc.seconds, "cpu_seconds": time.process_time() - cpu0,
                        "status": mc.status_counts(), "runs_per_s": n_mc / mc.seconds, "load_after": load()}
    log(f"Monte Carlo {n_mc} runs, 2 workers: {mc.seconds:.1f} s ({n_mc / mc.seconds:.0f} runs/s), "
        f"{mc.status_counts()}")

    # -- 4. Dask LocalCluster against threads, same runs --------------------------------------------------------------
    try:
        import distributed  # noqa: F401
        dspec = with_n(MC_SPEC, n_dask)
        th = flexjoint.sweep(dspec, workers=2, quiet=True)
        dk = flexjoint.sweep(dspec, workers=2, scheduler="dask-local", quiet=True)
        names = [c for c in th.table.column_names if c != "wall_time"]
        same = all(th.table.column(c).to_pylist() == dk.table.column(c).to_pylist() or
                   all((a == b) or (isinstance(a, float) and math.isnan(a) and math.isnan(b))
                       for a, b in zip(th.table.column(c).to_pylist(), dk.table.column(c).to_pylist()))
                   for c in names)
        startup = dk.info.get("startup_seconds", 0.0)
        R["dask"] = {"runs": n_dask, "threads_seconds": th.seconds, "dask_seconds": dk.seconds,
                     "dask_startup_seconds": startup, "same_table": same, "batch_size": dk.info["batch_size"],
                     "tasks": dk.info["tasks"],
                     "overhead_per_run_ms": (dk.seconds - th.seconds) / n_dask * 1e3,
                     "overhead_per_run_ms_after_startup": (dk.seconds - startup - th.seconds) / n_dask * 1e3}
        log(f"dask-local {n_dask} runs: {dk.seconds:.2f} s (startup {startup:.2f} s) vs threads {th.seconds:.2f} s, "
            f"same table: {same}")
    except ImportError:
        R["dask"] = None
    # -- 5. flexjoint.simulate against the raw batch call (every signal, as simulate logs them) ---------------
    from flexjoint.api import RUN_FIELDS
    scfg = flexjoint.Config({"controller": {"kind": "adsc", "filter_time_constants": [0.005] * 3}})
    sdict = {"controller": {"kind": "adsc", "filter_time_constants": [0.005] * 3}}
    sst = scfg.to_c()
    sbuf = _Buffers(RUN_FIELDS, scfg.n_samples)
    fns = {"raw": lambda: raw_runs([sst], scfg.n_samples, sbuf), "simulate_config": lambda: flexjoint.simulate(scfg),
           "simulate_dict": lambda: flexjoint.simulate(sdict)}
    for f in fns.values():
        f()
    st = {k: [] for k in fns}
    for k in range(10 if q else 40):
        for name in (list(fns) if k % 2 == 0 else list(fns)[::-1]):
            t0, c0 = time.perf_counter(), time.thread_time()
            for _ in range(5):
                fns[name]()
            st[name].append(((time.perf_counter() - t0) / 5, (time.thread_time() - c0) / 5))
    sm = {k: (statistics.median(x[0] for x in v), statistics.median(x[1] for x in v)) for k, v in st.items()}
    R["simulate"] = {"scenario": "paper ADSC, tau = 5 ms, 20 s, all 10 signals",
                     "ms": {k: {"wall": v[0] * 1e3, "cpu": v[1] * 1e3} for k, v in sm.items()},
                     "ratio_config": {"wall": sm["simulate_config"][0] / sm["raw"][0],
                                      "cpu": sm["simulate_config"][1] / sm["raw"][1]},
                     "ratio_dict": {"wall": sm["simulate_dict"][0] / sm["raw"][0],
                                    "cpu": sm["simulate_dict"][1] / sm["raw"][1]}}
    log(f"simulate(Config) / raw: wall {R['simulate']['ratio_config']['wall']:.3f}, cpu "
        f"{R['simulate']['ratio_config']['cpu']:.3f}; simulate(dict) / raw: cpu {R['simulate']['ratio_dict']['cpu']:.3f}")
    R["load_end"] = load()
    log(f"load average at the end: {R['load_end']}")
    if args.json:
        Path(args.json).write_text(json.dumps(R, indent=2))
    md = render(R)
    if args.markdown:
        Path(args.markdown).write_text(md)
    print(md)
    return 0


def render(R: dict) -> str:
    p, s, mc, d = R["per_run_ms"], R["scaling"], R["monte_carlo"], R["dask"]
    L = ["## Sweeps (`flexjoint sweep`, issue 12)", "",
         f"`python bench/sweep_bench.py` ({R['date']}{', QUICK: not a measurement' if R['quick'] else ''}); "
         f"{R['cpu']}, {R['cores']} cores, shared with other jobs: load average (1, 5, 15 min) "
         f"{', '.join(map(str, R['load_start']))} at the start, {', '.join(map(str, R['load_end']))} at the end "
         "(a load above 2 on these 2 cores means other processes took part of the time). Scenario: the "
         "recommended configuration (ADSC, 20 s, dt = 1 ms, 20001 samples), random plants in the +-30 % box and "
         "random noise seeds; metrics = the issue's max |e| after 2.5 s, RMS e over 10..20 s, u HF RMS "
         "(zero-phase filter) over 10..19.5 s.", "",
         "| measurement | figure | target |", "|---|---:|---|",
         f"| raw batch call per run (fj_sim_create + fj_sim_run into preallocated buffers + destroy), 1 thread "
         f"| {p['raw']:.3f} ms | |",
         f"| sweep per run, cheap metric (max abs e), 1 thread | {p['sweep_cheap']:.3f} ms "
         f"(**{100 * R['overhead_cheap']:+.1f} %** over raw) | <= 10 % |",
         f"| sweep per run, the issue's three metrics, 1 thread | {p['sweep_issue_metrics']:.3f} ms "
         f"({100 * R['overhead_issue_metrics']:+.1f} %: the metrics' own cost, mostly the zero-phase filter) | |",
         f"| raw batch calls, 2 threads vs 1 ({s['runs']} runs) | **{s['raw_speedup_2_vs_1']:.2f}x** "
         "(ctypes releases the GIL for the call) | |",
         f"| sweep throughput, 2 workers vs 1 ({s['runs']} runs, issue metrics) | **{s['sweep_speedup_2_vs_1']:.2f}x** "
         f"({s['sweep_runs_per_s']['sweep_1']:.0f} vs {s['sweep_runs_per_s']['sweep_2']:.0f} runs/s) | >= 1.8x |",
         f"| Monte Carlo, {mc['runs']:,} runs, 2 workers, metrics only | **{mc['seconds']:.1f} s** "
         f"({mc['runs_per_s']:.0f} runs/s; {', '.join(f'{v} {k}' for k, v in mc['status'].items())}) | < 30 s |",
         f"| the same Monte Carlo, CPU time of the process (both threads) | {mc['cpu_seconds']:.1f} s "
         f"({mc['cpu_seconds'] / mc['runs'] * 1e3:.2f} ms per run): >= {mc['cpu_seconds'] / 2:.1f} s of wall time on "
         "two otherwise idle cores | |"]
    if d:
        L.append(f"| Dask LocalCluster (2 processes) {d['runs']:,} runs vs threads (2) | {d['dask_seconds']:.2f} s vs "
                 f"{d['threads_seconds']:.2f} s; same table: **{'yes' if d['same_table'] else 'NO'}**; overhead "
                 f"{d['overhead_per_run_ms']:.2f} ms/run of which cluster start {d['dask_startup_seconds']:.2f} s "
                 f"({d['overhead_per_run_ms_after_startup']:+.2f} ms/run after it; {d['tasks']} tasks of "
                 f"{d['batch_size']} runs) | report |")
    if R.get("simulate"):
        sm = R["simulate"]
        L.append(f"| `flexjoint.simulate(Config)` vs the raw batch call (create + fj_sim_run, all 10 signals into "
                 f"preallocated buffers + destroy; {sm['scenario']}) | **{sm['ratio_config']['wall']:.3f}x** wall, "
                 f"{sm['ratio_config']['cpu']:.3f}x CPU ({sm['ms']['simulate_config']['wall']:.2f} vs "
                 f"{sm['ms']['raw']['wall']:.2f} ms) | <= 1.1x |")
        L.append(f"| `flexjoint.simulate(dict)` (the mapping resolved per call) vs the raw batch call | "
                 f"{sm['ratio_dict']['wall']:.3f}x wall, {sm['ratio_dict']['cpu']:.3f}x CPU | |")
    L += ["", "Overhead rounds (ms per run, alternating order): " +
          "; ".join(f"{k} " + ", ".join(f"{x:.2f}" for x in v) for k, v in R["per_run_rounds_ms"].items()), ""]
    return "\n".join(L) + "\n"


if __name__ == "__main__":
    if sys.argv[1:2] == ["--render"]:   # re-render the Markdown from a JSON: --render results.json out.md
        Path(sys.argv[3]).write_text(render(json.loads(Path(sys.argv[2]).read_text())))
        sys.exit(0)
    sys.exit(main())

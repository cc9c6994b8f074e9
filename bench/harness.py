"""``flexjoint bench`` (also ``python -m flexjoint bench``): how fast is the core,
and how far ahead of what a user would script instead.

The benchmarks' Python harness, a developer tool of the source checkout (not in the
installed package): ``python bench/harness.py [options]`` from the repository root, or
``flexjoint bench [options]`` / ``python -m flexjoint bench`` run inside the checkout
(the command finds this file). It imports ``flexjoint`` (installed, or PYTHONPATH=python
with FLEXJOINT_LIBRARY) and the NumPy mirror and reference of python/tests/verification.

One scenario throughout: the paper's plant and gains, y_d = sin t, dt = 1 ms,
ADSC with tau2..tau4 = 5 ms and eta = 0 (README, "ADSC, tau = 0.005"; the
printed tau = 0.2 s diverges near t = 0.7 s), 20 s, i.e. 20001 samples.

Python peers, timed side by side in one process, round-robin (each round runs
every peer once, the fast ones several times), medians over the rounds:

- ``flexjoint.simulate``: one batch ctypes call, every signal logged;
- ``Simulation.step_u`` loop: the same loop driven from Python, one ctypes
  call per sample (the per-call cost);
- ``verification.sampled.simulate_sampled``: the pure-NumPy implementation of
  the same sampled loop (the one the tests compare against);
- python-control: the same sampled closed loop as one discrete-time
  ``control.nlsys`` (dt = 1 ms) whose update advances the whole loop one
  sample, run with ``control.input_output_response``; its q1 trajectory is
  checked against ``flexjoint.simulate`` (~1e-9);
- SciPy ``solve_ivp`` on the continuous closed loop
  (``verification.reference.simulate_adsc``, rtol = 1e-8), which differs from
  the sampled loop by its O(dt) sampling error (~2e-3 rad).

If the C++ benchmark programs are found (``--cpp-build DIR``, the build
directory of ``$FLEXJOINT_LIBRARY``, or ``build*/`` of the checkout) they run
too (``fj_bench_micro``: Google Benchmark; ``fj_bench_jitter``: 10^6
individually timed samples, allocation count) and their JSON is merged.

Writes ``<out-dir>/<name>.json`` (compiler, flags, CPU model, date, versions,
every number) and regenerates the Markdown report (``bench/RESULTS.md`` for
the checkout's ``bench/results``, else ``<out-dir>/RESULTS.md``), which
includes the hand-written ``bench/findings.md``. Benchmarks are not tests:
nothing here asserts a time; ``--quick`` (2 s runs, 2 rounds, short C++ runs)
is for the smoke test.
"""
from __future__ import annotations

import argparse
import datetime as _dt
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT / "python" / "tests") not in sys.path:  # the verification package beside the tests
    sys.path.append(str(ROOT / "python" / "tests"))

SCENARIO = {
    "controller": {"kind": "adsc", "filter_time_constants": [0.005, 0.005, 0.005], "leakage": 0.0},
    "simulation": {"duration": 20.0, "dt": 0.001},
}
QUICK_DURATION = 2.0
CONTROL_MATCH_TOL = 1e-9  # relative to 1 + max|q1|, as the NumPy mirror test

PEERS = ("simulate", "step_u", "numpy", "control", "scipy")
PEER_LABELS = {
    "simulate": "`flexjoint.simulate` (one batch ctypes call)",
    "step_u": "Python loop, one ctypes `Simulation.step_u` per sample",
    "numpy": "pure NumPy loop (`verification.sampled.simulate_sampled`)",
    "control": "python-control discrete `nlsys` + `input_output_response`",
    "scipy": "SciPy `solve_ivp` DOP853, rtol 1e-8 (`reference.simulate_adsc`)",
}
# Calls per round: the fast peers run several times so that their medians
# rest on as many timings as the slow ones'.
INNER = {"simulate": 10, "step_u": 2, "numpy": 1, "control": 1, "scipy": 1}


# ---------------------------------------------------------------------------------
# Where things are
# ---------------------------------------------------------------------------------
def repo_root() -> Path | None:
    """The checkout this module runs from (bench/harness.py), or one
    above the working directory; None elsewhere."""
    for cand in (ROOT, Path.cwd(), *Path.cwd().parents):
        if (cand / "bench" / "CMakeLists.txt").is_file() and (cand / "cpp" / "include").is_dir():
            return cand
    return None


def _library_path() -> str:
    from flexjoint import _lib
    return str(getattr(_lib.lib, "_name", "?"))


def find_cpp_build(explicit: str | None = None) -> Path | None:
    """A build directory holding bench/fj_bench_micro and bench/fj_bench_jitter."""
    def ok(d: Path) -> bool:
        return (d / "bench" / "fj_bench_micro").is_file() and (d / "bench" / "fj_bench_jitter").is_file()

    if explicit:
        d = Path(explicit).resolve()
        return d if ok(d) else None
    cands = []
    env = os.environ.get("FLEXJOINT_BENCH_BUILD")
    if env:
        cands.append(Path(env))
    lib = os.environ.get("FLEXJOINT_LIBRARY")
    if lib:
        cands.append(Path(lib).resolve().parent)  # the build that the Python side uses: consistent
    root = repo_root()
    if root is not None:
        found = sorted((d for d in root.glob("build*") if d.is_dir() and ok(d)),
                       key=lambda d: (d / "bench" / "fj_bench_micro").stat().st_mtime, reverse=True)
        cands.extend(found)
        cands.extend(d for d in (root / "build").glob("*") if d.is_dir())
    for d in cands:
        if ok(d):
            return d.resolve()
    return None


# ---------------------------------------------------------------------------------
# Machine and build description
# ---------------------------------------------------------------------------------
def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def _cmake_cache(build: Path | None) -> dict:
    if build is None:
        return {}
    for d in (build, *build.parents):
        f = d / "CMakeCache.txt"
        if f.is_file():
            out = {}
            for line in f.read_text(errors="replace").splitlines():
                if ":" in line and "=" in line and not line.startswith(("//", "#")):
                    key, rest = line.split(":", 1)
                    out[key] = rest.split("=", 1)[1]
            out["_dir"] = str(d)
            return out
    return {}


def build_info(lib_path: str) -> dict:
    """Compiler and flags of the libflexjoint the Python side loaded (from the
    CMake cache of its build directory; an installed wheel is a Release build
    by scikit-build-core)."""
    cache = _cmake_cache(Path(lib_path).resolve().parent)
    info = {"library": lib_path}
    if not cache:
        info.update(compiler="unknown (no CMakeCache.txt beside the library)", build_type="unknown",
                    cxx_flags="unknown")
        return info
    cxx = cache.get("CMAKE_CXX_COMPILER", "c++")
    version = ""
    try:
        version = subprocess.run([cxx, "--version"], capture_output=True, text=True,
                                 timeout=20).stdout.splitlines()[0]
    except (OSError, IndexError, subprocess.SubprocessError):
        pass
    bt = cache.get("CMAKE_BUILD_TYPE", "")
    flags = " ".join(f for f in (cache.get("CMAKE_CXX_FLAGS", ""), cache.get(f"CMAKE_CXX_FLAGS_{bt.upper()}", ""))
                     if f).strip()
    info.update(compiler=version or cxx, build_type=bt or "none", cxx_flags=flags, build_dir=cache["_dir"])
    return info


def _git_rev(root: Path | None) -> str | None:
    if root is None or not (root / ".git").exists():
        return None
    try:
        rev = subprocess.run(["git", "-C", str(root), "rev-parse", "--short", "HEAD"], capture_output=True,
                             text=True, timeout=20).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=20).stdout.strip()
        return rev + ("+dirty" if dirty else "") if rev else None
    except (OSError, subprocess.SubprocessError):
        return None


def _version(module: str) -> str | None:
    try:
        mod = __import__(module)
        return getattr(mod, "__version__", "?")
    except ImportError:
        return None


def environment(lib_path: str) -> dict:
    root = repo_root()
    load = os.getloadavg() if hasattr(os, "getloadavg") else None
    from flexjoint import _lib, __version__
    return {
        "date": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "machine": {"cpu_model": cpu_model(), "cpus": os.cpu_count(), "platform": platform.platform(),
                    "loadavg_start": list(load) if load else None},
        "software": {"python": platform.python_version(), "numpy": np.__version__, "scipy": _version("scipy"),
                     "control": _version("control"), "flexjoint": __version__,
                     "flexjoint_library_version": _lib.version(), "git": _git_rev(root)},
        "build": build_info(lib_path),
    }


# ---------------------------------------------------------------------------------
# The python-control model of the sampled closed loop
# ---------------------------------------------------------------------------------
# State of the discrete-time system (42): plant x (4), K-filter states xi
# (4 x 5, row-major), y_prev, sin_prev, theta_hat (4), g_prev (4), the three
# surface filters' x and w_prev (3 + 3), u_prev, first-sample flag.
_N_STATES = 42


def _control_params(cfg) -> dict:
    """Everything the update needs, computed as the C++ core computes it
    (kfilters.hpp, lowpass.hpp, adsc.hpp, plant.hpp)."""
    import scipy.linalg
    d = cfg.data
    sim, ctrl, plant = d["simulation"], d["controller"], d["plant"]
    unsupported = []
    if ctrl["kind"] != "adsc":
        unsupported.append("controller.kind")
    if sim["plant_substeps"] != 1:
        unsupported.append("simulation.plant_substeps")
    if d["disturbance"]["kind"] != "none":
        unsupported.append("disturbance")
    if d["plant_change"]:
        unsupported.append("plant_change")
    for key, default in (("encoder_counts_per_rev", 0), ("measurement_noise_std", 0.0), ("measurement_delay", 0)):
        if plant.get(key, default) != default:
            unsupported.append(f"plant.{key}")
    if d["reference"].get("transition_time", 0.0):
        unsupported.append("reference.transition_time")
    for key in ("torque_limit", "theta_bounds", "parameter_ranges"):
        if ctrl.get(key) is not None:
            unsupported.append(f"controller.{key}")
    if ctrl.get("kfilter_init", "zero") != "zero":
        unsupported.append("controller.kfilter_init")
    if unsupported:
        raise ValueError("the python-control model covers the benchmark scenario only; unsupported: "
                         + ", ".join(unsupported))
    h = float(sim["dt"])
    k = np.asarray(ctrl["observer_gains"], dtype=float)
    a0 = np.zeros((4, 4))
    a0[0, 1] = a0[1, 2] = a0[2, 3] = 1.0
    a0[:, 0] = -k
    m = np.zeros((12, 12))
    m[0:4, 0:4] = a0 * h
    m[0:4, 4:8] = np.eye(4) * h
    m[4:8, 8:12] = np.eye(4)
    e = scipy.linalg.expm(m)
    g0, g1 = e[0:4, 4:8], e[0:4, 8:12]
    lam = np.asarray(ctrl["adaptation_gains"], dtype=float)
    le = 0.5 * h * lam * ctrl["leakage"]
    taus = [float(v) for v in ctrl["filter_time_constants"]]
    fa, fc0, fc1, finv = [], [], [], []
    for tau in taus:
        r = h / tau
        one_minus_a = -math.expm1(-r)
        fa.append(1.0 - one_minus_a)
        fc0.append(one_minus_a)
        fc1.append(1.0 - one_minus_a / r)
        finv.append(1.0 / tau)
    ref = d["reference"]
    return {
        "h": h, "phi": e[0:4, 0:4].copy(), "g0k": g0 @ k, "g1k": g1 @ k,
        "g0e2": g0[:, 1].copy(), "g1e2": g1[:, 1].copy(), "g0e4": g0[:, 3].copy(), "g1e4": g1[:, 3].copy(),
        "k": [float(v) for v in k], "l": [float(v) for v in ctrl["surface_gains"]],
        "decay": (1.0 - le) / (1.0 + le), "gain": 0.5 * h * lam / (1.0 + le),
        "fa": fa, "fc0": fc0, "fc1": fc1, "finv": finv, "robust": float(ctrl["robust_term"]),
        "ref": list(zip(ref["amplitudes"], ref["frequencies"], ref["phases"])),
        "I": plant["I"], "J": plant["J"], "K": plant["K"], "Mgl": plant["Mgl"],
        "x0": np.asarray(plant["x0"], dtype=float), "theta0": np.asarray(ctrl["theta0"], dtype=float),
    }


def _plant_rhs(x, u, p):
    spring = p["K"] * (x[0] - x[2])
    return np.array([x[1], -(p["Mgl"] * math.sin(x[0]) + spring) / p["I"], x[3], (u + spring - 0.0) / p["J"]])


def control_update(t, X, U, p):
    """One sample of the sampled closed loop (closed_loop.hpp, ADSC path):
    reference at t, K-filters to t_k, adaptation, surfaces, u_k, then the
    plant's RK4 step with u_k held. Returns the state at t_{k+1}."""
    x = X[0:4]
    first = X[41] != 0.0
    y = x[0]
    yd = yd_dot = 0.0
    for a, w, ph in p["ref"]:
        arg = w * t + ph
        yd += a * math.sin(arg)
        yd_dot += w * (a * math.cos(arg))
    s = math.sin(y)
    if first:
        xi = np.zeros((4, 5))
    else:
        y_prev, sin_prev, u_prev = X[24], X[25], X[40]
        dy, ds = y - y_prev, s - sin_prev
        xi = p["phi"] @ X[4:24].reshape(4, 5)
        xi[:, 0] += p["g0k"] * y_prev + p["g1k"] * dy
        xi[:, 1] -= p["g0e2"] * y_prev + p["g1e2"] * dy
        xi[:, 2] -= p["g0e2"] * sin_prev + p["g1e2"] * ds
        xi[:, 3] -= p["g0e4"] * sin_prev + p["g1e4"] * ds
        xi[:, 4] += p["g0e4"] * u_prev
    l, k = p["l"], p["k"]
    s1 = y - yd
    psi = np.array([xi[1, 1], xi[1, 2], xi[1, 3], l[0] * s1 + xi[1, 0] - yd_dot])
    g = psi * s1
    theta = X[26:30] if first else p["decay"] * X[26:30] + p["gain"] * (X[30:34] + g)
    fx, fw = X[34:37].copy(), X[37:40].copy()

    def feed(i, w):
        if first:
            fx[i] = w
        else:
            fx[i] = p["fa"][i] * fx[i] + p["fc0"][i] * fw[i] + p["fc1"][i] * (w - fw[i])
        fw[i] = w
        return (fw[i] - fx[i]) * p["finv"][i]

    v1, v2, v3, v4 = xi[0, 4], xi[1, 4], xi[2, 4], xi[3, 4]
    rate = feed(0, -float(theta @ psi))
    s2 = v2 - fx[0]
    rate = feed(1, -l[1] * s2 + k[1] * v1 + rate)
    s3 = v3 - fx[1]
    rate = feed(2, -l[2] * s3 + k[2] * v1 + rate)
    s4 = v4 - fx[2]
    u = -l[3] * s4 + k[3] * v1 + rate - p["robust"]

    h = p["h"]
    k1 = _plant_rhs(x, u, p)
    k2 = _plant_rhs(x + 0.5 * h * k1, u, p)
    k3 = _plant_rhs(x + 0.5 * h * k2, u, p)
    k4 = _plant_rhs(x + h * k3, u, p)
    x_next = x + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)
    return np.concatenate([x_next, xi.ravel(), (y, s), theta, g, fx, fw, (u, 0.0)])


def control_system(cfg):
    """The closed loop as one discrete-time python-control system (no input;
    the outputs are the states) and its initial state."""
    import control as ct
    p = _control_params(cfg)
    sys_ = ct.nlsys(lambda t, x, u, params: control_update(t, x, u, p), None, inputs=0,
                    states=_N_STATES, outputs=_N_STATES, dt=p["h"], name="flexjoint_adsc_loop")
    x0 = np.zeros(_N_STATES)
    x0[0:4] = p["x0"]
    x0[26:30] = p["theta0"]
    x0[41] = 1.0
    return sys_, x0


def run_control(cfg) -> np.ndarray:
    """q1 at t_0..t_{N-1} from python-control (builds the model, then simulates)."""
    import control as ct
    sys_, x0 = control_system(cfg)
    t = np.arange(cfg.n_samples) * cfg.data["simulation"]["dt"]
    resp = ct.input_output_response(sys_, t, 0, x0)
    return np.asarray(resp.states)[0]


# ---------------------------------------------------------------------------------
# Python peers
# ---------------------------------------------------------------------------------
def _peer_functions(cfg, with_control: bool, with_scipy: bool) -> dict:
    import flexjoint
    from verification.sampled import simulate_sampled
    n = cfg.n_samples

    def step_u():
        with flexjoint.Simulation(cfg) as sim:
            step = sim.step_u
            out = np.empty(n)
            for i in range(n):
                out[i] = step()
        return out

    fns = {"simulate": lambda: flexjoint.simulate(cfg), "step_u": step_u, "numpy": lambda: simulate_sampled(cfg)}
    if with_control:
        fns["control"] = lambda: run_control(cfg)
    if with_scipy:
        from verification import reference
        d = cfg.data
        c, pl, ref = d["controller"], d["plant"], d["reference"]
        t_eval = np.arange(n) * d["simulation"]["dt"]

        def scipy_run():
            return reference.simulate_adsc(
                t_eval, pl["I"], pl["J"], pl["K"], pl["Mgl"], pl["x0"], c["observer_gains"], c["surface_gains"],
                c["filter_time_constants"], c["adaptation_gains"], eta=c["leakage"], theta0=c["theta0"],
                Delta=c["robust_term"], amplitudes=ref["amplitudes"], frequencies=ref["frequencies"],
                phases=ref["phases"], rtol=1e-8)
        fns["scipy"] = scipy_run
    return fns


def _verify(fns: dict, cfg) -> tuple[dict, dict]:
    """One untimed run of each peer (warm-up); how each trajectory compares
    with flexjoint.simulate's. Returns (checks, first outputs)."""
    outs = {name: fn() for name, fn in fns.items()}
    run = outs["simulate"]
    q1 = run.x[:, 0]
    scale = 1.0 + float(np.max(np.abs(q1)))
    checks = {"n_samples": int(cfg.n_samples), "simulate_n_valid": int(run.n_valid),
              "simulate_diverged": bool(not math.isnan(run.diverged_at))}
    checks["step_u_u_max_abs_diff"] = float(np.max(np.abs(outs["step_u"] - run.u)))
    checks["numpy_q1_max_abs_diff"] = float(np.max(np.abs(outs["numpy"]["x"][:, 0] - q1)))
    if "control" in outs:
        diff = float(np.max(np.abs(outs["control"] - q1)))
        checks["control_q1_max_abs_diff"] = diff
        checks["control_q1_tolerance"] = CONTROL_MATCH_TOL * scale
        checks["control_matched"] = bool(diff <= CONTROL_MATCH_TOL * scale)
    if "scipy" in outs:
        r = outs["scipy"]
        m = min(len(r["t"]), len(q1))
        checks["scipy_q1_max_abs_diff"] = float(np.max(np.abs(r["x"][:m, 0] - q1[:m])))
        checks["scipy_nfev"] = int(r.get("nfev", -1))
        checks["scipy_solver_wall_s"] = float(r.get("wall_time", float("nan")))
        checks["scipy_diverged"] = bool(r.get("diverged", False))
    return checks, outs


def time_python(cfg, repeat: int, with_control: bool, with_scipy: bool, log=print) -> dict:
    fns = _peer_functions(cfg, with_control, with_scipy)
    log(f"python: verifying and warming up {', '.join(fns)} ...")
    checks, _ = _verify(fns, cfg)
    samples = {name: [] for name in fns}
    cpu = {name: [] for name in fns}
    names = list(fns)
    for r in range(repeat):
        order = names[r % len(names):] + names[:r % len(names)]  # rotate: no peer always first
        for name in order:
            for _ in range(INNER.get(name, 1)):
                c0, t0 = time.process_time(), time.perf_counter()
                fns[name]()
                t1, c1 = time.perf_counter(), time.process_time()
                samples[name].append(t1 - t0)
                cpu[name].append(c1 - c0)
        log(f"python: round {r + 1}/{repeat}: " + ", ".join(
            f"{name} {statistics.median(samples[name]) * 1e3:.4g} ms" for name in names))
    base = statistics.median(samples["simulate"])
    base_cpu = statistics.median(cpu["simulate"])
    peers = {}
    for name in names:
        s = samples[name]
        med = statistics.median(s)
        med_cpu = statistics.median(cpu[name])
        peers[name] = {"label": PEER_LABELS[name], "median_s": med, "min_s": min(s), "max_s": max(s),
                       "timings": len(s), "per_sample_us": med / cfg.n_samples * 1e6,
                       "realtime_factor": cfg.data["simulation"]["duration"] / med,
                       "ratio_to_simulate": med / base,
                       "cpu_median_s": med_cpu, "cpu_ratio_to_simulate": med_cpu / base_cpu if base_cpu > 0 else None}
    return {"repeat": repeat, "inner": {n: INNER.get(n, 1) for n in names}, "peers": peers, "checks": checks}


# ---------------------------------------------------------------------------------
# C++ programs
# ---------------------------------------------------------------------------------
def run_cpp(build: Path, quick: bool, repeat: int, pin: int | None, log=print) -> dict:
    micro_bin, jitter_bin = build / "bench" / "fj_bench_micro", build / "bench" / "fj_bench_jitter"
    out: dict = {"build_dir": str(build)}
    with tempfile.TemporaryDirectory() as tmp:
        mfile, jfile = Path(tmp) / "micro.json", Path(tmp) / "jitter.json"
        reps = 1 if quick else max(3, repeat)
        cmd = [str(micro_bin), f"--benchmark_out={mfile}", "--benchmark_out_format=json",
               f"--benchmark_repetitions={reps}", "--benchmark_report_aggregates_only=true",
               # repetitions of all benchmarks in random order: a drift of the VM's speed
               # spreads over every benchmark instead of hitting the ones that ran last
               "--benchmark_enable_random_interleaving=true",
               f"--benchmark_min_time={0.01 if quick else 0.3}"]
        log("c++: " + " ".join(cmd[:1] + cmd[3:]))
        _run_checked(cmd)
        raw = json.loads(mfile.read_text())
        samples = 20000 if quick else 1000000
        jcmd = [str(jitter_bin), "--samples", str(samples), "--warmup", str(2000 if quick else 20000),
                "--controller", "all", "--json", str(jfile)]
        if pin is not None:
            jcmd += ["--pin", str(pin)]
        log("c++: " + " ".join(jcmd[:-2]))
        _run_checked(jcmd)
        out["jitter"] = json.loads(jfile.read_text())
        ratio_bin = build / "bench" / "fj_bench_ratio"
        if ratio_bin.is_file():  # the issue-12 ratios, paired per round (bench_ratio.cpp)
            rfile = Path(tmp) / "ratio.json"
            rcmd = [str(ratio_bin), "--rounds", str(5 if quick else 200), "--json", str(rfile)]
            log("c++: " + " ".join(rcmd[:-2]))
            _run_checked(rcmd)
            out["ratio"] = json.loads(rfile.read_text())
    out["micro_context"] = raw.get("context", {})
    out["micro"] = _micro_table(raw)
    out["micro_repetitions"] = reps
    return out


def _run_checked(cmd: list[str]) -> None:
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=1800)
    if r.returncode != 0:
        raise RuntimeError(f"{Path(cmd[0]).name} failed (exit {r.returncode}):\n{r.stderr.strip()}")


def _micro_table(raw: dict) -> dict:
    """name -> {median_ns, min_ns, max_ns, cv, steps} per step (ns) from Google
    Benchmark's JSON (aggregates when repeated)."""
    scale = {"ns": 1.0, "us": 1e3, "ms": 1e6, "s": 1e9}
    rows: dict = {}
    for b in raw.get("benchmarks", []):
        name = b.get("run_name", b["name"]).replace("/real_time", "")
        steps = float(b.get("steps", 1.0)) or 1.0
        value = b["real_time"] * scale[b.get("time_unit", "ns")] / steps
        cpu_value = b["cpu_time"] * scale[b.get("time_unit", "ns")] / steps
        row = rows.setdefault(name, {"steps": steps})
        agg = b.get("aggregate_name")
        if b.get("run_type") == "aggregate":
            if agg in ("median", "mean"):
                row[f"{agg}_ns"] = value
                row[f"cpu_{agg}_ns"] = cpu_value
            elif agg == "cv":
                row["cv"] = b["real_time"]
            elif agg == "stddev":
                row["stddev_ns"] = value
        else:
            row.setdefault("runs_ns", []).append(value)
            row.setdefault("cpu_runs_ns", []).append(cpu_value)
    for row in rows.values():
        if "median_ns" not in row and row.get("runs_ns"):
            row["median_ns"] = statistics.median(row["runs_ns"])
            row["cpu_median_ns"] = statistics.median(row["cpu_runs_ns"])
    return rows


# ---------------------------------------------------------------------------------
# Targets and report
# ---------------------------------------------------------------------------------
def targets(result: dict) -> list[dict]:
    rows = []

    def add(what, value, limit, unit, better="<="):
        if value is None:
            rows.append({"target": what, "value": None, "limit": limit, "unit": unit, "met": None,
                         "better": better})
            return
        met = value <= limit if better == "<=" else value >= limit
        rows.append({"target": what, "value": value, "limit": limit, "unit": unit, "met": bool(met),
                     "better": better})

    cpp = result.get("cpp") or {}
    micro = cpp.get("micro", {})
    jit = {r["controller"]: r for r in (cpp.get("jitter") or {}).get("runs", [])}
    # Per-step costs: the median CPU time (Google Benchmark's default measure;
    # time spent descheduled by the VM's other tenants is not the code's).
    get = lambda name: micro.get(name, {}).get("cpu_median_ns", micro.get(name, {}).get("median_ns"))  # noqa: E731
    add("ADSC controller step, median (CPU time)", get("BM_AdscStep") if micro else None, 120.0, "ns")
    add("closed-loop sample (ADSC + RK4, logged), median (CPU time)",
        get("BM_ClosedLoopSample/adsc") if micro else None, 200.0, "ns")
    adsc = jit.get("adsc")
    n_timed = (cpp.get("jitter") or {}).get("samples")
    add(f"closed-loop sample, p99.9 ({n_timed:,} individually timed samples)" if n_timed else
        "closed-loop sample, p99.9", adsc["ns"]["p99_9"] if adsc else None, 1000.0, "ns")
    counting = (cpp.get("jitter") or {}).get("allocation_counting", True)
    add("heap allocations per closed-loop step", adsc["allocations_per_step"] if adsc and counting else None,
        0.0, "")
    # Issue 12: the library's 20 s run against the hand-written loop of the same
    # algorithm (bench/minimal_loop.hpp): medians of per-round paired ratios
    # (fj_bench_ratio), which the VM's speed drift does not move.
    ratios = (cpp.get("ratio") or {}).get("variants", {})
    for name, what in (("batch_nolog", "batch call, same outputs as the loop (u only)"),
                       ("batch_logged", "batch call, every sample logged"),
                       ("step_logged", "per-sample step(), every sample logged"),
                       ("c_api", "fj_sim_run, all ten output arrays")):
        v = ratios.get(name, {}).get("ratio_median")
        add(f"20 s ADSC run, {what}, vs the hand-written loop (median of paired ratios)", v, 1.15, "x")
    py = result["python"]["peers"]
    dur = result["scenario"]["duration"]
    add(f"{dur:g} s run at 1 kHz through flexjoint.simulate, median", py["simulate"]["median_s"] * 1e3,
        5.0 * dur / 20.0, "ms")
    # Ratios: the smaller of the wall-clock and the CPU-time ratio (they agree on
    # a quiet machine; under load the slow peers are descheduled more often).
    def ratio(p):
        r = [v for v in (p["ratio_to_simulate"], p.get("cpu_ratio_to_simulate")) if v]
        return min(r)
    add("flexjoint.simulate vs pure NumPy loop (min of wall and CPU ratio)", ratio(py["numpy"]), 250.0, "x", ">=")
    if "control" in py:
        add("flexjoint.simulate vs python-control nlsys (min of wall and CPU ratio)", ratio(py["control"]), 400.0,
            "x", ">=")
    return rows


def _fmt_ns(v) -> str:
    if v is None:
        return "-"
    return f"{v:,.0f}" if v >= 100 else f"{v:.1f}"


def _fmt_time(s: float) -> str:
    if s >= 1.0:
        return f"{s:.2f} s"
    if s >= 1e-3:
        return f"{s * 1e3:.2f} ms"
    return f"{s * 1e6:.0f} us"


MICRO_ROWS = [
    ("BM_AdscStep", "ADSC controller step (K-filters + adaptation + surfaces)"),
    ("BM_KFiltersUpdate", "  of which: K-filter update (one sin, 4x4 by 4x5 product)"),
    ("BM_DscStep", "DSC baseline step"),
    ("BM_BacksteppingStep", "backstepping baseline step"),
    ("BM_PlantRk4Step", "plant RK4 step (4 stages, 4 sin)"),
    ("BM_ReferenceDerivatives", "reference y_d, y_d' (one sincos)"),
    ("BM_LibmFloor", "libm floor: the 7 sin/cos calls of one sample, independent"),
    ("BM_ClosedLoopSample/adsc", "closed-loop sample, ADSC, logged"),
    ("BM_ClosedLoopSample/adsc_nolog", "closed-loop sample, ADSC, not logged"),
    ("BM_ClosedLoopSample/dsc", "closed-loop sample, DSC"),
    ("BM_ClosedLoopSample/backstepping", "closed-loop sample, backstepping"),
    ("BM_ClosedLoopSample/open_loop", "closed-loop sample, open loop + K-filters"),
    ("BM_MinimalLoopSample", "the floor: hand-written scalar ADSC loop, one sample"),
    ("BM_Run20s/adsc", "20 s run (20001 samples), C++ API, logged, per sample"),
    ("BM_Run20s/dsc", "20 s run, DSC, per sample"),
    ("BM_Run20s/backstepping", "20 s run, backstepping, per sample"),
    ("BM_Run20sBatch/adsc", "20 s run, batch call ClosedLoop::run, logged, per sample"),
    ("BM_Run20sBatch/adsc_nolog", "20 s run, batch call, nothing logged (u only, as the hand-written loop)"),
    ("BM_Run20sCApi/adsc", "20 s run through fj_sim_run (all buffers), per sample"),
    ("BM_MinimalRun20s", "20 s run, hand-written scalar loop, per sample"),
    ("BM_LqgStep", "known-model baseline (lqg) step: flatness feedforward, Kalman filter, state feedback"),
    ("BM_AofStep/0", "hardware controller (aof) step, shipped hardware gains, the whole 20 s run"),
    ("BM_AofStep/1", "  aof: the 3 s identification window only (least squares on 8 unknowns)"),
    ("BM_AofStep/2", "  aof: the whole run under 0.5 sin 3t (activity scheduling interpolating the gains)"),
]


BA_LABELS = {
    "adsc_step": "ADSC controller step (replayed inputs)",
    "plant_rk4_step": "plant RK4 step",
    "closed_loop_adsc": "closed-loop sample, ADSC (logged)",
    "closed_loop_open_loop": "closed-loop sample, open loop + K-filters",
    "closed_loop_dsc": "closed-loop sample, DSC",
    "closed_loop_backstepping": "closed-loop sample, backstepping",
}


def render_before_after(ba: dict) -> list[str]:
    """The table of bench/before_after.sh's JSON."""
    L = [f"## Before/after the hot-path changes (`bash bench/before_after.sh {ba['before_rev']}`)", ""]
    c = ba["cpp"]
    L.append(f"Before = the headers and the C API sources of git {ba['before_rev']}, after = {ba['after']}; both compiled "
             f"with `{ba['compiled_with']}` into one program that times them in alternating blocks of "
             f"{c['block']:,} steps, {c['rounds']} rounds ({ba['date']}, load average at the end "
             f"{', '.join(f'{v:.1f}' for v in ba['loadavg_end'])}). Ratio = median over the rounds of "
             "after/before; \"same bits\": both computed bit-identical results.")
    L.append("")
    L.append("| workload | before ns/step | after ns/step | after/before | same bits |")
    L.append("|---|---:|---:|---:|---|")
    for w in c["workloads"]:
        L.append(f"| {BA_LABELS.get(w['workload'], w['workload'])} | {w['before_ns']:.1f} | {w['after_ns']:.1f} | "
                 f"{w['ratio_median']:.3f} | {'yes' if w['bit_identical'] else '**no**'} |")
    py = ba.get("python")
    if py:
        L.append(f"| {py['what']} ({py['rounds']} alternating process pairs) | {py['before_ms']:.2f} ms | "
                 f"{py['after_ms']:.2f} ms | {py['ratio_median']:.3f} | (same trajectory, see above) |")
    L.append("")
    return L


def render_markdown(result: dict, findings: str | None, before_after: dict | None = None) -> str:
    env, sw, b = result, result["software"], result["build"]
    L = []
    L.append("# flexjoint benchmarks")
    L.append("")
    L.append("Generated by `python -m flexjoint bench` (bench/harness.py) from "
             f"`{result['json_name']}`; do not edit by hand (the findings section comes from "
             "`bench/findings.md`).")
    L.append("")
    L.append(f"- date: {env['date']}{' (--quick: short runs, not representative)' if result['quick'] else ''}")
    load0 = ", ".join(f"{v:.2f}" for v in env["machine"].get("loadavg_start") or [])
    load1 = ", ".join(f"{v:.2f}" for v in env["machine"].get("loadavg_end") or [])
    L.append(f"- CPU: {env['machine']['cpu_model']}, {env['machine']['cpus']} logical CPUs, shared VM; load "
             f"average (1, 5, 15 min) at start {load0}, at the end {load1}")
    L.append(f"- library: {b.get('compiler')}, {b.get('build_type')}, flags `{b.get('cxx_flags')}`"
             + (f" (git {sw['git']})" if sw.get("git") else ""))
    L.append(f"- Python {sw['python']}, NumPy {sw['numpy']}, SciPy {sw['scipy']}, python-control {sw['control']}")
    sc = result["scenario"]
    L.append(f"- scenario: {sc['description']}; {sc['samples']} samples")
    L.append("")
    cpp = result.get("cpp")
    L.append("## C++: ns per step (Google Benchmark)")
    L.append("")
    if cpp:
        ctx = cpp.get("micro_context", {})
        L.append(f"`{Path(cpp['build_dir']).name}/bench/fj_bench_micro`, {cpp['micro_repetitions']} repetitions "
                 f"of each benchmark, randomly interleaved (median; min time 0.3 s each unless --quick), cv = "
                 f"coefficient of variation over the repetitions; benchmark compiled with "
                 f"{ctx.get('fj_compiler', '?')} `{ctx.get('fj_cxx_flags', '?')}`. Inputs are replayed from the "
                 "recorded closed loop, so each controller computes the torques it does in the loop.")
        L.append("")
        L.append("| benchmark | what | median ns/step, wall | median ns/step, CPU | cv (wall) |")
        L.append("|---|---|---:|---:|---:|")
        micro = cpp["micro"]
        seen = set()
        for name, what in MICRO_ROWS:
            if name in micro:
                row = micro[name]
                cv = f"{row['cv'] * 100:.1f}%" if "cv" in row else "-"
                L.append(f"| `{name}` | {what} | {_fmt_ns(row.get('median_ns'))} | "
                         f"{_fmt_ns(row.get('cpu_median_ns'))} | {cv} |")
                seen.add(name)
        for name, row in micro.items():
            if name not in seen:
                cv = f"{row['cv'] * 100:.1f}%" if "cv" in row else "-"
                L.append(f"| `{name}` | | {_fmt_ns(row.get('median_ns'))} | {_fmt_ns(row.get('cpu_median_ns'))} | {cv} |")
        L.append("")
        for name in ("BM_Run20s/adsc", "BM_Run20sBatch/adsc", "BM_Run20sBatch/adsc_nolog", "BM_Run20sCApi/adsc",
                     "BM_MinimalRun20s"):
            if name in micro and micro[name].get("median_ns"):
                run_ms = micro[name]["median_ns"] * micro[name]["steps"] / 1e6
                L.append(f"- `{name}`: {run_ms:.2f} ms for the 20 s run ({20e3 / run_ms:,.0f}x real time)")
        L.append("")
        rt = cpp.get("ratio")
        if rt:
            L.append(f"Paired ratios (`fj_bench_ratio`, {rt['rounds']} rounds; each round times one 20 s run of every "
                     "variant and of the hand-written loop back to back in shuffled order; median and quartiles of "
                     "the per-round ratio variant / loop):")
            L.append("")
            L.append("| variant | median ns/sample | ratio to the loop (p50) | p25 | p75 |")
            L.append("|---|---:|---:|---:|---:|")
            for name, row in rt["variants"].items():
                L.append(f"| {name} | {row['median_ns_per_sample']:.1f} | {row['ratio_median']:.3f} | "
                         f"{row['ratio_p25']:.3f} | {row['ratio_p75']:.3f} |")
            L.append("")
        L.append("`BM_MinimalLoopSample` keeps its state in memory between samples, as a controller object (and a "
                 "firmware tick) does; `BM_MinimalRun20s` is the same code inlined into one 20 s loop, where GCC "
                 "keeps the state in registers across samples. The machine's speed drifts over the day (other "
                 "tenants, host load): compare numbers of the same run, e.g. the library with the hand-written "
                 "loop.")
        L.append("")
        jit = cpp.get("jitter")
        if jit:
            L.append("## C++: jitter of one closed-loop sample (fj_bench_jitter)")
            L.append("")
            L.append(f"{jit['samples']:,} consecutive samples of `ClosedLoop::step` (logged), each timed on its own "
                     f"with {jit['clock']} after {jit['warmup']:,} warm-up samples; "
                     f"{'pinned to CPU ' + str(jit['pinned_cpu']) if jit['pinned_cpu'] >= 0 else 'not pinned'}. "
                     f"Times include one clock-read pair (median {jit['timer_overhead_ns_p50']:.0f} ns). "
                     "On a shared VM the maximum is scheduler/hypervisor noise: judge by the percentiles. "
                     "Allocations are counted over every step (warm-up included) by the allocation counter of "
                     "cpp/tests.")
            L.append("")
            L.append("| controller | p50 ns | p90 | p99 | p99.9 | p99.99 | max | > 1 us | > 10 us | > 100 us "
                     "| allocations | involuntary context switches |")
            L.append("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
            counting = jit.get("allocation_counting", True)
            for r in jit["runs"]:
                ns = r["ns"]
                allocs = f"{r['allocations']} in {r['steps_counted']:,} steps" if counting else "n/a (sanitizer build)"
                L.append(f"| {r['controller']} | {ns['p50']:.0f} | {ns['p90']:.0f} | {ns['p99']:.0f} | "
                         f"{ns['p99_9']:.0f} | {ns['p99_99']:.0f} | {ns['max']:,.0f} | {r['over_1us']} | "
                         f"{r['over_10us']} | {r['over_100us']} | {allocs} | {r['context_switches']['involuntary']} |")
            L.append("")
            sz = jit["sizeof"]
            L.append("State sizes (bytes, all fixed, no heap): " + ", ".join(f"`{k}` {v}" for k, v in sz.items())
                     + ". The ADSC controller state is `Adsc`; `ClosedLoop` holds every controller, the plant "
                       "and a copy of the configuration.")
            L.append("")
    else:
        L.append("(not run: no build with FLEXJOINT_BUILD_BENCH=ON found, or --no-cpp)")
        L.append("")
    py = result["python"]
    L.append(f"## Python: the same {sc['duration']:g} s ADSC loop, side by side")
    L.append("")
    L.append(f"One process, {py['repeat']} round-robin rounds (calls per round: "
             + ", ".join(f"{k} {v}" for k, v in py["inner"].items())
             + "), median wall time; ratio = median / median of `flexjoint.simulate`.")
    L.append("")
    L.append("| implementation | median (wall) | per sample | x real time | ratio to flexjoint.simulate | "
             "median CPU time | CPU-time ratio |")
    L.append("|---|---:|---:|---:|---:|---:|---:|")
    for name in PEERS:
        if name in py["peers"]:
            p = py["peers"][name]
            cr = p.get("cpu_ratio_to_simulate")
            crs = f"{cr:,.1f}x" if cr else "-"
            L.append(f"| {p['label']} | {_fmt_time(p['median_s'])} | {p['per_sample_us']:.3g} us | "
                     f"{p['realtime_factor']:,.4g} | **{p['ratio_to_simulate']:,.1f}x** | "
                     f"{_fmt_time(p['cpu_median_s'])} | {crs} |")
    L.append("")
    L.append("The wall-clock ratio is the headline; the CPU-time ratio (time.process_time, the same calls) "
             "is the cross-check that is insensitive to the other tenants of the VM (time spent descheduled "
             "does not count).")
    L.append("")
    ch = py["checks"]
    L.append("Same trajectory? (checked on the untimed warm-up run of each)")
    L.append("")
    L.append(f"- `step_u` loop: max abs(u - u_simulate) = {ch['step_u_u_max_abs_diff']:.3g} N m (the same C code)")
    L.append(f"- pure NumPy: max abs(q1 - q1_simulate) = {ch['numpy_q1_max_abs_diff']:.3g} rad")
    if "control_q1_max_abs_diff" in ch:
        L.append(f"- python-control: max abs(q1 - q1_simulate) = {ch['control_q1_max_abs_diff']:.3g} rad "
                 f"({'matches' if ch['control_matched'] else 'DOES NOT match'} within "
                 f"{ch['control_q1_tolerance']:.2g} rad)")
    if "scipy_q1_max_abs_diff" in ch:
        L.append(f"- SciPy continuous reference: max abs(q1 - q1_simulate) = {ch['scipy_q1_max_abs_diff']:.3g} rad "
                 f"(the sampling's O(dt) difference, as in the README), {ch['scipy_nfev']:,} right-hand-side "
                 f"evaluations, solve_ivp alone {_fmt_time(ch['scipy_solver_wall_s'])} (warm-up run)")
    L.append("")
    L.append("## Targets")
    L.append("")
    L.append("| target | measured | limit | met |")
    L.append("|---|---:|---:|---|")
    for t in result["targets"]:
        if t["value"] is None:
            L.append(f"| {t['target']} | not measured | {t['better']} {t['limit']:g} {t['unit']} | - |")
            continue
        v = t["value"]
        vs = f"{v:.3g}" if isinstance(v, float) else str(v)
        L.append(f"| {t['target']} | {vs} {t['unit']} | {t['better']} {t['limit']:g} {t['unit']} | "
                 f"{'yes' if t['met'] else '**no**'} |")
    L.append("")
    if cpp:
        m = cpp["micro"]
        lib, floor, libm = (m.get(k, {}).get("cpu_median_ns", m.get(k, {}).get("median_ns"))
                            for k in ("BM_ClosedLoopSample/adsc", "BM_MinimalLoopSample", "BM_LibmFloor"))
        if lib and floor:
            L.append(f"In the same run the hand-written loop took {floor:.0f} ns per sample and the libm calls alone "
                     f"{libm:.0f} ns: the library's logged closed-loop sample is {lib / floor:.2f}x the "
                     "hand-written floor. The absolute targets assume libm calls of about 75 ns and a hand-written "
                     "loop of about 150 ns per sample; when this run's figures differ (the VM's speed drifts with "
                     "its neighbours), read the absolute targets in proportion.")
            L.append("")
    if findings:
        L.append(findings.strip())
        L.append("")
    if before_after:
        L.extend(render_before_after(before_after))
    L.append("## Rerun")
    L.append("")
    L.append("    cmake -S . -B build-bench -G Ninja -DFLEXJOINT_WERROR=ON -DFLEXJOINT_BUILD_BENCH=ON")
    L.append("    cmake --build build-bench")
    L.append("    PYTHONPATH=python FLEXJOINT_LIBRARY=$PWD/build-bench/libflexjoint.so \\")
    L.append("        python -m flexjoint bench            # [--repeat N] [--pin CPU] [--quick] [--no-cpp]")
    L.append("")
    L.append("or the C++ programs alone: `build-bench/bench/fj_bench_micro` (any Google Benchmark flag) and "
             "`build-bench/bench/fj_bench_jitter --samples 1000000 --controller all [--pin 1] [--json out.json]`.")
    L.append("")
    return "\n".join(L)


# ---------------------------------------------------------------------------------
# Command line
# ---------------------------------------------------------------------------------
def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="flexjoint bench", description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--repeat", type=int, default=None, help="round-robin rounds (default 5; 2 with --quick)")
    p.add_argument("--quick", action="store_true",
                   help=f"smoke run: {QUICK_DURATION:g} s runs, 2 rounds, short C++ runs (well under a minute)")
    p.add_argument("--out-dir", default=None,
                   help="where <name>.json goes (default: the checkout's bench/results, else ./bench-results)")
    p.add_argument("--name", default=None, help="result file name without .json (default latest, quick with --quick)")
    p.add_argument("--markdown", default=None,
                   help="report path (default bench/RESULTS.md for the checkout's bench/results, else "
                        "<out-dir>/RESULTS.md)")
    p.add_argument("--no-cpp", action="store_true", help="skip the C++ benchmark programs")
    p.add_argument("--cpp-build", default=None, help="build directory with bench/fj_bench_micro (FLEXJOINT_BUILD_BENCH=ON)")
    p.add_argument("--pin", type=int, default=None, help="pin the C++ jitter harness to this CPU")
    p.add_argument("--no-control", action="store_true", help="skip python-control")
    p.add_argument("--no-scipy", action="store_true", help="skip the SciPy continuous reference")
    p.add_argument("--render-only", action="store_true",
                   help="measure nothing: regenerate the report from <out-dir>/<name>.json (e.g. after "
                        "bench/before_after.sh or an edit of bench/findings.md)")
    return p


def _write_report(result: dict, out_dir: Path, md_path: Path) -> None:
    root = repo_root()
    findings = None
    if root is not None and (root / "bench" / "findings.md").is_file():
        findings = (root / "bench" / "findings.md").read_text()
    if root is not None and (root / "bench" / "sweep.md").is_file():  # written by bench/sweep_bench.py
        findings = (findings or "").rstrip() + "\n\n" + (root / "bench" / "sweep.md").read_text()
    before_after = None
    ba_path = out_dir / "before_after.json"
    if ba_path.is_file():
        try:
            before_after = json.loads(ba_path.read_text())
        except (OSError, ValueError):
            before_after = None
    md_path.parent.mkdir(parents=True, exist_ok=True)
    text = render_markdown(result, findings, before_after)
    soak_path = out_dir / "soak.json"  # scripts/soak.sh (issue 10)
    if soak_path.is_file():
        try:
            text = text.rstrip("\n") + "\n\n" + render_soak(json.loads(soak_path.read_text()))
        except (OSError, ValueError, KeyError):
            pass
    md_path.write_text(text)


def render_soak(rows: list[dict]) -> str:
    """The soak section of RESULTS.md from bench/results/soak.json."""
    L = ["## Soak (scripts/soak.sh)", "",
         "Closed-loop samples per controller through the C API, one `fj_sim_step` per sample (dt = 1 ms, "
         "y_d = sin t; open loop, backstepping and DSC with tau = 5 ms on the paper's plant, ADSC = the shipped "
         "`recommended` configuration with encoder quantization and noise). Must hold: no non-finite value, no "
         "stop, flat RSS (start = after the create, 1 % = after the first 1 % of the samples, end). "
         "ns/sample is the whole loop (plant RK4 + controller + logging into fj_sample) on this shared machine.",
         "",
         "| controller | samples | simulated time | non-finite | stops | RSS start / 1 % / end [KiB] | "
         "theta_hat range (ADSC) | max abs u [N m] | ns/sample |",
         "|---|---:|---:|---:|---:|---|---|---:|---:|"]
    for r in rows:
        th = ("[" + ", ".join(f"{lo:.4g} .. {hi:.4g}" for lo, hi in zip(r["theta_hat_min"], r["theta_hat_max"]))
              + "]") if "theta_hat_min" in r else "-"
        L.append(f"| {r['label']} | {r['samples']:.3g} | {r['t_end_s']:.6g} s | {r['non_finite']} | {r['stops']} | "
                 f"{r['rss_kib_start']} / {r['rss_kib_1pct']} / {r['rss_kib_end']} | {th} | {r['max_abs_u']:.4g} | "
                 f"{r['ns_per_sample']:.0f} |")
    L += ["", "Rerun: `bash scripts/soak.sh [--samples N]` (about 1 min per controller for 1e8 samples), then "
              "`python -m flexjoint bench --render-only`.", ""]
    return "\n".join(L)


def _describe_scenario(cfg) -> dict:
    d = cfg.data
    c = d["controller"]
    return {"description": f"paper plant (I = J = 1, K = 40, Mgl = 5) and gains, y_d = sin t, "
                           f"dt = {d['simulation']['dt'] * 1e3:g} ms, {c['kind'].upper()} with tau = "
                           f"{c['filter_time_constants'][0] * 1e3:g} ms, eta = {c['leakage']:g}, "
                           f"{d['simulation']['duration']:g} s",
            "duration": d["simulation"]["duration"], "dt": d["simulation"]["dt"], "samples": cfg.n_samples,
            "config": d}


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    from flexjoint.config import Config

    repeat = args.repeat if args.repeat is not None else (2 if args.quick else 5)
    if repeat < 1:
        print("flexjoint bench: --repeat must be >= 1", file=sys.stderr)
        return 2
    root = repo_root()
    default_out = (root / "bench" / "results") if root is not None else Path("bench-results")
    if args.quick and not args.render_only:
        # A --quick run is not representative: it never replaces the tracked
        # bench/results/latest.json or bench/RESULTS.md unless asked (--out-dir, --markdown).
        default_out = (root / "build" / "bench-quick") if root is not None else Path("bench-quick")
    out_dir = Path(args.out_dir) if args.out_dir else default_out
    name = args.name or ("quick" if args.quick else "latest")
    if args.markdown:
        md_path = Path(args.markdown)
    elif root is not None and out_dir.resolve() == (root / "bench" / "results").resolve():
        md_path = root / "bench" / "RESULTS.md"
    else:
        md_path = out_dir / "RESULTS.md"

    if args.render_only:
        json_path = out_dir / f"{name}.json"
        if not json_path.is_file():
            print(f"flexjoint bench: {json_path} does not exist", file=sys.stderr)
            return 2
        _write_report(json.loads(json_path.read_text()), out_dir, md_path)
        print(f"wrote {md_path} from {json_path}")
        return 0

    scenario = json.loads(json.dumps(SCENARIO))
    if args.quick:
        scenario["simulation"]["duration"] = QUICK_DURATION
    cfg = Config(scenario)

    with_control = not args.no_control
    if with_control:
        try:
            import control  # noqa: F401
        except ImportError:
            print("flexjoint bench: python-control is not installed (pip install control, or the 'bench' extra); "
                  "skipping it", file=sys.stderr)
            with_control = False
    with_scipy = not args.no_scipy

    lib_path = _library_path()
    result = environment(lib_path)
    result.update(schema=1, name=name, quick=bool(args.quick), json_name=f"{name}.json",
                  scenario=_describe_scenario(cfg))
    print(f"flexjoint bench: {result['machine']['cpu_model']}, library {lib_path}")
    result["python"] = time_python(cfg, repeat, with_control, with_scipy)

    result["cpp"] = None
    if not args.no_cpp:
        build = find_cpp_build(args.cpp_build)
        if build is None:
            print("flexjoint bench: no C++ benchmark build found (configure with -DFLEXJOINT_BUILD_BENCH=ON, or "
                  "pass --cpp-build DIR); C++ part skipped", file=sys.stderr)
        else:
            result["cpp"] = run_cpp(build, args.quick, repeat, args.pin)
    load = os.getloadavg() if hasattr(os, "getloadavg") else None
    result["machine"]["loadavg_end"] = list(load) if load else None
    result["targets"] = targets(result)

    out_dir.mkdir(parents=True, exist_ok=True)
    json_path = out_dir / f"{name}.json"
    json_path.write_text(json.dumps(result, indent=1, default=float) + "\n")
    _write_report(result, out_dir, md_path)

    py = result["python"]["peers"]
    print("\n" + f"{'implementation':58s} {'median':>10s} {'ratio':>9s}")
    for n in PEERS:
        if n in py:
            print(f"{py[n]['label']:58s} {_fmt_time(py[n]['median_s']):>10s} {py[n]['ratio_to_simulate']:>8.1f}x")
    ch = result["python"]["checks"]
    if "control_matched" in ch:
        print(f"python-control q1 vs flexjoint.simulate: max abs diff {ch['control_q1_max_abs_diff']:.3g} rad "
              f"({'matched' if ch['control_matched'] else 'NOT matched'})")
    if result["cpp"]:
        m = result["cpp"]["micro"]
        for key in ("BM_AdscStep", "BM_ClosedLoopSample/adsc", "BM_MinimalLoopSample"):
            if key in m:
                print(f"{key:58s} {_fmt_ns(m[key].get('median_ns')):>8s} ns")
        for r in result["cpp"]["jitter"]["runs"]:
            ns = r["ns"]
            print(f"jitter {r['controller']:13s} p50 {ns['p50']:.0f} p99 {ns['p99']:.0f} p99.9 {ns['p99_9']:.0f} "
                  f"max {ns['max']:.0f} ns, allocations {r['allocations']}")
    print(f"\nwrote {json_path} and {md_path}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())

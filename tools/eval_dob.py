"""Measurements of the dob controller on the stiff-joint family of issue 21 (figures in the opening comment of cpp/include/flexjoint/dob.hpp).

Drives the C++ harness ``dob_eval`` (cpp/tests/dob_eval.cpp: the controller component of the core
against the independent plant of cpp/tests/joint_rig.hpp) until the C API carries the kind:

    python -m tools.eval_dob [--plants k400,k4000,horiz] [--harness PATH] [--quick]
           [--set key=value ...]       # harness keys, e.g. wc=12 wo=10

Scenarios per plant, 16 corners of the +-30 % box each, torque lag 1 ms and 2 samples of delay:
moves of 1 rad at the fastest degree-9 profile for 50 % of the torque limit (0 -> 1 -> 0 -> 1 -> 0,
2.5 s dwells) after idle starts of 0 / 3 / 10 / 60 s, without and with friction (motor viscous
0.5 N m s/rad, Coulomb 5 % of the limit, link viscous 0.1); the sine class (y_d = sin t) with
friction. Metrics: max |e| during the first move and the later ones, residual from 0.5 s after
each arrival to the next move, u HF RMS at rest (metrics.u_hf_rms's filter), saturated samples
after 0.5 s, theta_hat on a bound (% of samples), lost links.
"""
from __future__ import annotations

import argparse
import concurrent.futures as cf
import itertools
import math
import os
import subprocess
import sys
import tempfile

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "python", "tests"))
from verification.rig import Moves, RigParams, fastest_duration  # noqa: E402

PLANTS = {
    "k400": dict(I=0.8, J=0.4, K=400.0, Mgl=8.0, limit=20.0),
    "k4000": dict(I=0.8, J=0.4, K=4000.0, Mgl=8.0, limit=20.0),
    "horiz": dict(I=0.05, J=0.02, K=20.0, Mgl=0.0, limit=2.0),
}
DT = 1e-3


def default_harness() -> str:
    here = os.path.dirname(os.environ.get("FLEXJOINT_LIBRARY", ""))
    for c in (os.environ.get("FLEXJOINT_DOB_EVAL", ""), os.path.join(here, "cpp", "tests", "dob_eval")):
        if c and os.path.exists(c):
            return c
    raise SystemExit("eval_dob: the harness dob_eval is not built (cmake --build BUILD --target dob_eval; "
                     "set FLEXJOINT_DOB_EVAL=path)")


def friction_of(plant, on: bool) -> dict:
    if not on:
        return {}
    return dict(b2=0.5, Fc=0.05 * plant["limit"], b1=0.1)


def run(harness: str, yd: np.ndarray, keys: dict) -> np.ndarray:
    with tempfile.TemporaryDirectory() as tmp:
        ref, out = os.path.join(tmp, "ref.bin"), os.path.join(tmp, "out.bin")
        np.ascontiguousarray(yd, dtype="<f8").tofile(ref)
        args = [harness, ref, out] + [f"{k}={','.join(map(repr, v)) if isinstance(v, (list, tuple)) else v}"
                                      for k, v in keys.items()]
        subprocess.run(args, check=True)
        return np.fromfile(out, dtype="<f8").reshape(-1, 17)


def u_hf(u: np.ndarray, windows, wc: float = 20.0) -> float:
    from scipy import signal
    if not np.all(np.isfinite(u)):
        return math.nan
    sos = signal.butter(2, wc / (2 * math.pi), fs=1 / DT, output="sos")
    hf = u - signal.sosfiltfilt(sos, u)
    sel = np.zeros(len(u), bool)
    for a, b in windows:
        sel[int(a / DT):int(b / DT)] = True
    return float(np.sqrt(np.mean(hf[sel] ** 2))) if sel.any() else math.nan


def move_metrics(res: np.ndarray, yd: np.ndarray, ref: Moves, limit: float) -> dict:
    t = np.arange(len(yd)) * DT
    e = res[:, 0] - yd[:, 0]
    flags = res[:, 3]
    if not np.all(np.isfinite(e)):
        return dict(lost=True)
    moves = ref.moves()
    per_move = [float(np.max(np.abs(e[(t >= a) & (t < b)]))) for a, b, _ in moves]
    resid, rest = [], []
    for i, (a, b, _) in enumerate(moves):
        nxt = moves[i + 1][0] if i + 1 < len(moves) else t[-1]
        w = (t >= b + 0.5) & (t <= nxt)
        if w.any():
            resid.append(float(np.max(np.abs(e[w]))))
        if nxt - b > 1.5:
            rest.append((b + 0.5, nxt - 0.3))
    fl = flags.astype(np.int64)
    return dict(lost=bool(np.max(np.abs(e)) > 0.5 or np.any(fl & 1024)), first=per_move[0],
                later=max(per_move[1:]) if len(per_move) > 1 else math.nan, residual=max(resid),
                u_hf=u_hf(res[:, 2], rest), sat=int(np.sum((fl & 1)[t >= 0.5] != 0)),
                bound=100.0 * float(np.mean((fl & 2) != 0)), theta=res[-1, 4:10])


def moves_reference(plant, idle: float):
    rp = RigParams(I=plant["I"], J=plant["J"], K=plant["K"], Mgl=plant["Mgl"])
    T = fastest_duration(rp, 1.0, 0.5 * plant["limit"])
    ref = Moves(0.0, [1.0, 0.0, 1.0, 0.0], [T] * 4, [idle, 2.5, 2.5, 2.5, 3.0])
    n = int(round((idle + 4 * T + 10.5) / DT)) + 1
    yd = np.array([ref(k * DT) for k in range(n)])
    return ref, yd, T


def sine_reference(duration=20.0):
    t = np.arange(int(round(duration / DT)) + 1) * DT
    return np.stack([np.sin(t), np.cos(t), -np.sin(t), -np.cos(t), np.sin(t)], axis=1)


def corner_list(plant, unc=0.3):
    out = []
    for f in itertools.product([1 - unc, 1 + unc], repeat=4):
        out.append((f, [plant["I"] * f[0], plant["J"] * f[1], plant["K"] * f[2], plant["Mgl"] * f[3]]))
    return out


def evaluate(plant_name: str, harness: str, extra: dict, idles=(0.0, 3.0, 10.0, 60.0), workers=2,
             frictions=(False, True), sine=True, lag=1e-3, delay=2):
    plant = PLANTS[plant_name]
    base = dict(model=[plant[k] for k in ("I", "J", "K", "Mgl")], limit=plant["limit"], lag=lag, delay=delay)
    base.update(extra)
    rows = []
    jobs = []
    with cf.ThreadPoolExecutor(workers) as ex:
        for fric in frictions:
            for idle in idles:
                ref, yd, T = moves_reference(plant, idle)
                for f, truth in corner_list(plant):
                    keys = dict(base, truth=truth, **friction_of(plant, fric))
                    jobs.append((("moves", fric, idle, f), ex.submit(run, harness, yd, keys), ref, yd))
        if sine:
            yd_s = sine_reference()
            for f, truth in corner_list(plant):
                keys = dict(base, truth=truth, **friction_of(plant, True))
                jobs.append((("sine", True, 0.0, f), ex.submit(run, harness, yd_s, keys), None, yd_s))
        for tag, fut, ref, yd in jobs:
            res = fut.result()
            if tag[0] == "moves":
                m = move_metrics(res, yd, ref, plant["limit"])
            else:
                t = np.arange(len(yd)) * DT
                e = res[:, 0] - yd[:, 0]
                m = dict(lost=bool(not np.all(np.isfinite(e)) or np.max(np.abs(e)) > 0.5),
                         after3=float(np.max(np.abs(e[t >= 3.0]))), bound=100.0 * float(np.mean(
                             (res[:, 3].astype(np.int64) & 2) != 0)), u_hf=u_hf(res[:, 2], [(10.0, 19.5)]))
            rows.append((tag, m))
    return rows


def summarize(plant_name, rows):
    lines = []
    groups = {}
    for (kind, fric, idle, f), m in rows:
        groups.setdefault((kind, fric, idle), []).append((f, m))
    for (kind, fric, idle), ms in groups.items():
        lost = sum(1 for _, m in ms if m.get("lost"))
        if kind == "moves":
            ok = [(f, m) for f, m in ms if not m.get("lost")]

            def worst(key):
                vals = [(m[key], f) for f, m in ok if isinstance(m.get(key), float) and math.isfinite(m[key])]
                return max(vals) if vals else (math.nan, None)
            w = {k: worst(k) for k in ("first", "later", "residual", "u_hf", "bound")}
            sat = max((m["sat"] for _, m in ok), default=0)
            lines.append(f"{plant_name:6s} moves idle={idle:4.0f}s friction={'on ' if fric else 'off'} "
                         f"first {w['first'][0]:.4f} later {w['later'][0]:.4f} resid {w['residual'][0]:.2e} "
                         f"uHF {w['u_hf'][0]:.4f} sat {sat} bound {w['bound'][0]:.1f}% lost {lost}/16"
                         f"   (worst first at {w['first'][1]})")
        else:
            a3 = max((m["after3"], f) for f, m in ms if not m.get("lost")) if lost < len(ms) else (math.nan, None)
            bd = max(m["bound"] for _, m in ms)
            uh = max(m["u_hf"] for _, m in ms)
            lines.append(f"{plant_name:6s} sine  friction=on  max|e| after 3 s {a3[0]:.4f} (at {a3[1]}) uHF {uh:.4f} "
                         f"bound {bd:.1f}% lost {lost}/16")
    return lines


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--plants", default="k400,k4000,horiz")
    ap.add_argument("--harness", default=None)
    ap.add_argument("--quick", action="store_true", help="idle 0 and 3 s only, no 60 s runs")
    ap.add_argument("--no-sine", action="store_true")
    ap.add_argument("--friction", choices=["both", "on", "off"], default="both")
    ap.add_argument("--lag", type=float, default=1e-3)
    ap.add_argument("--delay", type=int, default=2)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = ap.parse_args(argv)
    harness = args.harness or default_harness()
    extra = {}
    for kv in args.set:
        k, v = kv.split("=", 1)
        extra[k] = v
    idles = (0.0, 3.0) if args.quick else (0.0, 3.0, 10.0, 60.0)
    fr = {"both": (False, True), "on": (True,), "off": (False,)}[args.friction]
    for name in args.plants.split(","):
        rows = evaluate(name, harness, extra, idles=idles, frictions=fr, sine=not args.no_sine, lag=args.lag,
                        delay=args.delay)
        for line in summarize(name, rows):
            print(line, flush=True)


if __name__ == "__main__":
    sys.exit(main())

"""Trajectory generator (reference.kind = "moves" / "samples"): an independent NumPy/SciPy
reference of cpp/include/flexjoint/trajectory.hpp, written from the equations, not from the C++.

Moves. From ``start``, after ``initial_hold`` seconds, each move goes from the previous
position y0 to its target y1 in T seconds and then holds ``dwell`` seconds::

    y(t) = y0 + (y1 - y0) p(s),  s = (t - t_start) / T,
    p(s) = 126 s^5 - 420 s^6 + 540 s^7 - 315 s^8 + 70 s^9

(p(0) = 0, p(1) = 1, p' .. p'''' = 0 at both ends). Here p is a NumPy polynomial in s on
[0, 1] (the C++ uses the centred variable sigma = 2 s - 1); its peak derivatives come from
the roots of the next derivative.

Duration: the shortest T with |y'| <= v_max, |y''| <= a_max, |y'''| <= j_max and
T >= the move's own duration (closed form from the peaks), then the torque check on the
nominal plant of eq. (1), inverse dynamics written through the motor angle::

    q2 = y + (I y'' + Mgl sin y) / K
    q2'' = y'' + (I y'''' + Mgl (cos y y'' - sin y y'^2)) / K
    u = J q2'' + K (q2 - y)

with the limit L = torque_fraction x torque_limit. Here the stretched duration is found by
a different method than the C++ (which solves a quadratic in 1/T^2 per point of s): from a
duration that fits, T is lowered geometrically until the peak torque (a dense grid of s
refined by scipy's bounded scalar minimizer) exceeds L, and the crossing peak(T) = L is
then found by brentq.

Samples. A quintic interpolating spline (scipy ``make_interp_spline(k=5)``: C^4) of
(t, y) data, converted from scipy's PPoly (local powers of t - t_i) to the C++ segment
layout (powers of sigma = 2 (t - t_i)/T_i - 1), evaluated by scipy for comparison.

``write_fixture(path)`` writes ``cpp/tests/data/trajectory_reference.inc``: these cases and
their numbers as C++ arrays, read by ``cpp/tests/test_trajectory.cpp``;
``python/tests/test_trajectory.py`` checks that the committed file is what this module
computes now.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.polynomial import Polynomial
from scipy.interpolate import PPoly, make_interp_spline
from scipy.optimize import brentq, minimize_scalar

PROFILE = Polynomial([0, 0, 0, 0, 0, 126, -420, 540, -315, 70])
"""p(s) on [0, 1]."""

PROFILE_DERIVS = [PROFILE] + [PROFILE.deriv(m) for m in range(1, 6)]
"""p, p', ..., p^(5)."""

FEASIBILITY = {"off": 0, "error": 1, "stretch": 2}


def profile_derivatives(s, order: int = 4) -> np.ndarray:
    """[p(s), p'(s), ..., p^(order)(s)] (rows), s scalar or array."""
    s = np.asarray(s, dtype=float)
    return np.array([PROFILE_DERIVS[m](s) for m in range(order + 1)])


def profile_peaks() -> np.ndarray:
    """max over [0, 1] of |p^(m)|, m = 0..4: at the real roots of p^(m+1) in [0, 1] or the ends."""
    peaks = []
    for m in range(5):
        d = PROFILE.deriv(m) if m else PROFILE
        crit = [r.real for r in d.deriv().roots() if abs(r.imag) < 1e-9 and -1e-12 <= r.real <= 1 + 1e-12]
        pts = np.clip(np.array(crit + [0.0, 1.0]), 0.0, 1.0)
        # polish each critical point by Newton on p^(m+1)
        d1, d2 = d.deriv(), d.deriv(2)
        for _ in range(5):
            step = np.where(np.abs(d2(pts)) > 0, d1(pts) / np.where(d2(pts) == 0, 1, d2(pts)), 0.0)
            pts = np.clip(pts - step, 0.0, 1.0)
        peaks.append(float(np.max(np.abs(d(pts)))))
    return np.array(peaks)


def flatness_torque(y: np.ndarray, plant: dict) -> np.ndarray:
    """u of eq. (1) along y (rows y, y', y'', y''', y''''), through q2 (module docstring)."""
    I, J, K, Mgl = plant["I"], plant["J"], plant["K"], plant["Mgl"]
    y0, y1, y2, _, y4 = y
    q2 = y0 + (I * y2 + Mgl * np.sin(y0)) / K
    q2dd = y2 + (I * y4 + Mgl * (np.cos(y0) * y2 - np.sin(y0) * y1 ** 2)) / K
    return J * q2dd + K * (q2 - y0)


def move_derivatives(s, y0: float, delta: float, T: float) -> np.ndarray:
    """y^(0..4) of one move at normalized time s."""
    p = profile_derivatives(s)
    scale = np.array([1.0, 1 / T, 1 / T ** 2, 1 / T ** 3, 1 / T ** 4]).reshape(-1, *([1] * np.ndim(s)))
    out = delta * p * scale
    out[0] = y0 + delta * p[0]
    return out


def peak_torque(y0: float, delta: float, T: float, plant: dict, n: int = 4001) -> tuple[float, float]:
    """(max over the move of |u|, s where): dense grid, then a bounded scalar search around the best points."""
    s = np.linspace(0.0, 1.0, n)
    u = np.abs(flatness_torque(move_derivatives(s, y0, delta, T), plant))
    best, best_s = float(u.max()), float(s[u.argmax()])
    # refine the largest few local maxima
    interior = np.flatnonzero((u[1:-1] >= u[:-2]) & (u[1:-1] >= u[2:])) + 1
    cands = sorted(set(interior.tolist()) | {0, n - 1}, key=lambda i: -u[i])[:4]
    h = 1.0 / (n - 1)
    for i in cands:
        lo, hi = max(0.0, s[i] - h), min(1.0, s[i] + h)
        r = minimize_scalar(lambda x: -abs(float(flatness_torque(move_derivatives(x, y0, delta, T), plant))),
                            bounds=(lo, hi), method="bounded", options={"xatol": 1e-14})
        if -r.fun > best:
            best, best_s = float(-r.fun), float(r.x)
    return best, best_s


def torque_duration(y0: float, delta: float, plant: dict, limit: float, t_start: float = 1.0) -> float:
    """The duration at which the peak torque crosses the limit, coming from slow moves (module docstring)."""
    T = max(t_start, 1e-3)
    while peak_torque(y0, delta, T, plant)[0] > limit:  # find a duration that fits
        T *= 2.0
        if T > 1e6:
            raise ValueError("no duration fits")
    hi = T
    while True:  # lower it until it does not fit
        lo = hi * 0.97
        if peak_torque(y0, delta, lo, plant)[0] > limit:
            break
        hi = lo
    return brentq(lambda T_: peak_torque(y0, delta, T_, plant)[0] - limit, lo, hi, xtol=1e-15, rtol=1e-14)


@dataclass
class MovesCase:
    name: str
    plant: dict
    start: float
    initial_hold: float
    moves: list  # (target, dwell, duration)
    max_velocity: float = math.inf
    max_acceleration: float = math.inf
    max_jerk: float = math.inf
    torque_limit: float = math.inf
    torque_fraction: float = 1.0
    feasibility: str = "off"
    durations: list = field(default_factory=list)
    peak_torques: list = field(default_factory=list)
    error_move: int = -1  # feasibility = error: the move refused (-1: none)


def plan(case: MovesCase, peaks: np.ndarray | None = None) -> MovesCase:
    """Fills case.durations and case.peak_torques (or case.error_move)."""
    peaks = profile_peaks() if peaks is None else peaks
    limit = case.torque_fraction * case.torque_limit
    check = case.feasibility != "off" and math.isfinite(case.torque_limit)
    y_prev = case.start
    case.durations, case.peak_torques = [], []
    for i, (target, _dwell, dur) in enumerate(case.moves):
        delta = target - y_prev
        T = dur
        if delta != 0:
            T = max(dur, abs(delta) * peaks[1] / case.max_velocity, math.sqrt(abs(delta) * peaks[2] / case.max_acceleration),
                    (abs(delta) * peaks[3] / case.max_jerk) ** (1 / 3))
            if check:
                fits = T > 0 and peak_torque(y_prev, delta, T, case.plant)[0] <= limit
                if not fits:
                    if case.feasibility == "error":
                        case.error_move = i
                        case.durations.append(T)
                        case.peak_torques.append(peak_torque(y_prev, delta, T, case.plant)[0])
                        return case
                    T = max(T, torque_duration(y_prev, delta, case.plant, limit, t_start=max(T, 0.5)))
            case.peak_torques.append(peak_torque(y_prev, delta, T, case.plant)[0])
        else:
            case.peak_torques.append(abs(case.plant["Mgl"] * math.sin(y_prev)))
        case.durations.append(T)
        y_prev = target
    return case


def evaluate_moves(case: MovesCase, t) -> np.ndarray:
    """y^(0..4) (rows) at the times t of a planned case: holds, moves, then the last value."""
    t = np.atleast_1d(np.asarray(t, dtype=float))
    out = np.zeros((5, t.size))
    out[0] = case.start
    t_now, y_prev = case.initial_hold, case.start
    for (target, dwell, _), T in zip(case.moves, case.durations):
        if T > 0 and target != y_prev:
            inside = (t >= t_now) & (t < t_now + T)
            out[:, inside] = move_derivatives((t[inside] - t_now) / T, y_prev, target - y_prev, T)
        after = t >= t_now + T
        out[0, after] = target
        out[1:, after] = 0.0
        t_now += T + dwell
        y_prev = target
    return out


def spline_segments(t: np.ndarray, y: np.ndarray):
    """Quintic interpolating spline of (t, y) (C^4): (breaks, local coefficients ascending in
    t - t_i with shape (n, 6), sigma-basis coefficients (n, 6), the BSpline)."""
    bs = make_interp_spline(t, y, k=5)
    pp = PPoly.from_spline(bs)
    keep = np.flatnonzero(np.diff(pp.x) > 0)  # PPoly repeats the end knots
    breaks = np.concatenate([pp.x[keep], [pp.x[keep[-1] + 1]]])
    local = pp.c[::-1, keep].T  # ascending powers of (t - t_i)
    sigma = np.empty_like(local)
    for i in range(local.shape[0]):
        h = 0.5 * (breaks[i + 1] - breaks[i])
        # t - t_i = h (sigma + 1): compose the local polynomial with h (sigma + 1)
        coef = Polynomial(local[i])(Polynomial([h, h])).coef
        sigma[i] = 0.0
        sigma[i, :min(6, coef.size)] = coef[:6]
    return breaks, local, sigma, bs


def _fmt(x: float) -> str:
    if math.isinf(x):
        return "kInf" if x > 0 else "-kInf"
    return repr(float(x))


def _array(name: str, values) -> str:
    vals = [_fmt(v) for v in np.ravel(values)]
    lines = [", ".join(vals[i:i + 4]) for i in range(0, len(vals), 4)]
    return f"inline const double {name}[] = {{\n    " + ",\n    ".join(lines) + "};\n"


PAPER = dict(I=1.0, J=1.0, K=40.0, Mgl=5.0)
STIFF = dict(I=0.8, J=0.4, K=400.0, Mgl=8.0)
HORIZONTAL = dict(I=0.05, J=0.02, K=20.0, Mgl=0.0)


def fixture_cases() -> list[MovesCase]:
    """The cases of the fixture: each limit active somewhere, torque stretch on three plants, a refusal."""
    return [
        MovesCase("kinematic_paper", PAPER, 0.2, 3.0, [(1.0, 1.0, 0.0), (-0.5, 0.5, 0.0), (-0.3, 0.2, 0.0), (1.2, 0.0, 2.5)],
                  max_velocity=1.5, max_acceleration=4.0, max_jerk=40.0),
        MovesCase("stretch_paper", PAPER, 0.0, 0.5, [(1.0, 1.0, 0.0), (0.0, 0.5, 0.0), (0.7, 0.3, 0.0)],
                  torque_limit=20.0, torque_fraction=0.5, feasibility="stretch"),
        MovesCase("stretch_stiff", STIFF, 0.0, 0.0, [(1.0, 0.5, 0.0), (-0.4, 0.5, 0.0), (0.6, 0.0, 0.0)],
                  max_velocity=4.0, torque_limit=20.0, torque_fraction=0.5, feasibility="stretch"),
        MovesCase("stretch_horizontal", HORIZONTAL, 0.0, 1.0, [(1.0, 0.5, 0.0), (-1.0, 0.5, 0.0)],
                  max_acceleration=50.0, torque_limit=2.0, torque_fraction=0.5, feasibility="stretch"),
        MovesCase("error_paper", PAPER, 0.0, 0.0, [(0.5, 0.2, 2.0), (1.0, 0.0, 0.5)],
                  torque_limit=20.0, torque_fraction=0.5, feasibility="error"),
    ]


def sample_times(case: MovesCase) -> np.ndarray:
    """Times at which the fixture compares: a grid, every break and 1e-7 s either side of it."""
    ends = [0.0, case.initial_hold]
    t_now = case.initial_hold
    for (_, dwell, _), T in zip(case.moves, case.durations):
        t_now += T
        ends.append(t_now)
        t_now += dwell
        ends.append(t_now)
    t_end = t_now + 0.5
    grid = np.linspace(0.0, t_end, 81)
    b = np.array(ends)
    return np.unique(np.concatenate([grid, b, b + 1e-7, np.clip(b - 1e-7, 0, None)]))


def samples_case():
    """A spline of y = 0.6 sin(1.3 t) + 0.2 sin(3.1 t + 0.4) sampled every 50 ms over [0, 3] s."""
    t = np.linspace(0.0, 3.0, 61)
    y = 0.6 * np.sin(1.3 * t) + 0.2 * np.sin(3.1 * t + 0.4)
    breaks, local, sigma, bs = spline_segments(t, y)
    tq = np.unique(np.concatenate([np.linspace(-0.2, 3.3, 41), breaks[1:-1] + 1e-9]))
    inside = np.clip(tq, breaks[0], breaks[-1])
    vals = np.array([bs(inside, nu=m) for m in range(5)])
    vals[1:, (tq < breaks[0]) | (tq >= breaks[-1])] = 0.0
    vals[0, tq < breaks[0]] = bs(breaks[0])
    vals[0, tq >= breaks[-1]] = bs(breaks[-1])
    return breaks, local, sigma, tq, vals


def fixture_text() -> str:
    peaks = profile_peaks()
    out = ["// Generated by python/tests/verification/trajectory.py (write_fixture): the NumPy",
           "// reference's numbers for cpp/tests/test_trajectory.cpp. Do not edit; regenerate with",
           "//   PYTHONPATH=python/tests python -m verification.trajectory --write-fixture cpp/tests/data/trajectory_reference.inc",
           "// (python/tests/test_trajectory.py fails when this file and the reference disagree).",
           "#pragma once", "#include <limits>", "namespace traj_fixture {",
           "inline constexpr double kInf = std::numeric_limits<double>::infinity();",
           _array("kProfilePeaks", peaks)]
    rows = []
    for c in fixture_cases():
        plan(c, peaks)
        tag = c.name
        n = len(c.moves)
        out.append(_array(f"k_{tag}_targets", [m[0] for m in c.moves]))
        out.append(_array(f"k_{tag}_dwells", [m[1] for m in c.moves]))
        out.append(_array(f"k_{tag}_min_durations", [m[2] for m in c.moves]))
        out.append(_array(f"k_{tag}_durations", c.durations))
        out.append(_array(f"k_{tag}_peak_torques", c.peak_torques))
        if c.error_move < 0:
            t = sample_times(c)
            y = evaluate_moves(c, t)
            out.append(_array(f"k_{tag}_t", t))
            out.append(_array(f"k_{tag}_y", y.T))
            n_t, tp, yp = len(t), f"k_{tag}_t", f"k_{tag}_y"
        else:
            n_t, tp, yp = 0, "nullptr", "nullptr"
        p = c.plant
        rows.append(f'  {{"{tag}", {{{_fmt(p["I"])}, {_fmt(p["J"])}, {_fmt(p["K"])}, {_fmt(p["Mgl"])}}}, '
                    f'{_fmt(c.start)}, {_fmt(c.initial_hold)}, {n}, k_{tag}_targets, k_{tag}_dwells, '
                    f'k_{tag}_min_durations, {_fmt(c.max_velocity)}, {_fmt(c.max_acceleration)}, '
                    f'{_fmt(c.max_jerk)}, {_fmt(c.torque_limit)}, {_fmt(c.torque_fraction)}, '
                    f'{FEASIBILITY[c.feasibility]}, k_{tag}_durations, k_{tag}_peak_torques, {c.error_move}, '
                    f'{n_t}, {tp}, {yp}}},')
    out.append("struct MovesCase {\n  const char* name;\n  double plant[4];  // I, J, K, Mgl\n"
               "  double start, initial_hold;\n  int n_moves;\n  const double *targets, *dwells, *min_durations;\n"
               "  double max_velocity, max_acceleration, max_jerk, torque_limit, torque_fraction;\n"
               "  int feasibility;  // 0 off, 1 error, 2 stretch\n  const double *durations, *peak_torques;\n"
               "  int error_move;\n  int n_times;\n  const double *t, *y;  // y: n_times x 5\n};")
    out.append("inline const MovesCase kMovesCases[] = {\n" + "\n".join(rows) + "\n};")
    breaks, local, sigma, tq, vals = samples_case()
    out.append(_array("kSplineBreaks", breaks))
    out.append(_array("kSplineLocal", local))
    out.append(_array("kSplineSigma", sigma))
    out.append(_array("kSplineT", tq))
    out.append(_array("kSplineY", vals.T))
    out.append(f"inline constexpr int kSplineSegments = {local.shape[0]};")
    out.append(f"inline constexpr int kSplineTimes = {tq.size};")
    out.append("}  // namespace traj_fixture")
    return "\n".join(out) + "\n"


def write_fixture(path) -> None:
    with open(path, "w", encoding="utf-8") as f:
        f.write(fixture_text())


def compare_profiles() -> list[dict]:
    """Rest-to-rest shapes compared (docs/trajectories.md): smoothness at the ends, and the
    duration each needs under one limit relative to the time-optimal profile of that limit
    (|y'| <= v: T = D/v; |y''| <= a: bang-bang, T = 2 sqrt(D/a); |y'''| <= j: T = (32 D/j)^(1/3))."""
    shapes = {
        "quintic (C2)": Polynomial([0, 0, 0, 10, -15, 6]),
        "degree 7 (C3)": Polynomial([0, 0, 0, 0, 35, -84, 70, -20]),
        "degree 9 (C4)": PROFILE,
        "degree 11 (C5)": Polynomial([0, 0, 0, 0, 0, 0, 462, -1980, 3465, -3080, 1386, -252]),
    }
    s = np.linspace(0, 1, 200001)
    rows = []
    for name, p in shapes.items():
        pk = [float(np.max(np.abs(p.deriv(m)(s)))) for m in range(1, 5)]
        jump4 = abs(float(p.deriv(4)(0.0)))
        rows.append({"shape": name, "v": pk[0], "a": pk[1], "j": pk[2], "snap": pk[3],
                     "T_v": pk[0], "T_a": math.sqrt(pk[1]) / 2.0, "T_j": (pk[2] / 32.0) ** (1 / 3),
                     "snap_at_ends": jump4})
    # C-infinity smooth step: p = f(s) / (f(s) + f(1 - s)), f = exp(-1/s)
    def smooth(x):
        x = np.clip(x, 1e-12, 1 - 1e-12)
        f, g = np.exp(-1 / x), np.exp(-1 / (1 - x))
        return f / (f + g)
    xs = np.linspace(0, 1, 20001)
    d = [smooth(xs)]
    for _ in range(4):
        d.append(np.gradient(d[-1], xs[1] - xs[0]))
    pk = [float(np.max(np.abs(d[m][50:-50]))) for m in range(1, 5)]
    rows.append({"shape": "exp(-1/s) smooth step (C-inf)", "v": pk[0], "a": pk[1], "j": pk[2], "snap": pk[3],
                 "T_v": pk[0], "T_a": math.sqrt(pk[1]) / 2.0, "T_j": (pk[2] / 32.0) ** (1 / 3), "snap_at_ends": 0.0})
    return rows


def main(argv=None) -> int:
    import argparse
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write-fixture", metavar="PATH")
    ap.add_argument("--compare-profiles", action="store_true")
    a = ap.parse_args(argv)
    if a.write_fixture:
        write_fixture(a.write_fixture)
    if a.compare_profiles:
        for r in compare_profiles():
            print(f"{r['shape']:32s} max|p'| {r['v']:8.4f} max|p''| {r['a']:8.3f} max|p'''| {r['j']:9.2f} "
                  f"max|p''''| {r['snap']:10.1f}  T/T_opt: v {r['T_v']:.3f} a {r['T_a']:.3f} j {r['T_j']:.3f}  "
                  f"|p''''(0)| {r['snap_at_ends']:.0f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

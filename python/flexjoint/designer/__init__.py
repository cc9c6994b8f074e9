"""`flexjoint.design`: from a joint's I, J, K, Mgl (with the uncertainty, the sensor, the torque limit,
the sample period and the friction) to a complete, checked controller configuration.

>>> import flexjoint
>>> d = flexjoint.design(0.8, 0.4, 4000.0, 8.0, check=False)
>>> d.kind, d.config.data["controller"]["dob"]["bandwidth"]      # doctest: +SKIP
('dob', 26.379...)
>>> d.save("my_joint.toml")                                        # doctest: +SKIP

The rules (which kind, which gains, from which scale) are in `rules.py` and docs/design.md; the check
(a sweep of the designed controller over the uncertainty box, the friction levels given, an idle start
and a 1 rad move, against a plant of its own) in `check.py`.
"""
from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping

from ..config import Config, ConfigError
from . import rules

__all__ = ["design", "Design", "FRICTION_KEYS", "TARGETS"]

FRICTION_KEYS = ("motor_viscous_friction", "motor_coulomb_friction", "link_viscous_friction",
                 "transmission_damping")
KINDS = ("auto", "aof", "dob")

# The issue's targets (issue 21, "Targets"); u_hf is relative to the torque limit
TARGETS = {"max_e_move": 0.01, "residual": 1e-3, "u_hf": rules.UHF_TARGET, "on_bound": 0.05, "saturated": 0}


@dataclass
class Design:
    """The result of `design`: `config` (a complete `Config`), the chosen `kind`, the plant's `scales`, the
    `reasons` for the kind and gains (one sentence each), the check's `figures` (a `check.CheckResult`,
    or None with check=False) and `unmet`: one line per target the check found unmet (empty: all met)."""
    config: Config
    kind: str
    scales: dict
    reasons: list = field(default_factory=list)
    figures: object = None
    unmet: list = field(default_factory=list)
    source: dict = field(default_factory=dict, repr=False)   # the keys design set (what the TOML holds)

    @property
    def ok(self) -> bool:
        return not self.unmet

    def to_toml(self) -> str:
        return _toml(self.source, self)

    def save(self, path) -> Path:
        from .._io import atomic_write
        text = self.to_toml().encode()
        return atomic_write(Path(path), lambda fh: fh.write(text))

    def table(self) -> str:
        return _table(self)


def _number(name: str, v, *, positive=True, allow_zero=False) -> float:
    if isinstance(v, bool) or not isinstance(v, numbers.Real):
        raise ConfigError(f"design: {name} must be a number, got {v!r}")
    v = float(v)
    if not math.isfinite(v) or (v < 0 if allow_zero else v <= 0) and positive:
        raise ConfigError(f"design: {name} must be finite and {'>= 0' if allow_zero else '> 0'}, got {v!r}")
    return v


def _frictions(friction) -> list[dict]:
    if friction is None:
        return []
    levels = [friction] if isinstance(friction, Mapping) else list(friction)
    out = []
    for f in levels:
        if not isinstance(f, Mapping):
            raise ConfigError(f"design: friction must be a mapping of {', '.join(FRICTION_KEYS)} "
                              f"(or a list of them), got {f!r}")
        g = {}
        for k, v in f.items():
            key = k[len("plant."):] if isinstance(k, str) and k.startswith("plant.") else k
            if key not in FRICTION_KEYS:
                raise ConfigError(f"design: unknown friction key {k!r} (known: {', '.join(FRICTION_KEYS)})")
            g[key] = _number(f"friction {key}", v, allow_zero=True)
        out.append(g)
    return out


RANGE_KEYS = ("I", "J", "K", "Mgl")
DEFAULT_UNCERTAINTY = 0.3


def _ranges(ranges, nominal: dict) -> dict:
    """parameter_ranges {I: [lo, hi], J, K, Mgl} checked against the nominal plant: each a pair of finite
    numbers with lo <= nominal <= hi, lo > 0 for I, J, K and lo >= 0 for Mgl (the library's rule)."""
    if not isinstance(ranges, Mapping):
        raise ConfigError(f"design: parameter_ranges must be a mapping {{I: [lo, hi], J, K, Mgl}}, got {ranges!r}")
    unknown = [k for k in ranges if k not in RANGE_KEYS]
    if unknown:
        raise ConfigError(f"design: parameter_ranges: unknown parameter {unknown[0]!r} "
                          f"(known: {', '.join(RANGE_KEYS)})")
    missing = [k for k in RANGE_KEYS if k not in ranges]
    if missing:
        raise ConfigError(f"design: parameter_ranges: {missing[0]} is missing (need [lo, hi] for each of "
                          f"{', '.join(RANGE_KEYS)})")
    out = {}
    for k in RANGE_KEYS:
        r = ranges[k]
        if isinstance(r, (str, bytes, Mapping)) or not hasattr(r, "__len__") or len(r) != 2 \
                or any(isinstance(v, bool) or not isinstance(v, numbers.Real) or not math.isfinite(v) for v in r):
            raise ConfigError(f"design: parameter_ranges.{k} must be [lo, hi] (two finite numbers), got {r!r}")
        lo, hi = float(r[0]), float(r[1])
        if k == "Mgl" and lo < 0 or k != "Mgl" and lo <= 0:
            raise ConfigError(f"design: parameter_ranges.{k}: lo must be {'>= 0' if k == 'Mgl' else '> 0'}, "
                              f"got [{lo!r}, {hi!r}]")
        if not lo <= nominal[k] <= hi:
            raise ConfigError(f"design: parameter_ranges.{k} = [{lo!r}, {hi!r}] must hold the nominal "
                              f"{k} = {nominal[k]!r} (lo <= nominal <= hi)")
        out[k] = [lo, hi]
    return out


def _box_words(b: dict, nominal: dict) -> str:
    """'I -2.1/+2.0 %, J ..., ...' (relative to the nominal; 'abs' where the nominal is 0)."""
    parts = []
    for k in RANGE_KEYS:
        lo, hi = b[k]
        v = nominal[k]
        parts.append(f"{k} {100 * (lo / v - 1):+.3g}/{100 * (hi / v - 1):+.3g} %" if v > 0
                     else f"{k} [{lo:.3g}, {hi:.3g}]")
    return ", ".join(parts)


def design(I, J, K, Mgl, *, uncertainty=None, parameter_ranges=None, encoder_counts_per_rev=65536,
           measurement_noise_std=1e-4, torque_limit=20.0, dt=0.001, kind="auto", friction=None, check=True,
           n_random=8, progress=None) -> Design:
    """A complete configuration for the joint (I, J, K, Mgl) and its check (docs/design.md).

    uncertainty: relative half-width of `controller.parameter_ranges` (0 <= u < 1; default 0.3);
    parameter_ranges: instead, a per-parameter box {I: [lo, hi], J, K, Mgl} holding the nominal (the
    format `flexjoint identify` writes from its 95 % intervals); not both. friction: a mapping
    (or a list of mappings, one friction level each) of FRICTION_KEYS; kind: "auto" (the rule of
    docs/design.md), "aof" or "dob". Bad input raises ConfigError (nothing is simulated)."""
    I, J, K = (_number(n, v) for n, v in (("I", I), ("J", J), ("K", K)))
    Mgl = _number("Mgl", Mgl, allow_zero=True)
    if parameter_ranges is not None and uncertainty is not None:
        raise ConfigError("design: give either uncertainty or parameter_ranges, not both")
    if parameter_ranges is None:
        u = _number("uncertainty", DEFAULT_UNCERTAINTY if uncertainty is None else uncertainty, allow_zero=True)
        if u >= 1.0:
            raise ConfigError(f"design: uncertainty must be < 1 (a relative half-width), got {u!r}")
        ranges = None
    else:
        ranges = _ranges(parameter_ranges, dict(I=I, J=J, K=K, Mgl=Mgl))
        u = None
    limit = _number("torque_limit", torque_limit)
    dt = _number("dt", dt)
    noise = _number("measurement_noise_std", measurement_noise_std, allow_zero=True)
    if isinstance(encoder_counts_per_rev, bool) or not isinstance(encoder_counts_per_rev, numbers.Integral) \
            or not 0 <= encoder_counts_per_rev <= 2 ** 31 - 1:
        raise ConfigError(f"design: encoder_counts_per_rev must be an integer >= 0 (0: no quantizer), "
                          f"got {encoder_counts_per_rev!r}")
    counts = int(encoder_counts_per_rev)
    if kind not in KINDS:
        raise ConfigError(f"design: kind must be one of {', '.join(KINDS)}, got {kind!r}")
    frictions = _frictions(friction)

    bx = rules.box(I, J, K, Mgl, u) if ranges is None else ranges
    w_r, w_rmin, w_rmax = rules.resonances(I, J, K, Mgl, u) if ranges is None else \
        rules.resonances_of_box(I, J, K, Mgl, ranges)
    T_move = rules.fastest_move(I, J, K, Mgl, 0.5 * limit)
    w_move = 2 * math.pi / T_move if math.isfinite(T_move) else math.nan
    sigma = rules.noise_sigma(counts, noise)
    w_nyq = math.pi / dt
    scales = dict(resonance=w_r, resonance_min=w_rmin, resonance_max=w_rmax, move_time=T_move,
                  move_bandwidth=w_move, noise_sigma=sigma, nyquist=w_nyq, gravity=Mgl, torque_limit=limit)
    box_name = f"+-{100 * u:.0f} % box" if ranges is None else \
        f"box of parameter_ranges ({_box_words(ranges, dict(I=I, J=J, K=K, Mgl=Mgl))})"
    reasons = [f"resonance sqrt(K (1/I + 1/J)) = {w_r:.4g} rad/s, over the {box_name} "
               f"{w_rmin:.4g}-{w_rmax:.4g} rad/s; fastest 1 rad move for 50 % of the limit {T_move:.4g} s "
               f"(w_move = 2 pi / T = {w_move:.4g} rad/s); noise {sigma:.3g} rad; pi/dt = {w_nyq:.4g} rad/s"]
    pre_unmet = []
    if not math.isfinite(T_move):
        pre_unmet.append(f"gravity Mgl = {Mgl:g} N m needs more than 50 % of the torque limit {limit:g} N m: "
                         "no 1 rad move fits")
    if w_rmax >= w_nyq:
        pre_unmet.append(f"the highest resonance {w_rmax:.4g} rad/s over the box is above pi/dt = {w_nyq:.4g} "
                         f"rad/s: the sampled loop cannot see the elastic mode; needs dt < {math.pi / w_rmax:.3g} s")
    chosen = kind
    if kind == "auto":
        chosen = rules.choose_kind(w_rmin, w_move if math.isfinite(w_move) else math.inf)
        reasons.append(f"kind {chosen}: the lowest resonance {w_rmin:.4g} rad/s is "
                       f"{'at least' if chosen == 'dob' else 'below'} {rules.AUTO_RATIO:g} x w_move = "
                       f"{rules.AUTO_RATIO * w_move:.4g} rad/s"
                       + (" (the elastic mode lies above the motion: a rigid-body loop with a damped mode, dob)"
                          if chosen == "dob" else " (the elastic mode is inside the motion's band: the "
                          "flatness-based adaptive output feedback, aof)"))
    else:
        reasons.append(f"kind {chosen}: as asked")

    data = {
        "simulation": {"duration": 20.0, "dt": dt},
        "plant": {"I": I, "J": J, "K": K, "Mgl": Mgl, "x0": [0.0, 0.0, 0.0, 0.0],
                  "encoder_counts_per_rev": counts, "measurement_noise_std": noise, "noise_seed": 1},
        # the sine class of the control issue (y_d = sin t); simulate --config runs it
        "reference": {"amplitudes": [1.0], "frequencies": [1.0], "phases": [0.0], "transition_time": 0.3},
        "controller": {"kind": chosen, "torque_limit": limit, "theta0": rules.theta_of(I, J, K, Mgl),
                       "parameter_ranges": bx},
    }
    # measurement_step_bound: the fastest motion the torque limit allows (the 1 rad move at 100 % of
    # the limit) over one sample, plus 6 sigma of the noise and one count, x 4
    T_full = rules.fastest_move(I, J, K, Mgl, limit)
    v_max = 2.461 / T_full if math.isfinite(T_full) else 0.0   # peak velocity of the degree-9 move: 2.461 / T
    q = 2 * math.pi / counts if counts else 0.0
    step_bound = 4.0 * (v_max * dt + 6.0 * noise + q)
    if step_bound > 0:
        data["controller"]["max_measurement_step"] = step_bound
        reasons.append(f"max_measurement_step {step_bound:.3g} rad = 4 x (peak velocity {v_max:.3g} rad/s of the "
                       f"fastest move x dt + 6 sigma + one count)")
    if chosen == "dob":
        data["controller"]["dob"] = _dob_gains(I, J, K, Mgl, u, sigma, limit, w_rmin, w_nyq, frictions, reasons,
                                               dt, scales, ranges)
    else:
        data["controller"]["aof"] = _aof_gains(I, J, K, Mgl, limit, w_nyq, reasons)
    try:
        cfg = Config(data)
    except ConfigError as exc:   # a rule produced a key out of its range: a plant the rules cannot serve
        pre_unmet.append(f"the rules give an invalid configuration for this plant ({exc})")
        cfg = None
    d = Design(config=cfg, kind=chosen, scales=scales, reasons=reasons, unmet=list(pre_unmet), source=data)
    if check and cfg is not None and not pre_unmet:
        from .check import run_check
        d.figures = run_check(cfg.data, dict(I=I, J=J, K=K, Mgl=Mgl), uncertainty=u, frictions=frictions,
                              n_random=n_random, ranges=ranges)
        d.unmet = _unmet(d)
    return d


def _dob_gains(I, J, K, Mgl, u, sigma, limit, w_rmin, w_nyq, frictions, reasons, dt, scales, ranges=None) -> dict:
    """design's dob rule (docs/design.md "Gains"): w_o = w_rmin / 3; w_c the largest of DOB_FEEDBACK_RATIOS x
    w_rmin for which the damping of the elastic pairs (the rule's 0.2, lowered where the noise band of u on the
    nominal plant, linear analysis with the check's 1 ms lag and 2 samples of delay, would pass NOISE_SHARE x
    the target) keeps the band within NOISE_SHARE x the target and the sampled loop is robustly stable over the
    16 corners (worst max Re(s) < DOB_MARGIN); the last ratio (docs/dob.md's 0.4) where none is. ranges: a per-parameter box instead of +-u."""
    from ..report import dob_analysis as da
    model = (I, J, K, Mgl)
    tmin, tmax = _theta_box(I, J, K, Mgl, u, ranges)
    truth = dict(I=I, J=J, K=K, Mgl=Mgl)
    target = rules.UHF_TARGET * limit
    share = rules.NOISE_SHARE * target
    w_o = min(rules.DOB_OBSERVER_RATIO * w_rmin, rules.NYQUIST_SHARE * w_nyq)
    box_corners = list(da.corners(I, J, K, Mgl, u) if ranges is None else da.box_corners(ranges))

    def noise(w_c, z):
        d = da.gains(model, dt, w_c, w_o, z, z, theta_min=tmin, theta_max=tmax)
        return da.u_noise_rms(d, model, truth, sigma, lag=1e-3, delay=2, nfreq=600), d

    def damping(w_c):
        """The rule's damping, lowered (bisection, not below DOB_DAMPING_MIN) until the nominal noise band is
        within the share; (damping, band, gains)."""
        z = rules.DOB_DAMPING
        n_z, d = noise(w_c, z)
        if n_z > share:
            lo, hi = rules.DOB_DAMPING_MIN, z
            if noise(w_c, lo)[0] > share:
                z = lo
            else:
                for _ in range(10):
                    mid = 0.5 * (lo + hi)
                    lo, hi = (mid, hi) if noise(w_c, mid)[0] <= share else (lo, mid)
                z = lo
            n_z, d = noise(w_c, z)
        return z, n_z, d

    # the noise band of u comes mostly from the damping the loop adds to the elastic mode (at K = 4000 w_c
    # 0.4 -> 1 x the rule moves it by 1 %, the damping 0.05 -> 0.2 by 2.5x); the first move's error from w_c
    # (docs/design.md "Why 0.01 rad is out of reach"): the fastest feedback the noise and the margin allow
    tried = []
    for ratio in rules.DOB_FEEDBACK_RATIOS:
        w_c = min(ratio * w_rmin, rules.NYQUIST_SHARE * w_nyq)
        z, n_z, d = damping(w_c)
        margin, where = da.robust_margin(d, model, box_corners, lag=1e-3, delay=2)
        tried.append(f"{ratio:g}")
        if n_z <= share * (1 + 1e-9) and margin < rules.DOB_MARGIN:
            break
    reasons.append(f"dob: w_o = w_rmin / 3 = {w_o:.4g} rad/s, w_c = {ratio:g} w_rmin = {w_c:.4g} rad/s (the largest of "
                   f"{', '.join(f'{r:g}' for r in rules.DOB_FEEDBACK_RATIOS)} x w_rmin with the noise band within "
                   f"{rules.NOISE_SHARE:g} x the target and the worst max Re(s) over the corners below "
                   f"{rules.DOB_MARGIN:g} 1/s; tried {', '.join(tried)}); damping of the elastic pairs {z:.3g} (the rule's {rules.DOB_DAMPING:g}, "
                   f"lowered until the nominal noise band of u, {n_z:.3g} N m, is within {rules.NOISE_SHARE:g} x the "
                   f"target {target:.3g} N m); worst max Re(s) over the 16 corners (lag 1 ms, delay 2, 0 and 1 rad) "
                   f"{margin:.3g} 1/s")
    scales["dob_feedback_ratio"] = ratio
    T_move = scales.get("move_time", math.inf)
    if math.isfinite(T_move):
        # the same structure on a rigid joint whose inertia is off by the box's half-width (docs/design.md)
        box = rules.box(I, J, K, Mgl, u) if ranges is None else ranges   # the inertia's extremes over the box
        ratios = tuple((box["I"][i] + box["J"][i]) / (I + J) for i in (1, 0))
        scales["dob_rigid_floor"] = max(rules.rigid_floor(I + J, T_move, w_c, w_o, r)[0] for r in ratios)
    scales["dob_margin"] = margin
    scales["dob_noise"] = n_z
    g = {"bandwidth": w_c, "observer_bandwidth": w_o, "damping": z, "observer_damping": z, "sensor": "link", "adaptation": 1}
    if frictions:
        b = max(f.get("motor_viscous_friction", 0.0) + f.get("link_viscous_friction", 0.0) for f in frictions)
        fc = max(f.get("motor_coulomb_friction", 0.0) for f in frictions)
        if b > 0 or fc > 0:
            g["friction_bounds"] = [-0.1 * b, 2.0 * b, -0.1 * fc, 2.0 * fc]
            reasons.append(f"dob: friction estimated within [-0.1, 2] x the largest level given "
                           f"(viscous {b:g} N m s/rad, Coulomb {fc:g} N m)")
    return g


_AOF_RATES = ("bandwidth", "observer_bandwidth", "regressor_bandwidth", "identified_bandwidth",
              "identified_observer_bandwidth", "rejection_observer_bandwidth")


def _theta_box(I, J, K, Mgl, u, ranges=None):
    import numpy as np

    from ..config import theta_bounds_from_ranges
    lo, hi = zip(*theta_bounds_from_ranges(rules.box(I, J, K, Mgl, u) if ranges is None else ranges))
    return np.array(lo), np.array(hi)


def _aof_gains(I, J, K, Mgl, limit, w_nyq, reasons) -> dict:
    """The shipped hardware gains (the paper plant's), every rate scaled by the resonance ratio s =
    w_r / w_r(paper), times by 1/s, torques by limit / 20 N m (docs/design.md)."""
    from ..config import load_toml
    hw = load_toml("hardware")["controller"]["aof"]
    p = rules.PAPER
    s = math.sqrt(K * (1 / I + 1 / J)) / math.sqrt(p["K"] * (1 / p["I"] + 1 / p["J"]))
    tq = limit / p["torque_limit"]
    g = dict(hw)
    for k in _AOF_RATES:
        if k in g:
            g[k] = min(float(g[k]) * s, 0.5 * w_nyq)
    g["forgetting_time"] = float(hw["forgetting_time"]) / s
    for k in ("dead_zone", "activity_low", "activity_high"):
        g[k] = float(hw[k]) * tq
    th, thp = rules.theta_of(I, J, K, Mgl), rules.theta_of(p["I"], p["J"], p["K"], p["Mgl"])
    g["covariance"] = [float(c) * (max(a, 1e-6 * thp[i]) / thp[i]) ** 2 / tq ** 2
                       for i, (c, a) in enumerate(zip(hw["covariance"], th))]
    reasons.append(f"aof: the paper plant's gains (configs/hardware.toml) with every rate x {s:.4g} (the resonance "
                   f"ratio), times / {s:.4g}, torques x {tq:.4g}, covariance by theta^2 / torque^2")
    return g


def _unmet(d: Design) -> list[str]:
    f = d.figures
    sc = d.scales
    limit = sc["torque_limit"]
    out = []
    if sc.get("dob_margin", -1.0) >= 0:
        out.append(f"the sampled loop is unstable at a corner of the box in the linear analysis (max Re(s) "
                   f"{sc['dob_margin']:.3g} 1/s with 1 ms lag and 2 samples of delay)")
    if not f.runs:
        return ["no move fits 50 % of the torque limit"]
    lost = [r.label for r in f.runs if r.lost]
    if lost:
        out.append(f"link lost (|e| > 0.5 rad or a non-finite value) in {len(lost)} of {len(f.runs)} runs "
                   f"(first: {lost[0]})")
    faults = sum(1 for r in f.runs if r.faults)
    if faults:
        out.append(f"controller faults or rejected readings in {faults} of {len(f.runs)} runs")
    w_c = _feedback_radius(d)
    e = f.worst("max_e_move", False)
    if e > TARGETS["max_e_move"]:
        if d.kind == "dob":
            out.append(f"max |e| during the move {e:.3g} rad > {TARGETS['max_e_move']:g} rad (worst without "
                       f"friction): the {_u(d)} model error of the move's feedforward is rejected by a "
                       f"feedback of {w_c:.3g} rad/s ({sc.get('dob_feedback_ratio', 0.4):g} x the lowest resonance "
                       f"{sc['resonance_min']:.3g} rad/s over the box) and an observer of w_rmin / 3; the same loop on a "
                       f"rigid joint already gives {sc.get('dob_rigid_floor', math.nan):.3g} rad (docs/design.md); "
                       f"needs a stiffer joint, a narrower box or a slower move")
        else:
            out.append(f"max |e| during the move {e:.3g} rad > {TARGETS['max_e_move']:g} rad (worst without "
                       f"friction): the aof's gains (the paper plant's, chosen on the sine class, docs/hardware.md) "
                       f"on a move after an idle start; the lowest resonance {sc['resonance_min']:.3g} rad/s lies "
                       f"inside the move's band ({sc['move_bandwidth']:.3g} rad/s)")
    r = f.worst("residual", False)
    if r > TARGETS["residual"]:
        out.append(f"residual from 0.5 s after arrival {r:.3g} rad > {TARGETS['residual']:g} rad: the "
                   + (f"disturbance observer of {_observer_radius(d):.3g} rad/s (w_rmin / 3) settles the move's "
                      f"model error too slowly" if d.kind == "dob" else
                      f"aof's estimate and feedback model are still off after the move (observer "
                      f"{_observer_radius(d):.3g} rad/s)"))
    uh, uhf = f.worst("u_hf", False), f.worst("u_hf", True)
    if uh > TARGETS["u_hf"] * limit:
        out.append(f"u HF RMS {uh:.3g} N m > {TARGETS['u_hf'] * limit:.3g} N m ({100 * TARGETS['u_hf']:g} % of the "
                   f"limit) without friction: the noise {sc['noise_sigma']:.3g} rad "
                   + (f"through the loop's damping of the elastic mode (nominal {sc.get('dob_noise', math.nan):.3g} "
                      f"N m in the linear analysis; the worst point of the box is louder)" if d.kind == "dob" else
                      "through the aof's observer chain (it estimates the third derivative of y) and its "
                      "rejecting gains after the move"))
    elif uhf > TARGETS["u_hf"] * limit:
        out.append(f"u HF RMS {uhf:.3g} N m > {TARGETS['u_hf'] * limit:.3g} N m with friction (without: {uh:.3g}): "
                   f"the motor's Coulomb friction at rest makes the observer's disturbance switch with the noise")
    sat = max(r.saturated for r in f.runs)
    if sat > TARGETS["saturated"]:
        out.append(f"{sat} samples at the torque limit after 0.5 s (worst run): the move or the friction needs "
                   f"more than the limit {limit:g} N m at some point of the box")
    ob = f.worst("on_bound", None, interior=True)
    if ob > TARGETS["on_bound"]:
        out.append(f"theta_hat on a bound {100 * ob:.0f} % of the time > {100 * TARGETS['on_bound']:g} % (worst "
                   f"run with the truth inside the box: the nominal plant and the random points)")
    return out


def _u(d: Design) -> str:
    """'30 %' (a symmetric box), or 'up to X %' (the largest relative deviation of a per-parameter box)."""
    rng = d.config.data["controller"]["parameter_ranges"]
    p = d.config.data["plant"]
    r = rng["I"]
    u = (r[1] - r[0]) / (r[1] + r[0])
    dev = [max(p[k] - rng[k][0], rng[k][1] - p[k]) / p[k] for k in RANGE_KEYS if p[k] > 0]
    if all(abs(x - u) <= 1e-9 * max(u, 1e-300) for x in dev):
        return f"{100 * u:.0f} %"
    return f"up to {100 * max(dev):.3g} %"


def _feedback_radius(d: Design) -> float:
    c = d.config.data["controller"]
    return float(c["dob"]["bandwidth"]) if d.kind == "dob" else float(c["aof"]["identified_bandwidth"])


def _observer_radius(d: Design) -> float:
    c = d.config.data["controller"]
    return float(c["dob"]["observer_bandwidth"]) if d.kind == "dob" else float(c["aof"]["identified_observer_bandwidth"])


def _fmt(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(float(v)) if math.isfinite(v) else ("inf" if v > 0 else "-inf" if v < 0 else "nan")
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    if isinstance(v, Mapping):
        return "{ " + ", ".join(f"{k} = {_fmt(x)}" for k, x in v.items()) + " }"
    raise TypeError(v)


def _toml(data: dict, d: Design) -> str:
    lines = ["# flexjoint design: a complete configuration (simulate --config, Controller, sweep, export-fmu)",
             "# rules: docs/design.md; why these values:"]
    lines += [f"#   {r}" for r in d.reasons]
    if d.figures is not None:
        lines.append("# check (worst over the box, idle 3 s, 1 rad move, lag 1 ms, delay 2): " +
                     ("every target met" if d.ok else "NOT met: " + "; ".join(x.split(":")[0] for x in d.unmet)))
    lines.append("")

    def section(name, table):
        flat = {k: v for k, v in table.items() if not isinstance(v, dict) or k == "parameter_ranges"}
        subs = {k: v for k, v in table.items() if isinstance(v, dict) and k != "parameter_ranges"}
        lines.append(f"[{name}]")
        lines.extend(f"{k} = {_fmt(v)}" for k, v in flat.items())
        lines.append("")
        for k, v in subs.items():
            section(f"{name}.{k}", v)

    for name in ("simulation", "plant", "reference", "controller"):
        section(name, data[name])
    return "\n".join(lines)


def _table(d: Design) -> str:
    f = d.figures
    lim = d.scales["torque_limit"]
    out = [f"flexjoint design: kind {d.kind}"] + [f"  {r}" for r in d.reasons]
    if f is None:
        if d.unmet:
            out += ["not met (nothing simulated):"] + [f"  {x}" for x in d.unmet]
        return "\n".join(out)
    out.append(f"check: {len(f.runs)} runs (nominal, 16 corners, random points; x friction levels), idle 3 s, "
               f"1 rad move in {f.move_time:.3g} s, torque lag 1 ms, delay 2 samples")
    out.append(f"  {'figure':<38} {'worst':>10} {'worst (friction)':>17} {'target':>10}  met")
    rows = [("max |e| during the move [rad]", "max_e_move", TARGETS["max_e_move"]),
            ("residual from 0.5 s after arrival [rad]", "residual", TARGETS["residual"]),
            ("u HF RMS [N m]", "u_hf", TARGETS["u_hf"] * lim),
            ("saturated samples after 0.5 s", "saturated", 0),
            ("theta_hat on a bound [share, inside]", "on_bound", TARGETS["on_bound"])]
    has_fr = any(r.friction for r in f.runs)
    for name, attr, target in rows:
        inner = attr == "on_bound"   # the target holds where the truth is inside the box
        w = f.worst(attr, False, inner)
        wf = f.worst(attr, True, inner) if has_fr else math.nan
        # saturation and theta on a bound have their targets with friction too (issue 21); the others without
        met = w <= target and not (attr in ("saturated", "on_bound") and has_fr and wf > target)
        out.append(f"  {name:<38} {w:>10.3g} {(f'{wf:.3g}' if has_fr else '-'):>17} {target:>10.3g}  "
                   f"{'yes' if met else 'NO'}")
    lost = sum(r.lost for r in f.runs)
    out.append(f"  lost links {lost}, runs with faults {sum(1 for r in f.runs if r.faults)}, "
               f"non-finite {sum(1 for r in f.runs if not r.finite)}")
    out.append("every target met" if d.ok else "not met:")
    out += [f"  {x}" for x in d.unmet]
    return "\n".join(out)

"""``flexjoint.excite``: a safe identification experiment for a joint known to +-50 % (issue 22, item 1;
the choices are explained in docs/identification.md, "Planning the experiment").

The signal is an open-loop multisine of EIGHT lines (controller.open_loop_input holds up to 8 sines, so
``flexjoint simulate --config exp.toml`` plays exactly the torque of the CSV) around the hanging rest:

    u(t) = s sum_i a_i sin(w_i t + p_i),   i = 1..8

- lines: log-spaced from f_lo to f_hi on the grid k / T (T the duration: whole periods), where
  f_lo = 0.5 min_box sqrt(Mgl / (I + J)) / 2 pi (the gravity mode; 0.2 x the lowest resonance for
  Mgl = 0) and f_hi = 1.2 max_box sqrt(K (1/I + 1/J)) / 2 pi (the highest resonance of the box);
- phases: Schroeder's p_i = -pi i (i - 1) / 8 (a low crest factor), perturbed by the seed, with one
  line's phase (the largest a_i / w_i that can) chosen so that sum_i a_i cos(p_i) / w_i = 0: the
  rigid-body velocity (1 / (I + J)) int_0^t u has zero mean on EVERY plant, so a horizontal joint
  (Mgl = 0) does not drift;
- weights a_i: flat, except lines whose worst linear response over the box corners exceeds 3 x the
  median line's (a line on a lightly damped mode of some corner) are lowered to it;
- scale s: the largest with |u| <= torque_fraction x torque_limit and, on each of the 16 corners of
  I, J, K, Mgl x (1 +- uncertainty) with the friction given, the simulated q1 and q2 (the core's plant,
  flexjoint.simulate_plant, from rest) inside 0.9 x motion_range.

``Experiment.information``: the relative Cramer-Rao standard error of each parameter for the nominal
plant, sigma^2 = noise_std^2 + q^2 / 12 (q = 2 pi / counts), from the finite-difference sensitivities of the
simulated angles (simulate_plant; I, J, K, Mgl and the viscous terms on the plant without Coulomb friction,
whose nonsmooth stick-slip would overstate what separates them): a lower bound of what any unbiased fit of
this log can give.
"""
from __future__ import annotations

import argparse
import itertools
import math
import numbers
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .._lib import ERR_OUT_OF_RANGE, FlexjointError
from ..config import ConfigError

__all__ = ["excite", "Experiment", "NoSafeExperiment", "FRICTION_KEYS"]

LINES = 8                      # controller.open_loop_input: up to FJ_MAX_SINE_TERMS = 8 terms
RANGE_MARGIN = 0.9             # the corners' angles stay within 0.9 x motion_range
LINE_CAP = 3.0                 # a line's worst response at most 3 x the median line's
MAX_DURATION = 3600.0
NOT_DETERMINED = 0.1           # relative Cramer-Rao standard error above which a parameter is "not determined"
FRICTION_KEYS = {"D": "transmission_damping", "b1": "link_viscous_friction", "b2": "motor_viscous_friction",
                 "Fc": "motor_coulomb_friction"}
KINDS = ("auto", "open-loop", "closed-loop")
SENSORS = ("link", "motor", "both")


class NoSafeExperiment(FlexjointError):
    """No experiment of this kind keeps every corner of the box inside the limits (the message says why);
    the command line exits with status 3."""

    def __init__(self, message: str):
        super().__init__(message, ERR_OUT_OF_RANGE)   # status_name "out_of_range": the limits cannot be kept


@dataclass
class Experiment:
    """A planned experiment: `t`, `u` (N m, open loop), `kind`, `duration`, `dt`, the multisine
    (`frequencies` Hz, `amplitudes` N m, `phases` rad), `expected` (max |u|, |q1|, |q2| over the box corners
    and the worst corner), `information` (per parameter: relative Cramer-Rao standard error) and
    `not_determined` (the parameters this experiment does not determine, with why)."""
    t: np.ndarray
    u: np.ndarray
    kind: str
    duration: float
    dt: float
    frequencies: np.ndarray
    amplitudes: np.ndarray
    phases: np.ndarray
    plant: dict
    uncertainty: float
    torque_limit: float
    motion_range: tuple
    friction: dict
    sensors: str
    noise_std: float
    encoder_counts_per_rev: int
    expected: dict = field(default_factory=dict)
    corners: list = field(default_factory=list)          # per corner: name, params, max |q1|, |q2|
    information: dict = field(default_factory=dict)
    not_determined: dict = field(default_factory=dict)
    notes: list = field(default_factory=list)
    seconds: float = math.nan

    def u_at(self, t) -> np.ndarray:
        """The torque at times t (the sum of sines, as controller.open_loop_input evaluates it)."""
        t = np.asarray(t, float)
        w = 2 * np.pi * self.frequencies
        return (self.amplitudes[None, :] * np.sin(w[None, :] * t.reshape(-1, 1) + self.phases[None, :])).sum(axis=1)

    def config(self) -> dict:
        """The configuration (a mapping flexjoint.simulate / Config take) that plays this experiment on the
        nominal plant: controller.kind = open-loop with the multisine as controller.open_loop_input."""
        plant = {"I": self.plant["I"], "J": self.plant["J"], "K": self.plant["K"], "Mgl": self.plant["Mgl"],
                 "x0": [0.0, 0.0, 0.0, 0.0], "sensors": self.sensors,
                 "encoder_counts_per_rev": int(self.encoder_counts_per_rev),
                 "measurement_noise_std": float(self.noise_std)}
        plant.update({FRICTION_KEYS[k]: float(v) for k, v in self.friction.items()})
        return {"simulation": {"dt": self.dt, "duration": (len(self.t) - 1) * self.dt},
                "plant": plant,
                "controller": {"kind": "open-loop", "torque_limit": self.torque_limit,
                               "open_loop_input": {"amplitudes": [float(a) for a in self.amplitudes],
                                                   "frequencies": [float(2 * np.pi * f) for f in self.frequencies],
                                                   "phases": [float(p) for p in self.phases]}}}

    def to_toml(self) -> str:
        c = self.config()
        e = self.expected

        def val(v):
            if isinstance(v, str):
                return f'"{v}"'
            if isinstance(v, (list, tuple)):
                return "[" + ", ".join(val(x) for x in v) + "]"
            return repr(v)
        lines = ["# flexjoint excite: an open-loop identification experiment (docs/identification.md, "
                 "\"Planning the experiment\").",
                 f"# nominal plant I = {self.plant['I']:g}, J = {self.plant['J']:g}, K = {self.plant['K']:g}, "
                 f"Mgl = {self.plant['Mgl']:g}, uncertainty +-{100 * self.uncertainty:g} %; "
                 f"torque limit {self.torque_limit:g} N m; motion range [{self.motion_range[0]:g}, "
                 f"{self.motion_range[1]:g}] rad",
                 f"# expected over the 16 corners: max |u| = {e['max_u']:.4g} N m, max |q1| = {e['max_q1']:.4g} rad, "
                 f"max |q2| = {e['max_q2']:.4g} rad (worst corner {e['worst_corner']})",
                 "# relative Cramer-Rao standard errors (nominal plant): "
                 + ", ".join(f"{k} {v:.2g}" for k, v in self.information.items())]
        for k, why in self.not_determined.items():
            lines.append(f"# not determined: {k}: {why}")
        lines.append("# play it: flexjoint simulate --config THIS_FILE (the nominal plant; edit [plant] for another)")
        for section in ("simulation", "plant", "controller"):
            lines += ["", f"[{section}]"]
            sub = []
            for k, v in c[section].items():
                if isinstance(v, dict):
                    sub.append((k, v))
                else:
                    lines.append(f"{k} = {val(v)}")
            for k, v in sub:
                lines += ["", f"[{section}.{k}]"] + [f"{kk} = {val(vv)}" for kk, vv in v.items()]
        return "\n".join(lines) + "\n"

    def save(self, path) -> Path:
        from .._io import atomic_write
        text = self.to_toml().encode()
        return atomic_write(Path(path), lambda fh: fh.write(text))

    def to_csv(self, path) -> Path:
        """t, u (s, N m): the torque a rig plays, one row per sample, u held over [t, t + dt)."""
        from .._io import atomic_write
        body = "t,u\n" + "".join(f"{t:.10g},{u:.17g}\n" for t, u in zip(self.t, self.u))
        return atomic_write(Path(path), lambda fh: fh.write(body.encode()))

    def summary(self) -> str:
        e = self.expected
        rows = [f"open-loop multisine, {LINES} lines {self.frequencies[0]:.4g} .. {self.frequencies[-1]:.4g} Hz, "
                f"duration {self.duration:g} s, dt {self.dt:g} s ({self.seconds:.1f} s to plan)"]
        rows += [f"note: {n}" for n in self.notes]
        rows.append(f"expected over the 16 corners: max |u| {e['max_u']:.4g} N m (limit {self.torque_limit:g}), "
                    f"max |q1| {e['max_q1']:.4g} rad, max |q2| {e['max_q2']:.4g} rad, motion range "
                    f"[{self.motion_range[0]:g}, {self.motion_range[1]:g}] rad; worst corner {e['worst_corner']}")
        rows.append("relative Cramer-Rao standard error (nominal plant, " + self.sensors + " angle(s)): "
                    + ", ".join(f"{k} {v:.2g}" for k, v in self.information.items()))
        for k, why in self.not_determined.items():
            rows.append(f"not determined: {k}: {why}")
        return "\n".join(rows)

    def plot(self, path) -> None:
        from matplotlib.figure import Figure
        fig = Figure(figsize=(9, 7))
        ax1, ax2 = fig.subplots(2, 1, sharex=True)
        ax1.plot(self.t, self.u, lw=0.6)
        ax1.axhline(self.torque_limit, color="r", ls=":")
        ax1.axhline(-self.torque_limit, color="r", ls=":", label="torque limit")
        ax1.set_ylabel("u [N m]")
        ax1.legend(loc="upper right")
        f = self.frequencies
        ax1.set_title(f"flexjoint excite: {LINES}-line multisine {f[0]:.3g}..{f[-1]:.3g} Hz")
        nom = _simulate(self.plant, self.friction, self.u, self.dt)
        worst = next((c for c in self.corners if c["name"] == self.expected["worst_corner"]), None)
        ax2.plot(self.t, nom[:, 0], lw=0.6, label="q1 nominal")
        ax2.plot(self.t, nom[:, 2], lw=0.6, label="q2 nominal")
        if worst is not None:
            xw = _simulate(worst["params"], self.friction, self.u, self.dt)
            ax2.plot(self.t, xw[:, 0], lw=0.6, label=f"q1 worst corner {worst['name']}")
        for b in self.motion_range:
            ax2.axhline(b, color="r", ls=":")
        ax2.set_ylabel("angle [rad]")
        ax2.set_xlabel("t [s]")
        ax2.legend(loc="upper right")
        fig.tight_layout()
        fig.savefig(path)


# ---- input checks -------------------------------------------------------------------------------------
def _num(name, v, *, positive=False, nonneg=False):
    if isinstance(v, bool) or not isinstance(v, numbers.Real):
        raise ConfigError(f"excite: {name} must be a number, got {v!r}")
    v = float(v)
    if not math.isfinite(v):
        raise ConfigError(f"excite: {name} must be finite, got {v}")
    if positive and v <= 0:
        raise ConfigError(f"excite: {name} must be > 0, got {v:g}")
    if nonneg and v < 0:
        raise ConfigError(f"excite: {name} must be >= 0, got {v:g}")
    return v


def _friction(friction) -> dict:
    if friction is None:
        return {}
    if not hasattr(friction, "items"):
        raise ConfigError(f"excite: friction must be a mapping of D, b1, b2, Fc (or the plant keys), got {friction!r}")
    by_key = {v: k for k, v in FRICTION_KEYS.items()}
    out = {}
    for k, v in friction.items():
        name = k if k in FRICTION_KEYS else by_key.get(k)
        if name is None:
            raise ConfigError(f"excite: friction: unknown term {k!r} (D, b1, b2, Fc or "
                              f"{', '.join(FRICTION_KEYS.values())})")
        out[name] = _num(f"friction {k}", v, nonneg=True)
    return out


def _motion_range(r) -> tuple:
    try:
        lo, hi = (float(v) for v in r)
    except (TypeError, ValueError):
        raise ConfigError(f"excite: motion_range must be (lo, hi) in rad, got {r!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise ConfigError(f"excite: motion_range must be finite, got ({lo}, {hi})")
    if not lo < hi:
        raise ConfigError(f"excite: motion_range ({lo:g}, {hi:g}) is empty: need lo < hi")
    return lo, hi


# ---- the plant --------------------------------------------------------------------------------------------
def _simulate(p: dict, friction: dict, u: np.ndarray, dt: float) -> np.ndarray:
    """The true states [q1, q1', q2, q2'] of the core's plant (simulate_plant) from rest at the hanging
    equilibrium, driven by u."""
    from ..plant import simulate_plant
    plant = {"I": p["I"], "J": p["J"], "K": p["K"], "Mgl": p["Mgl"], "x0": [0.0, 0.0, 0.0, 0.0]}
    plant.update({FRICTION_KEYS[k]: v for k, v in friction.items()})
    return simulate_plant({"simulation": {"dt": dt}, "plant": plant}, u).x


def _corners(p: dict, unc: float) -> list:
    out = []
    for signs in itertools.product((-1, 1), repeat=4):
        q = {k: p[k] * (1 + s * unc) for k, s in zip(("I", "J", "K", "Mgl"), signs)}
        name = " ".join(f"{k}{'+' if s > 0 else '-'}" for k, s in zip(("I", "J", "K", "Mgl"), signs))
        out.append((name, q))
    return out


def _response(q: dict, friction: dict, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """|q1 / u|, |q2 / u| of the plant linearized at the hanging rest (viscous terms only) at w rad/s."""
    D, b1, b2 = friction.get("D", 0.0), friction.get("b1", 0.0), friction.get("b2", 0.0)
    g1, g2 = np.empty(len(w)), np.empty(len(w))
    for i, wi in enumerate(w):
        s = 1j * wi
        A = np.array([[q["I"] * s * s + (D + b1) * s + q["K"] + q["Mgl"], -(q["K"] + D * s)],
                      [-(q["K"] + D * s), q["J"] * s * s + (D + b2) * s + q["K"]]])
        try:
            x = np.linalg.solve(A, np.array([0.0, 1.0]))
        except np.linalg.LinAlgError:
            x = np.array([np.inf, np.inf])
        g1[i], g2[i] = abs(x[0]), abs(x[1])
    return g1, g2


def _lines(f_lo: float, f_hi: float, T: float) -> np.ndarray:
    """LINES frequencies log-spaced in [f_lo, f_hi] on the grid k / T, distinct."""
    k = np.round(np.geomspace(f_lo, f_hi, LINES) * T).astype(int)
    k = np.maximum(k, 2)
    for i in range(1, LINES):
        k[i] = max(k[i], k[i - 1] + 1)
    return k / T


def _phases(a: np.ndarray, w: np.ndarray, seed: int, mgl0: bool) -> np.ndarray:
    """Schroeder phases perturbed by the seed, one line's phase (the one with the largest a / w that can)
    solving sum a cos(p) / w = 0 (no rigid-body drift); among 64 draws the lowest crest factor (and, for
    Mgl = 0, the smallest offset sum a sin(p) / w^2 of the free joint's angle). With Mgl > 0 (gravity holds
    the joint) a draw that cannot meet the constraint falls back to plain Schroeder phases."""
    rng = np.random.default_rng([int(seed), 22])
    base = -np.pi * np.arange(1, LINES + 1) * np.arange(LINES) / LINES
    tt = np.linspace(0.0, 2 * np.pi / w[0], 4000)
    weight = a / w
    order = np.argsort(-weight)
    best, best_cost = None, math.inf
    for draw in range(64):
        p0 = base + (rng.uniform(-0.5, 0.5, LINES) if draw else 0.0)
        total = float(np.sum(weight * np.cos(p0)))
        for j in order:
            c = -(total - weight[j] * math.cos(p0[j])) / weight[j]
            if abs(c) <= 1:
                break
        else:
            continue
        for sign in (1, -1):
            p = p0.copy()
            p[j] = sign * math.acos(c)
            u = (a[None, :] * np.sin(w[None, :] * tt[:, None] + p[None, :])).sum(axis=1)
            cost = np.max(np.abs(u)) / math.sqrt(0.5 * np.sum(a * a))
            if mgl0:
                cost += abs(float(np.sum(a * np.sin(p) / w ** 2))) / float(np.sum(a / w ** 2))
            if cost < best_cost:
                best, best_cost = p, cost
    if best is None:
        if not mgl0:
            return np.mod(base + np.pi, 2 * np.pi) - np.pi
        raise NoSafeExperiment("no phases of the multisine give a drift-free rigid-body motion of the horizontal "
                               "joint (one line would need more weight than all the others); widen the band or "
                               "lower the uncertainty")
    return np.mod(best + np.pi, 2 * np.pi) - np.pi


def _range_ratio(x: np.ndarray, lo: float, hi: float) -> float:
    """How much of the motion range the angles use (1: at its edge); inf for a non-finite run."""
    q = x[:, [0, 2]]
    if not np.all(np.isfinite(q)):
        return math.inf
    top, bottom = float(q.max()), float(q.min())
    r = 0.0
    for v in (top, bottom):
        if v > 0:
            r = max(r, v / hi if hi > 0 else math.inf)
        elif v < 0:
            r = max(r, v / lo if lo < 0 else math.inf)
    return r


def _crb(p, friction, names, u, dt, sensors, sigma):
    """Relative Cramer-Rao standard errors (in the parameter's own unit where its value is 0) of `names` from
    central finite differences of the simulated angles."""
    allp = dict(p, **friction)
    cols = {"link": [0], "motor": [2], "both": [0, 2]}[sensors]
    S = []
    for k in names:
        v = allp[k]
        h = 1e-4 * abs(v) if v != 0 else 1e-4 * max(p["K"] * 0.01, 1e-3)
        up, dn = dict(allp), dict(allp)
        up[k] = v + h
        dn[k] = v - h if v - h >= 0 else v
        xs = []
        for q in (up, dn):
            xs.append(_simulate({n: q[n] for n in ("I", "J", "K", "Mgl")},
                                {n: q[n] for n in friction}, u, dt)[:, cols])
        S.append(((xs[0] - xs[1]) / (up[k] - dn[k])).ravel())
    S = np.array(S).T / sigma
    scale = np.array([abs(allp[k]) if allp[k] != 0 else 1.0 for k in names])
    Fs = (S.T @ S) * np.outer(scale, scale)
    try:
        se = np.sqrt(np.maximum(np.diag(np.linalg.inv(Fs)), 0.0))
    except np.linalg.LinAlgError:
        se = np.full(len(names), math.inf)
    return {k: float(v) for k, v in zip(names, se)}


def _information(p, friction, u, dt, sensors, sigma):
    """The Cramer-Rao errors of I, J, K, Mgl and the viscous terms given on the plant WITHOUT its Coulomb
    friction (the stick-slip's nonsmooth sensitivities would credit Coulomb friction with separating parameters,
    e.g. I, J, K of a horizontal joint from its link angle alone, that a real fit cannot: conservative), and
    Fc's own from the whole plant."""
    smooth = {k: v for k, v in friction.items() if k != "Fc"}
    names = ["I", "J", "K", "Mgl"] + [k for k in ("D", "b1", "b2") if smooth.get(k, 0.0) > 0]
    out = _crb(p, smooth, names, u, dt, sensors, sigma)
    if friction.get("Fc", 0.0) > 0:
        out["Fc"] = _crb(p, friction, names + ["Fc"], u, dt, sensors, sigma)["Fc"]
    return out


# ---- the planner ----------------------------------------------------------------------------------------
def excite(I, J, K, Mgl, *, uncertainty=0.5, torque_limit=20.0, motion_range=(-0.5, 0.5), dt=0.001, duration=None,
           friction=None, sensors="both", kind="auto", seed=0, noise_std=1e-4, encoder_counts_per_rev=65536,
           torque_fraction=0.5) -> Experiment:
    """Plan an identification experiment for a joint known to +-uncertainty (see the module's docstring).

    I, J, K (> 0), Mgl (>= 0): the nominal plant; uncertainty in (0, 0.9]; torque_limit (N m, > 0): the
    experiment asks at most torque_fraction x torque_limit; motion_range (lo, hi) rad around the hanging rest
    q = 0 (it must contain 0); dt (s); duration (s, <= 3600; None: from the lowest line, 20 .. 60 s);
    friction: {D, b1, b2, Fc} (or the plant's key names) used in the corner simulations; sensors: the angles
    the rig logs (link, motor, both: for the information); kind: auto or open-loop (closed-loop: not
    implemented in this release); seed: the phases' draw; noise_std (rad) and encoder_counts_per_rev: the
    measurement, for the information.
    Bad input: ConfigError. No safe experiment for the box: NoSafeExperiment (says why)."""
    t_start = time.perf_counter()
    I, J, K = (_num(n, v, positive=True) for n, v in (("I", I), ("J", J), ("K", K)))
    Mgl = _num("Mgl", Mgl, nonneg=True)
    unc = _num("uncertainty", uncertainty)
    if not 0.0 < unc <= 0.9:
        raise ConfigError(f"excite: uncertainty must be in (0, 0.9] (a relative half-width), got {unc:g}")
    limit = _num("torque_limit", torque_limit, positive=True)
    frac = _num("torque_fraction", torque_fraction, positive=True)
    if frac > 1.0:
        raise ConfigError(f"excite: torque_fraction must be in (0, 1], got {frac:g}")
    lo, hi = _motion_range(motion_range)
    dt = _num("dt", dt, positive=True)
    if dt > 0.1:
        raise ConfigError(f"excite: dt = {dt:g} s is longer than 0.1 s (the sample period of the experiment)")
    if duration is not None:
        duration = _num("duration", duration, positive=True)
        if duration > MAX_DURATION:
            raise ConfigError(f"excite: duration = {duration:g} s is longer than 1 h ({MAX_DURATION:g} s)")
        if duration < 200 * dt:
            raise ConfigError(f"excite: duration = {duration:g} s is shorter than 200 samples of dt = {dt:g} s")
    fr = _friction(friction)
    if sensors not in SENSORS:
        raise ConfigError(f"excite: sensors {sensors!r}: one of {', '.join(SENSORS)}")
    if kind not in KINDS:
        raise ConfigError(f"excite: kind {kind!r}: one of {', '.join(KINDS)}")
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or seed < 0:
        raise ConfigError(f"excite: seed must be an integer >= 0, got {seed!r}")
    noise = _num("noise_std", noise_std, nonneg=True)
    if isinstance(encoder_counts_per_rev, bool) or not isinstance(encoder_counts_per_rev, numbers.Integral) \
            or encoder_counts_per_rev < 0:
        raise ConfigError(f"excite: encoder_counts_per_rev must be an integer >= 0, got {encoder_counts_per_rev!r}")
    counts = int(encoder_counts_per_rev)
    quantum = 2 * math.pi / counts if counts else 0.0
    sigma = math.sqrt(noise ** 2 + quantum ** 2 / 12.0)
    if sigma <= 0:
        raise ConfigError("excite: noise_std = 0 and no encoder quantization: the information is unbounded; "
                          "give the measurement's noise")
    if kind == "closed-loop":
        raise ConfigError("excite: kind = closed-loop is not implemented in this release (the open-loop multisine "
                          "has a drift-free design for a horizontal joint; see docs/identification.md)")
    if not lo < 0.0 < hi:
        raise NoSafeExperiment(f"the motion range [{lo:g}, {hi:g}] rad does not contain the hanging rest q = 0, "
                               "around which the open-loop experiment runs (a closed-loop experiment around another "
                               "hold is not implemented in this release)")
    plant = {"I": I, "J": J, "K": K, "Mgl": Mgl}
    corners = _corners(plant, unc)
    notes = []
    # ---- the band
    wr = [math.sqrt(q["K"] * (1 / q["I"] + 1 / q["J"])) for _, q in corners]
    wg = [math.sqrt(q["Mgl"] / (q["I"] + q["J"])) for _, q in corners]
    f_hi = 1.2 * max(wr) / (2 * math.pi)
    f_lo = (0.5 * min(wg) if Mgl > 0 else 0.2 * min(wr)) / (2 * math.pi)
    if f_hi > 0.05 / dt:
        raise NoSafeExperiment(f"the box's highest resonance ({max(wr) / (2 * math.pi):.4g} Hz) needs lines up to "
                               f"{f_hi:.4g} Hz, above fs / 20 = {0.05 / dt:.4g} Hz, the highest bandwidth identify "
                               "uses: a shorter dt")
    if duration is None:
        duration = float(min(60.0, max(20.0, math.ceil(8.0 / f_lo))))
    T = duration
    if f_lo < 2.0 / T:
        notes.append(f"the lowest line is {2.0 / T:.3g} Hz (two periods in {T:g} s) instead of {f_lo:.3g} Hz: "
                     "a longer duration reaches lower")
        f_lo = 2.0 / T
    if f_lo >= f_hi:
        raise NoSafeExperiment(f"duration {T:g} s is too short for a band up to {f_hi:.3g} Hz")
    f = _lines(f_lo, f_hi, T)
    w = 2 * np.pi * f
    n = int(round(T / dt))
    t = np.arange(n) * dt
    # ---- weights: no line dominates the worst corner's response
    R = np.zeros(LINES)
    for _, q in corners:
        g1, g2 = _response(q, fr, w)
        R = np.maximum(R, np.maximum(g1, g2))
    cap = LINE_CAP * float(np.median(R))
    a = np.where(R > cap, cap / np.where(R > 0, R, 1.0), 1.0)
    a = np.where(np.isfinite(a), a, 0.0)
    if np.count_nonzero(a) < LINES:
        raise NoSafeExperiment("a line of the multisine sits on an undamped mode of a box corner")
    p = _phases(a, w, seed, Mgl == 0.0)
    unit = (a[None, :] * np.sin(w[None, :] * t[:, None] + p[None, :])).sum(axis=1)
    s = frac * limit / float(np.max(np.abs(unit)))
    # ---- the scale: the torque fraction, then the largest scale that keeps every corner in the range
    # (the plant is nonlinear: a pendulum that swings over, stiction; a bracket, then bisection in log scale)
    def trial(scale):
        res = [(name, q, _simulate(q, fr, scale * unit, dt)) for name, q in corners]
        return max(_range_ratio(x, lo, hi) for _, _, x in res), res
    s_hi = frac * limit / float(np.max(np.abs(unit)))
    ratio, results = trial(s_hi)
    s = s_hi
    if ratio > RANGE_MARGIN:
        s_ok, results_ok = None, None
        guess = s_hi * RANGE_MARGIN / ratio if math.isfinite(ratio) else s_hi / 8
        for _ in range(16):
            ratio, results = trial(guess)
            if ratio <= RANGE_MARGIN:
                s_ok, results_ok = guess, results
            else:
                s_hi = guess
            if s_ok is None:
                guess = guess * 0.97 * RANGE_MARGIN / ratio if math.isfinite(ratio) else guess / 8
                continue
            if s_hi / s_ok < 1.04:
                break
            guess = math.sqrt(s_ok * s_hi)
        if s_ok is None:
            raise NoSafeExperiment(f"no amplitude keeps every corner within {RANGE_MARGIN:g} x the motion range "
                                   f"(the last try used {ratio:.3g} of it)")
        s, results = s_ok, results_ok
    u = s * unit
    amps = s * a
    # ---- enough motion to measure?
    xn = _simulate(plant, fr, u, dt)
    moved = float(np.ptp(xn[:, 0] if sensors != "motor" else xn[:, 2]))
    if moved < 200 * sigma:
        raise NoSafeExperiment(f"within the motion range the nominal joint moves {moved:.3g} rad only, "
                               f"{moved / sigma:.3g} x the measurement's noise (need 200 x): widen the motion range "
                               "or lower the uncertainty")
    rows = []
    for name, q, x in results:
        rows.append({"name": name, "params": q, "max_q1": float(np.max(np.abs(x[:, 0]))),
                     "max_q2": float(np.max(np.abs(x[:, 2]))), "min_q": float(np.min(x[:, [0, 2]])),
                     "max_q": float(np.max(x[:, [0, 2]])), "range_used": _range_ratio(x, lo, hi)})
    worst = max(rows, key=lambda r: r["range_used"])
    expected = {"max_u": float(np.max(np.abs(u))), "max_q1": max(r["max_q1"] for r in rows),
                "max_q2": max(r["max_q2"] for r in rows), "worst_corner": worst["name"],
                "range_used": worst["range_used"]}
    info = _information(plant, fr, u, dt, sensors, sigma)
    nd = {}
    for k, v in info.items():
        if not v <= NOT_DETERMINED:
            nd[k] = (f"relative Cramer-Rao standard error {v:.2g} > {NOT_DETERMINED:g}" if (plant | fr).get(k, 0) != 0
                     else f"its value is 0 here (standard error {v:.2g} in its own unit)")
    if Mgl == 0.0:
        nd.setdefault("Mgl", "Mgl = 0 (a horizontal joint): the experiment can only confirm it is 0")
    if sensors == "link":
        nd.setdefault("D", "with the link angle only identify takes D = 0 (docs/identification.md)")
    if sensors == "motor":
        notes.append("with the motor angle only identify cannot give the link encoder's zero c1 (q1 is not measured) "
                     "and, with Mgl = 0, not the motor encoder's zero c2 (docs/identification.md)")
    exp = Experiment(t=t, u=u, kind="open-loop", duration=T, dt=dt, frequencies=f, amplitudes=amps, phases=p,
                     plant=plant, uncertainty=unc, torque_limit=limit, motion_range=(lo, hi), friction=fr,
                     sensors=sensors, noise_std=noise, encoder_counts_per_rev=counts, expected=expected, corners=rows,
                     information=info, not_determined=nd, notes=notes)
    exp.seconds = time.perf_counter() - t_start
    return exp


# ---- the command ------------------------------------------------------------------------------------------
EXIT_NO_EXPERIMENT = 3


def parser() -> argparse.ArgumentParser:
    from ..cli import exit_status_help
    p = argparse.ArgumentParser(
        prog="flexjoint excite",
        description="Plan a safe identification experiment for a joint known to +-uncertainty: an open-loop "
                    "8-line multisine around the hanging rest whose torque stays within a fraction of the limit "
                    "and whose angles stay in the motion range on all 16 corners of the box (simulated). Writes "
                    "a configuration simulate --config plays (--out), the torque a rig plays (--csv t,u) and a "
                    "figure (--plot). Exit 3: no safe experiment for the box (one line says why). Method: "
                    "docs/identification.md.",
        epilog=exit_status_help(), formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--plant", help="a TOML file whose [plant] section gives I, J, K, Mgl (and the friction keys); "
                                   "the options override it")
    for k, what in (("I", "link inertia [kg m^2]"), ("J", "motor inertia [kg m^2]"),
                    ("K", "joint stiffness [N m/rad]"), ("Mgl", "gravity torque [N m]")):
        p.add_argument(f"--{k}", dest=k, type=float, help=what)
    p.add_argument("--uncertainty", type=float, default=0.5, help="relative half-width of the box (default 0.5)")
    p.add_argument("--torque-limit", type=float, default=20.0, help="N m (default 20); the experiment asks at most "
                                                                   "--torque-fraction of it")
    p.add_argument("--torque-fraction", type=float, default=0.5, help="default 0.5")
    p.add_argument("--motion-range", type=float, nargs=2, default=(-0.5, 0.5), metavar=("LO", "HI"),
                   help="allowed angles around the hanging rest [rad] (default -0.5 0.5)")
    p.add_argument("--dt", type=float, default=0.001, help="sample period [s] (default 0.001)")
    p.add_argument("--duration", type=float, help="s, at most 3600 (default: from the lowest line, 20 .. 60 s)")
    p.add_argument("--friction-motor-viscous", type=float, help="b2 [N m s/rad] for the corner simulations")
    p.add_argument("--friction-motor-coulomb", type=float, help="Fc [N m]")
    p.add_argument("--friction-link-viscous", type=float, help="b1 [N m s/rad]")
    p.add_argument("--transmission-damping", type=float, help="D [N m s/rad]")
    p.add_argument("--sensors", choices=SENSORS, default="both", help="the angles the rig logs (default both)")
    p.add_argument("--kind", choices=KINDS, default="auto", help="default auto (open loop; closed-loop is not "
                                                                 "implemented in this release)")
    p.add_argument("--seed", type=int, default=0, help="the draw of the phases (default 0)")
    p.add_argument("--measurement-noise-std", type=float, default=None, help="rad (default 1e-4)")
    p.add_argument("--encoder-counts-per-rev", type=int, default=None, help="default 65536")
    p.add_argument("--out", required=True, help="the experiment as a configuration (.toml)")
    p.add_argument("--csv", help="the torque a rig plays: t,u (.csv)")
    p.add_argument("--plot", help="a figure: the torque, the nominal and worst corner's angles")
    return p


def main(argv=None) -> int:
    from ..cli import check_output_path, plot_formats, write_outputs
    args = parser().parse_args(argv)
    out = check_output_path(args.out, "--out", {"toml"})
    csv = check_output_path(args.csv, "--csv", {"csv"}) if args.csv else None
    plot = check_output_path(args.plot, "--plot", plot_formats()) if args.plot else None
    from ..designer.cli import plant_from_options
    plant, friction, counts, noise = plant_from_options(args)
    try:
        exp = excite(plant["I"], plant["J"], plant["K"], plant["Mgl"], uncertainty=args.uncertainty,
                     torque_limit=args.torque_limit, torque_fraction=args.torque_fraction,
                     motion_range=tuple(args.motion_range), dt=args.dt, duration=args.duration,
                     friction=friction or None, sensors=args.sensors, kind=args.kind, seed=args.seed,
                     noise_std=noise, encoder_counts_per_rev=counts)
    except NoSafeExperiment as exc:
        print(f"flexjoint excite: no safe experiment: {' '.join(str(exc).split())}", file=sys.stderr)
        return EXIT_NO_EXPERIMENT
    wrote = write_outputs((("--out", out, exp.save), ("--csv", csv, exp.to_csv), ("--plot", plot, exp.plot)))
    print(exp.summary())
    for path in wrote:
        print(f"wrote {path}")
    return 0

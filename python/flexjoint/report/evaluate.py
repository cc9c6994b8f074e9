"""`flexjoint evaluate`: issue 21's table (item 5, the Targets section): every plant of the family x every
controller x every scenario, the true plant at the nominal point and the corners of the +-30 % box, each
cell marked against the issue's target (ok / MISS with the number).

Loop (one sample at a time, k = 0, 1, ...):

    y_k    = reading of the sensor (65536 counts/rev, noise std 1e-4 rad), delayed by `delay` samples
    u_k    = controller(y_k, y_d^(0..4)(t_k))              the core's fj_ctrl_step (flexjoint.Controller)
    x_k+1  = plant(x_k, u_k held over [t_k, t_k + dt))     the core's fj_plant_run (flexjoint.Plant), or the
                                                           MuJoCo model (an independent simulator)

with the plant's losses (motor viscous b2, Coulomb Fc, link viscous b1: docs/plant.md's equations), the torque
lag T tau' = u - tau. The core's plant returns y_k only together with the step that applies u_k, so the loop
feeds the controller the reading of the previous call: plant.measurement_delay = delay - 1 gives `delay`
samples in all (y_0 = the quantized x0, the sensor at power-on, noise-free for that one sample).

Figures per run (e = q1 - y_d):
    lost          max |e| > 0.5 rad or a non-finite state (designer/check.py's definition)
    faults        steps with a controller fault (status 2) or a refused step; non-finite u or x counted apart
    saturated     samples with |u| at the limit after the start-up (t >= 0.5 s)
    max_e_move    max |e| while a move is under way (moves), over the whole run after 3 s (sine class)
    residual      max |e| from 0.5 s after each arrival to the next move (moves)
    u_hf          RMS of u minus its zero-phase 20 rad/s Butterworth-2 low-pass (designer/check.py's filter, run
                  over the whole record), over the residual windows (moves) or after 3 s (sine), % of the limit
    on_bound      share of samples with a theta_hat component on its bound (kinds that estimate theta)
    ratio         the run's error figure / lqg-exact's on the same plant point and scenario
    engaged       samples with a supervisor on a reduced rung (flag reduced_bandwidth: the aof's limit-cycle
                  supervisor, the lqg's saturation supervisor); engaged_end: still on at the last sample

The infeasible-command scenario (issue 21: "no saturation after the start-up except under an infeasible command,
and after one the error back within 0.01 rad within 3 s"): one 0 -> 1 rad move whose duration is the generator's
fastest profile for INFEASIBLE x the torque limit (the nominal model needs that much torque; the loop has 1x),
built with feasibility "off", then a hold of 20 s (the aof's supervisor climbs back one rung per 5 s calm). Its figures:
    recovery      time from the move's end until |e| stays within RECOVERY_TOL (recovery_time(); inf: never)
    sat_outside   saturated samples after the start-up outside [move start, move end + RECOVERY_TIME)
    lost          non-finite, or |e| > 0.5 rad outside that window (during the move the error is the command's)
"""
from __future__ import annotations

import csv
import io
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from ..config import Config, ConfigError

__all__ = ["FAMILY", "CONTROLLERS", "SCENARIOS", "QUICK_SCENARIOS", "Plant", "Scenario", "RunResult", "Table",
           "evaluate", "controller_config", "scenario", "run_one", "main"]

LOST_LINK = 0.5          # rad (designer/check.py)
TARGET_MOVE = 0.01       # rad: max |e| during moves, no friction
TARGET_RESIDUAL = 1e-3   # rad: from 0.5 s after arrival
TARGET_UHF = 0.5         # % of the torque limit
TARGET_SINE_FR = 0.005   # rad: max |e| after 3 s on the sine class with friction
TARGET_RATIO = 2.0       # x lqg with the exact model (friction runs)
TARGET_BOUND = 5.0       # % of the time with theta_hat on a bound (truth inside the box)
STARTUP = 0.5            # s: saturation counts from here
LAG = 1e-3               # s: torque lag of every run (the scenarios "... lag / delay ..." set their own)
DELAY = 2                # samples of measurement delay of every run (the loop's least is 1: see the docstring)
UNCERTAINTY = 0.3
INFEASIBLE = 7.5         # x the torque limit the infeasible move needs on the nominal model (issue: 5-10x)
RECOVERY_TOL = 0.01      # rad: |e| back within this after an infeasible command ...
RECOVERY_TIME = 3.0      # s: ... within this time from the move's end
INFEASIBLE_HOLD = 20.0   # s at rest after the infeasible move (the aof's supervisor climbs one rung per 5 s calm:
                         # 3 rungs back in 15 s; a supervisor still on after 20 s of calm has latched)


@dataclass(frozen=True)
class Plant:
    name: str
    I: float
    J: float
    K: float
    Mgl: float
    torque_limit: float = 20.0

    @property
    def params(self) -> dict:
        return dict(I=self.I, J=self.J, K=self.K, Mgl=self.Mgl)


FAMILY = {
    "paper": Plant("paper", 1.0, 1.0, 40.0, 5.0),
    "K400": Plant("K400", 0.8, 0.4, 400.0, 8.0),
    "K4000": Plant("K4000", 0.8, 0.4, 4000.0, 8.0),
    "horizontal": Plant("horizontal", 0.05, 0.02, 20.0, 0.0, 2.0),
}

# default controllers: design's aof, design's dob, lqg with the exact and the K-20 %-low model, the paper's ADSC
CONTROLLERS = ("aof", "dob", "lqg", "lqg-K-20%", "adsc")
BASELINE = "lqg"
EXACT_MODEL = ("lqg", "lqg-K-20%")   # their model is each run's true plant (K 20 % low for the second)
SOURCES = {
    "aof": "flexjoint.design(kind='aof') (nominal plant, uncertainty 0.3, the plant's torque limit)",
    "dob": "flexjoint.design(kind='dob') (the same, with the friction levels below as design's friction)",
    "lqg": "configs/lqg.toml's radii 12 / 14 rad/s x sqrt(w_r / w_r(paper)), its model the true plant of each "
           "run (exact)",
    "lqg-K-20%": "the same lqg with its model's K 20 % below the true plant's",
    "adsc": "configs/recommended.toml's gains (the paper's recommended ADSC), theta0 at the nominal, "
            "theta_bounds the +-30 % box",
}


def friction_of(plant: Plant) -> dict:
    """The issue's friction levels: motor viscous 0.5 N m s/rad, Coulomb 5 % of the limit, link viscous 0.1."""
    return {"motor_viscous_friction": 0.5, "motor_coulomb_friction": 0.05 * plant.torque_limit,
            "link_viscous_friction": 0.1}


@dataclass(frozen=True)
class Scenario:
    name: str
    kind: str                    # "sine" or "moves"
    friction: bool = False
    idle: float = 0.0            # s at rest before the first move
    waypoints: tuple = (1.0,)
    dwell: float = 2.5           # s after each move
    duration: float = 10.0       # sine class only
    few_points: bool = False     # the nominal and the 2 quick corners only (the long idle starts)
    infeasible: float = 0.0      # > 0: every move as fast as INFEASIBLE x the limit allows, feasibility "off"
    lag: float | None = None     # torque lag [s] (None: LAG)
    delay: int | None = None     # samples of measurement delay (None: DELAY; the loop's least is 1)
    nominal_only: bool = False   # the nominal plant only


# the scenarios that separate the torque lag from the measurement delay: (suffix, lag [s], delay [samples])
# (the last: both, as every other run, on the nominal plant only: the same runs as "sine" / "move idle 3 s" there)
LAG_DELAY = (("lag 1 ms only", LAG, 1), ("delay 2 only", 0.0, DELAY), ("no lag, delay 1", 0.0, 1),
             ("lag 1 ms, delay 2", LAG, DELAY))


def _waypoints(seed: int, n: int = 4) -> tuple:
    rng = np.random.default_rng(seed)
    return tuple(float(v) for v in np.round(rng.uniform(-1.0, 1.0, n), 3))


def _scenarios(quick: bool) -> dict:
    idles = (0.0, 3.0) if quick else (0.0, 3.0, 10.0, 60.0)
    out = [Scenario("sine", "sine"), Scenario("sine+fr", "sine", friction=True)]
    out += [Scenario(f"move idle {idle:g} s", "moves", idle=idle, few_points=idle > 3.0) for idle in idles]
    out.append(Scenario("move idle 3 s +fr", "moves", friction=True, idle=3.0))
    for seed in ((1,) if quick else (1, 2)):
        out.append(Scenario(f"waypoints seed {seed}", "moves", idle=1.0, waypoints=_waypoints(seed), dwell=1.0))
    if not quick:
        out.append(Scenario("waypoints seed 1 +fr", "moves", friction=True, idle=1.0, waypoints=_waypoints(1),
                            dwell=1.0))
    out.append(Scenario("infeasible", "moves", idle=3.0, dwell=INFEASIBLE_HOLD, infeasible=INFEASIBLE))
    for suffix, lag, delay in LAG_DELAY:
        out.append(Scenario(f"sine {suffix}", "sine", lag=lag, delay=delay, nominal_only=True))
        out.append(Scenario(f"move idle 3 s {suffix}", "moves", idle=3.0, lag=lag, delay=delay, nominal_only=True))
    return {s.name: s for s in out}


# the scenarios the MuJoCo model runs too (nominal plant of MUJOCO_PLANTS): the friction-free move, its friction
# twin, the sine class with friction, a waypoint sequence
MUJOCO_SCENARIOS = ("sine+fr", "move idle 3 s", "move idle 3 s +fr", "waypoints seed 1", "infeasible",
                    *(f"sine {s}" for s, _, _ in LAG_DELAY), *(f"move idle 3 s {s}" for s, _, _ in LAG_DELAY))
MUJOCO_PLANTS = ("paper", "K400")


SCENARIOS = _scenarios(False)
QUICK_SCENARIOS = _scenarios(True)


def _points(plant: Plant, quick: bool, corners: int | None = None) -> list[tuple[str, dict]]:
    """The true plants: the nominal and the corners of the box (quick: 2 corners, the softest-stiffest pair
    I, J high with K low (the worst of design's check) and its opposite)."""
    import itertools
    u = UNCERTAINTY
    pts = [("nominal", plant.params)]
    all_signs = list(itertools.product((-1, 1), repeat=4))
    if quick:
        all_signs = [(1, 1, -1, 1), (-1, -1, 1, -1)]
    if corners is not None:
        all_signs = all_signs[:corners]
    for s in all_signs:
        p = dict(I=plant.I * (1 + s[0] * u), J=plant.J * (1 + s[1] * u), K=plant.K * (1 + s[2] * u),
                 Mgl=plant.Mgl * (1 + s[3] * u))
        pts.append(("corner " + "".join("+" if v > 0 else "-" for v in s), p))
    return pts


# ---- controllers ---------------------------------------------------------------------------------------------
def controller_config(kind: str, plant: Plant) -> tuple[Config, str]:
    """(the controller's configuration for `plant`, one line saying where it comes from). kind: one of
    CONTROLLERS."""
    from ..config import load_toml, theta_bounds_from_ranges
    from ..designer import design, rules
    if kind in ("aof", "dob"):
        d = design(plant.I, plant.J, plant.K, plant.Mgl, uncertainty=UNCERTAINTY, torque_limit=plant.torque_limit,
                   kind=kind, check=False, friction=friction_of(plant) if kind == "dob" else None)
        if d.config is None:
            raise ConfigError(f"evaluate: design gives no {kind} configuration for plant {plant.name}: "
                              + "; ".join(d.unmet))
        rec = design(plant.I, plant.J, plant.K, plant.Mgl, uncertainty=UNCERTAINTY,
                     torque_limit=plant.torque_limit, check=False).kind
        return d.config, f"flexjoint.design(kind={kind!r})" + (" (the kind design recommends)" if rec == kind else "")
    base = {"simulation": {"dt": 0.001, "duration": 20.0},
            "plant": dict(plant.params, x0=[0.0, 0.0, 0.0, 0.0], encoder_counts_per_rev=65536,
                          measurement_noise_std=1e-4, noise_seed=1),
            "reference": {"amplitudes": [1.0], "frequencies": [1.0], "phases": [0.0], "transition_time": 0.0}}
    p = rules.PAPER
    s = math.sqrt(plant.K * (1 / plant.I + 1 / plant.J)) / math.sqrt(p["K"] * (1 / p["I"] + 1 / p["J"]))
    if kind in ("lqg", "lqg-K-20%"):
        lq = load_toml("lqg")["controller"]
        cap = math.pi / (4 * 0.001)
        r = math.sqrt(s)   # LQG_RADIUS_RULE: radii x sqrt(s) (docs/evaluate.md: exponents 0, 0.5, 1 measured)
        ctrl = {"kind": "lqg", "torque_limit": plant.torque_limit,
                "bandwidth": min(float(lq["bandwidth"]) * r, cap),
                "observer_bandwidth": min(float(lq["observer_bandwidth"]) * r, cap)}
        if kind == "lqg-K-20%":
            base["plant"]["K"] = 0.8 * plant.K   # the lqg's model is the plant section
        cfg = Config(dict(base, controller=ctrl))
        return cfg, (f"configs/lqg.toml's radii (12, 14 rad/s) x {r:.3g} (the square root of the resonance ratio "
                     f"to the paper plant)"
                     + (", model K 20 % low" if kind != "lqg" else ", exact model"))
    if kind == "adsc":
        rc = dict(load_toml("recommended")["controller"])
        th = rules.theta_of(plant.I, plant.J, plant.K, plant.Mgl)
        rc["theta0"] = th
        rc["theta_bounds"] = [list(b) for b in theta_bounds_from_ranges(
            rules.box(plant.I, plant.J, plant.K, plant.Mgl, UNCERTAINTY))]
        rc["torque_limit"] = plant.torque_limit
        rc.pop("parameter_ranges", None)
        return Config(dict(base, controller=rc)), ("configs/recommended.toml's gains (the paper's recommended "
                                                   "ADSC), theta0 at the nominal, theta bounds the +-30 % box")
    raise ConfigError(f"evaluate: unknown controller {kind!r} (known: {', '.join(CONTROLLERS)}, or a TOML file)")


def _theta_bounds(cfg: Config):
    from ..config import theta_bounds_from_ranges
    c = cfg.data["controller"]
    if c["kind"] in ("lqg", "backstepping", "dsc", "open_loop"):
        return None
    if c["kind"] == "adsc" and c.get("theta_bounds"):
        b = np.array(c["theta_bounds"], float)
        return b[:, 0], b[:, 1]
    rng = c.get("parameter_ranges")
    if not rng:
        return None
    lo, hi = zip(*theta_bounds_from_ranges(rng))
    return np.array(lo), np.array(hi)


# ---- scenarios -----------------------------------------------------------------------------------------------
def scenario(sc: Scenario, plant: Plant, dt: float = 0.001) -> dict:
    """The reference y_d^(0..4) (n, 5) of a scenario and its windows: moving (bool, n), residual (bool, n),
    error window for the sine class (after 3 s)."""
    from ..trajectory import Trajectory
    if sc.kind == "sine":
        n = int(round(sc.duration / dt))
        t = np.arange(n) * dt
        ref = np.stack([np.sin(t), np.cos(t), -np.sin(t), -np.cos(t), np.sin(t)], axis=1)
        after = t >= 3.0
        return dict(t=t, ref=ref, moving=np.zeros(n, bool), residual=np.zeros(n, bool), after3=after,
                    hf=after, moves=[], window=np.zeros(n, bool))
    if sc.infeasible > 0:
        T_inf = infeasible_duration(plant, sc.infeasible, sc.waypoints)
        kw = dict(durations=T_inf, torque_limit=plant.torque_limit, feasibility="off")
    else:
        kw = dict(torque_limit=plant.torque_limit, torque_fraction=0.5, feasibility="stretch")
    with Trajectory(list(sc.waypoints), dwell=sc.dwell, initial_hold=sc.idle, plant=plant.params, dt=dt, **kw) as tr:
        T = tr.duration
        moves = tr.moves
        n = int(round(T / dt)) + 1
        t = np.arange(n) * dt
        ref = tr.sample(t)
    moving = np.zeros(n, bool)
    residual = np.zeros(n, bool)
    for i, m in enumerate(moves):
        a, b = m["start_time"], m["start_time"] + m["duration"]
        moving |= (t >= a) & (t < b)
        nxt = moves[i + 1]["start_time"] if i + 1 < len(moves) else t[-1] + dt
        residual |= (t >= b + 0.5) & (t < nxt)
    hf = residual.copy()   # u HF over the residual windows (at rest), not over the moves' feedforward
    window = np.zeros(n, bool)   # infeasible: the move and its recovery time, where saturation and error are allowed
    if sc.infeasible > 0:
        for m in moves:
            a, b = m["start_time"], m["start_time"] + m["duration"]
            window |= (t >= a) & (t < b + RECOVERY_TIME)
    return dict(t=t, ref=ref, moving=moving, residual=residual, after3=np.zeros(n, bool), hf=hf, moves=moves,
                window=window)


def infeasible_duration(plant: Plant, factor: float = INFEASIBLE, waypoints: Sequence[float] = (1.0,),
                        start: float = 0.0) -> list[float]:
    """Per move, the duration of the generator's fastest profile for `factor` x the plant's torque limit (its
    torque check on the nominal model, feasibility "stretch"): a move that needs `factor` x the limit."""
    from ..trajectory import Trajectory
    with Trajectory(list(waypoints), start=start, torque_limit=factor * plant.torque_limit, torque_fraction=1.0,
                    plant=plant.params, feasibility="stretch") as tr:
        return [float(m["duration"]) for m in tr.moves]


def recovery_time(t: np.ndarray, e: np.ndarray, t_end: float, tol: float = RECOVERY_TOL) -> float:
    """Time from t_end until |e| stays within tol to the end of the record: 0 when it is within from t_end on,
    inf when the last sample is outside (or not finite), else t of the first sample of the final run of samples
    within tol, minus t_end."""
    t = np.asarray(t, float)
    e = np.asarray(e, float)
    sel = t >= t_end
    tt, ae = t[sel], np.abs(e[sel])
    bad = ~(ae <= tol)                    # NaN counts as outside
    if not bad.any():
        return 0.0
    last = int(np.flatnonzero(bad)[-1])
    if last == len(tt) - 1:
        return math.inf
    return float(tt[last + 1] - t_end)


# ---- one run -------------------------------------------------------------------------------------------------
@dataclass
class RunResult:
    plant: str
    controller: str
    scenario: str
    point: str
    simulator: str
    lost: bool
    faults: int
    nonfinite: int
    rejected: int
    saturated: int
    max_e_move: float
    residual: float
    u_hf_pct: float
    max_e_after3: float
    on_bound_pct: float
    seconds: float
    ratio: float = math.nan
    engaged: int = 0                 # samples with a supervisor on a reduced rung (flag reduced_bandwidth)
    engaged_end: bool = False        # ... still on at the last sample
    recovery: float = math.nan       # infeasible: s from the move's end until |e| stays within RECOVERY_TOL
    sat_outside: int = 0             # infeasible: saturated samples outside the move + RECOVERY_TIME
    peak_torque_x: float = math.nan  # infeasible: the move's peak torque on the nominal model / the limit
    t: np.ndarray = field(default=None, repr=False)
    e: np.ndarray = field(default=None, repr=False)
    u: np.ndarray = field(default=None, repr=False)
    x: np.ndarray = field(default=None, repr=False)
    theta_hat: np.ndarray = field(default=None, repr=False)

    @property
    def error(self) -> float:
        """The run's error figure: max |e| after 3 s (sine class), during the moves (moves)."""
        return self.max_e_after3 if self.scenario.startswith("sine") else self.max_e_move


def _plant_config(ctrl_cfg: Config, truth: dict, friction: dict, lag: float, delay: int, seed: int) -> dict:
    d = ctrl_cfg.to_dict()
    p = d["plant"]
    p.update(truth)
    p.update(x0=[0.0, 0.0, 0.0, 0.0], torque_lag=lag, measurement_delay=max(delay - 1, 0), noise_seed=seed,
             encoder_counts_per_rev=65536, measurement_noise_std=1e-4)
    p.update(friction)
    d["simulation"]["plant_substeps"] = 4
    d.pop("plant_change", None)
    return d


class _CorePlant:
    """The core's plant, one sample per call (fj_plant_run with n = 1 into preallocated buffers)."""

    def __init__(self, cfg: dict):
        from .. import _lib
        from ..plant import Plant as CorePlant
        self._p = CorePlant(cfg)
        self._u = np.zeros(1)
        self._x = np.zeros(4)
        self._y = np.zeros(1)
        self._ym = np.zeros(1)
        self._run = _lib.bind_plant_sample(self._p.handle, self._u, self._x, self._y, self._ym)

    def step(self, u: float):
        """(x_k, y_k) with u_k applied after; None when the plant diverged."""
        self._u[0] = u
        if self._run() != 0:
            return None
        return self._x, self._y[0]

    def close(self):
        self._p.close()


class _MujocoPlant:
    """The MuJoCo model of the joint (integrations/mujoco.py) with the losses added in its own terms: joint
    damping (viscous b1, b2), frictionloss on q2 (Coulomb: MuJoCo's soft dry-friction constraint), a filterexact
    actuator (the torque lag); the sensor (noise, quantizer, delay ring) here, with its own noise stream."""

    def __init__(self, cfg: dict, friction: dict, lag: float, delay: int, seed: int):
        import mujoco
        from ..integrations import mujoco as mj
        xml = mj.model_xml(cfg)
        b1, b2 = friction.get("link_viscous_friction", 0.0), friction.get("motor_viscous_friction", 0.0)
        fc = friction.get("motor_coulomb_friction", 0.0)
        xml = xml.replace('<joint name="q1" type="hinge" axis="0 1 0" damping="0" armature="0" frictionloss="0"/>',
                          f'<joint name="q1" type="hinge" axis="0 1 0" damping="{b1!r}" armature="0" frictionloss="0"/>')
        xml = xml.replace('<joint name="q2" type="hinge" axis="0 1 0" damping="0" armature="0" frictionloss="0"/>',
                          f'<joint name="q2" type="hinge" axis="0 1 0" damping="{b2!r}" armature="0" '
                          f'frictionloss="{fc!r}"/>')
        if lag > 0:
            xml = xml.replace('<motor name="u" joint="q2" gear="1"/>',
                              f'<general name="u" joint="q2" gear="1" dyntype="filterexact" dynprm="{lag!r}" '
                              'gainprm="1" biasprm="0 0 0"/>')
        self._mj = mujoco
        self.model = mujoco.MjModel.from_xml_string(xml)
        self.data = mujoco.MjData(self.model)
        mujoco.mj_resetDataKeyframe(self.model, self.data, 0)
        mujoco.mj_forward(self.model, self.data)
        dt = float(cfg["simulation"]["dt"])
        self.nsub = int(round(dt / self.model.opt.timestep))
        self.q = 2 * math.pi / 65536
        self.noise = 1e-4
        self.rng = np.random.default_rng(seed + 7919)
        self.ring = [0.0] * max(delay, 1)
        self.delay = max(delay - 1, 0)
        self.k = 0
        self._x = np.zeros(4)

    def step(self, u: float):
        d = self.data
        x = self._x
        x[0], x[2] = d.qpos[0], d.qpos[1]
        x[1], x[3] = d.qvel[0], d.qvel[1]
        a = math.floor((x[0] + self.noise * self.rng.standard_normal()) / self.q + 0.5) * self.q
        if self.k == 0:
            self.ring = [a] * len(self.ring)
        self.ring[self.k % len(self.ring)] = a
        y = self.ring[(self.k - self.delay) % len(self.ring)] if self.k >= self.delay else self.ring[0]
        self.k += 1
        d.ctrl[0] = u
        self._mj.mj_step(self.model, d, nstep=self.nsub)
        if not (math.isfinite(d.qpos[0]) and math.isfinite(d.qpos[1])):
            return None
        return x, y

    def close(self):
        pass


def u_hf_rms(u: np.ndarray, dt: float, mask: np.ndarray, wc: float = 20.0) -> float:
    """RMS over `mask` of u minus its zero-phase wc rad/s Butterworth-2 low-pass (designer/check.py's filter,
    report.metrics.u_hf_rms's definition), the filter run over the whole record."""
    from scipy import signal
    sos = signal.butter(2, wc / (2 * math.pi), fs=1 / dt, output="sos")
    hf = u - signal.sosfiltfilt(sos, u)
    return float(np.sqrt(np.mean(hf[mask] ** 2)))


def run_one(ctrl_cfg: Config, plant: Plant, sc: Scenario, truth: dict, *, simulator: str = "core",
            lag: float | None = None, delay: int | None = None, seed: int = 1, controller: str = "",
            point: str = "nominal", keep: bool = False) -> RunResult:
    """One closed-loop run: `ctrl_cfg` (flexjoint.Controller, one fj_ctrl_step per sample) against the true
    plant `truth` ({I, J, K, Mgl}) of `plant`'s family member in scenario `sc`, simulated by the core's plant
    ("core") or by MuJoCo ("mujoco"). lag, delay: None the scenario's (sc.lag, sc.delay), else LAG, DELAY.
    keep: return t, e, u, x too."""
    lag = (sc.lag if sc.lag is not None else LAG) if lag is None else lag
    delay = (sc.delay if sc.delay is not None else DELAY) if delay is None else delay
    from .. import _lib
    from ..controller import Controller
    t0 = time.perf_counter()
    dt = float(ctrl_cfg.data["simulation"]["dt"])
    limit = float(ctrl_cfg.data["controller"]["torque_limit"] or plant.torque_limit)   # none: the plant's
    ref_d = scenario(sc, plant, dt)
    t, ref = ref_d["t"], ref_d["ref"]
    n = len(t)
    friction = friction_of(plant) if sc.friction else {}
    pcfg = _plant_config(ctrl_cfg, truth, friction, lag, delay, seed)
    sim = _CorePlant(pcfg) if simulator == "core" else _MujocoPlant(pcfg, friction, lag, delay, seed)
    ctrl = Controller(ctrl_cfg)
    inp, out = _lib.CtrlInput(), _lib.CtrlOutput()
    inp.y_motor = math.nan
    step = _lib.bind_ctrl_step(ctrl.handle, inp, out)
    bounds = _theta_bounds(ctrl_cfg)
    if bounds is not None:
        tol = 1e-9 * np.maximum(np.abs(bounds[1]), 1e-12)
        lo_t, hi_t = (bounds[0] + tol).tolist(), (bounds[1] - tol).tolist()
        # a component whose range is a point (Mgl = 0: theta2 = theta3 = 0) is fixed, not "on a bound"
        free = [j for j in range(4) if bounds[1][j] > bounds[0][j]]
        if not free:
            bounds = None
    E = np.full(n, np.nan)
    U = np.full(n, np.nan)
    X = np.full((n, 4), np.nan) if keep else None
    TH = np.full((n, 4), np.nan) if keep else None
    refs = ref.tolist()
    yd0 = ref[:, 0]
    faults = rejected = nonfinite = on_bound = counted = engaged = 0
    reduced = _lib.FLAG_REDUCED_BANDWIDTH
    fl = 0
    y = 0.0    # the sensor at power-on: the quantized x0 = 0
    u = 0.0
    lost = False
    for k in range(n):
        inp.y = y
        inp.y_ref[:] = refs[k]
        st = step()
        if st < 0:
            faults += 1
        else:
            if st == 2 or st == 1:
                faults += 1
            elif st == 3:
                rejected += 1
            if math.isfinite(out.u):
                u = out.u
            else:
                nonfinite += 1
            fl = out.flags
            if fl & reduced:
                engaged += 1
            if keep:
                TH[k] = out.theta_hat[:]
            if bounds is not None and k % 10 == 0:
                counted += 1
                th = out.theta_hat
                if any(th[j] <= lo_t[j] or th[j] >= hi_t[j] for j in free):
                    on_bound += 1
        r = sim.step(u)
        if r is None:
            nonfinite += 1
            lost = True
            break
        xk, y = r
        E[k] = xk[0] - yd0[k]
        U[k] = u
        if keep:
            X[k] = xk
        if not (abs(E[k]) < 10.0):   # far beyond a lost link (or NaN): stop this run
            lost = True
            break
    ctrl.close()
    sim.close()
    fin = np.isfinite(E)
    ae = np.abs(E)
    window = ref_d["window"]
    if sc.infeasible > 0:   # the command's own error during the move and its recovery time is not a lost link
        outside = ae[~window]
        lost = lost or not fin.all() or bool(outside.size and np.nanmax(outside) > LOST_LINK)
    else:
        lost = lost or not fin.all() or bool(np.nanmax(ae) > LOST_LINK)

    def wmax(mask):
        if not mask.any():
            return math.nan
        v = ae[mask]
        return math.inf if not np.all(np.isfinite(v)) else float(np.max(v))

    uhf = math.nan
    hf = ref_d["hf"]
    if hf.any():
        uhf = math.inf if not np.all(np.isfinite(U)) else 100.0 * u_hf_rms(U, dt, hf) / limit
    i_sat = int(round(STARTUP / dt))
    sat = np.abs(U) >= limit * (1 - 1e-9)
    extra = {}
    if sc.infeasible > 0:
        ms = ref_d["moves"]
        after = t >= STARTUP
        extra = dict(recovery=max(recovery_time(t, E, m["start_time"] + m["duration"]) if i + 1 == len(ms) else
                                  _recovery_until(t, E, m["start_time"] + m["duration"], ms[i + 1]["start_time"])
                                  for i, m in enumerate(ms)),
                     sat_outside=int(np.sum(sat & after & ~window)),
                     peak_torque_x=max(m["peak_torque"] for m in ms) / plant.torque_limit)
    res = RunResult(plant=plant.name, controller=controller, scenario=sc.name, point=point, simulator=simulator,
                    lost=bool(lost), faults=faults, nonfinite=nonfinite, rejected=rejected,
                    saturated=int(np.sum(sat[i_sat:])),
                    max_e_move=wmax(ref_d["moving"]), residual=wmax(ref_d["residual"]), u_hf_pct=uhf,
                    max_e_after3=wmax(ref_d["after3"]),
                    on_bound_pct=100.0 * on_bound / counted if counted else math.nan,
                    seconds=time.perf_counter() - t0, engaged=engaged, engaged_end=bool(fl & reduced), **extra)
    if keep:
        res.t, res.e, res.u, res.x, res.theta_hat = t, E, U, X, TH
    return res


def _recovery_until(t, e, t_end, t_next):
    """recovery_time over [t_end, t_next) (a move followed by another)."""
    sel = t < t_next
    return recovery_time(t[sel], e[sel], t_end)


# ---- the table -----------------------------------------------------------------------------------------------
def _fmt(v, digits=3) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    if isinstance(v, float) and math.isinf(v):
        return "inf"
    if isinstance(v, (int, np.integer)):
        return f"{int(v):,}"
    return f"{v:.{digits}g}"


def _mark(v, target, fmt=_fmt) -> str:
    """'<v> ok' / '<v> MISS' against an upper bound (None: no target here, the number alone)."""
    s = fmt(v)
    if target is None or s == "-":
        return s
    ok = (not (isinstance(v, float) and math.isnan(v))) and v <= target
    return f"{s} {'ok' if ok else 'MISS'}"


@dataclass
class Row:
    """One (plant, controller, scenario, simulator): the worst figure over its true-plant points."""
    plant: str
    controller: str
    scenario: str
    simulator: str
    runs: list

    def worst(self, attr, nominal_only=False) -> float:
        vals = [getattr(r, attr) for r in self.runs if not nominal_only or r.point == "nominal"]
        vals = [float(v) for v in vals if v is not None and not (isinstance(v, float) and math.isnan(v))]
        return max(vals) if vals else math.nan

    @property
    def friction(self) -> bool:
        return "+fr" in self.scenario

    @property
    def sine(self) -> bool:
        return self.scenario.startswith("sine")

    @property
    def infeasible(self) -> bool:
        return self.scenario.startswith("infeasible")

    def infeasible_cells(self) -> dict:
        """The infeasible-command row (INFEASIBLE_COLUMNS): saturation allowed during the move and RECOVERY_TIME
        after it, the error back within RECOVERY_TOL within RECOVERY_TIME, no supervisor left engaged."""
        n = len(self.runs)
        lost = sum(r.lost for r in self.runs)
        bad = sum(r.faults for r in self.runs) + sum(r.nonfinite for r in self.runs)
        eng = sum(bool(r.engaged_end) for r in self.runs)
        return {"points": str(n),
                "peak_torque_x": _fmt(self.worst("peak_torque_x")),
                "lost": f"{lost}/{n} " + ("ok" if lost == 0 else "MISS"),
                "faults": f"{bad:,} " + ("ok" if bad == 0 else "MISS"),
                "saturated": _fmt(int(self.worst("saturated"))),
                "sat_outside": _mark(int(self.worst("sat_outside")), 0),
                "max_e_move": _fmt(self.worst("max_e_move")),
                "recovery": _mark(self.worst("recovery"), RECOVERY_TIME),
                "engaged": _fmt(int(self.worst("engaged"))),
                "engaged_end": f"{eng}/{n} " + ("ok" if eng == 0 else "MISS"),
                "on_bound_pct": _mark(self.worst("on_bound_pct", nominal_only=True), TARGET_BOUND)}

    def cells(self) -> dict:
        """Column -> text with the mark of issue 21's target where one applies to this row."""
        if self.infeasible:
            return self.infeasible_cells()
        fr, sine = self.friction, self.sine
        n = len(self.runs)
        lost = sum(r.lost for r in self.runs)
        bad = sum(r.faults for r in self.runs) + sum(r.nonfinite for r in self.runs)
        c = {"points": str(n),
             "lost": f"{lost}/{n} " + ("ok" if lost == 0 else "MISS"),
             "faults": f"{bad:,} " + ("ok" if bad == 0 else "MISS"),
             "saturated": _mark(int(self.worst("saturated")), 0),
             "max_e_move": "-" if sine else _mark(self.worst("max_e_move"), None if fr else TARGET_MOVE),
             "residual": "-" if sine else _mark(self.worst("residual"), None if fr else TARGET_RESIDUAL),
             "u_hf_pct": _mark(self.worst("u_hf_pct"), None if (fr or sine) else TARGET_UHF),
             "max_e_after3": _mark(self.worst("max_e_after3"), TARGET_SINE_FR if fr else None) if sine else "-",
             "on_bound_pct": _mark(self.worst("on_bound_pct", nominal_only=True), TARGET_BOUND),
             "ratio": _mark(self.worst("ratio"), TARGET_RATIO if fr else None)}
        return c


COLUMNS = (("points", "points"), ("lost", "lost link"), ("faults", "faults + non-finite"),
           ("saturated", "saturated after 0.5 s"), ("max_e_move", "max \\|e\\| moves [rad]"),
           ("residual", "residual [rad]"), ("u_hf_pct", "u HF [% limit]"), ("max_e_after3", "max \\|e\\| after 3 s [rad]"),
           ("on_bound_pct", "theta on a bound [%] (nominal)"), ("ratio", "ratio to lqg-exact"))
INFEASIBLE_COLUMNS = (("points", "points"), ("peak_torque_x", "torque needed [x limit]"), ("lost", "lost link"),
                      ("faults", "faults + non-finite"), ("saturated", "saturated after 0.5 s"),
                      ("sat_outside", "saturated outside move + 3 s"), ("max_e_move", "max \\|e\\| move [rad]"),
                      ("recovery", "recovery to 0.01 rad [s]"), ("engaged", "supervisor engaged [samples]"),
                      ("engaged_end", "engaged at the end"), ("on_bound_pct", "theta on a bound [%] (nominal)"))


@dataclass
class Table:
    """The evaluation: `rows` (Row: the worst over the true-plant points), `runs` (every RunResult), `sources`
    (controller -> plant -> where its configuration comes from), `seconds` (wall time), `quick`."""
    rows: list
    runs: list
    sources: dict
    seconds: float
    quick: bool
    notes: list = field(default_factory=list)

    @classmethod
    def from_csv(cls, text: str, *, quick: bool = False, seconds: float = math.nan, notes=()) -> "Table":
        """The table of the runs of a CSV written by to_csv (e.g. to merge two runs' files)."""
        rd = csv.DictReader(io.StringIO(text))
        runs = []
        for d in rd:
            kw = {}
            for name, f in RunResult.__dataclass_fields__.items():
                if name not in d:
                    continue
                v = d[name]
                kw[name] = (v == "True") if f.type in ("bool", bool) else int(v) if f.type in ("int", int) \
                    else float(v) if f.type in ("float", float) else v
            runs.append(RunResult(**kw))
        rows: dict = {}
        for r in runs:
            rows.setdefault((r.plant, r.controller, r.scenario, r.simulator), []).append(r)
        sources = {r.controller: SOURCES.get(r.controller, r.controller) for r in runs}
        return cls(rows=[Row(*k, runs=v) for k, v in rows.items()], runs=runs, sources=sources, seconds=seconds,
                   quick=quick, notes=list(notes))

    def row(self, plant, controller, scenario, simulator="core") -> Row:
        for r in self.rows:
            if (r.plant, r.controller, r.scenario, r.simulator) == (plant, controller, scenario, simulator):
                return r
        raise KeyError((plant, controller, scenario, simulator))

    @property
    def misses(self) -> list[str]:
        out = []
        for r in self.rows:
            for k, v in r.cells().items():
                if v.endswith("MISS"):
                    out.append(f"{r.plant} / {r.controller} / {r.scenario} / {r.simulator}: {k} {v[:-5]}")
        return out

    def to_markdown(self, header: Sequence[str] = ()) -> str:
        lines = list(header) + ([""] if header else [])
        for plant in dict.fromkeys(r.plant for r in self.rows):
            for title, cols, inf in ((f"### {plant}", COLUMNS, False),
                                     (f"### {plant}: infeasible command", INFEASIBLE_COLUMNS, True)):
                rows = [r for r in self.rows if r.plant == plant and r.infeasible == inf]
                if not rows:
                    continue
                lines.append(title)
                lines.append("")
                lines.append("| controller | scenario | sim | " + " | ".join(h for _, h in cols) + " |")
                lines.append("|" + "---|" * (3 + len(cols)))
                for r in rows:
                    c = r.cells()
                    lines.append(f"| {r.controller} | {r.scenario} | {r.simulator} | "
                                 + " | ".join(c[k] for k, _ in cols) + " |")
                lines.append("")
        lines += self.lag_delay_lines()
        diff = self.simulator_differences()
        if diff:
            lines.append("### core plant vs MuJoCo (nominal plant, same controller and scenario)")
            lines.append("")
            lines.append("| plant | controller | scenario | error core [rad] | error MuJoCo [rad] | u HF core / MuJoCo [%] "
                         "| lost core / MuJoCo | differ |")
            lines.append("|---|---|---|---|---|---|---|---|")
            for d in diff:
                lines.append(f"| {d['plant']} | {d['controller']} | {d['scenario']} | {_fmt(d['core'])} | "
                             f"{_fmt(d['mujoco'])} | {_fmt(d['uhf_core'])} / {_fmt(d['uhf_mujoco'])} | "
                             f"{d['lost_core']} / {d['lost_mujoco']} | {'**yes**' if d['differ'] else 'no'} |")
            lines.append("")
        lines.append("Controllers: " + "; ".join(f"{k}: {v}" for k, v in self.sources.items()) + ".")
        for n in self.notes:
            lines.append("")
            lines.append(n)
        lines.append("")
        lines.append(f"{len(self.runs)} runs, {self.seconds:.0f} s wall time (one process), "
                     f"{sum(1 for r in self.rows for v in r.cells().values() if v.endswith(' ok'))} cells ok, "
                     f"{len(self.misses)} MISS.")
        return "\n".join(lines) + "\n"

    def lag_delay_lines(self) -> list[str]:
        """The lag / delay scenarios side by side (nominal plant): per plant, controller and simulator the sine
        class's max |e| after 3 s and the move's max |e| / residual, for neither (delay 1, the loop's least),
        lag 1 ms only, delay 2 only and both; [] when the table has none of them."""
        variants = [s for s, _, _ in LAG_DELAY]
        order = [variants[2], variants[0], variants[1], variants[3]]   # neither, lag, delay, both
        runs = {(r.plant, r.controller, r.simulator, r.scenario): r for r in self.runs if r.point == "nominal"}
        keys = list(dict.fromkeys((r.plant, r.controller, r.simulator) for r in self.runs
                                  if any(r.scenario.endswith(v) for v in variants)))
        if not keys:
            return []
        head = ["neither", "lag 1 ms", "delay 2", "both"]
        title = ("### torque lag and measurement delay apart (nominal plant; neither = no lag, delay 1: the loop's "
                 "least)")
        cols = ([f"sine max \\|e\\| after 3 s, {h}" for h in head]
                + [f"move max \\|e\\| / residual, {h}" for h in head])
        out = [title, "", "| plant | controller | sim | " + " | ".join(cols) + " |", "|" + "---|" * (3 + len(cols))]
        for plant, ctrl, sim in keys:
            def get(prefix, v, attrs):
                r = runs.get((plant, ctrl, sim, f"{prefix} {v}"))
                if r is None:
                    return "-"
                tag = " (lost)" if r.lost else ""
                return " / ".join(_fmt(getattr(r, a)) for a in attrs) + tag
            out.append(f"| {plant} | {ctrl} | {sim} | "
                       + " | ".join(get("sine", v, ("max_e_after3",)) for v in order) + " | "
                       + " | ".join(get("move idle 3 s", v, ("max_e_move", "residual")) for v in order) + " |")
        out.append("")
        return out

    def to_csv(self) -> str:
        buf = io.StringIO()
        names = [f for f in RunResult.__dataclass_fields__ if f not in ("t", "e", "u", "x", "theta_hat")]
        w = csv.writer(buf)
        w.writerow(names)
        for r in self.runs:
            w.writerow([getattr(r, f) for f in names])
        return buf.getvalue()

    def simulator_differences(self, tol: float = 0.25) -> list[dict]:
        """Core vs MuJoCo on the nominal plant: the error figure of each pair, 'differ' where the lost-link
        verdict differs or the error figures differ by more than `tol` (relative) and 1e-4 rad."""
        core = {(r.plant, r.controller, r.scenario): r for r in self.runs if r.simulator == "core" and r.point == "nominal"}
        out = []
        for r in self.runs:
            if r.simulator != "mujoco":
                continue
            c = core.get((r.plant, r.controller, r.scenario))
            if c is None:
                continue
            a, b = c.error, r.error
            differ = c.lost != r.lost or (abs(a - b) > max(tol * max(abs(a), abs(b)), 1e-4)
                                          if math.isfinite(a) and math.isfinite(b) else a != b)
            out.append(dict(plant=r.plant, controller=r.controller, scenario=r.scenario, core=a, mujoco=b,
                            uhf_core=c.u_hf_pct, uhf_mujoco=r.u_hf_pct, lost_core="yes" if c.lost else "no",
                            lost_mujoco="yes" if r.lost else "no", differ=bool(differ)))
        return out


def _load_config(item) -> tuple[str, Config]:
    if isinstance(item, Config):
        return "config", item
    if isinstance(item, Mapping):
        return "config", Config(item)
    path = Path(str(item))
    return path.stem, Config.load(str(item))


def _plant_of(cfg: Config, name: str) -> Plant:
    p = cfg.data["plant"]
    params = dict(I=float(p["I"]), J=float(p["J"]), K=float(p["K"]), Mgl=float(p["Mgl"]))
    limit = float(cfg.data["controller"]["torque_limit"] or 20.0)   # no limit in the file: the 20 N m
    for fam in FAMILY.values():
        if fam.params == params and fam.torque_limit == limit:
            return fam
    return Plant(name, torque_limit=limit, **params)


def evaluate(config_or_kinds: Sequence | None = None, *, plants: Sequence[str] | None = None,
             scenarios: Sequence[str] | None = None, quick: bool = False, mujoco: bool | None = None,
             mujoco_plants: Sequence[str] = MUJOCO_PLANTS, corners: int | None = None, keep: bool = False,
             progress=None) -> Table:
    """Issue 21's table. config_or_kinds: controller kinds of CONTROLLERS (default: all of them) and/or
    configurations (a TOML path, a shipped name, a mapping or a Config: each on its own plant section's plant,
    a family member if it matches one); plants: names of FAMILY (default all); scenarios: names of SCENARIOS
    (QUICK_SCENARIOS with quick); quick: 2 corners, idle 0 and 3 s, 10 s sine runs, the lag / delay scenarios
    only when named; mujoco: also run the
    nominal plants of `mujoco_plants` in the MuJoCo model (None: when MuJoCo is installed); corners: the
    first n corners only (tests). lqg with the exact model runs on every plant (the ratio column)."""
    t_start = time.perf_counter()
    items = list(CONTROLLERS) if not config_or_kinds else list(config_or_kinds)
    kinds, configs = [], []
    for it in items:
        if isinstance(it, str) and it in CONTROLLERS:
            kinds.append(it)
        elif isinstance(it, str) and not it.endswith(".toml") and "/" not in it and not Path(it).exists() \
                and it not in _shipped():
            raise ConfigError(f"evaluate: unknown controller {it!r} (known: {', '.join(CONTROLLERS)}, or a TOML file)")
        else:
            configs.append(_load_config(it))
    fam_names = list(FAMILY) if plants is None else list(plants)
    for p in fam_names:
        if p not in FAMILY:
            raise ConfigError(f"evaluate: plant {p!r} is not in the family (known: {', '.join(FAMILY)})")
    table_sc = QUICK_SCENARIOS if quick else SCENARIOS
    # quick leaves out the lag / delay scenarios (nominal-only already: 240 runs, 40 % of the quick table's time)
    sc_names = [n for n in table_sc if not (quick and table_sc[n].nominal_only)] if scenarios is None \
        else list(scenarios)
    for s in sc_names:
        if s not in table_sc:
            raise ConfigError(f"evaluate: unknown scenario {s!r} (known: {', '.join(table_sc)})")
    if mujoco is None:
        try:
            import mujoco as _m  # noqa: F401
            mujoco = True
        except ImportError:
            mujoco = False
    # the work: (plant, controller name, Config)
    jobs = []
    sources: dict = {}
    notes = []
    if kinds:
        recommends = []
        for pn in fam_names:
            plant = FAMILY[pn]
            for kind in dict.fromkeys([*kinds, BASELINE]):
                try:
                    cfg, why = controller_config(kind, plant)
                except ConfigError as exc:   # a kind the rules cannot serve on this plant: say so, go on
                    notes.append(f"{kind} on {pn}: not run ({exc})")
                    continue
                if "recommends" in why:
                    recommends.append(f"{pn} {kind}")
                sources.setdefault(kind, SOURCES[kind])
                jobs.append((plant, kind, cfg))
        if recommends:
            notes.append("The kind flexjoint.design recommends (kind auto): " + ", ".join(recommends) + ".")
    for name, cfg in configs:
        plant = _plant_of(cfg, name)
        if not any(j[0] == plant and j[1] == BASELINE for j in jobs):
            jobs.append((plant, BASELINE, controller_config(BASELINE, plant)[0]))
        label = name if name not in CONTROLLERS else f"{name} (file)"
        jobs.append((plant, label, cfg))
        sources[label] = f"the configuration {name}"
    runs = []
    for plant, cname, cfg in jobs:
        for s in sc_names:
            sc = table_sc[s]
            pts = _points(plant, quick or sc.few_points, corners)
            if sc.nominal_only:
                pts = pts[:1]
            sims = ["core"] + (["mujoco"] if mujoco and plant.name in mujoco_plants and s in MUJOCO_SCENARIOS else [])
            for sim in sims:
                for point, truth in (pts if sim == "core" else pts[:1]):
                    c = cfg
                    if cname in EXACT_MODEL and point != "nominal":   # lqg's model: the true plant of this run
                        c = controller_config(cname, Plant(plant.name, torque_limit=plant.torque_limit, **truth))[0]
                    r = run_one(c, plant, sc, truth, simulator=sim, controller=cname, point=point, keep=keep)
                    runs.append(r)
                    if progress:
                        progress(r)
    # ratios to lqg-exact, same plant, point, scenario and simulator
    base = {(r.plant, r.scenario, r.point, r.simulator): r.error for r in runs if r.controller == BASELINE}
    for r in runs:
        b = base.get((r.plant, r.scenario, r.point, r.simulator), math.nan)
        r.ratio = (r.error / b) if (math.isfinite(b) and b > 0 and not math.isnan(r.error)) else math.nan
    rows: dict = {}
    for r in runs:
        rows.setdefault((r.plant, r.controller, r.scenario, r.simulator), []).append(r)
    rows_l = [Row(*k, runs=v) for k, v in rows.items()]
    if mujoco:
        notes.append("MuJoCo (integrations/mujoco.py's model, RK4 at dt / 4) with the losses in MuJoCo's own "
                     "terms: joint damping for the viscous friction, frictionloss on q2 for the Coulomb "
                     "friction (a soft dry-friction constraint, not the core's set-valued model), a filterexact "
                     "actuator for the 1 ms torque lag; its sensor (noise, quantizer, delay) is simulated in "
                     "Python with its own noise stream.")
    else:
        notes.append("MuJoCo runs off (--no-mujoco, or MuJoCo not installed): no independent check of the plant.")
    return Table(rows=rows_l, runs=runs, sources=sources, seconds=time.perf_counter() - t_start, quick=quick,
                 notes=notes)


def _shipped() -> list:
    from ..config import shipped_names
    return shipped_names()


# ---- command line --------------------------------------------------------------------------------------------
def _escape(text: str) -> str:
    """A help string for argparse, which formats it with %: the names hold "%" ("lqg-K-20%")."""
    return text.replace("%", "%%")


def _parser():
    import argparse
    from ..cli import exit_status_help
    p = argparse.ArgumentParser(
        prog="flexjoint evaluate",
        description="Issue 21's table: each plant of the family (paper; I 0.8, J 0.4, Mgl 8 with K 400 and 4000; "
                    "the horizontal joint) x each controller (design's aof and dob, lqg exact and with K 20 % low, "
                    "the paper's recommended ADSC; or CONFIG files on their own plant) x each scenario (sine class, "
                    "moves after idle starts, random waypoints, friction), the true plant at the nominal and the "
                    "corners of the +-30 % box; every cell marked ok / MISS against the issue's target "
                    "(docs/evaluate.md). Exit 0 when the table is written, whatever it shows.",
        epilog=exit_status_help(), formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("configs", nargs="*", metavar="CONFIG",
                   help="a configuration (TOML file or shipped name) evaluated on its own plant section's plant")
    p.add_argument("--controller", action="append", default=None, metavar="KIND",
                   help=_escape(f"a controller of the family's table (repeatable; default all: {', '.join(CONTROLLERS)})"))
    p.add_argument("--plant", action="append", default=None, metavar="NAME",
                   help=_escape(f"a plant of the family (repeatable; default all: {', '.join(FAMILY)})"))
    p.add_argument("--scenario", action="append", default=None, metavar="NAME",
                   help=_escape("a scenario (repeatable; default all; names: " + ", ".join(repr(k) for k in SCENARIOS)
                                + "; with --quick: " + ", ".join(repr(k) for k in QUICK_SCENARIOS) + ")"))
    p.add_argument("--quick", action="store_true",
                   help="2 corners, idle 0 and 3 s, 10 s sine runs, no lag / delay scenarios unless named with "
                        "--scenario (470 runs, ~8 min on 2 loaded cores)")
    p.add_argument("--no-mujoco", action="store_true", help="skip the independent MuJoCo runs")
    p.add_argument("--mujoco-plant", action="append", default=None, metavar="NAME",
                   help=_escape("a plant whose nominal point MuJoCo runs too (repeatable; default: "
                                + ", ".join(MUJOCO_PLANTS) + ")"))
    p.add_argument("--out", help="write the table as Markdown (.md)")
    p.add_argument("--csv", help="write every run's figures as CSV (.csv)")
    return p


def main(argv=None) -> int:
    import sys
    from .._io import atomic_write
    from ..cli import CliError, check_output_path
    args = _parser().parse_args(argv)
    out = check_output_path(args.out, "--out", {"md"}) if args.out else None
    out_csv = check_output_path(args.csv, "--csv", {"csv"}) if args.csv else None
    if args.controller:
        for k in args.controller:
            if k not in CONTROLLERS:
                raise CliError(f"--controller {k!r}: unknown (known: {', '.join(CONTROLLERS)})")
    for opt, names in (("--plant", args.plant), ("--mujoco-plant", args.mujoco_plant)):
        for k in names or ():
            if k not in FAMILY:
                raise CliError(f"{opt} {k!r} is not in the family (known: {', '.join(FAMILY)})")
    for c in args.configs:
        Config.load(c)   # a config that does not load: ConfigError, one line, exit 2 (before any run)
    items = list(args.controller or ([] if args.configs else CONTROLLERS)) + [Path(c) for c in args.configs]
    t0 = time.perf_counter()
    n = [0]

    def progress(r):
        n[0] += 1
        if n[0] % 50 == 0:
            print(f"  {n[0]} runs, {time.perf_counter() - t0:.0f} s", file=sys.stderr, flush=True)

    tab = evaluate(items, plants=args.plant, scenarios=args.scenario, quick=args.quick,
                   mujoco=False if args.no_mujoco else None,
                   mujoco_plants=tuple(args.mujoco_plant) if args.mujoco_plant else MUJOCO_PLANTS, progress=progress)
    import datetime
    from .. import _lib
    import shlex
    cmd = "flexjoint evaluate " + shlex.join(argv if argv is not None else sys.argv[2:])
    text = tab.to_markdown(header=[f"`{cmd.strip()}` ({datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M} "
                                   f"UTC, library {_lib.version()}, {'quick' if args.quick else 'full'} table)"])
    print(text, end="")
    if out is not None:
        data = text.encode()
        atomic_write(out, lambda fh: fh.write(data))
    if out_csv is not None:
        data = tab.to_csv().encode()
        atomic_write(out_csv, lambda fh: fh.write(data))
    return 0

"""flexjoint.Trajectory: the core's trajectory generator (trajectory.hpp) through the C API fj_traj_*.

Waypoints with dwell times; every move is the rest-to-rest degree-9 profile (y_d^(0..4) continuous,
at rest at both ends), as short as the velocity / acceleration / jerk limits allow, with the torque
check against the nominal model (feasibility "error" refuses with the C message, "stretch" slows a
move until its peak torque is torque_fraction x torque_limit). docs/trajectories.md has the equations.

>>> tr = Trajectory([1.0, 0.0], dwell=0.5, torque_limit=20.0, torque_fraction=0.5, feasibility="stretch")
>>> tr.moves[0]["bound"], round(tr.moves[0]["duration"], 4)   # the paper plant (the plant.* defaults)
('torque', 1.0826)
>>> tr.sample([0.0, 0.5]).shape
(2, 5)
"""
from __future__ import annotations

import weakref
from collections.abc import Mapping, Sequence

import numpy as np

from . import _lib
from .config import Config, ConfigError

_PLANT_KEYS = ("I", "J", "K", "Mgl")


def _limit(value, name: str) -> float:
    if value is None:
        return float("inf")
    try:
        return float(value)
    except (TypeError, ValueError):
        raise ConfigError(f"{name} must be a number or None (got {value!r})", _lib.ERR_BAD_KIND) from None


def _per_move(value, n: int, name: str) -> np.ndarray:
    """A scalar for every move, or one value per move."""
    a = np.asarray(0.0 if value is None else value, dtype=float)
    if a.ndim == 0:
        return np.full(n, float(a))
    if a.ndim != 1 or a.size != n:
        raise ConfigError(f"{name}: {a.size} values for {n} waypoints (one per waypoint, or one number)",
                          _lib.ERR_BAD_LENGTH)
    return np.ascontiguousarray(a)


def _plant(plant) -> tuple[list[float], float | None]:
    """[I, J, K, Mgl] and the torque limit of a Config (plant.*, controller.torque_limit), of a mapping
    {I, J, K, Mgl} (or {"plant": {...}} as in a configuration), or the defaults (None)."""
    if plant is None:
        d = Config().to_dict()["plant"]
        return [float(d[k]) for k in _PLANT_KEYS], None
    if isinstance(plant, Config):
        d = plant.to_dict()
        return [float(d["plant"][k]) for k in _PLANT_KEYS], d["controller"].get("torque_limit")
    if isinstance(plant, Mapping):
        section = plant.get("plant", plant)
        base = Config().to_dict()["plant"]
        unknown = set(section) - set(_PLANT_KEYS) - set(base)
        if unknown:
            raise ConfigError(f"plant: unknown key {sorted(unknown)[0]!r} (the model's keys: I, J, K, Mgl)")
        try:
            return [float(section.get(k, base[k])) for k in _PLANT_KEYS], None
        except (TypeError, ValueError):
            raise ConfigError("plant: I, J, K, Mgl must be numbers", _lib.ERR_BAD_KIND) from None
    raise ConfigError(f"plant: expected a mapping {{I, J, K, Mgl}} or a Config, got {type(plant).__name__}",
                      _lib.ERR_BAD_KIND)


class Trajectory(_lib.HandleOwner):
    """A trajectory of moves: start at `start`, hold it for `initial_hold` s, then for each waypoint
    move there (the degree-9 rest-to-rest profile) and hold it for its dwell.

    waypoints: targets [rad] (up to 32); dwell: s after each (one number or one per waypoint);
    durations: lower bounds of each move's duration [s] (0: the limits decide); max_velocity,
    max_acceleration, max_jerk: limits (None: none); torque_limit [N m] (None: the plant Config's
    controller.torque_limit, else none) and torque_fraction (the share the moves may use);
    plant: the nominal model, a Config or a mapping {I, J, K, Mgl} (default: the plant defaults);
    feasibility: "off", "error" (a move over the limit is a ConfigError naming it) or "stretch".
    dt: the sample period of step().

    .sample(t) -> (n, 5) array of y_d^(0..4); .step() -> (5,) at t_k = k dt; .duration [s];
    .moves: the plan of each move (start, duration, peak torque on the nominal model, what bound it).
    Bad arguments raise ConfigError with the C library's message and build nothing."""

    _closed_message = "trajectory is closed"

    def __init__(self, waypoints: Sequence[float], dwell=0.0, *, durations=None, start: float = 0.0,
                 initial_hold: float = 0.0, max_velocity=None, max_acceleration=None, max_jerk=None,
                 torque_limit=None, torque_fraction: float = 1.0, plant=None, feasibility: str = "off",
                 dt: float = 0.001):
        targets = np.ascontiguousarray(np.atleast_1d(np.asarray(waypoints, dtype=float)))
        if targets.ndim != 1:
            raise ConfigError("waypoints must be a list of numbers", _lib.ERR_BAD_LENGTH)
        n = targets.size
        dw = _per_move(dwell, n, "dwell")
        du = _per_move(durations, n, "durations")
        if feasibility not in _lib.TRAJ_FEASIBILITY:
            raise ConfigError(f"feasibility must be off, error or stretch (got {feasibility!r})", _lib.ERR_BAD_KIND)
        params, config_limit = _plant(plant)
        spec = _lib.traj_spec_default()
        spec.dt = float(dt)
        spec.start = float(start)
        spec.initial_hold = float(initial_hold)
        spec.max_velocity = _limit(max_velocity, "max_velocity")
        spec.max_acceleration = _limit(max_acceleration, "max_acceleration")
        spec.max_jerk = _limit(max_jerk, "max_jerk")
        spec.feasibility = _lib.TRAJ_FEASIBILITY[feasibility]
        spec.torque_fraction = float(torque_fraction)
        spec.torque_limit = _limit(torque_limit if torque_limit is not None else config_limit, "torque_limit")
        for i, v in enumerate(params):
            spec.plant[i] = v
        self._handle = _lib.traj_create(spec, targets, dw, du)
        self._finalizer = weakref.finalize(self, _lib.fj_traj_destroy, self._handle)
        self.waypoints = targets.copy()
        self.dt = float(dt)


    # -- evaluation --------------------------------------------------------------
    def sample(self, t) -> np.ndarray:
        """y_d^(0..4) at the times t (a number or an array; finite): an (n, 5) array."""
        tt = np.ascontiguousarray(np.atleast_1d(np.asarray(t, dtype=float)).ravel())
        return _lib.traj_sample(self.handle, tt)

    def step(self) -> np.ndarray:
        """y_d^(0..4) at t_k = k dt, then k advances (k = 0 after construction and reset())."""
        return _lib.traj_step(self.handle)

    def reset(self) -> None:
        _lib.check(_lib.fj_traj_reset(self.handle), self.handle, "reset", last_error=_lib.fj_traj_last_error)

    @property
    def duration(self) -> float:
        """End of the last dwell [s]."""
        return _lib.traj_duration(self.handle)

    @property
    def moves(self) -> list[dict]:
        """Per move: start_time, duration, peak_torque [N m, nominal model], peak_torque_time, bound
        (what set the duration: none, duration, velocity, acceleration, jerk, torque)."""
        return _lib.traj_moves(self.handle)


class ReferenceSamples:
    """reference.kind = "samples": y_d(t) as a piecewise polynomial, for `simulate(config,
    reference_samples=...)` and `Simulation(..., reference_samples=...)` (the C call
    fj_sim_set_reference_samples; docs/trajectories.md, "Samples").

    breaks: n + 1 increasing times [s]; coefs: (n, degree + 1), row i the coefficients of
    (t - breaks[i])^0 .. ^degree (degree <= 9; scipy PPoly's ``c[::-1, i]``). The controllers read
    y_d^(0..4), so the pieces must join with y_d^(0..4) continuous: the library refuses a jump above
    `continuity_tolerance` x the derivative's peak, naming the break. After the last break y_d holds
    its last value with y_d^(1..4) = 0: a run past the last break needs the data to end at rest, within
    `end_tolerance` x each derivative's peak (`check_end`; data that end with a hold do: a 1 rad move
    sampled at 1 kHz with 1 s of hold ends within 1.8e-4). `from_data` fits measured or planned samples;
    `from_file` reads them."""

    MAX_DEGREE = 9

    def __init__(self, breaks, coefs, *, continuity_tolerance: float = 1e-6, end_tolerance: float = 1e-3):
        b = np.ascontiguousarray(np.asarray(breaks, dtype=np.float64))
        c = np.ascontiguousarray(np.asarray(coefs, dtype=np.float64))
        if b.ndim != 1 or b.size < 2:
            raise ConfigError(f"reference samples: breaks must be a list of at least 2 times (got shape {b.shape})",
                              _lib.ERR_BAD_LENGTH)
        if c.ndim != 2 or c.shape[0] != b.size - 1 or not 1 <= c.shape[1] <= self.MAX_DEGREE + 1:
            raise ConfigError(f"reference samples: coefs must have shape ({b.size - 1}, degree + 1) with degree 0.."
                              f"{self.MAX_DEGREE} for {b.size} breaks (got shape {c.shape})", _lib.ERR_BAD_LENGTH)
        self.breaks, self.coefs = b, c
        self.continuity_tolerance = float(continuity_tolerance)
        self.end_tolerance = float(end_tolerance)
        for name, v in (("continuity_tolerance", self.continuity_tolerance), ("end_tolerance", self.end_tolerance)):
            if not (np.isfinite(v) and v >= 0):
                raise ConfigError(f"reference samples: {name} must be finite and >= 0 (got {v!r})",
                                  _lib.ERR_OUT_OF_RANGE)

    @property
    def degree(self) -> int:
        return self.coefs.shape[1] - 1

    @property
    def duration(self) -> float:
        """The last break [s] (the reference holds from there on)."""
        return float(self.breaks[-1])

    def sample(self, t, order: int = 4) -> np.ndarray:
        """y_d^(0..order) at the times t by NumPy (an (n, order + 1) array; the library's evaluation is
        its own, in the sigma basis: docs/trajectories.md); before breaks[0] the first piece, after the
        last break its end value with zero derivatives."""
        tt = np.atleast_1d(np.asarray(t, dtype=np.float64)).ravel()
        out = np.zeros((tt.size, order + 1))
        i = np.clip(np.searchsorted(self.breaks, tt, side="right") - 1, 0, self.coefs.shape[0] - 1)
        end = tt >= self.breaks[-1]
        h = np.where(end, self.breaks[-1], tt) - self.breaks[i]
        c = self.coefs[i]                                      # (n, degree + 1), ascending powers
        for m in range(order + 1):
            acc = np.zeros(tt.size)
            for j in range(self.degree, m - 1, -1):            # Horner on the m-th derivative
                acc = acc * h + c[:, j] * np.prod(np.arange(j - m + 1, j + 1))
            out[:, m] = acc
        out[end, 1:] = 0.0
        return out

    def end_jump(self) -> tuple[int, float, float]:
        """(m, jump, relative) of the largest |y_d^(m)| (m = 1..4) at the last break, where the hold
        begins (y_d^(1..4) = 0 from there on): relative to the peak of |y_d^(m)| over the pieces."""
        ts = np.concatenate([np.linspace(a, b, 17) for a, b in zip(self.breaks[:-1], self.breaks[1:])])
        peaks = np.abs(self.sample(ts[ts < self.breaks[-1]])).max(axis=0)
        end = self.sample(np.nextafter(self.breaks[-1], -np.inf))[0]
        rel = [abs(end[m]) / peaks[m] if peaks[m] > 0 else 0.0 for m in range(5)]
        m = int(np.argmax(rel[1:])) + 1
        return m, float(abs(end[m])), float(rel[m])

    def check_end(self, duration: float) -> None:
        """ConfigError if a run of `duration` s goes past the last break while y_d^(1..4) are not at rest
        there (the hold would make them jump to 0), within end_tolerance of their peaks."""
        if not duration > self.breaks[-1]:
            return
        m, jump, rel = self.end_jump()
        if rel > self.end_tolerance:
            raise ConfigError(f"reference samples end at t = {self.breaks[-1]:.6g} s with |y_d^({m})| = {jump:.3g} "
                              f"({rel:.3g} of its peak, end_tolerance {self.end_tolerance:g}): the hold after the last "
                              f"sample sets y_d^(1..4) to 0, a jump; end the data at rest (a hold at the end) or set simulation.duration <= {self.breaks[-1]:.6g} s",
                              _lib.ERR_OUT_OF_RANGE)

    @classmethod
    def from_data(cls, t, y, *, continuity_tolerance: float = 1e-6, end_tolerance: float = 1e-3) -> "ReferenceSamples":
        """The interpolating quintic spline through (t, y) (scipy's make_interp_spline, k = 5: y_d^(0..4)
        continuous). t: strictly increasing, at least 6 points; y: finite. The spline's derivatives are
        what the controllers get: noisy samples give a rough y_d^(3..4) (smooth or plan them first)."""
        tt = np.asarray(t, dtype=np.float64).ravel()
        yy = np.asarray(y, dtype=np.float64).ravel()
        if tt.size != yy.size:
            raise ConfigError(f"reference samples: t has {tt.size} values, y_d {yy.size}", _lib.ERR_BAD_LENGTH)
        if tt.size < 6:
            raise ConfigError(f"reference samples: a quintic spline needs at least 6 samples (got {tt.size})",
                              _lib.ERR_BAD_LENGTH)
        for name, a in (("t", tt), ("y_d", yy)):
            bad = np.flatnonzero(~np.isfinite(a))
            if bad.size:
                raise ConfigError(f"reference samples: {name}[{bad[0]}] is not finite ({a[bad[0]]!r})",
                                  _lib.ERR_NOT_FINITE)
        steps = np.diff(tt)
        if (steps <= 0).any():
            k = int(np.flatnonzero(steps <= 0)[0])
            raise ConfigError(f"reference samples: t must increase strictly (t[{k}] = {tt[k]!r}, t[{k + 1}] = "
                              f"{tt[k + 1]!r})", _lib.ERR_OUT_OF_RANGE)
        from scipy.interpolate import PPoly, make_interp_spline   # SciPy only here
        pp = PPoly.from_spline(make_interp_spline(tt, yy, k=5))
        keep = np.flatnonzero(np.diff(pp.x) > 0)                 # the repeated end knots give empty pieces
        breaks = np.append(pp.x[keep], pp.x[keep[-1] + 1])
        return cls(breaks, pp.c[::-1, keep].T, continuity_tolerance=continuity_tolerance, end_tolerance=end_tolerance)

    @classmethod
    def from_file(cls, path, *, t: str = "t", y: str = "y_d",
                  continuity_tolerance: float = 1e-6, end_tolerance: float = 1e-3) -> "ReferenceSamples":
        """Samples from a CSV with a header row or an .npz, columns `t` [s] and `y` [rad] (names by the
        arguments), fitted by `from_data`."""
        from pathlib import Path
        p = Path(path)
        where = f"reference file {str(p)!r}"
        if p.is_dir():
            raise ConfigError(f"{where} is a directory", _lib.ERR_OUT_OF_RANGE)
        if p.suffix.lower() == ".npz":
            try:
                with np.load(p, allow_pickle=False) as z:
                    missing = [n for n in (t, y) if n not in z.files]
                    if missing:
                        raise ConfigError(f"{where}: no array {missing[0]!r} (it has {', '.join(z.files) or 'none'})",
                                          _lib.ERR_OUT_OF_RANGE)
                    cols = {n: np.asarray(z[n], dtype=np.float64).ravel() for n in (t, y)}
            except ConfigError:
                raise
            except (OSError, ValueError, TypeError) as exc:
                raise ConfigError(f"{where}: cannot read it as .npz ({exc})", _lib.ERR_OUT_OF_RANGE) from None
        else:
            cols = _read_columns(p, (t, y), where)
        return cls.from_data(cols[t], cols[y], continuity_tolerance=continuity_tolerance, end_tolerance=end_tolerance)


def _read_columns(path, names, where) -> dict:
    import csv
    try:
        fh = open(path, newline="", encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"{where}: {exc.strerror or exc}", _lib.ERR_OUT_OF_RANGE) from None
    with fh:
        try:
            rows = list(csv.reader(fh))
        except (UnicodeDecodeError, csv.Error) as exc:
            raise ConfigError(f"{where}: not a CSV text file ({exc})", _lib.ERR_OUT_OF_RANGE) from None
    rows = [r for r in rows if r]
    if not rows:
        raise ConfigError(f"{where}: empty (expected a header row with {', '.join(names)})", _lib.ERR_BAD_LENGTH)
    header = [h.strip() for h in rows[0]]
    idx = {}
    for n in names:
        if n not in header:
            raise ConfigError(f"{where}: no column {n!r} (it has {', '.join(header)})", _lib.ERR_OUT_OF_RANGE)
        idx[n] = header.index(n)
    out = {n: np.empty(len(rows) - 1) for n in names}
    for k, r in enumerate(rows[1:]):
        if len(r) != len(header):
            raise ConfigError(f"{where} line {k + 2}: {len(r)} fields, the header has {len(header)}",
                              _lib.ERR_BAD_LENGTH)
        for n, i in idx.items():
            try:
                out[n][k] = float(r[i])
            except ValueError:
                raise ConfigError(f"{where} line {k + 2}: column {n!r}: not a number ({r[i]!r})",
                                  _lib.ERR_OUT_OF_RANGE) from None
    return out

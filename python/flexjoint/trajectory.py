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

"""The plant and its encoders alone (no controller): `simulate_plant` drives the C core's plant
(fj_plant_*: the same model, integration and measurement as a closed-loop run) with a torque
sequence, for identification and experiments.

Convention (fj_sim's): sample k is at t_k = k dt; x[k] is the true state at t_k, y[k] / y_motor[k]
the readings taken at t_k (quantized, noisy, delayed), then u[k] is held over [t_k, t_k + dt).
"""
from __future__ import annotations

import weakref
from dataclasses import dataclass
from typing import Mapping

import numpy as np

from . import _lib
from ._lib import FlexjointError
from .config import Config, ConfigError, resolve, to_c_struct


@dataclass(frozen=True)
class PlantRun:
    """t (n,), x (n, 4) true states [q1, q1', q2, q2'] at t, y (n,) measured q1, y_motor (n,) measured q2
    (NaN where plant.sensors does not measure the angle)."""
    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    y_motor: np.ndarray


def _ptr(a: np.ndarray):
    return _lib.array_ptr(a, _lib.c_double)


class Plant(_lib.HandleOwner):
    """A plant handle (fj_plant). `run(u)` continues from the current state; `reset(x0=None)` goes back
    to t = 0 (x0: 4 values, or 5 with the torque lag's state tau; None: plant.x0)."""

    _closed_message = "plant is closed"

    def __init__(self, config: Mapping | Config | None = None):
        # Type-checked here, validated by fj_plant_create (its plant part only: a controller the
        # plant does not run, e.g. one that cannot read plant.sensors = motor, is no error here).
        self.data = resolve(config)
        cfg = to_c_struct(self.data)
        status, handle, message = _lib.create(_lib.fj_plant_create, cfg.buffer, _lib.PlantHandle)
        if status != _lib.OK:
            raise ConfigError(message, status)
        self._handle = handle
        self._finalizer = weakref.finalize(self, _lib.fj_plant_destroy, handle)
        self.dt = float(self.data["simulation"]["dt"])

    def _check(self, status: int, what: str) -> None:
        _lib.check(status, self.handle, what, last_error=_lib.fj_plant_last_error)

    def reset(self, x0=None) -> None:
        if x0 is None:
            self._check(_lib.fj_plant_reset(self.handle, None, 0), "reset")
            return
        a = np.ascontiguousarray(x0, dtype=np.float64).ravel()
        self._check(_lib.fj_plant_reset(self.handle, _ptr(a), a.size), "reset")

    def state(self) -> tuple[np.ndarray, float]:
        """([q1, q1', q2, q2', tau], t of the next sample)."""
        x = np.empty(5)
        status, t = _lib.call_out(_lib.fj_plant_state, self.handle, _ptr(x), 5)
        self._check(status, "state")
        return x, t

    def run(self, u) -> PlantRun:
        try:
            a = np.ascontiguousarray(u, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise FlexjointError(f"simulate_plant: u must be a sequence of numbers ({exc})", _lib.ERR_OUT_OF_RANGE) from None
        if a.ndim != 1:
            raise FlexjointError(f"simulate_plant: u must be one-dimensional (got shape {a.shape})", _lib.ERR_BAD_LENGTH)
        n = a.size
        _, t0 = self.state()
        x = np.empty((n, 4))
        y = np.empty(n)
        ym = np.empty(n)
        self._check(_lib.fj_plant_run(self.handle, n, _ptr(a), n, _ptr(x), 4 * n, _ptr(y), n, _ptr(ym), n), "run")
        t = t0 + np.arange(n) * self.dt
        return PlantRun(t=t, x=x, y=y, y_motor=ym)


def simulate_plant(config: Mapping | Config | None, u, x0=None) -> PlantRun:
    """The plant of `config` (plant.*, simulation.dt, plant_substeps, disturbance.*) driven by the torques
    u (N m, one per sample, held over it) from x0 (None: plant.x0; 4 values, or 5 with tau): a PlantRun
    with t, x, y, y_motor. Bad input (lengths, non-finite u, a bad key) raises FlexjointError / ConfigError."""
    with Plant(config) as p:
        if x0 is not None:
            p.reset(x0)
        return p.run(u)

"""`flexjoint.Controller`: the controller alone, for a plant of your own (a
MuJoCo model, a python-control system, a real joint over a fieldbus).

The configuration is the same mapping / TOML / `Config` as `simulate`; its
``simulation.dt`` (the sample period), ``plant`` (the nominal I, J, K, Mgl the
baselines use as their model; ADSC ignores them) and ``controller`` sections
are used, the rest is ignored.

>>> with Controller({"controller": {"filter_time_constants": [0.005] * 3}}) as ctrl:
...     u = ctrl.step(y=0.5, y_ref=0.0, y_ref_dot=1.0)   # one sample, returns u [N m]

A reading the controller rejects (non-finite, or a jump beyond
``controller.max_measurement_step``) is not an exception: `step` returns the
held torque and `status` is ``MEASUREMENT_REJECTED`` (see the C header
flexjoint.h, "controller component", for what happens inside).
"""
from __future__ import annotations

import ctypes
import weakref
from typing import Mapping

import numpy as np

from . import _lib
from ._lib import FlexjointError
from .config import Config, ConfigError, resolve

# The arrays of a replay: the library's output signals of fj_ctrl_run (outputs.def), in its order.
REPLAY_FIELDS = tuple(o.name for o in _lib.CTRL_OUTPUTS)


def _merged(base: dict, update: Mapping) -> dict:
    out = dict(base)
    for key, value in update.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), dict):
            out[key] = _merged(out[key], value)
        else:
            out[key] = value
    return out


def _f64(a, name: str, shape=None) -> np.ndarray:
    arr = np.ascontiguousarray(a, dtype=np.float64)
    if shape is not None and arr.ndim != len(shape):
        raise FlexjointError(f"{name}: expected {len(shape)} dimension(s), got shape {arr.shape}",
                             _lib.ERR_BAD_LENGTH)
    return arr


def _dp(a: np.ndarray | None, ctype=ctypes.c_double):
    return None if a is None else a.ctypes.data_as(ctypes.POINTER(ctype))


class Controller:
    """One controller (kind backstepping, dsc, adsc or lqg) behind the C handle
    fj_ctrl. `step` per sample; `replay` for a whole logged run in one C call.
    Use as a context manager or call `close()`; it is also freed when garbage
    collected."""

    def __init__(self, config: Mapping | Config | None = None):
        self.config = config if isinstance(config, Config) else Config(config)
        cfg = self.config.to_c()  # the same fj_config: the controller reads dt, the nominal plant, controller.*
        handle = _lib.CtrlHandle()
        err = ctypes.create_string_buffer(512)
        status = _lib.fj_ctrl_create(cfg.buffer, _lib.CONFIG_SIZE, ctypes.byref(handle), err, len(err))
        if status != _lib.OK:
            raise ConfigError(err.value.decode() or _lib.status_string(status), status)
        self._handle = handle
        self._finalizer = weakref.finalize(self, _lib.fj_ctrl_destroy, handle)
        self._in = _lib.CtrlInput()
        self._out = _lib.CtrlOutput()
        self._refresh_kind()

    # -- lifecycle -------------------------------------------------------------
    def close(self) -> None:
        self._finalizer()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    @property
    def handle(self):
        if not self._finalizer.alive:
            raise FlexjointError("controller is closed", _lib.ERR_NULL_POINTER)
        return self._handle

    def _check(self, status: int, what: str) -> int:
        return _lib.check(status, self.handle, what, last_error=_lib.fj_ctrl_last_error)

    def _refresh_kind(self) -> None:
        order = ctypes.c_int32()
        self._check(_lib.fj_ctrl_reference_order(self.handle, ctypes.byref(order)), "reference_order")
        self.reference_order = order.value
        self.kind = self.config.data["controller"]["kind"]
        self.reads_full_state = self.kind in ("backstepping", "dsc")

    def reset(self) -> None:
        """Back to rest: no reading accepted yet, u = 0, the kind's initial state."""
        self._check(_lib.fj_ctrl_reset(self.handle), "reset")
        self._out = _lib.CtrlOutput()

    def configure(self, config: Mapping | Config) -> None:
        """New configuration at run time: a `Config` replaces the whole one; a
        mapping overrides only the keys it names (e.g. ``{"controller":
        {"surface_gains": [...]}}``). Validated; on failure nothing changes.
        Same kind: the controller's states are kept; another kind starts at rest."""
        if isinstance(config, Config):
            new = config
        else:
            new = Config(resolve(_merged(self.config.to_dict(), config)))
        cfg = new.to_c()
        status = _lib.fj_ctrl_configure(self.handle, cfg.buffer, _lib.CONFIG_SIZE)
        if status != _lib.OK:
            message = (_lib.fj_ctrl_last_error(self.handle) or b"").decode() or _lib.status_string(status)
            raise ConfigError(f"configure: {message}", status)
        self.config = new
        self._refresh_kind()

    # -- stepping ----------------------------------------------------------------
    def _step(self) -> float:
        status = _lib.fj_ctrl_step(self.handle, ctypes.byref(self._in), ctypes.sizeof(self._in),
                                   ctypes.byref(self._out), ctypes.sizeof(self._out))
        if status < 0:
            self._check(status, "step")
        return self._out.u

    def step(self, y: float, y_ref: float, y_ref_dot: float = 0.0, *y_ref_higher: float) -> float:
        """One sample from the measured q1 = y [rad] and the reference y_d,
        y_d' at this sample (ADSC), followed by y_d'', y_d''', y_d'''' for the
        kinds that read them (lqg: `reference_order` 4); returns u [N m] to hold
        until the next sample. A rejected reading returns the held u (see
        `status`); a non-finite reference raises FlexjointError."""
        if self.reads_full_state:
            raise FlexjointError(f"step: kind {self.kind} reads the full state; use step_state(x, y_ref_derivs)",
                                 _lib.ERR_BAD_KIND)
        d = [y_ref, y_ref_dot, *y_ref_higher]
        if len(d) > 5 or len(d) < self.reference_order + 1:
            raise FlexjointError(f"step: kind {self.kind} needs the reference and its derivatives up to order "
                                 f"{self.reference_order} (got {len(d)} values)", _lib.ERR_BAD_LENGTH)
        self._in.y = y
        self._in.y_ref[:] = [float(v) for v in d] + [0.0] * (5 - len(d))
        return self._step()

    def step_state(self, x, y_ref_derivs) -> float:
        """One sample from the measured full state x = [q1, q1', q2, q2'] and
        y_ref_derivs = [y_d, y_d', ...] (backstepping needs up to y_d'''', DSC
        up to y_d'; see `reference_order`). Any kind accepts it (ADSC reads
        x[0] as y)."""
        xs = [float(v) for v in x]
        if len(xs) != 4:
            raise FlexjointError(f"step_state: x must hold 4 values, got {len(xs)}", _lib.ERR_BAD_LENGTH)
        d = [float(v) for v in np.atleast_1d(y_ref_derivs)]
        if not self.reference_order + 1 <= len(d) <= 5:
            raise FlexjointError(f"step_state: kind {self.kind} needs y_ref_derivs with "
                                 f"{self.reference_order + 1}..5 values [y_d, y_d', ...], got {len(d)}",
                                 _lib.ERR_BAD_LENGTH)
        self._in.y = xs[0]
        self._in.x[:] = xs
        self._in.y_ref[:] = d + [0.0] * (5 - len(d))
        return self._step()

    # -- the last step ---------------------------------------------------------
    @property
    def u(self) -> float:
        return self._out.u

    @property
    def status(self) -> int:
        """Status of the last step: 0 ok, MEASUREMENT_REJECTED (3), CONTROLLER_FAULT (2)."""
        return self._out.status

    @property
    def status_name(self) -> str:
        return _lib.STATUS_NAMES.get(self.status, "unknown")

    @property
    def flags(self) -> int:
        """Bits: 1 u clamped, 2 theta_hat projected, 4 reading rejected, 8 re-acquired,
        64 lqg supervisor on a reduced bandwidth / aof limit-cycle supervisor on a reduced loop gain."""
        return self._out.flags

    @property
    def theta_hat(self) -> np.ndarray:
        return np.array(self._out.theta_hat[:])

    @property
    def z_hat(self) -> np.ndarray:
        return np.array(self._out.z_hat[:])

    @property
    def surfaces(self) -> np.ndarray:
        return np.array(self._out.surfaces[:])

    # -- state -------------------------------------------------------------------
    @property
    def state_size(self) -> int:
        n = ctypes.c_size_t()
        self._check(_lib.fj_ctrl_state_size(self.handle, ctypes.byref(n)), "state_size")
        return n.value

    @property
    def state(self) -> np.ndarray:
        """The whole changing state as a flat float64 vector; assigning one from
        a controller of the same kind continues bit-identically."""
        out = np.empty(self.state_size)
        self._check(_lib.fj_ctrl_get_state(self.handle, _dp(out), out.size), "state")
        return out

    @state.setter
    def state(self, value) -> None:
        v = np.ascontiguousarray(value, dtype=np.float64).ravel()
        self._check(_lib.fj_ctrl_set_state(self.handle, _dp(v), v.size), "state")

    # -- batch -------------------------------------------------------------------
    def replay(self, y, y_ref, y_ref_dot) -> dict:
        """Run a recorded measurement through the controller in one C call:
        what would it have commanded? y, y_ref, y_ref_dot: arrays of n samples
        (ADSC). Continues from the current state. Returns a dict of arrays:
        u (n), status (n), flags (n), theta_hat, z_hat, surfaces (n, 4)."""
        yv = _f64(y, "y").ravel()
        ref = np.column_stack([_f64(y_ref, "y_ref").ravel(), _f64(y_ref_dot, "y_ref_dot").ravel()]) \
            if np.size(y_ref) == np.size(y_ref_dot) else None
        if ref is None or ref.shape[0] != yv.size:
            raise FlexjointError(f"replay: y, y_ref, y_ref_dot must have the same length "
                                 f"(got {np.size(y)}, {np.size(y_ref)}, {np.size(y_ref_dot)})", _lib.ERR_BAD_LENGTH)
        if self.reads_full_state:
            raise FlexjointError(f"replay: kind {self.kind} reads the full state; use replay_state(x, y_ref_derivs)",
                                 _lib.ERR_BAD_KIND)
        return self._run(yv.size, y=yv, ref=np.ascontiguousarray(ref))

    def replay_state(self, x, y_ref_derivs) -> dict:
        """As `replay` from recorded full states x (n, 4) and y_ref_derivs
        (n, m + 1) = [y_d, y_d', ...] per sample (m >= reference_order)."""
        xv = _f64(x, "x")
        if xv.ndim != 2 or xv.shape[1] != 4:
            raise FlexjointError(f"replay_state: x must have shape (n, 4), got {xv.shape}", _lib.ERR_BAD_LENGTH)
        ref = _f64(y_ref_derivs, "y_ref_derivs")
        if ref.ndim == 1:
            ref = ref[:, None]
        if ref.ndim != 2 or ref.shape[0] != xv.shape[0]:
            raise FlexjointError(f"replay_state: y_ref_derivs must have shape (n, m + 1) with n = {xv.shape[0]}, "
                                 f"got {ref.shape}", _lib.ERR_BAD_LENGTH)
        return self._run(xv.shape[0], x=np.ascontiguousarray(xv), ref=np.ascontiguousarray(ref))

    def _run(self, n: int, ref: np.ndarray, y: np.ndarray | None = None, x: np.ndarray | None = None) -> dict:
        out = {o.name: np.empty((n, o.cols) if o.cols > 1 else n, dtype=np.int32 if o.is_int else np.float64)
               for o in _lib.CTRL_OUTPUTS}
        b = _lib.CtrlRunBuffers()
        b.y, b.y_len = _dp(y), 0 if y is None else y.size
        b.x, b.x_len = _dp(x), 0 if x is None else x.size
        b.y_ref, b.y_ref_len, b.y_ref_order = _dp(ref), ref.size, ref.shape[1] - 1
        for o in _lib.CTRL_OUTPUTS:
            setattr(b, o.name, _dp(out[o.name], o.ctype))
            setattr(b, o.name + "_len", out[o.name].size)
        done = ctypes.c_size_t()
        status = _lib.fj_ctrl_run(self.handle, n, ctypes.byref(b), ctypes.sizeof(b), ctypes.byref(done))
        if status < 0:
            self._check(status, "replay")
        if n > 0:
            for o in _lib.CTRL_OUTPUTS:  # the last sample is the controller's last output
                last = out[o.name][-1]
                if o.cols > 1:
                    getattr(self._out, o.name)[:] = last
                else:
                    setattr(self._out, o.name, int(last) if o.is_int else float(last))
        return out

    def __repr__(self) -> str:
        alive = "closed" if not self._finalizer.alive else f"kind={self.kind}"
        return f"<flexjoint.Controller {alive}>"

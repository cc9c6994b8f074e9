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

import math
import numbers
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


def _short(v) -> str:
    text = repr(v)
    return text if len(text) <= 60 else text[:40] + f"... ({type(v).__name__})"


def _real(where: str, v) -> float:
    """A real number (int, float, a NumPy real scalar or 0-d array) as a float; anything else (a string,
    even "0.1"; a bool; None; a complex; a list; an int beyond the double range) is a FlexjointError."""
    if type(v) is float:
        return v
    if isinstance(v, np.ndarray) and v.ndim == 0 and v.dtype.kind in "iuf":
        v = v[()]
    if isinstance(v, numbers.Real) and not isinstance(v, (bool, np.bool_)):
        try:
            return float(v)
        except (OverflowError, TypeError, ValueError):
            pass
    raise FlexjointError(f"{where} must be a real number, got {_short(v)}", _lib.ERR_OUT_OF_RANGE)


def _raw(a, what: str) -> np.ndarray:
    """`a` as an array of real numbers without a copy where it already is one (a NumPy array, a broadcast
    view); strings, None, objects and complex values are the FlexjointError "`what`, got ..."."""
    try:
        raw = np.asarray(a)
    except (TypeError, ValueError, OverflowError):
        raw = None
    if raw is None or raw.dtype.kind not in "iuf":
        raise FlexjointError(f"{what}, got {_short(a)}", _lib.ERR_OUT_OF_RANGE)
    return raw


def _f64(a, what: str) -> np.ndarray:
    """As _raw, as a contiguous float64 array."""
    return np.ascontiguousarray(_raw(a, what), dtype=np.float64)


# Bytes per sample of a replay: the output arrays (u 8, status 4, flags 4, theta_hat, z_hat, surfaces
# 3 x 32) and the inputs' float64 copies (replay: y, y_ref, y_ref_dot; replay_state: x and m + 1 derivatives).
REPLAY_OUTPUT_BYTES = 8 + 4 + 4 + 3 * 32


def _check_replay_size(config: Config, n: int, input_bytes: int, what: str) -> None:
    """Refuse (before allocating) a replay whose arrays would exceed simulation.max_output_bytes."""
    from .config import _human_bytes
    limit = config.data["simulation"]["max_output_bytes"]
    need = n * (REPLAY_OUTPUT_BYTES + input_bytes)
    if need > limit:
        fit = max(1, limit // (REPLAY_OUTPUT_BYTES + input_bytes))
        raise ConfigError(f"{what}: {n} samples would take {_human_bytes(need)} of arrays "
                          f"({REPLAY_OUTPUT_BYTES + input_bytes} B per sample; simulation.max_output_bytes = "
                          f"{_human_bytes(limit)}): replay at most {fit} samples per call (the controller continues "
                          "from its state), or raise simulation.max_output_bytes", _lib.ERR_OUT_OF_RANGE)


def _dp(a: np.ndarray | None):
    return _lib.array_ptr(a)


class Controller(_lib.HandleOwner):
    """One controller (kind backstepping, dsc, adsc or lqg) behind the C handle
    fj_ctrl. `step` per sample; `replay` for a whole logged run in one C call.
    Use as a context manager or call `close()`; it is also freed when garbage
    collected.

    Threads: distinct Controllers are independent and may be used from different
    threads at once (the C calls release the GIL, so they run in parallel). One
    Controller is not thread-safe: its calls take no lock, so two threads must
    not call it at the same time (serialize them, e.g. own it in the control
    thread); handing it to another thread between calls is fine. Bad arguments
    raise FlexjointError (ConfigError for a configuration) and change nothing."""

    _closed_message = "controller is closed"

    def __init__(self, config: Mapping | Config | None = None):
        self.config = config if isinstance(config, Config) else Config(config)
        cfg = self.config.to_c()  # the same fj_config: the controller reads dt, the nominal plant, controller.*
        status, handle, message = _lib.create(_lib.fj_ctrl_create, cfg.buffer, _lib.CtrlHandle)
        if status != _lib.OK:
            raise ConfigError(message, status)
        self._handle = handle
        self._finalizer = weakref.finalize(self, _lib.fj_ctrl_destroy, handle)
        self._in = _lib.CtrlInput()
        self._out = _lib.CtrlOutput()
        self._next = _lib.CtrlOutput()
        self._refresh_kind()

    def _check(self, status: int, what: str) -> int:
        return _lib.check(status, self.handle, what, last_error=_lib.fj_ctrl_last_error)

    def _refresh_kind(self) -> None:
        status, order = _lib.call_out(_lib.fj_ctrl_reference_order, self.handle, ctype=_lib.c_int32)
        self._check(status, "reference_order")
        self.reference_order = order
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
        elif isinstance(config, Mapping):
            new = Config(resolve(_merged(self.config.to_dict(), config)))
        else:
            raise ConfigError(f"configure: expected a mapping or a Config, got {type(config).__name__}")
        cfg = new.to_c()
        status = _lib.fj_ctrl_configure(self.handle, cfg.buffer, _lib.CONFIG_SIZE)
        if status != _lib.OK:
            message = (_lib.fj_ctrl_last_error(self.handle) or b"").decode() or _lib.status_string(status)
            raise ConfigError(f"configure: {message}", status)
        self.config = new
        self._refresh_kind()

    # -- stepping ----------------------------------------------------------------
    def _step(self) -> float:
        # into a second output struct, swapped in only when the step was accepted: a refused step
        # (negative status) leaves u, status, flags and the estimates of the last step as they were
        status = _lib.fj_ctrl_step(self.handle, *_lib.struct_args(self._in), *_lib.struct_args(self._next))
        if status < 0:
            self._check(status, "step")
        self._out, self._next = self._next, self._out
        return self._out.u

    def step(self, y: float, y_ref: float, y_ref_dot: float = 0.0, *y_ref_higher: float,
             y_motor: float | None = None) -> float:
        """One sample from the measured q1 = y [rad] and the reference y_d,
        y_d' at this sample (ADSC), followed by y_d'', y_d''', y_d'''' for the
        kinds that read them (lqg: `reference_order` 4); returns u [N m] to hold
        until the next sample. y_motor: the measured q2 [rad] (dob with
        controller.dob.sensor = "motor" reads it instead of y; None: NaN, a
        rejected reading for that kind). A rejected reading returns the held u (see
        `status`); a non-finite reference raises FlexjointError."""
        if self.reads_full_state:
            raise FlexjointError(f"step: kind {self.kind} reads the full state; use step_state(x, y_ref_derivs)",
                                 _lib.ERR_BAD_KIND)
        n = 2 + len(y_ref_higher)
        if n > 5 or n < self.reference_order + 1:
            raise FlexjointError(f"step: kind {self.kind} needs the reference and its derivatives up to order "
                                 f"{self.reference_order} (got {n} values)", _lib.ERR_BAD_LENGTH)
        yv = _real("step: y", y)
        d = [_real("step: y_ref", y_ref), _real("step: y_ref_dot", y_ref_dot)]
        d += [_real(f"step: y_ref derivative {m}", v) for m, v in enumerate(y_ref_higher, start=2)]
        self._in.y = yv
        self._in.y_motor = math.nan if y_motor is None else _real("step: y_motor", y_motor)
        self._in.y_ref[:] = d + [0.0] * (5 - n)
        return self._step()

    def step_state(self, x, y_ref_derivs) -> float:
        """One sample from the measured full state x = [q1, q1', q2, q2'] and
        y_ref_derivs = [y_d, y_d', ...] (backstepping needs up to y_d'''', DSC
        up to y_d'; see `reference_order`). Any kind accepts it (ADSC reads
        x[0] as y)."""
        xa = _f64(x, "step_state: x must be 4 real numbers")
        if xa.ndim != 1 or xa.size != 4:
            raise FlexjointError(f"step_state: x must hold 4 values, got shape {xa.shape}", _lib.ERR_BAD_LENGTH)
        xs = xa.tolist()
        da = _f64(y_ref_derivs, "step_state: y_ref_derivs must be real numbers [y_d, y_d', ...]")
        if da.ndim > 1:
            raise FlexjointError(f"step_state: y_ref_derivs must be real numbers [y_d, y_d', ...], got an array "
                                 f"of shape {da.shape}", _lib.ERR_BAD_LENGTH)
        d = np.atleast_1d(da).tolist()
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
        status, n = _lib.call_out(_lib.fj_ctrl_state_size, self.handle, ctype=_lib.c_size_t)
        self._check(status, "state_size")
        return n

    @property
    def state(self) -> np.ndarray:
        """The whole changing state as a flat float64 vector; assigning one from
        a controller of the same kind continues bit-identically."""
        out = np.empty(self.state_size)
        self._check(_lib.fj_ctrl_get_state(self.handle, _dp(out), out.size), "state")
        return out

    @state.setter
    def state(self, value) -> None:
        v = _f64(value, "state: expected real numbers (a vector of Controller.state_size)").ravel()
        self._check(_lib.fj_ctrl_set_state(self.handle, _dp(v), v.size), "state")

    # -- batch -------------------------------------------------------------------
    def replay(self, y, y_ref, y_ref_dot, *y_ref_higher) -> dict:
        """Run a recorded measurement through the controller in one C call:
        what would it have commanded? y, y_ref, y_ref_dot (and, as `step` takes
        them, the higher derivatives of y_d for the kinds that read them: lqg,
        aof): arrays of n samples. Continues from the current state; the same as
        n calls of `step`, bit for bit. Returns a dict of arrays: u (n), status
        (n), flags (n), theta_hat, z_hat, surfaces (n, 4). Refused (before
        anything is allocated) when its arrays would exceed
        simulation.max_output_bytes: replay a long log in pieces."""
        if self.reads_full_state:
            raise FlexjointError(f"replay: kind {self.kind} reads the full state; use replay_state(x, y_ref_derivs)",
                                 _lib.ERR_BAD_KIND)
        m = 2 + len(y_ref_higher)
        if m > 5 or m < self.reference_order + 1:
            raise FlexjointError(f"replay: kind {self.kind} needs the reference and its derivatives up to order "
                                 f"{self.reference_order} (got {m} arrays)", _lib.ERR_BAD_LENGTH)
        names = ["y", "y_ref", "y_ref_dot"] + [f"y_ref derivative {k}" for k in range(2, m)]
        arrays = [_raw(a, f"replay: {name} must be real numbers")
                  for a, name in zip((y, y_ref, y_ref_dot, *y_ref_higher), names)]
        sizes = [a.size for a in arrays]
        if len(set(sizes)) != 1:
            raise FlexjointError(f"replay: {', '.join(names)} must have the same length (got "
                                 f"{', '.join(str(n) for n in sizes)})", _lib.ERR_BAD_LENGTH)
        _check_replay_size(self.config, sizes[0], (1 + m) * 8, "replay")   # before any copy is made
        yv = np.ascontiguousarray(arrays[0], dtype=np.float64).ravel()
        ref = np.empty((sizes[0], m))
        for j, a in enumerate(arrays[1:]):
            ref[:, j] = a.ravel()
        return self._run(yv.size, y=yv, ref=ref)

    def replay_state(self, x, y_ref_derivs) -> dict:
        """As `replay` from recorded full states x (n, 4) and y_ref_derivs
        (n, m + 1) = [y_d, y_d', ...] per sample (m >= reference_order)."""
        xr = _raw(x, "replay_state: x must be real numbers")
        if xr.ndim != 2 or xr.shape[1] != 4:
            raise FlexjointError(f"replay_state: x must have shape (n, 4), got {xr.shape}", _lib.ERR_BAD_LENGTH)
        rr = _raw(y_ref_derivs, "replay_state: y_ref_derivs must be real numbers")
        if rr.ndim == 1:
            rr = rr[:, None]
        if rr.ndim != 2 or rr.shape[0] != xr.shape[0]:
            raise FlexjointError(f"replay_state: y_ref_derivs must have shape (n, m + 1) with n = {xr.shape[0]}, "
                                 f"got {rr.shape}", _lib.ERR_BAD_LENGTH)
        _check_replay_size(self.config, xr.shape[0], 8 * (4 + rr.shape[1]), "replay_state")  # before any copy
        return self._run(xr.shape[0], x=np.ascontiguousarray(xr, dtype=np.float64),
                         ref=np.ascontiguousarray(rr, dtype=np.float64))

    def _run(self, n: int, ref: np.ndarray, y: np.ndarray | None = None, x: np.ndarray | None = None) -> dict:
        out = {o.name: np.empty((n, o.cols) if o.cols > 1 else n, dtype=np.int32 if o.is_int else np.float64)
               for o in _lib.CTRL_OUTPUTS}
        b = _lib.CtrlRunBuffers()
        b.y, b.y_len = _dp(y), 0 if y is None else y.size
        b.x, b.x_len = _dp(x), 0 if x is None else x.size
        b.y_ref, b.y_ref_len, b.y_ref_order = _dp(ref), ref.size, ref.shape[1] - 1
        for o in _lib.CTRL_OUTPUTS:
            setattr(b, o.name, _lib.array_ptr(out[o.name], o.ctype))
            setattr(b, o.name + "_len", out[o.name].size)
        status, _ = _lib.call_out(_lib.fj_ctrl_run, self.handle, n, *_lib.struct_args(b), ctype=_lib.c_size_t)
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

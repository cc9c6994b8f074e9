"""python-control adapter (extra ``flexjoint[control]``; public name
``flexjoint.control``).

- :func:`controller_system` (config): the controller of the configuration as
  a discrete-time ``control.NonlinearIOSystem`` with dt = simulation.dt whose
  state is the controller's whole internal state (``Controller.state``, a flat
  vector), so ``input_output_response``, ``interconnect``,
  ``find_operating_point`` and ``linearize`` work on it. Inputs: ADSC (and the
  other output-feedback kinds) ``y`` (= q1 measured) [rad], ``y_ref`` [rad],
  ``y_ref_dot`` [rad/s]; the full-state baselines ``q1, q1_dot, q2, q2_dot``
  and the reference up to the derivative the kind reads: DSC ``y_ref,
  y_ref_dot``, backstepping ``y_ref, y_ref_dot, y_ref_d2, y_ref_d3, y_ref_d4``
  (y_d and its first four derivatives, for its analytic alpha_i').
  Output ``u`` [N m]. The output has direct feedthrough (u[k] depends on the
  reading at k), exactly as ``flexjoint.simulate`` samples its loop. The
  state's discrete entries (kind, booleans, counters, flags, status; mask
  ``sys.discrete_states``) are rounded before each step, so finite
  differences see them as piecewise constant.
- :func:`plant_system` (config): the sampled plant, eq. (1), as the library
  integrates it (classic RK4 with u held over the sample, simulation.plant_substeps
  sub-steps, the configured disturbance d(t) at the stage times and the timed
  plant_change entries); state and outputs ``q1, q1_dot, q2, q2_dot``, input ``u``.
- :func:`closed_loop_system` (config): the two interconnected
  (``control.interconnect``), external inputs the reference signals,
  outputs the plant state and u.
- :func:`reference_inputs` (config, t): the reference input array of a
  configuration for ``input_output_response`` (with the start-up transition
  of reference.transition_time, as simulate); :func:`sample_times` the
  sample times of ``flexjoint.simulate``.

Not modelled by the plant system: the measurement effects of the plant
section (quantization, noise, delay are ``flexjoint.simulate``'s simulation
features): the controller reads q1 exactly.

A call the library refuses (a negative status: a non-finite reference, a
state that is not one) raises ``FlexjointError`` with the C library's message
from the update/output function. The step's own events are not exceptions, as
in ``flexjoint.Controller``: a rejected measurement holds the safe u, a
controller fault (non-finite law) gives u = 0; both are in the state's status
entry and in ``sys.controller.status`` after the call.
"""
from __future__ import annotations

import math
from typing import Mapping

import numpy as np

from ..config import Config
from ._reference import reference_derivatives

try:
    import control as _ct
except ImportError as _exc:  # pragma: no cover - exercised only without the extra
    raise ImportError("flexjoint.control needs python-control: pip install 'flexjoint[control]'") from _exc

__all__ = ["STATE_NAMES", "REFERENCE_NAMES", "controller_inputs", "reference_names", "controller_system",
           "plant_system", "closed_loop_system", "reference_inputs", "sample_times"]

STATE_NAMES = ["q1", "q1_dot", "q2", "q2_dot"]
REFERENCE_NAMES = ["y_ref", "y_ref_dot", "y_ref_d2", "y_ref_d3", "y_ref_d4"]


def _config(config) -> Config:
    return config if isinstance(config, Config) else Config(config)


def _describe(cfg: Config) -> tuple[bool, int]:
    """(reads the full state, highest reference derivative it reads) of the
    configuration's controller, as the library reports them."""
    from ..controller import Controller
    with Controller(cfg) as c:
        return bool(c.reads_full_state), max(1, int(c.reference_order))


def reference_names(config: Mapping | Config | None = None) -> list[str]:
    """The reference input names of the configuration's controller: y_ref and
    its derivatives up to the order the kind reads (1 for adsc and dsc, 4 for
    backstepping)."""
    return REFERENCE_NAMES[:_describe(_config(config))[1] + 1]


def controller_inputs(config: Mapping | Config | None = None) -> list[str]:
    """Input names of :func:`controller_system` for the configuration."""
    cfg = _config(config)
    full, order = _describe(cfg)
    return (STATE_NAMES if full else ["y"]) + REFERENCE_NAMES[:order + 1]


def _discrete_entries(ctrl) -> np.ndarray:
    """Which entries of the controller's flat state are discrete (the kind,
    booleans, counters, flags, status): the ones the library's own validation
    (fj_ctrl_set_state) refuses to take half-way between valid values."""
    from .._lib import FlexjointError
    s0 = np.array(ctrl.state, dtype=float)
    out = np.zeros(s0.size, dtype=bool)
    for i in range(s0.size):
        v = s0.copy()
        v[i] += 0.5
        try:
            ctrl.state = v
        except FlexjointError:
            out[i] = True
    ctrl.state = s0
    return out


class _Stepper:
    """Pure functions (state, inputs) -> (u, next state) over one Controller
    handle: set the state, step, read u and the state back. The discrete
    entries of the state are rounded to the nearest integer first, so that
    finite differences (linearize) and root finding (find_operating_point)
    may move them by a small amount: their Jacobian is then zero, as it is for
    a piecewise-constant quantity. The last call is cached, since python-control
    evaluates the update and the output (and the output repeatedly while it
    resolves the interconnection) at the same point."""

    def __init__(self, cfg: Config):
        from ..controller import Controller
        self.ctrl = Controller(cfg)
        self.full_state = bool(self.ctrl.reads_full_state)
        self.state0 = np.array(self.ctrl.state, dtype=float)
        self.discrete = _discrete_entries(self.ctrl)
        self._key = None
        self._val = None

    def __call__(self, x, u):
        x = np.array(x, dtype=float)
        u = np.asarray(u, dtype=float)
        key = (x.tobytes(), u.tobytes())
        if key != self._key:
            c = self.ctrl
            x[self.discrete] = np.round(x[self.discrete])
            c.state = x
            if self.full_state:
                uk = c.step_state(u[:4], u[4:])
            else:
                uk = c.step(u[0], u[1], u[2])
            self._val = (float(uk), np.array(c.state, dtype=float))
            self._key = key
        return self._val


def controller_system(config: Mapping | Config | None = None, *, name: str = "controller",
                      inputs: list[str] | None = None, output_name: str = "u"):
    """Discrete-time ``control.NonlinearIOSystem`` of the controller (dt =
    simulation.dt). Its initial state (after reset) is ``sys.x0``
    (``sys.nstates`` values: the controller's flat internal state). Input
    names (see the module doc) can be renamed with ``inputs``, the output
    with ``output_name``."""
    cfg = _config(config)
    stepper = _Stepper(cfg)
    names = controller_inputs(cfg)
    if inputs is not None:
        if len(inputs) != len(names):
            raise ValueError(f"controller_system: {len(names)} input names expected ({', '.join(names)}), "
                             f"got {len(inputs)}")
        names = list(inputs)
    n = stepper.state0.size

    def update(t, x, u, params):
        return stepper(x, u)[1]

    def output(t, x, u, params):
        return np.array([stepper(x, u)[0]])

    sys = _ct.nlsys(update, output, inputs=names, outputs=[output_name], states=[f"xc[{i}]" for i in range(n)],
                    dt=float(cfg.data["simulation"]["dt"]), name=name)
    sys.x0 = stepper.state0.copy()
    sys.controller = stepper.ctrl   # the handle behind it (diagnostics: theta_hat, status after a call)
    sys.discrete_states = stepper.discrete.copy()   # mask of the state's discrete entries
    return sys


def _disturbance(dist: dict, t: float) -> float:
    if dist["kind"] == "sine":
        return dist["amplitude"] * math.sin(dist["frequency"] * t)
    if dist["kind"] == "step":
        return dist["amplitude"] if t >= dist["step_time"] else 0.0
    return 0.0


def plant_system(config: Mapping | Config | None = None, *, name: str = "plant"):
    """Discrete-time ``control.NonlinearIOSystem`` of the sampled plant:
    x[k+1] = RK4 over [k dt, (k+1) dt] with u[k] held (plant_substeps
    sub-steps), the configured disturbance and plant changes; outputs = the
    state [q1, q1_dot, q2, q2_dot] (no feedthrough). ``sys.x0`` = plant.x0."""
    from ..model import plant_rhs

    cfg = _config(config)
    data = cfg.data
    dt = float(data["simulation"]["dt"])
    m = int(data["simulation"]["plant_substeps"])
    hs = dt / m
    base = {k: float(data["plant"][k]) for k in ("I", "J", "K", "Mgl")}
    changes = sorted(data["plant_change"], key=lambda c: c["t"])
    dist = data["disturbance"]

    def params_at(t):
        p = dict(base)
        for c in changes:
            if c["t"] <= t + 1e-9 * dt:
                p.update({q: v for q, v in c.items() if q != "t"})
        return p

    def update(t, x, u, params):
        p = params_at(t)
        x = np.asarray(x, dtype=float)
        uk = float(np.asarray(u).reshape(-1)[0])
        for j in range(m):
            t0 = t + j * hs
            d0, dm, d1 = (_disturbance(dist, s) for s in (t0, t0 + 0.5 * hs, t0 + hs))
            k1 = plant_rhs(t0, x, uk, d0, **p)
            k2 = plant_rhs(t0, x + 0.5 * hs * k1, uk, dm, **p)
            k3 = plant_rhs(t0, x + 0.5 * hs * k2, uk, dm, **p)
            k4 = plant_rhs(t0, x + hs * k3, uk, d1, **p)
            x = x + (hs / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)
        return x

    def output(t, x, u, params):
        return np.asarray(x, dtype=float)

    sys = _ct.nlsys(update, output, inputs=["u"], outputs=list(STATE_NAMES), states=list(STATE_NAMES), dt=dt,
                    name=name)
    sys.x0 = np.array(data["plant"]["x0"], dtype=float)
    return sys


def closed_loop_system(config: Mapping | Config | None = None, *, name: str = "closed_loop"):
    """``control.interconnect`` of :func:`controller_system` and
    :func:`plant_system`: external inputs = the reference names of the kind
    (:func:`reference_names`),
    outputs ``q1, q1_dot, q2, q2_dot, u``; state = plant state then controller
    state, initial state ``sys.x0``. The measurement is q1 (the full state for
    the baselines), read exactly."""
    cfg = _config(config)
    ctrl = controller_system(cfg)
    plant = plant_system(cfg)
    refs = reference_names(cfg)
    if _describe(cfg)[0]:
        conns = [[f"controller.{s}", f"plant.{s}"] for s in STATE_NAMES]
    else:
        conns = [["controller.y", "plant.q1"]]
    conns.append(["plant.u", "controller.u"])
    sys = _ct.interconnect([plant, ctrl], connections=conns,
                           inplist=[f"controller.{r}" for r in refs], inputs=refs,
                           outlist=[f"plant.{s}" for s in STATE_NAMES] + ["controller.u"],
                           outputs=STATE_NAMES + ["u"], name=name)
    sys.x0 = np.concatenate([plant.x0, ctrl.x0])
    sys.controller = ctrl.controller
    return sys


def sample_times(config: Mapping | Config | None = None) -> np.ndarray:
    """t = k dt, k = 0 .. round(duration / dt): the sample times of flexjoint.simulate."""
    cfg = _config(config)
    return np.arange(cfg.n_samples) * float(cfg.data["simulation"]["dt"])


def reference_inputs(config: Mapping | Config | None, t, y0: float | None = None) -> np.ndarray:
    """The reference inputs (rows in the order of :func:`reference_names`) at
    times t, for ``control.input_output_response(sys, t, reference_inputs(cfg,
    t), sys.x0)``: the configuration's sum of sines, with the start-up
    transition (reference.transition_time > 0) from y0 as flexjoint.simulate
    applies it (default y0 = plant.x0[0], the exact first reading)."""
    cfg = _config(config)
    order = len(reference_names(cfg)) - 1
    if y0 is None:
        y0 = float(cfg.data["plant"]["x0"][0])
    return reference_derivatives(cfg, t, order, y0)

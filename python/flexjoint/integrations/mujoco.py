"""MuJoCo plant of the single-link flexible joint (extra ``flexjoint[mujoco]``).

:func:`model_xml` writes an MJCF model whose dynamics ARE eq. (1) of the
paper notes for a configuration's ``plant`` section::

    I q1'' + Mgl sin q1 + K (q1 - q2) = 0            (link, hinge "q1")
    J q2'' + K (q2 - q1)              = u            (motor rotor, hinge "q2")

How each term is made exact:

- two bodies on parallel hinges (axis y) hanging from the world, not from each
  other, so the joint-space inertia matrix is diagonal, diag(I, J), with no
  coupling term;
- the link carries a point-like mass m at distance l below its hinge (q1 = 0
  hangs down), m g l = Mgl, and a centroidal inertia I - m l^2, so that its
  inertia about the hinge is I and gravity gives the torque -Mgl sin q1; l is
  chosen so that m l^2 = I/2 (any 0 < m l^2 < I would do);
- the rotor's centre of mass is on its axis (no gravity torque), inertia J;
- a fixed tendon of length L = q1 - q2 with stiffness K and spring length 0:
  its passive force -K L gives -K (q1 - q2) on q1 and +K (q1 - q2) on q2;
- a motor actuator with gear 1 on q2: ctrl[0] = u [N m], unbounded (the
  controller's ``torque_limit`` is applied by the controller);
- no damping, friction, armature, joint limits or contacts.

``plant.x0`` is the keyframe "x0" (qpos = [q1, q2], qvel = [q1', q2']).
The MJCF does not contain ``disturbance`` (:class:`MujocoPlant` applies it as
``data.qfrc_applied[1] = -d``), ``plant_change`` (not modelled: change
``model.body_mass`` etc. yourself) and the measurement effects of the plant
section (quantization, noise, delay), which :func:`run_closed_loop` applies to
the q1 it reads.

:class:`MujocoPlant` steps the model with u held over each sample period
``simulation.dt`` (zero-order hold) in ``round(dt / timestep)`` MuJoCo steps;
:func:`run_closed_loop` puts :class:`flexjoint.Controller` in the loop at the
sample period. The integrator default is MuJoCo's classic RK4 with the
timestep ``dt / simulation.plant_substeps``, the same scheme as
:func:`flexjoint.simulate`'s plant, so the two trajectories agree to rounding;
with MuJoCo's default semi-implicit Euler they agree to O(timestep).
"""
from __future__ import annotations

import math
from typing import Mapping

import numpy as np

from ..config import Config, ConfigError
from ._reference import reference_derivatives

try:
    import mujoco as _mujoco
except ImportError as _exc:  # pragma: no cover - exercised only without the extra
    raise ImportError("flexjoint.integrations.mujoco needs MuJoCo: pip install 'flexjoint[mujoco]'") from _exc

__all__ = ["GRAVITY", "INTEGRATORS", "inertial_parameters", "model_xml", "load_model", "MujocoPlant",
           "reference_signal", "run_open_loop", "run_closed_loop"]

GRAVITY = 9.81
"""Gravitational acceleration of the model [m/s^2] (it only sets m and l)."""

INTEGRATORS = ("RK4", "Euler", "implicit", "implicitfast")


def _config(config) -> Config:
    return config if isinstance(config, Config) else Config(config)


def _plant(cfg: Config) -> dict:
    plant = cfg.data["plant"]
    p = {k: float(plant[k]) for k in ("I", "J", "K", "Mgl")}
    for key in ("I", "J", "K"):
        if not (math.isfinite(p[key]) and p[key] > 0.0):
            raise ConfigError(f"plant.{key} = {p[key]:g} must be finite and > 0")
    if not (math.isfinite(p["Mgl"]) and p["Mgl"] >= 0.0):
        raise ConfigError(f"plant.Mgl = {p['Mgl']:g} must be finite and >= 0")
    x0 = [float(v) for v in plant["x0"]]
    if not all(math.isfinite(v) for v in x0):
        raise ConfigError(f"plant.x0 = {x0} must be finite")
    p["x0"] = x0
    return p


def inertial_parameters(config: Mapping | Config | None = None) -> dict:
    """Link mass m [kg], centre-of-mass distance l [m] below the hinge and
    centroidal inertia I_c [kg m^2] of the link (m g l = Mgl, I_c + m l^2 = I),
    and the rotor inertia J, for a configuration's plant section."""
    p = _plant(_config(config))
    if p["Mgl"] == 0.0:
        m, l = 1.0, 0.0
    else:
        l = p["I"] * GRAVITY / (2.0 * p["Mgl"])      # m l^2 = Mgl l / g = I / 2
        m = p["Mgl"] / (GRAVITY * l)
    return {"link_mass": m, "com_distance": l, "link_inertia_com": p["I"] - m * l * l, "rotor_inertia": p["J"],
            "stiffness": p["K"], "I": p["I"], "J": p["J"], "K": p["K"], "Mgl": p["Mgl"]}


def _timestep(cfg: Config, timestep: float | None) -> tuple[float, int]:
    """(timestep, MuJoCo steps per sample period)."""
    dt = float(cfg.data["simulation"]["dt"])
    if timestep is None:
        n = int(cfg.data["simulation"]["plant_substeps"])
        return dt / n, n
    h = float(timestep)
    if not (math.isfinite(h) and 0.0 < h <= dt):
        raise ConfigError(f"MuJoCo timestep = {h:g} s must be in (0, simulation.dt = {dt:g} s]")
    n = int(round(dt / h))
    if abs(n * h - dt) > 1e-9 * dt:
        raise ConfigError(f"MuJoCo timestep = {h:g} s must divide simulation.dt = {dt:g} s")
    return dt / n, n


def _g(v: float) -> str:
    return repr(float(v))


def model_xml(config: Mapping | Config | None = None, *, timestep: float | None = None,
              integrator: str = "RK4") -> str:
    """MJCF text of the flexible joint for a configuration (mapping, Config or
    None for the defaults). timestep: MuJoCo's step [s], a divisor of
    simulation.dt (default dt / simulation.plant_substeps); integrator: one of
    INTEGRATORS (default "RK4")."""
    cfg = _config(config)
    if integrator not in INTEGRATORS:
        raise ConfigError(f"MuJoCo integrator = {integrator!r} must be one of {', '.join(INTEGRATORS)}")
    h, _ = _timestep(cfg, timestep)
    p = _plant(cfg)
    ip = inertial_parameters(cfg)
    m, l, ic, J, K = ip["link_mass"], ip["com_distance"], ip["link_inertia_com"], p["J"], p["K"]
    q1, w1, q2, w2 = p["x0"]
    vis = max(l, 0.3)                  # drawing length of the link [m]
    return f"""<mujoco model="flexjoint">
  <!-- Single-link flexible joint, eq. (1): I q1'' + Mgl sin q1 + K (q1 - q2) = 0,
       J q2'' + K (q2 - q1) = u.  I = {_g(p['I'])}, J = {_g(J)}, K = {_g(K)}, Mgl = {_g(p['Mgl'])}.
       Generated by flexjoint.integrations.mujoco.model_xml. -->
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>
  <option timestep="{_g(h)}" integrator="{integrator}" gravity="0 0 {_g(-GRAVITY)}">
    <flag contact="disable"/>
  </option>
  <worldbody>
    <body name="link" pos="0 0 0">
      <joint name="q1" type="hinge" axis="0 1 0" damping="0" armature="0" frictionloss="0"/>
      <!-- m g l = Mgl, I_com + m l^2 = I -->
      <inertial pos="0 0 {_g(-l)}" mass="{_g(m)}" diaginertia="{_g(ic)} {_g(ic)} {_g(ic)}"/>
      <geom name="link" type="capsule" fromto="0 0 0 0 0 {_g(-vis)}" size="0.03" contype="0" conaffinity="0"
            rgba="0.2 0.5 0.8 1"/>
    </body>
    <body name="rotor" pos="0 -0.15 0">
      <joint name="q2" type="hinge" axis="0 1 0" damping="0" armature="0" frictionloss="0"/>
      <inertial pos="0 0 0" mass="1" diaginertia="{_g(J)} {_g(J)} {_g(J)}"/>
      <geom name="rotor" type="cylinder" fromto="0 -0.03 0 0 0.03 0" size="0.1" contype="0" conaffinity="0"
            rgba="0.8 0.4 0.2 1"/>
      <geom name="rotor_mark" type="box" pos="0 0 -0.08" size="0.01 0.035 0.02" contype="0" conaffinity="0"
            rgba="1 1 1 1"/>
    </body>
  </worldbody>
  <tendon>
    <!-- length q1 - q2, passive force -K (q1 - q2) -->
    <fixed name="spring" stiffness="{_g(K)}" springlength="0" damping="0">
      <joint joint="q1" coef="1"/>
      <joint joint="q2" coef="-1"/>
    </fixed>
  </tendon>
  <actuator>
    <motor name="u" joint="q2" gear="1"/>
  </actuator>
  <sensor>
    <jointpos name="q1" joint="q1"/>
    <jointvel name="q1_dot" joint="q1"/>
    <jointpos name="q2" joint="q2"/>
    <jointvel name="q2_dot" joint="q2"/>
  </sensor>
  <keyframe>
    <key name="x0" qpos="{_g(q1)} {_g(q2)}" qvel="{_g(w1)} {_g(w2)}"/>
  </keyframe>
</mujoco>
"""


def load_model(config: Mapping | Config | None = None, *, timestep: float | None = None,
               integrator: str = "RK4"):
    """(mujoco.MjModel, mujoco.MjData) of :func:`model_xml`, data reset to
    the keyframe x0."""
    model = _mujoco.MjModel.from_xml_string(model_xml(config, timestep=timestep, integrator=integrator))
    data = _mujoco.MjData(model)
    _mujoco.mj_resetDataKeyframe(model, data, 0)
    _mujoco.mj_forward(model, data)
    return model, data


class MujocoPlant:
    """The MuJoCo model sampled at simulation.dt: :meth:`step` holds u for one
    sample period (zero-order hold) over ``substeps`` MuJoCo steps. The
    configuration's ``disturbance`` d(t) acts on the motor as
    ``qfrc_applied[1] = -d`` evaluated at the middle of each MuJoCo step
    (MuJoCo holds applied forces over a step; flexjoint.simulate evaluates d at
    the RK4 stage times, so with a disturbance the two differ by O(h^2)).

    >>> plant = MujocoPlant({"plant": {"x0": [0.5, 0, 0, 0]}})
    >>> x1 = plant.step(0.0)          # [q1, q1', q2, q2'] one sample later
    """

    def __init__(self, config: Mapping | Config | None = None, *, timestep: float | None = None,
                 integrator: str = "RK4"):
        self.config = _config(config)
        self.dt = float(self.config.data["simulation"]["dt"])
        self.timestep, self.substeps = _timestep(self.config, timestep)
        self.integrator = integrator
        self.model, self.data = load_model(self.config, timestep=timestep, integrator=integrator)
        dist = self.config.data["disturbance"]
        self._dist = None if dist["kind"] == "none" else dict(dist)

    def reset(self, x=None) -> None:
        """Back to the keyframe x0 (or to the state x = [q1, q1', q2, q2']), t = 0."""
        _mujoco.mj_resetDataKeyframe(self.model, self.data, 0)
        if x is not None:
            self.x = x
        _mujoco.mj_forward(self.model, self.data)

    @property
    def x(self) -> np.ndarray:
        """State [q1, q1', q2, q2'] (a copy)."""
        q, v = self.data.qpos, self.data.qvel
        return np.array([q[0], v[0], q[1], v[1]])

    @x.setter
    def x(self, x) -> None:
        x = np.asarray(x, dtype=float)
        if x.shape != (4,) or not np.all(np.isfinite(x)):
            raise ValueError(f"MujocoPlant.x must be 4 finite values [q1, q1', q2, q2'] (got {x!r})")
        self.data.qpos[:] = (x[0], x[2])
        self.data.qvel[:] = (x[1], x[3])

    @property
    def y(self) -> float:
        """The measured output q1 [rad]."""
        return float(self.data.qpos[0])

    @property
    def time(self) -> float:
        return float(self.data.time)

    def step(self, u: float) -> np.ndarray:
        """Hold u [N m] over one sample period; returns the new state."""
        u = float(u)
        if not math.isfinite(u):
            raise ValueError(f"MujocoPlant.step: u = {u!r} is not finite")
        self.data.ctrl[0] = u
        if self._dist is None:
            _mujoco.mj_step(self.model, self.data, nstep=self.substeps)
        else:
            for _ in range(self.substeps):
                self.data.qfrc_applied[1] = -self.disturbance(self.data.time + 0.5 * self.timestep)
                _mujoco.mj_step(self.model, self.data)
        return self.x

    def disturbance(self, t: float) -> float:
        """d(t) [N m] of the configuration (none: 0, sine: A sin(w t), step:
        A for t >= step_time)."""
        d = self._dist
        if d is None:
            return 0.0
        if d["kind"] == "sine":
            return d["amplitude"] * math.sin(d["frequency"] * t)
        return d["amplitude"] if t >= d["step_time"] else 0.0


def reference_signal(config: Mapping | Config | None, t, y0: float | None = None) -> tuple[np.ndarray, ...]:
    """The controller's reference at times t (scalar or array): (y_d, y_d',
    y_d'', y_d''', y_d''''), the configuration's sum of sines; with y0 (the
    first measured q1) and reference.transition_time > 0, plus the start-up
    transition flexjoint.simulate applies (from y0 at rest, time constant T)."""
    d = reference_derivatives(_config(config), t, 4, y0)
    if np.ndim(t) == 0:
        return tuple(float(v[0]) for v in d)
    return tuple(d)


def run_open_loop(config: Mapping | Config | None, u, *, timestep: float | None = None,
                  integrator: str = "RK4") -> np.ndarray:
    """States x[k] (N, 4) of the MuJoCo plant from x0 under the input sequence
    u[k] (N), u[k] held over [k dt, (k + 1) dt); x[k] is the state at k dt,
    before u[k] acts (the row convention of flexjoint.simulate)."""
    u = np.asarray(u, dtype=float)
    plant = MujocoPlant(config, timestep=timestep, integrator=integrator)
    x = np.empty((u.size, 4))
    for k, uk in enumerate(u):
        x[k] = plant.x
        plant.step(uk)
    return x


def run_closed_loop(config: Mapping | Config | None = None, *, duration: float | None = None,
                    timestep: float | None = None, integrator: str = "RK4", measurement: bool = True) -> dict:
    """The controller of the configuration (``flexjoint.Controller``) in the
    loop with the MuJoCo plant at simulation.dt: per sample, read q1 (the full
    state for the baselines), step the controller with the reference, hold u
    over the sample. The reference is the configuration's, with the start-up
    transition (reference.transition_time) from the first reading, as in
    flexjoint.simulate; y_ref in the result is the user's y_d. measurement: pass q1 through the plant section's
    measurement model (``plant.measurement_noise_std`` with the library's
    seeded noise sequence, ``encoder_counts_per_rev``, ``measurement_delay``:
    the same readings flexjoint.simulate makes); False reads q1 exactly.
    Returns numpy arrays t, x (N, 4), u, y_ref (y_d), y_ref_controller (the
    reference the controller was given), y_meas, status, theta_hat (N, 4)
    (NaN unless adsc)."""
    from ..controller import Controller
    from ._measurement import Measurement

    cfg = _config(config)
    dt = float(cfg.data["simulation"]["dt"])
    T = float(cfg.data["simulation"]["duration"] if duration is None else duration)
    n = int(round(T / dt)) + 1
    t = np.arange(n) * dt
    kind = cfg.data["controller"]["kind"]
    plant = MujocoPlant(cfg, timestep=timestep, integrator=integrator)
    out = {"t": t, "x": np.empty((n, 4)), "u": np.empty(n), "y_ref": reference_derivatives(cfg, t, 0)[0],
           "y_meas": np.empty(n), "status": np.empty(n, dtype=np.int32), "theta_hat": np.full((n, 4), np.nan)}
    # the controller's reference, with the start-up transition from the first reading (set at k = 0)
    sensor = Measurement(cfg.data["plant"]) if measurement else None
    yd = None
    with Controller(cfg) as ctrl:
        for k in range(n):
            x = plant.x
            out["x"][k] = x
            y = sensor.measure(x[0]) if sensor is not None else x[0]
            out["y_meas"][k] = y
            if yd is None:
                yd = reference_derivatives(cfg, t, 4, y0=y)
                out["y_ref_controller"] = yd[0]
            if ctrl.reads_full_state:
                u = ctrl.step_state(x, yd[:, k])
            else:
                u = ctrl.step(y, yd[0, k], yd[1, k])
                if kind == "adsc":
                    out["theta_hat"][k] = ctrl.theta_hat
            out["u"][k] = u
            out["status"][k] = ctrl.status
            plant.step(u)
    return out

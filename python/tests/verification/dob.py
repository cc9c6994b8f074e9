"""Disturbance-observer output feedback with an adaptive feedforward (kind "dob"), the NumPy
reference of cpp/include/flexjoint/dob.hpp: the same sampled algorithm, written again from the
equations at the top of that header (read them there) with SciPy's matrix exponential and pole
placement; the two agree to ~1e-9 (cpp/tests/test_dob.cpp replays this module's runs from the
fixture cpp/tests/data/dob_reference.inc; python/tests/test_dob.py keeps the fixture fresh).

In short, xi = [q1, q1', q2, q2', d] of the nominal model linearized at q1 = 0 (gravity residue
Mgl (sin q1 - q1) a known input at the mid-sample angle), exact ZOH:
  observer  xi-_k = Phi xi+_{k-1} + Gu (u_{k-1} - du_{k-1}) + Gg g,  xi+_k = xi-_k + L (y_k - C xi-_k),
            eig((I - L C) Phi) = exp(s dt): Butterworth-3 of radius w_o, elastic pair at
            max(w_r, 1.5 w_o) with damping zeta_o;
  control   u_k = clamp(u_ff(theta_a) + d_hat - F (x_hat - x_d)), eig(Phi4 - Gu4 F) = exp(s dt):
            Butterworth-2 of radius w_c, elastic pair at max(w_r, 1.5 w_c) with damping zeta_c;
  x_d = [y_d, y_d', q2(y_d), q2'(y_d)] by flatness, u_ff = theta . phi_ff(y_d at t + dt/2),
  theta_a = theta_nom + g (theta_hat - theta_nom), du = u_ff(theta_a) - u_ff(theta_nom),
  g_i -> 1 while the estimator's r_i <= threshold (else -> 0) at the rate 1 / 0.5 s.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg
import scipy.signal

from .estimator import START_PRIOR, EstimatorMirror, load_ratio

GATE_TIME = 0.5


@dataclass
class DobSettings:
    """controller.dob.* (0 = the gain rule) with the box and the limit."""
    bandwidth: float = 0.0
    observer_bandwidth: float = 0.0
    damping: float = 0.0
    observer_damping: float = 0.0
    sensor: str = "link"
    adaptation: bool = True
    regressor_bandwidth: float = 5.0
    forgetting_time: float = 20.0
    dead_zone: float = 0.0
    error_scale: float = 0.05
    identified_threshold: float = 0.1
    friction_bounds: tuple = (-0.05, 1.0, -0.05, 1.0)
    coulomb_velocity: float = 0.01
    torque_limit: float = math.inf
    theta_min: np.ndarray = field(default_factory=lambda: np.zeros(4))
    theta_max: np.ndarray = field(default_factory=lambda: np.zeros(4))


def theta_of(I, J, K, Mgl):
    return np.array([I + J, Mgl * J / K, Mgl, I * J / K])


def theta_box(I, J, K, Mgl, uncertainty=0.3):
    """The theta box of +-uncertainty ranges of I, J, K, Mgl (theta is monotone in each)."""
    lo, hi = 1.0 - uncertainty, 1.0 + uncertainty
    tmin = np.array([lo * (I + J), lo * Mgl * lo * J / (hi * K), lo * Mgl, lo * I * lo * J / (hi * K)])
    tmax = np.array([hi * (I + J), hi * Mgl * hi * J / (lo * K), hi * Mgl, hi * I * hi * J / (lo * K)])
    return tmin, tmax


def rule_gains(s: DobSettings, model):
    """dob.hpp 7.: (w_c, w_o, zeta_c, zeta_o, w_r, w_rmin) with the rule where a setting is 0."""
    I, J, K, Mgl = model
    wr = math.sqrt(K * (1.0 / I + 1.0 / J))
    lo = s.theta_min[0] / s.theta_max[3] if s.theta_max[3] > 0 else 0.0
    wrmin = math.sqrt(lo) if lo > 0 else wr
    wo = s.observer_bandwidth if s.observer_bandwidth > 0 else wrmin / 3.0
    wc = s.bandwidth if s.bandwidth > 0 else 0.4 * wrmin
    zc = s.damping if s.damping > 0 else 0.2
    zo = s.observer_damping if s.observer_damping > 0 else 0.2
    return wc, wo, zc, zo, wr, wrmin


def butterworth_poles(w, n):
    """w e^(j pi (2k + n - 1) / (2n)), k = 1..n: conjugate pairs (exactly), then the real pole."""
    out = []
    for k in range(1, n // 2 + 1):
        z = w * np.exp(1j * np.pi * (2 * k + n - 1) / (2 * n))
        out += [z, np.conj(z)]
    if n % 2:
        out.append(complex(-w, 0.0))
    return np.array(out)


def elastic_poles(w, zeta):
    im = w * math.sqrt(1 - zeta * zeta)
    return np.array([complex(-zeta * w, im), complex(-zeta * w, -im)])


def discretize(model, dt):
    """Phi (5x5), Gu, Gg of dob.hpp 1. (exact ZOH)."""
    I, J, K, Mgl = model
    ae = np.zeros((5, 5))
    ae[0, 1] = 1.0
    ae[1, 0] = -(K + Mgl) / I
    ae[1, 2] = K / I
    ae[2, 3] = 1.0
    ae[3, 0] = K / J
    ae[3, 2] = -K / J
    ae[3, 4] = -1.0 / J
    be = np.zeros((5, 2))
    be[3, 0] = 1.0 / J
    be[1, 1] = -Mgl / I
    m = np.zeros((7, 7))
    m[:5, :5] = ae * dt
    m[:5, 5:] = be * dt
    e = scipy.linalg.expm(m)
    return e[:5, :5], e[:5, 5].copy(), e[:5, 6].copy()


def design(model, s: DobSettings, dt):
    """Every gain of dob.hpp 1., 2. and 5. (SciPy's place_poles) as a dict."""
    wc, wo, zc, zo, wr, wrmin = rule_gains(s, model)
    phi, gu, gg = discretize(model, dt)
    sc = np.concatenate([butterworth_poles(wc, 2), elastic_poles(max(wr, 1.5 * wc), zc)])
    so = np.concatenate([butterworth_poles(wo, 3), elastic_poles(max(wr, 1.5 * wo), zo)])
    f = scipy.signal.place_poles(phi[:4, :4], gu[:4].reshape(4, 1), np.exp(sc * dt)).gain_matrix.reshape(4)
    sensor = 2 if s.sensor == "motor" else 0
    c = np.zeros((5, 1))
    c[sensor, 0] = 1.0
    lp = scipy.signal.place_poles(phi.T, c, np.exp(so * dt)).gain_matrix.reshape(5)
    return dict(phi=phi, gu=gu, gg=gg, F=f, L=np.linalg.solve(phi, lp), sensor=sensor, wc=wc, wo=wo, zc=zc, zo=zo,
                wr=wr, wrmin=wrmin, sc=sc, so=so, dt=dt)


def estimator_for(model, s: DobSettings, dt) -> EstimatorMirror:
    fb = s.friction_bounds
    lo = np.concatenate([s.theta_min, [fb[0], fb[2]]])
    hi = np.concatenate([s.theta_max, [fb[1], fb[3]]])
    hw = 0.5 * (hi - lo)
    cov = hw * hw / (s.error_scale ** 2 * START_PRIOR)
    th0 = np.concatenate([theta_of(*model), [0.0, 0.0]])
    return EstimatorMirror(6, dt, regressor_bandwidth=s.regressor_bandwidth, forgetting_time=s.forgetting_time,
                           dead_zone=s.dead_zone, covariance=cov, theta_min=lo, theta_max=hi, theta0=th0,
                           coulomb_velocity=s.coulomb_velocity, identified_threshold=s.identified_threshold)


class DobMirror:
    """Same state and step as flexjoint::DobT<double> (dob.hpp)."""

    def __init__(self, model, s: DobSettings, dt: float):
        self.model = tuple(float(v) for v in model)
        self.s = s
        self.dt = dt
        self.d = design(self.model, s, dt)
        self.est = estimator_for(self.model, s, dt)
        self.theta_nom = np.concatenate([theta_of(*self.model), [0.0, 0.0]])
        self.adapt = s.adaptation and s.sensor == "link"
        self.gate_rate = dt / GATE_TIME
        self.reset()

    def reset(self):
        self.first = True
        self.xi = np.zeros(5)
        self.gate = np.zeros(6)
        self.u_prev = self.du_prev = 0.0
        self.err = np.zeros(4)
        self.flags = 0
        self.est.reset()

    def _predict(self):
        d = self.d
        qm = self.xi[0] + 0.5 * self.dt * self.xi[1]
        return d["phi"] @ self.xi + d["gu"] * (self.u_prev - self.du_prev) + d["gg"] * (math.sin(qm) - qm)

    def _start(self, y):
        I, J, K, Mgl = self.model
        self.xi = np.zeros(5)
        if self.d["sensor"] == 0:
            self.xi[0], self.xi[2] = y, y + Mgl * math.sin(y) / K
        else:
            self.xi[0], self.xi[2] = y - Mgl * math.sin(y) / (K + Mgl * math.cos(y)), y

    def phi_ff(self, y):
        I, J, K, Mgl = self.model
        s, c = math.sin(y[0]), math.cos(y[0])
        q2d = y[1] + (I * y[3] + Mgl * c * y[1]) / K
        return np.array([y[2], c * y[2] - s * y[1] ** 2, s, y[4], q2d, math.tanh(q2d / self.s.coulomb_velocity)])

    def step(self, y, yd):
        I, J, K, Mgl = self.model
        h = 0.5 * self.dt
        yd = np.asarray(yd, float)
        # the Taylor shift of y_d^(0..4) to t + h
        yh = np.array([sum(yd[m] * h ** (m - j) / math.factorial(m - j) for m in range(j, 5)) for j in range(5)])
        if self.first:
            self._start(y)
        else:
            pred = self._predict()
            self.xi = pred + self.d["L"] * (y - pred[self.d["sensor"]])
        self.flags = 0
        if self.adapt:
            if self.est.step(y, self.u_prev, self.xi[3], load_ratio(self.theta_nom[1], self.theta_nom[2])):
                self.flags |= 2
            target = (self.est.relative_std() <= self.s.identified_threshold).astype(float)
            self.gate += self.gate_rate * (target - self.gate)
        xd = np.array([yd[0], yd[1], yd[0] + (I * yd[2] + Mgl * math.sin(yd[0])) / K,
                       yd[1] + (I * yd[3] + Mgl * math.cos(yd[0]) * yd[1]) / K])
        p = self.phi_ff(yh)
        theta_a = self.theta_nom + self.gate * (self.est.theta - self.theta_nom)
        u_ff = theta_a @ p
        du = u_ff - self.theta_nom @ p
        self.err = self.xi[:4] - xd
        u = u_ff + self.xi[4] - self.d["F"] @ self.err
        self.first = False
        if not math.isfinite(u):
            return 0.0
        lim = self.s.torque_limit
        if abs(u) > lim:
            u = math.copysign(lim, u)
            self.flags |= 1
        self.u_prev, self.du_prev = u, du
        return u

    def hold(self, u_next=None):
        if self.first:
            return
        self.xi = self._predict()
        if self.adapt:
            self.est.hold(self.u_prev)
        if u_next is not None:
            self.u_prev = u_next

    def restart(self):
        self.first = True
        self.est.restart()


# ---- linear analysis of the loop (robust stability over the uncertainty box) -------------------------

def plant_matrices(I, J, K, Mgl, q0=0.0, D=0.0, b1=0.0, b2=0.0, lag=0.0):
    """Continuous plant linearized at the equilibrium q1 = q0 (gravity stiffness Mgl cos q0), with
    transmission damping and viscous friction, and the first-order torque lag as a fifth state."""
    g = Mgl * math.cos(q0)
    a = np.array([[0, 1, 0, 0],
                  [-(K + g) / I, -(D + b1) / I, K / I, D / I],
                  [0, 0, 0, 1],
                  [K / J, D / J, -K / J, -(D + b2) / J]], float)
    b = np.array([0, 0, 0, 1.0 / J])
    if lag <= 0:
        return a, b
    az = np.zeros((5, 5))
    az[:4, :4] = a
    az[:4, 4] = b
    az[4, 4] = -1.0 / lag
    return az, np.array([0, 0, 0, 0, 1.0 / lag])


def closed_loop_matrix(d: dict, model, truth: dict, q0=0.0, lag=0.0, delay=0):
    """The sampled closed loop of design d (regulation about q1 = q0: du = 0, the reference
    constant), the true plant `truth` (I, J, K, Mgl and optionally D, b1, b2), a torque lag and
    a measurement delay of whole samples. State s_k = [plant z_k, y_{k-1}..y_{k-N}, xi+_{k-1},
    u_{k-1}]; returns (A_cl, b_v, c_u, d_u): s_{k+1} = A_cl s_k + b_v v_k, u_k = c_u s_k + d_u v_k,
    v the measurement noise."""
    dt = d["dt"]
    a, b = plant_matrices(truth["I"], truth["J"], truth["K"], truth["Mgl"], q0, truth.get("D", 0.0),
                          truth.get("b1", 0.0), truth.get("b2", 0.0), lag)
    nz = a.shape[0]
    m = np.zeros((nz + 1, nz + 1))
    m[:nz, :nz] = a * dt
    m[:nz, nz] = b * dt
    e = scipy.linalg.expm(m)
    pz, gz = e[:nz, :nz], e[:nz, nz]
    I0, J0, K0, Mgl0 = model
    # the observer's prediction linearized at q0: Phi xi + Gu u + Gg (cos q0 - 1) (q1 + q1' dt/2)
    phi = d["phi"].copy()
    gres = math.cos(q0) - 1.0
    phi[:, 0] += d["gg"] * gres
    phi[:, 1] += d["gg"] * gres * 0.5 * dt
    c = np.zeros(5)
    c[d["sensor"]] = 1.0
    kc = np.eye(5) - np.outer(d["L"], c)
    m1, m2 = kc @ phi, kc @ d["gu"]
    kvec = np.concatenate([-d["F"], [1.0]])   # u = -F x_hat + d_hat
    N = delay
    n = nz + N + 6
    sel = np.zeros(n)          # y_k = C_true (delayed)
    ci = 2 if d["sensor"] == 2 else 0
    if N == 0:
        sel[ci] = 1.0
    else:
        sel[nz + N - 1] = 1.0
    ox, ou = nz + N, nz + N + 5
    xi = np.zeros((5, n))      # xi+_k = m1 xi+_{k-1} + m2 u_{k-1} + L y_k
    xi[:, ox:ox + 5] = m1
    xi[:, ou] = m2
    xi += np.outer(d["L"], sel)
    u_row, u_v = kvec @ xi, kvec @ d["L"]
    acl = np.zeros((n, n))
    bv = np.zeros(n)
    acl[:nz, :nz] = pz
    acl[:nz, :] += np.outer(gz, u_row)
    bv[:nz] = gz * u_v
    if N > 0:
        acl[nz, ci] = 1.0
        for i in range(1, N):
            acl[nz + i, nz + i - 1] = 1.0
    acl[ox:ox + 5, :] = xi
    bv[ox:ox + 5] = d["L"]
    acl[ou, :] = u_row
    bv[ou] = u_v
    return acl, bv, u_row, u_v


def max_real_part(acl: np.ndarray, dt: float) -> float:
    """max Re(s) of the closed loop's eigenvalues z = e^(s dt) [1/s]."""
    z = np.linalg.eigvals(acl)
    return float(np.max(np.log(np.abs(z)))) / dt


def corners(I, J, K, Mgl, uncertainty=0.3):
    """The 16 corners of the +-uncertainty box of (I, J, K, Mgl)."""
    import itertools
    for f in itertools.product([1 - uncertainty, 1 + uncertainty], repeat=4):
        yield dict(I=I * f[0], J=J * f[1], K=K * f[2], Mgl=Mgl * f[3])


def robust_margin(d: dict, model, uncertainty=0.3, lag=1e-3, delay=2, angles=(0.0, 1.0), friction=None):
    """Worst max Re(s) [1/s] over the 16 corners x the gravity stiffness at the angles, with the
    torque lag and the measurement delay (and optional viscous friction {D, b1, b2}); < 0: every
    corner stable. Returns (worst, corner, angle)."""
    worst, where = -math.inf, None
    for p in corners(*model, uncertainty):
        if friction:
            p = dict(p, **friction)
        for q0 in angles:
            r = max_real_part(closed_loop_matrix(d, model, p, q0, lag, delay)[0], d["dt"])
            if r > worst:
                worst, where = r, (p, q0)
    return worst, where


def u_noise_rms(d: dict, model, truth: dict, sigma: float, q0=0.0, lag=0.0, delay=0, w_hf=20.0, nfreq=2000):
    """RMS of u's high-frequency part (above the 2nd-order Butterworth low-pass at w_hf, as the
    u_hf_rms metric removes it) for white measurement noise of standard deviation sigma per sample."""
    acl, bv, cu, du = closed_loop_matrix(d, model, truth, q0, lag, delay)
    dt = d["dt"]
    w = np.linspace(1e-3, math.pi / dt, nfreq)
    z = np.exp(1j * w * dt)
    n = acl.shape[0]
    h = np.array([cu @ np.linalg.solve(zz * np.eye(n) - acl, bv) + du for zz in z])
    sos = scipy.signal.butter(2, w_hf / (2 * math.pi), fs=1 / dt, output="sos")
    _, hlp = scipy.signal.sosfreqz(sos, worN=w * dt)
    hf = 1 - np.abs(hlp) ** 2
    return float(np.sqrt(np.trapezoid(np.abs(h * hf) ** 2, w) / (math.pi / dt)) * sigma)


# ---- the fixture of cpp/tests/test_dob.cpp ------------------------------------------------------------

def fixture_scenarios():
    """Closed-loop runs of the mirror against the independent rig (verification/rig.py) whose readings
    and torques the C++ test replays: (name, model, box uncertainty, settings overrides, rig overrides,
    moves (q0, targets, durations, dwells), samples, rejected samples, gap (start, length))."""
    return [
        ("k400_corner_friction", (0.8, 0.4, 400.0, 8.0), 0.3, dict(torque_limit=20.0),
         dict(I=1.04, J=0.28, K=280.0, Mgl=10.4, b1=0.1, b2=0.5, Fc=1.0, lag=1e-3, delay=2),
         (0.0, [1.0, 0.0], [1.1, 1.1], [0.5, 1.0, 1.0]), 5200, [900, 2100, 3301], (4000, 130)),
        ("k4000_saturating", (0.8, 0.4, 4000.0, 8.0), 0.3, dict(torque_limit=20.0),
         dict(I=0.8, J=0.4, K=4000.0, Mgl=8.0), (0.0, [1.0], [0.3], [0.2, 1.0]), 2500, [], None),
        ("horiz_motor", (0.05, 0.02, 20.0, 0.0), 0.3, dict(torque_limit=2.0, sensor="motor"),
         dict(I=0.06, J=0.018, K=24.0, Mgl=0.0, b2=0.05, motor_sensor=True),
         (0.0, [1.0], [0.9], [0.3, 1.0]), 2500, [1000], None),
    ]


def run_fixture_scenario(sc):
    """(y readings (list, NaN = rejected), torques) of one fixture scenario."""
    from .rig import Moves, Rig, RigParams
    name, model, unc, sover, rover, mv, n, rejected, gap = sc
    tmin, tmax = theta_box(*model, unc)
    if model[3] == 0.0:  # the box of Mgl = 0 is [0, 0]: widen it to [0, 0.1] (theta3 estimated near 0)
        tmax = tmax.copy()
        tmax[2] = 0.1
        tmax[1] = 0.1 * (1 + unc) * model[1] / ((1 - unc) * model[2])
    s = DobSettings(theta_min=tmin, theta_max=tmax, **sover)
    ctrl = DobMirror(model, s, 1e-3)
    rig = Rig(RigParams(**rover), seed=7)
    ref = Moves(*mv)
    ys, us = [], []
    run = 0
    for k in range(n):
        y = rig.measure()
        yd = ref(k * 1e-3)
        if k in rejected or (gap is not None and gap[0] <= k < gap[0] + gap[1]):
            ctrl.hold(ctrl.u_prev)
            ys.append(math.nan)
            run += 1
            u = ctrl.u_prev
        else:
            if run >= 100:
                ctrl.restart()
            run = 0
            u = ctrl.step(y, yd)
            ys.append(y)
        us.append(u)
        rig.step(u, 1e-3)
    return ys, us, ctrl, (tmin, tmax)


def write_fixture(path):
    lines = ["// Generated by python/tests/verification/dob.py (write_fixture): closed-loop runs of the",
             "// NumPy reference against an independent plant, for cpp/tests/test_dob.cpp to replay. Do not edit;",
             "// regenerate with",
             "//   (cd python/tests && python -m verification.dob) --write-fixture cpp/tests/data/dob_reference.inc",
             "// (python/tests/test_dob.py fails when this file and the reference disagree).",
             "#pragma once",
             "namespace dob_fixture {",
             "struct Scenario {",
             "  const char* name;",
             "  double model[4];       // I, J, K, Mgl (nominal)",
             "  double theta_min[4], theta_max[4];",
             "  double torque_limit;",
             "  int motor_sensor;",
             "  double q0, targets[2], durations[2], dwells[3];",
             "  int n_targets, n;",
             "  double gains[4];       // w_c, w_o, zeta_c, zeta_o after the rule",
             "  double F[4], L[5];     // SciPy's pole placement",
             "  const double* y;       // readings (NaN: rejected; the Controller's gap rule restarts after >= 100)",
             "  const double* u;       // the reference's torques",
             "  double theta_end[6];   // theta_hat at the end",
             "};"]

    def arr(name, v):
        body = ", ".join(repr(float(x)) if math.isfinite(x) else "kNaN" for x in v)
        return f"inline const double {name}[] = {{{body}}};"

    lines.insert(7, "inline const double kNaN = __builtin_nan(\"\");")
    entries = []
    for sc in fixture_scenarios():
        ys, us, ctrl, (tmin, tmax) = run_fixture_scenario(sc)
        name, model, unc, sover, rover, mv, n, _, _ = sc
        lines.append(arr(f"k_{name}_y", ys))
        lines.append(arr(f"k_{name}_u", us))
        d = ctrl.d
        q0, targets, durations, dwells = mv
        t2 = list(targets) + [0.0] * (2 - len(targets))
        du2 = list(durations) + [0.0] * (2 - len(durations))
        dw3 = list(dwells) + [0.0] * (3 - len(dwells))
        f = lambda v: ", ".join(repr(float(x)) for x in v)  # noqa: E731
        entries.append(
            f"    {{\"{name}\", {{{f(model)}}}, {{{f(tmin)}}}, {{{f(tmax)}}}, {float(sover['torque_limit'])!r}, "
            f"{1 if sover.get('sensor') == 'motor' else 0}, {float(q0)!r}, {{{f(t2)}}}, {{{f(du2)}}}, {{{f(dw3)}}}, "
            f"{len(targets)}, {n}, {{{f([d['wc'], d['wo'], d['zc'], d['zo']])}}}, {{{f(d['F'])}}}, {{{f(d['L'])}}}, "
            f"k_{name}_y, k_{name}_u, {{{f(ctrl.est.theta)}}}}},")
    lines.append("inline const Scenario kScenarios[] = {")
    lines += entries
    lines.append("};")
    lines.append("}  // namespace dob_fixture")
    text = "\n".join(lines) + "\n"
    with open(path, "w") as fh:
        fh.write(text)
    return text


if __name__ == "__main__":
    import argparse
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write-fixture", metavar="PATH")
    args = ap.parse_args()
    if args.write_fixture:
        write_fixture(args.write_fixture)

"""A linear analysis of the `dob` kind's sampled loop (cpp/include/flexjoint/dob.hpp, its equations 1., 2.
and 5.): the gains of the rule or the keys, the closed loop with a true plant off the nominal one (torque
lag, measurement delay, viscous friction, gravity stiffness at an angle), its worst max Re(s) over the 16
corners of a box and the RMS of u's noise band. Used by `flexjoint check-gains` and `flexjoint design`.

Written from the header's equations like the tests' NumPy reference (python/tests/verification/dob.py,
which the C++ matches to ~1e-9); `test_design.py` checks that the two give the same gains and margins.
"""
from __future__ import annotations

import itertools
import math

import numpy as np
import scipy.linalg
import scipy.signal


def gains(model, dt, bandwidth=0.0, observer_bandwidth=0.0, damping=0.0, observer_damping=0.0, sensor="link",
          theta_min=None, theta_max=None) -> dict:
    """Every gain of dob.hpp 1., 2. and 5. (SciPy's place_poles); a setting of 0 takes the rule of 7.
    (w_rmin = sqrt(theta1_min / theta4_max) over the box theta_min..theta_max)."""
    I, J, K, Mgl = model
    wr = math.sqrt(K * (1.0 / I + 1.0 / J))
    lo = theta_min[0] / theta_max[3] if theta_max is not None and theta_max[3] > 0 else 0.0
    wrmin = math.sqrt(lo) if lo > 0 else wr
    wo = observer_bandwidth if observer_bandwidth > 0 else wrmin / 3.0
    wc = bandwidth if bandwidth > 0 else 0.4 * wrmin
    zc = damping if damping > 0 else 0.2
    zo = observer_damping if observer_damping > 0 else 0.2
    phi, gu, gg = discretize(model, dt)
    sc = np.concatenate([butterworth_poles(wc, 2), elastic_poles(max(wr, 1.5 * wc), zc)])
    so = np.concatenate([butterworth_poles(wo, 3), elastic_poles(max(wr, 1.5 * wo), zo)])
    f = scipy.signal.place_poles(phi[:4, :4], gu[:4].reshape(4, 1), np.exp(sc * dt)).gain_matrix.reshape(4)
    s_idx = 2 if sensor == "motor" else 0
    c = np.zeros((5, 1))
    c[s_idx, 0] = 1.0
    lp = scipy.signal.place_poles(phi.T, c, np.exp(so * dt)).gain_matrix.reshape(5)
    return dict(phi=phi, gu=gu, gg=gg, F=f, L=np.linalg.solve(phi, lp), sensor=s_idx, wc=wc, wo=wo, zc=zc, zo=zo,
                wr=wr, wrmin=wrmin, dt=dt)


def corners(I, J, K, Mgl, uncertainty=0.3):
    """The 16 corners of the +-uncertainty box of (I, J, K, Mgl)."""
    for f in itertools.product([1 - uncertainty, 1 + uncertainty], repeat=4):
        yield dict(I=I * f[0], J=J * f[1], K=K * f[2], Mgl=Mgl * f[3])


def box_corners(ranges: dict):
    """The 16 corners of parameter_ranges {I: [lo, hi], ...}."""
    for c in itertools.product(*(ranges[k] for k in ("I", "J", "K", "Mgl"))):
        yield dict(zip(("I", "J", "K", "Mgl"), c))


def robust_margin(d: dict, model, plants, lag=1e-3, delay=2, angles=(0.0, 1.0), friction=None):
    """Worst max Re(s) [1/s] over the plants (e.g. box_corners) x the gravity stiffness at the angles,
    with the torque lag and the measurement delay; < 0: every one stable. Returns (worst, plant, angle)."""
    worst, where = -math.inf, None
    for p in plants:
        if friction:
            p = dict(p, **friction)
        for q0 in angles:
            r = max_real_part(closed_loop_matrix(d, model, p, q0, lag, delay)[0], d["dt"])
            if r > worst:
                worst, where = r, (p, q0)
    return worst, where


def max_real_part(acl: np.ndarray, dt: float) -> float:
    """max Re(s) of the closed loop's eigenvalues z = e^(s dt) [1/s]."""
    z = np.linalg.eigvals(acl)
    return float(np.max(np.log(np.maximum(np.abs(z), 1e-300)))) / dt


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

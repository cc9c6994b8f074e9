"""Independent NumPy/SciPy reference model of the single-link flexible-joint robot
and of the controllers of the paper "Adaptive Dynamic Surface Control of a Flexible
Robot Based on the K-State Observer" (corrected equations, see
``shared/docs/paper-notes.md``).

Everything here is derived from the plant equation (SI units throughout)::

    I q1'' + Mgl sin q1 + K (q1 - q2) = 0            (link)
    J q2'' + K (q2 - q1) + d(t)       = u            (motor)

with I, J [kg m^2], K [N m/rad], Mgl [N m], q1, q2 [rad], u, d [N m].
State x = [q1, q1', q2, q2'] ([rad, rad/s, rad, rad/s]).

Canonical (observer) form, obtained by eliminating q2::

    y'''' + a1 y'' + a2 (sin y)'' + a3 sin y = b0 (u - d),  y = q1
    a1 = K (I + J)/(I J)  [1/s^2],  a2 = Mgl/I  [1/s^2],
    a3 = K Mgl/(I J)      [1/s^4],  b0 = K/(I J) [1/(kg m^2 s^2)]

    z1 = y, z2 = y', z3 = y'' + a1 y + a2 sin y = K (q1/J + q2/I), z4 = z3'
    z' = A z + a1 F1(y) + a2 F2(y) + a3 F3(y) + b0 e4 (u - d)
    A = upper shift, F1 = -e2 y, F2 = -e2 sin y, F3 = -e4 sin y.

All closed-loop right-hand sides are small pure functions ``*_rhs(t, X, p)`` taking a
parameter dict ``p`` built by the matching ``make_*_params`` function, so they can be
reused (e.g. for linearisation).

Conventions
-----------
* "index _2" in the paper = second component = Python index 1.
* K-filter block layout (5, 4): rows omega, phi1, phi2, phi3, v.
* ADSC closed-loop state (31): x(4), omega(4), phi1(4), phi2(4), phi3(4), v(4),
  theta_hat(4), v2d, v3d, v4d.
* DSC closed-loop state (7): x(4), z2d, z3d, z4d.
"""
from __future__ import annotations

import math
import time as _time

import numpy as np
from scipy.integrate import solve_ivp

# The plant, its coordinates and the analytic linearization are runtime code of the package (the
# report and the integrations use them); this reference builds on them and checks them.
from flexjoint.model import (A0_matrix, A_shift, canonical_params, plant_rhs, plant_step_zoh,  # noqa: F401
                             theta_true, x_to_z, x_to_z_matrix, z_to_x)
from flexjoint.report import linearization as _lin

__all__ = [
    "canonical_params", "theta_true", "x_to_z_matrix", "x_to_z", "z_to_x",
    "plant_rhs", "plant_step_zoh", "canonical_rhs", "desired", "A_shift", "A0_matrix",
    "kfilter_rhs", "z_hat_from_filters",
    "simulate_observer",
    "make_backstepping_params", "backstepping_control", "backstepping_rhs",
    "backstepping_error_matrix", "simulate_backstepping",
    "make_dsc_params", "dsc_control", "dsc_rhs", "dsc_rhs_arrays", "dsc_initial_state", "simulate_dsc",
    "make_adsc_params", "adsc_control", "adsc_rhs", "adsc_rhs_arrays", "adsc_initial_state", "simulate_adsc",
    "jacobian_fd", "linearize_closed_loop", "max_real_eigenvalue",
]

DEFAULT_RTOL = 1e-10
DEFAULT_ATOL = 1e-12
DEFAULT_METHOD = "DOP853"

E1 = np.array([1.0, 0.0, 0.0, 0.0])
E2 = np.array([0.0, 1.0, 0.0, 0.0])
E4 = np.array([0.0, 0.0, 0.0, 1.0])


# ----------------------------------------------------------------------------------
# Plant and coordinates: flexjoint.model (canonical_params, theta_true, x_to_z_matrix, x_to_z,
# z_to_x, plant_rhs, plant_step_zoh, A_shift, A0_matrix; imported above)
# ----------------------------------------------------------------------------------
def canonical_rhs(t, z, u, d, a1, a2, a3, b0):
    """z' = A z + a1 F1 + a2 F2 + a3 F3 + b0 e4 (u - d)."""
    y = z[0]
    s = np.sin(y)
    return np.array([z[1], z[2] - a1 * y - a2 * s, z[3], -a3 * s + b0 * (u - d)])


# ----------------------------------------------------------------------------------
# Desired trajectory
# ----------------------------------------------------------------------------------
def desired(t, amplitudes=(1.0,), frequencies=(1.0,), phases=(0.0,)):
    """yd(t) = sum_j A_j sin(w_j t + p_j) [rad] and its time derivatives 0..4.

    Returns an array of shape (5,) + shape(t): row n is d^n yd / dt^n.
    (For array t of length N: (5, N); for scalar t: (5,).)  Empty amplitudes -> yd = 0.
    """
    if np.ndim(t) == 0:  # fast scalar path (used inside the ODE right-hand sides)
        if not (len(amplitudes) == len(frequencies) == len(phases)):
            raise ValueError("amplitudes, frequencies, phases must have equal length")
        return np.array(_desired_floats(float(t), amplitudes, frequencies, phases))
    t = np.asarray(t, float)
    A = np.asarray(amplitudes, float).ravel()
    w = np.asarray(frequencies, float).ravel()
    p = np.asarray(phases, float).ravel()
    if not (A.size == w.size == p.size):
        raise ValueError("amplitudes, frequencies, phases must have equal length")
    out = np.zeros((5,) + t.shape)
    if A.size == 0:
        return out
    arg = np.multiply.outer(t, w) + p  # t.shape + (m,)
    s, c = np.sin(arg), np.cos(arg)
    basis = (s, c, -s, -c, s)
    for n in range(5):
        out[n] = np.sum(A * w ** n * basis[n], axis=-1)
    return out


def _desired_floats(t, amplitudes, frequencies, phases):
    """desired() at one time t, as a list of 5 floats (the right-hand sides' path)."""
    y = [0.0] * 5
    for Aj, wj, pj in zip(amplitudes, frequencies, phases):
        s, c = math.sin(wj * t + pj), math.cos(wj * t + pj)
        w2 = wj * wj
        y[0] += Aj * s
        y[1] += Aj * wj * c
        y[2] -= Aj * w2 * s
        y[3] -= Aj * w2 * wj * c
        y[4] += Aj * w2 * w2 * s
    return y


def _dist(disturbance, t):
    return 0.0 if disturbance is None else float(disturbance(t))


# ----------------------------------------------------------------------------------
# K-filters
# ----------------------------------------------------------------------------------
def kfilter_rhs(F, y, u, k, A0=None):
    """Time derivative of the K-filter block F (5,4) = [omega; phi1; phi2; phi3; v]:
    omega' = A0 omega + k y;  phi_i' = A0 phi_i + F_i(y);  v' = A0 v + e4 u."""
    if A0 is None:
        A0 = A0_matrix(k)
    dF = F @ A0.T
    sy = np.sin(y)
    dF[0] += np.asarray(k, float) * y
    dF[1, 1] -= y
    dF[2, 1] -= sy
    dF[3, 3] -= sy
    dF[4, 3] += u
    return dF


def z_hat_from_filters(F, a1, a2, a3, b0):
    """z_hat = omega + a1 phi1 + a2 phi2 + a3 phi3 + b0 v.  F: (...,5,4) -> (...,4).
    a1..b0 may be scalars or arrays broadcastable to F[...,0,0] (time-varying estimates)."""
    F = np.asarray(F, float)
    ex = lambda c: np.asarray(c, float)[..., None]
    return (F[..., 0, :] + ex(a1) * F[..., 1, :] + ex(a2) * F[..., 2, :]
            + ex(a3) * F[..., 3, :] + ex(b0) * F[..., 4, :])


def _solve(rhs, t_eval, X0, rtol, atol, method, blowup, n_x=4, max_step=np.inf):
    t_eval = np.asarray(t_eval, float)
    events = None
    if blowup is not None:
        def ev(t, X):
            return np.max(np.abs(X[:n_x])) - blowup
        ev.terminal = True
        ev.direction = 1
        events = [ev]
    t0 = _time.perf_counter()
    sol = solve_ivp(rhs, (t_eval[0], t_eval[-1]), X0, method=method, t_eval=t_eval,
                    rtol=rtol, atol=atol, events=events, max_step=max_step)
    wall = _time.perf_counter() - t0
    diverged = bool(events is not None and sol.t_events[0].size > 0)
    info = dict(status=sol.status, message=sol.message, nfev=sol.nfev, wall_time=wall,
                diverged=diverged,
                t_blowup=float(sol.t_events[0][0]) if diverged else None,
                success=sol.success)
    return sol, info


# ----------------------------------------------------------------------------------
# Observer (open loop)
# ----------------------------------------------------------------------------------
def simulate_observer(t_eval, I, J, K, Mgl, x0, k, u_func=np.sin, disturbance=None,
                      rtol=DEFAULT_RTOL, atol=DEFAULT_ATOL, method=DEFAULT_METHOD):
    """Open-loop plant driven by u = u_func(t) [N m] plus the K-filters (all zero at t0).

    Returns dict: t (N), x (N,4), u (N), z (N,4), z_hat (N,4, true parameters),
    filters {omega, phi1, phi2, phi3, v: (N,4)}, plus solver info."""
    a1, a2, a3, b0 = canonical_params(I, J, K, Mgl)
    A0 = A0_matrix(k)

    def rhs(t, X):
        x = X[:4]
        u = float(u_func(t))
        d = _dist(disturbance, t)
        dF = kfilter_rhs(X[4:].reshape(5, 4), x[0], u, k, A0)
        return np.concatenate([plant_rhs(t, x, u, d, I, J, K, Mgl), dF.ravel()])

    X0 = np.concatenate([np.asarray(x0, float), np.zeros(20)])
    sol, info = _solve(rhs, t_eval, X0, rtol, atol, method, None)
    Y = sol.y.T
    x = Y[:, :4]
    F = Y[:, 4:].reshape(-1, 5, 4)
    out = dict(t=sol.t, x=x, u=np.array([float(u_func(t)) for t in sol.t]),
               z=x_to_z(x, I, J, K), z_hat=z_hat_from_filters(F, a1, a2, a3, b0),
               filters={n: F[:, i, :] for i, n in enumerate(["omega", "phi1", "phi2", "phi3", "v"])})
    out.update(info)
    return out


# ----------------------------------------------------------------------------------
# Backstepping (full state z, known parameters)
# ----------------------------------------------------------------------------------
def make_backstepping_params(I, J, K, Mgl, c, amplitudes=(1.0,), frequencies=(1.0,),
                             phases=(0.0,), disturbance=None):
    a1, a2, a3, b0 = canonical_params(I, J, K, Mgl)
    return dict(I=I, J=J, K=K, Mgl=Mgl, a1=a1, a2=a2, a3=a3, b0=b0,
                c=np.asarray(c, float), T=x_to_z_matrix(I, J, K),
                amplitudes=amplitudes, frequencies=frequencies, phases=phases,
                disturbance=disturbance)


def backstepping_control(t, z, p):
    """Backstepping ("inversion") control on z with exact alpha_i' (hand derived).

    Writing Y^(n) = d^n y/dt^n along the nominal dynamics (functions of z only):
      Y0 = z1, Y1 = z2, Y2 = z3 - a1 z1 - a2 sin z1, Y3 = z4 - a1 z2 - a2 cos(z1) z2,
    S^(n) = d^n sin(y)/dt^n, D^(n) = yd^(n), E^(n) = Y^(n) - D^(n), then for each order n
      alpha1^(n) = D^(n+1) - c1 E^(n)
      e2^(n)     = Y^(n+1) - alpha1^(n)
      alpha2^(n) = -E^(n) - c2 e2^(n) + a1 Y^(n) + a2 S^(n) + alpha1^(n+1)
      e3^(n)     = z3^(n) - alpha2^(n),   z3^(n) = Y^(n+2) + a1 Y^(n) + a2 S^(n)
      alpha3^(n) = -e2^(n) - c3 e3^(n) + alpha2^(n+1)
      e4 = z4 - alpha3,  u = (a3 sin z1 + alpha3' - e3 - c4 e4)/b0.
    None of these needs u or d, and the tracking error obeys e' = M e - b0 e4 d.
    Returns (u, dict(e=array(4), alpha=array(3), alpha_dot=array(3))).
    """
    a1, a2, a3, b0 = p["a1"], p["a2"], p["a3"], p["b0"]
    c1, c2, c3, c4 = p["c"]
    D = desired(t, p["amplitudes"], p["frequencies"], p["phases"])
    z1, z2, z3, z4 = z
    sn, cs = np.sin(z1), np.cos(z1)
    Y = [z1, z2, z3 - a1 * z1 - a2 * sn, z4 - a1 * z2 - a2 * cs * z2]
    S = [sn, cs * Y[1], -sn * Y[1] ** 2 + cs * Y[2]]
    E = [Y[n] - D[n] for n in range(4)]
    al1 = [D[n + 1] - c1 * E[n] for n in range(4)]
    e2 = [Y[n + 1] - al1[n] for n in range(3)]
    al2 = [-E[n] - c2 * e2[n] + a1 * Y[n] + a2 * S[n] + al1[n + 1] for n in range(3)]
    z3n = [Y[n + 2] + a1 * Y[n] + a2 * S[n] for n in range(2)]
    e3 = [z3n[n] - al2[n] for n in range(2)]
    al3 = [-e2[n] - c3 * e3[n] + al2[n + 1] for n in range(2)]
    e4 = z4 - al3[0]
    u = (a3 * sn + al3[1] - e3[0] - c4 * e4) / b0
    return u, dict(e=np.array([E[0], e2[0], e3[0], e4]),
                   alpha=np.array([al1[0], al2[0], al3[0]]),
                   alpha_dot=np.array([al1[1], al2[1], al3[1]]))


def backstepping_rhs(t, x, p):
    """Closed loop plant + backstepping; state x (4)."""
    u, _ = backstepping_control(t, p["T"] @ x, p)
    return plant_rhs(t, x, u, _dist(p["disturbance"], t), p["I"], p["J"], p["K"], p["Mgl"])


def backstepping_error_matrix(c):
    """M = [[-c1,1,0,0],[-1,-c2,1,0],[0,-1,-c3,1],[0,0,-1,-c4]] with e' = M e (d = 0)."""
    c = np.asarray(c, float)
    return -np.diag(c) + np.diag(np.ones(3), 1) - np.diag(np.ones(3), -1)


def simulate_backstepping(t_eval, I, J, K, Mgl, x0, c, amplitudes=(1.0,), frequencies=(1.0,),
                          phases=(0.0,), disturbance=None, rtol=DEFAULT_RTOL,
                          atol=DEFAULT_ATOL, method=DEFAULT_METHOD, blowup=1e6):
    """Full-state backstepping with known parameters. Returns dict t, x, u, y_ref, z, e
    (e = [e1..e4] of the error system e' = M e - b0 e4 d), plus solver info.
    blowup: terminal event on max|x| (default 1e6, None disables)."""
    p = make_backstepping_params(I, J, K, Mgl, c, amplitudes, frequencies, phases, disturbance)
    sol, info = _solve(lambda t, X: backstepping_rhs(t, X, p), t_eval,
                       np.asarray(x0, float), rtol, atol, method, blowup)
    x = sol.y.T
    z = x_to_z(x, I, J, K)
    us, es = [], []
    for ti, zi in zip(sol.t, z):
        u, aux = backstepping_control(ti, zi, p)
        us.append(u)
        es.append(aux["e"])
    out = dict(t=sol.t, x=x, u=np.array(us), y_ref=desired(sol.t, amplitudes, frequencies, phases)[0],
               z=z, e=np.array(es))
    out.update(info)
    return out


# ----------------------------------------------------------------------------------
# Dynamic surface control (full state z, known parameters)
# ----------------------------------------------------------------------------------
def make_dsc_params(I, J, K, Mgl, c, tau, amplitudes=(1.0,), frequencies=(1.0,),
                    phases=(0.0,), disturbance=None):
    p = make_backstepping_params(I, J, K, Mgl, c, amplitudes, frequencies, phases, disturbance)
    p["tau"] = float(tau)
    return p


def dsc_control(t, X, p):
    """DSC law. X = [x(4), z2d, z3d, z4d].  With zid' = (alpha_{i-1} - zid)/tau:
      e1 = z1 - yd,  alpha1 = yd' - c1 e1
      e2 = z2 - z2d, alpha2 = -e1 - c2 e2 + a1 z1 + a2 sin z1 + z2d'
      e3 = z3 - z3d, alpha3 = -e2 - c3 e3 + z3d'
      e4 = z4 - z4d, u = (a3 sin z1 + z4d' - e3 - c4 e4)/b0
    Returns (u, dict(e, alpha, zd_dot))."""
    a1, a2, a3, b0, tau = p["a1"], p["a2"], p["a3"], p["b0"], p["tau"]
    c1, c2, c3, c4 = p["c"]
    D = desired(t, p["amplitudes"], p["frequencies"], p["phases"])
    z = p["T"] @ X[:4]
    z2d, z3d, z4d = X[4:7]
    sn = np.sin(z[0])
    e1 = z[0] - D[0]
    al1 = D[1] - c1 * e1
    z2d_dot = (al1 - z2d) / tau
    e2 = z[1] - z2d
    al2 = -e1 - c2 * e2 + a1 * z[0] + a2 * sn + z2d_dot
    z3d_dot = (al2 - z3d) / tau
    e3 = z[2] - z3d
    al3 = -e2 - c3 * e3 + z3d_dot
    z4d_dot = (al3 - z4d) / tau
    e4 = z[3] - z4d
    u = (a3 * sn + z4d_dot - e3 - c4 * e4) / b0
    return u, dict(e=np.array([e1, e2, e3, e4]), alpha=np.array([al1, al2, al3]),
                   zd_dot=np.array([z2d_dot, z3d_dot, z4d_dot]))


def dsc_rhs_arrays(t, X, p):
    """Closed loop plant + DSC; state X = [x(4), z2d, z3d, z4d]: dsc_control and plant_rhs."""
    u, aux = dsc_control(t, X, p)
    dx = plant_rhs(t, X[:4], u, _dist(p["disturbance"], t), p["I"], p["J"], p["K"], p["Mgl"])
    return np.concatenate([dx, aux["zd_dot"]])


def dsc_rhs(t, X, p):
    """dsc_rhs_arrays with the same expressions in plain floats, for solve_ivp (NumPy's per-operation
    cost on 4-vectors dominated the runs); test_reference_selfcheck checks that the two agree."""
    I, J, K, Mgl = p["I"], p["J"], p["K"], p["Mgl"]
    a1, a2, a3, b0, tau = p["a1"], p["a2"], p["a3"], p["b0"], p["tau"]
    c1, c2, c3, c4 = p["c"].tolist()
    q1, w1, q2, w2, z2d, z3d, z4d = np.asarray(X, dtype=float).tolist()
    d0, d1 = _desired_floats(float(t), p["amplitudes"], p["frequencies"], p["phases"])[:2]
    kj, ki = K / J, K / I  # z = T x (x_to_z_matrix)
    z1, z2, z3, z4 = q1, w1, kj * q1 + ki * q2, kj * w1 + ki * w2
    sn = math.sin(z1)
    e1 = z1 - d0
    al1 = d1 - c1 * e1
    z2d_dot = (al1 - z2d) / tau
    e2 = z2 - z2d
    al2 = -e1 - c2 * e2 + a1 * z1 + a2 * sn + z2d_dot
    z3d_dot = (al2 - z3d) / tau
    e3 = z3 - z3d
    al3 = -e2 - c3 * e3 + z3d_dot
    z4d_dot = (al3 - z4d) / tau
    e4 = z4 - z4d
    u = (a3 * sn + z4d_dot - e3 - c4 * e4) / b0
    d = _dist(p["disturbance"], t)
    return np.array([w1, -(Mgl * math.sin(q1) + K * (q1 - q2)) / I, w2, (u - d - K * (q2 - q1)) / J,
                     z2d_dot, z3d_dot, z4d_dot])


def dsc_initial_state(t0, x0, p):
    """Filters at rest, in order: z2d = alpha1, z3d = alpha2 (z2d' = 0), z4d = alpha3."""
    X = np.concatenate([np.asarray(x0, float), np.zeros(3)])
    for i in range(3):
        _, aux = dsc_control(t0, X, p)
        X[4 + i] = aux["alpha"][i]
    return X


def simulate_dsc(t_eval, I, J, K, Mgl, x0, c, tau, amplitudes=(1.0,), frequencies=(1.0,),
                 phases=(0.0,), disturbance=None, rtol=DEFAULT_RTOL, atol=DEFAULT_ATOL,
                 method=DEFAULT_METHOD, blowup=1e6):
    """Full-state DSC with known parameters, common filter constant tau [s].
    Returns dict t, x, u, y_ref, z, e, zd (N,3), plus solver info.
    blowup: terminal event on max|x| (default 1e6, None disables).  Small tau is stiff:
    prefer method='Radau'."""
    p = make_dsc_params(I, J, K, Mgl, c, tau, amplitudes, frequencies, phases, disturbance)
    t_eval = np.asarray(t_eval, float)
    X0 = dsc_initial_state(t_eval[0], x0, p)
    sol, info = _solve(lambda t, X: dsc_rhs(t, X, p), t_eval, X0, rtol, atol, method, blowup)
    Y = sol.y.T
    us, es = [], []
    for ti, Xi in zip(sol.t, Y):
        u, aux = dsc_control(ti, Xi, p)
        us.append(u)
        es.append(aux["e"])
    out = dict(t=sol.t, x=Y[:, :4], u=np.array(us),
               y_ref=desired(sol.t, amplitudes, frequencies, phases)[0],
               z=x_to_z(Y[:, :4], I, J, K), e=np.array(es), zd=Y[:, 4:7])
    out.update(info)
    return out


# ----------------------------------------------------------------------------------
# Adaptive DSC with K-filters (only y = q1 measured)
# ----------------------------------------------------------------------------------
def make_adsc_params(I, J, K, Mgl, k, l, tau, Lambda, eta=0.0, Delta=0.0,
                     amplitudes=(1.0,), frequencies=(1.0,), phases=(0.0,), disturbance=None):
    """Parameter dict for the ADSC closed loop. tau: 3 values (tau2, tau3, tau4) or scalar;
    Lambda: 4 diagonal entries (or a 4x4 matrix)."""
    tau = np.broadcast_to(np.asarray(tau, float), (3,)).copy()
    Lam = np.asarray(Lambda, float)
    if Lam.ndim == 1:
        Lam = np.diag(Lam)
    return dict(I=I, J=J, K=K, Mgl=Mgl, k=np.asarray(k, float), A0=A0_matrix(k),
                l=np.asarray(l, float), tau=tau, Lambda=Lam, eta=float(eta),
                Delta=float(Delta), amplitudes=amplitudes, frequencies=frequencies,
                phases=phases, disturbance=disturbance)


def adsc_control(t, X, p):
    """ADSC control law from the closed-loop state X (31) (uses only y = X[0], the
    K-filters, theta_hat and the DSC filters):
      s1 = y - yd,  psi = [phi1_2, phi2_2, phi3_2, l1 s1 + omega_2 - yd']
      v2bar = -theta_hat^T psi, v2d' = (v2bar - v2d)/tau2, s2 = v2 - v2d
      v3bar = -l2 s2 + k2 v1 + v2d', v3d' = (v3bar - v3d)/tau3, s3 = v3 - v3d
      v4bar = -l3 s3 + k3 v1 + v3d', v4d' = (v4bar - v4d)/tau4, s4 = v4 - v4d
      u = -l4 s4 + k4 v1 + v4d' - Delta
      theta_hat' = Lambda psi s1 - Lambda eta theta_hat
    Returns (u, aux dict)."""
    l1, l2, l3, l4 = p["l"]
    k = p["k"]
    tau2, tau3, tau4 = p["tau"]
    D = desired(t, p["amplitudes"], p["frequencies"], p["phases"])
    y = X[0]
    F = X[4:24].reshape(5, 4)
    omega, phi1, phi2, phi3, v = F
    th = X[24:28]
    v2d, v3d, v4d = X[28:31]
    s1 = y - D[0]
    psi = np.array([phi1[1], phi2[1], phi3[1], l1 * s1 + omega[1] - D[1]])
    v2bar = -th @ psi
    v2d_dot = (v2bar - v2d) / tau2
    s2 = v[1] - v2d
    v3bar = -l2 * s2 + k[1] * v[0] + v2d_dot
    v3d_dot = (v3bar - v3d) / tau3
    s3 = v[2] - v3d
    v4bar = -l3 * s3 + k[2] * v[0] + v3d_dot
    v4d_dot = (v4bar - v4d) / tau4
    s4 = v[3] - v4d
    u = -l4 * s4 + k[3] * v[0] + v4d_dot - p["Delta"]
    th_dot = p["Lambda"] @ (psi * s1 - p["eta"] * th)
    return u, dict(s=np.array([s1, s2, s3, s4]), psi=psi,
                   vbar=np.array([v2bar, v3bar, v4bar]),
                   vd_dot=np.array([v2d_dot, v3d_dot, v4d_dot]), theta_dot=th_dot)


def adsc_rhs_arrays(t, X, p):
    """Closed loop plant + K-filters + adaptation + ADSC filters; X (31): adsc_control, plant_rhs and
    kfilter_rhs."""
    u, aux = adsc_control(t, X, p)
    x = X[:4]
    dx = plant_rhs(t, x, u, _dist(p["disturbance"], t), p["I"], p["J"], p["K"], p["Mgl"])
    dF = kfilter_rhs(X[4:24].reshape(5, 4), x[0], u, p["k"], p["A0"])
    return np.concatenate([dx, dF.ravel(), aux["theta_dot"], aux["vd_dot"]])


def adsc_rhs(t, X, p):
    """adsc_rhs_arrays with the same expressions in plain floats, for solve_ivp (~3e5 calls per 20 s
    run; NumPy's per-operation cost on 4-vectors dominated them); test_reference_selfcheck checks that
    the two agree. K-filters: (F A0^T)[r, i] = F[r, i + 1] - k_i F[r, 0] (A0 = A - k e1^T)."""
    I, J, K, Mgl = p["I"], p["J"], p["K"], p["Mgl"]
    k0, k1, k2, k3 = p["k"].tolist()
    l1, l2, l3, l4 = p["l"].tolist()
    tau2, tau3, tau4 = p["tau"].tolist()
    lam, eta, delta = p["Lambda"].tolist(), p["eta"], p["Delta"]
    (q1, w1, q2, w2, o0, o1, o2, o3, f10, f11, f12, f13, f20, f21, f22, f23, f30, f31, f32, f33,
     v0, v1, v2, v3, t0, t1, t2, t3, v2d, v3d, v4d) = np.asarray(X, dtype=float).tolist()
    d0, d1 = _desired_floats(float(t), p["amplitudes"], p["frequencies"], p["phases"])[:2]
    # the law (adsc_control)
    y = q1
    s1 = y - d0
    psi = (f11, f21, f31, l1 * s1 + o1 - d1)
    v2bar = -(t0 * psi[0] + t1 * psi[1] + t2 * psi[2] + t3 * psi[3])
    v2d_dot = (v2bar - v2d) / tau2
    s2 = v1 - v2d
    v3bar = -l2 * s2 + k1 * v0 + v2d_dot
    v3d_dot = (v3bar - v3d) / tau3
    s3 = v2 - v3d
    v4bar = -l3 * s3 + k2 * v0 + v3d_dot
    v4d_dot = (v4bar - v4d) / tau4
    s4 = v3 - v4d
    u = -l4 * s4 + k3 * v0 + v4d_dot - delta
    g = [psi[i] * s1 - eta * th for i, th in enumerate((t0, t1, t2, t3))]
    th_dot = [row[0] * g[0] + row[1] * g[1] + row[2] * g[2] + row[3] * g[3] for row in lam]
    # the plant (plant_rhs) and the K-filters (kfilter_rhs)
    d = _dist(p["disturbance"], t)
    sy = math.sin(y)
    return np.array([
        w1, -(Mgl * math.sin(q1) + K * (q1 - q2)) / I, w2, (u - d - K * (q2 - q1)) / J,
        o1 - k0 * o0 + k0 * y, o2 - k1 * o0 + k1 * y, o3 - k2 * o0 + k2 * y, -k3 * o0 + k3 * y,
        f11 - k0 * f10, f12 - k1 * f10 - y, f13 - k2 * f10, -k3 * f10,
        f21 - k0 * f20, f22 - k1 * f20 - sy, f23 - k2 * f20, -k3 * f20,
        f31 - k0 * f30, f32 - k1 * f30, f33 - k2 * f30, -k3 * f30 - sy,
        v1 - k0 * v0, v2 - k1 * v0, v3 - k2 * v0, -k3 * v0 + u,
        *th_dot, v2d_dot, v3d_dot, v4d_dot])


def adsc_initial_state(t0, x0, theta0, p, filters0=None):
    """K-filters zero (or filters0 (5,4)), theta_hat = theta0, DSC filters at rest in
    order: v2d = v2bar, then v3d = v3bar (v2d' = 0), then v4d = v4bar (v3d' = 0)."""
    X = np.zeros(31)
    X[:4] = np.asarray(x0, float)
    if filters0 is not None:
        X[4:24] = np.asarray(filters0, float).ravel()
    X[24:28] = np.asarray(theta0, float)
    for i in range(3):
        _, aux = adsc_control(t0, X, p)
        X[28 + i] = aux["vbar"][i]
    return X


def _theta_to_params(th, floor=1e-3):
    th = np.atleast_2d(th)
    th4 = np.maximum(th[:, 3], floor)
    return th[:, 0] / th4, th[:, 1] / th4, th[:, 2] / th4, 1.0 / th4


def simulate_adsc(t_eval, I, J, K, Mgl, x0, k, l, tau, Lambda, eta=0.0, theta0=(0, 0, 0, 0),
                  Delta=0.0, amplitudes=(1.0,), frequencies=(1.0,), phases=(0.0,),
                  disturbance=None, rtol=DEFAULT_RTOL, atol=DEFAULT_ATOL,
                  method=DEFAULT_METHOD, blowup=1e6, max_step=np.inf):
    """Output-feedback ADSC (only q1 measured). tau = (tau2, tau3, tau4) [s],
    Lambda = 4 diagonal gains, eta sigma-modification, theta0 initial estimate,
    Delta constant bias subtracted from u [N m]. blowup: stop (terminal event) when
    max|x| exceeds it (default 1e6; None disables); the outputs then end at that time and
    ``diverged``/``t_blowup`` say so.  For small tau the loop is stiff: method='Radau' is
    several times faster than the default DOP853 at equal accuracy.

    Returns dict t, x (N,4), u (N, recomputed from the state), y_ref (N), theta_hat (N,4),
    z (N,4), z_hat (N,4; estimated params a_i = th_i/max(th4,1e-3), b0 = 1/max(th4,1e-3)),
    z_hat_true_params (N,4), s (N,4), filters, vd (N,3), plus solver info
    (diverged, t_blowup, wall_time, ...)."""
    p = make_adsc_params(I, J, K, Mgl, k, l, tau, Lambda, eta, Delta, amplitudes,
                         frequencies, phases, disturbance)
    t_eval = np.asarray(t_eval, float)
    X0 = adsc_initial_state(t_eval[0], x0, theta0, p)
    sol, info = _solve(lambda t, X: adsc_rhs(t, X, p), t_eval, X0, rtol, atol, method,
                       blowup, max_step=max_step)
    Y = sol.y.T
    us, ss = [], []
    for ti, Xi in zip(sol.t, Y):
        u, aux = adsc_control(ti, Xi, p)
        us.append(u)
        ss.append(aux["s"])
    F = Y[:, 4:24].reshape(-1, 5, 4)
    th = Y[:, 24:28]
    a1h, a2h, a3h, b0h = _theta_to_params(th)
    out = dict(t=sol.t, x=Y[:, :4], u=np.array(us),
               y_ref=desired(sol.t, amplitudes, frequencies, phases)[0],
               theta_hat=th, z=x_to_z(Y[:, :4], I, J, K),
               z_hat=z_hat_from_filters(F, a1h, a2h, a3h, b0h),
               z_hat_true_params=z_hat_from_filters(F, *canonical_params(I, J, K, Mgl)),
               s=np.array(ss).reshape(-1, 4), vd=Y[:, 28:31],
               filters={n: F[:, i, :] for i, n in enumerate(["omega", "phi1", "phi2", "phi3", "v"])},
               state=Y)
    out.update(info)
    return out


# ----------------------------------------------------------------------------------
# Linearisation at the origin
# ----------------------------------------------------------------------------------
def jacobian_fd(f, X0, step=1e-6):
    """Central finite-difference Jacobian of f: R^n -> R^n at X0."""
    X0 = np.asarray(X0, float)
    n = X0.size
    Jm = np.zeros((n, n))
    for j in range(n):
        dX = np.zeros(n)
        dX[j] = step
        Jm[:, j] = (f(X0 + dX) - f(X0 - dX)) / (2 * step)
    return Jm


def closed_loop_rhs_at_origin(kind, I, J, K, Mgl, c=None, tau=None, k=None, l=None):
    """Return (f, X0): the autonomous closed-loop rhs with yd = 0 (and for 'adsc'
    theta_hat frozen at theta_true, Lambda = 0, Delta = 0) restricted to the reduced
    state, and the equilibrium X0 = 0."""
    if kind == "dsc":
        p = make_dsc_params(I, J, K, Mgl, c, tau, (), (), ())
        return (lambda X: dsc_rhs(0.0, X, p)), np.zeros(7)
    if kind == "adsc":
        p = make_adsc_params(I, J, K, Mgl, k, l, tau, np.zeros(4), 0.0, 0.0, (), (), ())
        th = theta_true(I, J, K, Mgl)

        def f(Xr):
            X = np.concatenate([Xr[:24], th, Xr[24:27]])
            dX = adsc_rhs(0.0, X, p)
            return np.concatenate([dX[:24], dX[28:31]])
        return f, np.zeros(27)
    raise ValueError(f"unknown kind {kind!r}")


def linearize_closed_loop(kind, I, J, K, Mgl, c=None, tau=None, k=None, l=None,
                          which="fd", step=1e-6):
    """Jacobian at the origin (yd = 0, x = 0, filters at their equilibrium 0) of the
    continuous closed loop.
      kind='dsc':  state x(4), z2d, z3d, z4d; needs c (4), tau (scalar).
      kind='adsc': theta_hat frozen at theta_true; state x(4), omega, phi1, phi2, phi3,
                   v (4 each), v2d, v3d, v4d (27); needs k, l (4 each), tau (3 or scalar).
    which: 'fd' (central differences of the closed-loop rhs, step `step`) or 'analytic'."""
    if which == "analytic":  # flexjoint.report.linearization (check-gains, the stability map)
        return _lin.jacobian(kind, I, J, K, Mgl, c, tau, k, l)
    f, X0 = closed_loop_rhs_at_origin(kind, I, J, K, Mgl, c, tau, k, l)
    return jacobian_fd(f, X0, step)


def max_real_eigenvalue(kind, I, J, K, Mgl, c=None, tau=None, k=None, l=None,
                        which="analytic", step=1e-6):
    """max Re(eig) of :func:`linearize_closed_loop` (> 0: origin locally unstable)."""
    Jm = linearize_closed_loop(kind, I, J, K, Mgl, c, tau, k, l, which, step)
    return float(np.max(np.linalg.eigvals(Jm).real))


# ----------------------------------------------------------------------------------
PAPER = dict(I=1.0, J=1.0, K=40.0, Mgl=5.0, x0=[0.5, 0.0, 0.0, 0.0],
             k=[10.0, 50.0, 110.0, 80.0], l=[10.0, 9.0, 6.0, 4.0], c=[10.0, 9.0, 6.0, 4.0],
             Lambda=[950.0, 60.0, 830.0, 0.3], tau=0.2)


def paper_adsc_summary(tau=0.005, t_final=20.0, n=4001, blowup=1e3, **kw):
    """Run the paper's ADSC (eta = 0, theta0 = 0, Delta = 0, yd = sin t) and summarise."""
    P = PAPER
    t = np.linspace(0.0, t_final, n)
    r = simulate_adsc(t, P["I"], P["J"], P["K"], P["Mgl"], P["x0"], P["k"], P["l"],
                      (tau,) * 3, P["Lambda"], eta=0.0, theta0=np.zeros(4), Delta=0.0,
                      blowup=blowup, **kw)
    err = r["x"][:, 0] - r["y_ref"]
    late = r["t"] >= 10.0
    return dict(tau=tau, ran_to=float(r["t"][-1]), diverged=r["diverged"],
                t_blowup=r["t_blowup"], wall_time=r["wall_time"], nfev=r["nfev"],
                max_err_late=float(np.max(np.abs(err[late]))) if late.any() else None,
                max_abs_u=float(np.max(np.abs(r["u"]))),
                theta_final=r["theta_hat"][-1], theta_true=theta_true(P["I"], P["J"], P["K"], P["Mgl"]),
                status=r["status"], message=r["message"])


if __name__ == "__main__":
    np.set_printoptions(precision=5, suppress=False)
    P = PAPER
    for kind, kw in [("dsc", dict(c=P["c"], tau=0.2)), ("dsc", dict(c=P["c"], tau=0.005)),
                     ("adsc", dict(k=P["k"], l=P["l"], tau=0.2)),
                     ("adsc", dict(k=P["k"], l=P["l"], tau=0.005))]:
        print(kind, kw.get("tau"), "max Re eig =",
              max_real_eigenvalue(kind, P["I"], P["J"], P["K"], P["Mgl"], **kw))
    for tau in (0.005, 0.2):
        print(paper_adsc_summary(tau))

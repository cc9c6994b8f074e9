"""The flexible-joint model of eq. (1)-(2) in NumPy and plain floats, for code that runs beside
the C library: the report's linearization, the python-control plant, a user's own loop around
``flexjoint.Controller`` (``plant_step_zoh``). Written from the plant equation (SI units)::

    I q1'' + Mgl sin q1 + K (q1 - q2) = 0            (link)
    J q2'' + K (q2 - q1) + d(t)       = u            (motor)

with I, J [kg m^2], K [N m/rad], Mgl [N m], q1, q2 [rad], u, d [N m];
state x = [q1, q1', q2, q2'] ([rad, rad/s, rad, rad/s]). Canonical (observer) form, q2 eliminated::

    y'''' + a1 y'' + a2 (sin y)'' + a3 sin y = b0 (u - d),  y = q1
    a1 = K (I + J)/(I J)  [1/s^2],  a2 = Mgl/I  [1/s^2],
    a3 = K Mgl/(I J)      [1/s^4],  b0 = K/(I J) [1/(kg m^2 s^2)]
    z1 = y, z2 = y', z3 = y'' + a1 y + a2 sin y = K (q1/J + q2/I), z4 = z3'

The same maps computed by the C++ core are ``flexjoint.canonical_params``, ``flexjoint.x_to_z`` and
``flexjoint.z_to_x``; the tests check this module against the core and against the independent
reference (python/tests/verification/reference.py, which builds on it).
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["canonical_params", "theta_true", "x_to_z_matrix", "x_to_z", "z_to_x", "plant_rhs", "plant_step_zoh",
           "plant_linear", "A_shift", "A0_matrix"]


def canonical_params(I, J, K, Mgl):
    """Canonical-form coefficients (a1, a2, a3, b0) of
    y'''' + a1 y'' + a2 (sin y)'' + a3 sin y = b0 (u - d).

    a1 = K(I+J)/(IJ) [1/s^2], a2 = Mgl/I [1/s^2], a3 = K Mgl/(IJ) [1/s^4],
    b0 = K/(IJ) [1/(kg m^2 s^2)].
    """
    a1 = K * (I + J) / (I * J)
    a2 = Mgl / I
    a3 = K * Mgl / (I * J)
    b0 = K / (I * J)
    return a1, a2, a3, b0


def theta_true(I, J, K, Mgl):
    """theta = [a1/b0, a2/b0, a3/b0, 1/b0] = [I+J, J Mgl/K, Mgl, I J/K]."""
    a1, a2, a3, b0 = canonical_params(I, J, K, Mgl)
    return np.array([a1 / b0, a2 / b0, a3 / b0, 1.0 / b0])


def x_to_z_matrix(I, J, K, Mgl=None):
    """Constant matrix T with z = T x (the map is linear):
    z1 = q1, z2 = q1', z3 = K(q1/J + q2/I), z4 = K(q1'/J + q2'/I)."""
    return np.array([
        [1.0, 0.0, 0.0, 0.0],
        [0.0, 1.0, 0.0, 0.0],
        [K / J, 0.0, K / I, 0.0],
        [0.0, K / J, 0.0, K / I],
    ])


def x_to_z(x, I, J, K, Mgl=None):
    """Physical state x=[q1,q1',q2,q2'] -> canonical state z; x of shape (4,) or (N,4)."""
    return np.asarray(x, float) @ x_to_z_matrix(I, J, K).T


def z_to_x(z, I, J, K, Mgl=None):
    """Inverse of :func:`x_to_z`: q1 = z1, q1' = z2, q2 = (I/K) z3 - (I/J) z1,
    q2' = (I/K) z4 - (I/J) z2.  z of shape (4,) or (N,4)."""
    z = np.asarray(z, float)
    Tinv = np.array([
        [1.0, 0.0, 0.0, 0.0],
        [0.0, 1.0, 0.0, 0.0],
        [-I / J, 0.0, I / K, 0.0],
        [0.0, -I / J, 0.0, I / K],
    ])
    return z @ Tinv.T


def plant_rhs(t, x, u, d, I, J, K, Mgl):
    """Plant dx/dt (eq. 2): q1'' = -(Mgl sin q1 + K(q1-q2))/I, q2'' = (u - d - K(q2-q1))/J.
    u, d are the torque values [N m] at time t."""
    q1, w1, q2, w2 = x
    return np.array([
        w1,
        -(Mgl * np.sin(q1) + K * (q1 - q2)) / I,
        w2,
        (u - d - K * (q2 - q1)) / J,
    ])


def plant_step_zoh(x, u, dt, I, J, K, Mgl, d=None, t=0.0, substeps=1):
    """The plant over one sample period with the torque u held (zero-order
    hold): `substeps` classic fourth-order Runge-Kutta steps of eq. (2),
    d(t) [N m] (a function of t, or None for 0) evaluated at the stage times.
    Returns the state at t + dt as a list [q1, q1', q2, q2']. Plain floats, so
    a Python loop around it (a user's own plant with flexjoint.Controller) is
    cheap; written from the plant equation, independent of the C++."""
    h = dt / substeps
    q1, w1, q2, w2 = (float(v) for v in x)
    u = float(u)

    def f(tt, a, b, c, e):
        dd = 0.0 if d is None else float(d(tt))
        return (b, -(Mgl * math.sin(a) + K * (a - c)) / I, e, (u - dd - K * (c - a)) / J)

    for n in range(substeps):
        t0 = t + n * h
        k1 = f(t0, q1, w1, q2, w2)
        k2 = f(t0 + h / 2, q1 + h / 2 * k1[0], w1 + h / 2 * k1[1], q2 + h / 2 * k1[2], w2 + h / 2 * k1[3])
        k3 = f(t0 + h / 2, q1 + h / 2 * k2[0], w1 + h / 2 * k2[1], q2 + h / 2 * k2[2], w2 + h / 2 * k2[3])
        k4 = f(t0 + h, q1 + h * k3[0], w1 + h * k3[1], q2 + h * k3[2], w2 + h * k3[3])
        q1 += h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        w1 += h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
        q2 += h / 6 * (k1[2] + 2 * k2[2] + 2 * k3[2] + k4[2])
        w2 += h / 6 * (k1[3] + 2 * k2[3] + 2 * k3[3] + k4[3])
    return [q1, w1, q2, w2]


def A_shift():
    """Upper shift matrix A (ones on the superdiagonal)."""
    return np.diag(np.ones(3), 1)


def A0_matrix(k):
    """A0 = A - k e1^T (first column = -k)."""
    A0 = A_shift()
    A0[:, 0] -= np.asarray(k, float)
    return A0


def plant_linear(I, J, K, Mgl):
    """(A, B) of the plant linearized at the origin: x' = A x + B u (sin q1 -> q1)."""
    Ap = np.array([[0.0, 1.0, 0.0, 0.0],
                   [-(Mgl + K) / I, 0.0, K / I, 0.0],
                   [0.0, 0.0, 0.0, 1.0],
                   [K / J, 0.0, -K / J, 0.0]])
    Bp = np.array([0.0, 0.0, 0.0, 1.0 / J])
    return Ap, Bp

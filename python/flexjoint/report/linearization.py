"""The continuous closed loops linearized at the origin (y_d = 0, x = 0, filters at rest), for
``flexjoint check-gains`` (theorem.stability_margin) and the stability map of ``flexjoint reproduce``.

Analytic Jacobians built from the linearized laws (sin y -> y), each signal a row vector over the
closed-loop state:

- DSC (7 states): x (4), the filter states z2d, z3d, z4d; gains c (4), one common tau;
- ADSC (27 states), theta_hat frozen at the true theta: x (4), the K-filters omega, phi1, phi2,
  phi3, v (4 each), the filter states v2d, v3d, v4d; gains k, l (4 each), tau (3 or one).

max Re(eig) > 0: the origin is locally unstable. The tests check these Jacobians against central
differences of the independent reference's closed-loop right-hand sides
(python/tests/test_reference_selfcheck.py) and against python-control's linearization of the C
library's sampled loop (python/tests/test_control.py).
"""
from __future__ import annotations

import numpy as np

from ..model import A0_matrix, canonical_params, plant_linear, theta_true, x_to_z_matrix

__all__ = ["dsc_jacobian", "adsc_jacobian", "jacobian", "max_real_eigenvalue"]


def dsc_jacobian(I, J, K, Mgl, c, tau):
    """Exact Jacobian of the DSC loop at the origin (yd = 0), built from the linearised law
    (sin z1 -> z1), each signal as a row vector over the 7 states."""
    a1, a2, a3, b0 = canonical_params(I, J, K, Mgl)
    c1, c2, c3, c4 = c
    n = 7
    U = np.eye(n)
    T = np.zeros((4, n))
    T[:, :4] = x_to_z_matrix(I, J, K)
    z1, z2, z3, z4 = T
    e1 = z1
    al1 = -c1 * e1
    z2dd = (al1 - U[4]) / tau
    e2 = z2 - U[4]
    al2 = -e1 - c2 * e2 + (a1 + a2) * z1 + z2dd
    z3dd = (al2 - U[5]) / tau
    e3 = z3 - U[5]
    al3 = -e2 - c3 * e3 + z3dd
    z4dd = (al3 - U[6]) / tau
    e4 = z4 - U[6]
    u = (a3 * z1 + z4dd - e3 - c4 * e4) / b0
    Ap, Bp = plant_linear(I, J, K, Mgl)
    Jm = np.zeros((n, n))
    Jm[:4, :4] = Ap
    Jm[:4] += np.outer(Bp, u)
    Jm[4], Jm[5], Jm[6] = z2dd, z3dd, z4dd
    return Jm


def adsc_jacobian(I, J, K, Mgl, k, l, tau):
    """Exact Jacobian at the origin of the ADSC loop with theta_hat frozen at theta_true;
    state (27) = x(4), omega, phi1, phi2, phi3, v (4 each), v2d, v3d, v4d."""
    k = np.asarray(k, float)
    l1, l2, l3, l4 = l
    tau2, tau3, tau4 = np.broadcast_to(np.asarray(tau, float), (3,))
    th = theta_true(I, J, K, Mgl)
    n = 27
    U = np.eye(n)
    A0 = A0_matrix(k)
    y = U[0]
    om, ph1, ph2, ph3, v = (U[4 + 4 * b: 8 + 4 * b] for b in range(5))
    s1 = y
    psi = np.array([ph1[1], ph2[1], ph3[1], l1 * s1 + om[1]])
    v2bar = -th @ psi
    v2dd = (v2bar - U[24]) / tau2
    s2 = v[1] - U[24]
    v3bar = -l2 * s2 + k[1] * v[0] + v2dd
    v3dd = (v3bar - U[25]) / tau3
    s3 = v[2] - U[25]
    v4bar = -l3 * s3 + k[2] * v[0] + v3dd
    v4dd = (v4bar - U[26]) / tau4
    s4 = v[3] - U[26]
    u = -l4 * s4 + k[3] * v[0] + v4dd
    Ap, Bp = plant_linear(I, J, K, Mgl)
    Jm = np.zeros((n, n))
    Jm[:4, :4] = Ap
    Jm[:4] += np.outer(Bp, u)
    for b in range(5):
        Jm[4 + 4 * b: 8 + 4 * b, 4 + 4 * b: 8 + 4 * b] = A0
    Jm[4:8, 0] += k            # omega' = A0 omega + k y
    Jm[8 + 1, 0] += -1.0       # F1 = -e2 y
    Jm[12 + 1, 0] += -1.0      # F2 = -e2 sin y ~ -e2 y
    Jm[16 + 3, 0] += -1.0      # F3 = -e4 sin y ~ -e4 y
    Jm[20 + 3] += u            # v' = A0 v + e4 u
    Jm[24], Jm[25], Jm[26] = v2dd, v3dd, v4dd
    return Jm


def jacobian(kind, I, J, K, Mgl, c=None, tau=None, k=None, l=None):
    """The analytic Jacobian of the closed loop of `kind` ("dsc": c, tau; "adsc": k, l, tau)."""
    if kind == "dsc":
        return dsc_jacobian(I, J, K, Mgl, c, tau)
    if kind == "adsc":
        return adsc_jacobian(I, J, K, Mgl, k, l, tau)
    raise ValueError(f"unknown kind {kind!r}")


def max_real_eigenvalue(kind, I, J, K, Mgl, c=None, tau=None, k=None, l=None):
    """max Re(eig) of :func:`jacobian` [1/s] (> 0: origin locally unstable)."""
    return float(np.max(np.linalg.eigvals(jacobian(kind, I, J, K, Mgl, c, tau, k, l)).real))

"""Gains of the lqg controller (see the equations at the top of cpp/include/flexjoint/lqg.hpp),
computed with SciPy, plus the linearized closed loop used to check the design's stability."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import linalg, signal

RUNGS = 3              # supervisor ladder: bandwidths w 2^(-j/2), j = 0..RUNGS-1
CLIMB_FRACTION = 0.8   # climb when the next rung's command stays within this fraction of the limit
DWELL_TIME_CONSTANTS = 1.0  # ... for this many 1/w_j


@dataclass
class LqgDesign:
    dt: float
    I: float
    J: float
    K: float
    Mgl: float
    bandwidth: float
    observer_bandwidth: float
    phi: np.ndarray        # 5x5
    gu: np.ndarray         # 5
    gg: np.ndarray         # 5
    kalman: np.ndarray     # 5
    feedback: np.ndarray   # RUNGS x 4
    dwell: np.ndarray      # RUNGS (samples)

    def closed_loop_matrix(self, rung: int = 0, cos_q1: float = 1.0) -> np.ndarray:
        """The 9x9 matrix of the sampled loop linearized about a trajectory point with
        cos(q1) = cos_q1 (1: the origin), nominal plant, no limit. State
        [x_k (4), xi+_{k-1} (5)] -> next: the plant is the exact ZOH of the linearization, the
        controller the filter and feedback (reference zero)."""
        I, J, K, Mgl, dt = self.I, self.J, self.K, self.Mgl, self.dt
        a = np.array([[0, 1, 0, 0], [-(K + Mgl * cos_q1) / I, 0, K / I, 0], [0, 0, 0, 1], [K / J, 0, -K / J, 0]])
        b = np.array([0, 0, 0, 1 / J])
        m = np.zeros((5, 5))
        m[:4, :4], m[:4, 4] = a * dt, b * dt
        e = linalg.expm(m)
        ap, bp = e[:4, :4], e[:4, 4]
        # Controller at sample k: xi-_k = Phi_lin xi+_{k-1} + Gu u_{k-1} (g linearized: Gg (q1 + q1' dt/2 - ...)
        # is second order about 0: sin q - q = O(q^3)), xi+_k = xi-_k + L (y_k - xi-_k[0]),
        # u_k = -F xi+_k[:4] + xi+_k[4].
        F = self.feedback[rung]
        w = np.concatenate([-F, [1.0]])          # u_k = w . xi+_k
        # state s_k = [x_k, xi+_{k-1}, u_{k-1}] would need u_{k-1}; use xi+ recursion:
        # xi+_k = (I - L C)(Phi xi+_{k-1} + Gu w.xi+_{k-1}) + L C x_k
        C = np.zeros(5)
        C[0] = 1.0
        IL = np.eye(5) - np.outer(self.kalman, C)
        ctrl = IL @ (self.phi + np.outer(self.gu, w))
        # x_{k+1} = ap x_k + bp u_k, u_k = w . xi+_k = w . (ctrl xi+_{k-1} + L x_k[0])
        top = np.hstack([ap + np.outer(bp, w @ np.outer(self.kalman, C[:4] if False else np.eye(5)[0, :4]) ),
                         np.outer(bp, w @ ctrl)])
        bottom = np.hstack([np.outer(self.kalman, np.eye(4)[0]), ctrl])
        return np.vstack([top, bottom])

    def closed_loop_eigenvalues(self, rung: int = 0, cos_q1: float = 1.0) -> np.ndarray:
        return np.linalg.eigvals(self.closed_loop_matrix(rung, cos_q1))


def discretization(dt, I, J, K, Mgl):
    m = np.zeros((7, 7))
    m[0, 1] = 1.0
    m[1, 0] = -(K + Mgl) / I
    m[1, 2] = K / I
    m[2, 3] = 1.0
    m[3, 0] = K / J
    m[3, 2] = -K / J
    m[3, 4] = -1.0 / J
    m[3, 5] = 1.0 / J
    m[1, 6] = -Mgl / I
    e = linalg.expm(m * dt)
    return e[:5, :5], e[:5, 5], e[:5, 6]


def design(dt, I, J, K, Mgl, bandwidth, observer_bandwidth) -> LqgDesign:
    b0 = K / (I * J)
    phi, gu, gg = discretization(dt, I, J, K, Mgl)
    q = np.zeros((5, 5))
    q[4, 4] = dt * dt * observer_bandwidth ** 10 / b0 ** 2
    c = np.zeros((5, 1))
    c[0, 0] = 1.0
    p = linalg.solve_discrete_are(phi.T, c, q, np.array([[1.0]]))
    kalman = p[:, 0] / (p[0, 0] + 1.0)
    a4, b4 = phi[:4, :4], gu[:4].reshape(4, 1)
    feedback, dwell = [], []
    for j in range(RUNGS):
        w = bandwidth * 2.0 ** (-0.5 * j)
        s_poles = [w * np.exp(1j * (np.pi / 2 + (2 * m - 1) * np.pi / 8)) for m in (1, 2)]
        s_poles += [np.conj(v) for v in s_poles]
        z_poles = np.exp(np.array(s_poles) * dt)
        placed = signal.place_poles(a4, b4, z_poles)
        feedback.append(np.asarray(placed.gain_matrix).ravel())
        dwell.append(int(math.ceil(DWELL_TIME_CONSTANTS / (w * dt))))
    return LqgDesign(dt, I, J, K, Mgl, bandwidth, observer_bandwidth, phi, gu, gg, kalman,
                     np.array(feedback), np.array(dwell))

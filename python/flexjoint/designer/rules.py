"""The design rules of `flexjoint.design` (docs/design.md): from the plant's own scales to a kind and its
gains. Every number here is a scale of the plant, the sensor, the torque limit or the sample rate, or a
ratio stated (with the measurement behind it) in docs/design.md; nothing is a table of tuned cases.

Scales (nominal plant I, J, K, Mgl; the box: relative half-width u, or per-parameter ranges
[lo, hi] of I, J, K, Mgl, e.g. the identified intervals):

    theta            = [I + J, Mgl J/K, Mgl, I J/K]
    w_r              = sqrt(K (1/I + 1/J))                        nominal resonance
    w_rmin, w_rmax   = sqrt(theta1 / theta4) at the box's extremes lowest / highest resonance
    T_move           fastest degree-9 rest-to-rest move of 1 rad whose nominal inverse dynamics stays
                     within 50 % of the torque limit; w_move = 2 pi / T_move
    w_nyq            = pi / dt
"""
from __future__ import annotations

import math

import numpy as np

POLY9 = np.array([0, 0, 0, 0, 0, 126, -420, 540, -315, 70], float)
PAPER = dict(I=1.0, J=1.0, K=40.0, Mgl=5.0, torque_limit=20.0)   # the plant the shipped aof gains belong to

# Ratios of the rules (docs/design.md says where each comes from)
DOB_OBSERVER_RATIO = 1.0 / 3.0      # w_o = w_rmin / 3           (docs/dob.md's rule)
DOB_FEEDBACK_RATIO = 0.4            # w_c = 0.4 w_rmin           (docs/dob.md's rule, the core's key 0)
DOB_FEEDBACK_RATIOS = (0.9, 0.8, 0.7, 0.6, 0.5, 0.4)  # design's w_c / w_rmin: the first (largest) that the
                                    # noise band and the margin allow (docs/design.md "Gains"); 0.9, not 1:
                                    # at 1 the horizontal joint with K = 50 and friction passes the u HF target
DOB_MARGIN = -0.5                   # worst max Re(s) [1/s] over the 16 corners (test_dob.py's bound)
DOB_DAMPING = 0.2                   # zeta_c = zeta_o            (docs/dob.md's rule)
DOB_DAMPING_MIN = 0.03              # the noise rule lowers the damping no further
NOISE_SHARE = 0.55                  # the nominal u noise band <= 0.55 x the target: the check's worst point of
                                    # the box at K = 4000 was 1.68x the nominal (0.119 vs 0.071 N m at 0.7)
NYQUIST_SHARE = 0.25                # no rate of the rules above pi / (4 dt)
NOISE_GAIN = 0.5                    # u HF ~ NOISE_GAIN (I + J) w_c^2 sigma_eff (the aof's rough scale)
AUTO_RATIO = 2.0                    # dob iff w_rmin >= AUTO_RATIO w_move (docs/design.md)
UHF_TARGET = 0.005                  # the u HF RMS target: 0.5 % of the torque limit


def theta_of(I, J, K, Mgl) -> list[float]:
    return [I + J, Mgl * J / K, Mgl, I * J / K]


def box(I, J, K, Mgl, u) -> dict:
    return {"I": [I * (1 - u), I * (1 + u)], "J": [J * (1 - u), J * (1 + u)],
            "K": [K * (1 - u), K * (1 + u)], "Mgl": [Mgl * (1 - u), Mgl * (1 + u)]}


def resonances(I, J, K, Mgl, u) -> tuple[float, float, float]:
    """(w_r nominal, w_rmin, w_rmax) with the theta box of parameter_ranges (what the dob computes)."""
    return resonances_of_box(I, J, K, Mgl, box(I, J, K, Mgl, u))


def resonances_of_box(I, J, K, Mgl, b: dict) -> tuple[float, float, float]:
    """(w_r nominal, w_rmin, w_rmax) over a per-parameter box b = {I: [lo, hi], J, K, Mgl}
    (parameter_ranges, e.g. the 95 % intervals `flexjoint identify` writes)."""
    th1 = (b["I"][0] + b["J"][0], b["I"][1] + b["J"][1])
    th4 = (b["I"][0] * b["J"][0] / b["K"][1], b["I"][1] * b["J"][1] / b["K"][0])
    return math.sqrt(K * (1 / I + 1 / J)), math.sqrt(th1[0] / th4[1]), math.sqrt(th1[1] / th4[0])


def poly9(a: float, b: float, T: float, t: np.ndarray) -> np.ndarray:
    """y_d^(0..4) (shape (len(t), 5)) of the rest-to-rest degree-9 move a -> b in T (t from its start)."""
    t = np.asarray(t, float)
    s = np.clip(t / T, 0.0, 1.0)
    out = np.zeros((len(t), 5))
    c = POLY9.copy()
    for k in range(5):
        out[:, k] = np.polynomial.polynomial.polyval(s, c) / T ** k
        c = np.polynomial.polynomial.polyder(c)
    out *= (b - a)
    out[:, 0] += a
    inside = (t > 0) & (t < T)
    out[~inside, 1:] = 0.0
    return out


def inverse_dynamics(I, J, K, Mgl, yd: np.ndarray, b1=0.0, b2=0.0, Fc=0.0, vc=1e-3) -> np.ndarray:
    """u of eq. (1) (with the friction terms of the check's plant) along y_d^(0..4) (rows)."""
    y, y1, y2, y3, y4 = yd.T
    s, c = np.sin(y), np.cos(y)
    q2d = y1 + (I * y3 + Mgl * c * y1 + b1 * y2) / K
    q2dd = y2 + (I * y4 + Mgl * (c * y2 - s * y1 * y1) + b1 * y3) / K
    return J * q2dd + I * y2 + b1 * y1 + Mgl * s + b2 * q2d + Fc * np.tanh(q2d / vc)


def fastest_move(I, J, K, Mgl, torque: float, distance: float = 1.0) -> float:
    """Shortest duration of the degree-9 move 0 -> distance whose nominal inverse dynamics stays within
    `torque` (bisection on 400 points of the move); inf if even 60 s does not fit (gravity alone)."""
    t01 = np.linspace(0.0, 1.0, 400)

    def peak(T):
        return float(np.max(np.abs(inverse_dynamics(I, J, K, Mgl, poly9(0.0, distance, T, t01 * T)))))

    lo, hi = 1e-3, 60.0
    if peak(hi) > torque:
        return math.inf
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if peak(mid) > torque else (lo, mid)
    return hi


def noise_sigma(counts: int, noise: float) -> float:
    """The measurement's effective noise: Gaussian std and the quantizer's q / sqrt(12)."""
    q = 2 * math.pi / counts if counts > 0 else 0.0
    return math.sqrt(noise ** 2 + q ** 2 / 12.0)


def noise_bandwidth(M: float, sigma: float, limit: float) -> float:
    """The feedback radius whose u HF RMS reaches the target, UHF_TARGET limit = NOISE_GAIN M w^2 sigma."""
    if sigma <= 0:
        return math.inf
    return math.sqrt(UHF_TARGET * limit / (NOISE_GAIN * M * sigma))


def choose_kind(w_rmin: float, w_move: float) -> str:
    """dob where the lowest resonance over the box is at least AUTO_RATIO x the move's frequency 2 pi / T_move
    (docs/design.md: the paper plant, 0.83x, has no robust dob; K = 400, 4000 and the horizontal joint, 2.5-12x,
    are where the aof needs an observer at 1.7-2.2x the resonance and its noise band is prohibitive)."""
    return "dob" if w_rmin >= AUTO_RATIO * w_move else "aof"


def rigid_floor(M: float, T: float, w_c: float, w_o: float, ratio: float, distance: float = 1.0,
                dwell: float = 2.0, dt: float = 1e-3) -> tuple[float, float]:
    """The dob's first move on a RIGID joint (no resonance, no lag, no delay, no noise): the bound of
    docs/design.md "Why 0.01 rad is out of reach". The structure of dob.hpp on q'' = (u - d) / M: an
    extended-state observer of [q, q', d] with its poles on the Butterworth-3 pattern of radius w_o,
    u = M y_d'' + d_hat - M w_c^2 (q_hat - y_d) - sqrt(2) M w_c (q_hat' - y_d') (Butterworth-2 of radius
    w_c); the true inertia is ratio x M (the feedforward's model error is (ratio - 1) M y_d''). Returns
    (max |e| during the degree-9 move of `distance` in T, max |e| from 0.5 s after arrival). Linear in
    distance and, in time units of T, a function of (w_c T, w_o T, ratio) only."""
    from scipy import signal
    Mt = ratio * M
    l1, l2, l3 = 2.0 * w_o, 2.0 * w_o ** 2, M * w_o ** 3      # s^3 + l1 s^2 + l2 s + l3 / M = Butterworth-3
    k1, k2 = M * w_c ** 2, math.sqrt(2.0) * M * w_c
    # x = [q, q', q_hat, q_hat', d_hat]; inputs r = [y_d, y_d', y_d'']
    # u = M yd'' + d_hat - k1 (q_hat - yd) - k2 (q_hat' - yd')
    cu = np.array([0.0, 0.0, -k1, -k2, 1.0])
    du = np.array([k1, k2, M])
    A = np.zeros((5, 5))
    B = np.zeros((5, 3))
    A[0, 1] = 1.0
    A[1] = cu / Mt
    B[1] = du / Mt
    # observer: q_hat' = q_hat_dot + l1 (q - q_hat); q_hat_dot' = (u - d_hat) / M + l2 (q - q_hat);
    # d_hat' = -l3 (q - q_hat)   (d enters the model as -d / M)
    A[2, 3] = 1.0
    A[2, 0] += l1
    A[2, 2] -= l1
    A[3] = cu / M
    A[3, 4] -= 1.0 / M
    A[3, 0] += l2
    A[3, 2] -= l2
    B[3] = du / M
    A[4, 0] -= l3
    A[4, 2] += l3
    t = np.arange(0.0, T + dwell, dt)
    r = poly9(0.0, distance, T, t)[:, :3]
    C = np.array([[1.0, 0, 0, 0, 0]])
    _, y, _ = signal.lsim((A, B, C, np.zeros((1, 3))), r, t)
    e = np.abs(np.asarray(y).ravel() - r[:, 0])
    moving = t < T
    return float(np.max(e[moving])), float(np.max(e[t >= T + 0.5]))

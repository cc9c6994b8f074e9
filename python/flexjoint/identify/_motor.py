"""The motor angle alone: the linear start of the identification (docs/identification.md, issue 22).

With q2 only, q1 cannot be put into an equation that is linear in the parameters (the link equation has
Mgl sin(q1), and q1 is not measured). The start is therefore the linearized joint (sin q1 ~ q1, around the
hanging rest), whose torque-to-motor-angle transfer function is

    q2 / (u - Fc sg) = N(s) / A(s),   N = I s^2 + (b1 + D) s + K + Mgl,
    A = (J s^2 + (b2 + D) s + K) (I s^2 + (b1 + D) s + K + Mgl) - (D s + K)^2
      = I J s^4 + ... + K Mgl                                   (sg = the sign of q2', Coulomb friction)

(4 poles, 2 zeros: q2 / u = (I s^2 + K + Mgl) / (I J s^4 + (J (K + Mgl) + I K) s^2 + K Mgl) without friction;
its 4 numbers give all of I, J, K, Mgl). Fitted in two steps:

1. The continuous-time transfer function with free coefficients, normalized by I J,

       q2'''' + a3 q2''' + a2 q2'' + a1 q2' + a0 q2 = n2 v'' + n1 v' + n0 v + m2 sg'' + m1 sg' + m0 sg + e

   (v the held torque, e = a0 c2 the motor encoder's zero), every signal through the same zero-phase
   low-pass and central differences as the equation-error fit of _fit.py (the filtered equation holds for the
   filtered signals). Least squares on these regressors is biased by the differentiated noise (errors in
   variables, as the both-angle fit on the K400 plant: -35..-60 %), so the estimate is an instrumental
   variable one (Young's refined IV idea with the Butterworth prefilter kept): the q2 columns of the
   instruments are the same filtered derivatives of the noise-free q2 that the current coefficients simulate
   from the logged torque and sg (their poles reflected into the left half plane where needed), iterated from
   the least-squares estimate (at most 8 times, until the coefficients change by < 1e-6 relative).
   Covariance: the IV sandwich with the residuals summed in 0.5 s blocks.
2. The physical parameters: a minimum-distance fit of the coefficients of the expression above (sg's
   numerator is -Fc N / (I J)) to the 10 (+1) estimated ones, weighted by their standard errors, from the
   closed form of the frictionless case (J = 1 / n2, (K + Mgl) / I = n0 J, K = J (a2 - n0 J),
   Mgl = a0 J K / (n0 J K - a0 J), I = (K + Mgl) / (n0 J)).

A viscous term that step 2 puts on its bound 0 is handed to the refinement as a light damping, 1 % of
sqrt(K J) (on the bound, the refinement's projected steps can stay there, in a local minimum).

The linearization (sin q1 ~ q1: about -1.5 % on Mgl at 0.44 rad of swing) and the Coulomb sign taken from
the filtered velocity leave a bias of a few %; the output-error refinement through the core's plant
(_oe.py, sensors = "motor") removes it. What the motor angle cannot give: the link encoder's zero c1 (q1 is
not measured and c1 does not enter q2), and without gravity (Mgl = 0) the motor encoder's zero c2 (no
equilibrium to refer it to). D, b1, b2 enter q2 through the zeros' and the poles' damping (separately:
Cramer-Rao relative errors 1e-3..1.6e-2 on the three plants of the docs with 20 s logs), Fc directly.
"""
from __future__ import annotations

import math

import numpy as np

from . import _fit
from ._log import LogError

VC = 1e-3            # rad/s: the Coulomb sign's regularization, as in _fit.py
IV_ITER = 8
BLOCK = 0.5          # s: residual blocks of the IV covariance
BANDS = (1.0, 0.7, 0.5, 0.35)   # the start's bandwidths, relative to the identification's


def coefficients(p: dict, fc_on: bool = True, c2_on: bool = True) -> np.ndarray:
    """[a3, a2, a1, a0, n2, n1, n0, m2, m1, m0, e] of the physical parameters (the expression of the docstring)."""
    I, J, K, Mgl = p["I"], p["J"], p["K"], p["Mgl"]
    D, b1, b2, Fc = p.get("D", 0.0), p.get("b1", 0.0), p.get("b2", 0.0), p.get("Fc", 0.0)
    N = np.array([I, b1 + D, K + Mgl])
    A = np.polymul([J, b2 + D, K], N)
    A[2:] -= np.polymul([D, K], [D, K])
    A = A / A[0]
    n = N / (I * J)
    out = [*A[1:], *n]
    if fc_on:
        out += list(-Fc * n)
    if c2_on:
        out.append(A[4] * p.get("c2", 0.0))
    return np.array(out)


class _Signals:
    """The filtered derivatives of q2, the held torque and the Coulomb sign on the fitted rows."""

    def __init__(self, F, lg, rows):
        self.F, self.rows = F, rows
        q2f = F.lp(lg.q2)
        self.y = [q2f] + [F.d(q2f, k) for k in (1, 2, 3, 4)]
        self.v_raw = _fit.held_u(np.nan_to_num(lg.u))
        uf = F.lp(self.v_raw)
        self.v = [uf, F.d(uf, 1), F.d(uf, 2)]
        self.sg_raw = np.tanh(np.nan_to_num(self.y[1]) / VC)
        sf = F.lp(self.sg_raw)
        self.sg = [sf, F.d(sf, 1), F.d(sf, 2)]


def _phi(S, ycols, fc_on, c2_on):
    r = S.rows
    cols = [-ycols[3][r], -ycols[2][r], -ycols[1][r], -ycols[0][r], S.v[2][r], S.v[1][r], S.v[0][r]]
    if fc_on:
        cols += [S.sg[2][r], S.sg[1][r], S.sg[0][r]]
    if c2_on:
        cols.append(np.ones(int(r.sum())))
    return np.column_stack(cols)


def _stable(den):
    """The monic denominator with its roots reflected into the left half plane (and off s = 0)."""
    roots = np.roots(den)
    scale = max(float(np.max(np.abs(roots))), 1e-6)
    roots = np.where(roots.real >= -1e-6 * scale, -np.abs(roots.real) - 1e-6 * scale + 1j * roots.imag, roots)
    return np.real(np.poly(roots))


def _simulate(F, th, S, fc_on):
    """The noise-free q2 the coefficients give from the logged torque and sg (each finite segment from rest)."""
    import warnings

    from scipy import signal
    den = _stable(np.r_[1.0, th[:4]])
    out = np.full(F.n, np.nan)
    parts = [(th[4:7], S.v_raw)] + ([(th[7:10], S.sg_raw)] if fc_on else [])
    sos = []
    with warnings.catch_warnings():     # a numerator whose leading coefficient is ~0: its zero is far away
        warnings.simplefilter("ignore", signal.BadCoefficients)
        for num, inp in parts:
            z, p, k = signal.cont2discrete(signal.tf2zpk(num, den), F.dt, method="zoh")[:3]
            sos.append((signal.zpk2sos(z, p, k), inp))
    for a, b in F.segs:
        out[a:b] = sum(signal.sosfilt(s, inp[a:b]) for s, inp in sos)
    return out


def _iv_cov(Z, Phi, e, block):
    M = Z.T @ Phi
    Minv = np.linalg.pinv(M, rcond=1e-14)
    return Minv @ _fit.block_meat(Z * e[:, None], block) @ Minv.T


def transfer_function(F, lg, rows, fc_on: bool, c2_on: bool, th0=None):
    """The IV estimate of the coefficients [a3..a0, n2..n0, (m2..m0), (e)] and their covariance (from th0, or
    from the least-squares estimate on F's signals)."""
    S = _Signals(F, lg, rows)
    Phi = _phi(S, S.y, fc_on, c2_on)
    Y = S.y[4][rows]
    col = np.sqrt(np.mean(Phi * Phi, axis=0))
    col[col == 0] = 1.0
    th = np.linalg.lstsq(Phi / col, Y, rcond=None)[0] / col if th0 is None else np.array(th0, float)
    Z = Phi
    iters = 0
    for iters in range(1, IV_ITER + 1):
        if not np.all(np.isfinite(th)):
            break
        xs = _simulate(F, th, S, fc_on)
        xf = F.lp(np.nan_to_num(xs))
        Z = _phi(S, [xf] + [F.d(xf, k) for k in (1, 2, 3)], fc_on, c2_on)
        if not np.all(np.isfinite(Z)):
            break
        new = np.linalg.lstsq((Z / col).T @ (Phi / col), (Z / col).T @ Y, rcond=None)[0] / col
        done = np.max(np.abs(new - th) / np.maximum(np.abs(new), 1e-12 * np.max(np.abs(new)))) < 1e-6
        th = new
        if done:
            break
    e = Y - Phi @ th
    nb = max(int(round(BLOCK / lg.dt)), 4 * F.edge)
    block = np.flatnonzero(rows) // nb
    cov = _iv_cov(Z, Phi, e, block)
    return th, cov, iters


def _score(th, cov):
    """The largest relative standard error of the coefficients that carry I, J, K, Mgl (a2, n2, n0; a0 against
    1e-3 n0 where Mgl ~ 0)."""
    se = np.sqrt(np.maximum(np.diag(cov), 0.0))
    if not (np.all(np.isfinite(th)) and np.all(np.isfinite(se))):
        return math.inf
    return max(se[1] / abs(th[1]), se[4] / abs(th[4]), se[6] / abs(th[6]), se[3] / max(abs(th[3]), 1e-3 * abs(th[6])))


def _select(F, lg, rows, fc_on, c2_on):
    """The IV fit at the identification bandwidth and at 0.7, 0.5, 0.35 of it: the one with the smallest
    _score (the 4th derivative's noise grows as the bandwidth^4.5; too low a bandwidth cuts the resonance)."""
    best = None
    for f in BANDS:
        Fb = F if f == 1.0 else _fit.Filtered(lg, F.fc * f, 4)
        rb = rows & Fb.usable
        if rb.sum() < 10 * Fb.edge:
            continue
        th, cov, iters = transfer_function(Fb, lg, rb, fc_on, c2_on)
        sc = _score(th, cov)
        if best is None or sc < best[0]:
            best = (sc, th, cov, iters, Fb)
    return best[1:]


def start(F, lg, rows, fit, offsets):
    """(p, se, cov, free, jacobian, note): the physical parameters of the linear start and their standard errors."""
    from scipy import optimize
    fc_on = "Fc" in fit
    c2_on = bool(offsets)
    th, cov, iters, F = _select(F, lg, rows, fc_on, c2_on)
    se_th = np.sqrt(np.maximum(np.diag(cov), 0.0))
    a3, a2, a1, a0, n2, n1, n0 = th[:7]
    bad = LogError(f"log {lg.source!r}: the motor angle does not determine the joint: its fitted transfer function "
                   f"q2/u (poles {np.array2string(np.roots(np.r_[1.0, th[:4]]), precision=3)}) is not that of a "
                   "flexible joint; the log needs a torque with content around the resonance and motion of the motor, "
                   "well above the Coulomb friction (a motor that sticks much of the time is not a linear transfer "
                   "function)")
    if not (np.all(np.isfinite(th)) and n2 > 0 and n0 > 0):
        raise bad
    J = 1.0 / n2
    alpha = n0 * J
    K = J * (a2 - alpha)
    if not K > 0:
        raise bad
    den = alpha * K - a0 * J
    Mgl = a0 * J * K / den if den > 0 and a0 > 0 else 0.0
    I = (K + Mgl) / alpha
    b1 = max(n1 * I * J, 0.0)
    b2 = max(J * (a3 - b1 / I), 0.0)
    Fc = 0.0
    if fc_on:
        Fc = max(-float(np.dot(th[7:10], th[4:7]) / np.dot(th[4:7], th[4:7])), 0.0)
    c2 = float(th[-1] / a0) if c2_on and abs(a0) > 0 else 0.0
    free = ["I", "J", "K", "Mgl"] + (["c2"] if c2_on else []) + [k for k in ("D", "b1", "b2", "Fc") if k in fit]
    p0 = {"I": I, "J": J, "K": K, "Mgl": Mgl, "c1": 0.0, "c2": c2, "D": 0.0, "b1": b1, "b2": b2, "Fc": Fc}
    w = 1.0 / np.maximum(se_th, 1e-12 * np.abs(th) + 1e-300)

    def params(x):
        q = dict(p0)
        q.update(zip(free, x))
        return q

    def res(x):
        return (coefficients(params(x), fc_on, c2_on) - th) * w
    x0 = np.array([p0[k] for k in free])
    lo = np.array([-np.inf if k == "c2" else (1e-9 * abs(p0[k]) if k in ("I", "J", "K") else 0.0) for k in free])
    x0 = np.maximum(x0, lo)
    xs = np.array([1e-3 if k == "c2" else max(abs(v), 1e-3 * math.sqrt(K * J)) for k, v in zip(free, x0)])
    r = optimize.least_squares(res, x0, bounds=(lo, np.full(len(free), np.inf)), x_scale=xs, xtol=1e-12,
                               ftol=1e-12, max_nfev=200 * (len(free) + 1))
    p = params(r.x)
    Jm = r.jac
    try:
        cp = np.linalg.pinv(Jm.T @ Jm, rcond=1e-13)
    except np.linalg.LinAlgError:
        cp = np.full((len(free), len(free)), np.nan)
    # the chi2 of the minimum-distance fit: the linearization's misfit, scaled into the se where it is larger
    dof = max(len(th) - len(free), 1)
    cp = cp * max(1.0, 2.0 * float(r.cost) / dof)
    se = {k: float(math.sqrt(max(cp[i, i], 0.0))) for i, k in enumerate(free)}
    for k in p:
        se.setdefault(k, 0.0)
    for k in ("I", "J", "K", "Mgl", "b1", "b2", "D", "Fc", "c2"):
        if not math.isfinite(p[k]):
            raise bad
    # a viscous term the start puts on its bound 0 starts the refinement from a light damping (1 % of
    # sqrt(K J)) instead: the projected Levenberg-Marquardt steps of the refinement can stay on the bound, in a
    # local minimum (measured on the core's K400 plant, seed 8: b2 on 0, J refused with relative se 0.37;
    # started at 0.163: I, J, K, Mgl within 0.4 %)
    light = 0.01 * math.sqrt(p["K"] * p["J"])
    reset = [k for k in ("D", "b1", "b2") if k in free and p[k] <= 1e-3 * light]
    for k in reset:
        p[k] = light
    note = (f"motor angle only: linear start from the transfer function u -> q2 (instrumental variables at "
            f"{F.fc:.3g} Hz, {iters} iteration(s); the linearized joint, sin q1 ~ q1)"
            + (f"; {', '.join(reset)} on its bound 0 in it: started at {light:.3g}" if reset else ""))
    return p, se, cp, free, Jm, note


def filtered_states(F, lg, p):
    """[q1, q1', q2, q2'] (the plant's coordinates) from the filtered motor angle and torque: the motor
    equation gives the spring torque K (q1 - q2) (+ D (q1' - q2'), neglected here) = J q2'' + b2 q2' + Fc sg - u."""
    q2f = F.lp(lg.q2)
    d = [q2f] + [F.d(q2f, k) for k in (1, 2, 3)]
    v = _fit.held_u(np.nan_to_num(lg.u))
    uf = F.lp(v)
    sf = F.lp(np.tanh(np.nan_to_num(d[1]) / VC))
    w = p["J"] * d[2] + p["b2"] * d[1] + p["Fc"] * sf - uf
    w1 = p["J"] * d[3] + p["b2"] * d[2] + p["Fc"] * F.d(sf, 1) - F.d(uf, 1)
    q2 = d[0] - p["c2"]
    return np.column_stack([q2 + w / p["K"], d[1] + w1 / p["K"], q2, d[1]])

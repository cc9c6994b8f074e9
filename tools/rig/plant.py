"""An independent joint rig (not the C++ plant): eq. (1) with transmission damping, link and motor viscous
friction, motor Coulomb friction (tanh-regularized at vc), a first-order torque lag, measurement delay,
an encoder quantizer and noise; RK4 with substeps; moves (the 9th-order rest-to-rest profile) and sine
references; flexjoint.Controller (or any callable) in the loop. Written for issue 21 from eq. (1), not
from the core. Uses numba when it is installed (pip install numba), plain Python otherwise (slower)."""
import math

import numpy as np

try:
    import numba as nb
except ImportError:  # plain Python: the same arithmetic, slower
    class nb:  # noqa: N801
        @staticmethod
        def njit(*args, **kwargs):
            return args[0] if args and callable(args[0]) else (lambda f: f)

# plant parameter vector layout
# 0 I, 1 J, 2 K, 3 Mgl, 4 D (transmission damping), 5 b1 (link viscous), 6 b2 (motor viscous),
# 7 Fc (motor Coulomb), 8 vc (Coulomb regularization velocity), 9 T_lag


@nb.njit(cache=True)
def rhs(x, tau, p, d):
    I, J, K, Mgl, D, b1, b2, Fc, vc = p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7], p[8]
    spring = K * (x[0] - x[2]) + D * (x[1] - x[3])
    fr = b2 * x[3] + Fc * math.tanh(x[3] / vc)
    return np.array([x[1], -(Mgl * math.sin(x[0]) + spring + b1 * x[1]) / I, x[3], (tau + spring - fr - d) / J])


@nb.njit(cache=True)
def plant_step(x, tau, u, p, dt, nsub, d):
    """RK4 over dt with the lag state tau (tau' = (u - tau)/T) integrated exactly alongside (T=0: tau=u)."""
    T = p[9]
    h = dt / nsub
    for _ in range(nsub):
        if T > 0:
            # tau is linear: tau(t) = u + (tau0 - u) e^{-t/T}; evaluate at stage times
            t0 = tau
            tm = u + (t0 - u) * math.exp(-0.5 * h / T)
            t1 = u + (t0 - u) * math.exp(-h / T)
        else:
            t0 = tm = t1 = u
        k1 = rhs(x, t0, p, d)
        k2 = rhs(x + 0.5 * h * k1, tm, p, d)
        k3 = rhs(x + 0.5 * h * k2, tm, p, d)
        k4 = rhs(x + h * k3, t1, p, d)
        x = x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        tau = t1
    return x, tau


def poly9(s):
    """Rest-to-rest degree-9 profile and its derivatives w.r.t. s (0..4)."""
    c = np.array([0, 0, 0, 0, 0, 126, -420, 540, -315, 70], float)
    out = []
    for k in range(5):
        cc = np.polynomial.polynomial.polyder(c, k) if k else c
        out.append(np.polynomial.polynomial.polyval(s, cc))
    return out


class Moves:
    """Hold at q0 for dwell[0], then move to targets[i] in durations[i], hold dwell[i+1]..."""

    def __init__(self, q0, targets, durations, dwells):
        self.segs = []
        t = 0.0
        q = q0
        self.segs.append((t, t + dwells[0], q, q, None))
        t += dwells[0]
        for i, (qt, T) in enumerate(zip(targets, durations)):
            self.segs.append((t, t + T, q, qt, T))
            t += T
            q = qt
            dw = dwells[i + 1] if i + 1 < len(dwells) else 1e9
            self.segs.append((t, t + dw, q, q, None))
            t += dw

    def __call__(self, t):
        for (t0, t1, qa, qb, T) in self.segs:
            if t0 <= t < t1:
                if T is None:
                    return np.array([qa, 0, 0, 0, 0.0])
                s = (t - t0) / T
                d = poly9(s)
                D = qb - qa
                return np.array([qa + D * d[0], D * d[1] / T, D * d[2] / T ** 2, D * d[3] / T ** 3, D * d[4] / T ** 4])
        return np.array([self.segs[-1][3], 0, 0, 0, 0.0])

    def arrivals(self):
        return [(s[1], s[3]) for s in self.segs if s[4] is not None]

    def moving(self, t):
        m = np.zeros_like(t, dtype=bool)
        for (t0, t1, qa, qb, T) in self.segs:
            if T is not None:
                m |= (t >= t0) & (t < t1)
        return m


class Sines:
    def __init__(self, amps, freqs, phases):
        self.a, self.w, self.p = map(np.asarray, (amps, freqs, phases))

    def __call__(self, t):
        ph = self.w * t + self.p
        s, c = np.sin(ph), np.cos(ph)
        a, w = self.a, self.w
        return np.array([np.sum(a * s), np.sum(a * w * c), -np.sum(a * w ** 2 * s), -np.sum(a * w ** 3 * c),
                         np.sum(a * w ** 4 * s)])


def inverse_dynamics(p, yd):
    """u of eq. 1 (+ viscous friction) along y_d^(0..4)."""
    I, J, K, Mgl, D, b1, b2, Fc, vc = p[:9]
    y, y1, y2, y3, y4 = yd
    q2 = y + (I * y2 + Mgl * math.sin(y) + b1 * y1) / K
    q2d = y1 + (I * y3 + Mgl * math.cos(y) * y1 + b1 * y2) / K
    q2dd = y2 + (I * y4 + Mgl * (math.cos(y) * y2 - math.sin(y) * y1 ** 2) + b1 * y3) / K
    return J * q2dd + I * y2 + b1 * y1 + Mgl * math.sin(y) + b2 * q2d + Fc * math.tanh(q2d / vc)


def plant_vec(I, J, K, Mgl, D=0.0, b1=0.0, b2=0.0, Fc=0.0, vc=1e-3, lag=0.0):
    return np.array([I, J, K, Mgl, D, b1, b2, Fc, vc, lag], float)


def run(ctrl_step, p, ref, duration, dt=1e-3, x0=None, delay=0, counts=65536, noise=1e-4, seed=1, nsub=4,
        limit=20.0, dist=None, sensor="q1"):
    """ctrl_step(y, yd[5]) -> (u, flags). Returns dict of arrays."""
    n = int(round(duration / dt)) + 1
    rng = np.random.default_rng(seed)
    x = np.zeros(4) if x0 is None else np.array(x0, float)
    tau = 0.0
    delta = 2 * math.pi / counts if counts else 0.0
    buf = [None] * (delay + 1)
    T = np.arange(n) * dt
    X = np.zeros((n, 4))
    U = np.zeros(n)
    YD = np.zeros((n, 5))
    FL = np.zeros(n, dtype=np.int32)
    YM = np.zeros(n)
    for k in range(n):
        t = T[k]
        X[k] = x
        q = x[0] if sensor == "q1" else x[2]
        a = q + noise * rng.standard_normal()
        if delta:
            a = math.floor(a / delta + 0.5) * delta
        buf = [a] + buf[:-1]
        y = buf[-1] if buf[-1] is not None else a
        yd = ref(t)
        u, fl = ctrl_step(y, yd)
        U[k], YD[k], FL[k], YM[k] = u, yd, fl, y
        d = 0.0 if dist is None else dist(t)
        x, tau = plant_step(x, tau, u, p, dt, nsub, d)
        if not np.all(np.isfinite(x)) or np.max(np.abs(x)) > 1e3:
            X[k + 1:] = np.nan
            U[k + 1:] = np.nan
            break
    return dict(t=T, x=X, u=U, yd=YD, flags=FL, y=YM)


def fj_controller(cfg):
    import flexjoint
    c = flexjoint.Controller(cfg)

    def step(y, yd):
        u = c.step(y, float(yd[0]), float(yd[1]), float(yd[2]), float(yd[3]), float(yd[4]))
        return u, c.flags

    step.ctrl = c
    return step


def u_hf(t, u, t0, t1, wc=20.0):
    from scipy import signal
    dt = t[1] - t[0]
    sos = signal.butter(2, wc / (2 * math.pi), fs=1 / dt, output="sos")
    m = np.isfinite(u)
    uu = np.where(m, u, 0.0)
    hf = uu - signal.sosfiltfilt(sos, uu)
    w = (t >= t0) & (t <= t1)
    return float(np.sqrt(np.mean(hf[w] ** 2)))

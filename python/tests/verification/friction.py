"""Independent reference of the plant with motor Coulomb friction (plant.hpp): an event-driven
integration with SciPy (solve_ivp, RK45 at tight tolerances) that switches between slip (q2' != 0,
friction -Fc sgn(q2')) and stick (q2' = 0 while |net motor torque| <= Fc) at the exact events, sample
by sample with u held (zero-order hold). Written from the equations, not from the C++ code.

    I q1'' + Mgl sin q1 + K (q1 - q2) + D (q1' - q2') + b1 q1'             = 0
    J q2'' + K (q2 - q1) + D (q2' - q1') + b2 q2' + Fc sgn(q2')         = u
"""
from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp


def _net_motor(x, u, p):
    """Torque on the motor without friction: u + K (q1 - q2) + D (q1' - q2') - b2 q2'."""
    q1, w1, q2, w2 = x
    return u + p["K"] * (q1 - q2) + p["D"] * (w1 - w2) - p["b2"] * w2


def _link_acc(x, p):
    q1, w1, q2, w2 = x
    return (-p["Mgl"] * np.sin(q1) - p["K"] * (q1 - q2) - p["D"] * (w1 - w2) - p["b1"] * w1) / p["I"]


def simulate(p: dict, u: np.ndarray, x0, dt: float, rtol=1e-11, atol=1e-13) -> np.ndarray:
    """x(t_k) for k = 0..n (n + 1 rows). p: I, J, K, Mgl, b1, b2, D, Fc."""
    x = np.array(x0, dtype=float)
    # mode: +1 / -1 slipping in that direction, 0 stuck
    mode = int(np.sign(x[3]))
    out = [x.copy()]
    for k, uk in enumerate(u):
        t, t_end = k * dt, (k + 1) * dt
        while t < t_end - 1e-15:
            if mode == 0 and abs(_net_motor(x, uk, p)) > p["Fc"]:
                mode = int(np.sign(_net_motor(x, uk, p)))
            if mode == 0:
                def f(_t, y):
                    return [y[1], _link_acc(y, p), 0.0, 0.0]

                def breakaway(_t, y):
                    return abs(_net_motor(y, uk, p)) - p["Fc"]
                breakaway.terminal = True
                breakaway.direction = 1
                events = [breakaway]
            else:
                s = mode

                def f(_t, y, s=s):
                    return [y[1], _link_acc(y, p), y[3], (_net_motor(y, uk, p) - s * p["Fc"]) / p["J"]]

                def stop(_t, y):
                    return y[3]
                stop.terminal = True
                stop.direction = -s
                events = [stop]
            sol = solve_ivp(f, (t, t_end), x, method="RK45", rtol=rtol, atol=atol, events=events)
            x = sol.y[:, -1].copy()
            t = sol.t[-1]
            if sol.status == 1:  # an event
                if mode != 0:
                    x[3] = 0.0
                    net = _net_motor(x, uk, p)
                    mode = 0 if abs(net) <= p["Fc"] else int(np.sign(net))
                else:
                    mode = int(np.sign(_net_motor(x, uk, p)))
                # step off the event
        out.append(x.copy())
    return np.array(out)

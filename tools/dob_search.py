"""Search of the dob's gains for the first move after an idle start (issue 21.3 / 21.4, docs/design.md).

    python -m tools.dob_search proxy  --plant k400 [--wc .. --wo .. --zc .. --zo ..]
    python -m tools.dob_search grid   --plant k400          # the linear-analysis-feasible grid, proxy figures
    python -m tools.dob_search check  --plant k400 --wc .. --wo .. --zc .. --zo .. [--random-points 0] [--friction]

`proxy`: the dob's step (dob.hpp 1.-5., adaptation gated shut as after a short idle start: du = 0) in NumPy,
vectorized over the 16 corners and the nominal plant of +-30 %, against an RK4 plant with the 1 ms torque lag
and 2 samples of delay, no noise (the noise band comes from the linear analysis). It only ranks gains; every
figure reported is the check's (`check`: designer/check.py with the C library's controller).
"""
from __future__ import annotations

import argparse
import itertools
import json
import math
import sys
import time

import numpy as np

from flexjoint.designer import rules
from flexjoint.designer.check import rk4_sample
from flexjoint.report import dob_analysis as da

PLANTS = {  # (I, J, K, Mgl), torque limit
    "k400": ((0.8, 0.4, 400.0, 8.0), 20.0),
    "k4000": ((0.8, 0.4, 4000.0, 8.0), 20.0),
    "horiz": ((0.05, 0.02, 20.0, 0.0), 2.0),
    "k1000": ((1.2, 0.3, 1000.0, 5.0), 20.0),     # validation plants (not tuned on)
    "horiz50": ((0.05, 0.02, 50.0, 0.0), 2.0),
}
SIGMA = rules.noise_sigma(65536, 1e-4)


def theta_box(model, u=0.3):
    from flexjoint.config import theta_bounds_from_ranges
    lo, hi = zip(*theta_bounds_from_ranges(rules.box(*model, u)))
    return np.array(lo), np.array(hi)


def gains(model, wc, wo, zc, zo, u=0.3, dt=1e-3):
    tmin, tmax = theta_box(model, u)
    return da.gains(model, dt, wc, wo, zc, zo, theta_min=tmin, theta_max=tmax)


def linear(model, limit, d, u=0.3):
    """(worst max Re(s) over the 16 corners at 0 and 1 rad, nominal u noise band, worst corner u noise band)."""
    corners = list(da.corners(*model, u))
    margin, _ = da.robust_margin(d, model, corners, lag=1e-3, delay=2)
    truth = dict(zip(("I", "J", "K", "Mgl"), model))
    n_nom = da.u_noise_rms(d, model, truth, SIGMA, lag=1e-3, delay=2, nfreq=600)
    return margin, n_nom


def proxy(model, limit, d, u=0.3, idle=0.05, dwell=2.5, lag=1e-3, delay=2, dt=1e-3):
    """Worst (over the 16 corners and the nominal) first-move max |e|, residual, saturated samples."""
    I0, J0, K0, M0 = model
    pts = [dict(I=I0, J=J0, K=K0, Mgl=M0)] + list(da.corners(*model, u))
    P = {k: np.array([p[k] for p in pts]) for k in ("I", "J", "K", "Mgl")}
    N = len(pts)
    T = rules.fastest_move(I0, J0, K0, M0, 0.5 * limit)
    n = int(round((idle + T + dwell) / dt))
    t = np.arange(n) * dt
    yd = rules.poly9(0.0, 1.0, T, t - idle)
    h = 0.5 * dt
    yh = rules.poly9(0.0, 1.0, T, t - idle + h)   # the move at t + dt/2 (a polynomial: its Taylor shift)
    s, c = np.sin(yh[:, 0]), np.cos(yh[:, 0])
    q2d = yh[:, 1] + (I0 * yh[:, 3] + M0 * c * yh[:, 1]) / K0
    th = np.array(rules.theta_of(*model))
    uff = th[0] * yh[:, 2] + th[1] * (c * yh[:, 2] - s * yh[:, 1] ** 2) + th[2] * s + th[3] * yh[:, 4]
    xd = np.stack([yd[:, 0], yd[:, 1], yd[:, 0] + (I0 * yd[:, 2] + M0 * np.sin(yd[:, 0])) / K0,
                   yd[:, 1] + (I0 * yd[:, 3] + M0 * np.cos(yd[:, 0]) * yd[:, 1]) / K0], 1)
    phi, gu, gg, L, F, si = d["phi"], d["gu"], d["gg"], d["L"], d["F"], d["sensor"]
    iI, iJ, Kp, Mp = 1 / P["I"], 1 / P["J"], P["K"], P["Mgl"]
    w_fast = float(np.max(np.sqrt(Kp * (iI + iJ))))
    sub = max(1, int(math.ceil(w_fast * dt / 0.5)))
    hh = dt / sub
    a_half, a_full = math.exp(-0.5 * hh / lag), math.exp(-hh / lag)

    def rhs(x, tau):
        spring = Kp * (x[0] - x[2])
        return np.stack([x[1], -(Mp * np.sin(x[0]) + spring) * iI, x[3], (tau + spring) * iJ])

    x = np.zeros((4, N))
    tau = np.zeros(N)
    ring = np.zeros((delay + 1, N))
    xi = np.zeros((5, N))
    u_prev = np.zeros(N)
    E = np.empty((n, N))
    U = np.empty((n, N))
    for k in range(n):
        E[k] = x[0] - yd[k, 0]
        ring[k % (delay + 1)] = x[0]
        y = ring[(k - delay) % (delay + 1)] if k >= delay else ring[0]
        if k == 0:
            xi[:] = 0.0
            xi[0], xi[2] = y, y + M0 * np.sin(y) / K0
        else:
            qm = xi[0] + 0.5 * dt * xi[1]
            pred = phi @ xi + np.outer(gu, u_prev) + np.outer(gg, np.sin(qm) - qm)
            xi = pred + np.outer(L, y - pred[si])
        uu = uff[k] + xi[4] - F @ (xi[:4] - xd[k][:, None])
        uu = np.clip(uu, -limit, limit)
        u_prev = uu
        U[k] = uu
        x, tau = rk4_sample(rhs, x, tau, uu, hh, sub, (a_half, a_full))
    moving = (t >= idle) & (t < idle + T)
    i_res = int(math.ceil((idle + T + 0.5) / dt))
    if not np.all(np.isfinite(E)):
        return math.inf, math.inf, n
    emove = np.max(np.abs(E[moving]), axis=0)
    eres = np.max(np.abs(E[i_res:]), axis=0)
    sat = int(np.max(np.sum(np.abs(U) >= limit * (1 - 1e-9), axis=0)))
    return float(np.max(emove)), float(np.max(eres)), sat


def check(name, wc, wo, zc, zo, n_random=0, friction=False, **extra):
    import flexjoint
    from flexjoint.designer.check import run_check
    model, limit = PLANTS[name]
    I, J, K, Mgl = model
    d = flexjoint.design(I, J, K, Mgl, torque_limit=limit, check=False)
    data = d.config.data
    g = data["controller"]["dob"]
    g.update(bandwidth=wc, observer_bandwidth=wo, damping=zc, observer_damping=zo, **extra)
    frs = [dict(motor_viscous_friction=0.5, motor_coulomb_friction=0.05 * limit, link_viscous_friction=0.1)] \
        if friction else []
    if frs:
        g["friction_bounds"] = [-0.1 * 0.6, 2.0 * 0.6, -0.1 * 0.05 * limit, 2.0 * 0.05 * limit]
    cfg = flexjoint.Config(data)
    res = run_check(cfg.data, dict(I=I, J=J, K=K, Mgl=Mgl), uncertainty=0.3, frictions=frs, n_random=n_random)
    out = {}
    for fr in ([False, True] if frs else [False]):
        out["fr" if fr else "off"] = dict(
            max_e=res.worst("max_e_move", fr), residual=res.worst("residual", fr), u_hf=res.worst("u_hf", fr),
            saturated=max(r.saturated for r in res.runs if bool(r.friction) == fr),
            on_bound=res.worst("on_bound", fr, interior=True), lost=sum(r.lost for r in res.runs),
            faults=sum(1 for r in res.runs if r.faults),
            best=min(r.max_e_move for r in res.runs if bool(r.friction) == fr))
    return out


def main(argv=None):
    p = argparse.ArgumentParser()
    p.add_argument("what", choices=("proxy", "grid", "check"))
    p.add_argument("--plant", default="k400", choices=sorted(PLANTS))
    p.add_argument("--wc", type=float, default=0.0, help="w_c / w_rmin")
    p.add_argument("--wo", type=float, default=0.0, help="w_o / w_rmin")
    p.add_argument("--zc", type=float, default=0.2)
    p.add_argument("--zo", type=float, default=0.2)
    p.add_argument("--random-points", type=int, default=0)
    p.add_argument("--friction", action="store_true")
    a = p.parse_args(argv)
    model, limit = PLANTS[a.plant]
    _, wrmin, _ = rules.resonances(*model, 0.3)
    wc = (a.wc or 0.4) * wrmin
    wo = (a.wo or 1 / 3) * wrmin
    t0 = time.time()
    if a.what == "proxy":
        d = gains(model, wc, wo, a.zc, a.zo)
        m, nn = linear(model, limit, d)
        e, r, sat = proxy(model, limit, d)
        print(json.dumps(dict(plant=a.plant, wc=wc, wo=wo, margin=m, u_noise=nn, max_e=e, residual=r, sat=sat,
                              secs=time.time() - t0)))
    elif a.what == "check":
        out = check(a.plant, wc, wo, a.zc, a.zo, a.random_points, a.friction)
        print(json.dumps(dict(plant=a.plant, wc=wc, wo=wo, zc=a.zc, zo=a.zo, **out, secs=time.time() - t0)))
    else:
        rows = []
        for rc, ro, z in itertools.product((0.3, 0.4, 0.5, 0.6, 0.7, 0.8), (0.2, 1 / 3, 0.45, 0.6, 0.75, 0.9),
                                           (0.1, 0.2, 0.3)):
            d = gains(model, rc * wrmin, ro * wrmin, z, z)
            m, nn = linear(model, limit, d)
            row = dict(rc=rc, ro=ro, z=z, margin=m, u_noise=nn)
            if m < -0.5 and nn <= rules.UHF_TARGET * limit:
                row.update(check(a.plant, rc * wrmin, ro * wrmin, z, z, a.random_points, a.friction)["off"])
            rows.append(row)
            print(json.dumps(row), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Move scenarios on the rig: the fastest rest-to-rest duration for a torque budget, the plants of issue 21,
the move metrics (max |e| during moves, residual at rest, u HF, saturated samples) and the hardware
configuration for a nominal plant with +-unc ranges."""
import copy

import numpy as np

from flexjoint.config import load_toml

from .plant import Moves, inverse_dynamics, u_hf


def fastest_T(p, D, frac_limit, q0=0.0):
    """The shortest duration of a 0 -> D rest-to-rest move whose inverse-dynamics torque stays within frac_limit."""
    lo, hi = 0.05, 20
    for _ in range(60):
        T = 0.5 * (lo + hi)
        m = Moves(q0, [q0 + D], [T], [0.0, 1.0])
        ts = np.linspace(0, T, 400)
        umax = max(abs(inverse_dynamics(p, m(t))) for t in ts)
        if umax > frac_limit:
            lo = T
        else:
            hi = T
    return hi


PL = {"paper": dict(I=1, J=1, K=40, Mgl=5, lim=20), "k400": dict(I=0.8, J=0.4, K=400, Mgl=8, lim=20),
      "k4000": dict(I=0.8, J=0.4, K=4000, Mgl=8, lim=20), "horiz": dict(I=0.05, J=0.02, K=20, Mgl=0, lim=2)}

def metrics_moves(r, ref, lim, t_start=0.5):
    t=r["t"]; e=r["x"][:,0]-r["yd"][:,0]; u=r["u"]
    if not np.all(np.isfinite(e)): return dict(lost=True)
    mv=ref.moving(t)
    out=dict(lost=bool(np.max(np.abs(e))>0.5))
    out["max_e_move"]=float(np.max(np.abs(e[mv]))) if mv.any() else None
    res=[]; hf=[]
    arr=ref.arrivals()
    for i,(ta,q) in enumerate(arr):
        tn = arr[i+1][0]-0 if i+1<len(arr) else t[-1]
        # next move start = end of dwell
        segs=[s for s in ref.segs if s[4] is None and abs(s[0]-ta)<1e-9]
        tend=min(segs[0][1], t[-1]) if segs else t[-1]
        w=(t>=ta+0.5)&(t<=tend)
        if w.any(): res.append(float(np.max(np.abs(e[w]))))
        if tend-ta>2: hf.append(u_hf(t,u,ta+0.5,tend-0.3))
    out["residual"]=max(res) if res else None
    out["u_hf"]=max(hf) if hf else None
    out["sat_after"]=int(np.sum((r["flags"]&1)[t>=t_start]!=0))
    return out

def hw_cfg(plant, lim, unc=0.35, base="hardware"):
    c=load_toml(base)
    c=copy.deepcopy(c)
    c["plant"].update({k:plant[k] for k in ("I","J","K","Mgl")})
    c["controller"]["torque_limit"]=lim
    rng={k:[plant[k]*(1-unc), plant[k]*(1+unc)] for k in ("I","J","K","Mgl")}
    if plant["Mgl"]==0: rng["Mgl"]=[0.0, 0.1]
    c["controller"]["parameter_ranges"]=rng
    I,J,K,M=(plant[k] for k in ("I","J","K","Mgl"))
    c["controller"]["theta0"]=[I+J, M*J/K, M, I*J/K]
    return c


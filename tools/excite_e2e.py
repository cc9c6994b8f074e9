"""The measured figures of docs/identification.md, "Planning the experiment": flexjoint.excite plans a 60 s
experiment for a guess of the plant, verification/ident_logs.py's compiled rig (not the core) plays it on the
true plant with friction, noise 1e-4 rad and 65536 counts/rev, and flexjoint.identify fits the log (both
angles, the link angle only, the motor angle only).

    PYTHONPATH=python:python/tests python tools/excite_e2e.py paper|issue|horizontal [GUESS_SCALE [DURATION]]
"""
import sys, time, numpy as np
sys.path.insert(0, str(__import__("pathlib").Path(__file__).resolve().parents[1] / "python" / "tests"))
from verification import ident_logs as L
from flexjoint.identify import excite as E, identify

def rig_log(truth, exp, seed=1, noise=1e-4, counts=65536):
    return L.play(truth, exp.u, exp.t, exp.dt, seed=seed, noise=noise, counts=counts)

which = sys.argv[1]
truth = {"paper": L.PAPER, "issue": L.ISSUE, "horizontal": L.HORIZONTAL}[which]
lim = 2.0 if which == "horizontal" else 20.0
scale = float(sys.argv[2]) if len(sys.argv) > 2 else 1.0   # nominal = truth * scale (the guess is off)
dur = float(sys.argv[3]) if len(sys.argv) > 3 else 60.0
nom = {k: truth[k] * scale for k in ("I", "J", "K", "Mgl")}
fr = {k: truth[k] for k in ("D", "b1", "b2", "Fc")}
t0 = time.perf_counter()
exp = E.excite(nom["I"], nom["J"], nom["K"], nom["Mgl"], torque_limit=lim, duration=dur, friction=fr)
t1 = time.perf_counter()
print(exp.summary())
print(f"excite wall time {t1 - t0:.2f} s")
log, X = rig_log(truth, exp)
print("rig max|q1|, |q2|:", np.abs(X[:, 0]).max(), np.abs(X[:, 2]).max())
t2 = time.perf_counter()
try:
    r = identify(log)
    print(f"identify wall time {time.perf_counter() - t2:.2f} s, bandwidth {r.bandwidth:.3g} Hz, NRMSE {100*r.nrmse:.3g} %")
    for k in ("I", "J", "K", "Mgl", "D", "b1", "b2", "Fc"):
        if k in r.params:
            v = truth[k]
            err = (r.params[k] / v - 1) * 100 if v else r.params[k]
            print(f"  {k}: {r.params[k]:.5g} (true {v}) error {err:+.3g}{' %' if v else ' abs'}  se {r.se.get(k,0):.3g}")
except Exception as exc:
    print("identify failed:", exc)
t3 = time.perf_counter()
try:
    r = identify(log, angles="link")
    print(f"link only: identify {time.perf_counter() - t3:.2f} s, NRMSE {100*r.nrmse:.3g} %: " + ", ".join(
        f"{k} {(r.params[k] / truth[k] - 1) * 100 if truth[k] else r.params[k]:+.3g}" for k in ("I", "J", "K", "Mgl", "b1", "b2", "Fc") if k in r.params))
except Exception as exc:
    print("link only: identify refused:", exc)
t4 = time.perf_counter()
try:
    r = identify({k: log[k] for k in ("t", "u", "q2")}, angles="motor")
    print(f"motor only: identify {time.perf_counter() - t4:.2f} s ({r.method}), NRMSE (q2) {100*r.nrmse:.3g} %: " + ", ".join(
        f"{k} {(r.params[k] / truth[k] - 1) * 100 if truth[k] else r.params[k]:+.3g}" for k in ("I", "J", "K", "Mgl", "D", "b1", "b2", "Fc") if k in r.params)
        + "; not identifiable: " + ", ".join(r.not_identifiable))
except Exception as exc:
    print("motor only: identify refused:", exc)

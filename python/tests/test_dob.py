"""The dob controller's NumPy reference (verification.dob) and its linear analysis:
the fixture the C++ tests replay is what the reference computes, the linear closed loop the
robustness analysis uses is the sampled loop (against a time-domain run of the reference on the
independent rig), and the gain rule is robustly stable over the 16 corners of every plant of the
family (torque lag 1 ms, 2 samples of delay, gravity stiffness at 0 and 1 rad)."""
from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from verification import dob
from verification.estimator import EstimatorMirror
from verification.rig import Rig, RigParams

FIXTURE = Path(__file__).resolve().parents[2] / "cpp" / "tests" / "data" / "dob_reference.inc"

FAMILY = {  # issue 21's stiff joints: (I, J, K, Mgl), torque limit
    "k400": ((0.8, 0.4, 400.0, 8.0), 20.0),
    "k4000": ((0.8, 0.4, 4000.0, 8.0), 20.0),
    "horiz": ((0.05, 0.02, 20.0, 0.0), 2.0),
}


def _arrays(text: str) -> dict:
    out = {}
    for name, body in re.findall(r"inline const double (\w+)\[\] = \{([^}]*)\};", text):
        out[name] = np.array([float("nan") if v.strip() == "kNaN" else float(v) for v in body.split(",")])
    return out


def _settings(model, limit, unc=0.3, **kw):
    tmin, tmax = dob.theta_box(*model, unc)
    if model[3] == 0.0:
        tmax = tmax.copy()
        tmax[2] = 0.1
        tmax[1] = 0.1 * (1 + unc) * model[1] / ((1 - unc) * model[2])
    return dob.DobSettings(theta_min=tmin, theta_max=tmax, torque_limit=limit, **kw)


def test_committed_fixture_is_what_the_reference_computes():
    committed = _arrays(FIXTURE.read_text())
    for sc in dob.fixture_scenarios():
        name = sc[0]
        ys, us, ctrl, _ = dob.run_fixture_scenario(sc)
        y, u = committed[f"k_{name}_y"], committed[f"k_{name}_u"]
        assert len(y) == len(ys) == sc[6]
        np.testing.assert_array_equal(np.isnan(y), np.isnan(ys))
        ok = ~np.isnan(y)
        np.testing.assert_allclose(y[ok], np.asarray(ys)[ok], rtol=0, atol=1e-12,
                                   err_msg=f"{name}: regenerate with python -m verification.dob "
                                           f"--write-fixture {FIXTURE}")
        np.testing.assert_allclose(u, us, rtol=0, atol=1e-9)


def test_placed_poles_are_the_design():
    model, limit = FAMILY["k4000"]
    for sensor in ("link", "motor"):
        d = dob.design(model, _settings(model, limit, bandwidth=16.0, observer_bandwidth=45.0, damping=0.05,
                                        observer_damping=0.3, sensor=sensor), 1e-3)
        acl = d["phi"][:4, :4] - np.outer(d["gu"][:4], d["F"])
        c = np.zeros(5)
        c[d["sensor"]] = 1.0
        aobs = (np.eye(5) - np.outer(d["L"], c)) @ d["phi"]
        for got, want in ((np.linalg.eigvals(acl), d["sc"]), (np.linalg.eigvals(aobs), d["so"])):
            z = np.exp(np.asarray(want) * 1e-3)
            for zz in z:
                assert np.min(np.abs(got - zz)) < 1e-9


def test_linear_closed_loop_is_the_sampled_loop():
    """The analysis matrix predicts the reference's regulation run on the rig (Mgl = 0: the rig is
    linear; off-nominal plant, torque lag, 2 samples of delay, viscous friction; no noise, no limit,
    no adaptation) to the RK4's accuracy."""
    model = (0.05, 0.02, 20.0, 0.0)
    s = _settings(model, math.inf, adaptation=False)
    truth = dict(I=0.06, J=0.017, K=23.0, Mgl=0.0, b1=0.01, b2=0.02)
    rig = Rig(RigParams(**truth, lag=1e-3, delay=2, counts=0, noise=0.0, substeps=8), x0=(0.05, 0.0, 0.02, 0.0))
    ctrl = dob.DobMirror(model, s, 1e-3)
    acl, _, cu, _ = dob.closed_loop_matrix(ctrl.d, model, truth, 0.0, 1e-3, 2)
    n = 600
    us = []
    for _ in range(n):
        u = ctrl.step(rig.measure(), np.zeros(5))
        us.append(u)
        rig.step(u, 1e-3)
    # the linear state at sample 3 (after the delay line and the observer have started), then predict
    # (the state vector: plant [x, tau], delay line y_{k-1}, y_{k-2}, xi+_{k-1}, u_{k-1})
    rig2 = Rig(RigParams(**truth, lag=1e-3, delay=2, counts=0, noise=0.0, substeps=8), x0=(0.05, 0.0, 0.02, 0.0))
    ctrl2 = dob.DobMirror(model, s, 1e-3)
    hist = []
    for k in range(3):
        y = rig2.measure()
        hist.append(y)
        u = ctrl2.step(y, np.zeros(5))
        rig2.step(u, 1e-3)
    state = np.concatenate([rig2.x, [rig2.tau], [rig2.line[0], rig2.line[1]], ctrl2.xi, [ctrl2.u_prev]])
    pred = []
    for k in range(3, n):
        pred.append(cu @ state)
        state = acl @ state
    err = np.max(np.abs(np.array(pred) - np.array(us[3:])))
    assert err < 1e-7 * max(1.0, np.max(np.abs(us))), err


@pytest.mark.parametrize("name", sorted(FAMILY))
def test_gain_rule_is_robustly_stable_over_the_box(name):
    model, limit = FAMILY[name]
    d = dob.design(model, _settings(model, limit), 1e-3)
    worst, where = dob.robust_margin(d, model, 0.3, lag=1e-3, delay=2, angles=(0.0, 1.0))
    assert worst < -0.5, (name, worst, where)
    # and with viscous friction (it only damps)
    worst_f, _ = dob.robust_margin(d, model, 0.3, lag=1e-3, delay=2, friction=dict(b1=0.1, b2=0.5))
    assert worst_f < -0.5


@pytest.mark.parametrize("name", sorted(FAMILY))
def test_gain_rule_noise_band_of_u(name):
    """u HF RMS for 1e-4 rad of white noise plus the encoder's quantization (uniform, q^2/12) at the
    nominal plant: within 0.5 % of the torque limit (issue 21's target)."""
    model, limit = FAMILY[name]
    d = dob.design(model, _settings(model, limit), 1e-3)
    q = 2 * math.pi / 65536
    sigma = math.sqrt(1e-8 + q * q / 12)
    truth = dict(zip(("I", "J", "K", "Mgl"), model))
    assert dob.u_noise_rms(d, model, truth, sigma, lag=1e-3, delay=2) < 0.005 * limit


def test_estimator_mirror_identifies_friction_on_the_rig():
    """The estimator reference on an excited rig run with motor friction: theta within a few per cent."""
    p = RigParams(b2=0.4, b1=0.1, Fc=0.5, vc=0.01, counts=0, noise=0.0)
    rig = Rig(p)
    th = np.array([p.I + p.J, p.Mgl * p.J / p.K, p.Mgl, p.I * p.J / p.K])
    lo = np.concatenate([th / 1.3, [-0.1, -0.1]])
    hi = np.concatenate([th * 1.3, [2.0, 2.0]])
    cov = (0.5 * (hi - lo)) ** 2 / (0.05 ** 2 * 10.0)
    est = EstimatorMirror(6, 1e-3, forgetting_time=math.inf, covariance=cov, theta_min=lo, theta_max=hi,
                          theta0=np.concatenate([th, [0, 0]]), coulomb_velocity=0.01)
    u = 0.0
    for k in range(12000):
        t = k * 1e-3
        y = rig.measure()
        est.step(y, u, rig.x[3], 0.0)
        yd = 0.6 * math.sin(1.3 * t) + 0.3 * math.sin(3.1 * t + 0.4) + 0.1 * math.sin(7.0 * t)
        u = p.Mgl * math.sin(y) + 40.0 * (yd - rig.x[2]) - 8.0 * rig.x[3]
        rig.step(u, 1e-3)
    truth = np.concatenate([th, [p.b1 + p.b2, p.Fc]])
    assert np.all(np.abs(est.theta_ls[:4] / truth[:4] - 1) < 0.05), est.theta_ls
    assert np.all(np.abs(est.theta_ls[4:] - truth[4:]) < 0.03), est.theta_ls


# ---- the kind through the key table: flexjoint.simulate and flexjoint.Controller ---------------------

def _dob_config(K=4000.0, **dob):
    return {"simulation": {"duration": 6.0},
            "plant": {"I": 0.8, "J": 0.4, "K": K, "Mgl": 8.0, "measurement_noise_std": 1e-4,
                      "encoder_counts_per_rev": 65536},
            "controller": {"kind": "dob", "torque_limit": 20.0, "dob": dob,
                           "parameter_ranges": {"I": [0.56, 1.04], "J": [0.28, 0.52], "K": [0.7 * K, 1.3 * K],
                                                "Mgl": [5.6, 10.4]}},
            "reference": {"amplitudes": [0.5], "frequencies": [1.0], "phases": [0.0]}}


def test_simulate_runs_kind_dob_and_tracks_on_the_nominal_plant():
    import flexjoint
    r = flexjoint.simulate(_dob_config())
    assert np.all(np.asarray(r.status) == 0)
    e = np.abs(r.x[:, 0] - np.asarray(r.y_ref).reshape(len(r.t), -1)[:, 0])
    # nominal plant, y_d = 0.5 sin t: measured 8.6e-5 rad after 3 s (the noise floor is 1e-4)
    assert np.max(e[3000:]) < 1e-3
    assert np.all(np.isfinite(r.u)) and np.max(np.abs(r.u)) <= 20.0
    th = np.asarray(r.theta_hat)[-1]
    # the estimate of the nominal plant: theta = [I + J, Mgl J/K, Mgl, I J/K]
    np.testing.assert_allclose(th[[0, 2]], [1.2, 8.0], rtol=0.02)


def test_controller_kind_dob_steps_and_checks_the_reference_order():
    import flexjoint
    cfg = _dob_config()
    c = flexjoint.Controller(cfg)
    assert c.kind == "dob" and c.reference_order == 4
    u = [c.step(0.01 * k * 1e-3, 0.0, 0.0, 0.0, 0.0, 0.0) for k in range(50)]
    assert all(np.isfinite(u))
    with pytest.raises(flexjoint.FlexjointError, match="derivatives up to order 4"):
        c.step(0.0, 0.0)


@pytest.mark.parametrize("dob, words", [({"damping": 1.5}, "controller.dob.damping"),
                                        ({"sensor": "motor"}, "motor"),
                                        ({"sensor": "encoder"}, "controller.dob.sensor"),
                                        ({"friction_bounds": [0.1, 1.0, -0.05, 1.0]}, "friction_bounds")])
def test_bad_dob_keys_are_clear_errors(dob, words):
    import flexjoint
    with pytest.raises((flexjoint.FlexjointError, flexjoint.ConfigError), match=words):
        flexjoint.simulate(_dob_config(**dob))

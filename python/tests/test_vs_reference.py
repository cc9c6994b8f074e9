"""flexjoint.simulate (C++ sampled-data loop, dt = 1 ms) against the
independent continuous-time reference (python/tests/verification/reference.py: NumPy/SciPy,
solve_ivp at rtol 1e-10, written from the paper-notes equations).

Why the tolerances are what they are: the C++ loop is sampled. u is held
over each 1 ms period (zero-order hold: an average delay of dt/2), so the
sampled trajectories differ from the continuous ones by O(dt). The
tolerances are ~2-3x the differences measured at dt = 1 ms (quoted per test),
and each comparison is repeated at dt = 0.5 ms to show the difference halves:
it is the sampling, not a modelling error.
"""
import numpy as np
import pytest

import flexjoint
from verification import reference as ref

X0 = [0.5, 0.0, 0.0, 0.0]
K_OBS = [10.0, 50.0, 110.0, 80.0]
GAINS = [10.0, 9.0, 6.0, 4.0]
LAMBDA = [950.0, 60.0, 830.0, 0.3]
T_EVAL = np.arange(20001) * 1e-3


def run_at(config: dict, dt: float):
    """flexjoint run at sample period dt, returned on the 1 ms grid."""
    cfg = {**config, "simulation": {**config.get("simulation", {}), "dt": dt}}
    run = flexjoint.simulate(cfg)
    assert run.n_valid == len(run.t), run.stop_message
    stride = int(round(1e-3 / dt))
    return {k: run[k][::stride] for k in ("t", "x", "u", "z_hat", "z_hat_true_params", "theta_hat")}


def max_err(a, b, mask=slice(None)):
    return np.abs(np.asarray(a)[mask] - np.asarray(b)[mask]).max(axis=0)


def test_x_to_z_map(paper_plant):
    rng = np.random.default_rng(7)
    for params in (paper_plant, dict(I=0.7, J=1.9, K=33.0, Mgl=4.1)):
        x = rng.normal(size=(50, 4))
        z = flexjoint.x_to_z(x, **params)
        np.testing.assert_allclose(z, ref.x_to_z(x, params["I"], params["J"], params["K"]), rtol=1e-14, atol=1e-14)
        np.testing.assert_allclose(flexjoint.z_to_x(z, **params), x, rtol=1e-12, atol=1e-13)
        np.testing.assert_allclose(flexjoint.canonical_params(**params), ref.canonical_params(**params),
                                   rtol=1e-15)


def test_x_to_z_rejects_bad_input():
    with pytest.raises(flexjoint.FlexjointError, match="positive"):
        flexjoint.x_to_z(np.zeros((2, 4)), 1.0, -1.0, 40.0, 5.0)
    with pytest.raises(flexjoint.FlexjointError, match="4 columns"):
        flexjoint.x_to_z(np.zeros((2, 3)), 1.0, 1.0, 40.0, 5.0)


@pytest.fixture(scope="module")
def observer_ref(paper_plant):
    return ref.simulate_observer(T_EVAL, **paper_plant, x0=X0, k=K_OBS, u_func=np.sin)


def test_observer_open_loop_sin(observer_ref):
    # Measured at dt = 1 ms: |dz_hat| = [4.3e-4, 6.2e-4, 3.6e-2, 4.4e-2] with
    # max|z| = [0.8, 1.2, 44, 52]: about 1e-3 of each component's peak.
    cfg = {"controller": {"kind": "open-loop"}}
    peak = np.abs(observer_ref["z"]).max(axis=0)
    errs = []
    for dt in (1e-3, 5e-4):
        run = run_at(cfg, dt)
        errs.append(max_err(run["z_hat"], observer_ref["z_hat"]) / peak)
        np.testing.assert_allclose(run["x"][:, 0], observer_ref["x"][:, 0], atol=1e-3 * dt / 1e-3)
    assert np.all(errs[0] < 2e-3), errs[0]
    ratio = errs[0] / errs[1]
    assert np.all((ratio > 1.6) & (ratio < 2.5)), ratio
    # and the estimate converges to the true z (the observer works): z~ < 1 % of peak after 6 s
    run = run_at(cfg, 1e-3)
    z = flexjoint.x_to_z(run["x"], 1.0, 1.0, 40.0, 5.0)
    assert np.all(max_err(z, run["z_hat"], T_EVAL >= 6.0) < 0.01 * peak)


@pytest.fixture(scope="module")
def backstepping_ref(paper_plant):
    return ref.simulate_backstepping(T_EVAL, **paper_plant, x0=X0, c=GAINS)


def test_backstepping(backstepping_ref):
    # Measured at dt = 1 ms: |dq1| 1.75e-3 rad, |dq1'| 8.0e-3 rad/s, |du| (t >= 2 s) 1.4e-3 N m.
    cfg = {"controller": {"kind": "backstepping", "surface_gains": GAINS}}
    late = T_EVAL >= 2.0
    e = {}
    for dt in (1e-3, 5e-4):
        run = run_at(cfg, dt)
        e[dt] = (max_err(run["x"], backstepping_ref["x"]), max_err(run["u"], backstepping_ref["u"], late))
    x_err, u_err = e[1e-3]
    assert x_err[0] < 4e-3 and x_err[1] < 2e-2 and x_err[2] < 5e-3, x_err
    assert u_err < 5e-3, u_err
    assert 1.6 < e[1e-3][0][0] / e[5e-4][0][0] < 2.5


@pytest.fixture(scope="module")
def dsc_ref(paper_plant):
    return ref.simulate_dsc(T_EVAL, **paper_plant, x0=X0, c=GAINS, tau=0.02)


def test_dsc_tau_0_02(dsc_ref):
    # Measured at dt = 1 ms: |dq1| 5.8e-4 rad, |dq1'| 1.3e-2 rad/s, |dq2| 6.1e-3, |du| (t >= 2 s) 1.3e-3 N m.
    cfg = {"controller": {"kind": "dsc", "surface_gains": GAINS, "filter_time_constants": [0.02] * 3}}
    late = T_EVAL >= 2.0
    e = {}
    for dt in (1e-3, 5e-4):
        run = run_at(cfg, dt)
        e[dt] = (max_err(run["x"], dsc_ref["x"]), max_err(run["u"], dsc_ref["u"], late))
    x_err, u_err = e[1e-3]
    assert x_err[0] < 2e-3 and x_err[1] < 3e-2 and x_err[2] < 1.5e-2, x_err
    assert u_err < 5e-3, u_err
    assert 1.6 < e[1e-3][0][0] / e[5e-4][0][0] < 2.5


@pytest.fixture(scope="module")
def adsc_ref(paper_plant):
    return ref.simulate_adsc(T_EVAL, **paper_plant, x0=X0, k=K_OBS, l=GAINS, tau=[0.005] * 3, Lambda=LAMBDA,
                             eta=0.0, theta0=[0.0] * 4, Delta=0.0, rtol=1e-9, atol=1e-11)


@pytest.mark.slow
def test_adsc_tau_0_005(adsc_ref):
    # Measured at dt = 1 ms: |dq1| 2.3e-3 rad, |dtheta_hat| [2.6e-3, 1.6e-4, 1.1e-3, 1.8e-4]
    # (theta_hat(20 s) = [2.49, 0.112, 5.39, 0.116]), |du| (t >= 2 s) 1.5e-3 N m.
    cfg = {"controller": {"kind": "adsc", "observer_gains": K_OBS, "surface_gains": GAINS,
                          "adaptation_gains": LAMBDA, "filter_time_constants": [0.005] * 3,
                          "leakage": 0.0, "theta0": [0.0] * 4}}
    late = T_EVAL >= 2.0
    e = {}
    for dt in (1e-3, 5e-4):
        run = run_at(cfg, dt)
        e[dt] = dict(x=max_err(run["x"], adsc_ref["x"]), u=max_err(run["u"], adsc_ref["u"], late),
                     theta=max_err(run["theta_hat"], adsc_ref["theta_hat"]),
                     z=max_err(run["z_hat_true_params"], adsc_ref["z_hat_true_params"], late))
    m = e[1e-3]
    assert m["x"][0] < 5e-3, m["x"]
    assert m["u"] < 5e-3, m["u"]
    assert np.all(m["theta"] < [1e-2, 1e-3, 5e-3, 1e-3]), m["theta"]
    peak_z = np.abs(adsc_ref["z"]).max(axis=0)
    assert np.all(m["z"] < 2e-3 * peak_z), m["z"] / peak_z
    assert 1.5 < e[1e-3]["x"][0] / e[5e-4]["x"][0] < 2.6, (e[1e-3]["x"][0], e[5e-4]["x"][0])

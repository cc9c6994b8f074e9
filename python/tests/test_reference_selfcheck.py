"""Self-consistency checks of the independent Python reference model
(python/tests/verification/reference.py).  Run:  pytest -s python/tests/test_reference_selfcheck.py
"""
import time

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from verification import reference as R

I, J, K, MGL = 1.0, 1.0, 40.0, 5.0
PLANT = (I, J, K, MGL)
X0 = np.array([0.5, 0.0, 0.0, 0.0])
KF = np.array([10.0, 50.0, 110.0, 80.0])
L = np.array([10.0, 9.0, 6.0, 4.0])
C = np.array([10.0, 9.0, 6.0, 4.0])
LAMBDA = np.array([950.0, 60.0, 830.0, 0.3])
RNG = np.random.default_rng(12345)


# ---------------------------------------------------------------- plant / coordinates
def test_canonical_values():
    a1, a2, a3, b0 = R.canonical_params(*PLANT)
    assert np.allclose([a1, a2, a3, b0], [80.0, 5.0, 200.0, 40.0])
    assert np.allclose(R.theta_true(*PLANT), [2.0, 0.125, 5.0, 0.025])
    # non-symmetric inertias: theta = [I+J, J Mgl/K, Mgl, IJ/K]
    assert np.allclose(R.theta_true(0.7, 2.3, 31.0, 4.1), [3.0, 2.3 * 4.1 / 31.0, 4.1, 0.7 * 2.3 / 31.0])


def test_round_trip():
    for P in [PLANT, (0.7, 2.3, 31.0, 4.1)]:
        x = RNG.normal(size=(50, 4))
        assert np.allclose(R.z_to_x(R.x_to_z(x, *P), *P), x, atol=1e-13)
        assert np.allclose(R.x_to_z(R.z_to_x(x, *P), *P), x, atol=1e-12)
        assert np.allclose(R.x_to_z(x[3], *P), R.x_to_z(x, *P)[3])


@pytest.mark.parametrize("P", [PLANT, (0.7, 2.3, 31.0, 4.1)])
def test_canonical_ode_identity(P):
    """z' = T x' must equal A z + a1 F1 + a2 F2 + a3 F3 + b0 e4 (u - d) for any x, u, d."""
    a = R.canonical_params(*P)
    T = R.x_to_z_matrix(*P)
    for _ in range(30):
        x = RNG.normal(size=4) * 2
        u, d = RNG.normal(size=2) * 3
        zdot = T @ R.plant_rhs(0.0, x, u, d, *P)
        assert np.allclose(zdot, R.canonical_rhs(0.0, T @ x, u, d, *a), rtol=1e-12, atol=1e-11)
    # z3 = y'' + a1 y + a2 sin y
    x = RNG.normal(size=4)
    ydd = R.plant_rhs(0.0, x, 0.0, 0.0, *P)[1]
    assert np.isclose((T @ x)[2], ydd + a[0] * x[0] + a[1] * np.sin(x[0]))


def test_canonical_ode_integrated():
    """Integrate plant and canonical ODE independently with the same u, d; compare z(t)."""
    a = R.canonical_params(*PLANT)
    u = lambda t: np.sin(t) + 0.5 * np.cos(3 * t)
    d = lambda t: 0.3 * np.cos(2 * t)
    t = np.linspace(0, 5, 201)
    sx = solve_ivp(lambda t, x: R.plant_rhs(t, x, u(t), d(t), *PLANT), (0, 5), X0, t_eval=t,
                   method="DOP853", rtol=1e-11, atol=1e-12)
    sz = solve_ivp(lambda t, z: R.canonical_rhs(t, z, u(t), d(t), *a), (0, 5), R.x_to_z(X0, *PLANT),
                   t_eval=t, method="DOP853", rtol=1e-11, atol=1e-12)
    assert np.abs(R.x_to_z(sx.y.T, *PLANT) - sz.y.T).max() < 1e-7


def test_desired_derivatives():
    amps, freqs, phs = (1.0, 0.3), (1.0, 2.5), (0.0, 0.4)
    t = np.linspace(0, 7, 301)
    D = R.desired(t, amps, freqs, phs)
    assert D.shape == (5, t.size)
    h = 1e-5
    Dp, Dm = R.desired(t + h, amps, freqs, phs), R.desired(t - h, amps, freqs, phs)
    assert np.abs((Dp[:4] - Dm[:4]) / (2 * h) - D[1:]).max() < 1e-7
    assert np.allclose(R.desired(t)[0], np.sin(t))
    assert np.allclose(R.desired(2.0, amps, freqs, phs), R.desired(np.array([2.0]), amps, freqs, phs)[:, 0],
                       rtol=1e-15, atol=1e-15)  # scalar fast path == vector path
    assert np.all(R.desired(t, (), (), ()) == 0)


# ---------------------------------------------------------------- K-filter observer
def test_A0_hurwitz():
    assert np.linalg.eigvals(R.A0_matrix(KF)).real.max() < 0


def test_observer_error_expm():
    t = np.linspace(0, 10, 101)
    r = R.simulate_observer(t, *PLANT, X0, KF, u_func=np.sin)
    zt = r["z"] - r["z_hat"]
    A0 = R.A0_matrix(KF)
    pred = np.array([expm(A0 * ti) @ zt[0] for ti in t])
    assert np.allclose(zt[0], R.x_to_z(X0, *PLANT))  # filters start at zero
    assert np.abs(zt - pred).max() < 1e-7
    assert np.allclose(r["u"], np.sin(t))
    print(f"\n[observer] |z~(4 s)| = {np.abs(zt[40]).max():.3g}, max|z~| t>=4: {np.abs(zt[40:]).max(axis=0)}")


def test_observer_error_constant_disturbance():
    """z~' = A0 z~ - b0 e4 d, d = const -> z~(t) = e^{A0 t} z~0 + A0^{-1}(e^{A0 t} - I)(-b0 e4 d)."""
    d0 = 0.7
    t = np.linspace(0, 6, 61)
    r = R.simulate_observer(t, *PLANT, X0, KF, u_func=lambda t: np.cos(2 * t), disturbance=lambda t: d0)
    zt = r["z"] - r["z_hat"]
    A0 = R.A0_matrix(KF)
    b0 = R.canonical_params(*PLANT)[3]
    g = -b0 * d0 * np.array([0, 0, 0, 1.0])
    pred = np.array([expm(A0 * ti) @ zt[0] + np.linalg.solve(A0, (expm(A0 * ti) - np.eye(4)) @ g) for ti in t])
    assert np.abs(zt - pred).max() < 1e-7


# ---------------------------------------------------------------- backstepping / DSC
def test_backstepping_error_expm():
    t = np.linspace(0, 5, 101)
    r = R.simulate_backstepping(t, *PLANT, X0, C)
    M = R.backstepping_error_matrix(C)
    pred = np.array([expm(M * ti) @ r["e"][0] for ti in t])
    assert np.abs(r["e"] - pred).max() < 1e-6
    # e1 is the tracking error
    assert np.allclose(r["e"][:, 0], r["x"][:, 0] - np.sin(t))


def test_backstepping_multisine_disturbed():
    """Multi-sine yd and constant d: e' = M e - b0 e4 d."""
    amps, freqs, phs = (0.8, 0.3), (1.3, 3.0), (0.2, -1.0)
    d0 = -0.4
    t = np.linspace(0, 3, 61)
    r = R.simulate_backstepping(t, *PLANT, [0.1, -0.3, 0.2, 0.5], C, amps, freqs, phs,
                                disturbance=lambda t: d0)
    M = R.backstepping_error_matrix(C)
    g = -R.canonical_params(*PLANT)[3] * d0 * np.array([0, 0, 0, 1.0])
    pred = np.array([expm(M * ti) @ r["e"][0] + np.linalg.solve(M, (expm(M * ti) - np.eye(4)) @ g) for ti in t])
    assert np.abs(r["e"] - pred).max() < 1e-6


def test_backstepping_alpha_dot_finite_difference():
    """alpha_i' (hand derived) vs central differences of alpha_i along a trajectory."""
    P = (0.7, 2.3, 31.0, 4.1)
    amps, freqs, phs = (0.8, 0.3), (1.3, 3.0), (0.2, -1.0)
    p = R.make_backstepping_params(*P, C, amps, freqs, phs)
    T = R.x_to_z_matrix(*P)
    sol = solve_ivp(lambda t, x: R.backstepping_rhs(t, x, p), (0, 2), [0.3, 0.1, -0.2, 0.4],
                    method="DOP853", rtol=1e-12, atol=1e-13, dense_output=True)
    h = 1e-4
    for ti in [0.05, 0.3, 1.1, 1.9]:
        a_p = R.backstepping_control(ti + h, T @ sol.sol(ti + h), p)[1]["alpha"]
        a_m = R.backstepping_control(ti - h, T @ sol.sol(ti - h), p)[1]["alpha"]
        ad = R.backstepping_control(ti, T @ sol.sol(ti), p)[1]["alpha_dot"]
        assert np.allclose((a_p - a_m) / (2 * h), ad, rtol=1e-5, atol=1e-4)


def test_dsc_initial_rest():
    p = R.make_dsc_params(*PLANT, C, 0.2)
    X = R.dsc_initial_state(0.0, X0, p)
    assert np.allclose(R.dsc_rhs(0.0, X, p)[4:], 0.0, atol=1e-12)


def test_dsc_approaches_backstepping():
    """After the start-up transient the DSC trajectory approaches backstepping as O(tau).
    (During the first ~1 s they differ by ~0.39 rad in q1 for ANY small tau: the at-rest
    filter start, z_(i+1)d'(0) = 0 instead of alpha_i'(0), is a tau-independent kick.)"""
    t = np.linspace(0, 6, 601)
    bs = R.simulate_backstepping(t, *PLANT, X0, C)
    late, early = t >= 4, t < 1
    errs, errs_early = [], []
    for tau in (0.004, 0.002):
        ds = R.simulate_dsc(t, *PLANT, X0, C, tau, method="Radau", rtol=1e-9, atol=1e-11)
        dq = np.abs(ds["x"][:, 0] - bs["x"][:, 0])
        errs.append(dq[late].max())
        errs_early.append(dq[early].max())
    print(f"\n[dsc vs backstepping] max|q1 diff| t>=4: tau=0.004 {errs[0]:.3g}, tau=0.002 {errs[1]:.3g};"
          f" t<1: {errs_early[0]:.3g}, {errs_early[1]:.3g}")
    assert errs[1] < 3e-3
    assert 1.7 < errs[0] / errs[1] < 2.3  # O(tau) convergence
    # DSC alone: late tracking error O(tau)
    assert np.abs(ds["x"][late, 0] - np.sin(t[late])).max() < 3e-3


# ---------------------------------------------------------------- ADSC
def test_adsc_initial_rest_and_s1_identity():
    """Filters at rest at t0, and s1' = b0 (v2 + theta^T psi) - l1 s1 + z~2 along a run."""
    t = np.linspace(0, 1, 11)
    r = R.simulate_adsc(t, *PLANT, X0, KF, L, (0.005,) * 3, LAMBDA, eta=0.01,
                        theta0=[1.0, 0.1, 3.0, 0.05], method="Radau", rtol=1e-10, atol=1e-12,
                        blowup=1e3)
    assert not r["diverged"]
    p = R.make_adsc_params(*PLANT, KF, L, (0.005,) * 3, LAMBDA, eta=0.01)
    assert np.allclose(R.adsc_rhs(0.0, r["state"][0], p)[28:], 0.0, atol=1e-10)
    th = R.theta_true(*PLANT)
    b0 = R.canonical_params(*PLANT)[3]
    zt = r["z"] - r["z_hat_true_params"]
    for i in range(len(t)):
        X = r["state"][i]
        u, aux = R.adsc_control(t[i], X, p)
        assert np.isclose(u, r["u"][i])
        s1dot = X[1] - np.cos(t[i])  # y' - yd'
        v2 = X[21]
        rhs = b0 * (v2 + th @ aux["psi"]) - L[0] * aux["s"][0] + zt[i, 1]
        assert np.isclose(s1dot, rhs, rtol=1e-9, atol=1e-9)


def test_adsc_frozen_true_theta():
    """Lambda = 0, theta_hat = theta_true, small tau: s1 decays (to an O(tau) residual)."""
    t = np.linspace(0, 8, 801)
    res = {}
    for tau in (0.004, 0.002):
        r = R.simulate_adsc(t, *PLANT, X0, KF, L, (tau,) * 3, np.zeros(4), eta=0.0,
                            theta0=R.theta_true(*PLANT), method="Radau", rtol=1e-8, atol=1e-10)
        assert np.allclose(r["theta_hat"], R.theta_true(*PLANT))
        s1 = r["s"][:, 0]
        res[tau] = np.abs(s1[t >= 7]).max()
        assert np.allclose(r["z_hat"], r["z_hat_true_params"])
    print(f"\n[adsc frozen] max|s1| t>=7: tau=0.004 {res[0.004]:.3g}, tau=0.002 {res[0.002]:.3g}")
    assert res[0.002] < 0.01 * 0.5  # initial s1 = 0.5
    assert 1.7 < res[0.004] / res[0.002] < 2.3  # residual O(tau)


# ---------------------------------------------------------------- linearisation
@pytest.mark.parametrize("tau", [0.2, 0.005])
def test_linearization(tau):
    for kind, kw, n in [("dsc", dict(c=C, tau=tau), 7), ("adsc", dict(k=KF, l=L, tau=(tau,) * 3), 27)]:
        f, Xe = R.closed_loop_rhs_at_origin(kind, *PLANT, **kw)
        assert Xe.shape == (n,)
        assert np.abs(f(Xe)).max() == 0.0  # origin is an equilibrium
        Jf = R.linearize_closed_loop(kind, *PLANT, **kw, which="fd")
        Ja = R.linearize_closed_loop(kind, *PLANT, **kw, which="analytic")
        assert np.abs(Jf - Ja).max() <= 1e-10 * max(1.0, np.abs(Ja).max())
        eig_fd = np.sort(np.linalg.eigvals(Jf).real)
        eig_an = np.sort(np.linalg.eigvals(Ja).real)
        assert abs(eig_fd[-1] - eig_an[-1]) < 1e-4
    # ADSC with true theta: the observer-error modes eig(A0) are closed-loop modes
    Ja = R.linearize_closed_loop("adsc", *PLANT, k=KF, l=L, tau=tau, which="analytic")
    ev = np.linalg.eigvals(Ja)
    for e in np.linalg.eigvals(R.A0_matrix(KF)):
        assert np.min(np.abs(ev - e)) < 1e-6
    mr_dsc = R.max_real_eigenvalue("dsc", *PLANT, c=C, tau=tau)
    mr_adsc = R.max_real_eigenvalue("adsc", *PLANT, k=KF, l=L, tau=tau)
    print(f"\n[linearization tau={tau}] max Re eig: dsc {mr_dsc:.4g}, adsc {mr_adsc:.4g}")
    if tau == 0.2:
        assert mr_dsc > 0 and mr_adsc > 0  # printed paper tau: origin locally unstable
    else:
        assert mr_dsc < 0 and mr_adsc < 0


# ---------------------------------------------------------------- paper run (prints numbers)
def _paper_adsc(tau, t_final=20.0):
    t = np.linspace(0.0, t_final, 4001)
    w0 = time.perf_counter()
    r = R.simulate_adsc(t, *PLANT, X0, KF, L, (tau,) * 3, LAMBDA, eta=0.0, theta0=np.zeros(4),
                        Delta=0.0, blowup=1e3, method="Radau", rtol=1e-8, atol=1e-10)
    return r, time.perf_counter() - w0


def test_paper_adsc_numbers():
    r, wall = _paper_adsc(0.005)
    assert r["status"] == 0 and not r["diverged"] and r["t"][-1] == 20.0
    late = r["t"] >= 10.0
    err = np.abs(r["x"][late, 0] - r["y_ref"][late]).max()
    print(f"\n[ADSC paper gains, tau=0.005] wall {wall:.2f} s, max|q1-yd| (t>=10) = {err:.4g}, "
          f"max|u| = {np.abs(r['u']).max():.5g} (grid dt=0.005), max|u| t>=10 = {np.abs(r['u'][late]).max():.4g}, "
          f"theta_hat(20) = {np.array2string(r['theta_hat'][-1], precision=5)}, "
          f"theta_true = {R.theta_true(*PLANT)}")
    assert np.all(np.isfinite(r["x"]))
    assert err < 0.01

    r2, wall2 = _paper_adsc(0.2)
    print(f"[ADSC paper gains, tau=0.2] wall {wall2:.2f} s, diverged={r2['diverged']}, "
          f"|x|>1e3 at t = {r2['t_blowup']}")
    assert r2["diverged"] and r2["t_blowup"] < 2.0


def test_float_rhs_equal_the_array_equations():
    """dsc_rhs / adsc_rhs (plain floats, what solve_ivp integrates) are dsc_control + plant_rhs and
    adsc_control + kfilter_rhs + plant_rhs (the equations as written) to rounding, at random states,
    gains, references, a disturbance and a full Lambda."""
    rng = np.random.default_rng(7)
    dist = lambda t: 0.3 * np.sin(2.0 * t)  # noqa: E731
    for trial in range(20):
        plant = dict(I=rng.uniform(0.5, 2), J=rng.uniform(0.5, 2), K=rng.uniform(20, 60), Mgl=rng.uniform(2, 8))
        ref = dict(amplitudes=tuple(rng.uniform(0.2, 1, 2)), frequencies=tuple(rng.uniform(0.5, 3, 2)),
                   phases=tuple(rng.uniform(0, 1, 2)), disturbance=dist if trial % 2 else None)
        t = rng.uniform(0, 20)
        p = R.make_dsc_params(**plant, c=rng.uniform(1, 10, 4), tau=rng.uniform(0.005, 0.2), **ref)
        X = rng.normal(size=7)
        np.testing.assert_allclose(R.dsc_rhs(t, X, p), R.dsc_rhs_arrays(t, X, p), rtol=1e-12, atol=1e-12)
        lam = np.diag(rng.uniform(0.1, 1000, 4)) + (trial % 3 == 0) * rng.uniform(0, 1, (4, 4))
        p = R.make_adsc_params(**plant, k=rng.uniform(1, 100, 4), l=rng.uniform(1, 10, 4),
                               tau=rng.uniform(0.005, 0.2, 3), Lambda=lam, eta=rng.uniform(0, 0.1),
                               Delta=rng.uniform(-0.1, 0.1), **ref)
        X = rng.normal(size=31)
        np.testing.assert_allclose(R.adsc_rhs(t, X, p), R.adsc_rhs_arrays(t, X, p), rtol=1e-12, atol=1e-12)

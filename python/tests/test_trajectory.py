"""The trajectory generator's NumPy reference (verification.trajectory) and the
fixture the C++ tests compare against (cpp/tests/data/trajectory_reference.inc).

How the C++ generator is compared with this reference: GoogleTest (cpp/tests/test_trajectory.cpp)
reads the reference's numbers from the committed fixture (durations, peak torques, y_d^(0..4)
at times around every break, a scipy quintic spline). Chosen over a ctest program whose output
a pytest reads because it needs no C API yet (phase 2 adds fj_traj_*) and no build directory
at pytest time, and the comparison runs in every ctest; this test keeps the fixture honest: it
fails when the committed file is not what the reference computes now.
"""
import math
import re
from pathlib import Path

import numpy as np
import pytest

from verification import trajectory as tr

FIXTURE = Path(__file__).resolve().parents[2] / "cpp" / "tests" / "data" / "trajectory_reference.inc"
NUMBER = re.compile(r"-?\d+\.\d*(?:e[-+]?\d+)?|-?\d+e[-+]?\d+")


def test_committed_fixture_is_what_the_reference_computes():
    committed = FIXTURE.read_text(encoding="utf-8")
    fresh = tr.fixture_text()
    # Same text around the numbers, and the same numbers to 1e-12 (another NumPy / SciPy
    # may round the last bits differently).
    assert NUMBER.sub("#", committed) == NUMBER.sub("#", fresh), \
        "regenerate: PYTHONPATH=python/tests python -m verification.trajectory --write-fixture " + str(FIXTURE)
    a = np.array([float(x) for x in NUMBER.findall(committed)])
    b = np.array([float(x) for x in NUMBER.findall(fresh)])
    assert a.shape == b.shape
    np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-300)


def test_profile_is_rest_to_rest_with_the_documented_peaks():
    p0, p1 = tr.profile_derivatives(0.0), tr.profile_derivatives(1.0)
    assert p0[0] == 0.0 and p1[0] == pytest.approx(1.0, abs=1e-14)
    np.testing.assert_allclose(p0[1:], 0.0, atol=1e-12)
    np.testing.assert_allclose(p1[1:], 0.0, atol=1e-10)
    peaks = tr.profile_peaks()
    np.testing.assert_allclose(peaks, [1.0, 315 / 128, 9.3719762184941029, 78.75, 622.53273550542417], rtol=1e-12)
    s = np.linspace(0, 1, 100001)
    dense = np.abs(tr.profile_derivatives(s)).max(axis=1)
    assert np.all(dense <= peaks * (1 + 1e-12)) and np.all(dense >= peaks * (1 - 1e-8))


def test_reference_moves_are_continuous_and_meet_their_limits():
    for case in tr.fixture_cases():
        tr.plan(case)
        if case.error_move >= 0:
            continue
        t = tr.sample_times(case)
        y = tr.evaluate_moves(case, t)
        assert np.all(np.isfinite(y))
        # each break: the values just before and after agree (C4 to first order in 1e-7 s)
        ends = np.cumsum([case.initial_hold] + [v for (_, dw, _), T in zip(case.moves, case.durations)
                                                 for v in (T, dw)])
        for b in ends[ends > 1e-7]:
            lo, hi = tr.evaluate_moves(case, [b - 1e-9]), tr.evaluate_moves(case, [b + 1e-9])
            scale = np.abs(y).max(axis=1) + 1e-300
            assert np.all(np.abs(hi - lo)[:, 0] <= 1e-5 * scale), (case.name, b)
        dense = tr.evaluate_moves(case, np.linspace(0, t.max(), 200001))
        for m, lim in ((1, case.max_velocity), (2, case.max_acceleration), (3, case.max_jerk)):
            assert np.abs(dense[m]).max() <= lim * (1 + 1e-9), (case.name, m)
        limit = case.torque_fraction * case.torque_limit
        if case.feasibility == "stretch":
            u = tr.flatness_torque(dense, case.plant)
            assert np.abs(u).max() <= limit * (1 + 1e-9)
            assert np.abs(u).max() >= limit * (1 - 1e-6)


def test_flatness_torque_is_the_theta_form():
    # u = theta1 y'' + theta2 (sin y)'' + theta3 sin y + theta4 y'''' (the C++ form) equals the q2 form.
    p = tr.STIFF
    th = [p["I"] + p["J"], p["Mgl"] * p["J"] / p["K"], p["Mgl"], p["I"] * p["J"] / p["K"]]
    rng = np.random.default_rng(3)
    y = rng.normal(size=(5, 50))
    u = tr.flatness_torque(y, p)
    theta = th[0] * y[2] + th[1] * (np.cos(y[0]) * y[2] - np.sin(y[0]) * y[1] ** 2) + th[2] * np.sin(y[0]) + th[3] * y[4]
    np.testing.assert_allclose(u, theta, rtol=1e-12, atol=1e-12)


def test_spline_conversion_evaluates_like_scipy():
    breaks, local, sigma, tq, vals = tr.samples_case()
    for i in range(local.shape[0]):
        T = breaks[i + 1] - breaks[i]
        x = np.linspace(breaks[i], breaks[i + 1], 7)
        sig = 2 * (x - breaks[i]) / T - 1
        for m in range(5):
            ps = np.polynomial.Polynomial(sigma[i]).deriv(m)
            want = np.polynomial.Polynomial(local[i]).deriv(m)(x - breaks[i])
            np.testing.assert_allclose(ps(sig) * (2 / T) ** m, want, rtol=1e-9, atol=1e-9 * (1 + np.abs(want).max()))
    assert np.all(np.isfinite(vals)) and tq.size == vals.shape[1]


def test_profile_comparison_supports_the_documented_choice():
    rows = {r["shape"]: r for r in tr.compare_profiles()}
    nine = rows["degree 9 (C4)"]
    assert nine["snap_at_ends"] == 0.0
    assert rows["degree 7 (C3)"]["snap_at_ends"] == pytest.approx(840.0)  # u jumps by theta4 840 D/T^4
    for other in ("degree 11 (C5)", "exp(-1/s) smooth step (C-inf)"):  # smoother, and slower under every limit
        assert rows[other]["T_a"] > nine["T_a"] and rows[other]["T_j"] > nine["T_j"]
    assert math.isclose(nine["T_a"], math.sqrt(9.3719762184941029) / 2, rel_tol=1e-6)

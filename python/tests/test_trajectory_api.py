"""flexjoint.Trajectory (the C API fj_traj_*) against independent references: the closed-form
9th-order rest-to-rest polynomial for single moves (NumPy's Polynomial and its derivatives), the
flatness inverse dynamics through q2 with numerical derivatives for the torque check, and the
messages of bad input."""
import math

import numpy as np
import pytest
from numpy.polynomial import Polynomial

import flexjoint
from flexjoint import ConfigError, Trajectory

# p(s) = 126 s^5 - 420 s^6 + 540 s^7 - 315 s^8 + 70 s^9 (written here from the equation, not from the core)
P9 = Polynomial([0, 0, 0, 0, 0, 126, -420, 540, -315, 70])
PAPER = {"I": 1.0, "J": 1.0, "K": 40.0, "Mgl": 5.0}


def closed_form(t, start, target, t0, T):
    """y_d^(0..4) of one move from start to target over [t0, t0 + T], holding before and after."""
    t = np.asarray(t, dtype=float)
    s = np.clip((t - t0) / T, 0.0, 1.0)
    inside = (t > t0) & (t < t0 + T)
    out = np.zeros((t.size, 5))
    out[:, 0] = start + (target - start) * P9(s)
    for m in range(1, 5):
        out[:, m] = np.where(inside, (target - start) * P9.deriv(m)(s) / T ** m, 0.0)
    return out


@pytest.mark.parametrize("start,target,hold,T", [(0.0, 1.0, 0.0, 1.0), (0.3, -0.7, 0.25, 0.8), (-1.0, 2.0, 3.0, 2.5)])
def test_one_move_is_the_closed_form_polynomial(start, target, hold, T):
    tr = Trajectory([target], dwell=0.5, durations=T, start=start, initial_hold=hold)
    assert tr.duration == pytest.approx(hold + T + 0.5, rel=1e-15)
    t = np.linspace(0.0, tr.duration + 0.5, 4001)
    got = tr.sample(t)
    want = closed_form(t, start, target, hold, T)
    scale = np.abs(want).max(axis=0)
    assert got.shape == (t.size, 5)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-11 * scale.max())
    for m in range(5):
        assert np.abs(got[:, m] - want[:, m]).max() <= 1e-11 * scale[m], m
    assert tr.moves[0]["bound"] == "duration" and tr.moves[0]["duration"] == T


def test_limits_give_the_documented_shortest_duration():
    # T = max(|D| 2.4609/v, sqrt(|D| 9.3720/a), cbrt(|D| 78.75/j)) with the peaks of p recomputed here.
    s = np.linspace(0, 1, 200001)
    peaks = [np.abs(P9.deriv(m)(s)).max() for m in (1, 2, 3)]
    for kw, which in (({"max_velocity": 1.5}, 0), ({"max_acceleration": 4.0}, 1), ({"max_jerk": 30.0}, 2)):
        lim = list(kw.values())[0]
        D = 1.7
        T = [D * peaks[0] / lim, math.sqrt(D * peaks[1] / lim), (D * peaks[2] / lim) ** (1 / 3)][which]
        tr = Trajectory([D], **kw)
        assert tr.moves[0]["duration"] == pytest.approx(T, rel=1e-8)
        assert tr.moves[0]["bound"] == ("velocity", "acceleration", "jerk")[which]
        y = tr.sample(np.linspace(0, tr.duration, 20001))
        assert np.abs(y[:, which + 1]).max() <= lim * (1 + 1e-9)


def torque_by_q2(tr, plant, t, h=1e-4):
    """u = J q2'' + K (q2 - y), q2 = y + (I y'' + Mgl sin y)/K, q2'' by a central difference."""
    I, J, K, mgl = (plant[k] for k in ("I", "J", "K", "Mgl"))
    q2 = []
    for tt in (t - h, t, t + h):
        y = tr.sample(tt)
        q2.append(y[:, 0] + (I * y[:, 2] + mgl * np.sin(y[:, 0])) / K)
    y = tr.sample(t)
    return J * (q2[2] - 2 * q2[1] + q2[0]) / h ** 2 + K * (q2[1] - y[:, 0])


@pytest.mark.parametrize("plant,limit,T_doc", [(PAPER, 20.0, 1.0826), ({"I": 0.8, "J": 0.4, "K": 400.0, "Mgl": 8.0},
                                                20.0, 1.1011), ({"I": 0.05, "J": 0.02, "K": 20.0, "Mgl": 0.0}, 2.0, 0.7782)])
def test_stretch_fits_the_torque_limit(plant, limit, T_doc):
    # The "fastest profile for 50 % of the torque limit": 0 -> 1 rad, stretched from 0.5 s.
    tr = Trajectory([1.0], dwell=0.5, durations=0.5, torque_limit=limit, torque_fraction=0.5, plant=plant,
                    feasibility="stretch")
    mv = tr.moves[0]
    assert mv["bound"] == "torque"
    assert mv["duration"] == pytest.approx(T_doc, abs=1e-4)   # docs/trajectories.md's table
    t = np.linspace(mv["start_time"] + 1e-3, mv["start_time"] + mv["duration"] - 1e-3, 6001)
    u = torque_by_q2(tr, plant, t)
    assert np.abs(u).max() <= 0.5 * limit * (1 + 1e-5)
    assert np.abs(u).max() >= 0.5 * limit * (1 - 1e-3)
    assert mv["peak_torque"] == pytest.approx(np.abs(u).max(), rel=1e-4)


def test_error_refuses_an_infeasible_move_with_the_message():
    with pytest.raises(ConfigError, match=r"reference.moves\[0\] \(0 -> 1 rad in 0.5 s\) needs 189.6 N m .* "
                                          r"it fits from 1.083 s on \(feasibility = stretch\)"):
        Trajectory([1.0], durations=0.5, torque_limit=20.0, torque_fraction=0.5, plant=PAPER, feasibility="error")
    # the 1 s move (13.2 N m) fits the whole 20 N m
    Trajectory([1.0], durations=1.0, torque_limit=20.0, plant=PAPER, feasibility="error")


def test_the_torque_limit_of_a_config():
    cfg = flexjoint.Config({"plant": PAPER, "controller": {"torque_limit": 20.0}})
    a = Trajectory([1.0], durations=0.5, torque_fraction=0.5, plant=cfg, feasibility="stretch")
    b = Trajectory([1.0], durations=0.5, torque_fraction=0.5, plant=PAPER, torque_limit=20.0, feasibility="stretch")
    assert a.duration == b.duration


@pytest.mark.parametrize("kwargs,words", [
    ({"waypoints": [0.5, float("nan")]}, r"reference.move_targets\[1\]"),
    ({"waypoints": [0.5, 1.0], "dwell": [0.1, -0.1]}, r"reference.move_dwells\[1\]"),
    ({"waypoints": [0.5], "durations": -1.0}, r"reference.move_durations\[0\]"),
    ({"waypoints": [0.5, 1.0], "dwell": [0.1, 0.2, 0.3]}, "dwell: 3 values for 2 waypoints"),
    ({"waypoints": [1.0], "max_velocity": 0.0}, "reference.max_velocity must be > 0"),
    ({"waypoints": [1.0], "max_acceleration": -2.0}, "reference.max_acceleration must be > 0"),
    ({"waypoints": [1.0], "max_jerk": 0.0}, "reference.max_jerk must be > 0"),
    ({"waypoints": [1.0], "durations": 1.0, "torque_fraction": 0.0}, "reference.torque_fraction"),
    ({"waypoints": [1.0], "durations": 1.0, "feasibility": "maybe"}, "feasibility must be off, error or stretch"),
    ({"waypoints": [1.0], "durations": 1.0, "dt": 0.0}, "simulation.dt"),
    ({"waypoints": [1.0]}, "has no duration"),
    ({"waypoints": [0.1] * 33}, "at most 32 moves"),
    ({"waypoints": [1.0], "durations": 1.0, "plant": {"K": -1.0}}, "K"),
    ({"waypoints": [1.0], "durations": 1.0, "plant": {"X": 1.0}}, "unknown key 'X'"),
])
def test_bad_input_is_a_config_error(kwargs, words):
    with pytest.raises(ConfigError, match=words):
        Trajectory(**kwargs)


def test_step_is_sample_at_k_dt_and_reset_starts_again():
    tr = Trajectory([1.0, -0.5, 0.2], dwell=[0.3, 0.0, 0.2], initial_hold=0.4, max_velocity=2.0,
                    max_acceleration=8.0, torque_limit=20.0, torque_fraction=0.5, plant=PAPER, feasibility="stretch")
    n = int(tr.duration / tr.dt) + 50
    steps = np.array([tr.step() for _ in range(n)])
    ref = tr.sample(np.arange(n) * tr.dt)
    scale = np.abs(ref).max(axis=0)
    assert np.all(np.abs(steps - ref) <= 1e-11 * scale)
    np.testing.assert_array_equal(steps[-1], [0.2, 0, 0, 0, 0])
    tr.reset()
    np.testing.assert_array_equal(tr.step(), steps[0])
    tr.close()
    with pytest.raises(flexjoint.FlexjointError, match="closed"):
        tr.sample(0.0)
    with pytest.raises(flexjoint.FlexjointError, match="finite"):
        Trajectory([1.0], durations=1.0).sample([0.0, float("inf")])

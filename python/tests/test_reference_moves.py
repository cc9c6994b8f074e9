"""reference.kind = "moves" in the simulator (the keys of the key table through fj_sim): y_d against the
closed-form 9th-order rest-to-rest polynomial written here, against flexjoint.Trajectory (the fj_traj
path), a closed loop that follows the move, and the refusals with their messages."""
import numpy as np
import pytest
from numpy.polynomial import Polynomial

import flexjoint
from flexjoint import ConfigError

P9 = Polynomial([0, 0, 0, 0, 0, 126, -420, 540, -315, 70])  # from the equation, not from the core


def _moves(**reference):
    return {"simulation": {"duration": reference.pop("duration", 4.0)}, "plant": {"x0": [0.0, 0.0, 0.0, 0.0]},
            "controller": {"kind": "lqg", "torque_limit": 20.0},
            "reference": {"kind": "moves", **reference}}


def test_simulated_reference_is_the_closed_form_move():
    run = flexjoint.simulate(_moves(start=0.2, initial_hold=0.5, move_targets=[1.2], move_durations=[1.5]))
    t = run.t
    s = np.clip((t - 0.5) / 1.5, 0.0, 1.0)
    want = 0.2 + 1.0 * P9(s)
    assert np.abs(run.y_ref - want).max() <= 1e-12
    assert run.y_ref[0] == 0.2 and run.y_ref[-1] == pytest.approx(1.2, abs=1e-15)


def test_simulated_reference_equals_the_trajectory_generator():
    ref = dict(start=0.0, initial_hold=0.3, move_targets=[1.0, -0.4, 0.0], move_dwells=[0.5, 0.2, 0.0],
               max_velocity=2.5, max_jerk=200.0, feasibility="stretch", torque_fraction=0.5)
    run = flexjoint.simulate(_moves(duration=6.0, **ref))
    tr = flexjoint.Trajectory(ref["move_targets"], dwell=ref["move_dwells"], start=0.0, initial_hold=0.3,
                              max_velocity=2.5, max_jerk=200.0, feasibility="stretch", torque_fraction=0.5,
                              plant={"I": 1.0, "J": 1.0, "K": 40.0, "Mgl": 5.0}, torque_limit=20.0)
    stepped = np.array([tr.step()[0] for _ in run.t])  # the generator's real-time path, one sample per call
    np.testing.assert_array_equal(run.y_ref, stepped)
    np.testing.assert_allclose(run.y_ref, tr.sample(run.t)[:, 0], rtol=0, atol=1e-13)  # evaluated at t
    assert tr.duration < 6.0


def test_the_closed_loop_follows_an_idle_start_and_a_move():
    """lqg with the exact model on the paper plant, a 3 s idle start, then 0 -> 1 rad at the fastest
    profile for half the torque limit (stretch): the link follows (max |e| well below the move) and |u|
    stays below the limit."""
    run = flexjoint.simulate(_moves(duration=7.0, initial_hold=3.0, move_targets=[1.0], move_dwells=[2.0],
                                    feasibility="stretch", torque_fraction=0.5, max_velocity=10.0))
    e = run.x[:, 0] - run.y_ref
    assert np.isfinite(run.u).all() and np.abs(run.u).max() <= 20.0
    assert np.abs(e).max() < 0.02, np.abs(e).max()
    assert abs(run.x[-1, 0] - 1.0) < 1e-3


@pytest.mark.parametrize("reference,words", [
    ({"move_targets": [1.0, 0.0], "move_dwells": [0.5]}, "reference.move_dwells has 1 values for 2 move_targets"),
    ({"move_targets": [1.0], "move_durations": [0.5], "feasibility": "error"},
     "reference.moves[0] (0 -> 1 rad in 0.5 s) needs 189.6 N m"),
    ({"move_targets": [1.0], "max_velocity": 0.0}, "reference.max_velocity must be > 0"),
    ({"move_targets": [float("nan")]}, "reference.move_targets[0]"),
    ({"move_targets": [1.0], "torque_fraction": 1.5}, "reference.torque_fraction must be in (0, 1]"),
    ({"kind": "samples"}, "SimConfig::reference_samples"),
    ({"kind": "ramp"}, "reference.kind"),
])
def test_bad_moves_are_refused_with_their_key(reference, words):
    with pytest.raises(ConfigError) as e:
        flexjoint.simulate(_moves(**reference))
    assert words in str(e.value)


def test_sines_stay_the_default_and_ignore_the_moves_keys():
    cfg = {"simulation": {"duration": 1.0}, "controller": {"kind": "lqg"}}
    base = flexjoint.simulate(cfg)
    other = flexjoint.simulate({**cfg, "reference": {"move_targets": [3.0], "torque_fraction": 1.0}})
    np.testing.assert_array_equal(base.x, other.x)
    np.testing.assert_array_equal(base.y_ref, other.y_ref)
    ok = np.isfinite(base.y_ref)
    assert ok.all()
    np.testing.assert_allclose(base.y_ref[ok], np.sin(base.t[ok]), rtol=0, atol=1e-15)

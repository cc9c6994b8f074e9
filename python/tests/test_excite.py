"""flexjoint.excite / flexjoint excite (issue 22, item 1): the planned experiment keeps every corner of the
guess box inside the torque and motion limits (checked with verification/rig.py's joint, independent of the
core plant excite simulates), its TOML plays the same torque in flexjoint.simulate, its CSV round-trips,
its log identifies the joint end to end, the information names what it cannot determine, bad input is
refused, and the command's exit statuses."""
from __future__ import annotations

import itertools
import math
import os
import subprocess
import sys

import numpy as np
import pytest

import flexjoint
from flexjoint.identify import identify
from flexjoint.identify.excite import NoSafeExperiment
from verification import ident_logs as L

FRICTION = {k: L.PAPER[k] for k in ("D", "b1", "b2", "Fc")}
GUESS = {k: 1.2 * L.PAPER[k] for k in ("I", "J", "K", "Mgl")}    # the guess is 20 % off; the truth is in the box
RANGE = (-0.4, 0.3)                                              # asymmetric on purpose


def rig(plants: list, u: np.ndarray, dt: float) -> np.ndarray:
    """The true states (n, 4, len(plants)) of verification/rig.py's joint (ident_logs._run_fast: RK4, 4 sub-steps,
    u held, tanh Coulomb friction; not the core's plant nor its stick-slip scheme) from rest; u (n,) or
    (n, len(plants))."""
    u = np.asarray(u, float)
    out = np.empty((len(u), 4, len(plants)))
    X = np.empty((len(u), 4))
    for i, p in enumerate(plants):
        P = np.array([p["I"], p["J"], p["K"], p["Mgl"], p.get("D", 0.0), p.get("b1", 0.0), p.get("b2", 0.0),
                      p.get("Fc", 0.0), 1e-3])
        L._run_fast(np.ascontiguousarray(u if u.ndim == 1 else u[:, i]), P, dt, 4, X)
        out[:, :, i] = X
    return out


def corners(p: dict, unc: float):
    for signs in itertools.product((-1, 1), repeat=4):
        yield {k: p[k] * (1 + s * unc) for k, s in zip(("I", "J", "K", "Mgl"), signs)}


def measured(X, seed=1, noise=1e-4, counts=65536):
    rng = np.random.default_rng(seed)
    Y = X[:, [0, 2]] + noise * rng.standard_normal((len(X), 2))
    d = 2 * math.pi / counts
    return np.floor(Y / d + 0.5) * d


@pytest.fixture(scope="module")
def paper_exp():
    return flexjoint.excite(GUESS["I"], GUESS["J"], GUESS["K"], GUESS["Mgl"], uncertainty=0.5, torque_limit=20.0,
                            motion_range=RANGE, duration=20.0, friction=FRICTION)


@pytest.fixture(scope="module")
def horizontal_exp():
    h = L.HORIZONTAL
    return flexjoint.excite(h["I"], h["J"], h["K"], h["Mgl"], uncertainty=0.5, torque_limit=2.0, duration=20.0,
                            friction={k: h[k] for k in ("D", "b1", "b2", "Fc")})


@pytest.fixture(scope="module")
def paper_runs(paper_exp):
    """The 16 corners, then the true plant (L.PAPER), then the nominal guess, all with the friction."""
    plants = [dict(q, **FRICTION) for q in corners(GUESS, paper_exp.uncertainty)] + [L.PAPER, dict(GUESS, **FRICTION)]
    return rig(plants, paper_exp.u, paper_exp.dt)


def _check_corners(exp, X, limit, lo, hi):
    assert np.max(np.abs(exp.u)) <= 0.5 * limit + 1e-12
    worst = 0.0
    for c in range(16):
        q = X[:, [0, 2], c]
        assert np.all(np.isfinite(q))
        used = max(q.max() / hi, q.min() / lo)
        assert used <= 1.0, (c, q.min(), q.max())
        worst = max(worst, used)
    return worst


def test_limits_hold_on_every_corner_of_the_box(paper_exp, paper_runs):
    """Every corner's angles stay in the motion range and |u| <= half the limit, in a simulation of another
    integrator and friction model than excite's own; and the range is used (not a timid experiment)."""
    worst = _check_corners(paper_exp, paper_runs, 20.0, *RANGE)
    assert worst > 0.5
    assert paper_exp.expected["max_u"] == pytest.approx(np.max(np.abs(paper_exp.u)))
    assert paper_exp.expected["worst_corner"] in {c["name"] for c in paper_exp.corners}
    assert len(paper_exp.corners) == 16


def test_horizontal_joint_does_not_drift(horizontal_exp):
    """Mgl = 0: the open-loop multisine's phases make the rigid-body velocity zero-mean on every plant, so no
    corner drifts out of the range (an unconstrained multisine leaves it: see the second half)."""
    h = L.HORIZONTAL
    guess = {k: h[k] for k in ("I", "J", "K", "Mgl")}
    fr = {k: h[k] for k in ("D", "b1", "b2", "Fc")}
    e = horizontal_exp
    w = 2 * np.pi * e.frequencies
    assert abs(np.sum(e.amplitudes * np.cos(e.phases) / w)) < 1e-9 * np.sum(e.amplitudes / w)
    # the same lines and amplitudes with the lowest phase moved: the free joint's mean velocity is not zero
    p = e.phases.copy()
    p[0] += 0.5
    moved = (e.amplitudes[None, :] * np.sin(w[None, :] * e.t[:, None] + p[None, :])).sum(axis=1)
    light = dict(guess, I=0.5 * guess["I"], J=0.5 * guess["J"])      # the corner I- J- K0, no friction
    plants = [dict(q, **fr) for q in corners(guess, e.uncertainty)] + [light, light]
    X = rig(plants, np.column_stack([e.u] * 17 + [moved]), e.dt)
    _check_corners(e, X, 2.0, -0.5, 0.5)
    assert "Mgl" in e.not_determined
    drift_planned, drift_moved = abs(X[-1, 0, 16] - X[0, 0, 16]), abs(X[-1, 0, 17] - X[0, 0, 17])
    assert drift_moved > 2 * drift_planned, (drift_planned, drift_moved)


def test_toml_plays_the_same_torque_in_simulate(paper_exp, paper_runs, tmp_path):
    path = tmp_path / "exp.toml"
    paper_exp.save(path)
    cfg = flexjoint.Config.load(str(path))
    run = flexjoint.simulate(cfg)
    assert len(run.u) == len(paper_exp.u)
    np.testing.assert_allclose(run.u, paper_exp.u, rtol=0, atol=1e-12 * np.max(np.abs(paper_exp.u)))
    assert cfg.data["controller"]["kind"] == "open-loop"
    assert cfg.data["plant"]["K"] == GUESS["K"]
    # the nominal plant's run from rest: the rig's joint, to the integrators' agreement (stick-slip vs tanh)
    X = paper_runs[:, :, 17]
    assert np.max(np.abs(run.x[:, 0] - X[:, 0])) < 0.02 * np.max(np.abs(X[:, 0]))
    assert "worst corner" in path.read_text()


def test_csv_round_trips(paper_exp, tmp_path):
    path = tmp_path / "exp.csv"
    paper_exp.to_csv(path)
    assert path.read_text().splitlines()[0] == "t,u"
    d = np.loadtxt(path, delimiter=",", skiprows=1)
    np.testing.assert_allclose(d[:, 0], paper_exp.t, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(d[:, 1], paper_exp.u)
    np.testing.assert_allclose(paper_exp.u_at(paper_exp.t), paper_exp.u, rtol=0, atol=1e-12)


def test_end_to_end_excite_rig_identify(paper_exp, paper_runs):
    """excite (guess 20 % off) -> the rig's joint with friction, noise 1e-4 rad, 65536 counts/rev -> identify:
    I, J, K, Mgl within 3 %, viscous friction within 10 %, Coulomb within 20 %."""
    truth = L.PAPER
    X = paper_runs[:, :, 16]
    Y = measured(X)
    r = identify({"t": paper_exp.t, "u": paper_exp.u, "q1": Y[:, 0], "q2": Y[:, 1]})
    for k in ("I", "J", "K", "Mgl"):
        assert abs(r.params[k] / truth[k] - 1) < 0.03, (k, r.params[k])
    for k in ("b1", "b2"):
        assert abs(r.params[k] / truth[k] - 1) < 0.10, (k, r.params[k])
    assert abs(r.params["Fc"] / truth["Fc"] - 1) < 0.20
    assert r.nrmse < 0.02


def test_information_names_what_the_link_angle_cannot_give():
    """A horizontal joint seen by its link angle only: q1 / u = 1 / (s^2 (IJ/K s^2 + I + J)) gives two
    combinations of I, J, K, so no one of them is determined; with both angles all are. The Coulomb friction
    given does not change that (the stick-slip's nonsmooth finite differences would credit it with separating
    them: the information of I, J, K is taken without it)."""
    h = L.HORIZONTAL
    link = flexjoint.excite(h["I"], h["J"], h["K"], 0.0, uncertainty=0.3, torque_limit=2.0, duration=10.0,
                            sensors="link", friction={"Fc": h["Fc"]})
    both = flexjoint.excite(h["I"], h["J"], h["K"], 0.0, uncertainty=0.3, torque_limit=2.0, duration=10.0,
                            sensors="both", friction={"Fc": h["Fc"]})
    assert "Fc" in link.information and "Fc" in both.information
    for k in ("I", "J", "K"):
        assert k in link.not_determined, link.information
        assert k not in both.not_determined, both.information
        assert both.information[k] < 0.01
        assert link.information[k] > 100 * both.information[k]


def test_information_scales_with_the_noise():
    a = flexjoint.excite(1.0, 1.0, 40.0, 5.0, uncertainty=0.3, duration=10.0, noise_std=1e-4, encoder_counts_per_rev=0)
    b = flexjoint.excite(1.0, 1.0, 40.0, 5.0, uncertainty=0.3, duration=10.0, noise_std=1e-3, encoder_counts_per_rev=0)
    for k in ("I", "J", "K", "Mgl"):
        assert b.information[k] == pytest.approx(10 * a.information[k], rel=1e-6)


BAD = [
    (dict(uncertainty=0.0), "uncertainty must be in (0, 0.9]"),
    (dict(uncertainty=0.95), "uncertainty must be in (0, 0.9]"),
    (dict(I=0.0), "I must be > 0"),
    (dict(J=-1.0), "J must be > 0"),
    (dict(K=math.nan), "K must be finite"),
    (dict(Mgl=-1.0), "Mgl must be >= 0"),
    (dict(motion_range=(0.2, 0.2)), "is empty"),
    (dict(motion_range=(0.1,)), "motion_range must be (lo, hi)"),
    (dict(duration=3601.0), "longer than 1 h"),
    (dict(dt=0.0), "dt must be > 0"),
    (dict(dt=-1e-3), "dt must be > 0"),
    (dict(torque_limit=0.0), "torque_limit must be > 0"),
    (dict(friction={"b3": 0.1}), "unknown term 'b3'"),
    (dict(friction={"Fc": -0.1}), "friction Fc must be >= 0"),
    (dict(sensors="tacho"), "sensors 'tacho'"),
    (dict(kind="closed-loop"), "closed-loop is not implemented"),
    (dict(seed=-1), "seed must be an integer"),
]


@pytest.mark.parametrize("kw,match", BAD, ids=[m.split()[0] + str(i) for i, (_, m) in enumerate(BAD)])
def test_bad_input(kw, match):
    kw = dict(kw)
    args = dict(I=1.0, J=1.0, K=40.0, Mgl=5.0)
    for k in ("I", "J", "K", "Mgl"):
        if k in kw:
            args[k] = kw.pop(k)
    with pytest.raises(flexjoint.ConfigError) as info:
        flexjoint.excite(args["I"], args["J"], args["K"], args["Mgl"], **kw)
    assert match in str(info.value)


def test_no_safe_experiment_says_why():
    with pytest.raises(NoSafeExperiment, match="does not contain the hanging rest"):
        flexjoint.excite(1.0, 1.0, 40.0, 5.0, motion_range=(0.1, 0.5))
    # a range of a few encoder counts: the safe amplitude moves the joint too little to measure
    with pytest.raises(NoSafeExperiment, match="x the measurement's noise"):
        flexjoint.excite(1.0, 1.0, 40.0, 5.0, uncertainty=0.3, motion_range=(-2e-4, 2e-4), duration=5.0)


def _cli(args, cwd):
    env = dict(os.environ)
    return subprocess.run([sys.executable, "-m", "flexjoint", "excite", *args], cwd=cwd, capture_output=True,
                          text=True, env=env, timeout=300)


def test_command_exit_statuses(tmp_path):
    ok = _cli(["--I", "1", "--J", "1", "--K", "40", "--Mgl", "5", "--uncertainty", "0.3", "--duration", "10",
               "--friction-motor-coulomb", "0.1", "--out", "e.toml", "--csv", "e.csv", "--plot", "e.png"], tmp_path)
    assert ok.returncode == 0, ok.stderr
    for f in ("e.toml", "e.csv", "e.png"):
        assert (tmp_path / f).stat().st_size > 0
    assert "worst corner" in ok.stdout
    cfg = flexjoint.Config.load(str(tmp_path / "e.toml"))
    assert cfg.data["plant"]["motor_coulomb_friction"] == 0.1
    no = _cli(["--I", "1", "--J", "1", "--K", "40", "--Mgl", "5", "--motion-range", "0.1", "0.5", "--out", "n.toml"],
              tmp_path)
    assert no.returncode == 3 and len(no.stderr.strip().splitlines()) == 1, no.stderr
    assert "no safe experiment" in no.stderr and not (tmp_path / "n.toml").exists()
    bad = _cli(["--I", "1", "--J", "1", "--K", "40", "--Mgl", "5", "--uncertainty", "0", "--out", "b.toml"], tmp_path)
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1, bad.stderr
    assert "uncertainty must be in (0, 0.9]" in bad.stderr and "Traceback" not in bad.stderr


def test_no_safe_experiment_is_a_flexjoint_error():
    with pytest.raises(flexjoint.FlexjointError) as info:
        flexjoint.excite(0.05, 0.02, 20.0, 0.0, motion_range=(-0.5, -0.1))
    assert isinstance(info.value, NoSafeExperiment) and info.value.status_name == "out_of_range"

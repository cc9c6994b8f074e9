"""`flexjoint.design` / `flexjoint design` (issue 21 item 4) and `check-gains` on every kind.

The configurations design writes are loaded by simulate, Controller, sweep and export-fmu; the idle start
and the move run against the tests' own plant (verification/rig.py: RK4, torque lag, delay, quantizer),
not the check's; the check's exit 3 and its reason on a plant the sample rate cannot serve."""
from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import flexjoint
from flexjoint.designer import rules
from verification.rig import Moves, Rig, RigParams

PAPER = (1.0, 1.0, 40.0, 5.0, 20.0)
K4000 = (0.8, 0.4, 4000.0, 8.0, 20.0)
HORIZONTAL = (0.05, 0.02, 20.0, 0.0, 2.0)


def _cli(*args, cwd=None):
    env = dict(os.environ)
    return subprocess.run([sys.executable, "-m", "flexjoint", *args], capture_output=True, text=True, env=env,
                          cwd=cwd, timeout=600)


@pytest.mark.parametrize("plant, kind", [(PAPER, "aof"), (K4000, "dob"), (HORIZONTAL, "dob")])
def test_auto_kind_follows_the_resonance_rule(plant, kind):
    I, J, K, Mgl, limit = plant
    d = flexjoint.design(I, J, K, Mgl, torque_limit=limit, check=False)
    assert d.kind == kind
    _, w_rmin, _ = rules.resonances(I, J, K, Mgl, 0.3)
    assert (w_rmin >= rules.AUTO_RATIO * d.scales["move_bandwidth"]) == (kind == "dob")
    c = d.config.data["controller"]
    # theta0 at the nominal, the box +-30 %
    np.testing.assert_allclose(c["theta0"], [I + J, Mgl * J / K, Mgl, I * J / K])
    np.testing.assert_allclose(c["parameter_ranges"]["K"], [0.7 * K, 1.3 * K])


def test_dob_gains_scale_with_the_plant_and_keep_the_noise_band():
    """The rule's radii are the box's lowest resonance times the ratios: w_o = w_rmin / 3, w_c the largest of
    DOB_FEEDBACK_RATIOS x w_rmin whose nominal noise band of u (linear analysis) stays within the share of the
    target and whose loop is robustly stable over the corners; the elastic pairs' damping is lowered only where
    the nominal noise band would pass the target."""
    designs = {}
    for I, J, K, Mgl, limit in (K4000, HORIZONTAL, (0.8, 0.4, 400.0, 8.0, 20.0)):
        d = designs[K] = flexjoint.design(I, J, K, Mgl, torque_limit=limit, check=False)
        g = d.config.data["controller"]["dob"]
        w_rmin = d.scales["resonance_min"]
        ratio = d.scales["dob_feedback_ratio"]
        assert ratio in rules.DOB_FEEDBACK_RATIOS
        assert g["bandwidth"] == pytest.approx(ratio * w_rmin)
        assert g["observer_bandwidth"] == pytest.approx(rules.DOB_OBSERVER_RATIO * w_rmin)
        assert d.scales["dob_noise"] <= rules.NOISE_SHARE * rules.UHF_TARGET * limit * (1 + 1e-9)
        assert d.scales["dob_margin"] < rules.DOB_MARGIN   # robustly stable at every corner (lag 1 ms, delay 2)
    # where the noise allows (K = 400, horizontal) the fastest ratio; at K = 4000 the noise band stops it below
    # (0.7: 0.8 would need a damping under DOB_DAMPING_MIN)
    assert designs[400.0].scales["dob_feedback_ratio"] == rules.DOB_FEEDBACK_RATIOS[0]
    assert designs[20.0].scales["dob_feedback_ratio"] == rules.DOB_FEEDBACK_RATIOS[0]
    assert designs[4000.0].scales["dob_feedback_ratio"] < rules.DOB_FEEDBACK_RATIOS[0]

    def damping(d):
        return d.config.data["controller"]["dob"]["damping"]
    # the rule's 0.2 is noise-bound at K = 4000, not at K = 400
    assert damping(designs[4000.0]) < rules.DOB_DAMPING
    assert damping(designs[400.0]) == rules.DOB_DAMPING
    # 4x the noise at K = 4000: a slower feedback or a lower damping, never faster
    loud = flexjoint.design(0.8, 0.4, 4000.0, 8.0, measurement_noise_std=4e-4, check=False)
    assert loud.scales["dob_feedback_ratio"] <= designs[4000.0].scales["dob_feedback_ratio"]
    assert damping(loud) < 0.8 * damping(designs[4000.0])


def test_package_analysis_matches_the_tests_reference():
    """report/dob_analysis.py (check-gains, design) and verification/dob.py give the same gains and margins."""
    from flexjoint.report import dob_analysis as da
    from verification import dob as ref
    model = (0.8, 0.4, 4000.0, 8.0)
    tmin, tmax = ref.theta_box(*model)
    s = ref.DobSettings(theta_min=tmin, theta_max=tmax, torque_limit=20.0)
    r = ref.design(model, s, 1e-3)
    p = da.gains(model, 1e-3, theta_min=tmin, theta_max=tmax)
    np.testing.assert_allclose(p["F"], r["F"], rtol=1e-9)
    np.testing.assert_allclose(p["L"], r["L"], rtol=1e-9)
    w_ref, _ = ref.robust_margin(r, model, 0.3, lag=1e-3, delay=2)
    w_pkg, _ = da.robust_margin(p, model, da.corners(*model, 0.3), lag=1e-3, delay=2)
    assert w_pkg == pytest.approx(w_ref, rel=1e-9)


def _idle_then_move(cfg, plant, idle=3.0, seed=3):
    """The designed controller against the tests' rig (lag 1 ms, delay 2): idle, then the fastest 1 rad
    move for 50 % of the limit, 2 s at rest. Returns (max |e| overall, all finite, faults)."""
    I, J, K, Mgl, limit = plant
    T = rules.fastest_move(I, J, K, Mgl, 0.5 * limit)
    ref = Moves(0.0, [1.0], [T], [idle, 2.0])
    rig = Rig(RigParams(I=I, J=J, K=K, Mgl=Mgl, lag=1e-3, delay=2), seed=seed)
    ctrl = flexjoint.Controller(cfg)
    n = int((idle + T + 2.0) / 1e-3)
    worst, finite, faults = 0.0, True, 0
    for k in range(n):
        yd = ref(k * 1e-3)
        u = ctrl.step(rig.measure(), *yd[:ctrl.reference_order + 1])
        faults += ctrl.status != 0
        finite &= bool(np.isfinite(u) and np.all(np.isfinite(rig.x)))
        worst = max(worst, abs(rig.x[0] - yd[0]))
        rig.step(u, 1e-3)
    return worst, finite, faults


@pytest.mark.parametrize("plant", [PAPER, K4000], ids=["paper", "K4000"])
def test_designed_configs_load_simulate_and_hold_the_link_after_an_idle_start(plant, tmp_path):
    I, J, K, Mgl, limit = plant
    d = flexjoint.design(I, J, K, Mgl, torque_limit=limit, check=False)
    path = d.save(tmp_path / "joint.toml")
    cfg = flexjoint.Config.load(str(path), ["simulation.duration=2.0"])
    assert cfg.data == flexjoint.Config.load(str(path), ["simulation.duration=2.0"]).data
    run = flexjoint.simulate(cfg)
    assert np.all(np.isfinite(run.u)) and np.all(np.isfinite(run.x)) and not run.diverged
    worst, finite, faults = _idle_then_move(cfg, plant)
    assert finite and faults == 0
    assert worst < 0.5          # never a lost link (measured: paper 0.0x rad, K = 4000 0.01 rad)


def test_designed_config_runs_through_sweep_and_export_fmu(tmp_path):
    d = flexjoint.design(*K4000[:4], check=False)
    path = d.save(tmp_path / "joint.toml")
    spec = tmp_path / "spec.toml"
    spec.write_text(f'base = "{path}"\n[set]\n"simulation.duration" = 0.3\n[grid]\n"plant.K" = [3500.0, 4500.0]\n'
                    "[metrics]\nmax_abs_error = {}\n")
    r = _cli("sweep", str(spec), "--out", str(tmp_path / "sw"))
    assert r.returncode == 0, r.stderr
    pytest.importorskip("fmpy")
    r = _cli("export-fmu", "--config", str(path), "--out", str(tmp_path / "j.fmu"))
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "j.fmu").stat().st_size > 0


def test_check_reports_figures_and_the_cli_writes_a_loadable_file(tmp_path):
    """The full check on the K = 4000 joint (no random points: 17 runs): figures for every run, no lost
    link, no fault; the command writes the file and prints the table, exit 0 or 3 with one line each."""
    out = tmp_path / "k4000.toml"
    r = _cli("design", "--I", "0.8", "--J", "0.4", "--K", "4000", "--Mgl", "8", "--random-points", "0",
             "--out", str(out))
    assert r.returncode in (0, 3), r.stderr
    assert "max |e| during the move" in r.stdout and "lost links 0" in r.stdout
    assert out.exists()
    flexjoint.Controller(flexjoint.Config.load(str(out)))
    if r.returncode == 3:
        lines = r.stderr.strip().splitlines()
        assert lines and all(x.startswith("flexjoint design: not met: ") for x in lines)
    assert "Traceback" not in r.stderr


def test_impossible_plant_exits_3_with_its_reason(tmp_path):
    r = _cli("design", "--I", "0.001", "--J", "0.001", "--K", "100000", "--Mgl", "0", "--torque-limit", "2",
             "--out", str(tmp_path / "j.toml"))
    assert r.returncode == 3
    assert "is above pi/dt = 3142 rad/s" in r.stderr and "needs dt <" in r.stderr
    d = flexjoint.design(0.001, 0.001, 1e5, 0.0, torque_limit=2.0)
    assert not d.ok and d.figures is None


@pytest.mark.parametrize("args, words", [
    (["--I", "-1", "--J", "0.4", "--K", "4000", "--Mgl", "8"], "design: I must be finite and > 0"),
    (["--I", "0.8", "--J", "0.4", "--Mgl", "8"], "--K is required"),
    (["--I", "0.8", "--J", "0.4", "--K", "4000", "--Mgl", "8", "--kind", "x"], "invalid choice"),
])
def test_bad_input_is_one_line_and_exit_2(args, words, tmp_path):
    r = _cli("design", *args, "--out", str(tmp_path / "j.toml"))
    assert r.returncode == 2 and words in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "j.toml").exists()


@pytest.mark.parametrize("kwargs, words", [(dict(uncertainty=1.2), "uncertainty must be < 1"),
                                           (dict(kind="lqg"), "kind must be one of"),
                                           (dict(friction={"motor_viscous": 0.1}), "unknown friction key"),
                                           (dict(encoder_counts_per_rev=1.5), "encoder_counts_per_rev")])
def test_bad_arguments_of_design_are_config_errors(kwargs, words):
    with pytest.raises(flexjoint.ConfigError, match=words):
        flexjoint.design(0.8, 0.4, 4000.0, 8.0, check=False, **kwargs)


# ---- check-gains on every kind ---------------------------------------------------------------------

def _check_gains(cfg: dict):
    from flexjoint.report.theorem import check_gains
    return check_gains(flexjoint.Config(cfg))


def test_check_gains_dob_is_the_robust_analysis_over_the_corners():
    d = flexjoint.design(*K4000[:4], check=False)
    out = _check_gains(d.config.data)
    text = "\n".join(out["explanations"])
    assert "16 corners" in text and out["max_real_eigenvalue"] < 0
    assert out["max_real_eigenvalue"] == pytest.approx(d.scales["dob_margin"], rel=1e-6)
    # a feedback radius far above the lowest resonance is unstable at a corner: exit 3
    cfg = d.config.data
    cfg["controller"]["dob"]["bandwidth"] = 300.0
    assert _check_gains(cfg)["max_real_eigenvalue"] > 0


def test_check_gains_aof_relates_its_radii_to_the_resonance():
    out = _check_gains(flexjoint.Config.load("hardware").data)
    text = "\n".join(out["explanations"])
    assert "no filter constants" not in text
    assert "b0" in text and "resonance" in text


def test_check_gains_lqg_checks_the_corners():
    out = _check_gains(flexjoint.Config.load("lqg").data)
    text = "\n".join(out["explanations"])
    assert "corner" in text


@pytest.mark.parametrize("kind", ["open-loop", "backstepping"])
def test_check_gains_every_other_kind_says_what_it_checked(kind):
    cfg = flexjoint.Config.load("recommended").data
    cfg["controller"]["kind"] = kind
    out = _check_gains(cfg)
    assert out["explanations"]


def test_check_does_not_count_a_fixed_theta_component_as_on_its_bound():
    """A horizontal joint (Mgl = 0): theta2 = theta3 = 0 have a point as their range; they sit "on" both
    bounds by construction and are not estimated. The check counted them as on a bound 100 % of the time
    (docs/design.md's first table); the nominal plant's estimate is off its bounds."""
    from flexjoint.designer.check import run_check
    d = flexjoint.design(0.05, 0.02, 20.0, 0.0, torque_limit=2.0, check=False)
    res = run_check(d.config.data, {"I": 0.05, "J": 0.02, "K": 20.0, "Mgl": 0.0}, uncertainty=0.3, n_random=0,
                    idle=0.5, dwell=1.0)
    assert len(res.runs) == 17
    assert res.worst("on_bound", False, interior=True) < 0.05


K400 = (0.8, 0.4, 400.0, 8.0, 20.0)


@pytest.mark.parametrize("plant, bound", [(K400, 0.118), (HORIZONTAL, 0.170)])
def test_dob_rule_first_move_at_the_corners_and_its_rigid_floor(plant, bound):
    """The first 1 rad move after the 3 s idle start, worst of the nominal and the 16 corners without friction
    (the check with 0 random points): design's rule (w_c up to 0.9 w_rmin) measured 0.109 rad on K = 400 and
    0.148 on the horizontal joint; docs/dob.md's 0.4 w_rmin gave 0.127 and 0.189 (docs/design.md). The error
    is that of the same loop on a rigid joint with the box's inertia error (rules.rigid_floor, measured 1.0-1.8x
    over the gain search), and that floor alone is above the 0.01 rad target: the target is out of reach for
    this structure, not for want of tuning."""
    I, J, K, Mgl, limit = plant
    d = flexjoint.design(I, J, K, Mgl, torque_limit=limit, n_random=0)
    e = d.figures.worst("max_e_move", False)
    assert e < bound, (e, d.scales["dob_feedback_ratio"])
    floor = d.scales["dob_rigid_floor"]
    assert floor <= e <= 2.0 * floor, (e, floor)
    assert floor > 0.01
    assert not any(r.lost or r.faults or not r.finite for r in d.figures.runs)
    assert max(r.saturated for r in d.figures.runs) == 0
    assert d.figures.worst("u_hf", False) <= rules.UHF_TARGET * limit

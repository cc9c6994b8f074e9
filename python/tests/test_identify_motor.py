"""flexjoint.identify from the motor angle alone (issue 22: "link angle only and motor angle only both reported,
say which parameters each cannot give"): the IV transfer-function start and the output-error refinement on logs
of plants simulated independently of the core (verification/ident_logs.py, tanh Coulomb friction), the
parameters the motor angle cannot give, and the command. Figures: docs/identification.md, "Motor angle only"."""
from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

import flexjoint
from flexjoint.identify import LogError, identify
from verification import ident_logs as L


def _motor_only(log):
    return {k: log[k] for k in ("t", "u", "q2")}


@pytest.fixture(scope="module")
def paper_motor_log():
    return _motor_only(L.make_log(L.PAPER, duration=20.0, seed=1))


def _check(r, truth, tol=0.03):
    assert r.sensors == "motor"
    for k in ("I", "J", "K", "Mgl"):
        assert abs(r.params[k] / truth[k] - 1) < tol, (k, r.params[k], truth[k])
        lo, hi = r.interval(k)
        assert 0 < hi - lo < 0.5 * truth[k], (k, lo, hi)
    assert "c1" in r.not_identifiable and "c1" not in r.free
    assert r.whiteness and "auto_chi2" in r.whiteness


def test_motor_angle_alone_recovers_the_paper_plant(paper_motor_log):
    r = identify(paper_motor_log)
    assert r.method == "output-error"
    _check(r, L.PAPER)
    # measured 0.29 % (docs/identification.md); the simulated angle is q2
    assert r.nrmse <= 0.02 and r.angle == "q2"
    assert abs(r.params["Fc"] - L.PAPER["Fc"]) < max(0.2 * L.PAPER["Fc"], 0.02)
    assert "simulated vs measured q2" in r.summary() and "not identifiable: c1" in r.summary()
    toml = r.to_toml()
    assert "[plant]" in toml and "parameter_ranges" in toml and "simulated motor angle" in toml


def test_motor_angle_alone_recovers_the_k400_plant():
    log = _motor_only(L.make_log(L.ISSUE, duration=20.0, seed=1, amp=2.0, f_hi=15.0))
    r = identify(log)
    assert r.method == "output-error"
    _check(r, L.ISSUE)
    assert r.nrmse <= 0.02     # measured 1.08 %


def test_linear_start_alone_is_close(paper_motor_log):
    # the IV start without the refinement: within 3 % on I, J, K, Mgl of the paper plant (measured -1.3, -0.0,
    # -0.2, -2.2 %: the linearization sin q1 ~ q1 is what Mgl's error is)
    r = identify(paper_motor_log, method="equation-error")
    assert r.method == "equation-error"
    _check(r, L.PAPER)
    assert any("transfer function u -> q2" in n for n in r.notes)


def test_no_gravity_or_no_excitation_is_said_never_a_silent_wrong_answer(paper_motor_log):
    # the 20 s open-loop log of the horizontal joint (the free joint drifts): refused by the start, or right
    log = _motor_only(L.make_log(L.HORIZONTAL, duration=20.0, seed=1))
    try:
        r = identify(log, method="equation-error")
    except LogError as exc:
        assert "motor angle does not determine" in str(exc) or "does not determine" in str(exc)
    else:
        for k in ("I", "J", "K"):
            assert abs(r.params[k] / L.HORIZONTAL[k] - 1) < 0.03, (k, r.params[k])
        assert "c2" in r.not_identifiable
    log = dict(paper_motor_log)
    with pytest.raises(LogError, match="no excitation: the torque u is constant"):
        identify(dict(log, u=np.full_like(log["u"], 0.3)))
    with pytest.raises(LogError, match="no excitation: the measured angle moves"):
        identify(dict(log, q2=np.zeros_like(log["q2"])))
    with pytest.raises(LogError, match="has only the motor angle"):
        identify(log, angles="link")
    with pytest.raises(LogError, match="unknown term"):
        identify(log, fit=["c1"])


def _run(args, cwd):
    return subprocess.run([sys.executable, "-m", "flexjoint", "identify", *args], cwd=cwd, env=dict(os.environ),
                          capture_output=True, text=True, timeout=600)


def test_command_motor_angle_only(paper_motor_log, tmp_path):
    L.write_csv(tmp_path / "log.csv", paper_motor_log, angles=("q2",))
    p = _run(["log.csv", "--sensors", "motor", "--method", "equation-error", "--out", "plant.toml"], tmp_path)
    assert p.returncode == 0, p.stderr
    assert "not identifiable: c1" in p.stdout and "measured q2" in p.stdout
    cfg = flexjoint.Config.load(str(tmp_path / "plant.toml"), [])
    assert abs(cfg.data["plant"]["K"] / L.PAPER["K"] - 1) < 0.03
    # bad input: exit 2, one line, nothing written
    p = _run(["log.csv", "--sensors", "both", "--out", "bad.toml"], tmp_path)
    assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1 and "Traceback" not in p.stderr
    assert "only the motor angle" in p.stderr and not (tmp_path / "bad.toml").exists()
    flat = tmp_path / "flat.csv"
    L.write_csv(flat, dict(paper_motor_log, u=np.full_like(paper_motor_log["u"], 0.5)), angles=("q2",))
    p = _run(["flat.csv", "--sensors", "motor"], tmp_path)
    assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1 and "no excitation" in p.stderr

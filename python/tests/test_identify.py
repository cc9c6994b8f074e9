"""flexjoint.identify / flexjoint identify (issue 22, item 2 and the core of item 3): recovery of the
joint's parameters from a log of a plant simulated independently (verification/ident_logs.py), the
intervals, the held-out validation, the whiteness flag on an unmodelled resonance, the bad-data refusals
and the command end to end."""
from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import flexjoint
from flexjoint.identify import LogError, identify
from verification import ident_logs as L
from verification.oe_table import core_log

TRUE = L.PAPER


@pytest.fixture(scope="module")
def paper_log():
    return L.make_log(TRUE, duration=20.0, seed=1)


@pytest.fixture(scope="module")
def paper_ident(paper_log):
    return identify(paper_log)


def test_recovers_the_paper_plant_from_both_angles(paper_ident):
    r = paper_ident
    for k in ("I", "J", "K", "Mgl"):
        assert abs(r.params[k] / TRUE[k] - 1) < 0.03, (k, r.params[k])
    for k in ("D", "b1", "b2"):
        assert abs(r.params[k] / TRUE[k] - 1) < 0.10, (k, r.params[k])
    assert abs(r.params["Fc"] - TRUE["Fc"]) < max(0.2 * TRUE["Fc"], 0.02)
    assert r.nrmse <= 0.02


def test_intervals_contain_the_truth(paper_ident):
    for k in ("I", "J", "K", "Mgl", "D", "b1", "b2", "Fc"):
        lo, hi = paper_ident.interval(k)
        assert lo <= TRUE[k] <= hi, (k, lo, hi)
        assert hi - lo < 0.2 * TRUE[k]      # and they say something


def test_encoder_offsets_are_estimated(paper_log):
    log = L.make_log(TRUE, duration=20.0, seed=2, offsets=(0.05, -0.03))
    r = identify(log)
    assert abs(r.params["c1"] - 0.05) < 2e-3 and abs(r.params["c2"] + 0.03) < 2e-3
    for k in ("I", "J", "K", "Mgl"):
        assert abs(r.params[k] / TRUE[k] - 1) < 0.03, (k, r.params[k])
    try:    # without the offsets the same log gives a wrong plant or an error, never a silent good fit
        off = identify(log, offsets=False)
    except LogError:
        return
    assert max(abs(off.params[k] / TRUE[k] - 1) for k in ("I", "K", "Mgl")) > 0.03


def test_drop_outs_are_cut_out_and_stated(paper_log):
    log = {k: np.array(v, float) for k, v in paper_log.items() if k != "x"}
    log["q1"][5000:5040] = np.nan
    log["u"][9000:9003] = np.nan
    r = identify(log, method="equation-error")    # the log's preparation is the same for both methods
    assert any("drop-outs" in n for n in r.notes)
    for k in ("I", "J", "K", "Mgl"):
        assert abs(r.params[k] / TRUE[k] - 1) < 0.03
    log["q2"][: len(log["q2"]) * 6 // 10] = np.nan
    with pytest.raises(LogError, match="NaN or inf"):
        identify(log)


def test_uneven_time_base_refused_or_resampled(paper_log):
    log = {k: paper_log[k] for k in ("t", "u", "q1", "q2")}
    t = log["t"] + 3e-4 * np.sin(np.arange(len(log["t"])))
    bad = dict(log, t=t)
    with pytest.raises(LogError, match="uneven time base"):
        identify(bad)
    r = identify(bad, resample=True, method="equation-error")
    assert any("resampled" in n for n in r.notes)
    missing = {k: np.delete(v, np.arange(7000, 7010)) for k, v in log.items()}   # missing samples: drop-outs
    r = identify(missing, method="equation-error")
    assert any("missing samples" in n for n in r.notes)


def test_no_excitation_says_which(paper_log):
    log = {k: paper_log[k] for k in ("t", "u", "q1", "q2")}
    with pytest.raises(LogError, match="no excitation: the torque u is constant"):
        identify(dict(log, u=np.full_like(log["u"], 0.3)))
    with pytest.raises(LogError, match="no excitation: the measured angle moves"):
        identify(dict(log, q1=np.zeros_like(log["q1"]), q2=np.zeros_like(log["q1"])))


def test_clipping_is_excluded_or_refused(paper_log):
    log = {k: paper_log[k] for k in ("t", "u", "q1", "q2")}
    lim = np.quantile(np.abs(log["u"]), 0.99)
    r = identify(dict(log, u=np.clip(log["u"], -lim, lim)), method="equation-error")
    assert any("clipped" in n for n in r.notes)
    lim = np.quantile(np.abs(log["u"]), 0.5)
    with pytest.raises(LogError, match="clipped"):
        identify(dict(log, u=np.clip(log["u"], -lim, lim)))


def test_refusals_name_the_problem(paper_log, tmp_path):
    log = {k: paper_log[k] for k in ("t", "u", "q1", "q2")}
    with pytest.raises(LogError, match="not increasing"):
        identify(dict(log, t=log["t"][::-1].copy()))
    with pytest.raises(LogError, match="has only the motor angle"):
        identify({k: log[k] for k in ("t", "u", "q2")}, angles="both")
    with pytest.raises(LogError, match="no column 'u'"):
        identify({k: log[k] for k in ("t", "q1")})
    with pytest.raises(LogError, match="holdout"):
        identify(log, holdout=0.95)
    assert issubclass(LogError, flexjoint.ConfigError)


def test_unmodelled_resonance_is_flagged(paper_ident):
    # a second mass (0.1 kg m^2 on 24.7 N m/rad: 2.5 Hz) on the link, not in the model
    log = L.make_log(TRUE, duration=20.0, seed=3, extra=(0.1, 24.7, 0.02))
    r = identify(log)
    assert not r.white
    chi = r.whiteness["by_equation"]["link"][0]
    assert chi > 2 * paper_ident.whiteness["by_equation"]["link"][0]


def _run(args, cwd):
    env = dict(os.environ)
    return subprocess.run([sys.executable, "-m", "flexjoint", "identify", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=600)


def test_command_end_to_end(paper_log, tmp_path):
    L.write_csv(tmp_path / "log.csv", paper_log)
    p = _run(["log.csv", "--out", "plant.toml", "--plot", "fit.png"], tmp_path)
    assert p.returncode == 0, p.stderr
    assert "held-out NRMSE" in p.stdout and (tmp_path / "fit.png").stat().st_size > 0
    cfg = flexjoint.Config.load(str(tmp_path / "plant.toml"), [])
    assert abs(cfg.data["plant"]["K"] / TRUE["K"] - 1) < 0.03
    assert cfg.data["controller"]["parameter_ranges"]["K"][0] <= TRUE["K"]
    # a bad log: exit 2, one line, nothing written
    bad = tmp_path / "bad.csv"
    bad.write_text("t,u,q1\n0,1,0\n0.001,1,0\n", encoding="utf-8")
    p = _run(["bad.csv", "--out", "bad.toml"], tmp_path)
    assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1 and "Traceback" not in p.stderr
    assert not (tmp_path / "bad.toml").exists()
    p = _run(["nope.csv"], tmp_path)
    assert p.returncode == 2 and "no such file" in p.stderr


# --- output error through the core's plant (issue 22 item 2: the refinement) --------------------------

@pytest.fixture(scope="module")
def k400_log():
    # I = 0.8, J = 0.4, K = 400, Mgl = 8 with friction: the equation-error fit alone is biased here
    # (I -57 %, K -41 % with the default bandwidth on the 60 s log, docs/identification.md)
    return L.make_log(L.ISSUE, duration=20.0, seed=1, amp=2.0, f_hi=15.0)


def test_output_error_recovers_the_k400_plant(k400_log):
    r = identify(k400_log)
    assert r.method == "output-error"
    for k in ("I", "J", "K", "Mgl"):
        assert abs(r.params[k] / L.ISSUE[k] - 1) < 0.03, (k, r.params[k])
    # (held-out NRMSE 2.0 % here: the generator's tanh Coulomb law creeps where the core's sticks;
    # on the core's own plant below, <= 2 % is asserted)
    assert r.nrmse <= 0.03
    assert "method: output-error" in r.summary() and 'method = output-error' in r.to_toml()
    ee = identify(k400_log, method="equation-error")
    assert ee.method == "equation-error" and "method: equation-error" in ee.summary()


def test_output_error_recovers_coulomb_friction_of_the_core_plant():
    truth = dict(L.ISSUE, Fc=0.3)
    r = identify(core_log(truth, 20.0, 4))
    assert r.method == "output-error"
    assert abs(r.params["Fc"] / truth["Fc"] - 1) < 0.2, r.params["Fc"]
    lo, hi = r.interval("Fc")
    assert hi - lo < 0.4 * truth["Fc"]
    assert r.nrmse <= 0.02

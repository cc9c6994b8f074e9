"""flexjoint evaluate (issue 21 item 5): the figures of a run checked against an independent recomputation from
its trajectories, the loop checked against the core's plant and controller replayed offline, lost-link
detection on a controller known to diverge, ok / MISS marks, the command's exit codes."""
from __future__ import annotations

import math
import os
import subprocess
import sys

import numpy as np
import pytest
from scipy import signal

from flexjoint import Controller, simulate_plant
from flexjoint.config import Config, ConfigError
from flexjoint.designer import rules
from flexjoint.report import evaluate as ev

K4000 = ev.FAMILY["K4000"]
PAPER = ev.FAMILY["paper"]
SHORT = ev.Scenario("short move", "moves", idle=0.2, dwell=1.0)


@pytest.fixture(scope="module")
def lqg_run():
    cfg, _ = ev.controller_config("lqg", K4000)
    return cfg, ev.run_one(cfg, K4000, SHORT, K4000.params, keep=True, controller="lqg")


def test_figures_match_an_independent_recomputation(lqg_run):
    cfg, r = lqg_run
    limit = K4000.torque_limit
    # the reference, independently of the core's trajectory generator: the degree-9 move whose duration is the
    # designer's own bisection on the nominal inverse dynamics (50 % of the limit)
    T = rules.fastest_move(K4000.I, K4000.J, K4000.K, K4000.Mgl, 0.5 * limit)
    assert T == pytest.approx(1.12, abs=0.01)   # docs/design.md: K = 4000, T_move 1.12 s
    t = r.t
    yd = rules.poly9(0.0, 1.0, T, t - SHORT.idle)
    e = r.x[:, 0] - yd[:, 0]
    moving = (t >= SHORT.idle) & (t < SHORT.idle + T)
    rest = t >= SHORT.idle + T + 0.5
    # the two move durations differ by the bisections' tolerances: the references by at most v_peak |dT|
    assert np.max(np.abs(e - r.e)) < 1e-5
    assert r.max_e_move == pytest.approx(np.max(np.abs(e[moving])), abs=2e-5)
    assert r.residual == pytest.approx(np.max(np.abs(e[rest])), abs=2e-5)
    sos = signal.butter(2, 20.0 / (2 * math.pi), fs=1000.0, output="sos")
    hf = r.u - signal.sosfiltfilt(sos, r.u)
    assert r.u_hf_pct == pytest.approx(100 * np.sqrt(np.mean(hf[rest] ** 2)) / limit, rel=1e-9)
    assert r.saturated == int(np.sum(np.abs(r.u[t >= 0.5]) >= limit * (1 - 1e-9)))
    assert not r.lost and r.faults == 0 and r.nonfinite == 0
    # lqg with the exact model holds this move (a figure of the table: 4.6e-3 rad, residual 1.2e-4)
    assert r.max_e_move < ev.TARGET_MOVE and r.residual < ev.TARGET_RESIDUAL


def test_the_loop_is_the_core_plant_and_controller_with_two_samples_of_delay(lqg_run):
    """Replayed offline: the recorded u through a fresh core plant gives the recorded states bit for bit, and the
    controller fed that plant's readings two samples late (one from plant.measurement_delay = 1, one from the
    loop) gives the recorded u bit for bit."""
    cfg, r = lqg_run
    pcfg = ev._plant_config(cfg, K4000.params, {}, ev.LAG, ev.DELAY, 1)
    assert pcfg["plant"]["measurement_delay"] == 1 and pcfg["plant"]["torque_lag"] == ev.LAG
    run = simulate_plant(pcfg, r.u)
    assert np.array_equal(run.x, r.x)
    y = np.concatenate([[0.0], run.y[:-1]])          # the loop's reading at k: the plant's y of sample k - 1
    ref = ev.scenario(SHORT, K4000)["ref"]
    with Controller(cfg) as c:
        u = [c.step(y[k], *ref[k]) for k in range(len(y))]
    assert np.array_equal(np.array(u), r.u)


def test_theta_on_a_bound_against_the_traces():
    """The share of samples (every 10th) with a theta_hat component on its bound, recomputed from the
    estimates; on the horizontal joint (Mgl = 0) theta2 = theta3 = 0 have a point range: fixed, never counted."""
    plant = ev.FAMILY["horizontal"]
    cfg, _ = ev.controller_config("aof", plant)
    r = ev.run_one(cfg, plant, SHORT, plant.params, keep=True, controller="aof")
    lo, hi = ev._theta_bounds(cfg)
    assert np.sum(hi > lo) == 2
    th = r.theta_hat[::10][:, hi > lo]
    tol = 1e-9 * np.maximum(np.abs(hi[hi > lo]), 1e-12)
    on = np.any((th <= lo[hi > lo] + tol) | (th >= hi[hi > lo] - tol), axis=1)
    assert r.on_bound_pct == pytest.approx(100 * np.mean(on), abs=1e-9)
    assert r.on_bound_pct < 100.0


def test_lost_link_is_detected_on_a_diverging_controller():
    """The paper's printed ADSC gains (the configuration defaults) diverge (README: at t = 0.7 s on the sine)."""
    r = ev.run_one(Config(), PAPER, SHORT, PAPER.params, keep=True, controller="printed adsc")
    assert r.lost
    e = r.x[:, 0] - ev.scenario(SHORT, PAPER)["ref"][:, 0]
    # independently: the recorded states leave 0.5 rad of the reference, or are not finite
    assert (not np.all(np.isfinite(e))) or np.nanmax(np.abs(e)) > ev.LOST_LINK
    assert math.isinf(r.max_e_move) or r.max_e_move > ev.LOST_LINK


def test_the_table_marks_ok_and_miss():
    tab = ev.evaluate([ev.BASELINE, {"plant": {"x0": [0.0, 0.0, 0.0, 0.0]}}], plants=["paper"],
                      scenarios=["move idle 0 s"], quick=True, mujoco=False, corners=0)
    assert {(r.controller, r.point) for r in tab.runs} == {("lqg", "nominal"), ("config", "nominal")}
    bad = tab.row("paper", "config", "move idle 0 s").cells()
    assert bad["lost"] == "1/1 MISS"
    assert bad["max_e_move"].endswith("MISS")
    good = tab.row("paper", "lqg", "move idle 0 s").cells()
    assert good["lost"] == "0/1 ok" and good["faults"] == "0 ok"
    assert good["max_e_move"].endswith(" ok"), good        # 7.9e-3 rad <= 0.01
    assert good["ratio"] == "1"                             # itself; no target without friction
    assert any("config / move idle 0 s / core: lost" in m for m in tab.misses)
    md = tab.to_markdown()
    assert "| config | move idle 0 s | core | 1 | 1/1 MISS |" in md
    assert ev._mark(0.0123, 0.01) == "0.0123 MISS" and ev._mark(0.01, 0.01) == "0.01 ok"
    assert ev._mark(math.nan, 0.01) == "-" and ev._mark(0.5, None) == "0.5"
    lines = tab.to_csv().splitlines()
    assert len(lines) == 3 and lines[0].startswith("plant,controller,scenario,point,simulator,lost")
    again = ev.Table.from_csv(tab.to_csv()).to_markdown()      # the CSV holds the table (floats as repr)
    assert [x for x in again.splitlines() if x.startswith("| ")] == [x for x in md.splitlines() if x.startswith("| ")]


def test_bad_input_is_a_config_error():
    with pytest.raises(ConfigError, match="unknown controller 'pid'"):
        ev.evaluate(["pid"])
    with pytest.raises(ConfigError, match="plant 'K40' is not in the family"):
        ev.evaluate(["lqg"], plants=["K40"])
    with pytest.raises(ConfigError, match="unknown scenario"):
        ev.evaluate(["lqg"], scenarios=["move idle 5 s"], quick=True)
    with pytest.raises(ConfigError, match="unknown controller"):
        ev.controller_config("pid", PAPER)


def test_mujoco_agrees_with_the_core_plant_on_a_friction_free_move(lqg_run):
    pytest.importorskip("mujoco")
    cfg, r = lqg_run
    m = ev.run_one(cfg, K4000, SHORT, K4000.params, simulator="mujoco", keep=True, controller="lqg")
    assert not m.lost and m.faults == 0
    # different noise streams, the same model: the figures agree within the noise's share (measured 2-5 %)
    assert m.max_e_move == pytest.approx(r.max_e_move, rel=0.1)
    assert np.max(np.abs(m.x[:, 0] - r.x[:, 0])) < 1e-3


def _cli(*args, cwd):
    env = dict(os.environ)
    return subprocess.run([sys.executable, "-m", "flexjoint", "evaluate", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=300)


def test_cli_writes_the_table_and_exits_2_on_bad_input(tmp_path):
    p = _cli("--plant", "K4000", "--controller", "lqg", "--scenario", "move idle 0 s", "--quick", "--no-mujoco",
             "--out", "t.md", "--csv", "t.csv", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    md = (tmp_path / "t.md").read_text()
    assert "| lqg | move idle 0 s | core | 3 | 0/3 ok |" in md
    assert md.startswith("`flexjoint evaluate --plant K4000")
    assert len((tmp_path / "t.csv").read_text().splitlines()) == 4
    # (the corpus, python/tests/corpus/evaluate/, has a case for each option)
    for args, msg in ((("--controller", "pid"), "--controller 'pid': unknown"),
                      (("no_such_file.toml",), "no_such_file.toml")):
        p = _cli(*args, cwd=tmp_path)
        assert p.returncode == 2, (args, p.stderr)
        assert len(p.stderr.strip().splitlines()) == 1 and msg in p.stderr, (args, p.stderr)
        assert "Traceback" not in p.stderr

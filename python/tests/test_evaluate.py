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


# ---- the infeasible-command scenario and the lag / delay scenarios --------------------------------------------
def test_recovery_time_against_a_hand_made_trace():
    """recovery_time: the time from the move's end until |e| stays within 0.01 rad, on a trace whose answer is
    known in closed form: e = 0.5 exp(-(t - t_end) / tau) crosses 0.01 at tau ln 50; a later excursion out of
    the band moves the answer to the excursion's end; a trace that ends outside never recovers."""
    dt = 1e-3
    t = np.arange(0, 12000) * dt
    t_end, tau = 2.0, 0.4
    e = np.where(t < t_end, 0.3 * np.sin(7 * t), 0.5 * np.exp(-(t - t_end) / tau))
    want = tau * math.log(50.0)                        # 1.5648 s
    got = ev.recovery_time(t, e, t_end)
    assert got == pytest.approx(want, abs=dt)
    assert got <= ev.RECOVERY_TIME
    # the error before t_end does not count; a negative error counts by its size
    assert ev.recovery_time(t, -e, t_end) == pytest.approx(want, abs=dt)
    # an excursion to -0.02 rad over [5.0, 5.1) s: |e| stays within only from 5.1 s (3.1 s: over the target)
    e2 = e.copy()
    e2[(t >= 5.0) & (t < 5.1)] = -0.02
    assert ev.recovery_time(t, e2, t_end) == pytest.approx(3.1, abs=dt)
    assert ev._mark(ev.recovery_time(t, e2, t_end), ev.RECOVERY_TIME).endswith("MISS")
    # within from t_end on: 0; outside at the last sample, or not finite there: never (inf)
    assert ev.recovery_time(t, np.full_like(t, 0.005), t_end) == 0.0
    e3 = e.copy()
    e3[-1] = 0.011
    assert math.isinf(ev.recovery_time(t, e3, t_end))
    e4 = e.copy()
    e4[-50:] = np.nan
    assert math.isinf(ev.recovery_time(t, e4, t_end))
    # a run of samples exactly at the tolerance is within
    assert ev.recovery_time(t, np.where(t < 3.0, 1.0, 0.01), t_end) == pytest.approx(1.0, abs=dt)


@pytest.mark.parametrize("name", list(ev.FAMILY))
def test_the_infeasible_move_needs_several_times_the_limit(name):
    """The move's duration is the generator's fastest profile for INFEASIBLE x the limit: the generator's own
    torque check (feasibility "error") refuses it at the plant's limit, and, independently of the core, the
    nominal inverse dynamics of the degree-9 move (designer.rules) needs ~7.5x the limit."""
    from flexjoint.trajectory import Trajectory
    plant = ev.FAMILY[name]
    (T,) = ev.infeasible_duration(plant)
    with pytest.raises(ConfigError, match="torque"):
        Trajectory([1.0], durations=[T], torque_limit=plant.torque_limit, plant=plant.params, feasibility="error")
    tt = np.linspace(0.0, T, 2001)
    peak = np.max(np.abs(rules.inverse_dynamics(plant.I, plant.J, plant.K, plant.Mgl, rules.poly9(0.0, 1.0, T, tt))))
    assert 5.0 <= peak / plant.torque_limit <= 10.0
    assert peak / plant.torque_limit == pytest.approx(ev.INFEASIBLE, rel=0.01)
    assert T < rules.fastest_move(plant.I, plant.J, plant.K, plant.Mgl, plant.torque_limit)
    # the scenario's reference is that move (feasibility off), then the hold
    ref = ev.scenario(ev.SCENARIOS["infeasible"], plant)
    (m,) = ref["moves"]
    assert m["duration"] == pytest.approx(T, rel=1e-9) and m["start_time"] == pytest.approx(3.0)
    assert m["peak_torque"] / plant.torque_limit == pytest.approx(ev.INFEASIBLE, rel=0.01)
    assert ref["t"][-1] >= 3.0 + T + ev.INFEASIBLE_HOLD - 1e-3
    assert np.array_equal(ref["window"], (ref["t"] >= 3.0) & (ref["t"] < 3.0 + T + ev.RECOVERY_TIME))


def test_infeasible_run_figures_match_the_traces():
    """lqg (exact model) on the paper plant under the infeasible command: saturated during the move, the error
    back within 0.01 rad well within 3 s; the figures recomputed from the recorded e and u."""
    plant = PAPER
    sc = ev.SCENARIOS["infeasible"]
    cfg, _ = ev.controller_config("lqg", plant)
    r = ev.run_one(cfg, plant, sc, plant.params, keep=True, controller="lqg")
    (m,) = ev.scenario(sc, plant)["moves"]
    a, b = m["start_time"], m["start_time"] + m["duration"]
    t, e, u = r.t, r.e, r.u
    sat = np.abs(u) >= plant.torque_limit * (1 - 1e-9)
    inside = (t >= a) & (t < b + ev.RECOVERY_TIME)
    assert r.saturated == int(np.sum(sat[t >= 0.5])) and r.saturated > 100      # the command saturates
    assert r.sat_outside == int(np.sum(sat & (t >= 0.5) & ~inside)) == 0
    out = np.abs(e) > 0.01
    last_out = t[np.flatnonzero(out & (t >= b))[-1]]
    assert r.recovery == pytest.approx(last_out + 1e-3 - b, abs=1e-9)
    assert 0.0 < r.recovery <= ev.RECOVERY_TIME
    assert r.max_e_move == pytest.approx(np.max(np.abs(e[(t >= a) & (t < b)])), rel=1e-12)
    assert r.max_e_move > ev.LOST_LINK > np.max(np.abs(e[~inside]))               # the move's error is not a lost link
    assert not r.lost and r.faults == 0 and r.nonfinite == 0 and not r.engaged_end
    assert r.peak_torque_x == pytest.approx(ev.INFEASIBLE, rel=0.01)


@pytest.mark.parametrize("name, lag, delay", [("move idle 3 s delay 2 only", 0.0, 2),
                                              ("move idle 3 s lag 1 ms only", 1e-3, 1)])
def test_lag_and_delay_scenarios_set_the_plant(name, lag, delay):
    """The lag / delay scenarios run the plant with their own torque lag and delay (the loop adds one sample):
    replayed offline with that plant and the controller fed readings `delay` samples late, bit for bit."""
    sc = ev.SCENARIOS[name]
    assert (sc.lag, sc.delay, sc.nominal_only) == (lag, delay, True)
    cfg, _ = ev.controller_config("lqg", K4000)
    r = ev.run_one(cfg, K4000, sc, K4000.params, keep=True, controller="lqg")
    pcfg = ev._plant_config(cfg, K4000.params, {}, lag, delay, 1)
    assert pcfg["plant"]["torque_lag"] == lag and pcfg["plant"]["measurement_delay"] == delay - 1
    run = simulate_plant(pcfg, r.u)
    assert np.array_equal(run.x, r.x)
    other = simulate_plant(ev._plant_config(cfg, K4000.params, {}, ev.LAG, ev.DELAY, 1), r.u)
    # the default lag (1 ms) would give other states, the default delay (2) other readings
    assert np.array_equal(other.x, r.x) == (lag == ev.LAG)
    assert np.array_equal(other.y, run.y) == (delay == ev.DELAY and lag == ev.LAG)
    y = np.concatenate([[0.0], run.y[:-1]])
    ref = ev.scenario(sc, K4000)["ref"]
    with Controller(cfg) as c:
        u = [c.step(y[k], *ref[k]) for k in range(len(y))]
    assert np.array_equal(np.array(u), r.u)


def test_supervisor_engaged_counts_the_controllers_flag():
    """engaged / engaged_end: samples with the reduced_bandwidth flag, recomputed by replaying the controller on
    the run's readings (lqg with K 20 % low under the infeasible command on the paper plant: its saturation
    supervisor is still on a reduced rung at the end; the issue's "no supervisor latches")."""
    from flexjoint import _lib
    sc = ev.SCENARIOS["infeasible"]
    cfg, _ = ev.controller_config("lqg-K-20%", PAPER)
    r = ev.run_one(cfg, PAPER, sc, PAPER.params, keep=True, controller="lqg-K-20%")
    run = simulate_plant(ev._plant_config(cfg, PAPER.params, {}, ev.LAG, ev.DELAY, 1), r.u)
    y = np.concatenate([[0.0], run.y[:-1]])
    ref = ev.scenario(sc, PAPER)["ref"]
    flags = []
    with Controller(cfg) as c:
        for k in range(len(y)):
            c.step(y[k], *ref[k])
            flags.append(c.flags)
    on = (np.array(flags) & _lib.FLAG_REDUCED_BANDWIDTH) != 0
    assert r.engaged == int(on.sum()) > 0
    assert r.engaged_end == bool(on[-1])


def test_cli_infeasible_row(tmp_path):
    p = _cli("--plant", "paper", "--controller", "lqg", "--scenario", "infeasible", "--quick", "--no-mujoco",
             "--out", "t.md", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    md = (tmp_path / "t.md").read_text()
    assert "### paper: infeasible command" in md
    row = next(x for x in md.splitlines() if x.startswith("| lqg | infeasible | core |"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[3:7] == ["3", "7.5", "0/3 ok", "0 ok"] and int(cells[7].replace(",", "")) > 0, row
    assert cells[8] == "0 ok" and cells[10].endswith(" ok") and cells[12] == "0/3 ok", row
    p = _cli("--mujoco-plant", "K40", cwd=tmp_path)
    assert p.returncode == 2 and "--mujoco-plant 'K40' is not in the family" in p.stderr
    assert len(p.stderr.strip().splitlines()) == 1


def test_both_lag_and_delay_is_the_default_run():
    """The 'lag 1 ms, delay 2' variant is every other scenario's plant (LAG, DELAY): the same run as 'sine' at the
    nominal plant, bit for bit; the 'neither' variant differs."""
    cfg, _ = ev.controller_config("lqg", PAPER)
    a = ev.run_one(cfg, PAPER, ev.SCENARIOS["sine"], PAPER.params, keep=True)
    b = ev.run_one(cfg, PAPER, ev.SCENARIOS["sine lag 1 ms, delay 2"], PAPER.params, keep=True)
    c = ev.run_one(cfg, PAPER, ev.SCENARIOS["sine no lag, delay 1"], PAPER.params, keep=True)
    assert np.array_equal(a.u, b.u) and np.array_equal(a.x, b.x)
    assert not np.array_equal(a.u, c.u)
    # one sample less delay on y_d = sin t: about 1 ms x |y_d'| = 1e-3 rad less error (measured 2.06e-3 / 1.08e-3)
    assert c.max_e_after3 < a.max_e_after3 - 5e-4


def test_lag_delay_summary_lists_the_four_variants():
    runs = []
    for name, _, _ in ev.LAG_DELAY:
        for prefix, attr in (("sine", "max_e_after3"), ("move idle 3 s", "max_e_move")):
            kw = {f: 0 for f in ("faults", "nonfinite", "rejected", "saturated")}
            r = ev.RunResult(plant="paper", controller="lqg", scenario=f"{prefix} {name}", point="nominal",
                             simulator="core", lost=False, max_e_move=math.nan, residual=2e-4, u_hf_pct=0.1,
                             max_e_after3=math.nan, on_bound_pct=math.nan, seconds=0.0, **kw)
            setattr(r, attr, {"lag 1 ms only": 0.002, "delay 2 only": 0.003, "no lag, delay 1": 0.001,
                              "lag 1 ms, delay 2": 0.004}[name])
            runs.append(r)
    tab = ev.Table(rows=[], runs=runs, sources={}, seconds=0.0, quick=False)
    lines = tab.lag_delay_lines()
    assert lines[0].startswith("### torque lag and measurement delay apart")
    assert lines[4] == ("| paper | lqg | core | 0.001 | 0.002 | 0.003 | 0.004 | 0.001 / 0.0002 | 0.002 / 0.0002 | "
                        "0.003 / 0.0002 | 0.004 / 0.0002 |")
    assert ev.Table(rows=[], runs=runs[:0], sources={}, seconds=0.0, quick=False).lag_delay_lines() == []


def test_infeasible_command_on_mujoco_recovers_without_a_latch():
    """Issue 21's property with the plant simulated independently of the core (MuJoCo): design's aof on the paper
    plant under the infeasible command saturates, comes back within 0.01 rad within 3 s (measured 1.45 s; core
    1.46 s) and leaves no supervisor engaged; the core's plant gives the same verdicts."""
    pytest.importorskip("mujoco")
    sc = ev.SCENARIOS["infeasible"]
    cfg, _ = ev.controller_config("aof", PAPER)
    m = ev.run_one(cfg, PAPER, sc, PAPER.params, simulator="mujoco", controller="aof")
    c = ev.run_one(cfg, PAPER, sc, PAPER.params, controller="aof")
    for r in (m, c):
        assert not r.lost and r.faults == 0 and r.nonfinite == 0
        assert r.saturated > 100 and r.sat_outside == 0
        assert r.recovery <= ev.RECOVERY_TIME and not r.engaged_end
    assert m.recovery == pytest.approx(c.recovery, abs=0.2)


def test_quick_leaves_out_the_lag_delay_scenarios_unless_named(monkeypatch):
    seen = []

    def fake(cfg, plant, sc, truth, *, simulator="core", controller="", point="nominal", keep=False, **kw):
        seen.append((sc.name, point, simulator))
        return ev.RunResult(plant=plant.name, controller=controller, scenario=sc.name, point=point,
                            simulator=simulator, lost=False, faults=0, nonfinite=0, rejected=0, saturated=0,
                            max_e_move=0.0, residual=0.0, u_hf_pct=0.0, max_e_after3=0.0, on_bound_pct=0.0,
                            seconds=0.0)
    monkeypatch.setattr(ev, "run_one", fake)
    ev.evaluate(["lqg"], plants=["paper"], quick=True, mujoco=False)
    names = set(s for s, _, _ in seen)
    assert "infeasible" in names and not any(ev.QUICK_SCENARIOS[n].nominal_only for n in names)
    assert sum(1 for s, _, _ in seen if s == "infeasible") == 3          # the nominal and the 2 quick corners
    seen.clear()
    ev.evaluate(["lqg"], plants=["paper"], quick=True, mujoco=True, scenarios=["sine delay 2 only"])
    assert seen == [("sine delay 2 only", "nominal", "core"), ("sine delay 2 only", "nominal", "mujoco")]
    seen.clear()
    ev.evaluate(["lqg"], plants=["paper"], mujoco=False, scenarios=["infeasible", "move idle 3 s no lag, delay 1"])
    assert len(seen) == 17 + 1

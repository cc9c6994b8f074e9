"""Issue 22's chain: `flexjoint.design(..., parameter_ranges=...)` (a per-parameter box, e.g. identify's 95 %
intervals, instead of +-uncertainty), `design --plant plant.toml` using the file's [controller]
parameter_ranges, and a reduced excite -> independent rig -> identify -> design -> closed loop on the true
plant (tools/chain_e2e.py is the full measurement, docs/identification.md "End to end")."""
from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

import flexjoint
from flexjoint.config import theta_bounds_from_ranges
from flexjoint.designer import check, rules

K4000 = (0.8, 0.4, 4000.0, 8.0)
HORIZONTAL = (0.05, 0.02, 20.0, 0.0)
ROOT = Path(__file__).resolve().parents[2]


def _box(p, rel):
    """A per-parameter box around p with the relative half-widths rel (lo and hi differ on purpose)."""
    return {k: [v * (1 - r), v * (1 + 1.5 * r)] for (k, v), r in zip(zip(("I", "J", "K", "Mgl"), p), rel)}


def _cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "flexjoint", *args], capture_output=True, text=True,
                          env=dict(os.environ), cwd=cwd, timeout=900)


# ---- the uncertainty path is today's -----------------------------------------------------------------------
def test_uncertainty_path_is_unchanged():
    """design(..., uncertainty=u) as before parameter_ranges existed: the default is 0.3 exactly, and the
    figures of K = 4000 and the paper plant are those of main ab8a06a (printed with repr there) with the dob
    rule of branch dobrule (w_c 0.7 w_rmin and its damping at K = 4000; the rest as on ab8a06a)."""
    a = flexjoint.design(*K4000, check=False)
    b = flexjoint.design(*K4000, uncertainty=0.3, check=False)
    assert a.to_toml() == b.to_toml()
    c = a.config.data["controller"]
    assert c["dob"]["bandwidth"] == 46.16346053706758
    assert c["dob"]["observer_bandwidth"] == 21.982600255746465
    assert c["dob"]["damping"] == 0.101884765625
    assert c["max_measurement_step"] == 0.01564051543601635
    assert (a.scales["resonance_min"], a.scales["resonance_max"]) == (65.9478007672394, 227.45261897272368)
    assert c["parameter_ranges"] == rules.box(*K4000, 0.3)
    p = flexjoint.design(1.0, 1.0, 40.0, 5.0, uncertainty=0.3, check=False)
    assert p.kind == "aof"
    assert p.config.data["controller"]["max_measurement_step"] == 0.013791591503314387
    assert (p.scales["resonance_min"], p.scales["resonance_max"]) == (4.81614641307647, 16.61079068999844)
    assert "+-30 % box" in p.reasons[0]


def test_the_symmetric_box_as_ranges_gives_the_same_gains():
    """parameter_ranges = nominal x (1 -+ u) is the uncertainty box: the same kind, gains and scales (the
    reasons say which box; the check's random points are drawn differently)."""
    for p, lim in ((K4000, 20.0), (HORIZONTAL, 2.0)):
        for u in (0.3, 0.1):
            a = flexjoint.design(*p, uncertainty=u, torque_limit=lim, check=False)
            b = flexjoint.design(*p, parameter_ranges=rules.box(*p, u), torque_limit=lim, check=False)
            assert a.kind == b.kind
            assert a.config.data["controller"] == b.config.data["controller"]
            assert a.scales == b.scales
            assert "box of parameter_ranges" in b.reasons[0]


# ---- the per-parameter box is used everywhere ----------------------------------------------------------------
def test_the_box_sets_the_resonances_the_theta_box_and_the_check_points():
    p = K4000
    rng = _box(p, (0.02, 0.05, 0.03, 0.01))
    d = flexjoint.design(*p, parameter_ranges=rng, check=False)
    c = d.config.data["controller"]
    assert c["parameter_ranges"] == rng
    # the resonances from the library's theta box (fj_theta_box), not from the rules' own arithmetic
    th = theta_bounds_from_ranges(rng)
    assert d.scales["resonance_min"] == pytest.approx(math.sqrt(th[0][0] / th[3][1]), rel=1e-12)
    assert d.scales["resonance_max"] == pytest.approx(math.sqrt(th[0][1] / th[3][0]), rel=1e-12)
    # narrower than +-30 %: a higher w_rmin, the dob's rule follows it (w_c = the rule's ratio x w_rmin)
    assert d.scales["resonance_min"] > flexjoint.design(*p, check=False).scales["resonance_min"]
    assert d.scales["dob_feedback_ratio"] in rules.DOB_FEEDBACK_RATIOS
    assert c["dob"]["bandwidth"] == pytest.approx(d.scales["dob_feedback_ratio"] * d.scales["resonance_min"])
    # the check's points: the nominal, the 16 corners of this box, random points inside it
    pts = check._points(*p, None, 8, 1, rng)
    assert len(pts) == 1 + 16 + 8
    corners = {tuple(q.values()) for label, q in pts if label.startswith("corner")}
    assert corners == {(i, j, k, m) for i in rng["I"] for j in rng["J"] for k in rng["K"] for m in rng["Mgl"]}
    for label, q in pts:
        for k, v in q.items():
            assert rng[k][0] <= v <= rng[k][1], (label, k)
    # the label says which end: "corner -+--" = I lo, J hi, K lo, Mgl lo
    q = dict(pts)["corner -+--"]
    assert (q["I"], q["J"], q["K"], q["Mgl"]) == (rng["I"][0], rng["J"][1], rng["K"][0], rng["Mgl"][0])


@pytest.mark.parametrize("ranges, words", [
    ({"I": [0.81, 0.9], "J": [0.39, 0.41], "K": [3900, 4100], "Mgl": [7.9, 8.1]},
     "parameter_ranges.I = [0.81, 0.9] must hold the nominal I = 0.8"),
    ({"I": [0.78, 0.82], "J": [0.39, 0.41], "K": [0.0, 4100], "Mgl": [7.9, 8.1]},
     "parameter_ranges.K: lo must be > 0"),
    ({"I": [0.78, 0.82], "J": [0.39, 0.41], "K": [3900, 4100], "Mgl": [-1.0, 8.1]},
     "parameter_ranges.Mgl: lo must be >= 0"),
    ({"I": [0.78, 0.82], "J": [0.39, 0.41], "K": [3900, 4100]}, "parameter_ranges: Mgl is missing"),
    ({"I": [0.78, 0.82], "J": [0.39, 0.41], "K": [3900, 4100], "Mgl": [7.9, 8.1], "D": [0, 1]},
     "parameter_ranges: unknown parameter 'D'"),
    ({"I": [0.78], "J": [0.39, 0.41], "K": [3900, 4100], "Mgl": [7.9, 8.1]}, "parameter_ranges.I must be [lo, hi]"),
    ({"I": [0.78, float("nan")], "J": [0.39, 0.41], "K": [3900, 4100], "Mgl": [7.9, 8.1]},
     "parameter_ranges.I must be [lo, hi] (two finite numbers)"),
    ({"I": "0.78..0.82", "J": [0.39, 0.41], "K": [3900, 4100], "Mgl": [7.9, 8.1]}, "parameter_ranges.I must be"),
    ([0.78, 0.82], "parameter_ranges must be a mapping"),
])
def test_bad_boxes_are_refused_with_their_words(ranges, words):
    with pytest.raises(flexjoint.ConfigError, match=None) as exc:
        flexjoint.design(*K4000, parameter_ranges=ranges, check=False)
    assert words in str(exc.value)


def test_ranges_and_uncertainty_are_exclusive():
    with pytest.raises(flexjoint.ConfigError, match="either uncertainty or parameter_ranges, not both"):
        flexjoint.design(*K4000, uncertainty=0.3, parameter_ranges=rules.box(*K4000, 0.1), check=False)


def _plant_file(path: Path, rng: dict) -> Path:
    path.write_text("[plant]\nI = 0.8\nJ = 0.4\nK = 4000.0\nMgl = 8.0\n\n[controller]\nparameter_ranges = { "
                    + ", ".join(f"{k} = [{v[0]!r}, {v[1]!r}]" for k, v in rng.items()) + " }\n")
    return path


@pytest.mark.slow
def test_design_plant_uses_the_files_ranges_and_uncertainty_overrides(tmp_path):
    """`design --plant plant.toml` takes the file's [controller] parameter_ranges (and says so); an explicit
    --uncertainty overrides them (and says so). The check runs (17 points each: --random-points 0)."""
    rng = _box(K4000, (0.05, 0.05, 0.05, 0.05))
    plant = _plant_file(tmp_path / "plant.toml", rng)
    out = tmp_path / "a.toml"
    r = _cli("design", "--plant", str(plant), "--random-points", "0", "--out", str(out))
    assert r.returncode in (0, 3), r.stderr
    assert "parameter_ranges" in r.stdout.splitlines()[1] and "not +-uncertainty" in r.stdout
    cfg = flexjoint.Config.load(str(out))
    got = cfg.data["controller"]["parameter_ranges"]
    for k in rng:
        assert got[k] == pytest.approx(rng[k], rel=1e-15)
    assert "parameter_ranges" in out.read_text().split("[simulation]")[0]   # the reason is in the file's header
    out2 = tmp_path / "b.toml"
    r = _cli("design", "--plant", str(plant), "--uncertainty", "0.3", "--random-points", "0", "--out", str(out2))
    assert r.returncode in (0, 3), r.stderr
    assert "it overrides" in r.stdout
    got = flexjoint.Config.load(str(out2)).data["controller"]["parameter_ranges"]
    assert got["K"] == pytest.approx([0.7 * 4000.0, 1.3 * 4000.0], rel=1e-15)


def test_design_plant_with_a_bad_box_is_one_line_and_exit_2(tmp_path):
    rng = {"I": [0.81, 0.9], "J": [0.39, 0.41], "K": [3900.0, 4100.0], "Mgl": [7.9, 8.1]}
    plant = _plant_file(tmp_path / "plant.toml", rng)
    r = _cli("design", "--plant", str(plant), "--out", str(tmp_path / "j.toml"))
    assert r.returncode == 2
    assert len(r.stderr.strip().splitlines()) == 1 and "must hold the nominal I = 0.8" in r.stderr
    assert not (tmp_path / "j.toml").exists()


# ---- the reduced chain ---------------------------------------------------------------------------------------
@pytest.mark.slow
def test_reduced_chain_holds_the_link_on_the_true_plant():
    """K = 4000 (I 0.8, J 0.4, Mgl 8, evaluate's friction: motor viscous 0.5, Coulomb 1 N m, link viscous
    0.1) guessed 1.3x too high: a 20 s excite experiment on the guess, played by verification/ident_logs.py's
    rig (not the core) on the truth, identify, design with the identified ranges, then evaluate's "move idle
    3 s" (3 s at rest, the 1 rad move, lag 1 ms, delay 2) on the TRUE plant, the core's plant.
    Bound: issue 21's 0.01 rad. tools/chain_e2e.py measured 0.00445 rad for this loop after the 60 s chain
    (x1.3 and x0.8; design +-30 % at the truth: 0.00473), this 20 s chain 0.00442 (its box holds none of
    I, J, K, Mgl); a loop whose box or gains went wrong misses it (design +-30 % at K = 400's corners: 0.05-0.15 rad, docs/evaluate.md)."""
    sys.path.insert(0, str(ROOT / "tools"))
    import chain_e2e as C
    from flexjoint.report import evaluate as EV
    ch = C.identify_chain("K4000", 1.3, duration=20.0)
    for k in ("I", "J", "K"):
        assert ch.nominal[k] == pytest.approx(ch.truth[k], rel=0.03), k
    d = ch.designs["chain"]
    assert d.config is not None and d.kind == "dob"
    assert d.config.data["controller"]["parameter_ranges"] == ch.ranges
    plant = EV.FAMILY["K4000"]
    r = EV.run_one(d.config, plant, EV.SCENARIOS["move idle 3 s"], plant.params, controller="chain")
    assert not r.lost and r.faults == 0 and r.nonfinite == 0
    assert r.max_e_move <= 0.01, r.max_e_move
    assert r.saturated == 0

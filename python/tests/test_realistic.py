"""Report section "controllers under realistic sensing": qualitative properties of its runs and
that its table is computed from the scenario metrics (short horizon to keep CI fast)."""
import math

import numpy as np
import pytest

import flexjoint

from flexjoint.report import realistic as R


@pytest.fixture(scope="module")
def section():
    configs = R.shipped_configs()
    assert "lqg" in configs and "recommended" in configs
    return R.run_section(duration=4.0, log=lambda s: None, configs=configs)


def test_every_controller_has_every_scenario(section):
    for p in section["controllers"]:
        for name in ("nominal", "disturbance", "payload", "pe", "500hz", "2khz", "corners", "random_interior"):
            assert f"{p}_{name}" in section["scenarios"], (p, name)
        assert section["uncertainty"][p]["corners"]["n"] == 16
        assert section["uncertainty"][p]["random"]["n"] == R.N_RANDOM
    assert "lqg_theta0_other_side" not in section["scenarios"]  # known model: not applicable
    assert "recommended_theta0_other_side" in section["scenarios"]


def test_runs_respect_the_limit_and_never_emit_nan(section):
    for sid, run in section["runs"].items():
        n = int(run["n_valid"])
        u = run["u"][:n]
        assert np.all(np.isfinite(u)), sid
        assert np.abs(u).max() <= 20.0 + 1e-12, sid
        assert section["scenarios"][sid]["nonfinite_u"] == 0


def test_lqg_is_stable_and_tracks_at_nominal(section):
    m = section["scenarios"]["lqg_nominal"]
    assert m["diverged_at"] is None
    assert m["max_abs_error_after"] < 0.01
    for name in ("500hz", "2khz", "disturbance", "pe"):
        assert section["scenarios"][f"lqg_{name}"]["diverged_at"] is None, name


def test_table_rows_come_from_the_metrics(section):
    rows = {(r["scenario"], r["metric"]): r["values"] for r in section["table"]}
    s = section["scenarios"]
    for p in section["controllers"]:
        assert rows[("nominal", "max abs(e) for t >= 2.5 s [rad]")][p] == s[f"{p}_nominal"]["max_abs_error_after"]
        assert rows[("nominal", "u HF RMS over 10..19.5 s [N m]")][p] == s[f"{p}_nominal"]["u_hf_rms"]
        assert rows[("disturbance 0.5 sin 3t", "max abs(e) for t >= 2.5 s [rad]")][p] == \
            s[f"{p}_disturbance"]["max_abs_error_after"]
        c = s[f"{p}_corners"]
        assert rows[("16 corners +-30 %", "corners with max abs(e) <= 0.01 after 5 s, no saturation after 3 s")][p] == \
            f"{c['n_ok']} of 16"
    # a changed metric changes the table
    s["lqg_nominal"]["max_abs_error_after"] = 123.0
    again = {(r["scenario"], r["metric"]): r["values"] for r in R.table_rows(section)}
    assert again[("nominal", "max abs(e) for t >= 2.5 s [rad]")]["lqg"] == 123.0


def test_render_has_one_table_and_no_nan(section, tmp_path):
    text = "\n".join(R.render(section))
    assert text.count("| scenario | metric | target |") == 1
    assert "nan" not in text.lower()
    R.figures(section, tmp_path)
    for name in ("realistic_tradeoff", "realistic_corners"):
        assert (tmp_path / f"{name}.png").stat().st_size > 10_000


def test_corners_and_random_points_are_fixed():
    c = R.corners()
    assert len(c) == 16 and len(set(c)) == 16
    assert all(f in (0.7, 1.3) for corner in c for f in corner)
    a, b = R.random_points(), R.random_points()
    np.testing.assert_array_equal(a, b)
    assert a.shape == (R.N_RANDOM, 4) and np.all((a >= 0.7) & (a <= 1.3))


def test_studies_are_the_shipped_sweep_specs(section):
    """The corner / interior / tradeoff studies run the shipped specs: their constants agree with the
    module's, the corners come in corners() order, and a corner row is the run simulate gives."""
    from flexjoint.sweep import parse_spec
    configs = R.shipped_configs()
    for p in section["controllers"]:
        corners = section["uncertainty"][p]["corners"]
        assert corners["spec"] == f"realistic_corners_{p}"
        assert [tuple(f) for f in corners["factors"]] == [tuple(c) for c in R.corners()]
        interior = R.study_spec("interior", p)
        assert interior["random"]["n"] == R.N_RANDOM and interior["random"]["seed"] == R.RANDOM_SEED
        np.testing.assert_allclose(section["uncertainty"][p]["random"]["factors"], R.random_points(configs[p], p),
                                   rtol=1e-12)
        factors = [pt["factor"] for pt in section["tradeoff"][p]["points"]]
        assert factors == pytest.approx(list(R.SWEEP_FACTORS), rel=1e-9), p
        assert parse_spec(f"realistic_tradeoff_{p}").n_runs == len(R.SWEEP_FACTORS)
    # a corner row of the spec is the run simulate gives for that true plant, by hand: the plant
    # change at t = 0 with the corner's factors, lqg on its nominal model (6 s runs)
    base = configs["lqg"]
    spec = R.study_spec("corners", "lqg", base, 6.0)
    rows = flexjoint.sweep(spec, quiet=True).to_pylist()
    for i in (0, 5, 15):
        cfg = R._variant(base, simulation__duration=6.0)
        cfg["plant_change"] = [{"t": 0.0, **{k: f * base["plant"][k] for k, f in zip(R.PARAMS, R.corners()[i])}}]
        m = R.run_metrics(cfg, 5.0)
        assert (m["diverged_at"] is None) == math.isnan(rows[i]["diverged_at"]), i
        if m["diverged_at"] is None:
            assert rows[i]["max_abs_error"] == m["max_abs_error_after"], i
            assert rows[i]["saturated_samples"] == m["saturated_samples_after_3s"], i

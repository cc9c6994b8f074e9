"""The claims table follows the metrics (a pure function of them)."""
import copy

import pytest

from flexjoint.report.claims import CLAIMS, TOLERANCE, build_claims, judge


def metrics():
    sc = {
        "fig4_observer": {"observer_settling_time_1pct": 3.5, "observer_max_abs_error": [0.5, 0.8, 0.9, 3.0],
                          "observer_max_abs_error_after_1s": [0.1, 0.2, 0.3, 1.0]},
        "fig6_backstepping": {"settling_time_position_0.01": 0.1, "max_abs_velocity_error": 7.2,
                              "u_chatter_rms": 0.5, "max_abs_u_5_10": 2.0},
        "fig7_dsc_paper": {"max_abs_velocity_error": 2.5, "max_abs_u_5_10": 150.0, "diverged_at": None},
        "fig7_dsc_corrected": {"max_abs_velocity_error": 2.0, "max_abs_u_5_10": 2.1},
        "fig8_adsc_paper": {"settling_time_position_0.01": 2.4, "theta_settling_time_10pct": 2.0,
                            "state_estimate_settling_time_5pct": 3.0, "diverged_at": None},
        "fig8_adsc_corrected": {"settling_time_position_0.01": 2.3, "theta_settling_time_10pct": 2.0,
                                "theta_error_final": [0.01] * 4, "state_estimate_settling_time_5pct": 3.0,
                                "max_abs_u_5_10": 2.2},
        "backstepping_param_error": {"max_abs_position_error_second_half": 0.2,
                                     "settling_time_position_0.01": None},
    }
    return {"scenarios": sc, "corrected": {"dsc_tau": 0.01, "adsc_tau": 0.005},
            "physics": {"steady_input_peak": 2.16}}


def verdicts(m):
    return {c["id"]: c["verdict"] for c in build_claims(m)}


def test_every_claim_has_a_row_with_the_schema():
    rows = build_claims(metrics())
    assert [r["id"] for r in rows] == [c["id"] for c in CLAIMS]
    for r in rows:
        assert set(r) >= {"id", "paper", "measured", "unit", "verdict", "why"}
        assert r["verdict"] in ("reproduced", "not reproduced", "not measurable")
        assert r["why"]


def test_verdict_follows_metric():
    m = metrics()
    assert verdicts(m)["observer_tracking_time"] == "reproduced"
    m["scenarios"]["fig4_observer"]["observer_settling_time_1pct"] = 4.0 * (1 + TOLERANCE) + 0.1
    assert verdicts(m)["observer_tracking_time"] == "not reproduced"

    m = metrics()
    assert verdicts(m)["backstepping_velocity_error"] == "reproduced"
    m["scenarios"]["fig6_backstepping"]["max_abs_velocity_error"] = 2.68
    assert verdicts(m)["backstepping_velocity_error"] == "not reproduced"

    m = metrics()
    assert verdicts(m)["dsc_velocity_error"] == "reproduced"
    m["scenarios"]["fig7_dsc_paper"]["diverged_at"] = 8.37  # a divergent run has no such measurement
    v = verdicts(m)
    assert v["dsc_velocity_error"] == "not reproduced" and v["dsc_velocity_ratio"] == "not reproduced"

    m = metrics()
    assert verdicts(m)["backstepping_chatter"] == "reproduced"
    m["scenarios"]["fig6_backstepping"]["u_chatter_rms"] = 0.001
    assert verdicts(m)["backstepping_chatter"] == "not reproduced"

    m = metrics()
    assert verdicts(m)["baselines_fail_without_state"] == "reproduced"
    m["scenarios"]["backstepping_param_error"]["settling_time_position_0.01"] = 1.5
    assert verdicts(m)["baselines_fail_without_state"] == "not reproduced"


def test_claims_do_not_mutate_metrics():
    m = metrics()
    before = copy.deepcopy(m)
    build_claims(m)
    assert m == before


@pytest.mark.parametrize("rule, paper, measured, expected", [
    ("at_most", 4.0, 5.0, "reproduced"), ("at_most", 4.0, 5.01, "not reproduced"),
    ("about", 7.0, 8.75, "reproduced"), ("about", 7.0, 5.0, "not reproduced"),
    ("at_least", 10.0, 7.5, "reproduced"), ("at_least", 10.0, 7.4, "not reproduced"),
    ("at_most", 4.0, None, "not reproduced"), ("not_measurable", None, 1.0, "not measurable"),
])
def test_judge(rule, paper, measured, expected):
    assert judge(rule, paper, measured) == expected

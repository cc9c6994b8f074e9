"""Smoke test of `flexjoint reproduce` on a short horizon, and the physics helper."""
import json
import subprocess
import sys

import pytest

from flexjoint.report.reproduce import steady_input_peak


def test_steady_input_peak_matches_rigid_limit():
    # Rigid joint (K -> infinity): u = (I + J) q'' + Mgl sin q; with Mgl = 0, peak = I + J for sin t.
    assert steady_input_peak(dict(I=1.0, J=1.0, K=1e9, Mgl=0.0)) == pytest.approx(2.0, rel=1e-6)
    # Flexible joint, Mgl = 0: u = (I + J) q'' + J I q''''/K -> peak (I + J) - I J/K
    assert steady_input_peak(dict(I=1.0, J=1.0, K=40.0, Mgl=0.0)) == pytest.approx(2.0 - 1.0 / 40.0, rel=1e-6)


def test_reproduce_short_horizon(tmp_path):
    out = tmp_path / "rep"
    r = subprocess.run([sys.executable, "-m", "flexjoint", "reproduce", "--out", str(out), "--duration", "3"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    for sid in ("fig4_observer", "fig6_backstepping", "fig7_dsc_paper", "fig7_dsc_corrected", "fig8_adsc_paper",
                "fig8_adsc_corrected"):
        assert f"] {sid}:" in r.stdout  # one progress line per scenario
    m = json.loads((out / "metrics.json").read_text())
    assert set(m) >= {"claims", "scenarios", "stability"}
    for c in m["claims"]:
        assert set(c) >= {"id", "paper", "measured", "unit", "verdict", "why"}
    assert m["stability"]["dsc_critical_tau"] and m["stability"]["adsc_critical_tau"]
    assert m["scenarios"]["fig8_adsc_paper"]["diverged_at"] == pytest.approx(0.704, abs=0.01)
    for name in ("fig4_observer", "fig5_observer_error", "fig6_backstepping", "fig7_dsc_paper", "fig7_dsc_corrected",
                 "fig8_adsc_paper", "fig8_adsc_corrected", "fig9_adsc_paper", "fig9_adsc_corrected",
                 "stability_map"):
        assert (out / f"{name}.png").stat().st_size > 10_000, name
    report = (out / "report.md").read_text()
    assert "| claim |" in report and "critical tau" in report and "nan" not in report.lower()

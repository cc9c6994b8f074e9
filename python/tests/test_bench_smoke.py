"""Smoke test of `flexjoint bench --quick` (the harness bench/harness.py of the checkout): every
Python peer runs, the JSON has its keys and the python-control model reproduces flexjoint.simulate.
No timing is asserted (benchmarks are not tests)."""
import importlib.util
import json
import sys
from pathlib import Path

import pytest

pytest.importorskip("control")
pytest.importorskip("scipy")

_HARNESS = Path(__file__).resolve().parents[2] / "bench" / "harness.py"
_spec = importlib.util.spec_from_file_location("flexjoint_bench_harness", _HARNESS)
bench = importlib.util.module_from_spec(_spec)
sys.modules[_spec.name] = bench
_spec.loader.exec_module(bench)


def test_bench_quick_writes_results(tmp_path):
    assert bench.main(["--quick", "--out-dir", str(tmp_path), "--no-cpp"]) == 0
    data = json.loads((tmp_path / "quick.json").read_text())
    for key in ("date", "machine", "software", "build", "scenario", "python", "targets", "quick"):
        assert key in data, key
    assert data["quick"] is True and data["cpp"] is None
    assert data["machine"]["cpu_model"]
    assert {"compiler", "cxx_flags", "build_type", "library"} <= set(data["build"])
    peers = data["python"]["peers"]
    assert set(peers) == {"simulate", "step_u", "numpy", "control", "scipy"}
    for p in peers.values():
        assert p["median_s"] > 0 and p["timings"] >= 1 and p["ratio_to_simulate"] > 0
    checks = data["python"]["checks"]
    assert checks["control_matched"] is True
    assert checks["control_q1_max_abs_diff"] <= 1e-9 * 2.0
    assert checks["step_u_u_max_abs_diff"] == 0.0
    assert checks["numpy_q1_max_abs_diff"] < 1e-9 * 2.0
    assert checks["scipy_q1_max_abs_diff"] < 1e-2  # continuous vs sampled: O(dt)
    md = (tmp_path / "RESULTS.md").read_text()
    assert "flexjoint.simulate" in md and "python-control" in md


def test_control_model_matches_simulate_with_other_gains():
    import numpy as np

    import flexjoint
    cfg = flexjoint.Config({"simulation": {"duration": 1.0},
                            "controller": {"kind": "adsc", "filter_time_constants": [0.006, 0.005, 0.008],
                                           "leakage": 0.01, "theta0": [1.0, 0.1, 4.0, 0.02], "robust_term": 0.05},
                            "reference": {"amplitudes": [1.0, 0.3], "frequencies": [1.0, 2.0],
                                          "phases": [0.0, 0.5]}})
    q1 = bench.run_control(cfg)
    run = flexjoint.simulate(cfg)
    np.testing.assert_allclose(q1, run.x[:, 0], rtol=0, atol=1e-9)


def test_control_model_rejects_what_it_does_not_model():
    import flexjoint
    with pytest.raises(ValueError, match="torque_limit"):
        bench.control_system(flexjoint.Config({"controller": {"torque_limit": 10.0}}))

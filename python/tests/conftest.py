import os
import sys
from pathlib import Path

import pytest

os.environ.setdefault("MPLBACKEND", "Agg")

# The checkout's developer tools (tools/: tune_hardware, tune_recommended) live outside the installed
# package; the tests that check them import them from the repository root (appended, so that it never
# shadows the flexjoint under test). The verification package (NumPy mirrors, continuous-time
# reference) is python/tests/verification, importable as `verification` from here.
ROOT = Path(__file__).resolve().parents[2]
if str(ROOT) not in sys.path:
    sys.path.append(str(ROOT))


def pytest_configure(config):
    config.addinivalue_line("markers", "slow: tens of seconds or more: not in the contributor's fast command "
                            "(bash scripts/test.sh runs -m 'not slow'), run by bash scripts/test.sh --full (CI)")


# The slowest tests (measured with --durations on 2 workers: the first six 2026-12-20, the rest 2026-12-21 on
# main 9314f44 with one cross build beside them), marked here in one list. CI (scripts/test.sh --full) runs
# them; the fast command does not. A prefix ends at "::" + the test's name, or at "::" for a whole file.
SLOW = {
    "test_corpus.py::test_case": "the command-line corpus: ~500 subprocesses, 224 s",
    "test_interrupts.py::": "SIGINT at random moments over every command, 98 s",
    "test_sweep.py::test_resume_after_kill": "three sweeps killed and resumed, 40 s each",
    "test_reference_selfcheck.py::": "the continuous-time reference against the paper's numbers, 100 s",
    "test_vs_reference.py::test_adsc_tau_0_005": "a 20 s DOP853 integration at rtol 1e-10, 94 s",
    "test_reproduce.py::test_reproduce_short_horizon": "the whole reproduction, 70 s",
    # excite's paper experiment (a module fixture, 218 s with its 18 rig runs) and everything that uses it
    "test_excite.py::test_limits_hold_on_every_corner_of_the_box": "excite on the paper plant's box, 218 s",
    "test_excite.py::test_toml_plays_the_same_torque_in_simulate": "the paper experiment (fixture above)",
    "test_excite.py::test_csv_round_trips": "the paper experiment (fixture above)",
    "test_excite.py::test_end_to_end_excite_rig_identify": "the paper experiment (fixture above)",
    "test_excite.py::test_horizontal_joint_does_not_drift": "excite on the horizontal joint's box, 192 s",
    "test_hardening.py::test_sweep_honours_log_every_peak_rss": "a sweep's peak RSS, 44 s",
    "test_sweep.py::test_dask_local_same_table": "a Dask local cluster, 41 s",
    "test_identify.py::test_unmodelled_resonance_is_flagged": "identify on a two-resonance log, 36 s",
    "test_identify.py::test_command_end_to_end": "flexjoint identify as a command, 31 s",
    "test_identify.py::test_output_error_recovers_the_k400_plant": "a K400 log and its fit, 36 s",
    "test_identify.py::test_encoder_offsets_are_estimated": "a fit with encoder offsets, 24 s",
    "test_identify_motor.py::test_motor_angle_alone_recovers_the_k400_plant": "a K400 log and its motor-only fit, "
                                                                              "44 s",
    "test_sweep.py::test_sweep_plot": "a sweep and its figure, 33 s",
    "test_chain.py::test_the_symmetric_box_as_ranges_gives_the_same_gains": "two designs with their checks, 28 s",
    "test_hardening.py::test_check_gains_validates_through_c_first": "check-gains over bad inputs, 22 s",
    "test_docs_site.py::test_gallery_example_runs_and_draws": "the gallery's examples, 5-20 s each (also run by "
                                                            "bash scripts/docs.sh)",
    "test_fmi.py::test_cli_export_fmu": "export-fmu as a command, 19 s",
    "test_design.py::test_impossible_plant_exits_3_with_its_reason": "design's check on an impossible plant, 19 s",
    "test_design.py::test_check_reports_figures_and_the_cli_writes_a_loadable_file": "design as a command, 19 s",
    "test_dob.py::test_committed_fixture_is_what_the_reference_computes": "the dob's NumPy reference, 19 s",
    "test_control.py::test_interconnect_reproduces_simulate": "python-control interconnections, 12-18 s each",
    # the benchmarks are --full's (their build and smoke tests): measured 2026-12-21 on 2 loaded workers
    "test_bench_smoke.py::test_bench_quick_writes_results": "bench --quick, 36 s",
    "test_package_layout.py::test_bench_outside_a_checkout_is_one_line_and_exit_status_2": "a copy of the "
                                                                                        "package and 3 commands, 21 s",
    "test_package_layout.py::test_bench_runs_from_a_checkout": "bench from the checkout, 9 s",
}


def _short_id(nodeid: str) -> str:
    """file.py::name[params] of a node id (the directories cut off, not the "/" inside a parameter id)."""
    path, sep, rest = nodeid.partition("::")
    return path.rsplit("/", 1)[-1] + sep + rest


def pytest_collection_modifyitems(config, items):
    for item in items:
        nodeid = _short_id(item.nodeid)
        if any(nodeid.startswith(prefix) for prefix in SLOW):
            item.add_marker(pytest.mark.slow)


@pytest.fixture(scope="session")
def paper_plant():
    return dict(I=1.0, J=1.0, K=40.0, Mgl=5.0)

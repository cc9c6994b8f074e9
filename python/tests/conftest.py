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


# The slowest tests (measured with --durations on 2 workers, 2026-12-20: together about half of the suite's
# time), marked here in one list. CI (scripts/test.sh --full) runs them; the fast command does not.
SLOW = {
    "test_corpus.py::test_case": "the command-line corpus: ~500 subprocesses, 224 s",
    "test_interrupts.py::": "SIGINT at random moments over every command, 98 s",
    "test_sweep.py::test_resume_after_kill": "three sweeps killed and resumed, 40 s each",
    "test_reference_selfcheck.py::": "the continuous-time reference against the paper's numbers, 100 s",
    "test_vs_reference.py::test_adsc_tau_0_005": "a 20 s DOP853 integration at rtol 1e-10, 94 s",
    "test_reproduce.py::test_reproduce_short_horizon": "the whole reproduction, 70 s",
}


def pytest_collection_modifyitems(config, items):
    for item in items:
        nodeid = item.nodeid.split("/")[-1]
        if any(nodeid.startswith(prefix) for prefix in SLOW):
            item.add_marker(pytest.mark.slow)


@pytest.fixture(scope="session")
def paper_plant():
    return dict(I=1.0, J=1.0, K=40.0, Mgl=5.0)

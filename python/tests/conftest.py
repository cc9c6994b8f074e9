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
    config.addinivalue_line("markers", "slow: long reference integrations (tens of seconds)")


@pytest.fixture(scope="session")
def paper_plant():
    return dict(I=1.0, J=1.0, K=40.0, Mgl=5.0)

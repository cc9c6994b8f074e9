import os

import pytest

os.environ.setdefault("MPLBACKEND", "Agg")


def pytest_configure(config):
    config.addinivalue_line("markers", "slow: long reference integrations (tens of seconds)")


@pytest.fixture(scope="session")
def paper_plant():
    return dict(I=1.0, J=1.0, K=40.0, Mgl=5.0)

"""Shared test fixtures: paths to the bundled and the shared (optional) data."""
import pytest
from datapaths import ROOT, SHARED, SHARED_DATA, TEST_DATA  # noqa: F401


@pytest.fixture
def shared_data():
    """Path to ../shared/data, or skip the test when it is absent."""
    if not SHARED_DATA.is_dir():
        pytest.skip("../shared/data is not present")
    return SHARED_DATA

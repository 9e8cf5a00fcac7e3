"""Fixtures of the integration tests."""
import pytest

from fleetd.config import StationConfig
from fleetd.runtime.station_runtime import StationRuntime


@pytest.fixture
def rt(bus_mesh, tmp_path):
    """A station runtime on the test's bus, its data (users, sessions, the mission) in ``tmp_path``, started."""
    rt = StationRuntime(StationConfig.model_validate({"bus": bus_mesh.config().model_dump(), "data_dir": str(tmp_path)}))
    rt.start()
    yield rt
    rt.close()

"""The algorithm layer never does I/O, reads a clock or imports a transport (DESIGN.md, layers)."""
import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
ALGORITHM_DIRS = ["agents/control", "agents/localisation", "fleetd/coordinator", "fleetd/formation",
                  "fleetd/planning", "fleetd/mapping", "fleetd/perception"]
ALGORITHM_FILES = ["agents/logic/automaton.py", "agents/logic/watchdog.py", "agents/geometry/pose.py", "agents/geometry/geodesy.py",
                   "sim_backends/models/kinematics.py", "sim_backends/models/lidar.py", "fleetd/drone_guidance/survey.py",
                   "fleetd/drone_guidance/escort.py", "fleetd/perception/camera_model.py", "sim_backends/models/drone_dynamics.py",
                   "sim_backends/models/battery.py", "sim_backends/models/autopilot_params.py"]
# Components: stateful, stepped with `now`, still no I/O.
COMPONENT_FILES = ["agents/agent/agent.py", "fleetd/station/station.py", "fleetd/station/mission.py", "fleetd/station/registry.py",
                   "sim_backends/world/world.py", "sim_backends/world/autopilot.py"]
FORBIDDEN = {"zenoh", "fastapi", "uvicorn", "pymavlink", "mavsdk", "asyncio", "socket", "threading", "time",
             "subprocess", "random", "datetime", "agents.transport.bus", "agents.runtime.agent_runtime", "fleetd.runtime.station_runtime"}


def _files():
    for d in ALGORITHM_DIRS:
        yield from sorted((ROOT / d).rglob("*.py"))
    for f in ALGORITHM_FILES + COMPONENT_FILES:
        yield ROOT / f


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
    return names


@pytest.mark.parametrize("path", list(_files()), ids=lambda p: str(p.relative_to(ROOT)))
def test_no_io_or_clock_in_algorithms_and_components(path):
    bad = {n for n in _imports(path) if n in FORBIDDEN or n.split(".")[0] in FORBIDDEN}
    assert not bad, f"{path.relative_to(ROOT)} imports {sorted(bad)}"
    text = path.read_text()
    assert "np.random.default_rng(" not in text and "open(" not in text, "randomness and files come in from outside"
    assert not any(f in text for f in ("imread(", "imwrite(", "VideoCapture(")), "images come in as arrays"


def test_agent_package_does_not_import_station_or_simulator():
    for path in (ROOT / "agents").rglob("*.py"):
        bad = {n for n in _imports(path) if n.split(".")[0] in ("fleetd", "sim_backends", "fastapi", "uvicorn")}
        assert not bad, f"{path.relative_to(ROOT)} imports {sorted(bad)}"


def test_no_module_is_too_long():
    for pkg in ("agents", "fleetd", "sim_backends"):
        for path in (ROOT / pkg).rglob("*.py"):
            n = len(path.read_text().splitlines())
            assert n <= 500, f"{path.relative_to(ROOT)} has {n} lines"

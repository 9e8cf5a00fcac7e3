"""``fleet-sim serve --without ROBOT``: the simulator leaves real robots out of its world, and the
command line names a robot the scenario does not have."""
import subprocess
import sys

import pytest

from sim_backends.config.scenario import load_scenario
from sim_backends.runtime.server import SimServer


def test_the_world_leaves_the_real_robots_out(bus_mesh):
    server = SimServer(load_scenario("default"), bus_mesh.config(), without=("r3",))
    try:
        assert sorted(server.world.robots) == ["r1", "r2", "r4"]
        assert [r.robot_id for r in server.world.truth().robots] == ["r1", "r2", "r4"]
    finally:
        server.close()
    with pytest.raises(ValueError, match="r9"):
        SimServer(load_scenario("default"), bus_mesh.config(), without=("r9",))


def test_serve_names_an_unknown_robot():
    out = subprocess.run([sys.executable, "-m", "sim_backends.cli.main", "serve", "--scenario", "default",
                          "--without", "r9", "--listen", "tcp/127.0.0.1:0"], capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and "r9" in out.stderr and "Traceback" not in out.stderr

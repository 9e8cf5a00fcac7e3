import pytest

from agents.wire.keys import FleetKeys


def test_keys_are_namespaced_by_fleet():
    k = FleetKeys("alpha")
    assert k.robot_state("r1") == "fleet/alpha/robot/r1/state"
    assert k.robot_cmd("r1") == "fleet/alpha/robot/r1/cmd"
    assert k.sim_sensor("r1", "sensors") == "fleet/alpha/sim/robot/r1/sensors"
    assert k.station_heartbeat == "fleet/alpha/station/heartbeat"
    assert k.alive_agent("r2") == "fleet/alpha/alive/agent/r2"
    assert FleetKeys("beta").robot_state("r1") != k.robot_state("r1")


def test_robot_id_is_read_back_from_keys():
    k = FleetKeys("f")
    assert k.robot_id_from(k.robot_state("r7")) == "r7"
    assert k.robot_id_from(k.alive_agent("r8")) == "r8"
    assert k.robot_id_from(k.station_heartbeat) is None


@pytest.mark.parametrize("bad", ["a/b", "a*", "", "x y"])
def test_bad_names_are_refused(bad):
    with pytest.raises(ValueError):
        FleetKeys(bad)


def test_unknown_sensor_is_refused():
    with pytest.raises(ValueError, match="sensors, scan"):
        FleetKeys("f").sim_sensor("r1", "camera")
    with pytest.raises(ValueError, match="sensors, scan"):
        FleetKeys("f").sim_sensor("r1", "odom")     # odometry and GPS come in the batch

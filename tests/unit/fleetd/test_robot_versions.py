"""The robots' builds beside the station's (`fleetd.station.robot_versions`): the same, another
version (a warning, once), another wire schema (refused by name, out of the group)."""
from __future__ import annotations

import pytest

from agents.config.bus import BusConfig
from agents.wire import decode, encode
from agents.wire.agent_info import AgentInfo
from agents.wire.messages import RobotRole
from fleetd.station import Station
from fleetd.station.robot_version_events import RobotIncompatible, RobotVersionDiffers
from tests.unit.fleetd.test_station import CFG, state


def _station(version="0.1.0+aaa"):
    st = Station(CFG, version=version)
    for rid, role in (("r1", RobotRole.LEADER), ("r2", RobotRole.FOLLOWER)):
        st.on_presence(rid, True, 0.0)
        st.on_robot_state(state(rid, 0.0 if rid == "r1" else -2.0, 0.0, role=role), 0.0)
    return st


def test_the_same_version_says_nothing_and_another_warns_once_per_version():
    st = _station()
    st.builds.on_info(AgentInfo(stamp_s=1.0, robot_id="r1", version="0.1.0+aaa"), 1.0)
    assert st.builds.status("r1") == "same" and st.builds.status("r2") == "unknown"
    for t in (2.0, 7.0, 12.0):
        st.builds.on_info(AgentInfo(stamp_s=t, robot_id="r2", version="0.1.0+bbb"), t)
    warned = st.events.of(RobotVersionDiffers)
    assert len(warned) == 1 and warned[0].event.version == "0.1.0+bbb"
    assert st.builds.status("r2") == "differs"
    assert [r.robot_id for r in st.fleet.active()] == ["r1", "r2"]        # it still works


def test_another_wire_schema_is_refused_by_name_and_taken_back_once_compatible():
    st = _station()
    wire = encode(AgentInfo(stamp_s=1.0, robot_id="r2", version="0.3.0")).replace(b'"schema":1', b'"schema":2')
    wire = wire[:-1] + b', "a_field_of_schema_2": [1, 2]}'
    info = decode(wire, AgentInfo)                  # every version reads it: other schema, unknown fields
    assert info.schema_ == 2
    st.builds.on_info(info, 1.0)
    assert st.builds.status("r2") == "incompatible"
    assert [r.robot_id for r in st.fleet.active()] == ["r1"]             # out of the group, never commanded
    refused = st.events.of(RobotIncompatible)
    assert len(refused) == 1 and "wire schema 2" in refused[0].event.summary()
    st.builds.on_info(AgentInfo(stamp_s=2.0, robot_id="r2", version="0.1.0+aaa"), 2.0)
    assert st.builds.status("r2") == "same" and [r.robot_id for r in st.fleet.active()] == ["r1", "r2"]


def test_a_robot_outside_the_membership_is_not_recorded():
    from tests.unit.fleetd.test_station import _fleet_station

    st = _fleet_station(("r1",))
    st.builds.on_info(AgentInfo(stamp_s=1.0, robot_id="r9", version="x"), 1.0)
    assert "r9" not in st.builds.info and "r9" not in st.fleet.robots


def test_a_client_takes_its_routers_access_policy_and_a_router_enforces_it(tmp_path):
    for name in ("ca.pem", "me.pem", "me.key"):
        (tmp_path / name).write_text("x")
    tls = {"root_ca_certificate": str(tmp_path / "ca.pem"), "certificate": str(tmp_path / "me.pem"),
           "private_key": str(tmp_path / "me.key")}
    access = {"robots": ["r1"], "certificate_names": {"r1": "r1@2"}}
    router = BusConfig.model_validate({"mode": "router", "listen": ["tls/0.0.0.0:7447"], "tls": tls, "access": access})
    assert router.secure and router.access.common_name("r1") == "r1@2" and router.access.common_name("sim") == "sim"
    assert BusConfig.model_validate({"mode": "client", "connect": ["tls/10.0.0.1:7447"], "tls": tls}).secure
    with pytest.raises(ValueError, match="enforced by the router"):
        BusConfig.model_validate({"mode": "client", "connect": ["tls/10.0.0.1:7447"], "tls": tls, "access": access})
    with pytest.raises(ValueError, match="share a certificate name"):
        BusConfig.model_validate({"mode": "router", "tls": tls, "access": {"robots": ["r1", "r2"],
                                  "certificate_names": {"r1": "x", "r2": "x"}}})

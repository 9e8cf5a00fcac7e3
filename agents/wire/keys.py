"""Every key expression of the bus, in one place.  All are namespaced by fleet name.

=========================================  ==================  ==========================
key expression                             message             publisher -> subscriber
=========================================  ==================  ==========================
fleet/<f>/robot/<id>/state                 RobotState          agent -> station, agents (*)
fleet/<f>/robot/<id>/cmd                   SlotCommand         station -> agent
fleet/<f>/robot/<id>/rejoin                RejoinRequest       station -> agent (after a fault)
fleet/<f>/robot/<id>/scan                  LidarScan (binary)  agent (leader) -> station
fleet/<f>/robot/<id>/camera_fix            CameraFix           station (map service) -> agent
fleet/<f>/robot/<id>/slam_fix              SlamFix             station (lidar SLAM) -> leader agent
fleet/<f>/group/cmd                        GroupCommand        station -> every agent
fleet/<f>/station/heartbeat                StationHeartbeat    station -> every agent
fleet/<f>/drone/<id>/frame                 CameraFrame (bin.)  drone companion -> station
fleet/<f>/sim/clock                        SimClock            simulator -> all
fleet/<f>/sim/truth                        SimTruth            simulator -> tests, tools
fleet/<f>/sim/collision                    CollisionEvent      simulator -> station, tests
fleet/<f>/sim/robot/<id>/sensors           SensorBatch         simulated robot -> its driver
fleet/<f>/sim/robot/<id>/scan              LidarScan (binary)  simulated robot -> its driver
fleet/<f>/sim/robot/<id>/cmd_vel           VelocityCommand     driver -> simulated robot
=========================================  ==================  ==========================

(*) only agents whose control law reads its neighbours (``tactical_keep``).

Presence is by liveliness tokens: ``fleet/<f>/alive/station``, ``fleet/<f>/alive/agent/<id>``
and ``fleet/<f>/alive/sim``; a token disappears when its process dies or loses the bus.
The ``sim/robot`` keys are what a hardware driver would be: only the simulated driver uses them.
"""
from __future__ import annotations

import re

_NAME = re.compile(r"^[A-Za-z0-9_\-]+$")


def _check(name: str, what: str) -> str:
    if not _NAME.match(name):
        raise ValueError(f"{what} {name!r} must match [A-Za-z0-9_-]+ (it becomes a key expression chunk)")
    return name


class FleetKeys:
    """Key expressions for one fleet."""

    def __init__(self, fleet: str):
        self.fleet = _check(fleet, "fleet name")
        self.root = f"fleet/{fleet}"

    def robot_state(self, robot_id: str = "*") -> str:
        return f"{self.root}/robot/{robot_id}/state"

    def robot_cmd(self, robot_id: str) -> str:
        return f"{self.root}/robot/{_check(robot_id, 'robot id')}/cmd"

    def robot_rejoin(self, robot_id: str) -> str:
        return f"{self.root}/robot/{_check(robot_id, 'robot id')}/rejoin"

    def robot_info(self, robot_id: str = "*") -> str:
        """An agent's build (`AgentInfo`)."""
        return f"{self.root}/robot/{robot_id}/info"

    def robot_scan(self, robot_id: str = "*") -> str:
        return f"{self.root}/robot/{robot_id}/scan"

    def robot_camera_fix(self, robot_id: str = "*") -> str:
        return f"{self.root}/robot/{robot_id if robot_id == '*' else _check(robot_id, 'robot id')}/camera_fix"

    def robot_slam_fix(self, robot_id: str = "*") -> str:
        return f"{self.root}/robot/{robot_id if robot_id == '*' else _check(robot_id, 'robot id')}/slam_fix"

    @property
    def group_cmd(self) -> str:
        return f"{self.root}/group/cmd"

    @property
    def station_heartbeat(self) -> str:
        return f"{self.root}/station/heartbeat"

    def drone_frame(self, drone_id: str = "*") -> str:
        return f"{self.root}/drone/{drone_id}/frame"

    @property
    def sim_clock(self) -> str:
        return f"{self.root}/sim/clock"

    @property
    def sim_truth(self) -> str:
        return f"{self.root}/sim/truth"

    @property
    def sim_collision(self) -> str:
        return f"{self.root}/sim/collision"

    def sim_sensor(self, robot_id: str, sensor: str) -> str:
        """``sensors``: the robot's odometry and GPS of each clock period (`SensorBatch`); ``scan``: its lidar."""
        if sensor not in ("sensors", "scan"):
            raise ValueError(f"unknown sensor {sensor!r}: one of sensors, scan")
        return f"{self.root}/sim/robot/{robot_id}/{sensor}"

    def sim_cmd_vel(self, robot_id: str) -> str:
        return f"{self.root}/sim/robot/{robot_id}/cmd_vel"

    # Presence (liveliness tokens)
    @property
    def alive_station(self) -> str:
        return f"{self.root}/alive/station"

    def alive_agent(self, robot_id: str = "*") -> str:
        return f"{self.root}/alive/agent/{robot_id}"

    @property
    def alive_sim(self) -> str:
        return f"{self.root}/alive/sim"

    @property
    def alive_all(self) -> str:
        return f"{self.root}/alive/**"

    def robot_id_from(self, key_expr: str) -> str | None:
        """The ``<id>`` chunk of a ``.../robot/<id>/...`` or ``alive/agent/<id>`` key."""
        parts = key_expr.split("/")
        for marker in ("robot", "agent"):
            if marker in parts:
                i = parts.index(marker)
                if i + 1 < len(parts):
                    return parts[i + 1]
        return None

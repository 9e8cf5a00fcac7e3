"""Station and agent configs derived from a scenario, for both runtimes and the launcher.

A scenario says what the world and robots are; the station learns only the prior map
(bounds and obstacles present at t=0) and the mission parameters, each agent only its
robot's id, role, start pose and limits.
"""
from __future__ import annotations

from pathlib import Path

from agents.config.bus import BusConfig
from agents.config import AgentConfig, ControlConfig, InitialPose, LimitsConfig, WatchdogConfig
from agents.config.loading import parse_config, set_dotted
from fleetd.config import CameraConfig, StationConfig
from sim_backends.config.scenario import RobotSpec, Scenario


def station_config_for(scenario: Scenario, bus: BusConfig | None = None, clock: str = "sim",
                       api_port: int = 8080, drone_url: str | None = None, speed_factor: float = 1.0,
                       overrides: dict[str, object] | None = None, data_dir: str | None = None,
                       drone_signing_key: str | None = None) -> StationConfig:
    """The station's config for a scenario; ``overrides`` set dotted keys on top
    (``{"mapping.tie.enabled": False}``), checked like a config file's."""
    m = scenario.mission
    prior = scenario.prior_map()
    raw = {
        "clock": clock,
        "planner": m.planner,
        "planning": {"inflate_m": m.planner_inflate_m},
        "bus": (bus or BusConfig()).model_dump(),
        "api": {"port": api_port},
        **({"data_dir": data_dir} if data_dir else {}),
        "fleet": {"robots": [{"id": r.id, "role": r.role.value, "lidar": r.lidar is not None} for r in scenario.robots]},
        "map": {
            "bounds_m": [prior.x_min, prior.y_min, prior.x_max, prior.y_max],
            "origin": scenario.world.origin.model_dump(),
            "obstacles": [{"name": o.name, "polygon_m": [list(v) for v in o.polygon.vertices]} for o in prior.obstacles],
        },
        "mission": {"leader_reference": m.leader_reference, "formation": m.formation, "spacing_m": m.spacing_m,
                    "leader_speed_mps": m.leader_speed_mps,
                    "follower_speed_mps": min(r.limits.v_max_mps for r in scenario.robots),
                    "formation_auto": m.formation_auto, "formation_preference": list(m.formation_preference),
                    "reform_mode": m.reform_mode, "formation_frame": m.formation_frame,
                    "slot_clearance_m": m.slot_clearance_m,
                    "robot_radius_m": max(r.radius_m for r in scenario.robots)},
    }
    if drone_url and scenario.drone is not None:
        cam = scenario.drone.camera
        raw["drone"] = {
            "url": drone_url, "system_id": scenario.drone.system_id,
            **({"signing_key_file": drone_signing_key} if drone_signing_key else {}),
            # The simulated drone's failsafe timers run on simulated time: beat as often as it runs faster.
            "gcs_heartbeat_hz": max(1.0, speed_factor),
            "camera": cam.model_dump(include=set(CameraConfig.model_fields)),
        }
    if scenario.drone is not None:
        # The simulated telemetry is exact but for its constant errors (drone.telemetry_*, which the
        # S5 tie takes out); what the frames' unreported attitude jitter adds on the ground, at a
        # typical 30 m, is what the map should expect of it.
        cam = scenario.drone.camera
        jitter_m = cam.jitter_rad * 30.0
        raw["mapping"] = {"pose_std_m": max(jitter_m, 0.05), "yaw_std_deg": 0.3, "attitude_std_rad": cam.jitter_rad}
    set_dotted(raw, overrides or {}, source=f"scenario {scenario.scenario.name}: station override")
    return parse_config(raw, StationConfig, source=f"scenario {scenario.scenario.name}")


def agent_config_for(scenario: Scenario, robot: RobotSpec, bus: BusConfig | None = None, clock: str = "sim",
                     speed_factor: float = 1.0, driver: dict | None = None) -> AgentConfig:
    """The agent's config for a scenario's robot.  At ``speed_factor`` times real time the latch
    after a lost station (``watchdog.latch_after_s``, 1 s) is one second of the wall clock, not
    of simulated time: a busy machine's scheduling stall does not speed up with the simulation,
    and at 4x a quarter-second stall of fleetd had held the group for the operator.  ``driver``:
    its ``[driver]`` table (default ``sim``; `hardware_driver_table` for a robot presented as hardware)."""
    x, y, yaw = robot.pose
    watchdog = WatchdogConfig(latch_after_s=WatchdogConfig().latch_after_s * max(1.0, speed_factor))
    o = scenario.world.origin
    return AgentConfig(watchdog=watchdog,
        robot_id=robot.id, role=robot.role, clock=clock, bus=bus or BusConfig(),
        origin={"lat_deg": o.lat_deg, "lon_deg": o.lon_deg, "alt_m": o.alt_m},
        driver=driver or {"name": "sim"},
        initial_pose=InitialPose(x_m=x, y_m=y, yaw_rad=yaw),
        limits=LimitsConfig(v_max_mps=robot.limits.v_max_mps, omega_max_radps=robot.limits.omega_max_radps,
                            brake_mps2=robot.limits.brake_mps2, brake_alpha_radps2=robot.limits.brake_alpha_radps2),
        marker_id=scenario.marker_ids()[robot.id],
        control=ControlConfig(local_planner=robot.local_planner, track=robot.track_law, track_gains=robot.track_gains,
                              reform=robot.reform_law, reform_gains=robot.reform_gains),
    )


ROVER_SYSID_BASE = 10       # a rover's MAVLink system id: this plus its place in the scenario's robots


def rover_system_id(scenario: Scenario, robot_id: str) -> int:
    return ROVER_SYSID_BASE + [r.id for r in scenario.robots].index(robot_id)


def device_paths(directory: str | Path, robot_id: str) -> dict[str, Path]:
    """Where the simulator puts a robot's emulated devices (ptys behind these links)."""
    d = Path(directory)
    return {"roboclaw": d / f"{robot_id}-roboclaw", "rplidar": d / f"{robot_id}-rplidar", "gps": d / f"{robot_id}-gps"}


def hardware_driver_table(scenario: Scenario, robot: RobotSpec, device_dir: str, rover_url: str | None = None,
                          gpsd_port: int | None = None, signing_key_file: str | None = None) -> dict:
    """The ``[driver]`` table of a robot the simulator presents as hardware (`HardwareSpec`): the
    ``mavlink`` driver on ``rover_url``, or the ``parts`` driver on the simulator's device paths
    (`sim_backends.runtime.hardware.device_paths`) and gpsd on ``gpsd_port``.  The same tables
    drive the real devices with their real paths (docs/hardware.md)."""
    hw = robot.hardware
    if hw.kind == "mavlink_rover":
        return {"name": "mavlink", "mavlink": {"url": rover_url, "target_system": rover_system_id(scenario, robot.id),
                                               **({"signing_key_file": signing_key_file} if signing_key_file else {})}}
    paths = device_paths(device_dir, robot.id)
    parts: dict = {"motor": {"port": str(paths["roboclaw"]), "counts_per_rev": hw.counts_per_rev,
                             "wheel_diameter_m": hw.wheel_diameter_m, "track_m": hw.track_m,
                             "accel_mps2": robot.limits.accel_mps2, "brake_mps2": robot.limits.brake_mps2}}
    if robot.gps is not None and gpsd_port is not None:
        parts["gps"] = {"port": gpsd_port}
    if robot.lidar is not None:
        parts["lidar"] = {"port": str(paths["rplidar"]), "motor": "pwm", "range_max_m": robot.lidar.range_max_m,
                          "beams": robot.lidar.beams, "mount": {"yaw_rad": hw.lidar_mount_yaw_rad}}
    return {"name": "parts", "parts": parts}

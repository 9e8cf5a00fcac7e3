"""The agent's config file (TOML), documented in docs/config.md."""
from __future__ import annotations

from typing import Literal

from pydantic import Field, field_validator, model_validator

from agents.config.bus import BusConfig
from agents.config.drivers import DriverConfig, GeoOrigin
from agents.config.loading import FrozenConfig
from agents.config.params import config_model
from agents.control.dwa import DwaParams
from agents.localisation.fusion import FusionParams
from agents.wire.messages import RobotRole

DwaConfig = config_model(DwaParams)
FusionConfig = config_model(FusionParams)


class InitialPose(FrozenConfig):
    x_m: float = 0.0
    y_m: float = 0.0
    yaw_rad: float = 0.0


class LimitsConfig(FrozenConfig):
    v_max_mps: float = Field(default=1.0, gt=0)
    omega_max_radps: float = Field(default=1.5, gt=0)
    # The drive's braking limits, used when the robot is halted (VelocityCommand.brake): what
    # the motor board's emergency deceleration is set to.  The watchdog budgets with them.
    brake_mps2: float = Field(default=4.0, gt=0)
    brake_alpha_radps2: float = Field(default=12.0, gt=0)


# The least silence from the station a robot at top speed must tolerate (two 20 Hz heartbeats
# and a margin): shorter, and an ordinary delay halts it.
MIN_STATION_SILENCE_S = 0.12


class WatchdogConfig(FrozenConfig):
    # No valid command or station heartbeat for this long -> zero velocity.
    timeout_s: float = Field(default=0.5, gt=0)
    # No odometry for this long -> zero velocity (driver fault).
    sensor_timeout_s: float = Field(default=0.5, gt=0)
    # A command or group command stamped further ahead of the agent's clock than this is refused
    # (a forged future stamp must not outrank the station's next commands), and so is a command
    # whose deadline is further ahead than max_command_ttl_s plus this.
    max_clock_skew_s: float = Field(default=1.0, gt=0)
    max_command_ttl_s: float = Field(default=2.0, gt=0)
    # The robot is at rest within this long of the station's last heartbeat: the heartbeat may
    # be missing for standstill_s less the time to brake from the present speed (at the limits'
    # brake_mps2 / brake_alpha_radps2) and two loop periods, and at most timeout_s.
    standstill_s: float = Field(default=0.5, gt=0)
    # A station silent for longer than this is lost, not late: the robot stays held (halt
    # await_release) until the operator releases the group again, so a frozen or restarted
    # station never sets it moving by itself.
    latch_after_s: float = Field(default=1.0, gt=0)


class ControlConfig(FrozenConfig):
    track: str = "slot_pursuit"
    reform: str = "slot_pursuit"
    # Gains of each law by name, e.g. track_gains = {k1 = 3.0, k2 = 3.0} for "s8_lyapunov".
    track_gains: dict[str, float] = {}
    reform_gains: dict[str, float] = {}
    # A law that reads the neighbours (tactical_keep) gets the other robots' reported positions
    # within this range, when reported within the last neighbour_timeout_s.
    neighbour_range_m: float = Field(default=3.0, gt=0)
    neighbour_timeout_s: float = Field(default=0.5, gt=0)
    # "dwa": a robot with a lidar bends its tracking command round what the lidar sees (S7).
    local_planner: Literal["none", "dwa"] = "none"
    dwa: DwaConfig = DwaConfig()
    # A robot within this distance of its slot reports at_slot (success_p / success_m) ...
    slot_tolerance_m: float = Field(default=0.25, gt=0)
    # ... and, when the slot is still, within this heading of the slot's.
    slot_yaw_tolerance_rad: float = Field(default=0.15, gt=0)

    @field_validator("track", "reform")
    @classmethod
    def _known_controller(cls, name: str) -> str:
        from agents.control import REGISTRY

        if name not in REGISTRY:
            raise ValueError(f"unknown controller {name!r}; known: {', '.join(sorted(REGISTRY))}")
        return name

    @model_validator(mode="after")
    def _gains_fit(self) -> "ControlConfig":
        from agents.control import make_controller

        for which in ("track", "reform"):
            try:
                make_controller(getattr(self, which), **getattr(self, f"{which}_gains"))
            except TypeError as exc:
                raise ValueError(f"{which}_gains do not fit controller {getattr(self, which)!r}: {exc}") from None
        return self


class AgentConfig(FrozenConfig):
    robot_id: str = Field(default="r1", pattern=r"^[A-Za-z0-9_\-]+$")
    role: RobotRole = RobotRole.FOLLOWER
    loop_hz: float = Field(default=25.0, gt=0, le=500)
    clock: Literal["sim", "wall"] = "wall"
    bus: BusConfig = BusConfig()
    driver: DriverConfig = DriverConfig()
    initial_pose: InitialPose = InitialPose()
    limits: LimitsConfig = LimitsConfig()
    watchdog: WatchdogConfig = WatchdogConfig()
    control: ControlConfig = ControlConfig()
    fusion: FusionConfig = FusionConfig()
    # The ArUco marker (DICT_4X4_50) on the robot's top; reported so the station can see the robot from above.
    marker_id: int | None = Field(default=None, ge=0, le=999)
    # The fleet's geodetic origin (the station's map.origin): a driver with GNSS converts through it.
    origin: GeoOrigin | None = None

    @model_validator(mode="after")
    def _gnss_has_an_origin(self) -> "AgentConfig":
        if self.driver.uses_gnss and self.origin is None:
            raise ValueError(f"driver {self.driver.name!r} reads GNSS positions: set [origin] lat_deg, lon_deg "
                             "(the station's map.origin)")
        return self

    @model_validator(mode="after")
    def _can_stop_in_time(self) -> "AgentConfig":
        from agents.logic.watchdog import link_timeout_s, stop_time_s

        lim, wd = self.limits, self.watchdog
        stop = stop_time_s(lim.v_max_mps, lim.omega_max_radps, lim.brake_mps2, lim.brake_alpha_radps2)
        silent = link_timeout_s(wd.standstill_s, stop, 1.0 / self.loop_hz, wd.timeout_s)
        if silent < MIN_STATION_SILENCE_S:
            raise ValueError(
                f"watchdog.standstill_s = {wd.standstill_s} s leaves the station {silent:.3f} s of silence at top "
                f"speed (braking takes {stop:.3f} s, two loop periods {2.0 / self.loop_hz:.3f} s); it needs at least "
                f"{MIN_STATION_SILENCE_S} s: raise watchdog.standstill_s, limits.brake_mps2 or "
                f"limits.brake_alpha_radps2, or lower limits.v_max_mps or limits.omega_max_radps")
        return self

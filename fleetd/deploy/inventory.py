"""The fleet inventory (``fleet.toml``): the station's machine, the robot boards, how to reach
them over SSH, and what each board drives (docs/deploy.md).

It is validated like every config here: an unknown key, a wrong type or a value out of
range names the file, the key and what is allowed (`agents.config.loading`).  The agent's
and the station's own config tables (``[boards.config]``, ``[station.config]``) are merged
into the configs the deploy writes and checked against those configs' models too, before
anything is copied anywhere.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

from pydantic import Field, field_validator, model_validator

from agents.config.loading import FrozenConfig, load_config
from agents.wire.messages import RobotRole

HostName = str


class SshConfig(FrozenConfig):
    """``[ssh]``: how the station reaches every machine (a host's own keys override these)."""

    user: str = "root"
    port: int = Field(default=22, gt=0, lt=65536)
    private_key: str | None = Field(default=None, description="the deploy's SSH key (default: ssh's own)")
    # `become`: sudo on the board (a user that is not root); root needs none.
    become: bool = False
    # Known hosts: "accept-new" (the first contact pins the board's host key) or "strict"; a
    # test may use its own file.
    host_key_checking: Literal["accept-new", "strict"] = "accept-new"
    known_hosts: str | None = None


class DeployOptions(FrozenConfig):
    """``[deploy]``: how releases are rolled out."""

    # A board whose agent is not up and reporting the new version on the bus this long after
    # its restart is rolled back to the release it ran before.
    health_timeout_s: float = Field(default=60.0, gt=0, le=3600)
    # systemd's WatchdogSec for fleet-agent and fleetd (0: no watchdog); the loops pet it twice a period.
    watchdog_s: float = Field(default=5.0, ge=0, le=600)
    # Releases kept on a machine besides the current one (the previous is what --rollback returns to).
    keep_releases: int = Field(default=2, ge=1, le=20)
    # Boards deployed at once.
    forks: int = Field(default=20, ge=1, le=500)
    # "systemd": the units run the services.  "direct": the machine has no systemd as PID 1 (a
    # container, a test host): the same unit files are installed and checked, and their command
    # lines started directly by `fleetd-board`.  "auto": systemd where /run/systemd/system exists.
    service_manager: Literal["auto", "systemd", "direct"] = "auto"


class Machine(FrozenConfig):
    """What every machine has: where it is and how to reach it."""

    name: HostName = Field(pattern=r"^[A-Za-z0-9_.\-]+$", description="the inventory host name")
    # Where the deploy reaches it over SSH ("local": the machine running the deploy).
    ssh_address: str = Field(min_length=1)
    ssh_port: int | None = Field(default=None, gt=0, lt=65536)
    ssh_user: str | None = None
    # The board's CPU: the wheelhouse it gets (aarch64: a Raspberry Pi 4/5 on a 64-bit OS).
    arch: Literal["x86_64", "aarch64"] = "aarch64"
    # Its Python (major.minor), for the wheelhouse's tags; Debian 12 / Raspberry Pi OS 12: 3.11.
    python: str = Field(default="3.11", pattern=r"^3\.\d{1,2}$")
    python_path: str = "/usr/bin/python3"


class StationHost(Machine):
    """``[station]``: the ground station's machine; it runs fleetd as the bus's router."""

    name: HostName = "station"
    arch: Literal["x86_64", "aarch64"] = "x86_64"
    # Where the boards reach the station's bus router: tls/<bus_address>:<bus_port>.
    bus_address: str = Field(min_length=1)
    bus_port: int = Field(default=7447, gt=0, lt=65536)
    # The address the router listens on (all interfaces by default: boards come over the network).
    bus_listen: str = "0.0.0.0"
    # The station's own config (docs/config.md), merged over the deploy's: mission, map, api, ...
    config: dict[str, Any] = Field(default_factory=dict)


class Board(Machine):
    """``[[boards]]``: one robot's computer."""

    robot_id: str = Field(pattern=r"^[A-Za-z0-9_\-]+$")
    role: RobotRole = RobotRole.FOLLOWER
    lidar: bool = False
    # The agent's [driver] table (docs/hardware.md); the device nodes it names are the only ones
    # the service may open.
    driver: dict[str, Any] = Field(default_factory=lambda: {"name": "sim"})
    # Device nodes the agent needs besides those its driver names (e.g. a udev symlink's target).
    devices: tuple[str, ...] = ()
    # The agent's own config (docs/config.md), merged over the deploy's: limits, control, fusion, ...
    config: dict[str, Any] = Field(default_factory=dict)

    @field_validator("devices")
    @classmethod
    def _device_nodes(cls, devices: tuple[str, ...]) -> tuple[str, ...]:
        for d in devices:
            if not d.startswith("/dev/"):
                raise ValueError(f"{d!r} is not a device node (/dev/...)")
        return devices

    def device_nodes(self) -> list[str]:
        """The device nodes the agent opens: its driver's serial ports, and ``devices``."""
        found: list[str] = []
        parts = self.driver.get("parts") or {}
        for table in ("motor", "lidar"):
            port = (parts.get(table) or {}).get("port")
            if isinstance(port, str) and port.startswith("/dev/"):
                found.append(port)
        url = (self.driver.get("mavlink") or {}).get("url", "")
        if isinstance(url, str) and url.startswith("/dev/"):
            found.append(url.split(",")[0])
        return sorted(set(found) | set(self.devices))


class Inventory(FrozenConfig):
    """The whole ``fleet.toml``."""

    # The bus's fleet name (the first chunk of every key) and the deploy's name for it.
    fleet: str = Field(pattern=r"^[A-Za-z0-9_\-]+$")
    # The agents' and station's clock: "wall" on hardware (NTP), "sim" for a bench against fleet-sim.
    clock: Literal["wall", "sim"] = "wall"
    ssh: SshConfig = SshConfig()
    deploy: DeployOptions = DeployOptions()
    station: StationHost
    boards: tuple[Board, ...] = Field(min_length=1, max_length=256)
    # The agents' common config, under each board's own ``config``.
    agent: dict[str, Any] = Field(default_factory=dict)

    @model_validator(mode="after")
    def _a_fleet(self) -> "Inventory":
        names = [self.station.name, *(b.name for b in self.boards)]
        if len(set(names)) != len(names):
            raise ValueError(f"host names repeat: {', '.join(names)}")
        ids = [b.robot_id for b in self.boards]
        if len(set(ids)) != len(ids):
            raise ValueError(f"robot ids repeat: {', '.join(ids)}")
        leaders = [b.robot_id for b in self.boards if b.role is RobotRole.LEADER]
        if len(leaders) != 1:
            raise ValueError(f"exactly one board must have role = \"leader\", not {len(leaders)} ({', '.join(leaders)})")
        return self

    def board(self, name_or_robot: str) -> Board:
        for b in self.boards:
            if name_or_robot in (b.name, b.robot_id):
                return b
        raise ValueError(f"no board {name_or_robot!r} in the inventory (boards: "
                         f"{', '.join(f'{b.name} ({b.robot_id})' for b in self.boards)})")


def load_inventory(path: str | Path) -> Inventory:
    """Read and check ``path``; raises `ConfigError` naming the file and key at fault."""
    return load_config(path, Inventory)

"""The systemd units the deploy installs: ``fleet-agent.service`` on a board and
``fleetd.service`` on the station (docs/deploy.md).

Both are ``Type=notify``: the process says READY once its bus is open and its loop runs,
and pets the watchdog from that loop (`agents.runtime.service_notify`), so a hung loop is
killed and restarted after ``WatchdogSec``.  Both run as the dedicated ``fleetd`` user with
the file system read-only but for their state directory, no privileges to gain, no
capabilities, and (the agent) only the device nodes its driver names.
"""
from __future__ import annotations

USER = "fleetd"
ROOT = "/opt/fleetd"
BUS_DIR = "/etc/fleetd/bus"

_HARDENING = """\
NoNewPrivileges=yes
ProtectSystem=strict
ProtectHome=yes
PrivateTmp=yes
ProtectKernelTunables=yes
ProtectKernelModules=yes
ProtectKernelLogs=yes
ProtectControlGroups=yes
ProtectClock=yes
ProtectHostname=yes
ProtectProc=invisible
RestrictNamespaces=yes
RestrictRealtime=yes
RestrictSUIDSGID=yes
LockPersonality=yes
RemoveIPC=yes
PrivateMounts=yes
CapabilityBoundingSet=
AmbientCapabilities=
RestrictAddressFamilies=AF_INET AF_INET6 AF_UNIX AF_NETLINK
SystemCallArchitectures=native
SystemCallFilter=@system-service
SystemCallFilter=~@privileged @resources
SystemCallErrorNumber=EPERM
UMask=0077
"""


def _unit_section(what: str) -> str:
    """The header comment and the [Unit] section: after the network and the clock's sync."""
    return f"""\
# {what}, installed by `fleetd deploy` (docs/deploy.md): edit the inventory, not this file.
[Unit]
Description={what}
Documentation=man:systemd.service(5)
Wants=network-online.target
After=network-online.target time-sync.target
StartLimitIntervalSec=120
StartLimitBurst=20
"""


def _watchdog(watchdog_s: float) -> str:
    return f"WatchdogSec={watchdog_s:g}s\n" if watchdog_s > 0 else ""


def agent_unit(robot_id: str, devices: list[str], watchdog_s: float) -> str:
    """``fleet-agent.service`` for the board of ``robot_id``; ``devices``: the only device nodes it may open."""
    device_lines = "".join(f"DeviceAllow={d} rw\n" for d in devices)
    groups = "SupplementaryGroups=dialout\n" if devices else ""
    return _unit_section(f"fleetd agent of robot {robot_id}") + f"""
[Service]
Type=notify
NotifyAccess=main
ExecStart={ROOT}/current/venv/bin/fleet-agent --robot-id {robot_id} --config {ROOT}/current/agent.toml
Environment=PYTHONUNBUFFERED=1 PYTHONDONTWRITEBYTECODE=1
User={USER}
Group={USER}
{groups}WorkingDirectory=/
Restart=on-failure
RestartSec=2s
# the agent waits for the station's router before it is ready
TimeoutStartSec=infinity
TimeoutStopSec=10s
{_watchdog(watchdog_s)}DevicePolicy=closed
{device_lines}{_HARDENING}
[Install]
WantedBy=multi-user.target
"""


def station_unit(watchdog_s: float) -> str:
    """``fleetd.service`` for the station's machine (its state in /var/lib/fleetd)."""
    return _unit_section("fleetd ground station") + f"""
[Service]
Type=notify
NotifyAccess=main
ExecStart={ROOT}/current/venv/bin/fleetd --config {ROOT}/current/station.toml
# the planners' compiled kernels are cached here (the venv is read-only)
Environment=PYTHONUNBUFFERED=1 PYTHONDONTWRITEBYTECODE=1 NUMBA_CACHE_DIR=/var/lib/fleetd/numba
User={USER}
Group={USER}
WorkingDirectory=/var/lib/fleetd
StateDirectory=fleetd
StateDirectoryMode=0700
Restart=on-failure
RestartSec=2s
TimeoutStartSec=120s
TimeoutStopSec=15s
{_watchdog(watchdog_s)}PrivateDevices=yes
{_HARDENING}
[Install]
WantedBy=multi-user.target
"""

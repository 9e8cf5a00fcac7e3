"""Everything a deploy copies, made on the deploying machine before any machine is touched:
the wheel and wheelhouses (`build`), the bus credentials (`credentials`), each machine's config
and unit file, checked against their models, and the Ansible inventory that
``deploy/site.yml`` runs on (docs/deploy.md).

The state directory (default ``~/.local/state/fleetd-deploy/<fleet>``, mode 0700) keeps the
fleet's CA and members' keys between deploys; back it up, and keep it off the boards.
"""
from __future__ import annotations

import copy
import hashlib
import json
import shutil
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import tomli_w

from agents.config import AgentConfig
from agents.config.loading import ConfigError, parse_config
from agents.transport.access import OBSERVER, STATION
from fleetd.config import StationConfig
from fleetd.deploy.build import Wheel, build_wheel, project_root, wheelhouse, wheelhouse_archive
from fleetd.deploy.credentials import FleetCredentials, Issued
from fleetd.deploy.inventory import Board, Inventory
from fleetd.deploy.units import BUS_DIR, agent_unit, station_unit

PLAYBOOKS = project_root() / "deploy"


def default_state_dir(fleet: str) -> Path:
    return Path("~/.local/state/fleetd-deploy").expanduser() / fleet


def deep_merge(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    out = copy.deepcopy(base)
    for k, v in over.items():
        out[k] = deep_merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else copy.deepcopy(v)
    return out


def _tls(issued: Issued, on_machine: bool) -> dict[str, str]:
    """[bus.tls] with the machine's paths, or (to check the config here) the deploying machine's."""
    if on_machine:
        return {"root_ca_certificate": f"{BUS_DIR}/ca.pem", "certificate": f"{BUS_DIR}/{issued.identity}.pem",
                "private_key": f"{BUS_DIR}/{issued.identity}.key"}
    return {"root_ca_certificate": str(issued.member.certificate.parent / "ca.pem"),
            "certificate": str(issued.member.certificate), "private_key": str(issued.member.private_key)}


def station_config(inv: Inventory, issued: dict[str, Issued], on_machine: bool = True) -> dict[str, Any]:
    """The station's config: the fleet's robots, the bus's router with the access policy."""
    st = inv.station
    base = {
        "station_id": STATION, "clock": inv.clock, "data_dir": "/var/lib/fleetd",
        "fleet": {"robots": [{"id": b.robot_id, "role": b.role.value, "lidar": b.lidar} for b in inv.boards]},
        "api": {"host": "0.0.0.0", "allowed_hosts": [st.bus_address]},
    }
    raw = deep_merge(base, st.config)
    robots = [b.robot_id for b in inv.boards if b.robot_id in issued]
    if not robots:
        raise ConfigError("every board's credentials are revoked: nothing may join the bus")
    raw["bus"] = deep_merge(raw.get("bus", {}), {
        "mode": "router", "listen": [f"tls/{st.bus_listen}:{st.bus_port}"], "connect": [], "fleet": inv.fleet,
        "tls": _tls(issued[STATION], on_machine),
        "access": {"robots": robots,
                   "certificate_names": {i: c.common_name for i, c in issued.items()}}})
    return raw


def agent_config(inv: Inventory, board: Board, issued: dict[str, Issued], origin: dict[str, float],
                 on_machine: bool = True) -> dict[str, Any]:
    """A board's agent config: its robot, driver and the bus as a client of the station's router;
    ``origin``: the station's map.origin, unless the board's config names its own."""
    st = inv.station
    raw = deep_merge(deep_merge({"role": board.role.value, "clock": inv.clock}, inv.agent), board.config)
    raw["robot_id"] = board.robot_id
    raw["driver"] = board.driver
    raw.setdefault("origin", origin)
    raw["bus"] = {"mode": "client", "connect": [f"tls/{st.bus_address}:{st.bus_port}"], "fleet": inv.fleet,
                  "tls": _tls(issued[board.robot_id], on_machine)}
    return raw


def observer_bus(inv: Inventory, issued: dict[str, Issued]) -> dict[str, Any]:
    """The deploying machine's own [bus] (health checks: it only listens), a client of the router."""
    st = inv.station
    return {"mode": "client", "connect": [f"tls/{st.bus_address}:{st.bus_port}"], "fleet": inv.fleet,
            "tls": _tls(issued[OBSERVER], on_machine=False)}


@dataclass(frozen=True)
class Prepared:
    state: Path
    wheel: Wheel
    inventory_file: Path
    skipped: dict[str, str]       # host -> why it is left out (a revoked robot id)


def _digest(text: str) -> str:
    return hashlib.sha256(text.encode()).hexdigest()[:8]


def prepare(inv: Inventory, state: Path, source: Path | None = None, wheel_file: Path | None = None,
            reissue: tuple[str, ...] = (), source_name: str = "fleet.toml") -> Prepared:
    """Build, issue and render everything for ``inv`` under ``state``; raises `ConfigError` for a
    config that would not load on its machine and `fleetd.deploy.build.BuildError`."""
    state.mkdir(parents=True, exist_ok=True)
    state.chmod(0o700)
    wheel = _wheel(state, source, wheel_file)
    creds = FleetCredentials(state / "credentials")
    _made, issued = creds.ensure([b.robot_id for b in inv.boards], reissue=reissue)
    skipped = {b.name: f"robot {b.robot_id}'s credentials are revoked (fleetd deploy --reissue {b.robot_id} "
                       f"to give the id to a new board)" for b in inv.boards if b.robot_id not in issued}
    hosts_dir = state / "hosts"
    shutil.rmtree(hosts_dir, ignore_errors=True)
    hosts: dict[str, dict[str, dict[str, Any]]] = {"station": {}, "boards": {}}

    st = inv.station
    station = parse_config(station_config(inv, issued, on_machine=False), StationConfig,
                           source=f"{source_name} [station]")
    origin = station.map.origin.model_dump()
    text = tomli_w.dumps(station_config(inv, issued))
    hosts["station"][st.name] = _host(inv, st, state, wheel, "station", issued[STATION], "fleetd", "station.toml",
                                      text, station_unit(inv.deploy.watchdog_s))
    for b in inv.boards:
        if b.name in skipped:
            continue
        parse_config(agent_config(inv, b, issued, origin, on_machine=False), AgentConfig,
                     source=f"{source_name} [[boards]] {b.name}")
        text = tomli_w.dumps(agent_config(inv, b, issued, origin))
        host = _host(inv, b, state, wheel, "agent", issued[b.robot_id], "fleet-agent", "agent.toml", text,
                     agent_unit(b.robot_id, b.device_nodes(), inv.deploy.watchdog_s))
        host["fleetd_robot_id"] = b.robot_id
        hosts["boards"][b.name] = host

    probe = state / "observer.toml"
    probe.write_text(tomli_w.dumps({"bus": observer_bus(inv, issued)}))
    ssh = inv.ssh
    common = {
        "fleetd_service_manager": inv.deploy.service_manager,
        "fleetd_health_timeout_s": inv.deploy.health_timeout_s,
        "fleetd_keep_releases": inv.deploy.keep_releases,
        "fleetd_controller_python": sys.executable,
        "fleetd_probe_config": str(probe),
        "ansible_user": ssh.user,
        "ansible_port": ssh.port,
        "ansible_become": ssh.become,
        "ansible_ssh_common_args": _ssh_args(inv),
        **({"ansible_ssh_private_key_file": str(Path(ssh.private_key).expanduser())} if ssh.private_key else {}),
    }
    ansible_inventory = {"all": {"vars": common, "children": {
        "fleet_station": {"hosts": hosts["station"]}, "fleet_boards": {"hosts": hosts["boards"]}}}}
    inventory_file = state / "inventory.yml"       # JSON is YAML
    inventory_file.write_text(json.dumps(ansible_inventory, indent=2, sort_keys=True) + "\n")
    return Prepared(state, wheel, inventory_file, skipped)


def _wheel(state: Path, source: Path | None, wheel_file: Path | None) -> Wheel:
    dist = state / "dist"
    if wheel_file is not None:
        name = wheel_file.name
        if not name.startswith("fleetd-") or not name.endswith(".whl"):
            raise ConfigError(f"{wheel_file}: not a fleetd wheel (fleetd-VERSION-py3-none-any.whl)")
        dist.mkdir(parents=True, exist_ok=True)
        if wheel_file.resolve() != (dist / name).resolve():
            shutil.copy2(wheel_file, dist / name)
        return Wheel(dist / name, name.split("-")[1])
    return build_wheel(source or project_root(), dist)


def _ssh_args(inv: Inventory) -> str:
    ssh = inv.ssh
    args = [f"-o StrictHostKeyChecking={'yes' if ssh.host_key_checking == 'strict' else 'accept-new'}",
            "-o ConnectTimeout=10", "-o ServerAliveInterval=15"]
    if ssh.known_hosts:
        args.append(f"-o UserKnownHostsFile={Path(ssh.known_hosts).expanduser()}")
    return " ".join(args)


def _host(inv: Inventory, machine, state: Path, wheel: Wheel, extra: str, issued: Issued, unit: str,
          config_name: str, config_text: str, unit_text: str) -> dict[str, Any]:
    files = state / "hosts" / machine.name
    files.mkdir(parents=True, exist_ok=True)
    (files / config_name).write_text(config_text)
    (files / f"{unit}.service").write_text(unit_text)
    house = wheelhouse_archive(wheelhouse(wheel, machine.arch, machine.python, extra, state / "wheelhouse"))
    host: dict[str, Any] = {
        "ansible_host": "localhost" if machine.ssh_address == "local" else machine.ssh_address,
        "ansible_python_interpreter": machine.python_path,
        "fleetd_version": wheel.version,
        "fleetd_release": f"{wheel.version}-{_digest(config_text)}",
        "fleetd_extra": extra,
        "fleetd_unit": unit,
        "fleetd_config_name": config_name,
        "fleetd_files": str(files),
        "fleetd_wheelhouse": str(house),
        "fleetd_wheelhouse_name": house.stem,
        "fleetd_identity": issued.identity,
        "fleetd_bus_ca": str(issued.member.certificate.parent / "ca.pem"),
        "fleetd_bus_certificate": str(issued.member.certificate),
        "fleetd_bus_key": str(issued.member.private_key),
    }
    if machine.ssh_address == "local":
        host["ansible_connection"] = "local"
    if machine.ssh_port is not None:
        host["ansible_port"] = machine.ssh_port
    if machine.ssh_user is not None:
        host["ansible_user"] = machine.ssh_user
    return host

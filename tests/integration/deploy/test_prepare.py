"""What a deploy makes before it touches a machine (`fleetd.deploy`): the inventory checked, the
wheel's version, the credentials' generations, each machine's config and units."""
from __future__ import annotations

import shutil
import subprocess
import tomllib
from pathlib import Path

import pytest

from agents.config.loading import ConfigError, parse_config
from fleetd.deploy.build import project_root, source_files, source_version
from fleetd.deploy.credentials import FleetCredentials
from fleetd.deploy.inventory import load_inventory
from fleetd.deploy.units import agent_unit, station_unit

INVENTORY = '''fleet = "field"
[station]
ssh_address = "10.0.0.1"
bus_address = "10.0.0.1"
[[boards]]
name = "pi-r1"
ssh_address = "10.0.0.11"
robot_id = "r1"
role = "leader"
lidar = true
driver = { name = "parts", parts = { motor = { port = "/dev/ttyACM0", counts_per_rev = 1440, wheel_diameter_m = 0.12, track_m = 0.4 }, lidar = { port = "/dev/ttyUSB0" } } }
[[boards]]
name = "pi-r2"
ssh_address = "10.0.0.12"
robot_id = "r2"
'''


def test_the_shipped_example_inventory_loads():
    inv = load_inventory(project_root() / "deploy" / "examples" / "fleet.toml")
    assert len(inv.boards) >= 2


@pytest.mark.parametrize("edit, says", [
    (lambda t: t.replace('robot_id = "r2"', 'robot_id = "r1"'), "robot ids repeat"),
    (lambda t: t.replace('robot_id = "r2"', 'robot_id = "r2"\nrole = "leader"'), "exactly one board"),
    (lambda t: t.replace('lidar = true', 'lidar = true\nspeed = 3'), "speed"),
    (lambda t: t.replace('name = "pi-r2"', 'name = "pi-r1"'), "host names repeat"),
])
def test_a_bad_inventory_names_the_file_and_what_is_wrong(tmp_path, edit, says):
    path = tmp_path / "fleet.toml"
    path.write_text(edit(INVENTORY))
    with pytest.raises(ConfigError) as err:
        load_inventory(path)
    assert str(path) in str(err.value) and says in str(err.value)


def test_the_version_is_the_sources_digest(tmp_path):
    root = project_root()
    copy = tmp_path / "src"
    for rel in source_files(root):
        (copy / rel).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(root / rel, copy / rel)
    assert source_version(copy) == source_version(root)          # the same sources: the same version
    (copy / "agents" / "__init__.py").write_text((copy / "agents" / "__init__.py").read_text() + "\n# x\n")
    assert source_version(copy) != source_version(root)
    assert source_version(copy).startswith(source_version(root).split("+")[0] + "+")


def test_rotation_and_revocation_change_which_certificate_speaks_for_a_robot(tmp_path):
    from cryptography import x509

    creds = FleetCredentials(tmp_path / "creds")
    made, issued = creds.ensure(["r1", "r2"])
    assert made == ["station", "observer", "r1", "r2"]
    assert issued["r2"].common_name == "r2@1"
    assert creds.ensure(["r1", "r2"])[0] == []                   # nothing new the second time
    old_key = (tmp_path / "creds" / "r2.key").read_bytes()
    assert creds.rotate("r2").common_name == "r2@2"
    assert (tmp_path / "creds" / "r2.key").read_bytes() != old_key
    cert = x509.load_pem_x509_certificate((tmp_path / "creds" / "r2.pem").read_bytes())
    assert cert.subject.rfc4514_string() == "CN=r2@2"
    assert creds.revoke("r2") == 2
    assert "r2" not in creds.issued() and not (tmp_path / "creds" / "r2.key").exists()
    # a plain deploy does not hand the id out again; --reissue does, as a new generation
    assert "r2" not in creds.ensure(["r1", "r2"])[1]
    assert creds.ensure(["r1", "r2"], reissue=("r2",))[1]["r2"].common_name == "r2@3"
    assert (tmp_path / "creds" / "ca.key").stat().st_mode & 0o777 == 0o600
    with pytest.raises(ValueError, match="no credentials"):
        creds.rotate("r9")


def _prepared(tmp_path, monkeypatch, text=INVENTORY):
    """prepare() on ``text``, without building wheels (one stand-in wheel, no wheelhouse downloads)."""
    from fleetd.deploy import prepare as prep

    wheel = tmp_path / "fleetd-0.1.0+abc-py3-none-any.whl"
    wheel.write_bytes(b"stand-in")
    monkeypatch.setattr(prep, "wheelhouse", lambda w, arch, py, extra, root: _house(root, arch, extra, w.version))
    path = tmp_path / "fleet.toml"
    path.write_text(text)
    return load_inventory(path), prep.prepare(load_inventory(path), tmp_path / "state", wheel_file=wheel)


def _house(root: Path, arch: str, extra: str, version: str) -> Path:
    where = root / f"{arch}-cp311-{extra}"
    where.mkdir(parents=True, exist_ok=True)
    (where / f".complete-{version}").write_text(version)
    return where


def test_each_machine_gets_a_config_its_process_loads_and_the_station_the_fleets_policy(tmp_path, monkeypatch):
    import json

    from agents.config import AgentConfig
    from fleetd.config import StationConfig

    inv, prepared = _prepared(tmp_path, monkeypatch)
    hosts = tmp_path / "state" / "hosts"
    station = tomllib.loads((hosts / "station" / "station.toml").read_text())
    assert station["bus"]["mode"] == "router" and station["bus"]["listen"] == ["tls/0.0.0.0:7447"]
    assert station["bus"]["access"]["robots"] == ["r1", "r2"]
    assert station["bus"]["access"]["certificate_names"]["r1"] == "r1@1"
    assert station["bus"]["tls"]["private_key"] == "/etc/fleetd/bus/station.key"
    assert [r["id"] for r in station["fleet"]["robots"]] == ["r1", "r2"]
    agent = tomllib.loads((hosts / "pi-r1" / "agent.toml").read_text())
    assert agent["bus"] == {"mode": "client", "connect": ["tls/10.0.0.1:7447"], "fleet": "field",
                            "tls": {"root_ca_certificate": "/etc/fleetd/bus/ca.pem",
                                    "certificate": "/etc/fleetd/bus/r1.pem", "private_key": "/etc/fleetd/bus/r1.key"}}
    assert agent["robot_id"] == "r1" and agent["driver"]["name"] == "parts"
    # the configs load as their processes load them (the bus files as they are here)
    for path, model in ((hosts / "station" / "station.toml", StationConfig), (hosts / "pi-r1" / "agent.toml", AgentConfig)):
        raw = tomllib.loads(path.read_text())
        creds = tmp_path / "state" / "credentials"
        raw["bus"]["tls"] = {k: str(creds / Path(v).name) for k, v in raw["bus"]["tls"].items()}
        parse_config(raw, model)
    unit = (hosts / "pi-r1" / "fleet-agent.service").read_text()
    assert "DeviceAllow=/dev/ttyACM0 rw" in unit and "DeviceAllow=/dev/ttyUSB0 rw" in unit
    assert "DeviceAllow" not in (hosts / "pi-r2" / "fleet-agent.service").read_text().replace("DevicePolicy", "")
    ansible = json.loads(prepared.inventory_file.read_text())["all"]
    assert set(ansible["children"]["fleet_boards"]["hosts"]) == {"pi-r1", "pi-r2"}
    assert ansible["children"]["fleet_boards"]["hosts"]["pi-r1"]["fleetd_wheelhouse_name"].startswith("aarch64-cp311-agent")


def test_a_revoked_robot_leaves_the_policy_and_its_board_the_deploy(tmp_path, monkeypatch):
    _prepared(tmp_path, monkeypatch)
    FleetCredentials(tmp_path / "state" / "credentials").revoke("r2")
    inv, prepared = _prepared(tmp_path, monkeypatch)
    assert set(prepared.skipped) == {"pi-r2"}
    station = tomllib.loads((tmp_path / "state" / "hosts" / "station" / "station.toml").read_text())
    assert station["bus"]["access"]["robots"] == ["r1"]
    assert "r2" not in station["bus"]["access"]["certificate_names"]
    assert [r["id"] for r in station["fleet"]["robots"]] == ["r1", "r2"]      # still the fleet's; it cannot join


def test_a_board_config_that_would_not_load_stops_the_deploy_before_any_machine(tmp_path, monkeypatch):
    text = INVENTORY.replace('robot_id = "r2"', 'robot_id = "r2"\nconfig = { loop_hz = 0 }')
    with pytest.raises(ConfigError, match="pi-r2.*loop_hz"):
        _prepared(tmp_path, monkeypatch, text)


@pytest.mark.skipif(shutil.which("systemd-analyze") is None, reason="systemd-analyze not installed (apt-get install systemd)")
def test_the_units_are_what_systemd_reads_and_are_hardened(tmp_path):
    for name, text in (("fleet-agent", agent_unit("r1", ["/dev/ttyACM0"], 5.0)), ("fleetd", station_unit(5.0))):
        unit = tmp_path / f"{name}.service"
        unit.write_text(text)
        verify = subprocess.run(["systemd-analyze", "verify", str(unit)], capture_output=True, text=True)
        # every complaint but the one about the venv, which only an installed machine has (the
        # deploy test verifies the units there, complaint-free)
        others = [line for line in verify.stderr.splitlines() if line and "is not executable" not in line]
        assert others == [], verify.stderr
        security = subprocess.run(["systemd-analyze", "security", "--offline=yes", str(unit)], capture_output=True,
                                  text=True)
        exposure = float(security.stdout.split("Overall exposure level for")[1].split(":")[1].split()[0])
        print(f"{name}: systemd-analyze security exposure {exposure}")
        assert exposure <= 2.0        # "OK" on systemd's 0-10 scale
    assert "WatchdogSec=5s" in agent_unit("r1", [], 5.0) and "WatchdogSec" not in agent_unit("r1", [], 0.0)

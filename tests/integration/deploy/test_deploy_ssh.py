"""`fleetd deploy` against real sshd "machines" in network namespaces (`ssh_hosts`): the station
and three boards, plus a fourth board nobody answers for.

In order, on the same machines: a first deploy (the unreachable board reported, the others
deployed and on the bus), a second one that changes nothing, an upgrade of the boards during
which one board's new release fails its health check and is rolled back by itself, a roll-back
of the fleet, a board's credentials rotated, and a stolen board revoked.  Each step checks what
the machines hold (versions, files, modes, processes) and what the station hears on its bus.
systemd is not PID 1 here: the units are checked with ``systemd-analyze verify`` on each
machine, and their command lines are started directly (`fleetd-board service`, "direct").
"""
from __future__ import annotations

import json
import shutil
import subprocess
import sys
import threading
import time
import urllib.request
from pathlib import Path

import pytest

from tests.integration.deploy import ssh_hosts

pytestmark = [pytest.mark.skipif(ssh_hosts.available() is not None,
                                 reason=f"deploy tests: {ssh_hosts.available()}"),
              pytest.mark.timeout(1800)]

ROOT = Path(__file__).resolve().parents[3]
FLEETD = [sys.executable, "-m", "fleetd.cli.main"]
HEALTH_S = 25
# Every inventory lists b4, whose address nobody answers on; the steps after the first name the others.
BOARDS = ["b1", "b2", "b3", "b4"]
REACHABLE = ["--limit", "station", "b1", "b2", "b3"]


def _inventory(hosts: ssh_hosts.SshHosts, boards: list[str]) -> str:
    st = hosts.hosts["station"]
    text = f'''fleet = "deploytest"
[ssh]
user = "root"
private_key = "{hosts.key}"
known_hosts = "{hosts.known_hosts}"
[deploy]
health_timeout_s = {HEALTH_S}
service_manager = "direct"
[station]
ssh_address = "{st.ip}"
bus_address = "{st.ip}"
python_path = "/usr/bin/python3"
[station.config.api]
port = 8080
'''
    for k, name in enumerate(boards):
        address = hosts.hosts[name].ip if name in hosts.hosts else f"{ssh_hosts.SUBNET}.250"
        text += f'''
[[boards]]
name = "{name}"
ssh_address = "{address}"
robot_id = "r{name[1:]}"
role = "{'leader' if k == 0 else 'follower'}"
lidar = {'true' if k == 0 else 'false'}
arch = "x86_64"
'''
    return text


class Fleet:
    def __init__(self, base: Path, hosts: ssh_hosts.SshHosts):
        self.base, self.hosts, self.state = base, hosts, base / "state"
        self._token: str | None = None

    def deploy(self, inventory: str, *args: str) -> tuple[int, dict[str, dict]]:
        path = self.base / "fleet.toml"
        path.write_text(inventory)
        run = subprocess.run([*FLEETD, "deploy", str(path), "--state", str(self.state), "--quiet", *args],
                             capture_output=True, text=True, cwd=ROOT, timeout=1200)
        print(run.stdout, run.stderr[-3000:])
        report = json.loads((self.state / "report.json").read_text())["hosts"]
        return run.returncode, {h["host"]: h for h in report}

    def on(self, name: str, command: str) -> str:
        run = self.hosts.hosts[name].run(command)
        assert run.returncode == 0, f"{name}: {command}: {run.stderr}"
        return run.stdout.strip()

    def api(self, path: str):
        if self._token is None:
            log = self.hosts.hosts["station"].path("/var/log/fleetd/fleetd.log").read_text().splitlines()
            first = next(i for i, line in enumerate(log) if "first start" in line)
            self._token = log[first + 1].strip()
        req = urllib.request.Request(f"http://{self.hosts.hosts['station'].ip}:8080/api/v1{path}",
                                     headers={"Authorization": f"Bearer {self._token}"})
        with urllib.request.urlopen(req, timeout=10) as r:
            return json.loads(r.read())

    def robots(self) -> dict[str, dict]:
        return {r["robot_id"]: r for r in self.api("/fleet")["robots"]}

    def robots_when(self, test, why: str) -> dict[str, dict]:
        """The robots (``GET /fleet``) once ``test(robots)`` holds."""
        return self.wait_for(lambda: (lambda r: r if test(r) else None)(self.robots()), why=why)

    def wait_for(self, what, timeout_s: float = 60.0, why: str = ""):
        deadline = time.monotonic() + timeout_s
        while True:
            got = what()
            if got:
                return got
            assert time.monotonic() < deadline, f"not within {timeout_s:g} s: {why}"
            time.sleep(0.5)


@pytest.fixture(scope="module")
def fleet(tmp_path_factory):
    base = tmp_path_factory.mktemp("deploy")
    hosts = ssh_hosts.SshHosts(base, ["station", "b1", "b2", "b3"])
    try:
        yield Fleet(base, hosts)
    finally:
        hosts.close()


def _sources(out: Path, file: str, edit) -> Path:
    """The project's sources in ``out`` with ``file`` edited: another version."""
    from fleetd.deploy.build import source_files

    for rel in source_files(ROOT):
        (out / rel).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(ROOT / rel, out / rel)
    (out / file).write_text(edit((out / file).read_text()))
    return out


@pytest.fixture(scope="module")
def upgraded_sources(tmp_path_factory) -> Path:
    return _sources(tmp_path_factory.mktemp("v2"), "agents/__init__.py",
                    lambda text: text + "\n# the upgrade the deploy test rolls out\n")


@pytest.fixture(scope="module")
def broken_sources(tmp_path_factory) -> Path:
    """A build whose agent dies at start (a bug of the new build)."""
    return _sources(tmp_path_factory.mktemp("v3"), "agents/cli/main.py", lambda text: text.replace(
        "    args = ap.parse_args(argv)\n", "    args = ap.parse_args(argv)\n    raise RuntimeError('a bug of this build')\n", 1))


def _versions(report: dict[str, dict]) -> dict[str, tuple[str, str]]:
    return {h: (r["status"], r["version"]) for h, r in report.items()}


def test_first_deploy_installs_every_reachable_machine_and_reports_the_unreachable_one(fleet):
    from fleetd.deploy.build import source_version

    v1 = source_version(ROOT)
    rc, report = fleet.deploy(_inventory(fleet.hosts, BOARDS))
    assert rc == 1                      # one machine did not take the deploy
    assert report["b4"]["status"] == "unreachable", report["b4"]
    for host in ("station", "b1", "b2", "b3"):
        assert report[host]["status"] == "changed" and report[host]["version"] == v1, report[host]
    fleet.v1 = v1

    # every agent is on the station's bus with the station's version
    robots = fleet.robots_when(lambda r: all(r.get(i, {}).get("agent_version") == v1 for i in ("r1", "r2", "r3")),
                               "the agents' versions")
    assert {robots[i]["version_status"] for i in ("r1", "r2", "r3")} == {"same"}
    assert all(robots[i]["online"] for i in ("r1", "r2", "r3"))
    assert fleet.api("/fleet")["station_version"] == v1

    for name, unit, identity in (("b1", "fleet-agent", "r1"), ("station", "fleetd", "station")):
        # the unit files as systemd reads them, on the machine that holds their command lines
        verify = fleet.hosts.hosts[name].run(f"systemd-analyze verify /etc/systemd/system/{unit}.service")
        assert verify.returncode == 0 and verify.stderr.strip() == "", verify.stderr    # not even a warning
        # the service runs as the fleetd user; the key is readable by its group only; no CA key
        user = fleet.on(name, f"ps -o user= -p $(cat /run/fleetd/{unit}.pid)")
        assert user == "fleetd"
        assert fleet.on(name, f"stat -c '%a %U %G' /etc/fleetd/bus/{identity}.key") == "640 root fleetd"
        assert fleet.on(name, "stat -c '%a %U %G' /etc/fleetd/bus") == "750 root fleetd"
        assert sorted(fleet.on(name, "ls /etc/fleetd/bus").split()) == sorted(["ca.pem", f"{identity}.pem",
                                                                               f"{identity}.key"])
        # the venv has what the version needs, and nothing came from an index
        assert fleet.on(name, "readlink /opt/fleetd/current/venv").endswith(f"venvs/{v1}")


def test_a_second_deploy_changes_nothing(fleet):
    rc, report = fleet.deploy(_inventory(fleet.hosts, BOARDS), *REACHABLE)
    assert rc == 0
    assert _versions(report) == {h: ("unchanged", fleet.v1) for h in ("station", "b1", "b2", "b3")}
    assert all(not r["changed"] for r in report.values()), report


def test_an_upgrade_whose_health_check_fails_on_a_board_rolls_that_board_back(fleet, upgraded_sources, broken_sources):
    from fleetd.deploy.build import source_version

    v2, v3 = source_version(upgraded_sources), source_version(broken_sources)
    assert len({fleet.v1, v2, v3}) == 3
    rc, report = fleet.deploy(_inventory(fleet.hosts, BOARDS), "--source", str(upgraded_sources), "--limit", "b1", "b2")
    assert rc == 0, report
    assert _versions(report) == {"b1": ("changed", v2), "b2": ("changed", v2)}
    # b3 gets a build whose agent dies at start: not on the bus within the health check's time
    rc, report = fleet.deploy(_inventory(fleet.hosts, BOARDS), "--source", str(broken_sources), "--limit", "b3")
    assert rc == 1
    assert report["b3"]["status"] == "rolled back" and report["b3"]["version"] == fleet.v1, report["b3"]
    assert "did not report" in report["b3"]["message"] and "rolled back to" in report["b3"]["message"]
    # b3 runs its previous release again; the failed one is gone
    assert fleet.on("b3", "cat /opt/fleetd/current/version") == fleet.v1
    assert fleet.on("b3", "ls /opt/fleetd/releases | grep -c . ") == "1"
    # the station (not upgraded) warns about the boards that run another version
    robots = fleet.robots_when(lambda r: r["r1"].get("agent_version") == v2 and r["r2"].get("agent_version") == v2,
                               "the upgraded agents")
    assert robots["r1"]["version_status"] == robots["r2"]["version_status"] == "differs"
    fleet.robots_when(lambda r: r["r3"]["online"], "r3 back on its previous release")
    assert fleet.robots()["r3"]["version_status"] == "same"
    kinds = [e for e in fleet.api("/events?limit=500")["events"] if e["kind"] == "robot_version_differs"]
    assert {e["data"]["robot_id"] for e in kinds} >= {"r1", "r2"}
    fleet.v2 = v2


def test_rollback_returns_every_board_to_its_previous_release(fleet):
    rc, report = fleet.deploy(_inventory(fleet.hosts, BOARDS), "--rollback", *REACHABLE)
    assert rc == 0, report
    assert report["b1"]["status"] == report["b2"]["status"] == "rolled back"
    assert report["b1"]["version"] == report["b2"]["version"] == fleet.v1
    # nothing to roll back to: the station never changed, b3's failed release was deleted
    assert report["station"]["status"] == report["b3"]["status"] == "unchanged"
    fleet.robots_when(lambda r: all(r[i].get("agent_version") == fleet.v1 and r[i]["online"] for i in ("r1", "r2", "r3")),
                      "every agent back on the first version")


def _heard(fleet: Fleet, robot_id: str, seconds: float, cert: tuple[Path, Path] | None = None,
           forge: str | None = None) -> list[str]:
    """The versions ``robot_id``'s AgentInfo says, as the observer hears them for ``seconds``;
    with ``cert`` (and ``forge``) a client with that certificate also sends one claiming ``forge``."""
    from agents.config.loading import load_config
    from agents.transport.bus import Bus
    from agents.wire.agent_info import AgentInfo
    from agents.wire.keys import FleetKeys
    from fleetd.deploy.health import _ProbeFile

    cfg = load_config(fleet.state / "observer.toml", _ProbeFile).bus
    heard: list[str] = []
    lock = threading.Lock()
    observer = Bus(cfg, router_wait_s=10)
    keys = FleetKeys(cfg.fleet)

    def on_info(_k, info):
        with lock:
            heard.append(info.version)

    observer.subscribe(keys.robot_info(robot_id), AgentInfo, on_info)
    forger = None
    if cert is not None:
        tls = cfg.tls.model_copy(update={"certificate": str(cert[0]), "private_key": str(cert[1])})
        forger = Bus(cfg.model_copy(update={"tls": tls}), router_wait_s=10)
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        if forger is not None:
            forger.publish(keys.robot_info(robot_id), AgentInfo(stamp_s=0.0, robot_id=robot_id, version=forge))
        time.sleep(0.5)
    observer.close()
    if forger is not None:
        forger.close()
    return heard


def test_rotating_a_boards_credentials_makes_its_old_certificate_worthless(fleet):
    creds = fleet.state / "credentials"
    old = fleet.base / "old-r2"
    old.mkdir()
    shutil.copy2(creds / "r2.pem", old / "r2.pem")
    shutil.copy2(creds / "r2.key", old / "r2.key")
    # the old certificate works before the rotation
    assert "forged-before" in _heard(fleet, "r2", 3, (old / "r2.pem", old / "r2.key"), "forged-before")

    rc, report = fleet.deploy(_inventory(fleet.hosts, BOARDS), "--rotate", "r2")
    assert rc == 0, report
    assert set(report) == {"station", "b2"}
    assert "the bus credentials" in report["b2"]["changed"]
    assert "the release's config" in report["station"]["changed"]     # its policy names r2@2 now
    subject = fleet.on("b2", "openssl x509 -noout -subject -in /etc/fleetd/bus/r2.pem")
    assert "r2@2" in subject
    heard = _heard(fleet, "r2", 7, (old / "r2.pem", old / "r2.key"), "forged-after")
    assert "forged-after" not in heard          # the old certificate names no member now
    assert fleet.v1 in heard                    # the board with the new one is heard


def test_revoking_a_stolen_board_shuts_it_out_and_leaves_it_out_of_later_deploys(fleet):
    rc, report = fleet.deploy(_inventory(fleet.hosts, BOARDS), "--revoke", "r3")
    assert rc == 0, report
    assert set(report) == {"station"} and report["station"]["status"] == "changed"
    assert fleet.on("b3", "ps -o user= -p $(cat /run/fleetd/fleet-agent.pid)") == "fleetd"   # still running
    assert _heard(fleet, "r3", 7) == []         # ... and nobody hears it
    assert fleet.v1 in _heard(fleet, "r1", 6)
    fleet.robots_when(lambda r: not r.get("r3", {"online": False})["online"], "r3 offline")
    # a plain deploy leaves the revoked board out until its id is given to a new board (--reissue)
    rc, report = fleet.deploy(_inventory(fleet.hosts, BOARDS), *REACHABLE)
    assert rc == 0 and "b3" not in report and report["b1"]["status"] == "unchanged"

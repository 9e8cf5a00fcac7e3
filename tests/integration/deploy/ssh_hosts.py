"""Machines for the deploy's tests: one real ``sshd`` per "board", each in its own network
namespace on a bridge, with its own /etc (users, units, credentials), /opt/fleetd,
/var/lib/fleetd, /var/log/fleetd and /run/fleetd bind-mounted from a directory of the test's.

The namespaces share the host's kernel and its other files (its /usr and the system Python,
as a board's own root filesystem would hold them).  systemd is not PID 1 here, so the units
are installed and verified, and `fleetd-board` starts their command lines directly.

Needs root, ``ip`` (iproute2), ``unshare``, ``sshd`` and ``ssh-keygen`` (openssh-server), and the
system's ``python3`` with ``venv``; `available` says what is missing.
"""
from __future__ import annotations

import os
import shutil
import signal
import subprocess
import time
from dataclasses import dataclass, field
from pathlib import Path

SUBNET = "10.213.0"
BRIDGE = "fdbr0"
CONTROLLER_IP = f"{SUBNET}.1"
BIND = ("/etc", "/opt/fleetd", "/var/lib/fleetd", "/var/log/fleetd", "/run/fleetd")


def available() -> str | None:
    """None when this machine can make the hosts, else what it lacks."""
    if os.geteuid() != 0:
        return "needs root (network namespaces)"
    for tool in ("ip", "unshare", "ssh-keygen", "ssh"):
        if shutil.which(tool) is None:
            return f"{tool} not installed"
    if not Path("/usr/sbin/sshd").is_file():
        return "sshd not installed (apt-get install openssh-server)"
    if subprocess.run(["/usr/bin/python3", "-c", "import ensurepip, venv"], capture_output=True).returncode != 0:
        return "the system's python3 has no venv (apt-get install python3-venv)"
    return None


def _sh(*cmd: str, check: bool = True) -> subprocess.CompletedProcess:
    return subprocess.run(cmd, check=check, capture_output=True, text=True)


@dataclass
class SshHost:
    name: str
    ip: str
    root: Path
    netns: str
    proc: subprocess.Popen | None = None
    mounts: dict[str, Path] = field(default_factory=dict)

    def path(self, inside: str) -> Path:
        """Where a path of the host's own tree (under a bound directory) is on the test's side."""
        for mount, there in sorted(self.mounts.items(), key=lambda kv: -len(kv[0])):
            if inside == mount or inside.startswith(mount + "/"):
                return there / inside[len(mount):].lstrip("/")
        raise ValueError(f"{inside} is not in a directory of {self.name}'s own")

    def run(self, command: str, timeout: float = 60) -> subprocess.CompletedProcess:
        """``command`` in the host's namespaces (its network and its mounts), as root."""
        pid = self.proc.pid
        return subprocess.run(["nsenter", "-t", str(pid), "-n", "-m", "sh", "-c", command], capture_output=True,
                              text=True, timeout=timeout)


class SshHosts:
    """A bridge and ``names`` hosts on it (10.213.0.2, .3, ...), the test's SSH key authorised on each."""

    def __init__(self, base: Path, names: list[str]):
        self.base = base
        self.key = base / "id_ed25519"
        self.known_hosts = base / "known_hosts"
        self.hosts: dict[str, SshHost] = {}
        _sh("ssh-keygen", "-q", "-t", "ed25519", "-N", "", "-f", str(self.key))
        self.known_hosts.write_text("")
        self._bridge()
        try:
            for k, name in enumerate(names):
                self.hosts[name] = self._host(name, f"{SUBNET}.{k + 2}")
        except BaseException:
            self.close()
            raise

    def _bridge(self) -> None:
        _sh("ip", "link", "del", BRIDGE, check=False)
        _sh("ip", "link", "add", BRIDGE, "type", "bridge")
        _sh("ip", "addr", "add", f"{CONTROLLER_IP}/24", "dev", BRIDGE)
        _sh("ip", "link", "set", BRIDGE, "up")

    def _host(self, name: str, ip: str) -> SshHost:
        netns = f"fd-{name}"
        veth = f"fdv-{name}"[:15]
        _sh("ip", "netns", "del", netns, check=False)       # left by a run that was killed
        _sh("ip", "link", "del", veth, check=False)
        _sh("ip", "netns", "add", netns)
        _sh("ip", "link", "add", veth, "type", "veth", "peer", "name", "eth0", "netns", netns)
        _sh("ip", "link", "set", veth, "master", BRIDGE, "up")
        for cmd in (["ip", "addr", "add", f"{ip}/24", "dev", "eth0"], ["ip", "link", "set", "eth0", "up"],
                    ["ip", "link", "set", "lo", "up"], ["ip", "route", "add", "default", "via", CONTROLLER_IP]):
            _sh("ip", "netns", "exec", netns, *cmd)
        root = self.base / name
        mounts = {}
        for inside in BIND:
            there = root / inside.strip("/").replace("/", "_")
            if inside == "/etc":
                shutil.copytree("/etc", there, symlinks=True)
                shutil.rmtree(there / "systemd" / "system", ignore_errors=True)
                (there / "systemd" / "system").mkdir(parents=True)
            else:
                there.mkdir(parents=True)
                Path(inside).mkdir(parents=True, exist_ok=True)      # the mount point on the host
            mounts[inside] = there
        host_key = root / "ssh_host_ed25519_key"
        _sh("ssh-keygen", "-q", "-t", "ed25519", "-N", "", "-f", str(host_key))
        (root / "authorized_keys").write_text(Path(f"{self.key}.pub").read_text())
        (root / "sshd_config").write_text(
            f"ListenAddress {ip}\nPort 22\nHostKey {host_key}\nPermitRootLogin prohibit-password\n"
            f"PasswordAuthentication no\nKbdInteractiveAuthentication no\nUsePAM no\nStrictModes no\n"
            f"AuthorizedKeysFile {root / 'authorized_keys'}\nPidFile none\nSubsystem sftp internal-sftp\n"
            f"MaxStartups 50\nMaxSessions 50\nLogLevel ERROR\n")
        binds = "; ".join(f"mount --bind {there} {inside}" for inside, there in mounts.items())
        script = f"mount --make-rprivate /; {binds}; mkdir -p /run/sshd; exec /usr/sbin/sshd -D -e -f {root / 'sshd_config'}"
        log = open(root / "sshd.log", "w")
        proc = subprocess.Popen(["ip", "netns", "exec", netns, "unshare", "--mount", "sh", "-c", script],
                                stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
        host = SshHost(name, ip, root, netns, proc, mounts)
        self._wait_for_sshd(host)
        return host

    def _wait_for_sshd(self, host: SshHost, timeout_s: float = 30.0) -> None:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if host.proc.poll() is not None:
                raise RuntimeError(f"sshd of {host.name} exited: {(host.root / 'sshd.log').read_text()}")
            probe = subprocess.run(["ssh", "-i", str(self.key), "-o", "BatchMode=yes", "-o", "ConnectTimeout=2",
                                    "-o", "StrictHostKeyChecking=no", "-o", "UserKnownHostsFile=/dev/null",
                                    f"root@{host.ip}", "true"], capture_output=True)
            if probe.returncode == 0:
                return
            time.sleep(0.3)
        raise RuntimeError(f"sshd of {host.name} did not answer within {timeout_s:g} s")

    def kill_services(self, host: SshHost) -> None:
        """Every process started in the host's mount namespace but sshd (the services it ran)."""
        host.run("for f in /run/fleetd/*.pid; do [ -f \"$f\" ] && kill -TERM -\"$(cat \"$f\")\" 2>/dev/null; done; true")

    def close(self) -> None:
        for host in self.hosts.values():
            if host.proc is not None and host.proc.poll() is None:
                try:
                    self.kill_services(host)
                    time.sleep(0.5)
                    host.run("for f in /run/fleetd/*.pid; do [ -f \"$f\" ] && kill -KILL -\"$(cat \"$f\")\" 2>/dev/null; done; true")
                except Exception:
                    pass
                os.killpg(host.proc.pid, signal.SIGTERM)
                try:
                    host.proc.wait(5)
                except subprocess.TimeoutExpired:
                    os.killpg(host.proc.pid, signal.SIGKILL)
            _sh("ip", "netns", "del", host.netns, check=False)
        _sh("ip", "link", "del", BRIDGE, check=False)

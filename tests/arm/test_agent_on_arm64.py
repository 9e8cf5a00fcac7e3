"""The agent on ARM (`make test-arm`; not in `make test`: the root filesystem takes minutes).

An arm64 Debian root filesystem (`arm_root`), the agent installed into it from the wheel and
the aarch64 wheelhouse exactly as the deploy installs it on a board, then run there under
qemu-user against the simulator and fleetd on this machine: robot r1 of ``arm_solo.toml`` goes
out, turns round and comes back.  The same mission is then flown with the agent on this
machine, and both agents' CPU is printed side by side (the figure in docs/deploy.md).
"""
from __future__ import annotations

import os
import subprocess
import time
import tomllib
from pathlib import Path

import psutil
import pytest
import tomli_w

from tests.arm import arm_root
from tests.conftest import free_port, free_port_range

pytestmark = [pytest.mark.skipif(arm_root.missing() is not None or os.geteuid() != 0,
                                 reason=f"arm64 run: {arm_root.missing() or 'needs root (chroot, binfmt_misc)'}"),
              pytest.mark.timeout(3600)]

SCENARIO = Path(__file__).with_name("arm_solo.toml")


def _mission(stack, agent: subprocess.Popen, timeout_s: float = 600.0) -> tuple[dict, float, float]:
    """Wait for the fleet, run the mission to its end; returns (the last /fleet, the agent's CPU
    seconds during the mission, the mission's wall seconds)."""
    stack.wait_online(timeout_s=timeout_s)
    proc = psutil.Process(agent.pid)
    cpu0, wall0 = sum(proc.cpu_times()[:2]), time.monotonic()
    stack.start_mission()
    started, fleet = False, {}
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        assert agent.poll() is None, f"the agent exited with {agent.returncode}"
        status, fleet = stack.request("GET", "/fleet")
        if status == 200:
            started = started or fleet["coordinator_state"] != "initial"
            if started and fleet["coordinator_state"] == "initial":
                break
        time.sleep(0.5)
    return fleet, sum(proc.cpu_times()[:2]) - cpu0, time.monotonic() - wall0


def _arm_agent_config(stack, rootfs: Path) -> str:
    """The stack's agent config for r1, its bus files where the deploy puts them on a board."""
    cfg = tomllib.loads((stack.run_dir / "agent-r1.toml").read_text())
    bus_dir = rootfs / "etc/fleetd/bus"
    m = stack.credentials.member("r1")
    for src, name in ((stack.credentials.ca_certificate, "ca.pem"), (m.certificate, "r1.pem"), (m.private_key, "r1.key")):
        (bus_dir / name).write_bytes(src.read_bytes())
        os.chmod(bus_dir / name, 0o640)
    arm_root.chroot(rootfs, "/bin/chgrp", "-R", "fleetd", "/etc/fleetd/bus")
    cfg["bus"]["tls"] = {"root_ca_certificate": "/etc/fleetd/bus/ca.pem", "certificate": "/etc/fleetd/bus/r1.pem",
                         "private_key": "/etc/fleetd/bus/r1.key"}
    return tomli_w.dumps(cfg)


def _stack(run_dir: Path):
    from sim_backends.runtime.launch import Stack

    return Stack(SCENARIO, run_dir, base_port=free_port_range(8), api_port=free_port(), with_drone=False)


def test_the_agent_runs_a_mission_from_an_arm64_root(tmp_path):
    from fleetd.deploy.build import source_version

    try:
        arm_root.ensure_binfmt()
    except (OSError, subprocess.CalledProcessError) as exc:
        pytest.skip(f"this machine's kernel cannot run arm64 programs through qemu (binfmt_misc: {exc})")
    t0 = time.monotonic()
    rootfs = arm_root.build_rootfs()
    print(f"\narm64 root filesystem: {time.monotonic() - t0:.0f} s (debootstrap, or kept from before)")

    stack = _stack(tmp_path / "arm")
    try:
        stack.write_configs()
        t0 = time.monotonic()
        version, release = arm_root.install_agent(rootfs, tmp_path / "deploy")
        arm_root.activate(rootfs, version, release, _arm_agent_config(stack, rootfs))
        print(f"agent {version} installed in the arm64 root: {time.monotonic() - t0:.0f} s")
        assert version == source_version(arm_root.ROOT)
        stack.start(["sim", "fleetd"])
        log = open(stack.run_dir / "r1.log", "wb")
        # the unit's command line (deploy/: fleet-agent.service), as the unit's user
        argv = ["/opt/fleetd/current/venv/bin/fleet-agent", "--robot-id", "r1", "--config",
                "/opt/fleetd/current/agent.toml"]
        agent = subprocess.Popen(arm_root.chroot_command(rootfs, argv, user="fleetd"), stdout=log,
                                 stderr=subprocess.STDOUT)
        stack.procs["r1"] = agent
        arch = psutil.Process(agent.pid)
        fleet, arm_cpu, arm_wall = _mission(stack, agent)
        machine = next(r for r in fleet["robots"] if r["robot_id"] == "r1")
        info = stack.request("GET", "/robots/r1")[1]
        assert fleet["mission"]["goals_reached"] == len(fleet["mission"]["goals"]) == 3, fleet["mission"]
        # the station here runs from this checkout (its installed version has no digest): "differs"
        assert machine["agent_version"] == version and machine["version_status"] in ("same", "differs")
        print(f"r1 on arm64: {info.get('agent_version')}, mission {arm_wall:.1f} s wall, "
              f"agent CPU {arm_cpu:.2f} s = {100 * arm_cpu / arm_wall:.1f} % of a core (qemu-aarch64, pid {arch.pid})")
    finally:
        stack.stop()

    host = _stack(tmp_path / "host")
    try:
        host.start()
        fleet, host_cpu, host_wall = _mission(host, host.procs["r1"])
        assert fleet["mission"]["goals_reached"] == 3
    finally:
        host.stop()
    arm_pct, host_pct = 100 * arm_cpu / arm_wall, 100 * host_cpu / host_wall
    print(f"agent CPU, same mission: arm64 under qemu {arm_pct:.1f} % of a core, this machine's x86_64 "
          f"{host_pct:.1f} %: x{arm_pct / host_pct:.1f}")

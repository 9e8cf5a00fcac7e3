"""An arm64 Debian root filesystem (a Raspberry Pi's userland) on this x86_64 machine, and the
agent installed into it the way the deploy installs it on a board (docs/deploy.md).

* `ensure_binfmt`: the kernel runs arm64 programs through ``qemu-aarch64-static`` (the
  binfmt_misc entry Debian's qemu-user-static ships, registered here when nothing did).
* `build_rootfs`: ``debootstrap --arch=arm64`` of Debian 12 with Python and venv (about four
  minutes here); kept under ``build/arm64-rootfs`` and reused.
* `install_agent`: the fleetd user, the aarch64 wheelhouse (built by `fleetd.deploy.build`),
  then ``fleetd-board layout / install / activate`` run inside the root, as Ansible runs them.
"""
from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
ROOTFS = ROOT / "build" / "arm64-rootfs"
BINFMT = Path("/proc/sys/fs/binfmt_misc")
SUITE, MIRROR = "bookworm", "http://deb.debian.org/debian"


def missing() -> str | None:
    for tool, package in (("debootstrap", "debootstrap"), ("qemu-aarch64-static", "qemu-user-static"),
                          ("unshare", "util-linux")):
        if shutil.which(tool) is None:
            return f"{tool} not installed (apt-get install {package})"
    return None


def ensure_binfmt() -> None:
    """Register qemu-aarch64 with binfmt_misc if the machine has not (no systemd-binfmt here)."""
    if not (BINFMT / "register").exists():
        subprocess.run(["mount", "-t", "binfmt_misc", "binfmt_misc", str(BINFMT)], check=True)
    if not (BINFMT / "qemu-aarch64").exists():
        rule = Path("/usr/lib/binfmt.d/qemu-aarch64.conf").read_text().strip()
        (BINFMT / "register").write_text(rule)


def chroot(rootfs: Path, *argv: str, user: str | None = None, check: bool = True,
           timeout: float = 1800) -> subprocess.CompletedProcess:
    """``argv`` run in ``rootfs`` with /proc and /dev mounted (in a private mount namespace)."""
    return subprocess.run(chroot_command(rootfs, list(argv), user), check=check, capture_output=True, text=True,
                          timeout=timeout)


def chroot_command(rootfs: Path, argv: list[str], user: str | None = None, binds: tuple[Path, ...] = ()) -> list[str]:
    mounts = [f"mount -t proc proc {rootfs}/proc", f"mount --rbind /dev {rootfs}/dev"]
    for b in binds:
        mounts += [f"mkdir -p {rootfs}{b}", f"mount --bind {b} {rootfs}{b}"]
    spec = [f"--userspec={user}:{user}"] if user else []
    quoted = " ".join(f"'{a}'" for a in argv)
    script = f"mount --make-rprivate /; {'; '.join(mounts)}; exec chroot {' '.join(spec)} {rootfs} {quoted}"
    return ["unshare", "--mount", "sh", "-c", script]


def build_rootfs(rootfs: Path = ROOTFS) -> Path:
    done = rootfs / ".fleetd-rootfs-complete"
    if done.is_file():
        return rootfs
    shutil.rmtree(rootfs, ignore_errors=True)
    rootfs.parent.mkdir(parents=True, exist_ok=True)
    run = subprocess.run(["debootstrap", "--arch=arm64", "--variant=minbase", "--include=python3,python3-venv,passwd",
                          SUITE, str(rootfs), MIRROR], capture_output=True, text=True)
    if run.returncode != 0:
        raise RuntimeError(f"debootstrap failed:\n{run.stdout[-2000:]}\n{run.stderr[-2000:]}")
    arch = chroot(rootfs, "/usr/bin/uname", "-m").stdout.strip()
    if arch != "aarch64":
        raise RuntimeError(f"the root filesystem runs as {arch!r}, not aarch64")
    done.write_text(SUITE + "\n")
    return rootfs


def install_agent(rootfs: Path, state: Path, release_id: str = "arm") -> tuple[str, str]:
    """fleetd's agent in ``rootfs`` from a wheel of this checkout, as the deploy installs it (the
    user, the directories, the venv from the wheelhouse); returns (the version, the release)."""
    from fleetd.deploy.build import build_wheel, project_root, wheelhouse, wheelhouse_archive

    wheel = build_wheel(project_root(), state / "dist")
    tar = wheelhouse_archive(wheelhouse(wheel, "aarch64", "3.11", "agent", state / "wheelhouse"))
    chroot(rootfs, "/bin/sh", "-c", "getent group fleetd >/dev/null || groupadd --system fleetd; "
           "id fleetd >/dev/null 2>&1 || useradd --system -g fleetd -s /usr/sbin/nologin -M -d /var/lib/fleetd fleetd")
    (rootfs / "opt/fleetd/bin").mkdir(parents=True, exist_ok=True)
    shutil.copy2(ROOT / "deploy/files/fleetd-board", rootfs / "opt/fleetd/bin/fleetd-board")
    board = "/opt/fleetd/bin/fleetd-board"
    release = f"{wheel.version}-{release_id}"
    chroot(rootfs, "/usr/bin/python3", board, "layout", release, "--wheelhouse", tar.stem)
    shutil.copy2(tar, rootfs / "opt/fleetd/wheelhouse" / tar.name)
    out = chroot(rootfs, "/usr/bin/python3", board, "install", wheel.version, "--wheelhouse",
                 f"/opt/fleetd/wheelhouse/{tar.name}", "--extra", "agent", "--python", "/usr/bin/python3", check=False)
    if out.returncode != 0:
        raise RuntimeError(f"install in the arm64 root failed: {out.stdout}{out.stderr}")
    return wheel.version, release


def activate(rootfs: Path, version: str, release: str, agent_toml: str) -> None:
    """The release's config written and the release made current (``fleetd-board activate``)."""
    import json

    (rootfs / "opt/fleetd/releases" / release / "agent.toml").write_text(agent_toml)
    act = json.loads(chroot(rootfs, "/usr/bin/python3", "/opt/fleetd/bin/fleetd-board", "activate", release,
                            "--version", version, "--config", "agent.toml").stdout)
    assert act["version"] == version, act

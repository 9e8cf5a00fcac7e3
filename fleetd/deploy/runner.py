"""Runs the deploy's playbooks (``deploy/*.yml``) with ``ansible-playbook`` on a prepared
inventory and reads back the per-machine report (``deploy/callback_plugins/fleetd_report.py``)."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

from fleetd.deploy.prepare import PLAYBOOKS

# A machine's status in a run that went well ("rolled back" only where ansible-playbook succeeded:
# a --rollback; a deploy's own roll-back after a failed health check fails the run).
OK = ("changed", "unchanged", "rolled back")


@dataclass
class Report:
    returncode: int
    hosts: list[dict] = field(default_factory=list)

    def status(self, host: str) -> str | None:
        return next((h["status"] for h in self.hosts if h["host"] == host), None)

    def host(self, host: str) -> dict:
        return next(h for h in self.hosts if h["host"] == host)

    @property
    def ok(self) -> bool:
        return self.returncode == 0 and all(h["status"] in OK for h in self.hosts)


def ansible_playbook() -> str:
    """The ``ansible-playbook`` beside this Python (the deploy extra installs it), else on PATH."""
    here = Path(sys.executable).parent / "ansible-playbook"
    found = str(here) if here.is_file() else shutil.which("ansible-playbook")
    if found is None:
        raise FileNotFoundError("ansible-playbook not found: install fleetd[deploy] (ansible-core)")
    return found


def command(inventory_file: Path, playbook: str, limit: list[str] | None = None) -> list[str]:
    cmd = [ansible_playbook(), "-i", str(inventory_file), str(PLAYBOOKS / playbook)]
    if limit:
        cmd += ["--limit", ",".join(limit)]
    return cmd


def run(inventory_file: Path, playbook: str, limit: list[str] | None = None, quiet: bool = False) -> Report:
    """Run ``playbook`` (``site.yml``, ``rollback.yml``) over ``inventory_file``; Ansible's own
    output goes to the terminal (or, ``quiet``, to ``<state>/ansible.log``)."""
    report_file = inventory_file.parent / "report.json"
    report_file.unlink(missing_ok=True)
    env = {**os.environ, "ANSIBLE_CONFIG": str(PLAYBOOKS / "ansible.cfg"), "FLEETD_DEPLOY_REPORT": str(report_file),
           "ANSIBLE_LOCAL_TEMP": str(inventory_file.parent / "ansible-tmp"), "ANSIBLE_NOCOLOR": "1"}
    if quiet:
        with open(inventory_file.parent / "ansible.log", "w") as log:
            rc = subprocess.run(command(inventory_file, playbook, limit), env=env, stdout=log,
                                stderr=subprocess.STDOUT).returncode
    else:
        rc = subprocess.run(command(inventory_file, playbook, limit), env=env).returncode
    try:
        hosts = json.loads(report_file.read_text())["hosts"]
    except (FileNotFoundError, ValueError, KeyError):
        hosts = []
    return Report(rc, hosts)

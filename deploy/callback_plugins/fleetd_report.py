"""Ansible callback: fleetd's per-machine deploy report.

At the end of a run it prints, for each machine, whether it was changed, unchanged, rolled
back, failed or unreachable, what changed, and the fleetd version it runs; and writes the
same as JSON to ``$FLEETD_DEPLOY_REPORT`` when that is set (`fleetd deploy` reads it).
"""
from __future__ import annotations

import json
import os

from ansible.plugins.callback import CallbackBase

DOCUMENTATION = """
    name: fleetd_report
    type: aggregate
    short_description: fleetd's per-machine deploy report
    description: what changed on each machine, and the fleetd version it runs
    requirements: []
"""


def _json_stdout(result) -> dict:
    try:
        out = json.loads(result._result.get("stdout", "") or "{}")
    except ValueError:
        return {}
    return out if isinstance(out, dict) else {}


class CallbackModule(CallbackBase):
    CALLBACK_VERSION = 2.0
    CALLBACK_TYPE = "aggregate"
    CALLBACK_NAME = "fleetd_report"
    CALLBACK_NEEDS_ENABLED = True

    def __init__(self):
        super().__init__()
        self.hosts: dict[str, dict] = {}

    def _host(self, result) -> dict:
        name = result._host.get_name()
        return self.hosts.setdefault(name, {"host": name, "changed": [], "status": "unchanged", "version": None,
                                            "message": ""})

    def _note(self, result) -> None:
        h = self._host(result)
        out = _json_stdout(result)
        if out.get("version"):
            h["version"] = out["version"]
        if "rolled_back_from" in out:
            h["status"] = "rolled back"
            h["rolled_back_from"] = out["rolled_back_from"]

    def v2_runner_on_ok(self, result):
        h = self._host(result)
        self._note(result)
        if result._result.get("changed") and not result._task.get_name().startswith("health"):
            h["changed"].append(result._task.get_name().split(" (")[0])
            if h["status"] == "unchanged":
                h["status"] = "changed"

    def v2_runner_on_failed(self, result, ignore_errors=False):
        if ignore_errors:
            return
        h = self._host(result)
        msg = result._result.get("msg") or result._result.get("stderr") or ""
        if h["status"] != "rolled back":
            h["status"] = "failed"
        h["message"] = str(msg).strip()[-600:]

    def v2_runner_on_unreachable(self, result):
        h = self._host(result)
        h["status"] = "unreachable"
        h["message"] = str(result._result.get("msg", "")).strip()[-600:]

    def v2_playbook_on_stats(self, stats):
        rows = [self.hosts[h] for h in sorted(self.hosts)]
        self._display.display("\nfleetd deploy report")
        for h in rows:
            what = ", ".join(h["changed"]) if h["changed"] else "nothing changed"
            line = f"  {h['host']:<16} {h['status']:<12} fleetd {h['version'] or '?':<22} {what}"
            self._display.display(line)
            if h["message"]:
                self._display.display(f"  {'':<16} {h['message']}")
        path = os.environ.get("FLEETD_DEPLOY_REPORT")
        if path:
            with open(path, "w") as f:
                json.dump({"hosts": rows}, f, indent=2)

"""A robot board installs only the agent: it must run without the station's packages."""
import subprocess
import sys

BLOCK = ("import sys\n"
         "for m in ('fastapi', 'uvicorn', 'starlette', 'tomli_w', 'fleetd', 'sim_backends'):\n"
         "    sys.modules[m] = None\n")


def test_agent_imports_without_station_dependencies():
    code = BLOCK + ("import agents.cli.main, agents.runtime.agent_runtime, agents.drivers\n"
                    "from agents.drivers.driver import driver_factory\n"
                    "driver_factory('sim')\n"
                    "print('ok')\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "ok"


def test_agent_cli_help_runs_without_station_dependencies():
    code = BLOCK + "import sys; sys.argv = ['fleet-agent', '--help']\nfrom agents.cli.main import main\nmain()\n"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0 and "--robot-id" in out.stdout

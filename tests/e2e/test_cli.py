"""The console scripts as a user runs them."""
import json
import os
import signal
import subprocess
import sys
import urllib.request

import psutil
import pytest

from tests.conftest import free_port, free_port_range, wait_for

pytestmark = pytest.mark.e2e
PY = sys.executable
REQUIRED = {"success", "sim_time_s", "wall_time_s", "goals_reached", "collisions", "min_robot_distance_m",
            "formation_error_mean_m", "formation_error_max_m"}


def test_headless_run_prints_metrics_json_last():
    out = subprocess.run([PY, "-m", "sim_backends.cli.main", "run", "--scenario", "default", "--headless"],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    metrics = json.loads(out.stdout.strip().splitlines()[-1])
    assert REQUIRED <= set(metrics)
    assert metrics["success"] is True and metrics["collisions"] == 0 and metrics["goals_reached"] == 2


def test_failed_mission_exits_nonzero():
    out = subprocess.run([PY, "-m", "sim_backends.cli.main", "run", "--headless", "--time-limit", "5"],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 1
    assert json.loads(out.stdout.strip().splitlines()[-1])["success"] is False


@pytest.mark.parametrize("value", ["2", "2,x", "2,3", "2,0"])
def test_bad_station_stalls_are_named(value):
    out = subprocess.run([PY, "-m", "sim_backends.cli.main", "run", "--headless", "--station-stalls", value],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and f"--station-stalls {value!r}" in out.stderr and "0 < STALL_S < EVERY_S" in out.stderr


@pytest.mark.parametrize("argv,needle", [
    (["fleetd.cli.main", "--config", "{bad}"], "key 'mission.speed' is not known"),
    (["agents.cli.main", "--robot-id", "r1", "--config", "{bad}"], "key 'mission' is not known"),
    (["sim_backends.cli.main", "run", "--headless", "--scenario", "{bad}"], "key 'mission.speed' is not known"),
])
def test_bad_config_names_file_and_key(tmp_path, argv, needle):
    bad = tmp_path / "bad.toml"
    bad.write_text("[mission]\nspeed = 3\n")
    out = subprocess.run([PY, "-m", *[a.replace("{bad}", str(bad)) for a in argv]], capture_output=True, text=True,
                         timeout=60)
    assert out.returncode == 2
    assert str(bad) in out.stderr and needle in out.stderr


@pytest.mark.parametrize("argv", [
    ["fleetd.cli.main", "--config", "{cfg}", "--port", "{port}"],
    ["agents.cli.main", "--robot-id", "r1", "--config", "{cfg}"],
    ["sim_backends.cli.main", "serve", "--scenario", "default", "--listen", "{listen}"],
])
def test_a_taken_bus_endpoint_is_named_without_a_traceback(tmp_path, argv):
    import socket

    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        listen = f"tcp/127.0.0.1:{taken.getsockname()[1]}"
        cfg = tmp_path / "c.toml"
        cfg.write_text(f'[bus]\nlisten = ["{listen}"]\n')
        subs = {"{cfg}": str(cfg), "{port}": str(free_port()), "{listen}": listen}
        out = subprocess.run([PY, "-m", *[subs.get(a, a) for a in argv]], capture_output=True, text=True, timeout=60)
    assert out.returncode == 1
    assert "cannot open the bus" in out.stderr and listen in out.stderr and "Traceback" not in out.stderr


@pytest.mark.parametrize("how", ["sigterm", "group_sigterm", "ctrl_c"])
def test_demo_runs_the_mission_and_shuts_every_child_down(tmp_path, how):
    """SIGTERM to the launcher; SIGTERM to the whole process group (as a service manager or ``kill -TERM
    -PGID`` sends it); Ctrl-C as a terminal sends it, SIGINT to the group.  Children signalled with the
    group must not then be killed by the launcher's SIGTERM mid-shutdown (exit -15)."""
    port = free_port()
    proc = subprocess.Popen([PY, "-m", "sim_backends.cli.main", "run", "--scenario", "default", "--speed", "4",
                             "--port", str(port), "--run-dir", str(tmp_path / "demo"),
                             "--bus-port", str(free_port_range(8))],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env={**os.environ, "PYTHONUNBUFFERED": "1"}, start_new_session=True)
    try:
        token_file = tmp_path / "demo" / "operator.token"

        def started():
            # the demo writes its operator token for the person who started it, mode 0600
            try:
                req = urllib.request.Request(f"http://127.0.0.1:{port}/api/v1/mission",
                                             headers={"Authorization": f"Bearer {token_file.read_text().strip()}"})
                with urllib.request.urlopen(req, timeout=2) as r:
                    return json.loads(r.read())["state"] != "initial"
            except OSError:
                return False
        wait_for(started, 90, "the demo's mission to start", poll_s=0.3)
        children = psutil.Process(proc.pid).children(recursive=True)
        assert len(children) >= 6   # simulator, fleetd, four agents
        if how == "sigterm":
            proc.send_signal(signal.SIGTERM)
        else:
            os.killpg(proc.pid, signal.SIGTERM if how == "group_sigterm" else signal.SIGINT)
        output, _ = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0
    assert "http://127.0.0.1" in output and "mission started" in output and str(token_file) in output
    # the dashboard's URL, and a link that signs it in as the operator (the token after '#')
    assert f"/#token={token_file.read_text().strip()}" in output and "dashboard:" in output
    assert (token_file.stat().st_mode & 0o777) == 0o600
    assert "stopped: sim=0, fleetd=0, r1=0, r2=0, r3=0, r4=0" in output
    gone = wait_for(lambda: not any(c.is_running() and c.status() != psutil.STATUS_ZOMBIE for c in children), 10,
                    "every child process to exit")
    assert gone


def test_fleetd_makes_an_operator_token_on_first_start_and_users_manages_them(tmp_path):
    """Issue 13 part 4: the first start with authentication makes the `operator` user and shows its
    token once; `fleetd users` adds, lists and revokes; a non-loopback bind without auth is refused."""
    port = free_port()
    cfg = tmp_path / "station.toml"
    cfg.write_text(f'data_dir = "{tmp_path / "data"}"\n[bus]\nlisten = ["tcp/127.0.0.1:{free_port()}"]\n'
                   f'[api]\nport = {port}\n')

    def start_and_read_token() -> str | None:
        proc = subprocess.Popen([PY, "-m", "fleetd.cli.main", "--config", str(cfg)], stderr=subprocess.PIPE, text=True)
        try:
            def answers():
                try:
                    urllib.request.urlopen(f"http://127.0.0.1:{port}/openapi.json", timeout=1).close()
                    return True
                except OSError:
                    return False
            wait_for(answers, 60, "fleetd's API")
        finally:
            proc.send_signal(signal.SIGTERM)
            _, err = proc.communicate(timeout=30)
        lines = err.splitlines()
        at = next((i for i, line in enumerate(lines) if "first start" in line), None)
        return lines[at + 1].strip() if at is not None else None

    token = start_and_read_token()
    assert token and start_and_read_token() is None        # shown once, on the first start only

    def users(*args):
        return subprocess.run([PY, "-m", "fleetd.cli.main", "users", "--config", str(cfg), *args],
                              capture_output=True, text=True, timeout=60)
    viewer = users("add", "wall-screen", "--role", "viewer")
    assert viewer.returncode == 0 and len(viewer.stdout.strip()) >= 40
    assert users("list").stdout.split() == ["operator", "operator", "wall-screen", "viewer"]
    assert users("remove", "wall-screen").returncode == 0 and users("remove", "wall-screen").returncode == 1
    stored = (tmp_path / "data" / "users.json").read_text()
    assert token not in stored and viewer.stdout.strip() not in stored

    cfg.write_text(cfg.read_text().replace("[api]\n", '[api]\nhost = "0.0.0.0"\nauth = {enabled = false}\n'))
    out = subprocess.run([PY, "-m", "fleetd.cli.main", "--config", str(cfg)], capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and "without authentication" in out.stderr and "Traceback" not in out.stderr

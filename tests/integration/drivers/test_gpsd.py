"""The gpsd driver against the real gpsd, fed by gpsfake with real receivers' logs (../shared/data/gps):
every fix it reports is one of the log's own positions, converted to the local frame, with the
receiver's error estimate as its 1-sigma; and the NMEA the simulator writes reaches it through gpsd."""
import math
import shutil
import subprocess
import time

import pytest

from agents.config.drivers import GeoOrigin, GpsdConfig
from agents.drivers.gpsd import GpsdReceiver
from agents.geometry.geodesy import LocalFrame
from agents.runtime.clock import WallClock
from tests.conftest import free_port, wait_for


def log_positions(path):
    """(lat, lon) of every GGA with a fix and every valid RMC of an NMEA log."""
    out = []
    for line in path.read_text(errors="replace").splitlines():
        f = line.split("*")[0].split(",")
        if f[0].endswith("GGA") and len(f) > 6 and f[6] not in ("", "0") and f[2]:
            lat, ns, lon, ew = f[2], f[3], f[4], f[5]
        elif f[0].endswith("RMC") and len(f) > 6 and f[2] == "A" and f[3]:
            lat, ns, lon, ew = f[3], f[4], f[5], f[6]
        else:
            continue
        la = (int(lat[:2]) + float(lat[2:]) / 60) * (-1 if ns == "S" else 1)
        lo = (int(lon[:3]) + float(lon[3:]) / 60) * (-1 if ew == "W" else 1)
        out.append((la, lo))
    return out


@pytest.fixture
def gpsfake():
    if shutil.which("gpsfake") is None:
        pytest.skip("gpsfake is not installed (Debian: apt-get install gpsd gpsd-clients; .ci/run installs it)")
    procs = []

    def replay(log, port):
        p = subprocess.Popen(["gpsfake", "-1", "-q", "-c", "0.02", "-P", str(port), str(log)],
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        procs.append(p)
        return p
    yield replay
    for p in procs:
        p.terminate()
        try:
            p.wait(5)
        except subprocess.TimeoutExpired:        # it waits for its gpsd and clients: no more patience
            p.kill()
            p.wait(5)


@pytest.mark.parametrize("name", ["haicom-305N.log", "sirfstarv-nmea.log"])
def test_the_fixes_are_the_logs_own_positions(shared_data, gpsfake, name):
    log = shared_data / "gps" / name
    truth = log_positions(log)
    assert truth, f"{log}: no fixes in the log"
    origin = GeoOrigin(lat_deg=truth[0][0], lon_deg=truth[0][1], alt_m=0.0)
    frame = LocalFrame(origin.lat_deg, origin.lon_deg, 0.0)
    expected = [frame.to_local(la, lo, 0.0)[:2] for la, lo in truth]
    port = free_port()
    proc = gpsfake(log, port)
    rx = GpsdReceiver(GpsdConfig(port=port, min_mode=2), origin, WallClock(), "r1")
    rx.retry_s = 0.2
    rx.start()
    fixes = []
    last = [time.monotonic()]
    try:
        def done():        # the log replayed: gpsfake exits, or (it waits for its client) nothing new for 3 s
            new = rx.drain()
            if new:
                fixes.extend(new)
                last[0] = time.monotonic()
            return proc.poll() is not None or (fixes and time.monotonic() - last[0] > 3.0)
        wait_for(done, 120, "gpsfake to replay the log")
        fixes.extend(rx.drain())
    finally:
        rx.stop()
    assert len(fixes) >= 0.5 * len(set(truth)) / 2, f"{len(fixes)} fixes from {len(truth)} positions in the log"
    for fx in fixes:
        nearest = min(math.hypot(fx.x_m - x, fx.y_m - y) for x, y in expected)
        assert nearest < 0.05, f"a fix {nearest:.3f} m from every position of the log"
        assert 0.02 <= fx.std_m < 200 and math.isfinite(fx.std_m)
    if name.startswith("sirfstarv"):     # a receiver at rest: its fixes within a metre or so of each other
        mx = sum(f.x_m for f in fixes) / len(fixes)
        my = sum(f.y_m for f in fixes) / len(fixes)
        assert max(math.hypot(f.x_m - mx, f.y_m - my) for f in fixes) < 3.0


def test_the_simulators_nmea_reaches_the_driver_through_gpsd(tmp_path):
    from sim_backends.devices.gnss import NmeaReceiver, gpsd_binary, start_gpsd
    from sim_backends.devices.pty_port import PtyPort

    if gpsd_binary() is None:
        pytest.skip("gpsd is not installed (Debian: apt-get install gpsd; .ci/run installs it)")
    origin = GeoOrigin(lat_deg=50.8197, lon_deg=-0.1366, alt_m=10.0)
    rx_dev = NmeaReceiver(PtyPort(tmp_path / "gps"), LocalFrame(origin.lat_deg, origin.lon_deg, origin.alt_m))
    port = free_port()
    gpsd = start_gpsd(tmp_path / "gps", port, tmp_path / "gpsd.sock", tmp_path / "gpsd.log")
    rx = GpsdReceiver(GpsdConfig(port=port), origin, WallClock(), "r1")
    rx.retry_s = 0.2
    rx.start()
    got = []
    try:
        def arrived():
            rx_dev.on_fix(len(got) * 0.2, 3.0, -2.0, 0.8)
            got.extend(rx.drain())
            return len(got) >= 3 and got
        wait_for(arrived, 30, "fixes through gpsd", poll_s=0.2)
    finally:
        rx.stop()
        gpsd.terminate()
        gpsd.wait(5)
        rx_dev.close()
    last = got[-1]
    assert math.hypot(last.x_m - 3.0, last.y_m + 2.0) < 0.01
    assert last.std_m == pytest.approx(0.8, abs=0.01), "the receiver's GST error estimate is the 1-sigma"

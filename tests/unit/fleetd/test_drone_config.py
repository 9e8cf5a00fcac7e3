"""Issue 13 part 8: a MAVLink link that leaves the machine must be signed."""
import hashlib
import subprocess
import sys

import pytest

from agents.config.loading import ConfigError, parse_config
from fleetd.config import StationConfig
from fleetd.config.station import mavlink_on_loopback
from fleetd.drone.mavlink_link import load_signing_key


def _drone(**drone):
    return parse_config({"drone": drone}, StationConfig).drone


@pytest.mark.parametrize("url", ["udpin:127.0.0.1:14550", "udpout:localhost:14550", "tcp:127.0.0.1:5760",
                                 "udpin:[::1]:14550"])
def test_a_loopback_link_may_be_unsigned(url):
    assert mavlink_on_loopback(url) and _drone(url=url).signing_key_file is None


@pytest.mark.parametrize("url", ["udpin:0.0.0.0:14550", "udpin:192.168.10.2:14550", "tcp:10.0.0.5:5760",
                                 "/dev/ttyUSB0,57600"])
def test_a_link_off_loopback_needs_a_key_or_a_bench(url, tmp_path):
    with pytest.raises(ConfigError, match="drone.signing_key_file"):
        _drone(url=url)
    assert _drone(url=url, allow_unsigned=True).allow_unsigned
    key = tmp_path / "k"
    key.write_text("00" * 32)
    assert _drone(url=url, signing_key_file=str(key)).signing_key_file == str(key)


def test_drone_key_makes_a_private_key_the_link_loads_and_never_overwrites(tmp_path):
    path = tmp_path / "mavlink.key"
    run = [sys.executable, "-m", "fleetd.cli.main", "drone-key", str(path)]
    assert subprocess.run(run, capture_output=True, timeout=60).returncode == 0
    assert len(load_signing_key(path)) == 32 and (path.stat().st_mode & 0o777) == 0o600
    assert subprocess.run(run, capture_output=True, timeout=60).returncode == 1          # exists
    again = subprocess.run(run + ["--force", "--passphrase", "swordfish"], capture_output=True, timeout=60)
    assert again.returncode == 0 and load_signing_key(path) == hashlib.sha256(b"swordfish").digest()

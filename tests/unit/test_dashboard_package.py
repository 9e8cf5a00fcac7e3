"""The dashboard ships in the wheel (issue 14): a station installed with ``pip install .[station]``
serves it with nothing else to install.  Builds the project's wheel as pip does and reads it."""
import subprocess
import sys
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_the_wheel_carries_the_built_dashboard(tmp_path):
    out = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(tmp_path), str(ROOT)],
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    wheel = next(tmp_path.glob("fleetd-*.whl"))
    names = set(zipfile.ZipFile(wheel).namelist())
    static = ROOT / "fleetd" / "dashboard" / "static"
    expected = {f"fleetd/dashboard/static/{p.relative_to(static).as_posix()}" for p in static.rglob("*") if p.is_file()}
    assert {"fleetd/dashboard/static/index.html", "fleetd/dashboard/static/app.js"} <= expected
    assert expected <= names, sorted(expected - names)

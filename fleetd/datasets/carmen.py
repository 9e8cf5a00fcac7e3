"""Read a CARMEN log (plain or gzip-compressed) into its laser scans (format: `fleetd.slam.carmen`)."""
from __future__ import annotations

import gzip
from pathlib import Path

from fleetd.slam.carmen import LaserScan, parse_flaser


def load(path: str | Path) -> list[LaserScan]:
    """The FLASER scans of ``path`` (``.gz`` read compressed); `OSError` or `ValueError` naming the file."""
    path = Path(path)
    opener = gzip.open if path.suffix == ".gz" else open
    try:
        with opener(path, "rt", encoding="ascii", errors="replace") as f:
            scans = parse_flaser(f, str(path))
    except (EOFError, gzip.BadGzipFile) as exc:
        raise ValueError(f"{path}: not a readable log: {exc}") from None
    if not scans:
        raise ValueError(f"{path}: no FLASER lines (is it a CARMEN log?)")
    return scans

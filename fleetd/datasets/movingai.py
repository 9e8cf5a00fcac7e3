"""Read a Moving AI benchmark map and its scenario file (formats: `fleetd.planning.movingai`)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from fleetd.planning.movingai import Problem, parse_map, parse_scen


def load(map_path: str | Path, scen_path: str | Path) -> tuple[np.ndarray, list[Problem]]:
    """The blocked mask of ``map_path`` and the problems of ``scen_path``; `OSError` or `ValueError` naming the file."""
    return (parse_map(Path(map_path).read_text(), str(map_path)),
            parse_scen(Path(scen_path).read_text(), str(scen_path)))

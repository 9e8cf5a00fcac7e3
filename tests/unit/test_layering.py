"""The layering of DESIGN.md, enforced by package (the rules: `tests.layering`).

Each module's layer is its package's ``LAYER``; algorithms import no I/O, clock, transport,
wire message or config class; nothing pure reads files or global randomness; `agents`
imports only what a robot board installs (the bare dependencies and the ``agent`` extra).
The table below proves the checker rejects each violation once found by hand, and the
other spellings of the same faults, injected into the real modules' text.
"""
from pathlib import Path

import pytest

from tests.layering import ROOT, TOP, check_source, check_tree, declared_layer, project_modules


def test_every_module_keeps_the_rules_of_its_layer():
    violations = check_tree()
    assert not violations, "\n".join(map(str, violations))


def test_every_package_declares_its_layer():
    packages = {p.parent for top in TOP for p in (ROOT / top).rglob("__init__.py")} - {ROOT / t for t in TOP}
    missing = sorted(str(p.relative_to(ROOT)) for p in packages if declared_layer(p) is None)
    assert not missing, f"packages without LAYER = ...: {missing}"
    assert len(project_modules()) > 100   # the walk found the tree


FILE_ACCESS = [
    "from pathlib import Path\nPath('shapes.json').read_text()\n",
    "def f(p):\n    return p.read_bytes()\n",
    "with open('x.txt') as f:\n    pass\n",
    "import numpy as np\nnp.load('x.npy')\n",
    "import numpy as np\nnp.loadtxt('x.csv')\n",
    "import cv2\ncv2.imread('x.png')\n",
    "from cv2 import imread\n",
    "import json\njson.load(f)\n",
    "def f(p, b):\n    p.write_bytes(b)\n",
    "import io\nio.open('x')\n",
]
GLOBAL_RANDOM = [
    "import numpy as np\nnp.random.rand(3)\n",
    "import numpy\nnumpy.random.normal(0, 1)\n",
    "import numpy as np\nnp.random.default_rng()\n",
    "from numpy.random import rand\n",
    "import random\n",
]
# (module it is injected into, the injected text, the rule that must catch it)
VIOLATIONS = [
    *[("fleetd/formation/shapes.py", s, "file-access") for s in FILE_ACCESS],
    *[("fleetd/station/group_formation.py", s, "file-access") for s in FILE_ACCESS[:4]],
    *[("fleetd/formation/shapes.py", s, r) for s, r in zip(GLOBAL_RANDOM, ["global-random"] * 4 + ["forbidden-module"])],
    ("sim_backends/world/world.py", GLOBAL_RANDOM[0], "global-random"),
    ("fleetd/station/group_formation.py", "import time\n", "forbidden-module"),
    ("fleetd/station/station.py", "from time import monotonic\n", "forbidden-module"),
    ("fleetd/planning/grid_search.py", "import datetime\n", "forbidden-module"),
    ("fleetd/station/station.py", "import zenoh\n", "forbidden-module"),
    ("fleetd/station/station.py", "import threading\n", "forbidden-module"),
    ("fleetd/station/station.py", "import logging\n", "forbidden-module"),
    ("fleetd/station/station.py", "from fleetd.runtime.station_runtime import StationRuntime\n", "layer"),
    ("fleetd/station/station.py", "from agents.transport.bus import Bus\n", "layer"),
    ("agents/agent/agent.py", "import numba\n", "board"),
    ("agents/agent/agent.py", "import scipy\n", "board"),
    ("agents/agent/agent.py", "import cv2\n", "board"),
    ("agents/agent/agent.py", "import matplotlib\n", "board"),
    ("agents/control/tracking.py", "def f():\n    import fastapi\n", "board"),
    ("agents/agent/agent.py", "from fleetd.station import Station\n", "board"),
    ("agents/logic/automaton.py", "from agents.wire.messages import AutomatonInput as U\n", "layer"),
    ("agents/logic/watchdog.py", "from agents.wire.messages import HaltReason\n", "layer"),
    ("fleetd/coordinator/automaton.py", "from agents.wire.messages import AutomatonInput as U\n", "layer"),
    ("agents/control/dwa.py", "from agents.config.loading import FrozenConfig\nclass DwaConfig(FrozenConfig):\n    x: int = 1\n",
     "layer"),
    ("agents/localisation/fusion.py", "from agents.config.agent import AgentConfig\n", "layer"),
    ("fleetd/perception/obstacles.py", "from pydantic import Field\n", "forbidden-module"),
    ("fleetd/planning/movingai.py", "from pathlib import Path\ndef load(p):\n    return parse_map(Path(p).read_text())\n",
     "file-access"),
    ("fleetd/formation/choice.py", "from fleetd.config import MissionConfig\n", "layer"),
    ("fleetd/mapping/occupancy.py", "from fleetd.station.map_builder import MapBuilder\n", "layer"),
    ("agents/wire/messages.py", "import threading\n", "forbidden-module"),
    ("fleetd/config/station.py", "import zenoh\n", "forbidden-module"),
    ("fleetd/loose_module.py", "X = 1\n", "no-layer"),
]


@pytest.mark.parametrize("path,snippet,rule", VIOLATIONS, ids=lambda v: v if isinstance(v, str) and "\n" not in v else None)
def test_the_checker_rejects_each_violation(path, snippet, rule):
    real = ROOT / path
    base = real.read_text() if real.exists() else ""
    assert not real.exists() or not check_source(path, base), "the module must pass before the injection"
    found = check_source(path, base + "\n" + snippet)
    assert rule in {v.rule for v in found}, f"{path} + {snippet!r} gave {[str(v) for v in found]}"


def test_a_stateful_component_among_the_algorithms_is_caught():
    """The map builder sat in fleetd/mapping (algorithms) importing the station's config and frames."""
    source = (ROOT / "fleetd/station/map_builder.py").read_text()
    assert not check_source("fleetd/station/map_builder.py", source)
    found = check_source("fleetd/mapping/map_builder.py", source)
    assert {"layer"} <= {v.rule for v in found} and any("fleetd.config" in v.detail for v in found)


def test_no_module_is_too_long():
    for rel in project_modules():
        n = len((ROOT / rel).read_text().splitlines())
        assert n <= 500, f"{rel} has {n} lines"


def test_checker_paths_are_real():
    assert all((ROOT / p).exists() for p, _, _ in VIOLATIONS if not p.endswith("loose_module.py"))
    assert isinstance(ROOT, Path)

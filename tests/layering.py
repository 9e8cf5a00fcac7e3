"""The layering rules of DESIGN.md as a checker: each module's layer comes from its package.

Every package below `agents`, `fleetd` and `sim_backends` declares its layer in its
``__init__.py`` (``LAYER = "algorithm"``); a module belongs to the layer of the nearest
package that declares one, and a module directly under a top-level package has none (an
error: it must live in a package that says what it is).

`check_source` judges one module's text as if it sat at a given path, so the tests can
hand it the real files and files with a violation injected.
"""
from __future__ import annotations

import ast
import importlib.metadata
import re
import sys
import tomllib
from dataclasses import dataclass
from functools import cache
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TOP = ("agents", "fleetd", "sim_backends")
LAYERS = ("algorithm", "contract", "config", "component", "adapter", "runtime")

# Which layers' modules a layer may import (project modules only).
MAY_IMPORT = {
    "algorithm": {"algorithm"},
    "contract": {"contract"},
    # Config validates names against the registries of what it chooses (planners, laws, drivers).
    "config": {"algorithm", "contract", "config", "adapter"},
    "component": {"algorithm", "contract", "config", "component"},
    "adapter": {"algorithm", "contract", "config", "component", "adapter", "runtime"},
    "runtime": set(LAYERS),
}
TRANSPORTS = {"zenoh", "fastapi", "starlette", "uvicorn", "pymavlink", "mavsdk", "websockets", "httpx", "httpx2",
              "requests", "urllib", "http", "socket", "ssl", "select", "selectors", "asyncio"}
CLOCKS = {"time", "datetime"}
PROCESSES = {"threading", "multiprocessing", "concurrent", "subprocess", "signal", "os", "shutil", "tempfile",
             "logging"}
FILES = {"pathlib", "io", "glob", "pickle", "shelve", "sqlite3", "csv"}
# Modules each pure layer may not import (by top-level name).
FORBIDDEN = {
    "algorithm": TRANSPORTS | CLOCKS | PROCESSES | FILES | {"random", "pydantic", "tomllib"},
    "contract": TRANSPORTS | CLOCKS | PROCESSES | FILES | {"random"},
    "component": TRANSPORTS | CLOCKS | PROCESSES | FILES | {"random", "tomllib"},
    "config": TRANSPORTS | CLOCKS | PROCESSES | {"random"},
}
PURE = {"algorithm", "contract", "component"}      # no file access, no global randomness
FILE_METHODS = {"read_text", "read_bytes", "write_text", "write_bytes", "imread", "imwrite", "imreadmulti",
                "VideoCapture", "VideoWriter", "FileStorage", "loadtxt", "savetxt", "genfromtxt", "fromfile", "tofile",
                "savez", "savez_compressed", "mkdir", "unlink", "touch", "iterdir", "rglob", "rmdir"}
FILE_FUNCS = {("np", "load"), ("numpy", "load"), ("np", "save"), ("numpy", "save"), ("json", "load"),
              ("json", "dump"), ("tomllib", "load"), ("pickle", "load"), ("pickle", "dump"), ("io", "open"),
              ("os", "open"), ("cv2", "imread"), ("cv2", "imwrite")}
FILE_NAMES = {"open", "imread", "imwrite", "loadtxt", "savetxt", "genfromtxt", "fromfile"}


@dataclass(frozen=True)
class Violation:
    path: str
    line: int
    rule: str
    detail: str

    def __str__(self) -> str:
        return f"{self.path}:{self.line}: [{self.rule}] {self.detail}"


@cache
def declared_layer(package_dir: Path) -> str | None:
    init = package_dir / "__init__.py"
    if not init.exists():
        return None
    for node in ast.parse(init.read_text()).body:
        if isinstance(node, ast.Assign) and any(isinstance(t, ast.Name) and t.id == "LAYER" for t in node.targets):
            value = node.value.value if isinstance(node.value, ast.Constant) else None
            if value not in LAYERS:
                raise ValueError(f"{init}: LAYER = {value!r}; allowed: {', '.join(LAYERS)}")
            return value
    return None


def layer_of_path(rel: Path) -> str | None:
    """The layer of the module at ``rel`` (relative to the project root): its nearest declaring package's."""
    d = (ROOT / rel).parent
    while d != ROOT and d.parent != ROOT:   # the top-level packages themselves declare none
        layer = declared_layer(d)
        if layer is not None:
            return layer
        d = d.parent
    return None


def module_path(name: str) -> Path | None:
    """The file of project module ``name`` (a package's ``__init__.py``), relative to the root."""
    parts = name.split(".")
    for k in range(len(parts), 0, -1):   # `from a.b import c` may name a module a.b.c or a name in a.b
        base = ROOT.joinpath(*parts[:k])
        if (base / "__init__.py").exists():
            return (base / "__init__.py").relative_to(ROOT)
        if base.with_suffix(".py").exists():
            return base.with_suffix(".py").relative_to(ROOT)
    return None


@cache
def board_distributions() -> frozenset[str]:
    """What a robot board installs: the bare dependencies plus the ``agent`` extra, normalised names."""
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    reqs = list(project["dependencies"]) + list(project.get("optional-dependencies", {}).get("agent", []))
    return frozenset(_normalise(re.split(r"[\s<>=!~;\[]", r, maxsplit=1)[0]) for r in reqs)


def _normalise(dist: str) -> str:
    return re.sub(r"[-_.]+", "-", dist).lower()


def _imports(tree: ast.AST) -> list[tuple[int, str, list[str]]]:
    """(line, module, names imported from it) for every import, at any depth (lazy imports count)."""
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name, []) for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.append((node.lineno, node.module, [a.name for a in node.names]))
    return out


def _dotted(node: ast.AST) -> list[str]:
    parts = []
    while isinstance(node, ast.Attribute):
        parts.append(node.attr)
        node = node.value
    if isinstance(node, ast.Name):
        parts.append(node.id)
    return parts[::-1]


def check_source(rel_path: str, source: str) -> list[Violation]:
    """Every rule ``source`` breaks when it is the module at ``rel_path`` (e.g. "fleetd/formation/shapes.py")."""
    rel = Path(rel_path)
    tree = ast.parse(source)
    out: list[Violation] = []

    def bad(node_or_line, rule: str, detail: str) -> None:
        line = node_or_line if isinstance(node_or_line, int) else getattr(node_or_line, "lineno", 0)
        out.append(Violation(rel_path, line, rule, detail))

    layer = layer_of_path(rel)
    if layer is None and rel.name != "__init__.py":
        bad(1, "no-layer", f"{rel.parent} declares no LAYER: put the module in a package that says what it is")
    top = rel.parts[0]
    for line, mod, names in _imports(tree):
        head = mod.split(".")[0]
        if head in TOP:
            if top == "agents" and head != "agents":
                bad(line, "board", f"imports {mod}: a board installs only `agents`")
            target = module_path(mod)
            target_layer = layer_of_path(target) if target is not None else None
            if layer is not None and target_layer is not None and target_layer not in MAY_IMPORT[layer]:
                bad(line, "layer", f"a {layer} module imports {mod} ({target_layer})")
            continue
        if layer in FORBIDDEN and head in FORBIDDEN[layer]:
            bad(line, "forbidden-module", f"a {layer} module imports {mod}")
        if layer in PURE and mod in ("numpy.random", "numpy") and set(names) - {"Generator"} and \
                (mod == "numpy.random" or "random" in names):
            bad(line, "global-random", f"imports {', '.join(names)} from {mod}: randomness comes in as a Generator")
        if layer in PURE and head in ("cv2", "numpy") and set(names) & (FILE_NAMES | FILE_METHODS | {"load", "save"}):
            bad(line, "file-access", f"imports {', '.join(names)} from {mod}")
        if top == "agents" and head not in sys.stdlib_module_names:
            dists = {_normalise(d) for d in importlib.metadata.packages_distributions().get(head, [])}
            if not dists & board_distributions():
                bad(line, "board", f"imports {mod} ({', '.join(sorted(dists)) or 'not installed'}), which is not "
                                   f"in the agent's dependencies ({', '.join(sorted(board_distributions()))})")
    if layer in PURE:
        for node in ast.walk(tree):
            if not isinstance(node, ast.Call):
                continue
            chain = _dotted(node.func)
            attr = node.func.attr if isinstance(node.func, ast.Attribute) else None
            if len(chain) >= 3 and chain[0] in ("np", "numpy") and chain[1] == "random":
                bad(node, "global-random", f"calls {'.'.join(chain)}: randomness comes in as a Generator")
            elif isinstance(node.func, ast.Name) and node.func.id in FILE_NAMES:
                bad(node, "file-access", f"calls {node.func.id}()")
            elif attr is not None and (attr in FILE_METHODS or tuple(chain[-2:]) in FILE_FUNCS):
                bad(node, "file-access", f"calls {'.'.join(chain) or '(...).' + attr}()")
    return out


def project_modules() -> list[Path]:
    return sorted(p.relative_to(ROOT) for top in TOP for p in (ROOT / top).rglob("*.py")
                  if "__pycache__" not in p.parts)


def check_tree() -> list[Violation]:
    return [v for rel in project_modules() for v in check_source(str(rel), (ROOT / rel).read_text())]

"""What a deploy installs: the project's wheel, built once on the deploying machine, and a
wheelhouse per kind of machine (CPU, Python, extra) with every dependency as a binary wheel,
so no board needs a compiler or the internet (docs/deploy.md).

The wheel's version is the project's with the sources' digest as its local label,
``0.1.0+<sha256 of the package sources, 10 hex>``: the same sources always make the same
version (a second deploy changes nothing), and any change makes another one (an upgrade
that boards and the station report on the bus).
"""
from __future__ import annotations

import hashlib
import os
import re
import shutil
import subprocess
import sys
import tarfile
from dataclasses import dataclass
from pathlib import Path

PACKAGES = ("fleetd", "agents", "sim_backends")
TOP_FILES = ("pyproject.toml", "README.md", "LICENSE")
# Wheels built from the same sources are byte-identical (zip entry times).
SOURCE_DATE_EPOCH = "315532800"
_VERSION_LINE = re.compile(r'^version\s*=\s*"([^"]+)"\s*$', re.M)


class BuildError(RuntimeError):
    """The wheel or a wheelhouse could not be made; the message says what pip said."""


def project_root() -> Path:
    """The source tree this fleetd runs from (where ``pyproject.toml`` is)."""
    return Path(__file__).resolve().parents[2]


def source_files(root: Path) -> list[Path]:
    """The files that go into the wheel, relative to ``root``, sorted: the packages' sources and
    data (no caches, no compiled files) and the project's top files."""
    out = []
    for pkg in PACKAGES:
        for path in (root / pkg).rglob("*"):
            if path.is_file() and "__pycache__" not in path.parts and path.suffix not in (".pyc", ".pyo"):
                out.append(path.relative_to(root))
    out += [Path(f) for f in TOP_FILES if (root / f).is_file()]
    return sorted(out)


def base_version(root: Path) -> str:
    m = _VERSION_LINE.search((root / "pyproject.toml").read_text())
    if m is None:
        raise BuildError(f"{root / 'pyproject.toml'}: no version = \"...\" line")
    return m.group(1).split("+")[0]


def source_version(root: Path) -> str:
    """``<project version>+<digest>`` of the sources under ``root``."""
    h = hashlib.sha256()
    for rel in source_files(root):
        h.update(str(rel).encode() + b"\0" + (root / rel).read_bytes() + b"\0")
    return f"{base_version(root)}+{h.hexdigest()[:10]}"


@dataclass(frozen=True)
class Wheel:
    path: Path
    version: str


def build_wheel(root: Path, out_dir: Path) -> Wheel:
    """The project's wheel at its source version, in ``out_dir`` (built only if not there yet)."""
    version = source_version(root)
    out_dir.mkdir(parents=True, exist_ok=True)
    name = f"fleetd-{version}-py3-none-any.whl"
    if (out_dir / name).is_file():
        return Wheel(out_dir / name, version)
    src = out_dir / f"src-{version}"
    shutil.rmtree(src, ignore_errors=True)
    for rel in source_files(root):
        (src / rel).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(root / rel, src / rel)
    py = src / "pyproject.toml"
    py.write_text(_VERSION_LINE.sub(f'version = "{version}"', py.read_text(), count=1))
    env = {**os.environ, "SOURCE_DATE_EPOCH": SOURCE_DATE_EPOCH}
    run = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--quiet", "-w", str(out_dir), str(src)],
                         capture_output=True, text=True, env=env)
    shutil.rmtree(src, ignore_errors=True)
    shutil.rmtree(out_dir / "build", ignore_errors=True)
    if run.returncode != 0 or not (out_dir / name).is_file():
        raise BuildError(f"building the wheel failed:\n{run.stdout[-2000:]}{run.stderr[-4000:]}")
    return Wheel(out_dir / name, version)


def platform_tags(arch: str) -> list[str]:
    """pip ``--platform`` tags a Debian 12 (glibc 2.36) machine of ``arch`` takes, newest first."""
    return [f"manylinux_2_{minor}_{arch}" for minor in range(36, 16, -1)] + [f"manylinux2014_{arch}", f"linux_{arch}"]


def wheelhouse(wheel: Wheel, arch: str, python: str, extra: str, root: Path) -> Path:
    """A directory under ``root`` with ``wheel`` and every wheel its ``extra`` needs on a Linux
    ``arch`` machine with CPython ``python`` ("3.11"): what a board installs from with
    ``pip install --no-index``.  Made once per wheel version (pip's cache serves repeats)."""
    where = root / f"{arch}-cp{python.replace('.', '')}-{extra}"
    done = where / f".complete-{wheel.version}"
    if done.is_file():
        return where
    where.mkdir(parents=True, exist_ok=True)
    for old in where.glob("fleetd-*.whl"):
        old.unlink()
    for old in where.glob(".complete-*"):
        old.unlink()
    cmd = [sys.executable, "-m", "pip", "download", "--quiet", "--dest", str(where), "--only-binary=:all:",
           "--implementation", "cp", "--python-version", python,
           *(a for tag in platform_tags(arch) for a in ("--platform", tag)), f"{wheel.path}[{extra}]"]
    run = subprocess.run(cmd, capture_output=True, text=True)
    if run.returncode != 0:
        raise BuildError(f"the {arch} / Python {python} wheelhouse for fleetd[{extra}] could not be made "
                         f"(pip download; the deploying machine needs PyPI, or a mirror in pip's config):\n"
                         f"{run.stderr[-4000:]}")
    done.write_text(wheel.version + "\n")
    return where


def wheelhouse_archive(where: Path) -> Path:
    """``where`` as one uncompressed tar beside it, the same bytes for the same wheels (sorted,
    no times or owners): one file to copy and compare instead of dozens."""
    out = where.parent / f"{where.name}-{_complete_version(where)}.tar"
    if out.is_file():
        return out
    for old in where.parent.glob(f"{where.name}-*.tar"):
        old.unlink()
    tmp = out.with_suffix(".tar.tmp")
    with tarfile.open(tmp, "w", format=tarfile.PAX_FORMAT) as tar:
        for path in sorted(where.glob("*.whl")):
            info = tar.gettarinfo(str(path), arcname=path.name)
            info.mtime, info.uid, info.gid, info.uname, info.gname, info.mode = 0, 0, 0, "", "", 0o644
            with open(path, "rb") as f:
                tar.addfile(info, f)
    tmp.rename(out)
    return out


def _complete_version(where: Path) -> str:
    marks = sorted(where.glob(".complete-*"))
    if not marks:
        raise BuildError(f"{where}: not a finished wheelhouse")
    return marks[-1].name.removeprefix(".complete-")

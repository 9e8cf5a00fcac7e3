"""The operator's dashboard, served by fleetd at ``/`` from the same origin as the API.

``static/`` holds the built page (``index.html``, ``app.js``, ``app.css`` and the map library's
images): built from the TypeScript sources in ``web/`` by ``make web`` (esbuild), and committed,
so that a station installed from the wheel serves it with nothing else to install and no
internet (``tests/unit/test_dashboard_build.py`` checks the committed files are the sources'
build).  docs/dashboard.md says what the page shows.
"""
from __future__ import annotations

from pathlib import Path

LAYER = "adapter"

from fastapi import FastAPI
from fastapi.staticfiles import StaticFiles

STATIC_DIR = Path(__file__).resolve().parent / "static"


def install(app: FastAPI) -> None:
    """Serve the dashboard at ``/`` (``index.html`` for the bare path)."""
    app.mount("/", StaticFiles(directory=STATIC_DIR, html=True, check_dir=False), name="dashboard")

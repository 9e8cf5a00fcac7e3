"""The mission recordings (docs/recording.md): ``GET /api/v1/recordings`` lists the files in the
recorder's directory, ``GET /api/v1/recordings/{id}`` downloads one.  Both need the operator
role when authentication is on: a recording holds everything the station saw and did."""
from __future__ import annotations

import re
from pathlib import Path

from fastapi import APIRouter, Request
from fastapi.responses import FileResponse, JSONResponse

from fleetd.api.schemas import ErrorOut, RecordingOut
from fleetd.recording.mcap_sink import is_finished
from fleetd.runtime.station_runtime import StationRuntime

NAME = re.compile(r"^[A-Za-z0-9_.\-]+\.mcap$")
ERRORS = {403: {"model": ErrorOut}, 404: {"model": ErrorOut}}


def _err(status: int, code: str, message: str) -> JSONResponse:
    return JSONResponse(status_code=status, content=ErrorOut(error=code, message=message).model_dump())


def install(api: APIRouter, rt: StationRuntime) -> None:
    directory = rt.cfg.recording.path(rt.cfg.data_path())

    def refusal(request: Request) -> JSONResponse | None:
        user = getattr(request.state, "user", None)
        if user is not None and not user.may("operator"):
            return _err(403, "forbidden", f"user {user.name!r} is a {user.role}; recordings need an operator")
        return None

    def current() -> str | None:
        return rt.recorder.status().get("path") if rt.recorder is not None else None

    def files() -> list[Path]:
        try:
            return sorted((p for p in directory.glob("*.mcap") if p.is_file()), key=lambda p: p.name)
        except OSError:
            return []

    @api.get("/recordings", response_model=list[RecordingOut], responses=ERRORS,
             summary="The recordings in the recorder's directory, oldest first (one file per mission).")
    def list_recordings(request: Request):
        refused = refusal(request)
        if refused is not None:
            return refused
        now = current()
        out = []
        for p in files():
            try:
                st = p.stat()
            except OSError:
                continue
            out.append(RecordingOut(id=p.name, size_bytes=st.st_size, modified_s=st.st_mtime,
                                    finished=is_finished(p), recording=str(p) == now))
        return out

    @api.get("/recordings/{recording_id}", response_class=FileResponse, responses=ERRORS,
             summary="Download a recording (MCAP; Foxglove opens it).  The file being written comes as far "
                     "as its last chunk (X-Recording-Finished: false).")
    def get_recording(recording_id: str, request: Request):
        refused = refusal(request)
        if refused is not None:
            return refused
        path = directory / recording_id
        if not NAME.match(recording_id) or not path.is_file():
            known = ", ".join(p.name for p in files()[-5:]) or "none yet"
            return _err(404, "unknown_recording", f"no recording {recording_id!r} in {directory} "
                                                  f"(GET /api/v1/recordings lists them; newest: {known})")
        return FileResponse(path, media_type="application/octet-stream", filename=recording_id,
                            headers={"X-Recording-Finished": str(is_finished(path)).lower(),
                                     "Cache-Control": "no-store"})

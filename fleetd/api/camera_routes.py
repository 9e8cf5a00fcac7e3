"""The drone camera's newest frame, as the map saw it: ``GET /api/v1/camera/latest.jpg`` with the
ArUco markers it recognised outlined and labelled by robot (the dashboard's camera panel).  The
frame's footprint on the ground is in ``GET /drone`` (`footprint_m`)."""
from __future__ import annotations

import threading

import cv2
import numpy as np
from fastapi import APIRouter, Response
from fastapi.responses import JSONResponse

from fleetd.api.schemas import ErrorOut
from fleetd.perception.markers import detect_markers
from fleetd.runtime.station_runtime import StationRuntime

JPEG_QUALITY = 80


def install(api: APIRouter, rt: StationRuntime) -> None:
    cache: dict[str, tuple[int, bytes]] = {}
    lock = threading.Lock()

    @api.get("/camera/latest.jpg", response_class=Response, responses={404: {"model": ErrorOut}},
             summary="The drone camera's newest frame (JPEG), the robots' markers it recognised outlined "
                     "and labelled; X-Frame-Seq and X-Frame-Stamp say which frame.")
    def latest():
        frame = rt.map.last_frame if rt.map is not None else None
        if frame is None:
            return JSONResponse(status_code=404, content=ErrorOut(
                error="no_frame", message="no camera frame has reached the map yet").model_dump())
        with lock:
            got = cache.get("jpeg")
            if got is None or got[0] != frame.seq:
                with rt.lock:
                    by_marker = {r.state.marker_id: r.robot_id for r in rt.station.fleet.robots.values()
                                 if r.state is not None and r.state.marker_id is not None}
                img = frame.image.copy()
                for s in detect_markers(frame.image):
                    pts = s.corners_px.astype(np.int32).reshape(-1, 1, 2)
                    cv2.polylines(img, [pts], True, (0, 255, 255), 3)
                    label = by_marker.get(s.marker_id, f"#{s.marker_id}")
                    x, y = s.corners_px.min(axis=0).astype(int)
                    cv2.putText(img, label, (int(x), max(20, int(y) - 8)), cv2.FONT_HERSHEY_SIMPLEX, 1.0,
                                (0, 255, 255), 2, cv2.LINE_AA)
                ok, buf = cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY])
                got = cache["jpeg"] = (frame.seq, buf.tobytes())
        return Response(content=got[1], media_type="image/jpeg",
                        headers={"X-Frame-Seq": str(frame.seq), "X-Frame-Stamp": f"{frame.stamp_s:.3f}",
                                 "Cache-Control": "no-store"})

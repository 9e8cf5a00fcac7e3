"""Map endpoints under /api/v1/map: metadata, the mosaic and occupancy as PNG, obstacles as polygons,
the leader's lidar map, and the map-to-map transform (S5's tie of the drone map to the SLAM map).

Mapping disabled -> 404 ``mapping_disabled``; no frame placed yet -> 404 ``map_empty`` for
the images and the polygons (the metadata says ``available: false``).
"""
from __future__ import annotations

import math

import cv2
from fastapi import APIRouter, Response
from fastapi.responses import JSONResponse

from fleetd.api.schemas import (
    ErrorOut,
    KnownMapOut,
    KnownObstacleOut,
    MapFramesOut,
    MapImageOut,
    MapOut,
    MapTransformOut,
    ObstacleOut,
    ObstaclesOut,
    OccupancyOut,
    SimilarityOut,
)
from fleetd.datasets.trajectory_files import map_image
from fleetd.runtime.map_service import MapService
from fleetd.runtime.station_runtime import StationRuntime

ERRORS = {404: {"model": ErrorOut}}


def _err(code: str, message: str) -> JSONResponse:
    return JSONResponse(status_code=404, content=ErrorOut(error=code, message=message).model_dump())


def map_view(svc: MapService, now_s: float, drone_link: str | None) -> MapOut:
    st = svc.stats()
    layers = svc.layers
    t = svc.timings
    growing, why = svc.growth(now_s, drone_link)
    out = MapOut(
        growing=growing, not_growing_because=why, restored=svc.restored, last_placed_s=svc.last_placed_s,
        available=layers is not None, version=svc.version, stamp_s=layers.stamp_s if layers else None,
        frames=MapFramesOut(received=st["frames"], seeded=st["seeded"], registered=st["registered"],
                            rejected=st["rejected"], rejected_by_reason=st["rejected_by_reason"],
                            markers_seen=st["markers_seen"]),
        tiles=st["tiles"], hot_tiles=st["hot_tiles"], memory_bytes=st["memory_bytes"], georef_offset_m=st["georef_offset_m"],
        georef_frames=st["georef_frames"], frame_ms_mean=round(t.frame_ms_mean, 2),
        frame_ms_max=round(t.frame_ms_max, 2), layers_ms=round(t.layers_ms_last, 2))
    if layers is None:
        return out
    h, w = layers.seen.shape
    out.mosaic = MapImageOut(width_px=w, height_px=h, res_m=layers.res_m, px_to_world=layers.px_to_world.tolist(),
                             extent_m=layers.extent_m())
    occ = layers.occupancy
    if occ is not None:
        out.occupancy = OccupancyOut(res_m=occ.res_m, x0_m=occ.x0_m, y0_m=occ.y0_m, width=occ.shape[1],
                                     height=occ.shape[0], inflate_m=svc.cfg.occupancy.inflate_m, cells=occ.counts())
    out.obstacles = len(layers.obstacles_m)
    return out


def transform_view(svc: MapService) -> MapTransformOut:
    st = svc.stats()
    t, last = st["tie"], st["tie_last"]
    good = svc.tie.answered
    out = MapTransformOut(enabled=svc.tie.params.enabled, tied=st["ties"] > 0,
                          transform=SimilarityOut(theta_deg=round(math.degrees(t.theta_rad), 4), scale=round(t.scale, 5),
                                                  tx_m=round(t.tx_m, 4), ty_m=round(t.ty_m, 4)),
                          ties=st["ties"], refusals=st["tie_refusals"], georef_offset_m=st["georef_offset_m"])
    if good is not None:
        out.confidence, out.pairs = round(good.confidence, 4), good.pairs
    if last is not None:
        out.stamp_s, out.last_tied, out.last_reason = last.stamp_s, last.tied, last.reason
    return out


def install(api: APIRouter, rt: StationRuntime) -> None:
    disabled = "mapping is disabled (mapping.enabled = false in the station config)"

    @api.get("/map", response_model=MapOut, responses=ERRORS, summary="The global map's state and georeference.")
    def get_map():
        if rt.map is None:
            return _err("mapping_disabled", disabled)
        telemetry = rt.drone_link.telemetry() if rt.drone is not None else None
        return map_view(rt.map, rt.now(), telemetry.link.value if telemetry is not None else None)

    def image(kind: str):
        def handler():
            if rt.map is None:
                return _err("mapping_disabled", disabled)
            data = rt.map.png(kind)
            if data is None:
                return _err("map_empty", "no frame has been placed in the map yet")
            return Response(content=data, media_type="image/png",
                            headers={"X-Map-Version": str(rt.map.version), "Cache-Control": "no-store"})
        handler.__name__ = f"get_map_{kind}"
        return handler

    api.add_api_route("/map/mosaic.png", image("mosaic"), methods=["GET"], responses=ERRORS,
                      summary="The mosaic, BGRA PNG, transparent where unseen; georeference in GET /map.",
                      response_class=Response)
    api.add_api_route("/map/occupancy.png", image("occupancy"), methods=["GET"], responses=ERRORS,
                      summary="The occupancy grid, north-up: unknown 128, free 255, occupied 0.",
                      response_class=Response)

    @api.get("/map/local", responses=ERRORS, response_class=Response,
             summary="The leader's lidar map (S4's log-odds grid on the planning grid), PNG in the ROS "
                     "map_server convention: 0 occupied, 254 free, 205 unknown, north up; its resolution "
                     "and the world position of its lower-left corner in the X-Map-Resolution and "
                     "X-Map-Origin headers (metres).")
    def get_map_local():
        with rt.lock:
            layer = rt.station.route.layer
            if layer is None:
                return _err("no_local_map", "the planner has no grid (planner straight_line): nothing to map on")
            occupied, free = layer.lidar.occupied(), layer.lidar.free()
            res, x0, y0, version = layer.res_m, layer.x0_m, layer.y0_m, layer.version
        ok, buf = cv2.imencode(".png", map_image(occupied, free))
        return Response(content=buf.tobytes(), media_type="image/png",
                        headers={"X-Map-Resolution": f"{res:g}", "X-Map-Origin": f"{x0:g},{y0:g}",
                                 "X-Map-Version": str(version), "Cache-Control": "no-store"})

    @api.get("/map/transform", response_model=MapTransformOut, responses=ERRORS,
             summary="The map-to-map transform (S5): how the drone map is tied to the leader's SLAM map, "
                     "with its confidence.")
    def get_map_transform():
        if rt.map is None:
            return _err("mapping_disabled", disabled)
        return transform_view(rt.map)

    @api.get("/map/known", response_model=KnownMapOut,
             summary="What the station knew beforehand: the area it plans in and the obstacles of its config.")
    def get_known_map() -> KnownMapOut:
        m = rt.cfg.map
        return KnownMapOut(bounds_m=m.bounds_m, obstacles=[KnownObstacleOut(name=o.name, polygon_m=list(o.polygon_m))
                                                           for o in m.obstacles])

    @api.get("/map/obstacles", response_model=ObstaclesOut, responses=ERRORS,
             summary="Obstacles seen from the drone, as polygons in world metres.")
    def get_obstacles():
        if rt.map is None:
            return _err("mapping_disabled", disabled)
        layers = rt.map.layers
        if layers is None:
            return _err("map_empty", "no frame has been placed in the map yet")
        return ObstaclesOut(stamp_s=layers.stamp_s,
                            obstacles=[ObstacleOut(**rec) for rec in layers.obstacle_records()])

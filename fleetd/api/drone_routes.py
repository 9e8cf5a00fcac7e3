"""Drone endpoints under /api/v1/drone: state, survey, escort, land, return.

A command the vehicle refuses -> 409 with the vehicle's reason; link down (or no answer)
-> 503; no drone configured -> 404; a bad survey area -> 422.  A survey or escort that
must first take off from the ground answers 202: the take-off is under way, and the
drone's ``phase`` / ``progress`` (GET /drone) and the event log say how it goes and, if it
fails, why (``phase`` "failed", ``last_error``, a ``drone_failed`` event).
"""
from __future__ import annotations

from fastapi import APIRouter, FastAPI, Request
from fastapi.responses import JSONResponse

from fleetd.api.schemas import (
    DroneOut,
    ErrorOut,
    EscortRequest,
    Point,
    SurveyOut,
    SurveyRequest,
)
from fleetd.api.views import drone_view
from fleetd.drone import CommandDenied, CommandTimeout, LinkDown
from fleetd.runtime.station_runtime import StationRuntime

ERRORS = {404: {"model": ErrorOut}, 409: {"model": ErrorOut}, 422: {"model": ErrorOut}, 503: {"model": ErrorOut}}


class NoDrone(Exception):
    pass


def install(app: FastAPI, api: APIRouter, rt: StationRuntime) -> None:
    def err(status: int, code: str, message: str) -> JSONResponse:
        return JSONResponse(status_code=status, content=ErrorOut(error=code, message=message).model_dump())

    @app.exception_handler(NoDrone)
    async def _no_drone(_r: Request, _e: NoDrone) -> JSONResponse:
        return err(404, "no_drone", "no drone is configured (the [drone] table of the station config)")

    @app.exception_handler(CommandDenied)
    async def _denied(_r: Request, e: CommandDenied) -> JSONResponse:
        return err(409, "vehicle_refused", str(e))

    @app.exception_handler(LinkDown)
    async def _down(_r: Request, e: LinkDown) -> JSONResponse:
        return err(503, "drone_link_down", str(e))

    @app.exception_handler(CommandTimeout)
    async def _timeout(_r: Request, e: CommandTimeout) -> JSONResponse:
        return err(503, "drone_not_answering", str(e))

    def supervisor():
        if rt.drone is None:
            raise NoDrone()
        return rt.drone

    @api.get("/drone", response_model=DroneOut, responses=ERRORS)
    def get_drone() -> DroneOut:
        supervisor()
        return drone_view(rt)

    def answer(body, sup) -> JSONResponse:
        """200 when done; 202 while the vehicle still has to take off."""
        return JSONResponse(status_code=202 if sup.launching else 200, content=body.model_dump(mode="json"))

    @api.post("/drone/survey", response_model=SurveyOut, responses={**ERRORS, 202: {"model": SurveyOut}})
    def post_survey(req: SurveyRequest):
        sup = supervisor()
        try:
            s = sup.start_survey([(p.x_m, p.y_m) for p in req.area], req.alt_m, req.side_overlap,
                                 req.front_overlap, req.arm_and_takeoff)
        except ValueError as exc:
            return JSONResponse(status_code=422, content=ErrorOut(error="invalid_area", message=str(exc),
                                                                  field="body.area").model_dump())
        return answer(SurveyOut(waypoints=[Point(x_m=x, y_m=y) for x, y, _ in s.waypoints], alt_m=req.alt_m,
                                line_spacing_m=s.line_spacing_m, trigger_spacing_m=s.trigger_spacing_m,
                                drone=drone_view(rt)), sup)

    @api.post("/drone/escort", response_model=DroneOut, responses={**ERRORS, 202: {"model": DroneOut}})
    def post_escort(req: EscortRequest | None = None):
        sup = supervisor()
        sup.start_escort((req or EscortRequest()).arm_and_takeoff)
        return answer(drone_view(rt), sup)

    @api.post("/drone/land", response_model=DroneOut, responses=ERRORS)
    def post_land() -> DroneOut:
        supervisor().land()
        return drone_view(rt)

    @api.post("/drone/rtl", response_model=DroneOut, responses=ERRORS)
    def post_rtl() -> DroneOut:
        supervisor().rtl()
        return drone_view(rt)

"""The FastAPI application: REST under /api/v1, the state stream on /api/v1/stream, the dashboard at /.

Every error is JSON (`ErrorOut`) naming the problem: a bad field -> 422 with the field,
a goal the map refuses -> 422 naming the point, an unknown robot -> 404, a command the
coordinator's state does not allow -> 409 with the current state.
"""
from __future__ import annotations

import asyncio
import logging
from typing import Annotated

from fastapi import APIRouter, FastAPI, Query, Request, WebSocket, WebSocketDisconnect
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse, Response
from fastapi_offline import FastAPIOffline

from fleetd import dashboard
from fleetd.api import camera_routes, drone_routes, formation_routes, map_routes, recording_routes, session_routes
from fleetd.api.audit import AuditTrail
from fleetd.api.fleet_frames import FleetFrames
from fleetd.api.guard import ApiGuard
from fleetd.api.schemas import ErrorOut, Point, EventsOut, FleetOut, GoalsOut, GoalsRequest, MissionOut, PlanOut, RobotOut
from fleetd.api.views import event_view, events_view, fleet_view, mission_view, plan_view, robot_view
from fleetd.mapping.world_map import GoalRejected
from fleetd.runtime.station_runtime import StationRuntime
from fleetd.security.api_sessions import SessionSigner
from fleetd.security.api_users import UserStore
from fleetd.station import CommandRefused
from fleetd.station.events import EVENT_KINDS, goals_text

log = logging.getLogger(__name__)

ERRORS = {404: {"model": ErrorOut}, 409: {"model": ErrorOut}, 422: {"model": ErrorOut}}
STREAM_EVENTS_MAX = 200   # events in one stream frame at most (the rest follow in the next frames)


def _error(status: int, code: str, message: str, **extra: str | None) -> JSONResponse:
    return JSONResponse(status_code=status, content=ErrorOut(error=code, message=message, **extra).model_dump())


def _unknown_robot(rt: StationRuntime, robot_id: str) -> JSONResponse:
    known = ", ".join(sorted(rt.station.fleet.robots)) or "none"
    return _error(404, "unknown_robot", f"no robot {robot_id!r} in fleet (known: {known})")


def create_app(rt: StationRuntime) -> FastAPI:
    # Swagger UI (/docs) and ReDoc (/redoc) from the installed package's files: a station is often offline.
    app = FastAPIOffline(title="fleetd", version="1", description="Ground station of a drone-guided robot group.",
                         static_url="/docs-static")
    api = APIRouter(prefix="/api/v1")

    @app.exception_handler(RequestValidationError)
    async def _invalid(_req: Request, exc: RequestValidationError) -> JSONResponse:
        err = exc.errors()[0]
        where = ".".join(str(p) for p in err["loc"])
        return _error(422, "invalid_request", f"{where}: {err['msg']}", field=where)

    @app.exception_handler(GoalRejected)
    async def _goal(_req: Request, exc: GoalRejected) -> JSONResponse:
        return _error(422, "goal_rejected", str(exc), field=f"body.goals.{exc.index}")

    @app.exception_handler(CommandRefused)
    async def _refused(_req: Request, exc: CommandRefused) -> JSONResponse:
        return _error(409, "not_allowed_in_state", str(exc), state=exc.state.value)

    frames = FleetFrames(rt)

    @api.get("/fleet", response_model=FleetOut, summary="The whole picture (built once per station step, shared).")
    def get_fleet():
        return Response(content=frames.json(), media_type="application/json")

    @api.get("/robots", response_model=list[RobotOut])
    def get_robots() -> list[RobotOut]:
        with rt.lock:
            return fleet_view(rt).robots

    @api.get("/robots/{robot_id}", response_model=RobotOut, responses=ERRORS)
    def get_robot(robot_id: str):
        with rt.lock:
            rec = rt.station.fleet.robots.get(robot_id)
            if rec is None:
                return _unknown_robot(rt, robot_id)
            return robot_view(rt, rec)

    @api.post("/robots/{robot_id}/rejoin", response_model=RobotOut, status_code=202, responses=ERRORS,
              summary="Ask a robot out of the group for a driver fault back: its driver takes the device again, "
                      "and it rejoins once it reports no fault (event robot_rejoined, or rejoin_refused).")
    def post_rejoin(robot_id: str):
        with rt.lock:
            rec = rt.station.fleet.robots.get(robot_id)
            if rec is None:
                return _unknown_robot(rt, robot_id)
            rt.station.rejoin(robot_id, rt.now())
            return robot_view(rt, rec)

    @api.get("/mission", response_model=MissionOut)
    def get_mission() -> MissionOut:
        with rt.lock:
            return mission_view(rt)

    @api.get("/mission/transitions", response_model=EventsOut,
             summary="Every coordinator transition after a cursor, oldest first (paged like GET /events).")
    def get_transitions(after: Annotated[int, Query(ge=0)] = 0, limit: Annotated[int, Query(ge=1, le=1000)] = 500):
        with rt.lock:
            return events_view(rt, after, limit, {"coordinator_transition"})

    @api.get("/plan", response_model=PlanOut, summary="The leader's current route and how it was planned.")
    def get_plan() -> PlanOut:
        with rt.lock:
            return plan_view(rt)

    @api.post("/mission/goals", response_model=GoalsOut, responses=ERRORS,
              summary="Queue goals: replace the unreached ones (the mission under way heads for the new ones), "
                      "or append to them.")
    def post_goals(req: GoalsRequest) -> GoalsOut:
        with rt.lock:
            state = rt.station.coordinator.state.value
            replaced = rt.station.set_goals([(g.x_m, g.y_m) for g in req.goals], append=req.append, now=rt.now())
            message = goals_text(len(req.goals), req.append, len(replaced))
            if replaced and state != "initial":
                message += (f" goal(s) of the mission under way (state {state}): the group heads for the new ones now; "
                            f"send append=true to add instead")
            return GoalsOut(**mission_view(rt).model_dump(), replaced=[Point(x_m=x, y_m=y) for x, y in replaced],
                            message=message)

    @api.get("/events", response_model=EventsOut, responses=ERRORS,
             summary="The station's event log after a cursor: every decision and refusal, oldest first.")
    def get_events(after: Annotated[int, Query(ge=0, description="the last seq you have (0: from the oldest held)")] = 0,
                   limit: Annotated[int, Query(ge=1, le=1000)] = 500,
                   kind: Annotated[str | None, Query(description="comma-separated kinds to keep, e.g. "
                                                                 "goal_reached,robot_lost")] = None):
        kinds = None
        if kind:
            kinds = {k.strip() for k in kind.split(",") if k.strip()}
            unknown = sorted(kinds - set(EVENT_KINDS))
            if unknown:
                return _error(422, "invalid_request", f"query.kind: unknown kind(s) {', '.join(unknown)}; "
                                                      f"known: {', '.join(sorted(EVENT_KINDS))}", field="query.kind")
        with rt.lock:
            return events_view(rt, after, limit, kinds)

    def _command(name: str):
        def handler() -> MissionOut:
            with rt.lock:
                getattr(rt.station, name)(rt.now())
                return mission_view(rt)
        handler.__name__ = f"mission_{name}"
        return handler

    for name, doc in (("start", "Start the queued mission (from initial)."),
                      ("pause", "Pause: every robot stops and holds (from reform or keep_formation)."),
                      ("resume", "Resume a paused mission (from stop)."),
                      ("stop", "Abort: group e-stop, every robot stops now; allowed in every state.")):
        api.add_api_route(f"/mission/{name}", _command(name), methods=["POST"], response_model=MissionOut,
                          responses=ERRORS, summary=doc)

    @api.websocket("/stream")
    async def stream(ws: WebSocket, after: int | None = None) -> None:
        """Pushes `StreamOut` as JSON at the configured rate (default 10 Hz): the fleet and the events
        since the last frame (from ``?after=N`` if given, else those after the connection)."""
        await ws.accept()
        period = 1.0 / rt.cfg.api.stream_hz
        loop = asyncio.get_running_loop()
        next_t = loop.time()
        with rt.lock:
            cursor = rt.station.events.last_seq if after is None else max(0, after)
        try:
            while True:
                with rt.lock:
                    new = rt.station.events.after(cursor, STREAM_EVENTS_MAX)
                    cursor = new[-1].seq if new else cursor
                payload = frames.frame([event_view(e).model_dump_json() for e in new])
                await ws.send_text(payload)
                next_t += period   # absolute schedule: jitter does not lower the rate
                await asyncio.sleep(max(0.0, next_t - loop.time()))
        except WebSocketDisconnect:
            return
        except Exception as exc:  # the client went away mid-send
            log.debug("stream client gone: %s", exc)

    cfg = rt.cfg.api
    users = UserStore(rt.cfg.data_path()) if cfg.auth.enabled else None
    sessions = SessionSigner(rt.cfg.data_path(), users) if users is not None else None
    drone_routes.install(app, api, rt)
    map_routes.install(api, rt)
    camera_routes.install(api, rt)
    formation_routes.install(api, rt)
    recording_routes.install(api, rt)
    session_routes.install(api, rt, users, sessions)
    app.include_router(api)
    dashboard.install(app)           # the operator's dashboard at /, after every API route
    app.add_middleware(ApiGuard, hosts=cfg.hosts(), users=users, sessions=sessions)
    app.add_middleware(AuditTrail, rt=rt)      # outside the guard: refused commands are kept too
    return app

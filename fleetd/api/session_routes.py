"""Browser sessions (the dashboard's sign-in): ``POST /api/v1/session`` trades a token for the
session cookie, ``GET`` says who is signed in and until when, ``DELETE`` signs out.  The cookie
and why it is safe: `fleetd.security.api_sessions`."""
from __future__ import annotations

import time

from fastapi import APIRouter, Request
from fastapi.responses import JSONResponse
from pydantic import BaseModel, Field

from fleetd.api.schemas import ErrorOut
from fleetd.runtime.station_runtime import StationRuntime
from fleetd.security.api_sessions import COOKIE, SessionSigner
from fleetd.security.api_users import UserStore


class SessionRequest(BaseModel):
    token: str = Field(min_length=1, max_length=200, description="an API token (`fleetd users add`)")


class SessionOut(BaseModel):
    user: str
    role: str = Field(description="viewer (reads and streams) or operator (also commands)")
    expires_s: float | None = Field(default=None, description="the session's end, Unix seconds (None: a token, "
                                                                "or authentication off)")
    auth: bool = Field(description="false: the station runs without authentication (loopback only)")


def install(api: APIRouter, rt: StationRuntime, users: UserStore | None, sessions: SessionSigner | None) -> None:
    lifetime_s = rt.cfg.api.auth.session_h * 3600.0

    @api.post("/session", response_model=SessionOut, responses={401: {"model": ErrorOut}},
              summary="Sign in: trade a token for an HttpOnly, SameSite=Strict session cookie.")
    def sign_in(req: SessionRequest, request: Request):
        if users is None or sessions is None:
            return SessionOut(user="anonymous", role="operator", auth=False)
        user = users.authenticate(req.token)
        if user is None:
            return JSONResponse(status_code=401, content=ErrorOut(
                error="unauthorized", message="this token is not one of the station's users (fleetd users list)",
                field="body.token").model_dump())
        value, expires = sessions.issue(user, time.time(), lifetime_s)
        out = JSONResponse(SessionOut(user=user.name, role=user.role, expires_s=expires, auth=True).model_dump())
        out.set_cookie(COOKIE, value, max_age=int(lifetime_s), path="/api", httponly=True, samesite="strict",
                       secure=request.url.scheme == "https")
        return out

    @api.get("/session", response_model=SessionOut, summary="Who is signed in, with which role, until when.")
    def who(request: Request) -> SessionOut:
        user = getattr(request.state, "user", None)
        if user is None:
            return SessionOut(user="anonymous", role="operator", auth=False)
        found = sessions.verify(request.cookies.get(COOKIE, ""), time.time()) if sessions is not None else None
        via_cookie = found is not None and found[0].name == user.name and not request.headers.get("authorization")
        return SessionOut(user=user.name, role=user.role, expires_s=found[1] if via_cookie else None, auth=True)

    @api.delete("/session", summary="Sign out: the session cookie is cleared.")
    def sign_out() -> JSONResponse:
        out = JSONResponse({"signed_out": True})
        out.delete_cookie(COOKIE, path="/api", httponly=True, samesite="strict")
        return out

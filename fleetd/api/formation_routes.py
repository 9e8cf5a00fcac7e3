"""Formation endpoints: ``GET /api/v1/formations`` (the shapes for the group as it is, their
symmetry and how many distinct configurations each has) and ``POST /api/v1/formation``
(choose one by name, or ``auto``: under way the group re-forms into it; 409 while stopped)."""
from __future__ import annotations

import math

from fastapi import APIRouter

from fleetd.api.schemas import ErrorOut, FormationChoice, FormationShapeOut, FormationsOut, Point
from fleetd.formation.polya import count_configurations
from fleetd.formation.shapes import SHAPES
from fleetd.formation.symmetry import symmetry_group
from fleetd.runtime.station_runtime import StationRuntime

ERRORS = {409: {"model": ErrorOut}, 422: {"model": ErrorOut}}


def _shape_out(name: str, n: int, spacing_m: float) -> FormationShapeOut:
    s = SHAPES[name]
    slots = s.slots(n, spacing_m)
    full, moving = symmetry_group(slots), symmetry_group(slots, heading=True)
    return FormationShapeOut(
        name=name, description=s.description, slots=[Point(x_m=float(x), y_m=float(y)) for x, y in slots],
        width_m=round(s.width_m(n, spacing_m), 3), length_m=round(s.length_m(n, spacing_m), 3),
        left_m=round(s.extent_m(n, spacing_m)[0], 3), right_m=round(s.extent_m(n, spacing_m)[1], 3),
        symmetry_order=len(full), symmetry_order_moving=len(moving),
        configurations=count_configurations(full, [1] * n),
        configurations_moving=count_configurations(moving, [1] * n),
        configurations_leader_fixed=count_configurations(moving, [1, n - 1]) if n > 1 else 1,
        arrangements=math.factorial(n))


def install(api: APIRouter, rt: StationRuntime) -> None:
    def view() -> FormationsOut:
        st = rt.station
        n = max(1, len(st.fleet.active()))
        spacing = st.cfg.mission.spacing_m
        sides = st.group.formation.free_sides_m or (None, None)
        return FormationsOut(current=st.formation, auto=st.group.auto, free_width_m=st.group.formation.free_width_m,
                             free_left_m=sides[0], free_right_m=sides[1],
                             group_size=n, spacing_m=spacing,
                             state=st.coordinator.state.value,
                             shapes=[_shape_out(name, n, spacing) for name in SHAPES])

    @api.get("/formations", response_model=FormationsOut,
             summary="The formation shapes for the group as it is, with their symmetry and configuration counts.")
    def get_formations() -> FormationsOut:
        with rt.lock:
            return view()

    @api.post("/formation", response_model=FormationsOut, responses=ERRORS,
              summary="Choose the group's formation; under way the group re-forms into it.")
    def post_formation(req: FormationChoice) -> FormationsOut:
        with rt.lock:
            rt.station.set_formation(req.name, rt.now())
            return view()

"""Build API responses from the station's state (call with the runtime's lock held)."""
from __future__ import annotations

import math

import numpy as np

from agents.wire.messages import SCHEMA_VERSION, CameraFix
from fleetd.api.schemas import (
    CameraSightingOut,
    DroneOut,
    DroneStreamOut,
    HomeOut,
    EventOut,
    EventsOut,
    RecorderOut,
    FleetOut,
    MissionOut,
    PlanOut,
    Point,
    PoseOut,
    RobotOut,
    TransitionOut,
)
from fleetd.station.events import CoordinatorTransition, Logged
from fleetd.station.fleet import RobotRecord
from fleetd.runtime.station_runtime import StationRuntime


def robot_view(rt: StationRuntime, rec: RobotRecord) -> RobotOut:
    s = rec.state
    builds = rt.station.builds
    info = builds.info.get(rec.robot_id)
    build = dict(agent_version=info.version if info else None, version_status=builds.status(rec.robot_id),
                 incompatible=rec.incompatible)
    if s is None:
        return RobotOut(robot_id=rec.robot_id, online=rec.online, benched=rec.benched, **build)
    return RobotOut(**build,
        robot_id=rec.robot_id, online=rec.online, role=s.role.value,
        pose=PoseOut(x_m=s.pose.x_m, y_m=s.pose.y_m, yaw_rad=s.pose.yaw_rad),
        v_mps=s.v_mps, omega_radps=s.omega_radps, var_x_m2=s.var_x_m2, var_y_m2=s.var_y_m2,
        var_yaw_rad2=s.var_yaw_rad2, automaton=s.automaton.value, at_slot=s.at_slot, halt=s.halt.value,
        slot_error_m=rt.station.group.slot_errors.get(rec.robot_id), slot=_slot(rt, rec.robot_id),
        stamp_s=s.stamp_s, dropped_messages=s.dropped_messages,
        marker_id=s.marker_id, camera=camera_view(rt.camera_fixes.get(rec.robot_id)),
        camera_fixes_fused=s.camera_fixes, camera_fixes_refused=s.camera_fixes_refused,
        neighbours=s.neighbours, fault=s.fault, benched=rec.benched, rejoin_asked=rec.rejoin_asked_s is not None,
        driver=s.driver or None, battery_v=s.battery_v, battery_pct=s.battery_pct)


def _slot(rt: StationRuntime, robot_id: str) -> Point | None:
    xy = rt.station.group.slot_targets.get(robot_id)
    return None if xy is None else Point(x_m=xy[0], y_m=xy[1])


def camera_view(fix: CameraFix | None) -> CameraSightingOut | None:
    if fix is None:
        return None
    return CameraSightingOut(x_m=fix.x_m, y_m=fix.y_m, std_m=fix.std_m, yaw_rad=fix.yaw_rad,
                             yaw_std_rad=fix.yaw_std_rad, stamp_s=fix.stamp_s, drone_id=fix.drone_id,
                             frame_seq=fix.frame_seq)


MISSION_TRANSITIONS = 50      # the newest transitions in GET /mission; all of them: GET /mission/transitions


def mission_view(rt: StationRuntime) -> MissionOut:
    st = rt.station
    m = st.mission
    return MissionOut(
        state=st.coordinator.state.value,
        goals=[Point(x_m=x, y_m=y) for x, y in m.goals],
        current_goal_index=m.index, goals_reached=len(m.reached),
        route=[Point(x_m=x, y_m=y) for x, y in st.route.waypoints],
        formation=st.formation,
        planner=st.route.plan_info.planner, planning_ms=st.route.plan_info.planning_ms,
        replan_ms=[round(ms, 3) for ms in st.route.replan_ms],
        transitions=[TransitionOut(stamp_s=e.stamp_s, source=e.event.source, input=e.event.input,
                                   target=e.event.target, output=e.event.output)
                     for e in st.events.of(CoordinatorTransition)[-MISSION_TRANSITIONS:]],
    )


def event_view(logged: Logged) -> EventOut:
    e = logged.event
    return EventOut(seq=logged.seq, stamp_s=logged.stamp_s, kind=e.kind, level=e.level, summary=e.summary(),
                    data=e.data())


def events_view(rt: StationRuntime, after: int, limit: int, kinds: set[str] | None) -> EventsOut:
    log = rt.station.events
    page = log.after(after, limit, kinds)
    missed = max(0, log.first_seq - after - 1) if after < log.last_seq else 0
    # Paged on from the last event returned when the page is full, else from the newest scanned.
    next_after = page[-1].seq if len(page) == limit else max(after, log.last_seq)
    return EventsOut(events=[event_view(e) for e in page], next_after=next_after, first_seq=log.first_seq,
                     last_seq=log.last_seq, missed=missed)


def footprint(rt: StationRuntime, link: str | None) -> list[tuple[float, float]] | None:
    """The camera's footprint on the ground (world m): the newest placed frame's corners, while the
    map is growing (an old frame's footprint is not where the camera looks now)."""
    m = rt.map
    if m is None or m.last_placement is None or m.last_placement.image_to_world is None or m.last_frame is None:
        return None
    if not m.growth(rt.now(), link)[0]:
        return None
    h, w = m.last_frame.image.shape[:2]
    corners = np.array([[0, 0, 1], [w, 0, 1], [w, h, 1], [0, h, 1]], float) @ m.last_placement.image_to_world.T
    return [(round(float(x / z), 2), round(float(y / z), 2)) for x, y, z in corners]


GCS_FAILSAFE = {0: "off", 1: "RTL", 2: "RTL or continue the mission", 3: "SmartRTL or RTL", 4: "SmartRTL or LAND",
                5: "LAND", 6: "AUTO DO_LAND_START or RTL", 7: "brake or LAND", 100: "LOITER"}


def _finite(v: float) -> float | None:
    return v if math.isfinite(v) else None


def drone_view(rt: StationRuntime) -> DroneOut | None:
    if rt.drone is None:
        return None
    link, sup = rt.drone_link, rt.drone
    t = link.telemetry()
    behaviour = dict(behaviour=sup.behaviour, phase=sup.phase, progress=sup.progress, last_error=sup.last_error)
    if t is None:
        return DroneOut(link="connecting", **behaviour)
    streams = [DroneStreamOut(message=s.name, requested_hz=s.requested_hz, state=s.state, measured_hz=s.measured_hz,
                         age_s=s.age_s) for s in link.streams()]
    fs = link.params.get("FS_GCS_ENABLE") if hasattr(link, "params") else None
    fin = t.has_position
    yaw = t.yaw_rad if math.isfinite(t.yaw_rad) else 0.0
    return DroneOut(link=t.link.value, mode=t.mode, armed=t.armed, landed=t.landed, flight=t.flight.value,
                    landed_source=t.landed_source or None,
                    position=PoseOut(x_m=t.x_m, y_m=t.y_m, yaw_rad=yaw) if fin else None,
                    alt_m=_finite(t.alt_m), rel_alt_m=_finite(t.rel_alt_m), battery_v=_finite(t.battery_v),
                    battery_pct=t.battery_pct if t.battery_pct >= 0 else None, gps_fix=t.gps_fix,
                    satellites=t.satellites, ekf_flags=t.ekf_flags, prearm_ok=t.prearm_ok,
                    home=HomeOut(x_m=t.home[0], y_m=t.home[1], alt_m=t.home[2]) if t.home else None,
                    ages_s=t.ages_s, unavailable=t.unavailable, streams=streams,
                    gcs_failsafe=None if fs is None else GCS_FAILSAFE.get(int(fs), f"action {int(fs)}"),
                    reconnects=t.reconnects, footprint_m=footprint(rt, t.link.value), **behaviour)


def plan_view(rt: StationRuntime) -> PlanOut:
    st = rt.station
    info = st.route.plan_info
    route = [Point(x_m=x, y_m=y) for x, y in st.route.waypoints]
    length = None
    leader = st.fleet.leader()
    if st.route.waypoints and leader is not None and leader.state is not None:
        pts = [(leader.state.pose.x_m, leader.state.pose.y_m)] + list(st.route.waypoints)
        length = sum(math.dist(a, b) for a, b in zip(pts[:-1], pts[1:]))
    return PlanOut(planner=info.planner, stamp_s=info.stamp_s if info.count else None,
                   goal=Point(x_m=info.goal[0], y_m=info.goal[1]) if info.goal else None, route=route,
                   route_length_m=length, planning_ms=info.planning_ms, expansions=info.expansions, plans=info.count,
                   replans=st.route.replans, replan_ms_max=st.route.replan_ms_max, error=info.error)


def fleet_view(rt: StationRuntime) -> FleetOut:
    st = rt.station
    robots = [robot_view(rt, r) for r in sorted(st.fleet.robots.values(), key=lambda r: r.robot_id)]
    return FleetOut(
        fleet=rt.keys.fleet, station_id=st.cfg.station_id, clock_s=rt.now(),
        station_version=st.builds.version, wire_schema=SCHEMA_VERSION,
        coordinator_state=st.coordinator.state.value, simulator_online=rt.sim_online, bounds_m=st.cfg.map.bounds_m,
        robots_online=sum(r.online for r in robots), robots=robots, collisions=st.events.counts["collision"],
        bus_dropped=rt.bus.drops.by_reason(), mission=mission_view(rt), drone=drone_view(rt),
        recorder=RecorderOut(**rt.recorder.status()) if rt.recorder is not None else RecorderOut(enabled=False))

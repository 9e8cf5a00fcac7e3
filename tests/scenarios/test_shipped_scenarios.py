"""Every shipped scenario's mission succeeds in the in-process runtime, with no collision."""
import functools
import multiprocessing
from concurrent.futures import ProcessPoolExecutor

import pytest

from sim_backends.runtime.inprocess import InProcessRuntime, MissionMetrics
from sim_backends.config.scenario import load_scenario, shipped_scenarios


UNMAPPED = {"default", "waypoints_ae", "reform_gap", "reform_gap_8"}   # S16 and the demo: issue 12

SHIPPED = list(shipped_scenarios())


def _run(name: str) -> MissionMetrics:
    return InProcessRuntime(load_scenario(name)).run()


@functools.cache
def _missions() -> dict[str, MissionMetrics]:
    """Every shipped scenario's run, once, two at a time (the machines have two cores; each run is
    one process's pure computation).  The longest, rock_field and waypoints_ae, go first."""
    longest = ["rock_field", "waypoints_ae"]
    names = sorted((p.stem for p in SHIPPED), key=lambda n: longest.index(n) if n in longest else len(longest))
    with ProcessPoolExecutor(max_workers=2, mp_context=multiprocessing.get_context("spawn")) as pool:
        return dict(zip(names, pool.map(_run, names)))


def mission(name: str) -> MissionMetrics:
    """The shipped scenario's run, for the tests that look at it.  The first test to ask waits for
    them all (its time limit is raised: `MISSIONS_TIMEOUT_S`)."""
    return _missions()[name]


MISSIONS_TIMEOUT_S = 900


@pytest.mark.timeout(MISSIONS_TIMEOUT_S)
@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_scenario_succeeds(path):
    sc = load_scenario(path)
    m = mission(path.stem)
    assert m.success, m.as_dict()
    assert m.collisions == 0 and m.goals_reached == m.goals_total
    assert m.min_robot_clearance_m > 0
    assert m.prior == sc.world.prior and m.slam_keyframes > 10, m.as_dict()
    if path.stem in UNMAPPED:
        # told only the area, the station maps it: frames -> mosaic -> obstacles -> plan, and the SLAM
        assert sc.world.prior == "bounds" and sc.mission.planner != "straight_line", m.as_dict()
        assert m.map_frames_placed > 20, m.as_dict()


def test_in_process_runs_are_deterministic_for_a_seed():
    """Without the drone, a seed gives the same run to the last digit.  With it, the map's image
    arithmetic differs between runs by ~1e-12 m (floating-point sums that depend on memory layout),
    and the closed loop carries that into the figures: the outcome must still agree."""
    sc = load_scenario("default")
    a = InProcessRuntime(sc, seed=11, with_drone=False).run(time_limit_s=20).as_dict()
    b = InProcessRuntime(sc, seed=11, with_drone=False).run(time_limit_s=20).as_dict()
    c = InProcessRuntime(sc, seed=12, with_drone=False).run(time_limit_s=20).as_dict()
    for d in (a, b, c):
        d.pop("wall_time_s")
        d.pop("speed_factor")
    assert a == b
    assert a != c
    # the drone first waits ~10 s for its EKF, as ArduCopter does: 30 s give it ~20 s of frames
    d1 = InProcessRuntime(sc, seed=11).run(time_limit_s=30)
    d2 = InProcessRuntime(sc, seed=11).run(time_limit_s=30)
    assert (d1.goals_reached, d1.collisions, d1.formations) == (d2.goals_reached, d2.collisions, d2.formations)
    assert d1.map_frames_placed > 20 and abs(d1.map_frames_placed - d2.map_frames_placed) <= 1
    assert d1.formation_error_rms_m == pytest.approx(d2.formation_error_rms_m, rel=0.1)


@pytest.mark.timeout(MISSIONS_TIMEOUT_S)
def test_waypoints_ae_needs_the_re_plan():
    """S16: the boulder on leg C-D is only seen by the lidar; fleetd re-plans round it (and the
    leader's DWA keeps its clearance).  The same mission with neither drives into it."""
    sc = load_scenario("waypoints_ae")
    m = mission("waypoints_ae")
    assert m.success and m.replans >= 1 and m.replan_ms_max is not None, m.as_dict()
    robots = [r.model_copy(update={"local_planner": "none"}) for r in sc.robots]
    blind = sc.model_copy(update={"mission": sc.mission.model_copy(update={"planner": "straight_line"}),
                                  "robots": robots})
    s = InProcessRuntime(blind).run(until=lambda rt: rt.world.collision_count > 0)
    assert s.collisions > 0 and s.replans == 0, s.as_dict()


@pytest.mark.timeout(MISSIONS_TIMEOUT_S)
def test_waypoints_ae_keeps_its_clearance_with_a_station_that_stalls():
    """An overloaded station misses its ticks (here 0.4 s of every 2 s): the robots halt without its
    heartbeat and go on when it is back.  The trajectory's clock waits for the leader meanwhile,
    so the group keeps to the planned route and its clearance.  With the clock running on (the
    reference up to 3.7 m ahead) the leader cut the corners catching up: 0.34 m from a rock here,
    and over real processes beside CPU burners a wing of the wedge hit the boulder."""
    m = InProcessRuntime(load_scenario("waypoints_ae"), station_stalls=(2.0, 0.4)).run()
    d = m.as_dict()
    assert m.success and m.collisions == 0 and m.goals_reached == 5, d
    assert m.min_obstacle_clearance_m is not None and m.min_obstacle_clearance_m > 0.7, d


def _with(sc, planner: str, prior: str):
    return sc.model_copy(update={"mission": sc.mission.model_copy(update={"planner": planner}),
                                 "world": sc.world.model_copy(update={"prior": prior})})


def test_waypoints_ae_with_the_incremental_planner():
    """The same mission with D* Lite, the rocks known beforehand and no drone: each re-plan (the
    boulder only the lidar sees) repairs the search to the current goal.  (With the drone map's
    changing outlines D* Lite is not safe yet: docs/planning.md, known defects.)"""
    m = InProcessRuntime(_with(load_scenario("waypoints_ae"), "dstar_lite", "full"), with_drone=False).run()
    assert m.success and m.collisions == 0 and m.goals_reached == 5 and m.replans >= 1, m.as_dict()


@pytest.mark.timeout(MISSIONS_TIMEOUT_S)
@pytest.mark.parametrize("name", ["reform_gap", "reform_gap_8"])
def test_reform_gap_goes_column_for_the_gap_and_back_to_the_wedge(name):
    """S16: the wedge is wider than the gap; the group re-forms into a column before it and into
    the wedge past it, with nobody touching the walls or each other."""
    m = mission(name)
    d = m.as_dict()
    assert m.success and m.collisions == 0, d
    assert m.formations == ["wedge", "column", "wedge"], d
    assert m.min_obstacle_clearance_m is not None and m.min_obstacle_clearance_m > 0.2, d
    assert m.min_robot_clearance_m > 0.2, d
    assert set(m.time_in_state_s) >= {"reform", "keep_formation"} and m.formation_error_rms_m > 0, d


@pytest.mark.timeout(MISSIONS_TIMEOUT_S)
def test_rock_field_crosses_unmapped_ground_and_maps_it():
    """Issue 12, part 7: out and back across rocks nobody mapped, the leader's odometry drifting,
    a log only the lidars see and a boulder rolling onto the return leg.  The group reaches every
    goal without touching anything; the leader's SLAM map and the drone map, tied to it by S5,
    agree with the world (IoU of occupied cells; untied, the drone map's biased telemetry gives
    about 0.3); the leader's localisation stays on the world (it once diverged 4.6 m: docs/slam.md)."""
    m = mission("rock_field")
    d = m.as_dict()
    assert m.success and m.collisions == 0 and m.goals_reached == m.goals_total == 5, d
    assert m.prior == "bounds" and m.replans >= 1, d
    assert m.lidar_map_iou is not None and m.lidar_map_iou > 0.4, d
    assert m.map_ties >= 1 and m.drone_map_iou is not None and m.drone_map_iou > 0.5, d
    assert m.localisation_rms_m is not None and m.localisation_rms_m < 1.0, d

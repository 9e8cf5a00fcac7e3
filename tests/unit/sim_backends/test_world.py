import math

import numpy as np
import pytest

from agents.config.loading import parse_config
from agents.wire.messages import GpsFix, LidarScan, Odometry, VelocityCommand
from sim_backends.config.scenario import Scenario
from sim_backends.world import SimWorld

BASE = {
    "scenario": {"name": "t", "seed": 1},
    "world": {"bounds_m": [-10, -10, 10, 10],
              "obstacles": [{"name": "wall", "polygon_m": [[5, -5], [6, -5], [6, 5], [5, 5]]},
                            {"name": "late", "polygon_m": [[-5, 3], [-4, 3], [-4, 4]], "appear_at_s": 2.0}]},
    "robots": [{"id": "a", "role": "leader", "pose": [0, 0, 0], "lidar": {"beams": 8, "std_m": 0.0}},
               {"id": "b", "pose": [0, 2, 0]}],
    "mission": {"goals_m": [[1, 1]]},
}


def world(**over) -> SimWorld:
    raw = {**BASE, **over}
    return SimWorld(parse_config(raw, Scenario), np.random.default_rng(0))


def cmd(rid, v, w, t, ttl=0.5):
    return VelocityCommand(stamp_s=t, deadline_s=t + ttl, robot_id=rid, v_mps=v, omega_radps=w)


def run(w: SimWorld, seconds: float):
    outs = []
    for _ in range(int(round(seconds * 100))):
        outs.append(w.step(0.01))
    return outs


def test_sensor_rates_and_types():
    w = world()
    outs = run(w, 1.0)
    msgs = [m for o in outs for m in o.sensors]
    count = lambda rid, kind: sum(1 for r, _, m in msgs if r == rid and isinstance(m, kind))
    assert count("a", Odometry) == pytest.approx(50, abs=1)
    assert count("a", GpsFix) == pytest.approx(5, abs=1)
    assert count("a", LidarScan) == pytest.approx(10, abs=1)
    assert count("b", LidarScan) == 0


def test_expired_command_brakes_the_robot():
    w = world()
    w.set_velocity(cmd("a", 1.0, 0.0, 0.0, ttl=1.0))
    run(w, 1.0)
    assert w.robots["a"].state.v > 0.5
    run(w, 2.0)
    assert w.robots["a"].state.v == 0.0


def test_collision_with_obstacle_is_reported_once():
    w = world()
    events = []
    for k in range(1000):
        t = k * 0.01
        w.set_velocity(cmd("a", 1.0, 0.0, t))
        events += w.step(0.01).collisions
    assert [(e.a, e.b, e.what) for e in events] == [("a", "wall", "obstacle")]
    assert w.collision_count == 1


def test_robot_robot_contact_and_min_distance():
    w = world(robots=[{"id": "a", "role": "leader", "pose": [0, 0, 0]}, {"id": "b", "pose": [2, 0, math.pi]}])
    events = []
    for k in range(300):
        t = k * 0.01
        w.set_velocity(cmd("a", 0.5, 0.0, t))
        w.set_velocity(cmd("b", 0.5, 0.0, t))
        events += w.step(0.01).collisions
    assert [(e.a, e.b, e.what) for e in events] == [("a", "b", "robot")]
    assert w.min_robot_distance < 0.5


def test_obstacle_appears_at_its_time_and_the_lidar_sees_it():
    # The leader faces the late obstacle's edge x = -4 from x = 0: 4 m away once it exists.
    w = world(robots=[{"id": "a", "role": "leader", "pose": [0, 3.5, math.pi],
                       "lidar": {"beams": 8, "std_m": 0.0, "range_max_m": 8.0}}])
    assert [n for n, _ in w.active_obstacles()] == ["wall"]

    def ahead_range(outs):
        scan = [m for o in outs for _, _, m in o.sensors if isinstance(m, LidarScan)][-1]
        return scan.ranges_m[round((0.0 - scan.angle_min_rad) / scan.angle_increment_rad)]

    assert math.isinf(ahead_range(run(w, 1.9)))
    outs = run(w, 0.3)
    assert sorted(n for n, _ in w.active_obstacles()) == ["late", "wall"]
    assert ahead_range(outs) == pytest.approx(4.0, abs=1e-6)


def test_lidar_sees_the_wall_at_the_right_range():
    w = world(robots=[{"id": "a", "role": "leader", "pose": [0, 0, 0], "lidar": {"beams": 8, "std_m": 0.0}}])
    scans = [m for o in run(w, 0.2) for _, _, m in o.sensors if isinstance(m, LidarScan)]
    scan = scans[-1]
    ahead = round((0.0 - scan.angle_min_rad) / scan.angle_increment_rad)
    assert scan.ranges_m[ahead] == pytest.approx(5.0, abs=1e-6)


def test_same_seed_same_world():
    def trace(seed):
        w = SimWorld(parse_config(BASE, Scenario), np.random.default_rng(seed))
        out = []
        for k in range(200):
            w.set_velocity(cmd("a", 0.5, 0.3, k * 0.01))
            out += [m.model_dump_json() for _, _, m in w.step(0.01).sensors]
        return out
    assert trace(3) == trace(3)
    assert trace(3) != trace(4)

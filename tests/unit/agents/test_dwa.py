"""The Dynamic Window Approach (S7): never an arc into a return; round an unknown obstacle to the goal."""
import math

import numpy as np
import pytest

from agents.control import MotionLimits, SlotReference, make_controller
from agents.control.dwa import DwaParams, arc_points, choose, scan_points
from agents.geometry import Pose
from sim_backends.models.lidar import cast_rays

CFG = DwaParams()


def test_arcs_start_at_the_robot_and_curve_the_right_way():
    a = arc_points(1.0, 0.0, 1.0, 10)
    assert a[-1] == pytest.approx((1.0, 0.0))
    left = arc_points(1.0, 1.0, 1.0, 10)
    assert left[-1, 1] > 0 and math.hypot(*left[-1]) < 1.0


@pytest.mark.parametrize("v0", [0.0, 0.3, 0.6])
def test_a_wall_ahead_is_never_driven_into(v0):
    """Closed loop: the tracking law wants full speed at a wall 2 m ahead (the goal lies behind it)."""
    wall = np.column_stack([np.full(81, 2.0), np.linspace(-4, 4, 81)])
    x, yaw, v, w, dt = 0.0, 0.0, v0, 0.0, 0.04
    y = 0.0
    for _ in range(200):
        c, s = math.cos(yaw), math.sin(yaw)
        rel = np.column_stack([c * (wall[:, 0] - x) + s * (wall[:, 1] - y), -s * (wall[:, 0] - x) + c * (wall[:, 1] - y)])
        ch = choose((0.6, 0.0), (v, w), (c * (6 - x) + s * (0 - y), -s * (6 - x) + c * (0 - y)), rel, (0.0, 0.6), 1.5, CFG)
        v, w = ch.v, ch.omega
        x, y, yaw = x + v * dt * math.cos(yaw), y + v * dt * math.sin(yaw), yaw + w * dt
        assert 2.0 - x >= CFG.robot_radius_m, (x, y)


def test_hemmed_in_it_does_not_move():
    ring = np.array([(0.35 * math.cos(a), 0.35 * math.sin(a)) for a in np.linspace(0, 2 * math.pi, 60)])
    c = choose((0.5, 0.0), (0.0, 0.0), (3.0, 0.0), ring, (0.0, 1.0), 1.5, CFG)
    assert c.v == 0.0      # every way forward comes closer to a return


GOAL = (10.0, 2.2)   # the straight line from the start clips the box's upper corner


def _drive(use_dwa: bool, box=((4.0, -1.0), (5.0, -1.0), (5.0, 1.0), (4.0, 1.0)), start=Pose(0.0, 0.0, 0.0),
           goal=GOAL, beams: int = 180, steps: int = 1000):
    """A robot drives from ``start`` to ``goal`` past a box (x0 < x1, y0 < y1 corners, in order)
    it was not told about; kinematic, lidar by ray casting.  Returns whether it got within
    0.3 m, the least distance to the box, and where it ended.  (With the goal straight behind
    the box DWA alone stops in front of it, the local minimum that the station's re-plan on
    the lidar layer resolves; by default the route only grazes the box.)"""
    box = np.array(box)
    (bx0, by0), (bx1, by1) = box.min(axis=0), box.max(axis=0)
    segments = np.hstack([box, np.roll(box, -1, axis=0)])
    law = make_controller("slot_pursuit")
    pose, v, w = start, 0.0, 0.0
    angles = np.linspace(-math.pi, math.pi, beams, endpoint=False)
    min_clear, dt = math.inf, 0.04
    for _ in range(steps):
        ref = SlotReference(Pose(goal[0], goal[1], start.yaw), 0.0, 0.0)
        dv, dw = law.compute(pose, ref, MotionLimits(0.6, 1.5))
        if use_dwa:
            r = cast_rays((pose.x, pose.y), angles + pose.yaw, 8.0, segments, np.zeros((0, 3)))
            pts = scan_points(-math.pi, 2 * math.pi / beams, r, 8.0)
            c, s = math.cos(pose.yaw), math.sin(pose.yaw)
            tgt = (c * (goal[0] - pose.x) + s * (goal[1] - pose.y), -s * (goal[0] - pose.x) + c * (goal[1] - pose.y))
            ch = choose((dv, dw), (v, w), tgt, pts, (0.0, 0.6), 1.5, CFG)
            dv, dw = ch.v, ch.omega
        v, w = dv, dw
        pose = Pose(pose.x + v * dt * math.cos(pose.yaw), pose.y + v * dt * math.sin(pose.yaw), pose.yaw + w * dt)
        dx = max(bx0 - pose.x, 0.0, pose.x - bx1)
        dy = max(by0 - pose.y, 0.0, pose.y - by1)
        min_clear = min(min_clear, math.hypot(dx, dy))
        if math.hypot(pose.x - goal[0], pose.y - goal[1]) < 0.3:
            return True, min_clear, pose
    return False, min_clear, pose


def test_round_an_unknown_box_to_the_goal():
    reached, clear, _ = _drive(use_dwa=True)
    assert reached and clear >= 0.3, clear            # the robot's radius: no contact
    _, clear_plain, _ = _drive(use_dwa=False)
    assert clear_plain < 0.3                           # the tracking law alone drives into it


def test_inside_the_margin_at_a_corner_it_backs_off_and_goes_round():
    """Pushed 0.12 m from a rock's corner (inside its margin), facing along the rock's face toward
    the goal beyond: every arc forward comes closer, so it may only turn; turning to face the goal
    again and again it would stay there for good.  It turns away, leaves the margin, and drives
    round to the goal without touching the rock."""
    reached, closest, pose = _drive(True, box=((0.0, -2.0), (2.0, -2.0), (2.0, 0.0), (0.0, 0.0)),
                                    start=Pose(2.3, 0.3, math.pi), goal=(-1.5, 0.8), beams=360, steps=1500)
    assert reached, pose
    assert closest >= CFG.robot_radius_m, closest


def test_a_target_its_arcs_overshoot_holds_the_robot_back():
    """Why the agent aims the window at where a moving slot will be: 1 m behind its slot and
    wanting to catch up, a robot at 0.48 m/s does not speed up past the 0.5 m/s at which its arcs
    (2 s) end at the slot's present place (faster arcs end past it, facing away from it); aimed
    at where the slot will be, it does."""
    now = choose((1.0, 0.0), (0.48, 0.0), (1.0, 0.0), np.empty((0, 2)), (0.0, 1.0), 1.5, CFG)
    ahead = choose((1.0, 0.0), (0.48, 0.0), (1.0 + 0.5 * CFG.horizon_s, 0.0), np.empty((0, 2)), (0.0, 1.0), 1.5, CFG)
    assert now.v <= 0.5 + 1e-9
    assert ahead.v > 0.5

"""S4's back end and the whole SLAM on a synthetic world with known poses: the pose graph's
Jacobians, a loop that closes, a false loop refused, and the map against the true walls."""
import math

import numpy as np
import pytest

from fleetd.slam.evaluation import score
from fleetd.slam.graph_slam import GraphSlam
from fleetd.slam.odometry_noise import OdometryNoise, integrate, noisy_increments
from fleetd.slam.pose_graph import PoseGraph
from fleetd.slam.se2 import between, compose

from . import ring_world


def test_pose_graph_jacobians_match_finite_differences():
    rng = np.random.default_rng(2)
    poses = rng.normal(size=(2, 3))
    z = np.array([[0.3, -0.2, 0.4]])
    i, j = np.array([0]), np.array([1])
    e, _ = PoseGraph._errors(poses, i, j, z)
    H, b = PoseGraph()._normal_equations(poses, i, j, z, np.eye(3)[None], np.array([False]))
    J = np.zeros((3, 6))
    for k in range(6):
        q = poses.ravel().copy()
        q[k] += 1e-7
        e2, _ = PoseGraph._errors(q.reshape(2, 3), i, j, z)
        J[:, k] = (e2 - e)[0] / 1e-7
    assert np.allclose(H.toarray(), J.T @ J, atol=1e-5)
    assert np.allclose(b, J.T @ e[0], atol=1e-5)


def test_a_loop_closure_pulls_biased_odometry_back():
    truth = [(5 * math.cos(t), 5 * math.sin(t), t + math.pi / 2) for t in np.linspace(0, 2 * math.pi, 61)[:-1]]
    biased = [compose(inc, (0.0, 0.0, math.radians(1.0))) for inc in
              [between(a, b) for a, b in zip(truth, truth[1:])]]      # every step turns 1 degree too much
    g = PoseGraph()
    for pose in integrate(truth[0], biased):
        g.add_node(pose)
    info = np.diag([1 / 0.02 ** 2, 1 / 0.02 ** 2, 1 / math.radians(2) ** 2])
    for k, z in enumerate(biased):
        g.add_edge(k, k + 1, z, info)
    end_error = lambda: math.hypot(*(g.poses[-1, :2] - np.array(truth[-1][:2])))   # noqa: E731
    before = end_error()
    g.add_edge(0, len(truth) - 1, between(truth[0], truth[-1]), info * 10, robust=True)
    g.optimise()
    assert before > 3.0
    assert end_error() < 0.2


@pytest.fixture(scope="module")
def ring_run():
    poses = ring_world.drive()
    rng = np.random.default_rng(3)
    increments = noisy_increments(poses, OdometryNoise(), rng)
    slam = GraphSlam(start=poses[0])
    updates = [slam.add(increments[k - 1] if k else (0.0, 0.0, 0.0), ring_world.ANGLES,
                        ring_world.scan(p, rng), ring_world.RANGE_MAX) for k, p in enumerate(poses)]
    return poses, increments, slam, updates


def test_slam_closes_the_ring_and_beats_odometry(ring_run):
    poses, increments, slam, updates = ring_run
    stamps = [float(k) for k in range(len(poses))]
    estimate = slam.trajectory()
    assert len(estimate) == len(poses)
    slam_scores = score(poses, estimate, stamps)
    odometry_scores = score(poses, integrate(poses[0], increments), stamps)
    assert slam.loops_accepted > 0 and any(u.loop_closed for u in updates)
    assert odometry_scores.ate_rmse_m > 1.0
    assert slam_scores.ate_rmse_m < 0.1
    assert slam_scores.rpe10_m < 0.05 and slam_scores.rpe10_deg < 0.5
    assert np.mean([u.matched for u in updates[1:]]) > 0.95      # a scan into unseen space may not match


def test_slam_map_lies_on_the_true_walls(ring_run):
    _, _, slam, _ = ring_run
    grid = slam.occupancy()
    rows, cols = np.nonzero(grid.occupied())
    cells = np.column_stack([grid.x0_m + (cols + 0.5) * grid.res_m, grid.y0_m + (rows + 0.5) * grid.res_m])
    assert len(cells) > 1000
    assert (ring_world.distance_to_walls(cells) < 0.1).mean() > 0.97
    # the corridor's middle is seen free, the block inside the ring is never seen at all
    r, c, _ = grid.cells(np.array([[12.0, 2.5], [12.0, 8.0]]))
    assert grid.free()[r[0], c[0]] and grid.unknown()[r[1], c[1]]


def test_a_false_loop_is_refused_and_a_true_one_accepted(ring_run):
    poses, _, slam, _ = ring_run
    scans = slam.keyframe_scans
    a, b = 5, len(scans) - 5
    truth = between(poses[scans[a]], poses[scans[b]])
    before = slam.graph.poses.copy()
    refused = slam.loops_refused
    wrong = compose(truth, (1.5, 0.0, math.radians(10)))      # a corridor 1.5 m on, turned 10 degrees
    assert not slam.propose_loop(a, b, wrong, np.diag([0.02 ** 2, 0.02 ** 2, math.radians(0.5) ** 2]))
    assert slam.loops_refused == refused + 1
    assert np.array_equal(slam.graph.poses, before)
    assert slam.propose_loop(a, b, truth, np.diag([0.02 ** 2, 0.02 ** 2, math.radians(0.5) ** 2]))


def test_pose_graph_priors_place_it_in_the_world_without_a_gauge():
    g = PoseGraph()
    g.add_node((0.0, 0.0, 0.0))
    g.add_node((1.0, 0.0, 0.0))
    g.add_edge(0, 1, (1.0, 0.0, 0.0), np.eye(3) * 1e4)
    # both nodes 3 m east of where they are; yaw left free by the priors' information
    for k in range(2):
        g.add_prior(k, (3.0 + k, 0.0, 0.0), np.diag([1.0, 1.0, 0.0]))
    g.add_prior(0, (0.0, 0.0, 0.0), np.diag([1e-4, 1e-4, 1.0]))     # weak: holds the yaw
    g.optimise()
    assert np.allclose(g.poses[:, :2], [[3.0, 0.0], [4.0, 0.0]], atol=0.01)   # node 0 moved: no gauge
    assert abs(g.poses[0, 2]) < 1e-3
    with pytest.raises(ValueError, match="node 5"):
        g.add_prior(5, (0.0, 0.0, 0.0), np.eye(3))


def _drive(gnss_std_m: float | None, start_error=(2.0, -1.5, math.radians(6))):
    poses = ring_world.drive()[:120]                  # the first lap's three sides
    rng = np.random.default_rng(4)
    increments = noisy_increments(poses, OdometryNoise(), rng)
    slam = GraphSlam(start=compose(poses[0], start_error))
    for k, p in enumerate(poses):
        gnss = None
        if gnss_std_m is not None:
            gnss = (p[0] + rng.normal(0, gnss_std_m), p[1] + rng.normal(0, gnss_std_m), gnss_std_m)
        slam.add(increments[k - 1] if k else (0.0, 0.0, 0.0), ring_world.ANGLES, ring_world.scan(p, rng),
                 ring_world.RANGE_MAX, gnss=gnss)
    estimate = np.asarray(slam.trajectory())[:, :2]
    error = np.hypot(*(estimate - np.asarray(poses)[:, :2]).T)
    return slam, error


def test_gnss_priors_take_the_map_frame_from_a_wrong_start_to_the_world():
    alone, error_alone = _drive(None)
    anchored, error = _drive(1.0)
    assert alone.gnss_priors == 0 and alone.graph.prior_count == 0
    assert anchored.gnss_priors == 120
    assert error_alone[-30:].mean() > 2.0                    # the start's error, carried along
    assert error[-30:].mean() < 0.4 and error.max() < 1.5     # 1 m GNSS, averaged by the graph

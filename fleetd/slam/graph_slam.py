"""Graph SLAM of a 2D lidar (S4): scan-to-map tracking, keyframes, loop closures, pose graph.

`GraphSlam.add` takes one scan and the odometry increment since the previous one, and:

1. **tracks**: predicts the pose from odometry and matches the scan (`ScanMatcher`, a
   correlative window search then a finer one) against a local map made of the last
   ``local_keyframes`` keyframes' returns at their current estimates;
2. **keyframes**: when the pose moved ``keyframe_m`` or turned ``keyframe_rad`` since the
   last keyframe, the scan becomes a node of the pose graph, tied to the previous node by the
   match (its covariance from the match's peak) and by the odometry;
3. **closes loops**: a new node near an older part of the map (``loop_radius_m``, at least
   ``loop_min_gap`` nodes back) is matched against that part's local map over a wider window,
   first on a coarse field, then finely.  A match scoring ``loop_min_score`` or more whose
   correction is plausible for the drift since then becomes a robust edge; the graph is
   optimised (`PoseGraph`), and a closure whose χ² after optimisation exceeds ``loop_chi2_max``
   is refused: its edge is removed and the poses restored;
4. **anchors** (optional): a GNSS position given with a scan becomes a robust prior on its
   node's position (`PoseGraph.add_prior`), the first one with a weak prior on the start's
   whole pose; every ``gnss_optimise_every`` priors the graph is optimised, so the map frame
   cannot drift away from the GNSS between loop closures, nor stay where a wrong start put it;
5. **maps**: `occupancy` renders every keyframe's scan at its optimised pose into a log-odds
   grid (`LogOddsGrid`), free space along each beam.

Poses are (x, y, yaw) of the lidar in the map frame (the first pose given, or the origin),
metres and radians.  Pure: no clock, no I/O; the same inputs give the same map.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from fleetd.slam.icp import IcpParams, Reference
from fleetd.slam.log_odds import LogOddsGrid, LogOddsParams
from fleetd.slam.pose_graph import PoseGraph
from fleetd.slam.scan_match import Match, MatchParams, ScanMatcher, scan_points
from fleetd.slam.se2 import Pose2, between, compose, transform_points, wrap


@dataclass(frozen=True)
class SlamParams:
    res_m: float = field(default=0.05, metadata={"gt": 0})              # the matcher's and the map's cells
    use_range_m: float = field(default=25.0, metadata={"gt": 0})        # returns farther away are not used
    keyframe_m: float = field(default=0.3, metadata={"gt": 0})
    keyframe_rad: float = field(default=math.radians(10), metadata={"gt": 0})
    local_keyframes: int = field(default=10, metadata={"ge": 1})         # the tracking map's keyframes
    track: MatchParams = MatchParams(window_m=0.6, window_rad=math.radians(20))
    # The tracking match's prior around the odometry's guess (1 sigma): a fraction of the step plus a floor.
    track_prior_frac: float = field(default=0.15, metadata={"gt": 0})
    track_prior_rad_per_m: float = field(default=math.radians(5), metadata={"gt": 0})
    track_prior_floor_m: float = field(default=0.1, metadata={"gt": 0})
    track_prior_floor_rad: float = field(default=math.radians(3), metadata={"gt": 0})
    track_min_score: float = field(default=0.25, metadata={"ge": 0, "le": 1})   # below: odometry only
    icp: IcpParams = IcpParams()
    # Odometry's standard deviation per step, for its edges: a fraction of the step, plus a floor.
    odometry_frac: float = field(default=0.1, metadata={"gt": 0})
    odometry_rad_per_m: float = field(default=math.radians(3), metadata={"gt": 0})
    match_sigma_floor_m: float = field(default=0.02, metadata={"gt": 0})
    match_sigma_floor_rad: float = field(default=math.radians(0.5), metadata={"gt": 0})
    loop_radius_m: float = field(default=4.0, metadata={"gt": 0})
    loop_min_gap: int = field(default=20, metadata={"ge": 1})           # nodes between a closure's ends
    loop_min_path_m: float = field(default=10.0, metadata={"ge": 0})    # and this far apart along the graph
    loop_half_span: int = field(default=5, metadata={"ge": 0})          # the older part's map: its node ± this
    # The loop search window grows with the graph's path between the two ends (their drift):
    loop_window_m: float = field(default=1.5, metadata={"gt": 0})            # at least
    loop_window_frac: float = field(default=0.03, metadata={"gt": 0})        # of the path
    loop_window_max_m: float = field(default=6.0, metadata={"gt": 0})
    loop_window_rad: float = field(default=math.radians(15), metadata={"gt": 0})
    loop_window_rad_per_m: float = field(default=math.radians(0.15), metadata={"gt": 0})
    loop_window_max_rad: float = field(default=math.radians(40), metadata={"gt": 0})
    loop_edge_m: float = field(default=0.5, metadata={"gt": 0})              # a closure's length in that path
    loop_min_score: float = field(default=0.55, metadata={"gt": 0, "le": 1})
    loop_max_ambiguity: float = field(default=0.9, metadata={"gt": 0, "le": 1})  # runner-up / best, at most
    loop_chi2_max: float = field(default=25.0, metadata={"gt": 0})
    gnss_optimise_every: int = field(default=5, metadata={"ge": 1})     # GNSS priors between optimisations
    gnss_iterations: int = field(default=5, metadata={"ge": 1})
    # The start's weak prior, once GNSS priors exist (they alone leave a standing robot's yaw free).
    gnss_start_std_m: float = field(default=10.0, metadata={"gt": 0})
    gnss_start_std_rad: float = field(default=1.0, metadata={"gt": 0})
    map: LogOddsParams = LogOddsParams()


@dataclass(frozen=True)
class SlamUpdate:
    pose: Pose2                 # the scan's pose, map frame
    covariance: np.ndarray      # 3 x 3 over (x, y, yaw), from the match (or the odometry when it failed)
    matched: bool               # the scan matched the local map (False: odometry only)
    keyframe: bool              # the scan became a node of the graph
    loop_closed: bool           # a loop closure was accepted at this scan


@dataclass(frozen=True)
class _Keyframe:
    points: np.ndarray          # returns in the lidar's frame (n x 2, m), for matching
    angles_rad: np.ndarray      # the whole scan, for the map
    ranges_m: np.ndarray


class GraphSlam:
    def __init__(self, params: SlamParams = SlamParams(), start: Pose2 = (0.0, 0.0, 0.0)):
        self.params = params
        self.graph = PoseGraph()
        self.keyframes: list[_Keyframe] = []
        self.keyframe_scans: list[int] = []            # node k is the scan number keyframe_scans[k]
        self._pose: Pose2 = start
        self._since_node: Pose2 = (0.0, 0.0, 0.0)     # odometry since the last node
        self._scan_refs: list[tuple[int, Pose2]] = []  # every scan: (node, its pose seen from the node)
        self.loops_accepted = 0
        self.loops_refused = 0
        self._gnss_since_optimise = 0
        self._coarse = replace(params.track, window_m=params.loop_window_m, window_rad=params.loop_window_rad,
                               coarse_m=0.15, coarse_rad=math.radians(2.5), sigma_m=0.2, max_points=90)
        self._refine = replace(params.track, window_m=0.15, window_rad=math.radians(3),
                               coarse_m=0.05, coarse_rad=math.radians(1))

    # -- the trajectory -------------------------------------------------------------------
    @property
    def pose(self) -> Pose2:
        return self._pose

    def trajectory(self) -> list[Pose2]:
        """Every scan's pose given so far, at the graph's current (optimised) estimate."""
        return [compose(tuple(self.graph.poses[n]), off) if n >= 0 else off for n, off in self._scan_refs]

    # -- one scan -------------------------------------------------------------------------
    def add(self, odometry: Pose2, angles_rad: np.ndarray, ranges_m: np.ndarray, range_max_m: float,
            gnss: tuple[float, float, float] | None = None) -> SlamUpdate:
        """Add a scan taken after moving ``odometry`` (dx, dy, dyaw in the previous scan's frame),
        with, if known, a GNSS position (x, y, 1-sigma; map frame, m) of the lidar at the scan."""
        p = self.params
        r = np.asarray(ranges_m, float)
        ranges = np.where(np.isnan(r) | (r <= p.use_range_m), r, np.inf)     # NaN (no beam) stays NaN
        points = scan_points(angles_rad, ranges, min(range_max_m, p.use_range_m), p.track.max_points)
        guess = compose(self._pose, odometry)
        self._since_node = compose(self._since_node, odometry)
        match = self._track(points, angles_rad, ranges, range_max_m, guess)
        if match is not None:
            pose, cov, matched = (match.x, match.y, match.yaw), self._floor(match.covariance), True
        else:
            pose, cov, matched = guess, self._odometry_cov(self._since_node), False
        self._pose = pose
        keyframe = self._is_keyframe(pose)
        loop = False
        if keyframe:
            loop = self._add_node(pose, cov, points, angles_rad, ranges)
        node = len(self.keyframes) - 1
        offset = between(tuple(self.graph.poses[node]), self._pose)
        self._scan_refs.append((node, offset))
        if gnss is not None:
            self._anchor(node, offset, gnss)
        return SlamUpdate(self._pose, cov, matched, keyframe, loop)

    @property
    def gnss_priors(self) -> int:
        return max(0, self.graph.prior_count - 1)

    def _anchor(self, node: int, offset: Pose2, gnss: tuple[float, float, float]) -> None:
        """The GNSS position of a scan ``offset`` from ``node`` as a prior on the node's position."""
        p = self.params
        x, y, std = gnss
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(std) and std > 0):
            return
        if self.graph.prior_count == 0:
            sm, sr = p.gnss_start_std_m, p.gnss_start_std_rad
            self.graph.add_prior(0, tuple(self.graph.poses[0]), np.diag([1 / sm ** 2, 1 / sm ** 2, 1 / sr ** 2]))
        yaw = self.graph.poses[node, 2]
        c, s = math.cos(yaw), math.sin(yaw)
        at_node = (x - (c * offset[0] - s * offset[1]), y - (s * offset[0] + c * offset[1]), 0.0)
        self.graph.add_prior(node, at_node, np.diag([1 / std ** 2, 1 / std ** 2, 0.0]))
        self._gnss_since_optimise += 1
        if self._gnss_since_optimise >= p.gnss_optimise_every and len(self.keyframes) > 1:
            self._gnss_since_optimise = 0
            self.graph.optimise(iterations=p.gnss_iterations)
            self._pose = compose(tuple(self.graph.poses[node]), offset)

    def _track(self, points, angles_rad, ranges, range_max_m, guess: Pose2) -> Match | None:
        if not self.keyframes or len(points) < 10:
            return None
        first = max(0, len(self.keyframes) - self.params.local_keyframes)
        nodes = range(first, len(self.keyframes))
        matcher = self._local_matcher(nodes, guess, self.params.track, self.params.res_m)
        if matcher is None:
            return None
        m = matcher.match_points(points, guess, self._prior_cov(self._since_node))
        if m is None or m.score < self.params.track_min_score:
            return None
        return self._refine_icp(nodes, points, m)

    def _refine_icp(self, nodes, points: np.ndarray, m: Match) -> Match:
        """``m`` refined by point-to-line ICP on the returns of ``nodes``; ``m`` itself if ICP strays."""
        p = self.params
        cloud = self._cloud(nodes)
        if len(cloud) < p.icp.min_pairs:
            return m
        found = Reference(cloud, p.icp).align(points, (m.x, m.y, m.yaw))
        if found is None:
            return m
        d = between((m.x, m.y, m.yaw), found.pose)
        if math.hypot(d[0], d[1]) > 2 * p.track.coarse_m or abs(d[2]) > 2 * p.track.coarse_rad:
            return m
        return Match(*found.pose, m.score, found.covariance)

    def _cloud(self, nodes) -> np.ndarray:
        """The returns of ``nodes`` at their current estimates (world frame, n x 2)."""
        clouds = [transform_points(tuple(self.graph.poses[k]), self.keyframes[k].points) for k in nodes]
        return np.concatenate(clouds) if clouds else np.zeros((0, 2))

    def _local_matcher(self, nodes, centre: Pose2, mp: MatchParams, res_m: float) -> ScanMatcher | None:
        """A matcher over the returns of ``nodes`` at their current estimates (None: under 10 returns)."""
        pts = self._cloud(nodes)
        if len(pts) < 10:
            return None
        margin = 2 * mp.window_m + 1.0
        lo = np.minimum(pts.min(axis=0), np.array(centre[:2])) - margin
        hi = np.maximum(pts.max(axis=0), np.array(centre[:2])) + margin
        shape = tuple(np.ceil((hi - lo)[::-1] / res_m).astype(int) + 1)
        occ = np.zeros(shape, bool)
        col = np.floor((pts[:, 0] - lo[0]) / res_m).astype(int)
        row = np.floor((pts[:, 1] - lo[1]) / res_m).astype(int)
        occ[row, col] = True
        return ScanMatcher(occ, res_m, float(lo[0]), float(lo[1]), mp)

    def _is_keyframe(self, pose: Pose2) -> bool:
        if not self.keyframes:
            return True
        d = between(tuple(self.graph.poses[-1]), pose)
        return math.hypot(d[0], d[1]) >= self.params.keyframe_m or abs(d[2]) >= self.params.keyframe_rad

    def _add_node(self, pose: Pose2, cov: np.ndarray, points, angles_rad, ranges) -> bool:
        prev = len(self.keyframes) - 1
        node = self.graph.add_node(pose)
        self.keyframes.append(_Keyframe(points, np.asarray(angles_rad, float), ranges))
        self.keyframe_scans.append(len(self._scan_refs))
        if prev >= 0:
            z_match = between(tuple(self.graph.poses[prev]), pose)
            self.graph.add_edge(prev, node, z_match, np.linalg.inv(cov))
            self.graph.add_edge(prev, node, self._since_node, np.linalg.inv(self._odometry_cov(self._since_node)))
        self._since_node = (0.0, 0.0, 0.0)
        return self._close_loop(node)

    # -- loop closure ---------------------------------------------------------------------
    def _close_loop(self, node: int) -> bool:
        p = self.params
        if node < p.loop_min_gap or len(self.keyframes[node].points) < 10:
            return False
        old = node - p.loop_min_gap + 1
        path = self._graph_path_m(node)[:old]          # how far apart the graph holds them (m)
        window_m = np.clip(p.loop_window_frac * path, p.loop_window_m, p.loop_window_max_m)
        d = np.hypot(*(self.graph.poses[:old, :2] - self.graph.poses[node, :2]).T)
        # a loop: near in space, far along the graph (not just the path a few metres back)
        reach = np.where(path >= np.maximum(p.loop_min_path_m, 3.0 * d), d - (p.loop_radius_m + window_m), np.inf)
        if reach.min() > 0:
            return False
        cand = int(np.argmin(np.where(reach <= 0, d, np.inf)))
        window = (float(window_m[cand]),
                  float(np.clip(p.loop_window_rad_per_m * path[cand], p.loop_window_rad, p.loop_window_max_rad)))
        span = [k for k in range(cand - p.loop_half_span, cand + p.loop_half_span + 1) if 0 <= k < old]
        here = tuple(self.graph.poses[node])
        pts = self.keyframes[node].points
        coarse_map = self._local_matcher(span, here, self._coarse, 2 * p.res_m)
        if coarse_map is None:
            return False
        coarse = coarse_map.match_points(pts, here, window=window)
        if coarse is None or coarse.runner_up > p.loop_max_ambiguity * coarse.score:
            return False
        fine = self._local_matcher(span, here, self._refine, p.res_m).match_points(pts, (coarse.x, coarse.y, coarse.yaw))
        if fine is None or fine.score < p.loop_min_score:
            return False
        fine = self._refine_icp(span, pts, fine)
        found = (fine.x, fine.y, fine.yaw)
        return self.propose_loop(cand, node, between(tuple(self.graph.poses[cand]), found), fine.covariance)

    def propose_loop(self, old: int, new: int, relative: Pose2, covariance: np.ndarray) -> bool:
        """Add the closure "node ``new`` seen from node ``old`` is ``relative``" (covariance 3 x 3)
        if the graph agrees: optimise with it as a robust edge, and refuse it (edge removed, poses
        restored) when its χ² afterwards exceeds ``loop_chi2_max``.  True when accepted."""
        saved = self.graph.poses.copy()
        edge = self.graph.add_edge(old, new, relative, np.linalg.inv(self._floor(covariance)), robust=True)
        self.graph.optimise()
        if self.graph.chi2([edge])[0] > self.params.loop_chi2_max:
            self.graph.remove_edge(edge)
            self.graph.poses = saved
            self.loops_refused += 1
            return False
        self.loops_accepted += 1
        if new == len(self.keyframes) - 1:
            self._pose = tuple(self.graph.poses[new])
        return True

    # -- covariances ----------------------------------------------------------------------
    def _graph_path_m(self, node: int) -> np.ndarray:
        """Each node's distance from ``node`` through the graph (m): the path travelled between
        them, where a loop closure counts ``loop_edge_m``; it bounds how far apart drift can put them."""
        from scipy.sparse import coo_matrix
        from scipy.sparse.csgraph import dijkstra

        i, j, z, robust = self.graph.edge_arrays()
        w = np.where(robust, self.params.loop_edge_m, np.hypot(z[:, 0], z[:, 1]) + 1e-3)
        n = len(self.graph.poses)
        adjacency = coo_matrix((w, (i, j)), shape=(n, n)).tocsr()
        return dijkstra(adjacency, directed=False, indices=node)

    def _floor(self, cov: np.ndarray) -> np.ndarray:
        p = self.params
        return cov + np.diag([p.match_sigma_floor_m ** 2, p.match_sigma_floor_m ** 2, p.match_sigma_floor_rad ** 2])

    def _prior_cov(self, step: Pose2) -> np.ndarray:
        """How far from the odometry's guess the tracking match may plausibly land (1 sigma)."""
        p = self.params
        length = math.hypot(step[0], step[1])
        st = p.track_prior_frac * length + p.track_prior_floor_m
        sr = p.track_prior_rad_per_m * length + p.track_prior_frac * abs(wrap(step[2])) + p.track_prior_floor_rad
        return np.diag([st * st, st * st, sr * sr])

    def _odometry_cov(self, step: Pose2) -> np.ndarray:
        p = self.params
        length = math.hypot(step[0], step[1])
        st = p.odometry_frac * length + 0.01
        sr = p.odometry_rad_per_m * length + p.odometry_frac * abs(wrap(step[2])) + math.radians(0.5)
        return np.diag([st * st, st * st, sr * sr])

    # -- the map --------------------------------------------------------------------------
    def occupancy(self, res_m: float | None = None, range_max_m: float | None = None,
                  last: int | None = None) -> LogOddsGrid:
        """The log-odds grid of every keyframe's scan (or the ``last`` ones') at its optimised pose
        (beams up to ``use_range_m``)."""
        return self.snapshot(last).occupancy(res_m, range_max_m)

    def snapshot(self, last: int | None = None) -> "MapSnapshot":
        """The keyframes (all, or the ``last`` ones) at their poses now: cheap to take, and the map
        can be drawn from it on another thread while the SLAM goes on."""
        first = 0 if last is None else max(0, len(self.keyframes) - last)
        return MapSnapshot(tuple(self.keyframes[first:]), self.graph.poses[first:len(self.keyframes)].copy(), self.params)


@dataclass(frozen=True)
class MapSnapshot:
    """Keyframes and their poses (k x 3) as they were; `occupancy` draws their map."""

    keyframes: tuple[_Keyframe, ...]
    poses: np.ndarray
    params: SlamParams
    std_m: float = 0.0            # how far the map frame may be off the world there (1-sigma, m), if known

    def occupancy(self, res_m: float | None = None, range_max_m: float | None = None) -> LogOddsGrid:
        """The log-odds grid of the keyframes' scans at their poses (beams up to ``use_range_m``)."""
        p = self.params
        res = res_m or p.res_m
        reach = min(range_max_m or p.use_range_m, p.use_range_m)
        pts = [transform_points(tuple(pose), kf.points) for pose, kf in zip(self.poses, self.keyframes)]
        allp = np.concatenate(pts + [self.poses[:, :2]])
        lo, hi = allp.min(axis=0) - 1.0, allp.max(axis=0) + 1.0
        shape = tuple(np.ceil((hi - lo)[::-1] / res).astype(int) + 1)
        grid = LogOddsGrid(shape, res, float(lo[0]), float(lo[1]), p.map)
        for pose, kf in zip(self.poses, self.keyframes):
            r = kf.ranges_m
            r = np.where(np.isnan(r) | (np.isfinite(r) & (r < reach)), r, np.inf)     # NaN: no beam
            grid.integrate(tuple(pose), kf.angles_rad, np.minimum(r, reach), reach)
        return grid

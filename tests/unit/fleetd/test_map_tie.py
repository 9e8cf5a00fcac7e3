"""Tying the drone map to the SLAM map (S5, `fleetd.mapping.map_tie`): a drone map laid by biased
telemetry (rotated, shifted, scaled) is brought back onto the world the lidar map is in."""
from __future__ import annotations

import math

import numpy as np
import pytest

from fleetd.mapping.map_matching import Similarity2D, compose
from fleetd.mapping.map_tie import MapTie, MapTieParams
from fleetd.mapping.occupancy import OCCUPIED, UNKNOWN
from fleetd.perception.obstacles import polygon_area
from fleetd.station.map_builder import MapLayers
from sim_backends.models.map_pairs import map_pair, transform_error

RES = 0.1
SEEN_WIDTH_M = 50.0          # the drone has seen x < 50 m of the 80 x 50 m world


def drone_layers(boxes, survey: Similarity2D, tie: Similarity2D = Similarity2D()) -> MapLayers:
    """The drone's map of ``boxes`` as its telemetry (world -> ``survey``) lays it, then ``tie``d."""
    to_world = compose(tie, survey)
    h, w = int(50.0 / RES), int(SEEN_WIDTH_M / RES)
    px_to_survey = np.array([[RES, 0.0, RES / 2], [0.0, -RES, h * RES - RES / 2], [0.0, 0.0, 1.0]])
    seen_boxes = [b for b in boxes if b[:, 0].max() < SEEN_WIDTH_M]
    return MapLayers(0.0, RES, np.zeros((h, w, 3), np.uint8), np.ones((h, w), bool),
                     compose(tie, survey).matrix() @ px_to_survey, tuple(to_world.apply(b) for b in seen_boxes),
                     None, tie)


@pytest.fixture(scope="module")
def pair():
    # the lidar map in the world frame (the SLAM's map frame is the world's), over the drone's area
    return map_pair(np.random.default_rng(3), local_centre_x=25.0, max_rotation_deg=0.0, max_shift_m=0.0,
                    max_scale=0.0)


def test_obstacle_grid_is_the_polygons_over_the_seen_area(pair):
    layers = drone_layers(pair.boxes, Similarity2D())
    grid = layers.obstacle_grid((-5.0, -5.0, 60.0, 55.0), RES)
    assert grid.value_at(-2.0, 10.0) == UNKNOWN and grid.value_at(55.0, 10.0) == UNKNOWN   # outside the mosaic
    b = next(b for b in pair.boxes if b[:, 0].max() < SEEN_WIDTH_M)
    assert grid.value_at(*b.mean(axis=0)) == OCCUPIED
    assert (grid.cells == OCCUPIED).sum() * RES ** 2 == pytest.approx(
        sum(polygon_area(q) for q in layers.obstacles_m), rel=0.1)


def test_a_biased_drone_map_is_tied_back_onto_the_world(pair):
    survey = Similarity2D(math.radians(2.0), 1.5, -1.0, 1.02)         # GNSS offset, compass error, altitude
    tie = MapTie(MapTieParams(res_m=0.05))
    outcome = tie.match(pair.local, drone_layers(pair.boxes, survey), 0.0)
    assert outcome.tied, outcome.reason
    assert outcome.confidence >= 0.75 and outcome.pairs >= 6
    pos_err, rot_err = transform_error(compose(outcome.tie, survey), Similarity2D(), pair.local)
    assert pos_err <= 0.2 and rot_err <= 1.0
    # tied, the next match finds (almost) nothing left to correct, and the tie stays where it is
    again = tie.match(pair.local, drone_layers(pair.boxes, survey, outcome.tie), 12.0)
    assert again.tied and again.correction_m < 0.1
    assert transform_error(compose(again.tie, survey), Similarity2D(), pair.local)[0] <= 0.2
    assert (tie.tied, tie.refused) == (2, 0)


def test_no_overlap_is_refused_and_the_tie_kept():
    far = map_pair(np.random.default_rng(4), local_centre_x=70.0, max_rotation_deg=0.0, max_shift_m=0.0,
                   max_scale=0.0)
    kept = Similarity2D(0.01, 0.3, -0.2, 1.0)
    outcome = MapTie(MapTieParams(res_m=0.05)).match(far.local, drone_layers(far.boxes, Similarity2D(), kept), 0.0)
    assert not outcome.tied and outcome.tie == kept and outcome.reason


def test_a_correction_beyond_belief_is_refused(pair):
    survey = Similarity2D(0.0, 3.0, 0.0, 1.0)
    tie = MapTie(MapTieParams(res_m=0.05, max_correction_m=2.0))
    outcome = tie.match(pair.local, drone_layers(pair.boxes, survey), 0.0)
    assert not outcome.tied and "correction moves the map 3.0 m" in outcome.reason
    assert tie.due(5.0) is False and tie.due(10.0) is True          # not retried before period_s


def test_a_slam_map_unsure_of_the_world_is_not_tied_to(pair):
    """A SLAM map that may have drifted off the world would write its drift into the drone map."""
    survey = Similarity2D(math.radians(2.0), 1.5, -1.0, 1.02)
    tie = MapTie(MapTieParams(res_m=0.05, max_local_std_m=0.5))
    outcome = tie.match(pair.local, drone_layers(pair.boxes, survey), 0.0, local_std_m=0.8)
    assert not outcome.tied and "0.80 m off the world" in outcome.reason
    assert tie.match(pair.local, drone_layers(pair.boxes, survey), 20.0, local_std_m=0.3).tied


def test_a_tie_turning_the_map_beyond_a_compass_error_is_refused(pair):
    survey = Similarity2D(math.radians(8.0), 0.0, 0.0, 1.0)       # 8 deg: beyond any compass error
    outcome = MapTie(MapTieParams(res_m=0.05)).match(pair.local, drone_layers(pair.boxes, survey), 0.0)
    assert not outcome.tied and "turn the map 8.0 deg" in outcome.reason

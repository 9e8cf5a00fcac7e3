"""S5 map matching: the least-squares similarity against numpy's linear least squares, the
transform found between random worlds' maps against the known one, refusals where the maps
do not overlap, and the trials' command."""
import math
import subprocess
import sys

import numpy as np
import pytest

from fleetd.mapping.map_matching import MapMatchRefused, Similarity2D, match_maps, similarity_from_pairs
from fleetd.mapping.occupancy import OCCUPIED, UNKNOWN, OccupancyGrid
from sim_backends.models.map_pairs import map_pair, transform_error


def test_least_squares_similarity_matches_a_linear_solve():
    rng = np.random.default_rng(1)
    truth = Similarity2D(math.radians(17), 3.0, -2.0, 1.07)
    local = rng.uniform(-10, 10, (4, 2))
    assert similarity_from_pairs(local, truth.apply(local)).matrix() == pytest.approx(truth.matrix(), abs=1e-9)
    # with noise: the same least squares as solving [x -y 1 0; y x 0 1] (a, b, tx, ty) = g by lstsq
    local = rng.uniform(-10, 10, (30, 2))
    glob = truth.apply(local) + rng.normal(0, 0.05, (30, 2))
    A = np.zeros((60, 4))
    A[0::2] = np.column_stack([local[:, 0], -local[:, 1], np.ones(30), np.zeros(30)])
    A[1::2] = np.column_stack([local[:, 1], local[:, 0], np.zeros(30), np.ones(30)])
    a, b, tx, ty = np.linalg.lstsq(A, glob.ravel(), rcond=None)[0]
    found = similarity_from_pairs(local, glob)
    assert found.matrix()[:2] == pytest.approx(np.array([[a, -b, tx], [b, a, ty]]), abs=1e-9)


def test_similarity_inverse_undoes_it():
    t = Similarity2D(0.3, 1.0, 2.0, 0.9)
    p = np.array([[1.0, 2.0], [-3.0, 0.5]])
    assert t.inverse().apply(t.apply(p)) == pytest.approx(p)


@pytest.fixture(scope="module")
def trials():
    rng = np.random.default_rng(21)
    out = []
    for _ in range(80):
        pair = map_pair(rng)
        try:
            out.append((pair, match_maps(pair.local, pair.glob)))
        except MapMatchRefused as exc:
            out.append((pair, exc))
    return out


def test_maps_overlapping_by_half_match_within_20_cm_and_a_degree(trials):
    big = [(p, m) for p, m in trials if p.overlap >= 0.5]
    assert len(big) >= 40
    right = 0
    for pair, m in big:
        if isinstance(m, MapMatchRefused):
            continue
        err_m, err_deg = transform_error(m.transform, pair.truth, pair.local)
        assert err_m <= 0.2 and err_deg <= 1.0, (err_m, err_deg, pair.overlap)
        assert m.confidence >= 0.75 and m.pairs >= 6
        right += 1
    assert right / len(big) >= 0.95


def test_maps_that_do_not_overlap_are_refused_not_answered(trials):
    none = [(p, m) for p, m in trials if p.overlap < 0.05]
    assert len(none) >= 5
    for pair, m in none:
        assert isinstance(m, MapMatchRefused), (pair.overlap, m)


def test_an_empty_or_blank_local_map_is_refused_with_why():
    glob = map_pair(np.random.default_rng(2)).glob
    blank = OccupancyGrid(0.05, 0.0, 0.0, np.full((200, 200), UNKNOWN, np.int8))
    with pytest.raises(MapMatchRefused, match="occupied cells"):
        match_maps(blank, glob)
    wall = blank.cells.copy()
    wall[100, :] = OCCUPIED                              # one straight wall: no corners to pair
    with pytest.raises(MapMatchRefused):
        match_maps(OccupancyGrid(0.05, 10.0, 10.0, wall), glob)


def test_match_trials_command_reports_the_rates():
    out = subprocess.run([sys.executable, "-m", "sim_backends.cli.main", "match-trials", "--worlds", "30", "--seed", "3"],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert "right where the maps overlap by half or more" in out.stdout
    assert '"wrong_answers": 0' in out.stdout

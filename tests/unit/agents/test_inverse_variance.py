import numpy as np
import pytest

from agents.localisation.inverse_variance import fuse, inverse_variance_weights


def test_weights_follow_s11():
    a = inverse_variance_weights([1.0, 4.0, 4.0])
    # a_i = (1/d_i) / sum(1/d_j) = (1, .25, .25) / 1.5
    assert a == pytest.approx([2 / 3, 1 / 6, 1 / 6])
    assert a.sum() == pytest.approx(1.0)


def test_fused_variance_is_smaller_than_each():
    est, var = fuse([(0.0, 0.0), (1.0, 2.0)], [1.0, 1.0])
    assert est == pytest.approx([0.5, 1.0])
    assert var == pytest.approx(0.5)


def test_fusion_is_the_minimum_variance_combination():
    """Monte Carlo: the S11 weights beat equal weights on the empirical error variance."""
    rng = np.random.default_rng(3)
    truth = 5.0
    d = np.array([0.04, 1.0, 0.25])
    meas = truth + rng.normal(0.0, np.sqrt(d), size=(20000, 3))
    fused = meas @ inverse_variance_weights(d)
    assert np.var(fused - truth) < np.var(meas.mean(axis=1) - truth)
    assert np.var(fused - truth) == pytest.approx(1.0 / np.sum(1.0 / d), rel=0.05)


@pytest.mark.parametrize("bad", [[], [0.0, 1.0], [-1.0], [float("inf")], [float("nan")]])
def test_bad_variances_are_refused(bad):
    with pytest.raises(ValueError):
        inverse_variance_weights(bad)

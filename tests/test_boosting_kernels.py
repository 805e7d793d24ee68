"""The verifier's kernels against their plain-NumPy twins in tests/naive.py."""

import numpy as np
import pytest

import naive
from sklearn_mocap._kernels.boosting import (
    ensemble_scores,
    feature_moments,
    feature_ranges,
    rejection_matrix,
    select_weak_classifiers,
)
from sklearn_mocap.features import build_feature_pool


def _rows(rng, n_rows, n_markers, missing=0.2):
    pts = rng.normal(scale=100.0, size=(n_rows, n_markers, 3))
    pts[rng.random_sample((n_rows, n_markers)) < missing] = np.nan
    return pts


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_ranges_and_rejection_match_twin(axis):
    rng = np.random.RandomState(axis)
    pool = build_feature_pool(5)
    pos = _rows(rng, 40, 5)
    neg = _rows(rng, 30, 5)
    lo, hi, count = feature_ranges(pos, pool.kinds, pool.tuples, axis)
    lo_n, hi_n, count_n = naive.feature_ranges_naive(pos, pool.kinds, pool.tuples, axis)
    np.testing.assert_allclose(lo, lo_n, rtol=1e-12)
    np.testing.assert_allclose(hi, hi_n, rtol=1e-12)
    np.testing.assert_array_equal(count, count_n)
    lo, hi = lo - 0.1 * np.abs(lo), hi + 0.1 * np.abs(hi)
    reject, evaluable = rejection_matrix(neg, pool.kinds, pool.tuples, lo, hi, axis, True)
    reject_n, evaluable_n = naive.rejection_matrix_naive(neg, pool.kinds, pool.tuples, lo, hi, axis)
    np.testing.assert_array_equal(evaluable, evaluable_n)
    np.testing.assert_array_equal(reject, reject_n)
    reject_only, none = rejection_matrix(neg, pool.kinds, pool.tuples, lo, hi, axis, False)
    np.testing.assert_array_equal(reject_only, reject_n)
    assert none.shape == (0, 0)


@pytest.mark.parametrize("axis", [0, 2])
def test_moments_match_twin(axis):
    rng = np.random.RandomState(10 + axis)
    pool = build_feature_pool(5)
    pos = _rows(rng, 50, 5, missing=0.3)
    pos[:, 4] = np.nan  # marker 4 never present: its features have no value
    mean, std = feature_moments(pos, pool.kinds, pool.tuples, axis)
    mean_n, std_n = naive.feature_moments_naive(pos, pool.kinds, pool.tuples, axis)
    np.testing.assert_array_equal(np.isnan(mean), np.isnan(mean_n))
    assert np.isnan(mean).any() and not np.isnan(mean).all()
    np.testing.assert_allclose(mean, mean_n, rtol=1e-10, atol=1e-9)
    np.testing.assert_allclose(std, std_n, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("batch_size", [1, 7, 1000])
@pytest.mark.parametrize("seed", range(4))
def test_selection_matches_from_scratch_twin(batch_size, seed):
    rng = np.random.RandomState(seed)
    reject = (rng.random_sample((200, 60)) < rng.uniform(0.01, 0.2, size=60)).astype(np.uint8)
    severity = rng.randint(1, 6, size=200).astype(np.float64)
    order = rng.permutation(200).astype(np.int64)
    cost = rng.randint(2, 5, size=60).astype(np.float64)
    got = select_weak_classifiers(reject, severity, order, batch_size, 25, 3, cost)
    want = naive.select_weak_classifiers_naive(reject, severity, order, batch_size, 25, 3, cost)
    for g, w in zip(got, want):
        np.testing.assert_array_equal(g, w)


def test_selection_stops_at_target_and_when_nothing_rejects():
    reject = np.zeros((10, 3), dtype=np.uint8)
    reject[:6, 0] = 1  # feature 0 rejects 6 negatives; 4 are rejected by nothing
    sel, w, after = select_weak_classifiers(
        reject, np.ones(10), np.arange(10, dtype=np.int64), 100, 10, 0, np.ones(3)
    )
    assert sel.tolist() == [0] and w.tolist() == [6.0] and after.tolist() == [4]
    # A target that the empty ensemble already meets selects nothing.
    sel, _, _ = select_weak_classifiers(
        reject, np.ones(10), np.arange(10, dtype=np.int64), 100, 10, 10, np.ones(3)
    )
    assert sel.size == 0


def test_ensemble_scores_match_twin():
    rng = np.random.RandomState(3)
    pool = build_feature_pool(6)
    pick = rng.choice(pool.n_features, size=30, replace=False)
    rows = _rows(rng, 50, 6, missing=0.3)
    lo, hi, _ = naive.feature_ranges_naive(_rows(rng, 60, 6, missing=0.0), pool.kinds[pick], pool.tuples[pick], 2)
    weights = rng.uniform(1, 10, size=30)
    args = (rows, pool.kinds[pick], pool.tuples[pick], lo, hi, weights, 2)
    for g, w in zip(ensemble_scores(*args), naive.ensemble_scores_naive(*args)):
        np.testing.assert_allclose(g, w, rtol=1e-12)

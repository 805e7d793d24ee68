"""The tree-search kernel against the brute-force twin, and its bounds."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import naive
from sklearn_mocap._kernels.boosting import feature_ranges
from sklearn_mocap._kernels.search import SEARCH_BUDGET_EXCEEDED, search_batch, search_frame
from sklearn_mocap.features import build_feature_pool
from sklearn_mocap.solver import closing_schedule, fit_marker_order


def _random_anchors(rng, order, ptr, idx, kinds, tuples):
    """Per depth, a random closing distance or ratio that can window the candidates, or -1."""
    anchors = np.full(order.size, -1, dtype=np.int64)
    for depth in range(order.size):
        closing = idx[ptr[depth] : ptr[depth + 1]]
        usable = [f for f in closing if kinds[f] == 0 or (kinds[f] == 5 and (tuples[f] == order[depth]).sum() == 1)]
        if usable and rng.rand() < 0.8:
            anchors[depth] = rng.choice(usable)
    return anchors


def _random_solver(rng, n_markers, n_features, template, tolerance):
    """Features chosen at random with intervals around a template's values."""
    pool = build_feature_pool(n_markers)
    pick = np.sort(rng.choice(pool.n_features, size=min(n_features, pool.n_features), replace=False))
    kinds = np.ascontiguousarray(pool.kinds[pick])
    tuples = np.ascontiguousarray(pool.tuples[pick])
    jitter = template[None] + rng.normal(scale=tolerance, size=(30,) + template.shape)
    lo, hi, _ = feature_ranges(jitter, kinds, tuples, 2)
    weights = rng.uniform(1.0, 5.0, size=kinds.size)
    order = fit_marker_order(n_markers, tuples, weights)
    ptr, idx = closing_schedule(order, tuples)
    return kinds, tuples, lo, hi, weights, order, ptr, idx


@given(
    seed=st.integers(0, 10_000),
    n_markers=st.integers(2, 4),
    n_extra=st.integers(0, 3),
    min_score=st.sampled_from([1.0, 0.8, 0.5]),
    windows=st.booleans(),
)
def test_kernel_finds_exactly_the_brute_force_solutions(seed, n_markers, n_extra, min_score, windows):
    rng = np.random.RandomState(seed)
    template = rng.normal(scale=100.0, size=(n_markers, 3))
    kinds, tuples, lo, hi, w, order, ptr, idx = _random_solver(rng, n_markers, 12, template, 15.0)
    # Candidate windows (anchors) change the nodes visited, never the solutions.
    anchors = _random_anchors(rng, order, ptr, idx, kinds, tuples) if windows else None
    # A cloud: the template moved a bit, plus points near it, shuffled.
    cloud = np.vstack([template + rng.normal(scale=5.0, size=template.shape),
                       template[rng.randint(n_markers, size=n_extra)] + rng.normal(scale=20.0, size=(n_extra, 3))])
    cloud = cloud[rng.permutation(len(cloud))]
    candidates = np.ones(len(cloud), dtype=np.bool_)
    n_sol, sol, scores, nodes, status = search_frame(
        cloud, candidates, order, ptr, idx, kinds, tuples, lo, hi, w, 2, min_score, 1000, 10**7, anchors
    )
    want, want_scores = naive.search_frame_naive(cloud, candidates, kinds, tuples, lo, hi, w, 2, min_score)
    got = {tuple(row) for row in sol[:n_sol]}
    assert status == 0
    assert n_sol == len(want)
    assert got == want
    for row, score in zip(sol[:n_sol], scores[:n_sol]):
        assert score == pytest.approx(want_scores[tuple(row)])


def test_candidates_restrict_the_points_used():
    rng = np.random.RandomState(0)
    template = rng.normal(scale=100.0, size=(3, 3))
    kinds, tuples, lo, hi, w, order, ptr, idx = _random_solver(rng, 3, 10, template, 1.0)
    cloud = np.vstack([template, template + 0.01])  # two equally good copies
    both = np.ones(6, dtype=np.bool_)
    first = np.array([1, 1, 1, 0, 0, 0], dtype=np.bool_)
    n_both = search_frame(cloud, both, order, ptr, idx, kinds, tuples, lo, hi, w, 2, 1.0, 100, 10**6)[0]
    n_first, sol, *_ = search_frame(cloud, first, order, ptr, idx, kinds, tuples, lo, hi, w, 2, 1.0, 100, 10**6)
    assert n_both > n_first == 1
    assert sol[0].tolist() == [0, 1, 2]


def test_node_budget_bounds_a_pathological_cloud():
    rng = np.random.RandomState(1)
    n_markers = 6
    pool = build_feature_pool(n_markers)
    # Intervals that accept everything: the search space is the full 500^6.
    kinds, tuples = pool.kinds[:5].copy(), pool.tuples[:5].copy()
    lo, hi, w = np.full(5, -np.inf), np.full(5, np.inf), np.ones(5)
    order = np.arange(n_markers, dtype=np.int64)
    ptr, idx = closing_schedule(order, tuples)
    cloud = rng.uniform(-1000, 1000, size=(500, 3))
    n_sol, _, _, nodes, status = search_frame(
        cloud, np.ones(500, np.bool_), order, ptr, idx, kinds, tuples, lo, hi, w, 2, 1.0, 2, 50_000
    )
    assert status == SEARCH_BUDGET_EXCEEDED
    assert nodes == 50_001


def test_batch_equals_frame_by_frame_and_handles_empty_frames():
    rng = np.random.RandomState(2)
    template = rng.normal(scale=100.0, size=(3, 3))
    kinds, tuples, lo, hi, w, order, ptr, idx = _random_solver(rng, 3, 10, template, 3.0)
    frames = [template + rng.normal(scale=1.0, size=(3, 3)), np.empty((0, 3)), template[:2].copy(),
              np.vstack([template, rng.normal(scale=100, size=(4, 3))])]
    sizes = [len(f) for f in frames]
    offsets = np.r_[0, np.cumsum(sizes)].astype(np.int64)
    points = np.vstack(frames)
    mask = np.ones(len(points), np.bool_)
    n_sol, sol, scores, nodes, status = search_batch(
        points, offsets, mask, order, ptr, idx, kinds, tuples, lo, hi, w, 2, 1.0, 3, 10**6
    )
    for i, frame in enumerate(frames):
        one = search_frame(frame, np.ones(len(frame), np.bool_), order, ptr, idx, kinds, tuples, lo, hi, w, 2, 1.0, 3, 10**6)
        assert n_sol[i] == one[0]
        np.testing.assert_array_equal(sol[i], one[1])
        assert nodes[i] == one[3]
    assert n_sol[1] == 0 and n_sol[2] == 0 and nodes[1] == 0


@given(seed=st.integers(0, 10_000), n_markers=st.integers(3, 4), at_upper=st.booleans())
def test_candidate_windows_keep_labelings_on_the_interval_edges(seed, n_markers, at_upper):
    """Distance and ratio windows are supersets, even for values exactly on a bound.

    The intervals are built so that a reference labeling sits exactly on one
    bound of every feature: a window computed with the wrong formula, or
    rounded the wrong way, loses it (or other labelings near the edges).
    """
    rng = np.random.RandomState(seed)
    cloud = rng.uniform(0.0, 100.0, size=(25, 3))
    pool = build_feature_pool(n_markers, ["distance", "similarity_ratio"])
    pick = np.sort(rng.choice(pool.n_features, size=min(8, pool.n_features), replace=False))
    kinds, tuples = np.ascontiguousarray(pool.kinds[pick]), np.ascontiguousarray(pool.tuples[pick])
    reference = rng.choice(25, size=n_markers, replace=False)
    value = naive.evaluate_features_naive(cloud[reference][None], kinds, tuples, 2)[0]
    width = rng.uniform(0.05, 0.5, size=kinds.size) * np.where(kinds == naive.DISTANCE, 100.0, 1.0)
    lo, hi = (value - width, value) if at_upper else (value, value + width)
    w = np.ones(kinds.size)
    order = fit_marker_order(n_markers, tuples, w)
    ptr, idx = closing_schedule(order, tuples)
    anchors = np.full(n_markers, -1, dtype=np.int64)
    for depth in range(n_markers):
        closing = idx[ptr[depth] : ptr[depth + 1]]
        usable = [f for f in closing if kinds[f] == 0 or (tuples[f] == order[depth]).sum() == 1]
        if usable:
            anchors[depth] = rng.choice(usable)
    args = (order, ptr, idx, kinds, tuples, lo, hi, w, 2, 1.0, 10_000, 10**7)
    ones = np.ones(len(cloud), dtype=np.bool_)
    n_plain, plain, _, nodes_plain, _ = search_frame(cloud, ones, *args)
    n_win, win, _, nodes_win, _ = search_frame(cloud, ones, *args, anchors)
    assert n_win == n_plain
    assert {tuple(r) for r in win[:n_win]} == {tuple(r) for r in plain[:n_plain]}
    assert tuple(reference) in {tuple(r) for r in win[:n_win]}
    assert nodes_win <= nodes_plain  # a window only skips candidates


@given(seed=st.integers(0, 10_000), kind=st.integers(0, 6), scale=st.sampled_from([1e-3, 1.0, 1e3]))
def test_search_sees_the_verifiers_values_bit_for_bit(seed, kind, scale):
    """The search computes every kind from its distance table; the bits must be feature_value's.

    Every feature of the kind over 5 markers gets a zero-width interval at
    the value the verifier's kernel gives for a reference labeling: one
    differing bit in the search and the reference is rejected.
    """
    from sklearn_mocap._kernels.geometry import KIND_NAMES, evaluate_features

    rng = np.random.RandomState(seed)
    pool = build_feature_pool(5, [KIND_NAMES[kind]])
    kinds, tuples = np.ascontiguousarray(pool.kinds), np.ascontiguousarray(pool.tuples)
    order = rng.permutation(5).astype(np.int64)
    ptr, idx = closing_schedule(order, tuples)
    for _ in range(10):
        cloud = rng.normal(scale=scale, size=(7, 3))
        reference = rng.permutation(7)[:5]
        value = evaluate_features(np.ascontiguousarray(cloud[reference][None]), kinds, tuples, 2)[0]
        n_sol, sol, *_ = search_frame(
            cloud, np.ones(7, np.bool_), order, ptr, idx, kinds, tuples, value, value.copy(), np.ones(kinds.size),
            2, 1.0, 100, 10**6,
        )
        assert tuple(reference) in {tuple(r) for r in sol[:n_sol]}


@pytest.mark.parametrize("n_points", [1, 2, 48, 49, 64, 131])
def test_distance_rows_sort_as_a_stable_argsort(n_points):
    # The search windows read a point's neighbours from rows sorted in place
    # (insertion sort up to 48 points, heap sort on (distance, index) above):
    # the order must be NumPy's stable argsort, ties by index, at every size.
    from sklearn_mocap._kernels.search import _sort_row

    rng = np.random.default_rng(n_points)
    dist = np.round(rng.random(n_points * n_points), 1)  # many equal distances
    nbr = np.empty(n_points * n_points, dtype=np.int64)
    nbd = np.empty(n_points * n_points)
    for a in range(n_points):
        _sort_row(dist, n_points, a, nbr, nbd)
        row = dist[a * n_points : (a + 1) * n_points]
        expected = np.argsort(row, kind="stable")
        np.testing.assert_array_equal(nbr[a * n_points : (a + 1) * n_points], expected)
        np.testing.assert_array_equal(nbd[a * n_points : (a + 1) * n_points], row[expected])

"""The occlusion-tolerant search kernels (fixed order, forward checking) against their brute-force twin."""

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import naive
from sklearn_mocap._kernels.boosting import feature_moments, feature_ranges
from sklearn_mocap._kernels.completion import (
    SEARCH_FIXED_REJECTED,
    complete_batch,
    complete_batch_with_outliers,
    occlusion_tie_break_batch,
    tie_break_batch,
)
from sklearn_mocap._kernels.forward import complete_batch_forward
from sklearn_mocap._kernels.geometry import DISTANCE
from sklearn_mocap._kernels.search import SEARCH_BUDGET_EXCEEDED
from sklearn_mocap.features import build_feature_pool
from sklearn_mocap.solver._stages import per_marker_margins


def _random_features(rng, n_markers, n_features, template, tolerance):
    pool = build_feature_pool(n_markers)
    pick = np.sort(rng.choice(pool.n_features, size=min(n_features, pool.n_features), replace=False))
    kinds = np.ascontiguousarray(pool.kinds[pick])
    tuples = np.ascontiguousarray(pool.tuples[pick])
    jitter = template[None] + rng.normal(scale=tolerance, size=(30,) + template.shape)
    lo, hi, _ = feature_ranges(jitter, kinds, tuples, 2)
    return kinds, tuples, lo, hi


def _all_features_around(rng, template, scale, n_copies=30):
    """Every pool feature over the template's markers, its intervals from jittered copies; plain search and check orders."""
    n_markers = len(template)
    pool = build_feature_pool(n_markers)
    kinds, tuples = pool.kinds.copy(), pool.tuples.copy()
    jitter = template[None] + rng.normal(scale=scale, size=(n_copies,) + template.shape)
    lo, hi, _ = feature_ranges(jitter, kinds, tuples, 2)
    return kinds, tuples, lo, hi, np.arange(n_markers, dtype=np.int64), np.arange(kinds.size, dtype=np.int64)


#: Both kernels give the same answers; CompletionSolver(forward_fallback=True) runs the second where the first runs out.
KERNELS = pytest.mark.parametrize("kernel", [complete_batch, complete_batch_forward], ids=["fixed-order", "forward"])


def _csr(frames, candidates=None):
    """CSR points and offsets of ``frames``, and the candidate mask (every point unless given per frame)."""
    sizes = [len(f) for f in frames]
    offsets = np.r_[0, np.cumsum(sizes)].astype(np.int64)
    points = np.vstack(frames) if sum(sizes) else np.empty((0, 3))
    mask = np.ones(len(points), np.bool_) if candidates is None else np.concatenate(candidates)
    return points, offsets, mask


def _run(frames, fixed, kinds, tuples, lo, hi, order, check_order, min_markers, max_occluded, budget=10**7,
         candidates=None, kernel=complete_batch, max_solutions=4, outliers=()):
    """One kernel call over ``frames``; ``outliers``: ``(outer_lo, outer_hi, max_outliers)`` for ``complete_batch_with_outliers``."""
    points, offsets, mask = _csr(frames, candidates)
    return kernel(
        points, offsets, mask, np.asarray(fixed, dtype=np.int64), order, check_order, kinds, tuples, lo, hi, 2,
        min_markers, max_occluded, budget, max_solutions, *outliers,
    )


def _random_case(rng, n_markers, n_missing, n_extra, n_fixed, tolerance, noise):
    """Features around a random template and a cloud of it: markers gone, stray points near it, some fixed on their points.

    Returns ``cloud, fixed, kinds, tuples, lo, hi, order, check_order``; the
    cloud's markers move by ``noise`` mm, the intervals come from copies jittered by ``tolerance``.
    """
    template = rng.normal(scale=100.0, size=(n_markers, 3))
    kinds, tuples, lo, hi = _random_features(rng, n_markers, 14, template, tolerance)
    present = np.sort(rng.choice(n_markers, n_markers - min(n_missing, n_markers), replace=False))
    cloud = np.vstack([template[present] + rng.normal(scale=noise, size=(present.size, 3)),
                       template[rng.randint(n_markers, size=n_extra)] + rng.normal(scale=20.0, size=(n_extra, 3))])
    perm = rng.permutation(len(cloud))
    cloud = cloud[perm]
    where = np.argsort(perm)  # where[i]: row of original point i in the shuffled cloud
    fixed = np.full(n_markers, -1, dtype=np.int64)
    for j in rng.permutation(present.size)[: min(n_fixed, present.size)]:
        fixed[present[j]] = where[j]
    order = rng.permutation(n_markers).astype(np.int64)
    check_order = rng.permutation(kinds.size).astype(np.int64)
    return cloud, fixed, kinds, tuples, lo, hi, order, check_order


@KERNELS
@settings(max_examples=150)
@given(
    seed=st.integers(0, 10_000),
    n_markers=st.integers(2, 5),
    n_missing=st.integers(0, 2),
    n_extra=st.integers(0, 2),
    n_fixed=st.integers(0, 2),
    max_occluded=st.integers(0, 5),
    min_markers=st.integers(0, 3),
)
def test_kernel_agrees_with_brute_force(kernel, seed, n_markers, n_missing, n_extra, n_fixed, max_occluded,
                                        min_markers):
    cloud, fixed, kinds, tuples, lo, hi, order, check_order = _random_case(
        np.random.RandomState(seed), n_markers, n_missing, n_extra, n_fixed, tolerance=15.0, noise=5.0
    )
    labels, best, n_best, sols, nodes, status = _run(
        [cloud], fixed[None], kinds, tuples, lo, hi, order, check_order, min_markers, max_occluded, kernel=kernel
    )
    want, want_best, want_n = naive.complete_frame_naive(
        cloud, np.ones(len(cloud), bool), fixed, kinds, tuples, lo, hi, 2, min_markers, max_occluded
    )
    if status[0] == SEARCH_FIXED_REJECTED:
        # The fixed labels fail a check among themselves: the twin finds no labeling at all.
        assert want_n == 0
        np.testing.assert_array_equal(labels[0], fixed)
        return
    assert status[0] == 0
    assert n_best[0] == want_n
    assert best[0] == want_best
    np.testing.assert_array_equal(labels[0], want)
    # The stored solutions are best labelings that contain the fixed labels.
    for row in sols[0, : min(n_best[0], 4)]:
        assert (row >= 0).sum() == best[0]
        np.testing.assert_array_equal(row[fixed >= 0], fixed[fixed >= 0])


@settings(max_examples=150, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    n_markers=st.integers(2, 5),
    n_missing=st.integers(0, 2),
    n_extra=st.integers(0, 2),
    n_fixed=st.integers(0, 2),
    max_outliers=st.integers(0, 2),
    widen=st.floats(0.0, 1.0),
)
def test_outlier_kernel_agrees_with_brute_force(seed, n_markers, n_missing, n_extra, n_fixed, max_outliers, widen):
    """``complete_batch_with_outliers``: up to ``max_outliers`` checks may fail inside the outer intervals."""
    # Noisier than the intervals were made from, so that some checks fail, some of them by a little.
    cloud, fixed, kinds, tuples, lo, hi, order, check_order = _random_case(
        np.random.RandomState(seed), n_markers, n_missing, n_extra, n_fixed, tolerance=6.0, noise=8.0
    )
    width = np.where(np.isfinite(hi - lo), hi - lo, 0.0)
    outer_lo, outer_hi = lo - widen * width, hi + widen * width
    labels, best, n_best, _, _, status = _run(
        [cloud], fixed[None], kinds, tuples, lo, hi, order, check_order, 2, n_markers,
        kernel=complete_batch_with_outliers, outliers=(outer_lo, outer_hi, max_outliers),
    )
    want, want_best, want_n = naive.complete_frame_naive(
        cloud, np.ones(len(cloud), bool), fixed, kinds, tuples, lo, hi, 2, 2, n_markers, outer_lo, outer_hi,
        max_outliers,
    )
    if status[0] == SEARCH_FIXED_REJECTED:
        assert want_n == 0
        return
    assert status[0] == 0
    assert (n_best[0], best[0]) == (want_n, want_best)
    np.testing.assert_array_equal(labels[0], want)


def test_one_check_failed_by_a_little_is_allowed_once():
    rng = np.random.RandomState(8)
    template = rng.normal(scale=100.0, size=(5, 3))
    kinds, tuples, lo, hi, order, check = _all_features_around(rng, template, 1.0)
    cloud = template.copy()
    distances = np.flatnonzero(kinds == DISTANCE)
    value = lambda f: np.linalg.norm(cloud[tuples[f, 0]] - cloud[tuples[f, 1]])  # noqa: E731

    def search(lower, upper, max_outliers):
        return _run([cloud], -np.ones((1, 5)), kinds, tuples, lower, upper, order, check, 3, 5, budget=10**6,
                    kernel=complete_batch_with_outliers, outliers=(lower - 50, upper + 50, max_outliers))

    # One distance check now excludes the true value by 1 mm: the truth loses a marker unless one outlier is allowed.
    narrow_hi = hi.copy()
    narrow_hi[distances[0]] = value(distances[0]) - 1.0
    assert search(lo, narrow_hi, 0)[1][0] == 4
    labels, best, *_ = search(lo, narrow_hi, 1)
    assert best[0] == 5 and labels[0].tolist() == [0, 1, 2, 3, 4]
    # Two such checks (over other markers): one outlier is not enough, two are.
    other = next(f for f in distances[1:] if set(tuples[f, :2]).isdisjoint(tuples[distances[0], :2]))
    narrow_hi[other] = value(other) - 1.0
    assert search(lo, narrow_hi, 1)[1][0] < 5
    assert search(lo, narrow_hi, 2)[1][0] == 5
    # Beyond the outer interval it is no outlier.
    far_hi = hi.copy()
    far_hi[distances[0]] = value(distances[0]) - 100.0
    assert search(lo, far_hi, 1)[1][0] == 4


@KERNELS
def test_an_occluded_marker_is_declared_and_the_rest_labeled(kernel):
    rng = np.random.RandomState(3)
    template = rng.normal(scale=100.0, size=(5, 3))
    kinds, tuples, lo, hi, order, check = _all_features_around(rng, template, 1.0)
    cloud = template[[4, 0, 2, 1]]  # marker 3 occluded
    labels, best, n_best, *_ = _run([cloud], -np.ones((1, 5)), kinds, tuples, lo, hi, order, check, 3, 2, kernel=kernel)
    assert labels[0].tolist() == [1, 3, 2, -1, 0]
    assert best[0] == 4 and n_best[0] == 1
    # Two equally good points for marker 0: it stays unlabeled, the others keep theirs.
    twin = np.vstack([cloud, cloud[1] + 1e-3])
    labels, *_ = _run([twin], -np.ones((1, 5)), kinds, tuples, lo, hi, order, check, 3, 2, kernel=kernel)
    assert labels[0].tolist() == [-1, 3, 2, -1, 0]


@KERNELS
def test_empty_and_tiny_frames_and_the_node_budget(kernel):
    rng = np.random.RandomState(4)
    n = 6
    pool = build_feature_pool(n)
    kinds, tuples = pool.kinds[:8].copy(), pool.tuples[:8].copy()
    lo, hi = np.full(8, -np.inf), np.full(8, np.inf)
    order = np.arange(n, dtype=np.int64)
    check = np.arange(8, dtype=np.int64)
    frames = [np.empty((0, 3)), rng.normal(size=(1, 3)), rng.uniform(-1000, 1000, size=(200, 3))]
    labels, best, n_best, _, nodes, status = _run(
        frames, -np.ones((3, n)), kinds, tuples, lo, hi, order, check, 2, n, budget=20_000, kernel=kernel
    )
    assert labels[:2].tolist() == [[-1] * n, [-1] * n]
    assert n_best[0] == 0 and n_best[1] == 0 and status[0] == 0 and status[1] == 0
    assert status[2] == SEARCH_BUDGET_EXCEEDED and nodes[2] == 20_001
    assert (labels[2] == -1).all()


@KERNELS
def test_candidates_restrict_the_searched_points(kernel):
    rng = np.random.RandomState(5)
    template = rng.normal(scale=100.0, size=(3, 3))
    kinds, tuples, lo, hi, order, check = _all_features_around(rng, template, 1.0)
    cloud = np.vstack([template, template + 0.01])
    both, *_ = _run([cloud], -np.ones((1, 3)), kinds, tuples, lo, hi, order, check, 2, 3, kernel=kernel)
    first, *_ = _run([cloud], -np.ones((1, 3)), kinds, tuples, lo, hi, order, check, 2, 3,
                     candidates=[np.array([1, 1, 1, 0, 0, 0], bool)], kernel=kernel)
    assert both[0].tolist() == [-1, -1, -1]
    assert first[0].tolist() == [0, 1, 2]


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), n_extra=st.integers(0, 70), n_missing=st.integers(0, 4))
def test_the_kernels_agree_on_larger_clouds(seed, n_extra, n_missing):
    """Beyond the brute force's reach: 8 markers, up to 74 points (two words of domain bits)."""
    rng = np.random.RandomState(seed)
    n_markers = 8
    template = rng.normal(scale=100.0, size=(n_markers, 3))
    kinds, tuples, lo, hi = _random_features(rng, n_markers, 60, template, 10.0)
    present = np.sort(rng.choice(n_markers, n_markers - n_missing, replace=False))
    cloud = np.vstack([template[present] + rng.normal(scale=3.0, size=(present.size, 3)),
                       rng.uniform(-250, 250, size=(n_extra, 3))])[rng.permutation(present.size + n_extra)]
    fixed = -np.ones((1, n_markers), dtype=np.int64)
    order = rng.permutation(n_markers).astype(np.int64)
    check_order = rng.permutation(kinds.size).astype(np.int64)
    plain = _run([cloud], fixed, kinds, tuples, lo, hi, order, check_order, 3, n_markers, budget=300_000)
    forward = _run([cloud], fixed, kinds, tuples, lo, hi, order, check_order, 3, n_markers, budget=300_000,
                   kernel=complete_batch_forward)
    # Where the fixed order runs out of nodes, forward checking may still finish (seed 136: 10^7 nodes against 12,327).
    assume(plain[5][0] == 0)
    assert forward[5][0] == 0
    for a, b in zip(plain[:3], forward[:3]):  # labels, best, n_best
        np.testing.assert_array_equal(a, b)


def _tie_break(frames, result, kinds, tuples, lo, hi, margin):
    labels, best, n_best, solutions, nodes, status = result
    points, offsets, _ = _csr(frames)
    margins = per_marker_margins(margin, labels.shape[1])  # the kernel takes one per marker
    return tie_break_batch(points, offsets, labels, n_best, solutions, status == 0, kinds, tuples, lo, hi, 2, margins)


def test_tie_break_takes_the_point_that_fits_best():
    rng = np.random.RandomState(6)
    template = rng.normal(scale=100.0, size=(5, 3))
    kinds, tuples, lo, hi, order, check = _all_features_around(rng, template, 4.0, n_copies=200)
    # Marker 0 at its place, and a point of another marker set 3 mm away that every check also accepts.
    cloud = np.vstack([template, template[0] + [3.0, 0, 0]])
    result = _run([cloud], -np.ones((1, 5)), kinds, tuples, lo, hi, order, check, 3, 2, max_solutions=8)
    labels, best, n_best = result[:3]
    assert best[0] == 5 and n_best[0] == 2 and labels[0].tolist() == [-1, 1, 2, 3, 4]
    chosen, broken = _tie_break([cloud], result, kinds, tuples, lo, hi, 0.5)
    assert broken[0] and chosen[0].tolist() == [0, 1, 2, 3, 4]
    np.testing.assert_array_equal(labels, result[0])  # the agreed labels are not overwritten
    # No clear winner (the two points 0.01 mm apart): the agreed labels stay.
    close = np.vstack([template, template[0] + [1e-5, 0, 0]])
    result = _run([close], -np.ones((1, 5)), kinds, tuples, lo, hi, order, check, 3, 2, max_solutions=8)
    chosen, broken = _tie_break([close], result, kinds, tuples, lo, hi, 0.5)
    assert not broken[0] and chosen[0].tolist() == [-1, 1, 2, 3, 4]


def test_a_close_tie_leaves_only_its_own_marker_open():
    """Two ties in one frame: the clear one is decided, the close one stays open (not the whole frame)."""
    rng = np.random.RandomState(6)
    template = rng.normal(scale=100.0, size=(5, 3))
    kinds, tuples, lo, hi, order, check = _all_features_around(rng, template, 4.0, n_copies=200)
    # A point 3 mm from marker 0 (its tie clear) and one 0.01 mm from marker 1 (its tie close).
    cloud = np.vstack([template, template[0] + [3.0, 0, 0], template[1] + [1e-5, 0, 0]])
    result = _run([cloud], -np.ones((1, 5)), kinds, tuples, lo, hi, order, check, 3, 2, max_solutions=8)
    labels, best, n_best = result[:3]
    assert best[0] == 5 and n_best[0] == 4 and labels[0].tolist() == [-1, -1, 2, 3, 4]
    chosen, broken = _tie_break([cloud], result, kinds, tuples, lo, hi, 0.5)
    assert broken[0] and chosen[0].tolist() == [0, -1, 2, 3, 4]


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 10_000), n_decoys=st.integers(0, 3), n_missing=st.integers(0, 2),
       margin=st.sampled_from([0.0, 0.5, 3.0, "per marker"]), max_solutions=st.sampled_from([2, 6, 32]))
def test_tie_break_agrees_with_its_twin(seed, n_decoys, n_missing, margin, max_solutions):
    rng = np.random.RandomState(seed)
    n_markers = 5
    if margin == "per marker":  # each marker its own margin, as a target hit rate per marker gives
        margin = rng.choice([0.0, 0.5, 3.0, np.inf], size=n_markers)
    template = rng.normal(scale=100.0, size=(n_markers, 3))
    kinds, tuples, lo, hi = _random_features(rng, n_markers, 20, template, 6.0)
    present = np.sort(rng.choice(n_markers, n_markers - n_missing, replace=False))
    # Decoys a few millimetres from markers: equally large labelings, with and without the same markers.
    near = template[rng.randint(n_markers, size=n_decoys)] + rng.normal(scale=4.0, size=(n_decoys, 3))
    cloud = np.vstack([template[present] + rng.normal(scale=2.0, size=(present.size, 3)), near])
    cloud = cloud[rng.permutation(len(cloud))]
    order = rng.permutation(n_markers).astype(np.int64)
    check_order = np.arange(kinds.size, dtype=np.int64)
    result = _run([cloud], -np.ones((1, n_markers)), kinds, tuples, lo, hi, order, check_order, 3, n_markers,
                  max_solutions=max_solutions)
    labels, best, n_best, solutions, _, status = result
    chosen, broken = _tie_break([cloud], result, kinds, tuples, lo, hi, margin)
    if status[0] != 0 or n_best[0] > max_solutions:
        # Not every best labeling is known: the agreed labels stay.
        assert not broken[0]
        np.testing.assert_array_equal(chosen, labels)
        return
    want, want_broken = naive.tie_break_frame_naive(
        cloud, labels[0], solutions[0, : n_best[0]], kinds, tuples, lo, hi, 2, margin
    )
    assert broken[0] == want_broken
    np.testing.assert_array_equal(chosen[0], want)


def _occlusion_tie_break(frames, fixed, result, kinds, tuples, mean, std, margin, candidates=None):
    labels, best, n_best, solutions, nodes, status = result
    points, offsets, mask = _csr(frames, candidates)
    return occlusion_tie_break_batch(
        points, offsets, mask, np.asarray(fixed, dtype=np.int64), labels, n_best, solutions, status == 0, kinds,
        tuples, mean, std, 2, per_marker_margins(margin, labels.shape[1]),
    )


def test_occlusion_tie_break_takes_the_most_typical_labeling_where_no_point_is_left_over():
    rng = np.random.RandomState(8)
    # No two distances alike (an isosceles triangle would tie with its own reflection).
    template = np.array([[0.0, 0, 0], [300, 0, 0], [0, 500, 0], [100, 100, 400]])
    pool = build_feature_pool(4)
    distances = np.flatnonzero(pool.kinds == DISTANCE)
    kinds, tuples = pool.kinds[distances].copy(), pool.tuples[distances].copy()
    # Intervals that accept any three of the four markers on any three points (24 best labelings) ...
    lo, hi = np.zeros(kinds.size), np.full(kinds.size, 1000.0)
    # ... and training moments around the template: its own three markers are the most typical by far.
    mean, std = feature_moments(template[None] + rng.normal(scale=2.0, size=(50, 4, 3)), kinds, tuples, 2)
    order, check = np.arange(4, dtype=np.int64), np.arange(kinds.size, dtype=np.int64)
    cloud = template[[0, 1, 2]] + rng.normal(scale=1.0, size=(3, 3))
    none = -np.ones((1, 4))
    result = _run([cloud], none, kinds, tuples, lo, hi, order, check, 3, 4, max_solutions=32)
    assert result[1][0] == 3 and result[2][0] == 24 and (result[0] < 0).all()  # nothing agreed on
    chosen, broken = _occlusion_tie_break([cloud], none, result, kinds, tuples, mean, std, 0.2)
    assert broken[0] and chosen[0].tolist() == [0, 1, 2, -1]
    np.testing.assert_array_equal(result[0], -1)  # the agreed labels are not overwritten
    # A margin no runner-up clears: the agreed labels stay.
    chosen, broken = _occlusion_tie_break([cloud], none, result, kinds, tuples, mean, std, 1e9)
    assert not broken[0] and (chosen[0] < 0).all()
    # Marker 0 fixed on its point (not a candidate): the other two points are still all placed.
    fixed = np.array([[0, -1, -1, -1]])
    candidates = [np.array([False, True, True])]
    result = _run([cloud], fixed, kinds, tuples, lo, hi, order, check, 3, 4, max_solutions=32, candidates=candidates)
    chosen, broken = _occlusion_tie_break([cloud], fixed, result, kinds, tuples, mean, std, 0.2, candidates)
    assert broken[0] and chosen[0].tolist() == [0, 1, 2, -1]
    # A fourth point that no check accepts is left over by every best labeling: no decision.
    far = np.vstack([cloud, [1e5, 1e5, 1e5]])
    result = _run([far], none, kinds, tuples, lo, hi, order, check, 3, 4, max_solutions=32)
    assert result[1][0] == 3 and result[2][0] == 24
    chosen, broken = _occlusion_tie_break([far], none, result, kinds, tuples, mean, std, 0.2)
    assert not broken[0] and (chosen[0] < 0).all()


@settings(max_examples=80, deadline=None)
@given(seed=st.integers(0, 10_000), n_missing=st.integers(1, 2), n_fixed=st.integers(0, 1),
       margin=st.sampled_from([0.0, 0.2, 2.0, "per marker"]), max_solutions=st.sampled_from([2, 8, 64]))
def test_occlusion_tie_break_agrees_with_its_twin(seed, n_missing, n_fixed, margin, max_solutions):
    rng = np.random.RandomState(seed)
    n_markers = 5
    if margin == "per marker":
        margin = rng.choice([0.0, 0.2, 2.0, np.inf], size=n_markers)
    template = rng.normal(scale=100.0, size=(n_markers, 3))
    # Wide intervals, so that labelings of different markers tie.
    kinds, tuples, lo, hi = _random_features(rng, n_markers, 12, template, 40.0)
    mean, std = feature_moments(template[None] + rng.normal(scale=5.0, size=(40, n_markers, 3)), kinds, tuples, 2)
    present = np.sort(rng.choice(n_markers, n_markers - n_missing, replace=False))
    cloud = template[present] + rng.normal(scale=3.0, size=(present.size, 3))
    if rng.rand() < 0.3:  # sometimes a point that may be left over
        cloud = np.vstack([cloud, template[rng.randint(n_markers)] + rng.normal(scale=30.0, size=3)])
    fixed = -np.ones((1, n_markers), dtype=np.int64)
    candidates = np.ones(len(cloud), np.bool_)
    if n_fixed:
        fixed[0, present[0]] = 0
        candidates[0] = False
    order = rng.permutation(n_markers).astype(np.int64)
    check_order = np.arange(kinds.size, dtype=np.int64)
    result = _run([cloud], fixed, kinds, tuples, lo, hi, order, check_order, 2, n_markers,
                  max_solutions=max_solutions, candidates=[candidates])
    labels, best, n_best, solutions, _, status = result
    chosen, broken = _occlusion_tie_break([cloud], fixed, result, kinds, tuples, mean, std, margin, [candidates])
    if status[0] != 0 or n_best[0] > max_solutions:
        assert not broken[0]
        np.testing.assert_array_equal(chosen, labels)
        return
    want, want_broken = naive.occlusion_tie_break_frame_naive(
        cloud, candidates, fixed[0], labels[0], solutions[0, : n_best[0]], kinds, tuples, mean, std, 2, margin
    )
    assert broken[0] == want_broken
    np.testing.assert_array_equal(chosen[0], want)

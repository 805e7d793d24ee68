"""Tests of the feature pool (sklearn_mocap.features)."""

import pickle
from itertools import permutations
from math import comb

import numpy as np
import pandas as pd
import pytest
from hypothesis import given
from hypothesis import strategies as st

from sklearn_mocap._kernels import geometry as g
from sklearn_mocap.features import FeaturePool, build_feature_pool
from sklearn_mocap.markers import HELEN_HAYES


def expected_counts(n, volume_apex="first"):
    pairs = comb(n, 2)
    apex_pairs = n * comb(max(n - 1, 0), 2)
    volumes = comb(n, 4) * (1 if volume_apex == "first" else 4)
    return [pairs, pairs, pairs, apex_pairs, apex_pairs, comb(pairs, 2), volumes]


def random_clouds(n_markers, n_rows=12, seed=0):
    return np.random.default_rng(seed).normal(size=(n_rows, n_markers, 3))


def sign_canonical(values):
    """Columns multiplied by the sign of their first entry, rounded for comparison."""
    return np.round(values * np.sign(values[:1]), 9)


# --- enumeration ------------------------------------------------------------------


@pytest.mark.parametrize("n", [0, 1, 2, 3, 4, 5, 8, 15])
@pytest.mark.parametrize("volume_apex", ["first", "all"])
def test_per_kind_counts(n, volume_apex):
    pool = build_feature_pool(n, volume_apex=volume_apex)
    assert np.bincount(pool.kinds, minlength=g.N_KINDS).tolist() == expected_counts(n, volume_apex)
    assert pool.n_features == sum(expected_counts(n, volume_apex))
    assert pool.n_markers == n


def test_helen_hayes_pool_size():
    pool = build_feature_pool(HELEN_HAYES.n_markers)
    counts = expected_counts(15)
    assert counts == [105, 105, 105, 1365, 1365, 5460, 1365]  # the formula, spelled out once
    assert pool.n_features == sum(counts) == 9870


def test_order_is_by_kind_then_lexicographic_and_tuples_are_canonical():
    pool = build_feature_pool(7, volume_apex="all")
    keys = np.column_stack([pool.kinds, pool.tuples])
    assert np.all(np.diff(pool.kinds) >= 0)
    order = np.lexsort(keys.T[::-1])
    np.testing.assert_array_equal(order, np.arange(pool.n_features))
    assert np.unique(keys, axis=0).shape[0] == pool.n_features
    t = pool.tuples
    pair = pool.arity == 2
    assert np.all(t[pair, 0] < t[pair, 1])
    apex = (pool.kinds == g.ANGLE) | (pool.kinds == g.HORIZONTAL_CHIRALITY)
    assert np.all(t[apex, 1] < t[apex, 2])
    ratio = pool.kinds == g.SIMILARITY_RATIO
    assert np.all((t[ratio, 0] < t[ratio, 1]) & (t[ratio, 2] < t[ratio, 3]))
    assert np.all((t[ratio, 0] < t[ratio, 2]) | ((t[ratio, 0] == t[ratio, 2]) & (t[ratio, 1] < t[ratio, 3])))
    volume = pool.kinds == g.SIGNED_VOLUME
    assert np.all((t[volume, 1] < t[volume, 2]) & (t[volume, 2] < t[volume, 3]))
    first = build_feature_pool(7)
    vt = first.tuples[first.kinds == g.SIGNED_VOLUME]
    assert np.all(np.diff(vt, axis=1) > 0)  # apex = smallest marker


def test_build_is_deterministic_and_kinds_select():
    assert build_feature_pool(6) == build_feature_pool(6)
    both = build_feature_pool(6, kinds=["signed_volume", "distance"])
    assert both == build_feature_pool(6, kinds=[g.DISTANCE, g.SIGNED_VOLUME, "distance"])
    full = build_feature_pool(6)
    keep = np.isin(full.kinds, [g.DISTANCE, g.SIGNED_VOLUME])
    assert both == full.take(np.flatnonzero(keep))
    assert build_feature_pool(6, kinds="angle").n_features == expected_counts(6)[g.ANGLE]
    assert build_feature_pool(6, kinds=[]).n_features == 0


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"n_markers": -1}, "non-negative"),
        ({"n_markers": 2.0}, "non-negative"),
        ({"n_markers": True}, "non-negative"),
        ({"n_markers": 4, "kinds": ["chirality"]}, "Unknown feature kind"),
        ({"n_markers": 4, "kinds": [7]}, "0..6"),
        ({"n_markers": 4, "kinds": [1.5]}, "name or an int"),
        ({"n_markers": 4, "volume_apex": "last"}, "volume_apex"),
    ],
)
def test_build_rejects_bad_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        build_feature_pool(**kwargs)


# --- no duplicates, nothing missing ---------------------------------------------------


@pytest.mark.parametrize("volume_apex", ["first", "all"])
@pytest.mark.parametrize("axis", [1, 2])
def test_no_two_features_are_equal_up_to_sign(volume_apex, axis):
    pool = build_feature_pool(6, volume_apex=volume_apex)
    values = pool.evaluate(random_clouds(6), axis=axis)
    assert np.isfinite(values).all()
    canonical = sign_canonical(values)
    assert np.unique(canonical, axis=1).shape[1] == pool.n_features


def all_ordered_tuples(kind, n):
    """Every ordered tuple a kind accepts, including the pool's redundant orders."""
    if kind == g.SIMILARITY_RATIO:
        segments = list(permutations(range(n), 2))
        return [a + b for a in segments for b in segments if set(a) != set(b)]
    return list(permutations(range(n), int(g.KIND_ARITY[kind])))


@pytest.mark.parametrize("kind", range(g.N_KINDS))
def test_every_ordered_tuple_is_a_pool_feature_up_to_sign(kind):
    n = 5
    pool = build_feature_pool(n, kinds=[kind], volume_apex="all")
    x = random_clouds(n)
    ordered = np.array(all_ordered_tuples(kind, n), dtype=np.int64)
    tuples = np.full((len(ordered), 4), -1, dtype=np.int64)
    tuples[:, : ordered.shape[1]] = ordered
    everything = g.evaluate_features(x, np.full(len(ordered), kind, dtype=np.int64), tuples, 2)
    ours = set(map(tuple, sign_canonical(pool.evaluate(x, axis=2)).T))
    theirs = set(map(tuple, sign_canonical(everything).T))
    assert theirs == ours


def test_first_apex_volume_pool_has_one_feature_per_four_set():
    pool = build_feature_pool(6, kinds="signed_volume")
    sets = {frozenset(t) for t in pool.tuples.tolist()}
    assert len(sets) == pool.n_features == comb(6, 4)
    # Every apex of a 4-set gives the same sign: the mirror bit is not lost.
    full = build_feature_pool(6, kinds="signed_volume", volume_apex="all")
    v = full.evaluate(random_clouds(6, n_rows=30), axis=2)
    by_set = {}
    for f, t in enumerate(full.tuples.tolist()):
        # Sign of det[B-A, C-A, D-A] relative to the sorted order of the 4-set.
        perm = np.argsort(t)
        parity = np.linalg.det(np.eye(4)[perm])
        by_set.setdefault(frozenset(t), []).append(np.sign(v[:, f]) * parity)
    for signs in by_set.values():
        assert all(np.array_equal(signs[0], s) for s in signs)


# --- FeaturePool ---------------------------------------------------------------------


def test_pool_arrays_are_readonly_int64_and_evaluate_matches_kernel():
    pool = build_feature_pool(5)
    for arr in (pool.kinds, pool.tuples, pool.arity):
        assert arr.dtype == np.int64 and arr.flags.c_contiguous and not arr.flags.writeable
    x = random_clouds(5)
    want = g.evaluate_features(x, np.array(pool.kinds), np.array(pool.tuples), 1)
    np.testing.assert_array_equal(pool.evaluate(x, axis="y"), want)
    np.testing.assert_array_equal(pool.evaluate(x, axis=1), want)
    np.testing.assert_array_equal(pool.arity, g.KIND_ARITY[pool.kinds])


def test_evaluate_handles_empty_and_validates():
    pool = build_feature_pool(4)
    assert pool.evaluate(np.empty((0, 4, 3))).shape == (0, pool.n_features)
    assert build_feature_pool(1).evaluate(random_clouds(1)).shape == (12, 0)
    with pytest.raises(ValueError, match="uses marker index 3"):
        pool.evaluate(random_clouds(3))
    with pytest.raises(ValueError, match="shape"):
        pool.evaluate(np.zeros((4, 3)))
    bad = random_clouds(4)
    bad[0, 1, 0] = np.nan
    with pytest.raises(ValueError, match="some but not all"):
        pool.evaluate(bad)
    with pytest.raises(ValueError, match="vertical_axis"):
        pool.evaluate(random_clouds(4), axis="w")


def test_markers_needed_and_describe():
    pool = build_feature_pool(15)
    df = pool.describe(HELEN_HAYES)
    assert isinstance(df, pd.DataFrame) and list(df.columns) == ["kind", "markers", "arity"]
    assert len(df) == pool.n_features
    assert df["kind"].value_counts().to_dict() == dict(zip(g.KIND_NAMES, expected_counts(15)))
    ratio = int(np.flatnonzero(pool.kinds == g.SIMILARITY_RATIO)[0])  # (0, 1, 0, 2)
    assert pool.tuples[ratio].tolist() == [0, 1, 0, 2]
    assert df.loc[ratio, "markers"] == "LASI-RASI-LASI-SACR"
    assert pool.markers_needed(ratio).tolist() == [0, 1, 2]
    assert pool.markers_needed(0).tolist() == [0, 1]
    assert pool.markers_needed(-1).tolist() == [11, 12, 13, 14]
    assert df.loc[0, "markers"] == "LASI-RASI" and df.loc[0, "arity"] == 2
    assert pool.describe().loc[0, "markers"] == "0-1"
    with pytest.raises(ValueError, match="marker names"):
        pool.describe(["LASI", "RASI"])
    with pytest.raises(IndexError):
        pool.markers_needed(pool.n_features)


@given(seed=st.integers(0, 2**32 - 1), n_rows=st.integers(0, 3))
def test_evaluable_matches_markers_needed(seed, n_rows):
    pool = build_feature_pool(6, volume_apex="all")
    rng = np.random.default_rng(seed)
    mask = rng.random(6) < 0.6
    got = pool.evaluable(mask)
    want = np.array([mask[pool.markers_needed(f)].all() for f in range(pool.n_features)])
    np.testing.assert_array_equal(got, want)
    # One mask per frame: the same answer row by row, and the NaN pattern of values.
    masks = rng.random((n_rows, 6)) < 0.6
    rows = pool.evaluable(masks)
    assert rows.shape == (n_rows, pool.n_features)
    x = random_clouds(6, n_rows=n_rows, seed=seed % 1000)
    x[~masks] = np.nan
    np.testing.assert_array_equal(rows, ~np.isnan(pool.evaluate(x)))


def test_evaluable_rejects_bad_masks():
    pool = build_feature_pool(4)
    with pytest.raises(ValueError, match="boolean"):
        pool.evaluable([0, 1, 2])
    with pytest.raises(ValueError, match="at least 4"):
        pool.evaluable([True, True, True])
    assert pool.evaluable(np.ones(6, dtype=bool)).all()  # a longer (full-model) mask is fine


@given(markers=st.sets(st.integers(0, 7), max_size=8))
def test_subset_is_the_pool_of_the_submodel_in_full_numbering(markers):
    full = build_feature_pool(8, volume_apex="all")
    chosen = sorted(markers)
    sub, index = full.subset(list(markers)[::-1], return_index=True)
    assert sub.n_markers == 8
    assert set(np.unique(sub.tuples[sub.tuples >= 0]).tolist()) <= set(chosen)
    # Building on the submodel and renaming its markers gives the same features, same order.
    own = build_feature_pool(len(chosen), volume_apex="all")
    renamed = np.where(own.tuples >= 0, np.array(chosen + [0])[own.tuples], -1)
    np.testing.assert_array_equal(sub.kinds, own.kinds)
    np.testing.assert_array_equal(sub.tuples, renamed)
    # The index maps into the full pool, so precomputed values can be reused.
    assert np.all(np.diff(index) > 0)
    np.testing.assert_array_equal(full.tuples[index], sub.tuples)
    x = random_clouds(8, n_rows=3)
    np.testing.assert_array_equal(full.evaluate(x)[:, index], sub.evaluate(x))
    assert sub == full.subset(chosen)
    np.testing.assert_array_equal(index, np.flatnonzero(full.evaluable(np.isin(np.arange(8), chosen))))


def test_subset_edge_cases():
    pool = build_feature_pool(5)
    assert pool.subset(range(5)) == pool
    assert pool.subset([]).n_features == 0
    assert pool.subset([2]).n_features == 0
    assert pool.subset([0, 1, 9]) == pool.subset([0, 1])  # markers the pool never uses
    with pytest.raises(ValueError, match=">= 0"):
        pool.subset([-1, 2])
    with pytest.raises(ValueError, match="1-D"):
        pool.subset([[0, 1]])


@given(seed=st.integers(0, 2**32 - 1), size=st.integers(0, 6))
def test_completion_schedule(seed, size):
    pool = build_feature_pool(6)
    rng = np.random.default_rng(seed)
    order = rng.permutation(6)[:size]
    features, offsets = pool.completion_schedule(order)
    assert offsets.shape == (size + 1,) and offsets[0] == 0 and offsets[-1] == features.size
    seen = set()
    for depth in range(size):
        at_depth = features[offsets[depth] : offsets[depth + 1]]
        assigned = np.isin(np.arange(6), order[: depth + 1])
        before = np.isin(np.arange(6), order[:depth])
        want = np.flatnonzero(pool.evaluable(assigned) & ~pool.evaluable(before))
        np.testing.assert_array_equal(at_depth, want)
        assert all(order[depth] in pool.markers_needed(f) for f in at_depth)
        seen.update(at_depth.tolist())
    assert seen == set(np.flatnonzero(pool.evaluable(np.isin(np.arange(6), order))).tolist())
    with pytest.raises(ValueError, match="distinct"):
        pool.completion_schedule([0, 1, 0])


def test_take_eq_hash_pickle_repr():
    pool = build_feature_pool(6)
    taken = pool.take([3, 0, 200])
    assert taken.n_features == 3 and taken.n_markers == 6
    np.testing.assert_array_equal(taken.tuples, pool.tuples[[3, 0, 200]])
    again = pickle.loads(pickle.dumps(pool))
    assert again == pool and hash(again) == hash(pool)
    assert not again.tuples.flags.writeable
    assert pool != build_feature_pool(6, volume_apex="all")
    assert pool != FeaturePool(pool.kinds, pool.tuples, n_markers=7)
    assert repr(pool) == (
        "FeaturePool(n_features=285, n_markers=6; distance=15, height_difference=15, elevation=15, "
        "angle=60, horizontal_chirality=60, similarity_ratio=105, signed_volume=15)"
    )
    assert repr(FeaturePool([], np.empty((0, 4), int))) == "FeaturePool(n_features=0, n_markers=0; empty)"


@pytest.mark.parametrize(
    "kinds, tuples, kwargs, match",
    [
        ([7], [[0, 1, -1, -1]], {}, "kind code 7"),
        ([0], [[0, 1, 2, -1]], {}, "must hold -1"),
        ([3], [[0, 1, -1, -1]], {}, ">= 0"),
        ([3], [[0, 1, 0, -1]], {}, "repeats a marker"),
        ([6], [[0, 1, 2, 2]], {}, "repeats a marker"),
        ([0], [[1, 1, -1, -1]], {}, "repeats a marker"),
        ([5], [[0, 1, 1, 0]], {}, "repeats a marker"),
        ([5], [[0, 1, 2, 2]], {}, "repeats a marker"),
        ([0], [[0, 1, -1, -1]], {"arity": [3]}, "arity"),
        ([0], [[0, 4, -1, -1]], {"n_markers": 3}, "n_markers is 3"),
        ([0, 1], [[0, 1, -1, -1]], {}, "shape"),
        ([0.0], [[0, 1, -1, -1]], {}, "integer"),
    ],
)
def test_pool_validation(kinds, tuples, kwargs, match):
    with pytest.raises(ValueError, match=match):
        FeaturePool(np.array(kinds), np.array(tuples), **kwargs)


def test_pool_accepts_a_ratio_sharing_a_marker():
    pool = FeaturePool([5, 5], [[0, 1, 0, 2], [0, 1, 2, 1]], arity=[4, 4])
    assert pool.n_markers == 3
    assert pool.arity.tolist() == [4, 4]

"""Tests of the geometric feature kernels (sklearn_mocap._kernels.geometry)."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from numba import njit

import naive
from sklearn_mocap._kernels import geometry as g
from sklearn_mocap.features import build_feature_pool

SEEDS = st.integers(0, 2**32 - 1)
AXES = st.sampled_from([0, 1, 2])

# Every kind, every apex and every segment-sharing pattern of a 6-marker model.
POOL6 = build_feature_pool(6, volume_apex="all")
KINDS6 = np.array(POOL6.kinds)
TUPLES6 = np.array(POOL6.tuples)
SCALE_FREE = np.isin(
    KINDS6, [g.ELEVATION, g.ANGLE, g.HORIZONTAL_CHIRALITY, g.SIMILARITY_RATIO, g.SIGNED_VOLUME]
)
CHIRAL = np.isin(KINDS6, [g.HORIZONTAL_CHIRALITY, g.SIGNED_VOLUME])


def random_features(rng, n_markers, n_features):
    """Random kinds and tuples in any order (not just the pool's canonical one)."""
    kinds = rng.integers(0, g.N_KINDS, n_features)
    tuples = np.full((n_features, 4), -1, dtype=np.int64)
    for f, kind in enumerate(kinds):
        arity = g.KIND_ARITY[kind]
        if kind == g.SIMILARITY_RATIO:
            ab = rng.choice(n_markers, 2, replace=False)
            cd = ab
            while set(cd) == set(ab):
                # Half of the time the second segment shares a marker with the first.
                cd = rng.choice(n_markers, 2, replace=False)
                if rng.random() < 0.5:
                    cd[rng.integers(2)] = ab[rng.integers(2)]
                    if cd[0] == cd[1]:
                        cd = ab
            tuples[f] = np.concatenate([ab, cd])
        else:
            tuples[f, :arity] = rng.choice(n_markers, arity, replace=False)
    return kinds.astype(np.int64), tuples


def rotation_about(axis, theta):
    """Right-handed rotation by ``theta`` about the +``axis`` direction."""
    h1, h2 = (axis + 1) % 3, (axis + 2) % 3
    r = np.zeros((3, 3))
    r[axis, axis] = 1.0
    r[h1, h1] = r[h2, h2] = np.cos(theta)
    r[h2, h1] = np.sin(theta)
    r[h1, h2] = -np.sin(theta)
    return r


def evaluate6(points, axis):
    return g.evaluate_features(np.ascontiguousarray(points), KINDS6, TUPLES6, axis)


def clouds(seed, n_rows=4, n_markers=6):
    return np.random.default_rng(seed).normal(size=(n_rows, n_markers, 3))


# --- constants and conventions ------------------------------------------------


def test_kind_constants_follow_the_contract():
    codes = [g.DISTANCE, g.HEIGHT_DIFFERENCE, g.ELEVATION, g.ANGLE, g.HORIZONTAL_CHIRALITY,
             g.SIMILARITY_RATIO, g.SIGNED_VOLUME]
    assert codes == list(range(7)) == list(range(g.N_KINDS))
    assert g.KIND_NAMES == ("distance", "height_difference", "elevation", "angle",
                            "horizontal_chirality", "similarity_ratio", "signed_volume")
    assert g.KIND_ARITY.dtype == np.int64
    assert g.KIND_ARITY.tolist() == [2, 2, 2, 3, 3, 4, 4] == list(naive.GEOMETRY_ARITY)


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_horizontal_axes_are_right_handed_about_up(axis):
    h1, h2 = g.horizontal_axes(axis)
    e = np.eye(3)
    assert {h1, h2, axis} == {0, 1, 2}
    np.testing.assert_array_equal(np.cross(e[h1], e[h2]), e[axis])


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_known_values(axis):
    h1, h2 = g.horizontal_axes(axis)
    e = np.eye(3)
    # A at the origin, B one unit along h1 and up 2, C one along h2, D up.
    pts = np.array([np.zeros(3), e[h1] + 2 * e[axis], e[h2], e[axis]])
    fv = lambda kind, *idx: g.feature_value(kind, pts, *(list(idx) + [-1] * (4 - len(idx))), axis)
    assert fv(g.DISTANCE, 0, 1) == pytest.approx(np.sqrt(5))
    assert fv(g.HEIGHT_DIFFERENCE, 1, 0) == 2.0
    assert fv(g.HEIGHT_DIFFERENCE, 0, 1) == -2.0
    assert fv(g.ELEVATION, 1, 0) == pytest.approx(2 / np.sqrt(5))
    assert fv(g.ANGLE, 0, 2, 3) == pytest.approx(np.pi / 2)
    assert fv(g.ANGLE, 0, 1, 3) == pytest.approx(np.arccos(2 / np.sqrt(5)))
    # B projects on h1, C on h2: counter-clockwise seen from above, sin 90deg * n_up.
    assert fv(g.HORIZONTAL_CHIRALITY, 0, 1, 2) == pytest.approx(1 / np.sqrt(5))
    assert fv(g.HORIZONTAL_CHIRALITY, 0, 2, 1) == pytest.approx(-1 / np.sqrt(5))
    assert fv(g.HORIZONTAL_CHIRALITY, 0, 2, 3) == 0.0  # D is straight above A
    assert fv(g.SIMILARITY_RATIO, 0, 2, 0, 3) == 0.0
    assert fv(g.SIMILARITY_RATIO, 0, 1, 0, 2) == pytest.approx(2 * (np.sqrt(5) - 1) / (np.sqrt(5) + 1))
    # det[e_h1 + 2 e_v, e_h2, e_v] = +1 for a right-handed (h1, h2, v).
    assert fv(g.SIGNED_VOLUME, 0, 1, 2, 3) == pytest.approx(1 / np.sqrt(5))
    assert fv(g.SIGNED_VOLUME, 0, 2, 1, 3) == pytest.approx(-1 / np.sqrt(5))


def test_collinear_angles_are_clipped_not_nan():
    pts = np.array([[0.1, 0.2, 0.3], [0.1 + 0.7, 0.2 + 0.3, 0.3 + 0.1], [0.1 + 2.1, 0.2 + 0.9, 0.3 + 0.3],
                    [0.1 - 1.4, 0.2 - 0.6, 0.3 - 0.2]])
    assert g.feature_value(g.ANGLE, pts, 0, 1, 2, -1, 2) == pytest.approx(0.0, abs=1e-7)
    assert g.feature_value(g.ANGLE, pts, 0, 1, 3, -1, 2) == pytest.approx(np.pi, abs=1e-7)
    ang = g.evaluate_features(pts[None], np.array([g.ANGLE] * 2), np.array([[0, 1, 2, -1], [0, 1, 3, -1]]), 2)
    assert np.isfinite(ang).all()


def test_degenerate_denominators_give_nan():
    pts = np.array([[1.0, 2, 3], [1.0, 2, 3], [0.0, 0, 1], [4.0, 0, 1]])  # 0 and 1 coincide
    fv = lambda kind, *idx: g.feature_value(kind, pts, *(list(idx) + [-1] * (4 - len(idx))), 2)
    assert fv(g.DISTANCE, 0, 1) == 0.0
    assert fv(g.HEIGHT_DIFFERENCE, 0, 1) == 0.0
    assert np.isnan(fv(g.ELEVATION, 0, 1))
    assert np.isnan(fv(g.ANGLE, 0, 1, 2))
    assert np.isnan(fv(g.HORIZONTAL_CHIRALITY, 0, 2, 1))
    assert np.isnan(fv(g.SIGNED_VOLUME, 0, 2, 3, 1))
    assert fv(g.SIGNED_VOLUME, 2, 0, 3, 1) == 0.0  # flat but with non-zero edges: defined
    assert fv(g.SIMILARITY_RATIO, 0, 1, 2, 3) == -2.0  # one empty segment is still a ratio
    assert np.isnan(fv(g.SIMILARITY_RATIO, 0, 1, 1, 0))


def test_unknown_kind_is_nan():
    pts = np.eye(4, 3)
    assert np.isnan(g.feature_value(7, pts, 0, 1, 2, 3, 2))
    assert np.isnan(g.feature_value(-1, pts, 0, 1, 2, 3, 2))


# --- batch kernel against its NumPy twin ----------------------------------------


@pytest.mark.parametrize("axis", [0, 1, 2])
@pytest.mark.parametrize("seed", [0, 1])
def test_evaluate_features_matches_naive_twin(axis, seed):
    rng = np.random.default_rng(seed)
    n_markers = 7
    markers = rng.normal(size=(40, n_markers, 3)) * rng.uniform(0.01, 100)
    markers[rng.random((40, n_markers)) < 0.1] = np.nan  # absent markers
    markers[0, 1] = markers[0, 0]  # coincident markers: degenerate values
    markers[1, 2:5] = markers[1, 2] + np.outer([0, 1, 2], [0.3, -0.2, 0.5])  # collinear
    kinds, tuples = random_features(rng, n_markers, 400)
    kinds = np.concatenate([kinds, KINDS6])
    tuples = np.concatenate([tuples, TUPLES6])
    assert set(kinds.tolist()) == set(range(g.N_KINDS))
    got = g.evaluate_features(markers, kinds, tuples, axis)
    want = naive.evaluate_features_naive(markers, kinds, tuples, axis)
    assert got.shape == (40, kinds.size) and got.dtype == np.float64
    np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-10)
    np.testing.assert_array_equal(np.isnan(got), np.isnan(want))
    assert np.isfinite(got).mean() > 0.5


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_feature_value_matches_naive_twin_per_kind(axis):
    rng = np.random.default_rng(axis)
    pts = rng.normal(size=(5, 3))
    for kind in range(g.N_KINDS):
        idx = [0, 1, 2, 3] if kind != g.SIMILARITY_RATIO else [0, 1, 0, 4]
        idx = idx[: g.KIND_ARITY[kind]] + [-1] * (4 - g.KIND_ARITY[kind])
        want = naive.feature_value_naive(kind, *[pts[i] if i >= 0 else None for i in idx], axis=axis)
        assert g.feature_value(kind, pts, *idx, axis) == pytest.approx(float(want), rel=1e-12, abs=1e-14)


def test_empty_inputs():
    kinds, tuples = KINDS6, TUPLES6
    empty_rows = g.evaluate_features(np.empty((0, 6, 3)), kinds, tuples, 2)
    assert empty_rows.shape == (0, kinds.size)
    no_features = g.evaluate_features(clouds(0), np.empty(0, np.int64), np.empty((0, 4), np.int64), 2)
    assert no_features.shape == (4, 0)
    both = g.evaluate_features(np.empty((0, 6, 3)), np.empty(0, np.int64), np.empty((0, 4), np.int64), 1)
    assert both.shape == (0, 0)


def test_values_are_bounded():
    x = clouds(3, n_rows=200)
    x[:, :, 2] *= 0.01  # flat clouds push chirality and elevation towards their bounds
    for axis in range(3):
        v = evaluate6(x, axis)
        assert np.isfinite(v).all()
        for kind, (lo, hi) in {g.ELEVATION: (-1, 1), g.ANGLE: (0, np.pi), g.HORIZONTAL_CHIRALITY: (-1, 1),
                               g.SIMILARITY_RATIO: (-2, 2), g.SIGNED_VOLUME: (-1, 1)}.items():
            col = v[:, KINDS6 == kind]
            assert col.min() >= lo and col.max() <= hi, g.KIND_NAMES[kind]


# --- the solver path: feature_value on a cloud gives the training bits ------------


@njit
def _values_on_cloud(cloud, kinds, point_tuples, axis):
    # What a tree search does: the cloud plus the indices of the assigned points.
    out = np.empty(kinds.shape[0])
    for f in range(kinds.shape[0]):
        t = point_tuples[f]
        out[f] = g.feature_value(kinds[f], cloud, t[0], t[1], t[2], t[3], axis)
    return out


@given(seed=SEEDS, axis=AXES, n_ghosts=st.integers(0, 5))
def test_point_order_invariance_and_bitwise_agreement(seed, axis, n_ghosts):
    rng = np.random.default_rng(seed)
    markers = rng.normal(size=(6, 3))
    cloud = np.vstack([markers, rng.normal(size=(n_ghosts, 3))])
    order = rng.permutation(len(cloud))
    shuffled = np.ascontiguousarray(cloud[order])
    where = np.argsort(order)  # where[j]: row of original point j in the shuffled cloud
    point_tuples = np.where(TUPLES6 >= 0, where[np.maximum(TUPLES6, 0)], -1)
    batch = evaluate6(markers[None], axis)[0]
    np.testing.assert_array_equal(_values_on_cloud(shuffled, KINDS6, point_tuples, axis), batch)
    f = int(rng.integers(KINDS6.size))
    assert g.feature_value(KINDS6[f], shuffled, *point_tuples[f], axis) == batch[f]


@given(seed=SEEDS, scale=st.floats(1e-3, 1e3))
def test_length_table_reproduces_distances_and_ratios_bitwise(seed, scale):
    # A search may keep a per-frame table of lengths, in either point order.
    pts = clouds(seed, n_rows=1)[0] * scale
    table = np.array([[g.segment_length(pts, j, i) for j in range(6)] for i in range(6)])
    np.testing.assert_array_equal(table, table.T)
    values = evaluate6(pts[None], 2)[0]
    for f in np.flatnonzero(np.isin(KINDS6, [g.DISTANCE, g.SIMILARITY_RATIO])):
        a, b, c, d = TUPLES6[f]
        want = table[a, b] if KINDS6[f] == g.DISTANCE else g.ratio_of_lengths(table[a, b], table[c, d])
        assert values[f] == want


# --- invariances ----------------------------------------------------------------


@given(seed=SEEDS, axis=AXES, t=st.tuples(*[st.floats(-1e3, 1e3)] * 3))
def test_translation_invariance(seed, axis, t):
    x = clouds(seed)
    np.testing.assert_allclose(evaluate6(x + np.array(t), axis), evaluate6(x, axis), rtol=1e-7, atol=1e-8)


@given(seed=SEEDS, axis=AXES, theta=st.floats(-1e3, 1e3))
def test_rotation_about_vertical_invariance(seed, axis, theta):
    x = clouds(seed)
    rotated = x @ rotation_about(axis, theta).T
    np.testing.assert_allclose(evaluate6(rotated, axis), evaluate6(x, axis), rtol=1e-9, atol=1e-9)


@given(seed=SEEDS, axis=AXES, which=st.sampled_from([1, 2]), theta=st.floats(-np.pi, np.pi))
def test_reflection_flips_only_chirality(seed, axis, which, theta):
    x = clouds(seed)
    mirror = np.eye(3)
    mirror[(axis + which) % 3] *= -1  # negate one horizontal axis
    reflected = x @ (rotation_about(axis, theta) @ mirror).T
    v, w = evaluate6(x, axis), evaluate6(reflected, axis)
    np.testing.assert_allclose(w[:, ~CHIRAL], v[:, ~CHIRAL], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(w[:, CHIRAL], -v[:, CHIRAL], rtol=1e-9, atol=1e-9)
    assert np.any(np.abs(v[:, CHIRAL]) > 1e-3)  # the flip is not vacuous


@given(seed=SEEDS, axis=AXES, s=st.floats(1e-3, 1e3))
def test_uniform_scaling(seed, axis, s):
    x = clouds(seed)
    v, w = evaluate6(x, axis), evaluate6(x * s, axis)
    np.testing.assert_allclose(w[:, SCALE_FREE], v[:, SCALE_FREE], rtol=1e-9, atol=1e-9)
    linear = np.isin(KINDS6, [g.DISTANCE, g.HEIGHT_DIFFERENCE])
    np.testing.assert_allclose(w[:, linear], s * v[:, linear], rtol=1e-12, atol=1e-12 * s)


@given(seed=SEEDS, axis=AXES)
def test_missing_markers_propagate_nan(seed, axis):
    rng = np.random.default_rng(seed)
    x = clouds(seed, n_rows=8)
    missing = rng.random((8, 6)) < 0.3
    x[missing] = np.nan
    v = evaluate6(x, axis)
    uses_missing = np.array([[missing[r, t[t >= 0]].any() for t in TUPLES6] for r in range(8)])
    np.testing.assert_array_equal(np.isnan(v), uses_missing)

"""Tests of the evaluation simulation: occlusions, ghosts, rigid motion, wrong labelings."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from sklearn_mocap.frames import frames_to_markers
from sklearn_mocap.markers import HELEN_HAYES, MarkerModel
from sklearn_mocap.simulation import (
    add_ghosts,
    mirror_swap,
    missing_rates,
    occlude,
    permute_labels,
    random_rigid_motion,
    simulate_frames,
)

seeds = st.integers(0, 2**32 - 1)


def _marker_arrays(seed, n_frames, n_markers, missing=0.2):
    """Distinct random points in mm, some markers missing."""
    rng = np.random.RandomState(seed)
    X = rng.uniform(-1000, 1000, (n_frames, n_markers, 3))
    X[rng.random_sample((n_frames, n_markers)) < missing] = np.nan
    return X


def _present(X):
    return ~np.isnan(X[:, :, 0])


# --- occlusion ---------------------------------------------------------------


@given(seed=seeds, n_frames=st.integers(1, 8), n_markers=st.integers(1, 16), k=st.integers(0, 18))
def test_occlude_removes_exactly_k_present_markers(seed, n_frames, n_markers, k):
    X = _marker_arrays(seed, n_frames, n_markers)
    original = X.copy()
    Y, removed = occlude(X, k, random_state=seed, return_mask=True)
    before, after = _present(X), _present(Y)
    np.testing.assert_array_equal(removed.sum(axis=1), np.minimum(k, before.sum(axis=1)))
    assert not np.any(removed & ~before), "only present markers are removed"
    np.testing.assert_array_equal(after, before & ~removed)
    np.testing.assert_array_equal(Y[after], X[after])
    np.testing.assert_array_equal(X, original)  # the input is not modified


def test_occlude_is_deterministic_and_per_frame_counts_work():
    X = _marker_arrays(0, 50, 15, missing=0.0)
    a = occlude(X, 4, random_state=3)
    b = occlude(X, 4, random_state=3)
    c = occlude(X, 4, random_state=4)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(np.isnan(a), np.isnan(c))
    counts = np.arange(50) % 6
    Y = occlude(X, counts, random_state=0)
    np.testing.assert_array_equal(np.isnan(Y[:, :, 0]).sum(axis=1), counts)


def test_occlude_uniform_and_weighted_frequencies():
    X = np.zeros((4000, 5, 3))
    uniform = np.isnan(occlude(X, 1, random_state=0)[:, :, 0]).mean(axis=0)
    np.testing.assert_allclose(uniform, 0.2, atol=0.03)
    weights = np.array([8.0, 1.0, 1.0, 0.0, 0.0])
    removed = np.isnan(occlude(X, 1, weights=weights, random_state=0)[:, :, 0]).mean(axis=0)
    np.testing.assert_allclose(removed, [0.8, 0.1, 0.1, 0.0, 0.0], atol=0.03)
    # Zero-weight markers go only once no other present marker is left.
    removed = np.isnan(occlude(X, 4, weights=weights, random_state=0)[:, :, 0])
    assert removed[:, :3].all() and removed[:, 3:].sum(axis=1).tolist() == [1] * 4000


def test_missing_rates_as_weights():
    X = np.zeros((10, 3, 3))
    X[:5, 2] = np.nan
    X[0, 1] = np.nan
    np.testing.assert_allclose(missing_rates(X), [0.0, 0.1, 0.5])
    Y = occlude(np.zeros((100, 3, 3)), 1, weights=missing_rates(X), random_state=0)
    assert np.isnan(Y[:, 0, 0]).sum() == 0


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"n_occlusions": -1}, "n_occlusions"),
        ({"n_occlusions": [1, 2]}, "one integer per frame"),
        ({"n_occlusions": 1, "weights": [1.0, 1.0]}, "one value per marker"),
        ({"n_occlusions": 1, "weights": [1.0, -1.0, 1.0]}, "non-negative"),
    ],
)
def test_occlude_invalid(kwargs, match):
    with pytest.raises(ValueError, match=match):
        occlude(np.zeros((3, 3, 3)), **kwargs)


# --- ghosts ------------------------------------------------------------------


def _frames(seed, n_frames, max_points):
    rng = np.random.RandomState(seed)
    frames, labels = [], []
    for _ in range(n_frames):
        n = rng.randint(1, max_points + 1)
        frames.append(rng.uniform(-500, 500, (n, 3)))
        lab = rng.permutation(20)[:n]
        lab[rng.random_sample(n) < 0.2] = -1
        labels.append(lab)
    return frames, labels


def _rows_as_set(points, labels):
    return sorted(tuple(p) + (int(l),) for p, l in zip(points.tolist(), labels.tolist()))


@given(
    seed=seeds,
    n_frames=st.integers(1, 6),
    max_points=st.integers(1, 12),
    n_ghosts=st.integers(0, 6),
    mode=st.sampled_from(["near", "volume"]),
)
def test_add_ghosts_keeps_every_point_once(seed, n_frames, max_points, n_ghosts, mode):
    frames, labels = _frames(seed, n_frames, max_points)
    new_frames, new_labels = add_ghosts(
        frames, labels, n_ghosts, mode=mode, n_markers=20, random_state=seed
    )
    assert len(new_frames) == len(new_labels) == n_frames
    for pts, lab, new_pts, new_lab in zip(frames, labels, new_frames, new_labels):
        assert new_pts.shape == (len(pts) + n_ghosts, 3)
        assert (new_lab == -1).sum() == (lab == -1).sum() + n_ghosts
        # Remove the original points one by one: each is there exactly once,
        # and what is left are the ghosts.
        remaining = list(range(len(new_pts)))
        for p, l in zip(pts, lab):
            match = [i for i in remaining if new_lab[i] == l and np.array_equal(new_pts[i], p)]
            assert match, "an original point was lost"
            remaining.remove(match[0])
        assert len(remaining) == n_ghosts
        assert np.all(new_lab[remaining] == -1)
        ghosts = new_pts[remaining]
        if mode == "near" and n_ghosts:
            d = np.linalg.norm(ghosts[:, None, :] - pts[None, :, :], axis=2).min(axis=1)
            assert np.all(d <= 60 + 1e-9)
        if mode == "volume" and n_ghosts:
            assert np.all(ghosts >= pts.min(axis=0) - 200 - 1e-9)
            assert np.all(ghosts <= pts.max(axis=0) + 200 + 1e-9)


def test_ghosts_are_shuffled_in_and_near_distances():
    frames = [np.zeros((1, 3)) for _ in range(300)]
    labels = [np.array([0]) for _ in range(300)]
    new_frames, new_labels = add_ghosts(frames, labels, 2, scale=(20.0, 30.0), random_state=0)
    position = np.array([int(np.flatnonzero(lab == 0)[0]) for lab in new_labels])
    assert set(position) == {0, 1, 2}
    ghosts = np.concatenate([f[lab == -1] for f, lab in zip(new_frames, new_labels)])
    d = np.linalg.norm(ghosts, axis=1)
    assert d.min() >= 20 and d.max() <= 30
    # Directions cover the sphere.
    assert np.all(np.abs(ghosts.mean(axis=0)) < 5)


def test_ghost_counts_per_frame_and_errors():
    frames, labels = [np.ones((2, 3)), np.zeros((3, 3))], [[0, 1], [2, -1, 0]]
    new_frames, new_labels = add_ghosts(frames, labels, [0, 3], mode="volume", scale=10.0, random_state=1)
    assert [len(f) for f in new_frames] == [2, 6]
    assert np.all(np.abs(new_frames[1]) <= 10)
    with pytest.raises(ValueError, match="Frame 1 has no point"):
        add_ghosts([np.ones((1, 3)), np.empty((0, 3))], [[0], []], 1)
    new_frames, _ = add_ghosts([np.ones((1, 3)), np.empty((0, 3))], [[0], []], [1, 0])
    assert [len(f) for f in new_frames] == [2, 0]
    with pytest.raises(ValueError, match="mode"):
        add_ghosts(frames, labels, 1, mode="far")
    with pytest.raises(ValueError, match="near"):
        add_ghosts(frames, labels, 1, scale=(30.0, 10.0))
    with pytest.raises(ValueError, match="more than one point"):
        add_ghosts(frames, [[0, 0], [1, 2, 3]], 1)


# --- rigid motion ------------------------------------------------------------


def _pairwise(X):
    return np.linalg.norm(X[:, :, None, :] - X[:, None, :, :], axis=-1)


def _signed_volumes(X):
    a, b, c, d = X[:, 0], X[:, 1], X[:, 2], X[:, 3]
    return np.linalg.det(np.stack([b - a, c - a, d - a], axis=1))


@given(seed=seeds, n_frames=st.integers(1, 6), vertical=st.sampled_from([0, 1, 2, "y"]))
def test_rigid_motion_keeps_distances_heights_and_handedness(seed, n_frames, vertical):
    X = _marker_arrays(seed, n_frames, 6, missing=0.0)
    Y, R, t = random_rigid_motion(X, vertical_axis=vertical, random_state=seed, return_transforms=True)
    axis = {"y": 1}.get(vertical, vertical)
    np.testing.assert_allclose(_pairwise(Y), _pairwise(X), atol=1e-6)
    np.testing.assert_allclose(Y[:, :, axis], X[:, :, axis], atol=1e-9)
    # A rotation, not a reflection: left and right stay where they were.
    np.testing.assert_allclose(_signed_volumes(Y), _signed_volumes(X), rtol=1e-6, atol=1e-3)
    np.testing.assert_allclose(Y, np.einsum("fij,fmj->fmi", R, X) + t[:, None, :], atol=1e-9)
    np.testing.assert_allclose(np.linalg.det(R), 1.0)


def test_rigid_motion_moves_frames_and_keeps_nan():
    X = _marker_arrays(5, 200, 6, missing=0.3)
    Y = random_rigid_motion(X, max_translation=500.0, random_state=0)
    np.testing.assert_array_equal(np.isnan(Y), np.isnan(X))
    present = _present(X)
    moved = np.abs(Y - X)[present].max(axis=1)
    assert np.median(moved) > 100
    # Translations stay in range: centroids move by at most 500 * sqrt(2).
    with np.errstate(invalid="ignore"):
        shift = np.nanmean(Y, axis=1) - np.nanmean(X, axis=1)
    assert np.nanmax(np.linalg.norm(shift, axis=1)) <= 500 * np.sqrt(2) + 1e-6
    again = random_rigid_motion(X, max_translation=500.0, random_state=0)
    np.testing.assert_array_equal(again, Y)
    Z = random_rigid_motion(X, max_vertical_translation=100.0, random_state=0)
    assert not np.allclose(Z[present][:, 2], X[present][:, 2])


def test_rigid_motion_of_frame_lists():
    frames = [np.random.RandomState(i).normal(size=(i + 2, 3)) * 100 for i in range(5)]
    frames.append(np.empty((0, 3)))
    moved = random_rigid_motion(frames, random_state=0)
    assert isinstance(moved, list) and [len(f) for f in moved] == [len(f) for f in frames]
    for a, b in zip(frames, moved):
        np.testing.assert_allclose(_pairwise(b[None]), _pairwise(a[None]), atol=1e-6)
        np.testing.assert_allclose(b[:, 2], a[:, 2])
    with pytest.raises(ValueError, match="vertical_axis"):
        random_rigid_motion(frames, vertical_axis="w")
    with pytest.raises(ValueError, match="max_translation"):
        random_rigid_motion(frames, max_translation=-1.0)


# --- wrong labelings -----------------------------------------------------------


def _moved(X, Y):
    """Markers whose point changed (distinct random points make this exact)."""
    return ~((X == Y) | (np.isnan(X) & np.isnan(Y))).all(axis=2)


@given(seed=seeds, n_frames=st.integers(1, 6), n_markers=st.integers(2, 15), data=st.data())
def test_permute_labels_is_a_derangement_of_severity_markers(seed, n_frames, n_markers, data):
    X = _marker_arrays(seed, n_frames, n_markers, missing=0.25)
    severity = data.draw(st.integers(2, n_markers))
    Y, sev = permute_labels(X, severity, random_state=seed)
    n_present = _present(X).sum(axis=1)
    expected = np.where(n_present >= 2, np.minimum(severity, n_present), 0)
    np.testing.assert_array_equal(sev, expected)
    moved = _moved(X, Y)
    np.testing.assert_array_equal(moved.sum(axis=1), sev)
    np.testing.assert_array_equal(_present(Y), _present(X))
    for f in range(n_frames):
        chosen = np.flatnonzero(moved[f])
        # The chosen markers' points are permuted among themselves.
        assert _rows_as_set(Y[f, chosen], chosen * 0) == _rows_as_set(X[f, chosen], chosen * 0)


def test_permute_labels_severity_forms():
    X = _marker_arrays(1, 400, 10, missing=0.0)
    Y, sev = permute_labels(X, "random", random_state=0)
    assert sev.min() == 2 and sev.max() == 10
    assert len(np.unique(sev)) == 9
    np.testing.assert_array_equal(_moved(X, Y).sum(axis=1), sev)
    per_frame = np.arange(400) % 9 + 2
    Y, sev = permute_labels(X, per_frame, random_state=0)
    np.testing.assert_array_equal(sev, per_frame)
    np.testing.assert_array_equal(_moved(X, Y).sum(axis=1), per_frame)
    # Severity 2 is a swap of two markers; uniform derangements of 4 include
    # double swaps as well as 4-cycles.
    Y, _ = permute_labels(X, 4, random_state=0)
    kinds = set()
    for f in range(400):
        chosen = np.flatnonzero(_moved(X[f : f + 1], Y[f : f + 1])[0])
        source = [int(np.flatnonzero((X[f] == Y[f, j]).all(axis=1))[0]) for j in chosen]
        mapping = dict(zip(chosen.tolist(), source))
        kinds.add(all(mapping[mapping[j]] == j for j in mapping))
    assert kinds == {True, False}
    a, _ = permute_labels(X, 3, random_state=5)
    b, _ = permute_labels(X, 3, random_state=5)
    np.testing.assert_array_equal(a, b)


def test_permute_labels_small_frames_and_errors():
    X = _marker_arrays(2, 3, 4, missing=0.0)
    X[0, 1:] = np.nan  # one present marker: nothing to permute
    X[1, 2:] = np.nan  # two present markers: at most a swap
    Y, sev = permute_labels(X, 4, random_state=0)
    assert sev.tolist() == [0, 2, 4]
    np.testing.assert_array_equal(Y[0], X[0])
    with pytest.raises(ValueError, match="2..4"):
        permute_labels(X, 1)
    with pytest.raises(ValueError, match="2..4"):
        permute_labels(X, 5)
    with pytest.raises(ValueError, match="random"):
        permute_labels(X, "all")
    with pytest.raises(ValueError, match="mirror"):
        permute_labels(X, 2, include_mirror=True)


def test_mirror_swap_is_an_involution_moving_every_pair():
    X = _marker_arrays(3, 20, 15, missing=0.0)
    Y = mirror_swap(X, HELEN_HAYES)
    np.testing.assert_array_equal(mirror_swap(Y, HELEN_HAYES.mirror), X)
    moved = _moved(X, Y)
    paired = HELEN_HAYES.mirror != np.arange(15)
    assert moved[:, paired].all() and not moved[:, ~paired].any()
    np.testing.assert_array_equal(Y[:, HELEN_HAYES.index("LASI")], X[:, HELEN_HAYES.index("RASI")])
    with pytest.raises(ValueError, match="pair markers"):
        mirror_swap(X, np.r_[1, 2, 0, np.arange(3, 15)])
    with pytest.raises(ValueError, match="has 3 markers"):
        mirror_swap(X, MarkerModel(["LASI", "RASI", "SACR"]))


def test_permute_labels_with_mirror_rows():
    X = _marker_arrays(4, 5, 15, missing=0.0)
    X[0, HELEN_HAYES.index("RTOE")] = np.nan
    Y, sev = permute_labels(X, 3, mirror=HELEN_HAYES, include_mirror=True, random_state=0)
    assert Y.shape == (10, 15, 3)
    np.testing.assert_array_equal(Y[5:], mirror_swap(X, HELEN_HAYES))
    assert sev[:5].tolist() == [3] * 5
    # 14 paired markers; frame 0 lacks RTOE.
    assert sev[5:].tolist() == [13, 14, 14, 14, 14]
    # In frame 0 LTOE loses its point (RTOE was absent) and RTOE gets LTOE's.
    np.testing.assert_array_equal(_moved(X, Y[5:]).sum(axis=1), [14] * 5)


# --- the protocol in one call -------------------------------------------------


def test_simulate_frames_protocol():
    X = _marker_arrays(6, 40, 15, missing=0.0)
    frames, labels = simulate_frames(X, n_occlusions=4, n_ghosts=3, rigid_motion=True, random_state=0)
    assert [len(f) for f in frames] == [14] * 40
    assert all((lab == -1).sum() == 3 for lab in labels)
    markers, ghosts = frames_to_markers(frames, labels, 15)
    assert np.isnan(markers[:, :, 0]).sum(axis=1).tolist() == [4] * 40
    # Rigid motion keeps the distances between the remaining markers.
    present = ~np.isnan(markers[:, :, 0])
    d_new, d_old = _pairwise(markers), _pairwise(X)
    both = present[:, :, None] & present[:, None, :]
    np.testing.assert_allclose(d_new[both], d_old[both], atol=1e-6)
    assert not np.allclose(markers[present], X[present])
    np.testing.assert_allclose(markers[present][:, 2], X[present][:, 2])
    # Points are shuffled and the call is reproducible.
    assert sum(np.array_equal(lab, np.sort(lab)) for lab in labels) < 5
    again, again_labels = simulate_frames(X, n_occlusions=4, n_ghosts=3, rigid_motion=True, random_state=0)
    assert all(np.array_equal(a, b) for a, b in zip(frames, again))
    assert all(np.array_equal(a, b) for a, b in zip(labels, again_labels))


def test_simulate_frames_defaults_and_volume_ghosts():
    X = _marker_arrays(7, 10, 15, missing=0.1)
    frames, labels = simulate_frames(X, random_state=0)
    markers, rest = frames_to_markers(frames, labels, 15)
    np.testing.assert_array_equal(markers, X)
    assert all(len(r) == 0 for r in rest)
    X[0] = np.nan  # an empty frame gets no ghosts
    frames, labels = simulate_frames(X, n_ghosts=5, ghost_mode="volume", ghost_scale=50.0, random_state=0)
    assert len(frames[0]) == 0
    assert all((lab == -1).sum() == 5 for lab in labels[1:])

"""The data model: validation, conversions, CSR, and splitting like any sklearn X."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from sklearn.model_selection import GroupKFold
from sklearn.utils import _safe_indexing

from sklearn_mocap.frames import (
    check_frames,
    check_labels,
    check_marker_arrays,
    csr_to_frames,
    frames_to_csr,
    frames_to_markers,
    markers_to_frames,
    pad_frames,
)
from sklearn_mocap.markers import HELEN_HAYES, MarkerModel, get_marker_model


@st.composite
def marker_arrays(draw, max_frames=6, max_markers=6):
    n_frames = draw(st.integers(0, max_frames))
    n_markers = draw(st.integers(1, max_markers))
    coords = draw(hnp.arrays(np.float64, (n_frames, n_markers, 3), elements=st.floats(-1e4, 1e4, width=32)))
    missing = draw(hnp.arrays(np.bool_, (n_frames, n_markers)))
    coords[missing] = np.nan
    return coords


@st.composite
def extra_points(draw, n_frames):
    return [
        draw(hnp.arrays(np.float64, (draw(st.integers(0, 4)), 3), elements=st.floats(-1e4, 1e4, width=32)))
        for _ in range(n_frames)
    ]


@given(data=st.data(), seed=st.integers(0, 2**31 - 1))
def test_markers_to_frames_and_back_keeps_every_point(data, seed):
    arrays = data.draw(marker_arrays())
    extra = data.draw(extra_points(arrays.shape[0]))
    frames, labels = markers_to_frames(arrays, extra, random_state=seed)
    for f, lab, arr, ex in zip(frames, labels, arrays, extra):
        assert len(f) == len(lab) == int((~np.isnan(arr[:, 0])).sum()) + len(ex)
    back, unlabeled = frames_to_markers(frames, labels, arrays.shape[1])
    np.testing.assert_array_equal(back, arrays)
    for got, want in zip(unlabeled, extra):
        # Same multiset of unlabeled points (the shuffle reorders them).
        np.testing.assert_array_equal(np.unique(got, axis=0), np.unique(np.asarray(want).reshape(-1, 3), axis=0))
        assert len(got) == len(want)


@given(data=st.data())
def test_csr_and_padding_round_trip(data):
    arrays = data.draw(marker_arrays())
    frames, _ = markers_to_frames(arrays, random_state=0)
    points, offsets = frames_to_csr(frames)
    assert offsets[0] == 0 and offsets[-1] == len(points) and len(offsets) == len(frames) + 1
    for a, b in zip(csr_to_frames(points, offsets), frames):
        np.testing.assert_array_equal(a, b)
    for a, b in zip(check_frames(pad_frames(frames)), frames):
        np.testing.assert_array_equal(a, b)


def test_shuffle_depends_on_random_state_only():
    arrays = np.random.RandomState(0).normal(size=(3, 15, 3))
    a = markers_to_frames(arrays, random_state=1)
    b = markers_to_frames(arrays, random_state=1)
    c = markers_to_frames(arrays, random_state=2)
    assert all(np.array_equal(x, y) for x, y in zip(a[1], b[1]))
    assert not all(np.array_equal(x, y) for x, y in zip(a[1], c[1]))


def test_padded_frames_with_aligned_labels():
    padded = np.full((2, 4, 3), np.nan)
    padded[0, :3] = np.arange(9).reshape(3, 3)
    padded[1, :1] = 1.0
    y = np.array([[2, 0, -1, -1], [1, -1, -1, -1]])
    frames, mask = check_frames(padded, return_mask=True)
    labels = check_labels(y, frames, 3, mask=mask)
    assert [lab.tolist() for lab in labels] == [[2, 0, -1], [1]]


@pytest.mark.parametrize(
    "frames, message",
    [
        ([np.zeros((3, 2))], r"Frame 0 must have shape \(n_points, 3\)"),
        ([np.zeros((2, 3)), np.array([[0, 0, np.nan]])], "Frame 1 has a non-finite coordinate"),
        (np.zeros((2, 3)), r"shape \(n_frames, max_points, 3\)"),
        ("frames.c3d", "Expected frames"),
        ([[["a", "b", "c"]]], "cannot be read as numbers"),
    ],
)
def test_bad_frames_are_named(frames, message):
    with pytest.raises(ValueError, match=message):
        check_frames(frames)


def test_partial_padding_row_is_an_error():
    padded = np.zeros((1, 2, 3))
    padded[0, 1, 0] = np.nan
    with pytest.raises(ValueError, match="some but not all coordinates NaN"):
        check_frames(padded)


def test_empty_frames_are_valid():
    frames = check_frames([np.empty((0, 3)), []])
    assert [f.shape for f in frames] == [(0, 3), (0, 3)]
    assert check_labels([[], []], frames, 15)[0].size == 0


@pytest.mark.parametrize(
    "labels, message",
    [
        ([[0, 1]], "Frame 0 has 3 points but 2 labels"),
        ([[0, 1, 15]], "Label 15 in frame 0 is out of range"),
        ([[0, 0, -1]], "'LASI' is labeled on more than one point in frame 0"),
        ([["LASI", "XXXX", -1]], "Unknown marker name 'XXXX'"),
        ([[0.5, 1, 2]], "whole numbers"),
        ([[0, 1, 2], [0]], "Got labels for 2 frames but 1 frames"),
    ],
)
def test_bad_labels_are_named(labels, message):
    frames = [np.zeros((3, 3))]
    with pytest.raises(ValueError, match=message):
        check_labels(labels, frames, 15, marker_names=HELEN_HAYES.names)


def test_marker_names_as_labels():
    frames = [np.zeros((3, 3))]
    assert check_labels([["RTOE", "unlabeled", "LASI"]], frames, 15, marker_names=HELEN_HAYES.names)[0].tolist() == [14, -1, 0]


def test_marker_arrays_validation():
    with pytest.raises(ValueError, match="4 markers but the marker model has 15"):
        check_marker_arrays(np.zeros((2, 4, 3)), n_markers=15)
    bad = np.zeros((1, 2, 3))
    bad[0, 0, 1] = np.nan
    with pytest.raises(ValueError, match="Marker 0 of frame 0 has some but not all"):
        check_marker_arrays(bad)
    with pytest.raises(ValueError, match="infinite"):
        check_marker_arrays(np.full((1, 2, 3), np.inf))


def test_frames_split_like_any_sklearn_X():
    frames = [np.zeros((k % 4 + 1, 3)) for k in range(12)]
    groups = np.repeat(["a", "b", "c"], 4)
    for train, test in GroupKFold(n_splits=3).split(frames, groups=groups):
        part = _safe_indexing(frames, test)
        assert len(part) == 4 and all(p is frames[i] for p, i in zip(part, test))
    padded = pad_frames(frames)
    assert _safe_indexing(padded, np.array([0, 5])).shape == (2, 4, 3)


def test_marker_models():
    assert HELEN_HAYES.mirror[HELEN_HAYES.index("LASI")] == HELEN_HAYES.index("RASI")
    assert HELEN_HAYES.mirror[HELEN_HAYES.index("SACR")] == HELEN_HAYES.index("SACR")
    with pytest.raises(ValueError, match="Unknown marker name 'LPSI'"):
        HELEN_HAYES.index("LPSI")
    with pytest.raises(ValueError, match="unique"):
        MarkerModel(["LASI", "LASI"])
    with pytest.raises(ValueError, match="vertical_axis"):
        MarkerModel(["LASI"], vertical_axis="up")
    with pytest.raises(ValueError, match="Unknown marker model 'plug-in'"):
        get_marker_model("plug-in")
    assert get_marker_model("helen-hayes", vertical_axis="y").axis == 1


def test_placement_segments_name_the_thigh_and_tibia_markers_between_their_joints():
    rows = {tuple(HELEN_HAYES.names[j] for j in row) for row in HELEN_HAYES.placement_segments}
    assert rows == {("LTHI", "LKNE", "LASI"), ("RTHI", "RKNE", "RASI"), ("LTIB", "LANK", "LKNE"),
                    ("RTIB", "RANK", "RKNE")}
    # A model that lacks a segment's end has no sliding marker on it; other names have none.
    model = MarkerModel(["LKNE", "LTIB", "LTHI", "RTIB", "RANK", "RKNE", "SACR"])
    assert [tuple(model.names[j] for j in row) for row in model.placement_segments] == [("RTIB", "RANK", "RKNE")]
    assert MarkerModel(["LASI", "RASI"]).placement_segments.shape == (0, 3)

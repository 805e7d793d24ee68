"""Tests of the synthetic walking-people generator."""

import numpy as np
import pytest

from sklearn_mocap.datasets._synthetic import make_synthetic_gait
from sklearn_mocap.frames import check_frames, check_labels, frames_to_markers
from sklearn_mocap.markers import HELEN_HAYES, MarkerModel

NAMES = list(HELEN_HAYES.names)
IDX = {n: j for j, n in enumerate(NAMES)}


@pytest.fixture(scope="module")
def gait():
    return make_synthetic_gait(n_people=12, n_frames_per_person=200, random_state=0)


@pytest.fixture(scope="module")
def rigid():
    return make_synthetic_gait(n_people=4, n_frames_per_person=150, noise=0.0, random_state=1)


def _trial_left(data):
    """Per frame, the unit 'left' vector of its trial's walking direction."""
    left = np.empty((len(data.trials), 3))
    for trial in np.unique(data.trials):
        rows = np.flatnonzero(data.trials == trial)
        sacrum = data.marker_arrays[rows, IDX["SACR"]]
        forward = np.append(sacrum[-1, :2] - sacrum[0, :2], 0.0)
        forward /= np.linalg.norm(forward)
        left[rows] = np.cross([0.0, 0.0, 1.0], forward)
    return left


def test_layout(gait):
    n_frames = 12 * 200
    assert gait.marker_arrays.shape == (n_frames, 15, 3)
    assert gait.marker_names == tuple(NAMES) and gait.model == HELEN_HAYES
    assert gait.rate == 100.0
    assert gait.subjects == [f"synthetic-{i:02d}" for i in range(12)]
    for key in ("frames", "labels", "groups", "trials", "frame_index"):
        assert len(gait[key]) == n_frames, key
    assert set(gait.groups) == set(gait.subjects)
    assert np.all(np.bincount(np.unique(gait.groups, return_inverse=True)[1]) == 200)
    # Two trials per person, each numbered from frame 0.
    assert len(np.unique(gait.trials)) == 24
    assert gait.trial_names == list(dict.fromkeys(gait.trials.tolist()))
    assert set(gait.trial_types) == {"Straight"}
    for trial in np.unique(gait.trials):
        assert gait.frame_index[gait.trials == trial].tolist() == list(range(100))
        assert trial.startswith(gait.groups[gait.trials == trial][0] + "/")
    assert list(gait.subject_info.index) == gait.subjects
    # Complete frames by default.
    assert not np.isnan(gait.marker_arrays).any()


def test_frames_and_labels_are_the_marker_arrays_shuffled(gait):
    frames = check_frames(gait.frames)
    labels = check_labels(gait.labels, frames, 15)
    back, rest = frames_to_markers(frames, labels, 15)
    np.testing.assert_array_equal(back, gait.marker_arrays)
    assert all(len(r) == 0 for r in rest)
    # The order of points carries no information.
    assert sum(np.array_equal(lab, np.arange(15)) for lab in labels) < 5


def test_deterministic_for_a_seed():
    a = make_synthetic_gait(n_people=2, n_frames_per_person=60, random_state=7)
    b = make_synthetic_gait(n_people=2, n_frames_per_person=60, random_state=7)
    c = make_synthetic_gait(n_people=2, n_frames_per_person=60, random_state=8)
    np.testing.assert_array_equal(a.marker_arrays, b.marker_arrays)
    assert all(np.array_equal(x, y) for x, y in zip(a.labels, b.labels))
    assert all(np.array_equal(x, y) for x, y in zip(a.frames, b.frames))
    assert not np.allclose(a.marker_arrays, c.marker_arrays)


def test_left_markers_are_left_of_the_walking_direction(gait):
    left = _trial_left(gait)
    X = gait.marker_arrays
    for name in NAMES:
        if name.startswith("L"):
            side = np.einsum("fi,fi->f", X[:, IDX[name]] - X[:, IDX["R" + name[1:]]], left)
            assert side.min() > 0, name
    # The sacrum is behind the ASIS midpoint, on the midline.
    mid = (X[:, IDX["LASI"]] + X[:, IDX["RASI"]]) / 2
    lateral = np.einsum("fi,fi->f", X[:, IDX["SACR"]] - mid, left)
    assert np.abs(lateral).max() < 60


def test_headings_differ_between_trials(gait):
    left = _trial_left(gait)
    angles = np.unique(np.round(np.degrees(np.arctan2(left[:, 1], left[:, 0]))))
    assert len(angles) > 10


def test_heights_are_sane(gait):
    X = gait.marker_arrays
    z = X[:, :, 2]
    assert z.min() > 0, "no marker below the floor"
    leg = gait.subject_info.leg_length.to_numpy()
    person = np.unique(gait.groups, return_inverse=True)[1]
    adult = leg[person] >= 850
    assert adult.any() and (~adult).any()
    asis = z[:, [IDX["LASI"], IDX["RASI"]]]
    assert 700 < asis[adult].min() and asis[adult].max() < 1100
    assert asis[~adult].min() > 450
    for name in ("LTOE", "RTOE", "LHEE", "RHEE"):
        assert np.median(z[:, IDX[name]]) < 80, name
        assert z[:, IDX[name]].min() < 50, name
    # Knees between ankles and hips, thighs above knees (on average).
    for side in "LR":
        assert np.all(z[:, IDX[side + "KNE"]] > z[:, IDX[side + "ANK"]])
        assert np.all(z[:, IDX[side + "ASI"]] > z[:, IDX[side + "KNE"]])
        assert np.median(z[:, IDX[side + "THI"]] - z[:, IDX[side + "KNE"]]) > 50


def test_body_dimensions(gait):
    X = gait.marker_arrays
    leg = gait.subject_info.leg_length.to_numpy()
    person = np.unique(gait.groups, return_inverse=True)[1]
    width = np.linalg.norm(X[:, IDX["LASI"]] - X[:, IDX["RASI"]], axis=1)
    adult = leg[person] >= 800
    assert 180 < width[adult].min() and width[adult].max() < 300
    assert 120 < width.min() and width.max() < 320
    shank = np.linalg.norm(X[:, IDX["LKNE"]] - X[:, IDX["LANK"]], axis=1)
    assert 250 < shank.min() and shank.max() < 500
    foot = np.linalg.norm(X[:, IDX["LHEE"]] - X[:, IDX["LTOE"]], axis=1)
    assert 100 < foot.min() and foot.max() < 230
    # Bigger people have wider pelvises and longer shanks.
    per_person = np.array([[width[person == p].mean(), shank[person == p].mean()] for p in range(12)])
    assert np.corrcoef(leg, per_person[:, 0])[0, 1] > 0.5
    assert np.corrcoef(leg, per_person[:, 1])[0, 1] > 0.9


def test_people_differ_in_size_and_gait():
    data = make_synthetic_gait(n_people=30, n_frames_per_person=20, random_state=3)
    info = data.subject_info
    assert info.leg_length.min() < 650 and info.leg_length.max() > 900
    assert info.leg_length.between(550, 1000).all()
    assert info.speed.between(600, 1800).all() and info.speed.std() > 50
    assert info.cadence.between(90, 160).all()
    narrow = make_synthetic_gait(
        n_people=5, n_frames_per_person=20, leg_length_range=(700, 710), random_state=0
    )
    assert narrow.subject_info.leg_length.between(700, 710).all()


def test_walking_speed_matches_progression(gait):
    for i, subject in enumerate(gait.subjects[:4]):
        rows = np.flatnonzero(gait.trials == f"{subject}/Straight/walk-01")
        sacrum = gait.marker_arrays[rows, IDX["SACR"], :2]
        speed = np.linalg.norm(sacrum[-1] - sacrum[0]) / ((len(rows) - 1) / gait.rate)
        assert speed == pytest.approx(gait.subject_info.speed.iloc[i], rel=0.1)


@pytest.mark.parametrize(
    "a, b",
    [("LASI", "RASI"), ("LASI", "SACR"), ("RASI", "SACR"), ("LTHI", "LKNE"), ("RTHI", "RKNE"),
     ("LTIB", "LANK"), ("RTIB", "RANK"), ("LHEE", "LTOE"), ("RHEE", "RTOE")],
)
def test_markers_on_one_segment_keep_their_distance(rigid, gait, a, b):
    X = rigid.marker_arrays
    d = np.linalg.norm(X[:, IDX[a]] - X[:, IDX[b]], axis=1)
    for subject in rigid.subjects:
        assert np.ptp(d[rigid.groups == subject]) < 1e-6, (a, b, subject)
    # With soft-tissue noise (2 mm, up to 1.6x on thigh markers), constant up
    # to a few mm.
    X = gait.marker_arrays
    d = np.linalg.norm(X[:, IDX[a]] - X[:, IDX[b]], axis=1)
    for subject in gait.subjects:
        assert d[gait.groups == subject].std() < 10, (a, b, subject)


def test_joints_move(rigid):
    """Markers on different segments do not keep their distance: the legs walk."""
    X = rigid.marker_arrays
    rows = rigid.groups == rigid.subjects[0]
    hip_ankle = np.linalg.norm(X[rows, IDX["LASI"]] - X[rows, IDX["LANK"]], axis=1)
    assert np.ptp(hip_ankle) > 40  # the knee flexes in swing
    hip_heel = np.linalg.norm(X[rows, IDX["LASI"]] - X[rows, IDX["LHEE"]], axis=1)
    assert np.ptp(hip_heel) > 50
    # Left and right are half a cycle apart: one foot is low while the other swings.
    lz, rz = X[rows, IDX["LHEE"], 2], X[rows, IDX["RHEE"], 2]
    assert np.corrcoef(lz, rz)[0, 1] < 0


def test_noise_is_smooth_and_sized():
    clean = make_synthetic_gait(n_people=2, n_frames_per_person=200, noise=0.0, random_state=4)
    noisy = make_synthetic_gait(n_people=2, n_frames_per_person=200, noise=3.0, random_state=4)
    # Same seed draws the same bodies and walks; the noise comes on top.
    assert noisy.subject_info.equals(clean.subject_info)
    gappy = make_synthetic_gait(
        n_people=2, n_frames_per_person=200, noise=0.0, missing_rate=0.2, random_state=4
    )
    present = ~np.isnan(gappy.marker_arrays)
    np.testing.assert_array_equal(gappy.marker_arrays[present], clean.marker_arrays[present])
    offset = noisy.marker_arrays - clean.marker_arrays
    assert 1.0 < offset.std() < 5.0
    # Thigh markers wobble more than foot markers.
    assert offset[:, IDX["LTHI"]].std() > offset[:, IDX["LTOE"]].std()
    # Smooth: successive frames' noise is strongly correlated.
    wobble = offset[:199, IDX["LTHI"], 0]
    assert np.corrcoef(wobble[:-1], wobble[1:])[0, 1] > 0.5


def test_missing_rate():
    data = make_synthetic_gait(n_people=4, n_frames_per_person=500, missing_rate=0.1, random_state=5)
    missing = np.isnan(data.marker_arrays[:, :, 0])
    assert np.isnan(data.marker_arrays).any(axis=2).sum() == missing.sum()  # whole rows
    assert 0.06 < missing.mean() < 0.14
    # Feet lose markers more often than the pelvis.
    assert missing[:, IDX["LHEE"]].mean() > missing[:, IDX["LASI"]].mean()
    # Gaps are contiguous: far fewer gap starts than missing samples.
    starts = (missing[1:] & ~missing[:-1]).sum()
    assert starts < missing.sum() / 4
    assert [len(f) for f in data.frames] == (15 - missing.sum(axis=1)).tolist()


def test_marker_subsets_and_vertical_axis():
    full = make_synthetic_gait(n_people=1, n_frames_per_person=30, random_state=2)
    sub = make_synthetic_gait(
        n_people=1, n_frames_per_person=30, markers=["RTOE", "LASI"], random_state=2
    )
    columns = [IDX["RTOE"], IDX["LASI"]]
    np.testing.assert_array_equal(sub.marker_arrays, full.marker_arrays[:, columns])
    assert sub.marker_names == ("RTOE", "LASI")
    y_up = make_synthetic_gait(
        n_people=1, n_frames_per_person=30, markers=MarkerModel(NAMES, vertical_axis="y"), random_state=2
    )
    np.testing.assert_array_equal(y_up.marker_arrays[..., 1], full.marker_arrays[..., 2])
    # A cyclic change of axes keeps handedness: the signed volume is unchanged.
    def volume(X):
        a, b, c, d = (X[:, IDX[n]] for n in ("LASI", "RASI", "SACR", "LKNE"))
        return np.linalg.det(np.stack([b - a, c - a, d - a], axis=1))
    np.testing.assert_allclose(volume(y_up.marker_arrays), volume(full.marker_arrays))


def test_unknown_markers_are_named():
    with pytest.raises(ValueError, match="C7, T10"):
        make_synthetic_gait(markers=["LASI", "C7", "T10"])


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"n_people": 0}, "n_people"),
        ({"n_frames_per_person": 2.5}, "n_frames_per_person"),
        ({"n_trials_per_person": 5, "n_frames_per_person": 3}, "n_trials_per_person"),
        ({"noise": -1.0}, "noise"),
        ({"missing_rate": 1.0}, "missing_rate"),
        ({"rate": 0}, "rate"),
        ({"leg_length_range": (900, 600)}, "leg_length_range"),
    ],
)
def test_invalid_parameters(kwargs, match):
    with pytest.raises(ValueError, match=match):
        make_synthetic_gait(**kwargs)

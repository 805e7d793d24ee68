"""The real gait captures through read_c3d, write_c3d and load_gait.

Skipped where the data is absent (fixture ``gait_mcgill``). The 36 trials are
parsed once per session.
"""

import os

import ezc3d
import numpy as np
import pytest

from sklearn_mocap.datasets import load_gait
from sklearn_mocap.frames import frames_to_markers
from sklearn_mocap.io import C3DReadError, read_c3d, write_c3d
from sklearn_mocap.markers import HELEN_HAYES

pytestmark = pytest.mark.real_data

STRAIGHT = "HC002D/Straight/HC002D06"
MESSY = "HC040A/Straight/HC040A14"  # many gaps and unlabeled trajectories


@pytest.fixture(scope="session")
def gait_all(gait_mcgill):
    return load_gait(gait_mcgill, trial_types=("Static", "Straight", "Turn"))


def _trial(data, name):
    rows = np.flatnonzero(data.trials == name)
    assert rows.size, name
    return rows


def _sorted_rows(points):
    return points[np.lexsort(points.T[::-1])]


def test_counts(gait_all):
    assert len(gait_all.subjects) == 12
    assert len(gait_all.trial_names) == 36
    types, counts = np.unique(gait_all.trial_types, return_counts=True)
    assert dict(zip(types.tolist(), counts.tolist())) == {"Static": 2114, "Straight": 2831, "Turn": 4065}
    n = 2114 + 2831 + 4065
    assert gait_all.marker_arrays.shape == (n, 15, 3)
    assert len(gait_all.frames) == len(gait_all.labels) == n
    for key in ("groups", "trials", "trial_types", "frame_index"):
        assert gait_all[key].shape == (n,)
    assert gait_all.marker_names == HELEN_HAYES.names and gait_all.rate == 100.0
    # Every trial holds three trial types per subject and frames indexed from 0.
    for name in gait_all.trial_names:
        rows = _trial(gait_all, name)
        assert np.array_equal(gait_all.frame_index[rows], np.arange(rows.size))
        assert set(gait_all.groups[rows]) == {name.split("/")[0]}


def test_every_marker_in_every_trial_and_gaps_are_nan(gait_all):
    present = ~np.isnan(gait_all.marker_arrays[:, :, 0])
    for name in gait_all.trial_names:
        assert present[_trial(gait_all, name)].any(axis=0).all(), name
    # A missing marker is a whole NaN row, never a partial one.
    nan = np.isnan(gait_all.marker_arrays)
    assert np.array_equal(nan.any(axis=2), nan.all(axis=2))
    # The real gaps are in HC040A14 (31 % of its samples); most trials were gap-filled.
    messy = ~present[_trial(gait_all, MESSY)]
    assert 0.25 < messy.mean() < 0.35
    assert (~present).sum() == messy.sum()


def test_clouds_match_marker_arrays_and_hold_unlabeled_points(gait_all):
    markers, unlabeled = frames_to_markers(gait_all.frames, gait_all.labels, 15)
    np.testing.assert_array_equal(markers, gait_all.marker_arrays)
    n_unlabeled = np.array([len(u) for u in unlabeled])
    n_points = np.array([len(f) for f in gait_all.frames])
    # The lab's other markers are in every cloud, except 13 frames of HC040A14
    # (its first frames) in which nothing at all was reconstructed.
    assert (n_unlabeled[n_points > 0] > 0).all()
    empty = np.flatnonzero(n_points == 0)
    assert set(gait_all.trials[empty]) == {MESSY} and gait_all.frame_index[empty].tolist() == list(range(13))
    rows = _trial(gait_all, MESSY)
    assert n_unlabeled[rows].max() > n_unlabeled[_trial(gait_all, STRAIGHT)].max()
    for f in gait_all.frames[:50]:
        assert np.isfinite(f).all()


def test_read_c3d_keeps_physical_points_only(gait_mcgill):
    cap = read_c3d(gait_mcgill / f"{MESSY}.c3d")
    names = set(cap.trajectory_names)
    assert not names & set(cap.model_outputs)
    # Vicon listed most outputs in POINT parameters here; the name rules do the rest.
    reasons = set(cap.model_outputs.values())
    assert {"parameter POINT:ANGLES", "parameter POINT:MODELED_MARKERS", "segment axes (O/A/L/P)"} <= reasons
    assert {"LFEO", "PELA", "LHJC", "CentreOfMass", "LHipAngles", "JUG"} <= set(cap.model_outputs)
    # A static trial without that list: every naming rule is needed.
    static = read_c3d(gait_mcgill / "HC030A/Static/HC030A01.c3d")
    assert set(static.model_outputs.values()) >= {
        "segment axes (O/A/L/P)",
        "segment axes (1/2/3)",
        "joint centre",
        "centre of mass",
        "projection",
        "scalar stored as a point",
        "known model output",
    }
    assert static.model_outputs["PEL0"] == "segment axes (O/A/L/P)"
    assert {"LMMA", "LPCA", "LD1M", "LKAX"} <= set(static.trajectory_names)  # static-only markers
    assert {"LHFB", "T10", "C7", "*139"} <= names
    assert sum(n.startswith("*") for n in names) == 34
    # The cloud is exactly the present physical trajectories of each frame.
    raw = ezc3d.c3d(str(gait_mcgill / f"{MESSY}.c3d"))
    labels = raw["parameters"]["POINT"]["LABELS"]["value"] + raw["parameters"]["POINT"]["LABELS2"]["value"]
    keep = [labels.index(n) for n in cap.trajectory_names]
    xyz = raw["data"]["points"][:3][:, keep].transpose(2, 1, 0)
    present = np.isfinite(xyz).all(axis=2)
    assert [len(f) for f in cap.frames] == present.sum(axis=1).tolist()


def test_coordinate_read_independently(gait_mcgill, gait_all):
    raw = ezc3d.c3d(str(gait_mcgill / f"{STRAIGHT}.c3d"))
    point = raw["parameters"]["POINT"]
    labels = point["LABELS"]["value"] + point["LABELS2"]["value"]
    assert point["UNITS"]["value"] == ["mm"]
    expected = raw["data"]["points"][:3, labels.index("LKNE"), 100]
    rows = _trial(gait_all, STRAIGHT)
    got = gait_all.marker_arrays[rows[100], HELEN_HAYES.index("LKNE")]
    np.testing.assert_array_equal(got, expected)
    cap = read_c3d(gait_mcgill / f"{STRAIGHT}.c3d")
    np.testing.assert_array_equal(cap.marker_arrays[100, HELEN_HAYES.index("LKNE")], expected)
    assert cap.first_frame == raw["header"]["points"]["first_frame"] + 1 == 124
    assert cap.vertical_axis == "z" and cap.rate == 100.0


def test_real_trial_write_read_is_lossless(gait_mcgill, tmp_path):
    cap = read_c3d(gait_mcgill / f"{MESSY}.c3d")
    out = tmp_path / "relabeled.c3d"
    write_c3d(out, cap)
    back = read_c3d(out)
    # The source is float32 mm, so the round trip is exact, NaN included.
    np.testing.assert_array_equal(back.marker_arrays, cap.marker_arrays)
    assert back.rate == cap.rate and back.first_frame == cap.first_frame
    assert back.n_frames == cap.n_frames
    for i in range(cap.n_frames):
        before = cap.frames[i][cap.labels[i] == -1]
        after = back.frames[i][back.labels[i] == -1]
        np.testing.assert_array_equal(_sorted_rows(after), _sorted_rows(before))
    # Also from frames and labels, as a labeler hands them over.
    out2 = tmp_path / "from_frames.c3d"
    write_c3d(out2, cap.frames, cap.labels, markers="helen-hayes", rate=cap.rate)
    np.testing.assert_array_equal(read_c3d(out2).marker_arrays, cap.marker_arrays)


def test_real_file_errors(gait_mcgill, tmp_path):
    source = gait_mcgill / f"{STRAIGHT}.c3d"
    with pytest.raises(ValueError, match=r"HC002D06\.c3d: the file lacks marker\(s\) LPSI, RPSI"):
        read_c3d(source, markers=list(HELEN_HAYES.names) + ["LPSI", "RPSI"])
    cap = read_c3d(source, markers=["LASI", "LPSI"], on_missing="ignore")
    assert cap.missing_markers == ("LPSI",) and np.isnan(cap.marker_arrays[:, 1]).all()
    data = source.read_bytes()
    for n in (4096, 60_000, len(data) - 100):
        cut = tmp_path / f"HC002D06_cut{n}.c3d"
        cut.write_bytes(data[:n])
        with pytest.raises(C3DReadError, match=rf"HC002D06_cut{n}\.c3d: truncated C3D file"):
            read_c3d(cut)
    text = tmp_path / "HC002D06.c3d"
    text.write_text("Frame,LASI_X,LASI_Y,LASI_Z\n" * 40)
    with pytest.raises(C3DReadError, match=r"HC002D06\.c3d: not a C3D file"):
        read_c3d(text)
    with pytest.raises(ValueError, match="Unknown marker model 'helen_hayes'"):
        read_c3d(source, markers="helen_hayes")
    with pytest.raises(ValueError, match="Unknown marker name 'LASX'"):
        HELEN_HAYES.subset(["LASI", "LASX"])


def test_load_gait_selection(gait_mcgill, gait_all):
    default = load_gait(gait_mcgill)  # static trials with the walks (issue 34)
    assert set(default.trial_types) == {"Static", "Straight", "Turn"}
    assert len(default.frames) == 2114 + 2831 + 4065
    some = load_gait(gait_mcgill, subjects=["HC030A", "HC002D"], trial_types=["Turn"])
    assert some.subjects == ["HC002D", "HC030A"]
    assert some.trial_names == ["HC002D/Turn/HC002D25", "HC030A/Turn/HC030A22"]
    rows = _trial(gait_all, "HC030A/Turn/HC030A22")
    np.testing.assert_array_equal(some.marker_arrays[237:], gait_all.marker_arrays[rows])
    clean = load_gait(gait_mcgill, subjects="HC040A", trial_types=None, exclude_trials=[MESSY])
    assert clean.trial_names == ["HC040A/Static/HC040A04", "HC040A/Turn/HC040A40"]
    subset = load_gait(gait_mcgill, markers=["LHEE", "RHEE"], subjects="HC002D", trial_types="Static")
    assert subset.marker_arrays.shape == (51, 2, 3)
    unknown_type = r"Unknown trial type\(s\) \['Run'\].*available: Static, Straight, Turn"
    with pytest.raises(ValueError, match=unknown_type):
        load_gait(gait_mcgill, trial_types=["Run"])
    with pytest.raises(ValueError, match="Unknown subject\\(s\\) \\['HC999X'\\]"):
        load_gait(gait_mcgill, subjects=["HC999X"])
    with pytest.raises(ValueError, match="exclude_trials names trial\\(s\\) not among those selected"):
        load_gait(gait_mcgill, exclude_trials=["HC040A/Straight/HC040A99"])
    with pytest.raises(ValueError, match=r"HC002D02\.c3d: the file lacks marker\(s\) LPSI"):
        load_gait(gait_mcgill, markers=["LASI", "LPSI"], subjects="HC002D", trial_types="Static")


def test_load_gait_returns_copies_of_the_cache(gait_mcgill):
    first = load_gait(gait_mcgill, subjects="HC002D", trial_types="Straight")
    kept = first.marker_arrays.copy(), first.frames[0].copy()
    first.marker_arrays[:] = 0.0
    first.frames[0][:] = 0.0
    second = load_gait(gait_mcgill, subjects="HC002D", trial_types="Straight")
    np.testing.assert_array_equal(second.marker_arrays, kept[0])
    np.testing.assert_array_equal(second.frames[0], kept[1])
    uncached = load_gait(gait_mcgill, subjects="HC002D", trial_types="Straight", cache=False)
    np.testing.assert_array_equal(uncached.marker_arrays, kept[0])


def test_load_gait_default_path(gait_mcgill, monkeypatch):
    monkeypatch.setenv("SKLEARN_MOCAP_GAIT_MCGILL", os.fspath(gait_mcgill))
    data = load_gait(subjects="HC055A", trial_types="Turn")
    assert data.trial_names == ["HC055A/Turn/HC055A34"] and len(data.frames) == 358

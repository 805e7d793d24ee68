"""The second lab's captures (gait-gea) through load_gait_gea and read_c3d.

Real-data tests skip where the data is absent (fixture ``gait_gea``); the
15 trials are parsed once per session. The layout and rate tests build tiny
folders of their own.
"""

import ezc3d
import numpy as np
import pytest

from sklearn_mocap.datasets import GAIT_GEA_ENV, gait_gea_path, load_gait_gea
from sklearn_mocap.io import read_c3d, write_c3d
from sklearn_mocap.markers import HELEN_HAYES

SUBJECTS = ["NP1001", "NP1003", "NP1005", "NP1008", "NP1010", "NP1012", "NP1014", "NP1023", "NP1026"]
TRIAL = "NP1003/walkNorm_NP1003a09"
DENSE = "NP1023/walkNorm_NP1023a03"  # 81-82 points a frame


@pytest.fixture(scope="session")
def gea(gait_gea):
    return load_gait_gea(gait_gea)


def _ezc3d_points(path):
    """``(labels, xyz of shape (n_frames, n_points, 3))`` read with ezc3d alone."""
    raw = ezc3d.c3d(str(path))
    point = raw["parameters"]["POINT"]
    labels = point["LABELS"]["value"] + (point["LABELS2"]["value"] if "LABELS2" in point else [])
    return labels, raw["data"]["points"][:3].transpose(2, 1, 0)


@pytest.mark.real_data
def test_people_trials_frames_and_rates(gea):
    assert gea.subjects == SUBJECTS
    assert len(gea.trial_names) == 15
    assert all(name.split("/")[1].startswith("walkNorm_" + name.split("/")[0]) for name in gea.trial_names)
    assert set(gea.trial_types) == {"walkNorm"}
    lengths = [int((gea.trials == name).sum()) for name in gea.trial_names]
    assert 380 <= min(lengths) and max(lengths) <= 760 and sum(lengths) == 7591
    n = sum(lengths)
    assert gea.marker_arrays.shape == (n, 15, 3) and len(gea.frames) == len(gea.labels) == n
    for key in ("groups", "trials", "trial_types", "frame_index"):
        assert gea[key].shape == (n,)
    people, counts = np.unique(gea.groups, return_counts=True)
    assert people.tolist() == SUBJECTS and counts.min() >= 593
    # One person was recorded at 300 Hz, the others at 150 Hz: no common rate.
    assert gea.rate is None
    assert {name: rate for name, rate in gea.trial_rates.items() if rate != 150.0} == {
        "NP1026/walkNorm_NP1026a11": 300.0
    }
    assert load_gait_gea(subjects=["NP1001", "NP1003"]).rate == 150.0


@pytest.mark.real_data
def test_helen_hayes_markers_read_without_gaps(gea, gait_gea):
    assert gea.marker_names == HELEN_HAYES.names
    # No real gap in the 15 model markers: every frame complete.
    assert not np.isnan(gea.marker_arrays).any()
    # SACR is the lab's SACR, not a stand-in built from LPSI/RPSI (which are also there).
    labels, xyz = _ezc3d_points(gait_gea / f"{TRIAL}.c3d")
    rows = np.flatnonzero(gea.trials == TRIAL)
    for name in ("SACR", "LTIB", "RTOE"):
        np.testing.assert_array_equal(gea.marker_arrays[rows, HELEN_HAYES.index(name)], xyz[:, labels.index(name)])
    sacr = xyz[:, labels.index("SACR")]
    for psi in ("LPSI", "RPSI"):
        gap = np.linalg.norm(xyz[:, labels.index(psi)] - sacr, axis=1)
        assert 20 < gap.min() and gap.max() < 120, psi


@pytest.mark.real_data
def test_raw_clouds_hold_the_lab_markers_among_64_to_82_points(gea):
    sizes = np.array([len(f) for f in gea.frames])
    assert sizes.min() == 64 and sizes.max() == 82 and np.median(sizes) == 64
    assert (sizes[gea.trials == DENSE] >= 81).all()
    for i in range(0, len(gea.frames), 97):
        frame, labels = gea.frames[i], gea.labels[i]
        # Every model marker exactly once, at its marker-array position; the rest unlabeled.
        assert sorted(labels[labels >= 0].tolist()) == list(range(15))
        np.testing.assert_array_equal(frame[labels >= 0][np.argsort(labels[labels >= 0])], gea.marker_arrays[i])
        assert np.isfinite(frame).all()


@pytest.mark.real_data
def test_clouds_exclude_plug_in_gait_model_outputs(gait_gea):
    cap = read_c3d(gait_gea / f"{DENSE}.c3d")
    names = set(cap.trajectory_names)
    assert not names & set(cap.model_outputs)
    assert {"PELO", "LFEO", "RTIA", "CentreOfMass", "LHipAngles", "RKneeMoment"} <= set(cap.model_outputs)
    # The lab's physical markers are there: both PSI, its back marker LBAK (no RBAK), the dense foot set.
    assert {"LPSI", "RPSI", "LBAK", "LCRI", "RTRO", "LPTHI2", "RFIB", "LDMT1", "RSITA", "LHLX"} <= names
    assert "RBAK" not in names
    # Independently of any name rule: no cloud point sits where a model output does.
    labels, xyz = _ezc3d_points(gait_gea / f"{DENSE}.c3d")
    outputs = [labels.index(n) for n in cap.model_outputs if n in labels]
    for k in range(0, cap.n_frames, 50):
        cloud = cap.frames[k]
        others = xyz[k, outputs]
        others = others[np.isfinite(others).all(axis=1)]
        distance = np.linalg.norm(cloud[:, None] - others[None], axis=2)
        assert distance.min() > 0, k
        # And the cloud is every present physical trajectory of the file.
        physical = xyz[k, [labels.index(n) for n in cap.trajectory_names]]
        assert len(cloud) == np.isfinite(physical).all(axis=1).sum()
    assert 64 <= min(len(f) for f in cap.frames) and max(len(f) for f in cap.frames) <= 82


@pytest.mark.real_data
def test_choices_and_errors(gait_gea):
    data = load_gait_gea(gait_gea, subjects="NP1008", exclude_trials=["NP1008/walkNorm_NP1008a11"])
    assert data.trial_names == ["NP1008/walkNorm_NP1008a12"] and data.subjects == ["NP1008"]
    assert np.array_equal(data.frame_index, np.arange(len(data.frames)))
    with pytest.raises(ValueError, match="Unknown subject"):
        load_gait_gea(gait_gea, subjects=["HC002D"])
    with pytest.raises(ValueError, match="exclude_trials"):
        load_gait_gea(gait_gea, exclude_trials=["NP1008/Straight/NP1008a11"])


def test_layout_walking_trials_only_and_mixed_rates(tmp_path):
    names = ["LASI", "RASI", "SACR"]
    rng = np.random.default_rng(0)
    for subject, rate in (("P01", 150.0), ("P02", 300.0)):
        (tmp_path / subject).mkdir()
        write_c3d(tmp_path / subject / f"walkNorm_{subject}a01.c3d", rng.normal(500, 100, (3, 3, 3)),
                  markers=names, rate=rate)
        # Another kind of trial beside the walks: not loaded.
        write_c3d(tmp_path / subject / f"static_{subject}a02.c3d", rng.normal(500, 100, (5, 3, 3)),
                  markers=names, rate=rate)
    data = load_gait_gea(tmp_path, markers=names)
    assert data.trial_names == ["P01/walkNorm_P01a01", "P02/walkNorm_P02a01"]
    assert data.marker_arrays.shape == (6, 3, 3)
    assert data.rate is None and data.trial_rates == {"P01/walkNorm_P01a01": 150.0, "P02/walkNorm_P02a01": 300.0}
    assert load_gait_gea(tmp_path, markers=names, subjects=["P02"]).rate == 300.0
    (tmp_path / "empty").mkdir()
    with pytest.raises(FileNotFoundError, match="walkNorm"):
        load_gait_gea(tmp_path / "empty", markers=names)


def test_path_from_environment(tmp_path, monkeypatch):
    (tmp_path / "NP0001").mkdir()
    monkeypatch.setenv(GAIT_GEA_ENV, str(tmp_path))
    assert gait_gea_path() == tmp_path.resolve()
    monkeypatch.setenv(GAIT_GEA_ENV, str(tmp_path / "absent"))
    monkeypatch.chdir(tmp_path)
    found = gait_gea_path()
    # Without the variable's folder: the checkout's ../shared/data/gait-gea, or nothing.
    assert found is None or found.name == "gait-gea"
    if found is None:
        with pytest.raises(FileNotFoundError, match=GAIT_GEA_ENV):
            gait_gea_path(required=True)

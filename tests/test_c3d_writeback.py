"""The labeled C3D is the input file back, changed only where labeling changes it.

:func:`~sklearn_mocap.io.write_labeled_c3d` and ``sklearn-mocap label`` on real
trials of two labs (gait-mcgill, gait-gea): the two files are compared group
by group, parameter by parameter, and every point, residual, camera mask and
analog sample is compared. The labels are constructed (the file's own, then
a permutation with points moved between model markers, lab markers and
unlabeled trajectories), so no fitted labeler is needed except for the
command line's end-to-end test.
"""

import re
from pathlib import Path

import ezc3d
import numpy as np
import pytest

from sklearn_mocap.io import read_c3d, read_table, read_trc, write_labeled_c3d

#: What the writer itself changes in any file it writes: ezc3d records its
#: version in a group EZC3D and lays the file out anew (where the data starts).
WRITER_BOOKKEEPING = {("EZC3D", None), ("POINT", "DATA_START")}
#: The POINT parameters that name the points: labeling changes them.
RELABELED = re.compile(r"^(USED|FRAMES|LABELS\d*|DESCRIPTIONS\d*)$")
UNLABELED = re.compile(r"^\*\d+$")


# A walk and a static trial of gait-mcgill (labels over LABELS and LABELS2, 24
# analog channels at 10 samples a frame); two walks of gait-gea (150 and 300 Hz,
# 59 analog channels, dense foot markers, unlabeled trajectories).
TRIALS = [
    ("gait_mcgill", "HC033A/Straight/*.c3d"),
    ("gait_mcgill", "HC033A/Static/*.c3d"),
    ("gait_gea", "NP1001/walkNorm_*.c3d"),
    ("gait_gea", "NP1026/walkNorm_*.c3d"),
]


@pytest.fixture(params=TRIALS, ids=lambda t: t[1].split("/")[0] + "-" + t[1].split("/")[1].split("*")[0].strip("_"))
def trial(request):
    root, pattern = request.param
    return sorted(Path(request.getfixturevalue(root)).glob(pattern))[0]


def _same_value(a, b):
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        a, b = np.asarray(a), np.asarray(b)
        return a.shape == b.shape and np.array_equal(a, b, equal_nan=a.dtype.kind == "f")
    return list(a) == list(b)


def parameter_differences(a, b):
    """``(group, parameter)`` of every parameter whose type, value, description or lock differ.

    ``(group, None)`` for a group one file lacks or whose description or lock differ.
    """
    pa, pb = a["parameters"], b["parameters"]
    out = set()
    for group in set(pa) | set(pb):
        if group not in pa or group not in pb or pa[group]["__METADATA__"] != pb[group]["__METADATA__"]:
            out.add((group, None))
            continue
        for name in (set(pa[group]) | set(pb[group])) - {"__METADATA__"}:
            x, y = pa[group].get(name), pb[group].get(name)
            if x is None or y is None or any(x[k] != y[k] for k in ("type", "description", "is_locked")):
                out.add((group, name))
            elif not _same_value(x["value"], y["value"]):
                out.add((group, name))
    return out


def _file_labels(c3d):
    point = c3d["parameters"]["POINT"]
    labels, k = [], 1
    while (key := "LABELS" if k == 1 else f"LABELS{k}") in point:
        labels += [str(s).strip() for s in point[key]["value"]]
        k += 1
    return labels[: c3d["data"]["points"].shape[1]]


def assert_kept_but_points(a, b):
    """Everything but the point trajectories is as it was: parameters, analogs, header, events."""
    changed = parameter_differences(a, b) - WRITER_BOOKKEEPING
    assert all(group == "POINT" and RELABELED.match(name) for group, name in changed), changed
    np.testing.assert_array_equal(a["data"]["analogs"], b["data"]["analogs"])
    assert a["header"]["analogs"] == b["header"]["analogs"]
    assert a["header"]["events"] == b["header"]["events"]
    for key in ("first_frame", "last_frame", "frame_rate"):
        assert a["header"]["points"][key] == b["header"]["points"][key]


@pytest.mark.real_data
def test_own_labels_give_the_file_back(trial, tmp_path):
    """Labels equal to the file's own reproduce every trajectory, residual and camera mask."""
    capture = read_c3d(trial, on_missing="ignore")
    out = tmp_path / "own.c3d"
    write_labeled_c3d(out, capture, capture.labels)
    a, b = ezc3d.c3d(str(trial)), ezc3d.c3d(str(out))
    assert parameter_differences(a, b) <= WRITER_BOOKKEEPING
    assert a["header"]["points"] == b["header"]["points"]
    np.testing.assert_array_equal(a["data"]["points"], b["data"]["points"])
    for key in ("residuals", "camera_masks"):
        np.testing.assert_array_equal(a["data"]["meta_points"][key], b["data"]["meta_points"][key])
    np.testing.assert_array_equal(a["data"]["analogs"], b["data"]["analogs"])
    assert b["data"]["analogs"].shape[1] > 0  # force plates and EMG were there to keep

    # --rename-unlabeled: the lab's other markers become *N in place, nothing else changes.
    renamed = tmp_path / "renamed.c3d"
    write_labeled_c3d(renamed, capture, capture.labels, rename_unlabeled=True)
    c = ezc3d.c3d(str(renamed))
    assert_kept_but_points(a, c)
    np.testing.assert_array_equal(a["data"]["points"], c["data"]["points"])
    model_names = set(capture.marker_names)
    outputs = set(capture.model_outputs)
    before, after = _file_labels(a), _file_labels(c)
    for old, new in zip(before, after):
        bare = old.rsplit(":", 1)[-1]
        if old in outputs or bare in model_names or UNLABELED.match(bare):
            assert new == old
        else:
            assert UNLABELED.match(new), (old, new)
    assert len(set(after)) == len(after)


def _swap_sides(names):
    """Index map that swaps every left marker with its right twin (LASI <-> RASI)."""
    position = {n: j for j, n in enumerate(names)}
    twin = {"L": "R", "R": "L"}
    return np.array([position.get(twin.get(n[0], "") + n[1:], j) for j, n in enumerate(names)])


def _permuted_labels(capture):
    """The file's labels with left and right swapped, and in every third frame the
    point labeled LTOE left unlabeled and a non-marker point labeled LTOE instead."""
    swap = _swap_sides(capture.marker_names)
    ltoe = capture.marker_names.index("LTOE")
    labels = []
    for f, lab in enumerate(capture.labels):
        new = np.where(lab >= 0, swap[np.maximum(lab, 0)], -1)
        if f % 3 == 0:
            new[new == ltoe] = -1
            others = np.flatnonzero(lab < 0)
            if others.size:
                new[others[f % others.size]] = ltoe
        labels.append(new)
    return labels


def _sorted_points(points, labels, names=None):
    order = np.lexsort(points.T[::-1])
    return points[order], labels[order], None if names is None else [names[i] for i in order]


@pytest.mark.real_data
def test_moved_labels_move_every_point_once_and_keep_the_rest(trial, tmp_path):
    capture = read_c3d(trial, on_missing="ignore")
    labels = _permuted_labels(capture)
    out = tmp_path / "moved.c3d"
    write_labeled_c3d(out, capture, labels)
    a, b = ezc3d.c3d(str(trial)), ezc3d.c3d(str(out))
    assert_kept_but_points(a, b)

    # Model outputs (bones, angles, forces, copies) are where they were, as they were.
    before, after = _file_labels(a), _file_labels(b)
    outputs = [i for i, name in enumerate(before) if name in capture.model_outputs]
    assert outputs and all(after[i] == before[i] for i in outputs)
    np.testing.assert_array_equal(a["data"]["points"][:, outputs], b["data"]["points"][:, outputs])
    np.testing.assert_array_equal(
        a["data"]["meta_points"]["residuals"][:, outputs], b["data"]["meta_points"]["residuals"][:, outputs]
    )

    # Every input point comes back exactly once, with the label given, and a
    # point left unlabeled keeps an identity: the lab's name where the input's
    # trajectory was no model marker, else one new *N per input trajectory.
    back = read_c3d(out, on_missing="ignore")
    model_names = set(capture.marker_names)
    identity = {}
    for f in range(capture.n_frames):
        p0, l0, n0 = _sorted_points(capture.frames[f], labels[f], capture.point_names(f))
        p1, l1, n1 = _sorted_points(back.frames[f], back.labels[f], back.point_names(f))
        np.testing.assert_array_equal(p0, p1)
        np.testing.assert_array_equal(l0, l1)
        for old, new, lab in zip(n0, n1, l0):
            if lab >= 0:
                continue
            if old in model_names:
                assert UNLABELED.match(new), (f, old, new)
                assert identity.setdefault(old, new) == new
            else:
                assert new == old
    assert identity, "the permutation left no model-marker point unlabeled"
    assert len(set(identity.values())) == len(identity)
    # The lab's other names are all kept; the model's markers and the new *N follow them.
    assert set(capture.trajectory_names) <= set(back.trajectory_names)


@pytest.mark.real_data
def test_a_model_marker_the_input_lacks_gets_a_trajectory(gait_gea, tmp_path):
    from sklearn_mocap.markers import get_marker_model

    trial = sorted((Path(gait_gea) / "NP1001").glob("walkNorm_*.c3d"))[0]
    names = list(get_marker_model("helen-hayes").names) + ["XTRA"]
    capture = read_c3d(trial, markers=names, on_missing="ignore")
    assert capture.missing_markers == ("XTRA",)
    labels = []
    for lab in capture.labels:  # the first point no marker of every frame is XTRA now
        lab = lab.copy()
        lab[np.flatnonzero(lab < 0)[0]] = len(names) - 1
        labels.append(lab)
    write_labeled_c3d(tmp_path / "out.c3d", capture, labels)
    back = read_c3d(tmp_path / "out.c3d", markers=names)
    assert back.trajectory_names[-1] == "XTRA" and not back.missing_markers
    assert [len(f) for f in back.frames] == [len(f) for f in capture.frames]
    for f in (0, capture.n_frames // 2, capture.n_frames - 1):
        xtra = capture.frames[f][labels[f] == len(names) - 1]
        np.testing.assert_array_equal(back.marker_arrays[f, -1], xtra[0])
    assert_kept_but_points(ezc3d.c3d(str(trial)), ezc3d.c3d(str(tmp_path / "out.c3d")))


@pytest.mark.real_data
def test_write_back_refuses_what_would_lose_data(gait_mcgill, tmp_path):
    source = sorted((Path(gait_mcgill) / "HC033A" / "Straight").glob("*.c3d"))[0]
    copy = tmp_path / "trial.c3d"
    copy.write_bytes(source.read_bytes())
    capture = read_c3d(copy)
    with pytest.raises(ValueError, match="is the input file"):
        write_labeled_c3d(copy, capture, capture.labels)
    assert copy.read_bytes() == source.read_bytes()
    out = tmp_path / "out.c3d"
    with pytest.raises(ValueError, match="labels"):
        write_labeled_c3d(out, capture, capture.labels[:-1])
    # A capture read with other model outputs than the file gives now.
    lab_name = next(n for n in capture.trajectory_names if n not in capture.marker_names and n[0] != "*")
    other = read_c3d(copy, model_outputs=[lab_name])
    with pytest.raises(ValueError, match="raw clouds are not those"):
        write_labeled_c3d(out, other, other.labels)
    assert not out.exists() and sorted(p.name for p in tmp_path.iterdir()) == ["trial.c3d"]


# --- the command line, end to end ---------------------------------------------------


@pytest.fixture(scope="module")
def cheap_model(gait_mcgill, tmp_path_factory):
    """A labeler fitted in seconds on a tenth of one walk.

    At these limits its ensemble keeps no partial solver and it has no
    completion pass, so it leaves every point unlabeled: the command line's
    file is tested here, the labels' write-back above.
    """
    import joblib

    from sklearn_mocap import MarkerLabeler
    from sklearn_mocap.ensemble import GreedyBottomUp

    walk = sorted((Path(gait_mcgill) / "HC030A" / "Straight").glob("*.c3d"))[0]
    capture = read_c3d(walk)
    labeler = MarkerLabeler(
        complete=False, n_occlusions=1, max_solver_size=2, strategy=GreedyBottomUp(max_candidates=2),
        random_state=0,
    ).fit(capture.frames[::10], capture.labels[::10])
    path = tmp_path_factory.mktemp("writeback") / "cheap.joblib"
    joblib.dump(labeler, path)
    return path


@pytest.mark.real_data
def test_label_command_keeps_the_lab_data_and_numbers_frames_alike(cheap_model, gait_mcgill, tmp_path, capsys):
    from sklearn_mocap.cli import main

    trial = sorted((Path(gait_mcgill) / "HC033A" / "Straight").glob("*.c3d"))[0]
    capture = read_c3d(trial)
    assert capture.first_frame > 1  # this trial starts at frame 128: the numbering is tested
    outputs = {suffix: tmp_path / f"labeled{suffix}" for suffix in (".c3d", ".trc", ".csv")}
    for out in outputs.values():
        assert main(["label", str(cheap_model), str(trial), "-o", str(out)]) == 0
    capsys.readouterr()

    a, b = ezc3d.c3d(str(trial)), ezc3d.c3d(str(outputs[".c3d"]))
    assert_kept_but_points(a, b)
    assert set(a["parameters"]) <= set(b["parameters"])
    assert b["data"]["analogs"].shape == a["data"]["analogs"].shape == (1, 24, 10 * capture.n_frames)
    back = read_c3d(outputs[".c3d"], on_missing="ignore")
    # Every point back once; this labeler labels none, so the file's own LASI... are emptied.
    assert [len(f) for f in back.frames] == [len(f) for f in capture.frames]
    assert not any((lab >= 0).any() for lab in back.labels)
    assert set(capture.marker_names) <= set(back.trajectory_names)
    assert {"LFHD", "C7"} <= set(back.trajectory_names)

    # The same frame numbers in the three outputs: the input's.
    assert back.first_frame == capture.first_frame
    assert read_trc(outputs[".trc"]).first_frame == capture.first_frame
    table = read_table(outputs[".csv"], return_table=True)
    assert table["frame"].min() == capture.first_frame
    frames, _ = read_table(outputs[".csv"], first_frame=capture.first_frame, n_frames=capture.n_frames)
    assert [len(f) for f in frames] == [len(f) for f in capture.frames]

    renamed = tmp_path / "renamed.c3d"
    assert main(["label", str(cheap_model), str(trial), "-o", str(renamed), "--rename-unlabeled"]) == 0
    names = read_c3d(renamed, on_missing="ignore").trajectory_names
    assert "LFHD" not in names and all(n in capture.marker_names or UNLABELED.match(n) for n in names)


# --- frame numbers: the same in C3D, TRC and CSV -------------------------------------


def test_c3d_trc_and_table_number_frames_as_the_capture(tmp_path):
    from sklearn_mocap.io import from_table, to_table, write_c3d, write_table, write_trc

    names = ["LASI", "RASI"]
    frames = [np.array([[1.0, 2, 3], [4.0, 5, 6]]), np.empty((0, 3)), np.array([[7.0, 8, 9]])]
    write_c3d(tmp_path / "in.c3d", frames, [[0, 1], [], [-1]], markers=names, first_frame=200)
    capture = read_c3d(tmp_path / "in.c3d", markers=names)
    assert capture.first_frame == 200

    table = to_table(capture)
    assert table["frame"].tolist() == [200, 200, 202] and table.attrs["first_frame"] == 200
    back, labels = from_table(table, markers=names)
    assert [len(f) for f in back] == [2, 0, 1] and labels[0].tolist() == [0, 1]
    assert to_table(capture, first_frame=1)["frame"].tolist() == [1, 1, 3]
    with pytest.raises(ValueError, match="before first_frame=201"):
        from_table(table, markers=names, first_frame=201)
    with pytest.raises(ValueError, match="first_frame must be a whole number"):
        to_table(frames, [[0, 1], [], [-1]], markers=names, first_frame=-1)

    write_table(tmp_path / "out.csv", capture)
    write_trc(tmp_path / "out.trc", capture)
    write_c3d(tmp_path / "out.c3d", capture)
    csv = read_table(tmp_path / "out.csv", markers=names, return_table=True)
    trc = (tmp_path / "out.trc").read_text().splitlines()
    assert csv["frame"].min() == int(trc[6].split("\t")[0]) == read_c3d(tmp_path / "out.c3d", markers=names).first_frame
    assert read_trc(tmp_path / "out.trc", markers=names).first_frame == 200
    back, _ = read_table(tmp_path / "out.csv", markers=names, first_frame=200, n_frames=3)
    assert [len(f) for f in back] == [2, 0, 1]
    # A file does not keep the first frame number: without it, frames 0-199 read back empty.
    assert len(read_table(tmp_path / "out.csv", markers=names)[0]) == 203

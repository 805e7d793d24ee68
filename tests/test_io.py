"""File input/output on synthetic files: C3D, TRC and long tables.

The real-data checks (a real trial through read/write, truncated real files)
live in ``test_load_gait.py``.
"""

import os
import struct
import tempfile

import ezc3d
import numpy as np
import pandas as pd
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from sklearn_mocap.io import (
    C3DReadError,
    Capture,
    TRCReadError,
    from_table,
    read_c3d,
    read_table,
    read_trc,
    to_table,
    write_c3d,
    write_table,
    write_trc,
)
from sklearn_mocap.markers import HELEN_HAYES

NAMES = ["LASI", "RASI", "SACR", "LKNE"]


def _raw_c3d(path, labels, xyz, units="mm", rate=100.0, point_params=None):
    """Write a float C3D straight with ezc3d (independent of write_c3d).

    ``xyz`` is (n_frames, n_trajectories, 3) with NaN for missing samples.
    """
    xyz = np.asarray(xyz, dtype=np.float64)
    n_frames, n_traj, _ = xyz.shape
    c3d = ezc3d.c3d()
    c3d["parameters"]["POINT"]["RATE"]["value"] = [rate]
    c3d["parameters"]["POINT"]["LABELS"]["value"] = list(labels)
    c3d["parameters"]["POINT"]["DESCRIPTIONS"]["value"] = [""] * n_traj
    c3d["parameters"]["POINT"]["UNITS"]["value"] = [units]
    points = np.ones((4, n_traj, n_frames))
    missing = np.isnan(xyz).any(axis=2)
    points[:3] = np.nan_to_num(xyz).transpose(2, 1, 0)
    c3d["data"]["points"] = points
    c3d["data"]["meta_points"] = {
        "residuals": np.where(missing.T, -1.0, 0.5)[None],
        "camera_masks": np.zeros((7, n_traj, n_frames), dtype=bool),
    }
    for name, values in (point_params or {}).items():
        c3d.add_parameter("POINT", name, list(values))
    c3d.write(str(path))
    return path


def _write_int_c3d(path, labels, xyz_int, scale, units="mm", rate=100.0, residual=None):
    """A minimal integer-format (Intel) C3D built byte by byte, as old systems write."""
    n_frames, n_points, _ = xyz_int.shape

    def param(name, type_, dims, data, last=False):
        body = struct.pack("<bB", type_, len(dims)) + bytes(dims) + data + b"\x00"
        offset = 0 if last else 2 + len(body)
        return struct.pack("<bb", len(name), 1) + name.encode() + struct.pack("<h", offset) + body

    width = max(len(s) for s in labels)
    params = b"".join(
        [
            struct.pack("<bb", 5, -1) + b"POINT" + struct.pack("<h", 3) + b"\x00",
            param("USED", 2, [], struct.pack("<h", n_points)),
            param("SCALE", 4, [], struct.pack("<f", scale)),
            param("RATE", 4, [], struct.pack("<f", rate)),
            param("FRAMES", 2, [], struct.pack("<h", n_frames)),
            param("UNITS", -1, [len(units)], units.encode()),
            param("LABELS", -1, [width, n_points], b"".join(s.ljust(width).encode() for s in labels), True),
        ]
    )
    n_blocks = (4 + len(params)) // 512 + 1
    section = (bytes([1, 0x50, n_blocks, 84]) + params).ljust(512 * n_blocks, b"\x00")
    header = struct.pack(
        "<BBHHHHHfHHf", 2, 0x50, n_points, 0, 1, n_frames, 0, scale, 2 + n_blocks, 0, rate
    ).ljust(512, b"\x00")
    res = np.zeros((n_frames, n_points), dtype=np.int16) if residual is None else residual
    rows = np.concatenate([xyz_int.astype("<i2"), res[..., None].astype("<i2")], axis=2)
    with open(path, "wb") as fh:
        fh.write(header + section + rows.tobytes())


def _random_labeled(rng, n_frames=30, n_markers=4, max_extra=4):
    frames, labels = [], []
    for _ in range(n_frames):
        present = np.flatnonzero(rng.random(n_markers) > 0.25)
        n_extra = int(rng.integers(0, max_extra + 1))
        lab = np.concatenate([present, -np.ones(n_extra, dtype=int)])
        rng.shuffle(lab)
        frames.append(rng.normal(0, 800, size=(len(lab), 3)))
        labels.append(lab)
    return frames, labels


def _sorted_rows(points):
    points = np.asarray(points).reshape(-1, 3)
    return points[np.lexsort(points.T[::-1])]


def _f32(a):
    """What a float C3D stores of a float64 array."""
    return np.asarray(a, dtype=np.float32).astype(np.float64)


# ---------------------------------------------------------------------------
# C3D


def test_c3d_round_trip_frames_and_labels(tmp_path):
    rng = np.random.default_rng(0)
    frames, labels = _random_labeled(rng)
    path = tmp_path / "labeled.c3d"
    write_c3d(path, frames, labels, markers=NAMES, rate=120.0, first_frame=37)
    cap = read_c3d(path, markers=NAMES)
    assert cap.n_frames == len(frames)
    assert cap.rate == 120.0 and cap.first_frame == 37
    assert cap.marker_names == tuple(NAMES) and cap.missing_markers == ()
    for i, (pts, lab) in enumerate(zip(frames, labels)):
        expected = np.full((len(NAMES), 3), np.nan)
        expected[lab[lab >= 0]] = pts[lab >= 0]
        # C3D stores float32: compare with the float32 image of the input.
        np.testing.assert_array_equal(cap.marker_arrays[i], _f32(expected))
        got_unlabeled = cap.frames[i][cap.labels[i] == -1]
        np.testing.assert_array_equal(_sorted_rows(got_unlabeled), _sorted_rows(_f32(pts[lab == -1])))
        # Unlabeled points fill the first slots *0, *1, ... of their frame.
        names = sorted(n for n in cap.point_names(i) if n.startswith("*"))
        assert names == sorted(f"*{k}" for k in range(int((lab == -1).sum())))


def test_c3d_round_trip_marker_arrays_with_extra_points(tmp_path):
    rng = np.random.default_rng(1)
    markers = rng.normal(0, 500, size=(5, 15, 3))
    markers[2, 3] = np.nan
    extra = [rng.normal(size=(k, 3)) for k in (0, 2, 1, 0, 3)]
    path = tmp_path / "arrays.c3d"
    write_c3d(path, markers, extra_points=extra)
    cap = read_c3d(path)
    np.testing.assert_array_equal(cap.marker_arrays, _f32(markers))
    assert cap.model is HELEN_HAYES
    for i in range(5):
        np.testing.assert_array_equal(
            _sorted_rows(cap.frames[i][cap.labels[i] == -1]), _sorted_rows(_f32(extra[i]))
        )
    # A capture written again gives the same file content back.
    again = tmp_path / "again.c3d"
    write_c3d(again, cap)
    cap2 = read_c3d(again)
    np.testing.assert_array_equal(cap2.marker_arrays, cap.marker_arrays)
    assert [len(f) for f in cap2.frames] == [len(f) for f in cap.frames]


def test_c3d_more_than_255_trajectories_use_labels2(tmp_path):
    rng = np.random.default_rng(2)
    extra = rng.normal(size=(300, 3)) * 1000
    path = tmp_path / "many.c3d"
    write_c3d(path, [extra], [np.full(300, -1)], markers=NAMES)
    params = ezc3d.c3d(str(path))["parameters"]["POINT"]
    assert len(params["LABELS"]["value"]) == 255 and "LABELS2" in params
    cap = read_c3d(path, markers=NAMES, on_missing="ignore")
    assert len(cap.trajectory_names) == 304
    assert cap.trajectory_names[-1] == "*299"
    np.testing.assert_array_equal(_sorted_rows(cap.frames[0]), _sorted_rows(_f32(extra)))
    assert set(cap.missing_markers) == set()  # the model markers exist, they are just absent
    assert np.isnan(cap.marker_arrays).all()


@pytest.mark.parametrize("units, factor", [("mm", 1.0), ("cm", 10.0), ("m", 1000.0)])
def test_c3d_units_converted_to_mm(tmp_path, units, factor):
    markers = np.array([[[1234.5, -20.25, 900.0], [10.0, 20.0, 30.0]]])
    path = tmp_path / f"units_{units}.c3d"
    write_c3d(path, markers, markers=NAMES[:2], units=units)
    raw = ezc3d.c3d(str(path))
    assert raw["parameters"]["POINT"]["UNITS"]["value"] == [units]
    np.testing.assert_allclose(raw["data"]["points"][:3, 0, 0], markers[0, 0] / factor, rtol=1e-6)
    cap = read_c3d(path, markers=NAMES[:2])
    assert cap.units == units and cap.units_scale == factor
    np.testing.assert_allclose(cap.marker_arrays, markers, rtol=1e-6)


def test_c3d_unknown_units_raise(tmp_path):
    path = _raw_c3d(tmp_path / "inch.c3d", ["LASI"], [[[1.0, 2, 3]]], units="in")
    with pytest.raises(ValueError, match="unknown length unit 'in'"):
        read_c3d(path, markers=["LASI"])
    with pytest.raises(ValueError, match="unknown length unit"):
        write_c3d(tmp_path / "x.c3d", np.zeros((1, 1, 3)), markers=["LASI"], units="ft")


def test_integer_c3d_point_scale_applied_once(tmp_path):
    # ezc3d multiplies integer-stored data by POINT:SCALE; read_c3d must not do it again.
    xyz = (np.arange(18, dtype=np.int16).reshape(2, 3, 3) * 10) + 1
    residual = np.zeros((2, 3), dtype=np.int16)
    residual[1, 2] = -1
    path = tmp_path / "int.c3d"
    _write_int_c3d(path, ["LASI", "RASI", "*0"], xyz, scale=0.5, units="cm", residual=residual)
    cap = read_c3d(path, markers=["LASI", "RASI"])
    np.testing.assert_array_equal(cap.marker_arrays, xyz[:, :2] * 0.5 * 10.0)
    assert [len(f) for f in cap.frames] == [3, 2]  # the negative residual is a missing sample
    # A cut inside the 2-byte-per-value data is caught with the right frame size.
    data = path.read_bytes()
    (tmp_path / "int_cut.c3d").write_bytes(data[:-8])
    with pytest.raises(C3DReadError, match="holds? 1 of the 2 frames"):
        read_c3d(tmp_path / "int_cut.c3d", markers=["LASI", "RASI"])


def test_c3d_zero_point_is_missing(tmp_path):
    xyz = np.array([[[0.0, 0, 0], [5.0, 6, 7]], [[1.0, 0, 0], [np.nan] * 3]])
    path = _raw_c3d(tmp_path / "zeros.c3d", ["LASI", "RASI"], xyz)
    cap = read_c3d(path, markers=["LASI", "RASI"])
    assert np.isnan(cap.marker_arrays[0, 0]).all()  # exact (0, 0, 0): a writer's "missing"
    np.testing.assert_array_equal(cap.marker_arrays[1, 0], [1.0, 0, 0])  # one zero is fine
    assert np.isnan(cap.marker_arrays[1, 1]).all()
    assert [lab.tolist() for lab in cap.labels] == [[1], [0]]


def test_c3d_subject_prefixes(tmp_path):
    xyz = np.arange(4 * 3, dtype=float).reshape(1, 4, 3) + 1
    one = _raw_c3d(tmp_path / "one.c3d", ["Pat:LASI", "Pat:RASI", "*3", "Pat:LTHI"], xyz)
    cap = read_c3d(one, markers=["LASI", "RASI"])
    assert cap.trajectory_names == ("LASI", "RASI", "*3", "LTHI")
    np.testing.assert_array_equal(cap.marker_arrays[0], xyz[0, :2])
    assert cap.labels[0].tolist() == [0, 1, -1, -1]

    two = _raw_c3d(tmp_path / "two.c3d", ["Pat:LASI", "Pat:RASI", "Kim:LASI", "Kim:RASI"], xyz)
    with pytest.raises(ValueError, match=r"'LASI' is stored on 2 trajectories .*subject="):
        read_c3d(two, markers=["LASI", "RASI"])
    cap = read_c3d(two, markers=["LASI", "RASI"], subject="Kim")
    np.testing.assert_array_equal(cap.marker_arrays[0], xyz[0, 2:])
    # The other person's markers are real points of the cloud, not model markers.
    assert cap.labels[0].tolist() == [-1, -1, 0, 1]
    with pytest.raises(ValueError, match="no label has the subject prefix 'Ann'"):
        read_c3d(two, markers=["LASI"], subject="Ann")


def test_c3d_model_outputs_left_out(tmp_path):
    names = [
        "LASI", "RASI",                        # model markers
        "LHipAngles", "LGroundReactionForce",  # listed in POINT:ANGLES / FORCES
        "LFEO", "LFEA", "LFEL", "LFEP",        # Plug-in Gait segment axes
        "PELO", "PELA", "PELL", "PELP", "PEL0",
        "LHJC", "RHJCHarrington",              # joint centres
        "CentreOfMass", "CentreOfMassFloor",
        "LHDF0", "LHDF1", "LHDF2", "LHDF3",    # foot model segment axes
        "LTIB", "LTIB1", "LTIB2", "LTIB3",     # LTIB is a marker, LTIB1-3 are not
        "LMT1", "LMT5",                        # marker pairs, not axes
        "projLKAX", "LArchHeight",             # projection; scalar stored as a point
        "LHE1", "CLAV", "JUG",                 # known OFM output; JUG repeats CLAV
        "*7", "*8",                            # unlabeled trajectories
    ]  # fmt: skip
    rng = np.random.default_rng(3)
    xyz = rng.normal(0, 300, size=(3, len(names), 3))
    xyz[:, names.index("LArchHeight"), :2] = 0.0
    xyz[:, names.index("JUG")] = xyz[:, names.index("CLAV")]
    xyz[1, names.index("*8")] = np.nan
    path = _raw_c3d(
        tmp_path / "outputs.c3d",
        names,
        xyz,
        point_params={"ANGLES": ["LHipAngles"], "FORCES": ["LGroundReactionForce"]},
    )
    cap = read_c3d(path, markers=["LASI", "RASI"])
    assert cap.trajectory_names == ("LASI", "RASI", "LTIB", "LMT1", "LMT5", "CLAV", "*7", "*8")
    reasons = cap.model_outputs
    assert reasons["LHipAngles"] == "parameter POINT:ANGLES"
    assert reasons["LGroundReactionForce"] == "parameter POINT:FORCES"
    assert {reasons[n] for n in ["LFEO", "LFEA", "LFEL", "LFEP", "PEL0"]} == {"segment axes (O/A/L/P)"}
    assert reasons["LHJC"] == reasons["RHJCHarrington"] == "joint centre"
    assert reasons["CentreOfMassFloor"] == "centre of mass"
    assert {reasons[n] for n in ["LHDF0", "LHDF3", "LTIB1", "LTIB3"]} == {"segment axes (1/2/3)"}
    assert reasons["projLKAX"] == "projection"
    assert reasons["LArchHeight"] == "scalar stored as a point"
    assert reasons["LHE1"] == "known model output"
    assert reasons["JUG"] == "copy of CLAV"
    assert [len(f) for f in cap.frames] == [8, 7, 8]
    # A requested marker is read even when a rule would call it a model output.
    cap = read_c3d(path, markers=["LHJC", "JUG"])
    np.testing.assert_array_equal(cap.marker_arrays[:, 1], _f32(xyz[:, names.index("JUG")]))
    assert "CLAV" not in cap.trajectory_names  # now CLAV is the copy
    # And the caller can name more outputs.
    cap = read_c3d(path, markers=["LASI"], model_outputs=["LMT1", "LMT5"])
    assert "LMT1" not in cap.trajectory_names and cap.model_outputs["LMT5"] == "known model output"


def test_c3d_missing_marker(tmp_path):
    path = _raw_c3d(tmp_path / "few.c3d", ["LASI", "RASI"], np.ones((2, 2, 3)))
    with pytest.raises(ValueError, match=r"few\.c3d: the file lacks marker\(s\) SACR, LKNE of marker model"):
        read_c3d(path, markers=NAMES)
    with pytest.raises(ValueError, match="the file has 'LASI' \\(names are case-sensitive\\)"):
        read_c3d(path, markers=["lasi"])
    cap = read_c3d(path, markers=NAMES, on_missing="ignore")
    assert cap.missing_markers == ("SACR", "LKNE")
    assert np.isnan(cap.marker_arrays[:, 2:]).all() and not np.isnan(cap.marker_arrays[:, :2]).any()
    with pytest.raises(ValueError, match="on_missing must be 'raise' or 'ignore'"):
        read_c3d(path, markers=NAMES, on_missing="warn")


def test_c3d_markers_none_takes_all_labeled(tmp_path):
    xyz = np.arange(12, dtype=float).reshape(1, 4, 3) + 1
    path = _raw_c3d(tmp_path / "all.c3d", ["LASI", "*1", "T10", "LHJC"], xyz)
    cap = read_c3d(path, markers=None, vertical_axis="y")
    assert cap.marker_names == ("LASI", "T10") and cap.vertical_axis == "y"
    assert cap.labels[0].tolist() == [0, -1, 1]


def test_unknown_marker_model_and_names(tmp_path):
    path = _raw_c3d(tmp_path / "m.c3d", ["LASI"], np.ones((1, 1, 3)))
    with pytest.raises(ValueError, match="Unknown marker model 'plug-in-gait'"):
        read_c3d(path, markers="plug-in-gait")
    with pytest.raises(ValueError, match="Unknown marker name .*LASIS.* known names: LASI, RASI"):
        write_c3d(tmp_path / "w.c3d", [np.zeros((1, 3))], [["LASIS"]], markers=NAMES)


def test_c3d_not_a_c3d_file(tmp_path):
    short = tmp_path / "notes.c3d"
    short.write_text("these are my notes, not motion capture\n")
    with pytest.raises(C3DReadError, match=r"notes\.c3d: not a C3D file"):
        read_c3d(short)
    long = tmp_path / "long.c3d"
    long.write_text("x,y,z\n" * 500)
    with pytest.raises(C3DReadError, match=r"long\.c3d: not a C3D file: header byte 2"):
        read_c3d(long)
    with pytest.raises(FileNotFoundError, match="No such C3D file"):
        read_c3d(tmp_path / "absent.c3d")
    assert issubclass(C3DReadError, ValueError)


@pytest.mark.parametrize("keep", ["header", "parameters", "data", "all-but-one-byte"])
def test_c3d_truncated_synthetic(tmp_path, keep):
    path = tmp_path / "whole.c3d"
    write_c3d(path, np.random.default_rng(4).normal(size=(20, 4, 3)), markers=NAMES)
    data = path.read_bytes()
    (data_start,) = struct.unpack("<H", data[16:18])
    end_of_data = (data_start - 1) * 512 + 20 * 4 * 4 * 4  # frames x points x (x, y, z, residual) x 4 bytes
    cuts = {"header": 300, "parameters": 700, "data": end_of_data - 1000, "all-but-one-byte": end_of_data - 1}
    n = cuts[keep]
    cut = tmp_path / "cut.c3d"
    cut.write_bytes(data[:n])
    with pytest.raises(C3DReadError, match=r"cut\.c3d: .*(truncated|shorter than)"):
        read_c3d(cut, markers=NAMES)


def test_c3d_write_is_atomic(tmp_path, monkeypatch):
    path = tmp_path / "keep.c3d"
    write_c3d(path, np.ones((2, 4, 3)), markers=NAMES)
    before = path.read_bytes()

    def broken_write(self, target, **kwargs):
        with open(target, "wb") as fh:
            fh.write(b"half a file")
        raise OSError("disk full")

    monkeypatch.setattr(ezc3d.c3d, "write", broken_write)
    with pytest.raises(OSError, match="disk full"):
        write_c3d(path, np.zeros((3, 4, 3)), markers=NAMES)
    assert path.read_bytes() == before
    assert sorted(os.listdir(tmp_path)) == ["keep.c3d"]


def test_c3d_write_argument_errors(tmp_path):
    target = tmp_path / "bad.c3d"
    arrays = np.ones((2, 4, 3))
    with pytest.raises(ValueError, match="rate must be a positive number"):
        write_c3d(target, arrays, markers=NAMES, rate=0)
    with pytest.raises(ValueError, match="first_frame is 1-based"):
        write_c3d(target, arrays, markers=NAMES, first_frame=0)
    with pytest.raises(ValueError, match="hold 4 markers but the marker model has 15"):
        write_c3d(target, arrays)
    with pytest.raises(ValueError, match="extra_points has 1 frames"):
        write_c3d(target, arrays, markers=NAMES, extra_points=[np.zeros((1, 3))])
    with pytest.raises(ValueError, match="clash with unlabeled slot names"):
        write_c3d(target, [np.zeros((2, 3)) + 1], [[0, -1]], markers=["*0", "A"])
    with pytest.raises(ValueError, match="needs at least one frame"):
        write_c3d(target, np.zeros((0, 4, 3)), markers=NAMES)
    with pytest.raises(FileNotFoundError, match="does not exist"):
        write_c3d(tmp_path / "no" / "dir.c3d", arrays, markers=NAMES)
    assert not target.exists()


# ---------------------------------------------------------------------------
# TRC


def test_trc_round_trip_exact(tmp_path):
    rng = np.random.default_rng(5)
    markers = rng.normal(0, 700, size=(12, 4, 3))
    markers[3, 1] = np.nan
    markers[:, 3][rng.random(12) < 0.3] = np.nan
    path = tmp_path / "walk.trc"
    write_trc(path, markers, NAMES, rate=120, first_frame=7)
    cap = read_trc(path, markers=NAMES)
    np.testing.assert_array_equal(cap.marker_arrays, markers)  # shortest repr: exact
    assert cap.rate == 120.0 and cap.first_frame == 7 and cap.units == "mm"
    assert [len(f) for f in cap.frames] == (~np.isnan(markers[:, :, 0])).sum(axis=1).tolist()
    lines = path.read_text().splitlines()
    assert lines[0] == "PathFileType\t4\t(X/Y/Z)\twalk.trc"
    assert lines[2].split("\t") == ["120.0", "120.0", "12", "4", "mm", "120.0", "7", "12"]
    assert lines[4].split("\t")[:5] == ["", "", "X1", "Y1", "Z1"]
    row = lines[6 + 3].split("\t")  # frame 10: RASI is empty fields
    assert row[0] == "10" and row[5:8] == ["", "", ""]
    assert float(row[1]) == pytest.approx(9 / 120)


def test_trc_units_other_markers_and_capture(tmp_path):
    markers = np.array([[[1000.0, 2000, 3000], [10.0, 20, 30], [7.0, 8, 9]]])
    path = tmp_path / "m.trc"
    write_trc(path, markers, ["LASI", "T10", "RASI"], rate=60, units="m")
    assert path.read_text().splitlines()[6].split("\t")[2:5] == ["1.0", "2.0", "3.0"]
    cap = read_trc(path, markers=["LASI", "RASI"])
    np.testing.assert_allclose(cap.marker_arrays[0], markers[0, [0, 2]])
    assert cap.units_scale == 1000.0 and cap.labels[0].tolist() == [0, -1, 1]
    assert cap.point_names(0) == ["LASI", "T10", "RASI"]
    everything = read_trc(path, markers=None)
    assert everything.marker_names == ("LASI", "T10", "RASI")
    out = tmp_path / "again.trc"
    write_trc(out, cap)  # a Capture writes its model markers
    again = read_trc(out, markers=["LASI", "RASI"])
    np.testing.assert_allclose(again.marker_arrays, cap.marker_arrays)
    assert again.rate == 60.0


def test_trc_errors(tmp_path):
    path = tmp_path / "walk.trc"
    write_trc(path, np.ones((5, 2, 3)), ["LASI", "RASI"], rate=100, precision=3)
    text = path.read_text()
    assert "\t1.000\t" in text
    with pytest.raises(ValueError, match=r"walk\.trc: the file lacks marker\(s\) SACR"):
        read_trc(path, markers=["LASI", "SACR"])
    cap = read_trc(path, markers=["LASI", "SACR"], on_missing="ignore")
    assert cap.missing_markers == ("SACR",)

    cut = tmp_path / "cut.trc"
    cut.write_text(text[:-20])  # last line cut short: fields missing
    with pytest.raises(TRCReadError, match=r"cut\.trc: truncated TRC file"):
        read_trc(cut, markers=["LASI", "RASI"])
    cut.write_text("\n".join(text.splitlines()[:-2]) + "\n")  # two frames lost
    with pytest.raises(TRCReadError, match="truncated TRC file: it holds 3 frames but .* NumFrames=5"):
        read_trc(cut, markers=["LASI", "RASI"])
    bad = tmp_path / "bad.trc"
    bad.write_text(text.replace("\t1.000\t", "\tone\t", 1))
    with pytest.raises(TRCReadError, match=r"bad\.trc, line 7: 'one' is not a number"):
        read_trc(bad, markers=["LASI", "RASI"])
    other = tmp_path / "other.trc"
    other.write_text("hello\n" * 10)
    with pytest.raises(TRCReadError, match="not a TRC file"):
        read_trc(other)
    with pytest.raises(ValueError, match="precision must be >= 0"):
        write_trc(tmp_path / "p.trc", np.ones((1, 2, 3)), ["LASI", "RASI"], precision=-1)


# ---------------------------------------------------------------------------
# long tables


@st.composite
def labeled_frames(draw, n_markers=len(NAMES)):
    n_frames = draw(st.integers(0, 6))
    frames, labels = [], []
    for _ in range(n_frames):
        order = draw(st.permutations(range(n_markers)))
        lab = list(order[: draw(st.integers(0, n_markers))]) + [-1] * draw(st.integers(0, 3))
        lab = draw(st.permutations(lab)) if lab else []
        coords = draw(
            arrays(np.float64, (len(lab), 3), elements=st.floats(-1e7, 1e7, allow_nan=False, width=64))
        )
        frames.append(coords)
        labels.append(np.array(lab, dtype=np.int64))
    return frames, labels


def _assert_same(frames, labels, frames2, labels2):
    assert len(frames2) == len(frames) and len(labels2) == len(labels)
    for a, b in zip(frames, frames2):
        np.testing.assert_array_equal(a.reshape(-1, 3), b)
    for a, b in zip(labels, labels2):
        np.testing.assert_array_equal(a, b)


@given(labeled_frames())
def test_table_round_trip(data):
    frames, labels = data
    table = to_table(frames, labels, markers=NAMES)
    assert list(table.columns) == ["frame", "point", "x", "y", "z", "label", "label_index"]
    assert (table["label"] == "").sum() == sum(int((lab == -1).sum()) for lab in labels)
    _assert_same(frames, labels, *from_table(table, markers=NAMES))
    # Row order does not matter: frame and point say where every row goes.
    shuffled = table.sample(frac=1.0, random_state=0)
    _assert_same(frames, labels, *from_table(shuffled, markers=NAMES))


@given(labeled_frames(), st.sampled_from([".csv", ".tsv", ".csv.gz"]))
def test_table_file_round_trip(data, extension):
    frames, labels = data
    with tempfile.TemporaryDirectory() as folder:
        path = os.path.join(folder, "clouds" + extension)
        write_table(path, frames, labels, markers=NAMES)
        assert os.listdir(folder) == ["clouds" + extension]
        _assert_same(frames, labels, *read_table(path, markers=NAMES, n_frames=len(frames)))


def test_table_names_that_look_like_missing(tmp_path):
    names = ["NA", "null", "nan"]
    frames = [np.array([[1.0, 2, 3], [4.0, 5, 6], [7.0, 8, 9], [0.5, 0.5, 0.5]])]
    labels = [np.array([2, 0, -1, 1])]
    path = tmp_path / "t.csv"
    write_table(path, frames, labels, markers=names)
    table = read_table(path, markers=names, return_table=True)
    assert table["label"].tolist() == ["nan", "NA", "", "null"]
    _assert_same(frames, labels, *from_table(table, markers=names))


def test_table_errors(tmp_path):
    table = to_table([np.eye(3)], [[0, 1, -1]], markers=NAMES)
    wrong = table.copy()
    wrong.loc[0, "label"] = "SACR"
    with pytest.raises(ValueError, match="Row 0: label 'SACR' disagrees with label_index 0"):
        from_table(wrong, markers=NAMES)
    by_name = table.drop(columns=["label_index", "point"])
    frames, labels = from_table(by_name, markers=NAMES)
    assert labels[0].tolist() == [0, 1, -1]
    by_name.loc[1, "label"] = "RKNEE"
    with pytest.raises(ValueError, match="Unknown marker name\\(s\\) 'RKNEE'"):
        from_table(by_name, markers=NAMES)
    with pytest.raises(ValueError, match="lacks column\\(s\\) z, label or label_index"):
        from_table(table.drop(columns=["z", "label", "label_index"]), markers=NAMES)
    with pytest.raises(ValueError, match="has frame 0 but n_frames=0"):
        from_table(table, markers=NAMES, n_frames=0)
    with pytest.raises(ValueError, match="unknown table format"):
        write_table(tmp_path / "t.xlsx", [np.eye(3)], [[0, 1, -1]], markers=NAMES)
    # Trailing empty frames: kept by attrs, or by n_frames for a file.
    table = to_table([np.eye(3), np.empty((0, 3))], [[0, 1, -1], []], markers=NAMES)
    assert len(from_table(table, markers=NAMES)[0]) == 2
    write_table(tmp_path / "t.csv", table)
    assert len(read_table(tmp_path / "t.csv", markers=NAMES)[0]) == 1
    assert len(read_table(tmp_path / "t.csv", markers=NAMES, n_frames=2)[0]) == 2


def test_capture_checks_its_parts():
    with pytest.raises(ValueError, match="disagree on the number of frames"):
        Capture(
            marker_arrays=np.zeros((2, 1, 3)),
            model=HELEN_HAYES.subset(["LASI"]),
            frames=[np.zeros((1, 3))],
            labels=[np.zeros(1, dtype=int)],
            trajectory_names=("LASI",),
            point_trajectory=[np.zeros(1, dtype=int)],
            rate=100.0,
            first_frame=1,
            source="",
        )


def test_table_from_capture(tmp_path):
    path = tmp_path / "c.c3d"
    write_c3d(path, [np.array([[1.0, 2, 3], [4.0, 5, 6]])], [[1, -1]], markers=NAMES)
    table = to_table(read_c3d(path, markers=NAMES))
    assert table["label"].tolist() == ["RASI", ""]
    assert table["label_index"].tolist() == [1, -1]
    assert isinstance(table, pd.DataFrame) and table.attrs["n_frames"] == 1

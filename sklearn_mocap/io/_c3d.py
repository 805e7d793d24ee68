"""Read and write C3D files (with ezc3d), telling physical points from model outputs.

A C3D file from a gait lab stores, as "points", both what the cameras saw and
what the biomechanical model computed from it. A labeler must see only the
first kind. :func:`read_c3d` sorts every trajectory into one of three kinds:

model markers
    The trajectories whose name (subject prefix such as ``Subject:`` removed)
    is a marker of the requested model. They fill ``marker_arrays`` and get
    their model index as label. A requested name is never treated as a model
    output, whatever rule below it matches.
other physical points
    Markers of the lab's larger set (upper body, foot model, calibration
    markers of a static trial) and unlabeled trajectories (``*12``: points
    nobody labeled, ghosts or fragments). They stay in the raw clouds with
    label ``-1``.
model outputs
    Left out of the clouds. A trajectory is a model output when (rules checked
    in this order; the first match is recorded in ``Capture.model_outputs``):

    1. ``parameter POINT:<GROUP>``: its name is listed in one of the POINT
       parameters ``ANGLES``, ``FORCES``, ``MOMENTS``, ``POWERS``, ``SCALARS``,
       ``REACTIONS``, ``MODELED_MARKERS`` or any other group named in
       ``POINT:TYPE_GROUPS`` (Vicon lists its outputs there);
    2. ``segment axes (O/A/L/P)``: a 4-character name ending in ``O``, ``A``,
       ``L`` or ``P`` (or ``0``, written for ``O`` in some static trials, e.g.
       ``PEL0``) whose 3-character stem occurs with at least three of the
       endings ``O A L P`` in the file: Plug-in Gait "bones" ``LFEO LFEA LFEL
       LFEP``, ``PELO``…;
    3. ``joint centre``: name ending in ``JC``, optionally followed by the
       method (``LHJC``, ``RAJC``, ``LHJCHarrington``);
    4. ``centre of mass``: name starting with ``CentreOfMass``/``CenterOfMass``;
    5. ``segment axes (1/2/3)``: a name made of a stem of three or more
       characters plus one digit, when the stem occurs with all three digits
       1, 2 and 3 (Oxford Foot Model segments ``LHDF0``–``LHDF3``, ``LTIB1``
       –``LTIB3``). Marker pairs such as ``LMT1``/``LMT5`` do not match;
    6. ``projection``: name starting with ``proj`` (``projLKAX``);
    7. ``scalar stored as a point``: two of its three coordinates are exactly 0
       in every present sample (``LArchHeight``, ``LViconLegLength``);
    8. ``known model output``: one of a short list of Oxford Foot Model outputs
       that no rule above catches (``LHE1``, ``LPROXFF``, ``LD1M0``,
       ``LHFplantar``, ``LHFAnterior`` and their right twins), or a name the
       caller passes in ``model_outputs``;
    9. ``copy of <name>``: exactly the same samples as a trajectory kept as
       physical (``JUG`` = ``CLAV``, ``LHLX0`` = ``LHLX``): one marker gives one
       point, so the copy is dropped (a model marker is always the one kept).

    Names that match no rule are kept as physical points: losing a ghost costs
    less than hiding a real point from the labeler.

Missing samples are NaN (ezc3d turns a negative residual into NaN) or exact
``(0, 0, 0)`` (some writers' convention); both become NaN / no cloud point.
Coordinates are converted to millimetres from ``POINT:UNITS``; ezc3d already
applies ``POINT:SCALE`` to integer-stored files, so it is not applied again.

The file is never rotated: the lab's frame is kept and the model records which
axis is up (z for Vicon gait labs).

:func:`write_labeled_c3d` writes a file read this way back with new labels
and everything else as it was; :func:`write_c3d` writes a new file from
frames and labels alone.
"""

from __future__ import annotations

import functools
import itertools
import os
import re
import struct
from pathlib import Path

import ezc3d
import numpy as np
from ezc3d import ezc3d as _swig

from ..frames import check_frames, check_labels, check_marker_arrays
from ..markers import get_marker_model
from ._capture import (
    _IGNORE_MISSING,
    Capture,
    _atomic_target,
    _check_on_missing,
    _check_output_path,
    _clouds,
    _spell,
    _units_scale,
)

__all__ = ["C3DReadError", "read_c3d", "write_c3d", "write_labeled_c3d"]

_OUTPUT_GROUPS = (
    "ANGLES",
    "FORCES",
    "MOMENTS",
    "POWERS",
    "SCALARS",
    "REACTIONS",
    "MODELED_MARKERS",
)

#: Oxford Foot Model outputs that no naming rule catches. Found in the
#: gait-mcgill files (listed in POINT:MODELED_MARKERS of some of their trials,
#: or documented as OFM outputs).
_KNOWN_OUTPUTS = frozenset(
    side + name
    for side in "LR"
    for name in ("HE1", "PROXFF", "D1M0", "HFplantar", "HFPlantar", "HFAnterior")
)

_UNLABELED = re.compile(r"^\*\d+$")
_JOINT_CENTRE = re.compile(r"JC(?:[A-Z][A-Za-z]*)?$")
_STEM_DIGIT = re.compile(r"^(.{3,})(\d)$")
_C3D_KEY = 0x50
_PROCESSORS = {84: "<", 85: "<", 86: ">"}  # Intel, DEC (little-endian words), MIPS


class C3DReadError(ValueError):
    """A file that cannot be read as a C3D file (not C3D, truncated or corrupt)."""


# ---------------------------------------------------------------------------
# reading


def _check_structure(path: Path, size: int) -> dict:
    """Check the header and the section sizes before ezc3d reads the file.

    ezc3d crashes the interpreter on a file cut inside its parameter section
    and silently reads fewer frames from one cut inside its data, so the sizes
    are checked here first, in Python.
    """
    with open(path, "rb") as fh:
        head = fh.read(512)
        if len(head) < 512:
            raise C3DReadError(
                f"{path}: not a C3D file or truncated: {size} bytes, shorter than the "
                "512-byte C3D header."
            )
        if head[1] != _C3D_KEY:
            raise C3DReadError(
                f"{path}: not a C3D file: header byte 2 is {head[1]}, a C3D file has "
                f"{_C3D_KEY} there."
            )
        param_block = head[0]
        if param_block < 2:
            raise C3DReadError(f"{path}: corrupt C3D header: parameter block number {param_block}.")
        fh.seek((param_block - 1) * 512)
        param_head = fh.read(4)
    if len(param_head) < 4:
        raise C3DReadError(
            f"{path}: truncated C3D file: it ends ({size} bytes) before its parameter section."
        )
    if param_head[3] not in _PROCESSORS:
        raise C3DReadError(
            f"{path}: corrupt C3D file: processor type {param_head[3]} (expected 84, 85 or 86)."
        )
    endian = _PROCESSORS[param_head[3]]
    n_points, analog_per_frame, first, last = struct.unpack(endian + "4H", head[2:10])
    (data_start,) = struct.unpack(endian + "H", head[16:18])
    param_end = (param_block - 1 + param_head[2]) * 512
    data_offset = (data_start - 1) * 512
    if size < max(param_end, data_offset):
        raise C3DReadError(
            f"{path}: truncated C3D file: {size} bytes, but its parameter section runs to "
            f"byte {max(param_end, data_offset)}."
        )
    # Sign of the header's POINT scale (float data when negative). The sign bit
    # is the top bit of the high byte: byte 15 for Intel, 12 for MIPS, and 13
    # for DEC, whose floats keep their sign in the first 16-bit word.
    sign_byte = {84: 15, 85: 13, 86: 12}[param_head[3]]
    raw = {
        "n_points": n_points,
        "analog_per_frame": analog_per_frame,
        "first": first,
        "last": last,
        "data_offset": data_offset,
        "float": bool(head[sign_byte] & 0x80),
    }
    # Check the data size now too when the header can tell: ezc3d is not to be
    # trusted with a file cut short.
    if last >= first and last < 0xFFFF:
        _check_data_size(path, size, raw, last - first + 1, raw["float"])
    return raw


def _check_data_size(path, size, raw, expected, is_float):
    value_bytes = 4 if is_float else 2
    frame_bytes = (4 * raw["n_points"] + raw["analog_per_frame"]) * value_bytes
    needed = raw["data_offset"] + expected * frame_bytes
    if size < needed:
        whole = max(0, (size - raw["data_offset"]) // frame_bytes) if frame_bytes else 0
        raise C3DReadError(
            f"{path}: truncated C3D file: {size} bytes hold {min(whole, expected)} of the "
            f"{expected} frames its header announces ({needed} bytes needed)."
        )


def _param(params, group, name, default=None):
    try:
        return params[group][name]["value"]
    except KeyError:
        return default


def _expected_frames(params, raw) -> int | None:
    """Frame count the file announces (TRIAL fields hold it past 65535 frames)."""
    start = _param(params, "TRIAL", "ACTUAL_START_FIELD")
    end = _param(params, "TRIAL", "ACTUAL_END_FIELD")
    if start is not None and end is not None and len(start) == 2 and len(end) == 2:
        # Two 16-bit words each, low word first; ezc3d may hand them back signed.
        s = (int(start[0]) & 0xFFFF) + ((int(start[1]) & 0xFFFF) << 16)
        e = (int(end[0]) & 0xFFFF) + ((int(end[1]) & 0xFFFF) << 16)
        if e >= s > 0:
            return e - s + 1
    if raw["last"] >= raw["first"] and raw["last"] < 0xFFFF:
        return raw["last"] - raw["first"] + 1
    return None


def _parameter_list(group, name) -> list:
    """Parameter ``name`` of a group followed by ``<name>2``, ``<name>3``… (255 values each at most)."""
    values, k = [], 1
    while (key := name if k == 1 else f"{name}{k}") in group:
        values += [str(v) for v in group[key]["value"]]
        k += 1
    return values


def _point_labels(params) -> list:
    """``POINT:LABELS`` followed by ``LABELS2``, ``LABELS3``…, stripped."""
    return [s.strip() for s in _parameter_list(params["POINT"], "LABELS")]


def _split_prefix(label: str) -> tuple[str, str]:
    """``'Subject:LASI'`` -> ``('Subject', 'LASI')``."""
    if ":" in label:
        prefix, name = label.rsplit(":", 1)
        return prefix.strip(), name.strip()
    return "", label


def _output_groups(params) -> dict:
    """Stripped names listed in the POINT output parameters -> the parameter name."""
    point = params["POINT"]
    groups = list(_OUTPUT_GROUPS)
    type_groups = _param(params, "POINT", "TYPE_GROUPS", [])
    # TYPE_GROUPS alternates parameter name and type name: ANGLES ANGLE FORCES FORCE...
    for g in list(type_groups)[::2]:
        g = str(g).strip()
        if g and g not in groups:
            groups.append(g)
    listed = {}
    for g in groups:
        if g in point and point[g].get("type") == -1:
            for s in point[g]["value"]:
                listed.setdefault(_split_prefix(str(s).strip())[1], f"parameter POINT:{g}")
    return listed


def _classify(names, coords, present, protected, extra_outputs) -> dict:
    """Index of every model-output trajectory -> the rule that recognised it.

    ``names`` are the stripped names, ``coords`` ``(n_frames, n_traj, 3)`` in
    file units with NaN for missing, ``present`` ``(n_frames, n_traj)``.
    ``protected`` holds indices (requested model markers) never classified.
    """
    out = {}
    name_set = set(names)
    digits_of = {}
    for n in names:
        m = _STEM_DIGIT.match(n)
        if m:
            digits_of.setdefault(m.group(1), set()).add(m.group(2))
    for i, n in enumerate(names):
        if i in protected or _UNLABELED.match(n):
            continue
        reason = None
        if len(n) == 4 and n[3] in "OALP0":
            endings = sum(n[:3] + e in name_set for e in "OALP")
            if endings >= 3:
                reason = "segment axes (O/A/L/P)"
        if reason is None and _JOINT_CENTRE.search(n):
            reason = "joint centre"
        if reason is None and n.lower().startswith(("centreofmass", "centerofmass")):
            reason = "centre of mass"
        if reason is None:
            m = _STEM_DIGIT.match(n)
            if m and {"1", "2", "3"} <= digits_of.get(m.group(1), set()):
                reason = "segment axes (1/2/3)"
        if reason is None and n.startswith("proj") and len(n) > 4 and n[4].isupper():
            reason = "projection"
        if reason is None and present[:, i].any():
            zero = coords[present[:, i], i] == 0
            if zero.all(axis=0).sum() >= 2:
                reason = "scalar stored as a point"
        if reason is None and (n in _KNOWN_OUTPUTS or n in extra_outputs):
            reason = "known model output"
        if reason is not None:
            out[i] = reason
    return out


def _drop_copies(names, coords, present, candidates, protected) -> dict:
    """Trajectories that repeat another one exactly: index -> ``'copy of <name>'``."""
    keep_by_key = {}
    out = {}
    # Requested markers first, so that a model marker is the copy that stays.
    order = sorted(candidates, key=lambda i: (i not in protected, i))
    for i in order:
        mask = present[:, i]
        if not mask.any():
            continue
        key = mask.tobytes() + np.where(mask[:, None], coords[:, i], 0.0).tobytes()
        if key in keep_by_key:
            if i not in protected:
                out[i] = f"copy of {names[keep_by_key[key]]}"
        else:
            keep_by_key[key] = i
    return out


def read_c3d(
    path,
    markers="helen-hayes",
    vertical_axis=None,
    *,
    on_missing="raise",
    subject=None,
    model_outputs=(),
) -> Capture:
    """Read a labeled C3D file into marker arrays and raw point clouds.

    Parameters
    ----------
    path : str or path-like
        The C3D file.
    markers : str, sequence of str, MarkerModel or None, default='helen-hayes'
        The marker model whose markers to pick out. ``None`` takes every
        labeled physical trajectory of the file, in file order.
    vertical_axis : {'x', 'y', 'z'}, int or None, default=None
        Overrides the model's vertical axis. The coordinates are never rotated.
    on_missing : {'raise', 'ignore'}, default='raise'
        What to do when the file lacks a model marker entirely: raise a
        ``ValueError`` naming the markers and the file, or keep an all-NaN
        column and list the marker in ``missing_markers``.
    subject : str, optional
        With several subjects in one file (labels ``Name:LASI``), the prefix
        whose markers are the model markers; the other subjects' markers stay
        in the clouds as unlabeled points. Needed only when marker names repeat.
    model_outputs : sequence of str, default=()
        More trajectory names to leave out of the clouds as model outputs.

    Returns
    -------
    capture : Capture
        ``marker_arrays``, raw ``frames`` and ``labels``, trajectory names,
        ``rate``, ``first_frame``, ``missing_markers``, ``units`` and
        ``units_scale``, and the trajectories left out as ``model_outputs``.

    Raises
    ------
    FileNotFoundError
        If ``path`` does not exist.
    C3DReadError
        If the file is not a C3D file, is truncated or cannot be parsed (the
        message names the file and the reason).
    ValueError
        If a model marker is missing (with ``on_missing='raise'``) or appears
        on several trajectories.

    Examples
    --------
    >>> import os, tempfile
    >>> import numpy as np
    >>> from sklearn_mocap.io import read_c3d, write_c3d
    >>> markers = np.array([[[5.0, 0, 0], [100.0, 0, 0]], [[6.0, 0, 0], [np.nan] * 3]])
    >>> path = os.path.join(tempfile.mkdtemp(), "trial.c3d")
    >>> write_c3d(path, markers, markers=["LASI", "RASI"], rate=100.0)
    >>> cap = read_c3d(path, markers=["LASI", "RASI"])
    >>> cap.marker_arrays.shape, [f.shape[0] for f in cap.frames]
    ((2, 2, 3), [2, 1])
    """
    return _read_c3d(path, markers, vertical_axis, on_missing, subject, model_outputs)[0]


def _read_c3d(path, markers, vertical_axis, on_missing, subject, model_outputs):
    """:func:`read_c3d`'s work: ``(capture, c3d, physical, marker_of)``.

    ``c3d`` is the ezc3d object read, ``physical`` the file index of every
    trajectory of ``capture.trajectory_names``, ``marker_of`` the model
    marker index of each of them (``-1`` for none).
    """
    path = Path(os.fspath(path))
    if not path.is_file():
        raise FileNotFoundError(f"No such C3D file: {path}")
    _check_on_missing(on_missing)
    size = path.stat().st_size
    raw = _check_structure(path, size)
    try:
        c3d = ezc3d.c3d(str(path))
    except (OSError, RuntimeError, ValueError) as exc:
        raise C3DReadError(f"{path}: ezc3d cannot read it as C3D: {exc}") from None
    params = c3d["parameters"]
    if "POINT" not in params:
        raise C3DReadError(f"{path}: C3D file without a POINT parameter group.")
    points = c3d["data"]["points"]  # (4, n_traj, n_frames)
    n_traj, n_frames = points.shape[1], points.shape[2]

    scale = _param(params, "POINT", "SCALE", [])
    is_float = float(scale[0]) < 0 if len(scale) else raw["float"]
    expected = _expected_frames(params, raw)
    if expected is not None:
        _check_data_size(path, size, raw, expected, is_float)
        if n_frames < expected:
            raise C3DReadError(
                f"{path}: truncated or corrupt C3D file: ezc3d read {n_frames} of the "
                f"{expected} frames its header announces."
            )

    file_labels = _point_labels(params)
    if len(file_labels) < n_traj:
        raise C3DReadError(
            f"{path}: {n_traj} point trajectories but only {len(file_labels)} names in "
            "POINT:LABELS/LABELS2…."
        )
    file_labels = file_labels[:n_traj]
    prefixes, names = zip(*(_split_prefix(s) for s in file_labels)) if n_traj else ((), ())

    units_value = _param(params, "POINT", "UNITS", [])
    units = str(units_value[0]).strip() if len(units_value) else ""
    units_scale = _units_scale(units, path)
    rate_value = _param(params, "POINT", "RATE", [])
    rate = float(rate_value[0]) if len(rate_value) else float(c3d["header"]["points"]["frame_rate"])

    coords = np.ascontiguousarray(points[:3].transpose(2, 1, 0), dtype=np.float64)
    present = np.isfinite(coords).all(axis=2) & ~(coords == 0).all(axis=2)
    coords[~present] = np.nan

    # Which trajectories are the requested model markers.
    protected = set()
    if subject is not None and subject not in set(prefixes):
        raise ValueError(
            f"{path}: no label has the subject prefix {subject!r}; prefixes in the "
            f"file: {sorted(set(p for p in prefixes if p)) or 'none'}."
        )
    if markers is not None:
        model = get_marker_model(markers, vertical_axis)
        wanted = set(model.names)
        hits = {}
        for i, (p, n) in enumerate(zip(prefixes, names)):
            if n in wanted and (subject is None or p == subject):
                hits.setdefault(n, []).append(i)
        repeated = {n: ix for n, ix in hits.items() if len(ix) > 1}
        if repeated:
            n, ix = next(iter(repeated.items()))
            raise ValueError(
                f"{path}: marker {n!r} is stored on {len(ix)} trajectories "
                f"({', '.join(repr(file_labels[i]) for i in ix)}); {_spell('subject=')} to choose "
                "the subject whose markers to read."
            )
        protected = {ix[0] for ix in hits.values()}

    listed = _output_groups(params)
    excluded = {i: listed[n] for i, n in enumerate(names) if n in listed and i not in protected}
    excluded.update(_classify(names, coords, present, protected | set(excluded), set(model_outputs)))
    rest = [i for i in range(n_traj) if i not in excluded]
    excluded.update(_drop_copies(names, coords, present, rest, protected))
    physical = [i for i in range(n_traj) if i not in excluded]

    if markers is None:
        labeled = [
            i
            for i in physical
            if names[i] and not _UNLABELED.match(names[i]) and (subject is None or prefixes[i] == subject)
        ]
        chosen = [names[i] for i in labeled]
        if len(set(chosen)) != len(chosen):
            dup = next(n for n in chosen if chosen.count(n) > 1)
            raise ValueError(
                f"{path}: marker {dup!r} is stored on several trajectories; {_spell('subject=')} "
                "or an explicit marker list."
            )
        if not chosen:
            raise ValueError(f"{path}: no labeled physical marker to build a model from.")
        model = get_marker_model(chosen, vertical_axis)
        protected = set(labeled)
        hits = {names[i]: [i] for i in labeled}

    missing = tuple(n for n in model.names if n not in hits)
    if missing and on_missing == "raise":
        by_case = {n.lower(): n for n in names}
        near = [f"{by_case[m.lower()]!r}" for m in missing if m.lower() in by_case]
        hint = f"; the file has {', '.join(near)} (names are case-sensitive)" if near else ""
        raise ValueError(
            f"{path}: the file lacks marker(s) {', '.join(missing)} of marker model "
            f"{model.name!r}{hint} ({_spell(_IGNORE_MISSING)} to read it with NaN columns)."
        )

    marker_arrays = np.full((n_frames, model.n_markers, 3), np.nan)
    traj_label = np.full(n_traj, -1, dtype=np.int64)
    for j, n in enumerate(model.names):
        if n in hits:
            marker_arrays[:, j] = coords[:, hits[n][0]]
            traj_label[hits[n][0]] = j
    marker_arrays *= units_scale

    physical = np.asarray(physical, dtype=np.int64)
    traj_names = tuple(names[i] for i in physical)
    sub_coords = coords[:, physical] * units_scale
    sub_present = present[:, physical]
    sub_label = traj_label[physical]
    frames, labels, point_traj = _clouds(sub_coords, sub_present, sub_label)

    capture = Capture(
        marker_arrays=marker_arrays,
        model=model,
        frames=frames,
        labels=labels,
        trajectory_names=traj_names,
        point_trajectory=point_traj,
        rate=rate,
        first_frame=int(c3d["header"]["points"]["first_frame"]) + 1,
        source=str(path),
        missing_markers=missing,
        units=units or "mm",
        units_scale=units_scale,
        model_outputs={file_labels[i]: r for i, r in sorted(excluded.items())},
    )
    return capture, c3d, physical, sub_label


# ---------------------------------------------------------------------------
# writing


def _resolve_write_input(X, labels, markers, extra_points):
    """Bring the three accepted inputs to marker arrays + unlabeled points per frame."""
    if isinstance(X, Capture):
        if labels is not None or extra_points is not None:
            raise ValueError("Pass a Capture alone: its frames and labels are written.")
        model = X.model if markers is None else get_marker_model(markers)
        if model.names != X.model.names:
            raise ValueError(
                f"markers={list(model.names)} differ from the capture's model "
                f"{list(X.model.names)}."
            )
        frames, label_list = X.frames, X.labels
    elif labels is None:
        model = get_marker_model("helen-hayes" if markers is None else markers)
        arrays = check_marker_arrays(X, model.n_markers)
        if extra_points is None:
            extra = [np.empty((0, 3))] * arrays.shape[0]
        else:
            extra = check_frames(extra_points)
            if len(extra) != arrays.shape[0]:
                raise ValueError(
                    f"extra_points has {len(extra)} frames but the marker arrays have "
                    f"{arrays.shape[0]}."
                )
        return model, arrays, extra
    else:
        if extra_points is not None:
            raise ValueError("extra_points goes with marker arrays; with frames, label the extra points -1.")
        model = get_marker_model("helen-hayes" if markers is None else markers)
        frames, mask = check_frames(X, return_mask=True)
        label_list = check_labels(labels, frames, model.n_markers, marker_names=model.names, mask=mask)
    arrays = np.full((len(frames), model.n_markers, 3), np.nan)
    extra = []
    for i, (pts, lab) in enumerate(zip(frames, label_list)):
        is_marker = lab >= 0
        arrays[i, lab[is_marker]] = pts[is_marker]
        extra.append(pts[~is_marker])
    return model, arrays, extra


def write_c3d(
    path,
    X,
    labels=None,
    markers=None,
    *,
    extra_points=None,
    rate=None,
    first_frame=None,
    units="mm",
):
    """Write a labeled C3D file: one trajectory per model marker plus unlabeled points.

    Accepts what a labeler produces (frames and labels), marker arrays (with
    optional extra unlabeled points) or a :class:`Capture`. Points labeled
    ``-1`` are packed, frame by frame, into trajectories named ``*0``, ``*1``,
    … (the first free slots), so no point is lost; which unlabeled point
    belongs to which trajectory over time is not kept. To label a C3D file
    and keep everything else it holds (analog channels, events, model
    outputs, the lab's names), use :func:`write_labeled_c3d`.

    Coordinates are stored as 32-bit floats (C3D's float format), so a value
    comes back with a relative error below 6e-8 (about 1e-4 mm at 2 m); data
    read from a float C3D in mm comes back exactly. Absent markers are written
    with residual -1 (what readers take for "missing"); a point exactly at
    ``(0, 0, 0)`` reads back as missing, the zero convention of some writers.
    The file is written to
    a temporary file in the same folder, read back (its frame and point
    counts checked: ezc3d does not raise on a full disk) and moved into place,
    so an error raises :class:`OSError` and never leaves a half-written file.

    Parameters
    ----------
    path : str or path-like
        Target ``.c3d`` file; overwritten if it exists.
    X : list of ndarray of shape (n_points, 3), ndarray or Capture
        Frames (with ``labels``), marker arrays ``(n_frames, n_markers, 3)``
        with NaN for absent markers (without ``labels``), or a Capture.
    labels : list of array-like, optional
        Marker index (or name) of every point of every frame, ``-1`` for an
        unlabeled point. Given: ``X`` are frames; omitted: marker arrays.
    markers : str, sequence of str or MarkerModel, optional
        The marker model; defaults to the capture's model, else
        ``'helen-hayes'``.
    extra_points : list of array-like of shape (n_extra, 3), optional
        Unlabeled points per frame to write beside marker arrays.
    rate : float, optional
        Frame rate in Hz (default: the capture's, else 100).
    first_frame : int, optional
        1-based number of the first frame (default: the capture's, else 1).
    units : {'mm', 'cm', 'm'}, default='mm'
        Unit to store; the input is in millimetres and is converted.

    Examples
    --------
    >>> import os, tempfile
    >>> import numpy as np
    >>> from sklearn_mocap.io import read_c3d, write_c3d
    >>> frames = [np.array([[0.0, 5, 0], [10.0, 0, 0], [50.0, 50, 50]])]
    >>> path = os.path.join(tempfile.mkdtemp(), "labeled.c3d")
    >>> write_c3d(path, frames, [[1, 0, -1]], markers=["LASI", "RASI"])
    >>> cap = read_c3d(path, markers=["LASI", "RASI"])
    >>> cap.marker_arrays[0].tolist(), cap.trajectory_names
    ([[10.0, 0.0, 0.0], [0.0, 5.0, 0.0]], ('LASI', 'RASI', '*0'))
    """
    model, arrays, extra = _resolve_write_input(X, labels, markers, extra_points)
    if isinstance(X, Capture):
        rate = X.rate if rate is None else rate
        first_frame = X.first_frame if first_frame is None else first_frame
    rate = 100.0 if rate is None else float(rate)
    first_frame = 1 if first_frame is None else int(first_frame)
    if not np.isfinite(rate) or rate <= 0:
        raise ValueError(f"rate must be a positive number of frames per second; got {rate}.")
    if first_frame < 1:
        raise ValueError(f"first_frame is 1-based and must be >= 1; got {first_frame}.")
    scale = 1.0 / _units_scale(units, "write_c3d")
    if str(units).strip() == "":
        raise ValueError("units must be 'mm', 'cm' or 'm'.")

    n_frames, n_markers = arrays.shape[0], arrays.shape[1]
    if n_frames == 0:
        raise ValueError("Nothing to write: a C3D file needs at least one frame.")
    n_slots = max((len(e) for e in extra), default=0)
    slot_names = [f"*{k}" for k in range(n_slots)]
    clash = set(slot_names) & set(model.names)
    if clash:
        raise ValueError(f"Model marker names {sorted(clash)} clash with unlabeled slot names.")
    n_traj = n_markers + n_slots
    xyz = np.full((n_frames, n_traj, 3), np.nan)
    xyz[:, :n_markers] = arrays
    for i, e in enumerate(extra):
        xyz[i, n_markers : n_markers + len(e)] = e
    absent = np.isnan(xyz).any(axis=2)

    data = np.ones((4, n_traj, n_frames))
    data[:3] = (xyz * scale).transpose(2, 1, 0)
    data[:3, absent.T] = 0.0  # the residual says "missing"; keep the numbers plain
    residuals = np.where(absent.T, -1.0, 0.0)[None]

    c3d = ezc3d.c3d()
    c3d["parameters"]["POINT"]["RATE"]["value"] = [rate]
    c3d["parameters"]["POINT"]["LABELS"]["value"] = list(model.names) + slot_names
    c3d["parameters"]["POINT"]["DESCRIPTIONS"]["value"] = [""] * n_traj
    c3d["parameters"]["POINT"]["UNITS"]["value"] = [str(units).strip()]
    c3d["header"]["points"]["first_frame"] = first_frame - 1
    c3d["data"]["points"] = data
    c3d["data"]["meta_points"] = {
        "residuals": residuals,
        "camera_masks": np.zeros((7, n_traj, n_frames), dtype=bool),
    }
    c3d.add_parameter("MANUFACTURER", "SOFTWARE", ["sklearn-mocap"])
    target = Path(os.fspath(path))
    check = functools.partial(_check_written_c3d, n_frames=n_frames, n_points=n_traj, target=target)
    with _atomic_target(target, suffix=".c3d", verify=check) as tmp:
        c3d.write(str(tmp))


def _check_written_c3d(path, n_frames, n_points, target, n_analog_samples=None):
    """Raise :class:`OSError` unless the C3D file at ``path`` holds ``n_frames`` frames of ``n_points`` points.

    ``n_analog_samples``, where given, is the number of analog samples per
    channel the file must hold too (a labeled copy keeps the input's analogs).

    ezc3d's ``write`` does not raise on an I/O error (a full disk): it leaves
    a file cut short. The sizes are checked first, in Python, because ezc3d
    crashes on a file cut inside its parameter section; then ezc3d reads it
    back. Every C3D writer calls this on its temporary file, through
    ``_atomic_target(..., verify=...)``.
    """
    path = Path(path)
    size = path.stat().st_size
    try:
        raw = _check_structure(path, size)
        _check_data_size(path, size, raw, n_frames, raw["float"])
        data = ezc3d.c3d(str(path))["data"]
        points = data["points"]
    except (C3DReadError, OSError, RuntimeError, ValueError) as exc:
        raise OSError(
            f"Cannot write {target}: the file written is incomplete (is the disk full?): "
            f"{str(exc).removeprefix(f'{path}: ').rstrip('.')}; nothing was changed."
        ) from None
    if points.shape[1:] != (n_points, n_frames):
        raise OSError(
            f"Cannot write {target}: the file written reads back with {points.shape[2]} frames of "
            f"{points.shape[1]} points instead of {n_frames} of {n_points} (is the disk full?); "
            "nothing was changed."
        )
    if n_analog_samples is not None and data["analogs"].shape[2] != n_analog_samples:
        raise OSError(
            f"Cannot write {target}: the file written reads back with {data['analogs'].shape[2]} analog "
            f"samples instead of {n_analog_samples} (is the disk full?); nothing was changed."
        )


# ---------------------------------------------------------------------------
# writing the input file back with new labels

#: POINT parameters a labeled copy writes anew (with ``LABELS2``…, ``DESCRIPTIONS2``…).
_RELABELED = re.compile(r"^(USED|FRAMES|LABELS\d*|DESCRIPTIONS\d*)$")
_NAMES_PER_PARAMETER = 255  # C3D's limit; more names go to LABELS2, LABELS3…


def _output_trajectories(file_labels, physical, marker_of, needs_slot, model, rename_unlabeled):
    """Names of the output trajectories and where each input point goes.

    Returns ``names`` (output order: the input's trajectories in place, then
    the model markers the input lacks, then new unlabeled trajectories),
    ``kept`` (whether a slot keeps its input trajectory's description),
    ``marker_slot`` (slot of every model marker) and ``unlabeled_slot`` (slot
    of the unlabeled points of every physical trajectory).
    """
    names = list(file_labels)
    kept = [True] * len(names)
    stripped = [_split_prefix(s) for s in file_labels]
    numbers = [int(n[1:]) for _, n in stripped if _UNLABELED.match(n)]
    new_number = itertools.count(max(numbers, default=-1) + 1)
    # New model-marker trajectories get the subject prefix the lab's named ones share.
    prefixes = {stripped[t][0] for t in physical if not _UNLABELED.match(stripped[t][1])}
    prefix = f"{next(iter(prefixes))}:" if len(prefixes) == 1 and "" not in prefixes else ""

    def new_slot(name):
        names.append(name)
        kept.append(False)
        return len(names) - 1

    marker_slot = np.empty(model.n_markers, dtype=np.int64)
    for j, name in enumerate(model.names):
        hit = np.flatnonzero(marker_of == j)
        marker_slot[j] = physical[hit[0]] if hit.size else new_slot(prefix + name)
    unlabeled_slot = np.full(len(physical), -1, dtype=np.int64)
    for k, t in enumerate(physical):
        if marker_of[k] >= 0:
            # The input named it after a model marker: what the labeler leaves
            # unlabeled of it must leave that name too.
            if needs_slot[k]:
                unlabeled_slot[k] = new_slot(f"*{next(new_number)}")
        else:
            unlabeled_slot[k] = t
            if rename_unlabeled and not _UNLABELED.match(stripped[t][1]):
                names[t] = f"*{next(new_number)}"
                kept[t] = False
    return names, kept, marker_slot, unlabeled_slot


def _relabeled_data(c3d, capture, physical, marker_of, labels, model, rename_unlabeled):
    """The output's trajectory names, descriptions, points, residuals and camera masks."""
    file_labels = _point_labels(c3d["parameters"])[: c3d["data"]["points"].shape[1]]
    sizes = [len(f) for f in capture.frames]
    frame = np.repeat(np.arange(len(sizes)), sizes)
    source = np.concatenate(capture.point_trajectory) if sizes else np.empty(0, dtype=np.int64)
    label = np.concatenate(labels) if sizes else np.empty(0, dtype=np.int64)
    needs_slot = np.zeros(len(physical), dtype=bool)
    needs_slot[source[(label < 0) & (marker_of[source] >= 0)]] = True
    names, kept, marker_slot, unlabeled_slot = _output_trajectories(
        file_labels, physical, marker_of, needs_slot, model, rename_unlabeled
    )
    target = np.where(label >= 0, marker_slot[np.maximum(label, 0)], unlabeled_slot[source])
    source = physical[source]

    points = c3d["data"]["points"]
    residuals = c3d["data"]["meta_points"]["residuals"]
    masks = c3d["data"]["meta_points"]["camera_masks"]
    n_in, n_out = points.shape[1], len(names)
    grow = ((0, 0), (0, n_out - n_in), (0, 0))
    out_points = np.pad(points, grow)
    out_residuals = np.pad(residuals, grow)
    out_masks = np.pad(masks, grow)
    # Every marker trajectory starts empty, written missing as the input writes
    # it: NaN with residual -1 (a negative residual), else (0, 0, 0).
    cleared = np.concatenate([physical, np.arange(n_in, n_out)]).astype(np.int64)
    negative = (residuals[0, physical] < 0).any() if physical.size else True
    out_points[:3, cleared] = np.nan if negative else 0.0
    out_points[3, cleared] = 1.0
    out_residuals[0, cleared] = -1.0 if negative else 0.0
    out_masks[:, cleared] = False
    out_points[:, target, frame] = points[:, source, frame]
    out_residuals[:, target, frame] = residuals[:, source, frame]
    out_masks[:, target, frame] = masks[:, source, frame]

    descriptions = _parameter_list(c3d["parameters"]["POINT"], "DESCRIPTIONS")
    descriptions = [
        descriptions[i] if i < n_in and kept[i] and i < len(descriptions) else "" for i in range(n_out)
    ]
    return names, descriptions, out_points, out_residuals, out_masks


def _strings_parameter(name, values):
    parameter = _swig.Parameter(name)
    parameter.set(_swig.VecString(list(values)))
    return parameter


def _write_like(c3d, path, names, descriptions, points, residuals, masks):
    """Write ``c3d``'s every parameter, analog channel and header field with new point data.

    Parameters are copied as ezc3d read them (type, value, description,
    lock), except the POINT parameters that name the points
    (:data:`_RELABELED`), which are written from ``names`` and ``descriptions``.
    ezc3d records its own version in a group ``EZC3D`` and lays the file out
    anew (``POINT:DATA_START``).
    """
    read = c3d.c3d_swig.parameters()
    new = _swig.c3d()
    new.header().firstFrame(c3d["header"]["points"]["first_frame"])
    new.point(_swig.VecString(names))
    for name in _parameter_list(c3d["parameters"]["ANALOG"], "LABELS"):
        new.analog(name)
    for gi in range(read.nbGroups()):
        group = read.group(gi)
        for pj in range(group.nbParameters()):
            parameter = group.parameter(pj)
            if not (group.name() == "POINT" and _RELABELED.match(parameter.name())):
                new.parameter(group.name(), parameter)
        new.setGroupMetadata(group.name(), group.description(), group.isLocked())
    point, read_point = new.parameters().group("POINT"), read.group("POINT")
    if read_point.isParameter("DESCRIPTIONS"):
        for k in range(0, max(len(descriptions), 1), _NAMES_PER_PARAMETER):
            key = "DESCRIPTIONS" if k == 0 else f"DESCRIPTIONS{k // _NAMES_PER_PARAMETER + 1}"
            new.parameter("POINT", _strings_parameter(key, descriptions[k : k + _NAMES_PER_PARAMETER]))
    added = []
    for pj in range(point.nbParameters()):
        parameter = point.parameter(pj)
        if read_point.isParameter(parameter.name()):
            was = read_point.parameter(parameter.name())
            parameter.description(was.description())
            if was.isLocked():
                parameter.lock()
            else:
                parameter.unlock()
        elif re.fullmatch(r"UNITS\d+", parameter.name()):
            added.append(parameter.name())  # ezc3d adds UNITS2… beyond 255 points
    for name in added:
        point.remove(name)
    new.import_numpy_data(points, residuals, masks, c3d["data"]["analogs"], c3d["data"]["rotations"])
    new.write(str(path), _swig.WriteOptions())


def write_labeled_c3d(
    path,
    source,
    labels,
    *,
    markers=None,
    rename_unlabeled=False,
    subject=None,
    model_outputs=(),
    overwrite=False,
):
    """Write a C3D file back with new labels: only what labeling changes differs.

    ``source`` is read as :func:`read_c3d` reads it and ``labels`` label its
    raw clouds (``Capture.frames``), as a labeler's ``predict`` returns them.
    The output is the input file with its marker trajectories relabeled:

    * a point labeled as a model marker moves, in its frame, into the
      trajectory of that marker (the input's trajectory of that name, or a new
      one after the input's trajectories, with the lab's subject prefix);
    * a point left unlabeled stays in its input trajectory when that one is
      not named after a model marker: under the lab's own name (``LFHD``,
      ``C7``) or its unlabeled name (``*12``). A point of a trajectory named
      after a model marker (the input's ``LASI``) that the labeler leaves
      unlabeled goes to a new unlabeled trajectory ``*N``, one per input
      trajectory, so its frames stay together;
    * every other point (model outputs: Plug-in Gait bones, joint centres,
      angles, forces… and copies, see :func:`read_c3d`), every group and
      parameter, every analog channel (force plates, EMG, at their rate) and
      event is written as it was.

    Every input point comes back exactly once, with its residual and camera
    mask. A marker trajectory's missing samples are written as the input
    writes them (NaN with residual -1, or ``(0, 0, 0)``). The POINT
    parameters that name points (``LABELS``, ``LABELS2``…, ``DESCRIPTIONS``…,
    ``USED``, ``FRAMES``) are written anew; the descriptions of the input's
    trajectories that keep their name are kept. The file is written to a
    temporary file beside ``path``, read back and checked, then moved into
    place.

    Parameters
    ----------
    path : str or path-like
        The ``.c3d`` file to write; overwritten if it exists, but never the
        input file itself.
    source : str, path-like or Capture
        The input C3D file, or the :class:`Capture` :func:`read_c3d` read from
        it (its clouds must be those the file gives now).
    labels : list of array-like of shape (n_points,)
        Marker index (or name) of every point of every raw cloud, ``-1`` for
        a point labeled no model marker.
    markers : str, sequence of str or MarkerModel, optional
        The marker model the labels refer to; defaults to the capture's model,
        else ``'helen-hayes'``.
    rename_unlabeled : bool, default=False
        Rename the lab's named trajectories that the model does not hold
        (``LFHD``, foot-model markers) to unlabeled names ``*N``: the output
        then names the model markers only, as a labeler sees the file. By
        default they keep the lab's names.
    subject, model_outputs
        As for :func:`read_c3d`, to read ``source`` as it was read for
        labeling.
    overwrite : bool, default=False
        Allow ``path`` to be the input file itself. Off by default so that a
        slip of the output name cannot replace a capture; when on, the input
        is read whole before the labeled copy replaces it atomically.

    Raises
    ------
    ValueError
        If ``labels`` do not fit the file's raw clouds, a ``Capture`` is not
        the file's current content, or ``path`` is the input file and
        ``overwrite`` is off.

    Examples
    --------
    >>> import os, tempfile
    >>> import numpy as np
    >>> from sklearn_mocap.io import read_c3d, write_c3d, write_labeled_c3d
    >>> folder = tempfile.mkdtemp()
    >>> frames = [np.array([[0.0, 5, 0], [10.0, 0, 0], [50.0, 50, 50]])]
    >>> write_c3d(os.path.join(folder, "in.c3d"), frames, [[-1, 0, -1]], markers=["LASI", "RASI"])
    >>> cap = read_c3d(os.path.join(folder, "in.c3d"), markers=["LASI", "RASI"])
    >>> cap.trajectory_names, [lab.tolist() for lab in cap.labels]
    (('LASI', 'RASI', '*0', '*1'), [[0, -1, -1]])
    >>> out = os.path.join(folder, "out.c3d")
    >>> write_labeled_c3d(out, cap, [[-1, 1, -1]])  # LASI's point is no marker, *0's is RASI
    >>> back = read_c3d(out, markers=["LASI", "RASI"])
    >>> back.trajectory_names, back.point_names(0), back.frames[0].tolist()
    (('LASI', 'RASI', '*0', '*1', '*2'), ['RASI', '*1', '*2'], [[0.0, 5.0, 0.0], [50.0, 50.0, 50.0], [10.0, 0.0, 0.0]])
    """
    if isinstance(source, Capture):
        model = source.model if markers is None else get_marker_model(markers)
        if model.names != source.model.names:
            raise ValueError(
                f"markers={list(model.names)} differ from the capture's model {list(source.model.names)}."
            )
        given, source_path = source, source.source
    else:
        model = get_marker_model("helen-hayes" if markers is None else markers)
        given, source_path = None, source
    capture, c3d, physical, marker_of = _read_c3d(source_path, model, None, "ignore", subject, model_outputs)
    if given is not None and (
        given.trajectory_names != capture.trajectory_names
        or [len(t) for t in given.point_trajectory] != [len(t) for t in capture.point_trajectory]
    ):
        raise ValueError(
            f"{source_path}: the capture's raw clouds are not those the file gives now (read with "
            "other subject= or model_outputs=, or the file changed); pass them here as when reading."
        )
    labels = check_labels(labels, capture.frames, model.n_markers, marker_names=model.names)
    target = _check_output_path(path, inputs=[source_path], overwrite=overwrite)
    names, descriptions, points, residuals, masks = _relabeled_data(
        c3d, capture, physical, marker_of, labels, model, rename_unlabeled
    )
    check = functools.partial(
        _check_written_c3d,
        n_frames=points.shape[2],
        n_points=len(names),
        target=target,
        n_analog_samples=c3d["data"]["analogs"].shape[2],
    )
    with _atomic_target(target, suffix=".c3d", verify=check) as tmp:
        _write_like(c3d, tmp, names, descriptions, points, residuals, masks)

"""Read and write TRC files, the tab-separated marker format of OpenSim.

Layout (tab-separated; ``<tab><tab><tab>`` after a name leaves room for its Y
and Z columns)::

    PathFileType  4  (X/Y/Z)  trial.trc
    DataRate  CameraRate  NumFrames  NumMarkers  Units  OrigDataRate  OrigDataStartFrame  OrigNumFrames
    100  100  255  15  mm  100  1  255
    Frame#  Time  LASI      RASI      ...
                  X1 Y1 Z1  X2 Y2 Z2  ...
    <blank line>
    1  0.0  x  y  z  ...

A missing marker has empty fields. A TRC file holds named marker trajectories
only: unlabeled points have no place in it. ``Frame#`` numbers the frames as
the capture does (``Capture.first_frame`` and on: a C3D's first frame number),
the numbers the C3D and CSV outputs of the same capture carry.
"""

from __future__ import annotations

import functools
import math
import os
from pathlib import Path

import numpy as np

from ..frames import check_marker_arrays
from ..markers import get_marker_model
from ._capture import _IGNORE_MISSING, Capture, _atomic_target, _check_on_missing, _check_written_size, _clouds, _spell, _units_scale

__all__ = ["TRCReadError", "read_trc", "write_trc"]

_HEADER_KEYS = (
    "DataRate",
    "CameraRate",
    "NumFrames",
    "NumMarkers",
    "Units",
    "OrigDataRate",
    "OrigDataStartFrame",
    "OrigNumFrames",
)


class TRCReadError(ValueError):
    """A file that cannot be read as a TRC file (bad header, truncated, bad number)."""


def _fields(line: str) -> list:
    return line.rstrip("\r\n").split("\t")


def _number(text: str, path, line_no: int) -> float:
    text = text.strip()
    if text == "":
        return math.nan
    try:
        return float(text)
    except ValueError:
        raise TRCReadError(f"{path}, line {line_no}: {text!r} is not a number.") from None


def read_trc(path, markers="helen-hayes", vertical_axis=None, *, on_missing="raise") -> Capture:
    """Read a TRC marker file into a :class:`Capture`.

    Parameters
    ----------
    path : str or path-like
        The ``.trc`` file.
    markers : str, sequence of str, MarkerModel or None, default='helen-hayes'
        The marker model; the file's other markers become unlabeled cloud
        points. ``None`` takes all markers of the file in file order.
    vertical_axis : {'x', 'y', 'z'}, int or None, default=None
        Overrides the model's vertical axis (OpenSim files are usually y-up);
        coordinates are never rotated.
    on_missing : {'raise', 'ignore'}, default='raise'
        A model marker the file lacks: raise a ``ValueError`` naming it, or
        keep an all-NaN column and list it in ``missing_markers``.

    Returns
    -------
    capture : Capture
        The clouds hold the markers present in each frame, in file order.

    Raises
    ------
    TRCReadError
        On a malformed or truncated file (the message names file and line).

    Examples
    --------
    >>> import os, tempfile
    >>> import numpy as np
    >>> from sklearn_mocap.io import read_trc, write_trc
    >>> path = os.path.join(tempfile.mkdtemp(), "walk.trc")
    >>> write_trc(path, np.array([[[1.0, 2, 3], [np.nan] * 3]]), ["LASI", "RASI"], rate=60)
    >>> cap = read_trc(path, markers=["LASI", "RASI"])
    >>> cap.rate, cap.marker_arrays[0, 0].tolist(), cap.labels[0].tolist()
    (60.0, [1.0, 2.0, 3.0], [0])
    """
    path = Path(os.fspath(path))
    if not path.is_file():
        raise FileNotFoundError(f"No such TRC file: {path}")
    _check_on_missing(on_missing)
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise TRCReadError(f"{path}: not a TRC file (not text: {exc.reason}).") from None
    lines = text.splitlines()
    if len(lines) < 5 or not lines[0].startswith("PathFileType"):
        raise TRCReadError(f"{path}: not a TRC file: it does not start with a PathFileType line.")
    keys = lines[1].split()
    values = lines[2].split()
    if keys[: len(_HEADER_KEYS)] != list(_HEADER_KEYS) or len(values) < len(_HEADER_KEYS):
        raise TRCReadError(
            f"{path}, lines 2-3: expected the header keys {' '.join(_HEADER_KEYS)} and their values."
        )
    header = dict(zip(keys, values))
    try:
        rate = float(header["DataRate"])
        n_frames = int(header["NumFrames"])
        n_markers = int(header["NumMarkers"])
    except ValueError:
        raise TRCReadError(f"{path}, line 3: DataRate, NumFrames or NumMarkers is not a number.") from None
    units = header["Units"]
    units_scale = _units_scale(units, path)

    name_fields = _fields(lines[3])
    if len(name_fields) < 2 or name_fields[0].strip() != "Frame#":
        raise TRCReadError(f"{path}, line 4: expected 'Frame#', 'Time' and the marker names.")
    names = [f.strip() for f in name_fields[2:] if f.strip()]
    names = [n.rsplit(":", 1)[-1].strip() for n in names]  # drop subject prefixes
    if len(names) != n_markers:
        raise TRCReadError(
            f"{path}, line 4: {len(names)} marker names but NumMarkers is {n_markers}."
        )

    width = 2 + 3 * n_markers
    rows, frame_numbers = [], []
    for line_no, line in enumerate(lines[5:], start=6):
        if not line.strip():
            continue
        fields = _fields(line)
        if len(fields) > width and any(f.strip() for f in fields[width:]):
            raise TRCReadError(
                f"{path}, line {line_no}: {len(fields)} fields, more than the {width} of "
                f"Frame#, Time and {n_markers} markers."
            )
        fields = fields[:width] + [""] * (width - len(fields))
        number = _number(fields[0], path, line_no)
        if not math.isfinite(number):
            raise TRCReadError(f"{path}, line {line_no}: missing frame number.")
        frame_numbers.append(int(number))
        rows.append([_number(v, path, line_no) for v in fields[2:]])
    if not text.endswith(("\n", "\r")) and rows and len(_fields(lines[-1])) < width:
        raise TRCReadError(f"{path}: truncated TRC file: its last line is cut short.")
    if len(rows) != n_frames:
        raise TRCReadError(
            f"{path}: {'truncated TRC file: ' if len(rows) < n_frames else ''}it holds "
            f"{len(rows)} frames but its header announces NumFrames={n_frames}."
        )

    coords = np.asarray(rows, dtype=np.float64).reshape(n_frames, n_markers, 3) * units_scale
    partial = np.isnan(coords).any(axis=2) & ~np.isnan(coords).all(axis=2)
    if partial.any():
        f, m = np.argwhere(partial)[0]
        raise TRCReadError(
            f"{path}: marker {names[m]!r} of frame {frame_numbers[f]} has some but not all "
            "coordinates empty."
        )
    present = ~np.isnan(coords).any(axis=2)

    model = get_marker_model(names if markers is None else markers, vertical_axis)
    position = {}
    for i, n in enumerate(names):
        if n in set(model.names) and n in position:
            raise ValueError(f"{path}: marker {n!r} appears twice in the header.")
        position.setdefault(n, i)
    missing = tuple(n for n in model.names if n not in position)
    if missing and on_missing == "raise":
        raise ValueError(
            f"{path}: the file lacks marker(s) {', '.join(missing)} of marker model "
            f"{model.name!r} ({_spell(_IGNORE_MISSING)} to read it with NaN columns)."
        )
    column_label = np.full(n_markers, -1, dtype=np.int64)
    marker_arrays = np.full((n_frames, model.n_markers, 3), np.nan)
    for j, n in enumerate(model.names):
        if n in position:
            column_label[position[n]] = j
            marker_arrays[:, j] = coords[:, position[n]]
    frames, labels, point_traj = _clouds(coords, present, column_label)
    return Capture(
        marker_arrays=marker_arrays,
        model=model,
        frames=frames,
        labels=labels,
        trajectory_names=tuple(names),
        point_trajectory=point_traj,
        rate=rate,
        first_frame=frame_numbers[0] if frame_numbers else 1,
        source=str(path),
        missing_markers=missing,
        units=units,
        units_scale=units_scale,
    )


def write_trc(
    path,
    X,
    markers=None,
    rate=None,
    *,
    units="mm",
    first_frame=None,
    precision=None,
):
    """Write marker arrays (or a :class:`Capture`'s model markers) to a TRC file.

    Parameters
    ----------
    path : str or path-like
        Target file; overwritten atomically (temporary file, its size checked,
        then rename): a failed write raises :class:`OSError` and changes nothing.
    X : ndarray of shape (n_frames, n_markers, 3) or Capture
        Marker arrays in millimetres with NaN rows for absent markers. From a
        Capture only the model markers are written: TRC has no room for
        unlabeled points.
    markers : str, sequence of str or MarkerModel, optional
        Marker names, in the order of the arrays' second axis (default: the
        capture's model, else ``'helen-hayes'``).
    rate : float, optional
        Frame rate in Hz (default: the capture's, else 100).
    units : {'mm', 'cm', 'm'}, default='mm'
        Unit to write; coordinates are converted from millimetres.
    first_frame : int, optional
        Number of the first frame, written in the ``Frame#`` column (default:
        the capture's, else 1). Time is ``(frame - 1) / rate``.
    precision : int, optional
        Decimals to write. ``None`` writes the shortest text that reads back
        to the same float64, so the round trip is exact.

    Examples
    --------
    >>> import os, tempfile
    >>> import numpy as np
    >>> from sklearn_mocap.io import write_trc
    >>> path = os.path.join(tempfile.mkdtemp(), "walk.trc")
    >>> write_trc(path, np.zeros((3, 2, 3)), ["LASI", "RASI"], rate=100, precision=2)
    >>> Path(path).read_text().splitlines()[3].split("\\t")
    ['Frame#', 'Time', 'LASI', '', '', 'RASI', '', '']
    """
    if isinstance(X, Capture):
        model = X.model if markers is None else get_marker_model(markers)
        if model.names != X.model.names:
            raise ValueError(
                f"markers={list(model.names)} differ from the capture's model {list(X.model.names)}."
            )
        arrays = X.marker_arrays
        rate = X.rate if rate is None else rate
        first_frame = X.first_frame if first_frame is None else first_frame
    else:
        model = get_marker_model("helen-hayes" if markers is None else markers)
        arrays = X
    arrays = check_marker_arrays(arrays, model.n_markers)
    rate = 100.0 if rate is None else float(rate)
    first_frame = 1 if first_frame is None else int(first_frame)
    if not math.isfinite(rate) or rate <= 0:
        raise ValueError(f"rate must be a positive number of frames per second; got {rate}.")
    if str(units).strip() == "":
        raise ValueError("units must be 'mm', 'cm' or 'm'.")
    scale = 1.0 / _units_scale(units, "write_trc")
    for n in model.names:
        if "\t" in n or "\n" in n:
            raise ValueError(f"Marker name {n!r} contains a tab or a newline.")
    if precision is None:
        fmt = repr
    else:
        precision = int(precision)
        if precision < 0:
            raise ValueError(f"precision must be >= 0 or None; got {precision}.")
        fmt = f"{{:.{precision}f}}".format

    n_frames, n_markers = arrays.shape[0], arrays.shape[1]
    values = arrays * scale
    absent = np.isnan(values[:, :, 0])
    target = Path(os.fspath(path))
    lines = [
        f"PathFileType\t4\t(X/Y/Z)\t{target.name}",
        "\t".join(_HEADER_KEYS),
        "\t".join(
            [fmt(rate), fmt(rate), str(n_frames), str(n_markers), str(units).strip()]
            + [fmt(rate), str(first_frame), str(n_frames)]
        ),
        "\t".join(["Frame#", "Time"] + [f"{n}\t\t" for n in model.names]),
        "\t".join(["", ""] + [f"X{k}\tY{k}\tZ{k}" for k in range(1, n_markers + 1)]),
        "",
    ]
    for i in range(n_frames):
        frame_no = first_frame + i
        cells = [str(frame_no), fmt((frame_no - 1) / rate)]
        row = values[i].tolist()
        for j in range(n_markers):
            cells.extend(("", "", "") if absent[i, j] else (fmt(v) for v in row[j]))
        lines.append("\t".join(cells))
    data = ("\n".join(lines) + "\n").encode("utf-8")
    check = functools.partial(_check_written_size, expected=len(data), target=target)
    with _atomic_target(target, verify=check) as tmp:
        with open(tmp, "xb") as fh:
            fh.write(data)

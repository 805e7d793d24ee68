"""Long tables: one row per point, for pandas, spreadsheets and CSV files.

Columns:

``frame`` (int64)
    Number of the frame: ``first_frame`` plus its index. A table of a
    :class:`Capture` numbers frames as its file does (``Capture.first_frame``,
    the C3D's first frame, 1-based, or the TRC's first ``Frame#``), so the
    frame numbers of a CSV agree with those of the C3D and TRC files of the
    same capture; a table of plain frames numbers them from 0.
``point`` (int64)
    Position of the point inside its frame, from 0; keeps the cloud order.
``x``, ``y``, ``z`` (float64)
    Coordinates.
``label`` (str)
    Marker name, or ``''`` (the empty string) for a point that is no model
    marker.
``label_index`` (int64)
    Marker index in the model, ``-1`` for no marker. Redundant with ``label``
    on purpose: the integers survive a change of marker model names, the names
    survive a reordering of the model; :func:`from_table` checks that both agree.

An empty frame has no row. To bring back trailing empty frames,
:func:`to_table` records the number of frames in ``DataFrame.attrs['n_frames']``
and :func:`from_table` / :func:`read_table` take ``n_frames=``; without either,
the frames run up to the largest ``frame`` value. The first frame number is in
``DataFrame.attrs['first_frame']``; a file does not keep it, so
:func:`read_table` takes ``first_frame=`` (default 0: a table of a capture
whose first frame is 128 then reads back with 128 empty frames before it).
"""

from __future__ import annotations

import functools
import os
from pathlib import Path

import numpy as np
import pandas as pd

from ..frames import check_frames, check_labels
from ..markers import get_marker_model
from ._capture import Capture, _atomic_target, _spell

__all__ = ["from_table", "read_table", "to_table", "write_table"]

_COLUMNS = ["frame", "point", "x", "y", "z", "label", "label_index"]
_SEPARATORS = {".csv": ",", ".tsv": "\t"}


def to_table(frames, labels=None, markers="helen-hayes", first_frame=None) -> pd.DataFrame:
    """Frames and labels as a long DataFrame, one row per point.

    Parameters
    ----------
    frames : list of array-like of shape (n_points, 3), padded ndarray, or Capture
        The clouds. A Capture brings its own labels and model.
    labels : list of array-like, optional
        Marker index or name of every point, ``-1`` for none. Required unless
        ``frames`` is a Capture.
    markers : str, sequence of str or MarkerModel, default='helen-hayes'
        The marker model the labels refer to (ignored for a Capture).
    first_frame : int, optional
        Number of the first frame in column ``frame``. Defaults to the
        capture's ``first_frame`` (the numbering of its file), else 0.

    Returns
    -------
    table : DataFrame
        Columns ``frame, point, x, y, z, label, label_index``;
        ``table.attrs['n_frames']`` holds the number of frames,
        ``table.attrs['first_frame']`` the first frame number.

    Examples
    --------
    >>> import numpy as np
    >>> from sklearn_mocap.io import to_table
    >>> frames = [np.array([[0.0, 1, 2], [3.0, 4, 5]]), np.empty((0, 3))]
    >>> table = to_table(frames, [[1, -1], []], markers=["LASI", "RASI"])
    >>> table[["frame", "point", "label", "label_index"]].to_dict("list")
    {'frame': [0, 0], 'point': [0, 1], 'label': ['RASI', ''], 'label_index': [1, -1]}
    >>> table.attrs["n_frames"]
    2
    >>> to_table(frames, [[1, -1], []], markers=["LASI", "RASI"], first_frame=128)["frame"].tolist()
    [128, 128]
    """
    if isinstance(frames, Capture):
        if labels is not None:
            raise ValueError("Pass a Capture alone: it brings its own labels.")
        model = frames.model
        first_frame = frames.first_frame if first_frame is None else first_frame
        frames, labels = frames.frames, frames.labels
    else:
        model = get_marker_model(markers)
    first_frame = _check_first_frame(0 if first_frame is None else first_frame)
    frames, mask = check_frames(frames, return_mask=True)
    labels = check_labels(labels, frames, model.n_markers, marker_names=model.names, mask=mask)
    sizes = np.array([len(f) for f in frames], dtype=np.int64)
    points = np.vstack(frames) if frames else np.empty((0, 3))
    label_index = np.concatenate(labels) if labels else np.empty(0, dtype=np.int64)
    names = np.array(list(model.names) + [""], dtype=object)
    table = pd.DataFrame(
        {
            "frame": np.repeat(np.arange(len(frames), dtype=np.int64) + first_frame, sizes),
            "point": np.concatenate([np.arange(s, dtype=np.int64) for s in sizes])
            if len(sizes)
            else np.empty(0, dtype=np.int64),
            "x": points[:, 0],
            "y": points[:, 1],
            "z": points[:, 2],
            # index -1 picks the trailing "" of ``names``.
            "label": pd.array(names[label_index].tolist(), dtype=str),
            "label_index": label_index.astype(np.int64),
        }
    )
    table.attrs["n_frames"] = len(frames)
    table.attrs["first_frame"] = first_frame
    return table


def _check_first_frame(first_frame) -> int:
    if isinstance(first_frame, bool) or not isinstance(first_frame, (int, np.integer)) or first_frame < 0:
        raise ValueError(f"first_frame must be a whole number >= 0; got {first_frame!r}.")
    return int(first_frame)


def from_table(table, markers="helen-hayes", n_frames=None, first_frame=None):
    """Frames and labels back from a long table (inverse of :func:`to_table`).

    Parameters
    ----------
    table : DataFrame
        Needs ``frame, x, y, z`` and ``label_index`` or ``label``; ``point``
        orders the points of a frame (row order otherwise).
    markers : str, sequence of str or MarkerModel, default='helen-hayes'
        The marker model the labels refer to.
    n_frames : int, optional
        Number of frames; defaults to ``table.attrs['n_frames']``, else up to
        the largest ``frame``.
    first_frame : int, optional
        Number of the first frame (the row of frame ``first_frame`` goes to
        the first frame returned); defaults to ``table.attrs['first_frame']``,
        else 0.

    Returns
    -------
    frames : list of ndarray of shape (n_points, 3)
    labels : list of ndarray of shape (n_points,), dtype int64

    Examples
    --------
    >>> import numpy as np
    >>> from sklearn_mocap.io import from_table, to_table
    >>> table = to_table([np.eye(3)], [[0, -1, 1]], markers=["LASI", "RASI"])
    >>> frames, labels = from_table(table, markers=["LASI", "RASI"])
    >>> labels[0].tolist()
    [0, -1, 1]
    """
    return _from_table(table, get_marker_model(markers), n_frames, first_frame)


#: Empty frames a table may imply beyond its rows (a frame index far past the rows
#: would otherwise allocate that many frames: a corrupt or hostile file).
_MAX_EMPTY_FRAMES = 1_000_000


def _row(where, row) -> str:
    """``'trial.csv, line 12'`` for a file (its header is line 1), ``'Row 10'`` (the position) for a DataFrame."""
    return f"{where[:-2]}, line {row + 2}" if where else f"Row {row}"


def _numbers(table, column, where, integer=False) -> np.ndarray:
    """Column ``column`` as numbers; an error names the row and column of the first cell that is not one."""
    values = table[column]
    if values.dtype.kind in "iu" or (values.dtype.kind == "f" and not integer):
        return values.to_numpy()
    numeric = pd.to_numeric(values, errors="coerce").to_numpy(dtype=np.float64)
    if integer:
        bad = ~np.isfinite(numeric) | (numeric != np.round(numeric))
    else:  # a text column: what does not parse is NaN (infinities are check_frames' to refuse)
        bad = np.isnan(numeric)
    if bad.any():
        row = int(np.flatnonzero(bad)[0])
        text = str(values.iloc[row])
        what = "an empty cell" if text.strip() == "" else f"{text!r}"
        kind = "a whole number" if integer else "a number"
        raise ValueError(f"{_row(where, row)}, column {column!r}: {what}, expected {kind}.")
    return numeric.astype(np.int64) if integer else numeric


def _from_table(table, model, n_frames, first_frame=None, source=""):
    """:func:`from_table` with the model resolved; ``source`` (a file name) prefixes the messages."""
    where = f"{source}: " if source else ""
    if not isinstance(table, pd.DataFrame):
        raise ValueError(f"Expected a pandas DataFrame; got {type(table).__name__}.")
    columns = set(table.columns)
    lacking = [c for c in ("frame", "x", "y", "z") if c not in columns]
    if not {"label", "label_index"} & columns:
        lacking.append("label or label_index")
    if lacking:
        raise ValueError(
            f"{where}The table lacks column(s) {', '.join(lacking)}; it has "
            f"{', '.join(map(str, table.columns))}."
        )
    frame = _numbers(table, "frame", where, integer=True).astype(np.int64)
    if frame.size and frame.min() < 0:
        row = int(np.argmax(frame < 0))
        raise ValueError(f"{_row(where, row)}, column 'frame': {frame[row]}; frames are numbered from 0.")
    if first_frame is None:
        first_frame = table.attrs.get("first_frame", 0)
    first_frame = _check_first_frame(first_frame)
    if frame.size and frame.min() < first_frame:
        row = int(np.argmin(frame))
        raise ValueError(f"{_row(where, row)}, column 'frame': {frame[row]}, before first_frame={first_frame}.")
    frame = frame - first_frame
    if n_frames is None:
        n_frames = table.attrs.get("n_frames", int(frame.max()) + 1 if frame.size else 0)
        if n_frames > len(table) + _MAX_EMPTY_FRAMES:
            row = int(np.argmax(frame))
            hint = _spell("n_frames=")
            raise ValueError(
                f"{_row(where, row)} has frame {frame[row]}, but the table has {len(table)} rows: "
                f"more than {_MAX_EMPTY_FRAMES:,} empty frames would be made; a corrupt file?"
                + (f" ({hint} to read that many frames.)" if hint else "")
            )
    n_frames = int(n_frames)
    if frame.size and frame.max() >= n_frames:
        raise ValueError(
            f"{where}The table has frame {int(frame.max()) + first_frame} but n_frames={n_frames} "
            f"from first_frame={first_frame}."
        )

    n = model.n_markers
    if "label_index" in table.columns:
        index = _numbers(table, "label_index", where, integer=True)
        if index.size and (index.min() < -1 or index.max() >= n):
            raise ValueError(f"{where}Column 'label_index' must hold integers in -1..{n - 1}.")
        index = index.astype(np.int64)
        if "label" in table.columns:
            names = np.array(list(model.names) + [""], dtype=object)
            given = table["label"].fillna("").astype(str).to_numpy(dtype=object)
            bad = np.flatnonzero(names[index] != given)
            if bad.size:
                row = bad[0]
                raise ValueError(
                    f"{_row(where, row)}: label {given[row]!r} disagrees with label_index "
                    f"{index[row]} ({names[index[row]]!r} in this model)."
                )
    else:
        position = {name: j for j, name in enumerate(model.names)}
        position[""] = -1
        given = table["label"].fillna("").astype(str).tolist()
        unknown = sorted({g for g in given if g not in position})
        if unknown:
            raise ValueError(
                f"{where}Unknown marker name(s) {', '.join(map(repr, unknown))} in column 'label'; "
                f"known names: {', '.join(model.names)}."
            )
        index = np.array([position[g] for g in given], dtype=np.int64)

    point = _numbers(table, "point", where, integer=True) if "point" in table.columns else None
    order_keys = (point, frame) if point is not None else (frame,)
    order = np.lexsort(order_keys)
    xyz = np.column_stack([_numbers(table, c, where) for c in "xyz"]).astype(np.float64)[order] if len(table) else np.empty((0, 3))
    index, frame = index[order], frame[order]
    offsets = np.zeros(n_frames + 1, dtype=np.int64)
    np.cumsum(np.bincount(frame, minlength=n_frames), out=offsets[1:])
    frames = [np.ascontiguousarray(xyz[offsets[i] : offsets[i + 1]]) for i in range(n_frames)]
    labels = [index[offsets[i] : offsets[i + 1]].copy() for i in range(n_frames)]
    frames = check_frames(frames)
    check_labels(labels, frames, n, marker_names=model.names)
    return frames, labels


def _separator(path: Path) -> str:
    suffixes = [s.lower() for s in path.suffixes]
    if suffixes and suffixes[-1] in (".gz", ".bz2", ".xz", ".zip", ".zst"):
        suffixes = suffixes[:-1]  # pandas (de)compresses by extension
    if not suffixes or suffixes[-1] not in _SEPARATORS:
        raise ValueError(
            f"{path}: unknown table format; use a .csv or .tsv name (optionally "
            "compressed: .csv.gz)."
        )
    return _SEPARATORS[suffixes[-1]]


def write_table(path, frames, labels=None, markers="helen-hayes", first_frame=None):
    """Write frames and labels as a long table, CSV or TSV by the file's extension.

    Floats are written in their shortest exact form, so :func:`read_table`
    gets the same float64 values back. The write is atomic: a temporary
    file, read back (its rows counted), then renamed over ``path``; a failed
    write raises :class:`OSError` and leaves an existing file as it was.

    Parameters
    ----------
    path : str or path-like
        ``.csv`` or ``.tsv`` (``.gz`` and other pandas compressions allowed).
    frames, labels, markers, first_frame
        As for :func:`to_table`; ``frames`` may be a DataFrame from it.

    Examples
    --------
    >>> import os, tempfile
    >>> import numpy as np
    >>> from sklearn_mocap.io import read_table, write_table
    >>> path = os.path.join(tempfile.mkdtemp(), "clouds.csv")
    >>> write_table(path, [np.array([[0.1, 0.2, 0.3]])], [[-1]], markers=["LASI"])
    >>> frames, labels = read_table(path, markers=["LASI"])
    >>> frames[0].tolist(), labels[0].tolist()
    ([[0.1, 0.2, 0.3]], [-1])
    """
    path = Path(os.fspath(path))
    sep = _separator(path)
    table = frames if isinstance(frames, pd.DataFrame) else to_table(frames, labels, markers, first_frame)
    suffix = "".join(path.suffixes[-2:]) if len(path.suffixes) > 1 else path.suffix
    check = functools.partial(_check_written_table, sep=sep, n_rows=len(table), target=path)
    with _atomic_target(path, suffix=suffix, verify=check) as tmp:
        table.to_csv(tmp, sep=sep, index=False)


def _check_written_table(path, sep, n_rows, target):
    """Raise :class:`OSError` unless the table written at ``path`` reads back with ``n_rows`` rows."""
    try:
        back = len(pd.read_csv(path, sep=sep, usecols=[0], keep_default_na=False, dtype=str))
    except (OSError, ValueError, EOFError, pd.errors.ParserError) as exc:
        raise OSError(f"Cannot write {target}: the file written does not read back ({exc}).") from None
    if back != n_rows:
        raise OSError(
            f"Cannot write {target}: the file written reads back with {back} of its {n_rows} rows "
            "(is the disk full?); nothing was changed."
        )


def read_table(path, markers="helen-hayes", n_frames=None, *, first_frame=0, return_table=False):
    """Read a long table written by :func:`write_table` back into frames and labels.

    Parameters
    ----------
    path : str or path-like
        ``.csv`` or ``.tsv`` file (optionally compressed).
    markers : str, sequence of str or MarkerModel, default='helen-hayes'
    n_frames : int, optional
        Number of frames, to bring back trailing empty frames (a table has no
        row for an empty frame).
    first_frame : int, default=0
        Number of the first frame (a file does not record it): the
        ``first_frame`` the table was written with, e.g. the capture's.
    return_table : bool, default=False
        Return the DataFrame instead of ``(frames, labels)``.

    Returns
    -------
    frames, labels : lists, or table : DataFrame
    """
    model = get_marker_model(markers)
    table, path = _read_table_file(path)
    if return_table:
        return table
    return _from_table(table, model, n_frames, first_frame, source=path)


def _read_table_file(path):
    """The table of a CSV/TSV file, as written; ``(table, path)``."""
    path = Path(os.fspath(path))
    sep = _separator(path)
    table = pd.read_csv(
        path,
        sep=sep,
        # Marker names such as "NA" must stay strings, and "" means "unlabeled".
        keep_default_na=False,
        dtype={"label": str},
    )
    return table, path

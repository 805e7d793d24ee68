"""The data model: frames, labels, marker arrays and their CSR form.

Everything in sklearn-mocap reads and writes these four shapes, and every
estimator validates its input with :func:`check_frames` / :func:`check_labels`.

frame
    An ``(n_points, 3)`` float array: the unlabeled 3-D points of one instant,
    in any order. ``n_points`` varies from frame to frame and may be 0.
frames (``X``)
    Either a list of frames, or a 3-D array ``(n_frames, max_points, 3)`` in
    which all-NaN rows are padding. Both index and slice along the first axis,
    so scikit-learn's splitters (``GroupKFold``), ``cross_val_score`` and
    ``GridSearchCV`` split them like any ``X``.
labels (``y``)
    For every point of every frame, the index of the model marker it is, or
    ``-1`` for a point that is no model marker (ghost, fragment, other marker
    set). A list of 1-D integer arrays (one per frame), or a 2-D array aligned
    with a padded ``X`` (entries at padding rows are ignored). Marker names
    (strings) are accepted where a marker model is known. A marker appears at
    most once per frame.
marker arrays
    ``(n_frames, n_markers, 3)`` float arrays in model order with NaN rows for
    absent (occluded) markers: the labeled view, what a labeled C3D holds.
CSR frames
    ``points (N, 3)`` and ``offsets (n_frames + 1,)``: frame ``i`` is
    ``points[offsets[i]:offsets[i + 1]]``. This is what numba kernels take.

Conversions: :func:`markers_to_frames` shuffles the points of marker arrays
into frames with labels (plus any extra unlabeled points), and
:func:`frames_to_markers` goes back, returning the unlabeled points beside the
marker arrays so that no point is lost.
"""

from __future__ import annotations

import numbers

import numpy as np
from sklearn.utils import check_random_state

__all__ = [
    "check_frames",
    "check_labels",
    "check_marker_arrays",
    "frames_to_csr",
    "csr_to_frames",
    "frames_to_markers",
    "markers_to_frames",
    "pad_frames",
]


def _as_float_points(frame, index: int, ensure_finite: bool) -> np.ndarray:
    try:
        arr = np.asarray(frame, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"Frame {index} cannot be read as numbers: {exc}.") from None
    if arr.ndim == 1 and arr.size == 0:
        arr = arr.reshape(0, 3)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ValueError(
            f"Frame {index} must have shape (n_points, 3); got shape {arr.shape}."
        )
    if ensure_finite and not np.isfinite(arr).all():
        bad = int(np.flatnonzero(~np.isfinite(arr).all(axis=1))[0])
        raise ValueError(
            f"Frame {index} has a non-finite coordinate (NaN or inf) at point {bad}; "
            "frames hold only present points (pad a 3-D array with all-NaN rows instead)."
        )
    return np.ascontiguousarray(arr)


def check_frames(X, *, ensure_finite: bool = True, return_mask: bool = False):
    """Validate frames and return them as a list of ``(n_points, 3)`` float64 arrays.

    Parameters
    ----------
    X : list of array-like of shape (n_points, 3) or ndarray of shape (n_frames, max_points, 3)
        The frames. In the 3-D form, rows that are all NaN are padding and are
        dropped; a row with some but not all coordinates NaN is an error.
    ensure_finite : bool, default=True
        Raise on NaN or infinite coordinates (other than padding rows).
    return_mask : bool, default=False
        Also return, for the 3-D form, the boolean mask ``(n_frames, max_points)``
        of rows that are real points (``None`` for a list).

    Returns
    -------
    frames : list of ndarray of shape (n_points, 3)
        C-contiguous float64 arrays; an empty frame has shape ``(0, 3)``.
    mask : ndarray of shape (n_frames, max_points) or None
        Only when ``return_mask=True``.

    Examples
    --------
    >>> import numpy as np
    >>> from sklearn_mocap.frames import check_frames
    >>> padded = np.full((2, 3, 3), np.nan)
    >>> padded[0, :2] = [[0, 0, 0], [1, 0, 0]]
    >>> [f.shape for f in check_frames(padded)]
    [(2, 3), (0, 3)]
    """
    if isinstance(X, (str, bytes)) or X is None:
        raise ValueError(f"Expected frames (a list of (n_points, 3) arrays), got {type(X).__name__}.")
    if hasattr(X, "columns") and hasattr(X, "iloc"):
        # Iterating a DataFrame gives its column names, which would be read as frames.
        raise ValueError(
            f"Expected frames (a list of (n_points, 3) arrays), got a {type(X).__name__} with columns "
            f"{', '.join(map(str, list(X.columns)[:8]))}. A long table, one row per point with frame, x, "
            "y, z columns, is read into frames and labels by sklearn_mocap.io.from_table (read_table "
            "for a file); one frame's points go in as table[['x', 'y', 'z']].to_numpy()."
        )
    if isinstance(X, np.ndarray) and X.dtype != object:
        if X.ndim != 3 or X.shape[2] != 3:
            raise ValueError(
                "Frames as one array must have shape (n_frames, max_points, 3) with "
                f"all-NaN padding rows; got shape {X.shape}."
            )
        arr = np.asarray(X, dtype=np.float64)
        nan = np.isnan(arr)
        padding = nan.all(axis=2)
        partial = nan.any(axis=2) & ~padding
        if partial.any():
            f, p = np.argwhere(partial)[0]
            raise ValueError(
                f"Frame {f} point {p} has some but not all coordinates NaN; padding rows "
                "must be all NaN."
            )
        if ensure_finite and np.isinf(arr).any():
            f, p = np.argwhere(np.isinf(arr).any(axis=2))[0]
            raise ValueError(f"Frame {f} has an infinite coordinate at point {p}.")
        mask = ~padding
        frames = [np.ascontiguousarray(arr[i][mask[i]]) for i in range(arr.shape[0])]
        return (frames, mask) if return_mask else frames
    try:
        items = list(X)
    except TypeError:
        raise ValueError(
            f"Expected frames (a list of (n_points, 3) arrays), got {type(X).__name__}."
        ) from None
    frames = [_as_float_points(f, i, ensure_finite) for i, f in enumerate(items)]
    return (frames, None) if return_mask else frames


def _label_array(labels_i, index: int, marker_names) -> np.ndarray:
    arr = np.asarray(labels_i)
    if arr.ndim != 1:
        arr = arr.reshape(-1) if arr.ndim == 0 else arr
    if arr.ndim != 1:
        raise ValueError(f"Labels of frame {index} must be 1-D; got shape {arr.shape}.")
    if arr.dtype.kind in "USO" and arr.size:
        if marker_names is None:
            raise ValueError(
                f"Labels of frame {index} are strings but no marker model is given to "
                "read marker names."
            )
        position = {n: j for j, n in enumerate(marker_names)}
        out = np.empty(arr.size, dtype=np.int64)
        for k, value in enumerate(arr):
            if isinstance(value, numbers.Integral):
                out[k] = int(value)
            elif value is None or value in ("", "-1", "unlabeled"):
                out[k] = -1
            elif value in position:
                out[k] = position[value]
            else:
                raise ValueError(
                    f"Unknown marker name {str(value)!r} in labels of frame {index}; known "
                    f"names: {', '.join(marker_names)}."
                )
        return out
    if arr.size and arr.dtype.kind == "f":
        if not np.all(np.isfinite(arr)) or not np.all(arr == np.round(arr)):
            raise ValueError(f"Labels of frame {index} must be whole numbers.")
    if arr.size and arr.dtype.kind not in "iuf":
        raise ValueError(f"Labels of frame {index} must be integers; got dtype {arr.dtype}.")
    return arr.astype(np.int64)


def check_labels(y, frames, n_markers: int, *, marker_names=None, mask=None):
    """Validate per-point labels against validated frames.

    Parameters
    ----------
    y : list of array-like or ndarray of shape (n_frames, max_points)
        Marker index (or marker name) of every point, ``-1`` for no marker.
    frames : list of ndarray
        The frames, as returned by :func:`check_frames`.
    n_markers : int
        Number of markers of the model; labels must lie in ``[-1, n_markers)``.
    marker_names : sequence of str, optional
        Lets labels be given as marker names.
    mask : ndarray of shape (n_frames, max_points), optional
        The padding mask from ``check_frames(..., return_mask=True)`` when ``y``
        is 2-D and aligned with a padded ``X``.

    Returns
    -------
    labels : list of ndarray of shape (n_points,), dtype int64

    Examples
    --------
    >>> import numpy as np
    >>> from sklearn_mocap.frames import check_labels
    >>> frames = [np.zeros((2, 3)), np.zeros((1, 3))]
    >>> check_labels([["RASI", "LASI"], [-1]], frames, 2, marker_names=["LASI", "RASI"])
    [array([1, 0]), array([-1])]
    """
    if y is None:
        raise ValueError("Labels are required: one label per point of every frame.")
    if isinstance(y, np.ndarray) and y.ndim == 2 and y.dtype != object and mask is not None:
        rows = [y[i][mask[i]] for i in range(y.shape[0])]
    else:
        try:
            rows = list(y)
        except TypeError:
            raise ValueError(f"Labels must be a list of per-frame arrays; got {type(y).__name__}.") from None
    if len(rows) != len(frames):
        raise ValueError(
            f"Got labels for {len(rows)} frames but {len(frames)} frames of points."
        )
    labels = []
    for i, (row, frame) in enumerate(zip(rows, frames)):
        arr = _label_array(row, i, marker_names)
        if arr.shape[0] != frame.shape[0]:
            raise ValueError(
                f"Frame {i} has {frame.shape[0]} points but {arr.shape[0]} labels."
            )
        if arr.size:
            bad = (arr < -1) | (arr >= n_markers)
            if bad.any():
                raise ValueError(
                    f"Label {int(arr[bad][0])} in frame {i} is out of range: labels are "
                    f"-1 (no marker) or a marker index in 0..{n_markers - 1}."
                )
            present = arr[arr >= 0]
            if np.unique(present).size != present.size:
                values, counts = np.unique(present, return_counts=True)
                name = values[counts > 1][0]
                shown = marker_names[name] if marker_names is not None else int(name)
                raise ValueError(
                    f"Marker {shown!r} is labeled on more than one point in frame {i}."
                )
        labels.append(arr)
    return labels


def check_marker_arrays(marker_arrays, n_markers: int | None = None) -> np.ndarray:
    """Validate marker arrays ``(n_frames, n_markers, 3)`` with NaN for absent markers.

    A marker row is either fully finite or fully NaN; infinite values and
    partial NaN rows are errors.

    Examples
    --------
    >>> import numpy as np
    >>> from sklearn_mocap.frames import check_marker_arrays
    >>> check_marker_arrays(np.zeros((4, 15, 3)), n_markers=15).shape
    (4, 15, 3)
    """
    arr = np.asarray(marker_arrays, dtype=np.float64)
    if arr.ndim != 3 or arr.shape[2] != 3:
        raise ValueError(
            f"Marker arrays must have shape (n_frames, n_markers, 3); got shape {arr.shape}."
        )
    if n_markers is not None and arr.shape[1] != n_markers:
        raise ValueError(
            f"Marker arrays hold {arr.shape[1]} markers but the marker model has {n_markers}."
        )
    if np.isinf(arr).any():
        f, m = np.argwhere(np.isinf(arr).any(axis=2))[0]
        raise ValueError(f"Marker {m} of frame {f} has an infinite coordinate.")
    nan = np.isnan(arr)
    partial = nan.any(axis=2) & ~nan.all(axis=2)
    if partial.any():
        f, m = np.argwhere(partial)[0]
        raise ValueError(
            f"Marker {m} of frame {f} has some but not all coordinates NaN; an absent "
            "marker is all NaN."
        )
    return np.ascontiguousarray(arr)


def markers_to_frames(marker_arrays, extra_points=None, *, shuffle=True, random_state=None):
    """Turn marker arrays into unlabeled frames plus per-point labels.

    Present markers become points labeled with their marker index; extra points
    (ghosts, unlabeled trajectories, other marker sets) are appended with label
    ``-1``. The points of every frame are shuffled so that the order carries no
    information.

    Parameters
    ----------
    marker_arrays : ndarray of shape (n_frames, n_markers, 3)
        NaN rows are absent markers and produce no point.
    extra_points : list of array-like of shape (n_extra, 3), optional
        Points that are no model marker, one array per frame.
    shuffle : bool, default=True
        Shuffle the points of every frame.
    random_state : int, RandomState instance or None, default=None
        Drives the shuffle.

    Returns
    -------
    frames : list of ndarray of shape (n_points, 3)
    labels : list of ndarray of shape (n_points,)

    Examples
    --------
    >>> import numpy as np
    >>> from sklearn_mocap.frames import markers_to_frames
    >>> markers = np.array([[[0., 0, 0], [np.nan] * 3, [2., 0, 0]]])
    >>> frames, labels = markers_to_frames(markers, shuffle=False)
    >>> labels[0].tolist()
    [0, 2]
    """
    arr = check_marker_arrays(marker_arrays)
    n_frames = arr.shape[0]
    if extra_points is not None:
        extra_points = check_frames(extra_points)
        if len(extra_points) != n_frames:
            raise ValueError(
                f"extra_points has {len(extra_points)} frames but marker arrays have {n_frames}."
            )
    rng = check_random_state(random_state)
    frames, labels = [], []
    for i in range(n_frames):
        present = np.flatnonzero(~np.isnan(arr[i, :, 0]))
        pts = arr[i, present]
        lab = present.astype(np.int64)
        if extra_points is not None and len(extra_points[i]):
            pts = np.vstack([pts, extra_points[i]])
            lab = np.concatenate([lab, np.full(len(extra_points[i]), -1, dtype=np.int64)])
        if shuffle and len(lab) > 1:
            order = rng.permutation(len(lab))
            pts, lab = pts[order], lab[order]
        frames.append(np.ascontiguousarray(pts))
        labels.append(lab)
    return frames, labels


def frames_to_markers(frames, labels, n_markers: int):
    """Turn labeled frames back into marker arrays, keeping the unlabeled points.

    Parameters
    ----------
    frames : list of array-like of shape (n_points, 3) or padded 3-D array
    labels : list of array-like of shape (n_points,)
    n_markers : int

    Returns
    -------
    marker_arrays : ndarray of shape (n_frames, n_markers, 3)
        NaN for markers no point is labeled with.
    unlabeled : list of ndarray of shape (n_unlabeled, 3)
        The points labeled ``-1``, in their frame order: with
        ``markers_to_frames(marker_arrays, unlabeled)`` every point comes back.

    Examples
    --------
    >>> import numpy as np
    >>> from sklearn_mocap.frames import frames_to_markers
    >>> markers, rest = frames_to_markers([np.eye(3)], [[1, -1, 0]], n_markers=2)
    >>> markers[0].tolist(), rest[0].tolist()
    ([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    """
    frames, mask = check_frames(frames, return_mask=True)
    labels = check_labels(labels, frames, n_markers, mask=mask)
    out = np.full((len(frames), n_markers, 3), np.nan)
    unlabeled = []
    for i, (pts, lab) in enumerate(zip(frames, labels)):
        is_marker = lab >= 0
        out[i, lab[is_marker]] = pts[is_marker]
        unlabeled.append(np.ascontiguousarray(pts[~is_marker]))
    return out, unlabeled


def frames_to_csr(frames, *, check=True):
    """Stack frames into CSR form ``(points (N, 3), offsets (n_frames + 1,))``.

    ``check=False`` skips validation, for frames that already come from
    :func:`check_frames` (estimators validate once, then stack).

    Examples
    --------
    >>> import numpy as np
    >>> from sklearn_mocap.frames import frames_to_csr
    >>> points, offsets = frames_to_csr([np.zeros((2, 3)), np.zeros((0, 3)), np.ones((1, 3))])
    >>> points.shape, offsets.tolist()
    ((3, 3), [0, 2, 2, 3])
    """
    if check:
        frames = check_frames(frames)
    sizes = np.array([len(f) for f in frames], dtype=np.int64)
    offsets = np.zeros(len(frames) + 1, dtype=np.int64)
    np.cumsum(sizes, out=offsets[1:])
    points = np.vstack(frames) if frames else np.empty((0, 3))
    return np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3), offsets


def csr_to_frames(points, offsets):
    """Split CSR ``points``/``offsets`` back into a list of frames (views, no copy)."""
    points = np.asarray(points, dtype=np.float64)
    offsets = np.asarray(offsets, dtype=np.int64)
    if points.ndim != 2 or points.shape[1] != 3:
        raise ValueError(f"points must have shape (N, 3); got {points.shape}.")
    if offsets.ndim != 1 or offsets.size == 0 or offsets[0] != 0 or offsets[-1] != len(points):
        raise ValueError("offsets must start at 0 and end at len(points).")
    if np.any(np.diff(offsets) < 0):
        raise ValueError("offsets must be non-decreasing.")
    return [points[offsets[i] : offsets[i + 1]] for i in range(len(offsets) - 1)]


def pad_frames(frames, max_points: int | None = None) -> np.ndarray:
    """Stack frames into one ``(n_frames, max_points, 3)`` array with all-NaN padding.

    Examples
    --------
    >>> import numpy as np
    >>> from sklearn_mocap.frames import pad_frames
    >>> pad_frames([np.zeros((2, 3)), np.zeros((1, 3))]).shape
    (2, 2, 3)
    """
    frames = check_frames(frames)
    longest = max((len(f) for f in frames), default=0)
    if max_points is None:
        max_points = longest
    elif max_points < longest:
        raise ValueError(f"max_points={max_points} is less than the largest frame ({longest} points).")
    out = np.full((len(frames), max_points, 3), np.nan)
    for i, f in enumerate(frames):
        out[i, : len(f)] = f
    return out

"""Simulate what a labeler meets: occlusions, ghosts, rigid motion, wrong labelings.

The evaluation protocol of the reference paper (Sec. 6) takes correctly
labeled frames, shuffles their points, removes some of them (simulated
occlusions) and compares the labeler's answer with the truth. Real clouds
also hold points that are no model marker (ghosts: reflections, fragments,
markers of other marker sets), and a capture can face any direction. The
verifier, finally, is trained on *negatives*: correct frames whose labels were
permuted. This module makes all of these from marker arrays, every random
choice driven by ``random_state``:

* :func:`occlude` removes markers (uniformly, or weighted by the real
  per-marker missing shares measured with :func:`missing_rates`);
* :func:`add_ghosts` adds unlabeled points near real ones or anywhere in the
  frame's volume;
* :func:`random_rigid_motion` turns every frame about the vertical axis and
  moves it, which a labeler built on geometry must not notice;
* :func:`permute_labels` and :func:`mirror_swap` make wrong labelings of a
  given severity, including the left-right mirror that distance-only features
  cannot see;
* :func:`simulate_frames` chains occlusion, motion, shuffling and ghosts: the
  evaluation protocol in one call.
"""

from __future__ import annotations

import numbers

import numpy as np
from sklearn.utils import check_random_state

from .frames import (
    check_frames,
    check_labels,
    check_marker_arrays,
    csr_to_frames,
    frames_to_csr,
    markers_to_frames,
)
from .markers import MarkerModel, _axis_index

__all__ = [
    "add_ghosts",
    "mirror_swap",
    "missing_rates",
    "occlude",
    "permute_labels",
    "random_rigid_motion",
    "simulate_frames",
]

#: Default distance range (mm) of a "near" ghost from the point it copies: a
#: reflection or a split blob sits a marker diameter or a few away.
NEAR_GHOST_DISTANCE = (10.0, 60.0)
#: Default margin (mm) by which a frame's bounding box is enlarged for
#: "volume" ghosts: stray points a little outside the body, too.
VOLUME_GHOST_MARGIN = 200.0


def _per_frame_counts(value, n_frames: int, name: str) -> np.ndarray:
    """An int or one int per frame, all >= 0, as an int64 array of length n_frames."""
    if isinstance(value, numbers.Integral) and not isinstance(value, bool):
        counts = np.full(n_frames, int(value), dtype=np.int64)
    else:
        arr = np.asarray(value)
        if arr.ndim != 1 or arr.shape[0] != n_frames:
            raise ValueError(
                f"{name} must be an integer or one integer per frame ({n_frames}); "
                f"got {value!r}."
            )
        if arr.dtype.kind not in "iuf" or (
            arr.dtype.kind == "f" and not np.all(np.isfinite(arr) & (arr == np.round(arr)))
        ):
            raise ValueError(f"{name} must hold whole numbers; got {value!r}.")
        counts = arr.astype(np.int64)
    if counts.size and counts.min() < 0:
        raise ValueError(f"{name} must be >= 0; got {int(counts.min())}.")
    return counts


def _check_mirror(mirror, n_markers: int) -> np.ndarray:
    if isinstance(mirror, MarkerModel):
        if mirror.n_markers != n_markers:
            raise ValueError(
                f"The marker model has {mirror.n_markers} markers but the marker arrays "
                f"hold {n_markers}."
            )
        mirror = mirror.mirror
    if mirror is None:
        raise ValueError(
            "A mirror map is needed: pass mirror=model.mirror (e.g. HELEN_HAYES.mirror) "
            "or the MarkerModel itself."
        )
    arr = np.asarray(mirror)
    if arr.shape != (n_markers,) or arr.dtype.kind not in "iu":
        raise ValueError(
            f"mirror must be {n_markers} integer marker indices; got {mirror!r}."
        )
    if np.any((arr < 0) | (arr >= n_markers)) or np.any(arr[arr] != np.arange(n_markers)):
        raise ValueError(
            "mirror must pair markers: mirror[mirror[j]] == j for every marker j "
            f"(midline markers map to themselves); got {arr.tolist()}."
        )
    return arr.astype(np.int64)


def missing_rates(marker_arrays) -> np.ndarray:
    """Share of frames in which each marker is missing.

    On real captures this measures where gaps fall (foot and inner-side
    markers more often), and the result is ready to pass as ``weights`` to
    :func:`occlude`.

    Parameters
    ----------
    marker_arrays : ndarray of shape (n_frames, n_markers, 3)
        NaN rows are missing markers.

    Returns
    -------
    rates : ndarray of shape (n_markers,)
        Fractions in [0, 1]; NaN for every marker when there are no frames.

    Examples
    --------
    >>> import numpy as np
    >>> from sklearn_mocap.simulation import missing_rates
    >>> X = np.zeros((4, 2, 3))
    >>> X[0, 1] = np.nan
    >>> missing_rates(X).tolist()
    [0.0, 0.25]
    """
    arr = check_marker_arrays(marker_arrays)
    if arr.shape[0] == 0:
        return np.full(arr.shape[1], np.nan)
    return np.isnan(arr[:, :, 0]).mean(axis=0)


def occlude(marker_arrays, n_occlusions, weights=None, random_state=None, *, return_mask=False):
    """Remove ``n_occlusions`` present markers from every frame.

    Exactly ``min(n_occlusions, n_present)`` present markers of each frame
    become NaN; markers that were already missing stay missing and do not
    count.

    Parameters
    ----------
    marker_arrays : ndarray of shape (n_frames, n_markers, 3)
        NaN rows are markers that are already missing.
    n_occlusions : int or array-like of int of shape (n_frames,)
        How many markers to remove, for all frames or frame by frame (e.g.
        ``rng.integers(1, 6, n_frames)`` for the paper's 1 to 5).
    weights : array-like of shape (n_markers,), optional
        Non-negative relative chances of being removed, for instance the
        real per-marker shares from :func:`missing_rates`. Markers are drawn
        one after the other without replacement, each draw with probability
        proportional to the weights of the markers left; a marker with weight
        0 is removed only when no present marker with a positive weight is
        left. ``None`` draws uniformly.
    random_state : int, RandomState instance or None, default=None
    return_mask : bool, default=False
        Also return the boolean mask of the removed markers.

    Returns
    -------
    occluded : ndarray of shape (n_frames, n_markers, 3)
        A copy with the removed markers set to NaN.
    removed : ndarray of bool of shape (n_frames, n_markers)
        Only with ``return_mask=True``.

    Examples
    --------
    >>> import numpy as np
    >>> from sklearn_mocap.simulation import occlude
    >>> X = np.arange(2 * 5 * 3, dtype=float).reshape(2, 5, 3)
    >>> Y, removed = occlude(X, 2, random_state=0, return_mask=True)
    >>> removed.sum(axis=1).tolist(), np.isnan(Y[..., 0]).sum(axis=1).tolist()
    ([2, 2], [2, 2])
    """
    arr = check_marker_arrays(marker_arrays)
    n_frames, n_markers = arr.shape[:2]
    counts = _per_frame_counts(n_occlusions, n_frames, "n_occlusions")
    if weights is None:
        w = np.ones(n_markers)
    else:
        w = np.asarray(weights, dtype=np.float64)
        if w.shape != (n_markers,):
            raise ValueError(
                f"weights must have one value per marker ({n_markers}); got shape {w.shape}."
            )
        if not np.all(np.isfinite(w)) or np.any(w < 0):
            raise ValueError("weights must be finite and non-negative.")
    rng = check_random_state(random_state)
    present = ~np.isnan(arr[:, :, 0])
    # Exponential keys (Efraimidis & Spirakis): taking the k smallest E_j / w_j
    # is successive sampling without replacement proportional to w.
    exp = rng.standard_exponential((n_frames, n_markers))
    with np.errstate(divide="ignore"):
        key = np.where(w > 0, exp / np.where(w > 0, w, 1.0), exp)
    tier = np.where(present, np.where(w > 0, 0, 1), 2)
    order = np.lexsort((key, tier), axis=-1)
    rank = np.empty_like(order)
    np.put_along_axis(rank, order, np.broadcast_to(np.arange(n_markers), order.shape), axis=1)
    removed = rank < np.minimum(counts, present.sum(axis=1))[:, None]
    out = arr.copy()
    out[removed] = np.nan
    return (out, removed) if return_mask else out


def _infer_n_markers(rows) -> int:
    top = -1
    for i, row in enumerate(rows):
        arr = np.asarray(row)
        if arr.size:
            if arr.dtype.kind not in "iuf":
                raise ValueError(
                    f"Labels of frame {i} must be integers (marker index or -1); got dtype "
                    f"{arr.dtype}."
                )
            top = max(top, int(np.nanmax(arr)))
    return top + 1


def add_ghosts(
    frames, labels, n_ghosts, mode="near", scale=None, random_state=None, *, n_markers=None
):
    """Add ghost points (label ``-1``) to every frame and shuffle them in.

    Parameters
    ----------
    frames : list of array-like of shape (n_points, 3) or padded 3-D array
    labels : list of array-like of shape (n_points,) or 2-D array
        Marker index of every point, ``-1`` for no marker (2-D and aligned
        with padded frames).
    n_ghosts : int or array-like of int of shape (n_frames,)
        Ghosts to add, for all frames or frame by frame.
    mode : {'near', 'volume'}, default='near'
        ``'near'``: each ghost copies a random point of its frame and moves it
        a random distance in a random direction (a reflection or a split
        marker, the hard case for a labeler). ``'volume'``: uniform in the
        frame's bounding box enlarged by a margin (a stray point).
    scale : float or (float, float), optional
        For ``'near'``, the distance range ``(low, high)`` in mm, or one
        distance; default ``(10, 60)``. For ``'volume'``, the margin in mm;
        default 200.
    n_markers : int, optional
        Number of markers of the model, to validate labels; by default the
        largest label plus one.
    random_state : int, RandomState instance or None, default=None

    Returns
    -------
    frames : list of ndarray of shape (n_points + n_ghosts, 3)
    labels : list of ndarray of shape (n_points + n_ghosts,)
        Every original point appears once with its label, the ghosts with
        ``-1``, in a random order.

    Examples
    --------
    >>> import numpy as np
    >>> from sklearn_mocap.simulation import add_ghosts
    >>> frames, labels = add_ghosts([np.eye(3)], [[0, 1, 2]], 2, random_state=0)
    >>> frames[0].shape, sorted(labels[0].tolist())
    ((5, 3), [-1, -1, 0, 1, 2])
    """
    frames, mask = check_frames(frames, return_mask=True)
    padded = isinstance(labels, np.ndarray) and labels.ndim == 2 and labels.dtype != object
    if mask is not None and padded:
        rows = [labels[i][mask[i]] for i in range(len(frames))]  # drop padding entries
    elif labels is None or isinstance(labels, (str, bytes)):
        raise ValueError("labels are required: one label per point of every frame.")
    else:
        rows = list(labels)
    if n_markers is None:
        n_markers = _infer_n_markers(rows)
    labels = check_labels(rows, frames, n_markers)
    n_frames = len(frames)
    counts = _per_frame_counts(n_ghosts, n_frames, "n_ghosts")
    if mode not in ("near", "volume"):
        raise ValueError(f"mode must be 'near' or 'volume'; got {mode!r}.")
    points, offsets = frames_to_csr(frames)
    sizes = np.diff(offsets)
    lonely = np.flatnonzero((counts > 0) & (sizes == 0))
    if lonely.size:
        raise ValueError(
            f"Frame {int(lonely[0])} has no point, so there is nothing to place ghosts "
            f"{'beside' if mode == 'near' else 'around'}; give it n_ghosts=0."
        )
    rng = check_random_state(random_state)
    ghost_frame = np.repeat(np.arange(n_frames), counts)
    n_total = ghost_frame.size
    if mode == "near":
        if scale is None:
            scale = NEAR_GHOST_DISTANCE
        try:
            low, high = (scale, scale) if isinstance(scale, numbers.Real) else map(float, scale)
        except (TypeError, ValueError):
            low = high = np.nan
        if not (np.isfinite(low) and np.isfinite(high) and 0 <= low <= high):
            raise ValueError(
                f"scale for 'near' ghosts must be a distance or a range 0 <= low <= high "
                f"(mm); got {scale!r}."
            )
        pick = np.floor(rng.random_sample(n_total) * sizes[ghost_frame]).astype(np.int64)
        anchor = offsets[ghost_frame] + pick
        direction = rng.standard_normal((n_total, 3))
        direction /= np.linalg.norm(direction, axis=1, keepdims=True)
        ghosts = points[anchor] + direction * rng.uniform(low, high, n_total)[:, None]
    else:
        margin = VOLUME_GHOST_MARGIN if scale is None else scale
        if not isinstance(margin, numbers.Real) or not np.isfinite(margin) or margin < 0:
            raise ValueError(f"scale for 'volume' ghosts is a margin >= 0 (mm); got {scale!r}.")
        point_frame = np.repeat(np.arange(n_frames), sizes)
        lo = np.full((n_frames, 3), np.inf)
        hi = np.full((n_frames, 3), -np.inf)
        np.minimum.at(lo, point_frame, points)
        np.maximum.at(hi, point_frame, points)
        lo_g, hi_g = lo[ghost_frame] - margin, hi[ghost_frame] + margin
        ghosts = lo_g + rng.random_sample((n_total, 3)) * (hi_g - lo_g)
    # Shuffle every frame: sort all points by (frame, random key).
    all_points = np.vstack([points, ghosts])
    old_labels = np.concatenate(labels) if labels else np.empty(0, np.int64)
    all_labels = np.concatenate([old_labels, np.full(n_total, -1, np.int64)])
    all_frames = np.concatenate([np.repeat(np.arange(n_frames), sizes), ghost_frame])
    order = np.lexsort((rng.random_sample(all_frames.size), all_frames))
    new_offsets = np.zeros(n_frames + 1, dtype=np.int64)
    np.cumsum(sizes + counts, out=new_offsets[1:])
    new_points = np.ascontiguousarray(all_points[order])
    new_labels = all_labels[order]
    out_frames = csr_to_frames(new_points, new_offsets)
    out_labels = [new_labels[new_offsets[i] : new_offsets[i + 1]].copy() for i in range(n_frames)]
    return out_frames, out_labels


def _marker_centroids(marker_arrays) -> np.ndarray:
    """Per frame, the mean of its present markers; the origin for a frame without any.

    Parameters
    ----------
    marker_arrays : ndarray of shape (n_frames, n_markers, 3)
        NaN for absent markers.

    Returns
    -------
    centroids : ndarray of shape (n_frames, 3)

    Examples
    --------
    >>> import numpy as np
    >>> X = np.array([[[0.0, 0, 0], [2, 4, 6], [np.nan] * 3], [[np.nan] * 3] * 3])
    >>> _marker_centroids(X).tolist()
    [[1.0, 2.0, 3.0], [0.0, 0.0, 0.0]]
    """
    counts = np.sum(~np.isnan(marker_arrays[:, :, 0]), axis=1)
    return np.where(counts[:, None] > 0, np.nansum(marker_arrays, axis=1) / np.maximum(counts, 1)[:, None], 0.0)


def _rotations(angles, axis: int) -> np.ndarray:
    c, s = np.cos(angles), np.sin(angles)
    R = np.zeros((angles.size, 3, 3))
    i, j = [a for a in range(3) if a != axis]
    # Right-handed rotation about `axis`: (i, j) turn like (x, y) about z.
    if axis == 1:
        i, j = j, i  # about y, z turns towards x
    R[:, axis, axis] = 1.0
    R[:, i, i] = c
    R[:, i, j] = -s
    R[:, j, i] = s
    R[:, j, j] = c
    return R


def random_rigid_motion(
    X,
    vertical_axis=2,
    random_state=None,
    max_translation: float = 1000.0,
    *,
    max_vertical_translation: float = 0.0,
    return_transforms: bool = False,
):
    """Turn every frame about the vertical axis and move it, frame by frame.

    Each frame is rotated by its own uniform random angle about the vertical
    line through its centroid, then translated by a uniform random offset in
    the horizontal plane (and vertically only if asked). Distances, angles,
    heights relative to the floor and left/right handedness are unchanged, so
    a labeler that uses geometry and a known "up" must give the same labels.

    Parameters
    ----------
    X : ndarray of shape (n_frames, n_markers, 3), list of frames, or padded 3-D frames
        Marker arrays or frames; NaN rows (absent markers, padding) stay NaN.
    vertical_axis : {'x', 'y', 'z'} or int, default=2
    random_state : int, RandomState instance or None, default=None
    max_translation : float, default=1000.0
        Horizontal offsets are uniform in ``[-max_translation, max_translation]``
        (mm) on each horizontal axis.
    max_vertical_translation : float, default=0.0
        Same for the vertical axis; 0 keeps heights above the floor.
    return_transforms : bool, default=False
        Also return ``rotations (n_frames, 3, 3)`` and ``translations
        (n_frames, 3)`` with ``moved = X @ rotations[i].T + translations[i]``
        for frame ``i``.

    Returns
    -------
    moved : same kind as ``X``
        A 3-D array for a 3-D array input, else a list of frames.
    rotations, translations : ndarray
        Only with ``return_transforms=True``.

    Examples
    --------
    >>> import numpy as np
    >>> from sklearn_mocap.simulation import random_rigid_motion
    >>> X = np.array([[[0., 0, 0], [100., 0, 50]]])
    >>> Y = random_rigid_motion(X, random_state=0)
    >>> round(float(np.linalg.norm(Y[0, 1] - Y[0, 0])), 6), Y[0, :, 2].tolist()
    (111.803399, [0.0, 50.0])
    """
    axis = _axis_index(vertical_axis)
    for name, value in (("max_translation", max_translation),
                        ("max_vertical_translation", max_vertical_translation)):
        if not isinstance(value, numbers.Real) or not np.isfinite(value) or value < 0:
            raise ValueError(f"{name} must be a finite number >= 0 (mm); got {value!r}.")
    as_array = isinstance(X, np.ndarray) and X.dtype != object and X.ndim == 3
    if as_array:
        arr = check_marker_arrays(X)
        n_frames = arr.shape[0]
        centroid = _marker_centroids(arr)
    else:
        frames = check_frames(X)
        n_frames = len(frames)
        centroid = np.array(
            [f.mean(axis=0) if len(f) else np.zeros(3) for f in frames]
        ).reshape(n_frames, 3)
    rng = check_random_state(random_state)
    R = _rotations(rng.uniform(0.0, 2 * np.pi, n_frames), axis)
    shift = rng.uniform(-max_translation, max_translation, (n_frames, 3))
    shift[:, axis] = rng.uniform(-max_vertical_translation, max_vertical_translation, n_frames)
    # Rotation about the vertical line through the centroid, then the shift:
    # x' = R (x - c) + c + shift = R x + t.
    centroid[:, axis] = 0.0
    t = centroid - np.einsum("fij,fj->fi", R, centroid) + shift
    if as_array:
        moved = np.einsum("fij,fmj->fmi", R, arr) + t[:, None, :]
    else:
        moved = [np.ascontiguousarray(f @ R[i].T + t[i]) for i, f in enumerate(frames)]
    return (moved, R, t) if return_transforms else moved


def mirror_swap(marker_arrays, mirror) -> np.ndarray:
    """Swap every left marker with its right counterpart (the mirror labeling).

    Parameters
    ----------
    marker_arrays : ndarray of shape (n_frames, n_markers, 3)
    mirror : array-like of int of shape (n_markers,) or MarkerModel
        ``mirror[j]`` is the counterpart of marker ``j`` (``j`` itself on the
        midline), e.g. :attr:`MarkerModel.mirror`.

    Returns
    -------
    swapped : ndarray of shape (n_frames, n_markers, 3)
        ``swapped[:, j] = marker_arrays[:, mirror[j]]``; applying it twice
        gives the input back.

    Examples
    --------
    >>> import numpy as np
    >>> from sklearn_mocap.markers import MarkerModel
    >>> from sklearn_mocap.simulation import mirror_swap
    >>> model = MarkerModel(["LASI", "RASI", "SACR"])
    >>> X = np.array([[[1., 0, 0], [-1., 0, 0], [0., -1, 0]]])
    >>> mirror_swap(X, model)[0, :, 0].tolist()
    [-1.0, 1.0, 0.0]
    """
    arr = check_marker_arrays(marker_arrays)
    return np.ascontiguousarray(arr[:, _check_mirror(mirror, arr.shape[1])])


def _severities(severity, n_present, n_markers, rng) -> np.ndarray:
    n_frames = n_present.size
    can = n_present >= 2
    if isinstance(severity, str):
        if severity != "random":
            raise ValueError(
                f"severity must be an int, one int per frame or 'random'; got {severity!r}."
            )
        # Uniform over 2..n_present in each frame.
        spread = rng.random_sample(n_frames) * np.maximum(n_present - 1, 0)
        sev = 2 + np.floor(spread).astype(np.int64)
    else:
        sev = _per_frame_counts(severity, n_frames, "severity")
        if sev.size and (sev.min() < 2 or sev.max() > n_markers):
            bad = int(sev[(sev < 2) | (sev > n_markers)][0])
            raise ValueError(
                f"severity must lie in 2..{n_markers} (the number of markers whose labels "
                f"are permuted); got {bad}."
            )
    return np.where(can, np.minimum(sev, n_present), 0)


def permute_labels(
    marker_arrays, severity, mirror=None, random_state=None, *, include_mirror=False
):
    """Wrong labelings for training or testing a verifier (the paper's negatives).

    For every frame, ``severity`` present markers are chosen at random and
    their points are permuted among them by a uniformly random derangement:
    each chosen marker ends up with another chosen marker's point, the other
    markers keep theirs. This is the paper's "random permutation of the
    labels" with severity = the number of labels that are wrong.

    Parameters
    ----------
    marker_arrays : ndarray of shape (n_frames, n_markers, 3)
        Correct labelings; NaN rows (absent markers) are never permuted.
    severity : int, array-like of int of shape (n_frames,) or 'random'
        Markers to permute per frame, from 2 to ``n_markers``; ``'random'``
        draws it uniformly in 2..(present markers) frame by frame. A frame with
        fewer present markers than asked permutes all of them; a frame with
        fewer than 2 present markers is returned unchanged with severity 0.
    mirror : array-like of int of shape (n_markers,) or MarkerModel, optional
        The left-right pairing, needed with ``include_mirror=True``.
    random_state : int, RandomState instance or None, default=None
    include_mirror : bool, default=False
        Append, after the permuted rows, the mirror labeling of every frame
        (:func:`mirror_swap`), the error that distance-only features cannot
        see. Its severity is the number of present markers that have a
        counterpart.

    Returns
    -------
    permuted : ndarray of shape (n_rows, n_markers, 3)
        ``n_rows = n_frames``, or ``2 * n_frames`` with the mirror rows; row
        ``r`` comes from frame ``r % n_frames``.
    severity : ndarray of int of shape (n_rows,)
        How many markers of each row have a wrong point. Rows with severity
        0 equal their source frame; drop them before using rows as negatives.

    Examples
    --------
    >>> import numpy as np
    >>> from sklearn_mocap.simulation import permute_labels
    >>> X = np.arange(1 * 4 * 3, dtype=float).reshape(1, 4, 3)
    >>> Y, severity = permute_labels(X, 2, random_state=0)
    >>> severity.tolist(), int((Y != X).any(axis=2).sum())
    ([2], 2)
    """
    arr = check_marker_arrays(marker_arrays)
    n_frames, n_markers = arr.shape[:2]
    mirror_map = _check_mirror(mirror, n_markers) if include_mirror else None
    rng = check_random_state(random_state)
    present = ~np.isnan(arr[:, :, 0])
    sev = _severities(severity, present.sum(axis=1), n_markers, rng)
    # Present markers first, in random order: the first sev[f] are chosen.
    order = np.lexsort((rng.random_sample((n_frames, n_markers)), ~present), axis=-1)
    # A uniform derangement of positions 0..sev-1 by rejection (about 1 in e
    # random permutations is one); positions >= sev keep their place.
    position = np.arange(n_markers)
    perm = np.broadcast_to(position, (n_frames, n_markers)).copy()
    todo = np.flatnonzero(sev >= 2)
    while todo.size:
        keys = rng.random_sample((todo.size, n_markers))
        tail = position[None, :] >= sev[todo, None]
        keys[tail] = 2.0 + np.broadcast_to(position, keys.shape)[tail]
        candidate = np.argsort(keys, axis=1)
        ok = ~np.any((candidate == position) & ~tail, axis=1)
        perm[todo[ok]] = candidate[ok]
        todo = todo[~ok]
    rows = np.arange(n_frames)[:, None]
    out = arr.copy()
    out[rows, order] = arr[rows, np.take_along_axis(order, perm, axis=1)]
    if include_mirror:
        paired = mirror_map != np.arange(n_markers)
        out = np.concatenate([out, arr[:, mirror_map]])
        sev = np.concatenate([sev, (present & paired).sum(axis=1)])
    return out, sev.astype(np.int64)


def simulate_frames(
    marker_arrays,
    n_occlusions=0,
    n_ghosts=0,
    ghost_mode="near",
    rigid_motion=False,
    random_state=None,
    *,
    occlusion_weights=None,
    ghost_scale=None,
    vertical_axis=2,
):
    """The evaluation protocol in one call: occlude, move, shuffle, add ghosts.

    Parameters
    ----------
    marker_arrays : ndarray of shape (n_frames, n_markers, 3)
        Ground-truth labeled frames (NaN for markers already missing).
    n_occlusions : int or array-like of int of shape (n_frames,), default=0
        Present markers to remove per frame (see :func:`occlude`).
    n_ghosts : int or array-like of int of shape (n_frames,), default=0
        Ghost points to add per frame (see :func:`add_ghosts`); frames left
        without any point get none.
    ghost_mode : {'near', 'volume'}, default='near'
    rigid_motion : bool, default=False
        Turn and move every frame (see :func:`random_rigid_motion`).
    random_state : int, RandomState instance or None, default=None
    occlusion_weights : array-like of shape (n_markers,), optional
        Relative chances of each marker being removed.
    ghost_scale : float or (float, float), optional
        Passed to :func:`add_ghosts` as ``scale``.
    vertical_axis : {'x', 'y', 'z'} or int, default=2
        The vertical axis for the rigid motion.

    Returns
    -------
    frames : list of ndarray of shape (n_points, 3)
        Shuffled unlabeled points, ready for a labeler's ``predict``.
    labels : list of ndarray of shape (n_points,)
        The true label of every point (marker index, ``-1`` for ghosts).

    Examples
    --------
    >>> import numpy as np
    >>> from sklearn_mocap.simulation import simulate_frames
    >>> X = np.random.RandomState(0).normal(size=(3, 15, 3)) * 100
    >>> frames, labels = simulate_frames(X, n_occlusions=4, n_ghosts=2, random_state=0)
    >>> [len(f) for f in frames], int((labels[0] == -1).sum())
    ([13, 13, 13], 2)
    """
    arr = check_marker_arrays(marker_arrays)
    n_frames, n_markers = arr.shape[:2]
    rng = check_random_state(random_state)
    arr = occlude(arr, n_occlusions, weights=occlusion_weights, random_state=rng)
    if rigid_motion:
        arr = random_rigid_motion(arr, vertical_axis=vertical_axis, random_state=rng)
    frames, labels = markers_to_frames(arr, random_state=rng)
    ghosts = _per_frame_counts(n_ghosts, n_frames, "n_ghosts")
    if ghosts.any():
        ghosts = np.where([len(f) > 0 for f in frames], ghosts, 0)
        frames, labels = add_ghosts(
            frames, labels, ghosts, mode=ghost_mode, scale=ghost_scale,
            n_markers=n_markers, random_state=rng,
        )
    return frames, labels

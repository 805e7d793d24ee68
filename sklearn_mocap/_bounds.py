"""A bound on a frame's cost: the candidate points a frame's search considers.

The labeler's searches have node budgets, but the cost of a node and the
memory of the search kernels (pairwise distances and per-point masks) grow
with the points of a frame. :func:`prune_frames` keeps, in a frame that holds
more than ``max_points`` points, the ``max_points`` points nearest the centre
of its densest body-sized region, so that no frame's search meets more
points than that; :func:`restore_labels` puts the labels of the kept points
back among all of the frame's points, the others unlabeled (``-1``).
Frames independent of each other: nothing is carried from frame to frame.
"""

from __future__ import annotations

import numpy as np

__all__ = ["body_radius", "densest_centre", "prune_frames", "restore_labels"]


def body_radius(marker_arrays):
    """The body's size in training frames: the median over frames of the markers' largest distance from their centroid.

    Parameters
    ----------
    marker_arrays : ndarray of shape (n_frames, n_markers, 3)
        Labeled training frames, NaN for absent markers.

    Returns
    -------
    radius : float or None
        ``None`` when no frame holds two markers.
    """
    arrays = np.asarray(marker_arrays, dtype=float)
    present = ~np.isnan(arrays).any(axis=2)
    usable = present.sum(axis=1) >= 2
    if not usable.any():
        return None
    arrays, present = arrays[usable], present[usable]
    with np.errstate(invalid="ignore"):
        centre = np.nanmean(arrays, axis=1, keepdims=True)
    distance = np.linalg.norm(arrays - centre, axis=2)
    return float(np.median(np.nanmax(np.where(present, distance, np.nan), axis=1)))


def densest_centre(points, radius):
    """The centre of a cloud's densest region of the body's size.

    The points are binned in cubes of side ``radius``; the cube whose 27
    neighbouring cubes (itself included) hold the most points wins (ties:
    the first in lexicographic order), and the centre is the coordinate-wise
    median of the points there. Without a ``radius`` (or a positive one), the
    median of all points.

    Parameters
    ----------
    points : ndarray of shape (n_points, 3)
    radius : float or None

    Returns
    -------
    centre : ndarray of shape (3,)
    """
    if radius is None or not radius > 0 or len(points) == 0:
        return np.median(points, axis=0) if len(points) else np.zeros(3)
    cells = np.floor(points / radius).astype(np.int64)
    cells -= cells.min(axis=0)
    cube, counts = np.unique(cells, axis=0, return_counts=True)
    span = cube.max(axis=0) + 3
    def key(c):
        return (c[:, 0] * span[1] + c[:, 1]) * span[2] + c[:, 2]
    keys = key(cube + 1)  # shifted by one so that every neighbour's key is non-negative
    order = np.argsort(keys)
    keys, counts = keys[order], counts[order]
    total = np.zeros(len(cube), dtype=np.int64)
    for offset in np.array(np.meshgrid([-1, 0, 1], [-1, 0, 1], [-1, 0, 1], indexing="ij")).reshape(3, -1).T:
        neighbour = key(cube[order] + 1 + offset)
        at = np.minimum(np.searchsorted(keys, neighbour), len(keys) - 1)
        total += np.where(keys[at] == neighbour, counts[at], 0)
    best = cube[order][np.argmax(total)]
    near = (np.abs(cells - best) <= 1).all(axis=1)
    return np.median(points[near], axis=0)


def prune_frames(frames, max_points, radius):
    """The frames the searches see: every frame of more than ``max_points`` points cut down to that many.

    A frame cut down keeps the ``max_points`` points nearest
    :func:`densest_centre` (ties by point order), in their order.

    Parameters
    ----------
    frames : list of ndarray of shape (n_points, 3)
    max_points : int or None
        ``None``: no frame is cut down.
    radius : float or None
        The body's size (see :func:`densest_centre`).

    Returns
    -------
    searched : list of ndarray of shape (n_kept, 3)
        The frames, cut down where needed (the others as given).
    kept : list of ndarray of int or None
        Per frame, the indices of the points kept, ``None`` for a frame
        left whole.
    """
    searched, kept = [], []
    for frame in frames:
        if max_points is None or len(frame) <= max_points:
            searched.append(frame)
            kept.append(None)
            continue
        distance = np.linalg.norm(frame - densest_centre(frame, radius), axis=1)
        keep = np.sort(np.argsort(distance, kind="stable")[:max_points])
        searched.append(frame[keep])
        kept.append(keep)
    return searched, kept


def restore_labels(values, kept, n_points, fill):
    """Per-point values of the kept points put back among all of each frame's points.

    Parameters
    ----------
    values : list of ndarray of shape (n_kept,)
        Per frame, one value per kept point (labels or their evidence).
    kept : list of ndarray of int or None
        As :func:`prune_frames` returns it.
    n_points : list of int
        Points of every frame as given.
    fill : scalar
        The value of a point that was not kept (``-1`` for a label).

    Returns
    -------
    restored : list of ndarray of shape (n_points,)
    """
    restored = []
    for value, keep, n in zip(values, kept, n_points):
        if keep is None:
            restored.append(value)
            continue
        full = np.full(n, fill, dtype=value.dtype)
        full[keep] = value
        restored.append(full)
    return restored

"""Merge the proposals of partial solvers through the labeling matrix (paper Sec. 4.3).

Every partial solver that answers for a frame proposes a point for each of its
trusted markers. The labeling matrix has a row per point and a column per
marker; entry (i, j) collects the solvers that proposed point i for marker j.
The paper's rules resolve it:

* a column with no proposal: marker j is declared occluded;
* a column with proposals of different points: ambiguous, occluded;
* a row with proposals for several markers: every one of those markers is
  declared occluded (one point cannot be two markers);
* otherwise the single proposed point gets label j.
"""

from __future__ import annotations

import numpy as np

__all__ = ["resolve_labeling_matrix", "resolve_proposals"]


def resolve_proposals(point_frame, points, markers, n_markers, solver_hit_rates=None):
    """Resolve the labeling matrices of many frames at once.

    Points are numbered across all frames (CSR order); ``point_frame`` tells
    the frame of every point, so a marker column is per frame.

    Parameters
    ----------
    point_frame : ndarray of shape (n_points_total,), int
        Frame of every point.
    points, markers : array-like of int, same length
        One entry per proposal: a solver proposes global point ``points[k]``
        for marker ``markers[k]``.
    n_markers : int
    solver_hit_rates : array-like of float, same length, optional

    Returns
    -------
    labels, n_agree, best_hit_rate : ndarray of shape (n_points_total,)
        As in :func:`resolve_labeling_matrix`.
    """
    point_frame = np.asarray(point_frame, dtype=np.int64)
    n_points = point_frame.size
    points = np.asarray(points, dtype=np.int64).reshape(-1)
    markers = np.asarray(markers, dtype=np.int64).reshape(-1)
    if points.shape != markers.shape:
        raise ValueError("points and markers must have one entry per proposal.")
    if points.size and (points.min() < 0 or points.max() >= n_points):
        raise ValueError(f"A proposal names a point outside 0..{n_points - 1}.")
    if markers.size and (markers.min() < 0 or markers.max() >= n_markers):
        raise ValueError(f"A proposal names a marker outside 0..{n_markers - 1}.")
    hits = (
        np.full(points.size, np.nan)
        if solver_hit_rates is None
        else np.asarray(solver_hit_rates, dtype=np.float64).reshape(-1)
    )
    labels = np.full(n_points, -1, dtype=np.int64)
    n_agree = np.zeros(n_points, dtype=np.int64)
    best = np.full(n_points, np.nan)
    if points.size == 0:
        return labels, n_agree, best
    # Distinct (point, marker) entries of the matrices, with how many solvers agree.
    entry = points * n_markers + markers
    cells, inverse, counts = np.unique(entry, return_inverse=True, return_counts=True)
    cell_point, cell_marker = cells // n_markers, cells % n_markers
    # Column rule: one distinct point per (frame, marker). Row rule: one marker per point.
    column = point_frame[cell_point] * n_markers + cell_marker
    _, column_inverse, column_size = np.unique(column, return_inverse=True, return_counts=True)
    row_size = np.bincount(cell_point, minlength=n_points)
    ok = (column_size[column_inverse] == 1) & (row_size[cell_point] == 1)
    labels[cell_point[ok]] = cell_marker[ok]
    n_agree[cell_point[ok]] = counts[ok]
    if np.isfinite(hits).any():
        cell_best = np.full(cells.size, -np.inf)
        np.maximum.at(cell_best, inverse, np.where(np.isfinite(hits), hits, -np.inf))
        cell_best[~np.isfinite(cell_best)] = np.nan
        best[cell_point[ok]] = cell_best[ok]
    return labels, n_agree, best


def resolve_labeling_matrix(n_points, n_markers, points, markers, solver_hit_rates=None):
    """Resolve the proposals for one frame into per-point labels and their evidence.

    Parameters
    ----------
    n_points : int
        Points in the frame.
    n_markers : int
        Markers of the model.
    points, markers : array-like of int, same length
        One entry per proposal: solver proposes ``points[k]`` for
        ``markers[k]``. Repeated identical proposals (several solvers
        agreeing) are expected.
    solver_hit_rates : array-like of float, same length, optional
        Hit rate of the proposing solver for that marker.

    Returns
    -------
    labels : ndarray of shape (n_points,), int64
        Marker index per point, ``-1`` for points left unlabeled.
    n_agree : ndarray of shape (n_points,), int64
        Solvers that proposed the point's label (0 for unlabeled points).
    best_hit_rate : ndarray of shape (n_points,)
        Highest hit rate among them (NaN for unlabeled points or without
        ``solver_hit_rates``).

    Examples
    --------
    >>> from sklearn_mocap.ensemble import resolve_labeling_matrix
    >>> labels, n_agree, _ = resolve_labeling_matrix(
    ...     4, 3, points=[0, 0, 1, 2, 3], markers=[0, 0, 1, 2, 2])
    >>> labels.tolist(), n_agree.tolist()       # marker 2: two points, ambiguous
    ([0, 1, -1, -1], [2, 1, 0, 0])
    """
    return resolve_proposals(np.zeros(int(n_points), dtype=np.int64), points, markers, n_markers, solver_hit_rates)

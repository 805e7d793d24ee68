"""Geometric feature kernels: the scalar functions that weak classifiers test.

A *feature* is one geometric function ("kind") applied to an ordered tuple of
markers. Its value is computed from the 3-D positions of those markers, either
the labeled markers of a training frame (:func:`evaluate_features`, one row per
frame) or the points of a cloud that a tree search has assigned to them
(:func:`feature_value`). Both paths run the same compiled arithmetic, so the
value a solver sees for a correctly labeled frame is bitwise the value the
verifier learned its interval from.

Kinds
-----
Integer codes, in this order (``A, B, C, D`` are the tuple's points, ``v`` is
the vertical axis, ``(h1, h2)`` the horizontal axes in cyclic order after
``v``: ``v=2 -> (x, y)``, ``v=1 -> (z, x)``, ``v=0 -> (y, z)``, so that a
positive sign is a right-handed turn about ``+v``):

============================  =====  ===========================================
kind                          arity  value
============================  =====  ===========================================
``DISTANCE = 0``              2      ``|AB|``
``HEIGHT_DIFFERENCE = 1``     2      ``A_v - B_v``
``ELEVATION = 2``             2      ``(A_v - B_v) / |AB|``, sine of the
                                     segment's elevation
``ANGLE = 3``                 3      angle at ``A`` between ``AB`` and ``AC``,
                                     ``arccos`` of the cosine clipped to [-1, 1]
``HORIZONTAL_CHIRALITY = 4``  3      ``(u_h1 w_h2 - u_h2 w_h1) / (|AB| |AC|)``
                                     with ``u = B - A``, ``w = C - A``: the
                                     vertical component of the cross product of
                                     the horizontal projections, normalised by
                                     the 3-D lengths; in [-1, 1]
``SIMILARITY_RATIO = 5``      4      ``2 (|AB| - |CD|) / (|AB| + |CD|)``;
                                     in [-2, 2]
``SIGNED_VOLUME = 6``         4      ``det[B-A, C-A, D-A] / (|AB| |AC| |AD|)``;
                                     in [-1, 1]
============================  =====  ===========================================

Every kind is unchanged by a translation and by a rotation about the vertical
axis. Under a reflection that keeps the vertical axis (left-right mirror)
distances, height differences, elevations, angles and ratios are unchanged,
while the two chirality kinds change sign: they are what tells a labeling from
its mirror image. All kinds but distance and height difference are scale-free.

Missing and degenerate values
-----------------------------
A missing marker is a row of NaN; NaN propagates to the value. A value whose
denominator is a length below :data:`EPS` (coincident points; for the ratio,
``|AB| + |CD|``) is NaN too. NaN fails every interval test, which is what a
weak classifier should do with a value it cannot compute.

Kernels trust their inputs: C-contiguous float64 points, int64 kinds and
indices in range (unused tuple slots hold -1 and are never read). An unknown
kind code gives NaN. Validation is done by :mod:`sklearn_mocap.features`.
No ``fastmath``: the values must be reproducible bit for bit.
"""

import numpy as np
from numba import njit, prange

__all__ = [
    "DISTANCE",
    "HEIGHT_DIFFERENCE",
    "ELEVATION",
    "ANGLE",
    "HORIZONTAL_CHIRALITY",
    "SIMILARITY_RATIO",
    "SIGNED_VOLUME",
    "N_KINDS",
    "KIND_NAMES",
    "KIND_ARITY",
    "EPS",
    "horizontal_axes",
    "segment_length",
    "ratio_of_lengths",
    "feature_value",
    "evaluate_features",
]

DISTANCE = 0
HEIGHT_DIFFERENCE = 1
ELEVATION = 2
ANGLE = 3
HORIZONTAL_CHIRALITY = 4
SIMILARITY_RATIO = 5
SIGNED_VOLUME = 6

N_KINDS = 7
KIND_NAMES = (
    "distance",
    "height_difference",
    "elevation",
    "angle",
    "horizontal_chirality",
    "similarity_ratio",
    "signed_volume",
)
KIND_ARITY = np.array([2, 2, 2, 3, 3, 4, 4], dtype=np.int64)

#: Lengths below this (in the data's unit) make a denominator degenerate.
EPS = 1e-12


@njit(cache=True, inline="always")
def horizontal_axes(axis):
    """The two horizontal axes ``(h1, h2)`` for vertical ``axis``, in cyclic order.

    ``(h1, h2, axis)`` is an even permutation of ``(0, 1, 2)``, so ``e_h1 x
    e_h2 = +e_axis``: a positive chirality is a counter-clockwise turn seen from
    above.

    Examples
    --------
    >>> from sklearn_mocap._kernels.geometry import horizontal_axes
    >>> [horizontal_axes(v) for v in (2, 1, 0)]
    [(0, 1), (2, 0), (1, 2)]
    """
    return (axis + 1) % 3, (axis + 2) % 3


@njit(cache=True, inline="always")
def segment_length(p, a, b):
    """``|AB|`` for rows ``a`` and ``b`` of ``p``; the same bits for ``(b, a)``.

    Every length of every kind is computed this way, so a caller that keeps
    a table of these (e.g. per-frame pairwise distances in a search) gets the
    values of :func:`feature_value` exactly.

    Examples
    --------
    >>> import numpy as np
    >>> from sklearn_mocap._kernels.geometry import segment_length
    >>> float(segment_length(np.array([[0.0, 0, 0], [1, 2, 2]]), 1, 0))
    3.0
    """
    dx = p[b, 0] - p[a, 0]
    dy = p[b, 1] - p[a, 1]
    dz = p[b, 2] - p[a, 2]
    return np.sqrt(dx * dx + dy * dy + dz * dz)


@njit(cache=True, inline="always")
def _height_difference(p, a, b, axis):
    return p[a, axis] - p[b, axis]


@njit(cache=True, inline="always")
def _elevation(p, a, b, axis):
    length = segment_length(p, a, b)
    if length < EPS:
        return np.nan
    return (p[a, axis] - p[b, axis]) / length


@njit(cache=True, inline="always")
def _angle(p, a, b, c):
    ux = p[b, 0] - p[a, 0]
    uy = p[b, 1] - p[a, 1]
    uz = p[b, 2] - p[a, 2]
    wx = p[c, 0] - p[a, 0]
    wy = p[c, 1] - p[a, 1]
    wz = p[c, 2] - p[a, 2]
    lu = np.sqrt(ux * ux + uy * uy + uz * uz)
    lw = np.sqrt(wx * wx + wy * wy + wz * wz)
    if lu < EPS or lw < EPS:
        return np.nan
    cosine = (ux * wx + uy * wy + uz * wz) / (lu * lw)
    # Rounding can push |cosine| past 1 for (anti)parallel segments; NaN
    # fails both comparisons and stays NaN.
    if cosine > 1.0:
        cosine = 1.0
    elif cosine < -1.0:
        cosine = -1.0
    return np.arccos(cosine)


@njit(cache=True, inline="always")
def _horizontal_chirality(p, a, b, c, axis):
    h1 = (axis + 1) % 3
    h2 = (axis + 2) % 3
    lu = segment_length(p, a, b)
    lw = segment_length(p, a, c)
    if lu < EPS or lw < EPS:
        return np.nan
    u1 = p[b, h1] - p[a, h1]
    u2 = p[b, h2] - p[a, h2]
    w1 = p[c, h1] - p[a, h1]
    w2 = p[c, h2] - p[a, h2]
    return (u1 * w2 - u2 * w1) / (lu * lw)


@njit(cache=True, inline="always")
def ratio_of_lengths(l1, l2):
    """The similarity ratio ``2 (l1 - l2) / (l1 + l2)`` of two segment lengths.

    NaN when ``l1 + l2 < EPS``. What :data:`SIMILARITY_RATIO` computes from
    :func:`segment_length` values.

    Examples
    --------
    >>> from sklearn_mocap._kernels.geometry import ratio_of_lengths
    >>> ratio_of_lengths(3.0, 1.0)
    1.0
    """
    total = l1 + l2
    if total < EPS:
        return np.nan
    return 2.0 * (l1 - l2) / total


@njit(cache=True, inline="always")
def _similarity_ratio(p, a, b, c, d):
    return ratio_of_lengths(segment_length(p, a, b), segment_length(p, c, d))


@njit(cache=True, inline="always")
def _signed_volume(p, a, b, c, d):
    ux = p[b, 0] - p[a, 0]
    uy = p[b, 1] - p[a, 1]
    uz = p[b, 2] - p[a, 2]
    vx = p[c, 0] - p[a, 0]
    vy = p[c, 1] - p[a, 1]
    vz = p[c, 2] - p[a, 2]
    wx = p[d, 0] - p[a, 0]
    wy = p[d, 1] - p[a, 1]
    wz = p[d, 2] - p[a, 2]
    lu = np.sqrt(ux * ux + uy * uy + uz * uz)
    lv = np.sqrt(vx * vx + vy * vy + vz * vz)
    lw = np.sqrt(wx * wx + wy * wy + wz * wz)
    if lu < EPS or lv < EPS or lw < EPS:
        return np.nan
    det = ux * (vy * wz - vz * wy) - uy * (vx * wz - vz * wx) + uz * (vx * wy - vy * wx)
    return det / (lu * lv * lw)


@njit(cache=True, inline="always")
def feature_value(kind, points, i0, i1, i2, i3, axis):
    """Value of one feature on rows ``i0..i3`` of ``points``.

    Inlined into njit callers (``inline='always'``): the tree search calls it
    with the cloud and the indices of the points assigned to the feature's
    markers, batch evaluation with a row of marker coordinates and the
    feature's marker indices; both get the same bits for the same points.

    Parameters
    ----------
    kind : int
        Kind code, ``0 <= kind < N_KINDS``; an unknown code gives NaN.
    points : ndarray of shape (n, 3), float64
        Marker coordinates (NaN rows for absent markers) or cloud points.
    i0, i1, i2, i3 : int
        Row indices of the points ``A, B, C, D``; the slots past the kind's
        arity are ignored (pass -1).
    axis : int
        The vertical axis, 0, 1 or 2.

    Returns
    -------
    value : float
        NaN for a missing point or a degenerate denominator.

    Examples
    --------
    >>> import numpy as np
    >>> from sklearn_mocap._kernels.geometry import feature_value, ANGLE, HORIZONTAL_CHIRALITY
    >>> pts = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]])
    >>> float(np.degrees(feature_value(ANGLE, pts, 0, 1, 2, -1, 2)))
    90.0
    >>> feature_value(HORIZONTAL_CHIRALITY, pts, 0, 1, 2, -1, 2)  # counter-clockwise from above
    1.0
    >>> feature_value(HORIZONTAL_CHIRALITY, pts, 0, 2, 1, -1, 2)
    -1.0
    """
    if kind == DISTANCE:
        return segment_length(points, i0, i1)
    if kind == HEIGHT_DIFFERENCE:
        return _height_difference(points, i0, i1, axis)
    if kind == ELEVATION:
        return _elevation(points, i0, i1, axis)
    if kind == ANGLE:
        return _angle(points, i0, i1, i2)
    if kind == HORIZONTAL_CHIRALITY:
        return _horizontal_chirality(points, i0, i1, i2, axis)
    if kind == SIMILARITY_RATIO:
        return _similarity_ratio(points, i0, i1, i2, i3)
    if kind == SIGNED_VOLUME:
        return _signed_volume(points, i0, i1, i2, i3)
    return np.nan


@njit(parallel=True, cache=True)
def evaluate_features(marker_points, kinds, tuples, axis):
    """Values of many features on many labeled frames, in parallel over rows.

    Parameters
    ----------
    marker_points : ndarray of shape (n_rows, n_markers, 3), float64
        Marker coordinates per row, NaN rows for absent markers.
    kinds : ndarray of shape (n_features,), int64
        Kind code of every feature.
    tuples : ndarray of shape (n_features, 4), int64
        Marker indices of every feature, -1 in the unused slots.
    axis : int
        The vertical axis, 0, 1 or 2.

    Returns
    -------
    values : ndarray of shape (n_rows, n_features), float64
        ``values[r, f] == feature_value(kinds[f], marker_points[r], *tuples[f],
        axis)`` exactly; NaN where a needed marker is absent or the value is
        degenerate.

    Examples
    --------
    >>> import numpy as np
    >>> from sklearn_mocap._kernels.geometry import evaluate_features, DISTANCE, HEIGHT_DIFFERENCE
    >>> markers = np.array([[[0.0, 0, 0], [3, 4, 0]], [[0.0, 0, 1], [np.nan] * 3]])
    >>> kinds = np.array([DISTANCE, HEIGHT_DIFFERENCE])
    >>> tuples = np.array([[0, 1, -1, -1], [0, 1, -1, -1]])
    >>> evaluate_features(markers, kinds, tuples, 2)
    array([[ 5.,  0.],
           [nan, nan]])
    """
    n_rows = marker_points.shape[0]
    n_features = kinds.shape[0]
    out = np.empty((n_rows, n_features), dtype=np.float64)
    for r in prange(n_rows):
        pts = marker_points[r]
        for f in range(n_features):
            out[r, f] = feature_value(
                kinds[f], pts, tuples[f, 0], tuples[f, 1], tuples[f, 2], tuples[f, 3], axis
            )
    return out

"""The feature pool: every geometric function applied to every marker tuple.

A weak classifier of the verifier tests one *feature*, a geometric kind (see
:mod:`sklearn_mocap._kernels.geometry`) applied to a tuple of model markers.
:func:`build_feature_pool` enumerates them all for a marker model, once each:
two tuples whose values are equal, or equal up to sign, for every
configuration of the markers give one feature. :class:`FeaturePool` holds the
result as flat arrays (kind codes and ``-1``-padded marker tuples) that the
compiled kernels take directly, and evaluates it on labeled frames.

Marker indices are always those of the full marker model, also in a pool
restricted to a subset of markers (:meth:`FeaturePool.subset`), so values
computed once on the full model can be reused by partial solvers.
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass, field
from itertools import combinations

import numpy as np

from ._kernels import geometry as _geometry
from ._kernels.geometry import KIND_ARITY, KIND_NAMES, N_KINDS
from .frames import check_marker_arrays
from .markers import _axis_index

__all__ = ["FeaturePool", "build_feature_pool", "KIND_NAMES"]


def _kind_codes(kinds) -> np.ndarray:
    """Kind codes from codes or names, sorted and unique."""
    if isinstance(kinds, (str, numbers.Integral)):
        kinds = [kinds]
    codes = []
    for kind in kinds:
        if isinstance(kind, str):
            if kind not in KIND_NAMES:
                raise ValueError(
                    f"Unknown feature kind {kind!r}; known kinds: {', '.join(KIND_NAMES)}."
                )
            codes.append(KIND_NAMES.index(kind))
        elif isinstance(kind, numbers.Integral) and not isinstance(kind, bool):
            if not 0 <= int(kind) < N_KINDS:
                raise ValueError(f"Feature kind codes lie in 0..{N_KINDS - 1}; got {kind}.")
            codes.append(int(kind))
        else:
            raise ValueError(f"A feature kind is a name or an int code; got {kind!r}.")
    return np.unique(np.array(codes, dtype=np.int64))


def _readonly(arr: np.ndarray) -> np.ndarray:
    arr = np.array(arr, copy=True, order="C")
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class FeaturePool:
    """Features as flat arrays: a kind code and a marker tuple per feature.

    Parameters
    ----------
    kinds : array-like of shape (n_features,), int
        Kind code of every feature (``sklearn_mocap._kernels.geometry``).
    tuples : array-like of shape (n_features, 4), int
        Marker indices ``(A, B, C, D)`` of every feature in the full model's
        numbering, ``-1`` in the slots past the kind's arity.
    arity : array-like of shape (n_features,), int, optional
        Number of markers of every feature; derived from ``kinds`` when
        omitted, checked against it otherwise.
    n_markers : int, optional
        Size of the marker model; by default one more than the largest marker
        index used.

    Attributes
    ----------
    n_features : int
        Number of features.

    Notes
    -----
    The arrays are stored as read-only C-contiguous int64 copies, ready to be
    passed to numba kernels. Every tuple is checked: indices in range, the
    markers of a feature distinct (for the similarity ratio, within each of
    its two segments, and the two segments different).

    Examples
    --------
    >>> from sklearn_mocap.features import build_feature_pool
    >>> pool = build_feature_pool(3, kinds=["distance", "angle"])
    >>> pool.n_features
    6
    >>> pool.describe(["LASI", "RASI", "SACR"]).loc[[0, 3]]
           kind         markers  arity
    0  distance       LASI-RASI      2
    3     angle  LASI-RASI-SACR      3
    """

    kinds: np.ndarray
    tuples: np.ndarray
    arity: np.ndarray = None
    n_markers: int = field(default=None)

    def __post_init__(self):
        kinds = np.asarray(self.kinds)
        tuples = np.asarray(self.tuples)
        if kinds.size == 0:
            kinds = kinds.reshape(0)
            tuples = tuples.reshape(0, 4)
        if kinds.ndim != 1 or (kinds.size and kinds.dtype.kind not in "iu"):
            raise ValueError(f"kinds must be a 1-D integer array; got {kinds.dtype} {kinds.shape}.")
        if tuples.ndim != 2 or tuples.shape != (kinds.size, 4):
            raise ValueError(
                f"tuples must have shape (n_features, 4) = ({kinds.size}, 4); got {tuples.shape}."
            )
        if tuples.size and tuples.dtype.kind not in "iu":
            raise ValueError(f"tuples must be integers; got dtype {tuples.dtype}.")
        kinds = kinds.astype(np.int64)
        tuples = tuples.astype(np.int64)
        bad = (kinds < 0) | (kinds >= N_KINDS)
        if bad.any():
            raise ValueError(f"Unknown feature kind code {int(kinds[bad][0])}; codes lie in 0..{N_KINDS - 1}.")
        arity = KIND_ARITY[kinds]
        if self.arity is not None:
            given = np.asarray(self.arity)
            if given.shape != arity.shape or not np.array_equal(given, arity):
                raise ValueError("arity does not match the arity of the kinds.")
        used = np.arange(4)[None, :] < arity[:, None]
        if np.any(tuples[~used] != -1):
            f = int(np.flatnonzero((tuples != -1) & ~used)[0] // 4)
            raise ValueError(f"Feature {f}: slots past the kind's arity must hold -1; got {tuples[f].tolist()}.")
        if np.any(tuples[used] < 0):
            f = int(np.argwhere((tuples < 0) & used)[0, 0])
            raise ValueError(f"Feature {f}: marker indices must be >= 0; got {tuples[f].tolist()}.")
        _check_distinct(kinds, tuples)
        top = int(tuples.max()) + 1 if tuples.size else 0
        n_markers = self.n_markers
        if n_markers is None:
            n_markers = top
        elif not isinstance(n_markers, numbers.Integral) or isinstance(n_markers, bool):
            raise ValueError(f"n_markers must be an int; got {n_markers!r}.")
        elif n_markers < top:
            raise ValueError(f"A feature uses marker {top - 1} but n_markers is {n_markers}.")
        object.__setattr__(self, "kinds", _readonly(kinds))
        object.__setattr__(self, "tuples", _readonly(tuples))
        object.__setattr__(self, "arity", _readonly(arity))
        object.__setattr__(self, "n_markers", int(n_markers))

    # Arrays make the generated __eq__/__hash__ unusable: compare by content.
    def __eq__(self, other):
        if not isinstance(other, FeaturePool):
            return NotImplemented
        return (
            self.n_markers == other.n_markers
            and np.array_equal(self.kinds, other.kinds)
            and np.array_equal(self.tuples, other.tuples)
        )

    def __hash__(self):
        return hash((self.n_markers, self.kinds.tobytes(), self.tuples.tobytes()))

    def __repr__(self):
        counts = np.bincount(self.kinds, minlength=N_KINDS)
        shown = ", ".join(f"{KIND_NAMES[k]}={c}" for k, c in enumerate(counts) if c)
        return f"FeaturePool(n_features={self.n_features}, n_markers={self.n_markers}; {shown or 'empty'})"

    def __reduce__(self):
        # Rebuild through the constructor so the arrays come back read-only.
        return (type(self), (np.array(self.kinds), np.array(self.tuples), None, self.n_markers))

    @property
    def n_features(self) -> int:
        return int(self.kinds.shape[0])

    @property
    def max_marker(self) -> int:
        """Largest marker index used by a feature, -1 for an empty pool."""
        return int(self.tuples.max()) if self.tuples.size else -1

    def markers_needed(self, f) -> np.ndarray:
        """Sorted distinct marker indices that feature ``f`` needs.

        Examples
        --------
        >>> from sklearn_mocap.features import FeaturePool
        >>> pool = FeaturePool([5], [[0, 1, 0, 2]])  # similarity ratio |AB| vs |AC|
        >>> pool.markers_needed(0).tolist()
        [0, 1, 2]
        """
        f = _feature_index(f, self.n_features)
        return np.unique(self.tuples[f, : self.arity[f]])

    def describe(self, marker_names=None):
        """One row per feature: kind name, markers joined by ``-``, arity.

        Parameters
        ----------
        marker_names : sequence of str or MarkerModel, optional
            Names of the model's markers; marker indices are shown when
            omitted.

        Returns
        -------
        table : pandas.DataFrame
            Columns ``kind``, ``markers``, ``arity``; the index is the feature
            index in the pool.

        Examples
        --------
        >>> from sklearn_mocap.features import build_feature_pool
        >>> build_feature_pool(2, kinds="elevation").describe(["LANK", "LTOE"])
                kind    markers  arity
        0  elevation  LANK-LTOE      2
        """
        import pandas as pd

        names = getattr(marker_names, "names", marker_names)
        if names is None:
            names = [str(j) for j in range(self.n_markers)]
        names = [str(n) for n in names]
        if len(names) <= self.max_marker:
            raise ValueError(
                f"Got {len(names)} marker names but the pool uses marker index {self.max_marker}."
            )
        markers = [
            "-".join(names[j] for j in row[:a]) for row, a in zip(self.tuples.tolist(), self.arity.tolist())
        ]
        return pd.DataFrame(
            {
                "kind": [KIND_NAMES[k] for k in self.kinds.tolist()],
                "markers": markers,
                "arity": self.arity.copy(),
            }
        )

    def evaluate(self, marker_points, axis="z") -> np.ndarray:
        """Value of every feature on every row of marker arrays.

        Parameters
        ----------
        marker_points : array-like of shape (n_rows, n_markers, 3)
            Labeled marker positions (model numbering), NaN rows for absent
            markers.
        axis : {'x', 'y', 'z'} or int, default='z'
            The vertical axis.

        Returns
        -------
        values : ndarray of shape (n_rows, n_features)
            NaN where a needed marker is absent or the value is degenerate.

        Examples
        --------
        >>> import numpy as np
        >>> from sklearn_mocap.features import build_feature_pool
        >>> pool = build_feature_pool(3, kinds=["distance", "horizontal_chirality"])
        >>> markers = np.array([[[0.0, 0, 0], [1, 0, 0], [0, 1, 0]]])
        >>> pool.evaluate(markers, axis="z").round(3)
        array([[ 1.   ,  1.   ,  1.414,  1.   , -0.707,  0.707]])
        """
        arr = check_marker_arrays(marker_points)
        if arr.shape[1] <= self.max_marker:
            raise ValueError(
                f"Marker arrays hold {arr.shape[1]} markers but the pool uses marker index "
                f"{self.max_marker}."
            )
        return _geometry.evaluate_features(arr, self.kinds, self.tuples, _axis_index(axis))

    def evaluable(self, assigned) -> np.ndarray:
        """Which features have all of their markers assigned.

        Parameters
        ----------
        assigned : array-like of bool, shape (..., n_markers)
            Mask of the assigned (or present) markers; leading dimensions,
            for example one row per frame, are kept.

        Returns
        -------
        mask : ndarray of bool, shape (..., n_features)

        Examples
        --------
        >>> from sklearn_mocap.features import build_feature_pool
        >>> pool = build_feature_pool(3, kinds="distance")
        >>> pool.evaluable([True, False, True]).tolist()
        [False, True, False]
        """
        assigned = np.asarray(assigned)
        if assigned.dtype != bool:
            raise ValueError(
                f"assigned must be a boolean mask over markers; got dtype {assigned.dtype} "
                "(use subset() for marker indices)."
            )
        if assigned.ndim == 0 or assigned.shape[-1] <= self.max_marker:
            raise ValueError(
                f"assigned must have a last dimension of at least {self.max_marker + 1} markers; "
                f"got shape {assigned.shape}."
            )
        # Pad with True so that the -1 slots read a marker that is always there.
        padded = np.concatenate([assigned, np.ones(assigned.shape[:-1] + (1,), dtype=bool)], axis=-1)
        return padded[..., self.tuples].all(axis=-1)

    def subset(self, marker_indices, *, return_index=False):
        """The features whose markers all belong to ``marker_indices``.

        Marker indices stay in the full model's numbering, and the order of
        the features is kept, so ``values[:, index]`` of the full pool are the
        values of the subset.

        Parameters
        ----------
        marker_indices : array-like of int
            The markers of a partial solver, full-model indices.
        return_index : bool, default=False
            Also return the positions of the kept features in this pool.

        Returns
        -------
        pool : FeaturePool
        index : ndarray of shape (n_kept,), int64
            Only when ``return_index=True``.

        Examples
        --------
        >>> from sklearn_mocap.features import build_feature_pool
        >>> pool = build_feature_pool(4, kinds="distance")
        >>> sub, index = pool.subset([1, 3, 2], return_index=True)
        >>> sub.tuples[:, :2].tolist(), index.tolist()
        ([[1, 2], [1, 3], [2, 3]], [3, 4, 5])
        """
        idx = np.asarray(marker_indices)
        if idx.size and (idx.dtype.kind not in "iu" or idx.ndim != 1):
            raise ValueError("marker_indices must be a 1-D sequence of marker indices.")
        idx = idx.astype(np.int64).reshape(-1)
        if np.any(idx < 0):
            raise ValueError(f"Marker indices must be >= 0; got {idx.tolist()}.")
        size = max(self.n_markers, int(idx.max()) + 1 if idx.size else 0)
        mask = np.zeros(size, dtype=bool)
        mask[idx] = True
        index = np.flatnonzero(self.evaluable(mask)).astype(np.int64)
        pool = self.take(index)
        return (pool, index) if return_index else pool

    def take(self, index) -> "FeaturePool":
        """The pool of the features at positions ``index`` (for example a verifier's selection).

        Examples
        --------
        >>> from sklearn_mocap.features import build_feature_pool
        >>> build_feature_pool(15).take([0, 105])
        FeaturePool(n_features=2, n_markers=15; distance=1, height_difference=1)
        """
        index = np.asarray(index, dtype=np.int64).reshape(-1)
        return FeaturePool(self.kinds[index], self.tuples[index], None, self.n_markers)

    def completion_schedule(self, order):
        """When each feature becomes testable as markers are assigned in ``order``.

        A tree search that assigns ``order[0]``, then ``order[1]``, ... can test
        feature ``f`` as soon as its last marker is assigned (paper Sec. 3.4).

        Parameters
        ----------
        order : array-like of int
            Distinct marker indices in assignment order.

        Returns
        -------
        features : ndarray of int64
            Feature indices grouped by depth (pool order within a depth);
            features using a marker not in ``order`` are left out.
        offsets : ndarray of shape (len(order) + 1,), int64
            ``features[offsets[d]:offsets[d + 1]]`` become testable when
            ``order[d]`` is assigned.

        Examples
        --------
        >>> from sklearn_mocap.features import build_feature_pool
        >>> pool = build_feature_pool(3, kinds="distance")  # 0-1, 0-2, 1-2
        >>> features, offsets = pool.completion_schedule([2, 0, 1])
        >>> features.tolist(), offsets.tolist()
        ([1, 0, 2], [0, 0, 1, 3])
        """
        order = np.asarray(order)
        if order.size and (order.dtype.kind not in "iu" or order.ndim != 1):
            raise ValueError("order must be a 1-D sequence of marker indices.")
        order = order.astype(np.int64).reshape(-1)
        if np.any(order < 0) or np.unique(order).size != order.size:
            raise ValueError(f"order must hold distinct marker indices >= 0; got {order.tolist()}.")
        size = max(self.max_marker + 1, int(order.max()) + 1 if order.size else 0)
        # Position of each marker in the order; -1 = never assigned, -2 = unused slot.
        position = np.full(size + 1, -1, dtype=np.int64)
        position[-1] = -2
        position[order] = np.arange(order.size)
        pos = position[self.tuples]
        complete = ~(pos == -1).any(axis=1)
        depth = pos.max(axis=1) if self.n_features else np.zeros(0, dtype=np.int64)
        features = np.flatnonzero(complete)
        features = features[np.argsort(depth[features], kind="stable")].astype(np.int64)
        offsets = np.zeros(order.size + 1, dtype=np.int64)
        np.cumsum(np.bincount(depth[features], minlength=order.size), out=offsets[1:])
        return features, offsets


def _feature_index(f, n_features: int) -> int:
    if not isinstance(f, numbers.Integral) or isinstance(f, bool):
        raise ValueError(f"A feature index is an int; got {f!r}.")
    if not -n_features <= f < n_features:
        raise IndexError(f"Feature index {f} out of range for a pool of {n_features} features.")
    return int(f)


def _check_distinct(kinds, tuples):
    """Reject tuples that repeat a marker where the kind needs distinct ones."""
    a, b, c, d = tuples.T
    ratio = kinds == _geometry.SIMILARITY_RATIO
    arity = KIND_ARITY[kinds]
    bad = a == b
    bad |= (arity >= 3) & ~ratio & ((a == c) | (b == c))
    bad |= (arity == 4) & ~ratio & ((a == d) | (b == d) | (c == d))
    # A ratio compares two segments: each a real segment, and not the same one.
    same_segment = ((a == c) & (b == d)) | ((a == d) & (b == c))
    bad |= ratio & ((c == d) | same_segment)
    if bad.any():
        f = int(np.flatnonzero(bad)[0])
        raise ValueError(
            f"Feature {f} ({KIND_NAMES[kinds[f]]}) repeats a marker: {tuples[f].tolist()}."
        )


def _combinations(n: int, k: int) -> np.ndarray:
    return np.array(list(combinations(range(n), k)), dtype=np.int64).reshape(-1, k)


def _apex_combinations(n: int, k: int) -> np.ndarray:
    """``(apex, *others)`` with ``others`` a sorted k-set not containing the apex."""
    rows = [(a,) + rest for a in range(n) for rest in combinations([j for j in range(n) if j != a], k)]
    return np.array(rows, dtype=np.int64).reshape(-1, k + 1)


def _pad(rows: np.ndarray) -> np.ndarray:
    out = np.full((rows.shape[0], 4), -1, dtype=np.int64)
    out[:, : rows.shape[1]] = rows
    return out


def build_feature_pool(n_markers, kinds=None, *, volume_apex="first") -> FeaturePool:
    """Every feature of a marker model, each distinct function once.

    Tuples whose values agree, or agree up to sign, on every configuration
    of the markers are one feature (the interval test of the negated value is
    the same test):

    - distance, height difference, elevation: pairs ``(A, B)`` with
      ``A < B`` (``|AB| = |BA|``; the other two only change sign);
    - angle: apex ``A`` times a pair ``B < C`` without ``A``;
    - horizontal chirality: apex ``A`` times a pair ``B < C`` without ``A``
      (swapping ``B`` and ``C`` flips the sign). The three apexes of a
      triangle are kept as three features: the signed area is the same but
      the value is ``n_v sin(angle at the apex)`` (``n_v`` the vertical
      component of the triangle's unit normal), a different function for
      each apex, each with its own interval; all three carry the mirror sign;
    - similarity ratio: pairs of segments ``{A, B} < {C, D}`` in
      lexicographic order, including segments that share a marker (swapping
      the segments flips the sign);
    - signed volume: one per 4-set ``A < B < C < D`` with the smallest
      marker as the apex (``volume_apex='first'``); any reordering of the
      other three only flips the sign. The other apexes give the same sign
      and other normalisations, at four times the count, so they are only
      added with ``volume_apex='all'`` (apex ``A`` times ``B < C < D``).

    Parameters
    ----------
    n_markers : int
        Number of markers of the model.
    kinds : sequence of str or int, str or int, optional
        The kinds to include (names of ``KIND_NAMES`` or codes); all by
        default.
    volume_apex : {'first', 'all'}, default='first'
        Which apexes of a 4-set give a signed volume feature.

    Returns
    -------
    pool : FeaturePool
        Sorted by kind code, then lexicographically by tuple.

    Notes
    -----
    With ``P = n (n - 1) / 2`` pairs, the counts per kind are ``P`` for the
    three pair kinds, ``n C(n-1, 2)`` for angle and chirality, ``C(P, 2)``
    for the ratio and ``C(n, 4)`` (or ``4 C(n, 4)``) for the volume: 9,870
    features for the 15 Helen Hayes markers.

    Examples
    --------
    >>> from sklearn_mocap.features import build_feature_pool
    >>> pool = build_feature_pool(15)
    >>> pool
    FeaturePool(n_features=9870, n_markers=15; distance=105, height_difference=105, elevation=105, angle=1365, horizontal_chirality=1365, similarity_ratio=5460, signed_volume=1365)
    >>> from sklearn_mocap.markers import HELEN_HAYES
    >>> pool.describe(HELEN_HAYES).loc[[315, 9869]]
                   kind              markers  arity
    315           angle       LASI-RASI-SACR      3
    9869  signed_volume  LHEE-RHEE-LTOE-RTOE      4
    """
    if not isinstance(n_markers, numbers.Integral) or isinstance(n_markers, bool) or n_markers < 0:
        raise ValueError(f"n_markers must be a non-negative int; got {n_markers!r}.")
    if volume_apex not in ("first", "all"):
        raise ValueError(f"volume_apex must be 'first' or 'all'; got {volume_apex!r}.")
    n = int(n_markers)
    codes = np.arange(N_KINDS) if kinds is None else _kind_codes(kinds)
    pairs = _combinations(n, 2)
    blocks = []
    for code in codes.tolist():
        if code in (_geometry.DISTANCE, _geometry.HEIGHT_DIFFERENCE, _geometry.ELEVATION):
            rows = pairs
        elif code in (_geometry.ANGLE, _geometry.HORIZONTAL_CHIRALITY):
            rows = _apex_combinations(n, 2)
        elif code == _geometry.SIMILARITY_RATIO:
            # Pairs are in lexicographic order, so pair index order is tuple order.
            which = _combinations(pairs.shape[0], 2)
            rows = np.hstack([pairs[which[:, 0]], pairs[which[:, 1]]]).reshape(-1, 4)
        else:
            rows = _combinations(n, 4) if volume_apex == "first" else _apex_combinations(n, 3)
        blocks.append((np.full(rows.shape[0], code, dtype=np.int64), _pad(rows)))
    if blocks:
        all_kinds = np.concatenate([k for k, _ in blocks])
        all_tuples = np.concatenate([t for _, t in blocks])
    else:
        all_kinds, all_tuples = np.zeros(0, dtype=np.int64), np.zeros((0, 4), dtype=np.int64)
    return FeaturePool(all_kinds, all_tuples, None, n)

"""The verifier: is this (partial) labeling of a frame correct? (paper Sec. 3.2-3.3)

A labeling is presented as one table row: the coordinates of the points
assigned to the markers, in model order (``3 * n_markers`` columns), NaN for a
marker the partial labeling leaves unassigned. Geometric features of small
marker tuples (distances, angles, ratios, height differences and the chirality
terms that tell left from right) each give a weak classifier: accept when the
value lies in the interval it takes over correct training labelings (Eq. 1).
A tailored AdaBoost picks a small ensemble of them that rejects permuted
labelings; the tree-search solver prunes with exactly that ensemble.
"""

from __future__ import annotations

import numbers
import warnings
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
from sklearn.base import BaseEstimator, ClassifierMixin, _fit_context
from sklearn.utils import Bunch, check_random_state
from sklearn.utils._param_validation import Interval, StrOptions
from sklearn.utils.multiclass import check_classification_targets, type_of_target
from sklearn.utils.validation import _check_sample_weight, check_is_fitted, validate_data

from ._kernels.boosting import (
    ensemble_scores,
    feature_ranges,
    rejection_matrix,
    select_weak_classifiers,
)
from ._kernels.geometry import KIND_NAMES, evaluate_features
from .features import FeaturePool, build_feature_pool
from .frames import check_marker_arrays
from .markers import MarkerModel, get_marker_model
from .simulation import mirror_swap, permute_labels
from .utils import numba_threads

__all__ = ["FeatureEvidence", "GeometricAdaBoostVerifier", "make_verifier_table"]


def _resolve_model(markers, vertical_axis, n_markers: int) -> MarkerModel:
    """The verifier's marker model; ``markers=None`` names the column triplets m0, m1, ..."""
    if markers is None:
        model = MarkerModel(tuple(f"m{j}" for j in range(n_markers)), "z" if vertical_axis is None else vertical_axis)
    else:
        model = get_marker_model(markers, vertical_axis)
    if model.n_markers != n_markers:
        raise ValueError(
            f"X has {3 * n_markers} columns ({n_markers} markers x 3) but the marker model "
            f"has {model.n_markers} markers ({', '.join(model.names)})."
        )
    return model


def _as_marker_points(X: np.ndarray) -> np.ndarray:
    """Reshape a verifier table to ``(n_rows, n_markers, 3)`` and check its NaN pattern."""
    if X.shape[1] % 3 != 0:
        raise ValueError(
            "X must have 3 columns per marker (x, y, z in model order); got "
            f"n_features={X.shape[1]} columns, which is not a multiple of 3."
        )
    points = np.ascontiguousarray(X.reshape(X.shape[0], -1, 3), dtype=np.float64)
    nan = np.isnan(points)
    partial = nan.any(axis=2) & ~nan.all(axis=2)
    if partial.any():
        r, m = np.argwhere(partial)[0]
        raise ValueError(
            f"Row {r} has some but not all coordinates of marker {m} NaN; an unassigned "
            "marker has all three coordinates NaN."
        )
    return points


@dataclass
class FeatureEvidence:
    """What every verifier fitted from the same labeled frames shares.

    Attributes
    ----------
    model : MarkerModel
        The full marker model.
    pool : FeaturePool
        Every feature of the full model.
    lower, upper : ndarray of shape (n_pool_features,)
        Intervals over the correct labelings, tolerance included.
    reject : ndarray of shape (n_negatives, n_pool_features), uint8
        Which weak classifier rejects which negative.
    wrong : ndarray of shape (n_negatives, n_markers), bool
        Which markers each negative labels wrongly.
    carries_over : ndarray of shape (n_pool_features,), bool
        Features that pass the leave-one-person-out check.
    """

    model: MarkerModel
    pool: FeaturePool
    lower: np.ndarray
    upper: np.ndarray
    reject: np.ndarray
    wrong: np.ndarray
    carries_over: np.ndarray


@dataclass
class _SelectionProblem:
    """The input of the tailored AdaBoost: a pool, its intervals and the rejection matrix.

    ``reject`` has one column per feature of ``usable`` (indices into
    ``pool``) and one row per negative, weighted by ``severity``.
    """

    pool: FeaturePool
    lower: np.ndarray
    upper: np.ndarray
    usable: np.ndarray
    reject: np.ndarray
    severity: np.ndarray
    #: The array ``reject`` is the leading rows of, and how many rows of it
    #: are filled: mining rounds append in place while there is room.
    _rows: _RowBuffer | None = field(default=None, repr=False)

    def with_negatives(self, rows, severity, axis):
        """The problem with more negatives (``rows`` of shape (m, n_markers, 3)), e.g. mined by a search."""
        rows = np.ascontiguousarray(rows, dtype=np.float64)
        u = self.usable
        extra, _ = rejection_matrix(
            rows, self.pool.kinds[u], self.pool.tuples[u], self.lower[u], self.upper[u], axis, False
        )
        buffer = _RowBuffer.appended(self._rows, self.reject, extra)
        return _SelectionProblem(
            self.pool, self.lower, self.upper, u, buffer.array[: buffer.filled],
            np.r_[self.severity, np.asarray(severity, dtype=np.float64)], buffer,
        )


@dataclass
class _RowBuffer:
    """Rows of a rejection matrix with room for more.

    A fit's rejection matrix holds every negative (gigabytes for the full
    model with augmented copies), and each hard-negative mining round adds a
    few thousand rows: stacking a copy each round cost more than the AdaBoost.
    A problem appends in place only when it is the buffer's last view (its row
    count is what is filled), so an earlier problem's rows never change.
    """

    array: np.ndarray
    filled: int

    @classmethod
    def appended(cls, buffer, reject, extra):
        n, m = reject.shape[0], extra.shape[0]
        if buffer is None or buffer.filled != n or buffer.array.shape[0] < n + m:
            capacity = n + max(8 * m, n // 8)
            array = np.empty((capacity, reject.shape[1]), dtype=reject.dtype)
            array[:n] = reject
            buffer = cls(array, n)
        buffer.array[n : n + m] = extra
        buffer.filled = n + m
        return buffer


def _widened_intervals(lower, upper, margin):
    """Intervals widened on both sides by ``margin`` times their width (unbounded ones stay as they are)."""
    width = np.where(np.isfinite(upper - lower), upper - lower, 0.0)
    return lower - margin * width, upper + margin * width


class GeometricAdaBoostVerifier(ClassifierMixin, BaseEstimator):
    """Accept or reject (partial) labelings with geometric weak classifiers.

    The strong classifier of Jiménez Bascones, Graña and López-Guede (2019),
    Sec. 3.3: every geometric feature of the pool is a weak classifier that
    accepts a labeling when its value lies in the training interval
    ``[lower, upper]``; a tailored AdaBoost picks a small ensemble that
    rejects permuted labelings.

    Parameters
    ----------
    markers : str, sequence of str, MarkerModel or None, default=None
        The marker model of the columns (three, x y z, per marker).
        ``None``: markers ``m0, m1, ...`` with axis ``vertical_axis``.
    vertical_axis : {'x', 'y', 'z'}, int or None, default=None
        The axis pointing up (height differences, elevations, chirality).
        ``None`` keeps the marker model's axis.
    feature_kinds : {'scale-free', 'all'} or list of str, default='scale-free'
        The geometric functions of the pool, any of ``'distance'``,
        ``'height_difference'``, ``'elevation'``, ``'angle'``,
        ``'horizontal_chirality'``, ``'similarity_ratio'``, ``'signed_volume'``.
        ``'scale-free'``, all but the two in millimetres, carries over
        between people of other sizes (see :ref:`design_decisions`).
    tolerance : float, default=1.0
        Every interval widened on both sides by ``tolerance * (upper -
        lower)``. ``0`` is the paper's strict min/max; wider accepts more
        new people and more wrong labelings.
    interval_quantile : float in [0, 0.5), default=0.0
        Intervals from the ``q`` and ``1 - q`` quantiles (``0``: min and
        max), so that a few mislabeled training frames do not stretch them.
    target_false_acceptance : float in [0, 1), default=1e-3
        Selection stops once at most this share of the training negatives
        is still accepted.
    max_features : int, default=100
        Most weak classifiers to select.
    min_group_acceptance : float in [0, 1], default=0.99
        With ``groups`` in ``fit``: a feature joins only if, for every
        person, the interval from the other people accepts this share of
        that person's correct labelings, which keeps out features that tell
        people apart rather than labelings.
    batch_size : int, default=256
        Negatives presented between two selections (the paper's Sec. 3.3).
    random_state : int, RandomState instance or None, default=None
        Order in which the negatives are presented.
    n_jobs : int or None, default=None
        Threads for the feature kernels; results do not depend on it.

    Attributes
    ----------
    classes_ : ndarray of shape (2,)
        ``classes_[1]`` (1 for 0/1 targets) is "correct labeling".
    marker_names_, vertical_axis_, n_features_in_ : tuple of str, int, int
    feature_pool_ : FeaturePool
        Every candidate feature, with ``interval_lower_``, ``interval_upper_``.
    selected_features_ : ndarray of shape (n_selected,)
        Indices into the pool, in order of selection, with
        ``feature_kinds_``, ``feature_markers_`` (``-1`` in unused slots),
        ``feature_lower_``, ``feature_upper_``, ``feature_weights_``: what
        the search kernels read; ``features_`` is the same as a DataFrame.
    training_false_acceptance_ : float
        Share of training negatives the final ensemble accepts (see also
        ``distinguishable_false_acceptance_``, ``n_indistinguishable_negatives_``).

    See Also
    --------
    make_verifier_table : Positives and permuted negatives from marker arrays.

    Examples
    --------
    >>> import numpy as np
    >>> from sklearn_mocap.verifier import GeometricAdaBoostVerifier
    >>> rng = np.random.RandomState(0)
    >>> template = np.array([[0., 0, 0], [100, 0, 0], [0, 150, 0], [0, 0, 200]])
    >>> good = template + rng.normal(scale=2, size=(50, 4, 3))
    >>> bad = good[:, [1, 0, 2, 3]]                     # first two markers swapped
    >>> X = np.vstack([good, bad]).reshape(100, 12)
    >>> y = np.r_[np.ones(50), np.zeros(50)]
    >>> verifier = GeometricAdaBoostVerifier(random_state=0).fit(X, y)
    >>> verifier.predict(X[[0, 50]])
    array([1., 0.])
    """

    _parameter_constraints: dict = {
        "markers": [None, str, list, tuple, MarkerModel],
        "vertical_axis": [None, StrOptions({"x", "y", "z"}), Interval(numbers.Integral, 0, 2, closed="both")],
        "feature_kinds": [StrOptions({"all", "scale-free"}), list, tuple],
        "tolerance": [Interval(numbers.Real, 0, None, closed="left")],
        "interval_quantile": [Interval(numbers.Real, 0, 0.5, closed="left")],
        "target_false_acceptance": [Interval(numbers.Real, 0, 1, closed="left")],
        "max_features": [Interval(numbers.Integral, 1, None, closed="left")],
        "min_group_acceptance": [Interval(numbers.Real, 0, 1, closed="both")],
        "batch_size": [Interval(numbers.Integral, 1, None, closed="left")],
        "random_state": ["random_state"],
        "n_jobs": [None, numbers.Integral],
    }

    def __init__(
        self,
        markers=None,
        vertical_axis=None,
        feature_kinds="scale-free",
        tolerance=1.0,
        interval_quantile=0.0,
        target_false_acceptance=1e-3,
        max_features=100,
        min_group_acceptance=0.99,
        batch_size=256,
        random_state=None,
        n_jobs=None,
    ):
        self.markers = markers
        self.vertical_axis = vertical_axis
        self.feature_kinds = feature_kinds
        self.tolerance = tolerance
        self.interval_quantile = interval_quantile
        self.target_false_acceptance = target_false_acceptance
        self.max_features = max_features
        self.min_group_acceptance = min_group_acceptance
        self.batch_size = batch_size
        self.random_state = random_state
        self.n_jobs = n_jobs

    def _kind_codes(self):
        if self.feature_kinds == "all":
            return None
        if self.feature_kinds == "scale-free":
            return [k for k, name in enumerate(KIND_NAMES) if name not in ("distance", "height_difference")]
        unknown = [k for k in self.feature_kinds if k not in KIND_NAMES]
        if unknown or not len(self.feature_kinds):
            raise ValueError(
                f"Unknown feature kinds {unknown}; choose among {', '.join(KIND_NAMES)}."
                if unknown
                else "feature_kinds must name at least one kind."
            )
        return [KIND_NAMES.index(k) for k in self.feature_kinds]

    @_fit_context(prefer_skip_nested_validation=True)
    def fit(self, X, y, sample_weight=None, groups=None):
        """Select the weak classifiers from correct and permuted labelings.

        Parameters
        ----------
        X : array-like of shape (n_labelings, 3 * n_markers)
            Coordinates of the point assigned to each marker, NaN where the
            marker is unassigned.
        y : array-like of shape (n_labelings,)
            ``1`` (the greater class) for a correct labeling, ``0`` otherwise.
        sample_weight : array-like of shape (n_labelings,), default=None
            Severity of each wrong labeling (how many markers it permutes);
            it is what a rejecting weak classifier gains. For the correct
            labelings only zero or not matters (intervals are unweighted).
            ``None`` gives every negative severity 1. Rows of weight zero
            are left out, as in scikit-learn's other estimators. The stopping
            target counts negatives, not their weights, so a weight of ``k``
            is not quite ``k`` copies of a row.
        groups : array-like of shape (n_labelings,), default=None
            The person of every row. With three or more people among the
            correct labelings, features that do not carry over from some
            people to another are left out (see ``min_group_acceptance``).

        Returns
        -------
        self : GeometricAdaBoostVerifier
        """
        return self._solve(self._prepare(X, y, sample_weight, groups))

    def _prepare(self, X, y, sample_weight=None, groups=None):
        """Validate a table and build the pool, intervals and rejection matrix of a fit."""
        X, y = validate_data(self, X, y, ensure_all_finite="allow-nan", dtype=np.float64)
        check_classification_targets(y)
        y_type = type_of_target(y, input_name="y")
        if y_type != "binary":
            raise ValueError(
                "Only binary classification is supported: y holds correct labelings (1) and "
                f"wrong ones (0). The type of the target is {y_type}."
            )
        if groups is not None:
            groups = np.asarray(groups)
            if groups.shape != (len(y),):
                raise ValueError(f"groups has shape {groups.shape} but X has {len(y)} rows.")
        severity = _check_sample_weight(sample_weight, X, dtype=np.float64)
        if np.any(severity < 0):
            raise ValueError("sample_weight (the severity of a wrong labeling) must be non-negative.")
        if not np.any(severity > 0):  # scikit-learn < 1.9 does not check it
            raise ValueError("sample_weight is zero for every row: there is nothing to fit.")
        # scikit-learn's convention: a row of weight zero is as if it were not there.
        kept = severity > 0
        if not kept.all():
            X, y, severity = X[kept], y[kept], severity[kept]
            groups = None if groups is None else groups[kept]
        self.classes_ = np.unique(y)
        if self.classes_.size != 2:
            raise ValueError(
                "The verifier is a binary classifier: y needs correct labelings (1) and "
                f"wrong ones (0); got {self.classes_.size} class(es): {self.classes_.tolist()}"
                + ("" if kept.all() else " among the rows of non-zero sample_weight")
                + "."
            )
        points = _as_marker_points(X)
        model = _resolve_model(self.markers, self.vertical_axis, points.shape[1])
        self.marker_names_ = model.names
        self.vertical_axis_ = model.axis

        pool = build_feature_pool(model.n_markers, self._kind_codes())
        if pool.n_features == 0:
            raise ValueError(
                f"Too few markers for any feature: {model.n_markers} marker(s) given, the "
                "geometric features need at least 2 (3 for angles and chirality)."
            )
        is_positive = y == self.classes_[1]
        positives = np.ascontiguousarray(points[is_positive])
        negatives = np.ascontiguousarray(points[~is_positive])
        if np.isnan(positives).all():
            raise ValueError("Every correct labeling in X is all NaN: no marker to learn from.")
        positive_groups = None if groups is None else groups[is_positive]
        with numba_threads(self.n_jobs):
            lower, upper = self._intervals(positives, pool, self.vertical_axis_)
            self._warn_if_degenerate(pool, lower, upper)
            robust = self._carries_over(positives, positive_groups, pool, self.vertical_axis_)
            usable = np.flatnonzero(np.isfinite(lower) & np.isfinite(upper) & robust)
            reject, _ = rejection_matrix(
                negatives, pool.kinds[usable], pool.tuples[usable], lower[usable], upper[usable],
                self.vertical_axis_, False,
            )
        return _SelectionProblem(pool, lower, upper, usable, reject, severity[~is_positive])

    def _solve(self, problem):
        """Select the ensemble of a prepared problem (fit and refits after hard-negative mining)."""
        self._select(
            problem.pool, problem.lower, problem.upper, problem.usable, problem.reject,
            problem.severity, check_random_state(self.random_state),
        )
        return self

    def _select(self, pool, lower, upper, usable, reject, severity, rng):
        """Run the tailored AdaBoost on a rejection matrix and store the ensemble.

        ``reject`` has one column per feature of ``usable`` (indices into
        ``pool``) and one row per negative; ``severity`` weights the rows.
        """
        self.feature_pool_ = pool
        self.interval_lower_, self.interval_upper_ = lower, upper
        n_neg = reject.shape[0]
        order = rng.permutation(n_neg).astype(np.int64)
        # Negatives that no usable weak classifier rejects (a swap of two
        # markers on the same point, a row with too few markers to measure)
        # cannot be removed by any selection: the target is over the others.
        self.n_indistinguishable_negatives_ = int(n_neg - np.count_nonzero(reject.any(axis=1))) if n_neg else 0
        n_distinguishable = n_neg - self.n_indistinguishable_negatives_
        target_accepted = int(np.floor(self.target_false_acceptance * n_distinguishable)) + self.n_indistinguishable_negatives_
        chosen, weights, accepted_after = select_weak_classifiers(
            np.ascontiguousarray(reject),
            np.ascontiguousarray(severity, dtype=np.float64),
            order,
            int(self.batch_size),
            int(self.max_features),
            target_accepted,
            pool.arity[usable].astype(np.float64),
        )
        selected = usable[chosen]
        self.selected_features_ = selected
        self.feature_kinds_ = np.ascontiguousarray(pool.kinds[selected])
        self.feature_markers_ = np.ascontiguousarray(pool.tuples[selected])
        self.feature_lower_ = np.ascontiguousarray(lower[selected])
        self.feature_upper_ = np.ascontiguousarray(upper[selected])
        self.feature_weights_ = np.ascontiguousarray(weights, dtype=np.float64)
        accepted_share = accepted_after / max(n_neg, 1)
        self.training_false_acceptance_ = float(accepted_share[-1]) if selected.size else float(n_neg > 0)
        still = (accepted_after[-1] if selected.size else n_neg) - self.n_indistinguishable_negatives_
        self.distinguishable_false_acceptance_ = float(still / n_distinguishable) if n_distinguishable else 0.0
        self.features_ = self._features_table(accepted_share)
        # Indistinguishable negatives count towards the target, so a table in
        # which no weak classifier rejects any negative stops at once, with
        # nothing selected and nothing "above target": say it here.
        if selected.size == 0 and n_neg > 0 and n_distinguishable == 0:
            warnings.warn(
                "No weak classifier rejects any wrong labeling of the training data: the "
                "verifier accepts everything. Check that the negatives differ from the positives.",
                UserWarning,
            )
        elif self.distinguishable_false_acceptance_ > self.target_false_acceptance:
            warnings.warn(
                f"The verifier accepts {self.distinguishable_false_acceptance_:.3%} of the training "
                f"negatives, above target_false_acceptance={self.target_false_acceptance}: "
                + (
                    "max_features was reached."
                    if selected.size == self.max_features
                    else "no remaining weak classifier rejects the negatives still accepted."
                ),
                UserWarning,
            )

    def _fit_from_evidence(self, evidence, subset):
        """Fit on the markers ``subset`` from work shared with other subsets.

        Gives what :meth:`fit` gives on the table restricted to ``subset``'s
        columns (same positives, hence the same intervals; the negatives that
        label at least one of the subset's markers wrongly, with severity the
        number of them), without recomputing features. Used by
        :class:`~sklearn_mocap.ensemble.PartialSolverEnsembleSearch`.
        """
        subset = np.asarray(subset, dtype=np.int64)
        sub_pool, index = evidence.pool.subset(subset, return_index=True)
        local = np.full(evidence.pool.n_markers, -1, dtype=np.int64)
        local[subset] = np.arange(subset.size)
        tuples = np.where(sub_pool.tuples >= 0, local[np.maximum(sub_pool.tuples, 0)], -1)
        pool = FeaturePool(sub_pool.kinds, tuples, n_markers=subset.size)
        model = evidence.model
        self.classes_ = np.array([0, 1])
        self.n_features_in_ = 3 * subset.size
        self.marker_names_ = tuple(model.names[j] for j in subset)
        self.vertical_axis_ = model.axis
        lower, upper = evidence.lower[index], evidence.upper[index]
        usable = np.flatnonzero(np.isfinite(lower) & np.isfinite(upper) & evidence.carries_over[index])
        wrong = evidence.wrong[:, subset]
        rows = np.flatnonzero(wrong.any(axis=1))
        reject = evidence.reject[np.ix_(rows, index[usable])]
        problem = _SelectionProblem(pool, lower, upper, usable, reject, wrong[rows].sum(axis=1).astype(np.float64))
        self._solve(problem)
        return problem

    def _carries_over(self, positives, groups, pool, axis):
        """Features whose leave-one-person-out intervals accept every training person.

        Returns a boolean mask over the pool (all True without at least three
        people to compare).
        """
        keep = np.ones(pool.n_features, dtype=bool)
        if groups is None:
            return keep
        people = np.unique(groups)
        if people.size < 3:
            return keep
        ranges = [feature_ranges(np.ascontiguousarray(positives[groups == p]), pool.kinds, pool.tuples, axis) for p in people]
        lows = np.array([r[0] for r in ranges])
        highs = np.array([r[1] for r in ranges])
        # Writable copies, as every other call passes (indexed pool arrays):
        # the pool's read-only arrays would compile a second signature.
        kinds, tuples = pool.kinds.copy(), pool.tuples.copy()
        for k, person in enumerate(people):
            others = np.arange(people.size) != k
            lo, hi = _widened_intervals(lows[others].min(axis=0), highs[others].max(axis=0), self.tolerance)
            reject, evaluable = rejection_matrix(
                np.ascontiguousarray(positives[groups == person]), kinds, tuples, lo, hi, axis, True
            )
            n_eval = evaluable.sum(axis=0)
            accepted = 1.0 - reject.sum(axis=0) / np.maximum(n_eval, 1)
            keep &= (n_eval == 0) | (accepted >= self.min_group_acceptance)
        return keep

    def _evidence(self, positives, negatives, wrong, model, groups=None):
        """Features, intervals and rejections of the full model, shared by every subset.

        Parameters
        ----------
        positives, negatives : ndarray of shape (n, n_markers, 3)
        wrong : ndarray of shape (n_negatives, n_markers), bool
            Which markers each negative labels wrongly.
        model : MarkerModel
        groups : ndarray of shape (n_positives,), optional
            Person of every positive, for the leave-one-person-out check.

        Returns
        -------
        evidence : FeatureEvidence
        """
        pool = build_feature_pool(model.n_markers, self._kind_codes())
        with numba_threads(self.n_jobs):
            lower, upper = self._intervals(positives, pool, model.axis)
            # Writable copies of the pool's arrays: one compiled signature (see _carries_over).
            reject, _ = rejection_matrix(
                negatives, pool.kinds.copy(), pool.tuples.copy(), lower, upper, model.axis, False
            )
            carries_over = self._carries_over(positives, groups, pool, model.axis)
        return FeatureEvidence(model, pool, lower, upper, reject, np.asarray(wrong, dtype=bool), carries_over)

    def _intervals(self, positives, pool, axis):
        """Interval [lower, upper] of every pool feature over the correct labelings."""
        q = float(self.interval_quantile)
        if q == 0.0:
            lo, hi, count = feature_ranges(positives, pool.kinds, pool.tuples, axis)
        else:
            lo = np.full(pool.n_features, np.inf)
            hi = np.full(pool.n_features, -np.inf)
            count = np.zeros(pool.n_features, dtype=np.int64)
            # Quantiles need the values; evaluate a block of features at a time
            # to keep memory at n_positives x block.
            for start in range(0, pool.n_features, 512):
                stop = min(start + 512, pool.n_features)
                values = evaluate_features(
                    positives, pool.kinds[start:stop], pool.tuples[start:stop], axis
                )
                finite = np.isfinite(values)
                count[start:stop] = finite.sum(axis=0)
                has = finite.any(axis=0)
                if has.any():
                    with warnings.catch_warnings():
                        warnings.simplefilter("ignore", RuntimeWarning)
                        qs = np.nanquantile(values[:, has], [q, 1 - q], axis=0)
                    idx = start + np.flatnonzero(has)
                    lo[idx], hi[idx] = qs[0], qs[1]
        width = np.where(count > 0, hi - lo, 0.0)
        margin = self.tolerance * width
        return lo - margin, hi + margin

    def _warn_if_degenerate(self, pool, lower, upper):
        """Warn when the training markers are (nearly) collinear: no chirality then."""
        chiral = np.isin(pool.kinds, [KIND_NAMES.index("horizontal_chirality"), KIND_NAMES.index("signed_volume")])
        finite = chiral & np.isfinite(lower) & np.isfinite(upper)
        if chiral.any() and (
            not finite.any() or np.all(np.maximum(np.abs(lower[finite]), np.abs(upper[finite])) < 1e-6)
        ):
            warnings.warn(
                "The training markers are collinear (every chirality feature is zero or "
                "undefined): the verifier cannot tell a labeling from its left-right mirror.",
                UserWarning,
            )

    def _features_table(self, accepted_share):
        markers = [
            "-".join(self.marker_names_[m] for m in tup if m >= 0) for tup in self.feature_markers_
        ]
        return pd.DataFrame(
            {
                "kind": [KIND_NAMES[k] for k in self.feature_kinds_],
                "markers": markers,
                "lower": self.feature_lower_,
                "upper": self.feature_upper_,
                "weight": self.feature_weights_,
                "negatives_accepted_after": accepted_share,
            }
        )

    def _scores(self, X):
        check_is_fitted(self)
        X = validate_data(self, X, reset=False, ensure_all_finite="allow-nan", dtype=np.float64)
        points = _as_marker_points(X)
        with numba_threads(self.n_jobs):
            return ensemble_scores(
                points,
                self.feature_kinds_,
                self.feature_markers_,
                self.feature_lower_,
                self.feature_upper_,
                self.feature_weights_,
                self.vertical_axis_,
            )

    def decision_function(self, X):
        """Score J of the paper's Eq. 2: weighted share of evaluable selected weak classifiers that accept.

        Weak classifiers whose markers are not all assigned in a row are
        ignored; a row with none evaluable scores 1.

        Parameters
        ----------
        X : array-like of shape (n_labelings, 3 * n_markers)

        Returns
        -------
        score : ndarray of shape (n_labelings,)
            In [0, 1]; 1 means every evaluable selected weak classifier accepts.
        """
        return self._scores(X)[0]

    def predict(self, X):
        """Hard rule of the paper: a labeling is correct when every evaluable selected weak classifier accepts it.

        Parameters
        ----------
        X : array-like of shape (n_labelings, 3 * n_markers)

        Returns
        -------
        y : ndarray of shape (n_labelings,)
            ``classes_[1]`` for accepted labelings, ``classes_[0]`` otherwise.
        """
        accept = self._scores(X)[1]
        return self.classes_[accept.astype(np.int64)]

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.input_tags.allow_nan = True
        tags.classifier_tags.multi_class = False
        return tags


def _partial_substitution(arr, rng):
    """Keep a random subset of markers per frame and give one kept marker another marker's point.

    Returns the partial wrong labelings and their partial correct sources
    (same NaN pattern), so that the wrong markers can be read off.
    """
    n_frames, n_markers = arr.shape[:2]
    present = ~np.isnan(arr[:, :, 0])
    keep_size = rng.randint(2, n_markers + 1, size=n_frames)
    keys = np.where(present, rng.random_sample((n_frames, n_markers)), 2.0)
    rank = np.argsort(np.argsort(keys, axis=1), axis=1)
    kept = (rank < keep_size[:, None]) & present
    source = np.where(kept[..., None], arr, np.nan)
    out = source.copy()
    rows = np.arange(n_frames)
    # The marker that goes wrong: a random kept one; its new point: any other present marker's.
    victim = np.argmax(np.where(kept, rng.random_sample((n_frames, n_markers)), -1.0), axis=1)
    donor_keys = np.where(present, rng.random_sample((n_frames, n_markers)), -1.0)
    donor_keys[rows, victim] = -1.0
    donor = np.argmax(donor_keys, axis=1)
    ok = kept.sum(axis=1) >= 2
    ok &= donor_keys[rows, donor] >= 0
    out[rows[ok], victim[ok]] = arr[rows[ok], donor[ok]]
    return out[ok], source[ok]


def make_verifier_table(
    marker_arrays,
    *,
    n_negatives=4,
    severities=(2, 2, 3, "random"),
    include_mirror=True,
    mirror=None,
    n_partial=4,
    random_state=None,
    return_details=False,
):
    """Correct labelings and permuted wrong ones, as a verifier's training table.

    Every frame with at least two present markers gives one positive row (its
    marker arrays flattened, NaN for absent markers) and ``n_negatives``
    permuted rows, whose severities cycle through ``severities``; with a
    ``mirror`` every frame also gives its left-right mirror labeling. Swaps of
    two markers (severity 2) are the hardest negatives and the most frequent
    error of a search, so they come first by default.

    Parameters
    ----------
    marker_arrays : ndarray of shape (n_frames, n_markers, 3)
    n_negatives : int, default=4
        Permuted labelings per frame (mirror rows not counted).
    severities : sequence of int or 'random', default=(2, 2, 3, 'random')
        Severity of the ``k``-th negative of a frame is
        ``severities[k % len(severities)]`` (see
        :func:`sklearn_mocap.simulation.permute_labels`).
    include_mirror : bool, default=True
        Add the mirror labeling of every frame (needs ``mirror``).
    mirror : array-like of int or MarkerModel, optional
        The left-right counterpart of every marker; ``None`` adds no mirror rows.
    n_partial : int, default=4
        Partial wrong labelings per frame, the states a tree search passes
        through: a random subset of the markers is kept (the others NaN) and
        one kept marker gets the point of another marker of the frame.
        Weak classifiers over few markers are what rejects them, and those
        are the ones that prune a search early.
    random_state : int, RandomState instance or None, default=None
    return_details : bool, default=False
        Also return a Bunch with ``frame`` (the source frame of every row,
        to carry groups over) and ``wrong`` (which markers each negative row
        labels wrongly, rows in the order of the negatives of ``X``).

    Returns
    -------
    X : ndarray of shape (n_rows, 3 * n_markers)
    y : ndarray of shape (n_rows,)
        1 for correct rows, 0 for permuted ones.
    sample_weight : ndarray of shape (n_rows,)
        1 for correct rows; for permuted ones their severity, the number of
        markers whose point changed.
    details : Bunch
        Only with ``return_details=True``.

    Examples
    --------
    >>> import numpy as np
    >>> from sklearn_mocap.verifier import make_verifier_table
    >>> markers = np.random.RandomState(0).normal(size=(10, 4, 3))
    >>> X, y, w = make_verifier_table(markers, n_negatives=2, n_partial=0, random_state=0)
    >>> X.shape, int(y.sum()), sorted(set(w[y == 0].tolist()))
    ((30, 12), 10, [2.0])
    """
    arr = check_marker_arrays(marker_arrays)
    frame = np.flatnonzero((~np.isnan(arr[:, :, 0])).sum(axis=1) >= 2)
    if frame.size == 0:
        raise ValueError(
            "No usable training frame: a verifier needs frames with at least two present markers."
        )
    arr = arr[frame]
    rng = check_random_state(random_state)
    negatives = [
        permute_labels(arr, severities[k % len(severities)], random_state=rng)[0]
        for k in range(int(n_negatives))
    ]
    if include_mirror and mirror is not None:
        negatives.append(mirror_swap(arr, mirror))
    sources = [arr] * len(negatives)
    for _ in range(int(n_partial)):
        partial, source = _partial_substitution(arr, rng)
        negatives.append(partial)
        sources.append(source)
    neg = np.concatenate(negatives) if negatives else np.empty((0,) + arr.shape[1:])
    src = np.concatenate(sources) if negatives else neg
    neg_frame = np.tile(frame, len(negatives))
    # The severity actually reached: markers whose point changed (a permuted
    # marker may land on an identical point).
    same = (neg == src) | (np.isnan(neg) & np.isnan(src))
    wrong = ~same.all(axis=2)
    keep = wrong.any(axis=1)  # a permutation that moved nothing is no negative
    neg, wrong, neg_frame = neg[keep], wrong[keep], neg_frame[keep]
    n_markers = arr.shape[1]
    X = np.concatenate([arr, neg]).reshape(-1, 3 * n_markers)
    y = np.r_[np.ones(len(arr)), np.zeros(len(neg))]
    weight = np.r_[np.ones(len(arr)), wrong.sum(axis=1).astype(np.float64)]
    if return_details:
        return X, y, weight, Bunch(frame=np.r_[frame, neg_frame], wrong=wrong)
    return X, y, weight

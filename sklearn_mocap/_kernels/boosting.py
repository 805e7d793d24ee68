"""Kernels of the verifier: feature ranges, rejection matrices, tailored AdaBoost.

The verifier never holds the full ``(n_rows, n_features)`` matrix of feature
values of its negatives: with ~10,000 features and tens of thousands of
permuted labelings that would be gigabytes. Instead

* :func:`feature_ranges` streams over the positives and keeps per-feature
  min / max (the interval of Eq. 1 before the tolerance is added);
  :func:`feature_moments` likewise keeps their mean and standard deviation
  (how the completion solver weighs labelings that tie);
* :func:`rejection_matrix` evaluates each negative against the intervals and
  stores one byte per (negative, feature): 1 if the weak classifier rejects it;
* :func:`select_weak_classifiers` runs the paper's selection (Sec. 3.3) on that
  matrix in ``O(n_negatives * n_features)`` total work, by adding a negative's
  severity to the weights of the features that reject it when the negative is
  presented, and subtracting it again once the ensemble rejects the negative.

Every kernel takes C-contiguous float64 / int64 arrays; marker coordinates are
``(n_rows, n_markers, 3)`` with NaN rows for unassigned markers.
"""

import numpy as np
from numba import njit, prange

from .geometry import feature_value


@njit(cache=True, inline="always")
def _evaluable(row, tup):
    """All markers a feature needs are assigned (not NaN) in this row."""
    for s in range(4):
        m = tup[s]
        if m >= 0 and np.isnan(row[m, 0]):
            return False
    return True


@njit(parallel=True, cache=True)
def feature_ranges(marker_points, kinds, tuples, axis):
    """Per-feature min, max and count of finite values over the rows.

    Returns
    -------
    lower, upper : ndarray of shape (n_features,)
        ``+inf`` / ``-inf`` for a feature no row can evaluate.
    count : ndarray of shape (n_features,), int64
        Rows in which the feature had a finite value.
    """
    n_rows = marker_points.shape[0]
    n_features = kinds.shape[0]
    lower = np.full(n_features, np.inf)
    upper = np.full(n_features, -np.inf)
    count = np.zeros(n_features, dtype=np.int64)
    # One feature per thread: no shared accumulator, so no race and a result
    # that does not depend on the number of threads.
    for f in prange(n_features):
        t = tuples[f]
        lo = np.inf
        hi = -np.inf
        c = 0
        for r in range(n_rows):
            v = feature_value(kinds[f], marker_points[r], t[0], t[1], t[2], t[3], axis)
            if np.isfinite(v):
                c += 1
                if v < lo:
                    lo = v
                if v > hi:
                    hi = v
        lower[f] = lo
        upper[f] = hi
        count[f] = c
    return lower, upper, count


@njit(parallel=True, cache=True)
def feature_moments(marker_points, kinds, tuples, axis):
    """Per-feature mean and standard deviation of the finite values over the rows.

    Two passes per feature (mean, then the squared deviations from it), so
    a feature far from zero (a height in millimetres) keeps its precision;
    the values are evaluated once and kept for the second pass (one inlined
    ``feature_value``: each inlined copy adds seconds to the first compile).

    Returns
    -------
    mean, std : ndarray of shape (n_features,)
        NaN for a feature no row can evaluate; ``std`` is the population
        standard deviation (``ddof=0``), 0 for a single value.
    """
    n_rows = marker_points.shape[0]
    n_features = kinds.shape[0]
    mean = np.full(n_features, np.nan)
    std = np.full(n_features, np.nan)
    for f in prange(n_features):  # one feature per thread, as in feature_ranges
        t = tuples[f]
        values = np.empty(n_rows)
        total = 0.0
        c = 0
        for r in range(n_rows):
            v = feature_value(kinds[f], marker_points[r], t[0], t[1], t[2], t[3], axis)
            values[r] = v
            if np.isfinite(v):
                total += v
                c += 1
        if c == 0:
            continue
        m = total / c
        squares = 0.0
        for r in range(n_rows):
            v = values[r]
            if np.isfinite(v):
                squares += (v - m) * (v - m)
        mean[f] = m
        std[f] = np.sqrt(squares / c)
    return mean, std


@njit(parallel=True, cache=True)
def rejection_matrix(marker_points, kinds, tuples, lower, upper, axis, with_evaluable):
    """``reject[r, f] = 1`` where feature ``f`` is evaluable on row ``r`` and falls outside
    ``[lower[f], upper[f]]`` (a degenerate, NaN value also rejects).

    ``with_evaluable=False`` leaves ``evaluable`` empty (shape (0, 0)): a fit's
    rejection matrix of all its negatives is gigabytes, and only the
    leave-one-person-out check needs the second matrix. (Always passed: an
    omitted argument would compile a second signature.)

    Returns
    -------
    reject : ndarray of shape (n_rows, n_features), uint8
    evaluable : ndarray of shape (n_rows, n_features) or (0, 0), uint8
    """
    n_rows = marker_points.shape[0]
    n_features = kinds.shape[0]
    reject = np.zeros((n_rows, n_features), dtype=np.uint8)
    if with_evaluable:
        evaluable = np.zeros((n_rows, n_features), dtype=np.uint8)
    else:
        evaluable = np.zeros((0, 0), dtype=np.uint8)
    for r in prange(n_rows):
        row = marker_points[r]
        for f in range(n_features):
            t = tuples[f]
            if not _evaluable(row, t):
                continue
            if with_evaluable:
                evaluable[r, f] = 1
            v = feature_value(kinds[f], row, t[0], t[1], t[2], t[3], axis)
            if not (v >= lower[f] and v <= upper[f]):
                reject[r, f] = 1
    return reject, evaluable


@njit(cache=True)
def select_weak_classifiers(reject, severity, order, batch_size, max_features, target_accepted, cost):
    """The tailored AdaBoost of the paper (Sec. 3.3) on a precomputed rejection matrix.

    Negatives are presented in ``order``, ``batch_size`` at a time. A presented
    negative that the current ensemble still accepts adds its ``severity`` to
    the weight of every unselected weak classifier that rejects it (a negative
    the ensemble already rejects costs nothing). After each batch the heaviest
    unselected classifier joins the ensemble, with its weight as its score;
    ties go to the cheaper feature (``cost``: fewer markers prune sooner in the
    tree search). The loop stops when at most ``target_accepted`` negatives are
    still accepted, after ``max_features`` selections, or when no classifier
    rejects any accepted negative that has been presented.

    Returns
    -------
    selected : ndarray of int64
        Feature indices in order of selection.
    weights : ndarray of float64
        Their weights at selection.
    accepted_after : ndarray of int64
        Negatives (of all, presented or not) still accepted after each selection.
    """
    n_neg, n_features = reject.shape
    weight = np.zeros(n_features)
    is_selected = np.zeros(n_features, dtype=np.bool_)
    accepted = np.ones(n_neg, dtype=np.bool_)
    rank = np.empty(n_neg, dtype=np.int64)
    for k in range(n_neg):
        rank[order[k]] = k
    n_accepted = n_neg
    presented = 0
    selected = np.empty(max_features, dtype=np.int64)
    weights = np.empty(max_features)
    accepted_after = np.empty(max_features, dtype=np.int64)
    n_selected = 0
    while n_selected < max_features and n_accepted > target_accepted:
        if presented < n_neg:
            stop = min(presented + batch_size, n_neg)
            for k in range(presented, stop):
                n = order[k]
                if accepted[n]:
                    for f in range(n_features):
                        if reject[n, f] and not is_selected[f]:
                            weight[f] += severity[n]
            presented = stop
        best = -1
        for f in range(n_features):
            if is_selected[f] or weight[f] <= 0.0:
                continue
            if best < 0 or weight[f] > weight[best] or (
                weight[f] == weight[best] and cost[f] < cost[best]
            ):
                best = f
        if best < 0:
            if presented >= n_neg:
                break  # nothing rejects what is left: more features cannot help
            continue
        is_selected[best] = True
        selected[n_selected] = best
        weights[n_selected] = weight[best]
        weight[best] = 0.0
        for n in range(n_neg):
            if accepted[n] and reject[n, best]:
                accepted[n] = False
                n_accepted -= 1
                if rank[n] < presented:
                    for f in range(n_features):
                        if reject[n, f] and not is_selected[f]:
                            weight[f] -= severity[n]
        accepted_after[n_selected] = n_accepted
        n_selected += 1
    return selected[:n_selected], weights[:n_selected], accepted_after[:n_selected]


@njit(parallel=True, cache=True)
def ensemble_scores(marker_points, kinds, tuples, lower, upper, weights, axis):
    """Score J (paper Eq. 2) and the hard decision of a fitted ensemble, per row.

    Selected weak classifiers whose markers are not all assigned in a row are
    left out of both sums (the paper: "weak classifiers using unassigned labels
    are simply ignored"). A row on which none is evaluable gets J = 1 and is
    accepted: nothing speaks against it.

    Returns
    -------
    score : ndarray of shape (n_rows,)
    accept : ndarray of shape (n_rows,), bool
        Every evaluable selected weak classifier accepts.
    n_evaluable : ndarray of shape (n_rows,), int64
    """
    n_rows = marker_points.shape[0]
    n_sel = kinds.shape[0]
    score = np.ones(n_rows)
    accept = np.ones(n_rows, dtype=np.bool_)
    n_evaluable = np.zeros(n_rows, dtype=np.int64)
    for r in prange(n_rows):
        row = marker_points[r]
        num = 0.0
        den = 0.0
        c = 0
        ok = True
        for j in range(n_sel):
            t = tuples[j]
            if not _evaluable(row, t):
                continue
            c += 1
            v = feature_value(kinds[j], row, t[0], t[1], t[2], t[3], axis)
            den += weights[j]
            if v >= lower[j] and v <= upper[j]:
                num += weights[j]
            else:
                ok = False
        n_evaluable[r] = c
        accept[r] = ok
        if den > 0.0:
            score[r] = num / den
    return score, accept, n_evaluable

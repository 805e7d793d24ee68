"""Plain-NumPy twins of the numba kernels, for the tests.

Every kernel of ``sklearn_mocap._kernels`` gets a twin here, written the
obvious way (vectorised NumPy, no numba, no call into the package's kernels),
so that a test can compare the two on random data. One section per kernel
module; keep the twins independent of each other's sections.
"""

import warnings

import numpy as np

# ---------------------------------------------------------------------------
# sklearn_mocap._kernels.geometry
# ---------------------------------------------------------------------------

# Kind codes and arities, restated (not imported) so that a renumbering in
# the kernel module is caught by the comparison tests.
DISTANCE = 0
HEIGHT_DIFFERENCE = 1
ELEVATION = 2
ANGLE = 3
HORIZONTAL_CHIRALITY = 4
SIMILARITY_RATIO = 5
SIGNED_VOLUME = 6
GEOMETRY_ARITY = (2, 2, 2, 3, 3, 4, 4)
GEOMETRY_EPS = 1e-12


def _norm(u):
    return np.sqrt(u[..., 0] * u[..., 0] + u[..., 1] * u[..., 1] + u[..., 2] * u[..., 2])


def feature_value_naive(kind, a, b, c=None, d=None, axis=2):
    """Value of a feature on points ``a, b, c, d`` of shape (..., 3).

    Vectorised over the leading dimensions; ``c`` and ``d`` are ignored past
    the kind's arity. NaN for missing points and degenerate denominators.
    """
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    h1, h2 = (axis + 1) % 3, (axis + 2) % 3
    with np.errstate(invalid="ignore", divide="ignore"):
        if kind == DISTANCE:
            return _norm(b - a)
        if kind == HEIGHT_DIFFERENCE:
            return a[..., axis] - b[..., axis]
        if kind == ELEVATION:
            length = _norm(b - a)
            return np.where(length < GEOMETRY_EPS, np.nan, (a[..., axis] - b[..., axis]) / length)
        if kind == ANGLE:
            u, w = b - a, np.asarray(c) - a
            lu, lw = _norm(u), _norm(w)
            dot = u[..., 0] * w[..., 0] + u[..., 1] * w[..., 1] + u[..., 2] * w[..., 2]
            angle = np.arccos(np.clip(dot / (lu * lw), -1.0, 1.0))
            return np.where((lu < GEOMETRY_EPS) | (lw < GEOMETRY_EPS), np.nan, angle)
        if kind == HORIZONTAL_CHIRALITY:
            u, w = b - a, np.asarray(c) - a
            lu, lw = _norm(u), _norm(w)
            cross = u[..., h1] * w[..., h2] - u[..., h2] * w[..., h1]
            return np.where((lu < GEOMETRY_EPS) | (lw < GEOMETRY_EPS), np.nan, cross / (lu * lw))
        if kind == SIMILARITY_RATIO:
            l1, l2 = _norm(b - a), _norm(np.asarray(d) - np.asarray(c))
            total = l1 + l2
            return np.where(total < GEOMETRY_EPS, np.nan, 2.0 * (l1 - l2) / total)
        if kind == SIGNED_VOLUME:
            u, v, w = b - a, np.asarray(c) - a, np.asarray(d) - a
            lengths = _norm(u) * _norm(v) * _norm(w)
            det = np.linalg.det(np.stack([u, v, w], axis=-2)) if u.size else np.zeros(u.shape[:-1])
            small = (_norm(u) < GEOMETRY_EPS) | (_norm(v) < GEOMETRY_EPS) | (_norm(w) < GEOMETRY_EPS)
            return np.where(small, np.nan, det / lengths)
    raise ValueError(f"unknown kind {kind}")


def evaluate_features_naive(marker_points, kinds, tuples, axis):
    """Twin of ``evaluate_features``: a loop over features, vectorised over rows."""
    marker_points = np.asarray(marker_points, dtype=np.float64)
    out = np.empty((marker_points.shape[0], len(kinds)))
    for f, (kind, row) in enumerate(zip(kinds, tuples)):
        pts = [marker_points[:, j] if j >= 0 else None for j in row]
        out[:, f] = feature_value_naive(int(kind), *pts, axis=axis)
    return out


# ---------------------------------------------------------------------------
# sklearn_mocap._kernels.boosting
# ---------------------------------------------------------------------------


def _needed_present(marker_points, tuples):
    """(n_rows, F) bool: every marker a feature needs is present in the row."""
    present = ~np.isnan(marker_points[:, :, 0])
    ok = np.ones((marker_points.shape[0], tuples.shape[0]), dtype=bool)
    for s in range(4):
        slot = tuples[:, s]
        used = slot >= 0
        ok[:, used] &= present[:, slot[used]]
    return ok


def feature_ranges_naive(marker_points, kinds, tuples, axis):
    values = evaluate_features_naive(marker_points, kinds, tuples, axis)
    finite = np.isfinite(values)
    lower = np.where(finite, values, np.inf).min(axis=0, initial=np.inf)
    upper = np.where(finite, values, -np.inf).max(axis=0, initial=-np.inf)
    return lower, upper, finite.sum(axis=0)


def feature_moments_naive(marker_points, kinds, tuples, axis):
    values = evaluate_features_naive(marker_points, kinds, tuples, axis)
    values = np.where(np.isfinite(values), values, np.nan)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN columns: NaN, as the kernel says
        return np.nanmean(values, axis=0), np.nanstd(values, axis=0)


def rejection_matrix_naive(marker_points, kinds, tuples, lower, upper, axis):
    values = evaluate_features_naive(marker_points, kinds, tuples, axis)
    evaluable = _needed_present(marker_points, tuples)
    with np.errstate(invalid="ignore"):
        inside = (values >= lower) & (values <= upper)
    return (evaluable & ~inside).astype(np.uint8), evaluable.astype(np.uint8)


def select_weak_classifiers_naive(reject, severity, order, batch_size, max_features, target_accepted, cost):
    """The selection recomputed from scratch at every step (no incremental weights)."""
    n_neg, n_features = reject.shape
    rank = np.empty(n_neg, dtype=int)
    rank[order] = np.arange(n_neg)
    accepted = np.ones(n_neg, dtype=bool)
    selected, weights, after = [], [], []
    presented = 0
    while len(selected) < max_features and accepted.sum() > target_accepted:
        presented = min(presented + batch_size, n_neg)
        seen = accepted & (rank < presented)
        weight = severity[seen] @ reject[seen].astype(float)
        weight[selected] = 0.0
        candidates = np.flatnonzero(weight > 0)
        if candidates.size == 0:
            if presented >= n_neg:
                break
            continue
        top = weight[candidates].max()
        tied = candidates[weight[candidates] == top]
        # Equal weights go to the cheaper feature, then to the lower index.
        best = min(tied[cost[tied] == cost[tied].min()])
        selected.append(int(best))
        weights.append(float(top))
        accepted &= ~reject[:, best].astype(bool)
        after.append(int(accepted.sum()))
    return np.array(selected, dtype=np.int64), np.array(weights), np.array(after, dtype=np.int64)


def ensemble_scores_naive(marker_points, kinds, tuples, lower, upper, weights, axis):
    values = evaluate_features_naive(marker_points, kinds, tuples, axis)
    evaluable = _needed_present(marker_points, tuples)
    with np.errstate(invalid="ignore"):
        inside = (values >= lower) & (values <= upper)
    den = (evaluable * weights).sum(axis=1)
    num = (evaluable & inside).astype(float) @ weights
    score = np.where(den > 0, num / np.where(den > 0, den, 1.0), 1.0)
    accept = ~(evaluable & ~inside).any(axis=1)
    return score, accept, evaluable.sum(axis=1)


# ---------------------------------------------------------------------------
# sklearn_mocap._kernels.search
# ---------------------------------------------------------------------------


def search_frame_naive(cloud, candidates, kinds, tuples, lower, upper, weights, axis, min_score):
    """Every accepted assignment by brute force over all ordered point tuples.

    Returns a set of tuples (point index of each solver-local marker) and a
    dict of their scores. Only for small clouds.
    """
    from itertools import permutations

    n_markers = int(tuples[tuples >= 0].max()) + 1 if tuples.size else 0
    usable = [i for i in range(len(cloud)) if candidates[i]]
    total = float(np.sum(weights))
    found, scores = set(), {}
    for assign in permutations(usable, n_markers):
        rows = cloud[list(assign)][None]  # (1, n_markers, 3): marker j at its point
        values = evaluate_features_naive(rows, kinds, tuples, axis)[0]
        with np.errstate(invalid="ignore"):
            inside = (values >= lower) & (values <= upper)
        lost = float(weights[~inside].sum())
        if lost <= (1.0 - min_score) * total + 1e-9 * total:
            found.add(tuple(assign))
            scores[tuple(assign)] = 1.0 - lost / total if total > 0 else 1.0
    return found, scores


# ---------------------------------------------------------------------------
# sklearn_mocap._kernels.completion
# ---------------------------------------------------------------------------


def complete_frame_naive(cloud, candidates, fixed, kinds, tuples, lower, upper, axis, min_markers, max_occluded,
                         outer_lower=None, outer_upper=None, max_outliers=0):
    """The occlusion-tolerant search by brute force over every partial assignment.

    Every searched marker takes an available point or none (at most
    ``max_occluded`` none); an assignment counts when every feature whose
    markers are all assigned accepts it, or, with ``max_outliers``, when
    at most that many of them reject it and those lie within ``outer_lower``,
    ``outer_upper``. Returns ``(labels, best, n_best)``: what all
    assignments with the most markers (at least ``min_markers``) agree on,
    ``-1`` elsewhere. Only for small clouds.
    """
    from itertools import product

    fixed = np.asarray(fixed)
    n_markers = fixed.size
    searched = [m for m in range(n_markers) if fixed[m] < 0]
    taken = set(int(p) for p in fixed if p >= 0)
    free = [p for p in range(len(cloud)) if candidates[p] and p not in taken]
    n_fixed = n_markers - len(searched)
    choices = []
    for choice in product(free + [-1], repeat=len(searched)):
        picked = [p for p in choice if p >= 0]
        if len(set(picked)) == len(picked) and choice.count(-1) <= max_occluded:
            choices.append(choice)
    # Every assignment a row: its markers' points, NaN where it has none (the features see them all at once).
    assign = np.tile(fixed, (len(choices), 1))
    assign[:, searched] = np.reshape(choices, (len(choices), len(searched)))
    rows = np.full((len(choices), n_markers, 3), np.nan)
    rows[assign >= 0] = cloud[assign[assign >= 0]]
    values = evaluate_features_naive(rows, kinds, tuples, axis)
    evaluable = _needed_present(rows, tuples)
    with np.errstate(invalid="ignore"):
        inside = (values >= lower) & (values <= upper)
        if max_outliers:
            outlier = ~inside & (values >= outer_lower) & (values <= outer_upper)
        else:
            outlier = np.zeros_like(inside)
    rejected = evaluable & ~inside
    accepted = ~(rejected & ~outlier).any(axis=1) & (rejected.sum(axis=1) <= max_outliers)
    good = list(assign[accepted])
    counts = [int((a >= 0).sum()) for a in good]
    top = max([c for c in counts if c >= min_markers], default=-1)
    best = [a for a, c in zip(good, counts) if c == top]
    if not best:
        return fixed.copy(), n_fixed, 0
    labels = best[0].copy()
    for a in best[1:]:
        labels[labels != a] = -1
    return labels, top, len(best)


def _squared_deviations(cloud, labeling, kinds, tuples, axis, centre, scale, usable):
    """``((value - centre) / scale)**2`` of the ``usable`` checks a labeling of ``cloud`` can evaluate."""
    rows = np.full((1, labeling.size, 3), np.nan)
    rows[0, labeling >= 0] = cloud[labeling[labeling >= 0]]
    with np.errstate(invalid="ignore", divide="ignore"):
        z = (evaluate_features_naive(rows, kinds, tuples, axis)[0] - centre) / scale
    return np.square(z[usable & np.isfinite(z)])


def _decide_by_marker_naive(labels, solutions, scores, beats):
    """Each marker the lowest-scoring labeling places takes its point where ``beats(rival, lowest, m)`` for every rival.

    A rival of marker ``m`` is a labeling that gives it another point or none.
    Returns the labels and whether any was added.
    """
    scores = np.asarray(scores, dtype=float)
    chosen = int(np.argmin(scores))  # the first of equal lowest scores, as the kernel
    out = labels.copy()
    for m in range(solutions.shape[1]):
        point = solutions[chosen, m]
        rivals = scores[solutions[:, m] != point]
        if point >= 0 and out[m] != point and all(beats(r, scores[chosen], m) for r in rivals):
            out[m] = point
    return out, bool(np.any(out != labels))


def tie_break_frame_naive(cloud, labels, solutions, kinds, tuples, lower, upper, axis, margin):
    """Twin of ``tie_break_batch`` for one finished frame whose ``solutions`` are all its best labelings.

    Returns the frame's labels and whether a tie was broken.
    """
    solutions = np.asarray(solutions)
    if len(solutions) < 2 or not (np.all((solutions >= 0) == (solutions[0] >= 0))):
        return labels.copy(), False
    centre, half = (upper + lower) / 2, (upper - lower) / 2
    usable = (half > 0) & np.isfinite(half)
    scores = [np.sum(_squared_deviations(cloud, labeling, kinds, tuples, axis, centre, half, usable))
              for labeling in solutions]
    margin = np.broadcast_to(np.asarray(margin, dtype=float), labels.shape)
    return _decide_by_marker_naive(labels, solutions, scores, lambda rival, lowest, m: rival - lowest > margin[m])


def occlusion_tie_break_frame_naive(cloud, candidates, fixed, labels, solutions, kinds, tuples, mean, std, axis, margin):
    """Twin of ``occlusion_tie_break_batch`` for one finished frame whose ``solutions`` are all its best labelings.

    Returns the frame's labels and whether a tie was broken.
    """
    solutions = np.asarray(solutions)
    if len(solutions) < 2 or np.all((solutions >= 0) == (solutions[0] >= 0)):
        return labels.copy(), False
    if np.sum((solutions[0] >= 0) & (fixed < 0)) < np.sum(candidates):
        return labels.copy(), False  # a point the search could use is left over
    usable = (std > 0) & np.isfinite(mean)
    scores = []
    for labeling in solutions:
        squares = _squared_deviations(cloud, labeling, kinds, tuples, axis, mean, std, usable)
        scores.append(np.mean(squares) if squares.size else 0.0)
    margin = np.broadcast_to(np.asarray(margin, dtype=float), labels.shape)
    return _decide_by_marker_naive(labels, solutions, scores, lambda rival, lowest, m: rival > (1 + margin[m]) * lowest)

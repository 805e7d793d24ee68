"""The tree-search solver kernel (paper Sec. 3.4): depth-first, iterative, bounded.

Markers are assigned one at a time, in a fitted order, to points of the cloud
not used yet. After each assignment the selected weak classifiers that
*close* at that depth (all of their markers are now assigned, the last one
just now) are evaluated; the branch is pruned as soon as the weight of the
rejecting ones exceeds what ``min_score`` allows (``min_score=1``: one
rejection prunes, the paper's hard rule). A complete assignment that survives
is a solution, with its score J (Eq. 2).

The cloud may hold many more points than the solver has markers (markers
outside the subset, ghosts, other marker sets). A node budget bounds the work
on a pathological cloud: past it the frame is flagged and gets no answer.

Features are given as the verifier stores them: ``kinds (F,)``,
``tuples (F, 4)`` of *solver-local* marker indices (``-1`` unused),
``lower``, ``upper``, ``weights``. The closing schedule is CSR:
``close_idx[close_ptr[d]:close_ptr[d + 1]]`` are the features that close at
depth ``d``.
"""

import numpy as np
from numba import njit, prange

from .geometry import DISTANCE, SIMILARITY_RATIO, feature_value

#: Status codes of a searched frame.
SEARCH_DONE = 0
SEARCH_BUDGET_EXCEEDED = 1


@njit(cache=True)
def pairwise_distances(cloud):
    """``(n, n)`` Euclidean distances: shared by every distance and ratio check of a frame."""
    n = cloud.shape[0]
    out = np.zeros((n, n))
    for i in range(n):
        for j in range(i + 1, n):
            dx = cloud[i, 0] - cloud[j, 0]
            dy = cloud[i, 1] - cloud[j, 1]
            dz = cloud[i, 2] - cloud[j, 2]
            d = np.sqrt(dx * dx + dy * dy + dz * dz)
            out[i, j] = d
            out[j, i] = d
    return out


@njit(cache=True, inline="always")
def _value(kind, cloud, dist, i0, i1, i2, i3, axis):
    # Distances and ratios read the per-frame distance table; the rest need
    # coordinates and go through the shared geometry kernel.
    if kind == DISTANCE:
        return dist[i0, i1]
    if kind == SIMILARITY_RATIO:
        a = dist[i0, i1]
        b = dist[i2, i3]
        s = a + b
        if s < 1e-12:
            return np.nan
        return 2.0 * (a - b) / s
    return feature_value(kind, cloud, i0, i1, i2, i3, axis)


@njit(cache=True)
def search_frame(
    cloud,
    candidates,
    order,
    close_ptr,
    close_idx,
    kinds,
    tuples,
    lower,
    upper,
    weights,
    axis,
    min_score,
    max_solutions,
    node_budget,
):
    """Every assignment of the solver's markers to distinct cloud points that the ensemble accepts.

    Parameters
    ----------
    cloud : ndarray of shape (n_points, 3)
    candidates : ndarray of shape (n_points,), bool
        Points the search may use (completion searches only unlabeled ones).
    order : ndarray of shape (n_markers,)
        Solver-local marker assigned at each depth.
    close_ptr, close_idx : ndarray
        CSR of the features closing at each depth.
    kinds, tuples, lower, upper, weights : ndarray
        The selected weak classifiers.
    axis : int
        Vertical axis.
    min_score : float
        Lowest J a solution may have; 1 prunes at the first rejection.
    max_solutions : int
        Solutions stored (counting goes on past it).
    node_budget : int
        Assignments tried before the frame is given up.

    Returns
    -------
    n_solutions : int
    solutions : ndarray of shape (max_solutions, n_markers), int64
        Point index of every solver-local marker, per stored solution.
    scores : ndarray of shape (max_solutions,)
    nodes : int
    status : int
        ``SEARCH_DONE`` or ``SEARCH_BUDGET_EXCEEDED``.
    """
    n_points = cloud.shape[0]
    n_markers = order.shape[0]
    solutions = np.full((max_solutions, n_markers), -1, dtype=np.int64)
    scores = np.zeros(max_solutions)
    if n_markers == 0 or n_points < n_markers:
        return 0, solutions, scores, 0, SEARCH_DONE
    dist = pairwise_distances(cloud)
    total_weight = 0.0
    for j in range(weights.shape[0]):
        total_weight += weights[j]
    allowed_reject = (1.0 - min_score) * total_weight + 1e-9 * total_weight

    assign = np.full(n_markers, -1, dtype=np.int64)  # solver-local marker -> point
    used = np.zeros(n_points, dtype=np.bool_)
    next_point = np.zeros(n_markers, dtype=np.int64)
    rejected = np.zeros(n_markers + 1)  # rejected weight accumulated above depth d
    n_solutions = 0
    nodes = 0
    depth = 0
    while depth >= 0:
        marker = order[depth]
        if assign[marker] >= 0:  # leaving this depth's previous choice
            used[assign[marker]] = False
            assign[marker] = -1
        p = next_point[depth]
        while p < n_points and (used[p] or not candidates[p]):
            p += 1
        if p >= n_points:  # this depth is exhausted: back up
            next_point[depth] = 0
            depth -= 1
            continue
        next_point[depth] = p + 1
        nodes += 1
        if nodes > node_budget:
            return n_solutions, solutions, scores, nodes, SEARCH_BUDGET_EXCEEDED
        assign[marker] = p
        used[p] = True
        lost = rejected[depth]
        ok = True
        for c in range(close_ptr[depth], close_ptr[depth + 1]):
            f = close_idx[c]
            t = tuples[f]
            i0 = assign[t[0]]
            i1 = assign[t[1]]
            i2 = assign[t[2]] if t[2] >= 0 else -1
            i3 = assign[t[3]] if t[3] >= 0 else -1
            v = _value(kinds[f], cloud, dist, i0, i1, i2, i3, axis)
            if not (v >= lower[f] and v <= upper[f]):
                lost += weights[f]
                if lost > allowed_reject:
                    ok = False
                    break
        if not ok:
            continue  # try the next point at this depth
        if depth == n_markers - 1:
            if n_solutions < max_solutions:
                for m in range(n_markers):
                    solutions[n_solutions, m] = assign[m]
                scores[n_solutions] = 1.0 - lost / total_weight if total_weight > 0 else 1.0
            n_solutions += 1
            continue
        rejected[depth + 1] = lost
        depth += 1
        next_point[depth] = 0
    return n_solutions, solutions, scores, nodes, SEARCH_DONE


@njit(parallel=True, cache=True)
def search_batch(
    points,
    offsets,
    candidate_mask,
    order,
    close_ptr,
    close_idx,
    kinds,
    tuples,
    lower,
    upper,
    weights,
    axis,
    min_score,
    max_solutions,
    node_budget,
):
    """:func:`search_frame` over CSR frames, one frame per ``prange`` iteration.

    Returns
    -------
    n_solutions : ndarray of shape (n_frames,), int64
    solutions : ndarray of shape (n_frames, max_solutions, n_markers), int64
        Point indices *within the frame*.
    scores : ndarray of shape (n_frames, max_solutions)
    nodes : ndarray of shape (n_frames,), int64
    status : ndarray of shape (n_frames,), int64
    """
    n_frames = offsets.shape[0] - 1
    n_markers = order.shape[0]
    n_solutions = np.zeros(n_frames, dtype=np.int64)
    solutions = np.full((n_frames, max_solutions, n_markers), -1, dtype=np.int64)
    scores = np.zeros((n_frames, max_solutions))
    nodes = np.zeros(n_frames, dtype=np.int64)
    status = np.zeros(n_frames, dtype=np.int64)
    for i in prange(n_frames):
        start = offsets[i]
        stop = offsets[i + 1]
        ns, sol, sc, nd, st = search_frame(
            points[start:stop],
            candidate_mask[start:stop],
            order,
            close_ptr,
            close_idx,
            kinds,
            tuples,
            lower,
            upper,
            weights,
            axis,
            min_score,
            max_solutions,
            node_budget,
        )
        n_solutions[i] = ns
        solutions[i] = sol
        scores[i] = sc
        nodes[i] = nd
        status[i] = st
    return n_solutions, solutions, scores, nodes, status

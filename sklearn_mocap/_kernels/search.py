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
depth ``d``, checked in that order: the order changes how soon a branch is
pruned, never which assignments survive, so the caller puts the checks that
reject most per unit of cost first.

Cost model
----------
Every pairwise distance of a frame is computed once, into a table that
distances, similarity ratios and elevations read (the table holds exactly
the bits :func:`~sklearn_mocap._kernels.geometry.segment_length` computes,
so a correctly labeled frame gets the very values its verifier learned
from). A candidate point at a depth costs one node and the checks up to the
first fatal rejection, nothing else: the assignment is only committed
(point marked used, next depth entered) when every check passes. Batches run
in chunks of frames that share one workspace, so nothing is allocated per
frame.
"""

import numpy as np
from numba import njit, prange

from .geometry import DISTANCE, ELEVATION, EPS, SIMILARITY_RATIO, feature_value, ratio_of_lengths

#: Status codes of a searched frame.
SEARCH_DONE = 0
SEARCH_BUDGET_EXCEEDED = 1

#: Frames that share one workspace in :func:`search_batch` (results do not depend on it).
_CHUNK = 32


@njit(cache=True)
def pairwise_distances(cloud):
    """``(n, n)`` Euclidean distances: shared by every distance and ratio check of a frame."""
    n = cloud.shape[0]
    out = np.zeros((n, n))
    _fill_distances(cloud, out.reshape(-1))
    return out


@njit(cache=True)
def _fill_distances(cloud, flat):
    # Row-major (n, n) table in the first n * n slots of ``flat``. The
    # difference is taken as cloud[j] - cloud[i] for i < j, segment_length's
    # arithmetic; its square is the same for either sign, so every entry is
    # bitwise segment_length(cloud, i, j) == segment_length(cloud, j, i).
    n = cloud.shape[0]
    for i in range(n):
        flat[i * n + i] = 0.0
        for j in range(i + 1, n):
            dx = cloud[j, 0] - cloud[i, 0]
            dy = cloud[j, 1] - cloud[i, 1]
            dz = cloud[j, 2] - cloud[i, 2]
            d = np.sqrt(dx * dx + dy * dy + dz * dz)
            flat[i * n + j] = d
            flat[j * n + i] = d


@njit(cache=True, inline="always")
def _value(kind, cloud, dist, n, i0, i1, i2, i3, axis):
    # Kinds built from lengths read the per-frame table; the others need
    # coordinates and go through the shared geometry kernel.
    if kind == DISTANCE:
        return dist[i0 * n + i1]
    if kind == SIMILARITY_RATIO:
        return ratio_of_lengths(dist[i0 * n + i1], dist[i2 * n + i3])
    if kind == ELEVATION:
        length = dist[i0 * n + i1]
        if length < EPS:
            return np.nan
        return (cloud[i0, axis] - cloud[i1, axis]) / length
    return feature_value(kind, cloud, i0, i1, i2, i3, axis)


@njit(cache=True)
def _search_into(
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
    node_budget,
    dist,
    assign,
    used,
    next_point,
    rejected,
    solutions,
    scores,
    evaluated,
    rejections,
):
    """The search of one frame, in caller-owned buffers.

    ``assign`` has one slot per solver-local marker (it may hold more
    markers than ``order`` assigns: a search over a prefix of the order
    leaves the others at ``-1``). ``dist``, ``used`` hold at least
    ``n_points ** 2`` and ``n_points`` entries, ``next_point`` and
    ``rejected`` at least ``len(order) + 1``. ``solutions`` (rows: stored
    solutions, columns: markers) and ``scores`` are written up to their
    first dimension; their other entries are left alone.

    When ``evaluated`` is non-empty (one slot per feature) the search
    profiles its checks instead of pruning at the first fatal one: every
    closing feature is evaluated, ``evaluated[f]`` and ``rejections[f]``
    count how often feature ``f`` was checked and failed. The set of
    surviving assignments is the same either way.

    Returns ``(n_solutions, nodes, status)``.
    """
    n_points = cloud.shape[0]
    n_depths = order.shape[0]
    max_solutions = solutions.shape[0]
    profile = evaluated.shape[0] > 0
    for m in range(assign.shape[0]):
        assign[m] = -1
    if n_depths == 0 or n_points < n_depths:
        return 0, 0, SEARCH_DONE
    _fill_distances(cloud, dist)
    for p in range(n_points):
        used[p] = False
    total_weight = 0.0
    for j in range(weights.shape[0]):
        total_weight += weights[j]
    allowed_reject = (1.0 - min_score) * total_weight + 1e-9 * total_weight

    n_solutions = 0
    nodes = 0
    depth = 0
    next_point[0] = 0
    rejected[0] = 0.0
    last = n_depths - 1
    while depth >= 0:
        marker = order[depth]
        previous = assign[marker]
        if previous >= 0:  # leaving this depth's previous choice
            used[previous] = False
        lo_c = close_ptr[depth]
        hi_c = close_ptr[depth + 1]
        base = rejected[depth]
        p = next_point[depth]
        lost = base
        found = False
        while p < n_points:
            if used[p] or not candidates[p]:
                p += 1
                continue
            nodes += 1
            if nodes > node_budget:
                assign[marker] = -1
                return n_solutions, nodes, SEARCH_BUDGET_EXCEEDED
            assign[marker] = p
            lost = base
            ok = True
            for c in range(lo_c, hi_c):
                f = close_idx[c]
                i2 = tuples[f, 2]
                i3 = tuples[f, 3]
                v = _value(
                    kinds[f],
                    cloud,
                    dist,
                    n_points,
                    assign[tuples[f, 0]],
                    assign[tuples[f, 1]],
                    assign[i2] if i2 >= 0 else -1,
                    assign[i3] if i3 >= 0 else -1,
                    axis,
                )
                if profile:
                    evaluated[f] += 1
                if not (v >= lower[f] and v <= upper[f]):
                    lost += weights[f]
                    if profile:
                        rejections[f] += 1
                    if lost > allowed_reject:
                        ok = False
                        if not profile:
                            break
            if ok:
                found = True
                break
            p += 1
        if not found:  # this depth is exhausted: back up
            assign[marker] = -1
            depth -= 1
            continue
        next_point[depth] = p + 1
        used[p] = True
        if depth == last:
            if n_solutions < max_solutions:
                for m in range(solutions.shape[1]):
                    solutions[n_solutions, m] = assign[m]
                scores[n_solutions] = 1.0 - lost / total_weight if total_weight > 0 else 1.0
            n_solutions += 1
            continue
        rejected[depth + 1] = lost
        depth += 1
        next_point[depth] = 0
    return n_solutions, nodes, SEARCH_DONE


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
        CSR of the features closing at each depth, checked in that order.
    kinds, tuples, lower, upper, weights : ndarray
        The selected weak classifiers.
    axis : int
        Vertical axis.
    min_score : float
        Lowest J a solution may have; 1 prunes at the first rejection.
    max_solutions : int
        Solutions stored (counting goes on past it).
    node_budget : int
        Candidate points tried (over all depths) before the frame is given up.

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
    dist = np.empty(n_points * n_points)
    assign = np.empty(n_markers, dtype=np.int64)
    used = np.empty(n_points, dtype=np.bool_)
    next_point = np.empty(n_markers + 1, dtype=np.int64)
    rejected = np.empty(n_markers + 1)
    no_profile = np.zeros(0, dtype=np.int64)
    n_solutions, nodes, status = _search_into(
        cloud, candidates, order, close_ptr, close_idx, kinds, tuples, lower, upper, weights, axis,
        min_score, node_budget, dist, assign, used, next_point, rejected, solutions, scores,
        no_profile, no_profile,
    )
    return n_solutions, solutions, scores, nodes, status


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
    """:func:`search_frame` over CSR frames, ``prange`` over chunks of frames.

    Every chunk allocates its workspace once, sized for its largest frame;
    frames are searched independently, so the results do not depend on the
    chunking or on the number of threads.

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
    n_chunks = (n_frames + _CHUNK - 1) // _CHUNK
    for chunk in prange(n_chunks):
        first = chunk * _CHUNK
        stop_frame = min(first + _CHUNK, n_frames)
        largest = 0
        for i in range(first, stop_frame):
            largest = max(largest, offsets[i + 1] - offsets[i])
        dist = np.empty(largest * largest)
        assign = np.empty(n_markers, dtype=np.int64)
        used = np.empty(largest, dtype=np.bool_)
        next_point = np.empty(n_markers + 1, dtype=np.int64)
        rejected = np.empty(n_markers + 1)
        no_profile = np.zeros(0, dtype=np.int64)
        for i in range(first, stop_frame):
            start = offsets[i]
            stop = offsets[i + 1]
            ns, nd, st = _search_into(
                points[start:stop], candidate_mask[start:stop], order, close_ptr, close_idx, kinds,
                tuples, lower, upper, weights, axis, min_score, node_budget, dist, assign, used,
                next_point, rejected, solutions[i], scores[i], no_profile, no_profile,
            )
            n_solutions[i] = ns
            nodes[i] = nd
            status[i] = st
    return n_solutions, solutions, scores, nodes, status


@njit(parallel=True, cache=True)
def count_partial_solutions(
    points, offsets, n_markers, order, close_ptr, close_idx, kinds, tuples, lower, upper, weights, axis,
    min_score, node_budget,
):
    """Accepted assignments of the markers ``order`` (a prefix of a search order), frame by frame.

    What a search order is fitted from: the number of partial labelings that
    survive the checks after the first ``k`` depths is the work the next
    depth multiplies. Features whose markers are not all in ``order`` must
    be left out of ``close_ptr``/``close_idx``.

    Parameters
    ----------
    points, offsets : ndarray
        CSR frames.
    n_markers : int
        Solver-local markers (the tuples' index range).
    order, close_ptr, close_idx, kinds, tuples, lower, upper, weights, axis, min_score, node_budget
        As in :func:`search_frame`.

    Returns
    -------
    n_solutions : ndarray of shape (n_frames,), int64
        Surviving partial assignments; frames over the budget give the
        count reached so far.
    nodes : ndarray of shape (n_frames,), int64
    status : ndarray of shape (n_frames,), int64
    """
    n_frames = offsets.shape[0] - 1
    n_depths = order.shape[0]
    n_solutions = np.zeros(n_frames, dtype=np.int64)
    nodes = np.zeros(n_frames, dtype=np.int64)
    status = np.zeros(n_frames, dtype=np.int64)
    n_chunks = (n_frames + _CHUNK - 1) // _CHUNK
    for chunk in prange(n_chunks):
        first = chunk * _CHUNK
        stop_frame = min(first + _CHUNK, n_frames)
        largest = 0
        for i in range(first, stop_frame):
            largest = max(largest, offsets[i + 1] - offsets[i])
        dist = np.empty(largest * largest)
        assign = np.empty(n_markers, dtype=np.int64)
        used = np.empty(largest, dtype=np.bool_)
        next_point = np.empty(n_depths + 1, dtype=np.int64)
        rejected = np.empty(n_depths + 1)
        solutions = np.empty((0, n_markers), dtype=np.int64)
        scores = np.empty(0)
        no_profile = np.zeros(0, dtype=np.int64)
        for i in range(first, stop_frame):
            start = offsets[i]
            stop = offsets[i + 1]
            ns, nd, st = _search_into(
                points[start:stop], np.ones(stop - start, dtype=np.bool_), order, close_ptr, close_idx,
                kinds, tuples, lower, upper, weights, axis, min_score, node_budget, dist, assign, used,
                next_point, rejected, solutions, scores, no_profile, no_profile,
            )
            n_solutions[i] = ns
            nodes[i] = nd
            status[i] = st
    return n_solutions, nodes, status


@njit(cache=True)
def profile_checks(
    points, offsets, order, close_ptr, close_idx, kinds, tuples, lower, upper, weights, axis, min_score,
    node_budget,
):
    """How often every feature is checked and fails in the searches of CSR frames.

    Every feature closing at a depth is evaluated for every candidate point
    there (no early exit), so ``rejections[f] / evaluated[f]`` is the share
    of the candidates at ``f``'s depth that ``f`` alone rejects: what orders
    the checks of a depth. Serial, so that the counts need no locks.

    Returns
    -------
    evaluated : ndarray of shape (n_features,), int64
    rejections : ndarray of shape (n_features,), int64
    """
    n_frames = offsets.shape[0] - 1
    n_markers = order.shape[0]
    evaluated = np.zeros(kinds.shape[0], dtype=np.int64)
    rejections = np.zeros(kinds.shape[0], dtype=np.int64)
    largest = 0
    for i in range(n_frames):
        largest = max(largest, offsets[i + 1] - offsets[i])
    dist = np.empty(largest * largest)
    assign = np.empty(n_markers, dtype=np.int64)
    used = np.empty(largest, dtype=np.bool_)
    next_point = np.empty(n_markers + 1, dtype=np.int64)
    rejected = np.empty(n_markers + 1)
    solutions = np.empty((0, n_markers), dtype=np.int64)
    scores = np.empty(0)
    for i in range(n_frames):
        start = offsets[i]
        stop = offsets[i + 1]
        _search_into(
            points[start:stop], np.ones(stop - start, dtype=np.bool_), order, close_ptr, close_idx, kinds,
            tuples, lower, upper, weights, axis, min_score, node_budget, dist, assign, used, next_point,
            rejected, solutions, scores, evaluated, rejections,
        )
    return evaluated, rejections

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
Every pairwise distance of a frame is computed once, into a table from
which every kind takes its lengths (no square root per check). The table
holds exactly the bits :func:`~sklearn_mocap._kernels.geometry.segment_length`
computes and the rest of each kind's arithmetic is the geometry kernel's,
operation for operation, so a correctly labeled frame gets the very values
its verifier learned from (tested bit for bit). A candidate point at a
depth costs one node and the checks up to the first fatal rejection,
nothing else: the assignment is only committed (point marked used, next
depth entered) when every check passes. Batches run in chunks of frames
that share one workspace, so nothing is allocated per frame.

Candidate windows
-----------------
A depth may name an *anchor*: one of its closing features, a distance or a
similarity ratio, whose other markers are already assigned. Its interval
then bounds the distance from the new point to one assigned point (for a
distance directly; for a ratio ``2 (x - y) / (x + y)`` with ``y`` known,
``x`` lies in ``[y (2 + lo) / (2 - lo), y (2 + hi) / (2 - hi)]``, and
symmetrically when the new marker is in the second segment). The points of
the frame sorted by distance to that assigned point (sorted once per point
and frame, when first needed) give the candidates inside the window by
binary search, and the others are never tried. The window is a superset of
the points that pass the anchor (ratio windows are widened by a relative
1e-9 against rounding), every check is still evaluated on the candidates
inside it, and it is used only when a rejection by the anchor alone would
be fatal (always with ``min_score=1``): anchors change the nodes visited
and the order in which solutions are found, never the set of solutions.
(Windows on the height of the new point, from height differences, save
few nodes and no time.)
"""

import numpy as np
from numba import njit, prange

from .geometry import (
    ANGLE,
    DISTANCE,
    ELEVATION,
    EPS,
    HEIGHT_DIFFERENCE,
    HORIZONTAL_CHIRALITY,
    SIGNED_VOLUME,
    SIMILARITY_RATIO,
    ratio_of_lengths,
)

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


@njit(cache=True, inline="always")
def _largest_frame(offsets, first, stop):
    # Most points in one of the CSR frames first..stop-1: the size a chunk's workspace needs.
    largest = 0
    for i in range(first, stop):
        largest = max(largest, offsets[i + 1] - offsets[i])
    return largest


@njit(cache=True, _nrt=False)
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
    # Every length comes from the per-frame table: the same bits as the
    # geometry kernel's segment_length (see _fill_distances), in the same
    # expressions as there, so each kind gives feature_value's value exactly.
    if kind == DISTANCE:
        return dist[i0 * n + i1]
    if kind == SIMILARITY_RATIO:
        return ratio_of_lengths(dist[i0 * n + i1], dist[i2 * n + i3])
    if kind == ELEVATION:
        length = dist[i0 * n + i1]
        if length < EPS:
            return np.nan
        return (cloud[i0, axis] - cloud[i1, axis]) / length
    if kind == ANGLE:
        lu = dist[i0 * n + i1]
        lw = dist[i0 * n + i2]
        if lu < EPS or lw < EPS:
            return np.nan
        ux = cloud[i1, 0] - cloud[i0, 0]
        uy = cloud[i1, 1] - cloud[i0, 1]
        uz = cloud[i1, 2] - cloud[i0, 2]
        wx = cloud[i2, 0] - cloud[i0, 0]
        wy = cloud[i2, 1] - cloud[i0, 1]
        wz = cloud[i2, 2] - cloud[i0, 2]
        c = (ux * wx + uy * wy + uz * wz) / (lu * lw)
        # Rounding can push |cosine| past 1 for (anti)parallel segments.
        if c > 1.0:
            c = 1.0
        elif c < -1.0:
            c = -1.0
        return np.arccos(c)
    if kind == HORIZONTAL_CHIRALITY:
        lu = dist[i0 * n + i1]
        lw = dist[i0 * n + i2]
        if lu < EPS or lw < EPS:
            return np.nan
        h1 = (axis + 1) % 3
        h2 = (axis + 2) % 3
        u1 = cloud[i1, h1] - cloud[i0, h1]
        u2 = cloud[i1, h2] - cloud[i0, h2]
        w1 = cloud[i2, h1] - cloud[i0, h1]
        w2 = cloud[i2, h2] - cloud[i0, h2]
        return (u1 * w2 - u2 * w1) / (lu * lw)
    if kind == SIGNED_VOLUME:
        lu = dist[i0 * n + i1]
        lv = dist[i0 * n + i2]
        lw = dist[i0 * n + i3]
        if lu < EPS or lv < EPS or lw < EPS:
            return np.nan
        ux = cloud[i1, 0] - cloud[i0, 0]
        uy = cloud[i1, 1] - cloud[i0, 1]
        uz = cloud[i1, 2] - cloud[i0, 2]
        vx = cloud[i2, 0] - cloud[i0, 0]
        vy = cloud[i2, 1] - cloud[i0, 1]
        vz = cloud[i2, 2] - cloud[i0, 2]
        wx = cloud[i3, 0] - cloud[i0, 0]
        wy = cloud[i3, 1] - cloud[i0, 1]
        wz = cloud[i3, 2] - cloud[i0, 2]
        det = ux * (vy * wz - vz * wy) - uy * (vx * wz - vz * wx) + uz * (vx * wy - vy * wx)
        return det / (lu * lv * lw)
    if kind == HEIGHT_DIFFERENCE:
        return cloud[i0, axis] - cloud[i1, axis]
    return np.nan


@njit(cache=True, inline="always")
def _assigned_value(f, kinds, tuples, cloud, dist, n, assign, axis):
    # Feature f's value on the points ``assign`` gives its markers (every one assigned).
    i2 = tuples[f, 2]
    i3 = tuples[f, 3]
    return _value(
        kinds[f], cloud, dist, n, assign[tuples[f, 0]], assign[tuples[f, 1]],
        assign[i2] if i2 >= 0 else -1, assign[i3] if i3 >= 0 else -1, axis,
    )


@njit(cache=True, inline="always")
def _before(nbd, nbr, i, j):
    # Entry i sorts before entry j: nearer, or as near with a lower index.
    return nbd[i] < nbd[j] or (nbd[i] == nbd[j] and nbr[i] < nbr[j])


@njit(cache=True, inline="always")
def _sift_down(nbd, nbr, base, root, size):
    while True:
        child = 2 * root + 1
        if child >= size:
            return
        if child + 1 < size and _before(nbd, nbr, base + child, base + child + 1):
            child += 1
        if not _before(nbd, nbr, base + root, base + child):
            return
        i, j = base + root, base + child
        nbd[i], nbd[j] = nbd[j], nbd[i]
        nbr[i], nbr[j] = nbr[j], nbr[i]
        root = child


@njit(cache=True, _nrt=False)
def _sort_row(dist, n, a, nbr, nbd):
    # Points of the frame by increasing distance to point ``a`` (ties by
    # index), into row ``a`` of the flat (n, n) buffers ``nbr`` / ``nbd``.
    # In place, allocating nothing (``_nrt=False``: see the package docstring).
    base = a * n
    if n <= 48:
        for j in range(n):
            d = dist[base + j]
            k = j
            while k > 0 and nbd[base + k - 1] > d:  # insertion sort: stable
                nbd[base + k] = nbd[base + k - 1]
                nbr[base + k] = nbr[base + k - 1]
                k -= 1
            nbd[base + k] = d
            nbr[base + k] = j
    else:  # heap sort on (distance, index): the same order, in n log n
        for j in range(n):
            nbd[base + j] = dist[base + j]
            nbr[base + j] = j
        for root in range(n // 2 - 1, -1, -1):
            _sift_down(nbd, nbr, base, root, n)
        for end in range(n - 1, 0, -1):
            nbd[base], nbd[base + end] = nbd[base + end], nbd[base]
            nbr[base], nbr[base + end] = nbr[base + end], nbr[base]
            _sift_down(nbd, nbr, base, 0, end)


@njit(cache=True, inline="always")
def _first_at_least(nbd, begin, end, value):
    # First position in the sorted ``nbd[begin:end]`` holding ``>= value``.
    while begin < end:
        mid = (begin + end) // 2
        if nbd[mid] < value:
            begin = mid + 1
        else:
            end = mid
    return begin


@njit(cache=True, inline="always")
def _first_above(nbd, begin, end, value):
    # First position in the sorted ``nbd[begin:end]`` holding ``> value``.
    while begin < end:
        mid = (begin + end) // 2
        if nbd[mid] <= value:
            begin = mid + 1
        else:
            end = mid
    return begin


@njit(cache=True, inline="always")
def _window(f, marker, kinds, tuples, lower, upper, assign, dist, n):
    """``(anchor point, low, high)`` of the distance from the new point, or ``(-1, 0, 0)``."""
    t0 = tuples[f, 0]
    t1 = tuples[f, 1]
    if kinds[f] == DISTANCE:
        if t0 == marker and t1 != marker:
            return assign[t1], lower[f], upper[f]
        if t1 == marker and t0 != marker:
            return assign[t0], lower[f], upper[f]
        return -1, 0.0, 0.0
    if kinds[f] != SIMILARITY_RATIO:
        return -1, 0.0, 0.0
    t2 = tuples[f, 2]
    t3 = tuples[f, 3]
    n_slots = (t0 == marker) + (t1 == marker) + (t2 == marker) + (t3 == marker)
    if n_slots != 1:
        return -1, 0.0, 0.0
    lo = lower[f]
    hi = upper[f]
    if t0 == marker or t1 == marker:
        # x = |AB| is new, y = |CD| known: x = y (2 + r) / (2 - r), increasing in r.
        anchor = assign[t1] if t0 == marker else assign[t0]
        y = dist[assign[t2] * n + assign[t3]]
        low = 0.0 if lo <= -2.0 else y * (2.0 + lo) / (2.0 - lo)
        high = np.inf if hi >= 2.0 else y * (2.0 + hi) / (2.0 - hi)
    else:
        # y = |CD| is new, x = |AB| known: y = x (2 - r) / (2 + r), decreasing in r.
        anchor = assign[t3] if t2 == marker else assign[t2]
        x = dist[assign[t0] * n + assign[t1]]
        low = 0.0 if hi >= 2.0 else x * (2.0 - hi) / (2.0 + hi)
        high = np.inf if lo <= -2.0 else x * (2.0 - lo) / (2.0 + lo)
    # A superset against rounding: the ratio itself is checked on every candidate.
    return anchor, low * (1.0 - 1e-9) - 1e-9, high * (1.0 + 1e-9) + 1e-9


@njit(cache=True, _nrt=False)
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
    anchors,
    dist,
    nbr,
    nbd,
    sorted_row,
    assign,
    used,
    state,
    rejected,
    solutions,
    scores,
    evaluated,
    rejections,
):
    """The search of one frame, in caller-owned buffers.

    ``anchors[d]`` is the anchor feature of depth ``d`` or ``-1``.
    ``assign`` has one slot per solver-local marker (it may hold more
    markers than ``order`` assigns: a search over a prefix of the order
    leaves the others at ``-1``). ``dist``, ``nbr``, ``nbd`` hold at least
    ``n_points ** 2`` entries, ``sorted_row`` and ``used`` ``n_points``,
    ``state`` is ``(3, len(order) + 1)`` (cursor, end and anchor point of
    every depth) and ``rejected`` ``len(order) + 1``. ``solutions`` (rows:
    stored solutions, columns: markers) and ``scores`` are written up to
    their first dimension, their other entries are left alone.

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
        sorted_row[p] = False
    total_weight = 0.0
    for j in range(weights.shape[0]):
        total_weight += weights[j]
    allowed_reject = (1.0 - min_score) * total_weight + 1e-9 * total_weight

    n_solutions = 0
    nodes = 0
    depth = 0
    rejected[0] = 0.0
    last = n_depths - 1
    entering = True
    while depth >= 0:
        marker = order[depth]
        if entering:
            # First visit of this depth under the current prefix: where to look.
            state[0, depth] = 0
            state[1, depth] = n_points
            state[2, depth] = -1
            f = anchors[depth]
            if f >= 0 and rejected[depth] + weights[f] > allowed_reject:
                a, low, high = _window(f, marker, kinds, tuples, lower, upper, assign, dist, n_points)
                if a >= 0:
                    if not sorted_row[a]:
                        _sort_row(dist, n_points, a, nbr, nbd)
                        sorted_row[a] = True
                    begin = a * n_points
                    state[0, depth] = _first_at_least(nbd, begin, begin + n_points, low) - begin
                    state[1, depth] = _first_above(nbd, begin, begin + n_points, high) - begin
                    state[2, depth] = a
            entering = False
        previous = assign[marker]
        if previous >= 0:  # leaving this depth's previous choice
            used[previous] = False
        lo_c = close_ptr[depth]
        hi_c = close_ptr[depth + 1]
        base = rejected[depth]
        k = state[0, depth]
        end = state[1, depth]
        row = state[2, depth] * n_points
        lost = base
        found = False
        p = -1
        while k < end:
            p = k if row < 0 else nbr[row + k]
            k += 1
            if used[p] or not candidates[p]:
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
                if profile:
                    evaluated[f] += 1
                v = _assigned_value(f, kinds, tuples, cloud, dist, n_points, assign, axis)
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
        if not found:  # this depth is exhausted: back up
            assign[marker] = -1
            depth -= 1
            continue
        state[0, depth] = k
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
        entering = True
    return n_solutions, nodes, SEARCH_DONE


@njit(cache=True)
def _workspace(n_points, n_markers, n_depths):
    """Buffers of :func:`_search_into` for frames of up to ``n_points`` points."""
    return (
        np.empty(n_points * n_points),
        np.empty(n_points * n_points, dtype=np.int64),
        np.empty(n_points * n_points),
        np.empty(n_points, dtype=np.bool_),
        np.empty(n_markers, dtype=np.int64),
        np.empty(n_points, dtype=np.bool_),
        np.empty((3, n_depths + 1), dtype=np.int64),
        np.empty(n_depths + 1),
    )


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
    anchors=None,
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
    anchors : ndarray of shape (n_markers,), int64, optional
        Anchor feature of every depth (a distance or similarity ratio
        closing there) or ``-1``; see "Candidate windows" in the module
        docstring. Default: none, every depth scans every point.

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
    n_markers = order.shape[0]
    if anchors is None:
        depth_anchor = np.full(n_markers, -1, dtype=np.int64)
    else:
        depth_anchor = anchors
    solutions = np.full((max_solutions, n_markers), -1, dtype=np.int64)
    scores = np.zeros(max_solutions)
    dist, nbr, nbd, sorted_row, assign, used, state, rejected = _workspace(cloud.shape[0], n_markers, n_markers)
    no_profile = np.zeros(0, dtype=np.int64)
    n_solutions, nodes, status = _search_into(
        cloud, candidates, order, close_ptr, close_idx, kinds, tuples, lower, upper, weights, axis,
        min_score, node_budget, depth_anchor, dist, nbr, nbd, sorted_row, assign, used, state, rejected,
        solutions, scores, no_profile, no_profile,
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
    anchors=None,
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
    if anchors is None:
        depth_anchor = np.full(n_markers, -1, dtype=np.int64)
    else:
        depth_anchor = anchors
    n_solutions = np.zeros(n_frames, dtype=np.int64)
    solutions = np.full((n_frames, max_solutions, n_markers), -1, dtype=np.int64)
    scores = np.zeros((n_frames, max_solutions))
    nodes = np.zeros(n_frames, dtype=np.int64)
    status = np.zeros(n_frames, dtype=np.int64)
    n_chunks = (n_frames + _CHUNK - 1) // _CHUNK
    for chunk in prange(n_chunks):
        first = chunk * _CHUNK
        stop_frame = min(first + _CHUNK, n_frames)
        largest = _largest_frame(offsets, first, stop_frame)
        dist, nbr, nbd, sorted_row, assign, used, state, rejected = _workspace(largest, n_markers, n_markers)
        no_profile = np.zeros(0, dtype=np.int64)
        for i in range(first, stop_frame):
            start = offsets[i]
            stop = offsets[i + 1]
            ns, nd, st = _search_into(
                points[start:stop], candidate_mask[start:stop], order, close_ptr, close_idx, kinds,
                tuples, lower, upper, weights, axis, min_score, node_budget, depth_anchor, dist, nbr, nbd,
                sorted_row, assign, used, state, rejected, solutions[i], scores[i], no_profile, no_profile,
            )
            n_solutions[i] = ns
            nodes[i] = nd
            status[i] = st
    return n_solutions, solutions, scores, nodes, status


@njit(cache=True, _nrt=False)
def _extend_one(
    cloud, partial, marker, features, kinds, tuples, lower, upper, weights, axis, base, allowed_reject,
    dist, used, assign, out_points, out_lost, passes,
):
    # Points that may take ``marker`` after the partial labeling ``partial``:
    # written to out_points / out_lost when they are non-empty, counted always.
    # The first passes.shape[0] features are evaluated on every point and
    # passes[c] counts the points that features[c] accepts on its own.
    n_points = cloud.shape[0]
    n_counted = passes.shape[0]
    for m in range(partial.shape[0]):
        assign[m] = partial[m]
    for p in range(n_points):
        used[p] = False
    for m in range(partial.shape[0]):
        if partial[m] >= 0:
            used[partial[m]] = True
    count = 0
    for p in range(n_points):
        if used[p]:
            continue
        assign[marker] = p
        lost = base
        ok = True
        for c in range(features.shape[0]):
            f = features[c]
            v = _assigned_value(f, kinds, tuples, cloud, dist, n_points, assign, axis)
            if v >= lower[f] and v <= upper[f]:
                if c < n_counted:
                    passes[c] += 1
            else:
                lost += weights[f]
                if lost > allowed_reject:
                    ok = False
                    if c + 1 >= n_counted:
                        break
        if ok:
            if out_points.shape[0] > 0:
                out_points[count] = p
                out_lost[count] = lost
            count += 1
    return count


@njit(cache=True)
def extend_partial_labelings(
    points, offsets, frame_of, partial, lost, marker, features, kinds, tuples, lower, upper, weights, axis,
    allowed_reject, materialize, n_counted=0,
):
    """Extend partial labelings by one marker, keeping the extensions that pass its checks.

    What a search order is fitted from: the number of partial labelings
    that survive the first ``k`` markers is the work the next depth of a
    search multiplies. Extending the survivors of a prefix costs one depth,
    where re-running the search over the prefix would cost all of them.

    Parameters
    ----------
    points, offsets : ndarray
        CSR frames.
    frame_of : ndarray of shape (n_partial,), int64
        Frame of every partial labeling.
    partial : ndarray of shape (n_partial, n_markers), int64
        Point (within its frame) of every solver-local marker, ``-1`` where
        unassigned (``marker`` must be unassigned).
    lost : ndarray of shape (n_partial,)
        Weight of the checks each partial labeling already failed.
    marker : int
        The marker to add.
    features : ndarray of int64
        The checks that close when ``marker`` is added.
    kinds, tuples, lower, upper, weights, axis
        As in :func:`search_frame`.
    allowed_reject : float
        Rejected weight that prunes (``(1 - min_score) * total + 1e-9 * total``
        as in the search).
    materialize : bool
        Also return the surviving extensions (else only their counts).
    n_counted : int, default=0
        For the first ``n_counted`` features, also count the candidate
        points each accepts on its own (they are evaluated on every
        candidate): what a candidate window built on it would leave to try.

    Returns
    -------
    counts : ndarray of shape (n_partial,), int64
        Surviving extensions of every partial labeling.
    passes : ndarray of shape (n_counted,), int64
        Candidates each of the first ``n_counted`` features accepts.
    candidates : int
        Candidate points tried over all partial labelings.
    frame_of, partial, lost : ndarray
        The extensions, in the order of their parents and then of the new
        point (empty unless ``materialize``).
    """
    n_partial = partial.shape[0]
    n_markers = partial.shape[1]
    counts = np.zeros(n_partial, dtype=np.int64)
    n_frames = offsets.shape[0] - 1
    largest = _largest_frame(offsets, 0, n_frames)
    dist = np.empty(largest * largest)
    used = np.empty(largest, dtype=np.bool_)
    assign = np.empty(n_markers, dtype=np.int64)
    passes = np.zeros(n_counted, dtype=np.int64)
    candidates = 0
    new_points = np.empty(largest if materialize else 0, dtype=np.int64)
    lost_of = np.empty(largest if materialize else 0)
    # Materialized extensions, grown by doubling.
    new_frame = np.empty(n_partial if materialize else 0, dtype=np.int64)
    new_partial = np.empty((n_partial if materialize else 0, n_markers), dtype=np.int64)
    new_lost = np.empty(n_partial if materialize else 0)
    total = 0
    frame = -1
    for r in range(n_partial):
        i = frame_of[r]
        cloud = points[offsets[i] : offsets[i + 1]]
        if i != frame:  # partial labelings come grouped by frame: one table per frame
            _fill_distances(cloud, dist)
            frame = i
        k = _extend_one(
            cloud, partial[r], marker, features, kinds, tuples, lower, upper, weights, axis, lost[r],
            allowed_reject, dist, used, assign, new_points, lost_of, passes,
        )
        counts[r] = k
        candidates += cloud.shape[0]
        for m in range(n_markers):
            if partial[r, m] >= 0:
                candidates -= 1
        if not materialize:
            continue
        if total + k > new_frame.shape[0]:
            size = max(2 * new_frame.shape[0], total + k)
            grown_frame = np.empty(size, dtype=np.int64)
            grown_partial = np.empty((size, n_markers), dtype=np.int64)
            grown_lost = np.empty(size)
            grown_frame[:total] = new_frame[:total]
            grown_partial[:total] = new_partial[:total]
            grown_lost[:total] = new_lost[:total]
            new_frame, new_partial, new_lost = grown_frame, grown_partial, grown_lost
        for j in range(k):
            new_frame[total] = i
            for m in range(n_markers):
                new_partial[total, m] = partial[r, m]
            new_partial[total, marker] = new_points[j]
            new_lost[total] = lost_of[j]
            total += 1
    return counts, passes, candidates, new_frame[:total].copy(), new_partial[:total].copy(), new_lost[:total].copy()


@njit(cache=True)
def profile_checks(
    points, offsets, order, close_ptr, close_idx, kinds, tuples, lower, upper, weights, axis, min_score,
    node_budget,
):
    """How often every feature is checked and fails in the searches of CSR frames.

    Every feature closing at a depth is evaluated for every candidate point
    there (no early exit, no candidate windows), so ``rejections[f] /
    evaluated[f]`` is the share of the candidates at ``f``'s depth that
    ``f`` alone rejects: what orders the checks of a depth and picks its
    anchor. Serial, so that the counts need no locks.

    Returns
    -------
    evaluated : ndarray of shape (n_features,), int64
    rejections : ndarray of shape (n_features,), int64
    """
    n_frames = offsets.shape[0] - 1
    n_markers = order.shape[0]
    depth_anchor = np.full(n_markers, -1, dtype=np.int64)
    evaluated = np.zeros(kinds.shape[0], dtype=np.int64)
    rejections = np.zeros(kinds.shape[0], dtype=np.int64)
    largest = _largest_frame(offsets, 0, n_frames)
    dist, nbr, nbd, sorted_row, assign, used, state, rejected = _workspace(largest, n_markers, n_markers)
    solutions = np.empty((0, n_markers), dtype=np.int64)
    scores = np.empty(0)
    for i in range(n_frames):
        start = offsets[i]
        stop = offsets[i + 1]
        _search_into(
            points[start:stop], np.ones(stop - start, dtype=np.bool_), order, close_ptr, close_idx, kinds,
            tuples, lower, upper, weights, axis, min_score, node_budget, depth_anchor, dist, nbr, nbd,
            sorted_row, assign, used, state, rejected, solutions, scores, evaluated, rejections,
        )
    return evaluated, rejections

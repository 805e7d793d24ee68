"""The occlusion-tolerant search with forward checking: the same answers in far fewer nodes.

:mod:`~sklearn_mocap._kernels.completion` searches the markers in a fixed
order and checks a feature when its last marker gets a point. That is cheap
per node, and fast where the frame is easy, but a frame whose labelings
agree with most checks until late (a weak verifier, a cloud of stray points)
can run out of its node budget and get no labels at all. This kernel finds
exactly the same best labelings (the same ``labels``, ``best`` and
``n_best``; the stored ``solutions`` may come in another order) with three
classic constraint-search devices:

* *domains*: every marker not yet searched keeps the set of points it may
  still take, a bit per point (``uint64`` words). A check is applied as soon
  as all its markers but one have points (*forward checking*): it clears the
  points that fail it from that marker's domain. Two-marker checks come from
  rows computed once per frame and point; so every point left in a domain
  passes every check over markers that have points, and a node costs no check;
* *fail first*: the next marker searched is the open one that the fewest
  free points fit (ties in the fitted order), so a marker no point fits is
  declared occluded at once;
* a *matching bound*: a branch is cut when the open markers cannot get
  enough points of their own (a largest matching of markers to the points of
  their domains) for the round's number of labeled markers.

It needs far fewer nodes than the fixed-order search (which keeps domains
of its own over the two-marker checks where occlusions are allowed), most
on raw clouds, but a node costs more (the checks it applies ahead; both:
``benchmarks/results/completion.md``). So it runs only on the frames that
the fixed-order search gives up at its budget, and only with
``CompletionSolver(forward_fallback=True)``.
The iterative deepening on the number of markers declared occluded, the
fixed labels and the labeling-matrix rule over the best labelings are those
of :mod:`~sklearn_mocap._kernels.completion`.
"""

import numpy as np
from llvmlite import ir
from numba import njit, prange, types
from numba.extending import intrinsic

from .completion import _CHUNK, SEARCH_FIXED_REJECTED, _all_fixed, _record_best
from .geometry import DISTANCE, ELEVATION, EPS, HEIGHT_DIFFERENCE
from .search import SEARCH_BUDGET_EXCEEDED, SEARCH_DONE, _assigned_value, _fill_distances, _largest_frame


@intrinsic
def _popcount(typingctx, x):
    """Set bits of a uint64: LLVM's ``ctpop`` (one instruction where the CPU has it)."""
    if x != types.uint64:
        return None

    def codegen(context, builder, signature, args):
        return builder.ctpop(args[0])

    return types.uint64(types.uint64), codegen


@intrinsic
def _lowest_bit(typingctx, x):
    """Index of the lowest set bit of a nonzero uint64: LLVM's ``cttz``."""
    if x != types.uint64:
        return None

    def codegen(context, builder, signature, args):
        return builder.cttz(args[0], ir.Constant(ir.IntType(1), 0))

    return types.uint64(types.uint64), codegen


@njit(cache=True)
def pair_links(kinds, tuples, n_markers):
    """The features over two markers, listed from each of their markers: what forward checking narrows.

    Returns ``(pair_feature, link_ptr, link_pair, link_dir, link_other,
    is_pair)``: ``pair_feature[i]`` is the feature of pair ``i``; marker
    ``m``'s links are ``link_ptr[m]:link_ptr[m + 1]``, each a pair, whether
    ``m`` is the feature's second marker (``link_dir`` 1) and the other
    marker; ``is_pair`` flags those features among all.
    """
    n_features = kinds.shape[0]
    is_pair = np.zeros(n_features, dtype=np.bool_)
    link_ptr = np.zeros(n_markers + 1, dtype=np.int64)
    n_pairs = 0
    for f in range(n_features):
        k = kinds[f]
        a = tuples[f, 0]
        b = tuples[f, 1]
        if (k == DISTANCE or k == HEIGHT_DIFFERENCE or k == ELEVATION) and a >= 0 and b >= 0 and a != b:
            is_pair[f] = True
            n_pairs += 1
            link_ptr[a + 1] += 1
            link_ptr[b + 1] += 1
    for m in range(n_markers):
        link_ptr[m + 1] += link_ptr[m]
    pair_feature = np.empty(n_pairs, dtype=np.int64)
    link_pair = np.empty(2 * n_pairs, dtype=np.int64)
    link_dir = np.empty(2 * n_pairs, dtype=np.int64)
    link_other = np.empty(2 * n_pairs, dtype=np.int64)
    fill = link_ptr[:-1].copy()
    i = 0
    for f in range(n_features):
        if not is_pair[f]:
            continue
        pair_feature[i] = f
        for side in range(2):
            m = tuples[f, side]
            link_pair[fill[m]] = i
            link_dir[fill[m]] = side
            link_other[fill[m]] = tuples[f, 1 - side]
            fill[m] += 1
        i += 1
    return pair_feature, link_ptr, link_pair, link_dir, link_other, is_pair


@njit(cache=True, inline="always")
def _pair_row(i, side, p, pair_feature, kinds, lower, upper, cloud, dist, n_points, n_words, axis, rows, ready):
    """Offset in ``rows`` of the points the other marker of pair ``i`` may take when this one has point ``p``.

    Computed on first use per frame: bit ``q`` is set when the feature
    passes with ``p`` on the marker at tuple slot ``side`` and ``q`` on the other.
    """
    slot = (i * 2 + side) * n_points + p
    start = slot * n_words
    if not ready[slot]:
        f = pair_feature[i]
        kind = kinds[f]
        lo = lower[f]
        hi = upper[f]
        for w in range(n_words):
            rows[start + w] = np.uint64(0)
        # _value's arithmetic for each two-marker kind, without its dispatch per point.
        for q in range(n_points):
            if kind == DISTANCE:
                v = dist[p * n_points + q]
            else:
                v = cloud[p, axis] - cloud[q, axis] if side == 0 else cloud[q, axis] - cloud[p, axis]
                if kind == ELEVATION:
                    length = dist[p * n_points + q]
                    v = v / length if length >= EPS else np.nan
            if v >= lo and v <= hi:
                rows[start + (q >> 6)] |= np.uint64(1) << np.uint64(q & 63)
        ready[slot] = True
    return start


@njit(cache=True)
def marker_checks(kinds, tuples, check_order, is_pair, n_markers):
    """Every feature over three or four markers, listed under each of its markers in the priority order.

    Returns ``(check_ptr, check_idx, check_others)``: marker ``m``'s
    features are ``check_idx[check_ptr[m]:check_ptr[m + 1]]``, in the order
    of ``check_order``; ``check_others[c]`` holds the feature's other
    markers as bits (``(n_markers + 63) // 64`` words per entry), so that
    whether they all have points is one test per word.
    """
    check_ptr = np.zeros(n_markers + 1, dtype=np.int64)
    for c in range(check_order.shape[0]):
        f = check_order[c]
        if is_pair[f]:
            continue
        for s in range(4):
            t = tuples[f, s]
            if t >= 0 and _first_slot(tuples, f, t) == s:
                check_ptr[t + 1] += 1
    for m in range(n_markers):
        check_ptr[m + 1] += check_ptr[m]
    check_idx = np.empty(check_ptr[n_markers], dtype=np.int64)
    n_mwords = (n_markers + 63) >> 6
    check_others = np.zeros(check_ptr[n_markers] * n_mwords, dtype=np.uint64)
    fill = check_ptr[:-1].copy()
    for c in range(check_order.shape[0]):
        f = check_order[c]
        if is_pair[f]:
            continue
        for s in range(4):
            t = tuples[f, s]
            if t >= 0 and _first_slot(tuples, f, t) == s:
                check_idx[fill[t]] = f
                for r in range(4):
                    o = tuples[f, r]
                    if o >= 0 and o != t:
                        check_others[fill[t] * n_mwords + (o >> 6)] |= np.uint64(1) << np.uint64(o & 63)
                fill[t] += 1
    return check_ptr, check_idx, check_others


@njit(cache=True, inline="always")
def _first_slot(tuples, f, t):
    # The first tuple slot of feature f that holds marker t.
    for s in range(4):
        if tuples[f, s] == t:
            return s
    return -1


@njit(cache=True, _nrt=False)
def _matching_size(domains, level, decided, free_bits, n_points, n_words, needed, match_point, match_marker,
                   from_marker, queue, visited):
    """Size of a largest matching of the open markers to free points of their domains, counted up to ``needed``.

    Each open marker needs a point of its own, so this caps how many more
    markers a branch can assign (tighter than counting markers or points).
    Augmenting paths by breadth-first search over bitsets.
    """
    n_markers = decided.shape[0]
    for p in range(n_points):
        match_point[p] = -1
    size = 0
    n_left = 0
    for u in range(n_markers):
        match_marker[u] = -1
        if not decided[u]:
            n_left += 1
    for u in range(n_markers):
        if decided[u]:
            continue
        n_left -= 1
        for w in range(n_words):
            visited[w] = np.uint64(0)
        head = 0
        tail = 1
        queue[0] = u
        found = False
        while head < tail and not found:
            x = queue[head]
            head += 1
            for w in range(n_words):
                bits = domains[level + x * n_words + w] & free_bits[w] & ~visited[w]
                while bits != np.uint64(0):
                    p = w * 64 + np.int64(_lowest_bit(bits))
                    bits &= bits - np.uint64(1)
                    visited[w] |= np.uint64(1) << np.uint64(p & 63)
                    from_marker[p] = x
                    if match_point[p] < 0:
                        # Augment: p goes to x, x's old point to the marker that reached it, back to u.
                        while True:
                            y = from_marker[p]
                            q = match_marker[y]
                            match_point[p] = y
                            match_marker[y] = p
                            if q < 0:
                                break
                            p = q
                        found = True
                        break
                    queue[tail] = match_point[p]
                    tail += 1
                if found:
                    break
        if found:
            size += 1
            if size >= needed:
                return size
        if size + n_left < needed:
            return size
    return size


@njit(cache=True, inline="always")
def _narrow(f, u, offset, kinds, tuples, lower, upper, cloud, dist, n_points, n_words, axis, assign, free_bits,
            domains):
    """Clear from marker ``u``'s domain (at ``offset``) the free points that fail feature ``f``.

    Every other marker of ``f`` has its point in ``assign``.
    """
    for w in range(n_words):
        bits = domains[offset + w] & free_bits[w]
        while bits != np.uint64(0):
            q = w * 64 + np.int64(_lowest_bit(bits))
            bits &= bits - np.uint64(1)
            assign[u] = q
            v = _assigned_value(f, kinds, tuples, cloud, dist, n_points, assign, axis)
            if not (v >= lower[f] and v <= upper[f]):
                domains[offset + w] &= ~(np.uint64(1) << np.uint64(q & 63))
    assign[u] = -1


@njit(cache=True, _nrt=False)
def _complete_into(
    cloud, candidates, fixed, rank, kinds, tuples, lower, upper, axis, min_markers, max_occluded, node_budget,
    links, checks, dist, assign, decided, depth_marker, skipped, remaining, domains, rows, ready, free_bits, union,
    placed, match_point, match_marker, from_marker, queue, visited, consensus, solutions,
):
    """Search one frame in caller-owned buffers; returns ``(best, n_best, nodes, status)``.

    ``rank`` is every marker's place in the fitted order (the tie-break),
    ``links`` :func:`pair_links` and ``checks`` :func:`marker_checks` of the
    features. ``consensus`` (one slot per marker) receives the agreed
    labeling: the fixed points, the point every best labeling gives a
    searched marker, ``-1`` elsewhere. ``solutions`` receives the first best
    labelings (rows).
    """
    pair_feature, link_ptr, link_pair, link_dir, link_other, is_pair = links
    check_ptr, check_idx, check_others = checks
    n_points = cloud.shape[0]
    n_markers = fixed.shape[0]
    n_words = (n_points + 63) >> 6
    n_mwords = placed.shape[0]
    _fill_distances(cloud, dist)
    for slot in range(pair_feature.shape[0] * 2 * n_points):
        ready[slot] = False
    n_fixed = 0
    for w in range(n_mwords):
        placed[w] = np.uint64(0)
    for w in range(n_words):
        free_bits[w] = np.uint64(0)
    for p in range(n_points):
        if candidates[p]:
            free_bits[p >> 6] |= np.uint64(1) << np.uint64(p & 63)
    for m in range(n_markers):
        assign[m] = fixed[m]
        consensus[m] = fixed[m]
        decided[m] = fixed[m] >= 0
        if fixed[m] >= 0:
            n_fixed += 1
            placed[m >> 6] |= np.uint64(1) << np.uint64(m & 63)
            free_bits[fixed[m] >> 6] &= ~(np.uint64(1) << np.uint64(fixed[m] & 63))
    n_depths = n_markers - n_fixed
    n_free = 0
    for w in range(n_words):
        n_free += np.int64(_popcount(free_bits[w]))
    # Every marker's domain: the points it may still take, a bit per point.
    # A check is applied as soon as all of its markers but one have points
    # (forward checking): it clears the points that fail it from that
    # marker's domain. So a point left in a domain passes every check over
    # markers with points, and the search only picks points from domains.
    for m in range(n_markers):
        for w in range(n_words):
            domains[m * n_words + w] = ~np.uint64(0)
    for f in range(kinds.shape[0]):
        # Checks among fixed markers decide whether the fixed labels stand; the
        # ones with a single searched marker narrow its domain.
        u = -1
        n_open = 0
        for s in range(4):
            t = tuples[f, s]
            if t >= 0 and fixed[t] < 0 and t != u:
                u = t
                n_open += 1
        if n_open == 0:
            v = _assigned_value(f, kinds, tuples, cloud, dist, n_points, assign, axis)
            if not (v >= lower[f] and v <= upper[f]):
                return 0, 0, 0, SEARCH_FIXED_REJECTED
        elif n_open == 1:
            _narrow(f, u, u * n_words, kinds, tuples, lower, upper, cloud, dist, n_points, n_words, axis, assign,
                    free_bits, domains)
    if n_depths == 0:
        return _all_fixed(fixed, n_fixed, min_markers, solutions)
    # Iterative deepening on the markers declared occluded: first labelings
    # that declare as few as the cloud allows, one more at every round, up to
    # max_occluded. The first round with a solution holds the best ones, and
    # a round prunes every branch that would declare more than it allows.
    nodes = 0
    first_round = n_depths - n_free if n_depths > n_free else 0
    last_round = max_occluded if max_occluded < n_depths else n_depths
    for allowed in range(first_round, last_round + 1):
        best = n_fixed + n_depths - allowed
        if best < min_markers:
            break
        n_best = 0
        n_assigned = 0
        depth = 0
        entering = True
        while depth >= 0:
            if depth == n_depths:  # a leaf: every searched marker has a point or is declared occluded
                n_best = _record_best(assign, n_best, consensus, solutions)
                depth -= 1
                entering = False
                continue
            level = depth * n_markers * n_words
            below = level + n_markers * n_words
            if entering:
                # Next, the open marker that the fewest free points fit (fail
                # first; ties in the fitted order). Bound: how many open
                # markers can still get points of their own.
                marker = -1
                fewest = n_points + 1
                n_open = 0
                for w in range(n_words):
                    union[w] = np.uint64(0)
                for u in range(n_markers):
                    if decided[u]:
                        continue
                    count = 0
                    for w in range(n_words):
                        x = domains[level + u * n_words + w] & free_bits[w]
                        union[w] |= x
                        count += np.int64(_popcount(x))
                    if count > 0:
                        n_open += 1
                    if count < fewest or (count == fewest and rank[u] < rank[marker]):
                        marker = u
                        fewest = count
                n_fit = 0
                for w in range(n_words):
                    n_fit += np.int64(_popcount(union[w]))
                needed = best - n_fixed - n_assigned
                if min(n_open, n_fit) < needed or (needed > 0 and _matching_size(
                    domains, level, decided, free_bits, n_points, n_words, needed, match_point, match_marker,
                    from_marker, queue, visited,
                ) < needed):
                    depth -= 1
                    entering = False
                    continue
                depth_marker[depth] = marker
                decided[marker] = True
                skipped[depth] = False
                for w in range(n_words):
                    remaining[depth * n_words + w] = domains[level + marker * n_words + w] & free_bits[w]
                entering = False
            else:  # back from the depth below: undo this depth's choice
                marker = depth_marker[depth]
                previous = assign[marker]
                if previous >= 0:
                    free_bits[previous >> 6] |= np.uint64(1) << np.uint64(previous & 63)
                    placed[marker >> 6] &= ~(np.uint64(1) << np.uint64(marker & 63))
                    assign[marker] = -1
                    n_assigned -= 1
                    n_free += 1
                elif skipped[depth]:
                    decided[marker] = False
                    depth -= 1
                    continue
            # The next point of the marker's domain, lowest index first.
            p = -1
            for w in range(n_words):
                x = remaining[depth * n_words + w]
                if x != np.uint64(0):
                    remaining[depth * n_words + w] = x & (x - np.uint64(1))
                    p = w * 64 + np.int64(_lowest_bit(x))
                    break
            if p >= 0:
                nodes += 1
                if nodes > node_budget:
                    return best, n_best, nodes, SEARCH_BUDGET_EXCEEDED
                assign[marker] = p
                free_bits[p >> 6] &= ~(np.uint64(1) << np.uint64(p & 63))
                placed[marker >> 6] |= np.uint64(1) << np.uint64(marker & 63)
                n_assigned += 1
                n_free -= 1
                # The next depth's domains: this one's, narrowed by the checks
                # that the new point leaves with one open marker.
                for u in range(n_markers):
                    if not decided[u]:
                        for w in range(n_words):
                            domains[below + u * n_words + w] = domains[level + u * n_words + w]
                for c in range(link_ptr[marker], link_ptr[marker + 1]):
                    u = link_other[c]
                    if decided[u]:
                        continue
                    start = _pair_row(link_pair[c], link_dir[c], p, pair_feature, kinds, lower, upper, cloud, dist,
                                      n_points, n_words, axis, rows, ready)
                    for w in range(n_words):
                        domains[below + u * n_words + w] &= rows[start + w]
                for c in range(check_ptr[marker], check_ptr[marker + 1]):
                    u = -1
                    n_open = 0
                    for w in range(n_mwords):
                        x = check_others[c * n_mwords + w] & ~placed[w]
                        if x != np.uint64(0):
                            n_open += np.int64(_popcount(x))
                            u = w * 64 + np.int64(_lowest_bit(x))
                    if n_open == 1 and not decided[u]:
                        _narrow(check_idx[c], u, below + u * n_words, kinds, tuples, lower, upper, cloud, dist,
                                n_points, n_words, axis, assign, free_bits, domains)
                depth += 1
                entering = True
                continue
            # Every point tried: declare the marker occluded, if the round still allows it.
            skipped[depth] = True
            room = n_depths - depth - 1
            if n_free < room:
                room = n_free
            if n_fixed + n_assigned + room >= best:
                for u in range(n_markers):
                    if not decided[u]:
                        for w in range(n_words):
                            domains[below + u * n_words + w] = domains[level + u * n_words + w]
                depth += 1
                entering = True
                continue
            decided[marker] = False
            depth -= 1
        if n_best > 0:
            return best, n_best, nodes, SEARCH_DONE
    for m in range(n_markers):
        consensus[m] = fixed[m]
    return n_fixed, 0, nodes, SEARCH_DONE


@njit(cache=True)
def _workspace(n_points, n_markers, n_pairs):
    n_words = max((n_points + 63) >> 6, 1)
    return (
        np.empty(n_points * n_points),
        np.empty(n_markers, dtype=np.int64),
        np.empty(n_markers, dtype=np.bool_),
        np.empty(n_markers + 1, dtype=np.int64),
        np.empty(n_markers + 1, dtype=np.bool_),
        np.empty((n_markers + 1) * n_words, dtype=np.uint64),
        np.empty((n_markers + 1) * n_markers * n_words, dtype=np.uint64),
        np.empty(max(n_pairs * 2 * n_points * n_words, 1), dtype=np.uint64),
        np.empty(max(n_pairs * 2 * n_points, 1), dtype=np.bool_),
        np.empty(n_words, dtype=np.uint64),
        np.empty(n_words, dtype=np.uint64),
        np.empty((n_markers + 63) >> 6, dtype=np.uint64),
        np.empty(n_points, dtype=np.int64),
        np.empty(n_markers, dtype=np.int64),
        np.empty(n_points, dtype=np.int64),
        np.empty(n_markers + 1, dtype=np.int64),
        np.empty(n_words, dtype=np.uint64),
    )


@njit(parallel=True, cache=True)
def complete_batch_forward(
    points, offsets, candidate_mask, fixed, order, check_order, kinds, tuples, lower, upper, axis, min_markers,
    max_occluded, node_budget, max_solutions,
):
    """:func:`~sklearn_mocap._kernels.completion.complete_batch` with forward checking: same arguments, same answers.

    ``order`` only breaks ties between markers that equally few points fit;
    ``check_order`` orders the checks a new point applies. ``node_budget``
    counts the points given to a marker (each passes every check so far).
    Returns ``labels, best, n_best, solutions, nodes, status`` as there;
    ``labels``, ``best`` and ``n_best`` equal its answer on every frame both
    finish, the stored ``solutions`` may differ in order.
    """
    n_frames = offsets.shape[0] - 1
    n_markers = fixed.shape[1]
    labels = np.full((n_frames, n_markers), -1, dtype=np.int64)
    best = np.zeros(n_frames, dtype=np.int64)
    n_best = np.zeros(n_frames, dtype=np.int64)
    solutions = np.full((n_frames, max_solutions, n_markers), -1, dtype=np.int64)
    nodes = np.zeros(n_frames, dtype=np.int64)
    status = np.zeros(n_frames, dtype=np.int64)
    links = pair_links(kinds, tuples, n_markers)
    checks = marker_checks(kinds, tuples, check_order, links[5], n_markers)
    rank = np.empty(n_markers, dtype=np.int64)
    for j in range(order.shape[0]):
        rank[order[j]] = j
    n_chunks = (n_frames + _CHUNK - 1) // _CHUNK
    for chunk in prange(n_chunks):
        first = chunk * _CHUNK
        stop_frame = min(first + _CHUNK, n_frames)
        largest = _largest_frame(offsets, first, stop_frame)
        (dist, assign, decided, depth_marker, skipped, remaining, domains, rows, ready, free_bits, union, placed,
         match_point, match_marker, from_marker, queue, visited) = _workspace(largest, n_markers, links[0].shape[0])
        for i in range(first, stop_frame):
            start = offsets[i]
            stop = offsets[i + 1]
            b, nb, nd, st = _complete_into(
                points[start:stop], candidate_mask[start:stop], fixed[i], rank, kinds, tuples, lower, upper, axis,
                min_markers, max_occluded, node_budget, links, checks, dist, assign, decided, depth_marker, skipped,
                remaining, domains, rows, ready, free_bits, union, placed, match_point, match_marker, from_marker,
                queue, visited, labels[i], solutions[i],
            )
            if st != SEARCH_DONE:
                for m in range(n_markers):
                    labels[i, m] = fixed[i, m]
            best[i] = b
            n_best[i] = nb
            nodes[i] = nd
            status[i] = st
    return labels, best, n_best, solutions, nodes, status

"""The occlusion-tolerant tree search: the largest labelings the verifier accepts, and what they agree on.

The paper's solver (:mod:`~sklearn_mocap._kernels.search`) assigns every
marker of its subset or gives no answer: one occluded marker and the frame is
lost. This search may also declare a marker *occluded* (leave it
unassigned), and looks for the labelings with the most markers assigned:

* a weak classifier is checked once all of its markers are assigned; one
  over an occluded marker is never checked (it has nothing to measure);
* labelings may start from *fixed* labels (what an ensemble already
  decided): those markers keep their points, which no other marker may take;
* the search deepens on the number of markers declared occluded: a first
  round allows as few as the cloud's size forces (none when there are as
  many points as markers), every next round one more, and the first round
  that finds labelings ends it; within a round a branch that would declare
  more markers occluded than allowed is pruned. So every labeling with the
  most markers assigned (at least ``min_markers``) is found, and a frame
  with its markers all present costs what the strict search costs;
* in a round that allows occlusions (and a frame of at most 64 points),
  every marker still to search keeps a *domain*, a bit per point: the free
  points that pass its two-marker checks (distances, height differences,
  elevations) with every marker that has a point. Only its domain's points
  are tried, and a branch is cut where the markers left cannot reach the
  round's number of labels (fewer of them with a non-empty domain, or fewer
  points in their domains, than labels to go; a point only one marker can
  take gives at most one label per such marker, and where that count is
  just enough, the marker at hand must take such a point: it is not
  declared occluded). A marker wrongly declared
  occluded leaves its point to markers that cannot take it: that branch
  ends at once instead of at the last depth (how many nodes that saves:
  ``benchmarks/results/completion.md``). A depth then
  tries its domain's points, lowest index first, instead of a window;
* the answer is what every best labeling agrees on (the labeling matrix's
  rule, Sec. 4.3, over the solutions of one search): a marker gets a point
  only when all of them give it that point, else it is declared occluded.

So a frame with 4 of 15 markers occluded is answered by the one 11-marker
labeling that passes every check over its 11 markers, and a marker that two
equally good labelings put on different points (a stray point that fits as
well as the real one) stays unlabeled instead of being guessed.

The feature arrays are the verifier's (``tuples`` in the solver's marker
indices, ``-1`` unused), and the hard rule applies (one rejection prunes;
:func:`complete_batch_with_outliers` lets a few checks fail by a little).
The checks close per frame: a feature is checked at the depth of the last of
its markers the search assigns, in the priority order ``check_order``
(features checked at the same depth keep that order, so the solver's own
schedule, most rejecting per cost first, carries over); a depth lists the
checks over no marker declared occluded again only where the markers
declared occluded above it changed. A depth's candidate
points are windowed by its first closing distance or similarity ratio whose
other markers are assigned, as in the strict search.

A frame that runs out of its node budget here is searched again by
:mod:`~sklearn_mocap._kernels.forward` (same answers, far fewer nodes, dearer
ones): the solver does that, not this kernel.

:func:`tie_break_batch` decides between best labelings that label the same
markers with different points (in a real capture, a marker of another set a
few centimetres from a model marker): the one whose feature values lie
nearest the centres of the verifier's intervals, where it is nearer than
every other by a margin. :func:`occlusion_tie_break_batch` decides between
best labelings that label different markers (one declares occluded a marker
that another labels) where they place every point of the cloud: the one
whose checks are most typical of the training frames, by a relative margin.
"""

import numpy as np
from numba import njit, prange
from numba.cpython.unsafe.numbers import trailing_zeros

from .geometry import DISTANCE, SIMILARITY_RATIO, feature_value
from .search import (
    SEARCH_BUDGET_EXCEEDED,
    SEARCH_DONE,
    _assigned_value,
    _fill_distances,
    _largest_frame,
    _first_above,
    _first_at_least,
    _sort_row,
    _value,
    _window,
)

#: Status of a frame whose fixed labels fail a check among themselves.
SEARCH_FIXED_REJECTED = 2

_CHUNK = 32


@njit(cache=True, inline="always")
def _closing_depth(tuples, f, position):
    # Depth of the last of feature f's markers the search assigns; -1 when all are fixed.
    last = -1
    for s in range(4):
        t = tuples[f, s]
        if t >= 0 and position[t] > last:
            last = position[t]
    return last


@njit(cache=True, inline="always")
def _record_best(assign, n_best, consensus, solutions):
    """Fold a best labeling (a leaf of the round) into the consensus and the stored solutions; returns ``n_best + 1``."""
    n_markers = assign.shape[0]
    if n_best == 0:
        for m in range(n_markers):
            consensus[m] = assign[m]
    else:
        for m in range(n_markers):
            if consensus[m] != assign[m]:
                consensus[m] = -1
    if n_best < solutions.shape[0]:
        for m in range(n_markers):
            solutions[n_best, m] = assign[m]
    return n_best + 1


@njit(cache=True, inline="always")
def _all_fixed(fixed, n_fixed, min_markers, solutions):
    """The answer of a frame with every marker fixed: the fixed labeling is the one solution, if large enough."""
    if n_fixed < min_markers:
        return n_fixed, 0, 0, SEARCH_DONE
    if solutions.shape[0] > 0:
        for m in range(fixed.shape[0]):
            solutions[0, m] = fixed[m]
    return n_fixed, 1, 0, SEARCH_DONE


@njit(cache=True)
def marker_partners(kinds, tuples, n_markers):
    """Per marker, the markers it shares two-marker checks with, and those checks: the table of the domains.

    Returns ``(partner_ptr, partner_marker, check_ptr, check_feature,
    check_first, entry_of)``: marker ``m``'s partners are the entries
    ``partner_ptr[m]:partner_ptr[m + 1]``; entry ``e`` is marker
    ``partner_marker[e]``, and its checks with ``m`` are the features
    ``check_feature[check_ptr[e]:check_ptr[e + 1]]`` (``check_first``: ``m``
    is the feature's first marker); ``entry_of[m, b]`` is the entry of
    ``b`` among ``m``'s partners, ``-1`` for none.

    The forward-checking kernel's :func:`~sklearn_mocap._kernels.forward.pair_links`
    lists the same checks one by one; grouped by partner, a domain is
    narrowed once per marker placed instead of once per check, which is
    faster for the same nodes and labels.
    """
    n_features = kinds.shape[0]
    shared = np.zeros((n_markers, n_markers), dtype=np.int64)
    for f in range(n_features):
        a, b = tuples[f, 0], tuples[f, 1]
        if tuples[f, 2] < 0 and a >= 0 and b >= 0 and a != b:
            shared[a, b] += 1
            shared[b, a] += 1
    partner_ptr = np.zeros(n_markers + 1, dtype=np.int64)
    for m in range(n_markers):
        partner_ptr[m + 1] = partner_ptr[m]
        for b in range(n_markers):
            if shared[m, b] > 0:
                partner_ptr[m + 1] += 1
    n_entries = partner_ptr[n_markers]
    partner_marker = np.empty(n_entries, dtype=np.int64)
    check_ptr = np.zeros(n_entries + 1, dtype=np.int64)
    entry_of = np.full((n_markers, n_markers), -1, dtype=np.int64)
    e = 0
    for m in range(n_markers):
        for b in range(n_markers):
            if shared[m, b] > 0:
                partner_marker[e] = b
                entry_of[m, b] = e
                check_ptr[e + 1] = check_ptr[e] + shared[m, b]
                e += 1
    check_feature = np.empty(check_ptr[n_entries], dtype=np.int64)
    check_first = np.empty(check_ptr[n_entries], dtype=np.bool_)
    filled = check_ptr[:-1].copy()
    for f in range(n_features):
        a, b = tuples[f, 0], tuples[f, 1]
        if tuples[f, 2] < 0 and a >= 0 and b >= 0 and a != b:
            for m, other, first in ((a, b, True), (b, a, False)):
                e = entry_of[m, other]
                check_feature[filled[e]] = f
                check_first[filled[e]] = first
                filled[e] += 1
    return partner_ptr, partner_marker, check_ptr, check_feature, check_first, entry_of


@njit(cache=True, _nrt=False)
def _pair_mask(e, q, cloud, dist, n_points, partners, kinds, lower, upper, axis):
    """The points partner entry ``e``'s marker may take with its partner at ``q``: a bit per point.

    Bit ``p`` is set when every two-marker check between the entry's marker
    (see :func:`marker_partners`) at ``p`` and its partner at ``q`` passes.
    """
    check_ptr, check_feature, check_first = partners[2], partners[3], partners[4]
    bits = np.uint64(0)
    for p in range(n_points):
        if p == q:
            continue
        ok = True
        for c in range(check_ptr[e], check_ptr[e + 1]):
            f = check_feature[c]
            if check_first[c]:
                v = _value(kinds[f], cloud, dist, n_points, p, q, -1, -1, axis)
            else:
                v = _value(kinds[f], cloud, dist, n_points, q, p, -1, -1, axis)
            if not (v >= lower[f] and v <= upper[f]):
                ok = False
                break
        if ok:
            bits |= np.uint64(1) << np.uint64(p)
    return bits


@njit(cache=True, inline="always")
def _cached_mask(e, q, cloud, dist, n_points, partners, kinds, lower, upper, axis, masks, mask_ready):
    """:func:`_pair_mask`, computed the first time a frame needs it."""
    slot = e * n_points + q
    if not mask_ready[slot]:
        masks[slot] = _pair_mask(e, q, cloud, dist, n_points, partners, kinds, lower, upper, axis)
        mask_ready[slot] = True
    return masks[slot]


@njit(cache=True, inline="always")
def _n_bits(x):
    n = 0
    while x:
        x &= x - np.uint64(1)
        n += 1
    return n


@njit(cache=True, _nrt=False)
def _complete_into(
    cloud, candidates, fixed, order, check_order, kinds, tuples, lower, upper, axis, min_markers, max_occluded,
    node_budget, outer_lower, outer_upper, max_outliers, partners, dist, nbr, nbd, sorted_row, assign, used,
    depth_marker, position, close_ptr, close_idx, close_bits, cursor, end, pending, forced, row, skipped,
    outliers_at, masks, mask_ready, domain, active, n_active, active_key, consensus, solutions,
):
    """Search one frame in caller-owned buffers; returns ``(best, n_best, nodes, status)``.

    ``consensus`` (one slot per marker) receives the agreed labeling:
    the fixed points, the point every best labeling gives a searched marker,
    ``-1`` elsewhere. ``solutions`` receives the first best labelings (rows).
    Up to ``max_outliers`` checks of a labeling may fail ``lower``, ``upper``
    where they pass ``outer_lower``, ``outer_upper`` (``outliers_at[d]``:
    how many the choice at depth ``d`` used). ``partners`` is
    :func:`marker_partners`'s table. In a frame of at most 64 points, a
    round that allows occlusions keeps a *domain* per depth: the free points
    that pass every two-marker check with the markers assigned so far
    (``masks``: :func:`_pair_mask`, computed when first needed and kept for
    the frame, ``mask_ready``). Only those
    points are tried, and a branch is cut where the markers left cannot
    reach the round's number of labels with them (fewer markers with a
    point left, or fewer points some marker can take, than labels to go,
    counting a point only one marker can take once per such marker); there
    a depth tries its domain's points (``pending``: those left to try) and,
    where only the points no other marker can take reach the round's count,
    only those, without declaring its marker occluded (``forced``).
    ``close_bits`` holds, per closing check, the depths of its other
    markers: a depth's list of checks is the ones whose bits miss the
    depths declared occluded above.
    """
    n_points = cloud.shape[0]
    n_markers = fixed.shape[0]
    n_features = kinds.shape[0]
    _fill_distances(cloud, dist)
    n_free = 0
    for p in range(n_points):
        used[p] = False
        sorted_row[p] = False
    n_fixed = 0
    for m in range(n_markers):
        assign[m] = fixed[m]
        consensus[m] = fixed[m]
        if fixed[m] >= 0:
            used[fixed[m]] = True
            n_fixed += 1
    for p in range(n_points):
        if candidates[p] and not used[p]:
            n_free += 1
    # The searched markers, in the fitted order, and where each closes a feature.
    n_depths = 0
    for j in range(order.shape[0]):
        m = order[j]
        position[m] = -1
        if fixed[m] < 0:
            depth_marker[n_depths] = m
            position[m] = n_depths
            n_depths += 1
    for d in range(n_depths + 2):
        close_ptr[d] = 0
    # Windows must hold every point a check may still accept: the outer intervals where outliers are allowed.
    window_lower = outer_lower if max_outliers > 0 else lower
    window_upper = outer_upper if max_outliers > 0 else upper
    partner_ptr, partner_marker, entry_of = partners[0], partners[1], partners[5]
    for k in range(partner_ptr[n_markers] * n_points):
        mask_ready[k] = False
    one = np.uint64(1)
    for d in range(n_markers):
        active_key[d] = -1  # no list yet
    n_outliers = 0
    for c in range(n_features):
        f = check_order[c]
        last = _closing_depth(tuples, f, position)
        if last < 0:
            # Every marker fixed: the fixed labels must pass it.
            v = _assigned_value(f, kinds, tuples, cloud, dist, n_points, assign, axis)
            if not (v >= lower[f] and v <= upper[f]):
                if n_outliers < max_outliers and v >= outer_lower[f] and v <= outer_upper[f]:
                    n_outliers += 1
                    continue
                return 0, 0, 0, SEARCH_FIXED_REJECTED
            continue
        close_ptr[last + 2] += 1
    for d in range(n_depths):
        close_ptr[d + 2] += close_ptr[d + 1]
    for c in range(n_features):  # counting sort, stable: the priority order within a depth
        f = check_order[c]
        last = _closing_depth(tuples, f, position)
        if last >= 0:
            k = close_ptr[last + 1]
            close_idx[k] = f
            close_ptr[last + 1] += 1
            # The depths of f's other searched markers: f is checked where none of them is declared occluded.
            bits = 0
            for slot in range(4):
                t = tuples[f, slot]
                if t >= 0 and position[t] >= 0 and position[t] != last and position[t] < 62:
                    bits |= 1 << position[t]
            close_bits[k] = bits
    # close_ptr[d]..close_ptr[d + 1] now spans depth d's features.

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
        # Domains where a round allows occlusions (a frame without any is cheap as it is).
        domains = allowed > 0 and n_points <= 64
        n_best = 0
        n_assigned = 0
        depth = 0
        entering = True
        while depth >= 0:
            if depth == n_depths:  # a leaf: every searched marker assigned or declared occluded
                n_best = _record_best(assign, n_best, consensus, solutions)
                depth -= 1
                entering = False
                continue
            marker = depth_marker[depth]
            if entering:
                room = n_depths - depth
                if n_free < room:
                    room = n_free
                if domains and n_fixed + n_assigned + room >= best:
                    # This depth's domains: the level above's, narrowed by the choice made there.
                    level = depth * n_markers
                    if depth == 0:
                        free = np.uint64(0)
                        for q in range(n_points):
                            if candidates[q] and not used[q]:
                                free |= one << np.uint64(q)
                        for d in range(n_depths):
                            m = depth_marker[d]
                            bits = free
                            for e in range(partner_ptr[m], partner_ptr[m + 1]):
                                q = assign[partner_marker[e]]  # a fixed marker's point
                                if q >= 0:
                                    bits &= _cached_mask(e, q, cloud, dist, n_points, partners, kinds, window_lower,
                                                         window_upper, axis, masks, mask_ready)
                            domain[m] = bits
                    else:
                        above = depth_marker[depth - 1]
                        q = assign[above]
                        for d in range(depth, n_depths):
                            m = depth_marker[d]
                            bits = domain[level - n_markers + m]
                            if q >= 0:
                                bits &= ~(one << np.uint64(q))
                                e = entry_of[m, above]
                                if e >= 0:
                                    bits &= _cached_mask(e, q, cloud, dist, n_points, partners, kinds, window_lower,
                                                         window_upper, axis, masks, mask_ready)
                            domain[level + m] = bits
                    union = np.uint64(0)
                    shared = np.uint64(0)
                    n_open = 0
                    for d in range(depth, n_depths):
                        bits = domain[level + depth_marker[d]]
                        if bits:
                            n_open += 1
                            shared |= union & bits
                            union |= bits
                    # Labels the markers left can still give: each needs a point of its own,
                    # and the points only one marker can take give at most one label per such marker.
                    if n_open < room:
                        room = n_open
                    single = union & ~shared
                    reach = _n_bits(shared)
                    if single:
                        for d in range(depth, n_depths):
                            if domain[level + depth_marker[d]] & single:
                                reach += 1
                    if reach < room:
                        room = reach
                    # Where that count is exactly what the round needs, a marker with points only it
                    # can take must take one of them (else two labels are lost): so must this one.
                    forced[depth] = (
                        n_fixed + n_assigned + reach == best and (domain[level + marker] & single) != 0
                    )
                if n_fixed + n_assigned + room < best:
                    depth -= 1
                    entering = False
                    continue
                # The checks closing here over no marker declared occluded, listed again only
                # where the markers declared occluded above differ from the last list's.
                key = 0
                if n_depths <= 62:
                    for d in range(depth):
                        if assign[depth_marker[d]] < 0:
                            key |= 1 << d
                else:
                    key = -2  # more depths than a key has bits: list every time
                if key < 0 or key != active_key[depth]:
                    n = 0
                    for c in range(close_ptr[depth], close_ptr[depth + 1]):
                        f = close_idx[c]
                        if key >= 0:
                            open_marker = (close_bits[c] & key) != 0
                        else:
                            open_marker = False
                            for slot in range(4):
                                t = tuples[f, slot]
                                if t >= 0 and t != marker and assign[t] < 0:
                                    open_marker = True
                        if not open_marker:
                            active[depth * n_features + n] = f
                            n += 1
                    n_active[depth] = n
                    active_key[depth] = key
                skipped[depth] = False
                outliers_at[depth] = 0
                cursor[depth] = 0
                end[depth] = n_points
                row[depth] = -1
                if domains:
                    # The domain's points are the ones to try: no window needed.
                    pending[depth] = domain[depth * n_markers + marker]
                    if forced[depth]:
                        pending[depth] &= single
                else:
                    for c in range(depth * n_features, depth * n_features + n_active[depth]):
                        f = active[c]  # its other markers all have points
                        if kinds[f] != DISTANCE and kinds[f] != SIMILARITY_RATIO:
                            continue
                        a, low, high = _window(f, marker, kinds, tuples, window_lower, window_upper, assign, dist,
                                               n_points)
                        if a < 0:
                            continue
                        if not sorted_row[a]:
                            _sort_row(dist, n_points, a, nbr, nbd)
                            sorted_row[a] = True
                        begin = a * n_points
                        cursor[depth] = _first_at_least(nbd, begin, begin + n_points, low) - begin
                        end[depth] = _first_above(nbd, begin, begin + n_points, high) - begin
                        row[depth] = a
                        break
                entering = False
            else:  # back from the depth below: undo this depth's choice
                previous = assign[marker]
                if previous >= 0:
                    used[previous] = False
                    assign[marker] = -1
                    n_assigned -= 1
                    n_free += 1
                    n_outliers -= outliers_at[depth]
                    outliers_at[depth] = 0
                elif skipped[depth]:
                    depth -= 1
                    continue
            found = False
            k = cursor[depth]
            stop = end[depth]
            base = row[depth] * n_points
            to_try = pending[depth]
            p = -1
            while True:
                if domains:  # the domain's points left, lowest first
                    if not to_try:
                        break
                    p = np.int64(trailing_zeros(to_try))
                    to_try &= to_try - one
                else:  # the window's points
                    if k >= stop:
                        break
                    p = k if row[depth] < 0 else nbr[base + k]
                    k += 1
                    if used[p] or not candidates[p]:
                        continue
                nodes += 1
                if nodes > node_budget:
                    return best, n_best, nodes, SEARCH_BUDGET_EXCEEDED
                assign[marker] = p
                ok = True
                extra = 0
                first_active = depth * n_features
                for c in range(first_active, first_active + n_active[depth]):
                    f = active[c]  # every marker of f has its point: none is declared occluded
                    i0 = assign[tuples[f, 0]]
                    i1 = assign[tuples[f, 1]]
                    i2 = tuples[f, 2]
                    i3 = tuples[f, 3]
                    i2 = assign[i2] if i2 >= 0 else -1
                    i3 = assign[i3] if i3 >= 0 else -1
                    v = _value(kinds[f], cloud, dist, n_points, i0, i1, i2, i3, axis)
                    if not (v >= lower[f] and v <= upper[f]):
                        if n_outliers + extra < max_outliers and v >= outer_lower[f] and v <= outer_upper[f]:
                            extra += 1
                            continue
                        ok = False
                        break
                if ok:
                    found = True
                    break
            cursor[depth] = k
            pending[depth] = to_try
            if found:
                used[p] = True
                n_assigned += 1
                n_free -= 1
                outliers_at[depth] = extra
                n_outliers += extra
                depth += 1
                entering = True
                continue
            assign[marker] = -1
            # Every point tried: declare the marker occluded, if the round still allows it.
            skipped[depth] = True
            room = n_depths - depth - 1
            if n_free < room:
                room = n_free
            if n_fixed + n_assigned + room >= best and not (domains and forced[depth]):
                depth += 1
                entering = True
                continue
            depth -= 1
        if n_best > 0:
            return best, n_best, nodes, SEARCH_DONE
    for m in range(n_markers):
        consensus[m] = fixed[m]
    return n_fixed, 0, nodes, SEARCH_DONE


@njit(cache=True)
def _workspace(n_points, n_markers, n_features):
    return (
        np.empty(n_points * n_points),
        np.empty(n_points * n_points, dtype=np.int64),
        np.empty(n_points * n_points),
        np.empty(n_points, dtype=np.bool_),
        np.empty(n_markers, dtype=np.int64),
        np.empty(n_points, dtype=np.bool_),
        np.empty(n_markers, dtype=np.int64),
        np.empty(n_markers, dtype=np.int64),
        np.empty(n_markers + 2, dtype=np.int64),
        np.empty(max(n_features, 1), dtype=np.int64),
        np.empty(max(n_features, 1), dtype=np.int64),
        np.empty(n_markers + 1, dtype=np.int64),
        np.empty(n_markers + 1, dtype=np.int64),
        np.zeros(n_markers + 1, dtype=np.uint64),
        np.zeros(n_markers + 1, dtype=np.bool_),
        np.empty(n_markers + 1, dtype=np.int64),
        np.empty(n_markers + 1, dtype=np.bool_),
        np.empty(n_markers + 1, dtype=np.int64),
        np.empty(max(n_markers * n_markers * n_points, 1), dtype=np.uint64),
        np.empty(max(n_markers * n_markers * n_points, 1), dtype=np.bool_),
        np.empty((n_markers + 1) * n_markers, dtype=np.uint64),
        np.empty(max(n_markers * n_features, 1), dtype=np.int64),
        np.empty(n_markers, dtype=np.int64),
        np.empty(n_markers, dtype=np.int64),
    )


def complete_batch(
    points, offsets, candidate_mask, fixed, order, check_order, kinds, tuples, lower, upper, axis, min_markers,
    max_occluded, node_budget, max_solutions,
):
    """The occlusion-tolerant search over CSR frames, ``prange`` over chunks of frames.

    Parameters
    ----------
    points, offsets : ndarray
        CSR frames.
    candidate_mask : ndarray of shape (n_points_total,), bool
        Points the search may give to a searched marker.
    fixed : ndarray of shape (n_frames, n_markers), int64
        Point (within its frame) of every fixed marker, ``-1`` for the
        markers to search.
    order : ndarray of shape (n_markers,)
        Order in which the searched markers are tried (fixed ones are passed over).
    check_order : ndarray of shape (n_features,)
        Every feature once, in the order they are checked within a depth.
    kinds, tuples, lower, upper, axis
        The verifier's selected weak classifiers (hard rule).
    min_markers : int
        Fewest markers (fixed included) a labeling must assign to count.
    max_occluded : int
        Most searched markers a labeling may declare occluded.
    node_budget : int
        Candidate points tried per frame before the frame is given up.
    max_solutions : int
        Best labelings stored per frame (counting goes on).

    Returns
    -------
    labels : ndarray of shape (n_frames, n_markers), int64
        The agreed labeling: point within the frame, or ``-1``.
    best : ndarray of shape (n_frames,), int64
        Markers the best labelings assign.
    n_best : ndarray of shape (n_frames,), int64
        How many labelings reach it (0: none with ``min_markers``).
    solutions : ndarray of shape (n_frames, max_solutions, n_markers), int64
    nodes, status : ndarray of shape (n_frames,), int64
        ``SEARCH_DONE``, ``SEARCH_BUDGET_EXCEEDED`` or ``SEARCH_FIXED_REJECTED``;
        a frame that is not done keeps its fixed labels only.
    """
    return complete_batch_with_outliers(
        points, offsets, candidate_mask, fixed, order, check_order, kinds, tuples, lower, upper, axis, min_markers,
        max_occluded, node_budget, max_solutions, lower, upper, 0,
    )


@njit(parallel=True, cache=True)
def complete_batch_with_outliers(
    points, offsets, candidate_mask, fixed, order, check_order, kinds, tuples, lower, upper, axis, min_markers,
    max_occluded, node_budget, max_solutions, outer_lower, outer_upper, max_outliers,
):
    """:func:`complete_batch` where up to ``max_outliers`` checks of a labeling may fail by a little.

    A check that fails its interval ``lower``, ``upper`` but passes the
    wider ``outer_lower``, ``outer_upper`` is an *outlier*; a labeling may
    have up to ``max_outliers`` of them (fixed labels' own checks included)
    and still count. With ``max_outliers=0`` this is :func:`complete_batch`.
    The relaxed search of :class:`~sklearn_mocap.solver.CompletionSolver`
    uses it: a true labeling of a person unlike the training people often
    misses just one check, by more than the intervals' margin.
    """
    n_frames = offsets.shape[0] - 1
    n_markers = fixed.shape[1]
    labels = np.full((n_frames, n_markers), -1, dtype=np.int64)
    best = np.zeros(n_frames, dtype=np.int64)
    n_best = np.zeros(n_frames, dtype=np.int64)
    solutions = np.full((n_frames, max_solutions, n_markers), -1, dtype=np.int64)
    nodes = np.zeros(n_frames, dtype=np.int64)
    status = np.zeros(n_frames, dtype=np.int64)
    partners = marker_partners(kinds, tuples, n_markers)
    n_chunks = (n_frames + _CHUNK - 1) // _CHUNK
    for chunk in prange(n_chunks):
        first = chunk * _CHUNK
        stop_frame = min(first + _CHUNK, n_frames)
        largest = _largest_frame(offsets, first, stop_frame)
        (dist, nbr, nbd, sorted_row, assign, used, depth_marker, position, close_ptr, close_idx, close_bits, cursor,
         end, pending, forced, row, skipped, outliers_at, masks, mask_ready, domain, active, n_active,
         active_key) = _workspace(largest, n_markers, kinds.shape[0])
        for i in range(first, stop_frame):
            start = offsets[i]
            stop = offsets[i + 1]
            b, nb, nd, st = _complete_into(
                points[start:stop], candidate_mask[start:stop], fixed[i], order, check_order, kinds, tuples,
                lower, upper, axis, min_markers, max_occluded, node_budget, outer_lower, outer_upper, max_outliers,
                partners, dist, nbr, nbd, sorted_row, assign, used, depth_marker, position, close_ptr, close_idx,
                close_bits, cursor, end, pending, forced, row, skipped, outliers_at, masks, mask_ready, domain, active,
                n_active, active_key, labels[i], solutions[i],
            )
            if st != SEARCH_DONE:
                for m in range(n_markers):
                    labels[i, m] = fixed[i, m]
            best[i] = b
            n_best[i] = nb
            nodes[i] = nd
            status[i] = st
    return labels, best, n_best, solutions, nodes, status


@njit(cache=True, _nrt=False)
def _deviation(cloud, labeling, kinds, tuples, centre, scale, axis):
    """Sum over the checks of a labeling of ``((value - centre) / scale)**2``, and how many checks it took.

    Checks over an unassigned marker, and checks without a positive finite
    ``scale``, are left out.
    """
    total = 0.0
    n_checks = 0
    for f in range(kinds.shape[0]):
        if not (scale[f] > 0.0 and scale[f] < np.inf and np.isfinite(centre[f])):
            continue
        t0, t1, t2, t3 = tuples[f, 0], tuples[f, 1], tuples[f, 2], tuples[f, 3]
        p0 = labeling[t0]
        p1 = labeling[t1]
        p2 = labeling[t2] if t2 >= 0 else -1
        p3 = labeling[t3] if t3 >= 0 else -1
        if p0 < 0 or p1 < 0 or (t2 >= 0 and p2 < 0) or (t3 >= 0 and p3 < 0):
            continue
        value = feature_value(kinds[f], cloud, p0, p1, p2, p3, axis)
        if np.isfinite(value):
            z = (value - centre[f]) / scale[f]
            total += z * z
            n_checks += 1
    return total, n_checks


@njit(cache=True, inline="always")
def _all_known(done, n_best, solutions, i):
    """Frame ``i``'s search finished with at least two best labelings, every one of them stored."""
    return done[i] and n_best[i] >= 2 and n_best[i] <= solutions.shape[1]


@njit(cache=True, _nrt=False)
def _same_markers(solutions, i, k):
    """The first ``k`` stored labelings of frame ``i`` assign the same markers (to whichever points)."""
    for s in range(1, k):
        for m in range(solutions.shape[2]):
            if (solutions[i, s, m] >= 0) != (solutions[i, 0, m] >= 0):
                return False
    return True


@njit(cache=True, _nrt=False)
def _decide(out, broken, i, cloud, solutions, k, kinds, tuples, centre, scale, axis, margin, relative, scores, rival):
    """Score frame ``i``'s ``k`` best labelings by :func:`_deviation`; each marker the lowest wins by its margin takes its point.

    ``margin`` holds one margin per marker. ``relative=False``: the score is
    the sum, and a labeling wins marker ``m`` when every labeling that gives
    the marker another point (or none) scores more than ``margin[m]`` above
    it. ``relative=True``: the mean over the checks (labelings of different
    markers check different features), and those must score more than
    ``(1 + margin[m])`` times as much. So one
    close tie leaves only its own markers open, not the frame. ``scores``
    (``k`` values) and ``rival`` (one per marker) are scratch rows.
    """
    lowest = np.inf
    chosen = -1
    for s in range(k):
        total, n_checks = _deviation(cloud, solutions[i, s], kinds, tuples, centre, scale, axis)
        score = total
        if relative:
            score = total / n_checks if n_checks > 0 else 0.0
        scores[s] = score
        if score < lowest:
            lowest = score
            chosen = s
    n_markers = out.shape[1]
    for m in range(n_markers):
        rival[m] = np.inf
    for s in range(k):
        if s == chosen:
            continue
        for m in range(n_markers):
            if solutions[i, s, m] != solutions[i, chosen, m] and scores[s] < rival[m]:
                rival[m] = scores[s]
    for m in range(n_markers):
        point = solutions[i, chosen, m]
        if point < 0 or out[i, m] == point:
            continue
        wins = rival[m] > (1.0 + margin[m]) * lowest if relative else rival[m] - lowest > margin[m]
        if wins:
            out[i, m] = point
            broken[i] = True


@njit(parallel=True, cache=True)
def tie_break_batch(points, offsets, labels, n_best, solutions, done, kinds, tuples, lower, upper, axis, margin):
    """Where a frame's best labelings label the same markers, label each marker the best-fitting one wins by ``margin``.

    A frame qualifies when its search finished (``done``) with at least two
    best labelings, all of them stored (``n_best <= solutions.shape[1]``), and they all assign the same
    markers (they differ only in which point is which). Each is scored by
    the sum over its checks of ``((value - centre) / half-width)**2`` of their
    intervals (:func:`_deviation`). A marker takes the lowest-scoring
    labeling's point where every labeling that gives it another point
    scores more than its ``margin`` above it: one close tie (two points that
    fit one marker equally) leaves that marker open, not the frame.
    Frames with a single best labeling, or whose best labelings label
    different markers (one says a marker is occluded, another labels it),
    keep the agreed labels.

    Parameters
    ----------
    points, offsets : ndarray
        CSR frames, as searched.
    labels, n_best, solutions : ndarray
        :func:`complete_batch`'s answer (labels: the agreed labeling).
    done : ndarray of shape (n_frames,), bool
        Frames whose search finished (status ``SEARCH_DONE``); the others
        keep their labels.
    kinds, tuples, lower, upper, axis
        The verifier's selected weak classifiers.
    margin : ndarray of shape (n_markers,)
        Per marker, the least difference of scores between the
        best-fitting labeling and any labeling that gives the marker
        another point (``inf``: never decided).

    Returns
    -------
    labels : ndarray of shape (n_frames, n_markers), int64
        A new array: the agreed labels, with the markers decided added.
    broken : ndarray of shape (n_frames,), bool
        Frames with a marker decided.
    """
    out = labels.copy()
    broken = np.zeros(labels.shape[0], dtype=np.bool_)
    centre = 0.5 * (upper + lower)
    half = 0.5 * (upper - lower)
    scores = np.empty((labels.shape[0], solutions.shape[1]))
    rival = np.empty(labels.shape)
    for i in prange(labels.shape[0]):
        if _all_known(done, n_best, solutions, i) and _same_markers(solutions, i, n_best[i]):
            cloud = points[offsets[i] : offsets[i + 1]]
            _decide(
                out, broken, i, cloud, solutions, n_best[i], kinds, tuples, centre, half, axis, margin, False,
                scores[i], rival[i],
            )
    return out, broken


@njit(parallel=True, cache=True)
def occlusion_tie_break_batch(points, offsets, candidates, fixed, labels, n_best, solutions, done, kinds, tuples, mean,
                              std, axis, margin):
    """Where a frame's best labelings label different markers and place every point, take the most typical by ``margin``.

    The frames :func:`tie_break_batch` leaves: best labelings (at least two,
    all stored, search finished) of which one declares occluded a marker
    that another labels. Only a frame whose best labelings each place every
    point they may use (``candidates`` not ``fixed``) qualifies: the tie is
    then only about which marker each point is. (Where points are left
    over, one may be a marker of another set standing in for a model
    marker, which the training frames cannot weigh.) Each labeling is scored
    by the mean over its checks of ``((value - mean) / std)**2`` with the
    training ``mean`` and ``std`` of every check (:func:`_deviation`). A
    marker takes the lowest-scoring labeling's point where every labeling
    that gives it another point, or declares it occluded, scores more than
    ``(1 + margin)`` times the lowest (its own margin for each marker).

    Parameters
    ----------
    points, offsets : ndarray
        CSR frames, as searched.
    candidates : ndarray of shape (n_points,), bool
        The points the search could assign.
    fixed : ndarray of shape (n_frames, n_markers), int64
        The labels it started from (``-1`` for none).
    labels, n_best, solutions, done
        As for :func:`tie_break_batch`.
    kinds, tuples : ndarray
        The verifier's selected weak classifiers.
    mean, std : ndarray of shape (n_features,)
        Their values over the training frames
        (:func:`~sklearn_mocap._kernels.boosting.feature_moments`).
    axis : int
    margin : ndarray of shape (n_markers,)
        Per marker, the least relative excess over the lowest score of any
        labeling that gives the marker another point or none.

    Returns
    -------
    labels : ndarray of shape (n_frames, n_markers), int64
        A new array: the agreed labels, with the markers decided added.
    broken : ndarray of shape (n_frames,), bool
        Frames with a marker decided.
    """
    out = labels.copy()
    broken = np.zeros(labels.shape[0], dtype=np.bool_)
    scores = np.empty((labels.shape[0], solutions.shape[1]))
    rival = np.empty(labels.shape)
    for i in prange(labels.shape[0]):
        if not _all_known(done, n_best, solutions, i) or _same_markers(solutions, i, n_best[i]):
            continue
        # Every point the search could use placed (the best labelings all place as many).
        n_placed = 0
        for m in range(labels.shape[1]):
            if solutions[i, 0, m] >= 0 and fixed[i, m] < 0:
                n_placed += 1
        n_candidates = 0
        for p in range(offsets[i], offsets[i + 1]):
            if candidates[p]:
                n_candidates += 1
        if n_placed == n_candidates:
            cloud = points[offsets[i] : offsets[i + 1]]
            _decide(
                out, broken, i, cloud, solutions, n_best[i], kinds, tuples, mean, std, axis, margin, True, scores[i],
                rival[i],
            )
    return out, broken

"""Search orders: in which order the tree searches assign markers and check features.

None of these choices changes which labelings a search accepts, only how
fast it finds them. :func:`closing_schedule` says which checks close at each
depth; :func:`fit_marker_order` is the greedy weight order;
:func:`fit_search_order` measures the strict search's order and its order of
checks on training clouds; :func:`climb_completion_order` improves the
occlusion-tolerant search's order by swaps measured on training clouds.
"""

from __future__ import annotations

import numpy as np

from .._kernels.completion import complete_batch
from .._kernels.geometry import DISTANCE, SIMILARITY_RATIO
from .._kernels.search import extend_partial_labelings, profile_checks
from ._stages import _MIN_COMPLETION_MARKERS

__all__ = ["climb_completion_order", "closing_schedule", "fit_marker_order", "fit_search_order"]


def closing_schedule(order, feature_markers, priority=None, defer=None):
    """Which selected features close at each depth of the search, and in which order they are checked.

    A feature closes at the depth where the last of its markers is assigned.
    ``order`` may be a prefix of a search order (the markers assigned at the
    first depths): features with a marker outside it never close and are
    left out.

    Parameters
    ----------
    order : array-like of shape (n_depths,)
        Solver-local marker assigned at each depth.
    feature_markers : ndarray of shape (n_features, 4)
        Solver-local marker indices of each feature, ``-1`` in unused slots.
    priority : array-like of shape (n_features,), optional
        Within a depth, features are checked by decreasing priority (ties
        and ``None``: in feature order). The search prunes at the first
        fatal rejection, so checks that reject most per unit of cost should
        come first; the order never changes which labelings are accepted.
    defer : array-like of shape (n_features,) of bool, optional
        Features checked at the last depth only, after the others there:
        checks that almost never reject a partial labeling cost more on the
        way down than they save. A complete labeling still meets every
        check, so the accepted labelings are the same.

    Returns
    -------
    close_ptr : ndarray of shape (n_depths + 1,)
    close_idx : ndarray of shape (n_closing,)
        ``close_idx[close_ptr[d]:close_ptr[d + 1]]`` close at depth ``d``;
        ``n_closing`` is ``n_features`` for a complete order.

    Examples
    --------
    >>> import numpy as np
    >>> from sklearn_mocap.solver import closing_schedule
    >>> tuples = np.array([[0, 1, -1, -1], [2, 0, 1, -1], [0, 1, 2, -1]])
    >>> ptr, idx = closing_schedule([1, 0, 2], tuples)
    >>> ptr.tolist(), idx.tolist()
    ([0, 0, 1, 3], [0, 1, 2])
    >>> closing_schedule([1, 0, 2], tuples, priority=[0, 1, 2])[1].tolist()
    [0, 2, 1]
    >>> closing_schedule([1, 0, 2], tuples, defer=[True, False, False])[0].tolist()
    [0, 0, 0, 3]
    >>> [a.tolist() for a in closing_schedule([1, 0], tuples)]
    [[0, 0, 1], [0]]
    """
    order = np.asarray(order, dtype=np.int64).reshape(-1)
    tuples = np.asarray(feature_markers, dtype=np.int64).reshape(-1, 4)
    n_markers = max(int(order.max(initial=-1)), int(tuples.max(initial=-1))) + 1
    depth_of = np.full(n_markers, -1, dtype=np.int64)
    depth_of[order] = np.arange(order.size)
    if tuples.shape[0]:
        slot_depth = np.where(tuples >= 0, depth_of[np.maximum(tuples, 0)], -2)
        # A used slot whose marker is not in the order (depth -1) keeps the feature open.
        closes_at = np.where((slot_depth == -1).any(axis=1), -1, slot_depth.max(axis=1))
    else:
        closes_at = np.empty(0, dtype=np.int64)
    closing = np.flatnonzero(closes_at >= 0)
    rank = np.zeros(tuples.shape[0]) if priority is None else -np.asarray(priority, dtype=np.float64).reshape(-1)
    if rank.shape[0] != tuples.shape[0]:
        raise ValueError(f"priority needs one value per feature ({tuples.shape[0]}); got {rank.shape[0]}.")
    late = np.zeros(tuples.shape[0], dtype=bool)
    if defer is not None:
        late = np.asarray(defer, dtype=bool).reshape(-1)
        if late.shape[0] != tuples.shape[0]:
            raise ValueError(f"defer needs one value per feature ({tuples.shape[0]}); got {late.shape[0]}.")
        closes_at = np.where(late & (closes_at >= 0), order.size - 1, closes_at)
    idx = closing[np.lexsort((closing, rank[closing], late[closing], closes_at[closing]))].astype(np.int64)
    ptr = np.zeros(order.size + 1, dtype=np.int64)
    np.cumsum(np.bincount(closes_at[closing], minlength=order.size), out=ptr[1:])
    return ptr, idx


def fit_marker_order(n_markers, feature_markers, feature_weights):
    """Greedy marker order that lets strong checks close early.

    Start with the marker that takes part in the most feature weight; then
    repeatedly add the marker that closes the most weight of features given
    the markers already placed (ties: the one taking part in more weight).
    Early pruning is what keeps the depth-first search small.

    Returns
    -------
    order : ndarray of shape (n_markers,), int64

    Examples
    --------
    >>> import numpy as np
    >>> from sklearn_mocap.solver import fit_marker_order
    >>> tuples = np.array([[1, 2, -1, -1], [2, 0, -1, -1]])
    >>> fit_marker_order(3, tuples, np.array([5.0, 1.0])).tolist()
    [2, 1, 0]
    """
    tuples = np.asarray(feature_markers, dtype=np.int64).reshape(-1, 4)
    weights = np.asarray(feature_weights, dtype=np.float64)
    involvement = np.zeros(n_markers)
    for t, w in zip(tuples, weights):
        involvement[np.unique(t[t >= 0])] += w
    placed = np.zeros(n_markers, dtype=bool)
    order = []
    closed = np.zeros(len(tuples), dtype=bool)
    members = [np.unique(t[t >= 0]) for t in tuples]
    while len(order) < n_markers:
        best, best_key = -1, None
        for m in np.flatnonzero(~placed):
            placed[m] = True
            gain = sum(
                weights[f] for f in range(len(tuples)) if not closed[f] and placed[members[f]].all()
            )
            placed[m] = False
            key = (gain, involvement[m], -m)
            if best_key is None or key > best_key:
                best, best_key = m, key
        placed[best] = True
        order.append(best)
        for f in range(len(tuples)):
            if not closed[f] and placed[members[f]].all():
                closed[f] = True
    return np.array(order, dtype=np.int64)


#: Training frames the search order and the order of checks are measured on.
_ORDER_FRAMES = 120

#: Partial labelings (over all sample frames) past which the order is no longer measured.
_MAX_ORDER_LABELINGS = 2_000_000

#: Weight of a surviving partial labeling in the order's cost, in checks: about
#: what it costs at the next depth, where a window usually leaves a few points.
_SURVIVOR_COST = 3.0

#: Checks that reject at most this share of the candidates at their depth wait for the last depth.
_DEFER_REJECTION = 0.05

#: An anchor must reject at least this share of a depth's candidates to pay for its sorted rows.
_MIN_ANCHOR_REJECTION = 0.5

#: Rough cost of one check of each kind in the search kernel (kind code ->
#: relative time): every kind reads its lengths from the per-frame distance
#: table, but an angle takes an arccos and a signed volume a determinant.
_CHECK_COST = np.array([1.0, 1.0, 1.5, 4.0, 3.0, 1.5, 5.0])


def _windowable(kind, markers, new):
    """Can this feature window the candidate points when marker ``new`` closes it? (see the search kernel)"""
    if kind == DISTANCE:
        return True
    return kind == SIMILARITY_RATIO and int((markers == new).sum()) == 1


def _frame_sample(points, offsets, n_frames):
    """Up to ``n_frames`` frames of a CSR batch, evenly spread over it (mining frames come sorted by person)."""
    total = len(offsets) - 1
    if total <= n_frames:
        return points, offsets
    pick = np.unique(np.linspace(0, total - 1, n_frames).astype(np.int64))
    sizes = offsets[pick + 1] - offsets[pick]
    rows = np.concatenate([np.arange(offsets[i], offsets[i + 1]) for i in pick])
    sub_offsets = np.zeros(pick.size + 1, dtype=np.int64)
    np.cumsum(sizes, out=sub_offsets[1:])
    return np.ascontiguousarray(points[rows]), sub_offsets


def fit_search_order(verifier, points, offsets, *, min_score=1.0, node_budget=20_000, n_starts=1):
    """Search order and order of checks measured on training clouds.

    The work of the depth-first search is the number of partial labelings
    that survive the first depths, times the points tried at the next one.
    Greedily, measured on the clouds, the marker order starts with the pair
    of markers that costs least and then adds the marker that costs least,
    where a depth costs, in checks, the candidate points it tries (all free
    points, or those inside the window of a distance or ratio, see
    ``anchors``), the checks closing there for every partial labeling that
    survives them, and three more per survivor for the next depth (ties:
    the weight order of :func:`fit_marker_order`). Within a depth, the checks are then sorted
    by the share of candidates each rejects on its own, per unit of cost (a
    distance reads a table, a signed volume computes a determinant), so the
    first check usually prunes; checks that almost never reject wait for the
    last depth. None of these choices changes which labelings are accepted,
    only how fast.

    Parameters
    ----------
    verifier : GeometricAdaBoostVerifier
        Fitted verifier of the solver's markers.
    points : ndarray of shape (n_points, 3)
    offsets : ndarray of shape (n_frames + 1,)
        CSR clouds to measure on (e.g. training frames, simulated as the
        solver will meet them).
    min_score : float, default=1.0
        The solver's ``min_score``.
    node_budget : int, default=20_000
        Per frame, for the measurement of the checks.
    n_starts : int, default=1
        Orders grown from the cheapest pairs of markers; the one expected to
        cost least is kept (a cheap first pair can lead to an expensive
        middle). One start is the default: more found the same orders on the
        gait data, at several times the cost (see :ref:`design_decisions`).

    Returns
    -------
    order : ndarray of shape (n_markers,)
    close_ptr, close_idx : ndarray
        The closing schedule of ``order`` (see :func:`closing_schedule`).
    anchors : ndarray of shape (n_markers,)
        Per depth, the distance or similarity ratio whose interval bounds
        the candidate points (see "Candidate windows" in
        :mod:`sklearn_mocap._kernels.search`), ``-1`` for none: the
        closing feature of those kinds rejecting most candidates, when it
        rejects at least half of them.

    Examples
    --------
    >>> from sklearn_mocap.datasets import make_synthetic_gait
    >>> from sklearn_mocap.frames import frames_to_csr
    >>> from sklearn_mocap.solver import PartialSolver, fit_search_order
    >>> data = make_synthetic_gait(n_people=3, n_frames_per_person=100, random_state=0)
    >>> solver = PartialSolver(subset=["LASI", "RASI", "SACR", "LTHI"], n_mining_rounds=0, random_state=0)
    >>> solver = solver.fit(data.marker_arrays)
    >>> order, ptr, idx, anchors = fit_search_order(solver.verifier_, *frames_to_csr(data.frames[:50]))
    >>> sorted(order.tolist()), int(ptr[-1]) == len(solver.verifier_.feature_kinds_)
    ([0, 1, 2, 3], True)
    """
    v = verifier
    kinds, tuples = v.feature_kinds_, v.feature_markers_
    lower, upper, weights, axis = v.feature_lower_, v.feature_upper_, v.feature_weights_, v.vertical_axis_
    n_markers = len(v.marker_names_)
    points = np.ascontiguousarray(points, dtype=np.float64)
    offsets = np.ascontiguousarray(offsets, dtype=np.int64)
    fallback = fit_marker_order(n_markers, tuples, weights)
    n_frames = len(offsets) - 1
    if n_markers < 3 or kinds.size == 0 or n_frames < 1 or len(points) == 0:
        order = fallback
    else:
        rank = np.empty(n_markers, dtype=np.int64)
        rank[fallback] = np.arange(n_markers)
        total = float(weights.sum())
        allowed = (1.0 - float(min_score)) * total + 1e-9 * total
        members = [set(t[t >= 0].tolist()) for t in tuples]

        def closing(placed, m):
            # The checks that close when m joins the markers placed; the ones
            # that could window the candidates first (see cost).
            closes = [f for f, mem in enumerate(members) if m in mem and mem <= placed | {m}]
            first = [f for f in closes if _windowable(kinds[f], tuples[f], m)]
            return np.array(first + [f for f in closes if f not in first], dtype=np.int64), len(first)

        def extend(labelings, placed, m, materialize=False, count_windows=False):
            features, n_first = closing(placed, m)
            return extend_partial_labelings(
                points, offsets, *labelings, m, features, kinds, tuples, lower, upper, weights, axis,
                allowed, materialize, n_first if count_windows else 0,
            )

        def cost(labelings, placed, m):
            # The work of the search at this depth, in checks: every candidate
            # point it tries (all free points, or those inside the window of
            # the best anchor) costs about one check, every survivor all the
            # checks closing here; plus what the survivors will cost next.
            counts, passes, tried = extend(labelings, placed, m, count_windows=True)[:3]
            if passes.size and passes.min() <= (1.0 - _MIN_ANCHOR_REJECTION) * tried:
                tried = int(passes.min())
            survivors = int(counts.sum())
            work = tried + survivors * len(closing(placed, m)[0])
            return work + _SURVIVOR_COST * survivors, work, survivors

        sizes = np.diff(offsets)
        single_frame = np.repeat(np.arange(n_frames, dtype=np.int64), sizes)
        single_point = np.arange(len(points), dtype=np.int64) - offsets[single_frame]

        def singles(a):
            partial = np.full((len(points), n_markers), -1, dtype=np.int64)
            partial[:, a] = single_point
            return single_frame, partial, np.zeros(len(points))

        def grow(a, b, spent, limit):
            # Greedy from the pair (a, b): the order and the nodes it is expected
            # to cost, or None once that passes ``limit`` (a better one is known).
            order = [a, b] if rank[a] < rank[b] else [b, a]
            labelings = extend(singles(order[0]), {order[0]}, order[1], materialize=True)[3:]
            while len(order) < n_markers:
                if spent >= limit:
                    return None, np.inf
                if len(labelings[0]) > _MAX_ORDER_LABELINGS:
                    # Checks too weak to measure on (and to keep in memory): the weight order for the rest.
                    return order + sorted((m for m in range(n_markers) if m not in order), key=lambda m: rank[m]), np.inf
                placed = set(order)
                (_, work, _), _, m = min((cost(labelings, placed, m), rank[m], m) for m in range(n_markers) if m not in placed)
                spent += work
                order.append(m)
                if len(order) < n_markers:
                    labelings = extend(labelings, placed, m, materialize=True)[3:]
            return order, spent

        pairs = []
        for a in range(n_markers):
            start_a = singles(a)
            for b in range(a + 1, n_markers):
                combined, work, survivors = cost(start_a, {a}, b)
                pairs.append((combined, survivors, rank[a] + rank[b], a, b, work))
        pairs.sort()
        best = None
        for _, survivors, _, a, b, work in pairs[: max(int(n_starts), 1)]:
            if survivors > _MAX_ORDER_LABELINGS:
                continue
            grown, spent = grow(a, b, float(work), np.inf if best is None else best[0])
            if grown is not None and (best is None or spent < best[0]):
                best = (spent, grown)
        order = best[1] if best is not None else list(fallback)
        order = np.asarray(order, dtype=np.int64)
    close_ptr, close_idx = closing_schedule(order, tuples)
    if kinds.size == 0 or len(offsets) < 2:
        return order, close_ptr, close_idx, np.full(order.size, -1, dtype=np.int64)
    evaluated, rejections = profile_checks(
        points, offsets, order, close_ptr, close_idx, kinds, tuples, lower, upper, weights, axis,
        float(min_score), int(node_budget),
    )
    rate = rejections / np.maximum(evaluated, 1)
    # Never reached on the sample: keep them after the measured ones, heaviest first.
    priority = np.where(evaluated > 0, rate / _CHECK_COST[kinds], -1.0 + weights / (1.0 + weights.max()))
    anchors = np.full(order.size, -1, dtype=np.int64)
    for depth in range(order.size):
        at_depth = close_idx[close_ptr[depth] : close_ptr[depth + 1]]
        windowed = [f for f in at_depth if rate[f] >= _MIN_ANCHOR_REJECTION and _windowable(kinds[f], tuples[f], order[depth])]
        if windowed:
            anchors[depth] = max(windowed, key=lambda f: (rate[f], kinds[f] == DISTANCE, -f))
            # Inside its window the anchor passes (nearly) always: check it last.
            priority[anchors[depth]] = -2.0
    defer = (evaluated > 0) & (rate <= _DEFER_REJECTION)
    defer[anchors[anchors >= 0]] = False  # a window needs its anchor at its depth
    close_ptr, close_idx = closing_schedule(order, tuples, priority, defer)
    return order, close_ptr, close_idx, anchors


# The climb of the occlusion-tolerant search's orders (climb_completion_order); the
# evidence for these values: docs/user_guide/design_decisions.rst.

#: Training clouds the orders are climbed on: with markers occluded, and whole
#: recorded clouds (fewer: each costs several times the nodes). More clouds or
#: passes did not give the held-out frames fewer nodes.
_CLIMB_SPARSE_FRAMES = 100
_CLIMB_DENSE_FRAMES = 50

#: Passes over every swap of two depths.
_CLIMB_PASSES = 2

#: Nodes a climbing cloud may cost: past it a cloud counts as that many.
_CLIMB_NODE_BUDGET = 20_000

#: Nodes one climb may spend in all: bounds it for large models (34 markers
#: have 561 swaps a pass) and weak verifiers, above what a full-model climb
#: on real gait clouds spends. A node of occluded clouds costs more (the
#: domains' work) and a weak verifier's climb needs many more of them, so
#: that climb stops sooner.
_CLIMB_MAX_NODES = 200_000_000
_CLIMB_MAX_SPARSE_NODES = 60_000_000


def climb_completion_order(verifier, points, offsets, order, check_order, *, max_occluded,
                           n_passes=_CLIMB_PASSES, node_budget=_CLIMB_NODE_BUDGET, min_gain=0.005,
                           max_nodes=_CLIMB_MAX_NODES):
    """The marker order of the occlusion-tolerant search, improved by swaps measured on training clouds.

    The domains of :func:`~sklearn_mocap._kernels.completion.complete_batch`
    cut a branch where the markers left cannot take enough points, so its
    cost depends on the order far more than the strict search's, and on the
    kind of cloud: where markers must be declared occluded, an order that
    meets the markers with the most telling two-marker checks first ends
    wrong occlusion choices early. Hill climbing: every swap of two depths
    is tried in turn and kept where the clouds' search nodes (each capped at
    ``node_budget``) fall by more than ``min_gain``; it stops after
    ``n_passes`` passes, a pass that changes nothing, or once the searches
    have spent ``max_nodes`` nodes in all. The search is exact,
    so an order changes how fast it is, not what it finds (except on clouds
    past its node budget, which it gives up); how much faster it is on real
    captures: :ref:`design_decisions`.

    Parameters
    ----------
    verifier : GeometricAdaBoostVerifier
        Fitted verifier of the solver's markers.
    points : ndarray of shape (n_points, 3)
    offsets : ndarray of shape (n_frames + 1,)
        CSR clouds to measure on.
    order : ndarray of shape (n_markers,)
        The order to start from (e.g. the strict search's, ``order_``).
    check_order : ndarray of shape (n_features,)
        The priority order of the checks (``close_idx_``).
    max_occluded : int
        Most markers a labeling may declare occluded.
    n_passes : int, default=2
    node_budget : int, default=20_000
    min_gain : float, default=0.005
        Relative fall of the nodes a swap must bring.
    max_nodes : int, default=200_000_000
        Nodes all the climb's searches may spend (the swaps after are not tried).

    Returns
    -------
    order : ndarray of shape (n_markers,)

    Examples
    --------
    >>> from sklearn_mocap.datasets import make_synthetic_gait
    >>> from sklearn_mocap.frames import frames_to_csr
    >>> from sklearn_mocap.simulation import simulate_frames
    >>> from sklearn_mocap.solver import PartialSolver, climb_completion_order
    >>> data = make_synthetic_gait(n_people=3, n_frames_per_person=100, random_state=0)
    >>> solver = PartialSolver(subset=["LASI", "RASI", "SACR", "LTHI", "RTHI"], n_mining_rounds=0,
    ...                        max_occluded=5, random_state=0).fit(data.marker_arrays)
    >>> frames, _ = simulate_frames(data.marker_arrays[:, solver.subset_][:50], n_occlusions=2, random_state=0)
    >>> order = climb_completion_order(solver.verifier_, *frames_to_csr(frames), solver.order_,
    ...                                solver.close_idx_, max_occluded=5)
    >>> sorted(order.tolist())
    [0, 1, 2, 3, 4]
    """
    v = verifier
    order = np.asarray(order, dtype=np.int64).copy()
    points = np.ascontiguousarray(points, dtype=np.float64)
    offsets = np.ascontiguousarray(offsets, dtype=np.int64)
    n_frames, n_markers = len(offsets) - 1, order.size
    if n_markers < 2 or n_frames < 1 or len(points) == 0 or v.feature_kinds_.size == 0:
        return order
    mask = np.ones(len(points), dtype=np.bool_)
    no_fixed = np.full((n_frames, n_markers), -1, dtype=np.int64)
    check_order = np.ascontiguousarray(check_order, dtype=np.int64)

    def nodes(candidate):
        return int(complete_batch(
            points, offsets, mask, no_fixed, candidate, check_order, v.feature_kinds_, v.feature_markers_,
            v.feature_lower_, v.feature_upper_, v.vertical_axis_, min(_MIN_COMPLETION_MARKERS, n_markers),
            int(max_occluded), int(node_budget), 1,
        )[4].sum())

    cost = spent = nodes(order)
    for _ in range(int(n_passes)):
        changed = False
        for i in range(n_markers - 1):
            for j in range(i + 1, n_markers):
                if spent >= max_nodes:
                    return order
                swapped = order.copy()
                swapped[i], swapped[j] = order[j], order[i]
                c = nodes(swapped)
                spent += c
                if c < cost * (1.0 - min_gain):
                    order, cost, changed = swapped, c, True
        if not changed:
            break
    return order

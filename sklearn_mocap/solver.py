"""Solvers: find the labelings of a marker subset that a fitted verifier accepts.

:class:`PartialSolver` is the solver S(C, M_s, φ_s) of the paper (Sec. 3.4 and
4.1): a fitted :class:`~sklearn_mocap.verifier.GeometricAdaBoostVerifier`
over a marker subset, the order in which the tree search assigns those
markers, and the per-marker hit rates measured on held-out frames. For one
frame it answers with a single labeling, or with none: no accepted labeling,
or several (an ambiguous frame gives no answer, as in the paper).
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass

import numpy as np
from sklearn.base import BaseEstimator, _fit_context, clone
from sklearn.utils import check_random_state
from sklearn.utils._param_validation import HasMethods, Interval
from sklearn.utils.validation import check_is_fitted

from ._kernels.boosting import feature_moments
from ._kernels.completion import (
    SEARCH_FIXED_REJECTED,
    complete_batch,
    complete_batch_with_outliers,
    occlusion_tie_break_batch,
    tie_break_batch,
)
from ._kernels.forward import complete_batch_forward
from ._kernels.geometry import DISTANCE, SIMILARITY_RATIO
from ._kernels.search import (
    SEARCH_BUDGET_EXCEEDED,
    SEARCH_DONE,
    extend_partial_labelings,
    profile_checks,
    search_batch,
)
from .frames import check_frames, check_labels, check_marker_arrays, frames_to_csr
from .markers import MarkerModel, get_marker_model
from .simulation import _marker_centroids, simulate_frames
from .utils import numba_threads
from .utils._persistence import ParametersAddedLaterMixin
from .verifier import GeometricAdaBoostVerifier, make_verifier_table, _widened_intervals

__all__ = [
    "CompletionResult",
    "PartialSolver",
    "SearchResult",
    "climb_completion_order",
    "closing_schedule",
    "fit_marker_order",
    "fit_search_order",
]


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


def _sub_csr(offsets, frames):
    """Rows of the points of ``frames`` (indices into CSR ``offsets``) and the offsets of those frames alone."""
    sizes = np.diff(offsets)[frames]
    take = np.repeat(offsets[frames] - np.r_[0, np.cumsum(sizes)[:-1]], sizes) + np.arange(sizes.sum())
    return take, np.r_[0, np.cumsum(sizes)].astype(np.int64)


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
        middle). Measured on gait-mcgill, 6 starts found the order of one
        start, at 4 times the cost.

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


#: Training clouds the occlusion-tolerant search's orders are climbed on
#: (:func:`climb_completion_order`): with markers occluded, and whole recorded
#: clouds. On gait-mcgill (fold 0), 100 of each kind and two passes gave the
#: held-out frames the node counts of 150 and three passes; whole clouds cost
#: several times the nodes, so 50 of them (fold 1: its held-out raw clouds
#: 16,322 -> 8,616 nodes a frame).
_CLIMB_SPARSE_FRAMES = 100
_CLIMB_DENSE_FRAMES = 50

#: Passes over every swap of two depths (on gait-mcgill fold 0, a third pass
#: and 150 clouds gave the held-out frames the same nodes).
_CLIMB_PASSES = 2

#: Nodes a climbing cloud may cost: past it a cloud counts as that many.
_CLIMB_NODE_BUDGET = 20_000

#: Nodes one climb may spend in all: bounds it for large models (34 markers
#: have 561 swaps a pass) and weak verifiers. Fold 0's 15-marker completion
#: solver on gait-mcgill spends 26 million on occluded clouds (11 s, one
#: thread; folds 1-3: 37-39 million) and 156 million on whole clouds (13 s),
#: two passes each. A node of occluded clouds costs more (the domains' work)
#: and a weak verifier's climb needs many more of them (the tests' synthetic
#: solvers spent 200 million, 27 s of a 33 s fit), so that climb stops sooner.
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
    past its node budget, which it gives up). Measured on gait-mcgill (fold
    0's completion solver, frames of the held-out people,
    ``benchmarks/results/completion.md``): 4-occlusion frames 1,994 -> 508
    nodes a frame (0.659 -> 0.328 ms) with the order climbed on training
    frames with 4 occlusions, raw clouds 8,290 -> 6,316 with the order
    climbed on training raw clouds; the answers equal.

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


def _sparse_frames(offsets, mask, fixed):
    """Per CSR frame, whether it has fewer free candidate points than markers to search (some must be occluded)."""
    n_frames = len(offsets) - 1
    point_frame = np.repeat(np.arange(n_frames), np.diff(offsets))
    n_free = np.bincount(point_frame[mask], minlength=n_frames)
    rows, cols = np.nonzero(fixed >= 0)
    taken = mask[offsets[rows] + fixed[rows, cols]]
    n_free = n_free - np.bincount(rows[taken], minlength=n_frames)
    return n_free < (fixed < 0).sum(axis=1)


def _by_frame_kind(kernel, sparse, dense_order, sparse_order, points, offsets, mask, fixed, *args):
    """``kernel(points, offsets, mask, fixed, order, *args)`` with ``sparse_order`` for the frames where ``sparse`` holds.

    The frames of each kind go to the kernel as their own CSR batch; the
    outputs (one row per frame each) come back in the frames' order.
    """
    if not sparse.any():
        return kernel(points, offsets, mask, fixed, dense_order, *args)
    if sparse.all():
        return kernel(points, offsets, mask, fixed, sparse_order, *args)
    outputs = None
    for frames, order in ((np.flatnonzero(~sparse), dense_order), (np.flatnonzero(sparse), sparse_order)):
        take, sub_offsets = _sub_csr(offsets, frames)
        part = kernel(
            np.ascontiguousarray(points[take]), sub_offsets, np.ascontiguousarray(mask[take]),
            np.ascontiguousarray(fixed[frames]), order, *args,
        )
        if outputs is None:
            outputs = tuple(np.empty((sparse.size,) + out.shape[1:], dtype=out.dtype) for out in part)
        for whole, out in zip(outputs, part):
            whole[frames] = out
    return outputs


@dataclass
class SearchResult:
    """What the tree search found, frame by frame.

    Attributes
    ----------
    n_solutions : ndarray of shape (n_frames,)
        Accepted labelings found (the search goes on counting past the cap).
    solutions : ndarray of shape (n_frames, max_solutions, n_markers)
        Point index (within its frame) of every solver marker, per stored
        solution; ``-1`` past ``n_solutions``.
    scores : ndarray of shape (n_frames, max_solutions)
        Score J of each stored solution.
    nodes : ndarray of shape (n_frames,)
        Search nodes: candidate points tried at some depth (the points a
        candidate window leaves out are not tried).
    budget_exceeded : ndarray of shape (n_frames,), bool
        Frames given up at the node budget; they get no answer.
    """

    n_solutions: np.ndarray
    solutions: np.ndarray
    scores: np.ndarray
    nodes: np.ndarray
    budget_exceeded: np.ndarray

    @property
    def answered(self) -> np.ndarray:
        """Frames with exactly one accepted labeling (within the budget)."""
        return (self.n_solutions == 1) & ~self.budget_exceeded


@dataclass
class CompletionResult:
    """What the occlusion-tolerant search found, frame by frame (see :meth:`PartialSolver.complete`).

    Attributes
    ----------
    labels : ndarray of shape (n_frames, n_subset)
        Point (within its frame) of every solver marker that all best
        labelings agree on, ``-1`` for markers declared occluded.
    best : ndarray of shape (n_frames,)
        Markers the best labelings assign (fixed ones included).
    n_best : ndarray of shape (n_frames,)
        How many labelings reach it; 0 when none assigns ``min_markers``.
    solutions : ndarray of shape (n_frames, max_solutions, n_subset)
        The first best labelings.
    nodes : ndarray of shape (n_frames,)
    budget_exceeded, fixed_rejected : ndarray of shape (n_frames,), bool
        Frames given up at the node budget, and frames whose fixed labels
        fail a check among themselves; both keep their fixed labels only.
    tie_broken : ndarray of shape (n_frames,), bool
        Frames whose ``labels`` are the best-fitting of their best
        labelings rather than what they all agree on (see
        ``tie_break_margin`` and ``occlusion_tie_break_margin`` of
        :class:`PartialSolver`).
    relaxed : ndarray of shape (n_frames,), bool
        Frames whose ``labels`` the relaxed search extended (see
        ``relaxed_margin`` of :class:`PartialSolver`); ``best``,
        ``n_best`` and ``solutions`` are the first search's.
    """

    labels: np.ndarray
    best: np.ndarray
    n_best: np.ndarray
    solutions: np.ndarray
    nodes: np.ndarray
    budget_exceeded: np.ndarray
    fixed_rejected: np.ndarray
    tie_broken: np.ndarray
    relaxed: np.ndarray


#: Wrong labelings kept per frame and mining round.
_MINED_PER_FRAME = 8

#: Search nodes per mining frame: a frame past it teaches nothing more.
_MINING_NODE_BUDGET = 20_000

#: Fewest markers a labeling of the occlusion-tolerant search must assign:
#: two markers are one distance, which anything near fits.
_MIN_COMPLETION_MARKERS = 3


#: Clutter points added to a mining cloud: those nearest to the frame's markers
#: (the ones a wrong labeling can use; far ones only cost search nodes). 16
#: measured worse than 8 on raw clouds (fold 3: recall 16 % against 34 %).
_MAX_CLUTTER = 8


def _mining_frames(marker_arrays, n_frames, n_occlusions, rng, n_ghosts=0, min_occlusions=0, clutter=None,
                   max_clutter=_MAX_CLUTTER):
    """CSR clouds of training frames and their true labels (``-1`` for ghosts).

    Every frame gets ``min_occlusions``..``n_occlusions`` markers removed and
    0..``n_ghosts`` stray points ("volume" ghosts) added, uniformly.
    ``clutter`` (one ``(k_i, 3)`` array per row of ``marker_arrays``, see
    :func:`_check_clutter`) adds each picked frame's own recorded non-model
    points, labelled ``-1``, shuffled in with the markers: the ``max_clutter``
    nearest to its markers, ``None`` for all of them.
    """
    usable = np.flatnonzero((~np.isnan(marker_arrays[:, :, 0])).sum(axis=1) >= 2)
    pick = usable if usable.size <= n_frames else np.sort(rng.choice(usable, n_frames, replace=False))
    k = rng.randint(min_occlusions, n_occlusions + 1, size=pick.size)
    # Drawn only when asked, so that callers without ghosts see the same frames as before.
    ghosts = rng.randint(0, n_ghosts + 1, size=pick.size) if n_ghosts else 0
    frames, labels = simulate_frames(
        marker_arrays[pick], n_occlusions=k, n_ghosts=ghosts, ghost_mode="volume", random_state=rng
    )
    if clutter is not None:
        frames, labels = _add_clutter(frames, labels, [clutter[i] for i in pick], rng, max_clutter)
    points, offsets = frames_to_csr(frames)
    truth = np.concatenate(labels) if labels else np.empty(0, dtype=np.int64)
    return points, offsets, truth


def _check_clutter(clutter, n_frames):
    """Validate ``clutter``: one ``(k_i, 3)`` array of non-model points per training frame, or None."""
    if clutter is None:
        return None
    if len(clutter) != n_frames:
        raise ValueError(f"clutter must hold one array of points per frame ({n_frames}); got {len(clutter)}.")
    out = []
    for c in clutter:
        c = np.asarray(c, dtype=np.float64).reshape(-1, 3)
        out.append(np.ascontiguousarray(c[np.isfinite(c).all(axis=1)]))
    return out


def _add_clutter(frames, labels, clutter, rng, max_clutter=_MAX_CLUTTER):
    """Each frame with its ``max_clutter`` clutter points nearest to its markers (label ``-1``; ``None``: all) appended, shuffled."""
    out_frames, out_labels = [], []
    for f, lab, c in zip(frames, labels, clutter):
        if len(c) and len(f):
            if max_clutter is not None and len(c) > max_clutter:
                near = np.sqrt(((c[:, None, :] - f[None, :, :]) ** 2).sum(axis=2)).min(axis=1)
                c = c[np.sort(np.argsort(near, kind="stable")[:max_clutter])]
            f = np.concatenate([f, c])
            lab = np.concatenate([lab, np.full(len(c), -1, dtype=lab.dtype)])
            order = rng.permutation(len(f))
            f, lab = f[order], lab[order]
        out_frames.append(f)
        out_labels.append(lab)
    return out_frames, out_labels


def _check_scale_factors(factors):
    """``scale_augmentation`` as a 1-D array of positive factors."""
    factors = np.asarray(factors, dtype=np.float64).reshape(-1)
    if not np.all(np.isfinite(factors) & (factors > 0)):
        raise ValueError(f"scale_augmentation must hold positive finite factors; got {factors.tolist()}.")
    return factors


def _scaled_copies(marker_arrays, groups, clutter, factors):
    """The training frames followed by a copy of them scaled by each factor about the frame's centroid.

    The copies keep their person (``groups``) and carry their own clutter
    scaled about the same point, so a copy is the same capture of a
    smaller or larger person. Only the features in millimetres
    (distances, height differences) change.
    """
    # A frame without markers is scaled about the origin (it teaches nothing either way).
    centre = _marker_centroids(marker_arrays)
    arrays = [marker_arrays]
    scaled_clutter = None if clutter is None else list(clutter)
    for factor in factors:
        arrays.append(centre[:, None, :] + factor * (marker_arrays - centre[:, None, :]))
        if clutter is not None:
            scaled_clutter += [middle + factor * (points - middle) for points, middle in zip(clutter, centre)]
    groups = None if groups is None else np.tile(groups, len(arrays))
    return np.concatenate(arrays), groups, scaled_clutter


def _check_placement_shifts(shifts):
    """``placement_augmentation`` as a 1-D array of finite shifts (millimetres)."""
    shifts = np.asarray(shifts, dtype=np.float64).reshape(-1)
    if not np.all(np.isfinite(shifts)):
        raise ValueError(f"placement_augmentation must hold finite shifts in millimetres; got {shifts.tolist()}.")
    return shifts


def _placed_copies(marker_arrays, groups, clutter, shifts, segments):
    """Copies of the training frames with every segment marker moved along its segment by each shift.

    ``segments`` rows are ``[marker, lower, upper]``
    (:attr:`~sklearn_mocap.markers.MarkerModel.placement_segments`); a
    positive shift moves the marker that many millimetres towards the upper
    end. A copy is the same capture with the thigh or tibia marker put
    higher or lower on the leg, as another clinician would (the placement
    is not anatomical); it keeps its person and its clutter. A marker
    whose segment end is absent in a frame stays where it was.
    """
    marker, lower, upper = segments.T
    with np.errstate(invalid="ignore", divide="ignore"):
        along = marker_arrays[:, upper] - marker_arrays[:, lower]
        along /= np.linalg.norm(along, axis=2, keepdims=True)
    arrays = []
    for shift in shifts:
        copy = marker_arrays.copy()
        moved = marker_arrays[:, marker] + shift * along
        copy[:, marker] = np.where(np.isfinite(moved), moved, marker_arrays[:, marker])
        arrays.append(copy)
    groups = None if groups is None else np.tile(groups, len(arrays))
    clutter = None if clutter is None else list(clutter) * len(arrays)
    return np.concatenate(arrays), groups, clutter


def _joined(first, second):
    """Two training sets ``(marker_arrays, groups, clutter)`` as one."""
    arrays = np.concatenate([first[0], second[0]])
    groups = None if first[1] is None else np.concatenate([first[1], second[1]])
    clutter = None if first[2] is None else list(first[2]) + list(second[2])
    return arrays, groups, clutter


def _default_verifier():
    """The verifier used when ``verifier=None`` (see the class docstring for the measurement)."""
    return GeometricAdaBoostVerifier(
        feature_kinds="all", tolerance=1.5, target_false_acceptance=1e-4, max_features=600
    )


def _check_subset(subset, model: MarkerModel) -> np.ndarray:
    """Sorted full-model indices of a subset given by marker names or indices."""
    if subset is None:
        return np.arange(model.n_markers, dtype=np.int64)
    items = list(subset)
    if len(items) < 2:
        # No geometric feature has fewer than two markers: nothing to verify.
        raise ValueError(f"subset must name at least two markers; got {items}.")
    if all(isinstance(s, str) for s in items):
        idx = model.indices(items)
    elif all(isinstance(s, numbers.Integral) and not isinstance(s, bool) for s in items):
        idx = np.asarray(items, dtype=np.int64)
        if idx.min() < 0 or idx.max() >= model.n_markers:
            raise ValueError(f"subset indices must lie in 0..{model.n_markers - 1}; got {items}.")
    else:
        raise ValueError(f"subset must hold marker names or indices, not a mix or other types; got {items}.")
    if np.unique(idx).size != idx.size:
        raise ValueError(f"subset repeats a marker: {items}.")
    return np.sort(idx)


#: Parameters of PartialSolver newer than its first saved models, with the behaviour those had.
_PARAMETERS_ADDED_LATER = {
    "forward_fallback": False, "forward_node_budget": None, "tie_break_margin": None, "scale_augmentation": None,
    "relaxed_margin": None, "relaxed_outlier_margin": None, "occlusion_tie_break_margin": None,
    "placement_augmentation": None,
}


class PartialSolver(ParametersAddedLaterMixin, BaseEstimator):
    """Tree-search solver over a subset of the model's markers, with its own verifier.

    Parameters
    ----------
    verifier : GeometricAdaBoostVerifier or None, default=None
        Template verifier, cloned and fitted on the subset's markers.
        ``None`` uses ``GeometricAdaBoostVerifier(feature_kinds='all',
        tolerance=1.5, target_false_acceptance=1e-4, max_features=600)``:
        measured on gait-mcgill (person-grouped 4-fold, full 15-marker
        solver, ``benchmarks/bench_solver.py``) it labels 99.6 to 100 % of
        the complete frames of unseen people exactly right and none wrongly.
        The verifier's own default (scale-free kinds, tolerance 1, at most
        100 features) is built for small partial solvers: on the full model
        it stops at its feature cap and leaves a few percent of the frames
        ambiguous; tolerance 1 rejects the frames of some people (HC040A,
        HC055A), and raw distances carry over between the children and young
        adults of that data at this tolerance. Wider intervals cost robustness
        to stray points (see the benchmark).
    markers : str, sequence of str or MarkerModel, default='helen-hayes'
        The full marker model (labels returned use its indices).
    subset : sequence of str or int, or None, default=None
        The solver's markers (names or indices); ``None`` is the full model.
    vertical_axis : {'x', 'y', 'z'}, int or None, default=None
        Overrides the model's vertical axis.
    min_score : float in (0, 1], default=1.0
        Lowest score J an accepted labeling may have. ``1`` is the paper's
        hard rule (any rejecting weak classifier prunes); lower values
        tolerate a few rejections, which helps on people unlike the training
        ones and costs more nodes and more ambiguous frames.
    max_solutions : int, default=2
        Solutions kept per frame; 2 is enough to tell one from several.
        ``tie_break_margin`` needs all of a frame's best labelings: it
        decides only frames with at most ``max_solutions`` of them.
    node_budget : int, default=200_000
        Assignments tried per frame before giving the frame up. The
        labeler's default completion solver sets 50,000: on gait-mcgill raw
        clouds (fold 0) the frames it gives up are nearly all ones 200,000
        nodes do not finish either, and its forward fallback finishes most
        of the others (see ``_COMPLETION_NODE_BUDGET`` in
        :mod:`sklearn_mocap.labeler`).
    forward_fallback : bool, default=False
        Search the frames that :meth:`complete` gives up at ``node_budget``
        again, with forward checking (:mod:`~sklearn_mocap._kernels.forward`:
        the answer an unlimited search would give, in far fewer but dearer
        nodes; budget ``forward_node_budget``). A frame that exhausts the budget is one whose
        verifier accepts very many labelings (a cloud full of other markers,
        a verifier of few people). Off for a solver of its own; the
        labeler's default completion solver turns it on. Measured there
        (gait-mcgill raw clouds of people not trained on, fitted on 9
        people, 4 folds, ``benchmarks/results/peers.md``): recall 83.46 ->
        87.92 %, wrong labels 0.41 -> 0.79 %, every added wrong label in the
        frames of the probable mislabel HC040A14, whose file leaves model
        markers unlabeled for long stretches (without its frames: 87.27 ->
        90.30 %, 0.18 -> 0.17 %); raw clouds label about twice as slowly
        (one core, fold 0's people: 72 -> 34 frames/s, ``speed.md``).
        With small training sets it was what labeled the raw clouds at all
        (the labeler trained on one walk: 5 people, recall 66 -> 89 %, no
        wrong label; 3 people, 1 -> 34 %, with 16 % of the labels wrong);
        those searches now finish within the first budget
        (``benchmarks/results/completion.md``). Since the search runs in the
        orders climbed per kind of frame (``sparse_order_``,
        ``dense_order_``), only fold 0's raw clouds get here: 225 of 1,799,
        223 of them HC040A14's; it finishes 73 (scratch probe, one thread:
        21 s for the 225). Hard-negative mining never uses it.
    forward_node_budget : int or None, default=None
        Assignments the forward-checking search tries per frame
        (``forward_fallback``) before giving the frame up; ``None``:
        ``node_budget``. Where it finishes it needs far fewer nodes than the
        fixed-order search; a frame it gives up keeps its fixed labels only.
        The labeler's default completion solver sets 20,000 (measured when
        its ``node_budget`` was 200,000; now 50,000): on gait-mcgill raw clouds it then finishes
        246 of the 312 frames it gets instead of 306: recall 87.96 ->
        87.73 %, wrong labels 0.786 -> 0.503 % (the change all in fold 0,
        whose people include the probable mislabel HC040A14), a third
        faster (fold 0's people: 34 -> 65 frames/s on one core).
    tie_break_margin : float or None, default=None
        How :meth:`complete` answers a frame whose best labelings all label
        the same markers but disagree on which point is which (in a real
        capture: a marker of another set a few centimetres from a model
        marker). ``None``: the labeling matrix's rule, only the markers they
        all give the same point are labeled. A number: each is scored by
        the sum over the verifier's checks of ``((value - centre) /
        half-width)**2`` of its intervals
        (:func:`~sklearn_mocap._kernels.completion.tie_break_batch`), and
        the lowest score, if lower than every other by more than the
        margin, gives the frame's labels. Best labelings that label
        different markers (one declares a marker occluded that another
        labels) are never decided this way (see
        ``occlusion_tie_break_margin``).
    occlusion_tie_break_margin : float or None, default=None
        How :meth:`complete` answers a frame whose best labelings label
        different markers: one declares occluded a marker that another
        labels (with 4 of 15 markers occluded, a heel point that fits the
        toe as well). ``None``: what they all agree on. A number: where
        every one of them places every point it may use (the tie is then
        only which marker each point is), each is scored by the mean over
        its checks of ``((value - mean) / std)**2`` with the check's mean
        and standard deviation over the training frames (``check_mean_``,
        ``check_std_``;
        :func:`~sklearn_mocap._kernels.completion.occlusion_tie_break_batch`),
        and the lowest gives the frame's labels if the next is above
        ``(1 + occlusion_tie_break_margin)`` times it. A frame whose best
        labelings leave points over is never decided this way: a marker of
        another set may stand in for a model marker there, which the
        training frames cannot weigh. Applies to the relaxed search too.
        The labeler's default completion solver sets ``0.2``; measured on
        the peers' frames of ``benchmarks/results/peers.md`` (people not
        trained on, 4 folds), 4 occlusions recall 93.06 -> 95.05 %, wrong
        labels 14 -> 17 (``0.1``: 96.01 %, 23); raw clouds unchanged
        (deciding their ties too: fold 0 gained 33 wrong labels, no right
        one).
    relaxed_margin : float > 0 or None, default=None
        A second chance for the markers :meth:`complete` leaves unlabeled.
        A new person's true labeling often fails one check by a hair (on
        gait-mcgill, fitted on 9 people: a third of the complete frames of
        the other 3, most of them by one check, by under a tenth of its
        interval's width), and the search then drops a marker of that check
        or several. With a number, every frame left with markers and
        points unassigned is searched again from its labels (kept fixed),
        every interval widened on both sides by ``relaxed_margin`` times its
        width, and the markers this second search places are added (same
        rules: the largest labelings, what they agree on, the tie break). It
        never changes or removes a label, and it searches only what the
        first search left open, so it costs little. ``None``: one search.
        The labeler's default completion solver sets ``0.03``; measured
        there (the peers' frames of ``benchmarks/results/peers.md``: people
        not trained on, 4 folds), 4 occlusions recall 89.77 -> 91.92 %,
        wrong labels 0.110 -> 0.115 %; raw clouds 87.73 -> 91.33 %, 0.503 ->
        0.586 % (most added wrong labels in the probable mislabel
        HC040A14's frames; without them 90.34 -> 94.05 %, 0.13 -> 0.16 %).
        ``0.05``: 92.49 % / 0.123 % and 92.47 % / 0.782 %.
    relaxed_outlier_margin : float > 0 or None, default=None
        In the relaxed search, one check of a labeling may lie outside its
        interval by up to ``relaxed_outlier_margin`` times the interval's
        width (the others within ``relaxed_margin``): a new person whose
        true labeling misses a single check by more than ``relaxed_margin``
        (:func:`~sklearn_mocap._kernels.completion.complete_batch_with_outliers`).
        Only used with ``relaxed_margin``; no effect unless larger than it.
        ``None``: no check may fail. The labeler's default completion solver
        sets ``0.10``; measured as above, 4 occlusions recall 91.92 ->
        93.06 %, wrong labels 0.115 -> 0.114 %; raw clouds 91.33 -> 94.37 %,
        0.586 -> 0.856 % (the added wrong labels in HC040A14's frames;
        without them 94.05 -> 96.78 %, 0.165 -> 0.118 %: 68 -> 50 wrong
        labels).
    scale_augmentation : array-like of float or None, default=None
        People of other sizes to learn from: :meth:`fit` also trains on
        every training frame (and its clutter) scaled about its centroid by
        each factor, e.g. ``(0.9, 1.1)``. Only the features in millimetres
        change (distances, height differences), and they
        widen the way a taller or smaller person widens them, where the
        verifier's ``tolerance`` widens every interval alike. Fit time grows
        with the number of copies. ``None`` trains on the frames as given.
    placement_augmentation : array-like of float or None, default=None
        Placements of the thigh and tibia markers to learn from: :meth:`fit`
        also trains on a copy of every training frame per shift (in
        millimetres, e.g. ``(-40, 40)``) with each marker of the model's
        :attr:`~sklearn_mocap.markers.MarkerModel.placement_segments` moved
        that far along its segment (positive: up the leg). Where a clinician
        puts these markers along the thigh or shank varies from person to
        person (on gait-mcgill the tibia marker sits 98 to 215 mm above the
        ankle marker), so a new person's are often where no training person's
        were. The copies are of the frames as given (not of the scaled ones).
        No effect on a model without such markers. The labeler's default
        completion solver sets ``(-40, 40)``; measured on the paper's
        protocol (``benchmarks/bench_paper.py``, 4 occlusions), see
        :class:`~sklearn_mocap.labeler.MarkerLabeler`.
    n_negatives : int, default=4
        Permuted labelings per training frame for the verifier (see
        :func:`~sklearn_mocap.verifier.make_verifier_table`).
    n_mining_rounds : int, default=3
        Rounds of hard-negative mining: search training frames with the
        verifier just fitted, add every wrong labeling it accepts to the
        negatives and select again. Random permutations are easy to reject;
        the wrong labelings a search meets in a real cloud are not, and
        without this round the search finds many labelings per frame.
        ``0`` keeps the verifier fitted on permutations alone.
    n_mining_frames : int, default=1500
        Training frames searched per mining round.
    n_occlusions : int, default=0
        Mining frames get 0 to ``n_occlusions`` markers removed, so that the
        verifier also learns what a search accepts when one of its markers
        is missing.
    n_mining_ghosts : int, default=3
        Mining frames get 0 to ``n_mining_ghosts`` stray points (uniform in
        the frame's enlarged bounding box, see
        :func:`~sklearn_mocap.simulation.add_ghosts`), so that the verifier
        learns to reject a stray point in place of a marker. Permuted
        labelings never contain a point that is no marker. Measured on
        gait-mcgill with 3 stray points per held-out frame (tolerance 1):
        17 to 37 % of the frames ambiguous without, 11 to 18 % with. Used by
        :meth:`fit`; an ensemble search brings its own mining frames.
    max_occluded : int, default=0
        Markers :meth:`predict` may declare occluded. ``0`` is the paper's
        solver: every marker of the subset gets a point or the frame gets no
        answer. Above 0, :meth:`predict` runs the occlusion-tolerant search
        (:meth:`complete`): the labelings with the most markers that the
        verifier accepts, and what they all agree on; mining then also runs
        that search on training frames with 1 to ``max(n_occlusions, 1)``
        markers removed, so that the verifier learns to reject a wrong point
        in place of an occluded marker.
    random_state : int, RandomState instance or None, default=None
    n_jobs : int or None, default=None
        Threads for the search over frames; results do not depend on it.

    Attributes
    ----------
    model_ : MarkerModel
    subset_ : ndarray of shape (n_subset,)
        Indices of the solver's markers in the full model.
    verifier_ : GeometricAdaBoostVerifier
        Fitted on the subset.
    order_ : ndarray of shape (n_subset,)
        Solver-local marker assigned at each depth.
    close_ptr_, close_idx_ : ndarray
        Which features close at each depth, in the order they are checked
        (see :func:`fit_search_order`).
    anchors_ : ndarray of shape (n_subset,)
        Per depth, the feature whose interval windows the candidate points,
        or ``-1``.
    sparse_order_, dense_order_ : ndarray of shape (n_subset,) or None
        The orders of the occlusion-tolerant search (:meth:`complete`):
        ``sparse_order_`` for frames with fewer free points than markers to
        search (some must be declared occluded), ``dense_order_`` for the
        others (complete frames, raw captures); each climbed from ``order_``
        on training clouds of its kind (:func:`climb_completion_order`).
        They change its speed, not its labels. ``None`` with
        ``max_occluded=0`` or for a solver an ensemble search fitted.
    n_mined_negatives_ : int
        Wrong labelings added to the verifier's negatives by mining.
    check_mean_, check_std_ : ndarray of shape (n_checks,) or None
        Mean and standard deviation of each of the verifier's checks
        (``verifier_.feature_kinds_``...) over the training frames, scaled
        copies included: what ``occlusion_tie_break_margin`` weighs
        labelings by. ``None`` for a solver an ensemble search fitted from
        its shared work.
    hit_rates_ : ndarray of shape (n_subset,) or None
        Set by :meth:`measure_hit_rates`, with ``answer_rate_`` and
        ``n_answers_``.

    Examples
    --------
    >>> from sklearn_mocap.datasets import make_synthetic_gait
    >>> from sklearn_mocap.solver import PartialSolver
    >>> data = make_synthetic_gait(n_people=3, n_frames_per_person=200, random_state=0)
    >>> pelvis_thighs = ["LASI", "RASI", "SACR", "LTHI", "RTHI", "LKNE", "RKNE"]
    >>> solver = PartialSolver(subset=pelvis_thighs, random_state=0).fit(data.marker_arrays)
    >>> labels = solver.predict(data.frames[:5])  # whole clouds: the shank and foot points too
    >>> [int((lab >= 0).sum()) for lab in labels]
    [7, 7, 7, 7, 7]
    """

    _parameters_added_later = _PARAMETERS_ADDED_LATER

    _parameter_constraints: dict = {
        "verifier": [None, HasMethods(["fit", "predict"])],
        "markers": [str, list, tuple, MarkerModel],
        "subset": [None, list, tuple, np.ndarray],
        "vertical_axis": [None, str, Interval(numbers.Integral, 0, 2, closed="both")],
        "min_score": [Interval(numbers.Real, 0, 1, closed="right")],
        "max_solutions": [Interval(numbers.Integral, 2, None, closed="left")],
        "node_budget": [Interval(numbers.Integral, 1, None, closed="left")],
        "forward_fallback": ["boolean"],
        "forward_node_budget": [None, Interval(numbers.Integral, 1, None, closed="left")],
        "tie_break_margin": [None, Interval(numbers.Real, 0, None, closed="left")],
        "occlusion_tie_break_margin": [None, Interval(numbers.Real, 0, None, closed="left")],
        "relaxed_margin": [None, Interval(numbers.Real, 0, None, closed="neither")],
        "relaxed_outlier_margin": [None, Interval(numbers.Real, 0, None, closed="neither")],
        "scale_augmentation": [None, "array-like"],
        "placement_augmentation": [None, "array-like"],
        "n_negatives": [Interval(numbers.Integral, 1, None, closed="left")],
        "n_mining_rounds": [Interval(numbers.Integral, 0, None, closed="left")],
        "n_mining_frames": [Interval(numbers.Integral, 1, None, closed="left")],
        "n_occlusions": [Interval(numbers.Integral, 0, None, closed="left")],
        "n_mining_ghosts": [Interval(numbers.Integral, 0, None, closed="left")],
        "max_occluded": [Interval(numbers.Integral, 0, None, closed="left")],
        "random_state": ["random_state"],
        "n_jobs": [None, numbers.Integral],
    }

    def __init__(
        self,
        verifier=None,
        markers="helen-hayes",
        subset=None,
        vertical_axis=None,
        min_score=1.0,
        max_solutions=2,
        node_budget=200_000,
        forward_fallback=False,
        forward_node_budget=None,
        tie_break_margin=None,
        occlusion_tie_break_margin=None,
        relaxed_margin=None,
        relaxed_outlier_margin=None,
        scale_augmentation=None,
        placement_augmentation=None,
        n_negatives=4,
        n_mining_rounds=3,
        n_mining_frames=1500,
        n_occlusions=0,
        n_mining_ghosts=3,
        max_occluded=0,
        random_state=None,
        n_jobs=None,
    ):
        self.verifier = verifier
        self.markers = markers
        self.subset = subset
        self.vertical_axis = vertical_axis
        self.min_score = min_score
        self.max_solutions = max_solutions
        self.node_budget = node_budget
        self.forward_fallback = forward_fallback
        self.forward_node_budget = forward_node_budget
        self.tie_break_margin = tie_break_margin
        self.occlusion_tie_break_margin = occlusion_tie_break_margin
        self.relaxed_margin = relaxed_margin
        self.relaxed_outlier_margin = relaxed_outlier_margin
        self.scale_augmentation = scale_augmentation
        self.placement_augmentation = placement_augmentation
        self.n_negatives = n_negatives
        self.n_mining_rounds = n_mining_rounds
        self.n_mining_frames = n_mining_frames
        self.n_occlusions = n_occlusions
        self.n_mining_ghosts = n_mining_ghosts
        self.max_occluded = max_occluded
        self.random_state = random_state
        self.n_jobs = n_jobs

    @_fit_context(prefer_skip_nested_validation=False)
    def fit(self, X, y=None, groups=None, clutter=None):
        """Fit the subset's verifier on marker arrays and order the search.

        Parameters
        ----------
        X : ndarray of shape (n_frames, n_markers, 3)
            Labeled marker arrays of the full model (NaN for absent markers).
        y : None
            Ignored.
        groups : array-like of shape (n_frames,), default=None
            The person of every frame. With three or more people, the
            verifier keeps only features whose intervals carry over from
            some people to another (see ``min_group_acceptance`` of
            :class:`~sklearn_mocap.verifier.GeometricAdaBoostVerifier`).
        clutter : sequence of array-like of shape (k_i, 3), default=None
            Per frame, the recorded points of that frame that are no marker
            of the model (the lab's other markers, fragments), in the frames'
            coordinates. Hard-negative mining then searches each training
            cloud with its own clutter added (the 8 points nearest to its
            markers, besides the simulated ghosts), so that the verifier
            learns to reject the real wrong labelings that other marker sets
            offer. ``None``: markers and simulated ghosts only.

        Returns
        -------
        self : PartialSolver
        """
        return self._fit(X, groups, clutter)

    def _fit(self, X, groups, clutter, climb_orders=True):
        """:meth:`fit`; ``climb_orders=False`` leaves the search in ``order_`` (same labels, slower search).

        For a solver that searches a few frames once (the labeler's twin that
        measures the completion pass): the climb costs more than it saves.
        """
        self.model_ = get_marker_model(self.markers, self.vertical_axis)
        marker_arrays = check_marker_arrays(X, self.model_.n_markers)
        self.subset_ = _check_subset(self.subset, self.model_)
        # Mining searches in order_ until the orders of the search are climbed, last (a refit too).
        self.sparse_order_ = self.dense_order_ = None
        sub_model = MarkerModel(
            tuple(self.model_.names[j] for j in self.subset_), self.model_.vertical_axis, name=self.model_.name
        )
        if groups is not None:
            groups = np.asarray(groups)
            if groups.shape != (marker_arrays.shape[0],):
                raise ValueError(
                    f"groups must hold one entry per frame ({marker_arrays.shape[0]}); got shape {groups.shape}."
                )
        clutter = _check_clutter(clutter, marker_arrays.shape[0])
        given = (marker_arrays, groups, clutter)
        if self.scale_augmentation is not None:
            marker_arrays, groups, clutter = _scaled_copies(*given, _check_scale_factors(self.scale_augmentation))
        if self.placement_augmentation is not None:
            shifts, segments = _check_placement_shifts(self.placement_augmentation), self.model_.placement_segments
            if shifts.size and segments.size:
                placed = _placed_copies(*given, shifts, segments)
                marker_arrays, groups, clutter = _joined((marker_arrays, groups, clutter), placed)
        rng = check_random_state(self.random_state)
        seed_table, seed_verifier = rng.randint(np.iinfo(np.int32).max, size=2)
        # make_verifier_table's severities (2, 2, 3, 'random'), capped for two-marker subsets.
        severities = tuple(k if k == "random" else min(k, self.subset_.size) for k in (2, 2, 3, "random"))
        table, target, severity, details = make_verifier_table(
            marker_arrays[:, self.subset_],
            n_negatives=self.n_negatives,
            severities=severities,
            mirror=sub_model.mirror,
            random_state=seed_table,
            return_details=True,
        )
        template = _default_verifier() if self.verifier is None else self.verifier
        self.verifier_ = clone(template).set_params(markers=sub_model, random_state=seed_verifier)
        row_groups = None if groups is None else groups[details.frame]
        problem = self.verifier_._prepare(table, target, sample_weight=severity, groups=row_groups)
        self.verifier_._solve(problem)
        mining = _mining_frames(
            marker_arrays, self.n_mining_frames, self.n_occlusions, rng, self.n_mining_ghosts, clutter=clutter
        )
        problem = self._mine(problem, mining)
        if self.max_occluded > 0:
            occluded = _mining_frames(
                marker_arrays, self.n_mining_frames, max(self.n_occlusions, 1), rng, self.n_mining_ghosts,
                min_occlusions=1, clutter=clutter,
            )
            self._mine_occluded(problem, occluded)
        v = self.verifier_
        with numba_threads(self.n_jobs):
            self.check_mean_, self.check_std_ = feature_moments(
                np.ascontiguousarray(marker_arrays[:, self.subset_], dtype=np.float64), v.feature_kinds_,
                v.feature_markers_, v.vertical_axis_,
            )
        if self.max_occluded > 0 and climb_orders:
            # Last, so that the draws of everything above stay what they were without it.
            self._climb_completion_orders(given[0], given[2], rng)
        self.hit_rates_ = None
        return self

    def _climb_completion_orders(self, marker_arrays, clutter, rng):
        """``sparse_order_`` and ``dense_order_``, climbed on training clouds of each kind (see :func:`climb_completion_order`).

        Sparse clouds: the subset's markers of training frames with
        ``n_occlusions`` (at least one) of them removed. Dense clouds: whole
        training frames (every model marker recorded, real gaps only) with all
        of their ``clutter``, as a raw capture holds them.
        """
        n_occluded = min(max(int(self.n_occlusions), 1), self.subset_.size - 1)
        sparse = _mining_frames(
            marker_arrays[:, self.subset_], _CLIMB_SPARSE_FRAMES, n_occluded, rng, min_occlusions=n_occluded
        )
        dense = _mining_frames(marker_arrays, _CLIMB_DENSE_FRAMES, 0, rng, clutter=clutter, max_clutter=None)
        with numba_threads(self.n_jobs):
            self.sparse_order_, self.dense_order_ = (
                climb_completion_order(
                    self.verifier_, points, offsets, self.order_, self.close_idx_, max_occluded=self.max_occluded,
                    max_nodes=max_nodes,
                )
                for (points, offsets, _), max_nodes in ((sparse, _CLIMB_MAX_SPARSE_NODES), (dense, _CLIMB_MAX_NODES))
            )

    def _mine(self, problem, mining):
        """Hard-negative mining: add the wrong labelings the search accepts, select again."""
        points, offsets, truth = mining
        mask = np.ones(len(points), dtype=np.bool_)
        sample = _frame_sample(points, offsets, _ORDER_FRAMES)
        self.n_mined_negatives_ = 0
        for _ in range(self.n_mining_rounds):
            self._set_schedule(sample)
            result = self._search_csr(points, offsets, mask, max_solutions=_MINED_PER_FRAME)
            stored = np.arange(_MINED_PER_FRAME)[None, :] < np.minimum(result.n_solutions, _MINED_PER_FRAME)[:, None]
            chosen = result.solutions + offsets[:-1, None, None]
            wrong = (truth[np.where(stored[..., None], chosen, 0)] != self.subset_) & stored[..., None]
            bad = wrong.any(axis=2)
            if not bad.any():
                break
            rows = points[chosen[bad]]
            problem = problem.with_negatives(rows, wrong[bad].sum(axis=1), self.verifier_.vertical_axis_)
            self.verifier_._solve(problem)
            self.n_mined_negatives_ += int(bad.sum())
        self._set_schedule(sample)
        return problem

    def _mine_occluded(self, problem, mining):
        """Mining with the occlusion-tolerant search: the best labelings it accepts that are wrong.

        A wrong point in place of an occluded marker is what that search
        meets and the strict one never does; such a labeling becomes a
        partial negative (NaN for the markers it declares occluded).
        """
        points, offsets, truth = mining
        mask = np.ones(len(points), dtype=np.bool_)
        sample = _frame_sample(points, offsets, _ORDER_FRAMES)
        no_fixed = np.full((len(offsets) - 1, self.subset_.size), -1, dtype=np.int64)
        for _ in range(self.n_mining_rounds):
            # A mining frame past its budget is left out: it has taught enough.
            result = self._complete_csr(
                points, offsets, mask, no_fixed, max_solutions=_MINED_PER_FRAME,
                node_budget=min(int(self.node_budget), _MINING_NODE_BUDGET), forward_fallback=False,
                tie_break=False, relax=False,
            )
            stored = np.arange(_MINED_PER_FRAME)[None, :] < np.minimum(result.n_best, _MINED_PER_FRAME)[:, None]
            assigned = (result.solutions >= 0) & stored[..., None]
            chosen = np.where(assigned, result.solutions + offsets[:-1, None, None], 0)
            wrong = assigned & (truth[chosen] != self.subset_)
            bad = wrong.any(axis=2)
            if not bad.any():
                break
            rows = np.where(assigned[bad][..., None], points[chosen[bad]], np.nan)
            problem = problem.with_negatives(rows, wrong[bad].sum(axis=1), self.verifier_.vertical_axis_)
            self.verifier_._solve(problem)
            self.n_mined_negatives_ += int(bad.sum())
            self._set_schedule(sample)
        return problem

    def _set_schedule(self, sample):
        """Order the search for the current verifier, measured on ``sample`` (CSR training clouds)."""
        self.order_, self.close_ptr_, self.close_idx_, self.anchors_ = fit_search_order(
            self.verifier_, *sample, min_score=self.min_score, node_budget=min(int(self.node_budget), 20_000)
        )

    def _fit_from_evidence(self, evidence, template, seed, mining):
        """Fit from the work shared by an ensemble search (no feature recomputation).

        ``mining`` is the CSR ``(points, offsets, truth)`` of the training
        frames searched for hard negatives.
        """
        self.model_ = evidence.model
        self.subset_ = _check_subset(self.subset, self.model_)
        self.verifier_ = clone(template).set_params(
            markers=self.model_.subset([self.model_.names[j] for j in self.subset_]), random_state=seed
        )
        problem = self.verifier_._fit_from_evidence(evidence, self.subset_)
        problem = self._mine(problem, mining)
        self.check_mean_ = self.check_std_ = None
        self.sparse_order_ = self.dense_order_ = None
        self.hit_rates_ = None
        return self

    def measure_hit_rates(self, frames, labels, min_answers=1):
        """Per-marker hit rates P_i(S) on labeled frames (paper Sec. 3.1).

        The hit rate of marker ``i`` is the share of the solver's labels for
        ``i`` that are right: how far a proposal of this solver can be
        trusted. Frames without an answer do not count; the answer rate is
        stored beside it. With ``max_occluded > 0`` the labels are those of
        :meth:`complete` (a marker it declares occluded gives no label).

        Parameters
        ----------
        frames : list of array-like of shape (n_points, 3)
            Held-out frames, typically with simulated occlusions and ghosts.
        labels : list of array-like of shape (n_points,)
            Their true labels (full-model indices, ``-1`` for no marker).
        min_answers : int, default=1
            A marker labeled in fewer frames has an undefined hit rate (NaN):
            a solver that almost never answers has not shown anything.

        Returns
        -------
        hit_rates : ndarray of shape (n_subset,)
            Also stored as ``hit_rates_``; ``answer_rate_`` is the share of
            frames answered and ``n_answers_`` their number.
        """
        check_is_fitted(self)
        frames, mask = check_frames(frames, return_mask=True)
        labels = check_labels(labels, frames, self.model_.n_markers, marker_names=self.model_.names, mask=mask)
        points, offsets = frames_to_csr(frames, check=False)
        given = self._labels_csr(points, offsets, np.ones(len(points), dtype=np.bool_))
        truth = np.concatenate(labels) if labels else np.empty(0, dtype=np.int64)
        self.hit_rates_ = self._hit_rates_of_labels(given, offsets, truth, min_answers)
        return self.hit_rates_

    def _hit_rates_of_labels(self, labels, offsets, truth, min_answers):
        """Per marker, the share of its labels (``labels``: point per frame and subset marker, -1 none) that are right.

        A marker labeled in fewer than ``min_answers`` frames gets NaN. Sets
        ``n_answers_`` and ``answer_rate_`` (frames with at least one label).
        """
        given = labels >= 0
        self.n_answers_ = int(given.any(axis=1).sum())
        self.answer_rate_ = self.n_answers_ / max(len(offsets) - 1, 1)
        frame, local = np.nonzero(given)
        right = truth[labels[frame, local] + offsets[frame]] == self.subset_[local]
        n_right = np.bincount(local[right], minlength=self.subset_.size)
        counts = given.sum(axis=0)
        return np.where(counts >= max(min_answers, 1), n_right / np.maximum(counts, 1), np.nan)

    def _labels_csr(self, points, offsets, mask):
        """Per frame and subset marker, the point this solver labels with it (``-1``: none).

        The strict search labels every marker of an answered frame (one
        labeling accepted) and none elsewhere; with ``max_occluded > 0`` the
        occlusion-tolerant search labels what its best labelings agree on.
        """
        if self.max_occluded > 0:
            no_fixed = np.full((len(offsets) - 1, self.subset_.size), -1, dtype=np.int64)
            return self._complete_csr(points, offsets, mask, no_fixed).labels
        result = self._search_csr(points, offsets, mask)
        return np.where(result.answered[:, None], result.solutions[:, 0], -1)

    def _search_csr(self, points, offsets, mask, max_solutions=None):
        v = self.verifier_
        with numba_threads(self.n_jobs):
            n_sol, sol, scores, nodes, status = search_batch(
                points,
                offsets,
                mask,
                self.order_,
                self.close_ptr_,
                self.close_idx_,
                v.feature_kinds_,
                v.feature_markers_,
                v.feature_lower_,
                v.feature_upper_,
                v.feature_weights_,
                v.vertical_axis_,
                float(self.min_score),
                int(self.max_solutions if max_solutions is None else max_solutions),
                int(self.node_budget),
                self.anchors_,
            )
        return SearchResult(n_sol, sol, scores, nodes, status == SEARCH_BUDGET_EXCEEDED)

    def _complete_csr(self, points, offsets, mask, fixed, max_solutions=None, node_budget=None, max_occluded=None,
                      forward_fallback=None, tie_break=True, relax=True):
        """The occlusion-tolerant search over CSR frames.

        With ``forward_fallback`` (default: the parameter), frames that the
        fixed-order search gives up at the node budget are searched again
        with forward checking; their ``nodes`` add up both searches. With
        ``tie_break`` and a ``tie_break_margin``, ties among best labelings
        of the same markers are decided by fit; with ``relax`` and a
        ``relaxed_margin``, the relaxed search extends the labels (hard-negative
        mining reads the solutions only and passes ``False`` for both).
        """
        if forward_fallback is None:
            forward_fallback = self.forward_fallback
        v = self.verifier_
        n = self.subset_.size
        limit = max(int(self.max_occluded), 0) if max_occluded is None else int(max_occluded)
        fixed = np.ascontiguousarray(fixed, dtype=np.int64)
        budget = int(self.node_budget if node_budget is None else node_budget)
        forward_budget = budget if self.forward_node_budget is None else int(self.forward_node_budget)
        n_solutions = int(self.max_solutions if max_solutions is None else max_solutions)
        search = (
            self.order_,
            np.ascontiguousarray(self.close_idx_),
            v.feature_kinds_,
            v.feature_markers_,
            v.feature_lower_,
            v.feature_upper_,
            v.vertical_axis_,
            min(_MIN_COMPLETION_MARKERS, n),
            limit,
        )
        with numba_threads(self.n_jobs):
            labels, best, n_best, solutions, nodes, status = self._search_by_frame_kind(
                complete_batch, points, offsets, mask, fixed, search[1:], budget, n_solutions
            )
            redo = np.flatnonzero(status == SEARCH_BUDGET_EXCEEDED) if forward_fallback else np.empty(0, dtype=int)
            if redo.size:
                take, sub_offsets = _sub_csr(offsets, redo)
                again = complete_batch_forward(
                    np.ascontiguousarray(points[take]), sub_offsets, np.ascontiguousarray(mask[take]), fixed[redo],
                    *search, forward_budget, n_solutions,
                )
                labels[redo], best[redo], n_best[redo], solutions[redo] = again[:4]
                nodes[redo] += again[4]
                status[redo] = again[5]
            tie_broken = np.zeros(len(labels), dtype=np.bool_)
            if tie_break:
                labels, tie_broken = self._break_ties(
                    points, offsets, mask, fixed, labels, n_best, solutions, status == SEARCH_DONE,
                    v.feature_lower_, v.feature_upper_,
                )
            relaxed = np.zeros(len(labels), dtype=np.bool_)
            if relax and self.relaxed_margin is not None:
                labels, relaxed = self._extend_relaxed(
                    points, offsets, mask, labels, status == SEARCH_DONE, search, budget, n_solutions, tie_break
                )
        return CompletionResult(
            labels, best, n_best, solutions, nodes, status == SEARCH_BUDGET_EXCEEDED, status == SEARCH_FIXED_REJECTED,
            tie_broken, relaxed,
        )

    def _search_by_frame_kind(self, kernel, points, offsets, mask, fixed, search, *args):
        """A completion kernel over CSR frames, each in the marker order climbed for its kind.

        ``search`` holds the kernel's arguments after the order. Frames with
        fewer free candidate points than markers to search get
        ``sparse_order_``, the others ``dense_order_``; a solver fitted
        before those existed (or with ``max_occluded=0``) searches every
        frame in ``order_``.
        """
        dense_order = getattr(self, "dense_order_", None)
        sparse_order = getattr(self, "sparse_order_", None)
        dense_order = self.order_ if dense_order is None else dense_order
        sparse_order = dense_order if sparse_order is None else sparse_order
        sparse = _sparse_frames(offsets, mask, fixed)
        return _by_frame_kind(kernel, sparse, dense_order, sparse_order, points, offsets, mask, fixed, *search, *args)

    def _break_ties(self, points, offsets, candidates, fixed, labels, n_best, solutions, done, lower, upper):
        """The tie breaks the parameters ask for, over a search's best labelings; returns the labels and the frames decided.

        ``tie_break_margin``: labelings of the same markers, by the verifier's
        intervals ``lower``, ``upper`` (those the search used);
        ``occlusion_tie_break_margin``: labelings of different markers that
        place every ``candidates`` point, by the checks' training moments (a
        solver without them, saved before they existed, skips it).
        """
        v = self.verifier_
        broken = np.zeros(len(labels), dtype=np.bool_)
        if self.tie_break_margin is not None:
            labels, broken = tie_break_batch(
                points, offsets, labels, n_best, solutions, done, v.feature_kinds_, v.feature_markers_, lower, upper,
                v.vertical_axis_, float(self.tie_break_margin),
            )
        mean = getattr(self, "check_mean_", None)
        if self.occlusion_tie_break_margin is not None and mean is not None:
            labels, occlusion_broken = occlusion_tie_break_batch(
                points, offsets, np.ascontiguousarray(candidates), np.ascontiguousarray(fixed), labels, n_best,
                solutions, done, v.feature_kinds_, v.feature_markers_, mean, self.check_std_, v.vertical_axis_,
                float(self.occlusion_tie_break_margin),
            )
            broken |= occlusion_broken
        return labels, broken

    def _extend_relaxed(self, points, offsets, mask, labels, done, search, budget, n_solutions, tie_break):
        """The relaxed search: frames left with markers and points unassigned, searched again from their labels.

        The labels found so far stay fixed, every interval is widened on both
        sides by ``relaxed_margin`` times its width (with
        ``relaxed_outlier_margin``, one check of a labeling may miss by up to
        that margin instead), and what this search adds joins them (a frame
        it gives up keeps its labels; with ``tie_break``, its ties are broken
        as the first search's). Returns the labels and which frames it
        extended.
        """
        n_frames, n = labels.shape
        point_frame = np.repeat(np.arange(n_frames), np.diff(offsets))
        free = mask & (self._point_labels(labels, offsets) < 0)
        short = done & ((labels >= 0).sum(axis=1) < n) & (np.bincount(point_frame[free], minlength=n_frames) > 0)
        redo = np.flatnonzero(short)
        relaxed = np.zeros(n_frames, dtype=np.bool_)
        if not redo.size:
            return labels, relaxed
        v = self.verifier_
        lower, upper = _widened_intervals(v.feature_lower_, v.feature_upper_, self.relaxed_margin)
        # One search, not one per margin: where an outlier admits more labelings, they tie instead of one guess.
        outliers = self.relaxed_outlier_margin is not None and self.relaxed_outlier_margin > self.relaxed_margin
        outer_lower, outer_upper = (lower, upper)
        if outliers:
            outer_lower, outer_upper = _widened_intervals(
                v.feature_lower_, v.feature_upper_, self.relaxed_outlier_margin
            )
        take, sub_offsets = _sub_csr(offsets, redo)
        sub_points = np.ascontiguousarray(points[take])
        wide = search[1:4] + (lower, upper) + search[6:]
        found, _, n_best, solutions, _, status = self._search_by_frame_kind(
            complete_batch_with_outliers, sub_points, sub_offsets, np.ascontiguousarray(free[take]), labels[redo],
            wide, budget, n_solutions, outer_lower, outer_upper, int(outliers),
        )
        if tie_break:
            found, _ = self._break_ties(
                sub_points, sub_offsets, free[take], labels[redo], found, n_best, solutions, status == SEARCH_DONE,
                lower, upper,
            )
        keep = status == SEARCH_DONE
        relaxed[redo] = keep & ((found >= 0).sum(axis=1) > (labels[redo] >= 0).sum(axis=1))
        labels = labels.copy()
        labels[redo[keep]] = found[keep]
        return labels, relaxed

    def _point_labels(self, labels, offsets):
        """Flat per-point full-model labels from per-frame marker -> point rows (``-1`` for none)."""
        flat = np.full(offsets[-1], -1, dtype=np.int64)
        frame, marker = np.nonzero(labels >= 0)
        flat[labels[frame, marker] + offsets[frame]] = self.subset_[marker]
        return flat

    def _fixed_state(self, given, offsets):
        """The completion search's start from given per-point labels: the twin of :meth:`_point_labels`.

        ``given`` holds flat full-model labels (``-1`` for none). Returns the
        points the search may still use (those without a label) and, per frame,
        the point of every subset marker given (``-1`` for none).
        """
        n_frames = len(offsets) - 1
        position = np.full(self.model_.n_markers, -1, dtype=np.int64)
        position[self.subset_] = np.arange(self.subset_.size)
        frame_of = np.repeat(np.arange(n_frames), np.diff(offsets))
        labeled = np.flatnonzero(given >= 0)
        inside = labeled[position[given[labeled]] >= 0]
        local = np.full((n_frames, self.subset_.size), -1, dtype=np.int64)
        local[frame_of[inside], position[given[inside]]] = inside - offsets[frame_of[inside]]
        return given < 0, local

    def complete(self, frames, fixed=None, max_occluded=None):
        """Occlusion-tolerant search: the largest accepted labelings, and what they agree on.

        Every marker of the subset gets a point or is declared occluded; a
        weak classifier is checked once all of its markers have points. The
        labelings with the most markers (at least three) that pass every
        such check are the best ones, and a marker is labeled where all of
        them give it the same point (the labeling matrix's rule within one
        search), or, with ``tie_break_margin``, by the best-fitting of them
        where they label the same markers (with
        ``occlusion_tie_break_margin``, by the most typical of them where
        they label different markers and place every point). ``fixed`` labels are kept: their markers keep their points
        and no other marker takes those points. With ``relaxed_margin``,
        the markers and points left open are searched once more with wider
        intervals, and what that search places is added.

        Parameters
        ----------
        frames : list of array-like of shape (n_points, 3) or padded 3-D array
        fixed : list of array-like of shape (n_points,), optional
            Labels already given (full-model indices, ``-1`` for none), e.g.
            by an ensemble. Labels of markers outside the subset are ignored,
            and their points are not searched.
        max_occluded : int, optional
            Markers a labeling may declare occluded (default
            ``max_occluded`` of the solver, or the whole subset if that is 0).

        Returns
        -------
        labels : list of ndarray of shape (n_points,)
            Full-model marker index of every point, ``-1`` for points left
            unlabeled. A frame given up at the node budget, or whose fixed
            labels fail a check among themselves, keeps its fixed labels.

        Examples
        --------
        >>> import numpy as np
        >>> from sklearn_mocap.datasets import make_synthetic_gait
        >>> from sklearn_mocap.solver import PartialSolver
        >>> data = make_synthetic_gait(n_people=3, n_frames_per_person=200, random_state=0)
        >>> solver = PartialSolver(max_occluded=4, n_occlusions=4, n_mining_frames=300, random_state=0)
        >>> solver = solver.fit(data.marker_arrays)
        >>> frame = data.frames[0][np.asarray(data.labels[0]) != 3]  # LTHI occluded
        >>> labels = solver.complete([frame])[0]
        >>> 3 in labels, int((labels >= 0).sum())
        (False, 14)
        """
        check_is_fitted(self)
        frames, padding = check_frames(frames, return_mask=True)
        points, offsets = frames_to_csr(frames, check=False)
        n_frames = len(frames)
        if max_occluded is None:
            max_occluded = self.max_occluded if self.max_occluded > 0 else self.subset_.size
        given_flat = np.full(len(points), -1, dtype=np.int64)
        if fixed is not None:
            given = check_labels(fixed, frames, self.model_.n_markers, marker_names=self.model_.names, mask=padding)
            given_flat = np.concatenate(given) if given else given_flat
        mask, local = self._fixed_state(given_flat, offsets)
        result = self._complete_csr(points, offsets, mask, local, max_occluded=max_occluded)
        flat = self._point_labels(result.labels, offsets)
        if fixed is not None:
            # Labels of markers outside the subset come back as they were given.
            outside = (given_flat >= 0) & (flat < 0)
            flat[outside] = given_flat[outside]
        return [flat[offsets[i] : offsets[i + 1]].copy() for i in range(n_frames)]

    def search(self, frames, candidates=None) -> SearchResult:
        """Run the tree search on every frame.

        Parameters
        ----------
        frames : list of array-like of shape (n_points, 3) or padded 3-D array
        candidates : list of bool arrays, optional
            Per frame, which points the search may use (default all).

        Returns
        -------
        result : SearchResult
        """
        check_is_fitted(self)
        frames = check_frames(frames)
        points, offsets = frames_to_csr(frames, check=False)
        if candidates is None:
            mask = np.ones(len(points), dtype=np.bool_)
        else:
            flags = [np.asarray(c, dtype=np.bool_).reshape(-1) for c in candidates]
            if len(flags) != len(frames) or any(f.size != len(fr) for f, fr in zip(flags, frames)):
                raise ValueError("candidates must hold one flag per point of every frame.")
            mask = np.concatenate(flags) if flags else np.ones(0, dtype=np.bool_)
        return self._search_csr(points, offsets, mask)

    def predict(self, frames):
        """Label every frame with the unique accepted labeling, or leave it unlabeled.

        Parameters
        ----------
        frames : list of array-like of shape (n_points, 3) or padded 3-D array

        Returns
        -------
        labels : list of ndarray of shape (n_points,)
            Full-model marker index of each point the solver labels, ``-1``
            elsewhere; all ``-1`` for a frame without exactly one answer.
            With ``max_occluded > 0``, the labels of :meth:`complete`.
        """
        check_is_fitted(self)
        if self.max_occluded > 0:
            return self.complete(frames)
        frames = check_frames(frames)
        points, offsets = frames_to_csr(frames, check=False)
        result = self._search_csr(points, offsets, np.ones(len(points), dtype=np.bool_))
        return self._labels_from(result, offsets)

    def _labels_from(self, result: SearchResult, offsets):
        flat = np.full(offsets[-1], -1, dtype=np.int64)
        answered = np.flatnonzero(result.answered)
        flat[(result.solutions[answered, 0] + offsets[answered, None]).reshape(-1)] = np.tile(self.subset_, answered.size)
        return [flat[offsets[i] : offsets[i + 1]].copy() for i in range(len(offsets) - 1)]

"""The stages of the occlusion-tolerant completion search, as functions of a fitted :class:`PartialSolver`.

A frame passes through them in this order (:meth:`CompletionSolver._complete_csr`):

1. :func:`first_search`: the occlusion-tolerant search
   (:func:`~sklearn_mocap._kernels.completion.complete_batch`) over the
   solver's verifier, each frame in the marker order climbed for its kind
   (:func:`_search_by_frame_kind`);
2. :func:`forward_search`: the frames the first search gave up at its node
   budget, searched again with forward checking
   (:func:`~sklearn_mocap._kernels.forward.complete_batch_forward`);
3. :func:`break_ties`: frames whose best labelings disagree, decided by fit
   (:func:`~sklearn_mocap._kernels.completion.tie_break_batch`, same markers)
   or by how typical they are of the training frames
   (:func:`~sklearn_mocap._kernels.completion.occlusion_tie_break_batch`,
   different markers);
4. :func:`relaxed_search`: markers and points left open, searched again from
   the labels found with every interval a little wider
   (:func:`~sklearn_mocap._kernels.completion.complete_batch_with_outliers`),
   its ties broken as in 3.

The strict :class:`PartialSolver` runs the first stage alone (its hard-negative
mining with the occlusion-tolerant search, and :meth:`PartialSolver.complete`).
"""

from __future__ import annotations

import numpy as np

from .._kernels.completion import complete_batch, complete_batch_with_outliers, occlusion_tie_break_batch, tie_break_batch
from .._kernels.forward import complete_batch_forward
from .._kernels.search import SEARCH_DONE
from ..verifier import _widened_intervals

#: Fewest markers a labeling of the occlusion-tolerant search must assign:
#: two markers are one distance, which anything near fits.
_MIN_COMPLETION_MARKERS = 3


def _sub_csr(offsets, frames):
    """Rows of the points of ``frames`` (indices into CSR ``offsets``) and the offsets of those frames alone."""
    sizes = np.diff(offsets)[frames]
    take = np.repeat(offsets[frames] - np.r_[0, np.cumsum(sizes)[:-1]], sizes) + np.arange(sizes.sum())
    return take, np.r_[0, np.cumsum(sizes)].astype(np.int64)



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


def _search_arguments(solver, max_occluded):
    """The completion kernels' arguments after the marker order, for a fitted ``solver``."""
    v = solver.verifier_
    return (
        np.ascontiguousarray(solver.close_idx_), v.feature_kinds_, v.feature_markers_, v.feature_lower_,
        v.feature_upper_, v.vertical_axis_, min(_MIN_COMPLETION_MARKERS, solver.subset_.size), int(max_occluded),
    )


def _search_by_frame_kind(solver, kernel, points, offsets, mask, fixed, search, *args):
    """A completion kernel over CSR frames, each in the marker order climbed for its kind.

    ``search`` holds the kernel's arguments after the order. Frames with
    fewer free candidate points than markers to search get the solver's
    ``sparse_order_``, the others ``dense_order_``; a solver fitted without
    them (``max_occluded=0``, an ensemble's solver) searches every frame in
    ``order_``.
    """
    dense_order = getattr(solver, "dense_order_", None)
    sparse_order = getattr(solver, "sparse_order_", None)
    dense_order = solver.order_ if dense_order is None else dense_order
    sparse_order = dense_order if sparse_order is None else sparse_order
    sparse = _sparse_frames(offsets, mask, fixed)
    return _by_frame_kind(kernel, sparse, dense_order, sparse_order, points, offsets, mask, fixed, *search, *args)


def first_search(solver, points, offsets, mask, fixed, max_occluded, node_budget, max_solutions):
    """Stage 1: the occlusion-tolerant search of every CSR frame.

    Returns the kernel's ``(labels, best, n_best, solutions, nodes, status)``
    (see :func:`~sklearn_mocap._kernels.completion.complete_batch`).
    """
    search = _search_arguments(solver, max_occluded)
    return _search_by_frame_kind(
        solver, complete_batch, points, offsets, mask, fixed, search, int(node_budget), int(max_solutions)
    )


def forward_search(solver, points, offsets, mask, fixed, found, redo, max_occluded, node_budget, max_solutions):
    """Stage 2: frames ``redo`` searched again with forward checking; ``found`` (stage 1's output) updated in place.

    The forward-checking search gives the answer an unlimited fixed-order
    search would give, in fewer but dearer nodes; its frames' ``nodes`` add
    up both searches.
    """
    take, sub_offsets = _sub_csr(offsets, redo)
    again = complete_batch_forward(
        np.ascontiguousarray(points[take]), sub_offsets, np.ascontiguousarray(mask[take]), fixed[redo],
        solver.order_, *_search_arguments(solver, max_occluded), int(node_budget), int(max_solutions),
    )
    labels, best, n_best, solutions, nodes, status = found
    labels[redo], best[redo], n_best[redo], solutions[redo] = again[:4]
    nodes[redo] += again[4]
    status[redo] = again[5]


def break_ties(solver, points, offsets, candidates, fixed, labels, n_best, solutions, done, lower, upper,
               tie_break_margin, occlusion_tie_break_margin):
    """Stage 3: the tie breaks whose margins are set, over a search's best labelings; returns the labels and the frames decided.

    ``tie_break_margin``: labelings of the same markers, by the verifier's
    intervals ``lower``, ``upper`` (those the search used);
    ``occlusion_tie_break_margin``: labelings of different markers that
    place every ``candidates`` point, by the checks' training moments (a
    solver without them, saved before they existed, skips it). Each margin
    is one for every marker or one per marker of the solver's subset.
    """
    v = solver.verifier_
    n_markers = labels.shape[1]
    broken = np.zeros(len(labels), dtype=np.bool_)
    if tie_break_margin is not None:
        labels, broken = tie_break_batch(
            points, offsets, labels, n_best, solutions, done, v.feature_kinds_, v.feature_markers_, lower, upper,
            v.vertical_axis_, per_marker_margins(tie_break_margin, n_markers),
        )
    mean = getattr(solver, "check_mean_", None)
    if occlusion_tie_break_margin is not None and mean is not None:
        labels, occlusion_broken = occlusion_tie_break_batch(
            points, offsets, np.ascontiguousarray(candidates), np.ascontiguousarray(fixed), labels, n_best,
            solutions, done, v.feature_kinds_, v.feature_markers_, mean, solver.check_std_, v.vertical_axis_,
            per_marker_margins(occlusion_tie_break_margin, n_markers),
        )
        broken |= occlusion_broken
    return labels, broken


def per_marker_margins(margin, n_markers):
    """A tie break's margin (one, or one per marker) as ``n_markers`` floats; a clear error for a wrong shape."""
    margins = np.asarray(margin, dtype=np.float64)
    if margins.ndim == 0:
        return np.full(n_markers, float(margins))
    if margins.shape != (n_markers,) or np.isnan(margins).any() or (margins < 0).any():
        raise ValueError(
            f"A tie break margin must be one number or {n_markers} (one per marker), none negative or NaN; "
            f"got shape {margins.shape}."
        )
    return np.ascontiguousarray(margins)


def relaxed_search(solver, points, offsets, mask, labels, done, max_occluded, node_budget, max_solutions, margin,
                   outlier_margin, tie_breaks=None):
    """Stage 4: frames left with markers and points unassigned, searched again from their labels.

    The labels found so far stay fixed, every interval is widened on both
    sides by ``margin`` times its width (with ``outlier_margin``, one check
    of a labeling may miss by up to that margin instead), and what this
    search adds joins them (a frame it gives up keeps its labels).
    ``node_budget`` is one budget for every frame or, an array, each frame's
    own (what a frame's budget over all stages leaves it, see
    :func:`frame_budgets`; a frame left under one node is not searched).
    ``tie_breaks``, the two margins of :func:`break_ties` or ``None``,
    breaks its ties as the first search's. Returns the labels and which
    frames it extended.
    """
    n_frames, n = labels.shape
    point_frame = np.repeat(np.arange(n_frames), np.diff(offsets))
    free = mask & (point_labels(solver, labels, offsets) < 0)
    short = done & ((labels >= 0).sum(axis=1) < n) & (np.bincount(point_frame[free], minlength=n_frames) > 0)
    relaxed = np.zeros(n_frames, dtype=np.bool_)
    labels = labels.copy()
    for budget, redo in _budget_levels(node_budget, np.flatnonzero(short)):
        found, status = _relaxed_frames(
            solver, points, offsets, free, labels, redo, max_occluded, budget, max_solutions, margin, outlier_margin,
            tie_breaks,
        )
        keep = status == SEARCH_DONE
        relaxed[redo] = keep & ((found >= 0).sum(axis=1) > (labels[redo] >= 0).sum(axis=1))
        labels[redo[keep]] = found[keep]
    return labels, relaxed


def _budget_levels(node_budget, frames):
    """``(budget, frames)`` groups of ``frames`` to search with one scalar budget each.

    A scalar ``node_budget`` is one group. Per-frame budgets (an array over
    all frames) are rounded down to a power of two, so that a few kernel
    calls search every frame within its own budget; frames under one node
    are left out.
    """
    if not frames.size:
        return []
    if np.ndim(node_budget) == 0:
        return [(int(node_budget), frames)]
    allowed = np.asarray(node_budget, dtype=np.int64)[frames]
    frames = frames[allowed >= 1]
    level = 2 ** np.floor(np.log2(allowed[allowed >= 1])).astype(np.int64)
    return [(int(b), frames[level == b]) for b in np.unique(level)[::-1]]


def _relaxed_frames(solver, points, offsets, free, labels, redo, max_occluded, node_budget, max_solutions, margin,
                    outlier_margin, tie_breaks):
    """The relaxed search of frames ``redo`` from their ``labels`` (points ``free`` open): its labels and status."""
    v = solver.verifier_
    lower, upper = _widened_intervals(v.feature_lower_, v.feature_upper_, margin)
    # One search, not one per margin: where an outlier admits more labelings, they tie instead of one guess.
    outliers = outlier_margin is not None and outlier_margin > margin
    outer_lower, outer_upper = (lower, upper)
    if outliers:
        outer_lower, outer_upper = _widened_intervals(v.feature_lower_, v.feature_upper_, outlier_margin)
    take, sub_offsets = _sub_csr(offsets, redo)
    sub_points = np.ascontiguousarray(points[take])
    search = _search_arguments(solver, max_occluded)
    wide = search[:3] + (lower, upper) + search[5:]
    found, _, n_best, solutions, _, status = _search_by_frame_kind(
        solver, complete_batch_with_outliers, sub_points, sub_offsets, np.ascontiguousarray(free[take]),
        labels[redo], wide, int(node_budget), int(max_solutions), outer_lower, outer_upper, int(outliers),
    )
    if tie_breaks is not None:
        found, _ = break_ties(
            solver, sub_points, sub_offsets, free[take], labels[redo], found, n_best, solutions,
            status == SEARCH_DONE, lower, upper, *tie_breaks,
        )
    return found, status


def frame_budgets(frame_node_budget, nodes, stage_budget):
    """What a stage may spend per frame: its own ``stage_budget``, or less where the frame's budget is nearly spent.

    ``frame_node_budget`` (``None``: no bound over the stages) bounds the
    nodes of every search a frame goes through; ``nodes`` holds what its
    earlier stages spent. Returns ``stage_budget`` itself when nothing
    bounds it, else one budget per frame (``0``: none left).
    """
    if frame_node_budget is None:
        return int(stage_budget)
    return np.clip(int(frame_node_budget) - np.asarray(nodes, dtype=np.int64), 0, int(stage_budget))


def point_labels(solver, labels, offsets):
    """Flat per-point full-model labels from per-frame marker -> point rows (``-1`` for none)."""
    flat = np.full(offsets[-1], -1, dtype=np.int64)
    frame, marker = np.nonzero(labels >= 0)
    flat[labels[frame, marker] + offsets[frame]] = solver.subset_[marker]
    return flat


def fixed_state(solver, given, offsets):
    """The completion search's start from given per-point labels: the twin of :func:`point_labels`.

    ``given`` holds flat full-model labels (``-1`` for none). Returns the
    points the search may still use (those without a label) and, per frame,
    the point of every subset marker given (``-1`` for none).
    """
    n_frames = len(offsets) - 1
    position = np.full(solver.model_.n_markers, -1, dtype=np.int64)
    position[solver.subset_] = np.arange(solver.subset_.size)
    frame_of = np.repeat(np.arange(n_frames), np.diff(offsets))
    labeled = np.flatnonzero(given >= 0)
    inside = labeled[position[given[labeled]] >= 0]
    local = np.full((n_frames, solver.subset_.size), -1, dtype=np.int64)
    local[frame_of[inside], position[given[inside]]] = inside - offsets[frame_of[inside]]
    return given < 0, local

"""PartialSolver: the paper's strict tree-search solver S(C, M_s, φ_s) (Sec. 3.4 and 4.1).

A fitted :class:`~sklearn_mocap.verifier.GeometricAdaBoostVerifier` over a
marker subset, the order in which the tree search assigns those markers, and
the per-marker hit rates measured on held-out frames. For one frame it
answers with a single labeling, or with none: no accepted labeling, or
several (an ambiguous frame gives no answer, as in the paper).

Fitting is: the training set (:mod:`._augmentation`), the verifier on
permuted labelings, hard-negative mining with the search itself, and the
search orders (:mod:`._ordering`). The occlusion-tolerant search over a
fitted solver is :class:`~sklearn_mocap.solver.CompletionSolver`.
"""

from __future__ import annotations

import numbers
import time

import numpy as np
from sklearn.base import BaseEstimator, _fit_context, clone
from sklearn.utils import check_random_state
from sklearn.utils._param_validation import HasMethods, Interval
from sklearn.utils.validation import check_is_fitted

from .._kernels.boosting import feature_moments
from .._kernels.search import SEARCH_BUDGET_EXCEEDED, search_batch
from ..frames import check_frames, check_labels, check_marker_arrays, frames_to_csr
from ..markers import MarkerModel, get_marker_model
from ..utils import numba_threads
from ..utils._persistence import ParametersAddedLaterMixin
from ..utils._progress import progress
from ..verifier import GeometricAdaBoostVerifier, make_verifier_table
from ._augmentation import (
    _check_clutter,
    _check_foot_shifts,
    _check_placement_shifts,
    _check_scale_factors,
    _foot_placed_copies,
    _joined,
    _mining_frames,
    _placed_copies,
    _scaled_copies,
    foot_markers,
)
from ._ordering import (
    _CLIMB_DENSE_FRAMES,
    _CLIMB_MAX_NODES,
    _CLIMB_MAX_SPARSE_NODES,
    _CLIMB_SPARSE_FRAMES,
    _ORDER_FRAMES,
    _frame_sample,
    climb_completion_order,
    fit_search_order,
)
from ._results import SearchResult
from ._stages import first_search

__all__ = ["PartialSolver"]

#: Wrong labelings kept per frame and mining round.
_MINED_PER_FRAME = 8

#: Search nodes per mining frame: a frame past it teaches nothing more.
_MINING_NODE_BUDGET = 20_000


def _default_verifier():
    """The verifier used when ``verifier=None`` (its evidence: :ref:`design_decisions`)."""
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
    "scale_augmentation": None, "placement_augmentation": None, "foot_placement_augmentation": None,
    "n_climb_passes": 2,
}

#: Parameters of the completion stages that PartialSolver had before they moved to
#: CompletionSolver, with the values that leave those stages off.
_MOVED_TO_COMPLETION = {
    "forward_fallback": False, "forward_node_budget": None, "tie_break_margin": None,
    "occlusion_tie_break_margin": None, "relaxed_margin": None, "relaxed_outlier_margin": None,
}


class PartialSolver(ParametersAddedLaterMixin, BaseEstimator):
    """Tree-search solver over a subset of the model's markers, with its own verifier.

    Parameters
    ----------
    verifier : GeometricAdaBoostVerifier or None, default=None
        Template verifier, cloned and fitted on the subset's markers. ``None``:
        ``GeometricAdaBoostVerifier(feature_kinds='all', tolerance=1.5, target_false_acceptance=1e-4,
        max_features=600)``, which labels new people's complete frames with the full model.
    markers : str, sequence of str or MarkerModel, default='helen-hayes'
        The full marker model (labels returned use its indices).
    subset : sequence of str or int, or None, default=None
        The solver's markers (names or indices); ``None`` is the full model.
    vertical_axis : {'x', 'y', 'z'}, int or None, default=None
        Overrides the model's vertical axis.
    min_score : float in (0, 1], default=1.0
        Lowest score J an accepted labeling may have; ``1`` is the paper's
        hard rule (any rejecting weak classifier prunes).
    max_solutions, node_budget : int, default=2, 200_000
        Solutions kept per frame (2 tells one from several), and assignments tried per frame
        before the frame is given up (no answer).
    scale_augmentation, placement_augmentation, foot_placement_augmentation : array-like or None
        Default None. Also train on copies of every frame (and its clutter):
        scaled about its centroid by each factor, e.g. ``(0.95, 1.05)``
        (people of other sizes); per shift (mm, e.g. ``(-40, 40)``) with each
        :attr:`~sklearn_mocap.markers.MarkerModel.placement_segments` marker
        moved along its segment (other clinicians' thigh and tibia markers);
        per shift ``s`` (mm, e.g. ``(10, 10)``) with every ankle, heel and toe
        marker moved by up to ``s`` along the foot and vertically (another lab's).
    n_negatives : int, default=4
        Permuted labelings per training frame for the verifier.
    n_mining_rounds, n_mining_frames : int, default=3, 1500
        Rounds of hard-negative mining (the wrong labelings the search accepts on training frames
        join the negatives: permutations are too easy), and training frames searched per round.
    n_occlusions : int, default=0
        Mining frames lose 0 to ``n_occlusions`` markers: what a search accepts with one missing.
    n_mining_ghosts : int, default=3
        Mining frames gain 0 to ``n_mining_ghosts`` stray points, to reject in place of a marker.
    max_occluded : int, default=0
        Markers :meth:`predict` may declare occluded. ``0`` is the paper's
        solver (every marker gets a point or the frame no answer); above 0,
        :meth:`predict` is :meth:`complete`, mining also runs that search on
        occluded frames, and :meth:`fit` climbs its orders in ``n_climb_passes``
        passes (:func:`~sklearn_mocap.solver.climb_completion_order`).
    n_climb_passes : int, default=2
        ``0`` keeps ``order_``: the same labels, found with more nodes (for a
        fit that labels few frames); more passes did not make new frames cheaper.
    random_state : int, RandomState instance or None, default=None
    n_jobs : int or None, default=None
        Threads for the search over frames; results do not depend on it.

    Attributes
    ----------
    model_, subset_ : MarkerModel, ndarray of shape (n_subset,)
        The full model, and the indices of the solver's markers in it.
    verifier_ : GeometricAdaBoostVerifier
    order_, close_ptr_, close_idx_, anchors_ : ndarray
        The strict search's marker order, the checks closing at each depth in their order, and
        each depth's windowing feature or ``-1`` (see :func:`~sklearn_mocap.solver.fit_search_order`).
    sparse_order_, dense_order_ : ndarray of shape (n_subset,) or None
        The occlusion-tolerant search's orders for frames with fewer free points than
        markers and for the others (see :func:`~sklearn_mocap.solver.climb_completion_order`);
        ``None`` with ``max_occluded=0`` or ``n_climb_passes=0``.
    check_mean_, check_std_ : ndarray of shape (n_checks,) or None
        Each check's moments over the training frames (the occlusion tie break's).
    n_mined_negatives_ : int
    hit_rates_ : ndarray of shape (n_subset,) or None
        Set by :meth:`measure_hit_rates`, with ``answer_rate_``, ``n_answers_``.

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
        "scale_augmentation": [None, "array-like"],
        "placement_augmentation": [None, "array-like"],
        "foot_placement_augmentation": [None, "array-like"],
        "n_negatives": [Interval(numbers.Integral, 1, None, closed="left")],
        "n_mining_rounds": [Interval(numbers.Integral, 0, None, closed="left")],
        "n_mining_frames": [Interval(numbers.Integral, 1, None, closed="left")],
        "n_occlusions": [Interval(numbers.Integral, 0, None, closed="left")],
        "n_mining_ghosts": [Interval(numbers.Integral, 0, None, closed="left")],
        "max_occluded": [Interval(numbers.Integral, 0, None, closed="left")],
        "n_climb_passes": [Interval(numbers.Integral, 0, None, closed="left")],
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
        scale_augmentation=None,
        placement_augmentation=None,
        foot_placement_augmentation=None,
        n_negatives=4,
        n_mining_rounds=3,
        n_mining_frames=1500,
        n_occlusions=0,
        n_mining_ghosts=3,
        max_occluded=0,
        n_climb_passes=2,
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
        self.scale_augmentation = scale_augmentation
        self.placement_augmentation = placement_augmentation
        self.foot_placement_augmentation = foot_placement_augmentation
        self.n_negatives = n_negatives
        self.n_mining_rounds = n_mining_rounds
        self.n_mining_frames = n_mining_frames
        self.n_occlusions = n_occlusions
        self.n_mining_ghosts = n_mining_ghosts
        self.max_occluded = max_occluded
        self.n_climb_passes = n_climb_passes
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
        if self.foot_placement_augmentation is not None:
            shifts, feet = _check_foot_shifts(self.foot_placement_augmentation), foot_markers(self.model_.names)
            if shifts.size and feet.size:
                moved = _foot_placed_copies(
                    *given, shifts, feet, self.model_.axis, check_random_state(self.random_state)
                )
                marker_arrays, groups, clutter = _joined((marker_arrays, groups, clutter), moved)
        rng = check_random_state(self.random_state)
        seed_table, seed_verifier = rng.randint(np.iinfo(np.int32).max, size=2)
        tic = time.perf_counter()
        progress(f"{len(marker_arrays)} training frames with their augmented copies: building the verifier's table")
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
        progress(f"boosting the verifier on {len(table)} labelings", tic)
        self.verifier_._solve(problem)
        progress(f"verifier boosted: {len(self.verifier_.feature_kinds_)} features; mining hard negatives", tic)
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
        progress(f"{self.n_mined_negatives_} hard negatives mined", tic)
        if self.max_occluded > 0 and self.n_climb_passes > 0:
            progress("climbing the search orders of sparse and dense frames", tic)
            # Last, so that the draws of everything above stay what they were without it.
            self._climb_completion_orders(given[0], given[2], rng)
        self.hit_rates_ = None
        progress("fitted", tic)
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
        orders = []
        with numba_threads(self.n_jobs):
            for kind, (points, offsets, _), max_nodes in (
                ("sparse", sparse, _CLIMB_MAX_SPARSE_NODES), ("dense", dense, _CLIMB_MAX_NODES)
            ):
                tic = time.perf_counter()
                orders.append(climb_completion_order(
                    self.verifier_, points, offsets, self.order_, self.close_idx_, max_occluded=self.max_occluded,
                    n_passes=self.n_climb_passes, max_nodes=max_nodes,
                ))
                progress(f"search order of {kind} frames climbed", tic)
        self.sparse_order_, self.dense_order_ = orders

    def _mine(self, problem, mining):
        """Hard-negative mining: add the wrong labelings the search accepts, select again."""
        points, offsets, truth = mining
        mask = np.ones(len(points), dtype=np.bool_)
        sample = _frame_sample(points, offsets, _ORDER_FRAMES)
        self.n_mined_negatives_ = 0
        for round_ in range(self.n_mining_rounds):
            progress(f"mining round {round_ + 1}/{self.n_mining_rounds} ({self.n_mined_negatives_} negatives so far)")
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
        for round_ in range(self.n_mining_rounds):
            progress(f"mining round {round_ + 1}/{self.n_mining_rounds} with occlusions "
                     f"({self.n_mined_negatives_} negatives so far)")
            # A mining frame past its budget is left out: it has taught enough.
            with numba_threads(self.n_jobs):
                _, _, n_best, solutions, _, _ = first_search(
                    self, points, offsets, mask, no_fixed, self.max_occluded,
                    min(int(self.node_budget), _MINING_NODE_BUDGET), _MINED_PER_FRAME,
                )
            stored = np.arange(_MINED_PER_FRAME)[None, :] < np.minimum(n_best, _MINED_PER_FRAME)[:, None]
            assigned = (solutions >= 0) & stored[..., None]
            chosen = np.where(assigned, solutions + offsets[:-1, None, None], 0)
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
            return self._completion()._complete_csr(points, offsets, mask, no_fixed).labels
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

    def complete(self, frames, fixed=None, max_occluded=None):
        """The occlusion-tolerant search over this solver: :meth:`CompletionSolver.complete` with its stages off.

        Kept for code written before :class:`~sklearn_mocap.solver.CompletionSolver`:
        the same as ``CompletionSolver(solver=self).complete(...)`` on this
        fitted solver (the first search alone: no forward fallback, tie
        break or relaxed search).

        Parameters
        ----------
        frames : list of array-like of shape (n_points, 3) or padded 3-D array
        fixed : list of array-like of shape (n_points,), optional
            Labels already given (full-model indices, ``-1`` for none).
        max_occluded : int, optional
            Markers a labeling may declare occluded (default ``max_occluded``
            of the solver, or the whole subset if that is 0).

        Returns
        -------
        labels : list of ndarray of shape (n_points,)
            Full-model marker index of every point, ``-1`` for points left
            unlabeled.
        """
        check_is_fitted(self)
        return self._completion().complete(frames, fixed=fixed, max_occluded=max_occluded)

    def _completion(self):
        """This fitted solver inside a :class:`CompletionSolver` (a solver saved before it existed: with its stages)."""
        from ._completion import CompletionSolver  # it wraps this class

        return CompletionSolver._around(self, **getattr(self, "_legacy_completion", {}))

    def __setstate__(self, state):
        # Saved before the completion stages moved to CompletionSolver: their
        # parameters leave the solver's; the ones set are kept for _completion
        # (and for MarkerLabeler, which makes its completion_ from them).
        moved = {name: state.pop(name) for name in _MOVED_TO_COMPLETION if name in state}
        moved = {name: value for name, value in moved.items() if value != _MOVED_TO_COMPLETION[name]}
        if moved:
            state["_legacy_completion"] = moved
        super().__setstate__(state)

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
"""CompletionSolver: the occlusion-tolerant completion search, the stages a frame passes through.

Beyond the paper: every marker of a fitted :class:`PartialSolver`'s subset
gets a point or is declared occluded, and a marker is labeled where the best
labelings its verifier accepts agree. :meth:`CompletionSolver._complete_csr`
runs the stages of :mod:`._stages` in order (first search, forward
fallback, tie breaks, relaxed search); each stage's parameters are this
estimator's, and the fit (verifier, mining, search orders) is the wrapped
solver's.
"""

from __future__ import annotations

import numbers

import numpy as np
from sklearn.base import BaseEstimator, _fit_context, clone
from sklearn.utils._param_validation import HasMethods, Interval
from sklearn.utils.validation import check_is_fitted

from .._kernels.completion import SEARCH_FIXED_REJECTED
from .._kernels.search import SEARCH_BUDGET_EXCEEDED, SEARCH_DONE
from ..frames import check_frames, check_labels, frames_to_csr
from ..markers import HELEN_HAYES
from ..utils import numba_threads
from ..utils._persistence import ParametersAddedLaterMixin
from ._partial import PartialSolver
from ._results import CompletionResult
from ._stages import (
    _search_by_frame_kind,
    break_ties,
    first_search,
    fixed_state,
    forward_search,
    frame_budgets,
    point_labels,
    relaxed_search,
)

__all__ = ["CompletionSolver"]


def _default_solver():
    """The solver fitted when ``solver=None``: the default PartialSolver, trained to tolerate occluded markers."""
    return PartialSolver(max_occluded=HELEN_HAYES.n_markers)


class CompletionSolver(ParametersAddedLaterMixin, BaseEstimator):
    """Occlusion-tolerant search over a fitted partial solver: the labelings with the most markers, and what they agree on.

    Parameters
    ----------
    solver : PartialSolver or None, default=None
        Template of the solver searched over, cloned and fitted by
        :meth:`fit` (its verifier, hard-negative mining, augmentation and
        search orders; ``max_occluded > 0`` trains them for occluded
        markers). ``None``: ``PartialSolver(max_occluded=15)``.
    max_solutions : int or None, default=None
        Best labelings kept per frame (first and relaxed search); the tie
        breaks decide only frames with at most this many. ``None``: the
        solver's ``max_solutions``.
    node_budget : int or None, default=None
        Assignments the first search tries per frame before giving the
        frame up. ``None``: the solver's ``node_budget``.
    forward_fallback : bool, default=False
        Search the frames the first search gives up again with forward
        checking (the answer an unlimited search would give, in fewer but
        dearer nodes).
    forward_node_budget : int or None, default=None
        Assignments the forward-checking search tries per frame; ``None``:
        the first search's budget.
    tie_break_margin : float, array-like of shape (n_markers,) or None, default=None
        Where the best labelings label the same markers with different
        points, the one whose checks lie deepest inside the verifier's
        intervals labels each marker on which it beats by this margin (or the
        marker's own) every labeling that gives it another point. ``None``: only what they agree on.
    occlusion_tie_break_margin : float, array-like of shape (n_markers,) or None, default=None
        Where the best labelings label different markers but each places
        every point, the one most typical of the training frames labels
        each marker on which every labeling that places it otherwise scores
        ``1 + margin`` times as much. ``None``: only what they agree on.
    relaxed_margin : float > 0 or None, default=None
        Frames left with markers and points unassigned are searched again
        from their labels with every interval widened by this share of its
        width; what that search places is added. ``None``: one search.
    relaxed_outlier_margin : float > 0 or None, default=None
        In the relaxed search, one check may miss by up to this share of
        its interval's width. ``None``: none may.
    frame_node_budget : int or None, default=None
        Most nodes a frame may take over all its searches (first, forward
        fallback, relaxed): a stage gets what the earlier ones left, so a
        frame's time is bounded whatever its cloud. A frame given up keeps
        the labels found so far (none if the first search or the fallback
        gave it up). ``None``: each stage has only its own budget.
    n_jobs : int or None, default=None
        Threads for the search over frames and for the solver's fit (it
        replaces the solver's ``n_jobs``); results do not depend on it.

    Attributes
    ----------
    solver_ : PartialSolver
        The fitted solver: ``verifier_``, ``order_``, ``sparse_order_``,
        ``dense_order_``, ``check_mean_``...
    model_ : MarkerModel
        The full marker model (``solver_.model_``).
    subset_ : ndarray of shape (n_subset,)
        The solver's markers in the full model (``solver_.subset_``).
    verifier_ : GeometricAdaBoostVerifier
        The solver's fitted verifier (``solver_.verifier_``).

    See Also
    --------
    PartialSolver : The strict search; :meth:`PartialSolver.complete` runs
        this one with its stages off.

    Examples
    --------
    >>> import numpy as np
    >>> from sklearn_mocap.datasets import make_synthetic_gait
    >>> from sklearn_mocap.solver import CompletionSolver, PartialSolver
    >>> data = make_synthetic_gait(n_people=3, n_frames_per_person=200, random_state=0)
    >>> solver = PartialSolver(max_occluded=4, n_occlusions=4, n_mining_frames=300, n_climb_passes=0, random_state=0)
    >>> completion = CompletionSolver(solver, relaxed_margin=0.03).fit(data.marker_arrays)
    >>> frame = data.frames[0][np.asarray(data.labels[0]) != 3]  # LTHI occluded
    >>> labels = completion.predict([frame])[0]
    >>> 3 in labels, int((labels >= 0).sum())
    (False, 14)
    """

    #: Parameters newer than its first saved models, with the behaviour those had.
    _parameters_added_later = {"frame_node_budget": None}

    _parameter_constraints: dict = {
        "solver": [None, HasMethods(["fit", "search"])],
        "max_solutions": [None, Interval(numbers.Integral, 2, None, closed="left")],
        "node_budget": [None, Interval(numbers.Integral, 1, None, closed="left")],
        "forward_fallback": ["boolean"],
        "forward_node_budget": [None, Interval(numbers.Integral, 1, None, closed="left")],
        "tie_break_margin": [None, Interval(numbers.Real, 0, None, closed="left"), "array-like"],
        "occlusion_tie_break_margin": [None, Interval(numbers.Real, 0, None, closed="left"), "array-like"],
        "relaxed_margin": [None, Interval(numbers.Real, 0, None, closed="neither")],
        "relaxed_outlier_margin": [None, Interval(numbers.Real, 0, None, closed="neither")],
        "frame_node_budget": [None, Interval(numbers.Integral, 1, None, closed="left")],
        "n_jobs": [None, numbers.Integral],
    }

    def __init__(
        self,
        solver=None,
        *,
        max_solutions=None,
        node_budget=None,
        forward_fallback=False,
        forward_node_budget=None,
        tie_break_margin=None,
        occlusion_tie_break_margin=None,
        relaxed_margin=None,
        relaxed_outlier_margin=None,
        frame_node_budget=None,
        n_jobs=None,
    ):
        self.solver = solver
        self.max_solutions = max_solutions
        self.node_budget = node_budget
        self.forward_fallback = forward_fallback
        self.forward_node_budget = forward_node_budget
        self.tie_break_margin = tie_break_margin
        self.occlusion_tie_break_margin = occlusion_tie_break_margin
        self.relaxed_margin = relaxed_margin
        self.relaxed_outlier_margin = relaxed_outlier_margin
        self.frame_node_budget = frame_node_budget
        self.n_jobs = n_jobs

    @classmethod
    def _around(cls, solver, **stages):
        """A CompletionSolver over an already fitted ``solver`` (what :meth:`PartialSolver.complete` runs)."""
        completion = cls(solver=solver, n_jobs=solver.n_jobs, **stages)
        completion._set_solver(solver)
        return completion

    def _set_solver(self, solver):
        self.solver_ = solver
        self.model_, self.subset_, self.verifier_ = solver.model_, solver.subset_, solver.verifier_
        return self

    @_fit_context(prefer_skip_nested_validation=False)
    def fit(self, X, y=None, groups=None, clutter=None):
        """Fit a clone of ``solver`` (see :meth:`PartialSolver.fit`, whose arguments these are).

        Parameters
        ----------
        X : ndarray of shape (n_frames, n_markers, 3)
        y : None
        groups : array-like of shape (n_frames,), default=None
        clutter : sequence of array-like of shape (k_i, 3), default=None

        Returns
        -------
        self : CompletionSolver
        """
        template = _default_solver() if self.solver is None else self.solver
        solver = clone(template).set_params(n_jobs=self.n_jobs)
        # Its stages print where a caller's verbose opened a progress context (MarkerLabeler.fit's).
        return self._set_solver(solver.fit(X, groups=groups, clutter=clutter))

    def _search_budget(self):
        """Nodes the first search tries per frame: ``node_budget``, or the solver's."""
        return int(self.solver_.node_budget if self.node_budget is None else self.node_budget)

    def _complete_csr(self, points, offsets, mask, fixed, max_solutions=None, node_budget=None, max_occluded=None,
                      forward_fallback=None, tie_break=True, relax=True):
        """The completion search over CSR frames: its stages, in the order a frame passes them.

        ``max_solutions``, ``node_budget``, ``forward_fallback`` override the
        parameters; ``max_occluded`` (default the solver's) bounds the markers
        a labeling may declare occluded; ``tie_break=False`` and
        ``relax=False`` leave out the tie breaks and the relaxed search.
        """
        solver, v = self.solver_, self.verifier_
        if forward_fallback is None:
            forward_fallback = self.forward_fallback
        limit = max(int(solver.max_occluded), 0) if max_occluded is None else int(max_occluded)
        fixed = np.ascontiguousarray(fixed, dtype=np.int64)
        budget = self._search_budget() if node_budget is None else int(node_budget)
        forward_budget = budget if self.forward_node_budget is None else int(self.forward_node_budget)
        if max_solutions is None:
            max_solutions = solver.max_solutions if self.max_solutions is None else self.max_solutions
        n_solutions = int(max_solutions)
        tie_breaks = (self.tie_break_margin, self.occlusion_tie_break_margin) if tie_break else None
        n_frames = len(offsets) - 1
        frame_budget = self.frame_node_budget
        if frame_budget is not None:
            budget = min(budget, int(frame_budget))
            # A frame the first search gave up spent budget + 1 nodes; the fallback gets what is left.
            forward_budget = min(forward_budget, int(frame_budget) - budget - 1)
        with numba_threads(self.n_jobs):
            # 1. The occlusion-tolerant search, in the order climbed for each kind of frame.
            found = first_search(solver, points, offsets, mask, fixed, limit, budget, n_solutions)
            labels, best, n_best, solutions, nodes, status = found
            # 2. The frames it gave up, searched again with forward checking.
            redo = np.flatnonzero(status == SEARCH_BUDGET_EXCEEDED) if forward_fallback else np.empty(0, dtype=int)
            if redo.size and forward_budget >= 1:
                forward_search(solver, points, offsets, mask, fixed, found, redo, limit, forward_budget, n_solutions)
            # 3. Ties among the best labelings, decided by fit or by how typical they are.
            tie_broken = np.zeros(n_frames, dtype=np.bool_)
            if tie_breaks is not None:
                labels, tie_broken = break_ties(
                    solver, points, offsets, mask, fixed, labels, n_best, solutions, status == SEARCH_DONE,
                    v.feature_lower_, v.feature_upper_, *tie_breaks,
                )
            # 4. What is left open, searched again with wider intervals.
            relaxed = np.zeros(n_frames, dtype=np.bool_)
            if relax and self.relaxed_margin is not None:
                labels, relaxed = relaxed_search(
                    solver, points, offsets, mask, labels, status == SEARCH_DONE, limit,
                    frame_budgets(frame_budget, nodes, budget), n_solutions,
                    self.relaxed_margin, self.relaxed_outlier_margin, tie_breaks,
                )
        return CompletionResult(
            labels, best, n_best, solutions, nodes, status == SEARCH_BUDGET_EXCEEDED, status == SEARCH_FIXED_REJECTED,
            tie_broken, relaxed,
        )

    def _search_by_frame_kind(self, kernel, points, offsets, mask, fixed, search, *args):
        """``kernel`` over CSR frames, each in the order the solver climbed for its kind (see :mod:`._stages`)."""
        return _search_by_frame_kind(self.solver_, kernel, points, offsets, mask, fixed, search, *args)

    def _point_labels(self, labels, offsets):
        """Flat per-point full-model labels from per-frame marker -> point rows (``-1`` for none)."""
        return point_labels(self.solver_, labels, offsets)

    def _fixed_state(self, given, offsets):
        """The search's start from flat given labels: the free points and, per frame, each fixed marker's point."""
        return fixed_state(self.solver_, given, offsets)

    def complete(self, frames, fixed=None, max_occluded=None):
        """Occlusion-tolerant search: the largest accepted labelings, and what they agree on.

        Every marker of the subset gets a point or is declared occluded; a
        weak classifier is checked once all of its markers have points. The
        labelings with the most markers (at least three) that pass every
        such check are the best ones, and a marker is labeled where all of
        them give it the same point, or where a tie break decides (see
        ``tie_break_margin``, ``occlusion_tie_break_margin``). ``fixed``
        labels are kept: their markers keep their points and no other
        marker takes those points. With ``relaxed_margin``, the markers and
        points left open are searched once more with wider intervals.

        Parameters
        ----------
        frames : list of array-like of shape (n_points, 3) or padded 3-D array
        fixed : list of array-like of shape (n_points,), optional
            Labels already given (full-model indices, ``-1`` for none), e.g.
            by an ensemble. Labels of markers outside the subset are ignored,
            and their points are not searched.
        max_occluded : int, optional
            Markers a labeling may declare occluded (default ``max_occluded``
            of the solver, or the whole subset if that is 0).

        Returns
        -------
        labels : list of ndarray of shape (n_points,)
            Full-model marker index of every point, ``-1`` for points left
            unlabeled. A frame given up at the node budget, or whose fixed
            labels fail a check among themselves, keeps its fixed labels.
        """
        check_is_fitted(self)
        solver = self.solver_
        frames, padding = check_frames(frames, return_mask=True)
        points, offsets = frames_to_csr(frames, check=False)
        if max_occluded is None:
            max_occluded = solver.max_occluded if solver.max_occluded > 0 else self.subset_.size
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
        return [flat[offsets[i] : offsets[i + 1]].copy() for i in range(len(frames))]

    def predict(self, frames):
        """The labels of :meth:`complete` with nothing fixed, one array per frame (``-1``: unlabeled)."""
        return self.complete(frames)

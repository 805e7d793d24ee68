"""MarkerLabeler: the transformer users call, from raw clouds to labeled markers.

It chains what the other modules build: a
:class:`~sklearn_mocap.ensemble.PartialSolverEnsembleSearch` (the paper's
method, Sec. 4), whose partial solvers label every frame through the
labeling matrix, and a *completion* pass (beyond the paper): an
occlusion-tolerant search over the model's full verifier
(:class:`~sklearn_mocap.solver.CompletionSolver`) that labels every frame on
its own. By default its labels are the answer (``completion_mode="alone"``;
see :ref:`design_decisions` for why not ``"merge"`` or ``"fixed"``). The
ensemble gives the confidence evidence, and with ``complete=False`` it is the
answer (the paper's method).
"""

from __future__ import annotations

import copy
import numbers
import time
import warnings

import numpy as np
from joblib import effective_n_jobs
from sklearn.base import BaseEstimator, TransformerMixin, _fit_context, clone
from sklearn.utils import check_random_state
from sklearn.utils._param_validation import HasMethods, Interval, StrOptions
from sklearn.utils.parallel import Parallel, delayed
from sklearn.utils.validation import check_is_fitted

from ._bounds import body_radius, prune_frames, restore_labels
from .ensemble import GeneticSearch, GreedyBottomUp, GreedyTopDown, PartialSolverEnsembleSearch
from .ensemble._integration import resolve_proposals
from .ensemble._search import per_marker_targets
from .ensemble._strategies import STRATEGIES
from .frames import check_frames, check_labels, frames_to_csr, frames_to_markers
from .markers import MarkerModel, get_marker_model
from .metrics import labeling_score
from .sanity import CaptureMismatchWarning, LabelRateWarning, _label_rate_message, check_capture, learn_profile
from .solver import CompletionSolver, PartialSolver
from .utils._persistence import ParametersAddedLaterMixin, VersionStampMixin
from .utils._progress import progress_context
from .verifier import GeometricAdaBoostVerifier

__all__ = ["MarkerLabeler", "tie_break_scale"]

#: Frames per task when labeling goes through ``Parallel`` (results do not depend on it).
_CHUNK_FRAMES = 512
#: Frames per task with ``verbose``: a progress line each (raw clouds of a static trial are searched slowly).
_PROGRESS_CHUNK_FRAMES = 128


def _budgeted_strategy(name):
    """The strategy a name gives the labeler: the ensemble's own, with a candidate budget.

    A couple of hundred candidate subsets each, so that a fit on a dozen
    people stays within minutes on two cores (the strategies' own defaults
    search thousands).
    """
    if name == "greedy-bottom-up":
        return GreedyBottomUp(max_candidates=30)
    if name == "greedy-top-down":
        return GreedyTopDown(max_evaluations=200)
    return GeneticSearch(population_size=20, n_generations=8)


# The default completion solver (``completion_solver=None``). Each value's evidence, the
# numbers and the benchmark that reproduces them: docs/user_guide/design_decisions.rst.

#: Best labelings it keeps per frame (``CompletionSolver.max_solutions``): its tie breaks
#: decide only frames whose best labelings are all stored, and a static trial's cloud,
#: dense with other markers, holds hundreds of them.
_COMPLETION_SOLUTIONS = 512
#: Its tie break between labelings of the same markers (``CompletionSolver.tie_break_margin``):
#: a marker of another set next to a model marker is decided by fit, not left unlabeled,
#: where the best fit wins that marker clearly.
_COMPLETION_TIE_BREAK = 2.0
#: The target hit rate at which the completion pass's tie breaks use the completion
#: solver's own margins (the default ``target_hit_rate``, at which those were chosen):
#: another target scales them (:func:`tie_break_scale`).
_TIE_BREAK_TARGET = 0.9999
#: The sizes of people it also learns from (``PartialSolver.scale_augmentation``):
#: nine training people do not span the sizes of the next ones.
_COMPLETION_SCALES = (0.95, 1.05)
#: The placements of the thigh and tibia markers it also learns from
#: (``PartialSolver.placement_augmentation``): 40 mm down and up the leg. Where
#: a clinician puts them varies more between people than nine people span.
_COMPLETION_PLACEMENTS = (-40.0, 40.0)
#: Its search's node budget (``PartialSolver.node_budget``), a quarter of the
#: solver's default: the frames a search gives up at it are nearly all ones
#: the default budget gives up too, and the forward fallback finishes most of
#: the others.
_COMPLETION_NODE_BUDGET = 50_000
#: Frames the fixed-order search gives up at its node budget are searched
#: again with forward checking (``CompletionSolver.forward_fallback``): frames
#: full of other markers' points, whose markers would go unlabeled.
_COMPLETION_FORWARD_FALLBACK = True
#: Its own node budget (``CompletionSolver.forward_node_budget``): the frames
#: it finishes mostly finish well within it, and the ones it gives up cost most.
_COMPLETION_FORWARD_BUDGET = 20_000
#: Its relaxed search (``CompletionSolver.relaxed_margin``): intervals widened by 3 % of their
#: width on each side; most true labelings of new people that fail a check fail it by less.
_COMPLETION_RELAXED_MARGIN = 0.03
#: Where one check may miss by more (``CompletionSolver.relaxed_outlier_margin``): a tenth of its width;
#: the true labelings of new people that fail by more than 3 % mostly fail one check, by less.
_COMPLETION_RELAXED_OUTLIER_MARGIN = 0.10
#: Its tie break between best labelings of different markers that place every point
#: (``CompletionSolver.occlusion_tie_break_margin``): the most typical labels a marker
#: where every labeling that places it otherwise scores 15 % more.
_COMPLETION_OCCLUSION_TIE_BREAK = 0.15
#: The default of ``max_points``: above the largest raw cloud of gait-mcgill and gait-gea
#: (every real frame is searched whole) and small enough that a frame's search stays cheap.
_MAX_POINTS = 128
#: MarkerLabeler parameters newer than its first saved models, with the behaviour those had
#: (a bound on a frame's points changes no frame of the size those were measured on).
_PARAMETERS_ADDED_LATER = {"completion_mode": "fixed", "max_points": _MAX_POINTS, "capture_checks": "off"}
#: The values of ``capture_checks``.
_CAPTURE_CHECKS = ("drop", "warn", "off")
#: The values of ``completion_mode`` (the command line offers the same).
_COMPLETION_MODES = ("merge", "fixed", "alone")


#: Parameters of the completion stages (CompletionSolver's own); the others are its solver's.
_STAGE_PARAMETERS = frozenset(CompletionSolver().get_params()) - {"solver"}


def _default_completion_solver(n_markers, n_occlusions, **params):
    """The labeler's completion solver template (``completion_solver=None``; see the class docstring).

    ``params`` override or add parameters: those of the completion stages
    (the command line's ``--forward-fallback``) go to the
    :class:`~sklearn_mocap.solver.CompletionSolver`, the others to its
    :class:`~sklearn_mocap.solver.PartialSolver`.
    """
    verifier = GeometricAdaBoostVerifier(
        feature_kinds="all", tolerance=0.5, target_false_acceptance=1e-4, max_features=1200
    )
    solver = dict(
        verifier=verifier, max_occluded=n_markers, n_occlusions=n_occlusions, scale_augmentation=_COMPLETION_SCALES,
        placement_augmentation=_COMPLETION_PLACEMENTS, node_budget=_COMPLETION_NODE_BUDGET,
    )
    stages = dict(
        max_solutions=_COMPLETION_SOLUTIONS, tie_break_margin=_COMPLETION_TIE_BREAK,
        occlusion_tie_break_margin=_COMPLETION_OCCLUSION_TIE_BREAK, forward_fallback=_COMPLETION_FORWARD_FALLBACK,
        forward_node_budget=_COMPLETION_FORWARD_BUDGET, relaxed_margin=_COMPLETION_RELAXED_MARGIN,
        relaxed_outlier_margin=_COMPLETION_RELAXED_OUTLIER_MARGIN,
    )
    for name, value in params.items():
        (stages if name in _STAGE_PARAMETERS else solver)[name] = value
    return CompletionSolver(PartialSolver(**solver), **stages)


def _completion_template(completion_solver):
    """``completion_solver`` as a CompletionSolver template: a PartialSolver is searched with the stages off."""
    if isinstance(completion_solver, PartialSolver):
        return CompletionSolver(clone(completion_solver), n_jobs=completion_solver.n_jobs)
    return clone(completion_solver)


def _complete(completion, frames, given, mode):
    """The completion pass over the ensemble's labels ``given``; returns the labels of every point.

    ``mode="merge"``: the completion solver labels every frame on its own
    and its labels join the ensemble's in the labeling matrix
    (:func:`_merge`). ``mode="alone"``: the same search, and its labels are
    the answer (``given`` is not read). ``mode="fixed"``: the ensemble's
    labels stay fixed and only the points still unlabeled are searched; a
    frame whose fixed labels the verifier rejects is searched from scratch.
    """
    points, offsets = frames_to_csr(frames, check=False)
    n = completion.subset_.size
    flat_given = np.concatenate(given) if given else np.empty(0, dtype=np.int64)  # None: "alone" reads none
    # "merge" and "alone" search from no label (nothing fixed, no frame rejected for its fixed labels).
    start = flat_given if mode == "fixed" else np.full(len(points), -1, dtype=np.int64)
    mask, local = completion._fixed_state(start, offsets)
    result = completion._complete_csr(points, offsets, mask, local, max_occluded=n)
    labels = result.labels
    redo = np.flatnonzero(result.fixed_rejected)
    if redo.size:
        # The ensemble's labels of these frames contradict the full model: trust neither, search again.
        sub_frames = [frames[i] for i in redo]
        sub_points, sub_offsets = frames_to_csr(sub_frames, check=False)
        again = completion._complete_csr(
            sub_points, sub_offsets, np.ones(len(sub_points), dtype=np.bool_), np.full((redo.size, n), -1),
            max_occluded=n,
        )
        labels = labels.copy()
        labels[redo] = again.labels
    flat = completion._point_labels(labels, offsets)
    if mode == "merge":
        flat = _merge(offsets, flat_given, flat, completion.model_.n_markers)
    return [flat[offsets[i] : offsets[i + 1]] for i in range(len(frames))]


def _merge(offsets, ensemble_labels, completion_labels, n_markers):
    """Flat labels of two labelings of the same CSR frames, merged by the labeling matrix's rules.

    Each labeling's labels are proposals (Sec. 4.3): a label both give, or
    that one gives and the other leaves open, stands; a marker they put on
    different points, and a point they give different markers, are left
    unlabeled.
    """
    point_frame = np.repeat(np.arange(len(offsets) - 1), np.diff(offsets))
    by_ensemble, by_completion = np.flatnonzero(ensemble_labels >= 0), np.flatnonzero(completion_labels >= 0)
    labels, _, _ = resolve_proposals(
        point_frame,
        np.concatenate([by_ensemble, by_completion]),
        np.concatenate([ensemble_labels[by_ensemble], completion_labels[by_completion]]),
        n_markers,
    )
    return labels


def _fit_completion(solver, arrays, groups, clutter, verbose=0, who="CompletionSolver"):
    """``solver`` fitted on one training set (a helper that ``Parallel`` can send to a worker).

    With ``verbose``, its stages print their progress lines named ``who``
    (in the worker, which writes to the same terminal).
    """
    with progress_context(verbose, who):
        return solver.fit(arrays, groups=groups, clutter=clutter)


def tie_break_scale(target_hit_rate, n_markers):
    """Per marker, the factor by which a target hit rate scales the completion pass's tie-break margins.

    A tie break's score gap (a sum of squared deviations of the checks) is,
    for checks with Gaussian errors, proportional to the log-likelihood ratio
    of the two labelings. The gap that makes the winner right with
    probability ``t`` then grows with the log-odds ``ln(t / (1 - t))``. So the
    factor is the target's log-odds over those of ``_TIE_BREAK_TARGET``: 1 at
    the default target, ``inf`` (no tie decided) at 1, 0 at 0.5 and below.

    Parameters
    ----------
    target_hit_rate : float or array-like of shape (n_markers,)
        One target for every marker, or one per marker.
    n_markers : int
        Markers of the model.

    Returns
    -------
    scale : ndarray of shape (n_markers,)
        What :class:`MarkerLabeler` multiplies each marker's tie-break
        margins by when it labels.

    Examples
    --------
    >>> tie_break_scale([0.99, 0.9999, 1.0], 3).round(3).tolist()
    [0.499, 1.0, inf]
    """
    targets = per_marker_targets(target_hit_rate, n_markers)
    with np.errstate(divide="ignore"):
        log_odds = np.log(targets) - np.log1p(-targets)
    return np.clip(log_odds / np.log(_TIE_BREAK_TARGET / (1 - _TIE_BREAK_TARGET)), 0.0, np.inf)


def _scaled_margin(margin, scale):
    """A tie-break margin times ``scale`` per marker (``inf`` where the scale is, even for a zero margin)."""
    if margin is None:
        return None
    return np.where(np.isinf(scale), np.inf, np.asarray(margin, dtype=float) * scale)


def _label_chunk(ensemble, completion, frames, mode, evidence=True):
    """Labels and their evidence for one chunk of validated frames (``mode``: see :func:`_complete`).

    ``source`` tells, per point, where its label comes from: 0 none, 1 the
    ensemble, 2 the completion pass. Without ``evidence``, a pass ``alone``
    labels the frames without running the ensemble (whose labels it does
    not read; only the evidence of :meth:`MarkerLabeler.predict_confidence`
    needs them), and ``n_agree``, ``best`` and ``source`` are ``None``.
    """
    if completion is not None and mode == "alone" and not evidence:
        return _complete(completion, frames, None, mode), None, None, None
    labels, n_agree, best = ensemble.predict(frames, return_evidence=True)
    source = [np.where(lab >= 0, 1, 0).astype(np.int8) for lab in labels]
    if completion is not None and frames:
        completed = _complete(completion, frames, labels, mode)
        for src, before, after in zip(source, labels, completed):
            # Labels the pass added or changed are its own; ensemble labels it contradicts are gone.
            changed = after != before
            src[changed] = np.where(after[changed] >= 0, 2, 0)
        labels = completed
    return labels, n_agree, best, source


class MarkerLabeler(VersionStampMixin, ParametersAddedLaterMixin, TransformerMixin, BaseEstimator):
    """Label the points of motion-capture frames with the markers of a model.

    ``predict`` labels new frames point by point (``-1``: no marker); ``transform`` gives
    the labeled markers' coordinates as a table (NaN for occluded markers).

    The labels come from a completion pass (:class:`~sklearn_mocap.solver.CompletionSolver`),
    alone or with an ensemble of partial solvers (:class:`~sklearn_mocap.ensemble.PartialSolverEnsembleSearch`),
    or with ``complete=False`` from that ensemble alone (the paper's method). Evidence: :ref:`design_decisions`.

    Parameters
    ----------
    markers : str, sequence of str or MarkerModel, default='helen-hayes'
        The marker model: a known name, marker names, or a model.
    vertical_axis : {'x', 'y', 'z'}, int or None, default='z'
        The capture's vertical axis (``None``: the model's own).
    target_hit_rate : float or array-like of shape (n_markers,), default=0.9999
        Hit rate on held-out people an ensemble solver must reach to be trusted (τ_i); in the
        completion pass, how clearly its ties must be won (:func:`tie_break_scale`).
    strategy : str or BaseSearchStrategy, default='greedy-bottom-up'
        How the ensemble's solvers are searched: ``'greedy-bottom-up'``, ``'greedy-top-down'``,
        ``'genetic'`` (budgeted to fit in minutes), or a strategy of :mod:`sklearn_mocap.ensemble`.
    complete : bool, default=True
        Fit and run the completion pass (``False`` when fitted: the ensemble alone).
    completion_mode : {'alone', 'merge', 'fixed'}, default='alone'
        How the pass meets the ensemble's labels: ``'alone'``, its labels are the answer
        (``predict`` runs no ensemble); ``'merge'``, they join the ensemble's in the labeling
        matrix (Sec. 4.3); ``'fixed'``, the ensemble's stay and the pass labels the rest.
        ``'alone'`` makes fewer wrong labels on new people; settable on a fitted labeler.
    n_occlusions : int, default=4
        Occlusions simulated per frame when hit rates are measured and negatives mined.
    max_solver_size : int or None, default=6
        Largest partial solver of the ensemble.
    verifier : GeometricAdaBoostVerifier or None, default=None
        Template of the ensemble's verifiers (``None``: the ensemble's default).
    completion_solver : CompletionSolver, PartialSolver or None, default=None
        Template of the completion pass over the full model (a PartialSolver: stages off).
        ``None``: every stage and augmentation on, with this module's ``_COMPLETION_*``.
    clutter_negatives : bool, default=True
        Mine the completion solver's hard negatives with each training cloud's
        own non-model points (label ``-1``): the wrong labelings of other sets.
    max_points : int or None, default=128
        Most points of a frame labeling searches, to bound its time and memory: a larger
        frame keeps those nearest its densest body-sized region, the others come back
        unlabeled. Above real gait captures' raw clouds. ``None``: no bound.
    capture_checks : {'drop', 'warn', 'off'}, default='drop'
        Check that a batch looks like the training frames (:meth:`check_capture`): ``'drop'`` warns
        (:class:`~sklearn_mocap.sanity.CaptureMismatchWarning`), leaving it unlabeled; ``'warn'`` keeps the labels.
    random_state : int, RandomState instance or None, default=None
    n_jobs : int or None, default=None
        Parallel fits and chunks of frames in ``predict``; results do not depend on it.
    verbose : int, default=0
        Print progress (fit's stages, the completion solver's included; labeling per 128 frames).

    Attributes
    ----------
    model_ : MarkerModel
    ensemble_ : PartialSolverEnsembleSearch
    completion_ : CompletionSolver or None
        The completion pass (``complete=True``), fitted on every training frame.
    completion_hit_rates_ : ndarray of shape (n_markers,) or None
        Per marker, the share of right labels the pass adds on the ensemble's
        validation people (by a twin fitted without them): its confidence.
    body_radius_, capture_profile_ : float or None, CaptureProfile
        The body's size (the region ``max_points`` keeps); what the capture checks compare with.
    n_features_in_, fit_seconds_ : int, float
        ``3 * n_markers`` (the width of ``transform``'s table), and the fit's time.

    Examples
    --------
    >>> from sklearn_mocap import MarkerLabeler
    >>> from sklearn_mocap.datasets import make_synthetic_gait
    >>> from sklearn_mocap.ensemble import GreedyBottomUp
    >>> from sklearn_mocap.solver import PartialSolver
    >>> data = make_synthetic_gait(n_people=3, n_frames_per_person=100, random_state=0)
    >>> labeler = MarkerLabeler(target_hit_rate=0.9, strategy=GreedyBottomUp(max_candidates=4), max_solver_size=3,
    ...                         completion_solver=PartialSolver(max_occluded=15, n_climb_passes=0), random_state=0)
    >>> labeler = labeler.fit(data.frames, data.labels, groups=data.groups)
    >>> labeler.transform(data.frames[:2]).shape, labeler.get_feature_names_out()[:3].tolist()
    ((2, 45), ['LASI_x', 'LASI_y', 'LASI_z'])
    """

    _parameters_added_later = _PARAMETERS_ADDED_LATER

    _parameter_constraints: dict = {
        "markers": [str, list, tuple, MarkerModel],
        "vertical_axis": [None, StrOptions({"x", "y", "z"}), Interval(numbers.Integral, 0, 2, closed="both")],
        "target_hit_rate": [Interval(numbers.Real, 0, 1, closed="both"), "array-like"],
        "strategy": [StrOptions(set(STRATEGIES)), HasMethods(["search"])],
        "complete": ["boolean"],
        "completion_mode": [StrOptions(set(_COMPLETION_MODES))],
        "n_occlusions": [Interval(numbers.Integral, 0, None, closed="left")],
        "max_solver_size": [None, Interval(numbers.Integral, 2, None, closed="left")],
        "verifier": [None, HasMethods(["fit", "predict"])],
        "completion_solver": [None, HasMethods(["fit", "complete"])],
        "clutter_negatives": ["boolean"],
        "max_points": [None, Interval(numbers.Integral, 1, None, closed="left")],
        "capture_checks": [StrOptions(set(_CAPTURE_CHECKS))],
        "random_state": ["random_state"],
        "n_jobs": [None, numbers.Integral],
        "verbose": ["verbose"],
    }

    def __init__(
        self,
        markers="helen-hayes",
        vertical_axis="z",
        target_hit_rate=0.9999,
        strategy="greedy-bottom-up",
        complete=True,
        completion_mode="alone",
        n_occlusions=4,
        max_solver_size=6,
        verifier=None,
        completion_solver=None,
        clutter_negatives=True,
        max_points=_MAX_POINTS,
        capture_checks="drop",
        random_state=None,
        n_jobs=None,
        verbose=0,
    ):
        self.markers = markers
        self.vertical_axis = vertical_axis
        self.target_hit_rate = target_hit_rate
        self.strategy = strategy
        self.complete = complete
        self.completion_mode = completion_mode
        self.n_occlusions = n_occlusions
        self.max_solver_size = max_solver_size
        self.verifier = verifier
        self.completion_solver = completion_solver
        self.clutter_negatives = clutter_negatives
        self.max_points = max_points
        self.capture_checks = capture_checks
        self.random_state = random_state
        self.n_jobs = n_jobs
        self.verbose = verbose

    @_fit_context(prefer_skip_nested_validation=False)
    def fit(self, X, y, groups=None):
        """Learn the marker model's geometry from labeled frames.

        Parameters
        ----------
        X : list of array-like of shape (n_points, 3) or padded 3-D array
            Labeled frames: every point of each frame (markers of other
            sets and stray points included: with ``clutter_negatives=True``
            they are hard negatives of the completion solver).
        y : list of array-like of shape (n_points,)
            The marker of every point: index into the model or marker name,
            ``-1`` (or ``None``) for a point that is no marker of the model.
        groups : array-like of shape (n_frames,), default=None
            The person of every frame. Hit rates are then measured on people
            the verifiers never saw, which is what a new capture is.

        Returns
        -------
        self : MarkerLabeler
        """
        tic = time.perf_counter()
        model = get_marker_model(self.markers, self.vertical_axis)
        frames, mask = check_frames(X, return_mask=True)
        labels = check_labels(y, frames, model.n_markers, marker_names=model.names, mask=mask)
        arrays, others = frames_to_markers(frames, labels, model.n_markers)
        clutter = others if self.clutter_negatives and any(len(c) for c in others) else None
        rng = check_random_state(self.random_state)
        ensemble_seed, completion_seed = rng.randint(np.iinfo(np.int32).max, size=2)
        self.model_ = model
        self.body_radius_ = body_radius(arrays)
        self.capture_profile_ = learn_profile(frames, arrays, model.axis, groups)
        strategy = _budgeted_strategy(self.strategy) if isinstance(self.strategy, str) else self.strategy
        self.ensemble_ = PartialSolverEnsembleSearch(
            verifier=self.verifier,
            strategy=strategy,
            target_hit_rate=self.target_hit_rate,
            n_occlusions=self.n_occlusions,
            max_solver_size=self.max_solver_size,
            markers=model,
            random_state=ensemble_seed,
            n_jobs=self.n_jobs,
            verbose=self.verbose,
        ).fit(arrays, groups=groups)
        self.completion_ = None
        self.completion_hit_rates_ = None
        if self.complete:
            if self.completion_solver is None:
                template = _default_completion_solver(model.n_markers, self.n_occlusions)
            else:
                template = _completion_template(self.completion_solver)
            template.set_params(solver__markers=model, solver__subset=None, solver__random_state=completion_seed)
            if self.verbose:
                print(f"[MarkerLabeler] fitting the completion solver on all {len(arrays)} frames, and its twin "
                      f"on the ensemble's {len(self.ensemble_.fit_index_)} fitting frames (it measures "
                      "completion_hit_rates_)", flush=True)
            # All training people: the completion solver needs no held-out people of its own,
            # and every person more widens what it accepts of new ones. Its confidence is
            # measured by a twin that never saw the validation people.
            fit_idx = self.ensemble_.fit_index_
            training_sets = [
                (arrays, groups, clutter),
                (
                    arrays[fit_idx],
                    None if groups is None else np.asarray(groups)[fit_idx],
                    None if clutter is None else [clutter[i] for i in fit_idx],
                ),
            ]
            # The two fits are independent: with two workers each runs in its own process on
            # one thread (much of a fit's time is in steps that use one thread anyway).
            n_workers = min(len(training_sets), effective_n_jobs(self.n_jobs))
            inner_jobs = self.n_jobs if n_workers == 1 else 1
            # The twin labels the validation frames once: its search orders are not climbed
            # (the climb only speeds the search up, and it costs more than it saves on one pass).
            twin_template = clone(template).set_params(solver__n_climb_passes=0)
            self.completion_, twin = Parallel(n_jobs=n_workers)(
                delayed(_fit_completion)(clone(each).set_params(n_jobs=inner_jobs), *training, self.verbose, who)
                for training, each, who in zip(training_sets, (template, twin_template), ("CompletionSolver", "twin"))
            )
            if self.verbose:
                print(f"[MarkerLabeler] completion solver fitted ({time.perf_counter() - tic:.0f} s so far); "
                      "measuring its hit rates on the validation frames", flush=True)
            self.completion_.set_params(n_jobs=self.n_jobs)
            self.completion_hit_rates_ = self._measure_completion(twin.set_params(n_jobs=self.n_jobs))
        self.n_features_in_ = 3 * model.n_markers
        self.fit_seconds_ = time.perf_counter() - tic
        if self.verbose:
            print(f"[MarkerLabeler] fitted in {self.fit_seconds_:.0f} s", flush=True)
        return self

    def _measure_completion(self, completion):
        """Per marker, the share of labels ``completion`` adds that are right on the ensemble's validation frames."""
        points, offsets, truth = self.ensemble_._validation
        frames = [points[offsets[i] : offsets[i + 1]] for i in range(len(offsets) - 1)]
        before = self.ensemble_.predict(frames)
        after = _complete(completion, frames, before, self.completion_mode)
        added = np.concatenate(after) if after else np.empty(0, dtype=np.int64)
        was = np.concatenate(before) if before else np.empty(0, dtype=np.int64)
        new = (added >= 0) & (was < 0)
        n = self.model_.n_markers
        total = np.bincount(added[new], minlength=n)
        right = np.bincount(added[new & (added == truth)], minlength=n)
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(total > 0, right / np.maximum(total, 1), np.nan)

    def _label(self, X, evidence=True, checks=True):
        """Labels, and with ``evidence`` their evidence (see :func:`_label_chunk`), of every frame of ``X``.

        With ``checks``, the capture checks of ``capture_checks`` run on the batch.
        """
        check_is_fitted(self)
        given = check_frames(X)
        if not given:
            return [], [], [], []
        # A frame of more than max_points points is searched over the points most likely to be the body's.
        frames, kept = prune_frames(given, self.max_points, getattr(self, "body_radius_", None))
        size = min(_CHUNK_FRAMES, _PROGRESS_CHUNK_FRAMES) if self.verbose else _CHUNK_FRAMES
        chunks = [frames[i : i + size] for i in range(0, len(frames), size)]
        # complete=False on a fitted labeler labels with the ensemble alone (the paper's method).
        completion = self._completion_at_target() if self.complete else None
        tic = time.perf_counter()
        if len(chunks) == 1:
            outputs = [_label_chunk(self.ensemble_, completion, chunks[0], self.completion_mode, evidence)]
        else:
            # As a generator, in order: each chunk's progress line as it is done.
            done = Parallel(n_jobs=self.n_jobs, return_as="generator")(
                delayed(_label_chunk)(self.ensemble_, completion, chunk, self.completion_mode, evidence)
                for chunk in chunks
            )
            outputs, n_done = [], 0
            for output, chunk in zip(done, chunks):
                outputs.append(output)
                n_done += len(chunk)
                if self.verbose and n_done < len(frames):
                    print(f"[MarkerLabeler] labeled {n_done}/{len(frames)} frames "
                          f"({time.perf_counter() - tic:.1f} s)", flush=True)
        if self.verbose:
            print(f"[MarkerLabeler] labeled {len(frames)} frames ({time.perf_counter() - tic:.1f} s)", flush=True)
        # Without evidence, a pass alone returns labels only (None for the rest). Points not searched: unlabeled.
        sizes = [len(frame) for frame in given]
        fills = (-1, 0, np.nan, 0)
        out = [
            None if outputs[0][k] is None
            else restore_labels([row for chunk in outputs for row in chunk[k]], kept, sizes, fill)
            for k, fill in zip(range(4), fills)
        ]
        if checks and self._screen(given, out[0]):
            out = [None if rows is None else [np.full_like(r, fill) for r in rows] for rows, fill in zip(out, fills)]
        return tuple(out)

    def _completion_at_target(self):
        """``completion_`` with its tie-break margins scaled to ``target_hit_rate`` (itself at the default).

        A stricter target needs each tie be won by more, so the pass labels
        fewer markers and makes fewer wrong labels (:func:`tie_break_scale`).
        """
        completion = self.completion_
        scale = tie_break_scale(self.target_hit_rate, self.model_.n_markers)
        if completion is None or np.all(scale == 1.0):
            return completion
        # A shallow copy: the fitted solver is shared, not changed.
        scaled = copy.copy(completion)
        scaled.tie_break_margin = _scaled_margin(completion.tie_break_margin, scale)
        scaled.occlusion_tie_break_margin = _scaled_margin(completion.occlusion_tie_break_margin, scale)
        return scaled

    def _screen(self, frames, labels):
        """Warn where the frames do not look like the training frames; ``True`` when their labels must go."""
        if self.capture_checks == "off" or getattr(self, "capture_profile_", None) is None:
            return False
        report = self.check_capture(frames, labels)
        if report.low_markers:
            # The labels given stay: the markers flagged are missing from many frames, not wrong.
            presence = getattr(self.capture_profile_, "marker_presence", None)
            warnings.warn(_label_rate_message(report, self.model_.names, presence), LabelRateWarning, stacklevel=4)
        if report.ok:
            return False
        action = "their labels are left out" if self.capture_checks == "drop" else "their labels are kept"
        warnings.warn(f"{report} ({action}; capture_checks='{self.capture_checks}')", CaptureMismatchWarning,
                      stacklevel=4)
        return self.capture_checks == "drop"

    def check_capture(self, X, labels=None):
        """How frames compare with the training frames: vertical axis, units and body size.

        Batch-level (medians over the frames, so that ghosts and occlusions
        of single frames do not decide); handedness is not checked (see
        :mod:`sklearn_mocap.sanity`).

        Parameters
        ----------
        X : list of array-like of shape (n_points, 3) or padded 3-D array
        labels : list of ndarray of shape (n_points,), optional
            Their labels (from :meth:`predict`); without them the frames are
            labeled first, with the checks off.

        Returns
        -------
        report : CaptureReport
            Its ``problems`` name what does not look like the training
            frames (empty when all is well); ``str(report)`` says it in one line.
        """
        check_is_fitted(self)
        frames = check_frames(X)
        if labels is None:
            labels = self._label(frames, evidence=False, checks=False)[0]
        arrays, _ = frames_to_markers(frames, labels, self.model_.n_markers)
        return check_capture(self.capture_profile_, frames, arrays)

    def predict(self, X):
        """Label every point of every frame.

        Parameters
        ----------
        X : list of array-like of shape (n_points, 3) or padded 3-D array
            Unlabeled frames; a frame may be empty or hold any number of
            points (ghosts, other marker sets).

        Returns
        -------
        labels : list of ndarray of shape (n_points,)
            Marker index of every point, ``-1`` for points left unlabeled.
            Every input point comes back exactly once, in its order.
        """
        return self._label(X, evidence=False)[0]

    def predict_confidence(self, X):
        """Labels with a confidence per label, from the evidence behind it.

        Parameters
        ----------
        X : list of array-like of shape (n_points, 3) or padded 3-D array

        Returns
        -------
        labels : list of ndarray of shape (n_points,)
            As :meth:`predict`.
        confidence : list of ndarray of shape (n_points,)
            For a label of the ensemble, the best hit rate among the partial
            solvers that proposed it (measured on held-out people); for a
            label of the completion pass, that pass's measured share of
            right labels for the marker; NaN for unlabeled points.
        n_solvers : list of ndarray of shape (n_points,)
            Partial solvers that proposed the label (0 for completed labels
            and unlabeled points).
        """
        labels, n_agree, best, source = self._label(X)
        confidence = []
        for lab, b, src in zip(labels, best, source):
            conf = np.full(lab.shape, np.nan)
            conf[src == 1] = b[src == 1]
            if self.completion_hit_rates_ is not None:
                conf[src == 2] = self.completion_hit_rates_[lab[src == 2]]
            confidence.append(conf)
        n_solvers = [np.where(src == 1, n, 0) for n, src in zip(n_agree, source)]
        return labels, confidence, n_solvers

    def transform(self, X):
        """The labeled markers' coordinates, one row per frame.

        Parameters
        ----------
        X : list of array-like of shape (n_points, 3) or padded 3-D array

        Returns
        -------
        table : ndarray of shape (n_frames, 3 * n_markers)
            ``x, y, z`` of every marker in model order (see
            :meth:`get_feature_names_out`), NaN for markers declared
            occluded. ``set_output(transform="pandas")`` gives a DataFrame.
        """
        frames = check_frames(X)
        labels = self.predict(frames)
        arrays, _ = frames_to_markers(frames, labels, self.model_.n_markers)
        return arrays.reshape(len(frames), 3 * self.model_.n_markers)  # (0, 3 m) for no frame

    def fit_transform(self, X, y=None, groups=None):
        """Fit on labeled frames, then return their labeled table (see :meth:`transform`)."""
        return self.fit(X, y, groups=groups).transform(X)

    def get_feature_names_out(self, input_features=None):
        """Column names of :meth:`transform`: ``LASI_x, LASI_y, LASI_z, ...``.

        Parameters
        ----------
        input_features : None
            Ignored (the columns come from the marker model).

        Returns
        -------
        names : ndarray of str of shape (3 * n_markers,)
        """
        check_is_fitted(self)
        return np.array([f"{name}_{axis}" for name in self.model_.names for axis in "xyz"], dtype=object)

    def score(self, X, y):
        """Labeling F-score on labeled frames (higher is better).

        The harmonic mean of the share of assignments that are right
        (``1 - FA``) and the recall of present markers
        (:func:`~sklearn_mocap.metrics.labeling_score`): labeling nothing
        scores 0, and labeling everything is punished by its wrong
        assignments. For FA, FO or recall alone pass
        ``scoring="false_assignment_rate"`` etc. (see
        :func:`sklearn_mocap.metrics.get_scorer`).

        Parameters
        ----------
        X : list of array-like of shape (n_points, 3) or padded 3-D array
        y : list of array-like of shape (n_points,)
            True labels (indices or marker names, ``-1`` for no marker).

        Returns
        -------
        score : float
        """
        frames, mask = check_frames(X, return_mask=True)
        truth = check_labels(y, frames, self.model_.n_markers, marker_names=self.model_.names, mask=mask)
        return labeling_score(truth, self.predict(frames))

    def __setstate__(self, state):
        # Saved before CompletionSolver existed, the completion solver was a PartialSolver
        # carrying the stages' parameters (kept aside when it loaded): wrap it in one.
        for key in ("completion_solver", "completion_"):
            old = state.get(key)
            if isinstance(old, PartialSolver):
                stages = old.__dict__.pop("_legacy_completion", {})
                wrapped = CompletionSolver(old, n_jobs=old.n_jobs, **stages)
                state[key] = wrapped._set_solver(old) if key == "completion_" else wrapped
        super().__setstate__(state)

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.input_tags.two_d_array = False
        tags.input_tags.three_d_array = True
        tags.target_tags.required = True
        tags.non_deterministic = False
        return tags

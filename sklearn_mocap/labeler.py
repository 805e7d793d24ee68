"""MarkerLabeler: the transformer users call, from raw clouds to labeled markers.

It chains what the other modules build: a
:class:`~sklearn_mocap.ensemble.PartialSolverEnsembleSearch` (the paper's
method, Sec. 4), whose partial solvers label every frame through the
labeling matrix, and a *completion* pass (beyond the paper): an
occlusion-tolerant search over the model's full verifier
(:meth:`~sklearn_mocap.solver.PartialSolver.complete`) that labels every
frame on its own. By default its labels are the answer
(``completion_mode="alone"``; measured better on people not trained on than
joining them with the ensemble's, ``"merge"``, or keeping the ensemble's
fixed, ``"fixed"``). The ensemble gives the confidence evidence, and with
``complete=False`` it is the answer (the paper's method).
"""

from __future__ import annotations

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
from .ensemble._strategies import STRATEGIES
from .frames import check_frames, check_labels, frames_to_csr, frames_to_markers
from .markers import MarkerModel, get_marker_model
from .metrics import labeling_score
from .sanity import CaptureMismatchWarning, check_capture, learn_profile
from .solver import PartialSolver
from .utils._persistence import ParametersAddedLaterMixin, VersionStampMixin
from .verifier import GeometricAdaBoostVerifier

__all__ = ["MarkerLabeler"]

#: Frames per task when labeling goes through ``Parallel`` (results do not depend on it).
_CHUNK_FRAMES = 512


def _budgeted_strategy(name):
    """The strategy a name gives the labeler: the ensemble's own, with a candidate budget.

    About 170-200 candidate subsets each, so that a fit on the 12 gait-mcgill
    people stays within minutes on two cores (the strategies' own defaults
    search thousands).
    """
    if name == "greedy-bottom-up":
        return GreedyBottomUp(max_candidates=30)
    if name == "greedy-top-down":
        return GreedyTopDown(max_evaluations=200)
    return GeneticSearch(population_size=20, n_generations=8)


#: Best labelings the default completion solver keeps per frame, for its tie-break.
_COMPLETION_SOLUTIONS = 64
#: Its tie-break margin (``PartialSolver.tie_break_margin``).
_COMPLETION_TIE_BREAK = 1.0
#: The sizes of people it also learns from (``PartialSolver.scale_augmentation``):
#: nine training people do not span the sizes of the next ones.
_COMPLETION_SCALES = (0.95, 1.05)
#: The placements of the thigh and tibia markers it also learns from
#: (``PartialSolver.placement_augmentation``): 40 mm down and up the leg. Where
#: a clinician puts them varies more between people than nine people span.
_COMPLETION_PLACEMENTS = (-40.0, 40.0)
#: Its search's node budget (``PartialSolver.node_budget``), a quarter of the
#: solver's default. The frames a search of 50,000 nodes gives up are nearly all
#: ones a search of 200,000 gives up too (fold 0's 1,799 raw clouds: 250 and 223),
#: and the forward fallback below finishes most of the 27 others (155 and 152
#: given up by both searches): the same 21,750 right labels, 499 wrong ones
#: instead of 508, 25.9 -> 20.9 s on one core. Every simulated frame of fold 0
#: finishes within it (the same labels).
_COMPLETION_NODE_BUDGET = 50_000
#: Frames the fixed-order search gives up at its node budget are searched
#: again with forward checking (``PartialSolver.forward_fallback``): 8.6 % of
#: the present markers of gait-mcgill raw clouds were in such frames; with the
#: search's climbed orders, 225 of fold 0's 1,799 raw clouds (223 of them the
#: probable mislabel HC040A14's) and none of the other folds'.
_COMPLETION_FORWARD_FALLBACK = True
#: Its own node budget (``PartialSolver.forward_node_budget``): of those 225 it
#: finishes 73 within 20,000 nodes (median 7,990; 48 within 10,000, 5 within
#: 5,000), and the ones it gives up cost most.
_COMPLETION_FORWARD_BUDGET = 20_000
#: Its relaxed search (``PartialSolver.relaxed_margin``): intervals widened by 3 % of their
#: width on each side; most true labelings of new people that fail a check fail it by less.
_COMPLETION_RELAXED_MARGIN = 0.03
#: Where one check may miss by more (``PartialSolver.relaxed_outlier_margin``): a tenth of its width;
#: the true labelings of new people that fail by more than 3 % mostly fail one check, by less.
_COMPLETION_RELAXED_OUTLIER_MARGIN = 0.10
#: Its tie break between best labelings of different markers that place every point
#: (``PartialSolver.occlusion_tie_break_margin``): the most typical wins when the runner-up
#: scores 15 % more (chosen on the peers' 4-occlusion frames of new people, see the class docstring).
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


def _default_completion_solver(n_markers, n_occlusions, **params):
    """The labeler's completion solver template (``completion_solver=None``; see the class docstring).

    ``params`` override or add ``PartialSolver`` parameters (the command
    line's ``--forward-fallback``).
    """
    verifier = GeometricAdaBoostVerifier(
        feature_kinds="all", tolerance=0.5, target_false_acceptance=1e-4, max_features=1200
    )
    defaults = dict(
        verifier=verifier, max_occluded=n_markers, n_occlusions=n_occlusions,
        max_solutions=_COMPLETION_SOLUTIONS, tie_break_margin=_COMPLETION_TIE_BREAK,
        occlusion_tie_break_margin=_COMPLETION_OCCLUSION_TIE_BREAK,
        scale_augmentation=_COMPLETION_SCALES, placement_augmentation=_COMPLETION_PLACEMENTS,
        node_budget=_COMPLETION_NODE_BUDGET, forward_fallback=_COMPLETION_FORWARD_FALLBACK,
        forward_node_budget=_COMPLETION_FORWARD_BUDGET, relaxed_margin=_COMPLETION_RELAXED_MARGIN,
        relaxed_outlier_margin=_COMPLETION_RELAXED_OUTLIER_MARGIN,
    )
    return PartialSolver(**{**defaults, **params})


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


def _fit_completion(solver, arrays, groups, clutter, climb_orders=True):
    """``solver`` fitted on one training set (a helper that ``Parallel`` can send to a worker)."""
    if climb_orders:
        return solver.fit(arrays, groups=groups, clutter=clutter)
    solver._validate_params()
    return solver._fit(arrays, groups, clutter, climb_orders=False)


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

    ``fit`` learns from labeled frames (points and the marker of each
    point); ``predict`` labels new frames, point by point, ``-1`` for a
    point that is no marker; ``transform`` gives the labeled markers'
    coordinates as a table, NaN for markers declared occluded, so that a
    Pipeline can go from raw clouds to any scikit-learn model.

    Labeling runs, with ``complete=True``, a completion pass (see
    :meth:`~sklearn_mocap.solver.PartialSolver.complete`) whose labels are
    the answer or meet those of the ensemble of partial solvers of
    :class:`~sklearn_mocap.ensemble.PartialSolverEnsembleSearch` (its
    proposals merged through the labeling matrix; see ``completion_mode``),
    and with ``complete=False`` that ensemble alone. The pass is a search
    over the full model's verifier, in which a marker gets a point where
    every best labeling the verifier accepts gives it that point; where the
    best labelings label the same markers with different points (a marker
    of another set next to a model marker), the one that fits the
    verifier's intervals best, by a margin, decides (and where they label
    different markers but place every point, the one most typical of the
    training frames); markers it leaves
    unlabeled are searched once more with every interval a little wider (a
    new person's true labeling often fails a check by a hair).

    Parameters
    ----------
    markers : str, sequence of str or MarkerModel, default='helen-hayes'
        The marker model: a known name, marker names, or a model.
    vertical_axis : {'x', 'y', 'z'}, int or None, default='z'
        The capture's vertical axis (``None``: the model's own).
    target_hit_rate : float or array-like of shape (n_markers,), default=0.9999
        Hit rate a partial solver of the ensemble must reach on held-out
        people for its labels of a marker to be trusted (the paper's τ_i;
        see ``completion_mode`` for when the ensemble's labels are read).
    strategy : str or BaseSearchStrategy, default='greedy-bottom-up'
        How the ensemble's partial solvers are searched:
        ``'greedy-bottom-up'`` (``GreedyBottomUp(max_candidates=30)``),
        ``'greedy-top-down'`` (``GreedyTopDown(max_evaluations=200)``),
        ``'genetic'`` (``GeneticSearch(population_size=20, n_generations=8)``),
        budgets that keep a fit within minutes, or a strategy object of
        your own (see :mod:`sklearn_mocap.ensemble`).
    complete : bool, default=True
        Fit and run the completion pass. Setting it to False on a labeler
        fitted with it labels with the ensemble alone (the paper's method).
    completion_mode : {'alone', 'merge', 'fixed'}, default='alone'
        How the completion pass meets the ensemble's labels. ``'alone'``:
        the pass searches every frame on its own and its labels are the
        answer (``predict`` does not run the ensemble;
        ``predict_confidence`` still reports the partial solvers that agree
        with a label). ``'merge'``: the same search, and its labels join the
        ensemble's as one more proposal of the labeling matrix (Sec. 4.3): a
        label that both give, or that one gives and the other leaves open,
        stands; a marker they put on different points and a point they give
        different markers are left unlabeled. ``'fixed'``: the ensemble's
        labels stay fixed and only the points still unlabeled are searched
        (a frame whose fixed labels the full verifier rejects is searched
        from scratch), so that a wrong label of the ensemble is kept and
        the pass labels the rest of the frame around it.
        Measured on gait-mcgill, people not trained on, each fold's labeler
        on the same frames (``benchmarks/results/completion-modes.md``),
        ``'merge'`` -> ``'alone'``: real raw clouds, wrong labels 0.499 ->
        0.435 %, recall 97.48 -> 97.62 %; the paper's 4-occlusion frames
        0.047 -> 0.046 %, 96.83 -> 96.85 %; 4 occlusions and 1 to 3 ghosts
        0.56 / 1.23 / 2.09 -> 0.46 / 0.95 / 1.68 %, recall 87.4 / 85.7 /
        85.0 -> 88.0 / 86.5 / 86.5 %. The pass searches every frame from
        scratch in both modes, so the ensemble's only effect on a merged
        answer is its labels on new people, which are more often wrong than
        the pass's (and a contradiction leaves both unlabeled); ``'fixed'``
        is worse than both (Table 3 frames 0.151 %, raw clouds 0.646 %).
        So with the default the ensemble (``target_hit_rate``, ``strategy``,
        ``max_solver_size``, ``verifier``) shapes ``predict_confidence``'s
        evidence and what ``complete=False`` or the other modes answer, not
        the labels. Only labeling reads it: it can be changed on a fitted
        labeler (``completion_hit_rates_`` stay as measured with the mode of
        the fit). Labelers saved before it existed load with ``'fixed'``.
    n_occlusions : int, default=4
        Occlusions simulated per frame when hit rates are measured and when
        hard negatives are mined.
    max_solver_size : int or None, default=6
        Largest partial solver of the ensemble.
    verifier : GeometricAdaBoostVerifier or None, default=None
        Template of the ensemble's verifiers (``None``: the ensemble's default).
    completion_solver : PartialSolver or None, default=None
        Template of the completion solver, fitted on the full model.
        ``None``: ``PartialSolver(max_occluded=n_markers, max_solutions=64,
        tie_break_margin=1.0, occlusion_tie_break_margin=0.15,
        scale_augmentation=(0.95, 1.05), placement_augmentation=(-40, 40),
        forward_fallback=True, forward_node_budget=20_000,
        relaxed_margin=0.03, relaxed_outlier_margin=0.10)`` with
        ``n_occlusions`` as above and the
        verifier ``GeometricAdaBoostVerifier(feature_kinds='all',
        tolerance=0.5, target_false_acceptance=1e-4, max_features=1200)``.
        The tie-break (see ``tie_break_margin`` of
        :class:`~sklearn_mocap.solver.PartialSolver`), measured on the
        completion pass of gait-mcgill fold 0 (people not trained on,
        ``benchmarks/bench_completion.py``'s frames): raw clouds, recall of
        present markers 84.4 -> 98.4 %, wrong labels 0.06 -> 0.05 %; 4
        occlusions, 93.4 -> 93.5 %, 0.085 -> 0.095 %. Over the 4 folds
        (``benchmarks/results/peers.md``), the whole labeler on raw clouds:
        recall 66.19 -> 73.74 %, FA 0.29 -> 0.30 %. Measured on
        gait-mcgill (4 occlusions per frame, people not trained on, fold 0):
        the completion search alone labels 85 % of the present markers at
        tolerance 0.5 with 0.17 % false assignments, 61 % at tolerance 1.0
        (the wide intervals leave many equally good labelings) and 82 % with
        0.57 % at 0.25 (true labelings start to fail a check).
        The scale augmentation: with intervals from nine people, a new
        person's complete frames failed at least one check in 32 to 66 % of
        frames per fold, most of it whole people taller or smaller than
        every training one (HC038A, thigh 498 mm against at most 413 in
        training). Trained also on copies scaled by 0.95 and 1.05, over the
        4 folds (the peers' frozen frames, 300 per fold with 4 occlusions,
        800 raw clouds): 4 occlusions recall 85.40 -> 89.69 %, FA 0.74 ->
        0.35 %; raw clouds recall 73.74 -> 83.46 %, FA 0.30 -> 0.41 %
        (factors 0.9 and 1.1: 91.22 % / 0.31 % and 77.99 % / 0.42 %;
        0.85 and 1.15: 89.82 / 0.28 and 80.98 / 0.49). Widening every
        interval instead (``tolerance``) accepts more wrong labelings than
        new people. The forward fallback: 8.6 % of the present markers of
        those raw clouds were in frames the search gave up at its node
        budget; searched again, recall 83.46 -> 87.92 % (see
        ``forward_fallback`` of :class:`~sklearn_mocap.solver.PartialSolver`);
        the second search's own budget of 20,000 nodes (the first's is
        200,000), with ``completion_mode='merge'``: recall 87.96 -> 87.73 %,
        wrong labels 0.786 -> 0.503 % (all of the change in fold 0, mostly
        the probable mislabel HC040A14's frames), raw clouds faster (a third
        over the 4 folds; fold 0's people on one core, ``speed.md``: 34 ->
        65 frames/s). The relaxed search (``relaxed_margin=0.03``, see
        :class:`~sklearn_mocap.solver.PartialSolver`): a new person's true
        labeling that fails a check by a hair had the markers of that check
        left unlabeled; searched again with every interval 3 % wider, raw
        clouds recall 87.73 -> 91.33 %, wrong labels 0.50 -> 0.59 % (without
        HC040A14's frames 90.34 -> 94.05 %, 0.13 -> 0.16 %), 4 occlusions
        89.77 -> 91.92 %, 0.110 -> 0.115 %; the paper's Table 3 frames FO
        22.75 -> 19.01 %, FA 0.20 -> 0.25 % (``benchmarks/results/paper.md``).
        The relaxed search's outlier (``relaxed_outlier_margin=0.10``): most
        of the true labelings it still missed fail a single check, by 4 to
        10 % of its width (HC031A: one ratio of the right leg's markers in
        every such frame); with one check of a labeling allowed to miss by
        a tenth of its width, measured the same way: raw clouds recall
        91.33 -> 94.37 % (without HC040A14's frames 94.05 -> 96.78 %,
        wrong labels 0.165 -> 0.118 %), 4 occlusions 91.92 -> 93.06 %,
        0.115 -> 0.114 %. The tie break between labelings of different
        markers (``occlusion_tie_break_margin=0.2``): of the 4-occlusion
        frames' misses, half were best labelings that tie, one declaring
        occluded a marker that another labels; where they place every
        point, the one most typical of the training frames decides if the
        next scores 20 % more: measured the same way, 4 occlusions recall
        93.06 -> 95.05 %, wrong labels 14 -> 17 (0.114 -> 0.135 %); raw
        clouds unchanged (their ties leave points over; deciding those
        anyway added 33 wrong labels in fold 0 and no right one).
        The placement augmentation (``placement_augmentation=(-40, 40)``,
        see :class:`~sklearn_mocap.solver.PartialSolver`): of the 605 wrong
        labels on the paper's Table 3 frames (4 occlusions, 19,653 frames of
        people not trained on), 522 were three people's whose thigh or
        tibia markers sit where no training person's did (HC055A 312,
        HC039A 109, HC040A 101); trained also on copies with those markers
        40 mm lower and higher: 74 wrong labels, recall 94.97 -> 95.56 %
        (HC055A 79.27 -> 96.02 %); with it the tie break between labelings
        of different markers at 0.15 instead of 0.2 (chosen on the peers'
        frames): Table 3 FA 0.29 -> 0.07 %, FO 11.93 -> 9.26 %, recall
        94.97 -> 96.29 % (``benchmarks/results/paper.md``); raw clouds
        recall 94.37 -> 97.25 %, FA 0.86 -> 0.51 % (without HC040A14's
        frames 99.26 %, 0.10 %); 4 occlusions with 3 ghosts recall 88.53 ->
        83.23 %, FA 1.60 -> 2.27 % (``benchmarks/results/peers.md``). It
        makes the fit about 1.5 times longer.
    clutter_negatives : bool, default=True
        When the training frames hold points that are no marker of the
        model (label ``-1``: the lab's other marker sets, fragments), the
        completion solver's hard-negative mining searches every training
        cloud with its own such points (the 8 nearest to its markers), so
        that it learns to reject the wrong labelings they offer on real
        captures. Training frames without such points, or ``False``: the
        mining sees the markers and simulated ghosts only.
    max_points : int or None, default=128
        The most points of a frame that labeling searches, so that a frame's
        time and memory are bounded whatever it holds. A frame with more is
        searched over the ``max_points`` points nearest the centre of its
        densest body-sized region, and its other points come back unlabeled.
        The default is above the raw clouds of real gait captures (full-body
        and foot marker sets among them), which are searched whole. ``None``:
        no bound.
    capture_checks : {'drop', 'warn', 'off'}, default='drop'
        Whether ``predict`` checks that a batch of frames looks like the
        training frames (vertical axis, units, body size; see
        :meth:`check_capture`): ``'drop'`` warns with a
        :class:`~sklearn_mocap.sanity.CaptureMismatchWarning` and leaves the
        batch's labels out where a check fails (rather than confidently
        wrong), ``'warn'`` warns and keeps them, ``'off'`` does not check. The
        checks read the whole batch, so a batch of a few frames is not checked.
    random_state : int, RandomState instance or None, default=None
    n_jobs : int or None, default=None
        Parallel candidate evaluation in ``fit``, the completion solver and
        its twin (which measures its confidence) fitted side by side, and
        chunks of frames in ``predict``/``transform`` (scikit-learn's
        ``Parallel``: a ``joblib.parallel_backend('dask')`` spreads them over
        a cluster). Results do not depend on it.
    verbose : int, default=0
        Progress of the fit (the ensemble search prints its rounds).

    Attributes
    ----------
    model_ : MarkerModel
    ensemble_ : PartialSolverEnsembleSearch
    completion_ : PartialSolver or None
        The completion solver (``complete=True``), fitted on all training
        frames. Measured on gait-mcgill (4 person-grouped folds x 3 seeds,
        2,000 frames with 4 occlusions and 500 raw clouds of held-out people
        per fold): fitted on a fold's 9 training people instead of the
        ensemble's 6 fit people, FA falls from 0.90 to 0.58 % and recall
        rises from 81.2 to 85.1 % with 4 occlusions; on raw clouds FA falls
        from 0.34 to 0.12 % and recall rises from 62.0 to 75.2 % (from 25 to
        85 % on the fold whose fit people were least like its test people,
        while two folds lose 4-7 points).
    completion_hit_rates_ : ndarray of shape (n_markers,) or None
        Per marker, the share of the labels the completion pass adds that
        are right on the ensemble's validation frames (other people), the
        confidence of a completed label. Measured with a twin of the
        completion solver fitted on the ensemble's fit people only, so that
        the validation people are new to it: a conservative estimate for
        ``completion_``, which has seen more people.
    n_features_in_ : int
        ``3 * n_markers``: the width of the table ``transform`` returns.
    body_radius_ : float or None
        The body's size in the training frames (median over frames of the
        model markers' largest distance from their centroid): the size of
        the region ``max_points`` keeps points around.
    capture_profile_ : CaptureProfile
        The training frames' geometry the capture checks compare with
        (:class:`~sklearn_mocap.sanity.CaptureProfile`).
    fit_seconds_ : float

    Examples
    --------
    >>> from sklearn_mocap import MarkerLabeler
    >>> from sklearn_mocap.datasets import make_synthetic_gait
    >>> from sklearn_mocap.ensemble import GreedyBottomUp
    >>> data = make_synthetic_gait(n_people=4, n_frames_per_person=100, random_state=0)
    >>> labeler = MarkerLabeler(target_hit_rate=0.9, strategy=GreedyBottomUp(max_candidates=8),
    ...                         max_solver_size=4, random_state=0)
    >>> labeler = labeler.fit(data.frames, data.labels, groups=data.groups)
    >>> table = labeler.transform(data.frames[:2])
    >>> table.shape, labeler.get_feature_names_out()[:3].tolist()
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
                template = clone(self.completion_solver)
            template.set_params(markers=model, subset=None, random_state=completion_seed)
            if self.verbose:
                print(f"[MarkerLabeler] fitting the completion solver on all {len(arrays)} frames")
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
            # (the climb only speeds the search up; on gait-mcgill it costs ~24 s of a thread).
            self.completion_, twin = Parallel(n_jobs=n_workers)(
                delayed(_fit_completion)(clone(template).set_params(n_jobs=inner_jobs), *training, climb)
                for training, climb in zip(training_sets, (True, False))
            )
            self.completion_.set_params(n_jobs=self.n_jobs)
            self.completion_hit_rates_ = self._measure_completion(twin.set_params(n_jobs=self.n_jobs))
        self.n_features_in_ = 3 * model.n_markers
        self.fit_seconds_ = time.perf_counter() - tic
        if self.verbose:
            print(f"[MarkerLabeler] fitted in {self.fit_seconds_:.0f} s")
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
        chunks = [frames[i : i + _CHUNK_FRAMES] for i in range(0, len(frames), _CHUNK_FRAMES)]
        # complete=False on a fitted labeler labels with the ensemble alone (the paper's method).
        completion = self.completion_ if self.complete else None
        if len(chunks) == 1:
            outputs = [_label_chunk(self.ensemble_, completion, chunks[0], self.completion_mode, evidence)]
        else:
            outputs = Parallel(n_jobs=self.n_jobs)(
                delayed(_label_chunk)(self.ensemble_, completion, chunk, self.completion_mode, evidence)
                for chunk in chunks
            )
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

    def _screen(self, frames, labels):
        """Warn where the frames do not look like the training frames; ``True`` when their labels must go."""
        if self.capture_checks == "off" or getattr(self, "capture_profile_", None) is None:
            return False
        report = self.check_capture(frames, labels)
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

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.input_tags.two_d_array = False
        tags.input_tags.three_d_array = True
        tags.target_tags.required = True
        tags.non_deterministic = False
        return tags

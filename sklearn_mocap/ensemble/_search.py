"""PartialSolverEnsembleSearch: find partial solvers that label through occlusions (paper Sec. 4)."""

from __future__ import annotations

import numbers
import time
import warnings
import zlib

import numpy as np
import pandas as pd
from sklearn.base import BaseEstimator, _fit_context, clone
from sklearn.model_selection import GroupShuffleSplit, ShuffleSplit
from sklearn.utils import check_random_state
from sklearn.utils._param_validation import HasMethods, Interval, StrOptions
from sklearn.utils.parallel import Parallel, delayed
from sklearn.utils.validation import check_is_fitted

from ..frames import check_frames, check_marker_arrays, frames_to_csr
from ..markers import MarkerModel, get_marker_model
from ..metrics import labeling_report
from ..simulation import simulate_frames
from ..solver import PartialSolver
from ..solver._augmentation import _mining_frames
from ..verifier import GeometricAdaBoostVerifier, make_verifier_table
from ._integration import resolve_proposals
from ._strategies import STRATEGIES, CandidateResult

__all__ = ["PartialSolverEnsembleSearch"]

#: Interval tolerance of the default verifier template (see the class docstring).
_DEFAULT_TOLERANCE = 0.3


def _subset_seed(base_seed: int, subset) -> int:
    """A seed that depends on the subset only: results do not depend on evaluation order or n_jobs."""
    return int((base_seed + zlib.crc32(bytes(np.asarray(subset, dtype=np.uint8)))) % (2**31 - 1))


def _evaluate_subset(evidence, template, solver_params, subset, seed, mining, validation, targets, min_answers):
    """Fit a partial solver over ``subset`` from the shared evidence and measure its hit rates."""
    n_markers = evidence.model.n_markers
    hit_rates = np.full(n_markers, np.nan)
    start = time.perf_counter()
    solver = None
    answer_rate = 0.0
    if len(subset) >= 2:
        solver = PartialSolver(verifier=template, markers=evidence.model, subset=list(subset), **solver_params)
        with warnings.catch_warnings():
            # A candidate whose verifier cannot reach its target is the normal case
            # of a search; its hit rates say so, a warning per candidate would not.
            warnings.simplefilter("ignore", UserWarning)
            solver._fit_from_evidence(evidence, template, seed, mining)
        if solver.verifier_.feature_kinds_.size:
            points, offsets, truth = validation
            labels = solver._labels_csr(points, offsets, np.ones(len(points), dtype=np.bool_))
            rates = solver._hit_rates_of_labels(labels, offsets, truth, min_answers)
            solver.hit_rates_ = rates
            hit_rates[list(subset)] = rates
            answer_rate = solver.answer_rate_
        else:
            solver.hit_rates_ = np.full(len(subset), np.nan)
            solver.answer_rate_ = 0.0
            solver.n_answers_ = 0
    meets = np.zeros(n_markers, dtype=bool)
    inside = np.isfinite(hit_rates)
    meets[inside] = hit_rates[inside] >= targets[inside]
    result = CandidateResult(tuple(subset), hit_rates, meets, float(answer_rate))
    return result, solver, time.perf_counter() - start


def per_marker_targets(target_hit_rate, n_markers):
    """``target_hit_rate`` (one number, or one per marker) as ``n_markers`` floats in [0, 1]; a clear error otherwise."""
    targets = np.asarray(target_hit_rate, dtype=np.float64)
    if targets.ndim == 0:
        targets = np.full(n_markers, float(targets))
    if targets.shape != (n_markers,):
        raise ValueError(
            f"target_hit_rate has {targets.size} values; the marker model has {n_markers} markers (give one "
            f"number or one per marker); got shape {targets.shape}."
        )
    if np.any((targets < 0) | (targets > 1)):
        raise ValueError("target_hit_rate must lie in [0, 1].")
    return targets


class PartialSolverEnsembleSearch(BaseEstimator):
    """Search for an ensemble of partial solvers that covers the marker model (paper Sec. 4).

    ``fit`` splits the labeled frames by person into a part that fits the
    verifiers and a part that measures hit rates, computes the full model's
    features, intervals and negatives once, and lets a search strategy
    propose marker subsets, each fitted from that shared work and measured
    on the held-out people with simulated occlusions. ``predict`` runs every
    solver on every frame and resolves their proposals through the labeling
    matrix.

    Parameters
    ----------
    verifier : GeometricAdaBoostVerifier or None, default=None
        Template cloned for every candidate subset (``markers`` and
        ``random_state`` set per subset). ``None``:
        ``GeometricAdaBoostVerifier(tolerance=0.3)``, since small solvers
        need tighter intervals than the full model's verifier (see
        :ref:`design_decisions`).
    strategy : {'greedy-bottom-up', 'greedy-top-down', 'genetic'} or BaseSearchStrategy, default='greedy-bottom-up'
        How candidate subsets are proposed (Algorithm 1, Algorithm 2 or the
        genetic algorithm), or a strategy object of your own.
    target_hit_rate : float or array-like of shape (n_markers,), default=0.9999
        Target τ_i: a solver's marker is trusted (proposed) when its hit rate reaches it.
    n_occlusions : int, default=4
        Validation frames get 0 to ``n_occlusions`` markers removed, so that
        solvers of every size meet frames they can answer and frames where
        one of their markers is missing.
    validation_size : float in (0, 1), default=0.25
        Share of people (of frames, without ``groups``) held out for hit rates.
    max_solver_size : int or None, default=6
        Largest subset a strategy may propose (``None``: the whole model).
    markers : str, sequence of str or MarkerModel, default='helen-hayes'
    vertical_axis : {'x', 'y', 'z'}, int or None, default=None
    n_negatives, n_mining_rounds : int, default=4, 3
        Permuted labelings per training frame, and rounds of hard-negative
        mining (see :class:`~sklearn_mocap.solver.PartialSolver`).
    n_mining_frames : int, default=300
        Training frames (0 to ``n_occlusions`` markers removed) mined per round.
    min_answers : int, default=20
        A candidate answering fewer validation frames is not trusted.
    max_validation_frames : int, default=2000
        Validation frames drawn from the held-out people.
    node_budget, min_score : int, float, default=20_000, 1.0
        Of every :class:`~sklearn_mocap.solver.PartialSolver`.
    random_state : int, RandomState instance or None, default=None
    n_jobs : int or None, default=None
        Candidates evaluated in parallel (scikit-learn's ``Parallel``); seeds
        are fixed per subset first, so results do not depend on it.
    verbose : int, default=0
        1 prints every search round, 2 also every candidate.

    Attributes
    ----------
    model_ : MarkerModel
    targets_ : ndarray of shape (n_markers,)
    solvers_ : list of PartialSolver
        The ensemble; ``trusted_`` of each: its markers that reach the target.
    coverage_ : pandas.DataFrame
        Per marker: solvers trusting it, their best hit rate, and the
        ensemble's recall, FA and FO on the validation frames.
    search_history_ : pandas.DataFrame
        Every evaluated candidate (``n_candidates_`` of them): subset, hit
        rates, answer rate, whether it met the target, times.
    fit_index_, validation_index_ : ndarray of int
        Frames of ``X`` that fitted the verifiers and that measured the hit
        rates (other people, with ``groups``).

    Examples
    --------
    >>> from sklearn_mocap.datasets import make_synthetic_gait
    >>> from sklearn_mocap.ensemble import GreedyBottomUp, PartialSolverEnsembleSearch
    >>> data = make_synthetic_gait(n_people=4, n_frames_per_person=100, random_state=0)
    >>> search = PartialSolverEnsembleSearch(
    ...     strategy=GreedyBottomUp(max_candidates=10), target_hit_rate=0.9, max_solver_size=4,
    ...     n_mining_rounds=1, n_mining_frames=100, max_validation_frames=200, random_state=0)
    >>> search = search.fit(data.marker_arrays, groups=data.groups)
    >>> labels = search.predict(data.frames[:3])
    >>> len(labels), labels[0].shape == (15,)
    (3, True)
    """

    _parameter_constraints: dict = {
        "verifier": [None, HasMethods(["fit", "predict"])],
        "strategy": [StrOptions(set(STRATEGIES)), HasMethods(["search"])],
        "target_hit_rate": [Interval(numbers.Real, 0, 1, closed="both"), "array-like"],
        "n_occlusions": [Interval(numbers.Integral, 0, None, closed="left")],
        "validation_size": [Interval(numbers.Real, 0, 1, closed="neither")],
        "max_solver_size": [None, Interval(numbers.Integral, 2, None, closed="left")],
        "markers": [str, list, tuple, MarkerModel],
        "vertical_axis": [None, str, Interval(numbers.Integral, 0, 2, closed="both")],
        "n_negatives": [Interval(numbers.Integral, 1, None, closed="left")],
        "n_mining_rounds": [Interval(numbers.Integral, 0, None, closed="left")],
        "n_mining_frames": [Interval(numbers.Integral, 1, None, closed="left")],
        "min_answers": [Interval(numbers.Integral, 1, None, closed="left")],
        "max_validation_frames": [Interval(numbers.Integral, 1, None, closed="left")],
        "node_budget": [Interval(numbers.Integral, 1, None, closed="left")],
        "min_score": [Interval(numbers.Real, 0, 1, closed="right")],
        "random_state": ["random_state"],
        "n_jobs": [None, numbers.Integral],
        "verbose": ["verbose"],
    }

    def __init__(
        self,
        verifier=None,
        strategy="greedy-bottom-up",
        target_hit_rate=0.9999,
        n_occlusions=4,
        validation_size=0.25,
        max_solver_size=6,
        markers="helen-hayes",
        vertical_axis=None,
        n_negatives=4,
        n_mining_rounds=3,
        n_mining_frames=300,
        min_answers=20,
        max_validation_frames=2000,
        node_budget=20_000,
        min_score=1.0,
        random_state=None,
        n_jobs=None,
        verbose=0,
    ):
        self.verifier = verifier
        self.strategy = strategy
        self.target_hit_rate = target_hit_rate
        self.n_occlusions = n_occlusions
        self.validation_size = validation_size
        self.max_solver_size = max_solver_size
        self.markers = markers
        self.vertical_axis = vertical_axis
        self.n_negatives = n_negatives
        self.n_mining_rounds = n_mining_rounds
        self.n_mining_frames = n_mining_frames
        self.min_answers = min_answers
        self.max_validation_frames = max_validation_frames
        self.node_budget = node_budget
        self.min_score = min_score
        self.random_state = random_state
        self.n_jobs = n_jobs
        self.verbose = verbose

    def _targets(self, n_markers):
        return per_marker_targets(self.target_hit_rate, n_markers)

    def _strategy(self):
        if isinstance(self.strategy, str):
            return STRATEGIES[self.strategy]()
        return clone(self.strategy) if isinstance(self.strategy, BaseEstimator) else self.strategy

    @_fit_context(prefer_skip_nested_validation=False)
    def fit(self, X, y=None, groups=None):
        """Search the ensemble on labeled marker arrays.

        Parameters
        ----------
        X : ndarray of shape (n_frames, n_markers, 3)
            Labeled frames in model order, NaN for absent markers.
        y : None
            Ignored.
        groups : array-like of shape (n_frames,), default=None
            The person of every frame. Hit rates are then measured on people
            the verifiers were not fitted on, and the verifiers keep only
            features that carry over between people.

        Returns
        -------
        self : PartialSolverEnsembleSearch
        """
        model = get_marker_model(self.markers, self.vertical_axis)
        arrays = check_marker_arrays(X, model.n_markers)
        usable = (~np.isnan(arrays[:, :, 0])).sum(axis=1) >= 2
        if not usable.any():
            raise ValueError("No usable training frame: every frame has fewer than two markers present.")
        if groups is not None:
            groups = np.asarray(groups)
            if groups.shape[0] != arrays.shape[0]:
                raise ValueError(f"groups has {groups.shape[0]} entries but X has {arrays.shape[0]} frames.")
        self.model_ = model
        self.targets_ = targets = self._targets(model.n_markers)
        rng = check_random_state(self.random_state)
        split_seed, table_seed, val_seed, base_seed, strategy_seed, mine_seed = rng.randint(np.iinfo(np.int32).max, size=6)
        fit_idx, val_idx = self._split(arrays, groups, split_seed)
        tic = time.perf_counter()

        template = GeometricAdaBoostVerifier(tolerance=_DEFAULT_TOLERANCE) if self.verifier is None else self.verifier
        template = clone(template).set_params(markers=model)
        table, target, _, details = make_verifier_table(
            arrays[fit_idx], n_negatives=self.n_negatives, mirror=model.mirror, random_state=table_seed, return_details=True
        )
        rows = table.reshape(len(table), model.n_markers, 3)
        positive = target == 1
        row_groups = None if groups is None else groups[fit_idx][details.frame[positive]]
        evidence = template._evidence(
            np.ascontiguousarray(rows[positive]), np.ascontiguousarray(rows[~positive]), details.wrong, model, row_groups
        )
        validation = self._validation_frames(arrays[val_idx], val_seed)
        mining = _mining_frames(arrays[fit_idx], self.n_mining_frames, self.n_occlusions, np.random.RandomState(mine_seed))
        if self.verbose:
            print(
                f"[PartialSolverEnsembleSearch] shared work: {positive.sum()} correct and "
                f"{(~positive).sum()} permuted labelings, {evidence.pool.n_features} features, "
                f"{len(validation[1]) - 1} validation frames ({time.perf_counter() - tic:.1f} s)"
            )
        solver_params = {
            "min_score": self.min_score,
            "node_budget": self.node_budget,
            "n_negatives": self.n_negatives,
            "n_mining_rounds": self.n_mining_rounds,
            "n_occlusions": self.n_occlusions,
        }
        cache, history = {}, []
        max_size = model.n_markers if self.max_solver_size is None else min(self.max_solver_size, model.n_markers)

        def evaluate(subsets):
            subsets = [tuple(sorted(int(m) for m in s)) for s in subsets]
            todo = list(dict.fromkeys(s for s in subsets if s not in cache))
            if todo:
                start = time.perf_counter()
                outputs = Parallel(n_jobs=self.n_jobs)(
                    delayed(_evaluate_subset)(
                        evidence, template, solver_params, s, _subset_seed(base_seed, s), mining, validation,
                        targets, self.min_answers,
                    )
                    for s in todo
                )
                for s, (result, solver, seconds) in zip(todo, outputs):
                    cache[s] = (result, solver)
                    history.append(self._history_row(model, result, seconds, len(history)))
                    if self.verbose > 1:
                        print(f"  {'-'.join(model.names[m] for m in s)}: hit rates "
                              f"{np.round(result.hit_rates[list(s)], 5).tolist()} answers {result.answer_rate:.1%}")
                if self.verbose:
                    spent = time.perf_counter() - tic
                    met = sum(cache[s][0].meets_any for s in todo)
                    print(
                        f"[PartialSolverEnsembleSearch] {len(todo)} candidates of size "
                        f"{min(len(s) for s in todo)}-{max(len(s) for s in todo)}: {met} meet the target "
                        f"({time.perf_counter() - start:.1f} s; {len(cache)} evaluated, {spent:.0f} s so far)"
                    )
            return [cache[s][0] for s in subsets]

        chosen = self._strategy().search(evaluate, model.n_markers, max_size, np.random.RandomState(strategy_seed))
        self.solvers_ = []
        for s in dict.fromkeys(tuple(sorted(int(m) for m in s)) for s in chosen):
            if s not in cache:
                evaluate([s])
            result, solver = cache[s]
            if solver is not None and result.meets_any:
                solver.trusted_ = result.meets[list(s)]
                self.solvers_.append(solver)
        self.search_history_ = pd.DataFrame(history)
        self.n_candidates_ = len(cache)
        self.fit_index_, self.validation_index_ = fit_idx, val_idx
        # The simulated validation clouds, kept so that a labeler can measure
        # what it adds on the same frames (CSR points, offsets, true labels).
        self._validation = validation
        self.coverage_ = self._coverage(validation)
        if self.verbose:
            print(
                f"[PartialSolverEnsembleSearch] ensemble of {len(self.solvers_)} solvers from "
                f"{self.n_candidates_} candidates in {time.perf_counter() - tic:.1f} s"
            )
        return self

    def _split(self, arrays, groups, seed):
        n = arrays.shape[0]
        if groups is not None and np.unique(groups).size >= 2:
            splitter = GroupShuffleSplit(n_splits=1, test_size=self.validation_size, random_state=seed)
            fit_idx, val_idx = next(splitter.split(arrays, groups=groups))
        elif n >= 2:
            splitter = ShuffleSplit(n_splits=1, test_size=self.validation_size, random_state=seed)
            fit_idx, val_idx = next(splitter.split(arrays))
        else:
            raise ValueError("At least two labeled frames are needed: one to fit, one to measure hit rates.")
        return fit_idx, val_idx

    def _validation_frames(self, arrays, seed):
        rng = np.random.RandomState(seed)
        if arrays.shape[0] > self.max_validation_frames:
            arrays = arrays[np.sort(rng.choice(arrays.shape[0], self.max_validation_frames, replace=False))]
        k = rng.randint(0, self.n_occlusions + 1, size=arrays.shape[0])
        frames, labels = simulate_frames(arrays, n_occlusions=k, random_state=rng)
        points, offsets = frames_to_csr(frames)
        truth = np.concatenate(labels) if labels else np.empty(0, dtype=np.int64)
        return points, offsets, truth

    @staticmethod
    def _history_row(model, result, seconds, index):
        rates = result.hit_rates[list(result.subset)]
        return {
            "candidate": index,
            "subset": "-".join(model.names[m] for m in result.subset),
            "size": result.size,
            "min_hit_rate": float(np.nanmin(rates)) if np.isfinite(rates).any() else np.nan,
            "max_hit_rate": float(np.nanmax(rates)) if np.isfinite(rates).any() else np.nan,
            "answer_rate": result.answer_rate,
            "meets_target": result.meets_any,
            "trusted": "-".join(model.names[m] for m in np.flatnonzero(result.meets)),
            "seconds": seconds,
        }

    def _coverage(self, validation):
        n = self.model_.n_markers
        n_solvers = np.zeros(n, dtype=np.int64)
        best = np.full(n, np.nan)
        for solver in self.solvers_:
            for j, trusted, rate in zip(solver.subset_, solver.trusted_, solver.hit_rates_):
                if trusted:
                    n_solvers[j] += 1
                    best[j] = np.nanmax([best[j], rate])
        points, offsets, truth = validation
        pred = self._predict_csr(points, offsets)[0]
        true_rows = [truth[offsets[i] : offsets[i + 1]] for i in range(len(offsets) - 1)]
        pred_rows = [pred[offsets[i] : offsets[i + 1]] for i in range(len(offsets) - 1)]
        report = labeling_report(true_rows, pred_rows, self.model_.names)
        table = pd.DataFrame({"n_solvers": n_solvers, "best_hit_rate": best}, index=list(self.model_.names))
        return table.join(report.loc[list(self.model_.names), ["recall %", "FA %", "FO %"]].add_prefix("validation "))

    def _predict_csr(self, points, offsets):
        n_frames = len(offsets) - 1
        point_frame = np.repeat(np.arange(n_frames), np.diff(offsets))
        all_points, all_markers, all_hits = [], [], []
        mask = np.ones(len(points), dtype=np.bool_)
        for solver in self.solvers_:
            labels = solver._labels_csr(points, offsets, mask)
            for local in np.flatnonzero(solver.trusted_):
                given = np.flatnonzero(labels[:, local] >= 0)
                all_points.append(labels[given, local] + offsets[given])
                all_markers.append(np.full(given.size, solver.subset_[local], dtype=np.int64))
                all_hits.append(np.full(given.size, solver.hit_rates_[local]))
        if all_points:
            return resolve_proposals(
                point_frame, np.concatenate(all_points), np.concatenate(all_markers), self.model_.n_markers,
                np.concatenate(all_hits),
            )
        return resolve_proposals(point_frame, [], [], self.model_.n_markers)

    def predict(self, X, return_evidence=False):
        """Label every point of every frame through the labeling matrix.

        Parameters
        ----------
        X : list of array-like of shape (n_points, 3) or padded 3-D array
            Unlabeled frames.
        return_evidence : bool, default=False
            Also return, per point, how many solvers proposed its label and
            the best hit rate among them (a confidence).

        Returns
        -------
        labels : list of ndarray of shape (n_points,)
            Marker index of every point, ``-1`` for points left unlabeled
            (ghosts, and markers declared occluded).
        n_agree, best_hit_rate : list of ndarray
            Only with ``return_evidence=True``.
        """
        check_is_fitted(self)
        frames = check_frames(X)
        points, offsets = frames_to_csr(frames, check=False)
        if not frames:
            return ([], [], []) if return_evidence else []
        labels, n_agree, best = self._predict_csr(points, offsets)
        split = offsets[1:-1]
        out = np.split(labels, split)
        if return_evidence:
            return out, np.split(n_agree, split), np.split(best, split)
        return out

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.input_tags.two_d_array = False
        tags.input_tags.three_d_array = True
        tags.input_tags.allow_nan = True
        tags.non_deterministic = False
        return tags

"""Search strategies for the partial solver ensemble (paper Sec. 4.2).

A strategy proposes marker subsets and reads back how good a solver over each
one is, through a callback, as scikit-learn's ``BaseSearchCV._run_search``
hands candidate parameters to ``evaluate_candidates``. It never fits
anything itself, so a user's own strategy is a small class with one method::

    class MyStrategy(BaseSearchStrategy):
        def search(self, evaluate, n_markers, max_solver_size, random_state):
            results = evaluate([(0, 1, 2), (2, 3, 4)])
            return [r.subset for r in results if r.meets_any]

``evaluate(subsets)`` takes a list of tuples of marker indices and returns,
in the same order, :class:`CandidateResult` objects (cached: asking twice
costs nothing). ``search`` returns the subsets of the ensemble.
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass

import numpy as np
from sklearn.base import BaseEstimator
from sklearn.utils import check_random_state
from sklearn.utils._param_validation import Interval

__all__ = [
    "BaseSearchStrategy",
    "CandidateResult",
    "GeneticSearch",
    "GreedyBottomUp",
    "GreedyTopDown",
]


@dataclass(frozen=True)
class CandidateResult:
    """How a partial solver over ``subset`` did on the validation frames.

    Attributes
    ----------
    subset : tuple of int
        Marker indices (sorted).
    hit_rates : ndarray of shape (n_markers,)
        Hit rate P_i of every model marker; NaN outside the subset and where
        the solver answered too rarely to tell.
    meets : ndarray of shape (n_markers,), bool
        Markers of the subset whose hit rate reaches its target.
    answer_rate : float
        Share of validation frames the solver answered.
    """

    subset: tuple
    hit_rates: np.ndarray
    meets: np.ndarray
    answer_rate: float

    @property
    def size(self) -> int:
        return len(self.subset)

    @property
    def meets_any(self) -> bool:
        """At least one marker reaches its target (the paper's condition to join Φ)."""
        return bool(self.meets.any())

    @property
    def meets_all(self) -> bool:
        """Every marker of the subset reaches its target."""
        return bool(self.meets[list(self.subset)].all())

    @property
    def fitness(self) -> float:
        """The genetic algorithm's fitness: the best hit rate of the solver (0 if undefined)."""
        rates = self.hit_rates[list(self.subset)]
        return float(np.nanmax(rates)) if np.isfinite(rates).any() else 0.0


class BaseSearchStrategy(BaseEstimator):
    """Base class of the ensemble search strategies: one method, :meth:`search`."""

    def search(self, evaluate, n_markers, max_solver_size, random_state):
        """Propose subsets through ``evaluate`` and return the ensemble's subsets.

        Parameters
        ----------
        evaluate : callable
            ``evaluate(list_of_subsets) -> list of CandidateResult``.
        n_markers : int
            Markers of the model.
        max_solver_size : int
            Largest subset the search may propose.
        random_state : RandomState
            For strategies that draw.

        Returns
        -------
        subsets : list of tuple of int
        """
        raise NotImplementedError


def _grow(subsets, n_markers):
    """Every subset plus one more marker, without repeats, in a fixed order."""
    children = {tuple(sorted(s + (j,))) for s in subsets for j in range(n_markers) if j not in s}
    return sorted(children)


class GreedyBottomUp(BaseSearchStrategy):
    """Greedy bottom-up search (paper Algorithm 1).

    Start with one solver per marker; every solver whose hit rate reaches the
    target on at least one marker leaves the frontier and joins the
    ensemble; every other one is replaced by its extensions by one marker;
    stop when the frontier is empty or its solvers reach ``max_solver_size``.

    Parameters
    ----------
    max_candidates : int or None, default=None
        Bound on the frontier of one level, beyond the paper: where the
        extensions of the frontier are more than this, only those of the
        parents with the best mean hit rate are kept. ``None`` is the
        algorithm exactly as written (the frontier can reach C(n, k)).
    """

    _parameter_constraints: dict = {"max_candidates": [None, Interval(numbers.Integral, 1, None, closed="left")]}

    def __init__(self, max_candidates=None):
        self.max_candidates = max_candidates

    def search(self, evaluate, n_markers, max_solver_size, random_state):
        frontier = [(j,) for j in range(n_markers)]
        ensemble = []
        while frontier:
            results = evaluate(frontier)
            remaining = [r for r in results if not r.meets_any]
            ensemble.extend(r.subset for r in results if r.meets_any)
            if not remaining or remaining[0].size >= min(n_markers, max_solver_size):
                break
            if self.max_candidates is not None:
                remaining = _best_parents(remaining, self.max_candidates, n_markers)
            frontier = _grow([r.subset for r in remaining], n_markers)
            if self.max_candidates is not None:
                frontier = frontier[: self.max_candidates]
        return ensemble


def _best_parents(results, max_children, n_markers):
    """The parents whose extensions fit ``max_children``, best mean hit rate first."""
    score = []
    for r in results:
        rates = r.hit_rates[list(r.subset)]
        score.append(float(np.nanmean(rates)) if np.isfinite(rates).any() else 0.0)
    order = np.argsort(score, kind="stable")[::-1]
    kept, n_children = [], 0
    for k in order:
        kept.append(results[k])
        n_children += n_markers - results[k].size
        if n_children >= max_children:
            break
    return kept


class GreedyTopDown(BaseSearchStrategy):
    """Greedy top-down search (paper Algorithm 2).

    Start from the solver over all markers (up to ``max_solver_size``: the
    subsets of that size, if it is smaller than the model). Take a solver of
    the frontier, evaluate every subset with one marker removed; those that
    still reach the target on all their markers go on the frontier; if none
    does, the solver is a leaf and joins the ensemble. Solvers are taken
    depth first, so small leaves are reached early.

    Parameters
    ----------
    max_evaluations : int or None, default=2000
        Bound beyond the paper: after this many evaluated subsets the
        solvers still on the frontier join the ensemble as they are. The
        search can otherwise visit every one of the 2^n subsets.
    """

    _parameter_constraints: dict = {"max_evaluations": [None, Interval(numbers.Integral, 1, None, closed="left")]}

    def __init__(self, max_evaluations=2000):
        self.max_evaluations = max_evaluations

    def search(self, evaluate, n_markers, max_solver_size, random_state):
        top = min(n_markers, max_solver_size)
        if top == n_markers:
            start = [tuple(range(n_markers))]
        else:
            # Paper: the full solver. Capped: every subset of the largest allowed size
            # is too many; start from the best of a spread of them instead.
            start = [tuple(range(i, i + top)) for i in range(0, n_markers - top + 1)]
        frontier = [r.subset for r in evaluate(start)]
        seen = set(frontier)
        ensemble = []
        n_evaluated = len(frontier)
        while frontier:
            if self.max_evaluations is not None and n_evaluated >= self.max_evaluations:
                ensemble.extend(frontier)
                break
            solver = frontier.pop()
            children = [tuple(m for m in solver if m != j) for j in solver] if len(solver) > 1 else []
            results = evaluate(children) if children else []
            n_evaluated += len(children)
            good = [r.subset for r in results if r.meets_all]
            if not good:
                ensemble.append(solver)
                continue
            for child in good:
                if child not in seen:
                    seen.add(child)
                    frontier.append(child)
        return ensemble


class GeneticSearch(BaseSearchStrategy):
    """Genetic algorithm over marker masks (paper Sec. 4.2).

    A chromosome is the boolean mask of a solver's markers. Each generation
    adds children by crossover (every gene from either of two random parents)
    and by mutation of a random parent (swap a 1 and a 0; add a marker;
    subtract one, the subtraction being favoured to find small solvers),
    evaluates them, ranks the population by fitness (best hit rate), smaller
    solvers first on ties, and removes the worst ``die_out`` share. Survivors
    that reach the target on some marker join the ensemble.

    Parameters
    ----------
    population_size : int, default=40
    n_generations : int, default=15
    crossover_rate : float, default=0.5
        Children by crossover per generation, as a share of the population.
    mutation_rate : float, default=0.5
        Children by mutation per generation, as a share of the population.
    subtraction_bias : float in [0, 1], default=0.5
        Probability that a mutation subtracts a marker; swap and addition
        share the rest.
    die_out : float in [0, 1), default=0.25
        Share of the worst specimens removed every generation.
    initial_size : (int, int), default=(3, 6)
        Sizes of the random initial population (capped by ``max_solver_size``).
    """

    _parameter_constraints: dict = {
        "population_size": [Interval(numbers.Integral, 2, None, closed="left")],
        "n_generations": [Interval(numbers.Integral, 0, None, closed="left")],
        "crossover_rate": [Interval(numbers.Real, 0, None, closed="left")],
        "mutation_rate": [Interval(numbers.Real, 0, None, closed="left")],
        "subtraction_bias": [Interval(numbers.Real, 0, 1, closed="both")],
        "die_out": [Interval(numbers.Real, 0, 1, closed="left")],
        "initial_size": [tuple, list],
    }

    def __init__(
        self,
        population_size=40,
        n_generations=15,
        crossover_rate=0.5,
        mutation_rate=0.5,
        subtraction_bias=0.5,
        die_out=0.25,
        initial_size=(3, 6),
    ):
        self.population_size = population_size
        self.n_generations = n_generations
        self.crossover_rate = crossover_rate
        self.mutation_rate = mutation_rate
        self.subtraction_bias = subtraction_bias
        self.die_out = die_out
        self.initial_size = initial_size

    def search(self, evaluate, n_markers, max_solver_size, random_state):
        rng = check_random_state(random_state)
        low, high = (int(v) for v in self.initial_size)
        high = max(2, min(high, max_solver_size, n_markers))
        low = max(2, min(low, high))

        def valid(mask):
            return 2 <= mask.sum() <= max_solver_size

        def key(mask):
            return tuple(np.flatnonzero(mask).tolist())

        population = {}
        attempts = 0
        while len(population) < self.population_size and attempts < 100 * self.population_size:
            attempts += 1
            mask = np.zeros(n_markers, dtype=bool)
            mask[rng.choice(n_markers, size=rng.randint(low, high + 1), replace=False)] = True
            population.setdefault(key(mask), mask)
        results = {r.subset: r for r in evaluate(list(population))}
        ensemble = {}
        for _ in range(int(self.n_generations)):
            parents = list(population.values())
            children = []
            for _ in range(int(round(self.crossover_rate * len(parents)))):
                a, b = rng.choice(len(parents), size=2, replace=False)
                pick = rng.random_sample(n_markers) < 0.5
                children.append(np.where(pick, parents[a], parents[b]))
            for _ in range(int(round(self.mutation_rate * len(parents)))):
                child = parents[rng.randint(len(parents))].copy()
                ones, zeros = np.flatnonzero(child), np.flatnonzero(~child)
                u = rng.random_sample()
                if u < self.subtraction_bias and ones.size:
                    child[rng.choice(ones)] = False
                elif u < self.subtraction_bias + (1 - self.subtraction_bias) / 2 and zeros.size:
                    child[rng.choice(zeros)] = True
                elif ones.size and zeros.size:
                    child[rng.choice(ones)] = False
                    child[rng.choice(zeros)] = True
                children.append(child)
            new = {}
            for child in children:
                if valid(child) and key(child) not in population:
                    new.setdefault(key(child), child)
            if new:
                results.update({r.subset: r for r in evaluate(list(new))})
            population.update(new)
            # Rank: fitness, then smaller solvers; the worst share dies out.
            ranked = sorted(population, key=lambda s: (-results[s].fitness, len(s), s))
            n_keep = max(2, int(np.ceil(len(ranked) * (1 - self.die_out))))
            n_keep = min(n_keep, max(self.population_size, 2))
            population = {s: population[s] for s in ranked[:n_keep]}
            for s in population:
                if results[s].meets_any:
                    ensemble[s] = True
        return sorted(ensemble, key=lambda s: (len(s), s))


STRATEGIES = {
    "greedy-bottom-up": GreedyBottomUp,
    "greedy-top-down": GreedyTopDown,
    "genetic": GeneticSearch,
}

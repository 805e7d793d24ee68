"""Search strategies on a synthetic model whose good subsets are known.

A strategy only sees ``evaluate(subsets)``; here it answers from a rule, so
the test checks the search logic itself (paper Algorithms 1 and 2, the
genetic algorithm) without fitting anything.
"""

import numpy as np
import pytest

from sklearn_mocap.ensemble import (
    BaseSearchStrategy,
    CandidateResult,
    GeneticSearch,
    GreedyBottomUp,
    GreedyTopDown,
)

N_MARKERS = 8
GOOD = (1, 4, 6)  # every superset of it labels all its markers at the target


class RuleEvaluator:
    """Hit rate 1 for supersets of GOOD (on every marker), 0.5 otherwise."""

    def __init__(self, targets=0.99):
        self.targets = np.full(N_MARKERS, targets)
        self.calls = []

    def __call__(self, subsets):
        out = []
        for s in subsets:
            s = tuple(sorted(s))
            self.calls.append(s)
            rates = np.full(N_MARKERS, np.nan)
            rates[list(s)] = 1.0 if set(GOOD) <= set(s) else 0.5
            meets = np.zeros(N_MARKERS, dtype=bool)
            meets[list(s)] = rates[list(s)] >= self.targets[list(s)]
            out.append(CandidateResult(s, rates, meets, 1.0))
        return out


def test_bottom_up_collects_good_solvers_and_grows_the_others():
    evaluate = RuleEvaluator()
    ensemble = GreedyBottomUp().search(evaluate, N_MARKERS, N_MARKERS, np.random.RandomState(0))
    # Algorithm 1: a solver that meets the target leaves the frontier; the
    # others grow by one marker, and their supersets of GOOD join later.
    assert GOOD in ensemble
    assert all(set(GOOD) <= set(s) for s in ensemble)
    assert min(len(s) for s in ensemble) == len(GOOD)
    assert set(evaluate.calls[:8]) == {(j,) for j in range(N_MARKERS)}
    assert len(set(evaluate.calls)) == len(evaluate.calls)  # no subset evaluated twice


def test_bottom_up_with_a_bounded_frontier_evaluates_less():
    unbounded = RuleEvaluator()
    GreedyBottomUp().search(unbounded, N_MARKERS, N_MARKERS, np.random.RandomState(0))
    bounded = RuleEvaluator()
    ensemble = GreedyBottomUp(max_candidates=20).search(bounded, N_MARKERS, N_MARKERS, np.random.RandomState(0))
    assert any(set(GOOD) <= set(s) for s in ensemble)
    assert len(bounded.calls) < len(unbounded.calls)
    sizes = np.bincount([len(s) for s in bounded.calls])
    assert sizes.max() <= max(20, N_MARKERS)


def test_bottom_up_respects_max_solver_size():
    evaluate = RuleEvaluator()
    ensemble = GreedyBottomUp().search(evaluate, N_MARKERS, 2, np.random.RandomState(0))
    assert ensemble == []
    assert max(len(s) for s in evaluate.calls) == 2


def test_top_down_shrinks_to_the_good_subset():
    evaluate = RuleEvaluator()
    ensemble = GreedyTopDown(max_evaluations=None).search(evaluate, N_MARKERS, N_MARKERS, np.random.RandomState(0))
    assert ensemble == [GOOD]  # every superset meets the target, GOOD minus any marker does not


def test_top_down_budget_returns_what_the_frontier_holds():
    evaluate = RuleEvaluator()
    ensemble = GreedyTopDown(max_evaluations=10).search(evaluate, N_MARKERS, N_MARKERS, np.random.RandomState(0))
    assert ensemble and all(set(GOOD) <= set(s) for s in ensemble)
    assert len(evaluate.calls) <= 10 + N_MARKERS


def test_genetic_search_finds_a_good_subset_and_prefers_small_ones():
    evaluate = RuleEvaluator()
    strategy = GeneticSearch(population_size=20, n_generations=25, initial_size=(2, 5))
    ensemble = strategy.search(evaluate, N_MARKERS, 6, np.random.RandomState(0))
    assert ensemble, "no good subset found"
    assert all(set(GOOD) <= set(s) for s in ensemble)
    assert GOOD in ensemble


def test_genetic_search_is_reproducible():
    a = GeneticSearch(n_generations=5).search(RuleEvaluator(), N_MARKERS, 6, np.random.RandomState(3))
    b = GeneticSearch(n_generations=5).search(RuleEvaluator(), N_MARKERS, 6, np.random.RandomState(3))
    assert a == b


def test_a_users_strategy_plugs_in():
    class OnlyPairs(BaseSearchStrategy):
        def search(self, evaluate, n_markers, max_solver_size, random_state):
            results = evaluate([(i, i + 1) for i in range(n_markers - 1)])
            return [r.subset for r in results if r.answer_rate > 0]

    assert len(OnlyPairs().search(RuleEvaluator(), N_MARKERS, 6, None)) == N_MARKERS - 1


@pytest.mark.parametrize("strategy", [GreedyBottomUp(), GreedyTopDown(), GeneticSearch()])
def test_strategies_are_estimator_like(strategy):
    from sklearn.base import clone

    params = strategy.get_params()
    assert clone(strategy).get_params() == params

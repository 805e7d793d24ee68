"""Partial solver ensembles: search strategies and the labeling-matrix integration (paper Sec. 4)."""

from ._integration import resolve_labeling_matrix, resolve_proposals
from ._search import PartialSolverEnsembleSearch
from ._strategies import (
    BaseSearchStrategy,
    CandidateResult,
    GeneticSearch,
    GreedyBottomUp,
    GreedyTopDown,
)

__all__ = [
    "BaseSearchStrategy",
    "CandidateResult",
    "GeneticSearch",
    "GreedyBottomUp",
    "GreedyTopDown",
    "PartialSolverEnsembleSearch",
    "resolve_labeling_matrix",
    "resolve_proposals",
]

"""Solvers: find the labelings of a marker subset that a fitted verifier accepts.

:class:`PartialSolver` is the solver S(C, M_s, φ_s) of the paper (Sec. 3.4 and
4.1): a fitted :class:`~sklearn_mocap.verifier.GeometricAdaBoostVerifier`
over a marker subset, the order in which the tree search assigns those
markers, and the per-marker hit rates measured on held-out frames. For one
frame it answers with a single labeling, or with none: no accepted labeling,
or several (an ambiguous frame gives no answer, as in the paper).
:class:`CompletionSolver` is the occlusion-tolerant search over a fitted
solver (beyond the paper): the labelings with the most markers, and what
they agree on, through a forward fallback, tie breaks and a relaxed search.

The package's modules, one stage each: ``_partial`` (the strict solver and
its fit), ``_completion`` (the completion estimator) with ``_stages`` (its
stages), ``_ordering`` (search orders), ``_augmentation`` (training sets)
and ``_results`` (what the searches return).
"""

from ._completion import CompletionSolver
from ._ordering import climb_completion_order, closing_schedule, fit_marker_order, fit_search_order
from ._partial import PartialSolver
from ._results import CompletionResult, SearchResult

__all__ = [
    "CompletionResult",
    "CompletionSolver",
    "PartialSolver",
    "SearchResult",
    "climb_completion_order",
    "closing_schedule",
    "fit_marker_order",
    "fit_search_order",
]

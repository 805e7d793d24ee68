"""sklearn-mocap: label optical motion-capture point clouds from geometry alone.

The method is the one of Jiménez Bascones, Graña and López-Guede, "Robust
labeling of human motion markers in the presence of occlusions"
(Neurocomputing 353, 2019): geometric weak classifiers selected by a tailored
AdaBoost (:class:`GeometricAdaBoostVerifier`), a tree-search solver
(:class:`PartialSolver`), and partial solvers merged through a labeling matrix
(:class:`PartialSolverEnsembleSearch`), chained with a completion pass in the
transformer users call, :class:`MarkerLabeler`. The data model is described
in :mod:`sklearn_mocap.frames`.
"""

from .ensemble import PartialSolverEnsembleSearch
from .labeler import MarkerLabeler
from .markers import HELEN_HAYES, MarkerModel, get_marker_model
from .sanity import CaptureMismatchWarning, LabelRateWarning
from .solver import CompletionSolver, PartialSolver
from .verifier import GeometricAdaBoostVerifier

__version__ = "0.1.0.dev0"

__all__ = [
    "CaptureMismatchWarning",
    "HELEN_HAYES",
    "LabelRateWarning",
    "CompletionSolver",
    "GeometricAdaBoostVerifier",
    "MarkerLabeler",
    "MarkerModel",
    "PartialSolver",
    "PartialSolverEnsembleSearch",
    "get_marker_model",
    "__version__",
]

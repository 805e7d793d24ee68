"""Small helpers shared by the estimators."""

from ._persistence import ModelVersionWarning
from ._threads import numba_threads, resolve_n_jobs

__all__ = ["ModelVersionWarning", "numba_threads", "resolve_n_jobs"]

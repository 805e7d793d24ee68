"""Small helpers shared by the estimators."""

from ._threads import numba_threads, resolve_n_jobs

__all__ = ["numba_threads", "resolve_n_jobs"]

"""Map scikit-learn's ``n_jobs`` onto numba's thread pool, and give it back afterwards."""

from __future__ import annotations

from contextlib import contextmanager

import numba
from joblib import effective_n_jobs


def resolve_n_jobs(n_jobs) -> int:
    """Number of threads for ``n_jobs`` (``None`` -> 1, ``-1`` -> all cores), capped by numba."""
    n = effective_n_jobs(n_jobs) if n_jobs is not None else 1
    return max(1, min(int(n), numba.config.NUMBA_NUM_THREADS))


@contextmanager
def numba_threads(n_jobs):
    """Run the block with numba's ``prange`` loops on ``n_jobs`` threads.

    The previous thread count is restored even when the block raises, so an
    estimator never changes the process-wide setting (as pynndescent does).

    Examples
    --------
    >>> import numba
    >>> from sklearn_mocap.utils import numba_threads
    >>> before = numba.get_num_threads()
    >>> with numba_threads(1):
    ...     numba.get_num_threads()
    1
    >>> numba.get_num_threads() == before
    True
    """
    previous = numba.get_num_threads()
    numba.set_num_threads(resolve_n_jobs(n_jobs))
    try:
        yield
    finally:
        numba.set_num_threads(previous)

"""Progress lines of long fits and labelings, printed where a caller asked for them (``verbose``).

An estimator with a ``verbose`` parameter prints its own lines; the steps it
runs through objects without one (the completion solver's fit, run by
``MarkerLabeler.fit``) print theirs inside :func:`progress_context`, which
the caller opens with its ``verbose``. The lines go to standard output,
flushed, as ``print`` sends the estimators' other verbose lines, each
starting with the step's name in brackets.
"""

from __future__ import annotations

import contextlib
import contextvars
import time

#: The verbosity and the name of the steps run inside the current :func:`progress_context` (0: silent).
_VERBOSE = contextvars.ContextVar("sklearn_mocap_verbose", default=(0, ""))


@contextlib.contextmanager
def progress_context(verbose, who=""):
    """Let the steps run inside print their progress lines at ``verbose`` (0: none), named ``who``."""
    token = _VERBOSE.set((int(verbose or 0), who))
    try:
        yield
    finally:
        _VERBOSE.reset(token)


def current_verbose() -> int:
    """The verbosity of the current :func:`progress_context` (0 outside one)."""
    return _VERBOSE.get()[0]


def progress(message, since=None, level=1):
    """Print ``[who] message`` (with the seconds since ``since``, a ``perf_counter`` time) at ``level`` or more."""
    verbose, who = _VERBOSE.get()
    if verbose >= level:
        took = "" if since is None else f" ({time.perf_counter() - since:.1f} s)"
        print(f"[{who}] {message}{took}", flush=True)

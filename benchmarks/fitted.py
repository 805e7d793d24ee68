"""Fitted labelers shared by the benchmark scripts: one fit per fold and setting.

A default ``MarkerLabeler`` fitted on a fold's training people serves the
paper reproduction (``bench_paper.py``), the peer comparison
(``bench_peers.py``) and the speed measurements (``bench_speed.py``). A fit
takes one to two minutes, so :func:`fitted_labeler` keeps every fitted
labeler in a joblib file (by default under ``/tmp/sklearn_mocap_fitted``,
``SKLEARN_MOCAP_FIT_CACHE`` to move it) keyed by a hash of the training
frames (with their other points, see :func:`training_clutter`), the groups
and the parameters. ``n_jobs`` is not part of the key: the
fit gives the same labeler for any ``n_jobs`` (``tests/test_labeler.py``).

The fit time reported by the scripts is the labeler's own ``fit_seconds_``,
measured when it was fitted, with the ``n_jobs`` recorded beside it
(``fit_n_jobs_`` on the returned labeler).
"""

from __future__ import annotations

import os
from pathlib import Path

import joblib
import numpy as np

from frozen import content_digest

from sklearn_mocap import MarkerLabeler
from sklearn_mocap.frames import markers_to_frames

#: Folder of the cached fitted labelers.
DEFAULT_CACHE_DIR = Path(os.environ.get("SKLEARN_MOCAP_FIT_CACHE", "/tmp/sklearn_mocap_fitted"))
#: Bump when the labeler's fit changes in a way the parameters do not show
#: (3: the default completion solver's tie-break; older labelers load without it;
#: 4: its scale augmentation; 5: its forward fallback; 6: the labeler's
#: completion_mode='merge' and the fallback's own node budget, which change
#: ``completion_hit_rates_``; older labelers load with completion_mode='fixed';
#: 7: the completion solver's relaxed search, which changes them too;
#: 8: its one outlier check, likewise; 9: its tie break between labelings of
#: different markers, which needs the checks' training moments; 10: its
#: placement augmentation; 11: the labeler's default completion_mode='alone',
#: with which ``completion_hit_rates_`` are measured; 12: the completion
#: search tries its domains' points, so mining searches near their node
#: budget may end elsewhere; 13: the completion solver's search orders
#: climbed per kind of frame, ``sparse_order_`` and ``dense_order_``; 14:
#: the labelers cached under 13 (fitted before the climb's node caps) have
#: another ``dense_order_`` on fold 0 than a fit now gives, same labels; 15:
#: the completion solver's node budget 50,000, which its twin's
#: ``completion_hit_rates_`` are measured with; 16: the completion solver a
#: ``CompletionSolver`` around a ``PartialSolver``, same fit and labels;
#: labelers cached under 15 would load converted, refitted for clean objects;
#: 17: its tie breaks decide marker by marker, with 512 best labelings kept
#: and tie_break_margin 2.0, which its twin's ``completion_hit_rates_`` are
#: measured with).
_FORMAT_VERSION = 17


def training_clutter(data, index):
    """Per training frame ``index`` of ``data``, its recorded points that are no model marker.

    What a lab's labeled trials hold besides the model's markers (other
    marker sets, fragments); ``MarkerLabeler`` mines its hard negatives
    among them (``clutter_negatives``).
    """
    return [data.frames[i][np.asarray(data.labels[i]) < 0] for i in index]


def _key_params(params: dict) -> list:
    """The parameters that decide the fitted labeler (``n_jobs`` and ``verbose`` do not)."""
    return sorted((k, repr(v)) for k, v in params.items() if k not in ("n_jobs", "verbose"))


def fitted_labeler(marker_arrays, groups, *, clutter=None, n_jobs=2, verbose=0, cache_dir=DEFAULT_CACHE_DIR,
                   **params):
    """A ``MarkerLabeler(**params)`` fitted on labeled marker arrays, from the cache when it is there.

    Parameters
    ----------
    marker_arrays : ndarray of shape (n_frames, n_markers, 3)
        Training frames, NaN for absent markers.
    groups : array-like of shape (n_frames,)
        Person of every frame.
    clutter : list of ndarray of shape (k_i, 3), optional
        Per frame, its points that are no model marker (label ``-1`` in the
        training clouds), e.g. :func:`training_clutter`.
    n_jobs : int, default=2
        Used for a fit that is not cached yet.
    verbose : int, default=0
    cache_dir : path-like or None
        ``None`` fits every time.
    **params
        ``MarkerLabeler`` parameters (``random_state`` among them).

    Returns
    -------
    labeler : MarkerLabeler
        Fitted, with ``n_jobs`` set to the argument; ``fit_n_jobs_`` says
        with how many jobs ``fit_seconds_`` was measured.
    """
    marker_arrays = np.asarray(marker_arrays, dtype=np.float64)
    groups = np.asarray(groups).astype(str)
    clutter = [] if clutter is None else [np.asarray(c, dtype=np.float64).reshape(-1, 3) for c in clutter]
    key = content_digest(_FORMAT_VERSION, marker_arrays, groups, *clutter, _key_params(params))
    path = None if cache_dir is None else Path(cache_dir) / f"labeler-{key}.joblib"
    if path is not None and path.exists():
        labeler = joblib.load(path)
    else:
        frames, labels = markers_to_frames(marker_arrays, shuffle=False)
        if clutter:
            frames = [np.concatenate([f, c]) for f, c in zip(frames, clutter)]
            labels = [np.concatenate([lab, np.full(len(c), -1)]) for lab, c in zip(labels, clutter)]
        labeler = MarkerLabeler(**params, n_jobs=n_jobs, verbose=verbose).fit(frames, labels, groups=groups)
        labeler.fit_n_jobs_ = n_jobs
        if path is not None:
            path.parent.mkdir(parents=True, exist_ok=True)
            tmp = path.with_suffix(".tmp")
            joblib.dump(labeler, tmp)
            tmp.replace(path)  # a stopped run leaves no half-written model behind
    return labeler.set_params(n_jobs=n_jobs, verbose=verbose)


class CachedMarkerLabeler:
    """A default ``MarkerLabeler`` behind the peers' interface of ``bench_peers.py``.

    ``fit(marker_arrays, groups)`` takes the labeler from :func:`fitted_labeler`
    (so ``bench_paper.py`` and ``bench_peers.py`` share one fit per fold);
    ``predict`` labels with the completion pass on or, with
    ``completion=False``, with the paper's ensemble alone.

    Parameters
    ----------
    completion : bool, default=True
    n_jobs : int, default=1
    **params
        ``MarkerLabeler`` parameters.
    """

    def __init__(self, completion=True, n_jobs=1, **params):
        self.completion = completion
        self.n_jobs = n_jobs
        self.params = params

    def fit(self, marker_arrays, groups=None, clutter=None):
        self.labeler_ = fitted_labeler(marker_arrays, groups, clutter=clutter, n_jobs=self.n_jobs, **self.params)
        self.labeler_.set_params(complete=self.completion)
        #: The fit time measured when the labeler was fitted (not the cache's load time).
        self.fit_seconds_ = self.labeler_.fit_seconds_
        return self

    def predict(self, frames):
        return self.labeler_.predict(frames)

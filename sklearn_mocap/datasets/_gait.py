"""Loader of the real gait captures (gait-mcgill: 12 people, labeled Vicon C3D)."""

from __future__ import annotations

import functools
import os
from pathlib import Path

import numpy as np
from sklearn.utils import Bunch

from ..io import read_c3d
from ..markers import MarkerModel, get_marker_model
from ._base import gait_mcgill_path

__all__ = ["load_gait"]


@functools.lru_cache(maxsize=128)
def _read_trial(path: str, mtime_ns: int, size: int, model: MarkerModel, on_missing: str):
    # mtime and size are part of the key so that an edited file is parsed again.
    return read_c3d(path, markers=model, on_missing=on_missing)


def _discover(root: Path) -> dict:
    """``{(subject, trial_type): [c3d paths]}`` from ``<subject>/<type>/<trial>.c3d``."""
    found = {}
    for subject_dir in sorted(p for p in root.iterdir() if p.is_dir()):
        for type_dir in sorted(p for p in subject_dir.iterdir() if p.is_dir()):
            files = sorted(p for p in type_dir.iterdir() if p.is_file() and p.suffix.lower() == ".c3d")
            if files:
                found[(subject_dir.name, type_dir.name)] = files
    if not found:
        raise FileNotFoundError(
            f"No C3D trials under {root}: expected <subject>/<Static|Straight|Turn>/<trial>.c3d."
        )
    return found


def load_gait(
    path=None,
    markers="helen-hayes",
    trial_types=("Straight", "Turn"),
    subjects=None,
    *,
    exclude_trials=(),
    on_missing="raise",
    cache=True,
):
    """Load the gait-mcgill captures: marker arrays, raw clouds and who is who.

    Reads every ``<subject>/<trial type>/<trial>.c3d`` under ``path`` with
    :func:`~sklearn_mocap.io.read_c3d` and stacks the frames of all chosen
    trials, in order of subject, trial type and trial name. Use ``groups``
    with :class:`~sklearn.model_selection.GroupKFold` (or
    ``LeaveOneGroupOut``) to test on people that training never saw.

    The points of a cloud come in the file's trajectory order, which gives
    labels away: shuffle them (as :func:`~sklearn_mocap.frames.markers_to_frames`
    does) before testing a labeler on them.

    Parsed trials are cached per process (:func:`functools.lru_cache` keyed
    on the file's path, modification time and size, up to 128 trials), so a
    second call costs only the stacking; the returned arrays are fresh copies,
    and changing them does not touch the cache.

    Parameters
    ----------
    path : str or path-like, optional
        The data folder; default: :func:`gait_mcgill_path` (``required=True``).
    markers : str, sequence of str or MarkerModel, default='helen-hayes'
        The marker model to read (the 15 lower-body markers by default).
    trial_types : sequence of str or None, default=('Straight', 'Turn')
        Trial folders to load: ``'Static'``, ``'Straight'``, ``'Turn'``;
        ``None`` loads all.
    subjects : sequence of str, optional
        Subject folders to load (e.g. ``['HC002D', 'HC030A']``); default all.
    exclude_trials : sequence of str, default=()
        Trial names to leave out, like ``'HC040A/Straight/HC040A14'`` (a trial
        with a probable mislabel and 31 % missing samples).
    on_missing : {'raise', 'ignore'}, default='raise'
        A trial that lacks a model marker entirely: raise, or keep NaN columns.
    cache : bool, default=True
        Use (and fill) the per-process cache of parsed trials.

    Returns
    -------
    data : Bunch
        marker_arrays : ndarray of shape (n_frames, n_markers, 3)
            Millimetres, z up, NaN for absent markers.
        frames : list of ndarray of shape (n_points, 3)
            Raw cloud of every frame (model markers, the lab's other markers,
            unlabeled trajectories; no model output).
        labels : list of ndarray of shape (n_points,)
            Model marker index of every cloud point, -1 for none.
        groups : ndarray of str, shape (n_frames,)
            Subject of every frame.
        trials : ndarray of str, shape (n_frames,)
            Trial of every frame, ``'<subject>/<type>/<trial>'``.
        trial_types : ndarray of str, shape (n_frames,)
            ``'Static'``, ``'Straight'`` or ``'Turn'``.
        frame_index : ndarray of int64, shape (n_frames,)
            Index of every frame inside its trial, from 0.
        marker_names : tuple of str
            The model's marker names, in model order.
        model : MarkerModel
            The marker model read.
        subjects : list of str
            Sorted unique subjects loaded.
        trial_names : list of str
            Unique trials loaded, in stacking order.
        rate : float
            Frame rate in Hz (the same for all trials).
        missing_markers : dict
            Trial name -> model markers it lacks (only with ``on_missing='ignore'``).

    Examples
    --------
    The real data is not shipped; this builds a tiny folder of the same layout.

    >>> import os, tempfile
    >>> import numpy as np
    >>> from sklearn_mocap.datasets import load_gait
    >>> from sklearn_mocap.io import write_c3d
    >>> root, names = tempfile.mkdtemp(), ["LASI", "RASI", "SACR"]
    >>> rng = np.random.default_rng(0)
    >>> for subject, n_frames in [("P01", 4), ("P02", 2)]:
    ...     os.makedirs(os.path.join(root, subject, "Straight"))
    ...     trial = os.path.join(root, subject, "Straight", subject + "_1.c3d")
    ...     write_c3d(trial, rng.normal(500, 100, size=(n_frames, 3, 3)), markers=names)
    >>> data = load_gait(root, markers=names, trial_types=["Straight"])
    >>> data.marker_arrays.shape, data.subjects
    ((6, 3, 3), ['P01', 'P02'])
    >>> data.groups.tolist(), data.frame_index.tolist()
    (['P01', 'P01', 'P01', 'P01', 'P02', 'P02'], [0, 1, 2, 3, 0, 1])
    >>> data.trial_names
    ['P01/Straight/P01_1', 'P02/Straight/P02_1']
    """
    root = gait_mcgill_path(required=True) if path is None else Path(os.fspath(path))
    if not root.is_dir():
        raise FileNotFoundError(f"Gait data folder not found: {root}")
    model = get_marker_model(markers)
    if on_missing not in ("raise", "ignore"):
        raise ValueError(f"on_missing must be 'raise' or 'ignore'; got {on_missing!r}.")
    found = _discover(root)
    all_subjects = sorted({s for s, _ in found})
    all_types = sorted({t for _, t in found})
    if isinstance(trial_types, str):
        trial_types = [trial_types]
    if isinstance(subjects, str):
        subjects = [subjects]
    types = all_types if trial_types is None else list(trial_types)
    unknown = [t for t in types if t not in all_types]
    if unknown:
        raise ValueError(
            f"Unknown trial type(s) {unknown} in {root}; available: {', '.join(all_types)}."
        )
    chosen_subjects = all_subjects if subjects is None else list(subjects)
    unknown = [s for s in chosen_subjects if s not in all_subjects]
    if unknown:
        raise ValueError(f"Unknown subject(s) {unknown} in {root}; available: {', '.join(all_subjects)}.")
    exclude = set(exclude_trials)

    plan = []
    for subject in sorted(set(chosen_subjects)):
        for trial_type in types:
            for file in found.get((subject, trial_type), []):
                name = f"{subject}/{trial_type}/{file.stem}"
                if name in exclude:
                    exclude.discard(name)
                    continue
                plan.append((subject, trial_type, name, file))
    if exclude:
        raise ValueError(
            f"exclude_trials names trial(s) not among those selected: {sorted(exclude)}."
        )
    if not plan:
        raise ValueError(f"No trial selected under {root} (subjects={subjects}, trial_types={trial_types}).")

    captures = []
    for _, _, _, file in plan:
        if cache:
            st = file.stat()
            captures.append(_read_trial(str(file), st.st_mtime_ns, st.st_size, model, on_missing))
        else:
            captures.append(read_c3d(file, markers=model, on_missing=on_missing))
    rates = {cap.rate for cap in captures}
    if len(rates) > 1:
        by_rate = {r: [p[2] for p, c in zip(plan, captures) if c.rate == r][:3] for r in rates}
        raise ValueError(f"Trials have different frame rates: {by_rate}; load them separately.")

    lengths = np.array([cap.n_frames for cap in captures], dtype=np.int64)
    # One fresh buffer for all points: the frames are views into it, so the
    # cached captures are never shared with the caller.
    all_frames = [f for cap in captures for f in cap.frames]
    sizes = np.array([len(f) for f in all_frames], dtype=np.int64)
    offsets = np.zeros(len(all_frames) + 1, dtype=np.int64)
    np.cumsum(sizes, out=offsets[1:])
    points = np.concatenate(all_frames) if all_frames else np.empty((0, 3))
    point_labels = np.concatenate([lab for cap in captures for lab in cap.labels])
    frames = [points[offsets[i] : offsets[i + 1]] for i in range(len(all_frames))]
    labels = [point_labels[offsets[i] : offsets[i + 1]] for i in range(len(all_frames))]

    return Bunch(
        marker_arrays=np.concatenate([cap.marker_arrays for cap in captures]),
        frames=frames,
        labels=labels,
        groups=np.repeat([p[0] for p in plan], lengths),
        trials=np.repeat([p[2] for p in plan], lengths),
        trial_types=np.repeat([p[1] for p in plan], lengths),
        frame_index=np.concatenate([np.arange(n, dtype=np.int64) for n in lengths]),
        marker_names=model.names,
        model=model,
        subjects=sorted({p[0] for p in plan}),
        trial_names=[p[2] for p in plan],
        rate=rates.pop(),
        missing_markers={p[2]: c.missing_markers for p, c in zip(plan, captures) if c.missing_markers},
    )

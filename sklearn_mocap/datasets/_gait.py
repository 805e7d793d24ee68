"""Loaders of the real gait captures: gait-mcgill (12 people) and gait-gea (9 people), labeled Vicon C3D."""

from __future__ import annotations

import functools
import os
from pathlib import Path

import numpy as np
from sklearn.utils import Bunch

from ..io import read_c3d
from ..markers import MarkerModel, get_marker_model
from ._base import gait_gea_path, gait_mcgill_path

__all__ = ["load_gait", "load_gait_gea"]

#: The file prefix (and trial type) of gait-gea's walking trials.
_GEA_TRIAL_TYPE = "walkNorm"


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



def _discover_gea(root: Path) -> dict:
    """``{(subject, 'walkNorm'): [c3d paths]}`` from ``<subject>/walkNorm_<subject><trial>.c3d``."""
    found = {}
    for subject_dir in sorted(p for p in root.iterdir() if p.is_dir()):
        files = sorted(
            p for p in subject_dir.iterdir()
            if p.is_file() and p.suffix.lower() == ".c3d" and p.name.startswith(_GEA_TRIAL_TYPE + "_")
        )
        if files:
            found[(subject_dir.name, _GEA_TRIAL_TYPE)] = files
    if not found:
        raise FileNotFoundError(f"No C3D trials under {root}: expected <subject>/walkNorm_*.c3d.")
    return found


def _plan(root: Path, found: dict, types, subjects, exclude_trials, trial_name) -> list:
    """The trials to read, ``[(subject, trial type, trial name, path)]``, after checking the choices."""
    all_subjects = sorted({s for s, _ in found})
    all_types = sorted({t for _, t in found})
    unknown = [t for t in types if t not in all_types]
    if unknown:
        raise ValueError(
            f"Unknown trial type(s) {unknown} in {root}; available: {', '.join(all_types)}."
        )
    if isinstance(subjects, str):
        subjects = [subjects]
    chosen_subjects = all_subjects if subjects is None else list(subjects)
    unknown = [s for s in chosen_subjects if s not in all_subjects]
    if unknown:
        raise ValueError(f"Unknown subject(s) {unknown} in {root}; available: {', '.join(all_subjects)}.")
    exclude = set(exclude_trials)
    plan = []
    for subject in sorted(set(chosen_subjects)):
        for trial_type in types:
            for file in found.get((subject, trial_type), []):
                name = trial_name(subject, trial_type, file)
                if name in exclude:
                    exclude.discard(name)
                    continue
                plan.append((subject, trial_type, name, file))
    if exclude:
        raise ValueError(
            f"exclude_trials names trial(s) not among those selected: {sorted(exclude)}."
        )
    if not plan:
        raise ValueError(f"No trial selected under {root} (subjects={subjects}, trial_types={list(types)}).")
    return plan


def _check_options(path, default_path, markers, on_missing):
    root = default_path(required=True) if path is None else Path(os.fspath(path))
    if not root.is_dir():
        raise FileNotFoundError(f"Gait data folder not found: {root}")
    model = get_marker_model(markers)
    if on_missing not in ("raise", "ignore"):
        raise ValueError(f"on_missing must be 'raise' or 'ignore'; got {on_missing!r}.")
    return root, model


def _stack(plan: list, model: MarkerModel, on_missing: str, cache: bool, mixed_rates: bool) -> Bunch:
    """Read the planned trials and stack their frames into the loaders' Bunch."""
    captures = []
    for _, _, _, file in plan:
        if cache:
            st = file.stat()
            captures.append(_read_trial(str(file), st.st_mtime_ns, st.st_size, model, on_missing))
        else:
            captures.append(read_c3d(file, markers=model, on_missing=on_missing))
    rates = {cap.rate for cap in captures}
    if len(rates) > 1 and not mixed_rates:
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
        rate=rates.pop() if len(rates) == 1 else None,
        trial_rates={p[2]: c.rate for p, c in zip(plan, captures)},
        missing_markers={p[2]: c.missing_markers for p, c in zip(plan, captures) if c.missing_markers},
    )


def load_gait(
    path=None,
    markers="helen-hayes",
    trial_types=None,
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
    trial_types : sequence of str or None, default=None
        Trial folders to load: ``'Static'``, ``'Straight'``, ``'Turn'``;
        ``None`` loads all, the static standing trials with the walks: every
        session starts with a static trial, a pose that walks do not hold
        (the user guide's page on real captures says what training on them
        changes). ``('Straight', 'Turn')`` loads the walks only (what the
        benchmarks fit on).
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
        trial_rates : dict
            Trial name -> its frame rate in Hz.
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
    root, model = _check_options(path, gait_mcgill_path, markers, on_missing)
    found = _discover(root)
    if isinstance(trial_types, str):
        trial_types = [trial_types]
    types = sorted({t for _, t in found}) if trial_types is None else list(trial_types)
    plan = _plan(root, found, types, subjects, exclude_trials,
                 lambda subject, trial_type, file: f"{subject}/{trial_type}/{file.stem}")
    return _stack(plan, model, on_missing, cache, mixed_rates=False)


def load_gait_gea(
    path=None,
    markers="helen-hayes",
    subjects=None,
    *,
    exclude_trials=(),
    on_missing="raise",
    cache=True,
):
    """Load the gait-gea captures, a second lab's walking trials, as :func:`load_gait` loads gait-mcgill.

    Reads every ``<subject>/walkNorm_*.c3d`` under ``path`` (the lab's level
    walks; other files are left alone) and stacks the frames of all chosen
    trials in order of subject and trial name. The lab, its people and its
    marker placement differ from gait-mcgill's: fit on one and label the
    other to measure how a labeler carries over to a lab it never saw.

    The raw clouds hold the 15 Helen Hayes markers among the lab's many other
    physical markers (``LPSI``/``RPSI`` beside ``SACR``, thigh and shank
    clusters, a dozen foot markers) and its unlabeled trajectories; the
    Plug-in Gait model outputs stored in the files (bones, angles, forces...)
    are left out, as :func:`~sklearn_mocap.io.read_c3d` leaves them out. The
    points come in the file's trajectory order, which gives labels away:
    shuffle them before testing a labeler on them.

    Parameters
    ----------
    path : str or path-like, optional
        The data folder; default: :func:`gait_gea_path` (``required=True``).
    markers : str, sequence of str or MarkerModel, default='helen-hayes'
        The marker model to read (the 15 lower-body markers by default).
    subjects : sequence of str, optional
        Subject folders to load (e.g. ``['NP1001', 'NP1003']``); default all.
    exclude_trials : sequence of str, default=()
        Trial names to leave out, like ``'NP1003/walkNorm_NP1003a09'``.
    on_missing : {'raise', 'ignore'}, default='raise'
        A trial that lacks a model marker entirely: raise, or keep NaN columns.
    cache : bool, default=True
        Use (and fill) the per-process cache of parsed trials that
        :func:`load_gait` uses.

    Returns
    -------
    data : Bunch
        The keys of :func:`load_gait`'s Bunch, with trial names
        ``'<subject>/<file stem>'`` and ``trial_types`` all ``'walkNorm'``.
        The lab recorded one person at another frame rate than the others
        (NP1026 at 300 Hz, the others at 150 Hz), so ``rate`` is ``None``
        when the loaded trials' rates differ: ``trial_rates`` gives every
        trial's rate.

    See Also
    --------
    load_gait : the gait-mcgill captures, the lab the benchmarks fit on.

    Examples
    --------
    The real data is not shipped; this builds a tiny folder of the same layout.

    >>> import os, tempfile
    >>> import numpy as np
    >>> from sklearn_mocap.datasets import load_gait_gea
    >>> from sklearn_mocap.io import write_c3d
    >>> root, names = tempfile.mkdtemp(), ["LASI", "RASI", "SACR"]
    >>> rng = np.random.default_rng(0)
    >>> for subject, n_frames, rate in [("P01", 4, 150.0), ("P02", 2, 300.0)]:
    ...     os.makedirs(os.path.join(root, subject))
    ...     trial = os.path.join(root, subject, f"walkNorm_{subject}a01.c3d")
    ...     points = rng.normal(500, 100, size=(n_frames, 3, 3))
    ...     write_c3d(trial, points, markers=names, rate=rate)
    >>> data = load_gait_gea(root, markers=names)
    >>> data.marker_arrays.shape, data.trial_names
    ((6, 3, 3), ['P01/walkNorm_P01a01', 'P02/walkNorm_P02a01'])
    >>> data.rate is None, data.trial_rates["P02/walkNorm_P02a01"]
    (True, 300.0)
    """
    root, model = _check_options(path, gait_gea_path, markers, on_missing)
    found = _discover_gea(root)
    plan = _plan(root, found, [_GEA_TRIAL_TYPE], subjects, exclude_trials,
                 lambda subject, trial_type, file: f"{subject}/{file.stem}")
    return _stack(plan, model, on_missing, cache, mixed_rates=True)

"""Frozen test frames: one set per fold and condition, shared by every labeler.

A comparison of labelers is exact only when they all label the very same
points. :func:`frozen_folds` builds, once per seed, the person-grouped folds
(``GroupKFold`` by person) and, for every fold, the held-out frames of every
test condition:

* ``"o{k}-g{g}"``: complete held-out frames (all model markers present) with
  ``k`` markers removed (:func:`~sklearn_mocap.simulation.occlude`, uniform)
  and ``g`` ghosts added in ``"volume"`` mode, turned about the vertical axis
  and moved (a labeler must not depend on the lab's heading), points
  shuffled. All these conditions of a fold start from the same source frames,
  so they differ only by what the condition changes.
* ``"real"``: the raw clouds of the held-out people as the system recorded
  them (the 15 model markers with their real gaps, the lab's other markers,
  unlabeled fragments), points shuffled, nothing added.
* ``"real-markers"``: the same frames with only the model markers (their
  real gaps, no other point), shuffled: it separates the effect of the real
  gaps from that of the lab's other markers.

Every condition draws from its own seed, derived from ``(seed, fold,
condition)``, so building fewer conditions does not change the others. The
result is cached in memory and in a ``.npz`` file (by default under
``/tmp/sklearn_mocap_frozen``) keyed by a hash of the data and the options.

The trial ``HC040A/Straight/HC040A14`` (a probable mislabel, see the data
README) is left out of every training set and kept in the test sets.

To compare a new labeler on these frames, add a factory to
``bench_peers.METHODS`` (see that script), or use the folds directly::

    from frozen import gait_frozen_folds
    data, folds = gait_frozen_folds(seed=0)
    for fold in folds:
        model = make_my_labeler().fit(data.marker_arrays[fold.train_index])
        for condition in fold.conditions.values():
            predicted = model.predict(condition.frames)
            # compare with condition.labels
"""

from __future__ import annotations

import hashlib
import os
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from sklearn.model_selection import GroupKFold

from sklearn_mocap.frames import check_marker_arrays, csr_to_frames, frames_to_csr, markers_to_frames
from sklearn_mocap.simulation import simulate_frames

__all__ = [
    "MISLABELED_TRIAL",
    "FrozenCondition",
    "FrozenFold",
    "condition_name",
    "frozen_folds",
    "gait_frozen_folds",
]

#: Trial with a probable LHEE/LTOE mislabel: never trained on, always tested.
MISLABELED_TRIAL = "HC040A/Straight/HC040A14"
#: The walking trials, what the benchmarks fit and test on (load_gait loads the static trials too by default).
WALKS = ("Straight", "Turn")
#: Default cache folder of the frozen frames.
DEFAULT_CACHE_DIR = Path(os.environ.get("SKLEARN_MOCAP_FROZEN_CACHE", "/tmp/sklearn_mocap_frozen"))
#: Bump when the way frames are generated changes, so that old caches are ignored.
_FORMAT_VERSION = 2
_MEMORY_CACHE: dict = {}


def condition_name(n_occlusions: int, n_ghosts: int) -> str:
    """Key of a simulated condition, e.g. ``condition_name(4, 0) == "o4-g0"``."""
    return f"o{int(n_occlusions)}-g{int(n_ghosts)}"


@dataclass
class FrozenCondition:
    """The frozen test frames of one condition of one fold.

    Attributes
    ----------
    name : str
        ``"o{k}-g{g}"`` or ``"real"``.
    n_occlusions, n_ghosts : int or None
        The simulated occlusions and ghosts per frame; ``None`` for real clouds.
    frames : list of ndarray of shape (n_points, 3)
        Shuffled unlabeled points, ready for ``predict``.
    labels : list of ndarray of shape (n_points,)
        True marker index of every point, ``-1`` for no model marker.
    source_index : ndarray of int
        Row of the marker arrays (of the whole data set) each frame comes from.
    """

    name: str
    n_occlusions: int | None
    n_ghosts: int | None
    frames: list
    labels: list
    source_index: np.ndarray


@dataclass
class FrozenFold:
    """One person-grouped fold: who trains, who is tested, and the test frames.

    Attributes
    ----------
    fold : int
    train_index : ndarray of int
        Rows of the marker arrays to fit on (the mislabeled trial removed).
    test_index : ndarray of int
        All rows of the held-out people.
    held_out : tuple of str
        The held-out people.
    conditions : dict of str to FrozenCondition
        In the order: simulated conditions by occlusions then ghosts, then
        ``"real"`` and ``"real-markers"`` (when raw clouds were given).
    """

    fold: int
    train_index: np.ndarray
    test_index: np.ndarray
    held_out: tuple
    conditions: dict = field(default_factory=dict)


def content_digest(*parts) -> str:
    """A short content hash of arrays and plain values, for the cache key."""
    h = hashlib.sha1()
    for part in parts:
        if isinstance(part, np.ndarray):
            arr = np.ascontiguousarray(part)
            h.update(str((arr.dtype.str, arr.shape)).encode())
            h.update(arr.tobytes() if arr.dtype != object else repr(arr.tolist()).encode())
        else:
            h.update(repr(part).encode())
    return h.hexdigest()[:16]


def _condition_seed(seed: int, fold: int, name: str) -> int:
    """An independent, reproducible seed for one (fold, condition)."""
    sequence = np.random.SeedSequence([int(seed), int(fold), zlib.crc32(name.encode())])
    return int(sequence.generate_state(1)[0])


def _build(marker_arrays, groups, trials, raw_frames, raw_labels, *, seed, n_splits,
           occlusions, ghosts, ghost_mode, max_frames, repeats, max_real_frames, rigid_motion,
           exclude_from_training, vertical_axis):
    n_markers = marker_arrays.shape[1]
    complete = ~np.isnan(marker_arrays[:, :, 0]).any(axis=1)
    folds = []
    splits = GroupKFold(n_splits=n_splits).split(marker_arrays, groups=groups)
    for fold, (train, test) in enumerate(splits):
        if trials is not None:
            train = train[~np.isin(trials[train], list(exclude_from_training))]
        frozen = FrozenFold(fold, train, test, tuple(sorted({str(g) for g in groups[test]})))
        # One sample of complete frames per fold, shared by all simulated
        # conditions: they then differ only by occlusions and ghosts.
        pick_rng = np.random.default_rng(_condition_seed(seed, fold, "source"))
        candidates = test[complete[test]]
        if max_frames is not None and len(candidates) > max_frames:
            candidates = np.sort(pick_rng.choice(candidates, max_frames, replace=False))
        candidates = np.tile(candidates, repeats)
        for n_occ in occlusions:
            for n_gh in ghosts:
                name = condition_name(n_occ, n_gh)
                frames, labels = simulate_frames(
                    marker_arrays[candidates], n_occlusions=min(int(n_occ), n_markers),
                    n_ghosts=int(n_gh), ghost_mode=ghost_mode, rigid_motion=rigid_motion,
                    vertical_axis=vertical_axis, random_state=_condition_seed(seed, fold, name),
                )
                frozen.conditions[name] = FrozenCondition(name, int(n_occ), int(n_gh), frames, labels, candidates)
        if raw_frames is not None:
            rng = np.random.default_rng(_condition_seed(seed, fold, "real"))
            chosen = test
            if max_real_frames is not None and len(chosen) > max_real_frames:
                chosen = np.sort(rng.choice(chosen, max_real_frames, replace=False))
            frames, labels = [], []
            for i in chosen:
                # The file's trajectory order gives the labels away: shuffle.
                order = rng.permutation(len(raw_frames[i]))
                frames.append(np.ascontiguousarray(raw_frames[i][order], dtype=np.float64))
                labels.append(np.asarray(raw_labels[i])[order].astype(np.int64))
            frozen.conditions["real"] = FrozenCondition("real", None, None, frames, labels, chosen)
            # The same frames with only the model markers: real gaps, no other point.
            frames, labels = markers_to_frames(
                marker_arrays[chosen], random_state=_condition_seed(seed, fold, "real-markers")
            )
            frozen.conditions["real-markers"] = FrozenCondition("real-markers", None, None, frames, labels, chosen)
        folds.append(frozen)
    return folds


def _save(path: Path, folds) -> None:
    store = {"n_folds": np.array(len(folds))}
    for f in folds:
        p = f"f{f.fold}"
        store[f"{p}_train"] = f.train_index
        store[f"{p}_test"] = f.test_index
        store[f"{p}_held_out"] = np.array(f.held_out)
        store[f"{p}_conditions"] = np.array(list(f.conditions))
        for name, c in f.conditions.items():
            points, offsets = frames_to_csr(c.frames, check=False)
            store[f"{p}_{name}_points"] = points
            store[f"{p}_{name}_offsets"] = offsets
            labels = np.concatenate(c.labels) if c.labels else np.empty(0, np.int64)
            store[f"{p}_{name}_labels"] = labels.astype(np.int64)
            store[f"{p}_{name}_source"] = c.source_index
            store[f"{p}_{name}_counts"] = np.array(
                [-1 if c.n_occlusions is None else c.n_occlusions, -1 if c.n_ghosts is None else c.n_ghosts]
            )
    path.parent.mkdir(parents=True, exist_ok=True)
    # Write then rename, so that a concurrent reader never sees half a file.
    tmp = path.with_name(f"{path.stem}.{os.getpid()}.tmp.npz")
    np.savez(tmp, **store)
    os.replace(tmp, path)


def _load(path: Path):
    folds = []
    with np.load(path, allow_pickle=False) as store:
        for k in range(int(store["n_folds"])):
            p = f"f{k}"
            fold = FrozenFold(k, store[f"{p}_train"], store[f"{p}_test"], tuple(store[f"{p}_held_out"].tolist()))
            for name in store[f"{p}_conditions"].tolist():
                offsets = store[f"{p}_{name}_offsets"]
                frames = [np.ascontiguousarray(f) for f in csr_to_frames(store[f"{p}_{name}_points"], offsets)]
                labels_flat = store[f"{p}_{name}_labels"]
                labels = [labels_flat[offsets[i]:offsets[i + 1]].copy() for i in range(len(offsets) - 1)]
                n_occ, n_gh = (int(v) for v in store[f"{p}_{name}_counts"])
                fold.conditions[name] = FrozenCondition(
                    name, None if n_occ < 0 else n_occ, None if n_gh < 0 else n_gh,
                    frames, labels, store[f"{p}_{name}_source"],
                )
            folds.append(fold)
    return folds


def frozen_folds(marker_arrays, groups, *, trials=None, raw_frames=None, raw_labels=None, seed=0,
                 n_splits=4, occlusions=range(6), ghosts=range(4), ghost_mode="volume",
                 max_frames=500, repeats=1, max_real_frames=None, rigid_motion=True,
                 exclude_from_training=(MISLABELED_TRIAL,), vertical_axis=2,
                 cache_dir=DEFAULT_CACHE_DIR):
    """Person-grouped folds with one frozen set of test frames per condition.

    Parameters
    ----------
    marker_arrays : ndarray of shape (n_frames, n_markers, 3)
        Labeled frames, NaN for absent markers.
    groups : array-like of str of shape (n_frames,)
        Person of every frame: folds never split a person.
    trials : array-like of str of shape (n_frames,), optional
        Trial of every frame, to leave ``exclude_from_training`` out of training.
    raw_frames, raw_labels : list of ndarray, optional
        The recorded cloud of every row and the model-marker index of every
        point (``-1`` for none), for the ``"real"`` condition.
    seed : int, default=0
        Drives every random choice; the same seed gives the same frames.
    n_splits : int, default=4
        Folds of ``GroupKFold``.
    occlusions, ghosts : iterable of int, default=range(6), range(4)
        The grid of simulated conditions.
    ghost_mode : {'volume', 'near'}, default='volume'
    max_frames : int or None, default=500
        Complete held-out frames sampled per fold (without replacement) as the
        source of every simulated condition; ``None`` uses all.
    repeats : int, default=1
        Every source frame enters each simulated condition this many times,
        each time with its own occlusions, ghosts and motion (the paper's
        16,384 test frames are more than the held-out people's frames).
    max_real_frames : int or None, default=None
        Raw clouds sampled per fold for ``"real"``; ``None`` uses all of the
        held-out people's frames.
    rigid_motion : bool, default=True
        Turn every simulated frame about the vertical axis and move it.
    exclude_from_training : sequence of str, default=(MISLABELED_TRIAL,)
        Trials removed from every ``train_index`` (they stay in the tests).
    vertical_axis : int, default=2
        The data's vertical axis (gait-mcgill is z-up).
    cache_dir : path-like or None
        Folder of the ``.npz`` cache; ``None`` keeps the frames in memory only.

    Returns
    -------
    folds : list of FrozenFold
    """
    marker_arrays = check_marker_arrays(marker_arrays)
    groups = np.asarray(groups)
    trials = None if trials is None else np.asarray(trials)
    if (raw_frames is None) != (raw_labels is None):
        raise ValueError("Give both raw_frames and raw_labels, or neither.")
    options = dict(
        seed=int(seed), n_splits=int(n_splits), occlusions=tuple(int(o) for o in occlusions),
        ghosts=tuple(int(g) for g in ghosts), ghost_mode=ghost_mode, max_frames=max_frames, repeats=int(repeats),
        max_real_frames=max_real_frames, rigid_motion=bool(rigid_motion),
        exclude_from_training=tuple(exclude_from_training), vertical_axis=int(vertical_axis),
    )
    raw_key = ()
    if raw_frames is not None:
        raw_points, raw_offsets = frames_to_csr(raw_frames, check=False)
        raw_key = (raw_points, raw_offsets, np.concatenate([np.asarray(l) for l in raw_labels]))
    key = content_digest(_FORMAT_VERSION, marker_arrays, groups.astype(str),
                  trials.astype(str) if trials is not None else None, *raw_key, sorted(options.items()))
    if key in _MEMORY_CACHE:
        return _MEMORY_CACHE[key]
    path = None if cache_dir is None else Path(cache_dir) / f"frozen-{key}.npz"
    if path is not None and path.exists():
        folds = _load(path)
    else:
        folds = _build(marker_arrays, groups, trials, raw_frames, raw_labels, **options)
        if path is not None:
            _save(path, folds)
    _MEMORY_CACHE[key] = folds
    return folds


def gait_frozen_folds(seed=0, *, path=None, **options):
    """Load gait-mcgill (walking trials) and return ``(data, frozen_folds(...))``.

    Parameters
    ----------
    seed : int, default=0
    path : path-like, optional
        The data folder; default :func:`sklearn_mocap.datasets.gait_mcgill_path`.
    **options
        Passed to :func:`frozen_folds` (``max_frames``, ``occlusions``, ...).

    Returns
    -------
    data : Bunch
        What :func:`sklearn_mocap.datasets.load_gait` returns.
    folds : list of FrozenFold
    """
    from sklearn_mocap.datasets import gait_mcgill_path, load_gait

    data = load_gait(gait_mcgill_path(required=True) if path is None else path, trial_types=WALKS)
    folds = frozen_folds(
        data.marker_arrays, data.groups, trials=data.trials, raw_frames=data.frames,
        raw_labels=data.labels, seed=seed, vertical_axis=data.model.axis, **options,
    )
    return data, folds

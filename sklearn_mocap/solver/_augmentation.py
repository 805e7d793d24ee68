"""Training sets for a solver's verifier: mining clouds, clutter, and scaled and placed copies of the frames.

A partial solver learns from labeled marker arrays. :func:`_mining_frames`
makes the clouds hard-negative mining searches (markers removed, stray points
and the frames' own recorded clutter added); :func:`_scaled_copies` and
:func:`_placed_copies` add copies of the training frames as another person's
size or another clinician's marker placement would give them, and
:func:`_foot_placed_copies` copies with the foot markers put elsewhere on the
foot, as another lab's protocol puts them.
"""

from __future__ import annotations

import numpy as np

from ..frames import frames_to_csr
from ..simulation import _marker_centroids, simulate_frames


#: Clutter points added to a mining cloud: those nearest to the frame's markers
#: (the ones a wrong labeling can use; far ones only cost search nodes, and
#: twice as many labeled raw clouds worse, see docs/user_guide/design_decisions.rst).
_MAX_CLUTTER = 8


def _mining_frames(marker_arrays, n_frames, n_occlusions, rng, n_ghosts=0, min_occlusions=0, clutter=None,
                   max_clutter=_MAX_CLUTTER):
    """CSR clouds of training frames and their true labels (``-1`` for ghosts).

    Every frame gets ``min_occlusions``..``n_occlusions`` markers removed and
    0..``n_ghosts`` stray points ("volume" ghosts) added, uniformly.
    ``clutter`` (one ``(k_i, 3)`` array per row of ``marker_arrays``, see
    :func:`_check_clutter`) adds each picked frame's own recorded non-model
    points, labelled ``-1``, shuffled in with the markers: the ``max_clutter``
    nearest to its markers, ``None`` for all of them.
    """
    usable = np.flatnonzero((~np.isnan(marker_arrays[:, :, 0])).sum(axis=1) >= 2)
    pick = usable if usable.size <= n_frames else np.sort(rng.choice(usable, n_frames, replace=False))
    k = rng.randint(min_occlusions, n_occlusions + 1, size=pick.size)
    # Drawn only when asked, so that callers without ghosts see the same frames as before.
    ghosts = rng.randint(0, n_ghosts + 1, size=pick.size) if n_ghosts else 0
    frames, labels = simulate_frames(
        marker_arrays[pick], n_occlusions=k, n_ghosts=ghosts, ghost_mode="volume", random_state=rng
    )
    if clutter is not None:
        frames, labels = _add_clutter(frames, labels, [clutter[i] for i in pick], rng, max_clutter)
    points, offsets = frames_to_csr(frames)
    truth = np.concatenate(labels) if labels else np.empty(0, dtype=np.int64)
    return points, offsets, truth


def _check_clutter(clutter, n_frames):
    """Validate ``clutter``: one ``(k_i, 3)`` array of non-model points per training frame, or None."""
    if clutter is None:
        return None
    if len(clutter) != n_frames:
        raise ValueError(f"clutter must hold one array of points per frame ({n_frames}); got {len(clutter)}.")
    out = []
    for c in clutter:
        c = np.asarray(c, dtype=np.float64).reshape(-1, 3)
        out.append(np.ascontiguousarray(c[np.isfinite(c).all(axis=1)]))
    return out


def _add_clutter(frames, labels, clutter, rng, max_clutter=_MAX_CLUTTER):
    """Each frame with its ``max_clutter`` clutter points nearest to its markers (label ``-1``; ``None``: all) appended, shuffled."""
    out_frames, out_labels = [], []
    for f, lab, c in zip(frames, labels, clutter):
        if len(c) and len(f):
            if max_clutter is not None and len(c) > max_clutter:
                near = np.sqrt(((c[:, None, :] - f[None, :, :]) ** 2).sum(axis=2)).min(axis=1)
                c = c[np.sort(np.argsort(near, kind="stable")[:max_clutter])]
            f = np.concatenate([f, c])
            lab = np.concatenate([lab, np.full(len(c), -1, dtype=lab.dtype)])
            order = rng.permutation(len(f))
            f, lab = f[order], lab[order]
        out_frames.append(f)
        out_labels.append(lab)
    return out_frames, out_labels


def _check_scale_factors(factors):
    """``scale_augmentation`` as a 1-D array of positive factors."""
    factors = np.asarray(factors, dtype=np.float64).reshape(-1)
    if not np.all(np.isfinite(factors) & (factors > 0)):
        raise ValueError(f"scale_augmentation must hold positive finite factors; got {factors.tolist()}.")
    return factors


def _scaled_copies(marker_arrays, groups, clutter, factors):
    """The training frames followed by a copy of them scaled by each factor about the frame's centroid.

    The copies keep their person (``groups``) and carry their own clutter
    scaled about the same point, so a copy is the same capture of a
    smaller or larger person. Only the features in millimetres
    (distances, height differences) change.
    """
    # A frame without markers is scaled about the origin (it teaches nothing either way).
    centre = _marker_centroids(marker_arrays)
    arrays = [marker_arrays]
    scaled_clutter = None if clutter is None else list(clutter)
    for factor in factors:
        arrays.append(centre[:, None, :] + factor * (marker_arrays - centre[:, None, :]))
        if clutter is not None:
            scaled_clutter += [middle + factor * (points - middle) for points, middle in zip(clutter, centre)]
    groups = None if groups is None else np.tile(groups, len(arrays))
    return np.concatenate(arrays), groups, scaled_clutter


def _check_placement_shifts(shifts):
    """``placement_augmentation`` as a 1-D array of finite shifts (millimetres)."""
    shifts = np.asarray(shifts, dtype=np.float64).reshape(-1)
    if not np.all(np.isfinite(shifts)):
        raise ValueError(f"placement_augmentation must hold finite shifts in millimetres; got {shifts.tolist()}.")
    return shifts


def _placed_copies(marker_arrays, groups, clutter, shifts, segments):
    """Copies of the training frames with every segment marker moved along its segment by each shift.

    ``segments`` rows are ``[marker, lower, upper]``
    (:attr:`~sklearn_mocap.markers.MarkerModel.placement_segments`); a
    positive shift moves the marker that many millimetres towards the upper
    end. A copy is the same capture with the thigh or tibia marker put
    higher or lower on the leg, as another clinician would (the placement
    is not anatomical); it keeps its person and its clutter. A marker
    whose segment end is absent in a frame stays where it was.
    """
    marker, lower, upper = segments.T
    with np.errstate(invalid="ignore", divide="ignore"):
        along = marker_arrays[:, upper] - marker_arrays[:, lower]
        along /= np.linalg.norm(along, axis=2, keepdims=True)
    arrays = []
    for shift in shifts:
        copy = marker_arrays.copy()
        moved = marker_arrays[:, marker] + shift * along
        copy[:, marker] = np.where(np.isfinite(moved), moved, marker_arrays[:, marker])
        arrays.append(copy)
    groups = None if groups is None else np.tile(groups, len(arrays))
    clutter = None if clutter is None else list(clutter) * len(arrays)
    return np.concatenate(arrays), groups, clutter


#: The foot markers of each side (Plug-in Gait names): ankle, heel, toe. The foot
#: placement augmentation moves those the model has, in the plane of the foot.
_FOOT_MARKERS = ("ANK", "HEE", "TOE")


def _check_foot_shifts(shifts):
    """``foot_placement_augmentation`` as a 1-D array of positive finite radii (millimetres)."""
    shifts = np.asarray(shifts, dtype=np.float64).reshape(-1)
    if not np.all(np.isfinite(shifts) & (shifts > 0)):
        raise ValueError(
            f"foot_placement_augmentation must hold positive finite shifts in millimetres; got {shifts.tolist()}."
        )
    return shifts


def foot_markers(names):
    """Marker indices ``[ankle, heel, toe]``, a row per side with a heel and a toe in ``names`` (``-1``: no ankle)."""
    position = {n: j for j, n in enumerate(names)}
    rows = []
    for side in ("L", "R"):
        ankle, heel, toe = (position.get(side + n, -1) for n in _FOOT_MARKERS)
        if heel >= 0 and toe >= 0:
            rows.append((ankle, heel, toe))
    return np.array(rows, dtype=np.int64).reshape(-1, 3)


def _foot_placed_copies(marker_arrays, groups, clutter, shifts, feet, vertical_axis, rng):
    """Copies of the training frames with every foot marker moved in the foot's sagittal plane.

    ``feet`` rows are ``[ankle, heel, toe]`` (:func:`foot_markers`). The
    plane of a foot is spanned by its heel-to-toe direction and the vertical
    axis; for each shift ``s`` a copy moves every foot marker of every frame
    by its own random offset, uniform in ``[-s, s]`` along each of the two
    directions. A copy is the same capture with the ankle, heel and toe
    markers put higher, lower, further forward or back on the foot, as
    another lab's protocol puts them (the ratios of the foot's lengths are
    what such a placement changes, and what the verifier's checks on the
    foot learn). A foot whose heel or toe is absent stays where it was; a
    copy keeps its person and its clutter.
    """
    up = np.zeros(3)
    up[vertical_axis] = 1.0
    arrays = []
    for shift in shifts:
        copy = marker_arrays.copy()
        for ankle, heel, toe in feet:
            forward = marker_arrays[:, toe] - marker_arrays[:, heel]
            forward -= (forward @ up)[:, None] * up
            with np.errstate(invalid="ignore", divide="ignore"):
                forward /= np.linalg.norm(forward, axis=1, keepdims=True)
            for marker in (ankle, heel, toe):
                if marker < 0:
                    continue
                along, lift = rng.uniform(-shift, shift, size=(2, len(marker_arrays)))
                moved = marker_arrays[:, marker] + along[:, None] * forward + lift[:, None] * up
                copy[:, marker] = np.where(np.isfinite(moved), moved, marker_arrays[:, marker])
        arrays.append(copy)
    groups = None if groups is None else np.tile(groups, len(arrays))
    clutter = None if clutter is None else list(clutter) * len(arrays)
    return np.concatenate(arrays), groups, clutter


def _joined(first, second):
    """Two training sets ``(marker_arrays, groups, clutter)`` as one."""
    arrays = np.concatenate([first[0], second[0]])
    groups = None if first[1] is None else np.concatenate([first[1], second[1]])
    clutter = None if first[2] is None else list(first[2]) + list(second[2])
    return arrays, groups, clutter


"""Peer labelers (issue 7): the baselines that sklearn-mocap is compared with.

Three small scikit-learn-style labelers, each what an engineer or a
commercial system would do, fitted on labeled marker arrays and labeling
unlabeled clouds frame by frame:

:class:`TemplateHungarian`
    The classical first try: a mean marker template (centred, heading and
    size normalised by Procrustes; optionally k-means pose templates),
    aligned to the cloud by trimmed ICP with restarts about the vertical
    axis (yaw, uniform scale about the floor, horizontal translation), then
    the Hungarian method with a gating distance.
:class:`PointClassifierHungarian`
    Per-point features invariant to rotation about the vertical axis but not
    to reflection, a gradient-boosted classifier (one class per marker plus
    "no marker") trained on simulated clouds of randomly rescaled training
    frames, optionally a second stage that adds the point's coordinates in
    the body frame that the first stage suggests, and the log-probabilities
    as the costs of one assignment per frame.
:class:`DistanceRangeTemplate`
    Cortex / AIM style: the min/max of every marker-pair distance over the
    training frames, stretched by 15 %, and a backtracking search for the
    assignments that respect every range, allowing occlusions and keeping
    the ones that assign the most markers. It has no notion of left and
    right.

Common interface: ``fit(marker_arrays, groups=None)`` with marker arrays of
shape ``(n_frames, n_markers, 3)`` (NaN rows for absent markers; ``groups`` is
accepted for the cross-validation API and not used) and ``predict(frames)``
returning one label array per frame (marker index, ``-1`` for a point left
unlabeled). A marker that gets no point is declared occluded. All of them
know which axis is vertical (``vertical_axis``, gait-mcgill is z-up) and
work internally z-up.

These live in ``benchmarks/`` on purpose: they are yardsticks, not part of
the package. ``bench_peers.py`` compares them on frozen test frames.
"""

from __future__ import annotations

import math
import numbers
import warnings

import numpy as np
from numba import njit
from scipy.optimize import linear_sum_assignment
from sklearn.base import BaseEstimator
from sklearn.cluster import KMeans
from sklearn.ensemble import HistGradientBoostingClassifier
from sklearn.utils import check_random_state
from sklearn.utils.validation import check_is_fitted

from sklearn_mocap.frames import check_frames, check_marker_arrays, frames_to_csr
from sklearn_mocap.simulation import simulate_frames

__all__ = [
    "DistanceRangeTemplate",
    "PointClassifierHungarian",
    "TemplateHungarian",
    "POINT_FEATURE_NAMES",
    "point_features",
]

#: Cost that forbids a cell of an assignment matrix (finite: scipy rejects
#: matrices without a feasible assignment of finite cost).
_FORBIDDEN = 1e9


# --------------------------------------------------------------------------
# Shared helpers
# --------------------------------------------------------------------------

def _axis_index(vertical_axis) -> int:
    names = {"x": 0, "y": 1, "z": 2}
    if isinstance(vertical_axis, str) and vertical_axis.lower() in names:
        return names[vertical_axis.lower()]
    if isinstance(vertical_axis, numbers.Integral) and not isinstance(vertical_axis, bool) and 0 <= vertical_axis <= 2:
        return int(vertical_axis)
    raise ValueError(f"vertical_axis must be 'x', 'y', 'z' or 0, 1, 2; got {vertical_axis!r}.")


def _z_up_order(vertical_axis) -> np.ndarray:
    """Coordinate order that puts the vertical axis last.

    A cyclic permutation, so the frame stays right-handed and chirality
    (left versus right) is kept.
    """
    v = _axis_index(vertical_axis)
    return np.array([(v + 1) % 3, (v + 2) % 3, v])


def _frames_z_up(frames, vertical_axis) -> list:
    order = _z_up_order(vertical_axis)
    return [np.ascontiguousarray(f[:, order]) for f in check_frames(frames)]


def _markers_z_up(marker_arrays, vertical_axis) -> np.ndarray:
    arr = check_marker_arrays(marker_arrays)
    return np.ascontiguousarray(arr[..., _z_up_order(vertical_axis)])


def _horizontal_median(points, n_iterations=10):
    """Geometric median of the horizontal coordinates of padded frames (Weiszfeld iterations).

    Unlike the coordinate-wise median it turns with the cloud, so features
    measured from it stay invariant to rotation about the vertical axis, and
    unlike the mean it is not dragged far by a few stray points.

    Parameters
    ----------
    points : ndarray of shape (n_frames, n_max, 3)
        Z-up, NaN rows are padding.

    Returns
    -------
    centre : ndarray of shape (n_frames, 2)
        NaN for frames without points.
    """
    xy = points[:, :, :2]
    valid = ~np.isnan(xy[:, :, 0])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # frames without points
        centre = np.nanmean(xy, axis=1)
    for _ in range(n_iterations):
        distance = np.linalg.norm(xy - centre[:, None, :], axis=2)
        weight = np.where(valid, 1.0 / np.maximum(np.nan_to_num(distance, nan=1.0), 1.0), 0.0)
        total = weight.sum(axis=1, keepdims=True)
        with np.errstate(invalid="ignore", divide="ignore"):
            centre = (np.nan_to_num(xy) * weight[:, :, None]).sum(axis=1) / total
    return centre


def _assignment_to_labels(n_points: int, point_of_marker) -> np.ndarray:
    """Per-point labels from ``point_of_marker[j]`` (point index, or -1 for occluded)."""
    labels = np.full(n_points, -1, dtype=np.int64)
    for marker, point in enumerate(point_of_marker):
        if point >= 0:
            labels[point] = marker
    return labels


# --------------------------------------------------------------------------
# 1. Template + ICP + Hungarian
# --------------------------------------------------------------------------

@njit(cache=True)
def _fit_yaw_similarity(source, target, weight, scale_low, scale_high, keep_floor):
    """Scale, yaw and translation minimising ``sum w |s R(yaw) a + t - b|^2`` (z up).

    The Umeyama / Kabsch solution restricted to rotations about the vertical
    axis: people stand upright, so tilting the template only adds ways to
    fit wrongly. A positive scale and a proper rotation never reflect, so a
    fit cannot swap left and right. With ``keep_floor`` the vertical
    translation is 0 (heights are above the lab floor and scale about it):
    otherwise, when the upper markers are occluded, a shrunken template slid
    down one segment fits the lower ones as well as the right pose.

    Returns
    -------
    ok : bool
        False when fewer than two weighted pairs carry the fit.
    scale, yaw, tx, ty, tz : float
    """
    total = 0.0
    ma = np.zeros(3)
    mb = np.zeros(3)
    for i in range(source.shape[0]):
        total += weight[i]
        for k in range(3):
            ma[k] += weight[i] * source[i, k]
            mb[k] += weight[i] * target[i, k]
    if total < 2.0:
        return False, 1.0, 0.0, 0.0, 0.0, 0.0
    ma /= total
    mb /= total
    if keep_floor:
        ma[2] = 0.0
        mb[2] = 0.0
    sxx = 0.0
    sxy = 0.0
    szz = 0.0
    saa = 0.0
    for i in range(source.shape[0]):
        w = weight[i]
        if w == 0.0:
            continue
        ax, ay, az = source[i, 0] - ma[0], source[i, 1] - ma[1], source[i, 2] - ma[2]
        bx, by, bz = target[i, 0] - mb[0], target[i, 1] - mb[1], target[i, 2] - mb[2]
        sxx += w * (ax * bx + ay * by)
        sxy += w * (ax * by - ay * bx)
        szz += w * az * bz
        saa += w * (ax * ax + ay * ay + az * az)
    if saa <= 0.0:
        return False, 1.0, 0.0, 0.0, 0.0, 0.0
    yaw = math.atan2(sxy, sxx)
    c, s = math.cos(yaw), math.sin(yaw)
    scale = (c * sxx + s * sxy + szz) / saa
    scale = min(max(scale, scale_low), scale_high)
    tx = mb[0] - scale * (c * ma[0] - s * ma[1])
    ty = mb[1] - scale * (s * ma[0] + c * ma[1])
    tz = mb[2] - scale * ma[2]
    return True, scale, yaw, tx, ty, tz


@njit(cache=True)
def _apply_yaw_similarity(points, scale, yaw, tx, ty, tz):
    c, s = math.cos(yaw), math.sin(yaw)
    out = np.empty_like(points)
    for i in range(points.shape[0]):
        x, y, z = points[i, 0], points[i, 1], points[i, 2]
        out[i, 0] = scale * (c * x - s * y) + tx
        out[i, 1] = scale * (s * x + c * y) + ty
        out[i, 2] = scale * z + tz
    return out


@njit(cache=True)
def _align_frames_to_reference(frames, reference, present, keep_floor):
    """Bring every frame onto ``reference`` (Procrustes step of the template fit)."""
    out = np.full_like(frames, np.nan)
    weight = np.empty(frames.shape[1])
    for f in range(frames.shape[0]):
        source = frames[f].copy()
        for j in range(frames.shape[1]):
            weight[j] = 1.0 if present[f, j] else 0.0
            if not present[f, j]:
                source[j] = 0.0
        ok, scale, yaw, tx, ty, tz = _fit_yaw_similarity(source, reference, weight, 1e-3, 1e3, keep_floor)
        if ok:
            moved = _apply_yaw_similarity(source, scale, yaw, tx, ty, tz)
            for j in range(frames.shape[1]):
                if present[f, j]:
                    out[f, j] = moved[j]
    return out


@njit(cache=True)
def _icp(template, cloud, scale, yaw, tx, ty, tz, n_iterations, gate, scale_low, scale_high, keep_floor):
    """Trimmed nearest-neighbour ICP of the template onto the cloud.

    Template markers whose nearest point is further than a threshold are left
    out of the next fit (occluded marker or wrong pose); the threshold
    shrinks from three gates to one, so that a rough start can still pull
    in. Returns the truncated cost ``sum min(d, gate)^2`` of the final pose
    and the pose.
    """
    m, n = template.shape[0], cloud.shape[0]
    weight = np.zeros(m)
    target = np.zeros((m, 3))
    nearest_d = np.zeros(m)
    for it in range(n_iterations + 1):
        moved = _apply_yaw_similarity(template, scale, yaw, tx, ty, tz)
        for i in range(m):
            best, best_j = np.inf, 0
            for j in range(n):
                d = 0.0
                for k in range(3):
                    diff = moved[i, k] - cloud[j, k]
                    d += diff * diff
                if d < best:
                    best, best_j = d, j
            nearest_d[i] = math.sqrt(best)
            for k in range(3):
                target[i, k] = cloud[best_j, k]
        if it == n_iterations:
            break
        progress = min(1.0, it / max(1.0, 0.5 * n_iterations))
        trim = gate * (3.0 - 2.0 * progress)
        for i in range(m):
            weight[i] = 1.0 if nearest_d[i] < trim else 0.0
        ok, s2, y2, x2, y2t, z2 = _fit_yaw_similarity(template, target, weight, scale_low, scale_high, keep_floor)
        if not ok:
            break
        step = abs(s2 - scale) + abs(y2 - yaw) + abs(x2 - tx) * 1e-3 + abs(y2t - ty) * 1e-3 + abs(z2 - tz) * 1e-3
        scale, yaw, tx, ty, tz = s2, y2, x2, y2t, z2
        if step < 1e-6 and progress >= 1.0:
            break
    cost = 0.0
    for i in range(m):
        d = min(nearest_d[i], gate)
        cost += d * d
    return cost, scale, yaw, tx, ty, tz


@njit(cache=True)
def _best_alignment(templates, cloud, headings, scale0, center_x, center_y, n_iterations, gate,
                    scale_low, scale_high, n_coarse_iterations, n_keep, keep_floor):
    """ICP from every template and start heading; the lowest-cost pose wins.

    Coarse to fine: every start runs ``n_coarse_iterations`` first, and only
    the ``n_keep`` cheapest continue for ``n_iterations`` more (most starts
    are hopeless after a few steps; the survivors need the full refinement).

    Returns
    -------
    cost, template index, scale, yaw, tx, ty, tz
    """
    n_starts = templates.shape[0] * headings.shape[0]
    coarse = np.empty((n_starts, 6))
    costs = np.empty(n_starts)
    for k in range(templates.shape[0]):
        for h in range(headings.shape[0]):
            # Templates are centred horizontally: start with their centre on
            # the cloud's median; heights scale about the floor.
            cost, s, y, tx, ty, tz = _icp(templates[k], cloud, scale0, headings[h], center_x, center_y, 0.0,
                                          n_coarse_iterations, gate, scale_low, scale_high, keep_floor)
            row = k * headings.shape[0] + h
            costs[row] = cost
            coarse[row, 0], coarse[row, 1], coarse[row, 2] = s, y, tx
            coarse[row, 3], coarse[row, 4], coarse[row, 5] = ty, tz, k
    best = (np.inf, 0, 1.0, 0.0, 0.0, 0.0, 0.0)
    for row in np.argsort(costs)[:n_keep]:
        k = int(coarse[row, 5])
        cost, s, y, tx, ty, tz = _icp(templates[k], cloud, coarse[row, 0], coarse[row, 1], coarse[row, 2],
                                      coarse[row, 3], coarse[row, 4], n_iterations, gate, scale_low, scale_high,
                                      keep_floor)
        if cost < best[0]:
            best = (cost, k, s, y, tx, ty, tz)
    return best


def _procrustes_mean(arr, min_markers, max_frames, rng, keep_floor=True, n_iterations=5):
    """Mean pose of z-up training frames by Procrustes restricted to rotations about the vertical.

    Every frame with at least ``min_markers`` present markers (at most
    ``max_frames`` of them, sampled) is brought onto the current mean by
    scale, yaw and translation, and the mean is recomputed, ``n_iterations``
    times. The mean is then scaled to the median training size (RMS radius
    about the centroid), so that a fitted scale of 1 means "a typical person".

    Returns
    -------
    reference : ndarray of shape (n_markers, 3)
        Centred horizontally, heights about the floor.
    aligned : ndarray of shape (n_used, n_markers, 3)
        The used frames on the mean (NaN where absent), at the same size.
    mask : ndarray of bool of shape (n_used, n_markers)
        Present markers of the used frames.
    """
    present = ~np.isnan(arr[:, :, 0])
    complete = present.all(axis=1)
    if not complete.any():
        raise ValueError("Fitting a template needs at least one training frame with every marker present.")
    usable = np.flatnonzero(present.sum(axis=1) >= min_markers)
    if len(usable) > max_frames:
        usable = np.sort(rng.choice(usable, max_frames, replace=False))
    frames, mask = arr[usable], present[usable]
    reference = arr[np.flatnonzero(complete)[0]].copy()
    for _ in range(n_iterations):
        reference[:, :2] -= reference[:, :2].mean(axis=0)
        aligned = _align_frames_to_reference(frames, reference, mask, keep_floor)
        reference = np.nanmean(aligned, axis=0)
    reference[:, :2] -= reference[:, :2].mean(axis=0)
    centred = arr[complete] - arr[complete].mean(axis=1, keepdims=True)
    typical = np.median(np.sqrt((centred ** 2).sum(axis=2).mean(axis=1)))
    ref_centred = reference - reference.mean(axis=0)
    factor = typical / np.sqrt((ref_centred ** 2).sum(axis=1).mean())
    return reference * factor, aligned * factor, mask


class TemplateHungarian(BaseEstimator):
    """Mean-template alignment (ICP with restarts) plus Hungarian assignment with a gate.

    ``fit`` brings the training frames onto a common pose by generalised
    Procrustes restricted to rotations about the vertical axis (plus scale
    and translation, so that children and adults share one template) and
    averages them: one mean template, or ``n_templates`` pose templates by
    k-means on the aligned complete frames (walking swings the legs far from
    the mean pose). ``predict`` aligns every template to the cloud by trimmed
    ICP started from ``n_headings`` headings, keeps the best pose, and assigns
    points to markers with :func:`scipy.optimize.linear_sum_assignment`: a
    marker whose nearest affordable point is further than
    ``gating_distance`` is declared occluded, a point that no marker takes is
    left unlabeled. The assignment is refined ``n_refinements`` times by
    refitting the pose on the assigned pairs.

    Parameters
    ----------
    n_templates : int, default=1
        1 = the mean template; more = k-means pose templates.
    gating_distance : float, default=100.0
        Largest distance (mm) between an aligned template marker and its point.
    n_headings : int, default=8
        ICP restarts, evenly spaced headings about the vertical axis.
    n_icp_iterations : int, default=20
        ICP iterations of the ``n_keep`` best starts.
    n_coarse_iterations : int, default=5
        ICP iterations of every start (templates x headings) before the
        best ``n_keep`` are refined.
    n_keep : int, default=6
    n_refinements : int, default=2
    scale_range : (float, float), default=(0.55, 1.6)
        Allowed scale of the template (fitted at the median training size).
    keep_floor : bool, default=True
        Heights are above the lab floor (vertical coordinate 0): the pose
        scales them about it and never shifts them. False fits a vertical
        offset too.
    min_markers : int, default=10
        Training frames with fewer present markers are not used.
    max_fit_frames : int, default=6000
        Training frames used at most (a random sample).
    vertical_axis : {'x', 'y', 'z'} or int, default=2
    random_state : int, RandomState instance or None, default=None

    Attributes
    ----------
    templates_ : ndarray of shape (n_templates, n_markers, 3)
        Z-up, centred horizontally, heights above the floor.
    n_markers_ : int
    """

    def __init__(self, n_templates=1, gating_distance=100.0, n_headings=8, n_icp_iterations=20,
                 n_coarse_iterations=5, n_keep=6, n_refinements=2, scale_range=(0.55, 1.6), keep_floor=True,
                 min_markers=10, max_fit_frames=6000, vertical_axis=2, random_state=None):
        self.n_templates = n_templates
        self.gating_distance = gating_distance
        self.n_headings = n_headings
        self.n_icp_iterations = n_icp_iterations
        self.n_coarse_iterations = n_coarse_iterations
        self.n_keep = n_keep
        self.n_refinements = n_refinements
        self.scale_range = scale_range
        self.keep_floor = keep_floor
        self.min_markers = min_markers
        self.max_fit_frames = max_fit_frames
        self.vertical_axis = vertical_axis
        self.random_state = random_state

    def fit(self, marker_arrays, groups=None):
        """Build the template(s) from labeled marker arrays.

        Parameters
        ----------
        marker_arrays : ndarray of shape (n_frames, n_markers, 3)
            NaN rows for absent markers.
        groups : ignored
            Accepted for the cross-validation API.

        Returns
        -------
        self
        """
        arr = _markers_z_up(marker_arrays, self.vertical_axis)
        rng = check_random_state(self.random_state)
        reference, aligned, mask = _procrustes_mean(arr, self.min_markers, self.max_fit_frames, rng, self.keep_floor)
        full = aligned[mask.all(axis=1)]
        if self.n_templates <= 1 or len(full) < self.n_templates:
            templates = reference[None]
        else:
            km = KMeans(n_clusters=self.n_templates, n_init=3, random_state=rng.randint(2**31 - 1))
            km.fit(full.reshape(len(full), -1))
            templates = km.cluster_centers_.reshape(self.n_templates, -1, 3)
        templates = templates.copy()
        templates[:, :, :2] -= templates[:, :, :2].mean(axis=1, keepdims=True)
        self.templates_ = np.ascontiguousarray(templates)
        self.n_markers_ = arr.shape[1]
        return self

    def _assign(self, moved, cloud):
        """Gated Hungarian assignment: rows markers, columns points then one dummy per marker."""
        m, n = moved.shape[0], cloud.shape[0]
        squared = ((moved[:, None, :] - cloud[None, :, :]) ** 2).sum(axis=2)
        gate2 = float(self.gating_distance) ** 2
        cost = np.full((m, n + m), _FORBIDDEN)
        cost[:, :n] = np.where(squared <= gate2, squared, _FORBIDDEN)
        # Occluded costs the gate: a marker takes a point only when it is nearer.
        cost[np.arange(m), n + np.arange(m)] = gate2
        rows, cols = linear_sum_assignment(cost)
        point_of_marker = np.full(m, -1, dtype=np.int64)
        taken = cols < n
        point_of_marker[rows[taken]] = cols[taken]
        return point_of_marker

    def predict(self, frames):
        """Label every point of every frame.

        Parameters
        ----------
        frames : list of array-like of shape (n_points, 3) or padded 3-D array

        Returns
        -------
        labels : list of ndarray of int64
            Marker index of every point, -1 for unlabeled.
        """
        check_is_fitted(self, "templates_")
        headings = np.linspace(0.0, 2 * np.pi, int(self.n_headings), endpoint=False)
        gate = float(self.gating_distance)
        low, high = (float(v) for v in self.scale_range)
        template_height = float(np.median(self.templates_[:, :, 2]))
        out = []
        for cloud in _frames_z_up(frames, self.vertical_axis):
            if len(cloud) == 0:
                out.append(np.empty(0, dtype=np.int64))
                continue
            # Start scale from the cloud's median height: a child is smaller.
            scale0 = min(max(float(np.median(cloud[:, 2])) / template_height, low), high)
            centre = _horizontal_median(cloud[None])[0]
            _, k, s, yaw, tx, ty, tz = _best_alignment(
                self.templates_, cloud, headings, scale0, centre[0], centre[1],
                int(self.n_icp_iterations), gate, low, high, int(self.n_coarse_iterations), int(self.n_keep),
                bool(self.keep_floor),
            )
            template = self.templates_[k]
            point_of_marker = self._assign(_apply_yaw_similarity(template, s, yaw, tx, ty, tz), cloud)
            for _ in range(int(self.n_refinements)):
                weight = (point_of_marker >= 0).astype(np.float64)
                target = np.where(weight[:, None] > 0, cloud[np.maximum(point_of_marker, 0)], 0.0)
                ok, s, yaw, tx, ty, tz = _fit_yaw_similarity(template, target, weight, low, high, self.keep_floor)
                if not ok or weight.sum() < 3:
                    break
                point_of_marker = self._assign(_apply_yaw_similarity(template, s, yaw, tx, ty, tz), cloud)
            out.append(_assignment_to_labels(len(cloud), point_of_marker))
        return out


# --------------------------------------------------------------------------
# 2. Point classifier + Hungarian
# --------------------------------------------------------------------------

#: Neighbour-count radii (mm) of :func:`point_features`.
NEIGHBOUR_RADII = (100.0, 200.0, 400.0)
#: Pairs of nearest neighbours (0 = nearest) whose turn seen from above is a feature.
_NEIGHBOUR_PAIRS = ((0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3))
#: "Top" of a cloud: the mean of its highest points (on a body, the pelvis).
_N_TOP_POINTS = 3
#: Names of the columns of :func:`point_features`, in order.
POINT_FEATURE_NAMES = (
    "height",
    "height above cloud median",
    "height / cloud median height",
    "horizontal radius from cloud median",
    *(f"distance to neighbour {k}" for k in range(1, 7)),
    *(f"height difference to neighbour {k}" for k in range(1, 4)),
    *(f"neighbours within {r:.0f} mm" for r in NEIGHBOUR_RADII),
    "number of points",
    *(f"chirality (n{a + 1}, n{b + 1})" for a, b in _NEIGHBOUR_PAIRS),
    *(f"chirality (median, n{a + 1})" for a in range(3)),
    "chirality (top, median)",
    *(f"chirality (top, n{a + 1})" for a in range(2)),
    "horizontal distance to top",
    "height below top",
)


def _vertical_cross(a, b):
    """Normalised vertical component of ``a x b``: the sine of the turn from a to b seen from above.

    Its sign flips under a reflection and not under a rotation about the
    vertical axis, which is what tells a left marker from a right one.
    """
    norm = np.linalg.norm(a, axis=-1) * np.linalg.norm(b, axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return (a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]) / norm


def _features_of_padded(points):
    """Features of padded z-up frames ``(n_frames, n_max, 3)`` (NaN rows are padding)."""
    n_frames, n_max, _ = points.shape
    valid = ~np.isnan(points[:, :, 0])
    n_points = valid.sum(axis=1)
    diff = points[:, None, :, :] - points[:, :, None, :]  # [f, i, j] = p_j - p_i
    distance = np.sqrt((diff ** 2).sum(axis=3))
    distance[~(valid[:, :, None] & valid[:, None, :])] = np.inf
    distance[:, np.arange(n_max), np.arange(n_max)] = np.inf
    n_neighbours = 6
    order = np.argsort(distance, axis=2)[:, :, :n_neighbours]
    if order.shape[2] < n_neighbours:  # tiny frames: pad with "no neighbour"
        order = np.concatenate([order, np.zeros((n_frames, n_max, n_neighbours - order.shape[2]), int)], axis=2)
    sorted_distance = np.take_along_axis(distance, order, axis=2)
    has = np.isfinite(sorted_distance)
    if distance.shape[2] < n_neighbours:
        has[:, :, distance.shape[2]:] = False
    sorted_distance = np.where(has, sorted_distance, np.nan)  # HGB learns "no neighbour" from NaN
    offset = np.take_along_axis(diff, order[..., None], axis=2)  # (f, i, k, 3) = p_nk - p_i
    offset = np.where(has[..., None], offset, np.nan)
    # The cloud's "median": the median height, and the geometric median of
    # the horizontal coordinates (which, unlike per-coordinate medians,
    # turns with the cloud).
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # empty frames: all-NaN median
        median = np.concatenate([_horizontal_median(points), np.nanmedian(points[:, :, 2:], axis=1)], axis=1)
    height = points[:, :, 2]
    median_height = median[:, None, 2]
    to_median = np.concatenate([median[:, None, :2] - points[:, :, :2], np.zeros((n_frames, n_max, 1))], axis=2)
    counts = [(distance < r).sum(axis=2) for r in NEIGHBOUR_RADII]
    # Mean of the highest points of every frame (padding sorts last).
    by_height = np.argsort(np.where(valid, -points[:, :, 2], np.inf), axis=1)[:, :_N_TOP_POINTS]
    highest = np.take_along_axis(points, by_height[..., None], axis=1)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # frames of fewer points
        top = np.nanmean(highest, axis=1)  # (f, 3)
    to_top = top[:, None, :] - points
    with np.errstate(invalid="ignore", divide="ignore"):
        columns = [
            height,
            height - median_height,
            height / median_height,
            np.linalg.norm(points[:, :, :2] - median[:, None, :2], axis=2),
            *(sorted_distance[:, :, k] for k in range(n_neighbours)),
            *(offset[:, :, k, 2] for k in range(3)),
            *counts,
            np.broadcast_to(n_points[:, None], (n_frames, n_max)),
            *(_vertical_cross(offset[:, :, a], offset[:, :, b]) for a, b in _NEIGHBOUR_PAIRS),
            *(_vertical_cross(to_median, offset[:, :, a]) for a in range(3)),
            _vertical_cross(to_top, to_median),
            *(_vertical_cross(to_top, offset[:, :, a]) for a in range(2)),
            np.linalg.norm(to_top[:, :, :2], axis=2),
            top[:, None, 2] - height,
        ]
    features = np.stack(columns, axis=2).astype(np.float64)
    return features[valid]


def _point_features_z_up(frames, max_cells=4_000_000):
    """Features of z-up frames, padded and vectorised in chunks of bounded size."""
    sizes = np.array([len(f) for f in frames], dtype=np.int64)
    out, start = [], 0
    while start < len(frames):
        stop, n_max = start, 1
        while stop < len(frames):
            n_next = max(n_max, int(sizes[stop]))
            if stop > start and (stop - start + 1) * n_next * n_next > max_cells:
                break
            n_max, stop = n_next, stop + 1
        padded = np.full((stop - start, n_max, 3), np.nan)
        for row, f in enumerate(frames[start:stop]):
            padded[row, : len(f)] = f
        out.append(_features_of_padded(padded))
        start = stop
    if not out:
        return np.empty((0, len(POINT_FEATURE_NAMES)))
    return np.concatenate(out)


def point_features(frames, vertical_axis=2) -> np.ndarray:
    """Per-point features, invariant to rotation about the vertical axis, not to reflection.

    Parameters
    ----------
    frames : list of array-like of shape (n_points, 3) or padded 3-D array
    vertical_axis : {'x', 'y', 'z'} or int, default=2

    Returns
    -------
    features : ndarray of shape (total points, len(POINT_FEATURE_NAMES))
        One row per point, frames one after the other; NaN where a frame has
        too few points for a neighbour.
    """
    return _point_features_z_up(_frames_z_up(frames, vertical_axis))


@njit(cache=True)
def _body_frame_features(points, offsets, probabilities, template):
    """Every point in the body frame that a first labeling stage suggests.

    For every frame, the probability-weighted centroid of each marker (where
    the first stage believes it is) is matched to the mean template by scale,
    yaw and translation (:func:`_fit_yaw_similarity`, weights = how much
    probability the marker got, at most 1). Each point is then expressed in
    the template's frame: its lateral, forward and vertical coordinates tell
    left from right with the context of the whole cloud, which per-point
    features lack when the neighbours they rely on are occluded.

    Returns
    -------
    features : ndarray of shape (n_points, 5)
        Template-frame x, y, z, the RMS residual of the match (how far to
        trust it) and its scale; NaN for frames where it is not defined.
    """
    m = template.shape[0]
    out = np.full((points.shape[0], 5), np.nan)
    centroid = np.zeros((m, 3))
    weight = np.zeros(m)
    for f in range(offsets.shape[0] - 1):
        a, b = offsets[f], offsets[f + 1]
        if b == a:
            continue
        for j in range(m):
            total = 0.0
            for k in range(3):
                centroid[j, k] = 0.0
            for i in range(a, b):
                p = probabilities[i, j]
                total += p
                for k in range(3):
                    centroid[j, k] += p * points[i, k]
            if total > 1e-9:
                for k in range(3):
                    centroid[j, k] /= total
            weight[j] = min(total, 1.0) if total > 1e-9 else 0.0
        ok, scale, yaw, tx, ty, tz = _fit_yaw_similarity(template, centroid, weight, 0.3, 3.0, True)
        if not ok:
            continue
        moved = _apply_yaw_similarity(template, scale, yaw, tx, ty, tz)
        residual, total = 0.0, 0.0
        for j in range(m):
            for k in range(3):
                residual += weight[j] * (moved[j, k] - centroid[j, k]) ** 2
            total += weight[j]
        rms = math.sqrt(residual / total)
        c, s = math.cos(yaw), math.sin(yaw)
        for i in range(a, b):
            dx, dy, dz = points[i, 0] - tx, points[i, 1] - ty, points[i, 2] - tz
            out[i, 0] = (c * dx + s * dy) / scale
            out[i, 1] = (-s * dx + c * dy) / scale
            out[i, 2] = dz / scale
            out[i, 3] = rms
            out[i, 4] = scale
    return out


class PointClassifierHungarian(BaseEstimator):
    """Per-point gradient boosting, then one Hungarian assignment per frame.

    ``fit`` simulates clouds from the training marker arrays (rescaled by a
    random factor, turned about the vertical axis, 0 to ``max_occlusions``
    markers removed and 0 to ``max_ghosts`` ghosts added per frame, in every
    mode of ``ghost_modes``) so that the classifier also sees points that are
    no marker, computes :func:`point_features` and fits a
    :class:`~sklearn.ensemble.HistGradientBoostingClassifier` with one class
    per marker and a last class "no marker".

    With ``n_stages=2`` a second classifier is stacked on the first: the
    first stage's probabilities place the mean template on the cloud (see
    :func:`_body_frame_features`), and the second classifier sees the
    per-point features plus the point's coordinates in that body frame. It
    is trained on fresh simulated clouds of the same training frames.

    ``predict`` turns the last stage's probabilities into costs ``-log p``
    and solves, per frame, an assignment of points to markers in which every
    point may instead take its own dummy column at the cost ``-log p(no
    marker)``; a marker that no point takes is declared occluded.

    Parameters
    ----------
    n_stages : {1, 2}, default=2
    max_iter : int, default=60
        Boosting iterations (of each stage). Prediction costs one tree per
        class and iteration; 60 at 0.15 labels as well as 100 at 0.1 here.
    learning_rate : float, default=0.15
    max_leaf_nodes : int, default=31
    l2_regularization : float, default=1.0
        Without it the second stage, whose body-frame features separate the
        classes almost perfectly, can diverge (tiny hessians, huge leaf
        values): seen as a fold whose training accuracy stalled at 79 %.
    n_copies : int, default=2
        Simulated copies of every training frame (different occlusions,
        ghosts, sizes and headings), per stage.
    max_train_frames : int, default=1500
        Training frames sampled at most (per copy).
    max_occlusions : int, default=5
    max_ghosts : int, default=3
    ghost_modes : tuple of {'volume', 'near'}, default=('volume', 'near')
        The copies cycle through these modes.
    scale_augmentation : (float, float) or None, default=(0.8, 1.25)
        Range of the random size factor of training frames (log-uniform).
        Without it the classifier learns the training people's sizes and
        mislabels a new, smaller or taller person.
    min_probability : float, default=1e-6
        Probabilities are clipped below before the logarithm.
    vertical_axis : {'x', 'y', 'z'} or int, default=2
    random_state : int, RandomState instance or None, default=None

    Attributes
    ----------
    classifiers_ : list of HistGradientBoostingClassifier
        One per stage.
    template_ : ndarray of shape (n_markers, 3)
        Mean pose (z-up) for the body frame of the second stage.
    n_markers_ : int
    """

    def __init__(self, n_stages=2, max_iter=60, learning_rate=0.15, max_leaf_nodes=31, l2_regularization=1.0, n_copies=2,
                 max_train_frames=1500, max_occlusions=5, max_ghosts=3, ghost_modes=("volume", "near"),
                 scale_augmentation=(0.8, 1.25), min_probability=1e-6, vertical_axis=2, random_state=None):
        self.n_stages = n_stages
        self.max_iter = max_iter
        self.learning_rate = learning_rate
        self.max_leaf_nodes = max_leaf_nodes
        self.l2_regularization = l2_regularization
        self.n_copies = n_copies
        self.max_train_frames = max_train_frames
        self.max_occlusions = max_occlusions
        self.max_ghosts = max_ghosts
        self.ghost_modes = ghost_modes
        self.scale_augmentation = scale_augmentation
        self.min_probability = min_probability
        self.vertical_axis = vertical_axis
        self.random_state = random_state

    def _training_clouds(self, arr, rng):
        """Simulated z-up training clouds and their labels."""
        frames, labels = [], []
        for copy in range(int(self.n_copies)):
            rows = np.arange(len(arr))
            if len(rows) > self.max_train_frames:
                rows = rng.choice(rows, self.max_train_frames, replace=False)
            sample = arr[rows]
            if self.scale_augmentation is not None:
                # New people come in other sizes: rescale whole frames about
                # the floor (heights stay heights above it).
                low, high = np.log(self.scale_augmentation[0]), np.log(self.scale_augmentation[1])
                factor = np.exp(rng.uniform(low, high, len(sample)))
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", RuntimeWarning)  # frames without markers
                    centre = np.nanmean(sample, axis=1, keepdims=True)
                centre[..., 2] = 0.0
                sample = centre + (sample - centre) * factor[:, None, None]
            f, lab = simulate_frames(
                sample,
                n_occlusions=rng.randint(0, self.max_occlusions + 1, len(sample)),
                n_ghosts=rng.randint(0, self.max_ghosts + 1, len(sample)),
                ghost_mode=self.ghost_modes[copy % len(self.ghost_modes)],
                rigid_motion=True,
                vertical_axis=2,
                random_state=rng,
            )
            frames += f
            labels += lab
        return frames, labels

    def _stage_features(self, clouds, stage):
        """Features of z-up clouds for ``stage`` (0 or 1), from the fitted earlier stages."""
        features = _point_features_z_up(clouds)
        if stage == 0:
            return features
        probabilities = np.exp(self._log_probabilities(self.classifiers_[0], features))
        points, offsets = frames_to_csr(clouds, check=False)
        context = _body_frame_features(points, offsets, probabilities, self.template_)
        return np.hstack([features, context])

    def fit(self, marker_arrays, groups=None):
        """Simulate training clouds and fit the point classifier(s).

        Parameters
        ----------
        marker_arrays : ndarray of shape (n_frames, n_markers, 3)
        groups : ignored

        Returns
        -------
        self
        """
        if self.n_stages not in (1, 2):
            raise ValueError(f"n_stages must be 1 or 2; got {self.n_stages!r}.")
        arr = _markers_z_up(marker_arrays, self.vertical_axis)
        rng = check_random_state(self.random_state)
        n_markers = arr.shape[1]
        self.n_markers_ = n_markers
        self.template_ = np.ascontiguousarray(_procrustes_mean(arr, min(10, n_markers), 3000, rng)[0])
        self.classifiers_ = []
        for stage in range(self.n_stages):
            frames, labels = self._training_clouds(arr, rng)
            target = np.concatenate(labels)
            target = np.where(target < 0, n_markers, target)  # the last class is "no marker"
            classifier = HistGradientBoostingClassifier(
                max_iter=self.max_iter, learning_rate=self.learning_rate, max_leaf_nodes=self.max_leaf_nodes,
                l2_regularization=self.l2_regularization, early_stopping=False, random_state=rng.randint(2**31 - 1),
            )
            self.classifiers_.append(classifier.fit(self._stage_features(frames, stage), target))
        return self

    def _log_probabilities(self, classifier, features):
        """``(n_points, n_markers + 1)`` log-probabilities; classes never seen get the floor."""
        proba = np.full((len(features), self.n_markers_ + 1), self.min_probability)
        if len(features):
            proba[:, classifier.classes_] = classifier.predict_proba(features)
        return np.log(np.maximum(proba, self.min_probability))

    def predict_log_proba(self, frames):
        """Last-stage log-probabilities of every point: markers, then "no marker".

        Parameters
        ----------
        frames : list of array-like of shape (n_points, 3) or padded 3-D array

        Returns
        -------
        log_proba : ndarray of shape (total points, n_markers + 1)
            Frames one after the other.
        """
        check_is_fitted(self, "classifiers_")
        clouds = _frames_z_up(frames, self.vertical_axis)
        stage = len(self.classifiers_) - 1
        return self._log_probabilities(self.classifiers_[stage], self._stage_features(clouds, stage))

    def predict(self, frames):
        """Label every point of every frame.

        Parameters
        ----------
        frames : list of array-like of shape (n_points, 3) or padded 3-D array

        Returns
        -------
        labels : list of ndarray of int64
        """
        frames = check_frames(frames)
        log_p = self.predict_log_proba(frames)
        m = self.n_markers_
        out, start = [], 0
        for frame in frames:
            n = len(frame)
            cost_points = -log_p[start:start + n]
            start += n
            if n == 0:
                out.append(np.empty(0, dtype=np.int64))
                continue
            cost = np.full((n, m + n), _FORBIDDEN)
            cost[:, :m] = cost_points[:, :m]
            cost[np.arange(n), m + np.arange(n)] = cost_points[:, m]
            rows, cols = linear_sum_assignment(cost)
            labels = np.full(n, -1, dtype=np.int64)
            is_marker = cols < m
            labels[rows[is_marker]] = cols[is_marker]
            out.append(labels)
        return out


# --------------------------------------------------------------------------
# 3. Distance ranges + backtracking (Cortex / AIM style)
# --------------------------------------------------------------------------

def _range_search(distance, low, high, order, node_budget, best_fit, mean, inv_std):
    """Depth-first search for the assignments that keep every pair distance in range.

    Iterative (compiled by numba as ``_range_search_numba``); see
    :func:`_range_search_plain` for the same search written recursively.

    Markers are visited in ``order``. At each depth the marker takes one of
    the unused points compatible with every marker assigned before it
    (candidate points in index order), or, last, is occluded. A branch is cut
    when, even with every remaining marker assigned, it cannot reach the best
    number of assigned markers found so far; with ``best_fit`` also when it
    only ties that number at no lower deviation; without ``best_fit`` also
    when it only ties it and can bring no news: every marker on which the
    maximal solutions found so far agree is already placed, on the agreed
    point. Every candidate tried counts as one node; the search stops when
    ``node_budget`` nodes were spent.

    Returns
    -------
    result : ndarray of int64 of shape (n_markers_in_order,)
        Point of every marker in search order: with ``best_fit`` the best
        maximal solution; otherwise the point on which all maximal
        solutions agree, -1 where they disagree or all occlude it.
    best_count : int
        Markers assigned in a maximal solution (-1 if none was reached).
    nodes : int
    exhausted : bool
        True when the budget ended the search.
    """
    n = distance.shape[0]
    m = order.shape[0]
    assign = np.full(m, -1, dtype=np.int64)
    next_candidate = np.zeros(m + 1, dtype=np.int64)
    count = np.zeros(m + 1, dtype=np.int64)
    deviation = np.zeros(m + 1)
    used = np.zeros(n, dtype=np.bool_)
    consensus = np.full(m, -1, dtype=np.int64)
    disagree = np.zeros(m, dtype=np.bool_)
    best_count = -1
    best_deviation = np.inf
    nodes = 0
    exhausted = False
    depth = 0
    entering = True
    while depth >= 0:
        if entering:
            entering = False
            reachable = count[depth] + (m - depth)
            cut = reachable < best_count
            if reachable == best_count:
                if best_fit:
                    cut = deviation[depth] >= best_deviation
                else:
                    # No news: every marker still agreed on is already placed
                    # on its consensus point, so no leaf below can disagree.
                    cut = True
                    for e in range(m):
                        if not disagree[e] and (e >= depth or assign[e] != consensus[e]):
                            cut = False
                            break
            if cut:
                depth -= 1
                if depth >= 0 and assign[depth] >= 0:
                    used[assign[depth]] = False
                continue
            if depth == m:
                if count[m] > best_count or (best_fit and deviation[m] < best_deviation):
                    best_count = count[m]
                    best_deviation = deviation[m]
                    consensus[:] = assign
                    disagree[:] = False
                elif not best_fit:
                    for d in range(m):
                        if consensus[d] != assign[d]:
                            disagree[d] = True
                depth -= 1
                if assign[depth] >= 0:
                    used[assign[depth]] = False
                continue
            next_candidate[depth] = 0
        marker = order[depth]
        moved_on = False
        while next_candidate[depth] <= n:
            if nodes >= node_budget:
                exhausted = True
                break
            candidate = next_candidate[depth]
            next_candidate[depth] += 1
            nodes += 1
            if candidate == n:  # occluded
                assign[depth] = -1
                count[depth + 1] = count[depth]
                deviation[depth + 1] = deviation[depth]
                moved_on = True
                break
            if used[candidate]:
                continue
            fits = True
            added = 0.0
            for e in range(depth):
                other = assign[e]
                if other < 0:
                    continue
                d = distance[candidate, other]
                if d < low[marker, order[e]] or d > high[marker, order[e]]:
                    fits = False
                    break
                if best_fit:
                    z = (d - mean[marker, order[e]]) * inv_std[marker, order[e]]
                    added += z * z
            if fits:
                assign[depth] = candidate
                used[candidate] = True
                count[depth + 1] = count[depth] + 1
                deviation[depth + 1] = deviation[depth] + added
                moved_on = True
                break
        if exhausted:
            break
        if moved_on:
            depth += 1
            entering = True
        else:
            depth -= 1
            if depth >= 0 and assign[depth] >= 0:
                used[assign[depth]] = False
    result = np.full(m, -1, dtype=np.int64)
    for d in range(m):
        if best_count >= 0 and (best_fit or not disagree[d]):
            result[d] = consensus[d]
    return result, best_count, nodes, exhausted


_range_search_numba = njit(cache=True)(_range_search)


def _range_search_plain(distance, low, high, order, node_budget, best_fit, mean, inv_std):
    """The search of :func:`_range_search`, written recursively for reading; same results."""
    n, m = distance.shape[0], len(order)
    assign = [-1] * m
    used = [False] * n
    state = {"best_count": -1, "best_deviation": np.inf, "consensus": [-1] * m, "disagree": [False] * m,
             "nodes": 0, "exhausted": False}

    def compatible(marker, candidate, depth):
        """Is the candidate point in range of every assigned marker? And the added deviation."""
        added = 0.0
        for e in range(depth):
            if assign[e] < 0:
                continue
            d = distance[candidate, assign[e]]
            if not low[marker, order[e]] <= d <= high[marker, order[e]]:
                return False, 0.0
            if best_fit:
                added += ((d - mean[marker, order[e]]) * inv_std[marker, order[e]]) ** 2
        return True, added

    def record(count, deviation):
        if count > state["best_count"] or (best_fit and deviation < state["best_deviation"]):
            state.update(best_count=count, best_deviation=deviation, consensus=list(assign), disagree=[False] * m)
        elif not best_fit:
            state["disagree"] = [dis or c != a for dis, c, a in zip(state["disagree"], state["consensus"], assign)]

    def visit(depth, count, deviation):
        reachable = count + (m - depth)
        if reachable < state["best_count"]:
            return
        if reachable == state["best_count"]:
            if best_fit and deviation >= state["best_deviation"]:
                return
            if not best_fit and all(
                dis or (e < depth and assign[e] == con)
                for e, (dis, con) in enumerate(zip(state["disagree"], state["consensus"]))
            ):
                return  # no leaf below can disagree with the consensus
        if depth == m:
            record(count, deviation)
            return
        marker = order[depth]
        for candidate in [*range(n), None]:  # None: the marker is occluded
            if state["nodes"] >= node_budget:
                state["exhausted"] = True
                return
            state["nodes"] += 1
            if candidate is None:
                assign[depth] = -1
                visit(depth + 1, count, deviation)
            elif not used[candidate]:
                fits, added = compatible(marker, candidate, depth)
                if fits:
                    assign[depth], used[candidate] = candidate, True
                    visit(depth + 1, count + 1, deviation + added)
                    used[candidate] = False
            if state["exhausted"]:
                return

    visit(0, 0, 0.0)
    result = np.full(m, -1, dtype=np.int64)
    if state["best_count"] >= 0:
        for d in range(m):
            if best_fit or not state["disagree"][d]:
                result[d] = state["consensus"][d]
    return result, state["best_count"], state["nodes"], state["exhausted"]


class DistanceRangeTemplate(BaseEstimator):
    """Marker-pair distance ranges and a backtracking search (Cortex / AIM style).

    ``fit`` records, for every pair of markers, the smallest and largest
    distance over the training frames and widens the range by ``stretch``
    (Cortex's "extra stretch", 15 % by default): ``[min (1 - stretch),
    max (1 + stretch)]``. ``predict`` searches, frame by frame, the
    assignments of markers to points (or to "occluded") that keep every
    pair of assigned markers inside its range, and keeps those that assign
    the most markers. Distances do not change under a reflection and the body
    is nearly symmetric, so a labeling and its left-right mirror usually both
    fit: this labeler has no notion of left and right.

    Parameters
    ----------
    stretch : float, default=0.15
    node_budget : int, default=1000000
        Candidates tried per frame at most. A frame whose search hits it is
        left unlabeled: the solutions found so far are not known to be the
        maximal ones (``budget_exhausted_`` tells which frames).
    ambiguity : {'unlabel', 'best-fit'}, default='unlabel'
        When several maximal solutions exist: ``'unlabel'`` labels only the
        markers on which all of them agree (so mirror twins leave every
        left/right marker unlabeled); ``'best-fit'`` takes the one whose
        distances are closest to the training means (in standard deviations),
        as a commercial labeler commits to its best match.
    use_numba : bool, default=True
        False runs the readable recursive search (slow, same answers).

    Attributes
    ----------
    low_, high_ : ndarray of shape (n_markers, n_markers)
        Allowed distance range of every pair (mm).
    mean_, std_ : ndarray of shape (n_markers, n_markers)
    order_ : ndarray of int
        Search order: the most tightly linked markers first, so that wrong
        branches die early.
    n_markers_ : int
    nodes_ : ndarray of int
        Nodes spent per frame in the last ``predict``.
    budget_exhausted_ : ndarray of bool
        Frames of the last ``predict`` whose search hit the budget.
    """

    def __init__(self, stretch=0.15, node_budget=1_000_000, ambiguity="unlabel", use_numba=True):
        self.stretch = stretch
        self.node_budget = node_budget
        self.ambiguity = ambiguity
        self.use_numba = use_numba

    def fit(self, marker_arrays, groups=None):
        """Learn the pair-distance ranges.

        Parameters
        ----------
        marker_arrays : ndarray of shape (n_frames, n_markers, 3)
        groups : ignored

        Returns
        -------
        self
        """
        if self.ambiguity not in ("unlabel", "best-fit"):
            raise ValueError(f"ambiguity must be 'unlabel' or 'best-fit'; got {self.ambiguity!r}.")
        arr = check_marker_arrays(marker_arrays)
        m = arr.shape[1]
        pair = np.sqrt(((arr[:, :, None, :] - arr[:, None, :, :]) ** 2).sum(axis=3))  # NaN if absent
        seen = ~np.isnan(pair).all(axis=0)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # pairs never seen together: all NaN
            lo, hi = np.nanmin(pair, axis=0), np.nanmax(pair, axis=0)
            mean, std = np.nanmean(pair, axis=0), np.nanstd(pair, axis=0)
        # A pair never seen together constrains nothing.
        self.low_ = np.where(seen, lo * (1 - self.stretch), 0.0)
        self.high_ = np.where(seen, hi * (1 + self.stretch), np.inf)
        self.mean_ = np.where(seen, mean, 0.0)
        self.std_ = np.where(seen, std, np.inf)
        np.fill_diagonal(self.low_, 0.0)
        np.fill_diagonal(self.high_, np.inf)
        self.order_ = self._search_order(m)
        self.n_markers_ = m
        return self

    def _search_order(self, m):
        """Greedy order: the tightest pair first, then the marker with the tightest link to those placed.

        Tightness is the width of the range in mm: a narrow range leaves
        few points of a cloud as candidates, so wrong branches die early.
        """
        width = np.where(np.isfinite(self.high_), self.high_ - self.low_, np.inf)
        np.fill_diagonal(width, np.inf)
        if m == 1:
            return np.zeros(1, dtype=np.int64)
        i, j = np.unravel_index(np.argmin(width), width.shape)
        order = [int(i), int(j)]
        while len(order) < m:
            rest = [k for k in range(m) if k not in order]
            order.append(min(rest, key=lambda k: (width[k, order].min(), width[k, order].sum())))
        return np.array(order, dtype=np.int64)

    def predict(self, frames):
        """Label every point of every frame.

        Parameters
        ----------
        frames : list of array-like of shape (n_points, 3) or padded 3-D array

        Returns
        -------
        labels : list of ndarray of int64
        """
        check_is_fitted(self, "low_")
        search = _range_search_numba if self.use_numba else _range_search_plain
        best_fit = self.ambiguity == "best-fit"
        with np.errstate(divide="ignore"):
            inv_std = np.where(self.std_ > 0, 1.0 / self.std_, 0.0)
        frames = check_frames(frames)
        out, nodes, exhausted = [], np.zeros(len(frames), np.int64), np.zeros(len(frames), bool)
        for f, cloud in enumerate(frames):
            distance = np.sqrt(((cloud[:, None, :] - cloud[None, :, :]) ** 2).sum(axis=2))
            result, _, nodes[f], exhausted[f] = search(
                distance, self.low_, self.high_, self.order_, int(self.node_budget), best_fit, self.mean_, inv_std,
            )
            point_of_marker = np.full(self.n_markers_, -1, dtype=np.int64)
            if not exhausted[f]:
                point_of_marker[self.order_] = result
            out.append(_assignment_to_labels(len(cloud), point_of_marker))
        self.nodes_, self.budget_exhausted_ = nodes, exhausted
        return out

"""A synthetic walking-people generator for the Helen Hayes lower-body markers.

The package's demo, its quick tests and any machine without the real captures
rely on it, so it is a small kinematic model evaluated in closed form with
NumPy, fast enough to draw thousands of frames for a test (much of the time
goes into shuffling the points into frames).

The walk is built from the feet up, as animators do, so that feet neither
slide nor sink into the floor:

* footfalls alternate left and right, half a cycle apart, one stride length
  apart, a little jittered; a stance foot turns about its heel (heel rocker),
  lies flat, then turns about the metatarsal heads up to toe-off at 62 % of
  the cycle; a swing foot travels to its next footfall with a lift early in
  swing;
* the pelvis (ASIS left and right, sacrum) moves forward at the walking speed
  with a forward tilt, a little rotation, obliquity and lateral sway; the hip
  joint centres follow from pelvis width and depth (Harrington et al. 2007);
  its height is what the loaded leg allows with its stance knee flexion, and
  never more than a leg can reach, which gives the vertical bob of walking;
* each leg is two segments (femur, shank) whose knee comes from inverse
  kinematics between hip and ankle, in front of the hip-ankle line. The joint
  angles are consequences and land in the normal ranges: hip flexion about
  -10 to +45 degrees relative to the pelvis, knee 0-65 degrees with the swing
  peak near 75 %, ankle about -15 to +25 degrees;
* markers sit on the segments: thigh and tibia markers off the segment's
  lateral side (a little round to the front), knee and ankle markers on the
  lateral epicondyle and malleolus, heel behind and below the ankle, toe on
  the 2nd metatarsal head; markers on one segment keep their distances;
* people range from children to adults (leg length 550-1000 mm), pelvis width
  grows sub-linearly with leg length, stride length and cadence scale with
  leg length (Froude-like), and a smooth soft-tissue wobble per marker is
  added (largest on thigh and tibia markers).

Proportions were checked against the real gait-mcgill captures: inter-ASIS
170-240 mm, knee-to-ankle marker 300-430 mm, heel-to-toe 150-200 mm, sacrum
20-60 mm above the ASIS, heel and toe markers 25-50 mm above the floor in the
median frame, pelvis bob 25-55 mm, walking speed 1.0-1.4 m/s. One deviation
from the textbook placement: in those captures the thigh marker sits 75-155 mm
above the knee marker, so it is drawn at 0.2-0.4 of the femur above the knee,
not at mid-femur.
"""

from __future__ import annotations

import numbers

import numpy as np
from sklearn.utils import Bunch, check_random_state

from ..frames import markers_to_frames
from ..markers import HELEN_HAYES, get_marker_model

__all__ = ["make_synthetic_gait"]

_NAMES = HELEN_HAYES.names
_IDX = {n: j for j, n in enumerate(_NAMES)}

# Soft-tissue noise factor per marker: the thigh and tibia markers sit on
# muscle (and often on wands) and wobble most; bony foot landmarks least.
_NOISE_FACTOR = {
    "ASI": 0.8, "SACR": 1.0, "THI": 1.6, "KNE": 1.0, "TIB": 1.3,
    "ANK": 0.6, "HEE": 0.6, "TOE": 0.6,
}
# Relative chance that a marker is missing when ``missing_rate > 0``: real gaps
# hit the foot and the inner side more than the pelvis (see DOMAIN notes).
_MISSING_WEIGHT = {
    "ASI": 0.5, "SACR": 0.7, "THI": 0.7, "KNE": 0.9, "TIB": 1.2,
    "ANK": 1.4, "HEE": 1.7, "TOE": 1.3,
}


def _per_marker(table: dict) -> np.ndarray:
    return np.array([table[n if n == "SACR" else n[1:]] for n in _NAMES])


def _check_range(value, name, low_bound):
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a pair (low, high); got {value!r}.") from None
    if not (low_bound < lo <= hi) or not np.isfinite(hi):
        raise ValueError(f"{name} must satisfy {low_bound} < low <= high; got {value!r}.")
    return lo, hi


def _matrices(rows):
    """Stack 3x3 nested lists of equally shaped arrays into ``(..., 3, 3)``."""
    return np.stack([np.stack(row, -1) for row in rows], -2)


def _rot_x(a):
    c, s, o, z = np.cos(a), np.sin(a), np.ones_like(a), np.zeros_like(a)
    return _matrices([[o, z, z], [z, c, -s], [z, s, c]])


def _rot_y(a):
    c, s, o, z = np.cos(a), np.sin(a), np.ones_like(a), np.zeros_like(a)
    return _matrices([[c, z, s], [z, o, z], [-s, z, c]])


def _rot_z(a):
    c, s, o, z = np.cos(a), np.sin(a), np.ones_like(a), np.zeros_like(a)
    return _matrices([[c, -s, z], [s, c, z], [z, z, o]])


def _unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _draw_people(rng, n_people, leg_length_range):
    """Body sizes and walking styles, one row per person (lengths in mm)."""
    u = lambda lo, hi: rng.uniform(lo, hi, n_people)  # noqa: E731
    L = u(*leg_length_range)
    p = {"leg_length": L}
    # Pelvis width grows more slowly than leg length (tall adults do not have
    # 30 cm between the ASIS); spread +/-12 % at a given size.
    p["pelvis_width"] = 230.0 * (L / 850.0) ** 0.8 * u(0.88, 1.12)
    p["pelvis_depth"] = p["pelvis_width"] * u(0.65, 0.85)
    p["pelvis_tilt"] = np.deg2rad(u(6.0, 18.0))
    p["ankle_height"] = 0.09 * L * u(0.9, 1.1)
    p["foot_scale"] = L * u(0.93, 1.07)
    p["knee_half_width"] = 0.065 * L * u(0.9, 1.1)
    p["ankle_half_width"] = 0.045 * L * u(0.9, 1.1)
    p["thigh_offset"] = 0.09 * L * u(0.85, 1.15)
    p["tibia_offset"] = 0.07 * L * u(0.85, 1.15)
    p["out_toe"] = np.deg2rad(u(3.0, 12.0))
    p["half_step_width"] = 0.06 * L * u(0.7, 1.3)
    # Gait style: longer legs take longer, slower strides (Froude scaling).
    p["cadence"] = u(0.82, 1.05) * np.sqrt(850.0 / L)  # strides per second
    p["stride_length"] = u(1.25, 1.5) * L
    p["speed"] = p["cadence"] * p["stride_length"]
    p["pitch_scale"] = u(0.8, 1.2)
    p["knee_scale"] = u(0.7, 1.3)
    p["swing_lift"] = 0.07 * L * u(0.8, 1.2)
    # Hip joint centre behind the ASIS midpoint (Harrington), where the foot
    # is placed under the hip.
    p["hjc_forward"] = -0.24 * p["pelvis_depth"] - 9.9
    p["pelvis_rotation"] = np.deg2rad(u(2.0, 7.0))
    p["pelvis_obliquity"] = np.deg2rad(u(2.0, 6.0))
    # Per side: where the thigh and tibia markers sit along their segment
    # (fraction of the segment from its distal joint) and how far round to the
    # front; drawn per side, so left and right differ a little, as in real
    # marker placements.
    for side in "LR":
        p[f"thigh_fraction_{side}"] = u(0.2, 0.4)
        p[f"tibia_fraction_{side}"] = u(0.35, 0.6)
        p[f"thigh_angle_{side}"] = np.deg2rad(u(-10.0, 25.0))
        p[f"tibia_angle_{side}"] = np.deg2rad(u(-10.0, 25.0))
        asymmetry = u(0.97, 1.03)
        p[f"femur_{side}"] = 0.5 * (L - 0.30 * p["pelvis_width"] - 10.9) * asymmetry
        p[f"shank_{side}"] = 0.98 * p[f"femur_{side}"]
    return p


# Global foot pitch in degrees (toes up positive) over the cycle from heel
# strike: heel rocker, foot flat, heel rise, toe-off near 62 %, swing.
_PITCH_KNOTS = (
    [0.0, 0.04, 0.08, 0.15, 0.25, 0.35, 0.42, 0.50, 0.56, 0.62, 0.70, 0.80, 0.90, 1.0],
    [18.0, 8.0, 0.0, 0.0, 0.0, 0.0, -4.0, -15.0, -32.0, -50.0, -38.0, -14.0, 8.0, 18.0],
)
# Knee flexion of the loaded leg in the first half of stance (loading bump
# near 15 %, nearly straight in mid-stance): it sets how high the pelvis is.
_STANCE_KNEE_KNOTS = (
    [0.0, 0.07, 0.15, 0.25, 0.35, 0.45, 0.55],
    [3.0, 12.0, 17.0, 11.0, 6.0, 5.0, 8.0],
)
_TOE_OFF = 0.62
_LOADED = 0.55  # the share of the cycle during which a leg carries the pelvis


def _periodic_spline(knots):
    from scipy.interpolate import CubicSpline

    return CubicSpline(np.asarray(knots[0]), np.asarray(knots[1]), bc_type="periodic")


_PITCH = _periodic_spline(_PITCH_KNOTS)


def _foot_pose(x, y, pitch, sign, q):
    """Ankle joint centre and rotation of a foot with its pivot on the floor.

    The flat foot would have its ankle at ``(x, y, ankle_height)``; with toes
    up it turns about the heel contact, with toes down about the metatarsal
    heads, so the pivot stays where it touched the floor.
    """
    fs, ah = q["foot_scale"], q["ankle_height"]
    yaw = _rot_z(np.array(sign * q["out_toe"]))
    rot = _rot_y(-pitch) @ yaw
    heel = np.array([-0.055 * fs, 0.0, -ah])
    ball = np.array([0.14 * fs, 0.0, -ah])
    pivot = np.where((pitch > 0)[:, None], heel, ball)
    flat = np.stack([x, y, np.full_like(x, ah)], -1)
    ajc = flat + pivot @ yaw.T - np.einsum("fij,fj->fi", rot, pivot)
    return ajc, rot


def _feet(cycle, q, sign, jitter):
    """Ankle centre and foot rotation of one side, in the walking frame.

    ``cycle`` counts strides of this side (its fractional part is the gait
    phase, 0 at heel strike) at the frames' times ``(cycle - cycle[0]) /
    cadence``, while the pelvis is at ``speed * time``. Footfall ``k`` puts
    the flat foot where the hip is at 23 % of stride ``k``, moved by
    ``jitter[k - floor(cycle[0]) + 1]`` (forward, lateral) so that no two
    steps are exactly alike.
    """
    speed, cadence = q["speed"], q["cadence"]
    stride = np.floor(cycle)
    s = cycle - stride
    first = np.floor(cycle[0]) - 1

    def place(k):
        dx, dy = jitter[(k - first).astype(int)].T
        x = speed * (k + 0.23 - cycle[0]) / cadence + q["hjc_forward"] + dx
        return x, sign * q["half_step_width"] + dy

    pitch_of = lambda s: np.deg2rad(q["pitch_scale"] * _PITCH(s))  # noqa: E731
    ajc, rot = _foot_pose(*place(stride), pitch_of(s), sign, q)
    swing = s >= _TOE_OFF
    if swing.any():
        u = (s[swing] - _TOE_OFF) / (1.0 - _TOE_OFF)
        start, _ = _foot_pose(*place(stride[swing]), np.full(u.shape, pitch_of(_TOE_OFF)), sign, q)
        end, _ = _foot_pose(*place(stride[swing] + 1), np.full(u.shape, pitch_of(1.0)), sign, q)
        # Smooth travel to the next footfall, and a lift that peaks early in
        # swing (knee flexion brings the heel up behind the body first).
        travel = u * u * (3.0 - 2.0 * u)
        lift = q["swing_lift"] * np.sin(np.pi * np.sqrt(u)) ** 2
        ajc[swing] = start + travel[:, None] * (end - start)
        ajc[swing, 2] += lift
    return ajc, rot, s


def _walk(q, n_frames, rate, rng):
    """Noise-free marker positions ``(n_frames, 15, 3)`` of one straight walk."""
    t = np.arange(n_frames) / rate
    cadence = q["cadence"]
    cycle = rng.uniform(0, 1) + cadence * t  # left side's stride count
    phase = 2 * np.pi * cycle
    heading = rng.uniform(0, 2 * np.pi)
    start = np.array([rng.uniform(-2000, 2000), rng.uniform(-2000, 2000)])

    pw, pd = q["pelvis_width"], q["pelvis_depth"]
    # Pelvis points in the pelvis frame (x forward, y left, z up; origin at
    # the ASIS midpoint). Hip joint centres by Harrington et al. (2007).
    hjc_x, hjc_y, hjc_z = -0.24 * pd - 9.9, 0.33 * pw + 7.3, -0.30 * pw - 10.9
    pelvis_local = np.array(
        [
            [0.0, pw / 2, 0.0],  # LASI
            [0.0, -pw / 2, 0.0],  # RASI
            [-pd, 0.0, 0.0],  # SACR
            [hjc_x, hjc_y, hjc_z],  # left HJC
            [hjc_x, -hjc_y, hjc_z],  # right HJC
        ]
    )
    # Pelvis orientation over the cycle: the left ASIS comes forward with
    # the left leg, the stance side is up, tilt varies twice per stride.
    yaw = -q["pelvis_rotation"] * np.cos(phase)
    roll = q["pelvis_obliquity"] * np.sin(phase)
    tilt = q["pelvis_tilt"] + np.deg2rad(1.5) * np.cos(2 * phase)
    rot = _rot_z(yaw) @ _rot_x(roll) @ _rot_y(tilt)
    pelvis = np.einsum("fij,mj->fmi", rot, pelvis_local)
    pelvis[:, :, 0] += (q["speed"] * t)[:, None]
    pelvis[:, :, 1] += (0.02 * q["leg_length"] * np.sin(phase))[:, None]  # sway

    sides = []
    n_strides = int(np.ceil(cycle[-1] - cycle[0])) + 3
    for side, sign, hjc_row, lag in (("L", 1.0, 3, 0.0), ("R", -1.0, 4, 0.5)):
        # Footfalls scatter by 2 % of leg length forward, 1.5 % sideways.
        jitter = rng.normal(0.0, 1.0, (n_strides, 2)) * (0.02, 0.015) * q["leg_length"]
        ajc, foot_rot, s = _feet(cycle - lag, q, sign, jitter)
        femur = q[f"femur_{side}"]
        shank = q[f"shank_{side}"]
        sides.append((side, sign, hjc_row, ajc, foot_rot, s, femur, shank))

    # Pelvis height: each loaded leg proposes the height at which its knee
    # has the stance flexion (blended smoothly between the legs); no leg may
    # have to stretch beyond its length.
    knee_knots = _STANCE_KNEE_KNOTS
    proposals, weights, limits = [], [], []
    for side, sign, hjc_row, ajc, foot_rot, s, femur, shank in sides:
        hjc = pelvis[:, hjc_row]  # height still 0 here
        flex = np.deg2rad(np.interp(s, *knee_knots) * q["knee_scale"])
        reach = np.sqrt(femur**2 + shank**2 + 2 * femur * shank * np.cos(flex))
        horizontal = np.sum((hjc[:, :2] - ajc[:, :2]) ** 2, axis=1)
        lift = ajc[:, 2] - hjc[:, 2]
        proposals.append(lift + np.sqrt(np.maximum(reach**2 - horizontal, 0.0)))
        weights.append(np.where(s < _LOADED, np.sin(np.pi * s / _LOADED) ** 2, 0.0))
        longest = (femur + shank) * (1 - 1e-6)
        limits.append(lift + np.sqrt(np.maximum(longest**2 - horizontal, 0.0)))
    weights = np.array(weights)
    height = np.sum(weights * np.array(proposals), axis=0) / weights.sum(axis=0)
    height = np.minimum(height, np.min(limits, axis=0))
    pelvis[:, :, 2] += height[:, None]

    out = np.empty((n_frames, 15, 3))
    out[:, _IDX["LASI"]] = pelvis[:, 0]
    out[:, _IDX["RASI"]] = pelvis[:, 1]
    out[:, _IDX["SACR"]] = pelvis[:, 2]
    forward = np.array([1.0, 0.0, 0.0])
    e_left = np.array([0.0, 1.0, 0.0])
    fs, ah = q["foot_scale"], q["ankle_height"]
    foot_hee = np.array([-0.065 * fs, 0.0, -(ah - 0.04 * fs)])
    for side, sign, hjc_row, ajc, foot_rot, s, femur, shank in sides:
        hjc = pelvis[:, hjc_row]
        # Two-segment inverse kinematics: the knee lies in the plane of the
        # hip-ankle line and the walking direction, in front of that line.
        span = ajc - hjc
        d = np.clip(np.linalg.norm(span, axis=1), abs(femur - shank) + 1e-6, femur + shank - 1e-6)
        axis = _unit(span)
        cos_hip = (femur**2 + d**2 - shank**2) / (2 * femur * d)
        normal = _unit(forward - (axis @ forward)[:, None] * axis)
        kjc = hjc + femur * (cos_hip[:, None] * axis + np.sqrt(1 - cos_hip**2)[:, None] * normal)
        ajc = kjc + shank * _unit(ajc - kjc)
        u_thigh = _unit(kjc - hjc)
        u_shank = _unit(ajc - kjc)
        # Segment frames: lateral axis orthogonal to the segment, anterior
        # axis completing it; markers fixed in these frames keep their
        # distances within a segment exactly.
        lat_t = sign * _unit(e_left - (u_thigh @ e_left)[:, None] * u_thigh)
        lat_s = sign * _unit(e_left - (u_shank @ e_left)[:, None] * u_shank)
        ant_t = sign * np.cross(u_thigh, lat_t)
        ant_s = sign * np.cross(u_shank, lat_s)
        a_t, a_s = q[f"thigh_angle_{side}"], q[f"tibia_angle_{side}"]
        out[:, _IDX[side + "THI"]] = (
            kjc
            - q[f"thigh_fraction_{side}"] * femur * u_thigh
            + q["thigh_offset"] * (np.cos(a_t) * lat_t + np.sin(a_t) * ant_t)
        )
        out[:, _IDX[side + "KNE"]] = kjc + q["knee_half_width"] * lat_t
        out[:, _IDX[side + "TIB"]] = (
            ajc
            - q[f"tibia_fraction_{side}"] * shank * u_shank
            + q["tibia_offset"] * (np.cos(a_s) * lat_s + np.sin(a_s) * ant_s)
        )
        out[:, _IDX[side + "ANK"]] = ajc + q["ankle_half_width"] * lat_s
        foot_toe = np.array([0.14 * fs, -sign * 0.01 * fs, -(ah - 0.05 * fs)])
        foot = np.einsum("fij,mj->fmi", foot_rot, np.vstack([foot_hee, foot_toe]))
        out[:, _IDX[side + "HEE"]] = ajc + foot[:, 0]
        out[:, _IDX[side + "TOE"]] = ajc + foot[:, 1]
    world = out @ _rot_z(np.array(heading)).T
    world[:, :, :2] += start
    return world


def _smooth_noise(rng, n_frames, n_markers, rate, scale):
    """Soft-tissue wobble: a few random low-frequency sinusoids per coordinate."""
    t = np.arange(n_frames) / rate
    n_waves = 3
    freq = rng.uniform(0.5, 3.0, (n_waves, n_markers, 3))
    phase = rng.uniform(0, 2 * np.pi, (n_waves, n_markers, 3))
    amp = rng.normal(0.0, 1.0, (n_waves, n_markers, 3))
    # Sum of n_waves sinusoids with N(0, 1) amplitudes has variance n_waves / 2.
    amp *= scale[None, :, None] / np.sqrt(n_waves / 2)
    waves = np.sin(2 * np.pi * freq[None] * t[:, None, None, None] + phase[None])
    return np.einsum("fwmc,wmc->fmc", waves, amp)


def _gaps(rng, n_frames, rates, mean_length):
    """Boolean ``(n_frames, n_markers)`` mask of contiguous gaps.

    Gaps start at random frames and last a geometric number of frames
    (mean ``mean_length``); starts are drawn so that each marker is missing
    about ``rates[j]`` of the time.
    """
    n_markers = rates.size
    # Stationary share of a renewal on/off process: p L / (1 + p L) = rate.
    p_start = rates / ((1.0 - rates) * mean_length)
    starts = rng.random_sample((n_frames, n_markers)) < p_start
    lengths = rng.geometric(1.0 / mean_length, size=(n_frames, n_markers))
    # A frame is missing while it lies inside the latest gap started at or
    # before it: track the end of the furthest-reaching gap so far.
    ends = np.where(starts, np.arange(n_frames)[:, None] + lengths, -1)
    reach = np.maximum.accumulate(ends, axis=0)
    return reach > np.arange(n_frames)[:, None]


def make_synthetic_gait(
    n_people: int = 6,
    n_frames_per_person: int = 400,
    markers="helen-hayes",
    noise: float = 2.0,
    random_state=None,
    *,
    n_trials_per_person: int = 2,
    leg_length_range=(550.0, 1000.0),
    missing_rate: float = 0.0,
    rate: float = 100.0,
):
    """Generate labeled walking frames of synthetic people of different sizes.

    A kinematic walking model (pelvis, two-segment legs, rigid feet; see the
    module docstring) produces the Helen Hayes lower-body markers in mm, z-up
    (or the model's vertical axis), for children and adults walking straight
    along a random heading at their own speed and cadence. The result has the
    layout of the real data loader (:func:`~sklearn_mocap.datasets.load_gait`),
    so that demos and tests run anywhere.

    Parameters
    ----------
    n_people : int, default=6
        Number of synthetic people; person ``i`` is named ``"synthetic-ii"``.
    n_frames_per_person : int, default=400
        Frames per person, split evenly (as far as possible) over the
        person's trials.
    markers : str, sequence of str or MarkerModel, default='helen-hayes'
        The marker model. Any subset or reordering of the 15 Helen Hayes
        markers can be generated, with any vertical axis (the data are rotated
        so that "up" is the model's vertical axis, keeping a right-handed
        frame); a marker the generator does not know raises ``ValueError``.
    noise : float, default=2.0
        Standard deviation in mm of the soft-tissue noise, a smooth wobble
        (plus a quarter of it as white measurement noise), scaled per marker:
        1.6x on thigh markers, 1.3x on tibia markers, 0.6x on foot markers.
        ``0`` gives the exact rigid-segment model.
    random_state : int, RandomState instance or None, default=None
        Drives every random choice; a given value gives identical output, and
        the same people and walks whatever ``noise`` and ``missing_rate``.
    n_trials_per_person : int, default=2
        Separate walks per person, each with its own heading, start point
        and starting phase.
    leg_length_range : (float, float), default=(550.0, 1000.0)
        Range in mm of the leg length (ASIS to malleolus, the clinical
        measure), drawn uniformly per person: about 550 is a small child,
        1000 a tall adult. Every other body dimension follows from it, with
        individual spread.
    missing_rate : float, default=0.0
        Average share of missing marker samples, as contiguous gaps (mean 12
        frames) that hit foot and tibia markers more often than pelvis
        markers. Missing markers are NaN in ``marker_arrays`` and produce no
        point in ``frames``.
    rate : float, default=100.0
        Frame rate in Hz.

    Returns
    -------
    data : :class:`~sklearn.utils.Bunch`
        marker_arrays : ndarray of shape (n_frames, n_markers, 3)
            Marker positions in model order (mm), NaN where missing.
        frames : list of ndarray of shape (n_points, 3)
            The same points, shuffled within each frame.
        labels : list of ndarray of shape (n_points,)
            Marker index of every point of ``frames``.
        groups : ndarray of str of shape (n_frames,)
            Person of every frame, for grouped cross-validation.
        trials : ndarray of str of shape (n_frames,)
            Trial of every frame, ``'<subject>/Straight/walk-<k>'`` (the
            ``'<subject>/<type>/<trial>'`` form of the real loader).
        trial_types : ndarray of str of shape (n_frames,)
            ``'Straight'`` for every frame (no turns are simulated).
        frame_index : ndarray of int of shape (n_frames,)
            Frame number within its trial, from 0.
        marker_names : tuple of str
            The model's marker names, in model order.
        model : MarkerModel
            The marker model generated.
        subjects : list of str
            The person ids in order.
        trial_names : list of str
            Unique trials, in order.
        subject_info : pandas.DataFrame
            Per person: leg length, pelvis width (mm), walking speed (mm/s),
            cadence (steps/min), stride length (mm).
        rate : float
            Frame rate in Hz.
        DESCR : str
            A description of the data set.

    Examples
    --------
    >>> from sklearn_mocap.datasets._synthetic import make_synthetic_gait
    >>> data = make_synthetic_gait(n_people=2, n_frames_per_person=50, random_state=0)
    >>> data.marker_arrays.shape
    (100, 15, 3)
    >>> data.subjects, data.groups[:2].tolist()
    (['synthetic-00', 'synthetic-01'], ['synthetic-00', 'synthetic-00'])
    >>> data.labels[0].shape
    (15,)
    """
    for name, value, low in (
        ("n_people", n_people, 1),
        ("n_frames_per_person", n_frames_per_person, 1),
        ("n_trials_per_person", n_trials_per_person, 1),
    ):
        if not isinstance(value, numbers.Integral) or isinstance(value, bool) or value < low:
            raise ValueError(f"{name} must be an integer >= {low}; got {value!r}.")
    if n_trials_per_person > n_frames_per_person:
        raise ValueError(
            f"n_trials_per_person={n_trials_per_person} exceeds n_frames_per_person="
            f"{n_frames_per_person}: every trial needs at least one frame."
        )
    if not isinstance(noise, numbers.Real) or not np.isfinite(noise) or noise < 0:
        raise ValueError(f"noise must be a finite number >= 0 (mm); got {noise!r}.")
    if not isinstance(missing_rate, numbers.Real) or not 0 <= missing_rate < 1:
        raise ValueError(f"missing_rate must be in [0, 1); got {missing_rate!r}.")
    if not isinstance(rate, numbers.Real) or not np.isfinite(rate) or rate <= 0:
        raise ValueError(f"rate must be a positive number (Hz); got {rate!r}.")
    leg_length_range = _check_range(leg_length_range, "leg_length_range", 0.0)
    model = get_marker_model(markers)
    unknown = [n for n in model.names if n not in _IDX]
    if unknown:
        raise ValueError(
            f"make_synthetic_gait cannot produce the markers {', '.join(unknown)}; it "
            f"generates only the Helen Hayes lower-body markers {', '.join(_NAMES)}."
        )
    columns = np.array([_IDX[n] for n in model.names])

    rng = check_random_state(random_state)
    # Separate streams, so that the same seed gives the same people and
    # walks whatever the noise and missing rate.
    walk_rng, noise_rng, gap_rng, shuffle_rng = (
        np.random.RandomState(seed) for seed in rng.randint(0, 2**31 - 1, size=4)
    )
    people = _draw_people(walk_rng, n_people, leg_length_range)
    subjects = [f"synthetic-{i:02d}" for i in range(n_people)]
    noise_scale = noise * _per_marker(_NOISE_FACTOR)
    missing_weight = _per_marker(_MISSING_WEIGHT)
    missing_weight = missing_weight / missing_weight.mean()

    arrays, groups, trials, frame_index = [], [], [], []
    bounds = np.linspace(0, n_frames_per_person, n_trials_per_person + 1).round().astype(int)
    sizes = np.diff(bounds)
    for i, subject in enumerate(subjects):
        q = {k: v[i] for k, v in people.items()}
        for k, n in enumerate(sizes):
            walk = _walk(q, n, rate, walk_rng)
            if noise > 0:
                walk += _smooth_noise(noise_rng, n, 15, rate, noise_scale)
                walk += noise_rng.normal(0.0, 0.25 * noise, walk.shape)
            if missing_rate > 0:
                rates = np.clip(missing_rate * missing_weight, 0.0, 0.95)
                walk[_gaps(gap_rng, n, rates, 12.0)] = np.nan
            arrays.append(walk)
            groups.append(np.full(n, subject))
            trials.append(np.full(n, f"{subject}/Straight/walk-{k + 1:02d}"))
            frame_index.append(np.arange(n))
    marker_arrays = np.concatenate(arrays)[:, columns]
    if model.axis != 2:
        # A cyclic permutation of the axes moves "up" and keeps handedness
        # (a reflection would turn left into right).
        marker_arrays = np.roll(marker_arrays, model.axis - 2, axis=-1)
    marker_arrays = np.ascontiguousarray(marker_arrays)
    frames, labels = markers_to_frames(marker_arrays, random_state=shuffle_rng)

    import pandas as pd

    info = pd.DataFrame(
        {
            "leg_length": people["leg_length"],
            "pelvis_width": people["pelvis_width"],
            "speed": people["speed"],
            "cadence": 120.0 * people["cadence"],  # steps per minute
            "stride_length": people["stride_length"],
        },
        index=pd.Index(subjects, name="subject"),
    )
    descr = (
        f"Synthetic gait: {n_people} people x {n_frames_per_person} frames at {rate:g} Hz, "
        f"{model.n_markers} markers ({model.name}), soft-tissue noise {noise:g} mm, "
        f"missing rate {missing_rate:g}. Leg length {info.leg_length.min():.0f}-"
        f"{info.leg_length.max():.0f} mm, speed {info.speed.min() / 1000:.2f}-"
        f"{info.speed.max() / 1000:.2f} m/s."
    )
    trials = np.concatenate(trials)
    return Bunch(
        marker_arrays=marker_arrays,
        frames=frames,
        labels=labels,
        groups=np.concatenate(groups),
        trials=trials,
        trial_types=np.full(trials.shape, "Straight"),
        frame_index=np.concatenate(frame_index),
        marker_names=tuple(model.names),
        model=model,
        subjects=subjects,
        trial_names=list(dict.fromkeys(trials.tolist())),
        subject_info=info,
        rate=float(rate),
        DESCR=descr,
    )

"""Sanity checks at labeling time: does a capture look like the frames the labeler was trained on?

A labeler trained on one lab's coordinates labels whatever it is given. A
capture whose vertical axis is another one, whose coordinates are in other
units, or whose body is of a size far outside the training people's gets
no labels or confidently wrong ones (and a batch where next to nothing gets
labeled says so). :class:`CaptureProfile` holds what
``MarkerLabeler.fit`` learns of its training frames, and
:func:`check_capture` compares a batch of frames with it (robust
batch-level statistics: medians over frames, so that ghosts and occlusions
of single frames do not decide), returning a :class:`CaptureReport`.

A batch can also look right as a whole and still miss some markers: a model
trained on walks may label some markers of a static standing trial (the toes
of feet side by side) in few frames or none, a pose its training never held.
:func:`marker_label_rates` reports per marker how often it was labeled and
warns (:class:`LabelRateWarning`) when a marker the training frames held in
most frames gets labeled in few of the batch's frames.

Handedness is not checked: a mirrored capture is a mirror-image body, which
the labeler labels as its mirror image (every left/right pair swapped),
and nothing in the lower-body markers tells the two apart. The placement
asymmetries of thigh and tibia markers have no sign common to the people
of a lab (see the user guide), so a mirrored capture gets no warning.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "CaptureMismatchWarning", "CaptureProfile", "CaptureReport", "LabelRateWarning", "check_capture",
    "learn_profile", "marker_label_rates",
]

#: Fewest frames of four points or more for a verdict on a batch (one frame's spread says little).
MIN_FRAMES = 10
#: Fewest labeled markers of a frame that measures the body's size.
MIN_LABELED = 5
#: Fewest frames that measure it for a verdict on the body's size (a body the verifier's
#: intervals hardly fit gets a few such frames only).
MIN_SIZE_FRAMES = 5
#: The capture's extent may differ from the training's by this factor either way before its
#: units are in doubt (a cloud of the model's markers only against one with the lab's other markers).
UNITS_FACTOR = 3.0
#: A body's size may lie this factor outside the training people's range before it is in doubt.
SIZE_FACTOR = 1.25
#: Fewest labels per marker and frame (among frames with as many points as the model has
#: markers) below which a batch is in doubt: what training-like frames give is far above it,
#: a capture the verifier's intervals do not fit (other sizes, units) gets next to none.
MIN_LABEL_RATE = 0.15
#: A marker labeled in less than this share of the frames its training frames held it in (among frames
#: with as many points as the model has markers) is flagged: a pose, or a placement, the training lacked.
MARKER_RATE_FACTOR = 0.5


class CaptureMismatchWarning(UserWarning):
    """A capture does not look like the training frames (axis, units or body size): its labels are in doubt."""


class LabelRateWarning(UserWarning):
    """Some markers got labeled in far fewer frames than the training frames held them: a pose not trained on?

    The labels given are kept (they are as right as ever); the markers flagged
    are missing from many frames. Filter it like any warning, e.g.
    ``warnings.simplefilter("ignore", LabelRateWarning)``.
    """


@dataclass(frozen=True)
class CaptureProfile:
    """What a labeler learns in ``fit`` of its training frames' geometry.

    Attributes
    ----------
    vertical_axis : int
        The model's vertical axis.
    vertical_ratio : float
        Median over training frames of the vertical spread of a frame's
        points over its largest horizontal spread (spread: the range between
        the 5th and the 95th percentile).
    cloud_extent, marker_extent : float
        Median over training frames of the points' median distance from
        their coordinate-wise median: of the frames as given, and of their
        model markers only.
    pair_distance : ndarray of shape (n_markers, n_markers)
        Median over training frames of every pair of markers' distance.
    size_range : tuple of float
        The smallest and largest body size of a training person (of a
        frame, without groups), relative to ``pair_distance`` (see
        :func:`body_sizes`).
    marker_presence : ndarray of shape (n_markers,) or None
        Per marker, the share of the training frames with as many points as
        the model has markers in which it is present (``None``: a profile
        learned before it was measured).
    """

    vertical_axis: int
    vertical_ratio: float
    cloud_extent: float
    marker_extent: float
    pair_distance: np.ndarray = field(repr=False)
    size_range: tuple
    marker_presence: np.ndarray | None = field(default=None, repr=False)


@dataclass(frozen=True)
class CaptureReport:
    """How a batch of frames compares with a labeler's training frames.

    Attributes
    ----------
    n_frames : int
        Frames with four points or more (those the statistics read).
    spread : ndarray of shape (3,) or None
        Median per-axis spread of the frames' points (``None``: too few frames).
    extent_ratio : float or None
        The frames' extent over the training frames' (see :class:`CaptureProfile`).
    body_size : float or None
        The labeled bodies' size relative to the training's median (from the
        frames with at least ``MIN_LABELED`` labels; ``None``: fewer than
        ``MIN_SIZE_FRAMES`` such frames).
    label_rate : float or None
        Labels per marker of the frames that hold as many points as the model
        has markers (``None``: no labels given, or no such frame).
    problems : tuple of str
        What does not look like the training frames, one sentence each.
    marker_rates : ndarray of shape (n_markers,) or None
        Per marker, the share of those frames in which it is labeled.
    marker_frames : int
        How many frames ``marker_rates`` counts: those with as many points as
        the model has markers (0 when it was not measured).
    low_markers : tuple of int
        The markers labeled in less than ``MARKER_RATE_FACTOR`` of the share
        of training frames that held them (see :func:`marker_label_rates`);
        they do not make the report fail (``ok``): the labels stay.
    """

    n_frames: int
    spread: np.ndarray | None
    extent_ratio: float | None
    body_size: float | None
    label_rate: float | None = None
    problems: tuple = ()
    marker_rates: np.ndarray | None = field(default=None, repr=False)
    low_markers: tuple = ()
    marker_frames: int = 0

    @property
    def ok(self) -> bool:
        """``True`` when no check failed (also when there were too few frames to check)."""
        return not self.problems

    def __str__(self):
        if self.spread is None:
            return f"capture check: too few frames ({self.n_frames} with 4 points or more) to check"
        size = "not measured" if self.body_size is None else f"{self.body_size:.2f} of the training's"
        head = (f"capture check on {self.n_frames} frames: extent {self.extent_ratio:.3g} of the training's, "
                f"body size {size}")
        return head + ("; " + "; ".join(self.problems) if self.problems else "; looks like the training frames")


def _spreads(frames):
    """Per frame of four points or more, the 5th-95th percentile range of each axis, and the frame's extent."""
    spread, extent = [], []
    for frame in frames:
        if len(frame) >= 4:
            low, high = np.percentile(frame, [5, 95], axis=0)
            spread.append(high - low)
            extent.append(np.median(np.linalg.norm(frame - np.median(frame, axis=0), axis=1)))
    return np.reshape(spread, (-1, 3)), np.asarray(extent)


def _vertical_ratio(spread, axis):
    horizontal = np.delete(spread, axis, axis=-1).max(axis=-1)
    return spread[..., axis] / np.maximum(horizontal, np.finfo(float).tiny)


def _pair_distances(marker_arrays):
    diff = marker_arrays[:, :, None, :] - marker_arrays[:, None, :, :]
    return np.linalg.norm(diff, axis=3)


def body_sizes(marker_arrays, pair_distance):
    """Per frame, the median over its present marker pairs of their distance over ``pair_distance``.

    NaN for a frame with fewer than ``MIN_LABELED`` markers.
    """
    arrays = np.asarray(marker_arrays, dtype=float)
    present = ~np.isnan(arrays).any(axis=2)
    sizes = np.full(len(arrays), np.nan)
    upper = np.triu(np.ones(arrays.shape[1], dtype=bool), 1)
    for i in np.flatnonzero(present.sum(axis=1) >= MIN_LABELED):
        d = _pair_distances(arrays[i : i + 1])[0]
        use = upper & present[i][:, None] & present[i][None, :] & (pair_distance > 0)
        if use.any():
            sizes[i] = np.median(d[use] / pair_distance[use])
    return sizes


def learn_profile(frames, marker_arrays, vertical_axis, groups=None):
    """The :class:`CaptureProfile` of training frames (``frames`` as given, their model markers ``marker_arrays``)."""
    arrays = np.asarray(marker_arrays, dtype=float)
    spread, extent = _spreads(frames)
    markers_only = [a[~np.isnan(a).any(axis=1)] for a in arrays]
    _, marker_extent = _spreads(markers_only)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # a pair of markers never both present: NaN, then 0
        # Frames one at a time: a batch's difference table would hold n_frames * n_markers**2 * 3 values.
        pair = np.nanmedian(np.stack([_pair_distances(arrays[i : i + 1])[0] for i in range(len(arrays))]), axis=0)
    pair = np.nan_to_num(pair)
    sizes = body_sizes(arrays, pair)
    groups = np.arange(len(arrays)) if groups is None else np.asarray(groups)
    per_person = [np.nanmedian(sizes[groups == g]) for g in np.unique(groups) if np.isfinite(sizes[groups == g]).any()]
    full = np.array([len(f) >= arrays.shape[1] for f in frames], dtype=bool)
    present = ~np.isnan(arrays[full] if full.any() else arrays).any(axis=2)
    return CaptureProfile(
        vertical_axis=int(vertical_axis),
        vertical_ratio=float(np.median(_vertical_ratio(spread, vertical_axis))) if len(spread) else np.nan,
        cloud_extent=float(np.median(extent)) if len(extent) else np.nan,
        marker_extent=float(np.median(marker_extent)) if len(marker_extent) else np.nan,
        pair_distance=pair,
        size_range=(float(min(per_person)), float(max(per_person))) if per_person else (np.nan, np.nan),
        marker_presence=present.mean(axis=0) if len(present) else None,
    )


def _units_hint(ratio):
    for factor, what in [(1e-3, "metres read as millimetres"), (1e-1, "centimetres read as millimetres"),
                         (1 / 25.4, "inches read as millimetres"), (1e3, "micrometres, or millimetres read as metres")]:
        if abs(np.log(ratio / factor)) < np.log(2):
            return f" (about {factor:g}: {what}?)"
    return ""


def check_capture(profile, frames, marker_arrays=None):
    """Compare a batch of frames with a labeler's training frames.

    Parameters
    ----------
    profile : CaptureProfile
        The labeler's ``capture_profile_``.
    frames : list of ndarray of shape (n_points, 3)
        The frames as given to the labeler.
    marker_arrays : ndarray of shape (n_frames, n_markers, 3), optional
        The markers the labeler labeled in them (NaN where none): with
        them, the bodies' size and the share of markers labeled are
        checked too.

    Returns
    -------
    report : CaptureReport
    """
    spread, extent = _spreads(frames)
    if len(spread) < MIN_FRAMES:
        return CaptureReport(len(spread), None, None, None)
    problems = []
    axis = profile.vertical_axis
    median_spread = np.median(spread, axis=0)
    if _vertical_ratio(median_spread, axis) < 1 <= profile.vertical_ratio:
        widest = "xyz"[int(np.argmax(median_spread))]
        problems.append(
            f"vertical axis: the frames spread most along {widest}, while the training frames' vertical axis "
            f"{'xyz'[axis]} spreads most (label with vertical_axis='{widest}' or rotate the capture)"
        )
    # A profile of training frames too small to measure (NaN) checks nothing it lacks.
    ratio = float(np.median(extent)) / profile.cloud_extent if profile.cloud_extent > 0 else np.nan
    low, high = profile.marker_extent / profile.cloud_extent / UNITS_FACTOR, UNITS_FACTOR
    if np.isfinite(ratio) and np.isfinite(low) and not low <= ratio <= high:
        problems.append(f"units: the frames are {ratio:.3g} times the size of the training frames{_units_hint(ratio)}")
    size = rate = marker_rates = None
    low_markers, marker_frames = (), 0
    if marker_arrays is not None:
        arrays = np.asarray(marker_arrays, dtype=float)
        marker_rates, marker_frames = _marker_rates(frames, arrays)
        if marker_rates is not None:
            rate = float(marker_rates.mean())
            if rate < MIN_LABEL_RATE:
                problems.append(
                    f"labels: {100 * rate:.1f} % of the markers labeled in frames with points enough for all, the "
                    f"frames {ratio:.3g} times the size of the training frames (another body size, or units?)"
                )
            else:
                low_markers = _low_markers(profile, marker_rates)
        sizes = body_sizes(arrays, profile.pair_distance)
        if np.isfinite(sizes).sum() >= MIN_SIZE_FRAMES:
            size = float(np.nanmedian(sizes))
            smallest, largest = profile.size_range
            if np.isfinite(smallest) and not smallest / SIZE_FACTOR <= size <= largest * SIZE_FACTOR:
                problems.append(
                    f"body size: the labeled bodies are {size:.2f} times the training's median, outside the "
                    f"training people's {smallest:.2f}-{largest:.2f} by more than a factor {SIZE_FACTOR}"
                )
    return CaptureReport(
        len(spread), median_spread, ratio, size, rate, tuple(problems), marker_rates, low_markers, marker_frames
    )


def _marker_rates(frames, arrays):
    """Per marker, the share of the frames with as many points as markers in which it is labeled (``None``:
    fewer than ``MIN_FRAMES`` such frames), and how many such frames there are."""
    full = np.array([len(f) >= arrays.shape[1] for f in frames], dtype=bool)
    if full.sum() < MIN_FRAMES:
        return None, int(full.sum())
    return (~np.isnan(arrays[full]).any(axis=2)).mean(axis=0), int(full.sum())


def _low_markers(profile, marker_rates):
    """The markers labeled in less than ``MARKER_RATE_FACTOR`` of their training presence (of the batch's best
    marker's share, for a profile without it)."""
    presence = getattr(profile, "marker_presence", None)
    reference = np.full(len(marker_rates), marker_rates.max()) if presence is None else np.asarray(presence)
    return tuple(int(m) for m in np.flatnonzero(marker_rates < MARKER_RATE_FACTOR * reference))


def _label_rate_message(report, names, presence=None):
    """The :class:`LabelRateWarning` sentence for the ``low_markers`` of ``report`` (marker ``names``)."""
    low = report.low_markers
    rates = ", ".join(f"{names[m]}{' labeled' if k == 0 else ''} in {100 * report.marker_rates[m]:.0f} %"
                      for k, m in enumerate(low))
    trained = "" if presence is None else (
        "; the training frames held them in " + ", ".join(f"{100 * presence[m]:.0f} %" for m in low))
    return (f"{rates} of frames (of the {report.marker_frames} frames with points enough for all markers{trained}): "
            "was this pose in the training trials (a static trial: train on static trials too), or are these "
            "markers missing from the capture?")


def marker_label_rates(labeler, X, labels=None, *, warn=True):
    """Per marker, how often a fitted labeler labels it in a batch of frames, and whether that is too seldom.

    A batch-level check, as cheap as counting: a marker is flagged when the
    share of frames (with as many points as the model has markers) in which
    it is labeled is under ``MARKER_RATE_FACTOR`` of the share of training
    frames that held it. Which markers are present in a capture is not
    known without its labels: a flagged marker is either missing from the
    capture or, more often, in a pose the training frames lacked (a model
    trained on walks labels few knees and feet of a static standing trial).
    A batch of fewer than ``MIN_FRAMES`` such frames flags nothing, and a
    batch that fails :func:`check_capture`'s own label-rate rule (next to
    nothing labeled) is that rule's to report.

    Parameters
    ----------
    labeler : MarkerLabeler
        Fitted.
    X : list of array-like of shape (n_points, 3) or padded 3-D array
        The frames.
    labels : list of ndarray of shape (n_points,), optional
        Their labels (from ``labeler.predict``); without them the frames are
        labeled first, with the capture checks off.
    warn : bool, default=True
        Warn (:class:`LabelRateWarning`) when a marker is flagged.

    Returns
    -------
    rates : pandas.DataFrame
        One row per marker, in model order: ``labeled %`` (of all frames),
        ``trained %`` (of the training frames that held it; NaN for a model
        saved before it was measured) and ``flagged``.

    Examples
    --------
    A tiny ensemble alone (``complete=False``) fits in seconds:

    >>> from sklearn_mocap import MarkerLabeler
    >>> from sklearn_mocap.datasets import make_synthetic_gait
    >>> from sklearn_mocap.ensemble import GreedyBottomUp
    >>> from sklearn_mocap.sanity import marker_label_rates
    >>> data = make_synthetic_gait(n_people=3, n_frames_per_person=20, random_state=0)
    >>> labeler = MarkerLabeler(complete=False, max_solver_size=2, target_hit_rate=0.9,
    ...                         strategy=GreedyBottomUp(max_candidates=2), random_state=0)
    >>> labeler = labeler.fit(data.frames, data.labels, groups=data.groups)
    >>> rates = marker_label_rates(labeler, data.frames, warn=False)
    >>> list(rates.columns), rates["trained %"].tolist()[:3]
    (['labeled %', 'trained %', 'flagged'], [100.0, 100.0, 100.0])
    """
    import pandas as pd

    from .frames import check_frames, frames_to_markers

    frames = check_frames(X)
    if labels is None:
        labels = labeler._label(frames, evidence=False, checks=False)[0]
    names = labeler.model_.names
    profile = getattr(labeler, "capture_profile_", None)
    if profile is None:
        # A model saved before the capture checks: the label rates alone, against the batch's best marker.
        arrays, _ = frames_to_markers(frames, labels, len(names))
        rates, n_full = _marker_rates(frames, arrays)
        low = () if rates is None or rates.mean() < MIN_LABEL_RATE else _low_markers(None, rates)
        report = CaptureReport(n_full, None, None, None, marker_rates=rates, low_markers=low, marker_frames=n_full)
    else:
        report = labeler.check_capture(frames, labels)
    counts = np.zeros(len(names), dtype=np.int64)
    for lab in labels:
        counts[np.unique(lab[lab >= 0])] += 1
    presence = getattr(profile, "marker_presence", None)
    flagged = np.zeros(len(names), dtype=bool)
    flagged[list(report.low_markers)] = True
    if warn and report.low_markers:
        warnings.warn(_label_rate_message(report, names, presence), LabelRateWarning, stacklevel=2)
    return pd.DataFrame(
        {
            "labeled %": 100 * counts / max(len(labels), 1),
            "trained %": np.full(len(names), np.nan) if presence is None else 100 * np.asarray(presence),
            "flagged": flagged,
        },
        index=pd.Index(names, name="marker"),
    )

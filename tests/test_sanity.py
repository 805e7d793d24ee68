"""Capture checks at labeling time: axis, units and body size against the training frames."""

import glob
import os
import warnings
from pathlib import Path

import numpy as np
import pytest

from sklearn_mocap import CaptureMismatchWarning, MarkerLabeler
from sklearn_mocap.datasets import load_gait
from sklearn_mocap.io import read_c3d
from sklearn_mocap.sanity import CaptureReport, check_capture, learn_profile
from sklearn_mocap.simulation import simulate_frames

# The synthetic people and conftest's session labeler fitted on all but the last (test_bounds' names for them).
from test_bounds import fitted, people  # noqa: E402, F401

TRAIN = ["HC030A", "HC033A", "HC038A", "HC044A"]
TEST = ["HC039A", "HC050A", "HC055A"]
GEA = Path(os.environ.get("SKLEARN_MOCAP_GAIT_GEA", Path(__file__).resolve().parents[2] / "shared/data/gait-gea"))


@pytest.fixture(scope="module")
def held_out(people):
    """Frames of the person the labeler never saw: every marker and one ghost."""
    test = np.flatnonzero(np.asarray(people.groups) == people.subjects[-1])[::5]
    return simulate_frames(people.marker_arrays[test], n_occlusions=0, n_ghosts=1, random_state=4)[0]


@pytest.fixture(scope="module")
def real(gait_mcgill):
    return load_gait(gait_mcgill, subjects=TRAIN + TEST, trial_types=["Straight"])


@pytest.fixture(scope="module")
def profile(real):
    """What a labeler fitted on the raw clouds of the TRAIN people learns (the checks need no more)."""
    train = np.flatnonzero(np.isin(real.groups, TRAIN))
    return learn_profile([real.frames[i] for i in train], real.marker_arrays[train], 2, real.groups[train])


def _labels_with_warning(labeler, frames, match):
    with pytest.warns(CaptureMismatchWarning, match=match):
        labels = labeler.predict(frames)
    assert [len(lab) for lab in labels] == [len(f) for f in frames]
    return labels


def _no_warning(labeler, frames):
    with warnings.catch_warnings():
        warnings.simplefilter("error", CaptureMismatchWarning)
        return labeler.predict(frames)


def test_a_person_not_trained_on_raises_no_warning_and_keeps_the_labels(fitted, held_out):
    labels = _no_warning(fitted, held_out)
    assert sum((lab >= 0).sum() for lab in labels) > 10 * len(held_out)
    report = fitted.check_capture(held_out, labels)
    assert isinstance(report, CaptureReport) and report.ok and report.body_size is not None
    assert "looks like the training frames" in str(report)


@pytest.mark.parametrize("person", TEST)
def test_real_people_not_trained_on_pass_the_checks(real, profile, person):
    """The raw clouds of other gait-mcgill people, with the lab's labels, as a labeler would see them."""
    index = np.flatnonzero(real.groups == person)[::10]
    report = check_capture(profile, [real.frames[i] for i in index], real.marker_arrays[index])
    assert report.ok and report.body_size is not None, str(report)


def test_another_lab_passes_the_checks(profile):
    paths = sorted(glob.glob(str(GEA / "*" / "*.c3d")))
    if not paths:
        pytest.skip(f"gait-gea captures not found at {GEA} (set SKLEARN_MOCAP_GAIT_GEA)")
    for path in paths:
        capture = read_c3d(path)
        report = check_capture(profile, capture.frames[::10], capture.marker_arrays[::10])
        assert report.ok and report.body_size is not None, (path, str(report))


def test_a_y_up_capture_of_real_people_fails_the_check(real, profile):
    index = np.flatnonzero(real.groups == TEST[0])[::10]
    frames = [real.frames[i][:, [0, 2, 1]] for i in index]
    report = check_capture(profile, frames, real.marker_arrays[index][:, :, [0, 2, 1]])
    assert [p.split(":")[0] for p in report.problems] == ["vertical axis"]


def test_a_metres_capture_of_real_people_fails_the_check(real, profile):
    index = np.flatnonzero(real.groups == TEST[0])[::10]
    report = check_capture(profile, [real.frames[i] / 1000 for i in index])
    assert len(report.problems) == 1 and "metres read as millimetres" in report.problems[0]


def test_a_y_up_capture_warns_and_is_left_unlabeled(fitted, held_out):
    y_up = [f[:, [0, 2, 1]] * [1, 1, -1] for f in held_out]
    labels = _labels_with_warning(fitted, y_up, "vertical axis: the frames spread most along y")
    assert all((lab == -1).all() for lab in labels)
    # Told the right axis, the labeler's checks pass on the same frames.
    assert fitted.check_capture([f[:, [0, 2, 1]] * [1, -1, 1] for f in y_up]).ok


def test_a_capture_in_metres_warns_and_says_so(fitted, held_out):
    labels = _labels_with_warning(fitted, [f / 1000 for f in held_out], "units: .*metres read as millimetres")
    assert all((lab == -1).all() for lab in labels)


@pytest.mark.parametrize("factor", [0.5, 2.0])
def test_a_body_far_outside_the_training_sizes_warns_and_is_left_unlabeled(fitted, held_out, factor):
    centre = [np.median(f, axis=0) for f in held_out]
    scaled = [c + factor * (f - c) for f, c in zip(held_out, centre)]
    labels = _labels_with_warning(fitted, scaled, "body size|units|labels")
    assert all((lab == -1).all() for lab in labels)


def test_warn_keeps_the_labels_and_off_does_not_check(fitted, held_out):
    metres = [f / 1000 for f in held_out[:20]]
    y_up = [f[:, [0, 2, 1]] for f in held_out]
    expected = fitted.set_params(capture_checks="off").predict(y_up)
    try:
        fitted.set_params(capture_checks="warn")
        with pytest.warns(CaptureMismatchWarning, match="labels are kept"):
            kept = fitted.predict(y_up)
        for a, b in zip(kept, expected):
            np.testing.assert_array_equal(a, b)
        fitted.set_params(capture_checks="off")
        _no_warning(fitted, metres)
    finally:
        fitted.set_params(capture_checks="drop")


def test_a_few_frames_are_not_checked(fitted, held_out):
    report = fitted.check_capture([f / 1000 for f in held_out[:3]])
    assert report.ok and report.spread is None and "too few frames" in str(report)
    _no_warning(fitted, [f / 1000 for f in held_out[:3]])


def test_capture_checks_is_validated(people):
    with pytest.raises(ValueError, match="capture_checks"):
        MarkerLabeler(capture_checks="loud").fit(people.frames[:5], people.labels[:5])

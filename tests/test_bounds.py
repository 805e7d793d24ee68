"""A bound on a frame's cost: ``MarkerLabeler(max_points=...)`` and the candidate pruning behind it."""

import copy
import pickle

import numpy as np
import pytest
from sklearn.utils._param_validation import InvalidParameterError

from sklearn_mocap import MarkerLabeler
from sklearn_mocap._bounds import body_radius, densest_centre, prune_frames, restore_labels
from sklearn_mocap.simulation import simulate_frames


@pytest.fixture(scope="module")
def people(synthetic_people):
    return synthetic_people


@pytest.fixture(scope="module")
def fitted(synthetic_labeler):
    """conftest's session labeler, fitted on all synthetic people but the last (test_sanity, test_hostile import it)."""
    return synthetic_labeler


@pytest.fixture(scope="module")
def held_out(people):
    test = np.flatnonzero(np.asarray(people.groups) == people.subjects[-1])[:20]
    return simulate_frames(people.marker_arrays[test], n_occlusions=1, random_state=4)


def _far_points(rng, centre, n):
    """``n`` points scattered in a 40 m box, none within 5 m of ``centre``."""
    out = np.empty((0, 3))
    while len(out) < n:
        draw = centre + rng.uniform(-20_000, 20_000, size=(2 * n, 3))
        out = np.vstack([out, draw[np.linalg.norm(draw - centre, axis=1) > 5_000]])
    return out[:n]


def _assert_each_point_once(labels, frame, n_markers):
    assert labels.shape == (len(frame),)
    assert labels.min() >= -1 and labels.max() < n_markers
    used = labels[labels >= 0]
    assert used.size == np.unique(used).size


def test_a_frame_of_twenty_thousand_points_is_labeled_without_error(fitted, held_out):
    """The search meets ``max_points`` points: no MemoryError from the kernels' pairwise tables."""
    frame = held_out[0][0]
    rng = np.random.default_rng(0)
    crowd = np.vstack([frame, frame.mean(axis=0) + rng.uniform(-1_000, 1_000, size=(20_000 - len(frame), 3))])
    crowd = crowd[rng.permutation(len(crowd))]
    labels = fitted.predict([crowd])[0]
    _assert_each_point_once(labels, crowd, fitted.model_.n_markers)
    confident, confidence, n_solvers = fitted.predict_confidence([crowd])
    assert confident[0].shape == confidence[0].shape == n_solvers[0].shape == (len(crowd),)
    assert fitted.transform([crowd]).shape == (1, 3 * fitted.model_.n_markers)


def test_points_not_searched_come_back_unlabeled(fitted, held_out):
    frame = held_out[0][0]
    rng = np.random.default_rng(1)
    crowd = np.vstack([frame, frame.mean(axis=0) + rng.uniform(-1_500, 1_500, size=(400, 3))])
    labeler = copy.copy(fitted).set_params(max_points=60)
    labels = labeler.predict([crowd])[0]
    _, kept = prune_frames([crowd], 60, fitted.body_radius_)
    dropped = np.setdiff1d(np.arange(len(crowd)), kept[0])
    assert dropped.size == len(crowd) - 60
    assert (labels[dropped] == -1).all()
    _assert_each_point_once(labels, crowd, fitted.model_.n_markers)


def test_far_away_points_do_not_change_a_frames_labels(fitted, held_out):
    """Points far from the body, more than ``max_points`` of them, are left out of the search and unlabeled."""
    frames, _ = held_out
    rng = np.random.default_rng(2)
    alone = fitted.predict(frames[:5])
    for frame, labels in zip(frames[:5], alone):
        crowd = np.vstack([frame, _far_points(rng, frame.mean(axis=0), 3 * fitted.max_points)])
        with_far = fitted.predict([crowd])[0]
        np.testing.assert_array_equal(with_far[: len(frame)], labels)
        assert (with_far[len(frame):] == -1).all()
    assert sum((lab >= 0).sum() for lab in alone) > 0  # the frames were labeled at all


def test_frames_within_the_bound_are_searched_whole(fitted, held_out):
    frames, _ = held_out
    unbounded = copy.copy(fitted).set_params(max_points=None)
    for a, b in zip(fitted.predict(frames), unbounded.predict(frames)):
        np.testing.assert_array_equal(a, b)
    searched, kept = prune_frames(frames, fitted.max_points, fitted.body_radius_)
    assert all(k is None for k in kept) and all(s is f for s, f in zip(searched, frames))


@pytest.mark.parametrize("value", [0, -3, 2.5, "many"])
def test_max_points_is_validated(value, people):
    labeler = MarkerLabeler(max_points=value)
    with pytest.raises(InvalidParameterError, match="max_points"):
        labeler.fit(people.frames[:10], people.labels[:10])


def test_a_model_saved_before_the_bound_loads_with_it(fitted, held_out):
    state = fitted.__getstate__()
    for name in ("max_points", "capture_checks", "body_radius_", "capture_profile_"):
        del state[name]
    old = MarkerLabeler.__new__(MarkerLabeler)
    old.__setstate__(pickle.loads(pickle.dumps(state)))
    assert old.max_points == MarkerLabeler().max_points and old.capture_checks == "off"
    frame = held_out[0][0]
    crowd = np.vstack([frame, _far_points(np.random.default_rng(5), frame.mean(axis=0), 300)])
    _assert_each_point_once(old.predict([crowd])[0], crowd, fitted.model_.n_markers)


def test_densest_centre_finds_the_body_among_scattered_points():
    rng = np.random.default_rng(6)
    body = np.array([3_000.0, -2_000.0, 500.0]) + rng.normal(0, 150, size=(40, 3))
    scattered = rng.uniform(-20_000, 20_000, size=(400, 3))
    centre = densest_centre(np.vstack([scattered, body]), radius=500.0)
    assert np.linalg.norm(centre - np.median(body, axis=0)) < 150
    # Without a radius (a model saved before it was learned): the median of all points.
    np.testing.assert_allclose(densest_centre(body, None), np.median(body, axis=0))


def test_pruning_keeps_the_nearest_points_in_order_and_restores_every_point():
    rng = np.random.default_rng(7)
    frames = [rng.normal(0, 100, size=(n, 3)) for n in (0, 5, 50)]
    searched, kept = prune_frames(frames, 10, 300.0)
    assert [len(s) for s in searched] == [0, 5, 10] and kept[:2] == [None, None]
    assert np.all(np.diff(kept[2]) > 0)
    centre = densest_centre(frames[2], 300.0)
    distance = np.linalg.norm(frames[2] - centre, axis=1)
    assert distance[kept[2]].max() <= np.delete(distance, kept[2]).min()
    values = [np.arange(len(s)) for s in searched]
    restored = restore_labels(values, kept, [len(f) for f in frames], -1)
    assert [len(r) for r in restored] == [0, 5, 50]
    np.testing.assert_array_equal(restored[2][kept[2]], np.arange(10))
    assert (np.delete(restored[2], kept[2]) == -1).all()


def test_body_radius_is_learned_from_the_markers(people):
    radius = body_radius(people.marker_arrays)
    assert 200 < radius < 1_500  # a body's half-size in millimetres
    assert body_radius(np.full((3, 15, 3), np.nan)) is None
    np.testing.assert_allclose(body_radius(2 * people.marker_arrays), 2 * radius)

"""The peer labelers of ``benchmarks/peers.py`` and the frozen test frames of ``benchmarks/frozen.py``.

Synthetic people only, small fits: the benchmark (``benchmarks/bench_peers.py``)
measures them on the real captures.
"""

import sys
from pathlib import Path

import numpy as np
import pytest
from sklearn.base import clone

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))

import frozen  # noqa: E402
import peers  # noqa: E402
from peers import DistanceRangeTemplate, PointClassifierHungarian, TemplateHungarian  # noqa: E402

from sklearn_mocap.datasets import make_synthetic_gait  # noqa: E402
from sklearn_mocap.markers import HELEN_HAYES  # noqa: E402
from sklearn_mocap.metrics import false_assignment_rate, present_recall  # noqa: E402
from sklearn_mocap.simulation import random_rigid_motion, simulate_frames  # noqa: E402

N_MARKERS = 15


@pytest.fixture(scope="module")
def people():
    return make_synthetic_gait(n_people=4, n_frames_per_person=160, noise=1.0, random_state=0)


@pytest.fixture(scope="module")
def split(people):
    """Three people to fit, the fourth to test."""
    test = people.groups == people.subjects[-1]
    return people.marker_arrays[~test], people.marker_arrays[test]


@pytest.fixture(scope="module")
def fitted(split):
    train, _ = split
    return {
        "template": TemplateHungarian(n_templates=6, random_state=0).fit(train),
        "classifier": PointClassifierHungarian(
            max_iter=25, max_train_frames=300, n_copies=1, random_state=0
        ).fit(train),
        "ranges": DistanceRangeTemplate(node_budget=50_000).fit(train),
    }


def _mirrored(frames):
    """Reflect every frame through a vertical plane (x -> -x): left becomes right."""
    return [f * np.array([-1.0, 1.0, 1.0]) for f in frames]


@pytest.mark.parametrize("name", ["template", "classifier", "ranges"])
def test_predict_returns_valid_labels(fitted, split, name):
    _, test = split
    frames, _ = simulate_frames(test[:20], n_occlusions=2, n_ghosts=2, ghost_mode="volume", random_state=1)
    frames.append(np.empty((0, 3)))
    labels = fitted[name].predict(frames)
    assert len(labels) == len(frames)
    for frame, lab in zip(frames, labels):
        assert lab.dtype == np.int64 and lab.shape == (len(frame),)
        assert lab.min(initial=-1) >= -1 and lab.max(initial=-1) < N_MARKERS
        marked = lab[lab >= 0]
        assert len(np.unique(marked)) == len(marked)  # a marker labels one point at most


@pytest.mark.parametrize("name", ["template", "classifier"])
def test_chirality_aware_peers_label_a_new_person(fitted, split, name):
    _, test = split
    frames, truth = simulate_frames(test[::4], n_ghosts=1, ghost_mode="volume", rigid_motion=True, random_state=2)
    predicted = fitted[name].predict(frames)
    assert present_recall(truth, predicted) > 0.9
    assert false_assignment_rate(truth, predicted) < 0.05
    # A mirrored body is labeled as its mirror image: left points get right names.
    mirror = HELEN_HAYES.mirror
    mirrored_truth = [np.where(t >= 0, mirror[np.maximum(t, 0)], -1) for t in truth]
    assert present_recall(mirrored_truth, fitted[name].predict(_mirrored(frames))) > 0.8


def test_point_classifier_ignores_the_heading(fitted, split):
    _, test = split
    frames, _ = simulate_frames(test[:30], n_occlusions=1, random_state=3)
    turned = random_rigid_motion(frames, random_state=4)
    before = np.concatenate(fitted["classifier"].predict(frames))
    after = np.concatenate(fitted["classifier"].predict(turned))
    assert np.mean(before == after) > 0.99  # equal up to rounding at tree thresholds


def test_distance_ranges_cannot_tell_left_from_right(people):
    # Ranges of three synthetic people do not hold a fourth one of another
    # size: fit on everyone, this is about the search, not about new people.
    model = DistanceRangeTemplate().fit(people.marker_arrays)
    frames, truth = simulate_frames(people.marker_arrays[::40], random_state=5)
    predicted = model.predict(frames)
    assert model.budget_exhausted_.mean() < 0.5
    assert false_assignment_rate(truth, predicted) == 0.0  # ambiguous markers stay unlabeled
    # Distances do not change under a reflection, so neither do the labels.
    for a, b in zip(predicted, model.predict(_mirrored(frames))):
        np.testing.assert_array_equal(a, b)
    committed = clone(model).set_params(ambiguity="best-fit").fit(people.marker_arrays)
    assert present_recall(truth, committed.predict(frames)) > present_recall(truth, predicted)


def _random_search_problem(rng, n_markers, n_points):
    """Pair ranges around a random layout, and a cloud of that layout with a few strays."""
    layout = rng.uniform(0, 400, (n_markers, 3))
    true_distance = np.linalg.norm(layout[:, None] - layout[None], axis=2)
    low, high = true_distance * 0.8, true_distance * 1.2
    np.fill_diagonal(low, 0.0)
    np.fill_diagonal(high, np.inf)
    present = rng.permutation(n_markers)[: max(min(n_points, n_markers) - 1, 0)]
    cloud = np.vstack([layout[present], rng.uniform(0, 400, (n_points - len(present), 3))])
    cloud = cloud[rng.permutation(len(cloud))]
    distance = np.linalg.norm(cloud[:, None] - cloud[None], axis=2)
    mean = true_distance
    inv_std = np.where(true_distance > 0, 1.0 / np.maximum(true_distance * 0.1, 1e-9), 0.0)
    return distance, low, high, mean, inv_std


@pytest.mark.parametrize("best_fit", [False, True])
@pytest.mark.parametrize("budget", [50, 100_000])
def test_compiled_search_matches_the_readable_one(best_fit, budget):
    rng = np.random.default_rng(0)
    for _ in range(12):
        n_markers, n_points = int(rng.integers(2, 7)), int(rng.integers(0, 8))
        distance, low, high, mean, inv_std = _random_search_problem(rng, n_markers, n_points)
        order = rng.permutation(n_markers).astype(np.int64)
        compiled = peers._range_search_numba(distance, low, high, order, budget, best_fit, mean, inv_std)
        plain = peers._range_search_plain(distance, low, high, order, budget, best_fit, mean, inv_std)
        np.testing.assert_array_equal(compiled[0], plain[0])
        assert compiled[1:] == plain[1:]


def test_yaw_similarity_recovers_a_known_motion():
    rng = np.random.default_rng(1)
    source = rng.normal(0, 300, (15, 3))
    scale, yaw, t = 1.3, 2.1, np.array([100.0, -50.0, 20.0])
    target = peers._apply_yaw_similarity(source, scale, yaw, *t)
    ok, s, y, tx, ty, tz = peers._fit_yaw_similarity(source, target, np.ones(15), 0.1, 10.0, False)
    assert ok
    np.testing.assert_allclose([s, np.cos(y), np.sin(y), tx, ty, tz], [scale, np.cos(yaw), np.sin(yaw), *t], atol=1e-9)
    # Keeping the floor: no vertical shift, heights scale about 0.
    on_floor = peers._apply_yaw_similarity(source, scale, yaw, t[0], t[1], 0.0)
    ok, s, y, tx, ty, tz = peers._fit_yaw_similarity(source, on_floor, np.ones(15), 0.1, 10.0, True)
    np.testing.assert_allclose([s, np.cos(y), tx, ty, tz], [scale, np.cos(yaw), t[0], t[1], 0.0], atol=1e-9)


def test_point_features_turn_with_the_body_but_not_with_its_mirror(people):
    frames = [f for f in people.frames[:10]]
    features = peers.point_features(frames)
    assert features.shape == (sum(len(f) for f in frames), len(peers.POINT_FEATURE_NAMES))
    turned = peers.point_features(random_rigid_motion(frames, random_state=0))
    np.testing.assert_allclose(features, turned, atol=1e-6)
    chirality = [i for i, n in enumerate(peers.POINT_FEATURE_NAMES) if n.startswith("chirality")]
    mirrored = peers.point_features(_mirrored(frames))
    np.testing.assert_allclose(mirrored[:, chirality], -features[:, chirality], atol=1e-9)
    others = [i for i in range(features.shape[1]) if i not in chirality]
    np.testing.assert_allclose(mirrored[:, others], features[:, others], atol=1e-6)


def test_vertical_axis_is_honoured(split):
    train, _ = split
    y_up = np.ascontiguousarray(train[..., [1, 2, 0]])  # cyclic: z becomes y, keeps handedness
    template = TemplateHungarian(vertical_axis="y", random_state=0).fit(y_up)
    np.testing.assert_allclose(template.templates_, TemplateHungarian(random_state=0).fit(train).templates_)


def test_frozen_folds_are_frozen(people, tmp_path):
    trials = people.trials.copy()
    bad = trials[0]
    kwargs = dict(
        trials=trials, raw_frames=people.frames, raw_labels=people.labels, seed=3, max_frames=15,
        occlusions=(0, 4), ghosts=(0, 3), exclude_from_training=(bad,), cache_dir=tmp_path,
    )
    folds = frozen.frozen_folds(people.marker_arrays, people.groups, **kwargs)
    assert len(folds) == 4 and list(tmp_path.glob("frozen-*.npz"))
    frozen._MEMORY_CACHE.clear()
    again = frozen.frozen_folds(people.marker_arrays, people.groups, **kwargs)  # from the .npz
    for a, b in zip(folds, again):
        assert a.held_out == b.held_out and set(a.conditions) == {"o0-g0", "o0-g3", "o4-g0", "o4-g3", "real", "real-markers"}
        assert not np.isin(a.train_index, np.flatnonzero(trials == bad)).any()
        assert not np.isin(people.groups[a.train_index], a.held_out).any()
        for name, c in a.conditions.items():
            d = b.conditions[name]
            for fa, fb, la, lb in zip(c.frames, d.frames, c.labels, d.labels):
                np.testing.assert_array_equal(fa, fb)
                np.testing.assert_array_equal(la, lb)
        o4 = a.conditions["o4-g3"]
        assert all((lab >= 0).sum() == N_MARKERS - 4 and (lab == -1).sum() == 3 for lab in o4.labels)
        np.testing.assert_array_equal(o4.source_index, a.conditions["o0-g0"].source_index)
    # Another seed, other frames.
    other = frozen.frozen_folds(people.marker_arrays, people.groups, **{**kwargs, "seed": 4})
    assert not np.array_equal(other[0].conditions["o0-g3"].frames[0], folds[0].conditions["o0-g3"].frames[0])

"""MarkerLabeler: the transformer users call, and how it composes with scikit-learn."""

import pickle

import joblib
import numpy as np
import pandas as pd
import pytest
import sklearn
from sklearn.base import clone
from sklearn.frozen import FrozenEstimator
from sklearn.impute import SimpleImputer
from sklearn.linear_model import LogisticRegression
from sklearn.model_selection import GridSearchCV, GroupKFold, cross_val_score, cross_validate
from sklearn.pipeline import make_pipeline

import sklearn_mocap.labeler as labeler_module
from sklearn_mocap import MarkerLabeler
from sklearn_mocap.datasets import make_synthetic_gait
from sklearn_mocap.ensemble import GreedyBottomUp
from sklearn_mocap.labeler import _complete
from sklearn_mocap.metrics import false_assignment_rate, get_scorer, present_recall
from sklearn_mocap.simulation import simulate_frames
from sklearn_mocap.solver import PartialSolver

from conftest import light_labeler


def _quick(**params):
    """A labeler with small search and mining budgets (seconds, not minutes); ``_light``'s larger."""
    larger = dict(
        strategy=GreedyBottomUp(max_candidates=12),
        max_solver_size=5,
        completion_solver=PartialSolver(max_occluded=15, n_occlusions=4, n_mining_frames=300, n_mining_rounds=2,
                                        n_climb_passes=0),
    )
    return light_labeler(**{**larger, **params})


def _light(**params):
    """Smaller still, for tests of composition that fit many times (the completion pass does the labeling).

    conftest's ``light_labeler``: the budgets of the session's ``synthetic_labeler``.
    """
    return light_labeler(**params)


@pytest.fixture(scope="module")
def people():
    return make_synthetic_gait(n_people=6, n_frames_per_person=200, random_state=1)


@pytest.fixture(scope="module")
def split(people):
    groups = np.asarray(people.groups)
    test = np.isin(groups, people.subjects[-2:])
    train = np.flatnonzero(~test)
    return train, np.flatnonzero(test), groups


@pytest.fixture(scope="module")
def fitted(people, split):
    train, _, groups = split
    return _quick().fit([people.frames[i] for i in train], [people.labels[i] for i in train], groups=groups[train])


@pytest.fixture(scope="module")
def held_out(people, split):
    _, test, _ = split
    return simulate_frames(people.marker_arrays[test], n_occlusions=3, n_ghosts=1, ghost_mode="volume", random_state=2)


@pytest.fixture(scope="module")
def predicted(fitted, held_out):
    """``fitted.predict`` of the held-out frames, labeled once for the tests that compare with it."""
    return fitted.predict(held_out[0])


def test_every_point_comes_back_once_and_transform_names_the_columns(fitted, held_out, predicted):
    frames, _ = held_out
    labels = predicted
    assert [len(lab) for lab in labels] == [len(f) for f in frames]
    for lab in labels:
        used = lab[lab >= 0]
        assert used.size == np.unique(used).size  # one point per marker at most
    table = fitted.transform(frames)
    names = fitted.get_feature_names_out()
    assert table.shape == (len(frames), 45) and names.shape == (45,)
    assert names[:3].tolist() == ["LASI_x", "LASI_y", "LASI_z"] and names[-1] == "RTOE_z"
    # A labeled marker's columns hold its point; an occluded one is NaN.
    i = next(i for i, lab in enumerate(labels) if (lab >= 0).any())
    point = np.flatnonzero(labels[i] >= 0)[0]
    marker = labels[i][point]
    np.testing.assert_array_equal(table[i, 3 * marker : 3 * marker + 3], frames[i][point])
    missing = np.setdiff1d(np.arange(15), labels[i])
    assert np.isnan(table[i].reshape(15, 3)[missing]).all()


def test_pandas_output(fitted, held_out):
    frames, _ = held_out
    table = fitted.set_output(transform="pandas").transform(frames[:5])
    fitted.set_output(transform="default")
    assert isinstance(table, pd.DataFrame)
    assert list(table.columns[:3]) == ["LASI_x", "LASI_y", "LASI_z"] and table.shape == (5, 45)


def test_empty_and_tiny_frames_are_labeled_not_errors(fitted):
    frames = [np.empty((0, 3)), np.array([[0.0, 0.0, 1000.0]]), np.zeros((2, 3)) + [[0, 0, 900], [0, 100, 900]]]
    labels = fitted.predict(frames)
    assert [lab.tolist() for lab in labels] == [[], [-1], [-1, -1]]
    assert np.isnan(fitted.transform(frames)).all()
    assert fitted.predict([]) == []


def test_completion_labels_more_without_more_false_assignments(fitted, held_out, predicted):
    frames, truth = held_out
    with_completion = predicted
    # complete=False on the fitted labeler: the ensemble alone, the paper's method.
    ensemble_only = pickle.loads(pickle.dumps(fitted)).set_params(complete=False).predict(frames)
    assert present_recall(truth, with_completion) > present_recall(truth, ensemble_only) + 0.1
    # Four synthetic people of very different proportions, one of them held out to
    # measure hit rates: wrong labels stay rare.
    # Its false assignments on real people: test_completion_on_real_people_not_trained_on.
    assert false_assignment_rate(truth, with_completion) < 0.1


def test_a_wrong_ensemble_label_does_not_spread(fitted, people, split):
    """The completion pass merges with the ensemble: a label it contradicts is dropped, not built on."""
    _, test, _ = split
    arrays = people.marker_arrays[test][:40]
    frames, truth = simulate_frames(arrays, random_state=3)
    names = list(fitted.model_.names)
    heel, toe = names.index("LHEE"), names.index("LTOE")
    nothing = [np.full(len(f), -1) for f in frames]
    alone = _complete(fitted.completion_, frames, nothing, "merge")
    right = [i for i, (a, t) in enumerate(zip(alone, truth)) if np.array_equal(a, t)]
    assert len(right) >= 10  # complete frames of new people: the pass alone labels them all
    for i in right:
        # An ensemble that took the toe for the heel.
        given = np.full(len(frames[i]), -1)
        given[truth[i] == toe] = heel
        merged = _complete(fitted.completion_, [frames[i]], [given], "merge")[0]
        want = truth[i].copy()
        want[np.isin(want, [heel, toe])] = -1  # the matrix's rules: both left unlabeled
        np.testing.assert_array_equal(merged, want)
        # completion_mode="fixed" keeps the ensemble's label and labels around it.
        kept = _complete(fitted.completion_, [frames[i]], [given], "fixed")[0]
        assert kept[truth[i] == toe].tolist() == [heel]
        # completion_mode="alone" answers with the pass's own labels: the ensemble's mistake is not read.
        np.testing.assert_array_equal(_complete(fitted.completion_, [frames[i]], [given], "alone")[0], truth[i])
    # A labeler with completion_mode="alone" gives exactly the pass's labels, whatever its ensemble says.
    # predict does not run the ensemble then; predict_confidence, which reads its evidence, answers the same.
    own = pickle.loads(pickle.dumps(fitted)).set_params(completion_mode="alone")
    for got, with_evidence, want in zip(own.predict(frames), own.predict_confidence(frames)[0], alone):
        np.testing.assert_array_equal(got, want)
        np.testing.assert_array_equal(with_evidence, want)


def test_a_labeler_saved_before_completion_mode_loads_with_the_fixed_labels(fitted, held_out):
    frames, _ = held_out
    state = fitted.__getstate__()
    del state["completion_mode"]
    old = MarkerLabeler.__new__(MarkerLabeler)
    old.__setstate__(state)
    assert old.get_params()["completion_mode"] == "fixed"
    clone(old)
    fixed = pickle.loads(pickle.dumps(fitted)).set_params(completion_mode="fixed")
    frames = frames[::4]
    for got, want in zip(old.predict(frames), fixed.predict(frames), strict=True):
        np.testing.assert_array_equal(got, want)


def test_confidence_comes_from_the_evidence(fitted, held_out, predicted):
    frames, _ = held_out
    labels, confidence, n_solvers = fitted.predict_confidence(frames)
    flat_lab, flat_conf, flat_n = (np.concatenate(a) for a in (labels, confidence, n_solvers))
    np.testing.assert_array_equal(flat_lab, np.concatenate(predicted))
    assert np.isnan(flat_conf[flat_lab < 0]).all()
    labeled = flat_lab >= 0
    assert ((flat_conf[labeled] >= 0) & (flat_conf[labeled] <= 1)).all()
    # Ensemble labels carry their solvers' count, completed ones none.
    assert (flat_n[~labeled] == 0).all()


def test_bad_input_is_named(fitted, people):
    with pytest.raises(ValueError, match="3"):
        fitted.predict([np.zeros((4, 2))])
    with pytest.raises(ValueError, match="NaN"):
        fitted.predict([np.array([[np.nan, 0.0, 0.0]])])
    with pytest.raises(ValueError, match="NOPE"):
        _quick().fit(people.frames[:3], [np.array(["NOPE"] * len(f)) for f in people.frames[:3]])


def test_clone_pickle_and_joblib_give_identical_predictions(fitted, held_out, predicted, tmp_path):
    frames, _ = held_out
    want = predicted
    params = fitted.get_params()
    assert clone(fitted).get_params()["target_hit_rate"] == params["target_hit_rate"]
    assert clone(fitted).set_params(target_hit_rate=0.5).target_hit_rate == 0.5
    again = pickle.loads(pickle.dumps(fitted))
    joblib.dump(fitted, tmp_path / "labeler.joblib")
    loaded = joblib.load(tmp_path / "labeler.joblib")
    for other in (again, loaded):
        for a, b in zip(want, other.predict(frames)):
            np.testing.assert_array_equal(a, b)


@pytest.fixture(scope="module")
def light_third(people, split):
    """Every third training frame and a ``_light`` labeler fitted on them (one job): ``(frames, labels, groups, fitted)``."""
    train, _, groups = split
    frames = [people.frames[i] for i in train[::3]]
    labels = [people.labels[i] for i in train[::3]]
    return frames, labels, groups[train[::3]], _light(n_jobs=1).fit(frames, labels, groups=groups[train[::3]])


@pytest.mark.xdist_group("labeler-light-third")
def test_n_jobs_does_not_change_the_result(light_third, held_out, monkeypatch):
    frames, _ = held_out
    fit_frames, fit_labels, fit_groups, one = light_third
    two = _light(n_jobs=2).fit(fit_frames, fit_labels, groups=fit_groups)
    monkeypatch.setattr(labeler_module, "_CHUNK_FRAMES", 128)  # several chunks, so predict goes through Parallel
    frames = frames[:300]
    assert len(frames) > 2 * labeler_module._CHUNK_FRAMES
    for a, b in zip(one.predict(frames), two.predict(frames), strict=True):
        np.testing.assert_array_equal(a, b)
    # With two workers the completion solver and its twin fit side by side, one thread each;
    # the confidence measured on the twin is the same, and labeling uses the labeler's n_jobs.
    np.testing.assert_array_equal(one.completion_hit_rates_, two.completion_hit_rates_)
    assert two.completion_.n_jobs == 2 and one.completion_.n_jobs == 1


@pytest.mark.xdist_group("labeler-cross-validation")
def test_cross_validation_and_grid_search_by_person(people):
    # Every sixth frame and small searches: composition is the point here.
    frames, labels, groups = people.frames[::6], people.labels[::6], np.asarray(people.groups)[::6]
    scoring = {"labeling_score": get_scorer("labeling_score"), "fa": get_scorer("false_assignment_rate")}
    scores = cross_validate(_light(), frames, labels, groups=groups, cv=GroupKFold(n_splits=2), scoring=scoring)
    f_score, fa = scores["test_labeling_score"], scores["test_fa"]
    assert f_score.shape == (2,) and ((f_score > 0.3) & (f_score <= 1)).all()
    assert (fa <= 0).all() and (fa > -0.2).all()  # a negated loss, as sklearn's scorers want
    assert cross_val_score(_light(complete=False), frames, labels, groups=groups, cv=GroupKFold(n_splits=2)).shape == (2,)
    # With metadata routing the persons reach every fit, not only the splitter (docs/user_guide/cross_validation.rst).
    with sklearn.config_context(enable_metadata_routing=True):
        labeler = _light(complete=False).set_fit_request(groups=True)
        search = GridSearchCV(labeler, {"target_hit_rate": [0.9, 0.99]}, cv=GroupKFold(n_splits=2))
        search.fit(frames, labels, groups=groups)
    assert search.best_params_["target_hit_rate"] in (0.9, 0.99)
    best = search.best_estimator_
    assert len(best.predict(frames[:2])) == 2
    # Its hit rates were measured on people its verifiers never saw: the fit had the groups.
    assert not set(groups[best.ensemble_.fit_index_]) & set(groups[best.ensemble_.validation_index_])


def test_pipelines_from_clouds(fitted, people, split):
    train, _, groups = split
    frames = [people.frames[i] for i in train]
    # The labeler fitted in the pipeline on per-point labels, then an imputer on its table.
    pipe = make_pipeline(_light(complete=False), SimpleImputer(keep_empty_features=True))
    pipe.fit(frames[::3], [people.labels[i] for i in train[::3]], markerlabeler__groups=groups[train[::3]])
    table = pipe.transform(frames[:4])
    assert table.shape == (4, 45) and not np.isnan(table).any()  # the imputer filled the occluded markers
    # A fitted labeler frozen in front of a classifier of the frames (here: which person),
    # on the same third of the training frames.
    person = groups[train[::3]]
    clf = make_pipeline(FrozenEstimator(fitted), SimpleImputer(), LogisticRegression(max_iter=2000))
    clf.fit(frames[::3], person)
    assert clf.score(frames[::3], person) > 0.5


def test_labeling_spreads_over_a_dask_cluster(fitted, held_out, predicted, monkeypatch):
    distributed = pytest.importorskip("distributed", reason="dask.distributed is not installed")
    frames = held_out[0][:300]
    monkeypatch.setattr(labeler_module, "_CHUNK_FRAMES", 128)  # several chunks of frames, one task each
    assert len(frames) > 2 * labeler_module._CHUNK_FRAMES
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False, dashboard_address=None) as cluster:
        with distributed.Client(cluster):
            with joblib.parallel_backend("dask"):
                labels = pickle.loads(pickle.dumps(fitted)).set_params(n_jobs=2).predict(frames)
    for a, b in zip(predicted[:300], labels, strict=True):  # the same as one chunk, labeled here
        np.testing.assert_array_equal(a, b)


@pytest.mark.xdist_group("labeler-light-third")
def test_clutter_negatives_use_the_training_frames_other_points(people, split, light_third):
    """Points labeled -1 in the training frames teach the completion solver, unless switched off."""
    train, test, groups = split
    rng = np.random.RandomState(0)
    arrays = people.marker_arrays[train][::3]
    frames, labels, g, clean = light_third  # fitted without the other points
    # Another marker set: a point 30 mm from each foot's toe marker in every frame.
    toes = [people.marker_names.index(n) for n in ("LTOE", "RTOE")]
    cluttered = [np.r_[f, a[toes] + rng.normal(scale=30, size=(2, 3))] for f, a in zip(frames, arrays)]
    cluttered_labels = [np.r_[lab, [-1, -1]] for lab in labels]
    off = _light(clutter_negatives=False).fit(cluttered, cluttered_labels, groups=g)
    on = _light().fit(cluttered, cluttered_labels, groups=g)
    test_frames = [people.frames[i] for i in test[::10]]
    # Off: the other points are ignored, as if they were not there.
    assert all(np.array_equal(a, b) for a, b in zip(clean.predict(test_frames), off.predict(test_frames)))
    # On: the completion solver's mining met them, its verifier differs; the ensemble does not.
    assert [s.subset_.tolist() for s in on.ensemble_.solvers_] == [s.subset_.tolist() for s in off.ensemble_.solvers_]
    assert not np.array_equal(on.completion_.verifier_.selected_features_, off.completion_.verifier_.selected_features_)


def test_completion_solver_accepts_every_training_person(fitted, people, split):
    """The completion solver learns from all training people, the validation people included."""
    train, _, groups = split
    arrays = people.marker_arrays[train]
    complete = ~np.isnan(arrays[:, :, 0]).any(axis=1)
    validation_people = set(groups[train][fitted.ensemble_.validation_index_])
    assert validation_people  # the ensemble held some people out to measure hit rates
    accepted = fitted.completion_.verifier_.predict(arrays[complete].reshape(int(complete.sum()), -1))
    assert accepted.all()
    # Its confidence comes from a twin that did not see them: a share of right labels, in [0, 1].
    rates = fitted.completion_hit_rates_
    assert rates.shape == (15,) and np.all((rates[np.isfinite(rates)] >= 0) & (rates[np.isfinite(rates)] <= 1))


@pytest.mark.xdist_group("labeler-real-people")
@pytest.mark.real_data
def test_completion_on_real_people_not_trained_on(gait_mcgill, fitted_labeler_small):
    """Raw clouds and 4-occlusion frames of two real people the fit never saw.

    The session's real-data labeler (conftest's ``real_labeler_file``: five
    people's straight walks, a tiny ensemble search, so the completion pass
    labels), on every third frame of two other people's straight walks with
    their other recorded points.
    """
    from sklearn_mocap.datasets import load_gait

    data = load_gait(gait_mcgill, trial_types=("Straight",), subjects=["HC044A", "HC050A"])
    test = np.arange(len(data.frames))[::3]
    # At the default target: the tie breaks' own margins (the fixture's 0.99, chosen for its ensemble, halves them).
    labeler = fitted_labeler_small.set_params(target_hit_rate=0.9999)
    raw, raw_truth = [data.frames[i] for i in test], [data.labels[i] for i in test]
    arrays = data.marker_arrays[test]
    complete = ~np.isnan(arrays[:, :, 0]).any(axis=1)
    occluded, occluded_truth = simulate_frames(arrays[complete], n_occlusions=4, random_state=0)
    given = {}
    for name, frames, truth, least_recall in (("raw", raw, raw_truth, 0.1), ("occluded", occluded, occluded_truth, 0.5)):
        given[name] = labels = labeler.predict(frames)
        # Every input point comes back once; few wrong labels among many right ones.
        assert [len(lab) for lab in labels] == [len(f) for f in frames]
        assert false_assignment_rate(truth, labels) < 0.02
        assert present_recall(truth, labels) > least_recall
    # The tie break between labelings of different markers that place every point: more of the occluded
    # frames' markers, the added labels nearly all right; the raw clouds always leave points over.
    solver = labeler.completion_
    assert solver.occlusion_tie_break_margin is not None
    solver.set_params(occlusion_tie_break_margin=None)
    for name, frames, truth, gain in (("occluded", occluded, occluded_truth, 0.005), ("raw", raw, raw_truth, None)):
        decided = given[name]  # with the tie break, as labeled above
        agreed = labeler.predict(frames)
        if gain is None:
            for got, want in zip(decided, agreed):
                np.testing.assert_array_equal(got, want)
            continue
        added = sum(int(((d >= 0) & (a < 0)).sum()) for d, a in zip(decided, agreed))
        added_right = sum(int(((d >= 0) & (a < 0) & (d == t)).sum()) for d, a, t in zip(decided, agreed, truth))
        assert present_recall(truth, decided) > present_recall(truth, agreed) + gain
        assert added_right >= 0.95 * added

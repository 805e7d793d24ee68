"""Tests of the labeling metrics, the report and the scorers."""

import numpy as np
import pandas as pd
import pytest
from hypothesis import given
from hypothesis import strategies as st
from sklearn.base import BaseEstimator
from sklearn.model_selection import GroupKFold, cross_val_score, cross_validate

from sklearn_mocap.metrics import (
    SCORERS,
    fa_scorer,
    false_assignment_rate,
    false_occlusion_rate,
    fo_scorer,
    get_scorer,
    ghost_rejection_rate,
    labeling_report,
    labeling_score,
    labeling_scorer,
    present_recall,
    recall_scorer,
)

COLUMNS = [
    "FA #", "FA %", "FO #", "FO %", "assigned", "occlusion declarations", "present", "recall %",
]


def naive_counts(y_true, y_pred, n_markers):
    """Plain-Python twin of the metric definitions, marker by marker, frame by frame."""
    keys = ("present", "assigned", "wrong", "declared", "false_occ", "correct")
    c = {k: np.zeros(n_markers, int) for k in keys}
    ghosts = kept = 0
    for t, p in zip(y_true, y_pred):
        t, p = list(t), list(p)
        for j in range(n_markers):
            present = j in t
            c["present"][j] += present
            if j in p:
                c["assigned"][j] += 1
                if t[p.index(j)] == j:
                    c["correct"][j] += 1
                else:
                    c["wrong"][j] += 1
            else:
                c["declared"][j] += 1
                c["false_occ"][j] += present
        ghosts += sum(v == -1 for v in t)
        kept += sum(a == -1 and b == -1 for a, b in zip(t, p))
    return c, ghosts, kept


def _labelings(seed, n_frames, n_markers, n_ghosts):
    """A random truth and a random, sometimes right, prediction over the same points."""
    rng = np.random.RandomState(seed)
    y_true, y_pred = [], []
    for _ in range(n_frames):
        present = rng.permutation(n_markers)[: rng.randint(0, n_markers + 1)]
        t = np.concatenate([present, -np.ones(rng.randint(0, n_ghosts + 1), int)])
        rng.shuffle(t)
        p = t.copy()
        # Corrupt: drop some labels, relabel some points with unused markers, swap two.
        p[rng.random_sample(p.size) < 0.2] = -1
        unused = np.setdiff1d(np.arange(n_markers), p)
        free = np.flatnonzero(p == -1)
        take = min(len(unused), len(free), rng.randint(0, 3))
        p[free[:take]] = rng.permutation(unused)[:take]
        if p.size >= 2 and rng.random_sample() < 0.3:
            i, k = rng.choice(p.size, 2, replace=False)
            p[i], p[k] = p[k], p[i]
        y_true.append(t)
        y_pred.append(p)
    return y_true, y_pred


@given(
    seed=st.integers(0, 2**32 - 1),
    n_frames=st.integers(1, 8),
    n_markers=st.integers(1, 8),
    n_ghosts=st.integers(0, 3),
)
def test_metrics_agree_with_the_naive_definitions(seed, n_frames, n_markers, n_ghosts):
    y_true, y_pred = _labelings(seed, n_frames, n_markers, n_ghosts)
    c, ghosts, kept = naive_counts(y_true, y_pred, n_markers)

    def rate(num, den, zero):
        return num / den if den else zero

    assert false_assignment_rate(y_true, y_pred) == pytest.approx(
        rate(c["wrong"].sum(), c["assigned"].sum(), 0.0)
    )
    assert false_occlusion_rate(y_true, y_pred, n_markers) == pytest.approx(
        rate(c["false_occ"].sum(), c["declared"].sum(), 0.0)
    )
    assert present_recall(y_true, y_pred) == pytest.approx(
        rate(c["correct"].sum(), c["present"].sum(), 1.0)
    )
    assert ghost_rejection_rate(y_true, y_pred) == pytest.approx(rate(kept, ghosts, 1.0))
    f1 = rate(2 * c["correct"].sum(), c["present"].sum() + c["assigned"].sum(), 1.0)
    assert labeling_score(y_true, y_pred) == pytest.approx(f1)
    report = labeling_report(y_true, y_pred, [f"m{j}" for j in range(n_markers)])
    np.testing.assert_array_equal(report["FA #"].iloc[:n_markers], c["wrong"])
    np.testing.assert_array_equal(report["FO #"].iloc[:n_markers], c["false_occ"])
    np.testing.assert_array_equal(report["present"].iloc[:n_markers], c["present"])
    per_marker = report.iloc[:n_markers]
    np.testing.assert_array_equal(per_marker["assigned"] + per_marker["occlusion declarations"], n_frames)


def test_hand_computed_case():
    # Model of 4 markers. Frame 0: markers 0, 1, 2 and a ghost; marker 3 absent.
    # The labeler gets 0 right, swaps 1 and 2, calls the ghost 3.
    # Frame 1: markers 0 and 3 present; the labeler finds 0 and declares 3 occluded.
    y_true = [[0, 1, 2, -1], [3, 0]]
    y_pred = [[0, 2, 1, 3], [-1, 0]]
    # Assignments: 4 in frame 0 (3 wrong) + 1 in frame 1 (right) -> FA 3/5.
    assert false_assignment_rate(y_true, y_pred) == pytest.approx(3 / 5)
    # Declarations: none in frame 0; in frame 1 markers 1, 2, 3, of which 3 is present -> FO 1/3.
    assert false_occlusion_rate(y_true, y_pred, n_markers=4) == pytest.approx(1 / 3)
    # Present: 3 + 2 = 5, correct: 0 in frame 0 and 0 in frame 1 -> 2/5.
    assert present_recall(y_true, y_pred) == pytest.approx(2 / 5)
    assert ghost_rejection_rate(y_true, y_pred) == 0.0
    # F1 = 2 * 2 / (5 present + 5 assigned).
    assert labeling_score(y_true, y_pred) == pytest.approx(0.4)
    # beta = 0.5: 1.25 * 2 / (0.25 * 5 + 5).
    assert labeling_score(y_true, y_pred, beta=0.5) == pytest.approx(2.5 / 6.25)


def test_n_markers_changes_false_occlusions():
    y_true, y_pred = [[0, 1]], [[0, -1]]
    # Inferred: 2 markers, 1 declaration (marker 1), false.
    assert false_occlusion_rate(y_true, y_pred) == 1.0
    # With 4 markers, markers 2 and 3 are correctly declared occluded too.
    assert false_occlusion_rate(y_true, y_pred, n_markers=4) == pytest.approx(1 / 3)


def test_all_correct():
    y_true = [[0, 1, 2, -1], [2, 0]]
    assert false_assignment_rate(y_true, y_true) == 0.0
    assert false_occlusion_rate(y_true, y_true, n_markers=3) == 0.0  # marker 1 truly absent in frame 1
    assert present_recall(y_true, y_true) == 1.0
    assert ghost_rejection_rate(y_true, y_true) == 1.0
    assert labeling_score(y_true, y_true) == 1.0


def test_labeling_nothing():
    y_true = [[0, 1, 2], [1, -1]]
    nothing = [[-1, -1, -1], [-1, -1]]
    assert false_assignment_rate(y_true, nothing) == 0.0  # zero_division: no assignment
    assert false_assignment_rate(y_true, nothing, zero_division=0.5) == 0.5
    assert np.isnan(false_assignment_rate(y_true, nothing, zero_division=np.nan))
    assert present_recall(y_true, nothing) == 0.0
    assert false_occlusion_rate(y_true, nothing, n_markers=3) == pytest.approx(4 / 6)
    assert labeling_score(y_true, nothing) == 0.0
    assert ghost_rejection_rate(y_true, nothing) == 1.0


def test_labeling_everything_wrong():
    y_true = [[0, 1, 2, -1]]
    wrong = [[1, 2, 3, 0]]
    assert false_assignment_rate(y_true, wrong) == 1.0
    assert present_recall(y_true, wrong) == 0.0
    assert labeling_score(y_true, wrong) == 0.0
    assert ghost_rejection_rate(y_true, wrong) == 0.0
    # Every marker assigned: no occlusion declared at all.
    assert false_occlusion_rate(y_true, wrong, n_markers=4) == 0.0
    assert np.isnan(false_occlusion_rate(y_true, wrong, n_markers=4, zero_division=np.nan))


def test_empty_denominators():
    no_markers = [[-1, -1], []]
    assert present_recall(no_markers, no_markers) == 1.0
    assert present_recall(no_markers, no_markers, zero_division=0.0) == 0.0
    assert labeling_score(no_markers, no_markers) == 1.0
    assert ghost_rejection_rate([[0]], [[0]]) == 1.0
    assert np.isnan(ghost_rejection_rate([[0]], [[0]], zero_division=np.nan))
    assert false_assignment_rate([], []) == 0.0
    with pytest.raises(ValueError, match="zero_division"):
        false_assignment_rate([[0]], [[0]], zero_division="warn")


def test_two_d_arrays_and_lists_agree():
    y_true = np.array([[0, 1, -1], [2, -1, -1]])
    y_pred = np.array([[0, -1, -1], [1, -1, -1]])
    as_lists = (list(y_true), list(y_pred))
    for metric in (false_assignment_rate, present_recall, labeling_score):
        assert metric(y_true, y_pred) == metric(*as_lists)
    assert false_occlusion_rate(y_true, y_pred, 3) == false_occlusion_rate(*as_lists, 3)


@pytest.mark.parametrize(
    "y_true, y_pred, match",
    [
        ([[0, 1], [0]], [[0, 1]], "y_true has 2 frames but y_pred has 1"),
        ([[0, 1], [0, 1, 2]], [[0, 1], [0, 1]], "Frame 1 has 3 labels in y_true but 2 in y_pred"),
        ([[0, 0]], [[0, 1]], "more than one point in frame 0 of y_true"),
        ([[0, 1]], [[1, 1]], "more than one point in frame 0 of y_pred"),
        ([[0, -2]], [[0, 1]], "Label -2 in frame 0 of y_true"),
        ([[0.5, 1]], [[0, 1]], "whole numbers"),
        ([["LASI"]], [[0]], "no marker model"),
        (np.array([0, 1]), np.array([0, 1]), "2-D"),
        (None, [[0]], "y_true"),
    ],
)
def test_validation_errors(y_true, y_pred, match):
    with pytest.raises(ValueError, match=match):
        false_assignment_rate(y_true, y_pred)


def test_out_of_range_with_n_markers():
    with pytest.raises(ValueError, match="Label 5 in frame 0 of y_pred.*0..3"):
        false_occlusion_rate([[0, 1]], [[0, 5]], n_markers=4)


def test_report_columns_average_and_overall():
    names = ["LASI", "RASI", "SACR", "LTOE"]
    y_true = [[0, 1, 2, -1], [3, 0]]
    y_pred = [[0, 2, 1, 3], [-1, 0]]
    report = labeling_report(y_true, y_pred, names)
    assert isinstance(report, pd.DataFrame)
    assert list(report.columns) == COLUMNS
    assert list(report.index) == names + ["Average", "Overall"]
    markers = report.loc[names]
    # Per marker: LASI right twice; RASI and SACR swapped once; LTOE put on the ghost once
    # and declared occluded once while present.
    assert markers["FA #"].tolist() == [0, 1, 1, 1]
    assert markers["assigned"].tolist() == [2, 1, 1, 1]
    assert markers["FA %"].tolist() == [0.0, 100.0, 100.0, 100.0]
    assert markers["FO #"].tolist() == [0, 0, 0, 1]
    assert markers["occlusion declarations"].tolist() == [0, 1, 1, 1]
    assert markers["FO %"].tolist() == [0.0, 0.0, 0.0, 100.0]
    assert markers["present"].tolist() == [2, 1, 1, 1]
    assert markers["recall %"].tolist() == [100.0, 0.0, 0.0, 0.0]
    # Average: the mean over markers of every column, as in the paper.
    pd.testing.assert_series_equal(report.loc["Average"], markers.mean(axis=0), check_names=False)
    overall = report.loc["Overall"]
    assert overall["FA #"] == 3 and overall["assigned"] == 5
    assert overall["FA %"] == pytest.approx(100 * false_assignment_rate(y_true, y_pred))
    assert overall["FO %"] == pytest.approx(100 * false_occlusion_rate(y_true, y_pred, 4))
    assert overall["recall %"] == pytest.approx(100 * present_recall(y_true, y_pred))
    assert report.attrs["ghost_rejection_rate"] == 0.0
    # Marker names work as labels, and zero_division applies to empty rows.
    named = labeling_report([["LASI", "RASI", -1]], [["LASI", -1, -1]], names, zero_division=np.nan)
    assert named.loc["RASI", "FO #"] == 1 and np.isnan(named.loc["SACR", "recall %"])
    assert np.isnan(named.loc["RASI", "FA %"])
    default = labeling_report([["LASI", "RASI", -1]], [["LASI", -1, -1]], names)
    assert default.loc["SACR", "recall %"] == 100.0 and default.loc["RASI", "FA %"] == 0.0
    with pytest.raises(ValueError, match="Unknown marker name 'C7'"):
        labeling_report([["C7"]], [[-1]], names)
    with pytest.raises(ValueError, match="out of range"):
        labeling_report([[4]], [[-1]], names)


class FixedLabeler(BaseEstimator):
    """Predicts the true labels, except that it declares `forget` occluded everywhere."""

    def __init__(self, truth=None, forget=None):
        self.truth = truth
        self.forget = forget

    def fit(self, X, y):
        self.n_fitted_ = len(X)
        return self

    def predict(self, X):
        # Look up each frame's truth by identity of its points (frames are distinct).
        out = []
        for frame in X:
            labels = next(t for f, t in self.truth if f is frame or np.array_equal(f, frame)).copy()
            if self.forget is not None:
                labels[labels == self.forget] = -1
            out.append(labels)
        return out


@pytest.fixture(scope="module")
def ragged_data():
    rng = np.random.RandomState(0)
    frames, labels, groups = [], [], []
    for i in range(24):
        n = rng.randint(2, 6)
        lab = rng.permutation(5)[:n]
        if i % 3 == 0:
            lab = np.append(lab, -1)
        frames.append(rng.normal(size=(len(lab), 3)) + i)
        labels.append(lab)
        groups.append(f"person-{i % 4}")
    return frames, labels, np.array(groups)


def test_scorers_in_grouped_cross_validation(ragged_data):
    X, y, groups = ragged_data
    truth = list(zip(X, y))
    perfect = FixedLabeler(truth)
    cv = GroupKFold(n_splits=4)
    fa = cross_val_score(perfect, X, y, groups=groups, cv=cv, scoring=fa_scorer)
    np.testing.assert_array_equal(fa, 0.0)
    score = cross_val_score(perfect, X, y, groups=groups, cv=cv, scoring=labeling_scorer)
    assert score.tolist() == [1.0] * 4
    forgetful = FixedLabeler(truth, forget=0)
    recall = cross_val_score(forgetful, X, y, groups=groups, cv=cv, scoring=recall_scorer)
    assert np.all(recall < 1.0) and np.all(recall > 0.0)
    fo = cross_val_score(forgetful, X, y, groups=groups, cv=cv, scoring=fo_scorer)
    assert np.all(fo < 0.0), "losses come negated: greater is better"
    results = cross_validate(forgetful, X, y, groups=groups, cv=cv, scoring=SCORERS)
    for name in SCORERS:
        assert results[f"test_{name}"].shape == (4,)
    # Scores match the metric on each held-out group.
    for k, (_, test) in enumerate(cv.split(X, y, groups)):
        y_test = [y[i] for i in test]
        y_hat = forgetful.predict([X[i] for i in test])
        assert results["test_recall"][k] == pytest.approx(present_recall(y_test, y_hat))
        fo_k = false_occlusion_rate(y_test, y_hat)
        assert results["test_false_occlusion_rate"][k] == pytest.approx(-fo_k)


def test_get_scorer():
    assert set(SCORERS) >= {"false_assignment_rate", "false_occlusion_rate", "recall", "labeling_score"}
    scorer = get_scorer("labeling_score")
    assert scorer is not SCORERS["labeling_score"]
    assert repr(scorer) == repr(labeling_scorer)
    assert repr(get_scorer("recall")) == repr(recall_scorer)
    assert "accuracy_score" in repr(get_scorer("accuracy"))
    assert get_scorer(None) is None
    with pytest.raises(ValueError, match="not a valid scoring value"):
        get_scorer("no_such_score")

"""PartialSolverEnsembleSearch: labeling-matrix rules, determinism, sklearn contract."""

import pickle

import numpy as np
import pytest
from sklearn.base import clone

from sklearn_mocap.datasets import make_synthetic_gait
from sklearn_mocap.ensemble import (
    BaseSearchStrategy,
    PartialSolverEnsembleSearch,
    resolve_labeling_matrix,
    resolve_proposals,
)
from sklearn_mocap.markers import HELEN_HAYES
from sklearn_mocap.simulation import simulate_frames

# --- the labeling matrix (paper Sec. 4.3) on hand-made proposals -------------


def test_single_consistent_proposal_labels_the_point():
    labels, n_agree, best = resolve_labeling_matrix(3, 2, points=[2, 2, 0], markers=[1, 1, 0], solver_hit_rates=[0.9, 0.99, 0.5])
    assert labels.tolist() == [0, -1, 1]
    assert n_agree.tolist() == [1, 0, 2]
    assert best[2] == pytest.approx(0.99) and best[0] == pytest.approx(0.5) and np.isnan(best[1])


def test_empty_column_means_occluded():
    labels, _, _ = resolve_labeling_matrix(2, 3, points=[0], markers=[0])
    assert labels.tolist() == [0, -1]


def test_column_with_two_points_is_ambiguous_and_occluded():
    labels, _, _ = resolve_labeling_matrix(3, 2, points=[0, 1, 2], markers=[0, 0, 1])
    assert labels.tolist() == [-1, -1, 1]


def test_point_claimed_by_two_markers_occludes_both():
    labels, _, _ = resolve_labeling_matrix(3, 3, points=[0, 0, 1], markers=[0, 1, 2])
    assert labels.tolist() == [-1, 2, -1]


def test_no_proposal_and_no_point():
    assert resolve_labeling_matrix(0, 15, [], [])[0].size == 0
    assert resolve_labeling_matrix(4, 15, [], [])[0].tolist() == [-1] * 4


def test_proposal_out_of_range_is_an_error():
    with pytest.raises(ValueError, match="point outside"):
        resolve_labeling_matrix(2, 2, points=[2], markers=[0])
    with pytest.raises(ValueError, match="marker outside"):
        resolve_labeling_matrix(2, 2, points=[0], markers=[5])


def test_many_frames_at_once_equal_frame_by_frame():
    rng = np.random.RandomState(0)
    sizes = [5, 0, 7, 3]
    point_frame = np.repeat(np.arange(4), sizes)
    offsets = np.r_[0, np.cumsum(sizes)]
    points, markers = [], []
    for f, n in enumerate(sizes):
        if n:
            k = rng.randint(0, 12)
            points.append(offsets[f] + rng.randint(0, n, size=k))
            markers.append(rng.randint(0, 4, size=k))
    points, markers = np.concatenate(points), np.concatenate(markers)
    together = resolve_proposals(point_frame, points, markers, 4)[0]
    for f, n in enumerate(sizes):
        mine = point_frame[points] == f
        alone = resolve_labeling_matrix(n, 4, points[mine] - offsets[f], markers[mine])[0]
        assert together[offsets[f] : offsets[f + 1]].tolist() == alone.tolist()


# --- the fitted search on small synthetic data -------------------------------

SUBSETS = [
    ("LASI", "RASI", "SACR", "LTHI", "RTHI"),
    ("LKNE", "LTIB", "LANK", "LHEE", "LTOE"),
    ("RKNE", "RTIB", "RANK", "RHEE", "RTOE"),
]


class FixedSubsets(BaseSearchStrategy):
    """A user's strategy: evaluate given subsets, keep those meeting the target."""

    def __init__(self, subsets=SUBSETS):
        self.subsets = subsets

    def search(self, evaluate, n_markers, max_solver_size, random_state):
        results = evaluate([tuple(HELEN_HAYES.indices(s)) for s in self.subsets])
        return [r.subset for r in results if r.meets_any]


@pytest.fixture(scope="module")
def people():
    return make_synthetic_gait(n_people=5, n_frames_per_person=120, random_state=1)


def _search(**params):
    base = dict(
        strategy=FixedSubsets(), target_hit_rate=0.9, n_mining_rounds=1, n_mining_frames=100,
        max_validation_frames=200, random_state=0,
    )
    base.update(params)
    return PartialSolverEnsembleSearch(**base)


@pytest.fixture(scope="module")
def fitted(people):
    train = np.asarray(people.groups) != "synthetic-04"
    return _search().fit(people.marker_arrays[train], groups=np.asarray(people.groups)[train])


def test_fitted_search_describes_its_solvers(fitted):
    assert fitted.solvers_, "no solver met a 0.9 target on clean synthetic people"
    for solver in fitted.solvers_:
        assert solver.trusted_.any()
        assert np.all(solver.hit_rates_[solver.trusted_] >= 0.9)
    assert list(fitted.coverage_.index) == list(HELEN_HAYES.names)
    assert len(fitted.search_history_) == fitted.n_candidates_ == len(SUBSETS)


def test_labels_held_out_person_with_occlusions(fitted, people):
    test = np.asarray(people.groups) == "synthetic-04"
    frames, truth = simulate_frames(people.marker_arrays[test], n_occlusions=2, random_state=0)
    labels, n_agree, best = fitted.predict(frames, return_evidence=True)
    assigned = np.concatenate(labels) >= 0
    right = np.concatenate(labels) == np.concatenate(truth)
    assert assigned.any()
    # Solvers are trusted at a 0.9 hit rate; the labeling matrix drops conflicts,
    # so the merged labels are at least about as precise.
    assert right[assigned].mean() > 0.85
    # The evidence of every label: at least one solver, trusted at the target.
    assert np.all(np.concatenate(n_agree)[assigned] >= 1)
    assert np.all(np.concatenate(best)[assigned] >= 0.9)
    assert np.all(np.concatenate(n_agree)[~assigned] == 0)
    assert np.all(np.concatenate(n_agree)[assigned] >= 1)
    # every input point comes back exactly once
    assert [len(lab) for lab in labels] == [len(f) for f in frames]


def test_empty_and_tiny_frames_are_valid_input(fitted):
    out = fitted.predict([np.empty((0, 3)), np.zeros((1, 3))])
    assert [o.tolist() for o in out] == [[], [-1]]
    assert fitted.predict([]) == []


def test_identical_for_any_n_jobs(fitted, people):
    """The shared fit (one job) and a refit with two jobs on the same people."""
    train = np.asarray(people.groups) != "synthetic-04"
    a = fitted
    assert a.n_jobs in (None, 1)
    b = _search(n_jobs=2).fit(people.marker_arrays[train], groups=np.asarray(people.groups)[train])
    assert [s.subset_.tolist() for s in a.solvers_] == [s.subset_.tolist() for s in b.solvers_]
    np.testing.assert_array_equal(a.search_history_["max_hit_rate"], b.search_history_["max_hit_rate"])
    for pa, pb in zip(a.predict(people.frames[:50]), b.predict(people.frames[:50])):
        np.testing.assert_array_equal(pa, pb)


def test_clone_and_pickle_round_trip(fitted, people):
    fresh = clone(fitted)
    assert not hasattr(fresh, "solvers_")
    assert fresh.get_params()["strategy"].get_params() == fitted.get_params()["strategy"].get_params()
    again = pickle.loads(pickle.dumps(fitted))
    for pa, pb in zip(fitted.predict(people.frames[:40]), again.predict(people.frames[:40])):
        np.testing.assert_array_equal(pa, pb)


def test_per_marker_targets_are_checked(people):
    with pytest.raises(ValueError, match="one per marker"):
        _search(target_hit_rate=[0.9, 0.9]).fit(people.marker_arrays, groups=people.groups)


def test_bad_input_is_named(people):
    with pytest.raises(ValueError, match="groups has"):
        _search().fit(people.marker_arrays, groups=people.groups[:3])
    with pytest.raises(ValueError, match="No usable training frame"):
        _search().fit(np.full((5, 15, 3), np.nan))
    with pytest.raises(ValueError, match="4 markers but the marker model has 15"):
        _search().fit(people.marker_arrays[:, :4])

"""PartialSolver: invariances, ghosts, occlusions, bounds, edge cases and errors.

Fast (one small solver is fitted per module and shared); the real-data test
uses a few people of gait-mcgill and skips where the captures are absent.
"""

import pickle
import warnings

import numpy as np
import pytest
from sklearn.base import clone

from sklearn_mocap._kernels.search import search_frame
from sklearn_mocap.datasets import load_gait, make_synthetic_gait
from sklearn_mocap.frames import frames_to_csr, markers_to_frames
from sklearn_mocap.simulation import add_ghosts, occlude, random_rigid_motion
from sklearn_mocap.markers import HELEN_HAYES
from sklearn_mocap.solver import (
    CompletionSolver,
    PartialSolver,
    climb_completion_order,
    closing_schedule,
    fit_search_order,
)
from sklearn_mocap.solver._augmentation import _placed_copies
from sklearn_mocap.verifier import GeometricAdaBoostVerifier


def _completion(solver, **stages):
    """A copy of a fitted solver inside a CompletionSolver with the stages' parameters ``stages``."""
    import copy

    return CompletionSolver._around(copy.deepcopy(solver), **stages)


def _verifier(**params):
    return GeometricAdaBoostVerifier(**{"feature_kinds": "all", "target_false_acceptance": 1e-4, "max_features": 600, **params})


@pytest.fixture(scope="module")
def people():
    return make_synthetic_gait(n_people=3, n_frames_per_person=240, noise=1.0, random_state=0)


@pytest.fixture(scope="module")
def split(people):
    """First walk of every person to fit, second walk to test.

    New people are the real-data test's job: three synthetic people of very
    different proportions are too few to carry over to a fourth.
    """
    test = np.char.endswith(np.asarray(people.trials, dtype=str), "walk-02")
    return ~test, test


@pytest.fixture(scope="module")
def solver(people, split):
    """The full 15-marker solver."""
    train, _ = split
    model = PartialSolver(verifier=_verifier(), n_mining_frames=200, random_state=0)
    return model.fit(people.marker_arrays[train], groups=np.asarray(people.groups)[train])


@pytest.fixture(scope="module")
def held_out(people, split):
    """Complete frames of walks the solver never saw, shuffled, with their labels."""
    _, test = split
    arrays = people.marker_arrays[test][::6]
    assert len(arrays) >= 30
    return markers_to_frames(arrays, random_state=1)


def _exactly_right(labels, truth):
    return np.array([np.array_equal(lab, t) for lab, t in zip(labels, truth)])


def test_labels_complete_frames_of_new_walks(solver, held_out):
    frames, truth = held_out
    right = _exactly_right(solver.predict(frames), truth)
    answered = np.array([(lab >= 0).any() for lab in solver.predict(frames)])
    assert right.mean() >= 0.95
    assert (answered & ~right).sum() == 0


def test_point_order_rotation_and_translation_do_not_change_the_labeling(solver, held_out):
    frames, _ = held_out
    base = solver.predict(frames)
    assert np.mean([(lab >= 0).any() for lab in base]) > 0.9  # something to compare
    rng = np.random.RandomState(3)
    perms = [rng.permutation(len(f)) for f in frames]
    shuffled = solver.predict([f[p] for f, p in zip(frames, perms)])
    for lab, p, got in zip(base, perms, shuffled):
        np.testing.assert_array_equal(got, lab[p])
    moved = random_rigid_motion(frames, vertical_axis=2, random_state=4, max_translation=3000.0)
    for lab, got in zip(base, solver.predict(moved)):
        np.testing.assert_array_equal(got, lab)


def test_volume_ghosts_do_not_change_a_correct_labeling(solver, held_out):
    frames, truth = held_out
    right = _exactly_right(solver.predict(frames), truth)
    ghosts, ghost_truth = add_ghosts(frames, truth, 3, mode="volume", random_state=5)
    labels = solver.predict(ghosts)
    kept = _exactly_right(labels, ghost_truth)
    answered = np.array([(lab >= 0).any() for lab in labels])
    assert kept[right].mean() >= 0.9
    assert (answered & ~kept).sum() == 0  # a ghost never gets a marker's label here
    assert all((lab[t < 0] == -1).all() for lab, t in zip(labels, ghost_truth))


def test_random_cloud_stops_at_the_node_budget():
    rng = np.random.RandomState(0)
    data = make_synthetic_gait(n_people=2, n_frames_per_person=60, random_state=0)
    loose = GeometricAdaBoostVerifier(feature_kinds="all", tolerance=50.0, max_features=5)
    model = PartialSolver(verifier=loose, subset=["LASI", "RASI", "SACR", "LTHI", "RTHI", "LKNE"],
                          n_mining_rounds=0, node_budget=20_000, random_state=0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # so loose that it cannot reach its target
        model.fit(data.marker_arrays)
    cloud = rng.uniform(-1000.0, 1000.0, size=(500, 3))
    result = model.search([cloud])
    assert result.budget_exceeded.tolist() == [True]
    assert result.nodes[0] == 20_001
    assert not result.answered[0]
    assert (model.predict([cloud])[0] == -1).all()


def test_empty_and_too_small_frames_give_empty_labelings(solver, held_out):
    frames, _ = held_out
    inputs = [np.empty((0, 3)), frames[0][:3], frames[0], np.zeros((0, 3))]
    labels = solver.predict(inputs)
    assert [lab.shape for lab in labels] == [(0,), (3,), (len(frames[0]),), (0,)]
    assert (labels[1] == -1).all()
    assert solver.predict([]) == []
    result = solver.search([np.empty((0, 3))])
    assert result.n_solutions.tolist() == [0] and result.nodes.tolist() == [0]


def test_n_jobs_does_not_change_the_result(solver, held_out):
    frames, _ = held_out
    frames = frames * 4  # several chunks of frames, so that two threads share the work
    one = pickle.loads(pickle.dumps(solver)).set_params(n_jobs=1)
    two = pickle.loads(pickle.dumps(solver)).set_params(n_jobs=2)
    a, b = one.search(frames), two.search(frames)
    for field in ("n_solutions", "solutions", "scores", "nodes", "budget_exceeded"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field))


def test_clone_pickle_and_a_refit_with_other_n_jobs_reproduce_the_fit(solver, people, split, held_out):
    """A pickled solver predicts the same; a clone is unfitted, and refitting it, with any n_jobs, reproduces the fit."""
    frames, _ = held_out
    train, _ = split
    restored = pickle.loads(pickle.dumps(solver))
    for got, want in zip(restored.predict(frames), solver.predict(frames)):
        np.testing.assert_array_equal(got, want)
    small = PartialSolver(verifier=_verifier(max_features=60), subset=["LASI", "RASI", "SACR", "LTHI", "RTHI"],
                          n_mining_frames=100, n_jobs=1, random_state=0).fit(people.marker_arrays[train])
    twin = clone(small)
    assert not hasattr(twin, "verifier_")
    assert twin.get_params()["n_jobs"] == 1
    twin.set_params(n_jobs=2).fit(people.marker_arrays[train])
    np.testing.assert_array_equal(twin.order_, small.order_)
    np.testing.assert_array_equal(twin.close_idx_, small.close_idx_)
    np.testing.assert_array_equal(twin.verifier_.selected_features_, small.verifier_.selected_features_)
    for got, want in zip(twin.predict(frames), small.predict(frames)):
        np.testing.assert_array_equal(got, want)


def _height_solver():
    """A hand-made two-marker solver: A is 40 to 60 mm above B, nothing else."""
    rng = np.random.RandomState(0)
    train = np.zeros((20, 2, 3))
    train[:, 0, 2] = 50.0
    train[:, 1, 0] = 30.0
    train += rng.normal(scale=1.0, size=train.shape)
    model = PartialSolver(verifier=_verifier(feature_kinds=["height_difference"]), markers=["A", "B"],
                          n_mining_rounds=0, random_state=0).fit(train)
    v = model.verifier_
    v.feature_kinds_ = np.array([1], dtype=np.int64)  # height difference A_z - B_z
    v.feature_markers_ = np.array([[0, 1, -1, -1]], dtype=np.int64)
    v.feature_lower_, v.feature_upper_ = np.array([40.0]), np.array([60.0])
    v.feature_weights_ = np.array([1.0])
    model.order_ = np.array([0, 1], dtype=np.int64)
    model.close_ptr_, model.close_idx_ = closing_schedule(model.order_, v.feature_markers_)
    model.anchors_ = np.array([-1, -1], dtype=np.int64)
    return model


def test_measure_hit_rates_by_hand():
    model = _height_solver()
    right = np.array([[0.0, 0, 50], [10.0, 0, 0]])  # A = point 0, B = point 1
    # Answered as (A=0, B=1) as well, but its truth says the points are the other way round.
    wrong = np.array([[0.0, 0, 55], [0.0, 20, 5]])
    ambiguous = np.array([[0.0, 0, 50], [10.0, 0, 0], [0.0, 10, 0]])  # B could be point 1 or 2
    rejected = np.array([[0.0, 0, 0], [10.0, 0, 0]])  # no height difference at all
    frames = [right, wrong, ambiguous, rejected]
    truth = [[0, 1], [1, 0], [0, 1, -1], [0, 1]]
    result = model.search(frames)
    assert result.n_solutions.tolist() == [1, 1, 2, 0]
    assert result.answered.tolist() == [True, True, False, False]
    np.testing.assert_array_equal(model.measure_hit_rates(frames, truth), [0.5, 0.5])
    assert model.n_answers_ == 2 and model.answer_rate_ == 0.5
    np.testing.assert_array_equal(model.measure_hit_rates(frames[:1] + frames[2:], truth[:1] + truth[2:]), [1.0, 1.0])
    assert np.isnan(model.measure_hit_rates(frames, truth, min_answers=3)).all()
    assert [lab.tolist() for lab in model.predict(frames)] == [[0, 1], [0, 1], [-1, -1, -1], [-1, -1]]


@pytest.mark.parametrize(
    "subset, match",
    [(["LASI", "NOPE"], "Unknown marker name 'NOPE'"), (["LASI", "RASI", "LASI"], "repeats a marker"),
     ([0, 15], "indices must lie in 0..14"), ([], "at least two markers"), (["LASI"], "at least two markers"), (["LASI", 1], "names or indices")],
)
def test_bad_subsets_are_clear_errors(people, subset, match):
    with pytest.raises(ValueError, match=match):
        PartialSolver(subset=subset, n_mining_rounds=0).fit(people.marker_arrays[:50])


def test_bad_frames_are_clear_errors(solver, people):
    with pytest.raises(ValueError, match=r"must have shape \(n_points, 3\)"):
        solver.predict([np.zeros((5, 2))])
    with pytest.raises(ValueError, match="non-finite"):
        solver.predict([np.full((15, 3), np.nan)])
    with pytest.raises(ValueError, match="one flag per point"):
        solver.search([np.zeros((4, 3))], candidates=[np.ones(3, dtype=bool)])
    with pytest.raises(ValueError):
        PartialSolver(n_mining_rounds=0).fit(people.marker_arrays[:, :10])  # 10 markers for a 15-marker model
    with pytest.raises(ValueError, match="groups"):
        PartialSolver(n_mining_rounds=0).fit(people.marker_arrays[:50], groups=np.zeros(49))


def test_search_order_only_changes_speed(solver, held_out):
    """The measured order, check order and windows give the solutions of a plain search."""
    frames, _ = held_out
    frames, _ = add_ghosts(frames[:15], held_out[1][:15], 2, mode="near", random_state=6)  # some ambiguity
    v = solver.verifier_
    plain = np.arange(15, dtype=np.int64)
    ptr, idx = closing_schedule(plain, v.feature_markers_)
    fitted = solver.set_params().search(frames)
    for i, frame in enumerate(frames):
        n_sol, sol, *_ = search_frame(
            frame, np.ones(len(frame), np.bool_), plain, ptr, idx, v.feature_kinds_, v.feature_markers_,
            v.feature_lower_, v.feature_upper_, v.feature_weights_, 2, 1.0, 1000, 10**7,
        )
        assert n_sol == fitted.n_solutions[i]
        if n_sol == 1:
            np.testing.assert_array_equal(sol[0], fitted.solutions[i, 0])
    assert (fitted.n_solutions > 1).any() and (fitted.n_solutions == 1).any()


def test_fit_search_order_is_a_permutation_with_a_complete_schedule(solver, people):
    sample = frames_to_csr(people.frames[:40])
    order, ptr, idx, anchors = fit_search_order(solver.verifier_, *sample, n_starts=3)
    assert sorted(order.tolist()) == list(range(15))
    # The default, one start, is a permutation as well.
    assert sorted(fit_search_order(solver.verifier_, *sample)[0].tolist()) == list(range(15))
    assert sorted(idx.tolist()) == list(range(len(solver.verifier_.feature_kinds_)))
    assert ptr[0] == 0 and ptr[-1] == len(idx) and np.all(np.diff(ptr) >= 0)
    kinds = solver.verifier_.feature_kinds_
    for depth, f in enumerate(anchors):
        if f >= 0:
            assert kinds[f] in (0, 5) and f in idx[ptr[depth] : ptr[depth + 1]]


@pytest.fixture(scope="module")
def occlusion_solver(people, split):
    """A 15-marker solver for occluded frames: it climbs an order of its search per kind of frame."""
    train, _ = split
    model = PartialSolver(verifier=_verifier(), max_occluded=15, n_occlusions=3, n_mining_frames=100,
                          n_mining_rounds=0, random_state=0)
    return model.fit(people.marker_arrays[train])


def test_climbed_search_orders_only_change_speed(occlusion_solver, people, split):
    """Occluded, complete and cluttered frames, alone and mixed in a batch, get the labels of ``order_``.

    ``n_climb_passes=0`` fits the same solver without the climb: it searches in ``order_``.
    """
    solver = occlusion_solver
    for order in (solver.sparse_order_, solver.dense_order_):
        assert sorted(order.tolist()) == list(range(15))
    assert not np.array_equal(solver.sparse_order_, solver.order_)  # else this test shows nothing
    train, test = split
    plain = clone(solver).set_params(n_climb_passes=0).fit(people.marker_arrays[train])
    assert plain.sparse_order_ is None and plain.dense_order_ is None
    # The climb runs last: everything fitted before it is the same.
    np.testing.assert_array_equal(plain.order_, solver.order_)
    np.testing.assert_array_equal(plain.verifier_.selected_features_, solver.verifier_.selected_features_)
    arrays = people.marker_arrays[test][::10]
    occluded, truth = markers_to_frames(occlude(arrays, 3, random_state=1), random_state=2)
    complete, _ = markers_to_frames(arrays, random_state=3)
    cluttered, _ = add_ghosts(occluded, truth, 6, mode="volume", random_state=4)
    mixed = [f for trio in zip(occluded, complete, cluttered) for f in trio]
    for frames in (occluded, complete, cluttered, mixed, []):
        for got, want in zip(solver.complete(frames), plain.complete(frames), strict=True):
            np.testing.assert_array_equal(got, want)
    # The climbed order of occluded frames searches them with fewer nodes (on these, new walks).
    points, offsets = frames_to_csr(occluded)
    search = dict(points=points, offsets=offsets, mask=np.ones(len(points), dtype=np.bool_),
                  fixed=np.full((len(occluded), 15), -1, dtype=np.int64), tie_break=False, relax=False)
    assert solver._completion()._complete_csr(**search).nodes.sum() < plain._completion()._complete_csr(**search).nodes.sum()


def test_hit_rates_of_an_occlusion_tolerant_solver_count_the_labels_it_gives(occlusion_solver, people, split):
    """With ``max_occluded > 0`` a marker's hit rate is over the labels of :meth:`complete`, as ``predict`` gives them."""
    solver = occlusion_solver
    _, test = split
    frames, truth = markers_to_frames(occlude(people.marker_arrays[test][::10], 3, random_state=5), random_state=6)
    # Marker 0 taken out of the truth of every other frame: its labels there count as wrong.
    truth = [t.copy() for t in truth]
    for t in truth[::2]:
        t[t == 0] = -1
    rates = solver.measure_hit_rates(frames, truth)
    given = solver.complete(frames)
    for j, marker in enumerate(solver.subset_):
        labeled = [(g == marker).sum() for g in given]
        right = [((g == marker) & (t == marker)).sum() for g, t in zip(given, truth)]
        assert rates[j] == pytest.approx(sum(right) / sum(labeled))
    assert rates[0] < 1.0 and np.nanmin(rates[1:]) > 0.9
    # Every frame has 3 of the 15 markers occluded: the strict search would answer none of them.
    assert solver.answer_rate_ == np.mean([(g >= 0).any() for g in given]) and solver.answer_rate_ > 0.5


def test_climbing_never_costs_more_nodes_on_its_own_clouds(occlusion_solver, people, split):
    from sklearn_mocap._kernels.completion import complete_batch

    solver, v = occlusion_solver, occlusion_solver.verifier_
    train, _ = split
    frames, _ = markers_to_frames(occlude(people.marker_arrays[train][::20], 4, random_state=5), random_state=6)
    points, offsets = frames_to_csr(frames)
    start = np.arange(15, dtype=np.int64)[::-1].copy()  # a poor order to start from
    order = climb_completion_order(v, points, offsets, start, solver.close_idx_, max_occluded=15, n_passes=1)
    assert sorted(order.tolist()) == list(range(15))

    def nodes(o):
        return complete_batch(
            points, offsets, np.ones(len(points), np.bool_), np.full((len(frames), 15), -1, dtype=np.int64), o,
            solver.close_idx_, v.feature_kinds_, v.feature_markers_, v.feature_lower_, v.feature_upper_, 2, 3, 15,
            20_000, 1,
        )[4].sum()

    assert nodes(order) < nodes(start)
    # No nodes to spend beyond measuring the start, or nothing to climb on: the start comes back.
    spent = climb_completion_order(v, points, offsets, start, solver.close_idx_, max_occluded=15, max_nodes=1)
    np.testing.assert_array_equal(spent, start)
    empty = climb_completion_order(v, np.empty((0, 3)), np.zeros(1, np.int64), start, solver.close_idx_, max_occluded=15)
    np.testing.assert_array_equal(empty, start)


@pytest.mark.real_data
def test_real_frames_missing_a_marker_rarely_get_a_wrong_answer(gait_mcgill):
    people = ["HC030A", "HC032A", "HC033A", "HC038A", "HC039A", "HC050A"]
    data = load_gait(gait_mcgill, subjects=people + ["HC036A"], trial_types=("Straight", "Turn"))
    groups = np.asarray(data.groups)
    complete = ~np.isnan(data.marker_arrays[:, :, 0]).any(axis=1)
    train = (groups != "HC036A") & complete
    test = (groups == "HC036A") & complete
    model = PartialSolver(verifier=_verifier(), n_mining_frames=300, random_state=0)
    model.fit(data.marker_arrays[train][::2], groups=groups[train][::2])
    arrays = data.marker_arrays[test][::2]
    assert len(arrays) >= 150
    # Complete frames of the person the solver never saw: it works on them.
    frames, truth = markers_to_frames(arrays, random_state=0)
    assert _exactly_right(model.predict(frames), truth).mean() >= 0.95
    # One of its markers missing and three stray points in the cloud: the
    # search may put a stray point in the gap, and it does when one lands
    # where the marker would be (measured: 2 frames in 201). Most frames
    # must get no answer.
    missing = occlude(arrays, 1, random_state=1)
    frames, truth = markers_to_frames(missing, random_state=2)
    frames, truth = add_ghosts(frames, truth, 3, mode="volume", random_state=3)
    labels = model.predict(frames)
    answered = np.array([(lab >= 0).any() for lab in labels])
    wrong = answered & ~_exactly_right(labels, truth)
    assert wrong.mean() <= 0.03
    assert (~answered).mean() >= 0.95


def test_mining_clouds_carry_each_frames_own_clutter():
    from sklearn_mocap.solver._augmentation import _MAX_CLUTTER, _mining_frames

    rng = np.random.RandomState(0)
    arrays = rng.normal(size=(6, 4, 3)) * 100
    # Frame i's clutter: 12 points, the first 3 close to its markers, the rest 10 m away.
    clutter = [np.r_[arrays[i, :3] + 5.0, rng.normal(size=(9, 3)) + 10_000] for i in range(6)]
    points, offsets, truth = _mining_frames(arrays, 6, 0, np.random.RandomState(1), clutter=clutter)
    assert len(offsets) == 7
    for i in range(6):
        cloud, lab = points[offsets[i] : offsets[i + 1]], truth[offsets[i] : offsets[i + 1]]
        # The markers once each, then at most _MAX_CLUTTER clutter points, the nearest ones.
        assert sorted(lab[lab >= 0].tolist()) == [0, 1, 2, 3]
        assert (lab == -1).sum() == _MAX_CLUTTER
        extra = cloud[lab == -1]
        near = np.isclose(extra[:, None, :], clutter[i][None, :3]).all(axis=2).any(axis=1)
        assert near.sum() == 3


def test_fit_checks_clutter(people, split):
    train, _ = split
    solver = PartialSolver(verifier=_verifier(), subset=[0, 1, 2], n_mining_frames=50, random_state=0)
    with pytest.raises(ValueError, match="clutter must hold one array of points per frame"):
        solver.fit(people.marker_arrays[train], clutter=[np.zeros((1, 3))])


def test_frames_over_the_node_budget_are_searched_again_with_forward_checking(solver, people, split):
    """With ``forward_fallback``, a frame the fixed-order search gives up gets the unlimited search's answer."""
    import copy


    _, test = split
    arrays = occlude(people.marker_arrays[test][::8], 4, random_state=2)
    frames, truth = markers_to_frames(arrays, random_state=3)
    frames, _ = add_ghosts(frames, truth, 2, mode="volume", random_state=4)
    points, offsets = frames_to_csr(frames, check=False)
    search = dict(points=points, offsets=offsets, mask=np.ones(len(points), dtype=np.bool_),
                  fixed=np.full((len(frames), 15), -1, dtype=np.int64), max_occluded=15)
    unlimited = _completion(solver, node_budget=10**8)
    want = unlimited.complete(frames, max_occluded=15)
    # A budget that half of these frames exceed without the fallback.
    plain = unlimited._complete_csr(**search, forward_fallback=False)
    small = _completion(solver, node_budget=int(np.median(plain.nodes)), forward_fallback=True)
    given_up = small._complete_csr(**search, forward_fallback=False).budget_exceeded
    rescued = small._complete_csr(**search).budget_exceeded
    assert given_up.sum() >= len(frames) // 3
    assert rescued.sum() < given_up.sum() // 4
    got = small.complete(frames, max_occluded=15)
    for i in np.flatnonzero(~rescued):
        np.testing.assert_array_equal(got[i], want[i])
    # forward_node_budget bounds the second search on its own: at one node it gives every such frame up.
    tight = copy.deepcopy(small).set_params(forward_node_budget=1)
    np.testing.assert_array_equal(tight._complete_csr(**search).budget_exceeded, given_up)


def test_a_point_of_another_marker_set_next_to_a_marker_is_decided_by_fit(solver, held_out):
    """``tie_break_margin``: of two equally large labelings of the same markers, the better-fitting one labels."""
    import copy

    frames, truth = held_out
    rng = np.random.RandomState(5)
    # A marker of another set 16 mm from the right toe marker in every frame (label -1: no model marker).
    # This small solver's intervals are wide: the two labelings' scores differ by 0.4 (median), hence the margin.
    toe = solver.model_.names.index("RTOE")
    near = [f[t == toe] + rng.normal(scale=16 / np.sqrt(3), size=(1, 3)) for f, t in zip(frames, truth)]
    frames = [np.vstack([f, p]) for f, p in zip(frames, near)]
    decoy = [np.r_[np.zeros(len(t), bool), True] for t in truth]
    agreed = _completion(solver, max_solutions=64)
    decided = _completion(solver, max_solutions=64, tie_break_margin=0.05)

    def toe_labels(labels):
        right = np.mean([(lab[~d] == toe).any() for lab, d in zip(labels, decoy)])
        wrong = np.mean([(lab[d] == toe).any() for lab, d in zip(labels, decoy)])
        return right, wrong

    right_plain, wrong_plain = toe_labels(agreed.complete(frames, max_occluded=15))
    right_chosen, wrong_chosen = toe_labels(decided.complete(frames, max_occluded=15))
    assert right_plain < 0.5 and wrong_plain == 0  # the labeling matrix's rule: unlabeled where both points fit
    assert right_chosen > right_plain + 0.4
    assert wrong_chosen < 0.1 * right_chosen
    # Without all of a frame's best labelings stored, nothing is decided.
    few = _completion(solver, tie_break_margin=0.05)
    points, offsets = frames_to_csr(frames, check=False)
    result = few._complete_csr(points, offsets, np.ones(len(points), dtype=np.bool_),
                               np.full((len(frames), 15), -1, dtype=np.int64), max_occluded=15)
    assert not result.tie_broken[result.n_best > 2].any() and result.tie_broken.any()


def test_labelings_of_different_markers_that_place_every_point_are_decided_by_the_training_frames(solver, people,
                                                                                                 split):
    """``occlusion_tie_break_margin``: of equally large labelings that occlude different markers, the most typical labels."""
    import copy

    _, test = split
    arrays = occlude(people.marker_arrays[test][::4], 4, random_state=2)
    frames, truth = markers_to_frames(arrays, random_state=3)
    search = dict(max_solutions=64, forward_fallback=True, forward_node_budget=10**6)
    plain = _completion(solver, **search)
    decided = _completion(solver, **search, occlusion_tie_break_margin=0.2)
    assert solver.check_mean_.shape == solver.check_std_.shape == solver.verifier_.feature_kinds_.shape

    def counts(labels):
        right = sum(int(((lab >= 0) & (lab == t)).sum()) for lab, t in zip(labels, truth))
        wrong = sum(int(((lab >= 0) & (lab != t)).sum()) for lab, t in zip(labels, truth))
        return right, wrong

    agreed, chosen = plain.complete(frames, max_occluded=15), decided.complete(frames, max_occluded=15)
    (right_agreed, wrong_agreed), (right_chosen, wrong_chosen) = counts(agreed), counts(chosen)
    assert right_chosen > 1.5 * right_agreed and wrong_agreed == 0  # ties were half the markers here
    assert wrong_chosen <= 0.01 * right_chosen
    for first, second in zip(agreed, chosen):
        np.testing.assert_array_equal(second[first >= 0], first[first >= 0])  # what all agreed on stands
    # A point no check accepts is left over by every best labeling: the ties are no longer decided.
    far = [np.vstack([f, [1e5, 1e5, 1e5]]) for f in frames]
    for got, want in zip(decided.complete(far, max_occluded=15), agreed):
        np.testing.assert_array_equal(got, np.r_[want, -1])


def test_a_true_labeling_just_outside_an_interval_is_found_by_the_relaxed_search(solver, held_out):
    """``relaxed_margin``: a check that rejects the truth by a hair leaves markers unlabeled; the relaxed search adds them."""
    import copy

    from sklearn_mocap._kernels.geometry import DISTANCE, evaluate_features
    from sklearn_mocap.frames import frames_to_markers

    frames, truth = held_out
    narrow = copy.deepcopy(solver)
    v = narrow.verifier_
    arrays, _ = frames_to_markers(frames, truth, 15)
    values = evaluate_features(arrays, v.feature_kinds_, v.feature_markers_, v.vertical_axis_)
    # A distance check that the upper half of these frames now fails, by less than `need` of its width.
    median, top = np.median(values, axis=0), values.max(axis=0)
    need = (top - median) / (median - v.feature_lower_)
    f = np.flatnonzero(v.feature_kinds_ == DISTANCE)[np.argmin(need[v.feature_kinds_ == DISTANCE])]
    v.feature_upper_ = v.feature_upper_.copy()
    v.feature_upper_[f] = median[f]
    failing = values[:, f] > median[f]
    assert failing.sum() >= 10

    plain = narrow.complete(frames, max_occluded=15)
    assert not _exactly_right(plain, truth)[failing].any()  # a marker of the check is left unlabeled
    # Every interval wider by what that check needs, or only that one check allowed to miss by it.
    for settings in ({"relaxed_margin": 1.01 * need[f]},
                     {"relaxed_margin": 1e-6, "relaxed_outlier_margin": 1.01 * need[f]}):
        relaxed = _completion(narrow, **settings).complete(frames, max_occluded=15)
        assert _exactly_right(relaxed, truth)[failing].mean() > 0.9
        for first, second, t in zip(plain, relaxed, truth):
            labeled = first >= 0
            np.testing.assert_array_equal(second[labeled], first[labeled])  # the first search's labels stand
            assert (second[~labeled & (second >= 0)] == t[~labeled & (second >= 0)]).all()
    tiny = _completion(narrow, relaxed_margin=1e-6).complete(frames, max_occluded=15)
    assert _exactly_right(tiny, truth)[failing].mean() < 0.5  # the outlier, not the tiny margin, found them
    # Frames the first search labeled in full are not extended.
    points, offsets = frames_to_csr(frames, check=False)
    result = _completion(narrow, relaxed_margin=1.01 * need[f])._complete_csr(
        points, offsets, np.ones(len(points), dtype=np.bool_), np.full((len(frames), 15), -1, dtype=np.int64),
        max_occluded=15,
    )
    assert result.relaxed[failing].mean() > 0.9 and not result.relaxed[_exactly_right(plain, truth)].any()


def test_a_solver_saved_before_its_newer_parameters_loads_with_their_old_behaviour(solver, held_out):
    frames, _ = held_out
    state = solver.__getstate__()
    for name in ("scale_augmentation", "placement_augmentation", "check_mean_", "check_std_"):
        del state[name]
    old = PartialSolver.__new__(PartialSolver)
    old.__setstate__(state)
    params = old.get_params()
    assert params["scale_augmentation"] is None and params["placement_augmentation"] is None
    clone(old)
    for got, want in zip(old.complete(frames), solver.complete(frames)):
        np.testing.assert_array_equal(got, want)
    # Without the checks' training moments the margin has nothing to weigh: no tie is decided that way.
    for got, want in zip(_completion(old, occlusion_tie_break_margin=0.2).complete(frames), solver.complete(frames)):
        np.testing.assert_array_equal(got, want)


def test_scale_augmentation_accepts_a_person_of_another_size():
    # Three people of nearly one size: a frame 10-15 % larger or smaller is outside
    # every millimetre interval, unless the solver also learnt from scaled copies.
    people = make_synthetic_gait(
        n_people=3, n_frames_per_person=240, noise=1.0, leg_length_range=(800, 830), random_state=0
    )
    test = np.char.endswith(np.asarray(people.trials, dtype=str), "walk-02")
    arrays, groups = people.marker_arrays[~test], np.asarray(people.groups)[~test]
    held = people.marker_arrays[test][::6]
    centre = np.nanmean(held, axis=1, keepdims=True)
    verifier = _verifier(tolerance=0.5)

    def share_exactly_right(solver, factor):
        frames, truth = markers_to_frames(centre + factor * (held - centre), random_state=1)
        return _exactly_right(solver.complete(frames), truth).mean()

    # n_climb_passes=0: the climb changes no label, and these few frames are searched once.
    plain = PartialSolver(verifier=verifier, max_occluded=15, n_mining_frames=200, n_climb_passes=0, random_state=0)
    plain.fit(arrays, groups=groups)
    scaled = clone(plain).set_params(scale_augmentation=(0.85, 1.15)).fit(arrays, groups=groups)
    for solver in (plain, scaled):
        assert share_exactly_right(solver, 1.0) == 1.0
    for factor in (0.9, 1.1, 1.15):
        assert share_exactly_right(plain, factor) <= 0.2
        assert share_exactly_right(scaled, factor) == 1.0


def test_placement_augmentation_accepts_a_person_whose_leg_markers_sit_higher():
    # A new person whose thigh and tibia markers sit 60 mm further up the leg than
    # every training person's fails the checks of those markers, unless the
    # solver also learnt from copies with the markers moved along their segments.
    people = make_synthetic_gait(n_people=3, n_frames_per_person=240, noise=1.0, random_state=0)
    test = np.char.endswith(np.asarray(people.trials, dtype=str), "walk-02")
    arrays, groups = people.marker_arrays[~test], np.asarray(people.groups)[~test]
    held = people.marker_arrays[test][::6]
    segments = HELEN_HAYES.placement_segments
    higher = _placed_copies(held, None, None, np.array([60.0]), segments)[0]
    np.testing.assert_allclose(np.linalg.norm(higher - held, axis=2)[:, segments[:, 0]], 60.0)
    frames, truth = markers_to_frames(higher, random_state=1)
    plain = PartialSolver(verifier=_verifier(tolerance=0.5), max_occluded=15, n_mining_frames=200, n_climb_passes=0,
                          random_state=0)
    plain.fit(arrays, groups=groups)
    placed = clone(plain).set_params(placement_augmentation=(-40, 40)).fit(arrays, groups=groups)
    assert _exactly_right(plain.complete(frames), truth).mean() <= 0.1
    assert _exactly_right(placed.complete(frames), truth).mean() >= 0.9
    # Frames as the training people wear their markers stay right.
    frames, truth = markers_to_frames(held, random_state=1)
    assert _exactly_right(placed.complete(frames), truth).mean() == 1.0
    # Without segment markers in the model there is nothing to move: the same fit as without.
    model = HELEN_HAYES.subset(["LASI", "RASI", "SACR", "LKNE", "RKNE"])
    subset_arrays = arrays[:, HELEN_HAYES.indices(model.names)]
    pelvis = PartialSolver(verifier=_verifier(), markers=model, n_mining_frames=100, random_state=0)
    first = pelvis.fit(subset_arrays).verifier_.feature_lower_
    second = clone(pelvis).set_params(placement_augmentation=(40,)).fit(subset_arrays).verifier_.feature_lower_
    np.testing.assert_array_equal(first, second)


@pytest.mark.parametrize("shifts", [(np.nan,), (10.0, np.inf)])
def test_placement_augmentation_needs_finite_shifts(people, split, shifts):
    train, _ = split
    solver = PartialSolver(verifier=_verifier(), placement_augmentation=shifts, random_state=0)
    with pytest.raises(ValueError, match="placement_augmentation must hold finite shifts"):
        solver.fit(people.marker_arrays[train])


@pytest.mark.parametrize("factors", [(0.9, 0.0), (np.nan,), (-1.1,)])
def test_scale_augmentation_needs_positive_factors(people, split, factors):
    train, _ = split
    solver = PartialSolver(verifier=_verifier(), subset=[0, 1, 2], scale_augmentation=factors, random_state=0)
    with pytest.raises(ValueError, match="scale_augmentation must hold positive finite factors"):
        solver.fit(people.marker_arrays[train])

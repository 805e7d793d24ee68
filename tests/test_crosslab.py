"""Issue 28: training for another lab's foot markers, and a bound on a frame's search over all stages."""

import numpy as np
import pytest

from sklearn_mocap.datasets import make_synthetic_gait
from sklearn_mocap.frames import frames_to_csr, markers_to_frames
from sklearn_mocap.markers import HELEN_HAYES
from sklearn_mocap.simulation import add_ghosts, occlude
from sklearn_mocap.solver import CompletionSolver, PartialSolver
from sklearn_mocap.solver._augmentation import _foot_placed_copies, foot_markers
from sklearn_mocap.solver._stages import _budget_levels, frame_budgets
from sklearn_mocap.verifier import GeometricAdaBoostVerifier

FOOT = [HELEN_HAYES.index(s + n) for s in "LR" for n in ("ANK", "HEE", "TOE")]


@pytest.fixture(scope="module")
def people():
    return make_synthetic_gait(n_people=3, n_frames_per_person=100, random_state=0)


def test_foot_markers_are_each_sides_ankle_heel_toe():
    assert foot_markers(HELEN_HAYES.names).tolist() == [FOOT[:3], FOOT[3:]]
    assert foot_markers(["LHEE", "LTOE", "RTOE"]).tolist() == [[-1, 0, 1]]  # no ankle; no right heel: no right foot


def test_foot_placed_copies_move_only_the_foot_markers_within_the_shift_in_the_feet_planes(people):
    arrays = people.marker_arrays[:50].copy()
    arrays[3, HELEN_HAYES.index("LTOE")] = np.nan  # a foot without its toe stays where it was
    groups = people.groups[:50]
    clutter = [np.ones((2, 3)) * k for k in range(50)]
    rng = np.random.RandomState(0)
    copies, copy_groups, copy_clutter = _foot_placed_copies(
        arrays, groups, clutter, np.array([20.0, 5.0]), foot_markers(HELEN_HAYES.names), HELEN_HAYES.axis, rng
    )
    assert copies.shape == (100,) + arrays.shape[1:]
    assert list(copy_groups) == list(groups) * 2 and len(copy_clutter) == 100 and copy_clutter[50] is clutter[0]
    others = [j for j in range(HELEN_HAYES.n_markers) if j not in FOOT]
    np.testing.assert_array_equal(copies[:, others], np.tile(arrays[:, others], (2, 1, 1)))
    left = FOOT[:3]
    np.testing.assert_array_equal(copies[3, left[0]], arrays[3, left[0]])
    for k, shift in enumerate((20.0, 5.0)):
        copy = copies[50 * k : 50 * (k + 1)]
        for side in (FOOT[:3], FOOT[3:]):
            heel, toe = arrays[:, side[1]], arrays[:, side[2]]
            forward = toe - heel
            forward[:, 2] = 0
            forward /= np.linalg.norm(forward, axis=1, keepdims=True)
            lateral = np.cross(forward, [0.0, 0.0, 1.0])
            moved = copy[:, side] - arrays[:, side]
            ok = np.isfinite(forward).all(axis=1)
            along = np.einsum("fmk,fk->fm", moved[ok], forward[ok])
            assert np.all(np.abs(along) <= shift + 1e-9) and np.all(np.abs(moved[ok][..., 2]) <= shift + 1e-9)
            assert np.abs(along).max() > shift / 2  # the copies do move
            np.testing.assert_allclose(np.einsum("fmk,fk->fm", moved[ok], lateral[ok]), 0.0, atol=1e-9)


def test_foot_placement_augmentation_is_validated_and_trains_on_the_copies(people):
    solver = PartialSolver(subset=["LANK", "LHEE", "LTOE", "LTIB"], n_mining_rounds=0, random_state=0,
                           foot_placement_augmentation=(-5.0,))
    with pytest.raises(ValueError, match="foot_placement_augmentation must hold positive"):
        solver.fit(people.marker_arrays)
    foot = ["LKNE", "LANK", "LHEE", "LTOE"]  # in model order, as the verifier's columns
    moved = people.marker_arrays[:, [HELEN_HAYES.index(n) for n in foot]].copy()
    moved[:, 1] += np.array([0.0, 0.0, -20.0])  # another lab's ankle marker, 20 mm lower
    verifier = GeometricAdaBoostVerifier(feature_kinds="scale-free", tolerance=0.0)
    accepted = {}
    for shift in (None, (15.0, 15.0)):
        fitted = PartialSolver(verifier=verifier, subset=foot, n_mining_rounds=0, random_state=0,
                               foot_placement_augmentation=shift).fit(people.marker_arrays)
        accepted[shift] = fitted.verifier_.predict(moved.reshape(len(moved), -1)).mean()
    # Deterministic (random_state=0): about half without the copies, nearly all with them.
    assert accepted[None] < 0.6 and accepted[(15.0, 15.0)] > 0.9


@pytest.fixture(scope="module")
def completion(people):
    verifier = GeometricAdaBoostVerifier(feature_kinds="all", target_false_acceptance=1e-4, max_features=200)
    template = PartialSolver(verifier=verifier, subset=["LASI", "RASI", "SACR", "LTHI", "RTHI", "LKNE", "RKNE"],
                             max_occluded=7, n_occlusions=2, n_mining_frames=80, n_mining_rounds=1,
                             max_solutions=16, random_state=0)
    return CompletionSolver(template, tie_break_margin=1.0, relaxed_margin=0.03, forward_fallback=True,
                            n_jobs=1).fit(people.marker_arrays)


def _search(completion, frames, **params):
    points, offsets = frames_to_csr(frames)
    mask, fixed = completion._fixed_state(np.full(len(points), -1), offsets)
    return completion.set_params(**params)._complete_csr(points, offsets, mask, fixed)


def test_frame_node_budget_bounds_every_stage_and_keeps_only_labels_found(people, completion):
    arrays = occlude(people.marker_arrays[::10], 2, random_state=1)
    frames, labels = markers_to_frames(arrays, random_state=2)
    frames, _ = add_ghosts(frames, labels, 6, mode="near", scale=60, random_state=3)
    free = _search(completion, frames, frame_node_budget=None)
    assert (free.nodes > 40).any()
    for budget in (40, int(np.median(free.nodes)), int(free.nodes.max()) + 1):
        bounded = _search(completion, frames, frame_node_budget=budget)
        # The first search and the fallback together try at most the frame's budget (plus the node that stops each).
        assert np.all(bounded.nodes <= budget + 2)
        # A frame given up keeps the labels found so far or none: never one the unbounded search would not give.
        given = bounded.labels >= 0
        np.testing.assert_array_equal(bounded.labels[given], free.labels[given])
        assert not given[bounded.budget_exceeded].any()
    assert _search(completion, frames, frame_node_budget=40).budget_exceeded.any()
    completion.set_params(frame_node_budget=None)


def test_frame_budgets_give_each_stage_what_the_earlier_ones_left():
    assert frame_budgets(None, np.array([5, 50]), 30) == 30
    np.testing.assert_array_equal(frame_budgets(100, np.array([5, 80, 120]), 30), [30, 20, 0])
    levels = _budget_levels(np.array([30, 20, 0, 7, 16]), np.arange(5))
    assert [b for b, _ in levels] == [16, 4]  # powers of two, none above a frame's own budget
    assert sorted(np.concatenate([f for _, f in levels]).tolist()) == [0, 1, 3, 4]  # frame 2 has none left
    assert all(np.all(np.array([30, 20, 0, 7, 16])[f] >= b) for b, f in levels)

"""A lab's day (issue 34, item 3): static trials in training, per-marker label rates, progress, ``--n-jobs``.

The real-data tests reuse conftest's ``real_labeler_file`` (trained by ``train``
on five people's straight walks): a static standing trial of the same lab is
a pose it never saw, which the label-rate check must point out.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest
from joblib import cpu_count

from sklearn_mocap import LabelRateWarning, MarkerLabeler
from sklearn_mocap.cli import build_parser, main
from sklearn_mocap.datasets import load_gait, load_gait_gea, make_synthetic_gait
from sklearn_mocap.ensemble import GreedyBottomUp
from sklearn_mocap.sanity import MARKER_RATE_FACTOR, marker_label_rates
from sklearn_mocap.solver import PartialSolver
from sklearn_mocap.verifier import GeometricAdaBoostVerifier

#: A person ``real_labeler_file`` never saw.
NEW_PERSON = "HC033A"
#: Another, whose static trial (feet side by side) it labels with next to no toe.
STATIC_PERSON = "HC039A"


def _trial(root, person, trial_type):
    return sorted((Path(root) / person / trial_type).glob("*.c3d"))[0]


def _shuffled(frames, seed=0):
    """The clouds with their points shuffled (the file's trajectory order gives labels away)."""
    rng = np.random.default_rng(seed)
    return [f[rng.permutation(len(f))] for f in frames]


# --- load_gait: static trials with the walks ------------------------------------------------


@pytest.mark.real_data
def test_load_gait_loads_the_static_trials_with_the_walks_by_default(gait_mcgill):
    default = load_gait(gait_mcgill, subjects=["HC002D", NEW_PERSON])
    walks = load_gait(gait_mcgill, subjects=["HC002D", NEW_PERSON], trial_types=("Straight", "Turn"))
    assert set(default.trial_types) == {"Static", "Straight", "Turn"}
    static = default.trial_types == "Static"
    # The walks' frames are those the walks-only call gives, in the same order.
    np.testing.assert_array_equal(default.marker_arrays[~static], walks.marker_arrays)
    assert static.sum() == len(default.frames) - len(walks.frames) > 0
    assert all(name.split("/")[1] == "Static" for name in np.unique(default.trials[static]))


@pytest.mark.real_data
def test_load_gait_gea_still_loads_its_walks(gait_gea):
    data = load_gait_gea(gait_gea, subjects=["NP1001"])
    assert set(data.trial_types) == {"walkNorm"} and len(data.frames) > 0


@pytest.mark.real_data
def test_train_on_a_session_folder_reads_static_trials_and_walks(gait_mcgill, tmp_path, capsys):
    """A folder stands for every trial under it; the fit itself is cut short by an unwritable output."""
    from sklearn_mocap.cli import _expand_trials, _people

    trials = _expand_trials([gait_mcgill])
    types = {Path(t).parent.name for t in trials}
    assert types == {"Static", "Straight", "Turn"} and len(trials) == 36
    assert sorted(set(_people(trials, "folder"))) == sorted(p.name for p in Path(gait_mcgill).iterdir() if p.is_dir())
    empty = tmp_path / "empty"
    empty.mkdir()
    assert main(["train", str(empty), "-o", str(tmp_path / "m.skops")]) == 1
    assert "a folder without any trial" in capsys.readouterr().err


# --- the per-marker label rates and their warning ---------------------------------------------


@pytest.fixture(scope="module")
def static_of_new_person(gait_mcgill):
    data = load_gait(gait_mcgill, subjects=[STATIC_PERSON], trial_types="Static")
    return _shuffled(data.frames), data


@pytest.mark.real_data
def test_a_static_trial_labeled_by_a_model_of_walks_warns_of_the_markers_it_misses(
    fitted_labeler_small, static_of_new_person
):
    frames, data = static_of_new_person
    with pytest.warns(LabelRateWarning, match=r"labeled in \d+ %.* of frames.*was this pose in the training trials"):
        labels = fitted_labeler_small.predict(frames)
    rates = marker_label_rates(fitted_labeler_small, frames, labels, warn=False)
    assert list(rates.index) == list(fitted_labeler_small.model_.names)
    flagged = rates.index[rates["flagged"]]
    assert len(flagged) >= 1
    # A flagged marker is present in the static trial (the lab labeled it) but seldom labeled.
    present = (~np.isnan(data.marker_arrays[:, :, 0])).mean(axis=0) * 100
    for name in flagged:
        m = fitted_labeler_small.model_.names.index(name)
        assert present[m] > 90
        assert rates.loc[name, "labeled %"] < MARKER_RATE_FACTOR * rates.loc[name, "trained %"]
    # Per marker, the share of frames in which predict labeled it.
    counts = np.array([sum(m in lab for lab in labels) for m in range(len(rates))])
    np.testing.assert_allclose(rates["labeled %"], 100 * counts / len(frames))


@pytest.mark.real_data
def test_a_walk_of_a_new_person_sets_off_no_label_rate_warning(fitted_labeler_small, gait_mcgill):
    data = load_gait(gait_mcgill, subjects=[NEW_PERSON], trial_types="Straight")
    frames = _shuffled(data.frames)[::2]
    with warnings.catch_warnings():
        warnings.simplefilter("error", LabelRateWarning)
        labels = fitted_labeler_small.predict(frames)
    assert not marker_label_rates(fitted_labeler_small, frames, labels)["flagged"].any()


@pytest.mark.real_data
def test_label_prints_the_rates_and_the_warning_and_its_progress(real_labeler_file, gait_mcgill, tmp_path, capsys):
    out = tmp_path / "static.csv"
    code = main(["label", str(real_labeler_file), str(_trial(gait_mcgill, STATIC_PERSON, "Static")), "-o", str(out),
                 "--n-jobs", "1"])
    captured = capsys.readouterr()
    assert code == 0 and out.is_file()
    assert "Share of frames with each marker labeled" in captured.out and "<- few labels" in captured.out
    assert "[MarkerLabeler] labeled" in captured.out
    assert "Warning:" in captured.err and "was this pose in the training trials" in captured.err


def test_old_profiles_without_training_presence_compare_with_the_batch_best():
    """A model saved before ``marker_presence`` was measured: a marker far below the batch's best is flagged."""
    from sklearn_mocap.sanity import CaptureProfile, _low_markers

    old = CaptureProfile(2, 1.0, 1.0, 1.0, np.zeros((3, 3)), (1.0, 1.0))
    assert old.marker_presence is None
    assert _low_markers(old, np.array([0.9, 0.8, 0.3])) == (2,)
    new = CaptureProfile(2, 1.0, 1.0, 1.0, np.zeros((3, 3)), (1.0, 1.0), np.array([1.0, 1.0, 0.5]))
    assert _low_markers(new, np.array([0.9, 0.8, 0.3])) == ()


# --- progress and --n-jobs ---------------------------------------------------------------------


def _tiny_labeler(**params):
    """A labeler that fits in seconds: a tiny ensemble search and a small completion solver."""
    completion = PartialSolver(verifier=GeometricAdaBoostVerifier(max_features=60), n_mining_frames=30,
                               n_mining_rounds=1)
    return MarkerLabeler(max_solver_size=2, target_hit_rate=0.9, strategy=GreedyBottomUp(max_candidates=2),
                         completion_solver=completion, random_state=0, n_jobs=1, **params)


def test_fit_and_predict_are_silent_by_default_and_print_their_stages_with_verbose(capsys):
    data = make_synthetic_gait(n_people=3, n_frames_per_person=15, random_state=0)
    frames, labels, groups = data.frames, data.labels, data.groups
    labeler = _tiny_labeler(verbose=1).fit(frames, labels, groups=groups)
    out = capsys.readouterr().out
    for stage in ("[PartialSolverEnsembleSearch]", "[MarkerLabeler] fitting the completion solver",
                  "[CompletionSolver] boosting the verifier", "[CompletionSolver] mining round", "[twin]",
                  "[MarkerLabeler] fitted in"):
        assert stage in out, stage
    labeler.predict(frames)
    assert f"[MarkerLabeler] labeled {len(frames)} frames" in capsys.readouterr().out
    labeler.set_params(verbose=0).predict(frames)
    _tiny_labeler(complete=False).fit(frames, labels, groups=groups)  # the default: verbose=0
    assert capsys.readouterr().out == ""


@pytest.mark.real_data
def test_labeling_in_chunks_prints_each_chunk_and_labels_as_in_one(fitted_labeler_small, gait_mcgill, capsys,
                                                                   monkeypatch):
    import sklearn_mocap.labeler as labeler_module

    frames = _shuffled(load_gait(gait_mcgill, subjects=[NEW_PERSON], trial_types="Straight").frames[:60])
    labeler = fitted_labeler_small.set_params(verbose=0, n_jobs=1)
    whole = labeler.predict(frames)
    monkeypatch.setattr(labeler_module, "_PROGRESS_CHUNK_FRAMES", 25)  # verbose: chunks of 25
    chunked = labeler.set_params(verbose=1).predict(frames)
    out = capsys.readouterr().out
    assert "labeled 25/60 frames" in out and "labeled 50/60 frames" in out and "labeled 60 frames" in out
    for a, b in zip(whole, chunked):
        np.testing.assert_array_equal(a, b)


def test_n_jobs_defaults_to_the_machines_cores():
    parser = build_parser()
    for argv in (["train", "t.c3d", "-o", "m.skops"], ["label", "m.skops", "t.c3d", "-o", "o.c3d"],
                 ["evaluate", "m.skops", "t.c3d"]):
        assert parser.parse_args(argv).n_jobs == cpu_count()
        assert parser.parse_args([*argv, "--n-jobs", "1"]).n_jobs == 1
    train = parser._subparsers._group_actions[0].choices["train"]
    assert "the machine's cores" in train.format_help()


def test_the_label_rate_warning_counts_the_frames_its_rates_are_over():
    """The warning's "of the N frames with points enough for all markers" counts those frames, not all checked ones."""
    from sklearn_mocap.datasets import make_synthetic_gait
    from sklearn_mocap.frames import frames_to_markers
    from sklearn_mocap.sanity import _label_rate_message, check_capture, learn_profile

    data = make_synthetic_gait(n_people=3, n_frames_per_person=20, random_state=0)
    arrays, _ = frames_to_markers(data.frames, data.labels, 15)
    profile = learn_profile(data.frames, arrays, 2, groups=data.groups)
    frames = [np.asarray(f) for f in data.frames[:20]] + [np.asarray(f)[:5] for f in data.frames[20:30]]
    labeled = arrays[:30].copy()
    labeled[:, 0] = np.nan  # LASI never labeled
    labeled[20:, 5:] = np.nan  # the short frames hold five markers
    report = check_capture(profile, frames, labeled)
    assert report.low_markers == (0,)
    assert report.marker_frames == 20 and report.n_frames == 30
    assert "of the 20 frames with points enough for all markers" in _label_rate_message(report, data.marker_names)

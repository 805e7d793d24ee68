"""The command line: the README's main job and its errors."""

import subprocess
import sys

import numpy as np
import pytest

from sklearn_mocap._kernels.boosting import feature_moments
from sklearn_mocap._kernels.completion import complete_batch_with_outliers, occlusion_tie_break_batch, tie_break_batch
from sklearn_mocap._kernels.forward import complete_batch_forward
from sklearn_mocap._warmup import warm_completion_kernels
from sklearn_mocap.cli import main


@pytest.mark.xdist_group("cli-demo")
def test_demo_fits_labels_and_prints_the_table_with_the_kernels_its_warmup_compiled(capsys):
    """The demo fits, labels and prints its table; its second process compiles the kernels it calls.

    The kernel warm-up (what the demo's second process runs) compiles the
    completion pass's kernels for the demo's argument types: a kernel warmed
    with other types (a read-only array, another integer width) would compile
    a second signature in the demo, and the warm-up would save nothing. One
    demo run checks both (it was two runs, one per claim).
    """
    warm_completion_kernels(2)
    kernels = (complete_batch_forward, complete_batch_with_outliers, tie_break_batch, occlusion_tie_break_batch,
               feature_moments)
    warmed = {k.__name__: set(k.signatures) for k in kernels}
    assert all(warmed.values()), warmed  # the warm-up reaches every one, the forward fallback too
    # The smallest demo that runs every step: two people to fit (one of them measures hit rates), one to label.
    code = main(["demo", "--people", "3", "--held-out", "1", "--frames", "60", "--max-solver-size", "2",
                 "--max-candidates", "2", "--target-hit-rate", "0.9"])
    out = capsys.readouterr().out
    assert code == 0
    assert "FA %" in out and "FO %" in out and "recall %" in out
    for marker in ("LASI", "RTOE", "Average", "Overall"):
        assert marker in out
    assert "held-out frames" in out and "frames/s" in out
    assert {k.__name__: set(k.signatures) for k in kernels} == warmed


def test_demo_rejects_impossible_split(capsys):
    with pytest.raises(SystemExit):
        main(["demo", "--people", "2", "--held-out", "2"])
    assert "--held-out must be smaller" in capsys.readouterr().err


def test_module_entry_point_shows_help():
    done = subprocess.run([sys.executable, "-m", "sklearn_mocap", "--help"], capture_output=True, text=True)
    assert done.returncode == 0
    assert "demo" in done.stdout


# --- train / label / evaluate on real trials -------------------------------------------

# The model every test below reads: conftest's ``real_labeler_file``, trained by ``train`` on five
# people's straight walks (with its search limits the ensemble keeps no partial solver, so the
# completion pass carries the labeling). HC033A and HC055A are people it never saw.


def _trial(root, person):
    """The person's straight-walking trial."""
    return sorted((root / person / "Straight").glob("*.c3d"))[0]


@pytest.fixture
def trained(real_labeler_file, gait_mcgill):
    from pathlib import Path

    return real_labeler_file, Path(gait_mcgill)


@pytest.mark.real_data
def test_train_prints_progress_and_saves_a_labeler(trained, capsys):
    import joblib

    from sklearn_mocap import MarkerLabeler

    model, _ = trained
    labeler = joblib.load(model)
    assert isinstance(labeler, MarkerLabeler) and labeler.completion_ is not None
    assert labeler.model_.names[0] == "LASI"


@pytest.mark.real_data
@pytest.mark.parametrize("suffix", [".c3d", ".trc", ".csv"])
def test_label_writes_a_file_that_reads_back(trained, tmp_path, capsys, suffix):
    from sklearn_mocap.io import read_c3d, read_table, read_trc

    model, root = trained
    capture = read_c3d(_trial(root, "HC033A"))
    out = tmp_path / f"labeled{suffix}"
    code = main(["label", str(model), capture.source, "-o", str(out)])
    printed = capsys.readouterr().out
    assert code == 0 and out.is_file()
    assert f"Labeled {capture.n_frames} frames" in printed and "LASI" in printed
    if suffix == ".c3d":
        back = read_c3d(out, on_missing="ignore")
        # Every input point comes back, once: the clouds have the same sizes and points.
        assert [len(f) for f in back.frames] == [len(f) for f in capture.frames]
        for a, b in zip(back.frames[::40], capture.frames[::40]):
            np.testing.assert_allclose(np.sort(a, axis=0), np.sort(b, axis=0), rtol=1e-6)
        labeled = np.concatenate(back.labels) >= 0
        assert labeled.mean() > 0.05
    elif suffix == ".trc":
        back = read_trc(out)
        assert back.n_frames == capture.n_frames
    else:
        # The table numbers frames as the capture does; a file does not keep the first number.
        frames, labels = read_table(out, first_frame=capture.first_frame)
        assert [len(f) for f in frames] == [len(f) for f in capture.frames]


@pytest.mark.real_data
@pytest.mark.parametrize("extra", [[], ["--occlusions", "4", "--ghosts", "1"]])
def test_evaluate_prints_the_table(trained, capsys, extra):
    model, root = trained
    code = main(["evaluate", str(model), str(_trial(root, "HC033A")), *extra])
    out = capsys.readouterr().out
    assert code == 0
    assert "FA %" in out and "FO %" in out and "recall %" in out and "Overall" in out
    assert ("simulated occlusions" in out) == bool(extra)


def _printed_rates(out):
    """FA and recall (%) from the totals line of ``evaluate``."""
    import re

    found = re.search(r"FA ([0-9.]+)%, FO [0-9.]+%, recall ([0-9.]+)%", out)
    return float(found.group(1)), float(found.group(2))


def _rates_of_new_person(model, root, capsys, *extras, options=(), person="HC033A"):
    """``evaluate``'s FA and recall on a walk of a person not trained on, per extra command-line options."""
    rates = {}
    for extra in extras:
        assert main(["evaluate", str(model), str(_trial(root, person)), *options, *extra]) == 0
        rates[tuple(extra)] = _printed_rates(capsys.readouterr().out)
    return rates


def _saved_with_completion(model, name, **params):
    """A copy of the saved model, its completion solver's ``params`` set, saved beside it as ``name``."""
    import joblib

    labeler = joblib.load(model)
    labeler.completion_.set_params(**params)
    saved = model.parent / name
    joblib.dump(labeler, saved)
    return saved


@pytest.mark.real_data
def test_forward_fallback_labels_more_of_a_new_persons_raw_clouds(trained, capsys):
    # The frames the completion search gives up on at its node budget are searched again by
    # default; --no-forward-fallback and --forward-fallback set that on the saved model without
    # refitting. This model finishes every frame of this walk within its 200,000 nodes, so the
    # saved model gets a budget of 2,000 (a stand-in for harder captures) to give frames up.
    import joblib

    model, root = trained
    assert joblib.load(model).completion_.forward_fallback  # what train saves by default
    tight_model = _saved_with_completion(model, "tight_budget.joblib", node_budget=2_000)
    rates = _rates_of_new_person(tight_model, root, capsys, [], ["--no-forward-fallback"], ["--forward-fallback"])
    (fa_on, recall_on), (fa_off, recall_off) = rates[()], rates[("--no-forward-fallback",)]
    assert recall_on > recall_off + 5
    assert fa_on <= fa_off + 0.5
    assert rates[("--forward-fallback",)] == rates[()]


@pytest.mark.real_data
def test_relaxed_search_labels_more_of_a_new_persons_raw_clouds(trained, capsys):
    # train saves the relaxed search on; --no-relaxed-search turns it off without refitting and
    # --relaxed-search turns it back on (with the labeler's margin for a model saved without one).
    # HC055A's tibia markers sit higher than any training person's: the search at the full
    # margin leaves a fifth of its markers without a label (HC033A's walk it labels whole).
    import joblib

    from sklearn_mocap.cli import _load_labeler
    from sklearn_mocap.labeler import _COMPLETION_RELAXED_MARGIN, _COMPLETION_RELAXED_OUTLIER_MARGIN

    model, root = trained
    saved_solver = joblib.load(model).completion_
    assert saved_solver.relaxed_margin == _COMPLETION_RELAXED_MARGIN
    assert saved_solver.relaxed_outlier_margin == _COMPLETION_RELAXED_OUTLIER_MARGIN
    assert _load_labeler(model, relaxed_search=False).completion_.relaxed_margin is None
    rates = _rates_of_new_person(
        model, root, capsys, [], ["--no-relaxed-search"], ["--relaxed-search"], person="HC055A"
    )
    (fa_on, recall_on), (fa_off, recall_off) = rates[()], rates[("--no-relaxed-search",)]
    assert recall_on > recall_off + 5
    assert fa_on <= fa_off + 0.5
    assert rates[("--relaxed-search",)] == rates[()]
    # As a model saved before the relaxed search existed.
    saved = _saved_with_completion(model, "old.joblib", relaxed_margin=None, relaxed_outlier_margin=None)
    turned_on = _load_labeler(saved, relaxed_search=True).completion_
    assert turned_on.relaxed_margin == _COMPLETION_RELAXED_MARGIN
    assert turned_on.relaxed_outlier_margin == _COMPLETION_RELAXED_OUTLIER_MARGIN


@pytest.mark.real_data
def test_completion_mode_is_set_on_the_saved_model(trained, capsys):
    # train saves completion_mode='alone'; label and evaluate keep it unless --completion-mode says
    # otherwise, and every mode runs on a real trial.
    import joblib

    from sklearn_mocap.cli import _load_labeler

    model, root = trained
    assert joblib.load(model).completion_mode == "alone"
    assert _load_labeler(model).completion_mode == "alone"
    assert _load_labeler(model, completion_mode="fixed").completion_mode == "fixed"
    rates = _rates_of_new_person(
        model, root, capsys, [], ["--completion-mode", "merge"], ["--completion-mode", "fixed"],
        ["--completion-mode", "alone"], options=["--occlusions", "4"],
    )
    assert rates[("--completion-mode", "alone")] == rates[()]
    # This model's ensemble keeps no partial solver: merging adds no label to the pass's own.
    assert not joblib.load(model).ensemble_.solvers_
    assert rates[("--completion-mode", "merge")] == rates[()]
    with pytest.raises(SystemExit):
        main(["evaluate", str(model), str(_trial(root, "HC033A")), "--completion-mode", "nope"])
    assert "invalid choice" in capsys.readouterr().err


@pytest.mark.real_data
def test_errors_print_one_line_and_write_nothing(trained, tmp_path, capsys):
    model, root = trained
    trial = str(_trial(root, "HC033A"))
    garbage = tmp_path / "broken.c3d"
    garbage.write_bytes(b"not a c3d file at all" * 10)
    out = tmp_path / "never.c3d"
    cases = [
        (["label", str(model), str(tmp_path / "missing.c3d"), "-o", str(out)], "no such file"),
        (["label", str(model), str(garbage), "-o", str(out)], "broken.c3d"),
        (["label", str(garbage), trial, "-o", str(out)], "not a model"),
        (["evaluate", str(model), str(tmp_path / "missing.c3d")], "no such file"),
        (["train", trial, "-o", str(tmp_path / "m.joblib"), "--markers", "LASI,RASI,NOSUCH"], "NOSUCH"),
        (["train", trial, "-o", str(tmp_path / "m.joblib"), "--no-completion", "--forward-fallback"],
         "--forward-fallback needs the completion pass"),
    ]
    for argv, message in cases:
        assert main(argv) == 1
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("sklearn-mocap: error:") and message in err[0], err
    assert not out.exists() and not (tmp_path / "m.joblib").exists()

"""Hostile and careless use (issue 31): nothing a user owns is lost, no file half written, no model file runs code.

Each test names the finding of issue 31 it covers.
"""

import os
import pickle
import shutil
import subprocess
import sys
import textwrap
import time
import warnings
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from sklearn_mocap import MarkerLabeler
from sklearn_mocap.cli import main
from sklearn_mocap.datasets import make_synthetic_gait
from sklearn_mocap.io import load_model, read_c3d, read_table, read_trc, save_model, write_c3d, write_table, write_trc
from sklearn_mocap.simulation import simulate_frames
from sklearn_mocap.utils import ModelVersionWarning

# The synthetic people and conftest's session labeler fitted on all but the last (test_bounds' names for them).
from test_bounds import fitted, people  # noqa: E402, F401

ROOT = Path(__file__).resolve().parents[1]
NAMES = [f"M{i}" for i in range(6)]


@pytest.fixture(scope="module")
def models(fitted, tmp_path_factory):
    """The fitted labeler saved as skops and as joblib."""
    folder = tmp_path_factory.mktemp("models")
    paths = {fmt: folder / f"model.{fmt}" for fmt in ("skops", "joblib")}
    for path in paths.values():
        save_model(fitted, path)
    return paths


@pytest.fixture(scope="module")
def capture_file(people, tmp_path_factory):
    """A C3D file of a synthetic walk with one ghost point per frame: what ``label`` reads."""
    frames, labels = simulate_frames(people.marker_arrays[:40], n_occlusions=1, n_ghosts=1, random_state=0)
    path = tmp_path_factory.mktemp("captures") / "walk.c3d"
    write_c3d(path, frames, labels, markers=people.model)
    return path


def _run_limited(code, limit_bytes, cwd):
    """Run ``code`` in a fresh Python whose files may grow to ``limit_bytes`` only (writes past it fail, as on a full disk)."""
    prelude = textwrap.dedent(
        f"""
        import resource, signal
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, ({limit_bytes}, resource.RLIM_INFINITY))
        """
    )
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run(
        [sys.executable, "-c", prelude + textwrap.dedent(code)], capture_output=True, text=True, cwd=cwd, env=env,
        timeout=600,
    )


# --- finding 1: a failed write replaces nothing and says so ----------------------------------------


@pytest.mark.skipif(not hasattr(__import__("signal"), "SIGXFSZ"), reason="needs POSIX file-size limits (RLIMIT_FSIZE)")
@pytest.mark.parametrize("suffix", [".c3d", ".trc", ".csv", ".skops"])
def test_a_write_cut_short_raises_and_keeps_the_old_file(tmp_path, suffix):
    """Finding 1. Writes past a file-size limit fail as on a full disk; ezc3d does not raise on them."""
    target = tmp_path / f"out{suffix}"
    target.write_bytes(b"the user's good file")
    code = f"""
        import numpy as np
        from sklearn_mocap.io import save_model, write_c3d, write_table, write_trc
        arrays = np.random.default_rng(0).normal(size=(500, 20, 3)) * 100
        names = [f"M{{i}}" for i in range(20)]
        suffix = {suffix!r}
        try:
            if suffix == ".c3d":
                write_c3d("out.c3d", arrays, markers=names)
            elif suffix == ".trc":
                write_trc("out.trc", arrays, markers=names)
            elif suffix == ".csv":
                write_table("out.csv", list(arrays), [np.arange(20)] * 500, markers=names)
            else:
                save_model({{"arrays": arrays}}, "out.skops")
        except OSError as exc:
            print("error:", exc)
        else:
            print("no error")
        """
    done = _run_limited(code, 40_000, tmp_path)
    assert done.returncode == 0, done.stderr
    assert f"error: Cannot write out{suffix}" in done.stdout
    assert target.read_bytes() == b"the user's good file"
    assert sorted(p.name for p in tmp_path.iterdir()) == [target.name]  # no temporary file left


def test_label_reports_a_c3d_write_cut_short(models, capture_file, tmp_path, capsys, monkeypatch):
    """Finding 1, the command line: ezc3d leaves a short file without raising; ``label`` says so, exits 1."""
    import ezc3d

    from sklearn_mocap.io import _c3d

    def losing_the_end(write, path_at):
        """``write`` followed by what a full disk leaves: the file cut to half its size."""

        def write_then_lose_the_end(*args, **kwargs):
            write(*args, **kwargs)
            path = args[path_at]
            with open(path, "r+b") as fh:
                fh.truncate(os.path.getsize(path) // 2)

        return write_then_lose_the_end

    # A C3D labeled from a C3D is the input written back (_write_like); other C3D output is ezc3d's write.
    monkeypatch.setattr(ezc3d.c3d, "write", losing_the_end(ezc3d.c3d.write, path_at=1))
    monkeypatch.setattr(_c3d, "_write_like", losing_the_end(_c3d._write_like, path_at=1))
    out = tmp_path / "labeled.c3d"
    out.write_bytes(b"older result")
    assert main(["label", str(models["skops"]), str(capture_file), "-o", str(out)]) == 1
    captured = capsys.readouterr()
    assert "Cannot write" in captured.err and "incomplete" in captured.err and "wrote" not in captured.out
    assert out.read_bytes() == b"older result"


# --- finding 2: the input is never overwritten by accident -----------------------------------------


@pytest.mark.parametrize("alias", ["same", "hard link", "symlink"])
def test_label_refuses_to_overwrite_its_input(models, capture_file, tmp_path, capsys, alias):
    """Finding 2: the output naming the input, by any name, is refused; nothing is written."""
    source = tmp_path / "trial.c3d"
    shutil.copy(capture_file, source)
    before = source.read_bytes()
    output = {"same": source, "hard link": tmp_path / "linked.c3d", "symlink": tmp_path / "symlinked.c3d"}[alias]
    if alias == "hard link":
        os.link(source, output)
    elif alias == "symlink":
        output.symlink_to(source)
    assert main(["label", str(models["skops"]), str(source), "-o", str(output)]) == 1
    err = capsys.readouterr().err
    assert "it is the input file" in err and "--overwrite" in err
    assert source.read_bytes() == before


def test_label_overwrites_its_input_when_asked(models, capture_file, tmp_path, capsys):
    """Finding 2: ``--overwrite`` replaces the input, with the labeled capture, every point kept."""
    source = tmp_path / "trial.c3d"
    shutil.copy(capture_file, source)
    sizes = [len(f) for f in read_c3d(source, markers=None).frames]
    assert main(["label", str(models["skops"]), str(source), "-o", str(source), "--overwrite"]) == 0
    back = read_c3d(source, markers=load_model(models["skops"]).model_, on_missing="ignore")
    assert [len(f) for f in back.frames] == sizes
    assert sorted(p.name for p in tmp_path.iterdir()) == ["trial.c3d"]


# --- finding 3: model files -----------------------------------------------------------------------


def test_skops_round_trip_labels_identically(fitted, people, models):
    """Finding 3: a skops model loads without pickle and labels exactly as the fitted labeler."""
    frames, _ = simulate_frames(people.marker_arrays[200:260], n_occlusions=2, n_ghosts=1, random_state=4)
    loaded = load_model(models["skops"])
    assert isinstance(loaded, MarkerLabeler)
    for a, b in zip(fitted.predict(frames), loaded.predict(frames)):
        np.testing.assert_array_equal(a, b)
    pd.testing.assert_frame_equal(loaded.ensemble_.search_history_, fitted.ensemble_.search_history_)


class _Payload:
    """A type that is not the package's: a crafted model file may hold anything."""


@pytest.mark.parametrize("payload", [_Payload(), main], ids=["foreign class", "package function"])
def test_a_skops_file_with_untrusted_types_is_refused(tmp_path, payload):
    """Finding 3: only the package's classes and what skops trusts load; the message names the type."""
    import skops.io

    path = tmp_path / "crafted.skops"
    skops.io.dump({"model": payload}, path)
    with pytest.raises(ValueError, match="refusing to load .*(_Payload|cli.main)"):
        load_model(path)


class _RunsCode:
    def __reduce__(self):
        return (open, (self.path, "w"))


def test_a_pickle_is_loaded_only_when_allowed(tmp_path):
    """Finding 3: a joblib/pickle file runs code when loaded: ``load_model`` refuses it unless told."""
    import joblib

    crafted = _RunsCode()
    crafted.path = str(tmp_path / "created_by_the_model_file")
    joblib.dump(crafted, tmp_path / "model.joblib")
    with pytest.raises(ValueError, match="runs whatever code it holds.*allow_pickle=True"):
        load_model(tmp_path / "model.joblib")
    assert not Path(crafted.path).exists()


@pytest.mark.parametrize("suffix", [".skops", ".joblib"])
def test_a_model_saved_with_other_versions_warns_on_load(tmp_path, monkeypatch, suffix):
    """Finding 3: the package, scikit-learn and numpy versions are saved; a difference warns."""
    from sklearn_mocap.utils import _persistence

    path = tmp_path / f"model{suffix}"
    with monkeypatch.context() as patch:
        patch.setattr(_persistence, "_versions", lambda: {"sklearn-mocap": "0.0.1", "scikit-learn": "1.0", "numpy": "1.0"})
        save_model(MarkerLabeler(), path)
    with pytest.warns(ModelVersionWarning, match="saved with sklearn-mocap 0.0.1, scikit-learn 1.0, numpy 1.0"):
        load_model(path, allow_pickle=True)
    save_model(MarkerLabeler(), path)
    with warnings.catch_warnings():
        warnings.simplefilter("error", ModelVersionWarning)
        assert load_model(path, allow_pickle=True)._sklearn_mocap_versions["numpy"] == np.__version__


def test_the_help_says_a_joblib_model_is_code(capsys):
    """Finding 3: the command line says it where a model file is named."""
    for command in ("train", "label", "evaluate"):
        with pytest.raises(SystemExit):
            main([command, "--help"])
        text = " ".join(capsys.readouterr().out.split())
        assert "is code: loading it runs whatever it holds" in text and ".skops" in text


# --- finding 4 (file headers): hostile sizes are refused before allocating ----------------------


def test_a_huge_frame_index_in_a_table_is_refused_before_allocating(tmp_path):
    """Finding 4: frame 10^12 in a CSV would make 10^12 empty frames (7 TiB)."""
    path = tmp_path / "hostile.csv"
    path.write_text("frame,point,x,y,z,label,label_index\n0,0,1,2,3,,-1\n1000000000000,0,1,2,3,,-1\n")
    tic = time.perf_counter()
    with pytest.raises(ValueError, match=r"hostile.csv, line 3 has frame 1000000000000.*empty frames"):
        read_table(path, markers=NAMES)
    assert time.perf_counter() - tic < 10


def test_a_huge_frame_count_in_a_trc_header_is_refused(tmp_path):
    """Finding 4: a TRC header announcing 10^12 frames is checked against the rows it holds."""
    path = tmp_path / "hostile.trc"
    write_trc(path, np.ones((2, 1, 3)), ["M0"])
    lines = path.read_text().splitlines()
    lines[2] = lines[2].replace("\t2\t1\t", "\t1000000000000\t1\t", 1)
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(ValueError, match="2 frames but its header announces NumFrames=1000000000000"):
        read_trc(path, markers=["M0"])


# --- finding 6: output folders are checked before long work ------------------------------------


def test_train_checks_its_output_folder_before_the_fit(capture_file, tmp_path, capsys):
    """Finding 6: a missing output folder fails at once, not after the whole fit."""
    out = tmp_path / "missing_folder" / "model.skops"
    tic = time.perf_counter()
    assert main(["train", str(capture_file), "-o", str(out)]) == 1
    captured = capsys.readouterr()
    assert "folder" in captured.err and "missing_folder does not exist" in captured.err
    assert "Fitting" not in captured.out and time.perf_counter() - tic < 30


def test_label_checks_its_output_folder_before_labeling(models, capture_file, tmp_path, capsys, monkeypatch):
    """Finding 6: ``label`` fails on a missing output folder before it labels."""
    labeled = []
    monkeypatch.setattr(MarkerLabeler, "predict", lambda self, X: labeled.append(X) or [np.full(len(f), -1) for f in X])
    out = tmp_path / "missing_folder" / "labeled.c3d"
    assert main(["label", str(models["skops"]), str(capture_file), "-o", str(out)]) == 1
    assert "missing_folder does not exist" in capsys.readouterr().err
    assert not labeled  # the labeling never started


# --- finding 7: messages that do not mislead ------------------------------------------------------


@pytest.fixture
def read_only_folder(tmp_path):
    """A folder nobody can write into: its permissions for a user, a read-only file system for root."""
    folder = tmp_path / "read_only"
    folder.mkdir()
    mounted = False
    if hasattr(os, "geteuid") and os.geteuid() == 0:  # root writes past permissions
        done = subprocess.run(["mount", "-t", "tmpfs", "-o", "ro,size=64k", "tmpfs", str(folder)],
                              capture_output=True, text=True)
        if done.returncode != 0:
            pytest.skip(f"root cannot mount a read-only file system here: {done.stderr.strip()}")
        mounted = True
    else:
        os.chmod(folder, 0o555)
    try:
        try:
            (folder / "probe").write_bytes(b"")
        except OSError:
            yield folder
        else:
            pytest.skip("the folder stays writable on this system")
    finally:
        if mounted:
            subprocess.run(["umount", str(folder)], check=True)
        else:
            os.chmod(folder, 0o755)


@pytest.mark.parametrize("suffix", [".c3d", ".trc"])
def test_a_read_only_folder_says_so(read_only_folder, suffix):
    """Finding 7: not "No such file" about a temporary file."""
    writer = write_c3d if suffix == ".c3d" else write_trc
    target = read_only_folder / f"out{suffix}"
    with pytest.raises(PermissionError, match=f"Cannot write .*out{suffix}: folder .*read_only is not writable"):
        writer(target, np.ones((2, 1, 3)), markers=["M0"])


def test_train_checks_that_its_output_folder_is_writable(capture_file, read_only_folder, capsys):
    """Findings 6 and 7: before the fit, in one line."""
    assert main(["train", str(capture_file), "-o", str(read_only_folder / "model.skops")]) == 1
    captured = capsys.readouterr()
    assert "is not writable" in captured.err and "Fitting" not in captured.out


def test_an_empty_csv_cell_names_file_line_and_column(tmp_path):
    """Finding 7."""
    path = tmp_path / "clouds.csv"
    path.write_text("frame,point,x,y,z,label,label_index\n0,0,1,2,3,,-1\n0,1,4,,6,,-1\n")
    with pytest.raises(ValueError, match=r"clouds.csv, line 3, column 'y': an empty cell, expected a number"):
        read_table(path, markers=NAMES)


def test_no_frames_give_an_empty_result(fitted):
    """Finding 7: ``transform([])`` and ``predict([])``."""
    assert fitted.predict([]) == []
    assert fitted.transform([]).shape == (0, 3 * fitted.model_.n_markers)


def test_a_dataframe_as_frames_is_refused_with_the_way_to_read_it(fitted):
    """Finding 7: a long table is :func:`from_table`'s job; its column names are no frames."""
    from sklearn_mocap.io import to_table

    frames, _ = simulate_frames(make_synthetic_gait(n_people=1, n_frames_per_person=3).marker_arrays, random_state=0)
    table = to_table(frames, [np.full(len(f), -1) for f in frames], markers=fitted.model_)
    with pytest.raises(ValueError, match="got a DataFrame with columns frame, point, x.*from_table"):
        fitted.predict(table)


def test_label_reads_a_table_whose_labels_are_of_another_marker_set(models, people, tmp_path, capsys):
    """Finding 7: ``label`` discards the input's labels, so their names do not matter."""
    frames, labels = simulate_frames(people.marker_arrays[:20], random_state=0)
    other = [f"OTHER{j}" for j in range(people.model.n_markers)]
    source = tmp_path / "other_set.csv"
    write_table(source, frames, labels, markers=other)
    out = tmp_path / "labeled.csv"
    assert main(["label", str(models["skops"]), str(source), "-o", str(out)]) == 0
    back, _ = read_table(out, markers=people.model)
    assert [len(f) for f in back] == [len(f) for f in frames]


# --- finding 8: evaluate on nothing -----------------------------------------------------------


def test_evaluate_refuses_as_many_occlusions_as_markers(models, capture_file, capsys):
    """Finding 8: removing every marker leaves nothing to label ("recall 100.00 %" before)."""
    n = load_model(models["skops"]).model_.n_markers
    assert main(["evaluate", str(models["skops"]), str(capture_file), "--occlusions", str(n)]) == 1
    assert f"the model has {n} markers" in capsys.readouterr().err


def test_evaluate_on_zero_frames_says_there_is_nothing_to_evaluate(models, tmp_path, capsys):
    """Finding 8."""
    empty = tmp_path / "empty.csv"
    empty.write_text("frame,point,x,y,z,label,label_index\n")
    assert main(["evaluate", str(models["skops"]), str(empty)]) == 1
    # No rate printed (the path may hold any number: the temporary folder's counter reached 100 once).
    err = capsys.readouterr().err.replace(str(empty), "<file>")
    assert "nothing to evaluate" in err and "100" not in err and "%" not in err


def test_evaluate_without_any_marker_present_gives_no_recall(models, tmp_path, capsys):
    """Finding 8: frames holding no marker of the model have no recall to report (not 100 %)."""
    ghosts = tmp_path / "ghosts_only.csv"
    frames = [np.random.default_rng(i).normal(size=(3, 3)) * 500 for i in range(5)]
    write_table(ghosts, frames, [np.full(3, -1)] * 5, markers=load_model(models["skops"]).model_)
    assert main(["evaluate", str(models["skops"]), str(ghosts)]) == 0
    out = capsys.readouterr().out
    assert "recall n/a (no marker present)" in out and "recall 100" not in out


# --- finding 9: what the output format drops is said ------------------------------------------


def test_label_says_what_the_output_format_drops(models, capture_file, tmp_path, capsys):
    """Finding 9: a point at (0, 0, 0) in C3D, unlabeled points in TRC: a line in the summary with the count."""
    capture = read_c3d(capture_file, markers=None)
    frames = list(capture.frames)
    frames[0] = np.vstack([frames[0], [[0.0, 0.0, 0.0]]])
    source = tmp_path / "with_origin.csv"
    write_table(source, frames, [np.full(len(f), -1) for f in frames], markers=NAMES)
    assert main(["label", str(models["skops"]), str(source), "-o", str(tmp_path / "out.c3d")]) == 0
    assert "Note: C3D readers take a point exactly at (0, 0, 0) for a missing one: 1 such point(s)" in (
        capsys.readouterr().out)
    assert main(["label", str(models["skops"]), str(source), "-o", str(tmp_path / "out.trc")]) == 0
    printed = capsys.readouterr().out
    unlabeled = sum(int((lab < 0).sum()) for lab in load_model(models["skops"]).predict(frames))
    assert unlabeled > 0
    assert f"Note: a TRC file holds labeled markers only: {unlabeled} unlabeled point(s) not written" in printed


# --- issue 34, item 4: command-line errors name command-line flags ------------------------------


def test_command_line_errors_name_the_flag_not_the_python_option(models, people, tmp_path, capsys):
    """A trial lacking a marker: the message says ``--on-missing ignore``, which then reads it."""
    names = list(people.model.names)
    trial = tmp_path / "lacks_one.c3d"
    write_c3d(trial, people.marker_arrays[:30, 1:], markers=names[1:])
    assert main(["evaluate", str(models["skops"]), str(trial)]) == 1
    err = capsys.readouterr().err
    assert "pass --on-missing ignore" in err and "on_missing=" not in err
    assert main(["evaluate", str(models["skops"]), str(trial), "--on-missing", "ignore"]) == 0

"""Command line: ``sklearn-mocap train | label | evaluate | demo`` (also ``python -m sklearn_mocap``).

* ``train TRIALS... -o model.skops``: fit a :class:`~sklearn_mocap.MarkerLabeler`
  on labeled C3D, TRC or CSV/TSV trials and save it (:func:`~sklearn_mocap.io.save_model`:
  a ``.skops`` file, which loads without running code, or a ``.joblib`` pickle); a folder
  stands for every trial under it, the static trials with the walks (a session folder
  ``<subject>/<Static|Straight|Turn>/*.c3d``: the poses the lab will label);
* ``label model.skops IN.c3d -o OUT.c3d``: label the raw cloud of every frame
  of a capture (its labels, if any, are discarded) and write C3D, TRC or CSV
  by the output's extension; a C3D from a C3D is the input file with only the
  labels changed (:func:`~sklearn_mocap.io.write_labeled_c3d`: analogs, events,
  model outputs and the lab's names kept; ``--rename-unlabeled``), and all three
  number frames as the input does; the output may not be the input file unless
  ``--overwrite`` is given;
* ``evaluate model.skops TRIALS...``: the per-marker FA / FO / recall table
  on labeled trials, on their raw clouds or with simulated occlusions and ghosts;
* ``demo``: the README's main job, on built-in synthetic people (no files needed).

The completion pass searches the frames it gives up at its node budget once
more with forward checking, on by default in a model ``train`` saves:
``--no-forward-fallback`` (``train``, ``label``, ``evaluate``) turns it off,
``--forward-fallback`` turns it on for ``label`` and ``evaluate`` with a model
saved before it was the default. On raw clouds of people not trained on it
labels more markers (see :ref:`design_decisions`). ``--completion-mode`` (``label``,
``evaluate``) sets how the pass meets the ensemble's labels (see
``completion_mode`` of :class:`~sklearn_mocap.MarkerLabeler`): ``alone``,
the pass's own labels (a model's default from ``train`` now), ``merge``,
its labels joined with the ensemble's by the labeling matrix, or ``fixed``,
what a model saved before that option existed does unless told.
``--no-relaxed-search`` (``label``, ``evaluate``) turns off the pass's
second search of the markers it leaves open, with every interval
3 % wider and one check allowed to miss by a tenth of its width
(``relaxed_margin``, ``relaxed_outlier_margin`` of
:class:`~sklearn_mocap.solver.CompletionSolver`; on in a model ``train`` saves):
fewer labels.
``--relaxed-search`` turns it on for a model saved before it existed.
``--target-hit-rate`` (``label``, ``evaluate``) sets the model's
``target_hit_rate`` for this labeling: how clearly the completion pass
must win a tie (:func:`~sklearn_mocap.labeler.tie_break_scale`; its
partial solvers were chosen when ``train`` ran). Higher: fewer labels,
fewer wrong ones.

A ``.joblib`` model file is code: loading it runs whatever it holds, so use
one only from someone you trust (``.skops`` files load without running code).

``train``, ``label`` and ``evaluate`` print what they are doing as they go
(the fit's stages, labeling every 128 frames); ``--n-jobs`` defaults to the
machine's cores (results do not depend on it). ``label`` prints how often each
marker was labeled, with a warning for a marker labeled in far fewer frames than
the training frames held it (:func:`~sklearn_mocap.sanity.marker_label_rates`).

Errors (a missing or unreadable file, a model and a file with other markers,
an output folder that does not exist or cannot be written, checked before any
fit or labeling) print one line and exit with status 1; files are written
atomically and read back before they replace anything, so a failed run
leaves nothing half written.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
import warnings
from pathlib import Path

import numpy as np
from joblib import cpu_count

# The package's __init__ imports the labeler already: this adds nothing to start-up.
from .labeler import _COMPLETION_MODES
from .sanity import LabelRateWarning

#: Extensions the commands read and write.
_READABLE = (".c3d", ".trc", ".csv", ".tsv")

_FORWARD_FALLBACK_HELP = (
    "search the frames the completion pass gives up at its node budget again with forward checking "
    "(CompletionSolver(forward_fallback=...)): more labels on raw clouds, at some speed; on by default for a "
    "model trained now; for label and evaluate it sets the saved model's pass without refitting "
    "(default: as saved)"
)
_LABEL_TARGET_HELP = ("the model's target hit rate for this labeling (default: the one it was trained with): how "
                      "clearly the completion pass must win a tie; higher, fewer and surer labels")
_RELAXED_SEARCH_HELP = (
    "search the markers the completion pass leaves open once more, with every interval 3 %% wider and one "
    "check allowed to miss by a tenth of its width (CompletionSolver(relaxed_margin=..., "
    "relaxed_outlier_margin=...)): more labels on new people; on in a model "
    "trained now; sets the saved model's pass without refitting (default: as saved)"
)
_COMPLETION_MODE_HELP = (
    "how the completion pass meets the ensemble's labels (MarkerLabeler(completion_mode=...)): alone = its "
    "own labels are the answer (the default of a model trained now), merge = it labels every frame on its own "
    "and labels contradicting the ensemble's are left unlabeled, fixed = it keeps the ensemble's labels and "
    "labels around them (default: as saved)"
)


_MODEL_SAFETY = (
    "A model file saved as .skops loads without running code. A .joblib (pickle) model file is code: "
    "loading it runs whatever it holds, so label or evaluate with one only if it comes from someone you trust."
)
_OUTPUT_MODEL_HELP = (
    "model file to write: NAME.skops (the format to use: it loads without running code) or NAME.joblib "
    "(a pickle, which runs code when loaded)"
)
_MODEL_HELP = (
    "model file from 'train': .skops, or .joblib, which runs code when loaded (use one only from someone you trust)"
)
_ON_MISSING_HELP = (
    "a trial that lacks a marker of the model entirely: raise = stop with an error (default), ignore = read it "
    "with that marker absent in every frame"
)
#: The default of --n-jobs: the cores this process may use.
_N_CORES = cpu_count()
_N_JOBS_HELP = (f"parallel jobs (default: the machine's cores, {_N_CORES} here); the results do not depend on it")
_TRIALS_HELP = (
    "labeled C3D, TRC, CSV or TSV files, or folders: a folder stands for every such file under it, static trials "
    "and walks alike (a session folder <subject>/<Static|Straight|Turn>/*.c3d)"
)
_SUBJECT_HELP = "with several subjects in one C3D file (labels Name:LASI), the one whose markers to read"

#: How the error messages of sklearn_mocap.io spell their Python options on the command line.
_CLI_SPELLING = {
    "on_missing='ignore'": "pass --on-missing ignore",
    "subject=": "pass --subject NAME",
    "overwrite=True": "pass --overwrite",
    "n_frames=": None,
    "allow_pickle=True": None,
}


def _read_trial(path, markers, on_missing="raise", subject=None, discard_labels=False):
    """Frames and labels of one trial, by extension; ``(frames, labels, capture or None)``.

    ``discard_labels`` reads a table whatever its labels name (``label``
    discards them): its labels come back all ``-1``.
    """
    from .io import read_c3d, read_trc
    from .io._table import _from_table, _read_table_file
    from .markers import get_marker_model

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such file")
    suffix = path.suffix.lower()
    if subject is not None and suffix != ".c3d":
        raise ValueError(f"{path}: --subject applies to C3D files only")
    if suffix == ".c3d":
        capture = read_c3d(path, markers=markers, on_missing=on_missing, subject=subject)
    elif suffix == ".trc":
        capture = read_trc(path, markers=markers, on_missing=on_missing)
    elif suffix in (".csv", ".tsv") or path.name.lower().endswith((".csv.gz", ".tsv.gz")):
        table, path = _read_table_file(path)
        if discard_labels:
            table = table.drop(columns=["label"], errors="ignore").assign(label_index=-1)
        frames, labels = _from_table(table, get_marker_model(markers), None, source=path)
        return frames, labels, None
    else:
        raise ValueError(f"{path}: unknown file type {suffix!r}; expected one of {', '.join(_READABLE)}")
    return capture.frames, capture.labels, capture


def _expand_trials(paths):
    """``paths`` with every folder replaced by the trial files under it (sorted), static trials included."""
    trials = []
    for path in map(Path, paths):
        if not path.is_dir():
            trials.append(path)
            continue
        found = sorted(p for p in path.rglob("*") if p.is_file() and p.name.lower().endswith(
            (*_READABLE, ".csv.gz", ".tsv.gz")))
        if not found:
            raise FileNotFoundError(f"{path}: a folder without any trial ({', '.join(_READABLE)} files)")
        trials += found
    return trials


def _people(paths, group_by):
    """The person of every trial: its file, or the first folder below the trials' common folder."""
    if group_by == "file":
        return [str(p) for p in paths]
    resolved = [Path(p).resolve() for p in paths]
    common = Path(os.path.commonpath([str(p.parent) for p in resolved]))
    people = []
    for p in resolved:
        parts = p.relative_to(common).parts
        people.append(parts[0] if len(parts) > 1 else p.stem)
    return people


def _load_labeler(path, forward_fallback=None, completion_mode=None, relaxed_search=None, target_hit_rate=None):
    """The fitted labeler saved at ``path``, with its labeling-time settings changed where they are not ``None``.

    ``forward_fallback`` sets its completion pass's fallback,
    ``completion_mode`` the labeler's ``completion_mode``,
    ``relaxed_search`` whether the pass runs its relaxed search (on: the
    model's own margins, or the labeler's defaults for a model without them),
    ``target_hit_rate`` the labeler's (read when labeling by the pass's tie breaks).
    """
    from .io import load_model
    from .labeler import _COMPLETION_RELAXED_MARGIN, _COMPLETION_RELAXED_OUTLIER_MARGIN, MarkerLabeler

    path = Path(path)
    # The command loads joblib models too: its help says that they are code.
    labeler = load_model(path, allow_pickle=True)
    if not isinstance(labeler, MarkerLabeler) or not hasattr(labeler, "model_"):
        raise ValueError(f"{path}: not a fitted MarkerLabeler (saved by 'sklearn-mocap train')")
    for flag, wanted in (("--forward-fallback", forward_fallback), ("--relaxed-search", relaxed_search)):
        if wanted and labeler.completion_ is None:
            raise ValueError(f"{path}: {flag} needs a model trained with the completion pass")
    # Labeling-time settings of the completion solver: nothing of the fit changes.
    if forward_fallback is not None and labeler.completion_ is not None:
        labeler.completion_.set_params(forward_fallback=forward_fallback)
    if relaxed_search is not None and labeler.completion_ is not None:
        solver = labeler.completion_
        margin, outlier = None, None
        if relaxed_search:
            margin = solver.relaxed_margin or _COMPLETION_RELAXED_MARGIN
            outlier = solver.relaxed_outlier_margin or _COMPLETION_RELAXED_OUTLIER_MARGIN
        solver.set_params(relaxed_margin=margin, relaxed_outlier_margin=outlier)
    if completion_mode is not None:
        labeler.set_params(completion_mode=completion_mode)
    if target_hit_rate is not None:
        if not 0 <= target_hit_rate <= 1:
            raise ValueError(f"--target-hit-rate must be between 0 and 1; got {target_hit_rate}")
        labeler.set_params(target_hit_rate=target_hit_rate)
    return labeler


def _train(args) -> int:
    from .io import save_model
    from .io._capture import _check_output_path
    from .labeler import MarkerLabeler, _default_completion_solver
    from .markers import get_marker_model

    # Before the fit: a fit lost to an output that cannot be written costs minutes.
    trials = _expand_trials(args.trials)
    out = _check_output_path(args.output, inputs=trials, overwrite=None)
    markers = args.markers.split(",") if args.markers else "helen-hayes"
    model = get_marker_model(markers)
    frames, labels, groups = [], [], []
    people = _people(trials, args.group_by)
    for path, person in zip(trials, people):
        f, lab, _ = _read_trial(path, model, args.on_missing, args.subject)
        frames += f
        labels += lab
        groups += [person] * len(f)
        print(f"read {path}: {len(f)} frames (person {person})", flush=True)
    print(f"Fitting on {len(frames)} frames of {len(set(people))} people, {model.n_markers} markers, "
          f"{args.n_jobs} jobs ...", flush=True)
    strategy = args.strategy
    if args.max_candidates is not None:
        if strategy != "greedy-bottom-up":
            raise ValueError("--max-candidates applies to --strategy greedy-bottom-up only")
        from .ensemble import GreedyBottomUp

        strategy = GreedyBottomUp(max_candidates=args.max_candidates)
    completion_solver = None
    if args.forward_fallback is not None:
        if args.no_completion and args.forward_fallback:
            raise ValueError("--forward-fallback needs the completion pass (drop --no-completion)")
        completion_solver = _default_completion_solver(
            model.n_markers, args.occlusions, forward_fallback=args.forward_fallback
        )
    labeler = MarkerLabeler(
        markers=model,
        vertical_axis=None,
        target_hit_rate=args.target_hit_rate,
        strategy=strategy,
        complete=not args.no_completion,
        n_occlusions=args.occlusions,
        max_solver_size=args.max_solver_size,
        completion_solver=completion_solver,
        random_state=args.seed,
        n_jobs=args.n_jobs,
        verbose=1,
    )
    labeler.fit(frames, labels, groups=groups if len(set(people)) > 1 else None)
    # Saved silent, as an estimator is by default: label and evaluate print their own progress.
    save_model(labeler.set_params(verbose=0), out)
    fallback = labeler.completion_ is not None and labeler.completion_.forward_fallback
    print(f"Saved the labeler ({len(labeler.ensemble_.solvers_)} partial solvers"
          f"{', completion on' if labeler.completion_ is not None else ''}"
          f"{' with the forward-checking fallback' if fallback else ''}) to {out} "
          f"in {labeler.fit_seconds_:.0f} s.")
    return 0


def _label(args) -> int:
    from .frames import frames_to_markers
    from .io import write_c3d, write_labeled_c3d, write_table, write_trc
    from .io._capture import _check_output_path

    labeler = _load_labeler(args.model, args.forward_fallback, args.completion_mode, args.relaxed_search,
                            args.target_hit_rate)
    labeler.set_params(n_jobs=args.n_jobs, verbose=1)
    model = labeler.model_
    out = Path(args.output)
    suffix = out.suffix.lower()
    if suffix not in (".c3d", ".trc", ".csv", ".tsv"):
        raise ValueError(f"{out}: unknown output type {suffix!r}; expected .c3d, .trc, .csv or .tsv")
    if not Path(args.input).is_file():
        raise FileNotFoundError(f"{args.input}: no such file")
    # Before the labeling: the folder is writable, and the output is not the input.
    _check_output_path(out, inputs=[args.input], overwrite=args.overwrite)
    frames, _, capture = _read_trial(args.input, model, "ignore", args.subject, discard_labels=True)
    tic = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", LabelRateWarning)
        labels = labeler.predict(frames)
    seconds = time.perf_counter() - tic
    rate = capture.rate if capture is not None else None
    first = capture.first_frame if capture is not None else None
    notes = []
    if suffix == ".c3d" and Path(args.input).suffix.lower() == ".c3d":
        # The input file back with only the labels changed: analogs, events, model outputs kept.
        write_labeled_c3d(out, capture, labels, rename_unlabeled=args.rename_unlabeled,
                          subject=args.subject, overwrite=args.overwrite)
    elif suffix == ".c3d":
        write_c3d(out, frames, labels, markers=model, rate=rate, first_frame=first)
        at_origin = sum(int((f == 0).all(axis=1).sum()) for f in frames)
        if at_origin:
            notes.append(f"C3D readers take a point exactly at (0, 0, 0) for a missing one: {at_origin} such "
                         "point(s) written will read back as missing.")
    elif suffix == ".trc":
        arrays, unlabeled = frames_to_markers(frames, labels, model.n_markers)
        write_trc(out, arrays, markers=model, rate=rate, first_frame=first)
        dropped = sum(len(u) for u in unlabeled)
        if dropped:
            notes.append(f"a TRC file holds labeled markers only: {dropped} unlabeled point(s) not written "
                         "(write .c3d or .csv to keep them).")
    else:
        write_table(out, frames, labels, markers=model, first_frame=first)
    print(f"Labeled {len(frames)} frames ({sum(len(f) for f in frames)} points) of {args.input} "
          f"in {seconds:.1f} s; wrote {out}.")
    for note in notes:
        print(f"Note: {note}")
    _print_label_rates(labeler, frames, labels, caught)
    return 0


def _print_label_rates(labeler, frames, labels, caught):
    """Print how often each marker was labeled, then the warnings ``predict`` raised (``caught``), on stderr."""
    from .sanity import marker_label_rates

    rates = marker_label_rates(labeler, frames, labels, warn=False)
    print("Share of frames with each marker labeled (trained: of the training frames that held it):")
    for name, row in rates.iterrows():
        trained = "" if np.isnan(row["trained %"]) else f"  trained {row['trained %']:5.1f}%"
        print(f"  {name:<6} {row['labeled %']:5.1f}%{trained}{'  <- few labels' if row['flagged'] else ''}")
    for warning in caught:
        print(f"Warning: {warning.message}", file=sys.stderr)


def _evaluate(args) -> int:
    from .frames import frames_to_markers
    from .simulation import simulate_frames

    labeler = _load_labeler(args.model, args.forward_fallback, args.completion_mode, args.relaxed_search,
                            args.target_hit_rate)
    labeler.set_params(n_jobs=args.n_jobs, verbose=1)
    model = labeler.model_
    if not 0 <= args.occlusions < model.n_markers:
        raise ValueError(
            f"--occlusions {args.occlusions}: the model has {model.n_markers} markers, so from 0 to "
            f"{model.n_markers - 1} can be removed per frame"
        )
    if args.ghosts < 0:
        raise ValueError(f"--ghosts {args.ghosts}: the number of stray points must be >= 0")
    frames, truth = [], []
    trials = _expand_trials(args.trials)
    for path in trials:
        f, lab, _ = _read_trial(path, model, args.on_missing, args.subject)
        if args.occlusions or args.ghosts:
            arrays, _ = frames_to_markers(f, lab, model.n_markers)
            f, lab = simulate_frames(
                arrays, n_occlusions=args.occlusions, n_ghosts=args.ghosts, ghost_mode="volume",
                random_state=args.seed,
            )
        frames += list(f)
        truth += list(lab)
    if not frames:
        raise ValueError(f"nothing to evaluate: {', '.join(map(str, trials))} hold no frame")
    what = (f"{args.occlusions} simulated occlusions and {args.ghosts} ghosts per frame"
            if args.occlusions or args.ghosts else "raw clouds")
    _label_and_report(labeler, frames, truth, f"{len(frames)} frames of {len(trials)} trials ({what})")
    return 0


def _label_and_report(labeler, frames, truth, what):
    """Label ``frames``, then print the per-marker table and one line of totals with the speed."""
    from .metrics import false_assignment_rate, false_occlusion_rate, labeling_report, present_recall

    names = labeler.model_.names
    tic = time.perf_counter()
    labels = labeler.predict(frames)
    seconds = time.perf_counter() - tic
    report = labeling_report(truth, labels, names)
    print(report[["FA #", "FA %", "FO #", "FO %", "recall %"]].round(3).to_string())
    # No marker present in any frame: there is no recall to speak of (not 100 %).
    recall = present_recall(truth, labels, zero_division=np.nan)
    print(
        f"\n{what}: FA {false_assignment_rate(truth, labels):.3%}, "
        f"FO {false_occlusion_rate(truth, labels, len(names)):.2%}, "
        f"recall {'n/a (no marker present)' if np.isnan(recall) else f'{recall:.2%}'}; "
        f"{len(frames) / max(seconds, 1e-9):,.0f} frames/s."
    )


def _demo(args) -> int:
    from ._warmup import start_kernel_warmup
    from .datasets import make_synthetic_gait
    from .ensemble import GreedyBottomUp
    from .labeler import MarkerLabeler, _default_completion_solver
    from .simulation import simulate_frames

    people = make_synthetic_gait(n_people=args.people, n_frames_per_person=args.frames, random_state=args.seed)
    groups = np.asarray(people.groups)
    held_out = np.isin(groups, people.subjects[-args.held_out :])
    print(
        f"Synthetic gait: {args.people} people, {len(groups)} frames; fitting on "
        f"{args.people - args.held_out} people, labeling {args.held_out} others."
    )
    # The synthetic people already draw where the thigh and tibia markers sit
    # (0.2-0.4 of the femur above the knee, per person), so the placement
    # augmentation that real captures need adds nothing here but fitting time
    # (benchmarks/bench_demo.py times the demo).
    completion_solver = _default_completion_solver(
        people.model.n_markers, args.occlusions, placement_augmentation=None
    )
    # Search limits (--max-candidates 10, --target-hit-rate 0.999): on these people more
    # candidates at a lower target kept many partial solvers, whose disagreements with the
    # completion pass left markers unlabeled (see docs/user_guide/design_decisions.rst).
    labeler = MarkerLabeler(
        strategy=GreedyBottomUp(max_candidates=args.max_candidates),
        target_hit_rate=args.target_hit_rate,
        n_occlusions=args.occlusions,
        max_solver_size=args.max_solver_size,
        completion_solver=completion_solver,
        random_state=args.seed,
        verbose=1,
    )
    train = np.flatnonzero(~held_out)
    # A second process compiles the completion pass's kernels while this one
    # compiles and runs the ensemble search (a fresh install compiles for longer than it fits).
    warmup = start_kernel_warmup(args.occlusions)
    try:
        labeler.fit([people.frames[i] for i in train], [people.labels[i] for i in train], groups=groups[train])
    finally:
        if warmup.poll() is None:
            warmup.kill()
        warmup.wait()
    sizes = sorted(len(s.subset_) for s in labeler.ensemble_.solvers_)
    print(f"Fitted {len(sizes)} partial solvers (sizes {sizes}) and the completion solver "
          f"in {labeler.fit_seconds_:.0f} s.")

    frames, truth = simulate_frames(
        people.marker_arrays[held_out], n_occlusions=args.occlusions, n_ghosts=args.ghosts,
        ghost_mode="volume", rigid_motion=True, random_state=args.seed,
    )
    # Compile before timing, on frames of the training people: ten frames of one new person
    # are too few to say much of a body's size, and the capture checks would judge them.
    labeler.predict([people.frames[i] for i in train[:10]])
    _label_and_report(
        labeler, frames, truth,
        f"{len(frames)} held-out frames, {args.occlusions} occlusions and {args.ghosts} ghosts each",
    )
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="sklearn-mocap",
        description="Label optical motion-capture point clouds from geometry alone.",
        epilog=_MODEL_SAFETY,
    )
    sub = parser.add_subparsers(dest="command", required=True)

    train = sub.add_parser("train", help="fit a labeler on labeled trials and save it", epilog=_MODEL_SAFETY)
    train.add_argument("trials", nargs="+", help=_TRIALS_HELP)
    train.add_argument("-o", "--output", required=True, help=_OUTPUT_MODEL_HELP)
    train.add_argument("--markers", help="comma-separated marker names (default: the Helen Hayes set)")
    train.add_argument("--target-hit-rate", type=float, default=0.9999, help="default 0.9999")
    train.add_argument("--strategy", default="greedy-bottom-up",
                       choices=["greedy-bottom-up", "greedy-top-down", "genetic"])
    train.add_argument("--occlusions", type=int, default=4, help="occlusions simulated in fitting (default 4)")
    train.add_argument("--max-solver-size", type=int, default=6, help="largest partial solver (default 6)")
    train.add_argument("--max-candidates", type=int, default=None,
                       help="candidate subsets the greedy bottom-up search keeps per size (default: its own)")
    train.add_argument("--no-completion", action="store_true", help="the paper's ensemble only")
    train.add_argument("--forward-fallback", action=argparse.BooleanOptionalAction, help=_FORWARD_FALLBACK_HELP)
    train.add_argument("--group-by", choices=["folder", "file"], default="folder",
                       help="person of a trial: its first folder below the trials' common folder (default) "
                            "or the file itself")
    train.add_argument("--on-missing", choices=["raise", "ignore"], default="raise", help=_ON_MISSING_HELP)
    train.add_argument("--subject", help=_SUBJECT_HELP)
    train.add_argument("--n-jobs", type=int, default=_N_CORES, help=_N_JOBS_HELP)
    train.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    train.set_defaults(run=_train)

    label = sub.add_parser("label", help="label every frame of a capture and write it", epilog=_MODEL_SAFETY)
    label.add_argument("model", help=_MODEL_HELP)
    label.add_argument("input", help="capture to label (C3D, TRC, CSV or TSV); its labels are discarded")
    label.add_argument("-o", "--output", required=True, help="labeled file: .c3d, .trc, .csv or .tsv")
    label.add_argument("--overwrite", action="store_true",
                       help="allow the output to be the input file (by any name): it is replaced, atomically, "
                            "and what it held beyond the labeled points (analogs, events, other labels) is lost")
    label.add_argument("--subject", help=_SUBJECT_HELP)
    label.add_argument("--forward-fallback", action=argparse.BooleanOptionalAction, help=_FORWARD_FALLBACK_HELP)
    label.add_argument("--completion-mode", choices=_COMPLETION_MODES, help=_COMPLETION_MODE_HELP)
    label.add_argument("--relaxed-search", action=argparse.BooleanOptionalAction, help=_RELAXED_SEARCH_HELP)
    label.add_argument("--target-hit-rate", type=float, help=_LABEL_TARGET_HELP)
    label.add_argument("--rename-unlabeled", action="store_true",
                       help="C3D from a C3D: name the points that no model marker labels *N, not by the "
                            "lab's names of markers outside the model (LFHD, C7)")
    label.add_argument("--n-jobs", type=int, default=_N_CORES, help=_N_JOBS_HELP)
    label.set_defaults(run=_label)

    evaluate = sub.add_parser("evaluate", help="per-marker FA / FO / recall on labeled trials", epilog=_MODEL_SAFETY)
    evaluate.add_argument("model", help=_MODEL_HELP)
    evaluate.add_argument("trials", nargs="+", help=_TRIALS_HELP)
    evaluate.add_argument("--occlusions", type=int, default=0,
                          help="markers removed per frame (default 0: the raw clouds as recorded)")
    evaluate.add_argument("--ghosts", type=int, default=0, help="stray points added per frame (default 0)")
    evaluate.add_argument("--seed", type=int, default=0, help="random seed of the simulation (default 0)")
    evaluate.add_argument("--on-missing", choices=["raise", "ignore"], default="raise", help=_ON_MISSING_HELP)
    evaluate.add_argument("--subject", help=_SUBJECT_HELP)
    evaluate.add_argument("--forward-fallback", action=argparse.BooleanOptionalAction, help=_FORWARD_FALLBACK_HELP)
    evaluate.add_argument("--completion-mode", choices=_COMPLETION_MODES, help=_COMPLETION_MODE_HELP)
    evaluate.add_argument("--relaxed-search", action=argparse.BooleanOptionalAction, help=_RELAXED_SEARCH_HELP)
    evaluate.add_argument("--target-hit-rate", type=float, help=_LABEL_TARGET_HELP)
    evaluate.add_argument("--n-jobs", type=int, default=_N_CORES, help=_N_JOBS_HELP)
    evaluate.set_defaults(run=_evaluate)

    demo = sub.add_parser("demo", help="fit on synthetic people, label held-out ones, print the table")
    demo.add_argument("--people", type=int, default=8, help="synthetic people (default 8)")
    demo.add_argument("--held-out", type=int, default=2, help="people never seen in fitting (default 2)")
    demo.add_argument("--frames", type=int, default=250, help="frames per person (default 250)")
    demo.add_argument("--occlusions", type=int, default=2, help="markers removed per frame (default 2)")
    demo.add_argument("--ghosts", type=int, default=1, help="ghost points added per frame (default 1)")
    demo.add_argument("--target-hit-rate", type=float, default=0.999, help="solver target hit rate (default 0.999)")
    demo.add_argument("--max-solver-size", type=int, default=6, help="largest partial solver (default 6)")
    demo.add_argument("--max-candidates", type=int, default=10, help="search frontier per level (default 10)")
    demo.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    demo.set_defaults(run=_demo)
    return parser


def main(argv=None) -> int:
    """Entry point of the ``sklearn-mocap`` command."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "held_out", 1) >= getattr(args, "people", 2):
        parser.error("--held-out must be smaller than --people")
    from .io._capture import _spelling

    try:
        with _spelling(_CLI_SPELLING):
            return args.run(args)
    except (ValueError, OSError, KeyError) as exc:
        print(f"sklearn-mocap: error: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

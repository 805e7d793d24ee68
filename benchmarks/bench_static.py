"""Static trials of held-out people, labeled by a model trained with and without static trials (issue 34).

    python benchmarks/bench_static.py                      # 3 folds, every 12th training frame
    python benchmarks/bench_static.py --quick              # 2 folds, every 16th frame, 100 walking frames

Every gait session starts with a static standing trial, a pose the walks do
not hold. On gait-mcgill (12 people, one static, one straight and one turning
walk each), people are split into folds by person (``GroupKFold``). On each
fold two default ``MarkerLabeler(random_state=0)`` are fitted on the training
people, each given the training frames' model markers and, labeled -1, their
other recorded points (hard negatives, as ``sklearn-mocap train`` gives them):

- ``walks``: the walking trials only (what ``load_gait`` loaded by default
  before static trials joined it);
- ``walks+static``: the walking and the static trials.

Both then label the held-out people's raw clouds as recorded (points shuffled):
every frame of their static trials (``static``) and a sample of their walking
frames (``walks``), so that adding static trials is seen not to cost the walks.
The report also gives, per model and condition, the markers the per-marker
label-rate check of :func:`sklearn_mocap.sanity.marker_label_rates` flags, and
how many held-out people's static trials set off its
:class:`~sklearn_mocap.sanity.LabelRateWarning`.

Writes ``results/static.md`` and ``results/static.csv``. Each training set is
subsampled to every ``--train-step``-th frame of every trial (at 100 Hz
consecutive frames are near copies; a full fit per fold and model costs much
more on a shared machine). The probable mislabel ``HC040A/Straight/HC040A14``
is left out of training and kept in the test frames.
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from datetime import datetime
from pathlib import Path

import numpy as np
import pandas as pd
from sklearn.model_selection import GroupKFold
from threadpoolctl import threadpool_limits

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from common import labeling_rates, load_average, markdown_table, report_head  # noqa: E402
from fitted import fitted_labeler, training_clutter  # noqa: E402
from frozen import MISLABELED_TRIAL  # noqa: E402

from sklearn_mocap.datasets import load_gait  # noqa: E402
from sklearn_mocap.sanity import LabelRateWarning, marker_label_rates  # noqa: E402
from sklearn_mocap.utils import numba_threads  # noqa: E402

#: model -> the trial types it is trained on
MODELS = {"walks": ("Straight", "Turn"), "walks+static": ("Static", "Straight", "Turn")}
#: condition -> the trial types of the held-out people's raw clouds it labels
CONDITIONS = {"static": ("Static",), "walks": ("Straight", "Turn")}
N_MARKERS = 15
RESULTS = HERE / "results"


def training_rows(data, train_people, trial_types, step, static_step):
    """Every ``step``-th frame (``static_step``-th of a static trial) of every chosen trial of the training people.

    The probable mislabel is left out.
    """
    rows = []
    for trial in data.trial_names:
        subject, trial_type, _ = trial.split("/")
        if subject in train_people and trial_type in trial_types and trial != MISLABELED_TRIAL:
            every = static_step if trial_type == "Static" else step
            rows.append(np.flatnonzero(np.asarray(data.trials) == trial)[::every])
    return np.concatenate(rows)


def test_rows(data, test_people, trial_types, n_frames, seed):
    """The held-out people's frames of ``trial_types``: all of them, or a sample of ``n_frames``."""
    rows = np.flatnonzero(np.isin(data.groups, list(test_people)) & np.isin(data.trial_types, list(trial_types)))
    if n_frames is not None and len(rows) > n_frames:
        rows = np.sort(np.random.default_rng(seed).choice(rows, n_frames, replace=False))
    return rows


def shuffled(data, rows, seed):
    """The raw clouds of ``rows`` with their points shuffled (the file's order gives labels away), and their labels."""
    rng = np.random.default_rng(seed)
    frames, labels = [], []
    for i in rows:
        order = rng.permutation(len(data.frames[i]))
        frames.append(np.ascontiguousarray(data.frames[i][order], dtype=np.float64))
        labels.append(np.asarray(data.labels[i])[order].astype(np.int64))
    return frames, labels


def label_condition(labeler, data, rows, seed):
    """Rates of one model on one condition, pooled and per person, and the label-rate check's verdicts."""
    frames, truth = shuffled(data, rows, seed)
    groups = np.asarray(data.groups)[rows]
    with threadpool_limits(1), numba_threads(1):
        tic = time.process_time()
        predicted = labeler.predict(frames)
        cpu = time.process_time() - tic
    pooled = labeling_rates(truth, predicted, N_MARKERS)
    per_person, flagged, warned = [], set(), 0
    for person in np.unique(groups):
        idx = np.flatnonzero(groups == person)
        person_truth = [truth[k] for k in idx]
        person_pred = [predicted[k] for k in idx]
        rates = labeling_rates(person_truth, person_pred, N_MARKERS)
        per_person.append({"person": person, "frames": len(idx), **rates})
        # One trial's check, as `label` runs it on a file: per person and trial type here.
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", LabelRateWarning)
            report = marker_label_rates(labeler, [frames[k] for k in idx], person_pred)
        warned += any(issubclass(w.category, LabelRateWarning) for w in caught)
        flagged.update(report.index[report["flagged"]])
    return pooled, per_person, sorted(flagged), warned, cpu, len(frames)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--folds", type=int, default=3, help="GroupKFold folds by person (default 3)")
    parser.add_argument("--train-step", type=int, default=12, help="fit on every n-th frame of a trial (default 12)")
    parser.add_argument("--static-step", type=int, default=None,
                        help="fit on every n-th frame of a static trial (default: --train-step)")
    parser.add_argument("--folds-run", type=int, nargs="+", default=None, help="run these folds only (default all)")
    parser.add_argument("--walk-frames", type=int, default=300,
                        help="walking frames sampled per fold for the walks condition (default 300)")
    parser.add_argument("--n-jobs", type=int, default=1, help="jobs of a fit (default 1; results do not depend on it)")
    parser.add_argument("--max-solutions", type=int, default=None,
                        help="best labelings the completion pass keeps per frame when labeling (default: the "
                             "labeler's own); set after the fit, which it does not change")
    parser.add_argument("--quick", action="store_true", help="2 folds, every 16th frame, 100 walking frames")
    parser.add_argument("--output", default=str(RESULTS / "static"), help="results path without extension")
    args = parser.parse_args(argv)
    if args.quick:
        args.folds, args.train_step, args.walk_frames = 2, 16, 100
    if args.static_step is None:
        args.static_step = args.train_step
    started, load_before, tic = datetime.now(), load_average(), time.perf_counter()
    data = load_gait(trial_types=("Static", "Straight", "Turn"))
    people = np.asarray(data.subjects)
    rows_out, person_rows, fits = [], [], []
    for fold, (train_idx, test_idx) in enumerate(GroupKFold(n_splits=args.folds).split(people, groups=people)):
        if args.folds_run is not None and fold not in args.folds_run:
            continue
        train_people, test_people = set(people[train_idx]), set(people[test_idx])
        print(f"fold {fold}: test {sorted(test_people)}", flush=True)
        for model_name, types in MODELS.items():
            rows = training_rows(data, train_people, types, args.train_step, args.static_step)
            labeler = fitted_labeler(
                data.marker_arrays[rows], np.asarray(data.groups)[rows], clutter=training_clutter(data, rows),
                n_jobs=args.n_jobs, random_state=0,
            )
            fits.append({"fold": fold, "model": model_name, "train frames": len(rows),
                         "fit s": labeler.fit_seconds_, "fit n_jobs": getattr(labeler, "fit_n_jobs_", None)})
            print(f"  {model_name}: {len(rows)} training frames, fit {labeler.fit_seconds_:.0f} s", flush=True)
            labeler.set_params(n_jobs=1)
            if args.max_solutions is not None:
                # Read by the search at predict time only: the fitted labeler is otherwise the same.
                labeler.completion_.set_params(max_solutions=args.max_solutions)
            for condition, test_types in CONDITIONS.items():
                n = None if condition == "static" else args.walk_frames
                rows_test = test_rows(data, test_people, test_types, n, seed=fold)
                pooled, per_person, flagged, warned, cpu, n_frames = label_condition(labeler, data, rows_test, fold)
                rows_out.append({"fold": fold, "model": model_name, "condition": condition, "frames": n_frames,
                                 **pooled, "flagged markers": " ".join(flagged) or "-",
                                 "people warned": f"{warned}/{len(test_people)}", "label CPU s": cpu})
                person_rows += [{"fold": fold, "model": model_name, "condition": condition, **r} for r in per_person]
                print(f"    {condition}: FA {pooled['FA %']:.2f} recall {pooled['recall %']:.2f} "
                      f"flagged {flagged} warned {warned}", flush=True)
    write_report(args, argv, started, load_before, time.perf_counter() - tic, rows_out, person_rows, fits)


def write_report(args, argv, started, load_before, seconds, rows, person_rows, fits):
    scores = pd.DataFrame(rows)
    persons = pd.DataFrame(person_rows)
    out = Path(args.output)
    out.parent.mkdir(parents=True, exist_ok=True)
    scores.to_csv(out.with_suffix(".csv"), index=False)
    persons.to_csv(out.with_name(out.name + ".people.csv"), index=False)
    pooled = []
    for (model, condition), part in persons.groupby(["model", "condition"], sort=False):
        # Pooled over folds, weighted by frames (each fold's rates are over its own frames).
        w = part["frames"].to_numpy(float)
        pooled.append({"model": model, "condition": condition, "frames": int(w.sum()),
                       **{k: float(np.average(part[k], weights=w)) for k in ("FA %", "recall %")},
                       "lowest person recall %": float(part["recall %"].min())})
    command = " ".join(["python", "benchmarks/bench_static.py", *(sys.argv[1:] if argv is None else argv)])
    lines = [
        *report_head("Static trials of held-out people (issue 34)", started, load_before, seconds, command),
        f"- gait-mcgill, `GroupKFold({args.folds})` by person; two default `MarkerLabeler(random_state=0)` per "
        "fold, fitted on the training people's model markers and their other recorded points (labeled -1): "
        "`walks` on the Straight and Turn trials, `walks+static` on those and the Static trials. "
        f"Every {args.train_step}th frame of every training walk, every {args.static_step}th of a static trial; "
        f"folds {'all' if args.folds_run is None else args.folds_run}; `HC040A/Straight/HC040A14` left out of training.",
        f"- Test: the held-out people's raw clouds as recorded, points shuffled: `static`, every frame of their "
        f"static trials; `walks`, {args.walk_frames} frames sampled per fold from their walking trials (seed = fold).",
        "- FA = wrong labels / labels given; recall = present markers labeled right / present markers (pooled "
        "over folds weighted by frames; `lowest person recall %`: the held-out person labeled worst).",
        "- `flagged markers`: the markers `sanity.marker_label_rates` flags on some held-out person's trials of the "
        "condition; `people warned`: held-out people for whom it raised `LabelRateWarning`.",
        "- `label CPU s`: `predict` on one core, process time.",
        *([f"- Labeled with the completion pass keeping {args.max_solutions} best labelings per frame "
           "(`completion_.max_solutions`, set after the fit; its tie breaks decide only frames whose best "
           "labelings are all kept)."] if args.max_solutions is not None else []),
        "",
        "## Pooled over folds",
        "",
        markdown_table(pd.DataFrame(pooled)),
        "",
        "## Per fold",
        "",
        markdown_table(scores),
        "",
        "## Fits",
        "",
        markdown_table(pd.DataFrame(fits), digits=0),
        "",
        "## Per person",
        "",
        markdown_table(persons),
        "",
    ]
    out.with_suffix(".md").write_text("\n".join(lines))
    print(f"wrote {out.with_suffix('.md')}")


if __name__ == "__main__":
    main()

"""MarkerLabeler on the gait-mcgill captures: the protocol of issue 6, completion off and on.

GroupKFold(4) by person over the walking trials. Per fold, a default
``MarkerLabeler`` is fitted on the training people (the trial
HC040A/Straight/HC040A14, a known mislabel, left out of training), then
labels the held-out people's frames

* with ``--occlusions`` markers removed per frame (the paper's protocol),
  with the completion pass off (the ensemble alone) and on;
* as recorded: the raw cloud of every frame, with every physical point of the
  lab's marker set and the unlabeled fragments, and only the real gaps.

Reports FA, FO, recall (the share of present model markers labeled right)
and ghost rejection, the fit time, and frames/s on one core after the JIT
has compiled (numba and joblib limited to one thread). Also the fit time on
every walking frame of the 12 people (``--fit-all``).

    python benchmarks/bench_labeler.py

Results go to ``benchmarks/results/labeler.md`` and ``labeler.csv``.
"""

from __future__ import annotations

import argparse
import sys
import time
from datetime import date
from pathlib import Path

import numpy as np
import pandas as pd
from sklearn.model_selection import GroupKFold

sys.path.insert(0, str(Path(__file__).parent))
from bench_ensemble import BAD_TRIAL, cpu_model, markdown_table  # noqa: E402

from sklearn_mocap import MarkerLabeler  # noqa: E402
from sklearn_mocap.datasets import gait_mcgill_path, load_gait  # noqa: E402
from sklearn_mocap.metrics import (  # noqa: E402
    false_assignment_rate,
    false_occlusion_rate,
    ghost_rejection_rate,
    present_recall,
)
from sklearn_mocap.simulation import simulate_frames  # noqa: E402
from sklearn_mocap.utils import numba_threads  # noqa: E402


def rates(truth, labels, n_markers):
    return {
        "FA %": 100 * false_assignment_rate(truth, labels),
        "FO %": 100 * false_occlusion_rate(truth, labels, n_markers),
        "recall %": 100 * present_recall(truth, labels),
        "ghost rejection %": 100 * ghost_rejection_rate(truth, labels),
    }


def one_core_speed(labeler, frames, n_frames=500):
    """Frames/s on one core after a warm-up (numba compiled, caches filled)."""
    sample = frames[:n_frames]
    with numba_threads(1):
        single = labeler.set_params(n_jobs=1)
        single.predict(sample[:50])
        tic = time.perf_counter()
        single.predict(sample)
        return len(sample) / (time.perf_counter() - tic)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--occlusions", type=int, default=4)
    parser.add_argument("--folds", type=int, default=4)
    parser.add_argument("--test-frames", type=int, default=2500, help="held-out frames per fold and condition")
    parser.add_argument("--n-jobs", type=int, default=2)
    parser.add_argument("--fit-all", action="store_true", help="also time the fit on all walking frames")
    parser.add_argument("--output", type=Path, default=Path(__file__).parent / "results")
    args = parser.parse_args(argv)

    gait = load_gait(gait_mcgill_path(required=True))
    arrays, groups, trials = gait.marker_arrays, np.asarray(gait.groups), np.asarray(gait.trials)
    names = gait.marker_names
    n_markers = len(names)
    rng = np.random.RandomState(0)
    rows = []
    args.output.mkdir(parents=True, exist_ok=True)
    for fold, (train, test) in enumerate(GroupKFold(args.folds).split(arrays, groups=groups)):
        train = train[trials[train] != BAD_TRIAL]
        labeler = MarkerLabeler(random_state=fold, n_jobs=args.n_jobs, verbose=1)
        labeler.fit([gait.frames[i] for i in train], [gait.labels[i] for i in train], groups=groups[train])
        pick = np.sort(rng.choice(test, min(args.test_frames, test.size), replace=False))
        sim_frames, sim_truth = simulate_frames(arrays[pick], n_occlusions=args.occlusions, random_state=rng)
        raw_frames = [gait.frames[i] for i in pick]
        raw_truth = [gait.labels[i] for i in pick]
        people = " ".join(sorted(set(groups[test])))
        base = {"fold": fold, "held-out people": people, "test frames": len(pick), "fit s": labeler.fit_seconds_,
                "solvers": len(labeler.ensemble_.solvers_)}
        for condition, frames, truth in (
            (f"{args.occlusions} occlusions", sim_frames, sim_truth),
            ("raw clouds", raw_frames, raw_truth),
        ):
            for complete in (False, True):
                labeler.set_params(complete=complete, n_jobs=args.n_jobs)
                labels = labeler.predict(frames)
                speed = one_core_speed(labeler, frames)
                rows.append({**base, "condition": condition, "completion": "on" if complete else "off",
                             **rates(truth, labels, n_markers), "frames/s (1 core)": speed})
                print(pd.DataFrame([rows[-1]]).to_string(index=False), flush=True)
        pd.DataFrame(rows).to_csv(args.output / "labeler.csv", index=False)  # partial results survive a stop
    table = pd.DataFrame(rows)
    args.output.mkdir(parents=True, exist_ok=True)
    table.to_csv(args.output / "labeler.csv", index=False)
    summary = table.groupby(["condition", "completion"])[
        ["FA %", "FO %", "recall %", "ghost rejection %", "frames/s (1 core)", "fit s"]
    ].mean()
    fit_all = ""
    if args.fit_all:
        keep = trials != BAD_TRIAL
        idx = np.flatnonzero(keep)
        tic = time.perf_counter()
        MarkerLabeler(random_state=0, n_jobs=args.n_jobs).fit(
            [gait.frames[i] for i in idx], [gait.labels[i] for i in idx], groups=groups[idx]
        )
        fit_all = (f"\nFit on every walking frame of the 12 people ({idx.size} frames, n_jobs={args.n_jobs}): "
                   f"{time.perf_counter() - tic:.0f} s.\n")
    command = "python benchmarks/bench_labeler.py " + " ".join(argv if argv is not None else sys.argv[1:])
    text = f"""# MarkerLabeler on gait-mcgill

{date.today()}, {cpu_model()}, 2 cores; command: `{command.strip()}`

GroupKFold({args.folds}) by person over the walking trials; {BAD_TRIAL} left out of training;
{args.test_frames} held-out frames per fold sampled at random; the same frames labeled with
{args.occlusions} simulated occlusions (markers removed, points shuffled) and as recorded (raw clouds:
all physical points of the lab's set and unlabeled fragments, real gaps only). Completion off is the
paper's ensemble alone. Fit with n_jobs={args.n_jobs}; frames/s measured on one core after the JIT compiled.
Recall is the share of present model markers labeled right. Paper (Table 3): FA 0.02 %, FO 31.16 %.

## Mean over folds

{markdown_table(summary)}
{fit_all}
## Folds

{markdown_table(table, index=False)}
"""
    (args.output / "labeler.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()

"""Paper protocol (Table 2-3) for PartialSolverEnsembleSearch on the gait-mcgill captures.

GroupKFold by person over the walking trials: fit the ensemble search on the
training people, then label the held-out people's frames with ``--occlusions``
markers removed per frame (each frame used ``--repeats`` times with different
occlusions, so that the test set reaches the paper's 16,384 frames), and
report FA, FO and recall per marker and on average, with fit time and the
sizes of the partial solvers.

    python benchmarks/bench_ensemble.py --strategy greedy-bottom-up

Results go to ``benchmarks/results/ensemble-<strategy>.md`` (and ``.csv``).
The trial HC040A/Straight/HC040A14 (known mislabel, see the data README) is
left out of training; its frames stay in the test set.
"""

from __future__ import annotations

import argparse
import time
from datetime import date
from pathlib import Path

import numpy as np
import pandas as pd
from sklearn.model_selection import GroupKFold

from common import cpu_model, labeling_rates, markdown_table

from sklearn_mocap.datasets import gait_mcgill_path, load_gait
from sklearn_mocap.ensemble import GeneticSearch, GreedyBottomUp, GreedyTopDown, PartialSolverEnsembleSearch
from sklearn_mocap.metrics import labeling_report
from sklearn_mocap.simulation import simulate_frames

BAD_TRIAL = "HC040A/Straight/HC040A14"
PAPER = {"FA %": 0.02, "FO %": 31.16}


def make_strategy(name, budget):
    if name == "greedy-bottom-up":
        return GreedyBottomUp(max_candidates=budget)
    if name == "greedy-top-down":
        return GreedyTopDown(max_evaluations=budget * 6)
    return GeneticSearch(population_size=budget, n_generations=10)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--strategy", default="greedy-bottom-up", choices=["greedy-bottom-up", "greedy-top-down", "genetic"])
    parser.add_argument("--target-hit-rate", type=float, default=0.9999)
    parser.add_argument("--occlusions", type=int, default=4)
    parser.add_argument("--repeats", type=int, default=3, help="test copies of every held-out frame")
    parser.add_argument("--folds", type=int, default=4)
    parser.add_argument("--budget", type=int, default=60, help="frontier / population size of the strategy")
    parser.add_argument("--max-solver-size", type=int, default=7)
    parser.add_argument("--n-jobs", type=int, default=2)
    parser.add_argument("--output", type=Path, default=Path(__file__).parent / "results")
    args = parser.parse_args(argv)

    gait = load_gait(gait_mcgill_path(required=True), trial_types=("Straight", "Turn"))
    arrays, groups, trials = gait.marker_arrays, np.asarray(gait.groups), np.asarray(gait.trials)
    truth_all, pred_all, rows = [], [], []
    for fold, (train, test) in enumerate(GroupKFold(n_splits=args.folds).split(arrays, groups=groups)):
        train = train[trials[train] != BAD_TRIAL]
        search = PartialSolverEnsembleSearch(
            strategy=make_strategy(args.strategy, args.budget),
            target_hit_rate=args.target_hit_rate,
            n_occlusions=args.occlusions,
            max_solver_size=args.max_solver_size,
            random_state=fold,
            n_jobs=args.n_jobs,
            verbose=1,
        )
        tic = time.perf_counter()
        search.fit(arrays[train], groups=groups[train])
        fit_seconds = time.perf_counter() - tic
        held_out = np.repeat(arrays[test], args.repeats, axis=0)
        frames, truth = simulate_frames(held_out, n_occlusions=args.occlusions, random_state=100 + fold)
        search.predict(frames[:10])
        tic = time.perf_counter()
        pred = search.predict(frames)
        fps = len(frames) / (time.perf_counter() - tic)
        truth_all += truth
        pred_all += pred
        sizes = [len(s.subset_) for s in search.solvers_]
        rows.append({
            "fold": fold,
            "held-out people": " ".join(sorted(set(groups[test]))),
            "test frames": len(frames),
            **labeling_rates(truth, pred, 15),
            "solvers": len(sizes),
            "solver sizes": f"{min(sizes, default=0)}-{max(sizes, default=0)} (median {np.median(sizes) if sizes else 0:.0f})",
            "candidates": search.n_candidates_,
            "fit s": fit_seconds,
            "frames/s": fps,
        })
        print(rows[-1])
    report = labeling_report(truth_all, pred_all, gait.marker_names)
    folds = pd.DataFrame(rows)
    args.output.mkdir(parents=True, exist_ok=True)
    stem = args.output / f"ensemble-{args.strategy}"
    report.to_csv(f"{stem}-markers.csv")
    folds.to_csv(f"{stem}-folds.csv", index=False)
    with open(f"{stem}.md", "w") as fh:
        fh.write(f"# PartialSolverEnsembleSearch, strategy {args.strategy}\n\n")
        fh.write(
            f"{date.today()}, {cpu_model()}, {__import__('os').cpu_count()} cores; command: "
            f"`python benchmarks/bench_ensemble.py --strategy {args.strategy} --target-hit-rate {args.target_hit_rate} "
            f"--occlusions {args.occlusions} --repeats {args.repeats} --folds {args.folds} --budget {args.budget} "
            f"--max-solver-size {args.max_solver_size}`\n\n"
        )
        fh.write(
            f"GroupKFold({args.folds}) by person over the walking trials of gait-mcgill; {BAD_TRIAL} left out "
            f"of training; {args.occlusions} simulated occlusions per test frame; target hit rate "
            f"{args.target_hit_rate}. Paper (Table 3): FA {PAPER['FA %']} %, FO {PAPER['FO %']} %.\n\n"
        )
        fh.write("## Folds\n\n" + markdown_table(folds, digits=3) + "\n\n")
        fh.write("## Per marker (all folds)\n\n" + markdown_table(report, digits=3, index=True) + "\n")
    print(f"wrote {stem}.md")


if __name__ == "__main__":
    main()

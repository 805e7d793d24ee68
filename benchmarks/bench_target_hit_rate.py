"""The target hit rate's trade of wrong labels for missing ones, people held out by person (issue 34).

    python benchmarks/bench_target_hit_rate.py             # 3 folds, every 12th training frame
    python benchmarks/bench_target_hit_rate.py --quick     # 2 folds, every 16th frame, 100 walking frames

In the default ``completion_mode='alone'`` the completion pass's labels are
the answer, and ``target_hit_rate`` sets how clearly its tie breaks must be
won (:func:`sklearn_mocap.labeler.tie_break_scale`): a stricter target leaves
more ties open. On gait-mcgill, people split into folds by person
(``GroupKFold``), one default ``MarkerLabeler(random_state=0)`` per fold is
fitted on the training people's walking and static trials, as
``bench_static.py``'s ``walks+static`` model (the same fits: its cache is
shared), and labels the held-out people's raw clouds (their static trials
and a sample of their walks) at each target. The target is set on the fitted
labeler: the completion pass's fit does not read it (only the ensemble's
does, whose labels ``'alone'`` does not use), so this is what a
``GridSearchCV`` over the targets would score, without refitting per target.

Writes ``results/target-hit-rate.md`` and ``results/target-hit-rate.csv``.
"""

from __future__ import annotations

import argparse
import sys
import time
from datetime import datetime
from pathlib import Path

import numpy as np
import pandas as pd
from sklearn.model_selection import GroupKFold
from threadpoolctl import threadpool_limits

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from bench_static import CONDITIONS, MODELS, N_MARKERS, shuffled, test_rows, training_rows  # noqa: E402
from common import labeling_rates, load_average, markdown_table, report_head  # noqa: E402
from fitted import fitted_labeler, training_clutter  # noqa: E402

from sklearn_mocap.datasets import load_gait  # noqa: E402
from sklearn_mocap.labeler import tie_break_scale  # noqa: E402
from sklearn_mocap.utils import numba_threads  # noqa: E402

#: The targets swept: the issue's three, one stricter, and 1 (no tie decided by fit).
TARGETS = (0.99, 0.999, 0.9999, 0.99999, 1.0)
MODEL = "walks+static"
RESULTS = HERE / "results"


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--folds", type=int, default=3, help="GroupKFold folds by person (default 3)")
    parser.add_argument("--train-step", type=int, default=12, help="fit on every n-th frame of a trial (default 12)")
    parser.add_argument("--walk-frames", type=int, default=300,
                        help="walking frames sampled per fold for the walks condition (default 300)")
    parser.add_argument("--targets", type=float, nargs="+", default=list(TARGETS), help="target hit rates")
    parser.add_argument("--n-jobs", type=int, default=1, help="jobs of a fit (default 1; results do not depend on it)")
    parser.add_argument("--quick", action="store_true", help="2 folds, every 16th frame, 100 walking frames")
    parser.add_argument("--output", default=str(RESULTS / "target-hit-rate"), help="results path without extension")
    args = parser.parse_args(argv)
    if args.quick:
        args.folds, args.train_step, args.walk_frames = 2, 16, 100
    started, load_before, tic = datetime.now(), load_average(), time.perf_counter()
    data = load_gait(trial_types=("Static", "Straight", "Turn"))
    people = np.asarray(data.subjects)
    rows_out, pooled = [], {}
    for fold, (train_idx, test_idx) in enumerate(GroupKFold(n_splits=args.folds).split(people, groups=people)):
        train_people, test_people = set(people[train_idx]), set(people[test_idx])
        rows = training_rows(data, train_people, MODELS[MODEL], args.train_step, args.train_step)
        labeler = fitted_labeler(
            data.marker_arrays[rows], np.asarray(data.groups)[rows], clutter=training_clutter(data, rows),
            n_jobs=args.n_jobs, random_state=0,
        ).set_params(n_jobs=1)
        print(f"fold {fold}: test {sorted(test_people)}, {len(rows)} training frames", flush=True)
        for condition, test_types in CONDITIONS.items():
            n = None if condition == "static" else args.walk_frames
            frames, truth = shuffled(data, test_rows(data, test_people, test_types, n, seed=fold), fold)
            for target in args.targets:
                labeler.set_params(target_hit_rate=target)
                with threadpool_limits(1), numba_threads(1):
                    cpu = time.process_time()
                    predicted = labeler.predict(frames)
                    cpu = time.process_time() - cpu
                rates = labeling_rates(truth, predicted, N_MARKERS)
                answers = pooled.setdefault((condition, target), ([], []))
                answers[0].extend(truth)
                answers[1].extend(predicted)
                rows_out.append({"fold": fold, "condition": condition, "target": target, "frames": len(frames),
                                 "labels": int(sum((p >= 0).sum() for p in predicted)), **rates, "label CPU s": cpu})
                print(f"  {condition} target {target}: FA {rates['FA %']:.3f} recall {rates['recall %']:.3f}",
                      flush=True)
    pooled_rows = [
        {"condition": condition, "target": target, "margin scale": float(tie_break_scale(target, N_MARKERS)[0]),
         "frames": len(truth), "labels": int(sum((p >= 0).sum() for p in predicted)),
         **labeling_rates(truth, predicted, N_MARKERS)}
        for (condition, target), (truth, predicted) in pooled.items()
    ]
    write_report(args, argv, started, load_before, time.perf_counter() - tic, rows_out, pooled_rows)


def write_report(args, argv, started, load_before, seconds, rows, pooled):
    scores, pooled = pd.DataFrame(rows), pd.DataFrame(pooled)
    out = Path(args.output)
    out.parent.mkdir(parents=True, exist_ok=True)
    scores.to_csv(out.with_suffix(".csv"), index=False)
    pooled.to_csv(out.with_name(out.name + ".pooled.csv"), index=False)
    plot_curve(pooled, out.with_suffix(".png"))
    command = " ".join(["python", "benchmarks/bench_target_hit_rate.py", *(sys.argv[1:] if argv is None else argv)])
    lines = [
        *report_head("The target hit rate in the default completion mode (issue 34)", started, load_before, seconds, command),
        f"- gait-mcgill, `GroupKFold({args.folds})` by person; per fold one default `MarkerLabeler(random_state=0)` "
        "fitted on the training people's walking and static trials (model markers and, labeled -1, their other "
        f"recorded points), every {args.train_step}th frame; `HC040A/Straight/HC040A14` left out of training "
        "(`bench_static.py`'s `walks+static` fits).",
        f"- Test: the held-out people's raw clouds as recorded, points shuffled: `static`, every frame of their "
        f"static trials; `walks`, {args.walk_frames} frames sampled per fold from their walking trials (seed = fold).",
        "- Each target set on the fitted labeler (`completion_mode='alone'`: the completion pass's fit does not "
        "read it). `margin scale`: the factor on the tie breaks' margins (`tie_break_scale`; 1 at the default "
        "0.9999, `inf` at 1: no tie decided by fit).",
        "- FA = wrong labels / labels given; recall = present markers labeled right / present markers; pooled: over "
        "every fold's frames together. `label CPU s`: `predict` on one core, process time.",
        "",
        "## Pooled over folds",
        "",
        f"FA against recall, one point per target: `{out.with_suffix('.png').name}`.",
        "",
        markdown_table(pooled.assign(target=pooled["target"].map("{:g}".format)), digits=3),
        "",
        "## Per fold",
        "",
        markdown_table(scores.assign(target=scores["target"].map("{:g}".format)), digits=3),
        "",
    ]
    out.with_suffix(".md").write_text("\n".join(lines))
    print(f"wrote {out.with_suffix('.md')}")


def plot_curve(pooled, path):
    """FA against recall, one line per condition, each point labeled with its target."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, pooled["condition"].nunique(), figsize=(10, 4.2))
    for ax, (condition, part) in zip(np.atleast_1d(axes), pooled.groupby("condition", sort=False)):
        ax.plot(part["FA %"], part["recall %"], "o-")
        for target, fa, recall in part[["target", "FA %", "recall %"]].to_numpy():
            ax.annotate(f"{target:g}", (fa, recall), textcoords="offset points", xytext=(4, 4), fontsize=8)
        ax.set_xlabel("false assignments, FA (%)")
        ax.set_ylabel("present markers labeled, recall (%)")
        ax.set_title(f"held-out people's {condition} raw clouds")
    fig.suptitle("target_hit_rate in completion_mode='alone' (gait-mcgill, GroupKFold by person)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    main()

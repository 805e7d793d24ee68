"""Peer labelers (issue 7) on the same frozen test frames: FA, FO, recall, speed.

Every method of :data:`METHODS` is fitted on the training people of each
``GroupKFold(4)``-by-person fold of gait-mcgill (walking trials; the trial
HC040A/Straight/HC040A14, a probable mislabel, left out of training and kept
in the tests) and labels the fold's frozen test frames (``frozen.py``):

* 24 simulated conditions: 0-5 occlusions x 0-3 "volume" ghosts per frame,
  built from a sample of the held-out people's complete frames (the same
  sample for all conditions of a fold; 500 per fold by default), turned about
  the vertical axis and moved;
* ``real``: the held-out people's raw clouds (model markers with their real
  gaps plus the lab's other markers and unlabeled fragments, about 59 points
  a frame), all of their frames by default;
* ``real-markers``: the same frames with only the model markers.

Reported per method and condition, pooled over the folds: false assignment
rate (FA), false occlusion rate (FO), recall of present markers, ghost
rejection rate (:mod:`sklearn_mocap.metrics`), fit time and frames/s
(``predict`` on a whole condition, after a warm-up call; one thread per
process, ``--n-jobs`` processes side by side).

    python benchmarks/bench_peers.py            # default methods, 6-10 minutes on 2 cores
    python benchmarks/bench_peers.py --quick    # 2 folds, few frames: a smoke run (about 1.5 min)

To compare another labeler on the same frames, add a factory to
:data:`METHODS` (``name -> callable(seed) -> estimator`` with
``fit(marker_arrays, groups)`` and ``predict(frames)``), or pass
``--methods`` to run a subset. Results: ``benchmarks/results/peers.md``,
``peers.csv`` (per fold and condition), ``peers-pooled.csv`` and
``peers.json``; ``--quick`` writes ``peers-quick.*`` instead and ``--name``
chooses another stem (e.g. ``--methods point-classifier-1-stage --name
peers-ablation``).
"""

from __future__ import annotations

import argparse
import inspect
import json
import os
import sys
import time
from datetime import datetime
from pathlib import Path

import numpy as np
import pandas as pd
from joblib import Parallel, delayed
from threadpoolctl import threadpool_limits

sys.path.insert(0, str(Path(__file__).resolve().parent))

from common import cpu_model, labeling_rates, load_average, machine, markdown_table  # noqa: E402
from fitted import CachedMarkerLabeler, training_clutter  # noqa: E402
from frozen import MISLABELED_TRIAL, condition_name, gait_frozen_folds  # noqa: E402
from peers import DistanceRangeTemplate, PointClassifierHungarian, TemplateHungarian  # noqa: E402

from sklearn_mocap.metrics import ghost_rejection_rate, labeling_report  # noqa: E402
from sklearn_mocap.utils import numba_threads  # noqa: E402

#: name -> factory(seed) of an unfitted labeler. Add yours here.
METHODS = {
    # The mean pose is far from most walking frames: it needs a wide gate.
    "template-mean": lambda seed: TemplateHungarian(n_templates=1, gating_distance=250.0, random_state=seed),
    "template-poses": lambda seed: TemplateHungarian(n_templates=32, random_state=seed),
    "point-classifier": lambda seed: PointClassifierHungarian(random_state=seed),
    "point-classifier-1-stage": lambda seed: PointClassifierHungarian(n_stages=1, random_state=seed),
    "distance-range": lambda seed: DistanceRangeTemplate(),
    "distance-range-best-fit": lambda seed: DistanceRangeTemplate(ambiguity="best-fit"),
    # Ours: one fit per fold shared with bench_paper.py (fitted.py's cache).
    "sklearn-mocap": lambda seed: CachedMarkerLabeler(random_state=seed),
    "sklearn-mocap-ensemble": lambda seed: CachedMarkerLabeler(completion=False, random_state=seed),
}
#: What runs without ``--methods`` (the 1-stage classifier is there for ablation).
DEFAULT_METHODS = ("sklearn-mocap", "sklearn-mocap-ensemble", "template-mean", "template-poses", "point-classifier", "distance-range", "distance-range-best-fit")
#: One line per method for the report.
DESCRIPTIONS = {
    "template-mean": "TemplateHungarian, one mean template, gate 250 mm (tuned; 100 mm gives 35 % recall)",
    "template-poses": "TemplateHungarian, 32 k-means pose templates, gate 100 mm",
    "point-classifier": "PointClassifierHungarian, 2 stages (per-point features, then + body frame)",
    "point-classifier-1-stage": "PointClassifierHungarian, per-point features only",
    "distance-range": "DistanceRangeTemplate, ambiguous markers unlabeled",
    "distance-range-best-fit": "DistanceRangeTemplate, best-fitting maximal solution",
    "sklearn-mocap": "MarkerLabeler defaults (ensemble + completion pass); fit s is the fit's own time (n_jobs=2 when bench_paper.py fitted it first)",
    "sklearn-mocap-ensemble": "MarkerLabeler defaults, completion off (the paper's ensemble alone)",
}
N_MARKERS = 15
WARM_UP_FRAMES = 20


def _scores(truth, predicted) -> dict:
    """The four rates, in %, of one set of frames."""
    return {
        **labeling_rates(truth, predicted, N_MARKERS),
        "ghost rejection %": 100 * ghost_rejection_rate(truth, predicted),
    }


def run_task(method, fold, seed):
    """Fit one method on one fold and label every frozen condition of the fold.

    Runs with one thread (OpenMP for the gradient boosting, numba): the
    processes run side by side on the cores, and oversubscribed OpenMP
    threads spin and slow everything down by an order of magnitude.

    Returns
    -------
    result : dict
        ``rows`` (one per condition: rates, frames/s, budget share) and
        ``predicted`` (condition -> list of label arrays).
    """
    with threadpool_limits(1), numba_threads(1):
        model = METHODS[method](seed + fold.fold)
        tic = time.perf_counter()
        extra = {"clutter": fold.clutter} if "clutter" in inspect.signature(model.fit).parameters else {}
        model.fit(fold.marker_arrays, groups=fold.train_groups, **extra)
        # A labeler from fitted.py's cache knows the time its fit took.
        fit_seconds = getattr(model, "fit_seconds_", time.perf_counter() - tic)
        # Warm-up (numba compilation or cache load, first-call overheads).
        first = next(iter(fold.conditions.values()))
        model.predict(first.frames[:WARM_UP_FRAMES])
        rows, predicted = [], {}
        for name, condition in fold.conditions.items():
            tic = time.perf_counter()
            labels = model.predict(condition.frames)
            seconds = time.perf_counter() - tic
            predicted[name] = labels
            row = {
                "method": method,
                "fold": fold.fold,
                "condition": name,
                "occlusions": condition.n_occlusions,
                "ghosts": condition.n_ghosts,
                "frames": len(condition.frames),
                **_scores(condition.labels, labels),
                "frames/s": len(condition.frames) / seconds if seconds > 0 else np.nan,
                "predict s": seconds,
                "fit s": fit_seconds,
            }
            if hasattr(model, "budget_exhausted_"):
                row["budget exhausted %"] = 100 * float(np.mean(model.budget_exhausted_))
            rows.append(row)
    return {"method": method, "fold": fold.fold, "rows": rows, "predicted": predicted}


class _FoldTask:
    """What a worker needs of a fold: training arrays and the frozen conditions (no full data set).

    ``clutter`` holds every training frame's recorded points that are no
    model marker; only methods whose ``fit`` takes ``clutter`` get them.
    """

    def __init__(self, fold, data):
        self.fold = fold.fold
        self.marker_arrays = data.marker_arrays[fold.train_index]
        self.clutter = training_clutter(data, fold.train_index)
        self.train_groups = np.asarray(data.groups)[fold.train_index]
        self.conditions = fold.conditions


def pooled_table(results, folds, methods):
    """Rates per method and condition, counted over all folds' frames together."""
    rows = []
    by_key = {(r["method"], r["fold"]): r for r in results}
    for method in methods:
        for name in folds[0].conditions:
            truth, predicted, seconds, n_frames, budget = [], [], 0.0, 0, []
            for fold in folds:
                result = by_key[(method, fold.fold)]
                truth += fold.conditions[name].labels
                predicted += result["predicted"][name]
                row = next(r for r in result["rows"] if r["condition"] == name)
                seconds += row["predict s"]
                n_frames += row["frames"]
                if "budget exhausted %" in row:
                    budget.append(row["budget exhausted %"] * row["frames"])
            condition = folds[0].conditions[name]
            rows.append({
                "method": method,
                "condition": name,
                "occlusions": condition.n_occlusions,
                "ghosts": condition.n_ghosts,
                "frames": n_frames,
                **_scores(truth, predicted),
                "frames/s": n_frames / seconds if seconds > 0 else np.nan,
                "budget exhausted %": sum(budget) / n_frames if budget else np.nan,
            })
    return pd.DataFrame(rows)


def without_trial_table(results, folds, methods, trials, trial=MISLABELED_TRIAL):
    """Pooled ``real`` rates without the frames of ``trial``.

    The probable mislabel's ground truth is incomplete (long gaps in model
    markers, 34 unlabeled trajectories): a label there on a point the file
    leaves unlabeled counts as wrong even where it is the marker.
    """
    by_key = {(r["method"], r["fold"]): r for r in results}
    rows = []
    for method in methods:
        truth, predicted = [], []
        for fold in folds:
            condition = fold.conditions["real"]
            keep = trials[condition.source_index] != trial
            truth += [labels for labels, k in zip(condition.labels, keep) if k]
            predicted += [labels for labels, k in zip(by_key[(method, fold.fold)]["predicted"]["real"], keep) if k]
        rows.append({"method": method, "condition": f"real without {trial.rsplit('/', 1)[-1]}",
                     "frames": len(truth), **_scores(truth, predicted)})
    return pd.DataFrame(rows)


def _grid(pooled, method, metric, occlusions, ghosts):
    """One method's metric as a table: occlusions down, ghosts across."""
    sub = pooled[pooled.method == method].set_index("condition")
    rows = []
    for o in occlusions:
        row = {"occlusions": o}
        for g in ghosts:
            row[f"{g} ghosts"] = sub.loc[condition_name(o, g), metric]
        rows.append(row)
    return pd.DataFrame(rows)


def write_report(args, data, folds, results, methods, started, elapsed, load_before, command):
    pooled = pooled_table(results, folds, methods)
    per_fold = pd.DataFrame([row for r in results for row in r["rows"]])
    per_fold = per_fold.sort_values(["method", "fold"], kind="stable")
    fit = per_fold.groupby("method")["fit s"].agg(["mean", "max"])
    simulated = folds[0].conditions["o0-g0"]
    n_sim = len(simulated.frames)
    occlusions, ghosts = args.occlusions, args.ghosts

    stem = args.output / args.name
    args.output.mkdir(parents=True, exist_ok=True)
    per_fold.to_csv(f"{stem}.csv", index=False)
    pooled.to_csv(f"{stem}-pooled.csv", index=False)

    headline = []
    for method in methods:
        sub = pooled[pooled.method == method].set_index("condition")
        row = {"method": method}
        for name, label in (("o4-g0", "4 occl"), ("o0-g3", "3 ghosts"), ("real", "real"), ("real-markers", "real markers")):
            if name not in sub.index:
                continue
            for metric in ("FA %", "FO %", "recall %"):
                row[f"{label} {metric}"] = sub.loc[name, metric]
        row["fit s"] = fit.loc[method, "mean"]
        sim = per_fold[(per_fold.method == method) & per_fold.ghosts.notna()]
        row["frames/s sim"] = sim["frames"].sum() / sim["predict s"].sum()
        real = per_fold[(per_fold.method == method) & (per_fold.condition == "real")]
        if len(real):
            row["frames/s real"] = real["frames"].sum() / real["predict s"].sum()
        headline.append(row)
    headline = pd.DataFrame(headline)

    real_rows = pooled[pooled.condition.isin(["real", "real-markers"])][
        ["method", "condition", "frames", "FA %", "FO %", "recall %", "ghost rejection %", "frames/s", "budget exhausted %"]
    ]
    if "real" in folds[0].conditions:
        clean = without_trial_table(results, folds, methods, np.asarray(data.trials))
        real_rows = pd.concat([real_rows, clean], ignore_index=True).sort_values("method", kind="stable")
    real_folds = per_fold[per_fold.condition == "real"][["method", "fold", "frames", "FA %", "FO %", "recall %", "ghost rejection %"]]

    held_out = "; ".join(f"fold {f.fold}: {' '.join(f.held_out)}" for f in folds)
    lines = [
        "# Peer labelers on frozen test frames (issue 7)",
        "",
        f"{started:%Y-%m-%d %H:%M}, {machine()}, load average before/after "
        f"{load_before} / {load_average()} (the machine is shared: timings are indicative). "
        f"Total run time {elapsed / 60:.1f} min.",
        "",
        f"Command: `{command}`",
        "",
        "## Protocol",
        "",
        f"- gait-mcgill walking trials, {len(data.subjects)} people, GroupKFold(4) by person"
        + (" (only the first 2 folds: --quick)" if args.quick else "")
        + f" ({held_out}). {MISLABELED_TRIAL} is left out of training and kept in the tests.",
        f"- Simulated conditions: {n_sim} complete held-out frames sampled per fold (seed {args.seed}, the same "
        f"frames for every condition of a fold), {min(occlusions)}-{max(occlusions)} markers removed uniformly, "
        f"{min(ghosts)}-{max(ghosts)} ghosts per frame in 'volume' mode (uniform in the frame's bounding box "
        "+200 mm), turned about the vertical axis and moved, points shuffled.",
        "- `real`: the held-out people's raw clouds as recorded (model markers with their real gaps plus the lab's "
        "other markers and unlabeled fragments), points shuffled"
        + (f", {args.max_real_frames} frames per fold" if args.max_real_frames else ", all frames")
        + ". `real-markers`: the same frames with only the 15 model markers.",
        "- The test frames are generated once from the seed (`benchmarks/frozen.py`) and every method labels "
        "exactly the same points.",
        "- Rates pooled over folds: FA = wrong assignments / assignments; FO = markers declared occluded while "
        "present / occlusion declarations (100 % whenever no marker is missing: every declaration is then false); "
        "recall = present markers labeled right / present markers; ghost rejection = non-marker points left "
        "unlabeled / non-marker points.",
        f"- Speed: `predict` on a whole condition after a warm-up call on {WARM_UP_FRAMES} frames, one thread per "
        f"process, {args.n_jobs} processes running side by side. Fit time per fold.",
        "",
        "## Methods",
        "",
        *(f"- `{m}`: {DESCRIPTIONS.get(m, m)}" for m in methods),
        "",
        "## Headline (pooled over folds)",
        "",
        markdown_table(headline),
        "",
        "## Real clouds",
        "",
        f"`real without {MISLABELED_TRIAL.rsplit('/', 1)[-1]}`: the same frames without those of the probable "
        "mislabel, whose ground truth leaves model markers unlabeled for long stretches (a label on such a point "
        "counts as wrong).",
        "",
        markdown_table(real_rows),
        "",
        "Per fold (`real`):",
        "",
        markdown_table(real_folds),
        "",
    ]
    for metric in ("recall %", "FA %", "FO %", "ghost rejection %"):
        lines += [f"## {metric[:-2]} (%) by occlusions and ghosts", ""]
        for method in methods:
            lines += [f"`{method}`", "", markdown_table(_grid(pooled, method, metric, occlusions, ghosts)), ""]
    budget = pooled[pooled["budget exhausted %"].notna()]
    if len(budget):
        lines += ["## Search budget exhausted (% of frames; those frames are left unlabeled)", ""]
        for method in budget.method.unique():
            lines += [f"`{method}`", "", markdown_table(_grid(pooled, method, "budget exhausted %", occlusions, ghosts)), ""]
            for name in ("real", "real-markers"):
                share = budget[(budget.method == method) & (budget.condition == name)]["budget exhausted %"]
                if len(share):
                    lines += [f"{name}: {share.iloc[0]:.1f} %", ""]
    lines += ["## Per-marker recall (%)", ""]
    marker_rows = []
    by_key = {(r["method"], r["fold"]): r for r in results}
    for method in methods:
        for name in ("o4-g0", "real"):
            if name not in folds[0].conditions:
                continue
            truth = [lab for fold in folds for lab in fold.conditions[name].labels]
            predicted = [lab for fold in folds for lab in by_key[(method, fold.fold)]["predicted"][name]]
            report = labeling_report(truth, predicted, data.marker_names)
            marker_rows.append({"method": method, "condition": name, **report["recall %"].iloc[:N_MARKERS].to_dict()})
    lines += [markdown_table(pd.DataFrame(marker_rows), digits=1), ""]
    lines += ["## Speed", "", markdown_table(
        pd.DataFrame({"method": fit.index, "fit s (mean of folds)": fit["mean"].values, "fit s (max)": fit["max"].values})), ""]
    Path(f"{stem}.md").write_text("\n".join(lines))

    summary = {
        "date": started.isoformat(timespec="seconds"),
        "machine": {"cpu": cpu_model(), "cores": os.cpu_count(), "load_before": load_before, "load_after": load_average()},
        "command": command,
        "runtime_s": elapsed,
        "options": {k: (str(v) if isinstance(v, Path) else v) for k, v in vars(args).items()},
        "headline": headline.to_dict(orient="records"),
        "pooled": pooled.to_dict(orient="records"),
        "real": real_rows.to_dict(orient="records"),
    }
    Path(f"{stem}.json").write_text(json.dumps(summary, indent=1, default=float))
    return stem


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--methods", nargs="+", default=list(DEFAULT_METHODS), choices=list(METHODS))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--max-frames", type=int, default=500, help="complete held-out frames per fold for the simulated conditions")
    parser.add_argument("--max-real-frames", type=int, default=None, help="raw clouds per fold (default: all)")
    parser.add_argument("--occlusions", type=int, nargs="+", default=list(range(6)))
    parser.add_argument("--ghosts", type=int, nargs="+", default=list(range(4)))
    parser.add_argument("--n-jobs", type=int, default=2, choices=[1, 2])
    parser.add_argument("--quick", action="store_true", help="2 folds, 40 frames per condition, 100 raw clouds per fold")
    parser.add_argument("--output", type=Path, default=Path(__file__).resolve().parent / "results")
    parser.add_argument("--name", default=None, help="file stem of the results (default: peers, or peers-quick)")
    args = parser.parse_args(argv)
    if args.quick:
        args.max_frames, args.max_real_frames = 40, 100
    if args.name is None:
        args.name = "peers-quick" if args.quick else "peers"
    if not args.name.startswith("peers"):
        parser.error("--name must start with 'peers' (the results folder names files by their script)")
    command = " ".join(["python benchmarks/bench_peers.py", *(sys.argv[1:] if argv is None else argv)])

    started, load_before, tic = datetime.now(), load_average(), time.perf_counter()
    data, folds = gait_frozen_folds(
        seed=args.seed, max_frames=args.max_frames, max_real_frames=args.max_real_frames,
        occlusions=args.occlusions, ghosts=args.ghosts,
    )
    if args.quick:
        folds = folds[:2]
    print(f"frozen test frames ready ({time.perf_counter() - tic:.0f} s): {len(folds)} folds x "
          f"{len(folds[0].conditions)} conditions", flush=True)
    tasks = [_FoldTask(fold, data) for fold in folds]
    # Slowest methods first, so that the two processes finish together.
    cost = {"point-classifier": 0, "point-classifier-1-stage": 1, "distance-range-best-fit": 2, "distance-range": 3}
    jobs = sorted(((m, t) for m in args.methods for t in tasks), key=lambda mt: cost.get(mt[0], 9))
    results = []
    parallel = Parallel(n_jobs=args.n_jobs, return_as="generator_unordered")
    for result in parallel(delayed(run_task)(m, t, args.seed) for m, t in jobs):
        rows = {r["condition"]: r for r in result["rows"]}
        real = rows.get("real", {})
        print(f"{result['method']:>26} fold {result['fold']}: fit {result['rows'][0]['fit s']:.1f} s, "
              f"o4-g0 recall {rows.get('o4-g0', {}).get('recall %', np.nan):.1f} %, "
              f"real recall {real.get('recall %', np.nan):.1f} % ({time.perf_counter() - tic:.0f} s)", flush=True)
        results.append(result)
    elapsed = time.perf_counter() - tic
    stem = write_report(args, data, folds, results, args.methods, started, elapsed, load_before, command)
    print(f"wrote {stem}.md ({elapsed / 60:.1f} min)")


if __name__ == "__main__":
    main()

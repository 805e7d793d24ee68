"""The paper's Tables 3, 4 and 5 and Fig. 5 on gait-mcgill, our labeler with completion off and on.

Protocol (the paper's Table 2): 15 markers, target hit rate 99.99 %, 4
simulated occlusions per frame, at least 16,384 test frames. Here on real
captures, ``GroupKFold(4)`` by person over the walking trials (no person both
fitted and tested; the trial HC040A/Straight/HC040A14, a probable mislabel,
left out of training and kept in the tests). The test frames are the frozen
frames of ``frozen.py``: complete frames of the held-out people, each time
with its own occlusions (1 to 5 markers removed), turned about the vertical
axis and moved, points shuffled; for Table 3 every complete frame
``--repeats`` times, for Tables 4 and 5 a sample of ``--sensitivity-frames``
per fold.

* Table 3: per marker FA and FO at 4 occlusions, default ``MarkerLabeler``
  (target 0.9999), completion off (the paper's ensemble alone) and on.
* Tables 4 and 5: FA and FO for target hit rates 0.99 ... 0.99999 against 1 ...
  5 occlusions per frame. One labeler per target and fold, its hit rates
  measured with ``n_occlusions=4`` (the default) whatever the test's count.
  The completion solver does not depend on the target: the labelers of the
  other targets use the one fitted with the default (same people, same seed,
  so it is the solver their own fit would give).
* Fig. 5: FO against FA, one line per number of occlusions, one dot per
  target; the paper's numbers in the first panel.

FA is the share of wrong labels among the labels given, FO the share of
wrong occlusion declarations among the declarations (the paper's
definitions, :mod:`sklearn_mocap.metrics`); recall the share of present
markers labeled right. Counts are pooled over the folds.

    python benchmarks/bench_paper.py            # about 14 minutes on 2 cores (fits cached: 3 minutes)
    python benchmarks/bench_paper.py --quick    # 2 folds, 1 repeat, 2 targets: a smoke run

Fitted labelers are cached (``fitted.py``); results go to
``benchmarks/results/paper.md``, ``paper-table3.csv``, ``paper-sensitivity.csv``
and ``paper-fig5.png`` (``--quick``: ``paper-quick.*``).
"""

from __future__ import annotations

import argparse
import sys
import time
from datetime import datetime
from pathlib import Path

import numpy as np
import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parent))

from common import labeling_rates, load_average, machine, markdown_table  # noqa: E402
from fitted import fitted_labeler, training_clutter  # noqa: E402
from frozen import MISLABELED_TRIAL, condition_name, gait_frozen_folds  # noqa: E402

from sklearn_mocap.metrics import labeling_report  # noqa: E402

#: The paper's target hit rates (columns of its Tables 4 and 5).
TARGETS = (0.99, 0.999, 0.9999, 0.99999)
#: The default target: Table 3.
DEFAULT_TARGET = 0.9999
OCCLUSIONS = (1, 2, 3, 4, 5)
#: Our marker names for the paper's marker IDs (Table 3), in the paper's row order.
PAPER_MARKERS = {
    "r_asis": "RASI", "l_asis": "LASI", "s2": "SACR", "r_l_thigh": "RTHI", "l_l_thigh": "LTHI",
    "r_knee": "RKNE", "l_knee": "LKNE", "r_calf": "RTIB", "l_calf": "LTIB", "r_ankle": "RANK",
    "l_ankle": "LANK", "r_heel": "RHEE", "l_heel": "LHEE", "r_toe": "RTOE", "l_toe": "LTOE",
}
#: Paper Table 3 (FA %, FO %) per marker ID, then the average row.
PAPER_TABLE3 = {
    "r_asis": (0.02, 6.38), "l_asis": (0.02, 5.55), "s2": (0.00, 6.11), "r_l_thigh": (0.00, 45.03),
    "l_l_thigh": (0.01, 4.85), "r_knee": (0.00, 30.03), "l_knee": (0.01, 44.58), "r_calf": (0.01, 4.20),
    "l_calf": (0.03, 4.71), "r_ankle": (0.03, 34.02), "l_ankle": (0.01, 49.30), "r_heel": (0.05, 42.14),
    "l_heel": (0.01, 45.06), "r_toe": (0.04, 34.67), "l_toe": (0.05, 45.13), "Average": (0.02, 31.16),
}
#: Paper Tables 4 (FA %) and 5 (FO %): rows 1-5 occlusions, columns TARGETS.
PAPER_FA = np.array([[8.13, 1.12, 0.09, 0.04], [8.89, 0.94, 0.09, 0.05], [7.04, 0.58, 0.07, 0.02],
                     [4.28, 0.34, 0.02, 0.01], [2.35, 0.16, 0.01, 0.00]])
PAPER_FO = np.array([[0.25, 0.52, 12.10, 16.40], [5.74, 14.30, 19.96, 21.76], [9.56, 19.76, 25.18, 26.20],
                     [13.16, 24.35, 30.90, 32.17], [18.25, 33.39, 39.65, 40.67]])


def with_completion(labeler, donor):
    """``labeler`` (fitted with ``complete=False``) with the completion solver of ``donor``.

    The completion solver is fitted on the same training frames with a seed
    drawn from ``random_state``: for the same people, seed and
    ``n_occlusions`` it does not depend on the target, so this is what
    ``complete=True`` would fit. Its ``completion_hit_rates_`` are the
    donor's, measured after the donor's ensemble (``complete=True`` would
    measure them after this labeler's); they only weigh
    ``predict_confidence``, which this script does not call.
    """
    if not np.array_equal(labeler.ensemble_.fit_index_, donor.ensemble_.fit_index_):
        raise RuntimeError("The two labelers were fitted on different people: the completion is not shared.")
    labeler.completion_ = donor.completion_
    labeler.completion_hit_rates_ = donor.completion_hit_rates_
    return labeler.set_params(complete=True)


def label_folds(folds, data, targets, occlusions, n_jobs, verbose):
    """Fit per fold and target, label every condition with completion off and on.

    Returns
    -------
    labeled : dict
        ``(target, n_occlusions, completion) -> (truth, predicted)`` lists pooled over folds.
    fits : pandas.DataFrame
        One row per fold and target: fit time, solvers and their sizes.
    """
    labeled, fit_rows = {}, []
    for fold in folds:
        X = data.marker_arrays[fold.train_index]
        groups = np.asarray(data.groups)[fold.train_index]
        clutter = training_clutter(data, fold.train_index)
        default = fitted_labeler(X, groups, clutter=clutter, random_state=fold.fold, n_jobs=n_jobs, verbose=verbose)
        for target in targets:
            if target == DEFAULT_TARGET:
                labeler, fit_seconds = default, default.fit_seconds_
            else:
                labeler = fitted_labeler(X, groups, clutter=clutter, random_state=fold.fold, target_hit_rate=target,
                                         complete=False, n_jobs=n_jobs, verbose=verbose)
                fit_seconds = labeler.fit_seconds_
                labeler = with_completion(labeler, default)
            sizes = [s.subset_.size for s in labeler.ensemble_.solvers_]
            fit_rows.append({
                "fold": fold.fold, "held-out people": " ".join(fold.held_out), "target": target,
                "fit s": fit_seconds, "fit n_jobs": getattr(labeler, "fit_n_jobs_", n_jobs),
                "solvers": len(sizes), "solver sizes": f"{min(sizes)}-{max(sizes)}" if sizes else "",
                "markers covered": int(np.sum(labeler.ensemble_.coverage_["n_solvers"] > 0)),
            })
            for k in occlusions:
                condition = fold.conditions[condition_name(k, 0)]
                for complete in (False, True):
                    labeler.set_params(complete=complete)
                    tic = time.perf_counter()
                    predicted = labeler.predict(condition.frames)
                    if verbose:
                        print(f"fold {fold.fold} target {target} {k} occlusions completion "
                              f"{'on' if complete else 'off'}: {len(predicted)} frames in "
                              f"{time.perf_counter() - tic:.1f} s", flush=True)
                    truth_all, predicted_all = labeled.setdefault((target, k, complete), ([], []))
                    truth_all += condition.labels
                    predicted_all += predicted
    return labeled, pd.DataFrame(fit_rows)


def table3(labeled, names):
    """Per-marker FA and FO at 4 occlusions and the default target, paper beside ours."""
    rows = []
    reports = {c: labeling_report(*labeled[(DEFAULT_TARGET, 4, c)], names) for c in (False, True)}
    for paper_id, (fa, fo) in PAPER_TABLE3.items():
        ours = PAPER_MARKERS.get(paper_id, paper_id)
        row = {"marker": f"{ours} ({paper_id})" if paper_id in PAPER_MARKERS else "Average",
               "paper FA %": fa, "paper FO %": fo}
        for complete, report in reports.items():
            tag = "on" if complete else "off"
            row[f"FA # {tag}"] = report.loc[ours, "FA #"]
            row[f"FA % {tag}"] = report.loc[ours, "FA %"]
            row[f"FO # {tag}"] = report.loc[ours, "FO #"]
            row[f"FO % {tag}"] = report.loc[ours, "FO %"]
            row[f"recall % {tag}"] = report.loc[ours, "recall %"]
        rows.append(row)
    overall = {"marker": "Overall (pooled)", "paper FA %": np.nan, "paper FO %": np.nan}
    for complete, report in reports.items():
        tag = "on" if complete else "off"
        for column in ("FA #", "FA %", "FO #", "FO %", "recall %"):
            overall[f"{column} {tag}"] = report.loc["Overall", column]
    rows.append(overall)
    return pd.DataFrame(rows)


def sensitivity(labeled, targets, occlusions, n_markers):
    """One row per target, occlusion count and completion setting, with the paper's numbers."""
    rows = []
    for target in targets:
        for k in occlusions:
            for complete in (False, True):
                truth, predicted = labeled[(target, k, complete)]
                paper = {}
                if target in TARGETS and k in OCCLUSIONS:
                    i, j = OCCLUSIONS.index(k), TARGETS.index(target)
                    paper = {"paper FA %": PAPER_FA[i, j], "paper FO %": PAPER_FO[i, j]}
                rows.append({"target": target, "occlusions": k, "completion": "on" if complete else "off",
                             "frames": len(truth), **labeling_rates(truth, predicted, n_markers), **paper})
    return pd.DataFrame(rows)


def grid(table, metric, completion, targets, occlusions, paper=None):
    """Occlusions down, targets across: ours, and the paper's in brackets."""
    sub = table[table.completion == completion].set_index(["occlusions", "target"])[metric]
    rows = []
    for k in occlusions:
        row = {"occlusions": str(k)}
        for target in targets:
            cell = f"{sub.loc[(k, target)]:.2f}"
            if paper is not None and target in TARGETS and k in OCCLUSIONS:
                cell += f" ({paper[OCCLUSIONS.index(k), TARGETS.index(target)]:.2f})"
            row[f"{100 * target:.3f} %"] = cell
        rows.append(row)
    return pd.DataFrame(rows)


def plot_fig5(table, targets, occlusions, path):
    """The paper's Fig. 5 (FO against FA per number of occlusions), paper and ours side by side."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    floor = 1e-3  # FA of 0 drawn at the axis' floor (log scale)
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.8), sharex=True, sharey=True)
    colors = plt.get_cmap("viridis")(np.linspace(0, 0.9, len(OCCLUSIONS)))
    panels = [("paper (Table 4/5)", None), ("ours, completion off (paper's method)", "off"),
              ("ours, completion on", "on")]
    for ax, (title, completion) in zip(axes, panels):
        for color, k in zip(colors, OCCLUSIONS):
            if completion is None:
                i = OCCLUSIONS.index(k)
                fa, fo, ts = PAPER_FA[i], PAPER_FO[i], TARGETS
            else:
                if k not in occlusions:
                    continue
                sub = table[(table.completion == completion) & (table.occlusions == k)].sort_values("target")
                fa, fo, ts = sub["FA %"].to_numpy(), sub["FO %"].to_numpy(), sub["target"].to_numpy()
            ax.plot(np.maximum(fa, floor), fo, "o-", color=color, label=f"{k} occlusions")
            for x, y, t in zip(fa, fo, ts):
                ax.annotate(f"{100 * t:g}", (max(x, floor), y), fontsize=7, xytext=(3, 3),
                            textcoords="offset points")
        ax.set_xscale("log")
        ax.set_title(title)
        ax.set_xlabel("false assignments FA (%)")
        ax.grid(True, which="both", alpha=0.3)
    axes[0].set_ylabel("false occlusions FO (%)")
    axes[0].legend(loc="upper right", fontsize=8)
    fig.suptitle("FA-FO trade-off (paper Fig. 5); dots are target hit rates (%); FA 0 drawn at 0.001 %")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3,
                        help="occlusion draws per held-out complete frame for Table 3 (3: about 19,600 frames)")
    parser.add_argument("--sensitivity-frames", type=int, default=800,
                        help="complete held-out frames per fold for Tables 4 and 5 (one draw each per cell)")
    parser.add_argument("--targets", type=float, nargs="+", default=list(TARGETS))
    parser.add_argument("--n-jobs", type=int, default=2)
    parser.add_argument("--quick", action="store_true", help="2 folds, 300 frames, 2 targets: a smoke run")
    parser.add_argument("--output", type=Path, default=Path(__file__).resolve().parent / "results")
    parser.add_argument("--verbose", type=int, default=0)
    args = parser.parse_args(argv)
    started, load_before, tic = datetime.now(), load_average(), time.perf_counter()
    grid_options = dict(occlusions=OCCLUSIONS, ghosts=(0,), max_frames=args.sensitivity_frames)
    table3_options = dict(occlusions=(4,), ghosts=(0,), max_frames=None, repeats=args.repeats)
    if args.quick:
        grid_options.update(max_frames=300)
        table3_options.update(max_frames=300, repeats=1)
        args.targets = [0.999, DEFAULT_TARGET]
    targets = sorted(set(args.targets) | {DEFAULT_TARGET})
    data, folds = gait_frozen_folds(seed=0, **grid_options)
    _, table3_folds = gait_frozen_folds(seed=1, **table3_options)
    if args.quick:
        folds, table3_folds = folds[:2], table3_folds[:2]
    names = list(data.marker_names)
    labeled, fits = label_folds(folds, data, targets, OCCLUSIONS, args.n_jobs, args.verbose)
    labeled3, _ = label_folds(table3_folds, data, [DEFAULT_TARGET], (4,), args.n_jobs, args.verbose)

    stem = args.output / ("paper-quick" if args.quick else "paper")
    args.output.mkdir(parents=True, exist_ok=True)
    t3 = table3(labeled3, names)
    sens = sensitivity(labeled, targets, OCCLUSIONS, len(names))
    t3.to_csv(f"{stem}-table3.csv", index=False)
    sens.to_csv(f"{stem}-sensitivity.csv", index=False)
    fits.to_csv(f"{stem}-fits.csv", index=False)
    plot_fig5(sens, targets, OCCLUSIONS, f"{stem}-fig5.png")

    n_test = len(labeled3[(DEFAULT_TARGET, 4, False)][0])
    n_cell = len(labeled[(DEFAULT_TARGET, 4, False)][0])
    default_fits = fits[fits.target == DEFAULT_TARGET]
    head = t3.set_index("marker")
    fits_shown = fits.assign(target=[f"{100 * t:g} %" for t in fits.target])
    command = "python benchmarks/bench_paper.py " + " ".join(argv if argv is not None else sys.argv[1:])
    elapsed = time.perf_counter() - tic
    text = f"""# The paper's Tables 3-5 and Fig. 5 on gait-mcgill

{started:%Y-%m-%d %H:%M}, {machine()}, load average before/after {load_before} / {load_average()};
command: `{command.strip()}` ({elapsed / 60:.1f} min; fitted labelers come from `fitted.py`'s cache
when an earlier run left them there, their fit times are those measured then).

`GroupKFold(4)` by person over the walking trials ({MISLABELED_TRIAL} left out of training){
", first 2 folds only (--quick)" if args.quick else ""}. Test frames: the complete frames of the held-out people,
each with its own simulated occlusions, turned about the vertical axis and moved, points shuffled; counts pooled
over folds. Table 3: {n_test} frames (every complete frame, {table3_options['repeats']} draw(s) each); Tables 4
and 5: {n_cell} frames per cell ({grid_options['max_frames']} complete frames per fold). Default `MarkerLabeler` (target 99.99 %, hit rates measured with 4 occlusions); "off" is the
paper's ensemble alone, "on" adds the completion pass. The paper's numbers are from its Tables 3-5 (its own
captures, 16,384 frames: other people, same marker model).

## Headline (Table 3, 4 occlusions, target 99.99 %)

| | FA % | FO % | recall % |
|---|---|---|---|
| paper | 0.02 | 31.16 | |
| ours, completion off | {head.loc['Overall (pooled)', 'FA % off']:.2f} | {head.loc['Overall (pooled)', 'FO % off']:.2f} | {head.loc['Overall (pooled)', 'recall % off']:.2f} |
| ours, completion on | {head.loc['Overall (pooled)', 'FA % on']:.2f} | {head.loc['Overall (pooled)', 'FO % on']:.2f} | {head.loc['Overall (pooled)', 'recall % on']:.2f} |

Fit per fold (target 99.99 %, n_jobs {int(default_fits['fit n_jobs'].iloc[0])}): {default_fits['fit s'].mean():.0f} s mean;
{default_fits['solvers'].min()}-{default_fits['solvers'].max()} partial solvers per fold.

## Table 3: per marker, 4 occlusions, target 99.99 %

"Average" is the mean over markers (the paper's row), "Overall" the rates of all labels pooled.

{markdown_table(t3)}

## Table 4: FA % (the paper's in brackets)

Completion off:

{markdown_table(grid(sens, 'FA %', 'off', targets, OCCLUSIONS, PAPER_FA))}

Completion on:

{markdown_table(grid(sens, 'FA %', 'on', targets, OCCLUSIONS, PAPER_FA))}

## Table 5: FO % (the paper's in brackets)

Completion off:

{markdown_table(grid(sens, 'FO %', 'off', targets, OCCLUSIONS, PAPER_FO))}

Completion on:

{markdown_table(grid(sens, 'FO %', 'on', targets, OCCLUSIONS, PAPER_FO))}

## Recall % of present markers (the paper does not report it)

Completion off:

{markdown_table(grid(sens, 'recall %', 'off', targets, OCCLUSIONS))}

Completion on:

{markdown_table(grid(sens, 'recall %', 'on', targets, OCCLUSIONS))}

## Fig. 5

![FA-FO curve]({Path(f'{stem}-fig5.png').name})

## Fits

{markdown_table(fits_shown)}
"""
    Path(f"{stem}.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()

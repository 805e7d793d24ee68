"""Benchmark of the full 15-marker PartialSolver on the real gait captures.

Person-grouped cross-validation (GroupKFold over the 12 people of
gait-mcgill). Every fold fits a solver with the package defaults on the
training people (without the trial ``HC040A/Straight/HC040A14``, which holds a
probable mislabel) and measures, on the held-out people:

* accuracy on their complete frames, shuffled: exactly right / wrong / no
  answer (none accepted, several accepted, node budget), with and without
  HC040A;
* the same with 3 stray ghosts ("volume") and with 3 ghosts next to markers
  ("near", 10-60 mm: a ghost there is as good as the marker, so these are
  expected to be ambiguous);
* frames missing one marker: complete frames with one random marker removed,
  plain and with 3 volume ghosts (a 14-point cloud cannot give a 15-marker
  answer, so only the ghost variant can go wrong), and the real frames that
  miss exactly one marker with 3 volume ghosts;
* speed on one core (``n_jobs=1``, one numba thread), after a JIT warm-up
  run on the same frames: frames per second of ``search`` and search nodes
  per frame (median, 99th percentile).

Writes ``solver.md`` (tables), ``solver.csv`` (one row per fold and case) and
``solver.json`` (all of it plus machine, date and command) to ``--output``.
Not collected by pytest (no ``test_`` name).

Run: ``python benchmarks/bench_solver.py`` (about 2 minutes on 2 cores).
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import sys
import time
from pathlib import Path

import numba
import numpy as np
import pandas as pd
import sklearn
from sklearn.base import clone
from sklearn.model_selection import GroupKFold

from common import cpu_model

from sklearn_mocap.datasets import load_gait
from sklearn_mocap.frames import markers_to_frames
from sklearn_mocap.simulation import add_ghosts, occlude
from sklearn_mocap.solver import PartialSolver
from sklearn_mocap.solver._partial import _default_verifier
from sklearn_mocap.utils import numba_threads

MISLABELED_TRIAL = "HC040A/Straight/HC040A14"
UNUSUAL_PERSON = "HC040A"


def _outcome(result, labels, subset):
    """Per frame: 'right', 'wrong', 'none' (0 accepted), 'ambiguous' (2+) or 'budget'."""
    out = np.empty(len(labels), dtype=object)
    for i, lab in enumerate(labels):
        if result.budget_exceeded[i]:
            out[i] = "budget"
        elif result.n_solutions[i] == 0:
            out[i] = "none"
        elif result.n_solutions[i] > 1:
            out[i] = "ambiguous"
        else:
            out[i] = "right" if np.array_equal(lab[result.solutions[i, 0]], subset) else "wrong"
    return out


def _timed_search(solver, frames, repeats):
    """A warm-up search (JIT compilation, caches), then the best of ``repeats`` timed ones, on one core.

    The best, not the mean: the machine is shared, and other tenants only
    ever make a run slower.
    """
    with numba_threads(1):
        solver.search(frames[: min(len(frames), 64)])
        elapsed = np.inf
        for _ in range(repeats):
            start = time.perf_counter()
            result = solver.search(frames)
            elapsed = min(elapsed, time.perf_counter() - start)
    return result, elapsed


def _case(solver, name, frames, labels, persons, fold, repeats):
    result, elapsed = _timed_search(solver, frames, repeats)
    outcome = _outcome(result, labels, solver.subset_)
    rows = []
    for scope, keep in (("all", np.ones(len(frames), bool)), (f"without {UNUSUAL_PERSON}", persons != UNUSUAL_PERSON)):
        if not keep.any():
            continue
        o = outcome[keep]
        rows.append(
            {
                "fold": fold,
                "case": name,
                "scope": scope,
                "frames": int(keep.sum()),
                "right": float(np.mean(o == "right")),
                "wrong": float(np.mean(o == "wrong")),
                "no_answer": float(np.mean(o != "right") - np.mean(o == "wrong")),
                "none_accepted": float(np.mean(o == "none")),
                "ambiguous": float(np.mean(o == "ambiguous")),
                "budget": float(np.mean(o == "budget")),
                # Speed is measured on the whole case only.
                "frames_per_s": float(len(frames) / elapsed) if scope == "all" else np.nan,
                "nodes_median": float(np.median(result.nodes[keep])),
                "nodes_p99": float(np.percentile(result.nodes[keep], 99)),
            }
        )
    return rows


def run(args):
    data = load_gait(args.data, trial_types=("Straight", "Turn"))
    arrays = data.marker_arrays
    groups = np.asarray(data.groups)
    trials = np.asarray(data.trials)
    present = ~np.isnan(arrays[:, :, 0])
    complete = present.all(axis=1)
    one_missing = present.sum(axis=1) == arrays.shape[1] - 1
    rows, fits = [], []
    for fold, (train, test) in enumerate(GroupKFold(args.folds).split(arrays, groups=groups)):
        train = train[trials[train] != MISLABELED_TRIAL]
        solver = PartialSolver(random_state=args.seed, n_jobs=args.fit_jobs)
        if args.tolerance is not None:
            solver.set_params(verifier=clone(_default_verifier()).set_params(tolerance=args.tolerance))
        start = time.perf_counter()
        solver.fit(arrays[train], groups=groups[train])
        fit_time = time.perf_counter() - start
        solver.set_params(n_jobs=1)
        fits.append(
            {
                "fold": fold,
                "test_people": sorted(set(groups[test])),
                "train_frames": int(train.size),
                "fit_seconds": round(fit_time, 1),
                "n_features": int(solver.verifier_.feature_kinds_.size),
                "mined_negatives": int(solver.n_mined_negatives_),
                "order": [solver.model_.names[solver.subset_[m]] for m in solver.order_],
                "windowed_depths": int((solver.anchors_ >= 0).sum()),
            }
        )
        held = test[complete[test]]
        rng = np.random.RandomState(args.seed + fold)
        frames, labels = markers_to_frames(arrays[held], random_state=rng)
        persons = groups[held]
        rows += _case(solver, "complete", frames, labels, persons, fold, args.repeats)
        gf, gl = add_ghosts(frames, labels, 3, mode="volume", random_state=rng)
        rows += _case(solver, "3 volume ghosts", gf, gl, persons, fold, args.repeats)
        nf, nl = add_ghosts(frames, labels, 3, mode="near", random_state=rng)
        rows += _case(solver, "3 near ghosts", nf, nl, persons, fold, args.repeats)
        missing = occlude(arrays[held], 1, random_state=rng)
        mf, ml = markers_to_frames(missing, random_state=rng)
        rows += _case(solver, "1 marker missing", mf, ml, persons, fold, args.repeats)
        mgf, mgl = add_ghosts(mf, ml, 3, mode="volume", random_state=rng)
        rows += _case(solver, "1 marker missing + 3 volume ghosts", mgf, mgl, persons, fold, args.repeats)
        real = test[one_missing[test]]
        if real.size:
            rf, rl = markers_to_frames(arrays[real], random_state=rng)
            rf, rl = add_ghosts(rf, rl, 3, mode="volume", random_state=rng)
            rows += _case(solver, "real gap (1 missing) + 3 volume ghosts", rf, rl, groups[real], fold, args.repeats)
        print(f"fold {fold}: fitted in {fit_time:.1f} s, {fits[-1]['n_features']} features", flush=True)
    return pd.DataFrame(rows), fits


def _pooled(table):
    """Frames-weighted totals over the folds (speed: total frames / total time)."""
    out = []
    for (case, scope), part in table.groupby(["case", "scope"], sort=False):
        w = part["frames"].to_numpy(float)
        row = {"fold": "all", "case": case, "scope": scope, "frames": int(w.sum())}
        for col in ("right", "wrong", "no_answer", "none_accepted", "ambiguous", "budget"):
            row[col] = float(np.sum(part[col] * w) / w.sum())
        fps = part["frames_per_s"].to_numpy(float)
        row["frames_per_s"] = float(w.sum() / np.sum(w / fps)) if np.all(np.isfinite(fps)) else np.nan
        row["nodes_median"] = float(part["nodes_median"].median())
        row["nodes_p99"] = float(part["nodes_p99"].max())
        out.append(row)
    return pd.DataFrame(out)


def _markdown(table, pooled, fits, meta):
    pct = lambda x: f"{100 * x:.2f}"  # noqa: E731
    lines = [
        "# PartialSolver benchmark: full 15-marker solver on gait-mcgill",
        "",
        f"- date: {meta['date']}",
        f"- machine: {meta['cpu']}, nproc {meta['nproc']}; Python {meta['python']}, numba {meta['numba']}, "
        f"scikit-learn {meta['sklearn']}",
        f"- command: `{meta['command']}`",
        f"- protocol: GroupKFold({meta['folds']}) by person; training without `{MISLABELED_TRIAL}`; "
        "solver = `PartialSolver()` defaults, fitted with `groups`; held-out frames shuffled.",
        f"- verifier: `{meta['verifier']}`",
        "- speed: `search()` on one core (`n_jobs=1`, one numba thread), JIT warmed by a first search "
        f"on the same frames before timing, best of {meta['repeats']} timed runs (shared machine); "
        "nodes = candidate points tried per frame.",
        "- no answer = none accepted / ambiguous (2+ accepted) / node budget; 'without HC040A' drops "
        "that person's frames from the held-out set.",
        "",
        "## Fits",
        "",
        "| fold | held-out people | features | mined negatives | windowed depths | fit (s, 2 threads) |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for f in fits:
        lines.append(
            f"| {f['fold']} | {', '.join(f['test_people'])} | {f['n_features']} | {f['mined_negatives']} | "
            f"{f['windowed_depths']} / 15 | {f['fit_seconds']} |"
        )
    cols = "| fold | scope | frames | right % | wrong % | no answer % (none / ambiguous / budget) | frames/s | nodes median | nodes p99 |"
    for case in table["case"].unique():
        lines += ["", f"## {case}", "", cols, "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
        for _, r in pd.concat([table[table.case == case], pooled[pooled.case == case]]).iterrows():
            fps = "" if not np.isfinite(r.frames_per_s) else f"{r.frames_per_s:,.0f}"
            lines.append(
                f"| {r.fold} | {r.scope} | {r.frames} | {pct(r.right)} | {pct(r.wrong)} | "
                f"{pct(r.no_answer)} ({pct(r.none_accepted)} / {pct(r.ambiguous)} / {pct(r.budget)}) | "
                f"{fps} | {r.nodes_median:.0f} | {r.nodes_p99:.0f} |"
            )
    lines += [
        "",
        "## Reading these tables",
        "",
        f"- `{MISLABELED_TRIAL}` is left out of training only; its frames stay in the held-out set "
        f"of the fold that holds {UNUSUAL_PERSON} (the 'all' rows), so that fold's 'all' row labels them against "
        "a probable mislabel.",
        "- 3 near ghosts (10-60 mm from a marker) are expected to be ambiguous: such a ghost is as good as the "
        "marker it sits next to.",
        "- 1 marker missing: a 14-point cloud cannot hold a 15-marker labeling, so these frames never get an "
        "answer; with 3 volume ghosts a ghost can take the missing marker's place, and 'wrong' counts those "
        "answers.",
        "- Speed varies with the load of the shared machine: the same search measured 12.7k and 24.8k frames/s "
        "at different times of one session; compare rows of one run, and nodes (deterministic) across runs.",
        "- `solver-tolerance-1.md` (if present) is the same protocol with verifier tolerance 1: faster and more "
        "robust to stray points, but it rejects more frames of unusual people.",
        "",
    ]
    return "\n".join(lines)


def _rewrite_markdown(stem, out):
    """Regenerate ``<stem>.md`` from ``<stem>.json`` (after editing this script's text, without a rerun)."""
    with open(out / f"{stem}.json") as fh:
        saved = json.load(fh)
    rows = pd.DataFrame(saved["rows"])
    table, pooled = rows[rows["fold"] != "all"], rows[rows["fold"] == "all"]
    (out / f"{stem}.md").write_text(_markdown(table, pooled, saved["fits"], saved["meta"]))


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--output", default="benchmarks/results/", help="folder for solver.md/.csv/.json")
    parser.add_argument("--data", default=None, help="gait-mcgill folder (default: the package's lookup)")
    parser.add_argument("--folds", type=int, default=4)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--fit-jobs", type=int, default=2, help="threads for fitting (timing is always 1)")
    parser.add_argument("--repeats", type=int, default=3, help="timed searches per case; the best is kept")
    parser.add_argument(
        "--tolerance", type=float, default=None,
        help="verifier tolerance instead of the default verifier's (the trade-off with stray points)",
    )
    parser.add_argument("--tag", default="", help="suffix of the result files, e.g. 'tolerance-1'")
    parser.add_argument("--markdown-only", action="store_true", help="rewrite the .md from the saved .json, no run")
    args = parser.parse_args(argv)
    if args.markdown_only:
        _rewrite_markdown("solver" + (f"-{args.tag}" if args.tag else ""), Path(args.output))
        return
    meta = {
        "date": datetime.datetime.now().astimezone().isoformat(timespec="seconds"),
        "cpu": cpu_model(),
        "nproc": os.cpu_count(),
        "python": platform.python_version(),
        "numba": numba.__version__,
        "sklearn": sklearn.__version__,
        "command": " ".join(["python"] + sys.argv),
        "folds": args.folds,
        "repeats": args.repeats,
        "verifier": repr(_default_verifier() if args.tolerance is None else _default_verifier().set_params(tolerance=args.tolerance)),
        "solver_defaults": {k: repr(v) for k, v in PartialSolver().get_params(deep=False).items()},
    }
    table, fits = run(args)
    pooled = _pooled(table)
    out = Path(args.output)
    out.mkdir(parents=True, exist_ok=True)
    stem = "solver" + (f"-{args.tag}" if args.tag else "")
    pd.concat([table, pooled]).to_csv(out / f"{stem}.csv", index=False)
    with open(out / f"{stem}.json", "w") as fh:
        json.dump({"meta": meta, "fits": fits, "rows": pd.concat([table, pooled]).to_dict(orient="records")}, fh, indent=1, default=str)
    (out / f"{stem}.md").write_text(_markdown(table, pooled, fits, meta))
    print((out / f"{stem}.md").read_text())


if __name__ == "__main__":
    main()

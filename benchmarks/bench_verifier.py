"""Held-out-person measurement of the verifier on the real gait captures (issue 3).

For every split of the people (``GroupKFold(n_splits=4)`` and, by default,
also leave-one-person-out) a full 15-marker :class:`GeometricAdaBoostVerifier`
with its default parameters is fit on the training people's walking frames
(``make_verifier_table(..., mirror=HELEN_HAYES.mirror)``, ``groups=`` the
person of every row; the trial ``HC040A/Straight/HC040A14``, which carries a
known LHEE/LTOE mislabel, is never trained on). Then, on every held-out
person's complete frames:

* TPR: share of the correct labelings accepted;
* swap: share of *all* 105 one-swap labelings (severity 2) of each frame
  accepted (exhaustive, not sampled);
* mirror: share of the full left-right mirror labelings accepted;
* random: share of ``permute_labels(..., "random")`` labelings accepted
  (``--n-random`` draws per frame).

The trial HC040A14 is scored on its own row when its person is held out,
and the pooled figures are given with it, without it, and without the person
HC040A. The bar of the issue: TPR >= 99.5 %, every acceptance <= 0.1 %.

Run from the repository root::

    python benchmarks/bench_verifier.py                # both schemes, ~3 min on 2 cores
    python benchmarks/bench_verifier.py --cv group4    # GroupKFold(4) only

It writes ``verifier.md`` (tables), ``verifier.csv`` (one row per split and
held-out person) and ``verifier.json`` (settings, machine, pooled numbers)
into ``--output``.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import json
import os
import platform
import sys
import time
import warnings
from itertools import combinations
from pathlib import Path

import numpy as np
import pandas as pd
import sklearn
from sklearn.model_selection import GroupKFold, LeaveOneGroupOut

import sklearn_mocap
from sklearn_mocap.datasets import gait_mcgill_path, load_gait
from sklearn_mocap.features import FeaturePool
from sklearn_mocap.markers import HELEN_HAYES
from sklearn_mocap.simulation import mirror_swap, permute_labels
from sklearn_mocap.verifier import GeometricAdaBoostVerifier, make_verifier_table

BAD_TRIAL = "HC040A/Straight/HC040A14"
BAD_PERSON = "HC040A"
TPR_BAR = 0.995
ACCEPTANCE_BAR = 0.001


def machine_info() -> dict:
    cpu = "unknown"
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return {
        "nproc": os.cpu_count(),
        "cpu": cpu,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scikit-learn": sklearn.__version__,
        "sklearn-mocap": sklearn_mocap.__version__,
    }


def all_swaps(arr: np.ndarray) -> tuple[np.ndarray, list]:
    """Every labeling of each frame with exactly two markers' points exchanged."""
    n_markers = arr.shape[1]
    pairs = list(combinations(range(n_markers), 2))
    out = np.empty((len(pairs), *arr.shape))
    for k, (i, j) in enumerate(pairs):
        perm = np.arange(n_markers)
        perm[[i, j]] = perm[[j, i]]
        out[k] = arr[:, perm]
    return out, pairs  # out[k, f]: pair k on frame f


def accepted(verifier, rows: np.ndarray) -> np.ndarray:
    flat = rows.reshape(-1, rows.shape[-2] * 3)
    return verifier.predict(flat).astype(bool)


def evaluate(verifier, arr, rng, n_random, names):
    """Acceptance counts of one held-out set of complete frames."""
    n = len(arr)
    swaps, pairs = all_swaps(arr)
    swap_ok = accepted(verifier, swaps).reshape(len(pairs), n)
    per_pair = swap_ok.sum(axis=1)
    worst = [
        f"{names[pairs[k][0]]}<->{names[pairs[k][1]]}:{per_pair[k]}"
        for k in np.argsort(-per_pair)[:3]
        if per_pair[k] > 0
    ]
    random_rows = np.concatenate([permute_labels(arr, "random", random_state=rng)[0] for _ in range(n_random)])
    return {
        "n_frames": n,
        "tpr_accepted": int(accepted(verifier, arr).sum()),
        "swap_total": int(swap_ok.size),
        "swap_accepted": int(swap_ok.sum()),
        "mirror_accepted": int(accepted(verifier, mirror_swap(arr, HELEN_HAYES.mirror)).sum()),
        "random_total": int(len(random_rows)),
        "random_accepted": int(accepted(verifier, random_rows).sum()),
        "swap_pairs_accepted": "; ".join(worst),
    }


def rejected_frames(verifier, frames, frame_index, limit=5):
    """Correct labelings the verifier rejects: frame index and the weak classifiers that reject."""
    rejected = np.flatnonzero(verifier.predict(frames.reshape(len(frames), -1)) == 0)
    if rejected.size == 0:
        return ""
    pool = FeaturePool(verifier.feature_kinds_, verifier.feature_markers_, n_markers=frames.shape[1])
    values = pool.evaluate(frames[rejected[:limit]], axis=verifier.vertical_axis_)
    outside = ~((values >= verifier.feature_lower_) & (values <= verifier.feature_upper_))
    names = (verifier.features_["kind"] + " " + verifier.features_["markers"]).to_numpy()
    listed = [f"{frame_index[r]}: {', '.join(names[o])}" for r, o in zip(rejected, outside)]
    more = f" (+{rejected.size - limit} more)" if rejected.size > limit else ""
    return "; ".join(listed) + more


def run_split(data, complete, train_people, test_people, args, scheme, fold):
    arr, groups, trials = data.marker_arrays, data.groups, data.trials
    train = np.isin(groups, train_people) & (trials != BAD_TRIAL)
    X, y, w, details = make_verifier_table(
        arr[train], mirror=HELEN_HAYES.mirror, random_state=args.seed, return_details=True
    )
    row_groups = groups[train][details.frame]
    verifier = GeometricAdaBoostVerifier(markers=HELEN_HAYES, random_state=args.seed, n_jobs=args.n_jobs)
    start = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        verifier.fit(X, y, w, groups=row_groups)
    fit_time = time.perf_counter() - start
    fit_warning = "; ".join(str(c.message).split(":")[0] for c in caught)
    # Where the training negatives the ensemble still accepts come from.
    negatives = X[y == 0]
    still = verifier.predict(negatives) == 1
    complete_rows = ~np.isnan(negatives).any(axis=1)
    common = {
        "scheme": scheme,
        "fold": fold,
        "train_people": len(train_people),
        "train_rows": len(y),
        "n_selected": int(verifier.feature_kinds_.size),
        "train_false_acceptance": verifier.distinguishable_false_acceptance_,
        "train_FA_complete_rows": float(still[complete_rows].mean()),
        "train_FA_partial_rows": float(still[~complete_rows].mean()),
        "fit_time_s": fit_time,
        "fit_warning": fit_warning,
    }
    rows = []
    rng = np.random.RandomState(args.seed + 1000 * fold)
    for person in test_people:
        subsets = [(person, (groups == person) & (trials != BAD_TRIAL))]
        if np.any((groups == person) & (trials == BAD_TRIAL)):
            subsets.append((BAD_TRIAL, trials == BAD_TRIAL))
        for label, mask in subsets:
            frames = arr[mask & complete]
            if len(frames) == 0:
                continue
            rows.append({**common, "held_out": label, "person": person,
                         **evaluate(verifier, frames, rng, args.n_random, HELEN_HAYES.names),
                         "incomplete_frames": int(np.count_nonzero(mask & ~complete)),
                         "rejected_frames": rejected_frames(verifier, frames, data.frame_index[mask & complete])})
    return rows, verifier


def rates(df: pd.DataFrame) -> pd.DataFrame:
    out = pd.DataFrame({"held_out": df["held_out"]}) if "held_out" in df else pd.DataFrame(index=df.index)
    out["frames"] = df["n_frames"]
    if "incomplete_frames" in df:
        out["with gaps (not scored)"] = df["incomplete_frames"]
    out["TPR"] = df["tpr_accepted"] / df["n_frames"]
    out["swap"] = df["swap_accepted"] / df["swap_total"]
    out["mirror"] = df["mirror_accepted"] / df["n_frames"]
    out["random"] = df["random_accepted"] / df["random_total"]
    return out


def pooled(df: pd.DataFrame, label: str) -> dict:
    s = df[["n_frames", "tpr_accepted", "swap_total", "swap_accepted", "mirror_accepted",
            "random_total", "random_accepted"]].sum()
    r = rates(df)
    res = {
        "set": label,
        "frames": int(s.n_frames),
        "TPR": s.tpr_accepted / s.n_frames,
        "lowest row TPR": r["TPR"].min(),
        "swap": s.swap_accepted / s.swap_total,
        "highest row swap": r["swap"].max(),
        "mirror": s.mirror_accepted / s.n_frames,
        "random": s.random_accepted / s.random_total,
    }
    res["meets bar"] = bool(
        res["TPR"] >= TPR_BAR and max(res["swap"], res["mirror"], res["random"]) <= ACCEPTANCE_BAR
    )
    return res


def summarise(df: pd.DataFrame) -> list[dict]:
    return [
        pooled(df, "all held-out frames, HC040A14 included"),
        pooled(df[df.held_out != BAD_TRIAL], "HC040A14 left out"),
        pooled(df[df.person != BAD_PERSON], "person HC040A left out"),
    ]


def pct(x, digits=2):
    return f"{100 * x:.{digits}f} %"


def markdown(results: pd.DataFrame, summaries: dict, meta: dict) -> str:
    lines = [
        "# Verifier on held-out people (gait-mcgill, walking trials)",
        "",
        f"Date: {meta['date']}  ",
        f"Machine: {meta['machine']['nproc']} CPUs (`nproc`), {meta['machine']['cpu']}; "
        f"Python {meta['machine']['python']}, NumPy {meta['machine']['numpy']}, "
        f"scikit-learn {meta['machine']['scikit-learn']}  ",
        f"Command: `{meta['command']}`  ",
        f"Data: {meta['data']['frames']} walking frames of {meta['data']['people']} people "
        f"({meta['data']['complete']} complete)",
        "",
        "Verifier: `GeometricAdaBoostVerifier(markers=HELEN_HAYES, random_state="
        f"{meta['seed']})`, all other parameters default; training table "
        "`make_verifier_table(train_frames, mirror=HELEN_HAYES.mirror, random_state="
        f"{meta['seed']})` with `groups=` the person of every row; the trial {BAD_TRIAL} "
        "(known LHEE/LTOE mislabel) is never trained on.",
        "",
        "Held-out metrics, on complete frames of people the fit never saw: **TPR** = correct "
        "labelings accepted; **swap** = all 105 one-swap labelings (severity 2) of every frame, "
        "exhaustively; **mirror** = the full left-right mirror labeling; **random** = "
        f"{meta['n_random']} labelings per frame with a random severity "
        "(`permute_labels(..., 'random')`). "
        f"Bar of the issue: TPR >= {pct(TPR_BAR, 1)}, every acceptance <= {pct(ACCEPTANCE_BAR, 1)}.",
        "",
        "Per split: `n_selected` weak classifiers; `train_FA` = "
        "`distinguishable_false_acceptance_`, the share of the training negatives the ensemble "
        "still accepts, split into complete rows (15 markers) and the partial-substitution rows "
        "(2-14 markers, the states a tree search passes through); when it stays above "
        "`target_false_acceptance` the fit warns (`fit_warning`). Fit time is wall clock on a "
        "machine shared with other work.",
        "",
    ]
    fmt = {"TPR": pct, "lowest row TPR": pct, "swap": lambda x: pct(x, 3), "highest row swap": lambda x: pct(x, 3),
           "mirror": lambda x: pct(x, 3), "random": lambda x: pct(x, 3)}
    for scheme, summary in summaries.items():
        part = results[results.scheme == scheme]
        lines += [f"## {scheme}", "", "### Pooled over all held-out people", ""]
        lines.append(_table(pd.DataFrame(summary), fmt))
        lines += ["", "### Per split", ""]
        per_fold = part.groupby("fold").agg(
            train_people=("train_people", "first"), held_out=("person", lambda p: ", ".join(sorted(set(p)))),
            n_selected=("n_selected", "first"), fit_time_s=("fit_time_s", "first"),
            train_FA=("train_false_acceptance", "first"),
            train_FA_complete=("train_FA_complete_rows", "first"),
            train_FA_partial=("train_FA_partial_rows", "first"),
            fit_warning=("fit_warning", "first"),
        ).reset_index()
        per_fold["fit_time_s"] = per_fold["fit_time_s"].map(lambda t: f"{t:.1f}")
        for col in ("train_FA", "train_FA_complete", "train_FA_partial"):
            per_fold[col] = per_fold[col].map(lambda t: pct(t, 3))
        lines.append(_table(per_fold, {}))
        lines += ["", "### Per held-out person", ""]
        table = pd.concat([part[["fold"]], rates(part)], axis=1)
        table["swap pairs accepted (pair:count, top 3)"] = part["swap_pairs_accepted"].replace("", "-")
        table["rejected correct frames (frame: rejecting features)"] = part["rejected_frames"].replace("", "-")
        lines.append(_table(table, fmt))
        lines.append("")
    return "\n".join(lines) + "\n"


def _table(df: pd.DataFrame, fmt: dict) -> str:
    cols = list(df.columns)
    out = ["| " + " | ".join(str(c) for c in cols) + " |", "|" + "|".join("---" for _ in cols) + "|"]
    for _, row in df.iterrows():
        cells = []
        for c in cols:
            v = row[c]
            if c in fmt:
                cells.append(fmt[c](v))
            elif isinstance(v, (bool, np.bool_)):
                cells.append("yes" if v else "**no**")
            else:
                cells.append(str(v))
        out.append("| " + " | ".join(cells) + " |")
    return "\n".join(out)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--data", default=None, help="gait-mcgill folder (default: gait_mcgill_path())")
    parser.add_argument("--output", default="benchmarks/results/", help="folder for verifier.{md,csv,json}")
    parser.add_argument("--cv", choices=["group4", "logo", "both"], default="both")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--n-random", type=int, default=10, help="random-severity labelings per frame")
    parser.add_argument("--n-jobs", type=int, default=-1, help="threads of the verifier's kernels")
    args = parser.parse_args(argv)

    path = Path(args.data) if args.data else gait_mcgill_path(required=True)
    data = load_gait(path, trial_types=("Straight", "Turn"))
    complete = ~np.isnan(data.marker_arrays).any(axis=(1, 2))
    people = np.array(data.subjects)

    # Compile the kernels before anything is timed.
    warm = np.flatnonzero(data.groups == people[0])[:20]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        Xw, yw, ww = make_verifier_table(data.marker_arrays[warm], mirror=HELEN_HAYES.mirror, random_state=0)
        GeometricAdaBoostVerifier(markers=HELEN_HAYES, n_jobs=args.n_jobs).fit(Xw, yw, ww).predict(Xw)

    schemes = {}
    if args.cv in ("group4", "both"):
        schemes["GroupKFold(n_splits=4) by person"] = GroupKFold(n_splits=4)
    if args.cv in ("logo", "both"):
        schemes["Leave one person out"] = LeaveOneGroupOut()
    rows, summaries = [], {}
    for scheme, cv in schemes.items():
        scheme_rows = []
        for fold, (train_idx, test_idx) in enumerate(cv.split(people, groups=people)):
            r, _ = run_split(data, complete, people[train_idx], people[test_idx], args, scheme, fold)
            scheme_rows += r
            for row in r:
                print(f"{scheme} fold {fold} {row['held_out']:>25}: TPR {row['tpr_accepted'] / row['n_frames']:.4f} "
                      f"swap {row['swap_accepted'] / row['swap_total']:.5f} "
                      f"mirror {row['mirror_accepted'] / row['n_frames']:.4f} "
                      f"random {row['random_accepted'] / row['random_total']:.5f} "
                      f"n_sel {row['n_selected']} fit {row['fit_time_s']:.1f}s", flush=True)
        summaries[scheme] = summarise(pd.DataFrame(scheme_rows))
        rows += scheme_rows
    results = pd.DataFrame(rows)

    meta = {
        "date": _dt.datetime.now().astimezone().isoformat(timespec="seconds"),
        "machine": machine_info(),
        "command": "python " + " ".join([sys.argv[0]] + (sys.argv[1:] if argv is None else list(argv))),
        "seed": args.seed,
        "n_random": args.n_random,
        "n_jobs": args.n_jobs,
        "data": {"path": str(path), "frames": int(len(complete)), "complete": int(complete.sum()),
                 "people": len(people)},
        "bar": {"tpr": TPR_BAR, "acceptance": ACCEPTANCE_BAR},
        "summary": summaries,
    }
    out = Path(args.output)
    out.mkdir(parents=True, exist_ok=True)
    results.to_csv(out / "verifier.csv", index=False)
    (out / "verifier.json").write_text(json.dumps(meta, indent=2, default=float) + "\n")
    (out / "verifier.md").write_text(markdown(results, summaries, meta))
    print(f"wrote {out / 'verifier.md'}, verifier.csv, verifier.json")


if __name__ == "__main__":
    main()

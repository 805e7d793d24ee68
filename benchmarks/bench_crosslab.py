"""Cross-lab benchmark (issue 28): fit on one lab's people, label another lab's walking frames.

Two labs, both Vicon with the 15 Helen Hayes markers, each labeled by the lab
that recorded it:

* ``mcgill-to-gea``: a default ``MarkerLabeler`` fitted on every walking frame
  of the 12 gait-mcgill people (:func:`~sklearn_mocap.datasets.load_gait`,
  model markers and, labeled ``-1``, the frames' other recorded points, as
  ``fitted.training_clutter`` hands them over; the probable mislabel
  HC040A/Straight/HC040A14 left out of training, as in every benchmark), and
  asked to label the 9 gait-gea people
  (:func:`~sklearn_mocap.datasets.load_gait_gea`);
* ``gea-to-mcgill``: the other way round, fitted on the 9 gait-gea people
  (every frame, with their clutter), tested on the 12 gait-mcgill people
  (HC040A14 among the test frames).

Test frames, drawn once per direction from ``--seed`` (the same points for
every method): ``--frames`` complete frames (all 15 markers present) sampled
without replacement from all of the test lab's walking frames, the source of
every simulated condition, and ``--frames`` frames sampled likewise for the
raw clouds. Conditions:

* ``o0``: the 15 model markers, turned about the vertical axis and moved,
  points shuffled;
* ``o4``: 4 of them removed at random (uniform);
* ``o4-near3``: the same plus 3 ghosts near markers: each a copy of a random
  point of the frame moved 100 mm in a random direction (an isotropic
  normal draw), ``add_ghosts(mode='near', scale=100)``;
* ``real``: the raw clouds as recorded (gait-gea: 64-82 points a frame, the
  model markers among the lab's other markers a few centimetres away),
  points shuffled, nothing added.

Reported per direction, condition and method: FA, FO, recall of present
markers and ghost rejection (:mod:`sklearn_mocap.metrics`), pooled, per
person and (ours) per marker; the wrong labels of ours on raw clouds by the
true name of the point they went to; frames/s of ``predict`` on the whole
condition on one core (numba, BLAS and joblib on one thread, after a warm-up
call; CPU time of the process), and for ours the CPU time of every frame labeled alone (median, 99th
percentile, maximum; ``--no-frame-times`` skips this second pass). The peers
of ``peers.py`` (``--peers``) are fitted on the same training frames (model
markers only) and label the same frames.

    python benchmarks/bench_crosslab.py              # 2 directions x 4 conditions x 600 frames
    python benchmarks/bench_crosslab.py --quick      # 60 frames, two peers, every 8th training frame: a smoke run

The fitted labelers come from ``fitted.py``'s cache (a fit on all 12
gait-mcgill people takes about 4 minutes on 2 cores). Results:
``benchmarks/results/crosslab.md``, ``crosslab.csv`` (every rate: pooled,
per person, per marker), ``crosslab.frames.csv`` (ours, every frame: its
points, time, right and wrong labels) and ``crosslab.wrong.csv`` (ours, every
wrong label on raw clouds); ``--quick`` writes ``crosslab-quick.*``. A run of
some ``--directions`` replaces their rows in these files and keeps the other
direction's, so the two directions can run as two processes side by side;
``crosslab.md`` is rebuilt from the files (``--report-only``: only that), with ``crosslab.notes.md`` (the
diagnosis, written by hand from the numbers) at its end.
"""

from __future__ import annotations

import argparse
import fcntl
import sys
import tempfile
import time
from datetime import datetime
from pathlib import Path

import numpy as np
import pandas as pd
from threadpoolctl import threadpool_limits

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from bench_peers import DESCRIPTIONS, METHODS  # noqa: E402
from common import labeling_rates, load_average, machine, markdown_table  # noqa: E402
from fitted import fitted_labeler, training_clutter  # noqa: E402
from frozen import MISLABELED_TRIAL, _condition_seed  # noqa: E402

from sklearn_mocap.datasets import gait_gea_path, gait_mcgill_path, load_gait, load_gait_gea  # noqa: E402
from sklearn_mocap.io import read_c3d  # noqa: E402
from sklearn_mocap.metrics import ghost_rejection_rate, labeling_report  # noqa: E402
from sklearn_mocap.simulation import simulate_frames  # noqa: E402
from sklearn_mocap.utils import numba_threads  # noqa: E402

#: direction -> (the lab fitted on, the lab tested on)
DIRECTIONS = {"mcgill-to-gea": ("gait-mcgill", "gait-gea"), "gea-to-mcgill": ("gait-gea", "gait-mcgill")}
#: condition -> (occlusions, ghosts, ghost mode, ghost scale in mm); ``None``: the raw clouds.
CONDITIONS = {
    "o0": (0, 0, "near", None),
    "o4": (4, 0, "near", None),
    "o4-near3": (4, 3, "near", 100.0),
    "real": None,
}
#: The peers run by default: every default peer of ``bench_peers.py``.
DEFAULT_PEERS = ("template-mean", "template-poses", "point-classifier", "distance-range", "distance-range-best-fit")
OURS = "sklearn-mocap"
N_MARKERS = 15
WARM_UP_FRAMES = 20


def load_lab(name):
    """``(data, root)`` of one lab's walking trials, 15-marker model."""
    if name == "gait-mcgill":
        return load_gait(trial_types=("Straight", "Turn")), gait_mcgill_path(required=True)
    return load_gait_gea(), gait_gea_path(required=True)


def training_rows(data, step=1):
    """Rows to fit on: every walking frame (every ``step``-th) but those of the probable mislabel."""
    return np.flatnonzero(np.asarray(data.trials) != MISLABELED_TRIAL)[::step]


def point_names(data, root, rows):
    """The trajectory name of every point of the raw clouds of ``rows``, in the clouds' order."""
    captures, names = {}, []
    for i in rows:
        trial = str(data.trials[i])
        if trial not in captures:
            captures[trial] = read_c3d(root / f"{trial}.c3d", markers=data.model)
        names.append(np.array(captures[trial].point_names(int(data.frame_index[i]))))
    return names


def test_conditions(data, root, direction: int, n_frames: int, seed: int) -> dict:
    """The frozen test frames of one direction: condition -> dict(frames, labels, rows, names)."""
    complete = np.flatnonzero(~np.isnan(data.marker_arrays[:, :, 0]).any(axis=1))
    rng = np.random.default_rng(_condition_seed(seed, direction, "source"))
    source = np.sort(rng.choice(complete, min(n_frames, len(complete)), replace=False))
    conditions = {}
    for name, spec in CONDITIONS.items():
        if spec is None:
            rng = np.random.default_rng(_condition_seed(seed, direction, name))
            rows = np.sort(rng.choice(len(data.frames), min(n_frames, len(data.frames)), replace=False))
            names = point_names(data, root, rows)
            frames, labels, shuffled = [], [], []
            for i, row_names in zip(rows, names):
                # The file's trajectory order gives the labels away: shuffle.
                order = rng.permutation(len(data.frames[i]))
                frames.append(np.ascontiguousarray(data.frames[i][order], dtype=np.float64))
                labels.append(np.asarray(data.labels[i])[order].astype(np.int64))
                shuffled.append(row_names[order])
            conditions[name] = dict(frames=frames, labels=labels, rows=rows, names=shuffled)
            continue
        n_occ, n_ghosts, mode, scale = spec
        frames, labels = simulate_frames(
            data.marker_arrays[source], n_occlusions=n_occ, n_ghosts=n_ghosts, ghost_mode=mode,
            ghost_scale=scale, rigid_motion=True, vertical_axis=data.model.axis,
            random_state=_condition_seed(seed, direction, name),
        )
        conditions[name] = dict(frames=frames, labels=labels, rows=source, names=None)
    return conditions


def fit_methods(train, peers, n_jobs, step):
    """Ours from ``fitted.py``'s cache and every peer, fitted on the training lab's walking frames."""
    rows = training_rows(train, step)
    groups = np.asarray(train.groups)[rows]
    tic = time.perf_counter()
    ours = fitted_labeler(train.marker_arrays[rows], groups, clutter=training_clutter(train, rows),
                          n_jobs=n_jobs, random_state=0)
    print(f"  {OURS}: fit {ours.fit_seconds_:.0f} s (from the cache: {time.perf_counter() - tic:.0f} s)", flush=True)
    methods, fit_seconds = {OURS: ours.set_params(n_jobs=1)}, {OURS: ours.fit_seconds_}
    fit_seconds["train frames"] = len(rows)
    for name in peers:
        with threadpool_limits(1), numba_threads(1):
            tic = time.perf_counter()
            methods[name] = METHODS[name](0).fit(train.marker_arrays[rows], groups=groups)
            fit_seconds[name] = time.perf_counter() - tic
        print(f"  {name}: fit {fit_seconds[name]:.1f} s", flush=True)
    return methods, fit_seconds


def label(model, condition, frame_times: bool):
    """``(labels, CPU seconds of the whole batch, CPU seconds of every frame alone or None)`` on one core.

    CPU time of the process (every library on one thread), not wall time: on a shared machine
    another job's load does not count into a frame's time.
    """
    frames = condition["frames"]
    with threadpool_limits(1), numba_threads(1):
        model.predict(frames[:WARM_UP_FRAMES])
        tic = time.process_time()
        labels = model.predict(frames)
        seconds = time.process_time() - tic
        times = None
        if frame_times:
            times = np.empty(len(frames))
            for k, frame in enumerate(frames):
                tic = time.process_time()
                model.predict([frame])
                times[k] = time.process_time() - tic
    return labels, seconds, times


def rates(truth, predicted) -> dict:
    """FA, FO, recall and ghost rejection, in %."""
    return {**labeling_rates(truth, predicted, N_MARKERS),
            "ghost rejection %": 100 * ghost_rejection_rate(truth, predicted)}


def score_rows(direction, method, condition_name, condition, test, predicted, seconds, times):
    """The pooled row, one row per person and (ours) one per marker."""
    truth = condition["labels"]
    persons = np.asarray(test.groups)[condition["rows"]]
    base = {"direction": direction, "method": method, "condition": condition_name}
    pooled = {**base, "scope": "pooled", "key": "all", "frames": len(truth), **rates(truth, predicted),
              "frames/s": len(truth) / seconds}
    if times is not None:
        ms = 1000 * times
        pooled.update({"median ms": np.median(ms), "p99 ms": np.percentile(ms, 99), "max ms": ms.max(),
                       "frames/s alone": len(ms) / times.sum()})
    rows = [pooled]
    for person in sorted(set(persons)):
        keep = np.flatnonzero(persons == person)
        rows.append({**base, "scope": "person", "key": person, "frames": len(keep),
                     **rates([truth[k] for k in keep], [predicted[k] for k in keep])})
    if method == OURS:
        report = labeling_report(truth, predicted, test.marker_names)
        for marker in test.marker_names:
            r = report.loc[marker]
            rows.append({**base, "scope": "marker", "key": marker, "FA %": r["FA %"], "FO %": r["FO %"],
                         "recall %": r["recall %"], "present": r["present"], "wrong": r["FA #"]})
    return rows


def frame_rows(direction, condition_name, condition, test, predicted, times):
    """Ours, one row per frame: who, how many points, the time alone, right and wrong labels."""
    rows = []
    for k, (truth, pred) in enumerate(zip(condition["labels"], predicted)):
        row = condition["rows"][k]
        rows.append({
            "direction": direction, "condition": condition_name, "person": test.groups[row],
            "trial": test.trials[row], "frame": int(test.frame_index[row]), "points": len(truth),
            "ms": np.nan if times is None else 1000 * times[k],
            "present": int((truth >= 0).sum()), "right": int(((pred == truth) & (truth >= 0)).sum()),
            "wrong": int(((pred != truth) & (pred >= 0)).sum()),
        })
    return rows


def wrong_label_rows(direction, condition, test, predicted):
    """Ours on raw clouds: every wrong label as (label given, true name of the point)."""
    rows = []
    for truth, pred, names, row in zip(condition["labels"], predicted, condition["names"], condition["rows"]):
        for p in np.flatnonzero((pred >= 0) & (pred != truth)):
            rows.append({"direction": direction, "person": test.groups[row],
                         "label": test.marker_names[pred[p]], "point": names[p],
                         "point is a model marker": bool(truth[p] >= 0)})
    return rows


def run_direction(direction, index, labs, args, progress=None):
    """Fit on one lab, label the other's frozen frames with every method; the rows of every table.

    ``progress(scores, frames, wrong)``, if given, gets the rows so far after every condition.
    """
    train_name, test_name = DIRECTIONS[direction]
    (train, _), (test, test_root) = labs[train_name], labs[test_name]
    print(f"[{direction}] fitting on {train_name} ({len(train.subjects)} people)", flush=True)
    methods, fit_seconds = fit_methods(train, args.peers, args.n_jobs, args.train_step)
    conditions = test_conditions(test, test_root, index, args.frames, args.seed)
    scores, frames, wrong = [], [], []
    for name, condition in conditions.items():
        for method, model in methods.items():
            ours = method == OURS
            predicted, seconds, times = label(model, condition, ours and args.frame_times)
            scores += score_rows(direction, method, name, condition, test, predicted, seconds, times)
            if ours:
                frames += frame_rows(direction, name, condition, test, predicted, times)
                if name == "real":
                    wrong += wrong_label_rows(direction, condition, test, predicted)
            row = next(r for r in scores[::-1] if r["scope"] == "pooled")
            print(f"  {name:>9} {method:>24}: FA {row['FA %']:.2f} % recall {row['recall %']:.1f} % "
                  f"{row['frames/s']:.0f} frames/s", flush=True)
        for row in scores:
            row["fit s"] = fit_seconds[row["method"]]
            row["train frames"] = fit_seconds["train frames"]
        if progress is not None:
            progress(scores, frames, wrong)
    return scores, frames, wrong


def _merge(path: Path, rows: list, directions) -> pd.DataFrame:
    """``rows`` with the rows of ``path`` of the other directions (a run of some directions keeps the others')."""
    new = pd.DataFrame(rows) if rows else pd.DataFrame({"direction": []})
    if path.exists():
        old = pd.read_csv(path, dtype={"key": str, "person": str})
        new = pd.concat([old[~old.direction.isin(list(directions))], new], ignore_index=True)
    order = {d: k for k, d in enumerate(DIRECTIONS)}
    new = new.iloc[np.argsort([order[d] for d in new.direction], kind="stable")].reset_index(drop=True)
    tmp = path.with_name(f"{path.name}.tmp")
    new.to_csv(tmp, index=False)
    tmp.replace(path)
    return new


def write_report(args, labs, scores, frames, wrong, run):
    """Merge this run's rows into ``crosslab.csv``, ``.frames.csv``, ``.wrong.csv``; write ``crosslab.md``.

    Under a lock file, so that two runs of different directions side by side keep each other's rows.
    """
    stem = args.output / args.name
    args.output.mkdir(parents=True, exist_ok=True)
    with open(Path(tempfile.gettempdir()) / f"sklearn_mocap_{args.name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        return _write_report(args, labs, scores, frames, wrong, run, stem)


def _write_report(args, labs, scores, frames, wrong, run, stem):
    for row in scores:
        row.update(run)
    scores = _merge(Path(f"{stem}.csv"), scores, args.directions)
    frames = _merge(Path(f"{stem}.frames.csv"), frames, args.directions)
    wrong = _merge(Path(f"{stem}.wrong.csv"), wrong, args.directions)
    pooled = scores[scores.scope == "pooled"]
    runs = pooled.drop_duplicates("direction")

    # The frames per condition of the runs in the files (``--frames`` of a run).
    n_test = " or ".join(str(n) for n in sorted(set(pooled["frames"].astype(int)))) if len(pooled) else args.frames

    def train_frames(direction):
        run = runs[runs.direction == direction]
        if not len(run):
            return "not run"
        total = len(training_rows(labs[DIRECTIONS[direction][0]][0]))
        used = int(run["train frames"].iloc[0])
        return f"{used} frames" + ("" if used == total else f" of {total}: every {round(total / used)}th")
    lines = [
        "# Cross-lab: fitted on one lab, tested on another (issue 28)",
        "",
        f"{machine()}. The machine is shared: timings are indicative; compare methods within a run.",
        "",
        *(f"- `{r.direction}`: {r['run started']}, load average before/after {r['load before']} / "
          f"{r['load after']}, {r['run minutes']:.1f} min: `{r.command}`" for _, r in runs.iterrows()),
        "",
        "## Protocol",
        "",
        "- `mcgill-to-gea`: fitted on the 12 gait-mcgill people's walking frames "
        f"({train_frames('mcgill-to-gea')}, {MISLABELED_TRIAL} left out), tested on the 9 gait-gea people. "
        f"`gea-to-mcgill`: fitted on the 9 gait-gea people ({train_frames('gea-to-mcgill')}), tested on the 12 "
        "gait-mcgill people (HC040A14 included). A run with `--train-step n` fits on every n-th frame of every "
        "person (at 100-150 Hz consecutive frames are near copies).",
        f"- `{OURS}`: a default `MarkerLabeler(random_state=0)` (fitted.py's cache), given the training frames' model "
        "markers and, labeled -1, their other recorded points (hard negatives). The peers get the model markers only.",
        f"- Test frames, per direction, seed {args.seed}: {n_test} complete frames sampled from all of the test "
        f"lab's walking frames (without replacement) for every simulated condition, {n_test} frames sampled "
        "likewise for `real`. `o0`: the 15 markers; `o4`: 4 removed at random; `o4-near3`: and 3 ghosts, each a "
        "copy of a random point moved 100 mm in a random direction (`add_ghosts(mode='near', scale=100)`); every "
        "simulated frame turned about the vertical axis and moved; `real`: the raw clouds as recorded. Points "
        "shuffled; every method labels the same points.",
        "- Rates as in `peers.md`: FA = wrong labels / labels given; FO = markers declared occluded while present / "
        "occlusion declarations (100 % where none is missing); recall = present markers labeled right / present "
        "markers; ghost rejection = points that are no model marker left unlabeled / such points.",
        f"- Speed: `predict` on a whole condition, one core (numba, BLAS, joblib), in CPU time of the process (not wall "
        f"time: another job's load does not count), after a warm-up call on "
        f"{WARM_UP_FRAMES} frames. Ours also labels every frame alone (`predict([frame])`): median, 99th percentile "
        "and slowest frame, and `frames/s alone` = frames / sum of those times.",
        "",
        "## Methods",
        "",
        *(f"- `{m}`: {DESCRIPTIONS.get(m, m)}" for m in dict.fromkeys(pooled.method)),
        "",
        "## Pooled",
        "",
    ]
    columns = ["direction", "condition", "method", "frames", "FA %", "FO %", "recall %", "ghost rejection %",
               "frames/s", "median ms", "p99 ms", "max ms", "fit s"]
    for direction in DIRECTIONS:
        sub = pooled[pooled.direction == direction]
        sub = sub[[c for c in columns if c in sub.columns]].astype({"frames": int})
        lines += [f"### {direction}", "", markdown_table(sub), ""]
    lines += per_person_section(scores) + per_marker_section(scores) + wrong_label_section(wrong)
    lines += time_section(frames)
    notes = Path(f"{stem}.notes.md")
    if notes.exists():  # the diagnosis, written by hand from these numbers
        lines += ["", notes.read_text().strip(), ""]
    Path(f"{stem}.md").write_text("\n".join(lines) + "\n")
    return stem


def per_person_section(scores):
    """Ours per person and condition: recall and FA."""
    ours = scores[(scores.scope == "person") & (scores.method == OURS)]
    lines = ["## Ours per person", ""]
    for direction in DIRECTIONS:
        sub = ours[ours.direction == direction]
        if not len(sub):
            continue
        table = sub.pivot_table(index="key", columns="condition", values=["recall %", "FA %"])
        table.columns = [f"{c} {m}" for m, c in table.columns]
        table = table[sorted(table.columns, key=lambda c: (list(CONDITIONS).index(c.split(" ")[0]), c))]
        frames = sub[sub.condition == "real"].set_index("key")["frames"]
        table.insert(0, "real frames", frames.reindex(table.index).fillna(0).astype(int))
        lines += [f"### {direction}", "", markdown_table(table.rename_axis("person"), index=True), ""]
    return lines


def per_marker_section(scores):
    """Ours per marker: recall and wrong labels per condition."""
    ours = scores[(scores.scope == "marker") & (scores.method == OURS)]
    lines = ["## Ours per marker (recall %; wrong labels given to the marker in brackets)", ""]
    for direction in DIRECTIONS:
        sub = ours[ours.direction == direction]
        if not len(sub):
            continue
        table = {}
        for condition in CONDITIONS:
            c = sub[sub.condition == condition].set_index("key")
            if len(c):
                table[condition] = pd.Series([f"{r:.1f} ({int(w)})" for r, w in zip(c["recall %"], c["wrong"])],
                                             index=c.index)
        table = pd.DataFrame(table).loc[list(dict.fromkeys(sub.key))].rename_axis("marker")
        lines += [f"### {direction}", "", markdown_table(table, index=True), ""]
    return lines


def wrong_label_section(wrong):
    """Ours on raw clouds: the labels given to the wrong point, by the point's true name."""
    lines = ["## Ours on raw clouds: where the wrong labels go", "",
             "Every wrong label, as (label given -> true name of the point), most frequent first.", ""]
    if not len(wrong):
        return lines + ["No wrong label.", ""]
    for direction in DIRECTIONS:
        sub = wrong[wrong.direction == direction]
        if not len(sub):
            continue
        counts = (sub.groupby(["label", "point", "point is a model marker"]).size().rename("wrong labels")
                  .reset_index().sort_values("wrong labels", ascending=False, kind="stable"))
        people = sub.groupby(["label", "point"]).person.agg(lambda p: " ".join(sorted(set(p))))
        counts["people"] = [people[(a, b)] for a, b in zip(counts.label, counts.point)]
        lines += [f"### {direction} ({len(sub)} wrong labels)", "", markdown_table(counts.head(20)), ""]
    return lines


def time_section(frames):
    """Ours, time of a frame labeled alone, by cloud size (raw clouds)."""
    lines = ["## Ours: time of a frame labeled alone, raw clouds, by number of points", ""]
    real = frames[(frames.condition == "real") & frames.ms.notna()] if len(frames) else frames
    if not len(real):
        return lines + ["Not measured (`--no-frame-times`).", ""]
    for direction in DIRECTIONS:
        sub = real[real.direction == direction]
        if not len(sub):
            continue
        bins = pd.cut(sub.points, [0, 40, 50, 60, 64, 66, 70, 78, 80, 83, 200])
        table = sub.groupby(bins, observed=True).agg(
            frames=("ms", "size"), median_ms=("ms", "median"), p99_ms=("ms", lambda m: np.percentile(m, 99)),
            max_ms=("ms", "max"), recall=("right", "sum"), present=("present", "sum"), wrong=("wrong", "sum"))
        table["recall %"] = 100 * table.pop("recall") / table.pop("present")
        table = table.rename(columns={"median_ms": "median ms", "p99_ms": "p99 ms", "max_ms": "max ms"})
        lines += [f"### {direction}", "", markdown_table(table.rename_axis("points").reset_index()
                                                         .astype({"points": str})), ""]
    return lines


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--directions", nargs="+", default=list(DIRECTIONS), choices=list(DIRECTIONS))
    parser.add_argument("--peers", nargs="*", default=list(DEFAULT_PEERS), choices=sorted(set(METHODS) - {OURS}))
    parser.add_argument("--frames", type=int, default=600, help="test frames per direction and condition")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--n-jobs", type=int, default=2, help="jobs of a fit that is not cached yet")
    parser.add_argument("--no-frame-times", dest="frame_times", action="store_false",
                        help="skip ours' second pass, every frame labeled alone")
    parser.add_argument("--train-step", type=int, default=1,
                        help="fit on every n-th training frame (all people; consecutive frames are near copies)")
    parser.add_argument("--report-only", action="store_true",
                        help="run nothing: rebuild crosslab.md from the result files (and crosslab.notes.md)")
    parser.add_argument("--quick", action="store_true", help="60 frames, two peers, fitted on every 8th frame")
    parser.add_argument("--output", type=Path, default=HERE / "results")
    parser.add_argument("--name", default=None, help="file stem of the results (default: crosslab, crosslab-quick)")
    args = parser.parse_args(argv)
    if args.quick:
        args.frames, args.peers = 60, [p for p in args.peers if p in ("template-poses", "point-classifier")]
    if args.quick:
        args.train_step = 8
    if args.name is None:
        args.name = "crosslab-quick" if args.quick else "crosslab"
    if not args.name.startswith("crosslab"):
        parser.error("--name must start with 'crosslab' (the results folder names files by their script)")
    command = " ".join(["python benchmarks/bench_crosslab.py", *(sys.argv[1:] if argv is None else argv)])
    started, load_before, tic = datetime.now(), load_average(), time.perf_counter()
    labs = {name: load_lab(name) for name in ("gait-mcgill", "gait-gea")}
    done = {"scores": [], "frames": [], "wrong": []}

    def report(scores=(), frames=(), wrong=()):
        """Write the result files with every finished direction and the running one's rows so far."""
        elapsed = time.perf_counter() - tic
        run = {"run started": f"{started:%Y-%m-%d %H:%M}", "load before": load_before,
               "load after": load_average(), "run minutes": elapsed / 60, "command": command}
        return write_report(args, labs, [dict(r) for r in done["scores"] + list(scores)],
                            done["frames"] + list(frames), done["wrong"] + list(wrong), run)

    if args.report_only:
        args.directions = []
    for index, direction in enumerate(DIRECTIONS):
        if direction in args.directions:
            s, f, w = run_direction(direction, index, labs, args, progress=report)
            done["scores"] += s
            done["frames"] += f
            done["wrong"] += w
    stem = report()
    print(f"wrote {stem}.md ({(time.perf_counter() - tic) / 60:.1f} min)")


if __name__ == "__main__":
    main()

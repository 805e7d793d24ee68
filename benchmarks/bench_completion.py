"""The completion search's two kernels: fixed order, and forward checking for the frames over its node budget.

``CompletionSolver.complete`` (the labeler's completion pass) runs the
fixed-order search (``sklearn_mocap._kernels.completion``) and searches the
frames it gives up at its node budget again with forward checking
(``sklearn_mocap._kernels.forward``: domains, fail-first order, a matching
bound). Both give the same answers; this measures what each costs and what
the fallback recovers.

* Kernels: fold 0's default labeler (``GroupKFold(4)`` by person, the
  labeler of ``bench_speed.py``), searching as its ``completion_mode``
  says (by default from no label, its labels the answer), both kernels on
  the completion pass of its held-out people's frames (4 simulated
  occlusions, complete frames, raw clouds): ms per frame on one thread (best
  of 3), search nodes, frames over the labeler's budget (its ``node_budget``), and
  whether the answers agree where both finish. The fixed-order kernel runs
  each frame in the order the solver climbed for its kind
  (``sparse_order_``, ``dense_order_``), and once more in the strict
  search's ``order_`` (what it ran before those orders existed); the
  forward kernel, as the solver's fallback runs it, gets ``order_`` (it
  only breaks ties by the order).
* Small training sets: the labeler the CLI trains on one straight walk of 3
  or 5 people (``--max-candidates 8 --max-solver-size 4 --target-hit-rate
  0.99``, as ``tests/test_cli.py``), on the raw clouds of a new person's
  walk (HC033A): the completion pass's wrong labels and recall with the
  fixed-order search alone and with the fallback.

    python benchmarks/bench_completion.py      # about 5 minutes

Results: ``benchmarks/results/completion.md`` and ``completion.csv``.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from datetime import datetime
from pathlib import Path

import numpy as np
import pandas as pd

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from common import load_average, machine, markdown_table  # noqa: E402
from fitted import fitted_labeler, training_clutter  # noqa: E402
from frozen import gait_frozen_folds  # noqa: E402

from sklearn_mocap import MarkerLabeler  # noqa: E402
from sklearn_mocap._kernels.completion import complete_batch  # noqa: E402
from sklearn_mocap._kernels.forward import complete_batch_forward  # noqa: E402
from sklearn_mocap._kernels.search import SEARCH_BUDGET_EXCEEDED  # noqa: E402
from sklearn_mocap.datasets import gait_mcgill_path  # noqa: E402
from sklearn_mocap.frames import frames_to_csr  # noqa: E402
from sklearn_mocap.labeler import _COMPLETION_FORWARD_BUDGET  # noqa: E402
from sklearn_mocap.utils import numba_threads  # noqa: E402

#: The fixed-order kernel in the strict search's order, for comparison with the climbed orders.
STRICT_ORDER = "fixed order, in order_"
#: Where the default labeler's completion search starts, by its ``completion_mode``.
_STARTS = {"alone": "each search from no label (its `completion_mode='alone'`)",
           "merge": "each search from no label (its `completion_mode='merge'`)",
           "fixed": "the ensemble's labels fixed (its `completion_mode='fixed'`)"}
SMALL_PEOPLE = ["HC030A", "HC031A", "HC032A", "HC036A", "HC038A"]
NEW_PERSON = "HC033A"


def _completion_args(labeler, frames):
    """The completion pass's kernel arguments for ``frames``, as the labeler runs it.

    With ``completion_mode='alone'`` (the default) or ``'merge'`` the search
    starts from no label; with ``'fixed'`` from the ensemble's labels.
    """
    completion = labeler.completion_
    v = completion.verifier_
    points, offsets = frames_to_csr(frames, check=False)
    if labeler.completion_mode == "fixed":
        given = np.concatenate(labeler.ensemble_.predict(frames))
    else:
        given = np.full(len(points), -1, dtype=np.int64)
    mask, fixed = completion._fixed_state(given, offsets)
    n = completion.subset_.size
    args = (points, offsets, mask, np.ascontiguousarray(fixed), completion.solver_.order_,
            np.ascontiguousarray(completion.solver_.close_idx_), v.feature_kinds_, v.feature_markers_, v.feature_lower_,
            v.feature_upper_, v.vertical_axis_, min(3, n), n, completion._search_budget(), 2)
    return args, offsets


def _in_climbed_orders(kernel, completion):
    """``kernel`` with every frame in the order ``completion`` climbed for its kind (the ``order`` argument unread)."""
    def run(points, offsets, mask, fixed, _order, *rest):
        return completion._search_by_frame_kind(kernel, points, offsets, mask, fixed, rest)
    return run


def _run(kernel, args, repeats):
    """The kernel's output and its best time of ``repeats`` calls on one thread (after a compiling call)."""
    with numba_threads(1):
        out = kernel(*args)
        seconds = []
        for _ in range(repeats):
            tic = time.perf_counter()
            kernel(*args)
            seconds.append(time.perf_counter() - tic)
    return out, min(seconds)


def kernel_costs(n_frames, n_raw_frames, repeats):
    """Both kernels on fold 0's held-out frames; returns the table and the node budget they ran with."""
    data, folds = gait_frozen_folds(seed=2, occlusions=(0, 4), ghosts=(0,), max_frames=None, repeats=2)
    fold = folds[0]
    labeler = fitted_labeler(data.marker_arrays[fold.train_index], np.asarray(data.groups)[fold.train_index],
                             clutter=training_clutter(data, fold.train_index), random_state=fold.fold)
    labeler = getattr(labeler, "labeler_", labeler)
    rows = []
    for kind, key, n in (("4 occlusions", "o4-g0", n_frames), ("complete frames", "o0-g0", n_frames),
                         ("raw clouds", "real", n_raw_frames)):
        frames = fold.conditions[key].frames[:n]
        args, _ = _completion_args(labeler, frames)
        outs = {}
        completion = labeler.completion_
        kernels = {"fixed order": _in_climbed_orders(complete_batch, completion),
                   "forward checking": complete_batch_forward, STRICT_ORDER: complete_batch}
        for name, kernel in kernels.items():
            out, seconds = _run(kernel, args, repeats)
            outs[name] = out
            nodes = out[4]
            rows.append({"frames": kind, "kernel": name, "n frames": len(frames),
                         "ms/frame": 1000 * seconds / len(frames), "nodes mean": nodes.mean(),
                         "nodes median": np.median(nodes), "nodes p99": np.percentile(nodes, 99),
                         "over budget": int((out[5] == SEARCH_BUDGET_EXCEEDED).sum())})
        done = np.logical_and.reduce([o[5] != SEARCH_BUDGET_EXCEEDED for o in outs.values()])
        plain = outs["fixed order"]
        same = all(
            np.array_equal(a[done], b[done]) for other in outs.values() for a, b in zip(plain[:3], other[:3])
        )
        for row in rows[-len(outs):]:
            row["same answers where all finish"] = "yes" if same else "NO"
        print(rows[-len(outs):], flush=True)
    return pd.DataFrame(rows), labeler.completion_._search_budget()


def small_training_sets(root):
    import joblib

    from sklearn_mocap.cli import main as cli
    from sklearn_mocap.io import read_c3d

    def trial(person):
        return sorted((root / person / "Straight").glob("*.c3d"))[0]

    capture = read_c3d(trial(NEW_PERSON))
    truth = np.concatenate(capture.labels)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for n_people in (3, 5):
            model = Path(tmp) / f"model-{n_people}.joblib"
            cli(["train", *[str(trial(p)) for p in SMALL_PEOPLE[:n_people]], "-o", str(model), "--max-candidates",
                 "8", "--max-solver-size", "4", "--target-hit-rate", "0.99"])
            labeler = joblib.load(model)
            args, offsets = _completion_args(labeler, capture.frames)
            plain, seconds = _run(_in_climbed_orders(complete_batch, labeler.completion_), args, 1)
            over = plain[5] == SEARCH_BUDGET_EXCEEDED
            # The fallback as the solver runs it: the frames over budget, searched again.
            tic = time.perf_counter()
            with numba_threads(1):
                result = labeler.completion_._complete_csr(*args[:4], max_occluded=args[12], forward_fallback=True)
            with_fallback = time.perf_counter() - tic
            for name, labels, spent, still_over in (
                ("fixed order alone", plain[0], seconds, over),
                ("with the forward fallback", result.labels, with_fallback, result.budget_exceeded),
            ):
                given = labeler.completion_._point_labels(labels, offsets)
                labeled = given >= 0
                rows.append({"trained on": f"{n_people} people", "search": name, "frames": capture.n_frames,
                             "over budget": int(still_over.sum()), "ms/frame": 1000 * spent / capture.n_frames,
                             "wrong labels %": 100 * (labeled & (given != truth)).sum() / max(labeled.sum(), 1),
                             "recall %": 100 * (labeled & (given == truth)).sum() / (truth >= 0).sum()})
                print(rows[-1], flush=True)
    return pd.DataFrame(rows)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=2048)
    parser.add_argument("--raw-frames", type=int, default=512)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--output", type=Path, default=HERE / "results")
    args = parser.parse_args(argv)
    root = gait_mcgill_path()
    if root is None:
        raise SystemExit("bench_completion needs the gait-mcgill captures (set SKLEARN_MOCAP_GAIT_MCGILL).")
    started, load_before, tic = datetime.now(), load_average(), time.perf_counter()
    kernels, budget = kernel_costs(args.frames, args.raw_frames, args.repeats)
    small = small_training_sets(Path(root))
    args.output.mkdir(parents=True, exist_ok=True)
    pd.concat([kernels.assign(part="kernels"), small.assign(part="small training sets")]).to_csv(
        args.output / "completion.csv", index=False)
    command = "python benchmarks/bench_completion.py " + " ".join(argv if argv is not None else sys.argv[1:])
    start = _STARTS[MarkerLabeler().completion_mode]
    text = f"""# The completion search: fixed order, and forward checking for the frames over budget

{started:%Y-%m-%d %H:%M}, {machine()}, load average before/after {load_before} / {load_average()};
command: `{command.strip()}` ({(time.perf_counter() - tic) / 60:.1f} min).

## Both kernels on the same searches

Fold 0's default labeler (`GroupKFold(4)` by person; held-out people HC032A HC036A HC040A),
{start}: the completion pass's search by each kernel, one thread, best of {args.repeats}.
A node is a point given to a marker. Budget: {budget:,} nodes per frame (the completion solver's `node_budget`). "Fixed order": each frame in the order
the solver climbed for its kind (`sparse_order_` where it has fewer points than markers, else `dense_order_`);
"{STRICT_ORDER}": the same kernel in the strict search's order, as before those orders; forward checking
in `order_`, which only breaks its ties, as the solver's fallback runs it.

{markdown_table(kernels, digits=3)}

## Small training sets

Trained by `sklearn-mocap train` on one straight walk of the first 3 or 5 of {' '.join(SMALL_PEOPLE)};
the completion pass's search on the raw clouds of {NEW_PERSON}'s walk (every point of the capture, labels
discarded), {start}; the fallback with the labeler's own budget ({_COMPLETION_FORWARD_BUDGET:,}
nodes). "Fixed order alone" is the kernel's search; "with the forward fallback" is the solver's, as labeling runs it
(also its tie break and its relaxed search). Wrong labels: share of the labels given; recall: share of the model markers present
labeled correctly. A frame over budget keeps the labels it started from.

{markdown_table(small, digits=2)}
"""
    (args.output / "completion.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()

"""How the completion pass meets the ensemble: ``completion_mode`` alone, merge, fixed, and the ensemble alone.

The default ``MarkerLabeler`` of every fold (``GroupKFold(4)`` by person,
fitted by ``bench_paper.py`` / ``bench_peers.py``: ``fitted.py``'s cache)
labels the same frames four ways: ``completion_mode="alone"`` (the default:
the pass searches every frame on its own and its labels are the answer),
``"merge"`` (the same search, and its labels join the ensemble's in the
labeling matrix), ``"fixed"`` (the pass keeps the ensemble's labels and labels around them),
and ``complete=False`` (the ensemble alone, the paper's method). Frames:
the paper's Table 3 frames (every complete frame of the held-out people, 4
simulated occlusions, 3 draws; ``bench_paper.py``), the peers' frames with 4
occlusions and 1, 2, 3 ghost points (300 a fold) and their real raw clouds
(800 a fold; ``bench_peers.py --max-frames 300 --max-real-frames 800``), with
and without the probable mislabel HC040A14.

    python benchmarks/bench_completion_modes.py     # about 10 minutes on 2 cores

Results: ``benchmarks/results/completion-modes.md`` and ``.csv``.
"""

from __future__ import annotations

import argparse
import sys
import time
from datetime import datetime
from pathlib import Path

import numpy as np
import pandas as pd

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from common import labeling_rates, load_average, machine, markdown_table  # noqa: E402
from fitted import fitted_labeler, training_clutter  # noqa: E402
from frozen import MISLABELED_TRIAL, condition_name, gait_frozen_folds  # noqa: E402

N_MARKERS = 15
#: label -> the labeler's parameters for it.
MODES = {
    "alone (default)": {"complete": True, "completion_mode": "alone"},
    "merge": {"complete": True, "completion_mode": "merge"},
    "fixed": {"complete": True, "completion_mode": "fixed"},
    "ensemble alone": {"complete": False},
}


def _frame_sets():
    """``name -> (data, folds, condition, keep)``; ``keep(condition)`` picks the frames to score."""
    data3, folds3 = gait_frozen_folds(seed=1, occlusions=(4,), ghosts=(0,), max_frames=None, repeats=3)
    data, folds = gait_frozen_folds(seed=0, max_frames=300, max_real_frames=800)
    trials = np.asarray(data.trials)

    def every(condition):
        return np.ones(len(condition.frames), dtype=bool)

    def clean(condition):
        return trials[condition.source_index] != MISLABELED_TRIAL

    sets = {"Table 3 frames (4 occlusions)": (data3, folds3, condition_name(4, 0), every)}
    for ghosts in (1, 2, 3):
        sets[f"4 occlusions + {ghosts} ghosts"] = (data, folds, condition_name(4, ghosts), every)
    sets["real raw clouds"] = (data, folds, "real", every)
    sets["real raw clouds without HC040A14"] = (data, folds, "real", clean)
    return sets


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--n-jobs", type=int, default=2)
    parser.add_argument("--output", type=Path, default=HERE / "results")
    args = parser.parse_args(argv)
    started, load_before, clock = datetime.now(), load_average(), time.perf_counter()
    rows, labelers = [], {}
    for frames_name, (data, folds, condition_key, keep) in _frame_sets().items():
        pooled = {mode: ([], []) for mode in MODES}
        for fold in folds:
            # Every frame set comes from the same gait-mcgill load and the same person split:
            # each fold's labeler is loaded (and its training clutter gathered) once.
            key = (fold.fold, fold.train_index.tobytes())
            if key not in labelers:
                labelers[key] = fitted_labeler(
                    data.marker_arrays[fold.train_index], np.asarray(data.groups)[fold.train_index],
                    clutter=training_clutter(data, fold.train_index), random_state=fold.fold, n_jobs=args.n_jobs,
                ).set_params(n_jobs=args.n_jobs)
            labeler = labelers[key]
            condition = fold.conditions[condition_key]
            chosen = np.flatnonzero(keep(condition))
            frames = [condition.frames[i] for i in chosen]
            truth = [condition.labels[i] for i in chosen]
            for mode, params in MODES.items():
                pooled[mode][0].extend(truth)
                pooled[mode][1].extend(labeler.set_params(**params).predict(frames))
            print(f"{frames_name}: fold {fold.fold} done ({time.perf_counter() - clock:.0f} s)", flush=True)
        for mode, (truth, predicted) in pooled.items():
            rows.append({
                "frames": frames_name, "mode": mode, "n frames": len(truth),
                **labeling_rates(truth, predicted, N_MARKERS),
            })
    table = pd.DataFrame(rows)
    args.output.mkdir(parents=True, exist_ok=True)
    table.to_csv(args.output / "completion-modes.csv", index=False)
    report = [
        "# How the completion pass meets the ensemble (`completion_mode`)",
        "",
        f"{started:%Y-%m-%d %H:%M}, {machine()}, load average before/after {load_before} / {load_average()};",
        f"command: `python benchmarks/bench_completion_modes.py` ({(time.perf_counter() - clock) / 60:.1f} min).",
        "",
        "Each fold's default `MarkerLabeler` (`GroupKFold(4)` by person, the fit of `bench_paper.py` and"
        " `bench_peers.py`) labels the same frames of its held-out people four ways: `alone` (the default:"
        " the completion pass searches every frame on its own and its labels are the answer), `merge` (the"
        " same search, its labels join the ensemble's in the labeling matrix and contradicting labels are"
        " left unlabeled),"
        " `fixed` (the pass keeps the ensemble's labels and labels around them) and the ensemble alone"
        " (`complete=False`, the paper's method). Counts pooled over the folds. On raw clouds FO is over"
        " the few occlusions declared where a model marker is present (most of them are, so the rate is"
        " high and says little); recall and FA are the measures there.",
        "",
        markdown_table(table, digits=3),
        "",
    ]
    (args.output / "completion-modes.md").write_text("\n".join(report))
    print("\n".join(report))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

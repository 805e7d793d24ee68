"""Model files: skops against joblib for the fold-0 labeler of gait-mcgill (size, save and load time, same labels).

``sklearn-mocap train`` writes a skops file unless the name ends in
``.joblib`` (:func:`sklearn_mocap.io.save_model`): it loads without running
code. This measures what that costs against a joblib pickle for the default
labeler fitted on fold 0's training people (the one ``bench_speed.py``
times), side by side in one run: file size, save and load time (median of
``--repeats`` runs; each save writes, reads back and renames the file), and
whether the labeler loaded from each file labels fold 0's raw clouds exactly
as the one saved.

    python benchmarks/bench_model_files.py              # one fit (cached), then seconds
    python benchmarks/bench_model_files.py --model M    # a labeler saved before (train's output)

Results: ``benchmarks/results/model-files.md``.
"""

from __future__ import annotations

import argparse
import statistics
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

from sklearn_mocap.io import load_model, save_model  # noqa: E402


def _timed(function, repeats):
    """Median seconds of ``repeats`` calls of ``function`` and its last result."""
    seconds, result = [], None
    for _ in range(repeats):
        tic = time.perf_counter()
        result = function()
        seconds.append(time.perf_counter() - tic)
    return statistics.median(seconds), result


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5, help="timed saves and loads per format (default 5)")
    parser.add_argument("--frames", type=int, default=500, help="raw clouds labeled to compare (default 500)")
    parser.add_argument("--model", help="measure this saved labeler (.skops or .joblib) instead of fold 0's")
    parser.add_argument("--about", help="what the --model labeler is, for the report (default: its path)")
    args = parser.parse_args(argv)

    data, folds = gait_frozen_folds(seed=2, occlusions=(0,), ghosts=(0,), max_frames=None, repeats=1)
    fold = folds[0]
    if args.model:
        labeler = load_model(args.model, allow_pickle=True)
    else:
        labeler = fitted_labeler(data.marker_arrays[fold.train_index], np.asarray(data.groups)[fold.train_index],
                                 clutter=training_clutter(data, fold.train_index), random_state=fold.fold)
    which = ((args.about or f"The labeler saved in `{args.model}`") if args.model
             else "The default labeler fitted on fold 0's training people of gait-mcgill")
    labeler.set_params(n_jobs=1)
    frames = fold.conditions["real"].frames[: args.frames]
    expected = labeler.predict(frames)
    rows = []
    with tempfile.TemporaryDirectory() as folder:
        for fmt in ("skops", "joblib"):
            path = Path(folder) / f"model.{fmt}"
            save_seconds, _ = _timed(lambda: save_model(labeler, path), args.repeats)
            load_seconds, loaded = _timed(lambda: load_model(path, allow_pickle=True), args.repeats)
            labels = loaded.set_params(n_jobs=1).predict(frames)
            same = all(np.array_equal(a, b) for a, b in zip(expected, labels))
            rows.append({"format": fmt, "size (KB)": path.stat().st_size / 1024, "save (s)": save_seconds,
                         "load (s)": load_seconds, "same labels": f"{'yes' if same else 'NO'} ({len(frames)} frames)"})
            print(rows[-1], flush=True)
    table = pd.DataFrame(rows)
    text = "\n".join([
        "# Model files: skops and joblib",
        "",
        f"{datetime.now():%Y-%m-%d %H:%M}, {machine()}, load average {load_average()}; "
        f"`python benchmarks/bench_model_files.py --repeats {args.repeats} --frames {args.frames}"
        f"{' --model M' if args.model else ''}`.",
        "",
        f"{which} ({len(labeler.ensemble_.solvers_)} partial solvers and the completion pass), saved with "
        "`sklearn_mocap.io.save_model` (skops: zip, deflated; joblib: a pickle) and loaded with `load_model`; "
        f"times are the median of {args.repeats} runs (a save writes the file, reads it back and renames it). "
        "'same labels': the labeler loaded from the file labels fold 0's first raw clouds exactly as the one "
        "saved.",
        "",
        markdown_table(table, digits=2),
        "",
    ])
    out = HERE / "results" / "model-files.md"
    out.write_text(text)
    print(text)


if __name__ == "__main__":
    main()

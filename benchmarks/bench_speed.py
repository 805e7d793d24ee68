"""Speed and scale of MarkerLabeler on gait-mcgill: labeling frames/s, fit time, peak memory.

* Labeling: frames/s of ``predict`` on 1 core (``n_jobs=1``, numba and BLAS
  limited to one thread) and on 2 cores (``n_jobs=2``: chunks of 512 frames
  through sklearn's ``Parallel``), completion off and on, for the frames of
  fold 0's held-out people: 4 simulated occlusions, complete frames, and the
  raw clouds as recorded (about 55 points a frame), also without those of the
  probable mislabel HC040A14 (a few of its frames cost most of the time: the
  search runs out of its node budget on them). Timed after a
  warm-up call on the same settings: the JIT has compiled (or loaded its
  cache) and the workers are up.
* Fit time against the number of training frames (1,000 ... every walking
  frame of the 12 people) for the 15-marker model, and against the number of
  markers (the 15-marker model and a 34-marker full-body Plug-in Gait model
  read from the same files) on the same frames. Every fit runs in its own
  process with ``n_jobs=2``; its peak memory is the resident set of that
  process and of its largest worker (``VmHWM``: their own memory, not the
  parent's resident set that ``ru_maxrss`` carries over a fork and exec).

    python benchmarks/bench_speed.py            # about 7 minutes on 2 cores
    python benchmarks/bench_speed.py --quick    # small sizes: a smoke run

Results: ``benchmarks/results/speed.md``, ``speed-labeling.csv`` and
``speed-fit.csv`` (``--quick``: ``speed-quick*``).
"""

from __future__ import annotations

import argparse
import glob
import json
import os
import shutil
import signal
import subprocess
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

from common import load_average, machine, markdown_table  # noqa: E402
from fitted import fitted_labeler, training_clutter  # noqa: E402
from frozen import MISLABELED_TRIAL, gait_frozen_folds  # noqa: E402

from sklearn_mocap.markers import HELEN_HAYES_NAMES  # noqa: E402
from sklearn_mocap.utils import numba_threads  # noqa: E402

#: The upper-body markers of Plug-in Gait present in every gait-mcgill trial
#: (with the 15 lower-body ones: the full-body model, 34 markers).
PLUG_IN_GAIT_UPPER = ("LFHD", "RFHD", "LBHD", "RBHD", "C7", "T10", "CLAV", "STRN", "RBAK",
                      "LSHO", "LELB", "LWRA", "LWRB", "LFIN", "RSHO", "RELB", "RWRA", "RWRB", "RFIN")
MODELS = {"helen-hayes (15)": list(HELEN_HAYES_NAMES),
          "full-body plug-in gait (34)": list(HELEN_HAYES_NAMES) + list(PLUG_IN_GAIT_UPPER)}


def time_predict(labeler, frames, n_jobs):
    """Frames/s of one ``predict`` call after a warm-up call (JIT compiled or loaded, workers started)."""
    labeler.set_params(n_jobs=n_jobs)
    # Two chunks of 512 frames start both workers; one core needs only the JIT.
    labeler.predict(frames[: 1024 if n_jobs > 1 else 64])
    tic = time.perf_counter()
    labeler.predict(frames)
    return len(frames) / (time.perf_counter() - tic)


def labeling_speed(n_frames, n_raw_frames):
    """Frames/s on 1 and 2 cores, completion off and on, on fold 0's held-out people."""
    data, folds = gait_frozen_folds(seed=2, occlusions=(0, 4), ghosts=(0,), max_frames=None, repeats=2)
    fold = folds[0]
    labeler = fitted_labeler(data.marker_arrays[fold.train_index], np.asarray(data.groups)[fold.train_index],
                             clutter=training_clutter(data, fold.train_index), random_state=fold.fold)
    raw = fold.conditions["real"]
    # The probable mislabel's raw clouds (model markers left unlabeled for long stretches, see the data
    # README) are among the first of fold 0's: the row without them is what a well-labeled trial costs.
    n_raw = min(n_raw_frames, len(raw.frames))
    clean = [i for i in range(n_raw) if data.trials[raw.source_index[i]] != MISLABELED_TRIAL]
    kinds = {"4 occlusions": fold.conditions["o4-g0"].frames[:n_frames],
             "complete frames": fold.conditions["o0-g0"].frames[:n_frames],
             "raw clouds": raw.frames[:n_raw_frames],
             "raw clouds without HC040A14": [raw.frames[i] for i in clean]}
    rows = []
    for kind, frames in kinds.items():
        for complete in (False, True):
            labeler.set_params(complete=complete)
            for cores in (1, 2):
                if cores == 1:
                    with threadpool_limits(1), numba_threads(1):
                        speed = time_predict(labeler, frames, 1)
                else:
                    speed = time_predict(labeler, frames, 2)
                rows.append({"frames": kind, "completion": "on" if complete else "off", "cores": cores,
                             "n frames": len(frames), "frames/s": speed})
                print(rows[-1], flush=True)
    return pd.DataFrame(rows)


def _fit_child(spec: str) -> None:
    """Run in a fresh process: one fit, then print its time and peak memory as JSON."""
    spec = json.loads(spec)
    from joblib.externals.loky import get_reusable_executor

    from sklearn_mocap import MarkerLabeler
    from sklearn_mocap.datasets import load_gait

    data = load_gait(markers=spec["markers"], trial_types=("Straight", "Turn"), on_missing="ignore",
                     exclude_trials=[MISLABELED_TRIAL])
    idx = np.arange(len(data.marker_arrays))
    if spec["n_frames"] is not None and spec["n_frames"] < idx.size:
        idx = np.sort(np.random.RandomState(0).choice(idx, spec["n_frames"], replace=False))
    frames, labels = [data.frames[i] for i in idx], [data.labels[i] for i in idx]
    tic = time.perf_counter()
    labeler = MarkerLabeler(markers=data.model, random_state=0, n_jobs=2).fit(frames, labels, groups=data.groups[idx])
    seconds = time.perf_counter() - tic
    workers = max((_peak_mb(pid) for pid in _child_pids()), default=float("nan"))  # before they are reaped
    get_reusable_executor().shutdown(wait=True)
    print(json.dumps({
        "fit s": seconds, "frames": int(idx.size), "markers": data.model.n_markers,
        "solvers": len(labeler.ensemble_.solvers_), "candidates": int(labeler.ensemble_.n_candidates_),
        "peak MB (main)": _peak_mb("self"), "peak MB (largest worker)": workers,
    }))


def _peak_mb(pid) -> float:
    """Peak resident set of a process's own memory in MB (``VmHWM``).

    Not ``ru_maxrss``: Linux carries a process's high-water mark over
    ``exec``, so a fresh process started by a large one would report the
    parent's resident set at the fork.
    """
    with open(f"/proc/{pid}/status") as status:
        for line in status:
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024
    return float("nan")


def _child_pids() -> list[str]:
    """The running children of this process (the fit's workers among them)."""
    pids = []
    for task in os.listdir("/proc/self/task"):
        try:
            with open(f"/proc/self/task/{task}/children") as children:
                pids += children.read().split()
        except FileNotFoundError:  # the thread has ended since the listing
            pass
    return pids


def _remove_memmaps(pid) -> None:
    """Remove the folders a killed process's joblib left in shared memory.

    joblib removes its memmapping folders (``/dev/shm`` by default, the
    process id in the name) when its process ends normally; a fit stopped
    with SIGKILL leaves them, and on this machine shared memory is RAM: a
    few stopped fits held 7 GB, and the next fit's workers were killed for
    lack of memory.
    """
    for base in ("/dev/shm", tempfile.gettempdir()):  # joblib's choice: /dev/shm where it exists
        for folder in glob.glob(os.path.join(base, f"joblib_memmapping_folder_{pid}_*")):
            shutil.rmtree(folder, ignore_errors=True)


def fit_scaling(frame_counts, model_frames, timeout):
    """One fit per process: against training frames (15 markers), then against markers.

    A fit that runs longer than ``timeout`` seconds is stopped and reported
    as such (``fit s`` = ``> timeout``): the benchmark must end in bounded time.
    """
    specs = [("helen-hayes (15)", n) for n in frame_counts] + [(name, model_frames) for name in MODELS]
    rows, seen = [], set()
    for model_name, n_frames in specs:
        if (model_name, n_frames) in seen:
            continue
        seen.add((model_name, n_frames))
        spec = json.dumps({"markers": MODELS[model_name], "n_frames": n_frames})
        # Its own session, so that a stopped fit takes its joblib workers with it (left
        # running, they would share the cores with the next fit).
        child = subprocess.Popen([sys.executable, __file__, "--fit-child", spec], stdout=subprocess.PIPE,
                                 stderr=subprocess.PIPE, text=True, start_new_session=True)
        try:
            stdout, stderr = child.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            os.killpg(child.pid, signal.SIGKILL)
            child.communicate()
            _remove_memmaps(child.pid)
            row = {"model": model_name, "fit s": f"> {timeout:.0f} (stopped)", "frames": n_frames,
                   "markers": len(MODELS[model_name])}
        else:
            if child.returncode != 0:
                raise RuntimeError(f"fit of {model_name} on {n_frames} frames failed:\n{stderr[-2000:]}")
            row = {"model": model_name, **json.loads(stdout.strip().splitlines()[-1])}
            row["s per candidate"] = row["fit s"] / max(row["candidates"], 1)
        rows.append(row)
        print(row, flush=True)
    table = pd.DataFrame(rows)
    for column in ("solvers", "candidates"):
        if column in table:  # counts, blank for a stopped fit
            table[column] = [("" if pd.isna(v) else str(int(v))) for v in table[column]]
    return table


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=2048, help="simulated frames labeled per speed measurement")
    parser.add_argument("--raw-frames", type=int, default=1024, help="raw clouds labeled per speed measurement")
    parser.add_argument("--fit-frames", type=int, nargs="+", default=[1000, 3000, 0],
                        help="training frames per fit (0: every walking frame)")
    parser.add_argument("--model-frames", type=int, default=1000, help="training frames of the 15 vs 34 marker fits")
    # Issue 6's bar for a fit on every walking frame is 5 minutes: a fit stopped at it fails the bar.
    parser.add_argument("--timeout", type=float, default=300, help="seconds after which a fit is stopped")
    parser.add_argument("--quick", action="store_true", help="200 frames labeled, fits on 300 and 600 frames")
    parser.add_argument("--output", type=Path, default=HERE / "results")
    parser.add_argument("--fit-child", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.fit_child:
        _fit_child(args.fit_child)
        return
    if args.quick:
        args.frames, args.raw_frames, args.fit_frames, args.model_frames, args.timeout = 200, 100, [300, 600], 300, 60
    started, load_before, tic = datetime.now(), load_average(), time.perf_counter()
    speed = labeling_speed(args.frames, args.raw_frames)
    fits = fit_scaling([n or None for n in args.fit_frames], args.model_frames, args.timeout)
    stem = args.output / ("speed-quick" if args.quick else "speed")
    args.output.mkdir(parents=True, exist_ok=True)
    speed.to_csv(f"{stem}-labeling.csv", index=False)
    fits.to_csv(f"{stem}-fit.csv", index=False)
    wide = speed.pivot_table(index=["frames", "completion"], columns="cores", values="frames/s", sort=False)
    wide.columns = [f"frames/s, {c} core{'s' if c > 1 else ''}" for c in wide.columns]
    by_frames = fits[fits.model == "helen-hayes (15)"].sort_values("frames")
    by_markers = fits[fits.frames == args.model_frames]
    command = "python benchmarks/bench_speed.py " + " ".join(argv if argv is not None else sys.argv[1:])
    text = f"""# Speed and scale of MarkerLabeler

{started:%Y-%m-%d %H:%M}, {machine()}, load average before/after {load_before} / {load_average()};
command: `{command.strip()}` ({(time.perf_counter() - tic) / 60:.1f} min).

## Labeling

Default `MarkerLabeler` fitted on fold 0's training people (`GroupKFold(4)` by person), labeling
{args.frames} simulated frames ({args.raw_frames} raw clouds) of the held-out people (HC032A HC036A HC040A),
timed after a warm-up call (numba compiled or loaded from its cache, the `n_jobs=2` workers started). 1 core: `n_jobs=1`,
numba and BLAS one thread; 2 cores: `n_jobs=2` (chunks of 512 frames in two processes).

{markdown_table(wide, digits=0, index=True)}

## Fit time against training frames (15 markers)

Frames drawn at random from every walking trial of the 12 people (without {MISLABELED_TRIAL}); `groups` =
the person; `n_jobs=2`; one process per fit (the numba compilation cache is warm). Peak memory: resident
set of the fitting process and of its largest worker, each its own (`VmHWM`; until 2026-12-18 `ru_maxrss`,
which also counted the resident set of the process that started each one: the workers' numbers were too high).

{markdown_table(by_frames, digits=1)}

## Fit time against markers

The same {args.model_frames} frames read with the 15-marker Helen Hayes model and with the
34-marker full-body Plug-in Gait model (the 15 + {', '.join(PLUG_IN_GAIT_UPPER)}); a fit still
running after {args.timeout:.0f} s is stopped. The cost is per candidate subset: a partial solver's tree
search over a cloud of 34 points (its mining and validation) has many more partial labelings to reject.

{markdown_table(by_markers, digits=1)}
"""
    Path(f"{stem}.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()

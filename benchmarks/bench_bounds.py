"""A frame's cost against its number of points: the bound ``MarkerLabeler(max_points=...)`` puts on it.

* Crowded frames: a raw cloud of one of fold 0's held-out people (the
  default labeler of fold 0, as ``bench_speed.py`` fits it) with uniform
  random points in a 2 m box around it, 100 ... 20,000 points a frame,
  labeled one frame at a time on one core (``n_jobs=1``, numba on one
  thread): per-frame time (max and distribution) and the peak resident
  memory the call adds (``VmHWM`` reset through ``/proc/self/clear_refs``
  before each frame, minus the resident set before it). The same frames up
  to ``--unbounded-max`` points with ``max_points=None`` beside them (the
  cost without the bound).
* The bound itself: frames of exactly ``max_points`` points (uniform points
  only, and a raw cloud among them), the most a search meets.
* Real frames: fold 0's held-out raw clouds and gait-gea's raw clouds (a
  sample, every trial), labeled with the default ``max_points`` and with
  ``None``: how many frames the bound cuts down (none should be) and
  whether the labels are identical.

    python benchmarks/bench_bounds.py            # fold 0's labeler (cached by fitted.py)
    python benchmarks/bench_bounds.py --quick    # a small labeler, fewer frames: a smoke run
    python benchmarks/bench_bounds.py --labeler model.joblib   # any saved labeler

Results: ``benchmarks/results/bounds.md`` (``--quick``: ``bounds-quick.md``).
"""

from __future__ import annotations

import argparse
import copy
import glob
import os
import sys
import time
from datetime import datetime
from pathlib import Path

import joblib
import numpy as np
import pandas as pd

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from common import load_average, machine, markdown_table  # noqa: E402
from fitted import fitted_labeler, training_clutter  # noqa: E402
from frozen import gait_frozen_folds  # noqa: E402

from sklearn_mocap._bounds import body_radius, prune_frames  # noqa: E402
from sklearn_mocap.io import read_c3d  # noqa: E402

SIZES = (100, 500, 1_000, 5_000, 10_000, 20_000)
GEA = Path(os.environ.get("SKLEARN_MOCAP_GAIT_GEA", HERE.parent.parent / "shared" / "data" / "gait-gea"))


def _status_kb(field: str) -> int:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith(field + ":"):
            return int(line.split()[1])
    raise RuntimeError(f"no {field} in /proc/self/status")


def timed(labeler, frame):
    """Wall seconds, CPU seconds of this process and peak resident MB that labeling one frame adds."""
    Path("/proc/self/clear_refs").write_text("5")  # resets VmHWM to the current resident set
    before = _status_kb("VmRSS")
    tic, cpu = time.perf_counter(), time.process_time()
    labels = labeler.predict([frame])[0]
    seconds, cpu = time.perf_counter() - tic, time.process_time() - cpu
    assert labels.shape == (len(frame),)
    return seconds, cpu, (_status_kb("VmHWM") - before) / 1024


def crowded(cloud, n_points, rng):
    """``cloud`` among uniform random points in a 2 m box around its median, ``n_points`` in all, shuffled."""
    extra = np.median(cloud, axis=0) + rng.uniform(-1_000, 1_000, size=(max(n_points - len(cloud), 0), 3))
    frame = np.vstack([cloud, extra])
    return frame[rng.permutation(len(frame))]


def unbounded(labeler):
    """The same fitted labeler with ``max_points=None``."""
    return copy.copy(labeler).set_params(max_points=None)


def crowded_rows(labeler, clouds, sizes, n_frames, unbounded_max, rng):
    rows = []
    for n_points in sizes:
        frames = [crowded(clouds[i % len(clouds)], n_points, rng) for i in range(n_frames)]
        for name, model in [("max_points=%d" % labeler.max_points, labeler), ("max_points=None", unbounded(labeler))]:
            if model is not labeler and n_points > unbounded_max:
                continue
            for frame in frames[: 1 if model is not labeler else None]:
                seconds, cpu, peak = timed(model, frame)
                rows.append({"labeler": name, "points": n_points, "seconds": seconds, "cpu s": cpu, "peak MB": peak})
            print(f"{name} {n_points} points: {rows[-1]['seconds']:.3f} s, {rows[-1]['cpu s']:.3f} s CPU", flush=True)
    return pd.DataFrame(rows)


def summary(rows):
    by = rows.groupby(["labeler", "points"])
    return pd.DataFrame({
        "frames": by.size(),
        "median s": by["seconds"].median(),
        "90th pct s": by["seconds"].quantile(0.9),
        "max s": by["seconds"].max(),
        "median CPU s": by["cpu s"].median(),
        "max CPU s": by["cpu s"].max(),
        "max peak MB": by["peak MB"].max(),
    }).reset_index()


def gea_clouds(every):
    """Raw clouds of every gait-gea trial (every ``every``-th frame), points shuffled."""
    rng = np.random.default_rng(0)
    clouds = []
    for path in sorted(glob.glob(str(GEA / "*" / "*.c3d"))):
        capture = read_c3d(path)
        clouds += [f[rng.permutation(len(f))] for f in capture.frames[::every]]
    return clouds


def real_rows(labeler, sets):
    twin = unbounded(labeler)
    rows = []
    for name, frames in sets.items():
        _, kept = prune_frames(frames, labeler.max_points, labeler.body_radius_)
        same = all(np.array_equal(a, b) for a, b in zip(labeler.predict(frames), twin.predict(frames)))
        rows.append({"frames": name, "n": len(frames), "most points": max(len(f) for f in frames),
                     "cut down": sum(k is not None for k in kept), "labels identical": "yes" if same else "NO"})
    return pd.DataFrame(rows)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--frames", type=int, default=None, help="crowded frames per size (default 10, quick 2)")
    parser.add_argument("--labeler", help="a saved MarkerLabeler (joblib file) instead of fold 0's default one")
    parser.add_argument("--real-every", type=int, default=None,
                        help="every how many real frames to label twice (default 4, quick 20; gait-gea twice that)")
    parser.add_argument("--unbounded-max", type=int, default=1_000,
                        help="largest frame also labeled with max_points=None (one frame per size)")
    args = parser.parse_args(argv)
    n_frames = args.frames or (2 if args.quick else 10)
    data, folds = gait_frozen_folds(seed=2, occlusions=(0,), ghosts=(0,), max_frames=None, repeats=1)
    fold = folds[0]
    train = fold.train_index[::8] if args.quick else fold.train_index
    if args.labeler:
        labeler, which = joblib.load(args.labeler), f"The labeler saved in `{Path(args.labeler).name}`"
    else:
        labeler = fitted_labeler(data.marker_arrays[train], np.asarray(data.groups)[train],
                                 clutter=training_clutter(data, train), random_state=fold.fold, n_jobs=2)
        which = "Fold 0's default `MarkerLabeler` (`GroupKFold(4)` by person" + (
            ", every 8th training frame)" if args.quick else ")")
    labeler.set_params(n_jobs=1)
    if getattr(labeler, "body_radius_", None) is None:  # fitted before it existed: learn it as fit does
        labeler.body_radius_ = body_radius(data.marker_arrays[train])
    raw = fold.conditions["real"].frames
    rng = np.random.default_rng(0)
    clouds = [raw[i] for i in rng.choice(len(raw), 20, replace=False)]
    # Compiles (or loads) the kernels, also those only a frame without a body reaches (the fallback searches).
    warm = [rng.uniform(-1_000, 1_000, size=(labeler.max_points, 3))] + clouds[:2]
    labeler.predict(warm)
    unbounded(labeler).predict(warm[:1])
    start, load_start = datetime.now(), load_average()
    rows = crowded_rows(labeler, clouds, SIZES, n_frames, args.unbounded_max, rng)
    bound = labeler.max_points
    at_bound = []
    for i in range(n_frames):
        at_bound.append(("uniform points only", timed(labeler, rng.uniform(-1_000, 1_000, size=(bound, 3)))))
        at_bound.append(("a raw cloud among them", timed(labeler, crowded(clouds[i % len(clouds)], bound, rng))))
    at_bound = pd.DataFrame([{"frame": k, "seconds": s, "cpu s": c, "peak MB": m} for k, (s, c, m) in at_bound])
    at_bound = at_bound.groupby("frame").agg(
        frames=("seconds", "size"), median_s=("seconds", "median"), max_s=("seconds", "max"),
        max_CPU_s=("cpu s", "max"), max_peak_MB=("peak MB", "max"),
    ).reset_index()
    step = args.real_every or (20 if args.quick else 4)
    real = real_rows(labeler, {"gait-mcgill fold 0 held-out raw clouds": raw[::step], "gait-gea raw clouds":
                               gea_clouds(step * 2)})
    report = f"""# A frame's cost against its points (`benchmarks/bench_bounds.py{' --quick' if args.quick else ''}`)

{start:%Y-%m-%d %H:%M}, {machine()}, load average {load_start} at the start (uptime), {load_average()} at the end.
{which}, labeling one frame at a time (`predict([frame])`, `n_jobs=1`, numba on one thread). Crowded frames: a raw
cloud of a held-out person among uniform random points in a 2 m box around it. Peak MB: the resident memory
a call adds (`VmHWM` reset before it). CPU s: the process's CPU time of the call (on a loaded machine the
wall time is longer by the share of a core the process got). `max_points=None` (no bound) on one frame per size up to
{args.unbounded_max:,} points.

## Crowded frames

{markdown_table(summary(rows), digits=3)}

## Frames of exactly `max_points` = {bound} points (the most a search meets)

{markdown_table(at_bound, digits=3)}

## Real frames: cut down by the bound, and their labels with and without it

{markdown_table(real)}
"""
    out = HERE / "results" / ("bounds-quick.md" if args.quick else "bounds.md")
    out.write_text(report)
    print(report)


if __name__ == "__main__":
    main()

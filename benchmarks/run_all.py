"""Every benchmark of the README in one command: paper reproduction, peers, speed and scale.

    python benchmarks/run_all.py                 # 27-41 minutes on 2 cores (results/run_all.md)
    python benchmarks/run_all.py --quick         # every script's smoke run (about 10 minutes)
    python benchmarks/run_all.py --only paper    # some of the steps

Runs, one process each, and writes into ``benchmarks/results/``:

1. ``bench_paper.py``: the paper's Tables 3, 4, 5 and Fig. 5, our labeler with
   completion off and on (``paper.md``, ``paper-fig5.png``);
2. ``bench_peers.py``: our labeler and the peers on the same frozen frames
   (``peers.md``), 300 complete frames per fold and simulated condition, 800
   raw clouds per fold;
3. ``bench_speed.py``: labeling frames/s on 1 and 2 cores, fit time against
   training frames and markers, peak memory (``speed.md``);
4. ``bench_crosslab.py``: fitted on one lab, tested on the other (gait-mcgill
   and gait-gea, both directions), our labeler and the peers on the same
   frames (``crosslab.md``);
5. ``bench_static.py``: static trials of held-out people, labeled by models
   trained with and without static trials (``static.md``);
6. ``bench_target_hit_rate.py``: the target hit rate's trade of wrong labels
   for missing ones in the default completion mode, on ``bench_static.py``'s
   fits (``target-hit-rate.md``, ``target-hit-rate.png``).

The fitted labelers are shared between the steps through a cache folder of
this run only (``fitted.py``), so every fit time reported was measured in
this run (``--keep-cache`` reuses the default cache folder instead: faster,
but fit times then come from the run that fitted). The component benchmarks
(``bench_verifier.py``, ``bench_solver.py``, ``bench_ensemble.py``) run on
their own. Writes ``run_all.md``: the steps, their run times and exit codes, the
machine; a step that fails ends the run, which then exits non-zero.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from datetime import datetime
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from common import load_average, machine  # noqa: E402

#: name -> (script, arguments of the full run, arguments of --quick)
STEPS = {
    "paper": ("bench_paper.py", [], ["--quick"]),
    "peers": ("bench_peers.py", ["--max-frames", "300", "--max-real-frames", "800"], ["--quick"]),
    "speed": ("bench_speed.py", [], ["--quick"]),
    "crosslab": ("bench_crosslab.py", [], ["--quick"]),
    "static": ("bench_static.py", [], ["--quick"]),
    "target": ("bench_target_hit_rate.py", [], ["--quick"]),
}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="every step's smoke run")
    parser.add_argument("--only", nargs="+", choices=list(STEPS), default=list(STEPS))
    parser.add_argument("--keep-cache", action="store_true", help="reuse fitted labelers of earlier runs")
    args = parser.parse_args(argv)
    started, load_before, tic = datetime.now(), load_average(), time.perf_counter()
    env = dict(os.environ)
    with tempfile.TemporaryDirectory(prefix="sklearn_mocap_fitted_") as cache:
        if not args.keep_cache:
            env["SKLEARN_MOCAP_FIT_CACHE"] = cache
        rows = []
        for name in args.only:
            script, full, quick = STEPS[name]
            command = [sys.executable, str(HERE / script), *(quick if args.quick else full)]
            print(f"[run_all] {name}: {' '.join(command[1:])}", flush=True)
            step_tic = time.perf_counter()
            done = subprocess.run(command, env=env, stdout=subprocess.DEVNULL)
            minutes = (time.perf_counter() - step_tic) / 60
            rows.append((name, " ".join(["python", f"benchmarks/{script}", *command[2:]]), minutes, done.returncode))
            print(f"[run_all] {name}: {minutes:.1f} min, exit {done.returncode}", flush=True)
            if done.returncode != 0:
                break  # the report still says what ran, and which step failed
    total = (time.perf_counter() - tic) / 60
    failed = [name for name, _, _, code in rows if code != 0]
    lines = [
        "# All benchmarks",
        "",
        f"{started:%Y-%m-%d %H:%M}, {machine()}, load average before/after {load_before} / {load_average()}.",
        f"Command: `python benchmarks/run_all.py{' --quick' if args.quick else ''}"
        f"{' --keep-cache' if args.keep_cache else ''}`; total {total:.1f} min"
        f"{'' if args.keep_cache else ', every labeler fitted in this run'}.",
        "",
        "| step | command | minutes | exit |",
        "|---|---|---|---|",
        *(f"| {name} | `{command}` | {minutes:.1f} | {code} |" for name, command, minutes, code in rows),
        "",
    ]
    if failed:
        lines += [f"Step {failed[0]} failed: the steps after it did not run; its results files, and theirs, are "
                  "still those of an earlier run.", ""]
    if not args.quick and set(args.only) == set(STEPS):
        (HERE / "results" / "run_all.md").write_text("\n".join(lines))
    print("\n".join(lines))
    if failed:
        sys.exit(f"run_all: step {failed[0]} failed (exit {rows[-1][3]})")


if __name__ == "__main__":
    main()

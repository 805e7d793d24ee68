"""How long the README's main command, ``sklearn-mocap demo``, takes: on a fresh install and after.

The demo fits a ``MarkerLabeler`` on synthetic people and labels others
(``sklearn_mocap.cli``). Its first run on a machine also compiles the numba
kernels (``cache=True``: later runs load them from the cache). This runs the
demo twice in a fresh process each, with ``NUMBA_CACHE_DIR`` pointing to an
empty folder: first cold (as after ``pip install .``), then warm (the cache
the first run wrote), and reports the wall time of each, the fit time and
labeling speed the demo prints, and its accuracy line (the same on both runs).

    python benchmarks/bench_demo.py      # about 2 minutes

Results: ``benchmarks/results/demo.md`` (``--quick``: ``demo-quick.md``).
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
import time
from datetime import datetime
from pathlib import Path

import pandas as pd

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from common import load_average, machine, markdown_table  # noqa: E402

_FITTED = re.compile(r"the completion solver in ([0-9.]+) s")
_SUMMARY = re.compile(r"FA ([0-9.]+)%, FO ([0-9.]+)%, recall ([0-9.]+)%; ([0-9,]+) frames/s")


def run_demo(cache_dir: str, extra: list[str]) -> dict:
    """One ``sklearn-mocap demo`` in a new process with numba's cache in ``cache_dir``: wall time and what it prints."""
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    start = time.perf_counter()
    done = subprocess.run([sys.executable, "-m", "sklearn_mocap", "demo", *extra], env=env, capture_output=True,
                          text=True, check=True)
    seconds = time.perf_counter() - start
    fitted, summary = _FITTED.search(done.stdout), _SUMMARY.search(done.stdout)
    return {
        "wall s": seconds,
        "fit s": float(fitted.group(1)),
        "labeling frames/s": int(summary.group(4).replace(",", "")),
        "summary": f"FA {summary.group(1)} %, FO {summary.group(2)} %, recall {summary.group(3)} %",
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="a small demo (4 people, 80 frames each): a smoke run")
    parser.add_argument("--output", default=str(HERE / "results"), help="folder for the report")
    args = parser.parse_args(argv)
    extra = ["--people", "4", "--held-out", "1", "--frames", "80", "--max-candidates", "8"] if args.quick else []
    started, load_before, clock = datetime.now(), load_average(), time.perf_counter()
    rows = []
    with tempfile.TemporaryDirectory(prefix="numba-cache-") as cache:
        for run in ("first run (numba compiles its kernels)", "second run (kernels from the cache)"):
            rows.append({"run": run, **run_demo(cache, extra)})
            print(f"{run}: {rows[-1]['wall s']:.1f} s", flush=True)
    table = pd.DataFrame(rows)
    command = "python benchmarks/bench_demo.py" + (" --quick" if args.quick else "")
    report = [
        "# The demo: `sklearn-mocap demo` on a fresh install and after",
        "",
        f"{started:%Y-%m-%d %H:%M}, {machine()}, load average before/after {load_before} / {load_average()};",
        f"command: `{command}` ({(time.perf_counter() - clock) / 60:.1f} min).",
        "",
        "Each run a new process (`python -m sklearn_mocap demo" + (" " + " ".join(extra) if extra else "")
        + "`), numba's cache in a folder that is empty before the first run"
        " (`NUMBA_CACHE_DIR`), as after `pip install .`. Wall time: the whole command, from start to"
        " exit; fit time and labeling speed as the demo prints them. The demo starts a second process"
        " that compiles the completion pass's kernels while it fits its ensemble"
        " (`sklearn_mocap/_warmup.py`); the first run's labeling speed still includes loading or compiling"
        " a kernel or two.",
        "",
        markdown_table(table, digits=1),
        "",
    ]
    out = Path(args.output)
    out.mkdir(parents=True, exist_ok=True)
    (out / ("demo-quick.md" if args.quick else "demo.md")).write_text("\n".join(report))
    print("\n".join(report))
    return 0


if __name__ == "__main__":
    sys.exit(main())

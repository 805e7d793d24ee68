"""What the benchmark scripts share: the machine line of a report, Markdown tables, the labeling rates."""

from __future__ import annotations

import os
import platform
from pathlib import Path

import numpy as np
import pandas as pd

from sklearn_mocap.metrics import false_assignment_rate, false_occlusion_rate, present_recall


def cpu_model() -> str:
    """The processor's name, from ``/proc/cpuinfo`` where there is one."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def load_average() -> str:
    """The 1, 5 and 15 minute load averages: a busy machine makes timings indicative only."""
    try:
        return " ".join(Path("/proc/loadavg").read_text().split()[:3])
    except OSError:
        return "unknown"


def machine() -> str:
    """``"<cpu>, <n> cores"`` for the head of a report."""
    return f"{cpu_model()}, {os.cpu_count()} cores"


def report_head(title, started, load_before, seconds, command) -> list:
    """A report's first lines: its title; machine, start, load before and after, minutes, command; "Protocol"."""
    run = (f"{machine()}. {started:%Y-%m-%d %H:%M}, load average before/after {load_before} / {load_average()}, "
           f"{seconds / 60:.1f} min: `{command}`")
    return [f"# {title}", "", run, "", "## Protocol", ""]


def markdown_table(frame: pd.DataFrame, digits: int = 2, index: bool = False) -> str:
    """A DataFrame as a Markdown table (pandas' ``to_markdown`` needs tabulate, not a dependency)."""
    frame = frame.reset_index() if index else frame

    def cell(value):
        if isinstance(value, (float, np.floating)):
            return "" if np.isnan(value) else f"{value:.{digits}f}"
        return str(value)

    head = [str(c) for c in frame.columns]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(cell(v) for v in row) + " |" for row in frame.itertuples(index=False)]
    return "\n".join(lines)


def labeling_rates(truth, predicted, n_markers: int) -> dict:
    """FA, FO and recall of present markers, in %, of labeled frames (the paper's Table 3 measures)."""
    return {
        "FA %": 100 * false_assignment_rate(truth, predicted),
        "FO %": 100 * false_occlusion_rate(truth, predicted, n_markers),
        "recall %": 100 * present_recall(truth, predicted),
    }

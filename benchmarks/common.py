"""What the benchmark scripts share: the machine line of a report and Markdown tables."""

from __future__ import annotations

import os
import platform
from pathlib import Path

import numpy as np
import pandas as pd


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

"""Compile the completion pass's kernels in a second process while the demo fits its ensemble.

numba compiles a kernel at its first call, one kernel at a time, and keeps it
in its on-disk cache (``cache=True``): on a fresh install the demo spends more
time compiling than fitting. The ensemble search needs the verifier's and the
tree search's kernels first; the completion solver's occlusion-tolerant
search, its forward-checking fallback and its tie breaks come later. Run as
``python -m sklearn_mocap._warmup N_OCCLUSIONS`` (what ``sklearn-mocap demo``
starts beside itself), this fits a small completion solver on a few synthetic
frames and completes frames with every pass reached, through the same code as
the labeler, so those kernels are in the cache when the demo gets to them. A
kernel the demo reaches first is compiled there as before: the second
process only ever saves time (``benchmarks/bench_demo.py`` measures it).
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np

from .datasets import make_synthetic_gait
from .labeler import _complete, _default_completion_solver
from .simulation import simulate_frames

__all__ = ["start_kernel_warmup", "warm_completion_kernels"]


def warm_completion_kernels(n_occlusions: int, random_state: int = 0) -> None:
    """Compile (or load) every kernel the demo's completion pass calls.

    Parameters
    ----------
    n_occlusions : int
        The demo's occlusions per frame (the completion solver's parameter).
    random_state : int, default=0
        Seed of the synthetic frames.

    Examples
    --------
    >>> from sklearn_mocap._kernels.forward import complete_batch_forward
    >>> from sklearn_mocap._warmup import warm_completion_kernels
    >>> warm_completion_kernels(2)
    >>> len(complete_batch_forward.signatures) >= 1  # compiled, or loaded from the cache
    True
    """
    people = make_synthetic_gait(n_people=3, n_frames_per_person=40, random_state=random_state)
    model = people.model
    solver = _default_completion_solver(model.n_markers, n_occlusions, placement_augmentation=None)
    solver.set_params(solver__markers=model, solver__subset=None, solver__random_state=random_state,
                      solver__n_mining_frames=60, n_jobs=1)
    solver.fit(people.marker_arrays, groups=people.groups)
    frames, _ = simulate_frames(
        people.marker_arrays[:24], n_occlusions=n_occlusions, n_ghosts=1, ghost_mode="volume",
        rigid_motion=True, random_state=random_state,
    )
    nothing = [np.full(len(f), -1, dtype=np.int64) for f in frames]
    _complete(solver, frames, nothing, "merge")  # the search, its tie breaks and the relaxed search
    # A budget of a few nodes gives every frame up to the forward-checking search.
    _complete(solver.set_params(node_budget=2), frames, nothing, "merge")


def start_kernel_warmup(n_occlusions: int) -> subprocess.Popen:
    """Start :func:`warm_completion_kernels` in a new process; its output is discarded."""
    return subprocess.Popen(
        [sys.executable, "-m", "sklearn_mocap._warmup", str(int(n_occlusions))],
        stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )


if __name__ == "__main__":
    warm_completion_kernels(int(sys.argv[1]))

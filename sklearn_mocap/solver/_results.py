"""What the searches return, frame by frame: :class:`SearchResult` and :class:`CompletionResult`."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["CompletionResult", "SearchResult"]


@dataclass
class SearchResult:
    """What the tree search found, frame by frame.

    Attributes
    ----------
    n_solutions : ndarray of shape (n_frames,)
        Accepted labelings found (the search goes on counting past the cap).
    solutions : ndarray of shape (n_frames, max_solutions, n_markers)
        Point index (within its frame) of every solver marker, per stored
        solution; ``-1`` past ``n_solutions``.
    scores : ndarray of shape (n_frames, max_solutions)
        Score J of each stored solution.
    nodes : ndarray of shape (n_frames,)
        Search nodes: candidate points tried at some depth (the points a
        candidate window leaves out are not tried).
    budget_exceeded : ndarray of shape (n_frames,), bool
        Frames given up at the node budget; they get no answer.
    """

    n_solutions: np.ndarray
    solutions: np.ndarray
    scores: np.ndarray
    nodes: np.ndarray
    budget_exceeded: np.ndarray

    @property
    def answered(self) -> np.ndarray:
        """Frames with exactly one accepted labeling (within the budget)."""
        return (self.n_solutions == 1) & ~self.budget_exceeded


@dataclass
class CompletionResult:
    """What the occlusion-tolerant search found, frame by frame (see :meth:`CompletionSolver.complete`).

    Attributes
    ----------
    labels : ndarray of shape (n_frames, n_subset)
        Point (within its frame) of every solver marker that all best
        labelings agree on, ``-1`` for markers declared occluded.
    best : ndarray of shape (n_frames,)
        Markers the best labelings assign (fixed ones included).
    n_best : ndarray of shape (n_frames,)
        How many labelings reach it; 0 when none assigns ``min_markers``.
    solutions : ndarray of shape (n_frames, max_solutions, n_subset)
        The first best labelings.
    nodes : ndarray of shape (n_frames,)
    budget_exceeded, fixed_rejected : ndarray of shape (n_frames,), bool
        Frames given up at the node budget, and frames whose fixed labels
        fail a check among themselves; both keep their fixed labels only.
    tie_broken : ndarray of shape (n_frames,), bool
        Frames where the best-fitting of their best labelings labels a
        marker they do not all agree on (see
        ``tie_break_margin`` and ``occlusion_tie_break_margin`` of
        :class:`CompletionSolver`).
    relaxed : ndarray of shape (n_frames,), bool
        Frames whose ``labels`` the relaxed search extended (see
        ``relaxed_margin`` of :class:`CompletionSolver`); ``best``,
        ``n_best`` and ``solutions`` are the first search's.
    """

    labels: np.ndarray
    best: np.ndarray
    n_best: np.ndarray
    solutions: np.ndarray
    nodes: np.ndarray
    budget_exceeded: np.ndarray
    fixed_rejected: np.ndarray
    tie_broken: np.ndarray
    relaxed: np.ndarray


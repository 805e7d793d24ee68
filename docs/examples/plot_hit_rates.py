"""
Per-marker hit rates of a partial-solver ensemble
=================================================

A partial solver labels a subset of the model's markers; its *hit rate* for
marker :math:`i`, :math:`P_i(S)`, is the share of its answers that put
marker :math:`i` on the right point, measured on people it was not fitted
on (paper Sec. 3.1). :class:`~sklearn_mocap.ensemble.PartialSolverEnsembleSearch`
searches for small solvers whose hit rates reach the target on at least one
marker; during labeling a solver proposes points only for those *trusted*
markers.

This example fits an ensemble with the greedy bottom-up search on synthetic
people and draws every solver's hit rates as one row of a heat map: a row is
a solver (``solvers_[k]``), a column a marker, a cell the hit rate
``solvers_[k].hit_rates_`` at the position of that marker in
``solvers_[k].subset_``; blank cells are markers outside the solver. Dots
mark the trusted markers (``solvers_[k].trusted_``).

The settings are tiny (a few seconds of fitting); the target hit rate of
0.9 is far below the paper's 0.9999, which needs far more validation frames
to be measured at all.
"""

# %%
# Fit the ensemble
# ----------------
import matplotlib.pyplot as plt
import numpy as np

from sklearn_mocap.datasets import make_synthetic_gait
from sklearn_mocap.ensemble import GreedyBottomUp, PartialSolverEnsembleSearch

n_frames = 250  # per person
# sphinx_gallery_start_ignore
# tests/test_docs.py runs the gallery with SKLEARN_MOCAP_GALLERY_QUICK=1: the same steps on
# less data, so that the test suite runs every example quickly. Not shown in the docs.
import os

if os.environ.get("SKLEARN_MOCAP_GALLERY_QUICK"):
    n_frames = 120
# sphinx_gallery_end_ignore
data = make_synthetic_gait(n_people=6, n_frames_per_person=n_frames, random_state=0)
names = data.marker_names

search = PartialSolverEnsembleSearch(
    strategy=GreedyBottomUp(max_candidates=15),  # at most 15 candidates per size
    target_hit_rate=0.9,
    max_solver_size=6,
    n_occlusions=2,  # validation frames lose 0 to 2 markers
    n_mining_rounds=1,
    n_mining_frames=150,
    max_validation_frames=500,
    min_answers=10,
    node_budget=2000,
    random_state=0,
)
search.fit(data.marker_arrays, groups=data.groups)
print(
    f"{len(search.solvers_)} solvers kept out of {search.n_candidates_} candidates "
    f"(hit rates measured on {', '.join(sorted(set(data.groups[search.validation_index_])))})"
)

# %%
# The heat map
# ------------
solvers = sorted(search.solvers_, key=lambda s: (len(s.subset_), tuple(s.subset_)))
rates = np.full((len(solvers), len(names)), np.nan)
trusted = np.zeros_like(rates, dtype=bool)
for row, solver in enumerate(solvers):
    rates[row, solver.subset_] = solver.hit_rates_
    trusted[row, solver.subset_] = solver.trusted_

fig, ax = plt.subplots(figsize=(8, 0.32 * len(solvers) + 1.8))
image = ax.imshow(np.ma.masked_invalid(rates), cmap="viridis", vmax=1.0, aspect="auto")
rows, cols = np.nonzero(trusted)
ax.scatter(cols, rows, s=12, color="white", edgecolor="k", lw=0.5)
ax.set_xticks(range(len(names)), names, rotation=90)
ax.set_yticks(
    range(len(solvers)), [f"{len(s.subset_)} markers" for s in solvers], fontsize=8
)
ax.set_xlabel("marker")
ax.set_ylabel("partial solver (solvers_, by size)")
fig.colorbar(image, ax=ax, label="hit rate on held-out people")
ax.set_title(f"Hit rates of the ensemble's solvers (dots: trusted, >= {search.target_hit_rate})")
plt.tight_layout()
plt.show()

# %%
# Coverage
# --------
# ``coverage_`` sums this up per marker: how many solvers trust it, their
# best hit rate, and what the ensemble's labeling matrix made of the
# validation frames (recall, false assignments and false occlusions in %).
# A marker no solver trusts is always declared occluded.
print(search.coverage_.round(3).to_string())

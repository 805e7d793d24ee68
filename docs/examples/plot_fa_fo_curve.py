"""
False assignments against false occlusions as the target hit rate moves
=======================================================================

The target hit rate :math:`\\tau` decides which markers of which partial
solvers are trusted: a solver proposes a point for marker :math:`i` only if
its hit rate for :math:`i`, measured on held-out people, reaches
:math:`\\tau`. A higher target trusts fewer, surer proposals, so the
ensemble assigns less and declares more markers occluded: the rate of false
assignments (FA) goes down and the rate of false occlusions (FO) goes up.
The paper's Fig. 5 draws this trade-off, one line per number of occlusions.

This example refits a
:class:`~sklearn_mocap.ensemble.PartialSolverEnsembleSearch` at three
targets on synthetic people, labels a person none of the fits saw, with 1,
2 and 3 markers removed per frame, and draws FA against FO and against the
share of present markers labeled. Everything is tiny so that it runs in
well under a minute: few people, a narrow search (15 candidates per solver
size) and a few hundred validation frames. A hit rate is a share of
answers, so with a few hundred answers one above about 0.997 cannot be told
from 1: the targets stop at 0.995, where the paper's 0.9999 needs at least
10,000 answers per solver (see :ref:`target_hit_rate`). Expect the
direction of the curves, not the paper's numbers.
"""

# %%
# Data: five people to fit on, one to test on
# -------------------------------------------
import matplotlib.pyplot as plt
import numpy as np

from sklearn_mocap.datasets import make_synthetic_gait
from sklearn_mocap.ensemble import GreedyBottomUp, PartialSolverEnsembleSearch
from sklearn_mocap.metrics import false_assignment_rate, false_occlusion_rate, present_recall
from sklearn_mocap.simulation import simulate_frames

n_frames = 350  # per person
# sphinx_gallery_start_ignore
# tests/test_docs.py runs the gallery with SKLEARN_MOCAP_GALLERY_QUICK=1: the same steps on
# less data, so that the test suite runs every example quickly. Not shown in the docs.
import os

if os.environ.get("SKLEARN_MOCAP_GALLERY_QUICK"):
    n_frames = 120
# sphinx_gallery_end_ignore
data = make_synthetic_gait(n_people=6, n_frames_per_person=n_frames, random_state=0)
groups = data.groups
test = groups == data.subjects[-1]
n_markers = len(data.marker_names)

# The test clouds: 1, 2 or 3 markers removed from every frame, points shuffled.
test_frames = {
    k: simulate_frames(data.marker_arrays[test], n_occlusions=k, random_state=k)
    for k in (1, 2, 3)
}

# %%
# One fit per target
# ------------------
# Every fit splits the five training people again, by person, into those
# that fit the verifiers and those that measure the hit rates.
targets = [0.8, 0.97, 0.995]
rows = []
for target in targets:
    search = PartialSolverEnsembleSearch(
        strategy=GreedyBottomUp(max_candidates=15),
        target_hit_rate=target,
        max_solver_size=6,
        n_occlusions=2,
        n_mining_rounds=1,
        n_mining_frames=150,
        max_validation_frames=800,
        min_answers=10,
        node_budget=2000,
        random_state=0,
    ).fit(data.marker_arrays[~test], groups=groups[~test])
    for k, (frames, truth) in test_frames.items():
        labels = search.predict(frames)
        rows.append(
            (
                target,
                k,
                len(search.solvers_),
                100 * false_assignment_rate(truth, labels),
                100 * false_occlusion_rate(truth, labels, n_markers),
                100 * present_recall(truth, labels),
            )
        )

print("target  occlusions  solvers   FA %   FO %  recall %")
for target, k, n, fa, fo, recall in rows:
    print(f"{target:6}  {k:10d}  {n:7d}  {fa:5.2f}  {fo:5.1f}  {recall:8.1f}")

# %%
# The curves
# ----------
# Left, the paper's view: FA against FO, one line per number of occlusions,
# each point labeled with its target. Right, the same fits as FA against the
# share of present markers labeled (recall), which moves with the target
# more visibly than FO: FO divides by every occlusion declaration, real or
# not, so it barely moves when most markers are already declared occluded.
table = np.array(rows)
fig, (left, right) = plt.subplots(1, 2, figsize=(10, 4.2))
for k in (1, 2, 3):
    part = table[table[:, 1] == k]
    label = f"{k} occlusion{'s' if k > 1 else ''} per frame"
    left.plot(part[:, 3], part[:, 4], "o-", label=label)
    right.plot(part[:, 3], part[:, 5], "o-", label=label)
    for target, fa, fo, recall in part[:, [0, 3, 4, 5]]:
        left.annotate(f"{target:g}", (fa, fo), textcoords="offset points", xytext=(4, 4), fontsize=7)
        right.annotate(f"{target:g}", (fa, recall), textcoords="offset points", xytext=(4, 4), fontsize=7)
left.set_xlabel("false assignments, FA (%)")
left.set_ylabel("false occlusions, FO (%)")
left.set_title("FA against FO (paper Fig. 5)")
right.set_xlabel("false assignments, FA (%)")
right.set_ylabel("present markers labeled, recall (%)")
right.set_title("FA against recall")
right.legend(fontsize=8)
fig.suptitle("One ensemble per target hit rate (point labels), tested on an unseen person")
plt.tight_layout()
plt.show()

# %%
# Reading the curves
# ------------------
# FA alone would be zero for a labeler that labels nothing, and FO alone for
# one that labels everything, which is why they are drawn together (and why
# :func:`~sklearn_mocap.metrics.labeling_report` prints recall beside them).
# Fits this small are noisy: a different ``random_state`` moves every point,
# and a single unseen person is a small test. Look at the direction: the
# highest target labels least. The same trade-off on the real gait captures,
# at the paper's target 0.9999 with 4 occlusions per frame, is measured by
# ``benchmarks/bench_ensemble.py``: FA 2.25 %, FO 65.5 %, recall 22.6 %,
# where the paper reports FA 0.02 % and FO 31.16 %
# (``benchmarks/results/ensemble-greedy-bottom-up.md``).

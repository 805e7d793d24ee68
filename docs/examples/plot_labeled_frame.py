"""
A labeled frame in 3-D
======================

A labeler gets the unlabeled points of one instant and says which point is
which marker of the model, which markers are occluded, and which points are
no marker at all. This example fits a small solver on synthetic walking
people, labels frames of a person it never saw, with two markers removed
(simulated occlusions) and two stray points added (ghosts), and draws one of
them.

The solver is a :class:`~sklearn_mocap.solver.PartialSolver` over the whole
15-marker Helen Hayes model with ``max_occluded=4``: its occlusion-tolerant
search (:meth:`~sklearn_mocap.solver.PartialSolver.complete`) looks for the
labelings with the most markers that the verifier accepts, and labels a
marker only where all of them agree. The settings are tiny so that the
example runs in seconds; see :ref:`user_guide` for what they mean.
"""

# %%
# Fit on five people, keep the sixth for labeling
# -----------------------------------------------
import matplotlib.pyplot as plt
import numpy as np

from sklearn_mocap.datasets import make_synthetic_gait
from sklearn_mocap.metrics import false_assignment_rate, present_recall
from sklearn_mocap.simulation import simulate_frames
from sklearn_mocap.solver import PartialSolver

n_frames, n_mining_rounds = 150, 2  # frames per person; rounds of hard-negative mining
# sphinx_gallery_start_ignore
# tests/test_docs.py runs the gallery with SKLEARN_MOCAP_GALLERY_QUICK=1: the same steps on
# less data, so that the test suite runs every example quickly. Not shown in the docs.
import os

if os.environ.get("SKLEARN_MOCAP_GALLERY_QUICK"):
    n_frames, n_mining_rounds = 80, 1
# sphinx_gallery_end_ignore
data = make_synthetic_gait(n_people=6, n_frames_per_person=n_frames, random_state=0)
groups = np.asarray(data.groups)
held_out = groups == data.subjects[-1]

solver = PartialSolver(
    max_occluded=4,  # markers the search may declare occluded
    n_occlusions=4,  # occlusions in the frames it mines hard negatives from
    n_mining_frames=200,
    n_mining_rounds=n_mining_rounds,
    n_climb_passes=0,  # no climb of the search orders: the same labels, for a few frames
    random_state=0,
)
solver.fit(data.marker_arrays[~held_out], groups=groups[~held_out])
print(f"verifier: {solver.verifier_.feature_kinds_.size} weak classifiers")

# %%
# Simulate what the cameras would see, and label it
# -------------------------------------------------
# :func:`~sklearn_mocap.simulation.simulate_frames` removes two markers per
# frame, adds two ghosts anywhere around the body and shuffles the points:
# ``frames`` are the clouds a labeler gets, ``truth`` the label of every
# point (``-1`` for a ghost).
truth_arrays = data.marker_arrays[held_out][::5]
frames, truth = simulate_frames(
    truth_arrays, n_occlusions=2, n_ghosts=2, ghost_mode="volume", random_state=1
)
labels = solver.predict(frames)
print(
    f"{len(frames)} held-out frames: false assignments "
    f"{false_assignment_rate(truth, labels):.2%}, present markers labeled "
    f"{present_recall(truth, labels):.1%}"
)

# %%
# Draw one frame
# --------------
# The first frame with at least ten labeled points. Filled dots are points
# with a label, coloured by it; grey crosses are points left unlabeled
# (``-1``); hollow squares are where the two occluded markers really were
# (they are not in the cloud: the labeler never sees them). A red ring would
# mark a wrong label.
i = next(k for k, lab in enumerate(labels) if (lab >= 0).sum() >= 10)
points, pred, true = frames[i], labels[i], truth[i]
names = data.marker_names
occluded = [j for j in range(len(names)) if j not in true]

colours = plt.colormaps["tab20"](np.linspace(0, 1, len(names), endpoint=False))
fig = plt.figure(figsize=(7, 7))
ax = fig.add_subplot(projection="3d")

# Segments between labeled markers, to read the body.
segments = [
    ("LASI", "RASI"), ("RASI", "SACR"), ("SACR", "LASI"),
    ("LASI", "LTHI"), ("LTHI", "LKNE"), ("LKNE", "LTIB"), ("LTIB", "LANK"),
    ("LANK", "LHEE"), ("LHEE", "LTOE"), ("LANK", "LTOE"),
    ("RASI", "RTHI"), ("RTHI", "RKNE"), ("RKNE", "RTIB"), ("RTIB", "RANK"),
    ("RANK", "RHEE"), ("RHEE", "RTOE"), ("RANK", "RTOE"),
]
where = {names[lab]: p for p, lab in zip(points, pred) if lab >= 0}
for a, b in segments:
    if a in where and b in where:
        ax.plot(*np.c_[where[a], where[b]], color="0.75", lw=1)

for p, lab, t in zip(points, pred, true):
    if lab >= 0:
        ax.scatter(*p, s=60, color=colours[lab], edgecolor="k", depthshade=False)
        ax.text(*(p + [0, 0, 25]), names[lab], fontsize=8, ha="center")
        if lab != t:
            ax.scatter(*p, s=220, facecolor="none", edgecolor="red", lw=2, depthshade=False)
    else:
        kind = "ghost" if t < 0 else f"{names[t]}, left unlabeled"
        ax.scatter(*p, s=70, marker="x", color="0.3", depthshade=False)
        ax.text(*(p + [0, 0, 25]), kind, fontsize=7, color="0.3", ha="center")

for j in occluded:
    ax.scatter(*truth_arrays[i, j], s=70, marker="s", facecolor="none", edgecolor=colours[j])
    ax.text(*(truth_arrays[i, j] - [0, 0, 45]), f"{names[j]} (occluded)", fontsize=7, ha="center")

ax.set_xlabel("x (mm)")
ax.set_ylabel("y (mm)")
ax.set_zlabel("z (mm), up")
ax.set_title(
    f"Frame {i}: {int((pred >= 0).sum())} of {len(points)} points labeled, "
    f"{int(((pred >= 0) & (pred != true)).sum())} wrong"
)
# Equal scale on the three axes, so that the body keeps its proportions.
centre = points.mean(axis=0)
half = np.ptp(np.vstack([points, truth_arrays[i][~np.isnan(truth_arrays[i, :, 0])]]), axis=0).max() / 2
ax.set_xlim(centre[0] - half, centre[0] + half)
ax.set_ylim(centre[1] - half, centre[1] + half)
ax.set_zlim(centre[2] - half, centre[2] + half)
# Look from the front left of the walker: the heading is where the pelvis
# points (from the sacrum to the middle of the two ASIS markers).
pelvis = truth_arrays[i]
forward = (pelvis[names.index("LASI")] + pelvis[names.index("RASI")]) / 2 - pelvis[names.index("SACR")]
heading = np.degrees(np.arctan2(forward[1], forward[0]))
ax.view_init(elev=12, azim=heading + 50)
plt.tight_layout()
plt.show()

# %%
# The same frame as a table
# -------------------------
# ``predict`` returns one label per point, in the order of the cloud.
for k, (lab, t) in enumerate(zip(pred, true)):
    said = names[lab] if lab >= 0 else "-1 (unlabeled)"
    really = names[t] if t >= 0 else "ghost"
    print(f"point {k:2d}: labeled {said:16s} is {really}")

"""
From unlabeled clouds to a classifier in one Pipeline
=====================================================

:class:`~sklearn_mocap.labeler.MarkerLabeler` is a scikit-learn transformer:
``transform`` turns each frame's unlabeled points into one row of marker
coordinates (``LASI_x, LASI_y, LASI_z, ...``), NaN for the markers it
declares occluded. Anything downstream (an imputer, a scaler, a classifier)
can then work on motion-capture clouds as on any table.

Here a labeler fitted on four synthetic people feeds a classifier that tells
children from adults, frame by frame, from the height of the markers above
the floor. The classifier is fitted and scored on eight other people, with
cross-validation grouped by person, from clouds with one marker removed
from every frame. The labeler is fitted once on its own
labeled frames and frozen (:class:`sklearn.frozen.FrozenEstimator`): a
Pipeline passes one ``y`` to every step, and the labeler's ``y`` (the marker
of every point) is not the classifier's (child or adult).
"""

# %%
# Fit the labeler on four people
# ------------------------------
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from sklearn.ensemble import HistGradientBoostingClassifier
from sklearn.frozen import FrozenEstimator
from sklearn.model_selection import GroupKFold, cross_val_predict
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import FunctionTransformer

from sklearn_mocap import MarkerLabeler
from sklearn_mocap.datasets import make_synthetic_gait
from sklearn_mocap.ensemble import GreedyBottomUp
from sklearn_mocap.simulation import simulate_frames
from sklearn_mocap.solver import PartialSolver

n_frames = 100  # per person
# sphinx_gallery_start_ignore
# tests/test_docs.py runs the gallery with SKLEARN_MOCAP_GALLERY_QUICK=1: the same steps on
# less data, so that the test suite runs every example quickly. Not shown in the docs.
import os

if os.environ.get("SKLEARN_MOCAP_GALLERY_QUICK"):
    n_frames = 40
# sphinx_gallery_end_ignore
data = make_synthetic_gait(n_people=12, n_frames_per_person=n_frames, random_state=1)
groups = data.groups
labeler_people = np.isin(groups, data.subjects[:4])
rows = np.flatnonzero(labeler_people)

labeler = MarkerLabeler(
    target_hit_rate=0.9,
    strategy=GreedyBottomUp(max_candidates=8),
    max_solver_size=4,
    # The completion pass over all 15 markers, with one round of hard-negative mining, no
    # augmentation or extra stages (the default has them) and its search orders not climbed
    # (the same labels, found with more nodes), so that the example runs quickly.
    completion_solver=PartialSolver(max_occluded=15, n_mining_rounds=1, n_climb_passes=0),
    random_state=0,
)
labeler.fit([data.frames[i] for i in rows], [data.labels[i] for i in rows], groups=groups[rows])
print(f"{len(labeler.ensemble_.solvers_)} partial solvers, completion pass: {labeler.completion_ is not None}")

# %%
# With settings this small (four people, solvers of at most four markers) the
# ensemble search finds few partial solvers, if any, and most labels come
# from the completion pass; fits with the defaults on real captures keep
# dozens (58 to 87 per fold in ``benchmarks/results/ensemble-greedy-bottom-up.md``).

# %%
# The clouds and the target
# -------------------------
# Every other frame of the eight other people, as a labeler meets them:
# points shuffled and one marker missing per frame. A person is a child here
# when the leg (ASIS to malleolus) is shorter than 750 mm.
others = np.flatnonzero(~labeler_people)[::2]
frames, _ = simulate_frames(data.marker_arrays[others], n_occlusions=1, random_state=0)
people = groups[others]
leg_length = data.subject_info["leg_length"]
is_child = (leg_length.loc[people] < 750).to_numpy()
print(f"{len(frames)} frames of {len(set(people))} people, {is_child.mean():.0%} of them of children")

# %%
# What the labeler hands on
# -------------------------
table = pd.DataFrame(labeler.transform(frames[:3]), columns=labeler.get_feature_names_out())
print(table.iloc[:, :9].round(1).to_string())


# %%
# The Pipeline
# ------------
# Heights (the ``_z`` columns: z is up in this data) carry body size whatever
# way the person walks. Occluded markers stay NaN, which
# :class:`~sklearn.ensemble.HistGradientBoostingClassifier` handles itself.
def heights(table):
    return table[:, 2::3]


pipe = make_pipeline(
    FrozenEstimator(labeler),
    FunctionTransformer(heights),
    HistGradientBoostingClassifier(max_iter=50, random_state=0),
)
proba = cross_val_predict(
    pipe, frames, is_child, groups=people, cv=GroupKFold(n_splits=4), method="predict_proba"
)[:, 1]
print(f"frames classified right, each person unseen by its fold: {np.mean((proba > 0.5) == is_child):.1%}")

# %%
# Per person
# ----------
per_person = pd.DataFrame({"person": people, "P(child)": proba}).groupby("person")["P(child)"].mean()
fig, ax = plt.subplots(figsize=(6, 4))
ax.scatter(leg_length.loc[per_person.index], per_person, c=per_person < 0.5, cmap="coolwarm", s=50)
ax.axvline(750, color="0.6", ls="--", lw=1)
ax.axhline(0.5, color="0.6", ls=":", lw=1)
for person, p in per_person.items():
    ax.annotate(person.replace("synthetic-", "#"), (leg_length[person], p), xytext=(4, 4),
                textcoords="offset points", fontsize=8)
ax.set_xlabel("leg length of the person (mm); children left of the dashed line")
ax.set_ylabel("mean predicted P(child) over the person's frames")
ax.set_title("Out-of-fold predictions, grouped by person")
plt.tight_layout()
plt.show()

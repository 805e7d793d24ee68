"""
Choosing the target hit rate with a grid search by person
=========================================================

``target_hit_rate`` is the setting that trades wrong labels for missing
ones (:ref:`target_hit_rate`). In the default ``completion_mode='alone'`` the
labels come from the completion pass, and the target acts where that pass
meets a **tie**: several best labelings of a frame pass the verifier and
give a marker different points, as when a marker of another set sits a
couple of centimetres from a model marker. The pass labels such a marker only
where the best-fitting labeling beats every rival for it by a margin, and
the target scales that margin
(:func:`~sklearn_mocap.labeler.tie_break_scale`): a target of 0.99 halves
it, the default 0.9999 keeps it, and 1 decides no tie by fit. A higher
target therefore leaves more tied markers unlabeled: fewer wrong labels,
and fewer labels.

This example builds such ties on synthetic people, scores four targets with
:class:`~sklearn.model_selection.GridSearchCV`, every fold testing on
people its fit never saw, and draws the rate of false assignments against
recall, one point per target. The people are synthetic and the settings
tiny, so that it runs in about a minute: expect the direction of the trade,
not its size on real captures. On gait-mcgill's held-out people,
``benchmarks/bench_target_hit_rate.py`` measures it
(``benchmarks/results/target-hit-rate.md``).
"""

# %%
# Synthetic people with a second marker set on the feet
# -----------------------------------------------------
# Gait labs often put a foot model's markers on the shoe beside the
# lower-body set's heel, toe and ankle markers. Here every foot of every
# person carries two such points, each at a fixed place in the foot's own
# frame (heel to toe, sideways, up), 10 to 25 mm from the heel, toe or ankle
# marker, so that they move with the foot. They are no marker of the model:
# their label is ``-1``, in the training frames too, where the completion
# solver learns from them as hard negatives (``clutter_negatives=True``).
import warnings

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import sklearn
from sklearn.model_selection import GridSearchCV, GroupKFold

from sklearn_mocap import MarkerLabeler
from sklearn_mocap.datasets import make_synthetic_gait
from sklearn_mocap.ensemble import GreedyBottomUp
from sklearn_mocap.frames import markers_to_frames
from sklearn_mocap.labeler import tie_break_scale
from sklearn_mocap.metrics import get_scorer
from sklearn_mocap.sanity import LabelRateWarning
from sklearn_mocap.solver import CompletionSolver, PartialSolver

n_people, n_frames, n_splits = 6, 60, 3  # n_frames per person
targets = [0.99, 0.999, 0.9999, 1.0]
# sphinx_gallery_start_ignore
# tests/test_docs.py runs the gallery with SKLEARN_MOCAP_GALLERY_QUICK=1: the same steps on
# less data (and the two ends of the grid), so that the test suite runs every example quickly.
# Not shown in the docs.
import os

if os.environ.get("SKLEARN_MOCAP_GALLERY_QUICK"):
    n_people, n_frames, n_splits = 4, 20, 2
    targets = [0.99, 1.0]
# sphinx_gallery_end_ignore
data = make_synthetic_gait(n_people=n_people, n_frames_per_person=n_frames, random_state=0)
names = list(data.marker_names)
arrays, groups = data.marker_arrays, data.groups


def foot_set(arrays, groups, n_per_foot=2, distance=(10.0, 25.0), random_state=0):
    """Points of another marker set on each foot: per person, fixed offsets in the foot's frame."""
    rng = np.random.RandomState(random_state)
    points = [[] for _ in arrays]
    for person in np.unique(groups):
        rows = np.flatnonzero(groups == person)
        for side in "LR":
            heel, toe, ankle = (arrays[rows, names.index(side + m)] for m in ("HEE", "TOE", "ANK"))
            forward = toe - heel
            forward[:, 2] = 0.0  # z is up
            forward /= np.linalg.norm(forward, axis=1, keepdims=True)
            sideways = np.cross([0.0, 0.0, 1.0], forward)
            for _ in range(n_per_foot):
                anchor = (heel, toe, ankle)[rng.randint(3)]
                offset = rng.standard_normal(3)
                offset *= rng.uniform(*distance) / np.linalg.norm(offset)
                placed = anchor + offset[0] * forward + offset[1] * sideways + [0.0, 0.0, offset[2]]
                for row, point in zip(rows, placed):
                    points[row].append(point)
    return [np.asarray(p) for p in points]


# Every point of a frame, shuffled: the model's 15 markers and the four foot-set points.
frames, labels = markers_to_frames(arrays, foot_set(arrays, groups), random_state=0)
print(f"{len(frames)} frames of {n_people} people, {len(frames[0])} points each")

# %%
# A labeler whose completion pass does the labeling
# -------------------------------------------------
# In the default ``completion_mode='alone'`` the labels are the completion
# pass's alone; the ensemble, which every fit searches, is kept tiny (solvers
# of at most two markers) so that the fits are quick. The completion solver
# is small too: one round of hard-negative mining on a few frames, search
# orders not climbed. Its ``max_solutions`` keeps enough best labelings per
# frame for the tie breaks to see them all. A margin is a difference of fit
# scores, sums over the verifier's checks, so its scale follows the
# verifier: this small verifier (fewer, wider checks than the default
# completion solver's) gets a smaller ``tie_break_margin`` (``margin``) at
# the default target, which each target then scales.
margin = 0.3
labeler = MarkerLabeler(
    strategy=GreedyBottomUp(max_candidates=2),
    max_solver_size=2,
    completion_solver=CompletionSolver(
        PartialSolver(max_occluded=15, n_occlusions=4, n_mining_frames=60, n_mining_rounds=1, n_climb_passes=0),
        max_solutions=512,
        tie_break_margin=margin,
    ),
    random_state=0,
)
# sphinx_gallery_start_ignore
if os.environ.get("SKLEARN_MOCAP_GALLERY_QUICK"):
    labeler.set_params(completion_solver__solver__n_mining_frames=10)
# sphinx_gallery_end_ignore
for target in targets:
    print(f"target {target:g}: tie-break margin {margin * tie_break_scale(target, 1)[0]:.3g}")

# %%
# The grid search, by person
# --------------------------
# ``groups`` holds the person of every frame. ``GridSearchCV`` hands it to
# the splitter, so each fold tests on people its fit never saw; with
# scikit-learn's metadata routing on and ``set_fit_request(groups=True)``,
# every fit gets it too, as :meth:`~sklearn_mocap.labeler.MarkerLabeler.fit`
# wants it (its verifier then keeps only the checks that hold from one
# training person to the next). The target is read when labeling, but
# ``GridSearchCV`` fits afresh for every target and fold, as for any
# parameter. :func:`~sklearn_mocap.metrics.get_scorer` gives the labeling
# scorers; the false assignment rate is a loss, so its scorer returns it
# negated (``np.abs`` below reads it back). At the highest targets the tied
# foot markers go unlabeled in most frames, and the labeler says so with a
# :class:`~sklearn_mocap.sanity.LabelRateWarning`; here that is the point, so
# it is silenced.
with sklearn.config_context(enable_metadata_routing=True), warnings.catch_warnings():
    warnings.simplefilter("ignore", LabelRateWarning)
    search = GridSearchCV(
        labeler.set_fit_request(groups=True),
        {"target_hit_rate": targets},
        scoring={"FA": get_scorer("false_assignment_rate"), "recall": get_scorer("recall")},
        cv=GroupKFold(n_splits=n_splits),
        refit=False,
    )
    search.fit(frames, labels, groups=groups)
results = pd.DataFrame(
    {
        "target_hit_rate": search.cv_results_["param_target_hit_rate"].astype(float),
        "FA %": 100 * np.abs(search.cv_results_["mean_test_FA"]),
        "recall %": 100 * search.cv_results_["mean_test_recall"],
    }
)
print(results.to_string(index=False, formatters={"target_hit_rate": "{:g}".format}, float_format="{:.3f}".format))

# %%
# The trade
# ---------
# Each point is one target, its FA and recall the mean over the folds. From
# 0.99 to 1 the margins grow: fewer ties are decided by fit, so fewer
# markers are labeled (recall falls) and fewer of the labels given are
# wrong (FA falls). Where a frame has no tie, every target labels it alike.
# The step to 1 is the largest: there no tie is decided by fit at all, while
# between two finite targets only the ties won by a gap between their two
# margins change.
fig, ax = plt.subplots(figsize=(6, 4.5))
ax.plot(results["FA %"], results["recall %"], "o-", color="C0")
for target, fa, recall in results.itertuples(index=False):
    ax.annotate(f"{target:g}", (fa, recall), xytext=(6, -4), textcoords="offset points")
ax.margins(x=0.15, y=0.1)  # room for the labels
ax.set_xlabel("false assignments (% of the labels given)")
ax.set_ylabel("recall (% of present markers labeled right)")
ax.set_title("target_hit_rate on held-out synthetic people")
plt.tight_layout()
plt.show()

# %%
# To choose a target, run the same search on your own labeled captures, by
# person, and pick the point whose errors you can afford; or let
# ``GridSearchCV`` pick one with
# ``scoring=make_scorer(labeling_score, beta=0.5)``, which weighs a wrong
# label more than a missing one (:ref:`target_hit_rate`).

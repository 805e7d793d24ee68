"""Behaviour of GeometricAdaBoostVerifier that users rely on.

Synthetic people (``make_synthetic_gait``) and small rigid bodies keep the
tests fast; one test checks the held-out-person figures on the real
gait-mcgill captures (the full measurement is ``benchmarks/bench_verifier.py``).
"""

import pickle
import warnings
from itertools import combinations

import numpy as np
import pytest
from sklearn.base import clone

from sklearn_mocap._kernels.boosting import rejection_matrix
from sklearn_mocap.datasets import load_gait, make_synthetic_gait
from sklearn_mocap.features import FeaturePool
from sklearn_mocap.markers import HELEN_HAYES
from sklearn_mocap.simulation import mirror_swap, permute_labels
from sklearn_mocap.verifier import GeometricAdaBoostVerifier, make_verifier_table

# On gait tables the partial-substitution negatives with two or three markers
# cannot all be rejected, so a default fit stops at max_features with this
# warning; the tests below measure held-out behaviour instead.
_TARGET_NOT_REACHED = "ignore:The verifier accepts .* of the training negatives:UserWarning"
NON_CHIRAL = ["elevation", "angle", "similarity_ratio"]
BAD_TRIAL = "HC040A/Straight/HC040A14"


def _flat(arr):
    return np.asarray(arr).reshape(len(arr), -1)


def _accepted(verifier, arr):
    return verifier.predict(_flat(arr)).mean()


def _all_swaps(arr):
    """Every one-swap labeling (two markers' points exchanged) of every frame."""
    out = []
    for i, j in combinations(range(arr.shape[1]), 2):
        perm = np.arange(arr.shape[1])
        perm[[i, j]] = [j, i]
        out.append(arr[:, perm])
    return np.concatenate(out)


def _rigid_body(n, seed=0, noise=2.0, template=None):
    rng = np.random.RandomState(seed)
    if template is None:
        template = np.array([[0.0, 0, 0], [100, 0, 0], [0, 150, 0], [0, 0, 200], [80, 90, 40]])
    return template + rng.normal(scale=noise, size=(n,) + template.shape)


def _hand_scores(verifier, points):
    """J of Eq. 2 and the hard rule, from the public fitted attributes only."""
    n_markers = points.shape[1]
    pool = FeaturePool(verifier.feature_kinds_, verifier.feature_markers_, n_markers=n_markers)
    values = pool.evaluate(points, axis=verifier.vertical_axis_)
    present = ~np.isnan(points[:, :, 0])
    evaluable = np.ones(values.shape, dtype=bool)
    for j, tup in enumerate(verifier.feature_markers_):
        for m in tup[tup >= 0]:
            evaluable[:, j] &= present[:, m]
    inside = (values >= verifier.feature_lower_) & (values <= verifier.feature_upper_)
    w = verifier.feature_weights_
    num = (w * (inside & evaluable)).sum(axis=1)
    den = (w * evaluable).sum(axis=1)
    score = np.divide(num, den, out=np.ones_like(num), where=den > 0)
    accept = ~np.any(evaluable & ~inside, axis=1)
    return score, accept, evaluable


# --- Synthetic people -----------------------------------------------------------------------


@pytest.fixture(scope="module")
def synthetic():
    """Eight synthetic people: a verifier table of six, the frames of two held out."""
    data = make_synthetic_gait(n_people=8, n_frames_per_person=150, random_state=0)
    people = np.unique(data.groups)
    train = np.isin(data.groups, people[:6])
    X, y, w, details = make_verifier_table(
        data.marker_arrays[train], mirror=HELEN_HAYES.mirror, random_state=0, return_details=True
    )
    return {
        "X": X,
        "y": y,
        "w": w,
        "groups": data.groups[train][details.frame],
        "train": data.marker_arrays[train],
        "test": data.marker_arrays[~train],
    }


def _fit_synthetic(synthetic, **params):
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", "The verifier accepts", UserWarning)
        verifier = GeometricAdaBoostVerifier(markers=HELEN_HAYES, **{"random_state": 0, **params})
        return verifier.fit(synthetic["X"], synthetic["y"], synthetic["w"], groups=synthetic["groups"])


@pytest.fixture(scope="module")
def synthetic_verifier(synthetic):
    return _fit_synthetic(synthetic)


def test_synthetic_held_out_people(synthetic, synthetic_verifier):
    test = synthetic["test"]
    assert _accepted(synthetic_verifier, test) >= 0.99
    assert _accepted(synthetic_verifier, _all_swaps(test[::5])) <= 0.005
    assert _accepted(synthetic_verifier, mirror_swap(test, HELEN_HAYES.mirror)) == 0.0
    random_rows = permute_labels(test, "random", random_state=1)[0]
    assert _accepted(synthetic_verifier, random_rows) <= 0.005


def test_mirror_is_rejected_only_thanks_to_chirality(synthetic, synthetic_verifier):
    """Without the two chirality kinds every feature is blind to a reflection."""
    blind = _fit_synthetic(synthetic, feature_kinds=NON_CHIRAL)
    assert not set(blind.features_["kind"]) & {"horizontal_chirality", "signed_volume"}
    test = synthetic["test"]
    mirrored = mirror_swap(test, HELEN_HAYES.mirror)
    assert _accepted(blind, test) >= 0.99
    assert _accepted(blind, mirrored) >= 0.9
    # ... although it still rejects swaps, and the chiral verifier rejects mirrors:
    assert _accepted(blind, permute_labels(test, 2, random_state=2)[0]) <= 0.05
    assert _accepted(synthetic_verifier, mirrored) == 0.0
    assert set(synthetic_verifier.features_["kind"]) & {"horizontal_chirality", "signed_volume"}


def test_fit_is_deterministic_and_thread_count_independent(synthetic):
    """n_jobs=1 and 2, and a refit with the same random_state, give the same fit."""
    small = {k: v[::4] for k, v in synthetic.items() if k in ("X", "y", "w", "groups")}
    fits = [_fit_synthetic(small, n_jobs=n) for n in (1, 2, 1)]
    for other in fits[1:]:
        for attr in ("selected_features_", "feature_kinds_", "feature_markers_", "feature_lower_",
                     "feature_upper_", "feature_weights_", "interval_lower_", "interval_upper_",
                     "classes_", "training_false_acceptance_", "n_indistinguishable_negatives_"):
            np.testing.assert_array_equal(getattr(other, attr), getattr(fits[0], attr), err_msg=attr)
        assert other.features_.equals(fits[0].features_)
    # The random state orders the negatives: another one may select differently,
    # but the verifier is just as valid on its own training positives.
    other_seed = _fit_synthetic(small, random_state=1)
    assert np.all(other_seed.predict(small["X"][small["y"] == 1]) == 1)



def test_mined_negatives_join_the_rejection_matrix_without_changing_earlier_problems(synthetic):
    """Hard-negative mining appends rows in place; a problem it grew from keeps its own rows.

    The rows a mining round adds must be exactly the rejections computed from
    scratch, and two problems grown from the same one (two candidates) must not
    see each other's rows.
    """
    small = {k: v[::4] for k, v in synthetic.items() if k in ("X", "y", "w", "groups")}
    verifier = GeometricAdaBoostVerifier(markers=HELEN_HAYES, random_state=0)
    base = verifier._prepare(small["X"], small["y"], small["w"], groups=small["groups"])
    frames = synthetic["test"]
    swapped = mirror_swap(frames, HELEN_HAYES.mirror)
    axis = verifier.vertical_axis_
    first = base.with_negatives(swapped[:30], np.full(30, 2.0), axis)
    second = first.with_negatives(swapped[30:50], np.full(20, 2.0), axis)
    branch = first.with_negatives(frames[:10, ::-1], np.ones(10), axis)  # grown from first as well
    n = base.reject.shape[0]
    scratch = verifier._prepare(
        np.vstack([small["X"], _flat(swapped[:50])]), np.r_[small["y"], np.zeros(50, int)],
        np.r_[small["w"], np.full(50, 2.0)], groups=np.r_[small["groups"], small["groups"][:50]],
    )
    # Same positives, so the same intervals: the appended rows are the scratch rows.
    np.testing.assert_array_equal(second.reject[n:], scratch.reject[n:])
    np.testing.assert_array_equal(second.reject[:n], base.reject)
    assert first.reject.shape[0] == n + 30 and second.reject.shape[0] == n + 50
    np.testing.assert_array_equal(branch.reject[: n + 30], first.reject)
    np.testing.assert_array_equal(second.reject[n : n + 30], first.reject[n:])
    u = base.usable
    expected, _ = rejection_matrix(
        np.ascontiguousarray(frames[:10, ::-1]), base.pool.kinds[u], base.pool.tuples[u], base.lower[u],
        base.upper[u], axis, False,
    )
    np.testing.assert_array_equal(branch.reject[n + 30 :], expected)
    np.testing.assert_array_equal(second.severity, np.r_[base.severity, np.full(50, 2.0)])

def test_clone_and_pickle_round_trip(synthetic, synthetic_verifier):
    rows = np.vstack([_flat(synthetic["test"][:50]), synthetic["X"][-200:]])
    again = pickle.loads(pickle.dumps(synthetic_verifier))
    np.testing.assert_array_equal(again.predict(rows), synthetic_verifier.predict(rows))
    np.testing.assert_array_equal(again.decision_function(rows), synthetic_verifier.decision_function(rows))
    fresh = clone(synthetic_verifier)
    assert fresh.get_params() == synthetic_verifier.get_params()
    assert not hasattr(fresh, "features_")


# --- Score J and partial rows ---------------------------------------------------------------


@pytest.fixture(scope="module")
def small_fit():
    good = _rigid_body(60)
    bad = np.concatenate([permute_labels(good, 2, random_state=0)[0], permute_labels(good, 3, random_state=1)[0]])
    X = _flat(np.concatenate([good, bad]))
    y = np.r_[np.ones(60), np.zeros(120)]
    verifier = GeometricAdaBoostVerifier(random_state=0, target_false_acceptance=0.0).fit(X, y)
    return verifier, good, bad


def test_decision_function_is_j_of_eq2(small_fit):
    verifier, good, bad = small_fit
    assert verifier.feature_kinds_.size >= 2  # a weighted share needs several weak classifiers
    rows = np.concatenate([good, bad])
    score, accept, _ = _hand_scores(verifier, rows)
    np.testing.assert_allclose(verifier.decision_function(_flat(rows)), score, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(verifier.predict(_flat(rows)) == 1, accept)
    assert np.any((score > 0) & (score < 1))  # some rows only partly rejected
    # The people's table holds the same selection.
    table = verifier.features_
    np.testing.assert_array_equal(table["lower"], verifier.feature_lower_)
    np.testing.assert_array_equal(table["upper"], verifier.feature_upper_)
    np.testing.assert_array_equal(table["weight"], verifier.feature_weights_)
    assert np.all(verifier.feature_weights_ > 0)


def test_partial_rows_use_only_evaluable_features(small_fit):
    verifier, good, bad = small_fit
    rng = np.random.RandomState(3)
    rows = np.concatenate([good, bad])
    rows[rng.random_sample(rows.shape[:2]) < 0.35] = np.nan
    score, accept, evaluable = _hand_scores(verifier, rows)
    assert evaluable.any() and not evaluable.all()
    np.testing.assert_allclose(verifier.decision_function(_flat(rows)), score, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(verifier.predict(_flat(rows)) == 1, accept)
    # A wrong labeling is accepted once its wrong markers are unassigned: what
    # is left is a correct partial labeling.
    swap = good[:10, [1, 0, 2, 3, 4]]
    assert np.all(verifier.predict(_flat(swap)) == 0)
    swap[:, :2] = np.nan
    assert np.all(verifier.predict(_flat(swap)) == 1)


def test_nothing_evaluable_scores_one(small_fit):
    verifier, good, _ = small_fit
    rows = np.full((3,) + good.shape[1:], np.nan)
    rows[1, 2] = good[0, 2]  # a single marker: no feature has all its markers
    rows[2, 4] = [1e6, -1e6, 3.0]
    np.testing.assert_array_equal(verifier.decision_function(_flat(rows)), 1.0)
    np.testing.assert_array_equal(verifier.predict(_flat(rows)), 1.0)


# --- Tolerance and quantile intervals ---------------------------------------------------------


def test_tolerance_widens_intervals_and_accepts_more(synthetic, synthetic_verifier):
    strict = _fit_synthetic(synthetic, tolerance=0.0)
    default = synthetic_verifier  # tolerance=1.0
    wide = _fit_synthetic(synthetic, tolerance=3.0)
    finite = np.isfinite(strict.interval_lower_)
    width = [v.interval_upper_[finite] - v.interval_lower_[finite] for v in (strict, default, wide)]
    np.testing.assert_allclose(width[1], 3 * width[0], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(width[2], 7 * width[0], rtol=1e-9, atol=1e-12)
    assert np.all(default.interval_lower_[finite] <= strict.interval_lower_[finite])
    assert np.all(default.interval_upper_[finite] >= strict.interval_upper_[finite])
    # Min / max over six people rejects many frames of new people; the margin carries over.
    test = synthetic["test"]
    assert _accepted(strict, test) < 0.9
    assert _accepted(default, test) >= 0.99
    # Per weak classifier, a wider interval accepts a superset of the frames.
    pool = strict.feature_pool_
    sel = strict.selected_features_
    values = FeaturePool(pool.kinds[sel], pool.tuples[sel], n_markers=15).evaluate(test)
    inside = [(values >= v.interval_lower_[sel]) & (values <= v.interval_upper_[sel]) for v in (strict, wide)]
    assert np.all(inside[1] >= inside[0]) and inside[1].sum() > inside[0].sum()


def test_interval_quantile_ignores_an_outlying_training_frame():
    good = _rigid_body(100, noise=1.0)
    positives = good.copy()
    positives[0] = positives[0, [1, 0, 2, 3, 4]]  # one mislabeled "correct" frame
    negatives = permute_labels(good, 3, random_state=0)[0]
    X = _flat(np.concatenate([positives, negatives]))
    y = np.r_[np.ones(100), np.zeros(100)]
    minmax = GeometricAdaBoostVerifier(random_state=0, tolerance=0.0).fit(X, y)
    robust = GeometricAdaBoostVerifier(random_state=0, tolerance=0.0, interval_quantile=0.02).fit(X, y)
    finite = np.isfinite(minmax.interval_lower_)
    assert np.all(robust.interval_lower_[finite] >= minmax.interval_lower_[finite])
    assert np.all(robust.interval_upper_[finite] <= minmax.interval_upper_[finite])
    new_swaps = _rigid_body(50, seed=1, noise=1.0)[:, [1, 0, 2, 3, 4]]
    # Every min/max interval contains the outlier, so that mislabeling is accepted ...
    assert _accepted(minmax, new_swaps) == 1.0
    # ... while the 2 % / 98 % quantiles leave it out.
    assert _accepted(robust, new_swaps) == 0.0
    assert _accepted(robust, _rigid_body(50, seed=2, noise=0.5)) == 1.0


# --- Leave-one-person-out check (groups) ----------------------------------------------------


def test_groups_check_removes_a_feature_that_separates_people():
    """One training person's marker 4 sits 40 mm higher: its elevations differ."""
    rng = np.random.RandomState(0)
    # Markers 0-3 on a horizontal rectangle: only elevations towards marker 4 tell them apart.
    template = np.array([[0.0, 0, 0], [120, 0, 0], [120, 80, 0], [0, 80, 0], [60, 40, 100]])
    people = []
    for person in range(4):
        body = template * rng.uniform(0.9, 1.1)
        if person == 3:
            body[4, 2] += 40.0
        people.append(body + rng.normal(scale=1.0, size=(60, 5, 3)))
    arr, who = np.concatenate(people), np.repeat(np.arange(4), 60)
    X, y, w, details = make_verifier_table(arr, n_partial=0, random_state=0, return_details=True)
    groups = who[details.frame]
    params = {"feature_kinds": ["elevation"], "random_state": 0}
    plain = GeometricAdaBoostVerifier(**params).fit(X, y, w)
    grouped = GeometricAdaBoostVerifier(**params).fit(X, y, w, groups=groups)
    check_off = GeometricAdaBoostVerifier(min_group_acceptance=0.0, **params).fit(X, y, w, groups=groups)

    def carries_over(verifier):
        """Per selected feature: do the other people's intervals accept every person?"""
        pool = FeaturePool(verifier.feature_kinds_, verifier.feature_markers_, n_markers=5)
        values = pool.evaluate(arr)
        ok = np.ones(pool.n_features, dtype=bool)
        for person in range(4):
            others = values[who != person]
            lo, hi = others.min(axis=0), others.max(axis=0)
            margin = verifier.tolerance * (hi - lo)
            mine = values[who == person]
            ok &= ((mine >= lo - margin) & (mine <= hi + margin)).mean(axis=0) >= 0.99
        return ok

    assert not carries_over(plain).all()  # without groups a person-separating feature is chosen
    assert (plain.feature_markers_[~carries_over(plain)] == 4).any()
    assert carries_over(grouped).all()
    assert not set(map(tuple, plain.feature_markers_[~carries_over(plain)])) & set(
        map(tuple, grouped.feature_markers_)
    )
    np.testing.assert_array_equal(check_off.selected_features_, plain.selected_features_)
    # Fewer than three people: nothing to compare, the check is skipped.
    two = who[details.frame] < 2
    np.testing.assert_array_equal(
        GeometricAdaBoostVerifier(**params).fit(X[two], y[two], w[two], groups=groups[two]).selected_features_,
        GeometricAdaBoostVerifier(**params).fit(X[two], y[two], w[two]).selected_features_,
    )


# --- Bad input ------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def table():
    good = _rigid_body(30)
    X = _flat(np.concatenate([good, good[:, [1, 0, 2, 3, 4]]]))
    return X, np.r_[np.ones(30), np.zeros(30)]


def test_too_few_markers(table):
    X, y = table
    with pytest.raises(ValueError, match=r"Too few markers for any feature: 1 marker\(s\)"):
        GeometricAdaBoostVerifier().fit(X[:, :3], y)


def test_all_nan(table):
    X, y = table
    with pytest.raises(ValueError, match="Every correct labeling in X is all NaN"):
        GeometricAdaBoostVerifier().fit(np.full_like(X, np.nan), y)
    Xp = X.copy()
    Xp[y == 1] = np.nan
    with pytest.raises(ValueError, match="Every correct labeling in X is all NaN"):
        GeometricAdaBoostVerifier().fit(Xp, y)


def test_single_class(table):
    X, y = table
    with pytest.raises(ValueError, match=r"binary classifier.*got 1 class\(es\): \[1.0\]"):
        GeometricAdaBoostVerifier().fit(X[y == 1], y[y == 1])


def test_partial_nan_triplet(table):
    X, y = table
    bad = X.copy()
    bad[4, 7] = np.nan  # the y of marker 2 only
    match = "Row 4 has some but not all coordinates of marker 2 NaN"
    with pytest.raises(ValueError, match=match):
        GeometricAdaBoostVerifier().fit(bad, y)
    fitted = GeometricAdaBoostVerifier(random_state=0).fit(X, y)
    with pytest.raises(ValueError, match=match):
        fitted.predict(bad)
    with pytest.raises(ValueError, match="Input X contains infinity"):
        fitted.predict(np.where(np.arange(X.shape[1]) == 0, np.inf, X))


def test_columns_not_a_multiple_of_three(table):
    X, y = table
    with pytest.raises(ValueError, match=r"3 columns per marker.*n_features=14 columns, which is not a multiple of 3"):
        GeometricAdaBoostVerifier().fit(X[:, :14], y)


def test_marker_model_must_match_columns(table):
    X, y = table
    with pytest.raises(ValueError, match="X has 15 columns .5 markers x 3. but the marker model has 15 markers"):
        GeometricAdaBoostVerifier(markers="helen-hayes").fit(X, y)


def test_collinear_markers_warn():
    rng = np.random.RandomState(0)
    t = np.linspace(0, 1, 4)[:, None] * np.array([100.0, 50.0, 30.0])
    good = t + rng.normal(scale=1e-9, size=(20, 4, 1)) * np.array([100.0, 50.0, 30.0])
    X = _flat(np.concatenate([good, good[:, [1, 0, 2, 3]]]))
    y = np.r_[np.ones(20), np.zeros(20)]
    with pytest.warns(UserWarning, match="collinear.*cannot tell a labeling from its left-right mirror"):
        GeometricAdaBoostVerifier(random_state=0).fit(X, y)


def test_unknown_feature_kind(table):
    X, y = table
    with pytest.raises(ValueError, match=r"Unknown feature kinds \['volume'\]; choose among distance"):
        GeometricAdaBoostVerifier(feature_kinds=["angle", "volume"]).fit(X, y)
    with pytest.raises(ValueError, match="feature_kinds must name at least one kind"):
        GeometricAdaBoostVerifier(feature_kinds=[]).fit(X, y)


def test_groups_and_sample_weight_checked(table):
    X, y = table
    with pytest.raises(ValueError, match=r"groups has shape \(59,\) but X has 60 rows"):
        GeometricAdaBoostVerifier().fit(X, y, groups=np.zeros(59))
    with pytest.raises(ValueError, match="must be non-negative"):
        GeometricAdaBoostVerifier().fit(X, y, sample_weight=np.r_[np.ones(59), -1.0])


def test_nothing_rejects_warns():
    good = _rigid_body(20)
    X = _flat(np.concatenate([good, good]))  # the "wrong" labelings equal the correct ones
    y = np.r_[np.ones(20), np.zeros(20)]
    with pytest.warns(UserWarning, match="No weak classifier rejects any wrong labeling"):
        verifier = GeometricAdaBoostVerifier(random_state=0).fit(X, y)
    assert verifier.feature_kinds_.size == 0
    assert np.all(verifier.predict(X) == 1)


# --- Real data ------------------------------------------------------------------------------


@pytest.mark.real_data
@pytest.mark.filterwarnings(_TARGET_NOT_REACHED)
def test_real_held_out_people(gait_mcgill):
    """Ten people (every 4th frame) train; two people the fit never saw are tested.

    Measured: with only four training people the held-out TPR ranged from 2 %
    to 100 % depending on who was held out, with ten it was 100 % for every
    pair; the full cross-validation is in benchmarks/results/verifier.md.
    """
    held_out = ["HC033A", "HC036A"]
    data = load_gait(gait_mcgill, trial_types=("Straight", "Turn"), exclude_trials=[BAD_TRIAL])
    train = np.flatnonzero(~np.isin(data.groups, held_out))[::4]
    X, y, w, details = make_verifier_table(
        data.marker_arrays[train], mirror=HELEN_HAYES.mirror, random_state=0, return_details=True
    )
    verifier = GeometricAdaBoostVerifier(markers=HELEN_HAYES, random_state=0)
    verifier.fit(X, y, w, groups=data.groups[train][details.frame])
    test = data.marker_arrays[np.isin(data.groups, held_out)]
    test = test[~np.isnan(test).any(axis=(1, 2))]
    assert len(test) > 900
    assert _accepted(verifier, test) >= 0.99
    assert _accepted(verifier, _all_swaps(test[::3])) <= 0.005
    assert _accepted(verifier, mirror_swap(test, HELEN_HAYES.mirror)) <= 0.005
    assert _accepted(verifier, permute_labels(test, "random", random_state=0)[0]) <= 0.005

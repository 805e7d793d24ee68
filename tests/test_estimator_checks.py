"""scikit-learn's estimator checks for the verifier, and the same contract on marker tables.

The verifier reads its table as 3 columns (x, y, z) per marker and needs at
least two markers for any geometric feature, so it rejects, on purpose and
with a clear ``ValueError``, most of the generic tables that scikit-learn's
checks build (2, 4, 5, 10 or 20 columns; 3 columns = one marker). Those
checks are listed as expected failures with their reason, strictly: one that
starts to pass fails the run, so the list cannot go stale. What each of them
checks is then checked below on tables the verifier does accept (the
pattern of imbalanced-learn's own checks on its own kind of data).
"""

import pickle
import re

import numpy as np
import pandas as pd
import pytest
from sklearn.base import clone
from sklearn.exceptions import DataConversionWarning, NotFittedError
from sklearn.pipeline import make_pipeline
from sklearn.utils import get_tags
from sklearn.utils.estimator_checks import parametrize_with_checks
from sklearn.utils.validation import check_is_fitted

from sklearn_mocap.verifier import GeometricAdaBoostVerifier

_COLUMNS = (
    "the check's table has a number of columns that is not a multiple of 3, while the "
    "verifier reads 3 columns (x, y, z) per marker and raises a ValueError saying so; "
    "the same contract is checked on marker tables in tests/test_estimator_checks.py"
)
_ONE_MARKER = (
    "the check's table has 3 columns, i.e. one marker, and every geometric feature needs "
    "at least 2 markers, so fit raises 'Too few markers for any feature'; the same "
    "contract is checked on marker tables in tests/test_estimator_checks.py"
)

EXPECTED_FAILED_CHECKS = {
    "check_fit_score_takes_y": _ONE_MARKER,
    "check_estimators_overwrite_params": _COLUMNS,
    "check_dont_overwrite_parameters": _ONE_MARKER,
    "check_estimators_fit_returns_self": _COLUMNS,
    "check_readonly_memmap_input": _COLUMNS,
    "check_n_features_in_after_fitting": _COLUMNS,
    "check_positive_only_tag_during_fit": _COLUMNS + " (iris: 4 columns)",
    "check_estimators_dtypes": _COLUMNS,
    "check_sample_weights_pandas_series": _COLUMNS,
    "check_sample_weights_not_an_array": _COLUMNS,
    "check_sample_weights_list": _ONE_MARKER,
    "check_sample_weights_shape": _COLUMNS,
    "check_sample_weights_not_overwritten": _COLUMNS,
    "check_dtype_object": _COLUMNS,
    "check_pipeline_consistency": _ONE_MARKER,
    "check_estimators_pickle": (
        "the check sets single cells to NaN; an unassigned marker is a whole NaN triplet "
        "and a triplet that is only partly NaN is rejected on purpose (a half-known point "
        "is a bug upstream); pickling, also of a verifier fitted on NaN markers, is "
        "checked on marker tables in tests/test_estimator_checks.py"
    ),
    "check_f_contiguous_array_estimator": _ONE_MARKER,
    "check_classifier_data_not_an_array": _COLUMNS,
    "check_classifiers_classes": _COLUMNS,
    "check_classifiers_train": (
        _COLUMNS + ". Beyond that, decision_function is the paper's score J (Eq. 2), in "
        "[0, 1], and the paper's hard rule accepts at J == 1 (every evaluable weak "
        "classifier accepts), not at J > 0 as the check assumes"
    ),
    "check_supervised_y_2d": _ONE_MARKER,
    "check_methods_sample_order_invariance": _ONE_MARKER,
    "check_methods_subset_invariance": _ONE_MARKER,
    "check_dict_unchanged": _ONE_MARKER,
    "check_fit_idempotent": _COLUMNS,
    "check_fit_check_is_fitted": _COLUMNS,
    "check_n_features_in": _COLUMNS,
    "check_fit2d_predict1d": _ONE_MARKER,
}


def _expected_failed_checks(estimator):
    return EXPECTED_FAILED_CHECKS


@parametrize_with_checks(
    [GeometricAdaBoostVerifier(max_features=10, random_state=0)],
    expected_failed_checks=_expected_failed_checks,
    xfail_strict=True,
)
def test_sklearn_compatible_estimator(estimator, check):
    check(estimator)


# --- The same contract on tables of marker coordinates -------------------------------------


def _marker_table(n=40, seed=0, missing=False):
    """Correct labelings of a rigid 5-marker body (noise 2 mm) and one-swap wrong ones."""
    rng = np.random.RandomState(seed)
    template = np.array([[0.0, 0, 0], [100, 0, 0], [0, 150, 0], [0, 0, 200], [80, 90, 40]])
    good = template + rng.normal(scale=2, size=(n, 5, 3))
    if missing:
        good[::4, 3] = np.nan
    bad = np.concatenate([good[:, [1, 0, 2, 3, 4]], good[:, [0, 1, 4, 3, 2]]])
    X = np.vstack([good, bad]).reshape(-1, 15)
    y = np.r_[np.ones(n, dtype=int), np.zeros(2 * n, dtype=int)]
    return X, y


@pytest.fixture(scope="module")
def table():
    return _marker_table()


@pytest.fixture
def verifier():
    return GeometricAdaBoostVerifier(max_features=10, random_state=0)


def _fitted_state(est):
    """Every fitted attribute, comparable with ==."""
    out = {}
    for key, value in vars(est).items():
        if not key.endswith("_"):
            continue
        if isinstance(value, pd.DataFrame):
            out[key] = value.to_dict("list")
        elif isinstance(value, np.ndarray):
            out[key] = (value.dtype.str, value.shape, value.tobytes())
        else:
            out[key] = value
    return out


def _assert_same_fit(a, b):
    sa, sb = _fitted_state(a), _fitted_state(b)
    assert sa.keys() == sb.keys()
    for key in sa:
        assert sa[key] == sb[key], key


def test_fit_returns_self_and_keeps_parameters(verifier, table):
    X, y = table
    params = {k: pickle.dumps(v) for k, v in verifier.get_params().items()}
    public_before = {k for k in vars(verifier) if not k.startswith("_")}
    assert verifier.fit(X, y) is verifier
    assert {k: pickle.dumps(v) for k, v in verifier.get_params().items()} == params
    added = {k for k in vars(verifier) if not k.startswith("_")} - public_before
    assert added and all(k.endswith("_") for k in added)
    assert verifier.n_features_in_ == 15
    assert verifier.predict(X).mean() > 0.3  # it learnt something: not all one class


def test_not_fitted_raises(verifier, table):
    X, _ = table
    with pytest.raises(NotFittedError):
        check_is_fitted(verifier)
    for method in ("predict", "decision_function"):
        with pytest.raises(NotFittedError):
            getattr(verifier, method)(X)


def test_separates_its_training_data(verifier, table):
    X, y = table
    verifier.fit(X, y)
    assert verifier.score(X, y) == 1.0
    assert np.all(verifier.decision_function(X[y == 1]) == 1.0)
    assert np.all(verifier.decision_function(X[y == 0]) < 1.0)


def test_fit_is_idempotent_and_predict_leaves_state_alone(verifier, table):
    X, y = table
    first = _fitted_state(clone(verifier).fit(X, y))
    verifier.fit(X[::-1], y[::-1])
    verifier.fit(X, y)
    assert _fitted_state(verifier) == first
    state = pickle.dumps(vars(verifier))
    verifier.predict(X)
    verifier.decision_function(X)
    assert pickle.dumps(vars(verifier)) == state


@pytest.mark.parametrize("missing", [False, True])
def test_pickle_round_trip(verifier, missing):
    X, y = _marker_table(missing=missing)
    verifier.fit(X, y)
    again = pickle.loads(pickle.dumps(verifier))
    np.testing.assert_array_equal(again.predict(X), verifier.predict(X))
    np.testing.assert_array_equal(again.decision_function(X), verifier.decision_function(X))
    assert again.feature_pool_ == verifier.feature_pool_


def test_n_features_in_checked_at_predict(verifier, table):
    X, y = table
    verifier.fit(X, y)
    msg = "X has 12 features, but GeometricAdaBoostVerifier is expecting 15 features"
    for method in ("predict", "decision_function"):
        with pytest.raises(ValueError, match=msg):
            getattr(verifier, method)(X[:, :12])
        with pytest.raises(ValueError, match="Expected 2D array"):
            getattr(verifier, method)(X[0])


@pytest.mark.parametrize("dtype", [np.float32, np.int64, np.int32, object])
def test_dtypes(verifier, table, dtype):
    X, y = table
    Xd = np.round(X).astype(dtype)
    verifier.fit(Xd, y)
    ref = clone(verifier).fit(np.round(X), y)
    np.testing.assert_array_equal(verifier.predict(Xd), ref.predict(np.round(X)))


def test_object_strings_rejected(verifier, table):
    X, y = table
    Xs = X.astype(object)
    Xs[0, 0] = "a"
    with pytest.raises(ValueError, match="could not convert"):
        verifier.fit(Xs, y)


def test_readonly_memmap_and_fortran_input(verifier, table, tmp_path):
    X, y = table
    ref = clone(verifier).fit(X, y).predict(X)
    path = tmp_path / "X.npy"
    np.save(path, X)
    Xm = np.load(path, mmap_mode="r")
    assert not Xm.flags.writeable
    np.testing.assert_array_equal(verifier.fit(Xm, y).predict(Xm), ref)
    Xf = np.asfortranarray(X)
    np.testing.assert_array_equal(clone(verifier).fit(Xf, y).predict(Xf), ref)


def test_lists_dataframes_and_string_classes(verifier, table):
    X, y = table
    ref = clone(verifier).fit(X, y).predict(X)
    names = np.array(["bad", "good"])  # sorted: classes_[1] == "good" is "correct labeling"
    verifier.fit(pd.DataFrame(X), pd.Series(names[y]), sample_weight=pd.Series(np.ones(len(y))))
    assert verifier.classes_.tolist() == ["bad", "good"]
    np.testing.assert_array_equal(verifier.predict(pd.DataFrame(X)), names[ref])
    as_lists = clone(verifier).fit(X.tolist(), names[y].tolist(), sample_weight=[1.0] * len(y))
    np.testing.assert_array_equal(as_lists.predict(X.tolist()), names[ref])


def test_y_column_vector_warns(verifier, table):
    X, y = table
    with pytest.warns(DataConversionWarning):
        verifier.fit(X, y[:, None])
    np.testing.assert_array_equal(verifier.predict(X), clone(verifier).fit(X, y).predict(X))


def test_sample_weight_shape_and_not_overwritten(verifier, table):
    X, y = table
    with pytest.raises(ValueError, match=r"sample_weight.shape == \(80,\), expected \(120,\)"):
        verifier.fit(X, y, sample_weight=np.ones(80))
    with pytest.raises(ValueError, match="Sample weights must be 1D"):
        verifier.fit(X, y, sample_weight=np.ones((120, 2)))
    w = np.r_[np.ones(40), np.full(80, 2.0)]
    kept = w.copy()
    verifier.fit(X, y, sample_weight=w)
    np.testing.assert_array_equal(w, kept)


def test_zero_weight_rows_are_left_out(verifier, table):
    """scikit-learn's convention: weight 0 is the same as removing the row."""
    X, y = table
    w = np.ones(len(y))
    w[[3, 50, 51, 90]] = 0
    dropped = clone(verifier).fit(X[w > 0], y[w > 0])
    verifier.fit(X, y, sample_weight=w)
    _assert_same_fit(verifier, dropped)
    # scikit-learn >= 1.9 says it in _check_sample_weight, the verifier before that.
    with pytest.raises(ValueError, match="at least one non-zero|zero for every row"):
        verifier.fit(X, y, sample_weight=np.zeros(len(y)))
    with pytest.raises(ValueError, match="1 class.*non-zero sample_weight"):
        verifier.fit(X, y, sample_weight=y.astype(float))


def test_multiclass_rejected(verifier, table):
    X, y = table
    y3 = y.copy()
    y3[:5] = 2
    with pytest.raises(ValueError, match="Only binary classification is supported"):
        verifier.fit(X, y3)
    with pytest.raises(ValueError, match="Unknown label type"):
        verifier.fit(X, np.linspace(0, 1, len(y)))


def test_order_and_subset_invariance(verifier, table):
    X, y = table
    verifier.fit(X, y)
    full_pred, full_score = verifier.predict(X), verifier.decision_function(X)
    perm = np.random.RandomState(1).permutation(len(X))
    np.testing.assert_array_equal(verifier.predict(X[perm]), full_pred[perm])
    np.testing.assert_array_equal(verifier.decision_function(X[perm]), full_score[perm])
    for batch in np.array_split(np.arange(len(X)), 7):
        np.testing.assert_array_equal(verifier.predict(X[batch]), full_pred[batch])
        np.testing.assert_array_equal(verifier.decision_function(X[batch]), full_score[batch])


def test_pipeline_and_score(verifier, table):
    X, y = table
    pipe = make_pipeline(clone(verifier)).fit(X, y)
    np.testing.assert_array_equal(pipe.predict(X), verifier.fit(X, y).predict(X))
    assert pipe.score(X, y) == verifier.score(X, y)


def test_tags():
    tags = get_tags(GeometricAdaBoostVerifier())
    assert tags.estimator_type == "classifier"
    assert tags.input_tags.allow_nan
    assert not tags.classifier_tags.multi_class
    assert tags.input_tags.two_d_array


def test_parameter_validation(table):
    X, y = table
    for params, name in [
        ({"tolerance": -1.0}, "tolerance"),
        ({"interval_quantile": 0.5}, "interval_quantile"),
        ({"max_features": 0}, "max_features"),
        ({"feature_kinds": "chiral"}, "feature_kinds"),
        ({"vertical_axis": "w"}, "vertical_axis"),
    ]:
        with pytest.raises(ValueError, match=re.escape(f"The '{name}' parameter")):
            GeometricAdaBoostVerifier(**params).fit(X, y)

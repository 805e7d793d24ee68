"""``target_hit_rate`` in the completion pass (issue 34, item 2): how clearly a tie must be won.

The real-data test reuses conftest's ``real_labeler_file`` (trained by
``train`` on five people's straight walks) on a static trial of a person it
never saw, whose clouds hold many equally good labelings.
"""

from __future__ import annotations

import warnings

import joblib
import numpy as np
import pytest

from sklearn_mocap import LabelRateWarning, MarkerLabeler
from sklearn_mocap.datasets import load_gait
from sklearn_mocap.labeler import tie_break_scale
from sklearn_mocap.solver._stages import per_marker_margins

#: A person ``real_labeler_file`` never saw, whose static clouds tie often.
STATIC_PERSON = "HC044A"


def test_the_margins_scale_with_the_targets_log_odds_and_are_kept_at_the_default():
    targets = [0.3, 0.5, 0.9, 0.99, 0.999, 0.9999, 0.99999, 1.0]
    scale = tie_break_scale(targets, len(targets))
    assert MarkerLabeler().target_hit_rate == 0.9999 and scale[5] == 1.0
    assert scale[0] == scale[1] == 0.0 and np.isinf(scale[-1])
    assert np.all(np.diff(scale[1:]) > 0)  # a stricter target always asks more
    np.testing.assert_allclose(scale[3], np.log(99) / np.log(9999))
    # One target for every marker, or one each.
    assert tie_break_scale(0.99, 4).tolist() == tie_break_scale([0.99] * 4, 4).tolist()


def test_a_wrong_number_of_targets_or_margins_is_refused_by_name():
    with pytest.raises(ValueError, match="target_hit_rate has 3 values; the marker model has 15 markers"):
        tie_break_scale([0.99, 0.999, 0.9999], 15)
    with pytest.raises(ValueError, match="tie break margin must be one number or 15"):
        per_marker_margins(np.ones(3), 15)
    with pytest.raises(ValueError, match="none negative or NaN"):
        per_marker_margins(np.full(15, np.nan), 15)
    np.testing.assert_array_equal(per_marker_margins(2.0, 3), [2.0, 2.0, 2.0])


@pytest.mark.real_data
def test_a_stricter_target_leaves_ties_open_that_the_default_decides(real_labeler_file, gait_mcgill):
    labeler = joblib.load(real_labeler_file).set_params(n_jobs=1)
    data = load_gait(gait_mcgill, subjects=[STATIC_PERSON], trial_types="Static")
    rng = np.random.default_rng(0)
    orders = [rng.permutation(len(f)) for f in data.frames[:60]]
    frames = [f[order] for f, order in zip(data.frames, orders)]
    margins = (labeler.completion_.tie_break_margin, labeler.completion_.occlusion_tie_break_margin)

    def labels_at(target):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", LabelRateWarning)  # a pose the walks never held: some markers seldom
            return labeler.set_params(target_hit_rate=target).predict(frames)

    default, strict, loose = labels_at(0.9999), labels_at(1.0), labels_at(0.99)
    # Set on the fitted labeler: its completion solver is shared, not changed.
    assert (labeler.completion_.tie_break_margin, labeler.completion_.occlusion_tie_break_margin) == margins
    n_labeled = [sum(int((lab >= 0).sum()) for lab in run) for run in (strict, default, loose)]
    assert n_labeled[0] < n_labeled[1] <= n_labeled[2]
    # Ties left open: every label the strict target gives, the default gives the same.
    for strict_labels, default_labels in zip(strict, default):
        given = strict_labels >= 0
        np.testing.assert_array_equal(strict_labels[given], default_labels[given])
    # The default target is the completion solver's own margins: the same labels as no scaling at all.
    assert labeler.set_params(target_hit_rate=0.9999)._completion_at_target() is labeler.completion_


@pytest.mark.real_data
def test_evaluate_takes_the_target_for_this_labeling_and_refuses_one_out_of_range(
    real_labeler_file, gait_mcgill, capsys
):
    import re
    from pathlib import Path

    from sklearn_mocap.cli import main

    static = sorted((Path(gait_mcgill) / STATIC_PERSON / "Static").glob("*.c3d"))[0]

    def recall(*options):
        assert main(["evaluate", str(real_labeler_file), str(static), "--n-jobs", "1", *options]) == 0
        return float(re.search(r"FA [0-9.]+%, FO [0-9.]+%, recall ([0-9.]+)%", capsys.readouterr().out).group(1))

    assert recall("--target-hit-rate", "1") < recall()
    assert main(["evaluate", str(real_labeler_file), str(static), "--target-hit-rate", "2"]) == 1
    assert "--target-hit-rate must be between 0 and 1" in capsys.readouterr().err

"""Labeling metrics of the reference paper, per marker and overall, and scorers.

Convention: ``y_true`` and ``y_pred`` hold, for every frame, one label per
point of that frame (the same points, in the same order): the index of the
model marker the point is, or ``-1`` for a point that is no marker (truth) or
that the labeler left unlabeled (prediction). A list of 1-D integer arrays
(ragged, as labelers' ``predict`` returns), or 2-D arrays read row by row.

For marker ``j`` in a frame:

present
    ``j`` occurs in ``y_true``.
assigned
    ``j`` occurs in ``y_pred``; the assignment is *wrong* if the point that
    ``y_pred`` calls ``j`` is not ``j`` in ``y_true`` (another marker, or a
    ghost).
occlusion declaration
    ``j`` does not occur in ``y_pred``: the labeler says "occluded"; the
    declaration is *false* if ``j`` is present.

From these, over all frames (paper Sec. 6, Table 3):

* :func:`false_assignment_rate` (FA) = wrong assignments / assignments;
* :func:`false_occlusion_rate` (FO) = false declarations / declarations;
* :func:`present_recall` = correctly labeled present markers / present markers;
* :func:`ghost_rejection_rate` = non-marker points left at ``-1`` / non-marker
  points;
* :func:`labeling_score`, one number that neither labeling nothing nor
  labeling everything can game (see there).

FA alone is zero for a labeler that labels nothing, FO alone for one that
labels everything; report both, with recall (:func:`labeling_report` does).

2-D label arrays are read row by row and every entry counts as a point.
Frames padded to a 3-D array carry padding entries in their labels: pass
lists without padding, or pad ``y_true`` and ``y_pred`` alike with ``-1``,
which leaves FA, FO and recall unchanged (but counts padding entries as
rejected ghosts).
"""

from __future__ import annotations

import copy
import numbers
from dataclasses import dataclass

import numpy as np
from sklearn.metrics import get_scorer as _sklearn_get_scorer
from sklearn.metrics import make_scorer

from .frames import _label_array

__all__ = [
    "SCORERS",
    "false_assignment_rate",
    "false_occlusion_rate",
    "fa_scorer",
    "fo_scorer",
    "get_scorer",
    "ghost_rejection_rate",
    "ghost_rejection_scorer",
    "labeling_report",
    "labeling_score",
    "labeling_scorer",
    "present_recall",
    "recall_scorer",
]


def _rows(y, name: str) -> list:
    if y is None or isinstance(y, (str, bytes)):
        raise ValueError(f"{name} must be a list of per-frame label arrays; got {y!r}.")
    if isinstance(y, np.ndarray) and y.dtype != object:
        if y.ndim != 2:
            raise ValueError(
                f"{name} as one array must be 2-D (n_frames, n_points); got shape {y.shape}. "
                "Pass ragged labels as a list of 1-D arrays, one per frame."
            )
        return list(y)
    try:
        return list(y)
    except TypeError:
        raise ValueError(
            f"{name} must be a list of per-frame label arrays; got {type(y).__name__}."
        ) from None


@dataclass
class _Counts:
    """Per-marker counts over all frames, and the ghost counts."""

    present: np.ndarray
    assigned: np.ndarray
    correct: np.ndarray
    wrong: np.ndarray
    declared: np.ndarray
    false_occlusions: np.ndarray
    ghosts: int
    ghosts_rejected: int


def _count(y_true, y_pred, n_markers=None, marker_names=None) -> _Counts:
    """Validate a pair of labelings and count what the metrics need."""
    rows_true = _rows(y_true, "y_true")
    rows_pred = _rows(y_pred, "y_pred")
    if len(rows_true) != len(rows_pred):
        raise ValueError(
            f"y_true has {len(rows_true)} frames but y_pred has {len(rows_pred)}."
        )
    true = [_label_array(r, i, marker_names) for i, r in enumerate(rows_true)]
    pred = [_label_array(r, i, marker_names) for i, r in enumerate(rows_pred)]
    for i, (a, b) in enumerate(zip(true, pred)):
        if a.shape[0] != b.shape[0]:
            raise ValueError(
                f"Frame {i} has {a.shape[0]} labels in y_true but {b.shape[0]} in y_pred; "
                "both must label the same points."
            )
    n_frames = len(true)
    sizes = np.array([a.shape[0] for a in true], dtype=np.int64)
    t = np.concatenate(true) if n_frames else np.empty(0, np.int64)
    p = np.concatenate(pred) if n_frames else np.empty(0, np.int64)
    frame = np.repeat(np.arange(n_frames), sizes)
    for name, lab in (("y_true", t), ("y_pred", p)):
        if lab.size and lab.min() < -1:
            k = int(np.argmax(lab < -1))
            raise ValueError(
                f"Label {int(lab[k])} in frame {int(frame[k])} of {name} is out of range: "
                "labels are -1 (no marker) or a marker index."
            )
    if n_markers is None:
        n_markers = int(max(t.max(initial=-1), p.max(initial=-1))) + 1
    elif not isinstance(n_markers, numbers.Integral) or n_markers < 0:
        raise ValueError(f"n_markers must be a non-negative integer; got {n_markers!r}.")
    n_markers = int(n_markers)

    def table(lab, name):
        is_marker = lab >= 0
        if np.any(lab >= n_markers):
            k = int(np.argmax(lab >= n_markers))
            raise ValueError(
                f"Label {int(lab[k])} in frame {int(frame[k])} of {name} is out of range: "
                f"labels are -1 (no marker) or a marker index in 0..{n_markers - 1}."
            )
        hits = np.zeros((n_frames, n_markers), dtype=np.int64)
        np.add.at(hits, (frame[is_marker], lab[is_marker]), 1)
        if np.any(hits > 1):
            f, j = np.argwhere(hits > 1)[0]
            shown = marker_names[j] if marker_names is not None else int(j)
            raise ValueError(
                f"Marker {shown!r} is labeled on more than one point in frame {f} of {name}."
            )
        return hits.astype(bool)

    present = table(t, "y_true")
    assigned = table(p, "y_pred")
    correct = np.zeros_like(assigned)
    hit = (p >= 0) & (p == t)
    correct[frame[hit], p[hit]] = True
    ghost = t == -1
    return _Counts(
        present=present.sum(axis=0),
        assigned=assigned.sum(axis=0),
        correct=correct.sum(axis=0),
        wrong=(assigned & ~correct).sum(axis=0),
        declared=(~assigned).sum(axis=0),
        false_occlusions=(~assigned & present).sum(axis=0),
        ghosts=int(ghost.sum()),
        ghosts_rejected=int((ghost & (p == -1)).sum()),
    )


def _check_zero_division(value):
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"zero_division must be a number or np.nan; got {value!r}.")
    return float(value)


def _ratio(num, den, zero_division):
    zero_division = _check_zero_division(zero_division)
    num, den = np.asarray(num, dtype=np.float64), np.asarray(den, dtype=np.float64)
    with np.errstate(invalid="ignore", divide="ignore"):
        out = np.where(den > 0, num / np.where(den > 0, den, 1.0), zero_division)
    return float(out) if out.ndim == 0 else out


def false_assignment_rate(y_true, y_pred, *, zero_division=0.0) -> float:
    """Wrong assignments over all assignments (the paper's FA).

    An assignment is a marker that ``y_pred`` puts on a point; it is wrong
    when that point is another marker or no marker in ``y_true``.

    Parameters
    ----------
    y_true, y_pred : list of array-like of int, or 2-D arrays
        True and predicted label of every point of every frame.
    zero_division : float, default=0.0
        The value when nothing was assigned at all: no assignment, so no
        false assignment. Note that this is what a labeler that labels
        nothing gets; look at recall too.

    Returns
    -------
    rate : float

    Examples
    --------
    >>> from sklearn_mocap.metrics import false_assignment_rate
    >>> y_true = [[0, 1, 2, -1]]
    >>> y_pred = [[0, 2, 1, -1]]  # markers 1 and 2 swapped
    >>> round(false_assignment_rate(y_true, y_pred), 4)
    0.6667
    """
    c = _count(y_true, y_pred)
    return _ratio(c.wrong.sum(), c.assigned.sum(), zero_division)


def false_occlusion_rate(y_true, y_pred, n_markers=None, *, zero_division=0.0) -> float:
    """False occlusion declarations over all occlusion declarations (the paper's FO).

    A marker is declared occluded in a frame when ``y_pred`` does not put it
    on any point; the declaration is false when the marker is present in
    ``y_true``.

    Parameters
    ----------
    y_true, y_pred : list of array-like of int, or 2-D arrays
    n_markers : int, optional
        Number of markers of the model. Needed because a declaration is a
        marker *absent* from ``y_pred``: a marker that appears nowhere still
        counts as declared occluded in every frame. By default the largest
        label seen plus one, which is right whenever the last marker of the
        model occurs somewhere in the labels; pass it to be sure.
    zero_division : float, default=0.0
        The value when no occlusion was declared: no declaration, so no
        false declaration.

    Returns
    -------
    rate : float

    Examples
    --------
    >>> from sklearn_mocap.metrics import false_occlusion_rate
    >>> y_true = [[0, 1, 2]]
    >>> y_pred = [[0, -1, -1]]  # 1 and 2 declared occluded, both present
    >>> false_occlusion_rate(y_true, y_pred, n_markers=4)  # 3 was truly absent
    0.6666666666666666
    """
    c = _count(y_true, y_pred, n_markers)
    return _ratio(c.false_occlusions.sum(), c.declared.sum(), zero_division)


def present_recall(y_true, y_pred, *, zero_division=1.0) -> float:
    """Share of present markers that got their own point.

    Parameters
    ----------
    y_true, y_pred : list of array-like of int, or 2-D arrays
    zero_division : float, default=1.0
        The value when no marker is present in any frame: there was nothing
        to find, so nothing was missed (with 1.0 a labeler that also
        assigns nothing then scores 1 on :func:`labeling_score` too).

    Returns
    -------
    recall : float

    Examples
    --------
    >>> from sklearn_mocap.metrics import present_recall
    >>> present_recall([[0, 1, 2, 3]], [[0, 1, -1, 2]])
    0.5
    """
    c = _count(y_true, y_pred)
    return _ratio(c.correct.sum(), c.present.sum(), zero_division)


def ghost_rejection_rate(y_true, y_pred, *, zero_division=1.0) -> float:
    """Share of non-marker points (true label ``-1``) that the labeler left at ``-1``.

    Parameters
    ----------
    y_true, y_pred : list of array-like of int, or 2-D arrays
    zero_division : float, default=1.0
        The value when there is no non-marker point: nothing to reject,
        nothing wrongly kept.

    Returns
    -------
    rate : float

    Examples
    --------
    >>> from sklearn_mocap.metrics import ghost_rejection_rate
    >>> ghost_rejection_rate([[0, -1, -1]], [[0, 1, -1]])
    0.5
    """
    c = _count(y_true, y_pred)
    return _ratio(c.ghosts_rejected, c.ghosts, zero_division)


def labeling_score(y_true, y_pred, *, beta=1.0, zero_division=1.0) -> float:
    """One balanced number: the F-score of precision ``1 - FA`` and recall.

    ``F_beta = (1 + beta^2) * correct / (beta^2 * present + assigned)``, i.e.
    the harmonic mean of ``1 - FA`` (the share of assignments that are
    right) and :func:`present_recall`. With ``beta=1`` it is the Dice
    overlap between the predicted and the true (point, marker) pairs.

    Why this one: labeling nothing gives recall 0, so the score is 0;
    labeling everything (putting occluded markers on ghosts or on other
    markers' points) adds wrong assignments to the denominator and nothing
    to the numerator, so the score drops. A harmonic mean cannot be carried
    by one good term, unlike an arithmetic mean, and unlike the product
    ``recall * (1 - FA)`` it is the standard F-measure, comparable across
    papers. False assignments cost more than gaps in practice (a swap
    corrupts the trajectory, a gap gets filled): choose ``beta < 1`` to
    weigh them more, e.g. ``beta=0.5``.

    Parameters
    ----------
    y_true, y_pred : list of array-like of int, or 2-D arrays
    beta : float, default=1.0
        Weight of recall against ``1 - FA``; must be positive.
    zero_division : float, default=1.0
        The value when no marker is present and none is assigned.

    Returns
    -------
    score : float
        In [0, 1], higher is better.

    Examples
    --------
    >>> from sklearn_mocap.metrics import labeling_score
    >>> y_true = [[0, 1, 2, 3]]
    >>> labeling_score(y_true, [[0, 1, 2, 3]]), labeling_score(y_true, [[-1, -1, -1, -1]])
    (1.0, 0.0)
    >>> round(labeling_score(y_true, [[0, 1, -1, -1]]), 4)  # precision 1, recall 0.5
    0.6667
    """
    if isinstance(beta, bool) or not isinstance(beta, numbers.Real) or not beta > 0:
        raise ValueError(f"beta must be a positive number; got {beta!r}.")
    c = _count(y_true, y_pred)
    b2 = float(beta) ** 2
    denominator = b2 * c.present.sum() + c.assigned.sum()
    return _ratio((1 + b2) * c.correct.sum(), denominator, zero_division)


def labeling_report(y_true, y_pred, marker_names, *, zero_division=None):
    """Per-marker table of the paper's Table 3, with recall, average and overall rows.

    Parameters
    ----------
    y_true, y_pred : list of array-like, or 2-D arrays
        Marker indices (or marker names) and ``-1``.
    marker_names : sequence of str
        The model's marker names, in model order; their number is the
        number of markers.
    zero_division : float, optional
        The value of a rate with an empty denominator (a marker never
        assigned, never declared occluded, or never present). By default
        each rate's own default: 0 for FA and FO, 1 for recall (see the
        functions).

    Returns
    -------
    report : pandas.DataFrame
        Indexed by marker name, then ``"Average"`` (the mean of every column
        over markers, as in the paper's Table 3) and ``"Overall"`` (counts
        summed, rates pooled over all frames and markers). Columns: ``FA #``
        (wrong assignments), ``FA %`` (of assignments), ``FO #`` (false
        occlusion declarations), ``FO %`` (of declarations), ``assigned``,
        ``occlusion declarations``, ``present``, ``recall %``. The ghost
        rejection rate is in ``report.attrs["ghost_rejection_rate"]``.

    Examples
    --------
    >>> from sklearn_mocap.metrics import labeling_report
    >>> report = labeling_report([[0, 1, -1]], [[1, 0, -1]], ["LASI", "RASI"])
    >>> report["FA %"].tolist()
    [100.0, 100.0, 100.0, 100.0]
    >>> report.index.tolist()
    ['LASI', 'RASI', 'Average', 'Overall']
    """
    import pandas as pd

    if isinstance(marker_names, str):
        raise ValueError("marker_names must be a sequence of names, not one string.")
    names = [str(n) for n in marker_names]
    if not names:
        raise ValueError("marker_names must name at least one marker.")
    c = _count(y_true, y_pred, n_markers=len(names), marker_names=names)
    zd = {"fa": 0.0, "fo": 0.0, "recall": 1.0}
    if zero_division is not None:
        zd = dict.fromkeys(zd, zero_division)
    table = pd.DataFrame(
        {
            "FA #": c.wrong,
            "FA %": 100 * _ratio(c.wrong, c.assigned, zd["fa"]),
            "FO #": c.false_occlusions,
            "FO %": 100 * _ratio(c.false_occlusions, c.declared, zd["fo"]),
            "assigned": c.assigned,
            "occlusion declarations": c.declared,
            "present": c.present,
            "recall %": 100 * _ratio(c.correct, c.present, zd["recall"]),
        },
        index=pd.Index(names, name="marker"),
    ).astype(float)
    average = table.mean(axis=0)
    overall = table.sum(axis=0)
    overall["FA %"] = 100 * _ratio(c.wrong.sum(), c.assigned.sum(), zd["fa"])
    overall["FO %"] = 100 * _ratio(c.false_occlusions.sum(), c.declared.sum(), zd["fo"])
    overall["recall %"] = 100 * _ratio(c.correct.sum(), c.present.sum(), zd["recall"])
    report = pd.concat([table, average.to_frame("Average").T, overall.to_frame("Overall").T])
    report.index.name = "marker"
    report.attrs["ghost_rejection_rate"] = _ratio(c.ghosts_rejected, c.ghosts, 1.0)
    return report


#: Scorers for ``cross_val_score`` / ``GridSearchCV`` with labelers whose
#: ``predict(frames)`` returns per-point labels. FA and FO are losses, so their
#: scorers return the negated rate (greater is better, as sklearn expects).
fa_scorer = make_scorer(false_assignment_rate, greater_is_better=False)
fo_scorer = make_scorer(false_occlusion_rate, greater_is_better=False)
recall_scorer = make_scorer(present_recall)
ghost_rejection_scorer = make_scorer(ghost_rejection_rate)
labeling_scorer = make_scorer(labeling_score)

#: Scorer names understood by :func:`get_scorer`.
SCORERS = {
    "false_assignment_rate": fa_scorer,
    "false_occlusion_rate": fo_scorer,
    "recall": recall_scorer,
    "ghost_rejection_rate": ghost_rejection_scorer,
    "labeling_score": labeling_scorer,
}


def get_scorer(scoring):
    """A scorer by name: the labeling scorers of :data:`SCORERS`, else sklearn's.

    Parameters
    ----------
    scoring : str, callable or None
        One of ``"false_assignment_rate"``, ``"false_occlusion_rate"``,
        ``"recall"`` (present-marker recall, shadowing sklearn's
        classification recall), ``"ghost_rejection_rate"``,
        ``"labeling_score"``; any other name, a callable or ``None`` goes to
        :func:`sklearn.metrics.get_scorer`.

    Returns
    -------
    scorer : callable
        A copy, as sklearn's ``get_scorer`` returns.

    Examples
    --------
    >>> from sklearn_mocap.metrics import get_scorer
    >>> get_scorer("labeling_score")
    make_scorer(labeling_score, response_method='predict')
    >>> get_scorer("accuracy")
    make_scorer(accuracy_score, response_method='predict')
    """
    if isinstance(scoring, str) and scoring in SCORERS:
        return copy.deepcopy(SCORERS[scoring])
    return _sklearn_get_scorer(scoring)

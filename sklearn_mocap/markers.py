"""Marker models: the ordered marker names a labeler assigns, and the vertical axis.

A marker model is the vocabulary of a labeling. Label ``j`` of a point means "this
point is marker ``model.names[j]``"; label ``-1`` means "this point is no marker
of the model" (a ghost, a fragment, a marker of another marker set).

The vertical axis matters because two kinds of feature use it: height
differences, and the chirality terms that tell left from right (a reflection
keeps every distance and angle, so without a known "up" a labeling and its
left-right mirror look the same).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "HELEN_HAYES",
    "MarkerModel",
    "get_marker_model",
]

_AXES = {"x": 0, "y": 1, "z": 2}

#: The 15 Helen Hayes / Plug-in Gait lower-body markers of the reference paper,
#: in the paper's order (pelvis, thighs, knees, tibias, ankles, heels, toes).
HELEN_HAYES_NAMES = (
    "LASI",
    "RASI",
    "SACR",
    "LTHI",
    "RTHI",
    "LKNE",
    "RKNE",
    "LTIB",
    "RTIB",
    "LANK",
    "RANK",
    "LHEE",
    "RHEE",
    "LTOE",
    "RTOE",
)


def _axis_index(vertical_axis) -> int:
    if isinstance(vertical_axis, str) and vertical_axis.lower() in _AXES:
        return _AXES[vertical_axis.lower()]
    if isinstance(vertical_axis, (int, np.integer)) and not isinstance(vertical_axis, bool):
        if 0 <= int(vertical_axis) <= 2:
            return int(vertical_axis)
    raise ValueError(
        f"vertical_axis must be 'x', 'y', 'z' or 0, 1, 2; got {vertical_axis!r}."
    )


#: Markers whose place along a body segment is the clinician's choice (Plug-in
#: Gait's thigh and tibia markers, often on wands): their suffix, and the
#: suffixes of the same side's markers at the segment's lower and upper end.
_SEGMENT_MARKERS = {"THI": ("KNE", "ASI"), "TIB": ("ANK", "KNE")}


def _mirror_name(name: str) -> str | None:
    """Name of the left-right counterpart by the usual L/R prefix convention."""
    if len(name) > 1 and name[0] in "LR":
        return ("R" if name[0] == "L" else "L") + name[1:]
    return None


@dataclass(frozen=True)
class MarkerModel:
    """Ordered marker names of a marker set, with the vertical axis of the lab.

    Parameters
    ----------
    names : sequence of str
        Marker names in model order; label ``j`` means ``names[j]``. Names must
        be unique and non-empty.
    vertical_axis : {'x', 'y', 'z'} or int, default='z'
        The axis that points up in the capture volume (C3D files from Vicon
        and most gait labs use z-up; some animation pipelines use y-up).
    name : str, default='custom'
        A short name for the model, used in reports.

    Attributes
    ----------
    n_markers : int
        Number of markers.
    axis : int
        The vertical axis as an index 0, 1 or 2.
    mirror : ndarray of shape (n_markers,)
        ``mirror[j]`` is the index of the left-right counterpart of marker
        ``j`` (found by swapping a leading ``L``/``R``), or ``j`` itself for a
        midline marker such as ``SACR``.
    placement_segments : ndarray of shape (n_segment_markers, 3)
        One row ``[marker, lower, upper]`` per marker that sits somewhere
        along a segment, by Plug-in Gait names: ``LTHI`` between ``LKNE`` and
        ``LASI``, ``LTIB`` between ``LANK`` and ``LKNE`` (and the right side's),
        where the model has all three. Where along the segment is the
        clinician's choice, so it differs from person to person (see
        ``placement_augmentation`` of :class:`~sklearn_mocap.solver.PartialSolver`).

    Examples
    --------
    >>> from sklearn_mocap.markers import MarkerModel, HELEN_HAYES
    >>> HELEN_HAYES.n_markers
    15
    >>> HELEN_HAYES.index("SACR")
    2
    >>> model = MarkerModel(["LASI", "RASI", "SACR"], vertical_axis="y")
    >>> model.mirror.tolist()
    [1, 0, 2]
    >>> HELEN_HAYES.placement_segments[0].tolist()  # LTHI slides between LKNE and LASI
    [3, 5, 0]
    """

    names: tuple = field()
    vertical_axis: object = "z"
    name: str = "custom"

    def __post_init__(self):
        names = self.names
        if isinstance(names, str):
            raise ValueError(
                "names must be a sequence of marker names, not one string; "
                f"got {names!r}."
            )
        names = tuple(str(n) for n in names)
        if len(names) == 0:
            raise ValueError("A marker model needs at least one marker name.")
        if any(not n for n in names):
            raise ValueError("Marker names must be non-empty strings.")
        seen, repeated = set(), []
        for n in names:
            if n in seen:
                repeated.append(n)
            seen.add(n)
        if repeated:
            raise ValueError(f"Marker names must be unique; repeated: {sorted(set(repeated))}.")
        object.__setattr__(self, "names", names)
        _axis_index(self.vertical_axis)  # validate early

    @property
    def n_markers(self) -> int:
        return len(self.names)

    @property
    def axis(self) -> int:
        return _axis_index(self.vertical_axis)

    @property
    def mirror(self) -> np.ndarray:
        position = {n: j for j, n in enumerate(self.names)}
        out = np.arange(self.n_markers)
        for j, n in enumerate(self.names):
            counterpart = _mirror_name(n)
            if counterpart in position:
                out[j] = position[counterpart]
        return out

    @property
    def placement_segments(self) -> np.ndarray:
        position = {n: j for j, n in enumerate(self.names)}
        rows = []
        for j, n in enumerate(self.names):
            side, suffix = n[:1], n[1:]
            if side in ("L", "R") and suffix in _SEGMENT_MARKERS:
                lower, upper = (position.get(side + end) for end in _SEGMENT_MARKERS[suffix])
                if lower is not None and upper is not None:
                    rows.append((j, lower, upper))
        return np.array(rows, dtype=np.int64).reshape(-1, 3)

    def index(self, name: str) -> int:
        """Index of one marker name; a clear error for a name the model lacks."""
        try:
            return self.names.index(name)
        except ValueError:
            raise ValueError(
                f"Unknown marker name {name!r} for marker model {self.name!r}; "
                f"known names: {', '.join(self.names)}."
            ) from None

    def indices(self, names) -> np.ndarray:
        """Indices of several marker names, in the order given."""
        return np.array([self.index(n) for n in names], dtype=np.int64)

    def subset(self, names) -> "MarkerModel":
        """The model restricted to some of its markers, in the order given."""
        self.indices(names)  # raises on an unknown name
        return MarkerModel(tuple(names), self.vertical_axis, name=f"{self.name}-subset")


#: The 15-marker lower-body model of the paper, z-up as in Vicon C3D files.
HELEN_HAYES = MarkerModel(HELEN_HAYES_NAMES, vertical_axis="z", name="helen-hayes")

_BUILT_IN = {"helen-hayes": HELEN_HAYES}


def get_marker_model(markers="helen-hayes", vertical_axis=None) -> MarkerModel:
    """Resolve what a user passes as ``markers=`` into a :class:`MarkerModel`.

    Parameters
    ----------
    markers : str, sequence of str or MarkerModel, default='helen-hayes'
        A built-in model name (``'helen-hayes'``), a list of marker names, or a
        model.
    vertical_axis : {'x', 'y', 'z'}, int or None, default=None
        Overrides the model's vertical axis when given.

    Returns
    -------
    model : MarkerModel

    Examples
    --------
    >>> from sklearn_mocap.markers import get_marker_model
    >>> get_marker_model("helen-hayes").names[:3]
    ('LASI', 'RASI', 'SACR')
    >>> get_marker_model(["LKNE", "RKNE"], vertical_axis="y").axis
    1
    """
    if isinstance(markers, MarkerModel):
        model = markers
    elif isinstance(markers, str):
        if markers not in _BUILT_IN:
            raise ValueError(
                f"Unknown marker model {markers!r}; built-in models: "
                f"{', '.join(sorted(_BUILT_IN))}, or pass a list of marker names."
            )
        model = _BUILT_IN[markers]
    else:
        model = MarkerModel(tuple(markers), "z" if vertical_axis is None else vertical_axis)
    if vertical_axis is not None and _axis_index(vertical_axis) != model.axis:
        model = MarkerModel(model.names, vertical_axis, name=model.name)
    return model

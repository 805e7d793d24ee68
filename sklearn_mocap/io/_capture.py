"""The :class:`Capture` record that every reader returns, and helpers shared by writers."""

from __future__ import annotations

import contextlib
import contextvars
import os
import tempfile
import uuid
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..markers import MarkerModel

__all__ = ["Capture"]

#: Factor that turns a length in these units into millimetres.
_TO_MM = {"mm": 1.0, "cm": 10.0, "m": 1000.0}


def _units_scale(units, source) -> float:
    """Millimetres per unit of ``units`` (``''`` counts as mm, as most writers mean)."""
    key = str(units).strip().lower()
    if key == "":
        return 1.0
    if key not in _TO_MM:
        raise ValueError(
            f"{source}: unknown length unit {units!r}; supported units are "
            f"{', '.join(sorted(_TO_MM))}."
        )
    return _TO_MM[key]


def _clouds(coords, present, trajectory_label):
    """Per-frame clouds from trajectories: the present points, their labels and trajectory indices.

    ``coords`` is ``(n_frames, n_trajectories, 3)``, ``present`` the
    ``(n_frames, n_trajectories)`` mask, ``trajectory_label`` the model
    marker index of every trajectory (``-1`` for no model marker).
    """
    frames, labels, point_trajectory = [], [], []
    for f in range(coords.shape[0]):
        idx = np.flatnonzero(present[f])
        frames.append(np.ascontiguousarray(coords[f, idx]))
        labels.append(trajectory_label[idx])
        point_trajectory.append(idx.astype(np.int64))
    return frames, labels, point_trajectory


def _check_on_missing(on_missing) -> str:
    if on_missing not in ("raise", "ignore"):
        raise ValueError(f"on_missing must be 'raise' or 'ignore'; got {on_missing!r}.")
    return on_missing


def _check_output_path(path, *, inputs=(), overwrite=False):
    """Check, before any long work, that ``path`` can be written; return it as a :class:`~pathlib.Path`.

    Parameters
    ----------
    path : str or path-like
        The file to write.
    inputs : sequence of str or path-like, default=()
        Files the run reads. Writing over one of them would lose what it holds
        beyond what the run writes back (a C3D file's analogs, events, other
        labels), so ``path`` naming one of them, by this or another name (a hard
        link, a symbolic link), is an error unless ``overwrite`` is true.
    overwrite : bool or None, default=False
        Allow ``path`` to be one of ``inputs``; the write is atomic all the same.
        ``None``: never, and the message offers no way to (a model written
        over a capture).

    Returns
    -------
    path : Path

    Raises
    ------
    FileNotFoundError
        If the folder of ``path`` does not exist.
    PermissionError
        If the folder cannot be written into (read-only folder or file system).
    ValueError
        If ``path`` is a folder, or one of ``inputs`` without ``overwrite``.

    Examples
    --------
    >>> import os, tempfile
    >>> from sklearn_mocap.io._capture import _check_output_path
    >>> folder = tempfile.mkdtemp()
    >>> _check_output_path(os.path.join(folder, "labeled.c3d")).name
    'labeled.c3d'
    >>> _check_output_path(os.path.join(folder, "no_such_folder", "labeled.c3d"))
    Traceback (most recent call last):
    ...
    FileNotFoundError: Cannot write ...labeled.c3d: folder ...no_such_folder does not exist.
    """
    path = Path(os.fspath(path))
    folder = path.parent
    if not folder.is_dir():
        raise FileNotFoundError(f"Cannot write {path}: folder {folder} does not exist.")
    if path.is_dir():
        raise ValueError(f"Cannot write {path}: it is a folder.")
    if path.exists():
        for source in inputs:
            source = Path(os.fspath(source))
            if source.exists() and os.path.samefile(path, source) and not overwrite:
                same = "" if path.absolute() == source.absolute() else f" (the same file as {source})"
                hint = None if overwrite is None else _spell("overwrite=True")
                raise ValueError(
                    f"Refusing to write {path}: it is the input file{same}, and writing it would lose "
                    f"what the input holds beyond the output; choose another output"
                    + (f", or {hint} to replace it." if hint else ".")
                )
    # Try for real: permission bits do not tell (root, read-only mounts, network shares).
    try:
        with tempfile.TemporaryFile(dir=folder, prefix=f".{path.name}.", suffix=".probe"):
            pass
    except OSError as exc:
        raise PermissionError(
            f"Cannot write {path}: folder {folder} is not writable ({exc.strerror or exc})."
        ) from None
    return path


#: How the messages of :mod:`sklearn_mocap.io` spell a Python option, where a caller
#: (the command line) spells it otherwise: ``"on_missing='ignore'"`` -> ``"--on-missing ignore"``.
_OPTION_SPELLING = contextvars.ContextVar("option_spelling", default=None)


#: The option that reads a file lacking some model markers (their columns NaN).
_IGNORE_MISSING = "on_missing='ignore'"


def _spell(option: str):
    """``'pass ' + option`` (``option`` as written in Python), or the caller's name for it (``None``: it has none)."""
    names = _OPTION_SPELLING.get()
    if names and option in names:
        return names[option]
    return f"pass {option}"


@contextlib.contextmanager
def _spelling(names):
    """Within the block, the messages of the readers and writers spell the options as ``names`` maps them."""
    token = _OPTION_SPELLING.set(names)
    try:
        yield
    finally:
        _OPTION_SPELLING.reset(token)


@contextlib.contextmanager
def _atomic_target(path, suffix="", *, verify=None):
    """Yield a temporary path beside ``path``; check it and move it onto ``path`` only on success.

    The temporary file lives in the same folder so that :func:`os.replace` is an
    atomic rename: a reader sees either the old file or the complete new one,
    never a half-written file, and an error leaves nothing behind (an existing
    ``path`` keeps its content).

    Parameters
    ----------
    path : path-like
        The target.
    suffix : str, default=''
        Ending of the temporary name (writers that pick the format by extension).
    verify : callable, optional
        ``verify(tmp)`` reads the written file back and raises :class:`OSError`
        when it is not what was meant to be written (a writer that does not
        raise on a full disk, such as ezc3d's). Every writer passes one: see
        :func:`_check_written_size` and ``_c3d._check_written_c3d``.
    """
    path = _check_output_path(path)
    tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex[:12]}.tmp{suffix}")
    try:
        try:
            yield tmp
        except OSError as exc:  # name the target, not the temporary file
            if str(exc).startswith("Cannot write"):
                raise
            raise type(exc)(f"Cannot write {path}: {exc.strerror or exc}.") from None
        if not tmp.is_file():
            raise OSError(f"Cannot write {path}: nothing was written (is the disk full?).")
        with open(tmp, "rb+") as fh:  # on the disk before the rename makes it the file
            os.fsync(fh.fileno())
        if verify is not None:
            verify(tmp)
        os.replace(tmp, path)
    finally:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()


def _check_written_size(path, expected: int, target) -> None:
    """Raise :class:`OSError` when the file at ``path`` does not hold ``expected`` bytes (a write cut short)."""
    size = os.path.getsize(path)
    if size != expected:
        raise OSError(
            f"Cannot write {target}: the file written holds {size} of its {expected} bytes "
            "(is the disk full?); nothing was changed."
        )


@dataclass(repr=False, eq=False)
class Capture:
    """One recorded trial: the labeled view and the raw point clouds.

    Readers (:func:`~sklearn_mocap.io.read_c3d`, :func:`~sklearn_mocap.io.read_trc`)
    return it. All coordinates are float64 millimetres in the lab's own frame
    (never rotated); ``model.vertical_axis`` says which axis is up.

    Parameters
    ----------
    marker_arrays : ndarray of shape (n_frames, n_markers, 3)
        Model markers in model order, NaN where a marker is absent in a frame.
    model : MarkerModel
        The marker model the labels refer to.
    frames : list of ndarray of shape (n_points, 3)
        The raw cloud of every frame: every physical point present (model
        markers, other markers of the lab's set, unlabeled trajectories), no
        model output. Points come in the file's trajectory order.
    labels : list of ndarray of shape (n_points,), dtype int64
        Model marker index of every cloud point, ``-1`` for a point that is
        no model marker.
    trajectory_names : tuple of str
        Names of the physical trajectories of the file (subject prefixes
        stripped), the ones cloud points come from.
    point_trajectory : list of ndarray of shape (n_points,), dtype int64
        For every cloud point, its index in ``trajectory_names``.
    rate : float
        Frame rate in Hz.
    first_frame : int
        Number of the first frame, 1-based, as the file's header counts it.
    source : str
        Path of the file read, or ``''``.
    missing_markers : tuple of str, default=()
        Model markers the file lacks entirely (their columns are all NaN).
    units : str, default='mm'
        The length unit the file stores.
    units_scale : float, default=1.0
        Factor applied to the file's numbers to get millimetres.
    model_outputs : dict of str to str, default={}
        Trajectories left out of the clouds because they are model outputs or
        copies, with the rule that recognised each.

    Attributes
    ----------
    marker_names : tuple of str
        ``model.names``.
    n_frames : int
        Number of frames.
    vertical_axis : str or int
        ``model.vertical_axis``.

    Examples
    --------
    >>> import numpy as np
    >>> from sklearn_mocap.io import Capture
    >>> from sklearn_mocap.markers import MarkerModel
    >>> cap = Capture(
    ...     marker_arrays=np.array([[[0.0, 0, 0], [np.nan] * 3]]),
    ...     model=MarkerModel(["A", "B"]),
    ...     frames=[np.array([[0.0, 0, 0], [5.0, 5, 5]])],
    ...     labels=[np.array([0, -1])],
    ...     trajectory_names=("A", "*1"),
    ...     point_trajectory=[np.array([0, 1])],
    ...     rate=100.0, first_frame=1, source="")
    >>> cap.n_frames, cap.point_names(0)
    (1, ['A', '*1'])
    """

    marker_arrays: np.ndarray
    model: MarkerModel
    frames: list
    labels: list
    trajectory_names: tuple
    point_trajectory: list
    rate: float
    first_frame: int
    source: str
    missing_markers: tuple = ()
    units: str = "mm"
    units_scale: float = 1.0
    model_outputs: dict = field(default_factory=dict)

    def __post_init__(self):
        n = len(self.frames)
        if not (len(self.labels) == len(self.point_trajectory) == n == len(self.marker_arrays)):
            raise ValueError(
                f"Capture parts disagree on the number of frames: {len(self.marker_arrays)} "
                f"marker-array frames, {n} clouds, {len(self.labels)} label arrays, "
                f"{len(self.point_trajectory)} trajectory-index arrays."
            )
        if self.marker_arrays.shape[1:] != (self.model.n_markers, 3):
            raise ValueError(
                f"marker_arrays has shape {self.marker_arrays.shape}; the model has "
                f"{self.model.n_markers} markers."
            )
        self.trajectory_names = tuple(self.trajectory_names)
        self.missing_markers = tuple(self.missing_markers)

    @property
    def marker_names(self) -> tuple:
        return self.model.names

    @property
    def n_frames(self) -> int:
        return len(self.frames)

    @property
    def vertical_axis(self):
        return self.model.vertical_axis

    def point_names(self, frame: int) -> list:
        """Trajectory name of every cloud point of one frame."""
        return [self.trajectory_names[k] for k in self.point_trajectory[frame]]

    def __repr__(self):
        return (
            f"Capture(source={self.source!r}, n_frames={self.n_frames}, "
            f"model={self.model.name!r} ({self.model.n_markers} markers), rate={self.rate}, "
            f"trajectories={len(self.trajectory_names)}, missing_markers={list(self.missing_markers)})"
        )

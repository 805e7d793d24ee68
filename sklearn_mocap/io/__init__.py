"""File input/output: C3D, TRC and long tables, all read into a :class:`Capture`; model files.

Readers return coordinates in millimetres in the lab's frame (never rotated);
the raw point clouds hold every physical point of a frame (model markers,
other markers, unlabeled trajectories) and no model output, as described in
:mod:`sklearn_mocap.io._c3d`. Writers are atomic: they write a temporary file
in the target folder, read it back to check it is complete, and rename it
into place. :func:`save_model` and :func:`load_model` keep fitted labelers in
skops files, which load without running code (a joblib pickle runs code when
loaded: see :func:`load_model`).
"""

from ._c3d import C3DReadError, read_c3d, write_c3d, write_labeled_c3d
from ._capture import Capture
from ._model import load_model, save_model
from ._table import from_table, read_table, to_table, write_table
from ._trc import TRCReadError, read_trc, write_trc

__all__ = [
    "C3DReadError",
    "Capture",
    "TRCReadError",
    "from_table",
    "load_model",
    "read_c3d",
    "read_table",
    "read_trc",
    "save_model",
    "to_table",
    "write_c3d",
    "write_labeled_c3d",
    "write_table",
    "write_trc",
]

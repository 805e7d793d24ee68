"""File input/output: C3D, TRC and long tables, all read into a :class:`Capture`.

Readers return coordinates in millimetres in the lab's frame (never rotated);
the raw point clouds hold every physical point of a frame (model markers,
other markers, unlabeled trajectories) and no model output, as described in
:mod:`sklearn_mocap.io._c3d`. Writers are atomic: they write a temporary file
in the target folder and rename it into place.
"""

from ._c3d import C3DReadError, read_c3d, write_c3d, write_labeled_c3d
from ._capture import Capture
from ._table import from_table, read_table, to_table, write_table
from ._trc import TRCReadError, read_trc, write_trc

__all__ = [
    "C3DReadError",
    "Capture",
    "TRCReadError",
    "from_table",
    "read_c3d",
    "read_table",
    "read_trc",
    "to_table",
    "write_c3d",
    "write_labeled_c3d",
    "write_table",
    "write_trc",
]

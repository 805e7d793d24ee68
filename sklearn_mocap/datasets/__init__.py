"""Data sets: the real gait captures and a synthetic walking-people generator."""

from ._base import GAIT_MCGILL_ENV, gait_mcgill_path
from ._gait import load_gait
from ._synthetic import make_synthetic_gait

__all__ = ["GAIT_MCGILL_ENV", "gait_mcgill_path", "load_gait", "make_synthetic_gait"]

"""Data sets: the real gait captures of two labs and a synthetic walking-people generator."""

from ._base import GAIT_GEA_ENV, GAIT_MCGILL_ENV, gait_gea_path, gait_mcgill_path
from ._gait import load_gait, load_gait_gea
from ._synthetic import make_synthetic_gait

__all__ = [
    "GAIT_GEA_ENV",
    "GAIT_MCGILL_ENV",
    "gait_gea_path",
    "gait_mcgill_path",
    "load_gait",
    "load_gait_gea",
    "make_synthetic_gait",
]

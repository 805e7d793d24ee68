"""Data sets: the real gait captures and a synthetic walking-people generator."""

from ._base import GAIT_MCGILL_ENV, gait_mcgill_path

__all__ = ["GAIT_MCGILL_ENV", "gait_mcgill_path"]

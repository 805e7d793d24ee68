"""Where the real gait captures live on this machine."""

from __future__ import annotations

import os
from pathlib import Path

#: Environment variable that points at a copy of the gait-mcgill captures.
GAIT_MCGILL_ENV = "SKLEARN_MOCAP_GAIT_MCGILL"
#: Environment variable that points at a copy of the gait-gea captures.
GAIT_GEA_ENV = "SKLEARN_MOCAP_GAIT_GEA"


def _data_path(name: str, env_var: str, required: bool) -> Path | None:
    """``$env_var``, else ``../shared/data/<name>`` beside the current directory or the checkout."""
    candidates = []
    env = os.environ.get(env_var)
    if env:
        candidates.append(Path(env))
    here = Path(__file__).resolve()
    candidates.append(Path.cwd() / ".." / "shared" / "data" / name)
    # sklearn_mocap/datasets/_base.py -> checkout root is three levels up.
    candidates.append(here.parents[2] / ".." / "shared" / "data" / name)
    for path in candidates:
        if path.is_dir() and any(path.iterdir()):
            return path.resolve()
    if required:
        raise FileNotFoundError(
            f"The {name} captures were not found; set "
            f"{env_var} to their folder (looked in: "
            + ", ".join(str(c) for c in candidates)
            + ")."
        )
    return None


def gait_mcgill_path(required: bool = False) -> Path | None:
    """Locate the gait-mcgill captures (12 people, labeled Vicon C3D).

    Looks at ``$SKLEARN_MOCAP_GAIT_MCGILL`` first, then at
    ``../shared/data/gait-mcgill`` beside the current directory and beside the
    source checkout. The data is never shipped with the package.

    Parameters
    ----------
    required : bool, default=False
        Raise ``FileNotFoundError`` instead of returning ``None`` when the data
        is not found.

    Returns
    -------
    path : Path or None
    """
    return _data_path("gait-mcgill", GAIT_MCGILL_ENV, required)


def gait_gea_path(required: bool = False) -> Path | None:
    """Locate the gait-gea captures (a second lab: 9 people, labeled Vicon C3D).

    Looks at ``$SKLEARN_MOCAP_GAIT_GEA`` first, then at
    ``../shared/data/gait-gea`` beside the current directory and beside the
    source checkout. The data is never shipped with the package.

    Parameters
    ----------
    required : bool, default=False
        Raise ``FileNotFoundError`` instead of returning ``None`` when the data
        is not found.

    Returns
    -------
    path : Path or None
    """
    return _data_path("gait-gea", GAIT_GEA_ENV, required)

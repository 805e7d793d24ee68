import os

import pytest
from hypothesis import settings

from sklearn_mocap.datasets import GAIT_MCGILL_ENV, gait_mcgill_path

# The first call of a numba kernel compiles it: no per-example deadline.
settings.register_profile("sklearn-mocap", deadline=None, max_examples=50)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "sklearn-mocap"))


@pytest.fixture(scope="session")
def gait_mcgill():
    """Path of the real gait captures; skips the test where they are absent."""
    path = gait_mcgill_path()
    if path is None:
        if os.environ.get("SKLEARN_MOCAP_REQUIRE_DATA"):
            pytest.fail(f"SKLEARN_MOCAP_REQUIRE_DATA is set but the captures are missing ({GAIT_MCGILL_ENV})")
        pytest.skip(
            "gait-mcgill captures not found: set "
            f"{GAIT_MCGILL_ENV} or place them at ../shared/data/gait-mcgill"
        )
    return path

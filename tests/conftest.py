import hashlib
import os
from itertools import chain
from pathlib import Path

import pytest
from hypothesis import settings

import sklearn_mocap._kernels
from sklearn_mocap.datasets import GAIT_GEA_ENV, GAIT_MCGILL_ENV, gait_gea_path, gait_mcgill_path


def _drop_stale_kernel_caches():
    """Delete numba's cached kernels of ``sklearn_mocap/_kernels`` once any of its sources changed.

    Numba checks a cached kernel against the file that defines it only: a
    kernel that inlines a helper of another module (the completion kernels
    inline ``search._value``) keeps its old machine code when only the
    helper's file changed, and the tests would run it. Kernels compile
    lazily, at their first call, so deleting the cache here, before any
    test runs, is enough. A cache elsewhere (``NUMBA_CACHE_DIR``) is left.
    """
    kernels = Path(sklearn_mocap._kernels.__file__).resolve().parent
    cache = kernels / "__pycache__"
    digest = hashlib.sha256(b"".join(path.read_bytes() for path in sorted(kernels.glob("*.py")))).hexdigest()
    stamp = cache / "kernel-sources.sha256"
    try:
        if stamp.exists() and stamp.read_text() == digest:
            return
        cache.mkdir(exist_ok=True)
        for path in chain(cache.glob("*.nbi"), cache.glob("*.nbc")):
            path.unlink()
        stamp.write_text(digest)
    except OSError:  # an installed package's folder may be read-only: its cache is numba's to check
        return


_drop_stale_kernel_caches()

# The first call of a numba kernel compiles it: no per-example deadline.
settings.register_profile("sklearn-mocap", deadline=None, max_examples=50)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "sklearn-mocap"))


def _captures_or_skip(name, path, env_var):
    """``path`` of the ``name`` captures; skips the test where it is ``None`` (fails under CI's requirement)."""
    if path is None:
        if os.environ.get("SKLEARN_MOCAP_REQUIRE_DATA"):
            pytest.fail(f"SKLEARN_MOCAP_REQUIRE_DATA is set but the {name} captures are missing ({env_var})")
        pytest.skip(f"{name} captures not found: set {env_var} or place them at ../shared/data/{name}")
    return path


@pytest.fixture(scope="session")
def gait_mcgill():
    """Path of the real gait captures; skips the test where they are absent."""
    return _captures_or_skip("gait-mcgill", gait_mcgill_path(), GAIT_MCGILL_ENV)


@pytest.fixture(scope="session")
def gait_gea():
    """Path of the second lab's gait captures; skips the test where they are absent."""
    return _captures_or_skip("gait-gea", gait_gea_path(), GAIT_GEA_ENV)


# --- Fitted models shared by the whole session ----------------------------------------------
#
# A fit is the slow part of most tests. A test that only reads a fitted model takes it from a
# fixture below (fitted once per session) instead of fitting its own; a test that changes the
# model's parameters takes a fresh copy (``fitted_labeler_small`` loads one per test).

#: The five people whose straight walk (one trial each) trains ``real_labeler_file``.
REAL_TRAIN_PEOPLE = ("HC030A", "HC031A", "HC032A", "HC036A", "HC038A")


def straight_walk(root, person):
    """Path of ``person``'s straight-walking trial in the gait-mcgill folder ``root``."""
    return sorted((Path(root) / person / "Straight").glob("*.c3d"))[0]


@pytest.fixture(scope="session")
def real_labeler_file(gait_mcgill, tmp_path_factory):
    """A labeler trained by ``sklearn-mocap train`` on the straight walks of ``REAL_TRAIN_PEOPLE``; its file.

    The command line's defaults (completion pass on, ``completion_mode='alone'``,
    forward fallback and relaxed search on) with a tiny ensemble search
    (``--max-solver-size 2 --max-candidates 2``): at a target of 0.99 no partial
    solver of these people qualifies anyway, so the completion pass does all the
    labeling. Real people the fit never saw: HC033A, HC044A, HC050A, HC055A, ...
    Fitted once per session; read it through ``fitted_labeler_small``, or pass
    the path to ``label``/``evaluate``.
    """
    from sklearn_mocap.cli import main

    model = tmp_path_factory.mktemp("real-labeler") / "model.joblib"
    trials = [str(straight_walk(gait_mcgill, p)) for p in REAL_TRAIN_PEOPLE]
    code = main(["train", *trials, "-o", str(model), "--max-candidates", "2", "--max-solver-size", "2",
                 "--target-hit-rate", "0.99", "--n-jobs", "2"])
    assert code == 0 and model.is_file()
    return model


@pytest.fixture
def fitted_labeler_small(real_labeler_file):
    """A fresh copy of the session's real-data labeler (``real_labeler_file``): set its parameters freely."""
    import joblib

    return joblib.load(real_labeler_file)


@pytest.fixture(scope="session")
def synthetic_people():
    """Five synthetic people, 150 frames each (``random_state=3``): what ``synthetic_labeler`` is fitted on."""
    from sklearn_mocap.datasets import make_synthetic_gait

    return make_synthetic_gait(n_people=5, n_frames_per_person=150, random_state=3)


def light_labeler(**params):
    """A ``MarkerLabeler`` with small search and mining budgets: seconds to fit, the completion pass labels."""
    from sklearn_mocap import MarkerLabeler
    from sklearn_mocap.ensemble import GreedyBottomUp
    from sklearn_mocap.solver import PartialSolver

    defaults = dict(
        target_hit_rate=0.9,
        strategy=GreedyBottomUp(max_candidates=6),
        max_solver_size=4,
        completion_solver=PartialSolver(max_occluded=15, n_occlusions=4, n_mining_frames=150, n_mining_rounds=1),
        random_state=0,
    )
    return MarkerLabeler(**{**defaults, **params})


@pytest.fixture(scope="session")
def synthetic_labeler(synthetic_people):
    """``light_labeler()`` fitted on every ``synthetic_people`` person but the last, once per session.

    Shared by every test that only reads a small fitted synthetic labeler
    (test_bounds, test_sanity, test_hostile): do not change it; a test that
    sets a parameter does so on a copy (``copy.copy(labeler).set_params(...)``)
    or sets it back.
    """
    import numpy as np

    people = synthetic_people
    train = np.flatnonzero(np.asarray(people.groups) != people.subjects[-1])
    return light_labeler(n_jobs=1).fit([people.frames[i] for i in train], [people.labels[i] for i in train],
                                       groups=np.asarray(people.groups)[train])

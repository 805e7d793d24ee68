import contextlib
import hashlib
import os
from itertools import chain
from pathlib import Path

import pytest
from hypothesis import settings

import sklearn_mocap._kernels
from sklearn_mocap.datasets import GAIT_GEA_ENV, GAIT_MCGILL_ENV, gait_gea_path, gait_mcgill_path

try:
    import fcntl
except ImportError:  # Windows: no file locks, each pytest-xdist worker fits its own session labelers
    fcntl = None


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


def _limit_native_threads_per_worker():
    """One pytest-xdist worker's share of the cores for OpenMP and BLAS, as scikit-learn's own conftest does.

    Each worker would otherwise start a thread per core in every OpenMP or
    BLAS call (scikit-learn's k-means in the peers' fixtures, scipy):
    with two workers on two cores, their spinning threads wait for each other
    and such a call takes many times as long. numba's threads are the
    package's ``n_jobs``, not limited here.
    """
    workers = os.environ.get("PYTEST_XDIST_WORKER_COUNT")
    if workers is not None:
        from joblib import cpu_count
        from threadpoolctl import threadpool_limits

        threadpool_limits(max(cpu_count() // int(workers), 1))


_limit_native_threads_per_worker()

# The first call of a numba kernel compiles it: no per-example deadline.
settings.register_profile("sklearn-mocap", deadline=None, max_examples=50)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "sklearn-mocap"))


def pytest_collection_modifyitems(config, items):
    """Keep each file's tests on one pytest-xdist worker, unless a test names its own ``xdist_group``.

    Run with ``--dist loadgroup`` (pyproject.toml's addopts), a worker builds a
    file's module fixtures once and runs the tests that read them; a file
    with two costly fixtures puts the tests of each in a group of their own
    (``pytest.mark.xdist_group``), so that the two workers share the file.
    """
    for item in items:
        if item.get_closest_marker("xdist_group") is None:
            item.add_marker(pytest.mark.xdist_group(item.nodeid.split("::")[0]))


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
#
# The suite runs on two pytest-xdist workers (``-n 2`` in pyproject.toml's addopts; ``-n 0``
# runs it in one process): a session fixture is per worker, so the fits below go through
# ``_built_once``, which fits in the first worker that asks and lets the others load the file.


@contextlib.contextmanager
def _exclusive(lock_path):
    """Hold an exclusive lock on ``lock_path`` while the block runs (POSIX ``flock``)."""
    with open(lock_path, "a") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def _built_once(tmp_path_factory, name, build):
    """The file ``name`` that ``build(path)`` writes, built once per test run, however many xdist workers.

    Every worker's temporary folder lies in one folder of the run; the first
    worker to ask builds the file there under a lock, the others wait for it
    and read it. A single process, or a worker without ``fcntl`` (Windows),
    builds it in its own temporary folder.
    """
    root = tmp_path_factory.getbasetemp()
    shared = fcntl is not None and os.environ.get("PYTEST_XDIST_WORKER") is not None
    if shared:
        root = root.parent
    path = root / name
    with _exclusive(root / f"{name}.lock") if shared else contextlib.nullcontext():
        if not path.exists():
            partial = root / f"{name}.partial{path.suffix}"
            build(partial)
            partial.replace(path)
    return path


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

    def train(model):
        trials = [str(straight_walk(gait_mcgill, p)) for p in REAL_TRAIN_PEOPLE]
        code = main(["train", *trials, "-o", str(model), "--max-candidates", "2", "--max-solver-size", "2",
                     "--target-hit-rate", "0.99", "--n-jobs", "2"])
        assert code == 0 and model.is_file()

    return _built_once(tmp_path_factory, "real-labeler.joblib", train)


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
    """A ``MarkerLabeler`` with small search and mining budgets: seconds to fit, the completion pass labels.

    Its completion solver's search orders are not climbed (``n_climb_passes=0``):
    the climb would cost most of the fit and change no label.
    """
    from sklearn_mocap import MarkerLabeler
    from sklearn_mocap.ensemble import GreedyBottomUp
    from sklearn_mocap.solver import PartialSolver

    defaults = dict(
        target_hit_rate=0.9,
        strategy=GreedyBottomUp(max_candidates=6),
        max_solver_size=4,
        completion_solver=PartialSolver(max_occluded=15, n_occlusions=4, n_mining_frames=150, n_mining_rounds=1,
                                        n_climb_passes=0),
        random_state=0,
    )
    return MarkerLabeler(**{**defaults, **params})


@pytest.fixture(scope="session")
def synthetic_labeler(synthetic_people, tmp_path_factory):
    """``light_labeler()`` fitted on every ``synthetic_people`` person but the last, once per session.

    Shared by every test that only reads a small fitted synthetic labeler
    (test_bounds, test_sanity, test_hostile): do not change it; a test that
    sets a parameter does so on a copy (``copy.copy(labeler).set_params(...)``)
    or sets it back.
    """
    import joblib
    import numpy as np

    def fit(path):
        people = synthetic_people
        train = np.flatnonzero(np.asarray(people.groups) != people.subjects[-1])
        labeler = light_labeler(n_jobs=1).fit([people.frames[i] for i in train], [people.labels[i] for i in train],
                                              groups=np.asarray(people.groups)[train])
        joblib.dump(labeler, path)

    return joblib.load(_built_once(tmp_path_factory, "synthetic-labeler.joblib", fit))

"""The solver package: CompletionSolver's contract, models saved before it existed, and the code's size limits.

One small occlusion-tolerant solver is fitted per module and shared.
"""

import ast
import copy
import copyreg
import pickle
from pathlib import Path

import numpy as np
import pytest
from sklearn.base import clone

from sklearn_mocap import MarkerLabeler
from sklearn_mocap.datasets import make_synthetic_gait
from sklearn_mocap.frames import markers_to_frames
from sklearn_mocap.labeler import _complete
from sklearn_mocap.simulation import occlude
from sklearn_mocap.solver import CompletionSolver, PartialSolver
from sklearn_mocap.verifier import GeometricAdaBoostVerifier

PACKAGE = Path(__file__).resolve().parents[1] / "sklearn_mocap"

#: The stages' parameters of the labeler's completion solver as it was saved before
#: CompletionSolver: they were PartialSolver's then.
_OLD_STAGES = {"forward_fallback": True, "forward_node_budget": 20_000, "tie_break_margin": 1.0,
               "occlusion_tie_break_margin": 0.15, "relaxed_margin": 0.03, "relaxed_outlier_margin": 0.10}


@pytest.fixture(scope="module")
def people():
    return make_synthetic_gait(n_people=3, n_frames_per_person=120, random_state=0)


#: A pelvis-and-thighs subset: its climb and mining are cheap, and it has ties to break.
_SUBSET = ["LASI", "RASI", "SACR", "LTHI", "RTHI", "LKNE", "RKNE"]


@pytest.fixture(scope="module")
def template():
    verifier = GeometricAdaBoostVerifier(feature_kinds="all", target_false_acceptance=1e-4, max_features=200)
    return PartialSolver(verifier=verifier, subset=_SUBSET, max_occluded=7, n_occlusions=2, n_mining_frames=80,
                         n_mining_rounds=1, max_solutions=16, random_state=0)


@pytest.fixture(scope="module")
def completion(people, template):
    return CompletionSolver(template, tie_break_margin=1.0, relaxed_margin=0.03, n_jobs=1).fit(people.marker_arrays)


@pytest.fixture(scope="module")
def frames(people):
    arrays = occlude(people.marker_arrays[::12], 3, random_state=1)
    frames, _ = markers_to_frames(arrays, random_state=2)
    return frames


def test_fit_is_the_solvers_fit_and_keeps_the_parameters(completion, people, template):
    unfitted = CompletionSolver(template, tie_break_margin=1.0, relaxed_margin=0.03, n_jobs=1)
    assert {k: pickle.dumps(v) for k, v in completion.get_params().items()} == {
        k: pickle.dumps(v) for k, v in unfitted.get_params().items()
    }
    assert completion.solver_ is not template and not hasattr(template, "verifier_")  # the template stays unfitted
    assert completion.model_ is completion.solver_.model_ and completion.subset_ is completion.solver_.subset_
    assert completion.verifier_ is completion.solver_.verifier_
    # The same fit as the solver's own, draw for draw.
    solver = clone(template).set_params(n_jobs=1).fit(people.marker_arrays)
    for name in ("order_", "dense_order_", "sparse_order_", "check_mean_"):
        np.testing.assert_array_equal(getattr(completion.solver_, name), getattr(solver, name))
    np.testing.assert_array_equal(completion.verifier_.feature_lower_, solver.verifier_.feature_lower_)
    assert clone(completion).get_params()["relaxed_margin"] == 0.03


def test_stages_off_give_the_partial_solvers_completion(completion, frames):
    # PartialSolver.complete is the first search alone; so is a CompletionSolver with every stage off.
    bare = CompletionSolver._around(completion.solver_)
    for got, want in zip(completion.solver_.complete(frames), bare.predict(frames), strict=True):
        np.testing.assert_array_equal(got, want)
    # The stages only add labels here (tie breaks, relaxed search) to what the first search agreed on.
    for first, staged in zip(bare.predict(frames), completion.predict(frames)):
        np.testing.assert_array_equal(staged[first >= 0], first[first >= 0])


def test_stage_parameters_take_effect_after_fit(completion, frames):
    # A budget of one node gives every frame up; the forward fallback then labels them.
    frames = frames[:6]
    given_up = copy.deepcopy(completion).set_params(node_budget=1)
    assert all((labels < 0).all() for labels in given_up.predict(frames))
    rescued = given_up.set_params(forward_fallback=True, forward_node_budget=20_000)
    assert sum(int((labels >= 0).sum()) for labels in rescued.predict(frames)) > 0


def test_pickle_round_trip(completion, frames):
    again = pickle.loads(pickle.dumps(completion))
    assert isinstance(again, CompletionSolver) and again.get_params()["relaxed_margin"] == 0.03
    for got, want in zip(again.predict(frames), completion.predict(frames), strict=True):
        np.testing.assert_array_equal(got, want)


def test_unfitted_and_bad_parameters_are_clear_errors(frames, people):
    from sklearn.exceptions import NotFittedError

    with pytest.raises(NotFittedError):
        CompletionSolver().predict(frames)
    with pytest.raises(ValueError, match="relaxed_margin"):
        CompletionSolver(relaxed_margin=0).fit(people.marker_arrays)


class _SavedBefore:
    """Pickles as the code before CompletionSolver pickled an object of ``cls``: that class and ``state``."""

    def __init__(self, cls, state):
        self.cls, self.state = cls, state

    def __reduce__(self):
        return copyreg._reconstructor, (self.cls, object, None), self.state


def _old_solver_state(solver, **stages):
    """A fitted solver's state as the code before CompletionSolver saved it: the stages' parameters in it."""
    state = dict(solver.__getstate__())
    state.update({"forward_fallback": False, "forward_node_budget": None, "tie_break_margin": None,
                  "occlusion_tie_break_margin": None, "relaxed_margin": None, "relaxed_outlier_margin": None})
    state.update(stages)
    return state


def test_a_solver_saved_with_the_completion_stages_loads_with_them(completion, frames):
    old = pickle.loads(pickle.dumps(_SavedBefore(PartialSolver, _old_solver_state(completion.solver_, **_OLD_STAGES))))
    assert type(old) is PartialSolver and "tie_break_margin" not in old.get_params()
    clone(old)
    want = CompletionSolver._around(completion.solver_, **_OLD_STAGES).predict(frames)
    for got, expected in zip(old.complete(frames), want, strict=True):
        np.testing.assert_array_equal(got, expected)
    # An ensemble's solver saved then (the stages at their defaults) keeps nothing aside.
    plain = pickle.loads(pickle.dumps(_SavedBefore(PartialSolver, _old_solver_state(completion.solver_))))
    assert not hasattr(plain, "_legacy_completion")


def test_a_labeler_saved_before_completion_solver_labels_as_it_did(completion, frames):
    # What ``sklearn-mocap train`` saved then: the labeler's completion_ a PartialSolver with the stages set.
    old_solver = _SavedBefore(PartialSolver, _old_solver_state(completion.solver_, **_OLD_STAGES))
    state = dict(MarkerLabeler(completion_mode="alone", n_jobs=1).__getstate__())
    state.update(completion_=old_solver, model_=completion.model_, completion_hit_rates_=None)
    labeler = pickle.loads(pickle.dumps(_SavedBefore(MarkerLabeler, state)))
    assert isinstance(labeler.completion_, CompletionSolver)
    assert {k: labeler.completion_.get_params()[k] for k in _OLD_STAGES} == _OLD_STAGES
    want = CompletionSolver._around(completion.solver_, **_OLD_STAGES)
    for got, expected in zip(_complete(labeler.completion_, frames, None, "alone"),
                             _complete(want, frames, None, "alone"), strict=True):
        np.testing.assert_array_equal(got, expected)


def _python_files():
    return [p for p in PACKAGE.rglob("*.py") if "_kernels" not in p.parts]


def _code_lines(node):
    """Lines of a function's code: its body without its docstring, blank lines and comment lines."""
    body = node.body[1:] if ast.get_docstring(node) is not None else node.body
    if not body:
        return 0
    return body[0].lineno, body[-1].end_lineno


def test_no_class_docstring_over_80_lines_and_no_function_over_150_lines_of_code():
    long_docs, long_functions = [], []
    for path in _python_files():
        source = path.read_text()
        lines = source.splitlines()
        for node in ast.walk(ast.parse(source)):
            if isinstance(node, ast.ClassDef) and ast.get_docstring(node):
                n = node.body[0].end_lineno - node.body[0].lineno + 1
                if n > 80:
                    long_docs.append(f"{path.name}:{node.name} ({n})")
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                span = _code_lines(node)
                if span:
                    code = [ln for ln in lines[span[0] - 1 : span[1]] if ln.strip() and not ln.strip().startswith("#")]
                    if len(code) > 150:
                        long_functions.append(f"{path.name}:{node.name} ({len(code)})")
    assert not long_docs, long_docs
    assert not long_functions, long_functions

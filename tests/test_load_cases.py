"""Load cases on one stiffness: ``solve(..., reuse=solution)`` reuses K and the solver setup
(AMG hierarchy, SuperLU factors) and gives the answer of a fresh solve."""

import numpy as np
import pytest

from dem_static import Material, Problem, build_model, solve
from dem_static.gallery.lattices import square_lattice


def problem(model, traction, wall=(0.0, 0.0), fix=None):
    p = Problem(model)
    p.prescribe("bottom", wall)
    p.traction("top", traction)
    if fix is not None:
        p.fix(0, "theta", fix)
    return p


@pytest.fixture(scope="module")
def model():
    return build_model(square_lattice(14, 10, 0.1), Material(1.0e6, 0.3))


@pytest.mark.parametrize("solver", ["amg", "direct"])
def test_a_second_load_case_reuses_the_setup_and_matches_a_fresh_solve(model, solver):
    first = solve(problem(model, (1e3, -2e3), fix=0.0), solver, tol=1e-12, max_coarse=30) \
        if solver == "amg" else solve(problem(model, (1e3, -2e3), fix=0.0), solver)
    opts = dict(tol=1e-12, max_coarse=30) if solver == "amg" else {}
    case = problem(model, (-4e3, 1e3), wall=(1e-4, -2e-4), fix=1e-5)   # other loads and values
    again = solve(case, solver, reuse=first, **opts)
    fresh = solve(case, solver, **opts)
    assert again.info["setup_reused"] and not fresh.info["setup_reused"]
    assert again.system.cache is first.system.cache
    scale = np.abs(fresh.vector).max()
    assert np.abs(again.vector - fresh.vector).max() < 1e-9 * scale
    assert again.info["relative_residual"] < 1e-9
    if solver == "amg":
        assert first.info["levels"] >= 2


def test_reuse_refuses_another_layout_and_a_released_solution(model):
    first = solve(problem(model, (1e3, -2e3)), "amg")
    with pytest.raises(ValueError, match="differ from those of the reused solution"):
        solve(problem(model, (1e3, -2e3), fix=0.0), "amg", reuse=first)
    first.release()
    with pytest.raises(ValueError, match="keeps no system"):
        solve(problem(model, (1e3, -2e3)), "amg", reuse=first)

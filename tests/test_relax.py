"""Dynamic relaxation (dem_static.relax) against the direct solver, and its error paths."""

from functools import lru_cache

import numpy as np
import pytest

from dem_static import Material, Problem, SolverError, UnconstrainedModelError, build_model, solve
from dem_static.solvers.relax import physical_masses, stiffness_row_bound
from dem_static.gallery.lattices import affine_field, block, irregular_particles, neighbours

TOL = 1e-8


@lru_cache(maxsize=None)
def tess(kind, x0=0.0, h=0.125):
    return block(kind, h, x0=x0)


def walled(mode="plane_strain", kind="random", nu=0.3):
    """A block on a bottom wall with a roller on the left, sheared and pressed on top."""
    m = build_model(tess(kind, 1.0 if mode == "axisymmetric" else 0.0), Material(2e9, nu),
                    mode)
    p = Problem(m)
    p.prescribe("bottom", (0.0, 0.0))
    p.roller("left", 0.0)
    p.traction("top", (1e5, -2e5))
    return p


def relative_error(a, b):
    return np.linalg.norm(a.vector - b.vector) / np.linalg.norm(b.vector)


@pytest.mark.parametrize("mode", ["plane_strain", "plane_stress", "axisymmetric"])
def test_agrees_with_direct_on_a_walled_block(mode):
    p = walled(mode)
    s = solve(p, "relax", tol=TOL, progress=None)
    assert s.info["relative_residual"] < TOL
    assert s.info["solver"] == "relax" and s.info["iterations"] > 10
    assert relative_error(s, solve(p)) < 10 * TOL


@pytest.mark.parametrize("mass,damping,estimate", [("physical", "kinetic", "gershgorin"),
                                                   ("physical", "viscous", "lanczos"),
                                                   ("scaled", "viscous", "gershgorin")])
def test_every_mass_damping_and_step_choice_agrees(mass, damping, estimate):
    p = walled("axisymmetric", kind="hex", nu=0.25)
    s = solve(p, "relax", tol=TOL, mass=mass, damping=damping, step_estimate=estimate,
                    density=2500.0, progress=None)
    assert relative_error(s, solve(p)) < 10 * TOL
    if estimate == "lanczos":                       # tighter than the Gershgorin bound
        assert s.info["lambda_max"] <= s.info["lambda_max_gershgorin"]


def test_patch_test_by_point_constraints_on_a_square_lattice():
    """The affine field prescribed on the outer particles comes out in the interior."""
    m = build_model(tess("square"), Material(1.0, 0.25))
    G = np.array([[3e-3, 1e-3], [-5e-4, -2e-3]])
    U, theta = affine_field(m, G)
    fixed = neighbours(m, irregular_particles(m))
    p = Problem(m)
    p.fix(fixed, "ux", U[fixed, 0])
    p.fix(fixed, "uy", U[fixed, 1])
    p.fix(fixed, "theta", theta)
    s = solve(p, "relax", tol=1e-10, progress=None)
    assert np.allclose(s.u[fixed], U[fixed], rtol=0, atol=0)      # constraints held exactly
    free = np.setdiff1d(np.arange(m.n_particles), fixed)
    assert np.abs(s.u[free] - U[free]).max() < 1e-8 * np.abs(U).max()


def test_row_bound_bounds_the_assembled_stiffness():
    """The matrix-free Gershgorin rows (masses, step) bound |K| row sums, weighted or not."""
    for p in (walled("plane_strain"), walled("axisymmetric")):
        K = abs(p.assemble().K)
        w = np.random.default_rng(1).uniform(0.1, 1.0, K.shape[0])
        for weights in (None, w):
            exact = K @ (np.ones(K.shape[0]) if weights is None else weights)
            bound = stiffness_row_bound(p, weights)
            assert np.all(bound >= exact * (1 - 1e-12))
            assert np.all(bound <= 4 * exact)


def test_scaled_masses_give_unit_gershgorin_bound_and_stable_step():
    s = solve(walled(), "relax", tol=1e-4, progress=None)
    assert s.info["lambda_max_gershgorin"] == pytest.approx(1.0)
    assert s.info["dt"] == pytest.approx(2 * 0.98)


def test_physical_masses_and_density_fallback():
    m = build_model(tess("square"), Material(1.0, 0.0))
    M = physical_masses(m, 2.0).reshape(-1, 3)
    assert np.allclose(M[:, 0], 2.0 * m.weight_area)
    assert np.allclose(M[:, 2], M[:, 0] * m.A / 6.0)
    fallback = physical_masses(m, 0.0).reshape(-1, 3)            # no density: a uniform one
    assert np.all(fallback[:, 0] > 0) and np.ptp(fallback[:, 0] / m.weight_area) == 0
    by_region = physical_masses(m, {"block": 2.0})
    assert np.allclose(by_region, M.ravel())
    with pytest.raises(KeyError, match="unknown region"):
        physical_masses(m, {"nowhere": 1.0})


def test_too_large_a_step_is_a_divergence_error():
    with pytest.raises(SolverError, match="diverged"):
        solve(walled(), "relax", tol=TOL, dt_factor=1.5, progress=None)


def test_iteration_limit_is_an_error_with_the_residual():
    with pytest.raises(SolverError, match=r"no convergence in 25 steps: relative residual"):
        solve(walled(), "relax", tol=TOL, maxiter=25, progress=None)


def test_callback_can_stop_and_progress_goes_to_stderr(capsys):
    seen = []
    s = solve(walled(), "relax", tol=TOL, progress=1e-9,
                    callback=lambda it, x, rel: seen.append(rel) or it >= 5)
    assert s.info["iterations"] == 5 and s.info["stopped_by_callback"] and len(seen) == 5
    assert "relax: step" in capsys.readouterr().err


def test_bad_options_and_unconstrained_model():
    with pytest.raises(ValueError, match="unknown damping"):
        solve(walled(), "relax", damping="magic")
    with pytest.raises(ValueError, match="tol"):
        solve(walled(), "relax", tol=0.0)
    free = Problem(build_model(tess("square"), Material(1.0, 0.0)))
    free.traction("top", (0.0, 1.0))
    with pytest.raises(UnconstrainedModelError):
        solve(free, "relax")


def test_zero_load_returns_the_constraints_at_once():
    p = Problem(build_model(tess("random"), Material(1.0, 0.3)))
    p.prescribe("bottom", (0.0, 0.0))
    s = solve(p, "relax", progress=None)
    assert s.info["iterations"] == 0 and np.all(s.vector == 0.0)


@pytest.mark.parametrize("size,tol", [(0.06, 1e-5),
                                      pytest.param(0.03, TOL, marks=pytest.mark.slow)])
def test_agrees_with_direct_on_girkmann_coarse(size, tol):
    """One layer across the shell at 0.06 (~10k steps); the brief's 0.03 (~30k steps) is slow."""
    from dem_static.gallery.girkmann import build

    problem, _ = build(size=size)
    s = solve(problem, "relax", tol=tol, progress=None)
    assert relative_error(s, solve(problem)) < 10 * tol

"""AMG-preconditioned CG (dem_static.amg): agreement with the direct solver, iteration bound on
a thin axisymmetric shell, clear errors. No timings here (verification/bench_solvers.py)."""

import numpy as np
import pytest
import scipy.sparse.linalg as spla

from dem_static import Material, Problem, SolverError, build_model
from dem_static.solvers import FreeSystem, near_nullspace
from dem_static.solvers.amg import run as amg_run


def amg_solve(p, K, b, free, tol, maxiter, options):
    return amg_run(FreeSystem(K, b, free, np.zeros(len(b)), p.model, b), tol, maxiter, **options)
from dem_static.gallery.lattices import square_lattice


def system(problem):
    return problem.assemble().free_system()[:3]


def direct(K, b, free):
    A = K[free][:, free].tocsc()
    return spla.splu(A).solve(b[free])


def lattice_problem(n=12, mode="plane_strain", nu=0.25):
    x0 = 1.0 if mode == "axisymmetric" else 0.0
    model = build_model(square_lattice(n, n, 1.0 / n, x0=x0), Material(1.0e6, nu), mode)
    p = Problem(model)
    p.prescribe("bottom", (0.0, 0.0))
    p.traction("top", (1.0e2, -1.0e3))
    return p


@pytest.fixture(scope="module")
def girkmann():
    from dem_static.gallery.girkmann import build
    # graded: 6 layers of 0.01 m at the junction, cells 0.04 m long far from it (6 266
    # particles); the shell is 0.06 m thick and 16 m long
    problem, _ = build(size=0.04, junction_size=0.01)
    return problem, *system(problem)


def relative_error(x, ref):
    return np.linalg.norm(x - ref) / np.linalg.norm(ref)


@pytest.mark.parametrize("nullspace", ["rigid", "quadratic"])
def test_lattice_agrees_with_direct(nullspace):
    p = lattice_problem()
    K, b, free = system(p)
    x, info = amg_solve(p, K, b, free, 1e-12, 200, {"nullspace": nullspace})
    assert relative_error(x, direct(K, b, free)) < 1e-8
    assert info["converged"] in ("tol", "round-off")
    assert info["iterations"] == len(info["residuals"]) - 1
    assert {"setup_time", "solve_time", "operator_complexity", "levels"} <= set(info)


def test_axisymmetric_lattice_with_a_point_constraint_agrees_with_direct():
    p = lattice_problem(mode="axisymmetric", nu=0.3)
    p.fix(0, "ux", 1e-6)                       # a prescribed non-zero DOF, moved to b
    K, b, free = system(p)
    x, _ = amg_solve(p, K, b, free, 1e-12, 200, {})
    assert relative_error(x, direct(K, b, free)) < 1e-8


def test_girkmann_agrees_with_direct_within_an_iteration_bound(girkmann):
    problem, K, b, free = girkmann
    x, info = amg_solve(problem, K, b, free, 1e-10, 1000, {})
    assert relative_error(x, direct(K, b, free)) < 1e-8
    # measured: 25 iterations with the defaults, 92 with strength theta = 0 (the former
    # solver, PyAMG's own CG, did not converge in 1000 on Girkmann 0.02 m); factor 3 margin
    assert info["iterations"] <= 75
    A = K[free][:, free]
    assert np.linalg.norm(A @ x - b[free]) / np.linalg.norm(b[free]) < 1e-8


def test_non_convergence_is_a_clear_solver_error(girkmann):
    problem, K, b, free = girkmann
    with pytest.raises(SolverError, match=r"amg: no convergence after 3 iterations "
                                          r"\(relative residual .* > tol 1e-10\)"):
        amg_solve(problem, K, b, free, 1e-10, 3, {})


def test_zero_load_gives_zero():
    p = lattice_problem(n=4)
    K, _, free = system(p)
    x, info = amg_solve(p, K, np.zeros(K.shape[0]), free, 1e-10, 10, {})
    assert not x.any() and info["iterations"] == 0


def test_rigid_near_nullspace_has_zero_energy_in_plane_modes():
    model = build_model(square_lattice(5, 4, 0.25), Material(1.0e6, 0.25))
    p = Problem(model)
    K, _, _ = system(p)
    B = near_nullspace(model)
    assert np.abs(K @ B).max() < 1e-9 * np.abs(K).max()
    with pytest.raises(ValueError, match="unknown near-nullspace"):
        near_nullspace(model, "cubic")


def test_options_pass_through_to_pyamg():
    p = lattice_problem(n=8)
    K, b, free = system(p)
    x, info = amg_solve(p, K, b, free, 1e-10, 200, {"max_coarse": 10, "coarse_solver": "pinv",
                                                     "cycle": "W"})
    assert info["levels"] >= 2
    assert relative_error(x, direct(K, b, free)) < 1e-8


GAUSS_SEIDEL = dict(presmoother=("gauss_seidel", {"sweep": "forward"}),
                    postsmoother=("gauss_seidel", {"sweep": "backward"}))


@pytest.mark.parametrize("smoothers", [{}, GAUSS_SEIDEL], ids=["chebyshev", "gauss_seidel"])
@pytest.mark.parametrize("threads", [1, 2])
def test_smoothers_and_threads_agree_with_direct(smoothers, threads, monkeypatch):
    from dem_static.solvers import threads as threads_module
    monkeypatch.setattr(threads_module, "MIN_NNZ", 0)      # thread even this small matrix
    p = lattice_problem(n=16, nu=0.3)
    K, b, free = system(p)
    x, info = amg_solve(p, K, b, free, 1e-12, 200, {"threads": threads, "setup_threads": threads,
                                                     **smoothers})
    assert relative_error(x, direct(K, b, free)) < 1e-8
    assert info["converged"] in ("tol", "round-off")


def test_the_fine_level_is_the_stiffness_itself_when_every_dof_is_free():
    p = lattice_problem(n=8)
    K, b, free = system(p)
    free = np.ones_like(free)                   # no held DOF: no copy of K's values
    s = FreeSystem(K, b, free, np.zeros(len(b)), p.model, b)
    amg_run(s, 1e-10, 200)
    assert s.cache["amg"][1].A[0] is K


def test_blocked_products_equal_the_plain_ones(monkeypatch):
    import scipy.sparse as sp
    from dem_static.solvers import threads as threads_module
    monkeypatch.setattr(threads_module, "MIN_NNZ", 0)
    A = sp.random(500, 70, density=0.05, format="csr", random_state=1)
    B = threads_module.Blocked(A, 3)
    assert len(B.blocks) == 3
    x, y = np.arange(70.0), np.arange(500.0)
    assert np.array_equal(B @ x, A @ x)
    assert np.allclose(B.rmatvec(y), A.T @ y, rtol=1e-14, atol=0)
    parts = [threads_module.row_view(A, r0, r1) for r0, r1 in threads_module.row_splits(A, 4)]
    stacked = threads_module.stack(parts)
    assert parts == [] and (stacked != A).nnz == 0 and stacked.shape == A.shape


def test_unknown_smoother_is_a_clear_error():
    p = lattice_problem(n=4)
    K, b, free = system(p)
    with pytest.raises(ValueError, match="amg: unknown smoother 'jacobi'"):
        amg_solve(p, K, b, free, 1e-10, 10, {"presmoother": ("jacobi", {})})


@pytest.mark.parametrize("smoothers", [{}, GAUSS_SEIDEL], ids=["chebyshev", "gauss_seidel"])
def test_single_precision_cycle_gives_the_double_answer(smoothers):
    p = lattice_problem(n=24, nu=0.3)
    K, b, free = system(p)
    xs, its = {}, {}
    for precision in ("double", "single"):
        x, info = amg_solve(p, K, b, free, 1e-10, 200, {"precision": precision, **smoothers})
        xs[precision], its[precision] = x, info["iterations"]
        assert info["converged"] in ("tol", "round-off")
        assert np.linalg.norm(K[free][:, free] @ x - b[free]) <= 1e-10 * np.linalg.norm(b[free])
    assert abs(its["single"] - its["double"]) <= 1
    assert relative_error(xs["single"], xs["double"]) < 1e-9
    s = FreeSystem(K, b, free, np.zeros(len(b)), p.model, b)
    amg_run(s, 1e-10, 200, precision="single", **smoothers)
    ml = s.cache["amg"][1]
    assert ml.A[0] is not None and ml.A[0].dtype == np.float64       # CG's K: double
    assert all(op.A.dtype == np.float32 for op in ml.ops + ml.P_ops)
    with pytest.raises(ValueError, match="amg: unknown precision 'half'"):
        amg_solve(p, K, b, free, 1e-10, 10, {"precision": "half"})


def test_the_hierarchy_is_freed_without_the_garbage_collector():
    import gc
    import weakref
    p = lattice_problem(n=8)
    K, b, free = system(p)
    s = FreeSystem(K, b, free, np.zeros(len(b)), p.model, b)
    amg_run(s, 1e-10, 200)
    ref = weakref.ref(s.cache["amg"][1])
    gc.disable()
    try:
        s.cache.clear()                      # a reference cycle would keep it until gc runs
        assert ref() is None
    finally:
        gc.enable()


def test_inner_products_equal_numpys():
    from dem_static.solvers.threads import dot, norm
    a, b = np.random.default_rng(0).standard_normal((2, 1001))
    assert dot(a, b) == pytest.approx(a @ b, rel=1e-13)
    assert norm(a) == pytest.approx(np.linalg.norm(a), rel=1e-13)

"""Linear solvers for K u = f with point constraints eliminated (K_ff u_f = f_f - K_fp u_p).

``direct``: SuperLU (scipy.sparse.linalg.splu). ``amg``: PyAMG smoothed aggregation on the
3x3-block matrix with the rigid modes as near-nullspace, as a CG preconditioner.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse.linalg as spla

from .constraints import check_constrained
from .errors import SolverError

# SuperLU orderings, factor time (2-core machine, best of 2-3 runs) and nnz(L+U):
#   plane-strain square lattice 130 x 130, nu = 0.25 (50 700 DOFs, ~12 nonzeros per row):
#     COLAMD (partial pivoting) 4.06 s 33.8 M; COLAMD + no pivoting + SymmetricMode 3.01 s
#     27.9 M; MMD_AT_PLUS_A + no pivoting + SymmetricMode 3.83 s 22.1 M; MMD_ATA 4.84 s;
#     RCM + NATURAL 24.2 s; geometric nested dissection + NATURAL 15x slower.
#   hex lattice h = 0.01, nu = 0.3 (34 329 DOFs, ~50 nonzeros per row: the volumetric term
#     couples neighbours of neighbours): COLAMD + sym 5.36 s 32.2 M; MMD_AT_PLUS_A + sym
#     1.75 s 16.4 M (also 2.8-5x faster on Lloyd cells, verification/results/scaling_report.md).
#   Girkmann default mesh (66 569 DOFs, nu = 0): COLAMD + sym 1.19 s 14.5 M; MMD_AT_PLUS_A +
#     sym 1.14 s 12.3 M.
# MMD_AT_PLUS_A without pivoting in symmetric mode is the default. No pivoting is safe:
# K_ff is symmetric positive definite once the rigid modes are held.
DIRECT_DEFAULTS = dict(permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                       options=dict(SymmetricMode=True))


@dataclass(eq=False)
class Solution:
    """Displacements u (N, 2) in m, rotations theta (N,) in rad, and solver info."""

    u: np.ndarray
    theta: np.ndarray
    info: dict = field(default_factory=dict)

    @property
    def vector(self) -> np.ndarray:
        """The DOF vector (3N,): u_x, u_y, theta per particle."""
        return np.column_stack([self.u, self.theta]).ravel()


DEFAULT_TOL = {"direct": None, "amg": 1e-10, "relax": 1e-8}


def solve(problem, solver="direct", tol=None, maxiter=None, **options) -> Solution:
    """Solve the problem's K u = f.

    Parameters
    ----------
    problem : Problem
    solver : {"direct", "amg", "relax"}
    tol : float, optional
        Relative residual of the preconditioned CG (``amg``, default 1e-10) or of the dynamic
        relaxation (``relax``, default 1e-8: its residual floor from round-off is near 1e-10;
        see :func:`dem_static.relax.solve_relax`); ignored by ``direct``.
    maxiter : int, optional
        CG iteration limit (``amg``; default 1000).
    **options
        ``direct``: keywords of ``scipy.sparse.linalg.splu`` (default ``DIRECT_DEFAULTS``).
        ``amg``: see :func:`dem_static.amg.amg_solve` (``nullspace``, ``cycle``; every other
        keyword goes to ``pyamg.smoothed_aggregation_solver``). On matrices whose round-off
        floor is above ``tol`` (the Girkmann shell: 1e-10 is not reachable in double
        precision) it stops at the floor and reports ``info["converged"] == "round-off"``.

    Returns
    -------
    Solution
        ``info``: relative_residual ||K_ff u_f - b_f|| / ||b_f|| on the free DOFs (b_f =
        f_f - K_fp u_p; the absolute residual when b_f = 0), backward_error
        ||r|| / (||K_ff||_F ||u_f|| + ||b_f||) (its round-off floor is ~1e-16 while that of the
        relative residual is ~1e-16 ||K|| ||u|| / ||b||: 1e-9 on the Girkmann shell),
        iterations, assemble_time, setup_time, solve_time, solver.
    """
    if solver not in ("direct", "amg", "relax"):
        raise ValueError(f"unknown solver {solver!r}; choose 'direct', 'amg' or 'relax'")
    tol = DEFAULT_TOL[solver] if tol is None else tol
    from .limits import check_memory    # refuse up front what cannot fit, with the estimate
    check_memory(problem.model.n_particles, problem.model.mode,
                 "direct" if solver == "direct" else "amg")
    if solver == "relax":       # matrix-free dynamic relaxation (dem_static.relax)
        from .relax import solve_relax
        check_constrained(problem)
        return solve_relax(problem, tol=tol, maxiter=maxiter, **options)
    asm = problem.assemble()
    check_constrained(problem)
    K, b, free, x = asm.free_system()
    if solver == "direct":
        x_free, info = _direct(K[free][:, free], b[free], options)
    else:
        from .amg import amg_solve
        x_free, info = amg_solve(problem, K, b, free, tol, maxiter, options)
    x[free] = x_free
    r = np.linalg.norm(K[free] @ x - asm.f[free])
    norm_b = np.linalg.norm(b[free])
    scale = spla.norm(K[free][:, free]) * np.linalg.norm(x[free]) + norm_b
    info.update(relative_residual=float(r / (norm_b if norm_b > 0 else 1.0)),
                backward_error=float(r / scale) if scale > 0 else 0.0,
                assemble_time=asm.time, solver=solver)
    X = x.reshape(-1, 3)
    return Solution(X[:, :2].copy(), X[:, 2].copy(), info)


def _direct(A, b, options):
    opts = {**DIRECT_DEFAULTS, **options}
    start = time.perf_counter()
    try:
        lu = spla.splu(A.tocsc(), **opts)
    except RuntimeError as err:
        raise SolverError(f"direct solver: the stiffness matrix is singular ({err})") from None
    setup = time.perf_counter() - start
    start = time.perf_counter()
    x = lu.solve(b)
    x += lu.solve(b - A @ x)      # one refinement step: recovers the digits partial pivoting
    solve_time = time.perf_counter() - start
    if not np.all(np.isfinite(x)):
        raise SolverError("direct solver: non-finite solution (singular stiffness matrix)")
    r = A @ x - b
    res = np.linalg.norm(r) / max(np.linalg.norm(b), np.finfo(float).tiny)
    # normwise backward error: a backward-stable solve of an ill-conditioned (not singular)
    # matrix has a large residual but a backward error near machine precision
    a_inf = float(abs(A).sum(axis=1).max())
    backward = np.abs(r).max() / max(a_inf * np.abs(x).max() + np.abs(b).max(), 1e-300)
    if backward > 1e-10:
        raise SolverError(f"direct solver: backward error {backward:.3g} (relative residual "
                          f"{res:.3g}): the stiffness matrix is numerically singular")
    if res > 1e-6:
        warnings.warn(f"direct solver: relative residual {res:.3g} with backward error "
                      f"{backward:.2g}: the stiffness matrix is ill-conditioned (thin member, "
                      "stiffness contrast or nu near 0.5); the answer is the exact one of a "
                      "nearby problem", RuntimeWarning, stacklevel=3)
    return x, dict(iterations=1, setup_time=setup, solve_time=solve_time)



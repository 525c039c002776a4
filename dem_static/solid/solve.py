"""Solve K_ff u_f = f_f - K_fp u_p of a 3D problem: ``direct`` (SuperLU) or ``amg``
(PyAMG smoothed aggregation on the 6x6-block matrix, the six rigid modes as near-nullspace,
as a CG preconditioner)."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from dem_static.errors import SolverError

from .constraints import check_constrained, rigid_modes
from .model import NDOF

DIRECT = dict(permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
              options=dict(SymmetricMode=True))
AMG = dict(strength=("symmetric", {"theta": 0.0}), aggregate="standard",
           smooth=("jacobi", {"omega": 4.0 / 3.0}),
           presmoother=("gauss_seidel", {"sweep": "symmetric"}),
           postsmoother=("gauss_seidel", {"sweep": "symmetric"}), max_coarse=600,
           coarse_solver="splu")


@dataclass(eq=False)
class Solution3D:
    u: np.ndarray        # (N, 3) m
    theta: np.ndarray    # (N, 3) rad
    info: dict = field(default_factory=dict)

    @property
    def vector(self):
        return np.column_stack([self.u, self.theta]).ravel()


def solve3d(problem, solver="direct", tol=1e-10, maxiter=1000, check=True, **options):
    if solver not in ("direct", "amg"):
        raise ValueError(f"unknown solver {solver!r}; choose 'direct' or 'amg'")
    if check:
        check_constrained(problem)
    asm = problem.assemble()
    K, b, free, x = asm.free_system()
    t0 = time.perf_counter()
    if solver == "direct":
        x_f, info = _direct(K[free][:, free], b[free], options)
    else:
        x_f, info = _amg(problem, K, b, free, tol, maxiter, options)
    x[free] = x_f
    r = np.linalg.norm(K[free] @ x - asm.f[free])
    nb = np.linalg.norm(b[free])
    info.update(relative_residual=float(r / (nb if nb > 0 else 1.0)), solver=solver,
                assemble_time=asm.time, total_solve_time=time.perf_counter() - t0,
                n_dofs=int(K.shape[0]), nnz=int(K.nnz))
    X = x.reshape(-1, NDOF)
    return Solution3D(X[:, :3].copy(), X[:, 3:].copy(), info)


def _direct(A, b, options):
    t0 = time.perf_counter()
    try:
        lu = spla.splu(A.tocsc(), **{**DIRECT, **options})
    except RuntimeError as err:
        raise SolverError(f"direct solver: singular stiffness matrix ({err})") from None
    setup = time.perf_counter() - t0
    t0 = time.perf_counter()
    x = lu.solve(b)
    x += lu.solve(b - A @ x)
    if not np.all(np.isfinite(x)):
        raise SolverError("direct solver: non-finite solution (singular stiffness matrix)")
    return x, dict(iterations=1, setup_time=setup, solve_time=time.perf_counter() - t0,
                   factor_nnz=int(lu.L.nnz + lu.U.nnz))


def _amg(problem, K, b, free, tol, maxiter, options):
    import pyamg

    t0 = time.perf_counter()
    keep = sp.diags(free.astype(float))
    Kt = (keep @ K @ keep).tocsr() + sp.diags(np.where(free, 0.0, 1.0))
    diag = Kt.diagonal()
    if np.any(diag <= 0):
        raise SolverError("amg: non-positive diagonal entry (a particle with no link?)")
    d = np.sqrt(diag)
    Di = sp.diags(1.0 / d)
    A = (Di @ Kt @ Di).tocsr()                     # unit diagonal: y = D^1/2 x
    B = rigid_modes(problem.model)
    B = np.where(free[:, None], d[:, None] * B, 0.0)
    opts = {**AMG, **options}
    ml = pyamg.smoothed_aggregation_solver(A.tobsr(blocksize=(NDOF, NDOF)), B=B, **opts)
    setup = time.perf_counter() - t0
    t0 = time.perf_counter()
    rhs = np.where(free, b / d, 0.0)
    res = []
    y = ml.solve(rhs, tol=tol, accel="cg", maxiter=maxiter, residuals=res)
    solve_time = time.perf_counter() - t0
    rel = np.linalg.norm(rhs - A @ y) / max(np.linalg.norm(rhs), 1e-300)
    if not (np.all(np.isfinite(y)) and rel <= 10 * tol):
        raise SolverError(f"amg: no convergence after {len(res) - 1} iterations (scaled "
                          f"residual {rel:.3g} > tol {tol:.3g})")
    return (y / d)[free], dict(iterations=len(res) - 1, setup_time=setup,
                               solve_time=solve_time, levels=len(ml.levels),
                               operator_complexity=float(ml.operator_complexity()))

"""Direct backend: SuperLU (scipy.sparse.linalg.splu) on K_ff, one refinement step.

SuperLU orderings, factor time (2-core machine, best of 2-3 runs) and nnz(L+U):
  plane-strain square lattice 130 x 130, nu = 0.25 (50 700 DOFs, ~12 nonzeros per row):
    COLAMD (partial pivoting) 4.06 s 33.8 M; COLAMD + no pivoting + SymmetricMode 3.01 s
    27.9 M; MMD_AT_PLUS_A + no pivoting + SymmetricMode 3.83 s 22.1 M; MMD_ATA 4.84 s;
    RCM + NATURAL 24.2 s; geometric nested dissection + NATURAL 15x slower.
  hex lattice h = 0.01, nu = 0.3 (34 329 DOFs, ~50 nonzeros per row: the volumetric term
    couples neighbours of neighbours): COLAMD + sym 5.36 s 32.2 M; MMD_AT_PLUS_A + sym
    1.75 s 16.4 M (also 2.8-5x faster on Lloyd cells, verification/results/scaling_report.md).
  Girkmann default mesh (66 569 DOFs, nu = 0): COLAMD + sym 1.19 s 14.5 M; MMD_AT_PLUS_A +
    sym 1.14 s 12.3 M.
MMD_AT_PLUS_A without pivoting in symmetric mode is the default. No pivoting is safe:
K_ff is symmetric positive definite once the rigid modes are held.
"""

from __future__ import annotations

import time
import warnings

import numpy as np
import scipy.sparse.linalg as spla

from ..errors import SolverError

NAME = "direct"
ASSEMBLED = True
DEFAULT_TOL = None
DEFAULTS = dict(permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                options=dict(SymmetricMode=True))


def run(system, tol=None, maxiter=None, **options):
    """Solve K_ff x = b_f by SuperLU (``options``: keywords of ``splu`` over
    :data:`DEFAULTS`); ``tol`` and ``maxiter`` are ignored. Returns (x_f, info). The
    factorisation is kept in ``system.cache``: another load case of the same system
    (:meth:`~dem_static.solvers.system.FreeSystem.with_loads`) only solves."""
    A, b = system.K_ff, system.b_f
    opts = {**DEFAULTS, **options}
    start, cpu = time.perf_counter(), time.process_time()
    key = repr(sorted(opts.items()))
    cached = system.cache.get(NAME)
    reused = cached is not None and cached[0] == key
    if not reused:
        system.cache.pop(NAME, None)
        try:
            system.cache[NAME] = (key, spla.splu(A.tocsc(), **opts))
        except RuntimeError as err:
            raise SolverError(f"direct solver: the stiffness matrix is singular ({err})") \
                from None
    lu = system.cache[NAME][1]
    setup, setup_cpu = time.perf_counter() - start, time.process_time() - cpu
    start, cpu = time.perf_counter(), time.process_time()
    x = lu.solve(b)
    x += lu.solve(b - A @ x)      # one refinement step: recovers the digits partial pivoting
    solve_time, solve_cpu = time.perf_counter() - start, time.process_time() - cpu
    check_solution(A, b, x, NAME)
    return x, dict(iterations=1, setup_time=setup, solve_time=solve_time,
                   setup_cpu=setup_cpu, solve_cpu=solve_cpu, setup_reused=reused)


def check_solution(A, b, x, name):
    """Raise :class:`SolverError` for a non-finite solution or a backward error above 1e-10
    (a numerically singular K_ff); warn for a relative residual above 1e-6 (ill-conditioned)."""
    if not np.all(np.isfinite(x)):
        raise SolverError(f"{name} solver: non-finite solution (singular stiffness matrix)")
    r = A @ x - b
    res = np.linalg.norm(r) / max(np.linalg.norm(b), np.finfo(float).tiny)
    # normwise backward error: a backward-stable solve of an ill-conditioned (not singular)
    # matrix has a large residual but a backward error near machine precision
    a_inf = float(abs(A).sum(axis=1).max())
    backward = np.abs(r).max() / max(a_inf * np.abs(x).max() + np.abs(b).max(), 1e-300)
    if backward > 1e-10:
        raise SolverError(f"{name} solver: backward error {backward:.3g} (relative residual "
                          f"{res:.3g}): the stiffness matrix is numerically singular")
    if res > 1e-6:
        warnings.warn(f"{name} solver: relative residual {res:.3g} with backward error "
                      f"{backward:.2g}: the stiffness matrix is ill-conditioned (thin member, "
                      "stiffness contrast or nu near 0.5); the answer is the exact one of a "
                      "nearby problem", RuntimeWarning, stacklevel=5)

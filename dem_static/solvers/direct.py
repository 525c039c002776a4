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
No pivoting in symmetric mode is the default. No pivoting is safe: K_ff is symmetric
positive definite once the rigid modes are held.

The default ordering (``ordering="particles"``) is SuperLU's MMD_AT_PLUS_A run on the particle
graph (N x N, one node per particle, the pattern of K_ff's blocks) and expanded to the DOFs,
the matrix then factored in that order (NATURAL). MMD on the DOF graph itself can take far
longer than the factorisation: on the consistent law's hex block of 10^4 particles (29 982
DOFs, 31 nonzeros per row) 15.6 s against 1.6 s for COLAMD; on the particle graph the ordering
takes 0.07 s and the factorisation 0.71 s (fill 13.3 M against MMD's 11.6 M, COLAMD's 18.1 M).
Pass ``ordering="dofs"`` (and SuperLU's ``permc_spec``) for SuperLU's own orderings.
"""

from __future__ import annotations

import time
import warnings

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ..errors import SolverError

NAME = "direct"
ASSEMBLED = True
DEFAULT_TOL = None
DEFAULTS = dict(ordering="particles", permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                options=dict(SymmetricMode=True))
ORDERINGS = ("particles", "dofs")


def run(system, tol=None, maxiter=None, **options):
    """Solve K_ff x = b_f by SuperLU (``options``: ``ordering`` and the keywords of ``splu``
    over :data:`DEFAULTS`); ``tol`` and ``maxiter`` are ignored. Returns (x_f, info). The
    factorisation is kept in ``system.cache``: another load case of the same system
    (:meth:`~dem_static.solvers.system.FreeSystem.with_loads`) only solves."""
    A, b = system.K_ff, system.b_f
    opts = {**DEFAULTS, **options}
    ordering = opts.pop("ordering")
    if ordering not in ORDERINGS:
        raise ValueError(f"direct: unknown ordering {ordering!r}; choose one of {ORDERINGS}")
    start, cpu = time.perf_counter(), time.process_time()
    key = repr((ordering, sorted(opts.items())))
    cached = system.cache.get(NAME)
    reused = cached is not None and cached[0] == key
    if not reused:
        system.cache.pop(NAME, None)
        try:
            if ordering == "particles":
                perm = particle_ordering(A, system.free, system.block_size, opts["permc_spec"])
                lu = spla.splu(A[perm][:, perm].tocsc(),
                               **{**opts, "permc_spec": "NATURAL"})
            else:
                perm, lu = None, spla.splu(A.tocsc(), **opts)
        except RuntimeError as err:
            raise SolverError(f"direct solver: the stiffness matrix is singular ({err})") \
                from None
        system.cache[NAME] = (key, (perm, lu))
    perm, lu = system.cache[NAME][1]
    setup, setup_cpu = time.perf_counter() - start, time.process_time() - cpu
    start, cpu = time.perf_counter(), time.process_time()
    x = permuted_solve(lu, perm, b)
    x += permuted_solve(lu, perm, b - A @ x)   # one refinement step
    solve_time, solve_cpu = time.perf_counter() - start, time.process_time() - cpu
    check_solution(A, b, x, NAME)
    return x, dict(iterations=1, setup_time=setup, solve_time=solve_time,
                   setup_cpu=setup_cpu, solve_cpu=solve_cpu, setup_reused=reused)


def particle_ordering(A, free, block, permc_spec="MMD_AT_PLUS_A") -> np.ndarray:
    """Fill-reducing order of the free DOFs (an index array into K_ff's rows): SuperLU's
    ``permc_spec`` ordering of the particle graph (the block pattern of A, made diagonally
    dominant so that its factorisation needs no pivoting), each particle's free DOFs kept
    together in their order."""
    dof = np.flatnonzero(free)
    particle = dof // block
    used, node = np.unique(particle, return_inverse=True)    # particles with a free DOF
    rows = np.repeat(node, np.diff(A.indptr))
    G = sp.csr_matrix((np.ones(len(rows)), (rows, node[A.indices])), (len(used),) * 2)
    G.data[:] = 1.0
    G = G + sp.diags(np.asarray(G.sum(axis=1)).ravel() + 1.0)
    lu = spla.splu(G.tocsc(), permc_spec=permc_spec, diag_pivot_thresh=0.0,
                   options=dict(SymmetricMode=True))
    rank = lu.perm_c.astype(np.int64)      # particle k is eliminated rank[k]-th
    return np.argsort(rank[node] * block + dof % block, kind="stable")


def permuted_solve(lu, perm, b):
    """x with A x = b from the factors of A[perm][:, perm] (perm None: of A itself)."""
    if perm is None:
        return lu.solve(b)
    x = np.empty_like(b)
    x[perm] = lu.solve(b[perm])
    return x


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

"""Solve K_ff u_f = f_f - K_fp u_p of a 3D problem: ``direct`` (SuperLU) or ``amg``
(PyAMG smoothed aggregation on the 6x6-block matrix, the six rigid modes as near-nullspace,
as a CG preconditioner)."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from dem_static.errors import SolverError

from .constraints import check_constrained, rigid_modes
from .model import NDOF

# Strength theta 0 for solid bodies (cubic box of 1e5 particles: 22 iterations; theta 0.1
# gave 89 at 1.6e5). Thin shells want theta 0.1 and a coarse solve of 300 block rows, as the
# 2D amg backend (dem_static/solvers/amg.py): on the coarse Girkmann wedge (1829 particles)
# theta 0 ran 400 iterations without converging, theta 0.1 converged in 25 (round-off stop);
# :data:`AMG_SHELL`, used by the Girkmann wedge.
AMG = dict(strength=("symmetric", {"theta": 0.0}), aggregate="standard",
           smooth=("jacobi", {"omega": 4.0 / 3.0}),
           presmoother=("gauss_seidel", {"sweep": "symmetric"}),
           postsmoother=("gauss_seidel", {"sweep": "symmetric"}), max_coarse=600,
           coarse_solver="splu")
AMG_SHELL = dict(strength=("symmetric", {"theta": 0.1}), max_coarse=300)


@dataclass(eq=False)
class Solution3D:
    u: np.ndarray        # (N, 3) m
    theta: np.ndarray    # (N, 3) rad
    info: dict = field(default_factory=dict)

    @property
    def vector(self):
        return np.column_stack([self.u, self.theta]).ravel()


# Peak memory per particle in 3D (verification/bench_solid.py, cubic box, nu = 0.3, ~183
# nonzeros per row): mesh + model + assembly 1.15 GB and AMG 2.8 GB traced at 97 336
# particles (3.4 GB max rss): 12 kB + 24 kB per particle. The SuperLU factors (MMD_AT_PLUS_A,
# symmetric mode) of a cubic box, nu = 0.3: nnz(L+U) 1.87 M at 512 particles, 29.7 M at 2744
# (32 s): 12 bytes per entry, 760 N^1.65 bytes (an upper bound for shells and wedges: the
# 14 021-particle Girkmann wedge factors in about 1 GB); about 135 GB at 1e5 particles.
MESH_ASSEMBLY_3D = 12e3
AMG_3D = 24e3
DIRECT_FILL_3D, DIRECT_EXPONENT_3D = 760.0, 1.65


def estimate_memory3d(n_particles, solver="direct") -> int:
    """Estimated peak bytes of a 3D run (mesh, assembly and solve) of ``n_particles``.

    >>> estimate_memory3d(10**5, "amg") < estimate_memory3d(10**5, "direct")
    True
    """
    n = float(n_particles)
    extra = AMG_3D * n if solver == "amg" else DIRECT_FILL_3D * n ** DIRECT_EXPONENT_3D
    return int(80e6 + MESH_ASSEMBLY_3D * n + extra)


def check_memory3d(n_particles, solver="direct", available=None, fraction=0.9) -> int:
    """MemoryError (one line, with the alternative) if the estimate exceeds ``fraction`` of
    the available memory; returns the estimate.

    >>> check_memory3d(10**8, "amg", available=24e9)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    MemoryError: 100000000 particles (3D, amg solver) needs about ... GB, this machine has 24.0 GB ...
    """
    from dem_static.limits import available_memory

    need = estimate_memory3d(n_particles, solver)
    have = available_memory() if available is None else float(available)
    if have > 0 and need > fraction * have:
        alt = ""
        if solver == "direct" and estimate_memory3d(n_particles, "amg") <= fraction * have:
            alt = (f"; solver='amg' needs about "
                   f"{estimate_memory3d(n_particles, 'amg') / 1e9:.1f} GB")
        raise MemoryError(f"{int(n_particles)} particles (3D, {solver} solver) needs about "
                          f"{need / 1e9:.1f} GB, this machine has {have / 1e9:.1f} GB available "
                          f"(limit {fraction:.0%}){alt}: use a coarser mesh, or the "
                          "axisymmetric / plane-strain model if the scene allows")
    return need


def solve3d(problem, solver="direct", tol=None, maxiter=None, check=True, **options):
    """Solve K_ff u_f = f_f - K_fp u_p through the solver backends of
    :mod:`dem_static.solvers` (one :class:`~dem_static.solvers.FreeSystem` with 6x6 blocks).

    ``direct``: the SuperLU backend (its backward-error check and ill-conditioning warning).
    ``amg``: smoothed aggregation on the 6x6-block matrix with the six rigid modes as the
    near-nullspace (:data:`AMG`), in the amg backend's equilibrated CG with its stop at the
    round-off floor (``info["converged"]``: "tol" or "round-off"). ``petsc``: the PETSc
    backend (:mod:`dem_static.solvers.petsc`, GAMG or ``method="mumps"``) on the energy terms
    (:func:`term_system`): under ``mpiexec -n P`` each rank assembles its own rows; the
    solution is on rank 0 (``None`` elsewhere). Memory is checked first
    (:func:`check_memory3d`), and the free rigid modes (``check``).
    """
    from dem_static.solvers import FreeSystem, backend

    if solver not in ("direct", "amg", "petsc"):
        raise ValueError(f"unknown solver {solver!r}; choose 'direct', 'amg' or 'petsc'")
    check_memory3d(problem.model.n_particles, "amg" if solver == "petsc" else solver)
    if check:
        check_constrained(problem)
    if solver == "petsc":
        return _petsc(problem, tol, maxiter, options)
    asm = problem.assemble()
    K, b, free, x0 = asm.free_system()
    system = FreeSystem(K, b, free, x0, problem.model, asm.f, block_size=NDOF)
    t0 = time.perf_counter()
    if solver == "direct":
        x_f, info = backend("direct").run(system, **options)
    else:
        x_f, info = _amg(system, 1e-10 if tol is None else tol,
                         1000 if maxiter is None else int(maxiter), options)
    x = system.expand(x_f)
    info.update(system.residual_info(x), solver=solver, assemble_time=asm.time,
                total_solve_time=time.perf_counter() - t0, n_dofs=int(K.shape[0]),
                nnz=int(K.nnz))
    X = x.reshape(-1, NDOF)
    return Solution3D(X[:, :3].copy(), X[:, 3:].copy(), info)


def _amg(system, tol, maxiter, options):
    import pyamg

    from dem_static.solvers.amg import _equilibrated, _pcg

    free = system.free
    t0 = time.perf_counter()
    A, d = _equilibrated(system.K, free)
    B = rigid_modes(system.model)
    B = np.where(free[:, None], d[:, None] * B, 0.0)
    ml = pyamg.smoothed_aggregation_solver(A.tobsr(blocksize=(NDOF, NDOF)), B=B,
                                           **{**AMG, **options})
    setup = time.perf_counter() - t0
    t0 = time.perf_counter()
    rhs = np.where(free, system.b / d, 0.0)
    y, residuals, status = _pcg(A, rhs, ml.aspreconditioner(), d, tol, maxiter)
    solve_time = time.perf_counter() - t0
    if not (status and np.all(np.isfinite(y))):
        raise SolverError(f"amg: no convergence after {len(residuals) - 1} iterations "
                          f"(relative residual {residuals[-1]:.3g} > tol {tol:.3g}); try "
                          "solver='direct'")
    return (y / d)[free], dict(iterations=len(residuals) - 1, setup_time=setup,
                               solve_time=solve_time, levels=len(ml.levels), converged=status,
                               operator_complexity=float(ml.operator_complexity()))


def term_system(problem):
    """The 3D problem as a :class:`~dem_static.solvers.system.TermSystem` (6 DOFs per
    particle) for the PETSc backend: the terms of :func:`dem_static.laws.solid.energy_terms`
    as (B, w, b) with a weight per row; the flexion term's 3x3 blocks W_l = Q diag(l) Q^T
    become the rows diag(sqrt l) Q^T B_l of unit weight (the same B^T W B)."""
    import scipy.sparse as sp

    from dem_static.laws import Term
    from dem_static.laws.solid import energy_terms
    from dem_static.solvers.system import TermSystem

    m = problem.model
    n = NDOF * m.n_particles
    terms = []
    for k, (B, W, b) in enumerate(energy_terms(m, problem.walls())):
        if sp.issparse(W):                       # block diagonal (L, 3, 3): the flexion term
            blocks = W.tocsr()
            L = B.shape[0] // 3
            Wb = np.zeros((L, 3, 3))
            r = np.repeat(np.arange(3 * L), np.diff(blocks.indptr))
            Wb[r // 3, r % 3, blocks.indices % 3] = blocks.data
            lam, Q = np.linalg.eigh(Wb)
            R = np.sqrt(np.maximum(lam, 0.0))[:, :, None] * np.swapaxes(Q, 1, 2)
            base = 3 * np.arange(L)[:, None, None]
            Rm = sp.csr_matrix((R.ravel(), ((base + np.arange(3)[:, None]).repeat(3, 2).ravel(),
                                            (base + np.arange(3)).repeat(3, 1).ravel())),
                               shape=(3 * L, 3 * L))
            B, W = Rm @ B.tocsr(), 1.0
            b = Rm @ np.broadcast_to(np.asarray(b, float), (3 * L,))
        M = B.shape[0]
        terms.append(Term(f"solid{k}", sp.csr_matrix(B),
                          np.broadcast_to(np.asarray(W, float), (M,)).copy(),
                          np.broadcast_to(np.asarray(b, float), (M,)).copy()))
    free = np.ones(n, bool)
    free[problem.fixed_dofs] = False
    x0 = np.zeros(n)
    x0[problem.fixed_dofs] = problem.fixed_values
    modes = rigid_modes(m)
    modes[:, 3:] /= float(np.ptp(m.x, axis=0).max()) or 1.0      # columns of order one
    return TermSystem(terms, problem.loads, free, x0, np.stack([m.link_i, m.link_j], 1),
                      modes, m.x, block_size=NDOF)


def _petsc(problem, tol, maxiter, options):
    """solve3d(..., solver="petsc"): the PETSc backend on :func:`term_system`."""
    from dem_static.solvers import backend

    t0 = time.perf_counter()
    system = term_system(problem)
    t_terms = time.perf_counter() - t0
    x, info = backend("petsc").run(system, tol=tol, maxiter=maxiter, **options)
    info.update(solver="petsc", assemble_time=t_terms + info["assemble_time"],
                terms_time=t_terms, total_solve_time=time.perf_counter() - t0,
                n_dofs=len(system.f_loads))
    if x is None:                                # ranks > 0: the solution is on rank 0
        return None
    info.update(backend("petsc").residual_info(info, x, system.free))
    X = x.reshape(-1, NDOF)
    return Solution3D(X[:, :3].copy(), X[:, 3:].copy(), info)

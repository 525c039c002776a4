"""Smoothed-aggregation AMG as a preconditioner of conjugate gradients for K_ff u_f = b_f.

The matrix is the 3x3-block stiffness (u_x, u_y, theta per particle). What makes it converge
on the thin axisymmetric Girkmann shell, where the plain PyAMG call ran 1000 iterations
(measurements: verification/results/solvers_table.md):

1. **A stop at the round-off floor.** The Girkmann right-hand side (self-weight) loads the
   soft, smooth shell modes, and the relative residual cannot go below about 1e-10 to 1e-9 in
   double precision: the direct solver's own is 1.2e-10 to 1.2e-9. PyAMG's CG reached that
   floor in about 100 iterations, kept chasing tol = 1e-10, and drifted (its residual was 1e4
   after 1000). Our CG stops at tol *or* when the normwise backward error
   ||r|| / (|| |K| |x| || + ||b||) is below :data:`ROUNDOFF`, and says which
   (``info["converged"]``). A recursive residual that passes is checked against the true one.
2. **Equilibration.** The unknowns are scaled to a unit diagonal (y = D^1/2 x); in
   axisymmetric mode the diagonal spans about four decades (it grows with r, and the hoop term
   grows towards the axis). AMG (strength, smoothers, the span of the near-nullspace) does not
   see this scaling; round-off does.
3. **A hierarchy that follows the shell.** Strength ``("symmetric", {"theta": 0.1})`` drops the
   weak along-shell couplings of flat cells (a graded shell: 161 iterations at theta 0, 21 at
   0.1), and an exact coarse solve of up to 300 unknowns replaces the coarsest levels, where
   rigid aggregates much longer than the shell is thick represent bending badly.

The near-nullspace is the rigid modes; ``nullspace="quadratic"`` adds the three uniform
strains and the six quadratic fields (theta = curl u / 2), which contain pure bending in any
direction: fewer iterations on thin shells at 4-8 times the operator complexity.

3D models (6x6 blocks, the six rigid modes) start from :data:`DEFAULTS_3D`: strength theta
0 for solid bodies (cubic box of 1e5 particles: 22 iterations; theta 0.1 gave 89 at 1.6e5)
and a coarse solve of 600 block rows. Thin ones want the 2D settings (:data:`SHELL`: theta
0.1, coarse 300): on the coarse Girkmann wedge (1829 particles) theta 0 ran 400 iterations
without converging, theta 0.1 converged in 25 (round-off stop). A 3D model less than
:data:`THIN` particles across (:func:`dem_static.solvers.width`: 3 N / free faces; a wedge
one cell thick 1.3-1.4, a cube of n^3 cells n/2) gets them by default.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp

from ..errors import SolverError
from .system import near_nullspace, width

NAME = "amg"
ASSEMBLED = True
DEFAULT_TOL = 1e-10
ROUNDOFF = 2 * np.finfo(float).eps     # backward error at which the residual is round-off
DEFAULTS = dict(symmetry="symmetric", strength=("symmetric", {"theta": 0.1}),
                aggregate="standard", smooth=("jacobi", {"omega": 4.0 / 3.0}),
                presmoother=("gauss_seidel", {"sweep": "symmetric"}),
                postsmoother=("gauss_seidel", {"sweep": "symmetric"}),
                max_coarse=300, coarse_solver="splu")
SHELL = dict(strength=("symmetric", {"theta": 0.1}), max_coarse=300)
DEFAULTS_3D = {**DEFAULTS, "strength": ("symmetric", {"theta": 0.0}), "max_coarse": 600}
THIN = 2.0                             # width below which a 3D model takes SHELL


def run(system, tol=1e-10, maxiter=None, **options):
    """Solve K_ff x_f = b_f by CG preconditioned with smoothed-aggregation AMG.

    The hierarchy is built on the full block matrix (3x3 blocks in 2D, 6x6 in 3D:
    ``system.block_size``) with the held DOFs replaced by identity rows (so the blocks stay
    whole), equilibrated to a unit diagonal.

    Parameters
    ----------
    system : FreeSystem
        K (all DOFs), b, the ``free`` mask and the model (positions for the near-nullspace).
    tol : float
        Stop when ||K_ff x_f - b_f|| <= tol ||b_f|| (the residual :func:`solve` reports), or
        when that residual is at the round-off level of K x (see :func:`_pcg`).
    maxiter : int, optional
        CG iteration limit (default 1000).
    **options
        ``nullspace`` ("rigid", default, or "quadratic", or an array 3N x k), ``cycle``
        ("V", "W", "F"; default "V"); every other key goes to
        ``pyamg.smoothed_aggregation_solver`` over :data:`DEFAULTS` (3D:
        :data:`DEFAULTS_3D`, with :data:`SHELL` when the model is thin).

    Returns
    -------
    x_f : (n_free,)
    info : dict
        iterations, setup_time, solve_time, operator_complexity, levels, residuals (the
        relative residual of the original system after every iteration), converged ("tol"
        or "round-off").

    Raises
    ------
    SolverError
        Neither within ``maxiter`` iterations (the message gives the residual reached).
    """
    import pyamg

    K, b, free = system.K, system.b, system.free
    tol = DEFAULT_TOL if tol is None else tol
    block = int(getattr(system, "block_size", 3))
    defaults = DEFAULTS
    if block == 6:
        defaults = {**DEFAULTS_3D, **(SHELL if width(system.model) < THIN else {})}
    opts = {**defaults, **options}
    nullspace = opts.pop("nullspace", "rigid")
    cycle = opts.pop("cycle", "V")
    if opts.pop("accel", "cg") != "cg":
        raise ValueError("amg: only accel='cg' is supported (our CG, see the module doc)")
    maxiter = 1000 if maxiter is None else int(maxiter)
    free = np.asarray(free, bool)
    start = time.perf_counter()
    A, d = _equilibrated(K, free, block)
    B = (near_nullspace(system.model, nullspace) if isinstance(nullspace, str)
         else np.asarray(nullspace, float))
    B = np.where(free[:, None], d[:, None] * B, 0.0)     # y = D^1/2 x; held DOFs carry none
    ml = pyamg.smoothed_aggregation_solver(A, B=B, **opts)
    M = ml.aspreconditioner(cycle=cycle)
    setup = time.perf_counter() - start

    start = time.perf_counter()
    rhs = np.where(free, b / d, 0.0)
    y, residuals, status = _pcg(A, rhs, M, d, tol, maxiter)
    solve_time = time.perf_counter() - start
    info = dict(iterations=len(residuals) - 1, setup_time=setup, solve_time=solve_time,
                operator_complexity=float(ml.operator_complexity()), levels=len(ml.levels),
                residuals=residuals, converged=status)
    if not (status and np.all(np.isfinite(y))):
        raise SolverError(f"amg: no convergence after {len(residuals) - 1} iterations "
                          f"(relative residual {residuals[-1]:.3g} > tol {tol:.3g}); try "
                          "solver='direct', a larger maxiter, or "
                          + ("nullspace='quadratic'" if block == 3 else
                             "the thin-shell options **dem_static.solvers.amg.SHELL"))
    return (y / d)[free], info


def _equilibrated(K, free, block=3):
    """A = D^-1/2 K~ D^-1/2 with K~ = K on the free DOFs and the identity on the fixed ones;
    returns (A in BSR ``block`` x ``block`` when K's size allows, else CSR; d =
    diag(K~)^1/2). One copy of K's values: the rows and columns of held DOFs are zeroed in
    it, not sliced out."""
    K = K.tocsr()
    n = K.shape[0]
    diag = K.diagonal()
    if np.any(diag[free] <= 0):
        raise SolverError("amg: the stiffness matrix has a non-positive diagonal entry on a "
                          "free DOF (a particle with no link?)")
    d = np.sqrt(np.where(free, diag, 1.0))
    rows = np.repeat(np.arange(n, dtype=K.indices.dtype), np.diff(K.indptr))
    cols = K.indices
    data = K.data / d[rows]
    data /= d[cols]
    held = ~(free[rows] & free[cols])
    data[held] = np.where(rows[held] == cols[held], 1.0, 0.0)
    del rows, held
    A = sp.csr_matrix((data, K.indices, K.indptr), shape=K.shape)
    del data
    if not K.has_sorted_indices:
        A.sort_indices()
    if n % block == 0:
        A = A.tobsr(blocksize=(block, block))
    return A, d


def _abs_matvec(A, v, chunks=8):
    """|A| @ v for a CSR or BSR matrix, by chunks of rows (no full copy of |A|)."""
    R = A.blocksize[0] if A.format == "bsr" else 1
    nb = len(A.indptr) - 1
    out = np.empty(A.shape[0])
    step = max(1, -(-nb // chunks))
    for r0 in range(0, nb, step):
        r1 = min(nb, r0 + step)
        a, b = A.indptr[r0], A.indptr[r1]
        ip = A.indptr[r0:r1 + 1] - a
        part = A.__class__((np.abs(A.data[a:b]), A.indices[a:b], ip),
                           shape=((r1 - r0) * R, A.shape[1]))
        out[r0 * R:r1 * R] = part @ v
    return out


def _pcg(A, rhs, M, d, tol, maxiter):
    """Preconditioned CG on A y = rhs, tested on the unscaled residual r = D^1/2 (rhs - A y).

    Converged ("tol") when ||r|| <= tol ||b||; converged at the round-off floor ("round-off")
    when the normwise backward error ||r|| / (|| |K| |x| || + ||b||) is below ROUNDOFF: the
    residual is then at the round-off level of the product K x itself. (On Girkmann, 0.02 m to
    0.005 m and graded, CG settles at 0.54-0.69 eps and stays there.) Every stop is decided on
    the true residual, which then replaces the recursive one.
    Returns (y, relative residuals, "tol" | "round-off" | "" for neither).
    """
    norm_b = np.linalg.norm(d * rhs)
    if norm_b == 0:
        return np.zeros_like(rhs), [0.0], "tol"
    y = np.zeros_like(rhs)
    r = rhs.copy()
    residuals = [1.0]
    z = M @ r
    p = z.copy()
    rz = r @ z
    scale = norm_b                # || |K| |x| || + ||b||, refreshed every 10 iterations
    status = ""
    for k in range(maxiter):
        q = A @ p
        pq = p @ q
        if not pq > 0:            # breakdown: nothing left to gain in this precision
            break
        alpha = rz / pq
        y += alpha * p
        r -= alpha * q
        res = np.linalg.norm(d * r)
        if k % 10 == 9:
            scale = np.linalg.norm(d * (_abs_matvec(A, np.abs(y)))) + norm_b
        if res <= tol * norm_b or res <= ROUNDOFF * scale:
            r = rhs - A @ y
            res = np.linalg.norm(d * r)
            scale = np.linalg.norm(d * (_abs_matvec(A, np.abs(y)))) + norm_b
            status = ("tol" if res <= tol * norm_b else
                      "round-off" if res <= ROUNDOFF * scale else "")
        residuals.append(float(res / norm_b))
        if status:
            return y, residuals, status
        z = M @ r
        rz, rz_old = r @ z, rz
        p = z + (rz / rz_old) * p
    r = rhs - A @ y
    res = np.linalg.norm(d * r)
    scale = np.linalg.norm(d * (_abs_matvec(A, np.abs(y)))) + norm_b
    residuals[-1] = float(res / norm_b)
    status = "tol" if res <= tol * norm_b else "round-off" if res <= ROUNDOFF * scale else ""
    return y, residuals, status

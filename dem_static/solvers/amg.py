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

4. **A lean setup and cycle** (:func:`hierarchy`, :class:`Hierarchy`; docs/solvers.md has
   the measurements): PyAMG's strength, aggregation and tentative prolongator, but the
   prolongator smoothing with a 10-step Lanczos estimate on unit-diagonal levels (PyAMG's
   Arnoldi estimate was 80 % of its setup), CSR levels (BSR stored 1.8x K's nonzeros),
   forward / backward Gauss-Seidel and a cycle without residual norms: 2.8x less CPU than
   ``pyamg.smoothed_aggregation_solver`` on 1e5 particles. The hierarchy is kept in
   ``system.cache`` for further load cases.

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
DEFAULTS = dict(strength=("symmetric", {"theta": 0.1}), smooth=("jacobi", {"omega": 4.0 / 3.0}),
                presmoother=("gauss_seidel", {"sweep": "forward"}),
                postsmoother=("gauss_seidel", {"sweep": "backward"}),
                max_coarse=300, max_levels=20, coarse_solver="splu", lanczos=10)
SHELL = dict(strength=("symmetric", {"theta": 0.1}), max_coarse=300)
SYMMETRIC = ("gauss_seidel", {"sweep": "symmetric"})
DEFAULTS_3D = {**DEFAULTS, "strength": ("symmetric", {"theta": 0.0}), "max_coarse": 600,
               "presmoother": SYMMETRIC, "postsmoother": SYMMETRIC}
THIN = 2.0                             # width below which a 3D model takes SHELL


def run(system, tol=1e-10, maxiter=None, **options):
    """Solve K_ff x_f = b_f by CG preconditioned with smoothed-aggregation AMG.

    The hierarchy (:func:`hierarchy`) is built on the full matrix (3 DOFs per particle in
    2D, 6 in 3D: ``system.block_size``) with the held DOFs replaced by identity rows (so the
    particles' DOF blocks stay whole), equilibrated to a unit diagonal. It is kept in
    ``system.cache`` with the options it was built with: solving the same system again, or a system made from it by
    :meth:`~dem_static.solvers.system.FreeSystem.with_loads` (another load case), reuses
    it (``info["setup_reused"]``).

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
        ("V" or "W"; default "V") and the keys of :data:`DEFAULTS` (see :func:`hierarchy`;
        3D: :data:`DEFAULTS_3D`, with :data:`SHELL` when the model is thin); an unknown key
        is a ValueError.

    Returns
    -------
    x_f : (n_free,)
    info : dict
        iterations, setup_time, solve_time (wall s), setup_cpu, solve_cpu (CPU s),
        operator_complexity, levels, residuals (the
        relative residual of the original system after every iteration), converged ("tol"
        or "round-off"), setup_reused.

    Raises
    ------
    SolverError
        Neither within ``maxiter`` iterations (the message gives the residual reached).
    """
    b, free = system.b, np.asarray(system.free, bool)
    tol = DEFAULT_TOL if tol is None else tol
    maxiter = 1000 if maxiter is None else int(maxiter)
    block = int(getattr(system, "block_size", 3))
    start, cpu = time.perf_counter(), time.process_time()
    key = _options_key(options)
    cached = system.cache.get(NAME)
    reused = cached is not None and cached[0] == key
    if not reused:
        system.cache.pop(NAME, None)            # the old hierarchy is freed before the new
        unknown = sorted(set(options) - set(DEFAULTS) - {"nullspace", "cycle", "accel"})
        if unknown:
            raise ValueError(f"amg: unknown option(s) {unknown}; choose from "
                             f"{sorted(set(DEFAULTS) | {'nullspace', 'cycle'})}")
        defaults = DEFAULTS
        if block == 6:
            defaults = {**DEFAULTS_3D, **(SHELL if width(system.model) < THIN else {})}
        opts = {**defaults, **options}
        nullspace = opts.pop("nullspace", "rigid")
        cycle = opts.pop("cycle", "V")
        if opts.pop("accel", "cg") != "cg":
            raise ValueError("amg: only accel='cg' is supported (our CG, see the module doc)")
        A, d = _equilibrated(system.K, free)
        B = (near_nullspace(system.model, nullspace) if isinstance(nullspace, str)
             else np.asarray(nullspace, float))
        B = np.where(free[:, None], d[:, None] * B, 0.0)     # y = D^1/2 x; held DOFs: none
        ml = hierarchy(A, B, block=block, cycle=cycle, **opts)
        del B
        system.cache[NAME] = (key, A, d, ml)
    _, A, d, ml = system.cache[NAME]
    M = ml
    setup, setup_cpu = time.perf_counter() - start, time.process_time() - cpu

    start, cpu = time.perf_counter(), time.process_time()
    rhs = np.where(free, b / d, 0.0)
    y, residuals, status = _pcg(A, rhs, M, d, tol, maxiter)
    solve_time = time.perf_counter() - start
    info = dict(iterations=len(residuals) - 1, setup_time=setup, solve_time=solve_time,
                setup_cpu=setup_cpu, solve_cpu=time.process_time() - cpu,
                operator_complexity=float(ml.operator_complexity()), levels=len(ml),
                residuals=residuals, converged=status, setup_reused=reused)
    if not (status and np.all(np.isfinite(y))):
        raise SolverError(f"amg: no convergence after {len(residuals) - 1} iterations "
                          f"(relative residual {residuals[-1]:.3g} > tol {tol:.3g}); try "
                          "solver='direct', a larger maxiter, or "
                          + ("nullspace='quadratic'" if block == 3 else
                             "the thin-shell options **dem_static.solvers.amg.SHELL"))
    return (y / d)[free], info


def _options_key(options) -> str:
    """A comparable form of the options (arrays by their bytes) for the cache."""
    return repr(sorted((k, v.tobytes() if isinstance(v, np.ndarray) else v)
                       for k, v in options.items()))


class Hierarchy:
    """Matrices A_0 (fine) ... A_L and prolongators P_0 ... P_L-1 of a smoothed-aggregation
    hierarchy, with Gauss-Seidel smoothing and an exact coarsest solve; ``M @ r`` applies one
    cycle from a zero guess (the preconditioner of :func:`_pcg`: symmetric positive definite
    when the post-smoother is the transpose of the pre-smoother, e.g. forward then
    backward). Written out here rather than pyamg's ``MultilevelSolver.solve`` because that
    computes two residual norms per call (two extra fine-level products per CG iteration)."""

    def __init__(self, A, P, presmoother, postsmoother, coarse_solver="splu", cycle="V"):
        from pyamg.relaxation.relaxation import gauss_seidel
        self.A, self.P = A, P
        self.gauss_seidel = gauss_seidel
        self.pre, self.post = (_smoother(presmoother), _smoother(postsmoother))
        if cycle not in ("V", "W"):
            raise ValueError(f"amg: unknown cycle {cycle!r}; choose 'V' or 'W'")
        self.gamma = 1 if cycle == "V" else 2
        coarse = A[-1]
        if coarse_solver == "splu":
            import scipy.sparse.linalg as spla
            lu = spla.splu(sp.csc_matrix(coarse)) if coarse.shape[0] else None
            self.coarse = (lambda b: lu.solve(b)) if lu else (lambda b: b.copy())
        elif coarse_solver == "pinv":
            inverse = np.linalg.pinv(coarse.toarray())
            self.coarse = lambda b: inverse @ b
        else:
            raise ValueError(f"amg: unknown coarse_solver {coarse_solver!r}; choose 'splu' "
                             "or 'pinv'")
        self.shape = A[0].shape

    def __len__(self):
        return len(self.A)

    def operator_complexity(self) -> float:
        return sum(a.nnz for a in self.A) / max(self.A[0].nnz, 1)

    def __matmul__(self, b):
        return self._cycle(0, np.asarray(b, float))

    def _smooth(self, k, x, b, sweeps):
        for sweep, count in sweeps:
            self.gauss_seidel(self.A[k], x, b, iterations=count, sweep=sweep)

    def _cycle(self, k, b):
        if k == len(self.A) - 1:
            return self.coarse(b)
        A, P = self.A[k], self.P[k]
        x = np.zeros_like(b)
        self._smooth(k, x, b, self.pre)
        for _ in range(self.gamma):
            x += P @ self._cycle(k + 1, P.T @ (b - A @ x))
        self._smooth(k, x, b, self.post)
        return x


def _smoother(spec):
    """((sweep, iterations), ...) of a pyamg-style ("gauss_seidel", {"sweep", "iterations"})
    or None (no smoothing)."""
    if spec is None:
        return ()
    name, opts = spec if isinstance(spec, tuple) else (spec, {})
    if name != "gauss_seidel":
        raise ValueError(f"amg: unknown smoother {name!r}; only 'gauss_seidel' (sweep "
                         "'forward', 'backward' or 'symmetric')")
    return ((opts.get("sweep", "forward"), int(opts.get("iterations", 1))),)


def hierarchy(A, B, strength=DEFAULTS["strength"], smooth=DEFAULTS["smooth"],
              presmoother=DEFAULTS["presmoother"], postsmoother=DEFAULTS["postsmoother"],
              max_coarse=300, max_levels=20, coarse_solver="splu", lanczos=10, cycle="V",
              block=3):
    """Smoothed-aggregation hierarchy (:class:`Hierarchy`) of the CSR matrix ``A`` (unit
    diagonal, DOFs in blocks of ``block`` per particle) with the near-nullspace ``B`` (n x k).

    Per level: the strength of the particle (block) couplings, ``||A_IJ||_F >= theta
    sqrt(||A_II|| ||A_JJ||)`` (pyamg's symmetric strength on the block norms), pyamg's
    standard aggregation and tentative prolongator T (exact on B), one Jacobi step
    P = (I - omega / rho(A) A) T with rho from ``lanczos`` steps of Lanczos (every level has
    a unit diagonal, so D^-1 A = A), the Galerkin product P^T A P, rescaled to a unit
    diagonal by a change of the coarse basis (P D^-1/2); its coarse DOFs come in blocks of
    k. Every matrix is CSR and R is P's transpose view (no copy), so the fine level holds A
    and one copy of K's values. Smoothers: pyamg's Gauss-Seidel (default one forward sweep
    before, one backward after: a symmetric cycle at half the cost of symmetric sweeps on
    both sides; measured in docs/solvers.md).
    """
    import pyamg
    from pyamg.aggregation.aggregate import standard_aggregation
    from pyamg.aggregation.tentative import fit_candidates
    kind, theta = strength if isinstance(strength, tuple) else (strength, {"theta": 0.1})
    smoother, omega = smooth if isinstance(smooth, tuple) else (smooth, {"omega": 4.0 / 3.0})
    if kind != "symmetric" or smoother != "jacobi":
        raise ValueError(f"amg: strength {kind!r} / smooth {smoother!r} are not supported "
                         "(symmetric strength, jacobi smoothing)")
    theta, omega = float(theta.get("theta", 0.1)), float(omega.get("omega", 4.0 / 3.0))
    matrices, prolongators = [A], []
    while A.shape[0] > max_coarse and len(matrices) < max_levels:
        C = pyamg.strength.symmetric_strength_of_connection(_block_norms(A, block), theta)
        aggregates, _ = standard_aggregation(C)
        del C
        if aggregates.shape[1] == 0 or aggregates.shape[1] * B.shape[1] >= A.shape[0]:
            break                                   # no coarsening left
        T, B = fit_candidates(aggregates, B)
        T = T.tocsr()
        AT = A @ T
        AT *= omega / _spectral_radius(A, lanczos)
        P = T - AT
        del T, AT
        P.sort_indices()
        A = _galerkin(A, P)
        diag = A.diagonal()
        s = 1.0 / np.sqrt(np.where(diag > 0, diag, 1.0))
        A.data *= np.repeat(s, np.diff(A.indptr))
        A.data *= s[A.indices]
        P.data *= s[P.indices]
        B = B / s[:, None]
        matrices.append(A)
        prolongators.append(P)
        block = B.shape[1]
    empty = matrices[-1].diagonal() == 0            # coarse DOFs of held DOFs only
    if empty.any():
        matrices[-1] = sp.csr_matrix(matrices[-1] + sp.diags(empty.astype(float)))
    return Hierarchy(matrices, prolongators, presmoother, postsmoother, coarse_solver, cycle)


def _galerkin(A, P, rows_per_chunk=1 << 15):
    """P^T A P (CSR, sorted) by chunks of its rows, (P^T)_c A P: the temporaries are a
    chunk's (the full A P of the fine level is as large as A)."""
    R = P.T.tocsr()
    parts = []
    for r0 in range(0, R.shape[0], rows_per_chunk):
        part = (R[r0:r0 + rows_per_chunk] @ A) @ P
        part.sort_indices()
        parts.append(part)
    del R
    out = sp.vstack(parts, format="csr") if len(parts) > 1 else parts[0]
    out.sort_indices()
    return out


def _block_norms(A, block, chunks=8):
    """The matrix of Frobenius norms of A's block x block blocks (CSR, sorted indices), by
    chunks of rows."""
    n = A.shape[0] // block
    parts = []
    step = max(1, -(-n // chunks)) * block
    for r0 in range(0, A.shape[0], step):
        r1 = min(A.shape[0], r0 + step)
        a, b = A.indptr[r0], A.indptr[r1]
        counts = np.diff(A.indptr[r0:r1 + 1])
        rows = np.repeat(np.arange(r0, r1, dtype=A.indices.dtype) // block, counts)
        cols = A.indices[a:b] // block
        key = rows.astype(np.int64) * n + cols
        new = np.flatnonzero(np.r_[True, key[1:] != key[:-1]])
        sq = np.add.reduceat(A.data[a:b] ** 2, new) if len(new) else np.zeros(0)
        parts.append(sp.csr_matrix((sq, (rows[new], cols[new])), shape=(n, n)))
    S = parts[0]
    for part in parts[1:]:
        S = S + part
    S.sum_duplicates()
    S.data = np.sqrt(S.data)
    return S


def _spectral_radius(A, steps=10, seed=0):
    """The largest eigenvalue of the symmetric A from ``steps`` of Lanczos (seeded start)."""
    v = np.random.default_rng(seed).standard_normal(A.shape[0])
    v /= np.linalg.norm(v)
    v_old, beta_old = np.zeros_like(v), 0.0
    alpha, beta = [], []
    for _ in range(min(steps, A.shape[0])):
        w = A @ v
        a = float(w @ v)
        w -= a * v + beta_old * v_old
        alpha.append(a)
        beta_old = float(np.linalg.norm(w))
        if beta_old <= 1e-12 * abs(a):
            break
        beta.append(beta_old)
        v_old, v = v, w / beta_old
    k = len(alpha)
    off = np.array(beta[:k - 1])
    T = np.diag(alpha) + np.diag(off, 1) + np.diag(off, -1)
    return float(np.linalg.eigvalsh(T)[-1])


def _equilibrated(K, free, chunks=8):
    """A = D^-1/2 K~ D^-1/2 with K~ = K on the free DOFs and the identity on the fixed ones;
    returns (A CSR sharing K's index arrays, d = diag(K~)^1/2). One copy of K's values:
    the rows and columns of held DOFs are zeroed in it, not sliced out; built by chunks of
    rows, so the only temporaries are a chunk's."""
    K = K.tocsr()
    if not K.has_sorted_indices:
        K = K.copy()
        K.sort_indices()
    n = K.shape[0]
    diag = K.diagonal()
    if np.any(diag[free] <= 0):
        raise SolverError("amg: the stiffness matrix has a non-positive diagonal entry on a "
                          "free DOF (a particle with no link?)")
    d = np.sqrt(np.where(free, diag, 1.0))
    inv = 1.0 / d
    data = np.empty_like(K.data)
    step = max(1, -(-n // chunks))
    for r0 in range(0, n, step):
        r1 = min(n, r0 + step)
        a, b = K.indptr[r0], K.indptr[r1]
        rows = np.repeat(np.arange(r0, r1, dtype=K.indices.dtype), np.diff(K.indptr[r0:r1 + 1]))
        cols = K.indices[a:b]
        part = data[a:b]
        np.multiply(K.data[a:b], inv[rows], out=part)
        part *= inv[cols]
        held = ~(free[rows] & free[cols])
        part[held] = rows[held] == cols[held]
    A = sp.csr_matrix((data, K.indices, K.indptr), shape=K.shape)
    A.has_sorted_indices = True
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

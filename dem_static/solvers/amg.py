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
2. **Equilibration.** The hierarchy is built for the unknowns scaled to a unit diagonal
   (y = D^1/2 x); in axisymmetric mode the diagonal spans about four decades (it grows with
   r, and the hoop term grows towards the axis). AMG (strength, smoothers, the span of the
   near-nullspace) does not see this scaling. The fine level applies it on the fly (its
   prolongator is D^-1/2 P, the smoothers are Jacobi-scaled or scaling-invariant), so K is
   not copied, and CG runs on K x = b itself.
3. **A hierarchy that follows the shell.** Strength ``("symmetric", {"theta": 0.1})`` drops the
   weak along-shell couplings of flat cells (a graded shell: 161 iterations at theta 0, 21 at
   0.1), and an exact coarse solve of up to 300 unknowns replaces the coarsest levels, where
   rigid aggregates much longer than the shell is thick represent bending badly.

4. **A lean setup and cycle** (:func:`hierarchy`, :class:`Hierarchy`; docs/solvers.md has
   the measurements): PyAMG's strength, aggregation and tentative prolongator, but the
   prolongator smoothing with a 10-step Lanczos estimate on unit-diagonal levels (PyAMG's
   Arnoldi estimate was 80 % of its setup), CSR levels (BSR stored 1.8x K's nonzeros) and a
   cycle without residual norms: 2.8x less CPU than ``pyamg.smoothed_aggregation_solver``
   on 1e5 particles. The hierarchy is kept in ``system.cache`` for further load cases.
5. **Both cores in the cycle.** scipy's sparse products release the GIL, so those of the
   cycle and of CG run by row blocks on the cores (:mod:`.threads`; ``threads=1`` turns it
   off; the setup's products likewise with ``setup_threads``, default the cores in 2D, by
   chunks of 1/threads the size, so that the temporaries in flight stay those of one thread).
   pyamg's Gauss-Seidel holds the GIL, so
   the 2D default smoother is a Chebyshev polynomial of degree 2 in D^-1 A on [0.3, 1.1] rho
   (:data:`CHEBYSHEV`, products only): 13 iterations against 15 with forward / backward
   Gauss-Seidel on the 1e5 block, 36-38 against 37-39 on Girkmann; ``presmoother=
   ("gauss_seidel", {"sweep": "forward"})``, ``postsmoother=("gauss_seidel", {"sweep":
   "backward"})`` is the former cycle.
6. **A single-precision cycle** (2D default ``precision="single"``): the levels, the
   prolongators and a float32 copy of K's values (on K's index arrays) for the fine-level
   smoothing; CG itself, its products with K, its residuals and stops stay in double. The
   cycle applies to r / 2^e (exact scaling into [0.5, 1): nothing underflows) and CG takes
   the flexible (Polak-Ribiere) beta, since the preconditioner is symmetric only to float32
   round-off. Same iterations and stops on the blocks and Girkmann meshes measured, answers
   equal to 1e-13 (tol stop) or within the round-off-stop spread (Girkmann default: 2.4e-10
   between single and double, 2.1e-10 either against SuperLU); a sparse product costs about
   20 % less (8 bytes a nonzero instead of 12). ``precision="double"`` is the former cycle;
   3D keeps it.
7. **No BLAS in the inner products** (:func:`.threads.dot`): numpy's ``a @ b`` on vectors is
   OpenBLAS's threaded ddot, which beside the product threads took 10-20 ms per call on the
   loaded machine (the whole CG of the Girkmann default 1.9 -> 0.7 s CPU without it).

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

import math
import time

import numpy as np
import scipy.sparse as sp

from ..errors import SolverError
from .system import near_nullspace, width
from .threads import (Blocked, compressed, cores, dot, map_blocks, norm, row_splits, row_view,
                      stack)

NAME = "amg"
ASSEMBLED = True
DEFAULT_TOL = 1e-10
ROUNDOFF = 2 * np.finfo(float).eps     # backward error at which the residual is round-off
CHEBYSHEV = ("chebyshev", {"degree": 2, "lower": 0.3, "upper": 1.1})
DEFAULTS = dict(strength=("symmetric", {"theta": 0.1}), smooth=("jacobi", {"omega": 4.0 / 3.0}),
                presmoother=CHEBYSHEV, postsmoother=CHEBYSHEV,
                max_coarse=300, max_levels=20, coarse_solver="splu", lanczos=10,
                threads=None, setup_threads=None, precision="single")
SHELL = dict(strength=("symmetric", {"theta": 0.1}), max_coarse=300)
SYMMETRIC = ("gauss_seidel", {"sweep": "symmetric"})
DEFAULTS_3D = {**DEFAULTS, "strength": ("symmetric", {"theta": 0.0}), "max_coarse": 600,
               "presmoother": SYMMETRIC, "postsmoother": SYMMETRIC, "precision": "double",
               "setup_threads": 1}
PRECISIONS = {"single": np.float32, "double": np.float64}
THIN = 2.0                             # width below which a 3D model takes SHELL


def run(system, tol=1e-10, maxiter=None, **options):
    """Solve K_ff x_f = b_f by CG preconditioned with smoothed-aggregation AMG.

    The hierarchy (:func:`hierarchy`) is built on the full matrix (3 DOFs per particle in
    2D, 6 in 3D: ``system.block_size``) with the held DOFs replaced by identity rows (so the
    particles' DOF blocks stay whole; when every DOF is free, K itself: no copy), for the
    unknowns scaled to a unit diagonal (y = D^1/2 x, a scaling the fine level applies on the
    fly). It is kept in ``system.cache`` with the options it was built with: solving the
    same system again, or a system made from it by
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
        ("V" or "W"; default "V"), ``threads`` (the threads of the cycle's and CG's sparse
        products; default None: the cores this process may use), ``setup_threads`` (those of
        the setup's; default None, the cores; 3D 1), ``precision`` ("single", the 2D default,
        or "double": the cycle's arithmetic, CG's is double) and the keys of
        :data:`DEFAULTS` (see
        :func:`hierarchy`; 3D: :data:`DEFAULTS_3D`, with :data:`SHELL` when the model is
        thin); an unknown key is a ValueError.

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
        A, s = _fine_level(system.K, free)
        B = (near_nullspace(system.model, nullspace) if isinstance(nullspace, str)
             else np.asarray(nullspace, float))
        B = np.where(free[:, None], B / s[:, None], 0.0)     # y = D^1/2 x; held DOFs: none
        ml = hierarchy(A, B, block=block, cycle=cycle, scale=s, **opts)
        del A, B
        system.cache[NAME] = (key, ml)
    ml = system.cache[NAME][1]
    setup, setup_cpu = time.perf_counter() - start, time.process_time() - cpu

    start, cpu = time.perf_counter(), time.process_time()
    x, residuals, status = _pcg(ml, np.where(free, b, 0.0), tol, maxiter)
    solve_time = time.perf_counter() - start
    info = dict(iterations=len(residuals) - 1, setup_time=setup, solve_time=solve_time,
                setup_cpu=setup_cpu, solve_cpu=time.process_time() - cpu,
                operator_complexity=float(ml.operator_complexity()), levels=len(ml),
                residuals=residuals, converged=status, setup_reused=reused)
    if not (status and np.all(np.isfinite(x))):
        raise SolverError(f"amg: no convergence after {len(residuals) - 1} iterations "
                          f"(relative residual {residuals[-1]:.3g} > tol {tol:.3g}); try "
                          "solver='direct', a larger maxiter, or "
                          + ("nullspace='quadratic'" if block == 3 else
                             "the thin-shell options **dem_static.solvers.amg.SHELL"))
    return x[free], info


def _options_key(options) -> str:
    """A comparable form of the options (arrays by their bytes) for the cache."""
    return repr(sorted((k, v.tobytes() if isinstance(v, np.ndarray) else v)
                       for k, v in options.items()))


class Hierarchy:
    """Matrices A_0 (fine) ... A_L and prolongators P_0 ... P_L-1 of a smoothed-aggregation
    hierarchy, with Chebyshev or Gauss-Seidel smoothing and an exact coarsest solve; ``M @ r``
    applies one cycle from a zero guess (the preconditioner of :func:`_pcg`: symmetric
    positive definite when the post-smoother is the transpose of the pre-smoother: the same
    Chebyshev polynomial, or forward then backward Gauss-Seidel). ``rho`` holds the Lanczos
    estimate of each level but the coarsest (for Chebyshev), ``scale`` the fine level's
    D^-1/2. Written out here rather than pyamg's ``MultilevelSolver.solve`` because that
    computes two residual norms per call (two extra fine-level products per CG iteration).
    The products with A_k, P_k and P_k^T run on ``threads`` threads (:class:`Blocked`);
    Gauss-Seidel (pyamg's, which holds the GIL) on one. The cycle runs in ``dtype``
    (float32: ``ops[0]`` is K's values in float32 on K's index arrays); ``fine`` is A_0 in
    double, for CG."""

    def __init__(self, A, P, presmoother, postsmoother, coarse_solver="splu", cycle="V",
                 threads=1, rho=None, scale=None, dtype=np.float64):
        from pyamg.relaxation.relaxation import gauss_seidel
        self.dtype = np.dtype(dtype)
        self.A, self.P = A, P
        self.fine = Blocked(A[0], threads)       # CG's products: always in double precision
        self.ops = [self.fine if A[0].dtype == self.dtype else
                    Blocked(_cast(A[0], self.dtype), threads)]
        self.ops += [Blocked(_cast(a, self.dtype), threads) for a in A[1:]]
        self.P_ops = [Blocked(_cast(p, self.dtype), threads) for p in P]
        self.threads = threads
        self.gauss_seidel = gauss_seidel
        self.pre, self.post = (_smoother(presmoother), _smoother(postsmoother))
        self.rho = list(rho) if rho is not None else [None] * len(P)
        self.dinv = [None] * len(A)            # the inverse diagonal (the fine level's)
        if scale is not None:
            self.dinv[0] = (np.asarray(scale) ** 2).astype(self.dtype)
        if cycle not in ("V", "W"):
            raise ValueError(f"amg: unknown cycle {cycle!r}; choose 'V' or 'W'")
        self.gamma = 1 if cycle == "V" else 2
        coarse = A[-1]
        dtype = self.dtype            # not self in the closures: no reference cycle, so the
        if coarse_solver == "splu":   # hierarchy is freed as soon as it is dropped
            import scipy.sparse.linalg as spla
            lu = spla.splu(sp.csc_matrix(coarse, dtype=float)) if coarse.shape[0] else None
            self.coarse = ((lambda b: lu.solve(b.astype(float)).astype(dtype)) if lu
                           else (lambda b: b.copy()))
        elif coarse_solver == "pinv":
            inverse = np.linalg.pinv(coarse.toarray().astype(float))
            self.coarse = lambda b: (inverse @ b).astype(dtype)
        else:
            raise ValueError(f"amg: unknown coarse_solver {coarse_solver!r}; choose 'splu' "
                             "or 'pinv'")
        self.shape = A[0].shape

    def __len__(self):
        return len(self.A)

    def operator_complexity(self) -> float:
        return sum(a.nnz for a in self.A) / max(self.A[0].nnz, 1)

    def __matmul__(self, b):
        b = np.asarray(b, float)
        if self.dtype == np.float64:
            return self._cycle(0, b)
        top = float(np.max(np.abs(b))) if b.size else 0.0
        if top == 0 or not np.isfinite(top):
            return self._cycle(0, b.astype(self.dtype)).astype(float)
        scale = math.ldexp(1.0, math.frexp(top)[1])     # the cycle is linear: r / 2^e, exact,
        z = self._cycle(0, (b / scale).astype(self.dtype))  # in [0.5, 1): no underflow in single
        return np.multiply(z, scale, dtype=float)

    def _relax(self, k, spec, x, b, zero):
        """Smooth A_k x = b in place of x (zero: x is 0); returns (x, r = b - A_k x or None
        when the smoother does not have it)."""
        name, opts = spec
        if name == "gauss_seidel":
            for sweep, count in opts:
                self.gauss_seidel(self.ops[k].A, x, b, iterations=count, sweep=sweep)
            return x, None
        return self._chebyshev(k, x, b, zero, *opts)

    def _chebyshev(self, k, x, b, zero, degree, lower, upper):
        """Chebyshev polynomial of ``degree`` in D^-1 A_k on [lower, upper] rho(D^-1 A_k)
        (rho: the Lanczos estimate of the setup): ``degree`` products with A_k, on all
        threads; the residual after a smoothing from zero comes with it."""
        A, dinv = self.ops[k], self.dinv[k]
        hi = upper * self.rho[k]
        lo = lower * hi
        theta, delta = (hi + lo) / 2, (hi - lo) / 2
        sigma = theta / delta
        rho_old = 1.0 / sigma
        r = b.copy() if zero else b - A @ x
        d = r / theta if dinv is None else np.multiply(r, dinv) / theta
        for i in range(degree):
            x += d
            if i == degree - 1 and not zero:
                return x, None
            q = A @ d
            r -= q
            if i == degree - 1:
                return x, r
            rho_new = 1.0 / (2 * sigma - rho_old)
            d *= rho_new * rho_old
            np.multiply(r, 2 * rho_new / delta, out=q)      # q: the work array from here
            if dinv is not None:
                q *= dinv
            d += q
            rho_old = rho_new
        return x, None

    def _cycle(self, k, b):
        if k == len(self.A) - 1:
            return self.coarse(b)
        A, P = self.ops[k], self.P_ops[k]
        x, r = self._relax(k, self.pre, np.zeros_like(b), b, True)
        for g in range(self.gamma):
            if r is None or g:
                r = b - A @ x
            x += P @ self._cycle(k + 1, P.rmatvec(r))
        return self._relax(k, self.post, x, b, False)[0]


def _cast(A, dtype):
    """The CSR matrix ``A`` with its values in ``dtype`` (itself when they are; else new
    values on A's index arrays, no copy of them)."""
    if A.dtype == dtype:
        return A
    out = compressed("csr", A.data.astype(dtype), A.indices, A.indptr, A.shape)
    out.has_sorted_indices = A.has_sorted_indices
    return out


def _smoother(spec):
    """("gauss_seidel", ((sweep, iterations), ...)) of a pyamg-style ("gauss_seidel",
    {"sweep", "iterations"}), ("chebyshev", (degree, lower, upper)) of ("chebyshev",
    {"degree", "lower", "upper"}) (defaults 2, 1/30, 1.1), or ("gauss_seidel", ()) for None
    (no smoothing)."""
    if spec is None:
        return ("gauss_seidel", ())
    name, opts = spec if isinstance(spec, (tuple, list)) else (spec, {})
    if name == "chebyshev":
        return (name, (int(opts.get("degree", 2)), float(opts.get("lower", 1.0 / 30.0)),
                       float(opts.get("upper", 1.1))))
    if name != "gauss_seidel":
        raise ValueError(f"amg: unknown smoother {name!r}; 'gauss_seidel' (sweep "
                         "'forward', 'backward' or 'symmetric') or 'chebyshev'")
    return (name, ((opts.get("sweep", "forward"), int(opts.get("iterations", 1))),))


def hierarchy(A, B, strength=DEFAULTS["strength"], smooth=DEFAULTS["smooth"],
              presmoother=DEFAULTS["presmoother"], postsmoother=DEFAULTS["postsmoother"],
              max_coarse=300, max_levels=20, coarse_solver="splu", lanczos=10, cycle="V",
              block=3, scale=None, threads=None, setup_threads=None, precision="double"):
    """Smoothed-aggregation hierarchy (:class:`Hierarchy`) of the CSR matrix ``A`` (sorted
    indices, DOFs in blocks of ``block`` per particle) with the near-nullspace ``B`` (n x k)
    of the unit-diagonal matrix S A S, S = diag(``scale``) (default: A has a unit diagonal).

    Per level, on the unit-diagonal matrix A~ = S A S: the strength of the particle
    (block) couplings, ``||A~_IJ||_F >= theta sqrt(||A~_II|| ||A~_JJ||)`` (pyamg's
    symmetric strength on the block norms), pyamg's standard aggregation and tentative
    prolongator T (exact on B), one Jacobi step (I - omega / rho(A~) A~) T with rho from
    ``lanczos`` steps of Lanczos, and for A itself the prolongator P = S (I - omega / rho A~) T,
    so that the Galerkin product P^T A P is that of A~; it is rescaled to a unit diagonal
    by a change of the coarse basis (P D^-1/2), so S is the identity from level 1 on; the
    coarse DOFs come in blocks of k. The fine level is A itself (the scaling is applied on
    the fly: Gauss-Seidel does not see it), every matrix is CSR and R is P's transpose view,
    so the fine level holds no copy of A. Smoothers: pyamg's Gauss-Seidel (default one
    forward sweep before, one backward after: a symmetric cycle at half the cost of
    symmetric sweeps on both sides; measured in docs/solvers.md). The products of the cycle
    (and of the Lanczos estimate) run by row blocks on ``threads`` threads (default: the
    cores), the other products of the setup on ``setup_threads`` (default None: the cores;
    the chunks shrink with the threads, so the temporaries in flight do not grow;
    docs/solvers.md). With ``precision="single"`` the levels below the fine one and the
    prolongators are stored in float32 once the next level is built (the setup itself runs
    in double), and the cycle runs in float32 (:class:`Hierarchy`).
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
    threads = cores() if threads is None else max(1, int(threads))
    work = cores() if setup_threads is None else max(1, int(setup_threads))
    s = None if scale is None else np.asarray(scale, float)
    if precision not in PRECISIONS:
        raise ValueError(f"amg: unknown precision {precision!r}; choose from {sorted(PRECISIONS)}")
    dtype = PRECISIONS[precision]
    matrices, prolongators, rhos = [A], [], []
    while A.shape[0] > max_coarse and len(matrices) < max_levels:
        C = pyamg.strength.symmetric_strength_of_connection(
            _block_norms(A, block, s, work), theta)
        aggregates, _ = standard_aggregation(C)
        del C
        if aggregates.shape[1] == 0 or aggregates.shape[1] * B.shape[1] >= A.shape[0]:
            break                                   # no coarsening left
        T, B = fit_candidates(aggregates, B)
        rho = _spectral_radius(Blocked(A, threads), lanczos, scale=s)   # no temporaries
        rhos.append(rho)
        P = _smoothed(A, T.tocsr(), omega / rho, s, work)
        del T
        A = _galerkin(A, P, work)
        diag = A.diagonal()
        d = 1.0 / np.sqrt(np.where(diag > 0, diag, 1.0))
        A.data *= np.repeat(d, np.diff(A.indptr))
        A.data *= d[A.indices]
        P.data *= d[P.indices]
        B = B / d[:, None]
        if len(matrices) > 1:                       # done with in double precision
            matrices[-1] = _cast(matrices[-1], dtype)
        matrices.append(A)
        prolongators.append(_cast(P, dtype))
        del P
        block, s = B.shape[1], None
    empty = matrices[-1].diagonal() == 0            # coarse DOFs of held DOFs only
    if empty.any():
        matrices[-1] = sp.csr_matrix(matrices[-1] + sp.diags(empty.astype(float)))
    return Hierarchy(matrices, prolongators, presmoother, postsmoother, coarse_solver, cycle,
                     threads, rhos, scale, dtype)


def _smoothed(A, T, factor, s, threads, parts=8):
    """P = S T - factor S^2 A S T (S = diag(s), the identity when s is None): the Jacobi-
    smoothed prolongator of S A S, for A; CSR, sorted. By ``parts`` row blocks per thread on
    ``threads`` threads (the temporaries in flight are those of ``parts`` blocks whatever the
    threads). T (CSR) is scaled in place."""
    if s is not None:
        T.data *= np.repeat(s, np.diff(T.indptr))
    w = factor if s is None else factor * s * s

    def part(bounds):
        r0, r1 = bounds
        AT = row_view(A, r0, r1) @ T
        AT.data *= np.repeat(w[r0:r1], np.diff(AT.indptr)) if s is not None else w
        out = row_view(T, r0, r1) - AT
        out.sort_indices()
        return out
    P = stack(map_blocks(part, row_splits(A, parts * threads), threads))
    P.has_sorted_indices = True
    return P


def _galerkin(A, P, threads=1, rows_per_chunk=1 << 14):
    """P^T A P (CSR, sorted) by chunks of its rows, (P^T)_c A P, on ``threads`` threads: the
    temporaries are the chunks' (the full A P of the fine level is as large as A), chunks of
    ``rows_per_chunk`` / ``threads`` rows (those in flight hold as much as one would)."""
    R = P.T.tocsr()
    n = R.shape[0]
    rows_per_chunk = max(1, rows_per_chunk // threads)

    def part(r0):
        out = (row_view(R, r0, min(n, r0 + rows_per_chunk)) @ A) @ P
        out.sort_indices()
        return out
    parts = map_blocks(part, range(0, n, rows_per_chunk), threads)
    del R
    return stack(parts)


def _block_norms(A, block, s=None, threads=1, chunks=8):
    """The matrix of Frobenius norms of the block x block blocks of S A S (S = diag(s), the
    identity when s is None), CSR with sorted indices: G (S A S)^2 G^T, with ^2 the
    entrywise square and G the sum over the rows of a block, by chunks of block rows on
    ``threads`` threads (``chunks`` per thread)."""
    n = A.shape[0] // block
    columns = np.arange(A.shape[1])
    GT = sp.csr_matrix((np.ones(A.shape[1]), (columns, columns // block)),
                       shape=(A.shape[1], n))
    step = max(1, -(-n // (chunks * threads))) * block

    def part(r0):
        r1 = min(A.shape[0], r0 + step)
        view = row_view(A, r0, r1)
        sq = view.data * view.data
        if s is not None:
            sq *= np.repeat(s[r0:r1] ** 2, np.diff(view.indptr))
            sq *= s[view.indices] ** 2
        rows = np.arange(r1 - r0)
        G = sp.csr_matrix((np.ones(len(rows)), (rows // block, rows)),
                          shape=(-(-len(rows) // block), len(rows)))
        return G @ (compressed("csr", sq, view.indices, view.indptr, view.shape) @ GT)
    S = stack(map_blocks(part, range(0, A.shape[0], step), threads))
    S.sort_indices()
    S.data = np.sqrt(S.data)
    return S


def _spectral_radius(A, steps=10, seed=0, scale=None):
    """The largest eigenvalue of the symmetric S A S (S = diag(``scale``), the identity when
    None) from ``steps`` of Lanczos (seeded start)."""
    v = np.random.default_rng(seed).standard_normal(A.shape[0])
    v /= norm(v)
    v_old, beta_old = np.zeros_like(v), 0.0
    alpha, beta = [], []
    for _ in range(min(steps, A.shape[0])):
        w = A @ v if scale is None else scale * (A @ (scale * v))
        a = dot(w, v)
        w -= a * v + beta_old * v_old
        alpha.append(a)
        beta_old = norm(w)
        if beta_old <= 1e-12 * abs(a):
            break
        beta.append(beta_old)
        v_old, v = v, w / beta_old
    k = len(alpha)
    off = np.array(beta[:k - 1])
    T = np.diag(alpha) + np.diag(off, 1) + np.diag(off, -1)
    return float(np.linalg.eigvalsh(T)[-1])


def _fine_level(K, free, chunks=8):
    """The fine matrix K~ (K on the free DOFs, the identity on the held ones: K itself when
    every DOF is free, else one copy of K's values sharing its index arrays, the rows and
    columns of held DOFs zeroed in it, not sliced out, built by chunks of rows) and
    s = diag(K~)^-1/2, the scaling to a unit diagonal (CSR, sorted indices)."""
    K = K.tocsr()
    if not K.has_sorted_indices:
        K = K.copy()
        K.sort_indices()
    n = K.shape[0]
    diag = K.diagonal()
    if np.any(diag[free] <= 0):
        raise SolverError("amg: the stiffness matrix has a non-positive diagonal entry on a "
                          "free DOF (a particle with no link?)")
    s = 1.0 / np.sqrt(np.where(free, diag, 1.0))
    if free.all():
        return K, s
    data = K.data.copy()
    step = max(1, -(-n // chunks))
    for r0 in range(0, n, step):
        r1 = min(n, r0 + step)
        a, b = K.indptr[r0], K.indptr[r1]
        rows = np.repeat(np.arange(r0, r1, dtype=K.indices.dtype), np.diff(K.indptr[r0:r1 + 1]))
        cols = K.indices[a:b]
        held = ~(free[rows] & free[cols])
        data[a:b][held] = rows[held] == cols[held]
    A = sp.csr_matrix((data, K.indices, K.indptr), shape=K.shape)
    A.has_sorted_indices = True
    return A, s


def _abs_matvec(A, v, threads=1, chunks=8):
    """|A| @ v for a CSR matrix, by chunks of rows on ``threads`` threads (no full copy of
    |A|)."""
    out = np.empty(A.shape[0])

    def part(bounds):
        r0, r1 = bounds
        view = row_view(A, r0, r1)
        out[r0:r1] = compressed("csr", np.abs(view.data), view.indices, view.indptr,
                                view.shape) @ v
    map_blocks(part, row_splits(A, max(chunks, threads)), threads)
    return out


def _pcg(M, b, tol, maxiter):
    """CG on A x = b (A = M.A[0], the fine level) preconditioned by the cycle ``M``.

    Converged ("tol") when ||r|| <= tol ||b||; converged at the round-off floor ("round-off")
    when the normwise backward error ||r|| / (|| |A| |x| || + ||b||) is below ROUNDOFF: the
    residual is then at the round-off level of the product A x itself. (On Girkmann, 0.02 m to
    0.005 m and graded, CG settles at 0.54-0.69 eps and stays there.) Every stop is decided on
    the true residual, which then replaces the recursive one. With a single-precision cycle
    (``M.dtype``) the preconditioner is symmetric only to its round-off, and the search
    directions are those of flexible CG (Polak-Ribiere: beta = z_k+1 . (r_k+1 - r_k) / z_k . r_k,
    with r_k+1 - r_k = -alpha q_k: one more dot product).
    Returns (x, relative residuals, "tol" | "round-off" | "" for neither).
    """
    A, K, threads = M.fine, M.A[0], M.threads
    flexible = getattr(M, "dtype", np.float64) != np.float64
    norm_b = norm(b)
    if norm_b == 0:
        return np.zeros_like(b), [0.0], "tol"

    def floor(x):                 # || |K| |x| || + ||b||
        return norm(_abs_matvec(K, np.abs(x), threads)) + norm_b

    x = np.zeros_like(b)
    r = b.copy()
    residuals = [1.0]
    z = M @ r
    p = z.copy()
    rz = dot(r, z)
    scale = norm_b                # refreshed every 10 iterations
    status = ""
    for k in range(maxiter):
        q = A @ p
        pq = dot(p, q)
        if not pq > 0:            # breakdown: nothing left to gain in this precision
            break
        alpha = rz / pq
        x += alpha * p
        r -= alpha * q
        res = norm(r)
        if k % 10 == 9:
            scale = floor(x)
        if res <= tol * norm_b or res <= ROUNDOFF * scale:
            r = b - A @ x
            res = norm(r)
            if res > tol * norm_b:
                scale = floor(x)
            status = ("tol" if res <= tol * norm_b else
                      "round-off" if res <= ROUNDOFF * scale else "")
        residuals.append(float(res / norm_b))
        if status:
            return x, residuals, status
        z = M @ r
        rz, rz_old = dot(r, z), rz
        beta = (-alpha * dot(z, q) if flexible else rz) / rz_old
        p = z + beta * p
    res = norm(b - A @ x)
    residuals[-1] = float(res / norm_b)
    status = ("tol" if res <= tol * norm_b else
              "round-off" if res <= ROUNDOFF * floor(x) else "")
    return x, residuals, status

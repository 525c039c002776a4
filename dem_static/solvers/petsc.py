"""PETSc backend: CG + GAMG with the rigid modes as near-nullspace, or MUMPS Cholesky.

Solves ``system.K x = system.b`` (the free-DOF stiffness K_ff, sparse SPD) with PETSc through
petsc4py, on one rank or distributed over MPI (``mpiexec -n P``). Install: see
:data:`INSTALL` and ``docs/petsc.md`` (``bash .ci/install_petsc`` on Debian 12).

Methods
-------
``method="gamg"`` (default)
    KSPCG + PCGAMG (smoothed aggregation). The near-nullspace (``system.nullspace``, the rigid
    modes on the free DOFs) is orthonormalised and handed to MatSetNearNullSpace. The stop
    is ours (see :func:`run`): the true relative residual ||b - K x|| / ||b|| <= tol, or the
    residual at its round-off floor (normwise backward error below 2 eps), as in
    :mod:`dem_static.amg`.
``method="mumps"``
    KSPPREONLY + PCCHOLESKY with MUMPS as the factor package (sparse direct, distributed).

Layout
------
The free system is not blocked (held DOFs are removed one by one). With ``layout="pad"``
(the default when ``system.free``, the mask of free DOFs over all 3N/6N DOFs, is given) the
held DOFs are put back as identity rows with a zero right-hand side and zero nullspace rows,
so that the matrix is truly blocked (block size ``system.block_size``) and GAMG aggregates
whole particles; ``layout="scalar"`` hands over K_ff as it is with block size 1.

Distribution
------------
Under ``mpiexec -n P`` rank 0 calls :func:`run` with the system and the other ranks call
:func:`serve` (or :func:`run` with ``None``); rank 0's arguments are used everywhere. Two
inputs:

- a :class:`~dem_static.solvers.system.TermSystem` (what :func:`dem_static.solvers.solve`
  passes, 2D and 3D): the energy terms. Rank 0 partitions the particles
  (:mod:`dem_static.solvers.partition`), sends each rank the term rows touching its
  particles, and each rank assembles its own rows of K (:func:`_assemble_rows`): no rank
  holds the whole matrix;
- an assembled system (``K``, ``b``...): the rows are split in contiguous blocks by PETSc's
  ownership ranges and rank 0 sends each rank its CSR rows.

The solution is gathered on rank 0 only (``None`` elsewhere); ``info`` is on every rank.

Expert options go to PETSc's options database (``petsc_options="-ksp_type cg
-pc_gamg_threshold 0.02"`` or a dict), under a private prefix so that solves do not leak
options into each other; they override the defaults of :data:`GAMG_DEFAULTS` (for 6x6
blocks with :data:`GAMG_DEFAULTS_3D`). The matrix is
AIJ with the block size (GAMG in PETSc 3.18 refuses BAIJ); ``-mat_type sbaij`` converts it
for MUMPS.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp

from ..errors import DemStaticError, SolverError
from .partition import PARTITIONS

NAME = "petsc"
ASSEMBLED = True
DISTRIBUTED = True      # solve() hands over the energy terms (TermSystem): rows assembled per rank
DEFAULT_TOL = 1e-10
METHODS = ("gamg", "mumps")
LAYOUTS = ("auto", "pad", "scalar")
ROUNDOFF = 2 * np.finfo(float).eps     # backward error of a residual at round-off
STAGNATION = 1e3 * ROUNDOFF            # ... and of one where CG's true residual stagnates
DEFAULT_PARTITION = "bisection"            # see docs/petsc.md, "Partition"
STALLS = 3                             # true-residual checks (5 iterations apart) without halving
PETSC_DIR = "/usr/lib/petscdir/petsc3.18/x86_64-linux-gnu-real"
INSTALL = ("apt-get install libpetsc-real3.18-dev && pip install numpy 'cython<3' wheel mpi4py "
           f"&& PETSC_DIR={PETSC_DIR} pip install --no-build-isolation petsc4py==3.18.5 "
           "(or: bash .ci/install_petsc; conda: conda install -c conda-forge petsc4py)")
# Measured on the 2D hex block (1e5 particles) and the Girkmann shell (22k particles), to
# the relative residual 1e-8: threshold 0.02 and SOR smoothing halve the iterations on the
# shell against PETSc's threshold 0.01 / Jacobi (54 vs 237) and are as fast on the block.
GAMG_DEFAULTS = {"pc_gamg_type": "agg", "pc_gamg_agg_nsmooths": 1,
                 "pc_gamg_threshold": 0.02, "mg_levels_ksp_type": "chebyshev",
                 "mg_levels_pc_type": "sor"}
# 3D (6x6 blocks): threshold 0. On the random Voronoi box (consistent law, no Lloyd, one
# rank, setup + solve to 1e-8) it took 12.8 against 16.9 CPU s at 1e4 polyhedra and 78
# against 130 at 4e4 (one run each, same load; 1.4x the iterations, a 4x cheaper setup),
# at 1e5 about a third of the default's wall time scaled by the load (docs/petsc.md, "3D").
GAMG_DEFAULTS_3D = {"pc_gamg_threshold": 0.0}

TAG_HEAD, TAG_PIECE = 1501, 1502      # MPI tags: a solve's options, a rank's piece
_counter = [0]


class PetscUnavailable(DemStaticError, ImportError):
    """petsc4py (or mpi4py) cannot be imported; the message names the install commands."""


def petsc():
    """The ``petsc4py.PETSc`` module, or :class:`PetscUnavailable` naming the install."""
    try:
        from mpi4py import MPI  # noqa: F401  (MPI initialised by mpi4py, shared with PETSc)
        from petsc4py import PETSc
    except ImportError as err:
        raise PetscUnavailable(f"solver 'petsc' needs petsc4py and mpi4py ({err}); install: "
                               f"{INSTALL}") from None
    return PETSc


def parse_options(options) -> dict:
    """PETSc options as a dict {name: value-string}, names without the leading '-'.

    Examples
    --------
    >>> parse_options("-ksp_type cg -pc_gamg_threshold 0.02 -ksp_monitor")
    {'ksp_type': 'cg', 'pc_gamg_threshold': '0.02', 'ksp_monitor': ''}
    >>> parse_options({"-ksp_type": "cg", "ksp_max_it": 10})
    {'ksp_type': 'cg', 'ksp_max_it': '10'}
    """
    if options is None:
        return {}
    if isinstance(options, dict):
        return {str(k).lstrip("-"): "" if v is None else str(v) for k, v in options.items()}
    out, key = {}, None
    for tok in str(options).split():
        if tok.startswith("-") and not _is_number(tok):
            key = tok.lstrip("-")
            out[key] = ""
        elif key is None:
            raise ValueError(f"petsc_options: value {tok!r} without an option name")
        else:
            out[key] = tok
            key = None
    return out


def _is_number(tok):
    try:
        float(tok)
        return True
    except ValueError:
        return False


def run(system, tol=None, maxiter=None, method="gamg", layout="auto", petsc_options=None,
        partition=DEFAULT_PARTITION, **options):
    """Solve ``system`` with PETSc; under ``mpiexec -n P`` every rank calls it (or
    :func:`serve`), the system on rank 0 only, and rank 0's arguments are used everywhere.

    Parameters
    ----------
    system : object or None
        Either the assembled system: ``K`` (scipy sparse, n x n, SPD), ``b`` (n,),
        ``nullspace`` (n x k, the rigid modes on the free DOFs), ``block_size`` (3 in 2D, 6 in
        3D), optional ``free`` (mask over all DOFs, for ``layout="pad"``), a
        :class:`~dem_static.solvers.FreeSystem` too; rank 0 sends each rank its rows of K.
        Or a :class:`~dem_static.solvers.system.TermSystem` (the energy terms): the particles
        are partitioned (``partition``), each rank receives the term rows touching its
        particles and assembles its own rows of K (always the padded layout). ``None`` on
        the other ranks.
    tol : float, optional
        True relative residual ||b - K x|| / ||b|| to reach (default :data:`DEFAULT_TOL`).
        CG's recursive residual proposes a stop (and every 10 iterations) and the true
        residual decides: "tol" when it is below tol; "round-off" when its backward error
        ||r|| / (|| |K| |x| || + ||b||) is below 2 eps; "stagnated" when the recursive one
        passed but the true one has not halved over 3 checks 5 iterations apart (CG's
        attainable accuracy: 1e-8 relative on the Girkmann shell), accepted if its backward
        error is below :data:`STAGNATION`. ``-ksp_rtol`` in ``petsc_options`` overrides tol.
        Ignored by ``mumps``.
    maxiter : int, optional
        CG iteration limit (default 1000; ``-ksp_max_it`` overrides).
    method : {"gamg", "mumps"}
    layout : {"auto", "pad", "scalar"}
        See the module doc; ``auto`` is ``pad`` when ``system.free`` is given.
    petsc_options : str or dict, optional
        PETSc options (``-ksp_*``, ``-pc_*``, ``-mat_type baij``...), over the defaults.
    partition : {"bisection", "graph", "tiles"}
        How a TermSystem's particles are split (:func:`dem_static.solvers.partition.partition`).
    **options
        ``raise_on_failure`` (default True): raise RuntimeError when not converged.

    Returns
    -------
    x : ndarray on rank 0, None on the other ranks
        The free DOFs (n_free,) of an assembled system; all DOFs (n,) of a TermSystem (the
        prescribed values at the held DOFs).
    info : dict (on every rank)
        iterations, distribute_time (rank 0: partition, cut and send), assemble_time (the
        slowest rank's assembly of its rows), setup_time (matrix + preconditioner),
        solve_time, gather_time, peak_rss_mb (per rank), residuals (relative residual per
        iteration, recursive), relative_residual and backward_error (true, final),
        converged ("tol", "round-off", "stagnated" or PETSc's reason name, e.g.
        DIVERGED_MAX_IT, CONVERGED_ITS for mumps), reason (its code), method, layout,
        block_size, ranks, options (the PETSc options used), operator_complexity (gamg);
        for a TermSystem also frobenius (||K_ff||_F), norm_b, partition, ghosts (off-rank
        particles in each rank's rows).

    Raises
    ------
    PetscUnavailable
        petsc4py or mpi4py cannot be imported (the message names the install commands).
    RuntimeError
        No convergence within the iteration limit (one line, with the residual reached).
    """
    PETSc = petsc()
    mpi = PETSc.COMM_WORLD.tompi4py()
    head = None
    if mpi.Get_rank() == 0:
        from .system import TermSystem
        raise_on_failure = options.pop("raise_on_failure", True)
        problem = None
        if method not in METHODS:
            problem = f"petsc: unknown method {method!r}; choose one of {list(METHODS)}"
        elif layout not in LAYOUTS:
            problem = f"petsc: unknown layout {layout!r}; choose one of {list(LAYOUTS)}"
        elif partition not in PARTITIONS:
            problem = f"petsc: unknown partition {partition!r}; choose one of {list(PARTITIONS)}"
        elif options:
            problem = f"petsc: unknown options {sorted(options)}"
        head = dict(error=problem, terms=isinstance(system, TermSystem), method=method,
                    layout=layout, partition=partition, petsc_options=petsc_options,
                    raise_on_failure=raise_on_failure,
                    tol=DEFAULT_TOL if tol is None else float(tol),
                    maxiter=1000 if maxiter is None else int(maxiter))
        for p in range(1, mpi.Get_size()):
            mpi.send(head, dest=p, tag=TAG_HEAD)
    else:
        head = _wait(mpi, TAG_HEAD)
    if head.get("stop"):
        raise RuntimeError("petsc.run: the workers were released (petsc.release) already")
    if head["error"]:
        raise (TypeError if "options" in head["error"] else ValueError)(head["error"])
    return _run(PETSc, head, system)


def serve():
    """On ranks > 0: take part in every solve that rank 0 starts (its :func:`run` calls)
    until rank 0 calls :func:`release`; returns the number of solves. The scene runner's
    other ranks do only this (rank 0 meshes, builds, post-processes and writes). Waiting
    is by polling with short sleeps, so that an idle rank leaves its core to rank 0."""
    PETSc = petsc()         # PETSc's initialisation is collective: rank 0 imports it too
    mpi = PETSc.COMM_WORLD.tompi4py()
    count = 0
    while True:
        head = _wait(mpi, TAG_HEAD)
        if head.get("stop"):
            return count
        if not head["error"]:
            try:
                _run(PETSc, head, None)
            except SolverError:
                pass                      # rank 0 raises it and reports
        count += 1


def release():
    """On rank 0: let the ranks in :func:`serve` return (nothing to do on one rank). Under
    ``mpiexec -n P`` every rank must import PETSc (its initialisation is collective): this
    does on rank 0 if no solve did."""
    if world_size() == 1:
        return
    from mpi4py import MPI
    petsc()                 # the ranks in serve() initialised PETSc (collective)
    if MPI.COMM_WORLD.Get_rank() == 0:
        for p in range(1, MPI.COMM_WORLD.Get_size()):
            MPI.COMM_WORLD.send({"stop": True}, dest=p, tag=TAG_HEAD)


def _wait(mpi, tag, pause=0.005):
    """Receive rank 0's message ``tag``, sleeping while none is there (a blocking receive
    spins at 100 % CPU in Open MPI)."""
    while not mpi.Iprobe(source=0, tag=tag):
        time.sleep(pause)
    return mpi.recv(source=0, tag=tag)


def world_size() -> int:
    """MPI ranks of this run from the launcher's environment (1 without mpiexec), without
    initialising MPI."""
    import os
    for key in ("OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_SIZE"):
        if key in os.environ:
            return int(os.environ[key])
    return 1


def _run(PETSc, head, system):
    """The solve on every rank, with rank 0's options ``head``."""
    comm = PETSc.COMM_WORLD
    mpi = comm.tompi4py()
    rank, size = comm.getRank(), comm.getSize()
    method, tol, maxiter = head["method"], head["tol"], head["maxiter"]
    t0 = time.perf_counter()
    extra = {}
    if head["terms"]:
        local, layout_used, N, bs, t_dist, t_asm, extra = _assemble_rows(PETSc, mpi, system,
                                                                         head["partition"])
        prep = extra.pop("prep")
    else:
        if system is not None and hasattr(system, "K_ff"):      # a solvers.FreeSystem
            from types import SimpleNamespace
            system = SimpleNamespace(K=system.K_ff, b=system.b_f, free=system.free,
                                     nullspace=system.nullspace(), block_size=system.block_size)
        prep = _prepare(system, head["layout"]) if rank == 0 else None
        info0 = mpi.bcast(None if prep is None else {k: prep[k] for k in ("N", "bs", "layout")})
        N, bs, layout_used = info0["N"], info0["bs"], info0["layout"]
        probe = PETSc.Vec().createMPI((PETSc.DECIDE, N), bsize=bs, comm=comm)
        ranges = np.asarray(probe.getOwnershipRanges())      # PETSc's split, whole blocks
        probe.destroy()
        local = _scatter_rows(mpi, rank, size, ranges, prep)
        t_dist, t_asm = time.perf_counter() - t0, 0.0
    t0 = time.perf_counter()
    indptr, indices, data, b_loc, B_loc = local
    n_loc = len(indptr) - 1
    A = PETSc.Mat().create(comm=comm)
    A.setSizes(((n_loc, N), (n_loc, N)), bsize=bs)
    A.setType(PETSc.Mat.Type.AIJ)
    A.setPreallocationCSR((indptr, indices, data))
    A.assemble()
    A.setOption(PETSc.Mat.Option.SPD, True)
    A.setOption(PETSc.Mat.Option.SYMMETRIC, True)
    b = A.createVecLeft()
    b.setArray(b_loc)
    x = A.createVecRight()
    x.set(0.0)

    prefix = f"dem{_counter[0]}_"
    _counter[0] += 1
    opts = dict(GAMG_DEFAULTS) if method == "gamg" else {
        "ksp_type": "preonly", "pc_type": "cholesky", "pc_factor_mat_solver_type": "mumps"}
    if method == "gamg":
        opts.update(ksp_type="cg", pc_type="gamg")
        if bs == 6:
            opts.update(GAMG_DEFAULTS_3D)
        if layout_used == "scalar":      # SOR's 3x3 inode kernel meets a zero pivot there
            opts["mg_levels_pc_type"] = "jacobi"
    opts.update(parse_options(head["petsc_options"]))
    if opts.get("mat_type"):             # e.g. sbaij for mumps (GAMG in 3.18 needs AIJ)
        A = A.convert(opts["mat_type"])
    db = PETSc.Options()
    for key, val in opts.items():
        db[prefix + key] = val
    vectors = []
    if method == "gamg" and B_loc.shape[1]:
        for j in range(B_loc.shape[1]):
            v = A.createVecRight()
            v.setArray(B_loc[:, j])
            vectors.append(v)
        A.setNearNullSpace(PETSc.NullSpace().create(constant=False, vectors=vectors, comm=comm))
    ksp = PETSc.KSP().create(comm=comm)
    ksp.setOptionsPrefix(prefix)
    ksp.setOperators(A)
    ksp.setTolerances(rtol=tol, atol=0.0, max_it=maxiter)
    ksp.setFromOptions()
    if ksp.getType() == PETSc.KSP.Type.CG and "ksp_norm_type" not in opts:
        ksp.setNormType(PETSc.KSP.NormType.UNPRECONDITIONED)     # rnorm = ||b - K x||
    norm_b = b.norm()
    # |K| for the round-off scale || |K| |x| || (a second copy of the matrix's values); a
    # TermSystem's solve takes ||K_ff||_F ||x|| instead (no copy: 2 GB at 1e6 2D particles)
    absA = None if head["terms"] else PETSc.Mat().createAIJ(
        ((n_loc, N), (n_loc, N)), bsize=bs, comm=comm, csr=(indptr, indices, np.abs(data)))
    if absA is None:
        absA = extra["frobenius"]
    del local, indptr, indices, data
    residuals = []
    state = dict(status="", next_check=0, best=np.inf, stalls=0)
    xw, rw, work = A.createVecRight(), A.createVecLeft(), A.createVecLeft()

    def converged(ksp_, its, rnorm):
        """CG's recursive residual proposes a stop, the true residual decides (see run)."""
        rtol, atol, _, max_it = ksp_.getTolerances()
        residuals.append(float(rnorm / norm_b) if norm_b > 0 else float(rnorm))
        goal = max(rtol * norm_b, atol)
        if its >= state["next_check"] and (rnorm <= goal or its % 10 == 0 or its >= max_it):
            true, scale = _true_residual(A, absA, b, ksp_.buildSolution(xw), rw, work)
            if true <= goal:
                state["status"] = "tol"
                return PETSc.KSP.ConvergedReason.CONVERGED_RTOL
            if true <= ROUNDOFF * scale:
                state["status"] = "round-off"
                return PETSc.KSP.ConvergedReason.CONVERGED_ATOL
            if rnorm <= goal:        # recursive passed, true did not: CG's attainable accuracy
                state["stalls"] = 0 if true < 0.5 * state["best"] else state["stalls"] + 1
                state["best"] = min(state["best"], true)
                state["next_check"] = its + 5
                if state["stalls"] >= STALLS:
                    state["status"] = "stagnated"
                    return (PETSc.KSP.ConvergedReason.CONVERGED_ATOL
                            if true <= STAGNATION * scale else
                            PETSc.KSP.ConvergedReason.DIVERGED_BREAKDOWN)
        if its >= max_it:
            return PETSc.KSP.ConvergedReason.DIVERGED_MAX_IT
        return PETSc.KSP.ConvergedReason.ITERATING

    if ksp.getType() != PETSc.KSP.Type.PREONLY:
        ksp.setConvergenceTest(converged)
    ksp.setUp()
    comm.barrier()
    t_setup = time.perf_counter() - t0

    t1 = time.perf_counter()
    if norm_b > 0:
        ksp.solve(b, x)
    comm.barrier()
    t_solve = time.perf_counter() - t1

    x.copy(xw)
    true, scale = _true_residual(A, absA, b, xw, rw, work)
    res = true / norm_b if norm_b > 0 else true
    reason = int(ksp.getConvergedReason()) if norm_b > 0 else 2
    names = {v: k for k, v in vars(PETSc.KSP.ConvergedReason).items() if isinstance(v, int)}
    status = state["status"] or names.get(reason, str(reason))
    info = dict(iterations=int(ksp.getIterationNumber()), setup_time=t_setup,
                solve_time=t_solve, distribute_time=t_dist, assemble_time=t_asm,
                residuals=residuals, relative_residual=float(res),
                backward_error=float(true / scale) if scale else 0.0,
                converged=status, reason=reason, norm_b=float(norm_b),
                method=method, layout=layout_used, block_size=bs, ranks=size,
                options={"-" + k: v for k, v in opts.items()}, **extra)
    if method == "gamg":
        info["operator_complexity"] = _complexity(ksp.getPC())
    if method == "mumps":
        info["iterations"] = 1
    t2 = time.perf_counter()
    out = _gather(mpi, rank, x.getArray(), prep)
    info["gather_time"] = time.perf_counter() - t2
    for obj in [ksp, A, b, x, xw, rw, work] + vectors + ([] if head["terms"] else [absA]):
        obj.destroy()
    for key in opts:
        db.delValue(prefix + key)
    info["peak_rss_mb"] = mpi.allgather(peak_rss_mb())
    if head["raise_on_failure"] and reason <= 0:
        raise SolverError(f"petsc {method}: no convergence ({status}) after "
                          f"{info['iterations']} iterations (relative residual {res:.3g} > "
                          f"tol {tol:.3g}); try method='mumps' or a larger maxiter")
    return out, info


def residual_info(info, x, free) -> dict:
    """relative_residual and backward_error ||r|| / (||K_ff||_F ||u_f|| + ||b_f||) (the
    convention of :meth:`dem_static.solvers.FreeSystem.residual_info`) of a TermSystem's
    solve, from its info (true residual, ||b_f||, ||K_ff||_F) and x (all DOFs)."""
    norm_b = info["norm_b"]
    r = info["relative_residual"] * (norm_b if norm_b > 0 else 1.0)
    scale = info["frobenius"] * float(np.linalg.norm(x[free])) + norm_b
    return dict(relative_residual=info["relative_residual"],
                backward_error=float(r / scale) if scale > 0 else 0.0)


def peak_rss_mb() -> float:
    """This process's peak resident memory (MB, Linux ru_maxrss)."""
    import resource
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _assemble_rows(PETSc, mpi, system, how):
    """A TermSystem: rank 0 partitions the particles and sends each rank the term rows
    touching its particles (:func:`dem_static.solvers.partition.pieces`), its loads, the
    held DOFs and values of its local particles and its rows of the orthonormal nullspace;
    each rank assembles its own rows of K (exact: every term row that touches them) in the
    padded layout (held DOFs as identity rows, their columns moved to the right-hand side).
    Returns ((indptr, indices, data, b, B) of the owned rows, "pad", N, bs, distribute time,
    the slowest rank's assembly time, extra info with "prep" for the gather)."""
    from ..assembly import product_hessian, stacked_operator
    from .partition import partition, pieces

    rank, size = mpi.Get_rank(), mpi.Get_size()
    t0 = time.perf_counter()
    prep = None
    if rank == 0:
        ts = system
        bs, n = ts.block_size, len(ts.f_loads)
        lay = partition(ts.n_particles, ts.links, size, how, ts.x)
        dofs = lay.dofs(bs)                               # new index of each original DOF
        B = np.zeros((n, ts.nullspace.shape[1]))
        B[dofs] = np.where(ts.free[:, None], ts.nullspace, 0.0)
        if B.shape[1]:
            B = np.linalg.qr(B)[0]
        starts = bs * lay.starts
        mine = None
        for p, piece in enumerate(pieces(ts.terms, lay, bs)):
            ldofs = (bs * piece.local[:, None] + np.arange(bs)).ravel()
            no = bs * piece.n_owned
            msg = dict(N=n, bs=bs, terms=piece.terms, l2g=lay.new[piece.local], n_owned=piece.n_owned,
                       f=ts.f_loads[ldofs[:no]], free=ts.free[ldofs], x0=ts.x0[ldofs],
                       B=B[starts[p]:starts[p + 1]])
            if p == 0:
                mine = msg
            else:
                mpi.send(msg, dest=p, tag=TAG_PIECE)
            del msg, piece
        del B
        prep = dict(dofs=dofs, free=ts.free, x0=ts.x0, layout="terms")
    else:
        mine = _wait(mpi, TAG_PIECE)
    N, bs = mine["N"], mine["bs"]
    t_dist = time.perf_counter() - t0
    t0 = time.perf_counter()
    n_local = bs * len(mine["l2g"])
    no = bs * mine["n_owned"]
    # only the owned rows (local columns): the halo rows are partial and never formed
    terms = mine.pop("terms")
    K, f_walls = (product_hessian(list(stacked_operator(terms, n_local, True)),
                                  np.arange(mine["n_owned"]), bs) if terms else
                  (sp.csr_matrix((no, n_local)), np.zeros(no)))
    del terms
    free, x0, l2g = mine["free"], mine["x0"], mine["l2g"]
    b_loc = mine["f"] + f_walls - K @ x0
    del f_walls
    row = np.repeat(np.arange(no, dtype=K.indices.dtype), np.diff(K.indptr))
    keep = free[row] & free[K.indices]
    K.data[~keep] = 0.0                           # held rows and columns out (in place)
    frob2 = float(K.data @ K.data)
    held = ~free[:no]
    diag = np.flatnonzero((K.indices == row) & held[row])
    K.data[diag] = 1.0                            # held DOFs: identity rows
    del row, keep
    missing = np.setdiff1d(np.flatnonzero(held), K.indices[diag])
    if missing.size:                              # a held DOF without a diagonal entry
        K = (K + sp.csr_matrix((np.ones(missing.size), (missing, missing)), K.shape)).tocsr()
    K.eliminate_zeros()
    it = PETSc.IntType
    cols = K.indices
    K = sp.csr_matrix(((K.data, (bs * l2g[cols // bs] + cols % bs).astype(it),
                        K.indptr.astype(it))), shape=(no, N))
    del cols
    K.sort_indices()
    b_loc[held] = 0.0
    t_asm = mpi.allreduce(time.perf_counter() - t0, op=_max())
    owned = np.unique(K.indices // bs)
    lo = int(l2g[0]) if mine["n_owned"] else 0
    ghost = int(np.count_nonzero((owned < lo) | (owned >= lo + mine["n_owned"])))
    frob = float(np.sqrt(mpi.allreduce(frob2)))
    extra = dict(prep=prep, frobenius=frob, partition=how, ghosts=mpi.allgather(ghost))
    local = (K.indptr, K.indices, K.data, b_loc, mine["B"])
    return local, "pad", N, bs, t_dist, t_asm, extra


def _max():
    from mpi4py import MPI
    return MPI.MAX


def _true_residual(A, absA, b, x, r, work):
    """(||b - K x||, || |K| |x| || + ||b||), x overwritten by |x|; ``absA`` is |K| or a
    number, ||K||_F (the scale ||K||_F ||x|| + ||b||, an upper bound of the first)."""
    A.mult(x, r)
    r.aypx(-1.0, b)
    if not hasattr(absA, "mult"):
        return r.norm(), absA * x.norm() + b.norm()
    x.abs()
    absA.mult(x, work)
    return r.norm(), work.norm() + b.norm()


def _complexity(pc):
    """Operator complexity sum(nnz(A_l)) / nnz(A_0) of the GAMG hierarchy (nan if hidden)."""
    try:
        levels = pc.getMGLevels()
        nnz = [pc.getMGSmoother(lev).getOperators()[0].getInfo()["nz_used"]
               for lev in range(levels)]
        return float(sum(nnz) / nnz[-1])
    except Exception:  # pragma: no cover - depends on the petsc4py build
        return float("nan")


def _prepare(system, layout):
    """Rank 0: the matrix, right-hand side and orthonormal nullspace in the layout used."""
    import scipy.sparse as sp

    bs = int(getattr(system, "block_size", 1) or 1)
    free = getattr(system, "free", None)
    if layout == "auto":
        layout = "pad" if free is not None else "scalar"
    if layout == "pad" and free is None:
        raise ValueError("petsc: layout='pad' needs system.free (the mask of free DOFs)")
    K = sp.csr_matrix(system.K)
    b = np.asarray(system.b, float)
    B = np.asarray(getattr(system, "nullspace", np.zeros((len(b), 0))), float)
    if layout == "pad":
        free = np.asarray(free, bool)
        N = free.size
        if N % bs:
            raise ValueError(f"petsc: {N} DOFs is not a multiple of block size {bs}")
        idx = np.flatnonzero(free)
        P = sp.csr_matrix((np.ones(idx.size), (idx, np.arange(idx.size))), shape=(N, idx.size))
        K = (P @ K @ P.T + sp.diags((~free).astype(float))).tocsr()
        b = P @ b
        B = P @ B
    else:
        N, bs = K.shape[0], 1
    K.sort_indices()
    if B.shape[1]:
        B = np.linalg.qr(B)[0]           # orthonormal columns (MatNullSpace requires it)
    return dict(K=K, b=b, B=B, N=N, bs=bs, layout=layout,
                free=None if layout != "pad" else free)


def _scatter_rows(mpi, rank, size, ranges, prep):
    """Each rank's CSR rows (local indptr, global indices, data), b rows, nullspace rows."""
    if rank == 0:
        K, b, B = prep["K"], prep["b"], prep["B"]
        parts = []
        for p in range(size):
            lo, hi = int(ranges[p]), int(ranges[p + 1])
            s, e = K.indptr[lo], K.indptr[hi]
            parts.append(((K.indptr[lo:hi + 1] - s).astype(np.int32),
                          K.indices[s:e].astype(np.int32), K.data[s:e], b[lo:hi], B[lo:hi]))
    else:
        parts = None
    return mpi.scatter(parts, root=0) if size > 1 else parts[0]


def _gather(mpi, rank, x_local, prep):
    """The solution on rank 0 (the free DOFs of an assembled system, all DOFs of a
    TermSystem in the original order), None elsewhere."""
    pieces = mpi.gather(np.array(x_local), root=0) if mpi.Get_size() > 1 else [x_local]
    if rank != 0:
        return None
    x = np.concatenate(pieces)
    if prep["layout"] == "terms":
        x = x[prep["dofs"]]
        x[~prep["free"]] = prep["x0"][~prep["free"]]
        return x
    return x[prep["free"]] if prep["layout"] == "pad" else x.copy()

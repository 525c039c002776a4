"""Solver backends behind one small interface, and :func:`solve`.

A backend is one module of this package with ``NAME``, ``DEFAULT_TOL``, ``ASSEMBLED`` and
``run``. An assembled backend (``ASSEMBLED = True``) receives the free-DOF system
(:class:`~dem_static.solvers.system.FreeSystem`) and returns ``(x_free, info)``; a
matrix-free one receives the problem and returns ``(x, info)`` for all DOFs:

- ``direct``: SuperLU (:mod:`.direct`);
- ``pardiso``: MKL PARDISO, SPD mode (:mod:`.pardiso`; optional, ``pip install
  "dem-static[fast]"``);
- ``amg``: smoothed-aggregation AMG as the preconditioner of CG (:mod:`.amg`);
- ``relax``: dynamic relaxation, the seed paper's explicit route (:mod:`.relax`);
- ``petsc``: PETSc through petsc4py, CG + GAMG or MUMPS, on one or more MPI ranks
  (:mod:`.petsc`; optional, docs/petsc.md).

``solver="auto"`` (the default) picks one of them from the predicted cost
(:func:`choose`; the cost model and its constants: :mod:`dem_static.costs`, measured by
``python3 -m verification.bench_auto``, docs/solvers.md). Adding a backend is adding a module and its
name to :data:`BACKENDS`.

2D and 3D models go through the same :func:`solve` and :class:`Solution`: the assembled
backends receive a :class:`FreeSystem` with 3x3 or 6x6 blocks (``block_size``) and the
model's rigid modes (:func:`near_nullspace`); ``relax`` is 2D only.
"""

from __future__ import annotations

import importlib
import time
from dataclasses import dataclass, field

import numpy as np

from ..constraints import check_constrained, check_near_mechanism
from ..costs import predict
from ..limits import check_memory
from .system import FreeSystem, near_nullspace, width

BACKENDS = ("direct", "pardiso", "amg", "relax", "petsc")
__all__ = ["solve", "Solution", "FreeSystem", "near_nullspace", "backend", "choose",
           "predicted_costs", "cost_features", "width", "BACKENDS", "AUTO"]
AUTO = "auto"

# The cost model of choose() (forms and fitted constants): dem_static/costs.py.


@dataclass(eq=False)
class Solution:
    """Displacements u (N, d) in m, rotations theta in rad ((N,) in 2D, (N, 3) in 3D), and
    solver info.

    ``system`` is the solved :class:`FreeSystem` of an assembled backend, with the backend's
    setup (the AMG hierarchy, the SuperLU factors) for further load cases
    (``solve(..., reuse=solution)``); :meth:`release` drops it."""

    u: np.ndarray
    theta: np.ndarray
    info: dict = field(default_factory=dict)
    system: FreeSystem | None = field(default=None, repr=False)

    def release(self) -> None:
        """Drop the stiffness and the solver setup kept for reuse (frees their memory)."""
        self.system = None

    @property
    def vector(self) -> np.ndarray:
        """The DOF vector (3N or 6N,): u_x, u_y, theta (2D) or u_x, u_y, u_z, theta_x,
        theta_y, theta_z (3D) per particle."""
        return np.column_stack([self.u, self.theta]).ravel()


def backend(name: str):
    """The backend module ``name`` (a clear error naming the choices)."""
    if name not in BACKENDS:
        raise ValueError(f"unknown solver {name!r}; choose one of auto, {', '.join(BACKENDS)}")
    return importlib.import_module(f"{__name__}.{name}")


def cost_features(model) -> dict:
    """The features of :func:`dem_static.costs.predict`: dim, N, the width w
    (:func:`width`), the mode and the volumetric law (``"none"`` when nu = 0 everywhere)."""
    out = dict(dim=int(model.dim), N=int(model.n_particles), w=float(width(model)),
               mode=str(model.mode))
    vol = bool(np.any(model.lam != 0))
    out["law"] = getattr(model, "volumetric", "seed") if vol else "none"
    return out


def predicted_costs(model) -> dict:
    """Predicted CPU seconds of each assembled backend on ``model``
    (:func:`dem_static.costs.predict` of :func:`cost_features`).

    >>> from dem_static import Material, build_model
    >>> from dem_static.gallery.lattices import square_lattice
    >>> c = predicted_costs(build_model(square_lattice(20, 20, 0.05), Material(1.0, 0.0)))
    >>> min(c, key=c.get)          # 400 particles: SuperLU
    'direct'
    """
    return predict(cost_features(model))


def choose(model) -> str:
    """The backend ``solver="auto"`` runs: the cheapest predicted of ``direct`` (or
    ``pardiso`` when pypardiso and its MKL library load, which then replaces SuperLU) and ``amg``, among those
    that fit in memory.

    >>> from dem_static import Material, build_model
    >>> from dem_static.gallery.lattices import square_lattice
    >>> choose(build_model(square_lattice(10, 10, 0.1), Material(1.0, 0.25))) in BACKENDS
    True
    """
    from . import pardiso
    cost = predicted_costs(model)
    options = [name for name in ("direct", "pardiso") if _fits(model, name)]
    if options and amg_hard(model):         # the known bad picks of AMG: a factorisation
        return "pardiso" if "pardiso" in options and pardiso.available() else options[0]
    if compact_sheet(model):                # the known bad pick of SuperLU: AMG
        return "amg"
    if "pardiso" in options and cost["pardiso"] < cost["amg"] and pardiso.available():
        if "direct" not in options or cost["pardiso"] < cost["direct"]:
            return "pardiso"
    return "direct" if "direct" in options and cost["direct"] <= cost["amg"] else "amg"


NU_HARD = 0.49      # AMG stalls near incompressibility: nu = 0.4999, 699 CG iterations


def amg_hard(model) -> str | None:
    """Why AMG is a known bad pick on ``model`` (None when it is not): nearly incompressible
    material (nu > :data:`NU_HARD` somewhere; the 2D volumetric term dominates: 699 CG
    iterations at nu = 0.4999 against 12-46 usually) or no flexion stiffness (beta = 0:
    the rotations hold only through the springs' offsets, CG diverged at residual 0.956
    after 909 iterations)."""
    if float(np.max(model.nu, initial=0.0)) > NU_HARD:
        return f"nu = {float(np.max(model.nu)):.6g} > {NU_HARD}"
    if float(getattr(model, "beta", 1.0)) == 0.0:
        return "beta = 0"
    return None


SHEET_COMPACT = 0.75   # 2 w2 / sqrt(N) above it: a compact section (a block, not a shell)


def compact_sheet(model) -> bool:
    """A 3D model one cell thick (the width of :func:`cost_features` below 2: a revolution's
    wedge, a one-layer extrusion) on a compact section: its section's width w2 = 2 N / (the
    free faces off the two flat sides) above :data:`SHEET_COMPACT` sqrt(N) / 2, as a block's
    (about sqrt(N) / 2) and unlike a shell's (its layers). The 3D cost model sees only the
    one-cell thickness and predicts SuperLU cheaper on both; measured on revolved 1 x 1 blocks
    (random, 2815 / 5028 / 11401 cells, w2 / (sqrt(N) / 2) 1.1 - 1.2) AMG took 0.29 / 0.52 /
    1.19 s of CPU against SuperLU's 0.67 / 1.39 / 6.42 s, while on the Girkmann wedges (ratio
    0.3 - 0.4, verification/results/auto_bench.md) SuperLU is the faster."""
    if model.dim != 3 or model.n_particles < 2:
        return False
    if width(model) >= 2.0:
        return False
    sides = 2 * model.n_particles                 # one face on each flat side per cell
    rest = model.n_faces - sides
    if rest <= 0:
        return False
    w2 = 2.0 * model.n_particles / rest
    return bool(w2 > SHEET_COMPACT * np.sqrt(model.n_particles) / 2.0)


AUTO_AMG_MAXITER = 300    # auto's CG budget when a factorisation would fit: then it falls back


def _fits(model, solver) -> bool:
    """True when ``solver`` passes the memory check on ``model``."""
    try:
        check_memory(model.n_particles, model.mode, solver, law=cost_features(model)["law"])
    except MemoryError:
        return False
    return True


class _Stiffness:
    """K as ``K @ r`` from a function (the matrix-free forces: f_int(r) - f_int(0))."""

    def __init__(self, apply):
        self.apply = apply

    def __matmul__(self, r):
        return self.apply(r)


def solve(problem, solver=AUTO, tol=None, maxiter=None, near_mechanism="refuse",
          reuse=None, x0=None, **options) -> Solution:
    """Solve the problem's K u = f.

    Parameters
    ----------
    problem : Problem
        Of a 2D or a 3D model (the same call: the backends get 3x3 or 6x6 blocks).
    solver : {"auto", "direct", "pardiso", "amg", "relax", "petsc"}
        "auto" (default): :func:`choose` (the cheapest predicted assembled backend);
        ``info["solver"]`` says which ran. ``relax`` is 2D only.
    tol : float, optional
        Relative residual of the preconditioned CG (``amg``, default 1e-10) or of the dynamic
        relaxation (``relax``, default 1e-8: its residual floor from round-off is near 1e-10;
        see :func:`dem_static.solvers.relax.run`); ignored by ``direct``.
    maxiter : int, optional
        Iteration limit (``amg``: CG iterations, default 1000; ``relax``: time steps).
    near_mechanism : {"refuse", "warn", "ignore"}
        What to do when the answer is mostly a rigid motion that the conditions barely hold
        (:func:`dem_static.constraints.near_mechanism`; for the matrix-free ``relax`` the
        stiffness is assembled for this check alone).
    reuse : Solution, optional
        A solution of a problem on the same model with the same walls, rollers and
        point-constrained DOFs (other loads or prescribed values: another load case). Its
        stiffness and solver setup are reused: no assembly, no new AMG hierarchy or
        factorisation (``info["setup_reused"]``); the wall loads come from the
        matrix-free forces (:func:`dem_static.forces.internal_forces` at u = 0). A
        solution of another layout is refused (ValueError).
    **options
        Keywords of the backend: ``direct``: of ``scipy.sparse.linalg.splu`` (default
        :data:`.direct.DEFAULTS`); ``amg``: see :func:`.amg.run` (``nullspace``, ``cycle``
        and the keys of :data:`.amg.DEFAULTS`: strength, smooth, smoothers, max_coarse,
        ...; thin 3D shells: ``**amg.SHELL``); ``relax``: see :func:`.relax.run`.

    Returns
    -------
    Solution
        (``None`` on the ranks > 0 of a distributed ``petsc`` solve: the solution is
        gathered on rank 0.) ``info``: relative_residual ||K_ff u_f - b_f|| / ||b_f|| on the free DOFs (b_f =
        f_f - K_fp u_p; the absolute residual when b_f = 0), backward_error
        ||r|| / (||K_ff||_F ||u_f|| + ||b_f||) (its round-off floor is ~1e-16 while that of the
        relative residual is ~1e-16 ||K|| ||u|| / ||b||: 1e-9 on the Girkmann shell),
        iterations, assemble_time, setup_time, solve_time, solver (and CPU seconds
        assemble_cpu, setup_cpu, solve_cpu of the assembled backends).
    """
    model = problem.model
    auto = solver == AUTO
    if auto:
        solver = choose(model)
    module = backend(solver)
    if model.dim == 3 and not module.ASSEMBLED:
        raise ValueError(f"solver {solver!r} is 2D only; a 3D model takes auto, direct, "
                         "pardiso, amg or petsc")
    tol = module.DEFAULT_TOL if tol is None else tol
    check_memory(model.n_particles, model.mode,
                 solver if solver in ("direct", "pardiso") else "amg",
                 law=cost_features(model)["law"])
    check_constrained(problem)
    if getattr(module, "DISTRIBUTED", False):     # petsc: each rank assembles its own rows
        from ..forces import internal_forces
        from .system import TermSystem
        t0 = time.perf_counter()
        system = TermSystem.from_problem(problem)
        t_terms = time.perf_counter() - t0
        x, info = module.run(system, tol=tol, maxiter=maxiter, **options)
        if x is None:                        # ranks > 0 (they usually run petsc.serve())
            return None
        info.update(module.residual_info(info, x, system.free), terms_time=t_terms,
                    assemble_time=t_terms + info["assemble_time"])
        del system
        if near_mechanism != "ignore":       # K r from the forces: nothing assembled here
            f0 = internal_forces(problem, np.zeros(len(x))).ravel()
            stiffness = _Stiffness(lambda r: internal_forces(problem, r).ravel() - f0)
            check_near_mechanism(problem, stiffness, x, problem.loads, near_mechanism)
    elif not module.ASSEMBLED:
        x, info = module.run(problem, tol=tol, maxiter=maxiter, **options)
        info.setdefault("assemble_time", 0.0)
        if near_mechanism != "ignore":       # the same check, with K assembled for it alone
            asm = problem.assemble()
            check_near_mechanism(problem, asm.K, x, asm.f_loads, near_mechanism)
    else:
        start, cpu = time.perf_counter(), time.process_time()
        if reuse is not None:
            system = _load_case(problem, reuse)
            f_loads = problem.loads
        else:
            asm = problem.assemble()
            system = FreeSystem.from_assembled(asm, model)
            system.info["layout"] = layout(problem)
            f_loads = asm.f_loads
            del asm
        assemble_time, assemble_cpu = time.perf_counter() - start, time.process_time() - cpu
        scaled, lam = load_scaled(system)
        guess = None if x0 is None else np.asarray(x0, float) / lam
        x_free, info, solver = _run(module, solver, auto, scaled, guess, tol, maxiter, options)
        xs = scaled.expand(x_free)
        info.update(scaled.residual_info(xs), assemble_time=assemble_time,
                    assemble_cpu=assemble_cpu, load_scale=lam)
        check_near_mechanism(problem, system.K, xs, f_loads / lam, near_mechanism)
        x = _unscaled(xs, lam)
        module = backend(solver)
    info.update(solver=solver, n_dofs=int(x.size))
    d = model.dim
    X = x.reshape(-1, 3 if d == 2 else 6)
    kept = system if module.ASSEMBLED and not getattr(module, "DISTRIBUTED", False) else None
    return Solution(X[:, :d].copy(), (X[:, 2] if d == 2 else X[:, 3:]).copy(), info, kept)


SCALE_RANGE = 2.0 ** 64     # loads beyond 1 / this ... this (N, m): solved on scaled loads


def load_scaled(system):
    """(system, lambda): the system with its loads and prescribed values divided by the
    power of two lambda that brings their size (the largest of |f|, |b| and |K x0| on the
    free DOFs, max-norm) near 1, when it lies outside 1 / :data:`SCALE_RANGE` ...
    :data:`SCALE_RANGE` (else the system itself, lambda = 1). The problem is linear:
    u(f, u_p) = lambda u(f / lambda, u_p / lambda), and a power of two scales exactly; the
    squares in the residual norms and the CG recurrences then stay finite (loads of 1e300) and
    normal (loads of 1e-300). The setup (AMG hierarchy, factors) depends on K alone and is
    shared."""
    free = system.free
    size = max(float(np.max(np.abs(system.f), initial=0.0)),
               float(np.max(np.abs(system.b[free]), initial=0.0)),
               float(np.max(np.abs(system.x0), initial=0.0)))
    if not np.isfinite(size):
        from ..errors import SolverError
        raise SolverError("loads: not finite after assembly (a load or a prescribed value "
                          "too large for double precision); change the units")
    if size == 0 or 1.0 / SCALE_RANGE <= size <= SCALE_RANGE:
        return system, 1.0
    lam = float(2.0 ** np.round(np.log2(size)))
    out = FreeSystem(system.K, system.b / lam, free, system.x0 / lam, system.model,
                     system.f / lam, system.block_size, info=system.info, cache=system.cache)
    return out, lam


def _unscaled(xs, lam):
    """lambda xs (:func:`load_scaled`), refused where the answer leaves double precision."""
    if lam == 1.0:
        return xs
    with np.errstate(over="ignore", under="ignore"):
        x = xs * lam
    from ..errors import SolverError
    big = float(np.max(np.abs(xs))) if xs.size else 0.0
    if not np.all(np.isfinite(x)):
        raise SolverError(f"loads: the answer overflows: displacements of about {big:.3g} x "
                          f"{lam:.3g} (the load scale) exceed double precision; change the "
                          f"units")
    if big > 0 and big * lam < UNDERFLOW:
        raise SolverError(f"loads: the answer underflows: displacements of about {big * lam:.3g} m "
                          f"are below double precision's normal range; the answer is linear "
                          f"in the loads: solve with larger loads and scale the results")
    return x


UNDERFLOW = 1e-290      # |u| below this (m) has lost its digits (normal range ends at 2e-308)


def _run(module, solver, auto, system, guess, tol, maxiter, options):
    """``module.run`` (from the initial ``guess`` for AMG); with ``auto``, a backend that fails
    (AMG that does not converge, a factorisation that runs out of memory or breaks down) is
    followed by the other one when it fits in memory: (x_free, info, solver that ran), info
    with ``fallback`` = {"from", "reason", "seconds"} then."""
    from ..errors import SolverError

    def once(mod, name):
        if guess is not None and name == "amg":
            return _from_guess(mod, system, guess, tol, maxiter, options)
        return mod.run(system, tol=tol, maxiter=maxiter, **options)

    t0 = time.perf_counter()
    if auto and solver == "amg" and maxiter is None and _fits(system.model, "direct"):
        maxiter = AUTO_AMG_MAXITER          # a stall falls back to the factorisation
    try:
        x_free, info = once(module, solver)
        return x_free, info, solver
    except (SolverError, MemoryError) as error:
        other = "direct" if solver == "amg" else "amg"
        reason = " ".join(str(error).split())
        if not auto or options or "singular" in reason or not _fits(system.model, other):
            raise
    spent = time.perf_counter() - t0
    system.cache.clear()                    # the failed backend's setup
    x_free, info = once(backend(other), other)
    info["fallback"] = {"from": solver, "reason": reason, "seconds": spent}
    return x_free, info, other


def _from_guess(module, system, x0, tol, maxiter, options):
    """``module.run`` on the correction of the guess ``x0`` (see :func:`solve`): the same
    stopping residual tol ||b_f||, relative to the correction's right-hand side."""
    free = system.free
    guess = np.where(free, np.asarray(x0, float).ravel(), 0.0)
    b = system.b - system.K @ guess
    norm_b, norm_r = np.linalg.norm(system.b[free]), np.linalg.norm(b[free])
    if not 0 < norm_r < norm_b:                  # exact already, or no better than zero
        x_free, info = module.run(system, tol=tol, maxiter=maxiter, **options)
        return x_free, info
    correction = FreeSystem(system.K, b, free, system.x0, system.model, system.f,
                            system.block_size, cache=system.cache)
    d_free, info = module.run(correction, tol=tol * norm_b / norm_r, maxiter=maxiter, **options)
    scale = norm_r / norm_b                      # residuals relative to b_f, as without x0
    info.update(initial_residual=float(scale),
                residuals=[float(r * scale) for r in info.get("residuals", [])])
    return guess[free] + d_free, info


def layout(problem) -> tuple:
    """What the stiffness depends on besides the model: the faces with a full wall, with a
    roller, and the point-constrained DOFs."""
    if problem.model.dim != 2:
        return None
    walls = problem.walls()
    return (id(problem.model), walls.full.tobytes(), walls.roller.tobytes(),
            problem.fixed_dofs.tobytes())


def _load_case(problem, previous) -> FreeSystem:
    """The system of ``problem`` on the stiffness (and setup) of the solution ``previous``."""
    from ..forces import internal_forces
    system = previous.system if isinstance(previous, Solution) else None
    if system is None:
        raise ValueError("reuse: the solution keeps no system (a matrix-free solver, or "
                         "released); solve without reuse")
    if layout(problem) is None:
        raise ValueError("reuse: load cases on one stiffness are 2D only; solve without reuse")
    if system.info.get("layout") != layout(problem):
        raise ValueError("reuse: the problem's model, walls, rollers or point constraints "
                         "differ from those of the reused solution; solve without reuse")
    model = problem.model
    f_walls = -internal_forces(problem, np.zeros((model.n_particles, 3))).ravel()
    x0 = np.zeros(f_walls.size)
    x0[problem.fixed_dofs] = problem.fixed_values
    case = system.with_loads(problem.loads + f_walls, x0)
    case.info["layout"] = system.info["layout"]
    return case

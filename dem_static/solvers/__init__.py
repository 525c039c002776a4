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
    if "pardiso" in options and cost["pardiso"] < cost["amg"] and pardiso.available():
        if "direct" not in options or cost["pardiso"] < cost["direct"]:
            return "pardiso"
    return "direct" if "direct" in options and cost["direct"] <= cost["amg"] else "amg"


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
    if solver == AUTO:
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
        if x0 is not None and solver == "amg":
            x_free, info = _from_guess(module, system, x0, tol, maxiter, options)
        else:
            x_free, info = module.run(system, tol=tol, maxiter=maxiter, **options)
        x = system.expand(x_free)
        info.update(system.residual_info(x), assemble_time=assemble_time,
                    assemble_cpu=assemble_cpu)
        check_near_mechanism(problem, system.K, x, f_loads, near_mechanism)
    info.update(solver=solver, n_dofs=int(x.size))
    d = model.dim
    X = x.reshape(-1, 3 if d == 2 else 6)
    kept = system if module.ASSEMBLED and not getattr(module, "DISTRIBUTED", False) else None
    return Solution(X[:, :d].copy(), (X[:, 2] if d == 2 else X[:, 3:]).copy(), info, kept)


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

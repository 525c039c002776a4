"""Solver backends behind one small interface, and :func:`solve`.

A backend is one module of this package with ``NAME``, ``DEFAULT_TOL``, ``ASSEMBLED`` and
``run``. An assembled backend (``ASSEMBLED = True``) receives the free-DOF system
(:class:`~dem_static.solvers.system.FreeSystem`) and returns ``(x_free, info)``; a
matrix-free one receives the problem and returns ``(x, info)`` for all DOFs:

- ``direct``: SuperLU (:mod:`.direct`);
- ``amg``: smoothed-aggregation AMG as the preconditioner of CG (:mod:`.amg`);
- ``relax``: dynamic relaxation, the seed paper's explicit route (:mod:`.relax`);
- ``petsc``: PETSc through petsc4py, CG + GAMG or MUMPS, on one or more MPI ranks
  (:mod:`.petsc`; optional, docs/petsc.md).

Adding a backend is adding a module and its name to :data:`BACKENDS`.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass, field

import numpy as np

from ..constraints import check_constrained, check_near_mechanism
from ..limits import check_memory
from .system import FreeSystem, near_nullspace

BACKENDS = ("direct", "amg", "relax", "petsc")
__all__ = ["solve", "Solution", "FreeSystem", "near_nullspace", "backend", "BACKENDS"]


@dataclass(eq=False)
class Solution:
    """Displacements u (N, 2) in m, rotations theta (N,) in rad, and solver info."""

    u: np.ndarray
    theta: np.ndarray
    info: dict = field(default_factory=dict)

    @property
    def vector(self) -> np.ndarray:
        """The DOF vector (3N,): u_x, u_y, theta per particle."""
        return np.column_stack([self.u, self.theta]).ravel()


def backend(name: str):
    """The backend module ``name`` (a clear error naming the choices)."""
    if name not in BACKENDS:
        raise ValueError(f"unknown solver {name!r}; choose one of {', '.join(BACKENDS)}")
    return importlib.import_module(f"{__name__}.{name}")


def solve(problem, solver="direct", tol=None, maxiter=None, near_mechanism="refuse",
          **options) -> Solution:
    """Solve the problem's K u = f.

    Parameters
    ----------
    problem : Problem
    solver : {"direct", "amg", "relax", "petsc"}
    tol : float, optional
        Relative residual of the preconditioned CG (``amg``, default 1e-10) or of the dynamic
        relaxation (``relax``, default 1e-8: its residual floor from round-off is near 1e-10;
        see :func:`dem_static.solvers.relax.run`); ignored by ``direct``.
    maxiter : int, optional
        Iteration limit (``amg``: CG iterations, default 1000; ``relax``: time steps).
    near_mechanism : {"refuse", "warn", "ignore"}
        What to do when the answer is mostly a rigid motion that the conditions barely hold
        (:func:`dem_static.constraints.near_mechanism`; assembled backends only).
    **options
        Keywords of the backend: ``direct``: of ``scipy.sparse.linalg.splu`` (default
        :data:`.direct.DEFAULTS`); ``amg``: see :func:`.amg.run` (``nullspace``, ``cycle``;
        every other keyword goes to ``pyamg.smoothed_aggregation_solver``); ``relax``: see
        :func:`.relax.run`.

    Returns
    -------
    Solution
        ``info``: relative_residual ||K_ff u_f - b_f|| / ||b_f|| on the free DOFs (b_f =
        f_f - K_fp u_p; the absolute residual when b_f = 0), backward_error
        ||r|| / (||K_ff||_F ||u_f|| + ||b_f||) (its round-off floor is ~1e-16 while that of the
        relative residual is ~1e-16 ||K|| ||u|| / ||b||: 1e-9 on the Girkmann shell),
        iterations, assemble_time, setup_time, solve_time, solver.
    """
    module = backend(solver)
    tol = module.DEFAULT_TOL if tol is None else tol
    model = problem.model
    check_memory(model.n_particles, model.mode, "direct" if solver == "direct" else "amg")
    check_constrained(problem)
    if not module.ASSEMBLED:
        x, info = module.run(problem, tol=tol, maxiter=maxiter, **options)
        info.setdefault("assemble_time", 0.0)
    else:
        asm = problem.assemble()
        system = FreeSystem.from_assembled(asm, model)
        x_free, info = module.run(system, tol=tol, maxiter=maxiter, **options)
        x = system.expand(x_free)
        info.update(system.residual_info(x), assemble_time=asm.time)
        check_near_mechanism(problem, asm.K, x, asm.f_loads, near_mechanism)
    info["solver"] = solver
    X = x.reshape(-1, 3)
    return Solution(X[:, :2].copy(), X[:, 2].copy(), info)

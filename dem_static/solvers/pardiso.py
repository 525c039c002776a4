"""Fast direct backend: Intel MKL PARDISO (``pypardiso``) in symmetric positive definite mode.

Optional: ``pip install "dem-static[fast]"`` (or ``pip install pypardiso``; MKL comes as a
wheel from PyPI, x86-64 only). Without it, ``solver="pardiso"`` is a clear
:class:`~dem_static.errors.SolverError` naming the install command, and ``solver="auto"``
(:func:`dem_static.solvers.choose`) never picks it.

K_ff is symmetric positive definite once the rigid modes are held (the energy's Hessian), so
PARDISO's SPD mode (mtype 2) factorises the upper triangle only, with its nested-dissection
ordering (METIS) and a supernodal Cholesky on every core. One refinement step as in
:mod:`.direct`. Measured against SuperLU in docs/solvers.md (``python3 -m
verification.bench_backends``).
"""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp

from ..errors import SolverError
from .direct import check_solution

NAME = "pardiso"
ASSEMBLED = True
DEFAULT_TOL = None
INSTALL = 'pip install "dem-static[fast]" (or: pip install pypardiso)'


def installed() -> bool:
    """True when pypardiso is importable (without loading MKL: a cheap check)."""
    import importlib.util
    try:
        return importlib.util.find_spec("pypardiso") is not None
    except ValueError:                      # a module set to None in sys.modules
        return False


def available() -> bool:
    """True when pypardiso and its MKL library load (pypardiso can be installed while MKL's
    mkl_rt is not found, e.g. in a virtual environment over a system installation)."""
    if not installed():
        return False
    try:
        _solver_class()
    except SolverError:
        return False
    return True


def _solver_class():
    try:
        import pypardiso
        solver = pypardiso.PyPardisoSolver    # importing pypardiso loads mkl_rt
    except (ImportError, OSError) as err:
        raise SolverError(f"solver 'pardiso' needs the optional package pypardiso ({err}); "
                          f"install it with {INSTALL}, or use solver='direct'") from None
    return solver


def run(system, tol=None, maxiter=None, **options):
    """Solve K_ff x = b_f by PARDISO (SPD); ``tol`` and ``maxiter`` are ignored; ``options``:
    ``iparm`` {index: value} for PyPardisoSolver.set_iparm. Returns (x_f, info)."""
    A, b = system.K_ff, system.b_f
    cls = _solver_class()
    start, cpu = time.perf_counter(), time.process_time()
    solver = cls(mtype=2)
    for key, value in dict(options.pop("iparm", {})).items():
        solver.set_iparm(int(key), int(value))
    if options:
        raise ValueError(f"pardiso: unknown option(s) {sorted(options)}; only 'iparm'")
    upper = sp.triu(A, format="csr")
    upper.sort_indices()
    try:
        solver.factorize(upper)
    except Exception as err:                  # pypardiso raises PyPardisoError (non-SPD ...)
        solver.free_memory(everything=True)
        raise SolverError(f"pardiso solver: factorisation failed ({err}): the stiffness matrix "
                          "is singular or not positive definite") from None
    setup, setup_cpu = time.perf_counter() - start, time.process_time() - cpu
    start, cpu = time.perf_counter(), time.process_time()
    try:
        x = solver.solve(upper, b)
        x += solver.solve(upper, b - A @ x)   # one refinement step
    finally:
        solver.free_memory(everything=True)
    solve_time, solve_cpu = time.perf_counter() - start, time.process_time() - cpu
    check_solution(A, b, x, NAME)
    return x, dict(iterations=1, setup_time=setup, solve_time=solve_time,
                   setup_cpu=setup_cpu, solve_cpu=solve_cpu)

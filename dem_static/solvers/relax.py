"""Dynamic relaxation: explicit damped time stepping of the DEM to its static state.

The seed's way (CeaMka3D integrates the equations of motion): M a + C v + f_int(u) = f, with
central differences, lumped masses and damping, run until the residual f - f_int(u) on the
free DOFs is small. It is matrix-free: every step calls :func:`internal_forces` (the law
routines of paper eqs. 3, 13-15, 20), never the assembled K. It is kept as a baseline and a
cross-check of the direct and AMG solvers (``solve(problem, solver="relax")``).

Masses (``mass=``)
    ``"scaled"`` (default): the fictitious diagonal mass m_k = an upper bound of
    sum_l |K_kl| from the energy terms (:func:`stiffness_row_bound`); by Gershgorin
    lambda_max(M^-1 K) <= 1, so the step dt = 2 * safety is stable and every DOF sees the same
    step (Underwood's mass scaling). ``"physical"``: m = rho * integral of w over the cell and
    the rotational inertia rho * integral of w |x - x_i|^2 ~ m A_i / 6 (exact for a square
    cell, 4 % high for a regular hexagon); the step comes from the same Gershgorin bound or
    from a Lanczos estimate of lambda_max.
Damping (``damping=``)
    ``"kinetic"`` (default): undamped steps; at every peak of the kinetic energy the position
    is moved back to the peak (quadratic fit of the last three energies) and the velocities
    are zeroed. ``"viscous"``: C = c M with c = 2 omega_min (critical for the lowest mode),
    omega_min^2 estimated at every step by the Rayleigh quotient d.K d / d.M d of the current
    displacement d (K d from the residuals, Underwood 1983), or a fixed ``damping_coefficient``.

Units: dt in s and c in 1/s with physical masses; dimensionless with scaled masses.
"""

from __future__ import annotations

import math
import sys
import time

import numpy as np

from ..assembly import row_bound
from ..errors import SolverError
from ..forces import internal_forces
from ..laws import energy_terms

NAME = "relax"
ASSEMBLED = False
DEFAULT_TOL = 1e-8

MASSES = ("scaled", "physical")
DAMPINGS = ("kinetic", "viscous")
STEP_ESTIMATES = ("gershgorin", "lanczos")
DEFAULT_MAXITER = 1_000_000
STALL_STEPS = 20_000           # no new best residual in max(this, steps so far): stalled
FALLBACK_DENSITY = 1000.0      # kg/m^3 where the materials give none (scales time only)


def run(problem, tol=1e-8, maxiter=None, *, mass="scaled", damping="kinetic",
        step_estimate="gershgorin", safety=None, dt=None, dt_factor=1.0,
        damping_coefficient=None, density=None, progress=5.0, callback=None,
        divergence_limit=1e6):
    """Dynamic relaxation of ``problem`` to ||f - f_int(u)|| / ||b|| < ``tol`` on the free DOFs.

    Parameters
    ----------
    problem : Problem
    tol : float
        Relative residual on the free DOFs, normalised like the direct solver's: b = f -
        f_int(u_p) with u_p the point constraints and zero elsewhere (the absolute residual
        when b = 0).
    maxiter : int, optional
        Time-step limit (default 1 000 000): a :class:`SolverError` beyond it.
    mass : {"scaled", "physical"}
    damping : {"kinetic", "viscous"}
    step_estimate : {"gershgorin", "lanczos"}
        The highest eigenvalue of M^-1 K: the Gershgorin bound of the stiffness row sums (an
        upper bound: always stable), or ARPACK's Lanczos estimate (tighter, a few tens of
        internal-force evaluations).
    safety : float, optional
        dt = safety * 2 / sqrt(lambda_max); default 0.98 (Gershgorin), 0.9 (Lanczos).
    dt, dt_factor : float, optional
        Force the step (``dt``), or multiply the computed one by ``dt_factor`` (tests).
    damping_coefficient : float, optional
        Fixed c of the viscous damping (1/s, or per step unit with scaled masses); default:
        2 sqrt(Rayleigh quotient) updated every step.
    density : float, array (N,) or dict {region: kg/m^3}, optional
        For physical masses; default the materials' densities (``model.density``). Zero densities
        are replaced by the mean of the positive ones (1000 kg/m^3 if none): the density only
        scales time.
    progress : float or None
        Seconds between progress lines on stderr (None or 0: silent).
    callback : callable, optional
        ``callback(iteration, x, relative_residual)`` after every step with the DOF vector x
        (3N,; do not modify it); a true return value stops the iteration (no error).
    divergence_limit : float
        A relative residual above this is a divergence.

    Returns
    -------
    x : (3N,) the DOF vector
    info : dict
        relative_residual, iterations, setup_time, solve_time, assemble_time (0: no
        assembly), solver="relax", mass, damping, dt, lambda_max, step_estimate, resets (kinetic
        energy peaks), force_evaluations, damping_coefficient (last c, viscous).

    Raises
    ------
    SolverError
        Divergence (non-finite values, growing energy or residual: a step above the stable
        one), no convergence within ``maxiter`` steps (the message gives the residual), or a
        stall: no new lowest residual for as many steps as it took to reach the lowest
        (at least ``STALL_STEPS``), i.e. ``tol`` below the round-off level of the residual.

    Examples
    --------
    >>> from dem_static import Material, Problem, build_model, solve
    >>> from dem_static.gallery.lattices import square_lattice
    >>> p = Problem(build_model(square_lattice(4, 4, 0.25), Material(1.0, 0.25)))
    >>> p.prescribe("bottom", (0.0, 0.0)); p.traction("top", (0.0, 1e-3))
    >>> s = solve(p, "relax", tol=1e-10, progress=None)
    >>> bool(abs(s.u - solve(p).u).max() < 1e-8 * abs(s.u).max())
    True
    """
    _check_choice("mass", mass, MASSES)
    _check_choice("damping", damping, DAMPINGS)
    _check_choice("step_estimate", step_estimate, STEP_ESTIMATES)
    if not (np.isfinite(tol) and tol > 0):
        raise ValueError(f"tol must be a finite number > 0, got {tol!r}")
    maxiter = DEFAULT_MAXITER if maxiter is None else int(maxiter)
    start = time.perf_counter()
    model = problem.model
    N = model.n_particles
    n = 3 * N
    fixed = problem.fixed_dofs
    free = np.ones(n, bool)
    free[fixed] = False
    x = np.zeros(n)
    x[fixed] = problem.fixed_values
    x_p = x.copy()
    loads = problem.loads
    evaluations = [0]
    frozen = _FrozenWalls(problem)

    def residual(y):                    # f - f_int(y) on the free DOFs, 0 on the fixed ones
        evaluations[0] += 1
        r = loads - internal_forces(frozen, y).ravel()
        r[~free] = 0.0
        return r

    b = residual(x_p)
    norm_b = _norm(b)
    scale = norm_b if norm_b > 0 else 1.0

    row = stiffness_row_bound(problem)
    if mass == "scaled":
        m = row.copy()
    else:
        m = physical_masses(model, density)
    m = np.where(free, np.maximum(m, np.finfo(float).tiny), 1.0)
    if np.any(free & (row <= 0)):
        raise SolverError("relax: a free DOF has no stiffness at all (an isolated particle?)")
    if mass == "scaled":                 # lambda_max(M^-1 K) <= max row / m = 1
        lam_gersh = float(np.max(row[free] / m[free])) if free.any() else 0.0
    else:                                # Gershgorin on M^-1/2 K M^-1/2 (unit-consistent)
        s = np.where(free, 1.0 / np.sqrt(m), 0.0)
        lam_gersh = float(np.max((s * stiffness_row_bound(problem, s))[free]))
    if step_estimate == "lanczos" and free.sum() > 2:
        lam = _lanczos_lambda_max(residual, b, x_p, m, free, lam_gersh)
    else:
        lam = lam_gersh
    if safety is None:
        safety = 0.98 if step_estimate == "gershgorin" else 0.9
    dt_stable = 2.0 * safety / math.sqrt(lam) if lam > 0 else 1.0
    h = float(dt) if dt is not None else dt_stable * float(dt_factor)
    setup_time = time.perf_counter() - start

    info = dict(solver="relax", mass=mass, damping=damping, step_estimate=step_estimate,
                dt=h, dt_stable=dt_stable, lambda_max=lam, lambda_max_gershgorin=lam_gersh,
                setup_time=setup_time, assemble_time=0.0)

    start = time.perf_counter()
    inv_m = np.where(free, 1.0 / m, 0.0)
    r = b.copy()
    rel = norm_b / scale
    it = resets = 0
    c = 0.0
    best, best_it = rel, 0
    stopped = False
    last_print = start
    if norm_b > 0 and rel >= tol:
        v = 0.5 * h * inv_m * r                           # v_{1/2} from rest
        ke_prev2 = ke_prev = 0.0
        ke = _kinetic(m, v)
        e_min, e_scale = 0.0, ke                          # energy scale: the first kick
        while True:
            if it >= maxiter:
                raise SolverError(
                    f"relax: no convergence in {maxiter} steps: relative residual {rel:.3g} > "
                    f"tol {tol:.3g} (mass {mass}, damping {damping}, dt {h:.4g}); raise maxiter "
                    "or use solver='direct'")
            x_old = x.copy() if damping == "kinetic" else None
            x += h * v                                    # x_{n+1} = x_n + dt v_{n+1/2}
            r = residual(x)
            it += 1
            rel = _norm(r) / scale
            d = x - x_p
            energy = ke - 0.5 * _dot(d, b + r)       # kinetic + 1/2 d.K d - b.d
            e_min = min(e_min, energy)
            e_scale = max(e_scale, -e_min)
            if not np.isfinite(rel) or rel > divergence_limit or energy > 100.0 * e_scale:
                raise SolverError(
                    f"relax: diverged at step {it} (relative residual {rel:.3g}, energy "
                    f"{energy:.3g}, grown from {e_min:.3g}): the step dt = {h:.4g} is above "
                    f"the stable one ({dt_stable:.4g} from lambda_max {lam:.4g})")
            if callback is not None and callback(it, x, rel):
                stopped = True
                break
            if rel < tol:
                break
            if rel < best:
                best, best_it = rel, it
            elif it - best_it > max(STALL_STEPS, best_it):
                raise SolverError(
                    f"relax: stalled at step {it}: the relative residual has not gone below "
                    f"its best {best:.3g} (step {best_it}) since; tol {tol:.3g} is below the "
                    "round-off level of the residual for this model")
            now = time.perf_counter()
            if progress and now - last_print >= progress:
                print(f"relax: step {it}, relative residual {rel:.3e} (tol {tol:.1e}), "
                      f"{resets} kinetic peaks, {now - start:.1f} s", file=sys.stderr,
                      flush=True)
                last_print = now
            if damping == "viscous":
                if damping_coefficient is not None:
                    c = float(damping_coefficient)
                else:                                     # c = 2 omega_min, Rayleigh quotient
                    dKd, dMd = _dot(d, b - r), _dot(d, m * d * free)
                    c = 2.0 * math.sqrt(dKd / dMd) if dKd > 0 and dMd > 0 else 0.0
                a = 0.5 * c * h
                v = ((1.0 - a) * v + h * inv_m * r) / (1.0 + a)
                ke = _kinetic(m, v)
                continue
            v = v + h * inv_m * r
            ke_prev2, ke_prev, ke = ke_prev, ke, _kinetic(m, v)
            if ke < ke_prev:                              # a kinetic-energy peak: restart
                shift = _peak_offset(ke_prev2, ke_prev, ke)
                v_step = (x - x_old) / h                  # v_{n+1/2}
                x = x - (0.5 - shift) * h * v_step
                r = residual(x)
                v = 0.5 * h * inv_m * r
                ke_prev2 = ke_prev = 0.0
                ke = _kinetic(m, v)
                resets += 1
    solve_time = time.perf_counter() - start
    if progress and solve_time >= progress:
        word = "stopped by the callback after" if stopped else "converged in"
        print(f"relax: {word} {it} steps, relative residual {rel:.3e}, {solve_time:.1f} s",
              file=sys.stderr, flush=True)
    info.update(relative_residual=rel, iterations=it, solve_time=solve_time, resets=resets,
                force_evaluations=evaluations[0], damping_coefficient=c,
                stopped_by_callback=stopped)
    return x, info


def stiffness_row_bound(problem, weights=None) -> np.ndarray:
    """Upper bound (3N,) of the weighted absolute row sums sum_l |K_kl| w_l of the stiffness,
    matrix-free (``weights`` w (3N,), default 1), from the energy terms of the laws
    (:func:`dem_static.assembly.row_bound`). With w = 1/sqrt(m) and m > 0,
    max_k bound_k / sqrt(m_k) bounds lambda_max(M^-1 K) (Gershgorin on M^-1/2 K M^-1/2).
    """
    model = problem.model
    return row_bound(energy_terms(model, problem.walls()), 3 * model.n_particles, weights)


def physical_masses(model, density=None) -> np.ndarray:
    """Lumped masses (3N,): rho * integral of w over the cell on u (kg, per radian in
    axisymmetric mode), and the rotational inertia ~ (that mass) * A_i / 6 on theta (kg m^2).

    ``density``: float, (N,) array or dict {region name: kg/m^3}; default the materials'
    densities (``model.density``). Zeros are replaced by the mean positive density
    (``FALLBACK_DENSITY`` when there is none).

    >>> from dem_static import Material, build_model
    >>> from dem_static.gallery.lattices import square_lattice
    >>> physical_masses(build_model(square_lattice(1, 1, 2.0), Material(1.0, 0.0)), 3.0)
    array([12., 12.,  8.])
    """
    N = model.n_particles
    if density is None:
        rho = np.asarray(model.density, float).copy()
    elif isinstance(density, dict):
        names = model.region_names
        unknown = sorted(set(density) - set(names))
        if unknown:
            raise KeyError(f"unknown region(s) {unknown} in density; the model has {list(names)}")
        table = np.array([float(density.get(name, 0.0)) for name in names])
        rho = table[model.region]
    else:
        rho = np.broadcast_to(np.asarray(density, float), (N,)).copy()
    if np.any(~np.isfinite(rho)) or np.any(rho < 0):
        raise ValueError("density must be finite and >= 0")
    positive = rho > 0
    rho[~positive] = rho[positive].mean() if positive.any() else FALLBACK_DENSITY
    m = rho * model.weight_area
    return np.column_stack([m, m, m * model.A / 6.0]).ravel()


class _FrozenWalls:
    """The problem's model and walls, the walls gathered once (internal_forces asks for them
    on every call)."""

    def __init__(self, problem):
        self.model = problem.model
        self._walls = problem.walls()

    def walls(self):
        return self._walls


def _lanczos_lambda_max(residual, b, x_p, m, free, upper):
    """Largest eigenvalue of M^-1/2 K_ff M^-1/2 by ARPACK, K y = b - r(x_p + y) matrix-free."""
    import scipy.sparse.linalg as spla

    s = 1.0 / np.sqrt(m[free])
    n_free = int(free.sum())
    y = np.zeros(free.size)

    def matvec(z):
        y[free] = s * np.ravel(z)
        return s * (b - residual(x_p + y))[free]

    op = spla.LinearOperator((n_free, n_free), matvec=matvec, dtype=float)
    try:
        val = spla.eigsh(op, k=1, which="LA", tol=1e-3, ncv=min(n_free, 24),
                         maxiter=200, return_eigenvectors=False,
                         v0=np.ones(n_free))[0]
    except spla.ArpackNoConvergence as err:
        val = max(err.eigenvalues) if len(err.eigenvalues) else upper
    return float(min(val * (1.0 + 1e-3), upper))


def _peak_offset(e_a, e_b, e_c):
    """Offset in steps (in [-1/2, 1/2]) from the time of e_b of the vertex of the parabola
    through three kinetic energies at consecutive half steps (e_b the largest)."""
    den = e_a - 2.0 * e_b + e_c
    if den >= 0:
        return 0.0
    return float(np.clip(0.5 * (e_a - e_c) / den, -0.5, 0.5))


def _kinetic(m, v):
    return 0.5 * _dot(v, m * v)


def _dot(a, b):
    """a.b without BLAS: a threaded ddot is ~20x slower on an oversubscribed machine."""
    return float(np.einsum("i,i->", a, b))


def _norm(a):
    return math.sqrt(_dot(a, a))


def _check_choice(name, value, choices):
    if value not in choices:
        raise ValueError(f"unknown {name} {value!r}; choose one of {list(choices)}")

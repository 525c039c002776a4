"""The Lame thick-walled cylinder in axisymmetric mode: scene, solve and the exact answer.

A rectangle a <= r <= b, 0 <= z <= H in (r, z), internal pressure p on r = a, and either
rollers on z = 0 and z = H (u_z = 0: plane strain along the axis, the classical Lame tube)
or free ends (a thin disc: plane stress). Exact u_r(r) = A r + B / r with

    plane strain (rollers):  A = (1+nu)(1-2nu) p a^2 / (E (b^2-a^2)),  B = (1+nu) p a^2 b^2 / (E (b^2-a^2))
    plane stress (free):     A = (1-nu) p a^2 / (E (b^2-a^2)),          B = (1+nu) p a^2 b^2 / (E (b^2-a^2))

and the hoop stress sigma_tt(r) = p a^2/(b^2-a^2) (1 + b^2/r^2) in both. With b/a -> 1 it is
the thin cylindrical shell under pressure (membrane answer u_r = p R^2 / (E h) (1-nu^2)).

    >>> r = lame_run(h=0.05)                                   # doctest: +SKIP
    >>> r["u_error"], r["stress_error"]                        # doctest: +SKIP
"""

from __future__ import annotations

import math
import time

import numpy as np

from dem_static import Material, Problem, build_model, particle_stress, solve
from meshing import (Lattice, RandomSeeding, Refinement, Region, Scene, SizeField, rectangle,
                     tessellate)


def exact(r, a, b, p, E, nu, ends="rollers"):
    """u_r(r) and sigma_tt(r) of the Lame cylinder (see module doc)."""
    k = p * a * a / (b * b - a * a)
    A = k * ((1 + nu) * (1 - 2 * nu) if ends == "rollers" else (1 - nu)) / E
    B = k * (1 + nu) * b * b / E
    r = np.asarray(r, float)
    return A * r + B / r, k * (1 + b * b / r ** 2)


def lame_scene(a=1.0, b=2.0, H=0.2, mesh="lattice", h=0.02, h_near=None, rate=0.1, lloyd=5,
               seed=0):
    """Scene of the tube section; ``mesh`` "lattice" (square), "hex", "random" (uniform,
    Lloyd-relaxed) or "graded" (random, spacing ``h_near`` on r = a growing at ``rate``)."""
    if mesh in ("lattice", "hex"):
        seeding = Lattice("square" if mesh == "lattice" else "hex", h=h)
    elif mesh == "random":
        seeding = RandomSeeding(h=h, lloyd=lloyd, seed=seed)
    elif mesh == "graded":
        f = SizeField(h, (Refinement((a, 0.0), h_near or h / 4, rate, b=(a, H)),))
        seeding = RandomSeeding(h=f, lloyd=lloyd, seed=seed)
    else:
        raise ValueError(f"unknown mesh {mesh!r}")
    return Scene([Region("tube", rectangle(a, 0.0, b, H, tags=("bottom", "outer", "top",
                                                                 "inner")), seeding=seeding)])


def lame_run(a=1.0, b=2.0, H=0.2, p=1.0e6, E=1.0e9, nu=0.3, mesh="lattice", h=0.02,
             h_near=None, rate=0.1, ends="rollers", solver="direct", tol=1e-10, beta=1.0,
             lloyd=5, seed=0, tess=None, **solver_options) -> dict:
    """Mesh, solve and compare with the exact answer.

    Returns errors relative to the exact inner displacement u_r(a) and inner hoop stress:
    ``u_error`` = max_i |u_r,i - u_r(r_i)| / u_r(a), ``stress_error`` = max over the particles
    of the first layer at r = a of |sigma_tt,i - sigma_tt(r_i)| / sigma_tt(a) (Love-Weber /
    hoop stress at the seed), ``uz_error`` = max |u_z| / u_r(a), the times and the solver
    info."""
    t0 = time.perf_counter()
    if tess is None:
        tess = tessellate(lame_scene(a, b, H, mesh, h, h_near, rate, lloyd, seed))
    t_mesh = time.perf_counter() - t0
    t0 = time.perf_counter()
    model = build_model(tess, Material(E, nu), "axisymmetric", beta=beta)
    prob = Problem(model)
    prob.pressure("inner", p)
    if ends == "rollers":
        prob.roller("bottom", 0.0)
        prob.roller("top", 0.0)
    elif ends == "free":
        prob.fix(int(np.argmin(model.x[:, 1])), "uy", 0.0)
    else:
        raise ValueError(f"ends must be 'rollers' or 'free', got {ends!r}")
    t_model = time.perf_counter() - t0
    t0 = time.perf_counter()
    sol = solve(prob, solver=solver, tol=tol, **solver_options)
    t_solve = time.perf_counter() - t0
    t0 = time.perf_counter()
    r = model.x[:, 0]
    u_ex, s_ex = exact(r, a, b, p, E, nu, ends)
    ua, sa = exact(a, a, b, p, E, nu, ends)
    u_err = float(np.max(np.abs(sol.u[:, 0] - u_ex)) / ua)
    sigma = particle_stress(prob, sol)
    inner = np.unique(model.face_cell[prob.faces("inner")])
    s_err = float(np.max(np.abs(sigma[inner, 3] - s_ex[inner])) / sa)
    # mean of the inner layer: the smooth part of the stress error
    s_mean = float(abs(np.mean(sigma[inner, 3] / s_ex[inner]) - 1.0))
    t_post = time.perf_counter() - t0
    return dict(mesh=mesh, h=h, h_near=h_near, nu=nu, ends=ends, solver=solver, tol=tol,
                beta=beta, particles=tess.n_cells, u_error=u_err, stress_error=s_err,
                stress_mean_error=s_mean, uz_error=float(np.max(np.abs(sol.u[:, 1])) / ua),
                residual=sol.info.get("relative_residual"),
                iterations=sol.info.get("iterations"),
                dropped_links=tess.stats.get("dropped_links"),
                times=dict(mesh=t_mesh, assemble=t_model + sol.info["assemble_time"],
                           solve=t_solve - sol.info["assemble_time"], post=t_post,
                           total=t_mesh + t_model + t_solve + t_post),
                _problem=prob, _solution=sol, _tess=tess)

"""Numerical behaviour at the extremes: what works (and how well), what warns, what raises.

    python3 -m verification.extremes [--only poisson,shell,contrast,jitter,axis,memory]
                                     [--out DIR]

Every study returns rows ``dict(extreme, case, behaviour, ...numbers..., message)`` where
``behaviour`` is one of "works" (solved, accuracy measured), "warns", "raises" (a clear error,
quoted) or "SILENT" (a result that should have come with a warning or an error but did
not). Outputs: extremes.csv and extremes.json in ``--out`` (default verification/results).

Studies
  poisson   nu = -0.9 ... 0.4999: condition number of the scaled K_ff (dense, small model),
            smallest eigenvalue, patch-test error (square lattice and Lloyd cells), Lame error
            (volumetric locking), amg iterations.
  shell     thin cylindrical shell, h/R = 1e-2 ... 1e-4: membrane (internal pressure, Lame
            exact) and bending (edge ring load, Q0 / (2 beta^3 D)) answers, direct residual,
            amg iterations.
  contrast  E ratio 10^6 across an interface found by meshing: series and parallel bars
            (exact piecewise-linear answers at nu = 0), amg iterations.
  jitter    square-lattice seeds jittered by 1e-9 ... 1e-3 of the spacing: dropped links,
            shortest face, patch test.
  axis      axisymmetric column of seeds at r = delta h next to the axis (delta = 0.5 ...
            1e-6, and 0): solid cylinder under external pressure, u_r = A r exact.
  memory    dem_static.limits: estimates, and a request too large for this machine.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
import time
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import scipy.sparse as sp

from dem_static import Material, Problem, build_model, particle_stress, solve
from dem_static.gallery.lattices import affine_field, block, irregular_particles, neighbours
from dem_static.gallery.lattices import block_problem as lattice_block
from meshing import Lattice, Region, Scene, rectangle, tessellate

from verification.common import add_out, out_dir


# ------------------------------------------------------------------------------ helpers
def capture(fn, *args, **kwargs):
    """(result, warnings list, error string or None)."""
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        try:
            return fn(*args, **kwargs), [str(x.message) for x in w], None
        except Exception as exc:
            return None, [str(x.message) for x in w], f"{type(exc).__name__}: {exc}"


def scaled_free_matrix(problem):
    """K_ff in the variables (u, h_i theta) (as the amg solver scales it), dense-ready."""
    asm = problem.assemble()
    m = problem.model
    s = np.ones((m.n_particles, 3))
    s[:, 2] = 1.0 / m.cell_size
    s = s.ravel()
    K = sp.diags(s) @ asm.K @ sp.diags(s)
    free = np.ones(K.shape[0], bool)
    free[asm.fixed_dofs] = False
    return K.tocsr()[free][:, free]


def condition(problem):
    """(cond, lambda_min, lambda_max) of the scaled K_ff (dense eigvalsh, small models)."""
    A = scaled_free_matrix(problem).toarray()
    A = 0.5 * (A + A.T)
    ev = np.linalg.eigvalsh(A)
    return float(ev[-1] / ev[0]) if ev[0] > 0 else math.inf, float(ev[0]), float(ev[-1])


def stiffness_spectrum_unconstrained(model):
    """Smallest eigenvalues of the whole K (no BC) relative to the largest: the rigid modes
    must be the only zeros and nothing may be negative (W must be convex)."""
    from dem_static.assembly import assemble_stiffness
    K, _ = assemble_stiffness(model)
    s = np.ones((model.n_particles, 3))
    s[:, 2] = 1.0 / model.cell_size
    s = s.ravel()
    A = (sp.diags(s) @ K @ sp.diags(s)).toarray()
    ev = np.linalg.eigvalsh(0.5 * (A + A.T))
    return ev / ev[-1]


def patch_error(tess, nu, mode="plane_strain", irregular=True, volumetric=None):
    """Uniform strain prescribed by point constraints on the boundary band, the error of the
    other particles against the affine field, relative to max |G x|. ``irregular=True``
    constrains every irregular particle (exact-on-lattice test), False only the free-face
    band (the measured consistency error on irregular cells)."""
    m = build_model(tess, Material(1.0e9, nu), mode,
                    **({} if volumetric is None else dict(volumetric=volumetric)))
    G = (np.array([[3e-3, 0.0], [0.0, -2e-3]]) if mode == "axisymmetric"
         else np.array([[3e-3, 1e-3], [-5e-4, -2e-3]]))
    U, theta = affine_field(m, G)
    # as tests/test_dem_patch.py: the particles whose volumetric sum is not exact (free face,
    # or a face centroid off the line of centres) and their neighbours are constrained
    fixed = neighbours(m, irregular_particles(m) if irregular else m.face_cell)
    p = Problem(m)
    p.fix(fixed, "ux", U[fixed, 0])
    p.fix(fixed, "uy", U[fixed, 1])
    p.fix(fixed, "theta", theta)
    s = solve(p)
    free = np.setdiff1d(np.arange(m.n_particles), fixed)
    err = np.abs(s.u[free] - U[free]).max() / np.abs(U).max()
    return float(err), int(len(free)), s.info["relative_residual"]


def block_problem(tess, nu, E=1.0e9):
    return lattice_block(tess, nu=nu, E=E, traction=(0.0, -1.0e6))


def raw_direct(problem):
    """The direct solution without solve()'s residual check (SuperLU, the same elimination
    of the point constraints): what the check throws away when it raises. (N, 2) u."""
    import scipy.sparse.linalg as spla
    asm = problem.assemble()
    K, b, free, x = asm.free_system()
    Kff = asm.K.tocsr()[free][:, free].tocsc()
    x[free] = spla.splu(Kff).solve(b[free])
    r = Kff @ x[free] - b[free]
    backward = np.linalg.norm(r, np.inf) / (spla.norm(Kff, np.inf) * np.linalg.norm(x[free], np.inf)
                                            + np.linalg.norm(b[free], np.inf))
    return x.reshape(-1, 3)[:, :2], float(np.linalg.norm(r) / np.linalg.norm(b[free])), float(backward)


def amg_iterations(problem, tol=1e-8, maxiter=500):
    sol, w, err = capture(solve, problem, solver="amg", tol=tol, maxiter=maxiter)
    if err:
        return None, err
    return sol.info["iterations"], None


# ------------------------------------------------------------------------------ studies
POISSON = (-0.9, -0.5, 0.0, 0.3, 0.45, 0.49, 0.499, 0.4999)


def poisson_study(nus=POISSON, quick=False):
    from verification.lame import lame_run
    rows = []
    small = block("random", 0.1, lloyd=5)                  # ~115 particles, Lloyd cells
    lat = block("square", 0.1)
    med = block("random", 0.025, lloyd=5)                  # ~1900 particles
    med_patch = block("random", 0.05, lloyd=5)
    for nu in nus:
        row = dict(extreme="poisson", case=f"nu={nu}", nu=nu)
        mat, w, err = capture(Material, 1.0e9, nu)
        if err:
            rows.append(dict(row, behaviour="raises", message=err))
            continue
        p, w_model, _ = capture(block_problem, small, nu)
        _, w_lloyd, _ = capture(block_problem, med_patch, nu)
        w = w + w_model + w_lloyd
        row["cond"], row["lambda_min"], row["lambda_max"] = condition(p)
        ev = stiffness_spectrum_unconstrained(p.model)
        row["K_min_eig_rel"] = float(ev[0])
        row["K_zero_modes"] = int(np.sum(np.abs(ev) < 1e-10))
        row["patch_lattice"] = patch_error(lat, nu)[0]
        row["patch_random"] = patch_error(med_patch, nu, irregular=False)[0]
        for mesh in ("lattice", "random"):
            r, w2, e2 = capture(lame_run, mesh=mesh, h=0.02, nu=nu)
            row[f"lame_{mesh}_u"] = None if e2 else r["u_error"]
            row[f"lame_{mesh}_stress"] = None if e2 else r["stress_mean_error"]
        it, e3 = amg_iterations(block_problem(med, nu))
        row["amg_iterations"] = it
        row["amg_message"] = e3 or ""
        warned = bool(w)
        row["behaviour"] = "warns" if warned else "works"
        row["message"] = "; ".join(w) or ""
        rows.append(row)
    # nu = 0.5 and beyond: Material must refuse
    for nu in (0.5, -1.0):
        _, _, err = capture(Material, 1.0e9, nu)
        rows.append(dict(extreme="poisson", case=f"nu={nu}", nu=nu,
                         behaviour="raises" if err else "SILENT", message=err or ""))
    return rows


def _shell_tess(R, h, L, layers):
    """Square lattice, ``layers`` across the wall R-h/2 .. R+h/2, length L."""
    s = h / layers
    scene = Scene([Region("tube", rectangle(R - h / 2, 0.0, R + h / 2, L,
                                            tags=("bottom", "outer", "top", "inner")),
                          seeding=Lattice("square", h=s))])
    return tessellate(scene)


def shell_study(ratios=(1e-2, 3e-3, 1e-3, 3e-4, 1e-4, 1e-5, 1e-6), layers_membrane=4,
                layers_bending=8, bending_min=1e-4,
                beta=1.0, amg=True):
    from verification.lame import lame_run
    rows = []
    R, E = 1.0, 1.0e9
    for hr in ratios:
        h = hr * R
        # membrane: Lame tube with b/a -> 1 (exact), plane strain along z, nu = 0.3
        tess = _shell_tess(R, h, 4 * h, layers_membrane)
        r, w, err = capture(lame_run, a=R - h / 2, b=R + h / 2, H=4 * h, tess=tess, nu=0.3,
                            E=E, p=1.0e3)
        row = dict(extreme="thin shell", case=f"membrane h/R={hr:g}", h_over_R=hr,
                   particles=tess.n_cells)
        if err:
            prob = Problem(build_model(tess, Material(E, 0.3), "axisymmetric"))
            prob.pressure("inner", 1.0e3)
            prob.roller("bottom", 0.0)
            prob.roller("top", 0.0)
            from verification.lame import exact
            u, res, bw = raw_direct(prob)
            rr = prob.model.x[:, 0]
            ue = exact(rr, R - h / 2, R + h / 2, 1.0e3, E, 0.3)[0]
            rows.append(dict(row, behaviour="raises", message=err,
                             raw_direct_error=float(np.max(np.abs(u[:, 0] - ue)) / ue.max()),
                             raw_residual=res, raw_backward_error=bw))
        else:
            cond = condition(r["_problem"])[0] if tess.n_cells <= 400 else None
            membrane = 1.0e3 * R * R / (E * h) * (1 - 0.3 ** 2)
            ur_mid = np.interp(R, r["_problem"].model.x[:, 0], r["_solution"].u[:, 0])
            rows.append(dict(row, behaviour="works", message="; ".join(w),
                             error=r["u_error"], residual=r["residual"], cond=cond,
                             membrane_formula_error=float(ur_mid / membrane - 1.0)))
        # bending: semi-infinite cylinder, radial edge load Q0 at z = 0, nu = 0
        if hr < bending_min:
            continue
        bl = 3.0 ** 0.25 / math.sqrt(R * h)            # beta^4 = 3 (1 - nu^2) / (R h)^2
        L = 6.0 / bl
        tess = _shell_tess(R, h, L, layers_bending)
        m = build_model(tess, Material(E, 0.0), "axisymmetric", beta=beta)
        p = Problem(m)
        Q0 = 1.0                                      # N per m of circumference
        p.traction("bottom", (Q0 / h, 0.0))
        p.roller("top", 0.0)
        D = E * h ** 3 / 12.0
        row = dict(extreme="thin shell", case=f"bending h/R={hr:g}", h_over_R=hr,
                   particles=tess.n_cells)
        sol, w, err = capture(solve, p)
        if err:
            rows.append(dict(row, behaviour="raises", message=err))
            continue
        z = m.x[:, 1]
        first = np.isclose(z, z.min())
        w_dem = float(np.mean(sol.u[first, 0]))
        z0 = float(z.min())
        w_exact = Q0 / (2 * bl ** 3 * D) * math.exp(-bl * z0) * math.cos(bl * z0) * R / R
        rows.append(dict(row, behaviour="works", message="; ".join(w),
                         error=w_dem / w_exact - 1.0, residual=sol.info["relative_residual"],
                         note=f"{layers_bending} layers, L = 6/beta, Q0/(2 beta^3 D) at z = "
                              f"{z0:.3g}"))
        if amg:
            it, e3 = amg_iterations(p, tol=1e-8, maxiter=150)
            rows[-1].update(amg_iterations=it, amg_message=e3 or "")
    return rows


def _two_region_scene(layout, h, lattice=True):
    from meshing import RandomSeeding
    seed = (lambda: Lattice("square", h=h)) if lattice else (lambda: RandomSeeding(h=h, lloyd=5))
    if layout == "series":      # soft x < 0.5 | stiff x > 0.5, loaded along x
        a = rectangle(0, 0, 0.5, 0.5, tags=("bottom", "mid", "top", "left"))
        b = rectangle(0.5, 0, 1.0, 0.5, tags=("bottom", "right", "top", "mid"))
    else:                       # soft y < 0.25 | stiff y > 0.25, loaded along x
        a = rectangle(0, 0, 1.0, 0.25, tags=("bottom", "right", "mid", "left"))
        b = rectangle(0, 0.25, 1.0, 0.5, tags=("mid", "right", "top", "left"))
    return Scene([Region("soft", a, seeding=seed()), Region("stiff", b, seeding=seed())])


def contrast_study(ratios=(1.0, 1e3, 1e6, 1e8, 1e10), hs=(0.1, 0.05)):
    rows = []
    for layout, lattice, h in [(lo, la, h) for lo in ("series", "parallel")
                               for la in (True, False) for h in hs]:
        if True:
            tess = tessellate(_two_region_scene(layout, h, lattice))
            n_iface = int(np.sum(tess.link_tag >= 0))
            for ratio in ratios:
                E1, E2 = 1.0e6, 1.0e6 * ratio
                mats = {"soft": Material(E1, 0.0), "stiff": Material(E2, 0.0)}
                m, w_model, _ = capture(build_model, tess, mats, "plane_stress")
                p = Problem(m)
                sigma = 1.0e3
                p.roller("left", 0.0)
                if layout == "series":
                    p.traction("right", (sigma, 0.0))
                else:           # the uniform-strain tractions E_k eps (no end effect)
                    eps = sigma * 0.5 / (E1 * 0.25 + E2 * 0.25)
                    p.traction("right", lambda c: np.stack(
                        [np.where(c[:, 1] < 0.25, E1, E2) * eps, 0 * c[:, 0]], 1))
                p.fix(int(np.argmin(np.hypot(*(m.x - [0.5, 0.25]).T))), "uy")
                row = dict(extreme="stiffness contrast", case=f"{layout} "
                           f"{'lattice' if lattice else 'Lloyd'} h={h} E2/E1={ratio:g}",
                           contrast=ratio, particles=tess.n_cells, interface_links=n_iface)
                sol, w, err = capture(solve, p)
                x = m.x[:, 0]
                if err:
                    u, res, bw = raw_direct(p)
                    ex = (np.where(x < 0.5, sigma * x / E1, sigma * (0.5 / E1 + (x - 0.5) / E2))
                          if layout == "series" else eps * x)
                    rows.append(dict(row, behaviour="raises", message=err,
                                     raw_direct_error=float(np.max(np.abs(u[:, 0] - ex))
                                                            / np.abs(ex).max()),
                                     raw_residual=res, raw_backward_error=bw))
                    continue
                if layout == "series":
                    exact = np.where(x < 0.5, sigma * x / E1,
                                     sigma * (0.5 / E1 + (x - 0.5) / E2))
                    # error relative to the displacement of each material's part
                    err_u = float(np.max(np.abs(sol.u[:, 0] - exact)) / np.abs(exact).max())
                    stiff = m.region == 1
                    du = sol.u[stiff, 0] - sigma * 0.5 / E1
                    ex_s = exact[stiff] - sigma * 0.5 / E1
                    err_stiff = float(np.max(np.abs(du - ex_s)) / np.abs(ex_s).max())
                else:
                    exact = eps * x
                    err_u = float(np.max(np.abs(sol.u[:, 0] - exact)) / np.abs(exact).max())
                    err_stiff = None
                it, e3 = amg_iterations(p, tol=1e-8, maxiter=500)
                cond = condition(p)[0] if tess.n_cells <= 400 else None
                w = w_model + w
                rows.append(dict(row, behaviour="warns" if w else "works", error=err_u,
                                 error_stiff_part=err_stiff,
                                 residual=sol.info["relative_residual"], cond=cond,
                                 amg_iterations=it, amg_message=e3 or "",
                                 message="; ".join(w)))
    return rows


@dataclass(frozen=True)
class JitteredLattice(Lattice):
    """A square lattice whose seeds are moved by a uniform random vector of length up to
    ``amplitude`` x h."""

    amplitude: float = 0.0
    seed: int = 0

    def generate(self, scene, ri, rp, size, rng):
        pts = super().generate(scene, ri, rp, size, rng)
        g = np.random.default_rng(self.seed)
        ang = 2 * np.pi * g.random(len(pts))
        rad = self.amplitude * self.h * g.random(len(pts))
        return pts + rad[:, None] * np.stack([np.cos(ang), np.sin(ang)], 1)


def jitter_study(amplitudes=(0.0, 1e-12, 1e-9, 1e-7, 1e-6, 1e-5, 1e-3), h=0.05, nu=0.3):
    rows = []
    for amp in amplitudes:
        scene = Scene([Region("block", rectangle(0, 0, 1, 1),
                              seeding=JitteredLattice(h=h, amplitude=amp))])
        tess, w, err = capture(tessellate, scene)
        row = dict(extreme="jittered seeds", case=f"jitter={amp:g} h", jitter=amp)
        if err:
            rows.append(dict(row, behaviour="raises", message=err))
            continue
        short = float(tess.link_length.min() / h)
        m = build_model(tess, Material(1.0e9, nu), "plane_strain")
        # the patch test with walls all round would need lattice walls; point constraints:
        e_all, _, res = patch_error(tess, nu, irregular=amp == 0.0)
        p = block_problem(tess, nu)
        sol, w2, err2 = capture(solve, p)
        rows.append(dict(row, behaviour="works" if not (w or w2) else "warns",
                         particles=tess.n_cells, links=tess.n_links,
                         dropped_links=tess.stats.get("dropped_links"),
                         shortest_link_over_h=short,
                         links_shorter_1e_4h=int(np.sum(tess.link_length < 1e-4 * h)),
                         patch_error=e_all, residual=None if err2 else
                         sol.info["relative_residual"],
                         message="; ".join(w + w2) or (err2 or "")))
    return rows


@dataclass(frozen=True)
class AxisLattice(Lattice):
    """Square lattice with its first column moved to r = delta * h (axisymmetric tests)."""

    delta: float = 0.5

    def generate(self, scene, ri, rp, size, rng):
        pts = super().generate(scene, ri, rp, size, rng)
        first = np.isclose(pts[:, 0], pts[:, 0].min())
        pts[first, 0] = self.delta * self.h
        return pts


def axis_study(deltas=(0.5, 0.1, 1e-2, 1e-4, 1e-6, 0.0), h=0.05, nu=0.3):
    """Solid cylinder 0 <= r <= 1, 0 <= z <= 0.25, external pressure p on r = 1, rollers
    top and bottom: u_r = -p (1+nu)(1-2nu) r / E exactly, sigma_rr = sigma_tt = -p."""
    rows = []
    E, P = 1.0e9, 1.0e6
    A = -P * (1 + nu) * (1 - 2 * nu) / E
    for delta in deltas:
        scene = Scene([Region("rod", rectangle(0, 0, 1.0, 0.25,
                                               tags=("bottom", "outer", "top", "axis")),
                              seeding=AxisLattice(h=h, delta=delta))])
        row = dict(extreme="axis", case=f"seed at r = {delta:g} h", delta=delta)
        tess, w, err = capture(tessellate, scene)
        if err:
            rows.append(dict(row, behaviour="raises", message=err))
            continue
        m, w1, err = capture(build_model, tess, Material(E, nu), "axisymmetric")
        if err:
            rows.append(dict(row, behaviour="raises", message=err))
            continue
        p = Problem(m)
        p.pressure("outer", P)
        p.roller("bottom", 0.0)
        p.roller("top", 0.0)
        sol, w2, err = capture(solve, p)
        if err:
            rows.append(dict(row, behaviour="raises", message=err))
            continue
        r = m.x[:, 0]
        err_u = float(np.max(np.abs(sol.u[:, 0] - A * r)) / abs(A))
        near = r < 0.75 * h
        hoop = sol.u[near, 0] / r[near]
        sig = particle_stress(p, sol)
        it, e3 = amg_iterations(p, tol=1e-8, maxiter=500)
        cond = condition(p)[0]
        allw = w + w1 + w2
        rows.append(dict(row, behaviour="warns" if allw else "works", particles=tess.n_cells,
                         error=err_u, hoop_strain_error=float(np.max(np.abs(hoop / A - 1))),
                         axis_stress_error=float(np.max(np.abs(sig[near, 3] / -P - 1))),
                         residual=sol.info["relative_residual"], cond=cond,
                         amg_iterations=it, amg_message=e3 or "",
                         message="; ".join(allw)))
    return rows


def memory_study():
    from dem_static import limits
    rows = []
    avail = limits.available_memory()
    for n in (1e4, 1e5, 1e6, 1e7):
        for solver in ("direct", "amg"):
            est = limits.estimate_memory(int(n), "plane_strain", solver)
            _, _, err = capture(limits.check_memory, int(n), "plane_strain", solver)
            rows.append(dict(extreme="memory", case=f"N={int(n):.0e} {solver}", particles=int(n),
                             estimate_GB=est / 1e9, available_GB=avail / 1e9,
                             behaviour="raises" if err else "works", message=err or ""))
    return rows


def classify(rows):
    """Mark the results that should have come with a warning or a different error."""
    for r in rows:
        if r["behaviour"] == "works" and r["extreme"] == "poisson" and r["nu"] >= 0.49 and \
                (r.get("lame_random_stress") or 0) > 0.01:
            r["behaviour"] = "SILENT"
            r["message"] = (f"no warning, but on Lloyd cells the inner hoop stress is off by "
                            f"{100 * r['lame_random_stress']:.1f} % and the patch test by "
                            f"{100 * r['patch_random']:.1f} %; amg {r.get('amg_iterations')} "
                            f"iterations")
        if r["behaviour"] == "works" and r["extreme"] == "axis" and (r.get("error") or 0) > 1e-3:
            r["behaviour"] = "SILENT"
            r["message"] = (f"no warning, but u_r is off by {100 * r['error']:.1f} % of u_r(outer)"
                            f" and the hoop strain of the axis particles by "
                            f"{100 * r['hoop_strain_error']:.0f} %")
        if r["behaviour"] == "works" and r["extreme"] == "stiffness contrast" and \
                (r.get("error_stiff_part") or 0) > 0.01:
            r["behaviour"] = "SILENT"
            r["message"] = (f"no warning, but the stiff part's own deformation (hence its link "
                            f"forces k*Delta and stresses) is off by "
                            f"{100 * r['error_stiff_part']:.0f} %: below round-off of the total "
                            f"field (cond {r.get('cond') or 0:.1e})")
        if r["behaviour"] == "raises" and "numerically singular" in r.get("message", "") and \
                (r.get("raw_backward_error") or 1) < 1e-13:
            r["behaviour"] = "raises (false alarm)"
            r["message"] += (f" -- but the factorisation is backward stable (backward error "
                             f"{r['raw_backward_error']:.1e}) and its answer is off by only "
                             f"{r['raw_direct_error']:.1e}: ill-conditioned, not singular")
    return rows


STUDIES = dict(poisson=poisson_study, shell=shell_study, contrast=contrast_study,
               jitter=jitter_study, axis=axis_study, memory=memory_study)


def write(rows, out: Path, name="extremes"):
    out.mkdir(parents=True, exist_ok=True)
    keys = list(dict.fromkeys(k for r in rows for k in r))
    with open(out / f"{name}.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, keys)
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{v:.4g}" if isinstance(v, float) else v) for k, v in r.items()})
    with open(out / f"{name}.json", "w") as fh:
        json.dump(dict(rows=rows, date=time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime())),
                  fh, indent=1, default=str)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--only", default=",".join(STUDIES))
    add_out(ap, "extremes.csv and extremes.json")
    args = ap.parse_args(argv)
    out = out_dir(args, "extremes")
    rows = []
    for name in args.only.split(","):
        t0 = time.perf_counter()
        part = STUDIES[name]()
        rows += part
        print(f"== {name} ({time.perf_counter() - t0:.1f} s)", flush=True)
        for r in part:
            nums = {k: v for k, v in r.items() if k not in ("extreme", "case", "behaviour",
                                                            "message")}
            print(f"  {r['case']:<32}{r['behaviour']:<8}"
                  + " ".join(f"{k}={v:.3g}" if isinstance(v, float) else f"{k}={v}"
                             for k, v in nums.items() if v not in ("", None))
                  + (f"  [{r['message'][:120]}]" if r.get("message") else ""), flush=True)
    classify(rows)
    write(rows, out, "extremes" if args.only == ",".join(STUDIES) else
          "extremes_" + args.only.replace(",", "_"))
    return 0


if __name__ == "__main__":
    sys.exit(main())

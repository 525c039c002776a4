"""The Girkmann benchmark end to end: mesh, model, loads, solve, Q and M (../shared/GIRKMANN.md).

    >>> from verification.girkmann import run
    >>> r = run(size=0.02)                                  # doctest: +SKIP
    >>> r["Q"], r["M"]                                      # doctest: +SKIP

Q and M are the shear force and bending moment that the ring exerts on the shell at the
junction, per unit length of the junction circle: the sums over the links that cross the cut
of the force on the shell particle (per radian) and of its moment about (Rc, Zc) at the face
centroid plus the link's flexion moment, divided by Rc. The same sums on the ring side must
give the opposite values. Units: N/m and N m/m.
"""

from __future__ import annotations

import math
import time

import numpy as np

from dem_static import (Material, Problem, build_model, internal_forces, link_forces,
                        section_resultants, solve)
from meshing import tessellate
from verification import girkmann_geometry as G

CUT_NORMAL = np.array([math.cos(G.ALPHA), -math.sin(G.ALPHA)])   # out of the shell
TABLE1 = {  # seed paper, Table 1 (weightless ring)
    "Pitkaranta (classical M-B-R)": (942.5, -37.45),
    "Devloo (DG-FEM, reference)": (943.65, -36.79),
    "CeaMka3D DEM (about 0.005 m)": (946.4, -36.66),
}


def parameters(size=None, junction_size=None, layers=None, rate=0.15):
    """Resolve the mesh parameters: ``size`` alone gives a uniform mesh of that spacing."""
    if size is None and junction_size is None:
        size, junction_size = 0.05, 0.005
    if junction_size is None:
        junction_size = size
    if size is None:
        size = max(junction_size, 0.05)
    if layers is None:
        layers = max(1, round(G.H / junction_size))
    for name, v in (("size", size), ("junction_size", junction_size)):
        if not (np.isfinite(v) and v > 0):
            raise ValueError(f"{name} must be a positive spacing in m, got {v!r}")
    if junction_size > size:
        raise ValueError(f"junction size {junction_size} is coarser than the far size {size}")
    if int(layers) != layers or layers < 1:
        raise ValueError(f"layers must be a positive integer, got {layers!r}")
    return dict(size=float(size), junction_size=float(junction_size), layers=int(layers),
                rate=float(rate))


def build(size=None, junction_size=None, layers=None, rate=0.15, beta=1.0, ring_lloyd=10,
          ring="random", ring_size=None):
    """The meshed and loaded problem; returns (problem, info) with the mesh time in info."""
    p = parameters(size, junction_size, layers, rate)
    p.update(ring=ring, ring_size=ring_size, ring_lloyd=ring_lloyd)
    t0 = time.perf_counter()
    scene = G.scene(layers=p["layers"], junction=p["junction_size"], far=p["size"],
                    rate=p["rate"], ring_lloyd=ring_lloyd, ring=ring, ring_size=ring_size)
    tess = tessellate(scene)
    t_mesh = time.perf_counter() - t0
    model = build_model(tess, Material(G.E, G.NU, G.DENSITY), mode="axisymmetric", beta=beta)
    problem = Problem(model)
    # self-weight of the shell only; the base pressure balances the discrete weight exactly
    problem.body_force("shell", (0.0, -G.DENSITY * G.GRAVITY))
    shell = model.region == model.region_names.index("shell")
    weight = G.DENSITY * G.GRAVITY * model.weight_area[shell].sum()      # N per radian
    base = problem.faces("base")
    pressure = weight / model.face_S[base].sum()
    problem.pressure("base", pressure)        # t = -p n = +pressure e_z on the base
    # the z translation: one particle's u_z, the ring particle nearest the base centre
    base_mid = np.array([G.R0 + G.A_RING / 2, G.Z0])
    ring = np.flatnonzero(~shell)
    anchor = int(ring[np.argmin(np.hypot(*(model.x[ring] - base_mid).T))])
    problem.fix(anchor, "uy", 0.0)
    info = dict(parameters=p | dict(beta=beta), scene=scene, tess=tess, weight=weight,
                pressure=pressure, anchor=anchor, times=dict(mesh=t_mesh))
    return problem, info


def junction_resultants(problem, solution, tess):
    """Q, M on the shell (force of the ring) and Q_ring, M_ring on the ring, per unit length."""
    m = problem.model
    links = tess.links_with_tag("shell|ring")
    assert np.array_equal(m.link_i[links], tess.link_cells[links, 0])   # same link order
    shell_i = m.region[m.link_i[links]] == m.region_names.index("shell")
    point = (G.RC, G.ZC)
    on_shell = section_resultants(problem, solution, links, point, side=shell_i,
                                  normal=CUT_NORMAL)
    on_ring = section_resultants(problem, solution, links, point, side=~shell_i,
                                 normal=-CUT_NORMAL)
    # Q is T.t with t = (sin a, cos a) = k x n for the shell's n; for the ring's normal -n the
    # tangent k x (-n) = -t, so Q_ring = -(force on ring . t) is reported as force . t
    t = np.array([math.sin(G.ALPHA), math.cos(G.ALPHA)])
    return dict(Q=on_shell.force @ t / G.RC, M=on_shell.moment / G.RC,
                N=on_shell.force @ CUT_NORMAL / G.RC,
                Q_ring=on_ring.force @ t / G.RC, M_ring=on_ring.moment / G.RC,
                junction_links=int(len(links)))


def shell_moment(problem, solution):
    """Meridional bending moment along the shell, per unit length of the parallel circle.

    Between every two neighbouring columns of shell particles (a radial line phi_b), the
    moment about the mid-surface point (Rm sin phi_b, Rm cos phi_b) of the forces that the
    part phi > phi_b exerts on the part phi < phi_b (same convention as M), divided by
    r_b = Rm sin phi_b. Returns (phi_b in rad, M_b in N m/m).
    """
    m = problem.model
    shell = m.region_names.index("shell")
    i, j = m.link_i, m.link_j
    both = (m.region[i] == shell) & (m.region[j] == shell)
    phi = np.arctan2(m.x[:, 0], m.x[:, 1])
    dphi = phi[j] - phi[i]
    k = np.flatnonzero(both & (np.abs(dphi) > 1e-9))
    # columns: distinct seed angles (layered seeds share them exactly up to round-off)
    shell_phi = np.sort(phi[m.region == shell])
    cols = shell_phi[np.r_[True, np.diff(shell_phi) > 1e-9]]
    ci = np.searchsorted(cols, phi[i[k]] - 1e-9)
    cj = np.searchsorted(cols, phi[j[k]] - 1e-9)
    lower = np.minimum(ci, cj)
    boundary_phi = 0.5 * (cols[:-1] + cols[1:])
    lf = link_forces(problem, solution)
    # force on the lower-phi particle from the upper one
    i_lower = ci < cj
    sign = np.where(i_lower, 1.0, -1.0)
    F = lf.force[k] * sign[:, None]
    pb = G.RM * np.stack([np.sin(boundary_phi), np.cos(boundary_phi)], 1)[lower]
    arm = m.c[k] - pb
    mom = arm[:, 0] * F[:, 1] - arm[:, 1] * F[:, 0] + sign * lf.moment[k]
    M = np.bincount(lower, mom, minlength=len(boundary_phi)) / (G.RM * np.sin(boundary_phi))
    return boundary_phi, M


def run(size=None, junction_size=None, layers=None, solver="direct", beta=1.0, rate=0.15,
        ring_lloyd=10, ring="random", ring_size=None, tol=1e-10, **solver_options) -> dict:
    """The whole benchmark; returns the numbers the command prints (see module doc).

    Keys starting with ``_`` hold the problem, the solution and the moment curve."""
    t_start = time.perf_counter()
    problem, info = build(size, junction_size, layers, rate, beta, ring_lloyd, ring, ring_size)
    t0 = time.perf_counter()
    sol = solve(problem, solver=solver, tol=tol, **solver_options)
    t_asm = sol.info["assemble_time"]
    t_solve = time.perf_counter() - t0 - t_asm
    t0 = time.perf_counter()
    res = junction_resultants(problem, sol, info["tess"])
    phi_b, M_b = shell_moment(problem, sol)
    k = int(np.argmax(np.abs(M_b)))
    # reaction of the z constraint: internal force minus load at that DOF (matrix-free)
    dof = 3 * info["anchor"] + 1
    reaction = float(internal_forces(problem, sol.vector).ravel()[dof] - problem.loads[dof])
    t_post = time.perf_counter() - t0
    times = dict(mesh=info["times"]["mesh"], assemble=t_asm, solve=t_solve, post=t_post,
                 total=time.perf_counter() - t_start)
    tess = info["tess"]
    res = {k: (v if k == "junction_links" else float(v)) for k, v in res.items()}
    return dict(
        Q=res["Q"], M=res["M"], Q_ring=res["Q_ring"], M_ring=res["M_ring"], N=res["N"],
        Q_error=(res["Q"] - G.Q_REF) / G.Q_REF, M_error=(res["M"] - G.M_REF) / abs(G.M_REF),
        M_max=float(M_b[k]), phi_max_deg=math.degrees(phi_b[k]),
        M_max_distance=float(G.RM * (G.ALPHA - phi_b[k])),
        particles=tess.n_cells, shell_particles=int((tess.region == 0).sum()),
        ring_particles=int((tess.region == 1).sum()), dofs=3 * tess.n_cells,
        junction_links=res["junction_links"],
        residual=sol.info.get("relative_residual"), iterations=sol.info.get("iterations"),
        reaction=reaction, weight_per_radian=float(info["weight"]), base_pressure=float(info["pressure"]),
        solver=solver, parameters=info["parameters"], times=times,
        _problem=problem, _solution=sol, _moment_curve=(phi_b, M_b))

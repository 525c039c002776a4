"""The Girkmann benchmark end to end: mesh, model, loads, solve, Q and M (../shared/GIRKMANN.md).

    >>> from verification.girkmann import run
    >>> r = run(size=0.02)                                  # doctest: +SKIP
    >>> r["Q"], r["M"]                                      # doctest: +SKIP

Q and M are the shear force and bending moment that the ring exerts on the shell at the
junction, per unit length of the junction circle: the sums over the links that cross the cut
of the force on the shell particle (per radian) and of its moment about (Rc, Zc) at the face
centroid plus the link's flexion moment, divided by Rc. The same sums on the ring side must
give the opposite values. Units: N/m and N m/m.

Default mesh (``run()`` and ``dem-static girkmann`` without spacings): the shell's columns are
0.0035 m at the cut (17 layers) and grow with slope 0.01 of the distance to the cut up to
0.05 m; the ring is a hex lattice of 0.005 m. About 22 000 particles, 4 s on an idle 2-core
machine; Q -0.002 %, M +0.08 % from Devloo et al. (verification/results/girkmann_report.md).
The shell's weight is applied with its moment about each seed (``weight_torque``), which
removes half of the error of steeply graded shells.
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


# Defaults of a graded mesh (see verification/results/girkmann_report.md for the evidence):
JUNCTION_SIZE = 0.0035   # column spacing of the shell at the cut (m)
FAR_SIZE = 0.05          # column spacing of the shell far from the cut (m)
SHELL_RATE = 0.01        # slope of the shell's column spacing with the distance to the cut
RING_SIZE = 0.005        # spacing of the ring's lattice, never coarser than this by default (m)


def parameters(size=None, junction_size=None, layers=None, rate=0.15, shell_rate=None,
               ring="hex", ring_size=None):
    """Resolve the mesh parameters.

    - no spacing: the recommended graded mesh, junction ``JUNCTION_SIZE`` -> far
      ``FAR_SIZE`` along the shell with slope ``SHELL_RATE``, ``round(H / junction)`` layers,
      a hex-lattice ring of spacing ``RING_SIZE``;
    - ``size`` alone: a uniform mesh of that spacing everywhere (ring lattice included);
    - ``junction_size`` (and ``size``): graded from the junction to ``size`` (default
      ``max(junction_size, FAR_SIZE)``).

    ``shell_rate`` (default ``SHELL_RATE`` on a graded mesh) grades the shell along its
    meridian; ``rate`` grades a "random" ring only. A lattice ring has the uniform spacing
    ``ring_size``: by default the junction size on a uniform mesh, else
    ``max(junction_size, RING_SIZE)``.
    """
    uniform = size is not None and junction_size is None
    if size is None and junction_size is None:
        junction_size = JUNCTION_SIZE
    if junction_size is None:
        junction_size = size
    if size is None:
        size = max(junction_size, FAR_SIZE)
    if layers is None:
        layers = max(1, round(G.H / junction_size))
    if shell_rate is None:
        shell_rate = rate if uniform else SHELL_RATE
    for name, v in (("size", size), ("junction_size", junction_size)):
        if not (np.isfinite(v) and v > 0):
            raise ValueError(f"{name} must be a positive spacing in m, got {v!r}")
    if junction_size > size:
        raise ValueError(f"junction size {junction_size} is coarser than the far size {size}")
    if int(layers) != layers or layers < 1:
        raise ValueError(f"layers must be a positive integer, got {layers!r}")
    for name, v in (("rate", rate), ("shell_rate", shell_rate)):
        if not (np.isfinite(v) and v > 0):
            raise ValueError(f"{name} must be a positive grading slope, got {v!r}")
    if ring_size is None and ring in ("square", "hex"):
        ring_size = junction_size if uniform or size == junction_size else \
            max(junction_size, RING_SIZE)
    if ring_size is not None and not (np.isfinite(ring_size) and ring_size > 0):
        raise ValueError(f"ring_size must be a positive spacing in m, got {ring_size!r}")
    return dict(size=float(size), junction_size=float(junction_size), layers=int(layers),
                rate=float(rate), shell_rate=float(shell_rate), ring=ring,
                ring_size=None if ring_size is None else float(ring_size))


def build(size=None, junction_size=None, layers=None, rate=0.15, beta=1.0, ring_lloyd=10,
          ring="hex", ring_size=None, shell_rate=None, ring_far=None, weight_torque=True,
          seed=0, hoop="seed"):
    """The meshed and loaded problem; returns (problem, info) with the mesh time in info.

    ``weight_torque``: apply the shell's weight as the work-equivalent load of the particle's
    rigid motion, the force F_i = int b r dA at the seed plus its moment about the seed,
    (c_i - x_i) x F_i with c_i the r-weighted centroid of the cell. Without it the weight of
    a cell whose seed is off its centroid (every graded layered column) acts at the wrong
    point: a spurious distributed moment along the shell.
    """
    p = parameters(size, junction_size, layers, rate, shell_rate, ring, ring_size)
    p.update(ring_lloyd=ring_lloyd, ring_far=ring_far, weight_torque=bool(weight_torque),
             seed=seed)
    t0 = time.perf_counter()
    scene = G.scene(layers=p["layers"], junction=p["junction_size"], far=p["size"],
                    rate=p["rate"], ring_lloyd=ring_lloyd, seed=seed, ring=ring,
                    ring_size=p["ring_size"], shell_rate=p["shell_rate"], ring_far=ring_far)
    tess = tessellate(scene)
    t_mesh = time.perf_counter() - t0
    model = build_model(tess, Material(G.E, G.NU, G.DENSITY), mode="axisymmetric", beta=beta,
                        hoop=hoop)
    problem = Problem(model)
    # self-weight of the shell only; the base pressure balances the discrete weight exactly
    b = (0.0, -G.DENSITY * G.GRAVITY)
    problem.body_force("shell", b)
    shell = model.region == model.region_names.index("shell")
    if weight_torque:
        cells = np.flatnonzero(shell)
        arm = weighted_centroids(tess)[cells] - model.x[cells]
        torque = arm[:, 0] * b[1] * model.weight_area[cells]        # (c - x) x F, F = (0, Fz)
        problem.point_force(cells, np.zeros(2), torque)
    weight = G.DENSITY * G.GRAVITY * model.weight_area[shell].sum()      # N per radian
    base = problem.faces("base")
    pressure = weight / model.face_S[base].sum()
    problem.pressure("base", pressure)        # t = -p n = +pressure e_z on the base
    # the z translation: one particle's u_z, the ring particle nearest the base centre
    base_mid = np.array([G.R0 + G.A_RING / 2, G.Z0])
    ring_cells = np.flatnonzero(~shell)
    anchor = int(ring_cells[np.argmin(np.hypot(*(model.x[ring_cells] - base_mid).T))])
    problem.fix(anchor, "uy", 0.0)
    info = dict(parameters=p | dict(beta=beta, hoop=hoop), scene=scene, tess=tess, weight=weight,
                pressure=pressure, anchor=anchor, times=dict(mesh=t_mesh))
    return problem, info


def weighted_centroids(tess) -> np.ndarray:
    """The r-weighted centroid int x r dA / int r dA of every cell (N, 2), exact (fan
    triangles, the interior 3-point rule of degree 2)."""
    off, v = tess.cell_offsets, tess.cell_vertices
    n = len(off) - 1
    counts = np.diff(off)
    cell = np.repeat(np.arange(n), counts)
    local = np.arange(len(v)) - off[cell]
    k = np.flatnonzero((local >= 1) & (local <= counts[cell] - 2))
    c = cell[k]
    v0, v1, v2 = v[off[c]], v[k], v[k + 1]
    area = 0.5 * ((v1[:, 0] - v0[:, 0]) * (v2[:, 1] - v0[:, 1])
                  - (v2[:, 0] - v0[:, 0]) * (v1[:, 1] - v0[:, 1]))
    w_sum = np.zeros(n)
    wx = np.zeros((n, 2))
    for a, b, d in ((v0, v1, v2), (v1, v2, v0), (v2, v0, v1)):
        q = (4.0 * a + b + d) / 6.0
        w = area / 3.0 * q[:, 0]
        w_sum += np.bincount(c, w, n)
        wx[:, 0] += np.bincount(c, w * q[:, 0], n)
        wx[:, 1] += np.bincount(c, w * q[:, 1], n)
    return wx / w_sum[:, None]


def junction_resultants(problem, solution, tess, forces=None):
    """Q, M on the shell (force of the ring) and Q_ring, M_ring on the ring, per unit length."""
    m = problem.model
    links = tess.links_with_tag("shell|ring")
    assert np.array_equal(m.link_i[links], tess.link_cells[links, 0])   # same link order
    shell_i = m.region[m.link_i[links]] == m.region_names.index("shell")
    point = (G.RC, G.ZC)
    forces = link_forces(problem, solution) if forces is None else forces
    on_shell = section_resultants(problem, solution, links, point, side=shell_i,
                                  normal=CUT_NORMAL, forces=forces)
    on_ring = section_resultants(problem, solution, links, point, side=~shell_i,
                                 normal=-CUT_NORMAL, forces=forces)
    # Q is T.t with t = (sin a, cos a) = k x n for the shell's n; for the ring's normal -n the
    # tangent k x (-n) = -t, so Q_ring = -(force on ring . t) is reported as force . t
    t = np.array([math.sin(G.ALPHA), math.cos(G.ALPHA)])
    return dict(Q=on_shell.force @ t / G.RC, M=on_shell.moment / G.RC,
                N=on_shell.force @ CUT_NORMAL / G.RC,
                Q_ring=on_ring.force @ t / G.RC, M_ring=on_ring.moment / G.RC,
                junction_links=int(len(links)))


def shell_moment(problem, solution, forces=None):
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
    lf = link_forces(problem, solution) if forces is None else forces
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
        ring_lloyd=10, ring="hex", ring_size=None, tol=None, shell_rate=None, ring_far=None,
        weight_torque=True, seed=0, hoop="seed", **solver_options) -> dict:
    """The whole benchmark; returns the numbers the command prints (see module doc and
    :func:`parameters`, :func:`build` for the mesh and load options).

    Keys starting with ``_`` hold the problem, the solution and the moment curve."""
    t_start = time.perf_counter()
    problem, info = build(size, junction_size, layers, rate, beta, ring_lloyd, ring, ring_size,
                          shell_rate=shell_rate, ring_far=ring_far, weight_torque=weight_torque,
                          seed=seed, hoop=hoop)
    t0 = time.perf_counter()
    sol = solve(problem, solver=solver, tol=tol, **solver_options)
    t_asm = sol.info["assemble_time"]
    t_solve = time.perf_counter() - t0 - t_asm
    t0 = time.perf_counter()
    forces = link_forces(problem, sol)          # once, for both sums
    res = junction_resultants(problem, sol, info["tess"], forces)
    phi_b, M_b = shell_moment(problem, sol, forces)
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
        reaction=reaction, weight_per_radian=float(info["weight"]),
        base_pressure=float(info["pressure"]),
        solver=solver, parameters=info["parameters"], times=times,
        _problem=problem, _solution=sol, _tess=tess, _moment_curve=(phi_b, M_b))

"""The Girkmann benchmark (../shared/GIRKMANN.md): a spherical shell on a stiffening ring.

One definition, used by ``dem-static girkmann``, the tests and the studies: :func:`scene`
builds the scene dict (geometry, seedings, loads, the junction sections) that
:func:`dem_static.run_scene` runs, and :func:`run` adds the benchmark's own read-outs.

    >>> r = run(size=0.03)                                  # doctest: +SKIP
    >>> r["Q"], r["M"]                                      # doctest: +SKIP

Coordinates (r, z) with the origin at the sphere's centre. The shell is the spherical layer
Rm - h/2 <= rho <= Rm + h/2, 0 <= phi <= alpha (phi the polar angle from the z axis); the ring
is the pentagon P_in -> B1 -> B2 -> B3 -> P_out; the cut phi = alpha is their interface.
Loads: the shell's self-weight as the work-equivalent force and moment at every seed, and
the uniform base pressure that balances the discrete weight (``p = "balance"``); the z
translation is held at the ring particle nearest the base centre.

Q and M are the shear force and bending moment that the ring exerts on the shell at the
junction, per unit length of the junction circle: the section ``junction`` (forces on the
shell from the ring, moment about (Rc, Zc), per metre of the circle r = Rc); the section
``junction_ring`` gives the opposite values. Units: N/m and N m/m.

Default mesh (``run()`` and ``dem-static girkmann`` without spacings): the shell's columns are
0.0035 m at the cut (17 layers) and grow with slope 0.01 of the distance to the cut up to
0.05 m; the ring is a hex lattice of 0.005 m. About 22 000 particles; Q -0.002 %, M +0.08 %
from Devloo et al. (verification/results/girkmann_report.md).
"""

from __future__ import annotations

import math

import numpy as np

H = 0.06                        # shell thickness (m)
ALPHA = 2 * math.pi / 9         # meridional angle of the junction (40 degrees)
RC = 15.0                       # mid-surface radius at the junction (m)
RM = RC / math.sin(ALPHA)       # mid-surface radius of the sphere (m)
RI, RO = RM - H / 2, RM + H / 2
A_RING, B_RING = 0.6, 0.5       # ring section, horizontal x vertical (m)
E, NU = 20.59e9, 0.0            # Pa, -
DENSITY, GRAVITY = 3269.0, 10.0  # kg/m^3 (shell only), m/s^2
ZC = RM * math.cos(ALPHA)
P_IN = (RI * math.sin(ALPHA), RI * math.cos(ALPHA))
P_OUT = (RO * math.sin(ALPHA), RO * math.cos(ALPHA))
R0, Z1 = P_IN[0], P_OUT[1]
Z0 = Z1 - B_RING
B1, B2, B3 = (R0, Z0), (R0 + A_RING, Z0), (R0 + A_RING, Z1)
CUT_NORMAL = (math.cos(ALPHA), -math.sin(ALPHA))   # out of the shell, into the ring
Q_REF, M_REF = 943.65, -36.79   # N/m, N m/m: Devloo et al. 2013, the reference
REFERENCE = dict(Q=Q_REF, M=M_REF, source="Devloo et al. 2013")
TABLE1 = {  # seed paper, Table 1 (weightless ring)
    "Pitkaranta (classical M-B-R)": (942.5, -37.45),
    "Devloo (DG-FEM, reference)": (REFERENCE["Q"], REFERENCE["M"]),
    "CeaMka3D DEM (about 0.005 m)": (946.4, -36.66),
}

# math angle (from the r axis) of the junction ray and of the axis, in degrees
DEG_CUT = math.degrees(math.pi / 2 - ALPHA)
DEG_AXIS = 90.0

# Defaults of a graded mesh (see verification/results/girkmann_report.md for the evidence):
JUNCTION_SIZE = 0.0035   # column spacing of the shell at the cut (m)
FAR_SIZE = 0.05          # column spacing of the shell far from the cut (m)
SHELL_RATE = 0.01        # slope of the shell's column spacing with the distance to the cut
RING_SIZE = 0.005        # spacing of the ring's lattice, never coarser than this by default (m)
RINGS = ("random", "square", "hex")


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
    for name, v in (("size", size), ("junction_size", junction_size)):
        if v is not None and not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise ValueError(f"{name} must be a positive spacing in m, got {v!r}")
    uniform = size is not None and junction_size is None
    if size is None and junction_size is None:
        junction_size = JUNCTION_SIZE
    if junction_size is None:
        junction_size = size
    if size is None:
        size = max(junction_size, FAR_SIZE)
    if layers is None:
        layers = max(1, round(H / junction_size))
    if shell_rate is None:
        shell_rate = rate if uniform else SHELL_RATE
    if junction_size > size:
        raise ValueError(f"junction size {junction_size} is coarser than the far size {size}")
    if int(layers) != layers or layers < 1:
        raise ValueError(f"layers must be a positive integer, got {layers!r}")
    for name, v in (("rate", rate), ("shell_rate", shell_rate)):
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"{name} must be a positive grading slope, got {v!r}")
    if ring not in RINGS:
        raise ValueError(f"ring seeding must be one of {', '.join(RINGS)}, got {ring!r}")
    if ring_size is None and ring in ("square", "hex"):
        ring_size = junction_size if uniform or size == junction_size else \
            max(junction_size, RING_SIZE)
    if ring_size is not None and not (math.isfinite(ring_size) and ring_size > 0):
        raise ValueError(f"ring_size must be a positive spacing in m, got {ring_size!r}")
    return dict(size=float(size), junction_size=float(junction_size), layers=int(layers),
                rate=float(rate), shell_rate=float(shell_rate), ring=ring,
                ring_size=None if ring_size is None else float(ring_size))


def _graded(junction, far, rate):
    """Spacing ``junction`` on the cut, growing at ``rate`` up to ``far`` (a scene size
    field), or the number ``junction`` when there is no grading."""
    if far <= junction:
        return junction
    return dict(h_far=far, refinements=[dict(a=list(P_IN), b=list(P_OUT), h=junction,
                                             rate=rate)])


def scene(size=None, junction_size=None, layers=None, rate=0.15, beta=1.0, ring_lloyd=10,
          ring="hex", ring_size=None, shell_rate=None, ring_far=None, ring_rate=None,
          weight_torque=True, seed=0, hoop=None, volumetric=None, solver="direct",
          tol=None) -> dict:
    """The benchmark as a scene dict (for :func:`dem_static.run_scene`); see
    :func:`parameters` for the spacings.

    The ring's spacing at the cut is ``max(junction, H / layers)`` (never finer than the
    shell's layer thickness, whose cells are mirrored into the ring); a "random" ring grows
    from it to ``ring_far`` (default the far size) with slope ``ring_rate`` (default
    ``rate``) and is Lloyd-relaxed ``ring_lloyd`` times; a lattice ring is uniform.
    ``weight_torque``: the shell's weight with its moment about each seed (the
    work-equivalent load of the particle's rigid motion).
    """
    p = parameters(size, junction_size, layers, rate, shell_rate, ring, ring_size)
    junction, far = p["junction_size"], p["size"]
    ring_rate = p["rate"] if ring_rate is None else ring_rate
    ring_junction = max(junction, H / p["layers"])
    ring_far_h = max(far if ring_far is None else ring_far, ring_junction)
    if ring == "random":
        ring_seeding = dict(type="random", h=_graded(ring_junction, ring_far_h, ring_rate),
                            lloyd=int(ring_lloyd), seed=int(seed))
    else:
        ring_seeding = dict(type="lattice", kind=ring, h=p["ring_size"])
    arc = dict(type="arc", center=[0.0, 0.0])
    shell = dict(name="shell", material="shell", boundary=[
        dict(type="segment", start=list(P_IN), end=list(P_OUT)),             # cut (interface)
        dict(arc, radius=RO, start_deg=DEG_CUT, end_deg=DEG_AXIS, tag="outer"),
        dict(type="segment", start=[0.0, RO], end=[0.0, RI], tag="axis"),     # symmetry axis
        dict(arc, radius=RI, start_deg=DEG_AXIS, end_deg=DEG_CUT, tag="inner"),
    ], seeding=dict(type="layered", layers=p["layers"], sides=[1, 3],
                    h=_graded(junction, far, p["shell_rate"])))
    ring_region = dict(name="ring", material="ring", boundary=[
        dict(type="segment", start=list(P_IN), end=list(B1), tag="ring_inner"),
        dict(type="segment", start=list(B1), end=list(B2), tag="base"),
        dict(type="segment", start=list(B2), end=list(B3), tag="ring_outer"),
        dict(type="segment", start=list(B3), end=list(P_OUT), tag="ring_top"),
        dict(type="segment", start=list(P_OUT), end=list(P_IN)),             # cut (interface)
    ], seeding=ring_seeding)
    solver_table = dict(type=solver)
    extra = {k: v for k, v in (("volumetric", volumetric), ("hoop", hoop)) if v is not None}
    if tol is not None:
        solver_table["tol"] = tol
    return dict(
        title="girkmann", mode="axisymmetric", beta=float(beta), **extra,
        description="Girkmann shell on a stiffening ring (axisymmetric), weightless ring",
        materials=dict(shell=dict(E=E, nu=NU, density=DENSITY), ring=dict(E=E, nu=NU)),
        regions=[shell, ring_region],
        bcs=[dict(tag="base", type="pressure", p="balance")],
        body_forces=[dict(region="shell", gravity=[0.0, -GRAVITY], moment=bool(weight_torque))],
        constraints=[dict(near=[R0 + A_RING / 2, Z0], region="ring", uy=0.0)],
        sections=[dict(name="junction", interface="shell|ring", side="shell",
                       point=[RC, ZC], normal=list(CUT_NORMAL)),
                  dict(name="junction_ring", interface="shell|ring", side="ring",
                       point=[RC, ZC], normal=[-CUT_NORMAL[0], -CUT_NORMAL[1]])],
        solver=solver_table)


def mesh_scene(**params):
    """The benchmark's :class:`meshing.Scene` (geometry and seedings only), for meshing."""
    from ..scene import validate_scene
    return validate_scene(scene(**params), "girkmann", check_outputs=False).scene


def build(**params):
    """The meshed and loaded problem: (problem, info) with the mesh time and the weight."""
    from ..scene import Stages, build_problem
    stages = Stages()
    problem, spec = build_problem(scene(**params), stages)
    shell = problem.model.region == problem.model.region_names.index("shell")
    weight = DENSITY * GRAVITY * problem.model.weight_area[shell].sum()
    info = dict(parameters=_resolved(params), weight=weight, anchor=int(problem.fixed_dofs[0] // 3),
                times=dict(stages.times))
    return problem, info


def _resolved(params):
    keys = ("size", "junction_size", "layers", "rate", "shell_rate", "ring", "ring_size")
    p = parameters(**{k: params[k] for k in keys if k in params})
    p.update(ring_lloyd=params.get("ring_lloyd", 10), ring_far=params.get("ring_far"),
             volumetric=params.get("volumetric"),
             weight_torque=bool(params.get("weight_torque", True)), seed=params.get("seed", 0),
             beta=params.get("beta", 1.0), hoop=params.get("hoop"))
    return p


def shell_moment(problem, solution, forces=None):
    """Meridional bending moment along the shell, per unit length of the parallel circle.

    Between every two neighbouring columns of shell particles (a radial line phi_b), the
    moment about the mid-surface point (Rm sin phi_b, Rm cos phi_b) of the forces that the
    part phi > phi_b exerts on the part phi < phi_b (same convention as M), divided by
    r_b = Rm sin phi_b. Returns (phi_b in rad, M_b in N m/m).
    """
    from ..post import link_forces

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
    sign = np.where(ci < cj, 1.0, -1.0)
    F = lf.force[k] * sign[:, None]
    pb = RM * np.stack([np.sin(boundary_phi), np.cos(boundary_phi)], 1)[lower]
    arm = m.c[k] - pb
    mom = arm[:, 0] * F[:, 1] - arm[:, 1] * F[:, 0] + sign * lf.moment[k]
    M = np.bincount(lower, mom, minlength=len(boundary_phi)) / (RM * np.sin(boundary_phi))
    return boundary_phi, M


def report(result, parameters=None) -> dict:
    """The benchmark's numbers from a :class:`~dem_static.scene.SceneResult` of
    :func:`scene`: Q, M (both sides), errors against :data:`REFERENCE`, the largest shell
    moment, the z-constraint reaction, counts and times. Keys starting with ``_`` hold the
    scene result and the moment curve."""
    from ..forces import internal_forces

    problem, sol, s = result.problem, result.solution, result.summary
    shell_side = s["sections"]["junction"]["per_length"]
    ring_side = s["sections"]["junction_ring"]["per_length"]
    Q, M = shell_side["Q"], shell_side["M"]
    phi_b, M_b = shell_moment(problem, sol)
    k = int(np.argmax(np.abs(M_b)))
    dof = 3 * int(problem.fixed_dofs[0] // 3) + 1
    reaction = float(internal_forces(problem, sol.vector).ravel()[dof] - problem.loads[dof])
    m = problem.model
    shell = m.region == m.region_names.index("shell")
    weight = DENSITY * GRAVITY * m.weight_area[shell].sum()
    base = problem.faces("base")
    t = s["times"]
    parameters = dict(parameters or {}, volumetric=m.volumetric, hoop=m.hoop)  # as used
    return dict(
        Q=Q, M=M, Q_ring=-ring_side["Q"], M_ring=ring_side["M"], N=shell_side["N"],
        Q_error=(Q - REFERENCE["Q"]) / REFERENCE["Q"],
        M_error=(M - REFERENCE["M"]) / abs(REFERENCE["M"]),
        M_max=float(M_b[k]), phi_max_deg=math.degrees(phi_b[k]),
        M_max_distance=float(RM * (ALPHA - phi_b[k])),
        particles=s["particles"], shell_particles=s["regions"]["shell"],
        ring_particles=s["regions"]["ring"], dofs=s["dofs"],
        junction_links=s["sections"]["junction"]["links"],
        residual=s["residual"], iterations=s["iterations"], reaction=reaction,
        weight_per_radian=float(weight),
        base_pressure=float(problem.traction_forces()[base, 1].sum() / m.face_S[base].sum()),
        solver=s["solver"], parameters=parameters,
        times=dict(mesh=t.get("mesh", 0.0), assemble=t.get("assemble", 0.0),
                   solve=t.get("solve", 0.0), post=t.get("post", 0.0), total=t["total"]),
        reference=dict(REFERENCE), _result=result, _moment_curve=(phi_b, M_b))


def run(vtk=None, progress=None, **params) -> dict:
    """The whole benchmark: :func:`scene` run by :func:`dem_static.run_scene`, then
    :func:`report` (``vtk``: also write the particles and links)."""
    from ..scene import run_scene
    result = run_scene(scene(**params), vtk=vtk, write=vtk is not None, progress=progress)
    return report(result, _resolved(params))


# --------------------------------------------------------------------------- 3D wedge
SECTOR_DEG = 2.0                    # default opening of the 3D wedge (degrees)
SECTOR_MESH = dict(junction_size=0.006, size=0.05, layers=10)   # coarse default for 3D


def sector_problem(sector=SECTOR_DEG, volumetric="consistent", **params):
    """The benchmark as a 3D wedge: the 2D section of :func:`scene` (its tessellation)
    revolved by ``sector`` degrees about the z axis, one cell thick, symmetry planes on both
    sides (:func:`meshing.solid.revolve`). Returns (problem, info).

    The apex: the shell's cells along the axis have their axis face (r = 0) collapsed to a
    segment of zero area where the two symmetry planes meet; :func:`revolve` drops it, so those
    cells are closed by the two symmetry planes alone (their seeds stay at r > 0). This is the
    3D counterpart of the axisymmetric model's faces on the axis, whose weight r vanishes;
    nothing is held there: the symmetry planes give the apex cells their hoop stiffness
    K_s S / (r sin(a/2)), and a z translation held at one ring particle takes the only rigid
    mode the two planes leave free.

    Loads as in 2D: the shell's self-weight density * g V_i at every seed with its moment about
    the seed (the cell centroid's arm), and the uniform base pressure that balances the
    discrete weight. Everything of the wedge scales with its width 2 r tan(a/2).
    """
    from meshing import tessellate
    from meshing.solid import revolve

    from ..materials import Material
    from ..solid import Problem3D, build_model3d

    p = {**SECTOR_MESH, **{k: v for k, v in params.items() if v is not None}}
    spec_scene = mesh_scene(**p)
    tess2 = tessellate(spec_scene)
    tess = revolve(tess2, float(sector))
    mats = dict(shell=Material(E, NU), ring=Material(E, NU))
    model = build_model3d(tess, mats, beta=float(p.get("beta", 1.0)), volumetric=volumetric)
    prob = Problem3D(model, tess)
    prob.symmetry("wedge-")
    prob.symmetry("wedge+")
    prob.body_force("shell", (0.0, 0.0, -DENSITY * GRAVITY), moment=True)
    shell = model.region == model.region_names.index("shell")
    weight = DENSITY * GRAVITY * model.V[shell].sum()
    base = prob.faces("base")
    prob.pressure("base", weight / model.face_S[base].sum())
    ring = np.flatnonzero(model.region == model.region_names.index("ring"))
    anchor = int(ring[np.argmin(np.hypot(model.x[ring, 0] - (R0 + A_RING / 2),
                                         model.x[ring, 2] - Z0))])
    prob.fix(anchor, "uz", 0.0)
    return prob, dict(parameters=p, sector=float(sector), weight=float(weight), anchor=anchor,
                      particles=model.n_particles, dofs=model.n_dofs,
                      apex_cells=int(np.sum(np.abs(tess2.seeds[:, 0]) < 0.5 * H)))


def sector_report(problem, solution, sector):
    """Q and M (per unit length of the junction circle, the 2D conventions) from the links of
    the wedge crossing the cut plane (statically exact resultant on the shell part)."""
    from ..solid.post import section_resultant

    a = math.radians(sector)
    normal = np.array([CUT_NORMAL[0], 0.0, CUT_NORMAL[1]])
    tangent = np.array([-CUT_NORMAL[1], 0.0, CUT_NORMAL[0]])
    r = section_resultant(problem, solution, (RC, 0.0, ZC), normal)
    width = 2.0 * RC * math.tan(a / 2.0)
    Q = float(r.force @ tangent) / width
    M = -float(r.moment[1]) / width          # the (r, z) moment r F_z - z F_r = -M_y
    return dict(Q=Q, M=M, N=float(r.force @ normal) / width, junction_links=int(len(r.links)),
                Q_error=(Q - Q_REF) / Q_REF, M_error=(M - M_REF) / abs(M_REF))


def run_sector(sector=SECTOR_DEG, solver="direct", compare=True, **params) -> dict:
    """The 3D wedge end to end (:func:`sector_problem`, solve, :func:`sector_report`); with
    ``compare`` also the axisymmetric model on the same 2D section (matched resolution)."""
    import time

    from ..solid import solve3d

    t0 = time.perf_counter()
    from ..solid.solve import AMG_SHELL

    prob, info = sector_problem(sector, **params)
    t_mesh = time.perf_counter() - t0
    sol = solve3d(prob, solver, **(AMG_SHELL if solver == "amg" else {}))
    out = dict(sector_report(prob, sol, sector), **info, residual=sol.info["relative_residual"],
               iterations=sol.info.get("iterations"), solver=solver,
               times=dict(mesh_and_model=t_mesh, assemble=sol.info["assemble_time"],
                          solve=sol.info["total_solve_time"],
                          total=time.perf_counter() - t0), reference=dict(REFERENCE))
    if compare:
        axi = run(**info["parameters"])
        out["axisymmetric"] = dict(Q=axi["Q"], M=axi["M"], Q_error=axi["Q_error"],
                                   M_error=axi["M_error"], particles=axi["particles"])
        out["Q_vs_axisymmetric"] = (out["Q"] - axi["Q"]) / abs(axi["Q"])
        out["M_vs_axisymmetric"] = (out["M"] - axi["M"]) / abs(axi["M"])
    return out

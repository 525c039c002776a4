"""``dem-static verify``: patch tests and analytic checks on the example scenes, in seconds.

Every check runs an example scene of :mod:`dem_static.gallery` (or a variant of it made by
changing a few keys of the same dict) through :func:`dem_static.run_scene` and compares with
the exact answer. A row of the table is one number:

- ``error`` is relative to the reference scale named in the row (``|value - reference| /
  scale``), and a check passes when ``error <= tol``;
- the patch tests must be exact to round-off (tol 1e-10); the discretised problems (Lamé,
  cantilever, Girkmann) have tolerances set from the measured errors with a margin, and the
  Lamé rows also report the observed order of convergence between two spacings (measured:
  2.0, errors 2.9e-4 and 7.2e-5 at h = 0.05 and 0.025 m).

>>> rows = run_checks(only=["patch"])                      # doctest: +SKIP
>>> all(r["passed"] for r in rows)                         # doctest: +SKIP
True
"""

from __future__ import annotations

import math

import numpy as np

from .gallery import curved as C
from .gallery import girkmann as G
from .materials import Material
from .gallery import scene
from .scene import Stages, run_scene


def _row(check, quantity, value, reference, scale, tol, **extra):
    error = abs(value - reference) / scale
    return dict(check=check, quantity=quantity, value=float(value), reference=float(reference),
                error=float(error), tol=float(tol), passed=bool(error <= tol), **extra)


def _run(data):
    return run_scene(data, write=False)


# ----------------------------------------------------------------- patch tests
def check_patch():
    """Uniaxial stress, plane stress and plane strain: exact lateral contraction and N."""
    rows = []
    eps = 1e-3
    for mode, lateral in (("plane_stress", lambda nu: -nu),
                          ("plane_strain", lambda nu: -nu / (1 - nu))):
        d = scene("patch")
        d["mode"] = mode
        r = _run(d)
        E, nu = d["materials"]["steel"]["E"], d["materials"]["steel"]["nu"]
        x = r.seeds
        anchor = r.problem.fixed_dofs[0] // 3
        ux = eps * x[:, 0]
        uy = lateral(nu) * eps * (x[:, 1] - x[anchor, 1])
        err = max(np.abs(r.u[:, 0] - ux).max(), np.abs(r.u[:, 1] - uy).max())
        rows.append(_row(f"patch {mode}", "max |u - u_exact| / (eps L)", err, 0.0, eps, 1e-10))
        # sigma_xx = E eps (plane stress) or E eps/(1 - nu^2) (plane strain, sigma_yy = 0)
        s_xx = E * eps / (1 - nu**2) if mode == "plane_strain" else E * eps
        N = r.summary["sections"]["middle"]["N"]
        rows.append(_row(f"patch {mode}", "section N / (sigma_xx H t)", N / s_xx, 1.0, 1.0,
                         1e-10))
    return rows


def check_patch_affine():
    """u = G x prescribed by walls all round: every particle affine, theta = skew(G)."""
    d = scene("patch_affine")
    r = _run(d)
    G = np.array(d["bcs"][0]["gradient"])
    U = r.seeds @ G.T
    err = max(np.abs(r.u - U).max(), np.abs(r.theta - 0.5 * (G[1, 0] - G[0, 1])).max())
    rows = [_row("patch affine walls", "max |u - G x| / |G x|max", err / np.abs(U).max(), 0.0,
                 1.0, 1e-10)]
    return rows


def check_axisymmetric_patch():
    """The Lamé slice with rollers z = 0 and z = eps H, free inner and outer faces:
    u_r = -nu eps r exactly (docs/formulation.md patch tests)."""
    d = scene("lame")
    eps, H = 1e-3, 0.5
    d["bcs"] = [dict(tag="bottom", type="roller"),
                dict(tag="top", type="roller", value=eps * H)]
    d.pop("sections", None)
    r = _run(d)
    nu = d["materials"]["steel"]["nu"]
    err = max(np.abs(r.u[:, 0] + nu * eps * r.seeds[:, 0]).max(),
              np.abs(r.u[:, 1] - eps * r.seeds[:, 1]).max())
    return [_row("patch axisymmetric", "max |u - u_exact| / (eps r_max)", err, 0.0,
                 eps * 2.0, 1e-10)]


# ----------------------------------------------------------------- analytic checks
def lame_exact(r, E, nu, p, a, b):
    """Plane-strain Lamé cylinder under internal pressure p: u_r(r)."""
    A = p * a * a / (b * b - a * a)
    B = p * a * a * b * b / (b * b - a * a)
    return (1 + nu) / E * ((1 - 2 * nu) * A * r + B / r)


def check_lame():
    """u_r of the Lamé cylinder at two spacings (error and observed order), and N_z."""
    rows, errors, hs = [], [], (0.05, 0.025)
    for h in hs:
        d = scene("lame")
        d["regions"][0]["seeding"]["h"] = h
        r = _run(d)
        m = d["materials"]["steel"]
        p = d["bcs"][2]["p"]
        exact = lame_exact(r.seeds[:, 0], m["E"], m["nu"], p, 1.0, 2.0)
        errors.append(np.abs(r.u[:, 0] - exact).max() / exact.max())
        N = r.summary["sections"]["axial"]["N"]
        rows.append(_row(f"lame h={h:g}", "max |u_r - exact| / u_r max", errors[-1], 0.0, 1.0,
                         0.6 * h**2, particles=r.summary["particles"]))
        rows.append(_row(f"lame h={h:g}", "axial N / (nu p a^2)", N / (m["nu"] * p), 1.0, 1.0,
                         1e-8))
    order = math.log(errors[0] / errors[1]) / math.log(hs[0] / hs[1])
    rows.append(_row("lame", "observed order of u_r", order, 2.0, 1.0, 0.5))
    return rows


def face_mean_displacement(problem, solution, tag):
    """Area-weighted mean over the free faces ``tag`` of each owner's rigid motion at the face
    centroid, u + theta x (c_f - x): the displacement of the face itself, not of the seeds
    half a cell inside it."""
    m = problem.model
    f = problem.faces(tag)
    A = m.face_cell[f]
    arm = m.face_c[f] - m.x[A]
    u, th = solution.u[A], solution.theta[A]
    if m.dim == 3:
        u = u + np.cross(th, arm)
    else:
        u = u + th[:, None] * np.stack([-arm[:, 1], arm[:, 0]], axis=1)
    w = m.face_S[f]
    return (w[:, None] * u).sum(0) / w.sum()


def check_cantilever():
    """Tip deflection against Timoshenko's beam; midspan Q and M against statics."""
    d = scene("cantilever")
    r = _run(d)
    m = d["materials"]["steel"]
    E, nu = m["E"], m["nu"]
    x0, y0, L, H = d["regions"][0]["rectangle"]
    t = d.get("thickness", 1.0)
    tau = -d["bcs"][1]["t"][1]
    P = tau * H * t
    I, A, G = t * H**3 / 12, H * t, E / (2 * (1 + nu))
    delta = P * L**3 / (3 * E * I) + P * L / (5 / 6 * G * A)
    value = -face_mean_displacement(r.problem, r.solution, "tip")[1]
    sec = r.summary["sections"]["midspan"]
    return [_row("cantilever", "tip deflection / Timoshenko", value / delta, 1.0, 1.0, 0.008,
                 particles=r.problem.model.n_particles),
            _row("cantilever", "midspan Q / (-P)", sec["Q"] / -P, 1.0, 1.0, 1e-8),
            _row("cantilever", "midspan M / (-P L/2)", sec["M"] / (-P * L / 2), 1.0, 1.0, 1e-8)]


def check_girkmann(junction=0.01, far=0.05, layers=6):
    """Q and M at the junction on a coarse Girkmann mesh, against Devloo et al. (2013)."""
    r = G.run(junction_size=junction, size=far, layers=layers)
    Q_REF, M_REF = G.REFERENCE["Q"], G.REFERENCE["M"]
    tag = f"girkmann h={junction:g}/{far:g}"
    return [_row(tag, "Q (N/m)", r["Q"], Q_REF, abs(Q_REF), 0.01, particles=r["particles"]),
            _row(tag, "M (N m/m)", r["M"], M_REF, abs(M_REF), 0.03)]


# ----------------------------------------------------------------- 3D (dem_static.solid)
def check_solid_patch():
    """3D affine patch on random Lloyd cells (consistent law), tractions sigma n on the box,
    one particle held: max |u - G x| / (|G| L), nu = 0.25 and 0.45."""
    from meshing.solid import Random, box

    from .problem import Problem
    from .solid import build_model3d
    from .solvers import solve
    from .solid.testing import affine_field
    G3 = np.array([[1.0, 0.4, -0.3], [-0.2, -0.7, 0.5], [0.6, 0.1, 0.8]]) * 1e-3
    tess = box((0, 0, 0), (1, 1, 1), Random(0.2, lloyd=10))
    rows = []
    for nu in (0.25, 0.45):
        m = build_model3d(tess, Material(1.0, nu))
        p = Problem(m)
        E3 = 0.5 * (G3 + G3.T)
        sig = m.lam[0] * np.trace(E3) * np.eye(3) + 2.0 * m.mu[0] * E3
        for tag in m.tags:
            p.traction(tag, m.face_n[p.faces(tag)] @ sig.T)
        u0, t0 = affine_field(m, G3)
        p.fix_field([0], u0[:1], t0[:1])
        s = solve(p, "direct")
        err = np.abs(s.u - u0).max() / np.abs(G3).max()
        rows.append(_row(f"3d patch lloyd nu={nu:g}", "max |u - G x| / (|G| L)", err, 0.0, 1.0,
                         1e-10, particles=m.n_particles))
    return rows


def check_solid_lame():
    """Lame cylinder as an extruded quarter annulus (plane strain by symmetry planes):
    max |u_r - exact| / u_r max at h = 0.2, 0.1 and the observed order."""
    from meshing import Arc, Layered, Region, Scene, Segment, tessellate
    from meshing.solid import extrude

    from .problem import Problem
    from .solid import build_model3d
    from .solvers import solve
    a, b, E, nu, pin = 1.0, 2.0, 1.0, 0.3, 1e-3
    errors, hs, rows = [], (0.2, 0.1), []
    for h in hs:
        edges = [Segment((a, 0), (b, 0), "bottom"), Arc((0, 0), b, 0, np.pi / 2, "outer"),
                 Segment((0, b), (0, a), "left"), Arc((0, 0), a, np.pi / 2, 0, "inner")]
        t2 = tessellate(Scene([Region("wall", edges, seeding=Layered(max(2, round((b - a) / h)),
                                                                      h=h, sides=(3, 1)))]))
        m = build_model3d(extrude(t2, 2 * h, 2), Material(E, nu))
        p = Problem(m)
        for tag in ("bottom", "left", "back", "front"):
            p.symmetry(tag)
        p.pressure("inner", pin)
        s = solve(p, "direct")
        r = np.hypot(m.x[:, 0], m.x[:, 1])
        ur = (s.u[:, 0] * m.x[:, 0] + s.u[:, 1] * m.x[:, 1]) / r
        A = (1 + nu) * (1 - 2 * nu) * pin * a * a / (E * (b * b - a * a))
        B = (1 + nu) * pin * a * a * b * b / (E * (b * b - a * a))
        exact = A * r + B / r
        errors.append(np.abs(ur - exact).max() / np.abs(exact).max())
        rows.append(_row(f"3d lame h={h:g}", "max |u_r - exact| / u_r max", errors[-1], 0.0,
                         1.0, 0.01, particles=m.n_particles))
    order = np.log(errors[0] / errors[1]) / np.log(hs[0] / hs[1])
    rows.append(_row("3d lame", "observed order of u_r", order, 2.0, 1.0, 0.5))
    return rows


# tip deflection / Timoshenko of the fully clamped b x b x 8b beam, nu = 0.3, by scikit-fem
# P2 tetrahedra: 0.9909 (6 hexes across), 0.9912 (8 across), converging to about 0.992
CLAMPED_TIP = 0.992


def check_solid_cantilever():
    """Cantilever of square section, 6 cells across, L/b = 8, nu = 0.3, zmin fully clamped:
    the area-mean deflection of the tip face against the converged P2 finite-element model
    of the same clamped beam (CLAMPED_TIP of Timoshenko's deflection)."""
    from meshing.solid import Cubic, box

    from .problem import Problem
    from .solid import build_model3d
    from .solvers import solve
    E, nu, bb, P, n = 1.0, 0.3, 1.0, 1e-4, 6
    L = 8.0 * bb
    m = build_model3d(box((0, 0, 0), (bb, bb, L), Cubic(bb / n)), Material(E, nu))
    p = Problem(m)
    p.prescribe("zmin", (0.0, 0.0, 0.0))
    p.traction("zmax", (0.0, P / bb**2, 0.0))
    s = solve(p, "amg", tol=1e-10)
    I, Gm = bb**4 / 12, E / (2 * (1 + nu))
    kappa = 10 * (1 + nu) / (12 + 11 * nu)
    exact = P * L**3 / (3 * E * I) + P * L / (kappa * Gm * bb * bb)
    ratio = face_mean_displacement(p, s, "zmax")[1] / exact
    # the fully clamped root holds the Poisson contraction that beam theory lets free: a P2
    # finite-element model of the same beam converges to CLAMPED_TIP x Timoshenko
    return [_row("3d cantilever 6 across", "tip deflection / P2 FEM of the clamped beam",
                 ratio / CLAMPED_TIP, 1.0, 1.0, 0.01,
                 particles=m.n_particles, iterations=s.info["iterations"])]


# ------------------------------------------------- irregular cells and curved boundaries
def _quiet_run(data):
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return _run(data)


def patch_lloyd_scene(mode, nu, h=0.1):
    """Affine patch on Lloyd cells through a scene: the exact tractions sigma.n on the four
    sides, rigid modes held at the particle nearest the centre (constraint by gradient)."""
    x0 = 1.0 if mode == "axisymmetric" else 0.0
    G = [[3e-3, 0.0], [0.0, -2e-3]] if mode == "axisymmetric" else [[3e-3, 1e-3],
                                                                     [-5e-4, -2e-3]]
    Gm = np.array(G)
    eps = 0.5 * (Gm + Gm.T)
    E = 2e9
    lam, mu = E * nu / ((1 + nu) * (1 - 2 * nu)), E / (2 * (1 + nu))
    if mode == "plane_stress":
        lam = 2 * lam * mu / (lam + 2 * mu)
    tr = np.trace(eps) + (Gm[0, 0] if mode == "axisymmetric" else 0.0)
    sig = 2 * mu * eps + lam * tr * np.eye(2)
    t = {"bottom": -sig[:, 1], "right": sig[:, 0], "top": sig[:, 1], "left": -sig[:, 0]}
    d = {"mode": mode, "materials": {"m": {"E": E, "nu": nu}},
         "regions": [{"name": "block", "material": "m", "rectangle": [x0, 0.0, x0 + 1, 1.0],
                      "seeding": {"type": "random", "h": h, "lloyd": 10}}],
         "bcs": [{"tag": k, "type": "traction", "t": v.tolist()} for k, v in t.items()],
         "constraints": [{"near": [x0 + 0.5, 0.5], "gradient": G,
                          "dofs": ["uy"] if mode == "axisymmetric" else ["ux", "uy", "theta"]}]}
    return d, Gm, sig


def check_patch_lloyd():
    """Affine patch on Lloyd cells (consistent law, the default), nu = 0.25, 0.45, 0.49, in the
    three modes: displacements and particle stresses exact to round-off."""
    rows = []
    for mode in ("plane_strain", "plane_stress", "axisymmetric"):
        for nu in (0.25, 0.45, 0.49):
            d, Gm, sig = patch_lloyd_scene(mode, nu)
            r = _quiet_run(d)
            U = r.seeds @ Gm.T
            err_u = np.abs(r.u - U).max() / np.abs(U).max()
            err_s = np.abs(r.stress[:, :3] - sig[[0, 1, 0], [0, 1, 1]]).max() / np.abs(sig).max()
            rows.append(_row(f"patch lloyd {mode} nu={nu:g}", "max u, stress error (rel)",
                             max(err_u, err_s), 0.0, 1.0, 1e-9,
                             particles=r.summary["particles"]))
    return rows


def lame_stress_error(r, stress=None) -> float:
    """Largest particle stress error of a Lamé run over p (all components, hoop included),
    of its particle stresses or of ``stress`` (N, nc) given at the seeds."""
    x = r.seeds
    sig = r.stress if stress is None else stress
    if r.spec.mode == "axisymmetric":
        srr, stt = C.lame_stress(np.c_[x[:, 0], 0 * x[:, 0]])
        szz = r.spec.region_material["wall"].nu * (srr + stt)       # plane strain along z
        return float(max(np.abs(sig[:, 0] - srr).max(), np.abs(sig[:, 1] - szz).max(),
                         np.abs(sig[:, 3] - stt).max()) / C.P)
    return float(np.abs(sig - C.lame_stress_xy(x)).max() / C.P)


def lame_u_error(r) -> float:
    """Largest displacement error of a plane-strain Lamé quarter run over max |u_exact|."""
    m = r.spec.region_material["wall"]
    x = r.seeds
    rho = np.hypot(*x.T)
    ur = lame_exact(rho, m.E, m.nu, C.P, C.A, C.B)
    return float(np.abs(r.u - ur[:, None] * x / rho[:, None]).max() / ur.max())


def kirsch_line_error(r) -> float:
    """Largest particle stress error (all components, over sigma_0) of the cells with a face
    on the symmetry line x = 0 (tag "left") of a Kirsch run."""
    m = r.problem.model
    line = np.unique(m.face_cell[m.face_tag == m.tags.index("left")])
    return float(np.abs(r.stress[line] - C.kirsch_stress(r.seeds[line])).max() / C.S0)


def kirsch_error(r) -> float:
    """Largest particle stress error of a Kirsch run, every particle and component, over
    sigma_0."""
    return float(np.abs(r.stress - C.kirsch_stress(r.seeds)).max() / C.S0)


def check_lame_curved():
    """Stresses of the Lamé cylinder with curved boundaries and irregular cells.

    - plane-strain quarter annulus, layered seeding along the arcs with the default chord
      rule (one chord per boundary cell): largest particle stress error at two spacings and
      its order (measured 8.0e-4, 2.0e-4: order 2.0);
    - graded random cells (consistent law, nu = 0.3) refined towards r = a (h_near = h/3,
      rate 0.25): the axisymmetric slice (measured 1.1e-2 at 264 particles, 6.0e-3 at 966:
      order 0.9);
    - the plane-strain quarter annulus on graded random cells with 40 Lloyd iterations and the
      size field that follows the stress gradient (gallery.curved.LAME_GRADING: h = 0.0105 m
      at r = a growing at 0.05 to 0.06 m), reporting ``particle_stress = "recovered"`` (the
      2-ring recovered field at the seeds, :func:`dem_static.recovery.seed_stress`), on each
      of the random seeds 0-3: the issue's goal, the largest particle stress error below 1 %
      of p at ~3 400 particles (measured 0.36 % ... 0.47 %; the Love-Weber cell averages
      0.72 % ... 0.81 %); the same field twice coarser (~850 particles, measured 1.2e-2) and
      the observed order on seed 0 (1.77; the row checks >= 1). Over 835 ... 28 000
      particles (seeds 0-7) the orders fitted over all levels are 1.30 ... 1.47 (Love-Weber
      0.75 ... 0.91: the worst cell's c = e / (h |grad sigma|) is the extreme of a per-cell
      spread that grows with the number of cells; verification/graded_study.py,
      verification/particle_stress_study.py);
    - the quarter annulus on conforming graded cells (measured 2.3e-2 at 1232 particles).
    """
    rows, errs = [], []
    for h in (0.05, 0.025):
        r = _quiet_run(C.lame_quarter(h, None, "layered"))
        errs.append(lame_stress_error(r))
        rows.append(_row(f"lame arcs layered h={h:g}", "max |sigma - exact| / p", errs[-1],
                         0.0, 1.0, 1.5 * 0.8e-3 * (h / 0.05) ** 2,
                         particles=r.summary["particles"]))
    rows.append(_row("lame arcs layered", "observed order of max stress", math.log(
        errs[0] / errs[1]) / math.log(2), 2.0, 1.0, 0.5))
    errs = []
    for h in (0.05, 0.025):
        r = _quiet_run(C.lame_axisymmetric(h, h / 3, "random"))
        errs.append(lame_stress_error(r))
        rows.append(_row(f"lame graded random axi h={h:g}", "max |sigma - exact| / p",
                         errs[-1], 0.0, 1.0, 0.015 if h == 0.05 else 0.008,
                         particles=r.summary["particles"]))
    order = math.log(errs[0] / errs[1]) / math.log(2)
    rows.append(_row("lame graded random axi", "observed order >= 0.6", min(order, 1.0), 1.0,
                     1.0, 0.4))
    coarse = _quiet_run(lame_graded(0.5, seed=0))
    e0, n0 = lame_stress_error(coarse), coarse.summary["particles"]
    rows.append(_row("lame graded plane coarse", "max |sigma - exact| / p", e0, 0.0, 1.0,
                     0.02, particles=n0))
    for seed in (0, 1, 2, 3):
        r = _quiet_run(lame_graded(1.0, seed=seed))
        e, n = lame_stress_error(r), r.summary["particles"]
        rows.append(_row(f"lame graded plane seed {seed}", "max |sigma - exact| / p", e, 0.0,
                         1.0, 0.01, particles=n))
        if seed == 0:
            order = math.log(e0 / e) / math.log(math.sqrt(n / n0))
            rows.append(_row("lame graded plane", "observed order >= 1", min(order, 1.0),
                             1.0, 1.0, 0.0))
    r = _quiet_run(C.lame_quarter(0.05, 0.05 / 3, "conforming"))
    rows.append(_row("lame quarter conforming", "max |sigma - exact| / p",
                     lame_stress_error(r), 0.0, 1.0, 0.03, particles=r.summary["particles"]))
    return rows


def lame_graded(k=1.0, seed=0, particle_stress="recovered") -> dict:
    """The plane-strain Lamé quarter on graded random cells (40 Lloyd iterations) with the
    gradient-following size field LAME_GRADING made k times finer, reporting the
    ``particle_stress`` (default the 2-ring recovered field at the seeds,
    :func:`dem_static.recovery.seed_stress`; "love_weber": the cell averages)."""
    h_far, h_near, rate = C.scaled(C.LAME_GRADING, k)
    d = C.lame_quarter(h_far, h_near, "random", lloyd=C.GRADED_LLOYD, rate=rate, seed=seed)
    d["particle_stress"] = particle_stress
    return d


def kirsch_graded(k=1.0, seed=0) -> dict:
    """The Kirsch plate on graded random cells (40 Lloyd iterations) with the
    gradient-following size field KIRSCH_GRADING made k times finer."""
    h_far, h_near, rate = C.scaled(C.KIRSCH_GRADING, k)
    return C.kirsch(h_far, h_near, "random", rate=rate, lloyd=C.GRADED_LLOYD, seed=seed)


def check_kirsch(seed=0):
    """Plate with a hole (Kirsch), exact infinite-plate tractions on the outer edges given as
    expressions, graded random cells (40 Lloyd iterations) with the size field that follows
    the stress gradient (gallery.curved.KIRSCH_GRADING: h = 0.0006 m at the hole growing at
    0.06 to 0.05 m): the issue's 1 % on sigma_xx at the particle nearest the hole's top
    against the exact field at its seed, on the recovered surface stress there
    (:func:`dem_static.recovery.surface_stress`) against the exact 3 sigma_0-field at the
    face, on the largest particle stress error of the cells along the symmetry line x = 0
    (every cell with a face on it) and on the largest error of every particle (both over
    sigma_0). Measured (~6 700 particles, random seeds 0-15): every particle 0.56 % ...
    0.83 %, line 0.29 % ... 0.49 %, hole particle 0.01 % ... 0.09 %
    (verification/graded_study.py; the former field, h = 0.0007 m growing at 0.05 to 0.02 m
    with 10 Lloyd iterations, gave 0.81 % ... 1.13 % for every particle at ~8 900)."""
    from .recovery import recover, surface_stress
    r = _quiet_run(kirsch_graded(1.0, seed))
    x = r.seeds
    exact = C.kirsch_stress(x)
    i = int(np.argmin(np.hypot(x[:, 0], x[:, 1] - C.HOLE)))
    p = r.problem
    hole = p.faces("hole")
    c = p.model.face_c[hole]
    k = int(np.argmin(np.hypot(c[:, 0], c[:, 1] - C.HOLE)))
    surf = surface_stress(p, recover(p, r.solution, r.love_weber_stress), hole[[k]])[0, 0]
    n = r.summary["particles"]
    return [_row("kirsch", "particle sigma_xx at hole / 3 s0", r.stress[i, 0] / (3 * C.S0),
                 exact[i, 0] / (3 * C.S0), 1.0, 0.01, particles=n),
            _row("kirsch", "surface sigma_xx at hole / 3 s0", surf / (3 * C.S0),
                 C.kirsch_stress(c[[k]])[0, 0] / (3 * C.S0), 1.0, 0.01, particles=n),
            _row("kirsch", "max error on x = 0 / s0", kirsch_line_error(r), 0.0, 1.0, 0.01,
                 particles=n),
            _row("kirsch", "max error anywhere / s0", kirsch_error(r), 0.0, 1.0, 0.01,
                 particles=n)]


CHECKS = {"patch": check_patch, "patch_lloyd": check_patch_lloyd,
          "lame_curved": check_lame_curved, "kirsch": check_kirsch, "patch_affine": check_patch_affine,
          "patch_axisymmetric": check_axisymmetric_patch, "lame": check_lame,
          "cantilever": check_cantilever, "girkmann": check_girkmann,
          "solid_patch": check_solid_patch, "solid_lame": check_solid_lame,
          "solid_cantilever": check_solid_cantilever}


def run_checks(only=None, progress=None) -> list[dict]:
    """Run the checks (all, or the names in ``only``); one dict per row, with its time."""
    stages = Stages(progress)
    rows = []
    for name, func in CHECKS.items():
        if only is not None and name not in only:
            continue
        new = stages.run(name, func)
        for row in new:
            row.setdefault("time", stages.times[name] / len(new))
        rows.extend(new)
    return rows


def format_table(rows) -> str:
    """The rows as a fixed-width table plus a one-line verdict."""
    head = f"{'check':<26} {'quantity':<34} {'value':>13} {'reference':>11} {'error':>9} " \
           f"{'tol':>8}  ok"
    lines = [head, "-" * len(head)]
    for r in rows:
        lines.append(f"{r['check']:<26} {r['quantity']:<34} {r['value']:>13.6g} "
                     f"{r['reference']:>11.6g} {r['error']:>9.2e} {r['tol']:>8.1e}  "
                     f"{'yes' if r['passed'] else 'NO'}")
    failed = sum(not r["passed"] for r in rows)
    total = sum(r.get("time", 0.0) for r in rows)
    lines.append(f"{len(rows) - failed}/{len(rows)} passed in {total:.1f} s"
                 + (f"; {failed} FAILED" if failed else ""))
    return "\n".join(lines)

"""Consistency where a user puts a boundary or an interface (issue 24, item 0): the errors
before and after, consistent law.

1. Walls: the affine field g = G x prescribed by walls on every edge of a random Lloyd square
   (plane strain, plane stress, axisymmetric; nu = 0.3; h = 0.1, 0.05, 0.025), largest
   particle-stress error over |sigma|max, interior and boundary cells. "before" is the wall
   target g(c_f) (``prescribe(..., gradient=0)``: the half-link aims at the centroid value),
   "after" the target of laws/consistent.py (C10).
   A clamp (g = 0, no gradient) on one edge of a simple-shear state: the target cannot see
   the clamp's unknown shear strain (rows before / after / with the exact gradient given).
2. 3D walls: the same on the six faces of a random Lloyd box (laws/solid_consistent.py (S7)).
3. Point forces: a block [0, 2] x [0, 1] clamped on its left edge, a force at P = (1.537,
   0.613) (plane stress, h = 0.1, seeds 0-3). "before": the force at the nearest seed;
   "after": ``Problem.point_load`` (the cell holding P, with the moment of the offset). The
   moment across the cut x = 1 against statics (relative), and the far stress: the particle
   stresses of the band 0.4 < x < 0.8 fitted linearly in y, before against after on the same
   cells, over the band's largest stress (the error of the nearest-seed load against the load
   at its point).
4. Material interfaces: two regions joined along y = 0.5, tractions of the piecewise-uniform
   state (sigma_yy, sigma_xy continuous, eps_xx matched); largest particle-stress error over
   the load, aligned lattice and random cells, without (C11) (the flexion law of
   laws/consistent.py, patched out) and with it.
5. nu -> 1/2 (not changed): the plane-strain Lame quarter annulus on graded random cells,
   largest particle-stress error over p for nu = 0.3 ... 0.4999.

    python3 -m verification.consistency_study [--quick] [--write]

``--write`` writes verification/results/consistency_study.json (docs/stresses.md quotes it);
without it the study prints only. About 2 minutes.
"""

from __future__ import annotations

import argparse
import json
import warnings
from pathlib import Path

import numpy as np

RESULTS = Path(__file__).resolve().parent / "results" / "consistency_study.json"
SIDES = ("bottom", "right", "top", "left")
COMPONENTS_2D = [(0, 0), (1, 1), (0, 1)]
COMPONENTS_3D = [(0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1)]


def split_error(m, err):
    boundary = np.zeros(m.n_particles, bool)
    boundary[m.face_cell] = True
    return float(err[~boundary].max()), float(err[boundary].max())


def walls_before_after(m, tags, G, sigma, components):
    """The affine field u = G x prescribed by walls on ``tags``, without its gradient (the
    former wall target, ``before``) and with it (C10 / S7, ``after``): the largest particle
    stress error over |sigma|max, interior and boundary cells."""
    from dem_static import Problem, particle_stress, solve
    row = {}
    for label, grad in (("before", np.zeros_like(G)), ("after", None)):
        p = Problem(m)
        for tag in tags:
            p.prescribe(tag, lambda x: x @ G.T, gradient=grad)
        st = particle_stress(p, solve(p, "direct"))
        err = np.max([np.abs(st[:, k] - sigma[a, b]) for k, (a, b) in
                      enumerate(components)], axis=0) / np.abs(sigma).max()
        row[f"{label}_interior"], row[f"{label}_boundary"] = split_error(m, err)
    return row


# ------------------------------------------------------------------------ 1. walls (2D)
def walls_2d(mode, h, nu=0.3):
    from dem_static import Material, build_model
    from dem_static.gallery.lattices import affine_stress, block
    axi = mode == "axisymmetric"
    t = block("random", h, x0=1.0 if axi else 0.0, lloyd=10, seed=0)
    m = build_model(t, Material(2.0e9, nu), mode, volumetric="consistent")
    G = (np.array([[3e-3, 0.0], [0.0, -2e-3]]) if axi
         else np.array([[3e-3, 1e-3], [-5e-4, -2e-3]]))
    sigma, _ = affine_stress(m, G)
    return dict(h=h, N=m.n_particles, **walls_before_after(m, SIDES, G, sigma, COMPONENTS_2D))


def clamp_2d(mode="plane_strain", h=0.1, nu=0.3):
    """A clamp (g = 0 given as a vector: no gradient) on the bottom edge and g = G x on the
    others, G = [[0, a], [0, b]] (u = 0 on y = 0: simple shear and stretch): the wall target
    knows the clamp's strain only if its gradient is given."""
    from dem_static import Material, Problem, build_model, particle_stress, solve
    from dem_static.gallery.lattices import block
    m = build_model(block("random", h, lloyd=10, seed=0), Material(2.0e9, nu), mode,
                    volumetric="consistent")
    G = np.array([[0.0, 2e-3], [0.0, -1e-3]])
    E = 0.5 * (G + G.T)
    sigma = 2.0 * m.mu[0] * E + m.lam[0] * np.trace(E) * np.eye(2)
    row = dict(h=h, N=m.n_particles)
    for label, grad in (("before", np.zeros((2, 2))), ("after", None), ("given", G)):
        p = Problem(m)
        p.prescribe("bottom", (0.0, 0.0), gradient=grad)
        for tag in SIDES[1:]:
            p.prescribe(tag, lambda x: x @ G.T, gradient=None if label != "before" else grad)
        st = particle_stress(p, solve(p, "direct"))
        err = np.max([np.abs(st[:, k] - sigma[a, b]) for k, (a, b) in
                      enumerate(COMPONENTS_2D)], axis=0) / np.abs(sigma).max()
        row[f"{label}_interior"], row[f"{label}_boundary"] = split_error(m, err)
    return row


# ------------------------------------------------------------------------ 2. walls (3D)
def walls_3d(h, nu=0.3):
    from dem_static import Material
    from dem_static.solid import build_model3d
    from meshing.solid import Random, box
    m = build_model3d(box((0, 0, 0), (1, 1, 1), Random(h, lloyd=15)), Material(1.0, nu))
    G = np.array([[1.0, 0.4, -0.3], [-0.2, -0.7, 0.5], [0.6, 0.1, 0.8]]) * 1e-3
    E = 0.5 * (G + G.T)
    sigma = m.lam[0] * np.trace(E) * np.eye(3) + 2.0 * m.mu[0] * E
    return dict(h=h, N=m.n_particles, **walls_before_after(m, m.tags, G, sigma, COMPONENTS_3D))


# ------------------------------------------------------------------------ 3. point forces
POINT, FORCE = np.array([1.537, 0.613]), np.array([2.0e3, -1.0e3])


def point_force_case(seed, how, h=0.1):
    from dem_static import Material, Problem, build_model, particle_stress, solve
    from dem_static.gallery.lattices import block
    from dem_static.post import section_resultants
    m = build_model(block("random", h, width=2.0, height=1.0, lloyd=10, seed=seed),
                    Material(1.0e9, 0.3), "plane_stress")
    p = Problem(m)
    p.prescribe("left", (0.0, 0.0))
    if how == "before":
        k = int(np.argmin(np.hypot(*(m.x - POINT).T)))
        p.point_force(k, FORCE)
    else:
        k = p.point_load(POINT, FORCE)
    s = solve(p)
    r = section_resultants(p, s, [(1.0, -0.1), (1.0, 1.1)], (1.0, 0.5))
    exact = (POINT[0] - 1.0) * FORCE[1] - (POINT[1] - 0.5) * FORCE[0]
    band = (m.x[:, 0] > 0.4) & (m.x[:, 0] < 0.8)
    st = particle_stress(p, s)[band]
    A = np.column_stack([np.ones(band.sum()), m.x[band, 1] - 0.5])
    fit = np.linalg.lstsq(A, st, rcond=None)[0]               # (2, 3): value, slope
    y = np.linspace(0.0, 1.0, 11) - 0.5
    far = np.column_stack([np.ones_like(y), y]) @ fit            # (11, 3) along the band
    return dict(offset_h=float(np.hypot(*(m.x[k] - POINT)) / h),
                moment=float(abs(r.moment - exact) / abs(exact)), far=far,
                scale=float(np.abs(st).max()))


def point_forces(seeds):
    out = dict(offset_h=[], moment_before=[], moment_after=[], far=[])
    for s in seeds:
        before, after = point_force_case(s, "before"), point_force_case(s, "after")
        out["offset_h"].append(after["offset_h"])
        out["moment_before"].append(before["moment"])
        out["moment_after"].append(after["moment"])
        out["far"].append(float(np.abs(before["far"] - after["far"]).max() / after["scale"]))
    return out


# ------------------------------------------------------------------------ 4. interfaces
def interface_tess(kind, h=0.05, seed=1):
    from meshing import Lattice, RandomSeeding, Region, Scene, rectangle, tessellate
    def seeding(s):
        return (RandomSeeding(h=h, lloyd=10, seed=s) if kind == "random"
                else Lattice("square", h=h))
    return tessellate(Scene([
        Region("a", rectangle(0, 0, 1, 0.5, tags=("bottom", "right", None, "left")),
               seeding=seeding(seed)),
        Region("b", rectangle(0, 0.5, 1, 1, tags=(None, "right", "top", "left")),
               seeding=seeding(seed + 1))]))


def piecewise_state(E, nu, s_yy, s_xy, e_xx):
    """G (u = G x) and sigma of one side, plane strain, for the shared sigma_yy, sigma_xy and
    eps_xx (u_y,x = 0 on both sides: the tangential derivatives match)."""
    mu = E / (2 * (1 + nu))
    lam = E * nu / ((1 + nu) * (1 - 2 * nu))
    e_yy = (s_yy - lam * e_xx) / (lam + 2 * mu)
    G = np.array([[e_xx, s_xy / mu], [0.0, e_yy]])
    return G, lam * (e_xx + e_yy) * np.eye(2) + mu * (G + G.T)


def without_c11(model):
    """No link with a rotation jump: the flexion law before (C11)."""
    return np.zeros(0), np.zeros(0, np.int64)


def interface_case(kind, mats, load, before=False):
    """Largest particle-stress error over the load, with (C11) or without it (``before``)."""
    from unittest import mock
    if before:
        with mock.patch("dem_static.laws.interface_rotation", without_c11):
            return interface_case(kind, mats, load)
    from dem_static import Material, Problem, build_model, particle_stress, solve
    m = build_model(interface_tess(kind), {"a": Material(*mats[0]), "b": Material(*mats[1])},
                    "plane_strain", volumetric="consistent")
    (G1, s1), (G2, s2) = (piecewise_state(*mat, *load) for mat in mats)
    c2 = (G1 - G2) @ np.array([0.0, 0.5])
    U = np.where((m.region == 1)[:, None], m.x @ G2.T + c2, m.x @ G1.T)
    p = Problem(m)
    for tag in SIDES:
        normal = m.face_n[p.faces(tag)]
        p.traction(tag, lambda x, n=normal: np.where((x[:, 1] > 0.5)[:, None], n @ s2.T,
                                                     n @ s1.T))
    a = int(np.argmin(np.hypot(*(m.x - [0.5, 0.25]).T)))
    p.fix(a, "ux", U[a, 0])
    p.fix(a, "uy", U[a, 1])
    p.fix(a, "theta", 0.5 * (G1[1, 0] - G1[0, 1]))     # a is in region "a" (y < 0.5)
    st = particle_stress(p, solve(p, "direct"))
    sig = np.where((m.region == 1)[:, None, None], s2, s1)
    scale = max(abs(load[0]), abs(load[1]), np.abs(s1).max())
    err = np.max([np.abs(st[:, k] - sig[:, a_, b_]) for k, (a_, b_) in
                  enumerate(COMPONENTS_2D)], axis=0) / scale
    return dict(N=m.n_particles, stress=float(err.max()))


INTERFACE_CASES = [
    ("E ratio 3, normal", ((1e9, 0.3), (3e9, 0.3)), (1e6, 0.0, 3e-4)),
    ("E ratio 3, normal, eps_xx = 0", ((1e9, 0.3), (3e9, 0.3)), (1e6, 0.0, 0.0)),
    ("E ratio 3, shear", ((1e9, 0.3), (3e9, 0.3)), (0.0, 1e6, 0.0)),
    ("E ratio 3, nu = 0, shear", ((1e9, 0.0), (3e9, 0.0)), (0.0, 1e6, 0.0)),
    ("E ratio 3, nu = 0, normal", ((1e9, 0.0), (3e9, 0.0)), (1e6, 0.0, 0.0)),
    ("nu 0.1 / 0.4, normal", ((1e9, 0.1), (1e9, 0.4)), (1e6, 0.0, 0.0)),
    ("E ratio 1e6, normal", ((1e9, 0.3), (1e15, 0.3)), (1e6, 0.0, 0.0)),
    ("E ratio 1e6, shear", ((1e9, 0.3), (1e15, 0.3)), (0.0, 1e6, 0.0)),
    ("nu 0.1 / 0.45, E ratio 3, shear", ((1e9, 0.1), (3e9, 0.45)), (0.0, 1e6, 0.0)),
]


def interface_case_3d(kind, nu, before=False):
    """3D: the two regions extruded three layers (h = 0.1), walls with the piecewise-affine
    shear field (sigma_xy = 1e6 across y = 0.5) on every face; the largest sigma_xy error over
    sigma_xy, with (S8) or without it (``before``)."""
    from unittest import mock
    if before:
        with mock.patch("dem_static.laws.solid.interface_rotation", without_c11), \
                mock.patch("dem_static.solid.forces.interface_rotation", without_c11):
            return interface_case_3d(kind, nu)
    from dem_static import Material, Problem, particle_stress, solve
    from dem_static.gallery.lattices import interface_shear_field
    from dem_static.solid import build_model3d
    from meshing.solid import extrude
    mats = ((1e9, nu), (3e9, nu))
    m = build_model3d(extrude(interface_tess(kind, h=0.1), 0.3, 3),
                      {"a": Material(*mats[0]), "b": Material(*mats[1])})
    field = interface_shear_field(mats)
    p = Problem(m)
    for tag in m.tags:
        if "|" not in tag:
            p.prescribe(tag, field)
    st = particle_stress(p, solve(p, "direct"))
    return dict(N=m.n_particles, stress=float(np.abs(st[:, 5] - 1e6).max() / 1e6))


# ------------------------------------------------------------------------ 5. nu -> 1/2
def lame_nu(nu, h_near):
    from dem_static.gallery.curved import polar_to_xy
    from dem_static import Material, Problem, build_model, particle_stress, solve
    from verification.consistent_study import A_IN, B_OUT, E, P, lame_tess
    from verification.lame import exact
    m = build_model(lame_tess("plane_strain", h_near), Material(E, nu), "plane_strain")
    prob = Problem(m)
    prob.pressure("inner", P)
    prob.roller("bottom", 0.0)
    prob.roller("left", 0.0)
    sol = solve(prob)
    r = np.hypot(*m.x.T)
    c, s = m.x[:, 0] / r, m.x[:, 1] / r
    ur, stt = exact(r, A_IN, B_OUT, P, E, nu)
    srr = 2 * P * A_IN ** 2 / (B_OUT ** 2 - A_IN ** 2) - stt
    ex = polar_to_xy(m.x, srr, stt)
    u_ex = ur[:, None] * np.column_stack([c, s])
    sig = particle_stress(prob, sol)
    return dict(nu=nu, N=m.n_particles, stress=float(np.abs(sig - ex).max() / P),
                u=float(np.abs(sol.u - u_ex).max() / np.abs(u_ex).max()))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="two wall levels, two seeds")
    ap.add_argument("--write", action="store_true",
                    help="write verification/results/consistency_study.json")
    args = ap.parse_args(argv)
    warnings.simplefilter("ignore")
    hs = (0.1, 0.05) if args.quick else (0.1, 0.05, 0.025)
    out = {"walls_2d": {}, "walls_3d": [], "interfaces": [], "nu": []}
    print("1. walls on every edge, affine g, random Lloyd square, nu = 0.3: "
          "max |sigma_i - sigma| / |sigma|max")
    print(f"{'mode':14s} {'N':>6s} | {'before: int':>11s} {'bnd':>9s} | {'after: int':>10s} "
          f"{'bnd':>9s}")
    for mode in ("plane_strain", "plane_stress", "axisymmetric"):
        rows = [walls_2d(mode, h) for h in hs]
        out["walls_2d"][mode] = rows
        for r in rows:
            print(f"{mode:14s} {r['N']:6d} | {r['before_interior']:11.2e} "
                  f"{r['before_boundary']:9.2e} | {r['after_interior']:10.2e} "
                  f"{r['after_boundary']:9.2e}")
    c = clamp_2d()
    out["clamp_2d"] = c
    print(f"clamp (g = 0) on the bottom, N {c['N']}: before {c['before_interior']:.2e} / "
          f"{c['before_boundary']:.2e}, after {c['after_interior']:.2e} / "
          f"{c['after_boundary']:.2e}, its gradient given {c['given_interior']:.2e} / "
          f"{c['given_boundary']:.2e} (interior / boundary)")
    print("\n2. walls on the six faces, random Lloyd box, nu = 0.3")
    for h in ((0.125,) if args.quick else (0.2, 0.125)):
        r = walls_3d(h)
        out["walls_3d"].append(r)
        print(f"{'3d':14s} {r['N']:6d} | {r['before_interior']:11.2e} "
              f"{r['before_boundary']:9.2e} | {r['after_interior']:10.2e} "
              f"{r['after_boundary']:9.2e}")
    seeds = range(2) if args.quick else range(4)
    pf = point_forces(seeds)
    out["point_forces"] = pf
    print("\n3. point force at P, clamped block, h = 0.1, seeds " + ", ".join(map(str, seeds)))
    print("  offset of P from the seed / h  " + " ".join(f"{x:8.2f}" for x in pf["offset_h"]))
    print("  moment at x = 1, before        " + " ".join(f"{x:8.1e}" for x in pf["moment_before"]))
    print("  moment at x = 1, after         " + " ".join(f"{x:8.1e}" for x in pf["moment_after"]))
    print("  far stress, before - after     " + " ".join(f"{x:8.1e}" for x in pf["far"]))
    print("\n4. material interfaces (plane strain, y = 0.5): max particle-stress error / load,"
          " before / after (C11)")
    for name, mats, load in INTERFACE_CASES:
        for kind in ("lattice", "random"):
            b, r = interface_case(kind, mats, load, before=True), interface_case(kind, mats, load)
            out["interfaces"].append(dict(case=name, mesh=kind, N=r["N"], before=b["stress"],
                                          stress=r["stress"]))
            print(f"  {name:30s} {kind:8s} N {r['N']:5d}  {b['stress']:.3e}  {r['stress']:.3e}")
    out["interfaces_3d"] = []
    for kind in ("lattice", "random"):
        b, r = interface_case_3d(kind, 0.3, before=True), interface_case_3d(kind, 0.3)
        out["interfaces_3d"].append(dict(mesh=kind, N=r["N"], before=b["stress"],
                                         stress=r["stress"]))
        print(f"  3D extruded, E ratio 3, shear  {kind:8s} N {r['N']:5d}  {b['stress']:.3e}  "
              f"{r['stress']:.3e}")
    print("\n5. Lame plane strain, graded random cells: max particle-stress error / p")
    for nu in (0.3, 0.49, 0.499, 0.4999):
        r = lame_nu(nu, 0.04 if args.quick else 0.02)
        out["nu"].append(r)
        print(f"  nu {nu:7.4f}  N {r['N']:6d}  stress {r['stress']:.3e}  u {r['u']:.2e}")
    out["nu_ratio_0499_over_03"] = out["nu"][2]["stress"] / out["nu"][0]["stress"]
    if args.write:
        RESULTS.write_text(json.dumps(out, indent=1) + "\n")
        print(f"\nwrote {RESULTS}")
    return out


if __name__ == "__main__":
    main()

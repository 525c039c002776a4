"""Side by side: the seed's volumetric law and the consistent one (dem_static/consistent.py).

(i) affine patch error on Lloyd cells, (ii) the Lamé thick cylinder under internal pressure
on graded random Lloyd cells (nu = 0.3; axisymmetric (r, z) section with rollers on z = 0, H
and a plane-strain quarter annulus with symmetry rollers): largest particle-stress error
(every particle, every component, relative to p), max displacement error, section resultant
error, observed orders; (iii) nonzeros per row of K and assembly time (median of 3).

    python3 -m verification.consistent_study [--quick] [--write]
"""

from __future__ import annotations

import math
import time
import warnings

import numpy as np

from dem_static import (Material, Problem, build_model, particle_stress, section_resultants,
                        solve)
from dem_static.assembly import assemble_stiffness
from dem_static.gallery.curved import polar_to_xy
from dem_static.gallery.lattices import block, neighbours, traction_patch
from meshing import (Arc, RandomSeeding, Refinement, Region, Scene, Segment, SizeField,
                     rectangle, tessellate)
from verification.lame import exact

LAWS = ("seed", "consistent")
E, NU, P = 1.0e9, 0.3, 1.0e6
A_IN, B_OUT, H_AXI = 1.0, 2.0, 0.5


# ------------------------------------------------------------------------ (i) patch
def patch_errors(mode, nu, law, h=0.05):
    t = block("random", h, x0=1.0 if mode == "axisymmetric" else 0.0, lloyd=10, seed=3)
    m = build_model(t, Material(1.0, nu), mode, volumetric=law)
    G = (np.array([[3e-3, 0.0], [0.0, -2e-3]]) if mode == "axisymmetric"
         else np.array([[3e-3, 1e-3], [-5e-4, -2e-3]]))
    out = []
    # (a) tractions sigma.n on every free face + rigid-mode constraints
    p, sigma, U, theta = traction_patch(m, G, ("bottom", "right", "top", "left"))
    s = solve(p)
    out.append(np.abs(s.u - U).max() / np.abs(U).max())
    # (b) two outer layers constrained
    fixed = neighbours(m, m.face_cell)
    free = np.setdiff1d(np.arange(m.n_particles), fixed)
    p = Problem(m)
    p.fix(fixed, "ux", U[fixed, 0])
    p.fix(fixed, "uy", U[fixed, 1])
    p.fix(fixed, "theta", theta)
    s = solve(p)
    out.append(np.abs(s.u[free] - U[free]).max() / np.abs(U).max())
    return out, m.n_particles


# ------------------------------------------------------------------------ (ii) Lamé
def lame_tess(mode, h_near, seed=0):
    if mode == "axisymmetric":
        f = SizeField(3 * h_near, (Refinement((A_IN, 0.0), h_near, 0.3, b=(A_IN, H_AXI)),))
        edges = rectangle(A_IN, 0.0, B_OUT, H_AXI, tags=("bottom", "outer", "top", "inner"))
    else:
        f = SizeField(2 * h_near, (Refinement((0.0, 0.0), 0.5 * h_near, 0.5 * h_near / A_IN),))
        edges = [Segment((A_IN, 0), (B_OUT, 0), "bottom"),
                 Arc((0, 0), B_OUT, 0, math.pi / 2, "outer"),
                 Segment((0, B_OUT), (0, A_IN), "left"),
                 Arc((0, 0), A_IN, math.pi / 2, 0, "inner")]
    return tessellate(Scene([Region("tube", edges, seeding=RandomSeeding(h=f, lloyd=10,
                                                                           seed=seed))]))


def lame_case(tess, mode, law):
    m = build_model(tess, Material(E, NU), mode, volumetric=law)
    prob = Problem(m)
    prob.pressure("inner", P)
    for tag in (("bottom", "top") if mode == "axisymmetric" else ("bottom", "left")):
        prob.roller(tag, 0.0)
    sol = solve(prob)
    x = m.x
    k = P * A_IN ** 2 / (B_OUT ** 2 - A_IN ** 2)
    if mode == "axisymmetric":
        r = x[:, 0]
        ur_ex, stt = exact(r, A_IN, B_OUT, P, E, NU)
        srr = 2 * k - stt
        ex = np.column_stack([srr, np.full_like(r, 2 * NU * k), 0 * r, stt])
        u_ex = np.column_stack([ur_ex, 0 * r])
    else:
        r = np.hypot(*x.T)
        c, s = x[:, 0] / r, x[:, 1] / r
        ur_ex, stt = exact(r, A_IN, B_OUT, P, E, NU)
        srr = 2 * k - stt
        ex = polar_to_xy(x, srr, stt)
        u_ex = ur_ex[:, None] * np.column_stack([c, s])
    sig = particle_stress(prob, sol)
    stress_err = float(np.abs(sig - ex).max() / P)
    u_err = float(np.abs(sol.u - u_ex).max() / np.abs(u_ex).max())
    # section resultant: the radial force across r = (a + b)/2 (axisymmetric: per radian,
    # exact sigma_rr(r) r H; plane strain: the cut y = x, exact int sigma_tt dr = k (b - a)
    # + k b^2 (1/a - 1/b) ... along the 45-degree line the normal force is the hoop resultant)
    if mode == "axisymmetric":
        rc = 0.5 * (A_IN + B_OUT)
        res = section_resultants(prob, sol, np.array([[rc, -1.0], [rc, H_AXI + 1.0]]),
                                 point=(rc, 0.0))
        srr_c = 2 * k - exact(rc, A_IN, B_OUT, P, E, NU)[1]
        section_err = abs(abs(res.N) - abs(srr_c * rc * H_AXI)) / (P * rc * H_AXI)
    else:
        cut = np.array([[0.0, 0.0], [2.0 * B_OUT, 2.0 * B_OUT]]) / math.sqrt(2.0)
        res = section_resultants(prob, sol, cut, point=(0.0, 0.0))
        rc = None
        hoop = k * (B_OUT - A_IN) + k * B_OUT ** 2 * (1 / A_IN - 1 / B_OUT)
        section_err = abs(abs(res.N) - hoop) / (P * (B_OUT - A_IN))
    # consistent law: the non-pairwise (stencil) part of the volumetric forces summed over
    # the particles on one side of the cut, relative to the section's normal force
    missing = 0.0
    if law == "consistent":
        from dem_static.forces import contact_forces
        pA = m.lam * contact_forces(prob, sol.vector).eps_v
        W = m.cons.link_w.copy()
        W[:, :2] -= 0.5 * m.S[:, None]
        coef = (pA[m.link_i] - pA[m.link_j])[:, None] * W
        fst = np.stack([np.bincount(m.cons.link_p.ravel(), (coef * m.n[:, k:k + 1]).ravel(),
                                    m.n_particles) for k in range(2)], 1)
        side = (m.x[:, 0] < rc) if mode == "axisymmetric" else (m.x[:, 1] > m.x[:, 0])
        missing = float(abs(fst[side].sum(0) @ res.normal) / abs(res.N))
    return dict(N=m.n_particles, stress=stress_err, u=u_err, section=section_err,
                missing=missing)


def orders(values, counts):
    v, n = np.asarray(values), np.asarray(counts, float)
    return np.log(v[:-1] / v[1:]) / np.log(np.sqrt(n[1:] / n[:-1]))   # per h ~ N^-1/2


# ------------------------------------------------------------------------ (iii) cost
def cost(tess, mode, law):
    m = build_model(tess, Material(E, NU), mode, volumetric=law)
    times = []
    for _ in range(3):
        t0 = time.perf_counter()
        K, _ = assemble_stiffness(m)
        times.append(time.perf_counter() - t0)
    return K.nnz / K.shape[0], float(np.median(times))


def main(quick=False):
    warnings.simplefilter("ignore")
    print("(i) affine patch on Lloyd cells (h = 0.05, lloyd = 10): max |u - u_exact| / max |u_exact|")
    print(f"{'mode':14s} {'nu':>5s} {'N':>5s} | {'seed (a)':>9s} {'seed (b)':>9s} | "
          f"{'cons. (a)':>9s} {'cons. (b)':>9s}")
    for mode in ("plane_strain", "plane_stress", "axisymmetric"):
        for nu in (0.25, 0.45, 0.49):
            row = [patch_errors(mode, nu, law) for law in LAWS]
            print(f"{mode:14s} {nu:5.2f} {row[0][1]:5d} | {row[0][0][0]:9.2e} {row[0][0][1]:9.2e}"
                  f" | {row[1][0][0]:9.2e} {row[1][0][1]:9.2e}")
    print("(a) tractions sigma.n on all free faces, (b) two outer layers constrained\n")
    levels = {"axisymmetric": (0.016, 0.008, 0.004, 0.002),
              "plane_strain": (0.08, 0.04, 0.02, 0.01)}
    if quick:
        levels = {k: v[:3] for k, v in levels.items()}
    for mode, hs in levels.items():
        print(f"(ii) Lamé cylinder, {mode}, graded random Lloyd cells, nu = 0.3")
        print(f"{'N':>6s} | {'seed: max stress/p':>18s} {'max u':>9s} {'section':>9s} | "
              f"{'consistent: stress/p':>20s} {'max u':>9s} {'section':>9s} {'missing':>9s}")
        rows = {law: [] for law in LAWS}
        tesses = [lame_tess(mode, h) for h in hs]
        for t in tesses:
            for law in LAWS:
                rows[law].append(lame_case(t, mode, law))
            a, b = rows["seed"][-1], rows["consistent"][-1]
            print(f"{a['N']:6d} | {a['stress']:18.3e} {a['u']:9.2e} {a['section']:9.2e} | "
                  f"{b['stress']:20.3e} {b['u']:9.2e} {b['section']:9.2e} {b['missing']:9.2e}")
        Ns = [r["N"] for r in rows["seed"]]
        for law in LAWS:
            print(f"  orders ({law:10s}) stress " + " ".join(
                f"{o:5.2f}" for o in orders([r["stress"] for r in rows[law]], Ns))
                + "   u " + " ".join(f"{o:5.2f}" for o in orders([r["u"] for r in rows[law]], Ns)))
        print(f"(iii) cost at N = {tesses[-2].n_cells}: " + ", ".join(
            f"{law}: {nz:.1f} nonzeros/row, assembly {1e3 * tm:.1f} ms"
            for law in LAWS for nz, tm in [cost(tesses[-2], mode, law)]) + "\n")


if __name__ == "__main__":
    from verification.common import parser
    ap = parser(__doc__)
    ap.add_argument("--quick", action="store_true", help="three Lamé levels instead of four")
    ap.add_argument("--write", action="store_true",
                    help="also store the tables as verification/results/consistent_study.txt")
    args = ap.parse_args()
    if args.write and args.quick:
        ap.error("--write stores the full tables: drop --quick")
    import contextlib
    import io
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        main(args.quick)
    print(buf.getvalue(), end="")
    if args.write:
        from verification.common import RESULTS
        (RESULTS / "consistent_study.txt").write_text(buf.getvalue())

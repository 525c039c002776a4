"""Where the largest particle stress errors of graded random (Lloyd) cells sit, how they
converge, and the size fields that keep them within 1 % (consistent law, nu = 0.3, issue 11
goals (a) and (b)).

Raw particle stress = the cell average of :func:`dem_static.post.particle_stress` (Love-Weber
of the spring forces plus the cell pressure p_A I, consistent.py C9), compared with the exact
field at the seed; the Lamé tables also give the stress the scenes report with
``particle_stress = "recovered"`` (the 2-ring recovered field at the seeds,
:func:`dem_static.recovery.seed_stress`; dem_static.verify.lame_graded sets it) and its
orders, the Kirsch table that field's largest error. Parts:

1. where: on one mesh of the old grading, the largest error of interior / boundary cells, by
   number of neighbours, normalised by the local size and stress gradient;
2. Lamé quarter annulus (plane strain): the old grading (h_near = h/3 at r = a, rate 0.25)
   and the gradient-following one (gallery.curved.LAME_GRADING, 40 Lloyd iterations) made
   k = 2^(j/2) times finer (the whole size field scaled), seeds 0-7: largest particle stress
   error / p (raw and recovered at the seeds), displacement error, the worst particle
   (boundary or not, radius), the coefficient c = e / (h |grad sigma|) of the worst cell,
   the observed orders step by step (seed by seed), of the largest error over the seeds,
   and fitted over all levels (seed by seed);
3. Kirsch plate: the former field (0.02, 0.0007, 0.05) with 10 Lloyd iterations against
   KIRSCH_GRADING with 40, seeds 0-7, the same columns for every particle, the symmetry line
   x = 0 (every cell with a face on it) and sigma_xx at the hole particle;
4. other stress definitions on the LAME_GRADING meshes, interior and boundary particles
   apart: the raw cell averages, the recovered field at the seeds (dem_static.recovery, SPR),
   a study-only candidate, C : sym grad of a quadratic least-squares fit of the
   displacements over the particle's 2-ring, at its seed, and the raw particle stress of the
   exact displacements (the stress operator's own error, no solve);
5. the goal sizes on further random seeds 8-15.

Run: python3 -m verification.graded_study [--quick] [--write]   (--write: results/graded_study.md;
about 30 min on a loaded 2-core machine)
"""

from __future__ import annotations

import math
import time
import warnings

import numpy as np
import scipy.sparse as sp

from dem_static.gallery import curved as C
from dem_static.recovery import boundary_particles, seed_stress
from dem_static.scene import run_scene
from dem_static.verify import kirsch_line_error, lame_stress_error, lame_u_error
from verification.common import RESULTS, fit_exponent, parser, save

SEEDS = (0, 1, 2, 3)


def run(d):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return run_scene(d, write=False)


def order(e0, e1, n0, n1):
    """Observed order per h ~ N^-1/2."""
    return math.log(e0 / e1) / math.log(math.sqrt(n1 / n0))


def lame_exact_stress(x):
    return C.lame_stress_xy(x)


def where(lines):
    r = run(C.lame_quarter(0.025, 0.025 / 3, "random", lloyd=40))
    m = r.problem.model
    x = m.x
    e = np.abs(r.love_weber_stress - lame_exact_stress(x)).max(1) / C.P
    bnd = boundary_particles(m)
    nn = np.bincount(np.r_[m.link_i, m.link_j], minlength=m.n_particles)
    rho = np.hypot(*x.T)
    grad = 2 * C.P * C.A**2 / (C.B**2 - C.A**2) * C.B**2 / rho**3      # |d sigma_tt / dr|
    size = np.sqrt(m.A)
    norm = e * C.P / (size * grad)
    off = np.hypot(*(m.weight_centroid - x).T) / size
    lines += ["## 1. Where the errors sit (old grading, h = 0.025, lloyd 40, seed 0)", "",
              f"{m.n_particles} particles. `e / (h |grad sigma|)`: the error over the cell size "
              "sqrt(A) times the exact |d sigma_tt/dr| at the seed.", "",
              "| cells | count | max error / p | max e / (h grad sigma) | max seed-centroid "
              "offset / h |", "|---|---|---|---|---|"]
    groups = [("boundary", bnd), ("interior", ~bnd)] + [
        (f"interior, {k} neighbours", (~bnd) & (nn == k)) for k in (5, 6, 7)]
    for name, k in groups:
        lines.append(f"| {name} | {k.sum()} | {e[k].max():.2e} | {norm[k].max():.2f} | "
                     f"{off[k].max():.3f} |")
    worst = np.argsort(-e)[:5]
    lines += ["", "Five largest: " + "; ".join(
        f"r = {rho[k]:.3f}, h = {size[k]:.4f}, {nn[k]} neighbours, "
        f"{'boundary' if bnd[k] else 'interior'}, {e[k]:.2e}" for k in worst), ""]


def table(lines, title, cases, measure, seeds, head, keys, order_keys):
    """One row per level of every case: ranges over ``seeds`` of each of ``keys``, where the
    worst particle sits, then for each of ``order_keys`` the observed orders from the level
    before: seed by seed (range) and of its largest value over the seeds; a last row per
    case gives the orders fitted over all levels, seed by seed (range)."""
    lines += [title, "", head, "|" + "---|" * (head.count("|") - 1)]
    for label, make in cases:
        rows = [[measure(run(make["scene"](k, s))) for s in seeds] for k in make["levels"]]
        for li, vals in enumerate(rows):
            n = [v["N"] for v in vals]
            cells = [f"{min(v[key] for v in vals):.2e} … {max(v[key] for v in vals):.2e}"
                     for key in keys]
            nb = sum(v["worst_bnd"] for v in vals)
            rw = [v["worst_r"] for v in vals]
            cells.append(f"{nb} / {len(vals)} boundary, r {min(rw):.3f} … {max(rw):.3f}, "
                         f"c {min(v['c'] for v in vals):.2f} … {max(v['c'] for v in vals):.2f}")
            for order_key in order_keys:
                if li:
                    o = [order(p[order_key], q[order_key], p["N"], q["N"])
                         for p, q in zip(rows[li - 1], vals)]
                    top = order(max(v[order_key] for v in rows[li - 1]),
                                max(v[order_key] for v in vals),
                                np.mean([v["N"] for v in rows[li - 1]]), np.mean(n))
                    cells += [f"{min(o):.2f} … {max(o):.2f}", f"{top:.2f}"]
                else:
                    cells += ["-", "-"]
            lines.append(f"| {label} | {min(n)} … {max(n)} | " + " | ".join(cells) + " |")
        if len(rows) < 2:
            print(f"{label} done", flush=True)
            continue
        cells = []
        for order_key in order_keys:
            fits = [-2 * fit_exponent([rows[li][si]["N"] for li in range(len(rows))],
                                      [rows[li][si][order_key] for li in range(len(rows))])
                    for si in range(len(seeds))]
            cells += [f"{min(fits):.2f} … {max(fits):.2f}", ""]
        lines.append(f"| {label}: order fitted over all levels | | " + " | " * len(keys)
                     + " | " + " | ".join(cells) + " |")
        print(f"{label} done", flush=True)
    lines.append("")


def worst(r, e, grad):
    """Where the largest error ``e`` (per particle) sits and its c = e / (sqrt(A) |grad|)."""
    m = r.problem.model
    i = int(np.argmax(e))
    return dict(worst_bnd=bool(boundary_particles(m)[i]),
                worst_r=float(np.hypot(*m.x[i])), c=float(e[i] / (np.sqrt(m.A[i]) * grad[i])))


def lame_grad(x):
    """|d sigma_tt / dr| / p of the Lamé field at the points x."""
    rho = np.hypot(*x.T)
    return 2 * C.A**2 / (C.B**2 - C.A**2) * C.B**2 / rho**3


def kirsch_grad(x, eps=1e-7):
    """max over the components of |grad sigma| / s0 of the Kirsch field (central
    differences)."""
    g = [(C.kirsch_stress(x + d) - C.kirsch_stress(x - d)) / (2 * eps)
         for d in (np.array([eps, 0.0]), np.array([0.0, eps]))]
    return np.hypot(*g).max(1) / C.S0


def lame_measure(r):
    e = np.abs(r.love_weber_stress - lame_exact_stress(r.seeds)).max(1) / C.P
    return dict(N=r.summary["particles"], raw=float(e.max()), rep=lame_stress_error(r),
                rec=lame_stress_error(r, r.recovered_stress), u=lame_u_error(r),
                **worst(r, e, lame_grad(r.seeds)))


def kirsch_measure(r):
    x = r.seeds
    ex = C.kirsch_stress(x)
    e = np.abs(r.stress - ex).max(1) / C.S0
    i = int(np.argmin(np.hypot(x[:, 0], x[:, 1] - C.HOLE)))
    rep2 = seed_stress(r.problem, r.solution, r.love_weber_stress)
    return dict(N=r.summary["particles"], all=float(e.max()), line=kirsch_line_error(r),
                rep2=float(np.abs(rep2 - ex).max() / C.S0),
                rec=float(np.abs(r.recovered_stress - ex).max() / C.S0),
                hole=abs(r.stress[i, 0] / ex[i, 0] - 1), **worst(r, e, kirsch_grad(x)))


def displacement_fit_stress(m, u):
    """Study-only: sigma = C : sym(grad q_i)(x_i), q_i the quadratic least-squares fit of the
    displacements over the 2-ring of particle i (plane strain, one material)."""
    N = m.n_particles
    A = sp.coo_matrix((np.ones(2 * m.n_links), (np.r_[m.link_i, m.link_j],
                                                  np.r_[m.link_j, m.link_i])), (N, N)).tocsr()
    A = A + sp.eye(N)
    P = (A @ A).tocoo()
    r, c = P.row, P.col
    s = np.sqrt(m.A)
    d = (m.x[c] - m.x[r]) / s[r, None]
    B = np.c_[np.ones(len(r)), d[:, 0], d[:, 1], d[:, 0] ** 2, d[:, 0] * d[:, 1], d[:, 1] ** 2]
    M = np.zeros((N, 6, 6))
    np.add.at(M, r, B[:, :, None] * B[:, None, :])
    rhs = np.zeros((N, 6, 2))
    np.add.at(rhs, r, B[:, :, None] * u[c][:, None, :])
    G = np.linalg.solve(M, rhs)[:, 1:3, :].transpose(0, 2, 1) / s[:, None, None]
    e = 0.5 * (G + G.transpose(0, 2, 1))
    lam, mu = m.lam, m.mu
    tr = e[:, 0, 0] + e[:, 1, 1]
    return np.c_[lam * tr + 2 * mu * e[:, 0, 0], lam * tr + 2 * mu * e[:, 1, 1],
                 2 * mu * e[:, 0, 1]]


def exact_u_stress(r):
    """Study-only: the raw particle stress of the exact Lamé displacements (zero rotations,
    the field is irrotational), the stress operator's own error without the solve."""
    from types import SimpleNamespace
    from dem_static.post import particle_stress
    from dem_static.verify import lame_exact
    x = r.seeds
    rho = np.hypot(*x.T)
    ur = lame_exact(rho, C.E, C.NU, C.P, C.A, C.B)
    v = np.c_[ur[:, None] * x / rho[:, None], 0 * rho].ravel()
    return particle_stress(r.problem, SimpleNamespace(vector=v))


def definitions(lines):
    from dem_static.verify import lame_graded
    lines += ["## 4. Stress definitions on the LAME_GRADING meshes (~3 430 particles)", "",
              "Largest error / p over the seeds 0-3 (range), interior and boundary particles "
              "apart. The displacement fit and the exact-displacement row are study-only "
              "(not in the library).", "",
              "| stress | interior | boundary |", "|---|---|---|"]
    out = {"raw cell average (Love-Weber)": [],
           "reported particle stress (2-ring recovered at the seeds)": [],
           "recovered at the seeds (SPR, 1-ring)": [],
           "quadratic displacement fit, 2-ring": [],
           "raw cell average of the exact displacements (no solve)": []}
    for seed in SEEDS:
        r = run(lame_graded(1.0, seed=seed))
        m = r.problem.model
        bnd = boundary_particles(m)
        ex = lame_exact_stress(m.x)
        for key, sig in zip(out, (r.love_weber_stress, r.stress, r.recovered_stress,
                                  displacement_fit_stress(m, r.u), exact_u_stress(r))):
            e = np.abs(sig - ex).max(1) / C.P
            out[key].append((e[~bnd].max(), e[bnd].max()))
    for key, v in out.items():
        a = np.array(v)
        lines.append(f"| {key} | {a[:, 0].min():.2e} … {a[:, 0].max():.2e} | "
                     f"{a[:, 1].min():.2e} … {a[:, 1].max():.2e} |")
    lines.append("")


def more_seeds(lines, seeds):
    from dem_static.verify import kirsch_graded, lame_graded
    lam = [run(lame_graded(1.0, seed=s)) for s in seeds]
    kir = [kirsch_measure(run(kirsch_graded(1.0, seed=s))) for s in seeds]
    le = [lame_stress_error(r) for r in lam]
    lw = [lame_stress_error(r, r.love_weber_stress) for r in lam]
    n = [r.summary["particles"] for r in lam]
    lines += [f"## 5. The goal sizes on further random seeds {seeds[0]}-{seeds[-1]}", "",
              f"- Lamé, LAME_GRADING ({min(n)} … {max(n)} particles): max particle stress "
              f"error / p {min(le):.2e} … {max(le):.2e} (reported, 2-ring recovered at the "
              f"seeds; Love-Weber {min(lw):.2e} … {max(lw):.2e})",
              f"- Kirsch, KIRSCH_GRADING ({min(v['N'] for v in kir)} … "
              f"{max(v['N'] for v in kir)} particles): every particle "
              f"{min(v['all'] for v in kir):.2e} … {max(v['all'] for v in kir):.2e}, symmetry "
              f"line {min(v['line'] for v in kir):.2e} … {max(v['line'] for v in kir):.2e} of "
              f"s0, hole particle sigma_xx {min(v['hole'] for v in kir):.1e} … "
              f"{max(v['hole'] for v in kir):.1e}", ""]


def main(quick=False, write=False):
    from dem_static.verify import kirsch_graded, lame_graded
    t0 = time.time()
    lines = ["# Graded random cells: where the stress errors sit, how they converge, the size "
             "field", "",
             "Generated by `python3 -m verification.graded_study` (consistent law, nu = 0.3, "
             "random Lloyd seeding, raw particle stresses against the exact field at the "
             "seeds; ranges over the random seeds; orders per h ~ N^-1/2; refinement: the "
             "whole size field divided by k, the Lloyd count kept).", ""]
    where(lines)
    print(f"where done at {time.time() - t0:.0f} s", flush=True)
    ks = (0.5, 1.0) if quick else tuple(2 ** (j / 2) for j in range(-2, 4))
    seeds = SEEDS if quick else tuple(range(8))
    worst_col = "worst particle: boundary?, radius, c = e / (sqrt(A) abs(grad sigma))"
    head = ("| grading | particles | max stress error / p (raw, Love-Weber) | reported "
            "particle stress (2-ring recovered at the seeds) | recovered at seeds (1-ring) | "
            f"max u error / u max | {worst_col} (raw) | order (raw) seed by seed | "
            "order of the max over the seeds (raw) | order (reported) seed by seed | "
            "order of the max over the seeds (reported) |")
    old = dict(levels=(1, 2, 4) if not quick else (1, 2),
               scene=lambda k, s: dict(C.lame_quarter(0.1 / k, 0.1 / k / 3, "random",
                                                      lloyd=40, seed=s),
                                       particle_stress="recovered"))
    new = dict(levels=ks, scene=lambda k, s: lame_graded(k, seed=s))
    table(lines, "## 2. Lamé quarter annulus, plane strain, 40 Lloyd iterations", [
        ("old: h_near = h/3, rate 0.25, h = 0.1 / k, k = 1, 2, 4", old),
        (f"LAME_GRADING {C.LAME_GRADING} / k, k = " + ", ".join(f"{k:.3g}" for k in ks), new)],
        lame_measure, seeds, head, ["raw", "rep", "rec", "u"], ("raw", "rep"))
    print(f"lame done at {time.time() - t0:.0f} s", flush=True)
    head = ("| grading | particles | max error anywhere / s0 | 2-ring recovered at the seeds "
            "(particle_stress = recovered), anywhere | on x = 0 | recovered at seeds "
            f"(anywhere) | sigma_xx at hole particle / exact - 1 | {worst_col} | "
            "order (anywhere) seed by seed | order of the max over the seeds |")
    former = dict(levels=(1.0,), scene=lambda k, s: C.kirsch(0.02, 0.0007, "random",
                                                             rate=0.05, lloyd=10, seed=s))
    new = dict(levels=ks, scene=lambda k, s: kirsch_graded(k, seed=s))
    table(lines, "## 3. Kirsch plate", [
        ("former: (0.02, 0.0007, 0.05), 10 Lloyd iterations", former),
        (f"KIRSCH_GRADING {C.KIRSCH_GRADING} / k, {C.GRADED_LLOYD} Lloyd iterations, k = "
         + ", ".join(f"{k:.3g}" for k in ks), new)],
        kirsch_measure, seeds, head, ["all", "rep2", "line", "rec", "hole"], ("all",))
    print(f"kirsch done at {time.time() - t0:.0f} s", flush=True)
    definitions(lines)
    more_seeds(lines, (8, 9) if quick else tuple(range(8, 16)))
    lines.append(f"Total time {time.time() - t0:.0f} s.")
    print("\n".join(lines))
    if quick and write:
        print("not written: --quick runs a subset; the results file holds the full run")
    else:
        save(RESULTS / "graded_study.md", "\n".join(lines) + "\n", write)


if __name__ == "__main__":
    ap = parser(__doc__, write="verification/results/graded_study.md (full run only)")
    ap.add_argument("--quick", action="store_true", help="two levels and fewer seeds")
    args = ap.parse_args()
    main(args.quick, args.write)

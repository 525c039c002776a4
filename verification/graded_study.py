"""Where the largest particle stress errors of graded random (Lloyd) cells sit, and the size
field that removes them (consistent law, nu = 0.3, issue 11 goals (a) and (b)).

Particle stress = the raw cell average of :func:`dem_static.post.particle_stress` (Love-Weber
of the spring forces plus the cell pressure p_A I, consistent.py C9), compared with the exact
field at the seed. Parts:

1. where: on one mesh of the old grading, the largest error of interior / boundary cells, by
   number of neighbours, normalised by the local size and stress gradient;
2. Lamé quarter annulus (plane strain): old grading (h_near = h/3 at r = a, rate 0.25) against
   the gradient-following one (gallery.curved.LAME_GRADING, scaled), seeds 0-3: largest
   particle stress error / p (raw and recovered at the seeds), displacement error, orders;
3. Kirsch plate: old grading (h_near = h/8 at the hole, rate 0.15) against KIRSCH_GRADING,
   seeds 0-3: largest error on the symmetry line x = 0 (every cell with a face on it) and
   anywhere, over sigma_0, and sigma_xx at the hole particle;
4. other stress definitions on the LAME_GRADING meshes, interior and boundary particles
   apart: the raw cell averages, the recovered field at the seeds (dem_static.recovery, SPR)
   and a study-only candidate, C : sym grad of a quadratic least-squares fit of the
   displacements over the particle's 2-ring, at its seed;
5. the goal sizes on further random seeds (Lamé 4-11, Kirsch 4-9).

Run: python3 -m verification.graded_study [--quick]   (writes results/graded_study.md)
"""

from __future__ import annotations

import math
import sys
import time
import warnings

import numpy as np
import scipy.sparse as sp

from dem_static.gallery import curved as C
from dem_static.recovery import boundary_particles
from dem_static.scene import run_scene
from dem_static.verify import kirsch_line_error, lame_stress_error, lame_u_error
from verification.common import RESULTS

SEEDS = (0, 1, 2, 3)


def run(d):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return run_scene(d, write=False)


def order(e0, e1, n0, n1):
    """Observed order per h ~ N^-1/2."""
    return math.log(e0 / e1) / math.log(math.sqrt(n1 / n0))


def lame_exact_stress(x):
    srr, stt = C.lame_stress(x)
    rho = np.hypot(*x.T)
    c, s = x[:, 0] / rho, x[:, 1] / rho
    return np.c_[srr * c * c + stt * s * s, srr * s * s + stt * c * c, (srr - stt) * c * s]


def where(lines):
    r = run(C.lame_quarter(0.025, 0.025 / 3, "random", lloyd=40))
    m = r.problem.model
    x = m.x
    e = np.abs(r.stress - lame_exact_stress(x)).max(1) / C.P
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


def table(lines, title, cases, measure, head):
    """One row per level of every case: ranges over the seeds of each measured key, then the
    observed orders (seed by seed, ranges) of the keys in ``make["orders"]``."""
    lines += [title, "", head, "|" + "---|" * (head.count("|") - 1)]
    for label, make in cases:
        rows = []
        for k in make["levels"]:
            rows.append([measure(run(make["scene"](k, s))) for s in SEEDS])
        for li, vals in enumerate(rows):
            n = [v["N"] for v in vals]
            cells = [f"{min(v[key] for v in vals):.2e} … {max(v[key] for v in vals):.2e}"
                     for key in make["keys"]]
            for key in make["orders"]:
                if li:
                    o = [order(a[key], b[key], a["N"], b["N"])
                         for a, b in zip(rows[li - 1], vals)]
                    cells.append(f"{min(o):.2f} … {max(o):.2f}")
                else:
                    cells.append("-")
            lines.append(f"| {label} | {min(n)} … {max(n)} | " + " | ".join(cells) + " |")
        print(f"{label} done", flush=True)
    lines.append("")


def lame_measure(r):
    return dict(N=r.summary["particles"], raw=lame_stress_error(r),
                rec=lame_stress_error(r, r.recovered_stress), u=lame_u_error(r))


def kirsch_measure(r):
    x = r.seeds
    ex = C.kirsch_stress(x)
    i = int(np.argmin(np.hypot(x[:, 0], x[:, 1] - C.HOLE)))
    return dict(N=r.summary["particles"], line=kirsch_line_error(r),
                all=float(np.abs(r.stress - ex).max() / C.S0),
                hole=abs(r.stress[i, 0] / ex[i, 0] - 1))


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


def definitions(lines):
    lines += ["## 4. Stress definitions on the LAME_GRADING meshes (~3 430 particles)", "",
              "Largest error / p over the seeds 0-3 (range), interior and boundary particles "
              "apart. The displacement fit is a study-only candidate (not in the library).", "",
              "| stress | interior | boundary |", "|---|---|---|"]
    out = {"raw cell average (particle stress)": [], "recovered at the seeds (SPR)": [],
           "quadratic displacement fit, 2-ring": []}
    for seed in SEEDS:
        r = run(C.lame_quarter(*C.LAME_GRADING[:2], "random", lloyd=40,
                               rate=C.LAME_GRADING[2], seed=seed))
        m = r.problem.model
        bnd = boundary_particles(m)
        ex = lame_exact_stress(m.x)
        for key, sig in zip(out, (r.stress, r.recovered_stress,
                                  displacement_fit_stress(m, r.u))):
            e = np.abs(sig - ex).max(1) / C.P
            out[key].append((e[~bnd].max(), e[bnd].max()))
    for key, v in out.items():
        a = np.array(v)
        lines.append(f"| {key} | {a[:, 0].min():.2e} … {a[:, 0].max():.2e} | "
                     f"{a[:, 1].min():.2e} … {a[:, 1].max():.2e} |")
    lines.append("")


def more_seeds(lines):
    from dem_static.verify import kirsch_graded, lame_graded
    lam = [run(lame_graded(1.0, seed=s)) for s in range(4, 12)]
    kir = [run(kirsch_graded(1.0, seed=s)) for s in range(4, 10)]
    le = [lame_stress_error(r) for r in lam]
    ke = [kirsch_line_error(r) for r in kir]
    hole = [kirsch_measure(r)["hole"] for r in kir]
    lines += ["## 5. The goal sizes on further random seeds", "",
              f"- Lamé, LAME_GRADING, seeds 4-11 ({min(r.summary['particles'] for r in lam)} … "
              f"{max(r.summary['particles'] for r in lam)} particles): max particle stress "
              f"error / p {min(le):.2e} … {max(le):.2e}",
              f"- Kirsch, KIRSCH_GRADING, seeds 4-9 ({min(r.summary['particles'] for r in kir)}"
              f" … {max(r.summary['particles'] for r in kir)} particles): symmetry line "
              f"{min(ke):.2e} … {max(ke):.2e} of s0, hole particle sigma_xx {min(hole):.1e} … "
              f"{max(hole):.1e}", ""]


def main(quick=False):
    t0 = time.time()
    lines = ["# Graded random cells: where the stress errors sit, and the size field", "",
             "Generated by `python3 -m verification.graded_study` (consistent law, nu = 0.3, "
             "random Lloyd seeding, raw particle stresses against the exact field at the "
             "seeds; ranges over the random seeds 0-3; orders per h ~ N^-1/2 of the first "
             "column, seed by seed).", ""]
    where(lines)
    print(f"where done at {time.time() - t0:.0f} s", flush=True)
    head = ("| grading | particles | max stress error / p (raw) | recovered at seeds | "
            "max u error / u max | order (raw stress) | order (u) |")
    keys = ["raw", "rec", "u"]
    old = dict(levels=(1, 2, 4, 8) if not quick else (2, 4),
               scene=lambda k, s: C.lame_quarter(0.1 / k, 0.1 / k / 3, "random", lloyd=40,
                                                 seed=s), keys=keys, orders=("raw", "u"))
    new = dict(levels=(0.5, 1, 2) if not quick else (0.5, 1),
               scene=lambda k, s: C.lame_quarter(*C.scaled(C.LAME_GRADING, k)[:2], "random",
                                                 lloyd=40, rate=C.scaled(C.LAME_GRADING, k)[2],
                                                 seed=s), keys=keys, orders=("raw", "u"))
    table(lines, "## 2. Lamé quarter annulus, plane strain, lloyd 40", [
        ("old: h_near = h/3, rate 0.25", old),
        (f"new: LAME_GRADING {C.LAME_GRADING} / k, k = 0.5, 1, 2", new)], lame_measure, head)
    print(f"lame done at {time.time() - t0:.0f} s", flush=True)
    head = ("| grading | particles | max error on x = 0 / s0 | max error anywhere / s0 | "
            "sigma_xx at hole particle / exact - 1 | order (line) | order (anywhere) |")
    keys = ["line", "all", "hole"]
    old = dict(levels=(1, 2, 4) if not quick else (1, 2),
               scene=lambda k, s: C.kirsch(0.04 / k, 0.005 / k, "random", rate=0.15, seed=s),
               keys=keys, orders=("line", "all"))
    new = dict(levels=(0.5, 1, 2) if not quick else (0.5, 1),
               scene=lambda k, s: C.kirsch(*C.scaled(C.KIRSCH_GRADING, k)[:2], "random",
                                           rate=C.scaled(C.KIRSCH_GRADING, k)[2], seed=s),
               keys=keys, orders=("line", "all"))
    table(lines, "## 3. Kirsch plate, lloyd 10", [
        ("old: h_far/h_near = 0.04/0.005 / k, rate 0.15", old),
        (f"new: KIRSCH_GRADING {C.KIRSCH_GRADING} / k, k = 0.5, 1, 2", new)],
        kirsch_measure, head)
    definitions(lines)
    more_seeds(lines)
    lines.append(f"Total time {time.time() - t0:.0f} s.")
    (RESULTS / "graded_study.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main("--quick" in sys.argv)

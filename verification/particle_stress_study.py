"""Which particle stress converges at first order or better on graded random cells (issue 11:
"Lamé cylinder on graded random cells (nu = 0.3): largest particle stress error at least
first order and below 1 % of p by about 4 000 particles").

Consistent law, plane strain, the LAME_GRADING meshes of verification/graded_study.py
(dem_static.verify.lame_graded, k = 0.5 ... 2.83, ~835 ... 28 000 particles, seeds 0-7).

1. The Love-Weber operator on exact fields (no solve), interior cells: its error splits
   exactly into
   (a) the link forces: the spring force against 2 mu S eps(c_f) n, and the cell pressure
       p_A S n (p_A = lambda tr_A of the Green-Gauss trace, C1-C5) against lambda tr eps(c_f)
       S n: (1/V) sum_f sym((c_f - x_A) (x) (F_f - S sigma(c_f) n));
   (b) the one-point quadrature of the first moment of the tractions: (1/V) sum_f
       sym((c_f - x_A) (x) S sigma(c_f) n) against the exact (1/V) sum_f int_f sym((x - x_A)
       (x) sigma n) ds = the cell average (two-point Gauss, div sigma = 0);
   (c) the cell average against the value at the seed (the centroid offset).
   Reported over h |grad sigma| (h = sqrt(A)) for the Lamé field and for pure bending
   (sigma_xx = y, the rotations exact: theta = -a x).
2. A defect correction that makes the operator exact for every quadratic displacement
   field (with its rotations): E_A, the operator's error on the 6 quadratic monomials of
   (x, y) per unit second derivative (computed with the library's own particle_stress), is
   subtracted with a second-derivative estimate from a linear fit of the current stresses
   at the seeds (1-ring, traction rows), iterated twice: sigma = sigma_LW - E_A : H(sigma).
   Exact for pure bending with the exact gradient (checked below to round-off); study only.
3. Candidates on the solutions (max error over p of every particle): the Love-Weber cell
   average; its part due to the solution's own displacement error, LW(u_h) - LW(u_exact);
   the defect-corrected one (interior cells; boundary cells keep Love-Weber); the scene's
   recovered field at the seeds (1-ring SPR); the 2-ring recovered field at the seeds
   (dem_static.recovery.seed_stress, particle_stress = "recovered"); the 2-ring quadratic
   fit; the 2-ring fit at the seeds of the defect-corrected stresses. Per seed: the order
   fitted over the 6 levels; at ~3 430 particles: the largest error, interior / boundary.

Run: python3 -m verification.particle_stress_study [--write]   (--write: results/particle_stress_study.md;
about 5 min)
"""

from __future__ import annotations

import time
import warnings
from types import SimpleNamespace

import numpy as np

from dem_static.forces import contact_forces
from dem_static.gallery import curved as C
from dem_static.post import particle_stress
from dem_static.recovery import _adjacency, basis, boundary_particles, fit, recover, \
    traction_rows
from dem_static.scene import run_scene
from dem_static.verify import lame_exact, lame_graded
from verification.common import RESULTS, fit_exponent, parser, save

KS = tuple(2 ** (j / 2) for j in range(-2, 4))
SEEDS = tuple(range(8))


def lame_field(x, E, nu):
    """(u (N, 3) with theta = 0, sigma (N, 3)) of the Lamé quarter."""
    rho = np.hypot(*x.T)
    ur = lame_exact(rho, E, nu, C.P, C.A, C.B)
    return np.c_[ur[:, None] * x / rho[:, None], 0 * rho], C.lame_stress_xy(x)


def bend_field(x, E, nu, s=C.P):
    """Pure bending sigma_xx = s y (plane strain), u and the exact rotation theta = -a x."""
    a, b = (1 - nu ** 2) * s / E, nu * (1 + nu) * s / E
    X, Y = x.T
    return np.c_[a * X * Y, -a * X ** 2 / 2 - b * Y ** 2 / 2, -a * X], np.c_[s * Y, 0 * Y, 0 * Y]


def tensors(s):
    T = np.empty((len(s), 2, 2))
    T[:, 0, 0], T[:, 1, 1] = s[:, 0], s[:, 1]
    T[:, 0, 1] = T[:, 1, 0] = s[:, 2]
    return T


def lw(problem, u):
    return particle_stress(problem, SimpleNamespace(vector=np.asarray(u).ravel()))


def decomposition(problem, field):
    """Terms (a spring, a pressure, b, c) and the total (N, 3) of the Love-Weber error of
    ``field`` (exact u and theta at the seeds), and the interior mask."""
    m = problem.model
    N = m.n_particles
    u, sig_seed = field(m.x, m.E[0], m.nu[0])
    cf = contact_forces(problem, u.ravel())
    total = lw(problem, u) - sig_seed
    i, j = m.link_i, m.link_j
    t = np.stack([-m.n[:, 1], m.n[:, 0]], 1)
    p = m.lam * cf.eps_v
    cells = np.r_[i, j]
    nn, cc, SS, tt = np.r_[m.n, -m.n], np.r_[m.c, m.c], np.r_[m.S, m.S], np.r_[t, -t]
    LL = SS / m.thickness
    Fs = np.r_[cf.link_force, -cf.link_force]
    arm = cc - m.x[cells]
    sc = tensors(field(cc, m.E[0], m.nu[0])[1])
    tc = np.einsum("kab,kb->ka", sc, nn) * SS[:, None]
    lam, mu = m.lam[cells], m.mu[cells]
    tr_eps = (sc[:, 0, 0] + sc[:, 1, 1]) / (2 * (lam + mu))      # plane strain
    dev = tc - (lam * tr_eps * SS)[:, None] * nn                 # 2 mu S eps(c_f) n
    exact = 0.0
    g = 0.5 / np.sqrt(3.0)
    for sgn in (-1.0, 1.0):
        xq = cc + (sgn * g * LL)[:, None] * tt
        tq = np.einsum("kab,kb->ka", tensors(field(xq, m.E[0], m.nu[0])[1]), nn) * SS[:, None]
        exact = exact + 0.5 * (xq - m.x[cells])[:, :, None] * tq[:, None, :]

    def cellsum(M):
        out = np.zeros((N, 2, 2))
        np.add.at(out, cells, M)
        return np.c_[out[:, 0, 0], out[:, 1, 1], 0.5 * (out[:, 0, 1] + out[:, 1, 0])] / m.cons.V[:, None]
    avg = cellsum(exact)
    terms = {"a: spring force vs 2 mu S eps(c_f) n": cellsum(arm[:, :, None] * (Fs - dev)[:, None, :]),
             "a: cell pressure p_A vs lambda tr eps(c_f)": cellsum(
                 arm[:, :, None] * (((p[cells] - lam * tr_eps) * SS)[:, None] * nn)[:, None, :]),
             "b: one-point first moment of the tractions": cellsum(arm[:, :, None] * tc[:, None, :]) - avg,
             "c: cell average vs the seed value": avg - sig_seed}
    return terms, total, ~boundary_particles(m)


# ------------------------------------------------------------------ defect correction
def _strain(m, s):
    lam, mu = m.lam, m.mu
    tr = (s[:, 0] + s[:, 1]) / (2 * (lam + mu))
    return np.c_[(s[:, 0] - lam * tr) / (2 * mu), (s[:, 1] - lam * tr) / (2 * mu), s[:, 2] / (2 * mu)]


def _stress(m, e):
    tr = e[:, 0] + e[:, 1]
    return np.c_[m.lam * tr + 2 * m.mu * e[:, 0], m.lam * tr + 2 * m.mu * e[:, 1], 2 * m.mu * e[:, 2]]


def error_maps(problem):
    """(N, 3, 6): the Love-Weber error at every seed per unit second derivative
    [ux_xx, ux_xy, ux_yy, uy_xx, uy_xy, uy_yy] (exact for interior cells: the operator is
    exact for affine fields, so the monomials' centre does not matter there)."""
    m = problem.model
    x0, L = m.x.mean(0), np.sqrt(m.A.sum())
    X, Y = ((m.x - x0) / L).T
    z = 0 * X
    zero = lw(problem, np.zeros((m.n_particles, 3)))
    # (ux, uy, dux/dX, dux/dY, duy/dX, duy/dY) of the monomials in X = (x - x0) / L
    mono = ((X * X / 2, z, X, z, z, z), (X * Y, z, Y, X, z, z), (Y * Y / 2, z, z, Y, z, z),
            (z, X * X / 2, z, z, X, z), (z, X * Y, z, z, Y, X), (z, Y * Y / 2, z, z, z, Y))
    E = []
    for ux, uy, a, b, c, d in mono:
        u = np.c_[ux, uy, 0.5 * (c - b) / L]
        exact = _stress(m, np.c_[a, d, 0.5 * (b + c)] / L)
        E.append((lw(problem, u) - zero - exact) * L ** 2)
    return np.stack(E, 2)


def hessian(m, gx, gy):
    """[ux_xx, ux_xy, ux_yy, uy_xx, uy_xy, uy_yy] of the stress gradient (gx, gy)."""
    ex, ey = _strain(m, gx), _strain(m, gy)
    return np.c_[ex[:, 0], ey[:, 0], 2 * ey[:, 2] - ex[:, 1], 2 * ex[:, 2] - ey[:, 0], ex[:, 1],
                 ey[:, 1]]


def corrected(problem, sig0, E, iters=2):
    """The defect-corrected stress of the interior cells (boundary cells: ``sig0``)."""
    m = problem.model
    bnd = boundary_particles(m)
    rows, s = traction_rows(problem), m.cell_size
    sig = sig0.copy()
    for _ in range(iters):
        coef = fit(m, sig, rings=1, degree=1, points=m.x, rows=rows)
        H = hessian(m, coef[:, 1, :] / s[:, None], coef[:, 2, :] / s[:, None])
        sig = sig0 - np.einsum("nck,nk->nc", E, H)
        sig[bnd] = sig0[bnd]
    return sig


def seed_fit(problem, sig, rings=2):
    """The linear least-squares fit (traction rows) of ``sig`` at the seeds, at each seed;
    boundary particles: the mean of their interior neighbours' fits (ZZ)."""
    m = problem.model
    bnd, s = boundary_particles(m), m.cell_size
    cb = fit(m, sig, rings=rings, degree=1, points=m.x, rows=traction_rows(problem))
    out = cb[:, 0, :].copy()
    A = _adjacency(m).tocoo()
    take = bnd[A.row] & ~bnd[A.col]
    r, c = A.row[take], A.col[take]
    val = np.einsum("pb,pbc->pc", basis((m.x[r] - m.x[c]) / s[c, None], 1), cb[c])
    cnt = np.bincount(r, minlength=m.n_particles)
    acc = np.zeros_like(sig)
    np.add.at(acc, r, val)
    ok = bnd & (cnt > 0)
    out[ok] = acc[ok] / cnt[ok, None]
    return out


def run(d):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return run_scene(d, write=False)


def part1(lines):
    lines += ["## 1. The Love-Weber operator on exact fields (no solve), interior cells, seed 0",
              "", "Largest and median |term| / (h |grad sigma|) over the interior cells, the "
              "largest component (the terms add up to the total to round-off).", "",
              "| field | particles | " + " | ".join(
                  ["total", "a: spring", "a: cell pressure", "b: quadrature", "c: centroid"])
              + " |", "|---|---|---|---|---|---|---|"]
    rho_grad = lambda x: 2 * C.A ** 2 / (C.B ** 2 - C.A ** 2) * C.B ** 2 / np.hypot(*x.T) ** 3
    for k in (0.5, 1.0, 2 ** 1.5):
        r = run(lame_graded(k, seed=0, particle_stress="love_weber"))
        p, m = r.problem, r.problem.model
        for name, field, grad in (("Lamé", lame_field, lambda x: C.P * rho_grad(x)),
                                  ("pure bending", bend_field, lambda x: np.full(len(x), C.P))):
            terms, total, inner = decomposition(p, field)
            scale = np.sqrt(m.A) * grad(m.x)
            cells = []
            for e in [total] + list(terms.values()):
                q = np.abs(e[inner]).max(1) / scale[inner]
                cells.append(f"{q.max():.3f} / {np.median(q):.3f}")
            gap = np.abs(sum(terms.values()) - total)[inner].max() / np.abs(total[inner]).max()
            assert gap < 1e-7, gap          # round-off (sigma ~ 1e7, u ~ 1e-5)
            lines.append(f"| {name} | {m.n_particles} | " + " | ".join(cells) + " |")
    lines.append("")


def part2(lines):
    r = run(lame_graded(1.0, seed=0, particle_stress="love_weber"))
    p, m = r.problem, r.problem.model
    inner = ~boundary_particles(m)
    E = error_maps(p)
    u, ex = bend_field(m.x, m.E[0], m.nu[0])
    sig = lw(p, u)
    gy = np.zeros((m.n_particles, 3))
    gy[:, 0] = C.P
    H = hessian(m, np.zeros_like(gy), gy)
    fixed = sig - np.einsum("nck,nk->nc", E, H)
    lines += ["## 2. The defect correction on pure bending (exact u and theta), seed 0, "
              f"{m.n_particles} particles", "",
              f"- Love-Weber, interior cells: largest error {np.abs(sig - ex)[inner].max() / C.P:.2e} "
              "of p (p = the scale of sigma_xx = p y)",
              f"- corrected with the exact second derivatives: "
              f"{np.abs(fixed - ex)[inner].max() / C.P:.1e} (exact for quadratic displacements)",
              ""]


def part3(lines):
    res = {}
    keys = ("Love-Weber cell average", "LW(u_h) - LW(u_exact): the solution's own part",
            "defect-corrected (interior)", "recovered at the seeds, 1-ring (scene)",
            "2-ring recovered at the seeds (particle_stress = recovered)",
            "2-ring quadratic fit at the seeds", "2-ring fit at the seeds of the defect-corrected")
    for k in KS:
        for seed in SEEDS:
            r = run(lame_graded(k, seed=seed, particle_stress="recovered"))
            p, m = r.problem, r.problem.model
            bnd = boundary_particles(m)
            uex, ex = lame_field(m.x, m.E[0], m.nu[0])
            raw = r.love_weber_stress
            cor = corrected(p, raw, error_maps(p))
            sigs = (raw, raw - lw(p, uex) + ex, cor, r.recovered_stress, r.stress,
                    recover(p, None, raw, rings=2, degree=2).stress, seed_fit(p, cor))
            for key, sig in zip(keys, sigs):
                e = np.abs(sig - ex).max(1) / C.P
                res.setdefault(key, {}).setdefault(seed, []).append(
                    (m.n_particles, e.max(), e[~bnd].max(), e[bnd].max()))
        print(f"level {k:.3g} done", flush=True)
    lines += ["## 3. Candidates on the solutions, LAME_GRADING, seeds 0-7", "",
              "Orders fitted over the 6 levels (835 ... 28 000 particles) per seed; largest "
              "error / p at ~3 430 particles (k = 1) over the seeds, interior and boundary "
              "particles apart.", "",
              "| stress | fitted order, seeds 0-7 (min … max) | per seed | max error / p at ~3 430 | interior | boundary |",
              "|---|---|---|---|---|---|"]
    for key in keys:
        per = res[key]
        orders = [-2 * fit_exponent([v[0] for v in per[s]], [v[1] for v in per[s]])
                  for s in SEEDS]
        at = np.array([per[s][2] for s in SEEDS])
        lines.append(f"| {key} | {min(orders):.2f} … {max(orders):.2f} | "
                     + " ".join(f"{o:.2f}" for o in orders)
                     + f" | {at[:, 1].min():.2e} … {at[:, 1].max():.2e} | "
                     f"{at[:, 2].max():.2e} | {at[:, 3].max():.2e} |")
    lines.append("")


def main(write=False):
    t0 = time.time()
    lines = ["# Particle stress on graded random cells: which definition converges", "",
             "Generated by `python3 -m verification.particle_stress_study` (consistent law, "
             "plane strain, nu = 0.3, the LAME_GRADING meshes; see the module doc).", ""]
    part1(lines)
    print(f"part 1 done at {time.time() - t0:.0f} s", flush=True)
    part2(lines)
    part3(lines)
    lines.append(f"Total time {time.time() - t0:.0f} s.")
    print("\n".join(lines))
    save(RESULTS / "particle_stress_study.md", "\n".join(lines) + "\n", write)


if __name__ == "__main__":
    main(parser(__doc__, write="verification/results/particle_stress_study.md").parse_args().write)

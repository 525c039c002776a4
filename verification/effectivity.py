"""Effectivity of the ZZ error estimate (dem_static/recovery.py) on cases with known answers
(and, by verification/section_effectivity.py, of the section resultants' estimate).

Effectivity = estimate / true error, both in the energy norm of the particle stresses as
cell averages: eta^2 = sum V_i |sigma_i - sigma*_i(c_i)|^2_{C^-1} (the estimate, E1) and
e^2 = sum V_i |sigma_i - <sigma_exact>_i|^2_{C^-1} (the true error; <.>_i the exact
w-weighted cell average, by a degree-2 rule on the fan triangles of each cell).

Cases (nu = 0.3, the consistent volumetric law, graded random Lloyd cells):
- Lamé cylinder under internal pressure p: axisymmetric section [1, 2] x [0, 0.5] with
  rollers on z = 0, 0.5, and the plane-strain quarter annulus with symmetry rollers
  (verification/consistent_study.lame_tess).
- Timoshenko's cantilever (plane stress, L = 4, depth 1, end load P): the exact stresses
  sigma_xx = -P x y / I, sigma_xy = -P (c^2 - y^2) / (2 I) applied as tractions on both ends
  (top and bottom free), rigid modes held by one particle: the exact field is the answer.

Also printed: the largest particle stress error (raw) and recovered-field error at the seeds
(relative to the load scale), and for the Lamé cases the surface hoop stress at the bore
(raw: the first cell's average; recovered: dem_static.recovery.surface_stress).

    python3 -m verification.effectivity [--quick] [--write]

Prints the tables; ``--write`` (full run only) writes verification/results/effectivity.md
and section_effectivity.json.
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from dem_static import Material, Problem, build_model, particle_stress, solve
from dem_static.gallery.curved import polar_to_xy
from dem_static.recovery import compliance_product, recover, surface_stress
from meshing import RandomSeeding, Refinement, Region, Scene, SizeField, rectangle, tessellate
from verification.common import RESULTS, parser, save
from verification.consistent_study import A_IN, B_OUT, E, NU, P, lame_tess
from verification.lame import exact as lame_exact


# ------------------------------------------------------------------ exact fields
def lame_stress(mode, pts):
    """Exact Lamé stress (n, nc) at points (axisymmetric (r, z) or plane (x, y))."""
    k = P * A_IN ** 2 / (B_OUT ** 2 - A_IN ** 2)
    if mode == "axisymmetric":
        r = pts[:, 0]
        stt = lame_exact(r, A_IN, B_OUT, P, E, NU)[1]
        return np.column_stack([2 * k - stt, np.full_like(r, 2 * NU * k), 0 * r, stt])
    r = np.hypot(*pts.T)
    stt = lame_exact(r, A_IN, B_OUT, P, E, NU)[1]
    srr = 2 * k - stt
    return polar_to_xy(pts, srr, stt)


CANT = dict(L=4.0, c=0.5, P=1.0e4)


def cantilever_stress(pts, L=CANT["L"], c=CANT["c"], P=CANT["P"]):
    """Timoshenko & Goodier sec. 21: load P at x = 0, unit thickness, y from the axis."""
    I = 2.0 * c ** 3 / 3.0
    x, y = pts[:, 0], pts[:, 1]
    return np.column_stack([-P * x * y / I, 0 * x, -P * (c * c - y * y) / (2 * I)])


def cell_average(m, field):
    """Exact w-weighted average of ``field`` over every cell: fan triangles, edge midpoints
    (exact for quadratics times the linear weight up to O(h^3))."""
    off, v = m.cell_offsets, m.cell_vertices
    counts = np.diff(off)
    cell = np.repeat(np.arange(m.n_particles), counts)
    local = np.arange(len(v)) - off[cell]
    k = np.flatnonzero((local >= 1) & (local <= counts[cell] - 2))
    a, b, c = v[off[cell[k]]], v[k], v[k + 1]
    tri = cell[k]
    area = 0.5 * np.abs((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1])
                        - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]))
    tot = np.zeros((m.n_particles, field(a[:1]).shape[1]))
    wsum = np.zeros(m.n_particles)
    for q in (0.5 * (a + b), 0.5 * (b + c), 0.5 * (c + a)):
        w = area / 3.0 * (q[:, 0] if m.axisymmetric else 1.0)
        np.add.at(tot, tri, w[:, None] * field(q))
        wsum += np.bincount(tri, w, m.n_particles)
    return tot / wsum[:, None]


def true_error(m, sigma, exact_avg):
    d = sigma - exact_avg
    return float(np.sqrt(np.sum(m.weight_area * compliance_product(m, d, d))))


# ------------------------------------------------------------------ cases
def lame_case(mode, h_near, seed=0):
    warnings.simplefilter("ignore")
    m = build_model(lame_tess(mode, h_near, seed), Material(E, NU), mode)
    prob = Problem(m)
    prob.pressure("inner", P)
    for tag in (("bottom", "top") if mode == "axisymmetric" else ("bottom", "left")):
        prob.roller(tag, 0.0)
    sol = solve(prob)
    field = lambda q: lame_stress(mode, q)             # noqa: E731
    out = _measure(m, prob, sol, field, P)
    # surface hoop stress at the bore
    inner = prob.faces("inner")
    own = m.face_cell[inner]
    ex = field(m.face_c[inner])
    surf = surface_stress(prob, out["_rec"], inner)
    hoop = _hoop(m, inner)
    out["bore_raw"] = float(np.abs(hoop(out["_sigma"][own]) - hoop(ex)).max() / P)
    out["bore_recovered"] = float(np.abs(hoop(surf) - hoop(ex)).max() / P)
    return out


def _hoop(m, faces):
    if m.axisymmetric:
        return lambda s: s[:, 3]
    n = m.face_n[faces]
    t = np.stack([-n[:, 1], n[:, 0]], 1)
    return lambda s: t[:, 0] ** 2 * s[:, 0] + t[:, 1] ** 2 * s[:, 1] + 2 * t[:, 0] * t[:, 1] * s[:, 2]


def cantilever_case(h, seed=0):
    warnings.simplefilter("ignore")
    L, c, Pl = CANT["L"], CANT["c"], CANT["P"]
    f = SizeField(h, (Refinement((L, -c), h / 2, 0.3, b=(L, c)),))
    tess = tessellate(Scene([Region("beam", rectangle(0.0, -c, L, c), seeding=RandomSeeding(
        h=f, lloyd=10, seed=seed))]))
    m = build_model(tess, Material(E, NU), "plane_stress", thickness=1.0)
    prob = Problem(m)
    sig = cantilever_stress
    for tag in ("left", "right"):
        faces = prob.faces(tag)
        prob.traction(tag, lambda x, n=m.face_n[faces]: np.column_stack([
            sig(x)[:, 0] * n[:, 0] + sig(x)[:, 2] * n[:, 1],
            sig(x)[:, 2] * n[:, 0] + sig(x)[:, 1] * n[:, 1]]))
    a = int(np.argmin(np.hypot(*(m.x - [L / 2, 0.0]).T)))
    for d in ("ux", "uy", "theta"):
        prob.fix(a, d, 0.0)
    sol = solve(prob)
    scale = Pl * L * c / (2 * c ** 3 / 3.0)            # the largest bending stress
    return _measure(m, prob, sol, sig, scale)


def _measure(m, prob, sol, field, scale):
    sigma = particle_stress(prob, sol)
    rec = recover(prob, sol, sigma)
    avg = cell_average(m, field)
    e = true_error(m, sigma, avg)
    return dict(N=m.n_particles, estimate=rec.estimate, true=e, effectivity=rec.estimate / e,
                percent=100 * rec.relative,
                raw_max=float(np.abs(sigma - avg).max() / scale),
                recovered_max=float(np.abs(rec.stress - field(m.x)).max() / scale),
                _rec=rec, _sigma=sigma, _problem=prob)


def lame_scene_dict(h=0.25):
    """The plane-strain quarter annulus of the Lamé cases as a scene (random seeding)."""
    return {"mode": "plane_strain", "materials": {"m": {"E": E, "nu": NU}},
            "regions": [{"name": "tube", "material": "m", "boundary": [
                {"type": "segment", "start": [A_IN, 0], "end": [B_OUT, 0], "tag": "bottom"},
                {"type": "arc", "center": [0, 0], "radius": B_OUT, "start_deg": 0,
                 "end_deg": 90, "tag": "outer"},
                {"type": "segment", "start": [0, B_OUT], "end": [0, A_IN], "tag": "left"},
                {"type": "arc", "center": [0, 0], "radius": A_IN, "start_deg": 90,
                 "end_deg": 0, "tag": "inner"}],
                "seeding": {"type": "random", "h": h, "lloyd": 10}}],
            "bcs": [{"tag": "bottom", "type": "roller"}, {"tag": "left", "type": "roller"},
                    {"tag": "inner", "type": "pressure", "p": P}]}


def adaptive_lame(target=0.3, steps=6):
    """The --target-error loop (dem_static.scene.adapt) on the plane-strain Lamé quarter,
    with the true error and the effectivity of every step."""
    from dem_static.scene.adapt import observed_order, refine_spec
    from dem_static.scene.parse import validate_scene
    from dem_static.scene.run import Stages, run_spec

    warnings.simplefilter("ignore")
    spec = validate_scene(lame_scene_dict(), "lame", check_outputs=False)
    rows, hist = [], []
    for k in range(steps):
        r = run_spec(spec, Stages(), False, 0.0)
        m, rec = r.problem.model, r.recovery
        e = true_error(m, rec.raw, cell_average(m, lambda q: lame_stress("plane_strain", q)))
        hist.append(dict(particles=m.n_particles, percent=100 * rec.relative))
        rows.append(dict(step=k + 1, N=m.n_particles, percent=100 * rec.relative,
                         true_percent=100 * e / np.sqrt(rec.energy.sum()),
                         effectivity=rec.estimate / e))
        if 100 * rec.relative <= target:
            break
        spec = refine_spec(spec, r.problem, rec, target, observed_order(hist))
    return rows


CASES = {
    "Lamé axisymmetric": (lambda h: lame_case("axisymmetric", h), (0.016, 0.008, 0.004)),
    "Lamé plane strain": (lambda h: lame_case("plane_strain", h), (0.08, 0.04, 0.02)),
    "cantilever (Timoshenko)": (cantilever_case, (0.2, 0.1, 0.05)),
}


def main(quick=False, write=False):
    lines = ["| case | N | estimate % | effectivity | raw max err | recovered max err | "
             "bore hoop raw | bore hoop recovered |",
             "|---|---|---|---|---|---|---|---|"]
    print(lines[0])
    for name, (run, hs) in CASES.items():
        for h in (hs[:2] if quick else hs):
            r = run(h)
            bore = (f"{r['bore_raw']:.2e} | {r['bore_recovered']:.2e}" if "bore_raw" in r
                    else "- | -")
            line = (f"| {name} | {r['N']} | {r['percent']:.3g} | {r['effectivity']:.2f} | "
                    f"{r['raw_max']:.2e} | {r['recovered_max']:.2e} | {bore} |")
            print(line, flush=True)
            lines.append(line)
    ad = ["| step | N | estimate % | true % | effectivity |", "|---|---|---|---|---|"]
    print("\nadaptive (--target-error 0.3) on the plane-strain Lamé quarter, random seeding")
    print(ad[0])
    for row in adaptive_lame(0.3, 3 if quick else 6):
        line = (f"| {row['step']} | {row['N']} | {row['percent']:.3g} | "
                f"{row['true_percent']:.3g} | {row['effectivity']:.2f} |")
        print(line, flush=True)
        ad.append(line)
    from verification import section_effectivity
    _, sec_lines, sec_stats = section_effectivity.main(quick, write)
    text = ("# Effectivity of the error estimates\n\n"
            "`python3 -m verification.effectivity` (nu = 0.3, consistent law, graded "
            "random Lloyd cells). Effectivity = estimate / true error in the energy norm of the "
            "cell-average stresses; errors relative to p (Lamé) or the largest bending stress "
            "(cantilever); bore hoop: the largest error of the surface hoop stress at r = a, "
            "raw = the first cell's average, recovered = the recovered surface stress.\n\n"
            + "\n".join(lines) + "\n\nAdaptive refinement to 0.3 % (dem_static/scene/adapt.py) "
            "on the plane-strain Lamé quarter annulus, random Lloyd seeding h = 0.25 to start; "
            "true % = true error / ||sigma*||_E:\n\n" + "\n".join(ad) + "\n\n"
            "## Section resultants\n\n"
            "`python3 -m verification.section_effectivity` (also run by this study; rows in "
            "verification/results/section_effectivity.json). True error: |R - R_exact| of the "
            "link resultant, relative to the case's scale (Girkmann: |Q_ref|, |M_ref|; Lamé: p "
            "times the cut's length (times its r, or times its length again for M); "
            "cantilever: P, P L / 2). Estimate (X1, dem_static/scene/extrapolate.py): "
            "max(|R_h - R_2h|, |R_2h - R_4h| / 4) / 3 from the companion meshes (their "
            "particle counts under 'companions'); 'pair (h, 2h)': its first term alone; 'ZZ "
            "difference': |link resultant - integral of the recovered traction| (the former "
            "estimate, still reported as `recovered_difference`). Mesh 0 and 1: two random "
            "seeds (Girkmann: the junction spacing times 1 and 1.1). (*): no effectivity, the "
            "true error is round-off (a resultant the loads fix: Lamé N at x = 1.5, the "
            "cantilever's N) or below what the reference resolves (Girkmann: Q below 3e-5, M "
            "below 5e-4; Devloo's values are given to 5e-6 and 1.4e-4, and the DEM's limit of "
            "M lies about 3e-4 from it).\n\n" + "\n".join(sec_lines) + "\n\nSpread of the "
            "effectivity over the rows that have one:\n\n" + "\n".join(sec_stats) + "\n")
    if quick and write:
        print("not written: --quick runs a subset; the results files hold the full run")
    else:
        save(RESULTS / "effectivity.md", text, write)
    return lines


if __name__ == "__main__":
    ap = parser(__doc__, write="verification/results/effectivity.md (full run only)")
    ap.add_argument("--quick", action="store_true", help="the two coarsest meshes of each case")
    args = ap.parse_args()
    main(args.quick, args.write)

"""Effectivity of the error estimates of section resultants, on cases with known answers.

For every case and resolution: the section resultants of the scene's run (link forces,
:func:`dem_static.post.section_resultants`), their true errors against the known answer, and
two estimates of those errors:

- ZZ (E2 of dem_static/recovery.py): |link resultant - integral of the recovered traction|;
- X1 (dem_static/scene/extrapolate.py): |R_h - R_2h| / (2^p - 1) from the companion solve on
  the mesh with every spacing twice as coarse, p = 1 (also shown divided by 3, i.e. p = 2).

Cases (known answers):
- Girkmann (dem_static/gallery/girkmann.py): Q and M at the junction against Devloo et al.
  (943.65 N/m, -36.79 N m/m; given to 5e-6 and 1.4e-4 relative). Statically indeterminate.
- Lamé cylinder (p = 1 MPa, a = 1, b = 2, nu = 0.3, graded random Lloyd cells):
  axisymmetric slice [1, 2] x [0, 0.5] with rollers on z = 0, 0.5: N through r = 1.5
  (int sigma_rr r dz per radian) and N through z = 0.2 (int sigma_zz r dr = nu p a^2),
  both indeterminate; the plane-strain quarter annulus: Q and M through x = 1.5 (int
  sigma_xy dy, -int y sigma_xx dy about (1.5, 0), indeterminate) and N through the
  45-degree line (p a: the loads fix it).
- Timoshenko's cantilever (plane stress, L = 4, depth 1, the exact end tractions, one
  particle held): N, Q, M through x = 2 (fixed by the end loads: the true error is the
  quadrature of the parabolic end traction).

    python3 -m verification.section_effectivity [--quick] [--factor F] [--write]

``--factor F`` (default 2, :data:`dem_static.scene.extrapolate.FACTOR`) measures the same
estimate with companions F and F^2 times coarser instead (a cheaper variant: F = 4 costs
about 1/16 + 1/256 of the particles instead of 1/4 + 1/16); the results are then only
printed. ``--write`` (full run, F = 2) writes verification/results/section_effectivity.json.
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from dem_static.gallery import girkmann
from dem_static.scene import Stages, validate_scene
from dem_static.scene.extrapolate import ORDER, QUANTITIES
from dem_static.scene.run import run_spec
from verification.common import RESULTS, parser, save
from verification.consistent_study import A_IN, B_OUT, E, NU, P
from verification.lame import exact as lame_exact

H_AXI = 0.5
CANT = dict(L=4.0, c=0.5, P=1.0e4)


# ------------------------------------------------------------------ scenes
def _region(boundary, h, seed, rate=0.3, far=3.0, a=(A_IN, 0.0), b=None):
    ref = dict(a=list(a), h=h, rate=rate)
    if b is not None:
        ref["b"] = list(b)
    return dict(name="tube", material="m", boundary=boundary,
                seeding=dict(type="random", h=dict(h_far=far * h, refinements=[ref]),
                             lloyd=10, seed=seed))


def lame_axi_scene(h, seed=0):
    seg = lambda a, b, t: dict(type="segment", start=list(a), end=list(b), tag=t)  # noqa: E731
    bnd = [seg((A_IN, 0), (B_OUT, 0), "bottom"), seg((B_OUT, 0), (B_OUT, H_AXI), "outer"),
           seg((B_OUT, H_AXI), (A_IN, H_AXI), "top"), seg((A_IN, H_AXI), (A_IN, 0), "inner")]
    rc = 0.5 * (A_IN + B_OUT)
    return dict(title="lame-axi", mode="axisymmetric", materials=dict(m=dict(E=E, nu=NU)),
                regions=[_region(bnd, h, seed, b=(A_IN, H_AXI))],
                bcs=[dict(tag="bottom", type="roller"), dict(tag="top", type="roller"),
                     dict(tag="inner", type="pressure", p=P)],
                sections=[dict(name="r=1.5", polyline=[[rc, -0.1], [rc, H_AXI + 0.1]],
                               point=[rc, 0.0]),
                          dict(name="z=0.2", polyline=[[B_OUT + 0.1, 0.2], [A_IN - 0.1, 0.2]],
                               point=[rc, 0.2], normal=[0.0, 1.0])])


def lame_ps_scene(h, seed=0):
    arc = dict(type="arc", center=[0, 0])
    bnd = [dict(type="segment", start=[A_IN, 0], end=[B_OUT, 0], tag="bottom"),
           dict(arc, radius=B_OUT, start_deg=0, end_deg=90, tag="outer"),
           dict(type="segment", start=[0, B_OUT], end=[0, A_IN], tag="left"),
           dict(arc, radius=A_IN, start_deg=90, end_deg=0, tag="inner")]
    d = 2.0 * B_OUT / math.sqrt(2.0)
    return dict(title="lame-ps", mode="plane_strain", materials=dict(m=dict(E=E, nu=NU)),
                regions=[_region(bnd, h, seed, rate=0.5, far=2.0, a=(0.0, 0.0))],
                bcs=[dict(tag="bottom", type="roller"), dict(tag="left", type="roller"),
                     dict(tag="inner", type="pressure", p=P)],
                sections=[dict(name="x=1.5", polyline=[[1.5, -0.1], [1.5, B_OUT]],
                               point=[1.5, 0.0], normal=[1.0, 0.0]),
                          dict(name="45deg", polyline=[[0.0, 0.0], [d, d]], point=[0.0, 0.0])])


def cantilever_spec(h, seed=0):
    """Timoshenko's cantilever with its exact end tractions (callables put into the
    validated scene's conditions)."""
    from verification.effectivity import cantilever_stress as sig
    L, c = CANT["L"], CANT["c"]
    data = dict(title="cantilever", mode="plane_stress", thickness=1.0,
                materials=dict(m=dict(E=E, nu=NU)),
                regions=[dict(name="beam", material="m", rectangle=[0.0, -c, L, c],
                              tags=["bottom", "right", "top", "left"],
                              seeding=dict(type="random", lloyd=10, seed=seed, h=dict(
                                  h_far=h, refinements=[dict(a=[L, -c], b=[L, c], h=h / 2,
                                                             rate=0.3)])))],
                bcs=[dict(tag="left", type="traction", t=[0.0, 0.0]),
                     dict(tag="right", type="traction", t=[0.0, 0.0])],
                constraints=[dict(near=[0.75 * L, 0.0], ux=0.0, uy=0.0, theta=0.0)],
                sections=[dict(name="x=2", polyline=[[L / 2, -c - 0.1], [L / 2, c + 0.1]],
                               point=[L / 2, 0.0], normal=[1.0, 0.0])])
    spec = validate_scene(data, "cantilever", check_outputs=False)
    for bc in spec.bcs:
        sgn = -1.0 if bc["tag"] == "left" else 1.0
        bc["t"] = (lambda x, sgn=sgn: np.column_stack([sig(x)[:, 0] * sgn,
                                                       sig(x)[:, 2] * sgn]))
    return spec


# ------------------------------------------------------------------ exact answers
def _gauss(f, a, b, n=200):
    t, w = np.polynomial.legendre.leggauss(n)
    x = 0.5 * (b - a) * t + 0.5 * (a + b)
    return 0.5 * (b - a) * float(np.sum(w * f(x)))


def lame_exact_sections():
    k = P * A_IN ** 2 / (B_OUT ** 2 - A_IN ** 2)
    rc = 0.5 * (A_IN + B_OUT)
    stt = lambda r: lame_exact(r, A_IN, B_OUT, P, E, NU)[1]          # noqa: E731
    srr = lambda r: 2 * k - stt(r)                                    # noqa: E731
    axi = {"r=1.5": dict(N=srr(rc) * rc * H_AXI),
           "z=0.2": dict(N=NU * P * A_IN ** 2)}
    # plane strain, x = 1.5, y in [0, sqrt(b^2 - x^2)] (x > a: the whole chord is material)
    x0, y1 = 1.5, math.sqrt(B_OUT ** 2 - 1.5 ** 2)

    def cart(y):
        r = np.hypot(x0, y)
        c, s = x0 / r, y / r
        sr, st = srr(r), stt(r)
        return sr * c * c + st * s * s, (sr - st) * c * s

    ps = {"x=1.5": dict(N=_gauss(lambda y: cart(y)[0], 0, y1),
                        Q=_gauss(lambda y: cart(y)[1], 0, y1),
                        M=-_gauss(lambda y: y * cart(y)[0], 0, y1)),
          "45deg": dict(N=P * A_IN)}
    return axi, ps


# ------------------------------------------------------------------ measurement
def rows_for(case, spec, exact, scales, per_length=False, seed=0):
    """One row per known resultant of one run (with its companions)."""
    warnings.simplefilter("ignore")
    fine = run_spec(spec, Stages(), False, 0.0).summary
    out = []
    for name, ex in exact.items():
        sec = fine["sections"][name]
        est = sec["estimate"]
        div = sec["per_length"]["r"] if per_length else 1.0
        val = sec["per_length"] if per_length else sec
        coarser = est["coarser"] or {q: math.nan for q in QUANTITIES}
        for q, v in ex.items():
            x1 = abs(sec[q] - est["coarse"][q]) / div
            x2 = abs(est["coarse"][q] - coarser[q]) / div
            out.append(dict(case=case, section=name, q=q, seed=seed, N=fine["particles"],
                            Nc=est["companion_particles"], value=val[q], exact=v,
                            scale=scales[q], true=abs(val[q] - v),
                            zz=sec["recovered_difference"][q] / div, x1=x1, x2=x2,
                            estimate=est[q] / div))
    return out


def girkmann_levels(quick=False, scale=1.0):
    js = (0.024, 0.012, 0.006) if quick or scale != 1 else (0.024, 0.012, 0.006, 0.003)
    return [dict(junction_size=scale * j, size=min(8 * scale * j, 0.2), shell_rate=0.02,
                 ring_size=2 * scale * j) for j in js]


def measure(quick=False):
    rows = []
    ref = dict(Q=girkmann.Q_REF, M=girkmann.M_REF)
    for seed, scale in enumerate((1.0,) if quick else (1.0, 1.1)):
        for p in girkmann_levels(quick, scale):
            spec = validate_scene(girkmann.scene(**p), "girkmann", check_outputs=False)
            rows += rows_for("Girkmann (hex ring)", spec, {"junction": ref},
                             dict(Q=abs(ref["Q"]), M=abs(ref["M"])), per_length=True,
                             seed=seed)
            print(rows[-1], flush=True)
    axi, ps = lame_exact_sections()
    seeds = (0,) if quick else (0, 1)
    hs_axi = (0.02, 0.01) if quick else (0.02, 0.01, 0.005)
    hs_ps = (0.08, 0.04) if quick else (0.08, 0.04, 0.02)
    for seed in seeds:
        for h in hs_axi:
            spec = validate_scene(lame_axi_scene(h, seed), "lame", check_outputs=False)
            rows += rows_for("Lamé axisymmetric", spec, axi,
                             dict(N=P * 1.5 * H_AXI), seed=seed)
            print(rows[-1], flush=True)
        for h in hs_ps:
            spec = validate_scene(lame_ps_scene(h, seed), "lame", check_outputs=False)
            rows += rows_for("Lamé plane strain", spec, ps,
                             dict(N=P * (B_OUT - A_IN), Q=P * (B_OUT - A_IN),
                                  M=P * (B_OUT - A_IN) ** 2), seed=seed)
            print(rows[-1], flush=True)
        for h in (0.1, 0.05) if quick else (0.1, 0.05, 0.025):
            L, c, Pl = CANT["L"], CANT["c"], CANT["P"]
            ex = {"x=2": dict(N=0.0, Q=-Pl, M=Pl * L / 2)}
            rows += rows_for("cantilever (end tractions)", cantilever_spec(h, seed), ex,
                             dict(N=Pl, Q=Pl, M=Pl * L / 2), seed=seed)
            print(rows[-1], flush=True)
    return rows


def resolved(r):
    """False where the true error is round-off (a resultant the loads fix) or below what the
    reference resolves (Girkmann: Q to 5e-6, M to 1.4e-4 relative, and the DEM's limit of M
    differs from it by about 3e-4: rows below 3e-5 and 5e-4)."""
    rel = r["true"] / r["scale"]
    if rel < 1e-10:
        return False
    if r["case"].startswith("Girkmann"):
        return rel > (3e-5 if r["q"] == "Q" else 5e-4)
    return True


def _factor() -> float:
    """The companions' coarsening factor in force (``--factor``)."""
    from dem_static.scene import extrapolate
    return extrapolate.FACTOR


def table(rows):
    g = _factor() ** ORDER
    lines = ["| case | section | q | mesh | N | companions | true err | ZZ difference: eff | "
             "pair (h, 2h): eff | estimate (X1) | effectivity |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        s = r["scale"]
        ok = resolved(r)
        eff = lambda e: (f"{e / r['true']:.2f}" if ok else "-")     # noqa: E731
        true = f"{r['true'] / s:.2e}" + ("" if ok else " (*)")
        lines.append(f"| {r['case']} | {r['section']} | {r['q']} | {r['seed']} | {r['N']} | "
                     f"{' / '.join(map(str, r['Nc']))} | {true} | {eff(r['zz'])} | "
                     f"{eff(r['x1'] / (g - 1))} | {r['estimate'] / s:.2e} | "
                     f"{eff(r['estimate'])} |")
    return lines


def spread(rows, key, n_min=0):
    e = np.array([key(r) / r["true"] for r in rows if resolved(r) and r["N"] >= n_min])
    return dict(n=len(e), band=float(np.mean((e >= 0.5) & (e <= 2))),
                low=float(np.mean(e < 0.5)), high=float(np.mean(e > 2)),
                min=float(e.min()), median=float(np.median(e)), max=float(e.max()))


def main(quick=False, write=False):
    import json
    rows = measure(quick)
    lines = table(rows)
    g = _factor() ** ORDER
    summary = {name: spread(rows, key) for name, key in (
        ("ZZ difference", lambda r: r["zz"]), ("pair (h, 2h)", lambda r: r["x1"] / (g - 1)),
        ("pair (h, 2h), p = 1", lambda r: r["x1"]), ("estimate (X1)", lambda r: r["estimate"]))}
    summary["estimate (X1), N >= 1000"] = spread(rows, lambda r: r["estimate"], 1000)
    stats = ["| estimate | rows | in 0.5-2 | below 0.5 | above 2 | min | median | max |",
             "|---|---|---|---|---|---|---|---|"]
    for name, d in summary.items():
        stats.append(f"| {name} | {d['n']} | {100 * d['band']:.0f} % | {100 * d['low']:.0f} % | "
                     f"{100 * d['high']:.0f} % | {d['min']:.2f} | {d['median']:.2f} | "
                     f"{d['max']:.3g} |")
    print("\n".join(lines + [""] + stats))
    if not quick and _factor() == 2.0:     # the tables go into effectivity.md
        save(RESULTS / "section_effectivity.json", json.dumps(rows, indent=1, default=float),
             write)
    elif write:
        print("not written: --quick or --factor runs are printed only")
    return rows, lines, stats


if __name__ == "__main__":
    ap = parser(__doc__, write="verification/results/section_effectivity.json")
    ap.add_argument("--quick", action="store_true", help="fewer meshes")
    ap.add_argument("--factor", type=float, default=None,
                    help="companion coarsening factor (default 2; other values print only)")
    args = ap.parse_args()
    if args.factor is not None:
        from dem_static.scene import extrapolate
        extrapolate.FACTOR = args.factor
    main(args.quick, args.write)

"""Curved boundaries: the chord rule, boundary-cell quality by seeding, and the convergence of
the largest particle stress error on the Lamé cylinder and the Kirsch plate (consistent law,
nu = 0.3). Prints the tables; with --write also writes verification/results/curved_study.md.

Run: python3 -m verification.curved_study [--write]
"""

from __future__ import annotations

import math
import sys
import time
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from dem_static.gallery import curved as C          # noqa: E402
from dem_static.recovery import recover, surface_stress  # noqa: E402
from dem_static.scene import run_scene              # noqa: E402
from dem_static.verify import lame_stress_error     # noqa: E402
from meshing import (Arc, Conforming, Lattice, Layered, RandomSeeding, Refinement,  # noqa: E402
                     Region, Scene, Segment, SizeField, tessellate)
from meshing.seeding import boundary_cell_quality   # noqa: E402
from verification.common import RESULTS, parser, save  # noqa: E402


def run(d):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return run_scene(d, write=False)


def orders(hs, errs):
    return ["-"] + [f"{math.log(errs[k - 1] / errs[k]) / math.log(hs[k - 1] / hs[k]):.2f}"
                    for k in range(1, len(errs))]


def chords_per_cell(tess, tags):
    k = np.flatnonzero(np.isin(tess.face_tag, [tess.tag_id(t) for t in tags]))
    return len(k) / max(1, len(np.unique(tess.face_cell[k])))


def chord_rule(lines):
    lines += ["## 1. Chord rule: Lamé quarter annulus, layered seeding along the arcs", "",
              "Plane strain, a = 1, b = 2 m, layers = (b - a)/h. `1e-3 h`: the old default "
              "sagitta tolerance; `default`: the new rule (the seeding's bisectors only); "
              "`0.15 h^2`: the issue's measured tolerance.", "",
              "| rule | h | particles | chords per arc cell | max stress error / p | order |",
              "|---|---|---|---|---|---|"]
    hs = (0.1, 0.05, 0.025, 0.0125)
    for name, tol in (("1e-3 h", lambda h: 1e-3 * h), ("0.15 h^2", lambda h: 0.15 * h * h),
                      ("default", lambda h: None)):
        errs, rows = [], []
        for h in hs:
            r = run(C.lame_quarter(h, None, "layered", chord_tol=tol(h)))
            tess = r.problem.model
            errs.append(lame_stress_error(r))
            k = np.isin(tess.face_tag, [tess.tags.index("inner"), tess.tags.index("outer")])
            cpc = k.sum() / len(np.unique(tess.face_cell[k]))
            rows.append((h, r.summary["particles"], cpc, errs[-1]))
        for (h, n, cpc, e), o in zip(rows, orders(hs, errs)):
            lines.append(f"| {name} | {h:g} | {n} | {cpc:.2f} | {e:.2e} | {o} |")
    lines.append("")


def quality(lines):
    ring = [Segment((1, 0), (2, 0), "bottom"), Arc((0, 0), 2, 0, math.pi / 2, "outer"),
            Segment((0, 2), (0, 1), "left"), Arc((0, 0), 1, math.pi / 2, 0, "inner")]
    plate = [Segment((0.1, 0), (1, 0), "bottom"), Segment((1, 0), (1, 1), "right"),
             Segment((1, 1), (0, 1), "top"), Segment((0, 1), (0, 0.1), "left"),
             Arc((0, 0), 0.1, math.pi / 2, 0, "hole")]
    g = SizeField(0.05, [Refinement(None, 0.01, 0.25, arc=(0, 0, 0.1, 0, math.pi / 2))])
    lines += ["## 2. Boundary cells by seeding (default chord rule)", "",
              "Per boundary cell and edge: `offset` = distance from the free face's centroid to "
              "the foot of the seed's perpendicular over the face length (faces shorter than "
              "0.3 sqrt(area) skipped); `distance` = the seed's distance to the face over the "
              "cell's depth behind the seed. Poor: offset > 0.4 (off foot) or distance < 0.3 "
              "(cut cell); tessellate warns when at least 1 % of the boundary cells are poor.",
              "",
              "| domain | seeding | cells | chords per arc cell | max offset | min distance |"
              " off foot | slivers |", "|---|---|---|---|---|---|---|---|"]
    for dname, geo, tags, h in (("quarter annulus", ring, ("inner", "outer"), 0.05),
                                ("plate with hole", plate, ("hole",), g)):
        for sname, sd in (("lattice square", Lattice("square", h=0.05)),
                          ("lattice hex", Lattice("hex", h=0.05)),
                          ("random + Lloyd", RandomSeeding(h=h)),
                          ("conforming random", Conforming(h=h)),
                          ("conforming hex", Conforming(h=h, interior="hex"))):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                tess = tessellate(Scene([Region("r", geo, seeding=sd)]))
            q = boundary_cell_quality(tess)
            lines.append(f"| {dname} | {sname} | {tess.n_cells} | "
                         f"{chords_per_cell(tess, tags):.2f} | {q['max_offset']:.3f} | "
                         f"{q['min_distance']:.3f} | {q['off_foot']} | {q['sliver']} |")
    lines.append("")


def lame(lines):
    lines += ["## 3. Lamé cylinder on graded cells (h_near = h/3 at r = a, rate 0.25)", "",
              "| mode | seeding | h | particles | max stress error / p | order (in h) |",
              "|---|---|---|---|---|---|"]
    hs = (0.1, 0.05, 0.025, 0.0125)
    for mode, make in (("axisymmetric", C.lame_axisymmetric), ("plane strain", C.lame_quarter)):
        for kind, lloyd in (("random", 10), ("random", 40), ("conforming", 10),
                            ("conforming", 40)):
            errs, ns = [], []
            for h in hs:
                r = run(make(h, h / 3, kind, lloyd=lloyd))
                errs.append(lame_stress_error(r))
                ns.append(r.summary["particles"])
            for h, n, e, o in zip(hs, ns, errs, orders(hs, errs)):
                lines.append(f"| {mode} | {kind}, lloyd {lloyd} | {h:g} | {n} | {e:.2e} | {o} |")
    lines.append("")


def kirsch(lines):
    lines += ["## 4. Kirsch plate (hole a = 0.1, quarter plate 1 x 1, exact tractions as "
              "expressions, rate 0.15)", "",
              "| seeding | h_far / h_near | particles | sigma_xx at hole particle / exact - 1 |"
              " recovered surface sigma_xx at hole / exact - 1 |"
              " max error on x = 0 / s0 | max error anywhere / s0 |",
              "|---|---|---|---|---|---|---|"]
    for kind, lloyd in (("random", 10), ("random", 40), ("conforming", 10)):
        for hf, hn in ((0.08, 0.01), (0.04, 0.005), (0.02, 0.0025), (0.01, 0.00125)):
            r = run(C.kirsch(hf, hn, kind, rate=0.15, lloyd=lloyd))
            x = r.seeds
            ex = C.kirsch_stress(x)
            i = int(np.argmin(np.hypot(x[:, 0], x[:, 1] - C.HOLE)))
            line = x[:, 0] < hn
            e = np.abs(r.stress - ex).max(1) / C.S0
            p = r.problem
            hole = p.faces("hole")
            c = p.model.face_c[hole]
            k = int(np.argmin(np.hypot(c[:, 0], c[:, 1] - C.HOLE)))
            surf = surface_stress(p, recover(p, r.solution, r.stress), hole[[k]])[0, 0]
            surf_err = surf / C.kirsch_stress(c[[k]])[0, 0] - 1
            lines.append(f"| {kind}, lloyd {lloyd} | {hf:g} / {hn:g} | {r.summary['particles']} | "
                         f"{r.stress[i, 0] / ex[i, 0] - 1:+.2e} | {surf_err:+.2e} | "
                         f"{e[line].max():.2e} | "
                         f"{e.max():.2e} |")
    lines.append("")


def main(write=False):
    t0 = time.time()
    lines = ["# Curved boundaries study", "",
             "Generated by `python3 -m verification.curved_study` (consistent volumetric law, "
             "nu = 0.3, direct solver).", ""]
    for part in (chord_rule, quality, lame, kirsch):
        part(lines)
        print(f"{part.__name__} done at {time.time() - t0:.0f} s", flush=True)
    lines.append(f"Total time {time.time() - t0:.0f} s.")
    print("\n".join(lines))
    save(RESULTS / "curved_study.md", "\n".join(lines) + "\n", write)


if __name__ == "__main__":
    main(parser(__doc__, write="verification/results/curved_study.md").parse_args().write)

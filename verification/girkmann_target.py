"""Recipes for ``dem-static girkmann --target PCT``: worst error over neighbouring meshes, and cost.

    python3 -m verification.girkmann_target [--quick]

For every candidate recipe (a dict of :func:`dem_static.gallery.girkmann.scene` parameters)
the benchmark runs on the 27 neighbouring meshes junction size x {0.9, 1, 1.1}, shell rate
x {0.8, 1, 1.25} and three ring variants (ring seeds 0, 1, 2 for a random ring; for a lattice
ring, whose seeding has no randomness, its spacing x {0.9, 1, 1.1}, which moves the lattice's
phase against the junction). The recipe's bound is the worst |Q| and |M| error over those 27
meshes (against Devloo et al.); its cost is the median of 5 in-process pipeline times
(:func:`dem_static.gallery.girkmann.pipeline`: mesh -> model -> assemble -> solve ->
resultants) of the recipe itself, after a warm-up run.

Prints the table; ``--write`` writes verification/results/girkmann_target.md and .json. The recipe table of
dem_static/gallery/girkmann.py (``RECIPES``) is copied from the printed ``RECIPES = ...``
block: bounds are the measured worst errors rounded up to 0.01 %.
"""

from __future__ import annotations

import itertools
import json
import math
import platform
import statistics

from dem_static.gallery import girkmann as G

from verification.common import RESULTS, parser, save

# candidates: the layered collar (girkmann_scatter.md) owning nothing ("shell": the shell's
# cut column mirrored into the collar, the default) or the cut ("collar": coarse junctions)
_C = dict(ring="hex")
CANDIDATES = [
    # shell graded slowly (rate 0.02-0.03) to a coarse far size: the edge zone (the moment
    # peaks 0.77 m from the junction) stays fine, the membrane part far away is cheap
    dict(_C, junction_size=0.04, size=0.15, shell_rate=0.02, ring_size=0.08, collar=2,
         collar_owner="collar"),
    dict(_C, junction_size=0.03, size=0.2, shell_rate=0.02, ring_size=0.06, collar=3,
         collar_owner="collar"),
    dict(_C, junction_size=0.03, size=0.15, shell_rate=0.02, ring_size=0.06, collar=3,
         collar_owner="collar"),
    dict(_C, junction_size=0.03, size=0.1, shell_rate=0.03, ring_size=0.06, collar=3,
         collar_owner="collar"),
    dict(_C, junction_size=0.02, size=0.15, shell_rate=0.02, ring_size=0.05, collar=4,
         collar_owner="collar"),
    dict(_C, junction_size=0.015, size=0.15, shell_rate=0.02, ring_size=0.05, collar=4),
    dict(_C, junction_size=0.01, size=0.15, shell_rate=0.02, ring_size=0.03, collar=5),
    # shell graded fast (rate 0.2-0.25) to 0.05-0.07 m
    dict(_C, junction_size=0.03, size=0.07, shell_rate=0.25, ring_size=0.06, collar=3,
         collar_owner="collar"),
    dict(_C, junction_size=0.03, size=0.05, shell_rate=0.2, ring_size=0.06, collar=3,
         collar_owner="collar"),
    dict(_C, junction_size=0.02, size=0.05, shell_rate=0.2, ring_size=0.05, collar=4,
         collar_owner="collar"),
    dict(_C, junction_size=0.015, size=0.05, shell_rate=0.2, ring_size=0.04, collar=4),
    dict(_C, junction_size=0.01, size=0.05, shell_rate=0.15, ring_size=0.03, collar=5),
    dict(_C, junction_size=0.0075, size=0.05, shell_rate=0.1, ring_size=0.02, collar=6),
]
# measured and dropped (first studies, 2026-12-16, collar owning the cut): size 0.1 with shell
# rate 0.3 (worst M 0.63 %, 0.59 %: the shell too coarse where its moment peaks); junction
# 0.04 (one layer among the neighbours: worst M 0.45 %); junction 0.005 and 0.0035 with the
# collar owning the cut (worst M 0.34 %, 0.19 %: its tilted first column biases fine junctions);
# second study: junction 0.02 m far 0.07 m (collar owns, 0.36 %), 0.02 m far 0.05 m (shell
# owns, 0.29 %), 0.015 m far 0.07 m (0.11 %, slower than far 0.05 m), 0.005 m far 0.05 m
# (shell owns, 0.069 %, 1.0 s)
FACTORS = (0.9, 1.0, 1.1)
RATE_FACTORS = (0.8, 1.0, 1.25)


def neighbours(recipe):
    """The 27 neighbouring parameter sets of ``recipe``."""
    ring_variants = ([dict(seed=s) for s in (0, 1, 2)] if recipe["ring"] == "random" else
                     [dict(ring_size=recipe["ring_size"] * f) for f in FACTORS])
    for fj, fr, rv in itertools.product(FACTORS, RATE_FACTORS, ring_variants):
        p = dict(recipe)
        p.update(junction_size=recipe["junction_size"] * fj,
                 shell_rate=recipe["shell_rate"] * fr, **rv)
        yield p


def study(recipe, repeats=5):
    rows = []
    for p in neighbours(recipe):
        r = G.pipeline(**p)
        rows.append(dict(params=p, Q_error_pct=100 * r["Q_error"], M_error_pct=100 * r["M_error"],
                         particles=r["particles"]))
    me = G.pipeline(**recipe)
    times = [G.pipeline(**recipe)["time"] for _ in range(repeats)]
    worst_Q = max(abs(r["Q_error_pct"]) for r in rows)
    worst_M = max(abs(r["M_error_pct"]) for r in rows)
    return dict(recipe=recipe, particles=me["particles"], Q_error_pct=100 * me["Q_error"],
                M_error_pct=100 * me["M_error"], worst_Q_pct=worst_Q, worst_M_pct=worst_M,
                worst_pct=max(worst_Q, worst_M),
                M_range_pct=[min(r["M_error_pct"] for r in rows),
                             max(r["M_error_pct"] for r in rows)],
                time_s=statistics.median(times), times_s=times, neighbours=rows)


def main(argv=None):
    ap = parser(__doc__, write="verification/results/girkmann_target.md and .json (full run "
                               "only)")
    ap.add_argument("--quick", action="store_true",
                    help="the three cheapest candidates only (printed, never written)")
    args = ap.parse_args(argv)
    if args.quick and args.write:
        ap.error("--quick runs three of the candidates; --write keeps the full table")
    cands = CANDIDATES[:3] if args.quick else CANDIDATES
    out = []
    for c in cands:
        s = study(c)
        out.append(s)
        print(f"{s['particles']:6d} particles  worst |Q| {s['worst_Q_pct']:.3f} %  worst |M| "
              f"{s['worst_M_pct']:.3f} %  (M {s['M_range_pct'][0]:+.3f}..{s['M_range_pct'][1]:+.3f})"
              f"  time {s['time_s']:.3f} s  {c}", flush=True)
    meta = dict(machine=platform.node(), python=platform.python_version())
    save(RESULTS / "girkmann_target.json", json.dumps(dict(meta=meta, studies=out), indent=1,
                                                      default=float), args.write)
    lines = ["# Girkmann recipes: worst error over neighbouring meshes, and cost", "",
             "Regenerate: `python3 -m verification.girkmann_target` (times depend on the load).",
             "Neighbours: junction size x {0.9, 1, 1.1}, shell rate x {0.8, 1, 1.25}, "
             "ring lattice spacing x {0.9, 1, 1.1} (ring seeds 0-2 for a random ring): 27 "
             "meshes per recipe. Time: median of 5 in-process pipelines "
             "(`girkmann.pipeline`: mesh -> model -> assemble -> solve -> resultants).", "",
             "| particles | Q err % | M err % | worst abs Q % | worst abs M % | M range % | "
             "time s | recipe |", "|---|---|---|---|---|---|---|---|"]
    for s in out:
        lines.append(f"| {s['particles']} | {s['Q_error_pct']:+.3f} | {s['M_error_pct']:+.3f} | "
                     f"{s['worst_Q_pct']:.3f} | {s['worst_M_pct']:.3f} | "
                     f"{s['M_range_pct'][0]:+.3f}..{s['M_range_pct'][1]:+.3f} | "
                     f"{s['time_s']:.3f} | `{json.dumps(s['recipe'])}` |")
    # the table for dem_static/gallery/girkmann.py: cheapest first, only recipes that beat
    # every cheaper one on the bound
    table, best = [], math.inf
    for s in sorted(out, key=lambda s: s["time_s"]):
        bound = math.ceil(100 * s["worst_pct"] - 1e-9) / 100
        if bound < best:
            table.append((bound, s["time_s"], s["recipe"]))
            best = bound
    block = ["RECIPES = ("] + [f"    ({b}, {t:.3f}, {r!r})," for b, t, r in table] + [")"]
    lines += ["", "Recipe table (bound %, time s, parameters), cheapest first, for "
              "dem_static/gallery/girkmann.py:", "", "```python", *block, "```"]
    print("\n".join(lines))
    save(RESULTS / "girkmann_target.md", "\n".join(lines) + "\n", args.write)


if __name__ == "__main__":
    main()

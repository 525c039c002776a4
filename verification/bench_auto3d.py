"""Solve times of the direct and amg backends on 3D models: what ``solver="auto"`` predicts
(:data:`dem_static.solvers.COST_3D`, :func:`dem_static.solvers.predicted_costs`).

    python3 -m verification.bench_auto3d [--repeat 3]

Cubic-lattice boxes (nu = 0.3, clamped base, end traction) of 8^3 ... 14^3 particles and the
Girkmann wedge (2 degrees, one cell thick: a thin shell) at two resolutions. Times are the
backend's setup + solve (assembly excluded), medians of ``--repeat`` runs; w is the
model's width :func:`dem_static.solvers.width` (3 N / free faces in 3D).
"""

from __future__ import annotations

import argparse
import statistics

from dem_static import Material, Problem, solve
from dem_static.gallery import girkmann as G
from dem_static.solid import build_model3d
from dem_static.solvers import predicted_costs, width
from dem_static.solvers.amg import SHELL
from meshing.solid import Cubic, box


def boxes(sizes):
    for n in sizes:
        m = build_model3d(box((0, 0, 0), (1, 1, 1), Cubic(1.0 / n)), Material(1.0, 0.3))
        p = Problem(m)
        p.prescribe("zmin", (0, 0, 0))
        p.traction("zmax", (0, 1e-3, 1e-3))
        yield f"box {n}^3", p, {}


def wedges():
    for mesh in (dict(junction_size=0.02, size=0.1, layers=4), {}):
        p, _ = G.sector_problem(2.0, **mesh)
        yield f"girkmann wedge {mesh.get('layers', 10)} layers", p, SHELL


def timed(problem, solver, options, repeat):
    times = []
    for _ in range(repeat):
        info = solve(problem, solver, **options).info
        times.append(info["setup_time"] + info["solve_time"])
    return statistics.median(times)


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--sizes", type=int, nargs="*", default=[8, 10, 12, 14])
    args = ap.parse_args(argv)
    print(f"{'model':>28} {'N':>6} {'w':>5} | {'direct s':>9} {'amg s':>7} | "
          f"{'predicted direct':>16} {'amg':>6}")
    for name, p, amg_options in list(boxes(args.sizes)) + list(wedges()):
        m = p.model
        d = timed(p, "direct", {}, args.repeat)
        a = timed(p, "amg", amg_options, args.repeat)
        c = predicted_costs(m)
        print(f"{name:>28} {m.n_particles:6d} {width(m):5.2f} | {d:9.3f} {a:7.3f} | "
              f"{c['direct']:16.3f} {c['amg']:6.3f}", flush=True)


if __name__ == "__main__":
    main()

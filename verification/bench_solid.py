"""Time and memory of each stage of a 3D run (mesh, model, assemble, solve) on cubic-lattice
boxes of about 1e3, 1e4 and 1e5 particles (nu = 0.3, clamped base, end traction, AMG-CG).

    python3 -m verification.bench_solid [--sizes 1000 10000 100000] [--repeat 3] [--direct]

Memory: ``peak`` is the tracemalloc peak of the stage (numpy and Python allocations; the
PyAMG / SuperLU C++ work arrays are not seen by it), ``rss`` the process's maximum resident
set size after the solve (monotonic). Above 2e4 particles tracemalloc is off (it slowed the
mesh stage by an order of magnitude) and only rss is reported.
"""

from __future__ import annotations

import argparse
import resource
import statistics
import time
import tracemalloc

import numpy as np

from dem_static.materials import Material
from dem_static import Problem, solve
from dem_static.constraints import check_constrained
from dem_static.solid import build_model3d
from meshing.solid import Cubic, box


TRACE = True      # tracemalloc slows the Python-heavy stages (Qhull ridge lists) a lot


def _stage(fn):
    if TRACE:
        tracemalloc.start()
    t0 = time.perf_counter()
    out = fn()
    dt = time.perf_counter() - t0
    peak = 0
    if TRACE:
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    return out, dt, peak / 2**20, rss


def run(n_target, solver="amg"):
    n = max(2, round(n_target ** (1 / 3)))
    h = 1.0 / n
    rows = {}
    tess, *rows["mesh"] = _stage(lambda: box((0, 0, 0), (1, 1, 1), Cubic(h)))
    model, *rows["model"] = _stage(lambda: build_model3d(tess, Material(1.0, 0.3)))
    prob = Problem(model)
    prob.prescribe("zmin", (0, 0, 0))
    prob.traction("zmax", (1e-3, 0, 1e-3))
    check_constrained(prob)
    asm, *rows["assemble"] = _stage(prob.assemble)
    sol, *rows["solve"] = _stage(lambda: solve(prob, solver, tol=1e-8))
    info = sol.info
    rows["solve"][0] -= info["assemble_time"]          # solve assembles again
    return dict(N=model.n_particles, dofs=6 * model.n_particles, nnz=asm.K.nnz, rows=rows,
                iterations=info["iterations"], residual=info["relative_residual"],
                qhull=tess.stats["qhull_time"])


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", type=int, nargs="*", default=[1000, 10000, 100000])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--direct", action="store_true", help="solve with SuperLU instead")
    args = ap.parse_args(argv)
    solver = "direct" if args.direct else "amg"
    print(f"solver {solver}; times in s (median of repeats), memory in MiB")
    print(f"{'N':>7} {'DOFs':>7} {'nnz(K)':>10} | {'mesh':>6} {'model':>6} {'assem':>6} "
          f"{'solve':>7} | {'peak mesh/model/asm/solve':>27} | {'rss':>6} | it")
    global TRACE
    for size in args.sizes:
        reps = args.repeat if size <= 20000 else 1
        TRACE = size <= 20000           # above: rss only (peak printed as 0)
        runs = [run(size, solver) for _ in range(reps)]
        r = runs[-1]
        t = {k: statistics.median(x["rows"][k][0] for x in runs) for k in r["rows"]}
        peaks = "/".join(f"{r['rows'][k][1]:.0f}" for k in ("mesh", "model", "assemble", "solve"))
        print(f"{r['N']:>7} {r['dofs']:>7} {r['nnz']:>10} | {t['mesh']:6.2f} {t['model']:6.2f} "
              f"{t['assemble']:6.2f} {t['solve']:7.2f} | {peaks:>27} | "
              f"{r['rows']['solve'][2]:6.0f} | {r['iterations']} (res {r['residual']:.1e}, "
              f"qhull {r['qhull']:.2f} s)", flush=True)


if __name__ == "__main__":
    main()

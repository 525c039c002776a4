"""Time per stage and peak memory per rank of a distributed PETSc run (per-rank assembly).

    mpiexec --allow-run-as-root --oversubscribe -n P python3 -m verification.petsc_stages \\
        --dim 2 --particles 1000000 [--method gamg] [--partition bisection] [--lloyd 3]
        [--petsc-options "-pc_gamg_threshold 0"]

Rank 0 meshes (a 2D hex block, plane strain, nu = 0.3, left held, traction on the right; or
a 3D box 1 x 1 x 2 of random seeds with ``--lloyd`` Lloyd iterations, 3 by default, consistent
law, bottom held, traction on top), builds the model and the energy terms; the particles
are partitioned, each rank assembles its own rows, PETSc solves (CG + GAMG with the rigid
modes, to the relative residual 1e-8), and the solution is gathered on rank 0. Prints one
JSON line on rank 0 (stage seconds, peak resident MB of every rank, iterations, ghost
particles per rank, the Lloyd iterations and the GAMG threshold); ``--write`` appends it to
verification/results/petsc_stages.json (``--table`` prints the stored runs as markdown).
One BLAS thread per process.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

STORE = Path(__file__).resolve().parent / "results" / "petsc_stages.json"


def build(dim, particles, lloyd=3):
    """(problem, stage times) of the case with about ``particles`` particles (rank 0); 3D:
    ``lloyd`` Lloyd iterations of the random seeds."""
    import numpy as np

    from dem_static import Material
    times = {}
    t = time.perf_counter()
    if dim == 2:
        from dem_static import Problem, build_model
        from dem_static.gallery.lattices import block
        h = 0.004 * np.sqrt(72106 / particles)          # hex block: 72 106 at h = 0.004
        tess = block("hex", h=h)
        times["mesh"] = time.perf_counter() - t
        t = time.perf_counter()
        p = Problem(build_model(tess, Material(1.0, 0.3)))
        p.prescribe("left", (0.0, 0.0))
        p.traction("right", (1e-3, 2e-4))
    else:
        from meshing.solid import Random, box
        from dem_static import Problem
        from dem_static.solid import build_model3d
        h = (2.0 / particles) ** (1.0 / 3.0)            # box 1 x 1 x 2
        tess = box((0, 0, 0), (1, 1, 2), Random(h, lloyd=lloyd, seed=0))
        times["mesh"] = time.perf_counter() - t
        t = time.perf_counter()
        p = Problem(build_model3d(tess, Material(1.0, 0.3)))
        p.prescribe("zmin", (0, 0, 0))
        p.traction("zmax", (1e-3, 0, 1e-3))
    del tess
    times["model"] = time.perf_counter() - t
    return p, times


STAGES = ("mesh", "model", "terms", "distribute", "assemble", "setup", "solve", "gather",
          "total")


def table(rows) -> str:
    """The markdown table of stored rows (one line per run)."""
    head = ("| case | particles | ranks | iterations | peak memory per rank (MB) | "
            + " | ".join(STAGES) + " (s) |")
    lines = [head, "|" + " --- |" * 5 + " ---: |" * len(STAGES)]
    for r in rows:
        case = f"{r['dim']}D" + (f", Lloyd {r['lloyd']}" if r.get("lloyd", 3) != 3 else "")
        th = r.get("gamg_threshold")                # None: a stored row before, 0.02
        if th is not None and (r["dim"] == 3 or float(th) != 0.02):
            case += f", threshold {float(th):g}"
        if r.get("petsc_options"):
            case += f", `{r['petsc_options']}`"
        lines.append(f"| {case} | {r['particles']} | {r['ranks']} | {r['iterations']} | "
                     + ", ".join(str(m) for m in r["peak_rss_mb"]) + " | "
                     + " | ".join(f"{r['times'][k]:.1f}" for k in STAGES) + " |")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--dim", type=int, choices=(2, 3), default=2)
    ap.add_argument("--particles", type=int, default=100_000)
    ap.add_argument("--method", default="gamg")
    ap.add_argument("--partition", default="bisection")
    ap.add_argument("--lloyd", type=int, default=3, help="3D: Lloyd iterations (default 3)")
    ap.add_argument("--petsc-options", default=None, help="PETSc options over the defaults")
    ap.add_argument("--write", "--store", dest="write", action="store_true",
                    help="append the run to verification/results/petsc_stages.json")
    ap.add_argument("--table", action="store_true", help="print the stored runs' table")
    args = ap.parse_args(argv)
    if args.table:
        print(table(json.loads(STORE.read_text())))
        return
    from verification.common import require
    require("petsc4py", "mpi4py", study="petsc_stages")
    from dem_static.solvers import petsc
    PETSc = petsc.petsc()
    rank, size = PETSc.COMM_WORLD.getRank(), PETSc.COMM_WORLD.getSize()
    if rank > 0:
        petsc.serve()
        return
    t0 = time.perf_counter()
    p, times = build(args.dim, args.particles, args.lloyd)
    kw = dict(solver="petsc", tol=1e-8, method=args.method, partition=args.partition,
              petsc_options=args.petsc_options)
    from dem_static import solve
    sol = solve(p, near_mechanism="ignore", **kw)
    petsc.release()
    info = sol.info
    times.update(terms=info["terms_time"], distribute=info["distribute_time"],
                 assemble=info["assemble_time"] - info["terms_time"],
                 setup=info["setup_time"], solve=info["solve_time"],
                 gather=info["gather_time"], total=time.perf_counter() - t0)
    row = dict(dim=args.dim, particles=int(p.model.n_particles), ranks=size,
               method=args.method, partition=args.partition,
               **({"lloyd": args.lloyd} if args.dim == 3 else {}),
               **({"petsc_options": args.petsc_options} if args.petsc_options else {}),
               gamg_threshold=(None if args.method != "gamg" else
                               float(info["options"]["-pc_gamg_threshold"])),
               iterations=info["iterations"], relative_residual=info["relative_residual"],
               ghosts=info["ghosts"], peak_rss_mb=[round(m) for m in info["peak_rss_mb"]],
               times={k: round(v, 2) for k, v in times.items()})
    print(json.dumps(row), flush=True)
    if args.write:
        rows = json.loads(STORE.read_text()) if STORE.exists() else []
        rows.append(row)
        STORE.write_text(json.dumps(rows, indent=1) + "\n")


if __name__ == "__main__":
    main()

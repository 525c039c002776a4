"""PETSc GAMG (and MUMPS) against PyAMG smoothed aggregation and SuperLU, to one residual.

    python3 -m verification.bench_petsc                 # all cases, medians of 3
    python3 -m verification.bench_petsc --cases block --repeat 1
    mpiexec -n 2 python3 -m verification.bench_petsc --ranks-only   # (run by the script)

Every solver is timed to the same true relative residual ||b - K x|| / ||b|| <= 1e-8 on the
same assembled free-DOF system (setup + solve, medians of ``--repeat`` runs):

* ``petsc gamg``: :func:`dem_static.solvers.petsc.run` (CG + GAMG, rigid modes, padded
  blocked layout); ``petsc gamg scalar``: the same on K_ff without blocks;
* ``petsc mumps``: MUMPS Cholesky;
* ``pyamg sa``: ``pyamg.smoothed_aggregation_solver(K_ff, B=nullspace)`` (its defaults) as the
  preconditioner of PyAMG's CG;
* ``dem amg``: :func:`dem_static.amg.amg_solve` (our tuned PyAMG SA, equilibrated);
* ``splu``: ``scipy.sparse.linalg.splu`` with ``DIRECT_DEFAULTS``.

Then the 2D block on 1 and 2 MPI ranks (``mpiexec``): times per stage and peak resident
memory per rank. One BLAS/OpenMP thread per process. ``--write``
stores the runs in verification/results/petsc_bench.json and writes petsc_bench.md
(without it: printed only).
"""

from __future__ import annotations

import json
import os
import resource
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path
from types import SimpleNamespace

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402

from verification.common import parser, require, save  # noqa: E402

TOL = 1e-8
ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "verification" / "results" / "petsc_bench.md"
STORE = RESULTS.with_suffix(".json")      # rows of every run; the table is made from it
CASES = {
    "block": "2D hex block, unit square, h = 0.0034, nu = 0.3, plane strain (left held, "
             "traction on the right)",
    "girkmann": "Girkmann shell, axisymmetric, build() defaults (graded)",
    "girkmann005": "Girkmann shell, axisymmetric, build(size=0.005)",
    "box3d": "3D box 1 x 1 x 2 of random seeds (h = 0.05, 3 Lloyd iterations), consistent law, nu = 0.3 (bottom "
             "held, traction on top)",
}


def build(case):
    """(system, problem) for a case: the free-DOF system of the backend interface."""
    from dem_static import Material, Problem, build_model
    from dem_static.solvers import near_nullspace
    from dem_static.gallery.lattices import block

    if case == "box3d":
        from meshing.solid import Random, box
        from dem_static.solid import build_model3d, rigid_modes
        problem = Problem(build_model3d(box((0, 0, 0), (1, 1, 2), Random(0.05, lloyd=3, seed=0)),
                                          Material(1.0, 0.3)))
        problem.prescribe("zmin", (0, 0, 0))
        problem.traction("zmax", (1e-3, 0, 1e-3))
        K, b, free, _ = problem.assemble().free_system()
        modes = rigid_modes(problem.model)
        modes[:, 3:] /= float(np.ptp(problem.model.x, axis=0).max())
        return SimpleNamespace(K=K[free][:, free].tocsr(), b=b[free], nullspace=modes[free],
                               block_size=6, free=free, full=(K, b)), problem
    if case == "block":
        problem = Problem(build_model(block("hex", h=0.0034), Material(1.0, 0.3)))
        problem.prescribe("left", (0.0, 0.0))
        problem.traction("right", (1e-3, 2e-4))
    else:
        from dem_static.gallery.girkmann import build as girkmann
        problem = girkmann(**({} if case == "girkmann" else dict(size=0.005)))[0]
    K, b, free, _ = problem.assemble().free_system()
    system = SimpleNamespace(K=K[free][:, free].tocsr(), b=b[free],
                             nullspace=near_nullspace(problem.model)[free], block_size=3,
                             coordinates=problem.model.x, free=free)
    return system, problem


def true_residual(system, x):
    return float(np.linalg.norm(system.b - system.K @ x) / np.linalg.norm(system.b))


def run_petsc(system, problem, **kw):
    from dem_static.solvers import petsc as solvers_petsc
    start = time.perf_counter()
    x, info = solvers_petsc.run(system, tol=TOL, **kw)
    return x, time.perf_counter() - start, info["iterations"], info


def run_pyamg(system, problem):
    import pyamg
    start = time.perf_counter()
    ml = pyamg.smoothed_aggregation_solver(system.K, B=system.nullspace)
    res = []
    x = ml.solve(system.b, tol=TOL, accel="cg", maxiter=500, residuals=res)
    return x, time.perf_counter() - start, len(res) - 1, {}


def run_dem_amg(system, problem):
    from dem_static.solvers import FreeSystem, backend
    fs = FreeSystem.from_assembled(problem.assemble(), problem.model)
    start = time.perf_counter()
    x, info = backend("amg").run(fs, tol=TOL)
    return x, time.perf_counter() - start, info["iterations"], info


def run_splu(system, problem):
    import scipy.sparse.linalg as spla
    from dem_static.solvers.direct import DEFAULTS
    start = time.perf_counter()
    lu = spla.splu(system.K.tocsc(), **DEFAULTS)
    x = lu.solve(system.b)
    return x, time.perf_counter() - start, 1, {}


SOLVERS = {
    "petsc gamg": lambda s, p: run_petsc(s, p),
    "petsc gamg scalar": lambda s, p: run_petsc(s, p, layout="scalar"),
    "petsc mumps": lambda s, p: run_petsc(s, p, method="mumps"),
    "pyamg sa": run_pyamg,
    "dem amg": run_dem_amg,
    "splu": run_splu,
}


def bench_case(case, repeat, solvers):
    """Rows of (solver, median wall and CPU time, iterations, residual); the repeats go
    round the solvers (solver A, B, C, A, B, C...) so that a load on the machine falls on
    all of them alike."""
    system, problem = build(case)
    runs = {name: [] for name in solvers}
    for _ in range(repeat):
        for name in solvers:
            cpu = time.process_time()
            x, t, its, _ = SOLVERS[name](system, problem)
            runs[name].append((t, time.process_time() - cpu, its, true_residual(system, x)))
    rows = []
    for name, r in runs.items():
        rows.append(dict(case=case, solver=name, n=system.K.shape[0],
                         particles=problem.model.n_particles,
                         time=statistics.median(v[0] for v in r),
                         cpu=statistics.median(v[1] for v in r), times=[v[0] for v in r],
                         iterations=r[-1][2], residual=r[-1][3]))
        print(json.dumps(rows[-1]), flush=True)
    return rows


def ranks_only(repeat):
    """Under mpiexec: the block on this many ranks; rank 0 prints one JSON line."""
    from mpi4py import MPI

    from dem_static.solvers import petsc as solvers_petsc
    comm = MPI.COMM_WORLD
    t0 = time.perf_counter()
    system = build("block")[0] if comm.rank == 0 else None
    t_build = time.perf_counter() - t0
    runs = []
    for _ in range(repeat):
        comm.Barrier()
        start = time.perf_counter()
        x, info = solvers_petsc.run(system, tol=TOL)
        total = time.perf_counter() - start
        runs.append(dict(total=total, distribute=info["distribute_time"],
                         setup=info["setup_time"] + info["distribute_time"],
                         solve=info["solve_time"],
                         iterations=info["iterations"]))
    rss = comm.gather(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, root=0)
    cpu = comm.gather(time.process_time(), root=0)
    if comm.rank == 0:
        med = {k: statistics.median(r[k] for r in runs) for k in runs[0]}
        print("RANKS " + json.dumps(dict(ranks=comm.size, build=t_build, **med,
                                         residual=true_residual(system, x),
                                         rss_mb=rss, cpu=cpu)), flush=True)


def bench_ranks(repeat):
    mpiexec = shutil.which("mpiexec")
    out = []
    for n in (1, 2):
        cmd = [mpiexec, "--allow-run-as-root", "--oversubscribe", "-n", str(n), sys.executable,
               "-m", "verification.bench_petsc", "--ranks-only", "--repeat", str(repeat)]
        proc = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
        line = [ln for ln in proc.stdout.splitlines() if ln.startswith("RANKS ")]
        if not line:
            raise RuntimeError(proc.stdout + proc.stderr)
        out.append(json.loads(line[0][6:]))
        print(json.dumps(out[-1]), flush=True)
    return out


def table_text(rows, ranks, repeat):
    """The markdown report of ``rows`` (solver runs) and ``ranks`` (MPI runs)."""
    lines = ["# PETSc backend: GAMG vs PyAMG SA vs SuperLU", "",
             f"`python3 -m verification.bench_petsc` (2-core machine, one thread per process, "
             f"medians of {repeat}). Time = setup + solve to the true relative residual "
             f"||b - K x|| / ||b|| <= {TOL:g} (splu, mumps: one direct solve), on the "
             "free-DOF system. PETSc 3.18.5 (Debian), petsc4py 3.18.5, PyAMG "
             f"{__import__('pyamg').__version__}. The machine was shared with other "
             "sessions' runs: the CPU time (process_time) is the steadier figure; the repeats "
             "go round the solvers so that a load falls on all alike. A final residual above "
             f"{TOL:g} is a solver that did not get there: PyAMG's CG stopped at 500 "
             "iterations, or CG's true residual stagnated at its attainable accuracy (the "
             "backend's 'stagnated' stop).", ""]
    for case in dict.fromkeys(r["case"] for r in rows):
        sub = [r for r in rows if r["case"] == case]
        lines += [f"## {CASES[case]}", "",
                  f"{sub[0]['particles']} particles, {sub[0]['n']} free DOFs.", "",
                  "| solver | wall time (s) | CPU time (s) | iterations | "
                  "final relative residual |", "| --- | ---: | ---: | ---: | ---: |"]
        lines += [f"| {r['solver']} | {r['time']:.2f} | {r['cpu']:.2f} | {r['iterations']} | "
                  f"{r['residual']:.1e} |" for r in sub]
        lines.append("")
    if ranks:
        lines += ["## 2D block on 1 and 2 MPI ranks (mpiexec, GAMG)", "",
                  "Rank 0 builds the whole system and sends each rank its rows; peak resident "
                  "memory (maxrss) per rank, rank 0 first (it holds the model and the whole "
                  "matrix). Wall times per stage (medians); on a machine shared with other "
                  "sessions (load average 9-10 on 2 cores when measured) they are loose. The "
                  "CPU time of a rank includes MPI's busy wait (rank 1 while rank 0 builds "
                  "the model).", "",
                  "| ranks | distribute (s) | setup (s, incl. distribute) | solve (s) | "
                  "iterations | peak memory per rank (MB) | CPU time per rank, whole "
                  "process (s) |", "| ---: | ---: | ---: | ---: | ---: | --- | --- |"]
        lines += [f"| {r['ranks']} | {r['distribute']:.2f} | {r['setup']:.2f} | "
                  f"{r['solve']:.2f} | {r['iterations']} | "
                  f"{', '.join(f'{m:.0f}' for m in r['rss_mb'])} | "
                  f"{', '.join(f'{c:.1f}' for c in r['cpu'])} |" for r in ranks]
        lines.append("")
    return "\n".join(lines)


def store(rows=(), ranks=()):
    """Merge rows into STORE (a later run of a case/solver or rank count replaces the
    earlier one) and return all (rows, ranks)."""
    data = json.loads(STORE.read_text()) if STORE.exists() else dict(rows=[], ranks=[])
    keep = {(r["case"], r["solver"]) for r in rows}
    data["rows"] = [r for r in data["rows"] if (r["case"], r["solver"]) not in keep] + list(rows)
    keep = {r["ranks"] for r in ranks}
    data["ranks"] = [r for r in data["ranks"] if r["ranks"] not in keep] + list(ranks)
    order = {c: i for i, c in enumerate(CASES)}
    data["rows"].sort(key=lambda r: (order[r["case"]], list(SOLVERS).index(r["solver"])))
    data["ranks"].sort(key=lambda r: r["ranks"])
    STORE.write_text(json.dumps(data, indent=1))
    return data["rows"], data["ranks"]


def main(argv=None):
    ap = parser(__doc__, write="the runs into verification/results/petsc_bench.json and "
                               "the table petsc_bench.md")
    ap.add_argument("--cases", nargs="*", default=list(CASES))
    ap.add_argument("--solvers", nargs="*", default=list(SOLVERS))
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--no-ranks", action="store_true")
    ap.add_argument("--ranks-only", action="store_true", help="(internal, under mpiexec)")
    args = ap.parse_args(argv)
    require("petsc4py", "mpi4py", study="bench_petsc")
    if args.ranks_only:
        return ranks_only(args.repeat)
    rows, ranks = [], []
    for case in args.cases:
        rows += bench_case(case, args.repeat, args.solvers)
        if args.write:      # stored case by case: an interrupted run keeps what it measured
            save(RESULTS, table_text(*store(rows=rows[-len(args.solvers):]), args.repeat), True)
    if not args.no_ranks:
        ranks = bench_ranks(args.repeat)
        if args.write:
            save(RESULTS, table_text(*store(ranks=ranks), args.repeat), True)
    if not args.write:
        print(table_text(rows, ranks, args.repeat))
        save(RESULTS, "", False)


if __name__ == "__main__":
    main()

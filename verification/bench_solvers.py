"""Direct (SuperLU, COLAMD) against AMG-preconditioned CG on Girkmann and lattice blocks.

    python -m verification.bench_solvers                    # the full table (long)
    python -m verification.bench_solvers --cases g02 lat100 --repeat 3

Every (case, solver) runs in its own subprocess, so that its peak resident memory (maxrss)
is its own; the times are medians over ``--repeat`` runs of the solver on the same assembled
matrix (one run for Girkmann 0.0025 m and the lattices of 10^5 and 10^6 particles). AMG:
:func:`dem_static.amg.amg_solve`, tol 1e-10 (or the round-off floor, see its doc). Direct:
``scipy.sparse.linalg.splu`` with ``DIRECT_DEFAULTS`` and one refinement step. One BLAS thread
per process (``OPENBLAS_NUM_THREADS=1``).
Results and conclusions: verification/results/solvers_table.md.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import time

import numpy as np

CASES = {
    "g02": ("Girkmann, uniform 0.02 m", dict(size=0.02)),
    "g01": ("Girkmann, uniform 0.01 m", dict(size=0.01)),
    "g005": ("Girkmann, uniform 0.005 m", dict(size=0.005)),
    "g0025": ("Girkmann, uniform 0.0025 m", dict(size=0.0025)),
    "gg": ("Girkmann, graded 0.005 m at the junction, 0.04 m far", dict(size=0.04,
                                                                       junction_size=0.005)),
    "gdef": ("Girkmann, the recommended graded mesh (girkmann.build() defaults)", dict()),
    "lat100": ("plane strain square lattice 100 x 100", dict(n=100)),
    "lat316": ("plane strain square lattice 316 x 316", dict(n=316)),
    "lat1000": ("plane strain square lattice 1000 x 1000", dict(n=1000)),
}
DIRECT_LIMIT = 400_000      # DOFs: above this SuperLU's fill does not fit in memory here


def lattice_problem(n, nu=0.25):
    """Unit square of n x n square cells, plane strain: the gallery's block problem."""
    from dem_static.gallery.lattices import block_problem, square_lattice
    return block_problem(square_lattice(n, n, 1.0 / n), nu=nu)


def build_case(name):
    kwargs = CASES[name][1]
    if name.startswith("lat"):
        return lattice_problem(**kwargs)
    from dem_static.gallery.girkmann import build
    return build(**kwargs)[0]


def system(problem):
    """K, b (prescribed DOFs moved over) and the free mask, as dem_static.solve forms them."""
    return problem.assemble().free_system()[:3]


def run_direct(problem, K, b, free):
    import scipy.sparse.linalg as spla
    from dem_static.solvers import DIRECT_DEFAULTS

    A = K[free][:, free].tocsc()
    start = time.perf_counter()
    lu = spla.splu(A, **DIRECT_DEFAULTS)
    setup = time.perf_counter() - start
    start = time.perf_counter()
    x = lu.solve(b[free])
    x += lu.solve(b[free] - A @ x)
    solve = time.perf_counter() - start
    res = np.linalg.norm(A @ x - b[free]) / np.linalg.norm(b[free])
    return x, dict(setup_time=setup, solve_time=solve, iterations=1, residual=float(res),
                   fill=int(lu.L.nnz + lu.U.nnz))


def run_amg(problem, K, b, free, options):
    from dem_static.amg import amg_solve

    x, info = amg_solve(problem, K, b, free, 1e-10, 1000, options)
    A = K[free][:, free]
    res = np.linalg.norm(A @ x - b[free]) / np.linalg.norm(b[free])
    return x, dict(setup_time=info["setup_time"], solve_time=info["solve_time"],
                   iterations=info["iterations"], residual=float(res),
                   converged=info["converged"], complexity=info["operator_complexity"])


def worker(name, solver, repeat, options):
    """One (case, solver): medians over ``repeat`` runs, peak memory, as one JSON line."""
    t0 = time.perf_counter()
    problem = build_case(name)
    K, b, free = system(problem)
    rss_model = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024   # MB (Linux: kB)
    runs = []
    for _ in range(repeat):
        x, info = (run_direct(problem, K, b, free) if solver == "direct"
                   else run_amg(problem, K, b, free, options))
        runs.append(info)
    out = {k: statistics.median(r[k] for r in runs) for k in ("setup_time", "solve_time")}
    out.update({k: v for k, v in runs[-1].items() if k not in out})
    out.update(case=name, solver=solver, dofs=int(free.sum()), particles=K.shape[0] // 3,
               repeat=repeat, build_time=time.perf_counter() - t0,
               maxrss_model_MB=rss_model,
               maxrss_MB=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
               x_norm=float(np.linalg.norm(x)), options=str(options))
    print(json.dumps(out), flush=True)


def measure(name, solver, repeat, options):
    cmd = [sys.executable, "-m", "verification.bench_solvers", "--worker", name, solver,
           "--repeat", str(repeat), "--options", json.dumps(options)]
    # one BLAS thread: on a small shared machine OpenBLAS threads oversubscribe the cores and
    # made PyAMG's small dense steps (spectral radius, norms) 4x slower
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env)
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")]
    if proc.returncode or not lines:
        tail = proc.stderr.strip().splitlines()[-1:] or ["?"]
        return dict(case=name, solver=solver, error=tail[0])
    return json.loads(lines[-1])


def table(rows):
    head = ("| problem | DOFs | direct s (factor+solve) | direct MB | amg setup s | amg solve s "
            "| amg its | amg MB | amg/direct time | direct residual | amg residual |")
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    cases = list(dict.fromkeys(r["case"] for r in rows))
    for c in cases:
        d = next((r for r in rows if r["case"] == c and r["solver"] == "direct"), {})
        a = next((r for r in rows if r["case"] == c and r["solver"] == "amg"), {})
        dofs = d.get("dofs", a.get("dofs", "?"))
        dt = d.get("setup_time", np.nan) + d.get("solve_time", np.nan) if "setup_time" in d \
            else np.nan
        at = a.get("setup_time", np.nan) + a.get("solve_time", np.nan) if "setup_time" in a \
            else np.nan
        dtxt = f"{dt:.3g}" if np.isfinite(dt) else (d.get("error", "skipped")[:40])
        lines.append(
            f"| {CASES[c][0]} | {dofs} | {dtxt} | {d.get('maxrss_MB', float('nan')):.0f} "
            f"| {a.get('setup_time', float('nan')):.3g} | {a.get('solve_time', float('nan')):.3g} "
            f"| {a.get('iterations', a.get('error', '?'))} "
            f"| {a.get('maxrss_MB', float('nan')):.0f} "
            f"| {at / dt if np.isfinite(dt) and np.isfinite(at) else float('nan'):.2g} "
            f"| {d.get('residual', float('nan')):.1e} | {a.get('residual', float('nan')):.1e} |")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", nargs="*", default=list(CASES))
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--options", default="{}", help="amg options as JSON")
    ap.add_argument("--worker", nargs=2, metavar=("CASE", "SOLVER"), help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    # JSON has no tuples; PyAMG wants ("name", {params}) pairs as tuples
    options = {k: tuple(v) if isinstance(v, list) and len(v) == 2 and isinstance(v[1], dict)
               else v for k, v in json.loads(args.options).items()}
    if args.worker:
        worker(*args.worker, args.repeat, options)
        return
    rows = []
    for name in args.cases:
        big = name == "lat1000"
        for solver in ("direct", "amg"):
            repeat = 1 if name in ("g0025", "lat316", "lat1000") else args.repeat
            if solver == "direct" and big:
                rows.append(dict(case=name, solver=solver,
                                 error=f"skipped (> {DIRECT_LIMIT} DOFs)"))
                continue
            r = measure(name, solver, repeat, options)
            print(json.dumps(r), flush=True)
            rows.append(r)
    print(table(rows))


if __name__ == "__main__":
    main()

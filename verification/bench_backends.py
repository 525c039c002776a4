"""Solver backends on the project's own matrices: SuperLU, PARDISO and AMG, one run each.

    python3 -m verification.bench_backends [--cases gdef,hex1e4_0.3,...] [--solvers direct,pardiso,amg]
                                           [--out verification/results/backends.json]

Cases: ``gdef`` the Girkmann default mesh (axisymmetric, nu = 0); ``hex{N}_{nu}`` a plane-
strain 2 x 1 hexagonal block of about N particles (bottom wall, top traction; the block of
verification/scaling.py), e.g. ``hex3e4_0.3``; ``rnd{N}_{nu}`` the same with Lloyd cells.
Every (case, solver) runs in its own subprocess (its peak resident memory is its own); times
are wall and CPU seconds of the solver alone (``setup`` = factorisation or AMG hierarchy,
``solve`` = triangular solves or CG), on the matrix that ``solve`` assembles. The machine is
shared: compare the solvers within one run. Results: docs/solvers.md.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time

DEFAULT_CASES = ("gdef", "hex1e4_0.3", "hex1e4_0", "hex3e4_0.3", "hex3e4_0", "hex1e5_0.3",
                 "hex1e5_0")
DEFAULT_SOLVERS = ("direct", "pardiso", "amg")


def build(case):
    if case == "gdef":
        from dem_static.gallery.girkmann import build as girkmann
        return girkmann()[0]
    from dem_static import Material, Problem, build_model
    from meshing import tessellate
    from verification.scaling import block_scene
    kind, rest = case[:3], case[3:]
    n, nu = rest.split("_")
    tess = tessellate(block_scene(int(float(n)), "hex" if kind == "hex" else "random"))
    problem = Problem(build_model(tess, Material(1.0e9, float(nu)), "plane_strain"))
    problem.prescribe("bottom", (0.0, 0.0))
    problem.traction("top", (0.0, -1.0e6))
    return problem


def child(case, solver, options):
    import resource
    from dem_static.solvers import FreeSystem, backend
    problem = build(case)
    asm = problem.assemble()
    system = FreeSystem.from_assembled(asm, problem.model)
    _ = system.K_ff
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    module = backend(solver)
    t0, c0 = time.perf_counter(), time.process_time()
    x, info = module.run(system, tol=module.DEFAULT_TOL, maxiter=None, **options)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    res = system.residual_info(system.expand(x))
    return dict(case=case, solver=solver, options=options, particles=problem.model.n_particles,
                dofs=int(system.free.sum()), nnz=int(system.K_ff.nnz), wall=wall, cpu=cpu,
                setup=info.get("setup_time"), solve=info.get("solve_time"),
                iterations=info.get("iterations"),
                operator_complexity=info.get("operator_complexity"),
                residual=res["relative_residual"],
                rss_before=rss0, rss_peak=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default=",".join(DEFAULT_CASES))
    ap.add_argument("--solvers", default=",".join(DEFAULT_SOLVERS))
    ap.add_argument("--options", default="{}", help="JSON {solver: {option: value}}")
    ap.add_argument("--timeout", type=float, default=900)
    ap.add_argument("--out", default=None)
    ap.add_argument("--child", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        case, solver, options = json.loads(args.child)
        print(json.dumps(child(case, solver, options)))
        return
    opts = json.loads(args.options)
    rows = []
    for case in args.cases.split(","):
        for solver in args.solvers.split(","):
            name, _, variant = solver.partition(":")
            options = opts.get(solver, {})
            try:
                out = subprocess.run([sys.executable, "-m", "verification.bench_backends",
                                      "--child", json.dumps([case, name, options])],
                                     capture_output=True, text=True, timeout=args.timeout)
                row = (json.loads(out.stdout.strip().splitlines()[-1]) if out.returncode == 0
                       else dict(case=case, solver=solver, error=out.stderr.strip()[-300:]))
            except subprocess.TimeoutExpired:
                row = dict(case=case, solver=solver, error=f"timeout {args.timeout:g} s")
            row["solver"] = solver
            rows.append(row)
            if "error" in row:
                print(f"{case:12s} {solver:10s} ERROR {row['error']}", flush=True)
            else:
                print(f"{case:12s} {solver:10s} N {row['particles']:7d} dofs {row['dofs']:7d} "
                      f"wall {row['wall']:7.2f} cpu {row['cpu']:7.2f} setup {row['setup']:7.2f} "
                      f"solve {row['solve']:6.2f} its {row['iterations']} "
                      f"oc {row['operator_complexity'] or 0:.2f} res {row['residual']:.1e} "
                      f"peak {row['rss_peak'] / 1e6:6.0f} MB (+{(row['rss_peak'] - row['rss_before']) / 1e6:.0f})",
                      flush=True)
            if args.out:
                with open(args.out, "w") as fh:
                    json.dump(rows, fh, indent=1)


if __name__ == "__main__":
    main()

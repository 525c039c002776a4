"""Dynamic relaxation vs direct vs AMG: time and iterations to a given error in u.

    python -m verification.bench_relax            # block and Girkmann, a few sizes
    python -m verification.bench_relax --quick    # the two smallest sizes of each
    python -m verification.bench_relax --full     # adds Girkmann 0.015 (~5.8k particles)
    python -m verification.bench_relax --variants # the relax options on two models

For every model the direct solution is the reference; the error is
||u - u_direct|| / ||u_direct|| over the displacements (not the rotations). ``relax``
(:func:`dem_static.relax.solve_relax`, scaled masses + kinetic damping unless told) runs once
with a callback that records the step and the CPU time (from the call, setup included) at
which the error first drops below 1e-3, 1e-6, 1e-9.
Times are CPU seconds of the process (time.process_time): on a loaded machine wall times
are inflated several-fold; the single-threaded solvers' CPU time is what a quiet machine
would show. ``amg`` is rerun with tol = 1e-2 ... 1e-13
and each target takes the first (loosest) run that reaches it. Times include the assembly
(direct, amg) or the row bound (relax). The iteration growth is a least-squares fit
iterations ~ N^p over the sizes of one family. Prints the tables and writes them to
verification/results/relax_table.md. No asserts.
"""

from __future__ import annotations

import os

# single-threaded BLAS for every solver: threaded ddot/dgemv on a shared, oversubscribed
# machine made each relax step ~40x slower (set before numpy is imported)
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import math  # noqa: E402
import pathlib  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from dem_static import Material, Problem, SolverError, build_model, solve  # noqa: E402
  # noqa: E402
from dem_static.gallery.lattices import block  # noqa: E402
from dem_static.gallery.lattices import block_problem as lattice_block  # noqa: E402

TARGETS = (1e-3, 1e-6, 1e-9)
AMG_TOLS = [10.0 ** -k for k in range(2, 14)]


def clock():
    """CPU time of this process (s): the shared machine's load inflates wall times."""
    return time.process_time()


from verification.common import RESULTS, fit_exponent, save  # noqa: E402

TABLE = RESULTS / "relax_table.md"


def block_problem(h):
    """Plane strain block 1 x 1 m, square lattice of spacing h, E = 1 GPa, nu = 0.3: bottom
    wall, left roller, top traction (0.1, -0.2) MPa (the gallery's block problem)."""
    return lattice_block(block("square", h), roller=True)


def girkmann_problem(size):
    from dem_static.gallery.girkmann import build
    return build(size=size)[0]


def u_error(u, ref):
    d = np.ravel(u - ref)
    return math.sqrt(np.einsum("i,i->", d, d) / np.einsum("i,i->", ref.ravel(), ref.ravel()))


def run_relax(problem, ref, time_limit, **options):
    hits = {}
    t0 = clock()
    last = [0, 1.0, math.inf]

    def watch(it, x, rel):
        err = u_error(x.reshape(-1, 3)[:, :2], ref)
        now = clock() - t0
        last[:] = [it, rel, err]
        for target in TARGETS:
            if err < target and target not in hits:
                hits[target] = (it, now)
        return err < TARGETS[-1] or now > time_limit

    try:
        s = solve(problem, "relax", tol=1e-14, maxiter=10**7, progress=30.0, callback=watch,
                        **options)
        info = s.info
    except SolverError as err:              # a stall below round-off: keep what was reached
        print(f"    relax: {err}", file=sys.stderr)
        info = dict(setup_time=float("nan"))
    return hits, dict(steps=last[0], residual=last[1], error=last[2],
                      setup=info.get("setup_time"), dt=info.get("dt"))


def run_amg(problem, ref):
    hits = {}
    for tol in AMG_TOLS:
        t0 = clock()
        try:
            s = solve(problem, solver="amg", tol=tol, maxiter=5000)
        except SolverError:
            continue
        elapsed = clock() - t0
        err = u_error(s.u, ref)
        for target in TARGETS:
            if err < target and target not in hits:
                hits[target] = (s.info["iterations"], elapsed)
        if len(hits) == len(TARGETS):
            break
    return hits


def bench(family, sizes, make, time_limit, relax_options):
    rows = []
    for size in sizes:
        problem = make(size)
        N = problem.model.n_particles
        t0 = clock()
        ref_sol = solve(problem)
        t_direct = clock() - t0
        ref = ref_sol.u
        print(f"{family} size {size}: N = {N}, direct {t_direct:.3f} s", flush=True)
        amg = run_amg(problem, ref)
        print(f"    amg: {amg}", flush=True)
        relax, extra = run_relax(problem, ref, time_limit, **relax_options)
        print(f"    relax: {relax} ({extra})", flush=True)
        rows.append(dict(family=family, size=size, N=N, direct=t_direct, amg=amg, relax=relax,
                         extra=extra))
    return rows


def cell(hit):
    return f"{hit[0]} / {hit[1]:.2f} s" if hit else "—"


def table(rows):
    lines = ["| model | N | direct | " + " | ".join(f"amg to {t:g}" for t in TARGETS) + " | "
             + " | ".join(f"relax to {t:g}" for t in TARGETS) + " |",
             "|---|---:|---:|" + "---:|" * (2 * len(TARGETS))]
    for r in rows:
        lines.append(f"| {r['family']} {r['size']:g} | {r['N']} | {r['direct']:.3f} s | "
                     + " | ".join(cell(r["amg"].get(t)) for t in TARGETS) + " | "
                     + " | ".join(cell(r["relax"].get(t)) for t in TARGETS) + " |")
    return lines


def growth(rows):
    lines = ["| family | solver | " + " | ".join(f"p to {t:g}" for t in TARGETS) + " |",
             "|---|---|" + "---:|" * len(TARGETS)]
    for family in dict.fromkeys(r["family"] for r in rows):
        sub = [r for r in rows if r["family"] == family]
        Ns = [r["N"] for r in sub]
        for solver in ("relax", "amg"):
            ps = [fit_exponent(Ns, [r[solver].get(t, (None,))[0] for r in sub]) for t in TARGETS]
            lines.append(f"| {family} | {solver} | " + " | ".join(f"{p:.2f}" for p in ps) + " |")
    return lines


VARIANTS = (dict(mass="scaled", damping="kinetic"),
            dict(mass="scaled", damping="kinetic", step_estimate="lanczos"),
            dict(mass="scaled", damping="viscous"),
            dict(mass="physical", damping="kinetic"),
            dict(mass="physical", damping="kinetic", step_estimate="lanczos"),
            dict(mass="physical", damping="viscous", step_estimate="lanczos"))


def variants(time_limit):
    """The relax options compared on one block and one Girkmann model (density 3269 kg/m^3
    for the physical masses; it only scales time)."""
    lines = ["| model | N | mass | damping | step | dt | "
             + " | ".join(f"relax to {t:g}" for t in TARGETS) + " |",
             "|---|---:|---|---|---|---:|" + "---:|" * len(TARGETS)]
    for name, problem in (("block 0.025", block_problem(0.025)),
                          ("girkmann 0.04", girkmann_problem(0.04))):
        ref = solve(problem).u
        for options in VARIANTS:
            hits, extra = run_relax(problem, ref, time_limit, density=3269.0, **options)
            line = (f"| {name} | {problem.model.n_particles} | {options['mass']} | "
                    f"{options['damping']} | {options.get('step_estimate', 'gershgorin')} | "
                    f"{extra['dt']:.3g} | " + " | ".join(cell(hits.get(t)) for t in TARGETS)
                    + " |")
            print(line, flush=True)
            lines.append(line)
    return lines


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--full", action="store_true")
    ap.add_argument("--time-limit", type=float, default=900.0, help="per relax run (s)")
    ap.add_argument("--mass", default="scaled")
    ap.add_argument("--damping", default="kinetic")
    ap.add_argument("--variants", action="store_true",
                    help="compare the relax options instead (writes relax_variants.md)")
    ap.add_argument("--write", action="store_true",
                    help="write the table to verification/results/relax_table.md (or "
                         "relax_variants.md; default: print only)")
    ap.add_argument("--out", default=None, help="write the table to this file instead")
    args = ap.parse_args(argv)
    if args.variants:
        lines = [f"Relax options: iterations / CPU time (s) to a relative error in u (vs "
                 "direct) of 1e-3, 1e-6, 1e-9.", ""] + variants(args.time_limit)
        print("\n".join(lines))
        _write(args.out or TABLE.with_name("relax_variants.md"), "\n".join(lines) + "\n",
               args.write or args.out is not None)
        return
    blocks = [0.1, 0.05, 0.025, 0.0125]
    girk = [0.06, 0.04, 0.03, 0.02] + ([0.015] if args.full else [])
    if args.quick:
        blocks, girk = blocks[:2], girk[:2]
    options = dict(mass=args.mass, damping=args.damping)
    t0 = clock()
    rows = (bench("block", blocks, block_problem, args.time_limit, options)
            + bench("girkmann", girk, girkmann_problem, args.time_limit, options))
    lines = [f"Iterations / CPU time (s) to a relative error in u (vs direct) of 1e-3, 1e-6, "
             f"1e-9. relax: mass {args.mass}, damping {args.damping}; amg: smoothed "
             "aggregation + CG, each entry its own run. CPU seconds (time.process_time, "
             "single-threaded BLAS), including assembly (direct, amg) or setup (relax).", ""]
    lines += table(rows) + ["", "Iteration growth, iterations ~ N^p:", ""] + growth(rows)
    notes = [r for r in rows if r["relax"].get(TARGETS[-1]) is None]
    for r in notes:
        e = r["extra"]
        lines.append(f"\n{r['family']} {r['size']:g}: relax stopped at step {e['steps']}, "
                     f"error {e['error']:.2g}, residual {e['residual']:.2g}.")
    text = "\n".join(lines) + "\n"
    print("\n" + text)
    print(f"total CPU {clock() - t0:.0f} s")
    _write(args.out or TABLE, text, args.write or args.out is not None)


def _write(path, text, write):
    save(pathlib.Path(path), text, write)


if __name__ == "__main__":
    main()

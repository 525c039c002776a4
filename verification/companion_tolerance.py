"""A looser CG tolerance for the companion solves, against what the section error estimate
needs (measured, not adopted: the companions solve to the scene's tolerance).

    python3 -m verification.companion_tolerance [--quick] [--write | --out DIR]

The extrapolation estimate (dem_static/scene/extrapolate.py) compares the fine resultant
R_h with the companions' R_2h and R_4h; a companion's solver error dR only has to be a small
fraction of |R_h - R_2h|. For every case the scene is solved once (its own solver and
tolerance), then its companions are solved with AMG from the fine solution twice: to the
relative residual 1e-10 (the reference: the default AMG tolerance, which the companions
use) and to the candidate :func:`candidate_tol` = min(1e-6, 0.1 / N), N the fine particles
(|R_h - R_2h| falls like h^2 ~ 1/N in 2D: a tolerance that follows it keeps the solver's
share of the estimate fixed).
Reported per companion and resultant: |dR| / |R| and |dR| / |R_h - R_2h| (dR: tolerance run
minus reference, R_2h of the reference), then the largest relative change of the estimates
(N, Q, M; resultants the loads fix or zero by symmetry, whose estimates are
round-off, are left out) and the CG
iterations and CPU seconds of the companions (setup and iterations) at both tolerances.

Cases: the plane-strain hex block of verification/bench_stages.py (nu = 0.3) at 10^5 and
3 x 10^5 particles (``--quick``: 10^5 only); Girkmann (junction spacing 0.003, ring 0.006;
companions forced to AMG); the plane-strain Lamé quarter annulus on graded random Lloyd
cells (h = 0.01, AMG). Writes ``companion_tolerance.md`` to ``--out`` (default
verification/results).
"""

from __future__ import annotations

import argparse
import time
import warnings

from verification.common import RESULTS, add_out, save

REF_TOL = 1e-10          # the reference: AMG's default, the companions' tolerance


def cases(quick=False):
    from dem_static.gallery import girkmann
    from verification.bench_stages import scene_dict
    from verification.section_effectivity import lame_ps_scene

    out = [("hex block 1e5", scene_dict(100_000, 0.3, "auto"))]
    if not quick:
        out.append(("hex block 3e5", scene_dict(300_000, 0.3, "auto")))
        g = girkmann.scene(junction_size=0.003, size=0.024, shell_rate=0.02, ring_size=0.006)
        out.append(("Girkmann j = 0.003", dict(g, solver=dict(type="amg"))))
        out.append(("Lamé plane strain h = 0.01",
                    dict(lame_ps_scene(0.01), solver=dict(type="amg"))))
    return out


def measure(name, data) -> dict:
    from dem_static.scene import extrapolate
    from dem_static.scene import run as R
    from dem_static.scene.parse import validate_scene

    warnings.simplefilter("ignore")
    spec = validate_scene(data, name, check_outputs=False)
    problem, _ = R.build_problem(spec)
    sol = R.solve_problem(problem, spec)
    sol.release()
    n = problem.model.n_particles
    fine = R.section_results(problem, sol, spec)
    tol = candidate_tol(n)
    levels, runs = [], {}
    for level in (1, 2):
        coarse = extrapolate.coarsened(spec, extrapolate.FACTOR ** level)
        p, _ = R.build_problem(coarse)
        guess = extrapolate.transferred(problem.model, sol, p.model)
        row = dict(particles=p.model.n_particles)
        for key, t in (("ref", REF_TOL), ("tol", tol)):
            c = dict_spec(coarse, "amg", t)
            c0 = time.process_time()
            s = R.solve_problem(p, c, guess)
            row[key] = dict(sections=R.section_results(p, s, c), iterations=s.info["iterations"],
                            cpu=time.process_time() - c0)
            runs.setdefault(key, []).append((row[key]["sections"], p.model.n_particles))
        levels.append(row)
    worst = dict(rel_R=0.0, rel_diff=0.0)
    for row in levels:
        for sec, ref in row["ref"]["sections"].items():
            for q in ("N", "Q", "M"):
                d = abs(row["tol"]["sections"][sec][q] - ref[q])
                diff = abs(fine[sec][q] - levels[0]["ref"]["sections"][sec][q])
                if not resolved(fine[sec], q, diff):
                    continue
                worst["rel_R"] = max(worst["rel_R"], d / abs(ref[q]))
                worst["rel_diff"] = max(worst["rel_diff"], d / diff)
    est = {}
    for key in ("ref", "tol"):
        secs = {k: dict(v) for k, v in fine.items()}
        R.extrapolate.put_estimates(secs, runs[key], None, n)
        est[key] = secs
    change = 0.0
    for sec in fine:
        for q in ("N", "Q", "M"):
            a, b = est["ref"][sec]["estimate"][q], est["tol"][sec]["estimate"][q]
            diff = abs(fine[sec][q] - levels[0]["ref"]["sections"][sec][q])
            if resolved(fine[sec], q, diff):
                change = max(change, abs(b - a) / a)
    return dict(name=name, n=n, tol=tol, levels=levels, worst=worst, change=change)


def candidate_tol(particles: int) -> float:
    """The candidate companion tolerance min(1e-6, 0.1 / N)."""
    return min(1e-6, 0.1 / particles)


def resolved(sec, q, diff) -> bool:
    """False for a resultant the loads fix (|R_h - R_2h| round-off: its estimate is too) or
    one that is zero by symmetry (|R| below 1e-8 |force|: its estimate is round-off)."""
    force = abs(complex(sec["N"], sec["Q"]))
    return diff > 1e-9 * abs(sec[q]) and abs(sec[q]) > 1e-8 * force


def dict_spec(spec, solver, tol=None):
    """A copy of ``spec`` with the solver ``solver`` at ``tol``."""
    import dataclasses
    return dataclasses.replace(spec, solver=dict(spec.solver, type=solver, tol=tol))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    add_out(ap, "companion_tolerance.md")
    args = ap.parse_args(argv)
    lines = ["# A looser CG tolerance for the companions (measured, not adopted)", "",
             "Produced by `python3 -m verification.companion_tolerance"
             f"{' --quick' if args.quick else ''}` (see the module doc). `tol`: the "
             "candidate companion tolerance min(1e-6, 0.1 / N); |dR|: the companion "
             "resultants at `tol` against those at 1e-10 (both from the fine solution), "
             "largest over the companions and N, Q, M (resultants the loads fix or zero by "
             "symmetry left out); `estimate change`: the largest relative change of the "
             "estimates; iterations and CPU s (setup + CG) of the 2h and 4h companions at "
             "1e-10 -> at `tol`.", "",
             "| case | N | tol | max dR/R | max dR / (R_h - R_2h) | estimate change "
             "| iterations 2h, 4h | CPU 2h, 4h |", "|---|---|---|---|---|---|---|---|"]
    for name, data in cases(args.quick):
        r = measure(name, data)
        lv = r["levels"]
        lines.append(
            f"| {name} | {r['n']} | {r['tol']:.1e} | {r['worst']['rel_R']:.1e} | "
            f"{r['worst']['rel_diff']:.1e} | {r['change']:.1e} | "
            + ", ".join(f"{x['ref']['iterations']} -> {x['tol']['iterations']}" for x in lv)
            + " | " + ", ".join(f"{x['ref']['cpu']:.2f} -> {x['tol']['cpu']:.2f}" for x in lv)
            + " |")
        print(lines[-1], flush=True)
    save((args.out or RESULTS) / "companion_tolerance.md", "\n".join(lines) + "\n",
         args.write or args.out is not None)


if __name__ == "__main__":
    main()

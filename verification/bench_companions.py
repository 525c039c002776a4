"""CPU time of the companion solves of the section error estimate, part by part, with and
without the fine solution as the companions' initial guess.

    python3 -m verification.bench_companions [--sizes 1e4,1e5] [--repeat 3] [--out DIR]

Scene: that of :mod:`verification.bench_stages` (plane strain 2 x 1 hexagonal block, nu =
0.3, one section across the middle), solved once on the fine mesh; then, ``--repeat`` times
each, :func:`dem_static.scene.run.companion_estimates` with ``fine=None`` (CG from zero) and
with the fine solution carried to the companions (:func:`dem_static.scene.extrapolate.
transferred`). Per companion (2h, 4h): CPU seconds of the meshing and model (``build``), the
assembly, the AMG setup, the CG iterations with the checks (``iterate``), the section
resultants, the CG iterations and the initial residual; medians over the repeats. The
estimates of both ways are compared: their largest difference relative to the estimate
(the solver's tolerance, not the method, decides it). Writes ``companions.md`` to ``--out``
(default verification/results).
"""

from __future__ import annotations

import argparse
import statistics
import time
import warnings

from verification.common import RESULTS, add_out, save

PARTS = ("build", "assemble", "setup", "iterate", "sections")


def measure(n: int, repeat: int) -> dict:
    from dem_static.scene import run as run_module
    from dem_static.scene.parse import validate_scene
    from verification.bench_stages import scene_dict

    spec = validate_scene(scene_dict(n, 0.3, "auto"), "<dict>")
    problem, _ = run_module.build_problem(spec)
    sol = run_module.solve_problem(problem, spec)
    sol.release()
    fine = run_module.section_results(problem, sol, spec)
    parts = []                                  # per call: [{part: cpu} per companion]
    original = (run_module.build_problem, run_module.solve_problem, run_module.section_results)

    def build(*a, **k):
        c0 = time.process_time()
        out = original[0](*a, **k)
        parts[-1].append(dict(build=time.process_time() - c0, particles=out[0].model.n_particles))
        return out

    def solve(*a, **k):
        out = original[1](*a, **k)
        i, p = out.info, parts[-1][-1]
        p.update(assemble=i.get("assemble_cpu", 0.0), setup=i.get("setup_cpu", 0.0),
                 iterate=i.get("solve_cpu", 0.0), iterations=i.get("iterations"),
                 initial_residual=i.get("initial_residual"), solver=i.get("solver"))
        return out

    def sections(problem, sol, *a, **k):
        c0 = time.process_time()
        out = original[2](problem, sol, *a, **k)
        if parts and parts[-1] and "sections" not in parts[-1][-1]:
            parts[-1][-1]["sections"] = time.process_time() - c0
        return out

    rows = {}
    try:
        run_module.build_problem, run_module.solve_problem = build, solve
        run_module.section_results = sections
        for way, guess in (("cold", None), ("warm", (problem.model, sol))):
            calls, totals, estimates = [], [], None
            for _ in range(repeat):
                secs = {k: dict(v) for k, v in fine.items()}
                parts.append([])
                c0 = time.process_time()
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    run_module.companion_estimates(spec, secs, problem.model.n_particles,
                                                   guess)
                totals.append(time.process_time() - c0)
                calls.append(parts[-1])
                estimates = {k: v["estimate"] for k, v in secs.items()}
            levels = []
            for level in range(len(calls[0])):
                one = [c[level] for c in calls]
                levels.append({k: (statistics.median(p[k] for p in one) if k in PARTS
                                   else one[0].get(k))
                               for k in (*PARTS, "particles", "iterations",
                                         "initial_residual", "solver")})
            rows[way] = dict(total=statistics.median(totals), levels=levels,
                             estimates=estimates)
    finally:
        run_module.build_problem, run_module.solve_problem, run_module.section_results = \
            original
    diff = max(abs(rows["warm"]["estimates"][s][q] - rows["cold"]["estimates"][s][q])
               / max(abs(rows["cold"]["estimates"][s][q]), 1e-300)
               for s in rows["cold"]["estimates"] for q in ("N", "M"))
    return dict(n=problem.model.n_particles, rows=rows, estimate_difference=diff)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="1e4,1e5")
    ap.add_argument("--repeat", type=int, default=3)
    add_out(ap, "companions.md")
    args = ap.parse_args(argv)
    lines = ["# Companion solves of the section error estimate", "",
             f"Produced by `python3 -m verification.bench_companions --sizes {args.sizes} "
             f"--repeat {args.repeat}` (see the module doc). CPU seconds, medians of "
             f"{args.repeat}; `cold`: CG from zero, `warm`: from the fine solution carried "
             "to the companion. `estimate diff`: the largest |warm - cold| / cold of the N "
             "and M estimates.", "",
             "| particles | way | companion | solver | build | assemble | setup | iterate "
             "| sections | iterations | initial residual | companions total |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for size in args.sizes.split(","):
        r = measure(int(float(size)), args.repeat)
        for way in ("cold", "warm"):
            row = r["rows"][way]
            for k, lv in enumerate(row["levels"]):
                ir = lv["initial_residual"]
                head = f"| {r['n']} | {way} |" if k == 0 else "| | |"
                lines.append(f"{head} {lv['particles']} | {lv['solver']} | "
                             + " | ".join(f"{lv[p]:.3g}" for p in PARTS)
                             + f" | {lv['iterations']} | {'-' if ir is None else f'{ir:.2g}'}"
                             + (f" | {row['total']:.3g} |" if k == 0 else " | |"))
        lines.append(f"| {r['n']} | estimate diff | {r['estimate_difference']:.2g} | | | | | "
                     "| | | | |")
        print("\n".join(lines[-5:]), flush=True)
    save((args.out or RESULTS) / "companions.md", "\n".join(lines) + "\n",
         args.write or args.out is not None)


if __name__ == "__main__":
    main()

"""Scaling of the pipeline from 10^3 to 10^6 particles: time of each stage and peak memory.

    python3 -m verification.scaling [--max 1000000] [--repeat 3] [--timeout 150]
                                    [--scenes block_hex,block_random,girkmann]
                                    [--solvers direct,amg] [--orderings] [--out DIR]

Scenes
  block_hex     plane strain 2 x 1 block, hexagonal ``Lattice``, nu = 0.3, bottom wall (u = 0),
                top traction (0, -1 MPa)
  block_random  the same block seeded by ``RandomSeeding`` (lloyd = 2)
  girkmann      the Girkmann benchmark (``verification.girkmann.run``): graded shell + ring,
                refined by ``junction_size``

Every (scene, size, solver) runs in its own subprocess, so that its peak resident memory
(``resource.getrusage(...).ru_maxrss``, read after each stage) is its own. Sizes predicted to take
under 10 s are repeated ``--repeat`` times inside the child and the median of each stage is
kept; larger ones run once. A case that exceeds ``--timeout`` CPU seconds (RLIMIT_CPU of the
child; 6x that in wall time), or whose predicted CPU time (growth of the last two sizes) does, is recorded and the larger sizes of that
(scene, solver) are skipped. Failures (e.g. amg not converging on Girkmann) are recorded with
their message. The machine is shared: compare ratios inside one run, not across runs.

Wall and CPU (``time.process_time``) times are both recorded; on a loaded machine the CPU
times are the ones to compare (the fits, defect flags and crossover use them for the blocks).

Stages: mesh = ``meshing.tessellate``; assemble = ``build_model`` + boundary conditions +
``Problem.assemble`` (as timed inside ``solve``); solve = the rest of ``solve`` (rigid-mode
check, factorisation or AMG setup, solve, residual); post = ``link_forces`` +
``particle_stress`` (Girkmann: Q, M, shell moment and the reaction).

Outputs (``--out``, default verification/results): scaling.csv (one row per case),
scaling_fits.csv (growth exponents), scaling.json (everything).
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

from verification.common import RESULTS, add_out, out_dir
from verification.common import fit_exponent as common_fit
STAGES = ("mesh", "assemble", "solve", "post")
DEFAULT_SIZES = {
    "block_hex": (1_000, 3_000, 10_000, 30_000, 100_000, 300_000, 1_000_000),
    "block_random": (1_000, 3_000, 10_000, 30_000, 100_000),
    # junction spacing (m) -> about 1e3 ... 1e6 particles
    "girkmann": (1_000, 3_000, 10_000, 30_000, 100_000, 300_000, 1_000_000),
}


# ----------------------------------------------------------------------------- child side
def _maxrss_bytes() -> int:
    import resource
    return int(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss) * 1024   # Linux: KiB


def block_scene(n: int, kind: str):
    from meshing import Lattice, RandomSeeding, Region, Scene, rectangle
    area = 2.0
    h = math.sqrt(2.0 * area / (math.sqrt(3.0) * n))      # hexagonal cells of spacing h
    seeding = Lattice("hex", h=h) if kind == "hex" else RandomSeeding(h=h, lloyd=2)
    return Scene([Region("block", rectangle(0, 0, 2, 1), seeding=seeding)])


def girkmann_junction_size(n: int) -> float:
    """Junction spacing giving about ``n`` particles (fitted on the default graded mesh:
    the hex ring of spacing js dominates, N ~ 0.35 / js^2 + the graded shell)."""
    return math.sqrt(0.38 / n)


def run_block(n: int, kind: str, solver: str, options: dict):
    from dem_static import Material, Problem, build_model, link_forces, particle_stress, solve
    from meshing import tessellate
    t, cpu = {}, {}
    mem = {"start": _maxrss_bytes()}
    scene = block_scene(n, kind)
    t0, c0 = time.perf_counter(), time.process_time()
    tess = tessellate(scene)
    t["mesh"], cpu["mesh"] = time.perf_counter() - t0, time.process_time() - c0
    mem["mesh"] = _maxrss_bytes()
    t0, c0 = time.perf_counter(), time.process_time()
    model = build_model(tess, Material(1.0e9, 0.3), "plane_strain")
    problem = Problem(model)
    problem.prescribe("bottom", (0.0, 0.0))
    problem.traction("top", (0.0, -1.0e6))
    t_model, c_model = time.perf_counter() - t0, time.process_time() - c0
    c0 = time.process_time()
    problem.assemble()                       # once more, for its CPU time alone
    c_asm = time.process_time() - c0
    mem["assemble"] = _maxrss_bytes()
    t0, c0 = time.perf_counter(), time.process_time()
    sol = solve(problem, solver=solver, **options)
    t_solve_all, c_solve_all = time.perf_counter() - t0, time.process_time() - c0
    t["assemble"] = t_model + sol.info["assemble_time"]
    t["solve"] = t_solve_all - sol.info["assemble_time"]
    cpu["assemble"] = c_model + c_asm
    cpu["solve"] = max(c_solve_all - c_asm, 0.0)
    mem["solve"] = _maxrss_bytes()
    t0, c0 = time.perf_counter(), time.process_time()
    link_forces(problem, sol)
    particle_stress(problem, sol)
    t["post"], cpu["post"] = time.perf_counter() - t0, time.process_time() - c0
    mem["post"] = _maxrss_bytes()
    t = dict(t, **{"cpu_" + k: v for k, v in cpu.items()})
    extra = dict(particles=tess.n_cells, links=tess.n_links, dofs=3 * tess.n_cells,
                 iterations=sol.info.get("iterations"),
                 residual=sol.info.get("relative_residual"),
                 setup_time=sol.info.get("setup_time"), solve_only=sol.info.get("solve_time"),
                 dropped_links=tess.stats.get("dropped_links"))
    return t, mem, extra


def run_girkmann(n: int, solver: str, options: dict):
    from dem_static.gallery.girkmann import run
    mem = {"start": _maxrss_bytes()}
    js = girkmann_junction_size(n)
    c0 = time.process_time()
    # the answer alone, as in the blocks: no extrapolated estimate of Q and M (its two
    # companion solves on coarser meshes would add 20-90 % and their own solver failures)
    r = run(junction_size=js, ring_size=js, solver=solver, section_error="none", **options)
    t = {k: r["times"][k] for k in STAGES}
    t["cpu_total"] = time.process_time() - c0
    mem["post"] = _maxrss_bytes()
    extra = dict(particles=r["particles"], dofs=r["dofs"], iterations=r["iterations"],
                 residual=r["residual"], junction_size=js, Q_error=r["Q_error"],
                 M_error=r["M_error"])
    return t, mem, extra


def child(case: dict) -> dict:
    """Run one case ``repeat`` times in this process; medians of the stage times."""
    scene, n, solver = case["scene"], case["n"], case["solver"]
    options = dict(case.get("options", {}))
    runs, out, first_mem = [], {}, None
    for _ in range(case.get("repeat", 1)):
        if scene == "girkmann":
            t, mem, extra = run_girkmann(n, solver, options)
        else:
            t, mem, extra = run_block(n, scene.split("_")[1], solver, options)
        first_mem = first_mem or mem        # later repeats start above the first one's peak
        runs.append(t)
        out.update(extra)
    mem = first_mem
    out["times"] = {k: statistics.median(r[k] for r in runs) for k in runs[0]}
    out["times"]["total"] = sum(out["times"][k] for k in STAGES)
    if "cpu_mesh" in runs[0]:
        out["times"]["cpu_total"] = sum(out["times"]["cpu_" + k] for k in STAGES)
    out["times_all"] = runs
    out["maxrss"] = mem
    out["peak_bytes"] = _maxrss_bytes()
    return out


# ---------------------------------------------------------------------------- parent side
def run_case(case: dict, timeout: float, wall_factor: float = 6.0) -> dict:
    cmd = [sys.executable, "-m", "verification.scaling", "--child", json.dumps(case)]
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1")
    t0 = time.perf_counter()
    row = dict(case)

    def limit_cpu():                # the budget is CPU time: the machine may be shared
        import resource
        resource.setrlimit(resource.RLIMIT_CPU, (int(timeout), int(timeout) + 5))

    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=wall_factor * timeout,
                           env=env, cwd=Path(__file__).resolve().parents[1],
                           preexec_fn=limit_cpu)
    except subprocess.TimeoutExpired:
        row.update(status="timeout", message=f"exceeded {wall_factor * timeout:.0f} s wall")
        return row
    if p.returncode < 0:
        row.update(status="timeout", message=f"exceeded {timeout:.0f} CPU s (signal "
                                              f"{-p.returncode})")
        return row
    row["wall"] = time.perf_counter() - t0
    lines = [ln for ln in p.stdout.splitlines() if ln.startswith("{")]
    if p.returncode != 0 or not lines:
        err = (p.stderr.strip().splitlines() or ["no output"])[-1]
        row.update(status="failed", message=err[:300])
        return row
    row.update(json.loads(lines[-1]), status="ok", message="")
    return row


def fit_exponent(ns, ts, n_min=9_000):
    """Growth exponent over N >= n_min (~1e4): :func:`verification.common.fit_exponent`."""
    return common_fit(ns, ts, n_min)


def crossover(direct, amg):
    """N above which amg (total time) is faster than direct, interpolated in log-log; None
    if it never is over the common sizes, or the first size if it always is."""
    common = sorted(set(direct) & set(amg))
    prev = None
    for n in common:
        d = math.log(direct[n]) - math.log(amg[n])
        if d > 0:
            if prev is None:
                return dict(n=n, note="amg faster at every common size")
            (n0, d0) = prev
            ln = math.log(n0) + (math.log(n) - math.log(n0)) * (-d0) / (d - d0)
            return dict(n=int(round(math.exp(ln))), note="interpolated")
        prev = (n, d)
    return None


def analyse(rows):
    """Exponents per (scene, solver, stage) and the defect flags."""
    ok = [r for r in rows if r.get("status") == "ok"]
    fits, defects, cross = [], [], {}
    keys = sorted({(r["scene"], r["solver"]) for r in ok})
    for scene, solver in keys:
        sel = sorted((r for r in ok if r["scene"] == scene and r["solver"] == solver),
                     key=lambda r: r["particles"])
        ns = [r["particles"] for r in sel]
        for stage in STAGES + ("total",) + tuple("cpu_" + k for k in STAGES + ("total",)):
            if stage not in sel[0]["times"]:
                continue
            e = fit_exponent(ns, [r["times"][stage] for r in sel])
            fits.append(dict(scene=scene, solver=solver, stage=stage, exponent=e,
                             n_min=min((n for n in ns if n >= 10_000), default=None),
                             n_max=max(ns)))
            # N log N over 1e4..1e6 fits as about N^1.09: flag clearly faster growth (CPU
            # times where the scene has them, else wall times)
            cpu = "cpu_mesh" in sel[0]["times"]
            flagged = ("cpu_mesh", "cpu_assemble", "cpu_post") if cpu else \
                ("mesh", "assemble", "post")
            if e is not None and stage in flagged and e > 1.2:
                defects.append(f"{scene}/{solver}: stage {stage} grows as N^{e:.2f} "
                               f"(faster than N log N ~ N^1.09) between N = {ns[0]} and {ns[-1]}")
        em = fit_exponent(ns, [r["peak_bytes"] for r in sel])
        fits.append(dict(scene=scene, solver=solver, stage="peak_memory", exponent=em,
                         n_min=None, n_max=max(ns)))
    for scene in sorted({r["scene"] for r in ok}):
        d = {r["particles"]: r for r in ok if r["scene"] == scene and r["solver"] == "direct"}
        for n, r in sorted(d.items()):
            key = "cpu_" if "cpu_solve" in r["times"] else ""
            for stage in ("mesh", "assemble"):
                if n >= 10_000 and r["times"][key + stage] > r["times"][key + "solve"]:
                    defects.append(f"{scene}: {stage} {r['times'][key + stage]:.2f} s is slower "
                                   f"than the direct solve {r['times'][key + 'solve']:.2f} s "
                                   f"at N = {n} ({'CPU' if key else 'wall'} time)")
        # crossover on matching targets (same mesh in both solvers)
        # CPU totals (every row has them; the Girkmann rows' stages are wall times)
        dd = {r["n"]: r["times"].get("cpu_total", r["times"]["total"]) for r in ok
              if r["scene"] == scene and r["solver"] == "direct"}
        aa = {r["n"]: r["times"].get("cpu_total", r["times"]["total"]) for r in ok
              if r["scene"] == scene and r["solver"] == "amg"}
        cross[scene] = crossover(dd, aa)
    return fits, defects, cross


def write_outputs(rows, fits, defects, cross, out: Path, command=None, note=None):
    out.mkdir(parents=True, exist_ok=True)
    cols = ["scene", "solver", "n", "particles", "dofs", "status", "mesh", "assemble", "solve",
            "post", "total", "cpu_mesh", "cpu_assemble", "cpu_solve", "cpu_post", "cpu_total",
            "peak_MB", "iterations", "residual", "message"]
    with open(out / "scaling.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        for r in rows:
            t = r.get("times", {})
            w.writerow([r["scene"], r["solver"], r["n"], r.get("particles", ""), r.get("dofs", ""),
                        r["status"]] + [f"{t[k]:.4g}" if k in t else "" for k in
                                        STAGES + ("total",)]
                       + [f"{t[k]:.4g}" if k in t else "" for k in
                          ("cpu_mesh", "cpu_assemble", "cpu_solve", "cpu_post", "cpu_total")]
                       + [f"{r['peak_bytes'] / 2**20:.0f}" if "peak_bytes" in r else "",
                          r.get("iterations", ""),
                          f"{r['residual']:.2e}" if r.get("residual") is not None else "",
                          r.get("message", "")])
    with open(out / "scaling_fits.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["scene", "solver", "stage", "exponent", "n_min", "n_max"])
        for f in fits:
            w.writerow([f["scene"], f["solver"], f["stage"],
                        "" if f["exponent"] is None else f"{f['exponent']:.3f}",
                        f["n_min"], f["n_max"]])
    with open(out / "scaling.json", "w") as fh:
        json.dump(dict(rows=rows, fits=fits, defects=defects, crossover=cross, command=command,
                       **({"note": note} if note else {}),
                       date=time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime()),
                       cpus=os.cpu_count(), load=os.getloadavg()), fh, indent=1, default=str)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--child", help=argparse.SUPPRESS)
    ap.add_argument("--max", type=float, default=1e6, help="largest target particle count")
    ap.add_argument("--min", type=float, default=1e3, help="smallest target particle count")
    ap.add_argument("--repeat", type=int, default=3, help="repeats of sizes <= 2e5 (median)")
    ap.add_argument("--timeout", type=float, default=150.0,
                    help="CPU seconds per case (wall limit: 6x)")
    ap.add_argument("--scenes", default="block_hex,block_random,girkmann")
    ap.add_argument("--solvers", default="direct,amg")
    ap.add_argument("--orderings", action="store_true",
                    help="also the direct solver with permc_spec=MMD_AT_PLUS_A (as 'direct_mmd')")
    add_out(ap, "scaling.csv, scaling_fits.csv and scaling.json")
    ap.add_argument("--append", action="store_true",
                    help="merge into the existing scaling.json (same scene/solver/N replaced)")
    ap.add_argument("--reanalyse", action="store_true",
                    help="no runs: recompute the fits, defects and crossovers of scaling.json")
    args = ap.parse_args(argv)
    if args.child:
        print(json.dumps(child(json.loads(args.child)), default=float))
        return 0
    source = args.out or RESULTS             # what --append and --reanalyse read
    args.out = out_dir(args, "scaling")
    if args.reanalyse:
        data = json.loads((source / "scaling.json").read_text())
        fits, defects, cross = analyse(data["rows"])
        write_outputs(data["rows"], fits, defects, cross, args.out, data.get("command"),
                      data.get("note"))
        print("amg overtakes direct:", json.dumps(cross))
        return 0
    solvers = args.solvers.split(",") + (["direct_mmd"] if args.orderings else [])
    rows = []
    start = time.perf_counter()
    print(f"{'scene':<13}{'solver':<11}{'N':>9}{'mesh':>8}{'asm':>8}{'solve':>8}{'post':>7}"
          f"{'total':>8}{'peak MB':>9}{'it':>5}  status", flush=True)
    for scene in args.scenes.split(","):
        for solver in solvers:
            last = []           # (N, total time) of the last sizes, to predict the next
            for n in DEFAULT_SIZES[scene]:
                if n > args.max or n < args.min:
                    continue
                case = dict(scene=scene, n=n, solver="direct" if solver == "direct_mmd"
                            else solver, repeat=args.repeat if n <= 200_000 else 1,
                            options=dict(permc_spec="MMD_AT_PLUS_A") if solver == "direct_mmd"
                            else {})
                if len(last) >= 2:
                    (n0, t0), (n1, t1) = last[-2:]
                    e = max(1.0, math.log(t1 / t0) / math.log(n1 / n0))
                    pred = t1 * (n / n1) ** e
                    if pred > 10.0:           # repeat only the cheap sizes
                        case["repeat"] = 1
                    if pred > args.timeout:
                        row = dict(case, status="skipped",
                                   message=f"predicted {pred:.0f} s > timeout")
                        rows.append(row)
                        print(f"{scene:<13}{solver:<11}{n:>9}  skipped: {row['message']}",
                              flush=True)
                        break
                row = run_case(case, args.timeout)
                row["solver"] = solver
                rows.append(row)
                if row["status"] != "ok":
                    print(f"{scene:<13}{solver:<11}{n:>9}  {row['status']}: {row['message']}",
                          flush=True)
                    break
                t = row["times"]
                print(f"{scene:<13}{solver:<11}{row['particles']:>9}{t['mesh']:>8.2f}"
                      f"{t['assemble']:>8.2f}{t['solve']:>8.2f}{t['post']:>7.2f}"
                      f"{t['total']:>8.2f}{row['peak_bytes'] / 2**20:>9.0f}"
                      f"{row.get('iterations') or '':>5}  ok", flush=True)
                last.append((row["particles"], t.get("cpu_total", t["total"])))
    if args.append and (source / "scaling.json").exists():
        old = json.loads((source / "scaling.json").read_text())["rows"]
        new_keys = {(r["scene"], r["solver"], r["n"]) for r in rows}
        rows = [r for r in old if (r["scene"], r["solver"], r["n"]) not in new_keys] + rows
    fits, defects, cross = analyse(rows)
    command = "python3 -m verification.scaling " + " ".join(argv if argv is not None
                                                           else sys.argv[1:])
    if args.append and (source / "scaling.json").exists():
        before = json.loads((source / "scaling.json").read_text()).get("command")
        command = f"{before}; then {command}" if before else command
    write_outputs(rows, fits, defects, cross, args.out, command.strip())
    print("\ngrowth exponents (fit over N >= 1e4):")
    for f in fits:
        if f["exponent"] is not None:
            print(f"  {f['scene']:<13}{f['solver']:<11}{f['stage']:<12}{f['exponent']:.2f}")
    print("amg overtakes direct:", json.dumps(cross))
    print("defects:" + ("".join(f"\n  - {d}" for d in defects) or " none"))
    print(f"total wall time {time.perf_counter() - start:.0f} s; outputs in {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

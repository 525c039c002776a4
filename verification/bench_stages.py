"""Time and memory of every stage of a whole ``dem-static run``, 10^3 ... 10^6 particles,
against Qhull's bare Voronoi diagram of the same seeds measured in the same process.

    python3 -m verification.bench_stages [--sizes 1e3,1e4,1e5,1e6] [--repeat 3]
                                         [--solver auto] [--nu 0.3] [--out verification/results]

Scene: plane strain 2 x 1 block, hexagonal lattice (spacing for the given particle count),
E = 1 GPa, nu = 0.3, bottom wall u = 0, top traction (0, -1 MPa), one section across the
middle; no output files (``write=False``). Every size runs in its own subprocess (its peak
resident memory, ``ru_maxrss``, is its own; it is read after every stage, so the memory of a
stage is the peak reached by its end). Sizes that take under 20 s are repeated ``--repeat``
times in the child and the median of each stage kept. ``qhull`` is
``scipy.spatial.Voronoi(seeds)`` on the run's seeds, after the run, in the same child; the
``ratio`` column is total / qhull. Growth exponents are least-squares slopes of log(time) or
log(memory above the interpreter) against log(N) over the sizes >= 10^4.

Writes ``stages.md`` and ``stages.json`` to ``--out``. The machine is shared: compare the
stages and the ratio within one run.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import subprocess
import sys
import time
from pathlib import Path

from verification.common import RESULTS, fit_exponent

STAGES = ("validate", "mesh", "model", "loads", "assemble", "solve", "post", "write")


def scene_dict(n: int, nu: float, solver: str) -> dict:
    h = math.sqrt(2.0 * 2.0 / (math.sqrt(3.0) * n))
    return dict(
        title=f"block {n}", mode="plane_strain",
        materials=dict(m=dict(E=1.0e9, nu=nu)),
        regions=[dict(name="block", material="m", rectangle=[0.0, 0.0, 2.0, 1.0],
                      tags=["bottom", "right", "top", "left"],
                      seeding=dict(type="lattice", kind="hex", h=h))],
        bcs=[dict(tag="bottom", type="prescribe", u=[0.0, 0.0]),
             dict(tag="top", type="traction", t=[0.0, -1.0e6])],
        sections=[dict(name="middle", polyline=[[1.0, -0.1], [1.0, 1.1]], point=[1.0, 0.5])],
        solver=dict(type=solver))


def _rss() -> int:
    import resource
    return int(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss) * 1024


def child(n: int, nu: float, solver: str, repeat: int) -> dict:
    import numpy as np
    from scipy.spatial import Voronoi
    from dem_static.scene import run as run_module
    memory = {"start": _rss()}
    original = run_module.Stages.run

    stage_cpu = {}

    def run(self, name, func, *args, **kwargs):       # the peak RSS at the end of each stage
        c0 = time.process_time()
        try:
            return original(self, name, func, *args, **kwargs)
        finally:
            memory[name] = max(memory.get(name, 0), _rss())
            stage_cpu[name] = stage_cpu.get(name, 0.0) + time.process_time() - c0

    run_module.Stages.run = run
    times, cpu, total = [], [], []
    info = {}
    for k in range(repeat):
        c0, t0 = time.process_time(), time.perf_counter()
        result = run_module.run_scene(scene_dict(n, nu, solver), write=False)
        cpu.append(time.process_time() - c0)
        total.append(time.perf_counter() - t0)
        times.append(result.summary["times"])
        s = result.summary
        info = dict(particles=s["particles"], links=s["links"], solver=s["solver"],
                    iterations=s["iterations"], residual=s["residual"],
                    solver_used=result.solution.info.get("solver"))
        seeds = np.array(result.seeds)
        del result
        if k == 0 and total[0] > 20:
            break
    memory["run"] = _rss()
    q, qc = [], []
    for _ in range(len(total)):
        t0, c0 = time.perf_counter(), time.process_time()
        Voronoi(seeds)
        q.append(time.perf_counter() - t0)
        qc.append(time.process_time() - c0)
    memory["qhull"] = _rss()
    med = {k: statistics.median(t.get(k, 0.0) for t in times) for k in STAGES + ("total",)}
    return dict(n=n, nu=nu, times=med, wall=statistics.median(total),
                cpu=statistics.median(cpu), qhull=statistics.median(q),
                qhull_cpu=statistics.median(qc), memory=memory,
                stage_cpu={k: v / len(total) for k, v in stage_cpu.items()},
                repeats=len(total), **info)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="1e3,3e3,1e4,3e4,1e5,3e5,1e6")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--solver", default="auto")
    ap.add_argument("--nu", type=float, default=0.3)
    ap.add_argument("--out", default=str(RESULTS))
    ap.add_argument("--child", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        n, nu, solver, repeat = json.loads(args.child)
        print(json.dumps(child(n, nu, solver, repeat)))
        return
    rows = []
    out = Path(args.out)
    for size in args.sizes.split(","):
        n = int(float(size))
        proc = subprocess.run([sys.executable, "-m", "verification.bench_stages", "--child",
                               json.dumps([n, args.nu, args.solver, args.repeat])],
                              capture_output=True, text=True)
        if proc.returncode != 0:
            print(f"{n}: FAILED {proc.stderr.strip()[-400:]}", flush=True)
            continue
        row = json.loads(proc.stdout.strip().splitlines()[-1])
        rows.append(row)
        t, m = row["times"], row["memory"]
        print(f"N {row['particles']:8d} solver {row['solver_used']:8s} "
              + " ".join(f"{k} {t[k]:.2f}" for k in STAGES if t.get(k))
              + f" | total {t['total']:.2f} (cpu {row['cpu']:.2f}) qhull {row['qhull']:.2f} "
              f"(cpu {row['qhull_cpu']:.2f}) ratio {t['total'] / row['qhull']:.2f} "
              f"(cpu {row['cpu'] / row['qhull_cpu']:.2f}) | peak {m['run'] / 1e6:.0f} MB\n"
              "    cpu: " + " ".join(f"{k} {v:.2f}" for k, v in row["stage_cpu"].items()),
              flush=True)
        write(rows, out, args)


def write(rows, out: Path, args, note=""):
    import numpy as np
    out.mkdir(parents=True, exist_ok=True)
    (out / "stages.json").write_text(json.dumps(rows, indent=1))
    stages = [k for k in STAGES if any(r["times"].get(k) for r in rows)]
    lines = ["# Stages of a whole `dem-static run`, 10^3 ... 10^6 particles", "",
             f"Produced by `python3 -m verification.bench_stages --sizes {args.sizes} "
             f"--solver {args.solver} --nu {args.nu}` (plane strain 2 x 1 hexagonal block; "
             "see the module doc). Wall seconds per stage (medians; `solve` without the "
             "assembly, which has its own column), then the whole run's wall and CPU seconds, "
             "Qhull's bare Voronoi of the same seeds (wall, CPU) and the ratios run / qhull. "
             "Memory: peak resident MB at the end of the mesh stage and of the solve (assembly "
             "included), and the peak above the interpreter per particle.", "", note, "",
             "| particles | solver | " + " | ".join(stages) + " | total | CPU | qhull | qhull CPU"
             " | ratio | ratio CPU | MB mesh | MB solve | MB peak | B/particle |",
             "|" + "---|" * (len(stages) + 12)]
    for r in rows:
        t, m = r["times"], r["memory"]
        qc = r.get("qhull_cpu") or float("nan")
        lines.append(f"| {r['particles']} | {r['solver_used']} | "
                     + " | ".join(f"{t.get(k, 0):.3g}" for k in stages)
                     + f" | {t['total']:.3g} | {r['cpu']:.3g} | {r['qhull']:.3g} | {qc:.3g} | "
                     f"{t['total'] / r['qhull']:.1f} | {r['cpu'] / qc:.1f} | "
                     f"{m.get('mesh', 0) / 1e6:.0f} | {m.get('solve', 0) / 1e6:.0f} | "
                     f"{m['run'] / 1e6:.0f} | {(m['run'] - m['start']) / r['particles']:.0f} |")
    big = [r for r in rows if r["particles"] >= 9000]
    if len(big) >= 2:
        N = np.array([r["particles"] for r in big], float)
        lines += ["", "Growth exponents (sizes >= 10^4): wall time ~ N^a, peak memory above "
                  "the interpreter at the end of the stage ~ N^b.", "",
                  "| stage | a (time) | b (memory) |", "|---|---|---|"]
        for k in stages + ["total"]:
            tk = [max(r["times"].get(k, 0), 1e-6) for r in big]
            mk = [max(r["memory"].get(k, r["memory"]["run"]) - r["memory"]["start"], 1)
                  for r in big]
            lines.append(f"| {k} | {fit_exponent(N, tk):.2f} | {fit_exponent(N, mk):.2f} |")
        lines.append(f"| total CPU | {fit_exponent(N, [r['cpu'] for r in big]):.2f} | |")
        lines.append(f"| qhull | {fit_exponent(N, [r['qhull'] for r in big]):.2f} | |")
        lines.append(f"| qhull CPU | {fit_exponent(N, [r.get('qhull_cpu') for r in big]):.2f} | |")
    (out / "stages.md").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()

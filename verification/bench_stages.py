"""Time and memory of every stage of a whole ``dem-static run``, 10^3 ... 10^6 particles,
against Qhull's bare Voronoi diagram of the same seeds measured in the same process.

    python3 -m verification.bench_stages [--sizes 1e3,1e4,1e5,1e6] [--repeat 3]
                                         [--solver auto] [--nu 0.3] [--outputs]
                                         [--write | --out DIR]

Scene: plane strain 2 x 1 block, hexagonal lattice (spacing for the given particle count),
E = 1 GPa, nu = 0.3, bottom wall u = 0, top traction (0, -1 MPa), one section across the
middle; with ``--outputs`` the run also writes its ``.vtu`` and ``.npz`` (to a temporary
directory), else nothing (``write=False``). Every size runs in its own subprocess. Stages:
those of the run (validate, mesh, model, loads, solve, post, recover, write), the mesh split
into ``seeding`` and ``tessellation`` (meshing's own timers) and the solve into ``assemble``,
``setup`` (the free-DOF system, the AMG hierarchy or the factorisation) and ``iterate`` (CG
or the triangular solves, and the checks). Memory: a thread samples the resident set size
every 20 ms (plus the private memory of a forked child every 0.2 s: the companion solves
of the section estimate run in one from 5e4 particles, dem_static/scene/run.py
``Companions``); the memory of a stage is the peak reached during it, in the first repeat.
CPU: the run's process and its child; the ``companion`` CPU is the child's (it runs while
the parent post-processes and recovers), its wall time what the parent waits for it after
the recovery (``companion_wall``: the child's own wall time, from the fork).
Sizes that take under 20 s are repeated ``--repeat`` times in the child and the median of
each stage's time kept.
``qhull`` is ``scipy.spatial.Voronoi(seeds)`` on the run's seeds, after the run, in the same
child; the ``ratio`` columns are run / qhull. Growth exponents are least-squares slopes of
log(time) or log(peak memory above the interpreter) against log(N) over the sizes >= 10^4.

``--write`` writes ``stages.md`` and ``stages.json`` to verification/results/ (``--out DIR``:
there; without either, to a temporary directory). The machine is shared: compare the
stages and the ratio within one run, and the CPU columns.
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

from verification.common import RESULTS, add_out, fit_exponent, out_dir

STAGES = ("validate", "estimate", "mesh", "model", "loads", "assemble", "solve", "post",
          "recover", "companion", "write")
SUB = ("seeding", "tessellation", "setup", "iterate")      # parts of mesh and solve


def scene_dict(n: int, nu: float, solver: str, outputs: dict | None = None) -> dict:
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
        solver=dict(type=solver), outputs=outputs or {})


def _rss() -> int:
    """Current resident set size, bytes."""
    with open("/proc/self/statm") as fh:
        return int(fh.read().split()[1]) * 4096


def _children_private() -> int:
    """Bytes of memory private to this process's children (Private_Clean + Private_Dirty of
    /proc/PID/smaps_rollup: a forked child's pages still shared with the parent are counted
    once, in the parent's resident size)."""
    import glob
    total = 0
    for path in glob.glob("/proc/self/task/*/children"):
        try:
            with open(path) as fh:
                pids = fh.read().split()
            for pid in pids:
                with open(f"/proc/{pid}/smaps_rollup") as fh:
                    total += sum(int(line.split()[1]) * 1024 for line in fh
                                 if line.startswith(("Private_Clean", "Private_Dirty")))
        except OSError:                       # a child that just ended
            continue
    return total


class PeakSampler:
    """A daemon thread sampling the resident set size every ``dt`` s, plus the private memory
    of the children (the forked companion solves) every ``10 dt``; :meth:`mark` starts a
    stage (the peak restarts at the current size), :attr:`peak` is the stage's peak."""

    def __init__(self, dt=0.02):
        import threading
        self.peak, self.dt, self.children = _rss(), dt, 0
        threading.Thread(target=self._loop, daemon=True).start()

    def _loop(self):
        k = 0
        while True:
            if k % 10 == 0:
                self.children = _children_private()
            k += 1
            self.peak = max(self.peak, _rss() + self.children)
            time.sleep(self.dt)

    def mark(self):
        self.peak = _rss() + self.children

    def end(self) -> int:
        self.peak = max(self.peak, _rss() + self.children)
        return self.peak


def _children_cpu() -> float:
    """CPU seconds of this process's reaped children."""
    import os
    t = os.times()
    return t.children_user + t.children_system


def child(n: int, nu: float, solver: str, repeat: int, write: bool = False) -> dict:
    import tempfile
    import numpy as np
    from scipy.spatial import Voronoi
    from meshing import _timer
    from dem_static.scene import run as run_module
    sampler = PeakSampler()
    memory = {"start": _rss()}
    original = run_module.Stages.run
    stage_cpu = {}

    def run(self, name, func, *args, **kwargs):       # the peak RSS during each stage
        c0 = time.process_time()
        sampler.mark()
        try:
            return original(self, name, func, *args, **kwargs)
        finally:
            if not cpus:                              # memory: of the first repeat only
                memory[name] = max(memory.get(name, 0), sampler.end())
            stage_cpu[name] = stage_cpu.get(name, 0.0) + time.process_time() - c0

    run_module.Stages.run = run
    from dem_static import problem as problem_module
    assemble = problem_module.Problem.assemble

    def assemble_marked(self):                          # the assembly's own peak
        try:
            return assemble(self)
        finally:
            if not cpus:
                memory["assemble"] = max(memory.get("assemble", 0), sampler.end())
            sampler.mark()

    problem_module.Problem.assemble = assemble_marked
    times, cpu, total, cpus = [], [], [], []
    info = {}
    tmp = tempfile.TemporaryDirectory()
    outputs = dict(vtk=f"{tmp.name}/block.vtu", npz=f"{tmp.name}/block.npz") if write else {}
    for k in range(repeat):
        _timer.reset()
        c0, k0, t0 = time.process_time(), _children_cpu(), time.perf_counter()
        result = run_module.run_scene(scene_dict(n, nu, solver, outputs), write=write)
        cpu.append(time.process_time() - c0 + _children_cpu() - k0)    # with the forked child
        total.append(time.perf_counter() - t0)
        s, sol = result.summary, result.solution.info
        t = dict(s["times"])
        mesh = _timer.STAGES
        t["seeding"] = mesh.get("generate", 0.0) + mesh.get("relax", 0.0)
        t["tessellation"] = mesh.get("voronoi", 0.0) + mesh.get("assemble", 0.0)
        t["setup"] = sol.get("setup_time", 0.0)
        t["iterate"] = t["solve"] - t["setup"]
        times.append(t)
        c = {k: v for k, v in stage_cpu.items()}
        stage_cpu.clear()
        if "write" in c:                      # the companion stage runs inside the write
            c["write"] -= c.get("companion", 0.0)
        forked = s.get("companions", {})
        if forked.get("concurrent"):          # the companions' own CPU, in their child
            c["companion"] = c.get("companion", 0.0) + forked["cpu"]
            t["companion_wall"] = forked["wall"]
        c["seeding"] = _timer.CPU.get("generate", 0.0) + _timer.CPU.get("relax", 0.0)
        c["tessellation"] = _timer.CPU.get("voronoi", 0.0) + _timer.CPU.get("assemble", 0.0)
        c["assemble"] = sol.get("assemble_cpu", 0.0)
        c["setup"] = sol.get("setup_cpu", 0.0)
        c["iterate"] = c.get("solve", 0.0) - c["assemble"] - c["setup"]
        c["solve"] = c.get("solve", 0.0) - c["assemble"]
        cpus.append(c)
        info = dict(particles=s["particles"], links=s["links"], solver=s["solver"],
                    iterations=s["iterations"], residual=s["residual"],
                    solver_used=sol.get("solver"),
                    operator_complexity=sol.get("operator_complexity"),
                    mesh_cpu={k: v for k, v in _timer.CPU.items()})
        seeds = np.array(result.seeds)
        del result
        if k == 0 and total[0] > 20:
            break
    tmp.cleanup()
    memory["run"] = max(v for k, v in memory.items() if k != "start")
    q, qc = [], []
    for _ in range(len(total)):
        t0, c0 = time.perf_counter(), time.process_time()
        Voronoi(seeds)
        q.append(time.perf_counter() - t0)
        qc.append(time.process_time() - c0)
    memory["qhull"] = _rss()
    med = {k: statistics.median(t.get(k, 0.0) for t in times)
           for k in STAGES + SUB + ("total", "companion_wall")}
    med_cpu = {k: statistics.median(c.get(k, 0.0) for c in cpus) for k in STAGES + SUB}
    return dict(n=n, nu=nu, times=med, wall=statistics.median(total),
                cpu=statistics.median(cpu), qhull=statistics.median(q),
                qhull_cpu=statistics.median(qc), memory=memory, stage_cpu=med_cpu,
                repeats=len(total), **info)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="1e3,3e3,1e4,3e4,1e5,3e5,1e6")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--solver", default="auto")
    ap.add_argument("--nu", type=float, default=0.3)
    ap.add_argument("--outputs", action="store_true",
                    help="the run also writes its .vtu and .npz (to a temporary directory)")
    ap.add_argument("--append", action="store_true",
                    help="keep the rows of other sizes already in stages.json")
    add_out(ap, "stages.md and stages.json")
    ap.add_argument("--child", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        n, nu, solver, repeat, outputs = json.loads(args.child)
        print(json.dumps(child(n, nu, solver, repeat, outputs)))
        return
    source = args.out or RESULTS
    rows = (json.loads((source / "stages.json").read_text())
            if args.append and (source / "stages.json").exists() else [])
    out = out_dir(args, "bench_stages")
    sizes = {int(float(size)) for size in args.sizes.split(",")}
    rows = [r for r in rows if r["n"] not in sizes]
    for size in args.sizes.split(","):
        n = int(float(size))
        proc = subprocess.run([sys.executable, "-m", "verification.bench_stages", "--child",
                               json.dumps([n, args.nu, args.solver, args.repeat, args.outputs])],
                              capture_output=True, text=True)
        if proc.returncode != 0:
            print(f"{n}: FAILED {proc.stderr.strip()[-400:]}", flush=True)
            continue
        row = json.loads(proc.stdout.strip().splitlines()[-1])
        rows.append(row)
        rows.sort(key=lambda r: r["n"])
        t, m = row["times"], row["memory"]
        print(f"N {row['particles']:8d} solver {row['solver_used']:8s} "
              + " ".join(f"{k} {t[k]:.2f}" for k in STAGES + SUB + ("companion_wall",)
                         if t.get(k))
              + f" | total {t['total']:.2f} (cpu {row['cpu']:.2f}) qhull {row['qhull']:.2f} "
              f"(cpu {row['qhull_cpu']:.2f}) ratio {t['total'] / row['qhull']:.2f} "
              f"(cpu {row['cpu'] / row['qhull_cpu']:.2f}) | peak {m['run'] / 1e6:.0f} MB\n"
              "    cpu: " + " ".join(f"{k} {v:.2f}" for k, v in row["stage_cpu"].items()),
              flush=True)
        write(rows, out, args)


def _size(n: int) -> str:
    """1000 -> "1e3", 30000 -> "3e4"."""
    e = int(math.floor(math.log10(n)))
    m = n / 10 ** e
    return f"{m:g}e{e}"


CPU_COLUMNS = ("validate", "seeding", "tessellation", "model", "loads", "assemble", "setup",
               "iterate", "post", "recover", "companion", "write")
WHOLE = ("validate", "estimate", "mesh", "model", "loads", "assemble", "solve", "post",
         "recover", "companion", "write")          # the stages that make up the run
MEMORY_COLUMNS = ("mesh", "model", "assemble", "solve", "post", "recover", "write")


def write(rows, out: Path, args, note=""):
    import numpy as np
    out.mkdir(parents=True, exist_ok=True)
    (out / "stages.json").write_text(json.dumps(rows, indent=1))
    cols = [k for k in CPU_COLUMNS if any(r["stage_cpu"].get(k) for r in rows)]
    mcols = [k for k in MEMORY_COLUMNS if any(r["memory"].get(k) for r in rows)]
    flags = " --outputs" if getattr(args, "outputs", False) else ""
    lines = ["# Stages of a whole `dem-static run`, 10^3 ... 10^6 particles", "",
             "Produced by `python3 -m verification.bench_stages --sizes "
             f"{','.join(_size(r['n']) for r in rows)} "
             f"--solver {args.solver} --nu {args.nu}{flags}` (plane strain 2 x 1 hexagonal "
             "block; see the module doc). CPU seconds per stage (medians; `seeding` and "
             "`tessellation` are the mesh stage's parts, `assemble`, `setup` and `iterate` the "
             "solve stage's: the stiffness, the AMG hierarchy or the factorisation, the CG "
             "iterations or triangular solves with the checks; `other`: the run's CPU outside "
             "the stages listed, e.g. the companion solves of the sections' error estimates when "
             "their column is absent; from 5e4 particles the companions run in a forked "
             "child while the run post-processes and recovers: their column is the child's "
             "CPU, their wall time only what the run waits for them), the whole run's CPU "
             "seconds (with the child's), "
             "Qhull's bare Voronoi of the same seeds (CPU) and the ratio run / Qhull; then the "
             "same in wall seconds.", "", note, "",
             "| particles | solver | " + " | ".join(cols) + " | other | run CPU | Qhull CPU "
             "| ratio CPU | run wall | Qhull wall | ratio wall |",
             "|" + "---|" * (len(cols) + 9)]
    for r in rows:
        c = r["stage_cpu"]
        qc = r.get("qhull_cpu") or float("nan")
        lines.append(f"| {r['particles']} | {r['solver_used']} | "
                     + " | ".join(f"{c.get(k, 0):.3g}" for k in cols)
                     + f" | {r['cpu'] - sum(c.get(k, 0) for k in WHOLE):.3g}"
                     + f" | {r['cpu']:.3g} | {qc:.3g} | {r['cpu'] / qc:.1f} | "
                     f"{r['wall']:.3g} | {r['qhull']:.3g} | {r['wall'] / r['qhull']:.1f} |")
    lines += ["", "Peak resident memory (MB) during each stage (`assemble`: the stiffness; "
              "`solve`: the rest of the solve, after the assembly), the whole run's peak, and "
              "that peak above the interpreter per particle.", "",
              "| particles | " + " | ".join(mcols) + " | peak MB | B/particle |",
              "|" + "---|" * (len(mcols) + 3)]
    for r in rows:
        m = r["memory"]
        lines.append(f"| {r['particles']} | " + " | ".join(f"{m.get(k, 0) / 1e6:.0f}"
                                                          for k in mcols)
                     + f" | {m['run'] / 1e6:.0f} | {(m['run'] - m['start']) / r['particles']:.0f} |")
    big = [r for r in rows if r["particles"] >= 9000]
    if len(big) >= 2:
        N = np.array([r["particles"] for r in big], float)
        lines += ["", "Growth exponents (sizes >= 10^4): CPU time ~ N^a, peak memory above "
                  "the interpreter during the stage ~ N^b.", "",
                  "| stage | a (CPU time) | b (memory) |", "|---|---|---|"]
        for k in cols:
            tk = [max(r["stage_cpu"].get(k, 0), 1e-6) for r in big]
            mk = ([max(r["memory"].get(k, 0) - r["memory"]["start"], 1) for r in big]
                  if all(r["memory"].get(k) for r in big) else None)
            lines.append(f"| {k} | {fit_exponent(N, tk):.2f} | "
                         + (f"{fit_exponent(N, mk):.2f} |" if mk else " |"))
        peak = [max(r["memory"]["run"] - r["memory"]["start"], 1) for r in big]
        lines.append(f"| whole run | {fit_exponent(N, [r['cpu'] for r in big]):.2f} | "
                     f"{fit_exponent(N, peak):.2f} |")
        lines.append(f"| Qhull | {fit_exponent(N, [r.get('qhull_cpu') for r in big]):.2f} | |")
    (out / "stages.md").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()

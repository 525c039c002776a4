"""Meshing speed: tessellation of 1e4-1e6 cells and graded random meshing, by Delaunay engine.

    python3 -m verification.bench_meshing [--max 1000000] [--repeat 3] [--baseline REV]
        [--no-graded] [--out FILE]

Every case runs in a fresh subprocess per engine (``DEM_DELAUNAY=qhull`` or ``triangle``) and
prints the median wall and CPU seconds of ``--repeat`` runs of ``tessellate``, the seconds per
1e5 cells and the Qhull / Triangle ratio measured in the same run; then the stage table (CPU
seconds of the median run by stage: seeding, Lloyd relaxation, Delaunay, stars, clipping,
ordering, faces and links, assembly). ``--baseline REV`` also runs the cases with the
``meshing`` package of git revision REV (the code before this benchmark existed: Qhull,
whole-lattice seeding) and prints the ratio against it. Writes
``verification/results/meshing_bench.md`` (or ``--out``). A benchmark, not a test: the
machine is shared, so compare ratios within one run.

Cases:

- ``rectangle random`` / ``rectangle hex``: a 2 x 1 block of N unrelaxed random seeds / a hex
  lattice;
- ``girkmann uniform``: the Girkmann shell (layered) and ring (random, no Lloyd), uniform
  spacing;
- ``plate L h``: a quarter of an L x L plate with a central hole of radius 1 (symmetry: one
  region, 0 <= x, y <= L/2 outside the hole), random seeds with the default 10 Lloyd
  iterations, spacing h on the hole growing at rate 0.2 to 0.5 (16 segment refinements on
  the chords of the hole).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "verification" / "results" / "meshing_bench.md"

from verification.common import save  # noqa: E402

STAGE_ORDER = ("generate", "relax", "delaunay", "stars", "clip", "order", "faces", "assemble")


# ------------------------------------------------------------------ scenes
def rectangle_scene(n: int, kind: str):
    from meshing import Lattice, RandomSeeding, Region, Scene, rectangle
    h = math.sqrt(2.0 / n)
    seeding = Lattice("hex", h=h) if kind == "hex" else RandomSeeding(h=h, lloyd=0)
    return Scene([Region("block", rectangle(0, 0, 2, 1), seeding=seeding)]), None


def girkmann_scene(n: int):
    from dem_static.gallery import girkmann as G
    area = G.ALPHA * G.RM * G.H + G.A_RING * G.B_RING
    h = math.sqrt(area / n)
    return G.mesh_scene(layers=max(1, round(G.H / h)), junction_size=h, size=h, shell_rate=0.15, ring="random", ring_lloyd=0), None


def plate_scene(side: float, h: float = 0.0125, rate: float = 0.2, far: float = 0.5,
                chords: int = 16):
    """Quarter of a ``side`` x ``side`` plate with a central hole of radius 1."""
    import numpy as np
    from meshing import Arc, RandomSeeding, Refinement, Region, Scene, Segment, SizeField
    a = side / 2
    plate = Region("plate", [Segment((1, 0), (a, 0), "sym_x"), Segment((a, 0), (a, a), "right"),
                             Segment((a, a), (0, a), "top"), Segment((0, a), (0, 1), "sym_y"),
                             Arc((0, 0), 1.0, math.pi / 2, 0.0, "hole")],
                   seeding=RandomSeeding())
    t = np.linspace(0, np.pi / 2, chords + 1)
    p = np.stack([np.cos(t), np.sin(t)], 1)
    f = SizeField(far, tuple(Refinement(tuple(p[k]), h, rate, tuple(p[k + 1]))
                             for k in range(chords)))
    return Scene([plate]), f


def make_scene(case: str, n: float):
    if case == "rectangle random":
        return rectangle_scene(int(n), "random")
    if case == "rectangle hex":
        return rectangle_scene(int(n), "hex")
    if case == "girkmann uniform":
        return girkmann_scene(int(n))
    if case.startswith("plate"):
        side, h = case.split()[1:]
        return plate_scene(float(side), float(h))
    raise ValueError(case)


# ------------------------------------------------------------------ one case (worker)
def run_case(case: str, n: float, repeat: int) -> dict:
    from meshing import tessellate
    try:
        from meshing import _timer
    except ImportError:          # a baseline revision without stage timers
        _timer = None
    runs = []
    for _ in range(repeat):
        scene, size = make_scene(case, n)
        if _timer:
            _timer.reset()
        t0, c0 = time.perf_counter(), time.process_time()
        tess = tessellate(scene, size=size)
        runs.append((time.perf_counter() - t0, time.process_time() - c0,
                     dict(_timer.CPU) if _timer else {}))
    med = sorted(runs, key=lambda r: r[1])[len(runs) // 2]
    return {"cells": int(tess.n_cells), "wall": statistics.median(r[0] for r in runs),
            "cpu": statistics.median(r[1] for r in runs), "stages": med[2]}


def worker(case: str, n: float, engine: str, repeat: int, path: str | None) -> dict:
    env = dict(os.environ, DEM_DELAUNAY=engine, BENCH_MESHING_PATH=path or "")
    out = subprocess.run([sys.executable, "-m", "verification.bench_meshing", "--worker",
                          json.dumps([case, n, repeat])], env=env, cwd=str(ROOT),
                         capture_output=True, text=True)
    if out.returncode:
        raise RuntimeError(f"{case} {n} {engine}: {out.stderr[-2000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def baseline_tree(rev: str) -> str:
    d = tempfile.mkdtemp(prefix="meshing-baseline-")
    tar = subprocess.run(["git", "-C", str(ROOT), "archive", rev, "meshing"],
                         capture_output=True, check=True).stdout
    subprocess.run(["tar", "-x", "-C", d], input=tar, check=True)
    return d


# ------------------------------------------------------------------ main
def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--max", type=float, default=1e6)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--baseline", default=None, help="git revision of the old meshing")
    ap.add_argument("--no-graded", action="store_true")
    ap.add_argument("--write", action="store_true",
                    help=f"write the table to {RESULTS.relative_to(ROOT)} (default: print only)")
    ap.add_argument("--out", default=None, help="write the table to this file instead")
    ap.add_argument("--worker", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.worker:
        if os.environ.get("BENCH_MESHING_PATH"):     # the baseline's meshing package first
            sys.path.insert(0, os.environ["BENCH_MESHING_PATH"])
        case, n, repeat = json.loads(args.worker)
        print(json.dumps(run_case(case, n, repeat)))
        return

    from meshing import _tiles
    engines = ["qhull"] + (["triangle"] if _tiles._triangle is not None else [])
    base = baseline_tree(args.baseline) if args.baseline else None
    cases = [(c, n) for n in (1e4, 1e5, 1e6) if n <= args.max
             for c in ("rectangle random", "rectangle hex", "girkmann uniform")]
    if not args.no_graded:
        cases += [("plate 10 0.0125", 0), ("plate 40 0.0125", 0), ("plate 40 0.004", 0),
                  ("plate 40 0.0015", 0)]
    lines = []

    def say(s=""):
        print(s, flush=True)
        lines.append(s)

    head = "| case | target | cells |" + "".join(
        f" {e} wall s | {e} cpu s | {e} cpu s/1e5 |" for e in engines)
    head += " qhull/triangle cpu |" if len(engines) == 2 else ""
    head += " baseline cpu s | baseline/new cpu |" if base else ""
    say(f"python3 -m verification.bench_meshing --max {args.max:g} --repeat {args.repeat}"
        + (f" --baseline {args.baseline}" if base else "")
        + (" --no-graded" if args.no_graded else ""))
    say()
    say(head)
    say("|" + "---|" * (head.count("|") - 1))
    stage_rows = []
    for case, n in cases:
        res = {e: worker(case, n, e, args.repeat, None) for e in engines}
        cells = res[engines[-1]]["cells"]
        row = f"| {case} | {int(n) if n else '-'} | {cells} |"
        for e in engines:
            r = res[e]
            row += f" {r['wall']:.3f} | {r['cpu']:.3f} | {r['cpu'] / r['cells'] * 1e5:.3f} |"
        if len(engines) == 2:
            row += f" {res['qhull']['cpu'] / res['triangle']['cpu']:.2f} |"
        if base and case.startswith("plate") and float(case.split()[2]) < 0.01:
            # the old whole-lattice seeding: 3e7 / 2e8 candidates here, minutes and GBs
            row += " skipped | - |"
        elif base:
            rb = worker(case, n, "qhull", args.repeat, base)
            row += f" {rb['cpu']:.3f} | {rb['cpu'] / res[engines[-1]]['cpu']:.2f} |"
        say(row)
        for e in engines:
            stage_rows.append((case, n, e, res[e]))
    say()
    say("CPU seconds by stage (the median run; delaunay..faces summed over every clipped "
        "Voronoi call, the Lloyd iterations included; relax includes its own Voronoi calls):")
    say()
    say("| case | target | engine | " + " | ".join(STAGE_ORDER) + " | total |")
    say("|" + "---|" * (len(STAGE_ORDER) + 4))
    for case, n, e, r in stage_rows:
        st = r["stages"]
        say(f"| {case} | {int(n) if n else '-'} | {e} | "
            + " | ".join(f"{st.get(k, 0.0):.3f}" for k in STAGE_ORDER) + f" | {r['cpu']:.3f} |")
    save(args.out or RESULTS, "# Meshing benchmark\n\n" + "\n".join(lines) + "\n",
         args.write or args.out is not None)


if __name__ == "__main__":
    main()

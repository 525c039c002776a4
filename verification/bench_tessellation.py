"""Tessellation speed: 1e4, 1e5, 1e6 seeds on a rectangle and on the Girkmann domain.

    python3 -m verification.bench_tessellation [--max 1000000] [--repeat 3]

Prints the median wall time of ``--repeat`` runs, the cell count, the time per 1e5 cells,
the median CPU time of the process (less sensitive to other jobs on a shared machine) and, at
the end, the growth exponent p of time ~ cells^p between successive sizes. A benchmark, not a
test: the machine is shared, so compare ratios within one run.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time

from meshing import Lattice, RandomSeeding, Region, Scene, rectangle, tessellate
from dem_static.gallery import girkmann as G


def rectangle_scene(n: int, kind: str) -> Scene:
    h = math.sqrt(2.0 / n)         # 2 x 1 rectangle
    seeding = Lattice("hex", h=h) if kind == "hex" else RandomSeeding(h=h, lloyd=0)
    return Scene([Region("block", rectangle(0, 0, 2, 1), seeding=seeding)])


def girkmann_scene(n: int) -> Scene:
    # uniform spacing h: shell ~ (length/h) x (H/h) cells, ring ~ area/h^2
    shell_len = G.ALPHA * G.RM
    area = shell_len * G.H + G.A_RING * G.B_RING
    h = math.sqrt(area / n)
    return G.mesh_scene(layers=max(1, round(G.H / h)), junction_size=h, size=h, shell_rate=0.15, ring="random", ring_lloyd=0)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--max", type=int, default=10 ** 6)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    print(f"{'scene':<22}{'target':>10}{'cells':>10}{'median s':>10}{'s/1e5':>8}"
          f"{'cpu s':>9}{'cpu/1e5':>9}")
    rows = {}
    for n in (10 ** 4, 10 ** 5, 10 ** 6):
        if n > args.max:
            continue
        for name, make in (("rectangle random", lambda n: rectangle_scene(n, "random")),
                           ("rectangle hex", lambda n: rectangle_scene(n, "hex")),
                           ("girkmann uniform", girkmann_scene)):
            times, cpus = [], []
            for _ in range(args.repeat if n < 10 ** 6 else 1):
                scene = make(n)
                t0, c0 = time.perf_counter(), time.process_time()
                tess = tessellate(scene)
                times.append(time.perf_counter() - t0)
                cpus.append(time.process_time() - c0)
            t, c = statistics.median(times), statistics.median(cpus)
            rows.setdefault(name, []).append((tess.n_cells, t, c))
            print(f"{name:<22}{n:>10}{tess.n_cells:>10}{t:>10.3f}{t / tess.n_cells * 1e5:>8.2f}"
                  f"{c:>9.3f}{c / tess.n_cells * 1e5:>9.2f}", flush=True)
    print("growth exponent p (time ~ cells^p), wall / cpu:")
    for name, r in rows.items():
        for (n0, t0, c0), (n1, t1, c1) in zip(r, r[1:]):
            print(f"  {name:<22}{n0:>9} -> {n1:<9} p = {math.log(t1 / t0) / math.log(n1 / n0):.2f}"
                  f" / {math.log(c1 / c0) / math.log(n1 / n0):.2f}")


if __name__ == "__main__":
    main()

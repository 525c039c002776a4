"""The DEM against the P2 finite-element peer on the Girkmann benchmark, side by side in one run.

    python3 -m verification.bench_vs_fem [--target 0.35] [--pairs 5] [--fem-args 2 0.04 0.3]

Alternately, ``pairs`` times: the DEM pipeline of ``dem-static girkmann --target PCT``
(:func:`dem_static.gallery.girkmann.recipe` then :func:`~dem_static.gallery.girkmann.pipeline`,
timed in-process: mesh -> model -> assemble -> solve -> resultants) and the peer's
``girkmann_fem.py K HFINE HCOARSE`` (its printed ``time``: mesh -> assemble -> solve, without
interpreter start-up). Prints every pair with its ratio DEM / FEM, then the medians.

The peer (../shared/peers/girkmann_fem.py, scikit-fem + gmsh) runs in its own environment,
``FEM_PYTHON`` (default /work/fem-peer/bin/python; set up as the peers' README says), never
imported here; ``FEM_SCRIPT`` overrides the script's path. Without them the benchmark prints
why and exits 0. Both sides run with ``OPENBLAS_NUM_THREADS`` (default 1, see below).
"""

from __future__ import annotations

import os

# One BLAS thread for both sides (set before numpy loads; the peer's process inherits it): on
# these small problems OpenBLAS's thread pool costs more than it computes on a shared machine
# (DEM solve 0.034 -> 0.015 s here; the peer's time does not change). Override with
# OPENBLAS_NUM_THREADS in the environment.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import ast
import re
import statistics
import subprocess
import sys
from pathlib import Path

from dem_static.gallery import girkmann as G

FEM_PYTHON = os.environ.get("FEM_PYTHON", "/work/fem-peer/bin/python")
FEM_SCRIPT = os.environ.get(
    "FEM_SCRIPT", str(Path(__file__).resolve().parents[2] / "shared" / "peers" / "girkmann_fem.py"))
if not Path(FEM_SCRIPT).exists():
    FEM_SCRIPT = "/work/shared/peers/girkmann_fem.py"


def run_fem(args):
    """One run of the peer: its printed dict (numpy scalars read as numbers)."""
    out = subprocess.run([FEM_PYTHON, FEM_SCRIPT, *args], capture_output=True, text=True,
                         check=True).stdout.strip().splitlines()[-1]
    return ast.literal_eval(re.sub(r"np\.\w+\(([^()]*)\)", r"\1", out))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--target", type=float, default=0.35)
    ap.add_argument("--pairs", type=int, default=5)
    ap.add_argument("--fem-args", nargs=3, default=["2", "0.04", "0.3"])
    a = ap.parse_args(argv)
    if not (Path(FEM_PYTHON).exists() and Path(FEM_SCRIPT).exists()):
        print(f"bench_vs_fem: needs the finite-element peer, not installed (FEM_PYTHON="
              f"{FEM_PYTHON}, FEM_SCRIPT={FEM_SCRIPT}: set both to its python and script)",
              file=sys.stderr)
        return 2
    bound, _, params = G.recipe(a.target)
    print(f"DEM: dem-static girkmann --target {a.target} -> {params} (guaranteed {bound} %)")
    print(f"FEM: {Path(FEM_SCRIPT).name} {' '.join(a.fem_args)}; both with "
          f"OPENBLAS_NUM_THREADS={os.environ['OPENBLAS_NUM_THREADS']}")
    G.pipeline(**params)                       # warm-up (imports, caches) for both sides
    run_fem(a.fem_args)
    dem_t, fem_t, stages = [], [], []
    for k in range(a.pairs):
        d = G.pipeline(**params)
        f = run_fem(a.fem_args)
        fe_q = 100 * (f["Q"] - G.Q_REF) / G.Q_REF
        fe_m = 100 * (f["M"] - G.M_REF) / abs(G.M_REF)
        dem_t.append(d["time"])
        stages.append(d["times"])
        fem_t.append(f["time"])
        print(f"pair {k + 1}: DEM {d['time']:.3f} s ({d['particles']} particles, Q "
              f"{100 * d['Q_error']:+.3f} %, M {100 * d['M_error']:+.3f} %)  FEM {f['time']:.3f} s "
              f"({f['ndof']} DOFs, Q {fe_q:+.3f} %, M {fe_m:+.3f} %)  ratio DEM/FEM "
              f"{d['time'] / f['time']:.2f}", flush=True)
    md, mf = statistics.median(dem_t), statistics.median(fem_t)
    ratios = [d / f for d, f in zip(dem_t, fem_t)]
    print(f"medians: DEM {md:.3f} s, FEM {mf:.3f} s, ratio of medians {md / mf:.2f}, "
          f"median pair ratio {statistics.median(ratios):.2f}")
    print("DEM stage medians (s): " + ", ".join(
        f"{k} {statistics.median(t[k] for t in stages):.3f}" for k in stages[0]))
    return 0


if __name__ == "__main__":
    sys.exit(main())

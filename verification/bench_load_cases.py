"""Load cases on one stiffness: the cost of ``solve(..., reuse=first)`` against fresh solves.

    python3 -m verification.bench_load_cases [--n 1e5] [--solver amg] [--cases 4]

Scene: the plane-strain 2 x 1 hexagonal block of :mod:`verification.bench_stages` (nu = 0.3,
bottom wall u = 0), with ``--cases`` load cases on the top face: tractions (tx, -1 MPa) with
tx = 0, 0.5, -0.5, 1 ... MPa. Each case is solved fresh (assembly, AMG hierarchy or SuperLU
factors, iterations) and with ``reuse`` of the first case's solution (iterations only); the
two answers are compared. Prints CPU seconds (time.process_time) per case and the ratio.
"""

from __future__ import annotations

import argparse
import time

import numpy as np


def problems(n: int, cases: int):
    from dem_static.scene.run import build_problem
    from dem_static import Problem
    from verification.bench_stages import scene_dict
    base, _ = build_problem(scene_dict(n, 0.3, "amg"))
    model = base.model
    out = []
    for k in range(cases):
        p = Problem(model)
        p.prescribe("bottom", (0.0, 0.0))
        tx = 0.5e6 * ((k + 1) // 2) * (-1) ** (k + 1) if k else 0.0
        p.traction("top", (tx, -1.0e6))
        out.append(p)
    return out


def main(argv=None):
    from dem_static import solve
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", default="1e5")
    ap.add_argument("--solver", default="amg")
    ap.add_argument("--cases", type=int, default=4)
    args = ap.parse_args(argv)
    cases = problems(int(float(args.n)), args.cases)
    print(f"{cases[0].model.n_particles} particles, solver {args.solver}")
    print("case | fresh CPU s (assemble + setup + iterate) | reuse CPU s | ratio | its | "
          "max |u_reuse - u_fresh| / max |u|")
    first = None
    for k, p in enumerate(cases):
        c0 = time.process_time()
        fresh = solve(p, args.solver)
        c_fresh = time.process_time() - c0
        if first is None:
            first = fresh
            print(f"{k} | {c_fresh:.2f} | (first) | | {fresh.info['iterations']} |", flush=True)
            continue
        c0 = time.process_time()
        again = solve(p, args.solver, reuse=first)
        c_reuse = time.process_time() - c0
        err = np.abs(again.vector - fresh.vector).max() / np.abs(fresh.vector).max()
        assert again.info["setup_reused"]
        print(f"{k} | {c_fresh:.2f} | {c_reuse:.2f} | {c_fresh / c_reuse:.1f} | "
              f"{again.info['iterations']} | {err:.1e}", flush=True)
        fresh.release()


if __name__ == "__main__":
    main()

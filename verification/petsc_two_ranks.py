"""A two-rank PETSc solve against the direct solver:
``mpiexec --allow-run-as-root --oversubscribe -n 2 python3 -m verification.petsc_two_ranks``."""

from __future__ import annotations

import numpy as np

from dem_static.solvers.petsc import METHODS, petsc, run


def main(argv=None):
    """``mpiexec -n P python3 -m verification.petsc_two_ranks [--h H] [--method M]``: a random
    Lloyd block (left held, traction on the right) built on rank 0, solved on P ranks and
    compared with the direct solver; prints one line on rank 0."""
    import argparse
    from types import SimpleNamespace

    from dem_static import Material, Problem, build_model, solve
    from dem_static.gallery.lattices import block
    from dem_static.solvers import near_nullspace

    ap = argparse.ArgumentParser(description=main.__doc__.split("\n")[0])
    ap.add_argument("--h", type=float, default=0.02)
    ap.add_argument("--method", choices=METHODS, default="gamg")
    ap.add_argument("--petsc-options", default=None)
    args = ap.parse_args(argv)
    from verification.common import require
    require("petsc4py", "mpi4py", study="petsc_two_ranks")
    PETSc = petsc()
    system = ref = None
    if PETSc.COMM_WORLD.getRank() == 0:
        p = Problem(build_model(block("random", h=args.h), Material(1.0, 0.3)))
        p.prescribe("left", (0.0, 0.0))
        p.traction("right", (1e-3, 0.0))
        K, b, free, _ = p.assemble().free_system()
        system = SimpleNamespace(K=K[free][:, free].tocsr(), b=b[free], free=free,
                                 nullspace=near_nullspace(p.model)[free], block_size=3)
        ref = solve(p, solver="direct").vector[free]
    x, info = run(system, method=args.method, petsc_options=args.petsc_options)
    if PETSc.COMM_WORLD.getRank() == 0:
        err = np.linalg.norm(x - ref) / np.linalg.norm(ref)
        print(f"{args.method} on {info['ranks']} rank(s): {len(x)} DOFs, {info['iterations']} "
              f"iterations, relative residual {info['relative_residual']:.2e} "
              f"({info['converged']}), setup {info['setup_time']:.2f} s, solve "
              f"{info['solve_time']:.2f} s, relative difference to direct {err:.1e}")


if __name__ == "__main__":
    main()

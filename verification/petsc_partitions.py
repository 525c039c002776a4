"""Communication volume of the three partitions of the PETSc backend, for P = 2, 4, 8 parts.

    python3 -m verification.petsc_partitions [--write]   # --write: results/petsc_partitions.md

For each model (2D random Lloyd block, 2D hex block, 3D random box, consistent law) and each
partition of :func:`dem_static.solvers.partition.partition` ("tiles": contiguous ranges of
the tessellation's own particle order; "graph": PT-Scotch through PETSc on the link graph;
"bisection": recursive coordinate bisection of the seeds), the off-rank particles in the
columns of each rank's rows of K (:func:`~dem_static.solvers.partition.ghosts`: what a
distributed matrix-vector product receives, 3 or 6 DOFs each), summed over the ranks and
the largest rank's, and the part sizes. No MPI needed: the parts are counted on one process.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

OUT = Path(__file__).resolve().parent / "results" / "petsc_partitions.md"


def models():
    from dem_static import Material, build_model
    from dem_static.assembly import assemble_stiffness
    from dem_static.gallery.lattices import block
    from dem_static.solid import build_model3d
    from dem_static.solid.assembly import assemble_stiffness as assemble3d
    from meshing.solid import Random, box

    for name, kind, h in (("2D random Lloyd block", "random", 0.005),
                          ("2D hex block", "hex", 0.004)):
        m = build_model(block(kind, h=h), Material(1.0, 0.3))
        yield name, m, assemble_stiffness(m)[0], 3
    m = build_model3d(box((0, 0, 0), (1, 1, 1), Random(0.04, seed=0)), Material(1.0, 0.3))
    yield "3D random box", m, assemble3d(m)[0], 6


def main(write=False):
    from dem_static.solvers.partition import PARTITIONS, ghosts, partition
    from verification.common import require, save
    require("petsc4py", study="petsc_partitions", what=" (the 'graph' partition)")

    lines = ["# Partitions: off-rank particles per matrix-vector product", "",
             "`python3 -m verification.petsc_partitions`. Ghosts: the off-rank particles in "
             "the columns of a rank's rows of K (the 2-ring of its boundary: the volumetric "
             "term couples neighbours of neighbours), summed over the ranks / the largest "
             "rank's; parts: the smallest and largest part.", "",
             "| model | particles | P | partition | ghosts (sum) | ghosts (max rank) | parts |",
             "| --- | ---: | ---: | --- | ---: | ---: | --- |"]
    for name, m, K, bs in models():
        links = np.stack([m.link_i, m.link_j], 1)
        for P in (2, 4, 8):
            for how in PARTITIONS:
                lay = partition(m.n_particles, links, P, how, m.x)
                g = ghosts(K, lay, bs)
                lines.append(f"| {name} | {m.n_particles} | {P} | {how} | {g.sum()} | "
                             f"{g.max()} | {lay.counts.min()}-{lay.counts.max()} |")
                print(lines[-1], flush=True)
    save(OUT, "\n".join(lines) + "\n", write)


if __name__ == "__main__":
    from verification.common import parser
    main(parser(__doc__, write="verification/results/petsc_partitions.md").parse_args().write)

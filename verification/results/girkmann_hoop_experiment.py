"""Scratch experiment (NOT a change of dem_static): the hoop law integrated over each cell.

    python3 verification/results/girkmann_hoop_experiment.py [--quick]

dem_static's hoop term (FORMULATION.md 4, paper eq. 20) is W_i = 1/2 (2 mu) V_i (u_r,i / r_i)^2,
V_i = A_i r_i: the hoop strain of the seed times the cell's volume. A particle moves rigidly,
u(x) = u_i + theta_i k x (x - x_i), so its hoop strain inside the cell is
eps_theta(x) = (u_r,i - theta_i (z - z_i)) / r. Integrating that energy over the cell,

    W_i = mu int_cell (u_r,i - theta_i (z - z_i))^2 / r dA
        ~ (mu / r_i) [ A_i (u_r,i - theta_i d_i)^2 + J_i theta_i^2 ],

with d_i = zbar_i - z_i (centroid offset) and J_i = int (z - zbar_i)^2 dA (the cell's own
second moment), adds what the seed value misses: the hoop strain at the centroid instead of
the seed, and the cell's own inertia in the ring's torsional stiffness. For u_r = a r, theta = 0
it is the present law (patch tests unchanged). Here it is integrated with 1/r exactly (interior
3-point rule per fan triangle), nu = 0 only. This script monkeypatches
``dem_static.assembly.energy_terms`` in its own process and prints Q, M for a few meshes
with the present law and the integrated one ("own" = centroid + J_i, "centroid" = without J_i).
"""

from __future__ import annotations

import sys

import numpy as np

import dem_static.assembly as asm
from dem_static import operators as op
import verification.girkmann as GK

ORIGINAL_TERMS = asm.energy_terms
ORIGINAL_BUILD = GK.build


def cell_moments(tess):
    """m_k = int (z - z_i)^k / r dA, k = 0, 1, 2, per cell."""
    off, v, x = tess.cell_offsets, tess.cell_vertices, tess.seeds
    n = len(off) - 1
    counts = np.diff(off)
    cell = np.repeat(np.arange(n), counts)
    local = np.arange(len(v)) - off[cell]
    k = np.flatnonzero((local >= 1) & (local <= counts[cell] - 2))
    c = cell[k]
    v0, v1, v2 = v[off[c]], v[k], v[k + 1]
    area = 0.5 * ((v1[:, 0] - v0[:, 0]) * (v2[:, 1] - v0[:, 1])
                  - (v2[:, 0] - v0[:, 0]) * (v1[:, 1] - v0[:, 1]))
    m = np.zeros((3, n))
    for a, b, d in ((v0, v1, v2), (v1, v2, v0), (v2, v0, v1)):
        q = (4 * a + b + d) / 6.0
        s = q[:, 1] - x[c, 1]
        w = area / 3 / q[:, 0]
        for p in range(3):
            m[p] += np.bincount(c, w * s ** p, n)
    return m


def integrated_terms(model, walls):
    N = model.n_particles
    terms = [(op.relative_displacement(model), np.repeat(model.k_spring, 2), 0.0)]
    if model.beta > 0:
        terms.append((op.rotation_jump(model), model.k_flex, 0.0))
    terms.append(asm.wall_spring_terms(model, walls))
    assert model.axisymmetric and not np.any(model.lam != 0), "nu = 0 only"
    m0, m1, m2 = model._hoop_moments
    p = np.arange(N)
    B1 = op.coo(np.r_[p, p], np.r_[3 * p, 3 * p + 2], np.r_[np.ones(N), -m1 / m0], (N, 3 * N))
    terms.append((B1, 2.0 * model.mu * m0, 0.0))
    if model._own_inertia:
        B2 = op.coo(p, 3 * p + 2, np.ones(N), (N, 3 * N))
        terms.append((B2, 2.0 * model.mu * np.maximum(m2 - m1 ** 2 / m0, 0.0), 0.0))
    return terms


def install(mode):
    """mode: "present" (dem_static as is), "centroid" or "own"."""
    if mode == "present":
        asm.energy_terms, GK.build = ORIGINAL_TERMS, ORIGINAL_BUILD
        return

    def build(*a, **k):
        problem, info = ORIGINAL_BUILD(*a, **k)
        problem.model._hoop_moments = cell_moments(info["tess"])
        problem.model._own_inertia = mode == "own"
        return problem, info
    GK.build = build
    asm.energy_terms = integrated_terms


CASES = [
    ("uniform 0.01 (hex ring 0.01)", dict(size=0.01)),
    ("uniform 0.005 (hex ring 0.005)", dict(size=0.005)),
    ("default graded 0.0035 -> 0.05, hex ring 0.005", dict()),
    ("graded 0.005, steep shell slope 0.15, hex ring 0.005", dict(junction_size=0.005,
                                                                  shell_rate=0.15)),
    ("graded 0.005, steep slope 0.15, random ring 0.005 -> 0.02",
     dict(junction_size=0.005, shell_rate=0.15, ring="random", ring_far=0.02)),
    ("graded 0.005, slope 0.15, random ring 0.005 -> 0.04, no Lloyd",
     dict(junction_size=0.005, shell_rate=0.15, ring="random", ring_far=0.04, ring_lloyd=0)),
    ("uniform 0.0035 (hex ring 0.0035)", dict(size=0.0035)),
]


def main(argv):
    cases = CASES[:3] if "--quick" in argv else CASES
    print("| mesh | hoop law | particles | Q | dQ % | M | dM % | t (s) |")
    print("|---|---|---|---|---|---|---|---|")
    for label, kw in cases:
        for mode in ("present", "centroid", "own"):
            install(mode)
            r = GK.run(**kw)
            print(f"| {label} | {mode} | {r['particles']} | {r['Q']:.3f} | "
                  f"{100 * r['Q_error']:+.4f} | {r['M']:.4f} | {100 * r['M_error']:+.4f} | "
                  f"{r['times']['total']:.1f} |", flush=True)
    install("present")


if __name__ == "__main__":
    main(sys.argv[1:])

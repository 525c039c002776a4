"""The 3D rigid-body modes (3 translations, 3 rotations per connected component): those the
walls and point constraints leave free (:mod:`dem_static.constraints` calls these for 3D
models; the rigid part of a solution, for 2D and 3D, is :mod:`dem_static.rigid`).

The links give a rigid motion exactly zero energy, so a mode is free iff the walls and point
constraints give it none: the 6x6 block R^T (K_walls + P) R of each component (P a penalty
on the fixed DOFs) is compared with the mode Gram matrix (theta measured as a length h
theta), vectorised over the components."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from dem_static.laws.solid import wall_energy
from dem_static.laws.solid_operators import NDOF, rigid_modes_3d
from dem_static.rigid import components, inertia

_REL_TOL = 1e-12
_ABS_TOL = 1e-14


def rigid_modes(model, centre=None):
    """The six rigid modes (6N x 6) of the whole model: u = t + w x (x - centre), theta = w
    (translations along x, y, z; rotations about x, y, z through ``centre``, default the
    mean seed)."""
    return rigid_modes_3d(model.x, model.x.mean(0) if centre is None else centre)


def mode_name_3d(t, w, centre, arm) -> str:
    """"rotation about the axis (a, b, c) through (x, y, z)" when the rotation moves the
    component (of rms radius ``arm``) more than half as much as the translation, else
    "translation along (a, b, c)" (4 significant digits)."""
    t, w = np.asarray(t, float), np.asarray(w, float)
    if np.linalg.norm(w) * arm > 0.5 * np.linalg.norm(t):
        axis = np.round(w / np.linalg.norm(w), 12) + 0.0
        p = centre + np.cross(w, t) / (w @ w)
        p = np.where(np.abs(p) < 1e-3 * arm, 0.0, p) + 0.0     # round-off off the origin
        return (f"rotation about the axis ({axis[0]:.4g}, {axis[1]:.4g}, {axis[2]:.4g}) "
                f"through ({p[0]:.4g}, {p[1]:.4g}, {p[2]:.4g})")
    d = np.round(t / np.linalg.norm(t), 12) + 0.0
    return f"translation along ({d[0]:.4g}, {d[1]:.4g}, {d[2]:.4g})"


def free_rigid_modes_3d(problem) -> list[str]:
    """Descriptions of the free rigid modes of a 3D problem (empty when it is constrained):
    "translation along (1, 0, 0)", "rotation about the axis (0, 0, 1) through (x, y, z)"."""
    m = problem.model
    N = m.n_particles
    n_comp, comp, count, centre = components(m)
    arm = m.x - centre[comp]
    h = m.cell_size
    p = np.arange(N)
    rows, cols, vals = [], [], []
    for a in range(3):                                     # six mode columns per component
        rows.append(NDOF * p + a), cols.append(6 * comp + a), vals.append(np.ones(N))
        e = np.zeros(3)
        e[a] = 1.0
        w = np.cross(e, arm)
        for b in range(3):
            rows.append(NDOF * p + b), cols.append(6 * comp + 3 + a), vals.append(w[:, b])
        rows.append(NDOF * p + 3 + a), cols.append(6 * comp + 3 + a), vals.append(np.ones(N))
    R = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                      shape=(NDOF * N, 6 * n_comp))
    B, w, _ = wall_energy(m, problem.walls())
    BR = B.tocsr() @ R
    pen_u = float(np.mean(m.k_spring)) if m.n_links else float(np.mean(m.K_s))
    pen = np.tile([pen_u] * 3 + [0.0] * 3, N)
    for k in range(3):
        pen[3 + k::6] = pen_u * h**2
    fixed = problem.fixed_dofs
    P = sp.csr_matrix((pen[fixed], (fixed, fixed)), shape=(NDOF * N, NDOF * N))
    M = (BR.T @ sp.diags(w) @ BR + R.T @ P @ R).tocoo()
    blocks = np.zeros((n_comp, 6, 6))
    np.add.at(blocks, (M.row // 6, M.row % 6, M.col % 6), M.data)
    gram = np.zeros((n_comp, 6, 6))
    gram[:, :3, :3] = count[:, None, None] * np.eye(3)
    J = inertia(comp, n_comp, arm, h)
    gram[:, 3:, 3:] = J
    Lg = np.linalg.cholesky(gram)
    Li = np.linalg.inv(Lg)
    A = Li @ blocks @ np.swapaxes(Li, 1, 2)
    lam, vec = np.linalg.eigh(A)
    free = (lam <= _REL_TOL * lam[:, -1:]) | (lam <= _ABS_TOL * pen_u)
    out = []
    for c in np.flatnonzero(free.any(axis=1)):            # only the components with a free mode
        coeff = np.swapaxes(Li[c], 0, 1) @ vec[c][:, free[c]]
        scale = np.sqrt(J[c].trace() / (3 * count[c]))
        out.extend(_describe(v, centre[c], scale) for v in coeff.T)
    return out


def _describe(v, centre, scale):
    t, w = v[:3], v[3:]
    if np.linalg.norm(w) * scale < 1e-8 * np.linalg.norm(t):
        d = np.round(t / np.linalg.norm(t), 12) + 0.0
        return f"translation along ({d[0]:.3g}, {d[1]:.3g}, {d[2]:.3g})"
    axis = np.round(w / np.linalg.norm(w), 12) + 0.0
    p = centre + np.cross(w, t) / (w @ w)
    return (f"rotation about the axis ({axis[0]:.3g}, {axis[1]:.3g}, {axis[2]:.3g}) through "
            f"({p[0]:.6g}, {p[1]:.6g}, {p[2]:.6g})")

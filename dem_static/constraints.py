"""Detection of the rigid-body modes that the boundary conditions leave free.

The links give exactly zero energy to a rigid motion (FORMULATION.md, patch tests), so a
component is free in a rigid mode iff the walls and point constraints give it none. The
energy of each component's rigid modes is the small block Rᵀ (K_walls + P) R (P a penalty
on the fixed DOFs), vectorised over the connected components.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from .laws import wall_term
from .errors import UnconstrainedModelError

_REL_TOL = 1e-12    # eigenvalue / largest eigenvalue of the block: round-off of an exact zero
_ABS_TOL = 1e-14    # eigenvalue / penalty: a component without any constraint


def free_rigid_modes(problem) -> list[str]:
    """Descriptions of the free rigid modes, e.g. ``["translation along y", "rotation about
    (0.5, 0.5)"]``; empty when the problem is constrained."""
    m = problem.model
    N = m.n_particles
    adjacency = sp.coo_matrix((np.ones(m.n_links), (m.link_i, m.link_j)), shape=(N, N))
    n_comp, comp = connected_components(adjacency, directed=False)
    count = np.bincount(comp, minlength=n_comp)
    centre = np.stack([np.bincount(comp, m.x[:, k], n_comp) for k in (0, 1)], 1) / count[:, None]
    h = m.cell_size
    arm = m.x - centre[comp]
    p = np.arange(N)
    if m.axisymmetric:                  # the translation along z is the only rigid mode
        rows, cols, vals, n_modes = 3 * p + 1, comp, np.ones(N), 1
        gram = count[:, None].astype(float)
    else:
        rows = np.concatenate([3 * p, 3 * p + 1, 3 * p, 3 * p + 1, 3 * p + 2])
        cols = np.concatenate([3 * comp, 3 * comp + 1, 3 * comp + 2, 3 * comp + 2, 3 * comp + 2])
        vals = np.concatenate([np.ones(N), np.ones(N), -arm[:, 1], arm[:, 0], np.ones(N)])
        n_modes = 3
        # Gram matrix with theta measured as a length h_i theta: diagonal (centred arms)
        gram = np.stack([count, count, np.bincount(comp, np.sum(arm**2, 1) + h**2, n_comp)], 1)
    R = sp.csr_matrix((vals, (rows, cols)), shape=(3 * N, n_modes * n_comp))
    walls = wall_term(m, problem.walls())
    B, w = walls.B, walls.w
    BR = B.tocsr() @ R
    penalty_u = float(np.mean(m.k_spring)) if m.n_links else float(np.mean(m.K_s))
    pen = np.tile([penalty_u, penalty_u, 0.0], N)
    pen[2::3] = penalty_u * h**2
    fixed = problem.fixed_dofs
    P = sp.csr_matrix((pen[fixed], (fixed, fixed)), shape=(3 * N, 3 * N))
    M = (BR.T @ sp.diags(w) @ BR + R.T @ P @ R).tocoo()
    blocks = np.zeros((n_comp, n_modes, n_modes))
    np.add.at(blocks, (M.row // n_modes, M.row % n_modes, M.col % n_modes), M.data)
    scale = np.sqrt(gram)
    blocks /= scale[:, :, None] * scale[:, None, :]
    eigval, eigvec = np.linalg.eigh(blocks)
    top = eigval[:, -1:]
    free = (eigval <= _REL_TOL * top) | (eigval <= _ABS_TOL * penalty_u)
    out = []
    for c in np.flatnonzero(free.any(axis=1)):       # only components with free modes
        coeff = eigvec[c][:, free[c]] / scale[c][:, None]
        out.extend(_describe(coeff, centre[c], m.axisymmetric, np.sqrt(gram[c, -1] / count[c])))
    return out


def check_constrained(problem) -> None:
    """Raise :class:`UnconstrainedModelError` naming the free rigid modes, if any."""
    modes = free_rigid_modes(problem)
    if modes:
        raise UnconstrainedModelError(
            "the boundary conditions leave free rigid modes: " + "; ".join(modes)
            + " (add walls, rollers or point constraints with Problem.fix)")


def _describe(coeff, centre, axisymmetric, length) -> list[str]:
    """Names of the modes spanned by the columns of ``coeff`` (coefficients of Tx, Ty, R)."""
    if axisymmetric:
        return ["translation along z"]
    k = coeff.shape[1]
    rotating = np.abs(coeff[2]) * length > 1e-8 * np.hypot(coeff[0], coeff[1])
    if k == 3:
        return ["translation along x", "translation along y",
                f"rotation about ({centre[0]:.6g}, {centre[1]:.6g})"]
    if not rotating.any():
        return [_translation(v) for v in coeff[:2].T]
    if k == 1:
        return [_rotation(coeff[:, 0], centre)]
    v = coeff[:, np.argmax(np.abs(coeff[2]))]
    shift = coeff[:2] @ np.array([coeff[2, 1], -coeff[2, 0]])     # the c = 0 combination
    return [_translation(shift), _rotation(v, centre)]


def _translation(d) -> str:
    d = d / np.hypot(*d)
    if abs(d[1]) < 1e-8:
        return "translation along x"
    if abs(d[0]) < 1e-8:
        return "translation along y"
    return f"translation along ({d[0]:.6g}, {d[1]:.6g})"


def _rotation(v, centre) -> str:
    # a Tx + b Ty + c k x (x - centre) = c k x (x - p) with p = centre + (-b, a)/c
    p = centre + np.array([-v[1], v[0]]) / v[2]
    return f"rotation about ({p[0]:.6g}, {p[1]:.6g})"

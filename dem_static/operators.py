"""Sparse kinematic operators of the DEM (COO or CSR, vectorised over links, faces, particles).

Each operator maps the 3N DOF vector u (DOF 3i+k: u_x, u_y, theta of particle i) to a
kinematic quantity of docs/formulation.md. Only geometry goes in here; the laws (weights) are in
:mod:`dem_static.laws`.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from meshing.ragged import cross
from meshing.ragged import rows as take_rows

SKIP_TAU = 1e-12          # |tau| / D below which a face's tangential offset is round-off
                          # (the seed law's e_i here, the consistent laws' corrections)


def index_dtype(n) -> type:
    """int32 when indices below ``n`` fit in it, else int64 (sparse index arrays)."""
    return np.int32 if n < np.iinfo(np.int32).max else np.int64


def coo(rows, cols, vals, shape) -> sp.coo_matrix:
    """A COO matrix from ragged triplet arrays (duplicates are summed on conversion)."""
    return sp.coo_matrix((np.ravel(vals), (np.ravel(rows), np.ravel(cols))), shape=shape)


def combine_rows(phi, ptr, target, scale, n_rows) -> sp.csr_matrix:
    """D phi (n_rows x n CSR, each column at most once per row, zeros of phi left out), with
    D^T given in CSR by (ptr, target, scale): phi's row q is added, times scale[k], to the
    rows target[k] for k in ptr[q]:ptr[q+1]. One sparse product sums the repeated columns
    of a row (a particle met through each of its links) without a sort."""
    phi = phi.tocsr()
    phi.eliminate_zeros()
    DT = sp.csr_matrix((scale, target, ptr), (phi.shape[0], n_rows))
    return DT.T.tocsr() @ phi


def uniform_rows(vals, cols, n_cols) -> sp.csr_matrix:
    """CSR matrix of the rows vals[q], cols[q] (arrays (M, k): k entries in every row)."""
    M, k = vals.shape
    return sp.csr_matrix((vals.ravel(), cols.ravel(), np.arange(0, M * k + 1, k)),
                         (M, n_cols))


def raw_volumetric_strain(model, wall_faces, hoop=False) -> sp.csr_matrix:
    """B_e (N x 3N CSR): the linear part of e_i (docs/formulation.md 3, eq. 13 without g_i).

    e_i = (1/V_i) [sum_links 1/2 S_f n_f.Delta_f  -  sum_walls S_f n_f.u_c]; the constant
    wall part S_f n_f.g is added by the assembly. ``n_f.Delta_f`` is the same seen from i or j:
    n.(u_j - u_i) - tau_f (theta_j - theta_i), tau_f = (c_f - m_f).t the tangential offset of
    the face centroid from the mid-point of the seeds (t = k x n; the arms c_f - x_i and
    c_f - x_j differ from c_f - m_f by multiples of n). An offset below
    :data:`SKIP_TAU` D_f is round-off (a lattice's face centred on its link) and taken as 0,
    so that e_i has no rotation entries there and K keeps the lattice's sparsity (the
    consistent law skips the same offsets).
    ``hoop``: plus epsilon^theta_i (:func:`hoop_strain`), e_i + eps^theta_i.
    """
    N, i, j, n = model.n_particles, model.link_i, model.link_j, model.n
    L = len(i)
    cell = model.face_cell[wall_faces]
    F = len(cell)
    half = 0.5 * model.S
    xi, xj = take_rows(model.x, i), take_rows(model.x, j)
    tau = cross(n, model.c - 0.5 * (xi + xj))                    # (c - m).t, t = k x n
    tau[np.abs(tau) < SKIP_TAU * model.D] = 0.0
    idx = index_dtype(3 * N)
    # phi: the link rows (6 slots: j's DOFs, then i's) and the wall rows (3), in one array
    data, cols = np.empty(6 * L + 3 * F), np.empty(6 * L + 3 * F, idx)
    link, link_cols = data[:6 * L].reshape(L, 6), cols[:6 * L].reshape(L, 6)
    link[:, 0], link[:, 1], link[:, 2] = half * n[:, 0], half * n[:, 1], -half * tau
    np.negative(link[:, :3], out=link[:, 3:])
    link_cols[:, :3] = 3 * j.astype(idx)[:, None] + np.arange(3, dtype=idx)
    link_cols[:, 3:] = 3 * i.astype(idx)[:, None] + np.arange(3, dtype=idx)
    data[6 * L:].reshape(F, 3)[:] = -model.face_S[wall_faces, None] * normal_row(
        take_rows(model.face_c, wall_faces) - take_rows(model.x, cell),
        take_rows(model.face_n, wall_faces))
    cols[6 * L:].reshape(F, 3)[:] = 3 * cell.astype(idx)[:, None] + np.arange(3, dtype=idx)
    phi = sp.csr_matrix((data, cols, np.r_[np.arange(0, 6 * L, 6, dtype=idx),
                                           np.arange(6 * L, 6 * L + 3 * F + 1, 3, dtype=idx)]),
                        shape=(L + F, 3 * N))
    inv_v = 1.0 / model.V
    target = [np.stack([i, j], 1).ravel(), cell]
    scale = [np.stack([inv_v[i], inv_v[j]], 1).ravel(), inv_v[cell]]
    ptr = [np.arange(0, 2 * L + 1, 2), 2 * L + 1 + np.arange(F)]
    if hoop:
        p = np.arange(N)
        phi = sp.vstack([phi, hoop_strain(model).tocsr()], format="csr")
        target.append(p)
        scale.append(np.ones(N))
        ptr.append(2 * L + F + 1 + p)
    return combine_rows(phi, np.concatenate(ptr), np.concatenate(target),
                        np.concatenate(scale), N)


def normal_row(arm, normal) -> np.ndarray:
    """(M, 3) coefficients of normal . (u_i + theta_i k x arm) on (u_x, u_y, theta)."""
    return np.stack([normal[:, 0], normal[:, 1], cross(arm, normal)], axis=1)


def hoop_strain(model) -> sp.coo_matrix:
    """B_hoop (N x 3N): epsilon^theta_i = (u_{r,i} - d_i theta_i) / r_i (docs/formulation.md 4;
    d_i = 0 with the paper's seed law, the centroid offset with the "cell" law)."""
    N = model.n_particles
    p = np.arange(N)
    return coo(np.r_[p, p], np.r_[3 * p, 3 * p + 2],
               np.r_[1.0 / model.r, -model.hoop_d / model.r], (N, 3 * N))

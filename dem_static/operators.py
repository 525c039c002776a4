"""Sparse kinematic operators of the DEM (COO, vectorised over links, faces and particles).

Each operator maps the 3N DOF vector u (DOF 3i+k: u_x, u_y, theta of particle i) to a
kinematic quantity of FORMULATION.md. Only geometry goes in here; the laws (weights) are in
:mod:`dem_static.laws`.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from meshing.ragged import cross


def coo(rows, cols, vals, shape) -> sp.coo_matrix:
    """A COO matrix from ragged triplet arrays (duplicates are summed on conversion)."""
    return sp.coo_matrix((np.ravel(vals), (np.ravel(rows), np.ravel(cols))), shape=shape)


def coo_sum(*mats) -> sp.coo_matrix:
    """Sum of COO matrices of one shape, as one COO matrix (entries concatenated)."""
    return coo(np.concatenate([m.row for m in mats]), np.concatenate([m.col for m in mats]),
               np.concatenate([m.data for m in mats]), mats[0].shape)


def point_displacement(n_particles, cell, arm) -> sp.coo_matrix:
    """Rigid-body displacement u_i + theta_i k x arm of the points x_i + arm, (2M x 3N).

    Row 2m is the x component, row 2m+1 the y component (FORMULATION.md, "Relative
    displacement": theta k x a = theta (-a_y, a_x)).
    """
    m = np.arange(len(cell))
    one = np.ones(len(cell))
    rows = np.stack([2 * m, 2 * m, 2 * m + 1, 2 * m + 1], axis=1)
    cols = np.stack([3 * cell, 3 * cell + 2, 3 * cell + 1, 3 * cell + 2], axis=1)
    vals = np.stack([one, -arm[:, 1], one, arm[:, 0]], axis=1)
    return coo(rows, cols, vals, (2 * len(cell), 3 * n_particles))


def normal_displacement(n_particles, cell, arm, normal) -> sp.coo_matrix:
    """normal . (u_i + theta_i k x arm), (M x 3N)."""
    m = np.arange(len(cell))
    rows = np.repeat(m[:, None], 3, axis=1)
    cols = np.stack([3 * cell, 3 * cell + 1, 3 * cell + 2], axis=1)
    vals = np.stack([normal[:, 0], normal[:, 1], cross(arm, normal)], axis=1)
    return coo(rows, cols, vals, (len(cell), 3 * n_particles))


def relative_displacement(model) -> sp.coo_matrix:
    """B_delta (2L x 3N): Delta_f = u_j + theta_j k x (c-x_j) - u_i - theta_i k x (c-x_i)."""
    N, i, j = model.n_particles, model.link_i, model.link_j
    bj = point_displacement(N, j, model.c - model.x[j])
    bi = point_displacement(N, i, model.c - model.x[i])
    return coo_sum(bj, coo(bi.row, bi.col, -bi.data, bi.shape))


def rotation_jump(model) -> sp.coo_matrix:
    """B_flex (L x 3N): theta_j - theta_i (FORMULATION.md 2, flexion)."""
    f = np.arange(model.n_links)
    return coo(np.stack([f, f], 1), np.stack([3 * model.link_j + 2, 3 * model.link_i + 2], 1),
               np.stack([np.ones(len(f)), -np.ones(len(f))], 1),
               (model.n_links, 3 * model.n_particles))


def raw_volumetric_strain(model, wall_faces) -> sp.coo_matrix:
    """B_e (N x 3N): the linear part of e_i (FORMULATION.md 3, eq. 13 without g_i).

    e_i = (1/V_i) [sum_links 1/2 S_f n_f.Delta_f  -  sum_walls S_f n_f.u_c]; the constant
    wall part S_f n_f.g is added by the assembly. ``n_f.Delta_f`` is the same seen from i or j.
    """
    N, i, j, n = model.n_particles, model.link_i, model.link_j, model.n
    nj = normal_displacement(N, j, model.c - model.x[j], n)
    ni = normal_displacement(N, i, model.c - model.x[i], n)
    f = np.concatenate([nj.row, ni.row])                 # link of each entry of n_f.Delta_f
    cols = np.concatenate([nj.col, ni.col])
    vals = 0.5 * model.S[f] * np.concatenate([nj.data, -ni.data])
    parts = [coo(owner[f], cols, vals / model.V[owner[f]], (N, 3 * N)) for owner in (i, j)]
    cell = model.face_cell[wall_faces]
    nw = normal_displacement(N, cell, model.face_c[wall_faces] - model.x[cell],
                             model.face_n[wall_faces])
    w = (model.face_S[wall_faces] / model.V[cell])[nw.row]
    parts.append(coo(cell[nw.row], nw.col, -w * nw.data, (N, 3 * N)))
    return coo_sum(*parts)


def hoop_strain(model) -> sp.coo_matrix:
    """B_hoop (N x 3N): epsilon^theta_i = (u_{r,i} - d_i theta_i) / r_i (FORMULATION.md 4;
    d_i = 0 with the paper's seed law, the centroid offset with the "cell" law)."""
    N = model.n_particles
    p = np.arange(N)
    return coo(np.r_[p, p], np.r_[3 * p, 3 * p + 2],
               np.r_[1.0 / model.r, -model.hoop_d / model.r], (N, 3 * N))


def hoop_combination(model, ratio) -> sp.coo_matrix:
    """(N x 3N): u_r,i - ratio_i theta_i, the first square of the hoop energy (laws.hoop_weights)."""
    N = model.n_particles
    p = np.arange(N)
    return coo(np.r_[p, p], np.r_[3 * p, 3 * p + 2], np.r_[np.ones(N), -ratio], (N, 3 * N))


def particle_rotation(model) -> sp.coo_matrix:
    """(N x 3N): theta_i."""
    N = model.n_particles
    p = np.arange(N)
    return coo(p, 3 * p + 2, np.ones(N), (N, 3 * N))

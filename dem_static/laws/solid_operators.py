"""Sparse kinematic operators of the 3D DEM (COO, vectorised). They map the 6N DOF vector
(u_x, u_y, u_z, theta_x, theta_y, theta_z per particle) to the kinematic quantities of
docs/formulation-3d.md; the laws (weights) are in :mod:`dem_static.laws.solid`. Pure
geometry on any object with the model's arrays (x, link_i, link_j, c, n, S, V, face_*)."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

NDOF = 6                    # u_x, u_y, u_z, theta_x, theta_y, theta_z per particle


def coo(rows, cols, vals, shape):
    return sp.coo_matrix((np.ravel(vals), (np.ravel(rows), np.ravel(cols))), shape=shape)


def coo_sum(*mats):
    return coo(np.concatenate([m.row for m in mats]), np.concatenate([m.col for m in mats]),
               np.concatenate([m.data for m in mats]), mats[0].shape)


def negate(m):
    return coo(m.row, m.col, -m.data, m.shape)


def point_displacement(n_particles, cell, arm):
    """u_p + theta_p x arm at the points x_p + arm, (3M x 6N); row 3m+a is component a.

    theta x a = (ty az - tz ay, tz ax - tx az, tx ay - ty ax)."""
    M = len(cell)
    m = np.arange(M)
    b = NDOF * np.asarray(cell)
    one = np.ones(M)
    ax, ay, az = arm[:, 0], arm[:, 1], arm[:, 2]
    rows = np.stack([3 * m] * 3 + [3 * m + 1] * 3 + [3 * m + 2] * 3, 1)
    cols = np.stack([b, b + 4, b + 5, b + 1, b + 5, b + 3, b + 2, b + 3, b + 4], 1)
    vals = np.stack([one, az, -ay, one, ax, -az, one, ay, -ax], 1)
    return coo(rows, cols, vals, (3 * M, NDOF * n_particles))


def normal_displacement(n_particles, cell, arm, normal):
    """normal . (u_p + theta_p x arm) = n.u + theta.(arm x n), (M x 6N)."""
    M = len(cell)
    b = NDOF * np.asarray(cell)
    rows = np.repeat(np.arange(M)[:, None], 6, 1)
    cols = b[:, None] + np.arange(6)[None]
    vals = np.concatenate([normal, np.cross(arm, normal)], 1)
    return coo(rows, cols, vals, (M, NDOF * n_particles))


def relative_displacement(model):
    """B_delta (3L x 6N): Delta = u_j + theta_j x (c - x_j) - u_i - theta_i x (c - x_i)."""
    N, i, j = model.n_particles, model.link_i, model.link_j
    return coo_sum(point_displacement(N, j, model.c - model.x[j]),
                   negate(point_displacement(N, i, model.c - model.x[i])))


def rotation_jump(model):
    """B_theta (3L x 6N): theta_j - theta_i."""
    L = model.n_links
    f = np.arange(L)
    rows = np.concatenate([3 * f + k for k in range(3)] * 2)
    cols = np.concatenate([NDOF * model.link_j + 3 + k for k in range(3)]
                          + [NDOF * model.link_i + 3 + k for k in range(3)])
    vals = np.r_[np.ones(3 * L), -np.ones(3 * L)]
    return coo(rows, cols, vals, (3 * L, NDOF * model.n_particles))


def raw_volumetric_strain(model, wall_faces):
    """B_e (N x 6N), the linear part of e_i = (1/V_i)[sum_links 1/2 S n.Delta
    - sum_walls S n.u_c] (eq. 13 without g_i; the constant S n.g goes to the assembly)."""
    N, i, j, n = model.n_particles, model.link_i, model.link_j, model.n
    nj = normal_displacement(N, j, model.c - model.x[j], n)
    ni = normal_displacement(N, i, model.c - model.x[i], n)
    f = np.concatenate([nj.row, ni.row])
    cols = np.concatenate([nj.col, ni.col])
    vals = 0.5 * model.S[f] * np.concatenate([nj.data, -ni.data])
    parts = [coo(owner[f], cols, vals / model.V[owner[f]], (N, NDOF * N)) for owner in (i, j)]
    wall_faces = np.asarray(wall_faces, np.int64)
    cell = model.face_cell[wall_faces]
    nw = normal_displacement(N, cell, model.face_c[wall_faces] - model.x[cell],
                             model.face_n[wall_faces])
    w = (model.face_S[wall_faces] / model.V[cell])[nw.row]
    parts.append(coo(cell[nw.row], nw.col, -w * nw.data, (N, NDOF * N)))
    return coo_sum(*parts)


def block_diagonal(blocks):
    """Sparse block-diagonal matrix of (L, 3, 3) blocks."""
    L = len(blocks)
    base = 3 * np.arange(L)
    r = base[:, None, None] + np.arange(3)[None, :, None] + 0 * np.arange(3)[None, None, :]
    c = base[:, None, None] + 0 * np.arange(3)[None, :, None] + np.arange(3)[None, None, :]
    return coo(r, c, blocks, (3 * L, 3 * L))


def rigid_modes_3d(x, centre, length=1.0) -> np.ndarray:
    """The six rigid modes (6N x 6) at the points ``x`` (N, 3): translations along x, y, z and
    rotations by 1/length rad about the axes through ``centre`` (u = w x (x - centre),
    theta = w), in the DOFs (u_x, u_y, u_z, theta_x, theta_y, theta_z)."""
    arm = np.asarray(x, float) - centre
    N = len(arm)
    R = np.zeros((N, 6, 6))
    eye = np.eye(3)
    R[:, :3, :3] = eye
    for a in range(3):
        R[:, :3, 3 + a] = np.cross(eye[a], arm) / length
        R[:, 3 + a, 3 + a] = 1.0 / length
    return R.reshape(6 * N, 6)

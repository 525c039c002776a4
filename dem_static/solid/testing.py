"""Helpers for the 3D patch tests: affine fields and the particles where the volumetric sum
of eq. 13 is not exact for them (docs/formulation-3d.md, "Patch tests")."""

from __future__ import annotations

import numpy as np


def axial(G):
    """theta of the skew part W = (G - G^T)/2 of G: W v = theta x v."""
    G = np.asarray(G, float)
    W = 0.5 * (G - G.T)
    return np.array([W[2, 1], W[0, 2], W[1, 0]])


def affine_field(model, G):
    """u_i = G x_i, theta_i = axial(G) (a uniform strain plus a rotation)."""
    return model.x @ np.asarray(G, float).T, np.tile(axial(G), (model.n_particles, 1))


def volumetric_defect(model):
    """|| sum_f S_f t_f (x) n_f || / V_i per particle, t_f = c_f - (x_i + x_j)/2: the error of
    e_i = tr(eps) for a uniform strain of unit size (zero when every face centroid lies on its
    line of centres, or when the offsets balance by symmetry)."""
    N = model.n_particles
    mid = 0.5 * (model.x[model.link_i] + model.x[model.link_j])
    t = model.c - mid
    M = (model.S[:, None, None] * t[:, :, None] * model.n[:, None, :]).reshape(-1, 9)
    out = np.zeros((N, 9))
    for k in range(9):
        out[:, k] = np.bincount(model.link_i, M[:, k], N) + np.bincount(model.link_j, M[:, k], N)
    return np.linalg.norm(out, axis=1) / model.V


def irregular_particles(model, tol=1e-12):
    """Particles with a free face or a volumetric defect above ``tol``."""
    bad = volumetric_defect(model) > tol
    bad[model.face_cell] = True
    return np.flatnonzero(bad)


def neighbours(model, particles):
    hit = np.isin(model.link_i, particles) | np.isin(model.link_j, particles)
    return np.unique(np.concatenate([particles, model.link_i[hit], model.link_j[hit]]))

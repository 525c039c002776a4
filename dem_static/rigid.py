"""Rigid motions of the connected components of a model, in 2D and 3D alike.

A rigid motion of a component with centroid x_c is u = t + w x (x - x_c), theta = w: d
translations t and the rotation w (one component, about z, in 2D; three in 3D). Its
coefficients (t, w) are compared in the metric |u|^2 + h^2 |theta|^2 per particle (theta
measured as a length h theta, h the cell size); with centred arms a = x - x_c the Gram
matrix of the modes is block diagonal: count I_d for t, the inertia
J = sum (|a|^2 + h^2) I - a a^T for w (in 2D its zz entry sum |a|^2 + h^2). The rigid part
of a DOF vector (the closest rigid motion in that metric) is then t = mean u,
J w = sum (a x u + h^2 theta) (:func:`rigid_part`), used by the near-mechanism test of
:mod:`dem_static.constraints`.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components


def components(model):
    """(n_comp, component of each particle, particle count, centroid (n_comp, d)) of the
    link graph of ``model``."""
    N = model.n_particles
    adj = sp.coo_matrix((np.ones(model.n_links), (model.link_i, model.link_j)), shape=(N, N))
    n_comp, comp = connected_components(adj, directed=False)
    count = np.bincount(comp, minlength=n_comp).astype(float)
    centre = np.stack([np.bincount(comp, model.x[:, k], n_comp)
                       for k in range(model.x.shape[1])], 1) / count[:, None]
    return n_comp, comp, count, centre


def cross(w, arm) -> np.ndarray:
    """w x arm (n, d) for rotations w (n, 1) about z in 2D or (n, 3) in 3D."""
    if w.shape[1] == 1:
        return w * np.stack([-arm[:, 1], arm[:, 0]], 1)
    return np.cross(w, arm)


def arm_cross(arm, u) -> np.ndarray:
    """arm x u as a rotation: (n, 1), its z component, in 2D; (n, 3) in 3D."""
    if u.shape[1] == 2:
        return (arm[:, 0] * u[:, 1] - arm[:, 1] * u[:, 0])[:, None]
    return np.cross(arm, u)


def inertia(comp, n_comp, arm, h) -> np.ndarray:
    """The rotation block J of the Gram matrix per component (module doc): (n_comp, 1, 1) in
    2D, (n_comp, 3, 3) in 3D."""
    s = np.bincount(comp, np.sum(arm ** 2, 1) + h ** 2, n_comp)
    d = arm.shape[1]
    if d == 2:
        return s[:, None, None]
    return (s[:, None, None] * np.eye(3)
            - np.stack([np.stack([np.bincount(comp, arm[:, a] * arm[:, b], n_comp)
                                  for b in range(d)], -1) for a in range(d)], -2))


def gram(model, comp) -> tuple[np.ndarray, np.ndarray]:
    """The Gram matrix of the coefficients (t, w) per component, (n_comp, k, k) with
    k = the model's DOFs per particle, and the centred arms (N, d)."""
    n_comp = int(comp.max()) + 1
    d, k = model.dim, model.ndof
    count = np.bincount(comp, minlength=n_comp).astype(float)
    centre = np.stack([np.bincount(comp, model.x[:, a], n_comp) for a in range(d)],
                      1) / count[:, None]
    arm = model.x - centre[comp]
    G = np.zeros((n_comp, k, k))
    G[:, :d, :d] = count[:, None, None] * np.eye(d)
    G[:, d:, d:] = inertia(comp, n_comp, arm, model.cell_size)
    return G, arm


def motion(coeff, arm) -> np.ndarray:
    """The rigid motion (N, k) of per-particle coefficients ``coeff`` (N, k) = (t, w) at the
    centred arms (N, d): u = t + w x arm, theta = w."""
    d = arm.shape[1]
    return np.concatenate([coeff[:, :d] + cross(coeff[:, d:], arm), coeff[:, d:]], axis=1)


def rigid_part(model, x) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The rigid motion of each connected component closest to the DOF vector ``x`` (kN,)
    in the metric of the module doc: (r (kN,), coefficients (n_comp, k) of (t, w), the
    component of each particle). Axisymmetric models: the translation along z only."""
    d, k = model.dim, model.ndof
    n_comp, comp, count, centre = components(model)
    X = np.asarray(x, float).reshape(-1, k)
    coeff = np.zeros((n_comp, k))
    if getattr(model, "axisymmetric", False):          # the only rigid motion: along z
        coeff[:, 1] = np.bincount(comp, X[:, 1], n_comp) / count
        r = np.zeros_like(X)
        r[:, 1] = coeff[comp, 1]
        return r.ravel(), coeff, comp
    arm = model.x - centre[comp]
    h2 = model.cell_size ** 2
    coeff[:, :d] = np.stack([np.bincount(comp, X[:, a], n_comp) for a in range(d)],
                            1) / count[:, None]
    rhs = arm_cross(arm, X[:, :d]) + h2[:, None] * X[:, d:]
    rhs = np.stack([np.bincount(comp, rhs[:, a], n_comp) for a in range(k - d)], 1)
    J = inertia(comp, n_comp, arm, model.cell_size)
    coeff[:, d:] = np.linalg.solve(J, rhs[:, :, None])[:, :, 0]
    return motion(coeff[comp], arm).ravel(), coeff, comp

"""Assembly of the DEM stiffness as the Hessian of one elastic energy (FORMULATION.md).

Every term of W is a weighted sum of squares of linear kinematic quantities,
W = 1/2 sum_k w_k (B u - b)_k^2, so K = B^T diag(w) B and the load of the walls is
f = B^T diag(w) b, with B the operators of :mod:`dem_static.operators` stacked in COO and
converted once.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from . import operators as op
from .model import Model, traction_strain_shift, volume_fractions
from .walls import Walls


def wall_spring_terms(model: Model, walls: Walls):
    """(B, w, b) of the wall half-link springs 1/2 (K_s S/h) |g - u_c|^2 (or its normal part)."""
    N = model.n_particles
    cell = model.face_cell[walls.full]
    full = op.point_displacement(N, cell, model.face_c[walls.full] - model.x[cell])
    rcell = model.face_cell[walls.roller]
    roller = op.normal_displacement(N, rcell, model.face_c[walls.roller] - model.x[rcell],
                                    model.face_n[walls.roller])
    B = sp.vstack([full, roller], format="coo")
    w = np.concatenate([np.repeat(model.k_wall[walls.full], 2), model.k_wall[walls.roller]])
    b = np.concatenate([np.ravel(walls.g), walls.value])
    return B, w, b


def energy_terms(model: Model, walls: Walls):
    """All (B, w, b) of W (FORMULATION.md, "Elastic energy", terms 1-4, and the walls)."""
    terms = [(op.relative_displacement(model), np.repeat(model.k_spring, 2), 0.0),  # 1, eq. 15
             wall_spring_terms(model, walls)]
    if model.beta > 0:
        terms.append((op.rotation_jump(model), model.k_flex, 0.0))                 # 2, flexion
    if model.axisymmetric:
        terms += [(B, w, 0.0) for B, w in op.hoop_energy_terms(model)]             # 4, eq. 20
    if np.any(model.lam != 0):                 # nu = 0 everywhere: no volumetric term
        contact = walls.contact_mask(model.n_faces)
        _, _, _, g = volume_fractions(model, contact)
        B_e = op.raw_volumetric_strain(model, walls.faces)
        if model.axisymmetric:
            B_e = op.coo_sum(B_e, op.hoop_strain(model))    # e_i + eps^theta_i
        e0 = raw_strain_constant(model, walls) + traction_strain_shift(model, contact,
                                                                       walls.sigma_n)
        terms.append((B_e, model.lam * model.V * g, -e0))                       # 3, eq. 13
    return terms


def raw_strain_constant(model: Model, walls: Walls) -> np.ndarray:
    """Prescribed part of e_i: (1/V_i) sum_walls S_f n_f.g_f (FORMULATION.md, walls)."""
    N = model.n_particles
    gn = np.concatenate([np.einsum("ij,ij->i", model.face_n[walls.full], walls.g), walls.value])
    faces = walls.faces
    return np.bincount(model.face_cell[faces], model.face_S[faces] * gn, N) / model.V


def assemble_stiffness(model: Model, walls: Walls | None = None):
    """K (3N x 3N CSR, symmetric) and the wall load vector f_walls (3N,).

    Examples
    --------
    Two unit square cells side by side, plane strain, nu = 0: the rigid translation is free.

    >>> import numpy as np
    >>> from dem_static.testing import square_lattice
    >>> from dem_static import Material, build_model
    >>> K, f = assemble_stiffness(build_model(square_lattice(2, 1, 1.0), Material(1.0, 0.0)))
    >>> bool(np.allclose(K @ np.tile([1.0, 0.0, 0.0], 2), 0))
    True
    """
    walls = Walls.none() if walls is None else walls
    terms = energy_terms(model, walls)
    B = sp.vstack([t[0] for t in terms], format="coo").tocsr()
    w = np.concatenate([np.broadcast_to(t[1], t[0].shape[0]) for t in terms])
    b = np.concatenate([np.broadcast_to(t[2], t[0].shape[0]) for t in terms])
    WB = sp.diags(w) @ B
    K = (B.T @ WB).tocsr()
    f = WB.T @ b
    return K, f

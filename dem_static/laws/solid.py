"""The 3D laws, each an elastic energy W = 1/2 (B u - b)^T W (B u - b) written as a term
(B, W, b) (docs/formulation-3d.md; "eq. N" = the seed paper, "eq. 3D-N" = that page).

W is a vector (a diagonal weight) or a sparse matrix (the 3x3 blocks of the flexion law). The
stiffness is the sum of B^T W B (:mod:`dem_static.solid.assembly`), symmetric by construction.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from . import interface_rotation
from . import solid_operators as op
from .solid_operators import NDOF

DIM = 3                     # d of eqs. 4, 9-13


@dataclass(eq=False)
class Walls3D:
    """Wall half-links: ``full`` faces with prescribed displacement ``g`` (W, 3) at their
    centroid, ``roller`` faces with prescribed normal displacement ``value`` (R,) (symmetry
    planes: value 0); ``sigma_n`` (F,) the applied normal traction of the loaded free faces."""

    full: np.ndarray
    g: np.ndarray
    roller: np.ndarray
    value: np.ndarray
    sigma_n: np.ndarray | None = None
    face_force: np.ndarray | None = None    # (F, 3) applied force t S of the free faces
    grad: np.ndarray | None = None          # (W, 3, 3) gradient of g at the full faces
                                            # (the consistent law's wall target (S7))

    @classmethod
    def none(cls):
        return cls(np.zeros(0, np.int64), np.zeros((0, 3)), np.zeros(0, np.int64), np.zeros(0))

    @property
    def faces(self):
        return np.concatenate([self.full, self.roller]).astype(np.int64)

    def contact_mask(self, n_faces):
        mask = np.zeros(n_faces, bool)
        mask[self.faces] = True
        return mask


def volume_fractions(model, contact_faces):
    """V^c (eq. 4, walls as contacts with D = 2h), V^F (eq. 6, (1/3) sum h S), the free
    fraction phi = V^F / (V^c + V^F) and g = 1/(1 + 3 c phi) (eq. 12)."""
    N = model.n_particles
    wall = np.asarray(contact_faces, bool)
    V_c = model.V_c_links + np.bincount(model.face_cell[wall], model.face_volume[wall], N)
    V_F = np.bincount(model.face_cell[~wall], model.face_volume[~wall], N)
    phi = V_F / (V_c + V_F)
    return V_c, V_F, phi, 1.0 / (1.0 + DIM * model.c_free * phi)


def traction_strain_shift(model, contact_faces, sigma_n):
    """s_i of eps^v_i = g_i (e_i + s_i) for free faces loaded by a normal traction sigma_n
    (the 2D extension with d = 3): s_i = (3 / (2 mu_i V_i)) sum_f V^F_f sigma_n,f."""
    N = model.n_particles
    if sigma_n is None:
        return np.zeros(N)
    free = ~np.asarray(contact_faces, bool)
    w = model.face_volume[free] * np.asarray(sigma_n, float)[free]
    return DIM * np.bincount(model.face_cell[free], w, N) / (2.0 * model.mu * model.V)


def spring_energy(model):
    """eq. 3D-3: W = sum_f 1/2 K_s (S/D) |Delta_f|^2 (normal part = eq. 15, first term;
    tangential spring of the same stiffness, Mka3D)."""
    return op.relative_displacement(model), np.repeat(model.k_spring, 3), 0.0


def flexion_energy(model):
    """eq. 3D-6: W = sum_f 1/2 (beta / D) dtheta . (E J_b + G J_t) dtheta,
    dtheta = theta_j - theta_i (bending about the in-face axes, torsion about n: the face
    as the section of a beam of length D, Kawai's rigid-body-spring model). The consistent law measures dtheta - c_f n x Delta_f on the links between two materials
    (solid_consistent.py (S8), the 2D law's (C11))."""
    B = op.rotation_jump(model)
    if getattr(model, "volumetric", "seed") == "consistent":
        c, f = interface_rotation(model)
        if f.size:
            n = model.n[f]
            X = np.zeros((len(f), 3, 3))                   # c_f [n]_x, one block per link
            X[:, 0, 1], X[:, 0, 2], X[:, 1, 2] = -n[:, 2], n[:, 1], -n[:, 0]
            X -= np.swapaxes(X, 1, 2)
            X *= c[:, None, None]
            rows = (3 * f[:, None, None] + np.arange(3)[None, :, None]).repeat(3, 2)
            cols = (3 * f[:, None, None] + np.arange(3)[None, None, :]).repeat(3, 1)
            C = op.coo(rows, cols, X, (3 * model.n_links, 3 * model.n_links))
            B = (B.tocsr() - C.tocsr() @ op.relative_displacement(model).tocsr()).tocoo()
    return B, op.block_diagonal(model.k_flex).tocsr(), 0.0


def wall_energy(model, walls: Walls3D):
    """eq. 3D-14: half-links to the walls, 1/2 (K_s S/h) |g - u_c|^2 (roller: normal part);
    the consistent law aims at the target b of solid_consistent.py (S7) instead of g."""
    N = model.n_particles
    cell = model.face_cell[walls.full]
    full = op.point_displacement(N, cell, model.face_c[walls.full] - model.x[cell])
    rcell = model.face_cell[walls.roller]
    roller = op.normal_displacement(N, rcell, model.face_c[walls.roller] - model.x[rcell],
                                    model.face_n[walls.roller])
    B = sp.vstack([full, roller], format="coo")
    w = np.concatenate([np.repeat(model.k_wall[walls.full], 3), model.k_wall[walls.roller]])
    target = walls.g
    if getattr(model, "volumetric", "seed") == "consistent":   # solid_consistent.py (S7)
        from .consistent import wall_target
        target = wall_target(model, walls)
    b = np.concatenate([np.ravel(target), walls.value])
    return B, w, b


def wall_strain_constant(model, walls: Walls3D):
    """Prescribed part of e_i: (1/V_i) sum_walls S n.g (eq. 3D-14)."""
    gn = np.concatenate([np.einsum("ij,ij->i", model.face_n[walls.full], walls.g), walls.value])
    f = walls.faces
    return np.bincount(model.face_cell[f], model.face_S[f] * gn, model.n_particles) / model.V


def volumetric_energy(model, walls: Walls3D):
    """The seed's law (``volumetric="seed"``), eqs. 3D-8..13: W = sum_i 1/2 lambda V_i g_i (e_i + s_i)^2 with
    e_i = (1/V_i)[sum_links 1/2 S n.Delta + sum_walls S n.(g - u_c)] (eqs. 5, 13),
    g_i = 1/(1 + 3 c phi_i) (eq. 12), s_i the traction shift (zero on traction-free faces).
    Its gradient is eq. 15's second term: the normal force lambda S (eps_i + eps_j)/2."""
    contact = walls.contact_mask(model.n_faces)
    _, _, _, g = volume_fractions(model, contact)
    B_e = op.raw_volumetric_strain(model, walls.faces)
    e0 = wall_strain_constant(model, walls) + traction_strain_shift(model, contact,
                                                                     walls.sigma_n)
    return B_e, model.lam * model.V * g, -e0


def energy_terms(model, walls: Walls3D | None = None):
    """Every term of W (springs, flexion/torsion, walls, volumetric: the consistent
    law of :mod:`dem_static.laws.solid_consistent` or the seed's, by ``model.volumetric``)."""
    walls = Walls3D.none() if walls is None else walls
    terms = [spring_energy(model), wall_energy(model, walls)]
    if model.beta > 0:
        terms.append(flexion_energy(model))
    if np.any(model.lam != 0):
        if getattr(model, "volumetric", "seed") == "consistent":
            from .solid_consistent import volumetric_energy as consistent_energy
            terms.append(consistent_energy(model, walls))
        else:
            terms.append(volumetric_energy(model, walls))
    return terms


def energy(model, walls: Walls3D | None, u):
    """W(u) = sum of 1/2 (B u - b)^T W (B u - b) over the terms (for tests)."""
    u = np.ravel(u)
    total = 0.0
    for B, W, b in energy_terms(model, walls):
        r = B @ u - b
        total += 0.5 * float(r @ (W @ r if sp.issparse(W) else W * r))
    return total


__all__ = ["NDOF", "Walls3D", "energy", "energy_terms", "flexion_energy", "spring_energy",
           "volumetric_energy", "wall_energy"]

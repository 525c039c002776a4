"""Matrix-free forces and torques of the 3D laws, straight from the force laws (eqs. 13-15,
docs/formulation-3d.md): an independent code path from operators/laws/assembly, so that
``K u - f_walls == internal_forces(u)`` checks the assembly."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dem_static.laws import interface_rotation
from dem_static.laws.solid import Walls3D


@dataclass(eq=False)
class ContactForces3D:
    """link_force (L, 3): force on i from j at the face centroid; link_moment (L, 3):
    flexion/torsion moment on i from j; wall_faces (W,), wall_force (W, 3) at the face
    centroids; eps_v (N,) volumetric strain (eq. 13)."""

    link_force: np.ndarray
    link_moment: np.ndarray
    wall_faces: np.ndarray
    wall_force: np.ndarray
    eps_v: np.ndarray
    volumetric_fint: np.ndarray | None = None   # (N, 6) consistent law: its internal forces
    pressure: np.ndarray | None = None          # (N,) lambda eps_v


def _model_and_walls(p):
    if hasattr(p, "walls"):
        return p.model, p.walls()
    return p, Walls3D.none()


def contact_forces(problem_or_model, u) -> ContactForces3D:
    m, walls = _model_and_walls(problem_or_model)
    N = m.n_particles
    u = np.asarray(u, float).reshape(N, 6)
    U, T = u[:, :3], u[:, 3:]
    i, j, n, S = m.link_i, m.link_j, m.n, m.S

    def at(p, point):
        return U[p] + np.cross(T[p], point - m.x[p])

    delta = at(j, m.c) - at(i, m.c)
    opening = np.einsum("ij,ij->i", n, delta)                     # -D^n (eq. 3 linearised)
    full, roller = np.asarray(walls.full, np.int64), np.asarray(walls.roller, np.int64)
    wall = np.concatenate([full, roller])
    wc = m.face_cell[wall]
    wn = m.face_n[wall]
    u_c = at(wc, m.face_c[wall])
    target = walls.g
    if getattr(m, "volumetric", "seed") == "consistent":     # laws/solid_consistent.py (S7)
        from dem_static.laws.consistent import wall_target
        target = wall_target(m, walls)
    gap = np.concatenate([target, walls.value[:, None] * m.face_n[roller]]) - u_c
    gap_n = np.einsum("ij,ij->i", wn, gap)
    gap[len(full):] = gap_n[len(full):, None] * wn[len(full):]    # a roller: normal part
    e = (np.bincount(i, 0.5 * S * opening, N) + np.bincount(j, 0.5 * S * opening, N)
         + np.bincount(wc, m.face_S[wall] * gap_n, N)) / m.V      # eq. 13 without g
    is_wall = np.zeros(m.n_faces, bool)
    is_wall[wall] = True
    third = m.face_h * m.face_S / 3.0
    V_c = (np.bincount(i, D_S := m.D * S / 6.0, N) + np.bincount(j, D_S, N)
           + np.bincount(m.face_cell[is_wall], third[is_wall], N))   # eq. 4, walls D = 2h
    V_F = np.bincount(m.face_cell[~is_wall], third[~is_wall], N)
    g = 1.0 / (1.0 + 3.0 * m.c_free * V_F / (V_c + V_F))          # eq. 12
    shift = np.zeros(N)
    if walls.sigma_n is not None:
        sn = np.where(is_wall, 0.0, walls.sigma_n)
        shift = np.bincount(m.face_cell, third * sn, N) * 3.0 / (2.0 * m.mu * m.V)
    eps_v = g * (e + shift)                                        # eq. 13
    if getattr(m, "volumetric", "seed") == "consistent":
        from dem_static.laws.solid_consistent import trace, volumetric_forces
        link_force = m.k_spring[:, None] * delta
        dtheta = T[j] - T[i]
        c, f = interface_rotation(m)     # laws/solid_consistent.py (S8): the rotation jump
        if f.size:
            dtheta[f] -= c[:, None] * np.cross(n[f], delta[f])
        link_moment = np.einsum("fab,fb->fa", m.k_flex, dtheta)
        if f.size:                       # dW/dDelta = c n x (K q)
            link_force[f] += c[:, None] * np.cross(n[f], link_moment[f])
        wall_force = m.k_wall[wall][:, None] * gap
        _, tr = trace(m, walls, u)
        p = m.lam * tr
        return ContactForces3D(link_force, link_moment, wall, wall_force, tr,
                               volumetric_forces(m, walls, p), p)
    sv = m.lam * eps_v
    link_force = (m.k_spring[:, None] * delta
                  + (0.5 * S * (sv[i] + sv[j]))[:, None] * n)      # eqs. 14-15 + shear
    link_moment = np.einsum("fab,fb->fa", m.k_flex, T[j] - T[i])
    wall_force = m.k_wall[wall][:, None] * gap + (m.face_S[wall] * sv[wc])[:, None] * wn
    return ContactForces3D(link_force, link_moment, wall, wall_force, eps_v)


def internal_forces(problem_or_model, u) -> np.ndarray:
    """f_int(u) (N, 6) = minus the forces and torques of links and walls on each particle;
    equals K u - f_walls."""
    m, _ = _model_and_walls(problem_or_model)
    N = m.n_particles
    cf = contact_forces(problem_or_model, u)
    i, j, F = m.link_i, m.link_j, cf.link_force
    wc = m.face_cell[cf.wall_faces]
    ti = np.cross(m.c - m.x[i], F) + cf.link_moment
    tj = np.cross(m.c - m.x[j], F) + cf.link_moment
    tw = np.cross(m.face_c[cf.wall_faces] - m.x[wc], cf.wall_force)
    out = np.zeros((N, 6))
    for k in range(3):
        out[:, k] = (np.bincount(i, F[:, k], N) - np.bincount(j, F[:, k], N)
                     + np.bincount(wc, cf.wall_force[:, k], N))
        out[:, 3 + k] = (np.bincount(i, ti[:, k], N) - np.bincount(j, tj[:, k], N)
                         + np.bincount(wc, tw[:, k], N))
    if cf.volumetric_fint is not None:
        return cf.volumetric_fint - out
    return -out

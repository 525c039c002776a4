"""Matrix-free forces and torques on the particles, straight from the laws.

An independent code path from :mod:`dem_static.operators` / :mod:`dem_static.assembly`: it
computes Delta_f, e_i, g_i and eps^v_i itself and applies the force laws (paper eqs. 3, 13-15,
20; tangential and flexion laws of FORMULATION.md), so that ``K u == internal_forces(u)``
checks the assembly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .walls import Walls


@dataclass(eq=False)
class ContactForces:
    """Forces of one displacement field (per radian in axisymmetric mode).

    link_force : (L, 2) force on particle i from particle j, applied at the face centroid
    link_moment : (L,) flexion moment on particle i from j (j receives the opposite)
    wall_faces : (W,) free-face indices of the walls (full walls, then rollers)
    wall_force : (W, 2) force of the wall on its particle, applied at the face centroid
    hoop_force : (N,) radial hoop force of eq. 20 at the seed (0 in plane modes)
    hoop_torque : (N,) torque of the hoop law (0 with the paper's seed law)
    eps_v, eps_theta : (N,) volumetric strain (eq. 13 with the hoop term) and hoop strain
    """

    link_force: np.ndarray
    link_moment: np.ndarray
    wall_faces: np.ndarray
    wall_force: np.ndarray
    hoop_force: np.ndarray
    hoop_torque: np.ndarray
    eps_v: np.ndarray
    eps_theta: np.ndarray


def contact_forces(problem_or_model, u) -> ContactForces:
    """Contact, wall and hoop forces for the displacement ``u`` ((N, 3) or (3N,))."""
    model, walls = _model_and_walls(problem_or_model)
    N = model.n_particles
    u = np.asarray(u, float).reshape(N, 3)
    i, j, n, c, S = model.link_i, model.link_j, model.n, model.c, model.S

    def at_point(p, point):                     # u_p + theta_p k x (point - x_p)
        arm = point - model.x[p]
        return u[p, :2] + u[p, 2:3] * np.stack([-arm[:, 1], arm[:, 0]], axis=1)

    delta = at_point(j, c) - at_point(i, c)                      # relative displacement
    normal_opening = np.sum(n * delta, axis=1)                   # -D^n_f (eq. 3 linearised)

    full, roller = walls.full, walls.roller
    wall = np.concatenate([full, roller])
    wall_cell = model.face_cell[wall]
    wall_n = model.face_n[wall]
    u_c = at_point(wall_cell, model.face_c[wall])
    gap = np.concatenate([walls.g, walls.value[:, None] * model.face_n[roller]]) - u_c
    gap_n = np.sum(wall_n * gap, axis=1)                         # n.(g - u_c)
    gap[len(full):] = gap_n[len(full):, None] * wall_n[len(full):]  # roller: normal part

    # raw volumetric strain e_i and the free-volume correction g_i (eqs. 4-13)
    e = (np.bincount(i, 0.5 * S * normal_opening, N) + np.bincount(j, 0.5 * S * normal_opening, N)
         + np.bincount(wall_cell, model.face_S[wall] * gap_n, N)) / model.V
    half_ds = 0.25 * model.D * S                                 # (1/d) 1/2 D S, d = 2
    is_wall = np.zeros(model.n_faces, bool)
    is_wall[wall] = True
    hs = 0.5 * model.face_h * model.face_S
    V_c = (np.bincount(i, half_ds, N) + np.bincount(j, half_ds, N)
           + np.bincount(model.face_cell[is_wall], hs[is_wall], N))
    V_F = np.bincount(model.face_cell[~is_wall], hs[~is_wall], N)
    g = 1.0 / (1.0 + 2.0 * model.c_free * V_F / (V_c + V_F))
    # hoop strain, volume-averaged over the cell's rigid motion (d = 0: the seed value)
    eps_theta = ((u[:, 0] - model.hoop_d * u[:, 2]) / model.r if model.axisymmetric
                 else np.zeros(N))
    # loaded free faces: sigma_nn = t.n instead of 0 in the free-volume balance
    shift = np.zeros(N)
    if walls.sigma_n is not None:
        sn = np.where(is_wall, 0.0, walls.sigma_n)
        shift = np.bincount(model.face_cell, hs * sn, N) / (model.mu * model.V)
    eps_v = g * (e + eps_theta + shift)
    sigma_v = model.lam * eps_v                                  # K_v eps^v (eq. 15)

    link_force = (model.k_spring[:, None] * delta                # eq. 15 first term + shear
                  + (0.5 * S * (sigma_v[i] + sigma_v[j]))[:, None] * n)   # eq. 14-15
    link_moment = model.k_flex * (u[j, 2] - u[i, 2])             # flexion
    wall_force = (model.k_wall[wall][:, None] * gap
                  + (model.face_S[wall] * sigma_v[wall_cell])[:, None] * wall_n)
    hoop, hoop_torque = np.zeros(N), np.zeros(N)
    if model.axisymmetric:      # eq. 20: -(2 mu eps_theta + sigma_v) A for the seed law
        m0, m1, m2 = model.hoop_m
        hoop = -2.0 * model.mu * (m0 * u[:, 0] - m1 * u[:, 2]) - sigma_v * model.A
        hoop_torque = 2.0 * model.mu * (m1 * u[:, 0] - m2 * u[:, 2]) \
            + sigma_v * model.A * model.hoop_d
    return ContactForces(link_force, link_moment, wall, wall_force, hoop, hoop_torque, eps_v,
                         eps_theta)


def internal_forces(problem_or_model, u) -> np.ndarray:
    """Internal force vector f_int(u) (N, 3): minus the forces and torques the links, walls
    and hoop terms exert on each particle. At equilibrium f_int(u) = external loads, and
    f_int(u) = K u - f_walls with the assembled stiffness and wall load.
    """
    model, _ = _model_and_walls(problem_or_model)
    N = model.n_particles
    cf = contact_forces(problem_or_model, u)
    i, j, F = model.link_i, model.link_j, cf.link_force
    arm_i, arm_j = model.c - model.x[i], model.c - model.x[j]
    cell = model.face_cell[cf.wall_faces]
    arm_w = model.face_c[cf.wall_faces] - model.x[cell]
    out = np.zeros((N, 3))
    for k in range(2):
        out[:, k] = (np.bincount(i, F[:, k], N) - np.bincount(j, F[:, k], N)
                     + np.bincount(cell, cf.wall_force[:, k], N))
    out[:, 0] += cf.hoop_force
    out[:, 2] = (np.bincount(i, _cross(arm_i, F) + cf.link_moment, N)
                 - np.bincount(j, _cross(arm_j, F) + cf.link_moment, N)
                 + np.bincount(cell, _cross(arm_w, cf.wall_force), N)
                 + cf.hoop_torque)
    return -out


def _model_and_walls(problem_or_model):
    if hasattr(problem_or_model, "walls"):
        return problem_or_model.model, problem_or_model.walls()
    return problem_or_model, Walls.none()


def _cross(a, b):
    return a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]

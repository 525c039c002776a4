"""Matrix-free forces and torques on the particles, straight from the laws.

An independent kinematic path from :mod:`dem_static.operators` / :mod:`dem_static.assembly`:
it computes Delta_f, e_i and eps^v_i itself by gathers and bincounts, and takes the
stiffnesses and the free-volume and hoop laws from :mod:`dem_static.laws` (paper eqs. 3,
13-15, 20; docs/formulation.md), so that ``K u == internal_forces(u)`` checks the assembly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from meshing.ragged import cross

from . import laws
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
    volumetric_fint: np.ndarray | None = None   # (N, 3) consistent law: f_int of W_vol
    wall_moment: np.ndarray | None = None       # (W,) consistent law, axisymmetric (C7)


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
    target = walls.g
    if model.volumetric == "consistent":        # laws/consistent.py (C10)
        from .laws.consistent import wall_target
        target = wall_target(model, walls)
    gap = np.concatenate([target, walls.value[:, None] * model.face_n[roller]]) - u_c
    gap_n = np.sum(wall_n * gap, axis=1)                         # n.(g - u_c)
    gap[len(full):] = gap_n[len(full):, None] * wall_n[len(full):]  # roller: normal part

    if model.volumetric == "consistent":        # laws.consistent: its own volumetric forces
        return _consistent_forces(model, walls, u, delta, wall, gap)

    # raw volumetric strain e_i and the free-volume correction g_i (eqs. 4-13)
    e = (np.bincount(i, 0.5 * S * normal_opening, N) + np.bincount(j, 0.5 * S * normal_opening, N)
         + np.bincount(wall_cell, model.face_S[wall] * gap_n, N)) / model.V
    is_wall = walls.contact_mask(model.n_faces)
    g = laws.volume_fractions(model.V_c_links, model.face_cell, model.face_volume, is_wall,
                              model.c_free)[3]
    # hoop strain, volume-averaged over the cell's rigid motion (d = 0: the seed value)
    eps_theta = ((u[:, 0] - model.hoop_d * u[:, 2]) / model.r if model.axisymmetric
                 else np.zeros(N))
    # loaded free faces: sigma_nn = t.n instead of 0 in the free-volume balance
    shift = laws.traction_strain_shift(model.face_cell, model.face_volume, is_wall,
                                       walls.sigma_n, model.mu, model.V)
    eps_v = g * (e + eps_theta + shift)
    sigma_v = model.lam * eps_v                                  # K_v eps^v (eq. 15)

    link_force = (model.k_spring[:, None] * delta                # eq. 15 first term + shear
                  + (0.5 * S * (sigma_v[i] + sigma_v[j]))[:, None] * n)   # eq. 14-15
    link_moment = model.k_flex * (u[j, 2] - u[i, 2])             # flexion
    wall_force = (model.k_wall[wall][:, None] * gap
                  + (model.face_S[wall] * sigma_v[wall_cell])[:, None] * wall_n)
    hoop, hoop_torque = np.zeros(N), np.zeros(N)
    if model.axisymmetric:      # eq. 20: -(2 mu eps_theta + sigma_v) A for the seed law
        hoop, hoop_torque = laws.hoop_forces(model.mu, model.hoop_m, model.hoop_d, model.A,
                                             u[:, 0], u[:, 2], sigma_v)
    return ContactForces(link_force, link_moment, wall, wall_force, hoop, hoop_torque, eps_v,
                         eps_theta)


def _consistent_forces(model, walls, u, delta, wall, gap) -> ContactForces:
    """Consistent law (laws/consistent.py): springs (C7), walls, the 2 mu hoop term ("cell"
    law), and W_vol (C6) as a separate force vector; link and wall forces exclude W_vol."""
    from .laws import consistent as cs
    N = model.n_particles
    _, tr = cs.trace(model, walls, u)
    p = model.lam * tr
    shift = cs.spring_shift(model, u) if model.axisymmetric else np.zeros(model.n_links)
    link_force = model.k_spring[:, None] * (delta + shift[:, None] * model.n)
    link_moment = model.k_flex * (u[model.link_j, 2] - u[model.link_i, 2])
    c, f = laws.interface_rotation(model)
    if f.size and model.beta > 0:   # (C11): q = theta_j - theta_i - c t.Delta, force -k q c t
        t = np.stack([-model.n[f, 1], model.n[f, 0]], axis=1)
        q = u[model.link_j[f], 2] - u[model.link_i[f], 2] - c * np.sum(t * delta[f], 1)
        link_moment[f] = model.k_flex[f] * q
        link_force[f] -= (model.k_flex[f] * q * c)[:, None] * t
    if model.axisymmetric:
        js = np.divide(model.cons.link_J, model.S, out=np.zeros(model.n_links),
                       where=model.S > 0)
        link_moment = link_moment - js * np.sum(link_force * model.n, 1)
    wall_moment = None
    if model.axisymmetric:         # (C7) for the half-links: r-weighted mean normal opening
        cell = model.face_cell[wall]
        js = np.divide(model.cons.face_J[wall], model.face_S[wall],
                       out=np.zeros(len(wall)), where=model.face_S[wall] > 0)
        gap = gap + (js * u[cell, 2])[:, None] * model.face_n[wall]
    wall_force = model.k_wall[wall][:, None] * gap
    if model.axisymmetric:
        wall_moment = -js * np.sum(wall_force * model.face_n[wall], 1)
    hoop, hoop_torque, eps_theta = np.zeros(N), np.zeros(N), np.zeros(N)
    if model.axisymmetric:
        hoop, hoop_torque = laws.hoop_forces(model.mu, model.hoop_m, model.hoop_d, model.A,
                                             u[:, 0], u[:, 2], 0.0)
        eps_theta = (u[:, 0] - model.hoop_d * u[:, 2]) / model.r
    fvol = (cs.volumetric_forces(model, walls, u, p) if np.any(model.lam != 0)
            else np.zeros((N, 3)))
    return ContactForces(link_force, link_moment, wall, wall_force, hoop, hoop_torque, tr,
                         eps_theta, fvol, wall_moment)


def internal_forces(problem_or_model, u) -> np.ndarray:
    """Internal force vector f_int(u) (N, 3): minus the forces and torques the links, walls
    and hoop terms exert on each particle. At equilibrium f_int(u) = external loads, and
    f_int(u) = K u - f_walls with the assembled stiffness and wall load. A 3D problem or
    model: (N, 6) of :func:`dem_static.solid.forces.internal_forces`.
    """
    model = getattr(problem_or_model, "model", problem_or_model)
    if model.dim == 3:
        from .solid.forces import internal_forces as solid_forces
        return solid_forces(problem_or_model, u)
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
    out[:, 2] = (np.bincount(i, cross(arm_i, F) + cf.link_moment, N)
                 - np.bincount(j, cross(arm_j, F) + cf.link_moment, N)
                 + np.bincount(cell, cross(arm_w, cf.wall_force), N)
                 + cf.hoop_torque)
    if cf.wall_moment is not None:
        out[:, 2] += np.bincount(cell, cf.wall_moment, N)
    if cf.volumetric_fint is not None:          # consistent law
        return cf.volumetric_fint - out
    return -out


def _model_and_walls(problem_or_model):
    if hasattr(problem_or_model, "walls"):
        return problem_or_model.model, problem_or_model.walls()
    return problem_or_model, Walls.none()

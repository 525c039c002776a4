"""3D post-processing: link forces, Love-Weber particle stress, section resultants
(docs/formulation-3d.md, "Post-processing"). Forces N, moments N m, stresses Pa."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .forces import contact_forces

VOIGT = ("sxx", "syy", "szz", "syz", "sxz", "sxy")
_PAIRS = ((0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1))


def particle_stress(problem, solution, forces=None):
    """sigma_i = (1/V_i) sum_f sym((c_f - x_i) (x) F_f) over links, walls and loaded free
    faces (body forces excluded); (N, 6) in the order ``VOIGT``. ``forces``: the solution's
    :func:`contact_forces`, if already computed."""
    m = problem.model
    N = m.n_particles
    cf = contact_forces(problem, solution.vector) if forces is None else forces
    wc = m.face_cell[cf.wall_faces]
    tr = problem.traction_forces()
    loaded = np.flatnonzero(np.any(tr != 0, axis=1))
    if cf.pressure is not None:     # consistent law (S6): free faces carry t S - p S n, + p I
        free = np.ones(m.n_faces, bool)
        free[cf.wall_faces] = False
        loaded = np.flatnonzero(free)
        tr = tr - (cf.pressure[m.face_cell] * m.face_S)[:, None] * m.face_n
    cells = np.concatenate([m.link_i, m.link_j, wc, m.face_cell[loaded]])
    pts = np.concatenate([m.c, m.c, m.face_c[cf.wall_faces], m.face_c[loaded]])
    F = np.concatenate([cf.link_force, -cf.link_force, cf.wall_force, tr[loaded]])
    arm = pts - m.x[cells]
    out = np.stack([np.bincount(cells, 0.5 * (arm[:, a] * F[:, b] + arm[:, b] * F[:, a]), N)
                    for a, b in _PAIRS], 1)
    out = out / m.V[:, None]
    if cf.pressure is not None:
        out[:, :3] += cf.pressure[:, None]
    return out


def volumetric_strain(problem, solution):
    """eps^v_i of eq. 13 (with the free-volume correction)."""
    return contact_forces(problem, solution.vector).eps_v


@dataclass(eq=False)
class Resultant3D:
    """Force (3,) and moment (3,) about ``point`` exerted across a plane on the side behind
    it (opposite to ``normal``) by the side in front; ``links`` crossed."""

    force: np.ndarray
    moment: np.ndarray
    links: np.ndarray


def section_resultant(problem, solution, point, normal):
    """Resultant of the link forces (and flexion moments) across the plane through ``point``
    with unit ``normal``: the links whose line of centres crosses it.

    With the consistent law the volumetric forces are not pairwise: the resultant is the force
    of the front on the whole back part (the particles behind the plane): the springs and
    flexion of the cut links, minus the volumetric internal forces of every particle of the
    part, minus the volumetric pressure p_A S n of the part's wall faces. It balances the loads
    on the part exactly (statically exact), as in 2D (:func:`dem_static.post.section_resultants`).
    The sum is computed locally (:func:`_volumetric_on_part`), so its round-off does not grow
    with the size of the part.
    """
    m = problem.model
    p = np.asarray(point, float)
    nrm = np.asarray(normal, float) / np.linalg.norm(normal)
    si = (m.x[m.link_i] - p) @ nrm
    sj = (m.x[m.link_j] - p) @ nrm
    cross = np.flatnonzero(si * sj < 0)
    sign = np.where(si[cross] < 0, 1.0, -1.0)       # force on the back side from the front
    cf = contact_forces(problem, solution.vector)
    F = cf.link_force[cross] * sign[:, None]
    M = np.cross(m.c[cross] - p, F).sum(0) + (cf.link_moment[cross] * sign[:, None]).sum(0)
    F = F.sum(0)
    if cf.volumetric_fint is not None:
        vf, vm = _volumetric_on_part(m, cf.pressure, (m.x - p) @ nrm < 0, p)
        F, M = F - vf, M - vm
    return Resultant3D(F, M, cross)


def _volumetric_on_part(m, pressure, part, point):
    """Force and moment about ``point`` of the consistent volumetric forces on the particles
    ``part`` (N,) bool, less the walls' share p_A S n (the wall reactions).

    The sum over the part of f_vol (S5) is sum_f (p_i - p_j) n_f sum_{k in part} w_k plus the
    free faces' p_A S n; subtracting the closed-cell identities sum_faces S n = 0 and
    sum_faces (c - point) x S n = 0 of every cell of the part leaves only the links whose
    stencil straddles the cut, and the free- and wall-face terms cancel exactly."""
    geo = m.cons
    i, j, n, S = m.link_i, m.link_j, m.n, m.S
    dp = pressure[i] - pressure[j]
    own = pressure[i] * part[i] - pressure[j] * part[j]          # the cells' identities
    inside = part[geo.p]
    Wp = np.bincount(geo.link, geo.w * inside, m.n_links)
    force = (n * (dp * Wp - own * S)[:, None]).sum(0)
    k = np.flatnonzero(inside)
    f = geo.link[k]
    arm_k = m.x[geo.p[k]] - point
    moment = (np.cross(arm_k, n[f]) * (dp[f] * geo.w[k])[:, None]).sum(0)
    moment -= (np.cross(m.c - point, n) * (own * S)[:, None]).sum(0)
    return force, moment

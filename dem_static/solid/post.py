"""3D post-processing: link forces, Love-Weber particle stress, section resultants
(docs/formulation-3d.md, "Post-processing"). Forces N, moments N m, stresses Pa."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .forces import contact_forces

VOIGT = ("sxx", "syy", "szz", "syz", "sxz", "sxy")
_PAIRS = ((0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1))


def particle_stress(problem, solution):
    """sigma_i = (1/V_i) sum_f sym((c_f - x_i) (x) F_f) over links, walls and loaded free
    faces (body forces excluded); (N, 6) in the order ``VOIGT``."""
    m = problem.model
    N = m.n_particles
    cf = contact_forces(problem, solution.vector)
    wc = m.face_cell[cf.wall_faces]
    tr = problem.traction_forces()
    loaded = np.flatnonzero(np.any(tr != 0, axis=1))
    cells = np.concatenate([m.link_i, m.link_j, wc, m.face_cell[loaded]])
    pts = np.concatenate([m.c, m.c, m.face_c[cf.wall_faces], m.face_c[loaded]])
    F = np.concatenate([cf.link_force, -cf.link_force, cf.wall_force, tr[loaded]])
    arm = pts - m.x[cells]
    out = np.stack([np.bincount(cells, 0.5 * (arm[:, a] * F[:, b] + arm[:, b] * F[:, a]), N)
                    for a, b in _PAIRS], 1)
    return out / m.V[:, None]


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
    with unit ``normal``: the links whose line of centres crosses it."""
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
    return Resultant3D(F.sum(0), M, cross)

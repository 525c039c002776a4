"""Post-processing: link forces, Love-Weber particle stresses, section resultants.

FORMULATION.md, "Post-processing". Forces in N, moments in N m, stresses in Pa (per radian
in axisymmetric mode for forces and moments).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from meshing.ragged import cross

from .forces import contact_forces


@dataclass(eq=False)
class LinkForces:
    """Per link f = (i, j): the force on particle i from particle j (j gets the opposite).

    force : (L, 2) vector, applied at the face centroid c_f
    normal : (L,) force . n_f (n_f from i to j): positive in tension
    tangential : (L,) force . (k x n_f)
    moment : (L,) flexion moment on i from j
    """

    force: np.ndarray
    normal: np.ndarray
    tangential: np.ndarray
    moment: np.ndarray
    spring: np.ndarray | None = None            # consistent law: the spring part of force
    volumetric_fint: np.ndarray | None = None   # consistent law: (N, 3) f_int of W_vol
    pressure: np.ndarray | None = None          # consistent law: (N,) p_A = lambda tr_A
    wall_faces: np.ndarray | None = None        # the wall faces of the problem


def link_forces(problem, solution, forces=None) -> LinkForces:
    """Forces and flexion moments of every link (F_f = dW/dDelta_f on i, applied at c_f).
    ``forces``: the :func:`~dem_static.forces.contact_forces` of this solution, if known."""
    m = problem.model
    cf = contact_forces(problem, solution.vector) if forces is None else forces
    F = spring = cf.link_force
    if m.volumetric == "consistent":            # the pairwise part of W_vol (consistent.py)
        from .laws.consistent import pairwise_volumetric_force
        F = F + pairwise_volumetric_force(m, m.lam * cf.eps_v)
    t = np.stack([-m.n[:, 1], m.n[:, 0]], axis=1)
    return LinkForces(F, np.sum(F * m.n, 1), np.sum(F * t, 1), cf.link_moment, spring,
                      cf.volumetric_fint, m.lam * cf.eps_v, cf.wall_faces)


def particle_stress(problem, solution, forces=None) -> np.ndarray:
    """Love-Weber stress sigma_i = (1/V_i) sum_f sym((c_f - x_i) (x) F_f) of every particle.

    The sum runs over the links, the wall faces (their reactions) and the free faces with
    their applied tractions (body forces are not included). Returns (N, 3) [sxx, syy, sxy],
    or (N, 4) [srr, szz, srz, stt] in axisymmetric mode with the hoop stress
    sigma_tt = 2 mu eps_theta + lambda eps_v. ``forces`` as in :func:`link_forces`.
    A 3D problem: (N, 6) [sxx, syy, szz, syz, sxz, sxy] of
    :func:`dem_static.solid.post.particle_stress` (``forces`` unused).
    """
    m = problem.model
    if m.dim == 3:
        from .solid.post import particle_stress as solid_stress
        return solid_stress(problem, solution)
    N = m.n_particles
    cf = contact_forces(problem, solution.vector) if forces is None else forces
    if m.volumetric == "consistent":            # consistent.py (C9)
        from .laws.consistent import particle_stress as consistent_stress
        arm = (np.column_stack([m.weight_area / m.A - m.r, m.hoop_d]) if m.axisymmetric
               else None)
        return consistent_stress(m, cf, problem.traction_forces(), arm)
    i, j = m.link_i, m.link_j
    cell_w = m.face_cell[cf.wall_faces]
    traction = problem.traction_forces()
    loaded = np.flatnonzero(np.any(traction != 0, axis=1))
    cells = np.concatenate([i, j, cell_w, m.face_cell[loaded]])
    points = np.concatenate([m.c, m.c, m.face_c[cf.wall_faces], m.face_c[loaded]])
    forces = np.concatenate([cf.link_force, -cf.link_force, cf.wall_force, traction[loaded]])
    arm = points - m.x[cells]
    sxx = np.bincount(cells, arm[:, 0] * forces[:, 0], N)
    syy = np.bincount(cells, arm[:, 1] * forces[:, 1], N)
    sxy = np.bincount(cells, 0.5 * (arm[:, 0] * forces[:, 1] + arm[:, 1] * forces[:, 0]), N)
    sigma = np.stack([sxx, syy, sxy], axis=1) / m.V[:, None]
    if m.axisymmetric:
        stt = 2.0 * m.mu * cf.eps_theta + m.lam * cf.eps_v
        sigma = np.column_stack([sigma, stt])
    return sigma


@dataclass(eq=False)
class Resultants:
    """Resultant force (2,) and moment about ``point`` exerted on the chosen side of a cut
    by the other side; ``N = force . normal`` (tension positive), ``Q = force . (k x normal)``
    where ``normal`` points from the chosen side into the other side."""

    force: np.ndarray
    moment: float
    N: float
    Q: float
    normal: np.ndarray
    links: np.ndarray
    side: np.ndarray
    exact: bool = True          # False: a cut that does not separate the body (see above)


def section_resultants(problem, solution, cut, point, side=None, normal=None,
                       forces=None) -> Resultants:
    """N, Q and M across a cut.

    Parameters
    ----------
    cut : (P, 2) polyline, or (k,) integer array of link indices
        A polyline selects the links whose segment x_i -> x_j crosses it; the chosen side is
        the left of the polyline's direction, the default ``normal`` its right-hand normal
        (of the chord from the first to the last point).
    point : (2,) point for the moment (M = sum (c_f - point) x F_f + flexion moments).
    side : (k,) bool, with a link array: True where particle i of the link is on the chosen
        side (the forces summed are those on that side from the other one).
    normal : (2,) optional unit normal for N and Q (required with a link array).
    forces : LinkForces, optional
        :func:`link_forces` of this solution, when the caller has it already.

    With the consistent volumetric law in plane modes the volumetric forces are not pairwise:
    the resultant is then the force of the rest on the whole chosen part (the springs and
    flexion of the cut links, plus minus the sum of the volumetric internal forces of every
    particle of the part, found by a flood fill of the links not cut), which balances the
    loads on that part exactly. ``exact`` is False where the cut does not separate the body
    (the pairwise link sum is then reported).
    """
    m = problem.model
    cut = np.asarray(cut)
    if cut.ndim == 2:
        links, side, default_normal = _crossing_links(m, cut.astype(float))
        normal = default_normal if normal is None else normal
    else:
        if side is None or normal is None:
            raise ValueError("a cut given as link indices needs `side` and `normal`")
        links = cut.astype(np.int64)
        side = np.broadcast_to(np.asarray(side, bool), links.shape)
    normal = np.asarray(normal, float) / np.hypot(*normal)
    lf = link_forces(problem, solution) if forces is None else forces
    point = np.asarray(point, float)
    sign = np.where(side, 1.0, -1.0)
    part = None
    if lf.volumetric_fint is not None and not m.axisymmetric:
        part = _part(m, links, side)
    F = (lf.force if part is None else lf.spring)[links] * sign[:, None]
    arm = m.c[links] - point
    force = F.sum(axis=0)
    moment = float(np.sum(arm[:, 0] * F[:, 1] - arm[:, 1] * F[:, 0])
                   + np.sum(sign * lf.moment[links]))
    if part is not None:        # the volumetric forces of the whole part, from the rest
        fv = lf.volumetric_fint[part]
        force = force - fv[:, :2].sum(axis=0)
        moment -= float(np.sum(cross(m.x[part] - point, fv[:, :2]) + fv[:, 2]))
        # less what the walls of the part take: the pressure p_A S n on each wall face
        w = lf.wall_faces[np.isin(m.face_cell[lf.wall_faces], part)]
        pw = (lf.pressure[m.face_cell[w]] * m.face_S[w])[:, None] * m.face_n[w]
        force = force - pw.sum(axis=0)
        moment -= float(np.sum(cross(m.face_c[w] - point, pw)))
    tangent = np.array([-normal[1], normal[0]])
    exact = part is not None or lf.volumetric_fint is None or not len(links)
    return Resultants(force, moment, float(force @ normal), float(force @ tangent), normal,
                      links, side, bool(exact))


def _part(m, links, side):
    """Particles of the chosen part: the components, without the cut links, that hold the
    chosen ends of the cut links; None if a component holds ends of both sides."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    N = m.n_particles
    keep = np.ones(m.n_links, bool)
    keep[links] = False
    g = coo_matrix((np.ones(int(keep.sum())), (m.link_i[keep], m.link_j[keep])), (N, N))
    _, comp = connected_components(g, directed=False)
    ends_in = np.where(side, m.link_i[links], m.link_j[links])
    ends_out = np.where(side, m.link_j[links], m.link_i[links])
    chosen = np.unique(comp[ends_in])
    if np.isin(comp[ends_out], chosen).any():
        return None
    return np.flatnonzero(np.isin(comp, chosen))


def _crossing_links(m, polyline):
    """Links whose centre segment crosses the polyline; side: i on the polyline's left."""
    xi, xj = m.x[m.link_i], m.x[m.link_j]
    a, b = polyline[:-1], polyline[1:]                        # (P-1, 2) segments

    def orient(p, q, r):                                      # sign of (q - p) x (r - p)
        return ((q[..., 0] - p[..., 0]) * (r[..., 1] - p[..., 1])
                - (q[..., 1] - p[..., 1]) * (r[..., 0] - p[..., 0]))

    A, Bp = a[None], b[None]
    si = orient(A, Bp, xi[:, None])                           # (L, P-1): left > 0
    sj = orient(A, Bp, xj[:, None])
    s1 = orient(xi[:, None], xj[:, None], A)
    s2 = orient(xi[:, None], xj[:, None], Bp)
    hit = (si * sj < 0) & (s1 * s2 <= 0)
    links, seg = np.nonzero(hit)
    links, first = np.unique(links, return_index=True)        # a link counts once
    side = si[links, seg[first]] > 0
    chord = polyline[-1] - polyline[0]
    normal = np.array([chord[1], -chord[0]]) / np.hypot(*chord)   # right-hand normal
    return links, side, normal

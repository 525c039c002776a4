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


def traction_resultant(problem, rec, point, normal):
    """Force (3,) and moment about ``point`` of the recovered traction sigma* n over the
    planar cut through ``point`` with unit ``normal``, on the side behind it from the front
    (the convention of :func:`section_resultant`): the 3D counterpart of
    :func:`dem_static.recovery.traction_resultant`.

    The plane is cut exactly through every polyhedron (the crossing points of the cells'
    face edges, a point on the plane belonging to the cell behind it); each cell's polygon
    is fanned from its vertex mean and integrated with the edge-midpoint rule, exact for
    the recovered field (linear in each cell) and for the moment arm times it."""
    m = problem.model
    tess = m.tessellation
    p = np.asarray(point, float)
    n = np.asarray(normal, float) / np.linalg.norm(normal)
    owner, poly = tess.cell_faces()
    off = np.asarray(tess.poly_offsets)
    P = np.asarray(tess.poly_points, float)
    cnt = np.diff(off)[poly]
    pair = np.repeat(np.arange(len(poly)), cnt)
    rep = np.repeat(cnt, cnt)
    local = np.arange(len(pair)) - np.repeat(np.cumsum(cnt) - cnt, cnt)
    a = np.repeat(off[poly], cnt) + local
    b = a - local + (local + 1) % rep                 # the next vertex of the face
    da, db = (P[a] - p) @ n, (P[b] - p) @ n
    cut = (da < 0) != (db < 0)                        # on the plane: the front's
    t = da[cut] / (da[cut] - db[cut])
    x = P[a[cut]] + t[:, None] * (P[b[cut]] - P[a[cut]])
    cell = owner[pair[cut]]
    zero = np.zeros(3)
    if len(cell) == 0:
        return zero, zero.copy()
    e1 = np.linalg.svd(n[None, :])[2][1]
    e2 = np.cross(n, e1)
    k = int(cell.max()) + 1
    count = np.bincount(cell, minlength=k).astype(float)
    mean = np.stack([np.bincount(cell, x[:, c], k) for c in range(3)], 1) / \
        np.maximum(count, 1)[:, None]
    r = x - mean[cell]
    order = np.lexsort((np.arctan2(r @ e2, r @ e1), cell))
    x, cell = x[order], cell[order]
    first = np.r_[0, np.flatnonzero(np.diff(cell)) + 1]
    nxt = np.arange(1, len(x) + 1)
    nxt[np.r_[first[1:], len(x)] - 1] = first         # close each cell's loop
    c0, c1, c2 = mean[cell], x, x[nxt]
    area = 0.5 * np.abs(np.cross(c1 - c0, c2 - c0) @ n)
    mids = np.concatenate([0.5 * (c0 + c1), 0.5 * (c1 + c2), 0.5 * (c2 + c0)])
    s = rec.evaluate(np.tile(cell, 3), mids)          # VOIGT: sxx syy szz syz sxz sxy
    tr = np.stack([s[:, 0] * n[0] + s[:, 5] * n[1] + s[:, 4] * n[2],
                   s[:, 5] * n[0] + s[:, 1] * n[1] + s[:, 3] * n[2],
                   s[:, 4] * n[0] + s[:, 3] * n[1] + s[:, 2] * n[2]], 1)
    w = np.tile(area / 3.0, 3)[:, None]
    F = tr * w
    return F.sum(0), np.cross(mids - p, F).sum(0)


def recovered_difference(problem, rec, point, normal, resultant):
    """The 3D ``recovered_difference`` of a section (E2 of :mod:`dem_static.recovery`): the
    link resultant (:func:`section_resultant`) minus the recovered traction integrated over
    the same planar cut (:func:`traction_resultant`); {"N", "Q", "M"}: the size of the
    difference of the normal force, of the shear vector and of the moment vector."""
    F, M = traction_resultant(problem, rec, point, normal)
    n = np.asarray(normal, float) / np.linalg.norm(normal)
    dF = resultant.force - F
    dN = float(dF @ n)
    return dict(N=abs(dN), Q=float(np.linalg.norm(dF - dN * n)),
                M=float(np.linalg.norm(resultant.moment - M)))

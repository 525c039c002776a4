"""Post-processing: link forces, Love-Weber particle stresses, section resultants.

docs/formulation.md, "Post-processing". Forces in N, moments in N m, stresses in Pa (per radian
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
    wall_force: np.ndarray | None = None        # (W, 2) their spring reactions
    hoop: np.ndarray | None = None              # axisymmetric: (N,) radial hoop force of
                                                # every cell, -sigma_tt A (eq. 20; with the
                                                # consistent law the 2 mu part + -p_A A)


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
    hoop = None
    if m.axisymmetric:          # the consistent law's volumetric hoop force is in W_vol
        hoop = cf.hoop_force - (m.lam * cf.eps_v * m.A if m.volumetric == "consistent" else 0.0)
    return LinkForces(F, np.sum(F * m.n, 1), np.sum(F * t, 1), cf.link_moment, spring,
                      cf.volumetric_fint, m.lam * cf.eps_v, cf.wall_faces, cf.wall_force, hoop)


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
    edge: np.ndarray | None = None   # polyline cuts: the force of the split faces, cells (above)
    edge_moment: float = 0.0         # and its moment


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

    With the consistent volumetric law the volumetric forces are not pairwise: the resultant
    is then the force of the rest on the whole chosen part (the springs and flexion of the cut
    links, plus minus the sum of the volumetric internal forces of every particle of the
    part, found by a flood fill of the links not cut), which balances the loads on that part
    exactly. In axisymmetric mode that sum holds the volumetric hoop force -p_A A_A e_r of
    every cell of the part (at its centroid), a body force of the part like the 2 mu hoop
    term, which is added back. ``exact`` is False where the cut does not separate the body
    (the pairwise link sum is then reported).

    A polyline cut that ends on a loaded or supported edge: the link resultant is that of the
    part made of whole cells, whose boundary faces end up to a cell size either side of the
    line, so the loads on the boundary face the line splits would count wholly on one side
    (a first-order error: the plane-strain Lamé cut x = 1.5 had Q off by up to 1.9 % of p times
    its length, exactly the roller reaction beyond the line). The share of every boundary
    face (applied traction, or wall reaction) that lies across the line from its cell's part
    is moved to the other side (:func:`_split_faces`; the load taken as uniform per unit of
    S: by length, in axisymmetric mode by int r ds), and so is the share of the volume forces
    of every cell the line splits (:func:`_split_cells`): the body and point forces (by area,
    axisymmetric: by int r dA) and, in axisymmetric mode, the hoop force -sigma_tt A e_r (by
    area), which makes the equilibrium of the part r-weighted (div(r sigma) - sigma_tt e_r +
    r b = 0): without it a cut r = const misses the hoop share of its strip of split cells,
    and a cut z = const ending on a pressured bore keeps the bore's share while the strip's
    hoop share, which balances it, is missed. ``edge`` holds the force moved (None where the
    cut does not separate the body), ``edge_moment`` its moment about ``point``.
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
    if lf.volumetric_fint is not None:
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
        if m.axisymmetric:      # W_vol holds the volumetric hoop force -p_A A_A e_r of every
            pa = (lf.pressure * m.A)[part]          # cell (at its centroid): a body force of
            force[0] += pa.sum()                    # the part, not a force across the cut
            zc = (m.x[:, 1] + m.hoop_d)[part]      # the centroid (the consistent law
                                                   # has the cell hoop law: hoop_d)
            moment -= float(np.sum((zc - point[1]) * pa))
    edge, edge_m = None, 0.0
    if cut.ndim == 2 and len(links):
        chosen = part if part is not None else _part(m, links, side)
        if chosen is not None:
            dF, dM = _split_faces(problem, lf, cut.astype(float), chosen, point)
            cF, cM = _split_cells(problem, lf, cut.astype(float), chosen, point)
            edge, edge_m = dF + cF, dM + cM
            force, moment = force + edge, moment + edge_m
    tangent = np.array([-normal[1], normal[0]])
    exact = part is not None or lf.volumetric_fint is None or not len(links)
    return Resultants(force, moment, float(force @ normal), float(force @ tangent), normal,
                      links, side, bool(exact), edge, float(edge_m))


def boundary_loads(problem, lf) -> np.ndarray:
    """(F, 2) the load on its cell through every boundary face: the applied traction, and on
    walls the reaction (the spring part, plus with the consistent law the pressure p_A S n
    the face passes on to the wall)."""
    m = problem.model
    load = np.array(problem.traction_forces(), float)
    w = lf.wall_faces
    if w is not None and len(w):
        np.add.at(load, w, lf.wall_force)
        if lf.pressure is not None and m.volumetric == "consistent":
            np.add.at(load, w, (lf.pressure[m.face_cell[w]] * m.face_S[w])[:, None]
                      * m.face_n[w])
    return load


def _split_faces(problem, lf, polyline, part, point):
    """(force (2,), moment) to add to the part's resultant so that it is the resultant across
    the straight polyline: for every boundary face that a polyline segment crosses, the
    share of its load on the far side of the line from its cell (a cell of the part: the
    right side; any other cell: the left) is added (part cell) or taken off (other cell),
    applied at that share's centroid. The load is taken as uniform per unit of S: by length
    in plane modes, by int r ds (centroid r-weighted) in axisymmetric mode."""
    m = problem.model
    load = boundary_loads(problem, lf)
    w = m.face_c[:, 0] if m.axisymmetric else np.full(m.n_faces, m.thickness)
    L = np.divide(m.face_S, w, out=np.zeros(m.n_faces), where=w > 0)
    tau = np.stack([-m.face_n[:, 1], m.face_n[:, 0]], axis=1)
    fa = m.face_c - 0.5 * L[:, None] * tau
    fb = m.face_c + 0.5 * L[:, None] * tau
    in_part = np.zeros(m.n_particles, bool)
    in_part[part] = True
    mine = in_part[m.face_cell]
    dF, dM = np.zeros(2), 0.0
    done = np.zeros(m.n_faces, bool)
    for a, b in zip(polyline[:-1], polyline[1:]):            # polyline segments: a few
        d = b - a
        oa = d[0] * (fa[:, 1] - a[1]) - d[1] * (fa[:, 0] - a[0])   # > 0: left of the segment
        ob = d[0] * (fb[:, 1] - a[1]) - d[1] * (fb[:, 0] - a[0])
        e = fb - fa
        s1 = e[:, 0] * (a[1] - fa[:, 1]) - e[:, 1] * (a[0] - fa[:, 0])
        s2 = e[:, 0] * (b[1] - fa[:, 1]) - e[:, 1] * (b[0] - fa[:, 0])
        hit = ~done & (oa * ob < 0) & (s1 * s2 <= 0) & (L > 0) & np.any(load != 0, axis=1)
        f = np.flatnonzero(hit)
        if not len(f):
            continue
        done[f] = True
        t = oa[f] / (oa[f] - ob[f])                          # the crossing along a -> b
        x = fa[f] + t[:, None] * e[f]
        # the far share: right of the line for a part cell, left for any other
        left_is_a = oa[f] > 0
        far_from_a = left_is_a != mine[f]                    # far share on [0, t] (at a)
        p0 = np.where(far_from_a[:, None], fa[f], x)
        p1 = np.where(far_from_a[:, None], x, fb[f])
        share, mid = _segment_share(p0, p1, fa[f], fb[f], m.axisymmetric)
        sign = np.where(mine[f], 1.0, -1.0)
        F = (sign * share)[:, None] * load[f]
        dF += F.sum(axis=0)
        dM += float(np.sum(cross(mid - point, F)))
    return dF, dM


def _segment_share(p0, p1, fa, fb, axisymmetric):
    """Share of the face fa -> fb that the piece p0 -> p1 of it holds (by length, or by
    int r ds in axisymmetric mode), and the piece's centroid (r-weighted there)."""
    length = np.hypot(*(p1 - p0).T)
    if not axisymmetric:
        return length / np.hypot(*(fb - fa).T), 0.5 * (p0 + p1)
    r0, r1 = p0[:, 0], p1[:, 0]
    wr = length * (r0 + r1)                          # 2 int r ds over p0 -> p1
    share = wr / (np.hypot(*(fb - fa).T) * (fa[:, 0] + fb[:, 0]))
    den = np.where(r0 + r1 > 0, 3.0 * (r0 + r1), 1.0)
    mid = (p0 * (2 * r0 + r1)[:, None] + p1 * (r0 + 2 * r1)[:, None]) / den[:, None]
    return share, np.where((r0 + r1 > 0)[:, None], mid, 0.5 * (p0 + p1))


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
    """Links whose centre segment crosses the polyline; side: i on the polyline's left. A
    seed on the line counts as on its right (a lattice row on the line: its links to both
    sides would otherwise cross nothing and join the two parts)."""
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
    hit = ((si > 0) != (sj > 0)) & (s1 * s2 <= 0)   # a seed on the line: the right side
    links, seg = np.nonzero(hit)
    links, first = np.unique(links, return_index=True)        # a link counts once
    side = si[links, seg[first]] > 0
    chord = polyline[-1] - polyline[0]
    normal = np.array([chord[1], -chord[0]]) / np.hypot(*chord)   # right-hand normal
    return links, side, normal


def _split_cells(problem, lf, polyline, part, point):
    """(force (2,), moment): the volume forces of the cells a polyline segment splits, in the
    share of each cell on the far side of the line from its part (the right side for a part
    cell, the left for any other), added for a part cell and taken off otherwise, at that
    share's centroid. Volume forces: the body and point forces (the particle loads less the
    tractions; share by area, in axisymmetric mode by int r dA with the r-weighted
    centroid) and, in axisymmetric mode, the hoop force -sigma_tt A e_r of the cell (by
    area, at the area centroid). Cells taken as convex (one exit, one entry)."""
    m = problem.model
    N = m.n_particles
    traction = problem.traction_forces()
    vol = problem.loads.reshape(N, -1)[:, :2].copy()
    np.subtract.at(vol, m.face_cell, traction)
    scale = max(1.0, np.abs(traction).max(initial=0.0))
    if not np.any(np.abs(vol) > 1e-12 * scale):
        vol = None
    hoop = lf.hoop if m.axisymmetric and lf.hoop is not None and np.any(lf.hoop) else None
    if vol is None and hoop is None:
        return np.zeros(2), 0.0
    dF, dM = np.zeros(2), 0.0
    for cc, sign, piece in _far_pieces(m, polyline, part):
        area, first, second = piece          # int dA, int x dA, int (r^2, r z) dA
        if vol is not None:
            if m.axisymmetric:
                w, cen = first[:, 0] / m.weight_area[cc], second / first[:, :1]
            else:
                w, cen = area / m.A[cc], first / area[:, None]
            F = (sign * w)[:, None] * vol[cc]
            dF += F.sum(0)
            dM += float(np.sum(cross(cen - point, F)))
        if hoop is not None:
            F = np.column_stack([sign * area / m.A[cc] * hoop[cc], np.zeros(len(cc))])
            dF += F.sum(0)
            dM += float(np.sum(cross(first / area[:, None] - point, F)))
    return dF, dM


def _far_pieces(m, polyline, part):
    """For every polyline segment: the cells it splits (not split by an earlier segment),
    +1 for a part cell and -1 for another, and the area moments of the piece of each on the
    far side of the line from its part (the right side for a part cell, the left for any
    other): (area (k,), int x dA (k, 2), [int x^2 dA, int x y dA] (k, 2)). Cells taken as
    convex (one exit, one entry)."""
    N = m.n_particles
    in_part = np.zeros(N, bool)
    in_part[part] = True
    off, verts = m.cell_offsets, m.cell_vertices
    cell = np.repeat(np.arange(N), np.diff(off))
    nxt = np.arange(len(verts)) + 1
    nxt[off[1:] - 1] = off[:-1]
    q = verts[nxt]
    done = np.zeros(N, bool)
    for a, b in zip(polyline[:-1], polyline[1:]):            # polyline segments: a few
        d = b - a
        Ls = float(np.hypot(*d))
        dist = (d[0] * (verts[:, 1] - a[1]) - d[1] * (verts[:, 0] - a[0])) / Ls   # > 0: left
        along = ((verts - a) @ d) / Ls
        start = off[:-1]                       # every cell's vertices are contiguous
        ext = [np.minimum.reduceat(dist, start), np.maximum.reduceat(dist, start),
               np.minimum.reduceat(along, start), np.maximum.reduceat(along, start)]
        cut = ~done & (ext[0] < 0) & (ext[1] > 0) & (ext[3] > 0) & (ext[2] < Ls)
        if not cut.any():
            continue
        done |= cut
        v = np.flatnonzero(cut[cell])          # the vertices of the split cells
        pos = np.zeros(len(verts), np.int64)
        pos[v] = np.arange(len(v))
        dv, cv, pv, qv = dist[v], cell[v], verts[v], q[v]
        far = np.where(in_part, 1.0, -1.0)[cv] * dv < 0         # right of a part cell's line
        far_q = far[pos[nxt[v]]]
        with np.errstate(divide="ignore", invalid="ignore"):   # used where the edge crosses
            t = dv / (dv - dist[nxt[v]])
            x = pv + t[:, None] * (qv - pv)
        keep = far | far_q                     # the far piece: far edges, far halves, ...
        sa = np.where(far[:, None], pv, x)[keep]
        sb = np.where(far_q[:, None], qv, x)[keep]
        c_ = cv[keep]
        exit_, entry = far & ~far_q, ~far & far_q
        x_out, x_in = np.zeros((N, 2)), np.zeros((N, 2))
        x_out[cv[exit_]] = x[exit_]
        x_in[cv[entry]] = x[entry]
        cc = np.flatnonzero(cut)               # ... and the chord from exit to entry
        sa = np.concatenate([sa, x_out[cc]])
        sb = np.concatenate([sb, x_in[cc]])
        c_ = np.concatenate([c_, cc])
        cr = cross(sa, sb)
        area = np.bincount(c_, cr, N)[cc] / 2.0
        first = np.stack([np.bincount(c_, cr * (sa[:, k] + sb[:, k]), N)[cc]
                          for k in (0, 1)], 1) / 6.0
        xa, ya, xb, yb = sa[:, 0], sa[:, 1], sb[:, 0], sb[:, 1]
        second = np.stack([np.bincount(c_, cr * (xa * xa + xa * xb + xb * xb), N)[cc] / 12.0,
                           np.bincount(c_, cr * (2 * xa * ya + xa * yb + xb * ya + 2 * xb * yb),
                                       N)[cc] / 24.0], 1)
        ok = np.abs(area) > 0
        sgn = np.sign(area[ok])                # CCW pieces: +1 (a guard)
        yield (cc[ok], np.where(in_part[cc[ok]], 1.0, -1.0),
               (area[ok] * sgn, first[ok] * sgn[:, None], second[ok] * sgn[:, None]))

"""3D post-processing: link forces, Love-Weber particle stress, section resultants
(docs/formulation-3d.md, "Post-processing"). Forces N, moments N m, stresses Pa."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .forces import contact_forces
from .model import VOIGT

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
    edge: np.ndarray | None = None      # the split boundary faces' load share (included)
    edge_moment: np.ndarray | None = None
    cuts: bool = True                   # False: the plane does not cut (or touch) the body


def section_resultant(problem, solution, point, normal):
    """Resultant of the link forces (and flexion moments) across the plane through ``point``
    with unit ``normal``: the links whose line of centres crosses it.

    With the consistent law the volumetric forces are not pairwise: the resultant is the force
    of the front on the whole back part (the particles behind the plane): the springs and
    flexion of the cut links, minus the volumetric internal forces of every particle of the
    part, minus the volumetric pressure p_A S n of the part's wall faces. It balances the loads
    on the part exactly (statically exact), as in 2D (:func:`dem_static.post.section_resultants`).
    The sum is computed locally (:func:`_volumetric_on_part`), so its round-off does not grow
    with the size of the part. A seed on the plane belongs to the front.

    The part is made of whole cells, whose boundary faces end up to a cell size either side
    of the plane: the share of the load (applied traction, or wall reaction) of every
    boundary face the plane splits that lies across the plane from its cell is moved to the
    other side, at that share's centroid (:func:`_split_faces`, the load taken as uniform
    over the face), and so is the share of the volume loads (body and point forces: the
    particle loads less the tractions) of every cell the plane splits, by volume
    (:func:`_split_cells`); ``edge`` and ``edge_moment`` hold what was moved. A boundary
    face wholly across the plane from its cell (a plane between a loaded or supported face
    and the first seeds) is moved whole, and so is a face lying in the plane: the plane on
    the clamped face of a cantilever carries the clamp's reaction, the plane on its loaded
    end the end load (the limits from inside the body). Distances to the plane within
    :data:`PLANE_TOL` of the model's size count as on it, so that round-off does not split
    the faces that lie in it. Such a cut may cross no link: the resultant is then what the
    loads on the part fix (e.g. the clamp's reaction), still exact.

    ``cuts`` is False (force and moment zero) for a plane that neither cuts the body (points
    of it strictly on both sides) nor holds one of its boundary faces: nothing to report.
    """
    m = problem.model
    p = np.asarray(point, float)
    nrm = np.asarray(normal, float) / np.linalg.norm(normal)
    tol = plane_tol(m)
    si = _snap((m.x[m.link_i] - p) @ nrm, tol)
    sj = _snap((m.x[m.link_j] - p) @ nrm, tol)
    cross = np.flatnonzero((si < 0) != (sj < 0))
    sign = np.where(si[cross] < 0, 1.0, -1.0)       # force on the back side from the front
    cf = contact_forces(problem, solution.vector)
    F = cf.link_force[cross] * sign[:, None]
    M = np.cross(m.c[cross] - p, F).sum(0) + (cf.link_moment[cross] * sign[:, None]).sum(0)
    F = F.sum(0)
    back = _snap((m.x - p) @ nrm, tol) < 0
    if cf.volumetric_fint is not None:
        vf, vm = _volumetric_on_part(m, cf.pressure, back, p)
        F, M = F - vf, M - vm
    tess = m.tessellation
    dP = None if tess is None else _snap((np.asarray(tess.poly_points, float) - p) @ nrm, tol)
    eF, eM = _split_faces(problem, cf, p, nrm, back, dP)
    cF, cM = _split_cells(problem, p, nrm, back, dP)
    cuts = plane_cuts(m, dP, cross)
    return Resultant3D(F + eF + cF, M + eM + cM, cross, eF + cF, eM + cM, cuts)


PLANE_TOL = 1e-9        # distances to a section plane below this times the model size: on it


def plane_tol(m) -> float:
    """:data:`PLANE_TOL` times the size (bounding-box diagonal) of the model's seeds and
    vertices."""
    pts = m.x if m.tessellation is None else np.asarray(m.tessellation.poly_points, float)
    return PLANE_TOL * float(np.linalg.norm(np.ptp(pts, axis=0))) if len(pts) else 0.0


def _snap(d, tol):
    """Signed distances with those within ``tol`` of the plane set to 0 (on it)."""
    return np.where(np.abs(d) <= tol, 0.0, d)


def plane_cuts(m, dP, cross) -> bool:
    """Whether a plane (``dP``: the snapped distances of the tessellation's vertices) cuts
    the body (vertices strictly on both sides, or links crossing it) or holds one of its
    boundary faces."""
    if len(cross):
        return True
    if dP is None or not len(dP):
        return False
    if dP.min() < 0 < dP.max():
        return True
    off = np.asarray(m.tessellation.poly_offsets)
    faces = m.n_links + np.arange(m.n_faces)
    on = np.abs(dP) == 0
    first = off[faces]
    cnt = off[faces + 1] - first
    hits = np.add.reduceat(on, off[:-1])[faces] if len(dP) else np.zeros(0)
    return bool(np.any((cnt > 0) & (hits == cnt)))


def boundary_loads(problem, cf) -> np.ndarray:
    """(F, 3) the load on its cell through every boundary face: the applied traction, and on
    walls the reaction (with the consistent law plus the pressure p_A S n it passes on)."""
    m = problem.model
    load = np.array(problem.traction_forces(), float)
    w = cf.wall_faces
    if len(w):
        np.add.at(load, w, cf.wall_force)
        if cf.pressure is not None:
            np.add.at(load, w, (cf.pressure[m.face_cell[w]] * m.face_S[w])[:, None]
                      * m.face_n[w])
    return load


def _split_faces(problem, cf, point, normal, back, dP=None):
    """(force (3,), moment (3,)) to add to the back part's resultant so that it is the
    resultant across the plane: for every loaded boundary face the plane splits, the share
    (by area) of its load on the far side of the plane from its cell (the front for a back
    cell, the back for a front cell), added for a back cell and taken off for a front cell,
    at that share's centroid; a face wholly on the far side, or lying in the plane, whole at
    its centroid. ``dP``: the (snapped) distances of the tessellation's vertices to the
    plane. Faces taken as convex polygons."""
    m = problem.model
    tess = m.tessellation
    load = boundary_loads(problem, cf)
    zero = np.zeros(3)
    faces = np.flatnonzero(np.any(load != 0, axis=1))
    if tess is None or not len(faces):
        return zero, zero.copy()
    off = np.asarray(tess.poly_offsets)
    P = np.asarray(tess.poly_points, float)
    if dP is None:
        dP = (P - point) @ normal
    poly = m.n_links + faces
    cnt = off[poly + 1] - off[poly]
    face = np.repeat(np.arange(len(faces)), cnt)              # local face of every vertex
    local = np.arange(len(face)) - np.repeat(np.cumsum(cnt) - cnt, cnt)
    a = np.repeat(off[poly], cnt) + local
    b = a - local + (local + 1) % np.repeat(cnt, cnt)          # the next vertex of the face
    s = np.where(back[m.face_cell[faces]], 1.0, -1.0)          # far: s d > 0
    da, db = dP[a], dP[b]
    fa, fb = s[face] * da > 0, s[face] * db > 0
    split = np.zeros(len(faces), bool)
    np.logical_or.at(split, face, fa != fb)
    near = np.zeros(len(faces), bool)                          # a vertex on the near side
    np.logical_or.at(near, face, s[face] * da < 0)
    whole = ~near & ~split          # every vertex far or on the plane, none split: moved whole
    Fw = (s[whole])[:, None] * load[faces[whole]]
    wF, wM = Fw.sum(0), np.cross(m.face_c[faces[whole]] - point, Fw).sum(0)
    split &= near
    keep_f = np.flatnonzero(split)
    if not len(keep_f):
        return wF, wM
    with np.errstate(divide="ignore", invalid="ignore"):
        t = da / (da - db)
        x = P[a] + t[:, None] * (P[b] - P[a])                 # where an edge crosses
    use = split[face]
    keep = use & (fa | fb)                     # the far piece: far edges, far halves, ...
    sa = np.where(fa[:, None], P[a], x)[keep]
    sb = np.where(fb[:, None], P[b], x)[keep]
    f_ = face[keep]
    exit_, entry = use & fa & ~fb, use & ~fa & fb
    x_out, x_in = np.zeros((len(faces), 3)), np.zeros((len(faces), 3))
    x_out[face[exit_]] = x[exit_]
    x_in[face[entry]] = x[entry]
    sa = np.concatenate([sa, x_out[keep_f]])   # ... and the chord from exit to entry
    sb = np.concatenate([sb, x_in[keep_f]])
    f_ = np.concatenate([f_, keep_f])
    o = m.face_c[faces][f_]                    # fan from the face centroid (in its plane)
    tri = 0.5 * np.cross(sa - o, sb - o)
    ar = np.sum(tri * m.face_n[faces][f_], axis=1)            # signed areas along n_f
    k = len(faces)
    area = np.bincount(f_, ar, k)[keep_f]
    cen = np.stack([np.bincount(f_, ar * (o + sa + sb)[:, c] / 3.0, k)[keep_f]
                    for c in range(3)], 1)
    ok = np.abs(area) > 0
    keep_f, area, cen = keep_f[ok], area[ok], cen[ok] / area[ok, None]
    share = np.abs(area) / m.face_S[faces[keep_f]]
    F = (s[keep_f] * share)[:, None] * load[faces[keep_f]]
    return F.sum(0) + wF, np.cross(cen - point, F).sum(0) + wM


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


def _split_cells(problem, point, normal, back, dP=None):
    """(force (3,), moment (3,)): the volume loads (the particle loads less the tractions) of
    the cells the plane splits, in the share (by volume) of each cell on the far side of the
    plane from its part (the front for a back cell, the back for a front cell), added for a
    back cell and taken off for a front cell, at that share's centroid.

    The far piece of a cell is bounded by the far pieces of its faces and by its section in
    the plane; its volume and first moment are the sums of the tetrahedra from a point q of
    the plane (the seed's foot) over the face pieces, the section adding nothing (its
    tetrahedra are flat). Cells and faces taken as convex."""
    m = problem.model
    tess = m.tessellation
    N, zero = m.n_particles, np.zeros(3)
    traction = problem.traction_forces()
    vol = problem.loads.reshape(N, -1)[:, :3].copy()
    np.subtract.at(vol, m.face_cell, traction)
    if tess is None or not np.any(np.abs(vol) > 1e-12 * max(1.0, np.abs(traction).max(
            initial=0.0))):
        return zero, zero.copy()
    owner, poly = tess.cell_faces()
    off = np.asarray(tess.poly_offsets)
    P = np.asarray(tess.poly_points, float)
    d = (P - point) @ normal if dP is None else dP
    crosses = ((np.minimum.reduceat(d, off[:-1]) < 0)          # polygons the plane cuts
               & (np.maximum.reduceat(d, off[:-1]) > 0))
    split = np.zeros(N, bool)
    split[owner[crosses[poly]]] = True
    split &= np.any(vol != 0, axis=1)
    if not split.any():
        return zero, zero.copy()
    owner, poly = owner[split[owner]], poly[split[owner]]    # the faces of the split cells
    cnt = off[poly + 1] - off[poly]
    pair = np.repeat(np.arange(len(poly)), cnt)
    local = np.arange(len(pair)) - np.repeat(np.cumsum(cnt) - cnt, cnt)
    a = np.repeat(off[poly], cnt) + local
    cell = owner[pair]
    b = a - local + (local + 1) % cnt[pair]                 # the next vertex of the face
    s = np.where(back, 1.0, -1.0)                           # far: s d > 0
    fa, fb = s[cell] * d[a] > 0, s[cell] * d[b] > 0
    with np.errstate(divide="ignore", invalid="ignore"):
        t = d[a] / (d[a] - d[b])
        x = P[a] + t[:, None] * (P[b] - P[a])               # where an edge crosses
    keep = fa | fb                             # the far piece of every face: far edges, ...
    sa = np.where(fa[:, None], P[a], x)[keep]
    sb = np.where(fb[:, None], P[b], x)[keep]
    pr = pair[keep]
    exit_, entry = fa & ~fb, ~fa & fb
    x_out, x_in = np.zeros((len(poly), 3)), np.zeros((len(poly), 3))
    x_out[pair[exit_]] = x[exit_]
    x_in[pair[entry]] = x[entry]
    chord = np.unique(pair[exit_])             # ... and the chord from exit to entry
    sa = np.concatenate([sa, x_out[chord]])
    sb = np.concatenate([sb, x_in[chord]])
    pr = np.concatenate([pr, chord])
    L = m.n_links
    ow = owner[pr]
    is_link = poly[pr] < L
    f = np.where(is_link, poly[pr], 0)
    nout = np.where(is_link[:, None], m.n[f] * np.where(m.link_i[f] == ow, 1.0, -1.0)[:, None],
                    m.face_n[np.where(is_link, 0, poly[pr] - L)])   # outward for the cell
    o = P[off[poly[pr]]]                       # a vertex of the face: in its plane
    q = m.x[ow] - ((m.x[ow] - point) @ normal)[:, None] * normal[None, :]
    area = 0.5 * np.sum(np.cross(sa - o, sb - o) * nout, axis=1)
    orient = np.sign(np.bincount(pr, area, len(poly)))[pr]  # the loop's turn about nout
    v = np.sum((o - q) * nout, axis=1) * area * orient / 3.0
    V = np.bincount(ow, v, N)
    C = np.stack([np.bincount(ow, v * (q + o + sa + sb)[:, k] / 4.0, N) for k in range(3)], 1)
    cc = np.flatnonzero(split & (V > 0))
    F = (s[cc] * V[cc] / m.V[cc])[:, None] * vol[cc]
    return F.sum(0), np.cross(C[cc] / V[cc, None] - point, F).sum(0)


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

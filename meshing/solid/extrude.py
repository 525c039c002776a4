"""3D tessellations built from a 2D :class:`meshing.Tessellation`: extrusion and revolution.

``extrude``: the 2D cells repeated in ``layers`` slabs along z. Since every 2D face is a
perpendicular bisector in the plane and the layers are equally spaced, the prisms are exactly
the 3D Voronoi cells of the seeds (x_i, y_i, z_k + dz/2) in the slab: lateral faces = 2D links
x dz, inter-layer faces = the 2D cell polygons, free faces = 2D free faces x dz and two end
caps (tags ``back`` at z0 and ``front`` at z0 + length).

``revolve``: a wedge one cell thick of opening ``angle`` about the z axis, the 2D section
lying in the mid-plane y = 0 (x = r). Seeds at (r_i, 0, z_i); each 2D vertex (r, z) becomes
the two vertices (r, -+r tan(a/2), z) on the symmetry planes phi = -+a/2. The restricted
Voronoi diagram of seeds lying in the mid-plane is the 2D diagram extended along y, so every
lateral face (a planar isosceles trapezoid) is exactly the perpendicular bisector of its two
seeds. The wedge's outer faces are tangent to the true body of revolution at the mid-plane
(chord rule: the planar face replaces the arc of radius r over the angle a; the volume is
that of the true sector times tan(a/2)/(a/2) = 1 + a^2/12 + ...). Tags: the 2D ones plus
``wedge-`` (phi = -a/2) and ``wedge+`` (phi = +a/2).
"""

from __future__ import annotations

import numpy as np

from .box import MeshError
from .tessellation import Tessellation3D, cell_volumes, polygon_measures


def _xyz(xy, z):
    xy = np.asarray(xy, float)
    return np.column_stack([xy, np.broadcast_to(z, len(xy))])


def _segment_quads(ends, z0, z1):
    """(K, 2, 2) segments and (K,) z0, z1 -> ragged quads (offsets, points)."""
    e0, e1 = ends[:, 0], ends[:, 1]
    P = np.stack([_xyz(e0, z0), _xyz(e1, z0), _xyz(e1, z1), _xyz(e0, z1)], 1).reshape(-1, 3)
    return np.arange(0, 4 * len(ends) + 1, 4), P


def _cell_loops(tess2d, cells, z):
    """The polygons of 2D ``cells`` lifted to heights ``z`` (one per entry)."""
    off = np.asarray(tess2d.cell_offsets)
    cnt = np.diff(off)[cells]
    offs = np.r_[0, np.cumsum(cnt)]
    local = np.arange(offs[-1]) - np.repeat(offs[:-1], cnt)
    v = np.repeat(off[cells], cnt) + local
    P = _xyz(np.asarray(tess2d.cell_vertices, float)[v], np.repeat(np.broadcast_to(z, len(cells)), cnt))
    return offs, P


def _concat_loops(parts):
    offs, pts, base = [np.zeros(1, np.int64)], [], 0
    for o, p in parts:
        offs.append(np.asarray(o[1:]) + base)
        pts.append(p)
        base += int(o[-1])
    return np.concatenate(offs), np.concatenate(pts)


def _tags(tess2d, extra):
    tags = tuple(tess2d.tags)
    clash = [t for t in extra if t in tags]
    if clash:
        raise MeshError(f"the 2D tessellation already uses the tag(s) {clash}")
    return tags + tuple(extra)


def extrude(tess2d, length, layers, z0=0.0, tags=("back", "front")) -> Tessellation3D:
    """Extrude a 2D tessellation along z by ``length`` in ``layers`` equal slabs.

    >>> from meshing import Lattice, Region, Scene, rectangle, tessellate
    >>> square = tessellate(Scene([Region("b", rectangle(0, 0, 1, 1), seeding=Lattice(h=0.5))]))
    >>> t = extrude(square, 1.0, 2)
    >>> t.n_cells, t.n_links, t.n_faces, round(float(t.volume.sum()), 12)
    (8, 12, 24, 1.0)
    """
    if not (np.isfinite(length) and length > 0):
        raise MeshError(f"extrusion length must be a finite number > 0, got {length!r}")
    layers = int(layers)
    if layers < 1:
        raise MeshError(f"layers must be >= 1, got {layers}")
    N, L, F = tess2d.n_cells, tess2d.n_links, tess2d.n_faces
    dz = length / layers
    zl = z0 + dz * np.arange(layers + 1)
    zm = 0.5 * (zl[:-1] + zl[1:])
    k = np.arange(layers)
    x2 = np.asarray(tess2d.seeds, float)
    seeds = np.column_stack([np.tile(x2, (layers, 1)), np.repeat(zm, N)])
    A = np.asarray(tess2d.area, float)
    # 2D cell centroids and second moments (cell polygons at z = 0)
    co, cp = _cell_loops(tess2d, np.arange(N), 0.0)
    _, cen2, _, Q2 = polygon_measures(co, cp)
    cen2 = cen2[:, :2]
    # --- lateral links: 2D link (i, j) in every layer
    li, lj = tess2d.link_cells[:, 0], tess2d.link_cells[:, 1]
    d2 = x2[lj] - x2[li]
    D2 = np.hypot(d2[:, 0], d2[:, 1])
    n2 = d2 / D2[:, None]
    ell = np.asarray(tess2d.link_length, float)

    def lateral_moment(ell, normal2):
        t = np.column_stack([-normal2[:, 1], normal2[:, 0], np.zeros(len(ell))])
        ez = np.array([0.0, 0.0, 1.0])
        return ((ell**3 * dz / 12.0)[:, None, None] * t[:, :, None] * t[:, None, :]
                + (ell * dz**3 / 12.0)[:, None, None] * np.outer(ez, ez))

    lat_i = (k[:, None] * N + li[None]).ravel()
    lat_j = (k[:, None] * N + lj[None]).ravel()
    lat_c = np.column_stack([np.tile(tess2d.link_centroid, (layers, 1)), np.repeat(zm, L)])
    lat_n = np.tile(_xyz(n2, 0.0), (layers, 1))
    lat_Q = np.tile(lateral_moment(ell, n2), (layers, 1, 1))
    # --- inter-layer links: cell i of layer k to layer k + 1
    kk = np.arange(layers - 1)
    up_i = (kk[:, None] * N + np.arange(N)[None]).ravel()
    up_c = np.column_stack([np.tile(cen2, (layers - 1, 1)), np.repeat(zl[1:-1], N)])
    # --- free faces: 2D faces in every layer, then the caps
    fcell = np.asarray(tess2d.face_cell)
    fn2 = np.asarray(tess2d.face_normal, float)
    fl = np.asarray(tess2d.face_length, float)
    all_tags = _tags(tess2d, tags)
    back, front = len(tess2d.tags), len(tess2d.tags) + 1
    cells = np.arange(N)
    face_cell = np.concatenate([(k[:, None] * N + fcell[None]).ravel(), cells,
                                (layers - 1) * N + cells])
    face_tag = np.concatenate([np.tile(tess2d.face_tag, layers), np.full(N, back),
                               np.full(N, front)])
    face_c = np.concatenate([np.column_stack([np.tile(tess2d.face_centroid, (layers, 1)),
                                              np.repeat(zm, F)]),
                             _xyz(cen2, zl[0]), _xyz(cen2, zl[-1])])
    face_n = np.concatenate([np.tile(_xyz(fn2, 0.0), (layers, 1)),
                             np.tile([0.0, 0.0, -1.0], (N, 1)), np.tile([0.0, 0.0, 1.0], (N, 1))])
    face_S = np.concatenate([np.tile(fl * dz, layers), A, A])
    face_h = np.concatenate([np.tile(tess2d.face_distance, layers), np.full(2 * N, 0.5 * dz)])
    face_Q = np.concatenate([np.tile(lateral_moment(fl, np.column_stack([fn2[:, 1],
                                                                         -fn2[:, 0]])),
                                     (layers, 1, 1)), Q2, Q2])
    # --- polygons: lateral links, inter-layer links, lateral free faces, caps
    z_lo, z_hi = np.repeat(zl[:-1], L), np.repeat(zl[1:], L)
    parts = [_segment_quads(np.tile(tess2d.link_ends, (layers, 1, 1)), z_lo, z_hi),
             _cell_loops(tess2d, np.tile(cells, layers - 1), np.repeat(zl[1:-1], N)),
             _segment_quads(np.tile(tess2d.face_ends, (layers, 1, 1)),
                            np.repeat(zl[:-1], F), np.repeat(zl[1:], F)),
             _cell_loops(tess2d, cells, np.full(N, zl[0])),
             _cell_loops(tess2d, cells, np.full(N, zl[-1]))]
    poffs, ppts = _concat_loops(parts)
    tag2 = np.asarray(tess2d.link_tag)
    return Tessellation3D(
        seeds=seeds, region=np.tile(tess2d.region, layers), volume=np.tile(A * dz, layers),
        centroid=np.column_stack([np.tile(cen2, (layers, 1)), np.repeat(zm, N)]),
        link_cells=np.concatenate([np.stack([lat_i, lat_j], 1),
                                   np.stack([up_i, up_i + N], 1)]),
        link_area=np.concatenate([np.tile(ell * dz, layers), np.tile(A, layers - 1)]),
        link_centroid=np.concatenate([lat_c, up_c]),
        link_normal=np.concatenate([lat_n, np.tile([0.0, 0.0, 1.0], (len(up_i), 1))]),
        link_moment=np.concatenate([lat_Q, np.tile(Q2, (layers - 1, 1, 1))]),
        link_distance=np.concatenate([np.tile(D2, layers), np.full(len(up_i), dz)]),
        link_tag=np.concatenate([np.tile(tag2, layers), np.full(len(up_i), -1)]),
        face_cell=face_cell, face_tag=face_tag, face_area=face_S, face_centroid=face_c,
        face_normal=face_n, face_distance=face_h, face_moment=face_Q, poly_offsets=poffs,
        poly_points=ppts, region_names=tuple(tess2d.region_names), tags=all_tags,
        stats=dict(source="extrude", layers=layers, dz=dz))


def revolve(tess2d, angle, tags=("wedge-", "wedge+"), area_tol=1e-12) -> Tessellation3D:
    """A wedge of opening ``angle`` (degrees, 0 < angle < 180) of the 2D section (x = r >= 0,
    y = z) about the z axis, one cell thick; see the module doc for the construction.

    >>> from meshing import Lattice, Region, Scene, rectangle, tessellate
    >>> section = tessellate(Scene([Region("b", rectangle(1, 0, 2, 1), seeding=Lattice(h=0.5))]))
    >>> t = revolve(section, 10.0)
    >>> t.n_cells, t.n_links, t.n_faces
    (4, 4, 16)
    """
    if not (0 < angle < 180):
        raise MeshError(f"revolve angle must be in (0, 180) degrees, got {angle!r}")
    x2 = np.asarray(tess2d.seeds, float)
    if np.any(x2[:, 0] <= 0):
        raise MeshError("revolve needs every seed at r = x > 0")
    if np.any(np.asarray(tess2d.cell_vertices)[:, 0] < -1e-12):
        raise MeshError("revolve needs the section in r = x >= 0")
    t = np.tan(np.radians(angle) / 2.0)
    N = tess2d.n_cells
    seeds = np.column_stack([x2[:, 0], np.zeros(N), x2[:, 1]])

    def lift(rz, side):                         # (M, 2) (r, z) -> (M, 3) on phi = side*a/2
        return np.column_stack([rz[:, 0], side * t * rz[:, 0], rz[:, 1]])

    def trapezoids(ends):
        e0, e1 = ends[:, 0], ends[:, 1]
        P = np.stack([lift(e0, -1), lift(e1, -1), lift(e1, 1), lift(e0, 1)], 1).reshape(-1, 3)
        o = np.arange(0, 4 * len(ends) + 1, 4)
        return o, P

    off = np.asarray(tess2d.cell_offsets)
    verts = np.asarray(tess2d.cell_vertices, float)
    sym_m = (off, lift(verts, -1))
    # the minus-side loop reversed is not needed: measures use |area| and the given normal
    sym_p = (off, lift(verts, 1))
    li, lj = tess2d.link_cells[:, 0], tess2d.link_cells[:, 1]
    lo, lp = trapezoids(np.asarray(tess2d.link_ends, float))
    fo, fp = trapezoids(np.asarray(tess2d.face_ends, float))
    l_area, l_cen, _, l_Q = polygon_measures(lo, lp)
    f_area, f_cen, _, f_Q = polygon_measures(fo, fp)
    m_area, m_cen, _, m_Q = polygon_measures(*sym_m)
    p_area, p_cen, _, p_Q = polygon_measures(*sym_p)
    d2 = x2[lj] - x2[li]
    D2 = np.hypot(d2[:, 0], d2[:, 1])
    n2 = d2 / D2[:, None]
    scale = float(np.sqrt(np.mean(tess2d.area)))
    keep_l = np.flatnonzero(l_area > area_tol * scale**2)       # faces on the axis: S = 0
    keep_f = np.flatnonzero(f_area > area_tol * scale**2)
    s, c = np.sin(np.radians(angle) / 2), np.cos(np.radians(angle) / 2)
    ntag = len(tess2d.tags)
    all_tags = _tags(tess2d, tags)
    fn2 = np.asarray(tess2d.face_normal, float)
    face_cell = np.concatenate([np.asarray(tess2d.face_cell)[keep_f], np.arange(N), np.arange(N)])
    face_n = np.concatenate([np.column_stack([fn2[keep_f, 0], np.zeros(len(keep_f)),
                                              fn2[keep_f, 1]]),
                             np.tile([-s, -c, 0.0], (N, 1)), np.tile([-s, c, 0.0], (N, 1))])
    face_h = np.concatenate([np.asarray(tess2d.face_distance)[keep_f], x2[:, 0] * s,
                             x2[:, 0] * s])

    def pick(o, P, sel):
        cnt = np.diff(o)[sel]
        no = np.r_[0, np.cumsum(cnt)]
        loc = np.arange(no[-1]) - np.repeat(no[:-1], cnt)
        return no, P[np.repeat(o[sel], cnt) + loc]

    poffs, ppts = _concat_loops([pick(lo, lp, keep_l), pick(fo, fp, keep_f), sym_m, sym_p])
    L = len(keep_l)
    owner = np.concatenate([li[keep_l], lj[keep_l], face_cell])
    poly = np.concatenate([np.arange(L), np.arange(L), L + np.arange(len(face_cell))])
    V, cen = cell_volumes(N, seeds, owner, poly, poffs, ppts)
    return Tessellation3D(
        seeds=seeds, region=np.asarray(tess2d.region), volume=V, centroid=cen,
        link_cells=np.stack([li[keep_l], lj[keep_l]], 1), link_area=l_area[keep_l],
        link_centroid=l_cen[keep_l],
        link_normal=np.column_stack([n2[keep_l, 0], np.zeros(L), n2[keep_l, 1]]),
        link_moment=l_Q[keep_l], link_distance=D2[keep_l],
        link_tag=np.asarray(tess2d.link_tag)[keep_l], face_cell=face_cell,
        face_tag=np.concatenate([np.asarray(tess2d.face_tag)[keep_f], np.full(N, ntag),
                                 np.full(N, ntag + 1)]),
        face_area=np.concatenate([f_area[keep_f], m_area, p_area]),
        face_centroid=np.concatenate([f_cen[keep_f], m_cen, p_cen]), face_normal=face_n,
        face_distance=face_h, face_moment=np.concatenate([f_Q[keep_f], m_Q, p_Q]),
        poly_offsets=poffs, poly_points=ppts, region_names=tuple(tess2d.region_names),
        tags=all_tags, stats=dict(source="revolve", angle=float(angle),
                                  dropped_faces=int(len(li) - L + tess2d.n_faces - len(keep_f))))

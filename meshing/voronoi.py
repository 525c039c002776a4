"""The Voronoi diagram of one region's seeds, clipped to the region polygon.

Cells come from one Delaunay triangulation (Qhull, through scipy): a cell's vertices are the
circumcentres of the triangles around its seed, sorted by angle; an interior link is a
Delaunay edge, its face the segment between the two circumcentres, so every link is a true
perpendicular bisector. Cells that reach outside the region are clipped with shapely
(vectorised, against small local pieces of the region polygon found by a quadtree, so the
cost does not grow with the length of the boundary); their edges are then split into free
faces (on the boundary) and link faces (on a bisector). No Python loop runs over cells,
seeds or faces.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely
from scipy.spatial import Delaunay, cKDTree

from .geometry import GeometryError, RegionPolygon


@dataclass
class RegionCells:
    """Cells, links and free faces of one region (indices local to the region's seeds)."""

    offsets: np.ndarray
    vertices: np.ndarray
    link_cells: np.ndarray      # (L, 2)
    link_ends: np.ndarray       # (L, 2, 2) extreme end points of the face
    link_length: np.ndarray     # (L,) total length (several pieces in a non-convex region)
    link_centroid: np.ndarray   # (L, 2)
    face_cell: np.ndarray       # (F,)
    face_piece: np.ndarray      # (F,) index of the region polygon piece the face lies on
    face_ends: np.ndarray       # (F, 2, 2)
    dropped_links: int
    dropped_faces: int


def clipped_voronoi(seeds: np.ndarray, rp: RegionPolygon, face_tol: float = 1e-6,
                    faces: bool = True) -> RegionCells:
    """Voronoi cells of ``seeds`` clipped to the region ``rp``.

    Parameters
    ----------
    seeds : (N, 2) array, all strictly inside the region.
    rp : RegionPolygon (counter-clockwise, straight pieces).
    face_tol : faces shorter than ``face_tol`` times the local spacing are dropped.
    faces : if False only the cells are computed (Lloyd iterations).
    """
    seeds = np.asarray(seeds, float)
    n = len(seeds)
    if n == 0:
        raise GeometryError(f"region {rp.name!r} has no seeds")
    scale = float(np.ptp(rp.xy, axis=0).max())
    tri, circ, nbr = _delaunay(seeds, rp.xy, scale)
    real = tri < n

    # cells: circumcentres around each real seed, by angle
    inc_seed = tri.ravel()
    inc_tri = np.repeat(np.arange(len(tri)), 3)
    keep = inc_seed < n
    inc_seed, inc_tri = inc_seed[keep], inc_tri[keep]
    d = circ[inc_tri] - seeds[inc_seed]
    order = np.lexsort((np.arctan2(d[:, 1], d[:, 0]), inc_seed))
    inc_seed, inc_tri = inc_seed[order], inc_tri[order]
    counts = np.bincount(inc_seed, minlength=n)
    if np.any(counts < 3):
        raise GeometryError(f"region {rp.name!r}: duplicate seeds "
                            f"(e.g. seed {int(np.flatnonzero(counts < 3)[0])})")

    # boundary cells: a vertex not strictly inside, or a polygon vertex inside the cell
    shapely.prepare(rp.polygon)
    inside = shapely.contains_xy(rp.polygon, circ[:, 0], circ[:, 1])
    boundary = np.bincount(inc_seed, ~inside[inc_tri], minlength=n) > 0
    tree = cKDTree(seeds)
    boundary[tree.query(rp.xy)[1]] = True

    offsets = np.r_[0, np.cumsum(counts)]
    verts = circ[inc_tri]
    b_idx = np.flatnonzero(boundary)
    # cocircular seeds give coincident circumcentres: one vertex, not a zero-length face
    offsets, verts = _drop_duplicate_vertices(offsets, verts, 1e-12 * scale)
    clipped = _clip_cells(seeds, offsets, verts, b_idx, tri, real, rp, scale)
    clipped = _drop_duplicate_vertices(*clipped, 1e-12 * scale)
    offsets, verts = _merge_cells(n, offsets, verts, b_idx, clipped)
    if not faces:
        return RegionCells(offsets, verts, *([None] * 7), 0, 0)

    # interior links: Delaunay edges between two unclipped real cells
    k = np.arange(3)
    t_idx = np.repeat(np.arange(len(tri)), 3)
    opp = np.tile(k, len(tri))
    t2 = nbr.ravel()
    a = tri[t_idx, (opp + 1) % 3]
    b = tri[t_idx, (opp + 2) % 3]
    sel = (t2 > t_idx) & (a < n) & (b < n)
    a, b, t1, t2 = a[sel], b[sel], t_idx[sel], t2[sel]
    sel = ~boundary[a] & ~boundary[b]
    link_cells = np.stack([a[sel], b[sel]], 1)
    link_ends = np.stack([circ[t1[sel]], circ[t2[sel]]], 1)
    link_len = np.hypot(*(link_ends[:, 1] - link_ends[:, 0]).T)
    link_cen = link_ends.mean(1)

    # edges of clipped cells: free faces on the polygon, the rest are link faces
    c_off, c_xy = clipped
    e_cell = np.repeat(b_idx, np.diff(c_off))
    nxt = np.arange(1, len(c_xy) + 1)
    nxt[c_off[1:] - 1] = c_off[:-1]
    e_ends = np.stack([c_xy, c_xy[nxt]], 1)
    mid = e_ends.mean(1)
    pieces = shapely.linestrings(np.stack([rp.piece_start, rp.piece_end], 1))
    on_tree = shapely.STRtree(pieces)
    q_e, q_p = on_tree.query(shapely.points(mid), predicate="dwithin", distance=1e-9 * scale)
    q_e, first = np.unique(q_e, return_index=True)
    on_piece = np.full(len(mid), -1)
    on_piece[q_e] = q_p[first]
    is_free = on_piece >= 0

    lk = ~is_free
    lk_cell, lk_ends, lk_mid = e_cell[lk], e_ends[lk], mid[lk]
    dist, cand = tree.query(lk_mid, k=min(3, n))
    cand = np.atleast_2d(cand.T).T if cand.ndim == 1 else cand
    dist = np.atleast_2d(dist.T).T if dist.ndim == 1 else dist
    d_own = np.hypot(*(lk_mid - seeds[lk_cell]).T)
    score = np.abs(dist - d_own[:, None]) + np.where(cand == lk_cell[:, None], np.inf, 0.0)
    nb = cand[np.arange(len(cand)), np.argmin(score, 1)]
    # each boundary-touching pair once: from the lower index, or from the clipped side
    take = ~boundary[nb] | (lk_cell < nb)
    bl_cells, bl_ends, bl_len, bl_cen = _group_pieces(lk_cell[take], nb[take], lk_ends[take])

    link_cells = np.concatenate([link_cells, bl_cells])
    link_ends = np.concatenate([link_ends, bl_ends])
    L = np.concatenate([link_len, bl_len])
    link_cen = np.concatenate([link_cen, bl_cen])
    D = np.hypot(*(seeds[link_cells[:, 1]] - seeds[link_cells[:, 0]]).T)
    ok = L > face_tol * D
    numerical_zero = L <= 1e-12 * scale
    f_ends = e_ends[is_free]
    f_len = np.hypot(*(f_ends[:, 1] - f_ends[:, 0]).T)
    f_ok = f_len > face_tol * np.sqrt(np.abs(_areas(offsets, verts)[e_cell[is_free]]))
    return RegionCells(offsets, verts, link_cells[ok], link_ends[ok], L[ok], link_cen[ok],
                       e_cell[is_free][f_ok], on_piece[is_free][f_ok], f_ends[f_ok],
                       int(np.count_nonzero(~ok & ~numerical_zero)),
                       int(np.count_nonzero(~f_ok)))


# ---------------------------------------------------------------- Delaunay
def _delaunay(seeds: np.ndarray, poly_xy: np.ndarray, scale: float):
    """Triangles (with frame points beyond index N), circumcentres, neighbours."""
    lo, hi = poly_xy.min(0), poly_xy.max(0)
    c, r = 0.5 * (lo + hi), 0.5 * float(np.max(hi - lo)) + 1e-300
    ang = np.linspace(0, 2 * np.pi, 48, endpoint=False)
    frame = c + 4.0 * r * np.stack([np.cos(ang), np.sin(ang)], 1)
    pts = np.concatenate([seeds, frame])
    # exact coordinates: a jitter would speed Qhull up on cocircular lattices (about 2x) but
    # makes triangulations that are not Delaunay for the true seeds (overlapping cells)
    dt = Delaunay(pts, qhull_options="Qbb Qc Qz Q12 Qt")
    tri = dt.simplices
    circ = _circumcentres(pts[tri[:, 0]], pts[tri[:, 1]], pts[tri[:, 2]])
    return tri, circ, dt.neighbors


def _circumcentres(a, b, c):
    b = b - a
    c = c - a
    bb = np.einsum("ij,ij->i", b, b)
    cc = np.einsum("ij,ij->i", c, c)
    d = 2.0 * (b[:, 0] * c[:, 1] - b[:, 1] * c[:, 0])
    with np.errstate(divide="ignore", invalid="ignore"):
        ux = (c[:, 1] * bb - b[:, 1] * cc) / d
        uy = (b[:, 0] * cc - c[:, 0] * bb) / d
    return a + np.stack([ux, uy], 1)


# ---------------------------------------------------------------- clipping
def _clip_cells(seeds, offsets, verts, b_idx, tri, real, rp, scale):
    """Clip boundary cells to the region: (cell ∩ box around seed) ∩ local region piece."""
    if len(b_idx) == 0:
        return np.zeros(1, int), np.zeros((0, 2))
    n = len(seeds)
    # box half-size: a few times the distance to the farthest real Delaunay neighbour
    ea = tri[:, [0, 1, 2, 0, 1, 2]].ravel()
    eb = tri[:, [1, 2, 0, 2, 0, 1]].ravel()
    m = (ea < n) & (eb < n)
    far = np.zeros(n)
    np.maximum.at(far, ea[m], np.hypot(*(seeds[ea[m]] - seeds[eb[m]]).T))
    half = 3.0 * np.where(far > 0, far, scale)[b_idx]
    counts = np.diff(offsets)[b_idx]
    sel = _ragged_take(offsets, b_idx)
    rings = shapely.linearrings(verts[sel], indices=np.repeat(np.arange(len(b_idx)), counts))
    cells = shapely.polygons(rings)
    result = np.empty(len(b_idx), dtype=object)
    todo = np.arange(len(b_idx))
    for attempt in range(4):
        s = seeds[b_idx[todo]]
        h = half[todo]
        boxes = shapely.box(s[:, 0] - h, s[:, 1] - h, s[:, 0] + h, s[:, 1] + h)
        pre = shapely.intersection(cells[todo], boxes)
        if attempt == 3:    # last resort: the whole polygon
            out = shapely.intersection(pre, rp.polygon)
            result[todo] = out
            break
        out = _clip_local(pre, rp.polygon)
        bnd = shapely.bounds(out)
        lo = s - h[:, None] * (1 - 1e-9)
        hi = s + h[:, None] * (1 - 1e-9)
        ok = np.all(bnd[:, :2] > lo, 1) & np.all(bnd[:, 2:] < hi, 1)
        result[todo[ok]] = out[ok]
        todo = todo[~ok]
        half[todo] *= 4.0
        if len(todo) == 0:
            break
    result = shapely.orient_polygons(np.asarray(result), exterior_cw=False)
    kinds = shapely.get_type_id(result)
    bad = np.flatnonzero(kinds != shapely.GeometryType.POLYGON)
    if len(bad):
        i = int(b_idx[bad[0]])
        raise GeometryError(
            f"region {rp.name!r}: the cell of seed {i} at {tuple(np.round(seeds[i], 6))} "
            f"is split or emptied by the boundary "
            f"({shapely.GeometryType(kinds[bad[0]]).name}); refine the seeding there")
    coords, idx = shapely.get_coordinates(shapely.get_exterior_ring(result), return_index=True)
    # drop the closing vertex of every ring
    last = np.r_[idx[1:] != idx[:-1], True]
    coords, idx = coords[~last], idx[~last]
    c_off = np.r_[0, np.cumsum(np.bincount(idx, minlength=len(b_idx)))]
    return c_off, coords


def _clip_local(cells, region, max_coords: int = 256):
    """cells ∩ region, each cell against a small quadtree piece of the region around it."""
    bnd = shapely.bounds(cells)
    margin = float(np.max(bnd[:, 2:] - bnd[:, :2])) * 1.01 + 1e-300
    centre = 0.5 * (bnd[:, :2] + bnd[:, 2:])
    lo = bnd[:, :2].min(0) - margin
    hi = bnd[:, 2:].max(0) + margin
    # nodes of the current level: core box, piece; cells point to their node
    node_lo, node_hi = lo[None], hi[None]
    node_piece = np.array([region], dtype=object)
    cell_node = np.zeros(len(cells), int)
    for _ in range(24):
        ncoord = shapely.get_num_coordinates(node_piece)
        ncell = np.bincount(cell_node, minlength=len(node_piece))
        split = (ncoord > max_coords) & (ncell > 4) & (np.max(node_hi - node_lo, 1) > 4 * margin)
        if not split.any():
            break
        mid = 0.5 * (node_lo + node_hi)
        s_idx = np.flatnonzero(split)
        # children of split nodes, quadrant q = 2*(y>mid) + (x>mid)
        q = np.arange(4)
        c_lo = np.repeat(node_lo[s_idx], 4, 0).copy()
        c_hi = np.repeat(node_hi[s_idx], 4, 0).copy()
        m4 = np.repeat(mid[s_idx], 4, 0)
        qx = np.tile(q % 2, len(s_idx)).astype(bool)
        qy = np.tile(q // 2, len(s_idx)).astype(bool)
        c_lo[qx, 0] = m4[qx, 0]
        c_hi[~qx, 0] = m4[~qx, 0]
        c_lo[qy, 1] = m4[qy, 1]
        c_hi[~qy, 1] = m4[~qy, 1]
        boxes = shapely.box(c_lo[:, 0] - margin, c_lo[:, 1] - margin,
                            c_hi[:, 0] + margin, c_hi[:, 1] + margin)
        c_piece = shapely.intersection(np.repeat(node_piece[s_idx], 4), boxes)
        # new node list: unsplit nodes, then children
        keep = np.flatnonzero(~split)
        new_id = np.full(len(node_piece), -1)
        new_id[keep] = np.arange(len(keep))
        child0 = len(keep) + 4 * np.searchsorted(s_idx, np.arange(len(node_piece)))
        cn = cell_node
        moving = split[cn]
        cq = 2 * (centre[:, 1] > mid[cn, 1]) + (centre[:, 0] > mid[cn, 0])
        cell_node = np.where(moving, child0[cn] + cq, new_id[cn])
        node_lo = np.concatenate([node_lo[keep], c_lo])
        node_hi = np.concatenate([node_hi[keep], c_hi])
        node_piece = np.concatenate([node_piece[keep], c_piece])
    return shapely.intersection(cells, node_piece[cell_node])


def _ragged_take(offsets, idx):
    """Concatenated index ranges offsets[i]:offsets[i+1] for i in idx."""
    counts = offsets[idx + 1] - offsets[idx]
    start = np.repeat(offsets[idx] - np.r_[0, np.cumsum(counts)[:-1]], counts)
    return start + np.arange(counts.sum())


def _merge_cells(n, offsets, verts, b_idx, clipped):
    """Replace the boundary cells' polygons by their clipped ones."""
    c_off, c_xy = clipped
    counts = np.diff(offsets)
    inner = np.ones(n, bool)
    inner[b_idx] = False
    i_idx = np.flatnonzero(inner)
    new_counts = counts.copy()
    new_counts[b_idx] = np.diff(c_off)
    new_off = np.r_[0, np.cumsum(new_counts)]
    out = np.empty((new_off[-1], 2))
    out[_ragged_take(new_off, i_idx)] = verts[_ragged_take(offsets, i_idx)]
    out[_ragged_take(new_off, b_idx)] = c_xy
    return new_off, out


def _group_pieces(ci, cj, ends):
    """Merge the face pieces of each (i, j) pair into one face: total length,
    length-weighted centroid, extreme end points."""
    length = np.hypot(*(ends[:, 1] - ends[:, 0]).T)
    centre = ends.mean(1)
    key = np.minimum(ci, cj).astype(np.int64) * (np.maximum(ci, cj).max() + 1 if len(ci) else 1) \
        + np.maximum(ci, cj)
    uniq, inv = np.unique(key, return_inverse=True)
    if len(uniq) == len(key):
        return np.stack([ci, cj], 1), ends, length, centre
    # the longest piece of each group fixes the face's direction
    order = np.lexsort((-length, inv))
    first = order[np.r_[0, np.flatnonzero(np.diff(inv[order])) + 1]]
    ci, cj = ci[first], cj[first]
    t = ends[first, 1] - ends[first, 0]
    t = t / np.maximum(np.hypot(*t.T), 1e-300)[:, None]
    origin = ends[first, 0]
    s0 = np.einsum("ij,ij->i", ends[:, 0] - origin[inv], t[inv])
    s1 = np.einsum("ij,ij->i", ends[:, 1] - origin[inv], t[inv])
    lo = np.full(len(uniq), np.inf)
    hi = np.full(len(uniq), -np.inf)
    np.minimum.at(lo, inv, np.minimum(s0, s1))
    np.maximum.at(hi, inv, np.maximum(s0, s1))
    new_ends = np.stack([origin + lo[:, None] * t, origin + hi[:, None] * t], 1)
    tot = np.bincount(inv, length, minlength=len(uniq))
    cen = np.stack([np.bincount(inv, length * centre[:, k], minlength=len(uniq))
                    for k in range(2)], 1) / np.maximum(tot, 1e-300)[:, None]
    return np.stack([ci, cj], 1), new_ends, tot, cen


def _areas(offsets, verts):
    nxt = np.arange(1, len(verts) + 1)
    nxt[offsets[1:] - 1] = offsets[:-1]
    cross = verts[:, 0] * verts[nxt, 1] - verts[nxt, 0] * verts[:, 1]
    return 0.5 * np.add.reduceat(cross, offsets[:-1]) if len(verts) else np.zeros(0)


def _drop_duplicate_vertices(offsets, verts, eps):
    """Remove vertices within ``eps`` of the next one around their polygon (keeps >= 3)."""
    nxt = np.arange(1, len(verts) + 1)
    nxt[offsets[1:] - 1] = offsets[:-1]
    dup = np.hypot(*(verts[nxt] - verts).T) <= eps
    if not dup.any():
        return offsets, verts
    cell = np.repeat(np.arange(len(offsets) - 1), np.diff(offsets))
    left = np.diff(offsets) - np.bincount(cell, dup, minlength=len(offsets) - 1)
    dup &= (left >= 3)[cell]
    keep = ~dup
    new_counts = np.bincount(cell[keep], minlength=len(offsets) - 1)
    return np.r_[0, np.cumsum(new_counts)], verts[keep]

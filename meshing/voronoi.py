"""The Voronoi diagram of one region's seeds, clipped to the region polygon.

Cells come from the Delaunay triangulation of the seeds (Qhull, through scipy, on the exact
coordinates): a cell's vertices are the circumcentres of the triangles around its seed,
sorted by angle; an interior link is a Delaunay edge, its face the segment between the two
circumcentres, so every link is a true perpendicular bisector. Large regions are
triangulated tile by tile (:mod:`meshing._tiles`: a few thousand seeds plus a halo per
Qhull call, every star certified against the seeds left out, so the result is the one global
triangulation would give, up to round-off, at a cost linear in the seed count). Cells that
reach outside the region are clipped with shapely (vectorised, against small local pieces of
the region polygon found by a quadtree, so the cost does not grow with the length of the
boundary); their edges are then split into free faces (on the boundary) and link faces (on a
bisector). Every cell's vertex list starts at its vertex of least angle around the seed. No
Python loop runs over cells, seeds or faces (only over tiles, retry rounds and quadtree
levels).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely
from scipy.spatial import cKDTree

from . import _tiles as _T
from . import _timer
from . import ragged as R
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
    stats: dict | None = None   # tiling: tiles, seeds resolved per round


def clipped_voronoi(seeds: np.ndarray, rp: RegionPolygon, face_tol: float = 1e-6,
                    faces: bool = True, tile_seeds: int | None = None) -> RegionCells:
    """Voronoi cells of ``seeds`` clipped to the region ``rp``.

    Parameters
    ----------
    seeds : (N, 2) array, all strictly inside the region.
    rp : RegionPolygon (counter-clockwise, straight pieces).
    face_tol : faces shorter than ``face_tol`` times the local spacing are dropped.
    faces : if False only the cells are computed (Lloyd iterations).
    tile_seeds : seeds per Delaunay tile (default :func:`_tiles.tile_target`: 3000 with
        Qhull, 50000 with Triangle); regions with fewer than twice that use one
        triangulation. The result does not depend on it (up to round-off).
    """
    seeds = np.asarray(seeds, float)
    n = len(seeds)
    if n == 0:
        raise GeometryError(f"region {rp.name!r} has no seeds")
    scale = float(np.ptp(rp.xy, axis=0).max())
    eps = 1e-12 * scale
    frame = _T.frame_points(rp.xy)
    shapely.prepare(rp.polygon)
    tree = cKDTree(seeds, balanced_tree=False, compact_nodes=False)
    # a polygon vertex inside a cell makes it a boundary cell
    at_vertex = np.zeros(n, bool)
    at_vertex[tree.query(rp.xy)[1]] = True
    target = _T.tile_target() if tile_seeds is None else int(tile_seeds)
    tiles = _T.make_tiles(seeds, tree, target) if n >= 2 * target else None

    boundary = np.zeros(n, bool)
    c_parts = []        # (seed ids, offsets, vertices) of resolved cells, per round
    l_parts = []        # interior links (a, b, end0, end1) of exact stars
    todo = np.arange(n)
    halo = _T.HALO
    stats = {"tiles": len(tiles) if tiles is not None else 1, "rounds": []}
    for rnd in range(4):
        last = tiles is None or rnd == 3
        st = _T.stars(seeds, frame, rp.polygon, at_vertex, eps, None if last else tiles,
                      todo, halo, tree, faces)
        if len(st.short):
            raise GeometryError(f"region {rp.name!r}: duplicate seeds "
                                f"(e.g. seed {int(st.short.min())})")
        inner = st.exact & ~st.boundary
        resolved = inner.copy()
        # boundary cells: clip; a star that is not certified is exact once clipped if the
        # disk through the seed around every vertex stays inside the tile box
        b_loc = np.flatnonzero(st.boundary)
        clip_timer = _timer.stage("clip")
        clip_timer.__enter__()
        if len(b_loc):
            exact = st.exact[b_loc]
            c_off, c_xy, valid = _clip_cells(R.rows(seeds, st.seed[b_loc]), st.offsets, st.verts,
                                             b_loc, st.far[b_loc], rp, scale, st.seed[b_loc],
                                             exact)
            c_off, c_xy = R.drop_duplicate_vertices(c_off, c_xy, eps)
            own = np.repeat(b_loc, np.diff(c_off))
            if not exact.all():
                v_ok = _T.disk_inside(R.rows(seeds, st.seed[own]), c_xy, R.rows(st.box_c, own),
                                      R.rows(st.box_r, own))
                exact = exact | (valid & (np.bincount(np.repeat(np.arange(len(b_loc)),
                                                               np.diff(c_off)), ~v_ok,
                                                     minlength=len(b_loc)) == 0))
            if last and not exact.all():    # cannot happen: the last round is global
                raise RuntimeError(f"region {rp.name!r}: uncertified Voronoi cell")
            keep = np.flatnonzero(exact)
            resolved[b_loc[keep]] = True
            c_parts.append((st.seed[b_loc[keep]], np.r_[0, np.cumsum(np.diff(c_off)[keep])],
                            R.rows(c_xy, R.take(c_off, keep))))
            boundary[st.seed[b_loc[keep]]] = True
        clip_timer.__exit__(None, None, None)
        i_loc = np.flatnonzero(inner)
        c_parts.append((st.seed[i_loc], np.r_[0, np.cumsum(np.diff(st.offsets)[i_loc])],
                        R.rows(st.verts, R.take(st.offsets, i_loc))))
        if faces:
            l_parts.append(st.links)
        stats["rounds"].append((len(todo), int(inner.sum()), int(resolved.sum() - inner.sum())))
        todo = np.sort(st.seed[~resolved])
        halo *= 2.0
        if len(todo) == 0:
            break

    # cells in seed order
    order_timer = _timer.stage("order")
    order_timer.__enter__()
    ids = np.concatenate([p[0] for p in c_parts])
    cnts = np.concatenate([np.diff(p[1]) for p in c_parts])
    xy = np.concatenate([p[2] for p in c_parts])
    firsts = np.concatenate([p[1][:-1] + s for p, s in
                             zip(c_parts, np.r_[0, np.cumsum([p[1][-1] for p in c_parts])])])
    o = np.argsort(ids)
    offsets = np.r_[0, np.cumsum(cnts[o])]
    verts = R.rows(xy, R.ranges(firsts[o], cnts[o]))
    order_timer.__exit__(None, None, None)
    if not faces:
        return RegionCells(offsets, verts, *([None] * 7), 0, 0, stats)

    with _timer.stage("faces"):
        return _faces(seeds, rp, tree, scale, face_tol, offsets, verts, boundary, l_parts,
                      stats)


def _faces(seeds, rp, tree, scale, face_tol, offsets, verts, boundary, l_parts, stats):
    """Links (interior Delaunay edges, then the edges of clipped cells) and free faces."""
    n = len(seeds)
    # interior links: Delaunay edges between two unclipped cells (a face shorter than
    # face_tol times the distance of the seeds is dropped; the distance is only compared)
    la, lb, e0, e1 = (np.concatenate([p[k] for p in l_parts]) for k in range(4))
    dx = e1 - e0
    link_len = np.hypot(dx[:, 0], dx[:, 1])
    del dx
    ok_i = link_len > face_tol * _distance(seeds, la, lb)
    n_drop = int(np.count_nonzero(~ok_i & (link_len > 1e-12 * scale)))
    sel = ~boundary[lb]
    if not sel.all():
        ok_i &= sel
        n_drop = int(np.count_nonzero(~ok_i & sel & (link_len > 1e-12 * scale)))

    # edges of clipped cells: free faces on the polygon, the rest are link faces
    b_idx = np.flatnonzero(boundary)
    sel = R.take(offsets, b_idx)
    c_off = np.r_[0, np.cumsum(np.diff(offsets)[b_idx])]
    c_xy = R.rows(verts, sel)
    e_cell = np.repeat(b_idx, np.diff(c_off))
    e_ends = np.stack([c_xy, R.next_values(c_off, c_xy)], 1)
    mid = e_ends.mean(1)
    on_piece = _on_piece(rp, c_off, c_xy, mid, 1e-9 * scale)
    is_free = on_piece >= 0

    lk = ~is_free
    lk_cell, lk_ends, lk_mid = e_cell[lk], R.rows(e_ends, lk), R.rows(mid, lk)
    dist, cand = tree.query(lk_mid, k=min(3, n))
    cand = np.atleast_2d(cand.T).T if cand.ndim == 1 else cand
    dist = np.atleast_2d(dist.T).T if dist.ndim == 1 else dist
    d_own = np.hypot(*(lk_mid - R.rows(seeds, lk_cell)).T)
    score = np.abs(dist - d_own[:, None]) + np.where(cand == lk_cell[:, None], np.inf, 0.0)
    nb = cand[np.arange(len(cand)), np.argmin(score, 1)]
    # each boundary-touching pair once: from the lower index, or from the clipped side
    take = ~boundary[nb] | (lk_cell < nb)
    bl_cells, bl_ends, bl_len, bl_cen = _group_pieces(lk_cell[take], nb[take],
                                                      R.rows(lk_ends, take))
    ok_b = bl_len > face_tol * _distance(seeds, bl_cells[:, 0], bl_cells[:, 1])
    n_drop += int(np.count_nonzero(~ok_b & (bl_len > 1e-12 * scale)))

    # the kept links, interior ones first, in one pass per array
    def kept(x):
        return x if ok_i is None else R.rows(x, ok_i)
    if ok_i.all():
        ok_i = None
    n_i = len(kept(link_len))
    if not ok_b.all():
        bl_cells, bl_ends, bl_len, bl_cen = (R.rows(x, ok_b) for x in
                                             (bl_cells, bl_ends, bl_len, bl_cen))
    link_cells = np.empty((n_i + len(bl_len), 2), np.int64)
    link_cells[:n_i, 0] = kept(la)
    link_cells[:n_i, 1] = kept(lb)
    link_cells[n_i:] = bl_cells
    del la, lb
    link_ends = np.empty((len(link_cells), 2, 2))
    e0, e1 = kept(e0), kept(e1)
    link_ends[:n_i, 0] = e0
    link_ends[:n_i, 1] = e1
    link_ends[n_i:] = bl_ends
    L = np.concatenate([kept(link_len), bl_len])
    link_cen = np.empty((len(link_cells), 2))
    np.add(e0, e1, out=link_cen[:n_i])
    link_cen[:n_i] *= 0.5
    link_cen[n_i:] = bl_cen
    f_ends = R.rows(e_ends, is_free)
    f_len = np.hypot(*(f_ends[:, 1] - f_ends[:, 0]).T)
    c_area = R.areas(c_off, c_xy)
    f_ok = f_len > face_tol * np.sqrt(np.abs(c_area[np.repeat(np.arange(len(b_idx)),
                                                              np.diff(c_off))[is_free]]))
    return RegionCells(offsets, verts, link_cells, link_ends, L, link_cen,
                       e_cell[is_free][f_ok], on_piece[is_free][f_ok], R.rows(f_ends, f_ok),
                       n_drop, int(np.count_nonzero(~f_ok)), stats)


def _distance(seeds, a, b):
    """|seeds[b] - seeds[a]| (for comparisons only: sqrt of the sum of squares)."""
    d = R.rows(seeds, b) - R.rows(seeds, a)
    d *= d
    return np.sqrt(d[:, 0] + d[:, 1])


def _piece_pairs(rp, off, xy, tol):
    """(polygon, piece) pairs of the ragged polygons (``off``, ``xy``) and the straight
    pieces of ``rp`` whose bounding boxes meet, the polygons' grown by ``tol``; sorted by
    polygon. The pieces' STRtree is built once per region polygon."""
    tree = getattr(rp, "_piece_tree", None)
    if tree is None:
        tree = shapely.STRtree(shapely.linestrings(np.stack([rp.piece_start, rp.piece_end], 1)))
        rp._piece_tree = tree
    lo = np.minimum.reduceat(xy, off[:-1], axis=0)
    hi = np.maximum.reduceat(xy, off[:-1], axis=0)
    q_cell, q_piece = tree.query(shapely.box(lo[:, 0] - tol, lo[:, 1] - tol,
                                             hi[:, 0] + tol, hi[:, 1] + tol))
    o = np.argsort(q_cell, kind="stable")
    return q_cell[o], q_piece[o]


def _on_piece(rp, off, xy, mid, tol):
    """For every edge of the ragged polygons (``off``, ``xy``; edge k from vertex k to the
    next, midpoint ``mid[k]``): the nearest straight piece of ``rp`` within ``tol`` of the
    midpoint, or -1 (a point-segment distance over the pieces whose boxes meet the
    midpoint's box of half-size ``tol``: one STRtree query per midpoint, so the cost does not
    grow with the number of pieces a cell spans)."""
    on = np.full(len(mid), -1)
    if len(mid) == 0:
        return on
    tree = getattr(rp, "_piece_tree", None)
    if tree is None:
        tree = shapely.STRtree(shapely.linestrings(np.stack([rp.piece_start, rp.piece_end], 1)))
        rp._piece_tree = tree
    edge, piece = tree.query(shapely.box(mid[:, 0] - tol, mid[:, 1] - tol,
                                         mid[:, 0] + tol, mid[:, 1] + tol))
    o = np.lexsort((piece, edge))
    edge, piece = edge[o], piece[o]
    a = R.rows(rp.piece_start, piece)
    d = R.rows(rp.piece_end, piece) - a
    w = R.rows(mid, edge) - a
    t = np.einsum("ij,ij->i", w, d) / np.einsum("ij,ij->i", d, d)
    np.clip(t, 0.0, 1.0, out=t)
    w -= t[:, None] * d
    hit = np.flatnonzero(np.einsum("ij,ij->i", w, w) <= tol * tol)
    if len(hit):
        wh = R.rows(w, hit)
        dist = np.einsum("ij,ij->i", wh, wh)
        o = np.lexsort((dist, edge[hit]))
        e = edge[hit][o]
        first = np.r_[True, e[1:] != e[:-1]]
        on[e[first]] = piece[hit][o][first]
    return on


# ---------------------------------------------------------------- clipping
def _clip_cells(b_seeds, offsets, verts, b_idx, far, rp, scale, b_ids=None, exact=None):
    """Clip boundary cells to the region: (cell ∩ box around seed) ∩ local region piece.

    ``b_seeds`` the seeds of cells ``b_idx`` (of ``offsets``/``verts``), ``far`` their
    distance to the farthest real Delaunay neighbour, ``b_ids`` their seed numbers,
    ``exact`` which cells are exact (None: all). Returns offsets, vertices and which clipped
    cells are valid (an inexact cell split by the boundary is not, and is not an error).
    """
    if len(b_idx) == 0:
        return np.zeros(1, int), np.zeros((0, 2)), np.zeros(0, bool)
    seeds = b_seeds
    nb = len(b_idx)
    # box half-size: a few times the distance to the farthest real Delaunay neighbour
    half = 3.0 * np.where(far > 0, far, scale)
    counts = np.diff(offsets)[b_idx]
    sel = R.take(offsets, b_idx)
    c_xy = R.rows(verts, sel)
    c_off = np.r_[0, np.cumsum(counts)]
    result = np.empty(nb, dtype=object)      # GEOS results (the cells not clipped in numpy)
    fast_cells = np.zeros(0, np.int64)        # cells clipped in numpy: (fast_off, fast_xy)
    fast_off, fast_xy = np.zeros(1, np.int64), np.zeros((0, 2))
    todo = np.arange(nb)
    for attempt in range(4):
        s = R.rows(seeds, todo)
        h = half[todo]
        # cell ∩ box around the seed (vectorised Sutherland-Hodgman: the cells are convex)
        sub = R.take(c_off, todo)
        p_off = np.r_[0, np.cumsum(counts[todo])]
        p_xy = R.rows(c_xy, sub)
        for axis in (0, 1):
            for sign in (1.0, -1.0):
                p_off, p_xy = _clip_halfplane(p_off, p_xy, axis, sign, s[:, axis] + sign * h)
        if attempt == 0:
            # cells crossed by one straight piece only: cell ∩ its inner half-plane, in numpy
            # (kept as arrays when inside the box below and counter-clockwise, as GEOS
            # would orient them; the others go to GEOS)
            fast, f_off, f_xy = _clip_single_piece(p_off, p_xy, rp, scale)
            if len(fast):
                lo = R.rows(s, fast) - h[fast, None] * (1 - 1e-9)
                hi = R.rows(s, fast) + h[fast, None] * (1 - 1e-9)
                good = (np.all(np.minimum.reduceat(f_xy, f_off[:-1], axis=0) > lo, 1)
                        & np.all(np.maximum.reduceat(f_xy, f_off[:-1], axis=0) < hi, 1)
                        & (R.areas(f_off, f_xy) > 0))
                g = np.flatnonzero(good)
                fast_cells = todo[fast[g]]
                fast_xy = R.rows(f_xy, R.take(f_off, g))
                fast_off = np.r_[0, np.cumsum(np.diff(f_off)[g])]
                slow = np.ones(len(todo), bool)
                slow[fast[g]] = False
                keep = np.flatnonzero(slow)
                sub_off = np.r_[0, np.cumsum(np.diff(p_off)[keep])]
                p_xy = R.rows(p_xy, R.take(p_off, keep))
                p_off = sub_off
                todo, s, h = todo[keep], R.rows(s, keep), h[keep]
                if len(todo) == 0:
                    break
        pre = shapely.polygons(shapely.linearrings(
            p_xy, indices=np.repeat(np.arange(len(todo)), np.diff(p_off))))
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
    is_slow = np.ones(nb, bool)
    is_slow[fast_cells] = False
    sl = np.flatnonzero(is_slow)
    res = shapely.orient_polygons(np.asarray(result[sl]), exterior_cw=False)
    kinds = np.full(nb, int(shapely.GeometryType.POLYGON))
    kinds[sl] = shapely.get_type_id(res)
    split = kinds != shapely.GeometryType.POLYGON
    if exact is not None and split.any():
        # a cell from an uncertified star may be too large and reach another part of the
        # region: not an error, the caller redoes it with a larger halo
        retry = split & ~exact
        r_s = retry[sl]
        res[r_s] = shapely.box(*(seeds[sl[r_s]] - 1.0).T, *(seeds[sl[r_s]] + 1.0).T)
        split &= exact
    holed_all = np.zeros(nb, bool)
    holed_all[sl] = shapely.get_num_interior_rings(res) > 0
    redo = np.zeros(nb, bool)
    if exact is not None and holed_all.any():
        # an uncertified star's cell may be too large and hold a hole: redone, as split ones
        redo = holed_all & ~exact
        r_s = redo[sl]
        res[r_s] = shapely.box(*(seeds[sl[r_s]] - 1.0).T, *(seeds[sl[r_s]] + 1.0).T)
        holed_all &= exact
    ok = (exact | ((kinds == shapely.GeometryType.POLYGON) & ~redo)) \
        if exact is not None else np.ones(nb, bool)
    holed = np.flatnonzero(holed_all[sl])
    if len(holed):
        i = int(sl[holed[0]])
        raise GeometryError(
            f"region {rp.name!r}: the cell of seed {int(b_ids[i]) if b_ids is not None else i} "
            f"at ({seeds[i][0]:.6g}, {seeds[i][1]:.6g}) contains a whole hole; refine the "
            f"seeding near the hole (a spacing below the hole's size)")
    bad = np.flatnonzero(split)
    if len(bad):
        i = int(bad[0])
        raise GeometryError(
            f"region {rp.name!r}: the cell of seed {int(b_ids[i]) if b_ids is not None else i} "
            f"at ({seeds[i][0]:.6g}, {seeds[i][1]:.6g}) "
            f"is split or emptied by the boundary "
            f"({shapely.GeometryType(kinds[bad[0]]).name}); refine the seeding there")
    s_xy, s_idx = shapely.get_coordinates(shapely.get_exterior_ring(res), return_index=True)
    # drop the closing vertex of every ring
    last = np.r_[s_idx[1:] != s_idx[:-1], True] if len(s_idx) else np.zeros(0, bool)
    s_xy, s_idx = s_xy[~last], s_idx[~last]
    cnt = np.zeros(nb, np.int64)
    cnt[sl] = np.bincount(s_idx, minlength=len(sl))
    cnt[fast_cells] = np.diff(fast_off)
    c_off = np.r_[0, np.cumsum(cnt)]
    coords = np.empty((int(c_off[-1]), 2))
    R.set_rows(coords, R.ranges(c_off[sl], cnt[sl]), s_xy)
    R.set_rows(coords, R.ranges(c_off[fast_cells], cnt[fast_cells]), fast_xy)
    idx = np.repeat(np.arange(nb), cnt)
    # canonical start, as for the unclipped cells: the vertex of least angle around the seed
    # (GEOS starts its rings anywhere; the seeding's fan quadrature depends on the start)
    d = coords - R.rows(seeds, idx)
    first = np.lexsort((np.arctan2(d[:, 1], d[:, 0]), idx))[c_off[:-1]]
    loc = np.arange(len(coords)) - c_off[idx]
    src = c_off[idx] + (loc + (first - c_off[:-1])[idx]) % cnt[idx]
    return c_off, R.rows(coords, src), ok


def _clip_signed(off, xy, f, snap):
    """Clip ragged convex polygons to ``f <= 0``, ``f`` (one value per vertex) affine along
    the polygons' edges; ``snap(points, polygon)`` puts the new vertices exactly on the line."""
    n = len(off) - 1
    cell = R.owner(off)
    nxt = R.next_vertex(off)
    f_n = f[nxt]
    inside = f <= 0
    cross = ((f < 0) & (f_n > 0)) | ((f > 0) & (f_n < 0))
    if inside.all():
        return off, xy
    emit = inside.astype(np.int64) + cross
    pos = np.cumsum(emit) - emit
    out = np.empty((int(emit.sum()), 2))
    R.set_rows(out, pos[inside], R.rows(xy, inside))
    k = np.flatnonzero(cross)
    t = f[k] / (f[k] - f_n[k])
    xk = R.rows(xy, k)
    p = xk + t[:, None] * (R.rows(xy, nxt[k]) - xk)
    snap(p, cell[k])
    R.set_rows(out, pos[k] + inside[k], p)
    new_cnt = np.bincount(cell, emit, minlength=n).astype(np.int64)
    return np.r_[0, np.cumsum(new_cnt)], out


def _clip_halfplane(off, xy, axis, sign, c):
    """Clip ragged convex polygons to ``sign * x[axis] <= sign * c`` (one c per polygon)."""
    def snap(p, poly):
        p[:, axis] = c[poly]
    return _clip_signed(off, xy, sign * (xy[:, axis] - c[R.owner(off)]), snap)


def _clip_single_piece(off, xy, rp, scale):
    """The convex polygons (``off``, ``xy``) that at most one straight piece of the region
    enters (by more than 1e-9 ``scale``), and that one from outside to outside: the piece
    then cuts the polygon into two convex parts, the left one inside the region, so polygon
    ∩ region is polygon ∩ the piece's inner half-plane (or the whole polygon). Returns
    (their indices, offsets, vertices of the clipped polygons)."""
    n = len(off) - 1
    empty = (np.zeros(0, np.int64), np.zeros(1, np.int64), np.zeros((0, 2)))
    if n == 0:
        return empty
    tol = 1e-9 * scale
    a, b = rp.piece_start, rp.piece_end
    q_cell, q_piece = _piece_pairs(rp, off, xy, tol)
    # Cyrus-Beck: the parameter interval [t_in, t_out] of each piece inside each polygon
    cnt = np.diff(off)
    k_cnt = cnt[q_cell]
    pair = np.repeat(np.arange(len(q_cell)), k_cnt)
    v = R.take(off, q_cell)
    nxt = R.next_vertex(off)[v]
    xv = R.rows(xy, v)
    e = R.rows(xy, nxt) - xv
    nrm = np.stack([-e[:, 1], e[:, 0]], 1)                   # inward (left) normals
    p0 = R.rows(a, q_piece)
    d = R.rows(b, q_piece) - p0
    num = np.einsum("ij,ij->i", nrm, R.rows(p0, pair) - xv)
    den = np.einsum("ij,ij->i", nrm, R.rows(d, pair))
    with np.errstate(divide="ignore", invalid="ignore"):
        t = -num / den
    enter = np.where(den > 0, t, np.where((den == 0) & (num < 0), np.inf, -np.inf))
    leave = np.where(den < 0, t, np.inf)
    start = np.r_[0, np.cumsum(k_cnt)[:-1]]
    t_in = np.maximum.reduceat(enter, start) if len(enter) else np.zeros(0)
    t_out = np.minimum.reduceat(leave, start) if len(leave) else np.zeros(0)
    length = np.hypot(d[:, 0], d[:, 1])
    pen = (np.minimum(t_out, 1.0) - np.maximum(t_in, 0.0)) * length
    meets = pen > tol
    n_meet = np.bincount(q_cell[meets], minlength=n)
    # the one meeting piece enters and leaves (its ends outside, or on the boundary)
    dt = tol / np.maximum(length, 1e-300)
    through = meets & (t_in > -dt) & (t_out < 1.0 + dt)
    one = n_meet == 1
    cut = np.flatnonzero(through & one[q_cell])
    whole = np.flatnonzero(n_meet == 0)
    cells_cut = q_cell[cut]
    if len(cells_cut) + len(whole) == 0:
        return empty
    sub_off = np.r_[0, np.cumsum(cnt[cells_cut])]
    c_off, c_xy = _clip_line(sub_off, R.rows(xy, R.take(off, cells_cut)), R.rows(p0, cut),
                             R.rows(d, cut))
    w_off = np.r_[0, np.cumsum(cnt[whole])]
    cell = np.concatenate([cells_cut, whole])
    c_xy = np.concatenate([c_xy, R.rows(xy, R.take(off, whole))])
    c_off = np.r_[c_off, c_off[-1] + w_off[1:]]
    good = np.diff(c_off) >= 3
    if not good.all():
        c_xy = R.rows(c_xy, R.take(c_off, np.flatnonzero(good)))
        c_off = np.r_[0, np.cumsum(np.diff(c_off)[good])]
        cell = cell[good]
    return cell, c_off, c_xy


def _clip_line(off, xy, p0, d):
    """Clip ragged convex polygons to the left of the lines p0 + t d (one line each)."""
    cell = R.owner(off)
    rel = xy - R.rows(p0, cell)

    def snap(p, poly):          # points on an axis-parallel piece lie exactly on it (as GEOS)
        for ax in (0, 1):
            on = d[poly, ax] == 0
            p[on, ax] = p0[poly[on], ax]
    return _clip_signed(off, xy, -(d[cell, 0] * rel[:, 1] - d[cell, 1] * rel[:, 0]), snap)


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

"""Tiled Delaunay stars: the Voronoi cell of every seed from a Delaunay triangulation of
a small spatial tile (its core seeds plus a halo), certified against the seeds left out.

Qhull's cost per point grows with the point count (about 3.7 us at 3000 points, 7 at 1e5,
10-14 at 1e6 on random seeds, about 1.7x that on cocircular lattices), so the seeds are split
into tiles of at most ``TILE_SEEDS`` (binary space partition on Morton-code prefixes) and
each tile is triangulated with the seeds of its bounding box grown by a halo of ``HALO``
local spacings, plus the global far frame. The *star* of a core seed (its triangles, sorted
by the angle of their circumcentres) is exact when every circumdisk of the star lies inside
the grown box: no seed left out can then be inside it, so these triangles are Delaunay for
the whole set. A boundary cell whose star is not certified (a hull seed with frame triangles,
a cell reaching across a concave bay) is exact once clipped if the disk through the seed
around every vertex of the clipped cell lies inside the box (:func:`disk_inside`: the clipped
cell is then inside every bisector with a seed left out). Other seeds are redone with twice
the halo; the fourth round triangulates all seeds. No jitter: the coordinates are the seeds'
own, so lattices stay exact. Cocircular seeds may get the other diagonal in a tile than in a
global triangulation; both give the same cells up to round-off (coincident circumcentres are
merged) and zero-length links that are dropped either way.

Delaunay engine (:func:`engine`): Shewchuk's Triangle when the optional ``triangle`` package
is installed (``pip install 'dem-static[fast]'``; exact predicates, about 1 us per point at
any count, so its tiles are larger: :data:`TRIANGLE_TILE_SEEDS`), else scipy's Qhull. The
module constant :data:`ENGINE` (default from the environment variable ``DEM_DELAUNAY``:
``auto``, ``triangle`` or ``qhull``) forces either. Both give counter-clockwise triangles
with the neighbour opposite each corner and leave duplicate points out, so the cells are the
same up to round-off (tests/test_meshing_engines.py).

Loops run over tiles and rounds only, never over seeds or triangles.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np
import shapely
from scipy.spatial import Delaunay

from . import _timer
from . import ragged as R

try:                                   # Shewchuk's Triangle (optional: the "fast" extra)
    import triangle as _triangle
except ImportError:                    # pragma: no cover - depends on the environment
    _triangle = None

QHULL_OPTIONS = "Qbb Qc Qz Q12 Qt"
#: Delaunay engine: "auto" (Triangle if installed, else Qhull), "triangle" or "qhull";
#: the environment variable DEM_DELAUNAY sets the default
ENGINE = os.environ.get("DEM_DELAUNAY", "auto").strip().lower() or "auto"
TILE_SEEDS = 3000        # target core seeds per tile (Qhull)
TRIANGLE_TILE_SEEDS = 50000   # with Triangle (its cost per point does not grow with the
                              # count; tiles only keep the star arrays in cache at 1e6)
HALO = 2.5               # halo width in local spacings (first round)
MARGIN = 1e-6            # relative safety margin of the disk-in-box test


def frame_points(poly_xy: np.ndarray) -> np.ndarray:
    """48 far points on a circle of 4x the region's half size around its box centre."""
    lo, hi = poly_xy.min(0), poly_xy.max(0)
    c, r = 0.5 * (lo + hi), 0.5 * float(np.max(hi - lo)) + 1e-300
    ang = np.linspace(0, 2 * np.pi, 48, endpoint=False)
    return c + 4.0 * r * np.stack([np.cos(ang), np.sin(ang)], 1)


def engine() -> str:
    """The Delaunay engine in use: "triangle" or "qhull" (from :data:`ENGINE`)."""
    e = ENGINE
    if e not in ("auto", "triangle", "qhull"):
        raise ValueError(f"Delaunay engine must be 'auto', 'triangle' or 'qhull', got {e!r}")
    if e == "triangle" and _triangle is None:
        raise ImportError("the Delaunay engine 'triangle' needs the triangle package "
                          "(pip install 'dem-static[fast]')")
    if e == "auto":
        return "triangle" if _triangle is not None else "qhull"
    return e


def tile_target() -> int:
    """Default core seeds per tile for the engine in use."""
    return TRIANGLE_TILE_SEEDS if engine() == "triangle" else TILE_SEEDS


def delaunay(pts: np.ndarray, which: str | None = None):
    """Delaunay triangulation of ``pts``: (triangles (T, 3) counter-clockwise, neighbours
    (T, 3): the triangle opposite each corner, -1 on the hull). Duplicate points are left
    out of every triangle by both engines."""
    which = engine() if which is None else which
    with _timer.stage("delaunay"):
        if which == "triangle":
            out = _triangle.triangulate({"vertices": pts}, "Qzn")
            return out["triangles"], out["neighbors"]
        dt = Delaunay(pts, qhull_options=QHULL_OPTIONS)
        return dt.simplices, dt.neighbors


def circumcentres(a, b, c):
    """Circumcentres of the triangles (a, b, c), each (T, 2)."""
    return _circ(a[:, 0], a[:, 1], b[:, 0], b[:, 1], c[:, 0], c[:, 1])


def tri_circumcentres(pts, tri):
    """Circumcentres of the triangles ``tri`` (T, 3) of ``pts``."""
    x = np.ascontiguousarray(pts[:, 0])[tri]
    y = np.ascontiguousarray(pts[:, 1])[tri]
    return _circ(x[:, 0], y[:, 0], x[:, 1], y[:, 1], x[:, 2], y[:, 2])


def _circ(ax, ay, bx, by, cx, cy):
    bx = bx - ax
    by = by - ay
    cx = cx - ax
    cy = cy - ay
    bb = bx * bx
    bb += by * by
    cc = cx * cx
    cc += cy * cy
    d = bx * cy
    d -= by * cx
    d *= 2.0
    out = np.empty((len(ax), 2))
    with np.errstate(divide="ignore", invalid="ignore"):
        ux = cy * bb
        ux -= by * cc
        ux /= d
        uy = bx * cc
        uy -= cx * bb
        uy /= d
    out[:, 0] = ax + ux
    out[:, 1] = ay + uy
    return out


# ------------------------------------------------------------------ tiles
@dataclass
class Tiles:
    """Leaves of a binary space partition of the seeds: core seeds
    ``order[start[k]:start[k+1]]``, their bounding box (``lo[k]``, ``hi[k]``) and local
    spacing ``h[k]``."""

    order: np.ndarray
    start: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    h: np.ndarray

    def __len__(self):
        return len(self.h)

    def of_seed(self, n: int) -> np.ndarray:
        tile = np.empty(n, np.int64)
        tile[self.order] = np.repeat(np.arange(len(self)), np.diff(self.start))
        return tile


def make_tiles(seeds: np.ndarray, tree, target: int = TILE_SEEDS, bits: int = 30) -> Tiles:
    """Leaves of at most ``target`` seeds, halving boxes alternately in y and x (the prefixes
    of the seeds' Morton codes: one sort, no per-level partitioning)."""
    n = len(seeds)
    lo = seeds.min(0)
    size = float(np.ptp(seeds, axis=0).max()) * (1 + 1e-9) + 1e-300
    m = 1 << (bits // 2)
    ij = np.clip(((seeds - lo) / size * m).astype(np.int64), 0, m - 1)
    code = _spread(ij[:, 0]) | (_spread(ij[:, 1]) << 1)
    order = np.argsort(code, kind="stable")
    code = code[order]
    firsts = []
    prefix = np.zeros(1, np.int64)
    for level in range(bits + 1):
        shift = bits - level
        a = np.searchsorted(code, prefix << shift)
        b = np.searchsorted(code, (prefix + 1) << shift)
        cnt = b - a
        leaf = (cnt <= target) | (level == bits)
        firsts.append(a[leaf & (cnt > 0)])
        prefix = (2 * prefix[~leaf & (cnt > 0)][:, None] + np.arange(2)).ravel()
        if len(prefix) == 0:
            break
    start = np.sort(np.concatenate(firsts))
    start = np.r_[start, n]
    xs = R.rows(seeds, order)
    t_lo = np.minimum.reduceat(xs, start[:-1], axis=0)
    t_hi = np.maximum.reduceat(xs, start[:-1], axis=0)
    # local spacing: a high quantile of nearest-neighbour distances of a sample of each tile
    step = max(1, target // 64)
    samp = np.arange(0, n, step)
    d = tree.query(xs[samp], k=2)[0][:, 1]
    tile_of = np.searchsorted(start, samp, side="right") - 1
    o = np.lexsort((d, tile_of))
    d, tile_of = d[o], tile_of[o]
    s0 = np.searchsorted(tile_of, np.arange(len(start) - 1))
    s1 = np.searchsorted(tile_of, np.arange(len(start) - 1), side="right")
    q = d[np.clip(s0 + ((s1 - s0 - 1) * 0.9).astype(np.int64), 0, len(d) - 1)]
    h = np.where(s1 > s0, q, np.median(d))
    return Tiles(order, start, t_lo, t_hi, h)


def _spread(x):
    x = x & 0xFFFF
    x = (x | (x << 8)) & 0x00FF00FF
    x = (x | (x << 4)) & 0x0F0F0F0F
    x = (x | (x << 2)) & 0x33333333
    x = (x | (x << 1)) & 0x55555555
    return x


# ------------------------------------------------------------------ stars
@dataclass
class Round:
    """Cells of a set of seeds from their stars, in tile order (not sorted).

    ``seed`` the seeds, ``offsets``/``verts`` their cells (circumcentres by angle, duplicate
    vertices merged), ``exact`` the star is certified, ``boundary`` a vertex is not strictly
    inside the region or a polygon vertex is nearest to the seed, ``far`` the distance to the
    farthest real Delaunay neighbour (at most 4x the nearest one; sizes the clipping box;
    boundary cells only, 0 elsewhere),
    ``box_c``/``box_r`` the tile box (centre, half sides); ``links`` (a, b, end0, end1): the
    Delaunay edges a < b of exact interior stars.
    """

    seed: np.ndarray
    offsets: np.ndarray
    verts: np.ndarray
    exact: np.ndarray
    boundary: np.ndarray
    far: np.ndarray
    box_c: np.ndarray
    box_r: np.ndarray
    links: tuple
    short: np.ndarray      # seeds with fewer than 3 triangles (duplicates)


def stars(seeds, frame, polygon, at_vertex, eps, tiles: Tiles | None, want: np.ndarray,
          halo: float, tree=None, links: bool = True) -> Round:
    """Cells of the seeds ``want`` from tile triangulations (``tiles`` None: one Qhull of
    all seeds, every star exact)."""
    n = len(seeds)
    parts = []
    if tiles is None:
        parts.append(_tile_stars(seeds, frame, polygon, at_vertex, eps, np.arange(n), want,
                                 np.zeros(2), np.full(2, np.inf), links))
    else:
        tile_of = tiles.of_seed(n)[want]
        srt = np.argsort(tile_of, kind="stable")
        t_ids, t_start = np.unique(tile_of[srt], return_index=True)
        t_start = np.r_[t_start, len(want)]
        for k, t in enumerate(t_ids):
            core = np.sort(want[srt[t_start[k]:t_start[k + 1]]])
            # the box of the wanted seeds (a whole tile in the first round, a few seeds in
            # a retry), grown by the halo
            sc = R.rows(seeds, core)
            lo, hi = sc.min(0), sc.max(0)
            c = 0.5 * (lo + hi)
            r = 0.5 * (hi - lo) + halo * tiles.h[t]
            idx = np.asarray(tree.query_ball_point(c, float(r.max()), p=np.inf,
                                                   return_sorted=False), np.int64)
            idx = np.sort(idx[np.all(np.abs(R.rows(seeds, idx) - c) <= r, axis=1)])
            parts.append(_tile_stars(seeds, frame, polygon, at_vertex, eps, idx, core, c, r,
                                     links))
    if len(parts) == 1:
        return parts[0]
    cnt = np.concatenate([np.diff(p.offsets) for p in parts])

    def cat(name):
        return np.concatenate([getattr(p, name) for p in parts])

    lk = tuple(np.concatenate([p.links[k] for p in parts]) for k in range(4)) if links \
        else None
    return Round(cat("seed"), np.r_[0, np.cumsum(cnt)], cat("verts"), cat("exact"),
                 cat("boundary"), cat("far"), cat("box_c"), cat("box_r"), lk, cat("short"))


def _tile_stars(seeds, frame, polygon, at_vertex, eps, idx, core, centre, r, links) -> Round:
    """Cells of the seeds ``core`` from the Delaunay triangulation of ``seeds[idx]`` + frame
    (``idx`` and ``core`` ascending, ``core`` a subset of ``idx``)."""
    m = len(idx)
    own = R.rows(seeds, idx)
    pts = np.concatenate([own, frame])
    # the engines decide on coordinates relative to the tile (Qhull's precision thresholds
    # scale with the coordinates' magnitude: ~1e-13 of 15 m would misjudge near-cocircular
    # quads of 1 mm seeds); the circumcentres below use the seeds' own coordinates
    tri, neighbors = delaunay(pts - 0.5 * (own.min(0) + own.max(0)))
    s = len(core)
    with _timer.stage("stars"):
        return _stars_of(seeds, pts, m, tri, neighbors, polygon, at_vertex, eps, idx, core,
                         centre, r, links)


# flat corner index 3 t + c -> the next (c + 1) / previous (c + 2) corner of triangle t
_NEXT = np.array([1, 1, -2])
_PREV = np.array([2, -1, -1])


def _stars_of(seeds, pts, m, tri, neighbors, polygon, at_vertex, eps, idx, core, centre, r,
              links) -> Round:
    s = len(core)
    tiled = bool(np.all(np.isfinite(r)))
    whole = s == m                   # every seed of the triangulation wanted: core == idx
    ident = whole and (m == 0 or idx[-1] == m - 1)      # ... and idx == arange(m)
    # corner -> local core rank (-1: not a wanted seed); incidences of wanted seeds
    tri_flat = tri.ravel()
    if whole:
        loc_core = np.arange(s)
        flat = np.flatnonzero(tri_flat < m)
        r_inc = tri_flat[flat].astype(np.int64)
        p_inc = r_inc
    else:
        loc_core = np.searchsorted(idx, core)
        rank = np.full(len(pts), -1, np.int64)
        rank[loc_core] = np.arange(s)
        r_flat = rank[tri_flat]
        flat = np.flatnonzero(r_flat >= 0)
        r_inc = r_flat[flat]
        del r_flat
        p_inc = tri_flat[flat]
    inc_t = flat // 3
    if len(idx) > 2 * s:
        used = np.zeros(len(tri), bool)
        used[inc_t] = True
        used = np.flatnonzero(used)
        circ = np.empty((len(tri), 2))
        R.set_rows(circ, used, tri_circumcentres(pts, R.rows(tri, used)))
    else:
        used = None
        circ = tri_circumcentres(pts, tri)
    # by seed, then by angle: one sort of the key rank + angle / 2 pi in [rank, rank + 1)
    # (resolution 2 pi * s / 2^52 rad: 1.5e-9 rad at 10^6 seeds)
    d = R.rows(circ, inc_t)
    d -= R.rows(pts, p_inc)
    del p_inc
    key = np.arctan2(d[:, 1], d[:, 0])
    key *= 1.0 / (2.0 * np.pi * (1 + 1e-12))
    key += 0.5
    key += r_inc
    o = np.argsort(key)
    del key
    if tiled:
        # certified star: the disk around every vertex through the seed (radius |d|) lies
        # inside the tile box; the gap to the box is a property of the triangle
        gap = np.abs(circ - centre)
        np.subtract(r, gap, out=gap)
        gap = np.fmin(gap[:, 0], gap[:, 1])
        np.multiply(d, d, out=d)
        rho = np.sqrt(d[:, 0] + d[:, 1])
        rho *= 1 + MARGIN
        exact = np.ones(s, bool)
        exact[r_inc[gap[inc_t] <= rho]] = False
        del gap, rho
    else:
        exact = np.ones(s, bool)
    del d
    cnt = np.bincount(r_inc, minlength=s)
    del r_inc
    flat = flat[o]
    inc_t = flat // 3
    start = np.r_[0, np.cumsum(cnt)]
    grp = np.repeat(np.arange(s), cnt)
    # triangles used: inside test once per triangle
    if used is None:
        tri_in = shapely.contains_xy(polygon, circ[:, 0], circ[:, 1])
    else:
        tri_in = np.zeros(len(tri), bool)
        tri_in[used] = shapely.contains_xy(polygon, circ[used, 0], circ[used, 1])
    vert = R.rows(circ, inc_t)
    boundary = at_vertex[core].copy()
    boundary[grp[~tri_in[inc_t]]] = True
    # boundary cells: distance to the farthest real Delaunay neighbour, at most 4x the
    # nearest one (cells reaching across an empty concave bay have far neighbours but a
    # small clipped part); it sizes the clipping box
    far = np.zeros(s)
    bnd = np.flatnonzero(boundary)
    if len(bnd):
        fs = flat[R.take(start, bnd)]
        b = tri_flat[fs + _NEXT[fs % 3]]          # the seed after the owner in its triangle
        real = b < m
        dist = np.hypot(*(pts[loc_core[np.repeat(bnd, cnt[bnd])]]
                          - pts[np.minimum(b, m - 1)]).T)
        b_start = np.r_[0, np.cumsum(cnt[bnd])][:-1]
        f = np.maximum.reduceat(np.where(real, dist, 0.0), b_start)
        near = np.minimum.reduceat(np.where(real, dist, np.inf), b_start)
        far[bnd] = np.minimum(f, 4.0 * near)
    lk = None
    if links:
        # Delaunay edges (owner, b) of exact interior stars, once: from the lower seed
        inner = exact & ~boundary
        e = np.flatnonzero(inner[grp])
        fe = flat[e]
        c_e = fe % 3
        g_b = tri_flat[fe + _NEXT[c_e]].astype(np.int64)
        g_a = grp[e] if whole else loc_core[grp[e]]
        keep = (g_b > g_a) & (g_b < m)
        if whole and not tiled:
            # one global triangulation, every seed wanted: its boundary flags are final, so
            # the links to clipped cells are dropped here
            keep &= ~boundary[np.minimum(g_b, m - 1)]
        e, g_a, g_b, fe, c_e = e[keep], g_a[keep], g_b[keep], fe[keep], c_e[keep]
        t2 = neighbors.ravel()[fe + _PREV[c_e]]       # across the edge (owner, b)
        ends = R.rows(vert, e), R.rows(circ, t2)
        lk = (g_a, g_b, *ends) if ident else (idx[g_a], idx[g_b], *ends)
    off, verts = R.drop_duplicate_vertices(start, vert, eps)
    return Round(core, off, verts, exact, boundary, far,
                 np.broadcast_to(centre, (s, 2)).copy(), np.broadcast_to(r, (s, 2)).copy(), lk,
                 core[cnt < 3])


def disk_inside(owner_xy, verts, box_c, box_r) -> np.ndarray:
    """Per vertex: is the disk around it through its owner seed strictly inside the owner's
    tile box (centre ``box_c``, half sides ``box_r``)?"""
    rho = np.hypot(*(verts - owner_xy).T) * (1 + MARGIN)
    gap = box_r - np.abs(verts - box_c)
    return (gap[:, 0] > rho) & (gap[:, 1] > rho)

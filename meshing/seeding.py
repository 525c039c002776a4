"""Seed generators, chosen per region: lattice, random (+ Lloyd), layered and conforming.

Every seeding has the same small interface, used by :func:`meshing.tessellate`:

- ``size(default)``: its size field (its own ``h``, else the scene's default);
- ``breaks(scene, ri, size)``: extra chord breakpoints it asks of the region's edges
  ({scene edge index: parameters}; layered seeding: the column bisectors);
- ``generate(scene, ri, rp, size, rng)``: the seeds, strictly inside the region;
- ``relax(seeds, rp, size, fixed, keep_away)``: a smoothing pass (Lloyd for random seeds);
- ``owns_interfaces``: whether its seeds are mirrored across the region's interfaces in
  preference to the neighbour's (layered regions keep their layers).

Spacings are numbers or a :class:`~meshing.sizefield.SizeField`; randomness comes from a
seeded generator, so the same input gives the same seeds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely

from . import ragged as R
from .geometry import Arc, GeometryError, RegionPolygon, Scene, Segment, is_curved
from .sizefield import SizeField, as_size_field


def piece_tree(rp: RegionPolygon):
    """The STRtree of the region polygon's straight pieces (built once, kept on ``rp``)."""
    tree = getattr(rp, "_piece_tree", None)
    if tree is None:
        tree = shapely.STRtree(shapely.linestrings(np.stack([rp.piece_start, rp.piece_end], 1)))
        rp._piece_tree = tree
    return tree


def boundary_distance(rp: RegionPolygon, x: np.ndarray, within: float | None = None
                      ) -> np.ndarray:
    """Distance from points ``x`` to the region's boundary polygon (STRtree, vectorised).

    With ``within``, only distances below it are needed: points inside the region eroded
    by ``within`` get ``inf`` without a query (a nearest-piece search from deep inside a
    polygon of many pieces visits most of them)."""
    dist = np.full(len(x), np.inf)
    ask = np.ones(len(x), bool)
    if within is not None and within > 0 and len(x):
        core = shapely.buffer(rp.polygon, -1.02 * float(within))   # chords: a little more
        if not core.is_empty:
            ask = ~shapely.contains_xy(core, x[:, 0], x[:, 1])
    if ask.any():
        (_, _), dist[ask] = piece_tree(rp).query_nearest(shapely.points(x[ask]),
                                                         return_distance=True,
                                                         all_matches=False)
    return dist


def keep_inside(rp: RegionPolygon, x: np.ndarray, margin: np.ndarray | float) -> np.ndarray:
    """Points strictly inside the region and at least ``margin`` from its boundary."""
    if len(x) == 0:
        return x
    margin = np.broadcast_to(margin, (len(x),))
    # points inside the region eroded by the largest margin (a little more: GEOS rounds the
    # eroded corners with chords) keep without a distance query
    m_max = float(np.max(margin))
    keep = np.zeros(len(x), bool)
    if m_max > 0:
        core = shapely.buffer(rp.polygon, -1.02 * m_max)
        if not core.is_empty:
            keep = shapely.contains_xy(core, x[:, 0], x[:, 1])
    near = np.flatnonzero(~keep)
    if len(near):
        near = near[shapely.contains_xy(rp.polygon, x[near, 0], x[near, 1])]
    if len(near):
        keep[near] = boundary_distance(rp, x[near]) >= margin[near]
    return x[keep]


class Seeding:
    """The defaults of the seeding interface (module doc): the seeding's own ``h`` (else the
    scene's size field), no extra chord breakpoints, no smoothing, interfaces owned by the
    finer neighbour."""

    owns_interfaces = False

    def size(self, default: SizeField | None) -> SizeField:
        return _own_size(self, default)

    def breaks(self, scene: Scene, ri: int, size: SizeField) -> dict:
        return {}

    def relax(self, seeds, rp, size, fixed, keep_away=None) -> np.ndarray:
        return seeds


@dataclass(frozen=True)
class Lattice(Seeding):
    """Square or hexagonal lattice of spacing ``h``.

    With ``fit=True`` (default) the spacings are adjusted so that a whole number of rows and
    columns fills the region's bounding box, seeds half a spacing from its sides: on a
    rectangle the square lattice gives exact square (or nearly square) cells.
    """

    kind: str = "square"
    h: float | None = None
    fit: bool = True
    margin: float = 0.3

    def __post_init__(self):
        if self.kind not in ("square", "hex"):
            raise ValueError(f"lattice kind must be 'square' or 'hex', got {self.kind!r}")
        if self.h is not None and not (np.isfinite(self.h) and self.h > 0):
            raise ValueError(f"lattice spacing must be positive, got {self.h!r}")

    def generate(self, scene: Scene, ri: int, rp: RegionPolygon, size: SizeField,
                 rng) -> np.ndarray:
        h = self.h if self.h is not None else size.h_min
        lo, hi = rp.xy.min(0), rp.xy.max(0)
        w = hi - lo
        if self.kind == "square":
            hx, hy = h, h
        else:
            hx, hy = h, h * math.sqrt(3) / 2
        if self.fit:
            nx, ny = max(1, round(w[0] / hx)), max(1, round(w[1] / hy))
            hx, hy = w[0] / nx, w[1] / ny
        else:
            nx, ny = math.ceil(w[0] / hx) + 1, math.ceil(w[1] / hy) + 1
        i, j = np.meshgrid(np.arange(nx + 1), np.arange(ny), indexing="xy")
        x = (i + 0.5 + (0.5 * (j % 2) if self.kind == "hex" else 0.0)) * hx
        pts = lo + np.stack([x.ravel(), ((j + 0.5) * hy).ravel()], 1)
        return keep_inside(rp, pts, self.margin * min(hx, hy))


LLOYD = 10      # Lloyd iterations of every random seeding (2D, 3D, scenes and API) by default


@dataclass(frozen=True)
class RandomSeeding(Seeding):
    """Jittered hexagonal seeds at the local spacing, then ``lloyd`` Lloyd iterations.

    A graded size field is followed level by level (spacings h_min * 2^k, thinned inside each
    level), and the Lloyd centroids are weighted by the density h^-4, the CVT density whose
    cells have spacing h in 2D. ``seed`` seeds the random generator.
    """

    h: float | SizeField | None = None
    lloyd: int = LLOYD
    seed: int = 0
    jitter: float = 0.35
    margin: float = 0.3

    def __post_init__(self):
        if self.lloyd < 0 or int(self.lloyd) != self.lloyd:
            raise ValueError(f"lloyd must be a non-negative integer, got {self.lloyd!r}")
        if not (0 <= self.jitter < 0.5):
            raise ValueError(f"jitter must be in [0, 0.5), got {self.jitter!r}")

    def relax(self, seeds, rp, size, fixed, keep_away=None) -> np.ndarray:
        """``lloyd`` density-weighted Lloyd iterations, ``fixed`` seeds held."""
        return lloyd(seeds, rp, self.lloyd, size, fixed, keep_away) if self.lloyd else seeds

    def generate(self, scene: Scene, ri: int, rp: RegionPolygon, size: SizeField,
                 rng) -> np.ndarray:
        """Jittered hex lattices of spacing h_k = h_min 2^k, each thinned to the band
        h_k <= h(x) < 2 h_k (level 0: h(x) < 2 h_0) with probability (h_k / h(x))^2.

        Only lattice blocks whose spacing band can meet h(x) are visited (a quadtree per
        level, pruned with the Lipschitz bound of h and the region polygon), and every
        lattice point draws its jitter from a hash of (seed, level, i, j): the cost is
        linear in the seed count, and the seeds do not depend on the blocks visited. The
        hash key is the first draw of ``rng``.

        While all the level lattices together hold at most :data:`DENSE_CANDIDATES` points
        (small regions: every test and study scene so far), the lattices are drawn whole
        from ``rng`` instead, point by point as before the quadtree existed, so those meshes
        are unchanged."""
        f = size
        lo, hi = rp.xy.min(0), rp.xy.max(0)
        h_min = max(f.h_min, 1e-12)
        total = 0
        for level in range(40):
            hk = h_min * 2.0 ** level
            if level and hk > 2.0 * f.h_far:
                break
            total += (math.ceil((hi[0] - lo[0]) / hk) + 3) \
                * (math.ceil((hi[1] - lo[1]) / (hk * math.sqrt(3) / 2)) + 3)
            if total > DENSE_CANDIDATES:
                break
        if total <= DENSE_CANDIDATES:
            return self._generate_dense(rp, f, rng)
        lip = f.lipschitz
        if hasattr(rp.polygon, "prepare"):
            shapely.prepare(rp.polygon)
        key = int(rng.integers(0, 2 ** 63))
        out = []
        for level in range(40):
            hk = h_min * 2.0 ** level
            if level and hk > 2.0 * f.h_far:
                break
            band = (hk if level else -np.inf, 2.0 * hk)
            i, j = _band_lattice(f, lip, rp, lo, hi, hk, self.jitter, band)
            if len(i) == 0:
                continue
            u = _hash_uniforms(key, level, i, j, 3)
            x = lo + np.stack([(i + 0.5 * (j % 2)) * hk, j * hk * math.sqrt(3) / 2], 1)
            r = self.jitter * hk * np.sqrt(u[0])
            a = 2 * np.pi * u[1]
            x += np.stack([r * np.cos(a), r * np.sin(a)], 1)
            hx = f(x)
            keep = (hx >= band[0]) & (hx < band[1]) & (u[2] < np.clip((hk / hx) ** 2, 0, 1))
            out.append(x[keep])
        pts = np.concatenate(out) if out else np.zeros((0, 2))
        return keep_inside(rp, pts, self.margin * f(pts))


    def _generate_dense(self, rp, f, rng):
        """The whole lattice of every level, jittered and thinned with ``rng``: cost
        (extent / h_min)^2 (small regions only, see :meth:`generate`)."""
        lo, hi = rp.xy.min(0), rp.xy.max(0)
        h_min = max(f.h_min, 1e-12)
        out = []
        for level in range(40):
            hk = h_min * 2.0 ** level
            if level and hk > 2.0 * f.h_far:
                break
            nx = math.ceil((hi[0] - lo[0]) / hk) + 2
            ny = math.ceil((hi[1] - lo[1]) / (hk * math.sqrt(3) / 2)) + 2
            i, j = np.meshgrid(np.arange(-1, nx), np.arange(-1, ny), indexing="xy")
            x = lo + np.stack([((i + 0.5 * (j % 2)) * hk).ravel(),
                               (j * hk * math.sqrt(3) / 2).ravel()], 1)
            r = self.jitter * hk * np.sqrt(rng.random(len(x)))
            a = 2 * np.pi * rng.random(len(x))
            x = x + np.stack([r * np.cos(a), r * np.sin(a)], 1)
            hx = f(x)
            band = (hx >= hk) & (hx < 2 * hk) if level else (hx < 2 * hk)
            p_keep = np.clip((hk / hx) ** 2, 0, 1)
            x = x[band & (rng.random(len(x)) < p_keep)]
            out.append(x)
        pts = np.concatenate(out)
        return keep_inside(rp, pts, self.margin * f(pts))


#: largest lattice point count (all levels) drawn whole by RandomSeeding (see generate)
DENSE_CANDIDATES = 65536

#: lattice points per side of a leaf block of :func:`_band_lattice`
BLOCK = 16


def _band_lattice(f, lip, rp, lo, hi, hk, jitter, band):
    """Indices (i, j) of the hex lattice of spacing ``hk`` (origin ``lo``, i in [-1, nx),
    j in [-1, ny)) in the blocks where h(x) may lie in ``band``: a quadtree on the index
    box, a node kept while f(centre) -+ lip * (its half diagonal + jitter) meets the band
    and its box meets the region. Sorted by (j, i)."""
    dy = hk * math.sqrt(3) / 2
    nx = math.ceil((hi[0] - lo[0]) / hk) + 2
    ny = math.ceil((hi[1] - lo[1]) / dy) + 2
    # nodes: index boxes [i0, i1) x [j0, j1)
    i0, i1 = np.array([-1]), np.array([nx])
    j0, j1 = np.array([-1]), np.array([ny])
    leaves = []
    for _ in range(64):
        if len(i0) == 0:
            break
        # coordinate box of the node's points (with the odd-row shift and the jitter)
        bx0 = lo[0] + i0 * hk - jitter * hk
        bx1 = lo[0] + (i1 - 0.5) * hk + jitter * hk
        by0 = lo[1] + j0 * dy - jitter * hk
        by1 = lo[1] + (j1 - 1) * dy + jitter * hk
        c = np.stack([0.5 * (bx0 + bx1), 0.5 * (by0 + by1)], 1)
        rho = 0.5 * np.hypot(bx1 - bx0, by1 - by0)
        fc = f(c)
        ok = (fc - lip * rho < band[1]) & (fc + lip * rho >= band[0])
        big = np.maximum(i1 - i0, j1 - j0) > BLOCK
        # prune boxes outside the region (only worth a shapely call on large nodes)
        test = ok & big
        if test.any():
            boxes = shapely.box(bx0[test], by0[test], bx1[test], by1[test])
            ok[np.flatnonzero(test)] = shapely.intersects(rp.polygon, boxes)
        leaf = ok & ~big
        if leaf.any():
            leaves.append((i0[leaf], i1[leaf], j0[leaf], j1[leaf]))
        s = ok & big
        i0, i1, j0, j1 = i0[s], i1[s], j0[s], j1[s]
        im = (i0 + i1) // 2
        jm = (j0 + j1) // 2
        i0, i1 = np.concatenate([i0, im, i0, im]), np.concatenate([im, i1, im, i1])
        j0, j1 = np.concatenate([j0, j0, jm, jm]), np.concatenate([jm, jm, j1, j1])
        keep = (i1 > i0) & (j1 > j0)
        i0, i1, j0, j1 = i0[keep], i1[keep], j0[keep], j1[keep]
    if not leaves:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    i0, i1, j0, j1 = (np.concatenate([lv[k] for lv in leaves]) for k in range(4))
    wi, wj = i1 - i0, j1 - j0
    cnt = wi * wj
    node = np.repeat(np.arange(len(cnt)), cnt)
    loc = np.arange(int(cnt.sum())) - np.repeat(np.r_[0, np.cumsum(cnt)[:-1]], cnt)
    ii = i0[node] + loc % wi[node]
    jj = j0[node] + loc // wi[node]
    o = np.lexsort((ii, jj))
    return ii[o], jj[o]


def _mix64(z):
    """splitmix64 finaliser (uint64 arrays, wrapping arithmetic)."""
    z = z ^ (z >> np.uint64(30))
    z = z * np.uint64(0xBF58476D1CE4E5B9)
    z = z ^ (z >> np.uint64(27))
    z = z * np.uint64(0x94D049BB133111EB)
    return z ^ (z >> np.uint64(31))


def _hash_uniforms(seed, level, i, j, k):
    """``k`` arrays of uniforms in [0, 1), one value per lattice point (i, j), from a hash of
    (seed, level, i, j): the same point always gets the same numbers."""
    with np.errstate(over="ignore"):
        base = _mix64(np.uint64(int(seed) & (2 ** 64 - 1)) ^ np.uint64(0x9E3779B97F4A7C15)
                      * np.uint64(level + 1))
        key = _mix64(base ^ _mix64((i.astype(np.int64).view(np.uint64) << np.uint64(32))
                                   ^ (j.astype(np.int64).view(np.uint64)
                                      & np.uint64(0xFFFFFFFF))))
        out = []
        for m in range(k):
            z = _mix64(key + np.uint64(0x9E3779B97F4A7C15) * np.uint64(m + 1))
            out.append((z >> np.uint64(11)).astype(np.float64) * (1.0 / 2 ** 53))
    return out


@dataclass(frozen=True)
class Layered(Seeding):
    """Seeds in ``layers`` layers parallel to two opposite sides of a 4-edged region.

    ``sides`` are the indices of the two side edges in the region's edge list (the other two
    are its ends): two concentric arcs (a shell: layers at constant radius, columns on radial
    lines) or two segments (a beam). Columns are spaced along the sides by ``h`` (number or
    SizeField, default the scene's) measured on the mid-curve; the first and last columns sit
    half a spacing from the ends. The side arcs are cut into chords at the bisectors between
    columns, so every outer cell has one straight free face whose centroid is the foot of the
    perpendicular from its seed (uniform spacing) or close to it (graded).
    """

    layers: int
    h: float | SizeField | None = None
    sides: tuple[int, int] = (1, 3)

    def __post_init__(self):
        if int(self.layers) != self.layers or self.layers < 1:
            raise ValueError(f"layers must be a positive integer, got {self.layers!r}")

    def _frame(self, scene: Scene, ri: int):
        region = scene.regions[ri]
        if region.holes:
            raise GeometryError(f"region {region.name!r}: layered seeding needs a four-sided "
                                f"region without holes; seed a region with holes with type = "
                                f"\"conforming\" or \"random\"")
        if len(region.edges) != 4:
            raise GeometryError(f"region {region.name!r}: layered seeding needs exactly 4 "
                                f"edges (side, end, side, end), got {len(region.edges)}")
        a, b = self.sides
        if sorted((a % 4, b % 4)) not in ([0, 2], [1, 3]):
            raise GeometryError(f"region {region.name!r}: layered sides must be opposite "
                                f"edges, got {self.sides}")
        ea, eb = region.edges[a], region.edges[b]
        polar = isinstance(ea, Arc) and isinstance(eb, Arc)
        if polar:
            if math.dist(ea.center, eb.center) > scene.tol or \
                    abs(ea.sweep + eb.sweep) > 1e-9 * abs(ea.sweep):
                raise GeometryError(f"region {region.name!r}: layered arcs must be concentric "
                                    f"with opposite equal sweeps")
        elif not (isinstance(ea, Segment) and isinstance(eb, Segment)):
            raise GeometryError(f"region {region.name!r}: layered sides must be two arcs or "
                                f"two segments")
        return region, ea, eb, polar

    def columns(self, scene: Scene, ri: int, size: SizeField) -> np.ndarray:
        """Column parameters s_j in (0, 1) along side ``sides[0]``."""
        region, ea, eb, polar = self._frame(scene, ri)
        f = as_size_field(self.h) if self.h is not None else size
        n_samp = int(min(2e6, max(2000, 16 * self._mid_length(ea, eb, polar) / f.h_min)))
        s = np.linspace(0, 1, n_samp + 1)
        mid = self._mid(ea, eb, polar, s)
        seg = np.hypot(*np.diff(mid, axis=0).T)
        hm = f(0.5 * (mid[1:] + mid[:-1]))
        cum = np.r_[0, np.cumsum(seg / hm)]
        m = max(1, int(round(cum[-1])))
        return np.interp((np.arange(m) + 0.5) * cum[-1] / m, cum, s)

    owns_interfaces = True

    def breaks(self, scene: Scene, ri: int, size: SizeField) -> dict:
        """The side edges cut into chords at the column bisectors: {scene edge: params}."""
        s = self.columns(scene, ri, size)
        mid = 0.5 * (s[1:] + s[:-1])
        out = {}
        for k, t in ((self.sides[0], mid), (self.sides[1], 1 - mid)):
            si, rev = scene.region_edges[ri][k]
            out.setdefault(si, []).append(1 - t if rev else t)
        return out

    def generate(self, scene: Scene, ri: int, rp: RegionPolygon, size: SizeField,
                 rng) -> np.ndarray:
        region, ea, eb, polar = self._frame(scene, ri)
        s = self.columns(scene, ri, size)
        t = (np.arange(self.layers) + 0.5) / self.layers
        S, T = np.meshgrid(s, t, indexing="ij")
        S, T = S.ravel(), T.ravel()
        if polar:
            rho = ea.radius + T * (eb.radius - ea.radius)
            ang = ea.start_angle + S * ea.sweep
            return np.asarray(ea.center) + rho[:, None] * np.stack([np.cos(ang), np.sin(ang)], 1)
        return (1 - T)[:, None] * ea.points(S) + T[:, None] * eb.points(1 - S)

    @staticmethod
    def _mid(ea, eb, polar, s):
        if polar:
            r = 0.5 * (ea.radius + eb.radius)
            ang = ea.start_angle + s * ea.sweep
            return np.asarray(ea.center) + r * np.stack([np.cos(ang), np.sin(ang)], 1)
        return 0.5 * (ea.points(s) + eb.points(1 - s))

    @staticmethod
    def _mid_length(ea, eb, polar):
        return 0.5 * (ea.length + eb.length)


def _own_size(seeding, default) -> SizeField:
    if seeding.h is not None:
        return as_size_field(seeding.h)
    if default is None:
        raise GeometryError(f"{type(seeding).__name__} seeding has no spacing: give h or a "
                            f"scene size field")
    return as_size_field(default)


def lloyd(seeds: np.ndarray, rp: RegionPolygon, iterations: int, size: SizeField,
          fixed: np.ndarray | None = None, keep_away=None) -> np.ndarray:
    """Density-weighted Lloyd iterations (density h^-4) with some seeds held fixed.

    ``keep_away(x, movable)`` may push moved seeds back out of a protected band.
    """
    from .voronoi import clipped_voronoi
    seeds = seeds.copy()
    fixed = np.zeros(len(seeds), bool) if fixed is None else fixed
    rp = _coarse_for_lloyd(rp, size.h_min, len(seeds))
    for _ in range(iterations):
        cells = clipped_voronoi(seeds, rp, faces=False)
        c = weighted_centroids(cells.offsets, cells.vertices, lambda x: size(x) ** -4.0)
        move = ~fixed
        seeds[move] = c[move]
        if keep_away is not None:
            seeds = keep_away(seeds, move)
    return seeds


#: A boundary with more than this many vertices per seed is simplified (to within
#: :data:`LLOYD_SIMPLIFY` x the smallest spacing) for the Lloyd iterations only
LLOYD_VERTICES_PER_SEED = 4.0
LLOYD_SIMPLIFY = 1e-3


def _coarse_for_lloyd(rp, h_min, n_seeds):
    """``rp`` itself, or for a boundary of many more vertices than seeds (a polyline of
    10^5 points) its simplification to within 1e-3 h_min, enough for centroids: the clipping
    of every Lloyd iteration then does not run over all the vertices (the final cells are
    clipped to the exact polygon)."""
    if len(rp.xy) <= LLOYD_VERTICES_PER_SEED * max(n_seeds, 1):
        return rp
    simple = shapely.simplify(rp.polygon, LLOYD_SIMPLIFY * h_min, preserve_topology=True)
    if not isinstance(simple, shapely.Polygon) or simple.is_empty or not simple.is_valid:
        return rp
    simple = shapely.orient_polygons(simple, exterior_cw=False)
    rings = [np.asarray(simple.exterior.coords)[:-1]] + \
        [np.asarray(r.coords)[:-1] for r in simple.interiors]
    off = np.r_[0, np.cumsum([len(r) for r in rings])]
    xy = np.concatenate(rings)
    return RegionPolygon(rp.name, xy, np.zeros(len(xy), np.int64), simple, off)


def weighted_centroids(offsets, verts, density) -> np.ndarray:
    """Centroids of convex ragged polygons weighted by ``density``: one point per triangle of
    the fan from the vertex mean (so the result does not depend on the starting vertex)."""
    n = len(offsets) - 1
    counts = np.diff(offsets)
    cell = np.repeat(np.arange(n), counts)
    nxt = R.next_vertex(offsets)
    apex = np.stack([np.bincount(cell, verts[:, k], n) for k in range(2)], 1) / counts[:, None]
    v0, v1, v2 = apex[cell], verts, verts[nxt]
    area = 0.5 * ((v1[:, 0] - v0[:, 0]) * (v2[:, 1] - v0[:, 1])
                  - (v2[:, 0] - v0[:, 0]) * (v1[:, 1] - v0[:, 1]))
    cen = (v0 + v1 + v2) / 3.0
    w = area * density(cen)
    tot = np.bincount(cell, w, minlength=n)
    return np.stack([np.bincount(cell, w * cen[:, 0], minlength=n),
                     np.bincount(cell, w * cen[:, 1], minlength=n)], 1) / tot[:, None]


@dataclass(frozen=True)
class Conforming(Seeding):
    """Boundary-conforming seeds for any region: a row along every outer edge, then an
    interior fill.

    Each outer edge (segment or arc) gets a row of seeds at distance h/2 inside it, spaced
    by the local h along the edge (the first and last half a spacing from the edge's ends).
    A row seed and its mirror image across the edge have the edge as their bisector (the
    idea of VoroCrust's mirrored pairs, Abdelkader et al. 2020), so the seed's cell meets the
    boundary in one free face whose centroid is the foot of the seed's perpendicular. Arcs are
    cut into chords at the bisectors between consecutive row seeds (one chord per boundary
    cell), as :class:`Layered` does for its sides. At a corner the two rows' end seeds closer
    than 0.6 h are merged into one corner seed (at a right angle: the point h/2 from both
    edges). Interior seeds (``interior = "random"``: graded jittered seeds, or ``"hex"``: a
    hexagonal lattice at the smallest spacing) are kept at least ``clear`` x h from the
    boundary, then ``lloyd`` density-weighted Lloyd iterations move them with the row held.
    Interface edges get no row: there the neighbour's or this region's seeds are mirrored
    (:func:`meshing.tessellate`).

    >>> from meshing import Scene, Region, Arc, Segment, tessellate
    >>> ring = [Segment((1, 0), (2, 0), "bottom"), Arc((0, 0), 2, 0, math.pi / 2, "outer"),
    ...         Segment((0, 2), (0, 1), "left"), Arc((0, 0), 1, math.pi / 2, 0, "inner")]
    >>> tess = tessellate(Scene([Region("ring", ring, seeding=Conforming(h=0.1))]))
    >>> k = tess.faces_with_tag("outer")
    >>> len(k) == len(np.unique(tess.face_cell[k]))      # one chord per boundary cell
    True
    """

    h: float | SizeField | None = None
    interior: str = "random"
    lloyd: int = LLOYD
    seed: int = 0
    clear: float = 0.9

    def __post_init__(self):
        if self.interior not in ("random", "hex"):
            raise ValueError(f"conforming interior must be 'random' or 'hex', got "
                             f"{self.interior!r}")
        if self.lloyd < 0 or int(self.lloyd) != self.lloyd:
            raise ValueError(f"lloyd must be a non-negative integer, got {self.lloyd!r}")
        if not (0.5 < self.clear <= 2.0):
            raise ValueError(f"clear must be in (0.5, 2], got {self.clear!r}")

    # ------------------------------------------------------------- the boundary row
    def _rows(self, scene: Scene, ri: int, size: SizeField):
        """Row seeds, their edges (index into the region's ``all_edges``) and their chains
        (the merge groups): (seeds, owner, chain).

        Consecutive outer edges of a loop that meet smoothly (turning by less than
        :data:`CHAIN_TURN`) form one chain, seeded as one curve: a polygon of short chords
        keeps one row seed per spacing h, whatever the chord lengths."""
        region = scene.regions[ri]
        f = as_size_field(self.h) if self.h is not None else size
        # the region lies left of a CCW outer loop and right of a CCW hole
        left = [_loop_is_ccw(loop) == (j == 0) for j, loop in enumerate(region.loops)]
        loop_of = region.loop_of_edge
        edges = region.all_edges
        seeds, owner, chain = [], [], []
        for c, ks in enumerate(_chains(scene, ri)):
            ccw = left[loop_of[ks[0]]]
            if len(ks) == 1:
                e = edges[ks[0]]
                x, inward, _ = _row_along(e, f)
                own = np.full(len(x), ks[0])
            else:
                e, vk = _chain_curve([edges[k] for k in ks], f.h_min)
                x, inward, sj = _row_along(e, f)
                piece = np.clip(np.searchsorted(e.vertex_params, sj, side="right") - 1, 0,
                                len(vk) - 1)
                own = np.asarray(ks)[vk[piece]]
            inward = inward * (1.0 if ccw else -1.0)
            seeds.append(x + 0.5 * f(x)[:, None] * inward)
            owner.append(own)
            chain.append(np.full(len(x), c))
        if not seeds:
            return np.zeros((0, 2)), np.zeros(0, int), np.zeros(0, int)
        return np.concatenate(seeds), np.concatenate(owner), np.concatenate(chain)

    def _row(self, scene, ri, size):
        """The merged row (seeds, owner), computed once per region and size field in one
        :func:`meshing.tessellate` (:meth:`breaks` and :meth:`generate` both need it; the
        memo is dropped when it returns)."""
        cache = scene.__dict__.setdefault("_conforming_rows", {})
        h = self.h if self.h is None or isinstance(self.h, (int, float)) else id(self.h)
        key = (ri, id(self), h, None if self.h is not None else id(size))
        if key not in cache:
            seeds, owner, chain = self._rows(scene, ri, size)
            f = as_size_field(self.h) if self.h is not None else size
            row = _merge_close(seeds, owner, 0.6 * f(seeds), chain) if len(seeds) \
                else (seeds, owner)
            cache[key] = (row, self, size)      # the objects kept: their ids stay unique
        seeds, owner = cache[key][0]
        return seeds.copy(), owner.copy()

    def breaks(self, scene: Scene, ri: int, size: SizeField) -> dict:
        """Every outer curved edge (arc, ellipse, spline, polyline drawn as a curve:
        :func:`_fine_polyline`) cut at the bisectors of consecutive row seeds:
        {scene edge: t}."""
        region = scene.regions[ri]
        seeds, owner = self._row(scene, ri, size)
        out = {}
        edges = region.all_edges
        refs = np.array(scene.region_edges[ri], np.int64).reshape(-1, 2)
        bent = np.flatnonzero(~scene.straight[refs[:, 0]] & ~scene.interface[refs[:, 0]])
        for k in bent.tolist():             # the outer edges that are not segments
            e = edges[k]
            si, rev = scene.region_edges[ri][k]
            if not (is_curved(e) or _fine_polyline(e, size)):
                continue
            mine = seeds[owner == k]
            if len(mine) < 2:
                continue
            if not isinstance(e, Arc):      # ellipses, splines; with the corner seeds
                f = as_size_field(self.h) if self.h is not None else size
                ends = np.array([e.start, e.end])
                d_end = np.min(np.hypot(*(seeds[:, None, :] - ends[None]).transpose(2, 0, 1)),
                               axis=1)
                corner = (owner != k) & (d_end < 0.75 * f(seeds))
                t = _bisector_on_curve(np.concatenate([mine, seeds[corner]]), e)
                out.setdefault(si, []).append(1 - t if rev else t)
                continue
            rel = mine - np.asarray(e.center)
            ang = e.start_angle + np.mod(np.arctan2(rel[:, 1], rel[:, 0]) - e.start_angle
                                         + (0 if e.sweep > 0 else 2 * np.pi), 2 * np.pi) \
                - (0 if e.sweep > 0 else 2 * np.pi)
            order = np.argsort((ang - e.start_angle) / e.sweep)
            a, b = mine[order[:-1]], mine[order[1:]]
            t = _bisector_on_circle(a, b, np.asarray(e.center), e.radius, e)
            t = t[(t > 0) & (t < 1)]
            out.setdefault(si, []).append(1 - t if rev else t)
        return out

    def generate(self, scene: Scene, ri: int, rp: RegionPolygon, size: SizeField,
                 rng) -> np.ndarray:
        f = as_size_field(self.h) if self.h is not None else size
        row, _ = self._row(scene, ri, f)
        row = keep_inside(rp, row, 0.2 * f(row)) if len(row) else row
        if self.interior == "hex":
            fill = Lattice("hex", h=f.h_min, fit=False, margin=0.0).generate(scene, ri, rp, f,
                                                                             rng)
        else:
            fill = RandomSeeding(h=f, lloyd=0, seed=self.seed).generate(scene, ri, rp, f, rng)
        if len(fill):
            clear = self.clear * f(fill)
            # seeds inside the region eroded by the largest clearance need no distance
            core = shapely.buffer(rp.polygon, -1.02 * float(clear.max()))
            far = shapely.contains_xy(core, fill[:, 0], fill[:, 1]) if not core.is_empty \
                else np.zeros(len(fill), bool)
            near = np.flatnonzero(~far)
            far[near] = _outer_distance(scene, ri, rp, fill[near]) >= clear[near]
            fill = fill[far]
            if len(row) and len(fill):
                from scipy.spatial import cKDTree
                dist, _ = cKDTree(row).query(fill)
                fill = fill[dist >= 0.6 * f(fill)]
        return np.concatenate([row, fill])

    def relax(self, seeds, rp, size, fixed, keep_away=None) -> np.ndarray:
        """Lloyd iterations with the boundary row (seeds nearer than 0.75 h to the boundary)
        held, and the interior kept ``clear`` x h away from it."""
        if not self.lloyd or len(seeds) == 0:
            return seeds
        f = as_size_field(self.h) if self.h is not None else size
        reach = 0.75 * f(seeds)
        row = boundary_distance(rp, seeds, within=float(reach.max())) < reach
        rp = _coarse_for_lloyd(rp, f.h_min, len(seeds))
        held = fixed | row
        clear = self.clear

        def push(x, movable):
            if keep_away is not None:
                x = keep_away(x, movable)
            return _push_from_boundary(rp, x, movable & ~row, clear * f(x))
        return lloyd(seeds, rp, self.lloyd, f, held, push)


def _fine_polyline(e, size) -> bool:
    """A polyline drawn as a curve: pieces mostly shorter than the spacing, no vertex
    turning by :data:`CHAIN_TURN` or more. Conforming seeding cuts it into chords at its
    row's bisectors (one chord per boundary cell, as an arc), its own vertices dropped (the
    chords stay within their sagitta of it)."""
    from .curves import Polyline
    if not isinstance(e, Polyline) or len(e.xy) < 3:
        return False
    d = np.diff(e.xy, axis=0)
    step = np.hypot(*d.T)
    h = as_size_field(size)(0.5 * (e.xy[1:] + e.xy[:-1]))
    turn = np.abs(np.arctan2(d[:-1, 0] * d[1:, 1] - d[:-1, 1] * d[1:, 0],
                             np.einsum("ij,ij->i", d[:-1], d[1:])))
    return bool(np.median(step / h) < 1.0 and turn.max() < CHAIN_TURN)


#: Consecutive outer edges meeting at a turn below this (radians) share one boundary row
#: (:meth:`Conforming._rows`).
CHAIN_TURN = math.radians(25.0)


def _chains(scene, ri) -> list[list[int]]:
    """The outer (non-interface) edges of region ``ri`` (indices into ``all_edges``) in
    chains of consecutive edges of one loop meeting smoothly (turn < :data:`CHAIN_TURN`);
    a loop smooth all round is one chain."""
    region = scene.regions[ri]
    refs = np.array(scene.region_edges[ri], np.int64).reshape(-1, 2)
    out, first = [], 0
    for loop in region.loops:
        n = len(loop)
        ks = np.arange(first, first + n)
        first += n
        outer = ~scene.interface[refs[ks, 0]]
        nxt = np.roll(np.arange(n), -1)
        smooth = outer & outer[nxt] & (n > 1) & (_turns(loop) < CHAIN_TURN)
        if smooth.all():
            out.append(ks.tolist())
            continue
        # a chain may run on past the loop's last edge: start after a break then
        start = 0 if not smooth[n - 1] else int(np.flatnonzero(~smooth)[0]) + 1
        j = (start + np.arange(n)) % n
        group = np.r_[0, np.cumsum(~smooth[j])[:-1]]      # chains end at each break
        keep = outer[j]
        j, group = j[keep], group[keep]
        cuts = np.flatnonzero(np.diff(group)) + 1
        out.extend(c.tolist() for c in np.split(ks[j], cuts) if len(c))
    return out


def _turns(loop) -> np.ndarray:
    """The angle between the tangent at the end of edge k of a closed ``loop`` and at the
    start of edge k + 1 (vectorised over the loop's segments)."""
    n = len(loop)
    seg = np.fromiter((type(e) is Segment for e in loop), bool, n)
    t_end, t_start = np.zeros((n, 2)), np.zeros((n, 2))
    if seg.any():
        ks = np.flatnonzero(seg)
        a = np.array([loop[k].start for k in ks.tolist()], float).reshape(-1, 2)
        b = np.array([loop[k].end for k in ks.tolist()], float).reshape(-1, 2)
        t_end[ks] = t_start[ks] = b - a
    for k in np.flatnonzero(~seg).tolist():
        e = loop[k]
        p = e.points(np.array([0.0, 1e-6, 1 - 1e-6, 1.0]))
        t_start[k], t_end[k] = p[1] - p[0], p[3] - p[2]
    a, b = t_end, np.roll(t_start, -1, axis=0)
    cross = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    return np.abs(np.arctan2(cross, np.einsum("ij,ij->i", a, b)))


def _chain_curve(edges, h_min):
    """A chain of edges as one :class:`~meshing.curves.Polyline` (segments exactly, curved
    edges sampled at h/8) and the chain position of the edge each of its pieces lies on."""
    from .curves import Polyline
    if all(type(e) is Segment for e in edges):
        pts = np.array([e.start for e in edges] + [edges[-1].end], float)
        return Polyline(pts), np.arange(len(edges))
    pts, who = [], []
    for j, e in enumerate(edges):
        if isinstance(e, Segment):
            p = np.array([e.start, e.end])
        elif isinstance(e, Polyline):
            p = e.xy
        else:
            p = e.points(np.linspace(0, 1, max(2, int(math.ceil(8 * e.length / h_min))) + 1))
        pts.append(p[:-1] if j < len(edges) - 1 else p)
        who.append(np.full(len(p) - 1, j))
    return Polyline(np.concatenate(pts)), np.concatenate(who)


def _row_along(e, f):
    """Row points along edge ``e`` at the local spacing (the first and last half a spacing
    from its ends): (points on the edge, left normals, parameters)."""
    n_samp = int(min(2e6, max(2000, 16 * e.length / f.h_min)))
    s = np.linspace(0, 1, n_samp + 1)
    if hasattr(e, "vertex_params"):          # polylines: every vertex a sample
        s = np.union1d(s, e.vertex_params)
    p = e.points(s)
    hm = f(0.5 * (p[1:] + p[:-1]))
    cum = np.r_[0, np.cumsum(np.hypot(*np.diff(p, axis=0).T) / hm)]
    m = max(1, int(round(cum[-1])))
    sj = np.interp((np.arange(m) + 0.5) * cum[-1] / m, cum, s)
    x = e.points(sj)
    tang = e.points(np.minimum(sj + 1e-6, 1)) - e.points(np.maximum(sj - 1e-6, 0))
    tang /= np.hypot(*tang.T)[:, None]
    return x, np.stack([-tang[:, 1], tang[:, 0]], 1), sj


def _loop_is_ccw(loop) -> bool:
    if all(type(e) is Segment for e in loop):
        pts = np.array([e.start for e in loop], float)
    else:
        pts = np.concatenate([e.points(np.linspace(0, 1, 9))[:-1] for e in loop])
    return 0.5 * np.sum(pts[:, 0] * np.roll(pts[:, 1], -1) - np.roll(pts[:, 0], -1) * pts[:, 1]) > 0


def _merge_close(seeds, owner, radius, group=None):
    """Seeds of different rows (``group``: chains; default ``owner``) nearer than ``radius``
    merged into their mean (corners)."""
    group = owner if group is None else group
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree
    pairs = cKDTree(seeds).query_pairs(float(np.max(radius)), output_type="ndarray")
    if len(pairs):
        i, j = pairs.T
        dist = np.hypot(*(seeds[i] - seeds[j]).T)
        ok = (dist < np.minimum(radius[i], radius[j])) & (group[i] != group[j])
        i, j = i[ok], j[ok]
    else:
        i = j = np.zeros(0, int)
    n = len(seeds)
    g = coo_matrix((np.ones(len(i)), (i, j)), shape=(n, n))
    nc, label = connected_components(g, directed=False)
    cnt = np.bincount(label, minlength=nc)
    merged = np.stack([np.bincount(label, seeds[:, 0], nc), np.bincount(label, seeds[:, 1], nc)],
                      1) / cnt[:, None]
    first = np.full(nc, -1)
    first[label[::-1]] = np.arange(n)[::-1]
    return merged, owner[first]


def _bisector_on_circle(a, b, c, radius, arc):
    """Parameters on ``arc`` where the perpendicular bisectors of seeds a-b (rows) cross it."""
    m = 0.5 * (a + b)
    d = b - a
    d = np.stack([-d[:, 1], d[:, 0]], 1)
    d /= np.hypot(*d.T)[:, None]
    w = m - c
    bq = np.einsum("ij,ij->i", w, d)
    cq = np.einsum("ij,ij->i", w, w) - radius ** 2
    disc = np.sqrt(np.maximum(bq * bq - cq, 0))
    t1, t2 = -bq + disc, -bq - disc
    t = np.where(np.abs(t1) < np.abs(t2), t1, t2)      # the crossing nearer to the seeds
    p = m + t[:, None] * d - c
    ang = np.arctan2(p[:, 1], p[:, 0])
    # the angle from the start in the full turn centred on the arc's middle (a 360-degree
    # arc keeps all its crossings)
    half = 0.5 * abs(arc.sweep)
    rel = np.mod((ang - arc.start_angle) * np.sign(arc.sweep) - half + np.pi,
                 2 * np.pi) - np.pi + half
    return rel / abs(arc.sweep)


def _bisector_on_curve(row, curve, samples: int = 4096):
    """Parameters on a smooth ``curve`` where the perpendicular bisectors of consecutive
    ``row`` seeds (ordered along the curve by their nearest curve samples) cross it: the
    sign change of |c(t) - a|^2 - |c(t) - b|^2 between the two seeds' feet, refined by
    bisection (vectorised over the pairs)."""
    from scipy.spatial import cKDTree
    s = np.linspace(0.0, 1.0, samples + 1)
    _, k = cKDTree(curve.points(s)).query(row)
    order = np.argsort(k, kind="stable")
    a, b = row[order[:-1]], row[order[1:]]
    lo, hi = s[k[order[:-1]]], s[k[order[1:]]]

    def g(t):
        c = curve.points(t)
        return np.einsum("ij,ij->i", c - a, c - a) - np.einsum("ij,ij->i", c - b, c - b)
    g_lo = g(lo)
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        g_mid = g(mid)
        same = np.sign(g_mid) == np.sign(g_lo)
        lo, g_lo = np.where(same, mid, lo), np.where(same, g_mid, g_lo)
        hi = np.where(same, hi, mid)
    t = 0.5 * (lo + hi)
    return t[(t > 0) & (t < 1)]


def _outer_distance(scene, ri, rp, x):
    """Distance to the region's outer (non-interface) boundary pieces."""
    outer = ~scene.interface[rp.piece_edge]
    if not outer.any():
        return np.full(len(x), np.inf)
    if outer.all():
        return boundary_distance(rp, x)          # the region polygon's own (cached) tree
    pieces = shapely.linestrings(np.stack([rp.piece_start[outer], rp.piece_end[outer]], 1))
    tree = shapely.STRtree(pieces)
    (_, _), dist = tree.query_nearest(shapely.points(x), return_distance=True, all_matches=False)
    return dist


def _push_from_boundary(rp, x, movable, clear):
    """Move ``movable`` seeds nearer than ``clear`` to the boundary back to that distance,
    along the normal from the nearest boundary point."""
    if not movable.any():
        return x
    tree = piece_tree(rp)
    idx = np.flatnonzero(movable)
    (_, near), dist = tree.query_nearest(shapely.points(x[idx]), return_distance=True,
                                         all_matches=False)
    bad = dist < clear[idx]
    if not bad.any():
        return x
    k, j = idx[bad], near[bad]
    a, b = rp.piece_start[j], rp.piece_end[j]
    d = b - a
    t = np.clip(np.einsum("ij,ij->i", x[k] - a, d) / np.einsum("ij,ij->i", d, d), 0, 1)
    foot = a + t[:, None] * d
    away = x[k] - foot
    away /= np.maximum(np.hypot(*away.T), 1e-300)[:, None]
    x = x.copy()
    x[k] = foot + clear[k][:, None] * away
    return x


#: A boundary cell is poor when the centroid of its free face (on one edge) lies farther than
#: OFF_FOOT x the face's length from the foot of the seed's perpendicular, or when its seed is
#: nearer to that face than SLIVER x the cell's depth behind the seed (a cut cell: the seed
#: near the boundary, the cell reaching far inside). Both ratios are scale-free, so thin but
#: centred cells (layered shells) pass. :func:`meshing.tessellate` warns when at least
#: POOR_FRACTION of the boundary cells are poor (measured in verification/curved_study.py:
#: a lattice cut by an arc 2-7 %, random + Lloyd, conforming and layered 0-0.2 %).
#: Faces shorter than SHORT x sqrt(cell area) (corner pieces) are not judged off their foot,
#: nor are the cells where an interface meets the boundary (a free face and a link across an
#: interface): such a cell is cut by the other region, whose seeds the tessellation mirrors
#: across the interface, so its free face ends at the corner off the seed's foot whatever
#: its own region's seeding -- the layered and conforming seedings the warning recommends
#: give such cells too (the Girkmann recipes: the layered shell's and collar's cells at the
#: junction's ends), and no seeding of the region would remove them. Corners between two
#: free edges are judged: a conforming row centres those (its merged corner seed).
OFF_FOOT = 0.4
SLIVER = 0.3
SHORT = 0.3
POOR_FRACTION = 0.01


def boundary_cell_quality(tess) -> dict:
    """Poor boundary cells of a tessellation (see :data:`OFF_FOOT`, :data:`SLIVER`).

    Per (cell, edge tag) group of free faces: ``offset`` is the distance from the group's
    length-weighted centroid to the foot of the seed's perpendicular (along the group's mean
    normal) over the group's length; ``distance`` is the seed's distance to the face over the
    depth of the cell behind the seed (the largest extent of its vertices from the seed
    against the normal).

    The boundary cells at an interface's end (see :data:`SHORT`) are counted in ``cells`` and
    ``interface_ends`` but not judged.

    Returns ``dict(cells, interface_ends, off_foot, sliver, max_offset, min_distance,
    worst)``: the number of boundary cells, of those at an interface's end, of cells off
    their foot, of cut cells, the extreme ratios and the seed of the worst cell.
    """
    if tess.n_faces == 0:
        return dict(cells=0, interface_ends=0, off_foot=0, sliver=0, max_offset=0.0,
                    min_distance=np.inf, worst=None)
    key = tess.face_cell.astype(np.int64) * (len(tess.tags) + 1) + tess.face_tag
    groups, g = np.unique(key, return_inverse=True)
    n = len(groups)
    L = np.bincount(g, tess.face_length, n)
    c = np.stack([np.bincount(g, tess.face_length * tess.face_centroid[:, k], n)
                  for k in range(2)], 1) / L[:, None]
    nrm = np.stack([np.bincount(g, tess.face_length * tess.face_normal[:, k], n)
                    for k in range(2)], 1)
    nrm /= np.maximum(np.hypot(*nrm.T), 1e-300)[:, None]
    cell = groups // (len(tess.tags) + 1)
    d = c - tess.seeds[cell]
    normal = np.einsum("ij,ij->i", d, nrm)
    tangential = np.hypot(*(d - normal[:, None] * nrm).T)
    counts = np.diff(tess.cell_offsets)[cell]
    grp = np.repeat(np.arange(n), counts)
    vidx = np.repeat(tess.cell_offsets[cell] - np.r_[0, np.cumsum(counts)[:-1]], counts) \
        + np.arange(counts.sum())
    behind = np.einsum("ij,ij->i", tess.seeds[cell][grp] - tess.cell_vertices[vidx], nrm[grp])
    depth = np.full(n, -np.inf)
    np.maximum.at(depth, grp, behind)
    off, dist = tangential / L, normal / np.maximum(depth, 1e-300)
    off[L < SHORT * np.sqrt(tess.area[cell])] = 0.0      # corner pieces: little load
    corner = np.zeros(tess.n_cells, bool)                 # where an interface meets a face
    corner[tess.link_cells[tess.link_tag >= 0].ravel()] = True
    corner_group = corner[cell]
    off[corner_group] = 0.0
    dist[corner_group] = np.inf
    bad_off = np.zeros(tess.n_cells, bool)
    bad_off[cell[off > OFF_FOOT]] = True
    bad_sliver = np.zeros(tess.n_cells, bool)
    bad_sliver[cell[dist < SLIVER]] = True
    score = np.maximum(off / OFF_FOOT, SLIVER / np.maximum(dist, 1e-300))
    worst = tuple(float(v) for v in tess.seeds[cell[int(np.argmax(score))]])
    on_boundary = np.unique(cell)
    return dict(cells=int(len(on_boundary)), interface_ends=int(corner[on_boundary].sum()),
                off_foot=int(bad_off.sum()),
                sliver=int(bad_sliver.sum()), max_offset=float(off.max()),
                min_distance=float(dist.min()), worst=worst)

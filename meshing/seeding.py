"""Seed generators, chosen per region: lattice, random (+ Lloyd) and layered.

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
from .geometry import Arc, GeometryError, RegionPolygon, Scene, Segment
from .sizefield import SizeField, as_size_field


def boundary_distance(rp: RegionPolygon, x: np.ndarray) -> np.ndarray:
    """Distance from points ``x`` to the region's boundary polygon (STRtree, vectorised)."""
    pieces = shapely.linestrings(np.stack([rp.piece_start, rp.piece_end], 1))
    tree = shapely.STRtree(pieces)
    (_, _), dist = tree.query_nearest(shapely.points(x), return_distance=True, all_matches=False)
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


@dataclass(frozen=True)
class Lattice:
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

    owns_interfaces = False

    def size(self, default: SizeField | None) -> SizeField:
        return _own_size(self, default)

    def breaks(self, scene: Scene, ri: int, size: SizeField) -> dict:
        return {}

    def relax(self, seeds, rp, size, fixed, keep_away=None) -> np.ndarray:
        return seeds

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


@dataclass(frozen=True)
class RandomSeeding:
    """Jittered hexagonal seeds at the local spacing, then ``lloyd`` Lloyd iterations.

    A graded size field is followed level by level (spacings h_min * 2^k, thinned inside each
    level), and the Lloyd centroids are weighted by the density h^-4, the CVT density whose
    cells have spacing h in 2D. ``seed`` seeds the random generator.
    """

    h: float | SizeField | None = None
    lloyd: int = 10
    seed: int = 0
    jitter: float = 0.35
    margin: float = 0.3

    def __post_init__(self):
        if self.lloyd < 0 or int(self.lloyd) != self.lloyd:
            raise ValueError(f"lloyd must be a non-negative integer, got {self.lloyd!r}")
        if not (0 <= self.jitter < 0.5):
            raise ValueError(f"jitter must be in [0, 0.5), got {self.jitter!r}")

    owns_interfaces = False

    def size(self, default: SizeField | None) -> SizeField:
        return _own_size(self, default)

    def breaks(self, scene: Scene, ri: int, size: SizeField) -> dict:
        return {}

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
        lip = max([0.0] + [float(r.rate) for r in f.refinements])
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
class Layered:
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

    def size(self, default: SizeField | None) -> SizeField:
        return _own_size(self, default)

    def breaks(self, scene: Scene, ri: int, size: SizeField) -> dict:
        """The side edges cut into chords at the column bisectors: {scene edge: params}."""
        s = self.columns(scene, ri, size)
        mid = 0.5 * (s[1:] + s[:-1])
        out = {}
        for k, t in ((self.sides[0], mid), (self.sides[1], 1 - mid)):
            si, rev = scene.region_edges[ri][k]
            out.setdefault(si, []).append(1 - t if rev else t)
        return out

    def relax(self, seeds, rp, size, fixed, keep_away=None) -> np.ndarray:
        return seeds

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
    for _ in range(iterations):
        cells = clipped_voronoi(seeds, rp, faces=False)
        c = weighted_centroids(cells.offsets, cells.vertices, lambda x: size(x) ** -4.0)
        move = ~fixed
        seeds[move] = c[move]
        if keep_away is not None:
            seeds = keep_away(seeds, move)
    return seeds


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

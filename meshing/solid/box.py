"""Boxes: cubic / BCC lattices and random + Lloyd seeds, Voronoi cells bounded by the box.

The cells come from the seeds and their mirror images across the six box planes. A mirror
never comes closer than its original to a point inside the box, so the cells of the seeds are
exactly their Voronoi cells clipped by the box, and the bisector of a seed and its own mirror
is the box plane: every boundary piece is a planar face with its foot-of-perpendicular
distance h. Only seeds within ``margin`` of a plane are mirrored (default 3 spacings); if a
cell is left unbounded the diagram is recomputed with every seed mirrored.

Two engines give the same cells (to round-off; tests/test_solid_dual.py): ``"delaunay"``
(default: the Delaunay tetrahedra of the mirrored set, shull or Qhull, the faces as loops of
circumcentres, :mod:`meshing.solid.dual`; cospherical seeds such as the lattices go to the
other engine) and ``"voronoi"`` (one ``scipy.spatial.Voronoi``, the faces from its ridges). A Lloyd step (:func:`lloyd_step`) builds no face at all. Measured:
docs/meshing-speed.md (section 3D) and :func:`qhull_time`.
"""

from __future__ import annotations

import itertools
import time
from dataclasses import dataclass

import numpy as np
from scipy.spatial import Voronoi

from ..seeding import LLOYD
from . import dual
from .tessellation import Tessellation3D, cell_volumes, polygon_measures, ragged_owner

BOX_TAGS = ("xmin", "xmax", "ymin", "ymax", "zmin", "zmax")


class MeshError(ValueError):
    """Invalid 3D geometry or seeding, or a tessellation that failed its checks."""


# ------------------------------------------------------------------ seedings
@dataclass(frozen=True)
class Cubic:
    """Seeds at the centres of a rectangular grid of spacing close to ``h`` (each axis
    divided into round(length / h) equal cells)."""
    h: float

    def generate(self, lo, hi, rng=None):
        n = _divisions(lo, hi, self.h)
        axes = [lo[k] + (np.arange(n[k]) + 0.5) * (hi[k] - lo[k]) / n[k] for k in range(3)]
        return np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)


@dataclass(frozen=True)
class BCC:
    """Body-centred cubic lattice: the cubic seeds (k + 1/2) a plus the body centres k a,
    k = 1 .. n-1 (interior only: a body centre on the boundary would have h = 0)."""
    h: float

    def generate(self, lo, hi, rng=None):
        n = _divisions(lo, hi, self.h)
        a = Cubic(self.h).generate(lo, hi)
        if np.any(n < 2):
            return a
        axes = [lo[k] + np.arange(1, n[k]) * (hi[k] - lo[k]) / n[k] for k in range(3)]
        b = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
        return np.concatenate([a, b])


@dataclass(frozen=True)
class Random:
    """round(volume / h^3) uniform random seeds, then ``lloyd`` Lloyd iterations (each moves
    every seed to its cell's centroid, from :func:`lloyd_step`; default
    :data:`meshing.seeding.LLOYD`, 10, as in 2D)."""
    h: float
    lloyd: int = LLOYD
    seed: int = 0

    def generate(self, lo, hi, rng=None):
        rng = np.random.default_rng(self.seed) if rng is None else rng
        n = max(1, int(round(np.prod(hi - lo) / self.h**3)))
        x = lo + (hi - lo) * rng.random((n, 3))
        for _ in range(self.lloyd):
            x, _ = lloyd_step(x, lo, hi)
        return x


def _divisions(lo, hi, h):
    if not (np.isfinite(h) and h > 0):
        raise MeshError(f"spacing h must be a finite number > 0, got {h!r}")
    return np.maximum(1, np.round((hi - lo) / h).astype(int))


# ------------------------------------------------------------------ Voronoi in a box
ENGINES = ("delaunay", "voronoi")


def voronoi_box(seeds, lo, hi, margin=None, face_tol=1e-9, engine="delaunay"):
    """Voronoi cells of ``seeds`` clipped by the box [lo, hi] (mirror construction).

    ``engine``: ``"delaunay"`` (the faces from the Delaunay tetrahedra of
    :mod:`meshing.solid.dual`; shull when installed, else Qhull) or ``"voronoi"`` (one
    ``scipy.spatial.Voronoi``, the reference, also taken by ``"delaunay"`` for cospherical
    seeds such as lattices, where Qhull's merged facets give the exact lattice faces).
    Returns a dict of raw arrays:
    links (i, j), free faces (cell, plane 0..5), their ordered polygons, and the cell volumes
    and centroids.
    """
    seeds, lo, hi = _check_box_seeds(seeds, lo, hi)
    if engine not in ENGINES:
        raise MeshError(f"engine must be one of {', '.join(ENGINES)}, got {engine!r}")
    N = len(seeds)
    h = (np.prod(hi - lo) / N) ** (1.0 / 3.0)
    for m in ((3.0 * h if margin is None else margin), np.inf):
        pts, src, plane = _mirrored(seeds, lo, hi, m)
        rid = _ridges_delaunay(pts, N, 1e-9 * h) if engine == "delaunay" else None
        if rid is None:                  # the reference, cospherical seeds, or unbounded
            rid = _ridges_voronoi(pts, N)
        if rid is not None:
            break
    else:
        raise MeshError("a cell is left unbounded even with every seed mirrored")
    out = _assemble(seeds, pts, src, plane, rid, face_tol * h * h)
    _check_fill(out["volume"], lo, hi)
    return out


def lloyd_step(seeds, lo, hi, margin=None):
    """Centroids and volumes of the Voronoi cells of ``seeds`` in the box [lo, hi], from the
    Delaunay tetrahedra of the seeds and their mirrors without building any face
    (:func:`meshing.solid.dual.cell_moments`); :func:`voronoi_box` if a cell is left
    unbounded (a seed on the hull of the mirrored set). Returns ``(centroid (N, 3), volume (N,))``."""
    seeds, lo, hi = _check_box_seeds(seeds, lo, hi)
    N = len(seeds)
    h = (np.prod(hi - lo) / N) ** (1.0 / 3.0)
    pts, _, _ = _mirrored(seeds, lo, hi, 3.0 * h if margin is None else margin)
    simp, nbr, _ = dual.delaunay(pts)
    if not np.any(dual.hull_points(simp, nbr) < N):
        V, cen = dual.cell_moments(pts, simp, N)
        _check_fill(V, lo, hi)
        return cen, V
    raw = voronoi_box(seeds, lo, hi, margin)
    return raw["centroid"], raw["volume"]


def _check_box_seeds(seeds, lo, hi):
    seeds = np.asarray(seeds, float)
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    if np.any(seeds <= lo) or np.any(seeds >= hi):
        raise MeshError("every seed must lie strictly inside the box")
    return seeds, lo, hi


def _check_fill(V, lo, hi):
    if abs(V.sum() - np.prod(hi - lo)) > 1e-9 * np.prod(hi - lo):
        raise MeshError(f"the cells do not fill the box: volume {V.sum():.12g} vs "
                        f"{np.prod(hi - lo):.12g}")


def _mirrored(seeds, lo, hi, margin):
    """The seeds, then their mirror images across each box plane they are within ``margin``
    of: points (M, 3), the seed of each point, the plane of each point (-1: a seed)."""
    N = len(seeds)
    pts, src, plane = [seeds], [np.arange(N)], [np.full(N, -1)]
    for axis, side in itertools.product(range(3), range(2)):      # the six planes
        wall = (lo, hi)[side][axis]
        sel = np.flatnonzero(np.abs(seeds[:, axis] - wall) < margin)
        m = seeds[sel].copy()
        m[:, axis] = 2.0 * wall - m[:, axis]
        pts.append(m), src.append(sel), plane.append(np.full(len(sel), 2 * axis + side))
    return np.concatenate(pts), np.concatenate(src), np.concatenate(plane)


def _ridges_voronoi(pts, N):
    """The faces of the points < N from one scipy Voronoi: (lo, hi, offsets, loops, stats),
    loops ordered; None if a cell is unbounded."""
    t0 = time.perf_counter()
    vor = Voronoi(pts)
    t_q = time.perf_counter() - t0
    rp = vor.ridge_points
    keep = np.flatnonzero(rp.min(axis=1) < N)
    counts = np.fromiter(map(len, vor.ridge_vertices), np.int64, len(rp))
    flat = np.fromiter(itertools.chain.from_iterable(vor.ridge_vertices), np.int64,
                       int(counts.sum()))
    offs = np.r_[0, np.cumsum(counts)]
    # the ridges of the kept set, as a ragged array of vertex indices
    kc = counts[keep]
    start = np.repeat(offs[keep], kc)
    local = np.arange(kc.sum()) - np.repeat(np.cumsum(kc) - kc, kc)
    vidx = flat[start + local]
    if np.any(vidx < 0):
        return None                                               # an unbounded cell
    koffs = np.r_[0, np.cumsum(kc)]
    a, b = rp[keep, 0], rp[keep, 1]
    lo_pt, hi_pt = np.minimum(a, b), np.maximum(a, b)
    P = vor.vertices[vidx]
    # order each ridge's vertices by angle about their mean, in the plane normal to the line
    d = pts[hi_pt] - pts[lo_pt]
    nrm = d / np.linalg.norm(d, axis=1)[:, None]
    P = _order_loops(P, ragged_owner(koffs), koffs, nrm)
    return lo_pt, hi_pt, koffs, P, dict(engine="voronoi", qhull_time=t_q)


def _ridges_delaunay(pts, N, merge_tol):
    """The faces of the points < N from the Delaunay tetrahedra (:func:`dual.ridges`), as
    :func:`_ridges_voronoi`; None if a cell is unbounded or the seeds are cospherical."""
    t0 = time.perf_counter()
    simp, nbr, eng = dual.delaunay(pts)
    t_d = time.perf_counter() - t0
    if np.any(dual.hull_points(simp, nbr) < N):
        return None
    rid = dual.ridges(pts, simp, N, merge_tol)
    if rid is None:
        return None
    lo_pt, hi_pt, koffs, P = rid
    return lo_pt, hi_pt, koffs, P, dict(engine="delaunay-" + eng, qhull_time=t_d,
                                        pyramids=True)


def _assemble(seeds, pts, src, plane, rid, area_tol):
    """Links, free faces, polygons and cell measures from the ordered face loops."""
    N = len(seeds)
    lo_pt, hi_pt, koffs, P, st0 = rid
    kc = np.diff(koffs)
    area, cen, _, Q = polygon_measures(koffs, P)
    link = (hi_pt < N)
    free = (~link) & (src[hi_pt] == lo_pt)
    other = ~(link | free)
    if np.any(area[other] > area_tol):
        raise MeshError("a cell touches a mirror image of another seed over a face: the "
                        "mirror construction failed (seeds too close to the box?)")
    good = area > area_tol
    out = dict(n_qhull_points=len(pts), qhull_time=st0["qhull_time"], engine=st0["engine"],
               dropped_faces=int(np.sum(~good & (link | free))))
    sel_l = np.flatnonzero(link & good)
    sel_f = np.flatnonzero(free & good)
    out.update(link_i=lo_pt[sel_l], link_j=hi_pt[sel_l], link_area=area[sel_l],
               link_centroid=cen[sel_l], link_moment=Q[sel_l],
               face_cell=lo_pt[sel_f], face_plane=plane[hi_pt[sel_f]], face_area=area[sel_f],
               face_centroid=cen[sel_f], face_moment=Q[sel_f])
    polys = np.concatenate([sel_l, sel_f])
    cnt = kc[polys]
    poffs = np.r_[0, np.cumsum(cnt)]
    st = np.repeat(koffs[polys], cnt)
    loc = np.arange(cnt.sum()) - np.repeat(poffs[:-1], cnt)
    out["poly_offsets"], out["poly_points"] = poffs, P[st + loc]
    L = len(sel_l)
    owner_c = np.concatenate([out["link_i"], out["link_j"], out["face_cell"]])
    poly_c = np.concatenate([np.arange(L), np.arange(L), L + np.arange(len(sel_f))])
    if st0.get("pyramids"):
        out["volume"], out["centroid"] = _pyramid_volumes(seeds, out, owner_c)
    else:
        out["volume"], out["centroid"] = cell_volumes(N, seeds, owner_c, poly_c, poffs,
                                                      out["poly_points"])
    return out


def _pyramid_volumes(seeds, out, owner):
    """Cell volumes and centroids as sums of the pyramids from the seed on its faces: the
    face (area A, centroid c) at distance d from the seed (D/2 for a link, the distance to
    the box plane for a free face) adds A d / 3 at x + 3/4 (c - x). Equal to the fan of
    tetrahedra of :func:`cell_volumes` to round-off, with the faces' own measures."""
    N = len(seeds)
    i, j, fc = out["link_i"], out["link_j"], out["face_cell"]
    dl = 0.5 * np.linalg.norm(np.take(seeds, j, axis=0) - np.take(seeds, i, axis=0), axis=1)
    fcen = out["face_centroid"]
    plane = out["face_plane"]
    xs = np.take(seeds, fc, axis=0)
    df = np.abs(np.take_along_axis(fcen - xs, (plane // 2)[:, None], 1)[:, 0])
    area = np.concatenate([out["link_area"], out["link_area"], out["face_area"]])
    vol = area * np.concatenate([dl, dl, df]) / 3.0
    cen = np.concatenate([out["link_centroid"], out["link_centroid"], fcen])
    V = np.bincount(owner, vol, N)
    xo = np.take(seeds, owner, axis=0)
    M = np.stack([np.bincount(owner, vol * (0.25 * xo[:, k] + 0.75 * cen[:, k]), N)
                  for k in range(3)], 1)
    return V, M / np.where(V > 0, V, 1.0)[:, None]


def _order_loops(P, owner, offsets, normal):
    """Sort every loop's vertices by angle about the loop's mean (vectorised lexsort)."""
    n = len(offsets) - 1
    cnt = np.diff(offsets).astype(float)
    mean = np.stack([np.bincount(owner, P[:, k], n) for k in range(3)], 1) / cnt[:, None]
    ref = np.where(np.abs(normal[:, :1]) < 0.9, [[1.0, 0, 0]], [[0, 1.0, 0]])
    e1 = np.cross(normal, ref)
    e1 /= np.linalg.norm(e1, axis=1)[:, None]
    e2 = np.cross(normal, e1)
    r = P - mean[owner]
    ang = np.arctan2(np.einsum("ij,ij->i", r, e2[owner]), np.einsum("ij,ij->i", r, e1[owner]))
    order = np.lexsort((ang, owner))
    return P[order]


# ------------------------------------------------------------------ the generator
def box(lo, hi, seeding, region="solid", face_tol=1e-9, engine="delaunay") -> Tessellation3D:
    """Tessellate the box [lo, hi] (3-vectors, m).

    ``seeding``: :class:`Cubic`, :class:`BCC`, :class:`Random` or an (N, 3) array of seeds.
    Free faces are tagged ``xmin xmax ymin ymax zmin zmax``. ``engine``: as in
    :func:`voronoi_box`.

    >>> t = box((0, 0, 0), (1, 1, 1), Cubic(0.5))
    >>> t.n_cells, t.n_links, t.n_faces, round(float(t.volume.sum()), 12)
    (8, 12, 24, 1.0)
    """
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    if lo.shape != (3,) or hi.shape != (3,) or np.any(hi <= lo):
        raise MeshError(f"box needs lo < hi as 3-vectors, got {lo} and {hi}")
    t0 = time.perf_counter()
    seeds = (np.asarray(seeding, float) if isinstance(seeding, (np.ndarray, list))
             else seeding.generate(lo, hi))
    t_seed = time.perf_counter() - t0
    raw = voronoi_box(seeds, lo, hi, face_tol=face_tol, engine=engine)
    i, j = raw["link_i"], raw["link_j"]
    dvec = seeds[j] - seeds[i]
    D = np.linalg.norm(dvec, axis=1)
    fc, fp = raw["face_cell"], raw["face_plane"]
    axis, side = fp // 2, fp % 2
    fn = np.zeros((len(fc), 3))
    fn[np.arange(len(fc)), axis] = np.where(side == 1, 1.0, -1.0)
    wall = np.where(side == 1, hi[axis], lo[axis])
    h = np.abs(wall - seeds[fc, axis])
    tess = Tessellation3D(
        seeds=seeds, region=np.zeros(len(seeds), np.int64), volume=raw["volume"],
        centroid=raw["centroid"], link_cells=np.stack([i, j], 1), link_area=raw["link_area"],
        link_centroid=raw["link_centroid"], link_normal=dvec / D[:, None],
        link_moment=raw["link_moment"], link_distance=D, link_tag=np.full(len(i), -1),
        face_cell=fc, face_tag=fp.astype(np.int64), face_area=raw["face_area"],
        face_centroid=raw["face_centroid"], face_normal=fn, face_distance=h,
        face_moment=raw["face_moment"], poly_offsets=raw["poly_offsets"],
        poly_points=raw["poly_points"], region_names=(region,), tags=BOX_TAGS,
        stats=dict(seeding_time=t_seed, qhull_time=raw["qhull_time"], engine=raw["engine"],
                   qhull_points=raw["n_qhull_points"], dropped_faces=raw["dropped_faces"],
                   total_time=time.perf_counter() - t0))
    return tess


def qhull_time(n=100_000, seed=0) -> float:
    """Seconds scipy's Qhull takes for the Voronoi diagram of n uniform random points."""
    x = np.random.default_rng(seed).random((n, 3))
    t0 = time.perf_counter()
    Voronoi(x)
    return time.perf_counter() - t0

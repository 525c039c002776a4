"""3D Voronoi cells from the Delaunay tetrahedra (docs/meshing-speed.md, section 3D).

The Delaunay tetrahedralization comes from ``shull`` (S-hull in Rust with Shewchuk's exact
predicates; GPL-3, an optional extra) when it is installed, else from
``scipy.spatial.Delaunay`` (Qhull); see :func:`delaunay`.
``DEM_DELAUNAY3D=auto|shull|qhull`` (or :data:`ENGINE`) forces either; ``shull`` without the
package raises ImportError.

Volumes and centroids without faces (a Lloyd step)
--------------------------------------------------
Tetrahedron T = (i, j, k, l) with circumcentre c_T, the triangle (i, j, k) with circumcentre
c_f, the edge midpoint m_ij. The Voronoi cell of x_i is the signed union, over the tetrahedra
around x_i and over the ordered pairs (k, l) of the two other vertices of each edge (i, j),
of the tetrahedra (x_i, m_ij, c_f, c_T) of signed volume

    v = |det(x_j - x_i, x_k - x_i, x_l - x_i)| / 12 * beta_k * gamma_l
      = det(m_ij - x_i, c_f - x_i, c_T - x_i) / 6 * sign det(x_j - x_i, x_k - x_i, x_l - x_i),

beta_k the barycentric coordinate of c_f on k in the triangle, gamma_l that of c_T on l in the
tetrahedron (the circumcentric dual; negative pieces where a circumcentre lies outside its
simplex cancel the overlaps exactly). The second form is the one computed. The same piece, with apex x_j, belongs to the cell of
x_j (it is a pyramid on the bisector plane of height D/2 either way), so twelve pieces per
tetrahedron give V_i = sum v and V_i c_i = sum v (x_i + m_ij + c_f + c_T) / 4.

Faces
-----
The face between seeds a < b is the loop of the circumcentres of the tetrahedra around the
Delaunay edge (a, b), sorted by angle about its mean in the plane normal to b - a. Coincident
circumcentres of a mirror's cocircular four with a fifth point are merged; among seeds only
(lattices) they are reported: the caller takes Qhull's Voronoi there, whose merged facets
give the lattice's exact faces.
"""

from __future__ import annotations

import os

import numpy as np

ENGINE = os.environ.get("DEM_DELAUNAY3D", "auto")
CHUNK = 200_000                  # tetrahedra per block of the piece sums (memory bound)
FLAT_TOL = 1e-10                 # |6 V| of a flat tetrahedron, relative to the volume per seed

# the 6 edges (p, q) of a tetrahedron and, for each, the two other corners (u, w)
_EDGES = np.array([(0, 1, 2, 3), (0, 2, 1, 3), (0, 3, 1, 2), (1, 2, 0, 3), (1, 3, 0, 2),
                   (2, 3, 0, 1)])


def engine() -> str:
    """The Delaunay engine that :func:`delaunay` uses: ``"shull"`` or ``"qhull"``."""
    if ENGINE not in ("auto", "shull", "qhull"):
        raise ValueError(f"DEM_DELAUNAY3D must be auto, shull or qhull, got {ENGINE!r}")
    if ENGINE == "qhull":
        return "qhull"
    try:
        import shull  # noqa: F401
    except ImportError:
        if ENGINE == "shull":
            raise
        return "qhull"
    return "shull"


SHULL_TRIES = 4                  # jittered copies tried before falling back to Qhull
SHULL_JITTER = 1e-10             # of the mean spacing


def delaunay(points: np.ndarray):
    """Delaunay tetrahedra of ``points`` (M, 3).

    shull stops on an internal consistency check (or, measured once, returns overlapping
    tetrahedra) on most of the exactly symmetric point sets of the mirror construction at
    1e5 seeds: a seed, another and their two mirrors are cocircular. So shull is given a copy
    jittered by :data:`SHULL_JITTER` of the mean spacing (normal, seeded) and its tetrahedra
    are used with the exact points: any triangulation of an exactly cospherical set is a
    Delaunay one, and the flat tetrahedra it makes of a cocircular four are handled as such
    (:func:`_circumcentres`). The result must pass :func:`fills_hull`; up to
    :data:`SHULL_TRIES` jitters are tried, then Qhull (exact, slower on these sets).
    Returns ``(simplices, neighbors, engine)``: (T, 4) vertex indices, (T, 4) the
    tetrahedron opposite each corner (-1 on the convex hull), and the engine that gave them
    (``"shull"``, ``"shull-k"`` after k retries, or ``"qhull"``).
    """
    x = np.ascontiguousarray(points, float)
    if engine() == "shull":
        import shull
        h = (np.ptp(x, axis=0).prod() / len(x)) ** (1.0 / 3.0)
        for k in range(SHULL_TRIES):
            y = x + (SHULL_JITTER * h) * np.random.default_rng(k).standard_normal(x.shape)
            try:
                d = shull.Delaunay(y)
            except ValueError:
                continue
            simp = np.asarray(d.simplices, np.int64)
            nbr = np.asarray(d.neighbors, np.int64)
            if fills_hull(x, simp, nbr):
                return simp, nbr, "shull" if k == 0 else f"shull-{k}"
        if ENGINE == "shull":
            raise ValueError(f"shull failed on {SHULL_TRIES} jittered copies")
    from scipy.spatial import Delaunay
    d = Delaunay(x)
    return np.asarray(d.simplices, np.int64), np.asarray(d.neighbors, np.int64), "qhull"


def fills_hull(x: np.ndarray, simplices: np.ndarray, neighbors: np.ndarray,
               rtol: float = 1e-11) -> bool:
    """Whether the tetrahedra fill their hull once: the sum of their |volumes| equals the
    volume enclosed by the faces without a neighbour (pyramids from the points' mean, inside
    the convex hull). Overlapping tetrahedra (a triangulation gone wrong) fail it."""
    P = x[simplices]
    D6 = np.einsum("ij,ij->i", P[:, 1] - P[:, 0], np.cross(P[:, 2] - P[:, 0], P[:, 3] - P[:, 0]))
    t, corner = np.nonzero(neighbors < 0)
    keep = np.ones((len(t), 4), bool)
    keep[np.arange(len(t)), corner] = False
    F = x[simplices[t][keep].reshape(-1, 3)] - x.mean(axis=0)
    hull = np.abs(np.einsum("ij,ij->i", F[:, 0], np.cross(F[:, 1], F[:, 2]))).sum()
    return bool(abs(np.abs(D6).sum() - hull) <= rtol * hull)


def hull_points(simplices: np.ndarray, neighbors: np.ndarray) -> np.ndarray:
    """Vertex indices on the convex hull (the corners of the faces without a neighbour)."""
    t, corner = np.nonzero(neighbors < 0)
    keep = np.ones((len(t), 4), bool)
    keep[np.arange(len(t)), corner] = False
    return np.unique(simplices[t][keep])


def _circumcentres(x: np.ndarray, simp: np.ndarray, flat_tol: float):
    """|6 V| and the circumcentre of every tetrahedron, and the flat ones (|6 V| <=
    ``flat_tol``: four cospherical seeds on one circle, as the mirror construction makes
    them; their circumcentre is put at the centre of that circle, which is also the
    circumcentre of each of their faces and lies on the Voronoi edge between the neighbours'
    circumcentres, so their pieces vanish)."""
    P = x[simp]                                          # (C, 4, 3)
    e = P[:, 1:] - P[:, :1]                              # (C, 3, 3)
    c23, c31, c12 = (np.cross(e[:, 1], e[:, 2]), np.cross(e[:, 2], e[:, 0]),
                     np.cross(e[:, 0], e[:, 1]))
    D6 = np.einsum("ij,ij->i", e[:, 0], c23)
    flat = np.abs(D6) <= flat_tol
    D = np.where(flat, 1.0, D6)[:, None]
    sq = np.einsum("ijk,ijk->ij", e, e)
    cT = P[:, 0] + (sq[:, :1] * c23 + sq[:, 1:2] * c31 + sq[:, 2:] * c12) / (2.0 * D)
    if np.any(flat):
        f = np.flatnonzero(flat)
        cT[f] = _triangle_circumcentre(P[f, 0], P[f, 1], P[f, 2])
    return D6, cT, flat


def _triangle_circumcentre(a, b, c):
    u, v = b - a, c - a
    w = np.cross(u, v)
    ww = np.einsum("ij,ij->i", w, w)
    return a + (np.einsum("ij,ij->i", u, u)[:, None] * np.cross(v, w)
                + np.einsum("ij,ij->i", v, v)[:, None] * np.cross(w, u)) / (2.0 * ww[:, None])


def _perm_sign(p):
    p, s = list(p), 1
    for i in range(len(p)):
        while p[i] != i:
            j = p[i]
            p[i], p[j] = p[j], p[i]
            s = -s
    return s


_EDGE_SIGN = np.array([_perm_sign(p) for p in _EDGES], float)   # of (i, j, u, w)


def cell_moments(points: np.ndarray, simplices: np.ndarray, n: int):
    """Volume and centroid of the Voronoi cells of the first ``n`` points from the Delaunay
    tetrahedra, without building any face (module docstring).

    Each piece's volume is the determinant det(m_ij - x_i, c_f - x_i, c_T - x_i) / 6 times
    the orientation of (i, j, k, l) (equal to the barycentric form of the docstring, but
    without its cancellations on thin triangles: a seed close to a box plane and its mirror
    make them); the two pieces of an edge share (c_T - x_i) x (m_ij - x_i). The pieces are
    summed per corner of each tetrahedron, then over the tetrahedra (one ``bincount``).
    Returns ``(volume (n,), centroid (n, 3))``.
    """
    x = np.asarray(points, float)
    simp = simplices[np.any(simplices < n, axis=1)]
    M = len(x)
    V = np.zeros(M)
    S = np.zeros((M, 3))
    tol = FLAT_TOL * np.ptp(x[:n], axis=0).prod() / max(n, 1)
    for s0 in range(0, len(simp), CHUNK):
        blk = simp[s0:s0 + CHUNK]
        P = x[blk]
        D6, cT, _ = _circumcentres(x, blk, tol)
        orient = np.sign(D6) / 6.0
        cf = [_triangle_circumcentre(*(P[:, m] for m in range(4) if m != l)) for l in range(4)]
        Vc = np.zeros((len(blk), 4))                   # per corner: volume, first moment
        Sc = np.zeros((len(blk), 4, 3))
        for (i, j, u, w), sg in zip(_EDGES, _EDGE_SIGN):
            xi = P[:, i]
            m = 0.5 * (xi + P[:, j])
            cr = np.cross(cT - xi, m - xi) * (sg * orient)[:, None]
            for k, l, sk in ((u, w, 1.0), (w, u, -1.0)):   # piece (i, j, k, l); face l
                v = sk * np.einsum("ij,ij->i", cf[l] - xi, cr)
                mom = v[:, None] * (m + cf[l] + cT)
                Vc[:, i] += v
                Vc[:, j] += v
                Sc[:, i] += mom
                Sc[:, j] += mom
        idx = blk.ravel()
        V += np.bincount(idx, Vc.ravel(), M)
        for c in range(3):
            S[:, c] += np.bincount(idx, Sc[:, :, c].ravel(), M)
    V, S = V[:n], S[:n]
    cen = (x[:n] * V[:, None] + S) / (4.0 * np.where(V > 0, V, 1.0)[:, None])
    return V, cen


def ridges(points: np.ndarray, simplices: np.ndarray, n: int, merge_tol: float):
    """Voronoi faces between a point < ``n`` and any other, as ordered loops.

    Returns ``(lo, hi, offsets, loops)``: the face's two points (lo < hi, lo < n) and a
    ragged array of its vertices sorted by angle about their mean; flat tetrahedra are left
    out of the loops (their circumcentre lies on the segment between two neighbouring
    vertices); coincident vertices (closer than ``merge_tol``) are merged. None if two
    coincident vertices come from tetrahedra of seeds only (cospherical seeds, as in
    lattices).
    """
    x = np.asarray(points, float)
    M = len(x)
    simp = simplices[np.any(simplices < n, axis=1)]
    tol = FLAT_TOL * np.ptp(x[:n], axis=0).prod() / max(n, 1)
    _, cT, flat = _circumcentres(x, simp, tol)
    simp, cT = simp[~flat], cT[~flat]           # on a Voronoi edge between their neighbours'
    # (tetrahedron, edge) incidences of the edges with an end < n, grouped by edge
    a = simp[:, _EDGES[:, 0]].ravel()
    b = simp[:, _EDGES[:, 1]].ravel()
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    t_of = np.repeat(np.arange(len(simp)), 6)
    keep = np.flatnonzero(lo < n)
    key = lo[keep] * M + hi[keep]
    order = np.argsort(key)
    key, t_of = key[order], t_of[keep[order]]
    first = np.r_[True, key[1:] != key[:-1]]
    grp = np.cumsum(first) - 1
    G = int(grp[-1]) + 1 if len(grp) else 0
    starts = np.flatnonzero(first)
    glo, ghi = key[starts] // M, key[starts] % M
    V = np.take(cT, t_of, axis=0)
    cnt = np.diff(np.r_[starts, len(key)]).astype(float)
    mean = np.stack([np.bincount(grp, V[:, k], G) for k in range(3)], 1) / cnt[:, None]
    d = np.take(x, ghi, axis=0) - np.take(x, glo, axis=0)
    nrm = d / np.linalg.norm(d, axis=1)[:, None]
    ref = np.where(np.abs(nrm[:, :1]) < 0.9, [[1.0, 0, 0]], [[0, 1.0, 0]])
    e1 = np.cross(nrm, ref)
    e1 /= np.linalg.norm(e1, axis=1)[:, None]
    e2 = np.cross(nrm, e1)
    # the frame of box._order_loops; one sort on group + angle fraction (groups are sorted)
    rr = V - np.take(mean, grp, axis=0)
    ang = np.arctan2(np.einsum("ij,ij->i", rr, np.take(e2, grp, axis=0)),
                     np.einsum("ij,ij->i", rr, np.take(e1, grp, axis=0)))
    srt = np.argsort(grp + (ang + np.pi) * (0.999 / (2.0 * np.pi)))
    V, grp = np.take(V, srt, axis=0), grp[srt]
    # coincident neighbours around a loop: five or more cospherical points. Among seeds only
    # (lattices) the caller wants Qhull's merged facets (None); with mirrors (a seed, another
    # and their mirrors are cocircular, so the spheres through them and a fifth point agree)
    # they are merged: a vertex goes if it coincides with the one before it, then the last
    # ones while they coincide with the first (which stays)
    seeds_only = np.all(simp < n, axis=1)[t_of[srt]]
    dv = V[1:] - V[:-1]
    tol2 = merge_tol * merge_tol
    close = np.r_[False, (grp[1:] == grp[:-1]) & (np.einsum("ij,ij->i", dv, dv) <= tol2)]
    if np.any(close[1:] & seeds_only[1:] & seeds_only[:-1]):
        return None
    if np.any(close):
        V, grp = np.compress(~close, V, axis=0), grp[~close]
    while len(grp):
        offs0 = np.r_[0, np.cumsum(np.bincount(grp, minlength=G))]
        lastv, firstv = offs0[1:] - 1, offs0[:-1]
        dw = np.take(V, lastv, axis=0) - np.take(V, firstv, axis=0)
        wrap = (lastv > firstv) & (np.einsum("ij,ij->i", dw, dw) <= tol2)
        if not np.any(wrap):
            break
        drop = np.ones(len(V), bool)
        drop[lastv[wrap]] = False
        V, grp = np.compress(drop, V, axis=0), grp[drop]
    counts = np.bincount(grp, minlength=G)
    offsets = np.r_[0, np.cumsum(counts)]
    return glo, ghi, offsets, V

"""3D Voronoi cells from the Delaunay tetrahedra (docs/meshing-speed.md, section 3D).

The Delaunay tetrahedralization comes from ``shull`` (S-hull in Rust with Shewchuk's exact
predicates) when it is installed, else from ``scipy.spatial.Delaunay`` (Qhull).
``DEM_DELAUNAY3D=auto|shull|qhull`` (or :data:`ENGINE`) forces either; ``shull`` without the
package raises ImportError.

Volumes and centroids without faces (a Lloyd step)
--------------------------------------------------
Tetrahedron T = (i, j, k, l) with circumcentre c_T, the triangle (i, j, k) with circumcentre
c_f, the edge midpoint m_ij. The Voronoi cell of x_i is the signed union, over the tetrahedra
around x_i and over the ordered pairs (k, l) of the two other vertices of each edge (i, j),
of the tetrahedra (x_i, m_ij, c_f, c_T) of signed volume

    v = |det(x_j - x_i, x_k - x_i, x_l - x_i)| / 12 * beta_k * gamma_l,

beta_k the barycentric coordinate of c_f on k in the triangle, gamma_l that of c_T on l in the
tetrahedron (the circumcentric dual; negative pieces where a circumcentre lies outside its
simplex cancel the overlaps exactly). The same piece, with apex x_j, belongs to the cell of
x_j (it is a pyramid on the bisector plane of height D/2 either way), so twelve pieces per
tetrahedron give V_i = sum v and V_i c_i = sum v (x_i + m_ij + c_f + c_T) / 4.

Faces
-----
The face between seeds a < b is the loop of the circumcentres of the tetrahedra around the
Delaunay edge (a, b), sorted by angle about its mean in the plane normal to b - a. Coincident
circumcentres (five or more cospherical seeds, as in lattices) are merged.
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
# the 12 pieces (i, j, k, l): each edge with (k, l) = (u, w) and (w, u)
_PIECES = np.concatenate([_EDGES, _EDGES[:, [0, 1, 3, 2]]])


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


SHULL_TRIES = 16                 # insertion orders tried before falling back to Qhull


def delaunay(points: np.ndarray):
    """Delaunay tetrahedra of ``points`` (M, 3).

    shull can stop on an internal consistency check on the exactly symmetric point sets of
    the mirror construction (measured: about half of the mirrored sets of 5e4 to 1e5 random
    seeds in the given order, each failure within 0.05 s); its outcome depends on the
    insertion order, so up to
    :data:`SHULL_TRIES` orders are tried (the given one, then seeded permutations) before
    Qhull. Returns ``(simplices, neighbors, engine)``: (T, 4) vertex indices, (T, 4) the
    tetrahedron opposite each corner (-1 on the convex hull), and the engine that gave them
    (``"shull"``, ``"shull-k"`` after k reorderings, or ``"qhull"``).
    """
    x = np.ascontiguousarray(points, float)
    if engine() == "shull":
        import shull
        for k in range(SHULL_TRIES):
            perm = None if k == 0 else np.random.default_rng(k).permutation(len(x))
            try:
                d = shull.Delaunay(x if perm is None else x[perm])
            except ValueError:
                continue
            simp = np.asarray(d.simplices, np.int64)
            nbr = np.asarray(d.neighbors, np.int64)
            if perm is not None:
                simp = perm[simp]
            return simp, nbr, "shull" if k == 0 else f"shull-{k}"
        if ENGINE == "shull":
            raise ValueError(f"shull failed in {SHULL_TRIES} insertion orders")
    from scipy.spatial import Delaunay
    d = Delaunay(x)
    return np.asarray(d.simplices, np.int64), np.asarray(d.neighbors, np.int64), "qhull"


def hull_points(simplices: np.ndarray, neighbors: np.ndarray) -> np.ndarray:
    """Vertex indices on the convex hull (the corners of the faces without a neighbour)."""
    t, corner = np.nonzero(neighbors < 0)
    keep = np.ones((len(t), 4), bool)
    keep[np.arange(len(t)), corner] = False
    return np.unique(simplices[t][keep])


def _circumcentres(x: np.ndarray, simp: np.ndarray, flat_tol: float):
    """|6 V|, the circumcentre and its barycentric coordinates for every tetrahedron, and
    the flat ones (|6 V| <= ``flat_tol``: four cospherical seeds on one circle, as the mirror
    construction makes them; their circumcentre is put at the centre of that circle, on the
    Voronoi edge between the neighbours' circumcentres, and their barycentric coordinates are
    zero, so their pieces vanish)."""
    P = x[simp]                                          # (C, 4, 3)
    e = P[:, 1:] - P[:, :1]                              # (C, 3, 3)
    c23, c31, c12 = (np.cross(e[:, 1], e[:, 2]), np.cross(e[:, 2], e[:, 0]),
                     np.cross(e[:, 0], e[:, 1]))
    D6 = np.einsum("ij,ij->i", e[:, 0], c23)
    flat = np.abs(D6) <= flat_tol
    D = np.where(flat, 1.0, D6)[:, None]
    sq = np.einsum("ijk,ijk->ij", e, e)
    r = (sq[:, :1] * c23 + sq[:, 1:2] * c31 + sq[:, 2:] * c12) / (2.0 * D)
    g = np.stack([np.einsum("ij,ij->i", r, c) for c in (c23, c31, c12)], 1) / D
    gamma = np.concatenate([1.0 - g.sum(1, keepdims=True), g], 1)
    cT = P[:, 0] + r
    if np.any(flat):
        f = np.flatnonzero(flat)
        cT[f] = _triangle_circumcentre(P[f, 0], P[f, 1], P[f, 2])
        gamma[f] = 0.0
    return np.abs(D6), cT, gamma, flat


def _triangle_circumcentre(a, b, c):
    u, v = b - a, c - a
    w = np.cross(u, v)
    ww = np.einsum("ij,ij->i", w, w)
    return a + (np.einsum("ij,ij->i", u, u)[:, None] * np.cross(v, w)
                + np.einsum("ij,ij->i", v, v)[:, None] * np.cross(w, u)) / (2.0 * ww[:, None])


def _geometry(x: np.ndarray, simp: np.ndarray, flat_tol: float):
    """Per tetrahedron: |6 V|, circumcentre (C, 3), its barycentric coordinates (C, 4), the
    face circumcentres (C, 4, 3) (face l: opposite corner l) and the barycentric coordinate
    of each face circumcentre on each corner (C, 4, 4) (zero on the corner l itself)."""
    D6, cT, gamma, _ = _circumcentres(x, simp, flat_tol)
    P = x[simp]
    L = np.zeros((len(simp), 4, 4))                      # squared edge lengths L[p, q]
    for p, q, _, _ in _EDGES:
        d = P[:, q] - P[:, p]
        L[:, p, q] = L[:, q, p] = np.einsum("ij,ij->i", d, d)
    cf = np.empty((len(simp), 4, 3))
    beta = np.zeros((len(simp), 4, 4))
    for l in range(4):
        a, b, c = [m for m in range(4) if m != l]
        la, lb, lc = L[:, b, c], L[:, c, a], L[:, a, b]      # side opposite a, b, c
        wa, wb, wc = la * (lb + lc - la), lb * (lc + la - lb), lc * (la + lb - lc)
        s = wa + wb + wc
        beta[:, l, a], beta[:, l, b], beta[:, l, c] = wa / s, wb / s, wc / s
        cf[:, l] = (beta[:, l, a, None] * P[:, a] + beta[:, l, b, None] * P[:, b]
                    + beta[:, l, c, None] * P[:, c])
    return D6, cT, gamma, cf, beta


def cell_moments(points: np.ndarray, simplices: np.ndarray, n: int):
    """Volume and centroid of the Voronoi cells of the first ``n`` points from the Delaunay
    tetrahedra, without building any face (module docstring).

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
        D6, cT, gamma, cf, beta = _geometry(x, blk, tol)
        r = np.arange(len(blk))
        idx, vol, wsum = [], [], []
        for i, j, k, l in _PIECES:
            v = D6 / 12.0 * beta[:, l, k] * gamma[:, l]
            w = 0.5 * (x[blk[:, i]] + x[blk[:, j]]) + cf[r, l] + cT
            idx += [blk[:, i], blk[:, j]]
            vol += [v, v]
            wsum += [v[:, None] * w] * 2
        idx, vol, wsum = np.concatenate(idx), np.concatenate(vol), np.concatenate(wsum)
        V += np.bincount(idx, vol, M)
        for c in range(3):
            S[:, c] += np.bincount(idx, wsum[:, c], M)
    V, S = V[:n], S[:n]
    cen = (x[:n] * V[:, None] + S) / (4.0 * np.where(V > 0, V, 1.0)[:, None])
    return V, cen


def ridges(points: np.ndarray, simplices: np.ndarray, n: int, merge_tol: float):
    """Voronoi faces between a point < ``n`` and any other, as ordered loops.

    Returns ``(lo, hi, offsets, loops)``: the face's two points (lo < hi, lo < n) and a
    ragged array of its vertices sorted by angle about their mean, coincident vertices
    (closer than ``merge_tol``) merged; flat tetrahedra are left out of the loops (their
    circumcentre lies on the segment between two neighbouring vertices).
    """
    x = np.asarray(points, float)
    M = len(x)
    simp = simplices[np.any(simplices < n, axis=1)]
    tol = FLAT_TOL * np.ptp(x[:n], axis=0).prod() / max(n, 1)
    _, cT, _, flat = _circumcentres(x, simp, tol)
    simp, cT = simp[~flat], cT[~flat]           # on a Voronoi edge between their neighbours'
    # (tetrahedron, edge) incidences of the edges with an end < n, grouped by edge
    a = simp[:, _EDGES[:, 0]].ravel()
    b = simp[:, _EDGES[:, 1]].ravel()
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    t_of = np.repeat(np.arange(len(simp)), 6)
    keep = np.flatnonzero(lo < n)
    key = lo[keep] * M + hi[keep]
    order = np.argsort(key, kind="stable")
    key, t_of = key[order], t_of[keep[order]]
    first = np.r_[True, key[1:] != key[:-1]]
    grp = np.cumsum(first) - 1
    G = int(grp[-1]) + 1 if len(grp) else 0
    starts = np.flatnonzero(first)
    glo, ghi = key[starts] // M, key[starts] % M
    V = cT[t_of]
    cnt = np.diff(np.r_[starts, len(key)]).astype(float)
    mean = np.stack([np.bincount(grp, V[:, k], G) for k in range(3)], 1) / cnt[:, None]
    d = x[ghi] - x[glo]
    nrm = d / np.linalg.norm(d, axis=1)[:, None]
    ref = np.where(np.abs(nrm[:, :1]) < 0.9, [[1.0, 0, 0]], [[0, 1.0, 0]])
    e1 = np.cross(nrm, ref)
    e1 /= np.linalg.norm(e1, axis=1)[:, None]
    e2 = np.cross(nrm, e1)
    rr = V - mean[grp]
    ang = np.arctan2(np.einsum("ij,ij->i", rr, e2[grp]), np.einsum("ij,ij->i", rr, e1[grp]))
    srt = np.lexsort((ang, grp))
    V, grp = V[srt], grp[srt]
    # merge coincident neighbours around each loop: a vertex goes if it coincides with the
    # one before it; then the last ones while they coincide with the first (which stays)
    gap = np.linalg.norm(V[1:] - V[:-1], axis=1)
    close = np.r_[False, (grp[1:] == grp[:-1]) & (gap <= merge_tol)]
    V, grp = V[~close], grp[~close]
    while len(grp):
        offs0 = np.r_[0, np.cumsum(np.bincount(grp, minlength=G))]
        lastv, firstv = offs0[1:] - 1, offs0[:-1]
        wrap = (lastv > firstv) & (np.linalg.norm(V[lastv] - V[firstv], axis=1) <= merge_tol)
        if not np.any(wrap):
            break
        drop = np.ones(len(V), bool)
        drop[lastv[wrap]] = False
        V, grp = V[drop], grp[drop]
    counts = np.bincount(grp, minlength=G)
    offsets = np.r_[0, np.cumsum(counts)]
    return glo, ghi, offsets, V

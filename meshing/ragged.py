"""Ragged polygon arrays: many polygons stored as one vertex array and an offsets array.

Polygon ``k`` is ``vertices[offsets[k]:offsets[k+1]]`` (counter-clockwise, not closed). Every
helper here is vectorised over all polygons at once; this is the one place where the
"next vertex around its polygon" idiom and its relatives are written.

>>> import numpy as np
>>> off = np.array([0, 3, 7])
>>> v = np.array([[0, 0], [1, 0], [0, 1], [0, 0], [2, 0], [2, 2], [0, 2]], float)
>>> next_vertex(off).tolist()
[1, 2, 0, 4, 5, 6, 3]
>>> areas(off, v).tolist()
[0.5, 4.0]
>>> take(off, np.array([1])).tolist()
[3, 4, 5, 6]
"""

from __future__ import annotations

import numpy as np


def next_vertex(offsets: np.ndarray) -> np.ndarray:
    """Index of the next vertex around its polygon, for every vertex."""
    offsets = np.asarray(offsets)
    nxt = np.arange(1, int(offsets[-1]) + 1)
    nxt[offsets[1:] - 1] = offsets[:-1]
    return nxt


def rows(a: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """``a[idx]`` along the first axis, for an index array or a boolean mask: the same
    values by ``np.take`` / ``np.compress``, which on arrays of two or more dimensions are
    several times faster than fancy indexing."""
    idx = np.asarray(idx)
    if idx.dtype == bool:
        return np.compress(idx, a, axis=0)
    return np.take(a, idx, axis=0)


def set_rows(out: np.ndarray, idx: np.ndarray, values: np.ndarray) -> None:
    """``out[idx] = values`` along the first axis (index array), column by column (1-D
    fancy assignment; ``out`` C-contiguous)."""
    if out.ndim == 1:
        out[idx] = values
        return
    if len(idx) == 0:
        return
    o2 = out.reshape(len(out), -1)
    v2 = np.asarray(values).reshape(len(values), -1)
    for k in range(o2.shape[1]):
        o2[idx, k] = v2[:, k]


def next_values(offsets: np.ndarray, values: np.ndarray) -> np.ndarray:
    """``values[next_vertex(offsets)]`` by a shifted copy (no gather)."""
    offsets = np.asarray(offsets)
    out = np.empty_like(values, order="C")
    if len(values) == 0:
        return out
    out[:-1] = values[1:]
    first, end = offsets[:-1], offsets[1:]
    ne = end > first                      # empty polygons have no vertex to wrap
    set_rows(out, end[ne] - 1, rows(values, first[ne]))
    return out


def owner(offsets: np.ndarray) -> np.ndarray:
    """Polygon index of every vertex."""
    offsets = np.asarray(offsets)
    return np.repeat(np.arange(len(offsets) - 1), np.diff(offsets))


def ranges(first: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """Concatenated index ranges ``first[k] : first[k] + counts[k]``."""
    counts = np.asarray(counts)
    start = np.repeat(np.asarray(first) - np.r_[0, np.cumsum(counts)[:-1]], counts)
    return start + np.arange(int(counts.sum()))


def take(offsets: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """Vertex indices of the polygons ``idx``, concatenated (their own offsets follow from
    ``np.diff(offsets)[idx]``)."""
    offsets = np.asarray(offsets)
    return ranges(offsets[idx], offsets[idx + 1] - offsets[idx])


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """z component of a x b for (M, 2) arrays."""
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def edge_cross(offsets: np.ndarray, vertices: np.ndarray):
    """(v_k x v_k+1 for every vertex, polygon of every vertex): the shoelace terms."""
    return cross(vertices, next_values(offsets, vertices)), owner(offsets)


def areas(offsets: np.ndarray, vertices: np.ndarray) -> np.ndarray:
    """Signed areas (shoelace)."""
    c, cell = edge_cross(offsets, vertices)
    return 0.5 * np.bincount(cell, c, minlength=len(offsets) - 1)


def first_moments(offsets: np.ndarray, vertices: np.ndarray) -> np.ndarray:
    """Integrals of x and y over each polygon, (N, 2)."""
    c, cell = edge_cross(offsets, vertices)
    n = len(offsets) - 1
    s = vertices + next_values(offsets, vertices)
    return np.stack([np.bincount(cell, c * s[:, 0], minlength=n),
                     np.bincount(cell, c * s[:, 1], minlength=n)], axis=1) / 6.0


def areas_and_moments(offsets: np.ndarray, vertices: np.ndarray):
    """(signed areas (N,), first moments (N, 2)) in one pass: the same numbers as
    :func:`areas` and :func:`first_moments`."""
    nv = next_values(offsets, vertices)
    c, cell = cross(vertices, nv), owner(offsets)
    n = len(offsets) - 1
    s = vertices + nv
    return (0.5 * np.bincount(cell, c, minlength=n),
            np.stack([np.bincount(cell, c * s[:, 0], minlength=n),
                      np.bincount(cell, c * s[:, 1], minlength=n)], axis=1) / 6.0)


def centroids(offsets: np.ndarray, vertices: np.ndarray) -> np.ndarray:
    """Area centroids (N, 2)."""
    return first_moments(offsets, vertices) / areas(offsets, vertices)[:, None]


def fan_triangles(offsets: np.ndarray, vertices: np.ndarray):
    """The fan triangles (v0, vk, vk+1) of every convex polygon: (polygon, v0, v1, v2, area)
    with one row per triangle."""
    offsets = np.asarray(offsets)
    counts = np.diff(offsets)
    cell = owner(offsets)
    local = np.arange(len(vertices)) - offsets[cell]
    k = np.flatnonzero((local >= 1) & (local <= counts[cell] - 2))
    c = cell[k]
    v0, v1, v2 = rows(vertices, offsets[c]), rows(vertices, k), rows(vertices, k + 1)
    return c, v0, v1, v2, 0.5 * cross(v1 - v0, v2 - v0)


def weighted_moments(offsets: np.ndarray, vertices: np.ndarray, weight=None):
    """Integrals of w and of x w over each convex polygon, exact for w linear in x
    (the interior 3-point rule of degree 2 on the fan triangles). ``weight`` maps (M, 2)
    points to (M,) values; None: w = 1. Returns (integral of w (N,), integral of x w (N, 2))."""
    c, v0, v1, v2, area = fan_triangles(offsets, vertices)
    n = len(offsets) - 1
    w_sum = np.zeros(n)
    wx = np.zeros((n, 2))
    for a, b, d in ((v0, v1, v2), (v1, v2, v0), (v2, v0, v1)):
        q = (4.0 * a + b + d) / 6.0
        w = area / 3.0 * (1.0 if weight is None else weight(q))
        w_sum += np.bincount(c, w, n)
        wx[:, 0] += np.bincount(c, w * q[:, 0], n)
        wx[:, 1] += np.bincount(c, w * q[:, 1], n)
    return w_sum, wx


def drop_duplicate_vertices(offsets: np.ndarray, verts: np.ndarray, eps: float):
    """Remove vertices within ``eps`` of the next one around their polygon (keeps >= 3)."""
    offsets = np.asarray(offsets)
    if len(verts) == 0:
        return offsets, verts
    # |next - this| per vertex: a shifted difference, the wrap-around of each polygon apart
    dv = np.empty_like(verts)
    np.subtract(verts[1:], verts[:-1], out=dv[:-1])
    first, end = offsets[:-1], offsets[1:]
    ne = end > first
    set_rows(dv, end[ne] - 1, rows(verts, first[ne]) - rows(verts, end[ne] - 1))
    np.abs(dv, out=dv)
    cand = np.flatnonzero((dv[:, 0] <= eps) & (dv[:, 1] <= eps))
    if len(cand) == 0:
        return offsets, verts
    cand = cand[np.hypot(dv[cand, 0], dv[cand, 1]) <= eps]
    if len(cand) == 0:
        return offsets, verts
    # only the polygons holding a duplicate: each keeps its duplicates if fewer than 3
    # vertices would be left
    cell = np.searchsorted(offsets, cand, side="right") - 1       # ascending
    run = np.r_[0, np.flatnonzero(cell[1:] != cell[:-1]) + 1]
    n_dup = np.diff(np.r_[run, len(cell)])
    poly = cell[run]
    cand = cand[np.repeat(offsets[poly + 1] - offsets[poly] - n_dup >= 3, n_dup)]
    if len(cand) == 0:
        return offsets, verts
    keep = np.ones(len(verts), bool)
    keep[cand] = False
    return offsets - np.searchsorted(cand, offsets), rows(verts, keep)

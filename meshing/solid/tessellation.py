"""The 3D Voronoi tessellation as one dataclass of numpy arrays (docs/formulation-3d.md).

Conventions (SI units, those of the input coordinates)
------------------------------------------------------
- Particle ``i`` is the seed ``seeds[i]`` (3,), its cell has volume ``volume[i]`` and
  centroid ``centroid[i]``.
- Link ``f`` joins ``link_cells[f] = (i, j)`` through a planar face of area ``link_area[f]``,
  centroid ``link_centroid[f]``, unit normal ``link_normal[f] = (x_j - x_i)/D`` (the unit line
  of centres: Voronoi faces are perpendicular bisectors) and in-plane second-moment tensor
  ``link_moment[f] = int_f (s (x) s) dA`` with s = x - c (3x3, zero along the normal);
  ``link_distance[f] = D``.
- Free face ``k`` of cell ``face_cell[k]`` lies on the boundary, tagged ``tags[face_tag[k]]``,
  with area, centroid, outward unit normal, ``face_distance[k]`` = h (seed to face plane) and
  the same second-moment tensor.
- Polygons (for export and checks): polygon ``p`` is ``poly_points[poly_offsets[p]:
  poly_offsets[p+1]]`` (an ordered vertex loop, not closed); polygons ``0 .. L-1`` are the
  links, ``L .. L+F-1`` the free faces. A cell's polyhedron is the set of the polygons of its
  links and free faces (:meth:`Tessellation3D.cell_faces`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

_ARRAYS = ("seeds", "region", "volume", "centroid", "link_cells", "link_area",
           "link_centroid", "link_normal", "link_moment", "link_distance", "link_tag",
           "face_cell", "face_tag", "face_area", "face_centroid", "face_normal",
           "face_distance", "face_moment", "poly_offsets", "poly_points")


@dataclass(eq=False)
class Tessellation3D:
    """Cells, links, free faces and face polygons of a 3D Voronoi tessellation."""

    seeds: np.ndarray          # (N, 3)
    region: np.ndarray         # (N,)
    volume: np.ndarray         # (N,)
    centroid: np.ndarray       # (N, 3)
    link_cells: np.ndarray     # (L, 2)
    link_area: np.ndarray      # (L,)   S
    link_centroid: np.ndarray  # (L, 3) c
    link_normal: np.ndarray    # (L, 3) n, from seed i to seed j
    link_moment: np.ndarray    # (L, 3, 3) in-plane second moment about c
    link_distance: np.ndarray  # (L,)   D
    link_tag: np.ndarray       # (L,) -1 or index into tags (interface)
    face_cell: np.ndarray      # (F,)
    face_tag: np.ndarray       # (F,)
    face_area: np.ndarray      # (F,)
    face_centroid: np.ndarray  # (F, 3)
    face_normal: np.ndarray    # (F, 3) outward
    face_distance: np.ndarray  # (F,) h
    face_moment: np.ndarray    # (F, 3, 3)
    poly_offsets: np.ndarray   # (L+F+1,)
    poly_points: np.ndarray    # (M, 3)
    region_names: tuple = ("solid",)
    tags: tuple = ()
    stats: dict = field(default_factory=dict)

    @property
    def n_cells(self) -> int:
        return int(self.seeds.shape[0])

    @property
    def n_links(self) -> int:
        return int(self.link_cells.shape[0])

    @property
    def n_faces(self) -> int:
        return int(self.face_cell.shape[0])

    def tag_id(self, tag: str) -> int:
        try:
            return self.tags.index(tag)
        except ValueError:
            raise KeyError(f"unknown tag {tag!r}; the tessellation has {list(self.tags)}") from None

    def faces_with_tag(self, tag: str) -> np.ndarray:
        return np.flatnonzero(self.face_tag == self.tag_id(tag))

    def cell_faces(self):
        """(owner, polygon) pairs of every cell face, sorted by owner: each link polygon
        appears twice (for i and j), each free-face polygon once."""
        L = self.n_links
        owner = np.concatenate([self.link_cells[:, 0], self.link_cells[:, 1], self.face_cell])
        poly = np.concatenate([np.arange(L), np.arange(L), L + np.arange(self.n_faces)])
        order = np.argsort(owner, kind="stable")
        return owner[order], poly[order]

    def check(self, rtol: float = 1e-9) -> dict:
        """Closure checks: each cell's oriented face areas sum to zero (a closed polyhedron)
        and V = sum over faces of (1/3) (distance to the face plane) * area (pyramids from the
        seed). Returns the largest relative errors."""
        N = self.n_cells
        i, j = self.link_cells[:, 0], self.link_cells[:, 1]
        Sn = self.link_area[:, None] * self.link_normal
        closure = np.zeros((N, 3))
        for k in range(3):
            closure[:, k] = (np.bincount(i, Sn[:, k], N) - np.bincount(j, Sn[:, k], N)
                             + np.bincount(self.face_cell, self.face_area * self.face_normal[:, k], N))
        pyr = (np.bincount(i, self.link_area * self.link_distance / 6, N)
               + np.bincount(j, self.link_area * self.link_distance / 6, N)
               + np.bincount(self.face_cell, self.face_area * self.face_distance / 3, N))
        scale = self.volume ** (2.0 / 3.0)
        return dict(closure=float(np.max(np.linalg.norm(closure, axis=1) / scale)),
                    volume=float(np.max(np.abs(pyr - self.volume) / self.volume)))

    def save(self, path) -> None:
        path = Path(path)
        tmp = path.with_name(path.name + ".tmp.npz")
        np.savez_compressed(tmp, region_names=np.array(self.region_names, dtype=str),
                            tags=np.array(self.tags, dtype=str), stats=np.array(repr(self.stats)),
                            **{k: getattr(self, k) for k in _ARRAYS})
        tmp.replace(path)

    @classmethod
    def load(cls, path) -> "Tessellation3D":
        import ast
        with np.load(path, allow_pickle=False) as d:
            return cls(**{k: d[k] for k in _ARRAYS},
                       region_names=tuple(str(s) for s in d["region_names"]),
                       tags=tuple(str(s) for s in d["tags"]),
                       stats=ast.literal_eval(str(d["stats"])))

    def replace(self, **changes) -> "Tessellation3D":
        return dataclasses.replace(self, **changes)


# ------------------------------------------------------------------ polygon geometry
def ragged_owner(offsets: np.ndarray) -> np.ndarray:
    """Polygon index of every vertex of a ragged array."""
    return np.repeat(np.arange(len(offsets) - 1), np.diff(offsets))


def next_vertex(offsets: np.ndarray) -> np.ndarray:
    """Index of the next vertex around its loop, for every vertex."""
    m = int(offsets[-1])
    nxt = np.arange(1, m + 1)
    nxt[offsets[1:] - 1] = offsets[:-1]
    return nxt


def polygon_measures(offsets: np.ndarray, points: np.ndarray):
    """Area, centroid, unit normal (right-hand rule of the loop) and in-plane second moment
    ``int s (x) s dA`` about the centroid of planar convex polygons (ragged loops).

    Fan triangulation from the vertex mean m: triangle (m, v_k, v_k+1). For a triangle
    with vertices p0, p1, p2 relative to m, int s s^T dA = (A/12)(sum p p^T + P P^T),
    P = p0 + p1 + p2; the tensor is moved to the centroid by -A d d^T.
    """
    owner = ragged_owner(offsets)
    n = len(offsets) - 1
    counts = np.diff(offsets).astype(float)
    mean = np.stack([np.bincount(owner, points[:, k], n) for k in range(3)], 1) / counts[:, None]
    p1 = points - np.take(mean, owner, axis=0)
    p2 = np.take(p1, next_vertex(offsets), axis=0)
    cr = 0.5 * np.cross(p1, p2)                       # oriented triangle areas (vectors)
    avec = np.stack([np.bincount(owner, cr[:, k], n) for k in range(3)], 1)
    area = np.linalg.norm(avec, axis=1)
    normal = avec / np.where(area > 0, area, 1.0)[:, None]
    a = np.einsum("ij,ij->i", cr, np.take(normal, owner, axis=0))   # signed triangle areas
    tc = (p1 + p2) / 3.0
    first = np.stack([np.bincount(owner, a * tc[:, k], n) for k in range(3)], 1)
    d = first / np.where(area > 0, area, 1.0)[:, None]
    P = p1 + p2
    w = a / 12.0
    Q = np.empty((n, 3, 3))
    for r in range(3):                                # the six components, one pass each
        for c in range(r, 3):
            Q[:, r, c] = np.bincount(owner, w * (p1[:, r] * p1[:, c] + p2[:, r] * p2[:, c]
                                                 + P[:, r] * P[:, c]), n)
            Q[:, c, r] = Q[:, r, c]
    Q -= area[:, None, None] * d[:, :, None] * d[:, None, :]
    return area, mean + d, normal, Q


def cell_volumes(n_cells, seeds, owner, poly, offsets, points):
    """Volume and centroid of convex cells from their face polygons (pyramids from the seed:
    tetrahedra (x_i, m_p, v_k, v_k+1) with m_p the polygon's vertex mean)."""
    vowner = ragged_owner(offsets)
    counts = np.diff(offsets)
    P = len(counts)
    mean = np.stack([np.bincount(vowner, points[:, k], P) for k in range(3)], 1) / counts[:, None]
    nxt = next_vertex(offsets)
    # every (cell, polygon) pair expands to the polygon's vertices
    reps = counts[poly]
    pair = np.repeat(np.arange(len(poly)), reps)
    start = np.repeat(offsets[poly], reps)
    local = np.arange(len(pair)) - np.repeat(np.cumsum(reps) - reps, reps)
    v = start + local
    cell = owner[pair]
    x = seeds[cell]
    a, b, c = mean[poly[pair]] - x, points[v] - x, points[nxt[v]] - x
    vol = np.abs(np.einsum("ij,ij->i", a, np.cross(b, c))) / 6.0
    V = np.bincount(cell, vol, n_cells)
    cen = np.stack([np.bincount(cell, vol * (a + b + c)[:, k] / 4.0, n_cells) for k in range(3)], 1)
    return V, seeds + cen / np.where(V > 0, V, 1.0)[:, None]


def rotational_inertia(Q: np.ndarray, normal: np.ndarray):
    """Bending part J_b = tr(Q)(I - n n) - Q and torsion part J_t = tr(Q) n n of the face's
    rotational inertia tensor J = tr(Q) I - Q (docs/formulation-3d.md, eq. 3D-6)."""
    tr = np.trace(Q, axis1=1, axis2=2)
    nn = normal[:, :, None] * normal[:, None, :]
    J_t = tr[:, None, None] * nn
    J_b = tr[:, None, None] * (np.eye(3) - nn) - Q
    return J_b, J_t

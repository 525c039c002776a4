"""The conforming Voronoi tessellation as one dataclass of numpy arrays.

Everything downstream (the DEM model, loads, post-processing, export) reads a
:class:`Tessellation`; nothing in it refers back to the geometry objects that made it.
Units are those of the input coordinates (SI: metres).

Conventions
-----------
- Particle ``i`` is the Voronoi seed ``seeds[i]``; its cell is the polygon
  ``cell_vertices[cell_offsets[i]:cell_offsets[i+1]]`` (counter-clockwise, not closed).
- A link ``f`` joins ``link_cells[f] = (i, j)``; its face is the straight segment
  ``link_ends[f]`` of length ``link_length[f]`` and centroid ``link_centroid[f]``.
  Links are true Voronoi faces: perpendicular bisectors of ``seeds[j] - seeds[i]``.
  ``link_tag[f]`` is -1 inside a region, else the index in ``tags`` of the interface
  ``"A|B"`` the face lies on.
- A free face ``k`` is a straight piece of the domain boundary owned by cell
  ``face_cell[k]``, tagged ``tags[face_tag[k]]``, with outward unit normal
  ``face_normal[k]`` and ``face_distance[k]`` the distance from the seed to the face's line.
- In axisymmetric use the first coordinate is r: ``cell_r_area`` is the integral of r over a
  cell and ``link_r_length`` / ``face_r_length`` the integral of r over a face (exact for
  straight faces: length times the r of the centroid).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .ragged import areas as polygon_areas
from .ragged import centroids as polygon_centroids
from .ragged import first_moments as polygon_first_moments

_ARRAY_FIELDS = (
    "seeds", "region", "cell_offsets", "cell_vertices", "area", "cell_r_area",
    "link_cells", "link_length", "link_centroid", "link_ends", "link_tag",
    "face_cell", "face_tag", "face_length", "face_centroid", "face_normal",
    "face_ends", "face_distance",
)


@dataclass(eq=False)
class Tessellation:
    """Cells, links and free faces of a conforming Voronoi tessellation (see module doc)."""

    seeds: np.ndarray            # (N, 2) particle positions (Voronoi seeds)
    region: np.ndarray           # (N,) region index of each cell
    cell_offsets: np.ndarray     # (N+1,) offsets into cell_vertices
    cell_vertices: np.ndarray    # (M, 2) polygon vertices, counter-clockwise per cell
    area: np.ndarray             # (N,) cell area
    cell_r_area: np.ndarray      # (N,) integral of x (= r) over the cell
    link_cells: np.ndarray       # (L, 2) particle indices (i, j)
    link_length: np.ndarray      # (L,) face length
    link_centroid: np.ndarray    # (L, 2) face centroid
    link_ends: np.ndarray        # (L, 2, 2) face end points
    link_tag: np.ndarray         # (L,) -1 or index into tags (interface "A|B")
    face_cell: np.ndarray        # (F,) owning cell of each free face
    face_tag: np.ndarray         # (F,) index into tags
    face_length: np.ndarray      # (F,)
    face_centroid: np.ndarray    # (F, 2)
    face_normal: np.ndarray      # (F, 2) outward unit normal
    face_ends: np.ndarray        # (F, 2, 2)
    face_distance: np.ndarray    # (F,) distance from the seed to the face's line (h_f)
    region_names: tuple[str, ...] = ()
    tags: tuple[str, ...] = ()
    stats: dict = field(default_factory=dict)  # dropped faces, chord tolerance, timings

    # ------------------------------------------------------------------ sizes
    @property
    def n_cells(self) -> int:
        return int(self.seeds.shape[0])

    @property
    def n_links(self) -> int:
        return int(self.link_cells.shape[0])

    @property
    def n_faces(self) -> int:
        return int(self.face_cell.shape[0])

    # ------------------------------------------------------- derived measures
    @property
    def link_r_length(self) -> np.ndarray:
        """Integral of r over each link face (axisymmetric S_f per radian)."""
        return self.link_length * self.link_centroid[:, 0]

    @property
    def face_r_length(self) -> np.ndarray:
        """Integral of r over each free face."""
        return self.face_length * self.face_centroid[:, 0]

    @property
    def cell_centroid(self) -> np.ndarray:
        """Area centroid of every cell (N, 2)."""
        return polygon_centroids(self.cell_offsets, self.cell_vertices)

    def cell_polygon(self, i: int) -> np.ndarray:
        """Vertices of cell ``i`` (counter-clockwise, not closed)."""
        return self.cell_vertices[self.cell_offsets[i]:self.cell_offsets[i + 1]]

    def tag_id(self, tag: str) -> int:
        """Index of ``tag`` in :attr:`tags`; a clear error for an unknown tag."""
        try:
            return self.tags.index(tag)
        except ValueError:
            raise KeyError(f"unknown tag {tag!r}; the tessellation has {list(self.tags)}") from None

    def region_id(self, name: str) -> int:
        """Index of region ``name``; a clear error for an unknown region."""
        try:
            return self.region_names.index(name)
        except ValueError:
            raise KeyError(f"unknown region {name!r}; the tessellation has "
                           f"{list(self.region_names)}") from None

    def faces_with_tag(self, tag: str) -> np.ndarray:
        """Indices of the free faces carrying ``tag``."""
        return np.flatnonzero(self.face_tag == self.tag_id(tag))

    def links_with_tag(self, tag: str) -> np.ndarray:
        """Indices of the interface links carrying ``tag`` (e.g. ``"shell|ring"``)."""
        return np.flatnonzero(self.link_tag == self.tag_id(tag))

    # -------------------------------------------------------------- file I/O
    def save(self, path: str | Path) -> None:
        """Write to a compressed ``.npz`` file (atomically: temporary file, then rename)."""
        path = Path(path)
        tmp = path.with_name(path.name + ".tmp.npz")
        arrays = {name: getattr(self, name) for name in _ARRAY_FIELDS}
        np.savez_compressed(tmp, region_names=np.array(self.region_names, dtype=str),
                            tags=np.array(self.tags, dtype=str),
                            stats=np.array(repr(self.stats)), **arrays)
        tmp.replace(path)

    @classmethod
    def load(cls, path: str | Path) -> "Tessellation":
        """Read a file written by :meth:`save`."""
        import ast
        with np.load(path, allow_pickle=False) as data:
            arrays = {name: data[name] for name in _ARRAY_FIELDS}
            return cls(**arrays, region_names=tuple(str(s) for s in data["region_names"]),
                       tags=tuple(str(s) for s in data["tags"]),
                       stats=ast.literal_eval(str(data["stats"])))

    def replace(self, **changes) -> "Tessellation":
        return dataclasses.replace(self, **changes)

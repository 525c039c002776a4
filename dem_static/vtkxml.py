"""VTK XML files (.vtu, .vtp) written directly from numpy arrays: raw appended binary.

A :class:`Mesh` holds what the VTK formats need -- points, the cells as ``connectivity``
and end ``offsets``, the VTK cell ``types``, and {name: array} of cell and point data --
and :meth:`Mesh.save` writes it as an XML UnstructuredGrid (``.vtu``) or PolyData
(``.vtp``) file with every array in one appended block, uncompressed (``encoding="raw"``,
64-bit block headers, the machine's byte order): the bytes of each numpy array go to the
file as they are, with no VTK object, no copy into Python bytes and no zlib. A scene run's
whole write stage at 10^5 particles (``python3 -m verification.bench_write``): 0.155 s CPU
against 2.17 s through pyvista and VTK's zlib writer, for files about twice as large.
ParaView, VTK (``pyvista.read``) and meshio read the ``.vtu`` files except the polyhedra
(see :class:`Mesh`); meshio has no ``.vtp`` reader at all.

:meth:`Mesh.to_pyvista` gives the same mesh as a pyvista grid, for rendering or filters.

>>> import numpy as np, tempfile, pathlib
>>> m = Mesh(points=np.array([[0., 0, 0], [1, 0, 0], [0, 1, 0]]),
...          connectivity=np.array([0, 1, 2]), offsets=np.array([3]), types=np.array([5]),
...          cell_data={"id": np.array([7])})
>>> path = pathlib.Path(tempfile.mkdtemp()) / "t.vtu"
>>> m.save(path)
>>> import pyvista as pv
>>> g = pv.read(path); int(g.n_cells), int(g.cell_data["id"][0])
(1, 7)
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = ["Mesh", "LINE", "TRIANGLE", "POLYGON", "QUAD", "WEDGE", "POLYHEDRON"]

LINE, TRIANGLE, POLYGON, QUAD, WEDGE, POLYHEDRON = 3, 5, 7, 9, 13, 42   # VTK cell types

_TYPES = {"f8": "Float64", "f4": "Float32", "i8": "Int64", "i4": "Int32", "i2": "Int16",
          "i1": "Int8", "u8": "UInt64", "u4": "UInt32", "u2": "UInt16", "u1": "UInt8"}
_ORDER = "LittleEndian" if sys.byteorder == "little" else "BigEndian"


@dataclass
class Mesh:
    """Points (n, 3), cells (``connectivity`` into the points, ``offsets``: the end of each
    cell in ``connectivity``, ``types``: VTK cell types), cell and point data
    (arrays of n_cells or n_points rows; 2D arrays are vectors or tensors).

    Polyhedra (``POLYHEDRON`` cells, .vtu only) also need ``faces``: per cell the stream
    [n_faces, n_0, ids..., n_1, ids..., ...], concatenated, and ``faceoffsets``: the end of
    each cell's stream in ``faces``. They are written in the XML layout VTK wrote up to
    file version 2.2 (``faces``/``faceoffsets`` arrays; VTK 9.4 and later write 2.3 with
    four other arrays), which every VTK and ParaView since 9.1 / 5.10 reads. The file says
    version 2.2 rather than 1.0 on purpose: meshio (5.3) reads 1.0 polyhedra but pairs the
    cell data of polyhedra with different vertex counts with the wrong cells, and refuses
    2.2 with a clear message ("Unknown VTU file version"); files without polyhedra are
    version 1.0, which meshio reads."""

    points: np.ndarray
    connectivity: np.ndarray
    offsets: np.ndarray
    types: np.ndarray
    cell_data: dict = field(default_factory=dict)
    point_data: dict = field(default_factory=dict)
    faces: np.ndarray | None = None
    faceoffsets: np.ndarray | None = None

    @property
    def n_cells(self) -> int:
        return len(self.offsets)

    def save(self, path) -> None:
        """Write ``.vtu`` (UnstructuredGrid) or ``.vtp`` (PolyData: every cell must then be
        a line, or every cell a polygon) according to the suffix."""
        path = Path(path)
        if path.suffix == ".vtu":
            _write(path, self, polydata=False)
        elif path.suffix == ".vtp":
            _write(path, self, polydata=True)
        else:
            raise ValueError(f"VTK XML output {str(path)!r} must end in .vtu or .vtp")

    def legacy_cells(self) -> np.ndarray:
        """The cells as VTK's legacy stream [n0, ids..., n1, ids..., ...]."""
        off = np.asarray(self.offsets, np.int64)
        counts = np.diff(off, prepend=0)
        n, m = len(counts), int(off[-1]) if len(off) else 0
        out = np.empty(n + m, np.int64)
        head = off - counts + np.arange(n)
        out[head] = counts
        mask = np.ones(n + m, bool)
        mask[head] = False
        out[mask] = self.connectivity
        return out

    def to_pyvista(self, polydata=False):
        """The mesh as a ``pyvista.UnstructuredGrid`` (or ``PolyData``) with its data."""
        import pyvista as pv

        if self.faces is not None:
            raise ValueError("to_pyvista: polyhedra are read back with pyvista.read")

        cells = self.legacy_cells()
        if polydata:
            kind = "lines" if np.all(np.asarray(self.types) == LINE) else "faces"
            grid = pv.PolyData(np.asarray(self.points, float), **{kind: cells})
        else:
            grid = pv.UnstructuredGrid(cells, np.asarray(self.types, np.uint8),
                                       np.asarray(self.points, float))
        for name, a in self.cell_data.items():
            grid.cell_data[name] = a
        for name, a in self.point_data.items():
            grid.point_data[name] = a
        return grid


def _array(a) -> np.ndarray:
    a = np.asarray(a)
    if a.dtype == bool:
        a = a.astype(np.uint8)
    key = f"{a.dtype.kind}{a.dtype.itemsize}"
    if key not in _TYPES:
        raise TypeError(f"VTK XML: arrays of dtype {a.dtype} cannot be written")
    return np.ascontiguousarray(a)


def _write(path: Path, mesh: Mesh, polydata: bool) -> None:
    points = _array(np.asarray(mesh.points, float))
    n_points, n_cells = len(points), mesh.n_cells
    types = np.asarray(mesh.types, np.uint8)
    if polydata:
        if np.all(types == LINE):
            section, count = "Lines", "NumberOfLines"
        elif np.all((types == POLYGON) | (types == TRIANGLE) | (types == QUAD)):
            section, count = "Polys", "NumberOfPolys"
        else:
            raise ValueError("a .vtp file holds lines or polygons, not cells of other types")
    blocks = []                       # the arrays in the order of their XML tags
    xml = []

    def data_array(name, a, components=True):
        a = _array(a)
        ncomp = int(np.prod(a.shape[1:])) if a.ndim > 1 else 1
        attr = f' NumberOfComponents="{ncomp}"' if components and ncomp > 1 else ""
        xml.append(f'<DataArray type="{_TYPES[f"{a.dtype.kind}{a.dtype.itemsize}"]}" '
                   f'Name="{name}"{attr} format="appended" offset="{{}}"/>')
        blocks.append((len(xml) - 1, a))

    def attributes(tag, arrays, rows):
        if not arrays:
            xml.append(f"<{tag}/>")
            return
        first = next(iter(arrays))
        xml.append(f'<{tag} Scalars="{first}">')
        for name, a in arrays.items():
            if len(a) != rows:
                raise ValueError(f"VTK XML: {tag} {name!r} has {len(a)} rows, expected {rows}")
            data_array(name, a)
        xml.append(f"</{tag}>")

    kind = "PolyData" if polydata else "UnstructuredGrid"
    longest = max(n_points, len(mesh.connectivity), 0 if mesh.faces is None else len(mesh.faces))
    index = np.int32 if longest < 2 ** 31 - 1 else np.int64
    if polydata:
        counts = {"NumberOfVerts": 0, "NumberOfLines": 0, "NumberOfStrips": 0,
                  "NumberOfPolys": 0}
        counts[count] = n_cells
        piece = " ".join(f'{k}="{v}"' for k, v in counts.items())
        xml.append(f'<Piece NumberOfPoints="{n_points}" {piece}>')
    else:
        xml.append(f'<Piece NumberOfPoints="{n_points}" NumberOfCells="{n_cells}">')
    attributes("PointData", mesh.point_data, n_points)
    attributes("CellData", mesh.cell_data, n_cells)
    xml.append("<Points>")
    data_array("Points", points)
    xml.append("</Points>")
    xml.append(f"<{section}>" if polydata else "<Cells>")
    data_array("connectivity", np.asarray(mesh.connectivity).astype(index, copy=False))
    data_array("offsets", np.asarray(mesh.offsets).astype(index, copy=False))
    if not polydata:
        data_array("types", types)
    if mesh.faces is not None:
        if polydata:
            raise ValueError("a .vtp file holds lines or polygons, not polyhedra")
        data_array("faces", np.asarray(mesh.faces).astype(index, copy=False))
        data_array("faceoffsets", np.asarray(mesh.faceoffsets).astype(index, copy=False))
    xml.append(f"</{section}>" if polydata else "</Cells>")
    xml.append("</Piece>")
    # The blocks go into the appended data in the reverse order of their tags: VTK seeks
    # every block by its offset, and meshio's reader, which rewrites the offsets one tag at a
    # time and looks each one up by value, then never meets a rewritten offset first.
    offset = 0
    for line, a in reversed(blocks):
        xml[line] = xml[line].format(offset)
        offset += 8 + a.nbytes
    version = "2.2" if mesh.faces is not None else "1.0"     # see Mesh
    head = (f'<?xml version="1.0"?>\n<VTKFile type="{kind}" version="{version}" '
            f'byte_order="{_ORDER}" header_type="UInt64">\n<{kind}>\n' + "\n".join(xml)
            + f'\n</{kind}>\n<AppendedData encoding="raw">\n_')
    with open(path, "wb") as fh:
        fh.write(head.encode())
        for _, a in reversed(blocks):
            fh.write(np.uint64(a.nbytes).tobytes())
            fh.write(a.reshape(-1).view(np.uint8))
        fh.write(b"\n</AppendedData>\n</VTKFile>\n")

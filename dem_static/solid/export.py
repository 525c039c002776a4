"""VTK export of a solved 3D problem: VTK XML files written from the arrays
(:mod:`dem_static.vtkxml`, raw appended binary), atomically.

``out.vtu``: one polyhedron per particle (each cell owns copies of its face vertices), cell
data ``particle_id``, ``region``, ``displacement`` (3), ``rotation`` (3), ``stress`` (6,
order sxx syy szz syz sxz sxy) and each component, ``volumetric_strain``, ``volume``; point
data ``displacement``: the particle's rigid motion at its vertices (Warp By Vector draws the
deformed particles). With a recovered field (``recovery=``, :mod:`dem_static.recovery`;
scene runs pass it) also ``recovered_stress`` (6), ``recovered_sxx ...`` and
``error_indicator`` (eta_i^2), and ``out.faces.vtu``: the free faces as polygons with
``face_id``, ``cell``, ``tag``, ``normal``, ``surface_stress`` (6) and ``surface_sxx ...``
(the recovered stress with sigma n = t imposed). ``out.links.vtu`` (``links=True``): lines
between seeds with ``force`` (on i from j), ``normal_force`` (tension positive) and
``moment``. The names are those of the 2D export (:mod:`dem_static.export`).

``out.polygons.vtu``: the same particles for readers without polyhedra: every face of every
particle as a polygon (in particle order, the particle's faces together), with its
particle's cell data and ``particle_id``, and the same points and point data. The
polyhedra are written in the layout of VTK file version 1.0 (``faces`` and ``faceoffsets``
arrays), which VTK, ParaView and pyvista read; meshio (5.3) reads that layout but groups the
cell data of polyhedra with different vertex counts wrongly, and cannot read VTK's own
version 2.3 at all: with meshio read ``out.polygons.vtu`` (every field, per face) or the
``.npz``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from dem_static.export import atomic_write_many, vtk_files
from dem_static.vtkxml import LINE, POLYGON, POLYHEDRON, QUAD, TRIANGLE, Mesh

from .post import VOIGT, particle_stress


def polyhedron_cells(tess):
    """(points, cells) of the VTK legacy polyhedron layout
    [size, n_faces, n_0, ids..., n_1, ids..., ...] per cell, vectorised."""
    owner, poly = tess.cell_faces()
    off = np.asarray(tess.poly_offsets)
    cnt = np.diff(off)[poly]
    N = tess.n_cells
    # every (cell, polygon) pair gets its own copy of the polygon's vertices
    vstart = np.r_[0, np.cumsum(cnt)[:-1]]
    local = np.arange(cnt.sum()) - np.repeat(vstart, cnt)
    points = np.asarray(tess.poly_points)[np.repeat(off[poly], cnt) + local]
    length = 1 + cnt
    before = np.r_[0, np.cumsum(length)[:-1]]
    face_start = before + 2 * (owner + 1)
    per_cell = np.bincount(owner, length, N).astype(np.int64)
    n_faces = np.bincount(owner, minlength=N)
    cell_start = np.r_[0, np.cumsum(per_cell)[:-1]] + 2 * np.arange(N)
    total = int(per_cell.sum() + 2 * N)
    cells = np.empty(total, np.int64)
    cells[cell_start] = per_cell + 1
    cells[cell_start + 1] = n_faces
    cells[face_start] = cnt
    cells[np.repeat(face_start + 1, cnt) + local] = np.arange(cnt.sum())
    return points, cells, np.repeat(owner, cnt)


def _vtk_grid(points, cells, types, cell_data, point_data=None):
    """A vtkUnstructuredGrid from the legacy cell stream ``cells`` (polyhedra included), the
    cell ``types`` and {name: array} of cell and point data; vtkmodules only (importing
    pyvista costs about a second), for rendering in memory (:func:`picture`)."""
    from vtkmodules.util.numpy_support import numpy_to_vtk, numpy_to_vtkIdTypeArray
    from vtkmodules.vtkCommonCore import vtkPoints
    from vtkmodules.vtkCommonDataModel import vtkCellArray, vtkUnstructuredGrid

    grid = vtkUnstructuredGrid()
    pts = vtkPoints()
    pts.SetData(numpy_to_vtk(np.ascontiguousarray(points, float), deep=True))
    grid.SetPoints(pts)
    ca = vtkCellArray()
    ca.ImportLegacyFormat(numpy_to_vtkIdTypeArray(np.ascontiguousarray(cells, np.int64),
                                                  deep=True))
    grid.SetCells(numpy_to_vtk(np.ascontiguousarray(types, np.uint8), deep=True), ca)
    for data, arrays in ((grid.GetCellData(), cell_data), (grid.GetPointData(), point_data or {})):
        for name, a in arrays.items():
            va = numpy_to_vtk(np.ascontiguousarray(a), deep=True)
            va.SetName(name)
            data.AddArray(va)
        if arrays:
            data.SetActiveScalars(next(iter(arrays)))    # as pyvista does: the first array
    return grid


_POLYGON_TYPES = {3: TRIANGLE, 4: QUAD}          # else POLYGON


def _polygon_types(cnt):
    types = np.full(len(cnt), POLYGON, np.uint8)
    for n, t in _POLYGON_TYPES.items():
        types[cnt == n] = t
    return types


def _particles(problem, solution, tess=None, recovery=None, forces=None, stress=None):
    """(points, legacy polyhedron stream, vertex owner, cell data, point data) of the
    particles (module doc); ``stress``: the reported particle stress (N, 6) (default the
    Love-Weber :func:`particle_stress`)."""
    from .forces import contact_forces

    tess = tess_of(problem, tess)
    if tess is None or tess.n_cells != problem.model.n_particles:
        raise ValueError("particle_grid needs the model's Tessellation3D (tess=...)")
    m = problem.model
    cf = contact_forces(problem, solution.vector) if forces is None else forces
    points, cells, vowner = polyhedron_cells(tess)
    sigma = particle_stress(problem, solution, forces=cf) if stress is None else stress
    data = {"particle_id": np.arange(m.n_particles), "region": m.region,
            "displacement": solution.u, "rotation": solution.theta, "stress": sigma}
    data.update({name: sigma[:, k] for k, name in enumerate(VOIGT)})
    data["volumetric_strain"] = cf.eps_v
    data["volume"] = m.V
    if recovery is not None:
        data["recovered_stress"] = recovery.stress
        data.update({f"recovered_{name}": recovery.stress[:, k] for k, name in enumerate(VOIGT)})
        data["error_indicator"] = recovery.indicator
    moved = solution.u[vowner] + np.cross(solution.theta[vowner], points - m.x[vowner])
    return points, cells, vowner, data, {"displacement": moved}


def particle_grid(problem, solution, tess=None, recovery=None, forces=None, stress=None):
    """The particles as polyhedra with their fields (module doc), as a vtkUnstructuredGrid;
    ``forces``: the solution's :func:`contact_forces`, if already computed; ``stress``: the
    reported particle stress (default Love-Weber)."""
    points, cells, _, data, point_data = _particles(problem, solution, tess, recovery, forces,
                                                    stress)
    return _vtk_grid(points, cells, np.full(len(data["volume"]), POLYHEDRON), data, point_data)


def particle_meshes(problem, solution, tess=None, recovery=None, forces=None, stress=None):
    """The particles as :class:`~dem_static.vtkxml.Mesh` objects, twice (module doc): as
    polyhedra (file version 1.0 layout: VTK and ParaView read it) and as every face of every
    particle a polygon carrying its particle's cell data (meshio reads it); they share the
    points and the point data. ``forces``: the solution's :func:`contact_forces`, if
    already computed."""
    tess = tess_of(problem, tess)
    points, cells, vowner, data, point_data = _particles(problem, solution, tess, recovery,
                                                         forces, stress)
    N = len(data["volume"])
    owner, poly = tess.cell_faces()
    n_vert = np.bincount(vowner, minlength=N)
    record = n_vert + np.bincount(owner, minlength=N) + 1
    # the legacy stream is [size, n_faces, n_0, ids..., ...] per cell; the XML layout drops
    # the size: faces = [n_faces, n_0, ids..., n_1, ids..., ...], faceoffsets its ends
    keep = np.ones(len(cells), bool)
    keep[np.r_[0, np.cumsum(record + 1)[:-1]]] = False
    ids = np.arange(len(points))
    polyhedra = Mesh(points=points, connectivity=ids, offsets=np.cumsum(n_vert),
                     types=np.full(N, POLYHEDRON, np.uint8), cell_data=data,
                     point_data=point_data, faces=cells[keep], faceoffsets=np.cumsum(record))
    cnt = np.diff(np.asarray(tess.poly_offsets))[poly]
    polygons = Mesh(points=points, connectivity=ids, offsets=np.cumsum(cnt),
                    types=_polygon_types(cnt), cell_data={k: a[owner] for k, a in data.items()},
                    point_data=point_data)
    return polyhedra, polygons


def tess_of(problem, tess=None):
    """The Tessellation3D of the export: ``tess``, else the model's."""
    return problem.model.tessellation if tess is None else tess


def face_mesh(problem, recovery, tess=None) -> Mesh:
    """The free faces as polygons with the surface stress (module doc)."""
    from dem_static.recovery import surface_stress

    m = problem.model
    tess = tess_of(problem, tess)
    off = np.asarray(tess.poly_offsets)
    poly = tess.n_links + np.arange(m.n_faces)
    cnt = np.diff(off)[poly]
    start = np.r_[0, np.cumsum(cnt)[:-1]]                 # of each polygon's vertex copies
    local = np.arange(cnt.sum()) - np.repeat(start, cnt)
    points = np.asarray(tess.poly_points)[np.repeat(off[poly], cnt) + local]
    s = surface_stress(problem, recovery)
    data = {"face_id": np.arange(m.n_faces), "cell": m.face_cell, "tag": m.face_tag,
            "normal": m.face_n, "surface_stress": s}
    data.update({f"surface_{name}": s[:, k] for k, name in enumerate(VOIGT)})
    return Mesh(points=points, connectivity=np.arange(len(points)), offsets=np.cumsum(cnt),
                types=_polygon_types(cnt), cell_data=data)


def link_mesh(problem, solution, forces=None) -> Mesh:
    """The links as lines between the seeds with their forces (module doc)."""
    from .forces import contact_forces

    m = problem.model
    L = m.n_links
    cf = contact_forces(problem, solution.vector) if forces is None else forces
    data = {"force": cf.link_force,
            "normal_force": np.einsum("ij,ij->i", cf.link_force, m.n),
            "moment": cf.link_moment}
    return Mesh(points=m.x, connectivity=np.column_stack([m.link_i, m.link_j]).ravel(),
                offsets=2 * np.arange(1, L + 1), types=np.full(L, LINE, np.uint8),
                cell_data=data)


def vtk_files3d(path, links=True, faces=False) -> dict:
    """The files of :func:`write_vtk3d`: {"particles": path, "polygons": ..., "links": ...,
    "faces": ...}."""
    path = Path(path)
    if path.suffix != ".vtu":
        raise ValueError(f"3D VTK output must end in .vtu, got {str(path)!r}")
    files = vtk_files(path, links=links, faces=faces)
    return {"particles": path, "polygons": path.with_name(f"{path.stem}.polygons.vtu"),
            **{k: v for k, v in files.items() if k != "particles"}}


def vtk_writers3d(path, problem, solution, tess=None, links=True, recovery=None, stress=None):
    """The files of :func:`write_vtk3d` and their writers: (files, {path: writer(tmp)}) for
    :func:`dem_static.export.atomic_write_many` (so that the ``.npz`` joins the same
    all-or-nothing write); the meshes are built here, written by the writers; ``stress``:
    the reported particle stress."""
    from .forces import contact_forces

    files = vtk_files3d(path, links, faces=recovery is not None)
    cf = contact_forces(problem, solution.vector)
    meshes = dict(zip(("particles", "polygons"),
                      particle_meshes(problem, solution, tess, recovery, forces=cf,
                                      stress=stress)))
    if links:
        meshes["links"] = link_mesh(problem, solution, forces=cf)
    if recovery is not None:
        meshes["faces"] = face_mesh(problem, recovery, tess)
    return files, {files[k]: (lambda tmp, m=m: m.save(tmp)) for k, m in meshes.items()}


def write_vtk3d(path, problem, solution, tess=None, links=True, recovery=None):
    """Write ``path`` (.vtu, polyhedra), ``path.polygons.vtu``, ``path.links.vtu`` and with
    ``recovery`` ``path.faces.vtu``; all or nothing (temporary files, then os.replace).
    Returns {"particles": path, ...}."""
    files, writers = vtk_writers3d(path, problem, solution, tess, links, recovery)
    atomic_write_many(writers)
    return files


def picture(path, problem, solution, scalars="szz", warp=None, tess=None,
            window_size=(900, 500)):
    """An off-screen PNG of the (warped) particles coloured by ``scalars``; ``warp`` is the
    displacement magnification (default: 10 % of the model size over the largest |u|)."""
    import pyvista as pv

    grid = pv.wrap(particle_grid(problem, solution, tess))
    x = problem.model.x
    if warp is None:
        umax = float(np.abs(solution.u).max()) or 1.0
        warp = 0.1 * float(np.ptp(x, axis=0).max()) / umax
    shown = grid.warp_by_vector("displacement", factor=warp)
    pl = pv.Plotter(off_screen=True, window_size=window_size)
    pl.add_mesh(shown, scalars=scalars, show_edges=True, cmap="coolwarm")
    pl.view_isometric()
    pl.screenshot(str(path))
    pl.close()
    return path

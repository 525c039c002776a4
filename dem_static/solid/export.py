"""VTK export of a solved 3D problem (pyvista, VTK_POLYHEDRON cells, written atomically).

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
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from dem_static.export import atomic_write_many

from .post import VOIGT, particle_stress, volumetric_strain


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


def particle_grid(problem, solution, tess=None, recovery=None):
    """The particles as polyhedra with their fields (module doc)."""
    import pyvista as pv

    tess = problem.model.tessellation if tess is None else tess
    if tess is None or tess.n_cells != problem.model.n_particles:
        raise ValueError("particle_grid needs the model's Tessellation3D (tess=...)")
    m = problem.model
    points, cells, vowner = polyhedron_cells(tess)
    grid = pv.UnstructuredGrid(cells, np.full(tess.n_cells, pv.CellType.POLYHEDRON, np.uint8),
                               points)
    sigma = particle_stress(problem, solution)
    grid.cell_data["particle_id"] = np.arange(m.n_particles)
    grid.cell_data["region"] = m.region
    grid.cell_data["displacement"] = solution.u
    grid.cell_data["rotation"] = solution.theta
    grid.cell_data["stress"] = sigma
    for k, name in enumerate(VOIGT):
        grid.cell_data[name] = sigma[:, k]
    grid.cell_data["volumetric_strain"] = volumetric_strain(problem, solution)
    grid.cell_data["volume"] = m.V
    if recovery is not None:
        grid.cell_data["recovered_stress"] = recovery.stress
        for k, name in enumerate(VOIGT):
            grid.cell_data[f"recovered_{name}"] = recovery.stress[:, k]
        grid.cell_data["error_indicator"] = recovery.indicator
    grid.point_data["displacement"] = (solution.u[vowner]
                                       + np.cross(solution.theta[vowner], points - m.x[vowner]))
    return grid


def face_grid(problem, recovery, tess=None):
    """The free faces as polygons with the surface stress (module doc)."""
    import pyvista as pv

    from dem_static.recovery import surface_stress

    m = problem.model
    tess = m.tessellation if tess is None else tess
    off = np.asarray(tess.poly_offsets)
    poly = tess.n_links + np.arange(m.n_faces)
    cnt = np.diff(off)[poly]
    start = np.r_[0, np.cumsum(cnt)[:-1]]                 # of each polygon's vertex copies
    local = np.arange(cnt.sum()) - np.repeat(start, cnt)
    points = np.asarray(tess.poly_points)[np.repeat(off[poly], cnt) + local]
    faces = np.empty(int(cnt.sum() + len(cnt)), np.int64)  # [n, ids...] per polygon
    head = start + np.arange(len(cnt))
    faces[head] = cnt
    faces[np.repeat(head + 1, cnt) + local] = np.arange(cnt.sum())
    grid = pv.PolyData(points, faces=faces)
    s = surface_stress(problem, recovery)
    grid.cell_data["face_id"] = np.arange(m.n_faces)
    grid.cell_data["cell"] = m.face_cell
    grid.cell_data["tag"] = m.face_tag
    grid.cell_data["normal"] = m.face_n
    grid.cell_data["surface_stress"] = s
    for k, name in enumerate(VOIGT):
        grid.cell_data[f"surface_{name}"] = s[:, k]
    return pv.UnstructuredGrid(grid)


def link_grid(problem, solution):
    """The links as lines between the seeds with their forces (module doc)."""
    import pyvista as pv

    from .forces import contact_forces

    m = problem.model
    L = m.n_links
    lines = np.column_stack([np.full(L, 2), m.link_i, m.link_j]).ravel()
    grid = pv.UnstructuredGrid(lines, np.full(L, pv.CellType.LINE, np.uint8), m.x)
    cf = contact_forces(problem, solution.vector)
    grid.cell_data["force"] = cf.link_force
    grid.cell_data["normal_force"] = np.einsum("ij,ij->i", cf.link_force, m.n)
    grid.cell_data["moment"] = cf.link_moment
    return grid


def vtk_files3d(path, links=True, faces=False) -> dict:
    """The files of :func:`write_vtk3d`: {"particles": path, "links": ..., "faces": ...}."""
    path = Path(path)
    if path.suffix != ".vtu":
        raise ValueError(f"3D VTK output must end in .vtu, got {str(path)!r}")
    files = {"particles": path}
    if links:
        files["links"] = path.with_name(f"{path.stem}.links.vtu")
    if faces:
        files["faces"] = path.with_name(f"{path.stem}.faces.vtu")
    return files


def vtk_writers3d(path, problem, solution, tess=None, links=True, recovery=None):
    """The grids of :func:`write_vtk3d`, built but not written: (files, {path:
    writer(tmp)}) for :func:`dem_static.export.atomic_write_many` (so that the ``.npz``
    joins the same all-or-nothing write)."""
    files = vtk_files3d(path, links, faces=recovery is not None)
    grids = {"particles": particle_grid(problem, solution, tess, recovery)}
    if links:
        grids["links"] = link_grid(problem, solution)
    if recovery is not None:
        grids["faces"] = face_grid(problem, recovery, tess)
    return files, {files[k]: (lambda tmp, g=g: g.save(str(tmp), binary=True))
                   for k, g in grids.items()}


def write_vtk3d(path, problem, solution, tess=None, links=True, recovery=None):
    """Write ``path`` (.vtu), ``path.links.vtu`` and with ``recovery`` ``path.faces.vtu``;
    all or nothing (temporary files, then os.replace). Returns {"particles": path, ...}."""
    files, writers = vtk_writers3d(path, problem, solution, tess, links, recovery)
    atomic_write_many(writers)
    return files


def picture(path, problem, solution, scalars="szz", warp=None, tess=None,
            window_size=(900, 500)):
    """An off-screen PNG of the (warped) particles coloured by ``scalars``; ``warp`` is the
    displacement magnification (default: 10 % of the model size over the largest |u|)."""
    import pyvista as pv

    grid = particle_grid(problem, solution, tess)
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

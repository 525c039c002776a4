"""VTK export of a solved 3D problem (pyvista, VTK_POLYHEDRON cells, written atomically).

``out.vtu``: one polyhedron per particle (each cell owns copies of its face vertices), cell
data ``particle_id``, ``region``, ``displacement`` (3), ``rotation`` (3), ``stress`` (6,
order sxx syy szz syz sxz sxy) and each component, ``volumetric_strain``, ``volume``; point
data ``displacement``: the particle's rigid motion at its vertices (Warp By Vector draws the
deformed particles). ``out.links.vtu`` (``links=True``): lines between seeds with
``force`` (on i from j), ``normal_force`` (tension positive) and ``moment``.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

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


def particle_grid(problem, solution, tess=None):
    import pyvista as pv

    tess = problem.tessellation if tess is None else tess
    if tess is None or tess.n_cells != problem.model.n_particles:
        raise ValueError("particle_grid needs the problem's Tessellation3D (tess=...)")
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
    grid.point_data["displacement"] = (solution.u[vowner]
                                       + np.cross(solution.theta[vowner], points - m.x[vowner]))
    return grid


def link_grid(problem, solution):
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


def write_vtk3d(path, problem, solution, tess=None, links=True):
    """Write ``path`` (.vtu) and ``path.links.vtu``; all or nothing (temporary files, then
    os.replace). Returns {"particles": path, "links": ...}."""
    path = Path(path)
    if path.suffix != ".vtu":
        raise ValueError(f"3D VTK output must end in .vtu, got {str(path)!r}")
    files = {"particles": path}
    grids = {"particles": particle_grid(problem, solution, tess)}
    if links:
        files["links"] = path.with_name(f"{path.stem}.links.vtu")
        grids["links"] = link_grid(problem, solution)
    temps = {k: path.with_name(f".{files[k].stem}.tmp{os.getpid()}.vtu") for k in files}
    try:
        for k, g in grids.items():
            g.save(str(temps[k]), binary=True)
        for k in files:
            os.replace(temps[k], files[k])
    finally:
        for t in temps.values():
            if t.exists():
                t.unlink()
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

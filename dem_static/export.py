"""VTK export of a solved problem, for ParaView (VTK XML written from the arrays, atomically).

:func:`write_vtk` writes up to three files next to each other (``out.vtu`` here):

- ``out.vtu`` -- the particles: one polygon cell per particle, in particle order, cell data
  ``particle_id``, ``region``, ``displacement`` (3 components, z = 0), ``rotation`` (rad),
  ``stress`` (3x3 tensor, 9 components; in axisymmetric mode the axes are (r, z, theta); in
  plane modes the zz component is 0: the particle stress has no out-of-plane part),
  its components ``sxx syy sxy`` or ``srr szz srz stt`` as scalars, ``volumetric_strain``
  and ``volume``; point data ``displacement``: the rigid motion of each particle at its cell's
  vertices (every cell has its own vertices), so that ParaView's *Warp By Vector* draws the
  deformed particles.
- ``out.links.vtu`` (with ``links=True``) -- the links as lines from seed i to seed j, cell
  data ``link_id``, ``i``, ``j``, ``force`` (on i from j, 3 components), ``normal_force``
  (tension positive), ``tangential_force``, ``moment`` (flexion moment on i from j) and
  ``interface`` (-1, or the index of the interface tag).
- ``out.faces.vtu`` (with a recovered field, ``recovery=``; scene runs write it) -- the free
  faces as lines, cell data ``face_id``, ``cell`` (the owner particle), ``tag``, ``normal``,
  ``surface_stress`` (3x3) and its components ``surface_sxx ...``: the recovered stress at
  the face centroid with sigma n = t imposed (:func:`dem_static.recovery.surface_stress`).
  The particles file then also has ``recovered_stress`` (3x3), ``recovered_sxx ...`` and
  ``error_indicator`` (the ZZ energy of the particle, eta_i^2).
- ``out.revolved.vtu`` (axisymmetric, ``revolve=angle`` in degrees) -- the section swept
  about the z axis into 3D wedges (each cell fan-triangulated), with the cell data of the
  particle they come from (``particle_id``) and the displacement and stress turned into
  Cartesian components; for viewing only.

Files ending in ``.vtp`` are written as PolyData instead (the revolved file is always
``.vtu``): ParaView and pyvista read them, meshio does not (it has no ``.vtp`` reader;
docs/output-files.md). The files are VTK XML with the arrays raw in one appended block, uncompressed
(:mod:`dem_static.vtkxml`); the ``*_mesh`` functions give the meshes with their data, the
``*_grid`` functions the same as pyvista grids. Every file is first written to a temporary file in the same directory and moved
into place with ``os.replace`` only when all of them are complete: a failed export leaves no
partial file and does not touch existing ones.

Coordinates: the section plane is (x, y) = (r, z) in axisymmetric mode.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Callable

import numpy as np

from .vtkxml import LINE, POLYGON, WEDGE, Mesh

__all__ = ["write_vtk", "vtk_writers", "vtk_files", "atomic_write", "atomic_write_many",
           "particle_mesh", "link_mesh", "face_mesh", "revolved_mesh", "particle_grid",
           "link_grid", "revolved_grid", "face_grid"]


# ---------------------------------------------------------------- atomic writing
def _temp_name(path: Path) -> Path:
    # keep the suffix: pyvista and numpy choose the writer by the extension
    return path.with_name(f".{path.stem}.tmp{os.getpid()}{path.suffix}")


def atomic_write_many(writers: dict) -> None:
    """Write several files all or nothing: ``writers`` maps each path to ``writer(tmp_path)``.

    All temporary files are written first; only then are they moved into place.
    """
    temps = {}
    try:
        for path, writer in writers.items():
            path = Path(path)
            tmp = _temp_name(path)
            temps[path] = tmp
            writer(tmp)
            if not tmp.exists():
                raise OSError(f"the writer did not create {tmp}")
        for path, tmp in temps.items():
            os.replace(tmp, path)
    finally:
        for tmp in temps.values():
            if tmp.exists():
                tmp.unlink()


def atomic_write(path, writer: Callable[[Path], None]) -> None:
    """Write one file atomically: ``writer(tmp_path)``, then ``os.replace(tmp, path)``."""
    atomic_write_many({path: writer})


# ---------------------------------------------------------------- file names
def vtk_files(path, links=True, revolve=None, faces=False) -> dict:
    """The files :func:`write_vtk` writes: {"particles": ..., "links": ..., "revolved": ...}.

    >>> {k: str(v) for k, v in vtk_files("out/beam.vtu").items()}
    {'particles': 'out/beam.vtu', 'links': 'out/beam.links.vtu'}
    """
    path = Path(path)
    if path.suffix not in (".vtu", ".vtp"):
        raise ValueError(f"VTK output {str(path)!r} must end in .vtu or .vtp")
    out = {"particles": path}
    if links:
        out["links"] = path.with_name(f"{path.stem}.links{path.suffix}")
    if faces:
        out["faces"] = path.with_name(f"{path.stem}.faces{path.suffix}")
    if revolve:
        out["revolved"] = path.with_name(f"{path.stem}.revolved.vtu")
    return out


# ---------------------------------------------------------------- grids
def _cell_array(offsets: np.ndarray) -> np.ndarray:
    """VTK legacy connectivity [n0, v..., n1, v..., ...] of ragged polygons (vertices in
    order, each cell owning its own vertices)."""
    return Mesh(np.empty((0, 3)), np.arange(offsets[-1]), offsets[1:], np.empty(0)).legacy_cells()


def _polygons(verts: np.ndarray, offsets: np.ndarray) -> Mesh:
    """The cells as polygons, each owning its vertices (in order): no data yet."""
    return Mesh(points=_xyz(verts), connectivity=np.arange(len(verts)),
                offsets=np.asarray(offsets[1:], np.int64),
                types=np.full(len(offsets) - 1, POLYGON, np.uint8))


def _segments(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> Mesh:
    """Lines from point a[k] to point b[k]: no data yet."""
    n = len(a)
    return Mesh(points=_xyz(points), connectivity=np.column_stack([a, b]).ravel(),
                offsets=2 * np.arange(1, n + 1), types=np.full(n, LINE, np.uint8))


def _xyz(xy: np.ndarray) -> np.ndarray:
    out = np.zeros((len(xy), 3))
    out[:, :2] = xy
    return out


def _fields(problem, solution, forces=None, stress=None):
    from .forces import contact_forces
    from .post import particle_stress

    m = problem.model
    forces = contact_forces(problem, solution.vector) if forces is None else forces
    sigma = particle_stress(problem, solution, forces) if stress is None else stress
    eps_v = forces.eps_v
    N = m.n_particles
    T = np.zeros((N, 3, 3))
    T[:, 0, 0], T[:, 1, 1] = sigma[:, 0], sigma[:, 1]
    T[:, 0, 1] = T[:, 1, 0] = sigma[:, 2]
    names = ("sxx", "syy", "sxy")
    if m.axisymmetric:
        T[:, 2, 2] = sigma[:, 3]
        names = ("srr", "szz", "srz", "stt")
    return sigma, names, T, eps_v


def _tensor(s):
    from .recovery import full_tensor
    return full_tensor(None, s).reshape(len(s), 9)


def face_mesh(problem, recovery) -> Mesh:
    """The free faces as lines with the surface stress (see module doc)."""
    from .recovery import surface_stress

    m = problem.model
    F = m.n_faces
    w = m.face_c[:, 0] if m.axisymmetric else m.thickness
    ell = np.divide(m.face_S, w, out=np.zeros(F), where=np.broadcast_to(w, (F,)) > 0)
    tau = np.column_stack([-m.face_n[:, 1], m.face_n[:, 0]])
    ends = np.concatenate([m.face_c - 0.5 * ell[:, None] * tau, m.face_c + 0.5 * ell[:, None] * tau])
    mesh = _segments(ends, np.arange(F), F + np.arange(F))
    s = surface_stress(problem, recovery)
    d = mesh.cell_data
    d["face_id"] = np.arange(F)
    d["cell"] = m.face_cell
    d["tag"] = m.face_tag
    d["normal"] = _xyz(m.face_n)
    d["surface_stress"] = _tensor(s)
    for k, name in enumerate(recovery.components):
        d[f"surface_{name}"] = s[:, k]
    return mesh


def particle_mesh(problem, solution, recovery=None, forces=None, stress=None) -> Mesh:
    """The particles as polygons with their fields (see module doc). ``forces``: the
    solution's :func:`~dem_static.forces.contact_forces`, ``stress``: its
    :func:`~dem_static.post.particle_stress`, if known (computed here otherwise)."""
    m = problem.model
    N = m.n_particles
    offsets, verts = m.cell_offsets, m.cell_vertices
    mesh = _polygons(verts, offsets)
    sigma, names, T, eps_v = _fields(problem, solution, forces, stress)
    d = mesh.cell_data
    d["particle_id"] = np.arange(N)
    d["region"] = np.asarray(m.region)
    d["displacement"] = _xyz(solution.u)
    d["rotation"] = solution.theta
    d["stress"] = T.reshape(N, 9)
    for k, name in enumerate(names):
        d[name] = sigma[:, k]
    d["volumetric_strain"] = eps_v
    d["volume"] = m.V
    if recovery is not None:
        d["recovered_stress"] = _tensor(recovery.stress)
        for k, name in enumerate(names):
            d[f"recovered_{name}"] = recovery.stress[:, k]
        d["error_indicator"] = recovery.indicator
    # rigid motion of every vertex: u_i + theta_i k x (v - x_i)
    owner = np.repeat(np.arange(N), np.diff(offsets))
    arm = verts - m.x[owner]
    th = solution.theta[owner]
    mesh.point_data["displacement"] = _xyz(solution.u[owner]
                                           + th[:, None] * np.column_stack([-arm[:, 1], arm[:, 0]]))
    return mesh


def link_mesh(problem, solution, forces=None) -> Mesh:
    """The links as lines between seeds, with their forces (see module doc); ``forces`` as
    in :func:`particle_mesh`."""
    from .post import link_forces

    m = problem.model
    L = m.n_links
    mesh = _segments(m.x, m.link_i, m.link_j)
    lf = link_forces(problem, solution, forces)
    d = mesh.cell_data
    d["link_id"] = np.arange(L)
    d["i"] = m.link_i
    d["j"] = m.link_j
    d["force"] = _xyz(lf.force)
    d["normal_force"] = lf.normal
    d["tangential_force"] = lf.tangential
    d["moment"] = lf.moment
    d["interface"] = np.asarray(m.link_tag)
    return mesh


def revolved_mesh(problem, solution, angle=90.0, steps=None) -> Mesh:
    """The axisymmetric section swept by ``angle`` degrees about the z axis into wedges.

    Each cell is fan-triangulated; each triangle and angular step is one wedge whose cell
    data are those of its particle (``particle_id``), with the displacement
    (u_r cos phi, u_r sin phi, u_z) and the stress tensor in Cartesian axes at the wedge's
    mid-angle. ``steps`` defaults to one per 5 degrees (at least 4).
    """
    m = problem.model
    if not m.axisymmetric:
        raise ValueError("revolve is only for axisymmetric models")
    if not (0 < angle <= 360):
        raise ValueError(f"revolve angle must be in (0, 360] degrees, got {angle!r}")
    steps = int(steps or max(4, math.ceil(angle / 5.0)))
    offsets, verts = m.cell_offsets, m.cell_vertices
    counts = np.diff(offsets)
    N, M = len(counts), len(verts)
    # fan triangles (v0, vk, vk+1), k = 1 .. n-2, of every cell
    cell = np.repeat(np.arange(N), counts)
    local = np.arange(M) - offsets[cell]
    k = np.flatnonzero((local >= 1) & (local <= counts[cell] - 2))
    tri = np.column_stack([offsets[cell[k]], k, k + 1])
    tri_cell = cell[k]
    phi = np.radians(np.linspace(0.0, angle, steps + 1))
    r, z = verts[:, 0], verts[:, 1]
    points = np.column_stack([(np.cos(phi)[:, None] * r).ravel(),
                              (np.sin(phi)[:, None] * r).ravel(), np.tile(z, steps + 1)])
    s = np.arange(steps)
    bottom = tri[None, :, :] + (s * M)[:, None, None]            # (steps, T, 3)
    conn = np.concatenate([bottom, bottom + M], axis=2).reshape(-1, 6)
    n_w = len(conn)
    mesh = Mesh(points=points, connectivity=conn.ravel(), offsets=6 * np.arange(1, n_w + 1),
                types=np.full(n_w, WEDGE, np.uint8))
    p = np.tile(tri_cell, steps)                                 # particle of each wedge
    mid = np.repeat(0.5 * (phi[:-1] + phi[1:]), len(tri))
    c, sn = np.cos(mid), np.sin(mid)
    sigma, names, _, eps_v = _fields(problem, solution)
    u = solution.u[p]
    d = mesh.cell_data
    d["particle_id"] = p
    d["region"] = np.asarray(m.region)[p]
    d["displacement"] = np.column_stack([u[:, 0] * c, u[:, 0] * sn, u[:, 1]])
    d["rotation"] = solution.theta[p]
    srr, szz, srz, stt = (sigma[p, q] for q in range(4))
    e_r = np.column_stack([c, sn, np.zeros_like(c)])
    e_t = np.column_stack([-sn, c, np.zeros_like(c)])
    e_z = np.tile([0.0, 0.0, 1.0], (len(p), 1))

    def outer(a, b):
        return a[:, :, None] * b[:, None, :]
    T = (srr[:, None, None] * outer(e_r, e_r) + stt[:, None, None] * outer(e_t, e_t)
         + szz[:, None, None] * outer(e_z, e_z)
         + srz[:, None, None] * (outer(e_r, e_z) + outer(e_z, e_r)))
    d["stress"] = T.reshape(-1, 9)
    for q, name in enumerate(names):
        d[name] = sigma[p, q]
    d["volumetric_strain"] = eps_v[p]
    return mesh


def particle_grid(problem, solution, polydata=False, recovery=None, forces=None):
    """:func:`particle_mesh` as a pyvista grid (PolyData with ``polydata``)."""
    return particle_mesh(problem, solution, recovery, forces).to_pyvista(polydata)


def link_grid(problem, solution, polydata=False, forces=None):
    """:func:`link_mesh` as a pyvista grid (PolyData with ``polydata``)."""
    return link_mesh(problem, solution, forces).to_pyvista(polydata)


def face_grid(problem, recovery, polydata=False):
    """:func:`face_mesh` as a pyvista grid (PolyData with ``polydata``)."""
    return face_mesh(problem, recovery).to_pyvista(polydata)


def revolved_grid(problem, solution, angle=90.0, steps=None):
    """:func:`revolved_mesh` as a pyvista UnstructuredGrid."""
    return revolved_mesh(problem, solution, angle, steps).to_pyvista()


# ---------------------------------------------------------------- the writer
def write_vtk(path, problem, solution, links=True, revolve=None, revolve_steps=None,
              recovery=None) -> dict:
    """Write the particles (and links, and a revolved view) to VTK files for ParaView.

    Parameters
    ----------
    path : str or Path ending in .vtu or .vtp
        The particles file; the others are named after it (:func:`vtk_files`).
    problem, solution : the solved :class:`~dem_static.Problem` and its Solution.
    links : bool
        Also write the links file.
    revolve : float, optional
        Axisymmetric models only: sweep the section by this angle (degrees) into 3D.
    recovery : :class:`dem_static.recovery.Recovery`, optional
        Also write the recovered field and the free faces (``out.faces.vtu``).

    Returns
    -------
    dict of the files written, as in :func:`vtk_files`.
    """
    files, writers = vtk_writers(path, problem, solution, links, revolve, revolve_steps,
                                 recovery)
    atomic_write_many(writers)
    return files


def vtk_writers(path, problem, solution, links=True, revolve=None, revolve_steps=None,
                recovery=None, forces=None, stress=None):
    """The files of :func:`write_vtk` and their writers: (files, {path: writer(tmp)}) for
    :func:`atomic_write_many` (so that other outputs can join the same all-or-nothing
    write); each writer builds its mesh when called, so one mesh at a time is in memory.
    With ``recovery`` (a :class:`dem_static.recovery.Recovery`) the particles carry the
    recovered field and the free faces are written too. ``forces``, ``stress``: the
    solution's :func:`~dem_static.forces.contact_forces` and
    :func:`~dem_static.post.particle_stress` when the caller has them (computed once for
    every mesh otherwise)."""
    if forces is None:
        from .forces import contact_forces
        forces = contact_forces(problem, solution.vector)
    files = vtk_files(path, links=links, revolve=revolve, faces=recovery is not None)
    if revolve and not problem.model.axisymmetric:
        raise ValueError("revolve is only for axisymmetric models")
    meshes = {"particles": lambda: particle_mesh(problem, solution, recovery=recovery,
                                                 forces=forces, stress=stress),
              "faces": lambda: face_mesh(problem, recovery),
              "links": lambda: link_mesh(problem, solution, forces=forces),
              "revolved": lambda: revolved_mesh(problem, solution, revolve, revolve_steps)}
    return files, {path: (lambda tmp, build=meshes[k]: build().save(tmp))
                   for k, path in files.items()}

"""Time of the 3D VTK write (:func:`dem_static.solid.export.write_vtk3d`: particles as
polyhedra, links, free faces) against the previous route through pyvista, on random boxes
of about 1e3 and 1e4 particles; the files of the two routes hold the same arrays.

    python3 -m verification.bench_export3d [--sizes 1000 10000] [--repeat 3]

The polyhedron face stream was already built with numpy from the ragged face arrays (no
loop over cells or faces); the previous route lost its time elsewhere: importing pyvista
(about 1 s, all of a small model's write), the contact forces computed three times, and
``pyvista.PolyData`` converted to an unstructured grid for the faces. The current route
computes the forces once, builds :class:`dem_static.vtkxml.Mesh` objects and writes them as
raw appended binary (no VTK object, no zlib; the polyhedra in the file-version-2.2 layout,
plus their meshio-readable twin ``.polygons.vtu``, docs/output-files.md), so its files are
larger. ``import`` (pyvista, counted in the previous route's total; the current route
imports no VTK) is measured in a fresh interpreter (median of the repeats); ``build`` makes
the grids or meshes, ``write`` writes them.
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from dem_static import Problem, recover
from dem_static.materials import Material
from dem_static.solid import build_model3d
from dem_static.solid import export as ex
from dem_static.solid.forces import contact_forces
from dem_static.solid.post import VOIGT, particle_stress
from dem_static.solvers import Solution
from meshing.solid import Random, box


def affine_case(n_target, seed=0):
    """A random Lloyd box of about n_target particles with an affine displacement field
    (the writer's cost does not depend on the solution)."""
    tess = box((0, 0, 0), (1, 1, 1), Random(1.0 / round(n_target ** (1 / 3)), lloyd=1,
                                            seed=seed))
    p = Problem(build_model3d(tess, Material(1.0, 0.3)))
    p.prescribe("zmin", (0, 0, 0))
    x = p.model.x
    eps = np.array([[1.0, 0.2, 0.0], [0.2, -0.3, 0.1], [0.0, 0.1, 0.5]]) * 1e-3
    sol = Solution(x @ eps.T, np.tile([1e-4, 0.0, 2e-4], (len(x), 1)))
    return p, sol, recover(p, sol)


def pyvista_grids(problem, solution, recovery):
    """The grids of the previous route: pyvista.UnstructuredGrid from the same legacy
    polyhedron stream, the faces through pyvista.PolyData (reference for the tests)."""
    import pyvista as pv

    from dem_static.recovery import surface_stress

    m, tess = problem.model, problem.model.tessellation
    points, cells, vowner = ex.polyhedron_cells(tess)
    g = pv.UnstructuredGrid(cells, np.full(tess.n_cells, pv.CellType.POLYHEDRON, np.uint8),
                            points)
    sigma = particle_stress(problem, solution)
    cf = contact_forces(problem, solution.vector)
    for name, a in (("particle_id", np.arange(m.n_particles)), ("region", m.region),
                    ("displacement", solution.u), ("rotation", solution.theta),
                    ("stress", sigma)):
        g.cell_data[name] = a
    for k, name in enumerate(VOIGT):
        g.cell_data[name] = sigma[:, k]
    g.cell_data["volumetric_strain"] = cf.eps_v
    g.cell_data["volume"] = m.V
    g.cell_data["recovered_stress"] = recovery.stress
    for k, name in enumerate(VOIGT):
        g.cell_data[f"recovered_{name}"] = recovery.stress[:, k]
    g.cell_data["error_indicator"] = recovery.indicator
    g.point_data["displacement"] = (solution.u[vowner]
                                    + np.cross(solution.theta[vowner], points - m.x[vowner]))
    L = m.n_links
    lk = pv.UnstructuredGrid(np.column_stack([np.full(L, 2), m.link_i, m.link_j]).ravel(),
                             np.full(L, pv.CellType.LINE, np.uint8), m.x)
    lk.cell_data["force"] = cf.link_force
    lk.cell_data["normal_force"] = np.einsum("ij,ij->i", cf.link_force, m.n)
    lk.cell_data["moment"] = cf.link_moment
    off = np.asarray(tess.poly_offsets)
    poly = tess.n_links + np.arange(m.n_faces)
    cnt = np.diff(off)[poly]
    start = np.r_[0, np.cumsum(cnt)[:-1]]
    local = np.arange(cnt.sum()) - np.repeat(start, cnt)
    fpts = np.asarray(tess.poly_points)[np.repeat(off[poly], cnt) + local]
    faces = np.empty(int(cnt.sum() + len(cnt)), np.int64)
    head = start + np.arange(len(cnt))
    faces[head] = cnt
    faces[np.repeat(head + 1, cnt) + local] = np.arange(cnt.sum())
    fg = pv.PolyData(fpts, faces=faces)
    s = surface_stress(problem, recovery)
    for name, a in (("face_id", np.arange(m.n_faces)), ("cell", m.face_cell),
                    ("tag", m.face_tag), ("normal", m.face_n), ("surface_stress", s)):
        fg.cell_data[name] = a
    for k, name in enumerate(VOIGT):
        fg.cell_data[f"surface_{name}"] = s[:, k]
    return {"particles": g, "links": lk, "faces": pv.UnstructuredGrid(fg)}


def _import_time(module, repeat):
    code = f"import time; t = time.perf_counter(); import {module}; print(time.perf_counter() - t)"
    return statistics.median(float(subprocess.check_output([sys.executable, "-c", code]))
                             for _ in range(repeat))


def _timed(fns, repeat):
    """Median seconds of each of ``fns`` and their last results, run interleaved (the
    machine's load drifts: a ratio is only meaningful within one repeat)."""
    times = [[] for _ in fns]
    out = [None] * len(fns)
    for _ in range(repeat):
        for k, fn in enumerate(fns):
            t0 = time.perf_counter()
            out[k] = fn()
            times[k].append(time.perf_counter() - t0)
    return [statistics.median(t) for t in times], out


def main(argv=None):
    from verification.common import parser
    ap = parser(__doc__)
    ap.add_argument("--sizes", type=int, nargs="*", default=[1000, 10000])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    imp_pv = _import_time("pyvista", args.repeat)
    print(f"import (fresh interpreter): pyvista {imp_pv:.2f} s (the current route imports no "
          "VTK)")
    print("times in s, medians of the repeats; before = the pyvista route")
    print(f"{'N':>7} {'faces':>8} {'MB':>6} | {'build before':>12} {'now':>6} | "
          f"{'write before':>12} {'now':>6} | {'total before':>12} {'now':>6} {'ratio':>6}")
    with tempfile.TemporaryDirectory() as d:
        for size in args.sizes:
            p, s, rec = affine_case(size)
            (old_build, new_build), (old, new) = _timed(
                [lambda: pyvista_grids(p, s, rec),
                 lambda: ex.vtk_writers3d(Path(d) / "n.vtu", p, s, recovery=rec)], args.repeat)
            (old_write, new_write), _ = _timed(
                [lambda: [g.save(str(Path(d) / f"o.{k}.vtu"), binary=True)
                          for k, g in old.items()],
                 lambda: [w(f) for f, w in new[1].items()]], args.repeat)
            mb = sum(f.stat().st_size for f in new[1]) / 2**20
            before = imp_pv + old_build + old_write
            now = new_build + new_write
            print(f"{p.model.n_particles:>7} {len(p.model.tessellation.poly_offsets) - 1:>8} "
                  f"{mb:6.1f} | {old_build:12.2f} {new_build:6.2f} | {old_write:12.2f} "
                  f"{new_write:6.2f} | {before:12.2f} {now:6.2f} {before / now:6.2f}",
                  flush=True)


if __name__ == "__main__":
    main()

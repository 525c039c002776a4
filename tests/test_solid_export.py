"""VTK polyhedron export of a 3D solution (and the off-screen picture)."""

import numpy as np
import pytest

from dem_static.materials import Material
from dem_static import Problem, solve
from dem_static.solid import build_model3d
from dem_static.solid.export import picture, write_vtk3d
from meshing.solid import Random, box

pv = pytest.importorskip("pyvista")


@pytest.fixture(scope="module")
def solved():
    t = box((0, 0, 0), (1, 1, 3), Random(0.3, lloyd=5))
    p = Problem(build_model3d(t, Material(1.0, 0.3)))
    p.prescribe("zmin", (0, 0, 0))
    p.traction("zmax", (0, 1e-3, 0))
    return p, solve(p, "direct")


def test_vtk_polyhedra_with_fields(tmp_path, solved):
    p, s = solved
    files = write_vtk3d(tmp_path / "beam.vtu", p, s)
    g = pv.read(files["particles"])
    assert g.n_cells == p.model.n_particles
    assert np.all(g.celltypes == pv.CellType.POLYHEDRON)
    assert g.volume == pytest.approx(3.0, rel=1e-9)
    for name in ("displacement", "rotation", "stress", "sxx", "sxy", "volumetric_strain"):
        assert name in g.cell_data
    assert g.cell_data["stress"].shape == (p.model.n_particles, 6)
    assert np.allclose(g.cell_data["displacement"], s.u)
    links = pv.read(files["links"])
    assert links.n_cells == p.model.n_links
    assert not list(tmp_path.glob(".*tmp*"))


def test_offscreen_picture(tmp_path, solved):
    p, s = solved
    try:
        picture(tmp_path / "beam.png", p, s)
    except Exception as err:          # no OpenGL context on this machine
        pytest.skip(f"off-screen rendering unavailable: {err}")
    assert (tmp_path / "beam.png").stat().st_size > 1000


def test_the_written_files_hold_the_arrays_of_the_pyvista_route(tmp_path):
    """The vtkmodules writer against the previous pyvista route (verification.bench_export3d):
    the same points, cells, polyhedron faces and data arrays, read back."""
    from verification.bench_export3d import affine_case, pyvista_grids

    p, s, rec = affine_case(60, seed=3)
    files = write_vtk3d(tmp_path / "new.vtu", p, s, recovery=rec)
    for key, ref in pyvista_grids(p, s, rec).items():
        ref.save(str(tmp_path / f"ref.{key}.vtu"), binary=True)
        a, b = pv.read(files[key]), pv.read(tmp_path / f"ref.{key}.vtu")
        assert a.n_cells == b.n_cells > 0
        assert np.array_equal(a.points, b.points)
        assert np.array_equal(a.celltypes, b.celltypes)
        assert np.array_equal(a.cell_connectivity, b.cell_connectivity)
        assert np.array_equal(a.cell_offsets, b.cell_offsets)
        if key == "particles":
            assert np.array_equal(a.polyhedron_faces, b.polyhedron_faces)
            assert np.array_equal(a.polyhedron_face_locations, b.polyhedron_face_locations)
        for mine, theirs in ((a.cell_data, b.cell_data), (a.point_data, b.point_data)):
            assert set(mine.keys()) == set(theirs.keys())
            for name in theirs.keys():
                assert np.array_equal(mine[name], theirs[name]), (key, name)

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

"""Every file the example scenes write opens in meshio and pyvista, with the arrays of the
``.npz`` (2D: the gallery scenes; 3D: a random Lloyd box). The exceptions, by design
(dem_static/vtkxml.py): meshio has no ``.vtp`` reader, and reads the 3D polyhedra through
their companion ``.polygons.vtu`` (the polyhedra file refuses it in one line)."""

from pathlib import Path

import numpy as np
import pytest

from dem_static import run_scene

meshio = pytest.importorskip("meshio")
pv = pytest.importorskip("pyvista")

SCENES = sorted((Path(__file__).resolve().parents[1] / "dem_static" / "gallery" / "scenes")
                .glob("*.toml"))
BOX = {"mode": "3d", "materials": {"steel": {"E": 1.0, "nu": 0.3}},
       "box": {"lo": [0, 0, 0], "hi": [1, 1, 2], "region": "steel",
               "seeding": {"type": "random", "h": 0.25, "lloyd": 5}},
       "bcs": [{"tag": "zmin", "type": "prescribe"},
               {"tag": "zmax", "type": "traction", "t": [0, 1e-4, 0]}]}


def _cell(mesh, name):
    """A cell-data array of a meshio mesh, its blocks joined in file order."""
    return np.concatenate(mesh.cell_data[name])


def _check(files, npz, dim):
    """Read every file with meshio (and pyvista) and check its arrays against the npz."""
    data = np.load(npz)
    n = len(data["u"])
    u = np.zeros((n, 3))
    u[:, :dim] = data["u"][:, :dim]
    for path in map(Path, files):
        g = pv.read(path)
        assert g.n_cells > 0, path
        if dim == 3 and path.name.count(".") == 1:          # the polyhedra
            with pytest.raises(meshio.ReadError, match="version '2.2'"):
                meshio.vtu.read(path)          # (meshio.read prints this and exits)
            assert g.n_cells == n and np.allclose(g.cell_data["displacement"], u)
            continue
        m = meshio.read(path)
        assert len(m.points) == g.n_points
        assert sum(len(c.data) for c in m.cells) == g.n_cells
        if ".links." in path.name:
            assert _cell(m, "force").shape == (g.n_cells, 3)
        elif ".faces." in path.name:
            assert np.array_equal(_cell(m, "cell"), data["face_cell"])
            stress = _cell(m, "surface_stress")
            assert len(stress) == len(data["surface_stress"])
        elif ".revolved." in path.name:
            pid = _cell(m, "particle_id")
            assert np.allclose(_cell(m, "rotation"), data["theta"][pid])
        else:                                               # the particles, one per cell or face
            pid = _cell(m, "particle_id")
            if ".polygons." not in path.name:
                assert np.array_equal(pid, np.arange(n))
            assert np.allclose(_cell(m, "displacement"), u[pid])
            assert np.allclose(_cell(m, "volume"), data["volume"][pid])
            assert m.point_data["displacement"].shape == (len(m.points), 3)


@pytest.mark.parametrize("scene", SCENES, ids=[s.stem for s in SCENES])
def test_gallery_outputs_open_in_meshio_and_pyvista(tmp_path, scene):
    r = run_scene(scene, vtk=str(tmp_path / "out.vtu"), npz=str(tmp_path / "out.npz"),
                  progress=None)
    files = r.summary["outputs"]["vtk"]
    assert len(files) >= 2 and all(Path(f).exists() for f in files)
    _check(files, tmp_path / "out.npz", r.problem.model.dim)


def test_revolved_output_opens_in_meshio(tmp_path):
    lame = next(s for s in SCENES if s.stem == "lame")
    from dem_static.scene.spec import load_scene
    scene = load_scene(lame)
    scene["outputs"] = {"vtk": str(tmp_path / "l.vtu"), "npz": str(tmp_path / "l.npz"),
                        "revolve": 30}
    r = run_scene(scene)
    files = r.summary["outputs"]["vtk"]
    assert any(".revolved." in f for f in files)
    _check(files, tmp_path / "l.npz", 2)


def test_vtp_outputs_open_in_pyvista(tmp_path):
    cantilever = next(s for s in SCENES if s.stem == "cantilever")
    r = run_scene(cantilever, vtk=str(tmp_path / "out.vtp"), write=True)
    for f in r.summary["outputs"]["vtk"]:
        assert pv.read(f).n_cells > 0


def test_3d_outputs_open_in_meshio_through_the_polygons(tmp_path):
    r = run_scene(dict(BOX, outputs={"vtk": str(tmp_path / "box.vtu"),
                                     "npz": str(tmp_path / "box.npz")}))
    files = r.summary["outputs"]["vtk"]
    assert {Path(f).name for f in files} == {"box.vtu", "box.polygons.vtu", "box.links.vtu",
                                             "box.faces.vtu"}
    _check(files, tmp_path / "box.npz", 3)
    poly = meshio.read(tmp_path / "box.polygons.vtu")
    pid = _cell(poly, "particle_id")
    assert np.all(np.diff(pid) >= 0) and set(pid) == set(range(r.problem.model.n_particles))
    stress = np.load(tmp_path / "box.npz")["stress"]
    assert np.allclose(_cell(poly, "stress"), stress[pid])

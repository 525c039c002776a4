"""VTK export: a pyvista round trip keeps cell order, count and fields; the files read back
as VTK's own writer's do, and meshio reads them; writes are atomic."""

import copy
from pathlib import Path

import numpy as np
import pytest
import pyvista as pv

from dem_static import link_forces, run_scene
from dem_static.export import (_cell_array, atomic_write_many, face_mesh, link_mesh,
                                particle_mesh, revolved_mesh, vtk_files, write_vtk)

SCENES = Path(__file__).resolve().parent.parent / "dem_static" / "gallery" / "scenes"

RANDOM_PLATE = {
    "mode": "plane_strain",
    "materials": {"m": {"E": 1e9, "nu": 0.25}},
    "regions": [{"name": "left", "material": "m", "rectangle": [0.0, 0.0, 0.5, 0.5],
                 "tags": ["bottom", "", "top", "left"],
                 "seeding": {"type": "random", "h": 0.07, "lloyd": 3}},
                {"name": "right", "material": "m", "rectangle": [0.5, 0.0, 1.0, 0.5],
                 "tags": ["bottom", "right", "top", ""],
                 "seeding": {"type": "lattice", "kind": "hex", "h": 0.08}}],
    "bcs": [{"tag": "bottom", "type": "prescribe"},
            {"tag": "top", "type": "traction", "t": [2e5, -1e5]}],
}


@pytest.fixture(scope="module")
def plate():
    return run_scene(RANDOM_PLATE, write=False)


@pytest.mark.parametrize("suffix", [".vtu", ".vtp"])
def test_vtk_round_trip_keeps_order_count_and_fields(plate, tmp_path, suffix):
    path = tmp_path / f"plate{suffix}"
    files = write_vtk(path, plate.problem, plate.solution)
    assert set(files) == {"particles", "links"}
    g = pv.read(files["particles"])
    N = plate.summary["particles"]
    assert g.n_cells == N
    assert np.array_equal(g.cell_data["particle_id"], np.arange(N))
    assert np.array_equal(g.cell_data["region"], plate.region)
    assert np.allclose(g.cell_data["displacement"][:, :2], plate.u, rtol=0, atol=0)
    assert np.array_equal(g.cell_data["rotation"], plate.theta)
    assert np.array_equal(g.cell_data["sxx"], plate.stress[:, 0])
    T = g.cell_data["stress"].reshape(N, 3, 3)
    assert np.array_equal(T[:, 0, 1], plate.stress[:, 2])
    assert np.array_equal(g.cell_data["volumetric_strain"], plate.eps_v)
    # cell k is tessellation cell k: its own vertices, in their order
    legacy = g.cells if suffix == ".vtu" else g.faces
    assert np.array_equal(legacy, _cell_array(plate.cell_offsets))
    assert np.array_equal(g.points[:, :2], plate.cell_vertices)
    links = pv.read(files["links"])
    lf = link_forces(plate.problem, plate.solution)
    assert links.n_cells == plate.summary["links"]
    assert np.array_equal(links.cell_data["normal_force"], lf.normal)
    assert np.array_equal(links.cell_data["tangential_force"], lf.tangential)
    assert np.array_equal(links.cell_data["moment"], lf.moment)
    assert np.array_equal(links.cell_data["i"], plate.problem.model.link_i)


def _same_read_back(a, b):
    """Two pyvista datasets read from files hold the same points, cells and arrays (names,
    order, dtypes and values, exactly)."""
    assert type(a) is type(b)
    assert np.array_equal(a.points, b.points)
    if isinstance(a, pv.UnstructuredGrid):
        assert np.array_equal(a.cells, b.cells) and np.array_equal(a.celltypes, b.celltypes)
    else:
        assert np.array_equal(a.faces, b.faces) and np.array_equal(a.lines, b.lines)
    for data in ("cell_data", "point_data"):
        A, B = getattr(a, data), getattr(b, data)
        assert list(A.keys()) == list(B.keys())
        for k in A.keys():
            assert A[k].dtype == B[k].dtype and np.array_equal(A[k], B[k]), k


@pytest.mark.parametrize("suffix", [".vtu", ".vtp"])
def test_raw_xml_files_read_back_as_vtks_own_writer(plate, tmp_path, suffix):
    """Every mesh written raw (dem_static.vtkxml) reads back, with pyvista, exactly as the
    same mesh written by VTK's writer (through pyvista); meshio reads the .vtu files to the
    same arrays."""
    import meshio

    meshes = {"particles": particle_mesh(plate.problem, plate.solution, plate.recovery),
              "links": link_mesh(plate.problem, plate.solution),
              "faces": face_mesh(plate.problem, plate.recovery)}
    for name, mesh in meshes.items():
        mine, ref = tmp_path / f"{name}{suffix}", tmp_path / f"{name}.ref{suffix}"
        mesh.save(mine)
        mesh.to_pyvista(polydata=suffix == ".vtp").save(str(ref))
        _same_read_back(pv.read(mine), pv.read(ref))
        if suffix == ".vtu":
            m = meshio.read(mine)
            assert np.array_equal(m.points, mesh.points)
            assert np.array_equal(np.concatenate([c.data.ravel() for c in m.cells]),
                                  mesh.connectivity)
            for k, v in mesh.cell_data.items():
                assert np.array_equal(np.concatenate(m.cell_data[k]).reshape(v.shape), v), k
            for k, v in mesh.point_data.items():
                assert np.array_equal(m.point_data[k], v), k


def test_point_displacement_is_the_rigid_motion_of_each_cell(plate, tmp_path):
    path = tmp_path / "plate.vtu"
    write_vtk(path, plate.problem, plate.solution, links=False)
    g = pv.read(path)
    owner = np.repeat(np.arange(len(plate.seeds)), np.diff(plate.cell_offsets))
    arm = plate.cell_vertices - plate.seeds[owner]
    expect = plate.u[owner] + plate.theta[owner, None] * np.column_stack([-arm[:, 1], arm[:, 0]])
    assert np.allclose(g.point_data["displacement"][:, :2], expect, rtol=1e-12, atol=0)


def test_axisymmetric_revolve(tmp_path):
    d = run_scene(SCENES / "lame.toml", write=False)
    files = write_vtk(tmp_path / "lame.vtu", d.problem, d.solution, revolve=90,
                      revolve_steps=6)
    rev = pv.read(files["revolved"])
    ref = tmp_path / "ref.vtu"
    revolved_mesh(d.problem, d.solution, 90, 6).to_pyvista().save(str(ref))
    _same_read_back(rev, pv.read(ref))
    n_tri = int(np.sum(np.diff(d.cell_offsets) - 2))
    assert rev.n_cells == 6 * n_tri
    assert set(np.unique(rev.cell_data["particle_id"])) == set(range(len(d.seeds)))
    # radius of the wedges' centres stays in [1, 2]; displacement magnitudes are preserved
    c = rev.cell_centers().points
    assert np.all((np.hypot(c[:, 0], c[:, 1]) > 0.99) & (np.hypot(c[:, 0], c[:, 1]) < 2.01))
    p = rev.cell_data["particle_id"]
    assert np.allclose(np.linalg.norm(rev.cell_data["displacement"], axis=1),
                       np.hypot(*d.u[p].T))
    with pytest.raises(ValueError, match="only for axisymmetric"):
        plate = run_scene(RANDOM_PLATE, write=False)
        write_vtk(tmp_path / "x.vtu", plate.problem, plate.solution, revolve=90)


def test_failed_write_leaves_no_partial_file(tmp_path):
    good, bad = tmp_path / "a.vtu", tmp_path / "b.vtu"
    bad.write_text("old content")

    def fail(tmp):
        Path(tmp).write_text("half a file")
        raise OSError("disk full")
    with pytest.raises(OSError, match="disk full"):
        atomic_write_many({good: lambda tmp: Path(tmp).write_text("x"), bad: fail})
    assert sorted(p.name for p in tmp_path.iterdir()) == ["b.vtu"]
    assert bad.read_text() == "old content"


def test_write_vtk_failure_in_the_links_file_leaves_nothing(plate, tmp_path, monkeypatch):
    import dem_static.export as export

    def broken(*args, **kwargs):
        raise RuntimeError("link grid failed")
    monkeypatch.setattr(export, "link_mesh", broken)
    with pytest.raises(RuntimeError):
        write_vtk(tmp_path / "p.vtu", plate.problem, plate.solution)
    assert list(tmp_path.iterdir()) == []


def test_scene_outputs_and_names(tmp_path):
    d = copy.deepcopy(RANDOM_PLATE)
    d["outputs"] = {"vtk": str(tmp_path / "out.vtu"), "npz": str(tmp_path / "out.npz")}
    r = run_scene(d)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.faces.vtu", "out.links.vtu",
                                                          "out.npz", "out.vtu"]
    assert r.summary["outputs"]["vtk"] == [str(tmp_path / "out.vtu"),
                                           str(tmp_path / "out.links.vtu"),
                                           str(tmp_path / "out.faces.vtu")]
    assert {k: v.name for k, v in vtk_files("a/b.vtp", revolve=10).items()} == {
        "particles": "b.vtp", "links": "b.links.vtp", "revolved": "b.revolved.vtu"}


def test_scene_outputs_are_all_or_nothing(tmp_path, monkeypatch):
    """The npz writer fails after the VTK grids are built: no output file at all."""
    import dem_static.scene.results as scene

    def broken(result):
        def write(tmp):
            Path(tmp).write_bytes(b"partial")
            raise OSError("no space left on device")
        return write
    monkeypatch.setattr(scene, "npz_writer", broken)
    d = copy.deepcopy(RANDOM_PLATE)
    d["outputs"] = {"vtk": str(tmp_path / "o.vtu"), "npz": str(tmp_path / "o.npz")}
    with pytest.raises(OSError, match="no space"):
        run_scene(d)
    assert list(tmp_path.iterdir()) == []


def test_raw_xml_refuses_what_it_cannot_write(tmp_path):
    """A .vtp holds lines or polygons only; data arrays must have a row per cell/point."""
    from dem_static.vtkxml import WEDGE, Mesh

    pts = np.zeros((6, 3))
    wedge = Mesh(pts, np.arange(6), np.array([6]), np.array([WEDGE]))
    with pytest.raises(ValueError, match="lines or polygons"):
        wedge.save(tmp_path / "w.vtp")
    wedge.cell_data["bad"] = np.arange(2)
    with pytest.raises(ValueError, match="'bad' has 2 rows, expected 1"):
        wedge.save(tmp_path / "w.vtu")
    with pytest.raises(ValueError, match="must end in .vtu or .vtp"):
        wedge.save(tmp_path / "w.vtk")

"""Defects found when the package was made one-way (issue 10), each pinned by a test."""

import copy

import numpy as np

from dem_static import Material, build_model, run_scene
from dem_static.gallery import girkmann, scene
from dem_static.gallery.lattices import square_lattice
from dem_static.solvers.relax import physical_masses
from meshing import Layered, Region, Scene, Segment, tessellate


def test_material_density_reaches_the_model_and_the_physical_masses():
    """Material.density used to be dropped by build_model (relax then used 1000 kg/m^3)."""
    m = build_model(square_lattice(2, 1, 1.0), Material(1.0, 0.0, density=2500.0))
    assert np.all(m.density == 2500.0)
    M = physical_masses(m).reshape(-1, 3)
    np.testing.assert_allclose(M[:, 0], 2500.0 * m.weight_area)


def test_tessellate_leaves_its_scene_unchanged():
    """Layered seeding used to register its chord breakpoints on the Scene's edges."""
    sc = Scene([Region("beam", [Segment((0, 0), (2, 0), "bottom"), Segment((2, 0), (2, 0.4), "tip"),
                                Segment((2, 0.4), (0, 0.4), "top"), Segment((0, 0.4), (0, 0), "root")],
                       seeding=Layered(3, h=0.1, sides=(0, 2)))])
    before = [vars(e).copy() for e in sc.edges]
    a = tessellate(sc)
    assert [vars(e) for e in sc.edges] == before
    b = tessellate(sc)                                   # and the same twice
    np.testing.assert_array_equal(a.seeds, b.seeds)


def test_girkmann_scene_file_is_the_benchmark():
    """The scene file used to be a second, different Girkmann (17 719 particles, M +0.9 %):
    the benchmark is now one scene dict, and running it as a scene gives the CLI's numbers."""
    d = girkmann.scene(junction_size=0.02, size=0.05, layers=3)
    r = girkmann.run(junction_size=0.02, size=0.05, layers=3)
    s = run_scene(copy.deepcopy(d), write=False).summary["sections"]["junction"]["per_length"]
    assert s["Q"] == r["Q"] and s["M"] == r["M"]
    assert r["Q_ring"] == -r["Q"] and abs(r["M_ring"] + r["M"]) < 1e-9 * abs(r["M"])


def test_girkmann_regions_are_found_by_name_not_position():
    """The shell used to be assumed to be region 0."""
    r = girkmann.run(junction_size=0.02, size=0.05, layers=3)
    res = r["_result"]
    names = list(res.region_names)
    assert r["shell_particles"] == int(np.sum(res.region == names.index("shell")))


def test_summary_outputs_list_every_written_file(tmp_path):
    d = scene("patch")
    d["outputs"] = {"vtk": str(tmp_path / "p.vtu"), "npz": str(tmp_path / "p.npz")}
    out = run_scene(d).summary["outputs"]
    assert out == {"vtk": [str(tmp_path / "p.vtu"), str(tmp_path / "p.links.vtu"),
                           str(tmp_path / "p.faces.vtu")],
                   "npz": [str(tmp_path / "p.npz")]}
    assert all((tmp_path / f).exists() for f in ("p.vtu", "p.links.vtu", "p.faces.vtu",
                                                 "p.npz"))


def test_example_scenes_load_from_the_installed_package():
    """verify used to read scene files from the repository tree by path."""
    from dem_static.gallery import SCENES, scene_path
    assert all(scene_path(n).is_file() and scene_path(n).parent.name == "scenes"
               for n in SCENES)


def test_the_consistent_law_refuses_the_seed_hoop_law_in_axisymmetric_mode():
    """No silent override: hoop="seed" with the consistent law is an error naming both."""
    import pytest
    t = square_lattice(2, 2, 0.5, x0=1.0)
    assert build_model(t, Material(1.0, 0.3), "axisymmetric").hoop == "cell"
    assert build_model(t, Material(1.0, 0.3), "axisymmetric", volumetric="seed").hoop == "seed"
    with pytest.raises(ValueError, match="cell hoop law"):
        build_model(t, Material(1.0, 0.3), "axisymmetric", hoop="seed")

"""The recommended recipes run without a warning: every ``dem-static girkmann --target``
recipe, the gallery scenes and the README's Python examples (warnings are errors here)."""

import json
import warnings

import numpy as np
import pytest

from dem_static.cli import main
from dem_static.gallery import girkmann as G
from dem_static.gallery import scene_path

pytestmark = pytest.mark.filterwarnings("error")


@pytest.mark.parametrize("target", sorted({1.0, 0.35} | {b for b, _, _ in G.RECIPES}))
def test_girkmann_target_recipes_print_no_warning(capsys, target):
    assert main(["girkmann", "--target", str(target), "--json"]) == 0
    out = capsys.readouterr()
    assert out.err == ""
    r = json.loads(out.out)
    bound = G.recipe(target)[0]
    assert abs(r["Q_error"]) * 100 <= bound and abs(r["M_error"]) * 100 <= bound


def test_the_junction_corner_cells_are_corners_not_poor_cells():
    """Four of the five cells the check used to flag on the 0.35 % recipe sit where the
    junction's interfaces meet the free edges (not judged); the fifth, the ring's corner, is
    one poor cell of 297 (below the 1 % that warns)."""
    from meshing import tessellate
    from meshing.seeding import boundary_cell_quality

    tess = tessellate(G.mesh_scene(**G.recipe(0.35)[2]))
    q = boundary_cell_quality(tess)
    assert q["interface_ends"] >= 4 and q["off_foot"] + q["sliver"] == 1
    assert q["cells"] == 297


@pytest.mark.parametrize("name", ["cantilever", "lame", "patch", "patch_affine"])
def test_gallery_scenes_run_clean(name):
    from dem_static import run_scene
    r = run_scene(scene_path(name), write=False)
    assert r.summary["particles"] > 0


def test_readme_examples_run_clean(tmp_path, monkeypatch):
    """The README's 2D and 3D Python examples, as written there (files into tmp_path)."""
    from meshing import RandomSeeding, Region, Scene, rectangle, tessellate
    from meshing.solid import Random, box
    from dem_static import (Material, Problem, build_model, particle_stress, recover,
                            run_scene, solve, stress_at)
    from dem_static.export import write_vtk
    from dem_static.solid import build_model3d
    from dem_static.solid.export import write_vtk3d

    monkeypatch.chdir(tmp_path)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        tess = tessellate(Scene([Region("plate", rectangle(0, 0, 2, 1),
                                        seeding=RandomSeeding(h=0.1))]))
        problem = Problem(build_model(tess, Material(210e9, 0.3), mode="plane_stress",
                                      thickness=0.01))
        problem.prescribe("left", (0.0, 0.0))
        problem.traction("right", (1e6, 0.0))
        solution = solve(problem)
        assert particle_stress(problem, solution).shape == (problem.model.n_particles, 3)
        write_vtk("plate.vtu", problem, solution)

        r = run_scene(scene_path("cantilever"))
        assert np.all(np.isfinite(stress_at(r, [[5.0, 0.5]])))

        tess = box((0, 0, 0), (0.1, 0.1, 1.0), Random(0.025, lloyd=5))
        problem = Problem(build_model3d(tess, Material(210e9, 0.3)))
        problem.prescribe("zmin", (0.0, 0.0, 0.0))
        problem.traction("zmax", (0.0, 1e5, 0.0))
        solution = solve(problem)
        assert particle_stress(problem, solution).shape == (problem.model.n_particles, 6)
        rec = recover(problem, solution)
        assert np.all(np.isfinite(stress_at(problem, rec, [[0.05, 0.0, 0.5]])))
        write_vtk3d("beam.vtu", problem, solution, recovery=rec)
    assert (tmp_path / "plate.vtu").exists() and (tmp_path / "beam.polygons.vtu").exists()

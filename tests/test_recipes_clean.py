"""The recommended recipes run without a warning: every ``dem-static girkmann --target``
recipe, the gallery scenes and the README's Python examples (warnings are errors here)."""

import json
import warnings

import pytest

from dem_static.cli import main
from dem_static.gallery import girkmann as G
from dem_static.gallery import SCENES, scene_path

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


@pytest.mark.parametrize("name", SCENES)
def test_gallery_scenes_run_clean(name):
    from dem_static import run_scene
    r = run_scene(scene_path(name), write=False)
    assert r.summary["particles"] > 0


@pytest.mark.parametrize("page, heading", [("README.md", "## A 2D example"),
                                           ("README.md", "## A 3D example"),
                                           ("docs/api.md", "The same through a")])
def test_readme_examples_run_clean(tmp_path, monkeypatch, page, heading):
    """The README's 2D and 3D Python examples and the API page's run_scene example, run as
    they are written there (files into tmp_path), with warnings as errors."""
    from test_scene import readme_block
    block = readme_block(heading, page=page)
    monkeypatch.chdir(tmp_path)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        exec(compile(block, page, "exec"), {})

"""3D scene files (dem_static/scene/parse_solid.py): box, extrude, revolve through run_scene
and `dem-static run`; clear errors; the warning for scenes that are really 2D."""

import numpy as np
import pytest

from dem_static import run_scene
from dem_static.errors import SceneError

MAT = {"steel": {"E": 1.0, "nu": 0.3}}
BLOCK = [{"name": "steel", "material": "steel", "seeding": {"type": "lattice", "kind": "square",
                                                            "h": 0.25},
          "boundary": [{"type": "segment", "start": [1, 0], "end": [2, 0], "tag": "bottom"},
                       {"type": "segment", "start": [2, 0], "end": [2, 1], "tag": "right"},
                       {"type": "segment", "start": [2, 1], "end": [1, 1], "tag": "top"},
                       {"type": "segment", "start": [1, 1], "end": [1, 0], "tag": "left"}]}]


def box_scene(**extra):
    return {"mode": "3d", "materials": MAT,
            "box": {"lo": [0, 0, 0], "hi": [1, 1, 2], "region": "steel",
                    "seeding": {"type": "random", "h": 0.25, "lloyd": 5}},
            "bcs": [{"tag": "zmin", "type": "prescribe"},
                    {"tag": "zmax", "type": "traction", "t": [0, 1e-4, 0]}],
            "sections": [{"name": "mid", "point": [0.5, 0.5, 1.0], "normal": [0, 0, 1]}],
            **extra}


def test_box_scene_section_carries_the_shear_and_its_moment():
    r = run_scene(box_scene(), write=False)
    s = r.summary["sections"]["mid"]
    assert s["force"] == pytest.approx([0.0, 1e-4, 0.0], abs=1e-13)
    assert s["moment"][0] == pytest.approx(-1e-4, rel=1e-9)
    assert r.summary["dofs"] == 6 * r.summary["particles"]


def test_extruded_scene_is_plane_strain_and_says_so():
    scene = {"mode": "plane_strain", "materials": MAT, "regions": BLOCK,
             "extrude": {"length": 0.5, "layers": 2},
             "bcs": [{"tag": "bottom", "type": "prescribe"},
                     {"tag": "top", "type": "traction", "t": [1e-3, -2e-3, 0]},
                     {"tag": "back", "type": "symmetry"}, {"tag": "front", "type": "symmetry"}]}
    with pytest.warns(UserWarning, match='mode = "plane_strain"'):
        r = run_scene(scene, write=False)
    from dem_static import Problem, build_model, solve
    from meshing import tessellate
    from dem_static.scene import validate_scene
    spec2 = validate_scene({k: v for k, v in scene.items()
                            if k not in ("extrude", "bcs")}, check_outputs=False)
    p2 = Problem(build_model(tessellate(spec2.scene), spec2.region_material, "plane_strain"))
    p2.prescribe("bottom", (0, 0))
    p2.traction("top", (1e-3, -2e-3))
    s2 = solve(p2)
    u3 = r.solution.u
    # two layers: the same in-plane answer on each layer (the consistent laws agree on lattices)
    n2 = len(s2.u)
    for layer in range(2):
        assert np.abs(u3[layer * n2:(layer + 1) * n2, :2] - s2.u).max() <= 1e-9 * np.abs(s2.u).max()


def test_revolved_scene_runs_with_the_wedge_tags():
    scene = {"mode": "axisymmetric", "materials": MAT, "regions": BLOCK,
             "revolve": {"angle": 5.0},
             "bcs": [{"tag": "bottom", "type": "roller"}, {"tag": "top", "type": "roller"},
                     {"tag": "left", "type": "pressure", "p": 1e-3},
                     {"tag": "wedge-", "type": "symmetry"}, {"tag": "wedge+", "type": "symmetry"}]}
    with pytest.warns(UserWarning, match='mode = "axisymmetric"'):
        r = run_scene(scene, write=False)
    assert r.solution.u[:, 0].min() > 0          # pushed outwards


@pytest.mark.parametrize("change, message", [
    (dict(box={"lo": [0, 0, 0], "hi": [1, 1, 0], "seeding": {"type": "cubic", "h": 0.5}}),
     "box.hi"),
    (dict(bcs=[{"tag": "top", "type": "symmetry"}]), "unknown tag; known: xmin"),
    (dict(bcs=[{"tag": "zmax", "type": "traction", "t": [1, 2]}]), "3 finite numbers"),
    (dict(outputs={"vtk": "out.vtk"}), "must end in .vtu"),
])
def test_clear_errors(change, message):
    with pytest.raises(SceneError, match=message):
        run_scene(box_scene(**change), write=False)


def test_extrude_needs_plane_strain():
    with pytest.raises(SceneError, match='extrude needs mode = "plane_strain"'):
        run_scene({"mode": "axisymmetric", "materials": MAT, "regions": BLOCK,
                   "extrude": {"length": 1, "layers": 1}}, write=False)


def test_cli_runs_a_3d_scene_file(tmp_path, capsys):
    from dem_static.cli import main
    from dem_static.scene.spec import dump_toml
    path = tmp_path / "box.toml"
    path.write_text(dump_toml(box_scene(outputs={"vtk": str(tmp_path / "box.vtu")})))
    assert main(["run", str(path), "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "3d (box)" in out and (tmp_path / "box.vtu").exists()

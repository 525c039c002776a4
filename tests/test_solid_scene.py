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


# ------------------------------------------------------------------ point forces
def test_a_point_force_is_carried_by_the_section_below_it():
    """The part in front of z = 1 carries only the point force and the torque: the section
    gives F and (near - point) x F + T, the force acting at its point (work-equivalent: the
    particle holding it takes the moment of its offset)."""
    F, T = [2e-4, -1e-4, 3e-4], [0.0, 5e-5, 1e-5]
    scene = box_scene(bcs=[{"tag": "zmin", "type": "prescribe"}],
                      point_forces=[{"near": [0.4, 0.6, 1.6], "F": F, "torque": T}])
    r = run_scene(scene, write=False)
    s = r.summary["sections"]["mid"]
    assert s["force"] == pytest.approx(F, rel=1e-9, abs=1e-15)
    M = np.cross(np.subtract([0.4, 0.6, 1.6], [0.5, 0.5, 1.0]), F) + T
    assert s["moment"] == pytest.approx(M.tolist(), rel=1e-8, abs=1e-14)


def test_a_point_force_in_a_region_goes_to_its_nearest_particle_with_its_moment():
    two = [dict(BLOCK[0], name="a"),
           dict(BLOCK[0], name="b", boundary=[
               {"type": "segment", "start": [2, 0], "end": [3, 0], "tag": "bottom"},
               {"type": "segment", "start": [3, 0], "end": [3, 1], "tag": "right"},
               {"type": "segment", "start": [3, 1], "end": [2, 1], "tag": "top"},
               {"type": "segment", "start": [2, 1], "end": [2, 0]}])]
    scene = {"mode": "plane_strain", "materials": MAT, "regions": two,
             "extrude": {"length": 0.5, "layers": 2},
             "bcs": [{"tag": "bottom", "type": "prescribe"}],
             "point_forces": [{"near": [2.0, 0.5, 0.25], "region": "b", "F": [0, 0, 1e-4]}]}
    r = run_scene(scene, write=False)       # no reducible warning: the force is at a point
    p = r.problem
    loaded = np.flatnonzero(np.any(p._loads != 0, axis=1))
    assert len(loaded) == 1 and r.region_names[r.region[loaded[0]]] == "b"
    arm = np.subtract([2.0, 0.5, 0.25], r.seeds[loaded[0]])
    assert np.allclose(p._loads[loaded[0]], np.r_[0, 0, 1e-4, np.cross(arm, [0, 0, 1e-4])],
                       rtol=1e-12, atol=0)


@pytest.mark.parametrize("force, message", [
    ({"F": [1, 0, 0]}, r"point_forces\[0\].near: missing \(the force acts on the particle"),
    ({"near": [0.5, 0.5, 2.5]}, r"point_forces\[0\].near = \[0.5, 0.5, 2.5\]: outside the "
                                r"body \(nearest boundary point at distance 0.5\); a point "
                                r"force must act inside the body"),
    ({"near": [0.5, 0.5, 1], "F": [1, 0]}, r"point_forces\[0\].F.*3 finite numbers"),
    ({"near": [0.5, 0.5, 1], "region": "rock"}, r"unknown region; known: steel"),
    ({"near": [0.5, 0.5, 1], "force": [1, 0, 0]}, r"point_forces\[0\].*force"),
])
def test_point_force_errors_are_those_of_2d(force, message):
    with pytest.raises(SceneError, match=message):
        run_scene(box_scene(point_forces=[force]), write=False)


@pytest.mark.parametrize("form, near, message", [
    ("extrude", [1.5, 0.5, 0.8], "nearest boundary point at distance 0.3"),
    ("extrude", [2.5, 1.5, 0.25], "nearest boundary point at distance 0.707107"),
    ("revolve", [1.5, 0.5, 0.5], "at distance 0.4[0-9]* or more"),
    ("revolve", [0.5, 0.0, 0.5], "at distance 0.5 or more"),
])
def test_point_forces_outside_an_extrusion_or_a_revolution_are_refused(form, near, message):
    scene = {"mode": "plane_strain" if form == "extrude" else "axisymmetric",
             "materials": MAT, "regions": BLOCK,
             form: {"length": 0.5, "layers": 1} if form == "extrude" else {"angle": 5.0},
             "bcs": [{"tag": "bottom", "type": "prescribe"}],
             "point_forces": [{"near": near, "F": [0, 0, 1]}]}
    with pytest.raises(SceneError, match=r"point_forces\[0\].near = .*outside the body \("
                                         + message):
        run_scene(scene, write=False)


def test_a_point_force_inside_the_wedge_off_its_mid_plane_is_taken():
    scene = {"mode": "axisymmetric", "materials": MAT, "regions": BLOCK,
             "revolve": {"angle": 5.0},
             "bcs": [{"tag": "bottom", "type": "prescribe"}, {"tag": "left", "type": "prescribe"}],
             "point_forces": [{"near": [1.5, 0.06, 0.5], "F": [0, 1e-4, 0]}]}
    r = run_scene(scene, write=False)
    assert r.solution.u[:, 1].max() > 0


def test_a_revolved_wedge_on_zero_rollers_is_refused_suggesting_symmetry_planes():
    """Rollers with value 0 on the wedge planes are walls (a body in a V-groove): the
    radial motion under internal pressure is then a near-mechanism, and the refusal
    suggests type = "symmetry"; with it the same scene runs."""
    from dem_static.errors import MechanismError

    ring = [dict(BLOCK[0], seeding={"type": "lattice", "kind": "square", "h": 0.1})]

    def scene(kind):
        return {"mode": "axisymmetric", "materials": {"steel": {"E": 1.0, "nu": 0.0}},
                "regions": ring, "revolve": {"angle": 2.0},
                "bcs": [{"tag": "bottom", "type": "roller"}, {"tag": "top", "type": "roller"},
                        {"tag": "left", "type": "pressure", "p": 1e-3},
                        {"tag": "wedge-", "type": kind}, {"tag": "wedge+", "type": kind}]}
    with pytest.warns(UserWarning, match="axisymmetric"):
        with pytest.raises(MechanismError, match=r"translation along \(1, 0, 0\).*"
                                                 r"'wedge-', 'wedge\+' are mirror planes.*"
                                                 r'type = "symmetry"'):
            run_scene(scene("roller"), write=False)
        assert run_scene(scene("symmetry"), write=False).solution.u[:, 0].min() > 0


def test_body_forces_carry_their_moment_by_default_as_in_2d():
    """moment = true is the default of 3D scenes too: the weight of the upper half of the box,
    applied at the cells' centroids, gives the section its exact moment about the plane point."""
    scene = box_scene(bcs=[{"tag": "zmin", "type": "prescribe"}],
                      body_forces=[{"region": "steel", "b": [0.0, 1e-4, 0.0]}])
    s = run_scene(scene, write=False).summary["sections"]["mid"]
    assert s["force"] == pytest.approx([0.0, 1e-4, 0.0], abs=1e-13)
    assert s["moment"][0] == pytest.approx(-0.5e-4, rel=1e-9)


def test_random_seeding_has_one_lloyd_default_in_2d_3d_scenes_and_the_api():
    from meshing import RandomSeeding
    from meshing.seeding import LLOYD
    from meshing.solid import Random
    from dem_static.scene import validate_scene
    spec = validate_scene({"mode": "3d", "materials": MAT,
                           "box": {"lo": [0, 0, 0], "hi": [1, 1, 1], "region": "steel",
                                   "seeding": {"type": "random", "h": 0.25}}})
    assert spec.params["seeding"]["lloyd"] == Random(0.1).lloyd == RandomSeeding().lloyd \
        == LLOYD == 10

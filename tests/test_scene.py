"""Scene files: validation messages, run_scene on a dict, the example scenes, README code."""

import copy
import os
from pathlib import Path

import numpy as np
import pytest

import dem_static
from dem_static import SceneError, UnconstrainedModelError, run_scene
from dem_static.scene import SceneResult, load_scene, validate_scene

SCENES = Path(__file__).resolve().parent.parent / "dem_static" / "gallery" / "scenes"

PLATE = {
    "mode": "plane_stress",
    "thickness": 0.01,
    "materials": {"steel": {"E": 200e9, "nu": 0.3, "density": 7850.0}},
    "regions": [{"name": "plate", "material": "steel", "rectangle": [0.0, 0.0, 1.0, 0.5],
                 "seeding": {"type": "lattice", "kind": "square", "h": 0.1}}],
    "bcs": [{"tag": "left", "type": "prescribe", "u": [0.0, 0.0]},
            {"tag": "right", "type": "traction", "t": [1e6, -2e5]}],
    "body_forces": [{"region": "plate", "gravity": [0.0, -9.81]}],
    "sections": [{"name": "mid", "polyline": [[0.5, -0.1], [0.5, 0.6]], "point": [0.5, 0.25]}],
}


def mutated(path, value, base=PLATE):
    """A copy of ``base`` with the key at ``path`` (tuple of keys/indices) set to ``value``
    (``...`` deletes it)."""
    d = copy.deepcopy(base)
    node = d
    for key in path[:-1]:
        node = node[key]
    if value is ...:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return d


def test_run_scene_on_a_dict_returns_the_npz_fields_and_the_summary():
    r = run_scene(PLATE)
    assert isinstance(r, SceneResult)
    N = r.summary["particles"]
    assert N == 50 and r.summary["dofs"] == 150
    assert r.seeds.shape == (N, 2) and r.u.shape == (N, 2) and r.theta.shape == (N,)
    assert r.stress.shape == (N, 3) and r.stress_components == ("sxx", "syy", "sxy")
    assert r.volume.shape == (N,) and np.allclose(r.volume.sum(), 0.5 * 0.01)
    assert r.region.shape == (N,) and r.region_names == ("plate",)
    assert r.summary["residual"] < 1e-8
    # the section carries the tip load and half the weight to the right of it
    mid = r.summary["sections"]["mid"]
    weight_right = 7850.0 * 9.81 * 0.5 * 0.5 * 0.01
    assert mid["N"] == pytest.approx(1e6 * 0.5 * 0.01, rel=1e-9)
    assert mid["Q"] == pytest.approx(-2e5 * 0.5 * 0.01 - weight_right, rel=1e-9)
    assert set(r.summary["times"]) >= {"validate", "mesh", "assemble", "solve", "post", "total"}


def test_run_scene_is_deterministic():
    a, b = run_scene(PLATE), run_scene(PLATE)
    assert np.array_equal(a.u, b.u) and np.array_equal(a.seeds, b.seeds)


@pytest.mark.parametrize("path,value,message", [
    (("materials", "steel", "nu"), 0.7, "materials.steel.nu = 0.7: must be in (-1, 0.5)"),
    (("materials", "steel", "E"), -1.0, "materials.steel.E = -1.0: must be > 0"),
    (("materials", "steel", "E"), "big", "materials.steel.E = 'big': must be a number"),
    (("materials", "steel", "colour"), "grey", "materials.steel.colour: unknown key; "
                                                "allowed: E, nu, density"),
    (("bcs", 1, "tag"), "tpo", "bcs[1].tag = 'tpo': unknown tag; known: bottom, right, "
                               "top, left"),
    (("bcs", 0, "type"), "glue", "bcs[0].type = 'glue': must be one of prescribe, roller, "
                                 "traction, pressure"),
    (("bcs", 1, "t"), [1.0], "bcs[1].t = [1.0]: must be a list of 2 numbers"),
    (("bcs", 1, "p"), 3.0, "bcs[1].p: unknown key; allowed: tag, type, t"),
    (("mode",), "plane", "mode = 'plane': must be one of plane_strain, plane_stress, "
                         "axisymmetric"),
    (("sovler",), {}, "sovler: unknown key (did you mean 'solver'?); allowed: mode, "
                     "materials, regions, title"),
    (("regions", 0, "seedng"), {}, "regions[0].seedng: unknown key"),
    (("regions", 0, "material"), "wood", "regions[0].material = 'wood': unknown material; "
                                         "known: steel"),
    (("regions", 0, "seeding", "type"), "voronoi", "regions[0].seeding.type = 'voronoi': "
                                                   "must be one of lattice, random, layered"),
    (("regions", 0, "seeding", "h"), 0.0, "regions[0].seeding.h = 0.0: must be > 0"),
    (("regions", 0, "rectangle"), [1.0, 0.0, 0.0, 1.0], "regions[0].rectangle = "
                                                        "[1.0, 0.0, 0.0, 1.0]: must be"),
    (("body_forces", 0, "region"), "plat", "body_forces[0].region = 'plat': unknown region; "
                                           "known: plate"),
    (("sections", 0, "interface"), "a|b", "give exactly one of polyline"),
    (("thickness",), 0, "thickness = 0: must be > 0"),
    (("regions",), [], "regions = []: must be a non-empty array"),
    (("materials",), ..., "materials: missing"),
    (("outputs",), {"vtk": "out.vtk"}, "outputs.vtk = 'out.vtk': must end in .vtu or .vtp"),
    (("outputs",), {"npz": "/no/such/dir/out.npz"}, "outputs.npz = '/no/such/dir/out.npz': "
                                                    "directory '/no/such/dir' does not exist"),
    (("constraints",), [{"near": [0, 0], "ux": True}], "constraints[0].ux = True: must be a "
                                                       "number"),
    (("constraints",), [{"ux": 0.0}], "constraints[0]: select the particles"),
    (("bcs", 1), {"tag": "left", "type": "roller"}, "bcs[1].tag = 'left': already has a "
                                                    "wall (bcs[0], prescribe)"),
    (("mode",), "axisymmetric", "thickness = 0.01: not used in axisymmetric mode"),
])
def test_validation_names_the_bad_key_and_its_value(path, value, message):
    with pytest.raises(SceneError) as err:
        validate_scene(mutated(path, value))
    assert message in str(err.value)
    assert "\n" not in str(err.value)


def test_geometry_errors_are_scene_errors():
    d = mutated(("regions", 0), {"name": "tri", "material": "steel", "seeding": {
        "type": "random", "h": 0.1}, "polygon": [[0, 0], [1, 0], [1, 1], [0, 1]],
        "tags": ["a", "b", "c", None]})
    with pytest.raises(SceneError, match="edge 3 has no tag and is not shared"):
        validate_scene(d)
    d["regions"][0]["polygon"] = [[0, 0], [1, 1], [1, 0], [0, 1]]      # self-intersecting
    d["regions"][0]["tags"] = "edge"
    with pytest.raises(SceneError, match="self-intersecting"):
        validate_scene(d)


def test_validation_happens_before_any_meshing(monkeypatch):
    import meshing

    def boom(*args, **kwargs):
        raise AssertionError("meshing started before validation finished")
    monkeypatch.setattr(meshing, "tessellate", boom)
    with pytest.raises(SceneError, match="does not exist"):
        run_scene(mutated(("outputs",), {"vtk": "/no/such/dir/out.vtu"}))


def test_unconstrained_model_is_a_clear_error_and_writes_nothing(tmp_path):
    d = mutated(("bcs",), [{"tag": "right", "type": "traction", "t": [1.0, 0.0]}])
    d["outputs"] = {"vtk": str(tmp_path / "a.vtu"), "npz": str(tmp_path / "a.npz")}
    with pytest.raises(UnconstrainedModelError, match="translation along x"):
        run_scene(d)
    assert list(tmp_path.iterdir()) == []


def test_npz_has_the_result_fields(tmp_path):
    path = tmp_path / "plate.npz"
    r = run_scene(PLATE, npz=str(path))
    with np.load(path) as f:
        for name in SceneResult.NPZ_FIELDS:
            assert np.array_equal(f[name], np.asarray(getattr(r, name))), name
        import json
        assert json.loads(str(f["summary"]))["particles"] == r.summary["particles"]


def test_constraint_selectors_and_gradient():
    d = mutated(("bcs",), [])
    G = [[1e-3, 2e-4], [0.0, -3e-4]]
    d["constraints"] = [{"tag": "left", "gradient": G}, {"tag": "right", "gradient": G},
                        {"near": [0.5, 0.25], "region": "plate", "theta": 0.0}]
    d.pop("body_forces")
    r = run_scene(d)
    left = np.unique(r.problem.model.face_cell[r.problem.faces("left")])
    assert np.allclose(r.u[left], r.seeds[left] @ np.array(G).T, atol=1e-15)


@pytest.mark.parametrize("name", ["patch", "patch_affine", "lame", "cantilever"])
def test_example_scenes_validate(name):
    spec = validate_scene(load_scene(SCENES / f"{name}.toml"), name)
    assert spec.title == name


def test_girkmann_scene_validates_and_round_trips_through_toml(tmp_path):
    """The benchmark's one definition is a plain scene: it survives TOML unchanged."""
    import tomllib

    from dem_static.gallery import girkmann
    from dem_static.scene.spec import dump_toml
    d = girkmann.scene()
    path = tmp_path / "girkmann.toml"
    path.write_text(dump_toml(d))
    assert tomllib.loads(path.read_text()) == d
    assert validate_scene(load_scene(path), str(path)).title == "girkmann"


def test_toml_syntax_error_is_one_line(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text('mode = "plane_stress"\n[materials.steel\nE = 1\n')
    with pytest.raises(SceneError, match="TOML syntax error"):
        run_scene(p)
    with pytest.raises(SceneError, match="no such scene file"):
        run_scene(tmp_path / "missing.toml")


def test_axisymmetric_section_reports_per_unit_length():
    r = run_scene(SCENES / "lame.toml", write=False)
    s = r.summary["sections"]["axial"]
    assert s["per_length"]["N"] == pytest.approx(s["N"] / 1.5)
    assert r.stress.shape[1] == 4 and r.stress_components[-1] == "stt"


def readme_block(heading, page="README.md", lang="python"):
    """The first ```LANG block after ``heading`` in ``page`` (README.md)."""
    text = (Path(__file__).resolve().parent.parent / page).read_text()
    after = text[text.index(heading):]
    start = after.index(f"```{lang}\n") + len(f"```{lang}\n")
    return after[start:after.index("```", start)]


def test_readme_python_example(tmp_path, monkeypatch):
    """The Python block of README.md's 2D example, run as it stands: the cantilever's bending
    stress at mid-span is M y / I (P = 1e5 N at L = 10 m: M = 5e5 N m, I = 1/12 m^4)."""
    monkeypatch.chdir(tmp_path)
    ns = {}
    exec(compile(readme_block("## A 2D example"), "README.md", "exec"), ns)
    assert os.path.exists("beam.vtu") and os.path.exists("beam.links.vtu")
    tess, sigma = ns["tess"], ns["sigma"]
    mid = np.abs(tess.seeds[:, 0] - 5.0) < 0.3
    slope = np.polyfit(tess.seeds[mid, 1] - 0.5, sigma[mid, 0], 1)[0]
    assert slope == pytest.approx(5e5 * 12, rel=0.02)
    assert dem_static.run_scene is run_scene


QUARTER_RING = {
    "mode": "plane_strain",
    "materials": {"steel": {"E": 200e9, "nu": 0.3}},
    "regions": [{"name": "ring", "material": "steel", "boundary": [
        {"type": "segment", "start": [1.0, 0.0], "end": [2.0, 0.0], "tag": "x_axis"},
        {"type": "arc", "center": [0.0, 0.0], "radius": 2.0, "start_deg": 0.0, "end_deg": 90.0,
         "tag": "outer"},
        {"type": "segment", "start": [0.0, 2.0], "end": [0.0, 1.0], "tag": "y_axis"},
        {"type": "arc", "center": [0.0, 0.0], "radius": 1.0, "start_deg": 90.0, "end_deg": 0.0,
         "tag": "inner"}],
        "seeding": {"type": "layered", "layers": 16, "sides": [1, 3], "h": 0.06}}],
    "bcs": [{"tag": "x_axis", "type": "roller"}, {"tag": "y_axis", "type": "roller"},
            {"tag": "inner", "type": "pressure", "p": 10e6}],
    "sections": [{"name": "x", "polyline": [[1.5, 0.9], [1.5, -0.1]], "point": [1.5, 0.0]}],
}


def test_quarter_ring_with_arcs_and_layered_seeding_is_lame():
    """Plane-strain Lamé cylinder as a quarter ring with exact arcs (measured 2.7e-4)."""
    from dem_static.verify import lame_exact
    r = run_scene(QUARTER_RING)
    rad = np.hypot(*r.seeds.T)
    u_r = np.sum(r.u * r.seeds, axis=1) / rad
    exact = lame_exact(rad, 200e9, 0.3, 10e6, 1.0, 2.0)
    assert np.abs(u_r - exact).max() / exact.max() < 1e-3


def test_two_regions_interface_section_and_point_force():
    """A bar of two materials loaded by a point force: the interface section carries it."""
    d = {"mode": "plane_stress",
         "materials": {"soft": {"E": 1e9, "nu": 0.0}, "hard": {"E": 4e9, "nu": 0.0}},
         "regions": [
             {"name": "a", "material": "soft", "rectangle": [0, 0, 1, 0.2],
              "tags": ["side", "", "side", "end"], "seeding": {"type": "lattice", "h": 0.05}},
             {"name": "b", "material": "hard", "rectangle": [1, 0, 2, 0.2],
              "tags": ["side", "tip", "side", ""], "seeding": {"type": "lattice", "h": 0.05}}],
         "bcs": [{"tag": "end", "type": "prescribe"}],
         "point_forces": [{"near": [2.0, 0.1], "region": "b", "F": [1e3, 0.0]}],
         "sections": [{"name": "joint", "interface": "a|b", "side": "a", "point": [1.0, 0.1]}]}
    r = run_scene(d)
    s = r.summary["sections"]["joint"]
    assert s["links"] == 4
    assert s["N"] == pytest.approx(1e3, rel=1e-9) and abs(s["Q"]) < 1e-6
    assert s["normal"] == pytest.approx([1.0, 0.0])


def test_readme_documents_every_scene_key():
    from dem_static.scene import parse as P
    from dem_static.scene import parse_conditions as S
    from dem_static.scene import parse_geometry as PG
    root = Path(__file__).resolve().parent.parent
    readme = "".join((root / p).read_text() for p in
                     ("README.md", "docs/scene-reference.md", "docs/scene-format.md"))
    keys = set(P.TOP_KEYS) | {k for v in PG.SEEDING_KEYS.values() for k in v} \
        | {k for v in S.BC_KEYS.values() for k in v} | set(S.SELECTORS) | {
        "E", "nu", "density", "h_far", "refinements", "rate", "name", "material",
        "rectangle", "polygon", "boundary", "tags", "start", "end", "center", "radius",
        "start_deg", "end_deg", "tag", "b", "gravity", "ux", "uy", "theta", "gradient",
        "dofs", "F", "torque", "point", "polyline", "interface", "side", "normal", "vtk",
        "npz", "links", "revolve", "type", "tol", "maxiter", "moment"}
    missing = sorted(k for k in keys if not any(form in readme for form in
                                                  (f"`{k}", f"{k} =", f"[{k}", f"`[[{k}]]")))
    assert missing == []


def test_api_page_run_scene_example(monkeypatch):
    """The run_scene block of docs/api.md, run as it stands."""
    block = readme_block("The same through a", page="docs/api.md")
    assert "run_scene(" in block
    monkeypatch.chdir(Path(__file__).resolve().parent.parent)
    ns = {}
    exec(compile(block, "docs/api.md", "exec"), ns)
    assert ns["r"].summary["sections"]["midspan"]["M"] == pytest.approx(-5e5, rel=1e-8)


def test_axisymmetric_scene_must_stay_at_r_positive():
    d = mutated(("thickness",), ...)
    d["mode"] = "axisymmetric"
    d["regions"][0]["rectangle"] = [-0.5, 0.0, 1.0, 0.5]
    with pytest.raises(SceneError, match="axisymmetric mode needs r = x >= 0"):
        validate_scene(d)


def test_readme_scene_example_runs(tmp_path, monkeypatch):
    import tomllib
    monkeypatch.chdir(tmp_path)
    r = run_scene(tomllib.loads(readme_block("## A 2D example", lang="toml")))
    assert r.summary["sections"]["midspan"]["Q"] == pytest.approx(-1e5, rel=1e-8)
    assert (tmp_path / "cantilever.vtu").exists() and (tmp_path / "cantilever.npz").exists()


def test_readme_3d_scene_is_the_gallery_scene():
    """README's 3D scene block is beam3d.toml less its title, description and outputs."""
    import tomllib

    from dem_static.gallery import scene
    shown = tomllib.loads(readme_block("## A 3D example", lang="toml"))
    full = scene("beam3d")
    for key in ("title", "description", "outputs"):
        full.pop(key, None)
    assert shown == full



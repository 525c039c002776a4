"""The 2D outputs in 3D scenes: the recovered particle stress (``particle_stress =
"recovered"``, dem_static.recovery.seed_stress with the traction rows of the free and
roller faces), and the faces' areas and tags in the ``.npz`` (docs/solid-scenes.md)."""

import numpy as np
import pytest

from dem_static import run_scene
from dem_static.errors import SceneError

SIG = np.array([1.0, -0.5, 2.0, 0.3, -0.2, 0.4]) * 1e-3       # sxx syy szz syz sxz sxy
TAGS = {"xmin": (0, -1), "xmax": (0, 1), "ymin": (1, -1), "ymax": (1, 1), "zmin": (2, -1),
        "zmax": (2, 1)}


def tensor(v):
    return np.array([[v[0], v[5], v[4]], [v[5], v[1], v[3]], [v[4], v[3], v[2]]])


def uniform_scene(**extra):
    """A uniform stress SIG on a random Lloyd box by its tractions on the six faces."""
    T = tensor(SIG)
    bcs = []
    for tag, (axis, sign) in TAGS.items():
        n = np.zeros(3)
        n[axis] = sign
        bcs.append({"tag": tag, "type": "traction", "t": (T @ n).tolist()})
    return {"mode": "3d", "materials": {"solid": {"E": 1.0, "nu": 0.3}},
            "box": {"lo": [0, 0, 0], "hi": [1, 1, 1.5],
                    "seeding": {"type": "random", "h": 0.25, "lloyd": 5}},
            "bcs": bcs, "constraints": [{"near": [0.5, 0.5, 0.75], "ux": 0, "uy": 0, "uz": 0,
                                         "tx": 0, "ty": 0, "tz": 0}],
            "solver": {"type": "direct"}, **extra}


def test_recovered_particle_stress_of_a_3d_scene_is_exact_for_a_uniform_stress():
    r = run_scene(uniform_scene(particle_stress="recovered"), write=False)
    assert r.summary["particle_stress"] == "recovered"
    assert np.abs(r.stress - SIG).max() <= 1e-10 * np.abs(SIG).max()
    assert np.abs(r.love_weber_stress - SIG).max() <= 1e-10 * np.abs(SIG).max()
    lw = run_scene(uniform_scene(), write=False)
    assert lw.summary["particle_stress"] == "love_weber"
    assert np.array_equal(lw.stress, lw.love_weber_stress)


def test_recovered_particle_stress_uses_the_roller_rows_in_3d():
    """On a box held by three symmetry planes and pulled by szz on zmax, the recovered stress
    is the exact uniaxial one, the roller rows (sigma_nt = 0 along both tangents) included."""
    scene = uniform_scene(particle_stress="recovered",
                          bcs=[{"tag": t, "type": "symmetry"} for t in ("xmin", "ymin", "zmin")]
                          + [{"tag": "zmax", "type": "traction", "t": [0, 0, 1e-3]}])
    del scene["constraints"]
    r = run_scene(scene, write=False)
    want = np.array([0, 0, 1e-3, 0, 0, 0])
    assert np.abs(r.stress - want).max() <= 1e-10 * 1e-3


def test_extruded_scene_takes_the_recovered_particle_stress():
    from tests.test_solid_scene import BLOCK, MAT
    scene = {"mode": "plane_strain", "materials": MAT, "regions": BLOCK,
             "particle_stress": "recovered", "extrude": {"length": 0.5, "layers": 2},
             "bcs": [{"tag": "bottom", "type": "prescribe"},
                     {"tag": "top", "type": "traction", "t": [0, -1e-3, 1e-4]}]}
    r = run_scene(scene, write=False)
    assert r.summary["particle_stress"] == "recovered"
    assert not np.array_equal(r.stress, r.love_weber_stress)
    with pytest.raises(SceneError, match="particle_stress"):
        run_scene(uniform_scene(particle_stress="voronoi"), write=False)


def test_3d_npz_has_the_face_areas_and_tags(tmp_path):
    r = run_scene(uniform_scene(), npz=str(tmp_path / "b.npz"))
    d = np.load(tmp_path / "b.npz")
    tags = list(d["tags"])
    assert tags == ["xmin", "xmax", "ymin", "ymax", "zmin", "zmax"]
    area = {t: d["face_area"][d["face_tag"] == k].sum() for k, t in enumerate(tags)}
    assert area["xmin"] == pytest.approx(1.5, rel=1e-12)
    assert area["zmax"] == pytest.approx(1.0, rel=1e-12)
    assert d["face_area"].shape == d["face_tag"].shape == (r.summary["free_faces"],)


def test_3d_sections_get_the_extrapolation_estimate_of_2d():
    """(X1) of dem_static/scene/extrapolate.py from the companions 2 and 4 times coarser: a
    statically determinate section (the end shear fixes Q and M) gets a round-off estimate
    and the coarse values equal the fine ones; section_error = "none" turns it off."""
    from tests.test_solid_scene import box_scene
    r = run_scene(box_scene(), write=False)
    s = r.summary["sections"]["mid"]
    e = s["estimate"]
    assert e["method"] == "extrapolation" and e["companion_particles"][0] < s["links"] * 2
    assert e["coarse"]["Q"] == pytest.approx(s["Q"], rel=1e-10)
    assert max(e["N"], e["Q"], e["M"]) <= 1e-12 * 1e-4
    assert "companion" in r.summary["times"]
    off = run_scene(box_scene(section_error="none"), write=False)
    assert "estimate" not in off.summary["sections"]["mid"]
    assert "companion" not in off.summary["times"]


def test_extruded_scene_estimate_coarsens_the_section_and_the_layers():
    from dem_static.scene import validate_scene
    from dem_static.scene.parse_solid import coarsened_solid
    from tests.test_solid_scene import BLOCK, MAT
    scene = {"mode": "plane_strain", "materials": MAT, "regions": BLOCK,
             "extrude": {"length": 0.5, "layers": 4},
             "bcs": [{"tag": "bottom", "type": "prescribe"},
                     {"tag": "top", "type": "traction", "t": [1e-4, 0, 1e-4]}],
             "sections": [{"name": "mid", "point": [1.5, 0.5, 0.25], "normal": [0, 1, 0]}]}
    spec = validate_scene(scene)
    coarse = coarsened_solid(spec, 2.0)
    assert coarse.params["layers"] == 2 and spec.params["layers"] == 4
    assert coarse.base.scene.regions[0].seeding.h == 0.5
    r = run_scene(scene, write=False)
    e = r.summary["sections"]["mid"]["estimate"]
    assert e["companion_particles"][0] < r.summary["particles"] / 4

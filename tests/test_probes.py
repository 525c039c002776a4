"""Probes (issue 22, item 4): ``[outputs] probes`` in the summary and --json, and
``displacement_at`` beside ``stress_at``."""

import json

import numpy as np
import pytest

import dem_static
from dem_static import SceneError, displacement_at, run_scene, stress_at
from dem_static.recovery import OutsideError, locate
from dem_static.scene.results import format_summary

from test_cli import InProcess


def beam(probes=None, mode="plane_stress"):
    x0 = 1.0 if mode == "axisymmetric" else 0.0
    d = {"mode": mode, "materials": {"m": {"E": 1e9, "nu": 0.25}},
         "regions": [{"name": "beam", "material": "m", "rectangle": [x0, 0, x0 + 4, 0.5],
                      "seeding": {"type": "random", "h": 0.1, "seed": 4}}],
         "bcs": [{"tag": "left", "type": "prescribe", "u": [0, 0]},
                 {"tag": "right", "type": "traction", "t": [0, -1e5]}]}
    if probes is not None:
        d["outputs"] = {"probes": probes}
    return d


def test_displacement_at_is_the_rigid_motion_of_the_containing_cell():
    r = run_scene(beam(), write=False)
    pts = np.array([[3.9, 0.25], [2.0, 0.01], [0.05, 0.45]])
    u, theta = displacement_at(r, pts, rotations=True)
    m = r.problem.model
    c = locate(m, pts)
    d = pts - m.x[c]
    expected = r.u[c] + r.theta[c][:, None] * np.stack([-d[:, 1], d[:, 0]], 1)
    assert np.array_equal(u, expected) and np.array_equal(theta, r.theta[c])
    assert np.array_equal(displacement_at(r.problem, r.solution, pts), u)
    # the tip deflects downwards, more than any seed's (the rotation carries it on)
    tip = displacement_at(r, [[4.0, 0.25]])[0]
    assert tip[1] < 0 and abs(tip[1]) > 0.99 * np.abs(r.u[:, 1]).max()
    assert dem_static.displacement_at is displacement_at


def test_points_outside_name_their_index():
    r = run_scene(beam(), write=False)
    with pytest.raises(OutsideError, match=r"displacement_at: 1 point\(s\) outside the body, "
                                           r"first \(5, 0\) \(point 1\)"):
        displacement_at(r, [[1.0, 0.2], [5.0, 0.0]])


@pytest.mark.parametrize("mode", ["plane_stress", "axisymmetric"])
def test_probes_in_the_summary(mode):
    x0 = 1.0 if mode == "axisymmetric" else 0.0
    pts = [[x0 + 4.0, 0.25], [x0 + 1.0, 0.5]]
    r = run_scene(beam(pts, mode), write=False)
    probes = r.summary["probes"]
    assert [p["region"] for p in probes] == ["beam", "beam"]
    u = displacement_at(r, pts)
    s = stress_at(r, pts)
    for k, p in enumerate(probes):
        assert p["point"] == pts[k]
        assert p["u"] == list(u[k]) and list(p["stress"].values()) == list(s[k])
        assert tuple(p["stress"]) == r.stress_components
        assert p["theta"] == r.theta[p["particle"]]
    text = format_summary(r.summary)
    assert f"probe 1 ({x0 + 1:g}, 0.5) in beam: u = (" in text


def test_probes_in_json(capsys, tmp_path):
    import tomllib  # noqa: F401  (the scene is written as TOML)
    from dem_static.scene.spec import dump_toml
    path = tmp_path / "beam.toml"
    path.write_text(dump_toml(beam([[4.0, 0.25]])))
    p = InProcess(capsys, "run", path, "--json")
    assert p.returncode == 0, p.stderr
    s = json.loads(p.stdout)
    assert s["probes"][0]["region"] == "beam" and len(s["probes"][0]["u"]) == 2


@pytest.mark.parametrize("probes, needle", [
    ([[5.0, 0.0]], r"outputs\.probes\[0\] = \[5\.0, 0\.0\]: outside the body"),
    ([[1.0, 0.2], [1.0, 0.2, 3.0]], r"outputs\.probes\[1\] = .*must be a list of 2 numbers"),
    ("here", r"outputs\.probes = 'here': must be a list of at least 1 points"),
])
def test_bad_probes(probes, needle):
    with pytest.raises(SceneError, match=needle):
        run_scene(beam(probes), write=False)

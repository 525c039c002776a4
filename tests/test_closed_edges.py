"""A region whose outer boundary is one closed edge (issue 22): a disc bounded by one arc of
360 degrees, an elliptic plate bounded by one closed ellipse, spline or polyline, in every
seeding and mode, through the API and scene files."""

import math
import warnings

import numpy as np
import pytest

from dem_static import SceneError, run_scene
from meshing import (Arc, Conforming, Ellipse, GeometryError, Lattice, Polyline, RandomSeeding,
                     Region, Scene, Spline, tessellate)

from test_holes import patch_stress

U = np.linspace(0.0, 2 * np.pi, 65)
RIM = np.stack([np.cos(U), 0.6 * np.sin(U)], 1)
RIM[-1] = RIM[0]
LOOPS = {"arc": lambda c: [Arc(c, 1.0, 0.0, 2 * math.pi, "rim")],
         "ellipse": lambda c: [Ellipse(c, 1.0, 0.6, tag="rim")],
         "spline": lambda c: [Spline(RIM[::4] + c, tag="rim")],
         "polyline": lambda c: [Polyline(RIM + c, tag="rim")]}
SEEDINGS = {"square": lambda: Lattice("square", h=0.1), "hex": lambda: Lattice("hex", h=0.1),
            "random": lambda: RandomSeeding(h=0.1, seed=1), "conforming": lambda: Conforming(h=0.1)}


def mesh(loop, seeding):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return tessellate(Scene([Region("d", loop, seeding=seeding)]))


@pytest.mark.parametrize("seeding", SEEDINGS)
@pytest.mark.parametrize("loop", LOOPS)
def test_one_closed_edge_bounds_a_region_in_every_seeding(loop, seeding):
    t = mesh(LOOPS[loop]((0.0, 0.0)), SEEDINGS[seeding]())
    rim = t.faces_with_tag("rim")
    a, b = t.face_ends[rim, 0], t.face_ends[rim, 1]
    # the cells cover exactly the polygon of the rim's chords, each chord on the curve
    assert t.area.sum() == pytest.approx(0.5 * np.sum(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]),
                                         rel=1e-12)
    assert t.area.sum() == pytest.approx(math.pi * (1.0 if loop == "arc" else 0.6), rel=1e-2)
    assert t.stats["max_perpendicularity_defect"] < 1e-9
    if seeding == "conforming" and loop != "polyline":
        # one chord per boundary cell all round (the 360-degree arc cut at every bisector)
        assert len(rim) == len(np.unique(t.face_cell[rim]))


@pytest.mark.parametrize("seeding", ["random", "conforming"])
@pytest.mark.parametrize("mode", ["plane_stress", "axisymmetric"])
@pytest.mark.parametrize("loop", ["arc", "ellipse"])
def test_affine_patch_on_a_disc_and_an_elliptic_plate_is_exact(loop, mode, seeding):
    c = (2.0, 0.0) if mode == "axisymmetric" else (0.0, 0.0)     # a torus: x > 0
    t = mesh(LOOPS[loop](c), SEEDINGS[seeding]())
    G = np.array([[3e-3, 0.0], [0.0, -2e-3]]) if mode == "axisymmetric" else \
        np.array([[3e-3, 1e-3], [-5e-4, -2e-3]])
    m, sigma, st, s, Ua = patch_stress(t, mode, G)
    assert np.abs(s.u - Ua).max() < 1e-10 * np.abs(Ua).max()
    for k, (i, j) in enumerate([(0, 0), (1, 1), (0, 1)]):
        assert np.abs(st[:, k] - sigma[i, j]).max() < 1e-9 * np.abs(sigma).max()


def disc_scene(edge, seeding):
    return {"mode": "plane_strain", "materials": {"m": {"E": 1e9, "nu": 0.3}},
            "regions": [{"name": "disc", "material": "m", "seeding": seeding,
                         "boundary": [edge]}],
            "bcs": [{"tag": "rim", "type": "pressure", "p": 1e6}],
            "constraints": [{"near": [0.0, 0.0], "ux": 0.0, "uy": 0.0, "theta": 0.0}]}


@pytest.mark.parametrize("edge", [
    {"type": "arc", "center": [0, 0], "radius": 1.0, "start_deg": 0, "end_deg": 360, "tag": "rim"},
    {"type": "ellipse", "center": [0, 0], "a": 1.0, "b": 0.6, "tag": "rim"},
    {"type": "spline", "points": RIM[::4].tolist(), "tag": "rim"},
    {"type": "polyline", "points": RIM.tolist(), "tag": "rim"}], ids=list(LOOPS))
@pytest.mark.parametrize("seeding", [{"type": "lattice", "kind": "hex", "h": 0.1},
                                     {"type": "conforming", "h": 0.1}], ids=["hex", "conforming"])
def test_a_scene_disc_of_one_edge_under_pressure_is_uniform(edge, seeding):
    """Uniform pressure p on the rim: sigma = -p I in every cell (chord faces are exact)."""
    r = run_scene(disc_scene(edge, seeding), write=False)
    assert np.abs(r.stress[:, :2] + 1e6).max() < 1e-7 * 1e6
    assert np.abs(r.stress[:, 2]).max() < 1e-7 * 1e6


def test_a_single_open_edge_is_refused_in_one_line():
    edge = {"type": "arc", "center": [0, 0], "radius": 1.0, "start_deg": 0, "end_deg": 180,
            "tag": "rim"}
    with pytest.raises(SceneError, match=r"regions\[0\]: .*one edge must end where it starts") \
            as e:
        run_scene(disc_scene(edge, {"type": "random", "h": 0.1}), write=False)
    assert "\n" not in str(e.value) and "np." not in str(e.value)
    with pytest.raises(SceneError, match=r"regions\[0\]\.boundary = \[\]: must be a non-empty"):
        run_scene(disc_scene(edge, {"type": "random", "h": 0.1}) | {"regions": [
            {"name": "disc", "material": "m", "seeding": {"type": "random", "h": 0.1},
             "boundary": []}]}, write=False)
    with pytest.raises(GeometryError, match="one edge must end where it starts"):
        Region("d", [Arc((0.0, 0.0), 1.0, 0.0, math.pi, "rim")], seeding=RandomSeeding(h=0.1))

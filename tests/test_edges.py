"""Edges beyond segments and arcs (issue 22, item 3): polylines with one tag, exact ellipses
and splines (distance, chords, area), and the conforming row along short chords."""

import math
import warnings

import numpy as np
import pytest

from dem_static import SceneError, run_scene, stress_at
from meshing import (Conforming, Ellipse, Polyline, RandomSeeding, Refinement, Region, Scene,
                     Segment, Spline, polygon, tessellate)
from meshing.seeding import CHAIN_TURN, _chains

A, B = 0.4, 0.2


def quarter(edges, seeding):
    """The quarter [0, 1.2]^2 minus the quarter ellipse x^2/A^2 + y^2/B^2 < 1."""
    return Scene([Region("q", [Segment((A, 0), (1.2, 0), "bottom"),
                               Segment((1.2, 0), (1.2, 1.2), "right"),
                               Segment((1.2, 1.2), (0, 1.2), "top"),
                               Segment((0, 1.2), (0, B), "left")] + edges, seeding=seeding)])


def ellipse_points(n=128):
    t = np.linspace(0.5 * np.pi, 0.0, n + 1)
    return np.stack([A * np.cos(t), B * np.sin(t)], 1)


def mesh(scene):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return tessellate(scene)


def test_ellipse_is_exact():
    e = Ellipse((1.0, 2.0), 2.0, 1.0, rotation=0.3, tag="e")
    assert e.length == pytest.approx(9.688448220547675, rel=1e-10)    # 4 a E(e^2 = 3/4)
    t = np.linspace(0, 1, 50)
    p = e.points(t)
    assert np.allclose(e.distance(p), 0, atol=1e-12)
    # points on the normal through a curve point, at a distance inside the evolute
    c, s = math.cos(0.3), math.sin(0.3)
    u = 2 * np.pi * t
    d1 = np.stack([-2 * np.sin(u), np.cos(u)], 1) @ np.array([[c, s], [-s, c]])
    nrm = np.stack([d1[:, 1], -d1[:, 0]], 1) / np.hypot(*d1.T)[:, None]
    assert np.allclose(e.distance(p + 0.2 * nrm), 0.2, atol=1e-10)
    scene = Scene([Region("disc", [e], seeding=RandomSeeding(h=0.2))])
    assert scene.area(0) == pytest.approx(math.pi * 2.0, rel=1e-12)
    r = Refinement(None, 0.01, 0.5, curve=e)
    assert r.distance(np.array([[1.0, 2.0]]))[0] == pytest.approx(1.0, rel=1e-10)


def test_spline_interpolates_its_points_and_closes():
    ang = np.linspace(0, 2 * np.pi, 13)
    pts = np.stack([np.cos(ang), np.sin(ang)], 1)
    pts[-1] = pts[0]
    sp = Spline(pts, "s")
    assert np.allclose(sp.distance(pts), 0, atol=1e-12)
    assert sp.length == pytest.approx(2 * math.pi, rel=2e-4)
    scene = Scene([Region("disc", [sp], seeding=Conforming(h=0.1))])
    assert scene.area(0) == pytest.approx(math.pi, rel=1e-3)
    t = mesh(scene)
    k = t.faces_with_tag("s")
    assert len(k) == len(np.unique(t.face_cell[k]))          # one chord per boundary cell
    assert t.area.sum() == pytest.approx(scene.area(0), rel=5e-3)


def test_conforming_ellipse_has_one_chord_per_boundary_cell():
    e = Ellipse((0, 0), A, B, 0.0, math.pi / 2, 0.0, "hole")
    t = mesh(quarter([e], Conforming(h=0.025)))
    k = t.faces_with_tag("hole")
    assert len(k) == len(np.unique(t.face_cell[k]))
    assert np.all(t.face_distance[k] < 0.6 * 0.025)
    # the chords end on the curve, at most the sagitta of a chord h long away from it
    assert t.stats["max_sagitta"] < 0.025 ** 2 / (8 * B ** 2 / A) * 1.2


@pytest.mark.parametrize("form", ["polyline", "segments"])
def test_conforming_keeps_its_row_along_short_chords(form):
    """The ellipse as 128 chords (0.005 - 0.012 long) at h = 0.025: one row seed per
    spacing, every boundary cell about h/2 deep."""
    p = ellipse_points()
    edges = [Polyline(p, "hole")] if form == "polyline" else \
        [Segment(p[k], p[k + 1], "hole") for k in range(len(p) - 1)]
    scene = quarter(edges, Conforming(h=0.025))
    t = mesh(scene)
    k = t.faces_with_tag("hole")
    cells = np.unique(t.face_cell[k])
    assert np.all(t.face_distance[k] < 0.6 * 0.025)
    length = np.sum(np.hypot(*np.diff(p, axis=0).T))
    assert abs(len(cells) - length / 0.025) <= 2
    if form == "segments":
        assert len(_chains(scene, 0)) == 5                 # four sides and the curve


def test_a_polyline_and_its_segments_give_the_same_particles():
    p = ellipse_points()
    a = mesh(quarter([Polyline(p, "hole")], Conforming(h=0.025)))
    b = mesh(quarter([Segment(p[k], p[k + 1], "hole") for k in range(len(p) - 1)],
                     Conforming(h=0.025)))
    assert np.array_equal(a.seeds, b.seeds)


def test_chains_break_at_corners():
    assert CHAIN_TURN < math.pi / 4
    sq = Scene([Region("s", polygon([(0, 0), (1, 0), (1, 1), (0, 1)], "x"),
                       seeding=Conforming(h=0.1))])
    assert _chains(sq, 0) == [[0], [1], [2], [3]]


def scene_dict(edge, seeding):
    return {"mode": "plane_stress", "materials": {"m": {"E": 1e9, "nu": 0.3}},
            "regions": [{"name": "q", "material": "m", "seeding": seeding, "boundary": [
                {"type": "segment", "start": [A, 0], "end": [1.2, 0], "tag": "bottom"},
                {"type": "segment", "start": [1.2, 0], "end": [1.2, 1.2], "tag": "right"},
                {"type": "segment", "start": [1.2, 1.2], "end": [0, 1.2], "tag": "top"},
                {"type": "segment", "start": [0, 1.2], "end": [0, B], "tag": "left"}, edge]}],
            "bcs": [{"tag": "bottom", "type": "roller"}, {"tag": "left", "type": "roller"},
                    {"tag": "top", "type": "traction", "t": [0, 1e6]}]}


def test_polyline_ellipse_and_spline_edges_in_scene_files():
    out = {}
    p = ellipse_points()
    for name, edge in [
            ("ellipse", {"type": "ellipse", "center": [0, 0], "a": A, "b": B,
                         "start_deg": 90, "end_deg": 0, "tag": "hole"}),
            ("polyline", {"type": "polyline", "points": p.tolist(), "tag": "hole"}),
            ("spline", {"type": "spline", "points": p[::8].tolist(), "tag": "hole"})]:
        r = run_scene(scene_dict(edge, {"type": "random", "h": 0.05}), write=False)
        out[name] = stress_at(r, np.array([[1e-9, B + 1e-9]]))[0, 0]
    # the same curve three ways (the spline through every 8th point is within 1e-4 of it):
    # sigma_xx at the flank (0, B), about -1.5 x the load
    assert -1.7e6 < out["ellipse"] < -1.3e6
    assert out["polyline"] == pytest.approx(out["ellipse"], rel=1e-2)
    assert out["spline"] == pytest.approx(out["ellipse"], rel=1e-2)


@pytest.mark.parametrize("edge, needle", [
    ({"type": "ellipse", "center": [0, 0], "a": 0, "b": B, "tag": "h"},
     r"regions\[0\]\.boundary\[4\]\.a = 0: must be > 0"),
    ({"type": "polyline", "points": [[A, 0]], "tag": "h"},
     r"regions\[0\]\.boundary\[4\]\.points = \[\[0\.4, 0\]\]: must be a list of at least 2"),
    ({"type": "polyline", "points": [[0, B], [0, B], [A, 0]], "tag": "h"},
     r"regions\[0\]\.boundary\[4\]\.points: polyline points 0 and 1 coincide"),
    ({"type": "spline", "points": [[0, B], [A, 0]], "tag": "h"},
     r"regions\[0\]\.boundary\[4\]\.points = .*: must be a list of at least 3"),
    ({"type": "ellipse", "center": [0, 0], "a": A, "b": B, "radius": 1, "tag": "h"},
     r"regions\[0\]\.boundary\[4\]\.radius: unknown key"),
])
def test_bad_edges_name_the_key(edge, needle):
    with pytest.raises(SceneError, match=needle):
        run_scene(scene_dict(edge, {"type": "random", "h": 0.05}), write=False)


def test_conforming_polyline_ellipse_matches_the_exact_ellipse():
    """The quarter plate with an elliptical hole a = 2, b = 1 (tension across the major
    axis), h = 0.025 on the hole: the 128-point polyline (re-chorded at its row's bisectors)
    keeps its row and gives sigma_yy at the tip within 0.5 % of the exact ellipse edge."""
    a, b, L = 2.0, 1.0, 6.0

    def run(edge):
        d = {"mode": "plane_stress", "materials": {"m": {"E": 1e9, "nu": 0.3}},
             "size_field": {"h_far": 0.3, "refinements": [{"edge": "hole", "h": 0.025,
                                                             "rate": 0.25}]},
             "regions": [{"name": "q", "material": "m", "seeding": {"type": "conforming"},
                          "boundary": [
                              {"type": "segment", "start": [a, 0], "end": [L, 0], "tag": "bottom"},
                              {"type": "segment", "start": [L, 0], "end": [L, L], "tag": "right"},
                              {"type": "segment", "start": [L, L], "end": [0, L], "tag": "top"},
                              {"type": "segment", "start": [0, L], "end": [0, b], "tag": "left"},
                              edge]}],
             "bcs": [{"tag": "bottom", "type": "roller"}, {"tag": "left", "type": "roller"},
                     {"tag": "top", "type": "traction", "t": [0, 1e6]}]}
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            r = run_scene(d, write=False)
        m = r.problem.model
        hole = r.problem.faces("hole")
        depth = np.einsum("ij,ij->i", m.face_c[hole] - m.x[m.face_cell[hole]], m.face_n[hole])
        return stress_at(r, np.array([[a + 1e-9, 1e-9]]))[0, 1], depth.max()
    t = np.linspace(0.5 * np.pi, 0.0, 129)
    exact, _ = run({"type": "ellipse", "center": [0, 0], "a": a, "b": b, "start_deg": 90,
                    "end_deg": 0, "tag": "hole"})
    poly, depth = run({"type": "polyline", "tag": "hole",
                       "points": np.stack([a * np.cos(t), b * np.sin(t)], 1).tolist()})
    assert depth < 0.6 * 0.025
    assert abs(poly / exact - 1) < 5e-3

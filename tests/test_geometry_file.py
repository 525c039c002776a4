"""Geometry from gmsh files (issue 22, item 7): ``geometry = "part.msh"`` read with meshio.
The fixture is written here with meshio itself (no gmsh): a plate of two materials, the left
one with a circular hole; the run matches the same boundary written by hand as polylines."""

import math
import sys

import meshio
import numpy as np
import pytest
import shapely

from dem_static import SceneError, run_scene
from dem_static.scene.spec import dump_toml

HOLE = [(0.5 + 0.2 * math.cos(t), 0.5 + 0.2 * math.sin(t))
        for t in np.linspace(0, 2 * np.pi, 33)[:-1]]


def triangles(poly):
    """Triangles (3, 2 points each) of a shapely polygon, the boundary points refined."""
    poly = shapely.segmentize(poly, 0.1)
    tri = shapely.constrained_delaunay_triangles(poly)
    return [np.asarray(t.exterior.coords)[:3] for t in tri.geoms]


def write_msh(path):
    """Surfaces "left" (with the hole) and "right", curves "outer", "load" (x = 2), "hole"
    and "fixed" (x = 0), as gmsh 2.2 (meshio)."""
    left = shapely.Polygon([(0, 0), (1, 0), (1, 1), (0, 1)], [HOLE])
    right = shapely.box(1, 0, 2, 1)
    pts, index = [], {}

    def node(p):
        key = (round(p[0], 12), round(p[1], 12))
        if key not in index:
            index[key] = len(pts)
            pts.append([p[0], p[1], 0.0])
        return index[key]
    tris, tags = [], []
    for tag, poly in ((1, left), (2, right)):
        for t in triangles(poly):
            tris.append([node(p) for p in t])
            tags.append(tag)
    # boundary lines of the physical curves
    lines, ltags = [], []
    for tag, ring in ((3, shapely.segmentize(shapely.LineString([(0, 1), (0, 0)]), 0.1)),
                      (4, shapely.segmentize(shapely.LineString([(2, 0), (2, 1)]), 0.1)),
                      (5, shapely.segmentize(shapely.LinearRing(HOLE), 0.1)),
                      (6, shapely.segmentize(shapely.LineString([(0, 0), (1, 0), (2, 0)]),
                                             0.1)),
                      (6, shapely.segmentize(shapely.LineString([(2, 1), (1, 1), (0, 1)]),
                                             0.1))):
        c = np.asarray(ring.coords)
        for a, b in zip(c[:-1], c[1:]):
            lines.append([node(a), node(b)])
            ltags.append(tag)
    mesh = meshio.Mesh(
        np.array(pts), [("line", np.array(lines)), ("triangle", np.array(tris))],
        cell_data={"gmsh:physical": [np.array(ltags), np.array(tags)],
                   "gmsh:geometrical": [np.array(ltags), np.array(tags)]},
        field_data={"left": np.array([1, 2]), "right": np.array([2, 2]),
                    "fixed": np.array([3, 1]), "load": np.array([4, 1]),
                    "hole": np.array([5, 1]), "outer": np.array([6, 1])})
    meshio.write(path, mesh, file_format="gmsh22", binary=False)


def scene(seeding=None):
    seeding = seeding or {"type": "random", "h": 0.05, "seed": 1}
    return {"mode": "plane_stress",
            "materials": {"steel": {"E": 2e11, "nu": 0.3}, "alu": {"E": 7e10, "nu": 0.33}},
            "regions": [{"name": "left", "material": "steel", "seeding": seeding},
                        {"name": "right", "material": "alu", "seeding": seeding}],
            "bcs": [{"tag": "fixed", "type": "prescribe", "u": [0, 0]},
                    {"tag": "load", "type": "traction", "t": [1e7, 0]}]}


@pytest.fixture
def msh(tmp_path):
    path = tmp_path / "plate.msh"
    write_msh(path)
    return path


def test_the_mesh_file_gives_the_regions_and_tags(msh, tmp_path):
    from dem_static.scene.geometry_file import read_geometry
    shapes = read_geometry(str(msh), "<dict>")
    assert set(shapes) == {"left", "right"}
    edges, holes = shapes["left"]
    assert len(holes) == 1 and holes[0][0].tag == "hole" and len(holes[0]) == 1
    tags = sorted({e.tag for e in edges if e.tag})
    assert tags == ["fixed", "outer"]
    assert [e.tag for e in shapes["right"][0]].count(None) == 1     # the interface x = 1
    # through a scene file, the path relative to it
    path = tmp_path / "plate.toml"
    path.write_text(dump_toml(dict(scene(), geometry="plate.msh")))
    r = run_scene(path, write=False)
    assert r.summary["regions"]["left"] > 0 and r.summary["regions"]["right"] > 0
    area = 2.0 - 0.5 * 0.2 ** 2 * 32 * math.sin(2 * math.pi / 32)
    assert r.volume.sum() == pytest.approx(area, rel=1e-12)


def test_the_same_boundary_by_hand_gives_the_same_particles_and_displacements(msh):
    by_file = run_scene(dict(scene(), geometry=str(msh)), write=False)
    hand = scene()
    hole = np.r_[np.array(HOLE), np.array(HOLE[:1])]
    start = int(np.lexsort((hole[:-1, 1], hole[:-1, 0]))[0])
    hand["regions"][0]["boundary"] = [
        {"type": "segment", "start": [0, 0], "end": [1, 0], "tag": "outer"},
        {"type": "segment", "start": [1, 0], "end": [1, 1]},
        {"type": "segment", "start": [1, 1], "end": [0, 1], "tag": "outer"},
        {"type": "segment", "start": [0, 1], "end": [0, 0], "tag": "fixed"}]
    hand["regions"][0]["holes"] = [[{"type": "polyline", "tag": "hole",
                                     "points": np.r_[hole[start:-1], hole[:start + 1]]
                                     [::-1].tolist()}]]
    hand["regions"][1]["rectangle"] = [1, 0, 2, 1]
    hand["regions"][1]["tags"] = ["outer", "load", "outer", ""]
    by_hand = run_scene(hand, write=False)
    assert by_file.seeds.shape == by_hand.seeds.shape
    assert np.abs(by_file.seeds - by_hand.seeds).max() < 1e-10
    scale = np.abs(by_hand.u).max()
    assert np.abs(by_file.u - by_hand.u).max() < 1e-10 * scale


@pytest.mark.parametrize("change, needle", [
    (dict(geometry="nope.msh"), r"geometry = 'nope\.msh': no such file"),
    (dict(geometry="plate.txt"), r"geometry = 'plate\.txt': must be a gmsh \.msh file"),
    (dict(geometry="part.geo"), r"needs the gmsh Python package \(pip install gmsh\)"),
])
def test_bad_geometry_files(change, needle, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "part.geo").write_text("Point(1) = {0, 0, 0};\n")
    (tmp_path / "plate.txt").write_text("")
    monkeypatch.setitem(sys.modules, "gmsh", None)      # gmsh absent: import gmsh fails
    with pytest.raises(SceneError, match=needle):
        run_scene(dict(scene(), **change), write=False)


def write_geo(path):
    """The plate of :func:`write_msh` as a gmsh .geo (the hole the same 32-gon, every line
    meshed by gmsh at 0.1), physical groups of the same names."""
    corners = [(0, 0), (1, 0), (2, 0), (2, 1), (1, 1), (0, 1)]
    pts = corners + HOLE
    out = [f"Point({k + 1}) = {{{x!r}, {y!r}, 0, 0.1}};" for k, (x, y) in enumerate(pts)]
    lines = [(1, 2), (2, 3), (3, 4), (4, 5), (5, 6), (6, 1), (2, 5)]
    lines += [(7 + k, 7 + (k + 1) % 32) for k in range(32)]
    out += [f"Line({k + 1}) = {{{a}, {b}}};" for k, (a, b) in enumerate(lines)]
    hole = ", ".join(str(8 + k) for k in range(32))
    out += ["Curve Loop(1) = {1, 7, 5, 6};", f"Curve Loop(2) = {{{hole}}};",
            "Curve Loop(3) = {2, 3, 4, -7};",
            "Plane Surface(1) = {1, 2};", "Plane Surface(2) = {3};",
            'Physical Surface("left", 1) = {1};', 'Physical Surface("right", 2) = {2};',
            'Physical Curve("fixed", 3) = {6};', 'Physical Curve("load", 4) = {3};',
            f'Physical Curve("hole", 5) = {{{hole}}};',
            'Physical Curve("outer", 6) = {1, 2, 4, 5};']
    path.write_text("\n".join(out) + "\n")


def test_a_geo_file_meshed_by_gmsh_gives_the_same_run_as_the_msh(msh, tmp_path):
    """gmsh's own triangles of the .geo give the same shapes as the .msh written with
    meshio: the same particles and displacements (skipped without the gmsh package)."""
    pytest.importorskip("gmsh")
    geo = tmp_path / "plate.geo"
    write_geo(geo)
    by_geo = run_scene(dict(scene(), geometry=str(geo)), write=False)
    by_msh = run_scene(dict(scene(), geometry=str(msh)), write=False)
    assert by_geo.seeds.shape == by_msh.seeds.shape
    assert np.abs(by_geo.seeds - by_msh.seeds).max() < 1e-10
    scale = np.abs(by_msh.u).max()
    assert np.abs(by_geo.u - by_msh.u).max() < 1e-10 * scale


def test_regions_must_match_the_surfaces(msh):
    s = scene()
    s["regions"][1]["name"] = "middle"
    with pytest.raises(SceneError, match=r"regions\[1\]\.name = 'middle': no physical "
                                         r"surface of that name"):
        run_scene(dict(s, geometry=str(msh)), write=False)
    s = scene()
    del s["regions"][1]
    with pytest.raises(SceneError, match=r"no \[\[regions\]\] entry for the physical surface "
                                         r"right"):
        run_scene(dict(s, geometry=str(msh)), write=False)
    s = scene()
    s["regions"][0]["rectangle"] = [0, 0, 1, 1]
    with pytest.raises(SceneError, match=r"regions\[0\]\.rectangle: unknown key"):
        run_scene(dict(s, geometry=str(msh)), write=False)

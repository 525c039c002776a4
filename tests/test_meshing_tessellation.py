"""Properties every conforming tessellation must have (issue 2, section 4)."""

import math

import numpy as np
import pytest

from meshing import (Arc, Lattice, Layered, RandomSeeding, Region, Scene, Segment, SizeField,
                     Refinement, Tessellation, perpendicularity, polygon, rectangle, tessellate)
from meshing.tessellation import polygon_areas


def l_shape():
    return polygon([(0, 0), (2, 0), (2, 1), (1, 1), (1, 2), (0, 2)],
                   ["b", "r1", "t1", "r2", "t2", "l"])


def quarter_annulus(ri=1.0, ro=2.0):
    return [Segment((ri, 0), (ro, 0), "bottom"), Arc((0, 0), ro, 0, math.pi / 2, "outer"),
            Segment((0, ro), (0, ri), "left"), Arc((0, 0), ri, math.pi / 2, 0, "inner")]


POLYGON_SCENES = {
    "square-lattice": lambda: Scene([Region("a", rectangle(0, 0, 2, 1),
                                            seeding=Lattice("square", h=0.1))]),
    "hex-lattice": lambda: Scene([Region("a", rectangle(0, 0, 2, 1),
                                         seeding=Lattice("hex", h=0.1))]),
    "random-lloyd-L": lambda: Scene([Region("a", l_shape(),
                                            seeding=RandomSeeding(h=0.08, lloyd=5, seed=3))]),
    "graded-random": lambda: Scene([Region("a", rectangle(0, 0, 1, 1), seeding=RandomSeeding(
        h=SizeField(0.1, [Refinement((0.0, 0.0), 0.01, 0.3)]), lloyd=5))]),
    "two-regions": lambda: Scene([
        Region("left", rectangle(0, 0, 1, 1, ("b", None, "t", "l")),
               seeding=Lattice("square", h=0.1)),
        Region("right", rectangle(1, 0, 2, 1, ("b", "r", "t", None)),
               seeding=RandomSeeding(h=0.1, lloyd=5))]),
    "layered-beam": lambda: Scene([Region("beam", rectangle(0, 0, 4, 0.5),
                                          seeding=Layered(5, h=0.1, sides=(0, 2)))]),
}


def check_common(tess: Tessellation, scene: Scene, area_rtol: float):
    n = tess.n_cells
    # areas: cells positive, sum equal to the domain area
    assert np.all(tess.area > 0)
    assert abs(tess.area.sum() - scene.area()) <= area_rtol * scene.area()
    # every link face perpendicular to its line of centres, and on the bisector
    assert perpendicularity(tess).max() < 1e-9
    xi, xj = tess.seeds[tess.link_cells[:, 0]], tess.seeds[tess.link_cells[:, 1]]
    off = np.einsum("ij,ij->i", tess.link_centroid - 0.5 * (xi + xj), xj - xi)
    assert np.max(np.abs(off) / np.hypot(*(xj - xi).T) ** 2) < 1e-9
    # no link shorter than the tolerance
    D = np.hypot(*(xj - xi).T)
    assert np.all(tess.link_length > 1e-6 * D)
    # every seed inside its own cell
    import shapely
    polys = [shapely.Polygon(tess.cell_polygon(i)) for i in range(n)]
    assert np.all(shapely.contains_xy(np.array(polys), tess.seeds[:, 0], tess.seeds[:, 1]))
    # face lengths of each cell add up to its perimeter
    per = np.array([shapely.length(p) for p in polys])
    faces = (np.bincount(tess.link_cells[:, 0], tess.link_length, n)
             + np.bincount(tess.link_cells[:, 1], tess.link_length, n)
             + np.bincount(tess.face_cell, tess.face_length, n))
    # (up to the faces dropped for being shorter than 1e-6 of the spacing)
    assert np.all(np.abs(faces - per) <= 1e-9 * per + 4e-6 * np.sqrt(tess.area))
    # free faces: outward normal, seed on the inner side, on the boundary exactly once
    assert np.all(tess.face_distance > 0)
    assert np.allclose(np.hypot(*tess.face_normal.T), 1.0)
    return polys


@pytest.mark.parametrize("name", list(POLYGON_SCENES))
def test_polygon_domains(name):
    scene = POLYGON_SCENES[name]()
    tess = tessellate(scene)
    check_common(tess, scene, 1e-12)
    # the union of free faces of each tag covers that boundary exactly once
    boundary = {}
    for se in scene.edges:
        if not se.is_interface:
            boundary[se.tag] = boundary.get(se.tag, 0.0) + se.curve.length
    for tag, length in boundary.items():
        got = tess.face_length[tess.faces_with_tag(tag)].sum()
        assert got == pytest.approx(length, rel=1e-12), tag
    for se in scene.edges:
        if se.is_interface:
            got = tess.link_length[tess.links_with_tag(se.tag)].sum()
            assert got == pytest.approx(se.curve.length, rel=1e-12)


def test_free_faces_cover_boundary_without_overlap():
    scene = POLYGON_SCENES["random-lloyd-L"]()
    tess = tessellate(scene)
    for tag in ("b", "r1", "t1", "r2", "t2", "l"):
        ends = tess.face_ends[tess.faces_with_tag(tag)]
        d = ends[:, 1] - ends[:, 0]
        u = d / np.hypot(*d.T)[:, None]
        assert np.allclose(np.abs(u), np.abs(u[0]))      # all on one straight edge
        s = np.sort((ends - ends[0, 0]) @ u[0], axis=1)
        s = s[np.argsort(s[:, 0])]
        assert np.allclose(s[1:, 0], s[:-1, 1], atol=1e-12)   # contiguous: no gap, no overlap


def test_arcs_within_chord_tolerance():
    tol = 1e-5
    scene = Scene([Region("ann", quarter_annulus(), seeding=RandomSeeding(h=0.05, lloyd=3))])
    tess = tessellate(scene, chord_tol=tol)
    # inscribed chords lose at most (2/3) sagitta x length on each arc
    bound = (2 / 3) * tol * (scene.regions[0].edges[1].length + scene.regions[0].edges[3].length)
    check_common(tess, scene, area_rtol=bound / scene.area())
    assert tess.area.sum() <= scene.area()
    assert tess.stats["chord_tol"] == tol
    # every free-face end point on an arc lies on its circle
    for tag, r in (("outer", 2.0), ("inner", 1.0)):
        ends = tess.face_ends[tess.faces_with_tag(tag)].reshape(-1, 2)
        assert np.allclose(np.hypot(*ends.T), r, atol=1e-12)


def test_layered_annulus_faces_are_feet_of_perpendiculars():
    """Uniform layered seeds: every outer face centroid is the foot of its seed's normal."""
    scene = Scene([Region("ann", quarter_annulus(), seeding=Layered(4, h=0.1))])
    tess = tessellate(scene, chord_tol=1.0)    # chords at the column bisectors only
    check_common(tess, scene, area_rtol=1e-2)
    for tag in ("outer", "inner"):
        k = tess.faces_with_tag(tag)
        d = tess.face_centroid[k] - tess.seeds[tess.face_cell[k]]
        tangential = d - np.einsum("ij,ij->i", d, tess.face_normal[k])[:, None] * tess.face_normal[k]
        assert np.abs(tangential).max() < 1e-12
    assert tess.n_cells == 4 * round((math.pi / 2 * 1.5) / 0.1)


def test_deterministic():
    a = tessellate(POLYGON_SCENES["graded-random"]())
    b = tessellate(POLYGON_SCENES["graded-random"]())
    for name in ("seeds", "cell_vertices", "link_cells", "link_ends", "face_ends"):
        assert np.array_equal(getattr(a, name), getattr(b, name))


def test_rng_seed_changes_the_mesh():
    mk = lambda s: Scene([Region("a", rectangle(0, 0, 1, 1),
                                 seeding=RandomSeeding(h=0.1, lloyd=2, seed=s))])
    assert not np.array_equal(tessellate(mk(1)).seeds, tessellate(mk(2)).seeds)


def test_near_cocircular_seeds_drop_tiny_faces():
    """A square lattice jittered by 1e-9 of the spacing: no spurious near-zero links."""
    h = 0.1
    rng = np.random.default_rng(0)

    class Jittered(Lattice):
        def generate(self, scene, ri, rp, size, _rng):
            x = super().generate(scene, ri, rp, size, _rng)
            return x + rng.uniform(-1, 1, x.shape) * 1e-9 * h

    scene = Scene([Region("a", rectangle(0, 0, 1, 1), seeding=Jittered("square", h=h))])
    tess = tessellate(scene)
    check_common(tess, scene, 1e-12)
    # only the lattice's axis neighbours remain linked: 2 * 10 * 9 links
    assert tess.n_links == 180
    assert tess.stats["dropped_links"] > 0


def test_save_load_roundtrip(tmp_path):
    tess = tessellate(POLYGON_SCENES["two-regions"]())
    path = tmp_path / "t.npz"
    tess.save(path)
    back = Tessellation.load(path)
    for name in ("seeds", "region", "cell_offsets", "cell_vertices", "link_cells", "face_tag"):
        assert np.array_equal(getattr(tess, name), getattr(back, name))
    assert back.tags == tess.tags and back.region_names == tess.region_names


def test_axisymmetric_measures():
    tess = tessellate(POLYGON_SCENES["square-lattice"]())
    # integral of r over [0,2]x[0,1] is 2; over the boundary x = 2 it is 2 * 1
    assert tess.cell_r_area.sum() == pytest.approx(2.0, rel=1e-12)
    assert tess.face_r_length[tess.faces_with_tag("right")].sum() == pytest.approx(2.0)
    assert np.allclose(polygon_areas(tess.cell_offsets, tess.cell_vertices), tess.area)


def test_interface_links_are_mirror_pairs():
    scene = POLYGON_SCENES["two-regions"]()
    tess = tessellate(scene)
    k = tess.links_with_tag("left|right")
    assert len(k) == 10
    i, j = tess.link_cells[k].T
    assert set(tess.region[i]) | set(tess.region[j]) == {0, 1}
    # mirror images across x = 1
    xi, xj = tess.seeds[i], tess.seeds[j]
    assert np.allclose(xi[:, 0] + xj[:, 0], 2.0) and np.allclose(xi[:, 1], xj[:, 1])

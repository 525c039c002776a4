"""Scene validation: every bad geometry gives a clear error naming the problem."""

import math

import numpy as np
import pytest

from meshing import (Arc, GeometryError, Lattice, Layered, RandomSeeding, Region, Scene,
                     Segment, polygon, rectangle, tessellate)
from dem_static.gallery import girkmann as G


def region(edges, name="a"):
    return Region(name, edges, seeding=Lattice(h=0.1))


def test_open_boundary():
    edges = [Segment((0, 0), (1, 0), "a"), Segment((1, 0), (1, 1), "b"),
             Segment((1, 1), (0, 1.1), "c"), Segment((0, 1), (0, 0), "d")]
    with pytest.raises(GeometryError, match="open"):
        Scene([region(edges)])


def test_self_intersecting_boundary():
    with pytest.raises(GeometryError, match="self-intersecting"):
        Scene([region(polygon([(0, 0), (1, 1), (1, 0), (0, 1)], "x"))])


def test_zero_area_region():
    with pytest.raises(GeometryError, match="zero"):
        Scene([region(polygon([(0, 0), (1, 0), (2, 0)], "x"))])


def test_overlapping_regions():
    with pytest.raises(GeometryError, match="overlap"):
        Scene([region(rectangle(0, 0, 1, 1), "a"), region(rectangle(0.5, 0, 1.5, 1), "b")])


def test_partial_overlap_of_edges_is_a_gap_error():
    # b's left edge covers only half of a's right edge
    with pytest.raises(GeometryError, match="partial overlap"):
        Scene([region(rectangle(0, 0, 1, 1), "a"), region(rectangle(1, 0, 2, 0.5), "b")])


def test_hole_between_regions():
    ring = [region(rectangle(0, 0, 3, 1), "s"), region(rectangle(0, 2, 3, 3), "n"),
            region(rectangle(0, 1, 1, 2), "w"), region(rectangle(2, 1, 3, 2), "e")]
    with pytest.raises(GeometryError):
        Scene(ring)


def test_untagged_outer_edge():
    with pytest.raises(GeometryError, match="no tag"):
        Scene([region(rectangle(0, 0, 1, 1, ("b", None, "t", "l")))])


@pytest.mark.parametrize("tag", ["", "a|b", 3])
def test_bad_tags(tag):
    with pytest.raises(GeometryError, match="tag"):
        region(rectangle(0, 0, 1, 1, ("b", tag, "t", "l")))


@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_non_finite_coordinates(bad):
    with pytest.raises(GeometryError, match="non-finite"):
        Segment((0, bad), (1, 0), "a")
    with pytest.raises(GeometryError, match="non-finite"):
        Arc((0, 0), bad, 0, 1, "a")


def test_duplicate_region_names():
    with pytest.raises(GeometryError, match="duplicate"):
        Scene([region(rectangle(0, 0, 1, 1), "a"), region(rectangle(1, 0, 2, 1), "a")])


def test_region_without_seeding_and_spacing():
    scene = Scene([Region("a", rectangle(0, 0, 1, 1))])
    with pytest.raises(GeometryError, match="no seeding"):
        tessellate(scene)
    scene = Scene([Region("a", rectangle(0, 0, 1, 1), seeding=RandomSeeding())])
    with pytest.raises(GeometryError, match="spacing"):
        tessellate(scene)


def test_bad_seeding_parameters():
    with pytest.raises(ValueError, match="layers"):
        Layered(0)
    with pytest.raises(ValueError, match="kind"):
        Lattice("triangle")
    with pytest.raises(ValueError, match="spacing"):
        Lattice(h=-1.0)
    scene = Scene([Region("a", polygon([(0, 0), (1, 0), (0, 1)], "x"), seeding=Layered(3))])
    with pytest.raises(GeometryError, match="4 edges"):
        tessellate(scene, size=0.1)


def test_exact_area_with_arcs():
    scene = G.mesh_scene(layers=3, junction_size=0.02, size=0.02, shell_rate=0.15, ring="random")
    # shell: a spherical-layer sector in the plane: (alpha/2)(Ro^2 - Ri^2)
    a_shell = 0.5 * G.ALPHA * (G.RO ** 2 - G.RI ** 2)
    r0, z1 = G.R0, G.Z1
    tri = 0.5 * abs((G.P_OUT[0] - r0) * (G.P_IN[1] - z1))
    a_ring = G.A_RING * G.B_RING - tri
    assert scene.area(0) == pytest.approx(a_shell, rel=1e-12)
    assert scene.area(1) == pytest.approx(a_ring, rel=1e-12)


@pytest.mark.parametrize("layers,junction,far", [(12, 0.005, 0.05), (3, 0.02, 0.02)])
def test_girkmann_domain(layers, junction, far):
    scene = G.mesh_scene(layers=layers, junction_size=junction, size=far, shell_rate=0.15, ring="random")
    tess = tessellate(scene)
    assert tess.region_names == ("shell", "ring")
    # inscribed chords lose at most (2/3) sagitta per unit arc length
    arcs = sum(e.length for e in scene.regions[0].edges if isinstance(e, Arc))
    assert 0 < tess.stats["max_sagitta"]
    assert 0 <= scene.area() - tess.area.sum() <= (2 / 3) * tess.stats["max_sagitta"] * arcs
    # the interface lies exactly on the cut line phi = alpha
    k = tess.links_with_tag("shell|ring")
    ends = tess.link_ends[k].reshape(-1, 2)
    cut_n = np.array([math.cos(G.ALPHA), -math.sin(G.ALPHA)])
    assert np.abs((ends - np.asarray(G.P_IN)) @ cut_n).max() < 1e-12
    assert tess.link_length[k].sum() == pytest.approx(G.H, rel=1e-12)
    # shell-ring links are mirror pairs, one per shell layer
    assert len(k) == layers
    i, j = tess.link_cells[k].T
    assert np.all(tess.region[i] != tess.region[j])
    # the axis faces are on r = 0
    ax = tess.faces_with_tag("axis")
    assert len(ax) == layers
    assert np.abs(tess.face_ends[ax][..., 0]).max() == 0.0
    assert tess.face_length[ax].sum() == pytest.approx(G.H, rel=1e-12)
    # shell cells: layers x columns
    n_shell = np.count_nonzero(tess.region == 0)
    assert n_shell % layers == 0
    from meshing import perpendicularity
    assert perpendicularity(tess).max() < 1e-9


def test_half_circles_between_one_pair_of_points_are_different_arcs():
    upper = Arc((0.0, 0.0), 1.0, 0.0, math.pi)
    lower = Arc((0.0, 0.0), 1.0, 0.0, -math.pi)
    assert not upper.same_curve(lower, 1e-9)
    assert upper.same_curve(upper.reversed(), 1e-9)

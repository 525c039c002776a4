"""Junctions of many regions (issue 22, item 2): a T-junction, a 2 x 2 patchwork, a fan of six
regions round one point and a broken interface line, in every seeding; each passes the
affine patch test (tractions sigma.n, one material, the consistent law) to round-off."""

import warnings

import numpy as np
import pytest

from dem_static import run_scene
from meshing import Conforming, Lattice, RandomSeeding, Region, Scene, polygon, rectangle, tessellate
from meshing.junctions import interior_junctions

from test_holes import patch_stress

SEEDINGS = {"square": lambda k: Lattice("square", h=0.1), "hex": lambda k: Lattice("hex", h=0.1),
            "random": lambda k: RandomSeeding(h=0.1, seed=k),
            "conforming": lambda k: Conforming(h=0.1, seed=k)}


def t_junction(sd):
    """[0, 1]^2 beside [1, 2] x [0, 0.5] and [1, 2] x [0.5, 1]: they meet at (1, 0.5)."""
    return [Region("a", polygon([(0, 0), (1, 0), (1, 0.5), (1, 1), (0, 1)],
                                ["b", None, None, "t", "l"]), seeding=sd(0)),
            Region("b", rectangle(1, 0, 2, 0.5, ("b", "r", None, None)), seeding=sd(1)),
            Region("c", rectangle(1, 0.5, 2, 1, (None, "r", "t", None)), seeding=sd(2))]


def patchwork(sd):
    """Four unit squares meeting at (1, 1)."""
    out = []
    for k, (x, y) in enumerate([(0, 0), (1, 0), (0, 1), (1, 1)]):
        tags = ("b" if y == 0 else None, "r" if x == 1 else None, "t" if y == 1 else None,
                "l" if x == 0 else None)
        out.append(Region(f"r{k}", rectangle(x, y, x + 1, y + 1, tags), seeding=sd(k)))
    return out


def fan(sd, n=6, radius=1.0):
    """``n`` triangles of a regular polygon about its centre (0, 0)."""
    ang = 2 * np.pi * np.arange(n) / n + 0.3
    p = radius * np.stack([np.cos(ang), np.sin(ang)], 1)
    return [Region(f"s{k}", polygon([(0.0, 0.0), p[k], p[(k + 1) % n]], [None, "o", None]),
                   seeding=sd(k)) for k in range(n)]


def broken(sd):
    """Two regions sharing an interface with a bend at (1, 0.6)."""
    return [Region("l", polygon([(0, 0), (0.8, 0), (1, 0.6), (0.9, 1.2), (0, 1.2)],
                                ["b", None, None, "t", "l"]), seeding=sd(0)),
            Region("r", polygon([(0.8, 0), (2, 0), (2, 1.2), (0.9, 1.2), (1, 0.6)],
                                ["b", "r", "t", None, None]), seeding=sd(1))]


def boundary_fan(sd):
    """Three regions meeting at (1, 0) on the bottom edge, at 45 and 135 degrees."""
    return [Region("a", polygon([(0, 0), (1, 0), (0, 1)], ["b", None, "l"]), seeding=sd(1)),
            Region("b", polygon([(1, 0), (2, 1), (1, 1), (0, 1)], [None, "t", "t", None]),
                   seeding=sd(2)),
            Region("c", polygon([(1, 0), (2, 0), (2, 1)], ["b", "r", None]), seeding=sd(3))]


SCENES = {"T": t_junction, "2x2": patchwork, "fan6": fan, "broken": broken,
          "boundary-fan": boundary_fan}


@pytest.mark.parametrize("seeding", list(SEEDINGS))
@pytest.mark.parametrize("name", list(SCENES))
def test_junction_passes_the_affine_patch_test(name, seeding):
    regions = SCENES[name](SEEDINGS[seeding])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        t = tessellate(Scene(regions))
    assert t.stats["max_perpendicularity_defect"] < 1e-9
    area = sum(Scene(regions).area(k) for k in range(len(regions)))
    assert t.area.sum() == pytest.approx(area, rel=1e-12)
    m, sigma, st, s, U = patch_stress(t, "plane_stress", np.array([[3e-3, 1e-3],
                                                                     [-5e-4, -2e-3]]))
    assert np.abs(s.u - U).max() < 1e-10 * np.abs(U).max()
    scale = np.abs(sigma).max()
    for k, (a, b) in enumerate([(0, 0), (1, 1), (0, 1)]):
        assert np.abs(st[:, k] - sigma[a, b]).max() < 1e-9 * scale


def test_junctions_found_are_the_interior_meeting_points():
    assert [tuple(J) for J, _ in interior_junctions(Scene(t_junction(SEEDINGS["square"])))] \
        == [(1.0, 0.5)]
    assert [tuple(J) for J, _ in interior_junctions(Scene(patchwork(SEEDINGS["square"])))] \
        == [(1.0, 1.0)]
    (J, ang), = interior_junctions(Scene(fan(SEEDINGS["square"])))
    assert np.allclose(J, 0) and len(ang) == 6
    # a straight interface between two regions is no junction
    two = [Region("a", rectangle(0, 0, 1, 1, ("b", None, "t", "l")), Lattice(h=0.1)),
           Region("b", rectangle(1, 0, 2, 1, ("b", "r", "t", None)), Lattice(h=0.1))]
    assert interior_junctions(Scene(two)) == []


def test_axisymmetric_patchwork_through_a_scene_file():
    regions = []
    for k, (x, y) in enumerate([(1, 0), (2, 0), (1, 1), (2, 1)]):
        regions.append({"name": f"r{k}", "material": "m", "rectangle": [x, y, x + 1, y + 1],
                        "tags": ["bottom" if y == 0 else "", "right" if x == 2 else "",
                                 "top" if y == 1 else "", "left" if x == 1 else ""],
                        "seeding": {"type": "random", "h": 0.1, "seed": k}})
    r = run_scene({"mode": "axisymmetric", "materials": {"m": {"E": 1e9, "nu": 0.3}},
                   "regions": regions,
                   "bcs": [{"tag": "bottom", "type": "roller"},
                           {"tag": "top", "type": "traction", "t": [0.0, 1e6]}]}, write=False)
    # uniform axial stress: szz = 1e6 everywhere, the other components zero
    s = r.stress
    assert np.abs(s[:, 1] - 1e6).max() < 1e-6 * 1e6
    assert np.abs(s[:, [0, 2, 3]]).max() < 1e-6 * 1e6

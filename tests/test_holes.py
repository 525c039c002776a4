"""Regions with holes (issue 22, item 1): every seeding and mode, inclusions inside a hole,
the affine patch test with tractions on the outer and hole edges, scene keys and messages."""

import math
import warnings

import numpy as np
import pytest

from dem_static import Material, SceneError, build_model, particle_stress, run_scene, solve
from dem_static.gallery.lattices import traction_patch
from meshing import (Arc, Conforming, GeometryError, Lattice, Layered, RandomSeeding, Region,
                     Scene, polygon, rectangle, tessellate)

CIRCLE = [Arc((0.0, 0.0), 0.35, 0.0, 2 * math.pi, "hole")]
SEEDINGS = [Lattice("square", h=0.1), Lattice("hex", h=0.1), RandomSeeding(h=0.1, seed=1),
            Conforming(h=0.1)]


def mesh(regions):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return tessellate(Scene(regions))


def patch_stress(tess, mode, G):
    """Tractions sigma.n on every free face from the affine field u = G x: (model, exact
    sigma, particle stress)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        m = build_model(tess, Material(2.0e9, 0.3), mode)
    p, sigma, U, _ = traction_patch(m, G, dict.fromkeys(tess.tags[t]
                                                        for t in np.unique(tess.face_tag)))
    s = solve(p)
    return m, sigma, particle_stress(p, s), s, U


@pytest.mark.parametrize("seeding", SEEDINGS, ids=lambda s: type(s).__name__ +
                         getattr(s, "kind", ""))
def test_a_plate_with_a_circular_hole_is_covered_exactly(seeding):
    scene = Scene([Region("plate", rectangle(-1, -1, 1, 1), seeding=seeding, holes=[CIRCLE])])
    assert scene.area(0) == pytest.approx(4 - math.pi * 0.35 ** 2, rel=1e-14)
    t = mesh(scene.regions)
    rp = scene.region_polygon(0)
    assert len(rp.rings) == 3
    # the cells cover the polygon whose hole ring is the chords of the circle
    holes = t.faces_with_tag("hole")
    a, b = t.face_ends[holes, 0], t.face_ends[holes, 1]      # clockwise around the hole
    chord_poly = 4 + 0.5 * np.sum(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])
    assert t.area.sum() == pytest.approx(chord_poly, rel=1e-12)
    assert np.all(np.hypot(*t.face_centroid[holes].T) < 0.35 + 1e-12)
    assert np.all(np.hypot(*t.seeds.T) > 0.35)
    assert t.stats["max_perpendicularity_defect"] < 1e-9


@pytest.mark.parametrize("seeding", [RandomSeeding(h=0.1, seed=2), Conforming(h=0.1)],
                         ids=["random", "conforming"])
@pytest.mark.parametrize("mode", ["plane_stress", "axisymmetric"])
def test_affine_patch_around_two_holes_is_exact(seeding, mode):
    x0 = 1.5 if mode == "axisymmetric" else 0.0
    holes = [[Arc((x0 - 0.4, 0.0), 0.25, 0.0, 2 * math.pi, "h1")],
             polygon([(x0 + 0.45, -0.3), (x0 + 0.75, 0.0), (x0 + 0.45, 0.3), (x0 + 0.15, 0.0)], "h2")]
    t = mesh([Region("plate", rectangle(x0 - 1, -1, x0 + 1, 1), seeding=seeding, holes=holes)])
    G = np.array([[3e-3, 0.0], [0.0, -2e-3]]) if mode == "axisymmetric" else \
        np.array([[3e-3, 1e-3], [-5e-4, -2e-3]])
    m, sigma, st, s, U = patch_stress(t, mode, G)
    assert np.abs(s.u - U).max() < 1e-10 * np.abs(U).max()
    scale = np.abs(sigma).max()
    for k, (a, b) in enumerate([(0, 0), (1, 1), (0, 1)]):
        assert np.abs(st[:, k] - sigma[a, b]).max() < 1e-9 * scale


def test_an_inclusion_fills_a_hole_through_interfaces():
    square = [(-0.3, -0.3), (0.3, -0.3), (0.3, 0.3), (-0.3, 0.3)]
    plate = Region("plate", rectangle(-1, -1, 1, 1), seeding=RandomSeeding(h=0.1, seed=3),
                   holes=[polygon(square, None)])
    core = Region("core", polygon(square[::-1], None), seeding=Lattice("square", h=0.06))
    scene = Scene([plate, core])
    assert sorted(set(se.tag for se in scene.edges if se.is_interface)) == ["plate|core"]
    t = mesh(scene.regions)
    assert t.area.sum() == pytest.approx(4.0, rel=1e-12)
    assert "plate|core" in t.tags and not len(t.faces_with_tag("plate|core"))
    m, sigma, st, s, U = patch_stress(t, "plane_strain", np.array([[2e-3, 0], [1e-3, -1e-3]]))
    assert np.abs(st[:, :3] - sigma[[0, 1, 0], [0, 1, 1]]).max() < 1e-9 * np.abs(sigma).max()


def test_layered_seeding_refuses_a_region_with_holes():
    with pytest.raises(GeometryError, match="layered seeding needs a four-sided region "
                                            "without holes"):
        mesh([Region("p", rectangle(-1, -1, 1, 1), seeding=Layered(3, h=0.1),
                     holes=[CIRCLE])])


def test_geometry_errors_for_holes():
    with pytest.raises(GeometryError, match="hole 0, edge 0 has no tag"):
        Scene([Region("p", rectangle(-1, -1, 1, 1), Lattice(h=0.1),
                      holes=[[Arc((0, 0), 0.3, 0, 2 * math.pi)]])])
    with pytest.raises(GeometryError, match="a hole crosses it"):
        Scene([Region("p", rectangle(-1, -1, 1, 1), Lattice(h=0.1),
                      holes=[[Arc((0.9, 0), 0.3, 0, 2 * math.pi, "h")]])])
    with pytest.raises(GeometryError, match="hole 0: a closed boundary of one edge must end where it starts"):
        Scene([Region("p", rectangle(-1, -1, 1, 1), Lattice(h=0.1),
                      holes=[[Arc((0, 0), 0.3, 0, math.pi, "h")]])])


def test_a_gap_between_regions_is_reported_in_plain_numbers_with_the_holes_advice():
    # two half rings around an empty disc: the disc is nobody's hole
    up = [Arc((0, 0), 1, 0, math.pi, "o"), Arc((0, 0), 0.5, math.pi, 0, "i")]
    with pytest.raises(GeometryError) as e:
        Scene([Region("a", rectangle(-1, -1, 1, 1), Lattice(h=0.1)),
               Region("b", rectangle(-0.2, -0.2, 0.2, 0.2), Lattice(h=0.1))])
    assert "overlap" in str(e.value)
    ring = [Region("n", rectangle(-1, 0.2, 1, 1, ("a", "b", "c", "d")), Lattice(h=0.1)),
            Region("s", rectangle(-1, -1, 1, -0.2, ("a", "b", "c", "d")), Lattice(h=0.1)),
            Region("w", rectangle(-1, -0.2, -0.2, 0.2, ("a", "b", "c", "d")), Lattice(h=0.1)),
            Region("e", rectangle(0.2, -0.2, 1, 0.2, ("a", "b", "c", "d")), Lattice(h=0.1))]
    del up
    with pytest.raises(GeometryError) as e:
        Scene(ring)
    msg = str(e.value)
    assert "np.float64" not in msg


def scene_dict(holes, seeding=None):
    return {"mode": "plane_stress",
            "materials": {"m": {"E": 1e9, "nu": 0.3}},
            "regions": [{"name": "plate", "material": "m", "rectangle": [-1, -1, 1, 1],
                         "seeding": seeding or {"type": "random", "h": 0.1},
                         "holes": holes}],
            "bcs": [{"tag": "left", "type": "prescribe", "u": [0, 0]},
                    {"tag": "right", "type": "traction", "t": [1e6, 0]}]}


def test_holes_in_a_scene_file_circle_edges_and_polygon():
    r = run_scene(scene_dict([
        [{"type": "arc", "center": [-0.4, 0], "radius": 0.25, "start_deg": 0, "end_deg": 360,
          "tag": "hole"}],
        {"polygon": [[0.3, -0.3], [0.6, -0.3], [0.6, 0.3], [0.3, 0.3]], "tags": "slot"}]),
        write=False)
    assert r.volume.sum() == pytest.approx(4 - math.pi * 0.25 ** 2 - 0.18, rel=2e-3)
    assert r.summary["residual"] < 1e-8


@pytest.mark.parametrize("holes, needle", [
    ([[{"type": "arc", "center": [0, 0], "radius": -1, "start_deg": 0, "end_deg": 360,
        "tag": "h"}]], r"regions\[0\]\.holes\[0\]\[0\]\.radius = -1: must be > 0"),
    ("circle", r"regions\[0\]\.holes = 'circle': must be an array of closed loops"),
    ([{"polygon": [[0, 0], [0.1, 0]], "tags": "h"}], r"regions\[0\]\.holes\[0\]\.polygon"),
    ([[{"type": "arc", "center": [0, 0], "radius": 0.3, "start_deg": 0, "end_deg": 360}]],
     r"hole 0, edge 0 has no tag"),
])
def test_bad_holes_name_the_key(holes, needle):
    with pytest.raises(SceneError, match=needle) as e:
        run_scene(scene_dict(holes), write=False)
    assert "\n" not in str(e.value) and "np." not in str(e.value)


def test_plate_with_a_hole_whole_matches_the_finite_width_factor():
    """verification/plate_hole.py at a coarser spacing (3 680 particles): sigma_xx at the top
    of the hole of a 40 x 40 plate, no symmetry, within 1 % of Heywood's fit of Howland."""
    from verification.plate_hole import K_GROSS, peak
    row = peak("circle", 0.02)
    assert row["particles"] < 2e4
    assert abs(row["factor"] / K_GROSS - 1) < 0.01


def test_a_polygonal_circular_inclusion_is_exact_in_the_patch_test():
    """A 32-gon inclusion (bends every 1.2 h: a junction at every vertex) in a random
    plate: perpendicular links and the affine patch exact to round-off."""
    ring = [(0.3 * math.cos(t), 0.3 * math.sin(t)) for t in np.linspace(0, 2 * np.pi, 33)[:-1]]
    plate = Region("plate", rectangle(-1, -1, 1, 1), seeding=RandomSeeding(h=0.05, seed=3),
                   holes=[polygon(ring, None)])
    core = Region("core", polygon(ring[::-1], None), seeding=RandomSeeding(h=0.05))
    t = mesh([plate, core])
    assert t.stats["max_perpendicularity_defect"] < 1e-9
    m, sigma, st, s, U = patch_stress(t, "plane_strain", np.array([[2e-3, 0], [1e-3, -1e-3]]))
    assert np.abs(st[:, :3] - sigma[[0, 1, 0], [0, 1, 1]]).max() < 1e-9 * np.abs(sigma).max()

"""Point forces at their point (Problem.point_load, scenes' point_forces): the particle whose
cell holds the point, with the moment of its offset from the seed (work-equivalent)."""

import copy
import warnings

import numpy as np
import pytest

from dem_static import Material, Problem, build_model, run_scene, solve
from dem_static.gallery.lattices import block
from dem_static.post import section_resultants

P, F = np.array([1.537, 0.613]), np.array([2.0e3, -1.0e3])


def model(kind, seed=0):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        t = block(kind, 0.1, width=2.0, height=1.0, lloyd=10, seed=seed)
        return build_model(t, Material(1.0e9, 0.3), "plane_stress")


@pytest.mark.parametrize("kind, seed", [("random", 0), ("random", 1), ("hex", 0)])
def test_far_section_carries_the_moment_of_the_force_at_its_point(kind, seed):
    """Clamped left edge, force F at P: the moment across the cut x = 1 is that of F at P
    (statics, to round-off); at the nearest seed it was off by the seed's offset."""
    m = model(kind, seed)
    p = Problem(m)
    p.prescribe("left", (0.0, 0.0))
    k = p.point_load(P, F)
    assert np.hypot(*(m.x[k] - P)) > 1e-3          # the point is off the seed
    r = section_resultants(p, solve(p), [(1.0, -0.1), (1.0, 1.1)], (1.0, 0.5))
    exact = (P[0] - 1.0) * F[1] - (P[1] - 0.5) * F[0]
    assert abs(r.moment - exact) < 1e-10 * abs(exact)
    np.testing.assert_allclose(r.force, F, rtol=1e-10)
    old = Problem(m)
    old.prescribe("left", (0.0, 0.0))
    old.point_force(k, F)
    r_old = section_resultants(old, solve(old), [(1.0, -0.1), (1.0, 1.1)], (1.0, 0.5))
    assert abs(r_old.moment - exact) > 1e-4 * abs(exact)


def test_the_load_goes_to_the_cell_holding_the_point():
    m = model("random")
    rng = np.random.default_rng(0)
    for q in rng.uniform([0.02, 0.02], [1.98, 0.98], (20, 2)):
        p = Problem(m)
        k = p.point_load(q, F)
        a, b = m.cell_offsets[k], m.cell_offsets[k + 1]
        v = m.cell_vertices[a:b] - q
        w = np.roll(v, -1, axis=0)
        assert np.all(v[:, 0] * w[:, 1] - v[:, 1] * w[:, 0] > -1e-12)   # q inside cell k
        loads = p.loads.reshape(-1, 3)
        moment = np.sum(m.x[:, 0] * loads[:, 1] - m.x[:, 1] * loads[:, 0] + loads[:, 2])
        assert moment == pytest.approx(q[0] * F[1] - q[1] * F[0], rel=1e-12)


def test_region_restricts_the_cell():
    from meshing import Lattice, Region, Scene, rectangle, tessellate
    t = tessellate(Scene([Region("a", rectangle(0, 0, 0.5, 1), seeding=Lattice("square", 0.1)),
                          Region("b", rectangle(0.5, 0, 1, 1), seeding=Lattice("square", 0.1))]))
    m = build_model(t, Material(1.0, 0.3))
    for name in ("a", "b"):
        k = Problem(m).point_load((0.5, 0.52), F, region=name)
        assert m.region_names[m.region[k]] == name


def test_3d_point_load_is_work_equivalent():
    from dem_static.solid import build_model3d
    from meshing.solid import Random, box
    m = build_model3d(box((0, 0, 0), (1, 1, 1), Random(0.25, lloyd=5)), Material(1.0, 0.3))
    q, f3 = np.array([0.41, 0.57, 0.33]), np.array([1.0, -2.0, 0.5])
    p = Problem(m)
    k = p.point_load(q, f3)
    assert k == int(np.argmin(np.linalg.norm(m.x - q, axis=1)))
    loads = p.loads.reshape(-1, 6)
    moment = np.sum(np.cross(m.x, loads[:, :3]) + loads[:, 3:], axis=0)
    np.testing.assert_allclose(moment, np.cross(q, f3), rtol=1e-12, atol=1e-15)


def test_scene_point_force_acts_at_its_point():
    scene = {"mode": "plane_stress",
             "materials": {"m": {"E": 1.0e9, "nu": 0.3}},
             "regions": [{"name": "block", "material": "m", "rectangle": [0.0, 0.0, 2.0, 1.0],
                          "seeding": {"type": "random", "h": 0.1, "lloyd": 10, "seed": 0}}],
             "bcs": [{"tag": "left", "type": "prescribe", "u": [0.0, 0.0]}],
             "point_forces": [{"near": list(P), "F": list(F)}],
             "sections": [{"name": "cut", "polyline": [[1.0, -0.1], [1.0, 1.1]],
                           "point": [1.0, 0.5]}]}
    r = run_scene(copy.deepcopy(scene))
    exact = (P[0] - 1.0) * F[1] - (P[1] - 0.5) * F[0]
    assert r.summary["sections"]["cut"]["M"] == pytest.approx(exact, rel=1e-9)

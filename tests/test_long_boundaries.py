"""Boundaries of many points (issue 22, item 7): a polygon and polylines of 2 x 10^4 points
validate and mesh (timings: verification/bench_boundary.py, not tested here)."""

import numpy as np

from dem_static.scene.parse import validate_scene
from meshing import tessellate
from verification.bench_boundary import scene


def mesh(n, kind, seeding="random"):
    spec = validate_scene(scene(n, kind, seeding), check_outputs=False)
    return spec, tessellate(spec.scene, spec.size)


def test_a_polygon_and_polylines_through_the_same_points_give_the_same_cells():
    a_spec, a = mesh(20_000, "polygon")
    b_spec, b = mesh(20_000, "polyline")
    assert len(a_spec.scene.edges) == 20_000 and len(b_spec.scene.edges) == 2
    assert np.array_equal(a.seeds, b.seeds)
    assert a.area.sum() == b.area.sum()
    ring = np.hypot(*a_spec.scene.region_polygon(0).xy.T)
    assert np.allclose(ring, 1.0) and len(ring) == 20_000


def test_conforming_row_along_a_long_polyline():
    _, t = mesh(20_000, "polyline", "conforming")
    k = t.faces_with_tag("rim")
    assert np.all(t.face_distance[k] < 0.6 * 0.05)
    assert abs(len(np.unique(t.face_cell[k])) - 2 * np.pi / 0.05) <= 2

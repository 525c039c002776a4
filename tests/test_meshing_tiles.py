"""Tiled Delaunay path of clipped_voronoi: identical to one global triangulation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from meshing import (Lattice, RandomSeeding, Region, Scene, SizeField, Refinement, polygon,
                     rectangle, tessellate)
from meshing import _tiles
from meshing.tessellation import polygon_areas
from meshing.voronoi import clipped_voronoi
from dem_static.gallery import girkmann as G


def _pair_order(cells):
    lo, hi = cells.min(1), cells.max(1)
    return np.lexsort((hi, lo)), lo, hi


def assert_same_cells(a, b, scale):
    """Region cells a, b equal up to round-off (vertex lists, links as pairs, faces)."""
    tol = 1e-13 * scale
    np.testing.assert_array_equal(np.diff(a.offsets), np.diff(b.offsets))
    assert np.abs(a.vertices - b.vertices).max() <= tol
    oa, la, ha = _pair_order(a.link_cells)
    ob, lb, hb = _pair_order(b.link_cells)
    np.testing.assert_array_equal(la[oa], lb[ob])
    np.testing.assert_array_equal(ha[oa], hb[ob])
    assert np.abs(a.link_length[oa] - b.link_length[ob]).max() <= tol
    assert np.abs(a.link_centroid[oa] - b.link_centroid[ob]).max() <= tol
    fa = np.lexsort((a.face_ends.mean(1)[:, 0], a.face_piece, a.face_cell))
    fb = np.lexsort((b.face_ends.mean(1)[:, 0], b.face_piece, b.face_cell))
    np.testing.assert_array_equal(a.face_cell[fa], b.face_cell[fb])
    np.testing.assert_array_equal(a.face_piece[fa], b.face_piece[fb])
    assert np.abs(a.face_ends[fa] - b.face_ends[fb]).max() <= tol
    assert (a.dropped_links, a.dropped_faces) == (b.dropped_links, b.dropped_faces)


def _region_inputs(scene):
    """(seeds, region polygon) of every region, as tessellate gives them to clipped_voronoi."""
    import meshing.conform as C
    calls = []
    orig = C.clipped_voronoi

    def spy(x, rp, face_tol=1e-6, faces=True):
        calls.append((np.array(x), rp))
        return orig(x, rp, face_tol, faces)

    C.clipped_voronoi = spy
    try:
        tessellate(scene)
    finally:
        C.clipped_voronoi = orig
    return calls


def _compare(seeds, rp, tile_seeds=None):
    scale = float(np.ptp(rp.xy, axis=0).max())
    one = clipped_voronoi(seeds, rp, tile_seeds=10 ** 9)
    tiled = clipped_voronoi(seeds, rp, tile_seeds=tile_seeds or _tiles.TILE_SEEDS)
    assert one.stats["tiles"] == 1 and tiled.stats["tiles"] > 1
    assert_same_cells(one, tiled, scale)
    # shoelace about each seed (absolute coordinates ~20 m would cost 1e-12 in round-off)
    local = tiled.vertices - np.repeat(seeds, np.diff(tiled.offsets), axis=0)
    area = polygon_areas(tiled.offsets, local)
    assert np.all(area > 0)
    assert area.sum() == pytest.approx(rp.polygon.area, rel=1e-12)
    return one, tiled


@pytest.mark.parametrize("kind", ["random", "hex", "square"])
def test_tiled_equals_untiled_rectangle(kind):
    h = math.sqrt(2.0 / 20000)
    seeding = RandomSeeding(h=h, lloyd=0) if kind == "random" else Lattice(kind, h=h)
    (x, rp), = _region_inputs(Scene([Region("block", rectangle(0, 0, 2, 1), seeding=seeding)]))
    assert len(x) >= 20000
    _compare(x, rp)


def test_tiled_lattice_cells_exact():
    # square lattice: every interior cell an exact h x h square, tiled or not
    (x, rp), = _region_inputs(Scene([Region("block", rectangle(0, 0, 1, 1),
                                            seeding=Lattice("square", h=1 / 150))]))
    _, tiled = _compare(x, rp)
    area = polygon_areas(tiled.offsets, tiled.vertices)
    assert np.abs(area / (1 / 150) ** 2 - 1).max() < 1e-10    # shoelace round-off


def test_tiled_equals_untiled_small_tiles_graded_concave():
    # many small tiles, a graded spacing (halo retries) and a non-convex region
    f = SizeField(0.015, (Refinement((0.5, 0.5), 0.001, 0.2),))
    pts = [(0, 0), (1, 0), (1, 0.5), (0.5, 0.5), (0.5, 1), (0, 1)]
    (x, rp), = _region_inputs(Scene([Region("L", polygon(pts, "side"),
                                            seeding=RandomSeeding(h=f, lloyd=0))]))
    assert len(x) > 3000
    _compare(x, rp, tile_seeds=200)


def test_tiled_equals_untiled_girkmann():
    # shell (layered, cocircular layers, a concave inner arc) and ring, both tiled
    calls = _region_inputs(G.mesh_scene(layers=6, junction_size=0.01, size=0.01, shell_rate=0.15, ring="random"))
    assert [rp.name for _, rp in calls] == ["shell", "ring"]
    for x, rp in calls:
        _compare(x, rp, tile_seeds=1000)


def test_tessellate_tiled_equals_untiled(monkeypatch):
    scene = G.mesh_scene(layers=6, junction_size=0.01, size=0.01, shell_rate=0.15, ring="random")
    tiled = tessellate(scene)
    monkeypatch.setattr(_tiles, "TILE_SEEDS", 10 ** 9)
    one = tessellate(G.mesh_scene(layers=6, junction_size=0.01, size=0.01, shell_rate=0.15, ring="random"))
    np.testing.assert_allclose(tiled.seeds, one.seeds, rtol=0, atol=1e-12)
    # areas by the shoelace in absolute coordinates (~20 m): round-off ~1e-16 x 20^2
    np.testing.assert_allclose(tiled.area, one.area, rtol=0, atol=2e-13)
    assert tiled.n_links == one.n_links and tiled.n_faces == one.n_faces
    assert tiled.area.sum() == pytest.approx(scene.area(), rel=1e-6)
    assert tiled.stats["max_perpendicularity_defect"] < 1e-9


def test_tiled_deterministic():
    (x, rp), = _region_inputs(Scene([Region("block", rectangle(0, 0, 2, 1),
                                            seeding=RandomSeeding(h=0.012, lloyd=0))]))
    a = clipped_voronoi(x, rp, tile_seeds=500)
    b = clipped_voronoi(x, rp, tile_seeds=500)
    for name in ("offsets", "vertices", "link_cells", "link_ends", "face_cell", "face_ends"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))


def test_tiles_cover_every_seed_once():
    rng = np.random.default_rng(1)
    x = rng.random((50000, 2)) * [3.0, 0.2]
    t = _tiles.make_tiles(x, _cKDTree(x), 1000)
    assert np.array_equal(np.sort(t.order), np.arange(len(x)))
    assert np.diff(t.start).max() <= 1000
    assert np.all(t.h > 0)


def _cKDTree(x):
    from scipy.spatial import cKDTree
    return cKDTree(x)


def test_tiny_halo_retries_equal_untiled(monkeypatch):
    # a halo far too small: most stars fail, cells reach around the reflex corner (split by
    # the boundary: retried, not an error), every retry round and the global last round run
    monkeypatch.setattr(_tiles, "HALO", 0.3)
    pts = [(0, 0), (1, 0), (1, 0.5), (0.5, 0.5), (0.5, 1), (0, 1)]
    (x, rp), = _region_inputs(Scene([Region("L", polygon(pts, "side"),
                                            seeding=RandomSeeding(h=0.02, lloyd=0))]))
    _, tiled = _compare(x, rp, tile_seeds=40)
    assert len(tiled.stats["rounds"]) == 4

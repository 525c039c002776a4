"""Delaunay engines (Triangle, Qhull): the same cells, links and faces up to round-off."""

from __future__ import annotations

import math

import numpy as np
import pytest

from meshing import (Lattice, RandomSeeding, Refinement, Region, Scene, SizeField, polygon,
                     rectangle, tessellate)
from meshing import _tiles
from meshing.voronoi import clipped_voronoi
from dem_static.gallery import girkmann as G

from test_meshing_tiles import _region_inputs, assert_same_cells

pytestmark = pytest.mark.skipif(_tiles._triangle is None, reason="triangle not installed")


def _both(monkeypatch, fn):
    out = {}
    for e in ("qhull", "triangle"):
        monkeypatch.setattr(_tiles, "ENGINE", e)
        assert _tiles.engine() == e
        out[e] = fn()
    return out["qhull"], out["triangle"]


SCENES = {
    "random": lambda: Scene([Region("b", rectangle(0, 0, 2, 1),
                                    seeding=RandomSeeding(h=math.sqrt(2 / 8000), lloyd=0))]),
    "hex": lambda: Scene([Region("b", rectangle(0, 0, 2, 1),
                                 seeding=Lattice("hex", h=math.sqrt(2 / 8000)))]),
    "square": lambda: Scene([Region("b", rectangle(0, 0, 1, 1),
                                    seeding=Lattice("square", h=1 / 90))]),
    "graded L": lambda: Scene([Region("L", polygon([(0, 0), (1, 0), (1, 0.5), (0.5, 0.5),
                                                    (0.5, 1), (0, 1)], "side"),
                                      seeding=RandomSeeding(h=SizeField(
                                          0.03, (Refinement((0.5, 0.5), 0.002, 0.2),)),
                                          lloyd=0))]),
}


@pytest.mark.parametrize("name", sorted(SCENES))
@pytest.mark.parametrize("tile_seeds", [None, 10 ** 9, 700])
def test_engines_same_region_cells(monkeypatch, name, tile_seeds):
    (x, rp), = _region_inputs(SCENES[name]())
    q, t = _both(monkeypatch, lambda: clipped_voronoi(x, rp, tile_seeds=tile_seeds))
    assert_same_cells(q, t, float(np.ptp(rp.xy, axis=0).max()))


def test_engines_same_tessellation_girkmann(monkeypatch):
    # layered shell (cocircular layers), random ring with Lloyd: seeds, areas, links
    q, t = _both(monkeypatch, lambda: tessellate(G.mesh_scene(layers=6, junction_size=0.01, size=0.01, shell_rate=0.15, ring="random")))
    np.testing.assert_allclose(q.seeds, t.seeds, rtol=0, atol=1e-12)
    np.testing.assert_allclose(q.area, t.area, rtol=0, atol=2e-13)
    assert q.n_links == t.n_links and q.n_faces == t.n_faces
    oq = np.lexsort(q.link_cells.T[::-1])
    ot = np.lexsort(t.link_cells.T[::-1])
    np.testing.assert_array_equal(q.link_cells[oq], t.link_cells[ot])
    np.testing.assert_allclose(q.link_length[oq], t.link_length[ot], rtol=0, atol=1e-12)


def test_triangle_tiled_equals_global(monkeypatch):
    monkeypatch.setattr(_tiles, "ENGINE", "triangle")
    (x, rp), = _region_inputs(SCENES["graded L"]())
    one = clipped_voronoi(x, rp, tile_seeds=10 ** 9)
    tiled = clipped_voronoi(x, rp, tile_seeds=200)
    assert tiled.stats["tiles"] > 1
    assert_same_cells(one, tiled, 1.0)


def test_duplicate_seeds_rejected_by_both(monkeypatch):
    from meshing import GeometryError
    (x, rp), = _region_inputs(SCENES["hex"]())
    x = np.concatenate([x, x[:1]])
    for e in ("qhull", "triangle"):
        monkeypatch.setattr(_tiles, "ENGINE", e)
        with pytest.raises(GeometryError, match="duplicate"):
            clipped_voronoi(x, rp)


def test_engine_choice(monkeypatch):
    monkeypatch.setattr(_tiles, "ENGINE", "auto")
    assert _tiles.engine() == "triangle"
    monkeypatch.setattr(_tiles, "ENGINE", "nope")
    with pytest.raises(ValueError):
        _tiles.engine()
    monkeypatch.setattr(_tiles, "ENGINE", "triangle")
    monkeypatch.setattr(_tiles, "_triangle", None)
    with pytest.raises(ImportError):
        _tiles.engine()
    monkeypatch.setattr(_tiles, "ENGINE", "auto")
    assert _tiles.engine() == "qhull"

"""The numpy fast paths of the meshing against the generic constructions they replace:
row gathers, duplicate-vertex removal, free faces (point-segment test against GEOS's
dwithin query) and the cells clipped in numpy (against their GEOS round trip)."""

from __future__ import annotations

import numpy as np
import pytest
import shapely

from meshing import ragged as R
from meshing import voronoi as V
from dem_static.gallery import girkmann as G

from test_meshing_tiles import _region_inputs


def test_rows_and_set_rows_are_fancy_indexing():
    rng = np.random.default_rng(0)
    a = rng.standard_normal((50, 2, 2))
    idx = rng.integers(-50, 50, 80)
    mask = rng.random(50) < 0.4
    assert np.array_equal(R.rows(a, idx), a[idx])
    assert np.array_equal(R.rows(a, mask), a[mask])
    assert np.array_equal(R.rows(a[:, 0, 0], idx), a[idx, 0, 0])
    out, ref = np.zeros_like(a), np.zeros_like(a)
    dst = rng.permutation(50)[:20]
    R.set_rows(out, dst, a[:20])
    ref[dst] = a[:20]
    assert np.array_equal(out, ref)


def _drop_duplicates_reference(offsets, verts, eps):
    """The whole-array form: next-vertex differences, counts per polygon by bincount."""
    dv = np.abs(R.next_values(offsets, verts) - verts)
    dup = np.hypot(dv[:, 0], dv[:, 1]) <= eps
    cell = R.owner(offsets)
    n = len(offsets) - 1
    left = np.diff(offsets) - np.bincount(cell, dup, minlength=n)
    keep = ~(dup & (left >= 3)[cell])
    return np.r_[0, np.cumsum(np.bincount(cell[keep], minlength=n))], verts[keep]


def test_drop_duplicate_vertices_matches_the_whole_array_form():
    rng = np.random.default_rng(1)
    counts = rng.integers(0, 9, 300)                  # empty, short and long polygons
    offsets = np.r_[0, np.cumsum(counts)]
    verts = rng.random((offsets[-1], 2))
    # duplicates: a vertex repeated (also the wrap-around of a polygon), within eps
    rep = rng.random(len(verts)) < 0.3
    verts[1:][rep[1:]] = verts[:-1][rep[1:]] + 1e-14
    for k in np.flatnonzero(counts >= 2)[::3]:
        verts[offsets[k + 1] - 1] = verts[offsets[k]]
    got = R.drop_duplicate_vertices(offsets, verts, 1e-12)
    ref = _drop_duplicates_reference(offsets, verts, 1e-12)
    assert np.array_equal(got[0], ref[0]) and np.array_equal(got[1], ref[1])
    assert len(got[1]) < len(verts)


@pytest.fixture(scope="module")
def girkmann_regions():
    return _region_inputs(G.mesh_scene(layers=4, junction_size=0.015, size=0.015,
                                       shell_rate=0.15, ring="random", ring_lloyd=0))


def test_free_faces_match_the_geos_distance_query(girkmann_regions):
    for x, rp in girkmann_regions:
        cells = V.clipped_voronoi(x, rp)
        scale = float(np.ptp(rp.xy, axis=0).max())
        b = np.unique(cells.face_cell)
        off = np.r_[0, np.cumsum(np.diff(cells.offsets)[b])]
        xy = cells.vertices[R.take(cells.offsets, b)]
        mid = 0.5 * (xy + R.next_values(off, xy))
        got = V._on_piece(rp, off, xy, mid, 1e-9 * scale)
        tree = shapely.STRtree(shapely.linestrings(np.stack([rp.piece_start, rp.piece_end], 1)))
        q_e, q_p = tree.query(shapely.points(mid), predicate="dwithin", distance=1e-9 * scale)
        ref = np.full(len(mid), -1)
        ref[q_e] = q_p
        assert (got >= 0).sum() > 100
        assert np.array_equal(got, ref)


def test_cells_clipped_in_numpy_equal_their_geos_round_trip(girkmann_regions):
    for x, rp in girkmann_regions:
        scale = float(np.ptp(rp.xy, axis=0).max())
        # the unclipped stars of the boundary cells, cut in numpy by the single piece
        st = V._T.stars(x, V._T.frame_points(rp.xy), rp.polygon, np.zeros(len(x), bool),
                        1e-12 * scale, None, np.arange(len(x)), V._T.HALO, None, False)
        b = np.flatnonzero(st.boundary)
        off = np.r_[0, np.cumsum(np.diff(st.offsets)[b])]
        xy = st.verts[R.take(st.offsets, b)]
        fast, f_off, f_xy = V._clip_single_piece(off, xy, rp, scale)
        assert len(fast) > 50
        poly = shapely.orient_polygons(shapely.polygons(shapely.linearrings(
            f_xy, indices=np.repeat(np.arange(len(fast)), np.diff(f_off)))), exterior_cw=False)
        coords, idx = shapely.get_coordinates(shapely.get_exterior_ring(poly),
                                              return_index=True)
        last = np.r_[idx[1:] != idx[:-1], True]
        ccw = R.areas(f_off, f_xy) > 0
        keep = ccw[idx[~last]]
        assert ccw.mean() > 0.99
        assert np.array_equal(coords[~last][keep], f_xy[ccw[R.owner(f_off)]])

"""3D boxes from the Delaunay tetrahedra (meshing/solid/dual.py) against the Voronoi path."""

import numpy as np
import pytest

from meshing.solid import BCC, Cubic, MeshError, Random, box, dual
from meshing.solid.box import lloyd_step, voronoi_box

LO, HI = np.zeros(3), np.array([1.0, 1.5, 2.0])


def _seeds(kind):
    if kind == "random":
        return LO + (HI - LO) * np.random.default_rng(3).random((300, 3))
    if kind == "lloyd":
        return Random(0.25, lloyd=3, seed=1).generate(LO, HI)
    return {"cubic": Cubic(0.25), "bcc": BCC(0.3)}[kind].generate(LO, HI)


@pytest.fixture(params=["auto", "qhull"])
def delaunay_engine(request, monkeypatch):
    if request.param == "auto" and dual.engine() != "shull":
        pytest.skip("shull is not installed")
    monkeypatch.setattr(dual, "ENGINE", request.param)
    return request.param


def _by_key(*cols):
    return np.lexsort(cols[::-1])


@pytest.mark.parametrize("kind", ["cubic", "bcc"])
def test_cospherical_seeds_keep_the_voronoi_faces(kind, delaunay_engine):
    """Lattices have coincident circumcentres: the Delaunay engine hands them to Qhull's
    Voronoi (merged facets), so their cells are bit-identical to the reference."""
    x = _seeds(kind)
    a = voronoi_box(x, LO, HI, engine="voronoi")
    b = voronoi_box(x, LO, HI, engine="delaunay")
    assert b["engine"] == "voronoi"
    for k in ("link_i", "link_j", "link_area", "link_moment", "face_cell", "face_area",
              "poly_points", "volume", "centroid"):
        assert np.array_equal(a[k], b[k]), k


@pytest.mark.parametrize("kind", ["random", "lloyd"])
def test_delaunay_faces_equal_the_voronoi_faces(kind, delaunay_engine):
    x = _seeds(kind)
    a = voronoi_box(x, LO, HI, engine="voronoi")
    b = voronoi_box(x, LO, HI, engine="delaunay")
    assert b["engine"].startswith("delaunay")
    assert a["dropped_faces"] == b["dropped_faces"]
    ka, kb = _by_key(a["link_i"], a["link_j"]), _by_key(b["link_i"], b["link_j"])
    assert np.array_equal(a["link_i"][ka], b["link_i"][kb])
    assert np.array_equal(a["link_j"][ka], b["link_j"][kb])
    fa, fb = _by_key(a["face_cell"], a["face_plane"]), _by_key(b["face_cell"], b["face_plane"])
    assert np.array_equal(a["face_cell"][fa], b["face_cell"][fb])
    assert np.array_equal(a["face_plane"][fa], b["face_plane"][fb])
    h = (np.prod(HI - LO) / len(x)) ** (1 / 3)
    for name, k, s in (("link", ka, kb), ("face", fa, fb)):
        assert np.allclose(a[name + "_area"][k], b[name + "_area"][s], rtol=0, atol=1e-12 * h**2)
        assert np.allclose(a[name + "_centroid"][k], b[name + "_centroid"][s], rtol=0,
                           atol=1e-12 * h)
        assert np.allclose(a[name + "_moment"][k], b[name + "_moment"][s], rtol=0,
                           atol=1e-12 * h**4)
    # the same polygons: vertex counts per link and per face
    na, nb = np.diff(a["poly_offsets"]), np.diff(b["poly_offsets"])
    La, Lb = len(ka), len(kb)
    assert np.array_equal(na[:La][ka], nb[:Lb][kb])
    assert np.array_equal(na[La:][fa], nb[Lb:][fb])
    assert np.allclose(a["volume"], b["volume"], rtol=1e-12)
    assert np.allclose(a["centroid"], b["centroid"], rtol=0, atol=1e-12 * h)


@pytest.mark.parametrize("kind", ["random", "cubic", "lloyd"])
def test_lloyd_step_moments_equal_the_polyhedra(kind, delaunay_engine):
    x = _seeds(kind)
    ref = voronoi_box(x, LO, HI, engine="voronoi")
    cen, V = lloyd_step(x, LO, HI)
    h = (np.prod(HI - LO) / len(x)) ** (1 / 3)
    assert V.sum() == pytest.approx(np.prod(HI - LO), rel=1e-12)
    assert np.allclose(V, ref["volume"], rtol=1e-10)
    assert np.allclose(cen, ref["centroid"], rtol=0, atol=1e-10 * h)


def test_box_engines_give_the_same_tessellation():
    x = _seeds("lloyd")
    a, b = box(LO, HI, x, engine="voronoi"), box(LO, HI, x, engine="delaunay")
    assert (a.n_cells, a.n_links, a.n_faces) == (b.n_cells, b.n_links, b.n_faces)
    assert a.stats["engine"] == "voronoi" and b.stats["engine"].startswith("delaunay")
    assert np.allclose(np.sort(a.link_area), np.sort(b.link_area), rtol=1e-12)
    chk = b.check()
    assert chk["closure"] < 1e-12 and chk["volume"] < 1e-12


def test_unknown_engine_is_one_clear_error():
    with pytest.raises(MeshError, match="engine must be one of delaunay, voronoi, got 'x'"):
        voronoi_box(_seeds("random"), LO, HI, engine="x")

"""3D tessellations: boxes (Qhull with mirrors), extrusions and revolutions of 2D sections."""

import numpy as np
import pytest

from dem_static.gallery.lattices import block, square_lattice
from meshing.solid import BCC, Cubic, MeshError, Random, Tessellation3D, box, extrude, revolve


def _faces_are_bisectors(t):
    """Every link polygon lies in the perpendicular bisector plane of its two seeds."""
    owner = np.repeat(np.arange(t.n_links), np.diff(t.poly_offsets[:t.n_links + 1]))
    P = t.poly_points[:t.poly_offsets[t.n_links]]
    i, j = t.link_cells[owner, 0], t.link_cells[owner, 1]
    mid = 0.5 * (t.seeds[i] + t.seeds[j])
    return np.abs(np.einsum("ij,ij->i", P - mid, t.link_normal[owner])).max()


@pytest.mark.parametrize("seeding", [Cubic(0.25), BCC(0.25), Random(0.25, lloyd=5)])
def test_box_cells_fill_the_box_exactly(seeding):
    t = box((0, 0, 0), (1, 1.5, 2), seeding)
    assert t.volume.sum() == pytest.approx(3.0, rel=1e-12)
    chk = t.check()
    assert chk["closure"] < 1e-12 and chk["volume"] < 1e-12
    assert _faces_are_bisectors(t) < 1e-12
    assert set(np.unique(t.face_tag)) == set(range(6))
    # free faces lie on the box planes with h the distance from the seed
    axis = t.face_tag // 2
    wall = np.where(t.face_tag % 2 == 1, np.array([1, 1.5, 2])[axis], 0.0)
    k = np.arange(t.n_faces)
    assert np.allclose(t.face_centroid[k, axis], wall, atol=1e-12)
    assert np.allclose(t.face_distance, np.abs(wall - t.seeds[t.face_cell, axis]))
    # the box area is covered by the free faces of each plane
    areas = np.bincount(t.face_tag, t.face_area, 6)
    assert np.allclose(areas, [3.0, 3.0, 2.0, 2.0, 1.5, 1.5])


def test_cubic_box_is_a_lattice():
    t = box((0, 0, 0), (1, 1, 1), Cubic(0.25))
    assert (t.n_cells, t.n_links, t.n_faces) == (64, 144, 96)
    assert np.allclose(t.link_area, 0.0625) and np.allclose(t.link_distance, 0.25)
    # second moment of a square face of side a about its centroid: a^4/12 in-plane
    Q = t.link_moment[0]
    n = t.link_normal[0]
    assert np.allclose(Q @ n, 0) and np.trace(Q) == pytest.approx(2 * 0.25**4 / 12)


def test_extruded_square_lattice_equals_the_cubic_box():
    e = extrude(square_lattice(4, 4, 0.25), 1.0, 4)
    b = box((0, 0, 0), (1, 1, 1), Cubic(0.25))
    assert (e.n_cells, e.n_links, e.n_faces) == (b.n_cells, b.n_links, b.n_faces)
    assert np.allclose(np.sort(e.link_area), np.sort(b.link_area))
    assert np.allclose(np.sort(np.trace(e.link_moment, axis1=1, axis2=2)),
                       np.sort(np.trace(b.link_moment, axis1=1, axis2=2)))
    assert set(e.tags) == {"bottom", "right", "top", "left", "back", "front"}


@pytest.mark.parametrize("kind", ["hex", "random"])
def test_extrusion_is_closed_and_voronoi(kind):
    t = extrude(block(kind, 0.2), 0.6, 3)
    chk = t.check()
    assert chk["closure"] < 1e-12 and chk["volume"] < 1e-12
    assert t.volume.sum() == pytest.approx(0.6)
    assert _faces_are_bisectors(t) < 1e-12


def test_revolved_wedge_is_voronoi_with_symmetry_planes():
    t2 = block("random", 0.2, x0=0.5)
    a = 10.0
    t = revolve(t2, a)
    chk = t.check()
    assert chk["closure"] < 1e-12 and chk["volume"] < 1e-12
    assert _faces_are_bisectors(t) < 1e-12
    half = np.radians(a) / 2
    assert t.volume.sum() == pytest.approx(2 * np.tan(half) * t2.cell_r_area.sum(), rel=1e-12)
    plus = t.faces_with_tag("wedge+")
    assert np.allclose(t.face_distance[plus], t.seeds[t.face_cell[plus], 0] * np.sin(half))


def test_save_load_round_trip(tmp_path):
    t = box((0, 0, 0), (1, 1, 1), Cubic(0.5))
    t.save(tmp_path / "t.npz")
    u = Tessellation3D.load(tmp_path / "t.npz")
    assert np.array_equal(u.link_moment, t.link_moment) and u.tags == t.tags


def test_clear_errors():
    with pytest.raises(MeshError, match="lo < hi"):
        box((0, 0, 0), (1, -1, 1), Cubic(0.5))
    with pytest.raises(MeshError, match="strictly inside"):
        box((0, 0, 0), (1, 1, 1), np.array([[0.5, 0.5, 0.5], [1.5, 0.5, 0.5]]))
    with pytest.raises(MeshError, match="spacing"):
        box((0, 0, 0), (1, 1, 1), Cubic(-1.0))
    with pytest.raises(MeshError, match="already uses"):
        extrude(square_lattice(2, 2, 0.5), 1.0, 2, tags=("top", "front"))
    with pytest.raises(MeshError, match="angle"):
        revolve(square_lattice(2, 2, 0.5, x0=1.0), 200.0)


@pytest.mark.parametrize("nu", [0.0, 0.3])
@pytest.mark.parametrize("angle", [2.0, 10.0])
def test_revolved_wedge_with_symmetry_planes_is_the_axisymmetric_model(nu, angle):
    """A lattice section revolved one cell thick, symmetry planes on both sides: the 3D model
    reproduces the axisymmetric model (seed hoop law, eq. 20) to round-off at any angle — the
    symmetry-plane half-links (h = r sin(a/2)) are the hoop term."""
    from dem_static import Material, Problem, build_model, solve
    from dem_static.solid import build_model3d

    t2 = square_lattice(10, 4, 0.1, x0=1.0)
    p2 = Problem(build_model(t2, Material(1.0, nu), mode="axisymmetric", volumetric="seed"))
    p2.roller("bottom", 0.0), p2.roller("top", 0.0), p2.pressure("left", 1e-3)
    s2 = solve(p2)
    p3 = Problem(build_model3d(revolve(t2, angle), Material(1.0, nu), volumetric="seed"))
    for tag in ("bottom", "top", "wedge-", "wedge+"):
        p3.symmetry(tag)
    p3.pressure("left", 1e-3)
    s3 = solve(p3, "direct")
    assert np.abs(s3.u[:, 0] - s2.u[:, 0]).max() <= 1e-12 * np.abs(s2.u[:, 0]).max()
    assert np.abs(s3.u[:, 1]).max() <= 1e-12 * np.abs(s2.u[:, 0]).max()

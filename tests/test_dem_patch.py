"""Patch tests of docs/formulation.md ("What the patch tests must show") on meshing's scenes."""

from functools import lru_cache

import numpy as np
import pytest

from dem_static import Material, Problem, build_model, internal_forces, solve
from dem_static.gallery.lattices import affine_field, block, irregular_particles, neighbours

MODES = ["plane_strain", "plane_stress", "axisymmetric"]
NUS = [0.0, 0.25, 0.45, 0.49]


@lru_cache(maxsize=None)
def tess(kind, mode, h=0.1):
    # axisymmetric: the block [1, 2] x [0, 1] (seeds at r > 0)
    return block(kind, h, x0=1.0 if mode == "axisymmetric" else 0.0)


def gradient(mode):
    """A general displacement gradient; axisymmetric: u_r = a r, u_z = b z."""
    if mode == "axisymmetric":
        return np.array([[3e-3, 0.0], [0.0, -2e-3]])
    return np.array([[3e-3, 1e-3], [-5e-4, -2e-3]])


def affine_error(model, problem, free, G):
    s = solve(problem)
    U, theta = affine_field(model, G)
    scale = np.abs(U).max()
    return max(np.abs(s.u[free] - U[free]).max(), np.abs(s.theta[free] - theta).max()) / scale


def point_constrained(model, G, fixed):
    U, theta = affine_field(model, G)
    p = Problem(model)
    p.fix(fixed, "ux", U[fixed, 0])
    p.fix(fixed, "uy", U[fixed, 1])
    p.fix(fixed, "theta", theta)
    return p


@pytest.mark.parametrize("kind", ["square", "hex", "random"])
@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("nu", [0.0, 0.25, 0.45])
def test_rigid_modes_give_zero_force(kind, mode, nu):
    m = build_model(tess(kind, mode), Material(2.0e9, nu), mode)
    N = m.n_particles
    modes = [np.tile([0.0, 1.0, 0.0], N)]                      # translation along y (z)
    if mode != "axisymmetric":
        p = np.array([0.3, 0.7])
        rot = np.column_stack([-(m.x[:, 1] - p[1]), m.x[:, 0] - p[0], np.ones(N)])
        modes += [np.tile([1.0, 0.0, 0.0], N), rot.ravel()]
    scale = np.abs(internal_forces(m, np.random.default_rng(0).standard_normal(3 * N))).max()
    for r in modes:
        assert np.abs(internal_forces(m, r)).max() < 1e-13 * scale * np.abs(r).max()
    if mode == "axisymmetric":                                # u_r = const strains the hoop
        ur = np.tile([1.0, 0.0, 0.0], N)
        assert np.abs(internal_forces(m, ur)).max() > 1e-6 * scale


@pytest.mark.parametrize("kind", ["square", "hex"])
@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("nu", NUS)
def test_affine_field_by_point_constraints_is_exact_on_lattices(kind, mode, nu):
    """u_i = G x_i on the constrained particles gives the interior affine to round-off.

    Constrained: every particle whose volumetric sum is not exact (a free face, or a clipped
    face off the line of centres) and its neighbours, so that the volumetric strain of every
    free particle and of its neighbours is exact (eq. 14 averages the two).
    """
    m = build_model(tess(kind, mode), Material(1.0, nu), mode)
    fixed = neighbours(m, irregular_particles(m))
    free = np.setdiff1d(np.arange(m.n_particles), fixed)
    assert free.size >= 20
    err = affine_error(m, point_constrained(m, gradient(mode), fixed), free, gradient(mode))
    assert err < 1e-12


@pytest.mark.parametrize("mode", ["plane_strain", "plane_stress"])
def test_affine_field_is_exact_on_voronoi_cells_for_nu_0(mode):
    m = build_model(tess("random", mode), Material(1.0, 0.0), mode)
    fixed = neighbours(m, m.face_cell)
    free = np.setdiff1d(np.arange(m.n_particles), fixed)
    assert free.size >= 20
    assert affine_error(m, point_constrained(m, gradient(mode), fixed), free,
                        gradient(mode)) < 1e-12


@pytest.mark.parametrize("mode,nu", [("plane_strain", 0.25), ("plane_strain", 0.45),
                                     ("plane_stress", 0.45), ("axisymmetric", 0.0),
                                     ("axisymmetric", 0.25)])
def test_affine_error_on_voronoi_cells_decreases_under_refinement(mode, nu):
    """The seed's law (the consistent law is exact: tests/test_consistent.py). Not exact (face centroids off the line of centres; in axisymmetric mode also the
    r-weighted torque of the faces): the error is measured and must decrease from the
    coarsest to the finest mesh. Measured: it halves from h = 0.1 to 0.05 and then stalls
    (a consistency error of the deviatoric part of sum 1/2 S D n n, see the report)."""
    errors = []
    hs = [0.1, 0.05, 0.025]
    for h in hs:
        m = build_model(tess("random", mode, h), Material(1.0, nu), mode, volumetric="seed")
        fixed = neighbours(m, m.face_cell)
        free = np.setdiff1d(np.arange(m.n_particles), fixed)
        errors.append(affine_error(m, point_constrained(m, gradient(mode), fixed), free,
                                   gradient(mode)))
    rates = np.log(np.array(errors[:-1]) / errors[1:]) / np.log(2.0)
    print(f"\n{mode} nu={nu}: max interior error / max|u| at h={hs}: "
          f"{['%.3g' % e for e in errors]}, rates {np.round(rates, 2)}")
    assert errors[0] > 1e-9                                    # really not exact
    assert errors[2] < errors[0]


@pytest.mark.parametrize("mode", ["plane_strain", "plane_stress"])
@pytest.mark.parametrize("nu", NUS)
def test_uniform_dilatation_is_exact_on_voronoi_cells(mode, nu):
    """sum_f 1/2 S D n.n = d V^c exactly (eq. 4), so e_i is exact for u = eps x on any cells."""
    m = build_model(tess("random", mode), Material(1.0, nu), mode)
    fixed = neighbours(m, m.face_cell)
    free = np.setdiff1d(np.arange(m.n_particles), fixed)
    G = 1e-3 * np.eye(2)
    assert affine_error(m, point_constrained(m, G, fixed), free, G) < 1e-12


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("nu", NUS)
def test_affine_field_by_walls_is_exact_on_the_square_lattice(mode, nu):
    """Walls all round, g = G x at the face centroids (the foot of the perpendicular)."""
    m = build_model(tess("square", mode), Material(1.0, nu), mode)
    p = Problem(m)
    G = gradient(mode)
    for tag in ("bottom", "right", "top", "left"):
        p.prescribe(tag, lambda x: x @ G.T)
    assert affine_error(m, p, np.arange(m.n_particles), G) < 1e-12


@pytest.mark.parametrize("mode", ["plane_strain", "plane_stress"])
def test_walls_are_exact_where_face_centroids_are_feet_of_perpendiculars(mode):
    """Hex lattice, nu = 0: walls on the bottom and top (centroid = foot of the perpendicular
    from the seed), point constraints on the cells of the zigzag left and right sides.
    (Axisymmetric mode is not exact here: the clipped bottom and top cells have their seed
    off the centroid, and sum_f r(c_f) l_f (c_f - x_i) x n_f leaves a torque.)"""
    m = build_model(tess("hex", mode), Material(1.0, 0.0), mode)
    G = gradient(mode)
    U, theta = affine_field(m, G)
    p = Problem(m)
    for tag in ("bottom", "top"):
        p.prescribe(tag, lambda x: x @ G.T)
    sides = np.unique(m.face_cell[np.isin(m.face_tag, [m.tags.index("left"),
                                                       m.tags.index("right")])])
    p.fix(sides, "ux", U[sides, 0])
    p.fix(sides, "uy", U[sides, 1])
    p.fix(sides, "theta", theta)
    assert affine_error(m, p, np.arange(m.n_particles), G) < 1e-12


@pytest.mark.parametrize("mode,lateral", [("plane_stress", lambda nu: -nu),
                                          ("plane_strain", lambda nu: -nu / (1 - nu))])
@pytest.mark.parametrize("nu", NUS)
def test_uniaxial_stress_lateral_strain_on_the_square_lattice(mode, lateral, nu):
    """Rollers on left/right, top and bottom traction-free: the free-volume correction."""
    m = build_model(tess("square", mode), Material(1.0, nu), mode)
    eps = 1e-3
    p = Problem(m)
    p.roller("left", 0.0)
    p.roller("right", eps * 1.0)                       # x = 1, outward normal +x
    anchor = int(np.argmin(np.hypot(*(m.x - 0.5).T)))
    p.fix(anchor, "uy")
    s = solve(p)
    expected_uy = lateral(nu) * eps * (m.x[:, 1] - m.x[anchor, 1])
    assert np.abs(s.u[:, 0] - eps * m.x[:, 0]).max() < 1e-12 * eps
    assert np.abs(s.u[:, 1] - expected_uy).max() < 1e-12 * eps
    assert np.abs(s.theta).max() < 1e-12 * eps


@pytest.mark.parametrize("nu", NUS)
def test_axisymmetric_uniaxial_stress_free_inner_and_outer_faces(nu):
    """u_z = eps z by rollers on the bottom and top; free inner and outer faces:
    u_r = -nu eps r exactly on the lattice."""
    m = build_model(tess("square", "axisymmetric"), Material(1.0, nu), "axisymmetric")
    eps = 1e-3
    p = Problem(m)
    p.roller("bottom", 0.0)
    p.roller("top", eps * 1.0)                         # z = 1, outward normal +z
    s = solve(p)
    assert np.abs(s.u[:, 1] - eps * m.x[:, 1]).max() < 1e-12 * eps
    assert np.abs(s.u[:, 0] + nu * eps * m.x[:, 0]).max() < 1e-12 * eps
    assert np.abs(s.theta).max() < 1e-12 * eps

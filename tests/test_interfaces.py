"""Material interfaces with the consistent law: the flexion law across an interface (C11),
the shear state exact on aligned lattices; symmetry and the matrix-free forces with two
materials. docs/stresses.md, "Material interfaces"."""

import warnings
from functools import lru_cache

import numpy as np
import pytest

from dem_static import Material, Problem, build_model, internal_forces, particle_stress, solve
from dem_static.gallery.lattices import interface_shear_field
from meshing import Lattice, RandomSeeding, Region, Scene, rectangle, tessellate

SIDES = ("bottom", "right", "top", "left")


@lru_cache(maxsize=None)
def two_regions(kind, h=0.05):
    """[0, 1]^2, region "a" below y = 0.5, "b" above."""
    def seeding(s):
        return RandomSeeding(h=h, lloyd=10, seed=s) if kind == "random" else Lattice("square", h)
    return tessellate(Scene([
        Region("a", rectangle(0, 0, 1, 0.5, tags=("bottom", "right", None, "left")),
               seeding=seeding(1)),
        Region("b", rectangle(0, 0.5, 1, 1, tags=(None, "right", "top", "left")),
               seeding=seeding(2))]))


def side_state(E, nu, mode, s_yy, s_xy, e_xx):
    """u = G x and sigma of one side for the shared sigma_yy, sigma_xy and eps_xx."""
    mu = E / (2 * (1 + nu))
    lam = E * nu / (1 - nu ** 2) if mode == "plane_stress" else E * nu / ((1 + nu) * (1 - 2 * nu))
    e_yy = (s_yy - lam * e_xx) / (lam + 2 * mu)
    G = np.array([[e_xx, s_xy / mu], [0.0, e_yy]])
    return G, lam * (e_xx + e_yy) * np.eye(2) + mu * (G + G.T)


def piecewise_patch(kind, mode, mats, load):
    """Tractions of the piecewise-uniform state on every edge, one particle held: the errors
    of u, theta (over |u|max, |G|max) and of the particle stress (over the load)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        m = build_model(two_regions(kind), {"a": Material(*mats[0]), "b": Material(*mats[1])},
                        mode, volumetric="consistent")
    (G1, s1), (G2, s2) = (side_state(*mat, mode, *load) for mat in mats)
    upper = m.region == 1
    U = np.where(upper[:, None], m.x @ G2.T + (G1 - G2) @ [0.0, 0.5], m.x @ G1.T)
    theta = np.where(upper, 0.5 * (G2[1, 0] - G2[0, 1]), 0.5 * (G1[1, 0] - G1[0, 1]))
    p = Problem(m)
    for tag in SIDES:
        n = m.face_n[p.faces(tag)]
        p.traction(tag, lambda x, n=n: np.where((x[:, 1] > 0.5)[:, None], n @ s2.T, n @ s1.T))
    a = int(np.argmin(np.hypot(*(m.x - [0.5, 0.25]).T)))
    p.fix(a, "ux", U[a, 0])
    p.fix(a, "uy", U[a, 1])
    p.fix(a, "theta", theta[a])
    s = solve(p, "direct")
    st = particle_stress(p, s)
    sig = np.where(upper[:, None, None], s2, s1)
    scale = max(abs(load[0]), abs(load[1]))
    err_s = max(np.abs(st[:, k] - sig[:, a_, b_]).max() for k, (a_, b_) in
                enumerate([(0, 0), (1, 1), (0, 1)])) / scale
    return (np.abs(s.u - U).max() / np.abs(U).max(),
            np.abs(s.theta - theta).max() / np.abs(G1).max(), err_s)


@pytest.mark.parametrize("mode", ["plane_strain", "plane_stress"])
@pytest.mark.parametrize("mats", [((1e9, 0.3), (3e9, 0.3)), ((1e9, 0.0), (3e9, 0.0)),
                                  ((1e9, 0.1), (3e9, 0.45))])
def test_shear_across_an_aligned_lattice_interface_is_exact(mode, mats):
    """sigma_xy across y = 0.5 on a lattice: the rotations jump by eps_nt,b - eps_nt,a; with
    (C11) the flexion law does not resist that jump (it was 4-5 % of the load)."""
    err_u, err_t, err_s = piecewise_patch("lattice", mode, mats, (0.0, 1e6, 0.0))
    assert err_u < 1e-10 and err_t < 1e-10 and err_s < 1e-10


def test_shear_across_an_aligned_lattice_interface_with_a_contrast_of_1e6():
    err_u, err_t, err_s = piecewise_patch("lattice", "plane_strain",
                                          ((1e9, 0.3), (1e15, 0.3)), (0.0, 1e6, 0.0))
    assert err_s < 1e-5 and err_u < 1e-4       # round-off times the contrast


def test_shear_across_a_random_interface_is_closer():
    """Random cells: measured 1.0 % of the load with (C11), 8.5 % without (the centroid
    offsets along the interface still leak; docs/stresses.md)."""
    assert piecewise_patch("random", "plane_strain", ((1e9, 0.3), (3e9, 0.3)),
                           (0.0, 1e6, 0.0))[2] < 0.02


@pytest.mark.parametrize("kind", ["lattice", "random"])
@pytest.mark.parametrize("nu", [0.0, 0.3])
def test_two_materials_K_symmetric_and_matrix_free(kind, nu):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        m = build_model(two_regions(kind, 0.1),
                        {"a": Material(1e9, nu), "b": Material(3e9, 0.45)}, "plane_strain")
    p = Problem(m)
    p.prescribe("bottom", lambda x: 1e-3 * x)
    p.traction("top", (1e5, 2e5))
    asm = p.assemble()
    assert abs(asm.K - asm.K.T).max() <= 1e-14 * abs(asm.K).max()
    u = np.random.default_rng(0).standard_normal(asm.K.shape[0])
    expected = asm.K @ u - asm.f_walls
    assert np.abs(internal_forces(p, u).ravel() - expected).max() <= \
        1e-12 * np.abs(expected).max()
    N = m.n_particles                                    # a rigid rotation: no force
    c = np.array([0.3, 0.7])
    r = np.column_stack([-(m.x[:, 1] - c[1]), m.x[:, 0] - c[0], np.ones(N)]).ravel()
    assert np.abs(internal_forces(m, r)).max() < 1e-13 * np.abs(asm.K @ u).max()


@pytest.mark.parametrize("nu", [0.0, 0.3])
def test_3d_shear_across_an_extruded_lattice_interface_is_exact(nu):
    """3D (laws/solid_consistent.py (S8)): the two regions extruded three layers, walls with
    the piecewise-affine field (sigma_xy across y = 0.5) on every face: exact to round-off
    (4-5 % without the rotation jump); K symmetric and equal to the matrix-free forces."""
    from dem_static.solid import build_model3d, internal_forces as forces3d
    from meshing.solid import extrude
    mats = ((1e9, nu), (3e9, nu))
    m = build_model3d(extrude(two_regions("lattice", 0.1), 0.3, 3),
                      {"a": Material(*mats[0]), "b": Material(*mats[1])})
    field = interface_shear_field(mats)
    p = Problem(m)
    for tag in m.tags:
        if "|" not in tag:
            p.prescribe(tag, field)
    s = solve(p, "direct")
    U = field(m.x)
    assert np.abs(s.u - U).max() < 1e-12 * np.abs(U).max()
    assert np.abs(particle_stress(p, s)[:, 5] - 1e6).max() < 1e-11 * 1e6
    asm = p.assemble()
    assert abs(asm.K - asm.K.T).max() <= 1e-14 * abs(asm.K).max()
    u = np.random.default_rng(0).standard_normal(asm.K.shape[0])
    expected = asm.K @ u - asm.f_walls
    assert np.abs(forces3d(p, u).ravel() - expected).max() <= 1e-12 * np.abs(expected).max()

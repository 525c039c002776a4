"""Materials and the model arrays: constants, volumes, free fractions, input validation."""

import numpy as np
import pytest

from dem_static import Material, Problem, build_model
from dem_static.laws import free_volume_coefficient, lame_lambda, spring_modulus
from dem_static.laws import volume_fractions
from dem_static.gallery.lattices import block, square_lattice


@pytest.mark.parametrize("kwargs,bad", [
    (dict(E=1.0, nu=0.5), "0.5"), (dict(E=1.0, nu=-1.0), "-1.0"), (dict(E=1.0, nu=np.nan), "nan"),
    (dict(E=0.0, nu=0.2), "0.0"), (dict(E=-3.0, nu=0.2), "-3.0"), (dict(E=np.inf, nu=0.2), "inf"),
    (dict(E=1.0, nu=0.2, density=-1.0), "-1.0"), (dict(E=1.0, nu=0.2, density=np.nan), "nan")])
def test_material_rejects_bad_values_naming_them(kwargs, bad):
    with pytest.raises(ValueError, match=bad):
        Material(**kwargs)


def test_material_constants():
    E, nu = 210e9, 0.3
    assert spring_modulus(E, nu) == pytest.approx(2 * E / (2 * (1 + nu)))
    assert lame_lambda(E, nu) == pytest.approx(E * nu / ((1 + nu) * (1 - 2 * nu)))
    assert lame_lambda(E, nu, "plane_stress") == pytest.approx(E * nu / (1 - nu**2))
    assert free_volume_coefficient(nu) == pytest.approx(nu / (1 - 2 * nu))
    assert free_volume_coefficient(nu, "plane_stress") == pytest.approx(nu / (1 - nu))


def test_square_lattice_volumes_and_free_fractions():
    m = build_model(square_lattice(4, 3, 0.5), Material(1.0, 0.25), thickness=0.1)
    np.testing.assert_allclose(m.V_c + m.V_F, m.V, rtol=1e-14)
    np.testing.assert_allclose(m.V, 0.25 * 0.1)
    n_free = np.bincount(m.face_cell, minlength=m.n_particles)
    np.testing.assert_allclose(m.phi, n_free / 4.0, rtol=1e-14)     # 1/4 per free side
    np.testing.assert_allclose(m.g, 1 / (1 + 2 * 0.5 * m.phi))
    np.testing.assert_allclose(m.S, 0.5 * 0.1)
    np.testing.assert_allclose(m.I, 0.1 * 0.5**3 / 12)
    np.testing.assert_allclose(m.k_spring, m.K_s[0] * m.S / m.D)
    # walls turn free volume into contact volume
    V_c, V_F, phi, g = volume_fractions(m.V_c_links, m.face_cell, m.face_volume,
                                        np.ones(m.n_faces, bool), m.c_free)
    assert not phi.any() and np.all(g == 1.0)
    np.testing.assert_allclose(V_c, m.V)


def test_axisymmetric_weights():
    t = block("random", 0.2, x0=1.0)
    m = build_model(t, Material(1.0, 0.2), "axisymmetric", thickness=7.0)
    np.testing.assert_allclose(m.S, t.link_length * t.link_centroid[:, 0])
    np.testing.assert_allclose(m.face_S, t.face_length * t.face_centroid[:, 0])
    np.testing.assert_allclose(m.V, t.area * t.seeds[:, 0])
    np.testing.assert_allclose(m.weight_area, t.cell_r_area)
    assert np.all(m.phi[np.setdiff1d(np.arange(m.n_particles), m.face_cell)] == 0)


def test_voronoi_volumes_add_up_in_plane_modes():
    m = build_model(block("random", 0.1), Material(1.0, 0.2))
    np.testing.assert_allclose(m.V_c + m.V_F, m.V, rtol=1e-12)


def test_build_model_input_errors():
    t = square_lattice(3, 3, 1.0)
    mat = Material(1.0, 0.2)
    with pytest.raises(ValueError, match="mode"):
        build_model(t, mat, mode="3d")
    with pytest.raises(ValueError, match="thickness"):
        build_model(t, mat, thickness=0.0)
    with pytest.raises(ValueError, match="beta"):
        build_model(t, mat, beta=-1.0)
    seeds = t.seeds.copy()
    seeds[4, 0] = np.nan
    with pytest.raises(ValueError, match="seeds.*NaN"):
        build_model(t.replace(seeds=seeds), mat)
    with pytest.raises(KeyError, match="unknown region.*'rock'.*block"):
        build_model(t, {"block": mat, "rock": mat})
    two = t.replace(region=np.arange(9) % 2, region_names=("a", "b"))
    with pytest.raises(KeyError, match="no material.*'b'"):
        build_model(two, {"a": mat})
    with pytest.raises(TypeError):
        build_model(t, {"block": 3.0})
    with pytest.raises(ValueError, match="r = x > 0"):
        build_model(square_lattice(3, 3, 1.0, x0=-1.0), mat, mode="axisymmetric")


def test_problem_input_errors():
    p = Problem(build_model(square_lattice(3, 3, 1.0), Material(1.0, 0.2)))
    with pytest.raises(KeyError, match="unknown tag 'nope'.*'bottom', 'right', 'top', 'left'"):
        p.prescribe("nope", (0, 0))
    for call in (lambda: p.traction("nope", (1, 0)), lambda: p.pressure("nope", 1.0),
                 lambda: p.roller("nope")):
        with pytest.raises(KeyError, match="nope"):
            call()
    with pytest.raises(KeyError, match="unknown region 'rock'.*block"):
        p.body_force("rock", (0, -1))
    with pytest.raises(ValueError, match="unknown dof 'uz'"):
        p.fix(0, "uz")
    with pytest.raises(IndexError):
        p.fix(9, "ux")
    with pytest.raises(ValueError, match="shape"):
        p.traction("top", lambda x: np.ones((len(x), 3)))

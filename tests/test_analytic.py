"""Analytic checks (issue 3, section 6): Lamé cylinder and Timoshenko cantilever, with the
observed convergence orders; and the loaded-free-face extension of the free-volume law."""

import numpy as np
import pytest

from dem_static import Material, Problem, build_model, internal_forces, solve
from meshing import Lattice, Region, Scene, rectangle, tessellate
from verification.analytic import cantilever, convergence, lame, relative_error

SIZES = (0.2, 0.1, 0.05)


@pytest.mark.parametrize("mode", ["axisymmetric", "plane_strain"])
def test_lame_second_order(mode):
    errors = [relative_error(*lame(h, mode)[1:]) for h in SIZES]
    orders = convergence(errors, SIZES)
    print(f"Lamé {mode}: errors {errors}, orders {orders}")
    # measured: orders 2.01-2.13, error 2.9e-4 (axisymmetric) / 1.6e-4 at h = 0.05
    assert np.all(orders > 1.8)
    assert errors[-1] < 5e-4


def test_lame_nu_zero_second_order():
    errors = [relative_error(*lame(h, "axisymmetric", nu=0.0)[1:]) for h in SIZES]
    assert np.all(convergence(errors, SIZES) > 1.8)


def test_cantilever_timoshenko_second_order():
    errors = [relative_error(*cantilever(h)[1:]) for h in SIZES]
    orders = convergence(errors, SIZES)
    print(f"cantilever: errors {errors}, orders {orders}")
    # measured: 1.9e-2, 4.1e-3, 9.3e-4 -> orders 2.24, 2.14
    assert np.all(orders > 1.8)
    assert errors[-1] < 2e-3


@pytest.mark.parametrize("mode,lateral", [("plane_strain", lambda nu: -nu / (1 - nu)),
                                          ("plane_stress", lambda nu: -nu)])
@pytest.mark.parametrize("nu", [0.25, 0.45])
def test_traction_loaded_bar_is_exact(mode, lateral, nu):
    """Uniaxial stress applied by a traction (not a displacement): with sigma_nn = t.n on the
    loaded faces the lattice solution is exactly uniform."""
    tess = tessellate(Scene([Region("bar", rectangle(0, 0, 2, 1), seeding=Lattice(h=0.1))]))
    E, sigma = 1.0e3, 1.0
    prob = Problem(build_model(tess, Material(E, nu), mode=mode))
    prob.roller("left", 0.0)
    prob.roller("bottom", 0.0)
    prob.traction("right", (sigma, 0.0))
    sol = solve(prob)
    x = prob.model.x
    Ep = E / (1 - nu * nu) if mode == "plane_strain" else E
    eps = sigma / Ep
    assert np.allclose(sol.u[:, 0], eps * x[:, 0], rtol=0, atol=1e-12 * eps)
    assert np.allclose(sol.u[:, 1], lateral(nu) * eps * x[:, 1], rtol=0, atol=1e-12 * eps)


def test_matrix_free_forces_include_the_traction_shift():
    tess = tessellate(Scene([Region("bar", rectangle(0, 0, 1, 1), seeding=Lattice("hex", 0.2))]))
    prob = Problem(build_model(tess, Material(1.0, 0.3), mode="axisymmetric"))
    prob.roller("bottom", 0.0)
    prob.pressure("right", 0.7)
    asm = prob.assemble()
    u = np.random.default_rng(1).standard_normal(asm.K.shape[0])
    f_int = internal_forces(prob, u).ravel()
    assert np.allclose(f_int, asm.K @ u - asm.f_walls, rtol=0, atol=1e-12 * np.abs(f_int).max())

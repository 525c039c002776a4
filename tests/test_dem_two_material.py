"""Links between two materials: the series combination of the two half-links."""

import numpy as np
import pytest

from dem_static import Material, Problem, build_model, solve
from dem_static.assembly import assemble_stiffness
from dem_static.gallery.lattices import square_lattice


def two_region_lattice(n=10):
    """[0, 1]^2 lattice; region "soft" for x < 0.5, "stiff" for x > 0.5."""
    t = square_lattice(n, n, 1.0 / n)
    return t.replace(region=(t.seeds[:, 0] > 0.5).astype(np.int64),
                     region_names=("soft", "stiff"))


def test_same_material_in_both_regions_is_one_material():
    t = two_region_lattice()
    mat = Material(5.0, 0.3)
    K1 = assemble_stiffness(build_model(t, {"soft": mat, "stiff": mat}))[0]
    K2 = assemble_stiffness(build_model(t, mat))[0]
    assert abs(K1 - K2).max() == 0.0


@pytest.mark.parametrize("mode", ["plane_stress", "plane_strain"])
def test_bar_of_two_materials_in_series_under_uniaxial_stress(mode):
    """nu = 0, load across the interface: u_x is exactly piecewise linear with slopes
    sigma/E_soft and sigma/E_stiff (series springs across the interface link)."""
    E1, E2, sigma = 1.0e6, 4.0e6, 1.0e3
    t = two_region_lattice()
    m = build_model(t, {"soft": Material(E1, 0.0), "stiff": Material(E2, 0.0)}, mode)
    interface = (m.x[m.link_i, 0] < 0.5) != (m.x[m.link_j, 0] < 0.5)
    np.testing.assert_allclose(m.k_spring[interface],
                               2 * E1 * E2 / (E1 + E2) * m.S[interface] / m.D[interface])
    p = Problem(m)
    p.roller("left", 0.0)
    p.traction("right", (sigma, 0.0))
    p.fix(int(np.argmin(np.hypot(*(m.x - 0.5).T))), "uy")
    s = solve(p)
    x = m.x[:, 0]
    expected = np.where(x < 0.5, sigma * x / E1, sigma * (0.5 / E1 + (x - 0.5) / E2))
    assert np.abs(s.u[:, 0] - expected).max() < 1e-12 * expected.max()
    assert np.abs(s.u[:, 1]).max() < 1e-12 * expected.max()

"""Link forces, Love-Weber stresses and section resultants."""

import numpy as np
import pytest

from dem_static import (Material, Problem, build_model, link_forces, particle_stress,
                        section_resultants, solve)
from dem_static.gallery.lattices import block


def tension_bar(mode="plane_stress", nu=0.3, eps=1e-4, kind="square"):
    """Rollers left and right (u_x = eps x), free top and bottom; returns the exact sigma_xx.

    Displacement-driven: a traction-loaded face would count as free in g_i (sigma_nn = 0,
    docs/formulation.md 3), which is not exact next to the loaded face.
    """
    E = 1.0e7
    m = build_model(block(kind, 0.1), Material(E, nu), mode, thickness=0.5)
    p = Problem(m)
    p.roller("left", 0.0)
    p.roller("right", eps)
    p.fix(int(np.argmin(np.hypot(*(m.x - 0.5).T))), "uy")
    sigma = E * eps if mode == "plane_stress" else E * eps / (1 - nu**2)
    return p, solve(p), sigma


@pytest.mark.parametrize("mode", ["plane_stress", "plane_strain"])
def test_uniaxial_stress_is_recovered_in_every_particle(mode):
    p, s, sigma = tension_bar(mode)
    st = particle_stress(p, s)
    assert st.shape == (p.model.n_particles, 3)
    np.testing.assert_allclose(st[:, 0], sigma, rtol=1e-12)
    assert np.abs(st[:, 1:]).max() < 1e-12 * sigma
    lf = link_forces(p, s)
    vertical = np.abs(p.model.n[:, 0]) > 0.5            # faces normal to x
    np.testing.assert_allclose(lf.normal[vertical], sigma * p.model.S[vertical], rtol=1e-12)
    assert np.abs(lf.normal[~vertical]).max() < 1e-12 * sigma * 0.05
    assert np.abs(lf.tangential).max() < 1e-12 * sigma * 0.05
    # force on i from j: for tension it points from i towards j
    assert np.all(np.sum(lf.force[vertical] * p.model.n[vertical], 1) > 0)


def test_axisymmetric_stress_has_the_hoop_component():
    nu, eps, E = 0.3, 1e-3, 1.0e7
    m = build_model(block("square", 0.1, x0=1.0), Material(E, nu), "axisymmetric")
    p = Problem(m)
    p.roller("bottom", 0.0)
    p.roller("top", eps)
    st = particle_stress(p, solve(p))
    assert st.shape == (m.n_particles, 4)
    np.testing.assert_allclose(st[:, 1], E * eps, rtol=1e-11)              # s_zz
    assert np.abs(st[:, [0, 2, 3]]).max() < 1e-11 * E * eps                # s_rr, s_rz, s_tt


def test_section_resultants_of_a_bar_in_tension():
    p, s, sigma = tension_bar()
    cut = np.array([[0.5, -0.1], [0.5, 1.1]])         # upwards: the chosen side is x < 0.5
    r = section_resultants(p, s, cut, point=(0.5, 0.5))
    np.testing.assert_allclose(r.normal, [1.0, 0.0])
    assert r.N == pytest.approx(sigma * 1.0 * 0.5, rel=1e-12)           # sigma * height * t
    assert abs(r.Q) < 1e-10 * r.N and abs(r.moment) < 1e-10 * r.N
    assert len(r.links) == 10
    other = section_resultants(p, s, cut[::-1], point=(0.5, 0.5))
    assert other.N == pytest.approx(r.N) and other.force == pytest.approx(-r.force)
    same = section_resultants(p, s, r.links, (0.5, 0.5), side=r.side, normal=r.normal)
    np.testing.assert_allclose(same.force, r.force, rtol=1e-14)


def test_section_resultants_balance_the_loads_beyond_the_cut():
    """On any mesh, the force and moment on the chosen part (whole cells) from the other part
    balance the loads applied to the chosen part (the links inside it cancel in pairs); the
    resultant across the straight line differs from it by the body-force share of the cells
    the line splits (``edge``)."""
    m = build_model(block("random", 0.1), Material(1.0e7, 0.3), "plane_strain")
    p = Problem(m)
    p.prescribe("left", (0.0, 0.0))
    p.traction("right", lambda x: np.column_stack([3e3 * (x[:, 1] - 0.3), np.full(len(x), -1e3)]))
    p.body_force("block", (2e2, -5e2))
    p.point_force(int(np.argmax(m.x[:, 0] + m.x[:, 1])), (5.0, 7.0), torque=2.0)
    s = solve(p)
    cut = np.array([[0.52, 1.2], [0.47, -0.2]])      # downwards: the chosen side is x > cut
    point = np.array([0.4, 0.6])
    r = section_resultants(p, s, cut, point)
    loads = p.loads.reshape(-1, 3)
    a, b = cut
    chosen = ((b[0] - a[0]) * (m.x[:, 1] - a[1]) - (b[1] - a[1]) * (m.x[:, 0] - a[0])) > 0
    assert np.all(m.x[chosen, 0] > 0.45) and np.all(m.x[~chosen, 0] < 0.55)
    F = loads[chosen, :2].sum(axis=0)
    arm = m.x[chosen] - point
    M = np.sum(arm[:, 0] * loads[chosen, 1] - arm[:, 1] * loads[chosen, 0] + loads[chosen, 2])
    np.testing.assert_allclose(r.force - r.edge, -F, rtol=1e-9)
    assert r.moment - r.edge_moment == pytest.approx(-M, rel=1e-9)
    bf = np.array([2e2, -5e2])          # the edge share: a net area of split cells times b
    assert np.linalg.norm(r.edge) > 1e-3 * np.linalg.norm(bf)
    assert abs(r.edge[0] * bf[1] - r.edge[1] * bf[0]) < 1e-9 * np.linalg.norm(r.edge) * 5e2


def test_cut_ending_on_a_roller_takes_the_split_face_share():
    """The plane-strain Lamé cut x = 1.5 on graded random cells ends on the roller y = 0,
    whose face under the line belongs to one cell: the part's resultant counted that face's
    whole reaction (Q off by 1.5 % of p times the cut's length on this mesh); with the share
    beyond the line moved across (``edge``) Q matches the exact integral of sigma_xy."""
    import warnings

    from scipy.integrate import quad

    from dem_static.gallery import curved as C
    from dem_static.scene import run_scene
    from dem_static.verify import lame_graded

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = run_scene(lame_graded(0.5, seed=1), write=False)
    ymax = np.sqrt(C.B ** 2 - 1.5 ** 2)

    def sxy(y):
        rho = np.hypot(1.5, y)
        srr, stt = C.lame_stress(np.array([[1.5, y]]))
        return float((srr - stt)[0] * 1.5 * y / rho ** 2)
    exact = -quad(sxy, 0.0, ymax)[0]          # on x > 1.5 from x < 1.5: -sigma_xy (n = -x)
    res = section_resultants(r.problem, r.solution, np.array([[1.5, ymax + 0.01],
                                                              [1.5, -0.01]]), (1.5, 0.0))
    scale = C.P * ymax
    assert abs(res.edge[1]) > 5e-3 * scale
    assert abs(res.force[1] - exact) < 1e-3 * scale
    assert abs(res.force[1] - res.edge[1] - exact) > 5e-3 * scale


@pytest.mark.parametrize("y", [0.42, 0.47])
def test_cut_through_cells_under_a_body_force_takes_their_split_share(y):
    """A block under its own weight on a fixed base, cut at y (through a row of square
    cells): the resultant on the part above is the weight above the line, b (1 - y) t, not
    the weight of the whole cells above (b 0.6 t or 0.5 t), and no moment about the cut's
    middle."""
    b, t = 1e4, 0.5
    m = build_model(block("square", 0.1), Material(1e7, 0.3), "plane_stress", thickness=t)
    p = Problem(m)
    p.prescribe("bottom", (0.0, 0.0))
    p.body_force(m.region_names[0], (0.0, -b))
    s = solve(p)
    res = section_resultants(p, s, np.array([[-0.1, y], [1.1, y]]), (0.5, y))
    whole = b * t * (0.6 if y < 0.45 else 0.5)
    assert res.force[1] == pytest.approx(b * t * (1.0 - y), rel=1e-9)
    assert abs(res.force[1] - res.edge[1] - whole) < 1e-9 * whole
    assert abs(res.moment) < 1e-9 * b * t


def test_cut_through_a_column_of_seeds_counts_them_on_its_right():
    """A cut along a lattice column (seeds on the line) counts those seeds on its right, so
    the links from them to the left cross it; before, links with an end on the line crossed
    nothing and the sum missed them."""
    p, s, sigma = tension_bar()
    x0 = float(np.median(p.model.x[:, 0][np.abs(p.model.x[:, 0] - 0.55) < 0.01]))
    r = section_resultants(p, s, np.array([[x0, -0.1], [x0, 1.1]]), point=(x0, 0.5))
    assert len(r.links) == 10
    assert r.N == pytest.approx(sigma * 1.0 * 0.5, rel=1e-12)

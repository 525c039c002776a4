"""3D verification against elasticity: uniaxial stress (the free-volume correction), a
cantilever of square section (Timoshenko), the Lamé cylinder (extruded quarter annulus)."""

import math

import numpy as np
import pytest

from dem_static.materials import Material
from dem_static import Problem, solve
from dem_static.solid import build_model3d
from dem_static.solid.post import particle_stress, section_resultant
from meshing import Layered, Region, Scene, Segment, Arc, tessellate
from meshing.solid import Cubic, box, extrude


@pytest.mark.parametrize("nu", [0.0, 0.25, 0.45])
@pytest.mark.parametrize("load", ["roller", "traction"])
def test_uniaxial_stress_gives_lateral_strain_minus_nu_eps(nu, load):
    """Traction-free lateral faces: u = (-nu eps x, -nu eps y, eps z) exactly on a cubic
    lattice, i.e. the free-volume correction g = 1/(1 + 3 c phi) is exact (eqs. 8-13)."""
    E, eps = 2.0, 1e-3
    m = build_model3d(box((0, 0, 0), (1, 1, 2), Cubic(0.2)), Material(E, nu))
    p = Problem(m)
    p.symmetry("zmin")
    if load == "roller":
        p.roller("zmax", 2.0 * eps)
    else:
        p.traction("zmax", (0.0, 0.0, E * eps))
    x = m.x
    exact = np.stack([-nu * eps * x[:, 0], -nu * eps * x[:, 1], eps * x[:, 2]], 1)
    b = np.argmax(x[:, 1])
    p.fix(0, "ux", exact[0, 0]), p.fix(0, "uy", exact[0, 1]), p.fix(b, "ux", exact[b, 0])
    s = solve(p, "direct")
    assert np.abs(s.u - exact).max() <= 1e-13
    assert np.abs(s.theta).max() <= 1e-13
    sigma = particle_stress(p, s)
    assert np.allclose(sigma[:, 2], E * eps, rtol=1e-11)
    assert np.abs(sigma[:, [0, 1, 3, 4, 5]]).max() <= 1e-12 * E * eps


def cantilever(n, beta=1.0, nu=0.3, slenderness=8.0, solver="direct"):
    E, b, P = 1.0, 1.0, 1e-4
    L = slenderness * b
    m = build_model3d(box((0, 0, 0), (b, b, L), Cubic(b / n)), Material(E, nu), beta=beta)
    p = Problem(m)
    p.prescribe("zmin", (0.0, 0.0, 0.0))
    p.traction("zmax", (0.0, P / b**2, 0.0))
    s = solve(p, solver)
    I, G = b**4 / 12, E / (2 * (1 + nu))
    kappa = 10 * (1 + nu) / (12 + 11 * nu)
    exact = P * L**3 / (3 * E * I) + P * L / (kappa * G * b * b)
    end = m.face_cell[p.faces("zmax")]
    return float(s.u[end, 1].mean() / exact), p, s, P


def test_cantilever_of_square_section_against_timoshenko():
    """Measured tip deflection / Timoshenko (L/b = 8, nu = 0.3, clamped by walls):
    6 across 0.974 (beta = 1: the flexion law stiffens bending by ~(h/b)^2, see the docs),
    1.003 with beta = 0."""
    ratio, p, s, P = cantilever(6)
    assert 0.96 < ratio < 1.0
    ratio0, *_ = cantilever(6, beta=0.0)
    assert abs(ratio0 - 1) < 0.01
    # the section resultant carries the applied shear P and the moment P (L - z); with the
    # consistent law it is the force on the whole part (statically exact), so the solve's
    # residual summed over the part's ~200 particles shows up (2e-12 P measured)
    r = section_resultant(p, s, (0.5, 0.5, 3.0), (0, 0, 1))
    assert r.force == pytest.approx([0.0, P, 0.0], abs=1e-11 * P)
    assert r.moment[0] == pytest.approx(-P * 5.0, rel=1e-10)


def lame(h=0.1, nu=0.3, a=1.0, b=2.0, pin=1e-3, E=1.0):
    layers = max(2, round((b - a) / h))
    edges = [Segment((a, 0), (b, 0), "bottom"), Arc((0, 0), b, 0, math.pi / 2, "outer"),
             Segment((0, b), (0, a), "left"), Arc((0, 0), a, math.pi / 2, 0, "inner")]
    t2 = tessellate(Scene([Region("wall", edges, seeding=Layered(layers, h=h, sides=(3, 1)))]))
    t = extrude(t2, 2 * h, 2)
    m = build_model3d(t, Material(E, nu))
    p = Problem(m)
    for tag in ("bottom", "left", "back", "front"):       # symmetry planes; plane strain
        p.symmetry(tag)
    p.pressure("inner", pin)
    s = solve(p, "direct")
    x = m.x
    r = np.hypot(x[:, 0], x[:, 1])
    ur = (s.u[:, 0] * x[:, 0] + s.u[:, 1] * x[:, 1]) / r
    A = (1 + nu) * (1 - 2 * nu) * pin * a * a / (E * (b * b - a * a))
    B = (1 + nu) * pin * a * a * b * b / (E * (b * b - a * a))
    exact = A * r + B / r
    return float(np.abs(ur - exact).max() / np.abs(exact).max()), float(np.abs(s.u[:, 2]).max())


def test_lame_cylinder_as_an_extruded_quarter_annulus():
    """Measured max |u_r - exact| / max u_r: 0.29 %, 0.067 %, 0.016 % at h = 0.2, 0.1, 0.05
    (second order); u_z = 0 to round-off (plane strain by symmetry planes front and back)."""
    err, uz = lame()
    assert err < 0.01 and uz < 1e-15

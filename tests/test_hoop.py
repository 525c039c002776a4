"""The "cell" hoop law (an extension: the hoop energy of each particle's rigid motion
integrated over its cell) against the paper's seed law (eq. 20)."""

import numpy as np
import pytest

from dem_static import Material, Problem, build_model, internal_forces, solve
from meshing import Lattice, RandomSeeding, Region, Scene, rectangle, tessellate
from dem_static.gallery.girkmann import run


def axi_problem(seeding, nu, hoop):
    tess = tessellate(Scene([Region("b", rectangle(0.5, 0, 1.5, 1), seeding=seeding)]))
    return Problem(build_model(tess, Material(1.0, nu), mode="axisymmetric", hoop=hoop,
                               volumetric="seed"))


@pytest.mark.parametrize("nu", [0.0, 0.3])
def test_cell_law_is_symmetric_and_matches_the_matrix_free_forces(nu):
    prob = axi_problem(RandomSeeding(h=0.15, lloyd=3), nu, "cell")
    prob.roller("bottom", 0.0)
    prob.pressure("right", 0.7)
    asm = prob.assemble()
    assert abs(asm.K - asm.K.T).max() <= 1e-14 * abs(asm.K).max()
    u = np.random.default_rng(1).standard_normal(asm.K.shape[0])
    f = internal_forces(prob, u).ravel()
    assert np.allclose(f, asm.K @ u - asm.f_walls, rtol=0, atol=1e-12 * np.abs(f).max())


@pytest.mark.parametrize("nu", [0.0, 0.25, 0.45])
def test_cell_law_keeps_the_axisymmetric_patch_test(nu):
    """u_r = a r, u_z = b z with walls all round is exact with either law on a lattice."""
    a, b = 1e-3, -2e-3
    for hoop in ("seed", "cell"):
        prob = axi_problem(Lattice(h=0.1), nu, hoop)
        for tag in ("bottom", "right", "top", "left"):
            prob.prescribe(tag, lambda c: np.stack([a * c[:, 0], b * c[:, 1]], 1))
        sol = solve(prob)
        x = prob.model.x
        assert np.allclose(sol.u, np.stack([a * x[:, 0], b * x[:, 1]], 1), rtol=0, atol=1e-13)


def test_seed_law_is_the_paper_law():
    prob = axi_problem(RandomSeeding(h=0.2, lloyd=2), 0.0, "seed")
    m = prob.model
    assert np.all(m.hoop_d == 0) and np.allclose(m.hoop_m[0], m.V / m.r ** 2)


def test_cell_law_repairs_a_coarse_random_girkmann_ring():
    """Measured: seed law M +2.44 %, cell law M -0.083 % on this 4.9k-particle mesh."""
    kw = dict(junction_size=0.005, shell_rate=0.15, ring="random", ring_far=0.02)
    seed, cell = run(volumetric="seed", **kw), run(hoop="cell", volumetric="seed", **kw)
    assert abs(seed["M_error"]) > 0.015
    assert abs(cell["M_error"]) < 0.002 and abs(cell["Q_error"]) < 0.0005
    assert cell["Q_ring"] == pytest.approx(-cell["Q"]) and cell["M_ring"] == pytest.approx(-cell["M"])

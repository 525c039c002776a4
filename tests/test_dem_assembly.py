"""The assembled K is the Hessian of W: symmetric, and K u = f_int(u) from the matrix-free laws."""

import numpy as np
import pytest

from dem_static import Material, Problem, build_model, internal_forces
from dem_static.assembly import assemble_stiffness
from dem_static.gallery.lattices import block

MODES = ["plane_strain", "plane_stress", "axisymmetric"]


def problem_with_walls(kind, mode, nu, beta=1.0):
    t = block(kind, 0.1, x0=1.0 if mode == "axisymmetric" else 0.0)
    m = build_model(t, Material(3.0e9, nu), mode, thickness=0.2, beta=beta)
    p = Problem(m)
    p.prescribe("bottom", lambda x: np.column_stack([1e-3 * x[:, 0], -2e-3 * x[:, 0] ** 2]))
    p.roller("right", 5e-4)
    p.roller("left", lambda x: 1e-4 * x[:, 1])
    return p


@pytest.mark.parametrize("kind", ["square", "random"])
@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("nu", [0.0, 0.3])
def test_K_u_equals_matrix_free_internal_forces(kind, mode, nu):
    p = problem_with_walls(kind, mode, nu)
    asm = p.assemble()
    rng = np.random.default_rng(1)
    for u in (rng.standard_normal(asm.K.shape[0]), np.zeros(asm.K.shape[0])):
        f_int = internal_forces(p, u).ravel()
        expected = asm.K @ u - asm.f_walls
        assert np.abs(f_int - expected).max() <= 1e-12 * np.abs(expected).max()
    # the bare model (no walls): K u = f_int(u) exactly
    K, f = assemble_stiffness(p.model)
    u = rng.standard_normal(K.shape[0])
    assert not f.any()
    assert np.abs(internal_forces(p.model, u).ravel() - K @ u).max() <= 1e-12 * np.abs(K @ u).max()


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("nu", [0.0, 0.3, 0.49])
def test_K_is_symmetric_to_round_off(mode, nu):
    K = problem_with_walls("random", mode, nu).assemble().K
    assert abs(K - K.T).max() / abs(K).max() < 1e-14
    assert np.linalg.norm((K - K.T).data) / np.linalg.norm(K.data) < 1e-14


def test_wall_energy_is_half_a_mirror_link():
    """A prescribed face adds K_s S/h to the diagonal of its particle's normal DOF."""
    m = build_model(block("square", 0.25), Material(2.0, 0.0))
    K0 = assemble_stiffness(m)[0]
    p = Problem(m)
    p.prescribe("bottom", (0.0, 0.0))
    K1 = p.assemble().K
    cells = m.face_cell[p.faces("bottom")]
    k = m.K_s[cells] * m.face_S[p.faces("bottom")] / m.face_h[p.faces("bottom")]
    np.testing.assert_allclose((K1 - K0).diagonal()[3 * cells + 1], k, rtol=1e-14)


def test_flexion_removes_the_alternating_rotation_mechanism():
    """beta = 0 on a bipartite lattice: theta_i = +-1 alternating costs no energy."""
    t = block("square", 0.25)
    for beta, zero in ((0.0, True), (1.0, False)):
        m = build_model(t, Material(1.0, 0.25), beta=beta)
        ix = np.round(m.x / 0.25 - 0.5).astype(int)
        u = np.zeros((m.n_particles, 3))
        u[:, 2] = (-1.0) ** (ix[:, 0] + ix[:, 1])
        energy = u.ravel() @ internal_forces(m, u).ravel()
        assert (abs(energy) < 1e-14) == zero

"""3D laws: symmetry of K, the matrix-free cross-check, rigid modes, affine patch tests."""

import numpy as np
import pytest

from dem_static.errors import UnconstrainedModelError
from dem_static.materials import Material
from dem_static import Problem, free_rigid_modes, particle_stress, solve
from dem_static.solid import build_model3d, energy, internal_forces, rigid_modes
from dem_static.solid.testing import affine_field, irregular_particles, neighbours
from dem_static.gallery.lattices import block
from meshing.solid import BCC, Cubic, Random, box, extrude

G = np.array([[1.0, 0.4, -0.3], [-0.2, -0.7, 0.5], [0.6, 0.1, 0.8]]) * 1e-3
MESHES = {
    "cubic": lambda: box((0, 0, 0), (1, 1.2, 1.4), Cubic(0.2)),
    "bcc": lambda: box((0, 0, 0), (1.2, 1.2, 1.2), BCC(0.2)),
    "extruded-square": lambda: extrude(block("square", 0.2), 1.0, 6),
    "extruded-hex": lambda: extrude(block("hex", 0.15), 0.9, 6),
}
_cache = {}


def mesh(name):
    if name not in _cache:
        _cache[name] = (MESHES[name]() if name in MESHES
                        else box((0, 0, 0), (1, 1, 1), Random(0.125, lloyd=15)))
    return _cache[name]


def loaded_problem(nu):
    m = build_model3d(mesh("lloyd"), Material(2.0, nu))
    p = Problem(m)
    p.prescribe("xmin", lambda c: 1e-3 * c[:, [1, 2, 0]])
    p.roller("zmin", 2e-4)
    p.symmetry("ymax")
    p.traction("xmax", (0.1, -0.2, 0.3))
    p.pressure("zmax", 0.05)
    p.body_force("solid", (0.0, 0.0, -1.0))
    return p


@pytest.mark.parametrize("nu", [0.0, 0.3, 0.45])
def test_stiffness_is_symmetric_and_equals_the_matrix_free_forces(nu):
    p = loaded_problem(nu)
    asm = p.assemble()
    K = asm.K
    assert abs(K - K.T).max() <= 1e-14 * abs(K).max()
    u = np.random.default_rng(3).standard_normal(K.shape[0])
    f = internal_forces(p, u).ravel()
    assert np.abs(f - (K @ u - asm.f_walls)).max() <= 1e-12 * np.abs(f).max()
    # the energy is the quadratic form: W(u) - W(0) = 1/2 u K u - f_walls u
    w = energy(p.model, p.walls(), u) - energy(p.model, p.walls(), 0 * u)
    assert w == pytest.approx(0.5 * u @ (K @ u) - asm.f_walls @ u, rel=1e-10)


@pytest.mark.parametrize("name", ["cubic", "bcc", "extruded-hex", "lloyd"])
def test_six_rigid_modes_give_zero_force(name):
    m = build_model3d(mesh(name), Material(1.0, 0.3))
    K = Problem(m).assemble().K
    R = rigid_modes(m)
    scale = abs(K).max() * np.abs(R).max()
    assert np.abs(K @ R).max() <= 1e-13 * scale


@pytest.mark.parametrize("name", ["cubic", "bcc", "extruded-square", "extruded-hex"])
@pytest.mark.parametrize("nu", [0.0, 0.25, 0.45])
def test_affine_patch_exact_on_lattices(name, nu):
    """Point constraints u = G x, theta = skew G on every particle whose volumetric sum is not
    exact (free faces, unbalanced centroid offsets: BCC and hex cells along the boundary) and
    on their neighbours: the remaining particles come out affine to round-off."""
    m = build_model3d(mesh(name), Material(1.0, nu))
    p = Problem(m)
    u0, t0 = affine_field(m, G)
    fixed = neighbours(m, irregular_particles(m))
    assert len(fixed) < m.n_particles
    p.fix_field(fixed, u0[fixed], t0[fixed])
    s = solve(p, "direct")
    assert np.abs(s.u - u0).max() <= 1e-12 * np.abs(G).max()
    assert np.abs(s.theta - t0).max() <= 1e-11 * np.abs(G).max()


@pytest.mark.parametrize("name", ["cubic", "extruded-square", "lloyd"])
@pytest.mark.parametrize("nu", [0.0, 0.25, 0.45])
def test_affine_patch_with_walls_all_round(name, nu):
    """Walls g = G x on the six faces: the affine state and the particle stress to round-off,
    on random Lloyd cells too (the wall target (S7); g(c_f) left 1 % inside, 3 % at the
    boundary)."""
    m = build_model3d(mesh(name), Material(1.0, nu))
    p = Problem(m)
    for tag in m.tags:
        p.prescribe(tag, lambda c: c @ G.T)
    s = solve(p, "direct")
    u0, t0 = affine_field(m, G)
    assert np.abs(s.u - u0).max() <= 1e-12 * np.abs(G).max()
    assert np.abs(s.theta - t0).max() <= 1e-11 * np.abs(G).max()
    E = 0.5 * (G + G.T)
    sig = m.lam[0] * np.trace(E) * np.eye(3) + 2.0 * m.mu[0] * E
    st = particle_stress(p, s)
    for k, (a, b) in enumerate([(0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1)]):
        assert np.abs(st[:, k] - sig[a, b]).max() <= 1e-11 * np.abs(sig).max()


@pytest.mark.parametrize("nu", [0.25, 0.45])
def test_affine_patch_with_symmetry_planes_and_walls_on_random_cells(nu):
    """Symmetry planes on xmin, ymin, zmin, rollers with the affine value on xmax and ymax, a
    wall on zmax: the shear-free affine state (G diagonal) to round-off."""
    D = np.diag([1.0, -0.6, 0.8]) * 1e-3
    m = build_model3d(mesh("lloyd"), Material(1.0, nu))
    p = Problem(m)
    for tag in ("xmin", "ymin", "zmin"):
        p.symmetry(tag)
    p.roller("xmax", lambda c: D[0, 0] * c[:, 0])
    p.roller("ymax", lambda c: D[1, 1] * c[:, 1])
    p.prescribe("zmax", lambda c: c @ D.T)
    s = solve(p, "direct")
    u0, _ = affine_field(m, D)
    assert np.abs(s.u - u0).max() <= 1e-12 * np.abs(D).max()


def outer_layers(m, depth):
    lo = m.x.min(0) - 0.5 * m.cell_size.mean()
    hi = m.x.max(0) + 0.5 * m.cell_size.mean()
    d = np.minimum(m.x - lo, hi - m.x).min(1)
    return np.flatnonzero(d < depth * m.cell_size.mean())


def patch_error(nu, depth=2.0, volumetric="consistent", tractions=True, fixed=None):
    """max |u - G x| / |G| and |theta - skew G| / |G| of the affine patch on 512 Lloyd cells:
    the outer layers held at the affine field (or ``fixed`` particles only), the matching
    tractions sigma n on every face of the box (they set the consistent law's s_A)."""
    m = build_model3d(mesh("lloyd"), Material(1.0, nu), volumetric=volumetric)
    p = Problem(m)
    E = 0.5 * (G + G.T)
    sig = m.lam[0] * np.trace(E) * np.eye(3) + 2.0 * m.mu[0] * E
    if tractions:
        for tag in m.tags:
            p.traction(tag, m.face_n[p.faces(tag)] @ sig.T)
    u0, t0 = affine_field(m, G)
    fixed = outer_layers(m, depth) if fixed is None else np.asarray(fixed)
    p.fix_field(fixed, u0[fixed], t0[fixed])
    s = solve(p, "direct")
    scale = np.abs(G).max()
    return (np.abs(s.u - u0).max() / scale, np.abs(s.theta - t0).max() / scale,
            m.n_particles - len(fixed))


@pytest.mark.parametrize("nu", [0.0, 0.25, 0.45])
def test_consistent_law_affine_patch_exact_on_random_lloyd_cells(nu):
    """The consistent law (default): every trace is exact (S1-S4), so the affine field is the
    solution to round-off, with the outer layers held ..."""
    err_u, err_t, n_free = patch_error(nu)
    assert n_free > 50 and err_u <= 1e-13 and err_t <= 1e-12


@pytest.mark.parametrize("nu", [0.0, 0.25, 0.45])
def test_consistent_law_pure_traction_patch_on_random_lloyd_cells(nu):
    """... and with tractions only (one particle held against the rigid modes): the traction
    condition on the free faces (S4) makes the boundary cells exact too."""
    err_u, err_t, _ = patch_error(nu, fixed=[0])
    assert err_u <= 1e-11 and err_t <= 1e-11


def test_seed_law_affine_patch_exact_on_random_lloyd_cells_for_nu_0():
    err, _, n_free = patch_error(0.0, volumetric="seed", tractions=False)
    assert n_free > 50 and err <= 1e-12


@pytest.mark.parametrize("nu, bound", [(0.25, 0.01), (0.45, 0.1)])
def test_seed_law_affine_patch_error_on_random_cells_is_measured(nu, bound):
    """The seed's law, nu != 0 on random cells: the volumetric sum is not exact (centroids off
    the lines of centres); measured max |u - G x| / |G| (in units of the box side 1): 0.25 ->
    ~2.3e-3, 0.45 -> ~2.3e-2 on 512 Lloyd cells, two outer layers held
    (docs/formulation-3d.md)."""
    err, _, _ = patch_error(nu, volumetric="seed", tractions=False)
    print(f"nu={nu}: patch error {err:.3e}")
    assert 1e-6 < err < bound


def test_unconstrained_model_is_a_clear_error():
    m = build_model3d(mesh("cubic"), Material(1.0, 0.3))
    p = Problem(m)
    assert len(free_rigid_modes(p)) == 6
    with pytest.raises(UnconstrainedModelError, match=r"free rigid modes: translation along "
                                                      r"\(1, 0, 0\);.*symmetry planes"):
        solve(p, "direct")
    p.symmetry("zmin")
    assert len(free_rigid_modes(p)) == 3
    with pytest.raises(UnconstrainedModelError, match="translation along"):
        solve(p, "direct")
    p.fix(0, "ux"), p.fix(0, "uy"), p.fix(m.n_particles - 1, "uy")
    solve(p, "direct")


def test_amg_matches_direct():
    p = loaded_problem(0.3)
    d = solve(p, "direct")
    a = solve(p, "amg", tol=1e-11)
    assert a.info["iterations"] < 60
    assert np.abs(a.u - d.u).max() <= 1e-8 * np.abs(d.u).max()


@pytest.mark.parametrize("nu", [0.0, 0.3])
def test_one_layer_extrusion_with_symmetry_planes_is_the_2d_plane_strain_model(nu):
    """The 3D laws reduce to the 2D ones: same answer to round-off on random Lloyd cells
    (d = 3 with the two caps as contacts gives the same g as d = 2, docs/formulation-3d.md)."""
    from dem_static import Problem, build_model, solve

    t2 = block("random", 0.1)
    p2 = Problem(build_model(t2, Material(1.0, nu), mode="plane_strain", volumetric="seed"))
    p2.prescribe("bottom", (0.0, 0.0))
    p2.traction("top", (1e-3, -2e-3))
    p2.roller("left", 0.0)
    s2 = solve(p2)
    p3 = Problem(build_model3d(extrude(t2, 0.1, 1), Material(1.0, nu), volumetric="seed"))
    p3.prescribe("bottom", (0.0, 0.0, 0.0))
    p3.traction("top", (1e-3, -2e-3, 0.0))
    p3.roller("left", 0.0)
    p3.symmetry("back")
    p3.symmetry("front")
    s3 = solve(p3, "direct")
    assert np.abs(s3.u[:, :2] - s2.u).max() <= 1e-12 * np.abs(s2.u).max()
    assert np.abs(s3.theta[:, 2] - s2.theta).max() <= 1e-12 * np.abs(s2.theta).max()
    assert np.abs(s3.u[:, 2]).max() == 0 and np.abs(s3.theta[:, :2]).max() == 0


def test_memory_check_refuses_a_3d_direct_solve_too_large_and_names_amg():
    from dem_static.limits import check_memory
    with pytest.raises(MemoryError, match="3d, direct solver.*solver='amg' needs about.*"
                                          "axisymmetric / plane-strain"):
        check_memory(10**5, "3d", "direct", available=24e9)
    assert check_memory(10**5, "3d", "amg", available=24e9) < 0.9 * 24e9


def test_amg_stops_at_round_off_with_an_unreachable_tol():
    """The backends' CG (dem_static.solvers.amg) with the six rigid modes: tol 1e-30 is not
    reachable; it stops at the round-off floor and says so."""
    p = loaded_problem(0.3)
    a = solve(p, "amg", tol=1e-30)
    assert a.info["converged"] == "round-off"
    d = solve(p, "direct")
    assert np.abs(a.u - d.u).max() <= 1e-9 * np.abs(d.u).max()

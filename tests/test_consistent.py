"""The consistent volumetric law (dem_static/consistent.py, issue 11): affine patch tests on
irregular Voronoi cells exact to round-off, symmetry, matrix-free forces, rigid modes."""

import warnings
from functools import lru_cache

import numpy as np
import pytest

from dem_static import (Material, Problem, build_model, internal_forces, particle_stress,
                        solve)
from dem_static.assembly import assemble_stiffness
from dem_static.gallery.lattices import (affine_field, affine_stress, block, neighbours,
                                         traction_patch)
from meshing import RandomSeeding, Refinement, Region, Scene, SizeField, rectangle, tessellate

MODES = ["plane_strain", "plane_stress", "axisymmetric"]
NUS = [0.25, 0.45, 0.49]
SIDES = ("bottom", "right", "top", "left")


@lru_cache(maxsize=None)
def tess(kind, axi):
    x0 = 1.0 if axi else 0.0                   # axisymmetric: [1, 2] x [0, 1]
    if kind == "lloyd":
        return block("random", 0.1, x0=x0, lloyd=10)
    if kind == "lloyd-fine":
        return block("random", 0.05, x0=x0, lloyd=10, seed=3)
    if kind == "graded":
        f = SizeField(0.12, (Refinement((x0, 0.0), 0.025, 0.3),))
        return tessellate(Scene([Region("block", rectangle(x0, 0.0, x0 + 1.0, 1.0),
                                        seeding=RandomSeeding(h=f, lloyd=10, seed=0))]))
    if kind == "two-region":                   # mirrored interface x = x0 + 0.5
        return tessellate(Scene([
            Region("a", rectangle(x0, 0, x0 + 0.5, 1, tags=("bottom", None, "top", "left")),
                   seeding=RandomSeeding(h=0.09, lloyd=10, seed=1)),
            Region("b", rectangle(x0 + 0.5, 0, x0 + 1, 1, tags=("bottom", "right", "top", None)),
                   seeding=RandomSeeding(h=0.07, lloyd=10, seed=2))]))
    raise ValueError(kind)


def model(kind, mode, nu, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return build_model(tess(kind, mode == "axisymmetric"), Material(2.0e9, nu), mode,
                           volumetric="consistent", **kw)


def gradient(mode):
    if mode == "axisymmetric":                 # u_r = a r, u_z = b z
        return np.array([[3e-3, 0.0], [0.0, -2e-3]])
    return np.array([[3e-3, 1e-3], [-5e-4, -2e-3]])


def exact_stress(m, G):
    return affine_stress(m, G)


def relative_error(m, s, U, theta, which):
    return max(np.abs(s.u[which] - U[which]).max(),
               np.abs(s.theta[which] - theta).max()) / np.abs(U).max()


def traction_problem(m, G):
    """(a) tractions sigma.n on every free face and the point constraints of rigid modes."""
    return traction_patch(m, G, SIDES)[0]


@pytest.mark.parametrize("kind", ["lloyd", "lloyd-fine", "graded", "two-region"])
@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("nu", NUS)
def test_affine_patch_with_tractions_is_exact(kind, mode, nu):
    m = model(kind, mode, nu)
    G = gradient(mode)
    p = traction_problem(m, G)
    s = solve(p)
    U, theta = affine_field(m, G)
    assert relative_error(m, s, U, theta, slice(None)) < 1e-10
    sigma, tr = exact_stress(m, G)
    st = particle_stress(p, s)
    scale = np.abs(sigma).max()
    for k, (a, b) in enumerate([(0, 0), (1, 1), (0, 1)]):
        assert np.abs(st[:, k] - sigma[a, b]).max() < 1e-9 * scale
    if m.axisymmetric:
        expected_tt = 2.0 * m.mu[0] * G[0, 0] + m.lam[0] * tr
        assert np.abs(st[:, 3] - expected_tt).max() < 1e-9 * scale


@pytest.mark.parametrize("kind", ["lloyd", "graded", "two-region"])
@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("nu", NUS)
def test_affine_patch_by_two_constrained_layers_is_exact(kind, mode, nu):
    m = model(kind, mode, nu)
    G = gradient(mode)
    U, theta = affine_field(m, G)
    fixed = neighbours(m, m.face_cell)
    free = np.setdiff1d(np.arange(m.n_particles), fixed)
    assert free.size >= 20
    p = Problem(m)
    p.fix(fixed, "ux", U[fixed, 0])
    p.fix(fixed, "uy", U[fixed, 1])
    p.fix(fixed, "theta", theta)
    assert relative_error(m, solve(p), U, theta, free) < 1e-10


@pytest.mark.parametrize("mode", MODES)
def test_negative_poisson_ratio_keeps_K_positive_definite(mode):
    m = model("lloyd", mode, -0.5)
    K = assemble_stiffness(m)[0].toarray()
    ev = np.linalg.eigvalsh(0.5 * (K + K.T))
    rigid = 1 if mode == "axisymmetric" else 3
    assert np.all(np.abs(ev[:rigid]) < 1e-10 * ev[-1])
    assert ev[rigid] > 1e-8 * ev[-1]


def problem_with_walls(kind, mode, nu):
    p = Problem(model(kind, mode, nu, thickness=0.2))
    p.prescribe("bottom", lambda x: np.column_stack([1e-3 * x[:, 0], -2e-3 * x[:, 0] ** 2]))
    p.roller("right", 5e-4)
    p.roller("left", lambda x: 1e-4 * x[:, 1])
    p.traction("top", lambda x: np.column_stack([1e6 * x[:, 0], -3e6 + 0 * x[:, 0]]))
    return p


@pytest.mark.parametrize("kind", ["lloyd", "two-region"])
@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("nu", [0.0, 0.3, 0.49])
def test_K_is_symmetric_and_equals_matrix_free_forces(kind, mode, nu):
    p = problem_with_walls(kind, mode, nu)
    asm = p.assemble()
    K = asm.K
    assert abs(K - K.T).max() / abs(K).max() < 1e-14
    rng = np.random.default_rng(1)
    for u in (rng.standard_normal(K.shape[0]), np.zeros(K.shape[0])):
        expected = K @ u - asm.f_walls
        assert np.abs(internal_forces(p, u).ravel() - expected).max() <= \
            1e-12 * np.abs(expected).max()
    K0, f0 = assemble_stiffness(p.model)
    u = rng.standard_normal(K0.shape[0])
    assert not f0.any()
    assert np.abs(internal_forces(p.model, u).ravel() - K0 @ u).max() <= \
        1e-12 * np.abs(K0 @ u).max()


@pytest.mark.parametrize("kind", ["lloyd", "two-region"])
@pytest.mark.parametrize("mode", MODES)
def test_rigid_modes_give_zero_force(kind, mode):
    m = model(kind, mode, 0.3)
    N = m.n_particles
    modes = [np.tile([0.0, 1.0, 0.0], N)]
    if mode != "axisymmetric":
        c = np.array([0.3, 0.7])
        modes += [np.tile([1.0, 0.0, 0.0], N),
                  np.column_stack([-(m.x[:, 1] - c[1]), m.x[:, 0] - c[0], np.ones(N)]).ravel()]
    scale = np.abs(internal_forces(m, np.random.default_rng(0).standard_normal(3 * N))).max()
    for r in modes:
        assert np.abs(internal_forces(m, r)).max() < 1e-13 * scale * np.abs(r).max()


def test_lattice_plane_strain_coincides_with_the_seed_law():
    """Face centroids on the line of centres: no correction, the seed's K."""
    t = block("square", 0.125)
    Ks = assemble_stiffness(build_model(t, Material(1.0, 0.3)))[0]
    Kc = assemble_stiffness(build_model(t, Material(1.0, 0.3), volumetric="consistent"))[0]
    assert abs(Ks - Kc).max() < 1e-13 * abs(Ks).max()


def test_unknown_volumetric_law_is_an_error():
    with pytest.raises(ValueError, match="volumetric"):
        build_model(block("square", 0.25), Material(1.0, 0.3), volumetric="exact")


# ------------------------------------------------- walls, rollers, symmetry planes (C10)
def stress_error(m, p, s, G):
    """max |sigma_i - sigma| / |sigma|max over the interior and the boundary particles."""
    sigma, tr = exact_stress(m, G)
    st = particle_stress(p, s)
    err = np.max([np.abs(st[:, k] - sigma[a, b]) for k, (a, b) in
                  enumerate([(0, 0), (1, 1), (0, 1)])], axis=0) / np.abs(sigma).max()
    if m.axisymmetric:
        err = np.maximum(err, np.abs(st[:, 3] - (2.0 * m.mu[0] * G[0, 0] + m.lam[0] * tr))
                         / np.abs(sigma).max())
    boundary = np.zeros(m.n_particles, bool)
    boundary[m.face_cell] = True
    return err[~boundary].max(), err[boundary].max()


@lru_cache(maxsize=None)
def quadrilateral(kind, axi):
    """A quadrilateral with a slanted edge (tags a b c d): wall faces of every direction."""
    from meshing import Lattice, polygon
    x0 = 1.0 if axi else 0.0
    seeding = (RandomSeeding(h=0.08, lloyd=10, seed=4) if kind == "random"
               else Lattice("square", h=0.08))
    pts = [(x0, 0.0), (x0 + 1.0, 0.0), (x0 + 0.7, 1.0), (x0, 0.8)]
    return tessellate(Scene([Region("q", polygon(pts, ("a", "b", "c", "d")), seeding=seeding)]))


@pytest.mark.parametrize("kind", ["lloyd", "graded", "two-region", "square", "slanted",
                                  "slanted-lattice"])
@pytest.mark.parametrize("mode", MODES)
def test_affine_patch_with_walls_is_exact(kind, mode):
    """Walls g = G x on every edge: the affine state and its stress to round-off, interior
    and boundary cells (the target (C10); the centroid g(c_f) leaked about 1 %)."""
    axi = mode == "axisymmetric"
    if kind.startswith("slanted"):
        t = quadrilateral("random" if kind == "slanted" else "lattice", axi)
        tags = ("a", "b", "c", "d")
    else:
        t = block("square", 0.1, x0=1.0 if axi else 0.0) if kind == "square" else tess(kind, axi)
        tags = SIDES
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        m = build_model(t, Material(2.0e9, 0.3), mode, volumetric="consistent")
    G = gradient(mode)
    p = Problem(m)
    for tag in tags:
        p.prescribe(tag, lambda x: x @ G.T)
    s = solve(p)
    U, theta = affine_field(m, G)
    assert relative_error(m, s, U, theta, slice(None)) < 1e-12
    assert max(stress_error(m, p, s, G)) < 1e-11


@pytest.mark.parametrize("mode", MODES)
def test_wall_gradient_given_equals_the_differenced_one(mode):
    m = model("lloyd", mode, 0.3)
    G = gradient(mode)
    p1, p2 = Problem(m), Problem(m)
    for tag in SIDES:
        p1.prescribe(tag, lambda x: x @ G.T)
        p2.prescribe(tag, lambda x: x @ G.T, gradient=G)
    np.testing.assert_allclose(p1.walls().grad, p2.walls().grad, rtol=0, atol=1e-12)
    assert np.abs(solve(p1).u - solve(p2).u).max() < 1e-12 * np.abs(solve(p2).u).max()


@pytest.mark.parametrize("kind", ["lloyd", "graded"])
@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("nu", [0.3, 0.49])
def test_affine_patch_with_symmetry_planes_and_rollers_is_exact(kind, mode, nu):
    """Symmetry planes (bottom, and left in plane modes), rollers with a graded value, a
    wall on top: the shear-free affine state (G diagonal) to round-off."""
    m = model(kind, mode, nu)
    G = np.diag([3e-3, -2e-3])
    p = Problem(m)
    p.symmetry("bottom")
    if m.axisymmetric:
        p.roller("left", lambda x: -G[0, 0] * x[:, 0])
    else:
        p.symmetry("left")
    p.roller("right", lambda x: G[0, 0] * x[:, 0])
    p.prescribe("top", lambda x: x @ G.T)
    s = solve(p)
    U, theta = affine_field(m, G)
    assert relative_error(m, s, U, theta, slice(None)) < 1e-12
    assert max(stress_error(m, p, s, G)) < 1e-11


def test_walls_keep_K_and_the_seed_law():
    """(C10) changes the wall load only: K is the same, and the seed law keeps g(c_f)."""
    G = gradient("plane_strain")
    out = {}
    for law in ("seed", "consistent"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            m = build_model(tess("lloyd", False), Material(2.0e9, 0.3), volumetric=law)
        p1, p2 = Problem(m), Problem(m)
        for tag in SIDES:
            p1.prescribe(tag, lambda x: x @ G.T)
            p2.prescribe(tag, lambda x: x @ G.T, gradient=np.zeros((2, 2)))
        a1, a2 = p1.assemble(), p2.assemble()
        assert abs(a1.K - a2.K).max() == 0.0
        out[law] = np.abs(a1.f - a2.f).max() / np.abs(a2.f).max()
    assert out["seed"] == 0.0
    assert out["consistent"] > 1e-3


def test_scene_walls_with_a_gradient_are_exact_on_random_cells():
    """The gallery's patch_affine scene (walls u = G x all round) on random Lloyd cells: the
    scene passes its gradient to the wall target (C10)."""
    from pathlib import Path

    from dem_static import run_scene
    from dem_static.scene import load_scene
    scene = load_scene(Path(__file__).resolve().parent.parent / "dem_static" / "gallery"
                       / "scenes" / "patch_affine.toml")
    scene["regions"][0]["seeding"] = {"type": "random", "h": 0.1, "lloyd": 10, "seed": 0}
    r = run_scene(scene, write=False)
    G = np.array([[3e-3, 1e-3], [-5e-4, -2e-3]])
    m = r.problem.model
    E = 0.5 * (G + G.T)
    sigma = 2.0 * m.mu[0] * E + m.lam[0] * np.trace(E) * np.eye(2)
    for k, (a, b) in enumerate([(0, 0), (1, 1), (0, 1)]):
        assert np.abs(r.love_weber_stress[:, k] - sigma[a, b]).max() < 1e-9 * np.abs(sigma).max()

"""The one-product assembly K = B^T (w B) against the plain scipy product of the terms'
operators (several scenes, both volumetric laws, every mode), its rows for a subset of
particles, and the volumetric strain operators against their matrix-free forms."""

import warnings

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as sla

from dem_static import Material, Problem, build_model
from dem_static.assembly import assemble_stiffness, assemble_terms
from dem_static.gallery.lattices import block
from dem_static.laws import energy_terms
from dem_static.laws import consistent as cons

SCENES = [("random", "plane_strain", "consistent", 0.3, 0.0),
          ("random", "plane_stress", "seed", 0.3, 1.0),
          ("random", "axisymmetric", "consistent", 0.3, 1.0),
          ("random", "axisymmetric", "seed", 0.0, 1.0),
          ("hex", "plane_strain", "consistent", 0.49, 1.0),
          ("hex", "axisymmetric", "seed", 0.3, 0.0),
          ("square", "plane_strain", "seed", 0.25, 1.0),
          ("square", "axisymmetric", "consistent", 0.0, 0.0)]


def problem(kind, mode, volumetric, nu, beta):
    t = block(kind, 0.08, x0=1.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        m = build_model(t, Material(2.0e9, nu), mode, volumetric=volumetric, beta=beta)
    p = Problem(m)
    p.prescribe("bottom", lambda x: np.column_stack([1e-3 * x[:, 0], -2e-3 * x[:, 0] ** 2]))
    p.roller("left", lambda x: 1e-4 * x[:, 1])
    p.traction("top", (3.0e5, -1.0e6))
    return p


def reference(terms, n):
    """K and f by scipy's generic product of the stacked operators (COO, duplicates)."""
    B = sp.vstack([t.B for t in terms], format="csr")
    w = np.concatenate([np.broadcast_to(t.w, t.n_rows) for t in terms])
    b = np.concatenate([np.broadcast_to(t.b, t.n_rows) for t in terms])
    return (B.T @ sp.diags(w) @ B).tocsr(), B.T @ (w * b)


@pytest.mark.parametrize("scene", SCENES, ids=["-".join(map(str, s)) for s in SCENES])
def test_one_product_equals_the_generic_product(scene):
    p = problem(*scene)
    n = 3 * p.model.n_particles
    K0, f0 = reference(energy_terms(p.model, p.walls()), n)
    K, f = assemble_terms(energy_terms(p.model, p.walls()), n, consume=True)
    assert sla.norm(K - K0) <= 1e-13 * sla.norm(K0)
    assert np.linalg.norm(f - f0) <= 1e-13 * np.linalg.norm(f0)
    assert K.indices.dtype == np.int32 and K.indptr.dtype == np.int32
    assert K.has_sorted_indices and np.all(K.data != 0)
    assert K.nnz == len(set(zip(*K.nonzero())))                    # no duplicate entries
    assert sla.norm(K - K.T) <= 1e-14 * sla.norm(K)


@pytest.mark.parametrize("scene", SCENES[:3], ids=["-".join(map(str, s)) for s in SCENES[:3]])
def test_rows_of_a_subset_of_particles(scene):
    p = problem(*scene)
    m = p.model
    K, f = assemble_stiffness(m, p.walls())
    sub = np.random.default_rng(0).permutation(m.n_particles)[: m.n_particles // 3]
    Ks, fs = assemble_stiffness(m, p.walls(), particles=sub)
    rows = (3 * sub[:, None] + np.arange(3)).ravel()
    assert Ks.shape == (len(rows), K.shape[1]) and Ks.has_sorted_indices
    assert abs(Ks - K[rows]).max() == 0 and np.array_equal(fs, f[rows])


@pytest.mark.parametrize("mode", ["plane_strain", "axisymmetric"])
def test_consistent_strain_operator_is_the_matrix_free_trace(mode):
    p = problem("random", mode, "consistent", 0.3, 1.0)
    m, walls = p.model, p.walls()
    u = np.random.default_rng(2).standard_normal((m.n_particles, 3))
    B = cons.strain_operator(m, walls.faces)
    e = cons.trace(m, walls, u)[0] - cons.wall_strain(m, walls)
    assert B.format == "csr" and B.nnz == len(set(zip(*B.nonzero())))
    assert np.abs(B @ u.ravel() - e).max() <= 1e-12 * np.abs(e).max()


@pytest.mark.parametrize("volumetric", ["consistent", "seed"])
def test_3d_one_product_equals_the_sum_of_the_terms_products(volumetric):
    from dem_static.laws import solid_consistent
    from dem_static.laws.solid import energy_terms as terms3d
    from dem_static import Problem
    from dem_static.solid import build_model3d
    from dem_static.solid.assembly import assemble_stiffness as assemble3d
    from meshing.solid import Random, box
    m = build_model3d(box((0, 0, 0), (1, 1, 1), Random(0.2, lloyd=5)), Material(2.0, 0.3),
                      volumetric=volumetric)
    p = Problem(m)
    p.prescribe("xmin", lambda c: 1e-3 * c[:, [1, 2, 0]])
    p.roller("zmin", 2e-4)
    p.traction("xmax", (0.1, -0.2, 0.3))
    walls = p.walls()
    K0, f0 = 0, 0
    for B, W, b in terms3d(m, walls):          # B^T W B term by term, scipy's products
        W = W if sp.issparse(W) else sp.diags(np.broadcast_to(W, B.shape[0]))
        K0 = K0 + B.T @ W @ B
        f0 = f0 + B.T @ (W @ np.broadcast_to(b, B.shape[0]))
    K, f = assemble3d(m, walls)
    assert sla.norm(K - K0) <= 1e-13 * sla.norm(K0)
    assert np.linalg.norm(f - f0) <= 1e-13 * np.linalg.norm(f0)
    assert K.has_sorted_indices and np.all(K.data != 0)
    sub = np.arange(0, m.n_particles, 3)
    Ks, fs = assemble3d(m, walls, particles=sub)
    rows = (6 * sub[:, None] + np.arange(6)).ravel()
    assert abs(Ks - K[rows]).max() == 0 and np.array_equal(fs, f[rows])
    if volumetric == "consistent":
        u = np.random.default_rng(3).standard_normal((m.n_particles, 6))
        e = solid_consistent.trace(m, walls, u)[0] - solid_consistent.wall_strain(m, walls)
        Be = solid_consistent.strain_operator(m, walls)
        assert np.abs(Be @ u.ravel() - e).max() <= 1e-12 * np.abs(e).max()


@pytest.mark.parametrize("kind", ["hex", "random"])
def test_seed_strain_operator_is_the_matrix_free_strain(kind):
    """The seed law's e_i rows (n.(u_j - u_i) - tau (theta_j - theta_i) per link) against
    e_i from the displacements at the face centroids; on a lattice the interior rows have no
    rotation entries (the faces are centred on their links: tau is round-off, taken as 0)."""
    from dem_static import operators as op
    p = problem(kind, "plane_strain", "seed", 0.3, 0.0)
    m, walls = p.model, p.walls()
    u = np.random.default_rng(4).standard_normal((m.n_particles, 3))

    def at(q, point):
        arm = point - m.x[q]
        return u[q, :2] + u[q, 2:3] * np.stack([-arm[:, 1], arm[:, 0]], 1)

    opening = np.sum(m.n * (at(m.link_j, m.c) - at(m.link_i, m.c)), 1)
    cell = m.face_cell[walls.faces]
    wall = m.face_S[walls.faces] * np.sum(m.face_n[walls.faces] * at(cell, m.face_c[walls.faces]), 1)
    N = m.n_particles
    e = (np.bincount(m.link_i, 0.5 * m.S * opening, N) + np.bincount(m.link_j, 0.5 * m.S * opening, N)
         - np.bincount(cell, wall, N)) / m.V
    B = op.raw_volumetric_strain(m, walls.faces)
    assert np.abs(B @ u.ravel() - e).max() <= 1e-12 * np.abs(e).max()
    edge = np.zeros(N, bool)                      # a boundary cell or one of its neighbours
    edge[m.face_cell] = True
    near = edge[m.link_i] | edge[m.link_j]
    edge[m.link_i[near]] = edge[m.link_j[near]] = True
    interior = np.flatnonzero(~edge)
    rot = B[interior].tocoo().col % 3 == 2
    if kind == "hex":
        assert len(interior) > N // 4 and not rot.any()
    else:
        assert rot.mean() > 0.2

"""The assembly against the generic B^T diag(w) B, the optional PARDISO backend (its clean
error when pypardiso is missing) and solver="auto". No timings (verification/bench_backends.py)."""

import sys

import numpy as np
import pytest
import scipy.sparse as sp

from dem_static import Material, Problem, SolverError, build_model, solve
from dem_static.assembly import assemble_terms
from dem_static.gallery.lattices import square_lattice
from dem_static.laws import energy_terms
from dem_static.solvers import BACKENDS, choose, pardiso, predicted_costs
from meshing import RandomSeeding, Region, Scene, rectangle, tessellate


def problem(mode="plane_strain", nu=0.3, volumetric="consistent", random=True):
    if random:
        tess = tessellate(Scene([Region("b", rectangle(0.5, 0.0, 1.5, 1.0),
                                        seeding=RandomSeeding(h=0.12, lloyd=1, seed=3))]))
    else:
        tess = square_lattice(8, 8, 0.125, x0=0.5)
    p = Problem(build_model(tess, Material(1.0e6, nu), mode, volumetric=volumetric))
    p.prescribe("bottom", lambda x: np.stack([1e-3 * x[:, 0], 2e-3 + 0 * x[:, 1]], 1))
    p.roller("left", 1e-3)
    p.traction("top", (1.0e2, -1.0e3))
    return p


@pytest.mark.parametrize("mode", ["plane_strain", "plane_stress", "axisymmetric"])
@pytest.mark.parametrize("volumetric", ["seed", "consistent"])
def test_assembly_equals_the_generic_product(mode, volumetric):
    p = problem(mode, 0.3, volumetric)
    terms = energy_terms(p.model, p.walls())
    B = sp.vstack([t.B for t in terms], format="csr")
    w = np.concatenate([np.broadcast_to(t.w, t.n_rows) for t in terms])
    b = np.concatenate([np.broadcast_to(t.b, t.n_rows) for t in terms])
    K0, f0 = (B.T @ sp.diags(w) @ B).tocsr(), B.T @ (w * b)
    K, f = assemble_terms(terms, 3 * p.model.n_particles)
    assert K.indices.dtype == np.int32 and K.has_sorted_indices
    assert abs(K - K0).max() <= 1e-13 * abs(K0).max()
    assert np.abs(f - f0).max() <= 1e-13 * np.abs(f0).max()


def test_pardiso_missing_is_one_clear_error(monkeypatch):
    monkeypatch.setitem(sys.modules, "pypardiso", None)        # import fails
    assert not pardiso.available()
    with pytest.raises(SolverError, match="pip install"):
        solve(problem(random=False), "pardiso")


def test_auto_never_picks_pardiso_when_mkl_does_not_load(monkeypatch):
    """pypardiso installed but its MKL library missing (a venv over a system install):
    solver="auto" falls back to SuperLU or AMG instead of failing."""
    def broken():
        raise SolverError("solver 'pardiso' needs the optional package pypardiso "
                          "(Shared library mkl_rt not found)")
    monkeypatch.setattr(pardiso, "_solver_class", broken)
    monkeypatch.setattr(pardiso, "installed", lambda: True)
    monkeypatch.setattr("dem_static.solvers.predicted_costs",
                        lambda model: dict(direct=2.0, pardiso=0.1, amg=1.0))
    p = problem(random=False)
    assert not pardiso.available()
    assert choose(p.model) == "amg"
    assert solve(p).info["solver"] == "amg"


@pytest.mark.skipif(not pardiso.available(), reason="pypardiso not installed")
def test_pardiso_agrees_with_superlu():
    p = problem()
    a, b = solve(p, "direct"), solve(p, "pardiso")
    assert b.info["solver"] == "pardiso" and b.info["relative_residual"] < 1e-10
    assert np.abs(a.vector - b.vector).max() <= 1e-9 * np.abs(a.vector).max()


def test_auto_is_the_default_and_picks_by_cost(monkeypatch):
    p = problem(random=False)
    sol = solve(p)
    assert sol.info["solver"] in BACKENDS and sol.info["relative_residual"] < 1e-8
    assert choose(p.model) == "direct"           # 64 particles: SuperLU is cheapest
    c = predicted_costs(p.model)
    assert c["direct"] < c["amg"]
    from dem_static import limits
    monkeypatch.setattr(limits, "available_memory", lambda: int(1e6))   # no room: amg
    monkeypatch.setattr("dem_static.solvers.check_memory",
                        lambda *a, **k: limits.check_memory(*a, available=1e6, **k))
    assert choose(p.model) == "amg"

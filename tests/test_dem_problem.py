"""Boundary conditions, loads, rigid-mode detection and the solvers."""

import numpy as np
import pytest

from dem_static import (Material, Problem, SolverError, UnconstrainedModelError, build_model,
                        free_rigid_modes, internal_forces, solve)
from dem_static.gallery.lattices import block, square_lattice


def model(mode="plane_strain", nu=0.25, kind="square", h=0.1):
    return build_model(block(kind, h, x0=1.0 if mode == "axisymmetric" else 0.0),
                       Material(1.0e6, nu), mode)


def test_unconstrained_plane_model_names_every_free_mode():
    p = Problem(model())
    with pytest.raises(UnconstrainedModelError,
                       match=r"translation along x; translation along y; rotation about "
                             r"\(0\.5, 0\.5\)"):
        solve(p)


def test_partially_constrained_models_name_the_remaining_modes():
    m = model()
    p = Problem(m)
    p.roller("bottom")
    assert free_rigid_modes(p) == ["translation along x"]
    p = Problem(m)
    p.roller("left")
    assert free_rigid_modes(p) == ["translation along y"]
    p = Problem(m)
    corner = int(np.argmin(np.hypot(*m.x.T)))
    p.fix(corner, "ux")
    p.fix(corner, "uy")
    x, y = m.x[corner]
    assert free_rigid_modes(p) == [f"rotation about ({x:.6g}, {y:.6g})"]
    p.fix(corner, "theta")                       # a rotation DOF holds the rigid rotation
    assert free_rigid_modes(p) == []
    p = Problem(m)
    p.fix(corner, "uy")
    p.fix(corner, "theta")
    assert free_rigid_modes(p) == ["translation along x"]


def test_axisymmetric_rigid_mode_is_the_translation_along_z_only():
    m = model("axisymmetric")
    with pytest.raises(UnconstrainedModelError, match="translation along z$|translation along z "):
        solve(Problem(m))
    p = Problem(m)
    p.fix(0, "uy")
    assert free_rigid_modes(p) == []
    p = Problem(m)
    p.roller("right")                            # a roller on r = const leaves z free
    assert free_rigid_modes(p) == ["translation along z"]


def test_two_disconnected_bodies_are_checked_separately():
    a, b = square_lattice(3, 3, 1.0), square_lattice(3, 3, 1.0, x0=10.0)
    t = a.replace(seeds=np.vstack([a.seeds, b.seeds]), region=np.zeros(18, int),
                  area=np.concatenate([a.area, b.area]),
                  cell_r_area=np.concatenate([a.cell_r_area, b.cell_r_area]),
                  link_cells=np.vstack([a.link_cells, b.link_cells + 9]),
                  link_length=np.concatenate([a.link_length, b.link_length]),
                  link_centroid=np.vstack([a.link_centroid, b.link_centroid]),
                  face_cell=np.concatenate([a.face_cell, b.face_cell + 9]),
                  face_tag=np.concatenate([a.face_tag, b.face_tag]),
                  face_length=np.concatenate([a.face_length, b.face_length]),
                  face_centroid=np.vstack([a.face_centroid, b.face_centroid]),
                  face_normal=np.vstack([a.face_normal, b.face_normal]),
                  face_distance=np.concatenate([a.face_distance, b.face_distance]))
    p = Problem(build_model(t, Material(1.0, 0.2)))
    p.fix(np.arange(9), "ux")
    p.fix(np.arange(9), "uy")                    # the first body is held, the second is not
    assert free_rigid_modes(p) == ["translation along x", "translation along y",
                                   "rotation about (11.5, 1.5)"]


def test_solution_is_in_equilibrium_with_the_loads():
    m = model(kind="random")
    p = Problem(m)
    p.prescribe("bottom", (0.0, 0.0))
    p.traction("top", lambda x: np.column_stack([1e3 * x[:, 0], np.full(len(x), -2e3)]))
    p.pressure("right", 500.0)
    p.body_force("block", (0.0, -9.81e3))
    p.point_force(7, (10.0, 20.0), torque=3.0)
    s = solve(p)
    assert s.info["relative_residual"] < 1e-12
    loads = p.loads.reshape(-1, 3)
    np.testing.assert_allclose(internal_forces(p, s.vector), loads, atol=1e-9 * np.abs(loads).max())
    # global balance: the wall reactions carry the whole load
    assert np.sum(loads[:, 1]) == pytest.approx(-2e3 * 1.0 - 9.81e3 * 1.0 + 20.0, rel=1e-12)
    assert np.sum(loads[:, 0]) == pytest.approx(1e3 * 0.5 - 500.0 + 10.0, rel=1e-12)


def test_prescribed_point_values_are_imposed():
    p = Problem(model())
    p.fix([0, 5], "ux", [1e-3, 2e-3])
    p.fix([0, 5], "uy", 0.0)
    p.fix(3, "theta", 1e-4)
    s = solve(p)
    assert s.u[0, 0] == 1e-3 and s.u[5, 0] == 2e-3 and s.theta[3] == 1e-4


def test_zero_load_gives_zero_solution_and_defined_residual():
    p = Problem(model())
    p.prescribe("left", (0.0, 0.0))
    s = solve(p)
    assert not s.u.any() and not s.theta.any()
    assert s.info["relative_residual"] == 0.0
    for key in ("iterations", "setup_time", "solve_time", "assemble_time", "solver"):
        assert key in s.info


@pytest.mark.parametrize("mode", ["plane_strain", "axisymmetric"])
def test_direct_and_amg_agree(mode):
    p = Problem(model(mode, kind="random"))
    p.prescribe("bottom", (0.0, 0.0))
    p.traction("top", (1e3, -2e3))
    direct = solve(p)
    amg = solve(p, "amg", tol=1e-12)
    assert amg.info["iterations"] > 0
    scale = np.abs(direct.vector).max()
    assert np.abs(amg.vector - direct.vector).max() < 1e-8 * scale
    assert amg.info["relative_residual"] < 1e-9


def test_solver_errors():
    p = Problem(model())
    p.prescribe("bottom", (0.0, 0.0))
    p.traction("top", (1e3, -2e3))
    # max_coarse=10: a real hierarchy (the default 300 makes this 300-DOF model one exact
    # coarse solve, which converges to round-off in one iteration)
    with pytest.raises(SolverError, match="no convergence after 2 iterations"):
        solve(p, "amg", tol=1e-14, maxiter=2, max_coarse=10)
    with pytest.raises(ValueError, match="unknown solver"):
        solve(p, "cholmod")

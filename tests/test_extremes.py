"""Numerical behaviour at the extremes (verification/extremes.py has the full studies).

Each test pins one behaviour: it works with a measured accuracy, it warns, or it raises a
clear error (memory refusal, nearly incompressible, seeds at the axis, ill-conditioned but
backward-stable direct solves).
"""

import math

import warnings

import numpy as np
import pytest

from dem_static import Material, Problem, SolverError, build_model, solve
from dem_static import limits
from dem_static.gallery.lattices import block
from meshing import Region, Scene, rectangle, tessellate
from verification.extremes import (AxisLattice, JitteredLattice, _shell_tess,
                                   _two_region_scene, block_problem, condition, patch_error,
                                   stiffness_spectrum_unconstrained)
from verification.lame import lame_run


# ------------------------------------------------------------------ memory limits
def test_memory_estimate_grows_and_direct_costs_more_than_amg():
    sizes = [10**3, 10**4, 10**5, 10**6]
    for solver in ("direct", "amg"):
        est = [limits.estimate_memory(n, "plane_strain", solver) for n in sizes]
        assert all(b > a for a, b in zip(est, est[1:]))
    for n in sizes[1:]:
        assert limits.estimate_memory(n, "plane_strain", "direct") > \
            limits.estimate_memory(n, "plane_strain", "amg")
    # the direct factors grow faster than N
    d = [limits.estimate_memory(n, "plane_strain", "direct") - limits.BASE_BYTES
         for n in (10**5, 10**6)]
    assert d[1] / d[0] > 10.5
    assert limits.estimate_memory(10**5, "axisymmetric", "amg") >= \
        limits.estimate_memory(10**5, "plane_strain", "amg")


def test_memory_estimate_matches_the_measured_peak_of_a_small_run():
    """1e4-particle block, amg, measured peak of the pipeline (in this process the peak may
    already be higher: only the estimate's order of magnitude is checked here)."""
    est = limits.estimate_memory(10_000, "plane_strain", "amg")
    assert 0.1e9 < est < 0.5e9


def test_check_memory_refuses_up_front_with_the_estimate():
    with pytest.raises(MemoryError, match=r"needs about [\d.]+ GB, this machine has 8\.0 GB"):
        limits.check_memory(10**8, "plane_strain", "direct", available=8e9)
    with pytest.raises(MemoryError, match="solver='amg' needs about"):
        limits.check_memory(2 * 10**6, "plane_strain", "direct", available=25e9)
    assert limits.check_memory(1000, "plane_strain", "amg", available=8e9) == \
        limits.estimate_memory(1000, "plane_strain", "amg")
    assert limits.check_memory(10**9, available=0) > 0          # unknown memory: no check
    assert limits.available_memory() > 0


@pytest.mark.parametrize("kw", [dict(mode="4d"), dict(solver="cg"), dict(n_particles=-1)])
def test_memory_estimate_rejects_bad_input(kw):
    args = dict(n_particles=10, mode="plane_strain", solver="direct") | kw
    with pytest.raises(ValueError):
        limits.estimate_memory(**args)


def test_solve_refuses_a_problem_too_large_for_the_memory(monkeypatch):
    monkeypatch.setattr(limits, "available_memory", lambda: 1e6)     # a 1 MB machine
    p = block_problem(block("square", 0.25), 0.3)
    with pytest.raises(MemoryError, match="needs about"):
        solve(p)


# ------------------------------------------------------------------ Poisson's ratio
@pytest.mark.parametrize("nu", [0.5, 0.50001, -1.0, float("nan")])
def test_poisson_ratio_out_of_range_raises(nu):
    with pytest.raises(ValueError, match=r"nu must be a finite number in \(-1, 0.5\)"):
        Material(1.0, nu)


@pytest.mark.parametrize("nu", [0.49, 0.499, 0.4999])
def test_nearly_incompressible_is_exact_on_lattices(nu):
    """Square lattice, interior affine to round-off even at nu = 0.4999 (5e-14 measured)."""
    assert patch_error(block("square", 0.1), nu)[0] < 1e-12


def test_nearly_incompressible_condition_grows_as_one_over_one_minus_two_nu():
    t = block("random", 0.1, lloyd=5)
    c = [condition(block_problem(t, nu))[0] for nu in (0.49, 0.4999)]
    # lambda / mu grows 100x; measured 5.0e3 -> 4.5e5
    assert 50 < c[1] / c[0] < 200


def test_nearly_incompressible_irregular_cells_lose_accuracy_with_the_seed_law():
    """Lloyd cells, the seed's law: the patch-test error grows with lambda/mu (measured 7e-4
    at nu = 0.3, 8.6e-3 at 0.49, 4.6e-2 at 0.4999, h = 0.05): the volumetric consistency
    error of irregular cells multiplied by lambda. The consistent law (the default) is exact."""
    t = block("random", 0.05, lloyd=5)
    e = [patch_error(t, nu, irregular=False, volumetric="seed")[0] for nu in (0.3, 0.49, 0.4999)]
    assert e[0] < 2e-3
    assert e[1] > 5 * e[0] and e[2] > 3 * e[1]
    assert e[2] < 0.1
    c = [patch_error(t, nu, irregular=False)[0] for nu in (0.3, 0.49, 0.4999)]
    assert max(c) < 1e-9


def test_nearly_incompressible_on_irregular_cells_warns_with_the_seed_law():
    with pytest.warns(UserWarning, match="incompressible"):
        build_model(block("random", 0.1, lloyd=5), Material(1.0e9, 0.4999), "plane_strain",
                    volumetric="seed")


@pytest.mark.parametrize("nu", [-0.5, -0.9])
def test_negative_poisson_ratio_is_convex_and_accurate(nu):
    m = build_model(block("random", 0.1, lloyd=5), Material(1.0e9, nu), "plane_strain")
    ev = stiffness_spectrum_unconstrained(m)
    assert ev[0] > -1e-12                                # positive semi-definite
    assert np.sum(np.abs(ev) < 1e-10) == 3               # exactly the rigid modes
    assert patch_error(block("square", 0.1), nu)[0] < 1e-12
    r = lame_run(mesh="lattice", h=0.04, nu=nu)
    assert r["u_error"] < 1e-3 and r["stress_mean_error"] < 1e-3


# ------------------------------------------------------------------ thin shells
@pytest.mark.parametrize("hr", [1e-2, 1e-4])
def test_thin_cylindrical_shell_membrane_answer(hr):
    """Lame tube with b/a -> 1, 4 layers: exact to 1e-6, direct residual grows as (R/h)^2
    (measured 3e-11 at h/R = 1e-2, 2.4e-7 at 1e-4) but stays far below the error."""
    R, h = 1.0, hr
    tess = _shell_tess(R, h, 4 * h, 4)
    r = lame_run(a=R - h / 2, b=R + h / 2, H=4 * h, tess=tess, nu=0.3, p=1.0e3)
    assert r["u_error"] < 2e-6
    assert r["residual"] < 1e-5


def test_thin_shell_edge_load_bending_answer():
    """h/R = 1e-3, nu = 0, 8 layers: u_r at the loaded edge against Q0 / (2 beta^3 D)
    (measured +0.019 %)."""
    R, h, E = 1.0, 1e-3, 1.0e9
    bl = 3.0 ** 0.25 / math.sqrt(R * h)
    tess = _shell_tess(R, h, 6.0 / bl, 8)
    m = build_model(tess, Material(E, 0.0), "axisymmetric")
    p = Problem(m)
    p.traction("bottom", (1.0 / h, 0.0))
    p.roller("top", 0.0)
    s = solve(p)
    z = m.x[:, 1]
    first = np.isclose(z, z.min())
    w = np.mean(s.u[first, 0])
    w_exact = 1.0 / (2 * bl ** 3 * E * h ** 3 / 12) * math.exp(-bl * z.min()) * math.cos(bl * z.min())
    assert abs(w / w_exact - 1) < 2e-3
    assert s.info["relative_residual"] < 1e-7


# ------------------------------------------------------------------ stiffness contrast
@pytest.mark.parametrize("lattice", [True, False])
def test_stiffness_contrast_1e6_across_a_found_interface(lattice):
    tess = tessellate(_two_region_scene("series", 0.1, lattice))
    assert np.sum(tess.link_tag >= 0) > 0                        # meshing found it
    E1, E2, sigma = 1.0e6, 1.0e12, 1.0e3
    m = build_model(tess, {"soft": Material(E1, 0.0), "stiff": Material(E2, 0.0)},
                    "plane_stress")
    p = Problem(m)
    p.roller("left", 0.0)
    p.traction("right", (sigma, 0.0))
    p.fix(int(np.argmin(np.hypot(*(m.x - [0.5, 0.25]).T))), "uy")
    s = solve(p)
    x = m.x[:, 0]
    exact = np.where(x < 0.5, sigma * x / E1, sigma * (0.5 / E1 + (x - 0.5) / E2))
    assert np.abs(s.u[:, 0] - exact).max() < 1e-7 * exact.max()
    assert s.info["relative_residual"] < 1e-6
    # amg: converges (h = 0.05: 13 iterations) or stalls (h = 0.1: CG residual 1e3 after
    # 1000 iterations) - either right or a SolverError, never a silent wrong answer
    try:
        amg = solve(p, solver="amg", tol=1e-8, maxiter=200)
    except SolverError as err:
        assert "no convergence" in str(err)
    else:
        assert np.abs(amg.u[:, 0] - exact).max() < 1e-5 * exact.max()


# ------------------------------------------------------------------ jittered seeds
def test_seeds_jittered_by_1e_9_drop_their_tiny_faces_and_still_pass_the_patch_test():
    scene = Scene([Region("block", rectangle(0, 0, 1, 1),
                          seeding=JitteredLattice(h=0.1, amplitude=1e-9))])
    tess = tessellate(scene)
    assert tess.stats["dropped_links"] > 0
    assert tess.link_length.min() > 0.5 * 0.1                    # no sliver faces left
    err, n_free, res = patch_error(tess, 0.3, irregular=False)
    assert n_free > 20 and err < 1e-9 and res < 1e-12


def test_seeds_jittered_above_the_face_tolerance_keep_tiny_faces_and_work():
    scene = Scene([Region("block", rectangle(0, 0, 1, 1),
                          seeding=JitteredLattice(h=0.1, amplitude=1e-5))])
    tess = tessellate(scene)
    assert tess.link_length.min() < 1e-4 * 0.1
    err, _, res = patch_error(tess, 0.3, irregular=False)
    assert err < 1e-6 and res < 1e-12


# ------------------------------------------------------------------ the axis
def _rod(delta, h=0.1):
    return Scene([Region("rod", rectangle(0, 0, 1.0, 0.3, tags=("bottom", "outer", "top",
                                                                  "axis")),
                         seeding=AxisLattice(h=h, delta=delta))])


def test_seed_on_the_axis_is_a_clear_error():
    tess = tessellate(_rod(0.0))
    with pytest.raises(ValueError, match="h_f <= 0|r = x > 0"):
        build_model(tess, Material(1.0e9, 0.3), "axisymmetric")


def _rod_error(delta, volumetric="seed"):
    tess = tessellate(_rod(delta))
    m = build_model(tess, Material(1.0e9, 0.3), "axisymmetric", volumetric=volumetric)
    p = Problem(m)
    p.pressure("outer", 1.0e6)
    p.roller("bottom", 0.0)
    p.roller("top", 0.0)
    s = solve(p)
    A = -1.0e6 * 1.3 * 0.4 / 1.0e9
    return np.max(np.abs(s.u[:, 0] - A * m.x[:, 0])) / abs(A), s.info["relative_residual"]


def test_seed_next_to_the_axis_solves_but_loses_accuracy():
    """u_r = A r is exact with the first column at r = h/2; with it at r = 1e-6 h the solve
    is fine (residual ~1e-14) but u_r is off by several % of u_r(outer): the seed's law.
    The consistent law (r-weighted Green-Gauss trace, cell hoop law) is exact there too."""
    e_reg, _ = _rod_error(0.5)
    e_near, res = _rod_error(1e-6)
    assert e_reg < 1e-12
    assert res < 1e-10
    assert e_near > 0.01
    assert _rod_error(1e-6, "consistent")[0] < 1e-10


def test_seed_next_to_the_axis_warns_with_the_seed_law_only():
    tess = tessellate(_rod(1e-6))
    with pytest.warns(UserWarning, match="axis"):
        build_model(tess, Material(1.0e9, 0.3), "axisymmetric", volumetric="seed")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        build_model(tess, Material(1.0e9, 0.3), "axisymmetric")


def test_very_thin_shell_is_not_reported_singular():
    R, h = 1.0, 1e-5
    tess = _shell_tess(R, h, 4 * h, 4)
    r = lame_run(a=R - h / 2, b=R + h / 2, H=4 * h, tess=tess, nu=0.3, p=1.0e3)
    assert r["u_error"] < 1e-3


def test_very_thin_shell_solve_is_backward_stable():
    """What the check above throws away: SuperLU's answer at h/R = 1e-5 is right."""
    from verification.extremes import raw_direct
    from verification.lame import exact
    R, h = 1.0, 1e-5
    p = Problem(build_model(_shell_tess(R, h, 4 * h, 4), Material(1.0e9, 0.3), "axisymmetric"))
    p.pressure("inner", 1.0e3)
    p.roller("bottom", 0.0)
    p.roller("top", 0.0)
    u, res, backward = raw_direct(p)
    ue = exact(p.model.x[:, 0], R - h / 2, R + h / 2, 1.0e3, 1.0e9, 0.3)[0]
    assert backward < 1e-14
    assert res > 1e-6                                     # what trips solve()'s check
    assert np.max(np.abs(u[:, 0] - ue)) / ue.max() < 1e-3

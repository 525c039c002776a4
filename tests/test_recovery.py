"""Recovered stresses, surface stresses, stress_at, the ZZ error estimate and its
effectivity, and the adaptive run (dem_static/recovery.py, dem_static/scene/adapt.py)."""

import json
import warnings
from functools import lru_cache

import numpy as np
import pytest

from dem_static import Material, build_model, run_scene, solve
from dem_static.gallery import scene_path
from dem_static.gallery.lattices import affine_stress, block, traction_patch
from dem_static.recovery import (OutsideError, recover, stress_at, surface_stress)
from dem_static.scene.adapt import run_adaptive
from dem_static.scene.parse import validate_scene
from dem_static.scene.run import Stages, run_spec
from dem_static.scene.spec import load_scene
from verification.effectivity import cantilever_case, lame_case, lame_stress

SIDES = ("bottom", "right", "top", "left")


@lru_cache(maxsize=None)
def lloyd(axi):
    return block("random", 0.1, x0=1.0 if axi else 0.0, lloyd=10, seed=4)


def model(mode):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return build_model(lloyd(mode == "axisymmetric"), Material(2.0e9, 0.3), mode)


def affine_problem(m):
    """Tractions of the affine field's constant stress on every side, rigid modes fixed."""
    G = (np.array([[3e-3, 0.0], [0.0, -2e-3]]) if m.axisymmetric
         else np.array([[3e-3, 1e-3], [-5e-4, -2e-3]]))
    p, sigma, _, _ = traction_patch(m, G, SIDES)
    tr = affine_stress(m, G)[1]
    hoop = 2 * m.mu[0] * G[0, 0] + m.lam[0] * tr
    exact = [sigma[0, 0], sigma[1, 1], sigma[0, 1]] + ([hoop] if m.axisymmetric else [])
    return p, np.array(exact)


def inside_points(m, n=200, seed=0):
    """Random points of the block, off its edges."""
    rng = np.random.default_rng(seed)
    lo, hi = m.cell_vertices.min(0), m.cell_vertices.max(0)
    return lo + 0.02 + rng.random((n, 2)) * (hi - lo - 0.04)


@pytest.mark.parametrize("mode", ["plane_strain", "plane_stress", "axisymmetric"])
def test_patch_affine_displacement_recovered_exactly(mode):
    """Affine displacement on Lloyd cells: the particle stresses are the constant exact
    stress, and so is the recovered field at the seeds, on the surface and anywhere."""
    m = model(mode)
    p, exact = affine_problem(m)
    s = solve(p)
    rec = recover(p, s)
    scale = np.abs(exact).max()
    assert np.abs(rec.raw - exact).max() / scale < 1e-10
    assert np.abs(rec.stress - exact).max() / scale < 1e-10
    assert np.abs(surface_stress(p, rec) - exact).max() / scale < 1e-10
    assert np.abs(stress_at(p, rec, inside_points(m)) - exact).max() / scale < 1e-10
    assert rec.estimate / np.sqrt(rec.energy.sum()) < 1e-10


def linear_field(m):
    """A linear stress field sigma(x) with every component of the model's mode."""
    nc = 4 if m.axisymmetric else 3
    coef = np.arange(1.0, 1.0 + 3 * nc).reshape(3, nc)
    return lambda x: coef[0] + x[:, :1] * coef[1] + x[:, 1:] * coef[2]


@pytest.mark.parametrize("mode", ["plane_strain", "axisymmetric"])
def test_patch_linear_stress_field_recovered_exactly(mode):
    """Cell averages of a linear stress field (its values at the w-centroids): the plain fit
    (no boundary rows: the field does not meet the problem's tractions) reproduces the
    field exactly at the seeds, at boundary particles (ZZ rule), at the face centroids and
    at any point."""
    m = model(mode)
    p, _ = affine_problem(m)
    field = linear_field(m)
    rec = recover(p, None, sigma=field(m.weight_centroid), traction=False)
    scale = np.abs(field(m.x)).max()
    assert np.abs(rec.stress - field(m.x)).max() / scale < 1e-10
    assert np.abs(rec.evaluate(m.face_cell, m.face_c) - field(m.face_c)).max() / scale < 1e-10
    pts = inside_points(m)
    assert np.abs(stress_at(p, rec, pts) - field(pts)).max() / scale < 1e-10
    assert rec.boundary.sum() > 0 and np.all(rec.indicator < 1e-20 * rec.energy.max())


@pytest.mark.parametrize("mode", ["plane_strain", "axisymmetric"])
def test_boundary_rows_keep_a_linear_field_exact(mode):
    """(R2') with boundary rows that the linear field meets (V_f . sigma(c_f) = t_f on every
    free and roller face): the fit, the boundary patches included, is still exact; rows the
    field does not meet move the boundary fits (so the rows are used)."""
    from dem_static.recovery import fit, traction_rows

    m = model(mode)
    p, _ = affine_problem(m)
    field = linear_field(m)
    faces, V, _ = traction_rows(p)
    assert len(faces) > 0
    t = np.sum(V * field(m.face_c[faces]), 1)
    sigma = field(m.weight_centroid)
    c = fit(m, sigma, rows=(faces, V, t), weight=10.0)
    plain = fit(m, sigma)
    assert np.abs(c - plain).max() < 1e-9 * np.abs(plain).max()
    moved = fit(m, sigma, rows=(faces, V, t + 1.0), weight=10.0)
    touched = np.unique(m.face_cell[faces])
    assert np.abs(moved - plain)[touched].max() > 1e-3


def test_stress_at_outside_is_a_clear_error():
    m = model("plane_strain")
    p, _ = affine_problem(m)
    rec = recover(p, solve(p))
    with pytest.raises(OutsideError, match=r"1 point\(s\) outside the body, first \(1.5, 0.5\)"):
        stress_at(p, rec, [[0.5, 0.5], [1.5, 0.5]])


@lru_cache(maxsize=None)
def lame(mode, h):
    return lame_case(mode, h)


@pytest.mark.parametrize("mode,h", [("axisymmetric", 0.016), ("plane_strain", 0.08)])
def test_effectivity_lame(mode, h):
    """Measured (verification/results/effectivity.md): 0.94 axisymmetric, 1.29 plane strain
    at these sizes; band 0.5-2."""
    r = lame(mode, h)
    assert 0.5 < r["effectivity"] < 2.0


def test_effectivity_cantilever():
    """Measured 0.72 at h = 0.2 (108 particles); band 0.5-2."""
    r = cantilever_case(0.2)
    assert 0.5 < r["effectivity"] < 2.0


def test_stress_at_lame():
    """The recovered field at random points of the Lamé section (1012 graded Lloyd cells,
    axisymmetric): within 6e-3 p of the exact stress everywhere (measured 5.7e-3 at the
    seeds), and twice more accurate than the raw value of the cell holding each point."""
    r = lame("axisymmetric", 0.008)
    prob, rec = r["_problem"], r["_rec"]
    rng = np.random.default_rng(1)
    pts = np.column_stack([1.0 + rng.random(400), 0.5 * rng.random(400)])
    s = stress_at(prob, rec, pts)
    ex = lame_stress("axisymmetric", pts)
    err = np.abs(s - ex).max(1) / 1.0e6
    from dem_static.recovery import locate
    raw = np.abs(rec.raw[locate(prob.model, pts)] - ex).max(1) / 1.0e6
    assert err.max() < 6e-3
    assert np.sqrt(np.mean(err ** 2)) < 0.5 * np.sqrt(np.mean(raw ** 2))


def test_bore_hoop_recovered_beats_raw():
    """Surface hoop stress at r = a: the raw first-cell average is off by the gradient times
    h/2 (first order: 3.3e-2, 1.6e-2 p); the recovered surface stress is 2.0e-3, 2.4e-3 p."""
    coarse, fine = lame("axisymmetric", 0.016), lame("axisymmetric", 0.008)
    for r in (coarse, fine):
        assert r["bore_recovered"] < r["bore_raw"] / 6
    assert fine["bore_raw"] < 0.6 * coarse["bore_raw"]
    assert fine["bore_recovered"] < 3e-3


def test_scene_outputs_recovered_fields(tmp_path):
    npz = tmp_path / "lame.npz"
    r = run_scene(scene_path("lame"), npz=str(npz), vtk=str(tmp_path / "lame.vtu"))
    s = r.summary
    assert s["error"]["percent"] > 0 and set(s["error"]["regions"]) == {"wall"}
    assert s["recovered"]["von_mises"]["surface"]
    est = s["sections"]["axial"]["estimate"]
    assert est["N"] < 1e-3 * abs(s["sections"]["axial"]["N"])
    data = np.load(npz)
    assert data["recovered_stress"].shape == (s["particles"], 4)
    assert data["surface_stress"].shape == (s["free_faces"], 4)
    assert json.loads(str(data["summary"]))["error"]["percent"] == pytest.approx(
        s["error"]["percent"])
    import pyvista as pv
    faces = pv.read(str(tmp_path / "lame.faces.vtu"))
    assert "surface_stt" in faces.cell_data and faces.n_cells == s["free_faces"]
    assert "recovered_stt" in pv.read(str(tmp_path / "lame.vtu")).cell_data


def random_scene():
    return {"mode": "plane_stress", "materials": {"s": {"E": 1e9, "nu": 0.3}},
            "regions": [{"name": "plate", "material": "s", "boundary": [
                {"type": "segment", "start": [1, 0], "end": [3, 0], "tag": "bottom"},
                {"type": "segment", "start": [3, 0], "end": [3, 3], "tag": "right"},
                {"type": "segment", "start": [3, 3], "end": [0, 3], "tag": "top"},
                {"type": "segment", "start": [0, 3], "end": [0, 1], "tag": "left"},
                {"type": "arc", "center": [0, 0], "radius": 1, "start_deg": 90,
                 "end_deg": 0, "tag": "hole"}],
                "seeding": {"type": "random", "h": 0.4, "lloyd": 5}}],
            "bcs": [{"tag": "bottom", "type": "roller"}, {"tag": "left", "type": "roller"},
                    {"tag": "right", "type": "traction", "t": [1e6, 0.0]}]}


def test_target_error_random_seeding_refines_where_needed():
    steps = []
    r = run_scene(random_scene(), write=False, target_error=2.0, on_step=steps.append)
    a = r.summary["adapt"]
    assert a["converged"] and a["steps"][-1]["percent"] <= 2.0 and len(steps) >= 2
    assert steps[0]["percent"] > 2.0
    assert [s["particles"] for s in steps] == sorted(s["particles"] for s in steps)
    # refined around the hole: the smallest cells are at r < 1.5
    m = r.problem.model
    small = m.A < np.quantile(m.A, 0.1)
    assert np.median(np.hypot(*m.x[small].T)) < 1.5


def test_target_error_cap_message():
    spec = validate_scene(load_scene(scene_path("lame")), "lame", check_outputs=False)
    r = run_adaptive(spec, 1e-6, False, 0.0, run_spec, Stages, max_steps=2)
    a = r.summary["adapt"]
    assert not a["converged"] and len(a["steps"]) == 2
    assert "not reached after 2 steps (the cap)" in a["message"]
    change = r.summary["sections"]["axial"]["change"]
    assert 0 < change["M"] < 1e-3 * abs(r.summary["sections"]["axial"]["M"])
    assert a["steps"][1]["particles"] > a["steps"][0]["particles"]


def test_cli_target_error(capsys):
    from dem_static.cli import main
    assert main(["run", str(scene_path("lame")), "--target-error", "0.1", "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "adapt step 1: 200 particles" in out and "adapt: estimate" in out
    assert main(["run", str(scene_path("lame")), "--target-error", "-1", "--quiet"]) == 2


def test_surface_stress_keeps_the_exact_traction():
    """sigma n = -p n on the pressurised bore, sigma_rz = 0 on the rollers (exactly), the
    recovered hoop stress there."""
    r = lame("axisymmetric", 0.016)
    prob, rec = r["_problem"], r["_rec"]
    bore = surface_stress(prob, rec, prob.faces("inner"))
    assert np.abs(bore[:, 0] + 1.0e6).max() < 1e-9 * 1.0e6 and np.abs(bore[:, 2]).max() < 1e-3
    roll = surface_stress(prob, rec, prob.faces("bottom"))
    assert np.abs(roll[:, 2]).max() < 1e-9 * 1.0e6
    assert np.abs(roll[:, 3] - rec.evaluate(prob.model.face_cell[prob.faces("bottom")],
                                            prob.model.face_c[prob.faces("bottom")])[:, 3]
                  ).max() == 0.0


def test_stress_at_scene_result():
    """On a scene result (the Lamé lattice scene, 200 particles; exact hoop stress
    k (1 + b^2/r^2), k = p/3)."""
    r = run_scene(scene_path("lame"), write=False)
    pts = np.array([[1.2, 0.25], [1.5, 0.1], [1.9, 0.4]])
    s = stress_at(r, pts)
    k = 10e6 / 3
    exact = k * (1 + 4 / pts[:, 0] ** 2)
    assert np.abs(s[:, 3] - exact).max() < 2e-3 * 10e6        # measured 1.2e-3
    assert r.recovery is not None and np.array_equal(stress_at(r, points=pts), s)


def test_target_error_layered_seeding():
    """The layered cantilever (8 layers, 640 particles, estimate 1.47 %): its columns and
    layers are refined twice (16 layers, 1328 particles, 0.63 %; 32 layers, 2656, 0.44 %)."""
    r = run_scene(scene_path("cantilever"), write=False, target_error=0.5)
    steps = r.summary["adapt"]["steps"]
    assert [s["particles"] for s in steps] == [640, 1328, 2656]
    assert steps[0]["percent"] > steps[1]["percent"] > 0.5 >= steps[2]["percent"]
    assert r.spec.scene.regions[0].seeding.layers == 32


def test_adapted_size_field_is_followed_by_the_quadtree_seeding():
    """An adapted size field (a k-d tree of targets, no refinements of its own) equal to a
    point refinement: the random seeding's quadtree (taken above DENSE_CANDIDATES lattice
    points) must give the same number of seeds for both, which needs the adapted field's
    slope (``lipschitz``); with a zero slope it pruned most fine blocks (792 -> 159 particles
    at the 4th step of the adaptive Lamé run)."""
    from meshing import (RandomSeeding, Refinement, Region, Scene, SizeField, rectangle,
                         tessellate)
    from meshing.seeding import DENSE_CANDIDATES
    from dem_static.scene.adapt import RATE, AdaptedSize

    base = SizeField(0.5)
    plain = SizeField(0.5, (Refinement((1.0, 1.0), 0.004, RATE),))
    adapted = AdaptedSize(0.5, (), base=base, points=np.array([[1.0, 1.0]]),
                          values=np.array([0.004]))
    x = np.random.default_rng(0).random((500, 2)) * 2.0
    assert np.allclose(plain(x), adapted(x)) and adapted.lipschitz == RATE
    assert (2.0 / 0.004) ** 2 > DENSE_CANDIDATES          # the quadtree path
    counts = [tessellate(Scene([Region("r", rectangle(0.0, 0.0, 2.0, 2.0),
                                       seeding=RandomSeeding(h=f, lloyd=0))])).n_cells
              for f in (plain, adapted)]
    assert counts[1] == pytest.approx(counts[0], rel=0.02)


def test_pinv_solve_by_adjugate_matches_the_eigen_decomposition():
    """The 3 x 3 fits solved by the adjugate (well-conditioned) and by the eigen-decomposition
    (rank-deficient: a patch of collinear centroids) give the pseudo-inverse solve of the
    eigen route to round-off."""
    from dem_static.recovery import _eig_solve, _pinv_solve

    rng = np.random.default_rng(3)
    P = rng.normal(size=(500, 7, 3))
    P[:, :, 0] = 1.0
    P[:50, :, 2] = 2.0 * P[:50, :, 1]             # rank 2: the adjugate would divide by ~0
    M = np.einsum("npa,npb->nab", P, P)
    R = rng.normal(size=(500, 3, 4))
    got, want = _pinv_solve(M, R), _eig_solve(M, R)
    assert np.allclose(got, want, rtol=1e-10, atol=1e-12 * np.abs(want).max())
    assert np.abs(got[:50]).max() < 1e3                 # the dropped direction stays out


# ------------------------------------------------------- reported particle stress (P1)
@lru_cache(maxsize=None)
def lame_random(k, particle_stress):
    from dem_static.verify import lame_graded
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return run_scene(lame_graded(k, seed=0, particle_stress=particle_stress), write=False)


def test_particle_stress_option_reports_the_two_ring_field_and_keeps_love_weber():
    """particle_stress = "recovered": the reported stress is seed_stress of the Love-Weber
    cell averages, which the result keeps (and the recovery and the error estimate still
    start from); the default reports the cell averages themselves."""
    from dem_static.recovery import seed_stress
    rec = lame_random(0.5, "recovered")
    raw = lame_random(0.5, "love_weber")
    assert rec.summary["particle_stress"] == "recovered"
    assert raw.summary["particle_stress"] == "love_weber" and raw.stress is raw.love_weber_stress
    assert np.array_equal(rec.love_weber_stress, raw.stress)
    assert np.allclose(rec.stress, seed_stress(rec.problem, rec.solution), rtol=0, atol=1e-9)
    assert np.array_equal(rec.recovered_stress, raw.recovered_stress)
    assert np.array_equal(rec.error_indicator, raw.error_indicator)
    assert np.abs(rec.stress - raw.stress).max() > 1e-3 * np.abs(raw.stress).max()


def test_recovered_particle_stress_converges_where_love_weber_does_not():
    """Graded random cells (Lamé, LAME_GRADING, seed 0; ~860 and ~3 400 particles): the
    Love-Weber average converges below first order (measured 0.86; its rough O(h) part is
    half the solution's own), the 2-ring recovered field at the seeds above it (1.77),
    within half the Love-Weber error at ~3 400 particles (3.6e-3 against 8.1e-3 of p)."""
    from dem_static.verify import lame_stress_error
    e = {ps: [lame_stress_error(lame_random(k, ps)) for k in (0.5, 1.0)]
         for ps in ("love_weber", "recovered")}
    n = [lame_random(k, "love_weber").summary["particles"] for k in (0.5, 1.0)]
    order = {ps: np.log(v[0] / v[1]) / np.log(np.sqrt(n[1] / n[0])) for ps, v in e.items()}
    assert order["love_weber"] < 1.0 < order["recovered"]
    assert e["recovered"][1] < 0.5 * e["love_weber"][1] and e["recovered"][1] < 0.01


def test_love_weber_stays_the_default_where_it_is_second_order():
    """Layered cells along the arcs (Lamé, h = 0.05): the Love-Weber average is second order
    (7.9e-4 of p) and the 2-ring fit's own bias is far larger (measured 2.0e-2): the reason
    it is an option, not the default."""
    from dem_static.gallery import curved as C
    from dem_static.recovery import seed_stress
    from dem_static.verify import lame_stress_error
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = run_scene(C.lame_quarter(0.05, None, "layered"), write=False)
    assert r.summary["particle_stress"] == "love_weber"
    assert lame_stress_error(r) < 1.2e-3
    assert lame_stress_error(r, seed_stress(r.problem, r.solution)) > 10 * lame_stress_error(r)


def test_particle_stress_recovered_is_a_3d_key_too():
    """3D scenes take the key (tests/test_solid_outputs.py runs them)."""
    data = {"mode": "plane_strain", "materials": {"m": {"E": 1.0, "nu": 0.25}},
            "regions": [{"name": "r", "material": "m", "rectangle": [0, 0, 1, 1],
                         "seeding": {"type": "lattice", "h": 0.5}}],
            "extrude": {"length": 1.0, "layers": 2}, "particle_stress": "recovered"}
    assert validate_scene(data).particle_stress == "recovered"

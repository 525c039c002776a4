"""One Problem / solve API for 2D and 3D models: the backends, the near-mechanism check, the
recovered and surface stresses, the npz and VTK outputs of 3D scenes, and
`dem-static girkmann --sector` with its output options."""

import json

import numpy as np
import pytest

from dem_static import (Material, Problem, Solution, recover, run_scene, solve, stress_at)
from dem_static.errors import MechanismError, SceneError
from dem_static.recovery import OutsideError, surface_stress
from dem_static.solid import build_model3d
from dem_static.solid.post import VOIGT, particle_stress
from meshing.solid import Cubic, Random, box, extrude

SIGMA = np.array([[2e-3, 5e-4, -3e-4], [5e-4, -1e-3, 4e-4], [-3e-4, 4e-4, 1.5e-3]])


def cantilever(nu=0.3):
    m = build_model3d(box((0, 0, 0), (1, 1, 2), Random(0.25, lloyd=5)), Material(1.0, nu))
    p = Problem(m)
    p.prescribe("zmin", (0, 0, 0))
    p.traction("zmax", (0, 1e-4, 2e-4))
    p.body_force("solid", (0.0, -1e-4, 0.0))
    return p


def uniform_stress_problem(seeding):
    """A box loaded by the tractions sigma n of a uniform stress on every face, one particle
    held: the exact answer is the uniform stress SIGMA (patch test of the consistent law)."""
    m = build_model3d(box((0, 0, 0), (1, 1, 1), seeding), Material(1.0, 0.25))
    p = Problem(m)
    for tag in m.tags:
        p.traction(tag, m.face_n[p.faces(tag)] @ SIGMA.T)
    p.fix_field([0], np.zeros((1, 3)), np.zeros((1, 3)))
    return p


# ------------------------------------------------------------------ one API
def test_the_2d_entry_points_take_a_3d_model_with_every_assembled_backend():
    p = cantilever()
    ref = solve(p, "direct")
    assert isinstance(ref, Solution) and ref.u.shape == (p.model.n_particles, 3)
    assert ref.theta.shape == (p.model.n_particles, 3)
    assert np.array_equal(ref.vector.reshape(-1, 6)[:, 3:], ref.theta)
    assert ref.info["n_dofs"] == 6 * p.model.n_particles
    assert ref.info["relative_residual"] < 1e-10
    from dem_static import internal_forces                     # the 2D entry point too
    f_int = internal_forces(p, ref.vector)
    assert np.abs(f_int.ravel() - p.loads).max() <= 1e-9 * np.abs(p.loads).max()
    for solver, options in (("amg", dict(tol=1e-12)), ("auto", {})):
        s = solve(p, solver, **options)
        assert s.info["solver"] in ("direct", "amg", "pardiso")
        assert np.abs(s.u - ref.u).max() <= 1e-8 * np.abs(ref.u).max()


@pytest.mark.parametrize("solver", ["pardiso", "petsc"])
def test_the_optional_backends_solve_a_3d_model(solver):
    from dem_static.solvers import pardiso, petsc
    if solver == "pardiso" and not pardiso.available():
        pytest.skip("pypardiso not installed")
    if solver == "petsc":
        try:
            petsc.petsc()
        except petsc.PetscUnavailable:
            pytest.skip("petsc4py not installed")
    p = cantilever()
    ref = solve(p, "direct")
    s = solve(p, solver, **({"tol": 1e-12} if solver == "petsc" else {}))
    assert np.abs(s.u - ref.u).max() <= 1e-7 * np.abs(ref.u).max()


def test_relax_is_2d_only_and_says_so():
    with pytest.raises(ValueError, match="solver 'relax' is 2D only"):
        solve(cantilever(), "relax")


def test_3d_conditions_are_checked_as_in_2d():
    from dem_static.errors import ConflictError
    p = cantilever()
    with pytest.raises(ConflictError, match="a traction on faces that have a prescribed wall"):
        p.traction("zmin", (0, 0, 1))
    with pytest.raises(ValueError, match="u must be a 3-vector"):
        p.prescribe("xmin", (0, 0))
    with pytest.raises(ValueError, match="unknown dof 'theta'; choose one of"):
        p.fix(0, "theta")
    top = int(np.argmax(p.model.x[:, 2]))
    p.fix(top, "uz", 0.0, source="constraints[0]")
    with pytest.raises(ConflictError, match=f"constraints\\[1\\]: uz = 1 of particle {top} "
                                            "conflicts with constraints\\[0\\]"):
        p.fix(top, "uz", 1.0, source="constraints[1]")
    low = int(np.argmin(p.model.x[:, 2]))
    with pytest.raises(ConflictError, match="is redundant with the prescribed wall on 'zmin'"):
        p.fix(low, "uz", 0.0, source="constraints[2]")


def test_balancing_pressure_cancels_the_weight_in_3d():
    m = build_model3d(box((0, 0, 0), (1, 1, 1), Cubic(0.25)), Material(1.0, 0.3))
    p = Problem(m)
    p.body_force("solid", (0.0, 0.0, -2.0))
    p.pressure("zmin", p.balancing_pressure("zmin"))
    assert np.abs(p.loads.reshape(-1, 6)[:, :3].sum(0)).max() <= 1e-14


# ------------------------------------------------------------------ near-mechanisms
def disc_problem(wall):
    """A disc (extruded one layer, symmetry planes front and back) held by ``wall`` on its
    rim, under a torque about its axis."""
    from meshing import Arc, RandomSeeding, Region, Scene, tessellate
    rim = [Arc((0.0, 0.0), 1.0, 0.0, np.pi, "rim"), Arc((0.0, 0.0), 1.0, np.pi, 2 * np.pi, "rim")]
    t2 = tessellate(Scene([Region("disc", rim, seeding=RandomSeeding(0.15))]))
    m = build_model3d(extrude(t2, 0.1, 1), Material(1e9, 0.3))
    p = Problem(m)
    if wall == "prescribe":
        p.prescribe("rim", (0.0, 0.0, 0.0))
    else:
        p.roller("rim")
    p.symmetry("back"), p.symmetry("front")
    centre = int(np.argmin(np.linalg.norm(m.x[:, :2], axis=1)))
    p.point_force(centre, (0.0, 0.0, 0.0), torque=(0.0, 0.0, 1e3))
    return p


def test_a_3d_disc_on_rollers_under_a_torque_is_refused_naming_the_rotation():
    with pytest.raises(MechanismError, match=r"near-mechanism: (99\.[5-9]|100\.0) % of the "
                                             r"displacement is a rigid rotation about the axis "
                                             r"\(0, 0, 1\) through \(0, 0, ") as e:
        solve(disc_problem("roller"), "direct")
    assert "add a wall or point constraint" in str(e.value) and "\n" not in str(e.value)
    assert "symmetry" not in str(e.value)         # the rim is curved, no mirror plane
    with pytest.warns(RuntimeWarning, match="near-mechanism"):
        solve(disc_problem("roller"), "direct", near_mechanism="warn")
    assert solve(disc_problem("prescribe"), "direct").info["relative_residual"] < 1e-8


def test_a_wedge_between_symmetry_planes_is_no_mechanism_but_between_rollers_it_is():
    """The revolved ring under internal pressure: its radial motion is 99.6 % a translation
    along x, held by the planes' 2-degree tilt. Symmetry planes say the body goes on around
    the axis (that motion is then the hoop stretch, not a rigid motion); rollers are walls."""
    from dem_static.gallery.lattices import square_lattice
    from meshing.solid import revolve

    m = build_model3d(revolve(square_lattice(10, 4, 0.1, x0=1.0), 2.0), Material(1.0, 0.0))
    for wall in ("symmetry", "roller"):
        p = Problem(m)
        p.roller("bottom"), p.roller("top")
        getattr(p, wall)("wedge-"), getattr(p, wall)("wedge+")
        p.pressure("left", 1e-3)
        if wall == "symmetry":
            assert solve(p, "direct").u[:, 0].min() > 0
        else:
            with pytest.raises(MechanismError, match=r"translation along \(1, 0, 0\)") as e:
                solve(p, "direct")
            # the hint names the wedge planes only (the planar rollers bottom and top are
            # not needed to hold the motion)
            assert ("if the planes of the rollers with value 0 on 'wedge-', 'wedge+' are "
                    "mirror planes of the body") in str(e.value)
            assert 'type = "symmetry"' in str(e.value) and "'top'" not in str(e.value)


# ------------------------------------------------------------------ recovered stresses
@pytest.mark.parametrize("seeding", [Cubic(0.25), Random(0.25, lloyd=10)],
                         ids=["cubic", "lloyd"])
def test_a_uniform_stress_is_recovered_exactly_everywhere(seeding):
    p = uniform_stress_problem(seeding)
    s = solve(p, "direct")
    exact = np.array([SIGMA[a, b] for a, b in ((0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1))])
    scale = np.abs(SIGMA).max()
    assert np.abs(particle_stress(p, s) - exact).max() <= 1e-10 * scale
    rec = recover(p, s)
    assert rec.components == VOIGT
    assert np.abs(rec.stress - exact).max() <= 1e-10 * scale
    assert np.abs(surface_stress(p, rec) - exact).max() <= 1e-10 * scale
    pts = np.random.default_rng(1).uniform(0.02, 0.98, (20, 3))
    assert np.abs(stress_at(p, rec, pts) - exact).max() <= 1e-10 * scale
    assert rec.relative <= 1e-8


def test_surface_stress_carries_the_applied_traction_on_every_free_face():
    p = cantilever()
    s = solve(p, "direct")
    rec = recover(p, s)
    m = p.model
    sf = surface_stress(p, rec)
    T = np.zeros((m.n_faces, 3, 3))
    for k, (a, b) in enumerate(((0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1))):
        T[:, a, b] = T[:, b, a] = sf[:, k]
    free = ~p.walls().contact_mask(m.n_faces)
    t = p.traction_forces() / m.face_S[:, None]
    residual = np.einsum("fij,fj->fi", T, m.face_n) - t
    assert free.sum() > 50
    assert np.abs(residual[free]).max() <= 1e-13 * np.abs(sf).max()
    assert rec.indicator.shape == (m.n_particles,) and np.all(rec.indicator >= 0)


def test_stress_at_locates_points_in_the_polyhedra_and_refuses_outside_ones():
    p = cantilever()
    s = solve(p, "direct")
    rec = recover(p, s)
    from dem_static.recovery import locate
    assert np.array_equal(locate(p.model, p.model.x), np.arange(p.model.n_particles))
    with pytest.raises(OutsideError, match=r"1 point\(s\) outside the body, first \(2, 0.5, 1\)"):
        stress_at(p, rec, [[0.5, 0.5, 1.0], [2.0, 0.5, 1.0]])
    with pytest.raises(ValueError, match=r"points must be finite \(n, 3\)"):
        stress_at(p, rec, [[0.5, 0.5]])


# ------------------------------------------------------------------ scenes: npz, vtk, notes
BOX = {"mode": "3d", "materials": {"steel": {"E": 1.0, "nu": 0.3}},
       "box": {"lo": [0, 0, 0], "hi": [1, 1, 2], "region": "steel",
               "seeding": {"type": "random", "h": 0.25, "lloyd": 5}},
       "bcs": [{"tag": "zmin", "type": "prescribe"},
               {"tag": "zmax", "type": "traction", "t": [0, 1e-4, 0]}],
       "sections": [{"name": "mid", "point": [0.5, 0.5, 1.0], "normal": [0, 0, 1]}]}


def test_a_3d_scene_writes_the_npz_and_vtk_with_the_2d_field_names(tmp_path):
    pv = pytest.importorskip("pyvista")
    from dem_static.scene import SceneResult
    r = run_scene(BOX, vtk=str(tmp_path / "b.vtu"), npz=str(tmp_path / "b.npz"))
    N, F = r.summary["particles"], r.summary["free_faces"]
    d = np.load(tmp_path / "b.npz")
    names = set(SceneResult.NPZ_FIELDS) - {"area", "cell_offsets", "cell_vertices"}
    assert names | {"summary"} == set(d.files)
    assert d["stress"].shape == d["recovered_stress"].shape == (N, 6)
    assert d["surface_stress"].shape == (F, 6) and tuple(d["stress_components"]) == VOIGT
    assert np.array_equal(d["recovered_stress"], r.recovered_stress)
    assert json.loads(str(d["summary"]))["particles"] == N
    g = pv.read(tmp_path / "b.vtu")
    for name in ("recovered_stress", "recovered_szz", "error_indicator", "stress"):
        assert name in g.cell_data
    faces = pv.read(tmp_path / "b.faces.vtu")
    assert faces.n_cells == F
    assert np.allclose(faces.cell_data["surface_stress"], r.surface_stress)
    assert {"recovered", "error"} <= set(r.summary)
    assert not list(tmp_path.glob(".*tmp*"))


def test_a_3d_scene_takes_the_2d_solver_keys_and_refuses_relax():
    r = run_scene(dict(BOX, solver={"type": "amg", "tol": 1e-11, "near_mechanism": "warn"}),
                  write=False)
    assert r.summary["solver"] == "amg" and r.summary["residual"] <= 1e-11
    with pytest.raises(SceneError, match="solver.type = 'relax': is 2D only"):
        run_scene(dict(BOX, solver={"type": "relax"}), write=False)


def test_a_3d_scene_that_is_really_2d_says_so_in_the_printed_summary():
    from dem_static.scene import format_summary
    block = [{"name": "steel", "material": "steel", "rectangle": [0, 0, 1, 1],
              "seeding": {"type": "lattice", "kind": "square", "h": 0.25}}]
    scene = {"mode": "plane_strain", "materials": BOX["materials"], "regions": block,
             "extrude": {"length": 0.5, "layers": 2},
             "bcs": [{"tag": "bottom", "type": "prescribe"},
                     {"tag": "top", "type": "traction", "t": [1e-3, 0, 0]},
                     {"tag": "back", "type": "symmetry"}, {"tag": "front", "type": "symmetry"}]}
    with pytest.warns(UserWarning):
        r = run_scene(scene, write=False)
    assert 'note: <dict>: this 3D scene is an extrusion' in format_summary(r.summary)
    assert 'mode = "plane_strain" on the 2D section' in format_summary(r.summary)


# ------------------------------------------------------------------ girkmann --sector
COARSE = ["--sector", "2", "--junction-size", "0.02", "--size", "0.1", "--layers", "4",
          "--no-compare", "--quiet"]


def test_girkmann_sector_writes_vtk_and_json(tmp_path, capsys):
    pv = pytest.importorskip("pyvista")
    from dem_static.cli import main
    path = tmp_path / "wedge.vtu"
    assert main(["girkmann", *COARSE, "--vtk", str(path), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["outputs"]["vtk"][0] == str(path) and out["solver"] == "direct"
    g = pv.read(path)
    assert g.n_cells == out["particles"] and "recovered_stress" in g.cell_data
    assert (tmp_path / "wedge.links.vtu").exists() and (tmp_path / "wedge.faces.vtu").exists()
    assert main(["girkmann", *COARSE]) == 0
    text = capsys.readouterr().out
    assert "note: the wedge is a revolution" in text and "axisymmetric model" in text


@pytest.mark.parametrize("extra, message", [
    (["--hoop", "seed"], "--hoop is not used with --sector"),
    (["--target", "1"], "--target is not used with --sector"),
    (["--vtk", "w.vtp"], "3D VTK output must end in .vtu"),
    (["--solver", "relax"], "--solver relax is 2D only"),
    (["--junction-size", "-1"], "--junction-size = -1.0: must be a positive finite number"),
])
def test_girkmann_sector_bad_options_are_one_line_errors(extra, message, capsys):
    from dem_static.cli import main
    assert main(["girkmann", *COARSE, *extra]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and "\n" not in err


def test_readme_3d_python_example(tmp_path, monkeypatch):
    """The Python block of README.md's 3D example, run as it stands."""
    from test_scene import readme_block
    monkeypatch.chdir(tmp_path)
    ns = {}
    exec(compile(readme_block("## A 3D example"), "README.md", "exec"), ns)
    for name in ("beam.vtu", "beam.links.vtu", "beam.faces.vtu"):
        assert (tmp_path / name).exists()
    sigma, s_mid = ns["sigma"], ns["s_mid"]
    assert sigma.shape == (ns["problem"].model.n_particles, 6)
    # the end shear 1e5 Pa x 0.01 m^2 = 1e3 N along +y bends the beam: at mid-span the moment
    # is 500 N m and the face y = 0 is in tension, sigma_zz = M c / I = 500 * 0.05 /
    # (0.1^4 / 12) = 3e6 Pa (measured 2.986e6)
    assert s_mid[0, 2] == pytest.approx(3e6, rel=0.03)


def test_auto_picks_superlu_for_a_thin_wedge_and_amg_for_a_compact_box():
    """The 3D cost model (dem_static/costs.py, measured by verification.bench_auto):
    direct c N^a w^b against amg c N^a (1 + t / w), w = 3 N / (free faces)."""
    from dem_static.gallery import girkmann as G
    from dem_static.solvers import choose, width
    wedge, _ = G.sector_problem(2.0, junction_size=0.02, size=0.1, layers=4)
    assert width(wedge.model) < 2 and choose(wedge.model) == "direct"
    cube = build_model3d(box((0, 0, 0), (1, 1, 1), Cubic(1 / 14)), Material(1.0, 0.3))
    assert width(cube) == pytest.approx(7.0) and choose(cube) == "amg"


def test_3d_scene_constraints_conflicting_with_a_wall_are_named():
    from dem_static.errors import ConflictError
    scene = dict(BOX, constraints=[{"near": [0.5, 0.5, 0.0], "uz": 1e-3}])
    with pytest.raises(ConflictError, match=r"constraints\[0\]: uz = 0.001 of particle \d+ "
                                            r"conflicts with the prescribed wall on 'zmin'"):
        run_scene(scene, write=False)


# ------------------------------------------------------------------ section estimate (E2)
@pytest.mark.parametrize("seeding", [Cubic(0.25), Random(0.25, lloyd=10)],
                         ids=["cubic", "lloyd"])
def test_the_recovered_traction_over_a_planar_cut_is_exact_for_a_uniform_stress(seeding):
    """z = 0.5 is a face plane of the cubic cells (the cut runs along faces) and crosses the
    Lloyd cells; the diagonal plane through the centre cuts a sqrt(2) x 1 rectangle whose
    centroid is the centre."""
    from dem_static.solid.post import traction_resultant
    p = uniform_stress_problem(seeding)
    s = solve(p, "direct")
    rec = recover(p, s)
    centre = np.array([0.5, 0.5, 0.5])
    for n, area in (((0, 0, 1.0), 1.0), ((1.0, 1.0, 0), np.sqrt(2.0))):
        n = np.array(n) / np.linalg.norm(n)
        P = np.array([0.1, 0.9, 0.2])
        F, M = traction_resultant(p, rec, centre, n)
        assert np.allclose(F, SIGMA @ n * area, rtol=1e-9, atol=1e-15)
        assert np.allclose(M, 0, atol=1e-12 * np.abs(F).max())     # about the centroid
        Q = P + ((centre - P) @ n) * n                                 # the same plane
        F2, M2 = traction_resultant(p, rec, Q, n)
        assert np.allclose(F2, F, rtol=1e-9, atol=1e-15)
        assert np.allclose(M2, np.cross(centre - Q, F), rtol=1e-9, atol=1e-15)


def test_a_3d_scene_reports_the_recovered_difference():
    from dem_static.solid.post import recovered_difference, section_resultant
    r = run_scene(BOX, write=False)
    s = r.summary["sections"]["mid"]
    point, normal = [0.5, 0.5, 1.0], [0, 0, 1]
    ref = recovered_difference(r.problem, r.recovery, point, normal,
                           section_resultant(r.problem, r.solution, point, normal))
    assert s["recovered_difference"] == pytest.approx(ref, rel=1e-12, abs=1e-18)
    assert 0 < s["recovered_difference"]["Q"] < s["Q"]
    from dem_static.scene.results import format_summary
    assert "link resultant - recovered traction: |dN|" in format_summary(r.summary)

"""Round 2 of the robustness work (issue 23): 3D sections exact on any plane that cuts the
body, loads of any size solved on a scaled system, auto's fallback, the API's argument
checks. The one-line refusals themselves are rows of docs/bad-inputs.md
(tests/test_bad_inputs.py)."""

import copy
import warnings

import numpy as np
import pytest

import dem_static.solvers as solvers
from dem_static.errors import SceneError
from dem_static.scene import run_scene
from dem_static.solid.post import section_resultant

P = 1000.0                     # the cantilever's end load (N), along -y
CANTILEVER = {"mode": "3d", "materials": {"steel": {"E": 210e9, "nu": 0.3}},
              "box": {"lo": [0, 0, 0], "hi": [1, 0.1, 0.1], "region": "steel",
                      "seeding": {"type": "cubic", "h": 0.025}},
              "bcs": [{"tag": "xmin", "type": "prescribe"},
                      {"tag": "xmax", "type": "traction", "t": [0, -P / 0.01, 0]}],
              "solver": {"type": "direct"}}


def quiet_run(scene, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return run_scene(scene, write=False, **kw)


@pytest.fixture(scope="module")
def cantilever():
    return quiet_run(CANTILEVER)


@pytest.mark.parametrize("x", [0.0, 0.005, 0.0125, 0.5, 0.995, 1.0])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_3d_sections_of_a_cantilever_are_statically_exact_on_every_plane(cantilever, x, sign):
    """The shear is the end load and the moment P (1 - x) on every plane x = const from the
    clamped face (its reaction, no link crossed) through the first cells (no link either),
    the seeds' layer, the last cells and the loaded end: before, the clamped face gave
    N = 5000 N, Q = 1345 N and the planes crossing no link N = Q = 0."""
    r = cantilever
    res = section_resultant(r.problem, r.solution, [x, 0.05, 0.05], [sign, 0, 0])
    assert res.cuts
    assert res.force[1] == pytest.approx(-sign * P, rel=1e-8)   # the back part holds -P
    assert abs(res.force[0]) < 1e-8 * P and abs(res.force[2]) < 1e-8 * P
    assert res.moment[2] == pytest.approx(-sign * P * (1 - x), rel=1e-8, abs=1e-8 * P)


def test_3d_section_outside_the_mesh_reports_no_cut(cantilever):
    r = cantilever
    res = section_resultant(r.problem, r.solution, [1.2, 0.05, 0.05], [1, 0, 0])
    assert not res.cuts and len(res.links) == 0


def test_3d_scene_section_on_the_clamped_face_reports_the_reaction():
    scene = dict(copy.deepcopy(CANTILEVER),
                 sections=[dict(name="clamp", point=[0, 0.05, 0.05], normal=[1, 0, 0])])
    s = quiet_run(scene).summary["sections"]["clamp"]
    assert s["links"] == 0
    assert s["Q"] == pytest.approx(P, rel=1e-8) and abs(s["N"]) < 1e-8 * P
    assert s["M"] == pytest.approx(P, rel=1e-8)


def plate(t, seeding=None):
    return dict(mode="plane_stress", materials=dict(steel=dict(E=200e9, nu=0.3)),
                regions=[dict(name="plate", material="steel", rectangle=[0.0, 0.0, 1.0, 0.5],
                              seeding=seeding or dict(type="lattice", h=0.1))],
                bcs=[dict(tag="left", type="prescribe"),
                     dict(tag="right", type="traction", t=[t, 0.0])])


def test_loads_far_from_1_are_solved_on_a_scaled_system():
    """u is linear in the loads: 1e-90 and 1e90 give 1e-96 and 1e96 times the answer at 1e6,
    with the same residual and error estimate (before, the CG squares met the limits of
    double precision beyond 1e154)."""
    ref = quiet_run(plate(1e6))
    for load in (1e-90, 1e90):
        r = quiet_run(plate(load))
        assert r.solution.info["load_scale"] != 1.0
        np.testing.assert_allclose(r.u, ref.u * (load / 1e6), rtol=1e-9,
                                   atol=1e-9 * np.abs(ref.u).max() * load / 1e6)
        assert r.summary["error"]["percent"] == pytest.approx(ref.summary["error"]["percent"],
                                                              rel=1e-6)
        assert r.summary["residual"] < 1e-9


def test_auto_falls_back_to_direct_when_amg_fails(monkeypatch):
    """auto's pick fails (here: AMG picked on a slender random 3D bar, 640 particles, where
    it stalls at residual 1e-9): the direct solver runs and the summary says so."""
    monkeypatch.setattr(solvers, "choose", lambda model: "amg")
    monkeypatch.setattr(solvers, "AUTO_AMG_MAXITER", 5)
    r = quiet_run(dict(copy.deepcopy(CANTILEVER), solver={"type": "auto"}))
    fb = r.summary["solver_fallback"]
    assert fb["from"] == "amg" and fb["to"] == "direct" and "no convergence" in fb["reason"]
    assert r.solution.info["solver"] == "direct" and r.summary["residual"] < 1e-9
    from dem_static.scene.results import format_summary
    assert "solver_fallback: amg failed" in format_summary(r.summary)


def test_an_explicit_solver_does_not_fall_back(monkeypatch):
    monkeypatch.setattr(solvers, "AUTO_AMG_MAXITER", 5)
    with pytest.raises(solvers.SolverError if hasattr(solvers, "SolverError") else Exception,
                       match="no convergence"):
        quiet_run(dict(copy.deepcopy(CANTILEVER), solver={"type": "amg", "maxiter": 5}))


def test_auto_avoids_amg_near_incompressibility():
    from dem_static import Material, build_model
    from dem_static.gallery.lattices import square_lattice
    soft = build_model(square_lattice(10, 10, 0.1), Material(1.0, 0.4999))
    assert solvers.amg_hard(soft) and solvers.choose(soft) in ("direct", "pardiso")
    assert solvers.amg_hard(build_model(square_lattice(10, 10, 0.1), Material(1.0, 0.3))) \
        is None


@pytest.mark.parametrize("kw,needle", [
    (dict(tol="1e-8"), "tol = '1e-8': must be a number"),
    (dict(tol=1.0), "tol = 1.0: must be in (0, 0.01]"),
    (dict(tol=float("nan")), "tol = nan: must be finite"),
    (dict(tol=0.0), "tol = 0.0: must be in"),
    (dict(target_error="5"), "target_error = '5': must be a number"),
])
def test_api_arguments_are_checked_in_one_line(kw, needle):
    with pytest.raises(SceneError) as info:
        run_scene(plate(1e6), write=False, **kw)
    assert needle in str(info.value) and "\n" not in str(info.value)


@pytest.mark.parametrize("scene,needle", [
    (3, "got int 3; give the path"), (None, "got NoneType None"),
    (b"scene.toml", "got bytes"),
    ('mode = "3d"\n[box]\n', "looks like TOML text, not a path"),
])
def test_run_scene_of_something_else_than_a_path_or_a_dict(scene, needle):
    with pytest.raises(SceneError, match=needle):
        run_scene(scene, write=False)


def test_numpy_scalars_are_numbers():
    scene = plate(np.float64(1e6))
    scene["materials"]["steel"]["E"] = np.float32(2.1e11)
    scene["regions"][0]["seeding"]["h"] = np.float64(0.1)
    r = quiet_run(scene)
    assert r.summary["particles"] == 50


def test_a_utf8_byte_order_mark_is_accepted(tmp_path):
    from dem_static.scene.spec import dump_toml, load_scene
    path = tmp_path / "bom.toml"
    path.write_bytes(b"\xef\xbb\xbf" + dump_toml(plate(1e6)).encode())
    assert load_scene(path)["mode"] == "plane_stress"


SLOW_WRITE = """
import sys, time, numpy
orig = numpy.savez
def slow(*args, **kwargs):
    orig(*args, **kwargs)
    print("WRITING", flush=True)
    time.sleep(60)
numpy.savez = slow
from dem_static.cli import entry
entry(sys.argv[1:])
"""


@pytest.mark.parametrize("name", ["SIGTERM", "SIGHUP"])
def test_a_terminating_signal_during_a_write_removes_the_temporaries(tmp_path, name):
    """SIGTERM or SIGHUP while the .npz is being written: its temporary file is removed (as
    for SIGINT), the earlier file is untouched and the exit status is 128 + the signal."""
    import os
    import signal
    import subprocess
    import sys
    from pathlib import Path

    from dem_static.scene.spec import dump_toml
    root = Path(__file__).resolve().parent.parent
    scene = tmp_path / "plate.toml"
    scene.write_text(dump_toml(plate(1e6)))
    out = tmp_path / "out.npz"
    out.write_bytes(b"old")
    p = subprocess.Popen([sys.executable, "-c", SLOW_WRITE, "run", str(scene), "--npz",
                          str(out), "--quiet"], cwd=root, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True,
                         env={**os.environ, "PYTHONPATH": str(root)})
    line = p.stdout.readline()
    assert "WRITING" in line, p.stderr.read()
    assert any(f.name.startswith(".out.tmp") for f in tmp_path.iterdir())
    signum = getattr(signal, name)
    p.send_signal(signum)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 128 + signum, err
    assert f"interrupted ({name})" in err and "Traceback" not in err
    assert sorted(f.name for f in tmp_path.iterdir()) == ["out.npz", "plate.toml"]
    assert out.read_bytes() == b"old"


def test_an_unreachable_target_error_keeps_and_writes_the_best_step(tmp_path, monkeypatch):
    """--target-error 1e-9 %: the refinement stops when the next step's estimate is refused
    (here: more than 300 particles), the best finished step is kept and written, and the
    summary says the target was not reached, with the estimate reached."""
    import dem_static.limits as limits
    monkeypatch.setattr(limits, "MAX_PARTICLES", 300)
    out = tmp_path / "best.npz"
    r = run_scene(plate(1e6), npz=str(out), target_error=1e-9)
    a = r.summary["adapt"]
    assert not a["converged"] and a["stopped"] and "particles: about" in a["stopped"]
    assert "target 1e-09 % not reached: the next refinement does not fit" in a["message"]
    assert f"kept step {a['kept']}" in a["message"]
    assert r.summary["particles"] <= 300 and out.exists()
    assert a["steps"][a["kept"] - 1]["percent"] == min(s["percent"] for s in a["steps"])


@pytest.mark.parametrize("kind", ["cubic", "bcc", "random", "extrude", "revolve"])
def test_3d_estimate_counts_the_polyhedra_before_meshing(kind):
    """The up-front 3D count (dem_static.limits.estimate_solid) is the meshed count (boxes,
    extrusions of a lattice, revolutions), within 20 %."""
    from dem_static.limits import estimate_solid
    from dem_static.scene import validate_scene
    from dem_static.scene.parse_solid import mesh_solid
    if kind in ("cubic", "bcc", "random"):
        scene = dict(copy.deepcopy(CANTILEVER), box=dict(
            CANTILEVER["box"], hi=[0.4, 0.2, 0.1], seeding=dict(type=kind, h=0.05)))
    else:
        axi = kind == "revolve"
        scene = dict(mode="axisymmetric" if axi else "plane_strain",
                     materials=dict(steel=dict(E=1.0, nu=0.3)),
                     regions=[dict(name="a", material="steel",
                                   rectangle=[0.5, 0.0, 1.0, 0.4],
                                   seeding=dict(type="random", h=0.05))],
                     bcs=[dict(tag="bottom", type="prescribe")],
                     **({"revolve": dict(angle=5)} if axi else
                        {"extrude": dict(length=0.3, layers=3)}))
    spec = validate_scene(scene)
    est = estimate_solid(spec)
    n = mesh_solid(spec).n_cells
    assert est["particles"] == pytest.approx(n, rel=0.2)


@pytest.mark.parametrize("rect,h,compact", [([0.5, 0.0, 1.5, 1.0], 0.05, True),
                                            ([1.0, 0.0, 1.05, 1.0], 0.01, False)])
def test_auto_takes_amg_on_a_revolved_block_and_not_on_a_revolved_shell(rect, h, compact):
    """A revolution of a compact section (a block) is a one-cell-thick sheet on which
    SuperLU's fill is that of the 2D block with 6 DOFs per node: auto takes AMG there
    (solvers.compact_sheet); a revolved thin shell keeps the cost model's pick."""
    from dem_static.scene import validate_scene
    from dem_static.scene.parse_solid import mesh_solid
    from dem_static.solid import build_model3d
    scene = dict(mode="axisymmetric", materials=dict(steel=dict(E=200e9, nu=0.3)),
                 regions=[dict(name="a", material="steel", rectangle=rect,
                               seeding=dict(type="lattice", h=h))],
                 bcs=[dict(tag="bottom", type="prescribe")], revolve=dict(angle=5))
    spec = validate_scene(scene)
    model = build_model3d(mesh_solid(spec), spec.region_material)
    assert solvers.compact_sheet(model) is compact
    if compact:
        assert solvers.choose(model) == "amg"


def test_auto_falls_back_to_amg_when_the_factorisation_runs_out_of_memory(monkeypatch):
    from dem_static.solvers import direct
    monkeypatch.setattr(solvers, "choose", lambda model: "direct")

    def no_memory(*args, **kwargs):
        raise MemoryError("SuperLU could not allocate its factors")
    monkeypatch.setattr(direct, "run", no_memory)
    r = quiet_run(plate(1e6, dict(type="lattice", h=0.05)), solver="auto")
    fb = r.summary["solver_fallback"]
    assert (fb["from"], fb["to"]) == ("direct", "amg") and "allocate" in fb["reason"]
    assert r.summary["residual"] < 1e-8

"""Never a traceback, never a silent wrong answer: the up-front estimate, caps, conflicts,
near-mechanisms, interrupts and the entry points (issue 12)."""

import copy
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from dem_static.errors import (ConflictError, DemStaticError, MechanismError, ResourceError,
                               SceneError)
from dem_static.limits import check_scene, estimate_scene
from dem_static.scene import run_scene, validate_scene
from dem_static.scene.run import build_problem

ROOT = Path(__file__).resolve().parent.parent

PLATE = dict(mode="plane_stress", materials=dict(steel=dict(E=200e9, nu=0.3)),
             regions=[dict(name="plate", material="steel", rectangle=[0.0, 0.0, 1.0, 0.5],
                           seeding=dict(type="lattice", h=0.1))],
             bcs=[dict(tag="left", type="prescribe"),
                  dict(tag="right", type="traction", t=[1e6, 0.0])])
DISC = [dict(type="arc", center=[0.0, 0.0], radius=1.0, start_deg=0, end_deg=180, tag="rim"),
        dict(type="arc", center=[0.0, 0.0], radius=1.0, start_deg=180, end_deg=360, tag="rim")]


def scene(**changes):
    d = copy.deepcopy(PLATE)
    d.update(copy.deepcopy(changes))
    return d


def region(seeding, **shape):
    r = dict(name="a", material="steel", seeding=seeding)
    r.update(shape or dict(rectangle=[0.0, 0.0, 1.0, 0.5]))
    return [r]


# ------------------------------------------------------------------ the up-front estimate
ESTIMATED = {
    "lattice square": scene(regions=region(dict(type="lattice", h=0.02))),
    "lattice hex disc": scene(regions=region(dict(type="lattice", kind="hex", h=0.05),
                                             boundary=DISC), bcs=[]),
    "random": scene(regions=region(dict(type="random", h=0.03))),
    "random triangle": scene(regions=region(dict(type="random", h=0.03),
                                            polygon=[[0, 0], [1, 0], [0.3, 0.8]], tags="o"),
                             bcs=[]),
    "random graded point": scene(
        regions=region(dict(type="random")),
        size_field=dict(h_far=0.05, refinements=[dict(a=[0.5, 0.25], h=0.004, rate=0.2)])),
    "random graded segment": scene(
        regions=region(dict(type="random")),
        size_field=dict(h_far=0.05, refinements=[dict(a=[0, 0], b=[1, 0], h=0.005, rate=0.3)])),
}


@pytest.mark.parametrize("name", list(ESTIMATED))
def test_estimate_is_within_20_percent_of_the_meshed_count(name):
    spec = validate_scene(ESTIMATED[name], name, check_outputs=False)
    est = estimate_scene(spec)
    problem, _ = build_problem(spec)
    n = problem.model.n_particles
    assert abs(est["particles"] / n - 1) < 0.2, (est["particles"], n)
    assert est["memory"] > 0 and est["total_seconds"] > 0


def test_estimate_of_the_girkmann_default_mesh():
    from dem_static.gallery import girkmann as G
    spec = validate_scene(G.scene(ring="random"), "girkmann", check_outputs=False)
    est = estimate_scene(spec)
    problem, _ = build_problem(spec)
    assert abs(est["particles"] / problem.model.n_particles - 1) < 0.2


@pytest.mark.parametrize("seeding, size_field, solver, needle", [
    (dict(type="lattice", h=1e-5), None, "direct", "particles: about 5e+09 estimated"),
    (dict(type="lattice", h=3e-4), None, "amg", "memory: about 5.56e+06 particles"),
    (dict(type="random", h=2e-4), None, "direct", "memory: about 1.44e+07 particles"),
    (dict(type="random"), dict(h_far=0.05, refinements=[dict(a=[0.5, 0.25], h=1e-6)]),
     "direct", "meshing memory: about"),
    (dict(type="lattice", h=2.0), None, "direct", "a one-particle model"),
])
def test_huge_or_degenerate_meshes_are_refused_before_meshing(seeding, size_field, solver,
                                                              needle):
    d = scene(regions=region(seeding), solver=dict(type=solver))
    if size_field:
        d["size_field"] = size_field
    start = time.perf_counter()
    with pytest.raises(ResourceError, match=needle.replace("+", r"\+").replace(".", r"\.")):
        run_scene(d, write=False)
    assert time.perf_counter() - start < 30      # refused, not meshed (a loose sanity bound)


def test_time_limit_refuses_and_names_the_way_out(monkeypatch):
    monkeypatch.setenv("DEM_STATIC_MAX_SECONDS", "1")
    spec = validate_scene(scene(regions=region(dict(type="random", h=0.003, lloyd=2000))),
                          check_outputs=False)
    with pytest.raises(ResourceError, match=r"time: about .* over the limit of 1 s .*Lloyd"):
        check_scene(spec)


@pytest.mark.parametrize("path, value, needle", [
    (("regions", 0, "seeding"), dict(type="layered", h=0.1, layers=100000),
     "layers = 100000: must be in [1, 10000]"),
    (("regions", 0, "seeding"), dict(type="random", h=0.1, lloyd=10**8),
     "lloyd = 100000000: must be in [0, 10000]"),
    (("regions", 0, "seeding"), dict(type="random", h=0.1, seed=2**70),
     "seed = <an integer of 22 digits>: must be in"),
    (("size_field",), dict(h_far=0.1, refinements=[dict(a=[0, 0], h=0.05)] * 1001),
     "size_field.refinements: 1001 items, more than the limit of 1000"),
    (("solver",), dict(maxiter=10**9), "solver.maxiter = 1000000000: must be in"),
    (("materials", "steel", "E"), 10**400, "E = <an integer of 401 digits>: too large"),
    (("materials", "steel", "E"), 1e308, "E = 1e+308: out of range"),
    (("materials", "steel", "E"), 1e-300, "E = 1e-300: out of range"),
])
def test_caps_on_counts_and_magnitudes(path, value, needle):
    d = scene()
    target = d
    for key in path[:-1]:
        target = target[key]
    target[path[-1]] = value
    with pytest.raises(SceneError) as info:
        run_scene(d, write=False)
    assert needle in str(info.value) and len(str(info.value)) < 300


def test_a_polygon_with_too_many_points_is_refused_without_the_array():
    t = np.linspace(0, 2 * np.pi, 100_001, endpoint=False)
    pts = np.stack([np.cos(t), np.sin(t)], 1).tolist()
    with pytest.raises(SceneError, match=r"100001 items, more than the limit of 100000") as e:
        run_scene(scene(regions=region(dict(type="lattice", h=0.1), polygon=pts, tags="o"),
                        bcs=[]), write=False)
    assert len(str(e.value)) < 200


def test_a_single_full_circle_arc_is_a_disc():
    r = run_scene(scene(regions=region(dict(type="lattice", h=0.1), boundary=[dict(DISC[0], end_deg=360)]),
                        bcs=[dict(tag="rim", type="prescribe")]), write=False)
    assert r.volume.sum() == pytest.approx(np.pi, rel=2e-3)


def test_a_single_open_arc_is_refused_in_one_short_line():
    with pytest.raises(SceneError, match="one edge must end where it starts") as e:
        run_scene(scene(regions=region(dict(type="lattice", h=0.1), boundary=DISC[:1])),
                  write=False)
    assert "center" not in str(e.value) and len(str(e.value)) < 200


# ------------------------------------------------------------------ conflicts
@pytest.mark.parametrize("changes, needle", [
    (dict(bcs=PLATE["bcs"] + [dict(tag="left", type="traction", t=[1.0, 0.0])]),
     "bcs[2].tag = 'left': a traction on an edge that has a wall (bcs[0], prescribe)"),
    (dict(bcs=PLATE["bcs"] + [dict(tag="right", type="roller")]),
     "bcs[2].tag = 'right': a roller wall on an edge loaded by bcs[1], traction"),
    (dict(bcs=PLATE["bcs"] + [dict(tag="right", type="pressure", p=1.0)]),
     "already loaded by bcs[1], traction"),
    (dict(constraints=[dict(tag="left", ux=1e-3)]),
     "constraints[0]: the constraint (ux = 0.001) on the particles of edge 'left' conflicts "
     "with bcs[0] (prescribe"),
    (dict(constraints=[dict(tag="left", ux=0.0)]), "is redundant with bcs[0]"),
    (dict(constraints=[dict(near=[0.0, 0.25], ux=1e-3)]),
     "conflicts with the prescribed wall on 'left'"),
    (dict(constraints=[dict(near=[0.5, 0.25], ux=1e-3), dict(near=[0.5, 0.25], ux=2e-3)]),
     "constraints[1]: ux = 0.002 of particle 24 conflicts with constraints[0] (ux = 0.001)"),
    (dict(bcs=[dict(tag="left", type="roller"), dict(tag="bottom", type="roller")],
          constraints=[dict(tag="left", ux=1e-3)]), "conflicts with bcs[0] (roller, ux = 0)"),
    (dict(bcs=PLATE["bcs"] + [dict(tag="left", type="roller")]),
     "bcs[2].tag = 'left': already has a wall (bcs[0], prescribe)"),
])
def test_conflicting_or_redundant_conditions_are_refused_naming_both(changes, needle):
    with pytest.raises(ConflictError if "already has a wall" not in needle else SceneError,
                       match=None) as e:
        run_scene(scene(**changes), write=False)
    assert needle in str(e.value), str(e.value)


def test_compatible_conditions_on_one_edge_still_run():
    r = run_scene(scene(bcs=[dict(tag="left", type="roller"), dict(tag="bottom", type="roller"),
                             dict(tag="right", type="traction", t=[1e6, 0.0])],
                        constraints=[dict(tag="left", uy=0.0), dict(tag="left", theta=0.0)]),
                  write=False)
    assert r.summary["residual"] < 1e-8


def test_problem_api_refuses_a_traction_on_a_wall():
    problem = run_scene(scene(), write=False).problem
    with pytest.raises(ConflictError, match="tag 'left': a traction on faces that have a "
                                            "prescribed wall"):
        problem.traction("left", (1.0, 0.0))
    with pytest.raises(ConflictError, match="tag 'right': a roller on faces that carry a "
                                            "traction"):
        problem.roller("right")


def test_a_point_force_outside_the_body_is_refused_naming_point_and_distance():
    with pytest.raises(SceneError, match=r"point_forces\[0\]\.near = \[2, 0\.25\]: outside the "
                                         r"body \(nearest boundary point at distance 1\)"):
        run_scene(scene(point_forces=[dict(near=[2.0, 0.25], F=[0.0, 1.0])]), write=False)


# ------------------------------------------------------------------ near-mechanisms
def disc(wall, h=0.1):
    return dict(mode="plane_strain", materials=dict(steel=dict(E=1e9, nu=0.3)),
                regions=region(dict(type="random", h=h), boundary=DISC),
                bcs=[dict(tag="rim", type=wall)],
                point_forces=[dict(near=[0.0, 0.0], torque=1e3)])


@pytest.mark.parametrize("solver", ["direct", "amg"])
def test_a_disc_on_rollers_under_a_torque_is_caught(solver):
    with pytest.raises(MechanismError, match=r"near-mechanism: (99\.[5-9]|100\.0) % of the displacement "
                                             r"is a rigid rotation about \(0, 0\)") as e:
        run_scene(disc("roller"), solver=solver, write=False)
    assert "add a wall or point constraint" in str(e.value)


def test_the_clamped_disc_and_a_warned_mechanism_solve():
    assert run_scene(disc("prescribe"), write=False).summary["residual"] < 1e-8
    from dem_static.solvers import solve
    problem, _ = build_problem(disc("roller"))
    with pytest.warns(RuntimeWarning, match="near-mechanism"):
        sol = solve(problem, near_mechanism="warn")
    assert np.abs(sol.theta).max() > 0


def test_soft_thin_members_are_not_refused():
    """A cantilever of slenderness 100 and a thin arch clamped at one foot, on a roller at
    the other: soft (bending), but held; the test must not fire."""
    from dem_static.constraints import mechanism_measures
    from dem_static.solvers import solve
    t = 0.01
    beam = scene(regions=region(dict(type="lattice", h=t / 4), rectangle=[0, 0, 1.0, t]),
                 bcs=[dict(tag="left", type="prescribe"),
                      dict(tag="right", type="traction", t=[0.0, -1e3])])
    arch = dict(mode="plane_strain", materials=PLATE["materials"], regions=region(
        dict(type="layered", layers=3, h=0.01), boundary=[
            dict(type="segment", start=[1.0, 0], end=[1.0 + t, 0], tag="foot1"),
            dict(type="arc", center=[0, 0], radius=1.0 + t, start_deg=0, end_deg=180,
                 tag="outer"),
            dict(type="segment", start=[-1.0 - t, 0], end=[-1.0, 0], tag="foot2"),
            dict(type="arc", center=[0, 0], radius=1.0, start_deg=180, end_deg=0,
                 tag="inner")]),
        bcs=[dict(tag="foot1", type="prescribe"), dict(tag="foot2", type="roller")],
        point_forces=[dict(near=[0.0, 1.0 + t / 2], F=[0.0, -100.0])])
    for d in (beam, arch):
        problem, _ = build_problem(d)
        sol = solve(problem)
        asm = problem.assemble()
        share, drive, _, _ = mechanism_measures(problem, asm.K, sol.vector, asm.f_loads)
        assert share > 0.5 and drive < 1e-3       # mostly rigid-looking, but held: no drive


# ------------------------------------------------------------------ interrupts, entry points
def test_ctrl_c_during_meshing_is_honoured_at_once_and_prints_no_done(tmp_path):
    """SIGINT 1.5 s into a long mesh stage: exit 130 with "interrupted", no "mesh done" line,
    no output file. The latency is printed (measured: see docs/robustness.md)."""
    from dem_static.scene.spec import dump_toml
    d = scene(regions=region(dict(type="random", h=0.004, lloyd=200)),
              outputs=dict(npz=str(tmp_path / "out.npz")))
    path = tmp_path / "long.toml"
    path.write_text(dump_toml(d))
    p = subprocess.Popen([sys.executable, "-m", "dem_static", "run", str(path)], cwd=ROOT,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         env={**os.environ, "PYTHONPATH": str(ROOT)})
    deadline = time.perf_counter() + 60
    lines = []
    while time.perf_counter() < deadline:          # wait for the "mesh ..." progress line
        line = p.stderr.readline()
        lines.append(line)
        if "mesh ..." in line or not line:
            break
    sent = time.perf_counter()
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=60)
    latency = time.perf_counter() - sent
    err = "".join(lines) + err
    print(f"SIGINT latency {latency:.2f} s")
    assert p.returncode == 130, err
    assert "interrupted" in err and "mesh done" not in err and "Traceback" not in err, err
    assert not (tmp_path / "out.npz").exists() and out == ""


def test_python_minus_m_and_version():
    from dem_static import __version__
    p = subprocess.run([sys.executable, "-m", "dem_static", "--version"], cwd=ROOT,
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 0 and p.stdout.strip() == f"dem-static {__version__}"
    p = subprocess.run([sys.executable, "-m", "dem_static", "girkmann", "--help"], cwd=ROOT,
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 0 and "--quiet" in p.stdout


def test_memory_error_inside_a_stage_is_one_package_error(monkeypatch):
    import dem_static.scene.run as R

    def boom(*args, **kwargs):
        raise MemoryError("Unable to allocate 74.5 GiB for an array")
    monkeypatch.setattr(R, "tessellate", boom)
    with pytest.raises(ResourceError, match=r"mesh: out of memory \(Unable to allocate 74\.5 "
                                            r"GiB"):
        run_scene(scene(), write=False)


def test_stage_progress_lines_and_no_done_for_a_failed_stage():
    from dem_static.scene import Stages
    lines = []
    stages = Stages(lines.append, after=0.05)
    assert stages.run("slow", lambda: time.sleep(0.3) or 7) == 7
    assert lines[0] == "slow ..." and lines[1].startswith("slow done in ")

    def fail():
        time.sleep(0.3)
        raise SceneError("bad")
    lines.clear()
    with pytest.raises(SceneError, match="bad"):
        stages.run("failing", fail)
    assert lines == ["failing ..."]


def test_girkmann_quiet_prints_nothing_on_stderr(capsys):
    from dem_static.cli import main
    assert main(["girkmann", "--size", "0.02", "--quiet"]) == 0
    out = capsys.readouterr()
    assert out.err == "" and "Q = " in out.out


def test_screenshot_with_a_bad_component_names_it(tmp_path):
    pytest.importorskip("pyvista")
    from dem_static.plots import screenshot
    r = run_scene(scene(), write=False)
    with pytest.raises(ValueError, match=r"component 'srr': not a cell array of the particles; "
                                         r"choose one of .*sxx"):
        screenshot(r, tmp_path / "s.png", component="srr")
    assert not (tmp_path / "s.png").exists()


COARSE_SUPPORTS = {
    "roller + point, shear": dict(bcs=[dict(tag="bottom", type="roller"),
                                       dict(tag="right", type="traction", t=[0, 1e6])],
                                  constraints=[dict(near=[0.0, 0.0], ux=0.0)]),
    "roller + point, pressure": dict(bcs=[dict(tag="bottom", type="roller"),
                                          dict(tag="top", type="pressure", p=1e6)],
                                     constraints=[dict(near=[0.5, 0.0], ux=0.0)]),
    "roller + point, side push": dict(bcs=[dict(tag="bottom", type="roller"),
                                           dict(tag="right", type="traction", t=[-1e6, 0])],
                                      constraints=[dict(near=[0.0, 0.0], ux=0.0)]),
    "cantilever, tip load": dict(bcs=[dict(tag="left", type="prescribe"),
                                      dict(tag="right", type="traction", t=[0, -1e6])]),
}


@pytest.mark.parametrize("kind", ["random", "lattice"])
@pytest.mark.parametrize("name", list(COARSE_SUPPORTS))
def test_statically_determinate_supports_on_coarse_meshes_are_not_refused(name, kind):
    """2 x 4 cells: the load drive of the rigid fit reaches 0.5 to 1.1 (it falls like h / L);
    the rigid share stays below 0.98, under the 0.995 threshold."""
    d = scene(regions=region(dict(type=kind, h=0.25)), **COARSE_SUPPORTS[name])
    assert run_scene(d, write=False).summary["residual"] < 1e-8


def test_a_body_pinned_at_one_particle_under_a_side_load_is_caught():
    d = scene(regions=region(dict(type="random", h=0.05)), bcs=[
        dict(tag="right", type="traction", t=[0, 1e6])],
        constraints=[dict(near=[0.5, 0.25], ux=0.0, uy=0.0, theta=0.0)])
    with pytest.raises(MechanismError, match="rigid rotation about"):
        run_scene(d, write=False)


def test_relaxation_of_a_near_mechanism_is_not_silent():
    """The matrix-free backend: either it does not converge (a clear SolverError) or its
    answer goes through the same near-mechanism check as the assembled backends."""
    from dem_static.errors import SolverError
    from dem_static.solvers import solve
    d = scene(regions=region(dict(type="random", h=0.05)), bcs=[
        dict(tag="right", type="traction", t=[0, 1e6])],
        constraints=[dict(near=[0.5, 0.25], ux=0.0, uy=0.0, theta=0.0)])
    problem, _ = build_problem(d)
    with pytest.raises((MechanismError, SolverError)):
        solve(problem, "relax", progress=None, maxiter=100000)

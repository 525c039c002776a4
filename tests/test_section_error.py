"""The error estimate of section resultants by extrapolation from the coarser companion
mesh (dem_static/scene/extrapolate.py): the companion, its summary and npz entries, the
effectivity on a known answer, its decrease under refinement, the off switch."""

import json
from functools import lru_cache

import numpy as np
import pytest

from dem_static import run_scene
from dem_static.errors import SceneError
from dem_static.gallery import girkmann, scene_path
from dem_static.scene import Stages, validate_scene
from dem_static.scene.extrapolate import FACTOR, coarsened
from dem_static.scene.results import format_summary
from dem_static.scene.run import build_problem, run_spec
from dem_static.scene.spec import load_scene


def test_coarsened_doubles_every_spacing():
    """Layered: half the layers and twice the column spacing; lattice: twice the spacing;
    random: the size field scaled -- about a quarter of the particles each."""
    for name in ("cantilever", "lame"):
        spec = validate_scene(load_scene(scene_path(name)), name, check_outputs=False)
        fine, _ = build_problem(spec)
        coarse, _ = build_problem(coarsened(spec))
        ratio = fine.model.n_particles / coarse.model.n_particles
        assert ratio == pytest.approx(FACTOR ** 2, rel=0.05), name
    spec = validate_scene(girkmann.scene(junction_size=0.012, size=0.096, shell_rate=0.02,
                                         ring_size=0.024), "g", check_outputs=False)
    c = coarsened(spec)
    assert [r.seeding.layers for r in c.scene.regions[:1]] == [2]      # 5 layers -> 2
    assert c.scene.regions[1].seeding.h == pytest.approx(0.048)
    fine_h, coarse_h = (s.scene.regions[0].seeding.size(s.size) for s in (spec, c))
    x = np.random.default_rng(1).normal([15.0, 17.9], 0.5, (400, 2))
    assert np.allclose(coarse_h(x), FACTOR * fine_h(x), rtol=1e-12)
    assert coarse_h.lipschitz == pytest.approx(FACTOR * fine_h.lipschitz)


@lru_cache(maxsize=None)
def girkmann_run(junction):
    spec = validate_scene(girkmann.scene(junction_size=junction, size=8 * junction,
                                         shell_rate=0.02, ring_size=2 * junction),
                          "girkmann", check_outputs=False)
    return run_spec(spec, Stages(), False, 0.0).summary["sections"]["junction"]


def test_girkmann_moment_estimate_brackets_the_true_error():
    """Girkmann junction moment on two coarse meshes (428 and 1 739 particles): the estimate
    is within 0.5-2 of the error against Devloo et al. (measured 1.6 and 1.5 with p = 2),
    and falls with the refinement like the error (both by more than 3)."""
    est, true = [], []
    for j in (0.024, 0.012):
        sec = girkmann_run(j)
        e = sec["estimate"]["per_length"]["M"]
        t = abs(sec["per_length"]["M"] - girkmann.M_REF)
        assert 0.5 <= e / t <= 2.0, (j, e, t)
        est.append(e)
        true.append(t)
    assert est[1] < est[0] / 3 and true[1] < true[0] / 3


def test_determinate_section_estimate_is_round_off():
    """The layered cantilever's midspan: Q = P and M = P (L - 5) are fixed by the tip load, so
    both meshes give them exactly and the estimate is round-off (the recovered-traction
    difference, kept as ``recovered_difference``, is 2 % of Q there)."""
    r = run_scene(scene_path("cantilever"), write=False)
    sec = r.summary["sections"]["midspan"]
    e = sec["estimate"]
    assert [n * FACTOR ** (2 * k) for k, n in enumerate(e["companion_particles"], 1)] == \
        [r.summary["particles"]] * 2
    assert e["Q"] < 1e-8 * abs(sec["Q"]) and e["M"] < 1e-8 * abs(sec["M"])
    assert abs(sec["Q"] + 1e5) < 1e-6 * 1e5
    assert sec["recovered_difference"]["Q"] > 1e-3 * abs(sec["Q"])


def test_estimate_in_summary_npz_and_printout(tmp_path):
    npz = tmp_path / "lame.npz"
    r = run_scene(scene_path("lame"), npz=str(npz))
    s = r.summary
    est = s["sections"]["axial"]["estimate"]
    assert est["method"] == "extrapolation" and set("NQM") <= set(est)
    assert est["per_length"]["N"] == pytest.approx(est["N"] / 1.5)
    assert s["times"]["companion"] > 0
    saved = json.loads(str(np.load(npz)["summary"]))
    assert saved["sections"]["axial"]["estimate"]["M"] == pytest.approx(est["M"])
    text = format_summary(s)
    n2, n4 = est["companion_particles"]
    assert f"error estimate (extrapolation from {n2} and {n4} particles)" in text


def test_section_error_none_skips_the_companion():
    data = load_scene(scene_path("lame"))
    r = run_scene(dict(data, section_error="none"), write=False)
    assert "estimate" not in r.summary["sections"]["axial"]
    assert "companion" not in r.summary["times"]
    with pytest.raises(SceneError, match="section_error"):
        run_scene(dict(data, section_error="richardson"), write=False)


def test_target_on_sections_refines_until_the_section_estimate_is_below():
    """The lattice Lamé scene: the axial section's M estimate (0.078 % on 200 particles)
    is brought below 0.03 %; every step's measure is the largest relative section estimate."""
    steps = []
    r = run_scene(scene_path("lame"), write=False, target_error=0.03, target_on="sections",
                  on_step=steps.append)
    a = r.summary["adapt"]
    assert a["converged"] and a["on"] == "sections" and len(steps) >= 2
    assert steps[0]["percent"] > 0.03 >= steps[-1]["percent"]
    assert all(s["worst"] == "axial M" for s in steps)
    sec = r.summary["sections"]["axial"]
    assert 100 * sec["estimate"]["M"] / abs(sec["M"]) == pytest.approx(steps[-1]["percent"])
    data = load_scene(scene_path("lame"))
    data.pop("sections")
    with pytest.raises(SceneError, match="no section"):
        run_scene(data, write=False, target_error=0.03, target_on="sections")


def test_cli_target_on_sections(capsys, tmp_path):
    from dem_static.cli import main
    assert main(["run", str(scene_path("lame")), "--target-error", "0.03", "--target-on",
                 "sections", "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "section error estimate (axial M)" in out and "adapt: section estimate" in out
    bare = tmp_path / "bare.toml"
    text = scene_path("lame").read_text()
    bare.write_text(text[:text.index("[[sections]]")])
    assert main(["run", str(bare), "--target-error", "0.03", "--target-on", "sections",
                 "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no section with an error estimate" in err[0]


def _block(n, solver="amg"):
    h = (2.0 * 2.0 / (3.0 ** 0.5 * n)) ** 0.5
    return dict(
        mode="plane_strain", materials=dict(m=dict(E=1e9, nu=0.3)),
        regions=[dict(name="b", material="m", rectangle=[0.0, 0.0, 2.0, 1.0],
                      tags=["bottom", "right", "top", "left"],
                      seeding=dict(type="lattice", kind="hex", h=h))],
        bcs=[dict(tag="bottom", type="prescribe", u=[0.0, 0.0]),
             dict(tag="top", type="traction", t=[3e5, -1e6])],
        sections=[dict(name="mid", polyline=[[1.0, -0.1], [1.0, 1.1]], point=[1.0, 0.5])],
        solver=dict(type=solver))


def test_companions_start_from_the_fine_solution():
    """The fine solution carried to a companion (extrapolate.transferred) is AMG's initial
    guess: fewer CG iterations, the same residual test, the same estimate (to the solver's
    tolerance)."""
    from dem_static.scene.extrapolate import transferred
    from dem_static.scene.run import companion_estimates, section_results, solve_problem
    from dem_static.solvers import solve

    spec = validate_scene(_block(8000), "block", check_outputs=False)
    fine, _ = build_problem(spec)
    sol = solve_problem(fine, spec)
    coarse, _ = build_problem(coarsened(spec))
    guess = transferred(fine.model, sol, coarse.model)
    cold = solve(coarse, "amg")
    warm = solve(coarse, "amg", x0=guess)
    assert 0 < warm.info["initial_residual"] < 1
    assert warm.info["iterations"] < cold.info["iterations"]
    assert warm.info["relative_residual"] <= 1e-10
    assert warm.info["residuals"][-1] == pytest.approx(warm.info["relative_residual"], rel=1e-6)
    scale = np.abs(cold.u).max()
    assert np.abs(warm.u - cold.u).max() < 1e-8 * scale
    sections = section_results(fine, sol, spec)
    both = [{k: dict(v) for k, v in sections.items()} for _ in range(2)]
    companion_estimates(spec, both[0], fine.model.n_particles)
    companion_estimates(spec, both[1], fine.model.n_particles, (fine.model, sol))
    for q in ("N", "M"):
        a, b = both[0]["mid"]["estimate"][q], both[1]["mid"]["estimate"][q]
        assert a > 0 and abs(a - b) < 1e-6 * a


def test_concurrent_companions_give_the_same_estimates(monkeypatch, tmp_path):
    """Companions in forked children while the run post-processes and writes its VTK files
    (above CONCURRENT_MIN particles) and in the run's own process: the very same estimates
    and resultants, in the summary and in the .npz written after them."""
    from dem_static.scene import background
    from dem_static.scene import run as run_module

    if not background.available():
        pytest.skip("needs os.fork and two cores")
    out = {}
    for key, minimum in (("forked", 0), ("in process", 10 ** 9)):
        monkeypatch.setattr(run_module, "CONCURRENT_MIN", minimum)
        for write in (False, True):
            data = dict(_block(4000), outputs=dict(vtk=str(tmp_path / f"{key}.vtu"),
                                                   npz=str(tmp_path / f"{key}.npz")))
            r = run_scene(data, write=write)
            info = r.summary["companions"]
            assert info["concurrent"] == (key == "forked")
            assert info["cpu"] > 0 and info["wall"] > 0 and r.summary["times"]["companion"] >= 0
            out[key, write] = r.summary["sections"]["mid"]
        saved = json.loads(str(np.load(tmp_path / f"{key}.npz")["summary"]))
        assert saved["sections"]["mid"]["estimate"] == out[key, True]["estimate"]
        assert saved["companions"]["concurrent"] == (key == "forked")
    assert out["forked", False] == out["in process", False] == out["forked", True]
    assert out["forked", False]["estimate"]["companion_particles"][0] > 500


@pytest.mark.filterwarnings("ignore:.*boundary cells are poor")
def test_companion_that_cannot_cut_the_section_forked_and_in_process(monkeypatch):
    """A short section inside one cell of the 2h mesh: no estimate (``failed``); one the 4h
    mesh alone cannot cut: the (h, 2h) term alone (``coarser`` None) -- the same in a forked
    child as in the run's process."""
    from dem_static.scene import background
    from dem_static.scene import run as run_module

    h = (2.0 * 2.0 / (3.0 ** 0.5 * 4000)) ** 0.5
    ways = (("forked", 0), ("in process", 10 ** 9)) if background.available() else \
        (("in process", 10 ** 9),)
    for key, minimum in ways:
        monkeypatch.setattr(run_module, "CONCURRENT_MIN", minimum)
        data = _block(4000)
        data["sections"] = [
            dict(name="short", polyline=[[1.0, 0.5 - 0.6 * h], [1.0, 0.5 + 0.6 * h]],
                 point=[1.0, 0.5]),
            dict(name="long", polyline=[[1.0 + h / 4, 0.5 - 0.6 * h],
                                        [1.0 + h / 4, 0.5 + 0.6 * h]], point=[1.0, 0.5])]
        r = run_scene(data, write=False)
        assert r.summary["companions"]["concurrent"] == (key == "forked")
        for sec in r.summary["sections"].values():
            assert sec["estimate"] == dict(method="extrapolation", failed="companion mesh: "
                                           "sections: 'short' crosses no link"), key
        data["sections"] = data["sections"][1:]
        e = run_scene(data, write=False).summary["sections"]["long"]["estimate"]
        assert e["coarser"] is None and len(e["companion_particles"]) == 1 and e["M"] > 0, key

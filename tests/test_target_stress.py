"""``--target-on stress`` (dem_static/scene/adapt.py, A6; dem_static/recovery.py, E3) and the
closing line of every adaptive run (A7): through the scene dict, the API, the CLI and --json."""

import json

import numpy as np
import pytest

from dem_static import run_scene
from dem_static.gallery import curved as C
from dem_static.gallery import scene_path
from dem_static.scene.adapt import run_adaptive, stress_percent
from dem_static.scene.parse import validate_scene
from dem_static.scene.run import Stages, run_spec


lame_exact = C.lame_stress_xy


def lame_scene(particle_stress="love_weber"):
    """The plane-strain Lamé quarter on random cells refined towards the bore (rate 0.2)."""
    d = C.lame_quarter(0.2, 0.04, "random", rate=0.2)
    d["particle_stress"] = particle_stress
    return d


@pytest.mark.parametrize("particle_stress, target", [("love_weber", 2.0), ("recovered", 1.0)])
def test_target_on_stress_effectivity_and_final_error(particle_stress, target):
    """Every step's estimate within 0.5-2 of the true largest particle-stress error (over the
    same peak), and the true error of the last step at or below the target."""
    rows = []

    def recorded(spec, *args):
        r = run_spec(spec, *args)
        est, _, _, peak, _ = stress_percent(r)
        true = 100.0 * np.abs(r.stress - lame_exact(r.seeds)).max() / peak
        rows.append((r.summary["particles"], est, true))
        return r

    spec = validate_scene(lame_scene(particle_stress), "<dict>", check_outputs=False)
    r = run_adaptive(spec, target, False, 0.0, recorded, Stages, on="stress")
    a = r.summary["adapt"]
    assert a["converged"] and len(rows) >= 2 and rows[0][1] > target
    assert [n for n, _, _ in rows] == sorted(n for n, _, _ in rows)
    for n, est, true in rows:
        assert 0.5 <= est / true <= 2.0, (n, est, true)
    assert rows[-1][2] <= target
    assert a["steps"][-1]["percent"] == rows[-1][1]


def test_target_on_stress_through_the_scene_dict_api():
    steps = []
    r = run_scene(lame_scene(), write=False, target_error=2.0, target_on="stress",
                  on_step=steps.append)
    a = r.summary["adapt"]
    assert a["on"] == "stress" and a["converged"] and len(steps) == len(a["steps"]) >= 2
    assert steps[0]["percent"] > 2.0 >= steps[-1]["percent"]
    assert steps[-1]["worst"].startswith("particle ")
    n = f"{r.summary['particles']:,}".replace(",", " ")
    assert a["closing"].startswith(f"adapt: stress estimate {steps[-1]['percent']:.3g} % of "
                                   f"the peak <= target 2 % with {n} particles in "
                                   f"{len(steps)} steps, ")
    assert a["time"] > 0


def test_cli_target_on_stress_closing_line_and_json(capsys):
    from dem_static.cli import main
    path = str(scene_path("lame"))
    assert main(["run", path, "--target-error", "0.2", "--target-on", "stress",
                 "--quiet"]) == 0
    out = capsys.readouterr().out.strip().splitlines()
    assert out[0].startswith("adapt step 1: 200 particles, stress error estimate (particle ")
    assert "% of the peak (order" in out[0]
    last = out[-1].strip()
    assert last.startswith("adapt: stress estimate ") and " particles in " in last
    assert main(["run", path, "--target-error", "0.2", "--target-on", "stress", "--quiet",
                 "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    closing = s["adapt"]["closing"]     # the same line but for the time
    assert closing[:closing.rindex(", ")] == last[:last.rindex(", ")]
    assert s["adapt"]["on"] == "stress"
    assert s["adapt"]["steps"][-1]["percent"] <= 0.2


def test_closing_line_on_the_energy_target_and_the_cap():
    r = run_scene(scene_path("lame"), write=False, target_error=0.1)
    assert r.summary["adapt"]["closing"].startswith("adapt: estimate ")
    spec = validate_scene(lame_scene(), "<dict>", check_outputs=False)
    r = run_adaptive(spec, 1e-3, False, 0.0, run_spec, Stages, max_steps=1, on="stress")
    closing = r.summary["adapt"]["closing"]
    assert "> target 0.001 %" in closing and closing.endswith("(not reached: the step cap)")


def test_bad_target_on():
    from dem_static.errors import SceneError
    with pytest.raises(SceneError, match="choose energy, sections or stress"):
        run_scene(scene_path("lame"), write=False, target_error=1.0, target_on="peak")

"""``dem-static girkmann --target PCT`` and the layered collar that removes the scatter of M.

Evidence: verification/results/girkmann_scatter.md (cause and cure) and girkmann_target.md
(the recipe table). Each run here is a coarse mesh of about 1 000 particles (0.2-0.4 s).
"""

import json

import numpy as np
import pytest

from dem_static.gallery import girkmann as G

from test_cli import InProcess, one_line_error

SHELL = dict(junction_size=0.02, shell_rate=0.2, ring="hex")


def test_collar_removes_the_ring_lattice_phase_from_M():
    """Same shell, ring lattice spacing 0.018 / 0.022 m (its phase against the cut moves).
    Measured: without the collar M moves by 0.52 % (+0.22 % / -0.30 %); with 4 collar columns
    by 0.01 % (scatter sd 0.005 % over 0.016-0.024 m). A regression to half the old
    sensitivity fails the first bound."""
    def M(**kw):
        return [100 * G.pipeline(**SHELL, ring_size=h, **kw)["M_error"] for h in (0.018, 0.022)]
    bare, collar = M(), M(collar=4)
    assert abs(collar[0] - collar[1]) < 0.06, collar
    assert abs(bare[0] - bare[1]) > 4 * abs(collar[0] - collar[1]), (bare, collar)


def test_collar_scene_is_conforming_and_the_sections_see_opposite_resultants():
    from meshing import tessellate
    tess = tessellate(G.mesh_scene(**SHELL, collar=4))
    assert tess.region_names == ("shell", "collar", "ring")
    assert tess.stats["max_perpendicularity_defect"] < 1e-9
    r = G.run(**SHELL, ring_size=0.05, collar=4)
    assert r["Q_ring"] == pytest.approx(-r["Q"], rel=1e-9)
    assert r["M_ring"] == pytest.approx(-r["M"], rel=1e-9)
    assert r["parameters"]["collar"] == 4
    assert r["ring_particles"] + r["shell_particles"] == r["particles"]


def test_collar_rejects_bad_depths():
    with pytest.raises(ValueError, match="positive number of columns"):
        G.scene(**SHELL, collar=0)
    with pytest.raises(ValueError, match="deeper than half the ring"):
        G.scene(**SHELL, collar=40)


def test_recipe_table_is_ordered_and_target_picks_the_cheapest_within_the_bound():
    bounds = [b for b, _, _ in G.RECIPES]
    times = [t for _, t, _ in G.RECIPES]
    assert bounds == sorted(bounds, reverse=True) and len(set(bounds)) == len(bounds)
    assert times == sorted(times)
    for b, t, params in G.RECIPES:
        got = G.recipe(b)
        assert got[0] == b and got[2] == params        # a target equal to a bound picks it
    assert G.recipe(1e3)[1] == times[0]
    with pytest.raises(ValueError, match="below what the recipe table covers"):
        G.recipe(0.5 * bounds[-1])
    with pytest.raises(ValueError, match="positive error"):
        G.recipe(-1.0)


def test_target_command_meets_its_bound(capsys):
    p = InProcess(capsys, "girkmann", "--target", 0.35, "--json", "--quiet")
    assert p.returncode == 0, p.stderr
    r = json.loads(p.stdout)
    bound = r["target"]["bound_pct"]
    assert bound <= 0.35
    assert 100 * abs(r["Q_error"]) <= bound and 100 * abs(r["M_error"]) <= bound
    assert r["parameters"]["collar"] == r["target"]["recipe"]["collar"]
    # the recipe's bound is measured: no extrapolation companions are solved
    assert r["estimate"] is None and r["times"]["companion"] == 0.0


def test_target_errors_are_one_line(capsys):
    one_line_error(InProcess(capsys, "girkmann", "--target", 0.001),
                   "below what the recipe table covers")
    one_line_error(InProcess(capsys, "girkmann", "--target", 0.35, "--junction-size", 0.01),
                   "--target picks the mesh", "--junction-size")


def test_pipeline_matches_the_full_run():
    p = G.pipeline(**SHELL, ring_size=0.05, collar=4)
    r = G.run(**SHELL, ring_size=0.05, collar=4)
    assert p["Q"] == pytest.approx(r["Q"], rel=1e-12) and p["M"] == pytest.approx(r["M"], rel=1e-12)
    assert p["time"] > 0 and set(p["times"]) >= {"mesh", "model", "solve", "post"}


@pytest.mark.parametrize("owner", ["shell", "collar"])
def test_collar_owner_decides_whose_cut_column_is_mirrored(owner):
    """With the shell owning the cut its cut column stays on its radial line (all layers at one
    distance from the cut); with the collar owning it the column follows the collar's fan."""
    from meshing import tessellate
    tess = tessellate(G.mesh_scene(**SHELL, ring_size=0.05, collar=4, collar_owner=owner))
    x = tess.seeds[np.asarray(tess.region) == 0]
    phi = np.arctan2(x[:, 0], x[:, 1])
    first = np.sort(G.ALPHA - phi)[:3]          # the 3 layers of the cut column (angles)
    spread = np.ptp(first) / first.mean()
    assert (spread < 1e-6) if owner == "shell" else (spread > 0.05), first


def test_printed_recipe_options_reproduce_the_recipe(capsys):
    """The options that ``--target`` prints are valid options that give the same mesh."""
    from dem_static.cli import build_parser
    p = InProcess(capsys, "girkmann", "--target", 0.35, "--quiet")
    assert p.returncode == 0, p.stderr
    line = next(ln for ln in p.stdout.splitlines() if "recipe --" in ln)
    options = line.split("recipe ", 1)[1].split(";")[0].split()
    args = build_parser().parse_args(["girkmann", *options])
    _, _, params = G.recipe(0.35)
    for k, v in params.items():
        assert getattr(args, k) == v, k

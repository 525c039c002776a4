"""The command line end to end, by subprocess: run, verify, and the one-line errors."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
SCENES = ROOT / "dem_static" / "gallery" / "scenes"

PLATE = """
mode = "plane_stress"
[materials.steel]
E = 200e9
nu = 0.3
[[regions]]
name = "plate"
material = "steel"
rectangle = [0.0, 0.0, 1.0, 0.5]
seeding = { type = "lattice", h = 0.1 }
"""
CLAMPED = PLATE + """
[[bcs]]
tag = "left"
type = "prescribe"
[[bcs]]
tag = "right"
type = "traction"
t = [1e6, 0.0]
"""


def cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "dem_static.cli", *map(str, args)],
                          capture_output=True, text=True, cwd=cwd or ROOT, timeout=120)


def one_line_error(p, *needles):
    assert p.returncode == 2, p.stderr
    assert p.stdout == ""
    # progress lines ("... done in 1.2 s") may precede it on a slow machine
    lines = [line for line in p.stderr.splitlines() if line.strip() and
             not line.endswith(" ...") and " done in " not in line]
    assert len(lines) == 1 and "Traceback" not in p.stderr, p.stderr
    for needle in needles:
        assert needle in lines[0], lines[0]
    return lines[0]


def test_run_prints_a_summary_and_writes_outputs(tmp_path):
    vtk, npz = tmp_path / "c.vtu", tmp_path / "c.npz"
    p = cli("run", SCENES / "cantilever.toml", "--vtk", vtk, "--npz", npz)
    assert p.returncode == 0, p.stderr
    out = p.stdout
    for needle in ("particles 640", "DOFs 1920", "relative residual", "section midspan",
                   "Q = -100000 N", "times (s): validate", "wrote vtk"):
        assert needle in out, out
    assert vtk.exists() and (tmp_path / "c.links.vtu").exists() and npz.exists()
    with np.load(npz) as f:
        assert f["u"].shape == (640, 2)


def test_run_json_is_one_object():
    p = cli("run", SCENES / "patch.toml", "--json", "--solver", "amg")
    assert p.returncode == 0, p.stderr
    s = json.loads(p.stdout)
    assert s["particles"] == 100 and s["solver"] == "amg" and s["residual"] < 1e-8
    assert s["sections"]["middle"]["N"] == pytest.approx(2e8, rel=1e-8)


class InProcess:
    """``main(argv)`` in this process (the same code path as the command, no start-up cost),
    with the result shaped like ``subprocess.run``'s."""

    def __init__(self, capsys, *args):
        from dem_static.cli import main
        self.returncode = main([str(a) for a in args])
        out = capsys.readouterr()
        self.stdout, self.stderr = out.out, out.err


def test_bad_scene_is_one_line(tmp_path, capsys):
    f = tmp_path / "bad.toml"
    f.write_text(CLAMPED.replace("nu = 0.3", "nu = 0.7"))
    one_line_error(cli("run", f), "materials.steel.nu = 0.7: must be in (-1, 0.5)")
    f.write_text(CLAMPED.replace('tag = "right"', 'tag = "rigth"'))
    one_line_error(InProcess(capsys, "run", f),
                   "bcs[1].tag = 'rigth': unknown tag; known: bottom, right")
    one_line_error(InProcess(capsys, "run", tmp_path / "nope.toml"), "no such scene file")


def test_unconstrained_model_is_one_line(tmp_path):
    f = tmp_path / "free.toml"
    f.write_text(PLATE + '[[bcs]]\ntag = "right"\ntype = "traction"\nt = [1.0, 0.0]\n')
    one_line_error(cli("run", f, "--vtk", tmp_path / "free.vtu"), "free rigid modes")
    assert not (tmp_path / "free.vtu").exists()


def test_solver_failure_is_one_line(tmp_path):
    # (amg solves this small model exactly on its coarse level; relax cannot in 3 steps)
    f = tmp_path / "relax.toml"
    f.write_text(CLAMPED + '[solver]\ntype = "relax"\ntol = 1e-12\nmaxiter = 3\n')
    one_line_error(cli("run", f), "relax: no convergence in 3 steps")


def test_unwritable_output_fails_before_solving(tmp_path, capsys):
    f = tmp_path / "ok.toml"
    f.write_text(CLAMPED)
    msg = one_line_error(cli("run", f, "--npz", tmp_path / "no" / "out.npz"),
                         "does not exist")
    assert msg.startswith("dem-static run: error: --npz = ")
    (tmp_path / "dir.vtu").mkdir()
    one_line_error(InProcess(capsys, "run", f, "--vtk", tmp_path / "dir.vtu"), "is a directory")
    one_line_error(InProcess(capsys, "girkmann", "--vtk", tmp_path / "no" / "g.vtu"), "--vtk",
                   "does not exist")


def test_verify_passes():
    """Every check of ``dem-static verify`` but the curved ones, which
    tests/test_curved.py::test_curved_verify_rows_pass runs (together: all of them)."""
    from dem_static.verify import CHECKS
    rest = [name for name in CHECKS if name not in ("patch_lloyd", "kirsch", "lame_curved")]
    p = cli("verify", "--json", "--only", ",".join(rest))
    assert p.returncode == 0, p.stdout + p.stderr
    rows = json.loads(p.stdout)
    assert len(rows) >= 10 and all(r["passed"] for r in rows)
    assert {r["check"].split()[0] for r in rows} >= {"patch", "lame", "cantilever", "girkmann"}


def test_verify_only_names_the_checks():
    p = cli("verify", "--only", "patch,nope")
    assert p.returncode == 2 and "--only = 'patch,nope': choose among patch," in p.stderr


def test_girkmann_fast_recipe_json(capsys):
    """The README's fast recipe: both errors within 0.2 % (measured +0.003 %, -0.102 %)."""
    import json
    p = InProcess(capsys, "girkmann", "--junction-size", 0.0075, "--shell-rate", 0.15,
                  "--ring", "random", "--ring-far", 0.03, "--hoop", "cell", "--json")
    assert p.returncode == 0, p.stderr
    r = json.loads(p.stdout)
    assert r["parameters"]["hoop"] == "cell" and r["parameters"]["ring"] == "random"
    assert abs(r["Q_error"]) < 2e-3 and abs(r["M_error"]) < 2e-3
    assert set(r["times"]) >= {"mesh", "assemble", "solve", "post", "total"}
    assert r["Q_ring"] == pytest.approx(-r["Q"]) and r["M_ring"] == pytest.approx(-r["M"])

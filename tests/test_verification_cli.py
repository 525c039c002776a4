"""Every module under verification/ answers ``--help`` at once and writes nothing; a study
whose optional dependency is missing stops with one line and exit status 2."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LIBRARIES = {"common", "lame"}          # helpers imported by the studies, no command line
MODULES = sorted(p.stem for p in (ROOT / "verification").glob("*.py")
                 if p.stem != "__init__" and p.stem not in LIBRARIES)

# One interpreter runs every module as ``python -m verification.NAME --help`` (runpy, as
# ``-m`` does): the shared imports are paid once. Prints {name: [exit status, first line]}.
PROBE = r"""
import contextlib, io, json, runpy, sys
out = {}
for name in sys.argv[1:]:
    sys.argv = [name, "--help"]
    buf = io.StringIO()
    code = None
    try:
        with contextlib.redirect_stdout(buf):
            runpy.run_module("verification." + name, run_name="__main__", alter_sys=True)
    except SystemExit as stop:
        code = stop.code or 0
    out[name] = [code, buf.getvalue().strip().splitlines()[:1]]
print(json.dumps(out))
"""


def _status():
    return subprocess.run(["git", "status", "--porcelain", "--untracked-files=all"], cwd=ROOT,
                          capture_output=True, text=True, check=True).stdout


def test_every_study_answers_help_and_writes_nothing():
    before = _status()
    proc = subprocess.run([sys.executable, "-c", PROBE, *MODULES], cwd=ROOT, capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    got = json.loads(proc.stdout.strip().splitlines()[-1])
    bad = {name: r for name, r in got.items()
           if r[0] != 0 or not r[1] or not r[1][0].startswith("usage:")}
    assert not bad, bad                  # None: the module ran instead of printing its help
    assert set(got) == set(MODULES)
    assert _status() == before


@pytest.mark.parametrize("name,module", [("bench_petsc", "petsc4py"),
                                         ("petsc_stages", "petsc4py"),
                                         ("petsc_two_ranks", "petsc4py"),
                                         ("petsc_partitions", "petsc4py")])
def test_missing_optional_dependency_is_one_line_exit_2(name, module):
    if importlib.util.find_spec(module) is not None:
        pytest.skip(f"{module} is installed")
    before = _status()
    proc = subprocess.run([sys.executable, "-m", f"verification.{name}"], cwd=ROOT,
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and module in lines[0] and "Traceback" not in proc.stderr, lines
    assert _status() == before


def test_missing_fem_peer_is_one_line_exit_2(tmp_path):
    env = dict(__import__("os").environ, FEM_PYTHON=str(tmp_path / "no-python"))
    proc = subprocess.run([sys.executable, "-m", "verification.bench_vs_fem"], cwd=ROOT,
                          capture_output=True, text=True, timeout=60, env=env)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "peer" in lines[0], lines


def test_quick_target_study_cannot_replace_the_table():
    proc = subprocess.run([sys.executable, "-m", "verification.girkmann_target", "--quick",
                           "--write"], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and "full table" in proc.stderr

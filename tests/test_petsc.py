"""PETSc backend (dem_static.solvers.petsc): GAMG and MUMPS against the direct solver, on one
rank and on two (mpiexec), options pass-through, clean errors. Skipped without petsc4py."""

import os
import shutil
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from dem_static import Material, Problem, build_model, solve
from dem_static.solvers import near_nullspace
from dem_static.gallery.lattices import block

from dem_static.solvers import petsc as sp_petsc

ROOT = Path(__file__).resolve().parents[1]


def make_system(kind="random", h=0.05, mode="plane_strain", nu=0.3):
    """(system, problem) of a unit block, left face held, traction on the right face."""
    x0 = 1.0 if mode == "axisymmetric" else 0.0
    model = build_model(block(kind, h=h, x0=x0), Material(1.0, nu), mode)
    p = Problem(model)
    p.prescribe("left", (0.0, 0.0))
    p.traction("right", (1e-3, 2e-4))
    K, b, free, _ = p.assemble().free_system()
    system = SimpleNamespace(K=K[free][:, free].tocsr(), b=b[free],
                             nullspace=near_nullspace(p.model)[free], block_size=3,
                             coordinates=p.model.x, free=free)
    return system, p


@pytest.fixture(scope="module")
def case():
    system, p = make_system()
    return system, solve(p, solver="direct").vector[system.free]


def rel(x, ref):
    return np.linalg.norm(x - ref) / np.linalg.norm(ref)


def test_parse_options():
    assert sp_petsc.parse_options("-ksp_type cg -pc_gamg_threshold 0.02 -ksp_view "
                                  "-ksp_atol -1e-3") == {
        "ksp_type": "cg", "pc_gamg_threshold": "0.02", "ksp_view": "", "ksp_atol": "-1e-3"}
    assert sp_petsc.parse_options({"-ksp_max_it": 5}) == {"ksp_max_it": "5"}
    with pytest.raises(ValueError):
        sp_petsc.parse_options("0.02 -ksp_type cg")


def test_clean_error_without_petsc4py(monkeypatch):
    import builtins
    real = builtins.__import__

    def fake(name, *args, **kwargs):
        if name.startswith("petsc4py"):
            raise ImportError("No module named 'petsc4py'")
        return real(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", fake)
    with pytest.raises(ImportError, match="libpetsc-real3.18-dev.*petsc4py==3.18.5"):
        sp_petsc.run(SimpleNamespace())


@pytest.mark.parametrize("layout", ["pad", "scalar"])
def test_gamg_matches_direct(case, layout):
    pytest.importorskip("petsc4py")
    system, ref = case
    x, info = sp_petsc.run(system, layout=layout)
    assert rel(x, ref) < 1e-8
    assert info["relative_residual"] < 1e-9
    assert info["converged"] in ("tol", "round-off")
    assert 0 < info["iterations"] < 100 and len(info["residuals"]) == info["iterations"] + 1
    assert info["layout"] == layout and info["block_size"] == (3 if layout == "pad" else 1)
    assert info["options"]["-pc_type"] == "gamg"
    assert info["setup_time"] > 0 and info["solve_time"] > 0


@pytest.mark.parametrize("options", [None, "-mat_type sbaij"])
def test_mumps_matches_direct(case, options):
    pytest.importorskip("petsc4py")
    system, ref = case
    x, info = sp_petsc.run(system, method="mumps", petsc_options=options)
    assert rel(x, ref) < 1e-8
    assert info["options"]["-pc_factor_mat_solver_type"] == "mumps"


def test_axisymmetric_matches_direct():
    pytest.importorskip("petsc4py")
    system, p = make_system(kind="hex", h=0.08, mode="axisymmetric")
    system.nullspace = near_nullspace(p.model)[system.free][:, 1:2]    # axial translation
    x, info = sp_petsc.run(system)
    assert rel(x, solve(p, solver="direct").vector[system.free]) < 1e-8


def test_options_pass_through_and_failure(case):
    pytest.importorskip("petsc4py")
    system, ref = case
    x, info = sp_petsc.run(system, petsc_options="-ksp_type cg -pc_type jacobi "
                                                 "-ksp_max_it 3", raise_on_failure=False)
    assert info["iterations"] == 3 and info["converged"] == "DIVERGED_MAX_IT"
    assert info["options"]["-pc_type"] == "jacobi"
    with pytest.raises(RuntimeError, match="no convergence"):
        sp_petsc.run(system, petsc_options={"pc_type": "jacobi"}, maxiter=3)
    # the options of one solve do not leak into the next
    x, info = sp_petsc.run(system, petsc_options={"pc_gamg_threshold": 0.02})
    assert rel(x, ref) < 1e-8


TWO_RANKS = """
import sys, numpy as np
sys.path.insert(0, {root!r}); sys.path.insert(0, {root!r} + "/tests")
from mpi4py import MPI
from dem_static.solvers import petsc as solvers_petsc
rank = MPI.COMM_WORLD.rank
system = ref = None
if rank == 0:
    from test_petsc import make_system
    from dem_static import solve
    system, p = make_system()
    ref = solve(p, solver="direct").vector[system.free]
for method in ("gamg", "mumps"):
    x, info = solvers_petsc.run(system, method=method)
    if rank == 0:
        err = np.linalg.norm(x - ref) / np.linalg.norm(ref)
        print(method, info["ranks"], info["iterations"], err, flush=True)
        assert info["ranks"] == 2 and err < 1e-8, (method, err)
    else:
        assert x is not None             # every rank has the solution: the runner goes on
"""


def test_two_ranks_match_direct(tmp_path):
    pytest.importorskip("petsc4py")
    pytest.importorskip("mpi4py")
    mpiexec = shutil.which("mpiexec")
    if mpiexec is None:
        pytest.skip("mpiexec not found")
    script = tmp_path / "two_ranks.py"
    script.write_text(TWO_RANKS.format(root=str(ROOT)))
    env = {**os.environ, "OMPI_MCA_rmaps_base_oversubscribe": "1"}
    out = subprocess.run([mpiexec, "--allow-run-as-root", "--oversubscribe", "-n", "2",
                          sys.executable, str(script)], capture_output=True, text=True,
                         timeout=300, env=env, cwd=ROOT)
    assert out.returncode == 0, out.stdout + out.stderr
    lines = out.stdout.split("\n")
    assert any(line.startswith("gamg 2") for line in lines)
    assert any(line.startswith("mumps 2") for line in lines)


def test_two_ranks_run_a_scene_through_the_command_line(tmp_path):
    """`mpiexec -n 2 python3 -m dem_static run SCENE --solver petsc`: rank 0 prints the summary,
    equal to the direct solver's; the other rank prints nothing."""
    pytest.importorskip("petsc4py")
    mpiexec = shutil.which("mpiexec")
    if mpiexec is None:
        pytest.skip("mpiexec not found")
    import json

    from dem_static import run_scene
    from dem_static.gallery import scene_path
    direct = run_scene(scene_path("cantilever"), write=False).summary
    env = {**os.environ, "OMPI_MCA_rmaps_base_oversubscribe": "1"}
    out = subprocess.run([mpiexec, "--allow-run-as-root", "--oversubscribe", "-n", "2",
                          sys.executable, "-m", "dem_static", "run", str(scene_path("cantilever")),
                          "--solver", "petsc", "--json", "--quiet"], capture_output=True,
                         text=True, timeout=300, env=env, cwd=tmp_path)
    assert out.returncode == 0, out.stdout + out.stderr
    lines = [line for line in out.stdout.splitlines() if line.startswith("{")]
    assert len(lines) == 1
    s = json.loads(lines[0])
    for k in ("Q", "M"):                       # (N is round-off there: no axial load)
        assert s["sections"]["midspan"][k] == pytest.approx(direct["sections"]["midspan"][k],
                                                           rel=1e-8)
    assert s["max_displacement"] == pytest.approx(direct["max_displacement"], rel=1e-8)

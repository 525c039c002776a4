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


def make_system(kind="random", h=0.05, mode="plane_strain", nu=0.3, volumetric="consistent"):
    """(system, problem) of a unit block, left face held, traction on the right face."""
    x0 = 1.0 if mode == "axisymmetric" else 0.0
    model = build_model(block(kind, h=h, x0=x0), Material(1.0, nu), mode,
                        volumetric=volumetric)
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


def mpirun(tmp_path, script, timeout=300):
    """Run ``script`` (Python source) on two ranks; its stdout (fails on a non-zero exit)."""
    pytest.importorskip("petsc4py")
    pytest.importorskip("mpi4py")
    mpiexec = shutil.which("mpiexec")
    if mpiexec is None:
        pytest.skip("mpiexec not found")
    path = tmp_path / "two_ranks.py"
    path.write_text(script)
    env = {**os.environ, "OMPI_MCA_rmaps_base_oversubscribe": "1"}
    out = subprocess.run([mpiexec, "--allow-run-as-root", "--oversubscribe", "-n", "2",
                          sys.executable, str(path)], capture_output=True, text=True,
                         timeout=timeout, env=env, cwd=ROOT)
    assert out.returncode == 0, out.stdout + out.stderr
    return out.stdout.split("\n")


HEADER = """
import sys, numpy as np
sys.path.insert(0, {root!r}); sys.path.insert(0, {root!r} + "/tests")
from mpi4py import MPI
from dem_static.solvers import petsc as solvers_petsc
rank = MPI.COMM_WORLD.rank
def rel(x, ref):
    return np.linalg.norm(x - ref) / np.linalg.norm(ref)
"""

TWO_RANKS = HEADER + """
system = ref = None
if rank == 0:
    from test_petsc import make_system
    from dem_static import solve
    system, p = make_system()
    ref = solve(p, solver="direct").vector[system.free]
for method in ("gamg", "mumps"):
    x, info = solvers_petsc.run(system, method=method)
    if rank == 0:
        print(method, info["ranks"], info["iterations"], rel(x, ref), flush=True)
        assert info["ranks"] == 2 and rel(x, ref) < 1e-8, (method, rel(x, ref))
    else:
        assert x is None                 # the solution is gathered on rank 0 only
"""


def test_two_ranks_match_direct(tmp_path):
    """An assembled system on rank 0, its rows sent to the ranks."""
    lines = mpirun(tmp_path, TWO_RANKS.format(root=str(ROOT)))
    assert any(line.startswith("gamg 2") for line in lines)
    assert any(line.startswith("mumps 2") for line in lines)


PER_RANK_2D = HEADER + """
from dem_static import solve
from test_petsc import make_system
if rank == 0:
    for volumetric in ("consistent", "seed"):
        p = make_system(volumetric=volumetric)[1]
        ref = solve(p, solver="direct").vector
        for method, partition in (("gamg", "bisection"), ("gamg", "graph"), ("mumps", "tiles")):
            s = solve(p, solver="petsc", method=method, partition=partition)
            g = s.info["ghosts"]
            print(volumetric, method, partition, s.info["ranks"], rel(s.vector, ref), g,
                  flush=True)
            assert s.info["ranks"] == 2 and rel(s.vector, ref) < 1e-8
            assert s.info["backward_error"] < 1e-12
            assert min(g) > 0 and sum(g) < 0.25 * p.model.n_particles  # a halo, not all
    solvers_petsc.release()
else:
    assert solvers_petsc.serve() == 6
"""


def test_two_ranks_assemble_their_own_rows_2d(tmp_path):
    """solve(solver="petsc") on two ranks: the particles partitioned, each rank assembles the
    rows of its own particles from the term rows touching them (the volumetric rows of the
    one-ring: the neighbour-of-neighbour coupling), equal to the direct solution to 1e-8."""
    lines = mpirun(tmp_path, PER_RANK_2D.format(root=str(ROOT)))
    done = [line for line in lines if line.split(" ")[0] in ("consistent", "seed")]
    assert len(done) == 6, lines


PER_RANK_3D = HEADER + """
from meshing.solid import box, Random
from dem_static import Material, Problem, solve
from dem_static.solid import build_model3d
if rank == 0:
    p = Problem(build_model3d(box((0, 0, 0), (1, 1, 2), Random(0.25, seed=3)),
                              Material(1.0, 0.3)))
    p.prescribe("zmin", (0, 0, 0))
    p.traction("zmax", (1e-3, 0, 1e-3))
    p.traction("xmax", (0, 2e-4, 0))
    ref = solve(p, solver="direct").vector
    runs = (("gamg", None, 0.0), ("gamg", "-pc_gamg_threshold 0.02", "0.02"),
            ("mumps", None, None))
    for method, opts, threshold in runs:
        s = solve(p, solver="petsc", method=method, petsc_options=opts)
        print("3d", method, s.info["ranks"], p.model.n_particles, rel(s.vector, ref),
              s.info["ghosts"], flush=True)
        assert s.info["ranks"] == 2 and rel(s.vector, ref) < 1e-8
        assert min(s.info["ghosts"]) > 0
        assert s.info["options"].get("-pc_gamg_threshold") == threshold   # 3D default, override
    solvers_petsc.release()
else:
    solvers_petsc.serve()
"""


def test_two_ranks_assemble_their_own_rows_3d(tmp_path):
    """solve(solver="petsc") of a 3D problem on two ranks (a random Voronoi box, the consistent law: its
    Green-Gauss rows couple neighbours of neighbours) equals the direct solution to 1e-8: GAMG
    (the 3D default threshold 0, and the 2D default 0.02 passed as an option) and MUMPS."""
    lines = mpirun(tmp_path, PER_RANK_3D.format(root=str(ROOT)))
    assert sum(line.startswith("3d ") for line in lines) == 3, lines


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
    env = {**os.environ, "OMPI_MCA_rmaps_base_oversubscribe": "1", "PYTHONPATH": str(ROOT)}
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


def test_two_ranks_run_a_3d_scene_through_the_command_line(tmp_path):
    """`mpiexec -n 2 ... run BOX.toml --solver petsc` on a 3D box scene: rank 0 alone meshes,
    builds and writes; the section resultants equal the direct solver's."""
    pytest.importorskip("petsc4py")
    mpiexec = shutil.which("mpiexec")
    if mpiexec is None:
        pytest.skip("mpiexec not found")
    import json

    from dem_static import run_scene
    from dem_static.scene.spec import dump_toml
    sys.path.insert(0, str(ROOT / "tests"))
    from test_solid_scene import box_scene
    path = tmp_path / "box.toml"
    path.write_text(dump_toml(box_scene(outputs={"vtk": str(tmp_path / "box.vtu")})))
    direct = run_scene(box_scene(), write=False).summary
    env = {**os.environ, "OMPI_MCA_rmaps_base_oversubscribe": "1", "PYTHONPATH": str(ROOT)}
    out = subprocess.run([mpiexec, "--allow-run-as-root", "--oversubscribe", "-n", "2",
                          sys.executable, "-m", "dem_static", "run", str(path), "--solver",
                          "petsc", "--json", "--quiet"], capture_output=True, text=True,
                         timeout=300, env=env, cwd=tmp_path)
    assert out.returncode == 0, out.stdout + out.stderr
    s = json.loads([line for line in out.stdout.splitlines() if line.startswith("{")][0])
    assert s["solver"] == "petsc" and (tmp_path / "box.vtu").exists()
    for k in ("Q", "M"):
        assert s["sections"]["mid"][k] == pytest.approx(direct["sections"]["mid"][k], rel=1e-8)
    assert s["max_displacement"] == pytest.approx(direct["max_displacement"], rel=1e-8)

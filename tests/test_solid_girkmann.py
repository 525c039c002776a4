"""Girkmann as a 3D wedge (dem-static girkmann --sector): the section revolved one cell thick
with symmetry planes, against the reference and the axisymmetric model on the same section."""

import pytest

from dem_static.gallery import girkmann as G

COARSE = dict(junction_size=0.02, size=0.1, layers=4)


def test_coarse_wedge_against_the_reference_and_the_axisymmetric_model():
    """1829 particles, 5 s: measured Q -0.06 %, M +1.1 % from Devloo; the axisymmetric model
    on the same section: Q +0.002 %, M +0.22 % (wedge - axisymmetric: Q -0.065 %, M +0.93 %)."""
    out = G.run_sector(2.0, **COARSE)
    assert abs(out["Q_error"]) < 0.005
    assert abs(out["M_error"]) < 0.015
    assert abs(out["Q_vs_axisymmetric"]) < 0.002
    assert abs(out["M_vs_axisymmetric"]) < 0.012
    assert out["junction_links"] == COARSE["layers"]
    assert out["residual"] < 1e-8


@pytest.mark.slow
def test_default_wedge_within_half_a_percent():
    """The default wedge (14 021 particles, 84 126 DOFs, direct solve ~70 s): measured Q
    -0.006 %, M +0.13 % from Devloo; axisymmetric on the same section Q +0.0005 %, M +0.05 %."""
    out = G.run_sector()
    assert abs(out["Q_error"]) < 0.005 and abs(out["M_error"]) < 0.005
    assert abs(out["Q_vs_axisymmetric"]) < 0.002 and abs(out["M_vs_axisymmetric"]) < 0.002


def test_cli_sector(capsys):
    from dem_static.cli import main
    assert main(["girkmann", "--sector", "2", "--junction-size", "0.02", "--size", "0.1",
                 "--layers", "4", "--no-compare", "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "3D wedge of 2 degrees" in out and "Q =" in out


def test_amg_converges_on_the_coarse_wedge():
    """The thin wedge defeats theta = 0 (400 iterations, no convergence); with the 2D
    backend's theta = 0.1 (amg.SHELL) and the round-off stop it converges (25 iterations)."""
    import numpy as np

    from dem_static import solve
    from dem_static.solvers.amg import SHELL
    prob, _ = G.sector_problem(2.0, **COARSE)
    d = solve(prob, "direct")
    a = solve(prob, "amg", maxiter=200, **SHELL)
    assert a.info["converged"] in ("tol", "round-off")
    assert np.abs(a.u - d.u).max() <= 1e-8 * np.abs(d.u).max()

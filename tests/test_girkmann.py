"""Regression test of the Girkmann benchmark on a coarse graded mesh (about 1 s).

Mesh: junction spacing 0.01 m (6 layers across the shell), graded along the shell with slope
0.01 up to 0.05 m, a hex-lattice ring of 0.01 m: about 5 900 particles.

Tolerances, from the measured convergence (verification/results/girkmann_table.md,
girkmann_report.md; direct solver, beta = 1):
- uniform meshes give dQ = -0.046 % / -0.012 % / -0.004 % and dM = +0.77 % / +0.23 % /
  +0.10 % at h = 0.02 / 0.01 / 0.005 m: order about 2 from above for M, so at 0.01 m the
  expected error is dM ~ +0.25 % (this graded mesh: +0.250 %) and |dQ| ~ 0.01 %. The bounds
  0 < dM < 0.40 % and |dQ| < 0.03 % sit between the 0.01 m and the 0.02 m errors: a
  regression to the accuracy of a mesh twice as coarse fails, round-off and seeding noise
  (about 0.05 % in M at fixed spacing) do not.
- load balance and the shell/ring equality are exact identities of the discrete model
  (round-off bounds).
- the moment curve along the shell must start at M with the slope Q (shell equilibrium),
  bounds about twice this mesh's measured deviation;
- the largest shell moment is checked against the classical edge-zone (Geckeler) solution
  of a spherical shell driven by the run's own Q and M at the edge; the DEM's fine meshes
  give 254.9 N m/m at 0.755-0.760 m, the edge-zone formula (which neglects the membrane
  part and the (h/R) terms) 250.5 N m/m at 0.747 m: within 2 % and 0.02 m.
"""

import math

import numpy as np
import pytest

from dem_static.gallery import girkmann as G
from dem_static.gallery.girkmann import run


@pytest.fixture(scope="module")
def coarse():
    return run(junction_size=0.01, size=0.05, shell_rate=0.01, ring="hex")


def test_coarse_graded_mesh_matches_the_reference_within_its_discretisation_error(coarse):
    r = coarse
    assert r["parameters"]["layers"] == 6 and r["parameters"]["ring_size"] == 0.01
    assert abs(r["Q_error"]) < 0.03e-2, r["Q"]
    assert 0.0 < r["M_error"] < 0.40e-2, r["M"]


def test_loads_balance_and_the_constraint_carries_nothing(coarse):
    r = coarse
    assert abs(r["reaction"]) < 1e-8 * r["weight_per_radian"]
    assert r["weight_per_radian"] == pytest.approx(249_889, rel=2e-3)    # docs/girkmann.md
    assert r["residual"] < 1e-8         # direct solve of a stiff thin shell: ~3e-10 here


def test_shell_and_ring_see_opposite_resultants(coarse):
    r = coarse
    assert abs(r["Q_ring"] + r["Q"]) <= 1e-9 * abs(r["Q"])
    assert abs(r["M_ring"] + r["M"]) <= 1e-9 * abs(r["Q"]) * G.H


def test_largest_shell_moment_is_the_edge_zone_peak(coarse):
    r = coarse
    phi_b, M_b = r["_moment_curve"]
    s = G.RM * (G.ALPHA - phi_b)                       # distance from the junction (m)
    # Geckeler: M(s) = exp(-ls) [M0 cos ls + (M0 + Q0 / l) sin ls], l^4 = 3 (1 - nu^2) / (R h)^2
    lam = (3 * (1 - G.NU ** 2)) ** 0.25 / math.sqrt(G.RM * G.H)
    y = np.linspace(0, 6, 60001)
    theory = np.exp(-y) * (r["M"] * np.cos(y) + (r["M"] + r["Q"] / lam) * np.sin(y))
    k = int(np.argmax(np.abs(theory)))
    assert r["M_max"] > 0 > r["M"]                     # the peak has the opposite sign
    assert r["M_max"] == pytest.approx(theory[k], rel=0.03)
    assert r["M_max_distance"] == pytest.approx(y[k] / lam, abs=0.05)
    assert r["M_max"] == pytest.approx(np.max(np.abs(M_b)))
    # the curve meets the junction: its first two points (s = 0.010, 0.020 m) extrapolate to
    # M (measured -0.54 %) with the slope dM/ds = Q of the shell's moment equilibrium
    # (measured -3.4 %, the curvature of M(s) over the first two columns); it decays far away
    o = np.argsort(s)
    s, M_b = s[o], M_b[o]
    slope = (M_b[1] - M_b[0]) / (s[1] - s[0])
    assert M_b[0] - s[0] * slope == pytest.approx(r["M"], rel=0.01)
    assert slope == pytest.approx(r["Q"], rel=0.06)
    assert np.all(np.abs(M_b[s > 6.0]) < 0.02 * r["M_max"])

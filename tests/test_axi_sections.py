"""Axisymmetric polyline sections: the share of the split boundary faces' loads (by int r ds)
and of the split cells' volume and hoop forces (-sigma_tt A e_r, by area) moved across the
line (dem_static/post.py, docs/stresses.md "Section resultants")."""

import warnings

import numpy as np
import pytest

from dem_static.post import section_resultants
from dem_static.scene import Stages, validate_scene
from dem_static.scene.run import build_problem, solve_problem

E, NU = 200e9, 0.3
P_PLATE, A_PLATE, T_PLATE = 1e5, 1.0, 0.1      # circular plate: pressure, radius, thickness
A, B, P, H = 1.0, 2.0, 1e6, 0.5                 # Lamé slice [a, b] x [0, H]


def solve_scene(data):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        spec = validate_scene(data, "test", check_outputs=False)
        problem, _ = build_problem(spec, Stages())
        return problem, solve_problem(problem, spec)


def seeding(kind, h, seed=0):
    if kind == "random":
        return {"type": "random", "h": h, "lloyd": 10, "seed": seed}
    return {"type": "lattice", "kind": kind, "h": h}


def plate(kind, h):
    """Circular plate r <= a, thickness t, clamped rim, pressure p on the top face."""
    return {"mode": "axisymmetric", "materials": {"s": {"E": E, "nu": NU}},
            "regions": [{"name": "plate", "material": "s",
                         "rectangle": [0.0, 0.0, A_PLATE, T_PLATE],
                         "tags": ["bottom", "rim", "top", "axis"], "seeding": seeding(kind, h)}],
            "bcs": [{"tag": "rim", "type": "prescribe", "u": [0.0, 0.0]},
                    {"tag": "top", "type": "pressure", "p": P_PLATE}]}


def lame(kind, h, seed=0):
    """The Lamé cylinder's slice between rollers, pressure p on the bore."""
    sd = seeding(kind, h, seed)
    if kind == "random":        # graded towards the bore
        sd["h"] = {"h_far": 3 * h, "refinements": [{"a": [A, 0.0], "b": [A, H], "h": h,
                                                    "rate": 0.3}]}
    return {"mode": "axisymmetric", "materials": {"s": {"E": E, "nu": NU}},
            "regions": [{"name": "tube", "material": "s", "rectangle": [A, 0.0, B, H],
                         "tags": ["bottom", "outer", "top", "inner"], "seeding": sd}],
            "bcs": [{"tag": "bottom", "type": "roller"}, {"tag": "top", "type": "roller"},
                    {"tag": "inner", "type": "pressure", "p": P}]}


@pytest.mark.parametrize("kind,h,r0", [("square", 0.0173, 0.511), ("random", 0.02, 0.511),
                                       ("hex", 0.02, 0.3)])
def test_plate_cut_carries_the_pressure_inside_it(kind, h, r0):
    """The cut r = r0 through a pressed circular plate: the shear on the inner part is the
    pressure on the disc r < r0, p r0^2 / 2 per radian (statically fixed), to round-off. The
    top face under the line belongs to one cell, so the whole-cell resultant was off by a
    share of that face's load (2.5 %, 3.1 % on these meshes). hex h = 0.02: seeds lie on the
    line r = 0.3 (they count on its right; the links from them crossed nothing before and
    the two parts were joined: 3 links, -67 %)."""
    problem, sol = solve_scene(plate(kind, h))
    res = section_resultants(problem, sol, np.array([[r0, -0.05], [r0, T_PLATE + 0.05]]),
                             (r0, T_PLATE / 2))
    load = P_PLATE * r0 ** 2 / 2
    assert res.exact and res.edge is not None
    assert res.force[1] == pytest.approx(load, rel=1e-9)
    if kind != "hex":
        assert abs(res.force[1] - res.edge[1] - load) > 1e-2 * load


def test_plate_moment_follows_the_plate_law():
    """M_r = C - (3 + nu) p r^2 / 16 (Kirchhoff; the 3D correction is a constant): the
    sections r = 0.2 ... 0.7 of random cells, per unit length, less the fitted C, within
    1e-4 p a^2/4 of that law (measured 6.5e-5; the whole-cell resultant: 1.4e-3)."""
    problem, sol = solve_scene(plate("random", 0.01))
    rs = np.array([0.2, 0.3, 0.4, 0.5, 0.6, 0.7])
    M, Mw = np.zeros(len(rs)), np.zeros(len(rs))
    for k, r0 in enumerate(rs):
        res = section_resultants(problem, sol, np.array([[r0, -0.05], [r0, T_PLATE + 0.05]]),
                                 (r0, T_PLATE / 2))
        M[k], Mw[k] = res.moment / r0, (res.moment - res.edge_moment) / r0
    law = -(3 + NU) * P_PLATE * rs ** 2 / 16
    scale = P_PLATE * A_PLATE ** 2 / 4

    def deviation(m):
        d = m - law
        return np.abs(d - d.mean()).max() / scale
    assert deviation(M) < 1e-4
    assert deviation(Mw) > 5e-4
    # C: Kirchhoff's clamped plate (1 + nu) p a^2 / 16, to the thickness correction
    assert np.mean(M - law) == pytest.approx((1 + NU) * P_PLATE / 16, rel=1e-2)


def _lame_exact():
    k = P * A ** 2 / (B ** 2 - A ** 2)
    srr = lambda r: k * (1 - B ** 2 / r ** 2)           # noqa: E731
    return srr, 2 * NU * k


@pytest.mark.parametrize("kind,h,seed", [("random", 0.02, 0), ("random", 0.02, 1),
                                         ("hex", 0.0237, 0)])
def test_lame_cuts_take_the_split_faces_and_hoop_forces(kind, h, seed):
    """z = 0.2 ends on the pressured bore and the free outer face: Q = 0 exactly (sigma_rz =
    0), N = nu p a^2 (fixed by reciprocity with the axial patch field). The bore pressure on
    the split face and the hoop forces of the strip of split cells cancel; either alone is
    first order (the whole cells: Q 1.3-2.7e-2 of p r H). r = 1.5: N = sigma_rr r H, Q = 0,
    M = -sigma_rr r H^2 / 2 about (1.5, 0); the hoop forces of the split cells moved N by
    up to 7.5e-3, the split roller faces Q by 1e-2. Measured after: <= 1.3e-4."""
    srr, szz = _lame_exact()
    problem, sol = solve_scene(lame(kind, h, seed))
    scale = P * 1.5 * H
    res = section_resultants(problem, sol, np.array([[B + 0.1, 0.2], [A - 0.1, 0.2]]),
                             (1.5, 0.2), normal=(0.0, 1.0))
    assert res.exact
    assert abs(res.Q) < 1.5e-4 * scale
    assert res.N == pytest.approx(NU * P * A ** 2, rel=1e-9)
    assert abs(res.Q + res.edge[0]) > 5e-3 * scale          # whole cells (Q = -F_r)
    rc = 1.5
    res = section_resultants(problem, sol, np.array([[rc, -0.1], [rc, H + 0.1]]), (rc, 0.0))
    N, M = srr(rc) * rc * H, -srr(rc) * rc * H ** 2 / 2
    assert abs(res.N - N) < 3e-4 * scale
    assert abs(res.Q) < 1e-4 * scale
    assert abs(res.moment - M) < 3e-4 * scale * H
    whole = max(abs(res.N - res.edge[0] - N), abs(res.Q - res.edge[1])) / scale
    assert whole > 3e-3


def test_lame_cut_on_a_square_lattice_is_unchanged_where_it_splits_nothing():
    """A square lattice's cut between rows splits no cell and no face: no share, Q = 0 to
    round-off; a cut through the rows (r = 1.5237) moves the hoop share (N 1.5e-2 -> 2.2e-4
    of p r H on this coarse lattice)."""
    srr, _ = _lame_exact()
    problem, sol = solve_scene(lame("square", 0.05))
    scale = P * 1.5 * H
    res = section_resultants(problem, sol, np.array([[B + 0.1, 0.2], [A - 0.1, 0.2]]),
                             (1.5, 0.2), normal=(0.0, 1.0))
    assert np.abs(res.edge).max() < 1e-12 * scale and abs(res.Q) < 1e-12 * scale
    rc = 1.5237
    res = section_resultants(problem, sol, np.array([[rc, -0.1], [rc, H + 0.1]]), (rc, 0.0))
    N = srr(rc) * rc * H
    assert abs(res.N - N) < 5e-4 * scale
    assert abs(res.N - res.edge[0] - N) > 1e-2 * scale


def test_free_ended_cylinder_cut_has_no_axial_force_nor_shear():
    """Free ends (one particle held axially): the Lamé field with sigma_zz = 0 is exact, so
    the cut z = 0.2 has N = 0 (nothing loads the part axially: to round-off), Q = 0 and M = 0
    (indeterminate; measured 1.3e-5 and 3.3e-6 of p r H (H), whole cells Q 1.9e-2)."""
    data = lame("random", 0.02)
    data["bcs"] = [b for b in data["bcs"] if b["type"] != "roller"]
    data["constraints"] = [{"near": [1.5, 0.25], "uy": 0.0}]
    problem, sol = solve_scene(data)
    scale = P * 1.5 * H
    res = section_resultants(problem, sol, np.array([[B + 0.1, 0.2], [A - 0.1, 0.2]]),
                             (1.5, 0.2), normal=(0.0, 1.0))
    assert abs(res.N) < 1e-12 * scale
    assert abs(res.Q) < 1e-4 * scale
    assert abs(res.moment) < 3e-5 * scale * H
    assert abs(res.Q + res.edge[0]) > 5e-3 * scale

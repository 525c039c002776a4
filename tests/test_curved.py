"""Curved boundaries: chord rule, conforming seeding, boundary-cell warning, expressions and
edge refinements in scenes, and the curved verify rows."""

import math
import warnings

import numpy as np
import pytest

from dem_static.errors import SceneError
from dem_static.gallery import curved as C
from dem_static.scene import run_scene, validate_scene
from dem_static.scene.expressions import compile_expression
from meshing import (Arc, Conforming, Lattice, Layered, RandomSeeding, Refinement, Region, Scene,
                     Segment, SizeField, rectangle, tessellate)
from meshing.seeding import boundary_cell_quality
from meshing.sizefield import arc_distance


def ring():
    return [Segment((1, 0), (2, 0), "bottom"), Arc((0, 0), 2, 0, math.pi / 2, "outer"),
            Segment((0, 2), (0, 1), "left"), Arc((0, 0), 1, math.pi / 2, 0, "inner")]


def quiet(scene, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return tessellate(scene, **kw)


def arc_faces(tess, tags=("inner", "outer")):
    return np.flatnonzero(np.isin(tess.face_tag, [tess.tag_id(t) for t in tags]))


# ------------------------------------------------------------------ chord rule
def test_default_chord_rule_gives_one_chord_per_layered_cell():
    tess = tessellate(Scene([Region("r", ring(), seeding=Layered(10, h=0.05))]))
    k = arc_faces(tess)
    assert len(k) == len(np.unique(tess.face_cell[k]))
    old = tessellate(Scene([Region("r", ring(), seeding=Layered(10, h=0.05))]), chord_tol=5e-5)
    k = arc_faces(old)
    assert len(k) >= 2 * len(np.unique(old.face_cell[k]))      # the old rule split them


def test_default_chord_rule_follows_the_spacing_without_breaks():
    tess = quiet(Scene([Region("r", ring(), seeding=RandomSeeding(h=0.05, lloyd=2))]))
    k = tess.faces_with_tag("outer")
    ends = tess.face_ends[k].reshape(-1, 2)
    vertices = np.unique(np.round(ends[np.abs(np.hypot(*ends.T) - 2.0) < 1e-12], 12), axis=0)
    assert abs((len(vertices) - 1) - round(math.pi / 2 * 2 / 0.05)) <= 2   # one per spacing
    assert tess.stats["chord_tol"] == "spacing"
    assert 0 < tess.stats["max_sagitta"] <= 0.05 ** 2 / (8 * 1.0) * 1.1     # inner arc r = 1


def test_small_arc_is_capped_at_30_degrees():
    holes = [Segment((0.1, 0), (1, 0), "b"), Segment((1, 0), (1, 1), "r"),
             Segment((1, 1), (0, 1), "t"), Segment((0, 1), (0, 0.1), "l"),
             Arc((0, 0), 0.1, math.pi / 2, 0, "hole")]
    tess = quiet(Scene([Region("p", holes, seeding=RandomSeeding(h=0.5, lloyd=0))]))
    ends = tess.face_ends[tess.faces_with_tag("hole")].reshape(-1, 2)
    assert len(np.unique(np.round(ends, 12), axis=0)) - 1 >= 3


# ------------------------------------------------------------- conforming seeding
@pytest.mark.parametrize("h", [0.1, SizeField(0.1, [Refinement(None, 0.03, 0.3,
                                                               arc=(0, 0, 1, 0, math.pi / 2))])])
@pytest.mark.parametrize("interior", ["random", "hex"])
def test_conforming_boundary_cells_have_one_centred_face(h, interior):
    tess = tessellate(Scene([Region("r", ring(), seeding=Conforming(h=h, interior=interior))]))
    assert tess.stats["max_perpendicularity_defect"] < 1e-9
    assert tess.area.sum() == pytest.approx(Scene([Region("r", ring())]).area(), rel=2e-3)
    k = arc_faces(tess)
    assert len(k) == len(np.unique(tess.face_cell[k]))           # one chord per cell
    q = boundary_cell_quality(tess)
    assert q["off_foot"] == 0 and q["sliver"] == 0
    assert q["max_offset"] < (0.07 if isinstance(h, float) else 0.2)   # measured 0.03, 0.18
    assert (0.45 if isinstance(h, float) else 0.35) < q["min_distance"]   # measured 0.48, 0.38


def test_conforming_right_angle_corner_seed():
    tess = tessellate(Scene([Region("sq", rectangle(0, 0, 1, 1), seeding=Conforming(h=0.1))]))
    d = np.hypot(*(tess.seeds - [0.05, 0.05]).T)
    assert d.min() < 1e-12                                        # merged corner seed
    q = boundary_cell_quality(tess)
    assert q["max_offset"] < 1e-9


def test_conforming_in_a_scene_and_bad_keys():
    d = C.lame_quarter(0.1, None, "conforming")
    spec = validate_scene(d)
    assert isinstance(spec.scene.regions[0].seeding, Conforming)
    d["regions"][0]["seeding"]["interior"] = "square"
    with pytest.raises(SceneError, match="interior"):
        validate_scene(d)


def test_lattice_cut_by_an_arc_warns_with_the_remedy():
    with pytest.warns(UserWarning, match="conforming"):
        tessellate(Scene([Region("r", ring(), seeding=Lattice("hex", h=0.05))]))


def test_conforming_does_not_warn():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        tessellate(Scene([Region("r", ring(), seeding=Conforming(h=0.1))]))


# ------------------------------------------------------------------ size fields
def test_arc_distance_matches_dense_sampling():
    rng = np.random.default_rng(0)
    x = rng.uniform(-3, 3, (500, 2))
    for a0, a1 in ((0.3, 2.0), (2.0, 0.3), (-1.0, 4.0)):
        t = np.linspace(a0, a1, 200001)
        pts = np.c_[0.5 + 1.5 * np.cos(t), -0.2 + 1.5 * np.sin(t)]
        from scipy.spatial import cKDTree
        ref, _ = cKDTree(pts).query(x)
        assert np.abs(arc_distance(x, (0.5, -0.2), 1.5, a0, a1) - ref).max() < 1e-4


def test_edge_refinement_in_a_scene_follows_the_arc():
    d = C.lame_quarter(0.2, 0.02, "random")
    spec = validate_scene(d)
    f = spec.scene.regions[0].seeding.h
    assert [r.arc is not None for r in f.refinements] == [True]
    on_arc = np.c_[np.cos([0.1, 0.8, 1.4]), np.sin([0.1, 0.8, 1.4])]
    assert np.allclose(f(on_arc), 0.02)
    assert np.allclose(f(1.5 * on_arc), 0.02 + 0.25 * 0.5)
    d["regions"][0]["seeding"]["h"]["refinements"][0]["edge"] = "nope"
    with pytest.raises(SceneError, match="unknown edge tag"):
        validate_scene(d)


# ------------------------------------------------------------------ expressions
def test_expression_values_and_errors():
    f = compile_expression("1e6 * y + sqrt(x) - 2**2", "bcs[0].t[0]")
    assert f(np.array([[4.0, 1.0]])).tolist() == [1e6 + 2 - 4]
    g = compile_expression("hypot(r, z) * pi", "p", ("r", "z"))
    assert g(np.array([[3.0, 4.0]]))[0] == pytest.approx(5 * math.pi)
    for text, token in (("x % 2", "'%'"), ("open('f')", "'open'"), ("x.real", "x.real"),
                        ("y + q", "'q'"), ("x if y else 1", "x if y else 1"),
                        ("1 +", "syntax"), ("'a'", "'a'"), ("x < 1", "x < 1")):
        with pytest.raises(SceneError, match="bcs\\[1\\].p") as e:
            compile_expression(text, "bcs[1].p")
        assert token in str(e.value)
    with pytest.raises(SceneError, match="not finite"):
        compile_expression("1 / x", "p")(np.array([[0.0, 1.0]]))


def test_axisymmetric_expressions_use_r_and_z():
    d = C.lame_axisymmetric(0.1)
    d["bcs"][2]["p"] = "1e6 * x"
    with pytest.raises(SceneError, match="unknown name 'x'"):
        validate_scene(d)


def test_expression_traction_equals_the_callable():
    """A linear traction given as expressions equals the Python API's callable."""
    base = {"mode": "plane_stress", "materials": {"m": {"E": 1e9, "nu": 0.3}},
            "regions": [{"name": "b", "material": "m", "rectangle": [0, 0, 2, 1],
                         "seeding": {"type": "random", "h": 0.2, "lloyd": 3}}],
            "bcs": [{"tag": "left", "type": "prescribe"},
                    {"tag": "right", "type": "traction", "t": ["1e6 * (y - 0.5)", "0"]},
                    {"tag": "top", "type": "pressure", "p": "1e5 * (1 - x / 2)"}]}
    r = run_scene(base, write=False)
    from dem_static.solvers import solve
    p = r.problem
    from dem_static.problem import Problem
    q = Problem(p.model)
    q.prescribe("left", [0.0, 0.0])
    q.traction("right", lambda x: np.c_[1e6 * (x[:, 1] - 0.5), 0 * x[:, 1]])
    q.pressure("top", lambda x: 1e5 * (1 - x[:, 0] / 2))
    s = solve(q)
    assert np.abs(s.u - r.u).max() <= 1e-12 * np.abs(s.u).max()


# ------------------------------------------------------------------ graded random cells
def test_gradient_following_size_field_beats_the_fast_grading_with_fewer_cells():
    """Issue 11 goal (a): the largest particle stress error of a graded random cell is about
    0.3 h |grad sigma|, so the size field that grows as the gradient falls (LAME_GRADING)
    is more accurate with fewer particles than the fast one (h/3 at r = a, rate 0.25)."""
    from dem_static.verify import lame_graded, lame_stress_error
    fast = run_scene(C.lame_quarter(0.05, 0.05 / 3, "random", lloyd=40, seed=1), write=False)
    slow = run_scene(lame_graded(0.5, seed=1, particle_stress="love_weber"), write=False)
    assert slow.summary["particles"] < fast.summary["particles"]
    assert lame_stress_error(slow) < 0.85 * lame_stress_error(fast)


def test_kirsch_every_particle_within_one_percent_on_the_worst_seed():
    """Issue 11 goal (b) on random seed 0 (the largest error of every particle of seeds 0-3,
    0.65 % at ~6 700 particles): every particle within 1 % of sigma_0 (the symmetry line
    x = 0 with it), and the hole particle's sigma_xx within 1 %."""
    from dem_static.verify import kirsch_error, kirsch_graded, kirsch_line_error
    r = run_scene(kirsch_graded(1.0, seed=0), write=False)
    assert r.summary["particles"] < 7500
    assert kirsch_error(r) < 0.01
    assert kirsch_line_error(r) <= kirsch_error(r)
    x = r.seeds
    i = int(np.argmin(np.hypot(x[:, 0], x[:, 1] - C.HOLE)))
    assert abs(r.stress[i, 0] / C.kirsch_stress(x[[i]])[0, 0] - 1) < 0.01


# ------------------------------------------------------------------ verify rows
def test_curved_verify_rows_pass():
    from dem_static.verify import run_checks
    rows = run_checks(only=["patch_lloyd", "kirsch", "lame_curved"])
    assert len(rows) == 26 and all(r["passed"] for r in rows), \
        [r for r in rows if not r["passed"]]

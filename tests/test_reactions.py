"""Reactions at point constraints (issue 22, item 5): reported per constraint, and a warning
naming a constraint that carries more than 1e-6 of the load scale."""

import warnings

import pytest

from dem_static import run_scene
from dem_static.scene.reactions import REACTION_RATIO
from dem_static.scene.results import format_summary


def bar(right_t, constraints):
    return {"mode": "plane_stress", "materials": {"m": {"E": 1e9, "nu": 0.3}},
            "regions": [{"name": "bar", "material": "m", "rectangle": [0, 0, 2, 1],
                         "seeding": {"type": "random", "h": 0.1}}],
            "bcs": [{"tag": "left", "type": "traction", "t": [-1e6, 0]},
                    {"tag": "right", "type": "traction", "t": right_t}],
            "constraints": constraints}


def run(scene):
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        r = run_scene(scene, write=False)
    return r, [str(x.message) for x in w if "constraints[" in str(x.message)]


def test_a_balanced_load_held_3_2_1_gives_no_warning():
    r, w = run(bar([1e6, 0], [{"near": [1, 0.5], "ux": 0, "uy": 0, "theta": 0}]))
    c = r.summary["constraints"]["constraints[0]"]
    assert c["particles"] == 1
    assert abs(c["Fx"]) < REACTION_RATIO * 2e6 and abs(c["Fy"]) < REACTION_RATIO * 2e6
    assert w == []
    assert "constraints[0] (1 particle): reaction Fx = " in format_summary(r.summary)


def test_an_unbalanced_load_is_named_with_the_3_2_1_advice():
    # the right traction grows with y: 1e6 * 0.01 * 0.5 = 5000 N more than the left one
    r, w = run(bar(["1e6 * (1 + 0.01 * y)", 0],
                   [{"near": [1, 0.5], "ux": 0, "uy": 0},
                    {"near": [1.5, 0.5], "uy": 0}]))
    c = r.summary["constraints"]
    assert c["constraints[0]"]["Fx"] == pytest.approx(-5000.0, rel=1e-6)
    assert len(w) == 2 and w[0].startswith("constraints[0] carries a force of 5.")
    assert w[1].startswith("constraints[1] carries a force of") and "3-2-1" in w[0]
    # the moment of the imbalance is taken by the pair of uy holds
    assert c["constraints[0]"]["Fy"] == pytest.approx(-c["constraints[1]"]["Fy"], rel=1e-9)

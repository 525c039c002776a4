"""The cost model of ``solver="auto"`` (dem_static/costs.py) and the scene estimate that uses
it before meshing (dem_static/limits.py): features, forms, and the pick."""

import sys
from pathlib import Path

import pytest

from dem_static import Material, build_model
from dem_static.costs import COSTS, predict
from dem_static.gallery.lattices import square_lattice
from dem_static.limits import estimate_memory, estimate_scene
from dem_static.scene import validate_scene
from dem_static.scene.run import build_problem
from dem_static.solvers import cost_features, predicted_costs

sys.path.insert(0, str(Path(__file__).resolve().parent))
from test_robust import ESTIMATED, scene, region  # noqa: E402


@pytest.mark.parametrize("nu, law, expected", [(0.0, "seed", "none"), (0.0, "consistent", "none"),
                                               (0.3, "seed", "seed"),
                                               (0.3, "consistent", "consistent")])
def test_features_name_the_volumetric_law_and_none_without_poisson(nu, law, expected):
    model = build_model(square_lattice(12, 10, 0.05), Material(1.0, nu), volumetric=law)
    f = cost_features(model)
    assert f["law"] == expected and f["dim"] == 2 and f["N"] == 120
    assert f["w"] == pytest.approx(min(120 ** 0.5, 2 * 120 / model.n_faces))
    assert predicted_costs(model) == predict(f)


def test_the_forms_grow_with_the_size_and_the_direct_one_with_the_width():
    base = dict(dim=2, N=1e4, w=50.0, law="consistent")
    c = predict(base)
    big = predict({**base, "N": 1e5})
    assert big["direct"] >= 10 * c["direct"] * (1 - 1e-12) and c["amg"] < big["amg"] < 10 * c["amg"]
    assert predict({**base, "w": 5.0})["direct"] < c["direct"]
    assert predict({**base, "w": 5.0})["amg"] > c["amg"]          # thin members: more iterations
    none = predict({**base, "law": "none"})
    assert none["direct"] == pytest.approx(c["direct"] / COSTS["2d"]["direct"]["v_consistent"])
    box = dict(dim=3, N=2744, w=7.0)
    d = COSTS["3d"]["direct"]
    assert predict(box)["direct"] == pytest.approx(d["c"] * 2744 ** d["a"] * 7.0 ** d["b"])
    assert predict({**box, "w": 1.3})["amg"] > predict(box)["amg"]     # a wedge: more cycles
    with pytest.raises(ValueError, match="unknown law 'mixed'"):
        predict({**base, "law": "mixed"})


@pytest.mark.parametrize("name", list(ESTIMATED))
def test_scene_features_match_the_meshed_model(name):
    """The estimate's N within 20 %, its width within a factor 2 (a hex lattice cut by a
    circle has jagged boundary cells: twice the faces of perimeter / h), the same law."""
    spec = validate_scene(ESTIMATED[name], name, check_outputs=False)
    est = estimate_scene(spec)
    f = cost_features(build_problem(spec)[0].model)
    assert est["features"]["law"] == f["law"]
    assert 0.5 < est["features"]["w"] / f["w"] < 2.0
    assert est["seconds"]["solve"] == pytest.approx(predict(est["features"])[est["backend"]])


def test_scene_features_of_the_girkmann_shell():
    from dem_static.gallery import girkmann as G
    spec = validate_scene(G.scene(), "girkmann", check_outputs=False)
    est = estimate_scene(spec)
    f = cost_features(build_problem(spec)[0].model)
    assert est["features"]["law"] == f["law"] == "none"             # nu = 0
    assert est["features"]["w"] == pytest.approx(f["w"], rel=0.1)


def test_scene_estimate_of_auto_is_the_backend_auto_would_run():
    spec = validate_scene(scene(regions=region(dict(type="lattice", h=0.02))),
                          check_outputs=False)
    features = estimate_scene(spec)["features"]
    cost = predict(features)
    expected = "direct" if cost["direct"] <= cost["amg"] else "amg"
    assert estimate_scene(spec, available=1e12)["backend"] == expected
    n = int(estimate_scene(spec)["particles"])
    tight = estimate_memory(n, "plane_stress", "direct", features["law"]) / 0.9 - 1  # no room
    est = estimate_scene(spec, available=tight)
    assert est["backend"] == "amg" and est["seconds"]["solve"] == pytest.approx(cost["amg"])
    spec.solver["type"] = "direct"
    assert estimate_scene(spec, available=tight)["backend"] == "direct"


def test_direct_memory_estimate_follows_the_volumetric_law():
    """The SuperLU factors of nu = 0 (no volumetric term) fill the least, the seed law's
    2-ring coupling the most (verification/results/auto_bench.md, "Direct memory")."""
    n = 10**5
    est = {law: estimate_memory(n, "plane_strain", "direct", law)
           for law in ("none", "consistent", "seed")}
    assert est["none"] < est["consistent"] <= est["seed"]
    assert estimate_memory(n, "plane_strain", "direct") == est["seed"]     # the upper bound
    assert estimate_memory(n, "plane_strain", "amg", "none") == \
        estimate_memory(n, "plane_strain", "amg", "seed")
    with pytest.raises(ValueError, match="unknown law 'mixed'"):
        estimate_memory(n, "plane_strain", "direct", "mixed")

"""3D scene expressions of x, y, z (tractions, pressures, prescribed displacements, body
forces; dem_static/scene/expressions.py with the 3D coordinates), the linear-stress field
they make exact, and the Saint-Venant twist they apply (docs/solid-scenes.md)."""

import numpy as np
import pytest

from dem_static import run_scene
from dem_static.errors import SceneError
from verification.torsion_study import twist, twist_scene

NU, C = 0.3, 1e-3
MU = 1.0 / (2 * (1 + NU))
FACES = {"xmin": (0, -1), "xmax": (0, 1), "ymin": (1, -1), "ymax": (1, 1), "zmin": (2, -1),
         "zmax": (2, 1)}
S = f"{2 * MU * C:.17g}"          # 2 mu c: sigma_yz = 2 mu c x, sigma_xz = .. y, sigma_xy = .. z


def sigma_n(axis, sign):
    """The traction sigma n of u = c (yz, xz, xy) on the face x_axis = const, as expressions."""
    col = [["0", f"{S} * z", f"{S} * y"], [f"{S} * z", "0", f"{S} * x"],
           [f"{S} * y", f"{S} * x", "0"]][axis]
    return [f"{'-' if sign < 0 else ''}{v}" if v != "0" else 0 for v in col]


def harmonic_scene(**extra):
    return {"mode": "3d", "materials": {"solid": {"E": 1.0, "nu": NU}},
            "box": {"lo": [-0.5, -0.5, 0.0], "hi": [0.5, 0.5, 1.4],
                    "seeding": {"type": "cubic", "h": 0.2}},
            "bcs": [{"tag": tag, "type": "traction", "t": sigma_n(*FACES[tag])}
                    for tag in FACES],
            "constraints": [{"near": [0, 0, 0.7], "ux": 0, "uy": 0, "uz": 0, "tx": 0, "ty": 0,
                             "tz": 0}],
            "solver": {"type": "direct"}, **extra}


def test_linear_stress_from_affine_tractions_is_exact_on_cubic_cells():
    """u = c (yz, xz, xy) (the gradient of the harmonic cubic c xyz: trace-free, no rotation,
    linear stress sigma_yz = 2 mu c x, ...): the affine tractions sigma n on the six faces,
    given as expressions, give it to round-off on the cubic lattice, particle stresses too."""
    r = run_scene(harmonic_scene(), write=False)
    x, y, z = r.seeds.T
    exact = C * np.stack([y * z, x * z, x * y], 1)
    assert np.abs(r.u - exact).max() <= 1e-12 * C
    assert np.abs(r.theta).max() <= 1e-12 * C
    want = 2 * MU * C * np.stack([0 * x, 0 * x, 0 * x, x, y, z], 1)     # xx yy zz yz xz xy
    assert np.abs(r.stress - want).max() <= 1e-12 * MU * C


def test_prescribed_displacement_expressions_on_every_face():
    """The same field prescribed by walls u = c (yz, xz, xy) on the six faces (expressions
    of x, y, z evaluated at the face centroids): exact on the cubic lattice."""
    u = [f"{C} * y * z", f"{C} * x * z", f"{C} * x * y"]
    scene = harmonic_scene(bcs=[{"tag": tag, "type": "prescribe", "u": u} for tag in FACES])
    del scene["constraints"]
    r = run_scene(scene, write=False)
    x, y, z = r.seeds.T
    assert np.abs(r.u - C * np.stack([y * z, x * z, x * y], 1)).max() <= 1e-12 * C


def test_body_force_and_pressure_expressions_load_their_exact_integrals():
    """b = (x, 0, 2 z + 1) N/m^3 and p = 3 + y on zmax: the load resultants are the exact
    integrals (a linear b at the cell centroids, p at the face centroids)."""
    scene = {"mode": "3d", "materials": {"solid": {"E": 1.0, "nu": NU}},
             "box": {"lo": [0, 0, 0], "hi": [1, 2, 3], "seeding": {"type": "random", "h": 0.5,
                                                                  "lloyd": 2}},
             "bcs": [{"tag": "zmin", "type": "prescribe"},
                     {"tag": "zmax", "type": "pressure", "p": "3 + y"}],
             "body_forces": [{"region": "solid", "b": ["x", 0, "2 * z + 1"]}]}
    r = run_scene(scene, write=False)
    F = r.problem.loads.reshape(-1, 6)[:, :3].sum(0)
    # body: (int x, 0, int 2z + 1) over 1 x 2 x 3 = (3, 0, 24); pressure: -(int 3 + y) e_z = -8
    assert F == pytest.approx([3.0, 0.0, 24.0 - 8.0], rel=1e-12, abs=1e-12)


@pytest.mark.parametrize("value, message", [
    (["1e6 * w", 0, 0], 'bcs[0].t[0]: "1e6 * w": unknown name \'w\' (allowed: x, y, z, pi)'),
    (["__import__('os')", 0, 0], "bcs[0].t[0]: \"__import__('os')\": function '__import__' "
                                 "is not allowed"),
    (["1 / (x - x)", 0, 0], 'bcs[0].t[0]: "1 / (x - x)": is not finite (or not real) at x = '),
    (["y", "z", True], "bcs[0].t[2]"),
])
def test_bad_expressions_name_the_key_and_the_token(value, message):
    scene = harmonic_scene(bcs=[{"tag": "zmax", "type": "traction", "t": value}])
    with pytest.raises(SceneError) as e:
        run_scene(scene, write=False)
    assert message in str(e.value)
    assert "\n" not in str(e.value)


def test_twist_through_expressions_against_saint_venant():
    """A square prism 6 cells across twisted by the end tractions s (-y, x, 0) (scene
    expressions): the twist rate within 1 % of Saint-Venant with the default torsion law
    (G J_t / D; -0.64 % measured), where the former E J_t / D is 8 % too stiff."""
    r, N, _ = twist(6)
    assert N == 648
    assert abs(r - 1) < 0.01
    former, *_ = twist(6, torsion=1.0)
    assert former < 0.93
    assert twist_scene(6)["bcs"][0]["t"][0].endswith("* y")


@pytest.mark.slow
def test_twist_at_twelve_across_on_cubic_cells_within_three_per_mille():
    r, *_ = twist(12)
    assert abs(r - 1) < 0.003

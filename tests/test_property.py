"""Property-based: random valid scenes solve with a small residual; random invalid ones (a
valid scene with one key dropped or one value replaced by junk) only ever raise the
package's own errors, in ``run_scene`` and through the command line (exit 0 or 2, one line)."""

import copy
import math

import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from dem_static.errors import DemStaticError  # noqa: E402
from dem_static.scene import run_scene  # noqa: E402

SETTINGS = dict(deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


@st.composite
def valid_scenes(draw):
    w = draw(st.floats(0.5, 2.0))
    h_dom = draw(st.floats(0.3, 1.0))
    kind = draw(st.sampled_from(["square", "hex", "random"]))
    n_side = draw(st.integers(4, 10))
    h = min(w, h_dom) / n_side
    seeding = (dict(type="random", h=h, lloyd=draw(st.integers(0, 3)),
                    seed=draw(st.integers(0, 5)))
               if kind == "random" else dict(type="lattice", kind=kind, h=h))
    E = draw(st.floats(1e6, 1e12))
    d = dict(mode=draw(st.sampled_from(["plane_strain", "plane_stress", "axisymmetric"])),
             materials=dict(m=dict(E=E, nu=draw(st.floats(-0.5, 0.45)), density=1000.0)),
             regions=[dict(name="block", material="m", rectangle=[0.1, 0.0, 0.1 + w, h_dom],
                           seeding=seeding)],
             bcs=[dict(tag="left", type="prescribe",
                       u=[draw(st.floats(-1e-3, 1e-3)), 0.0])])
    load = draw(st.sampled_from(["traction", "pressure", "body", "point", "none"]))
    if load == "traction":
        d["bcs"].append(dict(tag="right", type="traction",
                             t=[draw(st.floats(-1e6, 1e6)), draw(st.floats(-1e6, 1e6))]))
    elif load == "pressure":
        d["bcs"].append(dict(tag="top", type="pressure", p=draw(st.floats(-1e6, 1e6))))
    elif load == "body":
        d["body_forces"] = [dict(region="block", gravity=[0.0, -9.81])]
    elif load == "point":
        d["point_forces"] = [dict(near=[0.1 + w / 2, h_dom / 2], F=[0.0, -1e3])]
    if draw(st.booleans()):
        d["bcs"].append(dict(tag="bottom", type="roller"))
    return d


JUNK = st.one_of(st.none(), st.booleans(), st.integers(-10**30, 10**30),
                 st.sampled_from([10**400, -1, 0, 2**64]),
                 st.floats(allow_nan=True, allow_infinity=True),
                 st.sampled_from([1e308, 1e-300, -0.0, 5e-324]),
                 st.text(max_size=8), st.lists(st.integers(-3, 3), max_size=5),
                 st.dictionaries(st.text(max_size=4), st.integers(), max_size=3),
                 st.sampled_from(["left", "top", "block", "m", "hex", "random", "balance"]))


def paths(d, prefix=()):
    """Every key path of a nested dict/list."""
    out = []
    items = d.items() if isinstance(d, dict) else enumerate(d) if isinstance(d, list) else []
    for k, v in items:
        out.append(prefix + (k,))
        out.extend(paths(v, prefix + (k,)))
    return out


def corrupted(draw, scene):
    """A copy of ``scene`` with one or two keys dropped or replaced by junk."""
    d = copy.deepcopy(scene)
    for _ in range(draw(st.integers(1, 2))):
        path = draw(st.sampled_from(paths(d)))
        parent = d
        for k in path[:-1]:
            parent = parent[k]
        if draw(st.booleans()) and isinstance(parent, dict):
            del parent[path[-1]]
        else:
            parent[path[-1]] = draw(JUNK)
    return d


@st.composite
def invalid_scenes(draw):
    return corrupted(draw, draw(valid_scenes()))


@settings(max_examples=40, **SETTINGS)
@given(valid_scenes())
def test_valid_scenes_solve_with_a_small_residual(scene):
    r = run_scene(scene, write=False)
    assert r.summary["residual"] < 1e-8
    assert all(math.isfinite(v) for v in (r.summary["max_displacement"],
                                          r.summary["max_rotation"]))


@settings(max_examples=80, **SETTINGS)
@given(invalid_scenes())
def test_invalid_scenes_raise_only_the_packages_errors(scene):
    try:
        r = run_scene(scene, write=False)
    except DemStaticError as error:
        message = str(error)
        assert message and "\n" not in message and len(message) < 600, message
    else:
        assert r.summary["residual"] < 1e-6


@settings(max_examples=25, **SETTINGS)
@given(invalid_scenes())
def test_invalid_scene_files_give_exit_0_or_2_and_one_line(tmp_path_factory, scene):
    import contextlib
    import io
    import tomllib

    from dem_static.cli import main
    from dem_static.scene.spec import dump_toml
    try:
        text = dump_toml(scene)
        if tomllib.loads(text) != scene:
            return                          # not representable in TOML (None, nan keys...)
    except Exception:
        return
    path = tmp_path_factory.mktemp("p") / "s.toml"
    path.write_text(text)
    err, out = io.StringIO(), io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
        code = main(["run", str(path), "--quiet"])
    lines = [line for line in err.getvalue().splitlines() if line.strip()]
    assert code in (0, 2), err.getvalue()
    if code == 2:
        assert len(lines) == 1 and lines[0].startswith("dem-static run: error: "), lines


# ------------------------------------------------------------------ 3D scenes (issue 23)
@st.composite
def valid_boxes(draw):
    size = [draw(st.floats(0.2, 1.0)) for _ in range(3)]
    h = min(size) / draw(st.integers(2, 4))
    kind = draw(st.sampled_from(["cubic", "bcc", "random"]))
    seeding = dict(type=kind, h=h)
    if kind == "random":
        seeding.update(lloyd=draw(st.integers(0, 2)), seed=draw(st.integers(0, 5)))
    d = {"mode": "3d", "materials": {"m": {"E": draw(st.floats(1e6, 1e12)),
                                           "nu": draw(st.floats(0.0, 0.45)), "density": 1e3}},
         "box": {"lo": [0.0, 0.0, 0.0], "hi": size, "region": "m", "seeding": seeding},
         "bcs": [{"tag": "xmin", "type": "prescribe"}]}
    load = draw(st.sampled_from(["traction", "pressure", "body", "point"]))
    if load == "traction":
        d["bcs"].append({"tag": "xmax", "type": "traction",
                         "t": [draw(st.floats(-1e6, 1e6)) for _ in range(3)]})
    elif load == "pressure":
        d["bcs"].append({"tag": "zmax", "type": "pressure", "p": draw(st.floats(-1e6, 1e6))})
    elif load == "body":
        d["body_forces"] = [{"region": "m", "gravity": [0.0, 0.0, -9.81]}]
    else:
        d["point_forces"] = [{"near": [s / 2 for s in size], "F": [0.0, 0.0, -1e3]}]
    if draw(st.booleans()):
        d["sections"] = [{"name": "s", "point": [s / 2 for s in size],
                          "normal": [draw(st.floats(-1, 1)) for _ in range(3)]}]
    return d


@st.composite
def invalid_boxes(draw):
    return corrupted(draw, draw(valid_boxes()))


@settings(max_examples=40, **SETTINGS)
@given(invalid_boxes())
def test_invalid_3d_scenes_raise_only_the_packages_errors(scene):
    """A valid box scene with one or two keys dropped or replaced by junk: either it runs (a
    small residual, finite answers) or it is refused with one line of the package's errors;
    runs estimated over 5 s are refused up front (DEM_STATIC_MAX_SECONDS), which keeps the
    junk from starting a long one."""
    import os
    import warnings
    old = os.environ.get("DEM_STATIC_MAX_SECONDS")
    os.environ["DEM_STATIC_MAX_SECONDS"] = "5"
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            r = run_scene(scene, write=False)
    except DemStaticError as error:
        message = str(error)
        assert message and "\n" not in message and len(message) < 600, message
    else:
        assert r.summary["residual"] < 1e-6
        assert math.isfinite(r.summary["max_displacement"])
        for s in r.summary["sections"].values():
            assert all(math.isfinite(v) for v in (s["N"], s["Q"], s["M"]))
    finally:
        if old is None:
            os.environ.pop("DEM_STATIC_MAX_SECONDS", None)
        else:
            os.environ["DEM_STATIC_MAX_SECONDS"] = old


# ------------------------------------------------------------------ expressions (issue 23)
LEAVES = st.one_of(st.sampled_from(["x", "y", "pi", "0", "2", "-2", "1e308", "1e-308", "0.5",
                                    "10**400", "__import__", "z", "True", "'a'", "[1]"]),
                   st.floats(allow_nan=False, allow_infinity=False).map(repr))


def _combine(children):
    ops = st.sampled_from(["+", "-", "*", "/", "**", "%", "//", "@", "and"])
    funcs = st.sampled_from(["sqrt", "sin", "cos", "tan", "exp", "log", "abs", "atan2",
                             "hypot", "eval", "open"])
    return st.one_of(
        st.tuples(children, ops, children).map(lambda t: f"({t[0]} {t[1]} {t[2]})"),
        st.tuples(funcs, children).map(lambda t: f"{t[0]}({t[1]})"),
        st.tuples(funcs, children, children).map(lambda t: f"{t[0]}({t[1]}, {t[2]})"),
        children.map(lambda c: f"-{c}"))


EXPRESSIONS = st.one_of(st.recursive(LEAVES, _combine, max_leaves=12),
                        st.text(alphabet="xy0123456789.+-*/()e ,piqrst", max_size=40),
                        st.sampled_from(["(" * 300 + "x" + ")" * 300, "x" + "+x" * 600,
                                         "-" * 999 + "x", "(-2) ** 0.5", "2 ** 2 ** 2 ** 2 ** 9"]))


@settings(max_examples=200, **SETTINGS)
@given(EXPRESSIONS)
def test_expressions_compile_and_evaluate_or_raise_one_line(text):
    """Any string as a scene expression: it compiles and evaluates to finite real numbers,
    or raises one line of SceneError naming the key (never a TypeError, OverflowError,
    RecursionError or a complex number)."""
    import numpy as np

    from dem_static.errors import SceneError
    from dem_static.scene.expressions import compile_expression
    points = np.array([[0.0, 0.0], [0.5, -0.25], [2.0, 1.0]])
    try:
        values = compile_expression(text, "bcs[0].p")(points)
    except SceneError as error:
        message = str(error)
        assert message.startswith("bcs[0].p") and "\n" not in message and len(message) < 600
    else:
        assert values.dtype == float and values.shape == (3,) and np.all(np.isfinite(values))

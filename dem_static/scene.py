"""Scene files: a whole DEM computation described in TOML, validated before any work starts.

A scene gives the mode, the materials, the regions (boundaries of segments and arcs with edge
tags, a seeding each), a size field, the boundary conditions and loads per tag, body forces
per region, point constraints and forces, the sections to report and the output files. The
format, key by key, is in README.md ("Scene files"); the examples are in
``verification/scenes/``.

    >>> from dem_static.scene import run_scene
    >>> r = run_scene({
    ...     "mode": "plane_stress",
    ...     "materials": {"steel": {"E": 200e9, "nu": 0.3}},
    ...     "regions": [{"name": "plate", "material": "steel", "rectangle": [0, 0, 1, 1],
    ...                  "seeding": {"type": "lattice", "h": 0.25}}],
    ...     "bcs": [{"tag": "left", "type": "roller"},
    ...             {"tag": "right", "type": "traction", "t": [1e6, 0.0]}],
    ...     "constraints": [{"near": [0.0, 0.0], "uy": 0.0}]})
    >>> r.u.shape, r.summary["particles"]
    ((16, 2), 16)

Validation raises :class:`SceneError` with a one-line message naming the key and its value,
e.g. ``materials.steel.nu = 0.7: must be in (-1, 0.5)`` or ``bcs[2].tag = 'tpo': unknown
tag; known: bottom, left, right, top``. Unknown keys are errors. Output paths are checked
for writability during validation, before any meshing or solving.

Units: SI throughout (m, Pa, N, kg/m^3, m/s^2); arc angles in degrees.
"""

from __future__ import annotations

import difflib
import json
import math
import os
import sys
import threading
import time
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from .materials import MODES, Material

__all__ = ["SceneError", "SceneSpec", "SceneResult", "load_scene", "validate_scene",
           "run_scene", "write_npz", "format_summary"]


class SceneError(ValueError):
    """A scene that cannot be run; the message names the key, its value and the problem."""


# ====================================================================== small validators
def _fmt(value) -> str:
    return repr(value) if not isinstance(value, float) else f"{value!r}"


def _err(path: str, value, problem: str) -> SceneError:
    return SceneError(f"{path} = {_fmt(value)}: {problem}")


def _keys(table, path: str, required=(), optional=()) -> dict:
    """Check that ``table`` is a table with the ``required`` keys and no unknown keys."""
    if not isinstance(table, dict):
        raise _err(path, table, "must be a table")
    allowed = _unique(list(required) + list(optional))
    for key in table:
        if key not in allowed:
            close = difflib.get_close_matches(str(key), allowed, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise SceneError(f"{_join(path, key)}: unknown key{hint}; allowed: "
                             f"{', '.join(allowed)}")
    for key in required:
        if key not in table:
            raise SceneError(f"{_join(path, key)}: missing")
    return table


def _join(path: str, key) -> str:
    if isinstance(key, int):
        return f"{path}[{key}]"
    return f"{path}.{key}" if path else str(key)


def _number(value, path: str, lo=None, hi=None, lo_open=False, hi_open=False,
            integer=False) -> float:
    """A finite number (bools are not numbers) within optional bounds."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise _err(path, value, "must be a number")
    if not math.isfinite(value):
        raise _err(path, value, "must be finite")
    if integer and int(value) != value:
        raise _err(path, value, "must be an integer")
    bad_lo = lo is not None and (value <= lo if lo_open else value < lo)
    bad_hi = hi is not None and (value >= hi if hi_open else value > hi)
    if bad_lo or bad_hi:
        if lo is not None and hi is not None:
            interval = f"{'(' if lo_open else '['}{lo}, {hi}{')' if hi_open else ']'}"
            raise _err(path, value, f"must be in {interval}")
        if lo is not None:
            raise _err(path, value, f"must be {'>' if lo_open else '>='} {lo}")
        raise _err(path, value, f"must be {'<' if hi_open else '<='} {hi}")
    return int(value) if integer else float(value)


def _string(value, path: str, choices=None) -> str:
    if not isinstance(value, str) or not value:
        raise _err(path, value, "must be a non-empty string")
    if choices is not None and value not in choices:
        raise _err(path, value, f"must be one of {', '.join(choices)}")
    return value


def _bool(value, path: str) -> bool:
    if not isinstance(value, bool):
        raise _err(path, value, "must be true or false")
    return value


def _vector(value, path: str, n=2) -> np.ndarray:
    if not isinstance(value, list) or len(value) != n:
        raise _err(path, value, f"must be a list of {n} numbers")
    return np.array([_number(v, _join(path, k)) for k, v in enumerate(value)])


def _matrix(value, path: str) -> np.ndarray:
    if not isinstance(value, list) or len(value) != 2:
        raise _err(path, value, "must be a 2x2 matrix [[a, b], [c, d]]")
    return np.stack([_vector(row, _join(path, k)) for k, row in enumerate(value)])


def _points(value, path: str, minimum=2) -> np.ndarray:
    if not isinstance(value, list) or len(value) < minimum:
        raise _err(path, value, f"must be a list of at least {minimum} points [x, y]")
    return np.stack([_vector(p, _join(path, k)) for k, p in enumerate(value)])


def _list(value, path: str) -> list:
    if not isinstance(value, list):
        raise _err(path, value, "must be an array of tables")
    return value


# ====================================================================== the parsed scene
@dataclass(eq=False)
class SceneSpec:
    """A validated scene: meshing and model objects plus plain lists of conditions."""

    source: str
    title: str
    mode: str
    thickness: float
    beta: float
    hoop: str
    materials: dict            # material name -> Material
    region_material: dict      # region name -> Material
    scene: Any                 # meshing.Scene
    size: Any                  # meshing.SizeField or None
    chord_tol: float | None
    bcs: list
    body_forces: list
    constraints: list
    point_forces: list
    sections: list
    outputs: dict
    solver: dict
    data: dict = field(repr=False, default_factory=dict)

    @property
    def tags(self) -> list[str]:
        """Outer edge tags (the ones boundary conditions may name), in scene order."""
        return _unique([se.tag for se in self.scene.edges if not se.is_interface])

    @property
    def interfaces(self) -> list[str]:
        return _unique([se.tag for se in self.scene.edges if se.is_interface])

    @property
    def region_names(self) -> list[str]:
        return [r.name for r in self.scene.regions]


def _unique(items):
    return list(dict.fromkeys(items))


TOP_KEYS = ("mode", "title", "description", "thickness", "beta", "hoop", "chord_tol",
            "materials", "size_field", "regions", "bcs", "body_forces", "constraints", "point_forces",
            "sections", "outputs", "solver")


def load_scene(path) -> dict:
    """Read a TOML scene file into a dict (syntax errors become :class:`SceneError`)."""
    path = Path(path)
    try:
        with open(path, "rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise SceneError(f"{path}: no such scene file") from None
    except tomllib.TOMLDecodeError as err:
        raise SceneError(f"{path}: TOML syntax error: {err}") from None
    except OSError as err:
        raise SceneError(f"{path}: cannot read the scene file ({err.strerror})") from None


def validate_scene(data: dict, source: str = "<dict>", check_outputs: bool = True,
                   overrides: dict | None = None) -> SceneSpec:
    """Validate a scene dict completely and build its geometry (no meshing, no solving).

    ``overrides`` may set ``solver``, ``vtk``, ``npz`` (e.g. from the command line);
    output paths are checked for writability when ``check_outputs``.
    """
    from meshing import GeometryError, Scene

    _keys(data, "", required=("mode", "materials", "regions"), optional=TOP_KEYS)
    mode = _string(data["mode"], "mode", MODES)
    title = _string(data.get("title", Path(source).stem), "title")
    if "description" in data and not isinstance(data["description"], str):
        raise _err("description", data["description"], "must be a string")
    thickness = _number(data.get("thickness", 1.0), "thickness", lo=0, lo_open=True)
    if mode == "axisymmetric" and "thickness" in data:
        raise _err("thickness", data["thickness"], "not used in axisymmetric mode (the weight "
                                                   "is r); remove it")
    beta = _number(data.get("beta", 1.0), "beta", lo=0)
    hoop = _string(data.get("hoop", "seed"), "hoop", ("seed", "cell"))
    chord_tol = data.get("chord_tol")
    if chord_tol is not None:
        chord_tol = _number(chord_tol, "chord_tol", lo=0, lo_open=True)

    materials = _materials(data["materials"])
    size = _size_field(data["size_field"], "size_field") if "size_field" in data else None
    regions, region_material = _regions(data["regions"], materials, size)
    try:
        scene = Scene(regions, chord_tol=chord_tol)
    except GeometryError as err:
        raise SceneError(f"regions: {err}") from None
    spec = SceneSpec(source=source, title=title, mode=mode, thickness=thickness, beta=beta,
                     hoop=hoop,
                     materials=materials, region_material=region_material, scene=scene,
                     size=size, chord_tol=chord_tol, bcs=[], body_forces=[], constraints=[],
                     point_forces=[], sections=[], outputs={}, solver={}, data=data)
    if mode == "axisymmetric":     # arcs included: their chords at the check tolerance
        xmin = min(float(scene.region_polygon(k).xy[:, 0].min()) for k in range(len(regions)))
        if xmin < -scene.tol:
            raise SceneError(f"regions: axisymmetric mode needs r = x >= 0 everywhere; the "
                             f"boundary reaches x = {xmin:.6g}")
    spec.bcs = _bcs(data.get("bcs", []), spec)
    spec.body_forces = _body_forces(data.get("body_forces", []), spec)
    spec.constraints = _constraints(data.get("constraints", []), spec)
    spec.point_forces = _point_forces(data.get("point_forces", []), spec)
    spec.sections = _sections(data.get("sections", []), spec)
    spec.solver = _solver(data.get("solver", {}), overrides or {})
    spec.outputs = _outputs(data.get("outputs", {}), spec, overrides or {})
    if check_outputs:
        for key in ("vtk", "npz"):
            if spec.outputs.get(key):
                for p in output_files(spec, key):
                    check_writable(p, spec.outputs["origin"][key])
    return spec


def _materials(table) -> dict:
    if not isinstance(table, dict) or not table:
        raise _err("materials", table, "must be a table of named materials, e.g. "
                                       "[materials.steel] E = 210e9, nu = 0.3")
    out = {}
    for name, m in table.items():
        path = f"materials.{name}"
        _keys(m, path, required=("E", "nu"), optional=("density",))
        E = _number(m["E"], f"{path}.E", lo=0, lo_open=True)
        nu = _number(m["nu"], f"{path}.nu", lo=-1, hi=0.5, lo_open=True, hi_open=True)
        rho = _number(m.get("density", 0.0), f"{path}.density", lo=0)
        out[name] = Material(E, nu, rho)
    return out


def _size_field(table, path):
    from meshing import Refinement, SizeField

    if isinstance(table, (int, float)) and not isinstance(table, bool):
        return SizeField(_number(table, path, lo=0, lo_open=True))
    _keys(table, path, required=("h_far",), optional=("refinements",))
    h_far = _number(table["h_far"], f"{path}.h_far", lo=0, lo_open=True)
    refs = []
    for k, r in enumerate(_list(table.get("refinements", []), f"{path}.refinements")):
        rp = f"{path}.refinements[{k}]"
        _keys(r, rp, required=("a", "h"), optional=("b", "rate"))
        b = _vector(r["b"], f"{rp}.b") if "b" in r else None
        refs.append(Refinement(tuple(_vector(r["a"], f"{rp}.a")),
                               _number(r["h"], f"{rp}.h", lo=0, lo_open=True),
                               _number(r.get("rate", 0.2), f"{rp}.rate", lo=0),
                               None if b is None else tuple(b)))
    return SizeField(h_far, tuple(refs))


SEEDING_KEYS = {"lattice": ("kind", "h", "fit", "margin"),
                "random": ("h", "lloyd", "seed", "jitter", "margin"),
                "layered": ("layers", "h", "sides")}


def _seeding(table, path, has_size):
    from meshing import Lattice, Layered, RandomSeeding

    if not isinstance(table, dict):
        raise _err(path, table, "must be a table, e.g. {type = \"lattice\", h = 0.1}")
    kind = _string(table.get("type"), f"{path}.type", tuple(SEEDING_KEYS)) \
        if "type" in table else None
    if kind is None:
        raise SceneError(f"{path}.type: missing (one of {', '.join(SEEDING_KEYS)})")
    _keys(table, path, optional=("type",) + SEEDING_KEYS[kind])
    h = None
    if "h" in table:
        h = (_size_field(table["h"], f"{path}.h") if isinstance(table["h"], dict)
             else _number(table["h"], f"{path}.h", lo=0, lo_open=True))
    elif not has_size:
        raise SceneError(f"{path}.h: missing (no [size_field] gives a default spacing)")
    if kind == "lattice":
        if isinstance(h, dict) or (h is not None and not isinstance(h, float)):
            raise _err(f"{path}.h", table["h"], "a lattice needs a number")
        return Lattice(_string(table.get("kind", "square"), f"{path}.kind", ("square", "hex")),
                       h=h, fit=_bool(table.get("fit", True), f"{path}.fit"),
                       margin=_number(table.get("margin", 0.3), f"{path}.margin", lo=0))
    if kind == "random":
        return RandomSeeding(
            h=h, lloyd=_number(table.get("lloyd", 10), f"{path}.lloyd", lo=0, integer=True),
            seed=_number(table.get("seed", 0), f"{path}.seed", lo=0, integer=True),
            jitter=_number(table.get("jitter", 0.35), f"{path}.jitter", lo=0, hi=0.5,
                           hi_open=True),
            margin=_number(table.get("margin", 0.3), f"{path}.margin", lo=0))
    if "layers" not in table:
        raise SceneError(f"{path}.layers: missing")
    layers = _number(table["layers"], f"{path}.layers", lo=1, integer=True)
    sides = table.get("sides", [1, 3])
    if not isinstance(sides, list) or len(sides) != 2 or \
            sorted(_number(s, f"{path}.sides", lo=0, hi=3, integer=True) for s in sides) \
            not in ([0, 2], [1, 3]):
        raise _err(f"{path}.sides", sides, "must be two opposite edge indices, [0, 2] or [1, 3]")
    return Layered(layers, h=h, sides=(int(sides[0]), int(sides[1])))


def _edge(e, path):
    from meshing import Arc, Segment

    if not isinstance(e, dict):
        raise _err(path, e, "must be a table {type = \"segment\" | \"arc\", ...}")
    kind = _string(e.get("type"), f"{path}.type", ("segment", "arc")) if "type" in e else None
    if kind is None:
        raise SceneError(f"{path}.type: missing (segment or arc)")
    tag = _tag(e.get("tag"), f"{path}.tag")
    if kind == "segment":
        _keys(e, path, required=("type", "start", "end"), optional=("tag",))
        return Segment(tuple(_vector(e["start"], f"{path}.start")),
                       tuple(_vector(e["end"], f"{path}.end")), tag)
    _keys(e, path, required=("type", "center", "radius", "start_deg", "end_deg"),
          optional=("tag",))
    a0 = _number(e["start_deg"], f"{path}.start_deg")
    a1 = _number(e["end_deg"], f"{path}.end_deg")
    if not 0 < abs(a1 - a0) <= 360:
        raise _err(f"{path}.end_deg", e["end_deg"], f"the arc from start_deg = {a0:g} must "
                                                    f"sweep a non-zero angle of at most 360")
    return Arc(tuple(_vector(e["center"], f"{path}.center")),
               _number(e["radius"], f"{path}.radius", lo=0, lo_open=True),
               math.radians(a0), math.radians(a1), tag)


def _tag(value, path):
    if value is None or value == "":
        return None
    if not isinstance(value, str) or "|" in value:
        raise _err(path, value, "must be a string without '|' (\"\" or omitted: an "
                                "interface edge shared with another region)")
    return value


def _regions(items, materials, size):
    from meshing import Region, polygon, rectangle

    if not isinstance(items, list) or not items:
        raise _err("regions", items, "must be a non-empty array of tables [[regions]]")
    regions, region_material = [], {}
    shapes = ("rectangle", "polygon", "boundary")
    for k, r in enumerate(items):
        path = f"regions[{k}]"
        _keys(r, path, required=("name", "material", "seeding"), optional=shapes + ("tags",))
        name = _string(r["name"], f"{path}.name")
        if "|" in name:
            raise _err(f"{path}.name", name, "must not contain '|'")
        if name in region_material:
            raise _err(f"{path}.name", name, "duplicate region name")
        mat = _string(r["material"], f"{path}.material")
        if mat not in materials:
            raise _err(f"{path}.material", mat,
                       f"unknown material; known: {', '.join(materials)}")
        given = [s for s in shapes if s in r]
        if len(given) != 1:
            raise SceneError(f"{path}: give exactly one of {', '.join(shapes)}"
                             + (f" (got {', '.join(given)})" if given else ""))
        shape = given[0]
        if "tags" in r and shape == "boundary":
            raise SceneError(f"{path}.tags: unknown key with boundary (tag each edge instead)")
        if shape == "rectangle":
            x0, y0, x1, y1 = _vector(r["rectangle"], f"{path}.rectangle", 4)
            if not (x1 > x0 and y1 > y0):
                raise _err(f"{path}.rectangle", r["rectangle"], "must be [x0, y0, x1, y1] "
                                                                "with x1 > x0 and y1 > y0")
            tags = _tags(r.get("tags", ["bottom", "right", "top", "left"]), f"{path}.tags", 4)
            edges = rectangle(x0, y0, x1, y1, tags)
        elif shape == "polygon":
            pts = _points(r["polygon"], f"{path}.polygon", 3)
            if "tags" not in r:
                raise SceneError(f"{path}.tags: missing (one tag per edge, or one string)")
            edges = polygon(pts, _tags(r["tags"], f"{path}.tags", len(pts)))
        else:
            b = r["boundary"]
            if not isinstance(b, list) or len(b) < 2:
                raise _err(f"{path}.boundary", b, "must be an array of at least 2 edges")
            edges = [_edge(e, f"{path}.boundary[{j}]") for j, e in enumerate(b)]
        seeding = _seeding(r["seeding"], f"{path}.seeding", size is not None)
        regions.append(_region(Region, name, edges, seeding, path))
        region_material[name] = materials[mat]
    return regions, region_material


def _region(Region, name, edges, seeding, path):
    from meshing import GeometryError
    try:
        return Region(name, edges, seeding=seeding)
    except GeometryError as err:
        raise SceneError(f"{path}: {err}") from None


def _tags(value, path, n):
    if isinstance(value, str):
        return [_tag(value, path)] * n
    if not isinstance(value, list) or len(value) != n:
        raise _err(path, value, f"must be one string or a list of {n} tags")
    return [_tag(v, _join(path, k)) for k, v in enumerate(value)]


BC_KEYS = {"prescribe": ("u", "gradient"), "roller": ("value",), "traction": ("t",),
           "pressure": ("p",)}


def _known_tag(value, path, spec):
    tag = _string(value, path)
    if tag not in spec.tags:
        hint = " (an interface: boundary conditions act on outer edges)" \
            if tag in spec.interfaces else ""
        raise _err(path, tag, f"unknown tag{hint}; known: {', '.join(spec.tags)}")
    return tag


def _known_region(value, path, spec):
    name = _string(value, path)
    if name not in spec.region_names:
        raise _err(path, name, f"unknown region; known: {', '.join(spec.region_names)}")
    return name


def _bcs(items, spec):
    out, kinematic = [], {}
    for k, bc in enumerate(_list(items, "bcs")):
        path = f"bcs[{k}]"
        if not isinstance(bc, dict):
            raise _err(path, bc, "must be a table")
        if "type" not in bc:
            raise SceneError(f"{path}.type: missing (one of {', '.join(BC_KEYS)})")
        kind = _string(bc["type"], f"{path}.type", tuple(BC_KEYS))
        _keys(bc, path, required=("tag", "type"), optional=BC_KEYS[kind])
        item = dict(type=kind, tag=_known_tag(bc["tag"], f"{path}.tag", spec))
        if kind in ("prescribe", "roller"):
            if item["tag"] in kinematic:
                raise _err(f"{path}.tag", item["tag"], f"already has a wall "
                                                       f"({kinematic[item['tag']]})")
            kinematic[item["tag"]] = f"bcs[{k}], {kind}"
        if kind == "prescribe":
            item["u"] = _vector(bc.get("u", [0.0, 0.0]), f"{path}.u")
            item["gradient"] = (_matrix(bc["gradient"], f"{path}.gradient")
                                if "gradient" in bc else None)
        elif kind == "roller":
            item["value"] = _number(bc.get("value", 0.0), f"{path}.value")
        elif kind == "traction":
            if "t" not in bc:
                raise SceneError(f"{path}.t: missing (traction vector [tx, ty], Pa)")
            item["t"] = _vector(bc["t"], f"{path}.t")
        else:
            if "p" not in bc:
                raise SceneError(f"{path}.p: missing (pressure, Pa)")
            item["p"] = _number(bc["p"], f"{path}.p")
        out.append(item)
    return out


def _body_forces(items, spec):
    out = []
    for k, b in enumerate(_list(items, "body_forces")):
        path = f"body_forces[{k}]"
        _keys(b, path, required=("region",), optional=("b", "gravity"))
        region = _known_region(b["region"], f"{path}.region", spec)
        if ("b" in b) == ("gravity" in b):
            raise SceneError(f"{path}: give exactly one of b (N/m^3) or gravity (m/s^2)")
        if "b" in b:
            vec = _vector(b["b"], f"{path}.b")
        else:
            g = _vector(b["gravity"], f"{path}.gravity")
            rho = spec.region_material[region].density
            if rho == 0:
                raise _err(f"{path}.gravity", b["gravity"], f"region {region!r} has a material "
                                                            f"of density 0")
            vec = rho * g
        out.append(dict(region=region, b=vec))
    return out


SELECTORS = ("near", "tag", "region")


def _selector(c, path, spec):
    given = [s for s in SELECTORS if s in c]
    if not given or (len(given) > 1 and sorted(given) != ["near", "region"]):
        raise SceneError(f"{path}: select the particles with one of near = [x, y], tag = "
                         f"\"...\" or region = \"...\" (near may be combined with region)")
    sel = {}
    if "near" in c:
        sel["near"] = _vector(c["near"], f"{path}.near")
    if "tag" in c:
        sel["tag"] = _known_tag(c["tag"], f"{path}.tag", spec)
    if "region" in c:
        sel["region"] = _known_region(c["region"], f"{path}.region", spec)
    return sel


def _constraints(items, spec):
    out = []
    for k, c in enumerate(_list(items, "constraints")):
        path = f"constraints[{k}]"
        _keys(c, path, optional=SELECTORS + ("ux", "uy", "theta", "gradient", "dofs"))
        sel = _selector(c, path, spec)
        values = {d: _number(c[d], f"{path}.{d}") for d in ("ux", "uy", "theta") if d in c}
        gradient = _matrix(c["gradient"], f"{path}.gradient") if "gradient" in c else None
        if gradient is not None and values:
            raise SceneError(f"{path}: give either gradient (u = G x, theta = skew G) or "
                             f"values ux/uy/theta, not both")
        if gradient is None and not values:
            raise SceneError(f"{path}: nothing constrained: give ux, uy and/or theta, or "
                             f"gradient")
        dofs = c.get("dofs", ["ux", "uy", "theta"])
        if "dofs" in c and gradient is None:
            raise SceneError(f"{path}.dofs: unknown key without gradient")
        if not isinstance(dofs, list) or not dofs:
            raise _err(f"{path}.dofs", dofs, "must be a non-empty list of ux, uy, theta")
        for j, d in enumerate(dofs):
            _string(d, f"{path}.dofs[{j}]", ("ux", "uy", "theta"))
        out.append(dict(select=sel, values=values, gradient=gradient, dofs=dofs))
    return out


def _point_forces(items, spec):
    out = []
    for k, c in enumerate(_list(items, "point_forces")):
        path = f"point_forces[{k}]"
        _keys(c, path, optional=("near", "region", "F", "torque"))
        if "near" not in c:
            raise SceneError(f"{path}.near: missing (the force acts on the particle nearest "
                             f"to this point)")
        sel = _selector(c, path, spec)
        F = _vector(c.get("F", [0.0, 0.0]), f"{path}.F")
        out.append(dict(select=sel, F=F, torque=_number(c.get("torque", 0.0),
                                                        f"{path}.torque")))
    return out


def _sections(items, spec):
    out, names = [], set()
    for k, s in enumerate(_list(items, "sections")):
        path = f"sections[{k}]"
        _keys(s, path, required=("point",),
              optional=("name", "polyline", "interface", "side", "normal"))
        name = _string(s.get("name", f"section{k}"), f"{path}.name")
        if name in names:
            raise _err(f"{path}.name", name, "duplicate section name")
        names.add(name)
        item = dict(name=name, point=_vector(s["point"], f"{path}.point"),
                    normal=_vector(s["normal"], f"{path}.normal") if "normal" in s else None)
        if item["normal"] is not None and np.hypot(*item["normal"]) == 0:
            raise _err(f"{path}.normal", s["normal"], "must be a non-zero vector")
        if ("polyline" in s) == ("interface" in s):
            raise SceneError(f"{path}: give exactly one of polyline = [[x, y], ...] or "
                             f"interface = \"A|B\"")
        if "polyline" in s:
            if "side" in s:
                raise SceneError(f"{path}.side: unknown key with polyline (the chosen side "
                                 f"is the polyline's left)")
            item["polyline"] = _points(s["polyline"], f"{path}.polyline")
        else:
            tag = _string(s["interface"], f"{path}.interface")
            if tag not in spec.interfaces:
                raise _err(f"{path}.interface", tag, "unknown interface; known: "
                           + (", ".join(spec.interfaces) or "none (one region)"))
            if "side" not in s:
                raise SceneError(f"{path}.side: missing (the region whose forces are summed)")
            side = _string(s["side"], f"{path}.side", tuple(tag.split("|")))
            item.update(interface=tag, side=side)
        out.append(item)
    return out


def _solver(table, overrides):
    _keys(table, "solver", optional=("type", "tol", "maxiter"))
    kind = _string(table.get("type", "direct"), "solver.type", ("direct", "amg", "relax"))
    tol = table.get("tol")          # None: the solver's own default (amg 1e-10, relax 1e-8)
    if tol is not None:
        tol = _number(tol, "solver.tol", lo=0, lo_open=True)
    maxiter = table.get("maxiter")
    if maxiter is not None:
        maxiter = _number(maxiter, "solver.maxiter", lo=1, integer=True)
    if overrides.get("solver"):
        kind = _string(overrides["solver"], "--solver", ("direct", "amg", "relax"))
    return dict(type=kind, tol=tol, maxiter=maxiter)


def _outputs(table, spec, overrides):
    _keys(table, "outputs", optional=("vtk", "npz", "links", "revolve"))
    out = dict(vtk=None, npz=None, links=True, revolve=None, origin={})
    for key in ("vtk", "npz"):
        origin = f"--{key}" if overrides.get(key) else f"outputs.{key}"
        value = overrides.get(key) or table.get(key)
        if value is not None:
            value = _string(value, origin)
            suffixes = (".vtu", ".vtp") if key == "vtk" else (".npz",)
            if Path(value).suffix not in suffixes:
                raise _err(origin, value, f"must end in {' or '.join(suffixes)}")
            out[key], out["origin"][key] = value, origin
    out["links"] = _bool(table.get("links", True), "outputs.links")
    if "revolve" in table:
        if spec.mode != "axisymmetric":
            raise _err("outputs.revolve", table["revolve"], "only for axisymmetric scenes")
        out["revolve"] = _number(table["revolve"], "outputs.revolve", lo=0, hi=360,
                                 lo_open=True)
    return out


def output_files(spec_or_outputs, key) -> list[Path]:
    """Every file an output writes (VTK: particles, links, revolved)."""
    from .export import vtk_files
    outputs = spec_or_outputs.outputs if hasattr(spec_or_outputs, "outputs") else spec_or_outputs
    if key == "npz":
        return [Path(outputs["npz"])]
    return list(vtk_files(outputs["vtk"], links=outputs["links"],
                          revolve=outputs["revolve"]).values())


def check_writable(path, what="output") -> None:
    """Raise :class:`SceneError` unless ``path`` can be written (tested by creating and
    removing a temporary file next to it, which is what the atomic write will do)."""
    path = Path(path)
    parent = path.parent if str(path.parent) else Path(".")
    if path.is_dir():
        raise _err(what, str(path), "is a directory")
    if not parent.is_dir():
        raise _err(what, str(path), f"directory {str(parent)!r} does not exist")
    probe = parent / f".{path.name}.{os.getpid()}.probe"
    try:
        with open(probe, "wb"):
            pass
        os.remove(probe)
    except OSError as err:
        raise _err(what, str(path), f"cannot write there ({err.strerror})") from None
    if path.exists() and not os.access(path, os.W_OK):
        raise _err(what, str(path), "exists and is not writable")


# ====================================================================== running a scene
@dataclass(eq=False)
class SceneResult:
    """Result of :func:`run_scene`: the arrays written to the ``.npz`` file plus the summary.

    Particle arrays are in the tessellation's particle order. ``stress`` is (N, 3)
    [sxx, syy, sxy] in plane modes, (N, 4) [srr, szz, srz, stt] in axisymmetric mode (Pa);
    ``volume`` is V_i (m^3; per radian in axisymmetric mode); ``eps_v`` the volumetric strain.
    """

    seeds: np.ndarray
    region: np.ndarray
    region_names: tuple
    u: np.ndarray
    theta: np.ndarray
    stress: np.ndarray
    stress_components: tuple
    volume: np.ndarray
    area: np.ndarray
    eps_v: np.ndarray
    cell_offsets: np.ndarray
    cell_vertices: np.ndarray
    summary: dict
    problem: Any = field(repr=False, default=None)
    solution: Any = field(repr=False, default=None)
    tessellation: Any = field(repr=False, default=None)
    spec: Any = field(repr=False, default=None)

    NPZ_FIELDS = ("seeds", "region", "region_names", "u", "theta", "stress",
                  "stress_components", "volume", "area", "eps_v", "cell_offsets",
                  "cell_vertices")


class Stages:
    """Times of the named stages; with ``progress``, a line on stderr for every stage that
    takes longer than ``after`` seconds (printed when it passes that mark, then at its end)."""

    def __init__(self, progress: Callable[[str], None] | None = None, after: float = 1.0):
        self.times: dict[str, float] = {}
        self.progress, self.after = progress, after

    def run(self, name: str, func, *args, **kwargs):
        announced = threading.Event()

        def announce():
            announced.set()
            self.progress(f"{name} ...")

        timer = threading.Timer(self.after, announce) if self.progress else None
        if timer:
            timer.daemon = True
            timer.start()
        start = time.perf_counter()
        try:
            return func(*args, **kwargs)
        finally:
            self.times[name] = time.perf_counter() - start
            if timer:
                timer.cancel()
                if announced.is_set():
                    self.progress(f"{name} done in {self.times[name]:.2f} s")


def stderr_progress(prefix="dem-static"):
    """A progress callback printing ``prefix: message`` lines on stderr."""
    def report(message):
        print(f"{prefix}: {message}", file=sys.stderr, flush=True)
    return report


def run_scene(scene, solver=None, vtk=None, npz=None, write=True, progress=None,
              tol=None) -> SceneResult:
    """Validate, mesh, build, solve and post-process a scene; write its outputs.

    Parameters
    ----------
    scene : str, Path or dict
        A TOML file or the same content as a dict.
    solver : {"direct", "amg"}, optional
        Overrides ``[solver] type``.
    vtk, npz : str, optional
        Override ``[outputs]``.
    write : bool
        Write the outputs named by the scene (False: compute only).
    progress : callable(str), optional
        Receives progress lines for stages longer than a second.

    Returns
    -------
    SceneResult
    """
    stages = Stages(progress)
    t_start = time.perf_counter()
    if isinstance(scene, dict):
        data, source = scene, "<dict>"
    else:
        data, source = load_scene(scene), str(scene)
    overrides = dict(solver=solver, vtk=vtk, npz=npz)
    spec = stages.run("validate", validate_scene, data, source, check_outputs=write,
                      overrides=overrides)
    if tol is not None:
        spec.solver["tol"] = tol
    return _run(spec, stages, write, t_start)


def _run(spec: SceneSpec, stages: Stages, write: bool, t_start: float) -> SceneResult:
    from meshing import GeometryError, tessellate

    from .internal_forces import contact_forces
    from .model import build_model
    from .post import particle_stress
    from .problem import Problem
    from .solvers import solve

    try:
        tess = stages.run("mesh", tessellate, spec.scene, spec.size, chord_tol=spec.chord_tol)
    except GeometryError as err:
        raise SceneError(f"meshing: {err}") from None
    model = stages.run("model", build_model, tess, spec.region_material, spec.mode,
                       spec.thickness, spec.beta, spec.hoop)
    problem = Problem(model)
    problem.tessellation = tess            # for export.write_vtk
    stages.run("loads", _apply, problem, spec)
    sol = stages.run("solve", solve, problem, solver=spec.solver["type"],
                     tol=spec.solver["tol"], maxiter=spec.solver["maxiter"])
    stages.times["assemble"] = sol.info["assemble_time"]
    stages.times["solve"] -= sol.info["assemble_time"]

    def post():
        sigma = particle_stress(problem, sol)
        eps_v = contact_forces(problem, sol.vector).eps_v
        return sigma, eps_v, _section_results(problem, sol, tess, spec)
    sigma, eps_v, sections = stages.run("post", post)
    comps = (("srr", "szz", "srz", "stt") if spec.mode == "axisymmetric"
             else ("sxx", "syy", "sxy"))
    summary = dict(
        scene=spec.title, source=spec.source, mode=spec.mode, particles=tess.n_cells,
        links=tess.n_links, free_faces=tess.n_faces, dofs=3 * tess.n_cells,
        regions={name: int(np.sum(tess.region == k))
                 for k, name in enumerate(tess.region_names)},
        solver=spec.solver["type"], residual=sol.info.get("relative_residual"),
        iterations=sol.info.get("iterations"),
        max_displacement=float(np.hypot(*sol.u.T).max()),
        max_rotation=float(np.abs(sol.theta).max()),
        sections=sections, outputs={}, times={})
    result = SceneResult(
        seeds=tess.seeds, region=tess.region, region_names=tuple(tess.region_names),
        u=sol.u, theta=sol.theta, stress=sigma, stress_components=comps, volume=model.V,
        area=model.A, eps_v=eps_v, cell_offsets=tess.cell_offsets,
        cell_vertices=tess.cell_vertices, summary=summary, problem=problem, solution=sol,
        tessellation=tess, spec=spec)
    if write:
        stages.run("write", _write_outputs, result, spec)
    summary["times"] = {k: stages.times[k] for k in ("validate", "mesh", "model", "loads",
                                                     "assemble", "solve", "post", "write")
                        if k in stages.times}
    summary["times"]["total"] = time.perf_counter() - t_start
    return result


def _select(problem, sel) -> np.ndarray:
    m = problem.model
    cand = np.arange(m.n_particles)
    if "region" in sel:
        cand = np.flatnonzero(m.region == m.region_names.index(sel["region"]))
    if "tag" in sel:
        cand = np.unique(m.face_cell[problem.faces(sel["tag"])])
    if "near" in sel:
        d = np.hypot(*(m.x[cand] - sel["near"]).T)
        cand = cand[[int(np.argmin(d))]]
    return cand


def _apply(problem, spec: SceneSpec) -> None:
    """Boundary conditions, loads and point constraints of the scene onto ``problem``."""
    for bc in spec.bcs:
        if bc["type"] == "prescribe":
            u0, G = bc["u"], bc["gradient"]
            problem.prescribe(bc["tag"], u0 if G is None else (lambda x, u0=u0, G=G:
                                                               u0 + x @ G.T))
        elif bc["type"] == "roller":
            problem.roller(bc["tag"], bc["value"])
        elif bc["type"] == "traction":
            problem.traction(bc["tag"], bc["t"])
        else:
            problem.pressure(bc["tag"], bc["p"])
    for b in spec.body_forces:
        problem.body_force(b["region"], b["b"])
    for c in spec.constraints:
        p = _select(problem, c["select"])
        if c["gradient"] is not None:
            G = c["gradient"]
            U = problem.model.x[p] @ G.T
            vals = dict(ux=U[:, 0], uy=U[:, 1], theta=0.5 * (G[1, 0] - G[0, 1]))
            for d in c["dofs"]:
                problem.fix(p, d, vals[d])
        else:
            for d, v in c["values"].items():
                problem.fix(p, d, v)
    for f in spec.point_forces:
        problem.point_force(_select(problem, f["select"]), f["F"], f["torque"])


def _section_results(problem, sol, tess, spec) -> dict:
    from .post import section_resultants

    out = {}
    m = problem.model
    for s in spec.sections:
        if "polyline" in s:
            res = section_resultants(problem, sol, s["polyline"], s["point"], normal=s["normal"])
        else:
            links = tess.links_with_tag(s["interface"])
            side = m.region[m.link_i[links]] == m.region_names.index(s["side"])
            normal = s["normal"]
            if normal is None:        # mean direction from the chosen side into the other
                n = m.n[links] * np.where(side, 1.0, -1.0)[:, None]
                normal = n.sum(0) if len(links) else np.array([1.0, 0.0])
            res = section_resultants(problem, sol, links, s["point"], side=side, normal=normal)
        if len(res.links) == 0:
            raise SceneError(f"sections: {s['name']!r} crosses no link")
        item = dict(N=res.N, Q=res.Q, M=res.moment, force=res.force.tolist(),
                    normal=res.normal.tolist(), links=int(len(res.links)))
        if spec.mode == "axisymmetric":           # per radian -> per unit length at r(point)
            r = float(s["point"][0])
            if r > 0:
                item["per_length"] = dict(r=r, N=res.N / r, Q=res.Q / r, M=res.moment / r)
        out[s["name"]] = item
    return out


def _write_outputs(result: SceneResult, spec: SceneSpec) -> None:
    """Every output file of the scene, all or nothing (one :func:`atomic_write_many`)."""
    from .export import atomic_write_many, vtk_writers
    out = spec.outputs
    written, writers = {}, {}
    if out.get("vtk"):
        files, w = vtk_writers(out["vtk"], result.problem, result.solution, links=out["links"],
                               revolve=out["revolve"], tessellation=result.tessellation)
        written["vtk"] = [str(p) for p in files.values()]
        writers.update(w)
    if out.get("npz"):
        written["npz"] = [out["npz"]]
        result.summary["outputs"] = written
        writers[Path(out["npz"])] = npz_writer(result)
    atomic_write_many(writers)
    result.summary["outputs"] = written


def npz_writer(result: SceneResult):
    """writer(tmp) of the result's arrays and its summary (a JSON string) as a ``.npz``."""
    arrays = {k: np.asarray(getattr(result, k)) for k in SceneResult.NPZ_FIELDS}
    arrays["region_names"] = np.array(result.region_names, dtype=str)
    arrays["stress_components"] = np.array(result.stress_components, dtype=str)
    summary = json.dumps(result.summary, default=float)

    def write(tmp):
        with open(tmp, "wb") as fh:
            np.savez_compressed(fh, summary=np.array(summary), **arrays)
    return write


def write_npz(path, result: SceneResult) -> None:
    """The result's arrays and summary in a compressed ``.npz``, written atomically (a
    temporary file in the same directory, then ``os.replace``)."""
    from .export import atomic_write
    atomic_write(path, npz_writer(result))



def format_summary(summary: dict) -> str:
    """The summary as the lines ``dem-static run`` prints."""
    s = summary
    axi = s["mode"] == "axisymmetric"
    regions = ", ".join(f"{k} {v}" for k, v in s["regions"].items())
    lines = [f"scene {s['scene']} ({s['mode']}) from {s['source']}",
             f"  particles {s['particles']} ({regions}), links {s['links']}, free faces "
             f"{s['free_faces']}, DOFs {s['dofs']}",
             f"  solver {s['solver']}: relative residual {s['residual']:.2e}, iterations "
             f"{s['iterations']}",
             f"  max |u| {s['max_displacement']:.6e} m, max |theta| {s['max_rotation']:.6e} rad"]
    unit = " per radian" if axi else ""
    for name, r in s["sections"].items():
        lines.append(f"  section {name} ({r['links']} links, forces on the chosen side{unit}): "
                     f"N = {r['N']:.6g} N, Q = {r['Q']:.6g} N, M = {r['M']:.6g} N m")
        if "per_length" in r:
            p = r["per_length"]
            lines.append(f"    per unit length at r = {p['r']:g} m: N = {p['N']:.6g} N/m, "
                         f"Q = {p['Q']:.6g} N/m, M = {p['M']:.6g} N m/m")
    t = s["times"]
    lines.append("  times (s): " + ", ".join(f"{k} {v:.2f}" for k, v in t.items()))
    for key, files in s.get("outputs", {}).items():
        lines.append(f"  wrote {key}: " + ", ".join(files))
    return "\n".join(lines)

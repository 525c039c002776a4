"""Parsers of the scene's materials, size fields, seedings and regions (docs/scene-reference.md)."""

from __future__ import annotations

import math

from meshing import (Arc, Conforming, Ellipse, GeometryError, Lattice, Layered, Polyline,
                     RandomSeeding, Refinement, Region, Segment, SizeField, Spline, polygon,
                     rectangle)

from ..errors import SceneError
from ..materials import Material
from ..limits import CAPS
from .validate import boolean, count, err, join, keys, number, points, string, tables, vector


def parse_materials(table) -> dict:
    if not isinstance(table, dict) or not table:
        raise err("materials", table, "must be a table of named materials, e.g. "
                                       "[materials.steel] E = 210e9, nu = 0.3")
    out = {}
    for name, m in table.items():
        path = f"materials.{name}"
        keys(m, path, required=("E", "nu"), optional=("density",))
        E = number(m["E"], f"{path}.E", lo=0, lo_open=True)
        nu = number(m["nu"], f"{path}.nu", lo=-1, hi=0.5, lo_open=True, hi_open=True)
        rho = number(m.get("density", 0.0), f"{path}.density", lo=0)
        out[name] = Material(E, nu, rho)
    return out

def parse_size_field(table, path):
    if isinstance(table, (int, float)) and not isinstance(table, bool):
        return SizeField(number(table, path, lo=0, lo_open=True))
    keys(table, path, required=("h_far",), optional=("refinements",))
    h_far = number(table["h_far"], f"{path}.h_far", lo=0, lo_open=True)
    refs = []
    for k, r in enumerate(tables(table.get("refinements", []), f"{path}.refinements",
                                 "refinements")):
        rp = f"{path}.refinements[{k}]"
        if isinstance(r, dict) and "edge" in r:
            keys(r, rp, required=("edge", "h"), optional=("rate",))
            refs.append(EdgeRefinement(string(r["edge"], f"{rp}.edge"),
                                       number(r["h"], f"{rp}.h", lo=0, lo_open=True),
                                       number(r.get("rate", 0.2), f"{rp}.rate", lo=0), rp))
            continue
        keys(r, rp, required=("a", "h"), optional=("b", "rate"))
        b = vector(r["b"], f"{rp}.b") if "b" in r else None
        refs.append(Refinement(tuple(vector(r["a"], f"{rp}.a")),
                               number(r["h"], f"{rp}.h", lo=0, lo_open=True),
                               number(r.get("rate", 0.2), f"{rp}.rate", lo=0),
                               None if b is None else tuple(b)))
    return SizeField(h_far, tuple(refs))

class EdgeRefinement:
    """A refinement around every edge tagged ``tag`` (segments and arcs), resolved into
    exact-curve refinements by :func:`resolve_edge_refinements` once the geometry exists."""

    def __init__(self, tag, h, rate, path):
        self.tag, self.h, self.rate, self.path = tag, h, rate, path

    def curves(self, scene):
        found = [se.curve for se in scene.edges if se.tag == self.tag]
        if not found:
            known = ", ".join(dict.fromkeys(se.tag for se in scene.edges))
            raise SceneError(f"{self.path}.edge = {self.tag!r}: unknown edge tag; known: {known}")
        out = []
        for c in found:
            if isinstance(c, Arc):
                out.append(Refinement(None, self.h, self.rate, arc=(
                    c.center[0], c.center[1], c.radius, c.start_angle, c.end_angle)))
            elif not isinstance(c, Segment):    # polyline, ellipse, spline
                out.append(Refinement(None, self.h, self.rate, curve=c))
            else:
                out.append(Refinement(tuple(c.start), self.h, self.rate, tuple(c.end)))
        return out

def resolve_edge_refinements(field, scene):
    """``field`` with its edge refinements replaced by refinements on the exact curves."""
    if not isinstance(field, SizeField) or \
            not any(isinstance(r, EdgeRefinement) for r in field.refinements):
        return field
    refs = []
    for r in field.refinements:
        refs.extend(r.curves(scene) if isinstance(r, EdgeRefinement) else [r])
    return SizeField(field.h_far, tuple(refs))

def resolve_scene_refinements(scene, size):
    """Resolve the edge refinements of the scene's size field and of every seeding's own
    size field (in place for the regions); returns the resolved scene size field."""
    import dataclasses
    for region in scene.regions:
        h = getattr(region.seeding, "h", None)
        if isinstance(h, SizeField):
            region.seeding = dataclasses.replace(region.seeding,
                                                 h=resolve_edge_refinements(h, scene))
    return resolve_edge_refinements(size, scene)

SEEDING_KEYS = {"lattice": ("kind", "h", "fit", "margin"),
                "random": ("h", "lloyd", "seed", "jitter", "margin"),
                "layered": ("layers", "h", "sides"),
                "conforming": ("h", "interior", "lloyd", "seed", "clear")}

def parse_seeding(table, path, has_size):
    if not isinstance(table, dict):
        raise err(path, table, "must be a table, e.g. {type = \"lattice\", h = 0.1}")
    kind = string(table.get("type"), f"{path}.type", tuple(SEEDING_KEYS)) \
        if "type" in table else None
    if kind is None:
        raise SceneError(f"{path}.type: missing (one of {', '.join(SEEDING_KEYS)})")
    keys(table, path, optional=("type",) + SEEDING_KEYS[kind])
    h = None
    if "h" in table:
        h = (parse_size_field(table["h"], f"{path}.h") if isinstance(table["h"], dict)
             else number(table["h"], f"{path}.h", lo=0, lo_open=True))
    elif not has_size:
        raise SceneError(f"{path}.h: missing (no [size_field] gives a default spacing)")
    if kind == "lattice":
        if isinstance(h, dict) or (h is not None and not isinstance(h, float)):
            raise err(f"{path}.h", table["h"], "a lattice needs a number")
        return Lattice(string(table.get("kind", "square"), f"{path}.kind", ("square", "hex")),
                       h=h, fit=boolean(table.get("fit", True), f"{path}.fit"),
                       margin=number(table.get("margin", 0.3), f"{path}.margin", lo=0))
    if kind == "random":
        return RandomSeeding(
            h=h, lloyd=number(table.get("lloyd", 10), f"{path}.lloyd", lo=0,
                              hi=CAPS["lloyd"], integer=True),
            seed=number(table.get("seed", 0), f"{path}.seed", lo=0, hi=CAPS["seed"],
                        integer=True),
            jitter=number(table.get("jitter", 0.35), f"{path}.jitter", lo=0, hi=0.5,
                           hi_open=True),
            margin=number(table.get("margin", 0.3), f"{path}.margin", lo=0))
    if kind == "conforming":
        return Conforming(
            h=h, interior=string(table.get("interior", "random"), f"{path}.interior",
                                 ("random", "hex")),
            lloyd=number(table.get("lloyd", 10), f"{path}.lloyd", lo=0, integer=True),
            seed=number(table.get("seed", 0), f"{path}.seed", lo=0, integer=True),
            clear=number(table.get("clear", 0.9), f"{path}.clear", lo=0.5, hi=2.0,
                         lo_open=True))
    if "layers" not in table:
        raise SceneError(f"{path}.layers: missing")
    layers = number(table["layers"], f"{path}.layers", lo=1, hi=CAPS["layers"], integer=True)
    sides = table.get("sides", [1, 3])
    if not isinstance(sides, list) or len(sides) != 2 or \
            sorted(number(s, f"{path}.sides", lo=0, hi=3, integer=True) for s in sides) \
            not in ([0, 2], [1, 3]):
        raise err(f"{path}.sides", sides, "must be two opposite edge indices, [0, 2] or [1, 3]")
    return Layered(layers, h=h, sides=(int(sides[0]), int(sides[1])))

EDGE_KEYS = {"segment": (("start", "end"), ()),
             "arc": (("center", "radius", "start_deg", "end_deg"), ()),
             "polyline": (("points",), ()),
             "ellipse": (("center", "a", "b"), ("rotation_deg", "start_deg", "end_deg")),
             "spline": (("points",), ())}

def parse_edge(e, path):
    if not isinstance(e, dict):
        raise err(path, e, "must be a table {type = \"segment\" | \"arc\" | \"polyline\" | "
                           "\"ellipse\" | \"spline\", ...}")
    kind = string(e.get("type"), f"{path}.type", tuple(EDGE_KEYS)) if "type" in e else None
    if kind is None:
        raise SceneError(f"{path}.type: missing ({', '.join(EDGE_KEYS)})")
    req, opt = EDGE_KEYS[kind]
    keys(e, path, required=("type",) + req, optional=opt + ("tag",))
    tag = parse_tag(e.get("tag"), f"{path}.tag")
    if kind == "segment":
        return Segment(tuple(vector(e["start"], f"{path}.start")),
                       tuple(vector(e["end"], f"{path}.end")), tag)
    if kind in ("polyline", "spline"):
        pts = points(e["points"], f"{path}.points", 2 if kind == "polyline" else 3)
        try:
            return (Polyline if kind == "polyline" else Spline)(pts, tag)
        except GeometryError as error:
            raise SceneError(f"{path}.points: {error}") from None
    if kind == "ellipse":
        a0 = number(e.get("start_deg", 0.0), f"{path}.start_deg")
        a1 = number(e.get("end_deg", 360.0), f"{path}.end_deg")
        if not 0 < abs(a1 - a0) <= 360:
            raise err(f"{path}.end_deg", e.get("end_deg", 360.0),
                      f"the ellipse from start_deg = {a0:g} must sweep a non-zero angle of at "
                      f"most 360")
        return Ellipse(tuple(vector(e["center"], f"{path}.center")),
                       number(e["a"], f"{path}.a", lo=0, lo_open=True),
                       number(e["b"], f"{path}.b", lo=0, lo_open=True),
                       math.radians(number(e.get("rotation_deg", 0.0), f"{path}.rotation_deg")),
                       math.radians(a0), math.radians(a1), tag)
    a0 = number(e["start_deg"], f"{path}.start_deg")
    a1 = number(e["end_deg"], f"{path}.end_deg")
    if not 0 < abs(a1 - a0) <= 360:
        raise err(f"{path}.end_deg", e["end_deg"], f"the arc from start_deg = {a0:g} must "
                                                    f"sweep a non-zero angle of at most 360")
    return Arc(tuple(vector(e["center"], f"{path}.center")),
               number(e["radius"], f"{path}.radius", lo=0, lo_open=True),
               math.radians(a0), math.radians(a1), tag)

def parse_loop(value, path):
    """A closed loop of edges: an array of edge tables, or a table {polygon = [[x, y], ...],
    tags = ...} (holes)."""
    if isinstance(value, dict):
        keys(value, path, required=("polygon", "tags"))
        pts = points(value["polygon"], f"{path}.polygon", 3)
        return polygon(pts, parse_tags(value["tags"], f"{path}.tags", len(pts)))
    if not isinstance(value, list) or not value:
        raise err(path, value, "must be an array of edges [{type = ...}, ...] or a table "
                               "{polygon = [[x, y], ...], tags = ...}")
    count(value, path, "boundary_edges")
    return [parse_edge(e, join(path, j)) for j, e in enumerate(value)]

def parse_holes(value, path):
    if not isinstance(value, list):
        raise err(path, value, "must be an array of closed loops, e.g. [[{type = \"arc\", "
                               "center = [0, 0], radius = 1, start_deg = 0, end_deg = 360, "
                               "tag = \"hole\"}]]")
    count(value, path, "regions")
    return [parse_loop(h, join(path, j)) for j, h in enumerate(value)]

def parse_tag(value, path):
    if value is None or value == "":
        return None
    if not isinstance(value, str) or "|" in value:
        raise err(path, value, "must be a string without '|' (\"\" or omitted: an "
                                "interface edge shared with another region)")
    return value

def parse_regions(items, materials, size, from_file=None):
    """The regions and their materials; ``from_file`` the shapes of ``geometry = FILE``
    ({name: (edges, holes)}, :func:`~dem_static.scene.geometry_file.read_geometry`): the
    entries then give only name, material and seeding."""
    if not isinstance(items, list) or not items:
        raise err("regions", items, "must be a non-empty array of tables [[regions]]")
    count(items, "regions", "regions")
    if from_file is not None:
        return _file_regions(items, materials, size, from_file)
    regions, region_material = [], {}
    shapes = ("rectangle", "polygon", "boundary")
    for k, r in enumerate(items):
        path = f"regions[{k}]"
        keys(r, path, required=("name", "material", "seeding"),
             optional=shapes + ("tags", "holes"))
        name = string(r["name"], f"{path}.name")
        if "|" in name:
            raise err(f"{path}.name", name, "must not contain '|'")
        material = region_entry(r, path, name, materials, region_material)
        given = [s for s in shapes if s in r]
        if len(given) != 1:
            raise SceneError(f"{path}: give exactly one of {', '.join(shapes)}"
                             + (f" (got {', '.join(given)})" if given else ""))
        shape = given[0]
        if "tags" in r and shape == "boundary":
            raise SceneError(f"{path}.tags: unknown key with boundary (tag each edge instead)")
        if shape == "rectangle":
            x0, y0, x1, y1 = vector(r["rectangle"], f"{path}.rectangle", 4)
            if not (x1 > x0 and y1 > y0):
                raise err(f"{path}.rectangle", r["rectangle"], "must be [x0, y0, x1, y1] "
                                                                "with x1 > x0 and y1 > y0")
            tags = parse_tags(r.get("tags", ["bottom", "right", "top", "left"]), f"{path}.tags", 4)
            edges = rectangle(x0, y0, x1, y1, tags)
        elif shape == "polygon":
            pts = points(r["polygon"], f"{path}.polygon", 3)
            if "tags" not in r:
                raise SceneError(f"{path}.tags: missing (one tag per edge, or one string)")
            edges = polygon(pts, parse_tags(r["tags"], f"{path}.tags", len(pts)))
        else:
            b = r["boundary"]
            if not isinstance(b, list) or not b:
                raise err(f"{path}.boundary", b, "must be a non-empty array of edges (a disc: "
                                                 "one arc of 360 deg)")
            count(b, f"{path}.boundary", "boundary_edges")
            edges = [parse_edge(e, f"{path}.boundary[{j}]") for j, e in enumerate(b)]
        holes = parse_holes(r["holes"], f"{path}.holes") if "holes" in r else []
        seeding = parse_seeding(r["seeding"], f"{path}.seeding", size is not None)
        regions.append(make_region(name, edges, seeding, path, holes))
        region_material[name] = material
    return regions, region_material


def region_entry(r, path, name, materials, region_material):
    """The material of the ``[[regions]]`` entry ``r`` named ``name``, its name checked
    unique among ``region_material`` (shared by scene and geometry-file regions)."""
    if name in region_material:
        raise err(f"{path}.name", name, "duplicate region name")
    mat = string(r["material"], f"{path}.material")
    if mat not in materials:
        raise err(f"{path}.material", mat, f"unknown material; known: {', '.join(materials)}")
    return materials[mat]


def _file_regions(items, materials, size, shapes):
    """Regions whose shapes come from the geometry file: one entry per physical surface."""
    regions, region_material = [], {}
    for k, r in enumerate(items):
        path = f"regions[{k}]"
        keys(r, path, required=("name", "material", "seeding"))
        name = string(r["name"], f"{path}.name")
        if name not in shapes:
            raise err(f"{path}.name", name, f"no physical surface of that name in the "
                                            f"geometry file; it has {', '.join(shapes)}")
        material = region_entry(r, path, name, materials, region_material)
        seeding = parse_seeding(r["seeding"], f"{path}.seeding", size is not None)
        edges, holes = shapes[name]
        regions.append(make_region(name, edges, seeding, path, holes))
        region_material[name] = material
    missing = [n for n in shapes if n not in region_material]
    if missing:
        raise SceneError(f"regions: no [[regions]] entry for the physical surface"
                         f"{'s' if len(missing) > 1 else ''} {', '.join(missing)} of the "
                         f"geometry file (give each its material and seeding)")
    return regions, region_material


def make_region(name, edges, seeding, path, holes=()):
    """The :class:`~meshing.Region`, a geometry error named by the entry's ``path``."""
    try:
        return Region(name, edges, seeding=seeding, holes=list(holes))
    except GeometryError as error:
        raise SceneError(f"{path}: {error}") from None


def parse_tags(value, path, n):
    if isinstance(value, str):
        return [parse_tag(value, path)] * n
    if not isinstance(value, list) or len(value) != n:
        raise err(path, value, f"must be one string or a list of {n} tags")
    return [parse_tag(v, join(path, k)) for k, v in enumerate(value)]

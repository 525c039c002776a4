"""Parsers of the scene's boundary conditions, loads, constraints, sections, solver and
outputs (docs/scene-reference.md); output paths are checked for writability here."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..errors import ConflictError, SceneError
from ..export import vtk_files
from ..limits import CAPS
from ..solvers import AUTO, BACKENDS
from .expressions import coordinate_names, scalar_field, vector_field
from .validate import boolean, err, join, keys, matrix, number, points, string, tables, vector


BC_KEYS = {"prescribe": ("u", "gradient"), "roller": ("value",), "traction": ("t",),
           "pressure": ("p",)}

def known_tag(value, path, spec):
    tag = string(value, path)
    if tag not in spec.tags:
        hint = " (an interface: boundary conditions act on outer edges)" \
            if tag in getattr(spec, "interfaces", ()) else ""
        raise err(path, tag, f"unknown tag{hint}; known: {', '.join(spec.tags)}")
    return tag

def known_region(value, path, spec):
    name = string(value, path)
    if name not in spec.region_names:
        raise err(path, name, f"unknown region; known: {', '.join(spec.region_names)}")
    return name

def parse_bcs(items, spec):
    out, kinematic, loaded = [], {}, {}
    for k, bc in enumerate(tables(items, "bcs")):
        path = f"bcs[{k}]"
        if not isinstance(bc, dict):
            raise err(path, bc, "must be a table")
        if "type" not in bc:
            raise SceneError(f"{path}.type: missing (one of {', '.join(BC_KEYS)})")
        kind = string(bc["type"], f"{path}.type", tuple(BC_KEYS))
        keys(bc, path, required=("tag", "type"), optional=BC_KEYS[kind])
        item = dict(type=kind, tag=known_tag(bc["tag"], f"{path}.tag", spec))
        if kind in ("prescribe", "roller"):
            if item["tag"] in kinematic:
                raise err(f"{path}.tag", item["tag"], f"already has a wall "
                                                       f"({kinematic[item['tag']]})")
            if item["tag"] in loaded:
                wall = "prescribed" if kind == "prescribe" else kind
                raise ConflictError(f"{path}.tag = {item['tag']!r}: a {wall} wall on an edge "
                                    f"loaded by {loaded[item['tag']]}: a wall takes the load "
                                    f"itself; remove one of them")
            kinematic[item["tag"]] = f"bcs[{k}], {kind}"
        else:
            if item["tag"] in kinematic:
                raise ConflictError(f"{path}.tag = {item['tag']!r}: a {kind} on an edge that "
                                    f"has a wall ({kinematic[item['tag']]}): the wall would "
                                    f"take the load itself; remove one of them")
            if item["tag"] in loaded:
                raise ConflictError(f"{path}.tag = {item['tag']!r}: a {kind} on an edge "
                                    f"already loaded by {loaded[item['tag']]}: give their sum "
                                    f"as one condition")
            loaded[item["tag"]] = f"bcs[{k}], {kind}"
        if kind == "prescribe":
            item["u"] = vector(bc.get("u", [0.0, 0.0]), f"{path}.u")
            item["gradient"] = (matrix(bc["gradient"], f"{path}.gradient")
                                if "gradient" in bc else None)
        elif kind == "roller":
            item["value"] = number(bc.get("value", 0.0), f"{path}.value")
        elif kind == "traction":
            if "t" not in bc:
                raise SceneError(f"{path}.t: missing (traction vector [tx, ty], Pa)")
            item["t"] = traction_value(bc["t"], f"{path}.t", spec)
        else:
            if "p" not in bc:
                raise SceneError(f"{path}.p: missing (pressure, Pa, or \"balance\")")
            item["p"] = ("balance" if bc["p"] == "balance" else
                         number(bc["p"], f"{path}.p") if not isinstance(bc["p"], str) else
                         scalar_field(bc["p"], f"{path}.p", coordinate_names(spec.mode)))
        out.append(item)
    return out

def traction_value(value, path, spec):
    """[tx, ty]: numbers (a constant vector) or expressions of the coordinates (a field)."""
    if isinstance(value, list) and len(value) == 2 and any(isinstance(v, str) for v in value):
        for k, v in enumerate(value):
            if not isinstance(v, str):
                number(v, f"{path}[{k}]")
        return vector_field(value, path, coordinate_names(spec.mode))
    return vector(value, path)

def parse_body_forces(items, spec):
    out = []
    for k, b in enumerate(tables(items, "body_forces")):
        path = f"body_forces[{k}]"
        keys(b, path, required=("region",), optional=("b", "gravity", "moment"))
        region = known_region(b["region"], f"{path}.region", spec)
        if ("b" in b) == ("gravity" in b):
            raise SceneError(f"{path}: give exactly one of b (N/m^3) or gravity (m/s^2)")
        if "b" in b:
            vec = vector(b["b"], f"{path}.b")
        else:
            g = vector(b["gravity"], f"{path}.gravity")
            rho = spec.region_material[region].density
            if rho == 0:
                raise err(f"{path}.gravity", b["gravity"], f"region {region!r} has a material "
                                                            f"of density 0")
            vec = rho * g
        out.append(dict(region=region, b=vec,
                        moment=boolean(b.get("moment", True), f"{path}.moment")))
    return out

SELECTORS = ("near", "tag", "region")

def parse_selector(c, path, spec):
    given = [s for s in SELECTORS if s in c]
    if not given or (len(given) > 1 and sorted(given) != ["near", "region"]):
        raise SceneError(f"{path}: select the particles with one of near = [x, y], tag = "
                         f"\"...\" or region = \"...\" (near may be combined with region)")
    sel = {}
    if "near" in c:
        sel["near"] = vector(c["near"], f"{path}.near")
    if "tag" in c:
        sel["tag"] = known_tag(c["tag"], f"{path}.tag", spec)
    if "region" in c:
        sel["region"] = known_region(c["region"], f"{path}.region", spec)
    return sel

def parse_constraints(items, spec):
    out = []
    for k, c in enumerate(tables(items, "constraints")):
        path = f"constraints[{k}]"
        keys(c, path, optional=SELECTORS + ("ux", "uy", "theta", "gradient", "dofs"))
        sel = parse_selector(c, path, spec)
        if "near" in sel:
            inside_body(sel, f"{path}.near", spec, "a point constraint")
        values = {d: number(c[d], f"{path}.{d}") for d in ("ux", "uy", "theta") if d in c}
        gradient = matrix(c["gradient"], f"{path}.gradient") if "gradient" in c else None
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
            raise err(f"{path}.dofs", dofs, "must be a non-empty list of ux, uy, theta")
        for j, d in enumerate(dofs):
            string(d, f"{path}.dofs[{j}]", ("ux", "uy", "theta"))
        item = dict(select=sel, values=values, gradient=gradient, dofs=dofs)
        if "tag" in sel:
            wall_conflict(item, path, spec)
        out.append(item)
    return out


def wall_conflict(c, path, spec) -> None:
    """Refuse a point constraint on the particles of a walled edge that holds the same
    displacement components: conflicting (another value) or redundant (the same value)."""
    tag = c["select"]["tag"]
    walls = [(k, bc) for k, bc in enumerate(spec.bcs) if bc["tag"] == tag and
             bc["type"] in ("prescribe", "roller")]
    if not walls:
        return
    k, bc = walls[0]
    dofs = [d for d in (c["dofs"] if c["gradient"] is not None else c["values"])
            if d in ("ux", "uy")]
    if not dofs:
        return                      # a rotation constraint: walls do not hold theta
    if bc["type"] == "roller":
        normal = edge_normal(spec, tag)
        if normal is None:
            return
        axis = int(np.argmax(np.abs(normal)))
        d = ("ux", "uy")[axis]
        if d not in dofs:
            return                  # the tangential component: free on a roller
        if c["gradient"] is None:
            same = np.isclose(c["values"][d], bc["value"] * normal[axis], rtol=1e-9,
                              atol=1e-300)
            held = f"{d} = {bc['value'] * normal[axis] + 0.0:g}"
            given = f"{d} = {c['values'][d]:g}"
        else:
            same, held, given = False, f"{d} = {bc['value'] * normal[axis] + 0.0:g}", "a gradient"
    else:
        def wall(x):
            return bc["u"] + (0 if bc["gradient"] is None else bc["gradient"] @ x)
        if c["gradient"] is None:
            u = wall(np.zeros(2))
            same = bc["gradient"] is None and all(
                np.isclose(c["values"][d], u[("ux", "uy").index(d)], rtol=1e-9, atol=1e-300)
                for d in dofs)
            given = ", ".join(f"{d} = {c['values'][d]:g}" for d in dofs)
        else:
            same = bool(np.allclose(bc["u"], 0) and bc["gradient"] is not None and
                        np.allclose(bc["gradient"], c["gradient"], rtol=1e-9, atol=0))
            given = "u = G x"
        held = ("u = " + str(list(map(float, bc["u"])))) if bc["gradient"] is None \
            else "u = u0 + G x"
    what = "is redundant with" if same else "conflicts with"
    raise ConflictError(f"{path}: the constraint ({given}) on the particles of edge {tag!r} "
                        f"{what} bcs[{k}] ({bc['type']}, {held}); remove one of them")


def edge_normal(spec, tag):
    """The common outward unit normal of the straight pieces of edge ``tag``, or None when
    they do not share one (a curved or bent edge)."""
    scene = spec.scene
    for ri in range(len(scene.regions)):
        rp = scene.region_polygon(ri)
        pieces = np.array([scene.edges[e].tag == tag for e in rp.piece_edge])
        if pieces.any():
            t = (rp.piece_end - rp.piece_start)[pieces]
            n = np.stack([t[:, 1], -t[:, 0]], 1) / np.hypot(*t.T)[:, None]
            return n[0] if np.allclose(n, n[0], atol=1e-9) else None
    return None

def point_force_tables(items):
    """(path, table) of every ``point_forces`` entry, its keys checked and ``near`` present
    (shared by the 2D and the 3D scenes)."""
    for k, c in enumerate(tables(items, "point_forces")):
        path = f"point_forces[{k}]"
        keys(c, path, optional=("near", "region", "F", "torque"))
        if "near" not in c:
            raise SceneError(f"{path}.near: missing (the force acts on the particle nearest "
                             f"to this point)")
        yield path, c

def parse_point_forces(items, spec):
    out = []
    for path, c in point_force_tables(items):
        sel = parse_selector(c, path, spec)
        inside_body(sel, f"{path}.near", spec)
        F = vector(c.get("F", [0.0, 0.0]), f"{path}.F")
        out.append(dict(select=sel, F=F, torque=number(c.get("torque", 0.0),
                                                        f"{path}.torque")))
    return out

def inside_body(sel, path, spec, what="a point force") -> None:
    """Refuse a point outside the body (or outside the selected region), naming the point and
    its distance to the body: the load would silently go to the nearest particle."""
    import shapely
    scene = spec.scene
    names = spec.region_names
    ks = [names.index(sel["region"])] if "region" in sel else range(len(names))
    polys = [scene.region_polygon(k).polygon for k in ks]
    x, y = map(float, sel["near"])
    point = shapely.Point(x, y)
    dist = min(float(poly.distance(point)) for poly in polys)
    if dist > 1e-6 * scene.size:
        where = f"region {sel['region']!r}" if "region" in sel else "the body"
        raise SceneError(f"{path} = [{x:g}, {y:g}]: outside {where} (nearest boundary point "
                         f"at distance {dist:.6g}); {what} must act inside the body")


def parse_sections(items, spec):
    out, names = [], set()
    for k, s in enumerate(tables(items, "sections")):
        path = f"sections[{k}]"
        keys(s, path, required=("point",),
              optional=("name", "polyline", "interface", "side", "normal"))
        name = string(s.get("name", f"section{k}"), f"{path}.name")
        if name in names:
            raise err(f"{path}.name", name, "duplicate section name")
        names.add(name)
        item = dict(name=name, point=vector(s["point"], f"{path}.point"),
                    normal=vector(s["normal"], f"{path}.normal") if "normal" in s else None)
        if item["normal"] is not None and np.hypot(*item["normal"]) == 0:
            raise err(f"{path}.normal", s["normal"], "must be a non-zero vector")
        if ("polyline" in s) == ("interface" in s):
            raise SceneError(f"{path}: give exactly one of polyline = [[x, y], ...] or "
                             f"interface = \"A|B\"")
        if "polyline" in s:
            if "side" in s:
                raise SceneError(f"{path}.side: unknown key with polyline (the chosen side "
                                 f"is the polyline's left)")
            item["polyline"] = points(s["polyline"], f"{path}.polyline")
        else:
            tag = string(s["interface"], f"{path}.interface")
            if tag not in spec.interfaces:
                raise err(f"{path}.interface", tag, "unknown interface; known: "
                           + (", ".join(spec.interfaces) or "none (one region)"))
            if "side" not in s:
                raise SceneError(f"{path}.side: missing (the region whose forces are summed)")
            side = string(s["side"], f"{path}.side", tuple(tag.split("|")))
            item.update(interface=tag, side=side)
        out.append(item)
    return out

TOL_MAX = 1e-2     # the loosest solver tolerance accepted (tol = 1 stops AMG at once)


def solver_tol(value, path="solver.tol") -> float:
    """A solver tolerance: a finite number in (0, :data:`TOL_MAX`] (a relative residual:
    at tol = 1 AMG stops after one iteration, rotations 15 % off)."""
    return number(value, path, lo=0, hi=TOL_MAX, lo_open=True)


def parse_solver(table, overrides):
    keys(table, "solver", optional=("type", "tol", "maxiter", "near_mechanism"))
    kind = string(table.get("type", "auto"), "solver.type", (AUTO,) + BACKENDS)
    tol = table.get("tol")          # None: the solver's own default (amg 1e-10, relax 1e-8)
    if tol is not None:
        tol = solver_tol(tol)
    maxiter = table.get("maxiter")
    if maxiter is not None:
        maxiter = number(maxiter, "solver.maxiter", lo=1, hi=CAPS["maxiter"], integer=True)
    if overrides.get("solver"):
        kind = string(overrides["solver"], "--solver", (AUTO,) + BACKENDS)
    near = string(table.get("near_mechanism", "refuse"), "solver.near_mechanism",
                  ("refuse", "warn", "ignore"))
    return dict(type=kind, tol=tol, maxiter=maxiter, near_mechanism=near)


def parse_outputs(table, spec, overrides):
    keys(table, "outputs", optional=("vtk", "npz", "links", "revolve", "probes"))
    out = dict(vtk=None, npz=None, links=True, revolve=None, origin={}, probes=None)
    if "probes" in table:
        out["probes"] = parse_probes(table["probes"], spec)
    for key in ("vtk", "npz"):
        given = overrides.get(key)
        origin = f"--{key}" if given is not None else f"outputs.{key}"
        value = given if given is not None else table.get(key)
        if value == "":
            raise err(origin, value, f"an empty path: give a file name ending in "
                                     f"{' or '.join(('.vtu', '.vtp') if key == 'vtk' else ('.npz',))}")
        if value is not None:
            value = string(value, origin)
            suffixes = (".vtu", ".vtp") if key == "vtk" else (".npz",)
            if Path(value).suffix not in suffixes:
                raise err(origin, value, f"must end in {' or '.join(suffixes)}")
            out[key], out["origin"][key] = value, origin
    out["links"] = boolean(table.get("links", True), "outputs.links")
    if "revolve" in table:
        if spec.mode != "axisymmetric":
            raise err("outputs.revolve", table["revolve"], "only for axisymmetric scenes")
        out["revolve"] = number(table["revolve"], "outputs.revolve", lo=0, hi=360,
                                 lo_open=True)
    return out

def parse_probes(value, spec) -> np.ndarray:
    """``[outputs] probes = [[x, y], ...]``: points of the body, each checked inside the
    regions (their polygons at the check tolerance); (n, 2)."""
    import shapely
    pts = points(value, "outputs.probes", 1)
    scene = spec.scene
    body = shapely.union_all([scene.region_polygon(k).polygon
                              for k in range(len(scene.regions))])
    inside = shapely.intersects_xy(body.buffer(1e-9 * scene.size), pts[:, 0], pts[:, 1])
    if not inside.all():
        k = int(np.flatnonzero(~inside)[0])
        raise err(f"outputs.probes[{k}]", value[k], "outside the body (a probe must lie in a "
                                                    "region)")
    return pts

def output_files(spec_or_outputs, key) -> list[Path]:
    """Every file an output writes (VTK: particles, links, revolved)."""
    outputs = spec_or_outputs.outputs if hasattr(spec_or_outputs, "outputs") else spec_or_outputs
    if key == "npz":
        return [Path(outputs["npz"])]
    return list(vtk_files(outputs["vtk"], links=outputs["links"],
                          revolve=outputs["revolve"]).values())

def not_an_input(path, what, source) -> None:
    """Refuse an output ``path`` that is the scene file ``source`` itself (the same file, by
    its resolved path or its inode): writing it would replace the scene."""
    if not source or source.startswith("<"):
        return
    out, scene = Path(path), Path(source)
    try:
        same = out.resolve() == scene.resolve() or (out.exists() and scene.exists()
                                                    and os.path.samefile(out, scene))
    except OSError:
        same = False
    if same:
        raise err(what, str(path), f"is the scene file {source!r} itself: writing it would "
                                   f"replace the scene; choose another output name")


def check_writable(path, what="output") -> None:
    """Raise :class:`SceneError` unless ``path`` can be written (tested by creating and
    removing a temporary file next to it, which is what the atomic write will do)."""
    path = Path(path)
    parent = path.parent if str(path.parent) else Path(".")
    if path.is_dir():
        raise err(what, str(path), "is a directory")
    if not parent.is_dir():
        raise err(what, str(path), f"directory {str(parent)!r} does not exist")
    probe = parent / f".{path.name}.{os.getpid()}.probe"
    try:
        with open(probe, "wb"):
            pass
        os.remove(probe)
    except OSError as error:
        raise err(what, str(path), f"cannot write there ({error.strerror})") from None
    if path.exists() and not os.access(path, os.W_OK):
        raise err(what, str(path), "exists and is not writable")

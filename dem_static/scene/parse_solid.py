"""3D scene files (docs/solid-scenes.md): a 2D scene extruded or revolved, or a box.

Three forms, recognised by one top-level key:

- ``extrude = {length = L, layers = n}`` on a plane-strain 2D scene (its regions, seedings,
  size field): prisms along z (tags: the 2D ones plus ``back`` at z = 0 and ``front``);
- ``revolve = {angle = DEG}`` on an axisymmetric 2D scene: a wedge one cell thick about the
  z axis (x = r), tags plus ``wedge-`` and ``wedge+``;
- ``mode = "3d"`` with ``box = {lo = [x, y, z], hi = [..], seeding = {type = "cubic" | "bcc" |
  "random", h = .., lloyd = 10, seed = 0}, region = "solid"}``: tags xmin ... zmax.

Conditions use 3-vectors: ``bcs`` of type ``prescribe`` (u), ``roller`` (value),
``symmetry``, ``traction`` (t), ``pressure`` (p, a number or "balance"); ``body_forces``
(region, b = [..] N/m^3 or gravity = [..] m/s^2 with the material density; moment = bool, default true as in 2D);
u, value, t, p and b may be expressions of x, y, z (strings, :mod:`.expressions`);
``constraints`` (particle = k or near = [x, y, z], and any of ux uy uz tx ty tz);
``point_forces`` (near = [x, y, z] inside the body, region, F = [..] N, torque = [..] N m);
``sections`` (name, point, normal); ``[solver]`` type (auto, direct, pardiso, amg, petsc),
tol, maxiter, near_mechanism; ``[outputs]`` vtk (.vtu), npz, links.
Top-level ``beta``, ``volumetric`` ("consistent" or "seed"), ``particle_stress``
("love_weber" or "recovered", as in 2D), ``title``, ``description``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from meshing.seeding import LLOYD

from ..errors import SceneError
from ..limits import CAPS
from ..recovery import PARTICLE_STRESSES
from .expressions import coordinate_names, is_expression, scalar_field, vector_field
from .parse_conditions import known_region, known_tag, point_force_tables
from .extrapolate import SECTION_ERRORS
from .parse_geometry import parse_materials
from .validate import boolean, err, keys, number, string, tables

SOLID_KEYS = ("extrude", "revolve", "box")
CONDITION_KEYS = ("bcs", "body_forces", "constraints", "sections", "point_forces", "outputs",
                  "solver")
TOP_3D = ("mode", "title", "description", "beta", "volumetric", "particle_stress",
          "section_error", "materials",
          "box", "bcs",
          "body_forces", "constraints", "point_forces", "sections", "solver", "outputs")
BC3 = {"prescribe": ("u",), "roller": ("value",), "symmetry": (), "traction": ("t",),
       "pressure": ("p",)}
DOFS = ("ux", "uy", "uz", "tx", "ty", "tz")
BOX_TAGS = ("xmin", "xmax", "ymin", "ymax", "zmin", "zmax")
SOLVERS_3D = ("auto", "direct", "pardiso", "amg", "petsc")     # relax is 2D only


@dataclass(eq=False)
class SolidSpec:
    """A validated 3D scene (no meshing done)."""

    source: str
    title: str
    kind: str                       # "extrude", "revolve" or "box"
    base: object = None             # the 2D SceneSpec (extrude, revolve)
    params: dict = field(default_factory=dict)
    materials: dict = field(default_factory=dict)
    region_material: dict = field(default_factory=dict)
    beta: float = 1.0
    volumetric: str = "consistent"
    particle_stress: str = "love_weber"   # or "recovered" (dem_static.recovery.seed_stress)
    section_error: str = "extrapolation"  # or "none" (dem_static/scene/extrapolate.py)
    tags: tuple = ()
    region_names: tuple = ()
    bcs: list = field(default_factory=list)
    body_forces: list = field(default_factory=list)
    constraints: list = field(default_factory=list)
    point_forces: list = field(default_factory=list)
    sections: list = field(default_factory=list)
    solver: dict = field(default_factory=dict)
    outputs: dict = field(default_factory=dict)
    solid: bool = True


MIN_ANGLE = 0.01     # degrees: below 1e-4 the wedge's rotations are lost to round-off


def revolve_angle(value, path) -> float:
    """A revolution's opening in degrees, in [:data:`MIN_ANGLE`, 180): thinner wedges leave
    their rotations to round-off (at 1e-5 degrees the solve reports free rigid modes)."""
    a = number(value, path, lo=0, hi=180, lo_open=True, hi_open=True)
    if a < MIN_ANGLE:
        raise err(path, value, f"below {MIN_ANGLE} degrees: a wedge this thin holds its "
                               f"rotations only to round-off; use an angle in [{MIN_ANGLE}, "
                               f"180)")
    return a


def is_solid(data) -> bool:
    """True for a 3D scene (the hook in :func:`dem_static.scene.parse.validate_scene`): a
    top-level ``extrude`` or ``revolve``, or ``mode = "3d"`` with a ``box`` (without one, the
    2D validator's "unknown mode" message stands)."""
    return isinstance(data, dict) and (any(k in data for k in ("extrude", "revolve"))
                                       or (data.get("mode") == "3d" and "box" in data))


def vector3(value, path):
    """A list of 3 numbers, each checked as in 2D (:func:`~dem_static.scene.validate.number`:
    finite, at most 1e100 in magnitude, booleans refused)."""
    if not isinstance(value, (list, tuple, np.ndarray)) or len(value) != 3:
        raise err(path, value, "must be a list of 3 finite numbers")
    return np.array([number(v, f"{path}[{k}]") for k, v in enumerate(value)])


XYZ = coordinate_names("3d")


def field3(value, path):
    """A 3-vector of numbers, or with any component an expression of x, y, z (the 2D
    whitelist, :mod:`.expressions`): a function of the points (n, 3) -> (n, 3)."""
    if isinstance(value, list) and len(value) == 3 and any(is_expression(v) for v in value):
        for k, v in enumerate(value):
            if not is_expression(v):
                number(v, f"{path}[{k}]")
        return vector_field(value, path, XYZ)
    return vector3(value, path)


def scalar3(value, path):
    """A number, or an expression of x, y, z."""
    return scalar_field(value, path, XYZ) if is_expression(value) else number(value, path)


def validate_solid(data: dict, source: str = "<dict>", overrides: dict | None = None,
                   validate_scene=None, check_outputs: bool = False) -> SolidSpec:
    """Validate a 3D scene completely (geometry checked, no meshing); ``validate_scene`` is
    the 2D validator for the section (passed by the hook in :mod:`.parse`, which imports
    this module); output paths are checked for writability when ``check_outputs``."""
    overrides = overrides or {}
    present = [k for k in SOLID_KEYS if k in data]
    if data.get("mode") == "3d":
        keys(data, "", required=("mode", "materials", "box"), optional=TOP_3D)
        spec = _box(data, source)
    else:
        if len(present) != 1:
            raise SceneError(f"a 3D scene needs exactly one of extrude, revolve (got "
                             f"{', '.join(present)})")
        kind = present[0]
        need = "plane_strain" if kind == "extrude" else "axisymmetric"
        if data.get("mode") != need:
            raise err("mode", data.get("mode"), f"{kind} needs mode = \"{need}\" for the "
                                                f"2D section")
        base_data = {k: v for k, v in data.items() if k not in SOLID_KEYS + CONDITION_KEYS}
        if kind == "extrude" and "thickness" in base_data:
            raise err("thickness", data["thickness"], "not used with extrude (the length is "
                                                      "extrude.length); remove it")
        base = validate_scene(base_data, source, check_outputs=False)
        title = base.title
        if kind == "extrude":
            t = keys(data["extrude"], "extrude", required=("length", "layers"))
            params = dict(length=number(t["length"], "extrude.length", lo=0, lo_open=True),
                          layers=int(number(t["layers"], "extrude.layers", lo=1,
                                            hi=CAPS["layers"], integer=True)))
            extra = ("back", "front")
        else:
            t = keys(data["revolve"], "revolve", required=("angle",))
            params = dict(angle=revolve_angle(t["angle"], "revolve.angle"))
            extra = ("wedge-", "wedge+")
        spec = SolidSpec(source, title, kind, base, params, base.materials,
                         dict(base.region_material), base.beta,
                         tags=tuple(base.tags) + extra, region_names=tuple(base.region_names))
        spec.volumetric = string(data.get("volumetric", "consistent"), "volumetric",
                                 ("consistent", "seed"))
        spec.particle_stress = base.particle_stress
        spec.section_error = base.section_error
    spec.bcs = _bcs(data.get("bcs", []), spec)
    spec.body_forces = _body_forces(data.get("body_forces", []), spec)
    spec.constraints = _constraints(data.get("constraints", []), spec)
    spec.point_forces = _point_forces(data.get("point_forces", []), spec)
    spec.sections = _sections(data.get("sections", []))
    for k, sec in enumerate(spec.sections):
        _plane_cuts_solid(sec, f"sections[{k}]", spec)
    from .parse_conditions import parse_solver
    spec.solver = parse_solver(data.get("solver", {}), overrides)
    if spec.solver["type"] not in SOLVERS_3D:
        raise err("solver.type", spec.solver["type"], f"is 2D only; a 3D scene takes "
                                                      f"{', '.join(SOLVERS_3D)}")
    spec.outputs = _outputs(data.get("outputs", {}), overrides, check_outputs, source)
    return spec


def _outputs(table, overrides, check_outputs, source="<dict>"):
    """``[outputs]`` of a 3D scene: vtk (.vtu: particles, links, faces), npz, links (the
    2D parser's keys and messages; no ``revolve``)."""
    from types import SimpleNamespace

    from ..solid.export import vtk_files3d
    from .parse_conditions import check_writable, not_an_input, parse_outputs
    out = parse_outputs(table, SimpleNamespace(mode="3d"), overrides)
    if out["vtk"] and not out["vtk"].endswith(".vtu"):
        raise err(out["origin"]["vtk"], out["vtk"], "3D VTK output must end in .vtu")
    if check_outputs:
        files = {"npz": [out["npz"]] if out["npz"] else [],
                 "vtk": list(vtk_files3d(out["vtk"], out["links"], faces=True).values())
                 if out["vtk"] else []}
        for key, paths in files.items():
            for p in paths:
                not_an_input(p, out["origin"][key], source)
                check_writable(p, out["origin"][key])
    return out


def _box(data, source):
    t = keys(data["box"], "box", required=("lo", "hi", "seeding"), optional=("region",))
    lo, hi = vector3(t["lo"], "box.lo"), vector3(t["hi"], "box.hi")
    if np.any(hi <= lo):
        raise err("box.hi", t["hi"], "must exceed box.lo in every component")
    s = keys(t["seeding"], "box.seeding", required=("type", "h"),
             optional=("lloyd", "seed"))
    seeding = dict(type=string(s["type"], "box.seeding.type", ("cubic", "bcc", "random")),
                   h=number(s["h"], "box.seeding.h", lo=0, lo_open=True),
                   lloyd=int(number(s.get("lloyd", LLOYD), "box.seeding.lloyd", lo=0,
                                    hi=CAPS["lloyd"], integer=True)),
                   seed=int(number(s.get("seed", 0), "box.seeding.seed", lo=0,
                                   hi=CAPS["seed"], integer=True)))
    region = string(t.get("region", "solid"), "box.region")
    materials = parse_materials(data["materials"])
    if region not in materials and len(materials) != 1:
        raise err("materials", list(materials), f"name one material {region!r} (the box's "
                                                "region) or give exactly one")
    mat = materials.get(region, next(iter(materials.values())))
    spec = SolidSpec(source, string(data.get("title", "box"), "title"), "box", None,
                     dict(lo=lo, hi=hi, seeding=seeding, region=region), materials,
                     {region: mat}, number(data.get("beta", 1.0), "beta", lo=0),
                     tags=BOX_TAGS, region_names=(region,))
    spec.volumetric = string(data.get("volumetric", "consistent"), "volumetric",
                             ("consistent", "seed"))
    spec.particle_stress = string(data.get("particle_stress", PARTICLE_STRESSES[0]),
                                  "particle_stress", PARTICLE_STRESSES)
    spec.section_error = string(data.get("section_error", SECTION_ERRORS[0]), "section_error",
                                SECTION_ERRORS)
    return spec


def _bcs(items, spec):
    """``bcs`` of a 3D scene: one wall or one load per face tag, the conflicts named as in
    2D (:func:`~dem_static.scene.parse_conditions.parse_bcs`, "face" for "edge")."""
    from ..errors import ConflictError
    out, walls, loaded = [], {}, {}
    for k, bc in enumerate(tables(items, "bcs")):
        path = f"bcs[{k}]"
        if not isinstance(bc, dict) or "type" not in bc:
            raise SceneError(f"{path}.type: missing (one of {', '.join(BC3)})")
        kind = string(bc["type"], f"{path}.type", tuple(BC3))
        keys(bc, path, required=("tag", "type"), optional=BC3[kind])
        item = dict(type=kind, tag=known_tag(bc["tag"], f"{path}.tag", spec))
        tag = item["tag"]
        if kind in ("prescribe", "roller", "symmetry"):
            if tag in walls:
                raise err(f"{path}.tag", tag, f"already has a wall ({walls[tag]})")
            if tag in loaded:
                wall = "prescribed" if kind == "prescribe" else kind
                raise ConflictError(f"{path}.tag = {tag!r}: a {wall} wall on a face loaded by "
                                    f"{loaded[tag]}: a wall takes the load itself; remove one "
                                    f"of them")
            if spec.kind == "revolve" and tag in _axis_tags(spec):
                raise err(f"{path}.tag", tag, "its edges lie on the axis r = 0, whose faces "
                                              "collapse to a line in a revolution (no area "
                                              "for a wall): the axis needs no condition; "
                                              "remove it")
            walls[tag] = f"bcs[{k}], {kind}"
        else:
            if tag in walls:
                raise ConflictError(f"{path}.tag = {tag!r}: a {kind} on a face that has a wall "
                                    f"({walls[tag]}): the wall would take the load itself; "
                                    f"remove one of them")
            if tag in loaded:
                raise ConflictError(f"{path}.tag = {tag!r}: a {kind} on a face already loaded "
                                    f"by {loaded[tag]}: give their sum as one condition")
            loaded[tag] = f"bcs[{k}], {kind}"
        if kind == "prescribe":
            item["u"] = field3(bc.get("u", [0.0, 0.0, 0.0]), f"{path}.u")
        elif kind == "roller":
            item["value"] = scalar3(bc.get("value", 0.0), f"{path}.value")
        elif kind == "traction":
            if "t" not in bc:
                raise SceneError(f"{path}.t: missing (traction vector [tx, ty, tz], Pa)")
            item["t"] = field3(bc["t"], f"{path}.t")
        elif kind == "pressure":
            if "p" not in bc:
                raise SceneError(f"{path}.p: missing (pressure, Pa, or \"balance\")")
            item["p"] = "balance" if bc["p"] == "balance" else scalar3(bc["p"], f"{path}.p")
        out.append(item)
    return out


def _axis_tags(spec) -> set:
    """The tags of a revolution's section whose edges all lie on the axis r = x = 0."""
    scene = spec.base.scene
    tol = 1e-9 * scene.size
    on, off = set(), set()
    for se in scene.edges:
        pts = np.asarray(se.curve.points(np.linspace(0.0, 1.0, 9)), float)
        (on if np.all(np.abs(pts[:, 0]) <= tol) else off).add(se.tag)
    return on - off


def _body_forces(items, spec):
    out = []
    for k, b in enumerate(tables(items, "body_forces")):
        path = f"body_forces[{k}]"
        keys(b, path, required=("region",), optional=("b", "gravity", "moment"))
        region = string(b["region"], f"{path}.region")
        if region not in spec.region_names:
            raise err(f"{path}.region", region, f"unknown region; known: "
                                                f"{', '.join(spec.region_names)}")
        if ("b" in b) == ("gravity" in b):
            raise SceneError(f"{path}: give exactly one of b (N/m^3) or gravity (m/s^2)")
        if "b" in b:
            vec = field3(b["b"], f"{path}.b")
        else:
            rho = spec.region_material[region].density
            if rho <= 0:
                raise err(f"{path}.gravity", b["gravity"], f"region {region!r} has no "
                                                           "material density")
            vec = rho * vector3(b["gravity"], f"{path}.gravity")
        out.append(dict(region=region, b=vec,
                        moment=boolean(b.get("moment", True), f"{path}.moment")))
    return out


def _constraints(items, spec):
    out = []
    for k, c in enumerate(tables(items, "constraints")):
        path = f"constraints[{k}]"
        keys(c, path, optional=("particle", "near") + DOFS)
        if ("particle" in c) == ("near" in c):
            raise SceneError(f"{path}: give exactly one of particle or near")
        dofs = {d: number(c[d], f"{path}.{d}") for d in DOFS if d in c}
        if not dofs:
            raise SceneError(f"{path}: give at least one of {', '.join(DOFS)}")
        near = vector3(c["near"], f"{path}.near") if "near" in c else None
        if near is not None:
            _inside_solid(near, None, f"{path}.near", spec, "a point constraint")
        out.append(dict(particle=int(number(c["particle"], f"{path}.particle", lo=0,
                                            integer=True)) if "particle" in c else None,
                        near=near, dofs=dofs))
    return out


def _point_forces(items, spec):
    """``point_forces``: the keys and messages of the 2D ones
    (:func:`~dem_static.scene.parse_conditions.parse_point_forces`) with 3-vectors."""
    out = []
    for path, c in point_force_tables(items):
        item = dict(near=vector3(c["near"], f"{path}.near"),
                    region=known_region(c["region"], f"{path}.region", spec)
                    if "region" in c else None,
                    F=vector3(c.get("F", [0.0, 0.0, 0.0]), f"{path}.F"),
                    torque=vector3(c.get("torque", [0.0, 0.0, 0.0]), f"{path}.torque"))
        _inside_solid(item["near"], item["region"], f"{path}.near", spec)
        out.append(item)
    return out


def _inside_solid(point, region, path, spec, what="a point force") -> None:
    """Refuse a point outside the body (or the region), naming its distance to it: the
    load would silently go to the nearest particle. Box and extrusion: the exact distance;
    revolution (the section (x, z) swept between the planes |y| = x tan(angle/2)): the
    larger of the distances to the section's prism and to the wedge, a lower bound."""
    x, y, z = map(float, point)
    if spec.kind == "box":
        lo, hi = spec.params["lo"], spec.params["hi"]
        dist = float(np.linalg.norm(np.maximum(np.maximum(lo - point, point - hi), 0.0)))
        size, exact = float(np.linalg.norm(hi - lo)), True
    else:
        import shapely
        scene = spec.base.scene
        names = spec.base.region_names
        ks = [names.index(region)] if region is not None else range(len(names))
        q = shapely.Point(x, y if spec.kind == "extrude" else z)
        d2 = min(float(scene.region_polygon(k).polygon.distance(q)) for k in ks)
        if spec.kind == "extrude":
            dz = max(0.0, -z, z - spec.params["length"])
            dist, exact = float(np.hypot(d2, dz)), True
        else:
            t = np.tan(np.radians(spec.params["angle"]) / 2.0)
            dist, exact = max(d2, max(0.0, abs(y) - t * x) / np.hypot(1.0, t)), False
        size = scene.size
    if dist > 1e-6 * size:
        where = f"region {region!r}" if region is not None else "the body"
        near = f"nearest boundary point at distance {dist:.6g}" if exact else \
            f"at distance {dist:.6g} or more"
        raise SceneError(f"{path} = [{x:g}, {y:g}, {z:g}]: outside {where} ({near}); {what} "
                         f"must act inside the body")


def _sections(items):
    out = []
    for k, s in enumerate(tables(items, "sections")):
        path = f"sections[{k}]"
        keys(s, path, required=("name", "point", "normal"))
        nrm = vector3(s["normal"], f"{path}.normal")
        if not np.linalg.norm(nrm) > 0:
            raise err(f"{path}.normal", s["normal"], "must be non-zero")
        out.append(dict(name=string(s["name"], f"{path}.name"),
                        point=vector3(s["point"], f"{path}.point"), normal=nrm))
    return out


def _body_points(spec) -> np.ndarray:
    """Points whose convex hull holds the body and whose signed distances to any plane
    reach the body's extremes (box: its corners; extrusion: the section's vertices at both
    ends; revolution: the section's vertices (r, z), lifted to the wedge's two flat sides in
    :func:`_plane_cuts_solid`)."""
    if spec.kind == "box":
        lo, hi = spec.params["lo"], spec.params["hi"]
        return np.array([[(lo, hi)[i][0], (lo, hi)[j][1], (lo, hi)[k][2]]
                         for i in (0, 1) for j in (0, 1) for k in (0, 1)])
    scene = spec.base.scene
    xy = np.concatenate([scene.region_polygon(k).xy for k in range(len(scene.regions))])
    if spec.kind == "extrude":
        L = spec.params["length"]
        return np.concatenate([np.column_stack([xy, np.full(len(xy), z)]) for z in (0.0, L)])
    return xy                                    # (r, z): swept in _plane_cuts_solid


def _plane_cuts_solid(sec, path, spec) -> None:
    """Refuse a section plane that does not reach the body (the body wholly in front of it
    or wholly behind it, beyond round-off): there is nothing across it to report."""
    p, n = sec["point"], sec["normal"] / np.linalg.norm(sec["normal"])
    pts = _body_points(spec)
    if spec.kind == "revolve":             # the wedge's flat sides: y = -+ r tan(angle / 2)
        t = np.tan(np.radians(spec.params["angle"]) / 2.0)
        r, z = pts[:, 0], pts[:, 1]
        pts = np.concatenate([np.column_stack([r, side * t * r, z]) for side in (-1.0, 1.0)])
    d = (pts - p) @ n
    size = float(np.linalg.norm(np.ptp(pts, axis=0)))
    tol = 1e-9 * size
    if d.min() > tol or d.max() < -tol:
        where = "in front of" if d.min() > tol else "behind"
        gap = float(d.min() if d.min() > tol else -d.max())
        raise SceneError(f"{path} ({sec['name']!r}): the plane through {_vec(p)} with normal "
                         f"{_vec(sec['normal'])} does not cut the body (all of it lies "
                         f"{gap:.6g} or more {where} the plane): it crosses no link")


def _vec(v) -> str:
    return "[" + ", ".join(f"{float(x):g}" for x in v) + "]"


# ----------------------------------------------------------------------------- running
def mesh_solid(spec: SolidSpec):
    """The 3D tessellation of a validated 3D scene."""
    from meshing import GeometryError, tessellate
    from meshing.solid import BCC, Cubic, MeshError, Random, box, extrude, revolve
    from scipy.spatial import QhullError

    try:
        if spec.kind == "box":
            s = spec.params["seeding"]
            seeding = (Cubic(s["h"]) if s["type"] == "cubic" else BCC(s["h"])
                       if s["type"] == "bcc" else Random(s["h"], lloyd=s["lloyd"],
                                                         seed=s["seed"]))
            try:
                return box(spec.params["lo"], spec.params["hi"], seeding,
                           region=spec.params["region"])
            except (MeshError, QhullError):
                w = spec.params["hi"] - spec.params["lo"]
                if float(w.max()) > 1e3 * float(w.min()):
                    # the engine's own complaint differs from engine to engine: name the cause
                    raise MeshError(f"the box is {w.max() / w.min():.3g} times wider than thin, "
                                    f"beyond the 3D mesher's tolerances (the cells do not close): "
                                    f"model a plate this thin with mode = \"plane_stress\" or "
                                    f"thicken it") from None
                raise
        b = spec.base
        t2 = tessellate(b.scene, b.size, chord_tol=b.chord_tol)
        if spec.kind == "extrude":
            return extrude(t2, spec.params["length"], spec.params["layers"])
        return revolve(t2, spec.params["angle"])
    except (GeometryError, MeshError) as error:
        raise SceneError(f"meshing: {error}") from None
    except QhullError as error:              # degenerate seeds: one line, not Qhull's report
        first = " ".join(str(error).split("\n")[0].split())
        raise SceneError(f"meshing: Qhull could not build the Voronoi cells ({first[:160]}); "
                         f"is the body much thinner than the spacing h in one direction?") \
            from None


def reducible_warning(spec: SolidSpec):
    """The message pointing a 3D scene to the 2D mode it reduces to, or None: an extrusion
    or a revolution whose conditions and loads do not vary along the extra direction
    (constant 3-vectors with no component along it, symmetry or traction-free caps / wedge
    planes, no point constraints or point forces) is the plane-strain or the axisymmetric
    model; those solve in a fraction of the time."""
    if spec.kind == "box":
        return None
    axis = 2 if spec.kind == "extrude" else 1
    caps = ("back", "front") if spec.kind == "extrude" else ("wedge-", "wedge+")
    for bc in spec.bcs:
        if bc["tag"] in caps and bc["type"] not in ("symmetry",) and not (
                bc["type"] == "roller" and bc["value"] == 0.0):
            return None
        vec = bc.get("u", bc.get("t"))
        if any(callable(v) for v in (vec, bc.get("p"), bc.get("value"))):
            return None                       # an expression may vary along the axis
        if vec is not None and vec[axis] != 0.0:
            return None
    if any(callable(b["b"]) or b["b"][axis] != 0.0 for b in spec.body_forces) \
            or spec.constraints or spec.point_forces:
        return None
    if not all(any(bc["tag"] == c for bc in spec.bcs) for c in caps):
        return None
    mode = "plane_strain" if spec.kind == "extrude" else "axisymmetric"
    what = "an extrusion" if spec.kind == "extrude" else "a revolution"
    return (f"{spec.source}: this 3D scene is {what} with conditions that do not vary "
            f"along the extra direction: mode = \"{mode}\" on the 2D section gives the same "
            "answer at a fraction of the cost")


def run_solid(spec: SolidSpec, stages, write=True):
    """Mesh, build, load, solve and post-process a 3D scene (particle and recovered
    stresses, surface stresses, sections); write its VTK and npz outputs. Returns a
    :class:`~dem_static.scene.results.SceneResult` with the 2D field names (``stress`` and
    the recovered fields in the components ``sxx syy szz syz sxz sxy``; no ``area`` and no
    cell polygons: the polyhedra are in the VTK file)."""
    import warnings

    from .. import recovery
    from ..problem import Problem
    from ..solid import build_model3d, contact_forces
    from ..solid.post import VOIGT, particle_stress, recovered_difference
    from ..solvers import solve
    from .results import SceneResult, check_answer_range, recovered_arrays, write_outputs

    msg = reducible_warning(spec)
    if msg:
        warnings.warn(msg, UserWarning, stacklevel=3)
    from ..limits import check_solid
    stages.run("estimate", check_solid, spec)   # refuse what cannot fit, before meshing
    tess = stages.run("mesh", mesh_solid, spec)
    model = stages.run("model", build_model3d, tess, spec.region_material, spec.beta,
                       volumetric=spec.volumetric)
    problem = Problem(model)
    stages.run("loads", apply_solid, problem, spec)
    sol = stages.run("solve", solve, problem, solver=spec.solver["type"],
                     tol=spec.solver["tol"], maxiter=spec.solver["maxiter"],
                     near_mechanism=spec.solver["near_mechanism"])
    stages.times["assemble"] = sol.info["assemble_time"]
    stages.times["solve"] -= sol.info["assemble_time"]

    resultants = {}

    def post():
        sigma = particle_stress(problem, sol)
        check_answer_range(sigma)
        eps_v = contact_forces(problem, sol.vector).eps_v
        sections, found = solid_sections(problem, sol, spec)
        for k, s in enumerate(spec.sections):
            if not found[s["name"]].cuts:
                raise SceneError(f"sections[{k}] ({s['name']!r}): the plane through "
                                 f"{_vec(s['point'])} with normal {_vec(s['normal'])} does "
                                 f"not cut the mesh: it crosses no link")
        resultants.update(found)
        return sigma, eps_v, sections
    sigma, eps_v, sections = stages.run("post", post)
    if sections and spec.section_error == "extrapolation":
        summary_companions = stages.run("companion", companion_estimates, spec, sections,
                                        model.n_particles)

    def recover():
        rec = recovery.recover(problem, sol, sigma)
        surface = recovery.surface_stress(problem, rec)
        for s in spec.sections:             # link resultant - recovered traction (E2)
            sections[s["name"]]["recovered_difference"] = recovered_difference(
                problem, rec, s["point"], s["normal"], resultants[s["name"]])
        stress = (recovery.seed_stress(problem, sol, sigma)
                  if spec.particle_stress == "recovered" else sigma)
        return rec, surface, recovery.summary_block(problem, rec, surface), stress
    rec, surface, readable, stress = stages.run("recover", recover)
    N = model.n_particles
    summary = dict(scene=spec.title, source=spec.source, mode=f"3d ({spec.kind})",
                   particle_stress=spec.particle_stress,
                   particles=N, links=model.n_links, free_faces=model.n_faces,
                   dofs=model.n_dofs,
                   regions={name: int(np.sum(model.region == k))
                            for k, name in enumerate(model.region_names)},
                   solver=sol.info["solver"], residual=sol.info["relative_residual"],
                   iterations=sol.info.get("iterations"),
                   max_displacement=float(np.linalg.norm(sol.u, axis=1).max()),
                   max_rotation=float(np.linalg.norm(sol.theta, axis=1).max()),
                   sections=sections, outputs={}, times={}, **readable)
    if sol.info.get("fallback"):          # auto's first backend failed: the other one ran
        summary["solver_fallback"] = dict(sol.info["fallback"], to=sol.info["solver"])
    if msg:
        summary["note"] = msg
    if sections and spec.section_error == "extrapolation":
        summary["companions"] = summary_companions
    result = SceneResult(
        seeds=model.x, region=model.region, region_names=tuple(model.region_names), u=sol.u,
        theta=sol.theta, stress=stress, love_weber_stress=sigma, stress_components=VOIGT,
        volume=model.V, area=None,
        eps_v=eps_v, cell_offsets=None, cell_vertices=None, summary=summary, problem=problem,
        solution=sol, spec=spec, recovery=rec, **recovered_arrays(model, rec, surface))
    if write:
        stages.run("write", write_outputs, result, spec)
    summary["times"] = {k: stages.times[k] for k in ("validate", "mesh", "model", "loads",
                                                     "assemble", "solve", "post", "companion",
                                                     "recover", "write") if k in stages.times}
    return result


def solid_sections(problem, sol, spec) -> tuple[dict, dict]:
    """The summary rows {name: {N, Q, M, force, moment, ...}} of the scene's sections (N
    along the unit normal, Q = |shear vector|, M = |moment|) and their
    :func:`~dem_static.solid.post.section_resultant` {name: result}."""
    from ..solid.post import section_resultant
    rows, found = {}, {}
    for s in spec.sections:
        r = found[s["name"]] = section_resultant(problem, sol, s["point"], s["normal"])
        nrm = s["normal"] / np.linalg.norm(s["normal"])
        N_ = float(r.force @ nrm)
        rows[s["name"]] = dict(N=N_, Q=float(np.linalg.norm(r.force - N_ * nrm)),
                               M=float(np.linalg.norm(r.moment)),
                               force=r.force.tolist(), moment=r.moment.tolist(),
                               normal=nrm.tolist(), links=int(len(r.links)),
                               split_share=dict(force=r.edge.tolist(),
                                                moment=r.edge_moment.tolist()))
    return rows, found


def coarsened_solid(spec: SolidSpec, factor: float) -> SolidSpec:
    """A copy of the validated 3D scene with every spacing ``factor`` times coarser: the
    box's h; the 2D section's seedings and size field (:func:`.extrapolate.coarsened`) and
    an extrusion's layers, round(layers / factor), at least 1."""
    import copy

    from .extrapolate import coarsened
    new = copy.copy(spec)
    new.params = dict(spec.params)
    if spec.kind == "box":
        sd = spec.params["seeding"]
        new.params["seeding"] = dict(sd, h=factor * sd["h"])
    else:
        new.base = coarsened(spec.base, factor)
        if spec.kind == "extrude":
            new.params["layers"] = max(1, int(round(spec.params["layers"] / factor)))
    return new


def solid_companion(spec: SolidSpec, level: int) -> tuple:
    """The companion mesh ``level`` (spacings x FACTOR^level) solved: ``(True, section rows,
    particles)``, or ``(False, message, None)`` where it cannot be (the 2D
    :func:`~dem_static.scene.run.solve_companion`)."""
    import warnings

    from ..errors import DemStaticError
    from ..problem import Problem
    from ..solid import build_model3d
    from ..solvers import solve
    from .extrapolate import FACTOR
    coarse = coarsened_solid(spec, FACTOR ** level)
    try:
        with warnings.catch_warnings():      # the companions' meshes are not the user's
            warnings.simplefilter("ignore")
            model = build_model3d(mesh_solid(coarse), coarse.region_material, coarse.beta,
                                  volumetric=coarse.volumetric)
            problem = Problem(model)
            apply_solid(problem, coarse)
            sol = solve(problem, solver=coarse.solver["type"], tol=coarse.solver["tol"],
                        maxiter=coarse.solver["maxiter"],
                        near_mechanism=coarse.solver["near_mechanism"])
            return True, solid_sections(problem, sol, coarse)[0], model.n_particles
    except (DemStaticError, ValueError) as error:   # a mesh too coarse for the model too
        return False, f"companion mesh: {error}", None


def companion_estimates(spec: SolidSpec, sections: dict, particles: int) -> dict:
    """The extrapolation estimate (X1 of :mod:`.extrapolate`) of every section into
    ``sections[name]["estimate"]`` from the companions 2 and 4 times coarser, solved one
    after the other; returns the summary's ``companions`` (wall and CPU seconds)."""
    import time

    from .extrapolate import combine_companions, put_estimates
    t0, c0 = time.perf_counter(), time.process_time()
    first = solid_companion(spec, 1)
    if first[0]:
        runs, failure = combine_companions([first, solid_companion(spec, 2)])
    else:
        runs, failure = [], first[1]
    put_estimates(sections, runs, failure, particles)
    return dict(concurrent=False, wall=time.perf_counter() - t0, cpu=time.process_time() - c0)


def apply_solid(problem, spec: SolidSpec):
    """The scene's conditions and loads on a 3D :class:`~dem_static.Problem`."""
    m = problem.model
    for bc in spec.bcs:
        kind, tag = bc["type"], bc["tag"]
        if kind == "prescribe":
            problem.prescribe(tag, bc["u"])
        elif kind == "roller":
            problem.roller(tag, bc["value"])
        elif kind == "symmetry":
            problem.symmetry(tag)
        elif kind == "traction":
            problem.traction(tag, bc["t"])
    for b in spec.body_forces:
        problem.body_force(b["region"], b["b"], moment=b["moment"])
    for bc in spec.bcs:                       # after the body forces: "balance" needs them
        if bc["type"] == "pressure":
            p = bc["p"]
            if p == "balance":
                p = problem.balancing_pressure(bc["tag"])
            problem.pressure(bc["tag"], p)
    for i, c in enumerate(spec.constraints):
        k = c["particle"]
        if k is None:
            k = int(np.argmin(np.linalg.norm(m.x - c["near"], axis=1)))
        elif k >= m.n_particles:
            raise SceneError(f"constraints[{i}]: particle {k} out of range [0, "
                             f"{m.n_particles})")
        for dof, v in c["dofs"].items():      # conflicts named as in 2D (Problem.fix)
            problem.fix(k, dof, v, source=f"constraints[{i}]")
    for f in spec.point_forces:     # at the point (its cell, the moment of its offset)
        k = problem.point_load(f["near"], f["F"], region=f["region"])
        problem.point_force(k, (0.0, 0.0, 0.0), f["torque"])

"""3D scene files (docs/solid-scenes.md): a 2D scene extruded or revolved, or a box.

Three forms, recognised by one top-level key:

- ``extrude = {length = L, layers = n}`` on a plane-strain 2D scene (its regions, seedings,
  size field): prisms along z (tags: the 2D ones plus ``back`` at z = 0 and ``front``);
- ``revolve = {angle = DEG}`` on an axisymmetric 2D scene: a wedge one cell thick about the
  z axis (x = r), tags plus ``wedge-`` and ``wedge+``;
- ``mode = "3d"`` with ``box = {lo = [x, y, z], hi = [..], seeding = {type = "cubic" | "bcc" |
  "random", h = .., lloyd = 0, seed = 0}, region = "solid"}``: tags xmin ... zmax.

Conditions use 3-vectors: ``bcs`` of type ``prescribe`` (u), ``roller`` (value),
``symmetry``, ``traction`` (t), ``pressure`` (p, a number or "balance"); ``body_forces``
(region, b = [..] N/m^3 or gravity = [..] m/s^2 with the material density; moment = bool);
``constraints`` (particle = k or near = [x, y, z], and any of ux uy uz tx ty tz);
``sections`` (name, point, normal); ``[solver]`` type direct | amg | petsc, tol; ``[outputs]`` vtk.
Top-level ``beta``, ``volumetric`` ("consistent" or "seed"), ``title``, ``description``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import SceneError
from .parse_geometry import parse_materials
from .validate import boolean, err, keys, number, string, tables

SOLID_KEYS = ("extrude", "revolve", "box")
CONDITION_KEYS = ("bcs", "body_forces", "constraints", "sections", "point_forces", "outputs",
                  "solver")
TOP_3D = ("mode", "title", "description", "beta", "volumetric", "materials", "box", "bcs",
          "body_forces", "constraints", "sections", "solver", "outputs")
BC3 = {"prescribe": ("u",), "roller": ("value",), "symmetry": (), "traction": ("t",),
       "pressure": ("p",)}
DOFS = ("ux", "uy", "uz", "tx", "ty", "tz")
BOX_TAGS = ("xmin", "xmax", "ymin", "ymax", "zmin", "zmax")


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
    tags: tuple = ()
    region_names: tuple = ()
    bcs: list = field(default_factory=list)
    body_forces: list = field(default_factory=list)
    constraints: list = field(default_factory=list)
    sections: list = field(default_factory=list)
    solver: dict = field(default_factory=dict)
    outputs: dict = field(default_factory=dict)
    solid: bool = True


def is_solid(data) -> bool:
    """True for a 3D scene (the hook in :func:`dem_static.scene.parse.validate_scene`): a
    top-level ``extrude`` or ``revolve``, or ``mode = "3d"`` with a ``box`` (without one, the
    2D validator's "unknown mode" message stands)."""
    return isinstance(data, dict) and (any(k in data for k in ("extrude", "revolve"))
                                       or (data.get("mode") == "3d" and "box" in data))


def vector3(value, path):
    try:
        v = np.asarray(value, float)
    except (TypeError, ValueError):
        raise err(path, value, "must be a list of 3 numbers") from None
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise err(path, value, "must be a list of 3 finite numbers")
    return v


def validate_solid(data: dict, source: str = "<dict>", overrides: dict | None = None,
                   validate_scene=None) -> SolidSpec:
    """Validate a 3D scene completely (geometry checked, no meshing); ``validate_scene`` is
    the 2D validator for the section (passed by the hook in :mod:`.parse`, which imports
    this module)."""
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
                                            integer=True)))
            extra = ("back", "front")
        else:
            t = keys(data["revolve"], "revolve", required=("angle",))
            params = dict(angle=number(t["angle"], "revolve.angle", lo=0, hi=180,
                                       lo_open=True, hi_open=True))
            extra = ("wedge-", "wedge+")
        spec = SolidSpec(source, title, kind, base, params, base.materials,
                         dict(base.region_material), base.beta,
                         tags=tuple(base.tags) + extra, region_names=tuple(base.region_names))
        spec.volumetric = string(data.get("volumetric", "consistent"), "volumetric",
                                 ("consistent", "seed"))
    spec.bcs = _bcs(data.get("bcs", []), spec)
    spec.body_forces = _body_forces(data.get("body_forces", []), spec)
    spec.constraints = _constraints(data.get("constraints", []))
    spec.sections = _sections(data.get("sections", []))
    sol = keys(data.get("solver", {}), "solver", optional=("type", "tol", "maxiter"))
    spec.solver = dict(type=string(overrides.get("solver") or sol.get("type", "direct"),
                                   "solver.type", ("direct", "amg", "petsc")),
                       tol=number(sol["tol"], "solver.tol", lo=0, lo_open=True)
                       if "tol" in sol else None,
                       maxiter=int(number(sol["maxiter"], "solver.maxiter", lo=1,
                                          integer=True)) if "maxiter" in sol else None)
    out = keys(data.get("outputs", {}), "outputs", optional=("vtk",))
    vtk = overrides.get("vtk") or out.get("vtk")
    spec.outputs = dict(vtk=string(vtk, "outputs.vtk") if vtk else None)
    if spec.outputs["vtk"] and not spec.outputs["vtk"].endswith(".vtu"):
        raise err("outputs.vtk", vtk, "3D VTK output must end in .vtu")
    return spec


def _box(data, source):
    t = keys(data["box"], "box", required=("lo", "hi", "seeding"), optional=("region",))
    lo, hi = vector3(t["lo"], "box.lo"), vector3(t["hi"], "box.hi")
    if np.any(hi <= lo):
        raise err("box.hi", t["hi"], "must exceed box.lo in every component")
    s = keys(t["seeding"], "box.seeding", required=("type", "h"),
             optional=("lloyd", "seed"))
    seeding = dict(type=string(s["type"], "box.seeding.type", ("cubic", "bcc", "random")),
                   h=number(s["h"], "box.seeding.h", lo=0, lo_open=True),
                   lloyd=int(number(s.get("lloyd", 0), "box.seeding.lloyd", lo=0,
                                    integer=True)),
                   seed=int(number(s.get("seed", 0), "box.seeding.seed", integer=True)))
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
    return spec


def _tag(value, path, spec):
    tag = string(value, path)
    if tag not in spec.tags:
        raise err(path, tag, f"unknown tag; known: {', '.join(spec.tags)}")
    return tag


def _bcs(items, spec):
    out, walls = [], {}
    for k, bc in enumerate(tables(items, "bcs")):
        path = f"bcs[{k}]"
        if not isinstance(bc, dict) or "type" not in bc:
            raise SceneError(f"{path}.type: missing (one of {', '.join(BC3)})")
        kind = string(bc["type"], f"{path}.type", tuple(BC3))
        keys(bc, path, required=("tag", "type"), optional=BC3[kind])
        item = dict(type=kind, tag=_tag(bc["tag"], f"{path}.tag", spec))
        if kind in ("prescribe", "roller", "symmetry"):
            if item["tag"] in walls:
                raise err(f"{path}.tag", item["tag"], f"already has a wall ({walls[item['tag']]})")
            walls[item["tag"]] = f"bcs[{walls.__len__()}], {kind}"
        if kind == "prescribe":
            item["u"] = vector3(bc.get("u", [0.0, 0.0, 0.0]), f"{path}.u")
        elif kind == "roller":
            item["value"] = number(bc.get("value", 0.0), f"{path}.value")
        elif kind == "traction":
            if "t" not in bc:
                raise SceneError(f"{path}.t: missing (traction vector [tx, ty, tz], Pa)")
            item["t"] = vector3(bc["t"], f"{path}.t")
        elif kind == "pressure":
            if "p" not in bc:
                raise SceneError(f"{path}.p: missing (pressure, Pa, or \"balance\")")
            item["p"] = "balance" if bc["p"] == "balance" else number(bc["p"], f"{path}.p")
        out.append(item)
    return out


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
            vec = vector3(b["b"], f"{path}.b")
        else:
            rho = spec.region_material[region].density
            if rho <= 0:
                raise err(f"{path}.gravity", b["gravity"], f"region {region!r} has no "
                                                           "material density")
            vec = rho * vector3(b["gravity"], f"{path}.gravity")
        out.append(dict(region=region, b=vec,
                        moment=boolean(b.get("moment", False), f"{path}.moment")))
    return out


def _constraints(items):
    out = []
    for k, c in enumerate(tables(items, "constraints")):
        path = f"constraints[{k}]"
        keys(c, path, optional=("particle", "near") + DOFS)
        if ("particle" in c) == ("near" in c):
            raise SceneError(f"{path}: give exactly one of particle or near")
        dofs = {d: number(c[d], f"{path}.{d}") for d in DOFS if d in c}
        if not dofs:
            raise SceneError(f"{path}: give at least one of {', '.join(DOFS)}")
        out.append(dict(particle=int(number(c["particle"], f"{path}.particle", lo=0,
                                            integer=True)) if "particle" in c else None,
                        near=vector3(c["near"], f"{path}.near") if "near" in c else None,
                        dofs=dofs))
    return out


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


# ----------------------------------------------------------------------------- running
@dataclass(eq=False)
class SolidResult:
    """A solved 3D scene: ``summary`` (the dict ``dem-static run`` prints), the problem, the
    solution and the tessellation."""

    summary: dict
    problem: object
    solution: object
    tessellation: object


def mesh_solid(spec: SolidSpec):
    """The 3D tessellation of a validated 3D scene."""
    from meshing import GeometryError, tessellate
    from meshing.solid import BCC, Cubic, MeshError, Random, box, extrude, revolve

    try:
        if spec.kind == "box":
            s = spec.params["seeding"]
            seeding = (Cubic(s["h"]) if s["type"] == "cubic" else BCC(s["h"])
                       if s["type"] == "bcc" else Random(s["h"], lloyd=s["lloyd"],
                                                         seed=s["seed"]))
            return box(spec.params["lo"], spec.params["hi"], seeding, region=spec.params["region"])
        b = spec.base
        t2 = tessellate(b.scene, b.size, chord_tol=b.chord_tol)
        if spec.kind == "extrude":
            return extrude(t2, spec.params["length"], spec.params["layers"])
        return revolve(t2, spec.params["angle"])
    except (GeometryError, MeshError) as error:
        raise SceneError(f"meshing: {error}") from None


def reducible_warning(spec: SolidSpec):
    """The message pointing a 3D scene to the 2D mode it reduces to, or None: an extrusion
    or a revolution whose conditions and loads do not vary along the extra direction
    (constant 3-vectors with no component along it, symmetry or traction-free caps / wedge
    planes, no point constraints off the mid-plane) is the plane-strain or the axisymmetric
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
        if vec is not None and vec[axis] != 0.0:
            return None
    if any(b["b"][axis] != 0.0 for b in spec.body_forces) or spec.constraints:
        return None
    if not all(any(bc["tag"] == c for bc in spec.bcs) for c in caps):
        return None
    mode = "plane_strain" if spec.kind == "extrude" else "axisymmetric"
    return (f"{spec.source}: this 3D scene is a {spec.kind} with conditions that do not vary "
            f"along the extra direction: mode = \"{mode}\" on the 2D section gives the same "
            "answer at a fraction of the cost")


def run_solid(spec: SolidSpec, stages, write=True) -> SolidResult:
    """Mesh, build, load, solve and post-process a 3D scene; write its VTK output."""
    import warnings

    from ..solid import Problem3D, build_model3d, solve3d
    from ..solid.post import section_resultant

    msg = reducible_warning(spec)
    if msg:
        warnings.warn(msg, UserWarning, stacklevel=3)
    tess = stages.run("mesh", mesh_solid, spec)
    model = stages.run("model", build_model3d, tess, spec.region_material, spec.beta, 1.0,
                       spec.volumetric)
    problem = Problem3D(model, tess)
    stages.run("loads", apply_solid, problem, spec)
    sol = stages.run("solve", solve3d, problem, spec.solver["type"], spec.solver["tol"],
                     spec.solver["maxiter"])
    sections = {}
    for s in spec.sections:
        r = section_resultant(problem, sol, s["point"], s["normal"])
        nrm = s["normal"] / np.linalg.norm(s["normal"])
        N_ = float(r.force @ nrm)
        sections[s["name"]] = dict(N=N_, Q=float(np.linalg.norm(r.force - N_ * nrm)),
                                   M=float(np.linalg.norm(r.moment)), force=r.force.tolist(),
                                   moment=r.moment.tolist(), links=int(len(r.links)))
    outputs = {}
    if write and spec.outputs.get("vtk"):
        from ..solid.export import write_vtk3d
        files = write_vtk3d(spec.outputs["vtk"], problem, sol, tess)
        outputs["vtk"] = [str(f) for f in files.values()]
    N = model.n_particles
    summary = dict(scene=spec.title, source=spec.source, mode=f"3d ({spec.kind})",
                   particles=N, links=model.n_links, free_faces=model.n_faces,
                   dofs=model.n_dofs,
                   regions={name: int(np.sum(model.region == k))
                            for k, name in enumerate(model.region_names)},
                   solver=spec.solver["type"], residual=sol.info["relative_residual"],
                   iterations=sol.info.get("iterations"),
                   max_displacement=float(np.linalg.norm(sol.u, axis=1).max()),
                   max_rotation=float(np.linalg.norm(sol.theta, axis=1).max()),
                   sections=sections, outputs=outputs, times=dict(stages.times),
                   warning=msg)
    return SolidResult(summary, problem, sol, tess)


def apply_solid(problem, spec: SolidSpec):
    """The scene's conditions and loads on a :class:`~dem_static.solid.Problem3D`."""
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
                f = problem.faces(bc["tag"])
                n = m.face_n[f]
                total = problem.loads.reshape(-1, 6)[:, :3].sum(0)
                area_n = (m.face_S[f, None] * n).sum(0)        # pressure p gives -p area_n
                p = float(total @ area_n / (area_n @ area_n)) if area_n @ area_n > 0 else 0.0
            problem.pressure(bc["tag"], p)
    for c in spec.constraints:
        k = c["particle"]
        if k is None:
            k = int(np.argmin(np.linalg.norm(m.x - c["near"], axis=1)))
        elif k >= m.n_particles:
            raise SceneError(f"constraints: particle {k} out of range [0, {m.n_particles})")
        for dof, v in c["dofs"].items():
            problem.fix(k, dof, v)


def format_solid_summary(s: dict) -> str:
    lines = [f"scene {s['scene']} ({s['mode']}) from {s['source']}",
             f"  particles {s['particles']}, links {s['links']}, free faces {s['free_faces']}, "
             f"DOFs {s['dofs']}",
             f"  solver {s['solver']}: relative residual {s['residual']:.2e}, iterations "
             f"{s['iterations']}",
             f"  max |u| {s['max_displacement']:.6e} m, max |theta| {s['max_rotation']:.6e} rad"]
    for name, r in s["sections"].items():
        f, mo = r["force"], r["moment"]
        lines.append(f"  section {name} ({r['links']} links, force on the back side): F = "
                     f"[{f[0]:.6g}, {f[1]:.6g}, {f[2]:.6g}] N, M = [{mo[0]:.6g}, {mo[1]:.6g}, "
                     f"{mo[2]:.6g}] N m")
    if s.get("warning"):
        lines.append(f"  note: {s['warning']}")
    lines.append("  times (s): " + ", ".join(f"{k} {v:.2f}" for k, v in s["times"].items()))
    for key, files in s.get("outputs", {}).items():
        lines.append(f"  wrote {key}: " + ", ".join(files))
    return "\n".join(lines)

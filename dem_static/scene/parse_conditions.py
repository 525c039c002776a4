"""Parsers of the scene's boundary conditions, loads, constraints, sections, solver and
outputs (README "Scene files"); output paths are checked for writability here."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..errors import SceneError
from ..export import vtk_files
from ..solvers import AUTO, BACKENDS
from .validate import boolean, err, join, keys, matrix, number, points, string, tables, vector


BC_KEYS = {"prescribe": ("u", "gradient"), "roller": ("value",), "traction": ("t",),
           "pressure": ("p",)}

def known_tag(value, path, spec):
    tag = string(value, path)
    if tag not in spec.tags:
        hint = " (an interface: boundary conditions act on outer edges)" \
            if tag in spec.interfaces else ""
        raise err(path, tag, f"unknown tag{hint}; known: {', '.join(spec.tags)}")
    return tag

def known_region(value, path, spec):
    name = string(value, path)
    if name not in spec.region_names:
        raise err(path, name, f"unknown region; known: {', '.join(spec.region_names)}")
    return name

def parse_bcs(items, spec):
    out, kinematic = [], {}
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
            kinematic[item["tag"]] = f"bcs[{k}], {kind}"
        if kind == "prescribe":
            item["u"] = vector(bc.get("u", [0.0, 0.0]), f"{path}.u")
            item["gradient"] = (matrix(bc["gradient"], f"{path}.gradient")
                                if "gradient" in bc else None)
        elif kind == "roller":
            item["value"] = number(bc.get("value", 0.0), f"{path}.value")
        elif kind == "traction":
            if "t" not in bc:
                raise SceneError(f"{path}.t: missing (traction vector [tx, ty], Pa)")
            item["t"] = vector(bc["t"], f"{path}.t")
        else:
            if "p" not in bc:
                raise SceneError(f"{path}.p: missing (pressure, Pa, or \"balance\")")
            item["p"] = ("balance" if bc["p"] == "balance" else
                         number(bc["p"], f"{path}.p") if not isinstance(bc["p"], str) else
                         None)
            if item["p"] is None:
                raise err(f"{path}.p", bc["p"], "must be a number (Pa) or \"balance\" (the "
                                               "uniform pressure balancing the body forces)")
        out.append(item)
    return out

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
        out.append(dict(select=sel, values=values, gradient=gradient, dofs=dofs))
    return out

def parse_point_forces(items, spec):
    out = []
    for k, c in enumerate(tables(items, "point_forces")):
        path = f"point_forces[{k}]"
        keys(c, path, optional=("near", "region", "F", "torque"))
        if "near" not in c:
            raise SceneError(f"{path}.near: missing (the force acts on the particle nearest "
                             f"to this point)")
        sel = parse_selector(c, path, spec)
        F = vector(c.get("F", [0.0, 0.0]), f"{path}.F")
        out.append(dict(select=sel, F=F, torque=number(c.get("torque", 0.0),
                                                        f"{path}.torque")))
    return out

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

def parse_solver(table, overrides):
    keys(table, "solver", optional=("type", "tol", "maxiter"))
    kind = string(table.get("type", "auto"), "solver.type", (AUTO,) + BACKENDS)
    tol = table.get("tol")          # None: the solver's own default (amg 1e-10, relax 1e-8)
    if tol is not None:
        tol = number(tol, "solver.tol", lo=0, lo_open=True)
    maxiter = table.get("maxiter")
    if maxiter is not None:
        maxiter = number(maxiter, "solver.maxiter", lo=1, integer=True)
    if overrides.get("solver"):
        kind = string(overrides["solver"], "--solver", (AUTO,) + BACKENDS)
    return dict(type=kind, tol=tol, maxiter=maxiter)

def parse_outputs(table, spec, overrides):
    keys(table, "outputs", optional=("vtk", "npz", "links", "revolve"))
    out = dict(vtk=None, npz=None, links=True, revolve=None, origin={})
    for key in ("vtk", "npz"):
        origin = f"--{key}" if overrides.get(key) else f"outputs.{key}"
        value = overrides.get(key) or table.get(key)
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

def output_files(spec_or_outputs, key) -> list[Path]:
    """Every file an output writes (VTK: particles, links, revolved)."""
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

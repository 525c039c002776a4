"""Validation of a whole scene dict into a :class:`~dem_static.scene.spec.SceneSpec`."""

from __future__ import annotations

from pathlib import Path

from meshing import GeometryError, Scene

from ..errors import SceneError
from ..limits import CAPS
from ..materials import MODES
from ..model import DEFAULT_VOLUMETRIC, VOLUMETRIC_LAWS
from ..recovery import PARTICLE_STRESSES     # scene key particle_stress, default first
from .extrapolate import SECTION_ERRORS     # scene key section_error, default first
from .parse_conditions import (parse_bcs, parse_body_forces, parse_constraints, parse_outputs, parse_point_forces,
                               parse_sections, parse_solver, check_writable, not_an_input,
                               output_files)
from .parse_geometry import (parse_materials, parse_regions, parse_size_field,
                             resolve_scene_refinements)
from .spec import SceneSpec
from .validate import err, keys, number, string

TOP_KEYS = ("mode", "title", "description", "thickness", "beta", "hoop", "volumetric", "chord_tol",
            "geometry",
            "materials", "size_field", "regions", "bcs", "body_forces", "constraints", "point_forces",
            "sections", "section_error", "particle_stress", "outputs", "solver")

def validate_scene(data: dict, source: str = "<dict>", check_outputs: bool = True,
                   overrides: dict | None = None) -> SceneSpec:
    """Validate a scene dict completely and build its geometry (no meshing, no solving).

    ``overrides`` may set ``solver``, ``vtk``, ``npz`` (e.g. from the command line);
    output paths are checked for writability when ``check_outputs``.
    """
    from .parse_solid import is_solid, validate_solid
    if is_solid(data):                       # 3D scenes: extrude, revolve, mode = "3d"
        return validate_solid(data, source, overrides=overrides,
                              validate_scene=validate_scene, check_outputs=check_outputs)
    keys(data, "", required=("mode", "materials", "regions"), optional=TOP_KEYS)
    mode = string(data["mode"], "mode", MODES)
    title = string(data.get("title", Path(source).stem), "title")
    if "description" in data and not isinstance(data["description"], str):
        raise err("description", data["description"], "must be a string")
    thickness = number(data.get("thickness", 1.0), "thickness", lo=0, lo_open=True)
    if mode == "axisymmetric" and "thickness" in data:
        raise err("thickness", data["thickness"], "not used in axisymmetric mode (the weight "
                                                   "is r); remove it")
    beta = number(data.get("beta", 1.0), "beta", lo=0)
    hoop = string(data["hoop"], "hoop", ("seed", "cell")) if "hoop" in data else None
    volumetric = string(data.get("volumetric", DEFAULT_VOLUMETRIC), "volumetric",
                        VOLUMETRIC_LAWS)
    section_error = string(data.get("section_error", "extrapolation"), "section_error",
                           SECTION_ERRORS)
    particle_stress = string(data.get("particle_stress", PARTICLE_STRESSES[0]),
                             "particle_stress", PARTICLE_STRESSES)
    chord_tol = data.get("chord_tol")
    if chord_tol is not None:
        chord_tol = number(chord_tol, "chord_tol", lo=0, lo_open=True)

    materials = parse_materials(data["materials"])
    size = parse_size_field(data["size_field"], "size_field") if "size_field" in data else None
    from_file = None
    if "geometry" in data:
        from .geometry_file import read_geometry
        from_file = read_geometry(data["geometry"], source)
    regions, region_material = parse_regions(data["regions"], materials, size, from_file)
    if chord_tol is not None:         # chords of sagitta chord_tol: sweep / sqrt(8 tol / r)
        import math

        from meshing import Arc
        pieces = sum(abs(e.sweep) / math.sqrt(8 * min(chord_tol, e.radius) / e.radius)
                     for r in regions for e in r.all_edges if isinstance(e, Arc))
        if pieces > CAPS["polygon_points"]:
            raise err("chord_tol", data["chord_tol"], f"gives about {pieces:.3g} chords on the "
                                                      f"arcs, more than the limit of "
                                                      f"{CAPS['polygon_points']}")
    try:
        scene = Scene(regions, chord_tol=chord_tol)
    except GeometryError as error:
        raise SceneError(f"regions: {error}") from None
    size = resolve_scene_refinements(scene, size)
    spec = SceneSpec(source=source, title=title, mode=mode, thickness=thickness, beta=beta,
                     hoop=hoop, volumetric=volumetric,
                     materials=materials, region_material=region_material, scene=scene,
                     size=size, chord_tol=chord_tol, bcs=[], body_forces=[], constraints=[],
                     point_forces=[], sections=[], outputs={}, solver={}, data=data,
                     section_error=section_error, particle_stress=particle_stress)
    if mode == "axisymmetric":     # arcs included: their chords at the check tolerance
        xmin = min(float(scene.region_polygon(k).xy[:, 0].min()) for k in range(len(regions)))
        if xmin < -scene.tol:
            raise SceneError(f"regions: axisymmetric mode needs r = x >= 0 everywhere; the "
                             f"boundary reaches x = {xmin:.6g}")
    spec.bcs = parse_bcs(data.get("bcs", []), spec)
    spec.body_forces = parse_body_forces(data.get("body_forces", []), spec)
    spec.constraints = parse_constraints(data.get("constraints", []), spec)
    spec.point_forces = parse_point_forces(data.get("point_forces", []), spec)
    spec.sections = parse_sections(data.get("sections", []), spec)
    spec.solver = parse_solver(data.get("solver", {}), overrides or {})
    spec.outputs = parse_outputs(data.get("outputs", {}), spec, overrides or {})
    if check_outputs:
        for key in ("vtk", "npz"):
            if spec.outputs.get(key):
                for p in output_files(spec, key):
                    not_an_input(p, spec.outputs["origin"][key], source)
                    check_writable(p, spec.outputs["origin"][key])
    return spec

"""Scene files: a whole DEM computation described in TOML, validated before any work starts.

A scene gives the mode, the materials, the regions (boundaries of segments and arcs with edge
tags, a seeding each), a size field, the boundary conditions and loads per tag, body forces
per region, point constraints and forces, the sections to report and the output files. The
format, key by key, is in docs/scene-reference.md; the examples are in
:mod:`dem_static.gallery`. The stages, one module each:

- :mod:`.validate` (small value validators), :mod:`.parse_geometry` and
  :mod:`.parse_conditions` (one parser per section), :mod:`.parse` (the whole dict) ->
  :class:`~.spec.SceneSpec`;
- :mod:`.run` (mesh, model, loads, solve, post, write, with times and progress) ->
  :class:`~.results.SceneResult` (:mod:`.results`: the ``.npz`` file and the summary).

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

Validation raises :class:`~dem_static.errors.SceneError` with a one-line message naming the
key and its value, e.g. ``materials.steel.nu = 0.7: must be in (-1, 0.5)`` or
``bcs[2].tag = 'tpo': unknown tag; known: bottom, left, right, top``. Unknown keys are errors.
Output paths are checked for writability during validation, before any meshing or solving.

Units: SI throughout (m, Pa, N, kg/m^3, m/s^2); arc angles in degrees.
"""

from ..errors import SceneError
from .parse import validate_scene
from .results import SceneResult, format_summary, write_npz
from .run import Stages, build_problem, run_scene, stderr_progress
from .spec import SceneSpec, load_scene

__all__ = ["SceneError", "SceneSpec", "SceneResult", "load_scene", "validate_scene",
           "run_scene", "build_problem", "write_npz", "format_summary", "Stages",
           "stderr_progress"]

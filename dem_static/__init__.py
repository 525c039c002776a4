"""Static linear elasticity with the Voronoi-cell DEM of Mariotti and Monasse.

The data flow, one module (or package) per stage:
geometry, seeds and tessellation (:mod:`meshing`) -> model (:func:`build_model`, the laws of
:mod:`dem_static.laws`) -> :class:`Problem` (conditions and loads) -> assembled system
(:mod:`dem_static.assembly`) -> solver backend (:mod:`dem_static.solvers`) -> :class:`Solution`
-> post-processing (:mod:`dem_static.post`), export (:mod:`dem_static.export`), scenes
(:mod:`dem_static.scene`), the command line (:mod:`dem_static.cli`). Standard problems:
:mod:`dem_static.gallery`. The laws: docs/formulation.md (one elastic energy; K is its
Hessian).
"""

from .constraints import free_rigid_modes
from .errors import DemStaticError, SceneError, SolverError, UnconstrainedModelError
from .forces import internal_forces
from .materials import Material
from .model import Model, build_model
from .post import link_forces, particle_stress, section_resultants
from .problem import Problem
from .recovery import displacement_at, recover, stress_at
from .scene import run_scene
from .solvers import Solution, solve

__version__ = "0.2.0"
__all__ = ["Material", "Model", "build_model", "Problem", "solve", "Solution",
           "link_forces", "particle_stress", "section_resultants", "internal_forces",
           "free_rigid_modes", "DemStaticError", "SolverError", "UnconstrainedModelError",
           "run_scene", "SceneError", "recover", "stress_at", "displacement_at", "__version__"]

"""Static linear elasticity with the Voronoi-cell DEM of Mariotti and Monasse.

Laws: /work/shared/FORMULATION.md (one elastic energy; K is its Hessian).
Pipeline: Tessellation -> :func:`build_model` -> :class:`Problem` -> :func:`solve` ->
:func:`link_forces`, :func:`particle_stress`, :func:`section_resultants`.
Scene files (TOML): :func:`run_scene`; VTK: :mod:`dem_static.export`; pictures:
:mod:`dem_static.plots`.
"""

from .constraints import free_rigid_modes
from .errors import SolverError, UnconstrainedModelError
from .internal_forces import internal_forces
from .materials import Material
from .model import Model, build_model
from .post import link_forces, particle_stress, section_resultants
from .problem import Problem
from .scene import SceneError, run_scene
from .solvers import Solution, solve

__all__ = ["Material", "Model", "build_model", "Problem", "solve", "Solution",
           "link_forces", "particle_stress", "section_resultants", "internal_forces",
           "free_rigid_modes", "SolverError", "UnconstrainedModelError", "run_scene",
           "SceneError"]

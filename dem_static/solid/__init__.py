"""The 3D model: Voronoi polyhedra, six DOFs per particle, the seed's 3D volumetric law
(docs/formulation-3d.md). Geometry lives in :mod:`meshing.solid`."""

from .constraints import check_constrained, free_rigid_modes, rigid_modes
from .forces import contact_forces, internal_forces
from dem_static.laws.solid import Walls3D, energy, energy_terms
from .model import DOF_NAMES, Model3D, build_model3d
from .problem import Problem3D
from .solve import Solution3D, solve3d

__all__ = ["DOF_NAMES", "Model3D", "Problem3D", "Solution3D", "Walls3D", "build_model3d",
           "check_constrained", "contact_forces", "energy", "energy_terms",
           "free_rigid_modes", "internal_forces", "rigid_modes", "solve3d"]

"""The 3D model: Voronoi polyhedra, six DOFs per particle, the seed's 3D volumetric law
(docs/formulation-3d.md). Geometry lives in :mod:`meshing.solid`. Conditions, loads and
solves are those of 2D: :class:`dem_static.Problem` and :func:`dem_static.solve` take a
:class:`Model3D` as they take a 2D model."""

from .constraints import free_rigid_modes_3d, rigid_modes
from .forces import contact_forces, internal_forces
from dem_static.laws.solid import Walls3D, energy, energy_terms
from .model import DOF_NAMES, Model3D, build_model3d

__all__ = ["DOF_NAMES", "Model3D", "Walls3D", "build_model3d", "contact_forces", "energy",
           "energy_terms", "free_rigid_modes_3d", "internal_forces", "rigid_modes"]

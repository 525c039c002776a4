"""Geometry, seeding and conforming Voronoi tessellation of 2D scenes.

>>> from meshing import Scene, Region, rectangle, Lattice, tessellate
>>> scene = Scene([Region("block", rectangle(0, 0, 1, 1), seeding=Lattice("square", h=0.25))])
>>> tess = tessellate(scene)
>>> tess.n_cells, round(float(tess.area.sum()), 12)
(16, 1.0)
"""

from .conform import perpendicularity, tessellate
from .curves import Ellipse, Polyline, Spline
from .geometry import Arc, GeometryError, Region, Scene, Segment, polygon, rectangle
from .seeding import Conforming, Lattice, Layered, RandomSeeding
from .sizefield import Refinement, SizeField
from .tessellation import Tessellation

__all__ = ["Arc", "Conforming", "Ellipse", "GeometryError", "Lattice", "Layered", "Polyline",
           "RandomSeeding", "Refinement", "Region", "Scene", "Segment", "SizeField", "Spline",
           "Tessellation", "perpendicularity", "polygon", "rectangle", "tessellate"]

"""3D geometry and Voronoi tessellation: boxes, extrusions and revolutions of 2D sections.

>>> from meshing.solid import box, Cubic
>>> box((0, 0, 0), (1, 1, 2), Cubic(0.5)).n_cells
16
"""

from . import dual
from .box import (BCC, BOX_TAGS, Cubic, MeshError, Random, box, lloyd_step, qhull_time,
                  voronoi_box)
from .extrude import extrude, revolve
from .tessellation import Tessellation3D

__all__ = ["BCC", "BOX_TAGS", "Cubic", "MeshError", "Random", "Tessellation3D", "box",
           "qhull_time", "voronoi_box", "lloyd_step", "dual", "extrude", "revolve"]

"""The 3D kinematic operators live in :mod:`dem_static.laws.solid_operators` (below the laws);
re-exported here for the 3D model's modules."""

from dem_static.laws.solid_operators import *  # noqa: F401,F403
from dem_static.laws.solid_operators import NDOF, block_diagonal, coo, coo_sum  # noqa: F401

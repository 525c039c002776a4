"""The reactions at the scene's point constraints, and the warning when one carries load.

A point constraint should only remove rigid modes (3-2-1: ux, uy and theta at one particle,
or ux at one particle and uy at two). Held at a particle, a body whose loads do not balance
exactly turns the imbalance into a point force there, which disturbs the stresses around it
(a traction-only body held at one particle: ~4 % of the peak, issue 22). The reaction of
every constraint is f_int(u) - f_ext on its DOFs (:func:`dem_static.forces.internal_forces`),
summed over its particles; it is reported, and a constraint whose force exceeds
:data:`REACTION_RATIO` of the load scale (the sum of |force| of the applied loads and of the
wall reactions; moments over the load scale times the body's size) is named in a warning.
"""

from __future__ import annotations

import warnings

import numpy as np

from ..forces import internal_forces

#: a constraint reaction above this fraction of the load scale is warned about
REACTION_RATIO = 1e-6


def constraint_reactions(problem, sol, forces=None) -> dict:
    """{constraint name: dict(particles, Fx, Fy, M)} of the scene's point constraints (2D;
    forces in N, per radian in axisymmetric mode), with a warning for each constraint
    carrying more than :data:`REACTION_RATIO` of the load scale."""
    sources = problem.fixed_sources()
    if not sources or problem.model.dim != 2:
        return {}
    f = internal_forces(problem, sol.vector).ravel() - problem.loads
    m = problem.model
    applied = np.abs(problem.loads.reshape(-1, 3)[:, :2]).sum()
    walls = 0.0 if forces is None or forces.wall_force is None else \
        float(np.abs(forces.wall_force).sum())
    scale = applied + walls
    size = float(np.ptp(m.x, axis=0).max()) or 1.0
    out = {}
    for name, dofs in sources.items():
        comp = dofs % 3
        total = [float(f[dofs[comp == c]].sum()) for c in range(3)]
        out[name] = dict(particles=int(len(np.unique(dofs // 3))), Fx=total[0], Fy=total[1],
                         M=total[2])
        force = float(np.hypot(total[0], total[1]))
        big_f = scale > 0 and force > REACTION_RATIO * scale
        big_m = scale > 0 and abs(total[2]) > REACTION_RATIO * scale * size
        if big_f or big_m:
            what = (f"a force of {force:.3g} N ({force / scale:.2g} of the load scale "
                    f"{scale:.3g} N)" if big_f else
                    f"a moment of {abs(total[2]):.3g} N m ({abs(total[2]) / (scale * size):.2g} "
                    f"of the load scale x size)")
            warnings.warn(f"{name} carries {what}: a point constraint should only remove "
                          f"rigid modes (3-2-1: ux, uy and theta at one particle, or ux at "
                          f"one and uy at two) of a body whose loads balance; there it turns "
                          f"the imbalance into a point load that disturbs the stresses "
                          f"around it; balance the loads or support the body on an edge",
                          UserWarning, stacklevel=2)
    return out

"""The Girkmann benchmark geometry and data, exactly as ../shared/GIRKMANN.md specifies.

Coordinates (r, z) with the origin at the sphere's centre. The shell is the spherical layer
Rm - h/2 <= rho <= Rm + h/2, 0 <= phi <= alpha (phi the polar angle from the z axis); the ring is
the pentagon P_in -> B1 -> B2 -> B3 -> P_out; the cut phi = alpha is their interface.
"""

from __future__ import annotations

import math

from meshing import (Arc, Lattice, Layered, RandomSeeding, Refinement, Region, Scene, Segment,
                     SizeField)

H = 0.06                        # shell thickness (m)
ALPHA = 2 * math.pi / 9         # meridional angle of the junction (40 degrees)
RC = 15.0                       # mid-surface radius at the junction (m)
RM = RC / math.sin(ALPHA)       # mid-surface radius of the sphere (m)
RI, RO = RM - H / 2, RM + H / 2
A_RING, B_RING = 0.6, 0.5       # ring section, horizontal x vertical (m)
E, NU = 20.59e9, 0.0            # Pa, -
DENSITY, GRAVITY = 3269.0, 10.0  # kg/m^3 (shell only), m/s^2
ZC = RM * math.cos(ALPHA)
P_IN = (RI * math.sin(ALPHA), RI * math.cos(ALPHA))
P_OUT = (RO * math.sin(ALPHA), RO * math.cos(ALPHA))
R0, Z1 = P_IN[0], P_OUT[1]
Z0 = Z1 - B_RING
B1, B2, B3 = (R0, Z0), (R0 + A_RING, Z0), (R0 + A_RING, Z1)
Q_REF, M_REF = 943.65, -36.79   # Devloo et al. 2013 (N/m, Nm/m)

# math angle (from the r axis) of the junction ray and of the axis
THETA_CUT = math.pi / 2 - ALPHA
THETA_AXIS = math.pi / 2


def size_field(junction: float, far: float, rate: float = 0.15) -> SizeField:
    """Spacing ``junction`` on the cut, growing at ``rate`` up to ``far``."""
    return SizeField(far, (Refinement(P_IN, junction, rate, b=P_OUT),))


def scene(layers: int = 12, junction: float = 0.005, far: float | None = None,
          rate: float = 0.15, ring_lloyd: int = 10, seed: int = 0, ring: str = "random",
          ring_size: float | None = None, shell_rate: float | None = None,
          ring_far: float | None = None, ring_rate: float | None = None) -> Scene:
    """The Girkmann domain: a layered shell (``layers`` across) and a ring.

    Spacings (m):

    - ``junction``: the column spacing of the shell at the cut;
    - ``far``: the shell's column spacing far from the cut (default ``junction``: uniform),
      reached with the slope ``shell_rate`` (default ``rate``) of the distance to the cut;
    - the ring's spacing at the cut is ``max(junction, H / layers)`` (never finer than the
      shell's layer thickness, whose cells are mirrored into the ring); a "random" ring grows
      from it to ``ring_far`` (default ``far``) with slope ``ring_rate`` (default ``rate``)
      and is Lloyd-relaxed ``ring_lloyd`` times; a "square" or "hex" ring is a uniform
      lattice of spacing ``ring_size`` (default: the ring's spacing at the cut).

    With the present hoop law (the seed's u_r / r_i with the volume A_i r_i,
    FORMULATION.md 4) a cell's own second moment is missing from the ring's torsional
    stiffness, so the ring must stay fine (about the junction spacing) everywhere: a lattice
    ring is the accurate choice; see verification/results/girkmann_report.md.
    """
    far = junction if far is None else far
    shell_rate = rate if shell_rate is None else shell_rate
    ring_rate = rate if ring_rate is None else ring_rate
    f = size_field(junction, far, shell_rate) if far > junction else SizeField(junction)
    ring_junction = max(junction, H / layers)
    ring_far = max(far if ring_far is None else ring_far, ring_junction)
    f_ring = size_field(ring_junction, ring_far, ring_rate) if ring_far > ring_junction \
        else SizeField(ring_junction)
    shell = Region("shell", [
        Segment(P_IN, P_OUT),                                          # cut (interface)
        Arc((0.0, 0.0), RO, THETA_CUT, THETA_AXIS, "outer"),            # outer surface
        Segment((0.0, RO), (0.0, RI), "axis"),                          # symmetry axis
        Arc((0.0, 0.0), RI, THETA_AXIS, THETA_CUT, "inner"),            # inner surface
    ], seeding=Layered(layers, h=f, sides=(1, 3)))
    ring_region = Region("ring", [
        Segment(P_IN, B1, "ring_inner"),
        Segment(B1, B2, "base"),
        Segment(B2, B3, "ring_outer"),
        Segment(B3, P_OUT, "ring_top"),
        Segment(P_OUT, P_IN),                                          # cut (interface)
    ], seeding=_ring_seeding(ring, f_ring, ring_lloyd, seed, ring_size or ring_junction))
    return Scene([shell, ring_region])


def _ring_seeding(kind, f_ring, lloyd, seed, h):
    if kind == "random":
        return RandomSeeding(h=f_ring, lloyd=lloyd, seed=seed)
    if kind in ("square", "hex"):
        return Lattice(kind, h=h)
    raise ValueError(f"ring seeding must be 'random', 'square' or 'hex', got {kind!r}")

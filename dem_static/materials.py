"""Isotropic linear-elastic materials (the constants the laws derive from them are in
:mod:`dem_static.laws`). Units: SI (E in Pa, density in kg/m^3)."""

from __future__ import annotations

import math
from dataclasses import dataclass

PLANE_MODES = ("plane_strain", "plane_stress")
MODES = PLANE_MODES + ("axisymmetric",)


@dataclass(frozen=True)
class Material:
    """Young's modulus ``E`` (Pa), Poisson's ratio ``nu`` and ``density`` (kg/m^3).

    Examples
    --------
    >>> Material(210e9, 0.3).nu
    0.3
    >>> Material(1.0, 0.5)
    Traceback (most recent call last):
    ...
    ValueError: Poisson's ratio nu must be a finite number in (-1, 0.5), got 0.5
    """

    E: float
    nu: float
    density: float = 0.0

    def __post_init__(self):
        if not (_finite(self.E) and self.E > 0):
            raise ValueError(f"Young's modulus E must be a finite number > 0, got {self.E!r}")
        if not (_finite(self.nu) and -1.0 < self.nu < 0.5):
            raise ValueError(f"Poisson's ratio nu must be a finite number in (-1, 0.5), "
                             f"got {self.nu!r}")
        if not (_finite(self.density) and self.density >= 0):
            raise ValueError(f"density must be a finite number >= 0, got {self.density!r}")


def _finite(value) -> bool:
    try:
        return math.isfinite(float(value))
    except (TypeError, ValueError):
        return False

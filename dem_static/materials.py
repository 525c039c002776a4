"""Isotropic linear-elastic materials and the DEM constants derived from them.

Units: SI (E in Pa, density in kg/m^3). All functions accept scalars or numpy arrays.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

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


def spring_modulus(E, nu):
    """K_s = E/(1+nu) = 2 mu, the spring modulus of paper eq. 16.

    >>> spring_modulus(3.0, 0.5)
    2.0
    """
    return E / (1.0 + nu)


def lame_lambda(E, nu, mode="plane_strain"):
    """lambda = K_v = E nu/((1+nu)(1-2nu)) (paper eq. 17); plane stress: E nu/(1-nu^2).

    FORMULATION.md, "Elastic energy": plane stress uses lambda* in place of lambda.

    >>> float(lame_lambda(1.0, 0.25)), float(lame_lambda(1.0, 0.25, "plane_stress"))
    (0.4, 0.26666666666666666)
    """
    E, nu = np.asarray(E, float), np.asarray(nu, float)
    if mode == "plane_stress":
        return E * nu / (1.0 - nu**2)
    return E * nu / ((1.0 + nu) * (1.0 - 2.0 * nu))


def free_volume_coefficient(nu, mode="plane_strain"):
    """c in g_i = 1/(1 + d c phi_i): nu/(1-2nu), or nu/(1-nu) in plane stress (eqs. 8-12).

    >>> float(free_volume_coefficient(0.25)), float(free_volume_coefficient(0.25, "plane_stress"))
    (0.5, 0.3333333333333333)
    """
    nu = np.asarray(nu, float)
    return nu / (1.0 - nu) if mode == "plane_stress" else nu / (1.0 - 2.0 * nu)

"""The geometry error and the checked 2D point, shared by every edge type."""

from __future__ import annotations

import numpy as np


class GeometryError(ValueError):
    """A scene whose geometry cannot be tessellated; the message says where and why."""


def _point(p, what: str) -> tuple[float, float]:
    arr = np.asarray(p, dtype=float)
    if arr.shape != (2,):
        raise GeometryError(f"{what}: expected a 2D point, got {p!r}")
    if not np.all(np.isfinite(arr)):
        raise GeometryError(f"{what}: non-finite coordinate {p!r}")
    return (float(arr[0]), float(arr[1]))

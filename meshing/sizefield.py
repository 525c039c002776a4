"""Size fields h(x): the target seed spacing at every point of a scene.

A :class:`SizeField` is the spacing ``h_far`` everywhere except near refinement features
(points, segments or circular arcs), where the spacing is ``h_near`` and grows linearly with the distance d:
h(x) = min(h_far, min_k (h_k + rate_k * d_k(x))). A linear growth with slope ``rate`` makes
successive cells grow by about the factor (1 + rate): a smooth grading, the same function on
both sides of a region interface.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Refinement:
    """Spacing ``h`` on a point (``a`` only), on the segment ``a``-``b``, on the circular
    arc ``arc = (cx, cy, radius, start_angle, end_angle)`` (radians; ``a`` then unused), or
    on an edge ``curve`` with a ``distance(x)`` method (:mod:`meshing.curves`: polyline,
    ellipse, spline), growing at ``rate`` with the distance to that exact curve.

    >>> r = Refinement(None, 0.01, arc=(0.0, 0.0, 1.0, 0.0, math.pi / 2))
    >>> [round(float(d), 6) for d in r.distance(np.array([[2.0, 2.0], [0.0, -1.0]]))]
    [1.828427, 1.414214]
    """

    a: tuple[float, float] | None
    h: float
    rate: float = 0.2
    b: tuple[float, float] | None = None
    arc: tuple[float, float, float, float, float] | None = None
    curve: object = None

    def __post_init__(self):
        if not (np.isfinite(self.h) and self.h > 0):
            raise ValueError(f"refinement size must be positive, got {self.h!r}")
        if not (np.isfinite(self.rate) and self.rate >= 0):
            raise ValueError(f"refinement rate must be >= 0, got {self.rate!r}")
        if (self.a is not None) + (self.arc is not None) + (self.curve is not None) != 1:
            raise ValueError("a refinement needs a point a (and b for a segment), an arc or "
                             "a curve")

    def distance(self, x: np.ndarray) -> np.ndarray:
        if self.curve is not None:          # a polyline, ellipse or spline edge
            return self.curve.distance(np.atleast_2d(np.asarray(x, float)))
        if self.arc is not None:
            cx, cy, radius, a0, a1 = self.arc
            return arc_distance(x, (cx, cy), radius, a0, a1)
        a = np.asarray(self.a, float)
        if self.b is None:
            return np.hypot(*(x - a).T)
        return segment_distance(x, a, np.asarray(self.b, float))


def segment_distance(x: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from points ``x`` (n, 2) to the segment a-b."""
    d = b - a
    t = np.clip(((x - a) @ d) / (d @ d), 0.0, 1.0)
    return np.hypot(*(x - a - t[:, None] * d).T)


def arc_distance(x: np.ndarray, center, radius: float, start_angle: float,
                 end_angle: float) -> np.ndarray:
    """Distance from points ``x`` (n, 2) to the circular arc about ``center`` from
    ``start_angle`` to ``end_angle`` (radians, either direction): the radial distance where
    the point's angle lies within the arc's span, else the distance to the nearer end."""
    x = np.atleast_2d(np.asarray(x, float))
    c = np.asarray(center, float)
    lo, sweep = (start_angle, end_angle - start_angle) if end_angle >= start_angle else \
        (end_angle, start_angle - end_angle)
    rel = x - c
    rho = np.hypot(*rel.T)
    phi = np.mod(np.arctan2(rel[:, 1], rel[:, 0]) - lo, 2 * np.pi)
    within = phi <= sweep + 1e-14
    ends = c + radius * np.array([[np.cos(lo), np.sin(lo)],
                                  [np.cos(lo + sweep), np.sin(lo + sweep)]])
    d_end = np.minimum(np.hypot(*(x - ends[0]).T), np.hypot(*(x - ends[1]).T))
    return np.where(within, np.abs(rho - radius), d_end)


@dataclass(frozen=True)
class SizeField:
    """Graded spacing: ``h_far`` away from the ``refinements``, see module doc.

    >>> f = SizeField(0.1, [Refinement((0.0, 0.0), 0.01, rate=0.5)])
    >>> [round(float(v), 4) for v in f(np.array([[0.0, 0.0], [0.1, 0.0], [1.0, 0.0]]))]
    [0.01, 0.06, 0.1]
    """

    h_far: float
    refinements: tuple = field(default_factory=tuple)

    def __post_init__(self):
        if not (np.isfinite(self.h_far) and self.h_far > 0):
            raise ValueError(f"size field h_far must be positive, got {self.h_far!r}")
        object.__setattr__(self, "refinements", tuple(self.refinements))

    def __call__(self, x: np.ndarray) -> np.ndarray:
        x = np.atleast_2d(np.asarray(x, float))
        h = np.full(len(x), self.h_far)
        for r in self.refinements:
            h = np.minimum(h, r.h + r.rate * r.distance(x))
        return h

    @property
    def h_min(self) -> float:
        return min([self.h_far] + [r.h for r in self.refinements])

    @property
    def lipschitz(self) -> float:
        """A bound on the slope |grad h| (the largest refinement rate): what the random
        seeding's quadtree pruning and the particle-count estimate rely on; a field that
        grades otherwise (a subclass) must override it."""
        return max([0.0] + [float(r.rate) for r in self.refinements])


def as_size_field(h) -> SizeField:
    """A float becomes a uniform field; a SizeField passes through."""
    if isinstance(h, SizeField):
        return h
    if callable(h):
        raise TypeError("a size field must be a number or a SizeField")
    return SizeField(float(h))

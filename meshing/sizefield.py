"""Size fields h(x): the target seed spacing at every point of a scene.

A :class:`SizeField` is the spacing ``h_far`` everywhere except near refinement features
(points or segments), where the spacing is ``h_near`` and grows linearly with the distance d:
h(x) = min(h_far, min_k (h_k + rate_k * d_k(x))). A linear growth with slope ``rate`` makes
successive cells grow by about the factor (1 + rate): a smooth grading, the same function on
both sides of a region interface.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Refinement:
    """Spacing ``h`` on a point (``a`` only) or on the segment ``a``-``b``, growing at ``rate``."""

    a: tuple[float, float]
    h: float
    rate: float = 0.2
    b: tuple[float, float] | None = None

    def __post_init__(self):
        if not (np.isfinite(self.h) and self.h > 0):
            raise ValueError(f"refinement size must be positive, got {self.h!r}")
        if not (np.isfinite(self.rate) and self.rate >= 0):
            raise ValueError(f"refinement rate must be >= 0, got {self.rate!r}")

    def distance(self, x: np.ndarray) -> np.ndarray:
        a = np.asarray(self.a, float)
        if self.b is None:
            return np.hypot(*(x - a).T)
        return segment_distance(x, a, np.asarray(self.b, float))


def segment_distance(x: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from points ``x`` (n, 2) to the segment a-b."""
    d = b - a
    t = np.clip(((x - a) @ d) / (d @ d), 0.0, 1.0)
    return np.hypot(*(x - a - t[:, None] * d).T)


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


def as_size_field(h) -> SizeField:
    """A float becomes a uniform field; a SizeField passes through."""
    if isinstance(h, SizeField):
        return h
    if callable(h):
        raise TypeError("a size field must be a number or a SizeField")
    return SizeField(float(h))

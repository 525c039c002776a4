"""Edges beyond segments and circular arcs: polylines, elliptic arcs and cubic splines.

All three follow the edge interface of :mod:`meshing.geometry` (``start``, ``end``,
``length``, ``points(t)`` for parameters t in [0, 1], ``breakpoints``, ``reversed``,
``same_curve``) and carry one tag for the whole curve.

- :class:`Polyline`: straight pieces through given points; its vertices are always chord end
  points (the curve *is* its pieces), the parameter is the arc length fraction.
- :class:`Ellipse` and :class:`Spline` are exact curves, like :class:`~meshing.geometry.Arc`:
  they become chords only when a region polygon is built (about one chord per local spacing,
  or the boundary row's bisectors with conforming seeding), and :meth:`distance` is the exact
  distance to the curve (a dense sampling, then Newton steps on the foot point), used by size
  field refinements.
"""

from __future__ import annotations

import math

import numpy as np

#: samples per curve for its length, its sampled distance and parameter inversions
SAMPLES = 4096


def _as_points(points, what: str, minimum: int = 2) -> np.ndarray:
    from .points import GeometryError
    try:
        p = np.asarray(points, dtype=float)
    except (TypeError, ValueError):
        raise GeometryError(f"{what}: expected a list of 2D points") from None
    if p.ndim != 2 or p.shape[1] != 2 or len(p) < minimum:
        raise GeometryError(f"{what}: expected at least {minimum} points [x, y]")
    if not np.all(np.isfinite(p)):
        k = int(np.flatnonzero(~np.all(np.isfinite(p), 1))[0])
        raise GeometryError(f"{what}: point {k} has a non-finite coordinate")
    return p


class Polyline:
    """Straight pieces through ``points`` (n >= 2), one ``tag`` for all of them.

    The parameter t runs with the arc length, t = 0 at ``points[0]`` and 1 at ``points[-1]``;
    a polyline whose last point is its first is a closed loop by itself."""

    curved = False

    def __init__(self, points, tag: str | None = None):
        from .points import GeometryError
        p = _as_points(points, "polyline points")
        step = np.hypot(*np.diff(p, axis=0).T)
        if np.any(step == 0):
            k = int(np.flatnonzero(step == 0)[0])
            raise GeometryError(f"polyline points {k} and {k + 1} coincide")
        self.xy = p
        self.tag = tag
        self._cum = np.r_[0.0, np.cumsum(step)]

    def __repr__(self):
        return f"Polyline({len(self.xy)} points, tag={self.tag!r})"

    @property
    def start(self) -> tuple[float, float]:
        return (float(self.xy[0, 0]), float(self.xy[0, 1]))

    @property
    def end(self) -> tuple[float, float]:
        return (float(self.xy[-1, 0]), float(self.xy[-1, 1]))

    @property
    def length(self) -> float:
        return float(self._cum[-1])

    @property
    def vertex_params(self) -> np.ndarray:
        """Parameters of the vertices (always chord end points)."""
        return self._cum / self._cum[-1]

    def points(self, t: np.ndarray) -> np.ndarray:
        s = np.asarray(t, dtype=float) * self._cum[-1]
        return np.stack([np.interp(s, self._cum, self.xy[:, 0]),
                         np.interp(s, self._cum, self.xy[:, 1])], 1)

    def breakpoints(self, chord_tol: float) -> np.ndarray:
        return self.vertex_params

    def reversed(self) -> "Polyline":
        return Polyline(self.xy[::-1], self.tag)

    def same_curve(self, other, tol: float) -> bool:
        if not isinstance(other, Polyline) or len(other.xy) != len(self.xy):
            return False
        d = np.abs(self.xy - other.xy).max()
        r = np.abs(self.xy - other.xy[::-1]).max()
        return bool(min(d, r) < tol)

    def distance(self, x: np.ndarray) -> np.ndarray:
        """Distance from points ``x`` (n, 2) to the pieces (shapely, vectorised)."""
        import shapely
        line = shapely.linestrings(self.xy)
        return shapely.distance(line, shapely.points(np.atleast_2d(x)))


class _ParamCurve:
    """A smooth curve c(u), u in [u0, u1]; subclasses give ``_eval(u, order)``."""

    curved = True

    def _setup(self):
        u = np.linspace(self._u0, self._u1, SAMPLES + 1)
        p = self._eval(u, 0)
        step = np.hypot(*np.diff(p, axis=0).T)
        # Simpson on the speed for the length (exact to round-off on smooth curves)
        mid = self._eval(0.5 * (u[1:] + u[:-1]), 1)
        ends = np.hypot(*self._eval(u, 1).T)
        du = np.diff(u)
        seg = du / 6 * (ends[:-1] + 4 * np.hypot(*mid.T) + ends[1:])
        self._length = float(abs(seg.sum()))
        self._u_samp, self._p_samp = u, p
        self._cum = np.r_[0.0, np.cumsum(np.abs(seg))]
        if np.any(step == 0):
            from .points import GeometryError
            raise GeometryError(f"{type(self).__name__.lower()}: degenerate (zero-speed) curve")

    @property
    def start(self) -> tuple[float, float]:
        return tuple(float(v) for v in self.points(np.array([0.0]))[0])

    @property
    def end(self) -> tuple[float, float]:
        return tuple(float(v) for v in self.points(np.array([1.0]))[0])

    @property
    def length(self) -> float:
        return self._length

    def _u(self, t):
        return self._u0 + np.asarray(t, dtype=float) * (self._u1 - self._u0)

    def points(self, t: np.ndarray) -> np.ndarray:
        """Points at parameters ``t`` in [0, 1] (the curve's own parameter, scaled)."""
        return self._eval(self._u(t), 0)

    def breakpoints(self, chord_tol: float) -> np.ndarray:
        """Uniform arc-length parameters whose chords have sagitta at most ``chord_tol``
        (bounded through the largest curvature)."""
        kappa = float(np.max(self.curvature(np.linspace(0, 1, 513))))
        if kappa <= 0:
            return np.array([0.0, 1.0])
        r = 1.0 / kappa
        max_step = 2 * r * math.acos(max(-1.0, 1 - chord_tol / r))
        n = max(1, math.ceil(self._length / max_step - 1e-12))
        return self.params_at_length(np.linspace(0.0, 1.0, n + 1))

    @property
    def total_turn(self) -> float:
        """The total turning of the tangent (radians, absolute)."""
        d = self._eval(self._u_samp, 1)
        ang = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
        return float(np.sum(np.abs(np.diff(ang))))

    def params_at_length(self, frac: np.ndarray) -> np.ndarray:
        """Parameters t at the arc-length fractions ``frac``."""
        u = np.interp(np.asarray(frac) * self._cum[-1], self._cum, self._u_samp)
        return (u - self._u0) / (self._u1 - self._u0)

    def curvature(self, t: np.ndarray) -> np.ndarray:
        u = self._u(t)
        d1, d2 = self._eval(u, 1), self._eval(u, 2)
        cross = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]
        return np.abs(cross) / np.hypot(*d1.T) ** 3

    def distance(self, x: np.ndarray) -> np.ndarray:
        """Exact distance from points ``x`` (n, 2) to the curve: nearest sample, then Newton
        steps on (c(u) - x) . c'(u) = 0, u kept in the curve's range."""
        from scipy.spatial import cKDTree
        x = np.atleast_2d(np.asarray(x, float))
        tree = getattr(self, "_tree", None)
        if tree is None:
            tree = self._tree = cKDTree(self._p_samp)
        _, k = tree.query(x)
        u = self._u_samp[k]
        lo, hi = min(self._u0, self._u1), max(self._u0, self._u1)
        du = abs(self._u_samp[1] - self._u_samp[0])
        for _ in range(8):
            c, d1, d2 = self._eval(u, 0), self._eval(u, 1), self._eval(u, 2)
            w = c - x
            g = np.einsum("ij,ij->i", w, d1)
            h = np.einsum("ij,ij->i", d1, d1) + np.einsum("ij,ij->i", w, d2)
            step = np.where(h > 0, -g / np.where(h > 0, h, 1.0), 0.0)
            u = np.clip(u + np.clip(step, -du, du), lo, hi)
        d = np.hypot(*(self._eval(u, 0) - x).T)
        ends = np.stack([np.hypot(*(x - np.asarray(self.start)).T),
                         np.hypot(*(x - np.asarray(self.end)).T)], 1).min(1)
        return np.minimum(d, ends)


class Ellipse(_ParamCurve):
    """Elliptic arc about ``center`` with semi-axes ``a`` (along the direction
    ``rotation``) and ``b``, from the parametric angle ``start_angle`` to ``end_angle``
    (radians; the point at angle u is center + R(rotation) (a cos u, b sin u); end < start
    runs clockwise; a full turn is a closed loop by itself)."""

    def __init__(self, center, a: float, b: float, rotation: float = 0.0,
                 start_angle: float = 0.0, end_angle: float = 2 * math.pi,
                 tag: str | None = None):
        from .points import GeometryError, _point
        self.center = _point(center, "ellipse centre")
        for name, v in (("a", a), ("b", b), ("rotation", rotation),
                        ("start_angle", start_angle), ("end_angle", end_angle)):
            if not np.isfinite(v):
                raise GeometryError(f"ellipse {name}: non-finite value {v!r}")
        if a <= 0 or b <= 0:
            raise GeometryError(f"ellipse semi-axes must be positive, got a = {a:g}, b = {b:g}")
        if not 0 < abs(end_angle - start_angle) <= 2 * math.pi + 1e-12:
            raise GeometryError("ellipse must sweep a non-zero angle of at most a full turn")
        self.a, self.b, self.rotation = float(a), float(b), float(rotation)
        self.start_angle, self.end_angle = float(start_angle), float(end_angle)
        self.tag = tag
        self._u0, self._u1 = self.start_angle, self.end_angle
        self._setup()

    def __repr__(self):
        return (f"Ellipse(center={self.center}, a={self.a:g}, b={self.b:g}, "
                f"rotation={self.rotation:g}, tag={self.tag!r})")

    def _eval(self, u, order):
        u = np.asarray(u, float)
        cu, su = np.cos(u), np.sin(u)
        if order == 0:
            loc = np.stack([self.a * cu, self.b * su], 1)
        elif order == 1:
            loc = np.stack([-self.a * su, self.b * cu], 1)
        else:
            loc = np.stack([-self.a * cu, -self.b * su], 1)
        c, s = math.cos(self.rotation), math.sin(self.rotation)
        out = np.stack([c * loc[:, 0] - s * loc[:, 1], s * loc[:, 0] + c * loc[:, 1]], 1)
        return out + np.asarray(self.center) if order == 0 else out

    def reversed(self) -> "Ellipse":
        return Ellipse(self.center, self.a, self.b, self.rotation, self.end_angle,
                       self.start_angle, self.tag)

    def same_curve(self, other, tol: float) -> bool:
        if not isinstance(other, Ellipse):
            return False
        mid = math.dist(self.points(np.array([0.5]))[0], other.points(np.array([0.5]))[0])
        ends = ((math.dist(self.start, other.start) < tol and math.dist(self.end, other.end) < tol)
                or (math.dist(self.start, other.end) < tol
                    and math.dist(self.end, other.start) < tol))
        return bool(ends and mid < tol and abs(self.length - other.length) < tol)


class Spline(_ParamCurve):
    """Interpolating cubic spline through ``points`` (n >= 3), parametrised by the
    cumulative chord length; closed (periodic) when the last point is the first, else with
    natural end conditions."""

    def __init__(self, points, tag: str | None = None):
        from scipy.interpolate import CubicSpline

        from .points import GeometryError
        p = _as_points(points, "spline points", 3)
        step = np.hypot(*np.diff(p, axis=0).T)
        if np.any(step == 0):
            k = int(np.flatnonzero(step == 0)[0])
            raise GeometryError(f"spline points {k} and {k + 1} coincide")
        self.xy, self.tag = p, tag
        s = np.r_[0.0, np.cumsum(step)]
        closed = bool(np.all(p[0] == p[-1]))
        self.closed = closed
        self._spline = CubicSpline(s, p, bc_type="periodic" if closed else "natural")
        self._u0, self._u1 = 0.0, float(s[-1])
        self._setup()

    def __repr__(self):
        return f"Spline({len(self.xy)} points, tag={self.tag!r})"

    def _eval(self, u, order):
        return self._spline(np.clip(np.asarray(u, float), self._u0, self._u1), order)

    def reversed(self) -> "Spline":
        return Spline(self.xy[::-1], self.tag)

    def same_curve(self, other, tol: float) -> bool:
        if not isinstance(other, Spline) or len(other.xy) != len(self.xy):
            return False
        return bool(min(np.abs(self.xy - other.xy).max(),
                        np.abs(self.xy - other.xy[::-1]).max()) < tol)

"""Scene geometry: regions bounded by straight segments and circular arcs, with edge tags.

A :class:`Scene` is a list of named :class:`Region` objects. Each region is one closed loop of
edges (:class:`Segment`, :class:`Arc`) given in order; every edge carries a tag ("inner",
"axis", "base", ...) except edges shared with another region, which are found automatically
and tagged ``"A|B"`` (region names in scene order). Arcs are exact here; they become chords
only in :meth:`Scene.region_polygon`, with a stated chord tolerance (the largest sagitta).

Validation raises :class:`GeometryError` naming the region, the edge and the problem: open
loops, self-intersections, zero area, overlapping regions, gaps or partial overlaps between
regions, untagged outer edges, bad tag strings and non-finite coordinates.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np
import shapely

from .points import GeometryError, _point


def _xy(p) -> str:
    """A point as ``(x, y)`` in plain numbers (no numpy repr), 6 significant digits."""
    return f"({float(p[0]):.6g}, {float(p[1]):.6g})"


def _clean_reason(reason: str) -> str:
    """GEOS's validity reason with its coordinates shortened."""
    import re
    return re.sub(r"-?\d+\.\d{7,}(e-?\d+)?", lambda m: f"{float(m.group()):.6g}", reason)


def _loop_signed_area(loop) -> float:
    """The signed area of a closed loop of edges: the sum of :func:`_signed_area`, its
    segments in one array sum."""
    seg = [e for e in loop if type(e) is Segment]
    rest = [e for e in loop if type(e) is not Segment]
    total = sum(_signed_area(e) for e in rest)
    if seg:
        a = np.array([e.start for e in seg], float).reshape(-1, 2)
        b = np.array([e.end for e in seg], float).reshape(-1, 2)
        total += 0.5 * float(np.sum(a[:, 0] * b[:, 1] - b[:, 0] * a[:, 1]))
    return total


def _signed_area(e) -> float:
    """The integral of (x dy - y dx) / 2 along edge ``e`` (exact for segments, arcs and
    polylines; Simpson on the dense sampling for ellipses and splines)."""
    if isinstance(e, Segment):
        (x0, y0), (x1, y1) = e.start, e.end
        return 0.5 * (x0 * y1 - x1 * y0)
    if isinstance(e, Arc):
        cx, cy = e.center
        r, a0, a1 = e.radius, e.start_angle, e.end_angle
        return 0.5 * (r * r * (a1 - a0) + cx * r * (math.sin(a1) - math.sin(a0))
                      - cy * r * (math.cos(a1) - math.cos(a0)))
    if isinstance(e, Polyline):
        x, y = e.xy[:, 0], e.xy[:, 1]
        return 0.5 * float(np.sum(x[:-1] * y[1:] - x[1:] * y[:-1]))
    u = np.linspace(e._u0, e._u1, 2 * 2048 + 1)
    p, d = e._eval(u, 0), e._eval(u, 1)
    f = 0.5 * (p[:, 0] * d[:, 1] - p[:, 1] * d[:, 0])
    return float((u[1] - u[0]) / 3 * (f[0] + f[-1] + 4 * f[1:-1:2].sum() + 2 * f[2:-1:2].sum()))


def _loop_turns(curve) -> float:
    """Signed area enclosed by a closed one-edge loop (its orientation)."""
    p = curve.points(np.linspace(0, 1, 65))[:-1]
    return float(np.sign(np.sum(p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1])))


@dataclass(frozen=True)
class Segment:
    """Straight edge from ``start`` to ``end``."""

    start: tuple[float, float]
    end: tuple[float, float]
    tag: str | None = None

    def __post_init__(self):
        object.__setattr__(self, "start", _point(self.start, "segment start"))
        object.__setattr__(self, "end", _point(self.end, "segment end"))

    @classmethod
    def _checked(cls, start: tuple, end: tuple, tag) -> "Segment":
        """A segment between points already checked (tuples of two finite floats)."""
        seg = object.__new__(cls)
        object.__setattr__(seg, "start", start)
        object.__setattr__(seg, "end", end)
        object.__setattr__(seg, "tag", tag)
        return seg

    @property
    def length(self) -> float:
        return math.dist(self.start, self.end)

    def points(self, t: np.ndarray) -> np.ndarray:
        """Points at parameters ``t`` in [0, 1]."""
        t = np.asarray(t, dtype=float)[:, None]
        return (1 - t) * np.asarray(self.start) + t * np.asarray(self.end)

    def breakpoints(self, chord_tol: float) -> np.ndarray:
        return np.array([0.0, 1.0])

    def reversed(self) -> "Segment":
        return Segment(self.end, self.start, self.tag)

    def same_curve(self, other, tol: float) -> bool:
        """True if ``other`` is this segment, possibly reversed."""
        if not isinstance(other, Segment):
            return False
        a, b = np.asarray(self.start), np.asarray(self.end)
        c, d = np.asarray(other.start), np.asarray(other.end)
        return bool((np.hypot(*(a - c)) < tol and np.hypot(*(b - d)) < tol)
                    or (np.hypot(*(a - d)) < tol and np.hypot(*(b - c)) < tol))


@dataclass(frozen=True)
class Arc:
    """Circular arc about ``center`` of ``radius`` from ``start_angle`` to ``end_angle``.

    Angles in radians from the x axis, counter-clockwise positive; ``end_angle <
    start_angle`` runs clockwise. Its sub-division into chords happens in
    :meth:`Scene.region_polygon`.
    """

    center: tuple[float, float]
    radius: float
    start_angle: float
    end_angle: float
    tag: str | None = None

    def __post_init__(self):
        object.__setattr__(self, "center", _point(self.center, "arc centre"))
        for name in ("radius", "start_angle", "end_angle"):
            v = getattr(self, name)
            if not np.isfinite(v):
                raise GeometryError(f"arc {name}: non-finite value {v!r}")
            object.__setattr__(self, name, float(v))
        if self.radius <= 0:
            raise GeometryError(f"arc radius must be positive, got {self.radius}")
        if abs(self.end_angle - self.start_angle) > 2 * math.pi + 1e-12:
            raise GeometryError("arc spans more than a full turn")

    @property
    def sweep(self) -> float:
        return self.end_angle - self.start_angle

    @property
    def length(self) -> float:
        return self.radius * abs(self.sweep)

    @property
    def start(self) -> tuple[float, float]:
        return tuple(self.points(np.array([0.0]))[0])

    @property
    def end(self) -> tuple[float, float]:
        return tuple(self.points(np.array([1.0]))[0])

    def points(self, t: np.ndarray) -> np.ndarray:
        ang = self.start_angle + np.asarray(t, dtype=float) * self.sweep
        return np.asarray(self.center) + self.radius * np.stack([np.cos(ang), np.sin(ang)], 1)

    def breakpoints(self, chord_tol: float) -> np.ndarray:
        """Uniform parameters whose chords have sagitta at most ``chord_tol``."""
        # sagitta of a chord spanning d_theta: r (1 - cos(d_theta/2))
        max_dt = 2 * math.acos(max(-1.0, 1 - chord_tol / self.radius))
        n = max(1, math.ceil(abs(self.sweep) / max_dt - 1e-12))
        return np.linspace(0.0, 1.0, n + 1)

    def reversed(self) -> "Arc":
        return Arc(self.center, self.radius, self.end_angle, self.start_angle, self.tag)

    def same_curve(self, other, tol: float) -> bool:
        """True if ``other`` is this arc, possibly reversed: same circle, same end points and
        the same midpoint (two half circles between one pair of points are different arcs)."""
        if not isinstance(other, Arc):
            return False
        if math.dist(self.center, other.center) > tol or abs(self.radius - other.radius) > tol:
            return False
        a, b = np.asarray(self.start), np.asarray(self.end)
        c, d = np.asarray(other.start), np.asarray(other.end)
        ends = ((np.hypot(*(a - c)) < tol and np.hypot(*(b - d)) < tol)
                or (np.hypot(*(a - d)) < tol and np.hypot(*(b - c)) < tol))
        mid = math.dist(self.points(np.array([0.5]))[0], other.points(np.array([0.5]))[0])
        return bool(ends and mid < tol)


from .curves import Ellipse, Polyline, Spline  # noqa: E402

Edge = Segment | Arc | Polyline | Ellipse | Spline
EDGE_TYPES = (Segment, Arc, Polyline, Ellipse, Spline)


def is_curved(curve) -> bool:
    """True for the exact curved edges (arcs, ellipses, splines): cut into chords by the
    chord rule, refused as interfaces."""
    return isinstance(curve, Arc) or getattr(curve, "curved", False)

#: No chord turns by more than this (radians), whatever the spacing: a safeguard for arcs
#: smaller than the spacing.
MAX_CHORD_ANGLE = math.pi / 6

#: The default chord rule (:func:`meshing.tessellate` with ``chord_tol=None``): an arc is cut
#: into chords of about CHORDS_PER_SPACING x the local spacing h (measured along the arc from
#: the size field), i.e. about one chord per boundary cell; seedings that place their own
#: breakpoints on an arc (layered, conforming: the bisectors of their boundary row) get
#: exactly those. A fixed sagitta tolerance instead (the old default 1e-3 h) splits each
#: boundary cell's face into several chords when h is small (the sagitta of a chord of length
#: h is h^2 / 8R, shrinking like h^2), which breaks convergence
#: (verification/results/curved_study.md).
CHORDS_PER_SPACING = 1.0


def size_breakpoints(curve: "Arc", size, chords_per_spacing: float = CHORDS_PER_SPACING,
                     samples: int = 2000) -> np.ndarray:
    """Parameters along ``curve`` cutting it into chords of about the local spacing
    ``size(x) / chords_per_spacing`` (equal steps of the integral of ds / h)."""
    s = np.linspace(0.0, 1.0, samples + 1)
    mid = curve.points(0.5 * (s[1:] + s[:-1]))
    h = np.asarray(size(mid), float) / chords_per_spacing
    if isinstance(curve, Arc):       # uniform speed
        ds = curve.length / samples
    else:                            # ellipses, splines: the sampled speed
        ds = np.hypot(*np.diff(curve.points(s), axis=0).T)
    cum = np.r_[0.0, np.cumsum(ds / h)]
    m = max(1, int(round(cum[-1])))
    return np.interp(np.arange(1, m) * cum[-1] / m, cum, s)


def polygon(points: Sequence, tags: Sequence[str | None] | str) -> list[Segment]:
    """Closed loop of segments through ``points``; ``tags[k]`` tags the edge from point k."""
    arr = np.asarray(points, dtype=float) if len(points) else np.zeros((0, 2))
    if arr.ndim != 2 or arr.shape[1] != 2 or not np.all(np.isfinite(arr)):
        pts = [_point(p, f"polygon point {k}") for k, p in enumerate(points)]
    else:                      # checked at once: tuples of Python floats, as _point gives
        pts = list(map(tuple, arr.tolist()))
    if isinstance(tags, str) or tags is None:
        tags = [tags] * len(pts)
    if len(tags) != len(pts):
        raise GeometryError(f"polygon: {len(pts)} points but {len(tags)} tags")
    n = len(pts)
    return [Segment._checked(pts[k], pts[(k + 1) % n], tags[k]) for k in range(n)]


def rectangle(x0: float, y0: float, x1: float, y1: float,
              tags: Sequence[str | None] = ("bottom", "right", "top", "left")) -> list[Segment]:
    """Axis-aligned rectangle [x0, x1] x [y0, y1], edges bottom, right, top, left."""
    return polygon([(x0, y0), (x1, y0), (x1, y1), (x0, y1)], tags)


@dataclass
class Region:
    """A named region: a closed outer loop of edges, any number of holes (each a closed loop
    of edges), and the seeding that fills it.

    A loop may be a single closed edge (a full-turn :class:`Arc` or :class:`Ellipse`, a
    :class:`Polyline` or :class:`Spline` ending where it starts). Holes are tagged like
    outer edges; a hole edge shared with a region inside it (an inclusion) is an interface.
    """

    name: str
    edges: list
    seeding: Any = None
    holes: list = field(default_factory=list)

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name or "|" in self.name:
            raise GeometryError(f"region name must be a non-empty string without '|', "
                                f"got {self.name!r}")
        self.edges = list(self.edges)
        self.holes = [list(h) for h in self.holes]
        for loop, where in zip(self.loops, self._loop_names()):
            if len(loop) < 1:
                raise GeometryError(f"region {self.name!r}, {where or 'boundary, '}no edges")
            for k, e in enumerate(loop):
                if not isinstance(e, EDGE_TYPES):
                    raise GeometryError(f"region {self.name!r}, {where}edge {k}: expected "
                                        f"Segment, Arc, Polyline, Ellipse or Spline, got "
                                        f"{type(e).__name__}")
                if e.tag is not None and (not isinstance(e.tag, str) or not e.tag
                                          or "|" in e.tag):
                    raise GeometryError(f"region {self.name!r}, {where}edge {k}: tag must be "
                                        f"a non-empty string without '|', got {e.tag!r}")
            if len(loop) == 1 and math.dist(loop[0].start, loop[0].end) > \
                    1e-9 * max(loop[0].length, 1e-300):
                raise GeometryError(f"region {self.name!r}{', ' + where[:-2] if where else ''}: "
                                    f"a closed boundary of one "
                                    f"edge must end where it starts (a full circle: one arc "
                                    f"of 360 deg)")

    def _loop_names(self) -> list[str]:
        return [""] + [f"hole {j}, " for j in range(len(self.holes))]

    @property
    def loops(self) -> list[list]:
        """The outer loop, then the holes."""
        return [self.edges] + self.holes

    @property
    def all_edges(self) -> list:
        """Every edge, outer loop first then the holes in order (the order of
        :attr:`Scene.region_edges`)."""
        return [e for loop in self.loops for e in loop]

    @property
    def loop_of_edge(self) -> np.ndarray:
        """Loop number (0 outer, 1 + j hole j) of every edge of :attr:`all_edges`."""
        return np.repeat(np.arange(len(self.loops)), [len(lp) for lp in self.loops])

    def edge_name(self, k: int) -> str:
        """``edge 3`` or ``hole 1, edge 0`` for edge ``k`` of :attr:`all_edges`."""
        j = int(self.loop_of_edge[k])
        first = sum(len(lp) for lp in self.loops[:j])
        return f"{self._loop_names()[j]}edge {k - first}"


@dataclass
class RegionPolygon:
    """A region's boundary as closed rings of straight pieces: the outer ring
    counter-clockwise, then one clockwise ring per hole (the region left of every piece)."""

    name: str
    xy: np.ndarray          # (P, 2) vertices of the rings, outer CCW then holes CW, not closed
    piece_edge: np.ndarray  # (P,) edge index (in Scene.edges) of piece k (xy[k] -> next)
    polygon: Any            # shapely Polygon (with interiors for the holes)
    rings: np.ndarray | None = None   # (R + 1,) ring offsets into xy; None: one ring

    def __post_init__(self):
        if self.rings is None:
            self.rings = np.array([0, len(self.xy)])

    @property
    def piece_start(self) -> np.ndarray:
        return self.xy

    @property
    def piece_end(self) -> np.ndarray:
        return self.xy[self.next_vertex]

    @property
    def next_vertex(self) -> np.ndarray:
        """Index of the vertex after each vertex, within its ring."""
        nxt = np.arange(1, len(self.xy) + 1)
        nxt[self.rings[1:] - 1] = self.rings[:-1]
        return nxt


@dataclass
class SceneEdge:
    """One geometric edge of the scene (an interface is stored once, for both regions)."""

    curve: Edge
    tag: str
    regions: tuple[int, ...]   # one region for an outer edge, two for an interface

    @property
    def is_interface(self) -> bool:
        return len(self.regions) == 2


class Scene:
    """Regions, validated, with their interfaces found (``"A|B"`` tags).

    Parameters
    ----------
    regions : list of Region
    chord_tol : float, optional
        Largest sagitta allowed when an arc is replaced by chords; default (None) the chord
        rule of :func:`meshing.tessellate`: about one chord per local spacing
        (:data:`CHORDS_PER_SPACING`).
    tol : float, optional
        Coordinate tolerance for matching edge end points, default 1e-9 times the
        scene's size.
    """

    def __init__(self, regions: Sequence[Region], chord_tol: float | None = None,
                 tol: float | None = None):
        self.regions = list(regions)
        if not self.regions:
            raise GeometryError("a scene needs at least one region")
        names = [r.name for r in self.regions]
        dup = {n for n in names if names.count(n) > 1}
        if dup:
            raise GeometryError(f"duplicate region names: {sorted(dup)}")
        ends, extra = [], []
        for r in self.regions:
            for e in r.all_edges:
                if type(e) is Segment or (isinstance(e, Arc) and
                                          abs(e.sweep) < 2 * math.pi - 1e-9):
                    ends.append(e.start)
                    ends.append(e.end)
                elif isinstance(e, Polyline):
                    extra.append(e.xy)
                else:        # ellipses, splines, full circles: their extent
                    extra.append(e.points(np.linspace(0, 1, 65)))
        pts = np.concatenate([np.array(ends, float).reshape(-1, 2)] + extra)
        self.size = float(np.ptp(pts, axis=0).max()) or 1.0
        self.tol = tol if tol is not None else 1e-9 * self.size
        if chord_tol is not None and not (np.isfinite(chord_tol) and chord_tol > 0):
            raise GeometryError(f"chord_tol must be positive and finite, got {chord_tol!r}")
        self.chord_tol = chord_tol
        for r in self.regions:
            self._check_closed(r)
        self._find_edges()
        #: per scene edge: True for an interface (two regions)
        self.interface = np.fromiter((len(se.regions) == 2 for se in self.edges), bool,
                                     len(self.edges))
        #: per scene edge: True for a plain :class:`Segment`
        self.straight = np.fromiter((type(se.curve) is Segment for se in self.edges), bool,
                                    len(self.edges))
        self._check_regions()

    # ------------------------------------------------------------ validation
    def _check_closed(self, region: Region) -> None:
        for loop, where in zip(region.loops, region._loop_names()):
            n = len(loop)
            start = np.array([e.start for e in loop], float).reshape(n, 2)
            end = np.array([e.end for e in loop], float).reshape(n, 2)
            gap = np.hypot(*(end - np.roll(start, -1, axis=0)).T)
            seg = np.fromiter((type(e) is Segment for e in loop), bool, n)
            length = np.hypot(*(end - start).T)
            for k in np.flatnonzero(~seg).tolist():
                length[k] = loop[k].length
            # the first edge that fails either check, the gap to the next edge first
            bad = np.flatnonzero((gap > self.tol) | (length <= self.tol))
            if not len(bad):
                continue
            k = int(bad[0])
            e, nxt = loop[k], loop[(k + 1) % n]
            if gap[k] > self.tol:
                what = f"region {region.name!r}" + (f", {where[:-2]}," if where else "")
                raise GeometryError(
                    f"{what} is open: edge {k} ends at {_xy(e.end)} but edge "
                    f"{(k + 1) % n} starts at {_xy(nxt.start)} (gap {gap[k]:.3g})")
            raise GeometryError(f"region {region.name!r}, {where}edge {k} has zero "
                                f"length")

    def _find_edges(self) -> None:
        """Pair identical edges of different regions into interfaces, tag the rest.

        Candidate pairs are edges whose midpoints coincide (a k-d tree on them, so the cost
        is linear in the number of edges), checked with ``same_curve``; each edge is matched
        with the first unmatched identical edge of an earlier region."""
        from scipy.spatial import cKDTree
        flat = [(ri, k, e) for ri, r in enumerate(self.regions)
                for k, e in enumerate(r.all_edges)]
        n = len(flat)
        curves = [f[2] for f in flat]
        seg = np.fromiter((type(e) is Segment for e in curves), bool, n)
        key = np.empty((n, 2))          # midpoints: identical edges share it
        if seg.any():
            ks = np.flatnonzero(seg).tolist()
            key[seg] = 0.5 * (np.array([curves[k].start for k in ks], float) +
                              np.array([curves[k].end for k in ks], float))
        for k in np.flatnonzero(~seg).tolist():
            key[k] = curves[k].points(np.array([0.5]))[0]
        reg = np.array([f[0] for f in flat], dtype=np.int64)
        pairs = cKDTree(key).query_pairs(2 * self.tol, p=np.inf, output_type="ndarray") \
            if n > 1 else np.zeros((0, 2), np.int64)
        pairs = pairs[reg[pairs[:, 0]] != reg[pairs[:, 1]]] if len(pairs) else pairs
        partner = {}
        if len(pairs):
            pairs = np.sort(pairs, axis=1)
            pairs = pairs[np.lexsort((pairs[:, 0], pairs[:, 1]))]
            taken = set()
            for i, j in pairs.tolist():
                if j in partner or i in taken or i in partner:
                    continue
                if flat[i][2].same_curve(flat[j][2], self.tol):
                    partner[j] = i
                    taken.add(i)
        # every edge without an identical edge of an earlier region is a scene edge
        second = np.zeros(n, bool)
        second[list(partner)] = True
        first = np.flatnonzero(~second)
        scene_of = np.empty(n, np.int64)
        scene_of[first] = np.arange(len(first))
        self.edges: list[SceneEdge] = [SceneEdge(curves[m], curves[m].tag, (int(reg[m]),))
                                       for m in first.tolist()]
        rev = np.zeros(n, bool)
        for m in sorted(partner):
            ri, e = flat[m][0], flat[m][2]
            si = int(scene_of[partner[m]])
            se = self.edges[si]
            other = self.regions[se.regions[0]]
            se.regions = (se.regions[0], ri)
            se.tag = f"{other.name}|{self.regions[ri].name}"
            rev[m] = math.dist(se.curve.start, e.start) > self.tol or (
                math.dist(se.curve.start, se.curve.end) <= self.tol and
                _loop_turns(se.curve) != _loop_turns(e))
            scene_of[m] = si
        bounds = np.r_[0, np.cumsum([len(r.all_edges) for r in self.regions])]
        self.region_edges: list[list[tuple[int, bool]]] = [
            list(zip(scene_of[bounds[ri]:bounds[ri + 1]].tolist(),
                     rev[bounds[ri]:bounds[ri + 1]].tolist()))
            for ri in range(len(self.regions))]
        shared = np.zeros(len(self.edges), bool)
        shared[scene_of[second]] = True
        untagged = np.flatnonzero(~shared[scene_of] &
                                  np.fromiter((e.tag is None for e in curves), bool, n))
        if len(untagged):
            ri, k, _ = flat[int(untagged[0])]
            raise GeometryError(
                f"region {self.regions[ri].name!r}, {self.regions[ri].edge_name(k)} has no "
                f"tag and is not shared with another region")
        for si in np.flatnonzero(shared).tolist():
            se = self.edges[si]
            if se.is_interface and (is_curved(se.curve) or isinstance(se.curve, Polyline)):
                kind = "an arc" if isinstance(se.curve, Arc) else \
                    f"a {type(se.curve).__name__.lower()}"
                raise GeometryError(
                    f"interface {se.tag!r} is {kind}; only straight interfaces are supported "
                    f"(their faces are exact Voronoi faces): split the regions along segments")

    def _check_regions(self) -> None:
        polys = []
        for ri, r in enumerate(self.regions):
            rp = self.region_polygon(ri, chord_tol=self._check_tol())
            outer = rp.xy[:rp.rings[1]]
            flat = np.linalg.svd(outer - outer.mean(0), compute_uv=False)
            if flat[-1] <= 1e-12 * flat[0] or self.area(ri) <= self.tol * self.size and \
                    rp.polygon.is_valid:
                raise GeometryError(f"region {r.name!r} has zero area")
            if not rp.polygon.is_valid:
                reason = shapely.is_valid_reason(rp.polygon)
                what = "boundary is self-intersecting" if not r.holes else \
                    "boundary is self-intersecting, or a hole crosses it or another hole or " \
                    "lies outside it"
                raise GeometryError(f"region {r.name!r} {what}: {_clean_reason(reason)}")
            polys.append(rp.polygon)
        boxes = shapely.bounds(np.array(polys, dtype=object))
        for a in range(len(polys)):
            near = np.flatnonzero((boxes[:, 0] <= boxes[a, 2]) & (boxes[:, 2] >= boxes[a, 0])
                                  & (boxes[:, 1] <= boxes[a, 3]) & (boxes[:, 3] >= boxes[a, 1]))
            for b in near[near > a].tolist():
                inter = polys[a].intersection(polys[b]).area
                if inter > 1e-9 * min(polys[a].area, polys[b].area):
                    raise GeometryError(f"regions {self.regions[a].name!r} and "
                                        f"{self.regions[b].name!r} overlap (area {inter:.3g})")
                self._check_gap(a, b, polys)
        union = shapely.union_all(polys)
        inner = [shapely.Polygon(hole) for g in getattr(union, "geoms", [union])
                 for hole in g.interiors]
        if inner:
            declared = shapely.union_all([shapely.Polygon(h) for p in polys
                                          for h in p.interiors])
            left = shapely.union_all(inner).difference(declared)
            if left.area > 1e-9 * self.size ** 2:
                part = max(getattr(left, "geoms", [left]), key=lambda g: g.area)
                raise GeometryError(
                    f"the regions leave a gap (area {part.area:.3g}) near {_xy(part.centroid.coords[0])}; "
                    f"regions must cover the body without gaps (a hole in a region is written "
                    f"in that region with holes = [[edge, ...]])")

    def _check_gap(self, a: int, b: int, polys) -> None:
        """Boundaries that touch along a stretch must share the whole edge (an interface)."""
        ba, bb = polys[a].boundary, polys[b].boundary
        if ba.distance(bb) > 1e-6 * self.size:
            return
        shared = [se for se in self.edges if set(se.regions) == {a, b}]
        common = ba.buffer(1e-6 * self.size).intersection(bb).length
        expected = sum(se.curve.length for se in shared)
        if common > expected + 1e-5 * self.size:
            raise GeometryError(
                f"regions {self.regions[a].name!r} and {self.regions[b].name!r} touch along "
                f"{common:.6g} of boundary but share identical edges over only "
                f"{expected:.6g}: a gap or partial overlap; make the shared edges identical "
                f"(split the longer edge at the other's end points)")

    def _check_tol(self) -> float:
        return self.chord_tol if self.chord_tol is not None else 1e-4 * self.size

    # -------------------------------------------------------- discretisation
    def edge_breakpoints(self, si: int, chord_tol: float, extra=()) -> np.ndarray:
        """Parameters of the chord end points of edge ``si``: the breakpoints ``extra`` a
        seeding asked for (arrays of parameters in [0, 1]), each interval then cut uniformly
        until its sagitta is at most ``chord_tol`` (None: the breakpoints alone) and it turns
        by at most :data:`MAX_CHORD_ANGLE`."""
        se = self.edges[si]
        t = np.unique(np.clip(np.concatenate([[0.0, 1.0]] + [np.asarray(b, float)
                                                             for b in extra]), 0, 1))
        t = t[np.r_[True, np.diff(t) * se.curve.length > 10 * self.tol]]
        t[-1] = 1.0
        if isinstance(se.curve, Polyline):      # its vertices, or the seeding's chords
            return t if len(extra) else se.curve.vertex_params
        if is_curved(se.curve):
            base = se.curve.breakpoints(chord_tol) if chord_tol is not None else [0, 1]
            turn = (abs(se.curve.sweep) if isinstance(se.curve, Arc) else
                    se.curve.total_turn) / MAX_CHORD_ANGLE
            pieces = np.maximum(1, np.ceil(np.diff(t) * max(len(base) - 1, turn) - 1e-9))
            pieces = pieces.astype(int)
            k = np.repeat(np.arange(len(pieces)), pieces)
            frac = (np.arange(pieces.sum()) - np.repeat(np.cumsum(pieces) - pieces, pieces)) \
                / np.repeat(pieces, pieces)
            t = np.r_[t[k] + frac * np.diff(t)[k], 1.0]
        return t

    def region_polygon(self, ri: int, chord_tol: float | None = None,
                       breaks: dict | None = None) -> RegionPolygon:
        """Region ``ri`` as a polygon of straight pieces, the outer ring counter-clockwise
        and the holes clockwise (the region on the left of every piece); curved edges become
        chords of sagitta <= ``chord_tol``.

        ``breaks`` maps scene edge indices to lists of extra breakpoint arrays (parameters in
        [0, 1] along the edge), e.g. the column bisectors of a layered seeding."""
        chord_tol = chord_tol if chord_tol is not None else self._check_tol()
        breaks = breaks or {}
        region = self.regions[ri]
        refs = self.region_edges[ri]
        rings_xy, rings_edge = [], []
        first = 0
        for j, loop in enumerate(region.loops):
            xy, piece_edge = [], []
            for k, e in enumerate(loop):
                si, rev = refs[first + k]
                if type(e) is Segment and si not in breaks:    # one piece: its first point
                    xy.append(self.edges[si].curve.end if rev else self.edges[si].curve.start)
                    piece_edge.append(si)
                    continue
                curve = self.edges[si].curve
                if isinstance(curve, Polyline) and si not in breaks:   # its vertices, exactly
                    p = curve.xy.copy()
                else:
                    p = curve.points(self.edge_breakpoints(si, chord_tol, breaks.get(si, ())))
                if rev:
                    p = p[::-1]
                if isinstance(e, Arc) and isinstance(loop[k - 1], Segment):
                    p[0] = loop[k - 1].end     # exact corner, not cos/sin of the arc's angle
                xy.append(p[:-1])
                piece_edge.append(np.full(len(p) - 1, si))
            first += len(loop)
            if all(isinstance(p, tuple) for p in xy):
                xy, piece_edge = np.array(xy, float), np.array(piece_edge, np.int64)
            else:
                xy = np.concatenate([np.atleast_2d(np.asarray(p, float)) for p in xy])
                piece_edge = np.concatenate([np.atleast_1d(p) for p in piece_edge])
            signed = 0.5 * np.sum(xy[:, 0] * np.roll(xy[:, 1], -1)
                                  - np.roll(xy[:, 0], -1) * xy[:, 1])
            if (signed < 0) == (j == 0):   # outer CCW, holes CW; piece k: xy[k] -> xy[k+1]
                xy = xy[::-1]
                piece_edge = np.roll(piece_edge[::-1], -1)
            rings_xy.append(xy)
            rings_edge.append(piece_edge)
        rings = np.r_[0, np.cumsum([len(x) for x in rings_xy])]
        poly = shapely.Polygon(rings_xy[0], rings_xy[1:]) if len(rings_xy) > 1 else \
            shapely.Polygon(rings_xy[0])
        return RegionPolygon(region.name, np.concatenate(rings_xy), np.concatenate(rings_edge),
                             poly, rings)

    def area(self, ri: int | None = None) -> float:
        """Exact area of region ``ri`` (all regions if None), arcs included exactly."""
        if ri is None:
            return sum(self.area(k) for k in range(len(self.regions)))
        loops = [abs(_loop_signed_area(loop)) for loop in self.regions[ri].loops]
        return loops[0] - sum(loops[1:])

    @property
    def tags(self) -> list[str]:
        return [se.tag for se in self.edges]

    def region_index(self, name: str) -> int:
        names = [r.name for r in self.regions]
        if name not in names:
            raise GeometryError(f"unknown region {name!r}; the scene has {names}")
        return names.index(name)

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
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np
import shapely


class GeometryError(ValueError):
    """A scene whose geometry cannot be tessellated; the message says where and why."""


def _point(p, what: str) -> tuple[float, float]:
    arr = np.asarray(p, dtype=float)
    if arr.shape != (2,):
        raise GeometryError(f"{what}: expected a 2D point, got {p!r}")
    if not np.all(np.isfinite(arr)):
        raise GeometryError(f"{what}: non-finite coordinate {p!r}")
    return (float(arr[0]), float(arr[1]))


@dataclass(frozen=True)
class Segment:
    """Straight edge from ``start`` to ``end``."""

    start: tuple[float, float]
    end: tuple[float, float]
    tag: str | None = None

    def __post_init__(self):
        object.__setattr__(self, "start", _point(self.start, "segment start"))
        object.__setattr__(self, "end", _point(self.end, "segment end"))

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


Edge = Segment | Arc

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
    cum = np.r_[0.0, np.cumsum(curve.length / samples / h)]
    m = max(1, int(round(cum[-1])))
    return np.interp(np.arange(1, m) * cum[-1] / m, cum, s)


def polygon(points: Sequence, tags: Sequence[str | None] | str) -> list[Segment]:
    """Closed loop of segments through ``points``; ``tags[k]`` tags the edge from point k."""
    pts = [_point(p, f"polygon point {k}") for k, p in enumerate(points)]
    if isinstance(tags, str) or tags is None:
        tags = [tags] * len(pts)
    if len(tags) != len(pts):
        raise GeometryError(f"polygon: {len(pts)} points but {len(tags)} tags")
    return [Segment(pts[k], pts[(k + 1) % len(pts)], tags[k]) for k in range(len(pts))]


def rectangle(x0: float, y0: float, x1: float, y1: float,
              tags: Sequence[str | None] = ("bottom", "right", "top", "left")) -> list[Segment]:
    """Axis-aligned rectangle [x0, x1] x [y0, y1], edges bottom, right, top, left."""
    return polygon([(x0, y0), (x1, y0), (x1, y1), (x0, y1)], tags)


@dataclass
class Region:
    """A named region: one closed loop of edges and the seeding that fills it."""

    name: str
    edges: list
    seeding: Any = None

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name or "|" in self.name:
            raise GeometryError(f"region name must be a non-empty string without '|', "
                                f"got {self.name!r}")
        self.edges = list(self.edges)
        if len(self.edges) < 2:
            raise GeometryError(f"region {self.name!r}: a closed boundary needs at least "
                                f"2 edges, got {len(self.edges)}")
        for k, e in enumerate(self.edges):
            if not isinstance(e, (Segment, Arc)):
                raise GeometryError(f"region {self.name!r}, edge {k}: expected Segment or "
                                    f"Arc, got {type(e).__name__}")
            if e.tag is not None and (not isinstance(e.tag, str) or not e.tag or "|" in e.tag):
                raise GeometryError(f"region {self.name!r}, edge {k}: tag must be a non-empty "
                                    f"string without '|', got {e.tag!r}")


@dataclass
class RegionPolygon:
    """A region's boundary as a closed counter-clockwise polygon of straight pieces."""

    name: str
    xy: np.ndarray          # (P, 2) vertices, CCW, not closed
    piece_edge: np.ndarray  # (P,) edge index (in Scene.edges) of piece k (xy[k] -> xy[k+1])
    polygon: Any            # shapely Polygon

    @property
    def piece_start(self) -> np.ndarray:
        return self.xy

    @property
    def piece_end(self) -> np.ndarray:
        return np.roll(self.xy, -1, axis=0)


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
        pts = np.array([p for r in self.regions for e in r.edges for p in (e.start, e.end)])
        self.size = float(np.ptp(pts, axis=0).max()) or 1.0
        self.tol = tol if tol is not None else 1e-9 * self.size
        if chord_tol is not None and not (np.isfinite(chord_tol) and chord_tol > 0):
            raise GeometryError(f"chord_tol must be positive and finite, got {chord_tol!r}")
        self.chord_tol = chord_tol
        for r in self.regions:
            self._check_closed(r)
        self._find_edges()
        self._check_regions()

    # ------------------------------------------------------------ validation
    def _check_closed(self, region: Region) -> None:
        edges = region.edges
        for k, e in enumerate(edges):
            nxt = edges[(k + 1) % len(edges)]
            gap = math.dist(e.end, nxt.start)
            if gap > self.tol:
                raise GeometryError(
                    f"region {region.name!r} is open: edge {k} ends at {e.end} but edge "
                    f"{(k + 1) % len(edges)} starts at {nxt.start} (gap {gap:.3g})")
            if e.length <= self.tol:
                raise GeometryError(f"region {region.name!r}, edge {k} has zero length")

    def _find_edges(self) -> None:
        """Pair identical edges of different regions into interfaces, tag the rest."""
        self.edges: list[SceneEdge] = []
        self.region_edges: list[list[tuple[int, bool]]] = []   # (scene edge, reversed?)
        for ri, r in enumerate(self.regions):
            refs = []
            for k, e in enumerate(r.edges):
                match = None
                for si, se in enumerate(self.edges):
                    if len(se.regions) == 1 and se.regions[0] != ri and \
                            se.curve.same_curve(e, self.tol):
                        match = si
                        break
                if match is not None:
                    se = self.edges[match]
                    other = self.regions[se.regions[0]]
                    se.regions = (se.regions[0], ri)
                    se.tag = f"{other.name}|{r.name}"
                    rev = math.dist(se.curve.start, e.start) > self.tol
                    refs.append((match, rev))
                else:
                    self.edges.append(SceneEdge(e, e.tag, (ri,)))
                    refs.append((len(self.edges) - 1, False))
            self.region_edges.append(refs)
        for se in self.edges:
            if not se.is_interface and se.tag is None:
                ri = se.regions[0]
                k = [s for s, _ in self.region_edges[ri]].index(self.edges.index(se))
                raise GeometryError(
                    f"region {self.regions[ri].name!r}, edge {k} has no tag and is not "
                    f"shared with another region")
            if se.is_interface and isinstance(se.curve, Arc):
                raise GeometryError(
                    f"interface {se.tag!r} is an arc; only straight interfaces are supported "
                    f"(their faces are exact Voronoi faces): split the regions along segments")

    def _check_regions(self) -> None:
        polys = []
        for ri, r in enumerate(self.regions):
            rp = self.region_polygon(ri, chord_tol=self._check_tol())
            flat = np.linalg.svd(rp.xy - rp.xy.mean(0), compute_uv=False)
            if flat[-1] <= 1e-12 * flat[0] or self.area(ri) <= self.tol * self.size and \
                    rp.polygon.is_valid:
                raise GeometryError(f"region {r.name!r} has zero area")
            if not rp.polygon.is_valid:
                raise GeometryError(f"region {r.name!r} boundary is self-intersecting: "
                                    f"{shapely.is_valid_reason(rp.polygon)}")
            polys.append(rp.polygon)
        for a in range(len(polys)):
            for b in range(a + 1, len(polys)):
                inter = polys[a].intersection(polys[b]).area
                if inter > 1e-9 * min(polys[a].area, polys[b].area):
                    raise GeometryError(f"regions {self.regions[a].name!r} and "
                                        f"{self.regions[b].name!r} overlap (area {inter:.3g})")
                self._check_gap(a, b, polys)
        union = shapely.union_all(polys)
        for g in getattr(union, "geoms", [union]):
            for hole in g.interiors:
                hp = shapely.Polygon(hole)
                raise GeometryError(f"the regions leave a gap (area {hp.area:.3g}) near "
                                    f"{tuple(np.round(hp.centroid.coords[0], 6))}")

    def _check_gap(self, a: int, b: int, polys) -> None:
        """Boundaries that touch along a stretch must share the whole edge (an interface)."""
        ba, bb = polys[a].exterior, polys[b].exterior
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
        if isinstance(se.curve, Arc):
            base = se.curve.breakpoints(chord_tol) if chord_tol is not None else [0, 1]
            turn = abs(se.curve.sweep) / MAX_CHORD_ANGLE
            pieces = np.maximum(1, np.ceil(np.diff(t) * max(len(base) - 1, turn) - 1e-9))
            pieces = pieces.astype(int)
            k = np.repeat(np.arange(len(pieces)), pieces)
            frac = (np.arange(pieces.sum()) - np.repeat(np.cumsum(pieces) - pieces, pieces)) \
                / np.repeat(pieces, pieces)
            t = np.r_[t[k] + frac * np.diff(t)[k], 1.0]
        return t

    def region_polygon(self, ri: int, chord_tol: float | None = None,
                       breaks: dict | None = None) -> RegionPolygon:
        """Region ``ri`` as a CCW polygon; arcs become chords of sagitta <= ``chord_tol``.

        ``breaks`` maps scene edge indices to lists of extra breakpoint arrays (parameters in
        [0, 1] along the edge), e.g. the column bisectors of a layered seeding."""
        chord_tol = chord_tol if chord_tol is not None else self._check_tol()
        breaks = breaks or {}
        xy, piece_edge = [], []
        edges = self.regions[ri].edges
        for k, (si, rev) in enumerate(self.region_edges[ri]):
            t = self.edge_breakpoints(si, chord_tol, breaks.get(si, ()))
            p = self.edges[si].curve.points(t)
            if rev:
                p = p[::-1]
            if isinstance(edges[k], Arc) and isinstance(edges[k - 1], Segment):
                p[0] = edges[k - 1].end     # exact corner, not cos/sin of the arc's angle
            xy.append(p[:-1])
            piece_edge.append(np.full(len(p) - 1, si))
        xy = np.concatenate(xy)
        piece_edge = np.concatenate(piece_edge)
        signed = 0.5 * np.sum(xy[:, 0] * np.roll(xy[:, 1], -1) - np.roll(xy[:, 0], -1) * xy[:, 1])
        if signed < 0:   # make it counter-clockwise; piece k joins xy[k] -> xy[k+1]
            xy = xy[::-1]
            piece_edge = np.roll(piece_edge[::-1], -1)
        return RegionPolygon(self.regions[ri].name, xy, piece_edge, shapely.Polygon(xy))

    def area(self, ri: int | None = None) -> float:
        """Exact area of region ``ri`` (all regions if None), arcs included exactly."""
        if ri is None:
            return sum(self.area(k) for k in range(len(self.regions)))
        total = 0.0
        for e in self.regions[ri].edges:
            if isinstance(e, Segment):
                (x0, y0), (x1, y1) = e.start, e.end
                total += 0.5 * (x0 * y1 - x1 * y0)
            else:   # integral of (x dy - y dx)/2 along the arc
                cx, cy = e.center
                r, a0, a1 = e.radius, e.start_angle, e.end_angle
                total += 0.5 * (r * r * (a1 - a0) + cx * r * (math.sin(a1) - math.sin(a0))
                                - cy * r * (math.cos(a1) - math.cos(a0)))
        return abs(total)

    @property
    def tags(self) -> list[str]:
        return [se.tag for se in self.edges]

    def region_index(self, name: str) -> int:
        names = [r.name for r in self.regions]
        if name not in names:
            raise GeometryError(f"unknown region {name!r}; the scene has {names}")
        return names.index(name)

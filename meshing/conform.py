"""Conforming Voronoi tessellation of a scene: seeds per region, interface bands, cells, links.

Every region is tessellated by its own seeds (a clipped Voronoi diagram), so its cells cover
it exactly and all its internal faces are perpendicular bisectors. Across an interface the two
regions must see the same faces: the seeds of one region (the *owner*: a layered region, else
the finer one) whose cells touch the interface are mirrored across it into the other region,
whose own seeds are kept out of that band. Mirror pairs have the interface as bisector, so the
interface pieces of both sides coincide and become true Voronoi links. The pieces are matched
by 1D interval overlap along the interface, so a mismatch cannot leave a hole: it would show as
a non-perpendicular link, which :func:`tessellate` reports in ``stats``.
"""

from __future__ import annotations

import math
import time
import warnings

import numpy as np
import shapely

from . import _timer
from .geometry import Arc, GeometryError, Scene, is_curved, size_breakpoints
from .junctions import CLEAR, interior_junctions, junction_seeds
from .seeding import OFF_FOOT, POOR_FRACTION, SLIVER, boundary_cell_quality
from .sizefield import SizeField, segment_distance
from .ragged import areas_and_moments, rows
from .tessellation import Tessellation
from .voronoi import RegionCells, clipped_voronoi


def tessellate(scene: Scene, size: SizeField | float | None = None, face_tol: float = 1e-6,
               chord_tol: float | None = None) -> Tessellation:
    """Tessellate ``scene`` (each region seeded by its ``seeding``).

    Parameters
    ----------
    scene : Scene
    size : default size field for seedings that give no spacing of their own.
    face_tol : faces shorter than ``face_tol`` x local spacing are dropped (and counted).
    chord_tol : largest sagitta of the chords replacing arcs; default (None) the chord rule
        of :mod:`meshing.geometry`: a seeding's own breakpoints on an arc (layered and
        conforming seedings: one chord per boundary cell), else chords of about the local
        spacing (:func:`~meshing.geometry.size_breakpoints`), never turning more than 30 deg.
    """
    try:
        return _tessellate(scene, size, face_tol, chord_tol)
    finally:            # the conforming rows memoised for this call (Conforming._row)
        scene.__dict__.pop("_conforming_rows", None)


def _tessellate(scene, size, face_tol, chord_tol) -> Tessellation:
    t0 = time.perf_counter()
    for r in scene.regions:
        if r.seeding is None:
            raise GeometryError(f"region {r.name!r} has no seeding")
    sizes = [r.seeding.size(size) for r in scene.regions]
    if chord_tol is None:
        chord_tol = scene.chord_tol
    breaks: dict[int, list] = {}
    for ri, r in enumerate(scene.regions):
        for si, b in r.seeding.breaks(scene, ri, sizes[ri]).items():
            breaks.setdefault(si, []).extend(b)
    if chord_tol is None:      # the chord rule: about one chord per local spacing
        for si, se in enumerate(scene.edges):
            if is_curved(se.curve) and si not in breaks:
                f = sizes[se.regions[0]] if len(se.regions) == 1 else \
                    (lambda x, a=sizes[se.regions[0]], b=sizes[se.regions[1]]:
                     np.minimum(a(x), b(x)))
                breaks[si] = [size_breakpoints(se.curve, f)]
    polys = [scene.region_polygon(ri, math.inf if chord_tol is None else chord_tol, breaks)
             for ri in range(len(scene.regions))]

    owners = _interface_owners(scene, sizes)
    order = _owner_order(len(scene.regions), owners, scene)
    found = interior_junctions(scene)
    junction = junction_seeds(scene, polys, sizes, found)
    j_pts = np.array([J for J, _ in found]) if found else np.zeros((0, 2))
    j_h = np.array([min(float(f(p[None])[0]) for f in sizes) for p in j_pts])
    seeds: list[np.ndarray | None] = [None] * len(scene.regions)
    cells: list[RegionCells | None] = [None] * len(scene.regions)
    held_of: list[np.ndarray | None] = [None] * len(scene.regions)
    for ri in order:
        region = scene.regions[ri]
        sp, rp = region.seeding, polys[ri]
        with _timer.stage("generate"):
            own = sp.generate(scene, ri, rp, sizes[ri],
                              np.random.default_rng(getattr(sp, "seed", 0)))
        held = np.concatenate([_hole_corner_seeds(rp, sizes[ri]), junction[ri]])
        if len(held) and len(own):
            from scipy.spatial import cKDTree
            d, _ = cKDTree(held).query(own)
            own = own[d >= 0.6 * sizes[ri](own)]
        if len(j_pts) and len(own):
            from scipy.spatial import cKDTree
            d, k = cKDTree(j_pts).query(own)
            own = own[d >= CLEAR * j_h[k]]
        bands = [_band(scene, si, owner, seeds[owner], cells[owner], polys, ri,
                       held_of[owner])
                 for si, owner in owners.items()
                 if ri in scene.edges[si].regions and owner != ri]
        fixed_pts = np.concatenate([b[0] for b in bands]) if bands else np.zeros((0, 2))
        if len(fixed_pts) > 1:       # one point mirrored across two interfaces: once
            _, first = np.unique(np.round(fixed_pts / (1e3 * scene.tol)), axis=0,
                                 return_index=True)
            fixed_pts = fixed_pts[np.sort(first)]
        if bands:
            keep = np.ones(len(own), bool)
            for band_pts, line, clear in bands:
                keep &= segment_distance(own, *line) >= clear + 0.5 * sizes[ri](own)
            own = own[keep]
        x = np.concatenate([fixed_pts, held, own])
        fixed = np.r_[np.ones(len(fixed_pts) + len(held), bool), np.zeros(len(own), bool)]
        is_held = np.zeros(len(x), bool)         # the junction seeds: never mirrored
        is_held[len(fixed_pts) + len(held) - len(junction[ri]):len(fixed_pts) + len(held)] = True
        with _timer.stage("relax"):
            x = sp.relax(x, rp, sizes[ri], fixed,
                         _keep_away([(b[1], b[2]) for b in bands]) if bands else None)
        if len(x) == 0:
            raise GeometryError(f"region {region.name!r} received no seeds: its spacing is "
                                f"larger than the region")
        seeds[ri] = x
        held_of[ri] = is_held
        with _timer.stage("voronoi"):
            cells[ri] = clipped_voronoi(x, rp, face_tol)
    with _timer.stage("assemble"):
        tess = _assemble(scene, polys, seeds, cells, face_tol)
    quality = boundary_cell_quality(tess)
    tess.stats["boundary_cells"] = quality
    poor = quality["off_foot"] + quality["sliver"]
    if poor and poor >= POOR_FRACTION * quality["cells"]:
        worst = ", ".join(f"{v:.4g}" for v in quality["worst"])
        warnings.warn(
            f"{poor} of {quality['cells']} boundary cells are poor ({quality['off_foot']} with "
            f"the free face's centroid more than {OFF_FOOT:g} face lengths from the foot of "
            f"the seed's perpendicular, {quality['sliver']} cut cells with the seed nearer "
            f"to its face than {SLIVER:g} x the cell's depth; worst at ({worst})): stresses "
            f"there may be off by several %; seed such regions with type = \"conforming\" "
            f"(any region) or \"layered\" (four-sided)", UserWarning, stacklevel=2)
    tess.stats.update(chord_tol="spacing" if chord_tol is None else chord_tol,
                      max_sagitta=_max_sagitta(scene, polys), time=time.perf_counter() - t0)
    return tess


#: A hole corner turning by more than this (radians) gets a seed on its bisector
#: (:func:`_hole_corner_seeds`).
CORNER_TURN = math.radians(20.0)


def _hole_corner_seeds(rp, size) -> np.ndarray:
    """Seeds half a local spacing from every sharp corner of the region's holes, on the
    corner's bisector (held through the smoothing): the corner is a re-entrant corner of the
    region, and without a seed in front of both its edges a cell reaching round it has a
    free face whose seed lies behind it (h_f <= 0) or is split in two."""
    if len(rp.rings) <= 2:
        return np.zeros((0, 2))
    idx = np.arange(rp.rings[1], len(rp.xy))
    nxt = rp.next_vertex
    prv = np.empty_like(nxt)
    prv[nxt] = np.arange(len(nxt))
    a = rp.xy[idx] - rp.xy[prv[idx]]
    b = rp.xy[nxt[idx]] - rp.xy[idx]
    a /= np.hypot(*a.T)[:, None]
    b /= np.hypot(*b.T)[:, None]
    cross = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    turn = np.arctan2(cross, np.einsum("ij,ij->i", a, b))
    sharp = turn < -CORNER_TURN             # region on the left: a right turn is re-entrant
    if not sharp.any():
        return np.zeros((0, 2))
    v = rp.xy[idx[sharp]]
    # inward bisector: the left normals of both edges, summed
    n = np.stack([-a[sharp, 1], a[sharp, 0]], 1) + np.stack([-b[sharp, 1], b[sharp, 0]], 1)
    n /= np.hypot(*n.T)[:, None]
    g = v + 0.5 * size(v)[:, None] * n
    return g[shapely.contains_xy(rp.polygon, g[:, 0], g[:, 1])]


def _max_sagitta(scene: Scene, polys) -> float:
    """The largest sagitta of the chords that replace the scene's arcs (0 without arcs)."""
    out = 0.0
    curved = np.array([is_curved(se.curve) for se in scene.edges])
    for rp in polys:
        for si in np.unique(rp.piece_edge[curved[rp.piece_edge]]):
            curve = scene.edges[si].curve
            if isinstance(curve, Arc):
                k = rp.piece_edge == si
                mid = 0.5 * (rp.piece_start[k] + rp.piece_end[k])
                gap = curve.radius - np.hypot(*(mid - np.asarray(curve.center)).T)
                out = max(out, float(gap.max()))
            elif is_curved(curve):          # ellipses, splines
                k = rp.piece_edge == si
                mid = 0.5 * (rp.piece_start[k] + rp.piece_end[k])
                out = max(out, float(curve.distance(mid).max()))
    return out


# --------------------------------------------------------------- interfaces
def _interface_owners(scene: Scene, sizes) -> dict[int, int]:
    """For every interface edge, the region whose seeds are mirrored across it."""
    owners = {}
    for si in np.flatnonzero(scene.interface).tolist():
        se = scene.edges[si]
        a, b = se.regions
        la = scene.regions[a].seeding.owns_interfaces
        lb = scene.regions[b].seeding.owns_interfaces
        if la != lb:
            owners[si] = a if la else b
        else:
            m = np.asarray(se.curve.points(np.array([0.5])))
            owners[si] = a if sizes[a](m)[0] <= sizes[b](m)[0] else b
    return owners


def _owner_order(n: int, owners: dict[int, int], scene: Scene) -> list[int]:
    """Regions in an order where every interface owner comes before the region it feeds."""
    after = {ri: set() for ri in range(n)}
    for si, o in owners.items():
        other = [r for r in scene.edges[si].regions if r != o][0]
        after[other].add(o)
    order, done = [], set()
    while len(order) < n:
        ready = [ri for ri in range(n) if ri not in done and after[ri] <= done]
        if not ready:
            raise GeometryError("interface owners form a cycle; give the regions seedings "
                                "whose spacings decide the owners consistently")
        order.append(ready[0])
        done.add(ready[0])
    return order


def _band(scene, si, owner, own_seeds, own_cells, polys, target, held=None):
    """Mirror the owner's seeds whose cells touch interface ``si`` into region ``target``
    (not its junction seeds, ``held``: their mirror images are the target's own)."""
    rp_o = polys[owner]
    on_edge = rp_o.piece_edge[own_cells.face_piece] == si
    cell_ids = np.unique(own_cells.face_cell[on_edge])
    if held is not None:
        cell_ids = cell_ids[~held[cell_ids]]
    p0 = np.asarray(scene.edges[si].curve.start)
    p1 = np.asarray(scene.edges[si].curve.end)
    d = (p1 - p0) / np.linalg.norm(p1 - p0)
    nrm = np.array([-d[1], d[0]])
    pts = own_seeds[cell_ids]
    mirrored = pts - 2.0 * ((pts - p0) @ nrm)[:, None] * nrm
    rp_t = polys[target]
    inside = shapely.contains_xy(rp_t.polygon, mirrored[:, 0], mirrored[:, 1])
    mirrored = mirrored[inside]
    # the band must be nearer to every interface point than any other seed of the target
    ends = own_cells.face_ends[on_edge].reshape(-1, 2)
    owner_of_end = np.repeat(own_cells.face_cell[on_edge], 2)
    cover = float(np.max(np.hypot(*(ends - own_seeds[owner_of_end]).T)))
    return mirrored, (p0, p1), cover


def _keep_away(lines):
    """Push moved seeds out of each interface band (to the band's clearance)."""
    def push(x, movable):
        for (p0, p1), clear in lines:
            d = (p1 - p0) / np.linalg.norm(p1 - p0)
            nrm = np.array([-d[1], d[0]])
            dist = segment_distance(x, p0, p1)
            bad = movable & (dist < clear)
            if bad.any():
                side = np.sign((x[bad] - p0) @ nrm)
                off = (x[bad] - p0) @ nrm
                x[bad] += ((side * clear) - off)[:, None] * nrm
        return x
    return push


# --------------------------------------------------------------- assembly
def _assemble(scene: Scene, polys, seeds, cells, face_tol) -> Tessellation:
    counts = [len(s) for s in seeds]
    base = np.r_[0, np.cumsum(counts)]
    all_seeds = np.concatenate(seeds)
    region = np.repeat(np.arange(len(seeds)), counts)
    v_off = [np.asarray(c.offsets) for c in cells]
    vbase = np.r_[0, np.cumsum([o[-1] for o in v_off])]
    offsets = np.concatenate([v_off[0]] + [o[1:] + vbase[k] for k, o in enumerate(v_off) if k])
    verts = np.concatenate([c.vertices for c in cells])

    tags = list(dict.fromkeys(scene.tags))
    tag_of_edge = np.array([tags.index(se.tag) for se in scene.edges])
    lc, le, ll, lcen, ltag = [], [], [], [], []
    fc, fe, fedge = [], [], []
    for k, c in enumerate(cells):
        lc.append(c.link_cells + base[k])
        le.append(c.link_ends)
        ll.append(c.link_length)
        lcen.append(c.link_centroid)
        ltag.append(np.full(len(c.link_cells), -1))
        fc.append(c.face_cell + base[k])
        fe.append(c.face_ends)
        fedge.append(polys[k].piece_edge[c.face_piece])
    fc, fe, fedge = np.concatenate(fc), np.concatenate(fe), np.concatenate(fedge)
    is_iface = scene.interface[fedge]

    dropped_iface = 0
    defects = []
    for si in np.flatnonzero(scene.interface).tolist():
        se = scene.edges[si]
        a, b = se.regions
        sel_a = np.flatnonzero((fedge == si) & (fc >= base[a]) & (fc < base[a + 1]))
        sel_b = np.flatnonzero((fedge == si) & (fc >= base[b]) & (fc < base[b + 1]))
        ci, cj, ends, nd = _match_interface(se.curve, fc[sel_a], fe[sel_a], fc[sel_b], fe[sel_b],
                                            all_seeds, face_tol)
        dropped_iface += nd
        lc.append(np.stack([ci, cj], 1))
        le.append(ends)
        ll.append(np.hypot(*(ends[:, 1] - ends[:, 0]).T))
        lcen.append(ends.mean(1))
        ltag.append(np.full(len(ci), tags.index(se.tag)))
    link_cells = np.concatenate(lc).astype(np.int64)
    link_ends = np.concatenate(le)
    link_length = np.concatenate(ll)
    link_centroid = np.concatenate(lcen)
    link_tag = np.concatenate(ltag).astype(np.int64)

    keep = ~is_iface
    fc, fe, fedge = fc[keep], fe[keep], fedge[keep]
    t = fe[:, 1] - fe[:, 0]
    f_len = np.hypot(*t.T)
    normal = np.stack([t[:, 1], -t[:, 0]], 1) / f_len[:, None]    # outward for CCW cells
    f_cen = fe.mean(1)
    f_dist = np.einsum("ij,ij->i", f_cen - all_seeds[fc], normal)

    area, moments = areas_and_moments(offsets, verts)
    r_area = moments[:, 0]
    tess = Tessellation(
        seeds=all_seeds, region=region, cell_offsets=offsets, cell_vertices=verts, area=area,
        cell_r_area=r_area, link_cells=link_cells, link_length=link_length,
        link_centroid=link_centroid, link_ends=link_ends, link_tag=link_tag,
        face_cell=fc.astype(np.int64), face_tag=tag_of_edge[fedge].astype(np.int64),
        face_length=f_len, face_centroid=f_cen, face_normal=normal, face_ends=fe,
        face_distance=f_dist, region_names=tuple(r.name for r in scene.regions),
        tags=tuple(tags))
    perp = perpendicularity(tess)
    tess.stats.update(
        dropped_links=int(sum(c.dropped_links for c in cells)) + dropped_iface,
        dropped_faces=int(sum(c.dropped_faces for c in cells)),
        max_perpendicularity_defect=float(perp.max()) if len(perp) else 0.0,
        cells=int(len(all_seeds)), links=int(len(link_cells)), free_faces=int(len(fc)))
    return tess


def _match_interface(curve, ca, ea, cb, eb, seeds, face_tol):
    """Links across a straight interface: overlaps of the two sides' face pieces."""
    p0 = np.asarray(curve.start)
    d = np.asarray(curve.end) - p0
    L = float(np.hypot(*d))

    def param(e):
        s = ((e - p0) @ d) / (L * L)
        return np.minimum(s[:, 0], s[:, 1]), np.maximum(s[:, 0], s[:, 1])

    a0, a1 = param(ea)
    b0, b1 = param(eb)
    oa, ob = np.argsort(a0), np.argsort(b0)
    a0, a1, ca = a0[oa], a1[oa], ca[oa]
    b0, b1, cb = b0[ob], b1[ob], cb[ob]
    bp = np.unique(np.concatenate([a0, a1, b0, b1]))
    mid = 0.5 * (bp[1:] + bp[:-1])
    ia = np.searchsorted(a0, mid, side="right") - 1
    ib = np.searchsorted(b0, mid, side="right") - 1
    ok = (ia >= 0) & (ib >= 0)
    ok[ok] &= (mid[ok] <= a1[ia[ok]]) & (mid[ok] <= b1[ib[ok]])
    lo, hi, ia, ib = bp[:-1][ok], bp[1:][ok], ia[ok], ib[ok]
    # merge consecutive elementary intervals of the same pair
    new = np.r_[True, (ia[1:] != ia[:-1]) | (ib[1:] != ib[:-1])]
    g_lo = lo[new]
    g_hi = np.maximum.reduceat(hi, np.flatnonzero(new)) if len(hi) else hi
    ci, cj = ca[ia[new]], cb[ib[new]]
    length = (g_hi - g_lo) * L
    D = np.hypot(*(seeds[cj] - seeds[ci]).T)
    keep = length > face_tol * D
    ends = np.stack([p0 + g_lo[keep, None] * d, p0 + g_hi[keep, None] * d], 1)
    return ci[keep], cj[keep], ends, int(np.count_nonzero(~keep))


def perpendicularity(tess: Tessellation) -> np.ndarray:
    """|n . t| of every link: n the unit line of centres, t the unit face direction."""
    n = rows(tess.seeds, tess.link_cells[:, 1]) - rows(tess.seeds, tess.link_cells[:, 0])
    t = tess.link_ends[:, 1] - tess.link_ends[:, 0]
    dot = np.abs(n[:, 0] * t[:, 0] + n[:, 1] * t[:, 1])
    n *= n
    t *= t
    return dot / (np.sqrt(n[:, 0] + n[:, 1]) * np.maximum(np.sqrt(t[:, 0] + t[:, 1]), 1e-300))

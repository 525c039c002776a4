"""Region shapes from a gmsh mesh file: the scene key ``geometry = "part.msh"``.

The file is read with meshio. Every physical surface (dimension 2) becomes a region named
after it, every physical curve (dimension 1) a tag. Only the shape comes from the triangles:
the boundary of each surface's triangles (the edges used by one of its triangles only) is
chained into closed loops, the largest the outer boundary and the others holes; each loop is
cut where its label changes, the label of an edge being the physical curve it lies on, or
the surface on its other side (an interface). Tagged stretches become one
:class:`~meshing.Polyline` each (collinear points dropped), interfaces straight
:class:`~meshing.Segment` objects (collinear pieces merged), so a neighbour's identical
segments pair up. The particles are then seeded as for any region. A ``.geo`` file is meshed
first with the gmsh Python package when it is installed.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import SceneError


def read_geometry(value, source: str) -> dict:
    """{region name: (outer edges, holes)} of the mesh file ``value`` (a path relative to
    the scene file's directory)."""
    from meshing import Polyline, Segment
    if not isinstance(value, str) or not value:
        raise SceneError(f"geometry = {value!r}: must be the path of a gmsh file (.msh, .geo)")
    path = Path(value)
    if not path.is_absolute() and source not in ("<dict>", ""):
        path = Path(source).resolve().parent / path
    if path.suffix not in (".msh", ".geo"):
        raise SceneError(f"geometry = {value!r}: must be a gmsh .msh file (or a .geo file "
                         f"with the gmsh Python package installed)")
    if not path.is_file():
        raise SceneError(f"geometry = {value!r}: no such file ({path})")
    mesh = _read_geo(path, value) if path.suffix == ".geo" else _read_msh(path, value)
    xy = np.asarray(mesh.points, float)
    if xy.shape[1] > 2 and np.abs(xy[:, 2]).max() > 1e-12 * max(np.ptp(xy[:, :2]), 1e-300):
        raise SceneError(f"geometry = {value!r}: not a plane mesh (z is not 0)")
    xy = xy[:, :2]
    surfaces, curves = _physical_groups(mesh, value)
    tri, tri_tag = _cells(mesh, ("triangle",), value)
    if len(tri) == 0:
        raise SceneError(f"geometry = {value!r}: no triangles (a 2D gmsh mesh is needed)")
    lines, line_tag = _cells(mesh, ("line",), value)
    curve_of = {}
    for (a, b), t in zip(np.sort(lines, 1).tolist(), line_tag.tolist()):
        if t in curves:
            curve_of[(a, b)] = curves[t]
    # orient the triangles counter-clockwise
    p = xy[tri]
    area = (p[:, 1, 0] - p[:, 0, 0]) * (p[:, 2, 1] - p[:, 0, 1]) \
        - (p[:, 2, 0] - p[:, 0, 0]) * (p[:, 1, 1] - p[:, 0, 1])
    tri = np.where((area < 0)[:, None], tri[:, [0, 2, 1]], tri)
    boundary = {}
    for t, name in surfaces.items():
        mine = tri[tri_tag == t]
        if len(mine) == 0:
            raise SceneError(f"geometry = {value!r}: physical surface {name!r} has no "
                             f"triangles")
        e = np.concatenate([mine[:, [0, 1]], mine[:, [1, 2]], mine[:, [2, 0]]])
        key = np.sort(e, 1)
        _, inv, cnt = np.unique(key, axis=0, return_inverse=True, return_counts=True)
        boundary[name] = e[cnt[inv.ravel()] == 1]
    owner = {}
    for name, e in boundary.items():
        for a, b in np.sort(e, 1).tolist():
            owner.setdefault((a, b), []).append(name)
    out = {}
    for name, e in boundary.items():
        loops = _loops(e, value, name)
        edges_of = []
        for loop in loops:
            labels = []
            for a, b in zip(loop[:-1], loop[1:]):
                k = (min(a, b), max(a, b))
                others = [o for o in owner[k] if o != name]
                if others:
                    labels.append(("|", others[0]))
                elif k in curve_of:
                    labels.append(("tag", curve_of[k]))
                else:
                    raise SceneError(
                        f"geometry = {value!r}: surface {name!r} has a boundary edge "
                        f"({xy[a][0]:.6g}, {xy[a][1]:.6g}) - ({xy[b][0]:.6g}, {xy[b][1]:.6g}) "
                        f"on no physical curve; put every outer curve in a physical curve "
                        f"(its tag)")
            edges_of.append(_loop_edges(xy, loop, labels, Polyline, Segment))
        signed = [_signed_area(xy[np.asarray(lp)]) for lp in loops]
        outer = int(np.argmax(np.abs(signed)))
        out[name] = (edges_of[outer], [edges_of[k] for k in range(len(loops)) if k != outer])
    return out


def _read_msh(path, value):
    import meshio
    try:
        return meshio.read(path)
    except Exception as error:        # meshio raises many types on bad files
        raise SceneError(f"geometry = {value!r}: cannot read the mesh "
                         f"({' '.join(str(error).split()) or type(error).__name__})") from None


def _read_geo(path, value):
    try:
        import gmsh
    except ImportError:
        raise SceneError(f"geometry = {value!r}: a .geo file needs the gmsh Python package "
                         f"(pip install gmsh); or mesh it in gmsh and give the .msh") from None
    import tempfile
    gmsh.initialize(interruptible=False)      # no SIGINT handler: runs off the main thread
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.open(str(path))
        gmsh.model.mesh.generate(2)
        with tempfile.TemporaryDirectory() as tmp:
            out = Path(tmp) / "part.msh"
            gmsh.write(str(out))
            return _read_msh(out, value)
    finally:
        gmsh.finalize()


def _physical_groups(mesh, value):
    """({physical tag: surface name}, {physical tag: curve name})."""
    surfaces, curves = {}, {}
    for name, (tag, dim) in ((k, tuple(int(x) for x in v[:2]))
                             for k, v in mesh.field_data.items()):
        if dim == 2:
            surfaces[tag] = name
        elif dim == 1:
            curves[tag] = name
    if not surfaces:
        raise SceneError(f"geometry = {value!r}: no physical surfaces (each region is a "
                         f"physical surface named after it)")
    bad = [n for n in list(surfaces.values()) + list(curves.values()) if "|" in n or not n]
    if bad:
        raise SceneError(f"geometry = {value!r}: physical group name {bad[0]!r} must be "
                         f"non-empty without '|'")
    return surfaces, curves


def _cells(mesh, kinds, value):
    """Connectivity and physical tags of the cell blocks of ``kinds``."""
    phys = mesh.cell_data.get("gmsh:physical")
    if phys is None:
        raise SceneError(f"geometry = {value!r}: no physical groups in the mesh")
    conn, tags = [], []
    for block, data in zip(mesh.cells, phys):
        if block.type in kinds:
            conn.append(np.asarray(block.data, np.int64)[:, :2 if block.type == "line" else 3])
            tags.append(np.asarray(data, np.int64))
    if not conn:
        return np.zeros((0, 2 if "line" in kinds else 3), np.int64), np.zeros(0, np.int64)
    return np.concatenate(conn), np.concatenate(tags)


def _loops(e, value, name) -> list[list[int]]:
    """The directed boundary edges ``e`` chained into closed loops of node indices (first
    node repeated at the end), each starting at its smallest node."""
    nxt = {}
    for a, b in e.tolist():
        if a in nxt:
            raise SceneError(f"geometry = {value!r}: surface {name!r} touches itself at node "
                             f"{a} (two boundary loops through one point)")
        nxt[a] = b
    loops, seen = [], set()
    for start in sorted(nxt):
        if start in seen:
            continue
        loop, a = [start], start
        seen.add(start)
        while True:
            a = nxt[a]
            loop.append(a)
            if a == start:
                break
            seen.add(a)
        loops.append(loop)
    return loops


def _signed_area(p) -> float:
    return 0.5 * float(np.sum(p[:-1, 0] * p[1:, 1] - p[1:, 0] * p[:-1, 1]))


def _loop_edges(xy, loop, labels, Polyline, Segment) -> list:
    """One loop's edges: the runs of equal labels, a tag's run as one polyline, an
    interface's as merged straight segments."""
    n = len(labels)
    change = [k for k in range(n) if labels[k] != labels[k - 1]]
    if not change:              # one label all round
        change = [0]
    start = change[0]
    order = [(start + j) % n for j in range(n)]
    runs, cur = [], [order[0]]
    for k in order[1:]:
        if labels[k] == labels[cur[-1]]:
            cur.append(k)
        else:
            runs.append(cur)
            cur = [k]
    runs.append(cur)
    edges = []
    for run in runs:
        nodes = [loop[k] for k in run] + [loop[run[-1] + 1]]
        pts = _drop_collinear(xy[nodes])
        kind, label = labels[run[0]]
        if kind == "tag":
            if len(pts) == 2:
                edges.append(Segment(tuple(pts[0]), tuple(pts[1]), label))
            else:
                edges.append(Polyline(pts, label))
        else:
            edges.extend(Segment(tuple(pts[j]), tuple(pts[j + 1]), None)
                         for j in range(len(pts) - 1))
    return edges


def _drop_collinear(p, rel: float = 1e-12) -> np.ndarray:
    """``p`` without the interior points on the line through their neighbours."""
    if len(p) <= 2:
        return p
    closed = bool(np.all(p[0] == p[-1]))
    a, b, c = p[:-2], p[1:-1], p[2:]
    cross = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (c[:, 0] - a[:, 0]) * (b[:, 1] - a[:, 1])
    scale = np.hypot(*(c - a).T) ** 2
    keep = np.r_[True, np.abs(cross) > rel * scale, True]
    out = p[keep]
    if closed and len(out) < 4:
        return p
    return out

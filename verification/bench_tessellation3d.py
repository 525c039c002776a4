"""3D box tessellation and Lloyd step: the Voronoi path against the Delaunay path, one run.

    python3 -m verification.bench_tessellation3d [--n 100000] [--cantilever 8000]
                                                [--bindings 10000] [--write]

On the same ``--n`` uniform random seeds in the unit cube (``default_rng(0)``), CPU seconds
of the process (``time.process_time``), in one process, per 1e5 cells:

- anchors: scipy's bare ``Voronoi`` and ``Delaunay`` of the seeds, ``shull.Delaunay`` (if
  installed); with ``--bindings N``, on the first N seeds, those three again and the voro++
  bindings that are installed (``pyvoro`` from pyvoro-rimoli: every cell with its faces;
  ``pyvoro2``: volumes only) and geogram's restricted Voronoi diagram (``geogram.Voronoi``
  in the cube as six tetrahedra), which return per-cell Python objects or tetrahedra, not
  a face structure (pyvoro-rimoli held 22 GB at 1e5 seeds: N is capped at 20000);
- ``box`` (the whole tessellation with the mirrors, ``meshing.solid.box``) with
  ``engine="voronoi"`` (before: one scipy Voronoi, faces from its ridges, volumes from the
  polygons) and ``engine="delaunay"`` with shull and with Qhull's Delaunay;
- one Lloyd step: before, ``voronoi_box(engine="voronoi")`` (the full cells, as every step
  did); after, :func:`meshing.solid.box.lloyd_step` (volumes and centroids from the
  tetrahedra only), with shull and with Qhull;
- the random-Lloyd cantilever of ``--cantilever`` polyhedra (box 0.1 x 0.1 x 0.8, 10 Lloyd
  iterations, seed 0): the whole mesh (seeding + tessellation) before (every step and the
  final cells through the Voronoi path) and after (``box(..., Random(h, lloyd=10))``), the
  largest seed difference between the two and the cell counts.

With ``--write`` stores verification/results/tessellation3d.json and .md. The machine is
shared: compare the rows of one run (CPU seconds; wall seconds in the JSON).
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from verification.common import RESULTS


def _timed(fn, *a, **k):
    c0, w0 = time.process_time(), time.perf_counter()
    out = fn(*a, **k)
    return out, time.process_time() - c0, time.perf_counter() - w0


def _engine(name):
    from meshing.solid import dual
    dual.ENGINE = name


def anchors(x):
    from scipy.spatial import Delaunay, Voronoi
    rows = {"scipy Voronoi (bare)": _timed(Voronoi, x)[1],
            "scipy Delaunay (bare)": _timed(Delaunay, x)[1]}
    try:
        import shull
        rows["shull Delaunay (bare)"] = _timed(shull.Delaunay, x)[1]
    except ImportError:
        pass
    return rows


def bindings(x):
    """The voro++ and geogram bindings that are installed, on the seeds ``x`` in the unit
    cube. pyvoro-rimoli held 2.3 GB for 1e4 seeds and 22 GB for 1e5 here (one Python dict of
    lists per cell): keep ``x`` small."""
    rows = {}
    n = len(x)
    try:
        import pyvoro
        rows["pyvoro-rimoli cells (voro++)"] = _timed(
            pyvoro.compute_voronoi, x.tolist(), [[0.0, 1.0]] * 3, 2.5 * n ** (-1 / 3))[1]
    except ImportError:
        pass
    try:
        import pyvoro2._core as p2
        nb = max(1, round(n ** (1 / 3) / 2.5))
        rows["pyvoro2 volumes only (voro++)"] = _timed(
            p2.compute_box_standard, x, np.arange(n, dtype=np.int32), [[0.0, 1.0]] * 3,
            [nb] * 3, [False] * 3, 8, (False, False, False))[1]
    except ImportError:
        pass
    try:
        import geogram
        cube = np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)], float)
        tets = np.array([[0, 1, 3, 7], [0, 3, 2, 7], [0, 2, 6, 7], [0, 6, 4, 7], [0, 4, 5, 7],
                         [0, 5, 1, 7]], np.uint32)
        rows["geogram restricted Voronoi"] = _timed(geogram.Voronoi, x.copy(), None, cube,
                                                    tets)[1]
    except ImportError:
        pass
    return rows


def old_random_mesh(lo, hi, h, lloyd, seed):
    """``box(lo, hi, Random(h, lloyd, seed))`` as it was: every Lloyd step and the final
    cells through one scipy Voronoi of the mirrored seeds."""
    from meshing.solid import box, voronoi_box
    rng = np.random.default_rng(seed)
    n = max(1, int(round(np.prod(hi - lo) / h**3)))
    x = lo + (hi - lo) * rng.random((n, 3))
    for _ in range(lloyd):
        x = voronoi_box(x, lo, hi, engine="voronoi")["centroid"]
    return box(lo, hi, x, engine="voronoi")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=100_000, help="seeds of the cube rows")
    ap.add_argument("--cantilever", type=int, default=8000, help="polyhedra of the cantilever")
    ap.add_argument("--bindings", type=int, default=0, metavar="N",
                    help="also time the voro++/geogram bindings that are installed, on the "
                    "first N seeds (with scipy and shull on the same N); at most 20000")
    ap.add_argument("--write", action="store_true", help="store tessellation3d.json/.md")
    a = ap.parse_args(argv)

    from meshing.solid import Random, box, dual, lloyd_step, voronoi_box
    lo, hi = np.zeros(3), np.ones(3)
    x = np.random.default_rng(0).random((a.n, 3))
    per = 1e5 / a.n
    _engine("auto")
    has_shull = dual.engine() == "shull"
    res = dict(n=a.n, shull=has_shull, anchors={}, box={}, lloyd={}, engines={})
    if a.bindings > 20000:
        ap.error("--bindings: at most 20000 seeds (pyvoro-rimoli's memory)")
    for k, v in anchors(x).items():
        res["anchors"][k] = v * per
        print(f"{k:<34}{v * per:8.2f} CPU s per 1e5", flush=True)
    if a.bindings:
        xb = x[:a.bindings]
        res["bindings_n"] = a.bindings
        res["bindings"] = {}
        for k, v in {**anchors(xb), **bindings(xb)}.items():
            res["bindings"][k] = v * 1e5 / a.bindings
            print(f"{k + f' ({a.bindings} seeds)':<48}{v * 1e5 / a.bindings:8.2f} CPU s per "
                  "1e5", flush=True)

    engines = [("voronoi", "qhull")] + [("delaunay", e) for e in
                                        (("shull", "qhull") if has_shull else ("qhull",))]
    ref = None
    for eng, dl in engines:
        _engine(dl)
        t, c, w = _timed(box, lo, hi, x, engine=eng)
        name = "voronoi" if eng == "voronoi" else f"delaunay {dl}"
        res["box"][name] = c * per
        res["engines"][name] = t.stats["engine"]
        print(f"box {name:<30}{c * per:8.2f} CPU s per 1e5  ({t.stats['engine']}, "
              f"Delaunay/Voronoi call {t.stats['qhull_time']:.2f} s wall)", flush=True)
        if ref is None:
            ref = t
        else:
            same = (t.n_links == ref.n_links and t.n_faces == ref.n_faces)
            dv = float(np.max(np.abs(t.volume - ref.volume) / ref.volume))
            res.setdefault("agreement", {})[name] = dict(same_counts=bool(same),
                                                         max_rel_volume=dv)
            print(f"    same link/face counts as voronoi: {same}; max rel volume diff {dv:.1e}")
    _engine("auto")
    _, c, _ = _timed(voronoi_box, x, lo, hi, engine="voronoi")
    res["lloyd"]["voronoi (before)"] = c * per
    print(f"Lloyd step voronoi (before)       {c * per:8.2f} CPU s per 1e5", flush=True)
    for dl in (("shull", "qhull") if has_shull else ("qhull",)):
        _engine(dl)
        _, c, _ = _timed(lloyd_step, x, lo, hi)
        res["lloyd"][f"moments {dl}"] = c * per
        print(f"Lloyd step moments {dl:<15}{c * per:8.2f} CPU s per 1e5", flush=True)
    _engine("auto")

    # the random-Lloyd cantilever
    clo, chi = np.zeros(3), np.array([0.1, 0.1, 0.8])
    h = float((np.prod(chi - clo) / a.cantilever) ** (1 / 3))
    old, c_old, w_old = _timed(old_random_mesh, clo, chi, h, 10, 0)
    new, c_new, w_new = _timed(box, clo, chi, Random(h, lloyd=10, seed=0))
    dx = float(np.abs(new.seeds - old.seeds).max() / h)
    res["cantilever"] = dict(cells=new.n_cells, h=h, before=c_old, after=c_new,
                             before_wall=w_old, after_wall=w_new, ratio=c_old / c_new,
                             max_seed_difference_over_h=dx, engine=new.stats["engine"],
                             same_counts=bool(new.n_links == old.n_links
                                              and new.n_faces == old.n_faces))
    print(f"cantilever {new.n_cells} polyhedra, 10 Lloyd: mesh {c_old:.2f} -> {c_new:.2f} CPU s "
          f"({c_old / c_new:.1f}x); seeds differ by {dx:.1e} h; same counts "
          f"{res['cantilever']['same_counts']}")
    best_box = min(v for k, v in res["box"].items() if k != "voronoi")
    best_ll = min(v for k, v in res["lloyd"].items() if k.startswith("moments"))
    res["summary"] = dict(box_before=res["box"]["voronoi"], box_after=best_box,
                          lloyd_before=res["lloyd"]["voronoi (before)"], lloyd_after=best_ll,
                          seeding_20_over_box=20 * best_ll / best_box,
                          seeding_10_over_box=10 * best_ll / best_box)
    import resource
    res["maxrss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(json.dumps(res["summary"], indent=1))
    if a.write:
        RESULTS.mkdir(exist_ok=True)
        (RESULTS / "tessellation3d.json").write_text(json.dumps(res, indent=1) + "\n")
        (RESULTS / "tessellation3d.md").write_text(table(res))
        print(f"wrote {RESULTS / 'tessellation3d.json'} and .md")
    return 0


def table(res) -> str:
    s = res["summary"]
    lines = [f"CPU seconds per 1e5 cells, {res['n']:,} uniform random seeds in the unit cube, one "
             "process (`python -m verification.bench_tessellation3d`):", "",
             "| what | CPU s per 1e5 |", "|---|---|"]
    for k, v in res["anchors"].items():
        lines.append(f"| {k} | {v:.2f} |")
    for k, v in res.get("bindings", {}).items():
        lines.append(f"| {k}, first {res['bindings_n']:,} seeds | {v:.2f} |")
    for k, v in res["box"].items():
        lines.append(f"| box tessellation, {k} | {v:.2f} |")
    for k, v in res["lloyd"].items():
        lines.append(f"| one Lloyd step, {k} | {v:.2f} |")
    c = res["cantilever"]
    lines += ["", f"Random-Lloyd cantilever, {c['cells']:,} polyhedra, 10 Lloyd iterations: mesh "
              f"{c['before']:.2f} -> {c['after']:.2f} CPU s ({c['ratio']:.1f}x). Twenty Lloyd steps "
              f"cost {s['seeding_20_over_box']:.2f} tessellations (ten: "
              f"{s['seeding_10_over_box']:.2f}).", ""]
    return "\n".join(lines)


if __name__ == "__main__":
    raise SystemExit(main())

"""The ``dem-static`` command line."""

from __future__ import annotations

import argparse
import json
import sys
import time


def _girkmann(args) -> int:
    from meshing import tessellate
    from verification import girkmann_geometry as G
    t0 = time.perf_counter()
    scene = G.scene(layers=args.layers, junction=args.junction_size, far=args.size)
    tess = tessellate(scene)
    out = {"particles": tess.n_cells, "links": tess.n_links, "free_faces": tess.n_faces,
           "shell_particles": int((tess.region == 0).sum()),
           "ring_particles": int((tess.region == 1).sum()),
           "area": float(tess.area.sum()), "exact_area": scene.area(),
           "dropped_links": tess.stats["dropped_links"],
           "times": {"mesh": time.perf_counter() - t0}}
    if args.json:
        print(json.dumps(out))
    else:
        for k, v in out.items():
            print(f"{k:>16}: {v}")
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="dem-static", description="Static Voronoi-cell DEM")
    sub = ap.add_subparsers(dest="command", required=True)
    g = sub.add_parser("girkmann", help="the Girkmann benchmark (shell on a stiffening ring)")
    g.add_argument("--size", type=float, default=0.05, help="spacing far from the junction (m)")
    g.add_argument("--junction-size", type=float, default=0.005, help="spacing at the junction (m)")
    g.add_argument("--layers", type=int, default=12, help="particle layers across the shell")
    g.add_argument("--json", action="store_true", help="print one JSON object")
    args = ap.parse_args(argv)
    return {"girkmann": _girkmann}[args.command](args)


if __name__ == "__main__":
    sys.exit(main())

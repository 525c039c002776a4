"""Validation and meshing time of a scene whose boundary has many points (issue 22, item 7).

    python3 -m verification.bench_boundary [--points 1000 8000 100000] [--write]

A unit disc written as a ``polygon`` of n points (n segments, one tag) and as two
``polyline`` edges of n points in all, seeded at h = 0.05 (about 1 400 particles), random
(10 Lloyd iterations) and conforming: the CPU seconds of ``validate_scene`` and of
``tessellate`` (the smallest of ``--repeat`` runs of each case, in this process; the machine
is shared, so compare within one run). ``--write`` writes verification/results/boundary_bench.json.
"""

from __future__ import annotations

import argparse
import gc
import json
import time
from pathlib import Path

RESULTS = Path(__file__).resolve().parent / "results" / "boundary_bench.json"


def scene(n: int, kind: str, seeding: str) -> dict:
    import numpy as np
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    pts = np.stack([np.cos(t), np.sin(t)], 1)
    region = {"name": "disc", "material": "m", "seeding": {"type": seeding, "h": 0.05}}
    if kind == "polygon":
        region.update(polygon=pts.tolist(), tags="rim")
    else:
        half = n // 2
        region["boundary"] = [
            {"type": "polyline", "points": pts[:half + 1].tolist(), "tag": "rim"},
            {"type": "polyline", "points": np.r_[pts[half:], pts[:1]].tolist(), "tag": "rim"}]
    return {"mode": "plane_stress", "materials": {"m": {"E": 1.0, "nu": 0.3}},
            "regions": [region]}


def run(n: int, kind: str, seeding: str, repeat: int = 3) -> dict:
    from dem_static.scene.parse import validate_scene
    from meshing import tessellate
    data = scene(n, kind, seeding)
    validate, mesh = [], []
    for _ in range(repeat):
        gc.collect()              # the previous run's objects freed, as in a fresh process
        c0 = time.process_time()
        spec = validate_scene(data, check_outputs=False)
        c1 = time.process_time()
        tess = tessellate(spec.scene, spec.size)
        c2 = time.process_time()
        validate.append(c1 - c0)
        mesh.append(c2 - c1)
        particles = int(tess.n_cells)
        del spec, tess
    return dict(points=n, boundary=kind, seeding=seeding, particles=particles,
                validate_cpu=round(min(validate), 3), mesh_cpu=round(min(mesh), 3),
                total_cpu=round(min(validate) + min(mesh), 3), repeat=repeat)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--points", type=int, nargs="+", default=[1000, 8000, 100000])
    ap.add_argument("--repeat", type=int, default=3,
                    help="runs of each case; the smallest CPU times are kept")
    ap.add_argument("--write", action="store_true", help="write the results JSON")
    args = ap.parse_args(argv)
    import warnings
    rows = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for n in args.points:
            for kind in ("polyline", "polygon"):
                for seeding in ("random", "conforming"):
                    rows.append(run(n, kind, seeding, args.repeat))
                    print(json.dumps(rows[-1]), flush=True)
    if args.write:
        RESULTS.write_text(json.dumps(dict(note="CPU seconds (the smallest of repeat runs), busy shared machine", rows=rows),
                                      indent=1) + "\n")
        print(f"wrote {RESULTS}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""A 40 x 40 plate with a central hole under uniaxial tension, whole (no symmetry), the hole
written with ``holes`` (issue 22, item 8).

    python3 -m verification.plate_hole [--write] [--reference]

- circle: radius 1, tension s0 along x; sigma_xx at the top of the hole (0, 1) against the
  finite-width value: Howland's strip, with Heywood's fit K_net = 2 + (1 - d/W)^3 of it, the
  gross factor K = K_net / (1 - d/W) = 3.0078 at d/W = 0.05 (Pilkey, Peterson's stress
  concentration factors, chart 4.1).
- ellipse: a = 2 along x, b = 1, tension s0 along y (across the major axis); sigma_yy at the
  tip (2, 0) (Inglis: 1 + 2 a / b = 5 in an infinite plate).

Both against the converged finite-element references of the same plates
(verification/results/plate_hole_reference.json, written by
``verification/plate_hole_fem.py``: P2 triangles, converged to 4 digits) when that file is
present. ``--reference`` adds the DEM's own convergence: the circle at half the spacing on
the hole, the ellipse extrapolated (Richardson f_0 + C h^p) through the spacings 3 h, 1.5 h
and h on the hole (half the spacing is refused by the memory estimate of the random seeding).

Random seeding (10 Lloyd iterations) graded by an edge refinement on the hole, at most 2e4
particles; point constraints 3-2-1 (ux, uy at (-15, 0), uy at (15, 0)). The stress is the
recovered field (``stress_at``) at the hole's edge. ``--write`` writes
verification/results/plate_hole.json.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

RESULTS = Path(__file__).resolve().parent / "results" / "plate_hole.json"
FEM = RESULTS.with_name("plate_hole_reference.json")
S0 = 1e6
HOWLAND = 2.0 + (1 - 0.05) ** 3 / 1.0          # K_net at d/W = 0.05
K_GROSS = HOWLAND / (1 - 0.05)


def scene(kind: str, h0: float, rate: float = 0.15, h_far: float = 2.0) -> dict:
    if kind == "circle":
        hole = [{"type": "arc", "center": [0, 0], "radius": 1.0, "start_deg": 0,
                 "end_deg": 360, "tag": "hole"}]
        bcs = [{"tag": "left", "type": "traction", "t": [-S0, 0]},
               {"tag": "right", "type": "traction", "t": [S0, 0]}]
    else:
        hole = [{"type": "ellipse", "center": [0, 0], "a": 2.0, "b": 1.0, "tag": "hole"}]
        bcs = [{"tag": "bottom", "type": "traction", "t": [0, -S0]},
               {"tag": "top", "type": "traction", "t": [0, S0]}]
    return {"mode": "plane_stress", "materials": {"m": {"E": 2e11, "nu": 0.3}},
            "size_field": {"h_far": h_far,
                           "refinements": [{"edge": "hole", "h": h0, "rate": rate}]},
            "regions": [{"name": "plate", "material": "m", "rectangle": [-20, -20, 20, 20],
                         "holes": [hole], "seeding": {"type": "random", "seed": 0}}],
            "bcs": bcs,
            "constraints": [{"near": [-15, 0], "ux": 0, "uy": 0},
                            {"near": [15, 0], "uy": 0}]}


def peak(kind: str, h0: float) -> dict:
    import warnings

    import numpy as np

    from dem_static import run_scene, stress_at
    t0 = time.perf_counter()
    c0 = time.process_time()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = run_scene(scene(kind, h0), write=False)
    if kind == "circle":
        value = stress_at(r, np.array([[0.0, 1.0]]))[0, 0] / S0
    else:
        value = stress_at(r, np.array([[2.0, 0.0]]))[0, 1] / S0
    return dict(kind=kind, h_hole=h0, particles=int(r.summary["particles"]),
                factor=float(value), wall_s=round(time.perf_counter() - t0, 2),
                cpu_s=round(time.process_time() - c0, 2))


CASES = {"circle": 0.01, "ellipse": 0.02 / 3}
LEVELS = (3.0, 1.5, 1.0)     # the reference: spacings h0 x these, extrapolated


def extrapolated(hs, fs) -> tuple[float, float]:
    """Richardson: (f_0, p) of f(h) = f_0 + C h^p through three (h, f)."""

    from scipy.optimize import brentq
    (h1, h2, h3), (f1, f2, f3) = hs, fs

    def g(p):
        return (f1 - f2) / (h1 ** p - h2 ** p) - (f2 - f3) / (h2 ** p - h3 ** p)
    p = brentq(g, 0.2, 4.0)
    c = (f2 - f3) / (h2 ** p - h3 ** p)
    return f3 - c * h3 ** p, p


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--write", action="store_true", help="write the results JSON")
    ap.add_argument("--reference", action="store_true",
                    help="also the DEM's own convergence (half the spacing; Richardson "
                         "from 3 spacings)")
    args = ap.parse_args(argv)
    fem = json.loads(FEM.read_text())["rows"] if FEM.exists() else {}
    rows = {}
    for kind, h0 in CASES.items():
        row = peak(kind, h0)
        if args.reference and kind == "circle":     # half the spacing on the hole
            fine = peak(kind, h0 / 2)
            row["levels"] = [fine]
            row["dem_reference"] = fine["factor"]
            row["error_vs_dem_reference"] = row["factor"] / fine["factor"] - 1
        elif args.reference:                        # finer is refused: extrapolated
            coarse = [peak(kind, h0 * m) for m in LEVELS[:-1]]
            f0, p = extrapolated([h0 * m for m in LEVELS],
                                 [c["factor"] for c in coarse] + [row["factor"]])
            row["levels"] = coarse
            row["dem_reference"] = f0
            row["dem_reference_order"] = p
            row["error_vs_dem_reference"] = row["factor"] / f0 - 1
        if kind in fem:
            row["fem_reference"] = fem[kind]["reference"]
            row["error_vs_fem"] = row["factor"] / fem[kind]["reference"] - 1
        for level in row.get("levels", []):
            if kind in fem:
                level["error_vs_fem"] = level["factor"] / fem[kind]["reference"] - 1
        if kind == "circle":
            row["howland"] = K_GROSS
            row["error_vs_howland"] = row["factor"] / K_GROSS - 1
        rows[kind] = row
        print(json.dumps(row), flush=True)
    if args.write:
        RESULTS.write_text(json.dumps(dict(note="wall and CPU seconds on a busy shared "
                                                "machine", rows=rows), indent=1) + "\n")
        print(f"wrote {RESULTS}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

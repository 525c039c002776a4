"""The figures the README quotes: the main job, the recipes, the examples and `verify`.

    python -m verification.headline [--repeat 3] [--write]

Runs, each as a user would from the command line (``dem-static ... --json``, a fresh process):
the Girkmann benchmark (default and the ``--target 0.35`` recipe), ``dem-static verify`` and
the README's 2D and 3D example scenes; times are the medians over ``--repeat`` runs of the
in-process totals the summaries print. Prints one JSON object; ``--write`` also stores it as
verification/results/headline.json, which README.md quotes through its markers
(``python -m verification.pages --write``).
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
CLI = [sys.executable, "-m", "dem_static"]


def cli_json(*args):
    """The JSON summary of ``dem-static ARGS --json --quiet`` and the process's wall time."""
    t0 = time.perf_counter()
    out = subprocess.run(CLI + list(args) + ["--json", "--quiet"], capture_output=True,
                         text=True, cwd=tempfile.gettempdir())
    wall = time.perf_counter() - t0
    if out.returncode not in (0, 1):
        raise SystemExit(f"dem-static {' '.join(args)} failed: {out.stderr.strip()}")
    return json.loads(out.stdout), wall, out.stderr


def girkmann(repeat, *args):
    runs = [cli_json("girkmann", *args) for _ in range(repeat)]
    d, _, err = runs[0]
    return {"particles": d["particles"], "Q": d["Q"], "M": d["M"],
            "Q_error_pct": 100 * d["Q_error"], "M_error_pct": 100 * d["M_error"],
            "estimate_Q_pct": 100 * d["estimate"]["Q_relative"] if d.get("estimate") else None,
            "estimate_M_pct": 100 * d["estimate"]["M_relative"] if d.get("estimate") else None,
            "time": statistics.median(r[0]["times"]["total"] for r in runs),
            "time_solve_path": statistics.median(
                r[0]["times"]["total"] - r[0]["times"].get("companion", 0.0) for r in runs),
            "reaction_rel": abs(d["reaction"]) / d["weight_per_radian"],
            "solver": d["solver"], "iterations": d["iterations"],
            "time_solve": statistics.median(r[0]["times"]["solve"] for r in runs),
            "warnings": err.lower().count("warning")}


def sector(repeat):
    """``girkmann --sector 2``: the section revolved 2 degrees, one cell thick."""
    runs = [cli_json("girkmann", "--sector", "2") for _ in range(repeat)]
    d = runs[0][0]
    return {key: d.get(key) for key in ("particles", "dofs", "Q", "M", "solver", "iterations")} | {
        "Q_error_pct": 100 * d["Q_error"], "M_error_pct": 100 * d["M_error"],
        "Q_vs_axisymmetric_pct": 100 * d["Q_vs_axisymmetric"],
        "M_vs_axisymmetric_pct": 100 * d["M_vs_axisymmetric"],
        "time": statistics.median(r[0]["times"]["total"] for r in runs)}


def scene(repeat, name):
    from dem_static.gallery import scene_path
    runs = [cli_json("run", str(scene_path(name))) for _ in range(repeat)]
    d = runs[0][0]
    return d, statistics.median(r[0]["times"]["total"] for r in runs), runs[0][2]


# the README's accuracy table: {key: (check prefix, quantity prefix)}, the largest value of
# the matching rows of ``dem-static verify`` and the largest particle count among them
ACCURACY = {
    "patch_2d": ("patch lloyd", "max u, stress error"),
    "patch_3d": ("3d patch lloyd", "max |u - G x|"),
    "lame_layered": ("lame arcs layered h=0.025", "max |sigma"),
    "lame_random": ("lame graded plane seed", "max |sigma"),
    "kirsch": ("kirsch", "max error anywhere"),
    "cantilever_2d": ("cantilever", "tip deflection"),
    "cantilever_3d": ("3d cantilever", "tip deflection"),
    "lame_3d": ("3d lame h=0.1", "max |u_r"),
}


def accuracy(rows):
    """{key: {"value", "error", "particles"}} of :data:`ACCURACY` from the verify rows."""
    out = {}
    for key, (check, quantity) in ACCURACY.items():
        sel = [r for r in rows if r["check"].startswith(check)
               and r["quantity"].startswith(quantity)]
        if sel:
            worst = max(sel, key=lambda r: r["error"])
            out[key] = {"value": worst["value"], "error": worst["error"],
                        "particles": max(r.get("particles", 0) for r in sel)}
    return out


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python -m verification.headline",
                                     description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeat", type=int, default=3, help="runs per timing (median)")
    parser.add_argument("--write", action="store_true",
                        help="store verification/results/headline.json")
    args = parser.parse_args(argv)
    out = {"girkmann": girkmann(args.repeat),
           "girkmann_target_035": girkmann(args.repeat, "--target", "0.35"),
           "girkmann_direct": girkmann(args.repeat, "--solver", "direct"),
           "girkmann_amg": girkmann(args.repeat, "--solver", "amg"),
           "girkmann_sector_2": sector(1)}
    t0 = time.perf_counter()
    rows, _, _ = cli_json("verify")
    out["verify"] = {"rows": len(rows), "passed": sum(r["passed"] for r in rows),
                     "wall": time.perf_counter() - t0, "accuracy": accuracy(rows)}
    d, t, err = scene(args.repeat, "cantilever")
    sec = d["sections"]["midspan"]
    out["cantilever"] = {"particles": d["particles"], "time": t, "Q": sec["Q"], "M": sec["M"],
                         "warnings": err.lower().count("warning")}
    d, t, err = scene(args.repeat, "beam3d")
    out["beam3d"] = {"particles": d["particles"], "time": t, "solver": d["solver"]["name"]
                     if isinstance(d.get("solver"), dict) else d.get("solver"),
                     "warnings": err.lower().count("warning")}
    text = json.dumps(out, indent=1, sort_keys=True)
    print(text)
    if args.write:
        (ROOT / "verification" / "results" / "headline.json").write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""The speed-accuracy trade: error against time for Girkmann and the Lame cylinder.

    python3 -m verification.speed_accuracy [--quick] [--only lame|girkmann] [--out DIR]

Families (each a curve of error against CPU time):
  Lame (axisymmetric tube a = 1, b = 2, H = 0.2, nu = 0.3, internal pressure, rollers):
    lattice / random / graded meshes refined in h, direct solver; amg with its tolerance as
    the knob; beta (flexion factor).
    Errors: ``u`` = max |u_r - exact| / u_r(a) over all particles, ``stress`` = the mean hoop
    stress of the inner layer against the exact one (the particle-level maximum is also kept).
  Girkmann (``dem_static.gallery.girkmann.run``, default consistent law): graded
    (junction_size with the default far size), the same graded meshes with the seed paper's
    laws (``volumetric="seed"``), uniform (size alone), layers, beta, amg with tolerances, and
    the ``--target`` recipes (``girkmann.recipe``: layered collar, bound measured over 27
    neighbouring meshes).
    Error = max(|Q error|, |M error|) against Devloo's DG-FEM values. Timed without the
    extrapolated error estimate of Q and M (``section_error="none"``): the cost of the answer;
    ``dem-static girkmann`` with explicit mesh options adds about 20 % for the estimate,
    ``--target`` does not run it.

Each run is timed with ``time.process_time`` (CPU seconds of this process: less sensitive
than wall time to the other jobs on a shared machine) and wall time; runs under
``REPEAT_BELOW`` CPU seconds are repeated ``--repeat`` times and the medians kept. A setting
is on the Pareto front when no other run of the same problem is both faster and more
accurate. The recommended setting for a target accuracy is the cheapest run whose error
meets it *and* whose next finer run in the same family meets it too (a single lucky
cancellation does not count); a ``--target`` recipe counts when its measured bound (worst
error over its 27 neighbouring meshes) meets the target.

Outputs: speed_accuracy.csv, speed_accuracy.json, speed_accuracy_recommend.csv.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import statistics
import sys
import time
from pathlib import Path

from verification.common import RESULTS, add_out, out_dir
TARGETS = (0.01, 0.003, 0.001, 0.0003)
REPEAT_BELOW = 2.0      # CPU s: runs cheaper than this are repeated (medians kept)
REPEAT = 3


def _timed(fn, **kw):
    """(result, error message, CPU s, wall s): medians of ``REPEAT`` runs when cheap."""
    cpus, walls = [], []
    while True:
        c0, t0 = time.process_time(), time.perf_counter()
        try:
            r = fn(**kw)
            err = None
        except Exception as exc:          # recorded, e.g. SolverError of amg on Girkmann
            r, err = {}, f"{type(exc).__name__}: {exc}"
        cpus.append(time.process_time() - c0)
        walls.append(time.perf_counter() - t0)
        if err or len(cpus) >= REPEAT or cpus[0] >= REPEAT_BELOW:
            return r, err, statistics.median(cpus), statistics.median(walls)


def lame_cases(quick=False, hmin=0.0025):
    hs = (0.08, 0.04, 0.02, 0.01) if quick else (0.08, 0.04, 0.02, 0.01, 0.005)
    for mesh in ("lattice", "random", "graded"):
        for h in hs + ((0.0025,) if mesh == "lattice" and not quick else ()):
            if h < hmin:
                continue
            yield dict(family=f"lame/{mesh}/direct", mesh=mesh, h=h, solver="direct")
    for mesh in ("lattice", "random"):
        for tol in (1e-3, 1e-4, 1e-6, 1e-8, 1e-10):
            yield dict(family=f"lame/{mesh}/amg-tol(h=0.01)", mesh=mesh, h=0.01, solver="amg",
                       tol=tol)
    for beta in (0.1, 0.5, 1.0, 2.0, 4.0):
        yield dict(family="lame/random/beta(h=0.02)", mesh="random", h=0.02, solver="direct",
                   beta=beta)


def girkmann_cases(quick=False):
    js = (0.01, 0.007, 0.005, 0.0035) if quick else (0.015, 0.01, 0.007, 0.005, 0.0035, 0.0025)
    for j in js:
        yield dict(family="girkmann/graded/direct", junction_size=j, solver="direct")
    for s in ((0.02, 0.01) if quick else (0.03, 0.02, 0.015, 0.01, 0.007)):
        yield dict(family="girkmann/uniform/direct", size=s, solver="direct")
    for layers in (4, 8, 12, 24):
        yield dict(family="girkmann/layers(js=0.005)", junction_size=0.005, layers=layers,
                   solver="direct")
    for beta in (0.25, 0.5, 2.0):
        yield dict(family="girkmann/beta(default mesh)", beta=beta, solver="direct")
    for tol in ((1e-6,) if quick else (1e-4, 1e-6, 1e-8)):
        yield dict(family="girkmann/amg-tol(default mesh)", solver="amg", tol=tol)
    for j in js:
        yield dict(family="girkmann/graded-seed-law/direct", junction_size=j, solver="direct",
                   volumetric="seed")
    for target in ((0.3,) if quick else (1.0, 0.3, 0.15, 0.1)):
        yield dict(family="girkmann/recipe(--target)/direct", target=target, solver="direct")


def run_lame(case):
    from verification.lame import lame_run
    kw = {k: v for k, v in case.items() if k not in ("family",)}
    r, err, cpu, wall = _timed(lame_run, **kw)
    row = dict(case, problem="lame", cpu=cpu, wall=wall, error_message=err)
    if not err:
        row.update(particles=r["particles"], error=r["u_error"], u_error=r["u_error"],
                   stress_error=r["stress_mean_error"], stress_max_error=r["stress_error"],
                   iterations=r["iterations"], residual=r["residual"])
    return row


def run_girkmann(case):
    from dem_static.gallery.girkmann import recipe, run
    kw = {k: v for k, v in case.items() if k not in ("family", "target")}
    extra = {}
    if "target" in case:            # what `dem-static girkmann --target PCT` runs
        bound, _, params = recipe(case["target"])
        kw.update(params)
        extra = dict(bound=bound / 100.0, recipe=json.dumps(params))
    r, err, cpu, wall = _timed(run, section_error="none", **kw)
    row = dict(case, problem="girkmann", cpu=cpu, wall=wall, error_message=err, **extra)
    if not err:
        row.update(particles=r["particles"], Q_error=r["Q_error"], M_error=r["M_error"],
                   error=max(abs(r["Q_error"]), abs(r["M_error"])),
                   iterations=r["iterations"], residual=r["residual"],
                   Q=r["Q"], M=r["M"])
    return row


def _isolated(fn, case):
    """``fn(case)`` in a forked child process: repeated pipelines in one process keep memory
    (about 5 kB per particle and Girkmann run), so each setting starts from a clean process
    and its CPU time is its own."""
    import multiprocessing
    with multiprocessing.get_context("fork").Pool(1) as pool:
        return pool.apply(fn, (case,))


def pareto(rows):
    ok = [r for r in rows if r.get("error") is not None]
    for r in ok:
        r["pareto"] = not any(o is not r and o["cpu"] <= r["cpu"] and o["error"] <= r["error"]
                              and (o["cpu"] < r["cpu"] or o["error"] < r["error"])
                              for o in ok if o["problem"] == r["problem"])
    return ok


def recommend(rows, problem, targets=TARGETS, key="error", per_family=False):
    """Cheapest robust setting per target accuracy (see module doc); with ``per_family`` one
    answer per mesh family (e.g. the best a Lloyd mesh can do)."""
    fam = {}
    for r in rows:
        if r["problem"] == problem and r.get(key) is not None and "/direct" in r["family"]:
            fam.setdefault(r["family"], []).append(r)
    if per_family:
        return [dict(rec, family=f) for f in sorted(fam)
                for rec in recommend([r for r in rows if r["family"] == f], problem, targets,
                                     key)]
    out = []
    for target in targets:
        best = None
        for family, rs in fam.items():
            rs = sorted(rs, key=lambda r: r["particles"])
            for k, r in enumerate(rs):
                finer_ok = k + 1 >= len(rs) or rs[k + 1][key] <= target
                if "bound" in r:        # a --target recipe: its measured bound decides
                    finer_ok = r["bound"] <= target
                if r[key] <= target and finer_ok:
                    if best is None or r["cpu"] < best["cpu"]:
                        best = r
                    break
        out.append(dict(problem=problem, metric=key, target=target,
                        setting=None if best is None else _setting(best),
                        particles=None if best is None else best["particles"],
                        error=None if best is None else best[key],
                        cpu=None if best is None else best["cpu"],
                        wall=None if best is None else best["wall"]))
    return out


def _setting(r):
    skip = {"family", "problem", "cpu", "wall", "error_message", "particles", "error",
            "u_error", "stress_error", "stress_max_error", "iterations", "residual", "Q", "M",
            "Q_error", "M_error", "pareto", "bound", "recipe"}
    return r["family"].split("/")[1] + ": " + ", ".join(
        f"{k}={v}" for k, v in r.items() if k not in skip)


def _front(rows, key):
    """The runs no other run beats in both CPU time and ``key``, by increasing CPU time."""
    best, out = math.inf, []
    for r in sorted(rows, key=lambda r: (r["cpu"], r[key])):
        if r[key] < best:
            best = r[key]
            out.append(r)
    return out


def plot(rows, out: Path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import NullFormatter
    fig, axes = plt.subplots(1, 3, figsize=(17, 5.6))
    panels = (("lame", "error", "Lame: max |u_r error| / u_r(a)"),
              ("lame", "stress_error", "Lame: inner hoop stress error (layer mean)"),
              ("girkmann", "error", "Girkmann: max(|dQ|/Q, |dM|/|M|)"))
    for ax, (problem, key, title) in zip(axes, panels):
        fams = sorted({r["family"] for r in rows if r["problem"] == problem})
        for f in fams:
            rs = sorted((r for r in rows if r["family"] == f and r.get(key) is not None),
                        key=lambda r: r["cpu"])
            if rs:
                style = "s" if "recipe" in f else "o-"    # recipes: separate meshes
                ax.loglog([r["cpu"] for r in rs], [max(r[key], 1e-7) for r in rs], style,
                          label=f.split("/", 1)[1], ms=5 if "recipe" in f else 4)
        front = _front([r for r in rows if r["problem"] == problem and r.get(key) is not None],
                       key)
        if front:
            ax.step([r["cpu"] for r in front], [max(r[key], 1e-7) for r in front], "-",
                    where="post", color="black", lw=2.2, alpha=0.35, label="Pareto front",
                    zorder=0)
        for t in TARGETS:
            ax.axhline(t, color="grey", lw=0.6, ls=":")
        ax.set_xlabel("CPU time (s)")
        ax.xaxis.set_minor_formatter(NullFormatter())     # no crowded minor tick labels
        ax.set_title(title, fontsize=10)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "speed_accuracy.png", dpi=110)
    plt.close(fig)


def write(rows, recs, out: Path, extra=None):
    out.mkdir(parents=True, exist_ok=True)
    cols = ["problem", "family", "mesh", "h", "size", "junction_size", "layers", "beta", "solver",
            "tol", "volumetric", "target", "bound", "particles", "error", "u_error",
            "stress_error", "stress_max_error", "Q_error",
            "M_error", "cpu", "wall", "iterations", "residual", "pareto", "error_message"]
    with open(out / "speed_accuracy.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, cols, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{v:.4g}" if isinstance(v, float) else v) for k, v in r.items()})
    with open(out / "speed_accuracy_recommend.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, ["problem", "family", "metric", "target", "setting", "particles",
                                "error", "cpu", "wall"])
        w.writeheader()
        w.writerows(recs)
    with open(out / "speed_accuracy.json", "w") as fh:
        json.dump(dict(rows=rows, recommend=recs, **(extra or {}),
                       date=time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime())), fh,
                  indent=1, default=str)


def main(argv=None) -> int:
    global REPEAT
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="fewer, coarser runs")
    ap.add_argument("--only", choices=("lame", "girkmann"))
    add_out(ap, "speed_accuracy.csv, .json and .png")
    ap.add_argument("--lame-hmin", type=float, default=0.0025,
                    help="finest Lame spacing (default 0.0025: the 32 000-particle lattice)")
    ap.add_argument("--repeat", type=int, default=REPEAT,
                    help=f"runs of a setting under {REPEAT_BELOW} CPU s (median kept)")
    ap.add_argument("--replot", action="store_true",
                    help="no runs: recompute the Pareto front, recommendations and plot from "
                         "speed_accuracy.json")
    args = ap.parse_args(argv)
    REPEAT = max(1, args.repeat)
    source = args.out or RESULTS             # what --replot reads
    args.out = out_dir(args, "speed_accuracy")
    rows = []
    jobs = []
    if args.only in (None, "lame"):
        jobs += [(run_lame, c) for c in lame_cases(args.quick, args.lame_hmin)]
    if args.only in (None, "girkmann"):
        jobs += [(run_girkmann, c) for c in girkmann_cases(args.quick)]
    import dem_static.gallery.girkmann  # noqa: F401  (imported once, before the forks:
    import dem_static.solvers  # noqa: F401   a child's CPU time is then the run alone)
    import verification.lame  # noqa: F401
    extra = {}
    if args.replot:                     # keep the rows and the notes on how they were run
        data = json.loads((source / "speed_accuracy.json").read_text())
        rows, jobs = data["rows"], []
        extra = {k: data[k] for k in ("command", "note") if k in data}
    for fn, case in jobs:
        row = _isolated(fn, case)
        rows.append(row)
        msg = row["error_message"] or ""
        print(f"{row['family']:<34}{row.get('particles', ''):>8} err {row.get('error', float('nan')):.2e} "
              f"cpu {row['cpu']:7.2f} s  {msg[:90]}", flush=True)
    pareto(rows)
    recs = []
    if any(r["problem"] == "lame" for r in rows):
        for key in ("error", "stress_error"):
            recs += [dict(r, family="any") for r in recommend(rows, "lame", key=key)]
            recs += recommend(rows, "lame", key=key, per_family=True)
    if any(r["problem"] == "girkmann" for r in rows):
        recs += [dict(r, family="any") for r in recommend(rows, "girkmann")]
        recs += recommend(rows, "girkmann", per_family=True)
    write(rows, recs, args.out, extra)
    plot(rows, args.out)
    for r in recs:
        print(f"{r['problem']:<9}{r['family']:<26}{r['metric']:<13}{r['target']:<7} -> {r['setting']} "
              f"(N {r['particles']}, err {r['error']}, cpu {r['cpu']})")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""The DEM against the P2 finite-element peer on the fully clamped 3D cantilever, side by side.

    python3 -m verification.bench_vs_fem3d [--random 4,6,8,10,12] [--cubic 4,6,8,10,12]
        [--p2 2,3,4,6,8] [--p1 4,8] [--repeat 3] [--spread 4,6 --seeds 5] [--write]
    python3 -m verification.bench_vs_fem3d --render     # re-analyse the stored rows

The beam: b x b x 8b (E = 1, nu = 0.3, b = 1, L = 8), zmin prescribed 0, a uniform shear
traction P / b^2 (P = 1e-4) along y on zmax. The tip deflection is the area-mean over the zmax
faces of each owner's rigid motion at the face centroid
(:func:`dem_static.verify.face_mean_displacement`), divided by Timoshenko's
P L^3 / (3 E I) + P L / (kappa G A), kappa = 10 (1 + nu) / (12 + 11 nu) (Cowper).

DEM side, in-process: :func:`meshing.solid.box` with ``Random(1/n, lloyd=10)`` (random Lloyd
cells, n across) or ``Cubic(1/n)``, :func:`dem_static.solid.build_model3d`, the solver ``auto``
(assembly inside it), the face mean: wall and CPU time of each stage, medians of ``--repeat``
runs for runs under 5 s (one run above).

FEM side: the peer ``cantilever3d_fem.py ORDER M`` (scikit-fem P1/P2 tetrahedra, PyAMG smoothed
aggregation with the rigid-body modes in CG; its printed ``total``: mesh -> assemble -> solve,
without interpreter start-up), run in its own environment: ``FEM_PYTHON`` (default
/work/fem/bin/python), ``FEM_SCRIPT`` (default ../shared/peers/cantilever3d_fem.py), never
imported. Without them the benchmark says so on one line and exits 2. The DEM and FEM runs
alternate, size by size, so the machine's load falls on both alike; the load average is
recorded.

Equal accuracy: both sides converge to the same limit (about 0.992 of Timoshenko: the clamped
root holds the Poisson contraction). The limit is the P2 sequence extrapolated (the power law
r + c h^p through its three finest meshes, h = 1/m); each method's error |ratio - limit| against its wall time is
fitted on log-log (least squares, time = a err^b) and the DEM / FEM time ratio reported at
0.5, 0.2 and 0.1 % from the limit, from the
cheapest measured run of each model within that distance (and from the fits); again with the
cubic DEM's own extrapolated limit, to show how much the verdict hangs on the limit. The random
cells are one seed; ``--spread`` sizes are rerun over ``--seeds`` seeds for the ratio's spread.

``--write`` writes bench_vs_fem3d.json and bench_vs_fem3d.md to verification/results/.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")       # both sides (the peer inherits it)

import json
import re
import statistics
import subprocess
import sys
import time
from pathlib import Path

from verification.common import RESULTS, parser, save

E, NU, B, L, P = 1.0, 0.3, 1.0, 8.0, 1e-4
TARGETS = (0.005, 0.002, 0.001)         # relative distance from the converged ratio
CHEAP = 5.0                       # repeat runs shorter than this (s)

FEM_PYTHON = os.environ.get("FEM_PYTHON", "/work/fem/bin/python")
FEM_SCRIPT = os.environ.get(
    "FEM_SCRIPT",
    str(Path(__file__).resolve().parents[2] / "shared" / "peers" / "cantilever3d_fem.py"))
if not Path(FEM_SCRIPT).exists():
    FEM_SCRIPT = "/work/shared/peers/cantilever3d_fem.py"

LINE = re.compile(r"P(\d) tets, (\d+) hexes across \((\d+) dofs\): tip / Timoshenko = "
                  r"([-+0-9.eE]+), assembly ([0-9.]+) s, AMG-CG ([0-9.]+) s \((\d+) its\), "
                  r"total ([0-9.]+) s")


def timoshenko() -> float:
    """Timoshenko's tip deflection of the cantilever, Cowper's shear coefficient."""
    I, A, G = B**4 / 12, B * B, E / (2 * (1 + NU))
    kappa = 10 * (1 + NU) / (12 + 11 * NU)
    return P * L**3 / (3 * E * I) + P * L / (kappa * G * A)


def dem_once(kind: str, n: int, seed: int = 0) -> dict:
    """One DEM pipeline: mesh -> model -> assemble + solve (``auto``) -> tip face mean."""
    from dem_static import Problem, solve
    from dem_static.materials import Material
    from dem_static.solid import build_model3d
    from dem_static.verify import face_mean_displacement
    from meshing import _timer
    from meshing.solid import Cubic, Random, box

    seeding = Random(1.0 / n, lloyd=10, seed=seed) if kind == "random" else Cubic(1.0 / n)
    wall, cpu = {}, {}

    def stage(name, fn):
        t0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        wall[name], cpu[name] = time.perf_counter() - t0, time.process_time() - c0
        return out

    _timer.reset()
    tess = stage("mesh", lambda: box((0, 0, 0), (B, B, L), seeding))
    model = stage("model", lambda: build_model3d(tess, Material(E, NU)))

    def setup():
        prob = Problem(model)
        prob.prescribe("zmin", (0.0, 0.0, 0.0))
        prob.traction("zmax", (0.0, P / B**2, 0.0))
        return prob

    prob = stage("loads", setup)
    sol = stage("solve", lambda: solve(prob, "auto"))
    tip = stage("post", lambda: face_mean_displacement(prob, sol, "zmax")[1])
    info = sol.info
    wall["assemble"] = info.get("assemble_time", 0.0)
    wall["solve"] -= wall["assemble"]                 # the solve's own assembly apart
    seed_wall = tess.stats.get("seeding_time", 0.0)
    return dict(kind=kind, n=n, particles=model.n_particles, dofs=6 * model.n_particles,
                ratio=tip / timoshenko(), wall=sum(wall.values()), cpu=sum(cpu.values()),
                stages=wall, seeding=seed_wall, solver=info.get("solver"),
                iterations=info.get("iterations"))


def medians(once, repeat, keys) -> dict:
    """``once()`` repeated up to ``repeat`` times while a run is cheap (one run otherwise):
    the last run's record with the medians of ``keys`` and of every stage."""
    runs = [once()]
    while len(runs) < repeat and runs[0]["wall"] < CHEAP:
        runs.append(once())
    r = dict(runs[-1])
    for k in keys:
        r[k] = statistics.median(x[k] for x in runs)
    r["stages"] = {k: statistics.median(x["stages"][k] for x in runs) for k in r["stages"]}
    r["runs"] = len(runs)
    return r


def dem(kind: str, n: int, repeat: int) -> dict:
    """Median wall / CPU (and stages) of ``repeat`` runs when a run is cheap, else one run."""
    return medians(lambda: dem_once(kind, n), repeat, ("wall", "cpu", "seeding"))


def fem_once(order: int, m: int) -> dict:
    """One run of the peer at ``m`` hexes across: its parsed line, plus its CPU (child rusage)."""
    c0 = os.times()
    out = subprocess.run([FEM_PYTHON, FEM_SCRIPT, str(order), str(m)], capture_output=True,
                         text=True, check=True).stdout
    c1 = os.times()
    g = LINE.search(out)
    if g is None:
        raise RuntimeError(f"unexpected output of the peer: {out.strip()[:200]}")
    return dict(kind=f"P{order}", n=m, dofs=int(g[3]), ratio=float(g[4]), wall=float(g[8]),
                stages=dict(assemble=float(g[5]), solve=float(g[6])), iterations=int(g[7]),
                process_cpu=(c1.children_user + c1.children_system
                             - c0.children_user - c0.children_system))


def fem(order: int, m: int, repeat: int, startup: float = 0.0) -> dict:
    """Median of ``repeat`` peer runs when cheap; ``cpu``: the process CPU less ``startup``."""
    r = medians(lambda: fem_once(order, m), repeat, ("wall", "process_cpu"))
    r["cpu"] = max(r["process_cpu"] - startup, 0.0)
    return r


def power_limit(rows):
    """The limit of a sequence of ratios: the power law r_inf + c h^p (h = 1/n) through its
    three finest rows, (r_inf, p); the finest ratio and None when that has no root in p."""
    from scipy.optimize import brentq

    rs = sorted(rows, key=lambda r: r["n"])[-3:]
    if len(rs) < 3:
        return rs[-1]["ratio"], None
    (h1, r1), (h2, r2), (h3, r3) = [(1.0 / r["n"], r["ratio"]) for r in rs]
    # r(h) = r_inf + c h^p through the three points: solve for p, then c and r_inf
    def f(p):
        return (r1 - r2) / (r2 - r3) - (h1**p - h2**p) / (h2**p - h3**p)
    try:
        p = brentq(f, 0.2, 8.0)
    except ValueError:
        return rs[-1]["ratio"], None
    c = (r2 - r3) / (h2**p - h3**p)
    return float(r3 - c * h3**p), float(p)


def fit(rows, limit):
    """time = a err^b, least squares on log-log over the rows; (a, b, err range)."""
    import numpy as np

    pts = [(abs(r["ratio"] - limit) / limit, r["wall"]) for r in rows]
    pts = [(e, t) for e, t in pts if e > 0]
    if len(pts) < 2:
        return None
    x, y = np.log(np.array(pts)).T
    b, loga = np.polyfit(x, y, 1)
    return dict(a=float(np.exp(loga)), b=float(b), err_min=float(min(e for e, _ in pts)),
                err_max=float(max(e for e, _ in pts)))


def time_at(f, err):
    return None if f is None else f["a"] * err ** f["b"]


def compare(rows, limit, worst=None, key="wall"):
    """At each target distance from ``limit``: the cheapest measured run of each model within
    it and the DEM / P2 ratios of those, and the log-log fits' times and ratios. ``worst``:
    {n: (min, max) ratio over seeds} of random sizes, whose error is then the worst seed's.
    ``key``: "wall" or "cpu" (the FEM's: its process CPU less the interpreter's start-up)."""
    err = {id(r): abs(r["ratio"] - limit) / limit for r in rows}
    for r in rows:
        if worst and r["kind"] == "random" and r["n"] in worst:
            err[id(r)] = max(abs(v - limit) / limit for v in (r["ratio"], *worst[r["n"]]))
    fits = {kind: fit([r for r in rows if r["kind"] == kind], limit)
            for kind in ("random", "cubic", "P2", "P1")}
    out = []
    for target in TARGETS:
        t = {kind: time_at(fits[kind], target) for kind in fits}
        c = dict(error=target, times=t,
                 inside={k: (fits[k] is not None
                             and fits[k]["err_min"] <= target <= fits[k]["err_max"])
                         for k in fits})
        best = {}
        for k in fits:
            ok = [r for r in rows if r["kind"] == k and err[id(r)] <= target]
            best[k] = min(ok, key=lambda r: r[key]) if ok else None
        c["cheapest"] = {k: (None if r is None else dict(n=r["n"], wall=r["wall"], cpu=r["cpu"],
                                                          error=err[id(r)], dofs=r["dofs"]))
                         for k, r in best.items()}
        for kind in ("random", "cubic"):
            c[f"{kind}_over_P2"] = (t[kind] / t["P2"]) if t[kind] and t["P2"] else None
            c[f"{kind}_over_P2_measured"] = (best[kind][key] / best["P2"][key]
                                             if best[kind] and best["P2"] else None)
        out.append(c)
    return fits, out


def analyse(rows, spread=()) -> dict:
    """The converged ratio (P2 extrapolated), each row's distance from it, the comparison at
    the target distances; the same comparison with the cubic DEM's own extrapolated limit (how
    much the verdict hangs on the limit)."""
    limit, order = power_limit([r for r in rows if r["kind"] == "P2"])
    limit_cubic, order_cubic = power_limit([r for r in rows if r["kind"] == "cubic"])
    for r in rows:
        r["error"] = abs(r["ratio"] - limit) / limit
    fits, cmp = compare(rows, limit)
    _, cmp_cubic = compare(rows, limit_cubic)
    worst = {sp["n"]: (sp["min"], sp["max"]) for sp in spread}
    _, cmp_seeds = compare(rows, limit, worst) if worst else (None, cmp)
    _, cmp_cpu = compare(rows, limit, worst, key="cpu")
    res = dict(limit=limit, p2_order=order, limit_cubic=limit_cubic, cubic_order=order_cubic,
               timoshenko=timoshenko(), fits=fits, compare=cmp, compare_cubic_limit=cmp_cubic)
    res["compare_cpu"] = cmp_cpu
    for c, cc, cs, cu in zip(cmp, cmp_cubic, cmp_seeds, cmp_cpu):
        tag = f"{1000 * c['error']:g}".replace(".", "")          # 0.5 % -> "5", 0.2 % -> "2"
        for kind in ("random", "cubic"):
            res[f"{kind}_over_P2_{tag}"] = c[f"{kind}_over_P2_measured"]
            res[f"{kind}_over_P2_{tag}_cubic_limit"] = cc[f"{kind}_over_P2_measured"]
        res[f"random_over_P2_{tag}_any_seed"] = cs["random_over_P2_measured"]
        res[f"random_{tag}_any_seed"] = cs["cheapest"]["random"]
        for kind in ("random", "cubic"):        # CPU, random: the worst seed at --spread sizes
            res[f"{kind}_over_P2_{tag}_cpu"] = cu[f"{kind}_over_P2_measured"]
    return res


def _f(v):
    return "–" if v is None else f"{v:.2f}"


def load() -> list:
    return [round(v, 2) for v in os.getloadavg()]


def main(argv=None):
    ap = parser(__doc__.splitlines()[0] + "\n\n" + "\n".join(__doc__.splitlines()[2:]),
                write="bench_vs_fem3d.json and bench_vs_fem3d.md into verification/results/")
    ap.add_argument("--random", default="4,6,8,10,12", help="random-Lloyd cells across (n)")
    ap.add_argument("--cubic", default="4,6,8,10,12", help="cubic cells across (n)")
    ap.add_argument("--p2", default="2,3,4,6,8", help="P2 meshes, hexes across (m)")
    ap.add_argument("--p1", default="4,8", help="P1 meshes, for reference ('' for none)")
    ap.add_argument("--repeat", type=int, default=3, help="runs of a cheap size (median)")
    ap.add_argument("--spread", default="4,6",
                    help="random-Lloyd sizes whose tip ratio is also taken over --seeds seeds")
    ap.add_argument("--seeds", type=int, default=5, help="seeds of the --spread runs")
    ap.add_argument("--render", action="store_true",
                    help="no runs: re-analyse the rows of bench_vs_fem3d.json, rewrite both files")
    a = ap.parse_args(argv)
    if a.render:
        src = RESULTS / "bench_vs_fem3d.json"
        if not src.exists():
            print(f"bench_vs_fem3d: --render needs {src}, not there (run with --write first)",
                  file=sys.stderr)
            return 2
        old = json.loads(src.read_text())
        if "fem_startup_cpu" not in old:
            print("bench_vs_fem3d: --render needs rows with the peer's CPU (rerun with --write)",
                  file=sys.stderr)
            return 2
        res = analyse(old["rows"], old.get("spread", []))
        res.update(args=old["args"], loadavg=old["loadavg"], rows=old["rows"],
                   spread=old.get("spread", []), fem_startup_cpu=old.get("fem_startup_cpu"))
        save(src, json.dumps(res, indent=1), True)
        save(RESULTS / "bench_vs_fem3d.md", markdown(res), True)
        return 0
    if not (Path(FEM_PYTHON).exists() and Path(FEM_SCRIPT).exists()):
        print(f"bench_vs_fem3d: needs the finite-element peer, not installed (FEM_PYTHON="
              f"{FEM_PYTHON}, FEM_SCRIPT={FEM_SCRIPT}: set both to its python and script)",
              file=sys.stderr)
        return 2
    ints = lambda s: [int(v) for v in s.split(",") if v.strip()]       # noqa: E731
    jobs_dem = [("random", n) for n in ints(a.random)] + [("cubic", n) for n in ints(a.cubic)]
    jobs_fem = [(2, m) for m in ints(a.p2)] + [(1, m) for m in ints(a.p1)]
    loads = [load()]
    print(f"load average {loads[0]}; OPENBLAS_NUM_THREADS={os.environ['OPENBLAS_NUM_THREADS']}"
          f"; peer {FEM_SCRIPT}", flush=True)
    dem_once("cubic", 2)                        # warm-up (imports) of both sides
    startup = fem_once(1, 1)["process_cpu"]     # the peer's start-up + imports (+ a 1-hex run)
    rows = []
    for k in range(max(len(jobs_dem), len(jobs_fem))):        # alternate DEM and FEM
        for job, run in ((jobs_dem, lambda j: dem(*j, a.repeat)),
                         (jobs_fem, lambda j: fem(*j, a.repeat, startup))):
            if k < len(job):
                r = run(job[k])
                rows.append(r)
                st = ", ".join(f"{s} {v:.2f}" for s, v in r["stages"].items())
                print(f"{r['kind']:>6} {r['n']:>3} across: {r['dofs']:>7} DOFs, tip / Timoshenko "
                      f"{r['ratio']:.5f}, {r['wall']:.2f} s ({st}; {r['runs']} run(s))",
                      flush=True)
        loads.append(load())
    spread = []
    for n in ints(a.spread):                  # how much one random seed's ratio can move
        rs = [dem_once("random", n, seed)["ratio"] for seed in range(a.seeds)]
        spread.append(dict(n=n, seeds=a.seeds, min=min(rs), max=max(rs),
                           mean=statistics.fmean(rs)))
        print(f"random {n} across over {a.seeds} seeds: tip / Timoshenko {min(rs):.5f} .. "
              f"{max(rs):.5f}", flush=True)
    loads.append(load())
    result = analyse(rows, spread)
    result.update(args=dict(random=a.random, cubic=a.cubic, p2=a.p2, p1=a.p1, repeat=a.repeat,
                            spread=a.spread, seeds=a.seeds),
                  loadavg=loads, rows=rows, spread=spread, fem_startup_cpu=startup)
    print(f"converged ratio (P2 extrapolated) {result['limit']:.5f}, P2 tip error ~ "
          f"h^{result['p2_order']:.2f}; the cubic DEM's own extrapolation "
          f"{result['limit_cubic']:.5f}")
    for c in result["compare"]:
        print(f"within {100 * c['error']:.1f} % of the limit, cheapest runs: " + ", ".join(
            f"{k} {v['n']} across {v['wall']:.2f} s" for k, v in c["cheapest"].items() if v)
            + f"; DEM / P2 random {_f(c['random_over_P2_measured'])}, cubic "
            f"{_f(c['cubic_over_P2_measured'])}")
    save(RESULTS / "bench_vs_fem3d.json", json.dumps(result, indent=1), a.write)
    save(RESULTS / "bench_vs_fem3d.md", markdown(result), a.write)
    return 0


def markdown(res) -> str:
    """The table of the runs and the comparison at equal accuracy."""
    a = res["args"]
    cmd = ("python3 -m verification.bench_vs_fem3d --random {random} --cubic {cubic} --p2 {p2} "
           "--p1 {p1} --repeat {repeat} --spread {spread} --seeds {seeds} --write").format(**a)
    lines = [f"Produced by `{cmd}` (busy shared machine, load average "
             f"{min(v[0] for v in res['loadavg']):.1f} to {max(v[0] for v in res['loadavg']):.1f}"
             "; DEM and FEM runs alternated). Times in s, wall; the DEM's stages: mesh (seeding "
             "with the Lloyd steps + tessellation), model, assemble, solve (`auto`); CPU: the "
             "pipeline's process CPU. FEM: the peer's mesh + assembly and its AMG-CG; its CPU is "
             "the peer process's less its start-up (interpreter and imports: "
             f"{res['fem_startup_cpu']:.2f} s CPU, a one-hex run included).", "",
             f"Converged tip / Timoshenko: {res['limit']:.5f} (P2's three finest meshes "
             f"extrapolated, error ~ h^{res['p2_order']:.2f}); the cubic DEM's own extrapolation "
             f"gives {res['limit_cubic']:.5f}.", "",
             "| model | across | DOFs | tip / Timoshenko | from limit | wall | CPU | mesh "
             "(seeding) | model | assemble | solve | solver |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in res["rows"]:
        s = r["stages"]
        if r["kind"] in ("random", "cubic"):
            it = "" if r["solver"] == "direct" else f" ({r['iterations']} it)"
            rest = (f"{s['mesh']:.2f} ({r['seeding']:.2f}) | {s['model']:.2f} | "
                    f"{s['assemble']:.2f} | {s['solve']:.2f} | {r['solver']}{it}")
            name = "DEM random Lloyd" if r["kind"] == "random" else "DEM cubic"
            cpu = r["cpu"]
        else:
            rest = (f"{s['assemble']:.2f} (with the mesh) | – | – | {s['solve']:.2f} | "
                    f"PyAMG-CG ({r['iterations']} it)")
            name = f"FEM {r['kind']}"
            cpu = r["cpu"]
        lines.append(f"| {name} | {r['n']} | {r['dofs']} | {r['ratio']:.5f} | "
                     f"{100 * r['error']:.2f} % | {r['wall']:.2f} | {cpu:.2f} | {rest} |")
    for sp in res.get("spread", []):
        lines.append(f"\nRandom Lloyd, {sp['n']} across, over {sp['seeds']} seeds: tip / "
                     f"Timoshenko {sp['min']:.5f} to {sp['max']:.5f} (mean {sp['mean']:.5f}; "
                     f"{100 * (sp['min'] - res['limit']) / res['limit']:+.2f} to "
                     f"{100 * (sp['max'] - res['limit']) / res['limit']:+.2f} % from the limit).")
    head = ["| from limit | DEM random | DEM cubic | FEM P2 | FEM P1 | random / P2 | cubic / P2 |",
            "|---|---|---|---|---|---|---|"]
    lines += ["", "Cheapest measured run within a distance from the converged ratio (wall s; "
              "cells or hexes across in brackets; the ratios in brackets: the same with the "
              "cubic DEM's limit):", ""] + head
    for c, cc in zip(res["compare"], res["compare_cubic_limit"]):
        def best(k):
            r = c["cheapest"][k]
            return "none" if r is None else f"{r['wall']:.2f} ({r['n']})"
        lines.append(f"| {100 * c['error']:.1f} % | {best('random')} | {best('cubic')} | "
                     f"{best('P2')} | {best('P1')} | "
                     + " | ".join(f"{_f(c[k + '_over_P2_measured'])} "
                                  f"({_f(cc[k + '_over_P2_measured'])})"
                                  for k in ("random", "cubic")) + " |")
    if res.get("spread"):
        lines += ["", "Random Lloyd cells with the worst of the seeds above at the --spread sizes: "
                  + "; ".join(f"within {100 * c['error']:.1f} %: "
                              + ("none" if res[f"random_{t}_any_seed"] is None else
                                 f"{res[f'random_{t}_any_seed']['wall']:.2f} s "
                                 f"({res[f'random_{t}_any_seed']['n']} across), random / P2 "
                                 f"{_f(res[f'random_over_P2_{t}_any_seed'])}")
                              for c, t in zip(res["compare"], ("5", "2", "1"))) + "."]
    lines += ["", "In CPU time (the random cells with the worst seed at the --spread sizes): "
              + "; ".join(f"within {100 * c['error']:.1f} %: random / P2 "
                          f"{_f(res[f'random_over_P2_{t}_cpu'])}, cubic / P2 "
                          f"{_f(res[f'cubic_over_P2_{t}_cpu'])}"
                          for c, t in zip(res["compare"], ("5", "2", "1"))) + "."]
    lines += ["", "The same from the fits time = a err^b per model (* = outside that model's "
              "measured errors, extrapolated: not a measurement):", ""] + head
    for c in res["compare"]:
        def cell(k):
            t = c["times"][k]
            return "–" if t is None else f"{t:.2f}{'' if c['inside'][k] else '*'}"
        lines.append(f"| {100 * c['error']:.1f} % | {cell('random')} | {cell('cubic')} | "
                     f"{cell('P2')} | {cell('P1')} | {_f(c['random_over_P2'])} | "
                     f"{_f(c['cubic_over_P2'])} |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    sys.exit(main())

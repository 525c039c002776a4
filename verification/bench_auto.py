"""Direct against amg on the main scene kinds: the measurements that fit ``solver="auto"``.

    python3 -m verification.bench_auto [--repeat 3] [--cases hex1e4_0.3_c,gk2e4,box10,...]
                                       [--refit] [--write-constants] [--only-fit]

Every case runs in its own subprocess (so its peak memory is its own), which assembles the
stiffness once and then times ``direct`` and ``amg`` back to back, alternating (direct, amg,
direct, amg, ...; each run on a fresh :class:`~dem_static.solvers.FreeSystem`: nothing of the
former run's setup is reused), ``--repeat`` times each; a solver whose run took longer than
``--long`` seconds is not repeated. Times are CPU seconds (``time.process_time``, all threads)
and wall seconds of the backend's ``run`` (factorisation or AMG setup + solve) with the
backends' default options, as ``solve`` runs them; the median is kept. A case whose peak,
extrapolated from the largest smaller measured case of its family (the SuperLU fill grown
like N^1.3), exceeds ``--lock-gb`` (3.5 GB), or without such a case from ``--lock-above``
(10^5) particles, runs under ``flock /tmp/dem-bigrun.lock``; one whose direct run would peak
above ``--direct-max`` (10 GB) runs amg alone (the direct column says so: auto's memory check
refuses the factor there). With nu = 0 both laws give the same K: the blocks are measured
with both up to 3e4 particles (the spread of two measurements of one matrix), with the
consistent law above.

Cases (``--cases``, comma separated):

- ``hex{N}_{nu}_{law}`` / ``rnd{N}_{nu}_{law}``: the plane-strain 2 x 1 block of
  verification/scaling.py (hexagonal lattice / random Lloyd cells, about N particles,
  E = 1 GPa, bottom wall, top traction), law ``c`` (consistent, the default) or ``s`` (seed);
- ``gk{N}``: the Girkmann benchmark (axisymmetric, nu = 0, the default graded mesh refined by
  the junction spacing of verification/scaling.py to about N particles);
- ``box{n}``: 3D cubic-lattice box of n^3 particles, nu = 0.3, clamped base, end traction;
- ``wedge{layers}``: the 3D Girkmann wedge of 2 degrees (one cell thick: a thin shell).

Outputs: ``verification/results/auto_bench.json`` (every measured case, with the features of
the cost model) and ``auto_bench.md`` (the table: case, N, direct s, amg s, auto's pick with
the constants of :mod:`dem_static.costs`, regret = pick / best; then the refit and the table
with the refitted constants). ``--refit`` reanalyses the stored JSON without measuring;
``--write-constants`` writes the refitted constants into dem_static/costs.py (between its
``FITTED`` markers).
"""

from __future__ import annotations

import argparse
import json
import math
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from verification.common import RESULTS

LOCK = "/tmp/dem-bigrun.lock"
SIZES = ("1e3", "3e3", "1e4", "3e4", "1e5", "2e5")
# with nu = 0 both laws give the same K (no volumetric term): measured twice up to 3e4 (the
# spread of two measurements of one matrix), once above
BLOCKS = tuple(f"{kind}{n}_{nu}_{law}" for kind in ("hex", "rnd") for nu in ("0", "0.3")
               for law in ("c", "s") for n in SIZES
               if not (nu == "0" and law == "s" and float(n) >= 1e5))
SHELLS = tuple(f"gk{n}" for n in ("5e3", "2e4", "5e4", "1e5", "2e5"))
SOLIDS = ("box8", "box10", "box12", "box14", "wedge4", "wedge10")
DEFAULT_CASES = BLOCKS + SHELLS + SOLIDS
COSTS_FILE = Path(__file__).resolve().parent.parent / "dem_static" / "costs.py"


# ----------------------------------------------------------------------------- child side
def build(case):
    """The problem of ``case`` (see the module docstring)."""
    from dem_static import Material, Problem
    if case.startswith("gk"):
        from dem_static.gallery.girkmann import build as girkmann
        from verification.scaling import girkmann_junction_size
        js = girkmann_junction_size(int(float(case[2:])))
        # the scene's solver only matters to its up-front memory check (direct and amg are
        # run here by hand): amg's passes at every size
        return girkmann(junction_size=js, ring_size=js, solver="amg")[0]
    if case.startswith("box"):
        from dem_static.solid import build_model3d
        from meshing.solid import Cubic, box
        n = int(case[3:])
        p = Problem(build_model3d(box((0, 0, 0), (1, 1, 1), Cubic(1.0 / n)), Material(1.0, 0.3)))
        p.prescribe("zmin", (0, 0, 0))
        p.traction("zmax", (0, 1e-3, 1e-3))
        return p
    if case.startswith("wedge"):
        from dem_static.gallery import girkmann as G
        layers = int(case[5:])
        mesh = dict(junction_size=0.02, size=0.1, layers=4) if layers == 4 else {}
        return G.sector_problem(2.0, **mesh)[0]
    from dem_static import build_model
    from meshing import tessellate
    from verification.scaling import block_scene
    kind, rest = case[:3], case[3:]
    n, nu, law = rest.split("_")
    tess = tessellate(block_scene(int(float(n)), "hex" if kind == "hex" else "random"))
    model = build_model(tess, Material(1.0e9, float(nu)), "plane_strain",
                        volumetric={"c": "consistent", "s": "seed"}[law])
    problem = Problem(model)
    problem.prescribe("bottom", (0.0, 0.0))
    problem.traction("top", (0.0, -1.0e6))
    return problem


def _run(module, asm, model):
    from dem_static.solvers import FreeSystem
    system = FreeSystem.from_assembled(asm, model)
    t0, c0 = time.perf_counter(), time.process_time()
    x, info = module.run(system, tol=module.DEFAULT_TOL, maxiter=None)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    res = system.residual_info(system.expand(x))["relative_residual"]
    extra = {}
    if module.NAME == "direct":
        lu = system.cache["direct"][1][1]
        extra["fill"] = int(lu.L.nnz + lu.U.nnz)
    else:
        extra["iterations"] = int(info.get("iterations") or 0)
    return dict(cpu=cpu, wall=wall, residual=float(res), **extra)


def child(case, repeat, long, skip_direct=None):
    import resource

    from dem_static.limits import available_memory, estimate_memory
    from dem_static.solvers import backend, choose, cost_features, predicted_costs
    t0 = time.perf_counter()
    problem = build(case)
    model = problem.model
    asm = problem.assemble()
    prep = time.perf_counter() - t0
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    runs = dict(direct=[], amg=[])
    for k in range(repeat):
        for name in ("direct", "amg") if skip_direct is None else ("amg",):
            if k and runs[name][-1]["wall"] > long:
                continue
            runs[name].append(_run(backend(name), asm, model))
    out = dict(case=case, particles=int(model.n_particles), dofs=int(asm.K.shape[0]),
               nnz=int(asm.K.nnz), features=cost_features(model), prep_s=prep,
               available=int(available_memory()),
               memory_estimate={s: int(estimate_memory(model.n_particles, model.mode, s))
                                for s in ("direct", "amg")},
               pick=choose(model), predicted=predicted_costs(model),
               rss_assembled=rss0,
               rss_peak=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024)
    if skip_direct is not None:
        out["direct_skipped"] = skip_direct
    for name, rs in runs.items():
        if not rs:
            out[name] = None
            continue
        out[name] = dict(cpu=statistics.median(r["cpu"] for r in rs),
                         wall=statistics.median(r["wall"] for r in rs), runs=rs)
    return out


# ---------------------------------------------------------------------------- parent side
def case_particles(case) -> float:
    m = re.match(r"(hex|rnd)([0-9.e]+)_|gk([0-9.e]+)|box(\d+)|wedge", case)
    if m is None:
        raise SystemExit(f"unknown case {case!r}")
    if m.group(4):
        return float(m.group(4)) ** 3
    return float(m.group(2) or m.group(3) or 1.4e4)


def family(case):
    """(kind, nu, law) of a block case, ("gk",) of a Girkmann one, else None."""
    m = re.match(r"(hex|rnd)[0-9.e]+_(.*)|(gk)", case)
    return None if m is None else (m.group(1), m.group(2)) if m.group(1) else ("gk",)


def direct_memory(case, rows):
    """Bytes the direct run of ``case`` is expected to peak at: the largest smaller stored
    case of its family, its SuperLU fill grown like N^1.3 (measured 1.28 on the blocks, 3e3
    to 3e4) at its peak per fill entry, plus its assembled model grown like N; None without
    such a case."""
    n = case_particles(case)
    same = [r for r in rows if "error" not in r and r.get("direct") and family(r["case"])
            and family(r["case"]) == family(case) and r["particles"] < 0.8 * n
            and "rss_assembled" in r]
    if not same:
        return None
    r = max(same, key=lambda r: r["particles"])
    grow = n / r["particles"]
    fill = r["direct"]["runs"][0]["fill"]
    per_entry = (r["rss_peak"] - r["rss_assembled"]) / fill
    return per_entry * fill * grow ** 1.3 + r["rss_assembled"] * grow


def amg_memory(case):
    """Bytes of an amg-only run: the estimate of dem_static.limits (an upper bound)."""
    from dem_static.limits import estimate_memory
    return estimate_memory(int(case_particles(case)), "plane_strain", "amg")


def measure(cases, repeat, long, lock_above, timeout, out_json, direct_max=10e9, lock_gb=3.5):
    rows = json.loads(out_json.read_text()) if out_json.exists() else []
    done = {r["case"] for r in rows if "error" not in r}     # failed cases are retried
    for case in cases:
        if case in done:
            print(f"{case:16s} stored", flush=True)
            continue
        cmd = [sys.executable, "-m", "verification.bench_auto", "--child", case,
               "--repeat", str(repeat), "--long", str(long)]
        need = direct_memory(case, rows)
        if need is not None and need > direct_max:
            cmd += ["--skip-direct", f"about {need / 1e9:.1f} GB expected (over "
                    f"{direct_max / 1e9:.0f} GB)"]
            need = amg_memory(case)
        if (need if need is not None else 0.0) > lock_gb * 1e9 or \
                (need is None and case_particles(case) >= lock_above):
            cmd = ["flock", LOCK] + cmd
        try:
            p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
            row = (json.loads(p.stdout.strip().splitlines()[-1]) if p.returncode == 0
                   else dict(case=case, error=p.stderr.strip()[-400:]))
        except subprocess.TimeoutExpired:
            row = dict(case=case, error=f"timeout {timeout:g} s")
        rows = [r for r in rows if r["case"] != case] + [row]
        out_json.write_text(json.dumps(rows, indent=1))
        if "error" in row:
            print(f"{case:16s} ERROR {row['error']}", flush=True)
        else:
            d, a = row["direct"] or dict(cpu=float("nan"), runs=[]), row["amg"]
            print(f"{case:16s} N {row['particles']:7d} direct {d['cpu']:8.2f} s "
                  f"({len(d['runs'])}) amg {a['cpu']:7.2f} s ({len(a['runs'])}, "
                  f"{a['runs'][0]['iterations']} its) pick {row['pick']:6s} "
                  f"peak {row['rss_peak'] / 1e9:.2f} GB", flush=True)
    return rows


# ------------------------------------------------------------------------------- analysis
def _pick(costs, fits_direct):
    return "direct" if fits_direct and costs["direct"] <= costs["amg"] else "amg"


def table(rows, constants, title):
    """Markdown rows (case, N, direct s, amg s, predictions, pick, regret) and the worst
    regret, with the cost ``constants``."""
    from dem_static.costs import predict
    lines = [f"### {title}", "",
             "| case | N | w | direct CPU s | amg CPU s (its) | predicted direct | predicted amg "
             "| pick | regret |", "|---|---|---|---|---|---|---|---|---|"]
    regrets = []
    for r in rows:
        a = r["amg"]["cpu"]
        c = predict(r["features"], constants)
        pick = _pick(c, _fits(r))
        its = r["amg"]["runs"][0]["iterations"]
        if r["direct"] is None:           # not run: its memory; auto's check must refuse it
            lines.append(f"| {r['case']} | {r['particles']} | {r['features']['w']:.1f} | not "
                         f"run ({r['direct_skipped']}) | {a:.3g} ({its}) | {c['direct']:.3g} "
                         f"| {c['amg']:.3g} | {pick} | {'-' if pick == 'amg' else 'NO FIT'} |")
            continue
        d = r["direct"]["cpu"]
        best = min(d, a)
        regret = (d if pick == "direct" else a) / best
        regrets.append((regret, r["case"]))
        lines.append(f"| {r['case']} | {r['particles']} | {r['features']['w']:.1f} | {d:.3g} "
                     f"| {a:.3g} ({its}) | {c['direct']:.3g} | {c['amg']:.3g} | {pick} "
                     f"| {regret:.2f} |")
    worst = max(regrets) if regrets else (1.0, "-")
    wrong = sum(1 for g, _ in regrets if g > 1.0)
    mean = math.exp(statistics.mean(math.log(g) for g, _ in regrets)) if regrets else 1.0
    lines += ["", f"Picks not the faster: {wrong} of {len(regrets)}; worst regret "
              f"{worst[0]:.2f} ({worst[1]}); geometric mean regret {mean:.3f}.", ""]
    return lines, worst[0]


def _fits(row):
    """Whether the direct factor passes auto's memory check (the present estimate of
    dem_static.limits, the memory available when the case ran)."""
    from dem_static.limits import estimate_memory
    f = row["features"]
    mode = f.get("mode", "3d" if f["dim"] == 3 else "plane_strain")
    return estimate_memory(f["N"], mode, "direct", f["law"]) <= 0.9 * row["available"]


# The exponents and amg's thin-member term kept physical: the timings of a shared machine
# vary by up to 2x between runs of the same matrix (amg more than direct), which a free fit
# of 5 parameters follows into a degenerate corner (amg: N^1.7 with t = 4e10).
BOUNDS = {("2d", "direct", "a"): (1.0, 2.0), ("2d", "direct", "b"): (0.0, 2.0),
          ("2d", "amg", "a"): (0.85, 1.2), ("2d", "amg", "t"): (1.0, 300.0),
          ("2d", "amg", "o"): (1e-3, 1.0), ("3d", "amg", "t"): (1e-3, 300.0),
          ("3d", "direct", "a"): (1.0, 2.0), ("3d", "direct", "b"): (0.0, 3.0),
          ("3d", "amg", "a"): (1.0, 1.2), ("2d", "amg", "v_axisymmetric"): (0.1, 10.0)}


def refit(rows):
    """Least squares of log(predicted / measured) CPU time, each backend on its own: the
    constants of :data:`dem_static.costs.COSTS` (same form), fitted on the measured rows."""
    from scipy.optimize import least_squares

    from dem_static.costs import COSTS, predict
    new = json.loads(json.dumps(COSTS))
    for dim in ("2d", "3d"):
        for solver in ("direct", "amg"):
            sel = [r for r in rows if r["features"]["dim"] == (2 if dim == "2d" else 3)
                   and r[solver] is not None]
            if not sel:
                continue
            keys = sorted(new[dim][solver])
            x0 = np.log([new[dim][solver][k] for k in keys])
            t = np.log([r[solver]["cpu"] for r in sel])

            def resid(x, keys=keys, solver=solver, dim=dim):
                trial = json.loads(json.dumps(new))
                trial[dim][solver] = dict(zip(keys, np.exp(x)))
                return np.log([predict(r["features"], trial)[solver] for r in sel]) - t

            lo, hi = np.log([BOUNDS.get((dim, solver, k), (1e-12, 1e6)) for k in keys]).T
            fit = least_squares(resid, np.clip(x0, lo + 1e-9, hi - 1e-9), bounds=(lo, hi),
                                loss="soft_l1", f_scale=0.3)
            new[dim][solver] = {k: float(f"{v:.3g}") for k, v in zip(keys, np.exp(fit.x))}
    return new


def ratio_lines(rows, constants):
    """Worst and typical measured / predicted, per backend."""
    from dem_static.costs import predict
    out = []
    for solver in ("direct", "amg"):
        q = [r[solver]["cpu"] / predict(r["features"], constants)[solver] for r in rows
             if r[solver] is not None]
        if q:
            out.append(f"- {solver}: measured / predicted {min(q):.2f} ... {max(q):.2f} "
                       f"(median {statistics.median(q):.2f})")
    return out


def write_constants(constants):
    text = COSTS_FILE.read_text()
    body = "COSTS = " + _pretty(constants) + "\n"
    new, n = re.subn(r"(# FITTED BEGIN[^\n]*\n).*?(# FITTED END)", lambda m: m.group(1) + body
                     + m.group(2), text, flags=re.S)
    if n != 1:
        raise SystemExit(f"{COSTS_FILE}: no FITTED BEGIN / END markers")
    COSTS_FILE.write_text(new)


def _pretty(constants):
    lines = ["{"]
    for dim, solvers in constants.items():
        lines.append(f"    {dim!r}: {{")
        for solver, params in solvers.items():
            inner = ", ".join(f"{k!r}: {v!r}" for k, v in params.items())
            lines.append(f"        {solver!r}: {{{inner}}},")
        lines.append("    },")
    lines.append("}")
    return "\n".join(lines)


def memory_fit(rows):
    """The direct run's peak above the assembled model (ru_maxrss: SuperLU's factors, the
    permuted copy of K and its workspace) as B_law N^e: e common, B per law the largest
    measured / N^e (an upper bound over the measured 2D cases from 5e3 particles), next to
    :data:`dem_static.limits.DIRECT_FILL_BYTES` and its factors. Markdown lines."""
    from dem_static import limits
    sel = [r for r in rows if r["features"]["dim"] == 2 and r.get("direct")
           and "rss_assembled" in r and r["particles"] >= 5e3]
    if len(sel) < 3:
        return []
    N = np.array([r["particles"] for r in sel], float)
    inc = np.array([r["rss_peak"] - r["rss_assembled"] for r in sel], float)
    laws = [r["features"]["law"] for r in sel]
    names = sorted(set(laws))
    X = np.column_stack([np.log(N)] + [[law == n for law in laws] for n in names])
    coef = np.linalg.lstsq(X.astype(float), np.log(inc), rcond=None)[0]
    e = float(coef[0])
    bound = {n: max(i / m ** e for i, m, law in zip(inc, N, laws) if law == n) for n in names}
    out = ["### Direct memory (peak above the assembled model)", "",
           f"Fitted exponent e = {e:.3f}; the upper bound B_law = max(measured / N^e): "
           + ", ".join(f"{n} {bound[n]:.3g}" for n in names) + ".", "",
           "| case | N | law | measured MB | B_law N^e MB | dem_static.limits MB |",
           "|---|---|---|---|---|---|"]
    for r, m, i, law in zip(sel, N, inc, laws):
        now = limits.estimate_memory(int(m), "plane_strain", "direct", law=law) - \
            limits.estimate_memory(int(m), "plane_strain", "relax")
        out.append(f"| {r['case']} | {int(m)} | {law} | {i / 1e6:.0f} | "
                   f"{bound[law] * m ** e / 1e6:.0f} | {now / 1e6:.0f} |")
    return out + [""]


def crossover(rows):
    """Markdown: direct / amg CPU by family and size (> 1: amg is the faster)."""
    fams = {}
    for r in rows:
        if r["features"]["dim"] == 3:
            key, size = "3D " + re.sub(r"\d+$", "", r["case"]), r["case"]
        else:
            key = r["case"][:3] + " " + "_".join(r["case"].split("_")[1:]) \
                if not r["case"].startswith("gk") else "girkmann"
            size = f"{r['particles']:.0e}"
        d = r["direct"]["cpu"] / r["amg"]["cpu"] if r["direct"] else None
        fams.setdefault(key, []).append((r["particles"], size, d))
    out = ["### Direct / amg CPU time by family (> 1: amg is the faster)", "",
           "| family | N: direct / amg |", "|---|---|"]
    for key, vals in fams.items():
        cells = ", ".join(f"{n}: {d:.2f}" if d is not None else f"{n}: (direct not run)"
                          for n, _, d in sorted(vals))
        out.append(f"| {key} | {cells} |")
    return out + [""]


def report(rows, out_md, cmd):
    from dem_static.costs import COSTS
    good = [r for r in rows if "error" not in r]
    for r in good:            # rows stored before the features had the mode
        r["features"].setdefault("mode", "axisymmetric" if r["case"].startswith("gk") else
                                 "3d" if r["features"]["dim"] == 3 else "plane_strain")
    bad = [r for r in rows if "error" in r]
    lines = ["# `solver = \"auto\"`: direct against amg, measured", "",
             f"Measured by `{cmd}` (any case order; the stored cases are kept, ``--fresh`` "
             f"remeasures them); tables written {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}"
             ". CPU seconds of "
             "the backend's run (setup + solve, all threads), medians of the runs stored in "
             "auto_bench.json; w = particles across the narrowest dimension. The pick is "
             "auto's rule (the cheaper prediction among those that fit in memory, the memory "
             "check as it was when the case ran); regret = the picked one's time / the "
             "faster one's.", ""]
    lines += crossover(good)
    part, _ = table(good, COSTS, "With the constants of dem_static/costs.py")
    lines += part + ratio_lines(good, COSTS) + [""]
    new = refit(good)
    lines += ["### Refit (least squares of log predicted / measured, dem_static/costs.py form)",
              "", "```", "COSTS = " + _pretty(new), "```", ""]
    part, _ = table(good, new, "With the refitted constants")
    lines += part + ratio_lines(good, new) + [""]
    lines += memory_fit(good)
    if bad:
        lines += ["Failed cases:", ""] + [f"- {r['case']}: {r['error']}" for r in bad]
    out_md.write_text("\n".join(lines) + "\n")
    return new


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default=",".join(DEFAULT_CASES))
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--long", type=float, default=60.0,
                    help="wall seconds above which a solver's run is not repeated")
    ap.add_argument("--lock-above", type=float, default=1e5,
                    help="particles from which a case without a smaller measured one of its "
                         "family runs under the big-run lock")
    ap.add_argument("--lock-gb", type=float, default=3.5,
                    help="expected peak (GB, from the family's smaller case) above which a "
                         "case runs under the big-run lock")
    ap.add_argument("--timeout", type=float, default=3600.0)
    ap.add_argument("--write", action="store_true",
                    help="store the runs in verification/results/auto_bench.json and write "
                         "auto_bench.md (default: on copies in a temporary directory)")
    ap.add_argument("--out", default=None,
                    help="path prefix of the .json and .md instead (implies --write)")
    ap.add_argument("--fresh", action="store_true", help="remeasure the stored cases too")
    ap.add_argument("--refit", action="store_true", help="only reanalyse the stored JSON")
    ap.add_argument("--write-constants", action="store_true",
                    help="write the refitted constants into dem_static/costs.py")
    ap.add_argument("--direct-max", type=float, default=10.0,
                    help="GB: a direct run expected to peak above this is not run")
    ap.add_argument("--child", default=None, help=argparse.SUPPRESS)
    ap.add_argument("--skip-direct", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        print(json.dumps(child(args.child, args.repeat, args.long, args.skip_direct)))
        return
    prefix = args.out or str(RESULTS / "auto_bench")
    if not (args.write or args.out):       # measure and report on a copy: nothing tracked
        tmp = Path(tempfile.mkdtemp(prefix="dem-static-bench_auto-"))
        if Path(prefix + ".json").exists():
            shutil.copy(prefix + ".json", tmp / "auto_bench.json")
        prefix = str(tmp / "auto_bench")
        print(f"writing into {tmp} (untracked; --write writes verification/results/)")
    out_json, out_md = Path(prefix + ".json"), Path(prefix + ".md")
    if args.fresh and out_json.exists() and not args.refit:
        out_json.unlink()
    cases = args.cases.split(",")
    if args.refit:
        rows = json.loads(out_json.read_text())
    else:
        rows = measure(cases, args.repeat, args.long, args.lock_above, args.timeout, out_json,
                       args.direct_max * 1e9, args.lock_gb)
    order = {c: k for k, c in enumerate(DEFAULT_CASES)}
    rows.sort(key=lambda r: (order.get(r["case"], len(order)), r["case"]))
    cmd = "python3 -m verification.bench_auto"
    if set(cases) != set(DEFAULT_CASES):
        cmd += f" --cases {args.cases}"
    if args.repeat != 3:
        cmd += f" --repeat {args.repeat}"
    new = report(rows, out_md, cmd)
    print(out_md.read_text())
    if args.write_constants:
        write_constants(new)
        print(f"written: {COSTS_FILE}")


if __name__ == "__main__":
    main()

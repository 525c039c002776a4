"""Convergence, cost and flexion-factor study of the Girkmann benchmark.

    python3 -m verification.girkmann_study [--quick] [--out DIR]

Runs (all axisymmetric, nu = 0, the loads and Q, M of verification/girkmann.py):

- uniform meshes of spacing 0.02, 0.01, 0.0075, 0.005, 0.0035 m (layers = 0.06 / h, a hex
  ring of the same spacing);
- graded meshes (the defaults of :func:`verification.girkmann.parameters`: the shell graded
  along its meridian from the junction size to 0.05 m with slope 0.01, a hex ring of
  max(junction, 0.005) m) for several junction sizes, plus one steeply graded mesh (slope
  0.15, the former default) to show what the grading costs;
- both solvers on a subset (``amg`` may stall on this thin shell: a SolverError is recorded
  as a failed run with its message);
- the flexion factor beta in {0, 0.25, 0.5, 1, 2} on the default graded mesh (direct) and
  on the coarse uniform mesh (amg, for the iteration counts).

Writes to ``verification/results/``: ``girkmann_study.csv`` and ``.json`` (every run),
``girkmann_table.md`` (the results beside the seed paper's Table 1, observed orders,
Richardson values, beta study) and the plots ``girkmann_error_time.png``,
``girkmann_error_dofs.png`` and ``girkmann_moment.png``. Times are medians of 3 runs for the
cheap direct cases (under 30 000 particles), else of one run; they depend on the machine's load.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import platform
import statistics
import subprocess
import time
from pathlib import Path

import numpy as np

from dem_static import SolverError
from dem_static.gallery import girkmann as GK
from dem_static.gallery import girkmann as G

from verification.common import add_out, out_dir
UNIFORM = (0.02, 0.01, 0.0075, 0.005, 0.0035)
GRADED = (0.01, 0.0075, 0.005, 0.0035, 0.0025)
BETAS = (0.0, 0.25, 0.5, 1.0, 2.0)
# amg: at the default tolerance 1e-10 the preconditioned CG stalls (the thin shell's
# conditioning): the study records that once, then runs amg to 1e-8 with at most 300
# iterations (Q and M agree with the direct solve to 1e-6 there)
AMG_TOL, AMG_MAXITER = 1e-8, 300
FIELDS = ("family", "label", "solver", "status", "beta", "h_junction", "h_far", "layers",
          "shell_rate", "ring", "ring_size", "particles", "dofs", "Q", "M", "Q_error_pct",
          "M_error_pct", "Q_ring", "M_ring", "M_max", "M_max_distance", "reaction_rel",
          "iterations", "residual", "t_mesh", "t_assemble", "t_solve", "t_post", "t_total",
          "repeats", "message")


def one(label, family, kwargs, solver="direct", repeats=1, maxiter=None, tol=1e-10):
    """Run the benchmark ``repeats`` times; a row with median times (or the failure)."""
    opts = dict(kwargs)
    if solver == "amg":
        opts["maxiter"] = maxiter or 1000
        opts["tol"] = tol
        if tol != 1e-10:
            label = f"{label} (amg tol {tol:g})"
    p = GK.parameters(**{k: opts[k] for k in ("size", "junction_size", "layers", "shell_rate",
                                               "ring", "ring_size") if k in opts})
    row = dict(family=family, label=label, solver=solver, beta=opts.get("beta", 1.0),
               h_junction=p["junction_size"], h_far=p["size"], layers=p["layers"],
               shell_rate=p["shell_rate"], ring=p["ring"], ring_size=p["ring_size"])
    runs = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        try:
            r = GK.run(solver=solver, **opts)
        except SolverError as err:
            row.update(status="failed", message=str(err), t_total=time.perf_counter() - t0,
                       repeats=1)
            print(f"  {label:28s} {solver:6s} beta {row['beta']:<4} FAILED: {err}", flush=True)
            return row, None
        runs.append(r)
    r = runs[-1]
    times = {k: statistics.median(x["times"][k] for x in runs)
             for k in ("mesh", "assemble", "solve", "post", "total")}
    row.update(status="ok", particles=r["particles"], dofs=r["dofs"], Q=r["Q"], M=r["M"],
               Q_error_pct=100 * r["Q_error"], M_error_pct=100 * r["M_error"],
               Q_ring=r["Q_ring"], M_ring=r["M_ring"], M_max=r["M_max"],
               M_max_distance=r["M_max_distance"],
               reaction_rel=abs(r["reaction"]) / r["weight_per_radian"],
               iterations=r["iterations"], residual=r["residual"], repeats=repeats,
               message="", **{f"t_{k}": v for k, v in times.items()})
    print(f"  {label:28s} {solver:6s} beta {row['beta']:<4} N {r['particles']:6d}  "
          f"Q {r['Q']:9.3f} ({row['Q_error_pct']:+.4f} %)  M {r['M']:8.4f} "
          f"({row['M_error_pct']:+.4f} %)  it {r['iterations']}  t {times['total']:.2f} s",
          flush=True)
    return row, r


def observed_orders(h, e):
    """p between successive meshes from |error| vs the reference (None if undefined)."""
    out = []
    for k in range(len(h) - 1):
        if e[k] and e[k + 1] and e[k] * e[k + 1] > 0:
            out.append(math.log(abs(e[k] / e[k + 1])) / math.log(h[k] / h[k + 1]))
        else:
            out.append(None)
    return out


def richardson(h, f):
    """Extrapolated value, order p from three meshes h1 > h2 > h3 (any ratios).

    Solves (f1 - f2)/(f2 - f3) = (h1^p - h2^p)/(h2^p - h3^p) for p by bisection; returns
    (f_inf, p) or (None, None) when the differences change sign (no asymptotic range)."""
    (h1, h2, h3), (f1, f2, f3) = h, f
    d12, d23 = f1 - f2, f2 - f3
    if d12 == 0 or d23 == 0 or d12 * d23 < 0:
        return None, None
    target = d12 / d23

    def g(p):
        return (h1 ** p - h2 ** p) / (h2 ** p - h3 ** p) - target

    lo, hi = 0.05, 8.0
    if g(lo) * g(hi) > 0:
        return None, None
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if g(lo) * g(mid) <= 0:
            hi = mid
        else:
            lo = mid
    p = 0.5 * (lo + hi)
    c = d23 / (h2 ** p - h3 ** p)
    return f3 - c * h3 ** p, p


def fit_order2(h, f):
    """Least-squares f = f_inf + C h^2 (the order the coarse meshes show); returns f_inf."""
    A = np.column_stack([np.ones(len(h)), np.asarray(h) ** 2])
    return float(np.linalg.lstsq(A, np.asarray(f), rcond=None)[0][0])


def plots(rows, curves, out):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    ok = [r for r in rows if r["status"] == "ok" and r["beta"] == 1.0
          and r["family"] in ("uniform", "graded", "graded-steep")]
    style = {("uniform", "direct"): ("o-", "C0"), ("graded", "direct"): ("s-", "C1"),
             ("graded-steep", "direct"): ("^", "C3"), ("uniform", "amg"): ("o--", "C2"),
             ("graded", "amg"): ("s--", "C4"), ("graded-steep", "amg"): ("^", "C5")}
    for xkey, xlabel, name in (("t_total", "whole pipeline time (s)", "girkmann_error_time.png"),
                               ("dofs", "DOFs", "girkmann_error_dofs.png")):
        fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
        for ax, q in zip(axes, ("Q", "M")):
            for (fam, solver), (fmt, col) in style.items():
                sel = sorted((r for r in ok if r["family"] == fam and r["solver"] == solver),
                             key=lambda r: r[xkey])
                if not sel:
                    continue
                ax.loglog([r[xkey] for r in sel],
                          [max(abs(r[f"{q}_error_pct"]), 1e-5) for r in sel], fmt, color=col,
                          label=f"{fam} ({solver})")
                for r in sel:
                    ax.annotate(f"{r['h_junction']:g}", (r[xkey], max(abs(r[f'{q}_error_pct']),
                                                                       1e-5)),
                                fontsize=7, xytext=(3, 3), textcoords="offset points")
            ax.axhline(0.1, color="k", lw=0.8, ls=":", label="0.1 %")
            ax.axhline(0.35, color="gray", lw=0.8, ls="--", label="0.35 % (seed paper)")
            ax.set_xlabel(xlabel)
            ax.set_ylabel(f"|{q} - ref| / |ref| (%)")
            ax.set_title(f"{q} vs Devloo et al. 2013 (labels: junction spacing, m)")
            ax.grid(True, which="both", alpha=0.3)
            ax.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(out / name, dpi=120)
        plt.close(fig)
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5))
    for ax, xmax, marker in zip(axes, (4.0, 0.1), ("", ".")):
        for label, (s, m) in curves.items():
            o = np.argsort(s)
            ax.plot(s[o], m[o], marker=marker, label=label)
        ax.axhline(0, color="k", lw=0.6)
        ax.scatter([0], [G.M_REF], color="k", zorder=5,
                   label=f"M at the junction, reference {G.M_REF}")
        ax.set_xlabel("distance from the junction along the mid-surface, Rm (alpha - phi) (m)")
        ax.set_ylabel("meridional moment (N m / m)")
        ax.set_xlim(0, xmax)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    axes[0].set_title("Shell bending moment near the junction")
    axes[1].set_title("First 0.1 m: slope dM/ds = Q, one point per column boundary")
    axes[1].set_ylim(-40, 80)
    fig.tight_layout()
    fig.savefig(out / "girkmann_moment.png", dpi=120)
    plt.close(fig)


def fmt(v, spec):
    return "" if v is None or (isinstance(v, float) and not math.isfinite(v)) else format(v, spec)


def table(rows, summary, out):
    L = ["# Girkmann benchmark: DEM results (generated by `python3 -m verification.girkmann_study"
         + (" --quick" if summary["quick"] else "") + "`)", "",
         f"Machine: {summary['machine']}; git {summary['git']}; {summary['date']}. "
         "Times: whole pipeline (mesh + assembly + solve + post), median of "
         "3 runs below 30 000 particles; the machine was shared, so treat them as +-30 %.", "",
         "## Beside the seed paper's Table 1 (weightless ring)", "",
         "| method | Q (N/m) | M (N m/m) | dQ vs Devloo | dM vs Devloo |", "|---|---|---|---|---|"]
    for name, (q, m) in GK.TABLE1.items():
        L.append(f"| {name} | {q} | {m} | {100 * (q - G.Q_REF) / G.Q_REF:+.3f} % | "
                 f"{100 * (m - G.M_REF) / abs(G.M_REF):+.3f} % |")
    pick = [r for r in rows if r["status"] == "ok" and r["solver"] == "direct"
            and r["beta"] == 1.0 and (r["family"] in ("uniform", "graded")
                                      or (r["family"] == "hoop" and "cell" in r["label"]))]
    for r in pick:
        L.append(f"| this DEM, {r['label']} ({r['particles']} particles, "
                 f"{r['t_total']:.1f} s) | {r['Q']:.2f} | {r['M']:.3f} | "
                 f"{r['Q_error_pct']:+.3f} % | {r['M_error_pct']:+.3f} % |")
    R = summary["richardson"]
    if R:
        vq, vm = R["Q"]["value"], R["M"]["value"]
        L.append(f"| this DEM, Richardson from uniform {R['Q']['h']} | {fmt(vq, '.2f')} | "
                 f"{fmt(vm, '.3f')} | "
                 + (f"{100 * (vq - G.Q_REF) / G.Q_REF:+.3f} %" if vq is not None else "")
                 + " | " + (f"{100 * (vm - G.M_REF) / abs(G.M_REF):+.3f} %" if vm is not None
                            else "") + " |")
    L += ["", "## Every run (direct and amg)", "",
          "| family | mesh | solver | beta | particles | DOFs | Q | dQ % | M | dM % | "
          "Q_ring + Q | M_ring + M | max shell M (N m/m) at (m) | reaction / weight | it | "
          "t mesh | t solve | t total | status |",
          "|" + "---|" * 19]
    for r in rows:
        if r["status"] != "ok":
            L.append(f"| {r['family']} | {r['label']} | {r['solver']} | {r['beta']} | | | | | | "
                     f"| | | | | | | | {fmt(r.get('t_total'), '.1f')} | FAILED: "
                     f"{r['message']} |")
            continue
        L.append(f"| {r['family']} | {r['label']} | {r['solver']} | {r['beta']} | "
                 f"{r['particles']} | {r['dofs']} | {r['Q']:.3f} | {r['Q_error_pct']:+.4f} | "
                 f"{r['M']:.4f} | {r['M_error_pct']:+.4f} | {r['Q_ring'] + r['Q']:.1e} | "
                 f"{r['M_ring'] + r['M']:.1e} | {r['M_max']:.2f} at {r['M_max_distance']:.3f} | "
                 f"{r['reaction_rel']:.1e} | {r['iterations']} | {r['t_mesh']:.2f} | "
                 f"{r['t_solve']:.2f} | {r['t_total']:.2f} | ok |")
    L += ["", "## Convergence (uniform meshes, direct solver, beta = 1)", ""]
    oc = summary["orders"]
    if oc:
        L.append("| h pair (m) | order of dQ | order of dM |")
        L.append("|---|---|---|")
        for pair, pq, pm in zip(oc["pairs"], oc["Q"], oc["M"]):
            L.append(f"| {pair} | {fmt(pq, '.2f')} | {fmt(pm, '.2f')} |")
    if R:
        L += ["", "Richardson extrapolation from the three finest uniform meshes "
              f"{R['Q']['h']} (observed order solved from the three values; none when the "
              "differences change sign), and a least-squares fit f + C h^2 over the same meshes:",
              "", "| quantity | Richardson value | order | vs Devloo | fit f + C h^2 | vs Devloo |",
              "|---|---|---|---|---|---|"]
        for q, ref in (("Q", G.Q_REF), ("M", G.M_REF)):
            x = R[q]
            rv = x["value"]
            L.append(f"| {q} | {fmt(rv, '.4f')} | {fmt(x['order'], '.2f')} | "
                     + (f"{100 * (rv - ref) / abs(ref):+.4f} %" if rv is not None else "")
                     + f" | {x['fit2']:.4f} | {100 * (x['fit2'] - ref) / abs(ref):+.4f} % |")
    L += ["", "## Knobs at the default mesh (junction 0.0035 m, direct, beta = 1)", "",
          "| variant | particles | Q | dQ % | M | dM % | t total (s) |",
          "|---|---|---|---|---|---|---|"]
    for r in rows:
        if r["family"] == "knobs" and r["status"] == "ok":
            L.append(f"| {r['label']} | {r['particles']} | {r['Q']:.3f} | "
                     f"{r['Q_error_pct']:+.4f} | {r['M']:.4f} | {r['M_error_pct']:+.4f} | "
                     f"{r['t_total']:.2f} |")
    L += ["", "## Flexion factor beta", "",
          "| mesh | solver | beta | Q | dQ % | M | dM % | amg iterations | status |",
          "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if r["family"] != "beta":
            continue
        if r["status"] != "ok":
            L.append(f"| {r['label']} | {r['solver']} | {r['beta']} | | | | | | FAILED: "
                     f"{r['message']} |")
        else:
            L.append(f"| {r['label']} | {r['solver']} | {r['beta']} | {r['Q']:.3f} | "
                     f"{r['Q_error_pct']:+.4f} | {r['M']:.4f} | {r['M_error_pct']:+.4f} | "
                     f"{r['iterations'] if r['solver'] == 'amg' else ''} | ok |")
    (out / "girkmann_table.md").write_text("\n".join(L) + "\n")


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python3 -m verification.girkmann_study",
                                 description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="a few coarse meshes only (~1 min)")
    add_out(ap, "the tables, plots, .csv and .json")
    args = ap.parse_args(argv)
    if args.quick and args.write and not args.out:
        ap.error("--quick runs a subset; --write keeps the full study's files (use --out DIR)")
    out = out_dir(args, "girkmann_study")
    t_start = time.perf_counter()
    uniform = UNIFORM[:2] if args.quick else UNIFORM
    graded = (0.01, 0.005) if args.quick else GRADED
    amg_uniform = UNIFORM[:1] if args.quick else UNIFORM[:2]
    amg_graded = () if args.quick else (0.01, GK.JUNCTION_SIZE)
    rows, curves = [], {}

    def rep(r_kwargs):
        # cheap cases: median of 3 runs (a dry estimate from the spacing)
        h = r_kwargs.get("junction_size", r_kwargs.get("size"))
        return 1 if args.quick else (3 if h >= 0.0035 else 1)

    print("uniform meshes")
    for h in uniform:
        kw = dict(size=h)
        row, r = one(f"uniform {h:g}", "uniform", kw, repeats=rep(kw))
        rows.append(row)
        if r is not None and h in (0.02, 0.005):
            phi, M = r["_moment_curve"]
            curves[f"uniform {h:g} m"] = (G.RM * (G.ALPHA - phi), M)
        if h == 0.02:           # the default tolerance: CG stalls near 1e-8, then wanders
            rows.append(one(f"uniform {h:g}", "uniform", kw, solver="amg")[0])
        if h in amg_uniform:
            rows.append(one(f"uniform {h:g}", "uniform", kw, solver="amg", maxiter=AMG_MAXITER,
                            tol=AMG_TOL)[0])
    print("graded meshes (far 0.05, shell slope 0.01, hex ring max(junction, 0.005))")
    for j in graded:
        kw = dict(junction_size=j)
        row, r = one(f"graded {j:g} -> 0.05", "graded", kw, repeats=rep(kw))
        rows.append(row)
        if r is not None and j == GK.JUNCTION_SIZE:
            phi, M = r["_moment_curve"]
            curves[f"graded {j:g} -> 0.05 m (default)"] = (G.RM * (G.ALPHA - phi), M)
        if j in amg_graded:
            rows.append(one(f"graded {j:g} -> 0.05", "graded", kw, solver="amg",
                            maxiter=AMG_MAXITER, tol=AMG_TOL)[0])
    if not args.quick:
        for torque in (True, False):
            kw = dict(junction_size=0.005, shell_rate=0.15, weight_torque=torque)
            rows.append(one("steep 0.005 -> 0.05, slope 0.15" + ("" if torque else
                                                                  ", no weight torque"),
                            "graded-steep", kw, repeats=3)[0])
    if not args.quick:
        print("knobs at the default junction size: shell slope, ring lattice spacing and kind")
        for rate in (0.02, 0.05, 0.15):
            rows.append(one(f"default, shell slope {rate:g}", "knobs",
                            dict(shell_rate=rate))[0])
        for hr in (0.0035, 0.0075, 0.01):
            rows.append(one(f"default, hex ring {hr:g}", "knobs", dict(ring_size=hr))[0])
        rows.append(one("default, square ring 0.005", "knobs", dict(ring="square"))[0])
        rows.append(one("default, random ring 0.0035 -> 0.05", "knobs",
                        dict(ring="random"))[0])
        rows.append(one("default, no weight torque", "knobs", dict(weight_torque=False))[0])
    print("hoop law: the paper's seed value (eq. 20) against the cell-integrated law")
    coarse = dict(junction_size=0.005, shell_rate=0.15, ring="random", ring_far=0.02)
    for label, kw in (("coarse: 0.005, slope 0.15, random ring -> 0.02", coarse),
                      ("uniform 0.01", dict(size=0.01)),
                      (f"graded {GK.JUNCTION_SIZE:g} -> 0.05 (default mesh)", dict())):
        for hoop in ("seed", "cell"):
            if args.quick and "default" in label:
                continue
            rows.append(one(f"{label}, hoop {hoop}", "hoop", kw | dict(hoop=hoop),
                            repeats=rep(kw) if kw else 1)[0])
    print("flexion factor beta")
    beta_mesh = dict(size=0.02) if args.quick else dict()
    beta_label = "uniform 0.02" if args.quick else f"graded {GK.JUNCTION_SIZE:g} -> 0.05"
    for beta in BETAS:
        rows.append(one(beta_label, "beta", beta_mesh | dict(beta=beta))[0])
    for beta in BETAS:
        rows.append(one("uniform 0.02", "beta", dict(size=0.02, beta=beta), solver="amg",
                        maxiter=AMG_MAXITER, tol=AMG_TOL)[0])

    # convergence of the uniform family
    uni = [r for r in rows if r["family"] == "uniform" and r["solver"] == "direct"
           and r["status"] == "ok"]
    hs = [r["h_junction"] for r in uni]
    orders = dict(pairs=[f"{a:g} / {b:g}" for a, b in zip(hs, hs[1:])],
                  Q=observed_orders(hs, [r["Q_error_pct"] for r in uni]),
                  M=observed_orders(hs, [r["M_error_pct"] for r in uni])) if len(uni) > 1 else {}
    rich = {}
    if len(uni) >= 3:
        last = uni[-3:]
        h3 = [r["h_junction"] for r in last]
        for q in ("Q", "M"):
            f3 = [r[q] for r in last]
            v, p = richardson(h3, f3)
            rich[q] = dict(h=h3, values=f3, value=v, order=p, fit2=fit_order2(h3, f3))
    try:
        git = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                             text=True, cwd=Path(__file__).parent).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "dem_static", "meshing",
                                "verification/girkmann.py", "verification/girkmann_geometry.py"],
                               capture_output=True, text=True,
                               cwd=Path(__file__).parent).stdout.strip()
        git += " (+ uncommitted changes)" if dirty else ""
    except OSError:
        git = "unknown"
    summary = dict(quick=args.quick, machine=f"{platform.machine()}, {platform.python_version()}",
                   git=git, date=time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
                   orders=orders, richardson=rich, reference=dict(Q=G.Q_REF, M=G.M_REF),
                   table1=GK.TABLE1, study_time=time.perf_counter() - t_start)
    with open(out / "girkmann_study.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, FIELDS)
        w.writeheader()
        for r in rows:
            w.writerow({k: r.get(k, "") for k in FIELDS})
    (out / "girkmann_study.json").write_text(json.dumps(dict(summary=summary, runs=rows),
                                                       indent=1, default=float))
    plots(rows, curves, out)
    table(rows, summary, out)
    print(f"orders {orders}\nrichardson {rich}")
    print(f"study time {summary['study_time']:.0f} s; results in {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

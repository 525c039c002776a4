"""``--target-on stress`` (issue 24, items 2 and 4): the estimated largest particle-stress
error against the true one at every step of the adaptive run, on cases with exact solutions.

1. The quarter plate with a hole under the exact Kirsch far-field tractions, plane strain,
   nu = 0.3, random cells refined around the hole at rate 0.2 (gallery.curved.kirsch(0.05,
   0.005, "random", rate=0.2), ~600 particles), the Love-Weber particle stress (the default),
   ``--target-error PCT --target-on stress`` for PCT = 1, 0.3, 0.1.
2. The plane-strain Lamé quarter annulus on random cells refined towards the bore at rate
   0.2 (gallery.curved.lame_quarter(0.2, 0.04, "random", rate=0.2), ~200 particles), PCT = 1
   and 0.3.
3. Both again with ``particle_stress = "recovered"`` (the 2-ring recovered field at the seeds
   is the reported stress; the estimate is the same difference, from it).

Per step: particles, the estimate (% of the peak, adapt.py A6), the true largest error of the
reported particle stress against the exact field at the seeds, every component, over the same
peak (%), the effectivity estimate / true, and the step's CPU time (busy shared machine); also
the effectivity the same difference would have against the 1-ring linear recovered field of
(E1) instead of the 2-ring quadratic one (``linear_effectivity``). A run stopped by the
scene's resource checks is recorded with its message.

    python3 -m verification.target_stress_study [--write]

``--write`` writes verification/results/target_stress_study.json (docs/stresses.md quotes
it); without it the study prints only. A few minutes.
"""

from __future__ import annotations

import argparse
import json
import time
import warnings
from pathlib import Path

import numpy as np

RESULTS = Path(__file__).resolve().parent / "results" / "target_stress_study.json"
TABLE = RESULTS.with_suffix(".md")


def lame_exact(x):
    from dem_static.gallery import curved as C
    return C.lame_stress_xy(x)


def cases():
    """{name: (scene, exact stress, targets)}: each case with the Love-Weber particle
    stress (the default) and with ``particle_stress = "recovered"`` (name + "_recovered")."""
    from dem_static.gallery import curved as C
    out = {}
    for ps in ("love_weber", "recovered"):
        tail = "" if ps == "love_weber" else "_recovered"
        for name, scene, exact, targets in (
                ("kirsch", C.kirsch(0.05, 0.005, "random", rate=0.2), C.kirsch_stress,
                 (1, 0.3, 0.1)),
                ("lame", C.lame_quarter(0.2, 0.04, "random", rate=0.2), lame_exact,
                 (1, 0.3))):
            scene["particle_stress"] = ps
            out[name + tail] = (scene, exact, targets)
    return out


def adapt_run(scene, exact, pct):
    """One adaptive run: {"target", "steps": [...], "converged", "closing" | "stopped"}."""
    from dem_static.errors import DemStaticError
    from dem_static.scene.adapt import run_adaptive, stress_percent
    from dem_static.scene.parse import validate_scene
    from dem_static.scene.run import Stages, run_spec

    rows = []

    def recorded(spec, *args):
        t = time.process_time()
        r = run_spec(spec, *args)
        est, _, _, peak, _ = stress_percent(r)
        true = 100.0 * float(np.abs(r.stress - exact(r.seeds)).max()) / peak
        cpu = time.process_time() - t
        linear = 100.0 * float(np.abs(r.stress - r.recovery.stress).max()) / peak
        rows.append(dict(particles=int(r.summary["particles"]), estimate=est, true=true,
                         effectivity=est / true, cpu=cpu, linear_effectivity=linear / true))
        print(f"  PCT {pct:g}: {rows[-1]['particles']} particles, estimate {est:.3f} %, "
              f"true {true:.3f} %, effectivity {est / true:.2f}", flush=True)
        return r

    spec = validate_scene(scene, "<dict>", check_outputs=False)
    out = dict(target=pct, steps=rows)
    t = time.process_time()
    try:
        r = run_adaptive(spec, pct, False, time.perf_counter(), recorded, Stages, on="stress")
        out.update(converged=bool(r.summary["adapt"]["converged"]),
                   closing=r.summary["adapt"]["closing"])
    except DemStaticError as error:
        out.update(converged=False, stopped=str(error))
    out["cpu"] = time.process_time() - t
    if rows:
        eff = [s["effectivity"] for s in rows]
        out.update(eff_min=min(eff), eff_max=max(eff), final_true=rows[-1]["true"],
                   final_particles=rows[-1]["particles"])
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--write", action="store_true",
                    help="write verification/results/target_stress_study.json")
    args = ap.parse_args(argv)
    warnings.simplefilter("ignore")
    out = {}
    for name, (scene, exact, targets) in cases().items():
        print(name)
        out[name] = [adapt_run(scene, exact, pct) for pct in targets]
    out["summary"] = summary(out)
    print(table(out))
    if args.write:
        RESULTS.write_text(json.dumps(out, indent=1) + "\n")
        TABLE.write_text(table(out))
        print(f"\nwrote {RESULTS}, {TABLE}")
    return 0


def summary(out) -> dict:
    """Per case: the effectivity range over every step of every run, and whether every
    converged run's true final error is at or below its target."""
    res = {}
    for name, runs in out.items():
        if name == "summary":
            continue
        eff = [s["effectivity"] for r in runs for s in r["steps"]]
        res[name] = dict(eff_min=min(eff), eff_max=max(eff), steps=len(eff),
                         in_band=sum(0.5 <= e <= 2.0 for e in eff),
                         true_below_target=all(r["final_true"] <= r["target"]
                                               for r in runs if r["converged"]))
    return res


def table(out) -> str:
    """The markdown table of every step (docs/stresses.md includes it)."""
    lines = ["| case | PCT | step | particles | estimate % | true % | effectivity | CPU s |",
             "|---|---|---|---|---|---|---|---|"]
    for name, runs in out.items():
        if name == "summary":
            continue
        for r in runs:
            for k, s in enumerate(r["steps"], 1):
                lines.append(f"| {name} | {r['target']:g} | {k} | {s['particles']:,} | "
                             f"{s['estimate']:.3g} | {s['true']:.3g} | {s['effectivity']:.2f} | "
                             f"{s['cpu']:.1f} |".replace(",", " "))
            end = ("reached" if r["converged"] else
                   "stopped: " + r.get("stopped", "the step cap"))
            lines.append(f"| {name} | {r['target']:g} | {end} | | | | | {r['cpu']:.1f} |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    raise SystemExit(main())

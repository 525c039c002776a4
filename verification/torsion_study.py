"""Saint-Venant torsion of a square prism, and the Lloyd default, for the 3D link laws.

Torsion: a prism of square section a x a (a = 1), length 3a, on cubic or random Lloyd cells
n across (h = a/n), E = 1, nu = 0.3. The end faces carry the opposite tractions
t = +-s (-y, x, 0) (scene expressions; the torque T is the moment of the discrete face
forces), one particle at the centre held (its six DOFs at 0, the exact values by symmetry).
The twist rate alpha is the least-squares fit of x u_y - y u_x = r^2 (phi_0 + alpha z) over
the particles of the middle slice |z - 1.5 a| < a/2, against Saint-Venant's
alpha = T / (G J), J = (a^4/3)(1 - (192/pi^5) sum_odd tanh(k pi/2)/k^5) = 0.1406 a^4.
Rows: the default torsion law (``torsion = "shear"``, G J_t / D) and the former one
(``torsion = 1``, E J_t / D), at 12 across also none (``torsion = 0``); random cells for
five seeds at 12 across.

Lloyd: the cantilever of tests/test_solid_beams.py (L/b = 8, clamped, end shear) on random
cells 8 across, tip deflection / Timoshenko for lloyd = 0, 10, 20 (SuperLU), with the CPU
time of the meshing (busy shared machine: ratios of one run, not benchmarks).

    python3 -m verification.torsion_study [--quick] [--write]

``--write`` stores verification/results/torsion_study.json (quoted by docs/formulation-3d.md
and docs/solid-scenes.md); without it the rows are only printed.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import warnings

import numpy as np

A, LENGTH, E, NU, S0 = 1.0, 3.0, 1.0, 0.3, 1e-3
SEEDS = (0, 1, 2, 3, 4)


def torsion_constant(a=A) -> float:
    """Saint-Venant's torsion constant of the a x a square (series to round-off)."""
    k = np.arange(1, 400, 2)
    return float(a**4 / 3 * (1 - 192 / np.pi**5 * np.sum(np.tanh(k * np.pi / 2) / k**5)))


def twist_scene(n, seeding="cubic", seed=0, lloyd=10):
    """The torsion scene (a dict for :func:`dem_static.run_scene`)."""
    h = A / n
    sd = {"type": seeding, "h": h}
    if seeding == "random":
        sd.update(lloyd=lloyd, seed=seed)
    t = [f"{-S0:.17g} * y", f"{S0:.17g} * x", 0]
    return {"mode": "3d", "title": f"torsion {seeding} {n}",
            "materials": {"solid": {"E": E, "nu": NU}},
            "box": {"lo": [-A / 2, -A / 2, 0.0], "hi": [A / 2, A / 2, LENGTH * A],
                    "seeding": sd},
            "bcs": [{"tag": "zmax", "type": "traction", "t": t},
                    {"tag": "zmin", "type": "traction", "t": [f"-({v})" if isinstance(v, str)
                                                               else 0 for v in t]}],
            "constraints": [{"near": [0.0, 0.0, LENGTH * A / 2], "ux": 0, "uy": 0, "uz": 0,
                             "tx": 0, "ty": 0, "tz": 0}],
            "solver": {"type": "amg", "tol": 1e-10}}


def twist_ratio(model, u, faces_top):
    """alpha / alpha_Saint-Venant of a solved torsion model (u (N, 3))."""
    x = model.x
    c = model.face_c[faces_top]
    F = S0 * np.stack([-c[:, 1], c[:, 0]], 1) * model.face_S[faces_top, None]
    T = float(np.sum(c[:, 0] * F[:, 1] - c[:, 1] * F[:, 0]))
    band = np.abs(x[:, 2] - LENGTH * A / 2) < A / 2
    X, Y, Z = x[band].T
    r2 = X**2 + Y**2
    coef = np.linalg.lstsq(np.stack([r2, r2 * Z], 1), X * u[band, 1] - Y * u[band, 0],
                           rcond=None)[0]
    G = E / (2 * (1 + NU))
    return float(coef[1] / (T / (G * torsion_constant())))


def twist(n, seeding="cubic", seed=0, torsion="shear"):
    """(alpha / alpha_SV, particles, CPU s) of the scene with the given link torsion law."""
    from dem_static import Problem, solve
    from dem_static.scene import validate_scene
    from dem_static.scene.parse_solid import apply_solid, mesh_solid
    from dem_static.solid import build_model3d
    t0 = time.process_time()
    spec = validate_scene(twist_scene(n, seeding, seed))
    model = build_model3d(mesh_solid(spec), spec.region_material, torsion=torsion)
    problem = Problem(model)
    apply_solid(problem, spec)
    sol = solve(problem, "amg", tol=1e-10)
    r = twist_ratio(model, sol.u, problem.faces("zmax"))
    return r, model.n_particles, time.process_time() - t0


def cantilever_random(n, lloyd, nu=0.3, slenderness=8.0):
    """Tip deflection / Timoshenko of the clamped square cantilever on random cells."""
    from dem_static import Problem, solve
    from dem_static.materials import Material
    from dem_static.solid import build_model3d
    from meshing.solid import Random, box
    b, P = 1.0, 1e-4
    L = slenderness * b
    t0 = time.process_time()
    tess = box((0, 0, 0), (b, b, L), Random(b / n, lloyd=lloyd, seed=0))
    mesh_cpu = time.process_time() - t0
    m = build_model3d(tess, Material(E, nu))
    p = Problem(m)
    p.prescribe("zmin", (0.0, 0.0, 0.0))
    p.traction("zmax", (0.0, P / b**2, 0.0))
    s = solve(p, "direct")          # AMG-CG diverged on the lloyd = 0 cells (see the docs)
    I, G = b**4 / 12, E / (2 * (1 + nu))
    kappa = 10 * (1 + nu) / (12 + 11 * nu)
    exact = P * L**3 / (3 * E * I) + P * L / (kappa * G * b * b)
    end = m.face_cell[p.faces("zmax")]
    return float(s.u[end, 1].mean() / exact), m.n_particles, mesh_cpu


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="cubic 8 and 12, one random seed")
    ap.add_argument("--write", action="store_true",
                    help="store verification/results/torsion_study.json")
    args = ap.parse_args(argv)
    warnings.simplefilter("ignore")
    out = dict(J=torsion_constant(), nu=NU, length=LENGTH, torsion={}, lloyd={})
    cases = [("cubic", n, 0) for n in ((8, 12) if args.quick else (6, 8, 12, 16))]
    cases += [("random", 8, 0)] if not args.quick else []
    cases += [("random", 12, s) for s in (SEEDS[:1] if args.quick else SEEDS)]
    cases += [] if args.quick else [("random", 16, 0)]
    for kind, n, seed in cases:
        row = {}
        laws = [("shear", "shear"), ("former", 1.0)]
        if n == 12 and seed == 0:
            laws.append(("none", 0.0))              # no torsion term: the springs alone
        for name, law in laws:
            r, N, cpu = twist(n, kind, seed, law)
            row[name] = r
            row["particles"] = N
            print(f"{kind:6s} n={n:2d} seed={seed} N={N:6d} torsion={name:6s} "
                  f"alpha/alpha_SV = {r:.5f} ({100 * (r - 1):+.2f} %) cpu {cpu:.1f} s",
                  flush=True)
        out["torsion"][f"{kind}_{n}_{seed}"] = row
    r12 = [out["torsion"][f"random_12_{s}"] for s in (SEEDS[:1] if args.quick else SEEDS)]
    for name in ("shear", "former"):
        errs = [100 * (r[name] - 1) for r in r12]
        out["torsion"][f"random_12_{name}"] = dict(mean=float(np.mean(errs)),
                                                   worst=float(max(errs, key=abs)))
    if not args.quick:
        for lloyd in (0, 10, 20):
            r, N, cpu = cantilever_random(8, lloyd)
            out["lloyd"][str(lloyd)] = dict(ratio=r, particles=N, mesh_cpu=cpu)
            print(f"cantilever random 8 across lloyd={lloyd:2d} N={N} tip/Timoshenko = "
                  f"{r:.4f} mesh cpu {cpu:.1f} s", flush=True)
    out["date"] = time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime())
    if args.write:
        from verification.common import RESULTS
        (RESULTS / "torsion_study.json").write_text(json.dumps(out, indent=1) + "\n")
        print(f"wrote {RESULTS / 'torsion_study.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""The ``dem-static`` command line.

    dem-static girkmann [--size H] [--junction-size H] [--layers N] [--solver direct|amg]
                        [--vtk PATH] [--json]

Errors in the input are one-line messages on stderr with exit status 2; no traceback.
"""

from __future__ import annotations

import argparse
import json
import sys


def _girkmann(args) -> int:
    from verification import girkmann as GK
    from verification import girkmann_geometry as G
    r = GK.run(size=args.size, junction_size=args.junction_size, layers=args.layers,
               solver=args.solver, beta=args.beta, ring=args.ring)
    if args.vtk:
        from dem_static.export import write_vtk
        write_vtk(args.vtk, r["_problem"], r["_solution"])
    out = {k: v for k, v in r.items() if not k.startswith("_")}
    out["reference"] = {"Q": G.Q_REF, "M": G.M_REF, "source": "Devloo et al. 2013"}
    if args.json:
        print(json.dumps(out))
        return 0
    p = out["parameters"]
    print("Girkmann benchmark (shell on a stiffening ring), axisymmetric DEM")
    print(f"  mesh: junction spacing {p['junction_size']} m, far {p['size']} m, "
          f"{p['layers']} layers across the shell, ring {p['ring']}, beta {p['beta']}")
    print(f"  particles {out['particles']} (shell {out['shell_particles']}, ring "
          f"{out['ring_particles']}), DOFs {out['dofs']}, junction links {out['junction_links']}")
    print(f"  Q = {out['Q']:10.3f} N/m   ({100 * out['Q_error']:+.3f} % vs {G.Q_REF})")
    print(f"  M = {out['M']:10.3f} Nm/m  ({100 * out['M_error']:+.3f} % vs {G.M_REF})")
    print(f"  ring side: Q = {out['Q_ring']:.3f} N/m, M = {out['M_ring']:.3f} Nm/m (opposite)")
    print(f"  largest shell moment {out['M_max']:.2f} Nm/m at phi = {out['phi_max_deg']:.3f} deg, "
          f"{out['M_max_distance']:.3f} m from the junction")
    print(f"  solver {out['solver']}: relative residual {out['residual']:.2e}, iterations "
          f"{out['iterations']}; z-constraint reaction {out['reaction']:.3e} N/rad "
          f"(weight {out['weight_per_radian']:.1f} N/rad)")
    t = out["times"]
    print("  times (s): " + ", ".join(f"{k} {t[k]:.2f}" for k in
                                      ("mesh", "assemble", "solve", "post", "total")))
    return 0


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="dem-static",
                                 description="Static linear elasticity with the Voronoi-cell DEM")
    sub = ap.add_subparsers(dest="command", required=True)
    g = sub.add_parser("girkmann", help="the Girkmann benchmark (shell on a stiffening ring)")
    g.add_argument("--size", type=float, default=None,
                   help="spacing far from the junction (m); alone: a uniform mesh")
    g.add_argument("--junction-size", type=float, default=None,
                   help="spacing at the junction (m)")
    g.add_argument("--layers", type=int, default=None,
                   help="particle layers across the shell (default: thickness / junction size)")
    g.add_argument("--solver", choices=("direct", "amg"), default="direct")
    g.add_argument("--beta", type=float, default=1.0, help="flexion factor (default 1)")
    g.add_argument("--ring", choices=("random", "square", "hex"), default="hex",
                   help="ring seeding (default hex lattice)")
    g.add_argument("--vtk", metavar="PATH", help="write the particles and links to VTK")
    g.add_argument("--json", action="store_true", help="print one JSON object")
    g.set_defaults(func=_girkmann)
    return ap


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    from dem_static.errors import SolverError, UnconstrainedModelError
    from meshing import GeometryError
    try:
        return args.func(args)
    except (ValueError, KeyError, GeometryError, SolverError, UnconstrainedModelError,
            OSError) as err:
        print(f"dem-static {args.command}: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())

"""The ``dem-static`` command line.

    dem-static run SCENE.toml [--solver auto|direct|pardiso|amg] [--vtk PATH] [--npz PATH] [--json] [--quiet]
                   [--target-error PCT [--target-on energy|sections|stress]] [--png PATH [--field NAME]]
    dem-static verify [--json]
    dem-static girkmann [--size H] [--junction-size H] [--layers N]
                        [--solver auto|direct|pardiso|amg|petsc] [--collar N]
                        [--collar-owner shell|collar] [--target PCT]
                        [--vtk PATH] [--png PATH] [--json] [--quiet] [--sector DEG [--no-compare]]
    dem-static --version          (also: python -m dem_static ...)

Errors (bad scenes, runs refused up front for their memory or time, conflicting conditions,
unconstrained models and near-mechanisms, solver failures, out of memory, unwritable output
paths) are one-line messages on stderr with exit status 2; no traceback (docs/bad-inputs.md
lists them). Warnings are one line each (``dem-static run: warning: ...``). Ctrl-C stops any
stage within a second with exit status 130 and no partial output. ``verify`` exits with 1
when a check fails. Progress lines go to stderr for stages longer than a second (``--quiet``:
none).
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import sys

from dem_static.errors import DemStaticError, SceneError

SOLVERS = ("auto", "direct", "pardiso", "amg", "relax", "petsc")  # solvers.BACKENDS + auto


def mpi_rank() -> int:
    """This process's MPI rank from the launcher's environment (0 without mpiexec)."""
    for key in ("OMPI_COMM_WORLD_RANK", "PMI_RANK", "PMIX_RANK"):
        if key in os.environ:
            return int(os.environ[key])
    return 0



def _check_girkmann_args(args) -> None:
    """One line naming the option for a bad spacing, slope, factor or layer count."""
    import math

    from dem_static.gallery import girkmann as G
    from dem_static.limits import CAPS
    for name in ("size", "junction_size", "ring_size", "ring_far", "shell_rate", "beta"):
        v = getattr(args, name)
        if v is None:
            continue
        ok = math.isfinite(v) and (v >= 0 if name == "beta" else v > 0) and v < 1e6
        if not ok:
            what = "a finite factor >= 0" if name == "beta" else "a positive finite number"
            raise SceneError(f"--{name.replace('_', '-')} = {v!r}: must be {what}")
    if args.layers is not None and not 1 <= args.layers <= CAPS["layers"]:
        raise SceneError(f"--layers = {args.layers}: must be in [1, {CAPS['layers']}]")
    if args.layers is None:
        p = G.parameters(args.size, args.junction_size)
        if p["layers"] > CAPS["layers"]:
            raise SceneError(f"--junction-size = {p['junction_size']!r} gives {p['layers']} "
                             f"layers across the shell (limit {CAPS['layers']}): use a "
                             f"coarser spacing or give --layers")


def _check_png(path) -> None:
    """One line for a --png path that is not a writable .png file."""
    from dem_static.scene.parse_conditions import check_writable
    if not path or not path.lower().endswith(".png"):
        raise SceneError(f"--png = {path!r}: must end in .png")
    check_writable(path, "--png")


SECTOR_UNUSED = dict(hoop="the wedge's symmetry planes are its hoop term", png="the moment "
                     "curve is the axisymmetric model's (run without --sector)",
                     target="its recipes are for the axisymmetric model",
                     write_scene="the wedge is built in Python (gallery.girkmann.sector_problem)")


def _girkmann_sector(args) -> int:
    from dem_static.gallery import girkmann as G
    for name, why in SECTOR_UNUSED.items():
        if getattr(args, name) is not None:
            raise SceneError(f"--{name.replace('_', '-')} is not used with --sector: {why}")
    from dem_static.scene.parse_solid import revolve_angle
    revolve_angle(args.sector, "--sector")
    if args.solver == "relax":
        raise SceneError("--solver relax is 2D only; --sector takes auto, direct, pardiso, "
                         "amg or petsc")
    _check_girkmann_args(args)
    params = dict(size=args.size, junction_size=args.junction_size, layers=args.layers,
                  beta=args.beta, ring=args.ring, shell_rate=args.shell_rate,
                  ring_size=args.ring_size, ring_far=args.ring_far, collar=args.collar,
                  collar_owner=args.collar_owner)
    if args.vtk is not None and not args.vtk.endswith(".vtu"):
        raise SceneError(f"--vtk = {args.vtk!r}: 3D VTK output must end in .vtu")
    if args.vtk is not None:
        from dem_static.scene.parse_conditions import check_writable
        from dem_static.solid.export import vtk_files3d
        for path in vtk_files3d(args.vtk, faces=True).values():
            check_writable(path, "--vtk")
    out = G.run_sector(args.sector, solver=args.solver, compare=not args.no_compare,
                       vtk=args.vtk, progress=_progress(args),
                       volumetric=args.volumetric or "consistent", **params)
    if args.json:
        print(json.dumps(out, default=float))
        return 0
    p, ref = out["parameters"], G.REFERENCE
    print(f"Girkmann benchmark as a 3D wedge of {out['sector']:g} degrees (one cell thick, "
          "symmetry planes on both sides)")
    print(f"  section: junction spacing {p.get('junction_size')} m, far {p.get('size')} m, "
          f"{p.get('layers')} layers; particles {out['particles']}, DOFs {out['dofs']}, "
          f"junction links {out['junction_links']}")
    print(f"  Q = {out['Q']:10.3f} N/m   ({100 * out['Q_error']:+.3f} % vs {ref['Q']})")
    print(f"  M = {out['M']:10.3f} Nm/m  ({100 * out['M_error']:+.3f} % vs {ref['M']})")
    if "axisymmetric" in out:
        a = out["axisymmetric"]
        print(f"  axisymmetric model, same section: Q = {a['Q']:.3f} N/m, M = {a['M']:.3f} Nm/m "
              f"(wedge - axisymmetric: Q {100 * out['Q_vs_axisymmetric']:+.3f} %, "
              f"M {100 * out['M_vs_axisymmetric']:+.3f} %)")
    t = out["times"]
    print(f"  solver {out['solver']}: relative residual {out['residual']:.2e}; times (s): "
          + ", ".join(f"{k} {v:.2f}" for k, v in t.items()))
    print("  note: the wedge is a revolution with loads that do not vary around the axis: "
          "the axisymmetric model (dem-static girkmann without --sector) gives the same "
          "answer at a fraction of the cost")
    for key, files in out.get("outputs", {}).items():
        print(f"  wrote {key}: " + ", ".join(files))
    return 0


def _girkmann(args) -> int:
    from dem_static.gallery import girkmann as G
    if args.sector is not None:
        return _girkmann_sector(args)
    _check_girkmann_args(args)
    if args.png is not None:
        _check_png(args.png)
    params = dict(size=args.size, junction_size=args.junction_size, layers=args.layers,
                  solver=args.solver, beta=args.beta, ring=args.ring, hoop=args.hoop,
                  volumetric=args.volumetric,
                  shell_rate=args.shell_rate, ring_size=args.ring_size, ring_far=args.ring_far,
                  collar=args.collar, collar_owner=args.collar_owner)
    chosen = None
    if args.target is not None:
        given = [f"--{k.replace('_', '-')}" for k in ("size", "junction_size", "layers",
                                                      "shell_rate", "ring_size", "ring_far",
                                                      "collar", "collar_owner")
                 if params[k] is not None]
        if given:
            raise ValueError(f"--target picks the mesh; drop {', '.join(given)}")
        chosen = G.recipe(args.target)
        params.update(chosen[2])
    if params["collar_owner"] is None:
        del params["collar_owner"]
    if args.write_scene is not None:   # the benchmark as an editable scene file, then stop
        from dem_static.export import atomic_write
        from dem_static.scene.parse_conditions import check_writable
        from dem_static.scene.spec import dump_toml
        if not args.write_scene:
            raise SceneError("--write-scene = '': an empty path: give a file name ending in "
                             ".toml")
        check_writable(args.write_scene, "--write-scene")
        text = dump_toml(G.scene(**params))
        atomic_write(args.write_scene, lambda tmp: open(tmp, "w").write(text))
        print(f"wrote {args.write_scene} (run it with: dem-static run {args.write_scene})")
        return 0
    # a recipe's bound is measured over neighbouring meshes: no extrapolation estimate
    estimate = "none" if chosen is not None else "extrapolation"
    run = G.run(vtk=args.vtk, progress=_progress(args), section_error=estimate, **params)
    out = {k: v for k, v in run.items() if not k.startswith("_")}
    if args.png is not None:
        from dem_static.pictures import girkmann_picture
        girkmann_picture(run, args.png)
        out["png"] = args.png
    if chosen is not None:
        out["target"] = dict(target_pct=args.target, bound_pct=chosen[0], recipe=chosen[2],
                             study_time_s=chosen[1])
    if args.json:
        print(json.dumps(out))
        return 0
    p, ref = out["parameters"], G.REFERENCE
    print("Girkmann benchmark (shell on a stiffening ring), axisymmetric DEM")
    if chosen is not None:
        print(f"  target {args.target} %: recipe " + " ".join(
            f"--{k.replace('_', '-')} {v}" for k, v in chosen[2].items()) +
            f"; guaranteed |Q|, |M| errors <= {chosen[0]} % over neighbouring meshes "
            f"(verification/results/girkmann_target.md)")
    print(f"  mesh: junction spacing {p['junction_size']} m, far {p['size']} m, "
          f"{p['layers']} layers across the shell, ring {p['ring']}, beta {p['beta']}, "
          f"collar {p['collar'] or 'none'}")
    print(f"  laws: volumetric {p['volumetric']}, hoop {p['hoop']}")
    print(f"  particles {out['particles']} (shell {out['shell_particles']}, ring "
          f"{out['ring_particles']}), DOFs {out['dofs']}, junction links {out['junction_links']}")
    print(f"  Q = {out['Q']:10.3f} N/m   ({100 * out['Q_error']:+.3f} % vs {ref['Q']})")
    print(f"  M = {out['M']:10.3f} Nm/m  ({100 * out['M_error']:+.3f} % vs {ref['M']})")
    e = out.get("estimate")
    if e is not None:
        print(f"  error estimate (extrapolation from "
              f"{' and '.join(map(str, e['companion_particles']))} particles, "
              f"docs/stresses.md): |eQ| = {e['Q']:.3g} N/m ({100 * e['Q_relative']:.2g} %), "
              f"|eM| = {e['M']:.3g} Nm/m ({100 * e['M_relative']:.2g} %)")
    print(f"  ring side: Q = {out['Q_ring']:.3f} N/m, M = {out['M_ring']:.3f} Nm/m (opposite)")
    print(f"  largest shell moment {out['M_max']:.2f} Nm/m at phi = {out['phi_max_deg']:.3f} deg, "
          f"{out['M_max_distance']:.3f} m from the junction")
    print(f"  solver {out['solver']}: relative residual {out['residual']:.2e}, iterations "
          f"{out['iterations']}; z-constraint reaction {out['reaction']:.3e} N/rad "
          f"(weight {out['weight_per_radian']:.1f} N/rad)")
    t = out["times"]
    print("  times (s): " + ", ".join(f"{k} {t[k]:.2f}" for k in
                                      ("mesh", "assemble", "solve", "post", "companion",
                                       "total") if k != "companion" or t[k]))
    if args.png is not None:
        print(f"  wrote {args.png}: the shell moment along the meridian")
    return 0


def _progress(args):
    from dem_static.scene import stderr_progress
    return None if args.quiet else stderr_progress(f"dem-static {args.command}")


def _run(args) -> int:
    from dem_static.scene import format_summary, run_scene
    on_step = None
    if args.target_error is not None and not args.json:
        from dem_static.scene.adapt import format_step

        def on_step(step):
            print(format_step(step), flush=True)
    from dem_static.solvers import petsc
    if petsc.world_size() > 1:     # mpiexec -n P: rank 0 runs the scene, the others solve
        if mpi_rank() > 0:
            petsc.serve()          # the PETSc solves rank 0 starts, each rank its own rows
            return 0
    field = _check_picture(args)
    try:
        result = run_scene(args.scene, solver=args.solver, vtk=args.vtk, npz=args.npz,
                           progress=_progress(args), target_error=args.target_error,
                           on_step=on_step, target_on=args.target_on)
    finally:
        petsc.release()
    if args.png is not None:
        from dem_static.pictures import scene_picture
        result.summary["png"] = dict(path=args.png, field=field,
                                     renderer=scene_picture(result, args.png, field))
    if args.json:
        print(json.dumps(result.summary, default=float))
    else:
        print(format_summary(result.summary))
        if args.png is not None:
            print(f"wrote {args.png}: {field} on the deformed body"
                  + (", the error estimate per step" if "adapt" in result.summary else ""))
    return 0


def _check_picture(args):
    """The --field of a --png picture, checked against the scene's fields before the run."""
    if args.png is None:
        if args.field is not None:
            raise SceneError("--field needs --png PATH (the picture it colours)")
        return None
    from dem_static.pictures import DEFAULT_FIELD, scene_field_names
    from dem_static.scene.spec import load_scene
    _check_png(args.png)
    names = scene_field_names(load_scene(args.scene))
    field = args.field or DEFAULT_FIELD
    if field not in names:
        raise SceneError(f"--field = {field!r}: not a field of this scene; choose one of "
                         f"{', '.join(names)}")
    return field


def _verify(args) -> int:
    from dem_static.verify import CHECKS, format_table, run_checks
    only = None
    if args.only is not None:
        only = [name.strip() for name in args.only.split(",") if name.strip()]
        unknown = [name for name in only if name not in CHECKS]
        if unknown or not only:
            raise SceneError(f"--only = {args.only!r}: choose among {', '.join(CHECKS)}")
    rows = run_checks(only=only, progress=_progress(args))
    if args.json:
        print(json.dumps(rows, default=float))
    else:
        print(format_table(rows))
    return 0 if all(r["passed"] for r in rows) else 1


def build_parser() -> argparse.ArgumentParser:
    from dem_static import __version__
    ap = argparse.ArgumentParser(prog="dem-static",
                                 description="Static linear elasticity with the Voronoi-cell DEM")
    ap.add_argument("--version", action="version", version=f"dem-static {__version__}")
    sub = ap.add_subparsers(dest="command", required=True)
    g = sub.add_parser("girkmann", help="the Girkmann benchmark (shell on a stiffening ring)")
    g.add_argument("--size", type=float, default=None,
                   help="spacing far from the junction (m); alone: a uniform mesh")
    g.add_argument("--junction-size", type=float, default=None,
                   help="spacing at the junction (m)")
    g.add_argument("--layers", type=int, default=None,
                   help="particle layers across the shell (default: thickness / junction size)")
    g.add_argument("--solver", choices=SOLVERS, default="auto",
                   help="default auto: the cheapest predicted (docs/solvers.md)")
    g.add_argument("--hoop", choices=("seed", "cell"), default=None,
                   help="hoop law: integrated over the cell (default with the consistent "
                        "volumetric law) or the paper's eq. 20 at the seed (default with "
                        "--volumetric seed)")
    g.add_argument("--volumetric", choices=("consistent", "seed"), default=None,
                   help="volumetric law (default consistent; in axisymmetric mode it implies "
                        "the cell hoop law)")
    g.add_argument("--beta", type=float, default=1.0, help="flexion factor (default 1)")
    g.add_argument("--ring", choices=("random", "square", "hex"), default="hex",
                   help="ring seeding (default hex lattice)")
    g.add_argument("--shell-rate", type=float, default=None,
                   help="growth slope of the spacing along the shell (default 0.01)")
    g.add_argument("--ring-size", type=float, default=None,
                   help="ring lattice spacing, or the random ring's spacing at the junction")
    g.add_argument("--ring-far", type=float, default=None,
                   help="random ring: spacing far from the junction")
    g.add_argument("--collar", type=int, default=None,
                   help="columns of the layered ring band continuing the shell's layers at "
                        "the junction (default none)")
    g.add_argument("--collar-owner", choices=("shell", "collar"), default=None,
                   help="which side's cut column is mirrored across the junction (default "
                        "shell; see docs/girkmann-target.md)")
    g.add_argument("--target", type=float, default=None, metavar="PCT",
                   help="pick the cheapest measured recipe whose Q and M errors stay <= PCT "
                        "%% over neighbouring meshes (verification/results/girkmann_target.md)")
    g.add_argument("--vtk", metavar="PATH", help="write the particles and links to VTK")
    g.add_argument("--png", metavar="PATH",
                   help="draw the shell's meridional moment against the reference to PATH")
    g.add_argument("--json", action="store_true", help="print one JSON object")
    g.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    g.add_argument("--write-scene", metavar="PATH",
                   help="write the benchmark as a TOML scene file (with these options) and stop")
    g.add_argument("--sector", type=float, default=None, metavar="DEG",
                   help="3D: the section revolved by DEG degrees, one cell thick, symmetry "
                        "planes on both sides (coarse default mesh; compares with the "
                        "axisymmetric model)")
    g.add_argument("--no-compare", action="store_true",
                   help="with --sector: skip the axisymmetric run on the same section")
    g.set_defaults(func=_girkmann)

    r = sub.add_parser("run", help="run a scene file (TOML; keys in README.md, docs/scene-reference.md)")
    r.add_argument("scene", metavar="SCENE.toml")
    r.add_argument("--solver", choices=SOLVERS, default=None,
                   help="override the scene's [solver] type")
    r.add_argument("--vtk", metavar="PATH", help="write particles (and links) to PATH (.vtu "
                                                 "or .vtp) and PATH's .links file")
    r.add_argument("--npz", metavar="PATH", help="write the result arrays to PATH (.npz)")
    r.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    r.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    r.add_argument("--target-error", type=float, metavar="PCT", default=None,
                   help="refine and re-solve until the ZZ error estimate is at most PCT %% "
                        "(at most 6 solves)")
    r.add_argument("--target-on", choices=("energy", "sections", "stress"), default="energy",
                   help="with --target-error: the energy-norm estimate (default), the "
                        "largest relative error estimate of the scene's sections, or the "
                        "estimated largest particle-stress error in %% of the peak stress")
    r.add_argument("--png", metavar="PATH",
                   help="draw the deformed body coloured by --field to PATH (.png; after "
                        "--target-error also the error estimate per step)")
    r.add_argument("--field", metavar="NAME", default=None,
                   help="the field of --png (default von_mises, the recovered field's; "
                        "docs/output-files.md lists the others)")
    r.set_defaults(func=_run)

    v = sub.add_parser("verify", help="patch tests and analytic checks (under a minute)")
    v.add_argument("--json", action="store_true", help="print the checks as one JSON list")
    v.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    v.add_argument("--only", metavar="NAMES", help="comma-separated checks to run (default all: "
                   "dem_static.verify.CHECKS)")
    v.set_defaults(func=_verify)
    return ap


def one_line(err: BaseException) -> str:
    """The message of an expected failure as one line (a KeyError without its quotes, a bare
    MemoryError named, newlines folded, at most 500 characters)."""
    if isinstance(err, KeyError) and err.args:
        text = str(err.args[0])
    elif isinstance(err, DemStaticError):
        text = str(err)
    else:
        text = str(err) or type(err).__name__
        if isinstance(err, MemoryError):
            text = f"out of memory ({text}); use a coarser spacing or --solver amg"
        elif not isinstance(err, (ValueError, OSError)):
            text = f"{type(err).__name__}: {text}"
    text = " ".join(text.split())
    return text if len(text) <= 500 else text[:480] + " ... (shortened)"


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    import warnings

    from meshing import GeometryError

    def one_line_warning(message, category, filename, lineno, file=None, line=None):
        text = " ".join(str(message).split())
        print(f"dem-static {args.command}: warning: {text}", file=sys.stderr, flush=True)

    previous = _terminating_signals()
    try:
        with warnings.catch_warnings():
            warnings.showwarning = one_line_warning
            return args.func(args)
    except (DemStaticError, ValueError, KeyError, IndexError, ArithmeticError, GeometryError,
            OSError, MemoryError, RecursionError) as err:
        print(f"dem-static {args.command}: error: {one_line(err)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as err:
        signum = getattr(err, "signum", signal.SIGINT)
        name = "" if signum == signal.SIGINT else f" ({signal.Signals(signum).name})"
        print(f"dem-static {args.command}: interrupted{name}", file=sys.stderr)
        return 128 + int(signum)
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)


class Terminated(KeyboardInterrupt):
    """SIGTERM or SIGHUP, raised in the main thread like SIGINT's KeyboardInterrupt, so that
    the same ``finally`` blocks remove the temporaries of an atomic write
    (:func:`dem_static.export.atomic_write_many`) and the run exits with 128 + the signal."""

    def __init__(self, signum):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def _terminating_signals() -> dict:
    """Handlers raising :class:`Terminated` for SIGTERM and SIGHUP (main thread only);
    returns the previous handlers."""
    import threading
    if threading.current_thread() is not threading.main_thread():
        return {}

    def handler(signum, frame):
        raise Terminated(signum)
    previous = {}
    for name in ("SIGTERM", "SIGHUP"):
        signum = getattr(signal, name, None)
        if signum is not None:
            previous[signum] = signal.signal(signum, handler)
    return previous


def entry(argv=None) -> None:
    """The console script: :func:`main`, then exit with its status. After an interrupt the
    process ends at once (``os._exit``) so that the abandoned stage's daemon thread cannot
    write or fail during interpreter shutdown."""
    code = main(argv)
    if code in (128 + signal.SIGINT, 128 + getattr(signal, "SIGTERM", 15),
                128 + getattr(signal, "SIGHUP", 1)):
        import os
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    sys.exit(code)


if __name__ == "__main__":
    entry()

"""Model + assembly time and memory per particle, every law and nu, on hex blocks.

    python3 -m verification.bench_assembly [--sizes 1e4,1e5,1e6] [--repeat 3]
        [--modes plane_strain] [--laws consistent,seed] [--cells hex,random]
        [--solid 1.5e4] [--before REV] [--out FILE]

The 2 x 1 block of verification/scaling.py, hexagonal cells or random ones (two Lloyd
iterations; ``--cells``), tessellated once per size and kind, shifted to x in [0.5, 2.5] so
that the axisymmetric mode is defined, E = 1 GPa, bottom wall, top
traction. For each size, volumetric law (seed, consistent), mode and nu (0.3, 0): the median
CPU seconds of ``build_model`` and of ``Problem.assemble`` (user + system, and the user part
alone: the system part is mostly page faults, which cost several times more on a loaded
machine) over ``--repeat`` runs, per 10^5 particles; then, in one more pass under
tracemalloc, the bytes per particle held by model + K and the peak of the assembly above
the model. ``--solid`` adds the 3D assembly (``dem_static.solid.assembly``) on Lloyd boxes.

``--before REV`` measures the same rows with the package of the git revision REV too (its
tree extracted by ``git archive`` to a temporary directory and imported first, in a child
process running this file), one configuration after the other in the same run, and prints
both with the ratio before / after. The machine is shared: compare the CPU times and the
ratios of one run.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
import tracemalloc

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def measure(n, law, mode, nu, repeat, cells="hex", cache={}):
    """One row: {N, model, assemble (CPU s per 1e5: user + system), user (the user part:
    the system part is mostly page faults, whose cost varies with the machine's load),
    nnz_row, held, peak (B per particle)}."""
    import numpy as np
    from dem_static import Material, Problem, build_model
    from meshing import tessellate
    from verification.scaling import block_scene
    if (n, cells) not in cache:
        cache.clear()
        tess = tessellate(block_scene(n, cells))
        tess.seeds = np.asarray(tess.seeds) + [0.5, 0.0]
        for name in ("link_centroid", "face_centroid", "cell_vertices"):
            setattr(tess, name, np.asarray(getattr(tess, name)) + [0.5, 0.0])
        cache[n, cells] = tess
    tess = cache[n, cells]
    N = tess.n_cells

    def problem():
        p = Problem(build_model(tess, Material(1e9, nu), mode, volumetric=law))
        p.prescribe("bottom", (0.0, 0.0))
        p.traction("top", (0.0, -1e6))
        return p

    tm, ta, tu = [], [], []
    for _ in range(repeat):
        c0 = time.process_time()
        p = problem()
        tm.append(time.process_time() - c0)
        c0, u0 = time.process_time(), resource.getrusage(resource.RUSAGE_SELF).ru_utime
        K = p.assemble().K
        ta.append(time.process_time() - c0)
        tu.append(resource.getrusage(resource.RUSAGE_SELF).ru_utime - u0)
        del p, K
    tracemalloc.start()
    p = problem()
    held = tracemalloc.get_traced_memory()[0]
    tracemalloc.reset_peak()
    K = p.assemble().K
    cur, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return dict(N=N, model=statistics.median(tm) * 1e5 / N,
                assemble=statistics.median(ta) * 1e5 / N,
                user=statistics.median(tu) * 1e5 / N, nnz_row=K.nnz / K.shape[0],
                held=cur / N, peak=(peak - held) / N)


def measure3d(n, law, repeat, cache={}):
    """The 3D row: a Lloyd box of about n cells, nu = 0.3, a wall, a roller and a traction;
    {N, assemble, user (CPU s per 1e5), nnz_row} of the 3D assemble_stiffness."""
    from dem_static import Material
    from dem_static.solid import build_model3d
    from dem_static.solid.assembly import assemble_stiffness
    from meshing.solid import Random, box
    try:
        from dem_static.solid import Problem3D as Problem      # before the one Problem
    except ImportError:
        from dem_static import Problem
    if n not in cache:
        cache.clear()
        cache[n] = box((0, 0, 0), (1, 1, 1), Random(n ** (-1 / 3), lloyd=3))
    m = build_model3d(cache[n], Material(2.0, 0.3), volumetric=law)
    p = Problem(m)
    p.prescribe("xmin", (0.0, 0.0, 0.0))
    p.roller("zmin", 2e-4)
    p.traction("xmax", (0.1, -0.2, 0.3))
    walls = p.walls()
    ta, tu = [], []
    for _ in range(repeat):
        c0, u0 = time.process_time(), resource.getrusage(resource.RUSAGE_SELF).ru_utime
        K = assemble_stiffness(m, walls)[0]
        ta.append(time.process_time() - c0)
        tu.append(resource.getrusage(resource.RUSAGE_SELF).ru_utime - u0)
    N = m.n_particles
    return dict(N=N, assemble=statistics.median(ta) * 1e5 / N,
                user=statistics.median(tu) * 1e5 / N, nnz_row=K.nnz / K.shape[0])


def _worker(args):
    if args.mode == "3d":
        print(json.dumps(measure3d(int(float(args.size)), args.law, args.repeat)))
    else:
        print(json.dumps(measure(int(float(args.size)), args.law, args.mode, float(args.nu),
                                 args.repeat, args.cells)))


def _child(tree, size, law, mode, nu, repeat, cells="hex"):
    """measure() in a child process importing the package of ``tree`` first."""
    env = dict(os.environ, PYTHONPATH=tree)
    out = subprocess.run([sys.executable, os.path.abspath(__file__), "--worker", "--size",
                          str(size), "--law", law, "--mode", mode, "--nu", str(nu),
                          "--repeat", str(repeat), "--cells", cells], env=env, cwd=tree, capture_output=True,
                         text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def _extract(rev):
    tree = tempfile.mkdtemp(prefix="bench-assembly-")
    archive = subprocess.run(["git", "-C", ROOT, "archive", rev], capture_output=True,
                             check=True).stdout
    subprocess.run(["tar", "-x", "-C", tree], input=archive, check=True)
    return tree


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="1e4,1e5")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--modes", default="plane_strain")
    ap.add_argument("--laws", default="consistent,seed")
    ap.add_argument("--cells", default="hex", help="hex, random or both (hex,random)")
    ap.add_argument("--before", help="git revision to measure too (before / after)")
    ap.add_argument("--solid", default="", help="3D sizes too (Lloyd boxes), e.g. 1.5e4")
    ap.add_argument("--out", help="also write the table (markdown) to this file")
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--size", help=argparse.SUPPRESS)
    ap.add_argument("--law", help=argparse.SUPPRESS)
    ap.add_argument("--mode", help=argparse.SUPPRESS)
    ap.add_argument("--nu", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.worker:
        return _worker(args)
    old = _extract(args.before) if args.before else None
    try:
        _table(args, argv, old)
    finally:
        if old:
            shutil.rmtree(old, ignore_errors=True)


def _table(args, argv, old):
    lines = []

    def emit(s):
        print(s, flush=True)
        lines.append(s)

    emit(f"`python3 -m verification.bench_assembly {' '.join(argv or sys.argv[1:])}`; CPU s per "
         "10^5 particles (median of {}), bytes per particle (tracemalloc){}".format(
             args.repeat, f"; before = {args.before}" if old else ""))
    emit("")
    head = ("| N | cells | law | mode | nu | model s | assemble s | user s | nnz/row | "
            "model+K B/p | asm peak B/p |")
    if old:
        head = ("| N | cells | law | mode | nu | assemble s before | after | ratio | user s before | "
                "after | model s | nnz/row before / after | model+K B/p before / after | "
                "asm peak B/p before / after |")
    emit(head)
    emit("|" + "---|" * (head.count("|") - 1))
    rows = [(size, cells, law, mode, nu) for size in args.sizes.split(",") if size
            for cells in args.cells.split(",") for law in args.laws.split(",")
            for mode in args.modes.split(",") for nu in (0.3, 0.0)]   # --sizes "": 3D only
    for size, cells, law, mode, nu in rows:
        a = measure(int(float(size)), law, mode, nu, args.repeat, cells)
        if not old:
            emit(f"| {a['N']} | {cells} | {law} | {mode} | {nu} | {a['model']:.3f} | "
                 f"{a['assemble']:.3f} | {a['user']:.3f} | {a['nnz_row']:.1f} | "
                 f"{a['held']:.0f} | {a['peak']:.0f} |")
            continue
        b = _child(old, size, law, mode, nu, args.repeat, cells)
        emit(f"| {a['N']} | {cells} | {law} | {mode} | {nu} | {b['assemble']:.3f} | "
             f"**{a['assemble']:.3f}** | {b['assemble'] / a['assemble']:.1f} | "
             f"{b['user']:.3f} | **{a['user']:.3f}** | {a['model']:.3f} | "
             f"{b['nnz_row']:.1f} / {a['nnz_row']:.1f} | "
             f"{b['held']:.0f} / {a['held']:.0f} | {b['peak']:.0f} / "
             f"{a['peak']:.0f} |")
    if args.solid:
        emit("")
        emit("3D (`dem_static.solid.assembly`), Lloyd box, nu = 0.3: CPU s per 10^5 particles"
             + (" before / after (user s before / after)" if old else " (user s)"))
        emit("")
        emit("| N | law | assemble s | user s | nnz/row |")
        emit("|---|---|---|---|---|")
        for size in args.solid.split(","):
            for law in args.laws.split(","):
                a = measure3d(int(float(size)), law, args.repeat)
                if old:
                    b = _child(old, size, law, "3d", 0.3, args.repeat)
                    emit(f"| {a['N']} | {law} | {b['assemble']:.2f} / **{a['assemble']:.2f}** | "
                         f"{b['user']:.2f} / **{a['user']:.2f}** | {a['nnz_row']:.1f} |")
                else:
                    emit(f"| {a['N']} | {law} | {a['assemble']:.2f} | {a['user']:.2f} | "
                         f"{a['nnz_row']:.1f} |")
    if args.out:
        with open(args.out, "w") as fh:
            fh.write("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()

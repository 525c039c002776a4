"""Model + assembly time and memory per particle, every law and mode, on a hex block.

    python3 -m verification.bench_assembly [--n 100000] [--repeat 3] [--modes ...] [--laws ...]

The 2 x 1 hexagonal block of verification/scaling.py (tessellated once, shifted to x in
[0.5, 2.5] so that the axisymmetric mode is defined), E = 1 GPa, bottom wall, top traction.
For each volumetric law (seed, consistent), mode and nu (0.3, 0): the median CPU and wall
seconds of ``build_model`` and of ``Problem.assemble``; then, in one more pass under
tracemalloc, the memory held by model + K (bytes per particle) and the peak of the assembly
above the model. The machine is shared: the CPU times are the ones to compare.
"""

from __future__ import annotations

import argparse
import statistics
import time
import tracemalloc


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=100_000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--modes", default="plane_strain,plane_stress,axisymmetric")
    ap.add_argument("--laws", default="consistent,seed")
    args = ap.parse_args(argv)
    import numpy as np
    from dem_static import Material, Problem, build_model
    from meshing import tessellate
    from verification.scaling import block_scene
    tess = tessellate(block_scene(args.n, "hex"))
    tess.seeds = np.asarray(tess.seeds) + [0.5, 0.0]
    for name in ("link_centroid", "face_centroid", "cell_vertices"):
        setattr(tess, name, np.asarray(getattr(tess, name)) + [0.5, 0.0])
    N = tess.n_cells
    print(f"{N} particles; per 1e5 particles: CPU s (wall s)")
    print(f"{'law':11s} {'mode':13s} {'nu':>4s} {'model':>14s} {'assemble':>14s} {'total':>14s}"
          f" {'nnz/row':>8s} {'model+K B/p':>12s} {'asm peak B/p':>12s}")
    for law in args.laws.split(","):
        for mode in args.modes.split(","):
            for nu in (0.3, 0.0):
                tm, ta, wm, wa = [], [], [], []
                for _ in range(args.repeat):
                    c0, t0 = time.process_time(), time.perf_counter()
                    model = build_model(tess, Material(1e9, nu), mode, volumetric=law)
                    tm.append(time.process_time() - c0)
                    wm.append(time.perf_counter() - t0)
                    p = Problem(model)
                    p.prescribe("bottom", (0.0, 0.0))
                    p.traction("top", (0.0, -1e6))
                    c0, t0 = time.process_time(), time.perf_counter()
                    K = p.assemble().K
                    ta.append(time.process_time() - c0)
                    wa.append(time.perf_counter() - t0)
                    del model, p, K
                tracemalloc.start()
                model = build_model(tess, Material(1e9, nu), mode, volumetric=law)
                p = Problem(model)
                p.prescribe("bottom", (0.0, 0.0))
                p.traction("top", (0.0, -1e6))
                held = tracemalloc.get_traced_memory()[0]
                tracemalloc.reset_peak()
                K = p.assemble().K
                cur, peak = tracemalloc.get_traced_memory()
                tracemalloc.stop()
                s = 1e5 / N
                m, a = statistics.median(tm) * s, statistics.median(ta) * s
                print(f"{law:11s} {mode:13s} {nu:4.1f} {m:6.3f} ({statistics.median(wm) * s:5.2f}) "
                      f"{a:6.3f} ({statistics.median(wa) * s:5.2f}) {m + a:6.3f} "
                      f"({(statistics.median(wm) + statistics.median(wa)) * s:5.2f}) "
                      f"{K.nnz / K.shape[0]:8.1f} {cur / N:12.0f} {(peak - held) / N:12.0f}",
                      flush=True)
                del model, p, K


if __name__ == "__main__":
    main()

"""CPU time and file sizes of the ``write`` stage of a 2D scene run (the ``.vtu`` files and
the ``.npz``).

    python3 -m verification.bench_write [--n 1e5] [--repeat 3]

Scene: that of :mod:`verification.bench_stages` (plane strain 2 x 1 hexagonal block, nu =
0.3, one section), solved once without the section error estimate; then its outputs
(``block.vtu``, ``block.links.vtu``, ``block.faces.vtu``, ``block.npz``) are written
``--repeat`` times into a temporary directory with
:func:`dem_static.scene.results.write_outputs`, the stage a run's ``write`` times. Prints the
median CPU and wall seconds and the size of every file.
"""

from __future__ import annotations

import argparse
import copy
import statistics
import tempfile
import time
from pathlib import Path


def main(argv=None):
    from dem_static.scene import run as run_module
    from dem_static.scene.results import write_outputs
    from verification.bench_stages import scene_dict

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", default="1e5")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    scene = scene_dict(int(float(args.n)), 0.3, "auto")
    scene["section_error"] = "none"
    result = run_module.run_scene(scene, write=False)
    cpu, wall, sizes = [], [], {}
    with tempfile.TemporaryDirectory() as tmp:
        spec = copy.copy(result.spec)
        spec.outputs = {**spec.outputs, "vtk": f"{tmp}/block.vtu", "npz": f"{tmp}/block.npz"}
        for _ in range(args.repeat):
            c0, t0 = time.process_time(), time.perf_counter()
            write_outputs(result, spec)
            cpu.append(time.process_time() - c0)
            wall.append(time.perf_counter() - t0)
            sizes = {p.name: p.stat().st_size for p in sorted(Path(tmp).iterdir())}
    print(f"particles {result.summary['particles']}: write CPU {statistics.median(cpu):.3f} s, "
          f"wall {statistics.median(wall):.3f} s (medians of {args.repeat})")
    for name, size in sizes.items():
        print(f"  {name}: {size / 1e6:.1f} MB")
    print(f"  total: {sum(sizes.values()) / 1e6:.1f} MB")


if __name__ == "__main__":
    main()

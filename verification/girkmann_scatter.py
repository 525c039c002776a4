"""Controlled experiments on the scatter of the Girkmann M error on coarse meshes.

    python3 -m verification.girkmann_scatter [NAME ...]

Each experiment sweeps one mesh parameter with everything else fixed and prints the range and
standard deviation of the Q and M errors (%, against Devloo et al.) and the M error of every
point. Names: base_<ring>, E1_fine_ring, E2_ring_size, E2b_ring_seed, E5_shell_rate,
E3_no_torque, E4_seed_law, C1_collar_ring_size, C2_collar_ring_seed, C3_collar_<ring>,
C4_collar_shell_rate, the collar ones with the collar owning the cut (suffix _cown), F0/F1 on a
fine junction (all by default).
The evidence and its reading: verification/results/girkmann_scatter.md.
"""

from __future__ import annotations


import numpy as np

from dem_static.gallery import girkmann as G

JS = tuple(np.round(np.arange(0.0125, 0.03001, 0.00125), 5))   # 0.0125 .. 0.03 m
RING_SIZES = tuple(np.round(np.linspace(0.016, 0.024, 9), 4))
RATES = tuple(np.round(np.linspace(0.1, 0.3, 9), 3))
BASE = dict(shell_rate=0.2)
EXPERIMENTS = {
    "base_hex": ("junction_size", JS, dict(BASE, ring="hex")),
    "base_square": ("junction_size", JS, dict(BASE, ring="square")),
    "base_random0": ("junction_size", JS, dict(BASE, ring="random", seed=0)),
    "base_random1": ("junction_size", JS, dict(BASE, ring="random", seed=1)),
    "base_random2": ("junction_size", JS, dict(BASE, ring="random", seed=2)),
    "E1_fine_ring": ("junction_size", JS, dict(BASE, ring="hex", ring_size=0.005)),
    "E2_ring_size": ("ring_size", RING_SIZES, dict(BASE, junction_size=0.02, ring="hex")),
    "E2b_ring_seed": ("seed", range(8), dict(BASE, junction_size=0.02, ring="random")),
    "E5_shell_rate": ("shell_rate", RATES, dict(junction_size=0.02, ring="hex")),
    "C4_collar_shell_rate": ("shell_rate", RATES, dict(junction_size=0.02, ring="hex",
                                                       collar=4)),
    "E3_no_torque": ("junction_size", JS, dict(BASE, ring="hex", weight_torque=False)),
    "E4_seed_law": ("junction_size", JS, dict(BASE, ring="hex", volumetric="seed",
                                              hoop="cell")),
    "C1_collar_ring_size": ("ring_size", RING_SIZES, dict(BASE, junction_size=0.02, ring="hex",
                                                          collar=4)),
    "C2_collar_ring_seed": ("seed", range(8), dict(BASE, junction_size=0.02, ring="random",
                                                   collar=4)),
    "C3_collar_hex": ("junction_size", JS, dict(BASE, ring="hex", collar=4)),
    "C3_collar_square": ("junction_size", JS, dict(BASE, ring="square", collar=4)),
    "C3_collar_random1": ("junction_size", JS, dict(BASE, ring="random", seed=1, collar=4)),
}
# the same collar experiments with the collar owning the cut (its tilted first column
# mirrored into the shell): names ending in _cown
EXPERIMENTS.update({name + "_cown": (var, values, dict(base, collar_owner="collar"))
                    for name, (var, values, base) in list(EXPERIMENTS.items())
                    if "collar" in base})
EXPERIMENTS["F1_collar_fine"] = ("collar", (4, 8, 12), dict(junction_size=0.005,
                                                             shell_rate=0.05, ring="hex",
                                                             ring_size=0.01))
EXPERIMENTS["F1_collar_fine_cown"] = ("collar", (4, 8, 12), dict(junction_size=0.005,
                                                                  shell_rate=0.05, ring="hex",
                                                                  ring_size=0.01,
                                                                  collar_owner="collar"))
EXPERIMENTS["F0_no_collar_fine"] = ("ring_size", (0.005, 0.0075, 0.01),
                                    dict(junction_size=0.005, shell_rate=0.05, ring="hex"))


def sweep(var, values, base):
    Q, M = [], []
    for v in values:
        p = dict(base)
        p[var] = int(v) if var in ("seed", "collar") else float(v)
        r = G.pipeline(**p)
        Q.append(100 * r["Q_error"])
        M.append(100 * r["M_error"])
    return np.array(Q), np.array(M)


def main(argv=None):
    from verification.common import parser
    ap = parser(__doc__)
    ap.add_argument("names", nargs="*", metavar="NAME", help="experiments to run (default: all)")
    names = ap.parse_args(argv).names or list(EXPERIMENTS)
    unknown = [n for n in names if n not in EXPERIMENTS]
    if unknown:
        ap.error(f"unknown experiment {unknown[0]} (one of {', '.join(EXPERIMENTS)})")
    for name in names:
        var, values, base = EXPERIMENTS[name]
        Q, M = sweep(var, values, base)
        print(f"{name:20s} M {M.min():+.3f}..{M.max():+.3f} sd {M.std():.3f} | Q {Q.min():+.3f}.."
              f"{Q.max():+.3f} | M: " + " ".join(f"{m:+.2f}" for m in M), flush=True)


if __name__ == "__main__":
    main()

"""Memory limits: estimate a run's peak memory from its particle count, refuse one too large.

The per-particle costs are measured (``python3 -m verification.scaling``: peak resident
memory, ``ru_maxrss``, of one subprocess per size, plane-strain blocks of hexagonal and
Lloyd-relaxed cells, nu = 0.3; see verification/results/scaling_report.md):

- the interpreter with numpy, scipy, shapely and pyamg loaded: ``BASE_BYTES`` (80 MB;
  measured 77 MB);
- tessellation + model + assembly: ``MESH_ASSEMBLY_BYTES`` per particle (the block assembly
  of issue 13: assembly peak 4.1 kB per particle above the model's 0.6 kB, tracemalloc at
  1e5; the tessellation stage peaks at 1.5 kB per particle);
- ``amg``: the smoothed-aggregation hierarchy and the CG vectors on top of that,
  ``AMG_BYTES`` per particle (measured total peak of a whole ``dem-static run``: 7.1 kB per
  particle at 1e6, 7.17 GB; verification/results/stages.md);
- ``pardiso``: ``PARDISO_BYTES`` per particle on top (measured whole-run peak 13.9 and 14.6 kB
  per particle at 3e4 and 1e5 particles, nearly linear: nested dissection);
- ``direct``: the SuperLU factors (fitted with the former default ordering COLAMD; the
  present MMD_AT_PLUS_A fills less, so this is an upper bound), whose fill grows faster than N:
  ``DIRECT_FILL_BYTES * N ** DIRECT_FILL_EXPONENT`` (fitted on the hexagonal block, 1e4 and
  3e4 particles: 28 and 43 kB per particle; the Lloyd block fits N^1.27, the Girkmann scene
  (nu = 0, layered shell) N^1.18 with 17 kB per particle at 1.1e5. Beyond 3e4 it is an
  extrapolation: about 7 GB at 1e5 and 170 GB at 1e6 particles).

Axisymmetric mode adds the hoop operator (about 5 %); nu = 0 everywhere removes the
volumetric term (its 2-ring coupling), which roughly halves the assembly and the factors: the
estimate does not take that into account (it is an upper bound there).

    >>> estimate_memory(10_000, "plane_strain", "amg") < estimate_memory(10_000, "plane_strain", "direct")
    True
    >>> check_memory(10**9, "plane_strain", "direct", available=16e9)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    MemoryError: 1000000000 particles (plane_strain, direct solver) needs about ... GB, this machine has 16.0 GB available ...
"""

from __future__ import annotations

import os

BASE_BYTES = 80e6
MESH_ASSEMBLY_BYTES = 5.0e3        # per particle
AMG_BYTES = 2.1e3                  # per particle
PARDISO_BYTES = 10.0e3             # per particle (fill + MKL), on top of the assembly
DIRECT_FILL_BYTES = 786.0          # times N ** DIRECT_FILL_EXPONENT
DIRECT_FILL_EXPONENT = 1.39
MODE_FACTOR = {"plane_strain": 1.0, "plane_stress": 1.0, "axisymmetric": 1.05}
SOLVERS = ("direct", "pardiso", "amg", "relax", "petsc")


def estimate_memory(n_particles: int, mode: str = "plane_strain", solver: str = "direct") -> int:
    """Estimated peak memory (bytes) of mesh + assembly + solve for ``n_particles``."""
    n = int(n_particles)
    if n < 0:
        raise ValueError(f"n_particles must be >= 0, got {n_particles!r}")
    if mode not in MODE_FACTOR:
        raise ValueError(f"unknown mode {mode!r}; choose one of {list(MODE_FACTOR)}")
    if solver not in SOLVERS:
        raise ValueError(f"unknown solver {solver!r}; choose one of {list(SOLVERS)}")
    per = MESH_ASSEMBLY_BYTES * n
    if solver == "direct":
        per += DIRECT_FILL_BYTES * float(n) ** DIRECT_FILL_EXPONENT
    elif solver == "pardiso":
        per += PARDISO_BYTES * n
    elif solver == "amg":
        per += AMG_BYTES * n
    return int(BASE_BYTES + MODE_FACTOR[mode] * per)


def available_memory() -> int:
    """Bytes available to a new allocation: MemAvailable of /proc/meminfo (Linux), else the
    physical memory."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_AVPHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return 0


def check_memory(n_particles: int, mode: str = "plane_strain", solver: str = "direct",
                 available: float | None = None, fraction: float = 0.9) -> int:
    """Raise MemoryError if the estimate exceeds ``fraction`` of the available memory.

    Returns the estimate (bytes) when it fits. ``available`` (bytes) defaults to
    :func:`available_memory`; 0 or an unknown amount skips the check.
    """
    need = estimate_memory(n_particles, mode, solver)
    have = available_memory() if available is None else float(available)
    if have > 0 and need > fraction * have:
        alt = ""
        if solver in ("direct", "pardiso"):
            amg = estimate_memory(n_particles, mode, "amg")
            if amg <= fraction * have:
                alt = f"; solver='amg' needs about {amg / 1e9:.1f} GB"
        raise MemoryError(
            f"{int(n_particles)} particles ({mode}, {solver} solver) needs about "
            f"{need / 1e9:.1f} GB, this machine has {have / 1e9:.1f} GB available "
            f"(limit {fraction:.0%}){alt}: use a coarser mesh or a graded size field")
    return need

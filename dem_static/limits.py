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
- ``direct``: the SuperLU factors (the particle-graph MMD ordering of
  :mod:`dem_static.solvers.direct`), the permuted copy of K and SuperLU's workspace, whose
  fill grows faster than N: ``DIRECT_FILL_BYTES * DIRECT_FILL_LAW[law] * N **
  DIRECT_FILL_EXPONENT`` (``python3 -m verification.bench_auto``, "Direct memory" in
  verification/results/auto_bench.md: the peak resident memory of the direct run above the
  assembled model, plane-strain hex and Lloyd blocks and the Girkmann meshes from 5e3 to 2e5
  particles; one exponent, and per law the largest measured / N^e, so the estimate bounds
  every measured case: with nu = 0 (law ``"none"``, no volumetric term) 0.32 of the seed
  law's, the consistent law 0.86. The former fit, 786 N^1.39 with the COLAMD ordering, was
  3.8x high at 2e5 with nu = 0 and 23 % low at 3e4 with nu = 0.3, seed law, Lloyd cells).

Axisymmetric mode adds the hoop operator (about 5 %); nu = 0 everywhere removes the
volumetric term (its 2-ring coupling), which roughly halves the assembly: the assembly
estimate does not take that into account (it is an upper bound there).

3D models (mode ``"3d"``; ``python3 -m verification.bench_solid``, cubic box, nu = 0.3, ~183
nonzeros per row): mesh + model + assembly 1.15 GB and AMG 2.8 GB traced at 97 336 particles
(3.4 GB max rss), ``MESH_ASSEMBLY_3D`` + ``AMG_3D`` per particle; the SuperLU factors
(MMD_AT_PLUS_A, symmetric mode) of a cubic box have nnz(L+U) 1.87 M at 512 particles and
29.7 M at 2744, 12 bytes per entry: ``DIRECT_FILL_3D * N ** DIRECT_EXPONENT_3D`` (an upper
bound for shells and wedges: the 14 021-particle Girkmann wedge factors in about 1 GB; about
135 GB at 1e5 particles). PARDISO's nested dissection fills less: the same bound is used.

    >>> estimate_memory(10_000, "plane_strain", "amg") < estimate_memory(10_000, "plane_strain", "direct")
    True
    >>> check_memory(10**9, "plane_strain", "direct", available=16e9)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    dem_static.errors.ResourceError: 1000000000 particles (plane_strain, direct solver) needs about ... GB, this machine has 16.0 GB available ...
"""

from __future__ import annotations

import os

from .errors import ResourceError

BASE_BYTES = 80e6
MESH_ASSEMBLY_BYTES = 5.0e3        # per particle
AMG_BYTES = 2.1e3                  # per particle
PARDISO_BYTES = 10.0e3             # per particle (fill + MKL), on top of the assembly
DIRECT_FILL_BYTES = 4.96e3          # times N ** DIRECT_FILL_EXPONENT (seed law, nu != 0)
DIRECT_FILL_EXPONENT = 1.237
DIRECT_FILL_LAW = {"seed": 1.0, "consistent": 0.86, "none": 0.32}   # times DIRECT_FILL_BYTES
MODE_FACTOR = {"plane_strain": 1.0, "plane_stress": 1.0, "axisymmetric": 1.05}
SOLVERS = ("direct", "pardiso", "amg", "relax", "petsc")
MESH_ASSEMBLY_3D = 12e3            # per particle, 3D
AMG_3D = 24e3                      # per particle, 3D
DIRECT_FILL_3D, DIRECT_EXPONENT_3D = 760.0, 1.65


def estimate_memory(n_particles: int, mode: str = "plane_strain", solver: str = "direct",
                    law: str = "seed") -> int:
    """Estimated peak memory (bytes) of mesh + assembly + solve for ``n_particles``; ``law``
    (the volumetric law, ``"none"`` when nu = 0 everywhere, as in
    :func:`dem_static.costs.predict`) scales the 2D SuperLU factors (default ``"seed"``, the
    largest)."""
    n = int(n_particles)
    if n < 0:
        raise ValueError(f"n_particles must be >= 0, got {n_particles!r}")
    if mode not in MODE_FACTOR and mode != "3d":
        raise ValueError(f"unknown mode {mode!r}; choose one of {list(MODE_FACTOR) + ['3d']}")
    if solver not in SOLVERS:
        raise ValueError(f"unknown solver {solver!r}; choose one of {list(SOLVERS)}")
    if mode == "3d":
        extra = (DIRECT_FILL_3D * float(n) ** DIRECT_EXPONENT_3D
                 if solver in ("direct", "pardiso") else AMG_3D * n if solver == "amg" else 0.0)
        return int(BASE_BYTES + MESH_ASSEMBLY_3D * n + extra)
    per = MESH_ASSEMBLY_BYTES * n
    if solver == "direct":
        if law not in DIRECT_FILL_LAW:
            raise ValueError(f"unknown law {law!r}; choose one of {list(DIRECT_FILL_LAW)}")
        per += DIRECT_FILL_BYTES * DIRECT_FILL_LAW[law] * float(n) ** DIRECT_FILL_EXPONENT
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
                 available: float | None = None, fraction: float = 0.9, law: str = "seed") -> int:
    """Raise :class:`~dem_static.errors.ResourceError` (a ``MemoryError``) if the estimate exceeds ``fraction`` of the available memory.

    Returns the estimate (bytes) when it fits. ``available`` (bytes) defaults to
    :func:`available_memory`; 0 or an unknown amount skips the check.
    """
    need = estimate_memory(n_particles, mode, solver, law)
    have = available_memory() if available is None else float(available)
    if have > 0 and need > fraction * have:
        alt = ""
        if solver in ("direct", "pardiso"):
            amg = estimate_memory(n_particles, mode, "amg")
            if amg <= fraction * have:
                alt = f"; solver='amg' needs about {amg / 1e9:.1f} GB"
        raise ResourceError(
            f"{int(n_particles)} particles ({mode}, {solver} solver) needs about "
            f"{need / 1e9:.1f} GB, this machine has {have / 1e9:.1f} GB available "
            f"(limit {fraction:.0%}){alt}: use a coarser mesh or a graded size field"
            + (", or the axisymmetric / plane-strain model if the scene allows"
               if mode == "3d" else ""))
    return need


# ------------------------------------------------------------------ up-front scene estimate
# Stage costs per particle (seconds, 2-core machine, verification/results/scaling_report.md:
# CPU times of the plane-strain blocks and the Girkmann scene at 1e4 ... 1e6 particles).
MESH_SECONDS = 1.7e-5              # lattice / layered tessellation, per particle
LLOYD_SECONDS = 2.1e-6             # one Lloyd iteration, per particle (random 1e5: 3.8 s)
CANDIDATE_SECONDS = 5e-8           # one candidate seed of the random seeding
CANDIDATE_BYTES = 120.0            # per candidate seed (coordinates, jitter, h, masks)
ASSEMBLY_SECONDS = 2.0e-5          # per particle
# the solve: dem_static.costs.predict (the cost model of solver="auto") on the scene's features
MAX_SECONDS = 3600.0               # refuse a run estimated to take longer (env override)
MAX_PARTICLES = 5e7                # beyond one machine's reach in any case
MIN_PARTICLES = 2                  # per region: fewer is a spacing larger than the region
SQRT3_2 = 0.8660254037844386

# Caps on the counts a scene can set (validated in the scene parsers, one line each).
CAPS = dict(layers=10_000, lloyd=10_000, refinements=1_000, polygon_points=100_000,
            boundary_edges=10_000, regions=1_000, conditions=10_000, maxiter=10_000_000,
            seed=2**63 - 1, magnitude=1e100)


def limit_from_env(name: str, default: float) -> float:
    """``DEM_STATIC_<NAME>`` from the environment when it is a positive number, else
    ``default`` (e.g. ``DEM_STATIC_MAX_SECONDS=36000`` to allow ten-hour runs)."""
    try:
        v = float(os.environ.get(f"DEM_STATIC_{name.upper()}", ""))
    except ValueError:
        return default
    return v if v > 0 else default


def _integral_inv_h2(rp, size, budget=40_000, levels=14):
    """(integral of 1/h^2 over the region polygon, its area): a quadtree over the bounding
    box, cells on the boundary or coarser than the local spacing split in four, the rest
    summed at their centres (vectorised per level; at most ``budget`` cells per level)."""
    import numpy as np
    import shapely

    from meshing.seeding import boundary_distance
    lo, hi = rp.xy.min(0), rp.xy.max(0)
    w = hi - lo
    d = float(max(w.max(), 1e-300)) / 64
    nx, ny = max(1, int(np.ceil(w[0] / d))), max(1, int(np.ceil(w[1] / d)))
    i, j = np.meshgrid(np.arange(nx), np.arange(ny), indexing="xy")
    c = lo + d * (np.stack([i.ravel(), j.ravel()], 1) + 0.5)
    graded = bool(size.refinements) or size.lipschitz > 0
    total = area = 0.0
    for level in range(levels):
        h = size(c)
        dist = boundary_distance(rp, c, within=0.7072 * d)   # only "nearer than" is used
        inside = shapely.contains_xy(rp.polygon, c[:, 0], c[:, 1])
        split = ((dist < 0.7072 * d) & (d > 0.5 * h) & (level < 5)) | \
            (graded & (h < 2 * d) & inside)
        last = level == levels - 1 or 4 * int(split.sum()) > budget
        keep = inside & (~split | last)
        with np.errstate(divide="ignore", over="ignore"):
            total += float(np.sum(d * d / h[keep] ** 2))
        area += d * d * int(keep.sum())
        if last or not split.any():
            break
        c = c[split]
        q = 0.25 * d
        c = (c[:, None, :] + np.array([[-q, -q], [q, -q], [-q, q], [q, q]])).reshape(-1, 2)
        d *= 0.5
    return total, area


def _boundary_inv_h(rp, size) -> float:
    """Integral of 1/h along the region's boundary polygon (piece midpoints, 8 per piece)."""
    import numpy as np
    a, b = rp.piece_start, rp.piece_end
    t = (np.arange(8) + 0.5) / 8
    x = (a[:, None, :] + t[None, :, None] * (b - a)[:, None, :]).reshape(-1, 2)
    length = np.repeat(np.hypot(*(b - a).T) / 8, 8)
    return float(np.sum(length / size(x)))


def _region_estimate(spec, ri, path):
    """(particles, candidate seeds, Lloyd particle-iterations, finest spacing, boundary
    faces) of region ``ri``; the faces are the integral of 1/h along the region's boundary
    (interfaces included)."""
    import math

    import numpy as np

    from meshing import GeometryError, Lattice, Layered, RandomSeeding
    from meshing.sizefield import as_size_field
    scene = spec.scene
    region = scene.regions[ri]
    seeding = region.seeding
    try:
        size = seeding.size(spec.size)
    except GeometryError as error:
        raise ResourceError(f"{path}.seeding: {error}") from None
    rp = scene.region_polygon(ri)
    lo, hi = rp.xy.min(0), rp.xy.max(0)
    w = hi - lo
    if isinstance(seeding, Lattice):
        h = seeding.h if seeding.h is not None else size.h_min
        hx, hy = (h, h) if seeding.kind == "square" else (h, h * SQRT3_2)
        if seeding.fit:
            nx, ny = max(1.0, round(w[0] / hx)), max(1.0, round(w[1] / hy))
            hx, hy = w[0] / nx, w[1] / ny
        with np.errstate(divide="ignore", over="ignore"):
            faces = float(np.float64(rp.polygon.length) / np.float64(h))
            return float(np.float64(rp.polygon.area) / (np.float64(hx) * hy)), 0.0, 0.0, h, \
                faces
    if isinstance(seeding, Layered):
        try:
            _, ea, eb, polar = seeding._frame(scene, ri)
        except GeometryError as error:
            raise ResourceError(f"{path}.seeding: {error}") from None
        f = as_size_field(seeding.h) if seeding.h is not None else size
        s = np.linspace(0, 1, 8193)
        mid = Layered._mid(ea, eb, polar, s)
        seg = np.hypot(*np.diff(mid, axis=0).T)
        columns = max(1.0, round(float(np.sum(seg / f(0.5 * (mid[1:] + mid[:-1]))))))
        return columns * seeding.layers, 0.0, 0.0, f.h_min, 2.0 * (columns + seeding.layers)
    if not isinstance(seeding, RandomSeeding):    # a seeding this estimate does not know:
        return float("nan"), 0.0, 0.0, size.h_min, 0.0  # unknown count: nothing refused
    inv_h2, _ = _integral_inv_h2(rp, size)
    density = 1.0 / SQRT3_2
    n = density * (inv_h2 - seeding.margin * _boundary_inv_h(rp, size))
    h_min = max(size.h_min, 1e-12)
    candidates = 0.0
    for level in range(40):           # the hex candidates of every level over the bounding box
        hk = h_min * 2.0 ** level
        if level and hk > 2.0 * size.h_far:
            break
        candidates += (w[0] / hk + 3) * (w[1] / (hk * SQRT3_2) + 3)
    return max(n, 0.0), candidates, max(n, 0.0) * seeding.lloyd, h_min, \
        _boundary_inv_h(rp, size)


def estimate_scene(spec, available: float | None = None) -> dict:
    """The particle count, peak memory and stage times of a validated scene, before meshing.

    Counts: a lattice fills the region's area at its (fitted) spacing, area / h^2 (square)
    or area / (h^2 sqrt(3)/2) (hex); a random seeding places 2 / (sqrt(3) h(x)^2) seeds per
    unit area (hexagonal candidates thinned to the size field), less a band of ``margin`` h
    along the boundary, the integral of 1/h^2 taken on a quadtree clipped to the region
    polygon; a layered seeding has columns = integral of ds / h along its mid-curve, times
    its layers. Memory: :func:`estimate_memory` of the total, or the random seeding's
    candidate seeds over the bounding box at the finest spacing, if more. Times: the
    per-particle costs above (meshing with Lloyd iterations, assembly) and the solver's
    predicted cost (:func:`dem_static.costs.predict`, the model of ``solver="auto"``) on the
    scene's features: N, the mode, the width w = min(sqrt(N), 2 N / boundary faces) (the faces along
    the regions' boundaries, interfaces counted too: w is at most underestimated, the
    direct cost with it) and the volumetric law (none when nu = 0 in every region).
    ``solver = "auto"`` is estimated as the backend it would run: SuperLU when its predicted
    cost is the lower and its memory fits ``0.9 * available`` (default
    :func:`available_memory`), else AMG; relax and petsc as AMG.

    Parameters
    ----------
    spec : dem_static.scene.SceneSpec
        A validated scene (geometry objects built, nothing meshed).
    available : float, optional
        Bytes available (for the memory fit of the ``auto`` pick).

    Returns
    -------
    dict
        ``particles`` (float), ``regions`` {name: particles}, ``spacing`` {name: h_min},
        ``memory`` (bytes), ``mesh_memory`` (bytes), ``solver`` (the scene's),
        ``backend`` (the one estimated), ``features`` (of the cost model), ``seconds``
        {stage: s}, ``total_seconds``.
    """
    import math

    from .costs import predict
    regions, spacing = {}, {}
    candidates = lloyd_work = faces = 0.0
    for ri, region in enumerate(spec.scene.regions):
        n, cand, work, h, f = _region_estimate(spec, ri, f"regions[{ri}]")
        regions[region.name], spacing[region.name] = n, h
        candidates += cand
        lloyd_work += work
        faces += f
    N = float(sum(n for n in regions.values() if n == n))     # known counts (nan: unknown)
    solver = spec.solver.get("type", "auto") if spec.solver else "auto"
    mode = spec.mode
    n_int = int(min(N, 1e18))
    nu_zero = all(m.nu == 0 for m in spec.region_material.values())
    features = dict(dim=2, N=N, mode=mode, law="none" if nu_zero else spec.volumetric,
                    w=min(math.sqrt(N), 2.0 * N / faces) if faces > 0 else math.sqrt(N))
    cost = predict(features)
    backend = solver if solver in ("direct", "pardiso") else "amg"
    if solver == "auto" and cost["direct"] <= cost["amg"] and N < 1e18:
        have = available_memory() if available is None else float(available)
        if not have > 0 or estimate_memory(n_int, mode, "direct", features["law"]) <= 0.9 * have:
            backend = "direct"
    mem = estimate_memory(n_int, mode, backend, features["law"]) if N < 1e18 else float("inf")
    mesh_mem = BASE_BYTES + CANDIDATE_BYTES * candidates + MESH_ASSEMBLY_BYTES * N
    seconds = dict(mesh=MESH_SECONDS * N + LLOYD_SECONDS * lloyd_work
                   + CANDIDATE_SECONDS * candidates,
                   assemble=ASSEMBLY_SECONDS * N, solve=cost[backend])
    return dict(particles=N, regions=regions, spacing=spacing, memory=max(mem, mesh_mem),
                mesh_memory=mesh_mem, solver=solver, backend=backend, features=features,
                mode=mode, seconds=seconds, total_seconds=float(sum(seconds.values())))


def _fmt_bytes(b: float) -> str:
    if b == float("inf") or b >= 1e30:
        return "more than 1e30 bytes"
    for unit, scale in (("PB", 1e15), ("TB", 1e12), ("GB", 1e9), ("MB", 1e6)):
        if b >= scale:
            return f"{b / scale:.3g} {unit}"
    return f"{b:.3g} bytes"


def _fmt_count(n: float) -> str:
    if not n < 1e30:
        return "more than 1e30"
    return f"{n:.3g}" if n >= 1e6 else f"{int(round(n))}"


def check_scene(spec, available: float | None = None, max_seconds: float | None = None,
                fraction: float = 0.9) -> dict:
    """:func:`estimate_scene`, then refuse (:class:`~dem_static.errors.ResourceError`, one
    line naming the quantity, the estimate and the way out) a scene whose memory exceeds
    ``fraction`` of the available memory, whose estimated time exceeds ``max_seconds``
    (default :data:`MAX_SECONDS`, or ``DEM_STATIC_MAX_SECONDS``), with more than
    :data:`MAX_PARTICLES` particles, or with a region of fewer than :data:`MIN_PARTICLES`
    particles (a spacing larger than the region). Returns the estimate."""
    est = estimate_scene(spec, available)
    N = est["particles"]
    for k, (name, n) in enumerate(est["regions"].items()):
        if n < MIN_PARTICLES - 0.5:
            rp = spec.scene.region_polygon(k)
            w = rp.xy.max(0) - rp.xy.min(0)
            raise ResourceError(
                f"regions[{k}] ({name!r}): spacing h = {est['spacing'][name]:.6g} gives about "
                f"{_fmt_count(n)} particle(s) in a region of {w[0]:.6g} x {w[1]:.6g}: a "
                f"one-particle model; use h <= {min(w) / 3:.6g}")
    have = available_memory() if available is None else float(available)
    limit_s = limit_from_env("max_seconds", MAX_SECONDS) if max_seconds is None else max_seconds
    finest = min(est["spacing"].values())
    way_out = (f"use a coarser spacing (finest h = {finest:.3g})"
               + ("" if est["solver"] != "direct" else " or solver = \"amg\"")
               + "; larger models need a distributed backend (not available)")
    if N > MAX_PARTICLES:
        raise ResourceError(f"particles: about {_fmt_count(N)} estimated, more than the "
                            f"{MAX_PARTICLES:.0e} one machine can hold: use a coarser spacing "
                            f"(finest h = {finest:.3g}); larger models need a distributed "
                            f"backend (not available)")
    if est["mesh_memory"] > fraction * have > 0 and est["mesh_memory"] >= est["memory"]:
        raise ResourceError(
            f"meshing memory: about {_fmt_bytes(est['mesh_memory'])} (random seeding "
            f"candidates at the finest spacing h = {finest:.3g} over the bounding box), this "
            f"machine has {_fmt_bytes(have)} available: refine only where needed (size field "
            f"refinements with a larger h) or use a lattice")
    if est["memory"] > fraction * have > 0:
        alt = ""
        if est["solver"] == "direct" and N < 1e18:
            amg = estimate_memory(int(N), est["mode"], "amg")
            if amg <= fraction * have:
                alt = f"; solver = \"amg\" needs about {_fmt_bytes(amg)}"
        raise ResourceError(
            f"memory: about {_fmt_count(N)} particles ({est['mode']}, {est['solver']} "
            f"solver) need about {_fmt_bytes(est['memory'])}, this machine has "
            f"{_fmt_bytes(have)} available{alt}: "
            + (way_out.replace(' or solver = "amg"', "") if alt else way_out))
    if est["total_seconds"] > limit_s:
        stage = max(est["seconds"], key=est["seconds"].get)
        raise ResourceError(
            f"time: about {_fmt_count(N)} particles would take about "
            f"{est['total_seconds']:.3g} s (mostly {stage}), over the limit of {limit_s:.0f} s "
            f"(DEM_STATIC_MAX_SECONDS): {way_out}"
            + ("; or fewer Lloyd iterations" if stage == "mesh" else ""))
    return est


# ------------------------------------------------------------------ up-front 3D estimate
# Per particle, 2-core machine (busy), meshing.solid.box on the unit cube: cubic 32 768 cells
# in 3.7 s CPU, random 13 824 cells in 2.6 s and 1.76e-4 s more per Lloyd iteration (each a
# Qhull Voronoi of the seeds and their mirrors); extrusions and revolutions of a 2D
# tessellation: the 2D stage (MESH_SECONDS) plus the lifting, below the box's cost.
MESH_3D_SECONDS = 2.0e-4           # per particle (the random box; cubic 1.1e-4)
LLOYD_3D_SECONDS = 1.8e-4          # one Lloyd iteration, per particle
ASSEMBLY_3D_SECONDS = 1.0e-4       # per particle (6 DOFs, ~183 nonzeros per row)


def _box_count(lo, hi, seeding) -> float:
    """The seeds :mod:`meshing.solid.box` places: cubic round(w / h) per axis (at least 1),
    bcc that plus the (n - 1)^3 body centres, random round(V / h^3) (at least 1)."""
    import numpy as np
    w = np.asarray(hi, float) - np.asarray(lo, float)
    h = float(seeding["h"])
    with np.errstate(over="ignore", divide="ignore"):
        n = np.maximum(1.0, np.round(w / h))
        if seeding["type"] == "random":
            return float(max(1.0, round(float(np.prod(w)) / h ** 3)))
        count = float(np.prod(n))
        if seeding["type"] == "bcc" and np.all(n >= 2):
            count += float(np.prod(n - 1))
    return count


def estimate_solid(spec, available: float | None = None) -> dict:
    """The particle count, peak memory and stage times of a validated 3D scene (a box, an
    extrusion or a revolution: :class:`dem_static.scene.parse_solid.SolidSpec`), before
    meshing. Counts: a box by its seeding (:func:`_box_count`); an extrusion the 2D section's
    estimate (:func:`estimate_scene`) times its layers; a revolution (one cell thick) the
    section's. Memory :func:`estimate_memory` (mode ``"3d"``) of the backend ``auto`` would
    run (the cheaper predicted that fits, as :func:`estimate_scene`), or AMG. Times: meshing
    (:data:`MESH_3D_SECONDS`, :data:`LLOYD_3D_SECONDS`), assembly and the predicted solve
    (:func:`dem_static.costs.predict`, dim 3, w the particles across the thinnest direction).

    Returns
    -------
    dict
        ``particles``, ``section`` (the 2D section's estimate, or None for a box), ``memory``,
        ``backend``, ``seconds`` {stage: s}, ``total_seconds``, ``w``, ``spacing`` (the
        finest h).
    """
    import math

    from .costs import predict
    section = None
    lloyd_work = 0.0
    if spec.kind == "box":
        s = spec.params["seeding"]
        N = _box_count(spec.params["lo"], spec.params["hi"], s)
        w_box = min(float(v) / s["h"] for v in (spec.params["hi"] - spec.params["lo"]))
        w = max(1.0, min(w_box, N ** (1.0 / 3.0)))
        mesh = MESH_3D_SECONDS * N
        if s["type"] == "random":
            lloyd_work = N * s["lloyd"]
        h = float(s["h"])
    else:
        section = estimate_scene(spec.base, available)
        n2 = section["particles"]
        layers = spec.params.get("layers", 1) if spec.kind == "extrude" else 1
        N = n2 * layers
        w2 = section["features"]["w"]
        w = max(1.0, min(float(layers), w2)) if spec.kind == "extrude" else 1.3
        mesh = section["seconds"]["mesh"] + MESH_3D_SECONDS * N
        h = min(section["spacing"].values()) if section["spacing"] else float("nan")
    cost = predict(dict(dim=3, N=N, w=w))
    solver = spec.solver.get("type", "auto") if spec.solver else "auto"
    backend = solver if solver in ("direct", "pardiso") else "amg"
    n_int = int(min(N, 1e18))
    if solver == "auto" and cost["direct"] <= cost["amg"] and N < 1e18:
        have = available_memory() if available is None else float(available)
        if not have > 0 or estimate_memory(n_int, "3d", "direct") <= 0.9 * have:
            backend = "direct"
    mem = estimate_memory(n_int, "3d", backend) if N < 1e18 else float("inf")
    seconds = dict(mesh=mesh + LLOYD_3D_SECONDS * lloyd_work,
                   assemble=ASSEMBLY_3D_SECONDS * N,
                   solve=cost[backend] if math.isfinite(cost[backend]) else float("inf"))
    return dict(particles=N, section=section, memory=mem, backend=backend, solver=solver,
                seconds=seconds, total_seconds=float(sum(seconds.values())), w=w, spacing=h)


def check_solid(spec, available: float | None = None, max_seconds: float | None = None,
                fraction: float = 0.9) -> dict:
    """:func:`estimate_solid`, then refuse (:class:`~dem_static.errors.ResourceError`, one
    line naming the key, the estimate and the way out) a 3D scene that would not fit: the
    2D section of an extrusion or a revolution first (:func:`check_scene`: its particles,
    memory, one-particle regions), then the 3D model: a box of fewer than
    :data:`MIN_PARTICLES` particles, more than :data:`MAX_PARTICLES`, more memory than
    ``fraction`` of the available, or an estimated time over ``max_seconds``. Returns the
    estimate."""
    if spec.kind != "box":
        check_scene(spec.base, available, max_seconds, fraction)
    est = estimate_solid(spec, available)
    N = est["particles"]
    if spec.kind == "box":
        key = "box.seeding.h"
        s = spec.params["seeding"]
        w = spec.params["hi"] - spec.params["lo"]
        if N < MIN_PARTICLES - 0.5:
            raise ResourceError(
                f"{key} = {s['h']:g}: gives about {_fmt_count(N)} particle(s) in a box of "
                f"{w[0]:.6g} x {w[1]:.6g} x {w[2]:.6g}: a one-particle model; use h <= "
                f"{float(min(w)) / 3:.6g}")
    else:
        key = "extrude.layers" if spec.kind == "extrude" else "the section's spacing"
    way_out = (f"use a coarser spacing (finest h = {est['spacing']:.3g})"
               + (" or fewer extrude.layers" if spec.kind == "extrude" else "")
               + "; or the plane-strain / axisymmetric model if the scene allows")
    if N > MAX_PARTICLES:
        raise ResourceError(f"particles: about {_fmt_count(N)} polyhedra estimated ({key}), "
                            f"more than the {MAX_PARTICLES:.0e} one machine can hold: "
                            f"{way_out}")
    have = available_memory() if available is None else float(available)
    if est["memory"] > fraction * have > 0:
        raise ResourceError(
            f"memory: about {_fmt_count(N)} polyhedra (3d, {est['solver']} solver) need about "
            f"{_fmt_bytes(est['memory'])}, this machine has {_fmt_bytes(have)} available "
            f"({key}): {way_out}")
    limit_s = limit_from_env("max_seconds", MAX_SECONDS) if max_seconds is None else max_seconds
    if est["total_seconds"] > limit_s:
        stage = max(est["seconds"], key=est["seconds"].get)
        lloyd = (spec.kind == "box" and spec.params["seeding"]["type"] == "random"
                 and spec.params["seeding"]["lloyd"] > 0 and stage == "mesh")
        raise ResourceError(
            f"time: about {_fmt_count(N)} polyhedra would take about "
            f"{est['total_seconds']:.3g} s (mostly {stage}"
            + (f", box.seeding.lloyd = {spec.params['seeding']['lloyd']}" if lloyd else "")
            + f"), over the limit of {limit_s:.0f} s (DEM_STATIC_MAX_SECONDS): {way_out}"
            + ("; or fewer Lloyd iterations" if lloyd else ""))
    return est

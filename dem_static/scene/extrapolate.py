"""Error estimate of section resultants by extrapolation from coarser companion meshes.

A section resultant R (N, Q or M of :func:`dem_static.post.section_resultants`) converges
like R_h = R + C h^p. The scene is solved again on two companion meshes whose spacings are
all ``r`` = 2 and 4 times coarser (:func:`coarsened`: every seeding's size field scaled, the
layers of layered seedings divided, lattices coarsened), and the error of the fine value is

(X1)  eta_R = max(|R_h - R_2h|, |R_2h - R_4h| / 2^p) / (2^p - 1),   p = 2 (:data:`ORDER`).

The first term is Richardson's estimate from the pair (h, 2h); the second is the same
estimate for the error at 2h, from the pair (2h, 4h), carried to h by the factor 2^-p.
Taking the larger guards against a pair that agrees by chance: on random cells the resultant
error is partly mesh noise, and two meshes whose errors happen to coincide would report
nothing (measured: 19 % of the rows below effectivity 0.5 with the first term alone, 8 %
with both). If the coarsest mesh cannot be solved (too few cells for the constraints, a
section it does not cut), the first term alone is used; if the 2h mesh cannot be solved
there is no estimate. The order 2 is what the regular meshes show (the lattice Lamé scene's
axial M on 200, 800 and 3 200 particles: effectivity 1.09, 1.02, 1.00 with it, 3.0 with
p = 1) and what the Girkmann moment shows on coarse meshes; effectivities over all cases
(estimate / true error, Girkmann, Lamé, cantilever, 3-4 resolutions, 2 meshes each) are in
verification/results/effectivity.md (``python3 -m verification.section_effectivity``).

A statically determinate resultant (the loads on one side of the cut fix it) comes out exact
on every mesh: all values agree and the estimate is round-off, as is the true error.

Cost: two more meshes and solves at about 1/4 and 1/16 of the particles. The fine solution,
carried to each companion's seeds (:func:`transferred`), is the companions' initial guess
(``x0`` of :func:`dem_static.solvers.solve`): with AMG, CG starts from it and stops at the
same residual as from zero, in fewer iterations (verification/bench_companions.py). From
5e4 fine particles each companion is solved in a forked child process while the run
post-processes, recovers and writes its VTK files (``Companions`` in
:mod:`dem_static.scene.run`, :mod:`dem_static.scene.background`). A looser CG tolerance
for the companions was measured and not adopted (verification/companion_tolerance.py).
"""

from __future__ import annotations

import copy
import dataclasses
import numpy as np
from meshing import Conforming, Lattice, Layered, RandomSeeding, SizeField
from meshing.sizefield import as_size_field

from ..errors import SceneError

FACTOR = 2.0          # companion spacing / spacing (the second companion: FACTOR^2)
ORDER = 2.0           # p of (X1)
QUANTITIES = ("N", "Q", "M")
SECTION_ERRORS = ("extrapolation", "none")    # scene key section_error, default first


def scaled(field, factor):
    """The size field ``factor`` times ``field`` everywhere, as the same kind of field:
    h_far, every refinement's spacing and rate (the slope of h) scaled; an adapted field's
    targets and slope too."""
    from .adapt import AdaptedSize

    if isinstance(field, AdaptedSize):
        return dataclasses.replace(field, h_far=factor * field.h_far,
                                   base=scaled(field.base, factor),
                                   values=factor * field.values, rate=factor * field.rate)
    f = as_size_field(field)
    if type(f) is not SizeField or not all(dataclasses.is_dataclass(r)
                                           for r in f.refinements):
        raise SceneError(f"section estimate: a size field of type {type(f).__name__} "
                         f"cannot be coarsened")
    return SizeField(factor * f.h_far, tuple(dataclasses.replace(r, h=factor * r.h,
                                                                 rate=factor * r.rate)
                                             for r in f.refinements))


def coarsened(spec, factor=FACTOR):
    """A copy of the validated scene ``spec`` with every spacing ``factor`` times coarser:
    size fields scaled, layered seedings with ``round(layers / factor)`` layers (at least 1),
    lattices of ``factor`` times the spacing."""
    scene = copy.copy(spec.scene)
    regions = []
    for region in spec.scene.regions:
        s = region.seeding
        old = s.size(spec.size)
        if isinstance(s, Lattice):
            new = dataclasses.replace(s, h=(s.h if s.h is not None else old.h_min) * factor)
        elif isinstance(s, Layered):
            new = dataclasses.replace(s, h=scaled(old, factor),
                                      layers=max(1, int(round(s.layers / factor))))
        elif isinstance(s, (RandomSeeding, Conforming)):
            new = dataclasses.replace(s, h=scaled(old, factor))
        else:
            raise SceneError(f"section estimate: region {region.name!r}: seeding "
                             f"{type(s).__name__} cannot be coarsened")
        regions.append(dataclasses.replace(region, seeding=new))
    scene.regions = regions
    size = None if spec.size is None else scaled(spec.size, factor)
    return dataclasses.replace(spec, scene=scene, size=size)


def seed_tree(model):
    """The KD-tree of the model's seeds (for :func:`transferred`; built once for both
    companions)."""
    from scipy.spatial import cKDTree
    return cKDTree(model.x, balanced_tree=False)       # 3 times faster to build


def transferred(model, solution, to, tree=None) -> np.ndarray:
    """The DOF vector (3M,) on the model ``to`` of the solution of ``model`` (2D): at each of
    ``to``'s seeds the rigid motion u_i + theta_i k x (x - x_i) of the nearest seed i of
    ``model`` and its rotation theta_i. ``tree``: :func:`seed_tree` of ``model``, if at
    hand."""
    _, near = (seed_tree(model) if tree is None else tree).query(to.x)
    arm = to.x - model.x[near]
    theta = solution.theta[near]
    u = solution.u[near] + theta[:, None] * np.column_stack([-arm[:, 1], arm[:, 0]])
    return np.column_stack([u, theta]).ravel()


def extrapolation_estimates(fine: dict, coarse: dict, coarser: dict | None = None,
                            factor=FACTOR, order=ORDER) -> dict:
    """(X1) for every section of ``fine`` (the summary's ``sections``: {name: {N, Q, M}}),
    from the companions' sections ``coarse`` (factor) and ``coarser`` (factor^2, or None):
    {name: {"N", "Q", "M", "coarse": {N, Q, M}, "coarser": {N, Q, M} or None}}."""
    g = factor ** order
    out = {}
    for name, sec in fine.items():
        c = coarse.get(name)
        if c is None:
            continue
        cc = (coarser or {}).get(name)
        out[name] = {q: max(abs(sec[q] - c[q]),
                            abs(c[q] - cc[q]) / g if cc is not None else 0.0) / (g - 1.0)
                     for q in QUANTITIES}
        out[name]["coarse"] = {q: c[q] for q in QUANTITIES}
        out[name]["coarser"] = None if cc is None else {q: cc[q] for q in QUANTITIES}
    return out


def combine_companions(levels) -> tuple[list, str | None]:
    """``(runs, failure)`` of :func:`dem_static.scene.run.solve_companions` from the results
    ``levels`` of the two companions: ``(ok, section results or message, particles)`` each."""
    (ok, value, particles), second = levels
    if not ok:
        return [], value
    runs = [(value, particles)]
    if second[0]:
        runs.append(second[1:])
    return runs, None


def put_estimates(sections, runs, failure, particles) -> None:
    """The extrapolation estimate (X1) of every section into ``sections[name]["estimate"]``
    from the companions' ``runs`` (:func:`dem_static.scene.run.solve_companions`)."""
    if failure is not None:
        for sec in sections.values():
            sec["estimate"] = dict(method="extrapolation", failed=failure)
        return
    est = extrapolation_estimates(sections, runs[0][0], runs[1][0] if len(runs) > 1 else None,
                                  factor=FACTOR)
    for name, e in est.items():
        e.update(method="extrapolation", order=ORDER, factor=FACTOR, particles=particles,
                 companion_particles=[n for _, n in runs])
        if "per_length" in sections[name]:
            r = sections[name]["per_length"]["r"]
            e["per_length"] = {q: e[q] / r for q in QUANTITIES}
        sections[name]["estimate"] = e

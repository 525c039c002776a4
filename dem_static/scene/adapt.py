"""Adaptive refinement to a target error: ``dem-static run SCENE --target-error PCT``.

Each step solves the scene, takes the ZZ estimate of :mod:`dem_static.recovery` (eta as a
percentage of the recovered stress energy norm) and, while it is above the target, refines
the seedings' size fields where the indicator is large, then re-meshes and re-solves:

(A1) Equidistribution: the target energy per unit volume is (tau ||sigma*||_E)^2 / V_total;
     particle i's error density e_i = eta_i^2 / V_i, smoothed over its same-region 1-ring
     (the indicator of one cell is noisy), gives the ratio rho_i = sqrt(e_i / e_target).
(A2) New spacing at particle i: h_i' = h_i rho_i^(-1/p) where rho_i > 1 (never coarser),
     at most 4x finer per step; h_i the spacing the seeding asked for at x_i; p the observed
     order of eta against the spacing (N^(-1/2)): 1 at the first step (the error of cell
     averages, measured ~1-1.2 on Lamé), then fitted to the last two steps, in [0.5, 2].
(A3) The targets are made Lipschitz with slope ``rate`` along the links (a graded field
     the Lloyd iterations can follow), and the new size field is min(scene's field, h_bg)
     with h_bg(x) = min over the 6 nearest old particles k of h_k' + rate |x - x_k| (the
     targets already hold the earlier steps' refinements: h_k' <= the old field at x_k).
(A4) Seedings: random (Lloyd) seedings take the new field; lattices (one spacing) take the
     smallest target of their region (at most 2x finer per step); layered seedings take the
     field for their column spacing and their layers grow by the ratio of the smallest
     spacings (at most 2x per step).

It stops when the estimate is at or below the target, or after ``max_steps`` solves (6) with
a message saying so.

(A5) ``on="sections"``: the measure is the largest relative section estimate instead
     (:func:`section_percent`: the extrapolation estimates of dem_static/scene/extrapolate.py,
     N and Q against max(|N|, |Q|), M against |M|); the refinement is (A1)-(A4) with the
     energy target scaled by the ratio still needed, tau' = eta% * target / measure (at
     least a factor 2 finer in the target per step). Each section of the last step also gets ``change`` = {N, Q, M}: the
change of its resultant over the last refinement (a refinement estimate of its error, free
here).

(A6) ``on="stress"``: the measure is the estimated largest error of the reported particle
     stress in % of the largest stress magnitude in the body, 100 max_i e_i / peak with
     (E3) of :mod:`dem_static.recovery`: e_i = max_c |sigma_i - sigma**(x_i)| (the reported
     stress against the 2-ring quadratic recovered field at the seed), peak = max_i,c
     |sigma_i,c|. The refinement aims at tau = STRESS_AIM x target x peak: the cell error is first order,
     e ~ c h |grad sigma| (docs/stresses.md), so h' = h tau / max over the 1-ring of e where
     that exceeds tau, and everywhere h' <= tau / (c |grad sigma**|) with c the largest
     e_i / (h_i |grad sigma**_i|) of the particles above tau (h_i = sqrt(A_i)): a size field
     that follows the recovered gradient, doubling only where the gradient has halved; then
     (A3)-(A4) with the gentler slope STRESS_RATE (the worst cell's error grows on steeper
     gradings).
(A7) Every adaptive run ends with :func:`closing_line` (summary ``adapt.closing``,
     ``adapt.time``): the estimate reached, the particles, the steps and the time.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import time
from dataclasses import dataclass

import numpy as np

from meshing import Lattice, Layered, RandomSeeding, SizeField
from meshing.sizefield import as_size_field

from ..errors import SceneError

MAX_STEPS = 6
ON = ("energy", "sections", "stress")    # the measures of --target-on
WHAT = {"energy": "estimate", "sections": "section estimate", "stress": "stress estimate"}
RATE = 0.3            # slope of the adapted size field (A3)
MAX_FACTOR = 4.0      # at most this much finer per step (A2)
STRESS_AIM = 0.5      # (A6) aims at this fraction of the target
STRESS_RATE = 0.1     # (A6) the slope of (A3): gentler, the cell error grows on steep gradings


@dataclass(frozen=True, eq=False)
class AdaptedSize(SizeField):
    """min(base(x), min_k (h_k + rate |x - x_k|)) over the nearest old particles (A3)."""

    base: SizeField | None = None
    points: np.ndarray | None = None
    values: np.ndarray | None = None
    rate: float = RATE

    def __post_init__(self):
        from scipy.spatial import cKDTree

        super().__post_init__()
        object.__setattr__(self, "_tree", cKDTree(self.points))

    def __call__(self, x):
        x = np.atleast_2d(np.asarray(x, float))
        h = self.base(x)
        k = min(6, len(self.points))
        d, idx = self._tree.query(x, k=k)
        d, idx = d.reshape(len(x), k), idx.reshape(len(x), k)
        return np.minimum(h, np.min(self.values[idx] + self.rate * d, axis=1))

    @property
    def h_min(self) -> float:
        return float(min(self.base.h_min, self.values.min()))

    @property
    def lipschitz(self) -> float:
        return float(max(self.base.lipschitz, self.rate))


def targets(problem, rec, target_pct, p):
    """Per particle the factor h'/h (<= 1) of (A1)-(A2)."""
    m = problem.model
    V = m.weight_area
    tau = target_pct / 100.0
    e_target = tau ** 2 * rec.energy.sum() / V.sum()
    same = m.region[m.link_i] == m.region[m.link_j]
    i, j = m.link_i[same], m.link_j[same]
    N = m.n_particles
    num = rec.indicator + np.bincount(i, rec.indicator[j], N) + np.bincount(j, rec.indicator[i], N)
    den = V + np.bincount(i, V[j], N) + np.bincount(j, V[i], N)
    rho = np.sqrt(num / den / max(e_target, 1e-300))
    return np.clip(np.where(rho > 1, rho ** (-1.0 / p), 1.0), 1.0 / MAX_FACTOR, 1.0)


def stress_percent(result) -> tuple:
    """(E3) of :mod:`dem_static.recovery` on a run: (the estimated largest error of the
    reported particle stress in % of the largest stress magnitude, the particle where, e (N,)
    in Pa, peak in Pa, the recovered field of the estimate) (A6)."""
    from ..recovery import pointwise_indicator

    raw = result.love_weber_stress
    e, peak, fine = pointwise_indicator(result.problem, result.solution, result.stress,
                                        result.stress if raw is None else raw)
    k = int(np.argmax(e))
    pct = 100.0 * float(e[k]) / peak if peak > 0 else 0.0
    return pct, k, e, peak, fine


def stress_targets(problem, rec, e, peak, target_pct):
    """Per particle the factor h'/h (<= 1) of (A6)."""
    from ..recovery import recovered_gradient

    m = problem.model
    tau = STRESS_AIM * target_pct / 100.0 * peak
    same = m.region[m.link_i] == m.region[m.link_j]
    i, j = m.link_i[same], m.link_j[same]
    ring = e.copy()                                    # the largest e over the 1-ring
    np.maximum.at(ring, i, e[j])
    np.maximum.at(ring, j, e[i])
    local = np.where(ring > tau, tau / np.maximum(ring, 1e-300), 1.0)
    g = recovered_gradient(rec)
    gh = g * m.cell_size
    ok = (gh > 0) & (e > tau)
    grad = np.ones(m.n_particles)
    if ok.any():     # the constant of e ~ c h |grad sigma| where the target is not met
        c = float(np.max(e[ok] / gh[ok]))
        grad = np.where(gh > 0, tau / np.maximum(c * gh, 1e-300), 1.0)
    return np.clip(np.minimum(local, grad), 1.0 / MAX_FACTOR, 1.0)


def lipschitz(m, values, rate, sweeps=200):
    """(A3): v_i <- min(v_i, v_j + rate D_ij) along the links until nothing changes."""
    v = values.copy()
    i, j, D = m.link_i, m.link_j, m.D
    for _ in range(sweeps):
        old = v.copy()
        np.minimum.at(v, i, v[j] + rate * D)
        np.minimum.at(v, j, v[i] + rate * D)
        if np.array_equal(v, old):
            break
    return v


def refine_spec(spec, problem, rec, target_pct, p, factor=None, rate=RATE):
    """A copy of ``spec`` with the seedings refined by (A1)-(A4) (``factor``: the per
    particle h'/h of (A6) instead of (A1)-(A2); ``rate``: the slope of (A3))."""
    m = problem.model
    if factor is None:
        factor = targets(problem, rec, target_pct, p)
    scene = copy.copy(spec.scene)
    regions = []
    for k, region in enumerate(spec.scene.regions):
        s = region.seeding
        sel = m.region == m.region_names.index(region.name)
        old = s.size(spec.size)
        h_old = old(m.x[sel])
        h_new = lipschitz_region(m, sel, h_old * factor[sel], rate)
        fmin = float(np.min(h_new / h_old))
        if isinstance(s, Lattice):
            h0 = s.h if s.h is not None else old.h_min
            new = dataclasses.replace(s, h=h0 * max(fmin, 0.5)) if fmin < 1 else s
        elif isinstance(s, (RandomSeeding, Layered)):
            root = old.base if isinstance(old, AdaptedSize) else as_size_field(old)
            field = AdaptedSize(old.h_far, (), base=root, points=m.x[sel], values=h_new,
                                rate=rate)
            new = dataclasses.replace(s, h=field)
            if isinstance(s, Layered) and fmin < 1:
                new = dataclasses.replace(new, layers=int(math.ceil(s.layers / max(fmin, 0.5))))
        else:
            raise SceneError(f"--target-error: region {region.name!r}: seeding "
                             f"{type(s).__name__} cannot be refined")
        regions.append(dataclasses.replace(region, seeding=new))
    scene.regions = regions
    return dataclasses.replace(spec, scene=scene)


def lipschitz_region(m, sel, values, rate=RATE):
    full = np.full(m.n_particles, np.inf)
    full[sel] = values
    return lipschitz(m, full, rate)[sel]


def observed_order(steps):
    """p of (A2) from the last two steps (1 before that)."""
    if len(steps) < 2:
        return 1.0
    (n1, e1), (n2, e2) = [(s["particles"], s["percent"]) for s in steps[-2:]]
    if n2 <= n1 or e1 <= 0 or e2 <= 0:
        return 1.0
    return float(np.clip(-2.0 * math.log(e2 / e1) / math.log(n2 / n1), 0.5, 2.0))


def section_percent(sections) -> tuple:
    """(largest relative section estimate in %, "name Q") over the sections' extrapolation
    estimates (A5); (nan, "") when none has one."""
    worst, where = -1.0, ""
    for name, sec in sections.items():
        e = sec.get("estimate")
        if not e or "failed" in e:
            continue
        F = max(abs(sec["N"]), abs(sec["Q"]))
        for q, ref in (("N", F), ("Q", F), ("M", abs(sec["M"]))):
            if ref > 0 and 100.0 * e[q] / ref > worst:
                worst, where = 100.0 * e[q] / ref, f"{name} {q}"
    return (worst, where) if worst >= 0 else (math.nan, "")


def run_adaptive(spec, target_pct, write, t_start, run_spec, stages_class, progress=None,
                 on_step=None, max_steps=MAX_STEPS, on="energy"):
    """Solve, estimate, refine until the estimate is <= ``target_pct`` % (module doc).

    ``on`` is the measure (:data:`ON`: A1-A4, A5 or A6). ``on_step(dict)`` receives every
    step: {"step", "particles", "percent", "order", "time", "on"} (and "worst" for sections
    and stress). Returns the last :class:`SceneResult`, its summary with ``adapt`` =
    {"target", "on", "steps", "converged", "message", "time", "closing"} (A7); the outputs
    are those of the last step. ``run_spec`` and
    ``stages_class`` are :func:`dem_static.scene.run.run_spec` and its ``Stages`` (passed in:
    the runner imports this module)."""
    from .results import write_outputs

    Stages = stages_class
    if not (np.isfinite(target_pct) and target_pct > 0):
        raise SceneError(f"--target-error = {target_pct!r}: must be a percentage > 0")
    if on not in ON:
        raise SceneError(f"--target-on = {on!r}: choose energy, sections or stress")
    if on == "sections" and (not spec.sections or spec.section_error == "none"):
        raise SceneError("--target-on sections: the scene has no section with an error "
                         "estimate (add [[sections]]; section_error must not be \"none\")")
    from ..errors import ResourceError
    from ..limits import check_scene
    steps = []
    current = spec
    result = previous = best = None
    stopped = None                   # the refusal of the next step's estimate, if any
    for k in range(1, max_steps + 1):
        stages = Stages(progress)
        try:
            if k > 1:                # the refined mesh must fit before it is meshed
                check_scene(current)
            result = run_spec(current, stages, False, time.perf_counter())
        except ResourceError as error:
            if best is None:
                raise
            stopped = str(error)
            break
        err = result.summary["error"]
        measure, where = err["percent"], None
        if on == "sections":
            measure, where = section_percent(result.summary["sections"])
            if not np.isfinite(measure):
                raise SceneError("--target-on sections: no section estimate is available "
                                 "(the companion mesh failed)")
        elif on == "stress":
            measure, worst, e, peak, fine = stress_percent(result)
            where = "particle %d at (%s)" % (worst, ", ".join(
                f"{v:.4g}" for v in result.seeds[worst]))
        p = observed_order(steps + [dict(particles=result.summary["particles"],
                                         percent=measure)])
        step = dict(step=k, particles=result.summary["particles"], percent=measure,
                    order=p, time=result.summary["times"]["total"], on=on)
        if where:
            step["worst"] = where
        steps.append(step)
        if on_step:
            on_step(step)
        if best is None or measure <= best[1]["percent"]:
            if best is not None:
                previous = best[0].summary["sections"]
            best = (result, step, current)
        if measure <= target_pct:
            break
        if k < max_steps:
            energy_target = target_pct if on == "energy" else \
                err["percent"] * min(0.5, target_pct / measure)
            factor = None if on != "stress" else stress_targets(
                result.problem, fine, e, peak, target_pct)
            current = refine_spec(current, result.problem, result.recovery, energy_target, p,
                                  factor, STRESS_RATE if on == "stress" else RATE)
        result = None                # the step is kept in best if it is the best so far
    result, kept, current = best
    if previous is not None:         # the change of every resultant over the last step
        for name, sec in result.summary["sections"].items():
            if name in previous:
                sec["change"] = {q: abs(sec[q] - previous[name][q]) for q in ("N", "Q", "M")}
    converged = kept["percent"] <= target_pct
    what = WHAT[on]
    if converged:
        message = (f"{what} {kept['percent']:.3g} % <= target {target_pct:g} % after "
                   f"{len(steps)} step(s)")
    elif stopped is not None:
        message = (f"target {target_pct:g} % not reached: the next refinement does not fit "
                   f"({stopped}); kept step {kept['step']} of {len(steps)}, {what} "
                   f"{kept['percent']:.3g} % with {kept['particles']} particles")
    else:
        message = (f"target {target_pct:g} % not reached after {len(steps)} steps (the cap): "
                   f"kept step {kept['step']}, {what} {kept['percent']:.3g} % with "
                   f"{kept['particles']} particles")
    result.summary["adapt"] = dict(target=target_pct, on=on, steps=steps,
                                   converged=converged, message=message, kept=kept["step"],
                                   stopped=stopped)
    if write:
        stages = Stages(progress)
        stages.run("write", write_outputs, result, current)
        result.summary["times"]["write"] = stages.times["write"]
    result.summary["times"].pop("total", None)
    result.summary["times"]["total"] = time.perf_counter() - t_start
    a = result.summary["adapt"]
    a["time"] = result.summary["times"]["total"]
    a["closing"] = closing_line(a, result.summary["particles"])
    return result


def closing_line(adapt, particles) -> str:
    """(A7) The last line of every adaptive run: the error (estimate) reached against the
    target, the particles, the steps and the time, e.g. ``adapt: stress estimate 0.28 % of
    the peak <= target 0.3 % with 7 830 particles in 4 steps, 3.1 s``."""
    on = adapt["on"]
    what = WHAT[on]
    tail = " of the peak" if on == "stress" else ""
    last = adapt["steps"][adapt.get("kept", len(adapt["steps"])) - 1]
    rel = "<=" if adapt["converged"] else ">"
    worst = f" ({last['worst']})" if on == "sections" and last.get("worst") else ""
    n = len(adapt["steps"])
    count = f"{particles:,}".replace(",", " ")
    return (f"adapt: {what}{worst} {last['percent']:.3g} %{tail} {rel} target "
            f"{adapt['target']:g} % with {count} particles in {n} step{'s' if n > 1 else ''}, "
            f"{adapt['time']:.3g} s" + ("" if adapt["converged"] else
                                        " (not reached: the next refinement does not fit)"
                                        if adapt.get("stopped") else
                                        " (not reached: the step cap)"))


def format_step(step) -> str:
    """The line ``dem-static run --target-error`` prints for a step."""
    on = step.get("on", "energy")
    what = {"energy": "error estimate",
            "sections": f"section error estimate ({step.get('worst', '')})",
            "stress": f"stress error estimate ({step.get('worst', '')})"}[on]
    return (f"adapt step {step['step']}: {step['particles']} particles, {what} "
            f"{step['percent']:.4g} %{' of the peak' if on == 'stress' else ''} "
            f"(order {step['order']:.2f}, {step['time']:.2f} s)")

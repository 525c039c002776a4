"""Running a scene: the stages (validate, mesh, model, loads, solve, post, write) with their
times and progress lines, from a file or dict to a :class:`~dem_static.scene.results.SceneResult`."""

from __future__ import annotations

import contextvars
import re
import sys
import threading
import time
from typing import Callable

import numpy as np

from meshing import GeometryError, tessellate

from ..errors import DemStaticError, ResourceError, SceneError, own_errors
from ..forces import contact_forces
from ..limits import check_scene
from ..model import build_model
from .. import recovery
from ..post import link_forces, particle_stress, section_resultants
from ..problem import Problem
from ..solvers import solve
from . import extrapolate
from .pages import with_small_pages
from .parse import validate_scene
from .reactions import constraint_reactions
from .results import SceneResult, check_answer_range, recovered_arrays, write_outputs
from .spec import SceneSpec, load_scene


class Stages:
    """Times of the named stages; with ``progress``, a line on stderr for every stage that
    takes longer than ``after`` seconds (printed when it passes that mark, then at its end;
    no "done" line for a stage that failed or was interrupted).

    Each stage runs in a worker thread while the main thread waits in short slices, so that
    Ctrl-C (SIGINT, delivered to the main thread) is honoured within a fraction of a second
    even inside a long numpy or C call (:func:`interruptible`); the abandoned worker is a
    daemon thread that dies with the process. An out-of-memory failure of a stage becomes
    a :class:`~dem_static.errors.ResourceError` naming the stage."""

    def __init__(self, progress: Callable[[str], None] | None = None, after: float = 1.0):
        self.times: dict[str, float] = {}
        self.progress, self.after = progress, after

    def run(self, name: str, func, *args, **kwargs):
        announced = threading.Event()

        def announce():
            announced.set()
            self.progress(f"{name} ...")

        timer = threading.Timer(self.after, announce) if self.progress else None
        if timer:
            timer.daemon = True
            timer.start()
        start = time.perf_counter()
        try:
            out = (func(*args, **kwargs) if name == "write"      # its finally removes temps
                   else interruptible(func, *args, **kwargs))
        except MemoryError as error:
            if isinstance(error, ResourceError):
                raise
            raise ResourceError(f"{name}: out of memory ({error or 'MemoryError'}); use a "
                                f"coarser spacing or solver = \"amg\"") from None
        finally:
            self.times[name] = time.perf_counter() - start
            if timer:
                timer.cancel()
        if timer and announced.is_set():
            self.progress(f"{name} done in {self.times[name]:.2f} s")
        return out


def interruptible(func, *args, **kwargs):
    """``func(*args, **kwargs)`` in a daemon worker thread, the calling (main) thread waiting
    in 0.1 s slices so that a KeyboardInterrupt reaches it at once; the worker's result or
    exception is passed on. Outside the main thread it is a plain call."""
    if threading.current_thread() is not threading.main_thread():
        return func(*args, **kwargs)
    box = {}

    def work():
        try:
            box["out"] = func(*args, **kwargs)
        except BaseException as error:          # handed to the caller below
            box["error"] = error

    context = contextvars.copy_context()        # numpy's errstate and the like
    worker = threading.Thread(target=context.run, args=(work,), daemon=True,
                              name="dem-static stage")
    worker.start()
    while worker.is_alive():
        worker.join(0.1)
    if "error" in box:
        raise box["error"].with_traceback(box["error"].__traceback__)
    return box["out"]

def stderr_progress(prefix="dem-static"):
    """A progress callback printing ``prefix: message`` lines on stderr."""
    def report(message):
        print(f"{prefix}: {message}", file=sys.stderr, flush=True)
    return report

@own_errors
@with_small_pages
def run_scene(scene, solver=None, vtk=None, npz=None, write=True, progress=None,
              tol=None, target_error=None, on_step=None, target_on="energy") -> SceneResult:
    """Validate, mesh, build, solve and post-process a scene; write its outputs.

    Parameters
    ----------
    scene : str, Path or dict
        A TOML file or the same content as a dict.
    solver : {"auto", "direct", "pardiso", "amg", "relax"}, optional
        Overrides ``[solver] type``.
    vtk, npz : str, optional
        Override ``[outputs]``.
    write : bool
        Write the outputs named by the scene (False: compute only).
    progress : callable(str), optional
        Receives progress lines for stages longer than a second.
    target_error : float, optional
        Refine and re-solve until the ZZ error estimate is at most this percentage
        (:mod:`dem_static.scene.adapt`); ``on_step(dict)`` receives each step.
        ``target_on="sections"``: until every section's extrapolation estimate is at most
        this percentage instead (adapt.py, A5); ``target_on="stress"``: until the
        estimated largest error of the reported particle stress is at most this
        percentage of the largest stress magnitude in the body (A6).

    Returns
    -------
    SceneResult
    """
    stages = Stages(progress)
    t_start = time.perf_counter()
    data, source = scene_data(scene)
    if tol is not None:
        from .parse_conditions import solver_tol
        tol = solver_tol(tol, "tol")
    if target_error is not None:             # a percentage; its range is checked in adapt.py
        if isinstance(target_error, (bool, str, bytes)) or not isinstance(
                target_error, (int, float, np.integer, np.floating)):
            from .validate import err
            raise err("target_error", target_error, "must be a number (a percentage > 0)")
        target_error = float(target_error)
    overrides = dict(solver=solver, vtk=vtk, npz=npz)
    spec = stages.run("validate", validate_scene, data, source, check_outputs=write,
                      overrides=overrides)
    if tol is not None:
        spec.solver["tol"] = tol
    if getattr(spec, "solid", False):        # 3D scenes (dem_static/scene/parse_solid.py)
        if target_error is not None:
            raise SceneError("target_error (adaptive refinement) is not available for 3D "
                             "scenes")
        from .parse_solid import run_solid
        result = run_solid(spec, stages, write)
        result.summary["times"]["total"] = time.perf_counter() - t_start
        return result
    if target_error is not None:
        from .adapt import run_adaptive
        return run_adaptive(spec, target_error, write, t_start, run_spec, Stages, progress,
                            on_step, on=target_on)
    return run_spec(spec, stages, write, t_start)

def scene_data(scene) -> tuple[dict, str]:
    """(scene dict, source name) of what :func:`run_scene` was given: a dict as is, a path
    (str or os.PathLike) read with :func:`~dem_static.scene.spec.load_scene`; anything else,
    and TOML text passed as a path, refused in one line."""
    import os
    if isinstance(scene, dict):
        return scene, "<dict>"
    if isinstance(scene, str) and not os.path.exists(scene) and (
            "\n" in scene or re.match(r"\s*(\[|[A-Za-z_][\w.-]*\s*=)", scene)):
        raise SceneError(f"scene: {scene[:40]!r}...: looks like TOML text, not a path; pass "
                         f"the scene as a dict (tomllib.loads(text)) or the path of a file")
    if not isinstance(scene, (str, os.PathLike)):
        raise SceneError(f"scene: got {type(scene).__name__} {scene!r:.40}; give the path of "
                         f"a TOML scene file or the scene as a dict")
    return load_scene(scene), str(scene)


def build_problem(scene, stages: Stages | None = None, overrides: dict | None = None,
                  check_outputs: bool = False):
    """Validate, mesh, build the model and apply the conditions: (problem, spec).

    ``scene`` is a TOML path, a dict or a :class:`SceneSpec`; ``stages`` records the times."""
    stages = Stages() if stages is None else stages
    if isinstance(scene, SceneSpec):
        spec = scene
    else:
        data, source = scene_data(scene)
        spec = stages.run("validate", validate_scene, data, source,
                          check_outputs=check_outputs, overrides=overrides)
    stages.run("estimate", check_scene, spec)   # refuse what cannot fit, before meshing
    try:
        tess = stages.run("mesh", tessellate, spec.scene, spec.size, chord_tol=spec.chord_tol)
    except GeometryError as error:
        raise SceneError(f"meshing: {error}") from None
    model = stages.run("model", build_model, tess, spec.region_material, spec.mode,
                       spec.thickness, spec.beta, spec.hoop, spec.volumetric)
    problem = Problem(model)
    stages.run("loads", apply_conditions, problem, spec)
    return problem, spec


def run_spec(spec: SceneSpec, stages: Stages, write: bool, t_start: float) -> SceneResult:
    """Mesh, build, solve and post-process a validated scene; write its outputs.

    With sections (and ``section_error = "extrapolation"``, the default) the scene is also
    solved on the companion meshes 2 and 4 times coarser for the sections' error estimates
    (:mod:`dem_static.scene.extrapolate`; stage ``companion``)."""
    problem, _ = build_problem(spec, stages)
    model = problem.model
    sol = stages.run("solve", solve_problem, problem, spec)
    stages.times["assemble"] = sol.info["assemble_time"]
    stages.times["solve"] -= sol.info["assemble_time"]
    sol.release()           # K and the solver setup: not needed by the post-processing
    companions = (Companions(spec, model, sol)
                  if spec.sections and spec.section_error == "extrapolation" else None)
    try:
        result = _finish_run(spec, stages, write, t_start, problem, sol, companions)
    finally:
        if companions is not None:
            companions.cancel()
    return result


def _finish_run(spec, stages, write, t_start, problem, sol, companions) -> SceneResult:
    """The stages after the solve of :func:`run_spec` (``companions``: the
    :class:`Companions` of the run, or None)."""
    model = problem.model

    def post():
        forces = contact_forces(problem, sol.vector)
        sigma = particle_stress(problem, sol, forces)
        check_answer_range(sigma)
        return sigma, forces, section_results(problem, sol, spec, forces)
    sigma, forces, sections = stages.run("post", post)
    eps_v = forces.eps_v
    rec, surface, readable, stress = stages.run("recover", recover_stresses, problem, sol,
                                                sigma, spec, sections)
    comps = model.stress_components
    N = model.n_particles
    summary = dict(
        scene=spec.title, source=spec.source, mode=spec.mode, particles=N,
        links=model.n_links, free_faces=model.n_faces, dofs=3 * N,
        regions={name: int(np.sum(model.region == k))
                 for k, name in enumerate(model.region_names)},
        particle_stress=spec.particle_stress,
        solver=spec.solver["type"], residual=sol.info.get("relative_residual"),
        iterations=sol.info.get("iterations"),
        max_displacement=float(np.hypot(*sol.u.T).max()),
        max_rotation=float(np.abs(sol.theta).max()),
        sections=sections, outputs={}, times={}, **readable)
    if sol.info.get("fallback"):          # auto's first backend failed: the other one ran
        summary["solver_fallback"] = dict(sol.info["fallback"], to=sol.info["solver"])
    reactions = constraint_reactions(problem, sol, forces)
    if reactions:
        summary["constraints"] = reactions
    if spec.outputs.get("probes") is not None:
        summary["probes"] = probe_records(problem, sol, rec, spec.outputs["probes"], comps)
    result = SceneResult(
        seeds=model.x, region=model.region, region_names=tuple(model.region_names),
        u=sol.u, theta=sol.theta, stress=stress, love_weber_stress=sigma,
        stress_components=comps, volume=model.V,
        area=model.A, eps_v=eps_v, cell_offsets=model.cell_offsets,
        cell_vertices=model.cell_vertices, summary=summary, problem=problem, solution=sol,
        spec=spec, recovery=rec, forces=forces, **recovered_arrays(model, rec, surface))
    finish = None
    if companions is not None and sections:
        def finish():          # the estimates into sections (the summary's), then the rest
            summary["companions"] = stages.run("companion", companions.finish, sections)
    if write:                  # the VTK files while the companions run, then the .npz
        stages.run("write", write_outputs, result, spec, before_summary=finish)
        stages.times["write"] -= stages.times.get("companion", 0.0)
    elif finish is not None:
        finish()
    summary["times"] = {k: stages.times[k] for k in ("validate", "mesh", "model", "loads",
                                                     "assemble", "solve", "post", "recover",
                                                     "companion", "write")
                        if k in stages.times}
    summary["times"]["total"] = time.perf_counter() - t_start
    return result


def probe_records(problem, sol, rec, pts, comps) -> list:
    """Per probe point: the region, the particle whose cell holds it, its displacement (the
    cell's rigid motion, :func:`~dem_static.recovery.rigid_motion`), rotation and recovered
    stress (:meth:`~dem_static.recovery.Recovery.evaluate`)."""
    m = problem.model
    try:
        cells = recovery.locate_points(m, pts, "outputs.probes")
    except recovery.OutsideError:
        bad = int(np.flatnonzero(recovery.locate(m, pts) < 0)[0])
        raise SceneError(f"outputs.probes[{bad}] = [{pts[bad][0]:.6g}, {pts[bad][1]:.6g}]: "
                         f"outside the body's cells (between a curve and its chords?); move "
                         f"it inside") from None
    u, theta = recovery.rigid_motion(m.x, sol.u, sol.theta, cells, pts)
    stress = rec.evaluate(cells, pts)
    return [dict(point=[float(v) for v in p], region=m.region_names[int(m.region[c])],
                 particle=int(c), u=[float(v) for v in uk], theta=float(tk),
                 stress={name: float(v) for name, v in zip(comps, sk)})
            for p, c, uk, tk, sk in zip(pts, cells, u, theta, stress)]


def solve_problem(problem, spec, x0=None):
    """The solve with the scene's solver settings (``x0``: an initial guess, for AMG)."""
    return solve(problem, solver=spec.solver["type"], tol=spec.solver["tol"],
                 maxiter=spec.solver["maxiter"],
                 near_mechanism=spec.solver.get("near_mechanism", "refuse"), x0=x0)


def recover_stresses(problem, sol, sigma, spec, sections):
    """The recovered field, its surface values, the summary entries (recovered extremes,
    error estimate per region and per section) of :mod:`dem_static.recovery`, and the
    reported particle stress (``spec.particle_stress``: the 2-ring recovered field at the
    seeds, :func:`~dem_static.recovery.seed_stress`, or the Love-Weber ``sigma`` itself)."""
    rec = recovery.recover(problem, sol, sigma)
    surface = recovery.surface_stress(problem, rec)
    readable = recovery.summary_block(problem, rec, surface)
    est = recovery.section_estimates(problem, rec, spec.sections, sections)
    for name, e in est.items():
        sections[name]["recovered_difference"] = e
    stress = (recovery.seed_stress(problem, sol, sigma) if spec.particle_stress == "recovered"
              else sigma)
    return rec, surface, readable, stress


# From this many fine particles each companion is solved in a forked child process while
# the fine run post-processes, recovers and writes its VTK files (:class:`Companions`):
# below it the companions take a second or less and the run has little to overlap them with.
CONCURRENT_MIN = 50_000


def solve_companion(spec, level: int, fine=None, tree=None) -> tuple:
    """The companion mesh ``level`` (spacings x FACTOR^level) of the scene ``spec`` solved:
    ``(True, section results, particles)``, or ``(False, message, None)`` where it cannot be
    (e.g. a section the coarse mesh does not cut). ``fine``: (model, solution) of the scene,
    whose solution carried to the companion (:func:`~dem_static.scene.extrapolate.
    transferred`, with ``tree`` the KD-tree of the fine seeds when at hand) is its solver's
    initial guess."""
    import warnings

    coarse = extrapolate.coarsened(spec, extrapolate.FACTOR ** level)
    try:
        with warnings.catch_warnings():      # the companions' meshes are not the user's
            warnings.simplefilter("ignore")
            problem, _ = build_problem(coarse)
            guess = (None if fine is None or fine[0].dim != 2 else
                     extrapolate.transferred(*fine, problem.model, tree=tree))
            sol = solve_problem(problem, coarse, guess)
            return True, section_results(problem, sol, coarse), problem.model.n_particles
    except DemStaticError as error:
        return False, f"companion mesh: {error}", None


def solve_companions(spec, fine=None) -> tuple[list, str | None]:
    """Both companions (:func:`solve_companion`, levels 1 and 2, one after the other):
    ``(runs, failure)``, ``runs`` the (section results, particles) of each companion solved,
    ``failure`` the message of a 2h companion that could not be solved (else None; a 4h one
    that cannot is left out)."""
    tree = None if fine is None else extrapolate.seed_tree(fine[0])
    first = solve_companion(spec, 1, fine, tree)
    if not first[0]:                        # no estimate: the 4h mesh is not needed
        return [], first[1]
    return extrapolate.combine_companions([first, solve_companion(spec, 2, fine, tree)])


def companion_estimates(spec, sections, particles, fine=None):
    """Solve the companion meshes and put the extrapolation estimate (X1) of every section
    into ``sections[name]["estimate"]`` (:func:`solve_companions`,
    :func:`~dem_static.scene.extrapolate.put_estimates`);
    ``particles``: those of the fine run (reported with the estimate)."""
    extrapolate.put_estimates(sections, *solve_companions(spec, fine), particles)


class Companions:
    """The companion solves of a run, started right after its fine solve: each companion in
    a forked child process (:class:`~dem_static.scene.background.Forked`), the two working
    on the cores while the run post-processes, recovers and writes its VTK files, when the
    fine run is large enough (:data:`CONCURRENT_MIN` particles), its solver is ``amg`` or
    ``direct`` and the machine has two cores; else in the run's own process, one after the
    other, when :meth:`finish` is called. Either way the same computations, the same
    estimates (the forks and pipes cost about 0.05 s)."""

    def __init__(self, spec, model, sol):
        from . import background
        self.spec, self.fine, self.particles = spec, (model, sol), model.n_particles
        self.forked = []
        if (model.n_particles >= CONCURRENT_MIN and background.available()
                and sol.info.get("solver") in ("amg", "direct")):
            tree = extrapolate.seed_tree(model)
            for level in (1, 2):
                self.forked.append(background.Forked(solve_companion, spec, level,
                                                     self.fine, tree))

    def finish(self, sections) -> dict:
        """Wait for (or compute) the companions and put the estimates into ``sections``;
        returns the summary's ``companions``: ``concurrent`` (forked), and the companions'
        ``wall`` and ``cpu`` seconds (from the forks to the last result and the children's
        CPU, when forked)."""
        if self.forked:
            levels = [job.result() for job in self.forked]
            info = dict(concurrent=True, wall=max(job.wall for job in self.forked),
                        cpu=sum(job.cpu for job in self.forked))
            runs, failure = extrapolate.combine_companions(levels)
        else:
            t0, c0 = time.perf_counter(), time.process_time()
            runs, failure = solve_companions(self.spec, self.fine)
            info = dict(concurrent=False, wall=time.perf_counter() - t0,
                        cpu=time.process_time() - c0)
        extrapolate.put_estimates(sections, runs, failure, self.particles)
        return info

    def cancel(self) -> None:
        """Stop the children still running (the run failed or was interrupted)."""
        for job in self.forked:
            job.cancel()


def select(problem, sel) -> np.ndarray:
    m = problem.model
    cand = np.arange(m.n_particles)
    if "region" in sel:
        cand = np.flatnonzero(m.region == m.region_names.index(sel["region"]))
    if "tag" in sel:
        cand = np.unique(m.face_cell[problem.faces(sel["tag"])])
    if "near" in sel:
        d = np.hypot(*(m.x[cand] - sel["near"]).T)
        cand = cand[[int(np.argmin(d))]]
    return cand

def apply_conditions(problem, spec: SceneSpec) -> None:
    """Boundary conditions, loads and point constraints of the scene onto ``problem``."""
    for bc in spec.bcs:
        if bc["type"] == "prescribe":
            u0, G = bc["u"], bc["gradient"]
            if G is None:
                problem.prescribe(bc["tag"], u0)
            else:
                problem.prescribe(bc["tag"], lambda x, u0=u0, G=G: u0 + x @ G.T, gradient=G)
        elif bc["type"] == "roller":
            problem.roller(bc["tag"], bc["value"])
        elif bc["type"] == "traction":
            problem.traction(bc["tag"], bc["t"])
        elif bc["p"] != "balance":
            problem.pressure(bc["tag"], bc["p"])
    for b in spec.body_forces:
        problem.body_force(b["region"], b["b"], moment=b["moment"])
    for bc in spec.bcs:            # after the body forces they balance
        if bc["type"] == "pressure" and bc["p"] == "balance":
            problem.pressure(bc["tag"], problem.balancing_pressure(bc["tag"]))
    for k, c in enumerate(spec.constraints):
        p, source = select(problem, c["select"]), f"constraints[{k}]"
        if c["gradient"] is not None:
            G = c["gradient"]
            U = problem.model.x[p] @ G.T
            vals = dict(ux=U[:, 0], uy=U[:, 1], theta=0.5 * (G[1, 0] - G[0, 1]))
            for d in c["dofs"]:
                problem.fix(p, d, vals[d], source=source)
        else:
            for d, v in c["values"].items():
                problem.fix(p, d, v, source=source)
    for f in spec.point_forces:       # at the point, with the moment of its offset
        sel = f["select"]
        k = problem.point_load(sel["near"], f["F"], region=sel.get("region"))
        if f["torque"]:
            problem.point_force(k, (0.0, 0.0), f["torque"])

def section_results(problem, sol, spec, forces=None) -> dict:
    """The resultants of every section of the scene (per radian and per unit length in
    axisymmetric mode). A polyline section reports ``split_share``, the share of the loads
    (and, in axisymmetric mode, of the hoop forces) of the boundary faces and cells its line
    splits, included in N, Q, M (:func:`~dem_static.post.section_resultants`); where the
    cut does not separate the body (no part to move the share to) it reports
    ``whole_cells`` instead: the link sum, first-order off the straight line where it ends
    on a loaded or supported edge."""
    out = {}
    m = problem.model
    lf = link_forces(problem, sol, forces)
    for s in spec.sections:
        if "polyline" in s:
            res = section_resultants(problem, sol, s["polyline"], s["point"], normal=s["normal"],
                                     forces=lf)
        else:
            links = m.links_with_tag(s["interface"])
            side = m.region[m.link_i[links]] == m.region_names.index(s["side"])
            normal = s["normal"]
            if normal is None:        # mean direction from the chosen side into the other
                n = m.n[links] * np.where(side, 1.0, -1.0)[:, None]
                normal = n.sum(0) if len(links) else np.array([1.0, 0.0])
            res = section_resultants(problem, sol, links, s["point"], side=side, normal=normal,
                                     forces=lf)
        if len(res.links) == 0:
            raise SceneError(f"sections: {s['name']!r} crosses no link")
        item = dict(N=res.N, Q=res.Q, M=res.moment, force=res.force.tolist(),
                    normal=res.normal.tolist(), links=int(len(res.links)))
        if "polyline" in s and res.edge is not None:   # the split faces' and cells' share
            item["split_share"] = dict(force=res.edge.tolist(), moment=res.edge_moment)
        elif "polyline" in s:
            item["whole_cells"] = True    # the cut does not separate the body: no share
        if spec.mode == "axisymmetric":           # per radian -> per unit length at r(point)
            r = float(s["point"][0])
            if r > 0:
                item["per_length"] = dict(r=r, N=res.N / r, Q=res.Q / r, M=res.moment / r)
        out[s["name"]] = item
    return out

"""Results of a scene run: :class:`SceneResult`, the ``.npz`` file, the printed summary."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import SceneError
from ..export import atomic_write, atomic_write_many, vtk_writers


@dataclass(eq=False)


class SceneResult:
    """Result of :func:`run_scene`: the arrays written to the ``.npz`` file plus the summary.

    Particle arrays are in the tessellation's particle order. ``stress`` is (N, 3)
    [sxx, syy, sxy] in plane modes, (N, 4) [srr, szz, srz, stt] in axisymmetric mode (Pa);
    ``volume`` is V_i (m^3; per radian in axisymmetric mode); ``eps_v`` the volumetric strain.
    """

    seeds: np.ndarray
    region: np.ndarray
    region_names: tuple
    u: np.ndarray
    theta: np.ndarray
    stress: np.ndarray          # the reported particle stress (summary "particle_stress")
    stress_components: tuple
    volume: np.ndarray
    area: np.ndarray
    eps_v: np.ndarray
    cell_offsets: np.ndarray
    cell_vertices: np.ndarray
    summary: dict
    problem: Any = field(repr=False, default=None)
    solution: Any = field(repr=False, default=None)
    spec: Any = field(repr=False, default=None)
    # recovered field (dem_static.recovery): at the seeds (N, nc), the ZZ indicator eta_i^2
    # (N,), the surface stress at the free-face centroids (F, nc) with the faces' owner,
    # centroid, outward normal, area (m^2: the length times the thickness in plane modes, per
    # radian in axisymmetric mode) and tag (an index into ``tags``)
    recovered_stress: np.ndarray | None = None
    error_indicator: np.ndarray | None = None
    surface_stress: np.ndarray | None = None
    face_cell: np.ndarray | None = None
    face_centroid: np.ndarray | None = None
    face_normal: np.ndarray | None = None
    face_area: np.ndarray | None = None
    face_tag: np.ndarray | None = None
    tags: tuple | None = None
    recovery: Any = field(repr=False, default=None)
    forces: Any = field(repr=False, default=None)   # contact forces of the solution (export)
    # the Love-Weber cell averages (dem_static.post.particle_stress) the recovery starts from;
    # ``stress`` itself with particle_stress = "love_weber" (and in 3D)
    love_weber_stress: np.ndarray | None = None

    NPZ_FIELDS = ("seeds", "region", "region_names", "u", "theta", "stress",
                  "stress_components", "volume", "area", "eps_v", "cell_offsets",
                  "cell_vertices", "recovered_stress", "error_indicator", "surface_stress",
                  "face_cell", "face_centroid", "face_normal", "face_area", "face_tag", "tags",
                  "love_weber_stress")


def recovered_arrays(model, rec, surface) -> dict:
    """The result arrays of the recovered field (also written to the ``.npz``)."""
    return dict(recovered_stress=rec.stress, error_indicator=rec.indicator,
                surface_stress=surface, face_cell=model.face_cell, face_centroid=model.face_c,
                face_normal=model.face_n, face_area=model.face_S, face_tag=model.face_tag,
                tags=tuple(model.tags))


def write_outputs(result: SceneResult, spec, before_summary=None) -> None:
    """Every output file of the scene, all or nothing (one :func:`atomic_write_many`).

    ``before_summary``: called once the VTK files are written and before the summary is
    read (the ``.npz`` holds it), e.g. to wait for the companion solves that complete it;
    called in any case, without an ``.npz`` after the writing."""
    out = spec.outputs
    written, writers = {}, {}
    if out.get("vtk") and result.problem.model.dim == 3:
        from ..solid.export import vtk_writers3d
        files, w = vtk_writers3d(out["vtk"], result.problem, result.solution,
                                 links=out["links"], recovery=result.recovery,
                                 stress=result.stress)
        written["vtk"] = [str(p) for p in files.values()]
        writers.update(w)
    elif out.get("vtk"):
        files, w = vtk_writers(out["vtk"], result.problem, result.solution, links=out["links"],
                               revolve=out["revolve"], recovery=result.recovery,
                               forces=result.forces, stress=result.stress)
        written["vtk"] = [str(p) for p in files.values()]
        writers.update(w)
    pending = [before_summary] if before_summary is not None else []

    def complete():
        while pending:
            pending.pop()()
    if out.get("npz"):
        written["npz"] = [out["npz"]]
        writers[Path(out["npz"])] = _after(complete, npz_writer, result)   # the last one
    atomic_write_many(writers)
    complete()
    result.summary["outputs"] = written


def _after(first, make, result):
    """writer(tmp) calling ``first()``, then the writer ``make(result)`` (made only then)."""
    def write(tmp):
        first()
        make(result)(tmp)
    return write

def npz_writer(result: SceneResult):
    """writer(tmp) of the result's arrays and its summary (a JSON string) as a ``.npz``."""
    arrays = {k: np.asarray(getattr(result, k)) for k in SceneResult.NPZ_FIELDS
              if getattr(result, k) is not None}
    arrays["region_names"] = np.array(result.region_names, dtype=str)
    arrays["stress_components"] = np.array(result.stress_components, dtype=str)
    if result.tags is not None:
        arrays["tags"] = np.array(result.tags, dtype=str)
    summary = json.dumps(result.summary, default=float)

    def write(tmp):
        with open(tmp, "wb") as fh:
            np.savez(fh, summary=np.array(summary), **arrays)
    return write

def write_npz(path, result: SceneResult) -> None:
    """The result's arrays and summary in an (uncompressed) ``.npz``, written atomically (a
    temporary file in the same directory, then ``os.replace``)."""
    atomic_write(path, npz_writer(result))

def format_summary(summary: dict) -> str:
    """The summary as the lines ``dem-static run`` prints."""
    s = summary
    axi = s["mode"] == "axisymmetric"
    regions = ", ".join(f"{k} {v}" for k, v in s["regions"].items())
    lines = [f"scene {s['scene']} ({s['mode']}) from {s['source']}",
             f"  particles {s['particles']} ({regions}), links {s['links']}, free faces "
             f"{s['free_faces']}, DOFs {s['dofs']}",
             f"  solver {s['solver']}: relative residual {s['residual']:.2e}, iterations "
             f"{s['iterations']}",
             f"  max |u| {s['max_displacement']:.6e} m, max |theta| {s['max_rotation']:.6e} rad"]
    if s.get("solver_fallback"):
        fb = s["solver_fallback"]
        lines.insert(3, f"  solver_fallback: {fb['from']} failed after {fb['seconds']:.2f} s "
                        f"({fb['reason']}); solved with {fb['to']}")
    if "particle_stress" in s:
        lines.append(f"  particle stress: {s['particle_stress']}")
    unit = " per radian" if axi else ""
    for name, r in s["sections"].items():
        solid = isinstance(r.get("moment"), list)         # 3D: also the vectors
        side = "force on the back side from the front" if solid else \
            f"forces on the chosen side{unit}"
        lines.append(f"  section {name} ({r['links']} links, {side}): "
                     f"N = {r['N']:.6g} N, Q = {r['Q']:.6g} N, M = {r['M']:.6g} N m")
        if solid:
            f, mo = r["force"], r["moment"]
            lines.append(f"    F = [{f[0]:.6g}, {f[1]:.6g}, {f[2]:.6g}] N, "
                         f"M = [{mo[0]:.6g}, {mo[1]:.6g}, {mo[2]:.6g}] N m")
        if "per_length" in r:
            p = r["per_length"]
            lines.append(f"    per unit length at r = {p['r']:g} m: N = {p['N']:.6g} N/m, "
                         f"Q = {p['Q']:.6g} N/m, M = {p['M']:.6g} N m/m")
        lines += section_error_lines(r)
    lines += readable_lines(s)
    for name, c in s.get("constraints", {}).items():
        lines.append(f"  {name} ({c['particles']} particle{'s' if c['particles'] > 1 else ''})"
                     f": reaction Fx = {c['Fx']:.6g} N, Fy = {c['Fy']:.6g} N, M = "
                     f"{c['M']:.6g} N m")
    for k, pr in enumerate(s.get("probes", [])):
        at = ", ".join(f"{c:.6g}" for c in pr["point"])
        u = ", ".join(f"{c:.6e}" for c in pr["u"])
        st = ", ".join(f"{name} {v:.6g}" for name, v in pr["stress"].items())
        lines.append(f"  probe {k} ({at}) in {pr['region']}: u = ({u}) m, theta = "
                     f"{pr['theta']:.6e} rad, stress {st} Pa")
    if s.get("note"):
        lines.append(f"  note: {s['note']}")
    t = s["times"]
    lines.append("  times (s): " + ", ".join(f"{k} {v:.2f}" for k, v in t.items()))
    for key, files in s.get("outputs", {}).items():
        lines.append(f"  wrote {key}: " + ", ".join(files))
    if "adapt" in s:            # the last line: what was reached, with what, in what time
        lines.append("  " + s["adapt"].get("closing", "adapt: " + s["adapt"]["message"]))
    return "\n".join(lines)


def section_error_lines(r: dict) -> list:
    """The error lines of one section of the summary: the extrapolation estimate (with its
    relative size), the recovered-traction difference, the change over the last refinement."""
    lines = []
    e = r.get("estimate")
    if e is not None and "failed" in e:
        lines.append(f"    error estimate: not available ({e['failed']})")
    elif e is not None:
        rel = []
        for q in ("N", "Q", "M"):
            ref = abs(r[q]) if q == "M" else max(abs(r["N"]), abs(r["Q"]))
            rel.append(f"{100 * e[q] / ref:.2g} %" if ref > 0 else "-")
        lines.append(f"    error estimate (extrapolation from "
                     f"{' and '.join(map(str, e['companion_particles']))} "
                     f"particles): |eN| = {e['N']:.3g} N ({rel[0]}), |eQ| = {e['Q']:.3g} N "
                     f"({rel[1]}), |eM| = {e['M']:.3g} N m ({rel[2]})")
        if "per_length" in e:
            p = e["per_length"]
            lines.append(f"      per unit length: |eN| = {p['N']:.3g} N/m, |eQ| = "
                         f"{p['Q']:.3g} N/m, |eM| = {p['M']:.3g} N m/m")
    for key, what in (("recovered_difference", "link resultant - recovered traction"),
                      ("change", "change over the last refinement")):
        if key in r:
            d = r[key]
            lines.append(f"    {what}: |dN| = {d['N']:.3g} N, |dQ| = {d['Q']:.3g} N, "
                         f"|dM| = {d['M']:.3g} N m")
    return lines


def readable_lines(s: dict) -> list:
    """Summary lines of the recovered stresses and the error estimate (dem_static.recovery)."""
    lines = []
    if "recovered" in s:
        for key, label in (("von_mises", "von Mises"), ("max_principal", "max principal")):
            v = s["recovered"][key]
            where = "surface" if v["surface"] else "particle"
            at = ", ".join(f"{c:.6g}" for c in v["at"])
            lines.append(f"  recovered {label} stress {v['value']:.6g} Pa at ({at}) ({where}, "
                         f"particle {v['particle']})")
    if "error" in s:
        e = s["error"]
        regions = ", ".join(f"{k} {100 * v['relative']:.3g} %" for k, v in e["regions"].items())
        at = ", ".join(f"{c:.6g}" for c in e["worst_at"])
        lines.append(f"  error estimate (ZZ, energy norm): {e['percent']:.3g} % of the recovered "
                     f"stress energy norm ({regions}); largest indicator at particle "
                     f"{e['worst_particle']} ({at})")
    return lines


ANSWER_RANGE = 1e100   # stresses (Pa) beyond it, or below its inverse, are refused


def check_answer_range(sigma) -> None:
    """Refuse particle stresses ``sigma`` whose size is beyond :data:`ANSWER_RANGE` Pa or,
    when not zero, below its inverse: the post-processing squares them (von Mises, the
    energies of the error estimate), which would overflow (stresses of 1e200 Pa: von Mises
    inf, an error estimate of 0 %) or underflow (1e-300 Pa: 0 %). The answer is linear in
    the loads, so scaling them (or the units) brings it into range."""
    with np.errstate(all="ignore"):
        size = float(np.max(np.abs(sigma), initial=0.0))
    if not np.isfinite(size) or size > ANSWER_RANGE:
        raise SceneError(f"loads: the stresses reach about {size:.3g} Pa, beyond "
                         f"{ANSWER_RANGE:.0e} Pa, where their squares (von Mises, the error "
                         f"estimate's energies) overflow; the answer is linear in the loads: "
                         f"solve with smaller loads (or other units) and scale the results")
    if 0 < size < 1 / ANSWER_RANGE:
        raise SceneError(f"loads: the stresses are about {size:.3g} Pa, below "
                         f"{1 / ANSWER_RANGE:.0e} Pa, where their squares (von Mises, the error "
                         f"estimate's energies) underflow; the answer is linear in the loads: "
                         f"solve with larger loads (or other units) and scale the results")

"""Pictures from the command line: ``dem-static run SCENE --png PATH [--field NAME]`` and
``dem-static girkmann --png PATH`` (off screen, no display needed).

- :func:`field_names` -- the fields a picture can show, for a 2D, axisymmetric or 3D scene;
- :func:`field_values` -- one of them per particle, from a :class:`~dem_static.scene.SceneResult`;
- :func:`scene_picture` -- the deformed body coloured by the field (2D: matplotlib Agg;
  3D: pyvista off screen, matplotlib when VTK cannot render), with a second panel of the
  error estimate against the particles of each step after ``--target-error``;
- :func:`girkmann_picture` -- the shell's meridional moment between particle columns
  (:func:`dem_static.gallery.girkmann.shell_moment`) with the junction section's M and the
  reference junction moment (Devloo et al.).

Fields: ``von_mises`` (the recovered field's von Mises stress at the seeds, the default;
:func:`dem_static.recovery.von_mises`), ``von_mises_particle`` (of the particle stress),
the particle stress components (``sxx syy sxy``, ``srr szz srz stt`` or ``sxx syy szz syz
sxz sxy``) and the recovered ones (``recovered_sxx`` ...), the displacement components
(``ux uy``, ``ur uz`` or ``ux uy uz``) and its magnitude ``displacement``, ``rotation``
(3D: its magnitude), ``volumetric_strain`` and ``error_indicator`` (the ZZ eta_i^2).
"""

from __future__ import annotations

import numpy as np

__all__ = ["field_names", "field_values", "scene_picture", "girkmann_picture",
           "DEFAULT_FIELD"]

DEFAULT_FIELD = "von_mises"
DPI = 110           # 1320 x 528 pixels with the steps panel: a second's savefig at 150


def _components(dim, axisymmetric):
    if dim == 3:
        return ("sxx", "syy", "szz", "syz", "sxz", "sxy"), ("ux", "uy", "uz")
    if axisymmetric:
        return ("srr", "szz", "srz", "stt"), ("ur", "uz")
    return ("sxx", "syy", "sxy"), ("ux", "uy")


def field_names(dim=2, axisymmetric=False) -> tuple:
    """The names :func:`field_values` knows for a model of dimension ``dim``."""
    stress, disp = _components(dim, axisymmetric)
    return (DEFAULT_FIELD, "von_mises_particle", *stress,
            *(f"recovered_{c}" for c in stress), *disp, "displacement", "rotation",
            "volumetric_strain", "error_indicator")


def scene_field_names(scene: dict) -> tuple:
    """:func:`field_names` of a scene dict (as read from its TOML file), before running it."""
    from .scene.parse_solid import is_solid
    if is_solid(scene):
        return field_names(3)
    return field_names(2, scene.get("mode") == "axisymmetric")


def field_values(result, name):
    """(values (N,), label) of the field ``name`` of a scene result (module doc)."""
    from .recovery import stress_tensors, von_mises

    m = result.problem.model
    dim = m.dim
    names = field_names(dim, m.axisymmetric)
    if name not in names:
        raise ValueError(f"--field {name!r}: not a field of this scene; choose one of "
                         f"{', '.join(names)}")
    stress, disp = _components(dim, m.axisymmetric)
    cells = np.arange(m.n_particles)
    rec = result.recovered_stress
    if name == DEFAULT_FIELD:
        return von_mises(stress_tensors(m, rec, cells)), "recovered von Mises stress (Pa)"
    if name == "von_mises_particle":
        return (von_mises(stress_tensors(m, result.stress, cells)),
                "von Mises stress of the particle stress (Pa)")
    if name in stress:
        return result.stress[:, stress.index(name)], f"{name} (Pa)"
    if name.startswith("recovered_"):
        return rec[:, stress.index(name[len("recovered_"):])], f"recovered {name[10:]} (Pa)"
    u = np.asarray(result.u)
    if name in disp:
        return u[:, disp.index(name)], f"{name} (m)"
    if name == "displacement":
        return np.linalg.norm(u, axis=1), "|u| (m)"
    if name == "rotation":
        th = np.asarray(result.theta)
        return (np.linalg.norm(th, axis=1) if th.ndim == 2 else th), "rotation (rad)"
    if name == "volumetric_strain":
        return np.asarray(result.eps_v), "volumetric strain"
    return np.asarray(result.error_indicator), "ZZ error indicator eta_i^2 (J)"


def _scale(size, umax):
    """Displacement magnification: the largest displacement drawn as 10 % of the size."""
    return 0.1 * size / umax if umax > 0 else 1.0


def _draw_2d(result, values, label, ax):
    from matplotlib.colors import Normalize

    from .plots import _axes_labels, _collection, _limits, cell_polygons, deformed_vertices
    problem, sol = result.problem, result.solution
    tess = problem.model
    size = float(np.ptp(tess.cell_vertices, axis=0).max())
    umax = float(np.hypot(*sol.u.T).max())
    scale = _scale(size, umax)
    moved = deformed_vertices(problem, sol, tess, scale)
    lo, hi = float(values.min()), float(values.max())
    pcs = _collection(cell_polygons(tess.cell_offsets, moved), values, cmap="viridis",
                      norm=Normalize(lo, hi if hi > lo else lo + 1.0), edgecolor="k",
                      linewidth=0.1)
    for pc in _collection(cell_polygons(tess.cell_offsets, tess.cell_vertices),
                          facecolor="none", edgecolor="0.75", linewidth=0.2):
        ax.add_collection(pc)
    for pc in pcs:
        ax.add_collection(pc)
    ax.figure.colorbar(pcs[0], ax=ax, label=label, shrink=0.85)
    _limits(ax, np.concatenate([tess.cell_vertices, moved]))
    ax.set_title(f"deformed x {scale:.3g} (max |u| = {umax:.3g} m)", fontsize=10)
    _axes_labels(ax, problem)


def _draw_steps(steps, target, ax):
    n = [s["particles"] for s in steps]
    e = [s["percent"] for s in steps]
    ax.loglog(n, e, "o-", label="error estimate")
    if target is not None:
        ax.axhline(target, color="r", lw=0.8, ls="--", label=f"target {target:g} %")
    ax.set_xlabel("particles")
    ax.set_ylabel("error estimate (%)")
    ax.set_title("--target-error: estimate per step", fontsize=10)
    ax.grid(True, which="both", lw=0.3)
    ax.legend()


def _pyvista_3d(result, values, label, path):
    """The deformed polyhedra coloured by ``values``, rendered off screen by pyvista."""
    import pyvista as pv
    from vtkmodules.vtkCommonCore import vtkLogger

    from .export import atomic_write
    from .solid.export import particle_grid
    # without a display VTK says so on stderr before it renders off screen anyway
    vtkLogger.SetStderrVerbosity(vtkLogger.VERBOSITY_ERROR)
    problem, sol = result.problem, result.solution
    grid = pv.wrap(particle_grid(problem, sol))
    grid.cell_data[label] = values
    x = problem.model.x
    umax = float(np.linalg.norm(sol.u, axis=1).max())
    scale = _scale(float(np.ptp(x, axis=0).max()), umax)
    shown = grid.warp_by_vector("displacement", factor=scale)
    plotter = pv.Plotter(off_screen=True, window_size=[1000, 750])
    plotter.add_mesh(shown, scalars=label, cmap="viridis", show_edges=True,
                     edge_color="black", line_width=0.3,
                     scalar_bar_args=dict(title=label, color="black", fmt="%.3g",
                                          position_x=0.2, position_y=0.03, width=0.6,
                                          height=0.06))
    plotter.add_text(f"{getattr(result.spec, 'title', '') or 'scene'}: deformed x "
                     f"{scale:.3g}, largest displacement {umax:.3g} m", font_size=9,
                     color="black")
    plotter.set_background("white")
    plotter.view_isometric()
    plotter.camera.zoom(0.8)
    atomic_write(path, lambda tmp: plotter.screenshot(str(tmp)))
    plotter.close()


def _matplotlib_3d(result, values, label, ax):
    """Fallback without VTK rendering: the deformed seeds coloured by ``values``."""
    x, u = result.problem.model.x, result.solution.u
    scale = _scale(float(np.ptp(x, axis=0).max()), float(np.linalg.norm(u, axis=1).max()))
    p = x + scale * u
    sc = ax.scatter(p[:, 0], p[:, 1], p[:, 2], c=values, cmap="viridis", s=8)
    ax.figure.colorbar(sc, ax=ax, label=label, shrink=0.7)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.set_title(f"deformed seeds x {scale:.3g}", fontsize=10)


def scene_picture(result, path, field=DEFAULT_FIELD, title=None) -> str:
    """Write the PNG ``path`` of a scene result (module doc), headed ``title`` (default the
    scene's); returns the renderer used, "matplotlib" or "pyvista"."""
    from .plots import _figure, _save

    values, label = field_values(result, field)
    adapt = result.summary.get("adapt")
    title = title or getattr(result.spec, "title", None) or "scene"
    if result.problem.model.dim == 3:
        try:
            _pyvista_3d(result, values, label, path)
            return "pyvista"
        except Exception as err:      # no off-screen OpenGL: draw the seeds instead
            import sys
            print(f"pyvista off-screen rendering failed ({err}); drawing with matplotlib",
                  file=sys.stderr)
            fig = _figure((7.0, 5.5))
            _matplotlib_3d(result, values, label, fig.add_subplot(projection="3d"))
            fig.suptitle(title)
            _save(fig, path, DPI)
            return "matplotlib"
    fig = _figure((12.0, 4.8) if adapt else (7.5, 5.0))
    if adapt:
        ax, ax2 = fig.subplots(1, 2, width_ratios=[1.6, 1.0])
        _draw_steps(adapt["steps"], adapt.get("target"), ax2)
    else:
        ax = fig.add_subplot()
    _draw_2d(result, values, label, ax)
    fig.suptitle(title)
    _save(fig, path, DPI)
    return "matplotlib"


def girkmann_picture(run, path):
    """The meridional moment along the shell against the reference junction moment, from
    :func:`dem_static.gallery.girkmann.run`'s result (its ``_moment_curve``)."""
    from .gallery import girkmann as G
    from .plots import plot_moment_curve

    from .plots import _save

    phi_b, M_b = run["_moment_curve"]
    fig = plot_moment_curve(phi_b, M_b, reference=G.REFERENCE["M"])
    ax = fig.axes[0]
    ax.plot([0.0], [run["M"]], "k+", ms=12, mew=1.5,
            label=f"DEM junction section M = {run['M']:.2f} N m/m")
    ax.legend()
    return _save(fig, path, DPI)

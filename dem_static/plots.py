"""Pictures of a solution (matplotlib, Agg; no pyplot, no global backend change).

- :func:`plot_deformed` -- the particles before and after, displacements magnified;
- :func:`plot_field` -- one stress component (or any per-particle array) coloured on the cells;
- :func:`plot_moment_curve` -- the Girkmann meridional moment along the shell
  (``dem_static.gallery.girkmann.run(...)["_moment_curve"]``);
- :func:`plot_convergence` -- errors against spacing on log axes with reference slopes;
- :func:`screenshot` -- a pyvista off-screen rendering of the particles (VTK's off-screen
  OpenGL; falls back to :func:`plot_field` when no rendering context can be made).

Each function takes a :class:`dem_static.scene.SceneResult`, or ``(problem, solution)`` (the
cell polygons are the model's); it returns the matplotlib Figure
and, with ``path``, writes a PNG atomically. Cells are drawn as one PolyCollection per vertex
count (a handful of arrays, no loop over cells).

    python -m dem_static.plots OUTDIR     # the README pictures (Girkmann, cantilever)
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

__all__ = ["plot_deformed", "plot_field", "plot_moment_curve", "plot_convergence",
           "screenshot", "cell_polygons"]


def _parts(obj, solution=None):
    """(problem, solution, model: the cell polygons) from a SceneResult or a (problem,
    solution) pair."""
    if hasattr(obj, "problem") and hasattr(obj, "summary"):
        return obj.problem, obj.solution, obj.problem.model
    if solution is None:
        raise ValueError("give a SceneResult, or a problem and its solution")
    return obj, solution, obj.model


def _figure(figsize=(7.0, 4.5)):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    fig = Figure(figsize=figsize, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _save(fig, path, dpi=150):
    if path is not None:
        from .export import atomic_write
        atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=dpi, format="png"))
    return fig


def cell_polygons(offsets, vertices):
    """Cells grouped by vertex count: a list of (cell indices (n,), polygons (n, k, 2))."""
    offsets = np.asarray(offsets, np.int64)
    counts = np.diff(offsets)
    groups = []
    for k in np.unique(counts):                       # a few vertex counts, not the cells
        cells = np.flatnonzero(counts == k)
        idx = offsets[cells][:, None] + np.arange(k)
        groups.append((cells, vertices[idx]))
    return groups


def _collection(groups, values=None, **kw):
    from matplotlib.collections import PolyCollection
    out = []
    for cells, polys in groups:
        pc = PolyCollection(polys, **kw)
        if values is not None:
            pc.set_array(values[cells])
        out.append(pc)
    return out


def deformed_vertices(problem, solution, tess, scale):
    """Cell vertices moved by the rigid motion of their particle times ``scale``."""
    offsets = np.asarray(tess.cell_offsets, np.int64)
    v = np.asarray(tess.cell_vertices, float)
    owner = np.repeat(np.arange(len(offsets) - 1), np.diff(offsets))
    arm = v - problem.model.x[owner]
    th = solution.theta[owner][:, None]
    return v + scale * (solution.u[owner] + th * np.column_stack([-arm[:, 1], arm[:, 0]]))


def plot_deformed(obj, solution=None, scale=None, path=None, ax=None,
                  title=None):
    """The undeformed cells (grey outlines) and the deformed ones (filled), magnified by
    ``scale`` (default: largest displacement drawn as 10 % of the model's size)."""
    problem, sol, tess = _parts(obj, solution)
    size = float(np.ptp(tess.cell_vertices, axis=0).max())
    umax = float(np.hypot(*sol.u.T).max())
    if scale is None:
        scale = 0.1 * size / umax if umax > 0 else 1.0
    fig = ax.figure if ax is not None else _figure()
    ax = ax or fig.add_subplot()
    groups = cell_polygons(tess.cell_offsets, tess.cell_vertices)
    moved = deformed_vertices(problem, sol, tess, scale)
    for pc in _collection(groups, facecolor="none", edgecolor="0.7", linewidth=0.3):
        ax.add_collection(pc)
    for pc in _collection(cell_polygons(tess.cell_offsets, moved), facecolor="tab:blue",
                          edgecolor="k", linewidth=0.2, alpha=0.6):
        ax.add_collection(pc)
    both = np.concatenate([tess.cell_vertices, moved])
    _limits(ax, both)
    ax.set_title(title or f"deformed shape, displacements x {scale:.3g} "
                          f"(max |u| = {umax:.3g} m)")
    _axes_labels(ax, problem)
    return _save(fig, path)


def _limits(ax, xy, pad=0.03):
    lo, hi = xy.min(0), xy.max(0)
    d = (hi - lo).max() * pad
    ax.set_xlim(lo[0] - d, hi[0] + d)
    ax.set_ylim(lo[1] - d, hi[1] + d)
    ax.set_aspect("equal")


def _axes_labels(ax, problem):
    axi = problem.model.axisymmetric
    ax.set_xlabel("r (m)" if axi else "x (m)")
    ax.set_ylabel("z (m)" if axi else "y (m)")


def plot_field(obj, solution=None, component="sxx", values=None,
               path=None, ax=None, cmap="RdBu_r", window=None, title=None, edges=True,
               symmetric=True):
    """A stress component (``sxx syy sxy`` or ``srr szz srz stt``; Pa) or any per-particle
    ``values`` coloured on the cells. ``window`` = (xmin, xmax, ymin, ymax) crops the view;
    ``symmetric`` centres the colour scale on zero."""
    from matplotlib.colors import Normalize

    from .post import particle_stress
    problem, sol, tess = _parts(obj, solution)
    label = component
    if values is None:
        names = (("srr", "szz", "srz", "stt") if problem.model.axisymmetric
                 else ("sxx", "syy", "sxy"))
        if component not in names:
            raise ValueError(f"component {component!r}: choose one of {', '.join(names)}")
        values = particle_stress(problem, sol)[:, names.index(component)]
        label = f"{component} (Pa)"
    values = np.asarray(values, float)
    shown = np.ones(len(values), bool)
    if window is not None:
        x = problem.model.x
        shown = ((x[:, 0] >= window[0]) & (x[:, 0] <= window[1])
                 & (x[:, 1] >= window[2]) & (x[:, 1] <= window[3]))
    v = values[shown]
    lim = float(np.abs(v).max()) if symmetric else None
    norm = Normalize(-lim, lim) if symmetric and lim > 0 else Normalize(v.min(), v.max())
    fig = ax.figure if ax is not None else _figure()
    ax = ax or fig.add_subplot()
    pcs = _collection(cell_polygons(tess.cell_offsets, tess.cell_vertices), values,
                      cmap=cmap, norm=norm, edgecolor="k" if edges else "face",
                      linewidth=0.1 if edges else 0.0)
    for pc in pcs:
        ax.add_collection(pc)
    fig.colorbar(pcs[0], ax=ax, label=label, shrink=0.85)
    if window is not None:
        ax.set_xlim(window[0], window[1])
        ax.set_ylim(window[2], window[3])
        ax.set_aspect("equal")
    else:
        _limits(ax, tess.cell_vertices)
    ax.set_title(title or label)
    _axes_labels(ax, problem)
    return _save(fig, path)


def plot_moment_curve(phi_b, M_b, path=None, ax=None, reference=-36.79, window=None):
    """Girkmann: the meridional moment M (N m/m) against the distance from the junction
    along the mid-surface, s = Rm (alpha - phi), with the reference junction moment."""
    from .gallery import girkmann as G
    s = G.RM * (G.ALPHA - np.asarray(phi_b))
    fig = ax.figure if ax is not None else _figure((7.0, 4.0))
    ax = ax or fig.add_subplot()
    ax.plot(s, M_b, ".-", ms=3, lw=0.8, label="DEM (between particle columns)")
    if reference is not None:
        ax.plot([0.0], [reference], "r*", ms=10, label=f"reference M = {reference} N m/m")
    ax.axhline(0.0, color="0.6", lw=0.5)
    ax.set_xlim(0.0, window if window is not None else min(s.max(), 3.0))
    ax.set_xlabel("distance from the junction along the shell (m)")
    ax.set_ylabel("meridional moment M (N m/m)")
    ax.set_title("Girkmann: meridional bending moment in the shell")
    ax.legend()
    return _save(fig, path)


def plot_convergence(h, errors, labels=None, orders=(1, 2), path=None, ax=None,
                     xlabel="spacing h (m)", ylabel="relative error", title=None):
    """log-log errors against spacing: ``errors`` (k,) or (m, k) for m series, with
    reference slopes ``orders`` drawn through the first point of the first series."""
    h = np.asarray(h, float)
    E = np.atleast_2d(np.asarray(errors, float))
    labels = labels or [f"series {k}" for k in range(len(E))]
    fig = ax.figure if ax is not None else _figure((5.5, 4.2))
    ax = ax or fig.add_subplot()
    for e, lab in zip(E, labels):
        ax.loglog(h, np.abs(e), "o-", label=lab)
    for q in orders:
        ax.loglog(h, np.abs(E[0, 0]) * (h / h[0]) ** q, "k--", lw=0.6, alpha=0.6)
        ax.annotate(f"order {q}", (h[-1], np.abs(E[0, 0]) * (h[-1] / h[0]) ** q),
                    fontsize=8, ha="left")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    if title:
        ax.set_title(title)
    ax.legend()
    ax.grid(True, which="both", lw=0.3)
    return _save(fig, path)


class _BadComponent(ValueError):
    """A component that the particle grid does not have (not a renderer failure)."""


def screenshot(obj, path, solution=None, component="srr", window=None,
               window_size=(1200, 900), edges=True, symmetric=True, title=None):
    """An off-screen pyvista rendering of the particles coloured by ``component`` (a cell
    array of :func:`dem_static.export.particle_grid`), cropped to ``window`` = (xmin, xmax,
    ymin, ymax) (whole cells). ``symmetric``: a diverging colour scale centred on zero, else
    the data range. Returns "pyvista", or "matplotlib" when VTK cannot render off screen and
    the same view was drawn with :func:`plot_field` instead."""
    problem, sol, tess = _parts(obj, solution)
    try:
        import pyvista as pv

        from .export import particle_grid
        pv.OFF_SCREEN = True
        grid = particle_grid(problem, sol)
        if window is not None:
            grid = grid.clip_box([window[0], window[1], window[2], window[3], -1, 1],
                                 invert=False, crinkle=True)
        if component not in grid.cell_data:
            raise _BadComponent(f"component {component!r}: not a cell array of the "
                                f"particles; choose one of {', '.join(grid.cell_data.keys())}")
        v = grid.cell_data[component]
        lim = float(np.abs(v).max())
        clim = (-lim, lim) if symmetric else (float(v.min()), float(v.max()))
        plotter = pv.Plotter(off_screen=True, window_size=list(window_size))
        plotter.add_mesh(grid, scalars=component, cmap="RdBu_r" if symmetric else "viridis",
                         clim=clim, show_edges=edges, edge_color="black", line_width=0.3,
                         edge_opacity=0.3,
                         scalar_bar_args=dict(title=title or f"{component} (Pa)",
                                              vertical=False, color="black", position_x=0.05,
                                              position_y=0.05, width=0.28, height=0.08,
                                              n_labels=3, fmt="%.2e"))
        plotter.view_xy()
        plotter.enable_parallel_projection()
        plotter.camera.tight(padding=0.05)
        plotter.set_background("white")
        from .export import atomic_write
        atomic_write(path, lambda tmp: plotter.screenshot(str(tmp)))
        plotter.close()
        return "pyvista"
    except _BadComponent:
        raise
    except Exception as err:        # no OpenGL context: say so, draw it with matplotlib
        print(f"pyvista off-screen rendering failed ({err}); drawing with matplotlib",
              file=sys.stderr)
        plot_field(problem, sol, component=component, window=window, path=path,
                   symmetric=symmetric, cmap="RdBu_r" if symmetric else "viridis", title=title)
        return "matplotlib"


def readme_figures(outdir) -> dict:
    """The README pictures: Girkmann junction (pyvista), moment curve, cantilever."""
    from .gallery import girkmann as G
    from .gallery import scene_path
    from .scene import run_scene
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    files = {}
    r = G.run()
    g = r["_result"]
    w = (G.R0 - 0.25, G.R0 + G.A_RING + 0.05, G.Z0 - 0.05, G.Z1 + 0.3)
    files["girkmann_junction"] = out / "girkmann_junction.png"
    files["renderer"] = screenshot(g, files["girkmann_junction"], component="stt", window=w,
                                   symmetric=False, title="hoop stress (Pa)")
    files["girkmann_moment"] = out / "girkmann_moment.png"
    plot_moment_curve(*r["_moment_curve"], path=files["girkmann_moment"])
    c = run_scene(scene_path("cantilever"), write=False)
    files["cantilever_deformed"] = out / "cantilever_deformed.png"
    plot_deformed(c, path=files["cantilever_deformed"])
    files["cantilever_sxx"] = out / "cantilever_sxx.png"
    plot_field(c, component="sxx", path=files["cantilever_sxx"])
    return files


if __name__ == "__main__":
    print(readme_figures(sys.argv[1] if len(sys.argv) > 1 else "docs/figures"))

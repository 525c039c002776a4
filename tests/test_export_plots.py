"""Pictures: every plot helper writes a PNG (matplotlib Agg, pyvista off screen)."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from dem_static import run_scene
from dem_static import plots

ROOT = Path(__file__).resolve().parent.parent
SCENES = ROOT / "dem_static" / "gallery" / "scenes"
PNG = b"\x89PNG"


@pytest.fixture(scope="module")
def cantilever():
    return run_scene(SCENES / "cantilever.toml", write=False)


def test_deformed_and_field_pictures(cantilever, tmp_path):
    plots.plot_deformed(cantilever, path=tmp_path / "d.png")
    fig = plots.plot_field(cantilever, component="sxx", path=tmp_path / "s.png",
                           window=(0, 3, 0, 1))
    assert fig.axes[0].get_xlim() == (0, 3)
    for name in ("d.png", "s.png"):
        assert (tmp_path / name).read_bytes()[:4] == PNG
    with pytest.raises(ValueError, match="choose one of sxx, syy, sxy"):
        plots.plot_field(cantilever, component="stt")
    # (problem, solution) with the tessellation set on the problem works the same
    plots.plot_field(cantilever.problem, cantilever.solution, values=cantilever.theta,
                     path=tmp_path / "t.png")


def test_cells_are_grouped_by_vertex_count(cantilever):
    groups = plots.cell_polygons(cantilever.cell_offsets, cantilever.cell_vertices)
    cells = np.concatenate([c for c, _ in groups])
    assert np.array_equal(np.sort(cells), np.arange(len(cantilever.seeds)))
    for c, polys in groups:
        k = polys.shape[1]
        assert np.all(np.diff(cantilever.cell_offsets)[c] == k)


def test_convergence_and_moment_curve(tmp_path):
    h = np.array([0.1, 0.05, 0.025])
    plots.plot_convergence(h, [h**2, 3 * h], labels=["u", "N"], path=tmp_path / "c.png")
    phi = np.linspace(0.5, 0.69, 50)
    plots.plot_moment_curve(phi, np.sin(30 * phi), path=tmp_path / "m.png")
    assert (tmp_path / "c.png").read_bytes()[:4] == PNG
    assert (tmp_path / "m.png").read_bytes()[:4] == PNG


def test_pyvista_screenshot_off_screen(tmp_path):
    """In a subprocess: a VTK without any rendering context must not take pytest down."""
    code = (f"from dem_static import run_scene; from dem_static.plots import screenshot; "
            f"r = run_scene({str(SCENES / 'lame.toml')!r}, write=False); "
            f"print(screenshot(r, {str(tmp_path / 'v.png')!r}, component='stt', "
            f"symmetric=False))")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       timeout=120, cwd=ROOT)
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip() in ("pyvista", "matplotlib")
    assert (tmp_path / "v.png").read_bytes()[:4] == PNG

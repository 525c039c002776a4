"""``dem-static run SCENE --png PATH [--field NAME]`` and ``dem-static girkmann --png PATH``:
a valid, non-blank PNG without a display; bad options are one line and exit 2."""

import numpy as np
import pytest

from dem_static.cli import main
from dem_static.gallery import scene_path

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(autouse=True)
def no_display(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)


def picture(path):
    """The PNG's pixels (h, w, channels), after checking the file is a non-blank PNG."""
    from matplotlib.image import imread
    data = path.read_bytes()
    assert data[:8] == PNG and len(data) > 1000
    img = imread(path)
    rgb = img[..., :3].reshape(-1, 3)
    assert rgb.std(axis=0).max() > 0.05                       # not one colour
    assert len(np.unique(np.round(rgb * 255), axis=0)) > 50    # a colour map, not a blank
    return img


def run(capsys, *args):
    code = main([str(a) for a in args])
    out = capsys.readouterr()
    return code, out.out, out.err


def test_run_png_of_the_recovered_von_mises(tmp_path, capsys):
    path = tmp_path / "lame.png"
    code, out, err = run(capsys, "run", scene_path("lame"), "--png", path, "--quiet")
    assert code == 0, err
    assert f"wrote {path}: von_mises" in out
    picture(path)


def test_run_png_after_target_error_has_the_steps_panel(tmp_path, capsys):
    path = tmp_path / "steps.png"
    code, out, err = run(capsys, "run", scene_path("cantilever"), "--png", path, "--field",
                         "sxx", "--target-error", 1, "--quiet", "--json")
    assert code == 0, err
    import json
    assert json.loads(out)["png"]["field"] == "sxx"
    img = picture(path)
    assert img.shape[1] > 2.2 * img.shape[0]       # two panels side by side (one: 1.5)


def test_run_png_of_a_3d_scene(tmp_path, capsys):
    from dem_static.scene.spec import dump_toml
    scene = {"mode": "3d", "materials": {"steel": {"E": 1.0, "nu": 0.3}},
             "box": {"lo": [0, 0, 0], "hi": [1, 1, 2], "region": "steel",
                     "seeding": {"type": "random", "h": 0.4, "lloyd": 3}},
             "bcs": [{"tag": "zmin", "type": "prescribe"},
                     {"tag": "zmax", "type": "traction", "t": [0, 1e-4, 0]}]}
    toml = tmp_path / "box.toml"
    toml.write_text(dump_toml(scene))
    path = tmp_path / "box.png"
    code, out, err = run(capsys, "run", toml, "--png", path, "--field", "uy", "--quiet")
    assert code == 0, err
    picture(path)


def test_girkmann_png_of_the_shell_moment(tmp_path, capsys):
    path = tmp_path / "m.png"
    code, out, err = run(capsys, "girkmann", "--target", 0.35, "--png", path, "--quiet")
    assert code == 0, err
    assert "shell moment" in out
    picture(path)


@pytest.mark.parametrize("args,needle", [
    (("--png", "{tmp}/x.png", "--field", "nope"), "choose one of von_mises"),
    (("--field", "sxx"), "--field needs --png"),
    (("--png", "{tmp}/x.jpg"), "must end in .png"),
    (("--png", "{tmp}/missing/x.png"), "does not exist"),
])
def test_bad_picture_options_are_one_line(tmp_path, capsys, args, needle):
    args = [a.format(tmp=tmp_path) for a in args]
    code, out, err = run(capsys, "run", scene_path("patch"), *args)
    assert code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and needle in err, err
    assert not list(tmp_path.rglob("*.png"))


def test_girkmann_png_is_refused_with_sector(capsys, tmp_path):
    code, out, err = run(capsys, "girkmann", "--sector", 2, "--png", tmp_path / "s.png")
    assert code == 2 and "--png is not used with --sector" in err

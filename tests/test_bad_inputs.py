"""The table of bad inputs (docs/bad-inputs.md): every row is run through the command line
in this process, and its exit code and one-line message must match the table.

Regenerate the table after an intended change of a message with
``DEM_STATIC_WRITE_BAD_INPUTS=1 python3 -m pytest tests/test_bad_inputs.py``; otherwise a row
whose behaviour changed fails the test."""

import contextlib
import copy
import io
import os
import re
from pathlib import Path

import numpy as np

from dem_static.scene.spec import dump_toml

ROOT = Path(__file__).resolve().parent.parent
TABLE = ROOT / "docs" / "bad-inputs.md"

PLATE = dict(mode="plane_stress", materials=dict(steel=dict(E=200e9, nu=0.3, density=7800.0)),
             regions=[dict(name="plate", material="steel", rectangle=[0.0, 0.0, 1.0, 0.5],
                           seeding=dict(type="lattice", h=0.1))],
             bcs=[dict(tag="left", type="prescribe"),
                  dict(tag="right", type="traction", t=[1e6, 0.0])])
DISC = [dict(type="arc", center=[0.0, 0.0], radius=1.0, start_deg=0, end_deg=180, tag="rim"),
        dict(type="arc", center=[0.0, 0.0], radius=1.0, start_deg=180, end_deg=360, tag="rim")]


def edited(base, path=(), value=None, drop=False, **top):
    """The TOML of ``base`` with ``top`` keys replaced and the value at ``path`` set (or
    dropped)."""
    d = copy.deepcopy(base)
    d.update(copy.deepcopy(top))
    if path:
        parent = d
        for k in path[:-1]:
            parent = parent[k]
        if drop:
            del parent[path[-1]]
        else:
            parent[path[-1]] = value
    return dump_toml(d)


def scene(path=(), value=None, drop=False, **top):
    """PLATE with ``top`` keys replaced and the value at ``path`` set (or dropped)."""
    return edited(PLATE, path, value, drop, **top)


def seeding(s, **shape):
    r = dict(name="plate", material="steel", seeding=s)
    r.update(shape or dict(rectangle=[0.0, 0.0, 1.0, 0.5]))
    return [r]


BOX = {"mode": "3d", "materials": {"steel": {"E": 210e9, "nu": 0.3}},
       "box": {"lo": [0, 0, 0], "hi": [1, 0.1, 0.1], "region": "steel",
               "seeding": {"type": "cubic", "h": 0.05}},
       "bcs": [{"tag": "xmin", "type": "prescribe"},
               {"tag": "xmax", "type": "traction", "t": [0, -1e5, 0]}]}


def box(path=(), value=None, **top):
    """BOX (a 3D cantilever) with ``top`` keys replaced and the value at ``path`` set."""
    return edited(BOX, path, value, **top)


EXTRUDE = dump_toml(dict(
    mode="plane_strain", materials=dict(steel=dict(E=200e9, nu=0.3)),
    regions=[dict(name="plate", material="steel", rectangle=[0.0, 0.0, 1.0, 0.5],
                  seeding=dict(type="lattice", h=0.1))],
    extrude=dict(length=0.4, layers=4), bcs=[dict(tag="left", type="prescribe")]))
REVOLVE = dump_toml(dict(
    mode="axisymmetric", materials=dict(steel=dict(E=200e9, nu=0.3)),
    regions=[dict(name="disc", material="steel", rectangle=[0.0, 0.0, 1.0, 0.5],
                  seeding=dict(type="lattice", h=0.1))],
    revolve=dict(angle=5), bcs=[dict(tag="bottom", type="prescribe"),
                                dict(tag="right", type="pressure", p=1e6)]))

DISC_ROLLERS = dump_toml(dict(
    mode="plane_strain", materials=dict(steel=dict(E=1e9, nu=0.3)),
    regions=seeding(dict(type="random", h=0.1), boundary=DISC),
    bcs=[dict(tag="rim", type="roller")], point_forces=[dict(near=[0.0, 0.0], torque=1e3)]))

# (what, argv with {scene} for the scene file and {tmp} for a scratch directory, scene text)
ROWS = [
    ("no such scene file", ["run", "{tmp}/nope.toml"], None),
    ("/dev/zero as the scene", ["run", "/dev/zero"], None),
    ("a directory as the scene", ["run", "{tmp}"], None),
    ("a 20 MB file as the scene", ["run", "{tmp}/big.toml"], "BIG"),
    ("a non-UTF-8 scene", ["run", "{scene}"], b'mode = "\xff\xfe"\n'),
    ("TOML syntax error", ["run", "{scene}"], 'mode = "plane_stress\n'),
    ("missing mode", ["run", "{scene}"], scene(("mode",), drop=True)),
    ("misspelt top-level key", ["run", "{scene}"], scene(("materail",), 1)),
    ("unknown mode", ["run", "{scene}"], scene(("mode",), "3d")),
    ("E = 0", ["run", "{scene}"], scene(("materials", "steel", "E"), 0)),
    ("E an integer of 400 digits", ["run", "{scene}"],
     scene(("materials", "steel", "E"), 10**400)),
    ("E = 1e308", ["run", "{scene}"], scene(("materials", "steel", "E"), 1e308)),
    ("E a string", ["run", "{scene}"], scene(("materials", "steel", "E"), "200 GPa")),
    ("nu = 0.5", ["run", "{scene}"], scene(("materials", "steel", "nu"), 0.5)),
    ("unknown material of a region", ["run", "{scene}"],
     scene(("regions", 0, "material"), "stell")),
    ("duplicate region name", ["run", "{scene}"], scene(regions=PLATE["regions"] * 2)),
    ("rectangle with x1 < x0", ["run", "{scene}"],
     scene(("regions", 0, "rectangle"), [1.0, 0.0, 0.0, 0.5])),
    ("lattice h = 1e-300", ["run", "{scene}"], scene(("regions", 0, "seeding", "h"), 1e-300)),
    ("lattice h = 1e-5 on a 1 x 0.5 plate", ["run", "{scene}"],
     scene(("regions", 0, "seeding", "h"), 1e-5)),
    ("lattice h = 3e-4 with amg", ["run", "{scene}", "--solver", "amg"],
     scene(("regions", 0, "seeding", "h"), 3e-4)),
    ("random h = 2e-4", ["run", "{scene}"],
     scene(regions=seeding(dict(type="random", h=2e-4)))),
    ("size field refined to 1e-6 at a point", ["run", "{scene}"],
     scene(regions=seeding(dict(type="random")),
           size_field=dict(h_far=0.05, refinements=[dict(a=[0.5, 0.25], h=1e-6)]))),
    ("lattice spacing larger than the domain", ["run", "{scene}"],
     scene(("regions", 0, "seeding", "h"), 2.0)),
    ("layers = 100000", ["run", "{scene}"],
     scene(regions=seeding(dict(type="layered", h=0.1, layers=100000)))),
    ("lloyd = 100000000", ["run", "{scene}"],
     scene(regions=seeding(dict(type="random", h=0.1, lloyd=10**8)))),
    ("negative random seed", ["run", "{scene}"],
     scene(regions=seeding(dict(type="random", h=0.1, seed=-1)))),
    ("1001 size-field refinements", ["run", "{scene}"],
     scene(size_field=dict(h_far=0.1, refinements=[dict(a=[0.5, 0.2], h=0.05)] * 1001))),
    ("a polygon of 100001 points", ["run", "{scene}"], "POLYGON"),
    ("solver.maxiter = 0", ["run", "{scene}"], scene(solver=dict(maxiter=0))),
    ("chord_tol = 1e-15 on a disc", ["run", "{scene}"],
     scene(chord_tol=1e-15, regions=seeding(dict(type="lattice", h=0.1), boundary=DISC),
           bcs=[dict(tag="rim", type="prescribe")])),
    ("a single open arc as the boundary", ["run", "{scene}"],
     scene(regions=seeding(dict(type="lattice", h=0.1), boundary=[
         dict(type="arc", center=[0.0, 0.0], radius=1.0, start_deg=0, end_deg=180,
              tag="rim")]), bcs=[])),
    ("an arc of zero sweep", ["run", "{scene}"],
     scene(regions=seeding(dict(type="lattice", h=0.1), boundary=[
         dict(DISC[0], end_deg=0), DISC[1]]), bcs=[])),
    ("unknown tag in a condition", ["run", "{scene}"], scene(("bcs", 1, "tag"), "rigth")),
    ("two walls on one edge", ["run", "{scene}"],
     scene(bcs=PLATE["bcs"] + [dict(tag="left", type="roller")])),
    ("a traction on a walled edge", ["run", "{scene}"],
     scene(bcs=PLATE["bcs"] + [dict(tag="left", type="traction", t=[1.0, 0.0])])),
    ("a wall on a loaded edge", ["run", "{scene}"],
     scene(bcs=PLATE["bcs"] + [dict(tag="right", type="prescribe")])),
    ("two loads on one edge", ["run", "{scene}"],
     scene(bcs=PLATE["bcs"] + [dict(tag="right", type="pressure", p=1e5)])),
    ("u_x = 1e-3 on the particles of an edge walled at u = 0", ["run", "{scene}"],
     scene(constraints=[dict(tag="left", ux=1e-3)])),
    ("u_x = 0 on the particles of an edge walled at u = 0", ["run", "{scene}"],
     scene(constraints=[dict(tag="left", ux=0.0)])),
    ("a point constraint on a walled particle", ["run", "{scene}"],
     scene(constraints=[dict(near=[0.0, 0.25], ux=1e-3)])),
    ("two point constraints on one particle", ["run", "{scene}"],
     scene(constraints=[dict(near=[0.5, 0.25], uy=0.0), dict(near=[0.5, 0.25], uy=1e-4)])),
    ("a point force outside the body", ["run", "{scene}"],
     scene(point_forces=[dict(near=[2.0, 0.25], F=[0.0, 1.0])])),
    ("gravity on a material of density 0", ["run", "{scene}"],
     scene(("materials", "steel", "density"), 0.0,
           body_forces=[dict(region="plate", gravity=[0.0, -9.81])])),
    ("no walls: free rigid modes", ["run", "{scene}"],
     scene(bcs=[dict(tag="right", type="traction", t=[1e6, 0.0])])),
    ("a disc on rollers under a torque (near-mechanism)", ["run", "{scene}"], DISC_ROLLERS),
    ("outputs.revolve in plane mode", ["run", "{scene}"], scene(outputs=dict(revolve=90))),
    ("a section on an unknown interface", ["run", "{scene}"],
     scene(sections=[dict(point=[0.5, 0.25], interface="a|b", side="a")])),
    ("--vtk with an empty path", ["run", "{scene}", "--vtk", ""], scene()),
    ("--vtk with a wrong suffix", ["run", "{scene}", "--vtk", "{tmp}/out.vtk"], scene()),
    ("--npz into a missing directory", ["run", "{scene}", "--npz", "{tmp}/no/out.npz"],
     scene()),
    ("--target-error nan", ["run", "{scene}", "--target-error", "nan"], scene()),
    ("--target-on sections, no sections", ["run", "{scene}", "--target-error", "1",
                                           "--target-on", "sections"], scene()),
    ("unknown section_error", ["run", "{scene}"], scene(("section_error",), "richardson")),
    ("unknown particle_stress", ["run", "{scene}"], scene(("particle_stress",), "smooth")),
    ("girkmann --size 0", ["girkmann", "--size", "0"], None),
    ("girkmann --size nan", ["girkmann", "--size", "nan"], None),
    ("girkmann --size -1", ["girkmann", "--size", "-1"], None),
    ("girkmann --layers 0", ["girkmann", "--layers", "0"], None),
    ("girkmann --junction-size 1e-9", ["girkmann", "--junction-size", "1e-9"], None),
    ("girkmann --size 1e-5", ["girkmann", "--size", "1e-5"], None),
    ("girkmann --vtk ''", ["girkmann", "--vtk", ""], None),
    ("girkmann --junction-size 0.1 --size 0.05", ["girkmann", "--junction-size", "0.1",
                                                  "--size", "0.05"], None),
    # issue 23, silent wrong answers
    ("3D section plane outside the body", ["run", "{scene}"],
     box(sections=[dict(name="out", point=[1.5, 0.05, 0.05], normal=[1, 0, 0])])),
    ("3D traction and pressure on one face", ["run", "{scene}"],
     box(bcs=BOX["bcs"] + [dict(tag="xmax", type="pressure", p=1e5)])),
    ("3D traction on a walled face", ["run", "{scene}"],
     box(bcs=BOX["bcs"] + [dict(tag="xmin", type="traction", t=[1.0, 0, 0])])),
    ("3D t = [0, true, 0]", ["run", "{scene}"], box(("bcs", 1, "t"), [0, True, 0])),
    ("3D traction 1e300", ["run", "{scene}"], box(("bcs", 1, "t"), [0, 1e300, 0])),
    ("3D point constraint near a point outside", ["run", "{scene}"],
     box(constraints=[dict(near=[2.0, 0.05, 0.05], ux=0.0)])),
    ("point constraint near a point outside", ["run", "{scene}"],
     scene(constraints=[dict(near=[2.0, 0.25], ux=0.0)])),
    ("solver.tol = 1", ["run", "{scene}"], scene(solver=dict(tol=1))),
    ("solver.tol = 1 in 3D", ["run", "{scene}"], box(solver=dict(tol=1))),
    ("traction 1e-300 (the answer underflows)", ["run", "{scene}"],
     scene(("bcs", 1, "t"), [1e-300, 0.0])),
    ("traction \"1e99 * 1e99\" (stresses beyond 1e100)", ["run", "{scene}"],
     scene(("bcs", 1, "t"), ["1e99 * 1e99", 0.0])),
    ("3D traction 1e-300 (the answer underflows)", ["run", "{scene}"],
     box(("bcs", 1, "t"), [0, 1e-300, 0])),
    # issue 23, never lose a file
    ("--npz onto the scene file itself", ["run", "{scene}", "--npz", "{scene}"],
     ("scene.npz", scene())),
    ("[outputs] npz naming the scene file", ["run", "{scene}"],
     ("scene.npz", scene(outputs=dict(npz="{tmp}/scene.npz")))),
    ("3D --vtk onto the scene file itself", ["run", "{scene}", "--vtk", "{scene}"],
     ("scene.vtu", box())),
    # issue 23, tracebacks and unclear messages
    ("pressure \"(-2) ** 0.5\" (a complex number)", ["run", "{scene}"],
     scene(bcs=[PLATE["bcs"][0], dict(tag="right", type="pressure", p="(-2) ** 0.5")])),
    ("traction \"10.0 ** 400\" (overflow)", ["run", "{scene}"],
     scene(("bcs", 1, "t"), ["10.0 ** 400", 0.0])),
    ("an expression of 1201 characters", ["run", "{scene}"],
     scene(("bcs", 1, "t"), ["x" + "**x" * 400, 0.0])),
    ("revolve.angle = 1e-9", ["run", "{scene}"], REVOLVE.replace("angle = 5", "angle = 1e-09")),
    ("girkmann --sector 1e-6", ["girkmann", "--sector", "1e-6"], None),
    ("3D box smaller than h", ["run", "{scene}"], box(("box", "seeding", "h"), 2.0)),
    ("3D box seed = -1", ["run", "{scene}"],
     box(("box", "seeding"), dict(type="random", h=0.05, seed=-1))),
    ("3D duplicate wall names its bcs index", ["run", "{scene}"],
     box(bcs=[BOX["bcs"][1], BOX["bcs"][0], dict(tag="xmin", type="roller")])),
    ("a roller on the axis of a revolve", ["run", "{scene}"],
     REVOLVE.replace('tag = "right"\ntype = "pressure"\np = 1000000.0',
                     'tag = "left"\ntype = "roller"')),
    ("girkmann --write-scene into a missing folder",
     ["girkmann", "--write-scene", "{tmp}/no/g.toml"], None),
    ("girkmann --write-scene onto a folder", ["girkmann", "--write-scene", "{tmp}"], None),
    ("girkmann --write-scene ''", ["girkmann", "--write-scene", ""], None),
    # issue 23, 3D refusals up front
    ("3D box h = 1e-3", ["run", "{scene}"],
     box(("box", "hi"), [1, 1, 1], **{}).replace("h = 0.05", "h = 0.001")),
    ("3D box lloyd = 1e8", ["run", "{scene}"],
     box(("box", "seeding"), dict(type="random", h=0.05, lloyd=10**8))),
    ("3D box lloyd = 10000 (time)", ["run", "{scene}"],
     box(box=dict(BOX["box"], hi=[1, 1, 1],
                  seeding=dict(type="random", h=0.05, lloyd=10000)))),
    ("extrude.layers = 1e9", ["run", "{scene}"], EXTRUDE.replace("layers = 4", "layers = 1000000000")),
    ("extrude of a 2D section at h = 1e-4", ["run", "{scene}"],
     EXTRUDE.replace("h = 0.1", "h = 0.0001")),
    ("revolve at h = 1e-4", ["run", "{scene}"], REVOLVE.replace("h = 0.1", "h = 0.0001")),
    ("girkmann --sector 5 --size 2e-4 --junction-size 2e-4",
     ["girkmann", "--sector", "5", "--size", "2e-4", "--junction-size", "2e-4"], None),
    ("3D box 1 x 1 x 1e-6", ["run", "{scene}"],
     box(("box", "hi"), [1, 1, 1e-6]).replace("h = 0.05", "h = 0.1")),
    ("3D box to 1e300", ["run", "{scene}"], box(("box", "hi"), [1e300, 1, 1])),
]


def normalise(text, tmp):
    """Machine-independent message: the scratch directory, the available memory."""
    text = text.replace(str(tmp), "<tmp>")
    text = re.sub(r"this machine has [\d.]+ [KMGT]?B available",
                  "this machine has <available> available", text)
    return text


def run_row(argv, text, tmp):
    from dem_static.cli import main
    path = tmp / "scene.toml"
    if isinstance(text, tuple):          # (file name, text): a scene under another name
        path, text = tmp / text[0], text[1]
    if isinstance(text, str):
        text = text.replace("{tmp}", str(tmp))
    if text == "BIG":
        with open(tmp / "big.toml", "wb") as fh:
            fh.truncate(20_000_000)
    elif text == "POLYGON":
        t = np.linspace(0, 2 * np.pi, 100_001, endpoint=False)
        pts = np.round(np.stack([np.cos(t), np.sin(t)], 1), 6).tolist()
        path.write_text(scene(regions=seeding(dict(type="lattice", h=0.1), polygon=pts,
                                              tags="rim"), bcs=[]))
    elif isinstance(text, bytes):
        path.write_bytes(text)
    elif text is not None:
        path.write_text(text)
    args = [a.replace("{scene}", str(path)).replace("{tmp}", str(tmp)) for a in argv]
    err, out = io.StringIO(), io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
        code = main(args + ["--quiet"])
    lines = [line for line in err.getvalue().splitlines() if line.strip()]
    return code, lines, out.getvalue()


def render(rows) -> str:
    head = ["# Bad inputs and what the command line says", "",
            "Produced by `tests/test_bad_inputs.py` (which fails when a row's behaviour "
            "changes; regenerate with `DEM_STATIC_WRITE_BAD_INPUTS=1 python3 -m pytest "
            "tests/test_bad_inputs.py`). Every row is one line on stderr and exit status 2, "
            "nothing on stdout, no traceback; `<tmp>` is a scratch directory and "
            "`<available>` this machine's available memory.", "",
            "| # | input | command | exit | message |", "|---|---|---|---|---|"]
    body = []
    for k, (what, argv, code, message) in enumerate(rows, 1):
        cmd = "dem-static " + " ".join(a if a else "''" for a in argv)
        cmd = cmd.replace("{scene}", "SCENE.toml").replace("{tmp}", "<tmp>")
        message = message.replace("|", "\\|")
        body.append(f"| {k} | {what} | `{cmd}` | {code} | {message} |")
    return "\n".join(head + body) + "\n"


def test_bad_inputs_table(tmp_path):
    rows = []
    for k, (what, argv, text) in enumerate(ROWS):
        tmp = tmp_path / f"r{k}"
        tmp.mkdir()
        code, lines, out = run_row(argv, text, tmp)
        assert code == 2 and len(lines) == 1 and out == "", (what, code, lines)
        assert "Traceback" not in lines[0]
        shown = argv if not isinstance(text, tuple) else \
            [a.replace("{scene}", text[0]) for a in argv]     # a scene under another name
        rows.append((what, shown, code, normalise(lines[0], tmp)))
    assert len(rows) >= 40
    table = render(rows)
    if os.environ.get("DEM_STATIC_WRITE_BAD_INPUTS"):
        TABLE.write_text(table)
    old = TABLE.read_text().splitlines() if TABLE.exists() else []
    new = table.splitlines()
    changed = [n for o, n in zip(old, new) if o != n] + new[len(old):]
    assert not changed, "rows changed (regenerate docs/bad-inputs.md if intended):\n" + \
        "\n".join(changed)

"""The import structure: data flows one way, layer by layer, and nothing imports back up.

Every import of the product (``meshing``, ``dem_static``), also those inside functions, is
read with :mod:`ast`. Run ``python3 tests/test_architecture.py`` to print the layers and the
module graph."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

# bottom to top; a module may import only modules of its own layer or below
LAYERS = [
    ("set-up (standard library only)", ["dem_static.setup_venv"]),
    ("meshing", ["meshing.ragged", "meshing._timer", "meshing.sizefield", "meshing.points",
                 "meshing.curves",
                 "meshing.geometry"]),
    ("meshing: Voronoi", ["meshing._tiles", "meshing.voronoi", "meshing.tessellation"]),
    ("meshing: seeds and tessellate", ["meshing.seeding", "meshing.conform", "meshing"]),
    ("meshing: 3D", ["meshing.solid"]),
    ("errors and materials", ["dem_static.errors", "dem_static.materials"]),
    ("kinematics (geometry)", ["dem_static.operators", "dem_static.walls", "dem_static.rigid"]),
    ("laws", ["dem_static.laws"]),
    ("model", ["dem_static.model", "dem_static.solid.model", "dem_static.solid.operators",
               "dem_static.solid.testing"]),
    ("assembly and matrix-free forces", ["dem_static.assembly", "dem_static.forces",
                                         "dem_static.solid.assembly", "dem_static.solid.forces"]),
    ("problem", ["dem_static.problem", "dem_static.constraints", "dem_static.limits",
                 "dem_static.costs",
                 "dem_static.solid"]),
    ("solver backends", ["dem_static.solvers"]),
    ("post-processing", ["dem_static.post", "dem_static.recovery", "dem_static.solid.post"]),
    ("export", ["dem_static.vtkxml", "dem_static.export", "dem_static.solid.export"]),
    ("scene runner", ["dem_static.scene"]),
    ("gallery, verify, plots", ["dem_static.gallery", "dem_static.verify", "dem_static.plots",
                                 "dem_static.pictures"]),
    ("command line and facade", ["dem_static.cli", "dem_static.__main__", "dem_static"]),
]


def modules():
    """{module name: file} of the product."""
    out = {}
    for pkg in ("meshing", "dem_static"):
        for f in sorted((ROOT / pkg).rglob("*.py")):
            parts = list(f.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join(parts)] = f
    return out


def imports(name, path):
    """Product modules imported anywhere in ``path`` (absolute names)."""
    tree = ast.parse(path.read_text())
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[:len(base) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module
            if node.module:                  # "from . import x" imports x, not the package
                found.add(mod)
            found |= {f"{mod}.{a.name}" for a in node.names}
    return {m for m in found if m.split(".")[0] in ("meshing", "dem_static", "verification")}


def graph():
    mods = modules()
    return {name: {m for m in imports(name, path) if m in mods and m != name}
            for name, path in mods.items()}


def layer_of(name):
    best = None
    for k, (_, prefixes) in enumerate(LAYERS):
        for p in prefixes:
            if name == p or name.startswith(p + "."):
                if best is None or len(p) > best[1]:
                    best = (k, len(p))
    return None if best is None else best[0]


def test_the_product_imports_nothing_from_verification():
    bad = [(n, m) for n, p in modules().items() for m in imports(n, p)
           if m.startswith("verification")]
    assert bad == []


def test_every_module_has_a_layer_and_no_import_runs_back_up():
    g = graph()
    assert [n for n in g if layer_of(n) is None] == []
    upward = sorted((a, b) for a, deps in g.items() for b in deps if layer_of(b) > layer_of(a))
    assert upward == []


def test_no_import_cycle():
    g = graph()
    index, low, stack, on, cycles = {}, {}, [], set(), []

    def visit(v):                                  # Tarjan's strongly connected components
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in g[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                cycles.append(sorted(comp))
    for v in g:
        if v not in index:
            visit(v)
    assert cycles == []


if __name__ == "__main__":
    g = graph()
    for k, (title, _) in enumerate(LAYERS):
        names = sorted(n for n in g if layer_of(n) == k)
        print(f"{k:2d} {title}: {', '.join(names)}")
    print(f"{len(g)} modules, {sum(len(d) for d in g.values())} imports")

"""A gallery of standard problems, shared by the command line, the tests and the studies.

- :mod:`.lattices`: closed-form and meshed blocks, the block problem, patch-test helpers;
- :mod:`.girkmann`: the Girkmann benchmark (shell on a stiffening ring), its scene and Q, M;
- the example scenes ``patch``, ``patch_affine``, ``lame``, ``cantilever``, ``beam3d`` (TOML files
  shipped with the package): :func:`scene` reads one as a dict, :func:`scene_path` locates it.

>>> sorted(SCENES)
['beam3d', 'cantilever', 'lame', 'patch', 'patch_affine']
>>> scene("lame")["mode"]
'axisymmetric'
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

SCENES = ("beam3d", "cantilever", "lame", "patch", "patch_affine")


def scene_path(name: str) -> Path:
    """Path of the example scene ``name`` (in the installed package)."""
    if name not in SCENES:
        raise KeyError(f"unknown example scene {name!r}; the gallery has {', '.join(SCENES)}")
    return Path(str(resources.files(__package__) / "scenes" / f"{name}.toml"))


def scene(name: str) -> dict:
    """The example scene ``name`` as a dict (a fresh copy each call)."""
    from ..scene import load_scene
    return load_scene(scene_path(name))

"""The validated scene: :class:`SceneSpec` (geometry objects plus plain condition lists) and
the reading of TOML files."""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import SceneError
from .validate import unique


@dataclass(eq=False)


class SceneSpec:
    """A validated scene: meshing and model objects plus plain lists of conditions."""

    source: str
    title: str
    mode: str
    thickness: float
    beta: float
    hoop: str
    volumetric: str
    materials: dict            # material name -> Material
    region_material: dict      # region name -> Material
    scene: Any                 # meshing.Scene
    size: Any                  # meshing.SizeField or None
    chord_tol: float | None
    bcs: list
    body_forces: list
    constraints: list
    point_forces: list
    sections: list
    outputs: dict
    solver: dict
    data: dict = field(repr=False, default_factory=dict)
    section_error: str = "extrapolation"     # or "none" (dem_static/scene/extrapolate.py)
    particle_stress: str = "love_weber"      # or "recovered" (dem_static.recovery.seed_stress)

    @property
    def tags(self) -> list[str]:
        """Outer edge tags (the ones boundary conditions may name), in scene order."""
        return unique([se.tag for se in self.scene.edges if not se.is_interface])

    @property
    def interfaces(self) -> list[str]:
        return unique([se.tag for se in self.scene.edges if se.is_interface])

    @property
    def region_names(self) -> list[str]:
        return [r.name for r in self.scene.regions]

MAX_SCENE_BYTES = 10_000_000     # a scene file is text: larger is refused before reading


def load_scene(path, max_bytes: int = MAX_SCENE_BYTES) -> dict:
    """Read a TOML scene file into a dict.

    The file must be a regular file of at most ``max_bytes`` bytes (not a device, pipe or
    directory: ``/dev/zero`` is refused before a byte is read), UTF-8 encoded; every failure
    is a :class:`SceneError` naming the file."""
    import os
    import stat
    path = Path(path)
    name = str(path)
    try:
        with open(path, "rb") as fh:
            info = os.fstat(fh.fileno())
            if stat.S_ISDIR(info.st_mode):
                raise SceneError(f"{name}: is a directory, not a scene file")
            if not stat.S_ISREG(info.st_mode):
                raise SceneError(f"{name}: not a regular file (a device or a pipe); give a "
                                 f"TOML scene file")
            if info.st_size > max_bytes:
                raise SceneError(f"{name}: {info.st_size} bytes, more than the limit of "
                                 f"{max_bytes} for a scene file (is it a scene?)")
            raw = fh.read(max_bytes + 1)
    except FileNotFoundError:
        raise SceneError(f"{name}: no such scene file") from None
    except IsADirectoryError:
        raise SceneError(f"{name}: is a directory, not a scene file") from None
    except OSError as error:
        raise SceneError(f"{name}: cannot read the scene file ({error.strerror})") from None
    if len(raw) > max_bytes:
        raise SceneError(f"{name}: more than the limit of {max_bytes} bytes for a scene file")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as error:
        line = raw[:error.start].count(b"\n") + 1
        raise SceneError(f"{name}: not UTF-8 text (byte {error.start}, line {line}); save the "
                         f"scene as UTF-8") from None
    if text.startswith("\ufeff"):          # a UTF-8 byte-order mark (some editors write one)
        text = text[1:]
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise SceneError(f"{name}: TOML syntax error: {error}") from None
    except RecursionError:
        raise SceneError(f"{name}: TOML nested too deeply") from None


def dump_toml(data: dict) -> str:
    """A scene dict as TOML text that :func:`load_scene` reads back to the same dict
    (tables for dicts, arrays of tables for lists of dicts, inline tables deeper down)."""
    import json

    def value(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, (int, float)):
            return repr(v)
        if isinstance(v, str):
            return json.dumps(v)
        if isinstance(v, dict):
            return "{" + ", ".join(f"{k} = {value(x)}" for k, x in v.items()) + "}"
        return "[" + ", ".join(value(x) for x in v) + "]"

    def table(d, name, lines):
        plain = {k: v for k, v in d.items() if not _is_table(v)}
        if name:
            lines.append(name)
        lines.extend(f"{k} = {value(v)}" for k, v in plain.items())
        for k, v in d.items():
            if isinstance(v, dict):
                lines.append("")
                table(v, f"[{_dotted(name, k)}]", lines)
            elif _is_table(v):
                for item in v:
                    lines.append("")
                    table(item, f"[[{_dotted(name, k)}]]", lines)

    lines: list[str] = []
    table(data, "", lines)
    return "\n".join(lines) + "\n"


def _is_table(v) -> bool:
    return isinstance(v, dict) or (isinstance(v, list) and bool(v)
                                   and all(isinstance(x, dict) for x in v))


def _dotted(name, key) -> str:
    base = name.strip("[]")
    return f"{base}.{key}" if base else key

"""Small validators of scene values: each returns the checked value or raises
:class:`~dem_static.errors.SceneError` with one line naming the key path and its value."""

from __future__ import annotations

import difflib
import math

import numpy as np

from ..errors import SceneError
from ..limits import CAPS


MAX_REPR = 80        # characters of a value quoted in a message


def fmt(value) -> str:
    """The value as quoted in a message: repr, shortened past :data:`MAX_REPR` characters
    (an integer by its number of digits, a list by its first items and length; a numpy
    scalar as the plain number)."""
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) >= 10**20:
        return f"<an integer of {len(str(abs(value)))} digits>"
    text = repr(value)
    if len(text) <= MAX_REPR:
        return text
    size = f", {len(value)} items" if isinstance(value, (list, dict, tuple)) else ""
    return f"{text[:MAX_REPR - 20]}...{size}"

def err(path: str, value, problem: str) -> SceneError:
    return SceneError(f"{path} = {fmt(value)}: {problem}")

def keys(table, path: str, required=(), optional=()) -> dict:
    """Check that ``table`` is a table with the ``required`` keys and no unknown keys."""
    if not isinstance(table, dict):
        raise err(path, table, "must be a table")
    allowed = unique(list(required) + list(optional))
    for key in table:
        if key not in allowed:
            close = difflib.get_close_matches(str(key), allowed, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise SceneError(f"{join(path, key)}: unknown key{hint}; allowed: "
                             f"{', '.join(allowed)}")
    for key in required:
        if key not in table:
            raise SceneError(f"{join(path, key)}: missing")
    return table

def join(path: str, key) -> str:
    if isinstance(key, int):
        return f"{path}[{key}]"
    return f"{path}.{key}" if path else str(key)

def number(value, path: str, lo=None, hi=None, lo_open=False, hi_open=False,
            integer=False) -> float:
    """A finite number (bools are not numbers; numpy's integer and floating scalars are)
    within optional bounds."""
    if isinstance(value, (np.integer, np.floating)) and not isinstance(value, np.bool_):
        value = int(value) if isinstance(value, np.integer) else float(value)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise err(path, value, "must be a number")
    if isinstance(value, int) and abs(value) > CAPS["magnitude"]:
        raise err(path, value, f"too large (at most {CAPS['magnitude']:.0e} in magnitude)")
    if not math.isfinite(value):
        raise err(path, value, "must be finite")
    if abs(value) > CAPS["magnitude"]:
        raise err(path, value, f"out of range: at most {CAPS['magnitude']:.0e} in magnitude "
                               f"(change the units?)")
    if lo == 0 and lo_open and 0 < value < 1 / CAPS["magnitude"]:   # a modulus, a spacing
        raise err(path, value, f"out of range: a positive quantity must be at least "
                               f"{1 / CAPS['magnitude']:.0e} (change the units?)")
    if integer and int(value) != value:
        raise err(path, value, "must be an integer")
    bad_lo = lo is not None and (value <= lo if lo_open else value < lo)
    bad_hi = hi is not None and (value >= hi if hi_open else value > hi)
    if bad_lo or bad_hi:
        if lo is not None and hi is not None:
            interval = f"{'(' if lo_open else '['}{lo}, {hi}{')' if hi_open else ']'}"
            raise err(path, value, f"must be in {interval}")
        if lo is not None:
            raise err(path, value, f"must be {'>' if lo_open else '>='} {lo}")
        raise err(path, value, f"must be {'<' if hi_open else '<='} {hi}")
    return int(value) if integer else float(value)

def string(value, path: str, choices=None) -> str:
    if not isinstance(value, str) or not value:
        raise err(path, value, "must be a non-empty string")
    if choices is not None and value not in choices:
        raise err(path, value, f"must be one of {', '.join(choices)}")
    return value

def boolean(value, path: str) -> bool:
    if not isinstance(value, bool):
        raise err(path, value, "must be true or false")
    return value

def vector(value, path: str, n=2) -> np.ndarray:
    if not isinstance(value, list) or len(value) != n:
        raise err(path, value, f"must be a list of {n} numbers")
    return np.array([number(v, join(path, k)) for k, v in enumerate(value)])

def matrix(value, path: str) -> np.ndarray:
    if not isinstance(value, list) or len(value) != 2:
        raise err(path, value, "must be a 2x2 matrix [[a, b], [c, d]]")
    return np.stack([vector(row, join(path, k)) for k, row in enumerate(value)])

def points(value, path: str, minimum=2) -> np.ndarray:
    if not isinstance(value, list) or len(value) < minimum:
        raise err(path, value, f"must be a list of at least {minimum} points [x, y]")
    count(value, path, "polygon_points")
    if all(type(p) is list and len(p) == 2 and type(p[0]) in (int, float)
           and type(p[1]) in (int, float) for p in value):
        arr = np.array(value, dtype=float)      # numbers all: the checks at once
        bad = ~np.isfinite(arr) | (np.abs(arr) > CAPS["magnitude"])
        if not bad.any():
            return arr
        k = int(np.flatnonzero(bad.any(1))[0])
        return np.stack([vector(value[k], join(path, k))])      # raises, naming the point
    return np.stack([vector(p, join(path, k)) for k, p in enumerate(value)])

def tables(value, path: str, cap: str = "conditions") -> list:
    if not isinstance(value, list):
        raise err(path, value, "must be an array of tables")
    count(value, path, cap)
    return value


def count(items, path: str, cap: str) -> None:
    """Refuse a list longer than ``CAPS[cap]`` (:data:`dem_static.limits.CAPS`)."""
    if len(items) > CAPS[cap]:
        raise SceneError(f"{path}: {len(items)} items, more than the limit of {CAPS[cap]}")

def unique(items):
    return list(dict.fromkeys(items))

"""Safe expressions of the coordinates for scene values (tractions, pressures).

A scene may give a traction component or a pressure as a string such as ``"1e6 * y"`` or
``"1e5 * (1 - x / 2)"``. The string is parsed with :mod:`ast` and checked against a small
whitelist; it is never passed to ``eval``. Allowed:

- numbers, the coordinates ``x, y`` (``r, z`` in axisymmetric mode, ``x, y, z`` in 3D
  scenes) and the constant ``pi``;
- the operators ``+ - * / **`` and unary ``-`` / ``+``;
- the functions ``sqrt, sin, cos, tan, exp, log, abs, atan2, hypot`` of numpy.

The result is a vectorised function of the points (n, d) -> (n,), d = len(names).

>>> f = compile_expression("1e5 * (1 - x / 2)", "bcs[0].p")
>>> import numpy as np
>>> f(np.array([[0.0, 0.0], [2.0, 1.0]])).tolist()
[100000.0, 0.0]
>>> compile_expression("__import__('os')", "bcs[0].p")
Traceback (most recent call last):
...
dem_static.errors.SceneError: bcs[0].p: "__import__('os')": function '__import__' is not allowed (allowed: abs, atan2, cos, exp, hypot, log, sin, sqrt, tan)
"""

from __future__ import annotations

import ast
import operator

import numpy as np

from ..errors import SceneError

FUNCTIONS = {"sqrt": np.sqrt, "sin": np.sin, "cos": np.cos, "tan": np.tan, "exp": np.exp,
             "log": np.log, "abs": np.abs, "atan2": np.arctan2, "hypot": np.hypot}
CONSTANTS = {"pi": np.pi}
BINARY = {ast.Add: np.add, ast.Sub: np.subtract, ast.Mult: np.multiply,
          ast.Div: np.divide, ast.Pow: np.power}      # numpy's: inf / nan, never complex
MAX_LENGTH = 1000      # characters of an expression (deeper nesting than Python's parser allows
                       # is refused too)
UNARY = {ast.USub: operator.neg, ast.UAdd: operator.pos}
_OP_NAMES = {ast.Mod: "%", ast.FloorDiv: "//", ast.MatMult: "@", ast.BitAnd: "&",
             ast.BitOr: "|", ast.BitXor: "^", ast.LShift: "<<", ast.RShift: ">>",
             ast.Not: "not", ast.Invert: "~"}


def coordinate_names(mode: str) -> tuple[str, ...]:
    """The names of the coordinates: (r, z) in axisymmetric mode, (x, y, z) in 3D
    (``mode = "3d"``), else (x, y)."""
    return {"axisymmetric": ("r", "z"), "3d": ("x", "y", "z")}.get(mode, ("x", "y"))


def compile_expression(text: str, path: str, names: tuple[str, ...] = ("x", "y")):
    """The expression ``text`` as a function of points (n, d) -> (n,) values, the columns
    of the points named by ``names`` (d = len(names)).

    Raises :class:`SceneError` naming ``path``, the expression and the offending token.
    """
    if not isinstance(text, str) or not text.strip():
        raise SceneError(f"{path}: {text!r}: an expression must be a non-empty string")

    def fail(why):
        shown = text if len(text) <= 80 else f"{text[:60]}... ({len(text)} characters)"
        return SceneError(f'{path}: "{shown}": {why}')

    if len(text) > MAX_LENGTH:
        raise fail(f"longer than the limit of {MAX_LENGTH} characters")
    names = tuple(names)
    listed = ", ".join(names)
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as error:
        raise fail(f"syntax error at column {error.offset or 0}") from None
    except (RecursionError, MemoryError):
        raise fail("nested too deeply") from None

    def build(node):
        if isinstance(node, ast.Constant):
            if isinstance(node.value, bool) or not isinstance(node.value, (int, float)):
                raise fail(f"constant {node.value!r} is not a number")
            if isinstance(node.value, int) and abs(node.value) > 10**300:
                raise fail(f"constant of {len(str(abs(node.value)))} digits is too large")
            v = np.float64(node.value)
            return lambda P: v
        if isinstance(node, ast.Name):
            if node.id in names:
                k = names.index(node.id)
                return lambda P: P[k]
            if node.id in CONSTANTS:
                c = CONSTANTS[node.id]
                return lambda P: c
            raise fail(f"unknown name {node.id!r} (allowed: {listed}, pi)")
        if isinstance(node, ast.BinOp):
            op = BINARY.get(type(node.op))
            if op is None:
                raise fail(f"operator {_OP_NAMES.get(type(node.op), type(node.op).__name__)!r}"
                           f" is not allowed (allowed: + - * / **)")
            a, b = build(node.left), build(node.right)
            return lambda P: op(a(P), b(P))
        if isinstance(node, ast.UnaryOp):
            op = UNARY.get(type(node.op))
            if op is None:
                raise fail(f"operator {_OP_NAMES.get(type(node.op), type(node.op).__name__)!r}"
                           f" is not allowed")
            a = build(node.operand)
            return lambda P: op(a(P))
        if isinstance(node, ast.Call):
            fname = node.func.id if isinstance(node.func, ast.Name) else ast.unparse(node.func)
            if not isinstance(node.func, ast.Name) or fname not in FUNCTIONS:
                raise fail(f"function {fname!r} is not allowed (allowed: "
                           f"{', '.join(sorted(FUNCTIONS))})")
            if node.keywords:
                raise fail(f"function {fname!r} takes no keyword arguments")
            nargs = 2 if fname in ("atan2", "hypot") else 1
            if len(node.args) != nargs:
                raise fail(f"function {fname!r} takes {nargs} argument(s), got "
                           f"{len(node.args)}")
            fn, args = FUNCTIONS[fname], [build(a) for a in node.args]
            return lambda P: fn(*(a(P) for a in args))
        token = ast.get_source_segment(text.strip(), node) or type(node).__name__
        raise fail(f"{token!r} is not allowed (numbers, {listed}, pi, "
                   f"+ - * / **, and {', '.join(sorted(FUNCTIONS))})")

    try:
        body = build(tree.body)
    except RecursionError:
        raise fail("nested too deeply") from None

    def evaluate(points):
        p = np.atleast_2d(np.asarray(points, float))
        try:
            with np.errstate(all="ignore"):
                out = np.broadcast_to(np.asarray(body([p[:, k] for k in range(len(names))]),
                                                 float), (len(p),))
        except RecursionError:
            raise fail("nested too deeply") from None
        if not np.all(np.isfinite(out)):
            bad = p[~np.isfinite(out)][0]
            at = ", ".join(f"{name} = {v:.6g}" for name, v in zip(names, bad))
            raise fail(f"is not finite (or not real) at {at} (an overflow, a division by zero, "
                       f"or the root or log of a negative number?)")
        return out.copy()

    evaluate.text = text
    return evaluate


def is_expression(value) -> bool:
    return isinstance(value, str)


def scalar_field(value, path, names):
    """A number stays a float; a string becomes a compiled expression."""
    return compile_expression(value, path, names) if is_expression(value) else value


def vector_field(values, path, names):
    """A list of d numbers or expressions: a d-vector, or a function (n, d) -> (n, d)."""
    fs = [compile_expression(v, f"{path}[{k}]", names) if is_expression(v) else float(v)
          for k, v in enumerate(values)]
    if not any(callable(f) for f in fs):
        return np.array(fs, float)

    def evaluate(points):
        n = len(np.atleast_2d(points))
        return np.stack([f(points) if callable(f) else np.full(n, f) for f in fs], 1)
    return evaluate

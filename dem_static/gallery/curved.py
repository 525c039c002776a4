"""Scenes with curved boundaries and known answers, as scene dicts (shared by ``dem-static
verify``, the tests and verification/curved_study.py).

- :func:`lame_quarter`: the Lamé cylinder in plane strain, a quarter annulus a = 1, b = 2 m
  with rollers on the symmetry lines and internal pressure p;
- :func:`lame_axisymmetric`: the same cylinder as an (r, z) slice between rollers;
- :func:`kirsch`: a quarter plate with a circular hole under remote uniaxial tension, the
  exact infinite-plate (Kirsch) tractions applied on its outer edges as expressions.

Stresses: :func:`lame_stress` (sigma_rr, sigma_tt), :func:`kirsch_stress` (Cartesian).
"""

from __future__ import annotations

import numpy as np

A, B, P = 1.0, 2.0, 10e6            # Lamé radii (m) and pressure (Pa)
E, NU = 200e9, 0.3

# Size fields that follow the stress gradient, (h_far, h_near, rate): h = h_near + rate * d
# grows with the distance d from the inner arc / the hole about as slowly as |grad sigma|
# falls, so that no full-size cell sits where the gradient is still near its peak (the
# largest particle stress error of a cell is ~0.3 h |grad sigma| on Lloyd cells,
# verification/graded_study.py). Both are meant for GRADED_LLOYD Lloyd iterations (10
# leave the Kirsch cells irregular enough to double the largest error). KIRSCH_GRADING keeps
# h |grad sigma| below ~0.055 s0 (per m) and lets the far field, where the gradient has
# fallen a hundredfold, coarsen to 0.05 m. ``scaled(g, k)`` is the same field k times finer.
LAME_GRADING = (0.06, 0.0105, 0.05)       # ~3 400 particles
KIRSCH_GRADING = (0.05, 0.0006, 0.06)     # ~6 700 particles
GRADED_LLOYD = 40


def scaled(grading, k):
    """The size field ``grading`` = (h_far, h_near, rate) made k times finer everywhere."""
    h_far, h_near, rate = grading
    return h_far / k, h_near / k, rate / k


def _seeding(kind, h_far, h_near, edge, rate=0.25, lloyd=10, seed=0):
    h = {"h_far": h_far, "refinements": [{"edge": edge, "h": h_near, "rate": rate}]} \
        if h_near is not None and h_near < h_far else h_far
    if kind == "layered":
        raise ValueError("use lame_quarter(layers=...) for layered seeding")
    return {"type": kind, "h": h, "lloyd": lloyd, "seed": seed}


def lame_quarter(h_far=0.1, h_near=None, seeding="conforming", nu=NU, layers=None,
                 chord_tol=None, lloyd=10, rate=0.25, seed=0) -> dict:
    """Plane-strain quarter annulus a <= r <= b, 0 <= phi <= 90 deg, pressure P inside.

    ``seeding``: "conforming", "random" (graded towards the inner arc when ``h_near``: h =
    h_near + rate * distance, at most h_far; ``seed`` of the random seeds) or "layered"
    (``layers`` layers between the arcs, columns of spacing ``h_far``)."""
    if seeding == "layered":
        sd = {"type": "layered", "layers": layers or max(1, round((B - A) / h_far)),
              "h": h_far, "sides": [1, 3]}
    else:
        sd = _seeding(seeding, h_far, h_near, "inner", rate=rate, lloyd=lloyd, seed=seed)
    d = {"mode": "plane_strain", "title": "lame quarter",
         "materials": {"steel": {"E": E, "nu": nu}},
         "regions": [{"name": "wall", "material": "steel", "seeding": sd, "boundary": [
             {"type": "segment", "start": [A, 0.0], "end": [B, 0.0], "tag": "bottom"},
             {"type": "arc", "center": [0.0, 0.0], "radius": B, "start_deg": 0.0,
              "end_deg": 90.0, "tag": "outer"},
             {"type": "segment", "start": [0.0, B], "end": [0.0, A], "tag": "left"},
             {"type": "arc", "center": [0.0, 0.0], "radius": A, "start_deg": 90.0,
              "end_deg": 0.0, "tag": "inner"}]}],
         "bcs": [{"tag": "bottom", "type": "roller"}, {"tag": "left", "type": "roller"},
                 {"tag": "inner", "type": "pressure", "p": P}]}
    if chord_tol is not None:
        d["chord_tol"] = chord_tol
    return d


def lame_axisymmetric(h_far=0.1, h_near=None, seeding="conforming", nu=NU, lloyd=10,
                      rate=0.25, seed=0) -> dict:
    """The (r, z) slice [a, b] x [0, 0.5] between rollers, pressure P on r = a (graded as in
    :func:`lame_quarter`)."""
    return {"mode": "axisymmetric", "title": "lame axisymmetric",
            "materials": {"steel": {"E": E, "nu": nu}},
            "regions": [{"name": "wall", "material": "steel", "rectangle": [A, 0.0, B, 0.5],
                         "tags": ["bottom", "outer", "top", "inner"],
                         "seeding": _seeding(seeding, h_far, h_near, "inner", rate=rate,
                                             lloyd=lloyd, seed=seed)}],
            "bcs": [{"tag": "bottom", "type": "roller"}, {"tag": "top", "type": "roller"},
                    {"tag": "inner", "type": "pressure", "p": P}]}


def lame_stress(x) -> tuple[np.ndarray, np.ndarray]:
    """(sigma_rr, sigma_tt) of the Lamé cylinder at points x (r = |x| in plane, x[:, 0] in
    axisymmetric use: pass the radii as x[:, 0] with x[:, 1] = 0)."""
    r = np.hypot(*np.atleast_2d(x).T)
    c = P * A * A / (B * B - A * A)
    return c * (1 - B * B / r**2), c * (1 + B * B / r**2)


def polar_to_xy(x, srr, stt) -> np.ndarray:
    """(N, 3) Cartesian [sxx, syy, sxy] at points x (in plane, about the origin) of the polar
    stresses sigma_rr, sigma_tt (no shear sigma_rt)."""
    r = np.hypot(*np.atleast_2d(x).T)
    c, s = x[:, 0] / r, x[:, 1] / r
    return np.column_stack([srr * c * c + stt * s * s, srr * s * s + stt * c * c,
                            (srr - stt) * c * s])


def lame_stress_xy(x) -> np.ndarray:
    """(N, 3) Cartesian [sxx, syy, sxy] of the plane Lamé cylinder at points x."""
    return polar_to_xy(x, *lame_stress(x))


HOLE, SIDE, S0 = 0.1, 1.0, 1e6     # hole radius, plate half-width (m), remote stress (Pa)

_KIRSCH = {   # Cartesian Kirsch field, remote sigma_xx = S0, hole radius HOLE at the origin
    "sxx": "{s} * (1 - {a}**2 / (x*x + y*y) * (1.5 * cos(2 * atan2(y, x)) + cos(4 * atan2(y, x)))"
           " + 1.5 * {a}**4 / (x*x + y*y)**2 * cos(4 * atan2(y, x)))",
    "syy": "{s} * (-{a}**2 / (x*x + y*y) * (0.5 * cos(2 * atan2(y, x)) - cos(4 * atan2(y, x)))"
           " - 1.5 * {a}**4 / (x*x + y*y)**2 * cos(4 * atan2(y, x)))",
    "sxy": "{s} * (-{a}**2 / (x*x + y*y) * (0.5 * sin(2 * atan2(y, x)) + sin(4 * atan2(y, x)))"
           " + 1.5 * {a}**4 / (x*x + y*y)**2 * sin(4 * atan2(y, x)))",
}


def kirsch_expressions(a=HOLE, s=S0) -> dict:
    return {k: v.format(a=repr(a), s=repr(s)) for k, v in _KIRSCH.items()}


def kirsch(h_far=0.05, h_near=0.01, seeding="conforming", nu=NU, rate=0.25, lloyd=10,
           seed=0) -> dict:
    """Quarter plate [0, SIDE]^2 minus the hole r < HOLE: rollers on x = 0 and y = 0, the
    exact Kirsch tractions on x = SIDE and y = SIDE (expressions), free hole; plane strain.
    Graded towards the hole when ``h_near``: h = h_near + rate * distance, at most h_far."""
    k = kirsch_expressions()
    sd = _seeding(seeding, h_far, h_near, "hole", rate=rate, lloyd=lloyd, seed=seed)
    return {"mode": "plane_strain", "title": "kirsch",
            "materials": {"steel": {"E": E, "nu": nu}},
            "regions": [{"name": "plate", "material": "steel", "seeding": sd, "boundary": [
                {"type": "segment", "start": [HOLE, 0.0], "end": [SIDE, 0.0], "tag": "bottom"},
                {"type": "segment", "start": [SIDE, 0.0], "end": [SIDE, SIDE], "tag": "right"},
                {"type": "segment", "start": [SIDE, SIDE], "end": [0.0, SIDE], "tag": "top"},
                {"type": "segment", "start": [0.0, SIDE], "end": [0.0, HOLE], "tag": "left"},
                {"type": "arc", "center": [0.0, 0.0], "radius": HOLE, "start_deg": 90.0,
                 "end_deg": 0.0, "tag": "hole"}]}],
            "bcs": [{"tag": "bottom", "type": "roller"}, {"tag": "left", "type": "roller"},
                    {"tag": "right", "type": "traction", "t": [k["sxx"], k["sxy"]]},
                    {"tag": "top", "type": "traction", "t": [k["sxy"], k["syy"]]}]}


def kirsch_stress(x, a=HOLE, s=S0) -> np.ndarray:
    """(n, 3) [sxx, syy, sxy] of the Kirsch field at points x."""
    x = np.atleast_2d(x)
    r2 = x[:, 0] ** 2 + x[:, 1] ** 2
    t = np.arctan2(x[:, 1], x[:, 0])
    q, q2 = a * a / r2, (a * a / r2) ** 2
    sxx = s * (1 - q * (1.5 * np.cos(2 * t) + np.cos(4 * t)) + 1.5 * q2 * np.cos(4 * t))
    syy = s * (-q * (0.5 * np.cos(2 * t) - np.cos(4 * t)) - 1.5 * q2 * np.cos(4 * t))
    sxy = s * (-q * (0.5 * np.sin(2 * t) + np.sin(4 * t)) + 1.5 * q2 * np.sin(4 * t))
    return np.stack([sxx, syy, sxy], 1)

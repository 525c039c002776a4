"""Analytic references and the DEM scenes that reproduce them, with convergence studies.

- Lamé: thick-walled cylinder (inner radius a, outer b) under internal pressure p, plane
  strain: sigma_rr = A - B/r^2, sigma_tt = A + B/r^2 with A = p a^2/(b^2 - a^2),
  B = p a^2 b^2/(b^2 - a^2), and u_r = (1 + nu)/E [(1 - 2 nu) A r + B/r]. Solved twice: a
  quarter annulus in ``plane_strain`` (rollers on the symmetry lines) and the (r, z)
  rectangle [a, b] x [0, L] in ``axisymmetric`` mode (rollers on z = 0 and z = L).
- Timoshenko: plane-stress cantilever of length L, depth D, unit thickness, clamped at x = 0
  (the exact displacement prescribed there) and loaded at x = L by the exact parabolic shear
  traction of resultant P (downward): u_x = P y/(6EI) [(6L - 3x) x + (2 + nu)(y^2 - D^2/4)],
  u_y = -P/(6EI) [3 nu y^2 (L - x) + (4 + 5 nu) D^2 x/4 + (3L - x) x^2], I = D^3/12
  (Timoshenko & Goodier, Theory of Elasticity, sec. 21).

    python3 -m verification.analytic            # prints the convergence tables
"""

from __future__ import annotations

import math

import numpy as np

from dem_static import Material, Problem, build_model, solve
from meshing import Arc, Layered, Region, Scene, Segment, rectangle, tessellate

E, NU, P_IN = 1.0e9, 0.3, 1.0e6


# ------------------------------------------------------------------------- Lamé
def lame_ur(r, a=1.0, b=2.0, p=P_IN, E=E, nu=NU):
    """Radial displacement of the plane-strain Lamé cylinder (:func:`verification.lame.exact`)."""
    from verification.lame import exact
    return exact(r, a, b, p, E, nu)[0]


def lame(h: float, mode: str = "axisymmetric", a=1.0, b=2.0, nu=NU, beta=1.0):
    """Solve the Lamé cylinder with spacing ``h``; returns (r, u_r DEM, u_r exact)."""
    layers = max(2, round((b - a) / h))
    if mode == "axisymmetric":
        height = 4 * h
        edges = [Segment((a, 0), (b, 0), "bottom"), Segment((b, 0), (b, height), "outer"),
                 Segment((b, height), (a, height), "top"), Segment((a, height), (a, 0), "inner")]
        seeding = Layered(layers, h=h, sides=(3, 1))
        rollers = ("bottom", "top")
    elif mode == "plane_strain":
        edges = [Segment((a, 0), (b, 0), "bottom"), Arc((0, 0), b, 0, math.pi / 2, "outer"),
                 Segment((0, b), (0, a), "left"), Arc((0, 0), a, math.pi / 2, 0, "inner")]
        seeding = Layered(layers, h=h, sides=(3, 1))
        rollers = ("bottom", "left")
    else:
        raise ValueError(f"Lamé is solved in 'axisymmetric' or 'plane_strain', not {mode!r}")
    tess = tessellate(Scene([Region("wall", edges, seeding=seeding)]))
    prob = Problem(build_model(tess, Material(E, nu), mode=mode, beta=beta))
    for tag in rollers:
        prob.roller(tag, 0.0)
    prob.pressure("inner", P_IN)
    sol = solve(prob)
    x = prob.model.x
    r = np.hypot(*x.T) if mode == "plane_strain" else x[:, 0]
    ur = (sol.u * x).sum(1) / r if mode == "plane_strain" else sol.u[:, 0]
    return r, ur, lame_ur(r, a, b, P_IN, E, nu)


# ------------------------------------------------------------------ Timoshenko
def cantilever_u(x, L=4.0, D=1.0, P=1.0e4, E=E, nu=NU):
    """Timoshenko's plane-stress cantilever displacement at points x (n, 2)."""
    I = D ** 3 / 12
    X, Y = x[:, 0], x[:, 1]
    ux = P * Y / (6 * E * I) * ((6 * L - 3 * X) * X + (2 + nu) * (Y ** 2 - D ** 2 / 4))
    uy = -P / (6 * E * I) * (3 * nu * Y ** 2 * (L - X) + (4 + 5 * nu) * D ** 2 * X / 4
                             + (3 * L - X) * X ** 2)
    return np.stack([ux, uy], 1)


def cantilever(h: float, L=4.0, D=1.0, P=1.0e4, nu=NU, beta=1.0):
    """Solve the cantilever with spacing ``h``; returns (x, u DEM, u exact)."""
    edges = rectangle(0, -D / 2, L, D / 2, ("bottom", "tip", "top", "clamp"))
    tess = tessellate(Scene([Region("beam", edges, seeding=Layered(max(2, round(D / h)),
                                                                   h=h, sides=(0, 2)))]))
    prob = Problem(build_model(tess, Material(E, nu), mode="plane_stress", beta=beta))
    prob.prescribe("clamp", lambda c: cantilever_u(c, L, D, P, E, nu))
    I = D ** 3 / 12
    prob.traction("tip", lambda c: np.stack([np.zeros(len(c)),
                                             -P / (2 * I) * (D ** 2 / 4 - c[:, 1] ** 2)], 1))
    sol = solve(prob)
    x = prob.model.x
    return x, sol.u, cantilever_u(x, L, D, P, E, nu)


# ------------------------------------------------------------------ studies
def relative_error(u, exact) -> float:
    """max |u - u_exact| / max |u_exact| over the particles."""
    return float(np.max(np.abs(u - exact)) / np.max(np.abs(exact)))


def convergence(errors, sizes):
    """Observed orders log(e_k/e_{k+1}) / log(h_k/h_{k+1})."""
    e, h = np.asarray(errors), np.asarray(sizes)
    return np.log(e[:-1] / e[1:]) / np.log(h[:-1] / h[1:])


def studies(sizes=(0.2, 0.1, 0.05, 0.025)):
    """Errors and observed orders of the three analytic checks, as a dict of rows."""
    out = {}
    for name, fn in (("lame axisymmetric", lambda h: lame(h, "axisymmetric")),
                     ("lame plane strain", lambda h: lame(h, "plane_strain")),
                     ("cantilever plane stress", lambda h: cantilever(h))):
        errs = [relative_error(*fn(h)[1:]) for h in sizes]
        out[name] = dict(sizes=list(sizes), errors=errs, orders=list(convergence(errs, sizes)))
    return out


def main() -> None:
    for name, row in studies().items():
        print(name)
        for h, e in zip(row["sizes"], row["errors"]):
            print(f"  h = {h:<7} max relative error {e:.3e}")
        print("  observed orders " + ", ".join(f"{o:.2f}" for o in row["orders"]))


if __name__ == "__main__":
    from verification.common import parser
    parser(__doc__).parse_args()
    main()

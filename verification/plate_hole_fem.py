"""Converged finite-element references for the plates of verification/plate_hole.py.

    python -m verification.plate_hole_fem [--write] [--levels N]

Run by a Python with scikit-fem, gmsh and meshio (not dependencies of the project, which
never imports this module). The 40 x 40 plate with a central hole under a uniaxial tension
s0 on two opposite edges, plane stress (the stresses of a traction-loaded plate do not
depend on the elastic constants, so the plane-strain value is the same):

- ellipse: a = 2 along x, b = 1, tension along y (across the major axis); the peak, the
  hoop stress sigma_yy / s0 at the tip (2, 0);
- circle: radius 1, tension along x; sigma_xx / s0 at the top (0, 1) (Howland's value with
  Heywood's fit: 3.0078).

One quarter of the plate (the problem is symmetric about both axes: ux = 0 on x = 0, uy = 0
on y = 0), quadratic triangles (P2) on a gmsh mesh with curved (second-order) edges, graded
from ``h_hole`` on the hole to 2 at the plate's edges (gmsh Distance + Threshold fields).
The stress at the point is the L2 projection of the P2 stress onto the P2 space, read at the
node. ``h_hole`` is halved until two successive values agree to 5e-5 (4 digits); the
reference is the finest value and its change from the previous level.

``--write`` writes verification/results/plate_hole_reference.json, which
verification/plate_hole.py then uses as the reference of both rows.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

RESULTS = Path(__file__).resolve().parent / "results" / "plate_hole_reference.json"
E, NU, S0, HALF = 2e11, 0.3, 1e6, 20.0
CASES = {"ellipse": dict(a=2.0, b=1.0, load="y", point=(2.0, 0.0), component=1, h0=0.04),
         "circle": dict(a=1.0, b=1.0, load="x", point=(0.0, 1.0), component=0, h0=0.04)}
H_FAR = 2.0
TOL = 5e-5


def mesh(a: float, b: float, h_hole: float):
    """The quarter plate [0, 20]^2 minus the elliptic quadrant x^2/a^2 + y^2/b^2 < 1, as a
    scikit-fem MeshTri2 (curved quadratic triangles)."""
    import os
    import tempfile

    import gmsh
    import meshio
    import numpy as np
    from skfem import MeshTri2
    gmsh.initialize()
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        occ = gmsh.model.occ
        plate = occ.addRectangle(0, 0, 0, HALF, HALF)
        hole = occ.addDisk(0, 0, 0, a, b)
        occ.cut([(2, plate)], [(2, hole)])
        occ.synchronize()
        curves = [c for _, c in gmsh.model.getEntities(1)]
        on_hole = []
        for c in curves:
            x, y, _ = gmsh.model.occ.getCenterOfMass(1, c)
            if x * x / a ** 2 + y * y / b ** 2 < 1.5:
                on_hole.append(c)
        f = gmsh.model.mesh.field
        d = f.add("Distance")
        f.setNumbers(d, "CurvesList", on_hole)
        f.setNumber(d, "Sampling", 2000)
        t = f.add("Threshold")
        f.setNumber(t, "InField", d)
        f.setNumber(t, "SizeMin", h_hole)
        f.setNumber(t, "SizeMax", H_FAR)
        f.setNumber(t, "DistMin", 0.0)
        f.setNumber(t, "DistMax", (H_FAR - h_hole) / 0.15)      # the size grows at a rate 0.15
        f.setAsBackgroundMesh(t)
        gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 0)
        gmsh.option.setNumber("Mesh.MeshSizeFromPoints", 0)
        gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 0)
        gmsh.model.mesh.generate(2)
        gmsh.model.mesh.setOrder(2)
        fd, path = tempfile.mkstemp(suffix=".msh")
        os.close(fd)
        gmsh.write(path)
    finally:
        gmsh.finalize()
    m = meshio.read(path)
    os.remove(path)
    cells = np.vstack([c.data for c in m.cells if c.type == "triangle6"])
    return MeshTri2(m.points[:, :2].T.copy(), cells.T.copy())


def solve_case(case: dict, h_hole: float) -> dict:
    """sigma / s0 at the case's point on one mesh."""
    import numpy as np
    import scipy.sparse.linalg as spla
    from skfem import (Basis, BilinearForm, ElementTriP2, ElementVector, FacetBasis,
                       LinearForm, asm, condense, solve)
    from skfem.helpers import ddot, sym_grad, trace
    t0 = time.perf_counter()
    m = mesh(case["a"], case["b"], h_hole)
    mu, lam = E / (2 * (1 + NU)), E * NU / (1 - NU ** 2)         # plane stress lambda*
    ev = ElementVector(ElementTriP2())
    ib = Basis(m, ev, intorder=4)

    @BilinearForm
    def stiffness(u, v, w):
        eu, evv = sym_grad(u), sym_grad(v)
        return lam * trace(eu) * trace(evv) + 2 * mu * ddot(eu, evv)

    j = 0 if case["load"] == "x" else 1
    edge = m.facets_satisfying(lambda x: np.abs(x[j] - HALF) < 1e-9)
    fb = FacetBasis(m, ev, facets=edge, intorder=4)

    @LinearForm
    def traction(v, w):
        return S0 * v[j]

    K = asm(stiffness, ib)
    f = asm(traction, fb)
    D = np.concatenate([ib.get_dofs(lambda x: np.abs(x[0]) < 1e-9).all("u^1"),
                        ib.get_dofs(lambda x: np.abs(x[1]) < 1e-9).all("u^2")])
    u = solve(*condense(K, f, D=D), solver=lambda A, b: spla.spsolve(A.tocsc(), b))
    # the stress component, L2-projected onto P2 and read at the point's node
    sb = Basis(m, ElementTriP2(), intorder=4)
    k = case["component"]
    eps = sym_grad(ib.interpolate(u))
    sig = lam * trace(eps) * (1.0 if k < 2 else 0.0) + 2 * mu * eps[k, k]
    M = asm(BilinearForm(lambda p, q, w: p * q), sb)
    rhs = asm(LinearForm(lambda q, w: w["s"] * q), sb, s=sig)
    s = spla.spsolve(M.tocsc(), rhs)
    px, py = case["point"]
    node = int(np.argmin(np.hypot(sb.doflocs[0] - px, sb.doflocs[1] - py)))
    assert np.hypot(sb.doflocs[0, node] - px, sb.doflocs[1, node] - py) < 1e-9
    return dict(h_hole=h_hole, dofs=int(ib.N), elements=int(m.t.shape[1]),
                factor=float(s[node] / S0), wall_s=round(time.perf_counter() - t0, 2))


def converge(case: dict, max_levels: int) -> dict:
    levels = []
    h = case["h0"]
    for _ in range(max_levels):
        levels.append(solve_case(case, h))
        print(json.dumps(levels[-1]), flush=True)
        if len(levels) >= 2 and abs(levels[-1]["factor"] - levels[-2]["factor"]) < TOL:
            break
        h /= 2
    change = abs(levels[-1]["factor"] - levels[-2]["factor"]) if len(levels) > 1 else None
    return dict(reference=levels[-1]["factor"], last_change=change,
                converged=bool(change is not None and change < TOL), levels=levels)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--write", action="store_true",
                    help="write verification/results/plate_hole_reference.json")
    ap.add_argument("--levels", type=int, default=7, help="at most this many meshes per case")
    args = ap.parse_args(argv)
    rows = {}
    for name, case in CASES.items():
        rows[name] = dict(case, **converge(case, args.levels))
        print(name, json.dumps({k: rows[name][k] for k in ("reference", "last_change")}),
              flush=True)
    if args.write:
        RESULTS.write_text(json.dumps(dict(
            note="P2 triangles (scikit-fem) on curved gmsh meshes of a quarter plate, graded "
                 "from h_hole on the hole to 2; h_hole halved until two values agree to 5e-5; "
                 "wall seconds on a busy shared machine",
            tol=TOL, rows=rows), indent=1) + "\n")
        print(f"wrote {RESULTS}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

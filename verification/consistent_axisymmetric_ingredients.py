"""Axisymmetric affine patch (u_r = a r, u_z = b z) on Lloyd cells with each ingredient of the
consistent law removed in turn (C7 springs, C8 traction torque, cell hoop law, l^2/12 flux
terms). python3 -m verification.consistent_axisymmetric_ingredients (prints; writes nothing)"""
if __name__ == "__main__":       # --help before the imports and the module-level set-up
    from verification.common import parser
    parser(__doc__).parse_args()

import warnings

import numpy as np

warnings.simplefilter("ignore")
import dem_static.laws.consistent as cs
from dem_static import Material, Problem, build_model, solve
from dem_static.laws import hoop_moments
from dem_static.gallery.lattices import block, affine_field
import tests.test_consistent as T
G = T.gradient("axisymmetric")
orig_bg, orig_tt = cs.build_geometry, cs.traction_torque
def run(h, nu, no_c7=False, no_c8=False, seed_hoop=False, no_l2=False):
    t = block("random", h, x0=1.0, lloyd=10)
    m = build_model(t, Material(1.0, nu), "axisymmetric", volumetric="consistent")
    cs.build_geometry = orig_bg
    if no_l2:   # link fluxes without the l^3/12 t_r term (C7, C8 and free faces kept)
        tau = np.sum((m.c - 0.5 * (m.x[m.link_i] + m.x[m.link_j])) * cs.perp(m.n), 1)
        P, C, _ = cs.tangential_stencil(m.x, m.link_i, m.link_j, m.n, m.D, np.abs(tau) > 1e-12 * m.D)
        W = (m.S * tau)[:, None] * C; W[:, :2] += 0.5 * m.S[:, None]
        m.cons.link_p, m.cons.link_w = P, W
    if no_c7: m.cons.link_J = np.zeros(m.n_links)
    if seed_hoop: m.hoop_d, m.hoop_m = hoop_moments(m.x, m.A, m.cell_offsets, m.cell_vertices, "seed")
    if no_c8: cs.traction_torque = lambda m, f, F: np.zeros(len(f))
    p = T.traction_problem(m, G)
    cs.traction_torque = orig_tt
    s = solve(p); U, th = affine_field(m, G)
    return T.relative_error(m, s, U, th, slice(None))
def main():
    print("axisymmetric u_r = a r, u_z = b z, tractions on all faces, Lloyd cells: max|u-u_ex|/max|u_ex|")
    print(f"{'variant':40s}" + "".join(f"  h={h:<6g}nu={nu:<5g}" for h in (0.1, 0.05) for nu in (0.0, 0.3)))
    for name, kw in [("consistent (all ingredients)", {}), ("without C7 (spring r-weighted opening)", dict(no_c7=True)),
                     ("without C8 (traction torque)", dict(no_c8=True)), ("seed hoop law instead of cell", dict(seed_hoop=True)),
                     ("without l^2/12 terms in the fluxes", dict(no_l2=True))]:
        print(f"{name:40s}" + "".join(f"  {run(h, nu, **kw):17.2e}" for h in (0.1, 0.05) for nu in (0.0, 0.3)))


if __name__ == "__main__":
    main()

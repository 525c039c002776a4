"""The consistent volumetric law in 3D (``build_model3d(..., volumetric="consistent")``, the 3D
default): the 2D law of :mod:`dem_static.laws.consistent` (C1-C9) with polyhedral cells.
Equations (S1)...(S6) below; docs/formulation-3d.md, "The consistent volumetric law".

(S1) Green-Gauss raw trace of cell A:

    V_A e_A = sum_{links f of A} S_f n^A.u_f + sum_{walls} S_f n.g_f
              + sum_{free faces} S_f n.rig_A(c_f),     rig_A(x) = u_A + theta_A x (x - x_A),

    u_f the face value of the translations at the face centroid c_f (the mean over the planar
    face of a linear field), g_f the prescribed displacement at c_f (rollers: S_f times the
    prescribed normal value).
(S2) Linearly exact, shared face value: with m_f the seeds' mid-point and tau_f = c_f - m_f
    (in the face plane, the face being the perpendicular bisector),
        n.u_f = 1/2 n.(u_i + u_j) + tau_f . grad_t (n.u),
    grad_t the tangential gradient of the linear least-squares fit of the scalar n_f.u over
    i, j and the ring K of the face (the common neighbours of i and j: the Delaunay apices
    around the edge ij). i and j fix the value and the normal slope at m_f exactly; the
    tangential gradient g solves min sum_K (r_K - g.b_K)^2 with (a_K, b_K) the normal and
    tangential parts of x_K - m_f and r_K = n.u_K - 1/2 n.(u_i + u_j) - a_K n.(u_j - u_i)/D:
        g = M^+ sum_K b_K r_K,   M = sum_K b_K b_K^T                                 (S3)
    (M^+ the pseudo-inverse: one-cell-thick wedges and extrusions have their ring in a plane;
    tau_f lies in that plane, so tau.g is still exact). Links whose ring does not span tau
    (boundary faces with an open ring) take the neighbours of i or j instead. Skipped where
    |tau| < 1e-12 D (lattices): there the law is the seed's link term.
(S4) Traction condition on free faces (sigma n = t on the face; its own strain condensed):
    with the free-face offsets c_f - x_A = h_f n_f + tvec_f, E_nn = (t_n - lambda tr)/(2 mu)
    and n.E tvec = tvec.t/(2 mu):
        tr_A = g_A (e_A + s_A),  g_A = 1/(1 + c sum_free h_f S_f / V_A),  c = nu/(1 - 2 nu),
        s_A = 1/(2 mu V_A) sum_free (c_f - x_A).F_f,    F_f = t_f S_f the applied force.
(S5) W_vol = sum_A 1/2 lambda V_A g_A (e_A + s_A)^2: symmetric K; its gradient is
    sum_A p_A d(V_A e_A)/du, p_A = lambda tr_A; the shared fluxes telescope (integration
    consistency), so a uniform strain with the matching tractions is an exact solution.
(S6) Particle stress: Love-Weber of the spring, wall and free-face forces (applied force minus
    p_A S n) plus p_A I (the closed cell gives sum_f (c_f - x_A) (x) S_f n_f = V_A I).
(S7) Wall target: the half-link of a wall face aims at b_f = g(c_f) - eps_g o_f, o_f the
    in-plane offset of the face centroid from the foot of the perpendicular from the seed and
    eps_g the strain of the prescribed field (the 2D law's (C10), the same function): for an
    affine g the wall force is 2 mu eps n S_f at c_f, as on a link. K is unchanged.
(S8) Flexion across a material interface: the 2D law's (C11) with the rotation vector. With
    G_b = G_a + a (x) n the rotations jump by 1/2 n x a, and traction continuity makes the
    tangential part of a equal to 2 c_f Delta_t (c_f of laws.rotation_jump), so the flexion
    law measures dtheta - c_f n x Delta_f (laws/solid.py flexion_energy): zero in the
    piecewise-affine state, dtheta itself inside one material.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from .. import operators as op
from .solid_operators import NDOF

SKIP_TAU = op.SKIP_TAU    # |tau| / D below which (S2) is skipped
RANK_TOL = 1e-6           # eigenvalue of M / trace(M) below which a direction is not spanned
SPAN_TOL = 1e-8           # |tau - projection on the ring's span| / |tau| of an exact stencil


@dataclass(eq=False)
class ConsistentGeometry3D:
    """Flat stencils of the link fluxes (S2-S3): flux_f = sum_k w_k n_f.u_{p_k} over the
    entries k with link[k] == f (i and j with S/2 plus the corrections); ``fallback`` (L,)
    links whose stencil uses the neighbours of i or j (no spanning ring)."""

    link: np.ndarray
    p: np.ndarray
    w: np.ndarray
    fallback: np.ndarray


def adjacency(n_particles, i, j) -> sp.csr_matrix:
    A = sp.coo_matrix((np.ones(2 * len(i)), (np.r_[i, j], np.r_[j, i])),
                      (n_particles, n_particles)).tocsr()
    A.data[:] = 1.0
    return A


def _weights(x, i, j, n, D, tau, f, K):
    """(S3) for the candidate pairs (link f, particle K): the coefficient of n.u_K, the
    coefficients of n.u_i and n.u_j (summed per link) and whether tau_f is spanned."""
    L = len(i)
    m = 0.5 * (x[i] + x[j])
    d = x[K] - m[f]
    a = np.einsum("kd,kd->k", d, n[f])
    b = d - a[:, None] * n[f]
    M = np.zeros((L, 3, 3))
    np.add.at(M, f, b[:, :, None] * b[:, None, :])
    lam, Q = np.linalg.eigh(M)
    big = lam > RANK_TOL * np.maximum(lam.sum(1, keepdims=True), 1e-300)
    inv = np.where(big, 1.0 / np.where(big, lam, 1.0), 0.0)
    tq = np.einsum("ld,lde->le", tau, Q)                        # tau in the eigenbasis
    span = np.einsum("le,lde->ld", tq * big, Q)
    ok = np.linalg.norm(tau - span, axis=1) <= SPAN_TOL * np.linalg.norm(tau, axis=1)
    y = np.einsum("le,lde->ld", tq * inv, Q)                    # M^+ tau
    wK = np.einsum("kd,kd->k", b, y[f])                         # tau^T M^+ b_K
    wi = np.bincount(f, wK * (-0.5 + a / D[f]), L)
    wj = np.bincount(f, wK * (-0.5 - a / D[f]), L)
    return wK, wi, wj, ok


def build_geometry(x, i, j, n, D, c, S) -> ConsistentGeometry3D:
    """The flux stencils of (S2)-(S3) from the model's arrays (vectorised)."""
    N, L = len(x), len(i)
    tau = c - 0.5 * (x[i] + x[j])
    tau -= np.einsum("ld,ld->l", tau, n)[:, None] * n            # in the face plane
    need = np.linalg.norm(tau, axis=1) >= SKIP_TAU * D
    tau[~need] = 0.0
    A = adjacency(N, i, j)
    sel = np.flatnonzero(need)
    common = A[i[sel]].multiply(A[j[sel]]).tocoo()
    f, K = sel[common.row], common.col
    wK, wi, wj, ok = _weights(x, i, j, n, D, tau, f, K)
    bad = np.flatnonzero(need & ~ok)
    fallback = np.zeros(L, bool)
    if bad.size:                                              # open rings: neighbours of i or j
        keep = ~np.isin(f, bad)
        f, K, wK = f[keep], K[keep], wK[keep]
        wi[bad] = wj[bad] = 0.0
        cand = ((A[i[bad]] + A[j[bad]]) > 0).tocoo()
        fb, Kb = bad[cand.row], cand.col
        own = (Kb != i[fb]) & (Kb != j[fb])
        fb, Kb = fb[own], Kb[own]
        tb = np.zeros_like(tau)
        tb[bad] = tau[bad]
        wKb, wib, wjb, okb = _weights(x, i, j, n, D, tb, fb, Kb)
        if not np.all(okb[bad]):
            raise ValueError(f"{int(np.sum(~okb[bad]))} links have no neighbours spanning their "
                             "face offset for the consistent volumetric law")
        f, K, wK = np.r_[f, fb], np.r_[K, Kb], np.r_[wK, wKb]
        wi, wj = wi + wib, wj + wjb
        fallback[bad] = True
    ar = np.arange(L)
    link = np.concatenate([ar, ar, f])
    p = np.concatenate([i, j, K]).astype(np.int64)
    w = np.concatenate([S * (0.5 + wi), S * (0.5 + wj), S[f] * wK])
    return ConsistentGeometry3D(link, p, w, fallback)


# ------------------------------------------------------------------ operators (assembly)
def strain_operator(model, walls):
    """B_e (N x 6N CSR, each particle once per row): the linear part of e_A of (S1), as
    V^-1 D Phi (:func:`dem_static.operators.combine_rows`): Phi's rows are the link fluxes
    sum_k w_k n_f.u_{p_k} and the free-face fluxes S n.rig_A(c_f); D adds a link's flux to
    the rows of i (+) and j (-), a free face's to its owner."""
    N, L, geo = model.n_particles, model.n_links, model.cons
    n = model.n
    order = np.argsort(geo.link, kind="stable")          # a few sorted runs: a linear merge
    link, p, w = geo.link[order], geo.p[order], geo.w[order]
    count = np.bincount(link, minlength=L)
    vals = (w[:, None] * n[link]).ravel()                 # (S1): w_k n_f.u_{p_k}
    cols = (NDOF * p[:, None] + np.arange(3)).ravel()
    ptr = np.zeros(L + 1, np.int64)
    np.cumsum(3 * count, out=ptr[1:])
    fc = free_faces(model, walls)
    A = model.face_cell[fc]
    Sn = model.face_S[fc, None] * model.face_n[fc]
    tor = np.cross(model.face_c[fc] - model.x[A], Sn)            # theta.(arm x S n)
    phi = sp.vstack([sp.csr_matrix((vals, cols, ptr), (L, NDOF * N)),
                     op.uniform_rows(np.concatenate([Sn, tor], 1),
                                     NDOF * A[:, None] + np.arange(6), NDOF * N)],
                    format="csr")
    i, j, F = model.link_i, model.link_j, len(fc)
    inv_v = 1.0 / model.V
    return op.combine_rows(phi, np.r_[np.arange(0, 2 * L + 1, 2), 2 * L + 1 + np.arange(F)],
                           np.r_[np.stack([i, j], 1).ravel(), A],
                           np.r_[np.stack([inv_v[i], -inv_v[j]], 1).ravel(), inv_v[A]], N)


def free_faces(model, walls):
    return np.flatnonzero(~walls.contact_mask(model.n_faces))


def wall_strain(model, walls):
    """Prescribed part of e_A: (1/V_A) sum_walls S_f n.g_f (S1)."""
    gn = np.concatenate([np.einsum("ij,ij->i", model.face_n[walls.full], walls.g), walls.value])
    f = walls.faces
    return np.bincount(model.face_cell[f], model.face_S[f] * gn, model.n_particles) / model.V


def free_factor(model, walls):
    """g_A of (S4)."""
    fr = free_faces(model, walls)
    hs = np.bincount(model.face_cell[fr], (model.face_h * model.face_S)[fr], model.n_particles)
    return 1.0 / (1.0 + model.c_free * hs / model.V)


def traction_shift(model, walls):
    """s_A of (S4) from the applied face forces ``walls.face_force`` (F, 3) (None: zero)."""
    N = model.n_particles
    F = getattr(walls, "face_force", None)
    if F is None:
        return np.zeros(N)
    fr = free_faces(model, walls)
    A = model.face_cell[fr]
    w = np.einsum("fd,fd->f", model.face_c[fr] - model.x[A], np.asarray(F, float)[fr])
    return np.bincount(A, w, N) / (2.0 * model.mu * model.V)


def volumetric_energy(model, walls):
    """(S5): (B, w, b) with W = 1/2 sum_A w_A (B u - b)_A^2, B u - b = e_A + s_A."""
    g = free_factor(model, walls)
    e0 = wall_strain(model, walls) + traction_shift(model, walls)
    return strain_operator(model, walls), model.lam * model.V * g, -e0


# ------------------------------------------------------------ matrix-free
def trace(model, walls, u):
    """e_A (S1) and tr_A = g_A (e_A + s_A) (S4) for u (N, 6), by gathers."""
    N, geo = model.n_particles, model.cons
    U, T = u[:, :3], u[:, 3:]
    un = np.einsum("kd,kd->k", U[geo.p], model.n[geo.link])
    F = np.bincount(geo.link, geo.w * un, model.n_links)
    fr = free_faces(model, walls)
    A = model.face_cell[fr]
    rig = U[A] + np.cross(T[A], model.face_c[fr] - model.x[A])
    ff = model.face_S[fr] * np.einsum("fd,fd->f", model.face_n[fr], rig)
    VE = np.bincount(model.link_i, F, N) - np.bincount(model.link_j, F, N) + np.bincount(A, ff, N)
    e = VE / model.V + wall_strain(model, walls)
    return e, free_factor(model, walls) * (e + traction_shift(model, walls))


def volumetric_forces(model, walls, p):
    """f_int of (S5) for the pressures p (N,): sum_A p_A d(V_A e_A)/du, as (N, 6)."""
    N, geo = model.n_particles, model.cons
    i, j, n = model.link_i, model.link_j, model.n
    out = np.zeros((N, 6))
    coef = (p[i] - p[j])[geo.link] * geo.w
    for k in range(3):
        out[:, k] = np.bincount(geo.p, coef * n[geo.link, k], N)
    fr = free_faces(model, walls)
    A = model.face_cell[fr]
    Sn = (p[A] * model.face_S[fr])[:, None] * model.face_n[fr]
    tor = np.cross(model.face_c[fr] - model.x[A], Sn)
    for k in range(3):
        out[:, k] += np.bincount(A, Sn[:, k], N)
        out[:, 3 + k] += np.bincount(A, tor[:, k], N)
    return out

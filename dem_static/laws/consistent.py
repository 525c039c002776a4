"""The consistent volumetric law (``build_model(..., volumetric="consistent")``, issue 11).

All the law's code is here, as small pure functions (numpy arrays in, arrays or scipy COO
operators out); the hooks in model / assembly / internal_forces / post / problem only call
them. Notation of docs/formulation.md; the equations are numbered (C1)...(C11) below.

(C1) Green-Gauss raw strain of cell A (w = t in plane modes, w = r in axisymmetric mode):

    V_A e_A = sum_{links f of A} int_f w n^A.u_f ds + sum_{walls} S_f n.g_f
              + sum_{free faces} int_f w n.rig_A ds,     V_A = int_A w dA,

    rig_A(x) = u_A + theta_A k x (x - x_A). In plane modes it is the seed's e_A (docs/formulation.md
    3) rewritten with the identity "the normal flux of a rigid motion over a closed cell is
    zero", except for the link face value. In axisymmetric mode it is the full trace
    e_rr + e_zz + e_tt (the hoop strain included).
(C2) Linearly exact, shared link face value along the face (s from the centroid c_f, along
    t = k x n; m_f the mid-point of the seeds, tau_f = (c_f - m_f).t):
        n.u_f(s) = 1/2 n.(u_i + u_j) + (tau_f + s) n.(du/dt)_f,
    (du/dt)_f the tangential derivative of the P1 interpolant of the translations on the
    triangle (i, j, K): with K = (a, b) in the face frame (xi along n from m_f, eta along t),
        du/deta = [u_K - 1/2 (u_i + u_j) - a (u_j - u_i)/D] / b            (C3)
    averaged over the Delaunay apices on both sides (common neighbours of i and j), else the
    linked neighbour of i or j with the largest |b|/D. Skipped where its weight vanishes
    (|tau| < 1e-12 D and, in axisymmetric mode, t_r = 0): on lattices in plane modes the law
    is then the seed's.
(C4) Flux of a link: int_f w n.u_f ds = 1/2 S (n.u_i + n.u_j) + alpha_f n.(du/dt)_f with
    alpha_f = S tau_f (plane) or l (r_c tau_f + l^2 t_r / 12) (axisymmetric: r = r_c + s t_r).
    Flux of a free face: S n.rig_A(c_f) - J_f theta_A, J_f = t_r l^3/12 (0 in plane modes),
    because t.grad(n.rig_A) = -theta_A.
(C5) Traction condition on free faces (sigma_nn = t_n, sigma_nt = t_t, the face's own normal
    strain condensed): tr_A = g_A (e_A + s_A),
        g_A = 1 / (1 + c sum_free h_f S_f / V_A)     (c = nu/(1-2nu); nu/(1-nu) plane stress),
        s_A = 1/(2 mu V_A) sum_free (h_f S_f t_n,f + T_f t_t,f),
    T_f = int_f w (x - foot).t ds = S tau_f^free (+ J_f in axisymmetric mode), tau^free the
    tangential offset of c_f from the foot of the perpendicular from the seed.
(C6) W_vol = sum_A 1/2 lambda V_A g_A (e_A + s_A)^2 (s_A constant): K stays symmetric; its
    gradient is sum_A p_A d(V_A e_A)/du, p_A = lambda tr_A. The link fluxes are shared, so
    sum_A V_A e_A telescopes to the boundary (integration consistency, Chen et al. 2001).
(C7) Axisymmetric springs: the normal spring stretches with the r-weighted mean opening of
    the face, n.Delta_c - (J_f/S_f)(theta_j - theta_i) (Delta(s) = Delta_c - s (theta_j -
    theta_i) n along the face), which supplies the torque l^3/12 t_r (t x 2 mu E n) that a
    force at c_f misses. Same energy as the seed's spring in plane modes (J = 0).
(C8) Axisymmetric traction loads: force T S at c_f plus the torque J_f (t x T) = -J_f T.n
    (work-equivalent for the cell's rigid motion with r linear along the face).
(C9) Particle stress: Love-Weber of the spring, wall and free-face forces (applied traction
    minus p_A n) plus p_A I; in axisymmetric mode the face first moments include J_f t (x) F/S
    and the 2 mu hoop force acts at the cell centroid; sigma_tt = 2 mu eps_theta + p_A.
(C10) Wall target (docs/stresses.md, "Walls on random cells"): the half-link of a wall face
    f of cell A, W = 1/2 k_w |b_f - u_c|^2 with u_c = u_A + theta_A k x (c_f - x_A) (its
    rows unchanged: K is the seed's), aims at
        b_f = g(c_f) - eps_g o_f,    o_f = (c_f - x_A) - ((c_f - x_A).n) n,
    eps_g = sym(grad g) of the prescribed field at the face and o_f the offset of the
    centroid from the foot of the perpendicular from the seed. For an affine g and the
    affine state (u, theta) = (G x, skew G), b_f - u_c = h_f eps n: the wall force is the
    spring part 2 mu eps n S_f of the exact traction, at c_f, as on a link. With g(c_f) the
    force had the extra 2 mu S_f eps o_f / h_f (the leak of the tangential offset). Only
    the data change: the law stays an energy with the seed's symmetric half-link rows. In
    axisymmetric mode the wall flux of (C1) is int_f r n.g ds = S_f n.g(c_f) + J_f n.G t
    (G = grad g) and the normal target is the r-weighted mean of (C7), + (J_f/S_f) n.W t
    (W = G - eps_g, the rotation of g).
    Rollers keep their value: their exact state is shear-free (n.eps t = 0), so n.eps o_f
    = 0. The same target in every dimension (laws/solid_consistent.py (S7)).
(C11) Flexion across a material interface (docs/stresses.md, "Material interfaces"): in a
    piecewise-affine state the two sides rotate by different amounts. Traction continuity
    (2 mu_i eps_nt,i = 2 mu_j eps_nt,j) makes the jump theta_j - theta_i = eps_nt,j -
    eps_nt,i = c_f t.Delta_f, with t.Delta_f = h_i eps_nt,i + h_j eps_nt,j the tangential
    opening of the link and c_f of laws.rotation_jump (0 for equal mu). The flexion
    law measures W_flex = 1/2 k_flex (theta_j - theta_i - c_f t.Delta_f)^2, which is zero in
    that state instead of resisting the jump. One row per link on [i, j] (symmetric K);
    the force -k_flex q c_f t on i (j: the opposite) acts at c_f with the link force.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from .. import operators as op

SKIP_TAU = op.SKIP_TAU    # |tau| / D below which the (C3) correction is skipped
MIN_APEX = 1e-3           # |b| / D below which a third particle counts as collinear


@dataclass(eq=False)
class ConsistentGeometry:
    """Per-link stencils and per-face weights of the consistent law (C1-C5).

    link_p, link_w : (L, 4) particles [i, j, K1, K2] and weights of the link flux (C4):
        flux_f = sum_k link_w[f, k] n_f.u_{link_p[f, k]}
    link_J, face_J : (L,), (F,) t_r l^3/12 (0 in plane modes)
    face_T : (F,) int_f w (x - foot).t ds of (C5)
    V : (N,) int_A w dA
    fallback : (L,) bool, links whose stencil is not a Delaunay apex
    """

    link_p: np.ndarray
    link_w: np.ndarray
    link_J: np.ndarray
    face_J: np.ndarray
    face_T: np.ndarray
    V: np.ndarray
    fallback: np.ndarray


def perp(n):
    """t = k x n for (M, 2) arrays."""
    return np.stack([-n[:, 1], n[:, 0]], axis=1)


def cross(a, b):
    """z component of a x b for (M, 2) arrays."""
    return a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]


def adjacency(n_particles, i, j) -> sp.csr_matrix:
    """Symmetric 0/1 link graph (N x N)."""
    A = sp.coo_matrix((np.ones(2 * len(i)), (np.r_[i, j], np.r_[j, i])),
                      (n_particles, n_particles)).tocsr()
    A.data[:] = 1.0
    return A


def _frame(x, i, j, n, K, f):
    """(a, b) of (C3): third particle K in the face frame of link f."""
    d = np.take(x, K, axis=0) - 0.5 * (np.take(x, i[f], axis=0) + np.take(x, j[f], axis=0))
    nf = np.take(n, f, axis=0)            # row gathers by np.take: several times faster
    return d[:, 0] * nf[:, 0] + d[:, 1] * nf[:, 1], d[:, 0] * -nf[:, 1] + d[:, 1] * nf[:, 0]


def _best(groups, score):
    """Index of the largest score in every group (groups: non-negative ints; of equal
    scores the first), by a stable sort of the groups (nearly sorted: a few merges)."""
    order = np.argsort(groups, kind="stable")
    if order.size == 0:
        return order
    g, s = groups[order], score[order]
    start = np.flatnonzero(np.r_[True, g[1:] != g[:-1]])
    top = np.repeat(np.maximum.reduceat(s, start), np.diff(np.r_[start, len(s)]))
    pos = np.flatnonzero(s == top)
    first = np.r_[True, g[pos[1:]] != g[pos[:-1]]]
    return order[pos[first]]


def tangential_stencil(x, i, j, n, D, need):
    """(C3): particles P (L, 4) = [i, j, K1, K2] and weights C (L, 4) with
    n.(du/dt)_f = sum_k C[f, k] n.u_{P[f, k]} for the links ``need``; zero weights elsewhere.

    Returns P, C, fallback (links without a Delaunay apex on either side)."""
    N, L = len(x), len(i)
    P = np.stack([i, j, i, i], axis=1).astype(np.int32 if N < 2**31 else np.int64)
    C = np.zeros((L, 4))
    fallback = np.zeros(L, bool)
    sel = np.flatnonzero(need)
    if sel.size == 0:
        return P, C, fallback
    touch = np.zeros(N, bool)
    touch[i[sel]] = touch[j[sel]] = True
    near = touch[i] | touch[j]            # the links of the particles of the links needed:
    A = adjacency(N, i[near], j[near])    # their rows of the link graph are complete
    common = A[i[sel]].multiply(A[j[sel]]).tocoo()           # Delaunay apices
    f, K = sel[common.row], common.col
    a, b = _frame(x, i, j, n, K, f)
    keep = np.abs(b) > MIN_APEX * D[f]
    f, K, a, b = f[keep], K[keep], a[keep], b[keep]
    side = (b > 0).astype(np.int64)
    pick = _best(2 * f + side, np.abs(b) / D[f])
    f, K, a, b, side = f[pick], K[pick], a[pick], b[pick], side[pick]
    count = np.bincount(f, minlength=L)
    missing = sel[count[sel] == 0]
    if missing.size:                                          # no apex: best linked neighbour
        cand = (A[i[missing]] + A[j[missing]]).tocoo()
        fm, Km = missing[cand.row], cand.col
        ok = (Km != i[fm]) & (Km != j[fm])
        fm, Km = fm[ok], Km[ok]
        am, bm = _frame(x, i, j, n, Km, fm)
        good = np.abs(bm) > MIN_APEX * D[fm]
        fm, Km, am, bm = fm[good], Km[good], am[good], bm[good]
        pk = _best(fm, np.abs(bm) / D[fm])
        fm, Km, am, bm = fm[pk], Km[pk], am[pk], bm[pk]
        if len(np.setdiff1d(missing, fm)):
            raise ValueError(f"{len(np.setdiff1d(missing, fm))} links have no third particle "
                             "for the tangential derivative of the consistent law")
        fallback[fm] = True
        f, K, a, b = np.r_[f, fm], np.r_[K, Km], np.r_[a, am], np.r_[b, bm]
        side = np.r_[side, np.zeros(len(fm), np.int64)]
        count = np.bincount(f, minlength=L)
    wt = 1.0 / count[f]                                       # average of the two sides
    col = 2 + side
    aD = a / D[f]
    C[:, 0] = np.bincount(f, wt * (-0.5 + aD) / b, L)        # the sides' sum, in order
    C[:, 1] = np.bincount(f, wt * (-0.5 - aD) / b, L)
    C[f, col] += wt / b
    P[f, col] = K
    return P, C, fallback


def build_geometry(x, i, j, n, D, c, ell, S, face_cell, face_c, face_n, face_ell, face_S,
                   V, axi) -> ConsistentGeometry:
    """The stencils and weights of (C2)-(C5) from the model's arrays."""
    t = perp(n)
    tau = np.sum((c - 0.5 * (x[i] + x[j])) * t, 1)
    link_J = t[:, 0] * ell ** 3 / 12.0 if axi else np.zeros(len(i))
    alpha = S * tau + link_J                                              # (C4)
    need = (np.abs(tau) >= SKIP_TAU * D) | (np.abs(link_J) > 0)
    P, C, fallback = tangential_stencil(x, i, j, n, D, need)
    W = alpha[:, None] * C
    W[:, :2] += 0.5 * S[:, None]
    tf = perp(face_n)
    face_J = tf[:, 0] * face_ell ** 3 / 12.0 if axi else np.zeros(len(face_cell))
    face_T = face_S * np.sum((face_c - x[face_cell]) * tf, 1) + face_J   # (C5)
    return ConsistentGeometry(P, W, link_J, face_J, face_T, np.asarray(V, float), fallback)


# ------------------------------------------------------------------ operators (assembly)
def strain_operator(model, wall_faces):
    """B_e (N x 3N CSR, int32 indices when the size allows, each particle once per row): the
    linear part of e_A of (C1), (C4), as the product V^-1 D Phi of the signed incidence D
    (+1 on the row of i, -1 on the row of j of every link; +1 for a free face of its owner)
    and the flux rows Phi (link f: the (C4) stencil n_f.u_{p_k} with weights link_w; free
    face: S n.rig_A(c_f) - J_f theta_A). The product sums each row's repeated particles
    without a sort. Zero weights (the (C3) slots of skipped links, n_k = 0) are left out."""
    N, L, geo = model.n_particles, model.n_links, model.cons
    idx = op.index_dtype(3 * N)
    free = np.ones(model.n_faces, bool)
    free[wall_faces] = False
    fc = np.flatnonzero(free)
    A = model.face_cell[fc].astype(idx)
    F = len(fc)
    # Phi: (L + F) x 3N, link rows of 8 slots (4 particles x 2 DOFs), face rows of 3
    link_vals = (geo.link_w[:, :, None] * model.n[:, None, :]).reshape(L, 8)
    link_cols = (3 * geo.link_p.astype(idx)[:, :, None] + np.arange(2, dtype=idx)).reshape(L, 8)
    fn, S = model.face_n[fc], model.face_S[fc]
    arm = model.face_c[fc] - model.x[A]
    face_vals = np.stack([S * fn[:, 0], S * fn[:, 1], S * cross(arm, fn) - geo.face_J[fc]], 1)
    face_cols = 3 * A[:, None] + np.arange(3, dtype=idx)
    phi = sp.vstack([op.uniform_rows(link_vals, link_cols, 3 * N),
                     op.uniform_rows(face_vals, face_cols, 3 * N)], format="csr")
    i, j = model.link_i, model.link_j
    inv_v = 1.0 / geo.V
    return op.combine_rows(phi, np.r_[np.arange(0, 2 * L + 1, 2), 2 * L + 1 + np.arange(F)],
                           np.r_[np.stack([i, j], 1).ravel(), A],
                           np.r_[np.stack([inv_v[i], -inv_v[j]], 1).ravel(), inv_v[A]], N)


def wall_target(model, walls):
    """(C10) b_f = g(c_f) - eps_g o_f of the ``full`` walls (W, d), any dimension d."""
    g = np.asarray(walls.g, float)
    grad = getattr(walls, "grad", None)
    if grad is None or len(g) == 0:
        return g
    cell = model.face_cell[walls.full]
    nf = model.face_n[walls.full]
    arm = model.face_c[walls.full] - model.x[cell]
    off = arm - np.sum(arm * nf, 1)[:, None] * nf
    eps = 0.5 * (grad + np.swapaxes(grad, 1, 2))
    b = g - np.einsum("wab,wb->wa", eps, off)
    if getattr(model, "axisymmetric", False):   # the r-weighted mean of n.b (C7)
        js = np.divide(model.cons.face_J[walls.full], model.face_S[walls.full],
                       out=np.zeros(len(g)), where=model.face_S[walls.full] > 0)
        spin = np.einsum("wa,wab,wb->w", nf, grad - eps, perp(nf))
        b = b + (js * spin)[:, None] * nf
    return b


def wall_strain(model, walls):
    """Prescribed part of e_A: (1/V_A) sum_walls int_f w n.g ds (C1): S_f n.g(c_f), plus in
    axisymmetric mode J_f n.(grad g) t of a full wall (r linear along the face, (C10))."""
    gn = np.concatenate([np.einsum("ij,ij->i", model.face_n[walls.full], walls.g),
                         walls.value])
    faces = walls.faces
    flux = model.face_S[faces] * gn
    grad = getattr(walls, "grad", None)
    if model.axisymmetric and grad is not None and len(walls.full):
        nf = model.face_n[walls.full]
        flux[:len(walls.full)] += model.cons.face_J[walls.full] * np.einsum(
            "wa,wab,wb->w", nf, grad, perp(nf))
    return np.bincount(model.face_cell[faces], flux, model.n_particles) / model.cons.V


def free_factor(model, contact):
    """g_A of (C5); ``contact``: (F,) True on wall faces."""
    free = ~np.asarray(contact, bool)
    hs = np.bincount(model.face_cell[free], (model.face_h * model.face_S)[free],
                     model.n_particles)
    return 1.0 / (1.0 + model.c_free * hs / model.cons.V)


def traction_shift(model, contact, sigma_n, sigma_t):
    """s_A of (C5) (zero without tractions)."""
    N = model.n_particles
    free = ~np.asarray(contact, bool)
    w = np.zeros(model.n_faces)
    if sigma_n is not None:
        w += model.face_h * model.face_S * np.asarray(sigma_n, float)
    if sigma_t is not None:
        w += model.cons.face_T * np.asarray(sigma_t, float)
    return np.bincount(model.face_cell[free], w[free], N) / (2.0 * model.mu * model.cons.V)


def volumetric_term(model, walls):
    """(B, w, b) of W_vol (C6): W = 1/2 sum w (B u - b)^2, B u - b = e_A + s_A."""
    contact = walls.contact_mask(model.n_faces)
    g = free_factor(model, contact)
    e0 = wall_strain(model, walls) + traction_shift(model, contact, walls.sigma_n,
                                                    getattr(walls, "sigma_t", None))
    return strain_operator(model, walls.faces), model.lam * model.cons.V * g, -e0


def spring_operator(model):
    """(C7): rows [n.Delta_c - (J/S)(theta_j - theta_i), t.Delta_c] of every link (2L x 3N)."""
    N, L = model.n_particles, model.n_links
    i, j, n, c, x = model.link_i, model.link_j, model.n, model.c, model.x
    t = perp(n)
    js = np.divide(model.cons.link_J, model.S, out=np.zeros(L), where=model.S > 0)
    f = np.arange(L)
    rows, cols, vals = [], [], []
    for r0, e, extra in ((2 * f, n, -js), (2 * f + 1, t, np.zeros(L))):
        for p, sign in ((j, 1.0), (i, -1.0)):
            arm = c - x[p]
            for k, v in ((0, e[:, 0]), (1, e[:, 1]), (2, cross(arm, e) + extra)):
                rows.append(r0)
                cols.append(3 * p + k)
                vals.append(sign * v)
    return sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                         (2 * L, 3 * N))


def traction_torque(model, faces, force):
    """(C8): extra torque -J_f (n.T) of a traction force T S_f on free faces ``faces``."""
    S = model.face_S[faces]
    tn = np.divide(np.einsum("ij,ij->i", force, model.face_n[faces]), S,
                   out=np.zeros(len(faces)), where=S > 0)
    return -model.cons.face_J[faces] * tn


# ------------------------------------------------------------ matrix-free (internal forces)
def link_flux(model, u):
    """(C4) flux of every link for u (N, 3), by gathers."""
    geo = model.cons
    un = np.einsum("lkd,ld->lk", u[geo.link_p, :2], model.n)
    return np.sum(geo.link_w * un, 1)


def free_face_flux(model, u, faces):
    """(C4) flux S n.rig_A(c_f) - J_f theta_A of the free faces ``faces``."""
    A = model.face_cell[faces]
    fn = model.face_n[faces]
    arm = model.face_c[faces] - model.x[A]
    return (model.face_S[faces] * (np.sum(fn * u[A, :2], 1) + u[A, 2] * cross(arm, fn))
            - model.cons.face_J[faces] * u[A, 2])


def trace(model, walls, u):
    """e_A (C1) and tr_A = g_A (e_A + s_A) (C5), matrix-free."""
    N = model.n_particles
    contact = walls.contact_mask(model.n_faces)
    free = np.flatnonzero(~contact)
    F = link_flux(model, u)
    VE = (np.bincount(model.link_i, F, N) - np.bincount(model.link_j, F, N)
          + np.bincount(model.face_cell[free], free_face_flux(model, u, free), N))
    e = VE / model.cons.V + wall_strain(model, walls)
    tr = free_factor(model, contact) * (e + traction_shift(model, contact, walls.sigma_n,
                                                          getattr(walls, "sigma_t", None)))
    return e, tr


def volumetric_forces(model, walls, u, p):
    """f_int of W_vol (C6): sum_A p_A d(V_A e_A)/du for the pressures p (N,), as (N, 3)."""
    N, geo = model.n_particles, model.cons
    i, j, n = model.link_i, model.link_j, model.n
    out = np.zeros((N, 3))
    coef = (p[i] - p[j])[:, None] * geo.link_w                    # (L, 4)
    for k in range(2):
        out[:, k] = np.bincount(geo.link_p.ravel(), (coef * n[:, k:k + 1]).ravel(), N)
    free = np.flatnonzero(~walls.contact_mask(model.n_faces))
    A = model.face_cell[free]
    fn, S = model.face_n[free], model.face_S[free]
    arm = model.face_c[free] - model.x[A]
    pa = p[A]
    out[:, 0] += np.bincount(A, pa * S * fn[:, 0], N)
    out[:, 1] += np.bincount(A, pa * S * fn[:, 1], N)
    out[:, 2] += np.bincount(A, pa * (S * cross(arm, fn) - geo.face_J[free]), N)
    return out


def spring_shift(model, u):
    """(C7) shift -(J/S)(theta_j - theta_i) of the normal opening of every link."""
    js = np.divide(model.cons.link_J, model.S, out=np.zeros(model.n_links),
                   where=model.S > 0)
    return -js * (u[model.link_j, 2] - u[model.link_i, 2])


# ------------------------------------------------------------------------- post
def pairwise_volumetric_force(model, p):
    """Pairwise part of the volumetric force on i from j: 1/2 (p_i + p_j) S n (L, 2)."""
    return (0.5 * model.S * (p[model.link_i] + p[model.link_j]))[:, None] * model.n


def particle_stress(model, cf, traction, hoop_arm=None):
    """(C9) Love-Weber stress of the consistent law, (N, 3) or (N, 4) [.., s_tt].

    cf : ContactForces with the spring-only link and wall forces, eps_v = tr_A, hoop_force
        = the 2 mu hoop force; traction : (F, 2) applied traction forces t S_f.
    hoop_arm : (N, 2) centroid - seed (axisymmetric mode).
    """
    N, geo = model.n_particles, model.cons
    i, j = model.link_i, model.link_j
    p = model.lam * cf.eps_v
    wf = cf.wall_faces
    free = np.ones(model.n_faces, bool)
    free[wf] = False
    fr = np.flatnonzero(free)
    Ff = traction[fr] - (p[model.face_cell[fr]] * model.face_S[fr])[:, None] * model.face_n[fr]
    t_link, t_face = perp(model.n), perp(model.face_n)
    cells = np.concatenate([i, j, model.face_cell[wf], model.face_cell[fr]])
    points = np.concatenate([model.c, model.c, model.face_c[wf], model.face_c[fr]])
    forces = np.concatenate([cf.link_force, -cf.link_force, cf.wall_force, Ff])
    arm = points - model.x[cells]
    M = arm[:, :, None] * forces[:, None, :]                       # arm (x) F
    if model.axisymmetric:
        jl = np.divide(geo.link_J, model.S, out=np.zeros(model.n_links), where=model.S > 0)
        jf = np.divide(geo.face_J, model.face_S, out=np.zeros(model.n_faces),
                       where=model.face_S > 0)
        js = np.concatenate([jl, jl, jf[wf], jf[fr]])
        tt = np.concatenate([t_link, t_link, t_face[wf], t_face[fr]])
        M += (js[:, None] * tt)[:, :, None] * forces[:, None, :]   # J t (x) F / S
    sxx = np.bincount(cells, M[:, 0, 0], N)
    syy = np.bincount(cells, M[:, 1, 1], N)
    sxy = np.bincount(cells, 0.5 * (M[:, 0, 1] + M[:, 1, 0]), N)
    if model.axisymmetric:                                          # 2 mu hoop force at centroid
        sxx += hoop_arm[:, 0] * cf.hoop_force
        sxy += 0.5 * hoop_arm[:, 1] * cf.hoop_force
    sigma = np.stack([sxx, syy, sxy], axis=1) / geo.V[:, None]
    sigma[:, :2] += p[:, None]
    if model.axisymmetric:
        sigma = np.column_stack([sigma, 2.0 * model.mu * cf.eps_theta + p])
    return sigma

"""The laws of the DEM, each one term of the elastic energy W (FORMULATION.md).

Every law is written once, here, in the paper's notation, and used by the assembled
stiffness (:mod:`dem_static.assembly`, through :func:`energy_terms`), the matrix-free forces
(:mod:`dem_static.forces`) and the dynamic relaxation alike. Equation numbers are the seed
paper's (``../shared/seed``); "F. n" is section n of FORMULATION.md.

Each term of W is a weighted sum of squares of linear kinematic quantities q = B u - b:
W_term = 1/2 sum_k w_k q_k^2, so its Hessian is B^T diag(w) B and its gradient B^T (w q).
The kinematic operators B are pure geometry (:mod:`dem_static.operators`); the weights w are
the laws below.

Units: SI (Pa, m, N); in axisymmetric mode surfaces and volumes are per radian.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import operators as op

DIM = 2  # d in eqs. 4 and 12 (2D, axisymmetric included)


# ------------------------------------------------------------------ material constants
def spring_modulus(E, nu):
    """K_s = E/(1+nu) = 2 mu, the spring modulus of eq. 16.

    >>> spring_modulus(3.0, 0.5)
    2.0
    """
    return E / (1.0 + nu)


def lame_lambda(E, nu, mode="plane_strain"):
    """lambda = K_v = E nu/((1+nu)(1-2nu)) (eq. 17); plane stress: E nu/(1-nu^2) (F. 1).

    >>> float(lame_lambda(1.0, 0.25)), float(lame_lambda(1.0, 0.25, "plane_stress"))
    (0.4, 0.26666666666666666)
    """
    E, nu = np.asarray(E, float), np.asarray(nu, float)
    if mode == "plane_stress":
        return E * nu / (1.0 - nu**2)
    return E * nu / ((1.0 + nu) * (1.0 - 2.0 * nu))


def free_volume_coefficient(nu, mode="plane_strain"):
    """c in g_i = 1/(1 + d c phi_i): nu/(1-2nu), or nu/(1-nu) in plane stress (eqs. 8-12).

    >>> float(free_volume_coefficient(0.25)), float(free_volume_coefficient(0.25, "plane_stress"))
    (0.5, 0.3333333333333333)
    """
    nu = np.asarray(nu, float)
    return nu / (1.0 - nu) if mode == "plane_stress" else nu / (1.0 - 2.0 * nu)


def series(a, b):
    """Series combination of two half-links of equal length: 2ab/(a+b) (= a if a == b).

    A link between two materials is the two half-links of length D/2 from each seed to the
    face in series (Reuss): exact for a stack loaded across its interfaces.
    """
    return np.where(a == b, a, 2.0 * a * b / (a + b))


# ------------------------------------------------------------------ stiffness of each law
def spring_stiffness(K_s_i, K_s_j, S, D):
    """k_f = K_s S_f / D_f of W_spring = sum_f 1/2 k_f |Delta_f|^2 (eq. 15, first term; the
    tangential spring has the same stiffness, F. 1)."""
    return series(K_s_i, K_s_j) * S / D


def flexion_stiffness(beta, E_i, E_j, I, D):
    """k_flex = beta E I_f / D_f of W_flex = sum_f 1/2 k_flex (theta_j - theta_i)^2 (F. 2)."""
    return beta * series(E_i, E_j) * I / D


def wall_stiffness(K_s, S, h):
    """k_w = K_s S_f / h_f of a wall half-link, W = 1/2 k_w |g - u_c|^2 (F., walls): half the
    energy of a full link to the mirror ghost at D = 2 h_f."""
    return K_s * S / h


def volume_fractions(V_c_links, face_cell, face_volume, contact, c_free):
    """Contact and free volumes, free fraction and g_i (eqs. 4, 6, 12; F. 3).

    ``V_c_links`` (N,) is eq. 4 over the particle links; a free face k that is a contact
    (``contact[k]``: a wall) adds (1/d) h S to V^c, every other one the same to V^F.
    Returns V_c, V_F, phi, g (N,).
    """
    N = len(V_c_links)
    wall = np.asarray(contact, bool)
    V_c = V_c_links + np.bincount(face_cell[wall], face_volume[wall], N)
    V_F = np.bincount(face_cell[~wall], face_volume[~wall], N)
    phi = V_F / (V_c + V_F)
    g = 1.0 / (1.0 + DIM * c_free * phi)                               # eq. 12
    return V_c, V_F, phi, g


def traction_strain_shift(face_cell, face_volume, contact, sigma_n, mu, V):
    """s_i of eps^v_i = g_i (e_i [+ eps^theta_i] + s_i) for loaded free faces (N,).

    The paper's free-volume correction (eqs. 8-12) takes sigma_nn = 0 on every free face.
    With an applied normal traction sigma_n the same balance, eps_nn = (sigma_n - lambda
    eps^v) / (2 mu) on the face, gives the shift s_i = (d / (2 mu_i V_i)) sum_{loaded free f}
    V^F_f sigma_n,f: zero without tractions (the paper's law), and it makes uniform stress
    states under tractions exact on lattices (an extension, README "The model").
    """
    N = len(V)
    if sigma_n is None:
        return np.zeros(N)
    free = ~np.asarray(contact, bool)
    w = face_volume[free] * np.asarray(sigma_n, float)[free]
    return DIM * np.bincount(face_cell[free], w, N) / (2.0 * mu * V)


def volumetric_weight(lam, V, g):
    """w_i = lambda V_i g_i of W_vol = sum_i 1/2 lambda V_i g_i (e_i + s_i)^2 (eqs. 13-15):
    its gradient is eq. 15's second term, the normal force lambda S (eps^v_i + eps^v_j)/2."""
    return lam * V * g


def hoop_moments(x, A, offsets, vertices, hoop="seed"):
    """Offsets d_i and moments m_k = (1/r_i) int (z - z_i)^k dA (k = 0, 1, 2) of the hoop law.

    Axisymmetric hoop energy (eqs. 18-20, F. 4). "seed" (eq. 20): m0 = A_i / r_i, m1 = m2 = 0,
    d_i = 0, i.e. W = 1/2 2 mu A_i r_i (u_r,i/r_i)^2. "cell": a particle moves rigidly,
    u_r(x) = u_r,i - theta_i (z - z_i), so its hoop energy 1/2 int 2 mu (u_r / r)^2 r dA, with
    1/r taken at the seed, is mu [m0 u_r,i^2 - 2 m1 u_r,i theta_i + m2 theta_i^2]; the
    volumetric term takes the volume-averaged hoop strain (u_r,i - d_i theta_i) / r_i,
    d_i = zbar_i - z_i. Taking 1/r at the seed keeps the law identical to eq. 20 for theta = 0,
    so u_r = a r stays exact. Returns d (N,), m (3, N).
    """
    n = len(x)
    if hoop == "seed":
        return np.zeros(n), np.stack([A / x[:, 0], np.zeros(n), np.zeros(n)])
    from meshing.ragged import next_vertex, owner
    cell = owner(offsets)
    nxt = next_vertex(offsets)
    p, q = vertices - x[cell], vertices[nxt] - x[cell]   # relative to the seed: no cancellation
    cross = p[:, 0] * q[:, 1] - q[:, 0] * p[:, 1]
    s1 = np.bincount(cell, cross * (p[:, 1] + q[:, 1]), n) / 6.0            # int (z - z_i)
    s2 = np.bincount(cell, cross * (p[:, 1] ** 2 + p[:, 1] * q[:, 1] + q[:, 1] ** 2), n) / 12.0
    r = x[:, 0]
    return s1 / A, np.stack([A / r, s1 / r, s2 / r])


def hoop_weights(mu, m):
    """W_hoop = mu [m0 u_r^2 - 2 m1 u_r theta + m2 theta^2] written as the two squares
    mu m0 (u_r - (m1/m0) theta)^2 + mu (m2 - m1^2/m0) theta^2 (eq. 20 for the seed law):
    returns (m1/m0, 2 mu m0, 2 mu (m2 - m1^2/m0))."""
    m0, m1, m2 = m
    return m1 / m0, 2.0 * mu * m0, 2.0 * mu * np.maximum(m2 - m1 * m1 / m0, 0.0)


# ------------------------------------------------------------------ forces of each law
def hoop_forces(mu, m, d, A, u_r, theta, sigma_v):
    """Radial force and torque of the hoop law on each particle at (u_r, theta) (eq. 20:
    -(2 mu eps^theta + lambda eps^v) A_i for the seed law), with sigma_v = lambda eps^v."""
    m0, m1, m2 = m
    force = -2.0 * mu * (m0 * u_r - m1 * theta) - sigma_v * A
    torque = 2.0 * mu * (m1 * u_r - m2 * theta) + sigma_v * A * d
    return force, torque


# ------------------------------------------------------------------ the energy as terms
@dataclass(eq=False)
class Term:
    """W_term = 1/2 sum_k w_k (B u - b)_k^2: ``B`` (M x 3N COO), ``w`` (M,), ``b`` (M,)."""

    name: str
    B: object
    w: np.ndarray
    b: np.ndarray | float = 0.0


def wall_term(model, walls) -> Term:
    """Wall half-link springs 1/2 k_w |g - u_c|^2, rollers their normal part (F., walls)."""
    import scipy.sparse as sp

    N = model.n_particles
    cell = model.face_cell[walls.full]
    full = op.point_displacement(N, cell, model.face_c[walls.full] - model.x[cell])
    rcell = model.face_cell[walls.roller]
    roller = op.normal_displacement(N, rcell, model.face_c[walls.roller] - model.x[rcell],
                                    model.face_n[walls.roller])
    if model.volumetric == "consistent" and model.axisymmetric:
        # consistent.py (C7) for the half-links: the normal spring stretches with the
        # r-weighted mean opening, n.(g - u_c) + (J/S) theta (exact for a uniform g)
        js = np.divide(model.cons.face_J, model.face_S, out=np.zeros(model.n_faces),
                       where=model.face_S > 0)
        jf, nf = js[walls.full], model.face_n[walls.full]
        m, r = np.arange(len(cell)), np.arange(len(rcell))
        full = op.coo_sum(full, op.coo(np.r_[2 * m, 2 * m + 1], np.r_[3 * cell + 2, 3 * cell + 2],
                                       np.r_[-jf * nf[:, 0], -jf * nf[:, 1]], full.shape))
        roller = op.coo_sum(roller, op.coo(r, 3 * rcell + 2, -js[walls.roller], roller.shape))
    B = sp.vstack([full, roller], format="coo")
    w = np.concatenate([np.repeat(model.k_wall[walls.full], 2), model.k_wall[walls.roller]])
    b = np.concatenate([np.ravel(walls.g), walls.value])
    return Term("walls", B, w, b)


def raw_strain_constant(model, walls) -> np.ndarray:
    """Prescribed part of e_i: (1/V_i) sum_walls S_f n_f.g_f (F., walls)."""
    N = model.n_particles
    gn = np.concatenate([np.einsum("ij,ij->i", model.face_n[walls.full], walls.g), walls.value])
    faces = walls.faces
    return np.bincount(model.face_cell[faces], model.face_S[faces] * gn, N) / model.V


def energy_terms(model, walls) -> list[Term]:
    """Every term of W (F. "Elastic energy", terms 1-4, and the walls)."""
    consistent = model.volumetric == "consistent"
    if consistent and model.axisymmetric:      # consistent.py (C7): r-weighted springs
        from .consistent import spring_operator
        B_spring = spring_operator(model)
    else:
        B_spring = op.relative_displacement(model)
    terms = [Term("springs", B_spring, np.repeat(model.k_spring, 2)),
             wall_term(model, walls)]                                              # 1, eq. 15
    if model.beta > 0:
        terms.append(Term("flexion", op.rotation_jump(model), model.k_flex))     # 2
    if model.axisymmetric:                                                      # 4, eq. 20
        ratio, w_ur, w_own = hoop_weights(model.mu, model.hoop_m)
        terms.append(Term("hoop", op.hoop_combination(model, ratio), w_ur))
        if np.any(w_own > 0):
            terms.append(Term("hoop_inertia", op.particle_rotation(model), w_own))
    if consistent and np.any(model.lam != 0):  # consistent.py (C6)
        from .consistent import volumetric_term
        B, w, b = volumetric_term(model, walls)
        terms.append(Term("volumetric", B, w, b))
    elif np.any(model.lam != 0):               # nu = 0 everywhere: no volumetric term
        contact = walls.contact_mask(model.n_faces)
        g = volume_fractions(model.V_c_links, model.face_cell, model.face_volume, contact,
                             model.c_free)[3]
        B_e = op.raw_volumetric_strain(model, walls.faces)
        if model.axisymmetric:
            B_e = op.coo_sum(B_e, op.hoop_strain(model))    # e_i + eps^theta_i
        e0 = raw_strain_constant(model, walls) + traction_strain_shift(
            model.face_cell, model.face_volume, contact, walls.sigma_n, model.mu, model.V)
        terms.append(Term("volumetric", B_e, volumetric_weight(model.lam, model.V, g), -e0))
    return terms

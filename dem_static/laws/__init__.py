"""The laws of the DEM, each one term of the elastic energy W (docs/formulation.md).

Every law is written once, here, in the paper's notation, and used by the assembled
stiffness (:mod:`dem_static.assembly`, through :func:`energy_terms`), the matrix-free forces
(:mod:`dem_static.forces`) and the dynamic relaxation alike. Equation numbers are the seed
paper's (docs/formulation.md, "Sources"); "F. n" is section n of docs/formulation.md.

Each term of W is a weighted sum of squares of linear kinematic quantities q = B u - b:
W_term = 1/2 sum_k w_k q_k^2, so its Hessian is B^T diag(w) B and its gradient B^T (w q).
The kinematic operators B are pure geometry (:mod:`dem_static.operators`); the weights w are
the laws below.

Units: SI (Pa, m, N); in axisymmetric mode surfaces and volumes are per radian.
"""

from __future__ import annotations

import numpy as np

from meshing.ragged import rows as take_rows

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


def rotation_jump(mu_i, mu_j, h_i, h_j):
    """c_f of the flexion law across a material interface (consistent law, (C11) of
    laws/consistent.py): the rotation jump of the piecewise-affine state, theta_j - theta_i =
    c_f t.Delta_f, with h_i, h_j the seeds' distances to the face. Traction continuity gives
    2 mu_i eps_nt,i = 2 mu_j eps_nt,j = sigma_nt, the jump of the rotation is eps_nt,j -
    eps_nt,i and t.Delta_f = h_i eps_nt,i + h_j eps_nt,j, so
        c_f = (1/(2 mu_j) - 1/(2 mu_i)) / (h_i/(2 mu_i) + h_j/(2 mu_j))   (0 if mu_i = mu_j).

    >>> float(rotation_jump(1.0, 1.0, 0.5, 0.5)), float(rotation_jump(1.0, 2.0, 1.0, 1.0))
    (0.0, -0.3333333333333333)
    """
    return (0.5 / mu_j - 0.5 / mu_i) / (0.5 * h_i / mu_i + 0.5 * h_j / mu_j)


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
    states under tractions exact on lattices (an extension, docs/model.md).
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
class Term:
    """W_term = 1/2 sum_k w_k (B u - b)_k^2, with ``w`` (M,) and ``b`` (M,) or a scalar.

    The operator B (M x 3N) is given either as a sparse matrix ``B`` (any ragged rows, e.g.
    the volumetric strain of a cell), or as dense **row groups**: ``particles`` (G, p) and
    ``rows`` (G, r, 3p), group g holding the rows g r ... g r + r - 1 of B on the 3p DOFs of
    its p particles (a link: p = 2; a wall or a particle law: p = 1). The assembly stacks a
    grouped term's rows into its CSR operator directly (uniform rows, no sort), and the COO
    matrix :attr:`B` is built from the groups only when asked for.
    """

    def __init__(self, name, B=None, w=None, b=0.0, particles=None, rows=None, n_dofs=None):
        if (B is None) == (rows is None):
            raise ValueError("a Term needs exactly one of B or (particles, rows)")
        self.name, self._B, self.w, self.b = name, B, w, b
        self.particles, self.rows = particles, rows
        self.n_dofs = n_dofs if B is None else B.shape[1]

    @property
    def grouped(self) -> bool:
        return self.rows is not None

    @property
    def n_rows(self) -> int:
        return self._B.shape[0] if self._B is not None else self.rows.shape[0] * self.rows.shape[1]

    @property
    def B(self):
        """The operator (M x 3N COO); built from the row groups of a grouped term."""
        if self._B is None:
            G, r, k = self.rows.shape
            dofs = (3 * self.particles[:, :, None] + np.arange(3)).reshape(G, 1, k)
            self._B = op.coo(np.broadcast_to(np.arange(G * r).reshape(G, r, 1), (G, r, k)),
                             np.broadcast_to(dofs, (G, r, k)), self.rows, (G * r, self.n_dofs))
        return self._B


def _link_rows(arm_i, arm_j, e):
    """(L, 6) rows e.(u_j + theta_j k x arm_j - u_i - theta_i k x arm_i) on the [i, j] DOFs."""
    return np.stack([-e[:, 0], -e[:, 1], -cross2(arm_i, e), e[:, 0], e[:, 1],
                     cross2(arm_j, e)], axis=1)


def cross2(a, b):
    """z component of a x b for (M, 2) arrays."""
    return a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]


def spring_rows(model) -> np.ndarray:
    """(L, 2, 6) rows of the spring operator on [i, j]: Delta_f in x and y (F. "Relative
    displacement"), or with the consistent law in axisymmetric mode its (n, t) components
    with the r-weighted mean normal opening n.Delta_c - (J/S)(theta_j - theta_i) (C7)."""
    L = model.n_links
    arm_i = model.c - take_rows(model.x, model.link_i)
    arm_j = model.c - take_rows(model.x, model.link_j)
    if model.volumetric == "consistent" and model.axisymmetric:
        n = model.n
        t = np.stack([-n[:, 1], n[:, 0]], axis=1)
        rn, rt = _link_rows(arm_i, arm_j, n), _link_rows(arm_i, arm_j, t)
        js = np.divide(model.cons.link_J, model.S, out=np.zeros(L), where=model.S > 0)
        rn[:, 2] += js
        rn[:, 5] -= js
        return np.stack([rn, rt], axis=1)
    rows = np.zeros((L, 2, 6))          # _link_rows with e = e_x, e_y, written out
    rows[:, 0, 0], rows[:, 0, 3] = -1.0, 1.0
    rows[:, 0, 2], rows[:, 0, 5] = arm_i[:, 1], -arm_j[:, 1]
    rows[:, 1, 1], rows[:, 1, 4] = -1.0, 1.0
    rows[:, 1, 2], rows[:, 1, 5] = -arm_i[:, 0], arm_j[:, 0]
    return rows


def wall_term(model, walls) -> Term:
    """Wall half-links 1/2 k_w |g - u_c|^2, rollers their normal part (F., walls): one
    grouped term of two rows per wall face (a roller's second row has weight 0)."""
    N = model.n_particles
    cell, rcell = model.face_cell[walls.full], model.face_cell[walls.roller]
    arm = take_rows(model.face_c, walls.full) - take_rows(model.x, cell)
    one, zero = np.ones(len(cell)), np.zeros(len(cell))
    full = np.stack([np.stack([one, zero, -arm[:, 1]], 1), np.stack([zero, one, arm[:, 0]], 1)],
                    axis=1)                                               # (W, 2, 3)
    rn = model.face_n[walls.roller]
    roller = np.zeros((len(rcell), 2, 3))
    roller[:, 0, :2] = rn
    roller[:, 0, 2] = cross2(model.face_c[walls.roller] - model.x[rcell], rn)
    if model.volumetric == "consistent" and model.axisymmetric:
        # consistent.py (C7) for the half-links: the normal spring stretches with the
        # r-weighted mean opening, n.(g - u_c) + (J/S) theta (exact for a uniform g)
        js = np.divide(model.cons.face_J, model.face_S, out=np.zeros(model.n_faces),
                       where=model.face_S > 0)
        jf, nf = js[walls.full], model.face_n[walls.full]
        full[:, 0, 2] -= jf * nf[:, 0]
        full[:, 1, 2] -= jf * nf[:, 1]
        roller[:, 0, 2] -= js[walls.roller]
    k_roller = model.k_wall[walls.roller]
    w = np.concatenate([np.repeat(model.k_wall[walls.full], 2),
                        np.stack([k_roller, np.zeros_like(k_roller)], 1).ravel()])
    value = np.asarray(walls.value, float)
    target = walls.g
    if model.volumetric == "consistent":        # consistent.py (C10)
        from .consistent import wall_target
        target = wall_target(model, walls)
    b = np.concatenate([np.ravel(target), np.stack([value, np.zeros_like(value)], 1).ravel()])
    return Term("walls", w=w, b=b, particles=np.concatenate([cell, rcell])[:, None],
                rows=np.concatenate([full, roller]), n_dofs=3 * N)


def interface_rotation(model):
    """(c_f, links) of (C11) on the links whose two particles differ in mu."""
    i, j = model.link_i, model.link_j
    f = np.flatnonzero(model.mu[i] != model.mu[j])
    h_i = np.sum((model.c[f] - model.x[i[f]]) * model.n[f], 1)
    return rotation_jump(model.mu[i[f]], model.mu[j[f]], h_i, model.D[f] - h_i), f


def raw_strain_constant(model, walls) -> np.ndarray:
    """Prescribed part of e_i: (1/V_i) sum_walls S_f n_f.g_f (F., walls)."""
    N = model.n_particles
    gn = np.concatenate([np.einsum("ij,ij->i", model.face_n[walls.full], walls.g), walls.value])
    faces = walls.faces
    return np.bincount(model.face_cell[faces], model.face_S[faces] * gn, N) / model.V


def energy_terms(model, walls) -> list[Term]:
    """Every term of W (F. "Elastic energy", terms 1-4, and the walls)."""
    consistent = model.volumetric == "consistent"
    N, links = model.n_particles, np.stack([model.link_i, model.link_j], axis=1)
    L = model.n_links
    terms = [Term("springs", w=np.repeat(model.k_spring, 2), particles=links,
                  rows=spring_rows(model), n_dofs=3 * N)]                  # 1, eq. 15
    terms.append(wall_term(model, walls))
    if model.beta > 0:                                                      # 2
        flex = np.zeros((L, 1, 6))
        flex[:, 0, 2], flex[:, 0, 5] = -1.0, 1.0
        if consistent:                      # consistent.py (C11): theta_j - theta_i - c t.Delta
            c, f = interface_rotation(model)
            if f.size:
                n = model.n[f]
                t = np.stack([-n[:, 1], n[:, 0]], axis=1)
                arm_i = model.c[f] - model.x[model.link_i[f]]
                arm_j = model.c[f] - model.x[model.link_j[f]]
                flex[f, 0] -= c[:, None] * _link_rows(arm_i, arm_j, t)
        terms.append(Term("flexion", w=model.k_flex, particles=links, rows=flex, n_dofs=3 * N))
    if model.axisymmetric:                                                      # 4, eq. 20
        ratio, w_ur, w_own = hoop_weights(model.mu, model.hoop_m)
        own = np.arange(N)[:, None]
        rows = np.zeros((N, 2, 3))
        rows[:, 0, 0], rows[:, 0, 2], rows[:, 1, 2] = 1.0, -ratio, 1.0
        terms.append(Term("hoop", w=np.stack([w_ur, w_own], 1).ravel(), particles=own,
                          rows=rows, n_dofs=3 * N))
    if consistent and np.any(model.lam != 0):  # consistent.py (C6)
        from .consistent import volumetric_term
        B, w, b = volumetric_term(model, walls)
        terms.append(Term("volumetric", B, w, b))
    elif np.any(model.lam != 0):               # nu = 0 everywhere: no volumetric term
        contact = walls.contact_mask(model.n_faces)
        g = volume_fractions(model.V_c_links, model.face_cell, model.face_volume, contact,
                             model.c_free)[3]
        B_e = op.raw_volumetric_strain(model, walls.faces, hoop=model.axisymmetric)
        e0 = raw_strain_constant(model, walls) + traction_strain_shift(
            model.face_cell, model.face_volume, contact, walls.sigma_n, model.mu, model.V)
        terms.append(Term("volumetric", B_e, volumetric_weight(model.lam, model.V, g), -e0))
    return terms

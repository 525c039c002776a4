"""Recovered stresses and the Zienkiewicz-Zhu error estimate (issue 11, items 3 and 4).

The particle stress sigma_i (:func:`dem_static.post.particle_stress`) is the average of the
stress over cell i (its w-weighted average: w = t, or r in axisymmetric mode), i.e. the
value of a smooth field at the cell's w-centroid, h/2 inside the surface for a boundary cell.
This module builds a smooth field from those averages by superconvergent patch recovery in
the spirit of Zienkiewicz and Zhu (1992, SPR):

(R1) Patch of particle i: i and its link neighbours in the same region (1-ring), or the
     neighbours of those too (2-ring). Interface links end a patch: the stress may jump across
     a material interface.
(R2) Fit: per stress component, the polynomial sigma*_i(x) = sum_k a_k phi_k((x - x_i)/s_i)
     (phi = 1, xi, eta; with ``degree=2`` also xi^2, xi eta, eta^2; s_i = sqrt(A_i)) that
     minimises sum_{k in patch} (sigma*_i(c_k) - sigma_k)^2 at the cell centroids c_k. All
     particles at once: stacked normal equations (N, nb, nb) solved by a batched
     eigen-decomposition (a pseudo-inverse, so a patch without extent in one direction, e.g.
     a single row of cells, gives a zero slope there instead of a singular system).
(R2') Boundary patches: the known stress components on the free and roller faces of the
     patch members enter the fit as weighted least-squares rows at the face centroids
     (:func:`traction_rows`: sigma_nn = t . n on free and loaded faces, sigma_nt = 0 on
     rollers; weight TRACTION_WEIGHT = 10 against a particle's row). The components are
     then fitted together (an (nb nc)-square system per particle). It corrects the
     extrapolated normal stress at the boundary; the tangential stress (the hoop stress at
     a loaded hole) stays a linear extrapolation (verification/results/recovery_boundary.md).
(R3) Boundary particles (a free face, a wall face or an interface link) take ZZ's rule: their
     field is the mean of the fits of their interior neighbours (same region), evaluated at
     their own points; a boundary particle without interior neighbour keeps its own fit.
(R4) The recovered field at any point y of cell i is the field of particle i at y
     (:meth:`Recovery.evaluate`); at the seeds: :attr:`Recovery.stress`; on free faces
     (:func:`surface_stress`): the field at the face centroid with the exact traction
     sigma n = t imposed on every face that is not a wall (t = 0 on a free face), and
     sigma_nt = 0 on rollers (their tangential motion is free).

(P1) A scene's particle stress with ``particle_stress = "recovered"`` (:func:`seed_stress`):
     the field of (R1)-(R3) with 2-ring patches at the seeds, from the Love-Weber cell
     averages: first order or better on random cells, where the cell average is not
     (docs/stresses.md, "The reported particle stress").

Error estimate (ZZ 1987), with the compliance C^-1 of the particle's material and mode:

(E1) eta_i^2 = V_i (sigma_i - sigma*_i(c_i)) : C^-1 (sigma_i - sigma*_i(c_i)): the energy of
     the difference between the particle's average and the recovered field at its centroid
     (for a linear fit, the recovered cell average): an estimate of the error of the cell
     averages. eta^2 = sum eta_i^2; relative: eta / ||sigma*||_E, ||sigma*||_E^2 = sum V_i
     sigma*_i : C^-1 sigma*_i, globally and per region.
(E3) Pointwise: e_i = max_c |sigma_i - sigma**(x_i)|, the reported particle stress against
     the 2-ring quadratic recovered field at the seed (:func:`pointwise_indicator`); max e_i
     estimates the largest error of the reported stress (``--target-on stress``).
(E2) Section resultants: the difference between the link-force resultant and the integral of
     the recovered traction sigma* n over the section (:func:`section_estimates`; a scene
     run reports it as ``recovered_difference``, its ``estimate`` is the extrapolation of
     dem_static/scene/extrapolate.py, which follows the true error far better).

    >>> from dem_static import Material, Problem, build_model, solve
    >>> from dem_static.gallery.lattices import square_lattice
    >>> p = Problem(build_model(square_lattice(4, 4, 0.25), Material(1.0, 0.25)))
    >>> p.prescribe("bottom", (0.0, 0.0)); p.traction("top", (0.0, 1e-3))
    >>> rec = recover(p, solve(p))
    >>> rec.stress.shape, float(abs(stress_at(p, rec, [[0.5, 1.0]])[0, 1] - 1e-3)) < 1e-4
    ((16, 3), True)

3D models (:class:`~dem_static.solid.Model3D`) go through the same functions: the particle
stress (:func:`dem_static.solid.post.particle_stress`, components
``Model3D.stress_components``), the fits
with the monomials of (x, y, z) scaled by s_i = V_i^(1/3), (R3), the surface stress on the
free faces (sigma n = t imposed), the indicators with the 3D compliance, and
:func:`stress_at` on points (n, 3) located in the convex cells by their face planes; the
section difference (E2) of a planar cut is :func:`dem_static.solid.post.recovered_difference`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from .errors import DemStaticError

PINV_TOL = 1e-8          # relative eigenvalue below which a fit direction is dropped
TRACTION_WEIGHT = 10.0   # weight of a traction row against a particle's row (R2')
PARTICLE_RINGS = 2       # patch of the reported particle stress (P1, seed_stress)
ESTIMATE_RINGS, ESTIMATE_DEGREE = 2, 2   # the field of the pointwise estimate (E3)
PARTICLE_STRESSES = ("love_weber", "recovered")   # scene key particle_stress, default first
_PAIRS_3D = ((0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1))


class OutsideError(DemStaticError, ValueError):
    """A point where the recovered stress was asked lies outside the body."""


@dataclass(eq=False)
class Recovery:
    """The recovered stress field of one solution (see module doc).

    coef : (N, nb, nc) polynomial coefficients of every particle's own fit (R2), about its
        seed in units of its scale
    donor_ptr, donor_idx : the fits whose mean is particle i's field (R3): donors of i are
        ``donor_idx[donor_ptr[i]:donor_ptr[i+1]]``
    stress : (N, nc) the field at the seeds; ``centroid`` : (N, nc) at the cell centroids
    raw : (N, nc) the particle stresses it was recovered from
    boundary : (N,) bool, particles of rule (R3)
    indicator : (N,) eta_i^2 of (E1) (J; per radian in axisymmetric mode)
    energy : (N,) V_i sigma*_i : C^-1 sigma*_i
    """

    components: tuple
    degree: int
    x: np.ndarray
    scale: np.ndarray
    coef: np.ndarray
    donor_ptr: np.ndarray
    donor_idx: np.ndarray
    stress: np.ndarray
    centroid: np.ndarray
    raw: np.ndarray
    boundary: np.ndarray
    indicator: np.ndarray
    energy: np.ndarray

    def evaluate(self, particles, points) -> np.ndarray:
        """The field of ``particles`` (n,) at ``points`` (n, 2): (n, nc)."""
        particles = np.asarray(particles, np.int64)
        points = np.atleast_2d(np.asarray(points, float))
        counts = np.diff(self.donor_ptr)[particles]
        row = np.repeat(np.arange(len(particles)), counts)
        start = np.repeat(self.donor_ptr[particles], counts)
        local = np.arange(len(row)) - np.repeat(np.cumsum(counts) - counts, counts)
        d = self.donor_idx[start + local]
        phi = basis((points[row] - self.x[d]) / self.scale[d, None], self.degree)
        vals = np.einsum("pb,pbc->pc", phi, self.coef[d])
        G = sp.csr_matrix((np.ones(len(row)), (row, np.arange(len(row)))),
                          (len(particles), len(row)))
        return np.asarray(G @ vals) / counts[:, None]

    @property
    def estimate(self) -> float:
        """eta = sqrt(sum eta_i^2) (E1)."""
        return float(np.sqrt(self.indicator.sum()))

    @property
    def relative(self) -> float:
        """eta / ||sigma*||_E (0 when the recovered field has no energy)."""
        e = float(np.sqrt(self.energy.sum()))
        return self.estimate / e if e > 0 else 0.0


def basis(xi, degree) -> np.ndarray:
    """Monomials of (R2) at scaled offsets ``xi`` (n, d): 1 + d linear terms, with
    ``degree=2`` also the d(d+1)/2 quadratic ones: (n, 3) or (n, 6) in 2D, (n, 4) or (n, 10)
    in 3D."""
    d = xi.shape[1]
    cols = [np.ones(len(xi))] + [xi[:, a] for a in range(d)]
    if degree == 2:
        cols += [xi[:, a] * xi[:, b] for a in range(d) for b in range(a, d)]
    return np.stack(cols, axis=1)


def n_basis(dim, degree) -> int:
    """Number of monomials of :func:`basis`."""
    return 1 + dim + (dim * (dim + 1) // 2 if degree == 2 else 0)


def _adjacency(m) -> sp.csr_matrix:
    """Same-region link graph with the diagonal (N x N, 0/1)."""
    same = m.region[m.link_i] == m.region[m.link_j]
    i, j = m.link_i[same], m.link_j[same]
    N = m.n_particles
    A = sp.coo_matrix((np.ones(2 * len(i) + N), (np.r_[i, j, np.arange(N)],
                                                  np.r_[j, i, np.arange(N)])), (N, N)).tocsr()
    A.data[:] = 1.0
    return A


def boundary_particles(m) -> np.ndarray:
    """(N,) bool: particles with a free or wall face, or an interface link (R3)."""
    b = np.zeros(m.n_particles, bool)
    b[m.face_cell] = True
    cut = m.region[m.link_i] != m.region[m.link_j]
    b[m.link_i[cut]] = True
    b[m.link_j[cut]] = True
    return b


def traction_rows(problem) -> tuple:
    """(R2') the known boundary stresses as linear conditions ``V_f . sigma = t_f``:
    ``(faces (R,), V (R, nc), t (R,))``, one row per condition (a face may give several). A
    face that is not a wall (free or loaded) gives sigma_nn = t . n (t the applied traction,
    0 on a free face); a roller gives sigma_nt = 0 along each tangent of the face (one in
    2D, two in 3D); prescribed walls give none. Plane (sxx, syy, sxy), axisymmetric (srr,
    szz, srz, stt) and 3D Voigt (sxx syy szz syz sxz sxy) components, the same rows.

    Only the normal component is imposed on free faces: on a curved boundary the faces are
    chords whose normals are off the true normal by up to half a chord angle, and the
    tangential condition sigma_nt = t . tau then disagrees with the smooth field by about
    (sigma_tt - sigma_nn) times that angle (2.7 % of p on the Lamé LAME_GRADING mesh, where
    imposing it made the boundary error worse: 4.5e-3 against 3.7e-3 of p)."""
    m = problem.model
    d = m.dim
    nc = 6 if d == 3 else 4 if m.axisymmetric else 3
    if not m.n_faces:
        return np.zeros(0, np.int64), np.zeros((0, nc)), np.zeros(0)
    walls = problem.walls()
    S = m.face_S
    roller = np.zeros(m.n_faces, bool)
    roller[np.asarray(walls.roller, np.int64)] = True
    roller &= S > 0
    free = np.flatnonzero(~walls.contact_mask(m.n_faces) & (S > 0))
    n = m.face_n
    t = np.divide(problem.traction_forces(), S[:, None], out=np.zeros((m.n_faces, d)),
                  where=S[:, None] > 0)
    rf = np.flatnonzero(roller)
    tangents = _tangents(n[rf])                        # (d - 1) per roller face
    faces = np.concatenate([free] + [rf] * len(tangents))
    a = np.concatenate([n[free]] + tangents)           # the row of a . sigma b, b = n
    V = voigt_row(a, n[faces], m)
    rhs = np.concatenate([np.sum(t[free] * n[free], 1), np.zeros(len(faces) - len(free))])
    order = np.argsort(faces, kind="stable")
    return faces[order], V[order], rhs[order]


def _tangents(n) -> list:
    """Unit tangents of the unit normals ``n`` (F, d): [tau] in 2D, [t1, t2] in 3D."""
    if n.shape[1] == 2:
        return [np.stack([-n[:, 1], n[:, 0]], axis=1)]
    e = np.eye(3)[np.argmin(np.abs(n), axis=1)]        # the axis least along n
    t1 = np.cross(n, e)
    t1 /= np.linalg.norm(t1, axis=1, keepdims=True)
    return [t1, np.cross(n, t1)]


def voigt_row(a, b, m) -> np.ndarray:
    """The coefficients V (F, nc) of a . sigma b in the model's stress components."""
    if m.dim == 3:                                     # sxx syy szz syz sxz sxy
        return np.stack([a[:, 0] * b[:, 0], a[:, 1] * b[:, 1], a[:, 2] * b[:, 2],
                         a[:, 1] * b[:, 2] + a[:, 2] * b[:, 1],
                         a[:, 0] * b[:, 2] + a[:, 2] * b[:, 0],
                         a[:, 0] * b[:, 1] + a[:, 1] * b[:, 0]], axis=1)
    V = [a[:, 0] * b[:, 0], a[:, 1] * b[:, 1], a[:, 0] * b[:, 1] + a[:, 1] * b[:, 0]]
    if m.axisymmetric:                                 # srr szz srz stt
        V.append(np.zeros(len(a)))
    return np.stack(V, axis=1)


def fit(m, sigma, rings=1, degree=1, points=None, rows=None, weight=TRACTION_WEIGHT,
        adjacency=None) -> np.ndarray:
    """(R2): coefficients (N, nb, nc) of every particle's least-squares patch fit.

    ``points`` (N, d): where each particle's value is sampled (default the w-centroids).
    ``degree=2`` is used only where the patch has at least 9 particles (3D: 16; else
    linear). ``rows``: the traction conditions of :func:`traction_rows`, added with
    ``weight`` at the centroids of the boundary faces of every patch member (R2').
    ``adjacency``: :func:`_adjacency` of ``m``, if at hand."""
    N = m.n_particles
    x = m.x
    s = m.cell_size                     # sqrt(A_i) in 2D, V_i^(1/3) in 3D
    c = m.weight_centroid if points is None else points
    A1 = _adjacency(m) if adjacency is None else adjacency
    A = A1 if rings == 1 else (A1 @ A1).tocsr()
    A.sum_duplicates()
    A.data[:] = 1.0
    A.sort_indices()
    # the patch of particle i: row i of A (own = i, k its members), rows one after another
    own = np.repeat(np.arange(N), np.diff(A.indptr))
    k = A.indices
    nb, lin = n_basis(m.dim, degree), n_basis(m.dim, 1)
    phi = basis((c[k] - x[own]) / s[own, None], degree)          # (P, nb)
    nc = sigma.shape[1]
    M, R = _patch_sums(own, phi, sigma[k], N)
    small = None
    if degree == 2:                    # small patches: the quadratic terms are dropped
        small = np.bincount(own, minlength=N) < (9 if m.dim == 2 else 16)
        M[small, lin:, :] = 0.0
        M[small, :, lin:] = 0.0
        R[small, lin:, :] = 0.0
    if rows is None or not len(rows[0]):
        return _pinv_solve(M, R)
    faces, V, t = rows
    # (patch owner, face) pairs: the faces of the patch members
    F = sp.csr_matrix((np.ones(len(faces)), (m.face_cell[faces], np.arange(len(faces)))),
                      (N, len(faces)))
    PF = (A @ F).tocoo()
    # only the patches that hold a boundary face couple their components: the others keep
    # the plain (nb x nb) fit, solved for all at once
    coef = _pinv_solve(M, R)
    owners, po = np.unique(PF.row, return_inverse=True)
    pf = PF.col
    n = len(owners)
    ph = basis((m.face_c[faces[pf]] - x[owners[po]]) / s[owners[po], None], degree)  # (Q, nb)
    if small is not None:
        ph[small[owners[po]], lin:] = 0.0
    VtV = V[pf][:, :, None] * V[pf][:, None, :]                     # (Q, nc, nc)
    Vtt = V[pf] * t[pf][:, None]                                    # (Q, nc)
    Gq = sp.csr_matrix((np.full(len(po), weight), (po, np.arange(len(po)))), (n, len(po)))
    K = np.einsum("qb,qd,qac->qbadc", ph, ph, VtV).reshape(len(po), -1)
    K = np.asarray(Gq @ K).reshape(n, nb, nc, nb, nc)
    b = np.asarray(Gq @ (ph[:, :, None] * Vtt[:, None, :]).reshape(len(po), -1))
    eye = np.eye(nc)
    K += M[owners][:, :, None, :, None] * eye[None, None, :, None, :]
    b = b.reshape(n, nb, nc) + R[owners]
    sol = _pinv_solve(K.reshape(n, nb * nc, nb * nc), b.reshape(n, nb * nc, 1))
    coef[owners] = sol.reshape(n, nb, nc)
    return coef


def _patch_sums(own, phi, values, N) -> tuple:
    """The normal matrices M (N, nb, nb) = sum phi phi^T and right-hand sides R (N, nb, nc)
    = sum phi values^T over the rows of ``phi`` (P, nb) and ``values`` (P, nc) of each patch
    owner (``own`` (P,)): one column pair at a time (no (P, nb, nb) products), the
    symmetric half of M once."""
    nb, nc = phi.shape[1], values.shape[1]
    phi, values = np.ascontiguousarray(phi.T), np.ascontiguousarray(values.T)
    M = np.empty((N, nb, nb))
    R = np.empty((N, nb, nc))
    for a in range(nb):
        for b in range(a, nb):
            M[:, a, b] = M[:, b, a] = np.bincount(own, phi[a] * phi[b], N)
        for j in range(nc):
            R[:, a, j] = np.bincount(own, phi[a] * values[j], N)
    return M, R


def _pinv_solve(M, R) -> np.ndarray:
    """Batched pseudo-inverse solve of symmetric positive semi-definite (N, n, n) systems
    (eigenvalues below PINV_TOL of the largest dropped). For n = 3 the systems whose
    eigenvalues are all kept (with a margin of 1e3: lambda_min / lambda_max >= 4 det / tr^3
    > 1e3 PINV_TOL) are solved by the adjugate, the others by the eigen-decomposition."""
    if M.shape[1] != 3 or not len(M):
        return _eig_solve(M, R)
    a, b, c = M[:, 0, 0], M[:, 1, 1], M[:, 2, 2]
    d, e, f = M[:, 0, 1], M[:, 0, 2], M[:, 1, 2]
    adj = np.empty_like(M)
    adj[:, 0, 0] = b * c - f * f
    adj[:, 1, 1] = a * c - e * e
    adj[:, 2, 2] = a * b - d * d
    adj[:, 0, 1] = adj[:, 1, 0] = e * f - d * c
    adj[:, 0, 2] = adj[:, 2, 0] = d * f - e * b
    adj[:, 1, 2] = adj[:, 2, 1] = d * e - a * f
    det = a * adj[:, 0, 0] + d * adj[:, 0, 1] + e * adj[:, 0, 2]
    tr = a + b + c
    with np.errstate(divide="ignore", invalid="ignore"):
        good = 4.0 * det > 1e3 * PINV_TOL * tr ** 3
    out = np.empty((len(M), 3, R.shape[2]))
    inv = adj[good] / det[good, None, None]
    Rg = R[good]
    for i in range(3):                   # (3 x 3) (3 x nc) products, column by column
        out[good, i] = (inv[:, i, 0, None] * Rg[:, 0] + inv[:, i, 1, None] * Rg[:, 1]
                        + inv[:, i, 2, None] * Rg[:, 2])
    bad = ~good
    if bad.any():
        out[bad] = _eig_solve(M[bad], R[bad])
    return out


def _eig_solve(M, R) -> np.ndarray:
    """:func:`_pinv_solve` by the eigen-decomposition (any n)."""
    lam, vec = np.linalg.eigh(M)
    keep = lam > PINV_TOL * lam[:, -1:]
    inv = np.where(keep, 1.0 / np.where(keep, lam, 1.0), 0.0)
    return ((vec * inv[:, None, :]) @ np.swapaxes(vec, 1, 2)) @ R


def recover(problem, solution, sigma=None, rings=1, degree=1, zz_boundary=True,
            traction=True, weight=TRACTION_WEIGHT) -> Recovery:
    """The recovered stress field and the error indicators of a solution (module doc).

    Parameters
    ----------
    problem, solution : the solved :class:`~dem_static.Problem` and its Solution
    sigma : (N, nc), optional
        The particle stresses (default :func:`~dem_static.post.particle_stress`).
    rings : {1, 2}
        Patch size (R1).
    degree : {1, 2}
        Fit degree (R2); 2 only where the patch has 9 or more particles.
    zz_boundary : bool
        Rule (R3) for boundary particles (False: every particle keeps its own fit).
    traction, weight : bool, float
        The boundary conditions of (R2') in every patch that holds a boundary face, each
        with ``weight`` times the weight of a particle's value (False: the plain fit).
    """
    from .post import particle_stress

    m = problem.model
    if sigma is None:
        sigma = particle_stress(problem, solution)
    sigma = np.asarray(sigma, float)
    N = m.n_particles
    rows = traction_rows(problem) if traction else None
    adjacency = _adjacency(m)
    coef = fit(m, sigma, rings, degree, rows=rows, weight=weight, adjacency=adjacency)
    bnd = boundary_particles(m)
    if zz_boundary:
        A = adjacency.tocoo()
        take = bnd[A.row] & ~bnd[A.col]
        rows, cols = A.row[take], A.col[take]
        has = np.bincount(rows, minlength=N) > 0
        own = np.flatnonzero(~has)
        rows, cols = np.r_[rows, own], np.r_[cols, own]
        order = np.lexsort((cols, rows))
        rows, cols = rows[order], cols[order]
    else:
        rows = cols = np.arange(N)
    ptr = np.r_[0, np.cumsum(np.bincount(rows, minlength=N))]
    comps = m.stress_components
    rec = Recovery(comps, degree, m.x, m.cell_size, coef, ptr, cols.astype(np.int64), None,
                   None, sigma, bnd, None, None)
    idx = np.arange(N)
    rec.stress = rec.evaluate(idx, m.x)
    rec.centroid = rec.evaluate(idx, m.weight_centroid)
    diff = sigma - rec.centroid
    rec.indicator = m.weight_area * compliance_product(m, diff, diff)
    rec.energy = m.weight_area * compliance_product(m, rec.centroid, rec.centroid)
    return rec


def seed_stress(problem, solution=None, sigma=None, rings=PARTICLE_RINGS) -> np.ndarray:
    """(P1) The particle stress a scene reports with ``particle_stress = "recovered"``: the
    field of :func:`recover` with 2-ring patches (R1-R3, traction rows R2'), evaluated at
    every particle's seed, from the Love-Weber cell averages ``sigma`` (default
    :func:`~dem_static.post.particle_stress` of ``solution``). (N, nc).

    Why a patch fit and not a cell quantity: on random cells the Love-Weber average of the
    discrete solution has an O(h) error of random sign from cell to cell, and half of it is
    the solution's own: its displacement error is O(h^2) but rough at the cell scale, so even
    a cell operator made exact for every quadratic displacement field (a defect correction
    of the link-force, face-quadrature and cell-pressure terms) leaves an O(h) error
    (docs/stresses.md, "The reported particle stress"; verification/particle_stress_study.py). The
    linear least-squares fit over the ~19 cells of a 2-ring averages that rough part: on the
    Lamé LAME_GRADING meshes its largest error converges at fitted orders 1.30-1.47
    (Love-Weber 0.75-0.91), 0.35-0.47 % of p at ~3 400 particles (Love-Weber 0.72-0.91 %).
    It is exact for a linear stress field whose cell averages are exact (the fit reproduces
    linear data and the traction rows are then consistent), e.g. every affine patch test.
    Not the default: where the Love-Weber average is already second order (layered cells
    along the arcs) the fit's own bias, about R^2 |grad^2 sigma| over a patch of radius
    R ~ 2.5 h, dominates: 2.0e-2 against 7.9e-4 of p on the layered Lamé quarter, h = 0.05."""
    if sigma is None:
        from .post import particle_stress
        sigma = particle_stress(problem, solution)
    return recover(problem, solution, sigma, rings=rings).stress


def compliance_product(m, a, b, particles=None) -> np.ndarray:
    """a : C^-1 b per row, with the compliance of the particle's material in the model's mode
    (plane strain: the in-plane compliance with sigma_zz = nu (sxx + syy) condensed; plane
    stress: sigma_zz = 0; axisymmetric: the 4 components srr, szz, srz, stt)."""
    p = np.arange(m.n_particles) if particles is None else np.asarray(particles)
    E, nu = m.E[p], m.nu[p]
    if m.mode == "plane_strain":             # the in-plane compliance, sigma_zz condensed
        E, nu = E / (1.0 - nu ** 2), nu / (1.0 - nu)
    # one formula for every mode: ((1 + nu) a:b - nu tr a tr b) / E, a:b = the normal
    # products plus twice the shear products (3D Voigt sxx syy szz | syz sxz sxy; plane
    # sxx syy | sxy; axisymmetric srr szz stt | srz)
    nrm, shr = list(m.normal_stresses), list(m.shear_stresses)
    tra, trb = a[:, nrm].sum(1), b[:, nrm].sum(1)
    dd = np.sum(a[:, nrm] * b[:, nrm], 1) + 2.0 * np.sum(a[:, shr] * b[:, shr], 1)
    return ((1.0 + nu) * dd - nu * tra * trb) / E


# ------------------------------------------------------------------ surface and points
def _face_lengths(m):
    w = m.face_c[:, 0] if m.axisymmetric else m.thickness
    return np.divide(m.face_S, w, out=np.zeros(m.n_faces), where=w > 0)


def surface_stress(problem, rec: Recovery, faces=None) -> np.ndarray:
    """(R4): the recovered stress at the centroids of the free faces ``faces`` (default all)
    with sigma n = t imposed where the face is not a wall (t the applied traction; 0 on an
    unloaded face) and sigma_nt = 0 on rollers: (F, nc). On prescribed walls: the field.
    2D and 3D (:func:`_surface_stress_3d`)."""
    m = problem.model
    faces = np.arange(m.n_faces) if faces is None else np.asarray(faces, np.int64)
    s = rec.evaluate(m.face_cell[faces], m.face_c[faces])
    if m.dim == 3:
        return _surface_stress_3d(problem, s, faces)
    walls = problem.walls()
    wall = walls.contact_mask(m.n_faces)[faces]
    S = m.face_S[faces]
    t = np.divide(problem.traction_forces()[faces], S[:, None],
                  out=np.zeros((len(faces), 2)), where=S[:, None] > 0)
    n = m.face_n[faces]
    tau = np.stack([-n[:, 1], n[:, 0]], axis=1)
    sxx, syy, sxy = s[:, 0], s[:, 1], s[:, 2]
    s_tt = (tau[:, 0] ** 2 * sxx + tau[:, 1] ** 2 * syy + 2 * tau[:, 0] * tau[:, 1] * sxy)
    s_nn, s_nt = np.sum(t * n, 1), np.sum(t * tau, 1)
    new = (s_nn[:, None, None] * n[:, :, None] * n[:, None, :]
           + s_nt[:, None, None] * (n[:, :, None] * tau[:, None, :]
                                    + tau[:, :, None] * n[:, None, :])
           + s_tt[:, None, None] * tau[:, :, None] * tau[:, None, :])
    free = ~wall & (S > 0)
    s[free, 0], s[free, 1], s[free, 2] = new[free, 0, 0], new[free, 1, 1], new[free, 0, 1]
    roller = np.isin(faces, walls.roller)          # shear-free: sigma_nt = 0, sigma_nn kept
    if roller.any():
        nr, tr = n[roller], tau[roller]
        sr = s[roller]
        snn = nr[:, 0] ** 2 * sr[:, 0] + nr[:, 1] ** 2 * sr[:, 1] + 2 * nr[:, 0] * nr[:, 1] * sr[:, 2]
        stt = s_tt[roller]
        T = (snn[:, None, None] * nr[:, :, None] * nr[:, None, :]
             + stt[:, None, None] * tr[:, :, None] * tr[:, None, :])
        s[roller, 0], s[roller, 1], s[roller, 2] = T[:, 0, 0], T[:, 1, 1], T[:, 0, 1]
    return s


def _surface_stress_3d(problem, s, faces):
    """(R4) in 3D on the full tensors: with P = I - n n, sigma' = P sigma P + t n + n t -
    (t.n) n n on the faces that are not walls (sigma' n = t), P sigma P + (n.sigma n) n n on
    rollers (sigma_nt = 0), the field on prescribed walls."""
    m = problem.model
    T = full_tensor(m, s)
    walls = problem.walls()
    wall = walls.contact_mask(m.n_faces)[faces]
    S = m.face_S[faces]
    t = problem.traction_forces()[faces] / S[:, None]
    n = m.face_n[faces]
    P = np.eye(3) - n[:, :, None] * n[:, None, :]
    PTP = P @ T @ P
    nn = n[:, :, None] * n[:, None, :]
    tn = np.sum(t * n, 1)
    free = ~wall
    T[free] = (PTP + t[:, :, None] * n[:, None, :] + n[:, :, None] * t[:, None, :]
               - tn[:, None, None] * nn)[free]
    roller = np.isin(faces, walls.roller)
    snn = np.einsum("fi,fij,fj->f", n, T, n)
    T[roller] = (PTP + snn[:, None, None] * nn)[roller]
    return np.stack([T[:, a, b] for a, b in _PAIRS_3D], 1)


def _cell_planes(m):
    """The face planes of every cell, outward: (ptr (N+1,), centroid (., 3), normal (., 3))
    sorted by cell; each link face twice (n for i, -n for j), each free face once."""
    cell = np.concatenate([m.link_i, m.link_j, m.face_cell])
    c = np.concatenate([m.c, m.c, m.face_c])
    n = np.concatenate([m.n, -m.n, m.face_n])
    order = np.argsort(cell, kind="stable")
    ptr = np.r_[0, np.cumsum(np.bincount(cell, minlength=m.n_particles))]
    return ptr, c[order], n[order]


def _locate_3d(m, points, tol):
    """:func:`locate` for convex polyhedral cells: a point is in cell i when it lies behind
    every face plane of i, to ``tol`` cell sizes; the nearest seeds are the candidates."""
    from scipy.spatial import cKDTree

    n = len(points)
    k = min(8, m.n_particles)
    _, cand = cKDTree(m.x).query(points, k=k)
    cand = cand.reshape(n, k)
    ptr, fc, fn = _cell_planes(m)
    out = np.full(n, -1, np.int64)
    for col in range(k):             # k fixed columns, vectorised over the points
        c = cand[:, col]
        counts = ptr[c + 1] - ptr[c]
        row = np.repeat(np.arange(n), counts)
        idx = np.repeat(ptr[c], counts) + np.arange(counts.sum()) - np.repeat(
            np.cumsum(counts) - counts, counts)
        dist = np.einsum("ij,ij->i", points[row] - fc[idx], fn[idx])
        worst = np.full(n, -np.inf)
        np.maximum.at(worst, row, dist)
        hit = (out < 0) & (worst <= tol * m.cell_size[c])
        out[hit] = c[hit]
    return out


def locate(m, points, tol=1e-9) -> np.ndarray:
    """Index of the cell containing each point (n,), -1 outside the body.

    The nearest seeds are the candidates (a Voronoi cell holds the points nearest its seed,
    up to clipping at the boundary); the first candidate whose polygon holds the point, or
    lies within ``tol`` cell sizes of it, wins."""
    from scipy.spatial import cKDTree

    points = np.atleast_2d(np.asarray(points, float))
    if m.dim == 3:
        return _locate_3d(m, points, tol)
    n = len(points)
    k = min(8, m.n_particles)
    _, cand = cKDTree(m.x).query(points, k=k)
    cand = cand.reshape(n, k)
    out = np.full(n, -1, np.int64)
    best = np.full(n, np.inf)
    off, verts = m.cell_offsets, m.cell_vertices
    for col in range(k):             # k fixed columns, vectorised over the points
        c = cand[:, col]
        inside, dist = _in_polygon(off, verts, c, points)
        dist = dist / np.sqrt(m.A[c])
        hit = (out < 0) & inside
        out[hit] = c[hit]
        near = (out < 0) & ~inside & (dist < best)
        best[near] = dist[near]
        if col == 0:
            first_near = c.copy()
        near_ok = near & (dist <= tol)
        first_near[near_ok] = c[near_ok]
    edge = (out < 0) & (best <= tol)
    out[edge] = first_near[edge]
    return out


def _in_polygon(off, verts, cells, points):
    """Crossing-number test of point p in polygon cells[p]; and the distance to its edges."""
    counts = off[cells + 1] - off[cells]
    row = np.repeat(np.arange(len(cells)), counts)
    start = np.repeat(off[cells], counts)
    local = np.arange(len(row)) - np.repeat(np.cumsum(counts) - counts, counts)
    a = verts[start + local]
    b = verts[start + (local + 1) % np.repeat(counts, counts)]
    p = points[row]
    up = (a[:, 1] <= p[:, 1]) != (b[:, 1] <= p[:, 1])
    with np.errstate(divide="ignore", invalid="ignore"):
        xc = a[:, 0] + (p[:, 1] - a[:, 1]) * (b[:, 0] - a[:, 0]) / (b[:, 1] - a[:, 1])
    cross = up & (xc > p[:, 0])
    inside = np.bincount(row, cross, len(cells)) % 2 == 1
    d = b - a
    t = np.clip(np.sum((p - a) * d, 1) / np.maximum(np.sum(d * d, 1), 1e-300), 0, 1)
    dist = np.hypot(*(p - a - t[:, None] * d).T)
    dmin = np.full(len(cells), np.inf)
    np.minimum.at(dmin, row, dist)
    return inside, dmin


def recovery_of(result_or_problem, solution=None) -> tuple:
    """(problem, Recovery) of a SceneResult (cached on it) or of a problem and a solution
    (or a problem and a Recovery)."""
    if isinstance(solution, Recovery):
        return result_or_problem, solution
    if hasattr(result_or_problem, "problem") and hasattr(result_or_problem, "summary"):
        res = result_or_problem
        if getattr(res, "recovery", None) is None:
            raw = getattr(res, "love_weber_stress", None)
            res.recovery = recover(res.problem, res.solution,
                                   res.stress if raw is None else raw)
        return res.problem, res.recovery
    if solution is None:
        raise TypeError("stress_at needs a SceneResult, or a problem and its solution")
    return result_or_problem, recover(result_or_problem, solution)


def stress_at(result_or_problem, solution=None, points=None) -> np.ndarray:
    """The recovered stress at any ``points`` (n, d) of the body: (n, nc) in the components
    of the particle stress (sxx, syy, sxy or srr, szz, srz, stt; 3D: sxx syy szz syz sxz
    sxy), Pa.

    ``stress_at(result, points)`` with a :class:`~dem_static.scene.SceneResult`, or
    ``stress_at(problem, solution, points)`` (``solution`` may be a :class:`Recovery`).
    Each point takes the field (R4) of the particle whose cell holds it; a point outside
    the body raises :class:`OutsideError` naming it."""
    if points is None and hasattr(result_or_problem, "summary") and solution is not None \
            and not isinstance(solution, Recovery):
        points, solution = solution, None          # stress_at(result, points)
    if points is None:
        raise TypeError("stress_at needs points (n, d)")
    problem, rec = recovery_of(result_or_problem, solution)
    pts = np.atleast_2d(np.asarray(points, float))
    cells = locate_points(problem.model, pts, "stress_at")
    return rec.evaluate(cells, pts)


def _motion_of(result_or_problem, solution):
    """(model, u, theta) of a SceneResult or of a problem and its solution."""
    if hasattr(result_or_problem, "summary") and hasattr(result_or_problem, "u"):
        res = result_or_problem
        return res.problem.model, np.asarray(res.u), np.asarray(res.theta)
    if solution is None or not hasattr(solution, "u"):
        raise TypeError("displacement_at needs a SceneResult, or a problem and its solution")
    return result_or_problem.model, np.asarray(solution.u), np.asarray(solution.theta)


def locate_points(m, points, what: str) -> np.ndarray:
    """The cell holding each of ``points`` (n, d); :class:`OutsideError` naming the first
    point outside the body (``what``: the caller, e.g. ``"displacement_at"``)."""
    d = m.dim
    pts = np.atleast_2d(np.asarray(points, float))
    if pts.ndim != 2 or pts.shape[1] != d or not np.all(np.isfinite(pts)):
        raise ValueError(f"points must be finite (n, {d}) coordinates, got shape {pts.shape}")
    cells = locate(m, pts)
    if np.any(cells < 0):
        bad = np.flatnonzero(cells < 0)
        raise OutsideError(f"{what}: {len(bad)} point(s) outside the body, first "
                           f"({', '.join(f'{v:.6g}' for v in pts[bad[0]])}) (point "
                           f"{int(bad[0])})")
    return cells


def rigid_motion(x, u, theta, cells, points) -> tuple:
    """The rigid motion of the cells ``cells`` at ``points``: u_i + theta_i x (p - x_i)
    (in 2D theta_i k x (p - x_i)), and the cells' rotations."""
    r = points - x[cells]
    if theta.ndim == 1:                      # 2D (plane and axisymmetric: the (r, z) plane)
        t = theta[cells]
        return u[cells] + t[:, None] * np.stack([-r[:, 1], r[:, 0]], 1), t
    return u[cells] + np.cross(theta[cells], r), theta[cells]


def displacement_at(result_or_problem, solution=None, points=None,
                    rotations: bool = False):
    """The displacement at any ``points`` (n, d) of the body, m: the rigid motion of the
    particle whose cell holds each point, u_i + theta_i k x (p - x_i) (3D: theta_i x
    (p - x_i)).

    ``displacement_at(result, points)`` with a :class:`~dem_static.scene.SceneResult`, or
    ``displacement_at(problem, solution, points)``. With ``rotations=True`` also the cells'
    rotations (``(u, theta)``). A point outside the body raises :class:`OutsideError`
    naming its index.

    >>> from dem_static import run_scene
    >>> r = run_scene({"mode": "plane_stress", "materials": {"m": {"E": 1e9, "nu": 0.0}},
    ...                "regions": [{"name": "bar", "material": "m", "rectangle": [0, 0, 2, 1],
    ...                             "seeding": {"type": "lattice", "h": 0.25}}],
    ...                "bcs": [{"tag": "left", "type": "roller"},
    ...                        {"tag": "bottom", "type": "roller"},
    ...                        {"tag": "right", "type": "traction", "t": [1e6, 0]}]},
    ...               write=False)
    >>> [round(float(v) * 1e3, 9) + 0.0 for v in displacement_at(r, [[2.0, 0.5]])[0]]
    [1.875, 0.0]

    (the cell of the seed at x = 1.875 holds the point; its rigid motion is its seed's
    u = 1.875e-3 m, the strain inside the cell is not added.)
    """
    if points is None and solution is not None and not hasattr(solution, "u"):
        points, solution = solution, None           # displacement_at(result, points)
    if points is None:
        raise TypeError("displacement_at needs points (n, d)")
    m, u, theta = _motion_of(result_or_problem, solution)
    pts = np.atleast_2d(np.asarray(points, float))
    cells = locate_points(m, pts, "displacement_at")
    disp, rot = rigid_motion(m.x, u, theta, cells, pts)
    return (disp, rot) if rotations else disp


# ------------------------------------------------------------------ derived quantities
def full_tensor(m, s) -> np.ndarray:
    """(n, 3, 3) tensors of (n, nc) stresses; plane strain adds sigma_zz = nu (sxx + syy)
    (with the particles' nu: ``s`` must be particle-ordered or carry ``m.nu`` of its rows)."""
    T = np.zeros((len(s), 3, 3))
    if s.shape[1] == 6:                                  # 3D Voigt: sxx syy szz syz sxz sxy
        for k, (a, b) in enumerate(_PAIRS_3D):
            T[:, a, b] = T[:, b, a] = s[:, k]
        return T
    T[:, 0, 0], T[:, 1, 1] = s[:, 0], s[:, 1]
    T[:, 0, 1] = T[:, 1, 0] = s[:, 2]
    if s.shape[1] == 4:
        T[:, 2, 2] = s[:, 3]
    return T


def von_mises(T) -> np.ndarray:
    """Von Mises stress of (n, 3, 3) tensors."""
    d = T - np.trace(T, axis1=1, axis2=2)[:, None, None] * np.eye(3) / 3.0
    return np.sqrt(1.5 * np.einsum("nij,nij->n", d, d))


def max_principal(T) -> np.ndarray:
    """Largest principal stress of (n, 3, 3) tensors."""
    return np.linalg.eigvalsh(T)[:, -1]


def stress_tensors(m, s, cells):
    """(n, 3, 3) tensors of the (n, nc) stresses ``s`` of the particles ``cells`` of model
    ``m``: :func:`full_tensor`, with sigma_zz = nu (sxx + syy) in plane strain."""
    T = full_tensor(m, s)
    if m.mode == "plane_strain" and m.dim == 2:
        T[:, 2, 2] = m.nu[cells] * (s[:, 0] + s[:, 1])
    return T


def extremes(problem, rec: Recovery, surface=None) -> dict:
    """Largest recovered von Mises and principal stress over the seeds and the free-face
    centroids, and where: {"von_mises": {"value", "at", "particle", "surface"}, ...}."""
    m = problem.model
    if surface is None:
        surface = surface_stress(problem, rec)
    pts = np.concatenate([m.x, m.face_c])
    cells = np.concatenate([np.arange(m.n_particles), m.face_cell])
    T = stress_tensors(m, np.concatenate([rec.stress, surface]), cells)
    out = {}
    for name, val in (("von_mises", von_mises(T)), ("max_principal", max_principal(T))):
        k = int(np.argmax(val))
        out[name] = dict(value=float(val[k]), at=pts[k].tolist(), particle=int(cells[k]),
                         surface=bool(k >= m.n_particles))
    return out


def region_estimates(m, rec: Recovery) -> dict:
    """{region: {"estimate": eta (J^0.5), "relative": eta / ||sigma*||_E}} (E1)."""
    out = {}
    for k, name in enumerate(m.region_names):
        sel = m.region == k
        eta = float(np.sqrt(rec.indicator[sel].sum()))
        e = float(np.sqrt(rec.energy[sel].sum()))
        out[name] = dict(estimate=eta, relative=eta / e if e > 0 else 0.0)
    return out


# ------------------------------------------------------------------ sections (E2)
def traction_resultant(problem, rec: Recovery, polyline=None, links=None, side=None,
                       point=(0.0, 0.0), samples=None):
    """Force (2,) and moment about ``point`` of the recovered traction sigma* n on a cut,
    on the chosen side from the other (the convention of section_resultants).

    Either ``polyline`` (P, 2) -- integrated along its length inside the body by the
    midpoint rule on ``samples`` points per cell size (default 16), with n its right-hand
    normal and the chosen side its left -- or interface ``links`` with ``side`` (True where
    particle i is on the chosen side): the chosen side's field at each face centroid, S_f n.
    Weights: t (plane) or r (axisymmetric, per radian)."""
    m = problem.model
    point = np.asarray(point, float)
    if links is not None:
        links = np.asarray(links, np.int64)
        side = np.broadcast_to(np.asarray(side, bool), links.shape)
        own = np.where(side, m.link_i[links], m.link_j[links])
        y = m.c[links]
        n = m.n[links] * np.where(side, 1.0, -1.0)[:, None]   # from the chosen side out
        s = rec.evaluate(own, y)
        w = m.S[links]
    else:
        poly = np.asarray(polyline, float)
        h = float(np.sqrt(m.A.min()))
        per = samples or 16
        ys, ns, ws = [], [], []
        for a, b in zip(poly[:-1], poly[1:]):          # polyline segments: a few
            L = float(np.hypot(*(b - a)))
            k = max(1, int(np.ceil(per * L / h)))
            t = (np.arange(k) + 0.5) / k
            ys.append(a + t[:, None] * (b - a))
            d = (b - a) / L
            ns.append(np.tile([d[1], -d[0]], (k, 1)))
            ws.append(np.full(k, L / k))
        y, n, w = np.concatenate(ys), np.concatenate(ns), np.concatenate(ws)
        own = locate(m, y)
        ok = own >= 0
        y, n, w, own = y[ok], n[ok], w[ok], own[ok]
        s = rec.evaluate(own, y)
        w = w * (y[:, 0] if m.axisymmetric else m.thickness)
    tx = s[:, 0] * n[:, 0] + s[:, 2] * n[:, 1]
    ty = s[:, 2] * n[:, 0] + s[:, 1] * n[:, 1]
    F = np.stack([tx, ty], 1) * w[:, None]             # force on the chosen side from the other
    arm = y - point
    return F.sum(0), float(np.sum(arm[:, 0] * F[:, 1] - arm[:, 1] * F[:, 0]))


def section_estimates(problem, rec: Recovery, sections, results) -> dict:
    """(E2) for the sections of a scene: {name: {"N", "Q", "M"}} the differences between the
    link-force resultants ``results[name]`` (N, Q, M, normal) and the recovered traction
    integrated over the same cut (:func:`traction_resultant`), in the same units.

    It costs one evaluation of the recovered field and compares two routes to the same
    resultant -- the statics of the link forces (exact equilibrium of the part) and the
    smoothed stress field. Where the link resultant is exact or nearly so (statically fixed,
    or the Girkmann junction) the difference measures the recovered field: it overestimates
    8.8-415 times there (verification/results/effectivity.md)."""
    m = problem.model
    out = {}
    for s in sections:
        r = results.get(s["name"])
        if r is None:
            continue
        if "polyline" in s:
            F, M = traction_resultant(problem, rec, polyline=s["polyline"], point=s["point"])
        else:
            links = m.links_with_tag(s["interface"])
            side = m.region[m.link_i[links]] == m.region_names.index(s["side"])
            F, M = traction_resultant(problem, rec, links=links, side=side, point=s["point"])
        n = np.asarray(r["normal"], float)
        tang = np.array([-n[1], n[0]])
        out[s["name"]] = dict(N=abs(r["N"] - float(F @ n)), Q=abs(r["Q"] - float(F @ tang)),
                              M=abs(r["M"] - M))
    return out


def summary_block(problem, rec: Recovery, surface=None) -> dict:
    """The summary entries of a run: {"recovered": extremes, "error": {...}}."""
    m = problem.model
    return dict(
        recovered=extremes(problem, rec, surface),
        error=dict(estimate=rec.estimate, relative=rec.relative,
                   percent=100.0 * rec.relative, regions=region_estimates(m, rec),
                   worst_particle=int(np.argmax(rec.indicator)),
                   worst_at=m.x[int(np.argmax(rec.indicator))].tolist()))


# ------------------------------------------------------------------ pointwise (E3)
def pointwise_indicator(problem, solution, stress, sigma=None) -> tuple:
    """(E3) The pointwise estimate of the error of the reported particle stresses ``stress``
    (N, nc) at the seeds: e_i = max_c |sigma_i,c - sigma**_c(x_i)| (Pa), the difference from
    the 2-ring quadratic recovered field sigma** (:func:`recover` with ``rings=2,
    degree=2``, from the Love-Weber cell averages ``sigma``, default
    :func:`~dem_static.post.particle_stress`) at the seed; and the largest stress
    magnitude in the body, peak = max_i,c |sigma_i,c| (Pa): ``(e (N,), peak, sigma**)``.
    The estimate of the largest error is max e_i.

    Why the quadratic 2-ring field and not the 1-ring linear one of (E1): next to a hole the
    stress is far from linear over a patch, and the linear field's own error is then the
    size of the error it is to measure; on the coarsest Kirsch mesh of docs/stresses.md ("A
    target on the stress") max e_i was 2.0 times the true largest error with the 1-ring
    linear field, 1.5 times with this one; the measured effectivities are there."""
    stress = np.asarray(stress, float)
    fine = recover(problem, solution, sigma, rings=ESTIMATE_RINGS, degree=ESTIMATE_DEGREE)
    e = np.abs(stress - fine.stress).max(axis=1)
    return e, float(np.abs(stress).max()), fine


def recovered_gradient(rec: Recovery) -> np.ndarray:
    """|grad sigma*| per particle (N,), Pa/m: the largest gradient norm over the components
    of each particle's own fit (R2) at its seed (the fit's linear terms)."""
    d = rec.x.shape[1]
    g = rec.coef[:, 1:1 + d, :] / rec.scale[:, None, None]     # (N, d, nc)
    return np.sqrt(np.sum(g * g, axis=1)).max(axis=1)

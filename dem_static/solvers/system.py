"""The linear system a solver backend receives: K u = f with the point constraints moved over.

K_ff u_f = b_f, b = f - K x0, with x0 the prescribed DOF values (zero elsewhere) and ``free``
the mask of unknown DOFs. Backends that want the block structure (3 DOFs per particle in 2D,
6 in 3D: :attr:`FreeSystem.block_size`) get the full K and the mask; others take
:attr:`FreeSystem.K_ff`, :attr:`FreeSystem.b_f`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import numpy as np
import scipy.sparse as sp

from ..laws.solid_operators import rigid_modes_3d

NULLSPACES = ("rigid", "quadratic")


@dataclass(eq=False)
class FreeSystem:
    """K (n x n CSR, all DOFs), b = f - K x0 (n,), the ``free`` mask, x0, the model."""

    K: sp.csr_matrix
    b: np.ndarray
    free: np.ndarray
    x0: np.ndarray
    model: object
    f: np.ndarray
    block_size: int = 3
    info: dict = field(default_factory=dict)
    cache: dict = field(default_factory=dict)    # a backend's setup of K (AMG hierarchy)

    @classmethod
    def from_assembled(cls, asm, model) -> "FreeSystem":
        K, b, free, x0 = asm.free_system()
        return cls(K, b, free, x0, model, asm.f, block_size=model.ndof)

    def with_loads(self, f, x0=None) -> "FreeSystem":
        """The same K and free DOFs with the total load ``f`` (3N,) and prescribed values
        ``x0`` (default: this system's): another load case. It shares :attr:`cache`, so a
        backend's setup (the AMG hierarchy) is built once for all the load cases."""
        x0 = self.x0 if x0 is None else np.asarray(x0, float)
        f = np.asarray(f, float)
        return FreeSystem(self.K, f - self.K @ x0, self.free, x0, self.model, f,
                          self.block_size, cache=self.cache)

    @property
    def K_ff(self) -> sp.csr_matrix:
        """K restricted to the free DOFs (K itself when every DOF is free; otherwise one
        copy, kept in :attr:`cache` for the other load cases)."""
        if "K_ff" not in self.cache:
            self.cache["K_ff"] = free_block(self.K, self.free)
        return self.cache["K_ff"]

    @property
    def b_f(self) -> np.ndarray:
        return self.b[self.free]

    def nullspace(self, kind="rigid") -> np.ndarray:
        """Near-nullspace of the free DOFs (n_free x k): :func:`near_nullspace` restricted."""
        return near_nullspace(self.model, kind)[self.free]

    def expand(self, x_free) -> np.ndarray:
        """The full DOF vector from the free unknowns."""
        x = self.x0.copy()
        x[self.free] = x_free
        return x

    def residual_info(self, x) -> dict:
        """relative_residual ||K_ff u_f - b_f|| / ||b_f|| (the absolute one when b_f = 0) and
        the backward error ||r|| / (||K_ff||_F ||u_f|| + ||b_f||), without a copy of K_ff."""
        free = self.free
        r = np.linalg.norm((self.K @ x - self.f)[free])
        norm_b = np.linalg.norm(self.b[free])
        scale = frobenius_free(self.K, free) * np.linalg.norm(x[free]) + norm_b
        return dict(relative_residual=float(r / (norm_b if norm_b > 0 else 1.0)),
                    backward_error=float(r / scale) if scale > 0 else 0.0)


def free_block(K, free) -> sp.csr_matrix:
    """K[free][:, free] in one pass (one copy of the kept entries, none when all are free)."""
    K = K.tocsr()
    free = np.asarray(free, bool)
    if free.all():
        return K
    keep = np.repeat(free, np.diff(K.indptr))
    keep &= free[K.indices]
    new = np.cumsum(free) - 1
    kept = np.zeros(K.nnz + 1, K.indptr.dtype)
    np.cumsum(keep, out=kept[1:])
    counts = kept[K.indptr[1:]] - kept[K.indptr[:-1]]
    del kept
    indptr = np.zeros(int(free.sum()) + 1, K.indptr.dtype)
    np.cumsum(counts[free], out=indptr[1:])
    indices = new[K.indices[keep]].astype(K.indices.dtype)
    A = sp.csr_matrix((K.data[keep], indices, indptr), shape=(len(indptr) - 1,) * 2)
    A.has_sorted_indices = K.has_sorted_indices
    return A


def width(model) -> float:
    """Particles across the model's narrowest dimension: 2 N / (free faces), at most
    sqrt(N) (a strip of w layers has about 2 N / w free faces; a compact block 4 sqrt(N)).
    3D: 3 N / (free faces), at most N^(1/3) (a cube of n^3 cells has 6 n^2 free faces: n/2;
    a wedge one cell thick, both planes free faces: 1.5)."""
    N = model.n_particles
    if model.dim == 3:
        return float(min(np.cbrt(N), 3.0 * N / max(model.n_faces, 1)))
    return float(min(np.sqrt(N), 2.0 * N / max(model.n_faces, 1)))


def frobenius_free(K, free) -> float:
    """||K_ff||_F of the CSR matrix K restricted to the rows and columns ``free``."""
    K = K.tocsr()
    free = np.asarray(free, bool)
    total, n = 0.0, K.shape[0]
    step = max(1, -(-n // 8))
    for r0 in range(0, n, step):                 # by chunks of rows: small temporaries
        a, b = K.indptr[r0], K.indptr[min(n, r0 + step)]
        data = K.data[a:b]
        if not free.all():
            keep = np.repeat(free[r0:r0 + step], np.diff(K.indptr[r0:r0 + step + 1]))
            keep &= free[K.indices[a:b]]
            data = data[keep]
        total += float(data @ data)
    return float(np.sqrt(total))


def near_nullspace(model, kind="rigid") -> np.ndarray:
    """Candidate low-energy fields (3N x k) in the DOFs (u_x, u_y, theta); of a 3D model the
    six rigid modes (6N x 6, ``rigid`` only: :func:`rigid_modes_3d`).

    ``rigid``: x-, y-translation and the in-plane rotation about the centroid (k = 3).
    ``quadratic``: also the three uniform strains and the six quadratic displacement fields
    x^2, xy, y^2 in each component, with theta = (du_y/dx - du_x/dy)/2 (k = 12). Coordinates
    are centred and scaled by the model's extent so that every column is of order one.

    Examples
    --------
    >>> from dem_static import Material, build_model
    >>> from dem_static.gallery.lattices import square_lattice
    >>> m = build_model(square_lattice(3, 3, 1.0), Material(1.0, 0.25))
    >>> near_nullspace(m).shape, near_nullspace(m, "quadratic").shape
    ((27, 3), (27, 12))
    """
    if kind not in NULLSPACES:
        raise ValueError(f"unknown near-nullspace {kind!r}; choose one of {list(NULLSPACES)}")
    if model.dim == 3:
        if kind != "rigid":
            raise ValueError(f"near-nullspace {kind!r} is 2D only; 3D models have 'rigid'")
        length = float(np.ptp(model.x, axis=0).max()) or 1.0
        return rigid_modes_3d(model.x, model.x.mean(axis=0), length)
    centre = model.x.mean(axis=0)
    length = float(np.ptp(model.x, axis=0).max()) or 1.0
    X, Y = ((model.x - centre) / length).T
    one, zero = np.ones_like(X), np.zeros_like(X)
    # (u_x, u_y, theta) per field; the third is the rigid rotation by 1/length rad
    fields = [(one, zero, zero), (zero, one, zero), (-Y, X, one / length)]
    if kind == "quadratic":
        fields += [(X, zero, zero), (zero, Y, zero), (Y, X, zero)]
        fields += [(X * X, zero, zero), (X * Y, zero, -0.5 * X / length),
                   (Y * Y, zero, -Y / length), (zero, X * X, X / length),
                   (zero, X * Y, 0.5 * Y / length), (zero, Y * Y, zero)]
    return np.stack([np.stack(f, axis=1).ravel() for f in fields], axis=1)


@dataclass(eq=False)
class TermSystem:
    """A problem as its energy terms, for a backend that assembles its own rows (``petsc``
    under MPI: each rank assembles the rows of its particles, nothing is assembled here).

    ``terms`` (:class:`~dem_static.laws.Term` over n = block_size N DOFs; the walls' load
    f_walls = sum B^T W b comes out of them), ``f_loads`` (n,) the external loads, ``free``
    (n,) the mask of unknown DOFs and ``x0`` (n,) the prescribed values, ``links`` (L, 2)
    the particle graph and ``x`` (N, d) the seeds (for the partitioner), ``nullspace`` (n x k)
    the rigid modes."""

    terms: list
    f_loads: np.ndarray
    free: np.ndarray
    x0: np.ndarray
    links: np.ndarray
    nullspace: np.ndarray
    x: np.ndarray
    block_size: int = 3

    @property
    def n_particles(self) -> int:
        return len(self.f_loads) // self.block_size

    @classmethod
    def from_problem(cls, problem) -> "TermSystem":
        """The terms of a :class:`~dem_static.problem.Problem` (2D, or 3D: 6 DOFs per
        particle, :func:`solid_terms`)."""
        m = problem.model
        bs = m.ndof
        if m.dim == 3:
            terms = solid_terms(m, problem.walls())
        else:
            from ..laws import energy_terms
            terms = energy_terms(m, problem.walls())
        n = bs * m.n_particles
        free = np.ones(n, bool)
        free[problem.fixed_dofs] = False
        x0 = np.zeros(n)
        x0[problem.fixed_dofs] = problem.fixed_values
        return cls(terms, problem.loads, free, x0, np.stack([m.link_i, m.link_j], axis=1),
                   near_nullspace(m), m.x, block_size=bs)


def solid_terms(model, walls) -> list:
    """The 3D energy terms (:func:`dem_static.laws.solid.energy_terms`, tuples (B, W, b)) as
    :class:`~dem_static.laws.Term` with a weight per row: the flexion term's 3x3 blocks
    W_l = Q diag(l) Q^T become the rows diag(sqrt l) Q^T B_l of unit weight (the same
    B^T W B and B^T W b)."""
    from ..laws import Term
    from ..laws.solid import energy_terms

    terms = []
    for k, (B, W, b) in enumerate(energy_terms(model, walls)):
        if sp.issparse(W):                       # block diagonal (L, 3, 3): the flexion term
            blocks = W.tocsr()
            L = B.shape[0] // 3
            Wb = np.zeros((L, 3, 3))
            r = np.repeat(np.arange(3 * L), np.diff(blocks.indptr))
            Wb[r // 3, r % 3, blocks.indices % 3] = blocks.data
            lam, Q = np.linalg.eigh(Wb)
            R = np.sqrt(np.maximum(lam, 0.0))[:, :, None] * np.swapaxes(Q, 1, 2)
            base = 3 * np.arange(L)[:, None, None]
            Rm = sp.csr_matrix((R.ravel(), ((base + np.arange(3)[:, None]).repeat(3, 2).ravel(),
                                            (base + np.arange(3)).repeat(3, 1).ravel())),
                               shape=(3 * L, 3 * L))
            B, W = Rm @ B.tocsr(), 1.0
            b = Rm @ np.broadcast_to(np.asarray(b, float), (3 * L,))
        M = B.shape[0]
        terms.append(Term(f"solid{k}", sp.csr_matrix(B),
                          np.broadcast_to(np.asarray(W, float), (M,)).copy(),
                          np.broadcast_to(np.asarray(b, float), (M,)).copy()))
    return terms

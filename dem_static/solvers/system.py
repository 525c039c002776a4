"""The linear system a solver backend receives: K u = f with the point constraints moved over.

K_ff u_f = b_f, b = f - K x0, with x0 the prescribed DOF values (zero elsewhere) and ``free``
the mask of unknown DOFs. Backends that want the block structure (3 DOFs per particle) get
the full K and the mask; others take :attr:`FreeSystem.K_ff`, :attr:`FreeSystem.b_f`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import scipy.sparse as sp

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

    @classmethod
    def from_assembled(cls, asm, model) -> "FreeSystem":
        K, b, free, x0 = asm.free_system()
        return cls(K, b, free, x0, model, asm.f)

    @cached_property
    def K_ff(self) -> sp.csr_matrix:
        return self.K[self.free][:, self.free].tocsr()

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


def frobenius_free(K, free) -> float:
    """||K_ff||_F of the CSR matrix K restricted to the rows and columns ``free``."""
    K = K.tocsr()
    rows = np.repeat(free, np.diff(K.indptr))
    keep = rows & free[K.indices]
    return float(np.sqrt(np.sum(K.data[keep] ** 2)))


def near_nullspace(model, kind="rigid") -> np.ndarray:
    """Candidate low-energy fields (3N x k) in the DOFs (u_x, u_y, theta).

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
    def from_problem(cls, problem, kind="rigid") -> "TermSystem":
        """The terms of a 2D :class:`~dem_static.problem.Problem`."""
        from ..laws import energy_terms

        m = problem.model
        n = 3 * m.n_particles
        free = np.ones(n, bool)
        free[problem.fixed_dofs] = False
        x0 = np.zeros(n)
        x0[problem.fixed_dofs] = problem.fixed_values
        return cls(energy_terms(m, problem.walls()), problem.loads, free, x0,
                   np.stack([m.link_i, m.link_j], axis=1), near_nullspace(m, kind), m.x)

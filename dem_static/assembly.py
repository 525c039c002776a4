"""Assembly of the stiffness as the Hessian of one elastic energy, generic over the laws.

W = sum over terms of 1/2 sum_k w_k (B u - b)_k^2 (:func:`dem_static.laws.energy_terms`),
so K = B^T diag(w) B and the load of the prescribed part is f = B^T diag(w) b, with the
operators B of all terms stacked in COO and converted once. Nothing here names a law.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from .laws import energy_terms
from .walls import Walls


def assemble_terms(terms, n_dofs: int):
    """K (n x n CSR, symmetric) and f (n,) of a list of :class:`~dem_static.laws.Term`."""
    if not terms:
        return sp.csr_matrix((n_dofs, n_dofs)), np.zeros(n_dofs)
    B = sp.vstack([t.B for t in terms], format="coo").tocsr()
    w = np.concatenate([np.broadcast_to(t.w, t.B.shape[0]) for t in terms])
    b = np.concatenate([np.broadcast_to(t.b, t.B.shape[0]) for t in terms])
    WB = sp.diags(w) @ B
    K = (B.T @ WB).tocsr()
    return K, WB.T @ b


def assemble_stiffness(model, walls: Walls | None = None):
    """K (3N x 3N CSR, symmetric) and the wall load vector f_walls (3N,) of a model.

    Examples
    --------
    Two unit square cells side by side, plane strain, nu = 0: the rigid translation is free.

    >>> import numpy as np
    >>> from dem_static.gallery.lattices import square_lattice
    >>> from dem_static import Material, build_model
    >>> K, f = assemble_stiffness(build_model(square_lattice(2, 1, 1.0), Material(1.0, 0.0)))
    >>> bool(np.allclose(K @ np.tile([1.0, 0.0, 0.0], 2), 0))
    True
    """
    walls = Walls.none() if walls is None else walls
    return assemble_terms(energy_terms(model, walls), 3 * model.n_particles)


def row_bound(terms, n_dofs: int, weights=None) -> np.ndarray:
    """An upper bound (n,) of the weighted absolute row sums sum_l |K_kl| w_l, without K:
    sum over terms of |B|^T (|w| * (|B| weights)) (the triangle inequality term by term).
    With weights 1/sqrt(m) it bounds lambda_max(M^-1 K) by Gershgorin (dynamic relaxation)."""
    x = np.ones(n_dofs) if weights is None else np.asarray(weights, float)
    out = np.zeros(n_dofs)
    for t in terms:
        B = abs(t.B.tocsr())
        out += B.T @ (np.abs(np.broadcast_to(t.w, B.shape[0])) * (B @ x))
    return out

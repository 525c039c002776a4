"""K = sum B^T W B and the wall load f = sum B^T W b of the 3D energy terms (laws.py), by one
sparse product of the stacked operators (:func:`dem_static.assembly.product_hessian`)."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from dem_static.assembly import product_hessian
from dem_static.laws.solid import NDOF, Walls3D, energy_terms


def assemble_stiffness(model, walls: Walls3D | None = None, particles=None):
    """K (6N x 6N CSR, symmetric, sorted indices) and the wall load vector (6N,); with
    ``particles`` only the rows of their DOFs (in the order given)."""
    left, right, wb = [], [], []
    for B, W, b in energy_terms(model, walls):
        B = B.tocsr()                     # sums the duplicates
        B.eliminate_zeros()
        b = np.broadcast_to(np.asarray(b, float), B.shape[0])
        if sp.issparse(W):                # block weights (flexion): W B has its own pattern
            right.append((W @ B).tocsr())
            wb.append(W @ b)
        else:
            w = np.broadcast_to(np.asarray(W, float), B.shape[0])
            right.append(sp.csr_matrix((B.data * np.repeat(w, np.diff(B.indptr)), B.indices,
                                        B.indptr), shape=B.shape))
            wb.append(w * b)
        left.append(B)
    operators = [sp.vstack(left, format="csr"), sp.vstack(right, format="csr"),
                 np.concatenate(wb)]
    del left, right
    return product_hessian(operators, particles, NDOF)

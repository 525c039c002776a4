"""K = sum B^T W B and the wall load f = sum B^T W b of the 3D energy terms (laws.py)."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from dem_static.laws.solid import Walls3D, energy_terms


def assemble_stiffness(model, walls: Walls3D | None = None):
    """K (6N x 6N CSR, symmetric) and the wall load vector (6N,)."""
    terms = energy_terms(model, walls)
    diag = [t for t in terms if not sp.issparse(t[1])]
    block = [t for t in terms if sp.issparse(t[1])]
    B = sp.vstack([t[0] for t in diag], format="csr")
    w = np.concatenate([np.broadcast_to(t[1], t[0].shape[0]) for t in diag])
    b = np.concatenate([np.broadcast_to(t[2], t[0].shape[0]) for t in diag])
    WB = sp.diags(w) @ B
    K = (B.T @ WB).tocsr()
    f = WB.T @ b
    for Bb, W, bb in block:
        Bb = Bb.tocsr()
        WBb = W @ Bb
        K = K + (Bb.T @ WBb).tocsr()
        f = f + WBb.T @ np.broadcast_to(bb, Bb.shape[0])
    K.sum_duplicates()
    return K.tocsr(), np.asarray(f).ravel()

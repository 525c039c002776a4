"""Assembly of the stiffness as the Hessian of one elastic energy, generic over the laws.

W = sum over terms of 1/2 sum_k w_k (B u - b)_k^2 (:func:`dem_static.laws.energy_terms`),
so K = B^T diag(w) B and the load of the prescribed part is f = B^T diag(w) b. Nothing here
names a law. Two kinds of terms (:class:`dem_static.laws.Term`):

- **grouped** terms (springs, flexion, walls, hoop): every group of rows touches a fixed
  small set of particles (a link: two), so its Hessian is a dense block R^T diag(w) R. The
  blocks of the terms that share one particle array are summed, split into 3 x 3 particle
  blocks, the diagonal ones accumulated by ``bincount`` and the others sorted once into a
  block-sparse (BSR) matrix, converted to CSR once;
- **sparse** terms (the volumetric strain of a cell: a ragged row): K = B^T (w B) by one
  CSR x CSR product, with B^T built in CSR directly (no CSC conversions).

The grouped blocks are processed in chunks of :data:`CHUNK` groups, so the dense temporaries
stay small; every index array is int32 when the sizes allow.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from .laws import energy_terms
from .walls import Walls

CHUNK = 1 << 15          # groups per chunk of dense blocks


def _index_dtype(n):
    return np.int32 if n < np.iinfo(np.int32).max else np.int64


def _as_vector(value, n):
    return np.broadcast_to(np.asarray(value, float), (n,))


def grouped_hessian(terms, n_particles: int):
    """K (3N x 3N CSR) and f (3N,) of grouped terms sharing the 3-DOF particle layout."""
    N = n_particles
    diag = np.zeros(9 * N)
    f = np.zeros(3 * N)
    pr, pc, pv = [], [], []
    shared = {}
    for t in terms:                                   # terms on one particle array: summed
        shared.setdefault(id(t.particles), []).append(t)
    nine, three = np.arange(9), np.arange(3)
    for group in shared.values():
        P = group[0].particles
        G, p = P.shape
        for s in range(0, G, CHUNK):
            e = min(G, s + CHUNK)
            Pc = P[s:e]
            H = np.zeros((e - s, 3 * p, 3 * p))
            fb = np.zeros((e - s, 3 * p))
            for t in group:
                R = t.rows[s:e]
                r = R.shape[1]
                w = _as_vector(t.w, G * r)[s * r:e * r].reshape(-1, r)
                Rw = R * w[:, :, None]
                H += np.matmul(R.transpose(0, 2, 1), Rw)
                b = _as_vector(t.b, G * r)[s * r:e * r].reshape(-1, r)
                fb += np.matmul(b[:, None, :], Rw)[:, 0]            # R^T (w b)
            for a in range(p):
                f += np.bincount((3 * Pc[:, a:a + 1] + three).ravel(),
                                 fb[:, 3 * a:3 * a + 3].ravel(), 3 * N)
                for c in range(p):
                    blk = np.ascontiguousarray(H[:, 3 * a:3 * a + 3, 3 * c:3 * c + 3])
                    blk = blk.reshape(-1, 9)
                    cell = Pc[:, a]
                    if a != c:
                        same = cell == Pc[:, c]
                        off = ~same
                        pr.append(cell[off])
                        pc.append(Pc[off, c])
                        pv.append(blk[off])
                        if not same.any():
                            continue
                        blk, cell = blk[same], cell[same]
                    diag += np.bincount((9 * cell[:, None] + nine).ravel(), blk.ravel(), 9 * N)
    n_blocks = N + sum(len(r) for r in pr)
    idx = _index_dtype(9 * n_blocks)
    key = np.concatenate([r.astype(np.int64) * N + c for r, c in zip(pr, pc)]
                         + [np.arange(N, dtype=np.int64) * (N + 1)])
    del pr, pc
    order = np.argsort(key, kind="stable")
    key = key[order]
    start = np.flatnonzero(np.r_[True, key[1:] != key[:-1]])
    data = np.concatenate(pv + [diag.reshape(N, 9)])[order]
    del pv, diag, order
    if len(start) < len(key):
        data = np.add.reduceat(data, start, axis=0)
        key = key[start]
    indices = (key % N).astype(idx)
    indptr = np.zeros(N + 1, idx)
    np.cumsum(np.bincount(key // N, minlength=N), out=indptr[1:])
    del key
    K = sp.bsr_matrix((data.reshape(-1, 3, 3), indices, indptr), shape=(3 * N, 3 * N))
    return K.tocsr(), f


def sparse_hessian(terms, n_dofs: int):
    """K = sum B^T (w B) (CSR) and f = sum B^T (w b) of terms given by a sparse B.
    The list ``terms`` is emptied as its terms are used (their operators can be freed)."""
    K, f = None, np.zeros(n_dofs)
    while terms:
        t = terms.pop(0)
        B = t.B.tocoo()
        t = dict(w=t.w, b=t.b)
        m = B.shape[0]
        w = _as_vector(t["w"], m)
        WB = sp.csr_matrix((w[B.row] * B.data, (B.row, B.col)), shape=B.shape)
        Bt = sp.csr_matrix((B.data, (B.col, B.row)), shape=(B.shape[1], m))
        del B
        Kt = Bt @ WB
        del WB
        Kt.sort_indices()                 # canonical: the sums below are linear merges
        f += Bt @ (w * _as_vector(t["b"], m))
        del Bt
        if K is None:
            K = Kt
        else:
            mats = [K, Kt]
            del K, Kt
            K = _sum_consumed(mats)
    return K, f


def assemble_terms(terms, n_dofs: int, consume: bool = False):
    """K (n x n CSR, symmetric, sorted indices) and f (n,) of a list of
    :class:`~dem_static.laws.Term`; ``consume``: empty the list as the terms are used, so
    that their operators are freed during the assembly (the caller keeps no reference)."""
    if not terms:
        return sp.csr_matrix((n_dofs, n_dofs)), np.zeros(n_dofs)
    grouped = [t for t in terms if t.grouped and n_dofs % 3 == 0
               and t.rows.shape[2] == 3 * t.particles.shape[1]]
    others = [t for t in terms if not any(t is g for g in grouped)]
    if consume:
        terms.clear()
    K, f = None, np.zeros(n_dofs)
    if others:                        # first: its temporaries are gone before the blocks
        K, fs = sparse_hessian(others, n_dofs)
        f += fs
    if grouped:
        mats = [] if K is None else [K]
        K = None
        Kg, fg = grouped_hessian(grouped, n_dofs // 3)
        f += fg
        mats.append(Kg)
        del Kg
        K = mats[0] if len(mats) == 1 else _sum_consumed(mats)
        del mats
    K = K.tocsr()
    K.sort_indices()
    nnz = K.nnz
    K.eliminate_zeros()               # the structural zeros of the 3 x 3 blocks (lattices)
    if K.nnz < nnz:                   # compact: eliminate_zeros keeps the longer arrays
        K = sp.csr_matrix((K.data.copy(), K.indices.copy(), K.indptr), shape=K.shape)
        K.has_sorted_indices = True
    return K, f


def _sum_consumed(mats, chunks=16):
    """Sum of CSR matrices of one shape, by row chunks, emptying the list ``mats`` (so that
    the inputs are freed before the chunks are joined: peak = inputs + output, not the
    nnz(A) + nnz(B) arrays that scipy's sum allocates and keeps)."""
    n = mats[0].shape[0]
    step = max(1, -(-n // chunks))
    data, indices, lengths = [], [], []
    for r0 in range(0, n, step):
        part = mats[0][r0:r0 + step]
        for M in mats[1:]:
            part = part + M[r0:r0 + step]
        part.sort_indices()
        data.append(part.data.copy())
        indices.append(part.indices.copy())
        lengths.append(np.diff(part.indptr))
    shape = mats[0].shape
    mats.clear()
    idx = _index_dtype(sum(len(d) for d in data))
    indptr = np.zeros(n + 1, idx)
    np.cumsum(np.concatenate(lengths), out=indptr[1:])
    indices = np.concatenate(indices).astype(idx, copy=False)
    return sp.csr_matrix((np.concatenate(data), indices, indptr), shape=shape)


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
    return assemble_terms(energy_terms(model, walls), 3 * model.n_particles, consume=True)


def row_bound(terms, n_dofs: int, weights=None) -> np.ndarray:
    """An upper bound (n,) of the weighted absolute row sums sum_l |K_kl| w_l, without K:
    sum over terms of |B|^T (|w| * (|B| weights)) (the triangle inequality term by term).
    With weights 1/sqrt(m) it bounds lambda_max(M^-1 K) by Gershgorin (dynamic relaxation)."""
    x = np.ones(n_dofs) if weights is None else np.asarray(weights, float)
    out = np.zeros(n_dofs)
    for t in terms:
        B = abs(t.B.tocsr())
        out += B.T @ (np.abs(_as_vector(t.w, B.shape[0])) * (B @ x))
    return out

"""Sparse products over row blocks on several threads.

scipy's CSR kernels (matrix-vector and matrix-matrix products) release the GIL, so row blocks
of one product run on the machine's cores at once (measured: a CSR matvec of 3e6 rows on 2
cores, 0.84 -> 0.46 s wall). :class:`Blocked` is a CSR matrix cut into row blocks of about
equal nonzeros (views: no copy of the matrix) whose ``@`` and :meth:`Blocked.rmatvec`
(``A.T @ x``) run the blocks on a shared pool; :func:`map_blocks` runs any per-block work.
Small matrices (below :data:`MIN_NNZ` nonzeros) stay on the calling thread.

:func:`dot` and :func:`norm` are the inner products of the iterative solvers without BLAS:
numpy's ``a @ b`` on vectors calls OpenBLAS's threaded ddot, whose threads, on a loaded machine
and beside this module's pool, took 10-20 ms for a dot product of 4e4 entries (einsum: 0.015
ms) and 16-20 ms for 3e6 (einsum 7 ms).
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import scipy.sparse as sp

try:                                   # scipy's kernel, y += A x into a given y
    from scipy.sparse._sparsetools import csr_matvec as _csr_matvec
except ImportError:                    # pragma: no cover (another scipy layout)
    _csr_matvec = None

MIN_NNZ = 200_000          # below this a product is cheaper than handing it to threads
_POOLS: dict = {}


def cores() -> int:
    """The CPU cores this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:                      # pragma: no cover (not Linux)
        return max(1, os.cpu_count() or 1)


def pool(threads: int) -> ThreadPoolExecutor:
    """A pool of ``threads`` workers, created once per count and process (a forked child
    has none of its parent's threads) and shared."""
    key = (os.getpid(), threads)
    if key not in _POOLS:
        _POOLS[key] = ThreadPoolExecutor(max_workers=threads)
    return _POOLS[key]


def map_blocks(func, items, threads: int) -> list:
    """``[func(item) for item in items]``, on ``threads`` threads when more than one."""
    items = list(items)
    if threads <= 1 or len(items) <= 1:
        return [func(item) for item in items]
    return list(pool(threads).map(func, items))


def compressed(kind, data, indices, indptr, shape):
    """A CSR (``kind`` "csr") or CSC matrix on these very arrays. scipy's constructor copies
    arrays that are views of larger ones (its ``prune``): a row block of K would be a copy."""
    M = (sp.csr_matrix if kind == "csr" else sp.csc_matrix)(shape, dtype=data.dtype)
    M.data, M.indices, M.indptr = data, indices, indptr
    return M


def row_view(A, r0: int, r1: int) -> sp.csr_matrix:
    """Rows r0:r1 of the CSR matrix A sharing its data and indices (only indptr is new)."""
    a, b = A.indptr[r0], A.indptr[r1]
    view = compressed("csr", A.data[a:b], A.indices[a:b], A.indptr[r0:r1 + 1] - a,
                      (r1 - r0, A.shape[1]))
    view.has_sorted_indices = A.has_sorted_indices
    return view


def row_splits(A, parts: int) -> list:
    """Row bounds [(r0, r1), ...] of ``parts`` blocks of about equal nonzeros."""
    n = A.shape[0]
    cuts = np.searchsorted(A.indptr, np.linspace(0, A.nnz, parts + 1)[1:-1])
    bounds = np.unique(np.r_[0, np.clip(cuts, 0, n), n])
    return [(int(r0), int(r1)) for r0, r1 in zip(bounds[:-1], bounds[1:])]


def stack(parts: list) -> sp.csr_matrix:
    """The CSR matrices ``parts`` (same column count) one above the other, emptying the list:
    each part is freed once copied and its memory handed back to the system
    (:func:`release`), so the resident memory stays near that of the parts (the new arrays'
    pages are only touched as they fill) instead of the parts plus the result of
    ``scipy.sparse.vstack``."""
    if len(parts) == 1:
        return parts.pop()
    nnz, rows = sum(p.nnz for p in parts), sum(p.shape[0] for p in parts)
    index = np.int32 if nnz < np.iinfo(np.int32).max and parts[0].shape[1] < 2 ** 31 else np.int64
    data = np.empty(nnz, np.result_type(*[p.dtype for p in parts]))
    indices, indptr = np.empty(nnz, index), np.empty(rows + 1, index)
    indptr[0] = 0
    sort = all(p.has_sorted_indices for p in parts)
    shape = (rows, parts[0].shape[1])
    k = r = 0
    while parts:
        p = parts.pop(0)
        m = p.shape[0]
        data[k:k + p.nnz] = p.data
        indices[k:k + p.nnz] = p.indices
        indptr[r + 1:r + m + 1] = p.indptr[1:] + k
        k, r = k + p.nnz, r + m
        del p
        release()
    out = sp.csr_matrix((data, indices, indptr), shape=shape, copy=False)
    out.has_sorted_indices = sort
    return out


def release() -> None:
    """Return the freed heap memory to the system (glibc's malloc_trim; elsewhere nothing)."""
    global _TRIM
    if _TRIM is None:
        try:
            import ctypes
            _TRIM = ctypes.CDLL("libc.so.6").malloc_trim
        except (OSError, AttributeError):       # pragma: no cover (not glibc)
            _TRIM = False
    if _TRIM:
        _TRIM(0)


_TRIM = None


def dot(a, b) -> float:
    """a . b of two vectors by numpy's own summation loop (einsum), not BLAS."""
    return float(np.einsum("i,i->", a, b))


def norm(a) -> float:
    """||a||_2 of a vector by :func:`dot` (no scaling against overflow: solver residuals)."""
    return float(np.sqrt(dot(a, a)))


class Blocked:
    """The CSR matrix ``A`` as ``threads`` row blocks: ``B @ x`` and ``B.rmatvec(x)``
    (``A.T @ x``, the partial sums of the blocks added) on that many threads."""

    def __init__(self, A, threads: int = 1):
        self.A = A
        self.shape, self.nnz = A.shape, A.nnz
        self.threads = threads if A.nnz >= MIN_NNZ else 1
        self.blocks = ([(r0, r1, row_view(A, r0, r1)) for r0, r1 in row_splits(A, self.threads)]
                       if self.threads > 1 else [])
        self.transposed = [compressed("csc", v.data, v.indices, v.indptr, v.shape[::-1])
                           for _, _, v in self.blocks]           # their transposes, no copy

    def __matmul__(self, x):
        if not self.blocks:
            return self.A @ x
        x = np.ascontiguousarray(x, dtype=np.result_type(self.A.dtype, x.dtype))
        out = np.zeros(self.shape[0], x.dtype)

        def part(block):
            r0, r1, view = block
            if _csr_matvec is None or x.ndim != 1 or view.dtype != x.dtype:
                out[r0:r1] = view @ x
            else:                                   # accumulates into the slice: no temporary
                _csr_matvec(r1 - r0, self.shape[1], view.indptr, view.indices, view.data, x,
                            out[r0:r1])
        map_blocks(part, self.blocks, self.threads)
        return out

    def rmatvec(self, x):
        if not self.blocks:
            return self.A.T @ x
        parts = map_blocks(lambda k: self.transposed[k] @ x[self.blocks[k][0]:self.blocks[k][1]],
                           range(len(self.blocks)), self.threads)
        out = parts[0]
        for p in parts[1:]:
            out += p
        return out

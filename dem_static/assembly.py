"""Assembly of the stiffness as the Hessian of one elastic energy, generic over the laws.

W = sum over terms of 1/2 sum_k w_k (B u - b)_k^2 (:func:`dem_static.laws.energy_terms`),
so K = B^T diag(w) B and the load of the prescribed part is f = B^T diag(w) b. Nothing here
names a law. The rows of every term are stacked into one CSR operator B (M x n): a grouped
term (:class:`dem_static.laws.Term`: springs, flexion, walls, hoop; every group of rows on a
fixed small set of particles) gives its dense rows directly, with a uniform row length and
no sort; a sparse term (the volumetric strain of a cell: a ragged row) its CSR rows. The
exact zeros (the y slots of an x row, rows of weight 0) are dropped, and then

    K = B^T (w B)

is **one** sparse product (scipy's two-pass CSR x CSR, which sums the contributions of all
terms as it goes: no COO triplets, no sort of the entries, no sum of matrices), followed by
an in-place sort of each row's columns; w B is B scaled in place once B^T is formed (no copy).
Index arrays are int32 when the sizes allow.
``particles`` restricts the product to the rows of K of some particles' DOFs (a distributed
solver's own rows): the product then costs in proportion to them (B itself is still
built for the whole model).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from .laws import energy_terms
from .operators import index_dtype
from .walls import Walls


def _as_vector(value, n):
    return np.broadcast_to(np.asarray(value, float), (n,))


def _slots(t):
    """The DOF slots of a grouped term's rows that are nonzero in some group, in the
    flattened (r, k) row layout, and the entries per row (r,): the slots zero in every
    group (the y slots of an x row, the translations of a flexion row) are never written."""
    G, r, k = t.rows.shape
    used = t.rows.reshape(G, r * k).any(axis=0)
    return np.flatnonzero(used), used.reshape(r, k).sum(1)


def stacked_operator(terms, n_dofs: int, consume: bool = False):
    """B (M x n CSR: the rows of all terms, only the entries where w B is nonzero), w (M,)
    and w b (M,). Every term's rows are written once, into the arrays of B: a grouped term's
    dense rows (without the slots that are zero in every group), a sparse term's CSR rows
    (COO converted, its duplicates summed). ``consume``: empty the list ``terms``."""
    ops = [_slots(t) if t.grouped else (t.B if sp.isspmatrix_csr(t.B) else t.B.tocsr())
           for t in terms]
    sizes = [t.rows.shape[0] * op[0].size if isinstance(op, tuple) else op.nnz
             for t, op in zip(terms, ops)]
    idx = index_dtype(max(n_dofs, sum(sizes)))
    data, indices = np.empty(sum(sizes)), np.empty(sum(sizes), idx)
    counts, ws, bs, pos = [], [], [], 0
    for t, op, size in zip(terms, ops, sizes):
        m = t.n_rows
        out, cols = data[pos:pos + size], indices[pos:pos + size]
        if isinstance(op, tuple):
            slots, per_row = op
            G, r, k = t.rows.shape
            d = k // t.particles.shape[1]                 # DOFs per particle
            np.take(t.rows.reshape(G, r * k), slots, axis=1, out=out.reshape(G, len(slots)))
            slot = slots % k                              # DOF slot within the group
            cols.reshape(G, len(slots))[:] = (d * t.particles.astype(idx)[:, slot // d]
                                              + (slot % d).astype(idx))
            count = np.tile(per_row.astype(idx), G)
        else:
            out[:], cols[:], count = op.data, op.indices, np.diff(op.indptr)
        w = _as_vector(t.w, m)
        if not np.all(w != 0):
            out *= np.repeat(w != 0, count)               # rows of weight 0: no entries
        counts.append(count)
        ws.append(w)
        bs.append(_as_vector(t.b, m))
        pos += size
    del ops
    if consume:
        terms.clear()
    w = np.concatenate(ws)
    wb = w * np.concatenate(bs)
    indptr = np.zeros(len(w) + 1, idx)
    np.cumsum(np.concatenate(counts), out=indptr[1:])
    del counts, ws, bs
    B = sp.csr_matrix((data, indices, indptr), shape=(len(w), n_dofs))
    del data, indices, indptr
    B.eliminate_zeros()                   # in place: zeros of single groups, zero weights
    return B, w, wb


def _trim(K):
    """Shrink K's data and indices in place to nnz (scipy's product allocates the symbolic
    count and leaves out the exact zeros of the sums, a view of the longer arrays remains)."""
    for name in ("data", "indices"):
        base = getattr(K, name).base
        if (isinstance(base, np.ndarray) and base.flags.owndata and base.ndim == 1
                and base.size > K.nnz and getattr(K, name).ctypes.data == base.ctypes.data):
            setattr(K, name, base)        # the view dropped: K holds the base alone
            base.resize(K.nnz, refcheck=False)


def product_hessian(operators: list, particles=None, dofs: int = 3):
    """K = B^T (W B) (n x n CSR, sorted indices, no stored zeros: scipy's product leaves
    them out) and f = B^T (W b) (n,) by one sparse product, from ``operators`` = [B, W, W b]:
    the stacked operator B (M x n CSR), the weights W, either a vector w (M,) (W = diag(w):
    B is then scaled in place into w B once transposed) or the weighted rows W B (M x n CSR,
    any pattern: W may couple rows, e.g. the 3D flexion blocks), and W b (M,). The list is
    emptied, so that each operator is freed once used.
    ``particles``: only the rows of those particles' DOFs (``dofs`` per particle), in the
    order given."""
    B, W, wb = operators
    operators.clear()
    Bt = B.T.tocsr()                      # B^T in CSR by one linear transposition
    if sp.issparse(W):
        WB = W
        del B, W
    else:
        B.data *= np.repeat(W, np.diff(B.indptr))     # in place: w B
        WB = B
        del B, W
    if particles is not None:
        p = np.asarray(particles, np.int64)
        Bt = Bt[(dofs * p[:, None] + np.arange(dofs)).ravel()]
    f = Bt @ wb
    K = Bt @ WB
    del Bt, WB
    K.sort_indices()
    _trim(K)                              # the product left out its exact zeros: a tail
    return K, f


def assemble_terms(terms, n_dofs: int, consume: bool = False, particles=None):
    """K (n x n CSR, symmetric, sorted indices) and f (n,) of a list of
    :class:`~dem_static.laws.Term`; ``consume``: empty the list as the terms are used, so
    that their operators are freed during the assembly (the caller keeps no reference).

    ``particles`` (optional index array): assemble only the rows of K and f of these
    particles' DOFs (d per particle, taken from the grouped terms; 3 in 2D), in the order
    given: K is (d len(particles)) x n, f (d len(particles),). The product then costs in
    proportion to those rows (the other rows are never formed; the terms and B are still
    built for the whole model)."""
    d = next((t.rows.shape[2] // t.particles.shape[1] for t in terms if t.grouped), 3)
    if terms:
        return product_hessian(list(stacked_operator(terms, n_dofs, consume)), particles, d)
    K, f = sp.csr_matrix((n_dofs, n_dofs)), np.zeros(n_dofs)
    if particles is not None:
        rows = (d * np.asarray(particles, np.int64)[:, None] + np.arange(d)).ravel()
        K, f = K[rows], f[rows]
    return K, f


def assemble_stiffness(model, walls: Walls | None = None, particles=None):
    """K (3N x 3N CSR, symmetric) and the wall load vector f_walls (3N,) of a model;
    with ``particles`` only their rows (:func:`assemble_terms`).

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
    return assemble_terms(energy_terms(model, walls), 3 * model.n_particles, consume=True,
                          particles=particles)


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

"""Partition the particles over P ranks and cut the energy terms into per-rank pieces.

The stiffness is K = sum over terms of B^T diag(w) B (:mod:`dem_static.assembly`), so the
rows of K that belong to a set O of particles are exact when one assembles only the term
rows (groups) that touch O: a link touching O, and a volumetric (Green-Gauss) row of a cell
whose stencil touches O, i.e. the cells of the one-ring of O, whose stencils reach the
two-ring (the neighbour-of-neighbour coupling). :func:`pieces` yields, for each rank, those
term rows renumbered to a local particle numbering (the owned particles first, then the halo
they reach), so that :func:`dem_static.assembly.assemble_terms` on a piece gives the owned
rows of K exactly (its halo rows are partial and dropped).

Partitions (:func:`partition`):

- ``"tiles"``: contiguous ranges of the tessellation's own particle order;
- ``"graph"``: PETSc's ``MatPartitioning`` (PT-Scotch) on the link graph (petsc4py needed;
  Debian's PT-Scotch is not reproducible from run to run: the first call of a process may
  give another, equally good, partition);
- ``"bisection"``: recursive coordinate bisection of the seeds (split at the median along
  the longest extent, recursively): deterministic, and as good as the graph partitioner on
  the blocks and boxes measured (docs/petsc.md), the default.

Both give each rank a set of particles; the particles are then renumbered rank by rank so
that every rank owns a contiguous range (:class:`Layout`). :func:`ghosts` counts the
off-rank particles in each rank's rows of K, the volume a distributed matrix-vector product
receives (measured in ``docs/petsc.md``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..laws import Term

PARTITIONS = ("bisection", "graph", "tiles")


@dataclass(eq=False)
class Layout:
    """``part`` (N,) rank of each particle; ``new`` (N,) its index in the rank-by-rank
    numbering; ``counts`` (P,) particles per rank (rank p owns new indices
    ``starts[p] ... starts[p + 1] - 1``)."""

    part: np.ndarray
    new: np.ndarray
    counts: np.ndarray

    @classmethod
    def from_part(cls, part, n_parts):
        part = np.asarray(part, np.int64)
        order = np.argsort(part, kind="stable")
        new = np.empty(len(part), np.int64)
        new[order] = np.arange(len(part))
        return cls(part, new, np.bincount(part, minlength=n_parts))

    @property
    def starts(self):
        return np.r_[0, np.cumsum(self.counts)]

    def dofs(self, bs):
        """(n,) the new index of each original DOF (bs DOFs per particle)."""
        return (bs * self.new[:, None] + np.arange(bs)).ravel()


def partition(n_particles, links, n_parts, method="bisection", x=None) -> Layout:
    """The :class:`Layout` of ``n_parts`` parts: ``"tiles"`` (contiguous ranges of the
    particle order), ``"bisection"`` (of the seeds ``x`` (N, d)) or ``"graph"`` (PT-Scotch
    through PETSc on the link graph, ``links`` (L, 2)).

    >>> partition(5, np.zeros((0, 2), int), 2, "tiles").counts.tolist()
    [3, 2]
    >>> partition(4, None, 2, x=np.array([[0.0, 0], [3, 0], [1, 0], [2, 0]])).part.tolist()
    [0, 1, 0, 1]
    """
    N = int(n_particles)
    if method not in PARTITIONS:
        raise ValueError(f"unknown partition {method!r}; choose one of {list(PARTITIONS)}")
    if n_parts == 1 or method == "tiles" or N < 2 * n_parts:
        return Layout.from_part((np.arange(N) * n_parts) // max(N, 1), n_parts)
    if method == "bisection":
        return Layout.from_part(bisection(np.asarray(x, float), n_parts), n_parts)
    try:
        from petsc4py import PETSc
    except ImportError:
        raise ImportError("partition 'graph' needs petsc4py (docs/petsc.md); use "
                          "'bisection'") from None
    links = np.asarray(links, np.int64)
    A = sp.coo_matrix((np.ones(2 * len(links)), (np.r_[links[:, 0], links[:, 1]],
                                                 np.r_[links[:, 1], links[:, 0]])),
                      shape=(N, N)).tocsr()
    A.sum_duplicates()
    A.setdiag(0)
    A.eliminate_zeros()
    adj = PETSc.Mat().createAIJ((N, N), comm=PETSc.COMM_SELF,
                                csr=(A.indptr.astype(PETSc.IntType),
                                     A.indices.astype(PETSc.IntType), A.data))
    adj.assemble()
    mp = PETSc.MatPartitioning().create(comm=PETSc.COMM_SELF)
    mp.setType("ptscotch")
    mp.setAdjacency(adj)
    prefix = "dem_partition_"
    mp.setOptionsPrefix(prefix)
    db = PETSc.Options()
    db[prefix + "mat_partitioning_nparts"] = int(n_parts)
    mp.setFromOptions()
    parts = PETSc.IS()
    mp.apply(parts)
    part = np.array(parts.getIndices(), np.int64)
    db.delValue(prefix + "mat_partitioning_nparts")
    for obj in (parts, mp, adj):
        obj.destroy()
    return Layout.from_part(part, n_parts)


def bisection(x, n_parts) -> np.ndarray:
    """(N,) part of each point: recursive bisection at the (weighted) median along the
    longest extent, parts of N p / P points (a loop over the parts, not the points)."""
    part = np.zeros(len(x), np.int64)
    todo = [(np.arange(len(x)), 0, n_parts)]
    while todo:
        idx, first, p = todo.pop()
        if p == 1:
            part[idx] = first
            continue
        p1 = p // 2
        k = (len(idx) * p1) // p
        axis = int(np.argmax(np.ptp(x[idx], axis=0)))
        order = np.lexsort((idx, x[idx, axis]))         # ties by index: deterministic
        todo += [(idx[order[:k]], first, p1), (idx[order[k:]], first + p1, p - p1)]
    return part


def ghosts(K, layout: Layout, bs) -> np.ndarray:
    """(P,) off-rank particles in the columns of each rank's rows of K (a matrix-vector
    product receives their bs DOFs each): the communication volume of a partition."""
    C = sp.csr_matrix(K).tocoo()
    pr, pc = C.row // bs, C.col // bs
    rank = layout.part[pr]
    off = layout.part[pc] != rank
    key = np.unique(rank[off] * (len(layout.part)) + pc[off])
    return np.bincount(key // len(layout.part), minlength=len(layout.counts))


@dataclass(eq=False)
class Piece:
    """What one rank needs to assemble its rows: ``terms`` (on the local particles, owned
    first), ``local`` (n_local,) the original index of each local particle, ``n_owned``."""

    terms: list
    local: np.ndarray
    n_owned: int


def _rows_by_rank(B, part, bs, n_parts):
    """For a sparse operator B (M x bs N): the rows touching each rank's particles."""
    C = B.tocoo()
    key = np.unique(C.row.astype(np.int64) * n_parts + part[C.col // bs])
    return [key[key % n_parts == p] // n_parts for p in range(n_parts)]


def pieces(terms, layout: Layout, bs):
    """Yield one :class:`Piece` per rank (in rank order) from the terms of the whole model;
    grouped terms are cut by groups (a group touching an owned particle), sparse ones by
    rows (a row with an entry on an owned DOF). Vectorised; the pieces are made one at a
    time, so that a sender holds one piece at once."""
    P = len(layout.counts)
    part = layout.part
    N = len(part)
    sparse_rows = {}
    csr = {}
    for k, t in enumerate(terms):
        if not t.grouped:
            csr[k] = t.B.tocsr()
            sparse_rows[k] = _rows_by_rank(csr[k], part, bs, P)
    order = np.argsort(layout.new)                  # original index of each new index
    starts = layout.starts
    lookup = np.full(N, -1, np.int64)
    for p in range(P):
        owned = order[starts[p]:starts[p + 1]]
        cut = []
        touched = [owned]
        for k, t in enumerate(terms):
            if t.grouped:
                sel = np.flatnonzero((part[t.particles] == p).any(axis=1))
                cut.append((t, sel))
                touched.append(t.particles[sel].ravel())
            else:
                rows = sparse_rows[k][p]
                Bp = csr[k][rows]
                cut.append((t, rows, Bp))
                touched.append(np.unique(Bp.indices // bs))
        seen = np.zeros(N, bool)
        seen[np.concatenate(touched)] = True
        seen[owned] = False
        local = np.r_[owned, np.flatnonzero(seen)]
        lookup[local] = np.arange(len(local))
        out = []
        for item in cut:
            t = item[0]
            if t.grouped:
                sel = item[1]
                G, r = t.rows.shape[:2]
                w = np.broadcast_to(np.asarray(t.w, float), (G * r,)).reshape(G, r)[sel]
                b = np.broadcast_to(np.asarray(t.b, float), (G * r,)).reshape(G, r)[sel]
                out.append(Term(t.name, w=w.ravel(), b=b.ravel(),
                                particles=lookup[t.particles[sel]], rows=t.rows[sel],
                                n_dofs=bs * len(local)))
            else:
                rows, Bp = item[1], item[2]
                M = t.B.shape[0]
                cols = bs * lookup[Bp.indices // bs] + Bp.indices % bs
                Bl = sp.csr_matrix((Bp.data, cols, Bp.indptr), shape=(len(rows), bs * len(local)))
                w = np.broadcast_to(np.asarray(t.w, float), (M,))[rows]
                b = np.broadcast_to(np.asarray(t.b, float), (M,))[rows]
                out.append(Term(t.name, Bl, w.copy(), b.copy()))
        lookup[local] = -1
        yield Piece(out, local, len(owned))

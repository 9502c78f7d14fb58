"""Sparse LU in block triangular form, for ``J = I − γ P_π`` on task products.

A product's state chain is rarely strongly connected: the task's DFA moves forward
(q0 → q1 → …, into the accepting or the failure state) and never back, so every
transition leads to the same DFA layer or a later one. Ordered by strongly
connected components in topological order, J is block upper triangular; this
module factorises only the diagonal blocks (one SuperLU each) and solves by block
back-substitution, as KLU does for circuit matrices. The off-diagonal blocks are
used as they are, in sparse matrix–vector products, and cause no fill; a single LU
of the whole J fills them in (L_ii⁻¹ J_ij) and couples the layers' orderings. On
grid products × the seed's task (3 large components, one per DFA layer) the blocks
have less fill and factorise faster than one LU (docs/engine.md; ``python -m
benchmarks irl``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.sparse.csgraph import connected_components

__all__ = [
    "BlockTriangularLU",
    "ChainBlocks",
    "FactorPlan",
    "chain_blocks",
    "diagonal_lu",
    "factorize",
    "min_degree_order",
]

#: strongly connected components smaller than this are merged with their neighbours in
#: topological order into one diagonal block (a block per absorbing state would cost a
#: Python call per block in every solve)
MIN_BLOCK_STATES = 64
#: below this many states one LU of the whole matrix is faster: a solve then costs
#: more in Python calls per block than it saves in fill (on grid products the two
#: break even near this size, for a step's mix of factorisations and solves)
MIN_STATES = 3_000


@dataclass(frozen=True)
class ChainBlocks:
    """A symmetric permutation that makes a chain's matrix block upper triangular.

    Attributes:
        order: (N,) the state at each position of the permuted matrix.
        bounds: block boundaries in that order: block ``i`` is positions
            ``bounds[i]:bounds[i + 1]``; ``bounds[0] == 0`` and ``bounds[-1] == N``.
    """

    order: np.ndarray
    bounds: tuple[int, ...]


def chain_blocks(
    graph: sp.spmatrix, min_block: int | None = None, min_states: int | None = None
) -> ChainBlocks | None:
    """The block triangular form of matrices with the sparsity pattern of ``graph``
    (N×N, an entry for every possible transition x → x'), or None when one LU of the
    whole matrix is the better choice: it has fewer than ``min_states`` states, or a
    single block (the chain is strongly connected, or its components are all small).

    Any matrix whose entries lie within ``graph``'s pattern (plus the diagonal) is
    block upper triangular in this order, whatever the values: the form depends on
    the pattern only, so it is computed once per MDP. ``min_block`` and
    ``min_states`` default to :data:`MIN_BLOCK_STATES` and :data:`MIN_STATES`.
    """
    min_block = MIN_BLOCK_STATES if min_block is None else min_block
    min_states = MIN_STATES if min_states is None else min_states
    graph = sp.csr_matrix(graph)
    n = graph.shape[0]
    if n < min_states:
        return None
    count, labels = connected_components(graph, directed=True, connection="strong")
    if count == 1:
        return None
    # scipy numbers the components in reverse topological order (Pearce's algorithm
    # finishes a component after all it leads to); check it rather than rely on it
    src = np.repeat(np.arange(n), np.diff(graph.indptr))
    cross = labels[src] != labels[graph.indices]
    if not bool(np.all(labels[src[cross]] > labels[graph.indices[cross]])):
        return None
    rank = count - 1 - labels  # topological: sources first
    order = np.argsort(rank, kind="stable")
    sizes = np.bincount(rank, minlength=count)
    # a large component is a block of its own; runs of small ones between them are one
    # block each: a block starts at every component that is large or follows a large one
    big = sizes >= min_block
    starts = np.flatnonzero(big[1:] | big[:-1]) + 1
    if starts.size == 0:
        return None
    ends = np.cumsum(sizes)
    return ChainBlocks(order=order, bounds=(0, *ends[starts - 1].tolist(), n))


def diagonal_lu(matrix: sp.spmatrix, *, ordered: bool = False) -> spla.SuperLU:
    """SuperLU of a strictly diagonally dominant M-matrix with diagonal pivots.

    Such a matrix needs no pivoting for stability, so the LU takes the diagonal
    pivots of a symmetric minimum-degree ordering of ``A + Aᵀ`` (on grid products:
    faster factorisations and solves, and less fill, than SuperLU's default partial
    pivoting and COLAMD). ``ordered=True``: the matrix is already in that order
    (:func:`min_degree_order`), and SuperLU keeps it instead of computing it again
    (the ordering is a large part of a factorisation).
    """
    return spla.splu(
        sp.csc_matrix(matrix),
        permc_spec="NATURAL" if ordered else "MMD_AT_PLUS_A",
        diag_pivot_thresh=0.0,
        options={"SymmetricMode": True},
    )


def min_degree_order(pattern: sp.spmatrix) -> np.ndarray:
    """The order of rows and columns in which :func:`diagonal_lu` factorises matrices
    of this pattern (its minimum-degree ordering, with SuperLU's elimination-tree
    postorder): ``A[order][:, order]`` is factorised in place, with the same fill.

    The ordering depends on the pattern only; it is taken from the LU of a strictly
    diagonally dominant matrix of the pattern (plus the diagonal).
    """
    dummy = sp.csr_matrix(pattern, dtype=np.float64, copy=True)
    dummy.data[:] = -1.0
    degree = np.diff(dummy.indptr).astype(np.float64)
    dummy = dummy + sp.diags(degree + 2.0)
    return np.argsort(diagonal_lu(dummy).perm_c)


@dataclass(frozen=True)
class _Part:
    """A submatrix of a fixed-pattern matrix: its structure, and where each of its
    entries sits in the matrix's ``data`` array."""

    indices: np.ndarray
    indptr: np.ndarray
    gather: np.ndarray
    shape: tuple[int, int]

    @classmethod
    def of(cls, slots: sp.spmatrix) -> _Part | None:
        """From a submatrix of the slot matrix (entry = 1 + its position in ``data``),
        None when it has no entries."""
        if slots.nnz == 0:
            return None
        return cls(slots.indices, slots.indptr, slots.data.astype(np.int64) - 1, slots.shape)

    def csc(self, data: np.ndarray) -> sp.csc_matrix:
        return sp.csc_matrix((data[self.gather], self.indices, self.indptr), shape=self.shape)

    def csr(self, data: np.ndarray) -> sp.csr_matrix:
        return sp.csr_matrix((data[self.gather], self.indices, self.indptr), shape=self.shape)


class FactorPlan:
    """How to factorise any matrix of one sparsity pattern (``I − γ P_π`` for every
    policy π of one MDP), worked out once: the block triangular form, each diagonal
    block in its minimum-degree order, and every block and off-diagonal part as a
    gather from the matrix's CSR ``data``.

    A factorisation is then a few gathers and one :func:`diagonal_lu` per block, with
    no ordering, permutation, slicing or transposition of the matrix (each would be
    paid again in every factorisation).

    Args:
        pattern: N×N CSR matrix in canonical form (sorted indices, no duplicates):
            the structure of every matrix to be factorised; its values are ignored.
            It must hold the diagonal.
        blocks: the block triangular form, or None for one LU of the whole matrix.
    """

    def __init__(self, pattern: sp.csr_matrix, blocks: ChainBlocks | None) -> None:
        if not pattern.has_canonical_format:
            raise ValueError("the pattern must be a CSR matrix in canonical format")
        n, nnz = pattern.shape[0], pattern.nnz
        if blocks is None:
            blocks = ChainBlocks(order=np.arange(n), bounds=(0, n))
        slots = sp.csr_matrix(
            (np.arange(1, nnz + 1, dtype=np.float64), pattern.indices, pattern.indptr),
            shape=pattern.shape,
        )
        spans = list(zip(blocks.bounds[:-1], blocks.bounds[1:], strict=True))
        order = blocks.order.copy()
        permuted = slots[order][:, order]
        for start, stop in spans:  # each block in its own minimum-degree order
            block = permuted[start:stop, start:stop]
            if block.nnz == 0:
                raise ValueError("a diagonal block has no entries: the matrix is singular")
            order[start:stop] = order[start:stop][min_degree_order(block)]
        self.nnz = nnz
        self.blocks = ChainBlocks(order=order, bounds=blocks.bounds)
        permuted = slots[order][:, order]
        transposed = permuted.T.tocsr()
        self._diagonal: list[_Part] = []
        self._upper: list[_Part | None] = []  # rows of a block, later columns
        self._lower_t: list[_Part | None] = []  # (earlier rows, its columns)ᵀ
        for start, stop in spans:
            rows = permuted[start:stop]
            diagonal = _Part.of(rows[:, start:stop].tocsc())
            assert diagonal is not None  # checked above
            self._diagonal.append(diagonal)
            self._upper.append(_Part.of(rows[:, stop:]))
            self._lower_t.append(_Part.of(transposed[start:stop, :start]))

    def factor(self, data: np.ndarray) -> BlockTriangularLU:
        """The LU of the matrix with this pattern and CSR values ``data`` (nnz,)."""
        if data.shape != (self.nnz,):
            raise ValueError(f"data has shape {data.shape}, the pattern {self.nnz} entries")
        return BlockTriangularLU(
            self.blocks,
            [diagonal_lu(part.csc(data), ordered=True) for part in self._diagonal],
            [None if part is None else part.csr(data) for part in self._upper],
            [None if part is None else part.csr(data) for part in self._lower_t],
        )


def factorize(matrix: sp.spmatrix, blocks: ChainBlocks | None) -> BlockTriangularLU:
    """The LU of one matrix (:class:`FactorPlan` of its own pattern): for matrices
    factorised once; keep the plan to factorise many of one pattern."""
    csr = sp.csr_matrix(matrix, copy=True)
    csr.sum_duplicates()
    return FactorPlan(csr, blocks).factor(csr.data)


class BlockTriangularLU:
    """LU of a matrix that is block upper triangular in a :class:`ChainBlocks` order
    (one block: any matrix), with :class:`scipy.sparse.linalg.SuperLU`'s
    ``solve(b, trans=)``; built by :meth:`FactorPlan.factor`.

    Args:
        blocks: the order and block bounds.
        lus: the LU of each diagonal block (in that order).
        upper: per block, its rows' entries in later blocks' columns (None: none).
        lower_t: per block, the transpose of earlier blocks' rows in its columns.
    """

    def __init__(
        self,
        blocks: ChainBlocks,
        lus: list[spla.SuperLU],
        upper: list[sp.csr_matrix | None],
        lower_t: list[sp.csr_matrix | None],
    ) -> None:
        self._order = blocks.order
        self._spans = list(zip(blocks.bounds[:-1], blocks.bounds[1:], strict=True))
        self._lu = lus
        self._upper = upper
        self._lower_t = lower_t

    @property
    def nnz(self) -> int:
        """Entries of the blocks' L and U factors."""
        return sum(lu.L.nnz + lu.U.nnz for lu in self._lu)

    def solve(self, rhs: np.ndarray, trans: str = "N") -> np.ndarray:
        """``A⁻¹ rhs`` (``trans="T"``: ``A⁻ᵀ rhs``) for a 1-D ``rhs``."""
        if trans not in ("N", "T"):
            raise ValueError(f"trans must be 'N' or 'T', got {trans!r}")
        b = rhs[self._order]
        x = np.empty_like(b)
        if trans == "N":  # last block first: block i needs the solution of later ones
            for i in reversed(range(len(self._spans))):
                start, stop = self._spans[i]
                part, upper = b[start:stop], self._upper[i]
                if upper is not None:
                    part = part - upper @ x[stop:]
                x[start:stop] = self._lu[i].solve(part)
        else:  # Aᵀ is block lower triangular: first block first
            for i, (start, stop) in enumerate(self._spans):
                part, lower_t = b[start:stop], self._lower_t[i]
                if lower_t is not None:
                    part = part - lower_t @ x[:start]
                x[start:stop] = self._lu[i].solve(part, trans="T")
        out = np.empty_like(x)
        out[self._order] = x
        return out

"""Sparse LU in block triangular form, for ``J = I − γ P_π`` on task products.

A product's state chain is rarely strongly connected: the task's DFA moves forward
(q0 → q1 → …, into the accepting or the failure state) and never back, so every
transition leads to the same DFA layer or a later one. Ordered by strongly
connected components in topological order, J is block upper triangular; this
module factorises only the diagonal blocks (one SuperLU each) and solves by block
back-substitution, as KLU does for circuit matrices. The off-diagonal blocks are
used as they are, in sparse matrix–vector products, and cause no fill; a single LU
of the whole J fills them in (L_ii⁻¹ J_ij) and couples the layers' orderings.
Measured on grid products × the seed's task (3 large components, one per DFA
layer): factorisation 28 → 15 ms and 0.48 → 0.30·10^6 entries at 11 591 states,
236 → 83 ms and 3.3 → 1.7·10^6 entries at 50 111.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.sparse.csgraph import connected_components

__all__ = ["BlockTriangularLU", "ChainBlocks", "chain_blocks", "diagonal_lu"]

#: strongly connected components smaller than this are merged with their neighbours in
#: topological order into one diagonal block (a block per absorbing state would cost a
#: Python call per block in every solve)
MIN_BLOCK_STATES = 64
#: below this many states one LU of the whole matrix is faster: a solve then costs
#: more in Python calls per block than it saves in fill (measured crossover on grid
#: products: about 3 000 states; at 748 a factorisation takes 0.8 vs 1.4 ms)
MIN_STATES = 4_096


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

    @property
    def num_blocks(self) -> int:
        return len(self.bounds) - 1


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
    bounds = [0]
    size = 0  # states in the block being filled
    large = False  # it holds a large component
    for comp_size in sizes.tolist():
        big = comp_size >= min_block
        if size and (big or large):
            bounds.append(bounds[-1] + size)
            size, large = 0, False
        size += comp_size
        large = large or big
    bounds.append(n)
    if len(bounds) == 2:
        return None
    return ChainBlocks(order=order, bounds=tuple(bounds))


def diagonal_lu(matrix: sp.spmatrix) -> spla.SuperLU:
    """SuperLU of a strictly diagonally dominant M-matrix with diagonal pivots.

    Such a matrix needs no pivoting for stability, so the LU takes the diagonal
    pivots of a symmetric minimum-degree ordering of ``A + Aᵀ`` (measured on grid
    products of 748 to 50 111 states against SuperLU's default, partial pivoting
    and COLAMD: factorisations 20–30 % faster, triangular solves 35–50 % faster,
    28–46 % less fill).
    """
    return spla.splu(
        sp.csc_matrix(matrix),
        permc_spec="MMD_AT_PLUS_A",
        diag_pivot_thresh=0.0,
        options={"SymmetricMode": True},
    )


class BlockTriangularLU:
    """LU of a matrix that is block upper triangular in a :class:`ChainBlocks` order,
    with :class:`scipy.sparse.linalg.SuperLU`'s ``solve(b, trans=)``.

    Each diagonal block must be nonsingular; they are factorised by
    :func:`diagonal_lu`, so the matrix must suit it (a strictly diagonally dominant
    M-matrix such as ``I − γ P_π``).
    """

    def __init__(self, matrix: sp.spmatrix, blocks: ChainBlocks) -> None:
        order = blocks.order
        permuted = sp.csr_matrix(matrix)[order][:, order]
        transposed = permuted.T.tocsr()
        self._order = order
        self._spans = list(zip(blocks.bounds[:-1], blocks.bounds[1:], strict=True))
        self._lu: list[spla.SuperLU] = []
        self._upper: list[sp.csr_matrix | None] = []  # rows of a block, later columns
        self._lower_t: list[sp.csr_matrix | None] = []  # (earlier rows, its columns)ᵀ
        for start, stop in self._spans:
            rows = permuted[start:stop]
            self._lu.append(diagonal_lu(rows[:, start:stop]))
            upper = rows[:, stop:]
            self._upper.append(upper if upper.nnz else None)
            lower_t = transposed[start:stop, :start]
            self._lower_t.append(lower_t if lower_t.nnz else None)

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

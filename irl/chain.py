"""The chain a policy induces on a (product) MDP: ``P_π(x, x') = Σ_a π(a|x) P(x'|x, a)``.

One convention for every solver and score in ``irl``: absorbing states take no
action (docs/semantics.md, Semantics 5), so **the rows of P_π at absorbing states
are empty** — the chain stops there, and P_π is substochastic. What holds at an
absorbing state is each caller's boundary condition, not part of the chain: the
soft values are the terminal reward there (``J_π = I − γ P_π`` has identity rows,
:class:`irl.solvers.ChainSystem`), the reach probability of (3.8) is 1 on success
and 0 on failure (:mod:`irl.evaluation`, which puts the product's self-loops back
in its public ``policy_chain`` for callers that want a stochastic matrix).

Two forms of the same matrix:

* :func:`policy_chain` — a CSR matrix, by one sparse product of the policy's
  weights with the transitions; for a matrix used once (a score, a Richardson solve).
* :class:`ChainPattern` — the values of P_π on a sparsity pattern fixed once per
  MDP (every live transition, and the diagonal), gathered without a sparse
  product; for the factorisations of ``J_π`` that a training run repeats at
  many policies (:class:`irl.solvers.ChainSystem`). Both sum the actions'
  contributions to an entry in the same order, so their values agree exactly.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

__all__ = ["ChainPattern", "policy_chain", "stopped_policy"]


def stopped_policy(policy: np.ndarray, absorbing: np.ndarray) -> np.ndarray:
    """The weights of P_π: ``policy`` (N, A) with the rows of absorbing states zeroed
    (a new array; absorbing states take no action, whatever their row says)."""
    return np.where(np.asarray(absorbing, dtype=bool)[:, None], 0.0, policy)


def policy_chain(
    transitions: sp.csr_matrix, policy: np.ndarray, absorbing: np.ndarray
) -> sp.csr_matrix:
    """P_π as an (N, N) CSR matrix, empty rows at absorbing states (the module's convention).

    Args:
        transitions: (N*A, N) CSR; row ``x*A + a`` is P(· | x, a).
        policy: (N, A) action probabilities; rows of absorbing states are ignored.
        absorbing: (N,) bool.

    Returns:
        ``P_π`` with no stored zeros (scipy's sparse product drops them), so its
        pattern is the graph of the chain: an edge ``x → x'`` wherever it can move.
    """
    n, a = policy.shape
    weights = stopped_policy(policy, absorbing).reshape(-1)
    mix = sp.csr_matrix((weights, np.arange(n * a), np.arange(0, n * a + 1, a)), shape=(n, n * a))
    return (mix @ transitions).tocsr()


class ChainPattern:
    """P_π for every policy π of one MDP, as values on one fixed sparsity pattern.

    The pattern holds the pair ``(x, x')`` of every transition of a live
    (non-absorbing) state and the whole diagonal — the structure of ``J_π = I −
    γ P_π`` for every π — in canonical CSR order. :meth:`values` is then one
    gather and one ``bincount`` per policy; where each transition goes is worked
    out at its first call (a caller may need only the pattern).

    Args:
        transitions: (N*A, N) CSR; row ``x*A + a`` is P(· | x, a).
        absorbing: (N,) bool.
    """

    def __init__(self, transitions: sp.csr_matrix, absorbing: np.ndarray) -> None:
        mask = np.asarray(absorbing, dtype=bool)
        n = mask.size
        self._num_actions = transitions.shape[0] // n
        coo = transitions.tocoo()
        live = ~mask[coo.row // self._num_actions]
        self._entry = coo.row[live]  # row x*A + a of each live transition
        self._col = coo.col[live]
        self._probability = coo.data[live]  # its P(x'|x, a)
        state_row = np.concatenate([self._entry // self._num_actions, np.arange(n)])
        state_col = np.concatenate([self._col, np.arange(n)])
        pattern = sp.csr_matrix((np.ones(state_row.size), (state_row, state_col)), shape=(n, n))
        pattern.sum_duplicates()  # canonical (np.unique of the pairs is far slower at 10^6)
        #: (N, N) CSR: the pattern (its values are not used)
        self.pattern = pattern
        self._slot: np.ndarray | None = None  # each live transition's slot in the values
        self._diagonal: np.ndarray | None = None  # the slot of each (x, x)

    @property
    def diagonal(self) -> np.ndarray:
        """(N,) the position of each ``(x, x)`` in :meth:`values`."""
        return self._place()[1]

    def _place(self) -> tuple[np.ndarray, np.ndarray]:
        """Each live transition's slot in the values, and each ``(x, x)``'s."""
        if self._slot is None or self._diagonal is None:
            n = self.pattern.shape[0]
            rows = np.repeat(np.arange(n, dtype=np.int64), np.diff(self.pattern.indptr))
            keys = rows * n + self.pattern.indices  # sorted: the pattern is canonical
            state = (self._entry // self._num_actions).astype(np.int64)
            self._slot = np.searchsorted(keys, state * n + self._col)
            self._diagonal = np.searchsorted(keys, np.arange(n, dtype=np.int64) * (n + 1))
        return self._slot, self._diagonal

    def values(self, policy: np.ndarray) -> np.ndarray:
        """P_π's values on :attr:`pattern` (``pattern.nnz``,): 0 on absorbing rows and
        on diagonal entries without a self-transition."""
        slot, _ = self._place()
        weights = policy.reshape(-1)[self._entry] * self._probability
        return np.bincount(slot, weights=weights, minlength=self.pattern.nnz)

    def matrix(self, policy: np.ndarray) -> sp.csr_matrix:
        """P_π on the pattern as a CSR matrix (stored zeros included)."""
        p = self.pattern
        return sp.csr_matrix((self.values(policy), p.indices, p.indptr), shape=p.shape)

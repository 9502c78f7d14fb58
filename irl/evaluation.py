"""Exact task performance of a policy on the product (seed eqs. 3.8 and 3.9).

``y(x)`` is the probability that the chain a policy induces on the product
reaches a success state from ``x`` (docs/semantics.md, Semantics 6):

* ``y = 1`` on success states;
* ``y = 0`` on states from which no success state is reachable in that chain
  (found by a reverse breadth-first search from the success states over the
  edges ``x -> x'`` with ``sum_a pi(a|x) P(x'|x, a) > 0``) — failure states among them;
* on the remaining states ``U``, ``(I - P_UU) y_U = P_{U,succ} 1``, which is
  nonsingular because every state of ``U`` reaches success with positive
  probability, so ``P_UU`` is strictly substochastic on every closed class.
  It is solved directly with SuperLU (``scipy.sparse.linalg.splu``, minimum
  degree ordering on ``A^T + A``), one block per strongly connected component
  of the DFA, downstream components first.

``L_phi = sum_s rho(s) y(s, delta(q0, L(s)))``, i.e. ``product.initial @ y``.

Only numpy and scipy are used here.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import scipy.sparse as sp
import scipy.sparse.csgraph as csgraph
import scipy.sparse.linalg as spla

from automata.errors import MDPError

POLICY_TOL = 1e-6
"""Absolute tolerance on the row sums of a policy."""


def check_policy(product: Any, policy: Any) -> np.ndarray:
    """Validates a stochastic policy on a product and returns it as float64.

    Rows of absorbing states are not checked (they take no action).

    Args:
        product: a :class:`~automata.product_mdp.ProductMDP` (``num_states``,
            ``num_actions``, ``absorbing``, ``states``).
        policy: ``(N, A)`` action probabilities ``policy[x, a] = pi(a | x)``.

    Returns:
        The policy, shape ``(N, A)`` float64 (a copy when conversion was needed).

    Raises:
        MDPError: on a wrong shape, or a non-absorbing row with a negative or
            non-finite entry or not summing to 1 (naming the state ``x = (s, q)``).
    """
    pi = np.asarray(policy, dtype=np.float64)
    expected = (product.num_states, product.num_actions)
    if pi.shape != expected:
        raise MDPError(
            f"policy has shape {pi.shape}, expected (N, A) = {expected} for this product"
        )
    live = ~np.asarray(product.absorbing, dtype=bool)

    def where(x: int) -> str:
        s, q = product.states[x]
        return f"state x={x} (s={s}, q={q})"

    bad = np.flatnonzero(live & ~np.all(np.isfinite(pi) & (pi >= 0), axis=1))
    if bad.size:
        raise MDPError(
            f"policy row of {where(int(bad[0]))} has a negative or non-finite entry: {pi[bad[0]]}"
        )
    sums = pi.sum(axis=1)
    bad = np.flatnonzero(live & (np.abs(sums - 1.0) > POLICY_TOL))
    if bad.size:
        more = f" ({bad.size - 1} more rows too)" if bad.size > 1 else ""
        raise MDPError(
            f"policy row of {where(int(bad[0]))} sums to {sums[bad[0]]:.9g}, not 1{more}"
        )
    return pi


def policy_chain(product: Any, policy: np.ndarray) -> sp.csr_matrix:
    """The Markov chain ``P_pi[x, x'] = sum_a pi(a|x) P(x'|x, a)`` on the product.

    Rows of absorbing states are their self-loops (whatever the policy says).

    Args:
        product: the product.
        policy: a validated ``(N, A)`` policy.

    Returns:
        CSR matrix of shape ``(N, N)``.
    """
    N, A = product.num_states, product.num_actions
    weights = np.where(np.asarray(product.absorbing)[:, None], 1.0 / A, policy).ravel()
    mix = sp.csr_matrix((weights, np.arange(N * A), np.arange(0, N * A + 1, A)), shape=(N, N * A))
    chain = (mix @ product.transitions).tocsr()
    chain.eliminate_zeros()
    return chain


def can_reach(chain: sp.csr_matrix, targets: np.ndarray) -> np.ndarray:
    """States from which some target is reachable in the graph of ``chain`` (targets included).

    Args:
        chain: ``(N, N)`` sparse matrix; an edge ``x -> x'`` wherever it is positive.
        targets: ``(N,)`` bool mask.

    Returns:
        ``(N,)`` bool mask.
    """
    N = chain.shape[0]
    if not targets.any():
        return np.zeros(N, dtype=bool)
    # reverse graph plus a virtual source (index N) pointing at every target
    rev = chain.T.tocsr()
    tgt = np.flatnonzero(targets)
    source = sp.csr_matrix((np.ones(tgt.size), tgt, [0, tgt.size]), shape=(1, N))
    graph = sp.vstack([sp.hstack([rev, sp.csr_matrix((N, 1))]), sp.hstack([source, [[0.0]]])])
    order = csgraph.breadth_first_order(graph.tocsr(), N, directed=True, return_predecessors=False)
    mask = np.zeros(N + 1, dtype=bool)
    mask[order] = True
    return mask[:N]


def _solve_order(product: Any, idx: np.ndarray) -> list[np.ndarray]:
    """Splits the unknowns into blocks by DFA strongly connected component, downstream first.

    The chain only moves from DFA state q to states the DFA can reach from q,
    so solving the components that reach fewer others first lets each block's
    right-hand side use the blocks already solved. One block when the DFA is
    large or unknown.

    Returns:
        Position arrays into ``idx``, in solve order.
    """
    dfa = getattr(product, "dfa", None)
    Q = int(getattr(dfa, "num_states", 0) or 0)
    if dfa is None or Q <= 1 or Q > 512:
        return [np.arange(idx.size)]
    adj = np.eye(Q, dtype=np.int64)
    for q in range(Q):
        adj[q, list(dfa.targets(q))] = 1
    reach = adj > 0
    while True:  # transitive closure by squaring
        nxt = (reach.astype(np.int64) @ reach.astype(np.int64)) > 0
        if np.array_equal(nxt, reach):
            break
        reach = nxt
    _, comp = csgraph.connected_components(sp.csr_matrix(adj), directed=True, connection="strong")
    q = np.asarray(product.states)[idx, 1]
    blocks = []
    for c in sorted(set(comp[q].tolist()), key=lambda c: int(reach[comp == c][0].sum())):
        blocks.append(np.flatnonzero(comp[q] == c))
    return blocks


STATE_ELIMINATION_MAX = 3000
"""Largest block solved by state elimination when the sparse LU fails."""


def _solve_block(
    system: sp.csc_matrix, jump: sp.csr_matrix, rhs: np.ndarray, loss: np.ndarray
) -> np.ndarray:
    """``(I - jump) y = rhs`` by sparse LU; by state elimination when the LU fails.

    ``loss`` is each row's remaining mass (towards failure), ``1 - jump - rhs``
    computed without subtracting, which the elimination needs.

    A class of states the policy leaves only with tiny probability (a 2-cycle
    left with probability 1e-20, say) makes ``I - jump`` singular in floating
    point although the answer is well defined. The LU's answer is kept when it
    solves the system to 1e-9; otherwise :func:`_eliminate` gives it.
    """
    try:
        y = spla.splu(system, permc_spec="MMD_AT_PLUS_A").solve(rhs)
        if np.all(np.isfinite(y)) and np.max(np.abs(system @ y - rhs), initial=0.0) <= 1e-9:
            return y
    except RuntimeError:  # "Factor is exactly singular"
        pass
    if system.shape[0] > STATE_ELIMINATION_MAX:
        raise RuntimeError(
            f"the policy's chain is numerically singular on {system.shape[0]} states (it"
            " leaves a set of states only with negligible probability), too many for"
            f" state elimination (at most {STATE_ELIMINATION_MAX})"
        )
    return _eliminate(jump.toarray(), rhs, loss)


def _eliminate(jump: np.ndarray, rhs: np.ndarray, loss: np.ndarray) -> np.ndarray:
    """Reach probabilities by state elimination with sums of positives only.

    Grassmann–Taksar–Heyman style: states are eliminated last to first; the
    probability of leaving a state is the *sum* of its off-diagonal entries
    (never ``1 - P(x|x)``), so no step subtracts nearly equal numbers, and the
    answer is exact to rounding however rarely a set of states is left.

    Args:
        jump: ``(n, n)`` transitions among the unknown states, no self-loops.
        rhs: ``(n,)`` one-step expected y of leaving the block (success counts 1).
        loss: ``(n,)`` one-step expected ``1 - y`` of leaving the block; each row of
            ``jump`` plus ``rhs`` plus ``loss`` sums to 1.

    Returns:
        ``(n,)`` the solution ``y`` of ``(I - jump) y = rhs``.
    """
    n = rhs.size
    # columns 0..n-1: the block's states; n: a state worth 1; n+1: one worth 0
    P = np.zeros((n, n + 2))
    P[:, :n] = jump
    P[:, n] = rhs
    P[:, n + 1] = loss
    leave = np.zeros(n)
    for k in range(n - 1, -1, -1):
        row = P[k]
        leave[k] = row[:k].sum() + row[n:].sum()  # to states still there, not to itself
        if leave[k] <= 0.0:
            raise RuntimeError("state elimination met a state that cannot be left")
        share = P[:k, k] / leave[k]
        P[:k, :k] += np.outer(share, row[:k])
        P[:k, n:] += np.outer(share, row[n:])
        P[:k, k] = 0.0
    y = np.zeros(n)
    for k in range(n):
        y[k] = (P[k, :k] @ y[:k] + P[k, n]) / leave[k]
    return y


def task_performance(product: Any, policy: Any) -> tuple[np.ndarray, float]:
    """The probability ``y`` of finishing the task from each product state, and ``L_phi``.

    Implements seed eq. (3.8) exactly (graph search for the zeros, then a sparse
    direct solve) and eq. (3.9) with the initial-label convention of docs/semantics.md
    Semantics 1: ``L_phi = product.initial @ y``.

    Args:
        product: a :class:`~automata.product_mdp.ProductMDP`.
        policy: ``(N, A)`` action probabilities; rows of absorbing states are
            ignored. A memoryless policy over S can be lifted first with
            ``product.lift_policy(pi_s)``.

    Returns:
        ``(y, L_phi)``: ``y`` of shape ``(N,)`` in ``[0, 1]``, and the float ``L_phi``.

    Raises:
        MDPError: if the policy has the wrong shape or a bad row (see :func:`check_policy`).

    Example:
        On a product whose success state is reached from ``x0`` w.p. 1 under
        any policy, ``task_performance(prod, uniform)`` returns ``L_phi == 1.0``.
    """
    pi = check_policy(product, policy)
    success = np.asarray(product.success, dtype=bool)
    chain = policy_chain(product, pi)
    # edges out of absorbing states do not matter for reachability
    live = ~np.asarray(product.absorbing, dtype=bool)
    reach = can_reach(sp.diags(live.astype(np.float64)) @ chain, success)
    unknown = reach & ~success
    y = np.zeros(product.num_states)
    y[success] = 1.0
    if unknown.any():
        idx = np.flatnonzero(unknown)
        # Solve on the *jump chain*: each state's row is conditioned on leaving it
        # (self-loops removed, the rest divided by the probability of leaving),
        # which has the same probabilities of reaching success. Written as
        # 1 - P(x|x), a state left with probability 1e-20 has P(x|x) == 1.0 in
        # floating point and the system is singular; and rows scaled by a tiny
        # leaving probability ruin the LU's pivoting. Every state here can reach
        # success, so it leaves itself with positive probability.
        off = chain[idx].tocoo()
        keep = off.col != idx[off.row]
        leave = np.bincount(off.row[keep], weights=off.data[keep], minlength=idx.size)
        jump = sp.csr_matrix(
            (off.data[keep] / leave[off.row[keep]], (off.row[keep], off.col[keep])),
            shape=(idx.size, product.num_states),
        )
        P_uu = jump[:, idx].tocsr()  # transient part, indexed by positions in idx
        b = np.asarray(jump[:, np.flatnonzero(success)].sum(axis=1)).ravel()
        # the one-step mass to states known to fail (y = 0), kept apart for the
        # elimination fallback, which must not get it as 1 - (everything else)
        doomed = np.asarray(jump[:, np.flatnonzero(~unknown & ~success)].sum(axis=1)).ravel()
        y_u = np.zeros(idx.size)
        done = np.zeros(idx.size, dtype=bool)
        for block in _solve_order(product, idx):
            into_done = P_uu[block][:, done]
            rhs = b[block] + into_done @ y_u[done]
            loss = doomed[block] + into_done @ (1.0 - y_u[done])
            system = sp.identity(block.size, format="csc") - P_uu[block][:, block].tocsc()
            y_u[block] = _solve_block(system, P_uu[block][:, block], rhs, loss)
            done[block] = True
        y[idx] = np.clip(y_u, 0.0, 1.0)
    return y, float(np.asarray(product.initial) @ y)


__all__ = ["POLICY_TOL", "can_reach", "check_policy", "policy_chain", "task_performance"]

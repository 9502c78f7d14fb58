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
  It is solved on the *jump chain* (each row conditioned on leaving its state),
  block by block in the topological order of the chain's strongly connected
  classes, downstream first, by sparse LU — and every LU answer must pass an a
  posteriori proof that it is accurate to 1e-10 (:class:`_Block`). A class the
  chain leaves only with negligible probability (a policy that dawdles in a loop)
  makes ``I - P_UU`` singular to rounding; there the LU fails the proof, and
  state elimination, which never subtracts, gives the exact answer.

``L_phi = sum_s rho(s) y(s, delta(q0, L(s)))``, i.e. ``product.initial @ y``.

Only numpy and scipy are used here.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.sparse as sp
import scipy.sparse.csgraph as csgraph
import scipy.sparse.linalg as spla

from automata.errors import MDPError
from irl.block_lu import chain_blocks
from irl.chain import policy_chain as stopped_chain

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
    """The Markov chain ``P_pi[x, x'] = sum_a pi(a|x) P(x'|x, a)`` on the product, as a
    stochastic matrix: :func:`irl.chain.policy_chain` with each absorbing state's
    self-loop put back (a product's absorbing rows are self-loops, whatever the policy).

    Args:
        product: the product.
        policy: a validated ``(N, A)`` policy.

    Returns:
        CSR matrix of shape ``(N, N)``.
    """
    absorbing = np.asarray(product.absorbing, dtype=bool)
    loops = sp.diags(absorbing.astype(np.float64), format="csr")
    return (_chain(product, policy) + loops).tocsr()


def _chain(product: Any, policy: np.ndarray) -> sp.csr_matrix:
    """The stopped chain of :mod:`irl.chain` (empty rows at absorbing states): the
    scores below fix y on absorbing states themselves."""
    return stopped_chain(product.transitions, policy, np.asarray(product.absorbing, dtype=bool))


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


#: bound on the absolute error of a reach probability (and on the relative error of an
#: expected time) that an LU solution must be certified to before it is returned
CERTIFIED_TOL = 1e-10

REFINEMENT_STEPS = 4
"""Iterative refinements of an LU answer before a block falls back to elimination."""

STATE_ELIMINATION_MAX = 3000
"""Largest strongly connected class solved by state elimination when the LU's answer
cannot be certified."""


@dataclass
class _Transient:
    """The jump chain among the unknown states and where it leaves them.

    Attributes:
        states: ``(n,)`` the unknown states' indices in the product.
        jump: ``(n, n)`` CSR, transitions among the unknown states conditioned on
            leaving the current one (no self-loops): ``jump[k, j] = P(j|k) / (1 - P(k|k))``.
        exit: ``(n,)`` each row's jump mass out of the unknown states, computed as a sum
            of positive entries (never ``1 - sum(jump[k])``), so ``jump 1 + exit = 1``
            holds to rounding *relative to each term* however small the exit is.
        leave: ``(n,)`` the probability ``1 - P(k|k)`` of leaving each state in one step
            (also a sum of positives).
        blocks: the factorised blocks :func:`_solve_transient` met, by their states: a
            second right-hand side on the same chain (the expected steps after L_φ)
            factorises nothing again.
    """

    states: np.ndarray
    jump: sp.csr_matrix
    exit: np.ndarray
    leave: np.ndarray
    blocks: dict[bytes, _Block] = field(default_factory=dict, repr=False)


def _apply_stably(
    jump: sp.coo_matrix, exit: np.ndarray, v: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """``(I - jump) v`` written as ``exit ∘ v + Σ_j jump[k, j] (v_k - v_j)``, and the sum of
    its terms' magnitudes (for a rounding margin).

    Because ``jump 1 + exit = 1``, this equals ``(I - jump) v`` exactly, but each term is
    a product of positive data with a difference of nearby values: it keeps its relative
    accuracy where the textbook form ``v_k - (jump v)_k`` cancels to rounding noise.
    """
    n = exit.size
    diff = jump.data * (v[jump.row] - v[jump.col])
    value = exit * v + np.bincount(jump.row, weights=diff, minlength=n)
    size = np.abs(exit * v) + np.bincount(jump.row, weights=np.abs(diff), minlength=n)
    return value, size


class _Block:
    """``(I - jump) x = b`` on one block of unknown states (``jump 1 + exit = 1``),
    factorised once by sparse LU, with what proves an answer right.

    ``A = I - jump`` is a nonsingular M-matrix (every unknown state leaves the unknown
    states with positive probability), so ``A⁻¹ ≥ 0``. With the residual ``r = b - A x``
    and any ``v ≥ 0`` with ``A v ≥ σ 1`` (σ > 0), ``|A⁻¹ r| ≤ ‖r‖∞ A⁻¹ 1 ≤ ‖r‖∞ v / σ``.
    ``v`` is the LU's own solution of ``A v = 1`` (the expected time to leave), and
    both ``A x`` and ``A v`` are evaluated by :func:`_apply_stably` from the exit
    masses, not from the matrix the LU saw: so on a block the chain leaves with
    probability 1e-12, where ``I - jump`` is singular to rounding and the LU's answer
    may be anything with a residual below 1e-12, :meth:`certified` refuses it, while a
    well-conditioned block passes with a bound near 1e-14. ``v`` and σ belong to the
    block, not to ``b``: they are computed once.

    Attributes:
        classes: the block's strongly connected classes, once a solve needed them.
        elimination: the block's state elimination, once a solve needed it.
    """

    def __init__(self, jump: sp.csr_matrix, exit: np.ndarray) -> None:
        self.jump, self.exit = jump, exit
        self.classes: list[np.ndarray] | None = None
        self.elimination: _Elimination | None = None
        self._coo = jump.tocoo()
        self._slack = (np.max(np.diff(jump.indptr), initial=0) + 4) * np.finfo(np.float64).eps
        self._bound = np.inf  # max(v) / σ; inf where no v proves anything
        try:
            system = sp.csc_matrix(sp.identity(exit.size, format="csc") - jump)
            self.lu: spla.SuperLU | None = spla.splu(system, permc_spec="MMD_AT_PLUS_A")
        except RuntimeError:  # "Factor is exactly singular"
            self.lu = None
            return
        ones = np.ones(exit.size)
        v = self.lu.solve(ones)
        for step in range(REFINEMENT_STEPS + 1):
            if not np.all(np.isfinite(v)):
                return
            value, size = _apply_stably(self._coo, exit, v)
            sigma = float(np.min(value - self._slack * size, initial=1.0))
            if sigma > 0.0 and not np.any(v < 0):
                self._bound = float(np.max(v, initial=0.0)) / sigma
                return
            if step < REFINEMENT_STEPS:
                v = v + self.lu.solve(ones - value)

    def solve(self, b: np.ndarray) -> np.ndarray | None:
        """The LU's answer for ``b`` when :meth:`certified` proves it, else None.

        The answer is refined (``x ← x + LU⁻¹ (b − A x)``, ``A x`` evaluated stably)
        up to :data:`REFINEMENT_STEPS` times: where the chain leaves the block with
        probability 1e-12 the LU's factors are accurate to about 1e-4 only, and each
        refinement gains that much again; where it leaves with probability 1e-17 no
        refinement converges and the caller eliminates.
        """
        if self.lu is None or not np.isfinite(self._bound):
            return None
        x = self.lu.solve(b)
        for step in range(REFINEMENT_STEPS + 1):
            if self.certified(b, x):
                return x
            if step < REFINEMENT_STEPS:
                value, _ = _apply_stably(self._coo, self.exit, x)
                x = x + self.lu.solve(b - value)
        return None

    def certified(self, b: np.ndarray, x: np.ndarray) -> bool:
        """Whether ``x`` provably solves ``(I - jump) x = b`` to :data:`CERTIFIED_TOL`."""
        if not np.isfinite(self._bound) or not np.all(np.isfinite(x)):
            return False
        value, size = _apply_stably(self._coo, self.exit, x)
        residual = np.max(np.abs(b - value) + self._slack * (size + np.abs(b)), initial=0.0)
        scale = max(1.0, float(np.max(np.abs(x), initial=0.0)))
        return residual * self._bound <= CERTIFIED_TOL * scale


def _downstream_first(jump: sp.csr_matrix, min_block: int | None = None) -> list[np.ndarray]:
    """The blocks of :func:`irl.block_lu.chain_blocks` (strongly connected classes in
    topological order, classes under ``min_block`` states merged), downstream first: a
    block only leads to blocks listed before it. All the states are one block where
    ``chain_blocks`` finds no split."""
    blocks = chain_blocks(jump, min_block=min_block, min_states=0)
    if blocks is None:
        return [np.arange(jump.shape[0])]
    bounds = blocks.bounds
    return [blocks.order[bounds[i] : bounds[i + 1]] for i in range(len(bounds) - 2, -1, -1)]


def _solve_transient(chain: _Transient, rhs: np.ndarray) -> np.ndarray:
    """``x = (I - jump)⁻¹ rhs`` for a nonnegative ``rhs``, exactly to rounding.

    The unknown states are split into the blocks of :func:`irl.block_lu.chain_blocks`
    (strongly connected classes in topological order, small ones merged) and solved
    downstream first, each by sparse LU whose answer :class:`_Block` must prove
    accurate. A block that fails the proof is split into its strongly connected
    classes; a class that fails it too (the chain lingers in it and leaves it only
    with negligible probability) is solved by state elimination (:class:`_Elimination`),
    which is exact to rounding whatever the exit probabilities are. Factorisations
    are kept in ``chain.blocks`` for the next right-hand side.
    """
    n = rhs.size
    x = np.zeros(n)
    done = np.zeros(n, dtype=bool)

    def solve(states: np.ndarray, *, split: bool) -> None:
        rows = chain.jump[states]
        b = rhs[states] + rows @ np.where(done, x, 0.0)
        key = states.tobytes()
        block = chain.blocks.get(key)
        if block is None:  # downstream first: the same states are solved before each time
            exit_mass = chain.exit[states] + rows @ done.astype(np.float64)
            block = chain.blocks[key] = _Block(rows[:, states].tocsr(), exit_mass)
        answer = block.solve(b)
        if answer is not None:
            x[states] = answer
        elif split:
            if block.classes is None:  # each class alone; runs of single states are
                # triangular (the LU solves them by substitution), so they stay together
                block.classes = _downstream_first(block.jump, min_block=2)
            for group in block.classes:
                solve(states[group], split=False)
            return
        else:
            if block.elimination is None:
                if states.size > STATE_ELIMINATION_MAX:
                    raise RuntimeError(
                        f"the policy's chain lingers in a class of {states.size} states that"
                        " it leaves only with negligible probability, too many for state"
                        f" elimination (at most {STATE_ELIMINATION_MAX})"
                    )
                block.elimination = _Elimination(block.jump.toarray(), block.exit)
            x[states] = block.elimination.solve(b)
        done[states] = True

    for states in _downstream_first(chain.jump):
        solve(states, split=True)
    return x


class _Elimination:
    """``(I - jump) x = rhs`` by state elimination with sums of positives only.

    Grassmann–Taksar–Heyman style: states are eliminated last to first; the
    probability of leaving a state is the *sum* of its off-diagonal entries and its
    exit mass (never ``1 - P(x|x)``), so no step subtracts nearly equal numbers, and
    the answer is exact to rounding however rarely a set of states is left. The
    elimination is done once (it does not depend on the right-hand side); each
    :meth:`solve` then costs one pass down and one back.

    States go in reverse Cuthill–McKee order (any order is stable here; this one keeps
    the fill inside a narrow envelope), and only that envelope is touched: ``first[k]``
    is at most the lowest position of a nonzero in row k or column k left of the
    diagonal, so pivot k updates the dense window [first[k], k)² and nothing else.

    Args:
        jump: ``(n, n)`` transitions among the block's states, no self-loops.
        exit: ``(n,)`` each row's probability of leaving the block; ``jump 1 + exit = 1``.
    """

    def __init__(self, jump: np.ndarray, exit: np.ndarray) -> None:
        n = exit.size
        order = csgraph.reverse_cuthill_mckee(sp.csr_matrix(jump), symmetric_mode=False)
        # columns 0..n-1: the block's states, n: leaving the block. After pivot k, row k
        # left of k and column k above k are final: the two triangular factors
        P = np.zeros((n, n + 1))
        P[:, :n] = jump[np.ix_(order, order)]
        P[:, n] = exit[order]
        first = _envelope_start(P[:, :n])
        leave = np.zeros(n)
        for k in range(n - 1, -1, -1):
            lo = int(first[k])
            row = P[k]
            leave[k] = row[lo:k].sum() + row[n]  # to states still there or out, not itself
            if leave[k] <= 0.0:  # it can (it reaches success), with less than 1e-308
                raise RuntimeError(
                    "state elimination met a state the policy leaves with a probability"
                    " below the floating-point range (it lingers there for more than"
                    " 1e308 steps); its L_φ is not computable in float64"
                )
            if lo < k:
                share = P[lo:k, k] / leave[k]  # the states that move into k
                P[lo:k, lo:k] += np.outer(share, row[lo:k])
                P[lo:k, n] += share * row[n]
                np.minimum(first[lo:k], lo, out=first[lo:k])  # the fill stays inside
        self._order, self._P, self._first, self._leave = order, P, first, leave

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        """``x`` for a nonnegative ``rhs`` (for reach probabilities, the one-step expected
        value of leaving the block)."""
        P, first, leave = self._P, self._first, self._leave
        n = leave.size
        b = np.asarray(rhs, dtype=np.float64)[self._order].copy()
        for k in range(n - 1, 0, -1):  # what moving into k carries to the states before it
            lo = int(first[k])
            if lo < k:  # the same products as the elimination's, in the same order
                b[lo:k] += (P[lo:k, k] / leave[k]) * b[k]
        x = np.zeros(n)
        for k in range(n):
            lo = int(first[k])
            x[k] = (P[k, lo:k] @ x[lo:k] + b[k]) / leave[k]
        out = np.empty(n)
        out[self._order] = x
        return out


def _envelope_start(square: np.ndarray) -> np.ndarray:
    """``first[k]``: the lowest position of a nonzero in row k or column k of ``square``
    left of the diagonal (``k`` where there is none)."""
    n = square.shape[0]
    lower = np.tril(square != 0.0, k=-1)
    upper = lower | np.triu(square != 0.0, k=1).T  # column k's entries above the diagonal
    has = upper.any(axis=1)
    return np.where(has, upper.argmax(axis=1), np.arange(n))


def _transient_chain(chain: sp.csr_matrix, unknown: np.ndarray) -> _Transient:
    """The jump chain among ``unknown`` states (positions in ``np.flatnonzero(unknown)``).

    Each row is conditioned on leaving its state (self-loops removed, the rest divided
    by the probability of leaving), which keeps the probabilities of where the chain
    ends. Written as ``1 - P(x|x)``, a state left with probability 1e-20 would have
    ``P(x|x) == 1.0`` in floating point; every unknown state can reach success, so
    it leaves itself with positive probability.
    """
    idx = np.flatnonzero(unknown)
    position = np.full(unknown.size, -1)
    position[idx] = np.arange(idx.size)
    off = chain[idx].tocoo()
    keep = off.col != idx[off.row]
    row, col, data = off.row[keep], off.col[keep], off.data[keep]
    leave = np.bincount(row, weights=data, minlength=idx.size)
    inside = unknown[col]
    jump = sp.csr_matrix(
        (data[inside] / leave[row[inside]], (row[inside], position[col[inside]])),
        shape=(idx.size, idx.size),
    )
    exit = np.bincount(row[~inside], weights=data[~inside], minlength=idx.size) / leave
    return _Transient(states=idx, jump=jump, exit=exit, leave=leave)


def _reach(product: Any, pi: np.ndarray) -> tuple[np.ndarray, sp.csr_matrix, _Transient | None]:
    """``y`` of (3.8), the policy's chain, and its jump chain among the unknown states
    (neither success nor known to fail; None when there are none), whose factorised
    blocks the expected steps reuse."""
    success = np.asarray(product.success, dtype=bool)
    chain = _chain(product, pi)  # no edges out of absorbing states: they do not matter here
    reach = can_reach(chain, success)
    unknown = reach & ~success
    y = success.astype(np.float64)
    if not unknown.any():
        return y, chain, None
    transient = _transient_chain(chain, unknown)
    into_success = chain[unknown][:, success]
    b = np.asarray(into_success.sum(axis=1)).ravel() / transient.leave
    y[unknown] = np.clip(_solve_transient(transient, b), 0.0, 1.0)
    return y, chain, transient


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
    y, _, _ = _reach(product, check_policy(product, policy))
    return y, float(np.asarray(product.initial) @ y)


def expected_steps_to_success(product: Any, policy: Any) -> float:
    """The expected number of steps to reach success, given that the task is finished.

    ``E_ρ[T | success]`` for ``T`` the step at which the chain enters a success state:
    with ``m(x) = E_x[T · 1{success}]``, ``m = 0`` on success states and on states that
    cannot succeed, and on the others ``m(x) = y(x) / (1 - P(x|x)) + Σ_{x'≠x} J(x, x') m(x')``
    (``J`` the jump chain, ``y`` of (3.8)): a visit to ``x`` lasts ``1 / (1 - P(x|x))``
    steps on average, counted on the runs that succeed. Solved like ``y``, exactly.
    A policy that dawdles (a loop left with probability 1e-9 per step) finishes with
    L_φ = 1 but takes about 10^9 steps: this is the measure that shows it.

    Args:
        product: a :class:`~automata.product_mdp.ProductMDP`.
        policy: ``(N, A)`` action probabilities (see :func:`task_performance`).

    Returns:
        ``Σ_s ρ m / Σ_s ρ y`` at the initial product states; ``inf`` when L_φ = 0.
    """
    y, _, transient = _reach(product, check_policy(product, policy))
    return _expected_steps(product, y, transient)


def _expected_steps(product: Any, y: np.ndarray, transient: _Transient | None) -> float:
    """:func:`expected_steps_to_success` from what :func:`_reach` found."""
    initial = np.asarray(product.initial)
    l_phi = float(initial @ y)
    if l_phi <= 0.0:
        return float("inf")
    m = np.zeros(product.num_states)
    if transient is not None:
        unknown = transient.states
        m[unknown] = _solve_transient(transient, y[unknown] / transient.leave)
    return float(initial @ m) / l_phi


def success_within(product: Any, policy: Any, steps: int) -> float:
    """``Σ_s ρ(s) · P(success within `steps` steps from (s, q))``: L_φ with a time limit.

    L_φ (3.8) counts success after any number of steps, so a policy that dawdles in a
    loop it leaves with probability 1e-9 per step still scores 1; this does not. The
    k-th iterate of ``y ← P_π y`` from ``y = 1[success]`` (absorbing states keep their
    value) is the probability of success within k steps.

    Args:
        product: a :class:`~automata.product_mdp.ProductMDP`.
        policy: ``(N, A)`` action probabilities (see :func:`task_performance`).
        steps: the horizon, ``>= 0``; 0 counts only start states that are successes.

    Raises:
        MDPError: on a bad policy; ValueError on a negative or non-integer horizon.
    """
    _check_steps("steps", steps)
    return _within(product, _chain(product, check_policy(product, policy)), steps)


def _check_steps(name: str, value: Any) -> None:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 0:
        raise ValueError(f"{name} must be a nonnegative integer, not {value!r}")


def _within(product: Any, chain: sp.csr_matrix, steps: int) -> float:
    """:func:`success_within` on the policy's stopped chain (:func:`_chain`)."""
    y = np.asarray(product.success, dtype=np.float64)
    absorbing = np.asarray(product.absorbing, dtype=bool)
    for _ in range(int(steps)):
        y = np.where(absorbing, y, chain @ y)  # absorbing states keep their value
    return float(np.asarray(product.initial) @ y)


def greedy_policy(policy: Any, *, tie_tol: float = 1e-12) -> np.ndarray:
    """The deterministic policy that takes each row's most probable action.

    Actions within ``tie_tol`` (relative) of the row's maximum share the row equally,
    so the result does not depend on the order of the actions. Scoring a learned
    policy this way (L_φ of ``greedy_policy(π)``) sees whether the reward *orders*
    the actions right, which a soft policy with full support hides when the task has
    no failure state (any such policy then scores L_φ = 1).

    Args:
        policy: ``(N, A)`` action probabilities (or any scores: only the order counts).

    Returns:
        ``(N, A)`` float64 rows summing to 1.
    """
    pi = np.asarray(policy, dtype=np.float64)
    top = pi.max(axis=1, keepdims=True)
    best = pi >= top - tie_tol * np.abs(top)
    return best / best.sum(axis=1, keepdims=True)


@dataclass(frozen=True)
class PolicyScores:
    """How well a policy does the task on one product (each a float).

    Attributes:
        l_phi: L_φ (3.9), the probability of finishing the task eventually.
        within_horizon: the probability of finishing within ``horizon`` steps.
        greedy_l_phi: L_φ of :func:`greedy_policy` of the policy.
        expected_steps: expected steps to success given success (inf when L_φ = 0).
        horizon: the horizon ``within_horizon`` used.
    """

    l_phi: float
    within_horizon: float
    greedy_l_phi: float
    expected_steps: float
    horizon: int

    def to_json(self) -> dict[str, float | int | None]:
        """The scores as JSON values (an infinite expected time as None)."""
        steps = self.expected_steps
        return {
            "l_phi": self.l_phi,
            "within_horizon": self.within_horizon,
            "greedy_l_phi": self.greedy_l_phi,
            "expected_steps": steps if np.isfinite(steps) else None,
            "horizon": self.horizon,
        }


def score_policy(product: Any, policy: Any, horizon: int) -> PolicyScores:
    """All of :class:`PolicyScores` for one policy on one product.

    Where a task has no failure state, L_φ alone cannot tell a policy that finishes
    from one that dawdles; the horizon, greedy and expected-time scores can.
    """
    _check_steps("horizon", horizon)
    pi = check_policy(product, policy)
    y, chain, transient = _reach(product, pi)
    return PolicyScores(
        l_phi=float(np.asarray(product.initial) @ y),
        within_horizon=_within(product, chain, horizon),
        greedy_l_phi=task_performance(product, greedy_policy(pi))[1],
        expected_steps=_expected_steps(product, y, transient),
        horizon=int(horizon),
    )


__all__ = [
    "POLICY_TOL",
    "PolicyScores",
    "can_reach",
    "check_policy",
    "expected_steps_to_success",
    "greedy_policy",
    "policy_chain",
    "score_policy",
    "success_within",
    "task_performance",
]

"""The one policy-chain builder (irl.chain): P_π with empty rows at absorbing states,
as a matrix and as values on a fixed pattern, and every user of it on that convention."""

from __future__ import annotations

import numpy as np
import pytest

from irl.chain import ChainPattern, policy_chain, stopped_policy

from ._tiny import chain, random_product


def _dense_chain(prod, policy: np.ndarray) -> np.ndarray:
    """Σ_a π(a|x) P(x'|x, a) by a dense einsum, rows of absorbing states zero."""
    p = prod.transitions.toarray().reshape(prod.num_states, prod.num_actions, -1)
    out = np.einsum("xa,xay->xy", policy, p)
    out[prod.absorbing] = 0.0
    return out


def test_policy_chain_by_hand_on_a_slippery_chain():
    prod = chain(3, slip=0.1)  # states 0, 1, 2 (success, absorbing), 3 (failure, absorbing)
    pi = np.array([[0.5, 0.5], [0.0, 1.0], [0.3, 0.7], [1.0, 0.0]])
    expected = np.zeros((4, 4))
    # state 0: left falls into 3 (0.9) or slips right to 1 (0.1); right reaches 1 (0.9)
    # or slips left into 3 (0.1): each half the time
    expected[0, 3] = 0.5 * 0.9 + 0.5 * 0.1
    expected[0, 1] = 0.5 * 0.1 + 0.5 * 0.9
    # state 1 always goes right: to 2 w.p. 0.9, slips back to 0 w.p. 0.1
    expected[1, 2], expected[1, 0] = 0.9, 0.1
    # states 2 and 3 are absorbing: no action, empty rows whatever the policy says
    np.testing.assert_allclose(
        policy_chain(prod.transitions, pi, prod.absorbing).toarray(), expected
    )


@pytest.mark.parametrize("kind", ["soft", "deterministic"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_pattern_values_equal_the_sparse_product_exactly(kind, seed):
    prod = random_product(30, 4, seed=seed)
    rng = np.random.default_rng(seed)
    if kind == "soft":
        pi = rng.dirichlet(np.ones(4), size=prod.num_states)
    else:  # zeros in the policy: the sparse product drops them, the pattern keeps them
        pi = np.eye(4)[rng.integers(0, 4, prod.num_states)]
    matrix = policy_chain(prod.transitions, pi, prod.absorbing)
    pattern = ChainPattern(prod.transitions, prod.absorbing)
    on_pattern = pattern.matrix(pi)
    # the same sums in the same order: equal to the last bit, not only close
    np.testing.assert_array_equal(on_pattern.toarray(), matrix.toarray())
    np.testing.assert_allclose(matrix.toarray(), _dense_chain(prod, pi), rtol=1e-15, atol=0)
    assert (matrix.data != 0).all()  # no stored zeros: the pattern is the chain's graph
    # the pattern holds the whole diagonal, where J = I − γP_π has its pivots
    n = prod.num_states
    assert np.array_equal(pattern.pattern.indices[pattern.diagonal], np.arange(n))
    rows = np.repeat(np.arange(n), np.diff(pattern.pattern.indptr))
    assert np.array_equal(rows[pattern.diagonal], np.arange(n))


def test_stopped_policy_zeroes_only_the_absorbing_rows():
    prod = chain(4)
    pi = np.full((prod.num_states, 2), 0.5)
    stopped = stopped_policy(pi, prod.absorbing)
    assert (stopped[prod.absorbing] == 0).all() and (stopped[~prod.absorbing] == 0.5).all()
    assert (pi == 0.5).all()  # a new array


def test_the_solvers_and_the_scores_use_the_same_chain():
    """J_π of the LU, the public stochastic chain of irl.evaluation, all from P_π."""
    import irl.evaluation
    from irl.solvers import ChainSystem, product_to_torch

    prod = random_product(20, 3, seed=4)
    pi = np.random.default_rng(4).dirichlet(np.ones(3), size=prod.num_states)
    p_pi = policy_chain(prod.transitions, pi, prod.absorbing).toarray()
    system = ChainSystem(product_to_torch(prod), 0.9)
    j = system._chain.matrix(pi).toarray()  # P_π on J's pattern
    np.testing.assert_array_equal(j, p_pi)
    data = system.matrix_data(pi)
    pattern = system._chain.pattern
    j_pi = np.zeros_like(p_pi)
    rows = np.repeat(np.arange(prod.num_states), np.diff(pattern.indptr))
    j_pi[rows, pattern.indices] = data
    np.testing.assert_allclose(j_pi, np.eye(prod.num_states) - 0.9 * p_pi, rtol=0, atol=1e-15)
    # the stochastic matrix of the scores: the same rows, plus each absorbing self-loop
    stochastic = irl.evaluation.policy_chain(prod, pi).toarray()
    np.testing.assert_array_equal(stochastic, p_pi + np.diag(prod.absorbing.astype(float)))

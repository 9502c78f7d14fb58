"""Soft and hard value iteration against closed forms on hand-solved MDPs."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
import torch

from irl.solvers import hard_value_iteration, soft_value_iteration

from ._tiny import chain, random_product


class Arrays:
    """A bare MDP: only the fields the solvers read."""

    def __init__(self, p, num_actions, absorbing=None, gamma=0.9):
        self.transitions = sp.csr_matrix(np.asarray(p, float))
        self.num_actions = num_actions
        if absorbing is not None:
            self.absorbing = np.asarray(absorbing, bool)
        self.gamma = gamma


def test_single_state_two_self_loops_closed_form():
    # one state, both actions loop back: V = logsumexp(r) + γV  ⇒  V = lse(r) / (1 − γ)
    r = np.array([[1.0, -0.5]])
    gamma = 0.8
    q, v, pi = soft_value_iteration(Arrays([[1.0], [1.0]], 2), r, gamma, tol=1e-13)
    lse = np.log(np.exp(1.0) + np.exp(-0.5))
    assert v[0] == pytest.approx(lse / (1 - gamma), abs=1e-10)
    np.testing.assert_allclose(q[0], r[0] + gamma * lse / (1 - gamma), atol=1e-10)
    np.testing.assert_allclose(pi[0], np.exp(r[0]) / np.exp(r[0]).sum(), atol=1e-12)


def test_choice_between_two_absorbing_states_with_terminal_rewards():
    # x0: action 0 → x1 (absorbing, terminal 2), action 1 → x2 (absorbing, terminal −1)
    p = [[0, 1, 0], [0, 0, 1], [0, 1, 0], [0, 1, 0], [0, 0, 1], [0, 0, 1]]
    mdp = Arrays(p, 2, absorbing=[False, True, True])
    r = np.array([[0.3, 0.1], [5.0, 5.0], [5.0, 5.0]])  # rewards on absorbing rows are unused
    gamma = 0.5
    terminal = np.array([0.0, 2.0, -1.0])
    q, v, pi = soft_value_iteration(mdp, r, gamma, terminal=terminal, tol=1e-13)
    q0 = np.array([0.3 + gamma * 2.0, 0.1 + gamma * -1.0])
    np.testing.assert_allclose(q[0], q0, atol=1e-12)
    assert v[0] == pytest.approx(np.log(np.exp(q0).sum()), abs=1e-12)
    np.testing.assert_allclose(v[1:], [2.0, -1.0])
    np.testing.assert_allclose(pi[0], np.exp(q0 - v[0]), atol=1e-12)
    np.testing.assert_allclose(pi[1:], 0.5)  # absorbing: uniform by convention
    # hard: V(x0) = max, greedy picks action 0
    _qh, vh, pih = hard_value_iteration(mdp, r, gamma, terminal=terminal, tol=1e-13)
    assert vh[0] == pytest.approx(q0.max())
    np.testing.assert_allclose(pih[0], [1.0, 0.0])


def test_two_state_cycle_closed_form():
    # x0 --a0--> x0 (reward 1), x0 --a1--> x1 (reward 0); x1 --any--> x0 (reward 0.5 both)
    p = [[1, 0], [0, 1], [1, 0], [1, 0]]
    r = np.array([[1.0, 0.0], [0.5, 0.5]])
    gamma = 0.9
    _q, v, _ = soft_value_iteration(Arrays(p, 2), r, gamma, tol=1e-13)
    # closed form: V1 = log 2 + 0.5 + γ V0; V0 = log(e^{1 + γV0} + e^{γV1})
    v0, v1 = v
    assert v1 == pytest.approx(np.log(2) + 0.5 + gamma * v0, abs=1e-9)
    assert v0 == pytest.approx(np.logaddexp(1 + gamma * v0, gamma * v1), abs=1e-9)


def test_hard_ties_split_evenly():
    p = [[1.0], [1.0]]
    _, v, pi = hard_value_iteration(Arrays(p, 2), np.array([[1.0, 1.0]]), 0.5, tol=1e-13)
    np.testing.assert_allclose(pi, [[0.5, 0.5]])
    assert v[0] == pytest.approx(2.0)


def test_warm_start_from_the_fixed_point_stops_at_once_and_agrees():
    prod = random_product(10, 3, seed=2)
    rng = np.random.default_rng(0)
    r = rng.normal(size=(10, 3))
    q, v, pi = soft_value_iteration(prod, r, 0.95, tol=1e-12)
    q2, _v2, pi2 = soft_value_iteration(prod, r, 0.95, tol=1e-12, q_init=q)
    np.testing.assert_allclose(q2, q, atol=1e-10)
    np.testing.assert_allclose(pi2, pi, atol=1e-12)
    # the fixed point satisfies (3.4) exactly
    vv = np.where(prod.absorbing, 0.0, np.log(np.exp(q).sum(1)))
    resid = r + 0.95 * (prod.transitions @ vv).reshape(10, 3) - q
    assert np.abs(resid).max() < 1e-10
    np.testing.assert_allclose(v, vv, atol=1e-12)


def test_iteration_cap_warns():
    prod = chain(5)
    with pytest.warns(RuntimeWarning, match="did not converge in 3 iterations"):
        soft_value_iteration(prod, np.ones((6, 2)), 0.99, max_iter=3)


def test_gamma_none_uses_product_gamma_and_float32_works():
    prod = chain(5)
    r = np.zeros((6, 2))
    r[:, 1] = 1.0
    q_a, _, _ = soft_value_iteration(prod, r, None)
    q_b, _, _ = soft_value_iteration(prod, r, prod.gamma)
    np.testing.assert_allclose(q_a, q_b)
    q_c, _, _ = soft_value_iteration(prod, r, None, dtype=torch.float32, tol=1e-5)
    np.testing.assert_allclose(q_c, q_a, atol=1e-3)


@pytest.mark.parametrize(
    ("reward", "kwargs", "message"),
    [
        (np.ones((6, 3)), {}, r"reward has shape \(6, 3\), expected \(6, 2\)"),
        (np.ones((6, 2)), {"terminal": np.ones(5)}, r"terminal reward has shape \(5,\)"),
        (np.full((6, 2), np.nan), {}, "reward contains NaN"),
        (np.ones((6, 2)), {"gamma": 1.0}, r"gamma must be in \[0, 1\)"),
        (np.ones((6, 2)), {"q_init": np.ones((2, 6))}, r"q_init has shape \(2, 6\)"),
    ],
    ids=["reward-shape", "terminal-shape", "nan", "gamma", "q-init-shape"],
)
def test_bad_input_is_a_clear_error(reward, kwargs, message):
    kwargs = {"gamma": 0.9, **kwargs}
    gamma = kwargs.pop("gamma")
    with pytest.raises(ValueError, match=message):
        soft_value_iteration(chain(5), reward, gamma, **kwargs)


@pytest.mark.parametrize("gamma", [0.5, 0.95, 0.995])
def test_newton_and_value_iteration_reach_the_same_fixed_point(gamma):
    from irl.solvers import product_to_torch, soft_bellman

    prod = random_product(15, 3, seed=7)
    mdp = product_to_torch(prod)
    rng = np.random.default_rng(1)
    r = torch.from_numpy(rng.normal(size=(15, 3)))
    t = torch.from_numpy(rng.normal(size=15))
    vi = soft_bellman(mdp, r, gamma, terminal=t, tol=1e-10, method="vi")
    for method in ("newton", "inexact-newton"):
        newton = soft_bellman(mdp, r, gamma, terminal=t, tol=1e-10, method=method)
        assert vi.converged and newton.converged
        assert newton.iterations < 15 < vi.iterations  # superlinear vs linear convergence
        np.testing.assert_allclose(newton.q.numpy(), vi.q.numpy(), atol=1e-9 / (1 - gamma))
        np.testing.assert_allclose(newton.policy.numpy(), vi.policy.numpy(), atol=1e-8)


def test_float32_iterations_stop_at_their_precision_instead_of_stalling():
    from irl.adjoint import adjoint_solve, likelihood_residual
    from irl.solvers import product_to_torch, soft_bellman

    prod = random_product(15, 3, seed=2)
    rng = np.random.default_rng(3)
    r64 = torch.from_numpy(rng.normal(size=(15, 3)))
    ref = soft_bellman(product_to_torch(prod), r64, 0.95, tol=1e-12, method="vi")
    mdp32 = product_to_torch(prod, dtype=torch.float32)
    # 1e-12 is below float32 resolution: the solver must stop early, not run to max_iter
    res = soft_bellman(mdp32, r64.float(), 0.95, tol=1e-12, max_iter=5_000, method="vi")
    assert res.converged and res.iterations < 1_000
    # stopped at the floor f = 16 ulps·(1 + |R|∞/(1 − γ)): |Q − Q*| <= γ f / (1 − γ) < 5e-3
    np.testing.assert_allclose(res.q.numpy(), ref.q.numpy(), atol=5e-3)
    counts = torch.ones(15, 3)
    g = likelihood_residual(counts, res.policy, mdp32.absorbing)
    adj = adjoint_solve(mdp32, res.policy, g, 0.95, tol=1e-14, max_iter=5_000, method="iterative")
    assert adj.converged and adj.iterations < 1_000


def _dense_chain(prod, policy, gamma):
    """J = I − γ P_π built densely from the arrays (absorbing rows: identity)."""
    p = prod.transitions.toarray().reshape(prod.num_states, prod.num_actions, -1)
    chain = np.einsum("xa,xay->xy", policy * (~prod.absorbing)[:, None], p)
    return np.eye(prod.num_states) - gamma * chain


@pytest.mark.parametrize("trans", [False, True])
def test_chain_system_solves_at_a_new_policy_on_a_stale_lu(trans):
    from irl.solvers import ChainSystem, product_to_torch

    prod = random_product(15, 3, seed=4)
    mdp = product_to_torch(prod)
    rng = np.random.default_rng(0)
    old = rng.dirichlet(np.ones(3), size=15)
    new = 0.9 * old + 0.1 * rng.dirichlet(np.ones(3), size=15)  # a nearby policy
    system = ChainSystem(mdp, 0.9)
    system.factor(old)
    rhs = rng.normal(size=15)
    x, sweeps, residual = system.solve(new, rhs, trans=trans, rtol=1e-13)
    dense = _dense_chain(prod, new, 0.9)
    exact = np.linalg.solve(dense.T if trans else dense, rhs)
    np.testing.assert_allclose(x, exact, atol=1e-11)
    assert residual <= 1e-13
    assert sweeps > 1 and system.factorizations == 1  # refined on the old LU, not refactorised
    # from the exact answer as start, one residual check suffices
    x, sweeps, _ = system.solve(new, rhs, trans=trans, rtol=1e-13, x0=exact)
    assert sweeps == 1
    np.testing.assert_allclose(x, exact, atol=1e-12)


def test_chain_system_refactorises_when_refinement_would_be_slow():
    from irl.solvers import ChainSystem, product_to_torch

    prod = random_product(15, 3, seed=4)
    mdp = product_to_torch(prod)
    rng = np.random.default_rng(1)
    greedy = np.eye(3)[rng.integers(0, 3, size=15)]  # far from the uniform policy
    system = ChainSystem(mdp, 0.99)
    system.factor(np.full((15, 3), 1 / 3))
    rhs = rng.normal(size=15)
    x, _, residual = system.solve(greedy, rhs, rtol=1e-12)
    assert system.factorizations == 2 and residual <= 1e-12
    np.testing.assert_allclose(x, np.linalg.solve(_dense_chain(prod, greedy, 0.99), rhs), atol=1e-9)


def test_newton_warm_started_on_a_stale_lu_reaches_the_fixed_point_of_a_new_reward() -> None:
    # the training-step pattern: the cache keeps the LU of the last reward's policy
    from irl.solvers import product_to_torch, soft_bellman

    prod = random_product(15, 3, seed=7)
    mdp = product_to_torch(prod)
    rng = np.random.default_rng(2)
    r = torch.from_numpy(rng.normal(size=(15, 3)))
    cache: dict = {}
    first = soft_bellman(mdp, r, 0.95, tol=1e-11, method="newton", cache=cache)
    for scale in (0.01, 0.3, 30.0):  # a small, a large and a huge change of reward
        r2 = r + scale * torch.from_numpy(rng.normal(size=(15, 3)))
        warm = soft_bellman(mdp, r2, 0.95, tol=1e-11, method="newton", cache=cache, q_init=first.q)
        ref = soft_bellman(mdp, r2, 0.95, tol=1e-12, method="vi")
        assert warm.converged
        np.testing.assert_allclose(warm.q.numpy(), ref.q.numpy(), atol=1e-9)

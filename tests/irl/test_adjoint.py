"""The adjoint gradient of L_D (3.6)–(3.7) against finite differences and unrolled autograd."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from irl.adjoint import adjoint_solve, likelihood_residual, unrolled_log_likelihood
from irl.models import FeatureLayout, reward_inputs
from irl.solvers import product_to_torch, soft_bellman
from irl.todirl import TODIRL

from ._tiny import random_product


@pytest.fixture(scope="module")
def problem():
    prod = random_product(12, 3, seed=3)  # 12 states, 2 absorbing, 4 DFA states
    rng = np.random.default_rng(1)
    counts = rng.integers(0, 6, size=(12, 3)).astype(float)
    counts[prod.absorbing] = 0
    return prod, counts


def _engine(method: str, model_dtype: str = "float64") -> TODIRL:
    return TODIRL(
        "seed",  # a network with hidden layers: the checks pick 12 of its weights
        gamma=0.9,
        seed=0,
        hidden=(8, 8),
        vi_tol=1e-13,
        adjoint_tol=1e-14,
        adjoint_method=method,
        model_dtype=model_dtype,
        progress=False,
    )


@pytest.mark.parametrize("method", ["iterative", "state", "direct"])
def test_adjoint_gradient_equals_central_finite_differences(problem, method):
    prod, counts = problem
    engine = _engine(method)
    value, grad = engine.log_likelihood_and_gradient(prod, counts)
    params = list(engine.model.parameters())
    flat = torch.cat([p.detach().reshape(-1) for p in params])
    rng = np.random.default_rng(0)
    picks = rng.choice(flat.numel(), size=12, replace=False)
    h = 1e-5
    fd = np.empty(len(picks))
    for j, i in enumerate(picks):
        values = []
        for sign in (1.0, -1.0):
            shifted = flat.clone()
            shifted[i] += sign * h
            torch.nn.utils.vector_to_parameters(shifted, params)
            values.append(engine.log_likelihood_and_gradient(prod, counts)[0])
        fd[j] = (values[0] - values[1]) / (2 * h)
    torch.nn.utils.vector_to_parameters(flat, params)
    assert np.linalg.norm(grad[picks] - fd) <= 1e-6 * np.linalg.norm(fd)
    # the gradient is not trivially zero, and the terminal-reward path matters
    assert np.linalg.norm(fd) > 1e-2
    assert value < 0


def test_a_float32_network_gives_the_float64_gradient_to_float32_precision(problem):
    # the default: the network in float32, soft VI and the adjoint in float64
    prod, counts = problem
    value64, grad64 = _engine("direct").log_likelihood_and_gradient(prod, counts)
    value32, grad32 = _engine("direct", "float32").log_likelihood_and_gradient(prod, counts)
    assert grad32.dtype == np.float32
    assert value32 == pytest.approx(value64, rel=1e-6)
    assert np.linalg.norm(grad32 - grad64) <= 1e-5 * np.linalg.norm(grad64)
    assert np.linalg.norm(grad32 - grad64) > 0  # it really ran in float32


def test_adjoint_gradient_equals_autograd_through_unrolled_value_iteration(problem):
    prod, counts = problem
    engine = _engine("iterative")
    _, grad = engine.log_likelihood_and_gradient(prod, counts)
    model = engine.model
    layout = FeatureLayout.of(prod)
    x_act, x_state = reward_inputs(prod, layout)
    mdp = product_to_torch(prod)
    model.zero_grad()
    r = model(x_act).reshape(12, 3)
    terminal = torch.where(mdp.absorbing, model(x_state), torch.zeros(12, dtype=torch.float64))
    value, iterations = unrolled_log_likelihood(
        mdp, r, torch.from_numpy(counts), 0.9, terminal=terminal, tol=1e-13
    )
    value.backward()
    reference = torch.cat([p.grad.reshape(-1) for p in model.parameters()]).numpy()
    assert iterations > 50  # it really unrolled a converged iteration
    np.testing.assert_allclose(grad, reference, rtol=1e-8, atol=1e-10)


def test_adjoint_solves_the_linear_system_exactly(problem):
    # build (I − γM)ᵀ densely on the tiny product and compare λ
    prod, counts = problem
    mdp = product_to_torch(prod)
    rng = np.random.default_rng(5)
    r = torch.from_numpy(rng.normal(size=(12, 3)))
    vi = soft_bellman(mdp, r, 0.8, tol=1e-13)
    g = likelihood_residual(torch.from_numpy(counts), vi.policy, mdp.absorbing)
    p = prod.transitions.toarray()  # (N*A, N)
    pi = vi.policy.numpy() * (~prod.absorbing)[:, None]
    m = p[:, :, None] * pi[None, :, :]  # M[(x,a), x', a'] = P(x'|x,a) π(a'|x')
    m = m.reshape(36, 36)
    lam_dense = np.linalg.solve((np.eye(36) - 0.8 * m).T, g.numpy().reshape(-1))
    for method in ("iterative", "state", "direct"):
        adj = adjoint_solve(mdp, vi.policy, g, 0.8, tol=1e-14, method=method)
        np.testing.assert_allclose(adj.lam.numpy().reshape(-1), lam_dense, atol=1e-10)
        np.testing.assert_allclose(adj.mu.numpy(), p.T @ lam_dense, atol=1e-10)


def test_warm_started_adjoint_needs_fewer_sweeps(problem):
    prod, counts = problem
    mdp = product_to_torch(prod)
    r = torch.zeros(12, 3, dtype=torch.float64)
    vi = soft_bellman(mdp, r, 0.95, tol=1e-13)
    g = likelihood_residual(torch.from_numpy(counts), vi.policy, mdp.absorbing)
    cold = adjoint_solve(mdp, vi.policy, g, 0.95, tol=1e-12, method="iterative")
    warm = adjoint_solve(mdp, vi.policy, g, 0.95, tol=1e-12, method="iterative", lam_init=cold.lam)
    assert cold.converged and warm.converged
    assert warm.iterations < cold.iterations / 5


def test_unknown_method_is_an_error(problem):
    prod, _ = problem
    mdp = product_to_torch(prod)
    z = torch.zeros(12, 3, dtype=torch.float64)
    with pytest.raises(ValueError, match="unknown adjoint method 'lu'"):
        adjoint_solve(mdp, z, z, 0.9, method="lu")


def test_chunked_backward_gives_the_same_gradient(problem, monkeypatch):
    import irl.todirl

    prod, counts = problem
    value, grad = _engine("direct").log_likelihood_and_gradient(prod, counts)
    monkeypatch.setattr(irl.todirl, "CHUNK_ROWS", 7)  # 36 rows → 6 chunks (and a short one)
    value_c, grad_c = _engine("direct").log_likelihood_and_gradient(prod, counts)
    assert value_c == pytest.approx(value, rel=1e-12)
    np.testing.assert_allclose(grad_c, grad, rtol=1e-10, atol=1e-12)


def test_lazy_pair_inputs_equal_the_materialised_inputs(problem):
    from irl.models import pair_inputs

    prod, _ = problem
    layout = FeatureLayout.of(prod)
    dense, terminal = reward_inputs(prod, layout)
    lazy, terminal_lazy = pair_inputs(prod, layout)
    assert lazy.shape == tuple(dense.shape) == (36, 4 + 4 + 3)
    assert torch.equal(lazy[0:36], dense) and torch.equal(lazy[5:17], dense[5:17])
    assert torch.equal(terminal_lazy, terminal)
    # row x*A + a ends in onehot(a)
    np.testing.assert_array_equal(dense[:, -3:].argmax(1).numpy(), np.tile(np.arange(3), 12))

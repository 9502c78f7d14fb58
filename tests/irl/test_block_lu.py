"""The block triangular LU of I − γP_π against dense solves, on products whose DFA
only moves forward (the block form) and on ones that are strongly connected."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
import torch

from irl import block_lu
from irl.block_lu import BlockTriangularLU, FactorPlan, chain_blocks, factorize

from ._tiny import layered_product, random_product


def _pattern(prod) -> sp.csr_matrix:
    """Which state can lead to which, under some action (absorbing states: nowhere)."""
    p = prod.transitions.toarray().reshape(prod.num_states, prod.num_actions, -1).sum(axis=1)
    p[prod.absorbing] = 0.0
    return sp.csr_matrix(p)


def _system(prod, policy, gamma):
    p = prod.transitions.toarray().reshape(prod.num_states, prod.num_actions, -1)
    chain = np.einsum("xa,xay->xy", policy * (~prod.absorbing)[:, None], p)
    return np.eye(prod.num_states) - gamma * chain


def test_chain_blocks_make_every_transition_go_to_its_own_or_a_later_block():
    prod = layered_product(layers=4, width=5, seed=1)
    blocks = chain_blocks(_pattern(prod), min_block=3, min_states=0)
    assert blocks is not None
    assert sorted(blocks.order.tolist()) == list(range(prod.num_states))
    assert blocks.bounds[0] == 0 and blocks.bounds[-1] == prod.num_states
    # 4 stages of 5 states, then the two absorbing states merged into one block
    assert np.diff(blocks.bounds).tolist() == [5, 5, 5, 5, 2]
    position = np.empty(prod.num_states, np.int64)
    position[blocks.order] = np.arange(prod.num_states)
    block_at = np.searchsorted(blocks.bounds, np.arange(prod.num_states), side="right") - 1
    coo = _pattern(prod).tocoo()
    assert np.all(block_at[position[coo.row]] <= block_at[position[coo.col]])
    # each stage is one block: its states share a DFA state
    for start, stop in zip(blocks.bounds[:-2], blocks.bounds[1:-1], strict=True):
        assert len(set(prod.states[blocks.order[start:stop], 1].tolist())) == 1


def test_chain_blocks_is_none_where_one_lu_is_better():
    layered = _pattern(layered_product(seed=2))
    assert chain_blocks(layered, min_block=3, min_states=10**6) is None  # too small a chain
    assert chain_blocks(layered, min_block=100, min_states=0) is None  # components too small
    cycle = sp.csr_matrix(np.roll(np.eye(8), 1, axis=1))
    assert chain_blocks(cycle, min_block=1, min_states=0) is None  # strongly connected


def test_chain_blocks_checks_the_component_order_it_is_given(monkeypatch):
    graph = _pattern(layered_product(seed=3))
    count, labels = block_lu.connected_components(graph, directed=True, connection="strong")
    assert chain_blocks(graph, min_block=3, min_states=0) is not None
    reversed_labels = count - 1 - labels  # topological instead of reverse topological
    monkeypatch.setattr(block_lu, "connected_components", lambda *a, **k: (count, reversed_labels))
    assert chain_blocks(graph, min_block=3, min_states=0) is None  # falls back to one LU


@pytest.mark.parametrize("trans", ["N", "T"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_block_triangular_lu_solves_like_a_dense_solve(trans, seed):
    prod = layered_product(layers=3, width=7, seed=seed)
    blocks = chain_blocks(_pattern(prod), min_block=2, min_states=0)
    rng = np.random.default_rng(seed)
    policy = rng.dirichlet(np.ones(prod.num_actions), size=prod.num_states)
    dense = _system(prod, policy, 0.97)
    rhs = rng.normal(size=prod.num_states)
    exact = np.linalg.solve(dense.T if trans == "T" else dense, rhs)
    for lu in (factorize(sp.csr_matrix(dense), blocks), factorize(sp.csc_matrix(dense), None)):
        np.testing.assert_allclose(lu.solve(rhs, trans=trans), exact, atol=1e-11)
    lu = factorize(sp.csr_matrix(dense), blocks)
    assert isinstance(lu, BlockTriangularLU) and lu.nnz > 0
    with pytest.raises(ValueError, match="trans"):
        lu.solve(rhs, trans="H")


def test_factor_plan_refactorises_new_values_on_its_pattern():
    prod = layered_product(layers=3, width=5, seed=8)
    blocks = chain_blocks(_pattern(prod), min_block=2, min_states=0)
    rng = np.random.default_rng(8)
    first = sp.csr_matrix(_system(prod, rng.dirichlet(np.ones(3), size=prod.num_states), 0.9))
    plans = [FactorPlan(first, blocks), FactorPlan(first, None)]
    for _ in range(3):  # other policies: the same pattern (full-support policies)
        dense = _system(prod, rng.dirichlet(np.ones(3), size=prod.num_states), 0.9)
        csr = sp.csr_matrix(dense)
        assert np.array_equal(csr.indices, first.indices)
        rhs = rng.normal(size=prod.num_states)
        for plan in plans:
            np.testing.assert_allclose(
                plan.factor(csr.data).solve(rhs), np.linalg.solve(dense, rhs), atol=1e-11
            )
    with pytest.raises(ValueError, match="entries"):
        plans[0].factor(first.data[:-1])
    unsorted = sp.csr_matrix((first.data, first.indices[::-1].copy(), first.indptr), first.shape)
    unsorted.has_sorted_indices = False
    with pytest.raises(ValueError, match="canonical"):
        FactorPlan(unsorted, blocks)
    empty_block = sp.csr_matrix(first.shape)  # no entries at all: singular
    with pytest.raises(ValueError, match="singular"):
        FactorPlan(empty_block, blocks)


def test_chain_system_builds_i_minus_gamma_p_pi_on_its_fixed_pattern():
    from irl.solvers import ChainSystem, product_to_torch

    for prod in (layered_product(seed=9), random_product(12, 3, seed=9)):
        system = ChainSystem(product_to_torch(prod), 0.9)
        policy = np.random.default_rng(9).dirichlet(np.ones(3), size=prod.num_states)
        policy[0] = [1.0, 0.0, 0.0]  # a zero probability keeps its entries (explicit zeros)
        data = system.matrix_data(policy)
        pattern = system._pattern  # the values go into the pattern's CSR slots
        assert data.shape == (pattern.nnz,)
        dense = _system(prod, policy, 0.9)
        rebuilt = sp.csr_matrix(dense)
        np.testing.assert_allclose(np.sort(data[data != 0]), np.sort(rebuilt.data), atol=1e-15)
        rhs = np.random.default_rng(10).normal(size=prod.num_states)
        np.testing.assert_allclose(
            system.factor(policy).solve(rhs), np.linalg.solve(dense, rhs), atol=1e-11
        )


@pytest.mark.parametrize("trans", [False, True])
def test_chain_system_on_blocks_solves_at_a_new_policy_on_a_stale_lu(monkeypatch, trans):
    from irl.solvers import ChainSystem, product_to_torch

    monkeypatch.setattr(block_lu, "MIN_STATES", 0)
    monkeypatch.setattr(block_lu, "MIN_BLOCK_STATES", 2)
    prod = layered_product(layers=3, width=6, seed=4)
    mdp = product_to_torch(prod)
    rng = np.random.default_rng(0)
    n, a = prod.num_states, prod.num_actions
    old = rng.dirichlet(np.ones(a), size=n)
    new = 0.9 * old + 0.1 * rng.dirichlet(np.ones(a), size=n)
    system = ChainSystem(mdp, 0.9)
    assert isinstance(system.factor(old), BlockTriangularLU)
    rhs = rng.normal(size=n)
    x, sweeps, residual = system.solve(new, rhs, trans=trans, rtol=1e-13)
    dense = _system(prod, new, 0.9)
    np.testing.assert_allclose(x, np.linalg.solve(dense.T if trans else dense, rhs), atol=1e-11)
    assert residual <= 1e-13 and sweeps > 1 and system.factorizations == 1


def test_newton_on_blocks_reaches_the_value_iteration_fixed_point(monkeypatch):
    from irl.solvers import product_to_torch, soft_bellman

    monkeypatch.setattr(block_lu, "MIN_STATES", 0)
    monkeypatch.setattr(block_lu, "MIN_BLOCK_STATES", 2)
    for prod in (layered_product(layers=4, width=5, seed=5), random_product(15, 3, seed=7)):
        mdp = product_to_torch(prod)
        r = torch.from_numpy(np.random.default_rng(1).normal(size=(prod.num_states, 3)))
        newton = soft_bellman(mdp, r, 0.95, tol=1e-11, method="newton", cache={})
        ref = soft_bellman(mdp, r, 0.95, tol=1e-12, method="vi")
        assert newton.converged
        np.testing.assert_allclose(newton.q.numpy(), ref.q.numpy(), atol=1e-9)


def test_auto_solvers_take_the_lu_where_its_blocks_fit(monkeypatch: pytest.MonkeyPatch) -> None:
    import irl.solvers as solvers
    from irl.adjoint import adjoint_solve
    from irl.solvers import lu_fits, product_to_torch, soft_bellman

    monkeypatch.setattr(block_lu, "MIN_STATES", 0)
    monkeypatch.setattr(block_lu, "MIN_BLOCK_STATES", 2)
    monkeypatch.setattr(solvers, "LU_MAX_STATES", 10)
    layered = product_to_torch(layered_product(layers=3, width=6, seed=6))  # 20 states
    strongly = product_to_torch(random_product(15, 3, seed=7))  # one block of 13
    assert lu_fits(layered, 0.95, {})  # blocks of 6 ≤ 10 < 20 states
    assert not lu_fits(strongly, 0.95, {})
    monkeypatch.setattr(solvers, "LU_MAX_STATES", 5)
    assert not lu_fits(layered, 0.95, {})
    monkeypatch.setattr(solvers, "LU_MAX_STATES", 10)
    for mdp, direct in ((layered, True), (strongly, False)):
        cache: dict = {}
        r = torch.from_numpy(np.random.default_rng(2).normal(size=(mdp.num_states, 3)))
        vi = soft_bellman(mdp, r, 0.95, tol=1e-11, cache=cache)
        ref = soft_bellman(mdp, r, 0.95, tol=1e-12, method="vi")
        np.testing.assert_allclose(vi.q.numpy(), ref.q.numpy(), atol=1e-9)
        g = torch.from_numpy(np.random.default_rng(3).normal(size=(mdp.num_states, 3)))
        adj = adjoint_solve(mdp, vi.policy, g, 0.95, tol=1e-12, cache=cache)
        exact = adjoint_solve(mdp, vi.policy, g, 0.95, tol=1e-13, method="iterative")
        np.testing.assert_allclose(adj.lam.numpy(), exact.lam.numpy(), atol=1e-9)
        factorised = "chain" in cache and cache["chain"].factorizations > 0
        assert factorised == direct  # Newton and the direct adjoint ran on the LU


def test_min_degree_order_is_the_order_superlu_would_pick():
    from irl.block_lu import diagonal_lu, min_degree_order

    prod = random_product(40, 3, seed=11)
    policy = np.random.default_rng(11).dirichlet(np.ones(3), size=40)
    matrix = sp.csr_matrix(_system(prod, policy, 0.95))
    order = min_degree_order(matrix)
    assert sorted(order.tolist()) == list(range(40))
    free = diagonal_lu(matrix)
    kept = diagonal_lu(matrix[order][:, order], ordered=True)
    assert kept.L.nnz + kept.U.nnz == free.L.nnz + free.U.nnz  # the same fill
    np.testing.assert_array_equal(kept.perm_c, np.arange(40))  # SuperLU kept the order
    rhs = np.random.default_rng(12).normal(size=40)
    np.testing.assert_allclose(kept.solve(rhs[order]), free.solve(rhs)[order], atol=1e-12)


def test_training_on_the_block_lu_matches_one_lu_on_a_grid_product(monkeypatch):
    # a real product past MIN_STATES (5 152 states, three DFA layers): the engine's
    # gradient and a short training run do not depend on how J is factorised
    import irl.solvers as solvers
    from benchmarks.bench_irl import _counts, grid_product
    from irl.todirl import TODIRL

    prod = grid_product(42, 42)
    assert prod.num_states >= block_lu.MIN_STATES
    system = solvers.ChainSystem(solvers.product_to_torch(prod), 0.95)
    assert system.largest_block < prod.num_states  # the block form is used
    counts = _counts(prod)
    runs = []
    for blocks in (True, False):
        if not blocks:
            monkeypatch.setattr(solvers, "chain_blocks", lambda pattern: None)
        engine = TODIRL(
            gamma=0.95, seed=3, lr=1e-3, eval_every=0, progress=False, model_dtype="float64"
        )
        value, grad = engine.log_likelihood_and_gradient(prod, counts)
        history = engine.fit(prod, counts, iterations=4)
        runs.append((value, grad, history.log_likelihood))
    (v1, g1, h1), (v2, g2, h2) = runs
    assert v1 == pytest.approx(v2, rel=1e-10)
    np.testing.assert_allclose(g1, g2, rtol=1e-7, atol=1e-9 * np.abs(g2).max())
    np.testing.assert_allclose(h1, h2, rtol=1e-9)

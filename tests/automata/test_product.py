"""The MDP x DFA product: hand-solved cases, absorption, index maps, and a naive reference."""

from __future__ import annotations

import dataclasses
import sys
import warnings

import numpy as np
import pytest

from automata import FiniteMDP, ProductMDP, product
from automata.dfa import DFA
from automata.errors import LabelError, MDPError

from ._cases import (
    EventTask,
    a_then_b,
    four_state_mdp,
    naive_product,
    random_dfa,
    random_mdp,
    three_state_mdp,
)


def test_three_state_product_by_hand() -> None:
    prod = product(three_state_mdp(), a_then_b())
    assert isinstance(prod, ProductMDP)
    # reachable from (s0, delta(q0, {})) = (s0, q0):
    #   (0,0) -a0-> (1, q1: a seen)    (0,0) -a1-> (2, q3: b before a, trap)
    #   (1,1) -a0-> (0,1)              (1,1) -a1-> (2, q2: b after a, success)
    #   (0,1) -a0-> (1,1)              (0,1) -a1-> (2,2)
    # numbered by (q, s):
    expected = [(0, 0), (0, 1), (1, 1), (2, 2), (2, 3)]
    assert prod.num_states == 5 and prod.num_actions == 2
    assert [prod.state_of(x) for x in range(5)] == expected
    for x, (s, q) in enumerate(expected):
        assert prod.index_of(s, q) == x
    assert prod.index_of(1, 0) is None  # s1 always carries a, so q0 is never seen there
    assert prod.index_of(0, 2) is None
    assert prod.index_of(7, 0) is None and prod.index_of(0, 9) is None  # out of range
    np.testing.assert_array_equal(prod.success, [0, 0, 0, 1, 0])
    np.testing.assert_array_equal(prod.failure, [0, 0, 0, 0, 1])
    np.testing.assert_array_equal(prod.absorbing, prod.success | prod.failure)
    assert prod.success_indices.tolist() == [3] and prod.failure_indices.tolist() == [4]
    np.testing.assert_array_equal(prod.initial, [1, 0, 0, 0, 0])
    T = prod.transitions.toarray()
    want = np.zeros((10, 5))
    want[0, 2] = 1  # (x0, a0): (0,0) -> (1,1)
    want[1, 4] = 1  # (x0, a1): (0,0) -> (2,3) failure
    want[2, 2] = 1  # (x1, a0): (0,1) -> (1,1)
    want[3, 3] = 1  # (x1, a1): (0,1) -> (2,2) success
    want[4, 1] = 1  # (x2, a0): (1,1) -> (0,1)
    want[5, 3] = 1  # (x2, a1): (1,1) -> (2,2) success
    want[6, 3] = want[7, 3] = 1  # x3 success: self-loops
    want[8, 4] = want[9, 4] = 1  # x4 failure: self-loops
    np.testing.assert_array_equal(T, want)
    assert prod.gamma == 0.9


def test_initial_label_is_read_on_entering_s0() -> None:
    # rho = 1/2 on s0 (label {}) and 1/2 on s1 (label {a}): (s1, delta(q0, {a})) = (s1, q1)
    prod = product(three_state_mdp((0.5, 0.5, 0.0)), a_then_b())
    assert prod.initial[prod.index_of(0, 0)] == 0.5
    assert prod.initial[prod.index_of(1, 1)] == 0.5
    assert prod.initial.sum() == 1.0
    # starting on b (s2) is a failure at once: the initial state is absorbing
    prod = product(three_state_mdp((0.0, 0.0, 1.0)), a_then_b())
    assert prod.num_states == 1 and prod.state_of(0) == (2, 3) and prod.failure[0]


def test_four_state_stochastic_product() -> None:
    prod = product(four_state_mdp(), a_then_b())
    # (0,0) -> (1,1) 0.5 | (2,0) 0.5;  (1,1) -> (3,2) success;  (2,0) -> (3,3) 0.3 | (0,0) 0.7
    # numbered by (q, s): (0,0) (2,0) | (1,1) | (3,2) | (3,3)
    assert [prod.state_of(x) for x in range(5)] == [(0, 0), (2, 0), (1, 1), (3, 2), (3, 3)]
    T = prod.transitions.toarray()
    np.testing.assert_array_equal(T[0], [0, 0.5, 0.5, 0, 0])  # (0,0)
    np.testing.assert_array_equal(T[1], [0.7, 0, 0, 0, 0.3])  # (2,0)
    np.testing.assert_array_equal(T[2], [0, 0, 0, 1, 0])  # (1,1)
    np.testing.assert_array_equal(T[3], [0, 0, 0, 1, 0])  # success self-loop
    np.testing.assert_array_equal(T[4], [0, 0, 0, 0, 1])  # failure self-loop
    np.testing.assert_array_equal(prod.success, [0, 0, 0, 1, 0])
    np.testing.assert_array_equal(prod.failure, [0, 0, 0, 0, 1])


def test_features_onehot_and_read_only() -> None:
    base = three_state_mdp()
    feats = np.array([[1.0, 0.0], [0.0, 1.0], [2.0, 2.0]])
    mdp = dataclasses.replace(base, features=feats)
    prod = product(mdp, a_then_b())
    np.testing.assert_array_equal(prod.features, feats[[0, 0, 1, 2, 2]])  # s of each x
    onehot = prod.dfa_onehot()
    assert onehot.shape == (5, 4)
    np.testing.assert_array_equal(onehot.argmax(1), [0, 1, 1, 2, 3])  # q of each x
    assert product(base, a_then_b()).features.shape == (5, 0)
    for arr in (prod.states, prod.initial, prod.success, prod.absorbing, prod.features, onehot):
        with pytest.raises(ValueError):
            arr.flat[0] = 0
    with pytest.raises(ValueError):
        prod.transitions.data[0] = 0.5
    with pytest.raises(dataclasses.FrozenInstanceError):
        prod.num_states = 3  # type: ignore[misc]


def test_memoryless_view_and_lift() -> None:
    mdp = three_state_mdp((0.5, 0.5, 0.0))
    prod = product(mdp, a_then_b())
    flat = prod.memoryless()
    assert flat.num_states == 3 and flat.num_dfa_states == 1
    assert not flat.absorbing.any()
    np.testing.assert_array_equal(flat.transitions.toarray(), mdp.transitions.toarray())
    np.testing.assert_array_equal(flat.initial, mdp.initial)
    assert [flat.state_of(s) for s in range(3)] == [(0, 0), (1, 0), (2, 0)]
    pi_s = np.array([[0.1, 0.9], [0.2, 0.8], [0.3, 0.7]])
    lifted = flat.lift_policy(pi_s)
    assert lifted.shape == (prod.num_states, 2)
    for x in range(prod.num_states):
        np.testing.assert_array_equal(lifted[x], pi_s[prod.state_of(x)[0]])
    np.testing.assert_array_equal(prod.lift_policy(pi_s), lifted)
    with pytest.raises(MDPError, match=r"shape \(2, 2\), expected \(S, A\) = \(3, 2\)"):
        flat.lift_policy(pi_s[:2])


def test_task_object_with_labeling_map() -> None:
    # the MDP emits "key" and "door"; the task maps them to atoms a and b
    base = three_state_mdp()
    mdp = dataclasses.replace(base, labels=(frozenset(), frozenset({"key"}), frozenset({"door"})))
    task = EventTask(a_then_b(), {"key": frozenset({"a"}), "door": frozenset({"b"})})
    via_task = product(mdp, task)
    bare = product(base, a_then_b())
    np.testing.assert_array_equal(via_task.states, bare.states)
    np.testing.assert_array_equal(via_task.transitions.toarray(), bare.transitions.toarray())


def test_unknown_labels_policy() -> None:
    base = three_state_mdp()
    mdp = dataclasses.replace(
        base, labels=(frozenset({"noise"}), frozenset({"a"}), frozenset({"b", "noise"}))
    )
    with pytest.raises(LabelError, match=r"MDP state 0 has label \['noise'\].*unknown atom"):
        product(mdp, a_then_b())
    with pytest.warns(UserWarning, match=r"ignored: \['noise'\]"):
        warned = product(mdp, a_then_b(), unknown_labels="warn")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ignored = product(mdp, a_then_b(), unknown_labels="ignore")
    reference = product(base, a_then_b())
    for prod in (warned, ignored):
        np.testing.assert_array_equal(prod.states, reference.states)
    with pytest.raises(ValueError, match="unknown_labels must be"):
        product(mdp, a_then_b(), unknown_labels="drop")  # type: ignore[arg-type]


def test_exclusive_conflict_raises_under_every_policy() -> None:
    exclusive = DFA.from_table(
        [{"a": 1, "else": 0}, {"else": 1}], accepting=[1], atoms=["a", "b"], exclusive=True
    )
    base = three_state_mdp()
    mdp = dataclasses.replace(base, labels=(frozenset(), frozenset({"a", "b"}), frozenset()))
    for policy in ("error", "ignore"):
        with pytest.raises(LabelError, match="exclusive"):
            product(mdp, exclusive, unknown_labels=policy)


def test_max_states_and_bad_task() -> None:
    with pytest.raises(MDPError, match="more than max_states=3"):
        product(three_state_mdp(), a_then_b(), max_states=3)
    assert product(three_state_mdp(), a_then_b(), max_states=5).num_states == 5
    with pytest.raises(TypeError, match="needs a task"):
        product(three_state_mdp(), object())


def test_index_of_round_trips_and_rows_are_distributions() -> None:
    rng = np.random.default_rng(3)
    atoms = ["p", "q"]
    prod = product(random_mdp(rng, 40, 3, atoms), random_dfa(rng, 5, atoms))
    for x in range(prod.num_states):
        assert prod.index_of(*prod.state_of(x)) == x
    np.testing.assert_allclose(np.asarray(prod.transitions.sum(axis=1)).ravel(), 1.0)
    s, q = prod.states[:, 0], prod.states[:, 1]
    np.testing.assert_array_equal(prod.indices_of(s, q), np.arange(prod.num_states))
    with pytest.raises(IndexError):
        prod.state_of(prod.num_states)


@pytest.mark.parametrize("seed", range(12))
def test_matches_naive_product(seed: int) -> None:
    rng = np.random.default_rng(seed)
    atoms = ["p", "q", "r"][: 1 + seed % 3]
    mdp = random_mdp(rng, int(rng.integers(2, 30)), int(rng.integers(1, 4)), atoms)
    dfa = random_dfa(rng, int(rng.integers(2, 6)), atoms)
    prod = product(mdp, dfa)
    ref = naive_product(mdp, dfa)
    assert {prod.state_of(x) for x in range(prod.num_states)} == set(ref)
    T = prod.transitions.toarray()
    A = mdp.num_actions
    for (s, q), rows in ref.items():
        x = prod.index_of(s, q)
        assert x is not None
        for a, row in rows.items():
            got = {prod.state_of(int(x2)): T[x * A + a, x2] for x2 in np.flatnonzero(T[x * A + a])}
            assert got == pytest.approx(row)
        assert prod.success[x] == (q in dfa.accepting)
        assert prod.failure[x] == (q in dfa.traps)
    # pushing rho: the initial mass of (s, q) is rho(s) iff q = delta(q0, L(s))
    for s in range(mdp.num_states):
        x = prod.index_of(s, dfa.step(dfa.initial, mdp.labels[s]))
        if mdp.initial[s] > 0:
            assert prod.initial[x] == mdp.initial[s]
    assert prod.initial.sum() == pytest.approx(1.0)


def test_large_grid_is_vectorised() -> None:
    # a 200 x 200 grid with 4 deterministic moves: the product must build fast
    n = 200
    S = n * n
    r, c = np.divmod(np.arange(S), n)
    moves = [(-1, 0), (1, 0), (0, -1), (0, 1)]
    nxt = np.stack(
        [np.clip(r + dr, 0, n - 1) * n + np.clip(c + dc, 0, n - 1) for dr, dc in moves], axis=1
    )
    rho = np.zeros(S)
    rho[0] = 1.0
    labels: list[frozenset[str]] = [frozenset()] * S
    labels[S - 1] = frozenset({"b"})
    labels[n - 1] = frozenset({"a"})
    mdp = FiniteMDP.from_sparse(
        S,
        4,
        np.repeat(np.arange(S), 4),
        np.tile(np.arange(4), S),
        nxt.ravel(),
        np.ones(4 * S),
        rho,
        labels,
    )
    prod = product(mdp, a_then_b())
    # q0 on every cell but the a-cell (entered with q1) and the b-cell (b before a: trap);
    # q1 on every cell but the b-cell (entered with q2: success); one trap, one success
    q_of = prod.states[:, 1]
    assert (q_of == 0).sum() == S - 2  # (n-1, q0) and (S-1, q0) never exist
    assert (q_of == 1).sum() == S - 1  # every cell with q1 except the goal cell
    assert prod.success.sum() == 1 and prod.failure.sum() == 1


@pytest.mark.parametrize("seed", range(6))
def test_level_search_agrees_with_graph_search(seed: int, monkeypatch) -> None:
    product_module = sys.modules["automata.product_mdp"]

    rng = np.random.default_rng(100 + seed)
    atoms = ["p", "q"]
    mdp = random_mdp(rng, int(rng.integers(2, 40)), int(rng.integers(1, 4)), atoms)
    dfa = random_dfa(rng, int(rng.integers(2, 6)), atoms)
    by_graph = product(mdp, dfa)
    monkeypatch.setattr(product_module, "GRAPH_EDGE_BUDGET", -1)  # force the level search
    by_levels = product(mdp, dfa)
    pairs = [{by.state_of(x) for x in range(by.num_states)} for by in (by_graph, by_levels)]
    assert pairs[0] == pairs[1]
    perm = by_levels.indices_of(by_graph.states[:, 0], by_graph.states[:, 1])
    A = mdp.num_actions
    rows = (perm[:, None] * A + np.arange(A)).ravel()
    np.testing.assert_array_equal(
        by_levels.transitions[rows][:, perm].toarray(), by_graph.transitions.toarray()
    )
    with pytest.raises(MDPError, match="more than max_states"):
        product(mdp, dfa, max_states=max(0, by_levels.num_states - 1))

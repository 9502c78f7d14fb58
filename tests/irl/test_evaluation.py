"""task_performance: hand-solved y, two independent methods agreeing, Monte Carlo, errors."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from automata import product
from automata.errors import MDPError
from irl.evaluation import can_reach, policy_chain, task_performance
from tests.automata._cases import (
    a_then_b,
    four_state_mdp,
    random_dfa,
    random_mdp,
    three_state_mdp,
)


def assert_y(prod, y: np.ndarray, expected: dict[tuple[int, int], float]) -> None:
    """Checks y on every product state, given by its pair (s, q)."""
    assert len(expected) == prod.num_states
    for (s, q), value in expected.items():
        assert y[prod.index_of(s, q)] == pytest.approx(value, abs=1e-12), (s, q)


def test_four_state_closed_form() -> None:
    prod = product(four_state_mdp(), a_then_b())
    # one action; (3,2) success, (3,3) failure
    # y(0,0) = 0.5 y(1,1) + 0.5 y(2,0),  y(1,1) = 1,  y(2,0) = 0.3 * 0 + 0.7 y(0,0)
    #   =>  y(0,0) = 0.5 / 0.65 = 10/13,  y(2,0) = 7/13
    y, l_phi = task_performance(prod, np.ones((5, 1)))
    assert_y(prod, y, {(0, 0): 10 / 13, (1, 1): 1, (2, 0): 7 / 13, (3, 2): 1, (3, 3): 0})
    assert l_phi == pytest.approx(10 / 13, abs=1e-12)


@pytest.mark.parametrize(
    ("pi", "y00", "y11", "y01"),
    [
        # (2,2) success, (2,3) failure; the (1,1) <-> (0,1) loop exits to success by a1
        # always a0: (0,0) -> (1,1) -> (0,1) -> (1,1) ... never success: all zero
        pytest.param([1.0, 0.0], 0, 0, 0, id="always-a0"),
        # always a1: (0,0) -> failure; (1,1) and (0,1) -> success
        pytest.param([0.0, 1.0], 0, 1, 1, id="always-a1"),
        # uniform: (0,0) half to failure, half into the loop, which exits to success w.p. 1
        pytest.param([0.5, 0.5], 0.5, 1, 1, id="uniform"),
        # P(a0) = 0.8: y11 = 0.2 + 0.8 y01, y01 = 0.2 + 0.8 y11 => y11 = y01 = 1; y00 = 0.8
        pytest.param([0.8, 0.2], 0.8, 1, 1, id="mostly-a0"),
    ],
)
def test_three_state_policies(pi: list[float], y00: float, y11: float, y01: float) -> None:
    prod = product(three_state_mdp(), a_then_b())
    y, l_phi = task_performance(prod, np.tile(pi, (5, 1)))
    assert_y(prod, y, {(0, 0): y00, (1, 1): y11, (0, 1): y01, (2, 2): 1, (2, 3): 0})
    assert l_phi == pytest.approx(y00)


def test_state_dependent_policy_and_initial_convention() -> None:
    # rho = 1/2 on s0 and 1/2 on s1; s1 carries a, so it starts in (s1, q1)
    prod = product(three_state_mdp((0.5, 0.5, 0.0)), a_then_b())
    pi = np.zeros((prod.num_states, 2))
    pi[prod.index_of(0, 0)] = [0.0, 1.0]  # (0,0): straight to failure
    pi[prod.index_of(1, 1)] = [0.0, 1.0]  # (1,1): straight to success
    pi[prod.index_of(0, 1)] = [1.0, 0.0]
    _, l_phi = task_performance(prod, pi)
    assert l_phi == pytest.approx(0.5)  # the half starting at s0 fails, the half at s1 succeeds


def test_absorbing_rows_are_ignored() -> None:
    prod = product(three_state_mdp(), a_then_b())
    pi = np.tile([0.5, 0.5], (5, 1))
    junk = pi.copy()
    junk[prod.absorbing] = [np.nan, -3.0]  # never read
    np.testing.assert_array_equal(task_performance(prod, junk)[0], task_performance(prod, pi)[0])


def test_memoryless_policy_lifted() -> None:
    mdp = three_state_mdp()
    prod = product(mdp, a_then_b())
    pi_s = np.array([[0.5, 0.5], [0.0, 1.0], [1.0, 0.0]])
    _, l_phi = task_performance(prod, prod.memoryless().lift_policy(pi_s))
    assert l_phi == pytest.approx(0.5)  # half to s1 (then a1: success), half to s2 (failure)


def test_policy_errors() -> None:
    prod = product(three_state_mdp(), a_then_b())
    with pytest.raises(MDPError, match=r"shape \(5, 3\), expected \(N, A\) = \(5, 2\)"):
        task_performance(prod, np.ones((5, 3)) / 3)
    bad = np.tile([0.5, 0.5], (5, 1))
    x = prod.index_of(0, 1)
    bad[x] = [0.5, 0.2]
    with pytest.raises(MDPError, match=rf"x={x} \(s=0, q=1\) sums to 0.7"):
        task_performance(prod, bad)
    bad[x] = [1.5, -0.5]
    with pytest.raises(MDPError, match=rf"x={x} .* negative or non-finite"):
        task_performance(prod, bad)


def test_no_success_reachable() -> None:
    # a task whose accepting state is never reached: y = 0 everywhere, no solve needed
    mdp = dataclasses.replace(three_state_mdp(), labels=(frozenset(),) * 3)
    prod = product(mdp, a_then_b())
    y, l_phi = task_performance(prod, np.full((prod.num_states, 2), 0.5))
    assert not y.any() and l_phi == 0.0


def test_can_reach_on_a_path() -> None:
    import scipy.sparse as sp

    # 0 -> 1 -> 2, 3 -> 3: from 0, 1, 2 one reaches 2; 3 does not
    chain = sp.csr_matrix(np.array([[0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]]))
    np.testing.assert_array_equal(can_reach(chain, np.array([0, 0, 1, 0], bool)), [1, 1, 1, 0])


def _dense_reach(prod, pi: np.ndarray) -> np.ndarray:
    """Independent method: dense closure for the zeros, numpy.linalg.solve for the rest."""
    N, A = prod.num_states, prod.num_actions
    chain = np.einsum("xa,xay->xy", pi, prod.transitions.toarray().reshape(N, A, N))
    chain[prod.absorbing] = 0.0  # nothing leaves an absorbing state
    closure = (chain > 0) | np.eye(N, dtype=bool)
    for _ in range(int(np.ceil(np.log2(max(N, 2)))) + 1):  # reachability by squaring
        closure = (closure.astype(int) @ closure.astype(int)) > 0
    reach = closure[:, prod.success].any(axis=1)
    unknown = np.flatnonzero(reach & ~prod.success)
    y = prod.success.astype(float)
    sub = chain[np.ix_(unknown, unknown)]
    rhs = chain[np.ix_(unknown, np.flatnonzero(prod.success))].sum(axis=1)
    y[unknown] = np.linalg.solve(np.eye(unknown.size) - sub, rhs)
    return y


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_agrees_with_a_dense_solve_on_random_products(seed: int) -> None:
    rng = np.random.default_rng(seed)
    atoms = ["p", "q"]
    mdp = random_mdp(rng, int(rng.integers(2, 25)), int(rng.integers(1, 4)), atoms)
    prod = product(mdp, random_dfa(rng, int(rng.integers(2, 5)), atoms))
    pi = rng.dirichlet(np.ones(prod.num_actions), size=prod.num_states)
    pi[rng.random(pi.shape) < 0.3] = 0.0  # sparse policies make zero-y states likelier
    pi[pi.sum(1) == 0, 0] = 1.0
    pi /= pi.sum(1, keepdims=True)
    y, l_phi = task_performance(prod, pi)
    np.testing.assert_allclose(y, _dense_reach(prod, pi), atol=1e-9)
    assert l_phi == pytest.approx(prod.initial @ y)
    assert np.all((y >= 0) & (y <= 1))


def test_monte_carlo_agrees_within_confidence() -> None:
    from irl.demos import sample_demonstrations

    rng = np.random.default_rng(11)
    atoms = ["p", "q"]
    mdp = random_mdp(rng, 30, 3, atoms)
    prod = product(mdp, random_dfa(rng, 4, atoms))
    pi = rng.dirichlet(np.ones(3), size=prod.num_states)
    _, l_phi = task_performance(prod, pi)
    n = 4000
    demos = sample_demonstrations(prod, pi, n, horizon=400, seed=5)
    ends = prod.indices_of(
        np.array([s[-1] for s in demos.mdp_states]), np.array([q[-1] for q in demos.dfa_states])
    )
    hits = prod.success[ends].mean()
    # 4.5 standard errors (plus the tiny mass still running at the horizon)
    bound = 4.5 * np.sqrt(max(l_phi * (1 - l_phi), 1e-4) / n) + 1e-3
    assert abs(hits - l_phi) < bound, (hits, l_phi)


def frozenlake(slippery: bool):
    gym = pytest.importorskip("gymnasium")
    from automata.envs import from_gymnasium

    env = gym.make("FrozenLake-v1", map_name="8x8", is_slippery=slippery)
    desc = env.unwrapped.desc
    names = {b"H": "hole", b"G": "goal"}
    return from_gymnasium(env, labels=lambda s: names.get(desc.flat[s])), desc


def goal_no_hole():
    """``F goal & G !hole`` by hand: q0 -goal-> q1 (accepting), q0 -hole-> q2 (trap)."""
    from automata.dfa import DFA

    return DFA.from_table(
        [{"goal": 1, "hole": 2, "else": 0}, {"else": 1}, {"else": 2}],
        accepting=[1],
        atoms=["goal", "hole"],
        exclusive=True,
    )


@pytest.mark.parametrize("slippery", [False, True], ids=["deterministic", "slippery"])
def test_frozenlake_product_size(slippery: bool) -> None:
    mdp, desc = frozenlake(slippery)
    prod = product(mdp, goal_no_hole())
    # every one of the 53 frozen cells (start included) is reachable without a hole: q0;
    # the 10 holes are entered into the trap, the goal into acceptance
    assert (desc == b"H").sum() == 10
    assert prod.num_states == 64
    assert (prod.states[:, 1] == 0).sum() == 53
    assert prod.failure.sum() == 10 and prod.success.sum() == 1
    assert prod.state_of(int(np.flatnonzero(prod.success)[0])) == (63, 1)


def test_frozenlake_known_policies() -> None:
    mdp, _ = frozenlake(slippery=False)
    prod = product(mdp, goal_no_hole())
    LEFT, DOWN, RIGHT = 0, 1, 2
    # right along the top row (all frozen), then down the last column (all frozen) to G
    path = np.zeros((prod.num_states, 4))
    for x in range(prod.num_states):
        s, _ = prod.state_of(x)
        row, col = divmod(s, 8)
        path[x, RIGHT if row == 0 and col < 7 else DOWN if col == 7 else LEFT] = 1.0
    assert task_performance(prod, path)[1] == pytest.approx(1.0)
    # always LEFT: the agent stays on the start cell forever
    always_left = np.zeros((prod.num_states, 4))
    always_left[:, LEFT] = 1.0
    y, l_phi = task_performance(prod, always_left)
    assert l_phi == 0.0 and not y[~prod.success].any()  # G is in the last column: never
    # a uniformly random action on slippery ice moves in each direction w.p. 1/4, exactly as
    # a uniformly random action on deterministic ice: the same chain, the same y
    slippery = product(frozenlake(slippery=True)[0], goal_no_hole())
    uniform = np.full((64, 4), 0.25)
    y_det, l_det = task_performance(prod, uniform)
    y_slip, _ = task_performance(slippery, uniform)
    np.testing.assert_allclose(y_slip, y_det, atol=1e-12)
    assert 0 < l_det < 0.01


def test_policy_chain_mixes_rows_and_keeps_absorbing_loops() -> None:
    prod = product(four_state_mdp(), a_then_b())
    chain = policy_chain(prod, np.ones((5, 1))).toarray()
    np.testing.assert_array_equal(chain, prod.transitions.toarray())  # one action: P itself
    prod = product(three_state_mdp(), a_then_b())
    pi = np.tile([0.25, 0.75], (5, 1))
    chain = policy_chain(prod, pi).toarray()
    x00, x11, x23 = prod.index_of(0, 0), prod.index_of(1, 1), prod.index_of(2, 3)
    assert chain[x00, x11] == 0.25 and chain[x00, x23] == 0.75  # (0,0): a0 -> (1,1), a1 -> (2,3)
    assert chain[x23, x23] == 1.0  # absorbing rows stay self-loops


@pytest.mark.slow
def test_frozenlake_task_file_policy_simulated_in_gymnasium() -> None:
    """End to end: Gymnasium's own simulator agrees with L_phi of a policy on the product."""
    gym = pytest.importorskip("gymnasium")
    import spec
    from automata.envs import from_gymnasium
    from irl import hard_value_iteration

    task_file = Path(__file__).resolve().parents[2] / "examples" / "tasks" / "frozenlake.task"
    task = spec.load(task_file)["key_then_goal"]
    env = gym.make("FrozenLake-v1", map_name="8x8", is_slippery=True, max_episode_steps=400)
    desc = env.unwrapped.desc
    key = 2 * 8 + 0

    def label(s: int) -> set[str]:
        return {desc.flat[s].decode(), "key"} if s == key else {desc.flat[s].decode()}

    prod = product(from_gymnasium(env, labels=label), task)
    N, A = prod.num_states, prod.num_actions
    # a deliberately imperfect policy: mostly the optimal one, some uniform noise
    _, _, best = hard_value_iteration(prod, np.zeros((N, A)), 0.95, terminal=prod.success * 1.0)
    pi = 0.9 * best + 0.1 / A
    _, l_phi = task_performance(prod, pi)
    rng = np.random.default_rng(0)
    episodes, wins = 600, 0
    for e in range(episodes):
        s, _ = env.reset(seed=e)
        q = task.step(task.dfa.initial, label(s))
        x = prod.index_of(s, q)
        done = prod.absorbing[x]
        while not done:
            s, _, terminated, truncated, _ = env.step(int(rng.choice(A, p=pi[x])))
            q = task.step(q, label(s))
            x = prod.index_of(s, q)
            done = prod.absorbing[x] or terminated or truncated
        wins += bool(prod.success[x])
    bound = 4.5 * np.sqrt(max(l_phi * (1 - l_phi), 1e-3) / episodes) + 0.01  # + the time limit
    assert 0.05 < l_phi < 0.95
    assert abs(wins / episodes - l_phi) < bound, (wins / episodes, l_phi)


def test_a_state_left_with_negligible_probability_is_solved_exactly():
    """Staying has probability 1.0 in floating point, leaving 1e-20: still y = 1.

    States: 0 start, 1 goal (label g). Action 0 stays, action 1 moves to the goal.
    A policy that moves with probability 1e-20 reaches the goal with probability 1
    eventually; written as 1 - P(0|0) the system would be exactly singular.
    """
    from automata import DFA, TRUE, FiniteMDP, Guard, product
    from irl import task_performance

    g = Guard.atom("g")
    eventually_g = DFA(("g",), False, (((g, 1), (~g, 0)), ((TRUE, 1),)), frozenset({1}))
    stay_or_go = np.zeros((2, 2, 2))
    stay_or_go[0, 0, 0] = stay_or_go[0, 1, 1] = 1.0
    stay_or_go[1, :, 1] = 1.0
    mdp = FiniteMDP.from_dense(stay_or_go, np.array([1.0, 0.0]), [set(), {"g"}])
    prod = product(mdp, eventually_g)
    policy = np.tile([1.0, 1e-20], (prod.num_states, 1))
    y, l_phi = task_performance(prod, policy)
    assert l_phi == pytest.approx(1.0, abs=1e-12) and y.max() == pytest.approx(1.0)
    # and a policy that never moves cannot succeed
    _, never = task_performance(prod, np.tile([1.0, 0.0], (prod.num_states, 1)))
    assert never == 0.0


@pytest.mark.parametrize("eps", [1e-8, 1e-17, 1e-20, 1e-300])
def test_lingering_does_not_change_where_the_chain_ends(eps):
    """A corridor 0..6 with the bad cell 0 and the goal 6, task "!bad U goal".

    Everywhere the policy steps left or right with probability 1/2, except at
    cells 2 and 4, where it stays with probability 1 - 2 eps. How long it lingers
    does not change where it ends, so L_phi must equal the eps = 1/4 answer
    (closed form of the symmetric walk from cell 3: 1/2).
    """
    from automata import DFA, TRUE, FiniteMDP, Guard, product
    from irl import task_performance

    bad, goal = Guard.atom("bad"), Guard.atom("goal")
    task = DFA(
        ("bad", "goal"),
        True,
        (((goal, 1), (bad, 2), (~bad & ~goal, 0)), ((TRUE, 1),), ((TRUE, 2),)),
        frozenset({1}),
    )
    n = 7
    moves = np.zeros((n, 3, n))  # actions: left, right, stay
    for s in range(n):
        moves[s, 0, max(s - 1, 0)] = moves[s, 1, min(s + 1, n - 1)] = moves[s, 2, s] = 1.0
    labels = [{"bad"}] + [set()] * (n - 2) + [{"goal"}]
    start = np.eye(n)[3]
    prod = product(FiniteMDP.from_dense(moves, start, labels), task)

    def l_phi(e):
        policy = np.tile([0.5, 0.5, 0.0], (prod.num_states, 1))
        lingering = np.isin(prod.states[:, 0], [2, 4])
        policy[lingering] = [e, e, 1 - 2 * e]
        return task_performance(prod, policy)[1]

    assert l_phi(0.25) == pytest.approx(0.5, abs=1e-12)
    assert l_phi(eps) == pytest.approx(0.5, abs=1e-12)


@pytest.mark.parametrize("eps", [1e-17, 1e-300])
def test_lingering_on_a_grid_keeps_the_exact_answer(eps):
    """The grid-world expert, made to bump into the top wall with probability 1 - 3 eps.

    Rows scaled by a tiny leaving probability once made the LU pivot badly
    (0.96 and 0.84 instead of 0.9926); the answer cannot depend on eps.
    """
    import automata
    from gridworld import random_test_grid
    from gridworld.tasks import load_tasks
    from irl import task_performance
    from irl.ground_truth import expert_policy

    grid = random_test_grid(10000)
    prod = automata.product(grid.to_mdp(k=3), load_tasks()["complete"])
    expert = expert_policy(prod)
    top_row = prod.states[:, 0] < 12  # cells (0, c) of the 12-column grid

    def l_phi(e):
        policy = expert.copy()
        policy[top_row] = [1 - 3 * e, e, e, e]  # action 0 is "up": a bump, the cell stays
        return task_performance(prod, policy)[1]

    assert l_phi(eps) == pytest.approx(l_phi(1e-3), abs=1e-9)


@pytest.mark.parametrize("eps", [1e-3, 1e-20, 1e-300])
def test_a_two_cycle_left_rarely_splits_its_exits_exactly(eps):
    """Cells fail - A - B - goal; A steps right and B left with probability 1 - eps.

    Closed form: y(A) = (1 - eps) / (2 - eps). For tiny eps the rows of A and B
    are (1, 0) and (0, 1) in floating point, so I - P is singular and the LU
    fails; state elimination still gets 1/2.
    """
    from automata import DFA, TRUE, FiniteMDP, Guard, product
    from irl import task_performance

    bad, goal = Guard.atom("bad"), Guard.atom("goal")
    task = DFA(
        ("bad", "goal"),
        True,
        (((goal, 1), (bad, 2), (~bad & ~goal, 0)), ((TRUE, 1),), ((TRUE, 2),)),
        frozenset({1}),
    )
    moves = np.zeros((4, 2, 4))  # actions: left, right
    for s in range(4):
        moves[s, 0, max(s - 1, 0)] = moves[s, 1, min(s + 1, 3)] = 1.0
    mdp = FiniteMDP.from_dense(moves, np.eye(4)[1], [{"bad"}, set(), set(), {"goal"}])
    prod = product(mdp, task)
    policy = np.full((prod.num_states, 2), 0.5)
    policy[prod.states[:, 0] == 1] = [eps, 1 - eps]  # A: right, towards B
    policy[prod.states[:, 0] == 2] = [1 - eps, eps]  # B: left, towards A
    _, l_phi = task_performance(prod, policy)
    assert l_phi == pytest.approx((1 - eps) / (2 - eps), rel=1e-9)


@settings(max_examples=60, deadline=None)
@given(st.integers(1, 40), st.sampled_from([0.03, 0.1, 0.6]), st.integers(0, 2**32 - 1))
def test_state_elimination_agrees_with_a_dense_solve(n, density, seed):
    """Dense and sparse chains: a sparse one fills in only inside the elimination's
    envelope, which the solver's windows must cover."""
    from irl.evaluation import _Elimination

    rng = np.random.default_rng(seed)
    raw = rng.random((n, n + 2)) * (rng.random((n, n + 2)) < density)
    raw[:, n] += 0.05  # every state can leave towards success
    raw[np.arange(n), np.arange(n)] = 0.0
    raw /= raw.sum(axis=1, keepdims=True)
    jump, rhs, loss = raw[:, :n], raw[:, n], raw[:, n + 1]
    expected = np.linalg.solve(np.eye(n) - jump, rhs)
    elimination = _Elimination(jump, rhs + loss)
    np.testing.assert_allclose(elimination.solve(rhs), expected, rtol=1e-10, atol=1e-12)
    # the elimination does not depend on the right-hand side: a second one reuses it
    other = rng.random(n)
    np.testing.assert_allclose(
        elimination.solve(other),
        np.linalg.solve(np.eye(n) - jump, other),
        rtol=1e-10,
        atol=1e-12,
    )


# --- chains that linger in a multi-state class they leave with tiny probability ---


def _goal_or_bad():
    from automata import DFA, TRUE, Guard

    bad, goal = Guard.atom("bad"), Guard.atom("goal")
    return DFA(
        ("bad", "goal"),
        True,
        (((goal, 1), (bad, 2), (~bad & ~goal, 0)), ((TRUE, 1),), ((TRUE, 2),)),
        frozenset({1}),
    )


def _lingering_product(n: int, eps: float, seed: int, *, with_bad: bool):
    """n cells wired at random into one strongly connected class (every action), plus a
    goal cell and a bad cell. Action 0 of cell 0 leaves to the goal with probability
    eps, and (``with_bad``) action 0 of cell 1 leaves to the bad cell with eps."""
    from automata import FiniteMDP

    rng = np.random.default_rng(seed)
    A = 3
    P = np.zeros((n + 2, A, n + 2))
    for s in range(n):
        for a in range(A):
            w = rng.random(n) * (rng.random(n) < 0.4)
            w[(s + 1) % n] += 0.5  # a ring keeps the class strongly connected
            P[s, a, :n] = w / w.sum()
    exits = [(0, n)] + ([(1 % n, n + 1)] if with_bad else [])
    for s, target in exits:
        P[s, 0] *= 1 - eps
        P[s, 0, target] += eps
    P[n, :, n] = P[n + 1, :, n + 1] = 1.0
    mdp = FiniteMDP.from_dense(P, np.eye(n + 2)[n // 2], [set()] * n + [{"goal"}, {"bad"}])
    prod = product(mdp, _goal_or_bad())
    policy = rng.dirichlet(np.ones(A), size=prod.num_states)
    return prod, policy


def _exact_reach(prod, policy):
    """y by exact rational arithmetic on the chain's float entries: for each live state,
    ``y_k · Σ_{j≠k} C_kj = Σ_{j≠k} C_kj y_j`` (success states worth 1), the diagonal
    written as the sum of the row's other entries — the chain the floats describe."""
    from fractions import Fraction

    C = policy_chain(prod, policy).toarray()
    live = np.flatnonzero(~np.asarray(prod.absorbing))
    success = np.asarray(prod.success)
    pos = {int(x): i for i, x in enumerate(live)}
    n = live.size
    M = [[Fraction(0)] * (n + 1) for _ in range(n)]
    for i, x in enumerate(live):
        for j in np.flatnonzero(C[x]):
            if j == x:
                continue
            c = Fraction(float(C[x, j]))
            M[i][i] += c
            if int(j) in pos:
                M[i][pos[int(j)]] -= c
            elif success[j]:
                M[i][n] += c
    for col in range(n):  # Gauss–Jordan, exact
        piv = next(r for r in range(col, n) if M[r][col] != 0)
        M[col], M[piv] = M[piv], M[col]
        for r in range(n):
            if r != col and M[r][col] != 0:
                f = M[r][col] / M[col][col]
                M[r] = [a - f * b for a, b in zip(M[r], M[col], strict=True)]
    y = success.astype(object) * Fraction(1)
    for i, x in enumerate(live):
        y[x] = M[i][n] / M[i][i]
    return float(sum(Fraction(float(r)) * v for r, v in zip(prod.initial, y, strict=True)))


@pytest.mark.parametrize("eps", [1e-6, 1e-12, 1e-15, 1e-30])
@pytest.mark.parametrize(("n", "seed"), [(4, 0), (9, 1), (16, 2)])
def test_a_class_left_rarely_matches_exact_rational_arithmetic(n, seed, eps):
    """Where I - P_UU is singular to rounding, the answer is still the exact one (the old
    absolute residual check let the LU's 0.03 stand for 0.48 at 1e-15)."""
    prod, policy = _lingering_product(n, eps, seed, with_bad=True)
    assert task_performance(prod, policy)[1] == pytest.approx(
        _exact_reach(prod, policy), rel=1e-9, abs=1e-12
    )


@pytest.mark.parametrize("eps", [1e-9, 1e-12, 1e-20])
def test_without_a_failure_state_a_lingering_policy_still_finishes(eps):
    """No failure state: every policy with full support finishes, L_phi = 1 exactly."""
    prod, policy = _lingering_product(30, eps, 3, with_bad=False)
    y, l_phi = task_performance(prod, policy)
    assert l_phi == pytest.approx(1.0, abs=1e-10)
    assert y.min() == pytest.approx(1.0, abs=1e-10)


def test_the_certificate_refuses_an_lu_answer_with_a_tiny_residual():
    """x = 0 has residual eps on a ring left with probability eps; it must not pass."""
    import scipy.sparse as sp

    from irl.evaluation import _Block

    n, eps = 5, 1e-13
    block = _Block(sp.csr_matrix(np.roll(np.eye(n), 1, axis=1) * (1 - eps)), np.full(n, eps))
    assert not block.certified(block.exit, np.zeros(n))
    # what the block does certify there is the true answer (every state leaves: y = 1)
    np.testing.assert_allclose(block.solve(block.exit), np.ones(n), rtol=1e-9)
    # a well-conditioned system passes with the LU's own answer
    block = _Block(sp.csr_matrix(np.roll(np.eye(n), 1, axis=1) * 0.5), np.full(n, 0.5))
    np.testing.assert_allclose(block.solve(block.exit), np.ones(n), rtol=1e-14)


@pytest.mark.parametrize("eps", [1e-8, 1e-12, 1e-14])
def test_refined_lu_answers_are_certified_on_a_class_left_rarely(eps):
    """A strongly connected class of 200 states left w.p. eps from every state: the plain
    LU answer fails the proof, four stable refinements pass it, and the answer is the
    exact one (every state leaves, so y = 1)."""
    import scipy.sparse as sp

    import irl.evaluation as ev

    n = 200
    jump = sp.random(n, n, density=0.03, random_state=1, format="csr")
    jump.setdiag(0)
    jump.eliminate_zeros()
    jump = jump + sp.csr_matrix(np.roll(np.eye(n), 1, axis=1))  # a ring: one class
    jump = sp.csr_matrix(jump.multiply(1 / np.asarray(jump.sum(axis=1))).multiply(1 - eps))
    block = ev._Block(jump, np.full(n, eps))
    answer = block.solve(np.full(n, eps))
    assert answer is not None
    np.testing.assert_allclose(answer, np.ones(n), rtol=1e-9)
    plain = block.lu.solve(np.full(n, eps))
    assert not block.certified(np.full(n, eps), plain)


def _ring(n: int, eps: float):
    """A ring of n cells; action 0 moves on, action 1 goes to the goal. Policy: go w.p. eps."""
    from automata import DFA, TRUE, FiniteMDP, Guard

    g = Guard.atom("g")
    eventually_g = DFA(("g",), False, (((g, 1), (~g, 0)), ((TRUE, 1),)), frozenset({1}))
    P = np.zeros((n + 1, 2, n + 1))
    for s in range(n):
        P[s, 0, (s + 1) % n] = P[s, 1, n] = 1.0
    P[n, :, n] = 1.0
    prod = product(FiniteMDP.from_dense(P, np.eye(n + 1)[0], [set()] * n + [{"g"}]), eventually_g)
    return prod, np.tile([1 - eps, eps], (prod.num_states, 1))


@pytest.mark.parametrize("eps", [0.5, 1e-3, 1e-12, 1e-20])
def test_expected_steps_of_a_geometric_exit(eps):
    """Leaving w.p. eps per step: L_phi = 1, success within k steps 1 - (1-eps)^k, E[T] = 1/eps."""
    from irl.evaluation import expected_steps_to_success, success_within

    prod, policy = _ring(7, eps)
    assert task_performance(prod, policy)[1] == pytest.approx(1.0)
    assert expected_steps_to_success(prod, policy) == pytest.approx(1 / eps, rel=1e-9)
    for k in (0, 1, 5, 40):
        assert success_within(prod, policy, k) == pytest.approx(-np.expm1(k * np.log1p(-eps)))


def test_expected_steps_given_success_on_a_gamblers_walk():
    """Corridor bad=0 … goal=6 from cell 3, fair walk: E[T | goal] = (36 - 9) / 3 = 9.

    For the fair walk on 0..N started at k, E[T | hit N first] = (N² − k²) / 3.
    """
    from automata import FiniteMDP
    from irl.evaluation import expected_steps_to_success

    n = 7
    moves = np.zeros((n, 2, n))
    for s in range(n):
        moves[s, 0, max(s - 1, 0)] = moves[s, 1, min(s + 1, n - 1)] = 1.0
    labels = [{"bad"}] + [set()] * (n - 2) + [{"goal"}]
    prod = product(FiniteMDP.from_dense(moves, np.eye(n)[3], labels), _goal_or_bad())
    fair = np.full((prod.num_states, 2), 0.5)
    assert task_performance(prod, fair)[1] == pytest.approx(0.5)
    assert expected_steps_to_success(prod, fair) == pytest.approx((36 - 9) / 3)
    never = np.tile([1.0, 0.0], (prod.num_states, 1))
    assert expected_steps_to_success(prod, never) == float("inf")


def test_success_within_approaches_l_phi_and_checks_its_horizon():
    from irl.evaluation import success_within

    for seed in range(3):
        prod, policy = _lingering_product(6, 0.3, seed, with_bad=True)
        exact = task_performance(prod, policy)[1]
        values = [success_within(prod, policy, k) for k in (0, 10, 100, 3000)]
        assert values == sorted(values) and values[0] == 0.0
        assert values[-1] == pytest.approx(exact, abs=1e-9)
    for bad in (-1, 2.5, True):
        with pytest.raises(ValueError, match="nonnegative integer"):
            success_within(prod, policy, bad)


def test_greedy_policy_takes_the_best_action_and_splits_ties():
    from irl.evaluation import greedy_policy

    got = greedy_policy(np.array([[0.2, 0.5, 0.3], [0.4, 0.2, 0.4], [1.0, 0.0, 0.0]]))
    np.testing.assert_array_equal(got, [[0, 1, 0], [0.5, 0, 0.5], [1, 0, 0]])


def test_score_policy_sees_dawdling_that_l_phi_does_not():
    from irl.evaluation import score_policy

    prod, dawdle = _ring(5, 1e-9)
    scores = score_policy(prod, dawdle, horizon=50)
    assert scores.l_phi == pytest.approx(1.0)
    assert scores.within_horizon < 1e-6
    assert scores.greedy_l_phi == 0.0  # the greedy policy never leaves the ring
    assert scores.expected_steps == pytest.approx(1e9, rel=1e-6)
    assert scores.to_json()["horizon"] == 50


def test_the_split_of_a_block_is_its_classes_downstream_first() -> None:
    """A hand-drawn chain: 0 → {1 ⇄ 2} → 3 → 4 → {5 ⇄ 6}. Each class of several states
    alone, the run of single states 3, 4 together (triangular), downstream first."""
    from irl.evaluation import _downstream_first

    edges = [(0, 1), (1, 2), (2, 1), (2, 3), (3, 4), (4, 5), (5, 6), (6, 5)]
    rows, cols = zip(*edges, strict=True)
    jump = sp.csr_matrix((np.full(len(edges), 0.5), (rows, cols)), shape=(7, 7))
    groups = [sorted(g.tolist()) for g in _downstream_first(jump, min_block=2)]
    assert groups == [[5, 6], [3, 4], [1, 2], [0]]


@given(st.integers(2, 40), st.floats(0.02, 0.3), st.integers(0, 2**31 - 1))
@settings(max_examples=60, deadline=None)
def test_the_split_agrees_with_networkx_classes(n: int, density: float, seed: int) -> None:
    """On random graphs: the groups partition the states; a group of several states is
    one strongly connected class (networkx's, an independent algorithm) or a set of
    single-state classes; every edge leaving a group leads to a group listed before it."""
    import networkx as nx

    from irl.evaluation import _downstream_first

    rng = np.random.default_rng(seed)
    dense = (rng.random((n, n)) < density) * 0.1
    jump = sp.csr_matrix(dense)
    groups = _downstream_first(jump, min_block=2)
    position = np.empty(n, dtype=int)
    for i, group in enumerate(groups):
        position[group] = i
    assert sorted(np.concatenate(groups).tolist()) == list(range(n))
    classes = [frozenset(c) for c in nx.strongly_connected_components(nx.DiGraph(dense > 0))]
    singles = {next(iter(c)) for c in classes if len(c) == 1}
    for group in groups:
        members = frozenset(group.tolist())
        assert members in classes or members <= singles, members
    src, dst = jump.nonzero()
    assert np.all(position[dst] <= position[src])

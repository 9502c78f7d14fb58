"""TODIRL and the memoryless MaxEnt IRL baseline, end to end on a small task grid."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from irl import (
    TODIRL,
    MaxEntIRL,
    sample_demonstrations,
    soft_value_iteration,
    task_performance,
)
from irl.models import LayoutError

from ._grid import expert_reward, task_grid, task_product
from ._tiny import chain

GAMMA = 0.9


@pytest.fixture(scope="module")
def setting():
    """5×5 grid, task "O1 then O2, never OB", expert = MaxEnt policy of a known reward."""
    prod = task_product(5, gamma=GAMMA)
    r, terminal = expert_reward(prod, step=-1.0, success=10.0, failure=-10.0)
    _, _, pi = soft_value_iteration(prod, r, GAMMA, terminal=terminal)
    demos = sample_demonstrations(prod, pi, 200, horizon=60, seed=0)
    _, expert_lphi = task_performance(prod, pi)
    return prod, demos, expert_lphi, pi


@pytest.fixture(scope="module")
def fitted(setting):
    prod, demos, _, _ = setting
    model = TODIRL(gamma=GAMMA, seed=0, lr=0.01, eval_every=40, progress=False)
    history = model.fit(prod, demos, iterations=80)
    return model, history


def test_fit_reaches_the_experts_task_performance(setting, fitted):
    prod, demos, expert_lphi, expert = setting
    model, history = fitted
    assert expert_lphi > 0.99  # the expert does the task
    # stated bound: the learned MaxEnt policy's L_φ is within 0.02 of the expert's
    y, learned = model.task_performance(prod)
    np.testing.assert_allclose(y, task_performance(prod, model.policy(prod))[0], atol=1e-9)
    assert learned >= expert_lphi - 0.02
    assert history.l_phi[-1] == (80, pytest.approx(learned, abs=1e-9))
    # the likelihood reaches that of the policy that drew the demonstrations, to 10^-4
    # nats per decision: the expert's reward (a step cost, a success and a failure value:
    # functions of the DFA state) is one the default model expresses, so the maximum
    # likelihood is at least the expert's
    counts = demos.counts(prod)
    taken = counts > 0
    expert_ll = float((counts[taken] * np.log(expert[taken])).sum())
    assert history.log_likelihood[-1] >= expert_ll - 1e-4 * counts.sum()
    assert history.log_likelihood[0] < expert_ll - 0.01 * counts.sum()  # it had to climb


def test_history_records_every_step(fitted):
    _, history = fitted
    assert history.steps == 80
    assert len(history.wall_time) == len(history.vi_iterations) == 80
    assert np.all(np.diff(history.wall_time) > 0)
    assert [s for s, _ in history.l_phi] == [40, 80]
    assert not history.stopped_early


def test_reward_policy_and_greedy_policy_shapes(setting, fitted):
    prod, _, _, _ = setting
    model, _ = fitted
    n, a = prod.num_states, prod.num_actions
    assert model.reward(prod).shape == (n, a)
    soft = model.policy(prod)
    greedy = model.policy(prod, kind="greedy")
    np.testing.assert_allclose(soft.sum(1), 1.0)
    np.testing.assert_allclose(greedy.sum(1), 1.0)
    live = ~prod.absorbing
    # the greedy policy puts all its mass on the best actions of its Q
    assert set(np.unique(np.round(greedy[live].max(1), 6))) <= {1.0, 0.5, 1 / 3, 0.25}
    # the learned terminal reward tells success from failure
    term = model.terminal_reward(prod)
    assert term[prod.success].min() > term[prod.failure].max()
    with pytest.raises(ValueError, match="kind must be 'soft' or 'greedy'"):
        model.policy(prod, kind="hard")


def test_policy_transfers_to_a_new_mdp_with_the_same_layout(setting, fitted):
    """On another grid (new colours and size) the policy is the MaxEnt policy of the reward
    read there — whatever product was asked for in between — and it does the task as well
    as that grid's own expert, to the bound the training grid is held to."""
    prod = setting[0]
    model, _ = fitted
    other = task_product(6, seed=3, gamma=GAMMA)
    r, terminal = model.reward(other), model.terminal_reward(other)
    _, _, reference = soft_value_iteration(other, r, GAMMA, terminal=terminal)
    first = model.policy(other)
    model.policy(prod)  # the training product's session must not leak into the other's
    np.testing.assert_allclose(first, reference, atol=1e-9)
    np.testing.assert_allclose(model.policy(other), reference, atol=1e-9)
    r_expert, t_expert = expert_reward(other, step=-1.0, success=10.0, failure=-10.0)
    _, _, expert = soft_value_iteration(other, r_expert, GAMMA, terminal=t_expert)
    _, expert_lphi = task_performance(other, expert)
    _, uniform_lphi = task_performance(other, np.full_like(first, 0.25))
    assert uniform_lphi < 0.5 < expert_lphi  # the grid is not one where anything succeeds
    assert task_performance(other, first)[1] >= expert_lphi - 0.02


def test_policy_on_a_product_it_cannot_read_fails_clearly(fitted):
    from automata.dfa import DFA
    from automata.product_mdp import product

    model, _ = fitted
    mdp = task_grid(5, gamma=GAMMA)
    other_dfa = DFA.from_table(
        [{"O2": 1, "OB": 3, "else": 0}, {"O1": 2, "OB": 3, "else": 1}, {"else": 2}, {"else": 3}],
        accepting=[2],
        atoms=["O1", "O2", "OB"],
        exclusive=True,
    )
    with pytest.raises(LayoutError, match="not the one this TODIRL was trained on"):
        model.policy(product(mdp, other_dfa))
    with pytest.raises(LayoutError, match="features have dimension 3, this TODIRL reads 45"):
        model.reward(chain(4))


def test_memoryless_baseline_ignores_the_dfa_state(setting):
    prod, demos, _, _ = setting
    model = MaxEntIRL(gamma=GAMMA, seed=0, lr=0.01, eval_every=0, progress=False)
    history = model.fit(prod, demos, iterations=20)
    assert history.log_likelihood[-1] > history.log_likelihood[0]
    pi = model.policy(prod)
    assert pi.shape == (prod.num_states, prod.num_actions)
    # the same MDP state gets the same action distribution in every DFA state
    s = prod.states[:, 0]
    for cell in np.unique(s):
        rows = pi[s == cell]
        np.testing.assert_allclose(rows, np.broadcast_to(rows[0], rows.shape), atol=1e-12)
    # its reward has no DFA-state input: the rewards of (s, q) and (s, q') agree
    r = model.reward(prod)
    for cell in np.unique(s):
        rows = r[s == cell]
        np.testing.assert_allclose(rows, np.broadcast_to(rows[0], rows.shape))
    assert model.layout.num_dfa_states == 0


def test_log_likelihood_increases_monotonically_for_small_plain_gradient_steps(setting):
    prod, demos, _, _ = setting
    # the seed's network: the default's stage levels (scaled for Adam) take plain
    # gradient steps c² = 900 times larger, so 0.05 is no small step for them
    model = TODIRL(
        "seed", gamma=GAMMA, seed=1, optimizer="sgd", lr=0.05, eval_every=0, progress=False
    )
    history = model.fit(prod, demos, iterations=12)
    assert np.all(np.diff(history.log_likelihood) > 0)


def test_fit_is_deterministic_under_a_seed(setting):
    prod, demos, _, _ = setting
    rewards = []
    for _ in range(2):
        model = TODIRL(gamma=GAMMA, seed=7, lr=0.01, eval_every=0, progress=False)
        model.fit(prod, demos, iterations=3)
        rewards.append(model.reward(prod))
    np.testing.assert_array_equal(rewards[0], rewards[1])
    other = TODIRL(gamma=GAMMA, seed=8, eval_every=0, progress=False)
    other.fit(prod, demos, iterations=3)
    assert not np.allclose(other.reward(prod), rewards[0])


def test_early_stop_on_tolerance(setting):
    prod, demos, _, _ = setting
    model = TODIRL(gamma=GAMMA, lr=1e-6, early_stop_tol=1e-3, eval_every=0, progress=False)
    history = model.fit(prod, demos, iterations=50)
    assert history.stopped_early and history.steps == 2


def test_a_custom_reward_model_is_used(setting):
    prod, demos, _, _ = setting
    linear = torch.nn.Linear(45 + 4 + 4, 1).double()
    model = TODIRL(reward_model=linear, gamma=GAMMA, eval_every=0, progress=False)
    before = linear.weight.detach().clone()
    model.fit(prod, demos, iterations=2)
    assert model.model is linear and not torch.equal(before, linear.weight)


class _ActionFree(torch.nn.Module):
    """An MLP on the state part only; ``reads_action`` is set per instance in the test."""

    def __init__(self, width: int, num_actions: int, reads_action: bool) -> None:
        super().__init__()
        torch.manual_seed(5)
        self.state_width = width - num_actions
        self.net = torch.nn.Sequential(
            torch.nn.Linear(self.state_width, 16), torch.nn.Tanh(), torch.nn.Linear(16, 1)
        )
        self.reads_action = reads_action

    def forward(self, x):
        return self.net(x[:, : self.state_width]).squeeze(-1)


@pytest.mark.parametrize("chunked", [False, True])
def test_an_action_free_model_runs_once_per_state_with_the_same_result(
    setting, chunked, monkeypatch
):
    import irl.todirl

    prod, demos, _, _ = setting
    if chunked:  # no graph over all rows; forward and backward in blocks of 5 rows
        monkeypatch.setattr(irl.todirl, "CHUNK_ROWS", 7)
        monkeypatch.setattr(irl.todirl, "BLOCK_ROWS", 5)
    results = []
    for reads_action in (True, False):
        net = _ActionFree(53, 4, reads_action)
        rows = []
        forward = net.forward

        def counting(x, forward=forward, rows=rows):
            rows.append(x.shape[0])
            return forward(x)

        net.forward = counting
        model = TODIRL(
            reward_model=net, gamma=GAMMA, model_dtype="float64", eval_every=0, progress=False
        )
        value, grad = model.log_likelihood_and_gradient(prod, demos)
        history = model.fit(prod, demos, iterations=3)
        results.append((value, grad, history.log_likelihood, model.reward(prod), max(rows)))
    (v1, g1, h1, r1, rows1), (v2, g2, h2, r2, rows2) = results
    if chunked:
        assert rows1 == rows2 == 5
    else:
        assert rows1 == prod.num_states * prod.num_actions and rows2 == prod.num_states
    assert v2 == pytest.approx(v1, rel=1e-12)
    np.testing.assert_allclose(g2, g1, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(h2, h1, rtol=1e-10)
    np.testing.assert_allclose(r2, r1, rtol=1e-10, atol=1e-12)
    assert r2.shape == (prod.num_states, prod.num_actions)


class _NaNAfter(torch.nn.Module):
    """A reward network whose output turns NaN once its bias was stepped."""

    def __init__(self, width: int) -> None:
        super().__init__()
        self.lin = torch.nn.Linear(width, 1)
        self.calls = 0

    def forward(self, x):
        self.calls += 1
        out = self.lin(x).squeeze(-1)
        return out * float("nan") if self.calls > 4 else out  # 2 calls per step + probe


def test_nan_in_training_names_the_step(setting):
    prod, demos, _, _ = setting
    model = TODIRL(reward_model=_NaNAfter(53).double(), gamma=GAMMA, eval_every=0, progress=False)
    with pytest.raises(FloatingPointError, match="step 2: the reward network produced NaN"):
        model.fit(prod, demos, iterations=5)


class _NaNGradient(torch.nn.Module):
    """A finite reward whose gradient in ``kink`` is NaN (0 · ∞ through sqrt at 0)."""

    def __init__(self, width: int) -> None:
        super().__init__()
        self.lin = torch.nn.Linear(width, 1)
        self.kink = torch.nn.Parameter(torch.zeros(()))

    def forward(self, x):
        out = self.lin(x).squeeze(-1)
        return out + torch.where(torch.tensor(True), 0.0, torch.sqrt(self.kink))


def test_all_finite_is_exact_where_the_sum_is_not():
    from irl.todirl import _all_finite

    big = torch.tensor([3e38, 3e38, -1.0], dtype=torch.float32)  # the sum overflows
    assert _all_finite(big) and _all_finite(torch.zeros(0))
    for bad in (float("nan"), float("inf"), -float("inf")):
        assert not _all_finite(torch.tensor([1.0, bad, 2.0]))
    assert not _all_finite(torch.tensor([float("inf"), -float("inf")], dtype=torch.float64))


def test_nan_gradient_names_the_step_and_the_parameter(setting):
    prod, demos, _, _ = setting
    model = TODIRL(
        reward_model=_NaNGradient(53).double(), gamma=GAMMA, eval_every=0, progress=False
    )
    with pytest.raises(FloatingPointError, match="step 1: the gradient of 'kink' has NaN or inf"):
        model.fit(prod, demos, iterations=3)


@pytest.mark.parametrize(
    ("demos", "message"),
    [
        (np.ones((3, 3)), r"demonstration counts have shape \(3, 3\)"),
        ("many", "demonstrations must be Demonstrations or an"),
        (None, "demonstration counts have shape"),
    ],
    ids=["shape", "not-numeric", "none"],
)
def test_bad_demonstrations_are_a_clear_error(setting, demos, message):
    prod, _, _, _ = setting
    with pytest.raises(ValueError, match=message):
        TODIRL(progress=False).fit(prod, demos, iterations=1)


def test_negative_counts_and_unknown_options_are_errors(setting):
    prod, _, _, _ = setting
    counts = -np.ones((prod.num_states, prod.num_actions))
    with pytest.raises(ValueError, match="finite and non-negative"):
        TODIRL(progress=False).fit(prod, counts, iterations=1)
    with pytest.raises(TypeError, match=r"unknown option\(s\) \['learning_rate'\]"):
        TODIRL(learning_rate=0.1)
    with pytest.raises(ValueError, match="gamma must be in"):
        TODIRL(gamma=1.0)
    with pytest.raises(RuntimeError, match="not fitted"):
        TODIRL().policy(prod)

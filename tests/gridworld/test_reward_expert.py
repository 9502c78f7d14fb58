"""Ground-truth reward, the soft expert (L_φ ≈ 1 on training and test grids), pictures."""

from __future__ import annotations

import numpy as np
import pytest

import irl
from automata import product
from gridworld.draw import draw_grid
from gridworld.layouts import random_test_grid, training_grid
from gridworld.tasks import load_tasks, reference_dfa
from irl.ground_truth import (
    StageCostReward,
    distance_to_acceptance,
    expert_demonstrations,
    expert_policy,
)


@pytest.fixture(scope="module")
def tasks() -> dict:
    return load_tasks()


@pytest.fixture(scope="module")
def train_product(tasks: dict):
    return product(training_grid().to_mdp(gamma=0.95), tasks["complete"])


def test_compiled_tasks_have_the_seeds_shape(tasks: dict) -> None:
    complete, incomplete = tasks["complete"].dfa, tasks["incomplete"].dfa
    assert complete.num_states == 5 and len(complete.traps) == 1
    assert incomplete.num_states == 4 and not incomplete.traps
    # the stages: 3, 2, 1 objects to go, 0 on acceptance, inf on the trap
    assert sorted(distance_to_acceptance(complete)) == [0, 1, 2, 3, np.inf]
    assert sorted(distance_to_acceptance(incomplete)) == [0, 1, 2, 3]
    # the hand-built incomplete DFA accepts the same traces (exclusive letters)
    ref = reference_dfa(complete=False)
    rng = np.random.default_rng(0)
    letters = [None, "O1", "O2", "O3", "OB"]
    for _ in range(300):
        trace = [letters[i] for i in rng.integers(0, 5, size=int(rng.integers(1, 9)))]
        assert incomplete.accepts(trace) == ref.accepts(trace), trace


def test_reward_arrays(train_product) -> None:
    p = train_product
    reward, terminal = StageCostReward(beta=2.0).arrays(p, 0.9)
    assert reward.shape == (p.num_states, 4) and terminal.shape == (p.num_states,)
    dist = distance_to_acceptance(p.dfa)
    q = p.states[:, 1]
    live = ~p.absorbing
    np.testing.assert_allclose(reward[live], -2.0 * dist[q[live]][:, None] * np.ones((1, 4)))
    assert (reward[p.absorbing] == 0).all()
    assert (terminal[p.success] == 0).all()
    # F = (1 + max d) / (1 - gamma) = 4 / 0.1 = 40, scaled by beta
    np.testing.assert_allclose(terminal[p.failure], -2.0 * 40)
    assert (terminal[live] == 0).all()
    with pytest.raises(ValueError, match="beta"):
        StageCostReward(beta=0)


def test_expert_does_the_task(tasks: dict, train_product) -> None:
    """The soft expert's L_φ is ≈ 1 on the training grid and on test grids."""
    grids = [random_test_grid(s) for s in (10_000, 10_001)]
    products = [train_product] + [product(g.to_mdp(), tasks["complete"]) for g in grids]
    for p in products:
        _, l_phi = irl.task_performance(p, expert_policy(p))
        assert l_phi > 0.999


def test_expert_demonstrations_are_seeded_and_succeed(train_product, tmp_path) -> None:
    demos = expert_demonstrations(train_product, 20, seed=3)
    again = expert_demonstrations(train_product, 20, seed=3)
    other = expert_demonstrations(train_product, 20, seed=4)
    assert len(demos) == 20
    for a, b in zip(demos.actions, again.actions, strict=True):
        np.testing.assert_array_equal(a, b)
    assert any(
        len(a) != len(b) or (a != b).any()
        for a, b in zip(demos.actions, other.actions, strict=True)
    )
    accepting = next(iter(train_product.dfa.accepting))
    # every demonstration ends in the accepting DFA state, well before the horizon
    assert all(q[-1] == accepting for q in demos.dfa_states)
    assert max(len(a) for a in demos.actions) < 150
    path = demos.save(tmp_path / "demos.npz")
    loaded = irl.Demonstrations.load(path)
    np.testing.assert_array_equal(loaded.mdp_states[0], demos.mdp_states[0])


def test_draw_grid_writes_a_png(tmp_path) -> None:
    grid = training_grid()
    path = draw_grid(
        grid, tmp_path / "sub" / "grid.png", title="t", trajectories=[[0, 1, 13], [5, 6]]
    )
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000
    assert list(tmp_path.joinpath("sub").iterdir()) == [path]  # no temporary file left

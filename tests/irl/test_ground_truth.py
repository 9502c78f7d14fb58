"""The stage-cost ground truth on a product that is not the seed's grid-world."""

from __future__ import annotations

import numpy as np
import pytest

import irl
from irl.ground_truth import (
    StageCostReward,
    distance_to_acceptance,
    expert_demonstrations,
    expert_policy,
)

from ._grid import task_product, two_object_dfa


def test_distance_to_acceptance_counts_the_stages_to_go() -> None:
    # q0 -O1-> q1 -O2-> q2 (accepting); q3 is the trap
    np.testing.assert_array_equal(distance_to_acceptance(two_object_dfa()), [2, 1, 0, np.inf])


def test_stage_costs_and_terminal_rewards_by_hand() -> None:
    prod = task_product(5, gamma=0.8)
    reward, terminal = StageCostReward(beta=5.0).arrays(prod)
    q = prod.states[:, 1]
    live = ~prod.absorbing
    expected = np.select([q == 0, q == 1], [-10.0, -5.0], 0.0)  # −β·d(q): d = 2, 1
    np.testing.assert_array_equal(reward, np.where(live, expected, 0.0)[:, None] * np.ones(4))
    # failure F = (1 + max d) / (1 − γ) = 3 / 0.2 = 15, times β
    np.testing.assert_allclose(terminal[prod.failure], -75.0)
    assert (terminal[~prod.failure] == 0).all()
    _, fixed = StageCostReward(beta=2.0, failure=4.0).arrays(prod)
    np.testing.assert_array_equal(fixed[prod.failure], -8.0)
    with pytest.raises(ValueError, match="failure"):
        StageCostReward(failure=-1.0)


def test_the_expert_finishes_the_task_and_its_demonstrations_are_seeded() -> None:
    prod = task_product(5, gamma=0.9)
    policy = expert_policy(prod, StageCostReward(beta=3.0))
    assert irl.task_performance(prod, policy)[1] > 0.99
    demos = expert_demonstrations(prod, 10, seed=1, horizon=100)
    again = expert_demonstrations(prod, 10, seed=1, horizon=100)
    for a, b in zip(demos.actions, again.actions, strict=True):
        np.testing.assert_array_equal(a, b)
    assert all(q[-1] == 2 for q in demos.dfa_states)  # every one reaches acceptance
    with pytest.raises(ValueError, match="positive"):
        expert_demonstrations(prod, 0, seed=1)

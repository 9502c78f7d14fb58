"""Carrying policies and demonstrations between the complete and incomplete task products."""

from __future__ import annotations

import numpy as np
import pytest

import irl
from automata import product
from gridworld.evaluation import (
    dfa_state_map,
    mean_ci95,
    relabel_demonstrations,
    transfer_policy,
)
from gridworld.layouts import training_grid
from gridworld.tasks import load_tasks, reference_dfa
from irl.ground_truth import expert_demonstrations, expert_policy


@pytest.fixture(scope="module")
def setting():
    tasks = load_tasks()
    mdp = training_grid().to_mdp()
    return tasks, mdp, product(mdp, tasks["complete"]), product(mdp, tasks["incomplete"])


def test_dfa_state_map_pairs_the_stages() -> None:
    complete, incomplete = reference_dfa(complete=True), reference_dfa(complete=False)
    # hand-built: the same numbering for q0..q3; the trap qf = 4 is left out
    assert dfa_state_map(complete, incomplete) == {0: 0, 1: 1, 2: 2, 3: 3}
    # the other way round, incomplete q1 pairs with complete q1 and with the trap: ambiguous
    with pytest.raises(ValueError, match="pairs with states"):
        dfa_state_map(incomplete, complete)


def test_transfer_keeps_the_policy_and_its_performance(setting) -> None:
    _, _, complete, incomplete = setting
    policy = expert_policy(incomplete)
    moved = transfer_policy(policy, incomplete, complete)
    mapping = dfa_state_map(complete.dfa, incomplete.dfa)
    for x in np.flatnonzero(~complete.absorbing)[:50]:
        s, q = complete.states[x]
        np.testing.assert_array_equal(moved[x], policy[incomplete.index_of(s, mapping[q])])
    # judged on the complete task, obstacles now fail: the same behaviour can only do worse
    _, l_incomplete = irl.task_performance(incomplete, policy)
    _, l_moved = irl.task_performance(complete, moved)
    assert l_moved <= l_incomplete + 1e-9
    # the expert of the incomplete task's reward (no obstacle penalty) does its own task
    # but walks through obstacles, so the complete task mostly fails
    assert l_incomplete > 0.999 and l_moved < 0.5


def test_relabel_demonstrations(setting) -> None:
    tasks, mdp, complete, incomplete = setting
    demos = expert_demonstrations(complete, 5, seed=0)
    relabelled = relabel_demonstrations(demos, mdp, tasks["incomplete"])
    dfa = tasks["incomplete"].dfa
    for states, qs in zip(relabelled.mdp_states, relabelled.dfa_states, strict=True):
        q = dfa.initial
        for s, q_t in zip(states, qs, strict=True):
            q = dfa.step(q, tasks["incomplete"].letter(mdp.labels[int(s)]))
            assert q_t == q
    counts = relabelled.counts(incomplete)
    assert counts.sum() == sum(len(a) for a in demos.actions)


def test_mean_ci95() -> None:
    mean, half = mean_ci95([1.0, 2.0, 3.0])
    assert mean == 2.0
    # t(0.975, 2) = 4.3027; sd = 1; n = 3
    assert half == pytest.approx(4.302653 / np.sqrt(3), rel=1e-5)
    assert mean_ci95([0.5]) == (0.5, None)
    with pytest.raises(ValueError):
        mean_ci95([])

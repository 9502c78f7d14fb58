"""One default discount (automata.mdp.DEFAULT_GAMMA) for MDPs, adapters and learners, and
one rule for a discount (automata.mdp.check_gamma)."""

from __future__ import annotations

import inspect
from collections.abc import Callable

import numpy as np
import pytest
import torch

from automata import envs, minigrid, product
from automata.errors import MDPError
from automata.mdp import DEFAULT_GAMMA, FiniteMDP
from irl import TODIRL, MaxEntIRL, soft_value_iteration
from irl.ground_truth import StageCostReward
from tests.automata._cases import a_then_b, four_state_mdp


def _default(fn: Callable[..., object]) -> object:
    return inspect.signature(fn).parameters["gamma"].default


def test_every_default_discount_is_the_one_constant() -> None:
    P = np.zeros((2, 1, 2))
    P[:, 0, 1] = 1.0
    assert FiniteMDP.from_dense(P, initial=[1, 0], labels=[None, "a"]).gamma == DEFAULT_GAMMA
    for fn in (
        FiniteMDP.from_dense,
        FiniteMDP.from_sparse,
        FiniteMDP.from_successors,
        envs.from_gymnasium,
        envs.enumerate_env,
        minigrid.enumerate_minigrid,
    ):
        assert _default(fn) == DEFAULT_GAMMA, fn
    assert TODIRL().gamma == MaxEntIRL().gamma == DEFAULT_GAMMA


def _holders() -> dict[str, Callable[[object], object]]:
    """Everything that takes a γ, each called with the γ given."""
    P = np.zeros((2, 1, 2))
    P[:, 0, 1] = 1.0
    prod = product(four_state_mdp(), a_then_b())
    reward = torch.zeros(prod.num_states, prod.num_actions, dtype=torch.float64)
    return {
        "FiniteMDP": lambda g: FiniteMDP.from_dense(P, initial=[1, 0], labels=[None, "a"], gamma=g),
        "TODIRL": lambda g: TODIRL(gamma=g),
        "MaxEntIRL": lambda g: MaxEntIRL(gamma=g),
        "soft_value_iteration": lambda g: soft_value_iteration(prod, reward, g),
        "StageCostReward": lambda g: StageCostReward().arrays(prod, gamma=g),
    }


@pytest.mark.parametrize("holder", list(_holders()))
@pytest.mark.parametrize("gamma", [1.0, -0.5, float("nan"), "0.9"])
def test_every_holder_of_a_discount_refuses_it_alike(holder: str, gamma: object) -> None:
    """One rule, γ in [0, 1), and one error (automata.mdp.check_gamma, an MDPError) for
    the MDP, the solvers, the learners and the ground truth."""
    with pytest.raises(MDPError, match=r"gamma must be (a number )?in \[0, 1\)"):
        _holders()[holder](gamma)


@pytest.mark.parametrize("holder", list(_holders()))
def test_a_myopic_discount_is_accepted_everywhere(holder: str) -> None:
    _holders()[holder](0.0)

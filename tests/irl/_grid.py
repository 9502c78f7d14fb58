"""A small task grid for the engine's end-to-end tests (real FiniteMDP and product)."""

from __future__ import annotations

import numpy as np

from automata.dfa import DFA
from automata.mdp import FiniteMDP
from automata.product_mdp import product as make_product
from benchmarks.bench_irl import grid_mdp


def two_object_dfa() -> DFA:
    """O1 then O2, never OB: q0 -O1-> q1 -O2-> q2 (accepting); OB -> q3 (trap)."""
    return DFA.from_table(
        [{"O1": 1, "OB": 3, "else": 0}, {"O2": 2, "OB": 3, "else": 1}, {"else": 2}, {"else": 3}],
        accepting=[2],
        atoms=["O1", "O2", "OB"],
        exclusive=True,
    )


def task_grid(
    side: int = 5, *, seed: int = 0, objects: dict[str, list[int]] | None = None, gamma: float = 0.9
) -> FiniteMDP:
    """A side×side deterministic grid (random colours, 3×3 colour features) with objects
    at the given cells (default O1 in the top-right, O2 bottom-left, OB in the middle)."""
    base = grid_mdp(side, side, seed=seed, gamma=gamma)
    if objects is None:
        middle = side * (side // 2) + side // 2
        objects = {"O1": [side - 1], "O2": [side * (side - 1)], "OB": [middle]}
    labels: list[frozenset[str]] = [frozenset()] * base.num_states
    for name, cells in objects.items():
        for c in cells:
            labels[c] = frozenset((name,))
    initial = np.zeros(base.num_states)
    initial[0] = 1.0  # start in the top-left corner
    return FiniteMDP(
        num_states=base.num_states,
        num_actions=4,
        transitions=base.transitions,
        initial=initial,
        labels=tuple(labels),
        gamma=gamma,
        features=base.features,
        feature_shape=base.feature_shape,
    )


def task_product(side: int = 5, **kwargs):
    return make_product(task_grid(side, **kwargs), two_object_dfa())


def expert_reward(prod, *, step: float = -0.3, success: float = 6.0, failure: float = -6.0):
    """Ground truth: a cost per step, terminal rewards on success / failure."""
    r = np.full((prod.num_states, prod.num_actions), step)
    terminal = np.where(prod.success, success, np.where(prod.failure, failure, 0.0))
    return r, terminal

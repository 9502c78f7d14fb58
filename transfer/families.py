"""The transfer suite's environment families, each built by the project.

Every family trains on one layout and tests on held-out layouts drawn from seeds
the training layouts never use. The ground truth is the stage cost of
:class:`irl.ground_truth.StageCostReward` (it depends on the DFA state alone, so it
is the same on every layout); its β is the smallest of 3, 5, … whose soft expert
finishes the task within the demonstrations' horizon on that family (docs/transfer.md).

``quick=True`` gives small versions of the same families for the tests.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from irl.ground_truth import StageCostReward
from transfer.family import Family

__all__ = ["FAMILIES", "families"]

TEST_SEED = 10_000
"""Held-out layout j of a family is drawn from seed ``TEST_SEED + j``."""
TRAIN_SEED = 20_000
"""Training layout i (beyond a family's canonical one) is drawn from ``TRAIN_SEED + i``."""


def gridworld(quick: bool) -> Family:
    """The seed's temporal grid-world: objects O1, O2, O3 and obstacles moved between grids."""
    import automata
    from gridworld.layouts import random_test_grid, training_grid
    from gridworld.tasks import load_tasks

    task = load_tasks()["complete"]
    gamma = 0.95

    def train(i: int):
        grid = training_grid() if i == 0 else random_test_grid(TRAIN_SEED + i)
        return automata.product(grid.to_mdp(3, gamma=gamma), task)

    def test(j: int):
        return automata.product(random_test_grid(TEST_SEED + j).to_mdp(3, gamma=gamma), task)

    return Family(
        name="gridworld",
        description="the seed's 12×12 temporal grid-world, objects and obstacles moved",
        task_text=task.source,
        make_train=train,
        make_test=test,
        truth=StageCostReward(beta=3.0),
        horizon=200,
        demos=20,
        gamma=gamma,
    )


LABELLED_TASK = "!hazard U (a & (!hazard U (b & (!hazard U c))))"


def _labelled(
    name: str, description: str, shape: tuple[int, int], hazards: int, slip: float, horizon: int
) -> Family:
    import automata
    import spec
    from transfer.grids import random_layout

    task = spec.compile(LABELLED_TASK, atoms=["a", "b", "c", "hazard"], exclusive=True)
    gamma = 0.95

    def make(seed: int):
        rng = np.random.default_rng(seed)
        grid = random_layout(rng, shape, ("a", "b", "c"), "hazard", hazards, slip=slip)
        return automata.product(grid.to_mdp(features="window", k=3, gamma=gamma), task)

    return Family(
        name=name,
        description=description,
        task_text=LABELLED_TASK,
        make_train=lambda i: make(TRAIN_SEED + i),
        make_test=lambda j: make(TEST_SEED + j),
        truth=StageCostReward(beta=3.0),
        horizon=horizon,
        demos=20,
        gamma=gamma,
    )


def labelled(quick: bool) -> Family:
    """A deterministic labelled grid: a, then b, then c, never a hazard; labels moved."""
    size = (6, 6) if quick else (10, 10)
    return _labelled(
        "labelled",
        f"{size[0]}×{size[1]} deterministic labelled grid, 3×3 label window, labels moved",
        size,
        hazards=4 if quick else 12,
        slip=0.0,
        horizon=100,
    )


def slippery(quick: bool) -> Family:
    """The same task on a slippery 6×6 grid: a move goes sideways with probability 0.1."""
    return _labelled(
        "slippery",
        "6×6 slippery labelled grid (slip 0.1), 3×3 label window, labels moved",
        (6, 6),
        hazards=3,
        slip=0.1,
        horizon=100,
    )


FAMILIES: dict[str, Callable[[bool], Family]] = {
    "gridworld": gridworld,
    "labelled": labelled,
    "slippery": slippery,
}
"""Every family of the suite by name: ``FAMILIES[name](quick)`` builds it."""


def families(names: list[str] | None = None, *, quick: bool = False) -> list[Family]:
    """The families ``names`` (default all), in the suite's order.

    Raises:
        ValueError: an unknown family name.
    """
    names = list(FAMILIES) if names is None else names
    unknown = [n for n in names if n not in FAMILIES]
    if unknown:
        raise ValueError(f"unknown transfer families {unknown}; expected some of {list(FAMILIES)}")
    return [FAMILIES[n](quick) for n in names]

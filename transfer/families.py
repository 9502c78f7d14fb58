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


DOORKEY_ATOMS = ("carrying_key", "door_open", "at_goal")
DOORKEY_TASK = "F(carrying_key & F(door_open & F at_goal))"
DOORKEY_ACTIONS = (0, 1, 2, 3, 5)
"""MiniGrid's turn left, turn right, forward, pick up and toggle: dropping the key is left
out (with it, a layout of DoorKey-8x8 has 7 540 states instead of 332, all of them
detours)."""


def _minigrid_envs():
    """MiniGrid's environment classes, or an ImportError that names the fix."""
    try:
        import minigrid.envs
    except ImportError as err:
        raise ImportError(
            'the MiniGrid families need MiniGrid: pip install "todirl[minigrid]"'
        ) from err
    return minigrid.envs


def _doorkey(size: int, seed: int, gamma: float):
    import automata
    import spec
    from automata.minigrid import enumerate_minigrid

    env = _minigrid_envs().DoorKeyEnv(size=size)
    mdp = enumerate_minigrid(
        env,
        labels=DOORKEY_ATOMS,
        view=7,
        start="room",
        seed=seed,
        gamma=gamma,
        actions=DOORKEY_ACTIONS,
    )
    task = spec.compile(DOORKEY_TASK, atoms=list(DOORKEY_ATOMS))
    return automata.product(mdp, task)


def _doorkey_family(name: str, description: str, train_size: int, test_size: int) -> Family:
    """DoorKey layouts of ``train_size`` for training, of ``test_size`` held out; a larger
    held-out size is scored within MiniGrid's own step limit of 10 · size² steps."""
    gamma = 0.95
    larger = test_size > train_size
    return Family(
        name=name,
        description=description,
        task_text=DOORKEY_TASK,
        make_train=lambda i: _doorkey(train_size, TRAIN_SEED + i, gamma),
        make_test=lambda j: _doorkey(test_size, TEST_SEED + j, gamma),
        truth=StageCostReward(beta=5.0),
        horizon=200,
        test_horizon=10 * test_size * test_size if larger else None,
        demos=20,
        gamma=gamma,
        size_transfer=larger,
        training=f"doorkey-{train_size}",  # the held-out size does not change the training
    )


def doorkey(quick: bool) -> Family:
    """MiniGrid DoorKey: pick up the key, open the door, reach the goal; layouts by seed."""
    size = 5 if quick else 8
    description = f"MiniGrid DoorKey-{size}x{size}, 7×7 egocentric view, layouts by seed"
    return _doorkey_family("doorkey", description, size, size)


def doorkey_size(quick: bool) -> Family:
    """Size transfer: train on DoorKey-8x8 layouts, test on DoorKey-16x16 ones."""
    small, large = (5, 8) if quick else (8, 16)
    description = f"MiniGrid DoorKey {small}×{small} → {large}×{large} (size transfer)"
    return _doorkey_family("doorkey-size", description, small, large)


def _colours(size: int, seed: int, gamma: float):
    import automata
    import spec
    from automata.minigrid import enumerate_minigrid

    _minigrid_envs()  # the error that names the fix, before minigrid_memory's own
    from automata.minigrid_memory import LABELS, TASK, VisitColoursEnv

    env = VisitColoursEnv(size=size, rooms=2, distractors=2)
    mdp = enumerate_minigrid(
        env, labels=LABELS, view=7, start="room", seed=seed, gamma=gamma, actions=(0, 1, 2)
    )
    # one tile at a time: exclusive atoms, so the stage cost counts the tiles still to visit
    return automata.product(mdp, spec.compile(TASK, atoms=list(LABELS), exclusive=True))


def colours(quick: bool) -> Family:
    """A MiniGrid family whose task needs memory: visit the red, green and blue tiles in
    order, in two rooms where every tile stays visible (the DFA state is not a function
    of the MiniGrid state); tiles, openings and start moved between layouts."""
    from automata.minigrid_memory import TASK

    size = 7 if quick else 9
    gamma = 0.95
    return Family(
        name="colours",
        description=f"MiniGrid {size}×{size}, two rooms: visit red, green, blue in order "
        "(needs memory), tiles moved",
        task_text=TASK,
        make_train=lambda i: _colours(size, TRAIN_SEED + i, gamma),
        make_test=lambda j: _colours(size, TEST_SEED + j, gamma),
        truth=StageCostReward(beta=3.0),
        horizon=200,
        demos=20,
        gamma=gamma,
    )


FAMILIES: dict[str, Callable[[bool], Family]] = {
    "gridworld": gridworld,
    "labelled": labelled,
    "slippery": slippery,
    "doorkey": doorkey,
    "colours": colours,
    "doorkey-size": doorkey_size,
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

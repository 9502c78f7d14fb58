"""The main workflow on an environment of your own: env → demonstrations → TODIRL → a new layout.

A courier on a small grid must pick a parcel up, then deliver it, never stepping
into a puddle. The environment is a plain Gymnasium env that knows nothing of
the task (it does not even remember the pickup: that is the DFA's job). We
enumerate one layout into a finite MDP, compose it with the task, record
demonstrations of an expert, learn a reward with TODIRL's defaults, and plan with
that reward on a layout it has never seen.

Run: ``python examples/transfer_own_env.py`` (needs ``pip install 'todirl[gym]'``).
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

import automata
import irl
import spec
from automata.envs import enumerate_env
from irl.evaluation import score_policy
from irl.ground_truth import StageCostReward, expert_demonstrations, expert_policy

EMPTY, PICKUP, DROPOFF, PUDDLE = range(4)
NAMES = {PICKUP: "pickup", DROPOFF: "dropoff", PUDDLE: "puddle"}
MOVES = ((-1, 0), (1, 0), (0, -1), (0, 1))


class Courier(gym.Env):
    """A 7×7 grid with one pickup cell, one drop-off cell and a few puddles, placed
    at random by ``layout``; the agent starts in a random empty cell."""

    action_space = gym.spaces.Discrete(4)

    def __init__(self, layout: int, size: int = 7, puddles: int = 5) -> None:
        rng = np.random.default_rng(layout)
        self.size = size
        self.cells = np.zeros((size, size), dtype=np.int64)
        spots = rng.choice(size * size, size=2 + puddles, replace=False)
        self.cells.flat[spots[0]] = PICKUP
        self.cells.flat[spots[1]] = DROPOFF
        self.cells.flat[spots[2:]] = PUDDLE
        self.observation_space = gym.spaces.Box(0, 1, (4, 3, 3))
        self.pos = (0, 0)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        empty = np.argwhere(self.cells == EMPTY)
        row, col = empty[self.np_random.integers(len(empty))]
        self.pos = (int(row), int(col))
        return self.window(), {}

    def step(self, action: int):
        dr, dc = MOVES[action]
        r, c = self.pos[0] + dr, self.pos[1] + dc
        if 0 <= r < self.size and 0 <= c < self.size:
            self.pos = (r, c)
        return self.window(), 0.0, False, False, {}

    def window(self) -> np.ndarray:
        """The 3×3 cells around the agent, one-hot: channel 0 "outside the grid", channels
        1–3 pickup, drop-off, puddle; an empty cell is all zeros."""
        out = np.zeros((4, 3, 3))
        for i in range(3):
            for j in range(3):
                r, c = self.pos[0] + i - 1, self.pos[1] + j - 1
                if not (0 <= r < self.size and 0 <= c < self.size):
                    out[0, i, j] = 1.0
                elif self.cells[r, c] != EMPTY:
                    out[self.cells[r, c], i, j] = 1.0
        return out


def courier_mdp(layout: int) -> automata.FiniteMDP:
    """One layout as a finite MDP: every cell a start state, labels from the cell types."""
    env = Courier(layout)
    empty = [tuple(int(v) for v in rc) for rc in np.argwhere(env.cells == EMPTY)]

    def set_pos(e: Courier, pos: tuple[int, int]) -> None:
        e.pos = pos

    return enumerate_env(
        env,
        key=lambda e: e.pos,
        restore=set_pos,
        labels=lambda e: NAMES.get(int(e.cells[e.pos])),
        features=lambda e: e.window(),
        feature_shape=(4, 3, 3),
        initial={pos: 1 / len(empty) for pos in empty},
        gamma=0.95,
    )


task = spec.compile(
    "!puddle U (pickup & (!puddle U dropoff))",
    atoms=["pickup", "dropoff", "puddle"],
    exclusive=True,
)
truth = StageCostReward(beta=3.0)  # the expert: soft-optimal for "stages still to go"

train = automata.product(courier_mdp(layout=0), task)
demos = expert_demonstrations(train, 20, seed=0, reward=truth, horizon=60, gamma=0.95)
model = irl.TODIRL(gamma=0.95, seed=0, progress=False)
model.fit(train, demos)

for layout in (1, 2, 3):
    new = automata.product(courier_mdp(layout), task)
    learned = score_policy(new, model.policy(new), horizon=60)
    expert = score_policy(new, expert_policy(new, truth, gamma=0.95), horizon=60)
    print(
        f"layout {layout}: TODIRL success within 60 steps {learned.within_horizon:.3f}, "
        f"L_phi {learned.l_phi:.3f} (expert {expert.within_horizon:.3f})"
    )

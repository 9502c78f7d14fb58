"""The ground-truth reward of the grid-world experiments, over the product S × Q.

Rewards:
    For a non-absorbing product state x = (s, q) and any action a,

        r(x, a) = −β · d(q),

    where d(q) is the number of DFA steps from q to acceptance (the objects still
    to reach: 3 in q0, 2 in q1, 1 in q2). On absorbing states the terminal reward
    is 0 on success (q accepting) and −β · F on failure (q a trap, i.e. an
    obstacle was reached), with F = (1 + max d) / (1 − γ), more than the cost of
    any path — so an obstacle is never worth it. β (the inverse temperature of the
    soft expert, default 3) makes the MaxEnt expert purposeful: with β = 1 the
    soft policy wanders for hundreds of thousands of steps on average.

    The reward is a function of q alone on the states it is defined on, so it is
    trivially "a function of the local neighbourhood and q" as the seed asks;
    obstacles matter through q (the trap). Why this shape (no per-object bonus,
    which a loop on and off the object could farm): ``docs/gridworld.md``.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from typing import Any

import numpy as np


def distance_to_acceptance(dfa: Any) -> np.ndarray:
    """d(q): the fewest DFA transitions from q to an accepting state (inf for traps).

    Args:
        dfa: an ``automata.dfa.DFA`` (``num_states``, ``accepting``, ``targets(q)``).

    Returns:
        float64 array, shape (|Q|,).
    """
    n = dfa.num_states
    predecessors: list[set[int]] = [set() for _ in range(n)]
    for q in range(n):
        for t in dfa.targets(q):
            if t != q:
                predecessors[t].add(q)
    dist = np.full(n, np.inf)
    queue = deque(sorted(dfa.accepting))
    for q in queue:
        dist[q] = 0.0
    while queue:
        q = queue.popleft()
        for p in predecessors[q]:
            if dist[p] == np.inf:
                dist[p] = dist[q] + 1
                queue.append(p)
    return dist


@dataclass(frozen=True, slots=True)
class GroundTruthReward:
    """r(x, a) = −β·d(q) on non-absorbing states; terminal 0 (success), −β·F (failure).

    Attributes:
        beta: inverse temperature β > 0 (scales every reward).
        failure: F, the failure penalty before scaling; None = (1 + max d)/(1 − γ).
    """

    beta: float = 3.0
    failure: float | None = None

    def __post_init__(self) -> None:
        if not self.beta > 0:
            raise ValueError(f"beta must be positive; got {self.beta}")
        if self.failure is not None and not self.failure >= 0:
            raise ValueError(f"failure must be non-negative; got {self.failure}")

    def arrays(self, product: Any, gamma: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """The reward and terminal reward on a product MDP.

        Args:
            product: an ``automata.ProductMDP`` of a grid with the task DFA.
            gamma: discount (default ``product.gamma``), used for the default F.

        Returns:
            ``(reward, terminal)``: float64 arrays of shapes (N, A) — indexed as
            ``reward[x, a]``, 0 on absorbing rows — and (N,).
        """
        gamma = product.gamma if gamma is None else gamma
        if not 0 <= gamma < 1:
            raise ValueError(f"gamma must lie in [0, 1); got {gamma}")
        dist = distance_to_acceptance(product.dfa)
        finite = dist[np.isfinite(dist)]
        penalty = self.failure if self.failure is not None else (1 + finite.max()) / (1 - gamma)
        q = product.states[:, 1]
        d = np.where(np.isfinite(dist[q]), dist[q], 0.0)
        reward = np.where(product.absorbing, 0.0, -self.beta * d)
        reward = np.repeat(reward[:, None], product.num_actions, axis=1)
        terminal = np.where(product.failure, -self.beta * penalty, 0.0)
        return reward, terminal

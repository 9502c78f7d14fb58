"""A stage-cost ground truth for any task product, its soft expert and demonstrations.

Rewards:
    For a non-absorbing product state x = (s, q) and any action a,

        r(x, a) = −β · d(q),

    where d(q) is the number of DFA steps from q to acceptance (the stages still
    to go). On absorbing states the terminal reward is 0 on success (q accepting)
    and −β · F on failure (q a trap), with F = (1 + max d) / (1 − γ), more than
    the cost of any path — so failing never pays. β is the inverse temperature of
    the soft expert: the larger, the more purposeful (β = 1 on the seed's grid-world
    wanders for hundreds of thousands of steps; β = 3 finishes in about 35).

    The reward depends on q alone, so it is the same on every layout of an
    environment, and every product of the task has the same truth: what the
    learner has to transfer. There is no bonus for *being* on an object: in the
    project's product convention (docs/semantics.md, Semantics 1) the DFA has
    already read the state the agent stands on, so a bonus "on O1 in stage q1"
    could be farmed by stepping off and back on; decreasing stage costs reward
    progress exactly once, with no loop to exploit.

This module needs torch only through :func:`irl.soft_value_iteration` (the expert).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from typing import Any

import numpy as np

from automata.mdp import check_gamma

__all__ = ["StageCostReward", "distance_to_acceptance", "expert_demonstrations", "expert_policy"]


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
class StageCostReward:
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
            product: an ``automata.ProductMDP``.
            gamma: discount (default ``product.gamma``), used for the default F.

        Returns:
            ``(reward, terminal)``: float64 arrays of shapes (N, A) — indexed as
            ``reward[x, a]``, 0 on absorbing rows — and (N,).
        """
        gamma = product.gamma if gamma is None else gamma
        gamma = check_gamma(gamma)
        dist = distance_to_acceptance(product.dfa)
        finite = dist[np.isfinite(dist)]
        penalty = self.failure if self.failure is not None else (1 + finite.max()) / (1 - gamma)
        q = product.states[:, 1]
        d = np.where(np.isfinite(dist[q]), dist[q], 0.0)
        reward = np.where(product.absorbing, 0.0, -self.beta * d)
        reward = np.repeat(reward[:, None], product.num_actions, axis=1)
        terminal = np.where(product.failure, -self.beta * penalty, 0.0)
        return reward, terminal


def expert_policy(
    product: Any, reward: StageCostReward | None = None, *, gamma: float | None = None
) -> np.ndarray:
    """The soft-optimal (MaxEnt) policy of the ground truth on a product MDP.

    Soft value iteration (3.4) on ``reward.arrays(product)`` and the policy (3.5).

    Args:
        product: an ``automata.ProductMDP``.
        reward: the ground truth (default ``StageCostReward()``).
        gamma: discount (default ``product.gamma``).

    Returns:
        The policy, shape (N, A), indexed as ``policy[x, a]``.
    """
    from irl.solvers import soft_value_iteration

    reward = reward if reward is not None else StageCostReward()
    gamma = product.gamma if gamma is None else gamma
    r, terminal = reward.arrays(product, gamma)
    _, _, policy = soft_value_iteration(product, r, gamma, terminal=terminal)
    return policy


def expert_demonstrations(
    product: Any,
    n: int,
    *,
    seed: int,
    reward: StageCostReward | None = None,
    horizon: int = 200,
    gamma: float | None = None,
) -> Any:
    """Sample ``n`` demonstrations of the soft expert (``irl.sample_demonstrations``).

    Args:
        product: the (training) task product.
        n: number of trajectories (start states drawn from ρ).
        seed: random seed of the sampler.
        reward: the ground truth (default ``StageCostReward()``).
        horizon: the longest trajectory (the β = 3 expert on the seed's grid-world
            finishes in about 20–40 steps).
        gamma: discount (default ``product.gamma``).

    Returns:
        ``irl.Demonstrations``.
    """
    from irl.demos import sample_demonstrations

    if n < 1:
        raise ValueError(f"the number of demonstrations must be positive; got {n}")
    policy = expert_policy(product, reward, gamma=gamma)
    return sample_demonstrations(product, policy, n, horizon=horizon, seed=seed)

"""The expert: the MaxEnt (soft) policy of the ground-truth reward, and its demonstrations."""

from __future__ import annotations

from typing import Any

import numpy as np

from gridworld.reward import GroundTruthReward

DEFAULT_HORIZON = 200
"""Longest demonstration; the β = 3 expert finishes in about 20–40 steps on average."""


def expert_policy(
    product: Any, reward: GroundTruthReward | None = None, *, gamma: float | None = None
) -> np.ndarray:
    """The soft-optimal (MaxEnt) policy of the ground-truth reward on a product MDP.

    Soft value iteration (3.4) on ``reward.arrays(product)`` and the policy (3.5).

    Args:
        product: an ``automata.ProductMDP``.
        reward: the ground truth (default ``GroundTruthReward()``).
        gamma: discount (default ``product.gamma``).

    Returns:
        The policy, shape (N, A), indexed as ``policy[x, a]``.
    """
    import irl

    reward = reward if reward is not None else GroundTruthReward()
    gamma = product.gamma if gamma is None else gamma
    r, terminal = reward.arrays(product, gamma)
    _, _, policy = irl.soft_value_iteration(product, r, gamma, terminal=terminal)
    return policy


def expert_demonstrations(
    product: Any,
    n: int,
    *,
    seed: int,
    reward: GroundTruthReward | None = None,
    horizon: int = DEFAULT_HORIZON,
    gamma: float | None = None,
) -> Any:
    """Sample ``n`` demonstrations of the soft expert (``irl.sample_demonstrations``).

    Args:
        product: the product of the (training) grid with the complete task.
        n: number of trajectories (start states drawn from ρ).
        seed: random seed of the sampler.
        reward: the ground truth (default ``GroundTruthReward()``).
        horizon: the longest trajectory.
        gamma: discount (default ``product.gamma``).

    Returns:
        ``irl.Demonstrations``.
    """
    import irl

    if n < 1:
        raise ValueError(f"the number of demonstrations must be positive; got {n}")
    policy = expert_policy(product, reward, gamma=gamma)
    return irl.sample_demonstrations(product, policy, n, horizon=horizon, seed=seed)

"""Reward networks for TODIRL on the grid-world, without the action input.

* :class:`StagewiseRewardMLP` — one MLP per DFA state on obs(s) (the experiments'
  TODIRL): "the agent learns a different reward function at each stage" (seed §3.3.1).
* :class:`StateOnlyRewardMLP` — the seed's single MLP on obs(s) ⊕ onehot(q).

Why no action (``docs/gridworld.md``, "Learners"): with the seed's input
``obs(s) ⊕ onehot(q) ⊕ onehot(a)`` the maximum-likelihood reward is free to
absorb a shaping term γΦ(x') − Φ(x) of the *training* grid (the next cell is
fixed by s and a in a deterministic grid), which reproduces the demonstrations
exactly and transfers badly: on a new grid a self-loop (a move into the border)
collects −(1 − γ)Φ(x) > 0 forever. A reward of the state alone cannot express
action-dependent shaping (deterministic dynamics: Fu et al., AIRL, 2018), and the
ground truth here does not depend on the action either.

This module imports torch: import it only where the model is built.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import torch
from torch import nn


def _mlp(width: int, hidden: Sequence[int], generator: torch.Generator) -> nn.Sequential:
    """Linear/ReLU layers ``width → hidden… → 1``, initialised from ``generator`` (in
    float64, then cast to the engine's ``model_dtype``) with PyTorch's default uniform
    bound 1/√fan_in."""
    layers: list[nn.Module] = []
    for h in (*hidden, 1):
        linear = nn.Linear(width, h, dtype=torch.float64)
        bound = 1.0 / width**0.5
        with torch.no_grad():
            linear.weight.uniform_(-bound, bound, generator=generator)
            linear.bias.uniform_(-bound, bound, generator=generator)
        layers += [linear, nn.ReLU(inplace=True)]
        width = h
    return nn.Sequential(*layers[:-1])


class StateOnlyRewardMLP(nn.Module):
    """The seed's reward MLP on ``obs(s) ⊕ onehot(q)``: the trailing action one-hot is dropped.

    It takes the inputs ``irl.TODIRL`` / ``irl.MaxEntIRL`` build, ``(B, D)`` rows of
    ``features ⊕ [onehot(q)] ⊕ onehot(a)``, and ignores the last ``num_actions``
    columns. The terminal reward of an absorbing state (the engine zeroes the action
    part, docs/semantics.md (3.4)) is therefore the same function of ``obs(s) ⊕ onehot(q)``.

    Args:
        input_dim: D, the full input width the engine builds.
        num_actions: A, the width of the trailing action one-hot.
        hidden: hidden layer widths (default the seed's 80, 80).
        seed: seeds the initialisation (``torch.Generator``), so runs repeat.
    """

    #: the engines evaluate it once per state (irl.models: action-free reward models)
    reads_action = False

    def __init__(
        self, input_dim: int, num_actions: int, hidden: Sequence[int] = (80, 80), *, seed: int = 0
    ) -> None:
        super().__init__()
        if not 0 < num_actions < input_dim:
            raise ValueError(f"need 0 < num_actions < input_dim; got {num_actions}, {input_dim}")
        self.input_dim = int(input_dim)
        self.num_actions = int(num_actions)
        self.hidden = tuple(int(h) for h in hidden)
        generator = torch.Generator().manual_seed(int(seed))
        self.net = _mlp(self.input_dim - self.num_actions, self.hidden, generator)

    def checkpoint_args(self) -> dict[str, Any]:
        """Constructor arguments, saved with a checkpoint so ``irl.TODIRL.load`` rebuilds it."""
        return {
            "input_dim": self.input_dim,
            "num_actions": self.num_actions,
            "hidden": list(self.hidden),
        }

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """(B, D) inputs → (B,) rewards (the last ``num_actions`` columns are ignored)."""
        return self.net(x[..., : self.input_dim - self.num_actions]).squeeze(-1)


class StagewiseRewardMLP(nn.Module):
    """One reward MLP per DFA state: R_θ(s, q) = MLP_q(obs(s)), no action input.

    The seed: "The agent learns a different reward function and thus derives a
    different policy at each stage." Each head is the seed's MLP (2 × 80, ReLU) on
    obs(s); the DFA one-hot selects the head. A window never seen in stage q is
    extrapolated by head q alone, not by what other stages learned about it (with
    one shared MLP, the attraction learned near O3 in the last stage leaked into
    stage q1 on test grids where O1 lies next to O3, and the agent parked there).

    Inputs as the engine builds them, ``obs(s) ⊕ onehot(q) ⊕ onehot(a)``; the
    action part is ignored (see :class:`StateOnlyRewardMLP`), so an absorbing
    state's terminal reward (action zeroed) is ``MLP_q(obs(s))`` too.

    Args:
        input_dim: D = d + |Q| + A.
        num_actions: A.
        num_dfa_states: |Q|, the number of heads.
        hidden: hidden widths of every head.
        seed: seeds the initialisation.
    """

    #: the engines evaluate it once per state (irl.models: action-free reward models)
    reads_action = False

    def __init__(
        self,
        input_dim: int,
        num_actions: int,
        num_dfa_states: int,
        hidden: Sequence[int] = (80, 80),
        *,
        seed: int = 0,
    ) -> None:
        super().__init__()
        feature_dim = int(input_dim) - int(num_dfa_states) - int(num_actions)
        if num_actions < 1 or num_dfa_states < 1 or feature_dim < 1:
            raise ValueError(
                f"need positive feature, DFA and action widths; got input_dim "
                f"{input_dim}, num_dfa_states {num_dfa_states}, "
                f"num_actions {num_actions}"
            )
        self.input_dim = int(input_dim)
        self.num_actions = int(num_actions)
        self.num_dfa_states = int(num_dfa_states)
        self.feature_dim = feature_dim
        self.hidden = tuple(int(h) for h in hidden)
        generator = torch.Generator().manual_seed(int(seed))
        self.heads = nn.ModuleList(
            [_mlp(feature_dim, self.hidden, generator) for _ in range(self.num_dfa_states)]
        )

    def checkpoint_args(self) -> dict[str, Any]:
        """Constructor arguments, saved with a checkpoint so ``irl.TODIRL.load`` rebuilds it."""
        return {
            "input_dim": self.input_dim,
            "num_actions": self.num_actions,
            "num_dfa_states": self.num_dfa_states,
            "hidden": list(self.hidden),
        }

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """(B, D) inputs → (B,) rewards: ``Σ_q onehot(q)_q · MLP_q(obs)``, the head of
        each row's DFA state.

        Each head runs only on the rows that give it a nonzero weight (one in |Q| on
        a product), not on all of them: |Q| times less work than evaluating every
        head everywhere and masking (5× on the grid-world's task).
        """
        batch = x.shape[:-1]
        obs = x[..., : self.feature_dim].reshape(-1, self.feature_dim)
        weights = x[..., self.feature_dim : self.feature_dim + self.num_dfa_states]
        weights = weights.reshape(-1, self.num_dfa_states)
        out = weights.new_zeros(weights.shape[0])
        for k, head in enumerate(self.heads):
            rows = torch.nonzero(weights[:, k]).squeeze(-1)
            if rows.numel():
                part = weights[rows, k] * head(obs[rows]).squeeze(-1)
                out = out.index_add(0, rows, part)
        return out.reshape(batch)


def input_dim(product: Any, *, with_dfa_state: bool = True) -> int:
    """D = d + |Q| + A (TODIRL) or d + A (memoryless) for a product MDP."""
    d = int(product.features.shape[1])
    return d + (int(product.dfa.num_states) if with_dfa_state else 0) + int(product.num_actions)


REWARD_NETWORKS: tuple[str, ...] = ("stagewise", "state", "seed")
"""TODIRL reward networks: a head per DFA state on obs(s) (the experiments' default);
one MLP on obs(s) ⊕ onehot(q); the seed's MLP on obs(s) ⊕ onehot(q) ⊕ onehot(a)."""


def make_todirl(
    product: Any, *, network: str = "stagewise", gamma: float = 0.95, seed: int = 0, **options: Any
) -> Any:
    """A TODIRL learner for ``product`` with one of :data:`REWARD_NETWORKS`."""
    import irl

    if network == "stagewise":
        model: nn.Module | None = StagewiseRewardMLP(
            input_dim(product), product.num_actions, product.dfa.num_states, seed=seed
        )
    elif network == "state":
        model = StateOnlyRewardMLP(input_dim(product), product.num_actions, seed=seed)
    elif network == "seed":
        model = None  # irl's RewardMLP on obs ⊕ q ⊕ a
    else:
        raise ValueError(f"unknown reward network {network!r}; expected one of {REWARD_NETWORKS}")
    return irl.TODIRL(model, gamma=gamma, seed=seed, **options)


def make_memoryless(
    product: Any, *, state_only: bool = True, gamma: float = 0.95, seed: int = 0, **options: Any
) -> Any:
    """The memoryless MaxEnt IRL baseline, with the same reward network (no q input)."""
    import irl

    model = None
    if state_only:
        model = StateOnlyRewardMLP(
            input_dim(product, with_dfa_state=False), product.num_actions, seed=seed
        )
    return irl.MaxEntIRL(model, gamma=gamma, seed=seed, **options)

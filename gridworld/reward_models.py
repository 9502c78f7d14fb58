"""A state-only reward network for TODIRL on the grid-world: R_θ(obs(s), q), no action input.

Why (``docs/gridworld.md``, "Reward input"): with the seed's input
``obs(s) ⊕ onehot(q) ⊕ onehot(a)`` the maximum-likelihood reward is free to
absorb a shaping term γΦ(x') − Φ(x) of the *training* grid (the next cell is
fixed by s and a in a deterministic grid), which reproduces the demonstrations
exactly and transfers badly: on a new grid a self-loop (a move into the border)
collects −(1 − γ)Φ(x) > 0 forever. A reward of the state alone cannot express
action-dependent shaping (deterministic dynamics: Fu et al., AIRL, 2018), and the
ground truth here does not depend on the action either. The network is the
seed's otherwise: 2 hidden layers of 80, ReLU, one output.

This module imports torch: import it only where the model is built.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import torch
from torch import nn


class StateOnlyRewardMLP(nn.Module):
    """The seed's reward MLP on ``obs(s) ⊕ onehot(q)``: the trailing action one-hot is dropped.

    It takes the inputs ``irl.TODIRL`` / ``irl.MaxEntIRL`` build, ``(B, D)`` rows of
    ``features ⊕ [onehot(q)] ⊕ onehot(a)``, and ignores the last ``num_actions``
    columns. The terminal reward of an absorbing state (the engine zeroes the action
    part, DESIGN.md (3.4)) is therefore the same function of ``obs(s) ⊕ onehot(q)``.

    Args:
        input_dim: D, the full input width the engine builds.
        num_actions: A, the width of the trailing action one-hot.
        hidden: hidden layer widths (default the seed's 80, 80).
        seed: seeds the initialisation (``torch.Generator``), so runs repeat.
    """

    def __init__(self, input_dim: int, num_actions: int, hidden: Sequence[int] = (80, 80),
                 *, seed: int = 0) -> None:
        super().__init__()
        if not 0 < num_actions < input_dim:
            raise ValueError(f"need 0 < num_actions < input_dim; got {num_actions}, {input_dim}")
        self.input_dim = int(input_dim)
        self.num_actions = int(num_actions)
        self.hidden = tuple(int(h) for h in hidden)
        generator = torch.Generator().manual_seed(int(seed))
        layers: list[nn.Module] = []
        width = self.input_dim - self.num_actions
        for h in (*self.hidden, 1):
            linear = nn.Linear(width, h, dtype=torch.float64)
            bound = 1.0 / width**0.5  # PyTorch's default uniform bound, drawn from our generator
            with torch.no_grad():
                linear.weight.uniform_(-bound, bound, generator=generator)
                linear.bias.uniform_(-bound, bound, generator=generator)
            layers += [linear, nn.ReLU()]
            width = h
        self.net = nn.Sequential(*layers[:-1])

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """(B, D) inputs → (B,) rewards (the last ``num_actions`` columns are ignored)."""
        return self.net(x[..., : self.input_dim - self.num_actions]).squeeze(-1)


def input_dim(product: Any, *, with_dfa_state: bool = True) -> int:
    """D = d + |Q| + A (TODIRL) or d + A (memoryless) for a product MDP."""
    d = int(product.features.shape[1])
    return d + (int(product.dfa.num_states) if with_dfa_state else 0) + int(product.num_actions)


def make_todirl(product: Any, *, state_only: bool = True, gamma: float = 0.95, seed: int = 0,
                **options: Any) -> Any:
    """A TODIRL learner for ``product``: state-only reward (default) or the seed's R(obs, q, a)."""
    import irl

    model = None
    if state_only:
        model = StateOnlyRewardMLP(input_dim(product), product.num_actions, seed=seed)
    return irl.TODIRL(model, gamma=gamma, seed=seed, **options)


def make_memoryless(product: Any, *, state_only: bool = True, gamma: float = 0.95,
                    seed: int = 0, **options: Any) -> Any:
    """The memoryless MaxEnt IRL baseline, with the same reward network (no q input)."""
    import irl

    model = None
    if state_only:
        model = StateOnlyRewardMLP(input_dim(product, with_dfa_state=False),
                                   product.num_actions, seed=seed)
    return irl.MaxEntIRL(model, gamma=gamma, seed=seed, **options)


def load_todirl(path: Path | str) -> Any:
    """Load a TODIRL checkpoint written by the experiments, whichever reward network it holds.

    A checkpoint of the seed's network loads with ``irl.TODIRL.load(path)`` alone;
    one of :class:`StateOnlyRewardMLP` needs the module to load into, which is
    rebuilt here from the checkpoint's own feature layout and weight shapes.

    Raises:
        irl.checkpoint.CheckpointError: an unreadable checkpoint, or another model kind.
    """
    import irl
    from irl.checkpoint import load_checkpoint
    from irl.models import FeatureLayout

    config, state = load_checkpoint(path, kind=irl.TODIRL.kind)
    if config.get("model", {}).get("class") == "RewardMLP":
        return irl.TODIRL.load(path)
    layout = FeatureLayout.from_json(config["layout"])
    weights = [k for k in state if k.endswith(".weight")]
    hidden = tuple(int(state[k].shape[0]) for k in weights[:-1])
    model = StateOnlyRewardMLP(layout.input_dim, layout.num_actions, hidden)
    return irl.TODIRL.load(path, reward_model=model)

"""Reward models, the feature layout they read, and the behaviour-cloning CNN.

A reward model is any ``torch.nn.Module`` mapping a batch of inputs of shape
(B, D) to B scalars (shape (B,) or (B, 1)). The input of product state
x = (s, q) and action a is ``obs(s) ⊕ onehot(q) ⊕ onehot(a)`` (docs/CONTRACTS.md);
the terminal reward of an absorbing state is the same network with the action
part zeroed (docs/semantics.md (3.4)). The memoryless baseline drops ``onehot(q)``.
A model whose output does not depend on the action part may say so with a
``reads_action = False`` attribute: the engines then evaluate it once per state
(action part zeroed) instead of once per (state, action) pair, A× less work.
The sizes of these parts are a :class:`FeatureLayout`, recorded in checkpoints
and checked against every product the model is applied to.
"""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import torch
from torch import nn

__all__ = [
    "BCNet",
    "FeatureLayout",
    "LayoutError",
    "PairInputs",
    "RewardMLP",
    "dfa_fingerprint",
    "pair_inputs",
    "reward_inputs",
]


class LayoutError(ValueError):
    """A product whose features, DFA or actions do not match what a model was trained on."""


def dfa_fingerprint(dfa: Any) -> str | None:
    """A short, process-independent hash of a DFA's structure (None when there is none).

    Uses ``automata.dfa.fingerprint_key`` (guards written canonically over the
    DFA's atoms), so equal DFAs with the same numbering give equal fingerprints.
    """
    if dfa is None:
        return None
    from automata.dfa import fingerprint_key

    return hashlib.sha256(repr(fingerprint_key(dfa)).encode()).hexdigest()[:16]


@dataclass(frozen=True)
class FeatureLayout:
    """What a model's input is made of.

    Attributes:
        feature_dim: d, the length of obs(s).
        num_dfa_states: |Q| of the one-hot DFA state part; 0 when the input has
            no DFA state (the memoryless baseline).
        num_actions: A, the length of the action one-hot.
        feature_shape: how obs(s) reshapes for a CNN, e.g. (5, 3, 3), or None.
        dfa_fingerprint: :func:`dfa_fingerprint` of the training product's DFA,
            or None (not checked).
    """

    feature_dim: int
    num_dfa_states: int
    num_actions: int
    feature_shape: tuple[int, ...] | None = None
    dfa_fingerprint: str | None = None

    @property
    def input_dim(self) -> int:
        """D = d + |Q| + A."""
        return self.feature_dim + self.num_dfa_states + self.num_actions

    @classmethod
    def of(cls, product: Any, *, with_dfa_state: bool = True) -> FeatureLayout:
        """The layout of a product (``with_dfa_state=False``: the memoryless input)."""
        features = np.asarray(product.features)
        shape = getattr(getattr(product, "mdp", None), "feature_shape", None)
        dfa = getattr(product, "dfa", None)
        return cls(
            feature_dim=int(features.shape[1]),
            num_dfa_states=int(product.dfa_onehot().shape[1]) if with_dfa_state else 0,
            num_actions=int(product.num_actions),
            feature_shape=None if shape is None else tuple(int(k) for k in shape),
            dfa_fingerprint=dfa_fingerprint(dfa) if with_dfa_state else None,
        )

    def check(self, product: Any, *, what: str = "this model") -> None:
        """Raise :class:`LayoutError` unless ``product`` can be read by a model of this layout.

        A product with no DFA, or a layout without a fingerprint, skips the DFA check.
        """
        other = FeatureLayout.of(product, with_dfa_state=self.num_dfa_states > 0)
        problems = []
        if other.feature_dim != self.feature_dim:
            problems.append(
                f"features have dimension {other.feature_dim}, {what} reads {self.feature_dim}"
            )
        if other.num_actions != self.num_actions:
            problems.append(
                f"the product has {other.num_actions} actions, {what} has {self.num_actions}"
            )
        if self.num_dfa_states and other.num_dfa_states != self.num_dfa_states:
            problems.append(
                f"the task DFA has {other.num_dfa_states} states, {what} was trained on "
                f"a DFA with {self.num_dfa_states}"
            )
        elif (
            self.num_dfa_states
            and self.dfa_fingerprint is not None
            and other.dfa_fingerprint is not None
            and other.dfa_fingerprint != self.dfa_fingerprint
        ):
            problems.append(
                f"the task DFA (fingerprint {other.dfa_fingerprint}) is not the one {what} "
                f"was trained on (fingerprint {self.dfa_fingerprint})"
            )
        if problems:
            raise LayoutError("product does not match the model: " + "; ".join(problems))

    def to_json(self) -> dict[str, Any]:
        data = asdict(self)
        data["feature_shape"] = None if self.feature_shape is None else list(self.feature_shape)
        return data

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> FeatureLayout:
        shape = data.get("feature_shape")
        return cls(
            feature_dim=int(data["feature_dim"]),
            num_dfa_states=int(data["num_dfa_states"]),
            num_actions=int(data["num_actions"]),
            feature_shape=None if shape is None else tuple(int(k) for k in shape),
            dfa_fingerprint=data.get("dfa_fingerprint"),
        )


def state_inputs(product: Any, layout: FeatureLayout) -> np.ndarray:
    """``obs(s) ⊕ onehot(q)`` per product state, shape (N, d + |Q|) (no q when memoryless)."""
    features = np.asarray(product.features, dtype=np.float64)
    if layout.num_dfa_states:
        return np.concatenate([features, np.asarray(product.dfa_onehot())], axis=1)
    return features


def reward_inputs(
    product: Any,
    layout: FeatureLayout,
    *,
    device: torch.device | str | None = None,
    dtype: torch.dtype = torch.float64,
) -> tuple[torch.Tensor, torch.Tensor]:
    """The reward network's inputs on a product.

    Args:
        product: the product (checked against ``layout`` by the caller).
        layout: the input layout.
        device: torch device.
        dtype: torch dtype.

    Returns:
        ``(x_actions, x_terminal)``: (N*A, D) with row ``x*A + a`` =
        ``obs(s) ⊕ onehot(q) ⊕ onehot(a)``, and (N, D) with the action part zeroed.
    """
    base = torch.from_numpy(np.ascontiguousarray(state_inputs(product, layout)))
    base = base.to(device=device, dtype=dtype)
    n, a = base.shape[0], layout.num_actions
    eye = torch.eye(a, dtype=dtype, device=base.device)
    x_actions = torch.cat([base.repeat_interleave(a, dim=0), eye.repeat(n, 1)], dim=1)
    x_terminal = torch.cat([base, torch.zeros(n, a, dtype=dtype, device=base.device)], dim=1)
    return x_actions, x_terminal


@dataclass(frozen=True)
class PairInputs:
    """The inputs of all (x, a) pairs, row ``x*A + a`` = ``state part of x ⊕ onehot(a)``,
    built slice by slice instead of held as one (N*A, D) tensor (4× less memory for A = 4).

    Attributes:
        states: (N, D − A) per-state part ``obs(s) ⊕ onehot(q)``.
        num_actions: A.
    """

    states: torch.Tensor
    num_actions: int

    @property
    def shape(self) -> tuple[int, int]:
        return (self.states.shape[0] * self.num_actions, self.states.shape[1] + self.num_actions)

    def __getitem__(self, rows: slice) -> torch.Tensor:
        """Rows ``rows.start : rows.stop`` (step 1) as a dense (k, D) tensor."""
        lo, hi, _ = rows.indices(self.shape[0])
        idx = torch.arange(lo, hi, device=self.states.device)
        a = self.num_actions
        onehot = torch.nn.functional.one_hot(idx % a, a).to(self.states.dtype)
        return torch.cat([self.states[idx // a], onehot], dim=1)


def pair_inputs(
    product: Any,
    layout: FeatureLayout,
    *,
    device: torch.device | str | None = None,
    dtype: torch.dtype = torch.float64,
) -> tuple[PairInputs, torch.Tensor]:
    """Like :func:`reward_inputs`, with the (x, a) inputs as a lazy :class:`PairInputs`.

    Returns:
        ``(pairs, x_terminal)``: pairs of shape (N*A, D), and (N, D) with the
        action part zeroed.
    """
    base = torch.from_numpy(np.ascontiguousarray(state_inputs(product, layout)))
    base = base.to(device=device, dtype=dtype)
    zeros = torch.zeros(base.shape[0], layout.num_actions, dtype=dtype, device=base.device)
    return PairInputs(base, layout.num_actions), torch.cat([base, zeros], dim=1)


class RewardMLP(nn.Module):
    """The seed's reward network: an MLP (default 2 hidden layers of 80, ReLU) to a scalar.

    Args:
        input_dim: D = d + |Q| + A.
        hidden: hidden layer widths.
    """

    def __init__(self, input_dim: int, hidden: Sequence[int] = (80, 80)) -> None:
        super().__init__()
        if input_dim < 1:
            raise ValueError(f"input_dim must be positive, got {input_dim}")
        self.input_dim = int(input_dim)
        self.hidden = tuple(int(h) for h in hidden)
        layers: list[nn.Module] = []
        width = self.input_dim
        for h in self.hidden:  # in-place ReLU: one activation less per layer in memory
            layers += [nn.Linear(width, h), nn.ReLU(inplace=True)]
            width = h
        layers.append(nn.Linear(width, 1))
        self.net = nn.Sequential(*layers)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """(B, D) inputs → (B,) rewards."""
        return self.net(x).squeeze(-1)


class BCNet(nn.Module):
    """The memory-based behaviour-cloning policy network of the seed (§3.5).

    ``obs(s)`` reshaped to ``feature_shape = (C, H, W)`` → conv 12 kernels 2×2
    stride 1 → ReLU → conv 24 kernels 2×2 → ReLU → flatten ⊕ onehot(q) → dense 100
    → ReLU → dense 100 → ReLU → A action scores. A spatial side shorter than 3
    shrinks the kernels to ``min(2, side)`` (so ``feature_shape=None``, read as
    (d, 1, 1), uses 1×1 convolutions).

    Args:
        feature_shape: (C, H, W).
        num_dfa_states: |Q|.
        num_actions: A.
    """

    def __init__(self, feature_shape: Sequence[int], num_dfa_states: int, num_actions: int) -> None:
        super().__init__()
        if len(feature_shape) != 3:
            raise ValueError(f"feature_shape must be (C, H, W), got {tuple(feature_shape)}")
        c, h, w = (int(k) for k in feature_shape)
        self.feature_shape = (c, h, w)
        k1 = (min(2, h), min(2, w))
        h1, w1 = h - k1[0] + 1, w - k1[1] + 1
        k2 = (min(2, h1), min(2, w1))
        h2, w2 = h1 - k2[0] + 1, w1 - k2[1] + 1
        self.conv = nn.Sequential(
            nn.Conv2d(c, 12, k1, stride=1), nn.ReLU(), nn.Conv2d(12, 24, k2, stride=1), nn.ReLU()
        )
        self.head = nn.Sequential(
            nn.Linear(24 * h2 * w2 + num_dfa_states, 100),
            nn.ReLU(),
            nn.Linear(100, 100),
            nn.ReLU(),
            nn.Linear(100, num_actions),
        )

    def forward(self, obs: torch.Tensor, q_onehot: torch.Tensor) -> torch.Tensor:
        """(B, d) observations and (B, |Q|) DFA one-hots → (B, A) action scores (logits)."""
        z = self.conv(obs.reshape(obs.shape[0], *self.feature_shape)).flatten(1)
        return self.head(torch.cat([z, q_onehot], dim=1))

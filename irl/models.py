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

The project's reward networks are built by one factory, :func:`build_reward_model`,
from a layout and a name in :data:`REWARD_MODELS`. Each defines
``checkpoint_args()`` (the JSON-able keywords of its constructor), so
``MODEL_CLASSES[name](**args)`` rebuilds any of them from a checkpoint
(:func:`rebuild_reward_model`) without importing a module named in the file.
"""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import torch
from torch import nn

from automata.errors import TodirlError

__all__ = [
    "MODEL_CLASSES",
    "REWARD_MODELS",
    "BCNet",
    "FeatureLayout",
    "LayoutError",
    "LevelCostRewardMLP",
    "PairInputs",
    "RewardMLP",
    "StageLevelReward",
    "StagewiseRewardMLP",
    "StateOnlyRewardMLP",
    "absorbing_stage_weights",
    "build_reward_model",
    "dfa_fingerprint",
    "pair_inputs",
    "rebuild_reward_model",
    "reward_inputs",
]


class LayoutError(TodirlError, ValueError):
    """A product whose features, DFA or actions do not match what a model was trained on
    (its :class:`FeatureLayout`). (A grid whose objects do not give the intended
    categories is :class:`gridworld.GridLayoutError`.)"""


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
    """The seed's reward network: an MLP (default 2 hidden layers of 80, ReLU) to a scalar,
    on the whole input ``obs(s) ⊕ onehot(q) ⊕ onehot(a)`` (seed §3.5).

    Initialised from torch's global generator (:func:`build_reward_model` seeds it).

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

    def checkpoint_args(self) -> dict[str, Any]:
        """Constructor keywords, saved with a checkpoint (:func:`rebuild_reward_model`)."""
        return {"input_dim": self.input_dim, "hidden": list(self.hidden)}

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """(B, D) inputs → (B,) rewards."""
        return self.net(x).squeeze(-1)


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


def _check_widths(feature_dim: int, num_dfa_states: int, num_actions: int, *, stages: bool) -> None:
    if feature_dim < 1 or num_actions < 1 or num_dfa_states < (1 if stages else 0):
        need = "a positive number of DFA states" if stages else "no negative DFA width"
        raise ValueError(
            f"need positive feature and action widths and {need}; got feature_dim "
            f"{feature_dim}, num_dfa_states {num_dfa_states}, num_actions {num_actions}"
        )


class StateOnlyRewardMLP(nn.Module):
    """One MLP on ``obs(s) ⊕ onehot(q)``: the seed's network without the action input.

    It takes the rows the engines build, ``obs(s) ⊕ onehot(q) ⊕ onehot(a)``, and
    ignores the trailing action one-hot, so the terminal reward of an absorbing
    state (action part zeroed, docs/semantics.md (3.4)) is the same function.
    With ``num_dfa_states = 0`` it is the memoryless baseline's reward of obs(s).

    Why no action: with deterministic moves, s and a fix the next state, so a
    reward of (s, a) can absorb a shaping term γΦ(x') − Φ(x) of the training
    layout; it reproduces the demonstrations and does not transfer (a self-loop
    on a new layout collects −(1 − γ)Φ(x) > 0 forever). A reward of the state
    alone cannot express action-dependent shaping (Fu et al., AIRL, 2018).

    Args:
        feature_dim: d, the width of obs(s).
        num_dfa_states: |Q| of the one-hot DFA part (0: no DFA part).
        num_actions: A, the width of the trailing action one-hot.
        hidden: hidden layer widths (default the seed's 80, 80).
        seed: seeds the initialisation (``torch.Generator``), so runs repeat.
    """

    #: the engines evaluate it once per state (see the module docstring)
    reads_action = False

    def __init__(
        self,
        feature_dim: int,
        num_dfa_states: int,
        num_actions: int,
        hidden: Sequence[int] = (80, 80),
        *,
        seed: int = 0,
    ) -> None:
        super().__init__()
        _check_widths(feature_dim, num_dfa_states, num_actions, stages=False)
        self.feature_dim = int(feature_dim)
        self.num_dfa_states = int(num_dfa_states)
        self.num_actions = int(num_actions)
        self.hidden = tuple(int(h) for h in hidden)
        generator = torch.Generator().manual_seed(int(seed))
        self.net = _mlp(self.feature_dim + self.num_dfa_states, self.hidden, generator)

    def checkpoint_args(self) -> dict[str, Any]:
        """Constructor keywords, saved with a checkpoint (:func:`rebuild_reward_model`)."""
        return {
            "feature_dim": self.feature_dim,
            "num_dfa_states": self.num_dfa_states,
            "num_actions": self.num_actions,
            "hidden": list(self.hidden),
        }

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """(B, D) inputs → (B,) rewards (the last ``num_actions`` columns are ignored)."""
        return self.net(x[..., : self.feature_dim + self.num_dfa_states]).squeeze(-1)


class StagewiseRewardMLP(nn.Module):
    """One reward MLP per DFA state: R_θ(s, q) = MLP_q(obs(s)), no action input.

    The seed: "The agent learns a different reward function and thus derives a
    different policy at each stage." Each head is the seed's MLP (2 × 80, ReLU) on
    obs(s); the DFA one-hot selects the head. A window never seen in stage q is
    extrapolated by head q alone, not by what other stages learned about it (with
    one shared MLP on the seed's grid-world, the attraction learned near O3 in the
    last stage leaked into stage q1 on test grids where O1 lies next to O3).
    Nothing ties the heads' levels to each other (docs/reward-models.md).

    Inputs as the engines build them, ``obs(s) ⊕ onehot(q) ⊕ onehot(a)``; the
    action part is ignored (see :class:`StateOnlyRewardMLP`), so an absorbing
    state's terminal reward (action zeroed) is ``MLP_q(obs(s))`` too.

    Args:
        feature_dim: d.
        num_dfa_states: |Q|, the number of heads.
        num_actions: A.
        hidden: hidden widths of every head.
        seed: seeds the initialisation.
    """

    #: the engines evaluate it once per state (see the module docstring)
    reads_action = False

    def __init__(
        self,
        feature_dim: int,
        num_dfa_states: int,
        num_actions: int,
        hidden: Sequence[int] = (80, 80),
        *,
        seed: int = 0,
    ) -> None:
        super().__init__()
        _check_widths(feature_dim, num_dfa_states, num_actions, stages=True)
        self.feature_dim = int(feature_dim)
        self.num_dfa_states = int(num_dfa_states)
        self.num_actions = int(num_actions)
        self.hidden = tuple(int(h) for h in hidden)
        generator = torch.Generator().manual_seed(int(seed))
        self.heads = nn.ModuleList(
            [_mlp(self.feature_dim, self.hidden, generator) for _ in range(self.num_dfa_states)]
        )

    def checkpoint_args(self) -> dict[str, Any]:
        """Constructor keywords, saved with a checkpoint (:func:`rebuild_reward_model`)."""
        return {
            "feature_dim": self.feature_dim,
            "num_dfa_states": self.num_dfa_states,
            "num_actions": self.num_actions,
            "hidden": list(self.hidden),
        }

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """(B, D) inputs → (B,) rewards: ``Σ_q onehot(q)_q · MLP_q(obs)``, the head of
        each row's DFA state.

        Each head runs only on the rows that give it a nonzero weight (one in |Q| on
        a product), not on all of them: |Q| times less work than evaluating every
        head everywhere and masking.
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


class LevelCostRewardMLP(nn.Module):
    """A level per DFA state, minus a learned non-negative cost of what the agent sees.

        R_θ(s, q) = c · ℓ_q − α · softplus(MLP(obs(s) ⊕ onehot(q)))

    ℓ_q is a free parameter per DFA state (zero at the start); the MLP is the seed's
    (2 × 80, ReLU) without the action input. Why this shape (docs/reward-models.md):

    * **Attraction comes only from the task's stages.** The feature part can only
      cost (it is ≤ 0), so no observation is worth more than its stage's level
      c · ℓ_q: the level differences carry progress, and a view never seen in a
      stage cannot become a place to park in it, whatever the network extrapolates
      there. Unconstrained networks learn bumps of reward where the demonstrations
      went (the MaxEnt gradient is the difference of visit counts); those bumps
      are shaping of the training layout, and on a new layout the agent parks on
      them (a head per stage on DoorKey, one MLP on obs ⊕ q on the seed's grid).
    * **Local costs still transfer**: cells the expert avoids whatever the stage
      (mud, hazards the task does not name) get a cost from their features.
    * **No action input**: a reward of (s, a) can absorb the training layout's
      shaping γΦ(x') − Φ(x) (see :class:`StateOnlyRewardMLP`).
    * **c and α set how fast each part moves under the optimiser** (Adam moves a
      parameter by about lr per step): the levels by c · lr, so stage values of
      tens are reached within the default 150 steps; the cost α times slower
      than the network's raw output.

    Inputs as the engines build them, ``obs(s) ⊕ onehot(q) ⊕ onehot(a)``; the
    action part is ignored, so an absorbing state's terminal reward (action
    zeroed) is the same function. With ``num_dfa_states = 0`` (the memoryless
    input) it is a cost of obs(s) alone.

    Args:
        feature_dim: d.
        num_dfa_states: |Q|.
        num_actions: A.
        hidden: hidden widths of the cost MLP.
        seed: seeds the initialisation.
        level_scale: c.
        cost_scale: α.
    """

    #: the engines evaluate it once per state (see the module docstring)
    reads_action = False

    def __init__(
        self,
        feature_dim: int,
        num_dfa_states: int,
        num_actions: int,
        hidden: Sequence[int] = (80, 80),
        *,
        seed: int = 0,
        level_scale: float = 30.0,
        cost_scale: float = 0.3,
    ) -> None:
        super().__init__()
        _check_widths(feature_dim, num_dfa_states, num_actions, stages=False)
        if not (level_scale > 0 and cost_scale > 0):
            raise ValueError(
                f"level_scale and cost_scale must be positive; got {level_scale}, {cost_scale}"
            )
        self.feature_dim = int(feature_dim)
        self.num_dfa_states = int(num_dfa_states)
        self.num_actions = int(num_actions)
        self.hidden = tuple(int(h) for h in hidden)
        self.level_scale = float(level_scale)
        self.cost_scale = float(cost_scale)
        generator = torch.Generator().manual_seed(int(seed))
        self.cost = _mlp(self.feature_dim + self.num_dfa_states, self.hidden, generator)
        self.levels = nn.Parameter(torch.zeros(self.num_dfa_states, dtype=torch.float64))

    def checkpoint_args(self) -> dict[str, Any]:
        """Constructor keywords, saved with a checkpoint (:func:`rebuild_reward_model`)."""
        return {
            "feature_dim": self.feature_dim,
            "num_dfa_states": self.num_dfa_states,
            "num_actions": self.num_actions,
            "hidden": list(self.hidden),
            "level_scale": self.level_scale,
            "cost_scale": self.cost_scale,
        }

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """(B, D) inputs → (B,) rewards ``c · onehot(q)·ℓ − α · softplus(MLP(obs ⊕ onehot(q)))``
        (the action part is ignored)."""
        state = x[..., : self.feature_dim + self.num_dfa_states]
        level = state[..., self.feature_dim :] @ self.levels
        cost = nn.functional.softplus(self.cost(state).squeeze(-1))
        return self.level_scale * level - self.cost_scale * cost


class StageLevelReward(nn.Module):
    """TODIRL's default: a reward of the DFA state alone, R_θ(s, q) = c · w_q · ℓ_q.

    One learned level ℓ_q per DFA state, scaled by c so that Adam moves it by c · lr
    per step (see :class:`LevelCostRewardMLP`). It reads no feature, so nothing of
    the training layout can be learned into it: it transfers to any layout exactly
    as the task does, which on every family of docs/reward-models.md made it the
    network that transferred most often. What it cannot learn is anything the task
    does not name (a local cost the expert avoids): :class:`LevelCostRewardMLP` adds
    that, and transfers less often.

    **Absorbing stages are worth their level forever.** ``w_q = 1/(1 − γ)`` on the
    DFA states whose product states absorb (accepting states and traps,
    docs/semantics.md, Semantics 5) and 1 elsewhere: the terminal reward of success
    or failure is the value of receiving that stage's level at every step from then
    on, on the same per-step scale as the live stages' levels. Learned as a plain
    terminal reward instead, the failure value has to travel 1/(1 − γ) times as far
    as the live levels, and its gradient fades as soon as the training policy
    stops failing: it settled where failing was cheaper than living on in the
    first stage, and on held-out layouts the agent stepped into hazards.
    :func:`build_reward_model` sets ``w`` from the product's DFA and the engine's γ.

    **Live levels share one level unless the data insist.** A live stage's level is a
    shared level plus a deviation of its own, ``ℓ_q = s + δ_q``, and
    :meth:`parameter_groups` gives the deviations a weight decay (``level_decay``)
    the shared level and the absorbing stages' levels do not have. The engine
    minimises the mean negative log-likelihood per demonstrated step, so a decay λ
    charges a stage whose reward deviates by ``d = c · δ_q`` a step ``λ d² / (2c²)``
    nats per demonstrated step; the default ``λ = c²`` is a standard normal prior on
    each deviation, in reward units, at every step: a stage gets its own level only
    where that buys more likelihood at every step of the demonstrations than it
    costs. Demonstrations of one layout say little about the levels of stages they
    cross quickly: on a DoorKey layout whose key, door and goal lie close together
    the fit with a weak decay (λ = 1) put the key-carrying stage 0.3 a step below
    the first one — harmless there, but on a 16 × 16 layout, where that stage lasts
    tens of steps, the agent learnt not to pick the key up. The prior costs where
    the truth's stages do differ (a little success on two of the transfer suite's
    families) and is what lets the reward carry to layouts where the stages last
    longer (docs/reward-models.md, "A prior on the stages' levels").

    Args:
        feature_dim: d (the features are read past, not used).
        num_dfa_states: |Q|, the number of levels.
        num_actions: A.
        level_scale: c.
        stage_weights: ``w``, one positive weight per DFA state (default all 1).
        absorbing: the DFA states whose product states absorb (their level is their
            own, not the shared level plus a deviation); default none.
        level_decay: the weight decay λ of the live stages' deviations (default
            ``level_scale²``: a standard normal prior on each deviation of the reward,
            per demonstrated step).
    """

    #: the engines evaluate it once per state (see the module docstring)
    reads_action = False
    live: torch.Tensor  # buffer (|Q|,): 1 on live stages, 0 on absorbing ones
    stage_weights: torch.Tensor  # buffer (|Q|,): w_q

    def __init__(
        self,
        feature_dim: int,
        num_dfa_states: int,
        num_actions: int,
        *,
        level_scale: float = 30.0,
        stage_weights: Sequence[float] | None = None,
        absorbing: Sequence[int] = (),
        level_decay: float | None = None,
    ) -> None:
        super().__init__()
        _check_widths(feature_dim, num_dfa_states, num_actions, stages=True)
        if not level_scale > 0:
            raise ValueError(f"level_scale must be positive; got {level_scale}")
        if level_decay is None:
            level_decay = level_scale**2
        if not (isinstance(level_decay, int | float) and 0 <= level_decay < np.inf):
            raise ValueError(f"level_decay must be a finite number >= 0; got {level_decay!r}")
        weights = [1.0] * int(num_dfa_states) if stage_weights is None else list(stage_weights)
        if len(weights) != num_dfa_states or not all(
            isinstance(w, int | float) and np.isfinite(w) and w > 0 for w in weights
        ):
            raise ValueError(
                f"stage_weights must be {num_dfa_states} positive finite numbers; got {weights}"
            )
        absorbing = sorted({int(q) for q in absorbing})
        if any(not 0 <= q < num_dfa_states for q in absorbing):
            raise ValueError(
                f"absorbing stages must lie in 0..{num_dfa_states - 1}; got {absorbing}"
            )
        self.feature_dim = int(feature_dim)
        self.num_dfa_states = int(num_dfa_states)
        self.num_actions = int(num_actions)
        self.level_scale = float(level_scale)
        self.level_decay = float(level_decay)
        self.absorbing = tuple(absorbing)
        #: δ_q, the live stages' deviations from the shared level (read on live stages)
        self.levels = nn.Parameter(torch.zeros(self.num_dfa_states, dtype=torch.float64))
        #: s, the live stages' shared level
        self.shared = nn.Parameter(torch.zeros(1, dtype=torch.float64))
        #: the absorbing stages' own levels (read on absorbing stages)
        self.absorbing_levels = nn.Parameter(torch.zeros(self.num_dfa_states, dtype=torch.float64))
        live = torch.ones(self.num_dfa_states, dtype=torch.float64)
        live[list(self.absorbing)] = 0.0
        self.register_buffer("live", live)
        self.register_buffer("stage_weights", torch.tensor(weights, dtype=torch.float64))

    def checkpoint_args(self) -> dict[str, Any]:
        """Constructor keywords, saved with a checkpoint (:func:`rebuild_reward_model`)."""
        return {
            "feature_dim": self.feature_dim,
            "num_dfa_states": self.num_dfa_states,
            "num_actions": self.num_actions,
            "level_scale": self.level_scale,
            "stage_weights": [float(w) for w in self.stage_weights.tolist()],
            "absorbing": list(self.absorbing),
            "level_decay": self.level_decay,
        }

    def stage_levels(self) -> torch.Tensor:
        """(|Q|,) ℓ: on live stages the shared level plus the stage's deviation, on
        absorbing stages their own level."""
        live = self.live
        return live * (self.shared + self.levels) + (1.0 - live) * self.absorbing_levels

    def parameter_groups(self) -> list[dict[str, Any]]:
        """Optimiser groups (the engines use them instead of ``parameters()``): the live
        stages' deviations decay by ``level_decay``; the shared level and the absorbing
        stages' levels are not decayed."""
        return [
            {"params": [self.levels], "weight_decay": self.level_decay},
            {"params": [self.shared, self.absorbing_levels], "weight_decay": 0.0},
        ]

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """(B, D) inputs → (B,) rewards ``c · onehot(q) · (w ∘ ℓ)``."""
        q = x[..., self.feature_dim : self.feature_dim + self.num_dfa_states]
        return self.level_scale * (q @ (self.stage_weights * self.stage_levels()))


def absorbing_stage_weights(dfa: Any, gamma: float) -> list[float]:
    """``w_q = 1/(1 − γ)`` on the DFA's accepting states and traps, 1 elsewhere (see
    :class:`StageLevelReward`)."""
    absorbing = set(dfa.accepting) | set(dfa.traps)
    return [1.0 / (1.0 - gamma) if q in absorbing else 1.0 for q in range(dfa.num_states)]


REWARD_MODELS: dict[str, type[nn.Module]] = {
    "levels": StageLevelReward,
    "level-cost": LevelCostRewardMLP,
    "seed": RewardMLP,
    "state": StateOnlyRewardMLP,
    "stagewise": StagewiseRewardMLP,
}
"""The reward networks :func:`build_reward_model` builds, by name: TODIRL's default, a
level per DFA state; a level per DFA state minus a non-negative cost of obs ⊕ q; the
seed's MLP on
obs ⊕ q ⊕ a; one MLP on obs ⊕ q; a head per DFA state on obs."""

MODEL_CLASSES: dict[str, type[nn.Module]] = {cls.__name__: cls for cls in REWARD_MODELS.values()}
"""The project's reward-model classes by class name: what a checkpoint may name."""


def build_reward_model(
    name: str,
    layout: FeatureLayout,
    *,
    hidden: Sequence[int] = (80, 80),
    seed: int = 0,
    dfa: Any = None,
    gamma: float | None = None,
) -> nn.Module:
    """The reward network ``name`` (a key of :data:`REWARD_MODELS`) for inputs of ``layout``.

    Args:
        name: which network.
        layout: the input's parts (feature, DFA and action widths).
        hidden: hidden layer widths (of every head).
        seed: seeds the initialisation; the same seed gives the same weights.
        dfa: the task's DFA and ``gamma`` the engine's discount: ``"levels"`` weighs
            its absorbing stages by 1/(1 − γ) (:func:`absorbing_stage_weights`);
            without them every stage weighs 1.
        gamma: see ``dfa``.

    Raises:
        ValueError: an unknown name, or a layout the network cannot read (a network
            with a head per DFA state needs a DFA part).
    """
    if name not in REWARD_MODELS:
        raise ValueError(f"unknown reward model {name!r}; expected one of {sorted(REWARD_MODELS)}")
    if name == "seed":  # the seed's network draws from torch's global generator
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(int(seed))
            return RewardMLP(layout.input_dim, hidden)
    if name == "levels":  # no hidden layers, nothing random
        weights, absorbing = None, ()
        if dfa is not None and gamma is not None and layout.num_dfa_states:
            weights = absorbing_stage_weights(dfa, gamma)
            absorbing = tuple(sorted(set(dfa.accepting) | set(dfa.traps)))
        return StageLevelReward(
            layout.feature_dim,
            layout.num_dfa_states,
            layout.num_actions,
            stage_weights=weights,
            absorbing=absorbing,
        )
    return REWARD_MODELS[name](
        layout.feature_dim, layout.num_dfa_states, layout.num_actions, hidden, seed=seed
    )


def rebuild_reward_model(class_name: str, args: dict[str, Any]) -> nn.Module:
    """A reward model of the project rebuilt from a checkpoint's class name and
    ``checkpoint_args()`` (weights are loaded afterwards); no module is imported.

    Raises:
        ValueError: a class that is not in :data:`MODEL_CLASSES`, or arguments its
            constructor rejects.
    """
    cls = MODEL_CLASSES.get(class_name)
    if cls is None:
        raise ValueError(
            f"{class_name!r} is not one of the project's reward models {sorted(MODEL_CLASSES)}"
        )
    try:
        return cls(**args)
    except (TypeError, ValueError) as err:
        raise ValueError(f"cannot rebuild {class_name} from {args}: {err}") from None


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

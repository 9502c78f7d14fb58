"""A shaping potential per DFA state from a fitted reward's soft values on its training products.

Potential-based shaping (Ng, Harada & Russell, 1999) adds to every step's reward

    F_t = γ Ψ(x_{t+1}) − Ψ(x_t)

for some potential Ψ of the state. Along an episode x_0 … x_T the added terms
telescope, ``Σ_{t<T} γ^t F_t = γ^T Ψ(x_T) − Ψ(x_0)``; with Ψ = 0 on every
absorbing state (success and failure alike: docs/semantics.md, Semantics 5) an
episode that ends absorbed gains exactly ``−Ψ(x_0)``, which no policy can change,
so the shaped reward has the same optimal (and the same soft-optimal) policies as
the reward it shapes: in the product, the shaped ``Q`` is ``Q − Ψ(x)``, state by
state. Ψ changes only what a learner sees along the way.

:func:`stage_potential` builds Ψ from the DFA state alone, ``Ψ(s, q) = Ψ_q``,
so that it carries to any layout of the task, enumerable or not. ``Ψ_q`` is the
mean of the fitted reward's soft value ``V_θ(x)`` (the engine's (3.4), its own
terminal rewards on absorbing states) over the live product states of stage q
on the training product(s), weighted by how often the demonstrations visit each
of them. Where the live steps cost about alike (a level below what success pays),
a stage's value rises as the task progresses (the states of a later stage lie
closer to success: fewer charged steps remain), so a reward whose live levels are
nearly equal (TODIRL's default under its prior, :class:`irl.models.StageLevelReward`)
still has values ordered by progress. It is not so for any levels: live rewards
above success's value make the value fall with progress, and so does a stage far
costlier per step than the ones before it (they are worth more than it is).

Every DFA state gets a potential, by the first rule that applies:

* ``"absorbing"``: accepting states and traps get 0 (the shaping theorem needs one
  value on all of them; what success and failure are worth stays in the reward);
* ``"demonstrations"``: the demonstrations' visit counts n(x) as weights;
* ``"policy"``: stages the demonstrations never visit (or ``weights="policy"``):
  the discounted occupancy of the fitted reward's soft policy from the product's
  initial distribution;
* ``"states"``: stages that policy never reaches either (its support is every
  action, so no policy does from the initial distribution): the plain mean over
  the stage's product states;
* ``"unseen"``: live DFA states no training product contains (the training
  layouts never produce their letters): the lowest potential among the stages
  above — entering a stage the training never showed earns no progress over the
  worst one it did.

Any values keep the optimal policies; these rules decide only which progress the
learner is told about.

:func:`feature_potential` builds a potential that also varies *within* a stage,
``Φ(s, q) = f_φ(obs(s) ⊕ onehot(q))``: a small MLP on the input the reward
model reads, regressed on the fitted reward's exact soft value ``V_θ`` over the
live states of the training product(s) (0 on absorbing states, as above). It
is the shaping term h(s) of AIRL (Fu et al. 2018), learnt from the enumerated
soft value instead of a discriminator, and it carries to any layout whose
features the reward reads. A potential of q alone leaves a learner whose critic
reads onehot(q) almost nothing to gain (its advantages are the unshaped ones
once the critic has learnt a per-stage offset, docs/runtime.md,
"stable-baselines3"); one of obs(s) tells it, from the first step, which way
the value rises inside a stage — what its critic would otherwise have to learn
from the task's sparse returns. The shaping theorem holds for any Φ: the
optimal policies are the unshaped reward's whatever the regression's error.

Both potentials have ``values_at(features, q)``, ``value(features, q)`` (one
state, unchecked) and ``shaping_rewards(...)``, the interface
:class:`irl.RewardWrapper` (``potential=``) and
:func:`irl.reward_wrapper.export_reward` use. Gymnasium is not imported here.
"""

from __future__ import annotations

import copy
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal, TypeAlias

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
import torch
from numpy.typing import ArrayLike

from irl._numpy_forward import NumpyForward, numpy_forward
from irl.chain import policy_chain
from irl.models import (
    FeatureLayout,
    LayoutError,
    StateOnlyRewardMLP,
    dfa_fingerprint,
    state_inputs,
)
from irl.solvers import soft_value_iteration
from irl.todirl import training_pairs

PotentialWeights = Literal["demonstrations", "policy"]
SOURCES = ("absorbing", "demonstrations", "policy", "states", "unseen")
"""Where a DFA state's potential came from (module docstring), in the order tried."""

__all__ = [
    "SOURCES",
    "FeaturePotential",
    "Potential",
    "StagePotential",
    "feature_potential",
    "soft_values",
    "stage_potential",
]


@dataclass(frozen=True, eq=False)
class StagePotential:
    """Ψ_q, one shaping potential per DFA state (module docstring).

    Attributes:
        values: ``(|Q|,)`` float64, read-only; 0 on absorbing DFA states.
        sources: for each q, which rule gave ``values[q]`` (one of :data:`SOURCES`).
        absorbing: ``(|Q|,)`` bool, read-only: the accepting states and traps.
        gamma: the discount the values were computed under (the engine's).
        dfa_fingerprint: :func:`irl.models.dfa_fingerprint` of the DFA it was computed
            for (None when unknown), so that the wrappers refuse it for another DFA of
            the same size and absorbing states.

    Compared by identity (its fields are arrays).

    Raises:
        ValueError: shapes differ, a value is not finite, an absorbing state's value
            is not 0, or a source is unknown.
    """

    values: np.ndarray
    sources: tuple[str, ...]
    absorbing: np.ndarray
    gamma: float
    dfa_fingerprint: str | None = None

    def __post_init__(self) -> None:
        values = np.array(self.values, dtype=np.float64).reshape(-1)
        absorbing = np.array(self.absorbing, dtype=bool).reshape(-1)
        if values.size != absorbing.size or len(self.sources) != values.size:
            raise ValueError(
                f"a potential needs one value, one source and one absorbing flag per DFA "
                f"state; got {values.size} values, {len(self.sources)} sources and "
                f"{absorbing.size} flags"
            )
        if not np.isfinite(values).all():
            raise ValueError(f"potential values must be finite; got {values.tolist()}")
        nonzero = np.flatnonzero(absorbing & (values != 0.0))
        if nonzero.size:
            raise ValueError(
                f"the potential of absorbing DFA state {int(nonzero[0])} is "
                f"{values[nonzero[0]]!r}; shaping keeps the optimal policies only with 0 on "
                "every absorbing state"
            )
        unknown = sorted(set(self.sources) - set(SOURCES))
        if unknown:
            raise ValueError(f"unknown potential sources {unknown}; expected {SOURCES}")
        values.flags.writeable = False
        absorbing.flags.writeable = False
        object.__setattr__(self, "values", values)
        object.__setattr__(self, "absorbing", absorbing)
        object.__setattr__(self, "sources", tuple(str(s) for s in self.sources))
        object.__setattr__(self, "gamma", float(self.gamma))

    @property
    def num_dfa_states(self) -> int:
        return int(self.values.size)

    def shaping(self, q: ArrayLike, next_q: ArrayLike) -> Any:
        """``F = γ Ψ(q') − Ψ(q)`` of a batch of steps, ``(B,)``, or a float for one step
        (0 on steps that leave an absorbing state: both potentials are 0 there)."""
        q = np.asarray(q, dtype=np.int64)
        next_q = np.asarray(next_q, dtype=np.int64)
        return self.gamma * self.values[next_q] - self.values[q]

    def value(self, features: np.ndarray | None, q: int) -> float:
        """Ψ of one product state, unchecked: Ψ_q (the wrappers' per-step path)."""
        return float(self.values[q])

    def values_at(self, features: ArrayLike | None, q: ArrayLike) -> np.ndarray:
        """Ψ of a batch of product states, ``(B,)``: Ψ_q (``features`` are not read).

        Raises:
            LayoutError: a q is not a DFA state (a negative one included).
        """
        return np.asarray(self.values[_dfa_states(q, self.num_dfa_states)])

    def shaping_rewards(
        self,
        features: ArrayLike | None,
        q: ArrayLike,
        next_features: ArrayLike | None,
        next_q: ArrayLike,
    ) -> np.ndarray:
        """``F = γ Ψ(x') − Ψ(x)`` of a batch of steps, ``(B,)`` (the wrappers' interface)."""
        q = np.asarray(q, dtype=np.int64).reshape(-1)
        return np.asarray(self.shaping(q, np.asarray(next_q, dtype=np.int64).reshape(-1)))

    def module(self) -> torch.nn.Module:
        """Ψ as a torch module ``(obs (B, d), onehot(q) (B, |Q|)) -> (B,)`` float64 (what
        :func:`irl.reward_wrapper.export_reward` stores)."""
        return _TablePotential(self.values)

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready dict (:meth:`from_json` reads it back)."""
        return {
            "values": self.values.tolist(),
            "sources": list(self.sources),
            "absorbing": self.absorbing.tolist(),
            "gamma": self.gamma,
            "dfa_fingerprint": self.dfa_fingerprint,
        }

    @classmethod
    def from_json(cls, data: dict[str, Any] | str) -> StagePotential:
        """The potential :meth:`to_json` wrote (a dict or its JSON text).

        Raises:
            ValueError: a key is missing, or the values are invalid (see the class).
        """
        fields: dict[str, Any] = json.loads(data) if isinstance(data, str) else data
        missing = sorted({"values", "sources", "absorbing", "gamma"} - set(fields))
        if missing:
            raise ValueError(f"a stage potential needs the keys {missing}")
        return cls(
            values=np.asarray(fields["values"], dtype=np.float64),
            sources=tuple(fields["sources"]),
            absorbing=np.asarray(fields["absorbing"], dtype=bool),
            gamma=float(fields["gamma"]),
            dfa_fingerprint=fields.get("dfa_fingerprint"),
        )


def stage_potential(
    engine: Any,
    training: Any,
    demos: Any = None,
    *,
    weights: PotentialWeights = "demonstrations",
) -> StagePotential:
    """Ψ_q from a fitted engine's soft values on its training product(s) (module docstring).

    Args:
        engine: a fitted :class:`irl.TODIRL` (its ``reward``, ``terminal_reward`` and
            ``gamma``).
        training: a product, or a list of ``(product, demonstrations)`` pairs as
            ``TODIRL.fit`` takes them; every product must run the engine's DFA.
        demos: the demonstrations of a single product (with ``weights="policy"`` they
            may be None).
        weights: ``"demonstrations"`` (default) weighs each state by the demonstrations'
            visits, ``"policy"`` by the soft policy's discounted occupancy.

    Returns:
        the potential, with where each value came from.

    Raises:
        ValueError: an unknown ``weights``, demonstrations missing where they are
            needed, products with different DFAs, or one product listed twice.
        TypeError: a list of pairs together with ``demos``, or an entry that is not a pair.
        RuntimeError / LayoutError: the engine is not fitted or cannot read a product.
    """
    if weights not in ("demonstrations", "policy"):
        raise ValueError(f"weights must be 'demonstrations' or 'policy', got {weights!r}")
    pairs = training_pairs(training, demos, who="stage_potential")
    dfa = pairs[0][0].dfa
    for k, (prod, d) in enumerate(pairs):
        if prod.dfa != dfa:
            raise ValueError(f"training product {k} runs another DFA than product 0")
        if d is None and weights == "demonstrations":
            raise ValueError(
                f"training product {k} has no demonstrations: pass them, or weights='policy'"
            )
    num_q = int(dfa.num_states)
    absorbing = np.zeros(num_q, dtype=bool)
    absorbing[sorted(set(dfa.accepting) | set(dfa.traps))] = True
    gamma = float(engine.gamma)
    # per source (demonstrations, policy, states): Σ_x w(x) V(x) and Σ_x w(x) by stage
    sums = np.zeros((3, num_q))
    totals = np.zeros((3, num_q))
    for prod, d in pairs:
        value, policy = _soft_value(engine, prod)
        stage = np.asarray(prod.states[:, 1], dtype=np.int64)
        live = ~np.asarray(prod.absorbing, dtype=bool)
        visits = d.counts(prod).sum(axis=1) if d is not None else np.zeros(prod.num_states)
        occupancy = _occupancy(prod, policy, gamma)
        for row, w in enumerate((visits, occupancy, np.ones(prod.num_states))):
            w = np.where(live, w, 0.0)
            sums[row] += np.bincount(stage, weights=w * value, minlength=num_q)
            totals[row] += np.bincount(stage, weights=w, minlength=num_q)
    first = 0 if weights == "demonstrations" else 1
    values = np.zeros(num_q)
    sources = ["unseen"] * num_q
    for q in range(num_q):
        if absorbing[q]:
            sources[q] = "absorbing"
            continue
        for row in range(first, 3):
            if totals[row, q] > 0:
                values[q] = sums[row, q] / totals[row, q]
                sources[q] = SOURCES[1 + row]
                break
    seen = [q for q in range(num_q) if sources[q] not in ("absorbing", "unseen")]
    lowest = min(values[q] for q in seen) if seen else 0.0
    for q in range(num_q):
        if sources[q] == "unseen":
            values[q] = lowest
    return StagePotential(
        values=values,
        sources=tuple(sources),
        absorbing=absorbing,
        gamma=gamma,
        dfa_fingerprint=dfa_fingerprint(dfa),
    )


class FeaturePotential:
    """Φ(obs(s), q), a shaping potential that varies within a stage (module docstring).

    Args:
        model: maps float64 rows ``obs(s) ⊕ onehot(q)``, ``(B, d + |Q|)``, to ``(B,)``
            (the regression; its value on absorbing DFA states is replaced by 0);
            the potential keeps a copy, so training ``model`` on does not change it.
        layout: the reward model's :class:`irl.models.FeatureLayout` (feature width,
            DFA size and fingerprint the potential reads).
        absorbing: ``(|Q|,)`` bool: the accepting states and traps.
        gamma: the discount the soft values were computed under (the engine's).
        training_rmse: the root mean square error of Φ against V_θ on the states it was
            fitted to (NaN when unknown).

    Raises:
        ValueError: the layout has no DFA state, or ``absorbing`` has another size.
    """

    def __init__(
        self,
        model: torch.nn.Module,
        layout: FeatureLayout,
        absorbing: ArrayLike,
        gamma: float,
        *,
        training_rmse: float = math.nan,
    ) -> None:
        flags = np.array(absorbing, dtype=bool).reshape(-1)
        if layout.num_dfa_states < 1 or flags.size != layout.num_dfa_states:
            raise ValueError(
                f"a feature potential needs a layout with DFA states and one absorbing flag "
                f"per state; got {layout.num_dfa_states} states and {flags.size} flags"
            )
        flags.flags.writeable = False
        model = copy.deepcopy(model).eval()  # the numpy copy below and the module stay one
        self.layout = layout
        self.absorbing = flags
        self.gamma = float(gamma)
        self.training_rmse = float(training_rmse)
        self._module = _NetworkPotential(model, layout.feature_dim, flags)
        self._eye = np.eye(layout.num_dfa_states)
        self._live = 1.0 - flags
        #: f_φ as numpy matrix products (None: torch runs it), read once here: a
        #: one-row torch forward costs several times more (irl/_numpy_forward.py)
        self._numpy = _numpy_potential(model)

    @property
    def num_dfa_states(self) -> int:
        return int(self.layout.num_dfa_states)

    @property
    def feature_dim(self) -> int:
        return int(self.layout.feature_dim)

    def value(self, features: np.ndarray, q: int) -> float:
        """Φ of one product state, unchecked (the wrappers' per-step path, whose features'
        width and DFA were checked once): ``values_at(features[None], [q])[0]``."""
        if self._numpy is None:
            return float(self.values_at(features.reshape(1, -1), [q])[0])
        row = np.concatenate([features.reshape(-1), self._eye[q]])[None]
        return float(self._numpy(row)[0]) * float(self._live[q])

    def values_at(self, features: ArrayLike, q: ArrayLike) -> np.ndarray:
        """Φ of a batch of product states, ``(B,)`` float64; 0 where q absorbs.

        Args:
            features: ``(B, d)`` obs(s) (one row may be given as ``(d,)``).
            q: ``(B,)`` DFA states.

        Raises:
            LayoutError: the features are not ``d`` wide, or a q is not a DFA state.
        """
        q = _dfa_states(q, self.num_dfa_states)
        rows = np.asarray(features, dtype=np.float64)
        d = self.feature_dim
        if rows.size != q.size * d or (rows.ndim == 2 and rows.shape != (q.size, d)):
            raise LayoutError(
                f"this potential reads obs(s) of dimension {d}; got features of shape "
                f"{rows.shape} for {q.size} states"
            )
        onehot = self._eye[q]
        rows = rows.reshape(q.size, d)
        if self._numpy is not None:  # _NetworkPotential.forward, in numpy
            return self._numpy(np.concatenate([rows, onehot], axis=1)) * self._live[q]
        with torch.inference_mode():
            out = self._module(torch.from_numpy(rows), torch.from_numpy(onehot))
        return np.asarray(out.numpy(), dtype=np.float64)

    def shaping_rewards(
        self, features: ArrayLike, q: ArrayLike, next_features: ArrayLike, next_q: ArrayLike
    ) -> np.ndarray:
        """``F = γ Φ(x') − Φ(x)`` of a batch of steps, ``(B,)`` (one forward for both ends)."""
        q = np.asarray(q, dtype=np.int64).reshape(-1)
        b, d = q.size, self.feature_dim
        rows = [np.asarray(features).reshape(b, d), np.asarray(next_features).reshape(b, d)]
        both = self.values_at(
            np.concatenate(rows),
            np.concatenate([q, np.asarray(next_q, dtype=np.int64).reshape(-1)]),
        )
        return self.gamma * both[b:] - both[:b]

    def module(self) -> torch.nn.Module:
        """Φ as a torch module ``(obs (B, d), onehot(q) (B, |Q|)) -> (B,)`` float64 (what
        :func:`irl.reward_wrapper.export_reward` stores)."""
        return self._module


Potential: TypeAlias = StagePotential | FeaturePotential
"""What ``potential=`` of the reward wrappers and of ``export_reward`` accepts."""


class _TablePotential(torch.nn.Module):
    """Ψ_q looked up through onehot(q) (trace-safe: no indexing by data)."""

    values: torch.Tensor

    def __init__(self, values: np.ndarray) -> None:
        super().__init__()
        self.register_buffer("values", torch.tensor(np.asarray(values), dtype=torch.float64))

    def forward(self, obs: torch.Tensor, onehot_q: torch.Tensor) -> torch.Tensor:
        return onehot_q.to(torch.float64) @ self.values


class _NetworkPotential(torch.nn.Module):
    """f_φ(obs(s) ⊕ onehot(q)), 0 where q absorbs (trace-safe: the mask is a product)."""

    absorbing: torch.Tensor

    def __init__(self, model: torch.nn.Module, feature_dim: int, absorbing: np.ndarray) -> None:
        super().__init__()
        self.model = model
        self.feature_dim = int(feature_dim)
        self.register_buffer("absorbing", torch.tensor(absorbing, dtype=torch.float64))

    def forward(self, obs: torch.Tensor, onehot_q: torch.Tensor) -> torch.Tensor:
        onehot = onehot_q.to(torch.float64)
        out = self.model(torch.cat([obs.to(torch.float64), onehot], dim=1)).reshape(-1)
        return out * (1.0 - onehot @ self.absorbing)


class _Standardized(torch.nn.Module):
    """``mean + scale · net(x)``: the regression runs on standardised targets."""

    mean: torch.Tensor
    scale: torch.Tensor

    def __init__(self, net: torch.nn.Module, mean: float, scale: float) -> None:
        super().__init__()
        self.net = net
        self.register_buffer("mean", torch.tensor(mean, dtype=torch.float64))
        self.register_buffer("scale", torch.tensor(scale, dtype=torch.float64))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.mean + self.scale * self.net(x)


def _numpy_potential(model: torch.nn.Module) -> NumpyForward | None:
    """f_φ as a numpy function of float64 rows, or None (torch runs it)."""
    if type(model) is not _Standardized:
        return numpy_forward(model)
    net = numpy_forward(model.net)
    if net is None:
        return None
    mean, scale = float(model.mean), float(model.scale)
    return lambda x: mean + scale * net(x)


def feature_potential(
    engine: Any,
    training: Any,
    *,
    hidden: Sequence[int] = (64, 64),
    steps: int = 1500,
    lr: float = 3e-3,
    weight_decay: float = 1e-4,
    seed: int = 0,
) -> FeaturePotential:
    """Φ(obs(s), q) regressed on a fitted engine's exact soft values (module docstring).

    The targets are ``V_θ(x)`` ((3.4), the engine's terminal rewards on absorbing
    states) on every live state of every training product, equally weighted; the
    inputs are ``obs(s) ⊕ onehot(q)`` as the reward model reads them
    (:func:`irl.models.state_inputs`). The model is
    :class:`irl.models.StateOnlyRewardMLP` (one MLP, q in its input) on standardised
    targets, trained by full-batch AdamW for ``steps`` steps from ``seed``; it runs
    in float64 on the CPU. Fitting on several layouts (their V_θ is the same
    reward's, exact) is what lets Φ carry to layouts it never saw.

    Args:
        engine: a fitted :class:`irl.TODIRL` (its ``layout``, ``reward``,
            ``terminal_reward`` and ``gamma``).
        training: a product, or a list of products or ``(product, demonstrations)``
            pairs (the demonstrations are not read); all must run the engine's DFA.
        hidden: the MLP's hidden widths.
        steps: optimiser steps.
        lr: AdamW's learning rate.
        weight_decay: AdamW's weight decay.
        seed: seeds the initialisation.

    Returns:
        the potential, with its root mean square error on the training states.

    Raises:
        RuntimeError: the engine is not fitted.
        ValueError: the engine's input has no DFA state (MaxEntIRL), products run
            different DFAs, none has a live state, or ``steps`` is not positive.
        LayoutError: a product's features do not fit the engine's layout.
    """
    layout: FeatureLayout | None = getattr(engine, "layout", None)
    if layout is None:
        raise RuntimeError(f"{type(engine).__name__} is not fitted: call fit() or load() first")
    if not layout.num_dfa_states:
        raise ValueError("this engine's input has no DFA state (MaxEntIRL): a potential needs q")
    if int(steps) < 1:
        raise ValueError(f"steps must be positive, got {steps}")
    items = training if isinstance(training, (list, tuple)) else [training]
    products = [p[0] if isinstance(p, tuple) else p for p in items]
    if not products:
        raise ValueError("feature_potential needs at least one training product")
    dfa = products[0].dfa
    inputs, targets = [], []
    for k, prod in enumerate(products):
        if prod.dfa != dfa:
            raise ValueError(f"training product {k} runs another DFA than product 0")
        layout.check(prod, what="this potential's engine")
        value, _ = _soft_value(engine, prod)
        live = ~np.asarray(prod.absorbing, dtype=bool)
        inputs.append(state_inputs(prod, layout)[live])
        targets.append(value[live])
    x = torch.from_numpy(np.ascontiguousarray(np.concatenate(inputs)))
    y = torch.from_numpy(np.concatenate(targets))
    if y.numel() == 0:
        raise ValueError("the training products have no live state to fit a potential on")
    mean, scale = float(y.mean()), float(y.std()) if y.numel() > 1 else 1.0
    scale = scale if scale > 0 else 1.0
    net = StateOnlyRewardMLP(
        layout.feature_dim, layout.num_dfa_states, layout.num_actions, hidden, seed=seed
    )
    optimiser = torch.optim.AdamW(net.parameters(), lr=lr, weight_decay=weight_decay)
    goal = (y - mean) / scale
    for _ in range(int(steps)):
        optimiser.zero_grad()
        loss = torch.mean((net(x) - goal) ** 2)
        loss.backward()
        optimiser.step()
    model = _Standardized(net, mean, scale)
    with torch.no_grad():
        rmse = float(torch.sqrt(torch.mean((model(x) - y) ** 2)))
    absorbing = np.zeros(layout.num_dfa_states, dtype=bool)
    absorbing[sorted(set(dfa.accepting) | set(dfa.traps))] = True
    return FeaturePotential(model, layout, absorbing, float(engine.gamma), training_rmse=rmse)


def soft_values(engine: Any, prod: Any) -> np.ndarray:
    """``V_θ`` (N,) of the engine's reward on ``prod`` (3.4), its terminal rewards on
    absorbing states: what :func:`feature_potential` regresses on (for checks on
    held-out layouts)."""
    return _soft_value(engine, prod)[0]


def _dfa_states(q: ArrayLike, num_dfa_states: int) -> np.ndarray:
    """``q`` as a flat int64 array of DFA states, each in 0..num_dfa_states − 1.

    Raises:
        LayoutError: a q is not a DFA state (a negative one included: numpy would read
            it from the end).
    """
    q = np.asarray(q, dtype=np.int64).reshape(-1)
    bad = q[(q < 0) | (q >= num_dfa_states)]
    if bad.size:
        raise LayoutError(
            f"DFA state {int(bad[0])} is not one of the potential's 0..{num_dfa_states - 1}"
        )
    return q


def _soft_value(engine: Any, prod: Any) -> tuple[np.ndarray, np.ndarray]:
    """``V_θ`` (N,) and the soft policy (N, A) of the engine's reward on ``prod``: (3.4)–(3.5)
    with the engine's terminal rewards on absorbing states."""
    _, value, policy = soft_value_iteration(
        prod, engine.reward(prod), engine.gamma, terminal=engine.terminal_reward(prod)
    )
    return value, policy


def _occupancy(prod: Any, policy: np.ndarray, gamma: float) -> np.ndarray:
    """Discounted occupancy ``d = Σ_t γ^t μ_t`` of ``policy`` from ``prod.initial``, (N,):
    ``(I − γ P_π^T) d = μ_0`` with the chain stopped at absorbing states."""
    absorbing = np.asarray(prod.absorbing, dtype=bool)
    chain = policy_chain(prod.transitions, policy, absorbing)
    n = prod.num_states
    system = (sp.identity(n, format="csc") - gamma * chain.T).tocsc()
    return np.asarray(spla.spsolve(system, np.asarray(prod.initial, dtype=np.float64)))

"""A learned TODIRL reward as the reward of a Gymnasium environment.

:class:`RewardWrapper` sits on a :class:`automata.wrappers.TaskWrapper` and pays,
for the step ``x_t --a_t--> x_{t+1}`` of the product ``x = (s, q)``,

    r_t = R_θ(obs(s_t) ⊕ onehot(q_t) ⊕ onehot(a_t))  +  γ R_θ^term(x_{t+1})  [x_{t+1} absorbing]

— the reward of the state left and the action taken, plus, on entering success
or failure, the terminal reward (the same network with the action part zeroed,
docs/semantics.md, Semantics 5 and (3.4)), discounted once so that the
episode's discounted return under γ is the product's soft-Bellman return.
``obs(s)`` comes from ``features(env.unwrapped)``, the same observation
features the model was trained on (the enumerated MDP's ``features``); the
network's inputs are built by :func:`irl.models.state_inputs`.

A reward of the state alone (a model with ``reads_action = False``, TODIRL's
default among them) can be paid in a second form with the same discounted
return, ``form="progress"``:

    r'_t = γ (Φ(x_{t+1}) − Φ(x_t)),   Φ(x) = R_θ(x) / (1 − γ) live,  R_θ^term(x) absorbing

— Φ(x) is the value of receiving x's reward forever, so that
``Σ_t γ^t r'_t = Σ_t γ^t r_t − Φ(x_0)`` along any episode that ends in an
absorbing state (the identity is exact; ``Φ(x_0)`` does not depend on the
policy). A learned reward is identified only up to such rewrites; this one
pays nothing while the stage's value stays put and the change of value when
it moves, so a learner's credit for a subgoal arrives on the step that reaches
it instead of as a small change of the per-step rate over all later steps
(docs/runtime.md, "stable-baselines3"). The progress form is potential-based
shaping of r_t with the potential R_θ(x)/(1 − γ) on live x and 0 on absorbing x:
it tells the learner what the fitted stage levels say, and nothing where they
are nearly equal.

``potential=Ψ`` adds potential-based shaping to either form (a model that reads
the action too), with a per-DFA-state potential (:func:`irl.shaping.stage_potential`:
each stage's mean soft value on the training product) or one of obs(s) and q
(:func:`irl.shaping.feature_potential`: a regression of that soft value, read
from the same features as the reward), 0 on absorbing states either way:

    r^Ψ_t = r_t + γ Ψ(x_{t+1}) − Ψ(x_t)      (r'_t in place of r_t in the progress form)

— along any episode that ends absorbed the return gains exactly ``−Ψ(x_0)``,
so the optimal policies stay r_t's (Ng et al. 1999; irl/shaping.py).

An episode that the environment itself terminates in a live DFA state (a hole
or lava the task does not name) has no future: both Φ and Ψ of that last state
are taken as 0, as potential-based shaping requires of terminal states, so the
two identities above hold on such episodes too. On truncation (a time limit)
the last state keeps its potential: the learner bootstraps from it.

:class:`VectorRewardWrapper` does the same for a ``SyncVectorEnv`` of task
wrappers with one batched forward pass per step, on CPU or GPU.
:func:`relabel` gives a transition's learned reward under every DFA state (for
off-policy learners).
"""

from __future__ import annotations

import copy
import io
import os
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, SupportsFloat

import numpy as np
import torch

try:
    import gymnasium as gym
except ImportError as err:  # pragma: no cover - the gym extra is part of the dev install
    raise ImportError('irl.reward_wrapper needs Gymnasium: pip install "todirl[gym]"') from err

from automata.atomic import write_atomic
from automata.wrappers import DFATable, TaskVectorEnv, TaskWrapper
from irl._numpy_forward import numpy_forward
from irl.models import FeatureLayout, LayoutError, StageLevelReward, state_inputs
from irl.shaping import FeaturePotential, Potential, StagePotential

FeatureFn = Callable[[Any], np.ndarray]
"""Maps the unwrapped environment to obs(s) of its current state, shape (d,)."""

RewardCombine = Literal["learned", "sum"]
RewardForm = Literal["reward", "progress"]

__all__ = [
    "FeatureFn",
    "LearnedReward",
    "RewardWrapper",
    "VectorRewardWrapper",
    "export_reward",
    "relabel",
]


@dataclass(frozen=True)
class _Rows:
    """Batch rows seen as a product by :func:`irl.models.state_inputs` (features, one-hot q)."""

    features: np.ndarray  # (B, d)
    onehot: np.ndarray  # (B, |Q|)
    dfa: Any = None
    num_actions: int = 0
    mdp: Any = None

    def dfa_onehot(self) -> np.ndarray:
        return self.onehot


class LearnedReward:
    """A fitted TODIRL (or MaxEntIRL) reward network evaluated on batches of (obs(s), q, a).

    Args:
        engine: a fitted :class:`irl.TODIRL` / :class:`irl.MaxEntIRL` (its ``model``,
            ``layout`` and ``gamma`` are used).
        device: where the network runs (default: the engine's device).

    Raises:
        RuntimeError: the engine is not fitted.
    """

    def __init__(self, engine: Any, *, device: torch.device | str | None = None) -> None:
        model, layout = getattr(engine, "model", None), getattr(engine, "layout", None)
        if model is None or layout is None:
            raise RuntimeError(f"{type(engine).__name__} is not fitted: call fit() or load() first")
        self.layout: FeatureLayout = layout
        self.gamma = float(engine.gamma)
        self.device = torch.device(device) if device is not None else engine.device
        # a copy: moving it to ``device`` or training the engine on does not touch the other
        self.model = copy.deepcopy(model).to(self.device).eval()
        self.dtype = next(self.model.parameters()).dtype
        #: the network as numpy matrix products on the CPU (None: torch runs it), a
        #: fraction of a one-row torch forward's per-call cost (irl/_numpy_forward.py)
        self._numpy = numpy_forward(self.model) if self.device.type == "cpu" else None
        self._eye_q = np.eye(max(layout.num_dfa_states, 1))
        self._eye_a = np.eye(layout.num_actions)
        # (Q, A + 1, |Q| + A) ``onehot(q) ⊕ onehot(a)``, a = A: the action part zeroed
        # (terminal); no q part for a model without one: the tail of one input row
        q_part = self._eye_q if layout.num_dfa_states else np.zeros((1, 0))
        a_part = np.concatenate([self._eye_a, np.zeros((1, layout.num_actions))])
        self._tails = np.concatenate(
            [
                np.repeat(q_part[:, None], len(a_part), axis=1),
                np.repeat(a_part[None], len(q_part), axis=0),
            ],
            axis=2,
        )
        #: reads_action False: R_θ(x, a) = R_θ(x) = R_θ^term(x), the terminal form for both
        self.state_only = not getattr(self.model, "reads_action", True)
        #: (|Q|,) R_θ by DFA state, for a model that reads neither obs(s) nor the action
        #: (StageLevelReward): one forward at construction, a lookup per step after that
        self.by_stage: np.ndarray | None = None
        if isinstance(self.model, StageLevelReward) and layout.num_dfa_states:
            q = np.arange(layout.num_dfa_states)
            self.by_stage = self._forward(np.zeros((q.size, layout.feature_dim)), q, None)

    def check(self, table: DFATable, num_actions: int, features: np.ndarray | None) -> None:
        """Refuses an environment the model cannot read (:meth:`FeatureLayout.check`).

        Args:
            table: the task wrapper's DFA table.
            num_actions: the environment's number of (discrete) actions.
            features: one obs(s) row, or None when it cannot be computed yet.

        Raises:
            LayoutError: features, actions or DFA differ from the training product's.
        """
        d = self.layout.feature_dim if features is None else int(np.asarray(features).size)
        view = _Rows(np.zeros((1, d)), np.zeros((1, table.num_states)), table.dfa, num_actions)
        self.layout.check(view, what="this reward model")

    def _inputs(self, features: np.ndarray, q: np.ndarray, actions: np.ndarray | None) -> Any:
        layout = self.layout
        features = np.asarray(features, dtype=np.float64).reshape(len(q), layout.feature_dim)
        onehot = self._eye_q[q] if layout.num_dfa_states else np.zeros((len(q), 0))
        base = state_inputs(_Rows(features, onehot), layout)
        a = self._eye_a[actions] if actions is not None else np.zeros((len(q), layout.num_actions))
        return np.concatenate([base, a], axis=1)

    def evaluate(
        self,
        features: np.ndarray,
        q: np.ndarray,
        actions: np.ndarray | None,
    ) -> np.ndarray:
        """R_θ on a batch: ``(B,)`` float64.

        Args:
            features: ``(B, d)`` obs(s).
            q: ``(B,)`` DFA states.
            actions: ``(B,)`` actions, or None for the terminal reward (action part zeroed).
        """
        q = np.asarray(q, dtype=np.int64).reshape(-1)
        if q.size == 0:
            return np.zeros(0)
        if self.by_stage is not None:
            return self.by_stage[q]
        return self._forward(features, q, actions)

    def _forward(self, features: np.ndarray, q: np.ndarray, actions: np.ndarray | None) -> Any:
        return self._run(self._inputs(features, q, actions))

    def _run(self, x: np.ndarray) -> np.ndarray:
        """R_θ of the (B, D) float64 input rows, ``(B,)`` float64."""
        if self._numpy is not None:
            return self._numpy(x)
        with torch.inference_mode():
            out = self.model(torch.from_numpy(x).to(self.device, self.dtype)).reshape(-1)
        return out.to(torch.float64).cpu().numpy()

    def progress_potential(
        self, table: DFATable, features: np.ndarray, q: np.ndarray
    ) -> np.ndarray:
        """Φ(x) of the progress form (module docstring), ``(B,)``: R_θ(x) / (1 − γ) on live
        x, R_θ^term(x) on absorbing x (not the stage potential Ψ of ``potential=``).

        Raises:
            ValueError: the model reads the action (its reward is not one of the state).
        """
        if not self.state_only:
            raise ValueError(
                f"form='progress' needs a reward of the state alone; {type(self.model).__name__}"
                " reads the action (use form='reward')"
            )
        q = np.asarray(q, dtype=np.int64).reshape(-1)
        r = self.evaluate(features, q, None)
        return np.where(table.absorbing[q], r, r / (1.0 - self.gamma))

    def progress_value(self, table: DFATable, features: np.ndarray, q: int) -> float:
        """:meth:`progress_potential` of one product state (obs(s) ``(d,)`` float64, DFA
        state q), without the batch's bookkeeping (what :class:`RewardWrapper` evaluates
        once a step in the progress form)."""
        if self.by_stage is not None:
            r = float(self.by_stage[q])
        else:
            tail = self._tails[q if self.layout.num_dfa_states else 0, -1]
            r = float(self._run(np.concatenate([features.reshape(-1), tail])[None])[0])
        return r if table.absorbing[q] else r / (1.0 - self.gamma)

    def progress_rewards(
        self,
        table: DFATable,
        features: np.ndarray,
        q: np.ndarray,
        next_features: np.ndarray,
        next_q: np.ndarray,
    ) -> np.ndarray:
        """``r'_t = γ (Φ(x_{t+1}) − Φ(x_t))`` of a batch of transitions, ``(B,)``; 0 on
        those that leave an absorbing state."""
        q = np.asarray(q, dtype=np.int64).reshape(-1)
        both = self.progress_potential(
            table,
            np.concatenate([np.asarray(features), np.asarray(next_features)]).reshape(
                2 * q.size, -1
            ),
            np.concatenate([q, np.asarray(next_q, dtype=np.int64).reshape(-1)]),
        )
        out = self.gamma * (both[q.size :] - both[: q.size])
        out[table.absorbing[q]] = 0.0
        return out

    def step_reward(
        self,
        table: DFATable,
        features: np.ndarray,
        q: int,
        action: int,
        next_features: np.ndarray,
        next_q: int,
    ) -> float:
        """:meth:`step_rewards` of one transition from a live q (what
        :class:`RewardWrapper` pays a step), without the batch's bookkeeping.

        Args:
            table: the task's DFA table.
            features: ``(d,)`` float64 obs(s); ``next_features``: obs(s').
            q: a live DFA state; ``next_q``: where the step went.
            action: the action taken.

        Raises:
            ValueError: the action is not one of the model's.
        """
        if not 0 <= action < self.layout.num_actions:
            raise ValueError(f"action {action} is not one of the {self.layout.num_actions}")
        enters = bool(table.absorbing[next_q])
        if self.by_stage is not None:
            level = float(self.by_stage[q])
            return level + self.gamma * float(self.by_stage[next_q]) if enters else level
        has_q = self.layout.num_dfa_states > 0
        row = np.concatenate([features.reshape(-1), self._tails[q if has_q else 0, action]])
        if enters:
            end = self._tails[next_q if has_q else 0, -1]
            x = np.stack([row, np.concatenate([next_features.reshape(-1), end])])
        else:
            x = row[None]
        r = self._run(x)
        return float(r[0]) + self.gamma * float(r[1]) if enters else float(r[0])

    def step_rewards(
        self,
        table: DFATable,
        features: np.ndarray,
        q: np.ndarray,
        actions: np.ndarray,
        next_features: np.ndarray,
        next_q: np.ndarray,
    ) -> np.ndarray:
        """``r_t`` of a batch of product transitions (see the module docstring), ``(B,)``.

        A transition that leaves an absorbing state earns nothing (the product takes
        no action there).
        """
        q = np.asarray(q, dtype=np.int64).reshape(-1)
        next_q = np.asarray(next_q, dtype=np.int64).reshape(-1)
        live = ~table.absorbing[q]
        enters = live & table.absorbing[next_q]
        out = np.zeros(q.size)
        rows = np.flatnonzero(live)
        ends = np.flatnonzero(enters)
        if rows.size + ends.size == 0:
            return out
        if self.by_stage is not None:
            out[rows] = self.by_stage[q[rows]]
            out[ends] += self.gamma * self.by_stage[next_q[ends]]
            return out
        x = np.concatenate(
            [
                self._inputs(np.asarray(features)[rows], q[rows], np.asarray(actions)[rows]),
                self._inputs(np.asarray(next_features)[ends], next_q[ends], None),
            ]
        )
        r = self._run(x)
        out[rows] = r[: rows.size]
        out[ends] += self.gamma * r[rows.size :]
        return out


class _Exported(torch.nn.Module):
    """forward(obs (B, d) float, q (B,) int64, action (B,) int64; -1: terminal) -> (B,);
    potential_of(obs, q) -> (B,) float64; buffer ``gamma`` () float64 (see export_reward)."""

    q_ids: torch.Tensor
    a_ids: torch.Tensor
    gamma: torch.Tensor

    def __init__(
        self,
        model: torch.nn.Module,
        layout: FeatureLayout,
        potential: torch.nn.Module,
        gamma: float,
    ) -> None:
        super().__init__()
        self.model = model
        self.shaping = potential
        self.register_buffer("q_ids", torch.arange(layout.num_dfa_states))
        self.register_buffer("a_ids", torch.arange(layout.num_actions))
        self.register_buffer("gamma", torch.tensor(gamma, dtype=torch.float64))

    def forward(self, obs: torch.Tensor, q: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        dtype = obs.dtype
        onehot_q = (q[:, None] == self.q_ids[None, :]).to(dtype)
        onehot_a = (action[:, None] == self.a_ids[None, :]).to(dtype)  # -1: all zero
        return self.model(torch.cat([obs, onehot_q, onehot_a], dim=1)).reshape(-1)

    def potential_of(self, obs: torch.Tensor, q: torch.Tensor) -> torch.Tensor:
        onehot_q = (q[:, None] == self.q_ids[None, :]).to(torch.float64)
        return self.shaping(obs, onehot_q)


def export_reward(
    engine: Any, path: str | os.PathLike[str], *, potential: Potential | None = None
) -> Path:
    """Saves the learned reward as a TorchScript function of (observation, q, action).

    The file loads with ``torch.jit.load(path)`` alone — no todirl code — and
    ``f(obs, q, action)`` takes ``obs`` (B, d) in the network's dtype (float32 by
    default), ``q`` and ``action`` (B,) int64, and returns R_θ (B,); ``action = -1``
    gives the terminal reward (action part zeroed, docs/semantics.md (3.4)). A
    model without q in its input (MaxEntIRL) is refused. Written atomically
    (docs/CONTRACTS.md, "Writing files").

    The module also carries ``f.gamma`` (a float64 buffer, the engine's γ) and the
    method ``f.potential_of(obs, q)`` → (B,) float64: the shaping potential Ψ —
    a stage potential's Ψ_q, a feature potential's Φ(obs, q), 0 without
    ``potential`` — 0 on absorbing q either way. What
    ``RewardWrapper(..., potential=Ψ)`` pays for a step ``(obs, q) --a--> (obs', q')``
    from a live q is then, without todirl,

        r = f(obs, q, a) + γ f(obs', q', −1) [q' absorbs]
            + γ f.potential_of(obs', q') − f.potential_of(obs, q)

    (q' absorbs: an accepting state or a trap of the task's DFA; where the environment
    itself ends the episode in a live q', take ``f.potential_of(obs', q')`` as 0, as
    the wrappers do).

    Raises:
        RuntimeError: the engine is not fitted.
        ValueError: the model's input has no DFA state, or ``potential``'s γ differs.
        LayoutError: ``potential`` has another number of DFA states, or (a feature
            potential) reads features of another width or was fitted for another DFA
            (fingerprint). The engine keeps no DFA, so its absorbing set is not checked
            here: the wrappers check it against the task's.
    """
    learned = LearnedReward(engine, device="cpu")
    layout = learned.layout
    if not layout.num_dfa_states:
        raise ValueError("this model's input has no DFA state (MaxEntIRL): export needs TODIRL")
    if potential is None:
        q_count = layout.num_dfa_states
        none = ("unseen",) * q_count
        zero = StagePotential(np.zeros(q_count), none, np.zeros(q_count, bool), learned.gamma)
        shaping = zero.module()
    else:
        _check_potential(potential, learned, potential.absorbing)  # no DFA to compare
        shaping = copy.deepcopy(potential.module())
    module = _Exported(learned.model, layout, shaping, learned.gamma).eval()
    b = 2
    obs = torch.zeros(b, layout.feature_dim, dtype=learned.dtype)
    q = torch.zeros(b, dtype=torch.int64)
    methods = {
        "forward": (obs, q, torch.full((b,), -1, dtype=torch.int64)),
        "potential_of": (obs, q),
    }
    buffer = io.BytesIO()
    with torch.no_grad(), warnings.catch_warnings():
        # torch 2.13 marks TorchScript deprecated in favour of torch.export, whose files
        # need torch.export.load and are far slower to write; TorchScript still loads everywhere
        warnings.filterwarnings("ignore", category=DeprecationWarning, module=r"torch\.jit")
        traced = torch.jit.trace_module(module, methods, check_trace=False)
        torch.jit.save(traced, buffer)
    return write_atomic(path, buffer.getvalue())


def relabel(
    reward: LearnedReward,
    table: DFATable,
    features: np.ndarray,
    actions: np.ndarray,
    next_features: np.ndarray,
    next_columns: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The same transitions ``s --a--> s'`` under every DFA state (counterfactual experience).

    Args:
        reward: the learned reward.
        table: the task's DFA table (e.g. ``TaskWrapper.table``).
        features: ``(B, d)`` obs(s); ``actions``: ``(B,)``.
        next_features: ``(B, d)`` obs(s'); ``next_columns``: ``(B,)`` table columns of
            the letters of s' (``info["letter"]`` through ``table.column``).

    Returns:
        ``(q, next_q, rewards, terminated)``, each ``(B * Q_live,)`` over the pairs
        (transition b, non-absorbing q), transition-major: the DFA state relabelled
        from, where the product goes, r_t as :class:`RewardWrapper` pays it, and
        whether ``next_q`` absorbs.
    """
    from automata.wrappers import counterfactual

    q_all, next_all, _, _ = counterfactual(table, next_columns)
    live = ~table.absorbing[q_all]  # absorbing q take no action: nothing to relabel
    b = np.nonzero(live)[0]
    q, next_q = q_all[live], next_all[live]
    features = np.asarray(features).reshape(len(next_columns), -1)
    next_features = np.asarray(next_features).reshape(len(next_columns), -1)
    rewards = reward.step_rewards(
        table, features[b], q, np.asarray(actions)[b], next_features[b], next_q
    )
    return q, next_q, rewards, table.absorbing[next_q]


def _task_wrapper(env: Any) -> TaskWrapper:
    """The TaskWrapper in a wrapper stack (raises when there is none)."""
    inner = env
    while True:
        if isinstance(inner, TaskWrapper):
            return inner
        if not isinstance(inner, gym.Wrapper):
            raise TypeError(
                f"{type(env).__name__} has no automata.wrappers.TaskWrapper in its stack; "
                "wrap the environment in TaskWrapper(env, task, labels=...) first"
            )
        inner = inner.env


def _num_actions(space: Any) -> int:
    if not isinstance(space, gym.spaces.Discrete):
        raise LayoutError(f"a TODIRL reward reads one-hot discrete actions; the env has {space}")
    return int(space.n)


def _check_form(
    form: str, learned: LearnedReward, potential: Potential | None, table: DFATable
) -> RewardForm:
    if form not in ("reward", "progress"):
        raise ValueError(f"form must be 'reward' or 'progress', got {form!r}")
    if form == "progress" and not learned.state_only:
        raise ValueError(
            f"form='progress' needs a reward of the state alone; {type(learned.model).__name__}"
            " reads the action (use form='reward'; potential= shapes either form)"
        )
    if potential is not None:
        _check_potential(potential, learned, table.absorbing)
    return form  # type: ignore[return-value]


def _check_potential(potential: Potential, learned: LearnedReward, absorbing: np.ndarray) -> None:
    if not isinstance(potential, (StagePotential, FeaturePotential)):
        raise TypeError(
            "potential must be an irl.shaping.StagePotential or FeaturePotential, got "
            f"{type(potential).__name__}"
        )
    if potential.num_dfa_states != learned.layout.num_dfa_states or not np.array_equal(
        potential.absorbing, absorbing
    ):
        raise LayoutError(
            f"the potential is for a DFA of {potential.num_dfa_states} states absorbing at "
            f"{np.flatnonzero(potential.absorbing).tolist()}; the task's has {absorbing.size}, "
            f"absorbing at {np.flatnonzero(absorbing).tolist()}"
        )
    theirs = learned.layout
    ours_fp = (
        potential.layout.dfa_fingerprint
        if isinstance(potential, FeaturePotential)
        else potential.dfa_fingerprint
    )
    if None not in (ours_fp, theirs.dfa_fingerprint) and ours_fp != theirs.dfa_fingerprint:
        raise LayoutError(
            f"the potential was computed for the DFA with fingerprint {ours_fp}, the reward "
            f"model for {theirs.dfa_fingerprint}"
        )
    if isinstance(potential, FeaturePotential) and potential.feature_dim != theirs.feature_dim:
        raise LayoutError(
            f"the potential reads obs(s) of dimension {potential.feature_dim}, the reward "
            f"model {theirs.feature_dim}: both must read the wrapper's features"
        )
    if potential.gamma != learned.gamma:
        raise ValueError(
            f"the potential was computed under γ = {potential.gamma}, the reward's γ is "
            f"{learned.gamma}: shaping keeps the optimal policies only under one γ"
        )


def _combine(mode: RewardCombine, env_reward: Any, learned: Any) -> Any:
    return learned if mode == "learned" else env_reward + learned


class RewardWrapper(gym.Wrapper):
    """Pays a learned TODIRL reward on a task-wrapped environment (one step, one row).

    Args:
        task_env: an environment with a :class:`~automata.wrappers.TaskWrapper` in its stack.
        model: a fitted :class:`irl.TODIRL` (or MaxEntIRL).
        features: ``features(env.unwrapped)`` = obs(s) of the current state, shape (d,).
        reward: ``"learned"`` (default) replaces the reward from below, ``"sum"`` adds to it.
        device: where the network runs (default: the engine's).
        form: ``"reward"`` (default) pays r_t, ``"progress"`` the same return as the
            change of value r'_t (module docstring; a reward of the state alone only).
        potential: Ψ (:func:`irl.shaping.stage_potential` or
            :func:`irl.shaping.feature_potential`): adds ``γ Ψ(x') − Ψ(x)`` to every
            step of either form (module docstring); None: no shaping.

    ``info["learned_reward"]`` holds the learned part of each step's reward.

    Raises:
        LayoutError: the model's features, actions or DFA do not fit this environment —
            at construction, or at the first reset when obs(s) cannot be computed before
            one.
        ValueError: an unknown option, ``form="progress"`` with a model that reads
            the action, or a potential computed under another γ.
        LayoutError (potential): a potential of another DFA, or a feature potential
            that reads features of another width than the model's.
    """

    def __init__(
        self,
        task_env: gym.Env,
        model: Any,
        *,
        features: FeatureFn,
        reward: RewardCombine = "learned",
        device: torch.device | str | None = None,
        form: RewardForm = "reward",
        potential: Potential | None = None,
    ) -> None:
        super().__init__(task_env)
        if reward not in ("learned", "sum"):
            raise ValueError(f"reward must be 'learned' or 'sum', got {reward!r}")
        self.task_wrapper = _task_wrapper(task_env)
        self.learned = LearnedReward(model, device=device)
        self.form = _check_form(form, self.learned, potential, self.task_wrapper.table)
        self.potential = potential
        self.features = features
        self.combine = reward
        self._num_actions = _num_actions(task_env.action_space)
        self._checked = False
        try:
            probe = np.asarray(features(task_env.unwrapped))
        except Exception:  # e.g. a grid that exists only after reset: check there
            probe = None
        self.learned.check(self.task_wrapper.table, self._num_actions, probe)
        self._checked = probe is not None
        self._feat = np.zeros(0)
        self._q = 0
        self._paid = False
        #: Ψ(x_t) (potential=) and Φ(x_t) (the progress form) of the current state, once
        #: evaluated (None: not yet in this episode)
        self._psi: float | None = None
        self._phi: float | None = None

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        obs, info = self.env.reset(seed=seed, options=options)
        self._feat = np.asarray(self.features(self.env.unwrapped), dtype=np.float64)
        if not self._checked:
            self.learned.check(self.task_wrapper.table, self._num_actions, self._feat)
            self._checked = True
        self._q = self.task_wrapper.task_state
        self._paid = False
        self._psi = self._phi = None  # Ψ(x_0), Φ(x_0): evaluated at the first step
        return obs, info

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        obs, env_reward, terminated, truncated, info = self.env.step(action)
        table = self.task_wrapper.table
        feat2 = np.asarray(self.features(self.env.unwrapped), dtype=np.float64)
        q, q2 = self._q, self.task_wrapper.task_state
        ends_live = bool(terminated) and not table.absorbing[q2]  # no future: Φ = Ψ = 0 there
        if self.form == "progress":  # nothing once absorbed: Φ(x_0) was the whole return
            # γ (Φ(x_{t+1}) − Φ(x_t)), Φ(x_t) kept from the last step (one evaluation a step)
            phi = self._phi
            if phi is None:
                phi = self.learned.progress_value(table, self._feat, q)
            self._phi = 0.0 if ends_live else self.learned.progress_value(table, feat2, q2)
            learned = 0.0 if table.absorbing[q] else self.learned.gamma * (self._phi - phi)
        elif table.absorbing[q]:  # the reset state absorbed: its terminal reward, once
            learned = 0.0
            if not self._paid:
                learned = float(self.learned.evaluate(self._feat[None], np.array([q]), None)[0])
        else:
            learned = self.learned.step_reward(table, self._feat, q, action, feat2, q2)
        if self.potential is not None:  # 0 on leaving an absorbing state: Ψ is 0 there
            # γ Ψ(x_{t+1}) − Ψ(x_t), Ψ(x_t) kept from the last step (one evaluation a step)
            psi = self._psi
            if psi is None:
                psi = self.potential.value(self._feat, q)
            self._psi = 0.0 if ends_live else self.potential.value(feat2, q2)
            learned += self.potential.gamma * self._psi - psi
        self._paid = self._paid or bool(table.absorbing[q2])
        self._feat, self._q = feat2, q2
        info["learned_reward"] = learned
        return obs, _combine(self.combine, env_reward, learned), terminated, truncated, info


class VectorRewardWrapper(gym.vector.VectorWrapper):
    """The learned reward on a ``TaskVectorEnv`` or a ``SyncVectorEnv`` of task-wrapped envs.

    One forward pass per step over the sub-environments (on ``device``); obs(s) is
    read from each sub-environment in this process, so the vector env must be a
    ``gymnasium.vector.SyncVectorEnv`` in the default (next-step) autoreset mode.
    Sub-environments that autoreset in a step earn 0 there. Arguments (``form`` and
    ``potential`` included) as :class:`RewardWrapper`; ``infos["learned_reward"]``
    is ``(n,)``.

    Raises:
        TypeError: not a SyncVectorEnv, or (other than a TaskVectorEnv) sub-environments
            without a TaskWrapper.
        ValueError: another autoreset mode, or a form and potential
            :class:`RewardWrapper` refuses.
        LayoutError: the model does not fit the environments.
    """

    def __init__(
        self,
        env: gym.vector.VectorEnv,
        model: Any,
        *,
        features: FeatureFn,
        reward: RewardCombine = "learned",
        device: torch.device | str | None = None,
        form: RewardForm = "reward",
        potential: Potential | None = None,
    ) -> None:
        super().__init__(env)
        if reward not in ("learned", "sum"):
            raise ValueError(f"reward must be 'learned' or 'sum', got {reward!r}")
        base = env.unwrapped
        if not isinstance(base, gym.vector.SyncVectorEnv):
            raise TypeError(
                f"VectorRewardWrapper reads obs(s) from each sub-environment in this process: "
                f"it needs a SyncVectorEnv, got {type(base).__name__}; with AsyncVectorEnv wrap "
                "each sub-environment in irl.RewardWrapper instead"
            )
        mode = base.metadata.get("autoreset_mode", gym.vector.AutoresetMode.NEXT_STEP)
        if mode != gym.vector.AutoresetMode.NEXT_STEP:
            raise ValueError(f"VectorRewardWrapper needs the next-step autoreset mode, got {mode}")
        self.sub_envs = list(base.envs)
        if isinstance(base, TaskVectorEnv):  # the DFAs are the vector env's own
            self.table = base.table
        else:
            tables = [_task_wrapper(e).table for e in self.sub_envs]
            if any(t.dfa != tables[0].dfa for t in tables):
                raise ValueError("the sub-environments' task wrappers run different DFAs")
            self.table = tables[0]
        self.learned = LearnedReward(model, device=device)
        self.form = _check_form(form, self.learned, potential, self.table)
        self.potential = potential
        self.features = features
        self.combine = reward
        self.learned.check(self.table, _num_actions(base.single_action_space), None)
        self._checked = False
        n = len(self.sub_envs)
        self._feat = np.zeros((n, self.learned.layout.feature_dim))
        self._q = np.zeros(n, dtype=np.int64)
        self._reset_next = np.zeros(n, dtype=bool)

    def _read(self) -> np.ndarray:
        return np.stack(
            [np.asarray(self.features(e.unwrapped), dtype=np.float64) for e in self.sub_envs]
        )

    def reset(
        self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        obs, infos = self.env.reset(seed=seed, options=options)  # type: ignore[arg-type]
        feats = self._read()
        if not self._checked:
            self.learned.check(self.table, self.learned.layout.num_actions, feats[0])
            self._checked = True
        self._feat = feats
        self._q = np.asarray(infos["task_state"], dtype=np.int64)
        self._reset_next[:] = False
        return obs, infos

    def step(self, actions: Any) -> tuple[Any, Any, Any, Any, dict[str, Any]]:
        obs, env_rewards, terminated, truncated, infos = self.env.step(actions)
        feats = self._read()
        q2 = np.asarray(infos["task_state"], dtype=np.int64)
        q = np.where(self._reset_next, self.table.initial, self._q)
        if self.form == "progress":
            learned = self.learned.progress_rewards(self.table, self._feat, q, feats, q2)
        else:
            learned = self.learned.step_rewards(
                self.table, self._feat, q, np.asarray(actions), feats, q2
            )
        if self.potential is not None:
            learned += self.potential.shaping_rewards(self._feat, q, feats, q2)
        ends = np.flatnonzero(np.asarray(terminated, dtype=bool) & ~self.table.absorbing[q2])
        if ends.size:  # terminated by the env in a live DFA state: Φ = Ψ = 0 there
            gamma = self.learned.gamma
            if self.form == "progress":
                learned[ends] -= gamma * self.learned.progress_potential(
                    self.table, feats[ends], q2[ends]
                )
            if self.potential is not None:
                learned[ends] -= gamma * self.potential.values_at(feats[ends], q2[ends])
        learned[self._reset_next] = 0.0  # these sub-environments were reset, not stepped
        self._feat, self._q = feats, q2
        self._reset_next = np.logical_or(terminated, truncated)
        infos["learned_reward"] = learned
        return obs, _combine(self.combine, env_rewards, learned), terminated, truncated, infos

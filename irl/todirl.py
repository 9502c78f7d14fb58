"""TODIRL (seed Algorithm 1) and the memoryless MaxEnt IRL baseline, on one engine.

Each training step (docs/semantics.md, "The TODIRL equations"):

1. one forward pass of R_θ over all (x, a) — and over absorbing x with the
   action input zeroed, the terminal reward;
2. soft value iteration (3.4)–(3.5) to tolerance, warm-started from the
   previous step's Q;
3. ``g = n − n(x) π`` (3.7) and one adjoint solve ``(I − γM)ᵀ λ = g`` (3.6),
   warm-started from the previous λ;
4. one backward pass of R_θ with upstream gradient λ (``γ μ`` for terminal
   rewards) — that is ∂L_D/∂θ — and one optimiser step.

``∂Q/∂θ`` is never formed and value iteration is never unrolled through
autograd. The optimiser maximises the *mean* log-likelihood ``L_D / Σn`` (so a
learning rate does not depend on the number of demonstrations); the history
reports L_D itself.

:class:`MaxEntIRL` is the same engine on ``product.memoryless()`` with an input
that has no DFA state; its policies are lifted back to the task product.
"""

from __future__ import annotations

import contextlib
import functools
import math
import time
import warnings
from collections.abc import Iterable
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path
from typing import Any, ClassVar, Self

import numpy as np
import torch
from torch import nn

from automata.mdp import DEFAULT_GAMMA, check_gamma
from irl.adjoint import adjoint_solve, likelihood_residual, log_likelihood
from irl.checkpoint import (
    CheckpointError,
    build_model,
    load_checkpoint,
    model_class,
    save_checkpoint,
)
from irl.models import (
    MODEL_CLASSES,
    REWARD_MODELS,
    FeatureLayout,
    PairInputs,
    build_reward_model,
    pair_inputs,
    rebuild_reward_model,
)
from irl.solvers import TorchMDP, hard_bellman, product_to_torch, soft_bellman, threads_for

__all__ = ["TODIRL", "IRLOptions", "MaxEntIRL", "TrainingHistory", "demo_counts"]

_DTYPES = {"float64": torch.float64, "float32": torch.float32}
#: above this many (x, a) rows no autograd graph is kept over all rows: a no-grad forward
#: for the solvers, then forward + backward block by block (memory O(block), one more forward)
CHUNK_ROWS = 262_144
#: the most torch CPU threads an engine may ask for (torch takes a C int; more than any
#: machine has is a mistake, not a request)
MAX_THREADS = 4096
#: the reward network always runs on blocks of this many rows: a block's activations stay
#: in cache (one pass over a large product's rows at once is slower than in blocks)
BLOCK_ROWS = 4096


@dataclass(frozen=True)
class IRLOptions:
    """Options of :class:`TODIRL` / :class:`MaxEntIRL` (keyword arguments of the constructor).

    Attributes:
        lr: learning rate.
        optimizer: ``"adam"`` (default) or ``"sgd"`` (the seed's plain gradient step).
        weight_decay: L2 weight decay of the optimiser, for the parameters whose model
            sets none of its own (``parameter_groups``: the default reward decays its
            live stages' deviations by its ``level_decay`` whatever this says).
        hidden: hidden widths of the built-in reward networks (``irl.models.REWARD_MODELS``).
        vi_tol: soft value iteration tolerance (sup-norm of the Q change).
        vi_max_iter: cap on value-iteration sweeps per step (reaching it warns).
        vi_method: ``"auto"``, ``"vi"``, ``"newton"`` or ``"inexact-newton"``
            (see :func:`irl.solvers.soft_bellman`).
        adjoint_tol: relative ℓ1 tolerance of the adjoint solve, raised to the
            machine epsilon of ``model_dtype`` (λ is cast to it for the backward pass).
        adjoint_method: ``"auto"``, ``"iterative"``, ``"state"`` or ``"direct"``
            (see :mod:`irl.adjoint`).
        eval_every: compute L_φ on the training product every k steps (0: never), into
            ``TrainingHistory.l_phi``.
        early_stop_tol: stop when the relative change of L_D over one step is
            below this (None: never stop early).
        device: torch device (None: CPU); ``"cuda"`` works unchanged. Checked here:
            a name torch does not parse, or CUDA/MPS this machine lacks, is a ValueError.
        dtype: ``"float64"`` (default) or ``"float32"``: the solvers' dtype (soft VI,
            adjoint, L_D), and of ``reward()`` / ``policy()``.
        model_dtype: ``"float32"`` (default) or ``"float64"``: the reward network's
            dtype (the default model and a given one are cast to it). Its rewards are
            cast to ``dtype`` for the solvers and λ back for the backward pass.
            float64 makes a step slower (the network's passes are the bulk of a step)
            and gives gradients exact to float64 rounding (finite-difference checks).
        progress: show a tqdm progress bar during ``fit``.
        threads: torch CPU threads during a step (None: 1 for products with fewer
            than 4 000 000 state–action pairs, see ``irl.solvers.SINGLE_THREAD_NNZ``,
            else torch's setting); restored after each step.
    """

    lr: float = 0.03
    optimizer: str = "adam"
    weight_decay: float = 0.0
    hidden: tuple[int, ...] = (80, 80)
    vi_tol: float = 1e-8
    vi_max_iter: int = 100_000
    vi_method: str = "auto"
    adjoint_tol: float = 1e-10
    adjoint_method: str = "auto"
    eval_every: int = 10
    early_stop_tol: float | None = None
    device: str | None = None
    dtype: str = "float64"
    model_dtype: str = "float32"
    progress: bool = True
    threads: int | None = None

    def __post_init__(self) -> None:
        names = {v: k for k, v in _DTYPES.items()}
        for option in ("dtype", "model_dtype"):
            value = getattr(self, option)
            if isinstance(value, torch.dtype):
                if value not in names:
                    raise ValueError(f"{option} must be float64 or float32, got {value}")
                object.__setattr__(self, option, names[value])
            elif value not in _DTYPES:
                raise ValueError(f"{option} must be 'float64' or 'float32', got {value!r}")
        set_ = object.__setattr__
        set_(self, "device", _check_device(self.device))
        set_(self, "hidden", _check_hidden(self.hidden))
        if self.optimizer not in ("adam", "sgd"):
            raise ValueError(f"optimizer must be 'adam' or 'sgd', got {self.optimizer!r}")
        if self.vi_method not in ("auto", "vi", "newton", "inexact-newton"):
            raise ValueError(f"unknown vi_method {self.vi_method!r}")
        if self.adjoint_method not in ("auto", "iterative", "state", "direct"):
            raise ValueError(f"unknown adjoint_method {self.adjoint_method!r}")
        for option in ("lr", "vi_tol", "adjoint_tol"):
            set_(self, option, _check_number(option, getattr(self, option), positive=True))
        set_(self, "weight_decay", _check_number("weight_decay", self.weight_decay))
        if self.early_stop_tol is not None:
            set_(self, "early_stop_tol", _check_number("early_stop_tol", self.early_stop_tol))
        set_(self, "vi_max_iter", _check_int("vi_max_iter", self.vi_max_iter, low=1))
        set_(self, "eval_every", _check_int("eval_every", self.eval_every, low=0))
        if self.threads is not None:
            set_(self, "threads", _check_int("threads", self.threads, low=1, high=MAX_THREADS))
        if not isinstance(self.progress, (bool, np.bool_)):
            raise ValueError(f"progress must be True or False, got {self.progress!r}")
        set_(self, "progress", bool(self.progress))

    @classmethod
    def from_kwargs(cls, options: dict[str, Any]) -> IRLOptions:
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(options) - known)
        if unknown:
            raise TypeError(f"unknown option(s) {unknown}; valid options: {sorted(known)}")
        return cls(**options)

    @property
    def torch_dtype(self) -> torch.dtype:
        """The solvers' torch dtype."""
        return _DTYPES[self.dtype]

    @property
    def model_torch_dtype(self) -> torch.dtype:
        """The reward network's torch dtype."""
        return _DTYPES[self.model_dtype]

    def to_json(self) -> dict[str, Any]:
        data = asdict(self)
        data["hidden"] = list(self.hidden)
        return data


def _check_number(option: str, value: Any, *, positive: bool = False) -> float:
    """A finite real ``> 0`` (``positive``) or ``>= 0``, as float; ValueError naming ``option``."""
    bound = "> 0" if positive else ">= 0"
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.number)):
        raise ValueError(f"{option} must be a finite number {bound}, got {value!r}")
    number = float(value)
    if not math.isfinite(number) or number < 0 or (positive and number == 0):
        raise ValueError(f"{option} must be a finite number {bound}, got {value!r}")
    return number


def _check_int(option: str, value: Any, *, low: int, high: int | None = None) -> int:
    """An integer in ``[low, high]`` (no upper bound: None), as int; ValueError naming
    ``option``."""
    bound = f">= {low}" if high is None else f"in [{low}, {high}]"
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise ValueError(f"{option} must be an integer {bound}, got {value!r}")
    if value < low or (high is not None and value > high):
        raise ValueError(f"{option} must be an integer {bound}, got {value!r}")
    return int(value)


def _check_hidden(hidden: Any) -> tuple[int, ...]:
    """Hidden widths: a sequence of integers >= 1 (empty: no hidden layer)."""
    if isinstance(hidden, (str, bytes)) or not isinstance(hidden, (tuple, list)):
        raise ValueError(f"hidden must be a tuple of layer widths, got {hidden!r}")
    return tuple(_check_int(f"hidden[{i}]", h, low=1) for i, h in enumerate(hidden))


def _check_device(device: Any) -> str | None:
    """The device as a string, after checking torch can use it here (None: the CPU).

    Raises:
        ValueError: not a device name, a device type the engines do not run on, or a
            CUDA / MPS device this torch build or machine does not have.
    """
    if device is None:
        return None
    name = str(device)
    try:
        parsed = torch.device(device)
    except (RuntimeError, TypeError, ValueError) as err:
        raise ValueError(f"device {name!r} is not a torch device: {err}") from None
    if parsed.type == "cuda":
        if not torch.cuda.is_available():
            why = "this torch is a CPU build" if torch.version.cuda is None else "no GPU found"
            raise ValueError(
                f"device {name!r}: CUDA is not available ({why}); use device='cpu' or None"
            )
        if parsed.index is not None and parsed.index >= torch.cuda.device_count():
            raise ValueError(f"device {name!r}: there are {torch.cuda.device_count()} CUDA devices")
    elif parsed.type == "mps":
        if not torch.backends.mps.is_available():
            raise ValueError(f"device {name!r}: MPS is not available on this machine")
    elif parsed.type != "cpu":
        raise ValueError(f"device {name!r}: the engines run on 'cpu', 'cuda' or 'mps'")
    return str(parsed)


@dataclass
class TrainingHistory:
    """What ``fit`` records.

    Attributes:
        log_likelihood: L_D(θ_k) before each step k (3.7).
        l_phi: ``(step, L_φ)`` pairs on the training product (3.9), every
            ``eval_every`` steps (``task_performance`` is the method that scores a policy).
        wall_time: seconds since the start of ``fit``, after each step.
        vi_iterations: soft value-iteration sweeps per step.
        adjoint_iterations: adjoint sweeps per step (1 for a direct solve).
        stopped_early: whether the early-stop tolerance ended the run.
    """

    log_likelihood: list[float] = field(default_factory=list)
    l_phi: list[tuple[int, float]] = field(default_factory=list)
    wall_time: list[float] = field(default_factory=list)
    vi_iterations: list[int] = field(default_factory=list)
    adjoint_iterations: list[int] = field(default_factory=list)
    stopped_early: bool = False

    @property
    def steps(self) -> int:
        return len(self.log_likelihood)


def demo_counts(product: Any, demos: Any) -> np.ndarray:
    """Visit counts n(x, a), shape (N, A), from ``Demonstrations`` (``demos.counts(product)``)
    or an (N, A) count array; validated (finite, non-negative, not all zero)."""
    shape = (int(product.num_states), int(product.num_actions))
    counts = demos.counts(product) if hasattr(demos, "counts") else demos
    try:
        counts = np.asarray(counts, dtype=np.float64)
    except (TypeError, ValueError) as err:
        raise ValueError(
            f"demonstrations must be Demonstrations or an (N, A) array: {err}"
        ) from None
    if counts.shape != shape:
        raise ValueError(f"demonstration counts have shape {counts.shape}, the product has {shape}")
    if not np.isfinite(counts).all() or (counts < 0).any():
        raise ValueError("demonstration counts must be finite and non-negative")
    if counts[~np.asarray(product.absorbing, bool)].sum() <= 0:
        raise ValueError("the demonstrations contain no action on a non-absorbing state")
    return counts


@dataclass(frozen=True)
class _Problem:
    """One product's arrays on the engine's device: what a training step needs."""

    mdp: TorchMDP
    x_actions: torch.Tensor | PairInputs  # (N*A, D); lazy above CHUNK_ROWS rows
    x_terminal: torch.Tensor  # (N_abs, D), rows of the absorbing states
    absorbing_index: torch.Tensor  # (N_abs,) int64
    counts: torch.Tensor | None  # (N, A)
    per_state: bool = False  # the model ignores the action: x_actions is (N, D), one per state


@dataclass(eq=False)
class _Session:
    """What an engine keeps for one product, built once and shared by ``fit``,
    ``policy``, ``reward`` and ``task_performance``: the torch arrays and network
    inputs of the product and of the view its policy is solved on (TODIRL: the
    product itself; MaxEntIRL: ``product.memoryless()``), the LU of ``I − γP_π``
    that Newton's soft VI and the adjoint share (:class:`irl.solvers.ChainSystem`,
    in ``cache``), and the warm starts (the last Q and λ on the view).

    A session holds its product and is found by identity (``session.product is
    product``), never by ``id()``: an id can be reused once its object is freed,
    while an object that is held stays distinct from every new one.
    """

    product: Any
    view: Any
    cache: dict[str, Any] = field(default_factory=dict)
    warm: dict[str, torch.Tensor] = field(default_factory=dict)
    mdps: dict[bool, TorchMDP] = field(default_factory=dict)  # on the view or the product
    problems: dict[tuple[bool, bool], _Problem] = field(default_factory=dict)  # + per state


@dataclass(frozen=True)
class _StepResult:
    log_likelihood: float
    q: torch.Tensor
    lam: torch.Tensor
    vi_iterations: int
    adjoint_iterations: int
    vi_converged: bool


def _forward(model: nn.Module, x: torch.Tensor | PairInputs) -> torch.Tensor:
    """The network on all rows of ``x``, :data:`BLOCK_ROWS` at a time, shape (rows,)."""
    rows = x.shape[0]
    if rows <= BLOCK_ROWS:
        return model(x[0:rows]).reshape(-1)
    blocks = [model(x[lo : lo + BLOCK_ROWS]).reshape(-1) for lo in range(0, rows, BLOCK_ROWS)]
    return torch.cat(blocks)


def _evaluate_reward(
    model: nn.Module, problem: _Problem
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
    """Forward pass: (N, A) rewards and (N_abs,) terminal rewards of the absorbing states
    as the network gives them (its dtype, with the autograd graph if enabled), and
    both detached in the solvers' dtype, the terminal ones as (N,) (0 off absorbing)."""
    n, a = problem.mdp.num_states, problem.mdp.num_actions
    r = _forward(model, problem.x_actions)
    r = r[:, None].expand(n, a) if problem.per_state else r.reshape(n, a)
    t_abs = _forward(model, problem.x_terminal)
    dtype = problem.mdp.dtype
    terminal = torch.zeros(n, dtype=dtype, device=r.device)
    terminal = terminal.index_put((problem.absorbing_index,), t_abs.detach().to(dtype))
    return r, t_abs, r.detach().to(dtype), terminal


def likelihood_gradient(
    model: nn.Module,
    problem: _Problem,
    gamma: float,
    *,
    q_init: torch.Tensor | None,
    lam_init: torch.Tensor | None,
    vi_tol: float,
    vi_max_iter: int,
    adjoint_tol: float,
    adjoint_method: str,
    vi_method: str = "auto",
    scale: float = 1.0,
    cache: dict[str, Any] | None = None,
) -> _StepResult:
    """L_D(θ) and ``scale · ∂L_D/∂θ`` accumulated into ``param.grad`` (3.4)–(3.7).

    One forward pass, warm-started soft VI, one adjoint solve, one backward pass
    with upstream gradient λ on R and ``γ μ`` on the terminal rewards.
    """
    if problem.counts is None:
        raise ValueError("the problem has no demonstration counts")
    chunked = problem.x_actions.shape[0] > CHUNK_ROWS
    with torch.set_grad_enabled(not chunked):  # chunked: the backward pass recomputes
        r_net, t_net, r, terminal = _evaluate_reward(model, problem)
    if not _all_finite(r) or not _all_finite(terminal):
        raise FloatingPointError("the reward network produced NaN or inf")
    vi = soft_bellman(
        problem.mdp,
        r,
        gamma,
        terminal=terminal,
        tol=vi_tol,
        max_iter=vi_max_iter,
        q_init=q_init,
        method=vi_method,
        cache=cache,
    )
    mdp = problem.mdp
    value = log_likelihood(problem.counts, vi.q, vi.v, mdp.absorbing)
    g = likelihood_residual(problem.counts, vi.policy, mdp.absorbing)
    # λ goes to the network in its dtype: solving beyond that precision changes nothing
    # the backward pass sees (float32: 4 of 12 sweeps saved, gradient within 2e-7)
    adj = adjoint_solve(
        mdp,
        vi.policy,
        g,
        gamma,
        tol=max(adjoint_tol, float(torch.finfo(r_net.dtype).eps)),
        lam_init=lam_init,
        method=adjoint_method,
        cache=cache,
    )
    # upstream gradients, in the network's dtype: λ on R, γμ on the terminal rewards
    lam = adj.lam.to(r_net.dtype)
    flow = (gamma * adj.mu[problem.absorbing_index]).to(r_net.dtype)
    if not chunked:
        surrogate = (lam * r_net).sum() + (flow * t_net).sum()
        (scale * surrogate).backward()
    else:
        per_row = lam.sum(dim=1) if problem.per_state else lam.reshape(-1)
        for x, upstream in ((problem.x_actions, per_row), (problem.x_terminal, flow)):
            for lo in range(0, upstream.shape[0], BLOCK_ROWS):
                part = model(x[lo : lo + BLOCK_ROWS]).reshape(-1)
                (scale * (upstream[lo : lo + BLOCK_ROWS] * part).sum()).backward()
    return _StepResult(float(value), vi.q, adj.lam, vi.iterations, adj.iterations, vi.converged)


class _MaxEntEngine:
    """Deep MaxEnt IRL with the adjoint gradient; subclasses pick the state space."""

    kind: ClassVar[str] = "engine"
    with_dfa_state: ClassVar[bool] = True
    #: the reward network built when none is given (irl.models.REWARD_MODELS)
    default_model: ClassVar[str] = "seed"

    def __init__(
        self,
        reward_model: nn.Module | str | None = None,
        gamma: float = DEFAULT_GAMMA,
        seed: int = 0,
        **options: Any,
    ) -> None:
        gamma = check_gamma(gamma)
        if isinstance(reward_model, str) and reward_model not in REWARD_MODELS:
            raise ValueError(
                f"unknown reward model {reward_model!r}; expected one of {sorted(REWARD_MODELS)}"
            )
        if reward_model is not None and not isinstance(reward_model, (nn.Module, str)):
            raise TypeError(
                "reward_model must be a torch.nn.Module or the name of one of "
                f"{sorted(REWARD_MODELS)}, got {type(reward_model).__name__}"
            )
        self.gamma = float(gamma)
        self.seed = int(seed)
        self.options = IRLOptions.from_kwargs(options)
        #: the network built at the first fit: a name of irl.models.REWARD_MODELS
        self.model_name = reward_model if isinstance(reward_model, str) else self.default_model
        if isinstance(reward_model, str):
            reward_model = None
        self.model: nn.Module | None = reward_model
        self.layout: FeatureLayout | None = None
        self.task_name: str | None = None
        self._custom_model = reward_model is not None
        #: the sessions of the products of the last fit, and of the last other product
        #: asked about (a transfer target); older ones are dropped with their LUs
        self._training: list[_Session] = []
        self._other: _Session | None = None

    # --------------------------------------------------------------- hooks

    def _policy_view(self, product: Any) -> Any:
        """The product the reward is learned and the policy solved on (TODIRL: itself)."""
        return product

    def _view_counts(self, product: Any, view: Any, counts: np.ndarray) -> np.ndarray:
        """The demonstrations' counts on ``view`` (TODIRL: the product's own)."""
        return counts

    def _lift(self, product: Any, view: Any, policy: np.ndarray) -> np.ndarray:
        return policy

    # ------------------------------------------------------------- helpers

    @property
    def device(self) -> torch.device:
        return torch.device(self.options.device or "cpu")

    def _new_model(self, layout: FeatureLayout, product: Any) -> nn.Module:
        return build_reward_model(
            self.model_name,
            layout,
            hidden=self.options.hidden,
            seed=self.seed,
            dfa=getattr(product, "dfa", None) if layout.num_dfa_states else None,
            gamma=self.gamma,
        )

    def _prepare_model(self, layout: FeatureLayout, product: Any) -> nn.Module:
        if self.model is None:
            self.model = self._new_model(layout, product)
        dtype = self.options.model_torch_dtype
        self.model.to(device=self.device, dtype=dtype)
        probe = torch.zeros(2, layout.input_dim, dtype=dtype, device=self.device)
        try:
            out = self.model(probe)
        except RuntimeError as err:
            raise ValueError(
                f"the reward model cannot read inputs of width {layout.input_dim} "
                f"(features {layout.feature_dim} + DFA states {layout.num_dfa_states} "
                f"+ actions {layout.num_actions}): {err}"
            ) from None
        if out.numel() != 2:
            raise ValueError(
                "the reward model must map (B, D) inputs to B scalars, "
                f"got shape {tuple(out.shape)}"
            )
        return self.model

    def _session(self, product: Any) -> _Session:
        """The session of ``product`` (found by identity), a new one if it has none;
        a new one replaces the last other product's."""
        for session in (*self._training, self._other):
            if session is not None and session.product is product:
                return session
        session = _Session(product, self._policy_view(product))
        self._other = session
        return session

    def _problem(self, session: _Session, *, on_view: bool = True) -> _Problem:
        """The arrays of the session's view (``on_view``) or product itself, without
        counts, built at the first call and kept for the current network's kind of
        input (one row per state or per state–action pair)."""
        model, layout = self._require_fitted()
        per_state = not getattr(model, "reads_action", True)
        target = session.view if on_view else session.product
        which = target is session.view
        problem = session.problems.get((which, per_state))
        if problem is not None:
            return problem
        dtype, device = self.options.torch_dtype, self.device
        mdp = session.mdps.get(which)
        if mdp is None:
            mdp = session.mdps[which] = product_to_torch(target, device=device, dtype=dtype)
        pairs, x_states = pair_inputs(
            target, layout, device=device, dtype=self.options.model_torch_dtype
        )
        x_actions: torch.Tensor | PairInputs = pairs
        if per_state:  # one row per state (action part zero), A× less network work
            x_actions = x_states
        elif pairs.shape[0] <= CHUNK_ROWS:
            x_actions = pairs[0 : pairs.shape[0]]  # small: materialise once
        index = torch.nonzero(mdp.absorbing).reshape(-1)
        x_terminal = x_states[index]
        problem = _Problem(mdp, x_actions, x_terminal, index, None, per_state)
        session.problems[(which, per_state)] = problem
        return problem

    def _counted(self, session: _Session, counts: np.ndarray) -> tuple[_Problem, float]:
        """The session's view with the demonstrations' counts on it, and their total."""
        view_counts = self._view_counts(session.product, session.view, counts)
        c = torch.from_numpy(view_counts).to(device=self.device, dtype=self.options.torch_dtype)
        return replace(self._problem(session), counts=c), float(view_counts.sum())

    def _threads(self, problem: _Problem) -> contextlib.AbstractContextManager[None]:
        return threads_for(problem.x_actions.shape[0], self.device, self.options.threads)

    def _require_fitted(self) -> tuple[nn.Module, FeatureLayout]:
        if self.model is None or self.layout is None:
            raise RuntimeError(f"{type(self).__name__} is not fitted: call fit() or load() first")
        return self.model, self.layout

    def _make_optimizer(self, model: nn.Module) -> torch.optim.Optimizer:
        o = self.options
        kind = torch.optim.SGD if o.optimizer == "sgd" else torch.optim.Adam
        # a model may ask for its own groups (irl.models.StageLevelReward: a decay on
        # some parameters only); the options' weight decay is the default of the others
        groups = getattr(model, "parameter_groups", None)
        params = groups() if callable(groups) else model.parameters()
        try:  # one fused kernel per step (not one op per tensor) where torch has it
            return kind(params, lr=o.lr, weight_decay=o.weight_decay, fused=True)
        except (RuntimeError, TypeError, ValueError):  # e.g. older torch on CPU
            params = groups() if callable(groups) else model.parameters()
            return kind(params, lr=o.lr, weight_decay=o.weight_decay)

    # ----------------------------------------------------------------- API

    def fit(
        self,
        product: Any,
        demos: Any = None,
        iterations: int = 150,
        *,
        progress: bool | None = None,
    ) -> TrainingHistory:
        """Learn R_θ by full-batch gradient ascent on L_D (seed Algorithm 1).

        Calling ``fit`` again continues from the current weights (with a fresh
        optimiser; each product keeps its warm starts and LU from the last call).

        Several training layouts of one task and feature layout are fitted at once
        by passing a list of ``(product, demonstrations)`` pairs as ``product``: the
        objective is then ``Σ_i L_D,i``, each product's log-likelihood on its own
        soft VI, adjoint and warm starts, and the optimiser maximises it divided by
        the demonstrations' total count (a learning rate means the same for one
        product and for many).

        Args:
            product: the task product (ProductMDP), or a list of ``(product,
                demonstrations)`` pairs (then ``demos`` is not given).
            demos: ``Demonstrations`` (``demos.counts(product)``) or an (N, A) count array.
            iterations: number of gradient steps.
            progress: override the ``progress`` option.

        Returns:
            The :class:`TrainingHistory`: with several products, ``log_likelihood`` is
            the sum of theirs, the iteration counts are summed over them and
            ``l_phi`` is the mean L_φ over the training products.

        Raises:
            ValueError: demos that do not fit the product; a product that does not
                fit an already trained model, or the first product of the list
                (:class:`~irl.models.LayoutError`); a product listed twice.
            ValueError: ``iterations`` that is not an integer >= 0.
            TypeError: a list of pairs together with ``demos``.
            FloatingPointError: NaN or inf in the reward, L_D or the gradient, or
                values grown beyond what the solvers' dtype resolves (the ascent
                diverged, e.g. a learning rate far too large), naming the step.
        """
        pairs = training_pairs(product, demos)
        iterations = _check_int("iterations", iterations, low=0)
        if progress is not None and not isinstance(progress, (bool, np.bool_)):
            raise ValueError(f"progress must be True, False or None, got {progress!r}")
        counts = [demo_counts(p, d) for p, d in pairs]
        first = pairs[0][0]
        if self.layout is None:
            self.layout = FeatureLayout.of(first, with_dfa_state=self.with_dfa_state)
            self.task_name = _task_name(first)
        for p, _ in pairs:
            self.layout.check(p, what=f"this {type(self).__name__}")
        model = self._prepare_model(self.layout, first)
        # the same product again: its warm starts and LU
        sessions = [self._session(p) for p, _ in pairs]
        self._training = sessions
        if self._other in sessions:
            self._other = None
        counted = [self._counted(session, c) for session, c in zip(sessions, counts, strict=True)]
        problems = [problem for problem, _ in counted]
        scale = 1.0 / sum(total for _, total in counted)
        widest = max(problems, key=lambda problem: problem.x_actions.shape[0])
        optimizer = self._make_optimizer(model)
        o = self.options
        history = TrainingHistory()
        show = o.progress if progress is None else progress
        bar = _progress(int(iterations), show, type(self).__name__)
        start = time.perf_counter()
        previous = None
        try:
            for step in range(1, int(iterations) + 1):
                with self._threads(widest):
                    optimizer.zero_grad(set_to_none=True)
                    results = [  # each adds its −∂L_D,i/∂θ / Σn to the gradient
                        self._step(model, session, problem, step, -scale)
                        for session, problem in zip(sessions, problems, strict=True)
                    ]
                    value = sum(result.log_likelihood for result in results)
                    _check_finite(model, value, step)
                    optimizer.step()
                for session, result in zip(sessions, results, strict=True):
                    session.warm = {"q": result.q, "lam": result.lam}
                history.log_likelihood.append(value)
                history.vi_iterations.append(sum(r.vi_iterations for r in results))
                history.adjoint_iterations.append(sum(r.adjoint_iterations for r in results))
                history.wall_time.append(time.perf_counter() - start)
                if o.eval_every and (step % o.eval_every == 0 or step == iterations):
                    scores = [self.task_performance(p)[1] for p, _ in pairs]
                    history.l_phi.append((step, float(np.mean(scores))))
                bar.update(1)
                bar.set_postfix(L_D=f"{value:.4g}", refresh=False)
                if o.early_stop_tol is not None and previous is not None:
                    change = abs(value - previous)
                    if change <= o.early_stop_tol * max(1.0, abs(previous)):
                        history.stopped_early = True
                        break
                previous = value
        finally:
            bar.close()
        return history

    def _step(
        self, model: nn.Module, session: _Session, problem: _Problem, step: int, scale: float
    ) -> _StepResult:
        """One product's part of training step ``step``: L_D and ``scale · ∂L_D/∂θ``
        accumulated into the gradient, from the session's warm starts, on its LU."""
        o = self.options
        try:
            result = likelihood_gradient(
                model,
                problem,
                self.gamma,
                q_init=session.warm.get("q"),
                lam_init=session.warm.get("lam"),
                vi_tol=o.vi_tol,
                vi_max_iter=o.vi_max_iter,
                adjoint_tol=o.adjoint_tol,
                adjoint_method=o.adjoint_method,
                vi_method=o.vi_method,
                scale=scale,
                cache=session.cache,
            )
        except FloatingPointError as err:
            raise FloatingPointError(f"step {step}: {err}") from None
        _check_finite(model, result.log_likelihood, step)
        _check_diverged(result.q, step, o.lr)
        if not result.vi_converged:
            warnings.warn(
                f"step {step}: soft value iteration stopped at vi_max_iter="
                f"{o.vi_max_iter} before reaching vi_tol={o.vi_tol}",
                RuntimeWarning,
                stacklevel=3,
            )
        return result

    def log_likelihood_and_gradient(
        self, product: Any, demos: Any, *, vi_tol: float | None = None
    ) -> tuple[float, np.ndarray]:
        """L_D(θ) and ∂L_D/∂θ (flattened over ``model.parameters()``) at the current θ.

        Builds the default model (seeded) if none exists yet. For checks and tools;
        ``fit`` uses the same code path.

        Returns:
            ``(L_D, gradient)``, gradient shape (number of parameters,).
        """
        counts = demo_counts(product, demos)
        if self.layout is None:
            self.layout = FeatureLayout.of(product, with_dfa_state=self.with_dfa_state)
        else:
            self.layout.check(product)
        model = self._prepare_model(self.layout, product)
        problem, _ = self._counted(self._session(product), counts)
        model.zero_grad(set_to_none=True)
        o = self.options
        result = likelihood_gradient(
            model,
            problem,
            self.gamma,
            q_init=None,
            lam_init=None,
            vi_tol=o.vi_tol if vi_tol is None else vi_tol,
            vi_max_iter=o.vi_max_iter,
            adjoint_tol=o.adjoint_tol,
            adjoint_method=o.adjoint_method,
            vi_method=o.vi_method,
        )
        grad = torch.cat(
            [
                (p.grad if p.grad is not None else torch.zeros_like(p)).reshape(-1)
                for p in model.parameters()
            ]
        )
        model.zero_grad(set_to_none=True)
        return result.log_likelihood, grad.detach().cpu().numpy()

    def _rewards(self, product: Any) -> tuple[np.ndarray, np.ndarray]:
        """(N, A) rewards and (N,) terminal rewards of the network on ``product``."""
        model, layout = self._require_fitted()
        layout.check(product, what=f"this {type(self).__name__}")
        problem = self._problem(self._session(product), on_view=False)
        with self._threads(problem), torch.no_grad():
            _, _, r, terminal = _evaluate_reward(model, problem)
        return r.cpu().numpy(), terminal.cpu().numpy()

    def reward(self, product: Any) -> np.ndarray:
        """R_θ(x, a) on any product the model can read, shape (N, A).

        Raises:
            LayoutError: the product's features, DFA or actions do not match.
        """
        return self._rewards(product)[0]

    def terminal_reward(self, product: Any) -> np.ndarray:
        """R_θ^term(x) on the absorbing states of a product, 0 elsewhere, shape (N,)."""
        return self._rewards(product)[1]

    def policy(self, product: Any, kind: str = "soft") -> np.ndarray:
        """The policy of the learned reward on a product: training product or a new one.

        Args:
            product: any task product with the training feature layout and DFA
                (transfer to new MDPs).
            kind: ``"soft"`` (MaxEnt policy (3.5)) or ``"greedy"`` (hard value iteration).

        Returns:
            (N, A) action probabilities on ``product``.

        Raises:
            LayoutError: the product does not match the model.
            ValueError: an unknown kind.
        """
        if kind not in ("soft", "greedy"):
            raise ValueError(f"kind must be 'soft' or 'greedy', got {kind!r}")
        model, layout = self._require_fitted()
        layout.check(product, what=f"this {type(self).__name__}")
        session = self._session(product)
        problem = self._problem(session)
        o = self.options
        with self._threads(problem):
            with torch.no_grad():
                _, _, r, terminal = _evaluate_reward(model, problem)
            if kind == "soft":  # from the last training step's Q and LU, if any
                cache = _solve_cache(session)
                result = soft_bellman(
                    problem.mdp,
                    r,
                    self.gamma,
                    terminal=terminal,
                    tol=o.vi_tol,
                    max_iter=o.vi_max_iter,
                    q_init=session.warm.get("q"),
                    method=o.vi_method,
                    cache=cache,
                )
                _keep_system(session, cache)
            else:
                result = hard_bellman(
                    problem.mdp,
                    r,
                    self.gamma,
                    terminal=terminal,
                    tol=o.vi_tol,
                    max_iter=o.vi_max_iter,
                )
        if not result.converged:
            warnings.warn(
                f"{kind} value iteration did not converge in {o.vi_max_iter} iterations",
                RuntimeWarning,
                stacklevel=2,
            )
        return self._lift(product, session.view, result.policy.cpu().numpy())

    def task_performance(self, product: Any, kind: str = "soft") -> tuple[np.ndarray, float]:
        """``irl.task_performance`` of ``policy(product, kind)``: the same ``(y, L_φ)``,
        the probabilities (3.8) of finishing from each product state and L_φ (3.9)."""
        from irl.evaluation import task_performance

        return task_performance(product, self.policy(product, kind))

    # ---------------------------------------------------------- checkpoints

    def _config(self) -> dict[str, Any]:
        model, layout = self._require_fitted()
        kind = type(model)
        if MODEL_CLASSES.get(kind.__name__) is kind:  # the project's: rebuilt by class name
            args = model.checkpoint_args()  # type: ignore[operator]  # each defines it
            spec: dict[str, Any] = {"class": kind.__name__, "args": args}
        else:
            spec = {"class": "custom", "module": kind.__module__, "qualname": kind.__qualname__}
            rebuild = getattr(model, "checkpoint_args", None)
            if callable(rebuild):  # the model says how to build it again
                spec["args"] = rebuild()
        return {
            "gamma": self.gamma,
            "seed": self.seed,
            "options": self.options.to_json(),
            "layout": layout.to_json(),
            "task": {"name": self.task_name, "dfa_fingerprint": layout.dfa_fingerprint},
            "model": spec,
        }

    def save(self, path: str | Path, *, overwrite: bool = False) -> Path:
        """Write weights + configuration (network shape, task, feature layout), atomically.

        Args:
            path: the file to write.
            overwrite: allow replacing an existing file (as ``Demonstrations.save``).

        Raises:
            FileExistsError: if ``path`` exists and ``overwrite`` is False.
        """
        model, _ = self._require_fitted()
        return save_checkpoint(
            path,
            kind=self.kind,
            config=self._config(),
            state_dict=model.state_dict(),
            overwrite=overwrite,
        )

    @classmethod
    def load(
        cls,
        path: str | Path,
        *,
        reward_model: nn.Module | None = None,
        model_classes: Iterable[type[nn.Module]] = (),
        **options: Any,
    ) -> Self:
        """Read a checkpoint written by :meth:`save`.

        The file never chooses code to run: the reward model is one of the
        project's (:data:`irl.models.MODEL_CLASSES`, rebuilt by class name), a
        class the caller passes in ``model_classes``, or the module ``reward_model``.

        Args:
            path: the checkpoint.
            reward_model: the module to load the weights into. Not needed for the
                project's reward models, nor for a class in ``model_classes`` that
                defines ``checkpoint_args()`` (both are rebuilt from the checkpoint).
            model_classes: custom reward-model classes this checkpoint may name.
            **options: options that override the saved ones (e.g. ``device``).

        Raises:
            CheckpointError: unreadable or damaged file (see
                :func:`irl.checkpoint.load_checkpoint`), another model kind, a model
                class not allowed, sizes that do not fit the file's weights, or a
                bad configuration (e.g. a device that is not available).
        """
        config, state = load_checkpoint(path, kind=cls.kind)
        try:
            saved = dict(config["options"])
            saved["hidden"] = tuple(saved["hidden"])
            saved.setdefault("model_dtype", saved.get("dtype", "float64"))  # older checkpoints
            saved.update(options)
            layout = FeatureLayout.from_json(config["layout"])
            spec = dict(config["model"])
            engine = cls(reward_model, gamma=config["gamma"], seed=config["seed"], **saved)
            task_name = config["task"].get("name")
        except (KeyError, TypeError, ValueError, AttributeError) as err:
            raise CheckpointError(f"{path}: bad configuration ({err})") from None
        if reward_model is None:
            reward_model = _rebuild_model(path, spec, state, tuple(model_classes), layout.input_dim)
        # cast before loading, so float64 weights are not rounded through float32
        reward_model.to(device=engine.device, dtype=engine.options.model_torch_dtype)
        try:
            reward_model.load_state_dict(state)
        except RuntimeError as err:
            raise CheckpointError(f"{path}: weights do not fit the reward model: {err}") from None
        engine.model = reward_model
        engine.layout = layout
        engine.task_name = None if task_name is None else str(task_name)
        return engine


def _rebuild_model(
    path: str | Path,
    spec: dict[str, Any],
    state: dict[str, torch.Tensor],
    model_classes: tuple[type[nn.Module], ...],
    input_width: int,
) -> nn.Module:
    """The reward model a checkpoint describes, built no larger than its weights
    (or than ``input_width``, the width of the layout the file declares).

    The project's models are found by class name in :data:`irl.models.MODEL_CLASSES`;
    a custom one (``"class": "custom"``) among ``model_classes`` by module and
    qualified name, and only if it defined ``checkpoint_args()`` (JSON-able
    constructor keywords, saved with it). No module is ever imported.
    """
    name = spec.get("class")
    if not isinstance(name, str):
        raise CheckpointError(f"{path}: the reward model's class {name!r} is not a name")
    args = spec.get("args")
    if name == "RewardMLP" and args is None:  # version 1 files
        args = {"input_dim": spec.get("input_dim"), "hidden": spec.get("hidden")}
    where = f"{spec.get('module')}.{spec.get('qualname')}" if name == "custom" else str(name)
    if name == "custom" and args is None:
        raise CheckpointError(
            f"{path}: holds a custom reward model ({where}) that does not define "
            "checkpoint_args(); pass reward_model= to load its weights into"
        )
    if name != "custom" and name not in MODEL_CLASSES:
        raise CheckpointError(
            f"{path}: unknown reward model class {name!r}; the project's are "
            f"{sorted(MODEL_CLASSES)}, custom ones are saved as 'custom'"
        )
    if not isinstance(args, dict) or not all(isinstance(k, str) for k in args):
        raise CheckpointError(f"{path}: the arguments of {where} are not a JSON object")
    if name == "custom":
        model_cls = model_class(path, spec.get("module"), spec.get("qualname"), model_classes)
        build = functools.partial(model_cls, **args)
    else:
        build = functools.partial(rebuild_reward_model, where, args)
    return build_model(path, build, state, args=args, where=where, input_width=input_width)


def _solve_cache(session: _Session) -> dict[str, Any]:
    """The cache of one policy solve on ``session``: a fork of its ChainSystem, or
    empty where it has none yet (see :func:`_keep_system`).

    The solve starts from the session's LU (the last training step's) and leaves it
    as it was, so a policy is the same however often it is asked for, and the
    evaluations during ``fit`` do not change the training.
    """
    system = session.cache.get("chain")
    return {} if system is None else {"chain": system.fork()}


def _keep_system(session: _Session, cache: dict[str, Any]) -> None:
    """Keep the system a solve built in ``cache``, without its LU, for the session's
    next solves: its pattern and factorisation plan are worked out once per product,
    and every solve still starts from the same state."""
    system = cache.get("chain")
    if system is not None and "chain" not in session.cache:
        session.cache["chain"] = system.fork(with_lu=False)


def training_pairs(product: Any, demos: Any, *, who: str = "fit") -> list[tuple[Any, Any]]:
    """Training data as ``(product, demonstrations)`` pairs: one pair, or the list given
    (``TODIRL.fit`` and ``irl.shaping.stage_potential`` take either; ``who`` names the
    caller in the errors).

    Raises:
        TypeError: a list together with ``demos``, or a list entry that is not a pair.
        ValueError: an empty list, or a product listed twice (one pair per product:
            add the demonstrations' counts instead).
    """
    if not isinstance(product, (list, tuple)):
        return [(product, demos)]  # demo_counts says what is wrong with the demos
    if demos is not None:
        raise TypeError(
            f"{who} got a list of (product, demonstrations) pairs and demos too"
            + (": pass iterations= by keyword (fit(pairs, iterations=...))" if who == "fit" else "")
        )
    pairs = list(product)
    if not pairs:
        raise ValueError(f"{who} got an empty list of (product, demonstrations) pairs")
    for i, pair in enumerate(pairs):
        if not isinstance(pair, (list, tuple)) or len(pair) != 2:
            raise TypeError(f"{who}: entry {i} of the list is not a (product, demonstrations) pair")
    for i, (p, _) in enumerate(pairs):
        for j in range(i):
            if pairs[j][0] is p:
                raise ValueError(
                    f"{who}: entries {j} and {i} are the same product; pass it once, "
                    "with the demonstrations' counts added"
                )
    return [(p, d) for p, d in pairs]


def _task_name(product: Any) -> str | None:
    task = getattr(product, "task", None)
    name = getattr(task, "name", None) or getattr(product, "task_name", None)
    return None if name is None else str(name)


def _check_finite(model: nn.Module, value: float, step: int) -> None:
    if not math.isfinite(value):
        raise FloatingPointError(f"step {step}: the log-likelihood L_D is {value}")
    for name, p in model.named_parameters():
        if p.grad is not None and not _all_finite(p.grad):
            raise FloatingPointError(f"step {step}: the gradient of {name!r} has NaN or inf")


#: fit stops when the soft values grow so large that the solvers' dtype resolves log π
#: only to more than this many nats (machine epsilon × max|Q|): the ascent diverged
VALUE_RESOLUTION = 1e-3


def _check_diverged(q: torch.Tensor, step: int, lr: float) -> None:
    """Raises when the values of step ``step`` are beyond the dtype's resolution.

    With |Q| = 10^13 in float64 (10^4 in float32) a log-probability log π = Q − V
    is known only to about 10^-3 nats, and the soft policy, L_D and its gradient
    become rounding noise: a learning rate far too large drives the network there
    in a few steps (lr = 10^6: |Q| ≈ 10^21 at the second step).
    """
    top = float(q.abs().max()) if q.numel() else 0.0
    noise = top * torch.finfo(q.dtype).eps
    if noise > VALUE_RESOLUTION:
        raise FloatingPointError(
            f"step {step}: the training diverged: the soft values reached |Q| = {top:.3g}, "
            f"where {q.dtype} resolves log-probabilities only to {noise:.2g} nats "
            f"(> {VALUE_RESOLUTION:g}); lower the learning rate (lr={lr:g})"
        )


def _all_finite(tensor: torch.Tensor) -> bool:
    """Whether ``tensor`` holds no NaN or inf. A finite sum proves it (NaN and ±inf
    make the sum NaN or inf) at a fraction of ``isfinite``'s cost; only a sum that is
    not finite is checked entry by entry."""
    return math.isfinite(float(tensor.sum())) or bool(torch.isfinite(tensor).all())


def _progress(total: int, show: bool, name: str) -> Any:
    from tqdm.auto import tqdm

    return tqdm(total=total, disable=not show, desc=name, leave=False)


class TODIRL(_MaxEntEngine):
    """Task-oriented deep IRL: R_θ(obs(s), q, a) learned on the task product.

    Args:
        reward_model: a ``torch.nn.Module`` mapping (B, d + |Q| + A) inputs to B
            rewards, or the name of one of :data:`irl.models.REWARD_MODELS`. Default
            ``"levels"`` (:class:`~irl.models.StageLevelReward`: a learned level per
            DFA state, no features — the network that transferred on the most
            families of docs/reward-models.md); ``"level-cost"`` adds a learned
            non-negative cost of obs ⊕ q; the seed's own MLP on obs ⊕ q ⊕ a is
            ``"seed"``. A module with
            ``reads_action = False`` (it ignores the action one-hot) runs once per
            state instead of once per state–action pair.
        gamma: discount in [0, 1).
        seed: seeds the built-in network's initialisation.
        **options: see :class:`IRLOptions` (lr, optimizer, weight_decay, vi_tol,
            adjoint_tol, eval_every, early_stop_tol, device, dtype, model_dtype,
            progress, ...).

    Example:
        >>> model = TODIRL(gamma=0.95, seed=0)               # doctest: +SKIP
        >>> history = model.fit(product, demos)              # doctest: +SKIP
        >>> pi_new = model.policy(new_product)               # doctest: +SKIP
    """

    kind: ClassVar[str] = "TODIRL"
    with_dfa_state: ClassVar[bool] = True
    default_model: ClassVar[str] = "levels"


class MaxEntIRL(_MaxEntEngine):
    """Memoryless deep MaxEnt IRL (the seed's baseline): the same engine on S alone.

    The reward reads ``obs(s) ⊕ onehot(a)`` (no DFA state) and is learned on
    ``product.memoryless()`` from the demonstrations' counts summed over q; its
    policy is solved on S and lifted to the task product (it ignores q).
    Arguments as :class:`TODIRL`.
    """

    kind: ClassVar[str] = "MaxEntIRL"
    with_dfa_state: ClassVar[bool] = False

    def _policy_view(self, product: Any) -> Any:
        return product.memoryless()

    def _view_counts(self, product: Any, view: Any, counts: np.ndarray) -> np.ndarray:
        summed = np.zeros((view.num_states, view.num_actions))
        np.add.at(summed, np.asarray(product.states)[:, 0], counts)
        return summed

    def _lift(self, product: Any, view: Any, policy: np.ndarray) -> np.ndarray:
        return np.asarray(view.lift_policy(policy))

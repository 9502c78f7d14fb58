"""Soft and hard value iteration on a (product) MDP, in torch, float64 by default.

The soft solver is the fixed point of docs/semantics.md (3.4)–(3.5):

    Q(x, a) = R(x, a) + γ Σ_x' P(x'|x, a) V(x')
    V(x)    = log Σ_a exp Q(x, a)        on non-absorbing x,
    V(x)    = terminal(x)                on absorbing x,
    π(a|x)  = exp(Q(x, a) − V(x)).

Transitions stay sparse throughout: the scipy CSR matrix of the product,
shape (N*A, N) with row ``x*A + a`` holding P(· | x, a), becomes a
``torch.sparse_csr_tensor`` once (:func:`to_torch_mdp`) and every Bellman
backup is one sparse matrix–vector product plus a ``torch.logsumexp``.

Two layers:

* :func:`soft_bellman` / :func:`hard_bellman` work on torch tensors only
  (no numpy round trip per step); the IRL engine calls them every training
  step, warm-started from the previous step's Q.
* :func:`soft_value_iteration` / :func:`hard_value_iteration` are the public
  numpy-in, numpy-out entry points on a product (or any object with
  ``transitions``, ``num_actions`` and optionally ``absorbing``).

Absorbing states take no action: their value is the terminal reward, their Q
rows are ``R + γ·terminal`` (self-loops), and the policy returned there is
uniform (it is never used: the chain stops there).
"""

from __future__ import annotations

import contextlib
import copy
import math
import warnings
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp
import torch

from automata.mdp import check_gamma
from irl.block_lu import BlockTriangularLU, FactorPlan, chain_blocks
from irl.chain import ChainPattern, policy_chain, stopped_policy

__all__ = [
    "BellmanResult",
    "ChainSystem",
    "TorchMDP",
    "chain_system",
    "hard_bellman",
    "hard_value_iteration",
    "soft_bellman",
    "soft_value_iteration",
    "to_torch_mdp",
]

DEFAULT_TOL = 1e-8
DEFAULT_MAX_ITER = 100_000
#: on CPU, products whose LU has no diagonal block of more than this many states (the
#: whole chain where it has no block triangular form, :mod:`irl.block_lu`) are solved on
#: a sparse LU of I − γP_π (Newton's soft VI and the adjoint's direct solve, sharing one
#: :class:`ChainSystem`); larger ones by inexact Newton and fixed-point sweeps. Up to
#: about this size a warm step is faster on the LU; beyond, the two cost about the same
#: while the LU's fill grows faster than the states (``python -m benchmarks irl``).
LU_MAX_STATES = 120_000
#: below this many elements (stored transitions, state–action rows), CPU work runs
#: single-threaded: the per-call cost of torch's thread pool exceeds the work, and on a
#: busy machine it is erratic (docs/engine.md, where a step goes). Pass ``threads=`` to
#: override.
SINGLE_THREAD_NNZ = 4_000_000


@contextlib.contextmanager
def threads_for(size: int, device: torch.device, threads: int | None = None) -> Iterator[None]:
    """Run a block with ``threads`` torch threads (None: 1 below :data:`SINGLE_THREAD_NNZ`
    elements on CPU, else torch's setting), restoring the setting afterwards.

    Small sparse matvecs and MLP passes are slower multi-threaded: the thread pool's
    start-up per call exceeds the work, badly so on a machine that is busy.
    """
    before = torch.get_num_threads()
    if threads is None:
        threads = 1 if device.type == "cpu" and size < SINGLE_THREAD_NNZ else before
    if threads == before:
        yield
        return
    torch.set_num_threads(threads)
    try:
        yield
    finally:
        torch.set_num_threads(before)


def loop_threads(matrix: torch.Tensor) -> contextlib.AbstractContextManager[None]:
    """:func:`threads_for` a solver loop over the sparse ``matrix``."""
    return threads_for(matrix.values().numel(), matrix.device)


@dataclass(frozen=True)
class TorchMDP:
    """The arrays of a finite (product) MDP as torch tensors on one device.

    Attributes:
        transitions: sparse CSR tensor (N*A, N); row ``x*A + a`` is P(· | x, a).
        transitions_t: sparse CSR tensor (N, N*A), the transpose (for adjoints).
        absorbing: bool tensor (N,); absorbing states take no action.
        num_states: N.
        num_actions: A.
    """

    transitions: torch.Tensor
    transitions_t: torch.Tensor
    absorbing: torch.Tensor
    num_states: int
    num_actions: int
    host: sp.csr_matrix | None = None  # the same transitions in scipy (for CPU direct solves)

    @property
    def device(self) -> torch.device:
        return self.absorbing.device

    @property
    def dtype(self) -> torch.dtype:
        return self.transitions.dtype


@dataclass(frozen=True)
class BellmanResult:
    """The outcome of a value iteration run (torch tensors).

    Attributes:
        q: (N, A) Q values, indexed as ``q[x, a]``.
        v: (N,) state values.
        policy: (N, A) action probabilities (soft: softmax of Q; hard: greedy).
        iterations: number of Bellman backups done.
        residual: sup-norm of the last Q change, ``max |Q_k+1 − Q_k|``.
        converged: whether ``residual <= tol`` was reached.
    """

    q: torch.Tensor
    v: torch.Tensor
    policy: torch.Tensor
    iterations: int
    residual: float
    converged: bool


def _csr_tensor(matrix: sp.csr_matrix, device: torch.device, dtype: torch.dtype) -> torch.Tensor:
    matrix = sp.csr_matrix(matrix)
    matrix.sort_indices()
    with warnings.catch_warnings():  # "sparse CSR support is in beta": we rely on matvec only
        warnings.simplefilter("ignore", UserWarning)
        return torch.sparse_csr_tensor(
            torch.from_numpy(matrix.indptr.astype(np.int64)),
            torch.from_numpy(matrix.indices.astype(np.int64)),
            torch.from_numpy(np.asarray(matrix.data, dtype=np.float64)),
            size=matrix.shape,
            dtype=dtype,
        ).to(device)


def to_torch_mdp(
    transitions: Any,
    num_actions: int,
    absorbing: Any = None,
    *,
    device: torch.device | str | None = None,
    dtype: torch.dtype = torch.float64,
) -> TorchMDP:
    """Move the sparse arrays of an MDP to torch.

    Args:
        transitions: scipy sparse matrix (N*A, N) (or anything ``scipy.sparse.csr_matrix``
            accepts, a dense array included); row ``x*A + a`` is P(· | x, a).
        num_actions: A.
        absorbing: bool array (N,) or None (no absorbing state).
        device: torch device (default CPU).
        dtype: floating dtype of the transition values.

    Returns:
        The :class:`TorchMDP`.

    Raises:
        ValueError: on inconsistent shapes.
    """
    if isinstance(num_actions, bool) or not isinstance(num_actions, (int, np.integer)):
        raise ValueError(f"num_actions must be an int, got {num_actions!r}")
    num_actions = int(num_actions)
    if num_actions < 1:
        raise ValueError(f"num_actions must be positive, got {num_actions}")
    matrix = sp.csr_matrix(transitions)
    rows, num_states = matrix.shape
    if rows != num_states * num_actions:
        raise ValueError(
            f"transitions have shape {matrix.shape}; expected (N*A, N) = "
            f"({num_states * num_actions}, {num_states}) for A = {num_actions}"
        )
    if absorbing is None:
        mask = np.zeros(num_states, dtype=bool)
    else:
        mask = np.asarray(absorbing, dtype=bool)
        if mask.shape != (num_states,):
            raise ValueError(
                f"absorbing mask has shape {mask.shape}, transitions have {num_states} states"
            )
    dev = torch.device(device) if device is not None else torch.device("cpu")
    return TorchMDP(
        transitions=_csr_tensor(matrix, dev, dtype),
        transitions_t=_csr_tensor(matrix.T.tocsr(), dev, dtype),
        absorbing=torch.from_numpy(mask.copy()).to(dev),
        num_states=num_states,
        num_actions=num_actions,
        host=matrix,
    )


def soft_policy(q: torch.Tensor, v: torch.Tensor, absorbing: torch.Tensor) -> torch.Tensor:
    """MaxEnt policy (3.5): π(a|x) = exp(Q(x,a) − V(x)), uniform on absorbing states.

    Args:
        q: (N, A) Q values.
        v: (N,) values with ``v = logsumexp(q)`` on non-absorbing states.
        absorbing: bool (N,).

    Returns:
        (N, A) action probabilities.
    """
    pi = torch.softmax(q, dim=1)
    uniform = torch.full_like(pi, 1.0 / q.shape[1])
    return torch.where(absorbing[:, None], uniform, pi)


def _greedy_policy(q: torch.Tensor, absorbing: torch.Tensor, tie_tol: float) -> torch.Tensor:
    best = q.max(dim=1, keepdim=True).values
    ties = (q >= best - tie_tol * (1.0 + best.abs())).to(q.dtype)
    pi = ties / ties.sum(dim=1, keepdim=True)
    uniform = torch.full_like(pi, 1.0 / q.shape[1])
    return torch.where(absorbing[:, None], uniform, pi)


def _check_inputs(
    mdp: TorchMDP, reward: torch.Tensor, terminal: torch.Tensor | None
) -> tuple[torch.Tensor, torch.Tensor]:
    n, a = mdp.num_states, mdp.num_actions
    if reward.dim() == 1:
        if reward.shape[0] != n:
            raise ValueError(
                f"reward has shape {tuple(reward.shape)}, expected ({n}, {a}) or ({n},)"
            )
        reward = reward[:, None].expand(n, a)
    if tuple(reward.shape) != (n, a):
        raise ValueError(f"reward has shape {tuple(reward.shape)}, expected ({n}, {a})")
    if terminal is None:
        terminal = torch.zeros(n, dtype=reward.dtype, device=reward.device)
    elif tuple(terminal.shape) != (n,):
        raise ValueError(f"terminal reward has shape {tuple(terminal.shape)}, expected ({n},)")
    return reward, terminal


def precision_floor(dtype: torch.dtype, magnitude: float) -> float:
    """The smallest change an iteration on values of size ``magnitude`` can resolve in
    ``dtype`` (16 ulps): tolerances are raised to it so float32 runs stop instead of
    stalling at rounding noise until the iteration cap."""
    return 16.0 * float(torch.finfo(dtype).eps) * (1.0 + abs(magnitude))


def _fixed_point(
    step: Callable[[torch.Tensor], torch.Tensor], x0: torch.Tensor, *, tol: float, max_iter: int
) -> tuple[torch.Tensor, int, float]:
    """``x ← step(x)`` from ``x0`` until ``max |step(x) − x| <= tol`` (or a non-finite
    change, or ``max_iter`` steps).

    Returns:
        ``(x, iterations, residual)``: the last iterate ``step(x)``, the steps done and
        the sup-norm of the last change.
    """
    x = x0
    residual = float("inf")
    iterations = 0
    for iterations in range(1, max_iter + 1):  # noqa: B007
        g = step(x)
        residual = float((g - x).abs().max())
        x = g
        if residual <= tol or not math.isfinite(residual):
            break
    return x, iterations, residual


def _value_iteration(
    mdp: TorchMDP,
    reward: torch.Tensor,
    gamma: float,
    terminal: torch.Tensor | None,
    tol: float,
    max_iter: int,
    q_init: torch.Tensor | None,
    soft: bool,
) -> tuple[torch.Tensor, torch.Tensor, int, float, bool]:
    reward, terminal = _check_inputs(mdp, reward, terminal)
    gamma = check_gamma(gamma)
    if tol <= 0:
        raise ValueError(f"tol must be positive, got {tol}")
    n, a = mdp.num_states, mdp.num_actions
    absorbing = mdp.absorbing
    if q_init is None:
        q = reward.clone()
    else:
        if tuple(q_init.shape) != (n, a):
            raise ValueError(f"q_init has shape {tuple(q_init.shape)}, expected ({n}, {a})")
        q = q_init.to(device=reward.device, dtype=reward.dtype)
    p = mdp.transitions

    def backup(q: torch.Tensor) -> torch.Tensor:
        v = torch.logsumexp(q, dim=1) if soft else q.max(dim=1).values
        v = torch.where(absorbing, terminal, v)
        return reward + gamma * (p @ v).view(n, a)

    # below a few ulps of |Q| the change cannot shrink further (float32 especially)
    magnitude = float(reward.abs().max()) / (1.0 - gamma) + float(terminal.abs().max())
    tol = max(tol, precision_floor(q.dtype, magnitude))
    with loop_threads(p):
        q, iterations, residual = _fixed_point(backup, q, tol=tol, max_iter=max_iter)
    v = torch.logsumexp(q, dim=1) if soft else q.max(dim=1).values
    v = torch.where(absorbing, terminal, v)
    return q, v, iterations, residual, residual <= tol


def _to_host(matrix: torch.Tensor) -> sp.csr_matrix:
    crow = matrix.crow_indices().cpu().numpy()
    col = matrix.col_indices().cpu().numpy()
    val = matrix.values().detach().cpu().to(torch.float64).numpy()
    return sp.csr_matrix((val, col, crow), shape=tuple(matrix.shape))


def _soft_max(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(logsumexp(q, axis=1), softmax(q, axis=1))`` of an (N, A) array in numpy, stably.

    Computed on the (A, N) transpose: numpy reduces over a short last axis much more
    slowly than across rows."""
    work = q.T.copy()
    top = work.max(axis=0)
    work -= top
    np.exp(work, out=work)
    total = work.sum(axis=0)
    work /= total
    return top + np.log(total), work.T


class ChainSystem:
    """``J_π x = b`` and ``J_πᵀ x = b`` with ``J_π = I − γ P_π``, for policies that drift
    from call to call (training steps), on one reused sparse LU (in block triangular
    form where the product's chain has one, :mod:`irl.block_lu`).

    Newton's method for soft VI needs ``J_π`` at its iterates and the adjoint needs
    ``J_πᵀ`` at the converged policy; between training steps π changes a little, so
    the LU of a nearby ``J_π₀`` solves the current system by iterative refinement
    ``x ← x + J_π₀⁻¹ (b − J_π x)`` at the rate ``‖I − J_π₀⁻¹ J_π‖`` (small when π is near
    π₀), each sweep one pair of triangular solves and one sparse matvec with P — no
    matrix is formed. The LU is refactorised at the current policy when it has gone
    stale (:meth:`stale`): the observed rate is worse than :data:`REFACTOR_RATE`
    (the LU then costs extra sweeps in every later step too), or means more sweeps
    in this solve than a factorisation is worth (:data:`REFACTOR_SWEEPS`; measured
    on grid products, a factorisation on the block LU's plan costs about 7 sweeps at
    748 states and 14 at 11 591, and a training step's cost stays flat for limits of
    6 to 20 sweeps and rates of 0.1 to 0.25).
    The rule depends on residuals only, never on timings, so runs are repeatable.

    Attributes:
        factorizations: LUs computed so far (for diagnostics and benchmarks).
    """

    #: a factorisation is worth about this many refinement sweeps
    REFACTOR_SWEEPS = 20
    #: a kept LU whose sweeps shrink the residual by less than this is refactorised
    REFACTOR_RATE = 0.25

    def __init__(self, mdp: TorchMDP, gamma: float) -> None:
        self.mdp = mdp
        self.gamma = float(gamma)
        n = mdp.num_states
        self._p = mdp.host if mdp.host is not None else _to_host(mdp.transitions)
        self._pt: sp.csr_matrix | None = None  # Pᵀ, for transposed solves
        absorbing = mdp.absorbing.cpu().numpy()
        self._absorbing = absorbing
        # J_π's pattern for every π: the diagonal and every transition of a live state
        self._chain = ChainPattern(self._p, absorbing)
        pattern = self._chain.pattern
        blocks = chain_blocks(pattern)
        self._pattern, self._blocks = pattern, blocks
        # worked out at the first factorisation: a system may only be asked lu_fits
        self._plan: FactorPlan | None = None
        bounds = (0, n) if blocks is None else blocks.bounds
        #: states of the largest diagonal block the LU factorises
        self.largest_block = int(np.diff(bounds).max())
        self._lu: BlockTriangularLU | None = None
        self.factorizations = 0

    def fits(self, mdp: TorchMDP, gamma: float) -> bool:
        """Whether this system is the one of ``mdp`` at discount ``gamma``."""
        return self.mdp is mdp and self.gamma == float(gamma)

    def matrix_data(self, policy: np.ndarray) -> np.ndarray:
        """The CSR values of ``J_π = I − γP_π`` (absorbing rows: identity, :mod:`irl.chain`)
        on the system's fixed pattern: ``J_xx' = [x = x'] − γ Σ_a π(a|x) P(x'|x, a)``."""
        data = self._chain.values(policy)
        data *= -self.gamma
        data[self._chain.diagonal] += 1.0
        return data

    def factor(self, policy: np.ndarray) -> BlockTriangularLU:
        """Factorise ``J_π`` at ``policy`` and keep it.

        J is strictly diagonally dominant by rows (``J_xx = 1 − γP_π(x, x) > γ
        Σ_{x'≠x} P_π(x, x')``), a nonsingular M-matrix, and so is each diagonal block
        of it: :func:`~irl.block_lu.diagonal_lu` factorises them without pivoting. Where
        the product's chain has a block triangular form
        (:func:`~irl.block_lu.chain_blocks`), only the diagonal blocks are factorised.
        """
        if self._plan is None:
            self._plan = FactorPlan(self._pattern, self._blocks)
        self._lu = self._plan.factor(self.matrix_data(policy))
        self.factorizations += 1
        return self._lu

    def fork(self, *, with_lu: bool = True) -> ChainSystem:
        """A system on the same pattern and factorisation plan (worked out here if it
        was not yet), starting from this one's LU (``with_lu``) or from none, whose
        later factorisations do not change this one: a solve on it leaves this system
        as it was, so solves that start from it are repeatable."""
        if self._plan is None:
            self._plan = FactorPlan(self._pattern, self._blocks)
        twin = copy.copy(self)  # shares the arrays, the pattern and the plan: never mutated
        if not with_lu:
            twin._lu = None
        return twin

    def lu(self, policy: np.ndarray) -> BlockTriangularLU:
        """The kept LU, factorising at ``policy`` when there is none yet."""
        return self._lu if self._lu is not None else self.factor(policy)

    def apply(self, policy: np.ndarray, x: np.ndarray, *, trans: bool = False) -> np.ndarray:
        """``J_π x`` (or ``J_πᵀ x``), matrix-free."""
        return self._apply(self._weights(policy), x, trans)

    def _weights(self, policy: np.ndarray) -> np.ndarray:
        """The weights of P_π (:func:`irl.chain.stopped_policy`)."""
        return stopped_policy(policy, self._absorbing)

    def _apply(self, weights: np.ndarray, x: np.ndarray, trans: bool) -> np.ndarray:
        if trans:
            if self._pt is None:
                self._pt = self._p.T.tocsr()
            return x - self.gamma * (self._pt @ (weights * x[:, None]).reshape(-1))
        px = (self._p @ x).reshape(weights.shape)
        # einsum, not (weights * px).sum(axis=1): numpy reduces a short last axis slowly
        return x - self.gamma * np.einsum("xa,xa->x", weights, px)

    def stale(self, rate: float, residual: float, tol: float) -> bool:
        """Whether the kept LU should be refactorised, given the rate its last sweep
        converged at and the residual left to bring down to ``tol``."""
        if residual <= tol:
            return False
        if not rate <= self.REFACTOR_RATE:
            return True
        return math.log(tol / residual) / math.log(max(rate, 1e-300)) > self.REFACTOR_SWEEPS

    def solve(
        self,
        policy: np.ndarray,
        rhs: np.ndarray,
        *,
        trans: bool = False,
        rtol: float = 1e-12,
        max_sweeps: int = 200,
        x0: np.ndarray | None = None,
    ) -> tuple[np.ndarray, int, float]:
        """Solve ``J_π x = rhs`` (``trans=True``: ``J_πᵀ x = rhs``) to a residual of
        ``‖rhs − J x‖₁ <= rtol ‖rhs‖₁``, from ``x0`` (e.g. the last step's solution)
        corrected by one sweep, or from ``J_π₀⁻¹ rhs``.

        Returns:
            ``(x, sweeps, residual)``, the relative residual of ``x``; after
            ``max_sweeps`` the last iterate is returned.
        """
        mode = "T" if trans else "N"
        scale = float(np.abs(rhs).sum())
        if scale == 0.0:
            return np.zeros_like(rhs), 0, 0.0
        lu = self.lu(policy)
        weights = self._weights(policy)
        if x0 is None:
            x = lu.solve(rhs, trans=mode)
        else:
            x = x0 + lu.solve(rhs - self._apply(weights, x0, trans), trans=mode)
        previous = residual = float("inf")
        fresh = False
        for sweep in range(1, max_sweeps + 1):
            r = rhs - self._apply(weights, x, trans)
            residual = float(np.abs(r).sum()) / scale
            if residual <= rtol or not math.isfinite(residual):
                return x, sweep, residual
            if not fresh and self.stale(residual / previous, residual, rtol):
                lu, fresh = self.factor(policy), True
                x = lu.solve(rhs, trans=mode)
                previous = float("inf")
                continue
            previous = residual
            x = x + lu.solve(r, trans=mode)
        return x, max_sweeps, residual


def lu_fits(mdp: TorchMDP, gamma: float, cache: dict[str, Any] | None) -> bool:
    """Whether the ``"auto"`` solvers take the LU of ``I − γ P_π`` for ``mdp``: on CPU,
    when no diagonal block of it has more than :data:`LU_MAX_STATES` states."""
    if mdp.device.type != "cpu":
        return False
    if mdp.num_states <= LU_MAX_STATES:
        return True
    return chain_system(mdp, gamma, cache).largest_block <= LU_MAX_STATES


def chain_system(mdp: TorchMDP, gamma: float, cache: dict[str, Any] | None) -> ChainSystem:
    """The :class:`ChainSystem` kept in ``cache`` for ``mdp`` (a new one when there is
    none or it belongs to another MDP or discount; a new one is stored in ``cache``)."""
    system = None if cache is None else cache.get("chain")
    if system is None or not system.fits(mdp, gamma):
        system = ChainSystem(mdp, gamma)
        if cache is not None:
            cache["chain"] = system
    return system


def _richardson(chain: sp.csr_matrix, f: np.ndarray, forcing: float) -> np.ndarray:
    """Approximately solve ``(I − chain) δ = f`` by ``δ ← f + chain δ`` (chain = γ P_π),
    until a sweep changes δ by at most ``forcing · ‖f‖∞``."""
    delta = f.copy()
    stop = forcing * float(np.abs(f).max())
    for _ in range(100_000):
        new = f + chain @ delta
        change = float(np.abs(new - delta).max())
        delta = new
        if change <= stop:
            break
    return delta


def _soft_newton(
    mdp: TorchMDP,
    reward: torch.Tensor,
    gamma: float,
    terminal: torch.Tensor,
    tol: float,
    max_iter: int,
    q_init: torch.Tensor | None,
    cache: dict[str, Any] | None,
    inner: str = "lu",
    forcing: float = 1e-2,
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, int, float]:
    """Newton's method on ``V = T(V)`` (3.4), with the Jacobian ``I − γ P_π`` factorised
    once and reused while it keeps converging fast (``inner="lu"``), or solved
    inexactly by Richardson sweeps on the N×N state chain (``inner="richardson"``,
    to ``forcing`` times the residual: inexact Newton, for products too big to
    factorise).

    ``V ← V − J⁻¹ (V − T(V))`` with ``T(V) = logsumexp(R + γ P V)`` on non-absorbing
    states and the terminal reward on absorbing ones. With J at the current policy
    this is soft policy iteration (quadratic convergence); the LU of a nearby
    policy's J (the :class:`ChainSystem` in ``cache``, e.g. from the last training
    step) converges linearly at a small rate and costs only triangular solves; J is
    refactorised at the current iterate when that LU has gone stale
    (:meth:`ChainSystem.stale`). Far from the fixed point a chord step can make the
    residual grow; after the second time, every iteration refactorises (true
    Newton steps, i.e. soft policy iteration, which converges from anywhere).
    Stops when
    ``γ ‖V − T(V)‖∞ <= tol`` (the largest Q change one more backup could make) and
    returns ``Q = R + γ P T(V)``, its values and its soft policy (3.5), as
    :func:`soft_policy` gives them.
    """
    n, a = mdp.num_states, mdp.num_actions
    r = reward.detach().cpu().to(torch.float64).numpy()
    term = terminal.detach().cpu().to(torch.float64).numpy()
    absorbing = mdp.absorbing.cpu().numpy()
    p = mdp.host if mdp.host is not None else _to_host(mdp.transitions)
    q = r if q_init is None else q_init.detach().cpu().to(torch.float64).numpy()
    v = np.where(absorbing, term, _soft_max(q)[0])
    system = chain_system(mdp, gamma, cache) if inner == "lu" else None
    residual = previous = float("inf")
    growths = 0  # iterations whose residual grew
    iterations = 0
    for iterations in range(1, max_iter + 1):  # noqa: B007
        q = r + gamma * (p @ v).reshape(n, a)
        logz, policy = _soft_max(q)
        t = np.where(absorbing, term, logz)
        f = v - t
        size = float(np.abs(f).max())
        residual = gamma * size
        if residual <= tol or not np.isfinite(residual):
            v = t
            break
        if system is None:
            chain = policy_chain(p, policy, absorbing)
            v = v - _richardson(gamma * chain, f, forcing)
        else:
            rate = size / previous
            growths += rate >= 1.0
            if growths >= 2 or system.stale(rate, residual, tol):
                system.factor(policy)
            v = v - system.lu(policy).solve(f)
        previous = size
    q = r + gamma * (p @ v).reshape(n, a)
    logz, policy = _soft_max(q)
    policy[absorbing] = 1.0 / a  # absorbing states take no action (soft_policy's rule)

    def back(x: np.ndarray) -> torch.Tensor:
        return torch.from_numpy(np.ascontiguousarray(x)).to(reward.device, reward.dtype)

    return back(q), back(np.where(absorbing, term, logz)), back(policy), iterations, residual


def soft_bellman(
    mdp: TorchMDP,
    reward: torch.Tensor,
    gamma: float,
    *,
    terminal: torch.Tensor | None = None,
    tol: float = DEFAULT_TOL,
    max_iter: int = DEFAULT_MAX_ITER,
    q_init: torch.Tensor | None = None,
    method: str = "auto",
    cache: dict[str, Any] | None = None,
) -> BellmanResult:
    """Soft value iteration (3.4) to tolerance, on torch tensors; policy (3.5).

    ``method="vi"`` iterates ``Q ← R + γ P V(Q)`` from ``q_init`` (warm start;
    default R) until ``max |Q_k+1 − Q_k| <= tol``; the distance to the fixed point
    is then at most ``γ tol / (1 − γ)``. It converges at rate γ, so it needs about
    ``log(tol / ‖ΔR‖) / log γ`` sweeps even when warm-started.
    ``method="newton"`` runs Newton's method on the same fixed point (soft policy
    iteration; sparse LU of the N×N state chain, CPU, scipy), reusing the LU in
    ``cache`` across calls while it converges fast: a handful of iterations,
    stopping when one more backup would change Q by at most ``tol``.
    ``method="inexact-newton"`` does the same Newton iterations with each linear
    solve done approximately by Richardson sweeps on the N×N state chain (scipy,
    CPU): no factorisation, each sweep one N×N sparse matvec.
    ``"auto"`` picks Newton on CPU where the LU fits (:func:`lu_fits`: diagonal
    blocks up to :data:`LU_MAX_STATES` states), inexact Newton on larger CPU
    products, and VI on CUDA.
    Does not warn: the caller inspects ``converged``.

    Args:
        mdp: the MDP's torch arrays.
        reward: (N, A) reward R(x, a) (or (N,) for a state reward), same device.
        gamma: discount in [0, 1).
        terminal: (N,) terminal reward, used on absorbing states (default 0).
        tol: stopping tolerance on the sup-norm of the Q change.
        max_iter: cap on the number of backups.
        q_init: (N, A) starting Q (e.g. the previous training step's).
        method: ``"auto"``, ``"vi"``, ``"newton"`` or ``"inexact-newton"``.
        cache: a dict kept by the caller between calls on the same MDP: Newton keeps
            its :class:`ChainSystem` (the LU of ``I − γ P_π``) there, shared with the
            adjoint's direct solve.

    Returns:
        A :class:`BellmanResult` with the soft policy.
    """
    if method == "auto":
        if mdp.device.type != "cpu":
            method = "vi"
        else:
            method = "newton" if lu_fits(mdp, gamma, cache) else "inexact-newton"
    if method == "vi":
        q, v, it, res, ok = _value_iteration(
            mdp, reward, gamma, terminal, tol, max_iter, q_init, soft=True
        )
    elif method in ("newton", "inexact-newton"):
        reward, terminal_t = _check_inputs(mdp, reward, terminal)
        gamma = check_gamma(gamma)
        if q_init is not None and tuple(q_init.shape) != (mdp.num_states, mdp.num_actions):
            raise ValueError(
                f"q_init has shape {tuple(q_init.shape)}, "
                f"expected ({mdp.num_states}, {mdp.num_actions})"
            )
        inner = "lu" if method == "newton" else "richardson"
        q, v, policy, it, res = _soft_newton(
            mdp, reward, gamma, terminal_t, tol, min(max_iter, 500), q_init, cache, inner
        )
        return BellmanResult(q, v, policy, it, res, res <= tol)
    else:
        raise ValueError(
            f"unknown method {method!r}; use 'auto', 'vi', 'newton' or 'inexact-newton'"
        )
    return BellmanResult(q, v, soft_policy(q, v, mdp.absorbing), it, res, ok)


def hard_bellman(
    mdp: TorchMDP,
    reward: torch.Tensor,
    gamma: float,
    *,
    terminal: torch.Tensor | None = None,
    tol: float = DEFAULT_TOL,
    max_iter: int = DEFAULT_MAX_ITER,
    q_init: torch.Tensor | None = None,
    tie_tol: float = 1e-9,
) -> BellmanResult:
    """Hard (max) value iteration, ``V(x) = max_a Q(x, a)``; greedy policy.

    The greedy policy splits its mass evenly over the actions whose Q is within
    ``tie_tol · (1 + |max Q|)`` of the best one (ties split evenly, not argmax's
    first index, so symmetric problems give symmetric policies).

    Args: as :func:`soft_bellman`, plus ``tie_tol``.

    Returns:
        A :class:`BellmanResult` with the greedy policy.
    """
    q, v, it, res, ok = _value_iteration(
        mdp, reward, gamma, terminal, tol, max_iter, q_init, soft=False
    )
    return BellmanResult(q, v, _greedy_policy(q, mdp.absorbing, tie_tol), it, res, ok)


# -- public numpy entry points -------------------------------------------------------------


def _as_tensor(
    value: Any, name: str, device: torch.device, dtype: torch.dtype
) -> torch.Tensor | None:
    if value is None:
        return None
    if isinstance(value, torch.Tensor):
        tensor = value.detach().to(device=device, dtype=dtype)
    else:
        try:
            array = np.asarray(value, dtype=np.float64)
        except (TypeError, ValueError) as err:
            raise ValueError(f"{name} must be a numeric array: {err}") from None
        tensor = torch.from_numpy(array.copy()).to(device=device, dtype=dtype)
    if not torch.isfinite(tensor).all():
        raise ValueError(f"{name} contains NaN or inf")
    return tensor


def product_to_torch(
    product: Any, *, device: torch.device | str | None = None, dtype: torch.dtype = torch.float64
) -> TorchMDP:
    """:func:`to_torch_mdp` of a ProductMDP or FiniteMDP (reads ``transitions``,
    ``num_actions`` and, if present, ``absorbing``)."""
    for attribute in ("transitions", "num_actions"):
        if not hasattr(product, attribute):
            raise TypeError(
                f"expected a ProductMDP or FiniteMDP, got {type(product).__name__} "
                f"without {attribute!r}"
            )
    return to_torch_mdp(
        product.transitions,
        product.num_actions,
        getattr(product, "absorbing", None),
        device=device,
        dtype=dtype,
    )


def _run_public(
    product: Any,
    reward: Any,
    gamma: float | None,
    terminal: Any,
    tol: float,
    max_iter: int,
    q_init: Any,
    device: torch.device | str | None,
    dtype: torch.dtype,
    soft: bool,
    method: str = "auto",
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    dev = torch.device(device) if device is not None else torch.device("cpu")
    mdp = product_to_torch(product, device=dev, dtype=dtype)
    gamma = check_gamma(product.gamma if gamma is None else gamma)
    r = _as_tensor(reward, "reward", dev, dtype)
    if r is None:
        raise ValueError("reward is required: an (N, A) or (N,) array")
    t = _as_tensor(terminal, "terminal", dev, dtype)
    q0 = _as_tensor(q_init, "q_init", dev, dtype)
    if soft:
        result = soft_bellman(
            mdp, r, gamma, terminal=t, tol=tol, max_iter=max_iter, q_init=q0, method=method
        )
    else:
        result = hard_bellman(mdp, r, gamma, terminal=t, tol=tol, max_iter=max_iter, q_init=q0)
    if not result.converged:
        warnings.warn(
            f"{'soft' if soft else 'hard'} value iteration did not converge in {max_iter} "
            f"iterations: last change {result.residual:.3g} > tol {tol:.3g}",
            RuntimeWarning,
            stacklevel=3,
        )
    return (
        result.q.cpu().numpy(),
        result.v.cpu().numpy(),
        result.policy.cpu().numpy(),
    )


def soft_value_iteration(
    product: Any,
    reward: Any,
    gamma: float | None = None,
    *,
    terminal: Any = None,
    tol: float = DEFAULT_TOL,
    max_iter: int = DEFAULT_MAX_ITER,
    q_init: Any = None,
    q0: Any = None,
    device: torch.device | str | None = None,
    dtype: torch.dtype = torch.float64,
    method: str = "auto",
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Soft value iteration (3.4) and the MaxEnt policy (3.5) on a product MDP.

    Args:
        product: a ProductMDP (or FiniteMDP): ``transitions`` CSR (N*A, N),
            ``num_actions``, optional ``absorbing`` (N,) bool, ``gamma``.
        reward: (N, A) reward R(x, a), or (N,) for a state reward.
        gamma: discount in [0, 1); None takes ``product.gamma``.
        terminal: (N,) terminal reward V(x) on absorbing states (default zeros).
        tol: stop when ``max |Q_k+1 − Q_k| <= tol``.
        max_iter: iteration cap; reaching it warns (``RuntimeWarning``).
        q_init: (N, A) warm start (``q0`` is accepted as an alias).
        device: torch device for the computation (CPU default; ``"cuda"`` works).
        dtype: torch floating dtype (float64 default).
        method: ``"auto"``, ``"vi"`` (value iteration, torch) or ``"newton"`` (soft
            policy iteration with sparse LU, CPU); see :func:`soft_bellman`.

    Returns:
        ``(Q, V, policy)`` as numpy arrays of shapes (N, A), (N,), (N, A); the
        policy is uniform on absorbing states.

    Raises:
        ValueError: on bad shapes, NaN/inf input or gamma outside [0, 1) (an
            ``MDPError``, from :func:`automata.mdp.check_gamma`).
    """
    return _run_public(
        product,
        reward,
        gamma,
        terminal,
        tol,
        max_iter,
        q_init if q_init is not None else q0,
        device,
        dtype,
        soft=True,
        method=method,
    )


def hard_value_iteration(
    product: Any,
    reward: Any,
    gamma: float | None = None,
    *,
    terminal: Any = None,
    tol: float = DEFAULT_TOL,
    max_iter: int = DEFAULT_MAX_ITER,
    q_init: Any = None,
    q0: Any = None,
    device: torch.device | str | None = None,
    dtype: torch.dtype = torch.float64,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Hard value iteration ``V = max_a Q`` and the greedy policy on a product MDP.

    Same arguments and return shapes as :func:`soft_value_iteration`. The greedy
    policy splits its mass evenly over tied best actions (relative tolerance
    1e-9) and is uniform on absorbing states.
    """
    return _run_public(
        product,
        reward,
        gamma,
        terminal,
        tol,
        max_iter,
        q_init if q_init is not None else q0,
        device,
        dtype,
        soft=False,
    )

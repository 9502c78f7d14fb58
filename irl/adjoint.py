"""The exact gradient of the demonstration log-likelihood through the soft Bellman fixed point.

docs/semantics.md (3.6)–(3.7): with ``M = P Π_θ``,
``∂L_D/∂θ = gᵀ (I − γM)^-1 ∂R/∂θ``, ``g(x, a) = n(x, a) − n(x) π(a|x)``.
We never form ``∂Q/∂θ``: :func:`adjoint_solve` solves ``(I − γM)ᵀ λ = g`` once,
and the engine then runs one backward pass of R_θ with upstream gradient λ
(and ``γ μ`` into the terminal rewards of absorbing states; see below).

Derivation of the absorbing part. On absorbing x', ``V(x') = R^term(x')`` does
not depend on Q, so ``dQ = dR + γ P (Π dQ |non-absorbing + dR^term |absorbing)``
and ``dL_D = λᵀ dR + γ μᵀ dR^term`` with ``μ(x') = Σ_{x,a} P(x'|x,a) λ(x,a)``
restricted to absorbing x'. On non-absorbing x' the same pull-back gives
``(Mᵀ λ)(x', a') = π(a'|x') μ(x')``; λ is zero on absorbing rows.

Two solvers, both warm-startable (the engine passes the previous step's λ):

* ``"iterative"`` — the fixed point ``λ ← g + γ Mᵀ λ`` in torch: one sparse
  transpose matvec per sweep, no matrix built, runs unchanged on CUDA. It
  contracts at rate γ in ℓ1 (Mᵀ is non-expansive in ℓ1 because M's rows sum to
  at most 1), so the stopping rule is ``‖Δλ‖₁ <= tol ‖g‖₁``.
* ``"direct"`` — eliminate the action dimension: ``(I − γ P_πᵀ) μ = Pᵀ g`` with
  the N×N state chain ``P_π``, solved on a sparse LU (scipy) and
  ``λ = g + γ Π μ``, to a relative ℓ1 residual of ``tol``, warm-started from
  the last step's μ; independent of γ (good when γ → 1), CPU only. The LU is the
  :class:`irl.solvers.ChainSystem` shared with Newton's soft VI: usually one of a
  nearby policy (the same training step's, or an earlier one's), which
  iterative refinement corrects in a few triangular solves; it is refactorised
  only when refinement would take longer than a factorisation.
* ``"state"`` — the fixed point of that N×N system, ``μ ← Pᵀg + γ P_πᵀ μ``, in
  scipy (CPU), warm-started: the same rate γ as ``"iterative"`` but each sweep
  is one N×N sparse matvec, several times cheaper than the N·A-sized torch sweep.

``"auto"`` takes ``"direct"`` on CPU where the LU stays cheap enough
(:func:`irl.solvers.lu_fits`: diagonal blocks up to
:data:`irl.solvers.LU_MAX_STATES` states, see there), ``"state"`` on larger CPU
products, and ``"iterative"`` on CUDA. The
module also holds :func:`unrolled_log_likelihood`, autograd through an unrolled
value iteration — the reference the tests and the benchmark compare against;
the engine never uses it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from irl.chain import policy_chain, stopped_policy
from irl.solvers import (
    TorchMDP,
    _to_host,
    chain_system,
    loop_threads,
    lu_fits,
    precision_floor,
)

__all__ = [
    "AdjointResult",
    "adjoint_solve",
    "likelihood_residual",
    "log_likelihood",
    "unrolled_log_likelihood",
]


@dataclass(frozen=True)
class AdjointResult:
    """Solution of ``(I − γM)ᵀ λ = g``.

    Attributes:
        lam: (N, A) adjoint λ(x, a); zero on absorbing states.
        mu: (N,) ``μ = Pᵀ λ``, the discounted flow into each state; ``γ μ`` on
            absorbing states is the upstream gradient of their terminal reward.
        iterations: sweeps done (refinement sweeps for the direct solve).
        residual: ‖Δλ‖₁ / ‖g‖₁ of the last sweep (the direct solve: the relative
            ℓ1 residual of its N×N system).
        converged: whether the tolerance was reached.
    """

    lam: torch.Tensor
    mu: torch.Tensor
    iterations: int
    residual: float
    converged: bool


def likelihood_residual(
    counts: torch.Tensor, policy: torch.Tensor, absorbing: torch.Tensor
) -> torch.Tensor:
    """``g(x, a) = n(x, a) − n(x) π(a|x)`` on non-absorbing x, 0 on absorbing x (3.7).

    It is ``∂L_D/∂Q(x, a)`` at fixed R.

    Args:
        counts: (N, A) visit counts n(x, a) of the demonstrations.
        policy: (N, A) π_θ.
        absorbing: bool (N,).

    Returns:
        (N, A) tensor g.
    """
    g = counts - counts.sum(dim=1, keepdim=True) * policy
    return torch.where(absorbing[:, None], torch.zeros_like(g), g)


def log_likelihood(
    counts: torch.Tensor, q: torch.Tensor, v: torch.Tensor, absorbing: torch.Tensor
) -> torch.Tensor:
    """``L_D = Σ_x Σ_a n(x, a) log π(a|x)`` with ``log π = Q − V`` (3.5), (3.7).

    Absorbing states take no action, so their counts are ignored.

    Args:
        counts: (N, A) visit counts.
        q: (N, A) soft Q values.
        v: (N,) soft values, ``logsumexp(q)`` on non-absorbing states.
        absorbing: bool (N,).

    Returns:
        A scalar tensor.
    """
    logp = q - v[:, None]
    terms = torch.where(absorbing[:, None], torch.zeros_like(logp), counts * logp)
    return terms.sum()


def _pull_back(mdp: TorchMDP, lam: torch.Tensor) -> torch.Tensor:
    """μ(x') = Σ_{x,a} P(x'|x,a) λ(x,a), shape (N,)."""
    return mdp.transitions_t @ lam.reshape(-1)


def _iterative(
    mdp: TorchMDP,
    policy: torch.Tensor,
    g: torch.Tensor,
    gamma: float,
    tol: float,
    max_iter: int,
    lam_init: torch.Tensor | None,
) -> AdjointResult:
    live = (~mdp.absorbing).to(policy.dtype)[
        :, None
    ] * policy  # Π, zero on absorbing rows (irl.chain)
    lam = g.clone() if lam_init is None else lam_init.to(dtype=g.dtype, device=g.device)
    scale = float(g.abs().sum())
    if scale == 0.0:
        zero = torch.zeros_like(g)
        return AdjointResult(zero, _pull_back(mdp, zero), 0, 0.0, True)
    tol = max(tol, precision_floor(g.dtype, 1.0 / (1.0 - gamma)))  # relative ℓ1: no better
    residual = float("inf")
    iterations = 0
    with loop_threads(mdp.transitions_t):
        for iterations in range(1, max_iter + 1):  # noqa: B007
            mu = _pull_back(mdp, lam)
            lam_new = g + gamma * live * mu[:, None]
            residual = float((lam_new - lam).abs().sum()) / scale
            lam = lam_new
            if residual <= tol:
                break
    return AdjointResult(lam, _pull_back(mdp, lam), iterations, residual, residual <= tol)


@dataclass(frozen=True)
class _StateSystem:
    """The adjoint reduced to the state chain, on the host in float64:
    ``(I − γ P_π)ᵀ μ = Pᵀ g``, then ``λ = g + γ Π μ`` (Π zero on absorbing rows)."""

    pi: np.ndarray  # (N, A)
    absorbing: np.ndarray  # (N,) bool
    g: np.ndarray  # (N, A)
    rhs: np.ndarray  # (N,) Pᵀ g
    mu0: np.ndarray | None  # Pᵀ lam_init: the last step's μ, a close start

    @classmethod
    def of(
        cls, mdp: TorchMDP, policy: torch.Tensor, g: torch.Tensor, lam_init: torch.Tensor | None
    ) -> _StateSystem:
        p = mdp.host if mdp.host is not None else _to_host(mdp.transitions)  # (N*A, N)
        g_np = g.detach().cpu().to(torch.float64).numpy()
        mu0 = None
        if lam_init is not None:
            mu0 = p.T @ lam_init.detach().cpu().to(torch.float64).numpy().reshape(-1)
        return cls(
            policy.detach().cpu().to(torch.float64).numpy(),
            mdp.absorbing.cpu().numpy(),
            g_np,
            p.T @ g_np.reshape(-1),
            mu0,
        )

    def result(
        self,
        mu: np.ndarray,
        gamma: float,
        like: torch.Tensor,
        iterations: int,
        residual: float,
        tol: float,
    ) -> AdjointResult:
        """λ from μ, both as tensors on ``like``'s device and dtype."""
        lam = self.g + gamma * stopped_policy(self.pi, self.absorbing) * mu[:, None]
        lam_t = torch.from_numpy(np.ascontiguousarray(lam)).to(device=like.device, dtype=like.dtype)
        mu_t = torch.from_numpy(np.ascontiguousarray(mu)).to(device=like.device, dtype=like.dtype)
        converged = residual <= tol and bool(np.isfinite(lam).all())
        return AdjointResult(lam_t, mu_t, iterations, residual, converged)


def _direct(
    mdp: TorchMDP,
    policy: torch.Tensor,
    g: torch.Tensor,
    gamma: float,
    tol: float,
    lam_init: torch.Tensor | None,
    cache: dict[str, Any] | None,
) -> AdjointResult:
    state = _StateSystem.of(mdp, policy, g, lam_init)
    # (I − γ P_π)ᵀ μ = Pᵀ g on the LU shared with Newton's soft VI, refined to tol
    system = chain_system(mdp, gamma, cache)
    mu, sweeps, residual = system.solve(state.pi, state.rhs, trans=True, rtol=tol, x0=state.mu0)
    return state.result(mu, gamma, g, sweeps, residual, tol)


def _state_iterative(
    mdp: TorchMDP,
    policy: torch.Tensor,
    g: torch.Tensor,
    gamma: float,
    tol: float,
    max_iter: int,
    lam_init: torch.Tensor | None,
) -> AdjointResult:
    """The fixed point on the N-dimensional state chain, in scipy (CPU):
    ``μ ← Pᵀg + γ P_πᵀ μ``, then ``λ = g + γ Π μ``. The same contraction as
    ``"iterative"``, but each sweep is one N×N sparse matvec instead of N·A-sized
    torch work. Warm start: ``μ = Pᵀ lam_init``. Stops when ``‖Δμ‖₁ <= tol ‖Pᵀg‖₁``."""
    state = _StateSystem.of(mdp, policy, g, lam_init)
    rhs = state.rhs
    p = mdp.host if mdp.host is not None else _to_host(mdp.transitions)
    chain_t = (gamma * policy_chain(p, state.pi, state.absorbing)).T.tocsr()  # γ P_πᵀ
    mu = rhs.copy() if state.mu0 is None else state.mu0
    scale = float(np.abs(rhs).sum())
    tol = max(tol, precision_floor(g.dtype, 1.0 / (1.0 - gamma)))
    residual = 0.0 if scale == 0.0 else float("inf")
    iterations = 0
    if scale > 0.0:
        for iterations in range(1, max_iter + 1):  # noqa: B007
            mu_new = rhs + chain_t @ mu
            residual = float(np.abs(mu_new - mu).sum()) / scale
            mu = mu_new
            if residual <= tol:
                break
    return state.result(mu, gamma, g, iterations, residual, tol)


def adjoint_solve(
    mdp: TorchMDP,
    policy: torch.Tensor,
    g: torch.Tensor,
    gamma: float,
    *,
    tol: float = 1e-10,
    max_iter: int = 100_000,
    lam_init: torch.Tensor | None = None,
    method: str = "auto",
    cache: dict[str, Any] | None = None,
) -> AdjointResult:
    """Solve the adjoint system ``(I − γM)ᵀ λ = g``, ``M = P Π`` (3.6)–(3.7), matrix-free.

    Args:
        mdp: the MDP's torch arrays (N states, A actions).
        policy: (N, A) the current policy Π_θ (3.5).
        g: (N, A) right-hand side, from :func:`likelihood_residual`.
        gamma: discount in [0, 1).
        tol: iterative stopping rule ``‖Δλ‖₁ <= tol ‖g‖₁``.
        max_iter: cap on iterative sweeps.
        lam_init: (N, A) warm start for the iterative method.
        method: ``"auto"``, ``"iterative"``, ``"state"`` or ``"direct"`` (module doc).
        cache: a dict shared with :func:`irl.solvers.soft_bellman`; the direct
            solve leaves its LU there for the next step's Newton iterations.

    Returns:
        An :class:`AdjointResult` (torch tensors on ``g``'s device).

    Raises:
        ValueError: on an unknown method or mismatched shapes.
    """
    shape = (mdp.num_states, mdp.num_actions)
    if tuple(policy.shape) != shape or tuple(g.shape) != shape:
        raise ValueError(
            f"policy {tuple(policy.shape)} and g {tuple(g.shape)} must both have shape {shape}"
        )
    if method == "auto":
        if mdp.device.type != "cpu":
            method = "iterative"
        else:
            method = "direct" if lu_fits(mdp, gamma, cache) else "state"
    if method == "direct":
        return _direct(mdp, policy, g, gamma, tol, lam_init, cache)
    if method == "iterative":
        return _iterative(mdp, policy, g, gamma, tol, max_iter, lam_init)
    if method == "state":
        return _state_iterative(mdp, policy, g, gamma, tol, max_iter, lam_init)
    raise ValueError(
        f"unknown adjoint method {method!r}; use 'auto', 'iterative', 'state' or 'direct'"
    )


def unrolled_log_likelihood(
    mdp: TorchMDP,
    reward: torch.Tensor,
    counts: torch.Tensor,
    gamma: float,
    *,
    terminal: torch.Tensor | None = None,
    tol: float = 1e-10,
    max_iter: int = 100_000,
) -> tuple[torch.Tensor, int]:
    """L_D (3.7) through soft value iteration (3.4) unrolled in autograd — the reference.

    Runs ``Q ← R + γ P V(Q)`` from ``Q = R`` until ``max |ΔQ| <= tol`` while
    keeping every iterate in the autograd graph, so ``L.backward()`` gives the
    gradient by brute force (memory grows with the iteration count). The tests
    check :func:`adjoint_solve` against it; the benchmark uses it as baseline (a).

    Args:
        mdp: the MDP's torch arrays.
        reward: (N, A) reward, typically requiring grad.
        counts: (N, A) demonstration counts.
        gamma: discount.
        terminal: (N,) terminal rewards on absorbing states (default 0).
        tol: stopping tolerance of the value iteration.
        max_iter: iteration cap.

    Returns:
        ``(L_D, iterations)``: a differentiable scalar and the iterations unrolled.
    """
    n, a = mdp.num_states, mdp.num_actions
    if terminal is None:
        terminal = torch.zeros(n, dtype=reward.dtype, device=reward.device)
    q = reward
    iterations = 0
    with loop_threads(mdp.transitions):  # the engine's thread setting, for fair comparisons
        for iterations in range(1, max_iter + 1):  # noqa: B007
            v = torch.where(mdp.absorbing, terminal, torch.logsumexp(q, dim=1))
            q_new = reward + gamma * (mdp.transitions @ v).view(n, a)
            done = float((q_new - q).detach().abs().max()) <= tol
            q = q_new
            if done:
                break
    v = torch.where(mdp.absorbing, terminal, torch.logsumexp(q, dim=1))
    return log_likelihood(counts, q, v, mdp.absorbing), iterations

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
of them. A stage's value rises as the task progresses (the states of a later
stage lie closer to success), whatever the fitted per-stage levels are: a reward
whose live levels are nearly equal (TODIRL's default under its prior,
:class:`irl.models.StageLevelReward`) still has values ordered by progress.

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
learner is told about. Only numpy, scipy and the engine's public methods are used
here (no Gymnasium): ``irl.RewardWrapper(..., potential=Ψ)`` adds it to either
of its forms, ``irl.reward_wrapper.export_reward(..., potential=Ψ)`` stores it
with the reward.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numpy.typing import ArrayLike

from irl.chain import policy_chain
from irl.solvers import soft_value_iteration

PotentialWeights = Literal["demonstrations", "policy"]
SOURCES = ("absorbing", "demonstrations", "policy", "states", "unseen")
"""Where a DFA state's potential came from (module docstring), in the order tried."""

__all__ = ["SOURCES", "StagePotential", "stage_potential"]


@dataclass(frozen=True, eq=False)
class StagePotential:
    """Ψ_q, one shaping potential per DFA state (module docstring).

    Attributes:
        values: ``(|Q|,)`` float64, read-only; 0 on absorbing DFA states.
        sources: for each q, which rule gave ``values[q]`` (one of :data:`SOURCES`).
        absorbing: ``(|Q|,)`` bool, read-only: the accepting states and traps.
        gamma: the discount the values were computed under (the engine's).

    Compared by identity (its fields are arrays).

    Raises:
        ValueError: shapes differ, a value is not finite, an absorbing state's value
            is not 0, or a source is unknown.
    """

    values: np.ndarray
    sources: tuple[str, ...]
    absorbing: np.ndarray
    gamma: float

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

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready dict (:meth:`from_json` reads it back)."""
        return {
            "values": self.values.tolist(),
            "sources": list(self.sources),
            "absorbing": self.absorbing.tolist(),
            "gamma": self.gamma,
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
            needed, or products with different DFAs.
        RuntimeError / LayoutError: the engine is not fitted or cannot read a product.
    """
    if weights not in ("demonstrations", "policy"):
        raise ValueError(f"weights must be 'demonstrations' or 'policy', got {weights!r}")
    pairs = _pairs(training, demos)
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
    return StagePotential(values=values, sources=tuple(sources), absorbing=absorbing, gamma=gamma)


def _pairs(training: Any, demos: Any) -> list[tuple[Any, Any]]:
    if not isinstance(training, (list, tuple)):
        return [(training, demos)]
    if demos is not None:
        raise ValueError("stage_potential got (product, demonstrations) pairs and demos too")
    pairs = [tuple(p) for p in training]
    if not pairs or any(len(p) != 2 for p in pairs):
        raise ValueError("stage_potential needs a product or a list of (product, demos) pairs")
    return pairs  # type: ignore[return-value]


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

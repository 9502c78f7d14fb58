"""Environment adapters: finite MDPs read from Gymnasium environments.

These functions sit beside :class:`automata.mdp.FiniteMDP` rather than inside it:
the dataclass knows nothing of Gymnasium, and Gymnasium is imported by no one
here (an environment is passed in; ``pip install "todirl[gym]"`` provides it).

* :func:`from_gymnasium` reads a toy-text environment's transition table ``P``
  (FrozenLake, CliffWalking, Taxi).

An ended episode becomes an absorbing state — a self-loop under every action —
which is what the product with a task expects (docs/semantics.md, "Products
absorb"; docs/CONTRACTS.md).
"""

from __future__ import annotations

import numbers
from collections.abc import Callable, Mapping, Sequence
from typing import Any, Literal

import numpy as np
import scipy.sparse as sp

from automata.errors import MDPError
from automata.mdp import FiniteMDP, LabelLike

ToyTextP = Mapping[int, Mapping[int, Sequence[tuple[float, int, float, bool]]]]
"""A toy-text table: ``P[s][a]`` lists ``(probability, next_state, reward, terminated)``."""

_ENTRY = "(probability, next_state, reward, terminated)"


def _is_int(value: Any) -> bool:
    """True for Python and numpy integers, but not for ``bool`` (``True`` is not state 1)."""
    return isinstance(value, numbers.Integral) and not isinstance(value, bool | np.bool_)


def _is_real(value: Any) -> bool:
    """True for real numbers other than ``bool`` (rejects complex and strings)."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool | np.bool_)


def _read_entry(entry: Any, s: int, a: int, num_states: int) -> tuple[float, int, bool]:
    """Checks one entry of ``P[s][a]``; returns ``(probability, next_state, terminated)``."""
    where = f"P[{s}][{a}]"
    if not isinstance(entry, tuple | list) or len(entry) != 4:
        raise MDPError(f"{where} entries must be {_ENTRY} 4-tuples, got {entry!r}")
    p, nxt, _reward, done = entry
    if not _is_real(p):
        raise MDPError(f"{where} has probability {p!r}; expected a real number")
    if not _is_int(nxt):
        raise MDPError(
            f"{where} names next state {nxt!r}; expected an integer in [0, {num_states})"
        )
    if not 0 <= nxt < num_states:
        raise MDPError(f"{where} names next state {nxt}, not in [0, {num_states})")
    if not isinstance(done, bool | np.bool_):
        raise MDPError(f"{where} has terminated={done!r}; expected True or False")
    return float(p), int(nxt), bool(done)


def _table_of(env_or_P: Any) -> tuple[Mapping[Any, Any], Any]:
    """The ``P`` table and the unwrapped env (None when ``P`` was passed itself)."""
    if isinstance(env_or_P, Mapping):
        return env_or_P, None
    if isinstance(env_or_P, Sequence):
        raise MDPError(
            f"P must be a dict {{state: {{action: [{_ENTRY}, ...]}}}}, "
            f"got a {type(env_or_P).__name__}"
        )
    unwrapped = getattr(env_or_P, "unwrapped", env_or_P)
    found = getattr(unwrapped, "P", None)
    if not isinstance(found, Mapping):
        raise MDPError(
            f"{type(env_or_P).__name__} has no toy-text transition dictionary "
            "env.unwrapped.P; pass P itself or a toy-text env (FrozenLake, Taxi, ...)"
        )
    return found, unwrapped


def from_gymnasium(
    env_or_P: Any,
    *,
    labels: Sequence[LabelLike] | Callable[[int], LabelLike] | None = None,
    initial: Any = None,
    gamma: float = 0.99,
    terminal: Literal["absorb", "keep"] = "absorb",
    features: Any = None,
    **kwargs: Any,
) -> FiniteMDP:
    """Builds an MDP from a Gymnasium toy-text environment or its ``P`` dictionary.

    ``P[s][a]`` is a list of ``(probability, next_state, reward, terminated)``
    (FrozenLake, CliffWalking, Taxi). The same next state may be listed
    more than once (FrozenLake's slippery corners): the probabilities are
    summed. Rewards are dropped — a task supplies the objective.

    Terminal states: every state ``s'`` that some entry enters with
    ``terminated=True`` ends the episode in Gymnasium, but ``P[s']`` may
    still list ordinary moves (CliffWalking's goal, Taxi's delivered
    states). With ``terminal="absorb"`` (the default) those states become
    self-loops under every action, which is what an ended episode means;
    ``terminal="keep"`` uses ``P`` exactly as given.

    Args:
        env_or_P: a Gymnasium env (``env.unwrapped.P`` is read, and
            ``initial_state_distrib`` when ``initial`` is None), or the
            ``P`` dictionary itself: ``{state: {action: [entry, ...]}}`` with
            the states ``0..S-1`` and, in every state, the actions ``0..A-1``.
        labels: S labels, or a function ``s -> label``; default: every label empty.
        initial: the initial distribution; required when a bare ``P`` is passed.
        gamma: the discount factor.
        terminal: ``"absorb"`` or ``"keep"`` (see above).
        features: optional ``(S, d)`` features.
        **kwargs: ``feature_shape``, ``state_names``, ``action_names``.

    Returns:
        The validated :class:`FiniteMDP`.

    Raises:
        MDPError: if ``P`` is malformed — not a dict of dicts (a list for
            ``P[s]``), missing states or actions, entries that are not
            4-tuples, a probability that is not a real number (complex, a
            string), a next state that is not an integer in range (``1.7``,
            ``True``), ``terminated`` not a bool (``"False"``) — naming the
            state and action; if ``initial`` is missing, or any check of
            :class:`FiniteMDP` fails.

    Example:
        >>> P = {0: {0: [(1.0, 1, 0.0, True)]}, 1: {0: [(1.0, 0, 0.0, False)]}}
        >>> from_gymnasium(P, initial=[1, 0]).to_dense()[:, 0]  # state 1 absorbs
        array([[0., 1.],
               [0., 1.]])
    """
    if terminal not in ("absorb", "keep"):
        raise MDPError(f"terminal must be 'absorb' or 'keep', got {terminal!r}")
    P, unwrapped = _table_of(env_or_P)
    S = len(P)
    if S == 0 or set(P) != set(range(S)):
        raise MDPError(f"P must have the states 0..{S - 1} as keys")
    expected = f"a dict {{action: [{_ENTRY}, ...]}}"
    if not isinstance(P[0], Mapping):
        raise MDPError(f"P[0] must be {expected}, got a {type(P[0]).__name__}")
    A = len(P[0])
    rows: list[int] = []
    cols: list[int] = []
    probs: list[float] = []
    terminal_states: set[int] = set()
    for s in range(S):
        row = P[s]
        if not isinstance(row, Mapping):
            raise MDPError(f"P[{s}] must be {expected}, got a {type(row).__name__}")
        if len(row) != A or set(row) != set(range(A)):
            raise MDPError(f"P[{s}] must have the actions 0..{A - 1} as keys, like P[0]")
        for a in range(A):
            entries = row[a]
            if not isinstance(entries, Sequence) or isinstance(entries, str):
                raise MDPError(f"P[{s}][{a}] must be a list of {_ENTRY}, got {entries!r}")
            for entry in entries:
                p, nxt, done = _read_entry(entry, s, a, S)
                rows.append(s * A + a)
                cols.append(nxt)
                probs.append(p)
                if done:
                    terminal_states.add(nxt)
    rows_a = np.asarray(rows, dtype=np.int64)
    cols_a = np.asarray(cols, dtype=np.int64)
    probs_a = np.asarray(probs, dtype=np.float64)
    if terminal == "absorb" and terminal_states:
        term = np.fromiter(sorted(terminal_states), dtype=np.int64)
        keep = ~np.isin(rows_a // A, term)
        loop_rows = (term[:, None] * A + np.arange(A)).ravel()
        rows_a = np.concatenate([rows_a[keep], loop_rows])
        cols_a = np.concatenate([cols_a[keep], np.repeat(term, A)])
        probs_a = np.concatenate([probs_a[keep], np.ones(loop_rows.size)])
    matrix = sp.coo_matrix((probs_a, (rows_a, cols_a)), shape=(S * A, S)).tocsr()

    if initial is None:
        initial = getattr(unwrapped, "initial_state_distrib", None)
        if initial is None:
            raise MDPError("initial is required when the env has no initial_state_distrib")
    if labels is None:
        label_list: list[LabelLike] = [None] * S
    elif callable(labels):
        label_list = [labels(s) for s in range(S)]
    else:
        label_list = list(labels)
    return FiniteMDP(S, A, matrix, initial, tuple(label_list), gamma, features, **kwargs)


__all__ = ["ToyTextP", "from_gymnasium"]

"""Finite MDPs with sparse transitions, labels and observation features.

A :class:`FiniteMDP` is the "environment" half of the product with a task
(:func:`automata.product`). It stores the transition kernel as one sparse CSR
matrix of shape ``(S*A, S)`` — row ``s*A + a`` is the distribution
``P(. | s, a)`` — and never as a dense ``S x A x S`` array, so a million-state
grid fits in memory.

Every constructor ends in the dataclass itself, which validates once and then
freezes: arrays are copied, made read-only, and the object cannot be mutated.
Mistakes raise :class:`automata.errors.MDPError` naming what is wrong — the
``(s, a)`` of a bad row and its sum, both sides of a shape mismatch.

Labels are sets of *event names* (``frozenset[str]``), one per state. Whether a
name is known is decided by the task when the product is built
(``task.letter``); see :func:`automata.product` for the policy on unknown names.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp

from automata.errors import MDPError

Label = frozenset[str]
"""The label of one MDP state: the event names that hold there."""

LabelLike = str | Iterable[str] | None
"""What users may pass for one label: an iterable of names, one name, or ``None`` (no name)."""

PROB_TOL = 1e-6
"""Absolute tolerance on row sums and on the sum of the initial distribution."""

_MAX_LISTED = 5  # how many bad rows an error message lists before "and k more"


def normalize_label(label: LabelLike, *, state: int | None = None) -> Label:
    """Turns a user label into a ``frozenset`` of names.

    Args:
        label: an iterable of names, a single name (``"goal"``), or ``None``
            (the empty label).
        state: the state the label belongs to, named in errors.

    Returns:
        The label as a frozenset of strings.

    Raises:
        MDPError: if the label is not a string, ``None``, or an iterable of strings.
    """
    where = f" of state {state}" if state is not None else ""
    if label is None:
        return frozenset()
    if isinstance(label, str):
        return frozenset((label,))
    try:
        names = frozenset(label)
    except TypeError:
        raise MDPError(
            f"label{where} must be a set of names, one name or None, got {label!r}"
        ) from None
    bad = [n for n in names if not isinstance(n, str)]
    if bad:
        raise MDPError(f"label{where} contains {bad[0]!r}, which is not a string name")
    return names


def _normalize_labels(labels: Any) -> tuple[Label, ...]:
    """One frozenset per state; the length is checked by :class:`FiniteMDP`."""
    if isinstance(labels, str):
        raise MDPError("labels must give one label per state, got a string")
    return tuple(normalize_label(lab, state=s) for s, lab in enumerate(labels))


def _readonly(array: np.ndarray) -> np.ndarray:
    array.flags.writeable = False
    return array


def _freeze_csr(matrix: sp.csr_matrix) -> sp.csr_matrix:
    for part in (matrix.data, matrix.indices, matrix.indptr):
        part.flags.writeable = False
    return matrix


def _as_csr(transitions: Any) -> sp.csr_matrix:
    """Copies any sparse matrix or 2-D array into a canonical float64 CSR matrix."""
    if sp.issparse(transitions):
        matrix = sp.csr_matrix(transitions, dtype=np.float64, copy=True)
    else:
        array = np.asarray(transitions, dtype=np.float64)
        if array.ndim != 2:
            raise MDPError(
                f"transitions must be a sparse or 2-D array of shape (S*A, S), "
                f"got {array.ndim} dimensions with shape {array.shape}"
            )
        matrix = sp.csr_matrix(array)
    matrix.sum_duplicates()  # also sorts the indices
    return matrix


def _check_transitions(matrix: sp.csr_matrix, num_states: int, num_actions: int) -> None:
    expected = (num_states * num_actions, num_states)
    if matrix.shape != expected:
        raise MDPError(
            f"transitions have shape {matrix.shape}, expected (S*A, S) = {expected} "
            f"for S={num_states} states and A={num_actions} actions"
        )
    data = matrix.data
    rows = np.repeat(np.arange(matrix.shape[0]), np.diff(matrix.indptr))

    def where(k: int) -> str:
        s, a = divmod(int(rows[k]), num_actions)
        return f"(s={s}, a={a}) -> s'={int(matrix.indices[k])}"

    bad = np.flatnonzero(~np.isfinite(data))
    if bad.size:
        raise MDPError(f"transition probability P{where(bad[0])} is {data[bad[0]]} (not finite)")
    bad = np.flatnonzero(data < 0)
    if bad.size:
        raise MDPError(f"transition probability P{where(bad[0])} is {data[bad[0]]} (negative)")
    sums = np.asarray(matrix.sum(axis=1)).ravel()
    bad = np.flatnonzero(np.abs(sums - 1.0) > PROB_TOL)
    if bad.size:
        listed = []
        for r in bad[:_MAX_LISTED]:
            s, a = divmod(int(r), num_actions)
            listed.append(f"(s={s}, a={a}) sums to {sums[r]:.9g}")
        more = f" and {bad.size - _MAX_LISTED} more rows" if bad.size > _MAX_LISTED else ""
        raise MDPError(
            "transition rows must sum to 1 (within "
            f"{PROB_TOL:g}): row " + "; row ".join(listed) + more
        )


def _check_initial(initial: Any, num_states: int) -> np.ndarray:
    rho = np.array(initial, dtype=np.float64)
    if rho.shape != (num_states,):
        raise MDPError(
            f"initial distribution has shape {rho.shape}, expected ({num_states},) "
            f"for S={num_states} states"
        )
    bad = np.flatnonzero(~np.isfinite(rho) | (rho < 0))
    if bad.size:
        raise MDPError(
            f"initial distribution must be non-negative and finite: rho[{bad[0]}] = {rho[bad[0]]}"
        )
    total = float(rho.sum())
    if abs(total - 1.0) > PROB_TOL:
        raise MDPError(
            f"initial distribution must sum to 1 (within {PROB_TOL:g}), sums to {total:.9g}"
        )
    return _readonly(rho)


def _check_names(names: Sequence[str] | None, count: int, what: str) -> tuple[str, ...] | None:
    if names is None:
        return None
    out = tuple(names)
    if len(out) != count:
        raise MDPError(f"{what} has {len(out)} names, expected {count}")
    for name in out:
        if not isinstance(name, str):
            raise MDPError(f"{what} must be strings, got {name!r}")
    seen: set[str] = set()
    for name in out:
        if name in seen:
            raise MDPError(f"{what} must be unique, {name!r} appears twice")
        seen.add(name)
    return out


@dataclass(frozen=True, slots=True, eq=False)
class FiniteMDP:
    """A finite MDP ``(S, A, P, rho, gamma)`` with a label and optional features per state.

    Build one with :meth:`from_dense`, :meth:`from_sparse`, :meth:`from_successors`,
    the Gymnasium adapters of :mod:`automata.envs`, or pass a sparse ``(S*A, S)``
    matrix directly.
    Construction validates everything once; afterwards the object is frozen and
    its arrays are read-only.

    Attributes:
        num_states: S, the number of states (``>= 1``).
        num_actions: A, the number of actions (``>= 1``), the same in every state.
        transitions: CSR matrix of shape ``(S*A, S)``; row ``s*A + a`` is
            ``P(. | s, a)`` and sums to 1. Canonical (sorted indices, no duplicates).
        initial: the initial distribution rho, shape ``(S,)``, float64, sums to 1.
        labels: ``labels[s]`` is the frozenset of event names that hold in ``s``.
        gamma: the discount factor, in ``(0, 1]``.
        features: observation features ``obs(s)``, shape ``(S, d)`` float64, or None.
        feature_shape: how one feature row reshapes (e.g. ``(5, 3, 3)`` =
            channels x k x k), product equal to ``d``; None for flat features.
        state_names: optional unique names of the states, length S.
        action_names: optional unique names of the actions, length A.

    Raises:
        MDPError: on any inconsistency — shapes, probabilities that are negative,
            NaN or do not sum to 1 (naming the ``(s, a)`` and the sum), a bad
            initial distribution, labels or names of the wrong length, features
            of the wrong shape.
    """

    num_states: int
    num_actions: int
    transitions: sp.csr_matrix  # indexed as transitions[s * A + a, s']
    initial: np.ndarray  # (S,) rho
    labels: tuple[Label, ...]  # (S,) event names per state
    gamma: float = 0.99
    features: np.ndarray | None = None  # (S, d) obs(s)
    feature_shape: tuple[int, ...] | None = None
    state_names: tuple[str, ...] | None = None
    action_names: tuple[str, ...] | None = None

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        for name in ("num_states", "num_actions"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1:
                raise MDPError(f"{name} must be a positive integer, got {value!r}")
            set_(self, name, int(value))
        S, A = self.num_states, self.num_actions

        matrix = _as_csr(self.transitions)
        _check_transitions(matrix, S, A)
        matrix.eliminate_zeros()
        set_(self, "transitions", _freeze_csr(matrix))
        set_(self, "initial", _check_initial(self.initial, S))

        labels = tuple(self.labels) if not isinstance(self.labels, str) else None
        if labels is None or len(labels) != S:
            got = "a string" if labels is None else f"{len(labels)} labels"
            raise MDPError(f"labels must give one label per state: got {got}, expected {S}")
        set_(self, "labels", tuple(normalize_label(lab, state=s) for s, lab in enumerate(labels)))

        try:
            gamma = float(self.gamma)
        except (TypeError, ValueError):
            raise MDPError(f"gamma must be a number in (0, 1], got {self.gamma!r}") from None
        if not (0.0 < gamma <= 1.0) or math.isnan(gamma):
            raise MDPError(f"gamma must be in (0, 1], got {gamma}")
        set_(self, "gamma", gamma)

        self._freeze_features()
        set_(self, "state_names", _check_names(self.state_names, S, "state_names"))
        set_(self, "action_names", _check_names(self.action_names, A, "action_names"))

    def _freeze_features(self) -> None:
        set_ = object.__setattr__
        if self.features is None:
            if self.feature_shape is not None:
                raise MDPError("feature_shape is given but features is None")
            return
        feats = np.array(self.features, dtype=np.float64)
        if feats.ndim == 1:
            feats = feats[:, None]
        if feats.ndim != 2 or feats.shape[0] != self.num_states:
            raise MDPError(
                f"features have shape {feats.shape}, expected (S, d) with S={self.num_states}"
            )
        if not np.all(np.isfinite(feats)):
            row = int(np.flatnonzero(~np.all(np.isfinite(feats), axis=1))[0])
            raise MDPError(f"features of state {row} are not finite")
        set_(self, "features", _readonly(feats))
        if self.feature_shape is not None:
            shape = tuple(int(n) for n in self.feature_shape)
            if math.prod(shape) != feats.shape[1]:
                raise MDPError(
                    f"feature_shape {shape} has {math.prod(shape)} entries, "
                    f"but features have d={feats.shape[1]} columns"
                )
            set_(self, "feature_shape", shape)

    # ------------------------------------------------------------------ queries

    @property
    def num_features(self) -> int:
        """d, the number of feature columns (0 when there are no features)."""
        return 0 if self.features is None else int(self.features.shape[1])

    def successors(self, s: int, a: int) -> tuple[np.ndarray, np.ndarray]:
        """The support of ``P(. | s, a)``.

        Args:
            s: a state.
            a: an action.

        Returns:
            ``(next_states, probabilities)``, both shape ``(k,)``, next states ascending.
        """
        self._check_state_action(s, a)
        row = s * self.num_actions + a
        lo, hi = self.transitions.indptr[row], self.transitions.indptr[row + 1]
        return self.transitions.indices[lo:hi].astype(np.int64), self.transitions.data[lo:hi]

    def to_dense(self, *, max_entries: int = 10_000_000) -> np.ndarray:
        """The transitions as a dense array ``P[s, a, s']`` of shape ``(S, A, S)``, for small MDPs.

        Raises:
            MDPError: if ``S*A*S`` exceeds ``max_entries``.
        """
        S, A = self.num_states, self.num_actions
        entries = S * A * S
        if entries > max_entries:
            raise MDPError(f"to_dense would need {entries} entries (> max_entries={max_entries})")
        return self.transitions.toarray().reshape(S, A, S)

    def _check_state_action(self, s: int, a: int) -> None:
        if not 0 <= s < self.num_states:
            raise MDPError(f"state {s} out of range [0, {self.num_states})")
        if not 0 <= a < self.num_actions:
            raise MDPError(f"action {a} out of range [0, {self.num_actions})")

    # ------------------------------------------------------------ constructors

    @classmethod
    def from_dense(
        cls,
        transitions: Any,
        initial: Any,
        labels: Sequence[LabelLike],
        gamma: float = 0.99,
        features: Any = None,
        **kwargs: Any,
    ) -> FiniteMDP:
        """Builds an MDP from a dense array ``transitions[s, a, s']`` (small MDPs).

        Args:
            transitions: array-like of shape ``(S, A, S)``.
            initial: the initial distribution, shape ``(S,)``.
            labels: S labels, each a set of names, one name, or None.
            gamma: the discount factor.
            features: optional ``(S, d)`` observation features.
            **kwargs: ``feature_shape``, ``state_names``, ``action_names``.

        Returns:
            The validated MDP (stored sparse).

        Raises:
            MDPError: if the array is not 3-D with ``shape[0] == shape[2]``, or
                any check of :class:`FiniteMDP` fails.

        Example:
            >>> mdp = FiniteMDP.from_dense([[[0, 1], [1, 0]], [[0, 1], [0, 1]]],
            ...                            [1, 0], [None, "goal"])
            >>> mdp.num_states, mdp.num_actions, mdp.labels[1]
            (2, 2, frozenset({'goal'}))
        """
        array = np.asarray(transitions, dtype=np.float64)
        if array.ndim != 3 or array.shape[0] != array.shape[2]:
            raise MDPError(f"dense transitions must have shape (S, A, S), got {array.shape}")
        S, A, _ = array.shape
        if S == 0 or A == 0:
            raise MDPError(f"dense transitions must have S >= 1 and A >= 1, got {array.shape}")
        matrix = sp.csr_matrix(array.reshape(S * A, S))
        return cls(S, A, matrix, initial, _normalize_labels(labels), gamma, features, **kwargs)

    @classmethod
    def from_sparse(
        cls,
        num_states: int,
        num_actions: int,
        state: Any,
        action: Any,
        next_state: Any,
        probability: Any,
        initial: Any,
        labels: Sequence[LabelLike],
        gamma: float = 0.99,
        features: Any = None,
        **kwargs: Any,
    ) -> FiniteMDP:
        """Builds an MDP from COO triples: ``P(next_state[k] | state[k], action[k]) += prob[k]``.

        Repeated ``(s, a, s')`` entries are summed.

        Args:
            num_states: S.
            num_actions: A.
            state, action, next_state: integer arrays of shape ``(K,)``.
            probability: float array of shape ``(K,)``.
            initial: the initial distribution, shape ``(S,)``.
            labels: S labels.
            gamma: the discount factor.
            features: optional ``(S, d)`` observation features.
            **kwargs: ``feature_shape``, ``state_names``, ``action_names``.

        Raises:
            MDPError: on arrays of different lengths, indices out of range, or any
                check of :class:`FiniteMDP`.
        """
        arrays = {
            "state": np.asarray(state),
            "action": np.asarray(action),
            "next_state": np.asarray(next_state),
            "probability": np.asarray(probability, dtype=np.float64),
        }
        lengths = {name: arr.shape for name, arr in arrays.items()}
        if any(arr.ndim != 1 for arr in arrays.values()) or len(set(lengths.values())) != 1:
            raise MDPError(f"COO arrays must be 1-D of one length, got shapes {lengths}")
        bounds = {"state": num_states, "action": num_actions, "next_state": num_states}
        for name, bound in bounds.items():
            arr = arrays[name]
            if arr.size and not np.issubdtype(arr.dtype, np.integer):
                raise MDPError(f"{name} must be integers, got dtype {arr.dtype}")
            bad = np.flatnonzero((arr < 0) | (arr >= bound))
            if bad.size:
                raise MDPError(f"{name}[{bad[0]}] = {arr[bad[0]]} is out of range [0, {bound})")
        rows = arrays["state"].astype(np.int64) * num_actions + arrays["action"]
        matrix = sp.coo_matrix(
            (arrays["probability"], (rows, arrays["next_state"].astype(np.int64))),
            shape=(num_states * num_actions, num_states),
        ).tocsr()
        return cls(
            num_states,
            num_actions,
            matrix,
            initial,
            _normalize_labels(labels),
            gamma,
            features,
            **kwargs,
        )

    @classmethod
    def from_successors(
        cls,
        num_states: int,
        num_actions: int,
        successors: Callable[[int, int], Iterable[tuple[float, int]]],
        initial: Any,
        labels: Sequence[LabelLike],
        gamma: float = 0.99,
        features: Any = None,
        **kwargs: Any,
    ) -> FiniteMDP:
        """Builds an MDP from a function ``successors(s, a) -> [(p, s'), ...]``.

        It is called once per ``(s, a)``; repeated ``s'`` are summed.

        Raises:
            MDPError: if ``successors`` returns something other than pairs
                ``(probability, next_state)``, or any check of :class:`FiniteMDP`.
        """
        states: list[int] = []
        actions: list[int] = []
        nexts: list[int] = []
        probs: list[float] = []
        for s in range(num_states):
            for a in range(num_actions):
                for item in successors(s, a):
                    try:
                        p, nxt = item
                    except (TypeError, ValueError):
                        raise MDPError(
                            f"successors({s}, {a}) must yield (probability, next_state) pairs, "
                            f"got {item!r}"
                        ) from None
                    if not isinstance(nxt, int | np.integer) or not 0 <= nxt < num_states:
                        raise MDPError(
                            f"successors({s}, {a}) names next state {nxt!r}, "
                            f"not an integer in [0, {num_states})"
                        )
                    states.append(s)
                    actions.append(a)
                    nexts.append(int(nxt))
                    probs.append(float(p))
        empty = np.zeros(0, dtype=np.int64)
        return cls.from_sparse(
            num_states,
            num_actions,
            np.asarray(states, dtype=np.int64) if states else empty,
            np.asarray(actions, dtype=np.int64) if actions else empty,
            np.asarray(nexts, dtype=np.int64) if nexts else empty,
            np.asarray(probs, dtype=np.float64),
            initial,
            labels,
            gamma,
            features,
            **kwargs,
        )


__all__ = ["PROB_TOL", "FiniteMDP", "Label", "LabelLike", "normalize_label"]

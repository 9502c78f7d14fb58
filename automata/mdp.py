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

:meth:`FiniteMDP.save` / :meth:`FiniteMDP.load` keep an MDP in an ``.npz`` file
(:mod:`automata.mdp_io`: plain arrays, no pickle, validated on the way back in).

Labels are sets of *event names* (``frozenset[str]``), one per state. Whether a
name is known is decided by the task when the product is built
(``task.letter``); see :func:`automata.product` for the policy on unknown names.
"""

from __future__ import annotations

import contextlib
import math
import os
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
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

DEFAULT_GAMMA = 0.95
"""The one default discount: of an MDP (and so of its products, whose ``gamma`` every
solver takes unless given one), of the environment adapters, and of the learners
(``irl.TODIRL``); the seed chapter's value. A learner's own ``gamma`` is the one it
solves with."""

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


def _normalize_labels(labels: Any, num_states: int) -> tuple[Label, ...]:
    """One frozenset per state, ``num_states`` of them."""
    if labels is None or isinstance(labels, str):
        got = "None" if labels is None else "a string"
        raise MDPError(f"labels must give one label per state: got {got}, expected {num_states}")
    try:
        labels = tuple(labels)
    except TypeError:
        raise MDPError(
            f"labels must give one label per state: got {type(labels).__name__} {labels!r}"
        ) from None
    if len(labels) != num_states:
        raise MDPError(
            f"labels must give one label per state: got {len(labels)} labels, expected {num_states}"
        )
    out: list[Label] = []
    seen: dict[Any, Label] = {}  # most MDPs repeat a few label objects many times
    for s, label in enumerate(labels):
        try:
            out.append(seen[label])
            continue
        except (KeyError, TypeError):  # new, or unhashable (a list, a set)
            pass
        normal = normalize_label(label, state=s)
        with contextlib.suppress(TypeError):
            seen[label] = normal
        out.append(normal)
    return tuple(out)


def _is_int(value: Any) -> bool:
    """An int or numpy integer, not a bool (``True`` is no state number)."""
    return isinstance(value, int | np.integer) and not isinstance(value, bool | np.bool_)


def _is_real(value: Any) -> bool:
    """A real number (int, float or numpy's), not a bool, string or complex."""
    return _is_int(value) or isinstance(value, float | np.floating)


def check_gamma(gamma: Any) -> float:
    """The discount as a float, checked: a real number in ``[0, 1)``.

    One rule for every holder of a γ — an MDP (the default of its products' solvers),
    the soft value iteration and the adjoint solve, the learners, the ground truth.
    γ < 1 because the soft Bellman equations (3.4) and their adjoint (3.6) have a
    unique solution only then: a soft policy gives every action positive probability,
    so at γ = 1 a product whose chain can stay among live states forever has no
    finite values. L_φ (3.9) is undiscounted and does not use γ (docs/semantics.md,
    Semantics 6), so nothing needs γ = 1; γ = 0 is a myopic learner.

    Raises:
        MDPError: (a ``ValueError``) ``gamma`` is not a real number, or outside ``[0, 1)``.
    """
    if not _is_real(gamma):
        raise MDPError(f"gamma must be a number in [0, 1), got {gamma!r}")
    if not 0.0 <= float(gamma) < 1.0:
        raise MDPError(
            f"gamma must be in [0, 1), got {gamma}: the soft Bellman equations need γ < 1"
            " (L_φ is undiscounted and needs no γ = 1)"
        )
    return float(gamma)


def _count(name: str, value: Any) -> int:
    """A positive integer (a number of states or actions); not a bool, float or string."""
    if not _is_int(value) or value < 1:
        raise MDPError(f"{name} must be a positive integer, got {value!r}")
    return int(value)


def _numbers(value: Any, what: str) -> np.ndarray:
    """``value`` as a float64 array, refusing what numpy would silently convert or lose.

    Raises:
        MDPError: for ragged nesting, strings, objects or None entries, and complex
            numbers with a nonzero imaginary part (naming the first such entry).
    """
    try:
        array = np.asarray(value)
    except (TypeError, ValueError) as err:  # ragged nesting, for one
        raise MDPError(f"{what} is not a rectangular array of numbers ({err})") from None
    if array.dtype.kind == "c":
        bad = np.flatnonzero(array.imag.ravel() != 0)
        if bad.size:
            at = np.unravel_index(bad[0], array.shape)
            raise MDPError(f"{what} must be real: entry {tuple(int(k) for k in at)} is {array[at]}")
        array = array.real
    if array.dtype.kind not in "biuf":
        raise MDPError(f"{what} must hold numbers, got dtype {array.dtype}")
    return np.array(array, dtype=np.float64)


def _indices(value: Any, what: str) -> np.ndarray:
    """A 1-D int64 array of indices (an empty sequence of any dtype is accepted)."""
    try:
        array = np.asarray(value)
    except (TypeError, ValueError) as err:
        raise MDPError(f"{what} is not a 1-D array of integers ({err})") from None
    if array.ndim != 1:
        raise MDPError(f"{what} must be 1-D, got shape {array.shape}")
    if array.size and array.dtype.kind not in "iu":
        raise MDPError(f"{what} must be integers, got dtype {array.dtype}")
    return array.astype(np.int64)


def _readonly(array: np.ndarray) -> np.ndarray:
    array.flags.writeable = False
    return array


def _freeze_csr(matrix: sp.csr_matrix) -> sp.csr_matrix:
    for part in (matrix.data, matrix.indices, matrix.indptr):
        part.flags.writeable = False
    return matrix


def _check_entries(
    data: np.ndarray, locate: Callable[[int], tuple[int, int]], num_actions: int
) -> None:
    """Every entry finite and non-negative, checked one by one *before* duplicates are
    summed (a -1 beside a 2 for the same (s, a, s') sums to a valid-looking 1).
    ``locate(k)`` gives the (row, column) of entry k, for the message."""

    def where(k: int) -> str:
        row, col = locate(k)
        s, a = divmod(int(row), num_actions)
        return f"(s={s}, a={a}) -> s'={int(col)}"

    bad = np.flatnonzero(~np.isfinite(data))
    if bad.size:
        raise MDPError(f"transition probability P{where(bad[0])} is {data[bad[0]]} (not finite)")
    bad = np.flatnonzero(data < 0)
    if bad.size:
        raise MDPError(f"transition probability P{where(bad[0])} is {data[bad[0]]} (negative)")


def _as_csr(transitions: Any, num_states: int, num_actions: int) -> sp.csr_matrix:
    """Checks a sparse matrix or 2-D array of shape ``(S*A, S)`` entry by entry and copies
    it into a canonical float64 CSR matrix (duplicates summed, indices sorted)."""
    expected = (num_states * num_actions, num_states)
    if not sp.issparse(transitions):
        array = _numbers(transitions, "transitions")
        if array.ndim != 2:
            raise MDPError(
                f"transitions must be a sparse or 2-D array of shape (S*A, S), "
                f"got {array.ndim} dimensions with shape {array.shape}"
            )
        transitions = sp.csr_matrix(array) if array.shape == expected else array
    if tuple(transitions.shape) != expected:
        raise MDPError(
            f"transitions have shape {tuple(transitions.shape)}, expected (S*A, S) = "
            f"{expected} for S={num_states} states and A={num_actions} actions"
        )
    if transitions.format == "csr":  # its data holds every stored entry, duplicates too
        indptr, indices = transitions.indptr, transitions.indices
        data = _numbers(transitions.data, "transition probabilities")

        def locate(k: int) -> tuple[int, int]:
            return int(np.searchsorted(indptr, k, side="right")) - 1, int(indices[k])

        _check_entries(data, locate, num_actions)
        matrix = sp.csr_matrix((data, indices.copy(), indptr.copy()), shape=expected)
    else:
        coo = transitions.tocoo()
        data = _numbers(coo.data, "transition probabilities")
        _check_entries(data, lambda k: (int(coo.row[k]), int(coo.col[k])), num_actions)
        matrix = sp.csr_matrix((data, (coo.row, coo.col)), shape=expected)
    matrix.sum_duplicates()  # also sorts the indices
    return matrix


def _check_row_sums(matrix: sp.csr_matrix, num_actions: int) -> None:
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
    rho = _numbers(initial, "initial distribution")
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


def _check_names(names: Any, count: int, what: str) -> tuple[str, ...] | None:
    if names is None:
        return None
    if isinstance(names, str):
        raise MDPError(f"{what} must be a sequence of {count} names, got the string {names!r}")
    try:
        out = tuple(names)
    except TypeError:
        raise MDPError(f"{what} must be a sequence of {count} names, got {names!r}") from None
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


def _check_feature_shape(shape: Any, d: int) -> tuple[int, ...]:
    """A tuple of positive integers whose product is ``d``."""
    if isinstance(shape, str) or not isinstance(shape, tuple | list):
        raise MDPError(f"feature_shape must be a tuple of positive integers, got {shape!r}")
    for n in shape:
        if not _is_int(n) or n < 1:
            raise MDPError(f"feature_shape must be a tuple of positive integers, got {shape!r}")
    out = tuple(int(n) for n in shape)
    if math.prod(out) != d:
        raise MDPError(
            f"feature_shape {out} has {math.prod(out)} entries, but features have d={d} columns"
        )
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
        gamma: the discount factor, in ``[0, 1)`` (:func:`check_gamma` says why).
        features: observation features ``obs(s)``, shape ``(S, d)`` float64, or None.
        feature_shape: how one feature row reshapes (e.g. ``(5, 3, 3)`` =
            channels x k x k), product equal to ``d``; None for flat features.
        state_names: optional unique names of the states, length S.
        action_names: optional unique names of the actions, length A.

    Raises:
        MDPError: on any inconsistency — counts that are not positive integers,
            arrays that are ragged or hold strings, objects or complex numbers
            (a zero imaginary part is accepted), shapes, probabilities that are
            negative (entry by entry, before duplicates are summed), NaN or do not
            sum to 1 (naming the ``(s, a)`` and the sum), a bad initial
            distribution, labels or names of the wrong length (a string is not a
            sequence of names), features of the wrong shape, a ``feature_shape``
            that is not a tuple of positive integers. The O(S) checks (initial
            distribution, labels) come before anything of size S*A is built.
    """

    num_states: int
    num_actions: int
    transitions: sp.csr_matrix  # indexed as transitions[s * A + a, s']
    initial: np.ndarray  # (S,) rho
    labels: tuple[Label, ...]  # (S,) event names per state
    gamma: float = DEFAULT_GAMMA
    features: np.ndarray | None = None  # (S, d) obs(s)
    feature_shape: tuple[int, ...] | None = None
    state_names: tuple[str, ...] | None = None
    action_names: tuple[str, ...] | None = None

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        S = _count("num_states", self.num_states)
        A = _count("num_actions", self.num_actions)
        set_(self, "num_states", S)
        set_(self, "num_actions", A)
        # the O(S) checks first, so that a wrong S is named before anything of size S*A
        set_(self, "initial", _check_initial(self.initial, S))
        set_(self, "labels", _normalize_labels(self.labels, S))
        set_(self, "gamma", check_gamma(self.gamma))

        matrix = _as_csr(self.transitions, S, A)
        _check_row_sums(matrix, A)
        matrix.eliminate_zeros()
        set_(self, "transitions", _freeze_csr(matrix))

        self._freeze_features()
        set_(self, "state_names", _check_names(self.state_names, S, "state_names"))
        set_(self, "action_names", _check_names(self.action_names, A, "action_names"))

    def _freeze_features(self) -> None:
        set_ = object.__setattr__
        if self.features is None:
            if self.feature_shape is not None:
                raise MDPError("feature_shape is given but features is None")
            return
        feats = _numbers(self.features, "features")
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
            set_(self, "feature_shape", _check_feature_shape(self.feature_shape, feats.shape[1]))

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

    # ------------------------------------------------------------------ files

    def save(self, path: str | os.PathLike[str], *, overwrite: bool = False) -> Path:
        """Writes the MDP to an ``.npz`` file, atomically (:mod:`automata.mdp_io`).

        Every field is stored as plain numeric arrays (no pickle); the file is
        written beside ``path`` and moved into place, and an existing file is
        never replaced silently (as ``Demonstrations.save``).

        Args:
            path: the file to write (exactly there; no suffix is added).
            overwrite: allow replacing an existing file.

        Returns:
            The path written.

        Raises:
            FileExistsError: if ``path`` exists and ``overwrite`` is False.
        """
        from automata.mdp_io import save_mdp

        return save_mdp(self, path, overwrite=overwrite)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> FiniteMDP:
        """Reads an MDP written by :meth:`save`, validating the file.

        Raises:
            FileNotFoundError: if there is no such file.
            MDPError: naming the file and what is wrong: not an npz, damaged or
                truncated, a missing or unknown array, an array of the wrong type
                or shape (named, with what was expected), an inconsistent CSR
                structure, or any check of :class:`FiniteMDP`.
        """
        from automata.mdp_io import load_mdp

        return load_mdp(path)

    # ------------------------------------------------------------ constructors

    @classmethod
    def from_dense(
        cls,
        transitions: Any,
        initial: Any,
        labels: Sequence[LabelLike],
        gamma: float = DEFAULT_GAMMA,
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
        array = _numbers(transitions, "dense transitions")
        if array.ndim != 3 or array.shape[0] != array.shape[2]:
            raise MDPError(f"dense transitions must have shape (S, A, S), got {array.shape}")
        S, A, _ = array.shape
        if S == 0 or A == 0:
            raise MDPError(f"dense transitions must have S >= 1 and A >= 1, got {array.shape}")
        names = _normalize_labels(labels, S)
        return cls(S, A, array.reshape(S * A, S), initial, names, gamma, features, **kwargs)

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
        gamma: float = DEFAULT_GAMMA,
        features: Any = None,
        **kwargs: Any,
    ) -> FiniteMDP:
        """Builds an MDP from COO triples: ``P(next_state[k] | state[k], action[k]) += prob[k]``.

        Repeated ``(s, a, s')`` entries are summed.

        Args:
            num_states: S.
            num_actions: A.
            state: integer array of shape ``(K,)``, the entries' states.
            action: integer array of shape ``(K,)``, their actions.
            next_state: integer array of shape ``(K,)``, their successors.
            probability: float array of shape ``(K,)``.
            initial: the initial distribution, shape ``(S,)``.
            labels: S labels.
            gamma: the discount factor.
            features: optional ``(S, d)`` observation features.
            **kwargs: ``feature_shape``, ``state_names``, ``action_names``.

        Raises:
            MDPError: on arrays of different lengths, indices that are not integers
                or out of range, an entry that is negative or not finite (checked
                before duplicates are summed), fewer than ``S*A`` entries (checked
                before anything of that size is allocated), or any check of
                :class:`FiniteMDP`.
        """
        S = _count("num_states", num_states)
        A = _count("num_actions", num_actions)
        rho = _check_initial(initial, S)  # before anything of size S*A is allocated
        names = _normalize_labels(labels, S)
        arrays = {
            "state": _indices(state, "state"),
            "action": _indices(action, "action"),
            "next_state": _indices(next_state, "next_state"),
        }
        prob = _numbers(probability, "probability")
        lengths = {name: arr.shape for name, arr in arrays.items()} | {"probability": prob.shape}
        if prob.ndim != 1 or len(set(lengths.values())) != 1:
            raise MDPError(f"COO arrays must be 1-D of one length, got shapes {lengths}")
        bounds = {"state": S, "action": A, "next_state": S}
        for name, bound in bounds.items():
            arr = arrays[name]
            bad = np.flatnonzero((arr < 0) | (arr >= bound))
            if bad.size:
                raise MDPError(f"{name}[{bad[0]}] = {arr[bad[0]]} is out of range [0, {bound})")
        rows = arrays["state"] * A + arrays["action"]
        _check_entries(prob, lambda k: (int(rows[k]), int(arrays["next_state"][k])), A)
        if prob.size < S * A:  # every row sums to 1, so it holds an entry
            raise MDPError(
                f"S*A = {S}*{A} rows need at least one entry each, "
                f"but {prob.size} entries are given"
            )
        matrix = sp.csr_matrix((prob, (rows, arrays["next_state"])), shape=(S * A, S))
        return cls(S, A, matrix, rho, names, gamma, features, **kwargs)

    @classmethod
    def from_successors(
        cls,
        num_states: int,
        num_actions: int,
        successors: Callable[[int, int], Iterable[tuple[float, int]]],
        initial: Any,
        labels: Sequence[LabelLike],
        gamma: float = DEFAULT_GAMMA,
        features: Any = None,
        **kwargs: Any,
    ) -> FiniteMDP:
        """Builds an MDP from a function ``successors(s, a) -> [(p, s'), ...]``.

        It is called once per ``(s, a)``; repeated ``s'`` are summed.

        Raises:
            MDPError: if ``successors`` is not callable or returns something other
                than an iterable of pairs ``(probability, next_state)`` with a real
                probability and an integer state in range (``True`` is no state), or
                any check of :class:`FiniteMDP`.
        """
        S = _count("num_states", num_states)
        A = _count("num_actions", num_actions)
        if not callable(successors):
            raise MDPError(f"successors must be a function (s, a) -> pairs, got {successors!r}")
        rho = _check_initial(initial, S)  # before S*A calls
        names = _normalize_labels(labels, S)
        states: list[int] = []
        actions: list[int] = []
        nexts: list[int] = []
        probs: list[float] = []
        for s in range(S):
            for a in range(A):
                for p, nxt in _pairs(successors(s, a), s, a, S):
                    states.append(s)
                    actions.append(a)
                    nexts.append(nxt)
                    probs.append(p)
        return cls.from_sparse(
            S,
            A,
            np.asarray(states, dtype=np.int64),
            np.asarray(actions, dtype=np.int64),
            np.asarray(nexts, dtype=np.int64),
            np.asarray(probs, dtype=np.float64),
            rho,
            names,
            gamma,
            features,
            **kwargs,
        )


def _pairs(result: Any, s: int, a: int, num_states: int) -> Iterable[tuple[float, int]]:
    """The ``(probability, next_state)`` pairs ``successors(s, a)`` returned, checked:
    an iterable of pairs, real probabilities, next states ints in range (not bools)."""
    where = f"successors({s}, {a})"
    try:
        items = iter(result)
    except TypeError:
        raise MDPError(
            f"{where} returned {result!r}, expected an iterable of (probability, next_state) pairs"
        ) from None
    for item in items:
        try:
            p, nxt = item
        except (TypeError, ValueError):
            raise MDPError(
                f"{where} must yield (probability, next_state) pairs, got {item!r}"
            ) from None
        if not _is_int(nxt) or not 0 <= nxt < num_states:
            raise MDPError(f"{where} names next state {nxt!r}, not an integer in [0, {num_states})")
        if not _is_real(p):
            raise MDPError(f"{where} gives probability {p!r} to next state {nxt}: not a number")
        yield float(p), int(nxt)


__all__ = [
    "DEFAULT_GAMMA",
    "PROB_TOL",
    "FiniteMDP",
    "Label",
    "LabelLike",
    "check_gamma",
    "normalize_label",
]

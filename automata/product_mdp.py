"""The product of a finite MDP with a task DFA, built on its reachable part.

Product states are pairs ``x = (s, q)``. Following docs/semantics.md, Semantics 1 and 5:

* the DFA reads the label of every *visited* state, the initial one included,
  so the initial product states are ``(s0, delta(q0, L(s0)))`` for ``s0`` in the
  support of rho, with probability ``rho(s0)``;
* from ``(s, q)``, action ``a`` leads to ``(s', delta(q, L(s')))`` with
  probability ``P(s' | s, a)``;
* a state whose ``q`` is accepting is *success*, one whose ``q`` is a trap
  (cannot reach acceptance) is *failure*; both are absorbing: every action is a
  self-loop with probability 1.

Only the part reachable from rho's support is built, breadth-first and
vectorised with numpy over MDP states: the DFA is stepped once per *distinct*
MDP label and DFA state (a table ``next_q[q, label_id]``), never per state.

A task is read only through ``task.dfa`` and ``task.letter`` (duck typing); a
bare ``DFA`` works too, with ``DFA.letter`` as the labeling map.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import partial
from typing import Any, Literal

import numpy as np
import scipy.sparse as sp
import scipy.sparse.csgraph as csgraph

from automata.errors import LabelError, MDPError
from automata.mdp import FiniteMDP, Label

UnknownLabels = Literal["error", "warn", "ignore"]

GRAPH_EDGE_BUDGET = 300_000_000
"""Largest pair graph (edges) searched in one C call; larger products go level by level."""

MAX_PAIRS = 1_500_000_000
"""Largest ``S * |Q|`` the builder indexes (a dense int32/int64 map of that size)."""


def _readonly(array: np.ndarray) -> np.ndarray:
    array.flags.writeable = False
    return array


def _ranges(starts: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """Concatenates ``arange(starts[i], starts[i] + lengths[i])`` over i, vectorised."""
    total = int(lengths.sum())
    if total == 0:
        return np.zeros(0, dtype=np.int64)
    offsets = np.cumsum(lengths) - lengths  # where each range begins in the output
    return np.repeat(starts.astype(np.int64) - offsets, lengths) + np.arange(total, dtype=np.int64)


def _dfa_of(task: Any) -> Any:
    """The DFA of a task, or the object itself when it is a bare DFA."""
    dfa = getattr(task, "dfa", None)
    if dfa is not None:
        return dfa
    if hasattr(task, "edges") and hasattr(task, "step"):
        return task
    raise TypeError(
        f"product needs a task (with .dfa and .letter) or a DFA, got {type(task).__name__}"
    )


@dataclass(frozen=True, slots=True, eq=False)
class ProductMDP:
    """The product ``M x A`` of an MDP and a task DFA over its reachable pairs ``(s, q)``.

    Build it with :func:`product`. Indices ``x`` run over ``0..N-1`` sorted by
    ``(q, s)``: the states of one DFA state are contiguous, in MDP state order.

    Attributes:
        mdp: the MDP.
        dfa: the task's DFA.
        num_states: N, the number of reachable product states.
        num_actions: A, the MDP's number of actions.
        states: ``states[x] = (s, q)``, shape ``(N, 2)`` int64.
        transitions: CSR ``(N*A, N)``; row ``x*A + a`` is ``P(. | x, a)``;
            rows of absorbing states are self-loops.
        initial: rho pushed through ``q = delta(q0, L(s))``, shape ``(N,)``.
        success: ``(N,)`` bool, q accepting (absorbing).
        failure: ``(N,)`` bool, q a trap (absorbing).
        absorbing: ``(N,)`` bool, ``success | failure``.
        gamma: the MDP's discount factor.
    """

    mdp: FiniteMDP
    dfa: Any
    num_states: int
    num_actions: int
    states: np.ndarray  # (N, 2): states[x] = (s, q)
    transitions: sp.csr_matrix  # indexed as transitions[x * A + a, x']
    initial: np.ndarray  # (N,)
    success: np.ndarray  # (N,) bool
    failure: np.ndarray  # (N,) bool
    absorbing: np.ndarray  # (N,) bool
    gamma: float
    _sorted_keys: np.ndarray = field(repr=False)  # keys s*Q + q, ascending
    _sorted_index: np.ndarray = field(repr=False)  # product index of each sorted key
    _lift_target: ProductMDP | None = field(default=None, repr=False)
    _cache: dict[str, np.ndarray] = field(default_factory=dict, repr=False)

    # --------------------------------------------------------------- indices

    @property
    def num_dfa_states(self) -> int:
        """|Q|, the number of DFA states (including unreachable ones)."""
        return int(self.dfa.num_states)

    @property
    def features(self) -> np.ndarray:
        """``mdp.features[states[:, 0]]``, shape ``(N, d)``; ``d = 0`` without features.

        Computed on first use and cached (read-only).
        """
        feats = self._cache.get("features")
        if feats is None:
            if self.mdp.features is None:
                feats = np.zeros((self.num_states, 0))
            else:
                feats = self.mdp.features[self.states[:, 0]]
            feats = _readonly(feats)
            self._cache["features"] = feats
        return feats

    @property
    def success_indices(self) -> np.ndarray:
        """The product indices of the success states, ascending (int64)."""
        return np.flatnonzero(self.success)

    @property
    def failure_indices(self) -> np.ndarray:
        """The product indices of the failure states, ascending (int64)."""
        return np.flatnonzero(self.failure)

    def state_of(self, x: int) -> tuple[int, int]:
        """The pair ``(s, q)`` of product state ``x``.

        Raises:
            IndexError: if ``x`` is not in ``[0, N)``.
        """
        if not 0 <= x < self.num_states:
            raise IndexError(f"product state {x} out of range [0, {self.num_states})")
        s, q = self.states[x]
        return int(s), int(q)

    def index_of(self, s: int, q: int) -> int | None:
        """The index of ``(s, q)``, or None when that pair is not reachable."""
        found = self.indices_of(np.asarray([s]), np.asarray([q]))[0]
        return None if found < 0 else int(found)

    def indices_of(self, s: np.ndarray, q: np.ndarray) -> np.ndarray:
        """Vectorised :meth:`index_of`: product indices of pairs, ``-1`` where unreachable.

        Args:
            s: MDP states, integer array of any shape.
            q: DFA states, the same shape.

        Returns:
            int64 array of that shape.
        """
        s = np.asarray(s, dtype=np.int64)
        q = np.asarray(q, dtype=np.int64)
        Q = self.num_dfa_states
        valid = (s >= 0) & (s < self.mdp.num_states) & (q >= 0) & (q < Q)
        keys = np.where(valid, s * Q + q, -1)
        pos = np.searchsorted(self._sorted_keys, keys)
        pos = np.minimum(pos, self._sorted_keys.size - 1)
        hit = valid & (self._sorted_keys[pos] == keys)
        return np.where(hit, self._sorted_index[pos], -1)

    def dfa_onehot(self) -> np.ndarray:
        """One-hot DFA state per product state, shape ``(N, |Q|)`` float64 (read-only, cached)."""
        onehot = self._cache.get("dfa_onehot")
        if onehot is None:
            onehot = np.zeros((self.num_states, self.num_dfa_states))
            onehot[np.arange(self.num_states), self.states[:, 1]] = 1.0
            onehot = _readonly(onehot)
            self._cache["dfa_onehot"] = onehot
        return onehot

    # ------------------------------------------------------------ memoryless

    def memoryless(self) -> ProductMDP:
        """The MDP alone as a product with a trivial 1-state DFA (the memoryless baseline).

        It covers *all* S states, ``x = s`` (so ``states[x] = (x, 0)``), with the
        MDP's own transitions and initial distribution and no absorbing states.
        Its :meth:`lift_policy` maps a policy over S back onto this product.
        """
        from automata.dfa import DFA
        from automata.guards import TRUE

        mdp = self.mdp
        S = mdp.num_states
        trivial = DFA(atoms=(), exclusive=False, edges=(((TRUE, 0),),), accepting=frozenset())
        none = _readonly(np.zeros(S, dtype=bool))
        keys = _readonly(np.arange(S, dtype=np.int64))
        return ProductMDP(
            mdp=mdp,
            dfa=trivial,
            num_states=S,
            num_actions=mdp.num_actions,
            states=_readonly(np.stack([np.arange(S), np.zeros(S, dtype=np.int64)], axis=1)),
            transitions=mdp.transitions,
            initial=mdp.initial,
            success=none,
            failure=none,
            absorbing=none,
            gamma=mdp.gamma,
            _sorted_keys=keys,
            _sorted_index=keys,
            _lift_target=self._lift_target or self,
        )

    def lift_policy(self, policy_s: np.ndarray) -> np.ndarray:
        """Lifts a memoryless policy over MDP states to the task product.

        On a :meth:`memoryless` view the target is the task product it came
        from; on a task product it is the product itself. Either way
        ``lifted[x] = policy_s[s]`` where ``states[x] = (s, q)``: the policy
        ignores q.

        Args:
            policy_s: ``(S, A)`` action probabilities per MDP state.

        Returns:
            ``(N, A)`` policy of the target product.

        Raises:
            MDPError: if ``policy_s`` is not shaped ``(S, A)``.
        """
        target = self._lift_target or self
        policy_s = np.asarray(policy_s, dtype=np.float64)
        expected = (target.mdp.num_states, target.num_actions)
        if policy_s.shape != expected:
            raise MDPError(
                f"memoryless policy has shape {policy_s.shape}, expected (S, A) = {expected}"
            )
        return policy_s[target.states[:, 0]]


# ------------------------------------------------------------------ builder


def _label_table(labels: Sequence[Label]) -> tuple[np.ndarray, list[Label]]:
    """Maps each state's label to the id of its distinct label: ``(label_id (S,), distinct)``."""
    ids: dict[Label, int] = {}
    label_id = np.fromiter(
        (ids.setdefault(lab, len(ids)) for lab in labels), dtype=np.int64, count=len(labels)
    )
    return label_id, list(ids)


def _letters(
    task: Any,
    distinct: list[Label],
    label_id: np.ndarray,
    unknown_labels: UnknownLabels,
) -> list[Any]:
    """The DFA letter of each distinct MDP label, by ``task.letter``."""
    letter_fn = getattr(task, "letter", None)
    if letter_fn is None:
        raise TypeError(f"{type(task).__name__} has no .letter (the labeling map)")
    ignored: set[str] = set()
    out = [
        letter_of(
            letter_fn,
            label,
            unknown_labels,
            partial(_first_state_with, label_id, k),
            ignored,
        )
        for k, label in enumerate(distinct)
    ]
    if ignored and unknown_labels == "warn":
        warnings.warn(
            f"MDP labels name events the task does not know, ignored: {sorted(ignored)}",
            stacklevel=3,
        )
    return out


def _first_state_with(label_id: np.ndarray, k: int) -> str:
    """Where the ``k``-th distinct label first occurs, for an error message."""
    return f"MDP state {int(np.flatnonzero(label_id == k)[0])}"


def letter_of(
    letter_fn: Callable[[Label], Any],
    label: Label,
    unknown_labels: UnknownLabels,
    where: Callable[[], str],
    ignored: set[str],
) -> Any:
    """The DFA letter of one label set under the ``unknown_labels`` policy of :func:`product`.

    Args:
        letter_fn: the task's labeling map (``task.letter``).
        label: the names one state emits.
        unknown_labels: ``"error"``, ``"warn"`` or ``"ignore"`` (see :func:`product`).
        where: names the state for the error message (called only on an error).
        ignored: collects the names dropped under ``"warn"`` / ``"ignore"``.

    Raises:
        LabelError: naming the state, for a label the task rejects under ``"error"``, or
            one that is wrong as a whole (two atoms of an exclusive task) under any policy.
    """
    try:
        return letter_fn(label)
    except LabelError as err:
        if unknown_labels == "error":
            raise LabelError(
                f"{where()} has label {sorted(label)}: {err.message}; "
                "pass unknown_labels='warn' or 'ignore' to drop names the task does not know"
            ) from err
    known = set()
    for name in label:
        try:
            letter_fn(frozenset((name,)))
            known.add(name)
        except LabelError:
            ignored.add(name)
    return letter_fn(frozenset(known))  # still raises for e.g. two exclusive atoms


def _reachable_by_levels(
    adj: sp.csr_matrix,
    keys0: np.ndarray,
    next_q: np.ndarray,
    label_id: np.ndarray,
    stop_q: np.ndarray,
    limit: int,
) -> np.ndarray:
    """Reachable pair keys ``s*Q + q``, level by level (each level sorted), numpy per level.

    Memory: one byte per pair ``(s, q)`` plus the reachable part; one numpy pass
    per BFS level (slow when there are very many levels, e.g. long corridors).
    """
    Q = next_q.shape[0]
    seen = np.zeros(adj.shape[0] * Q, dtype=bool)
    seen[keys0] = True
    levels = [keys0]
    count = keys0.size
    frontier = keys0
    while frontier.size:
        s, q = np.divmod(frontier, Q)
        go = ~stop_q[q]
        s, q = s[go], q[go]
        lengths = adj.indptr[s + 1] - adj.indptr[s]
        s2 = adj.indices[_ranges(adj.indptr[s], lengths)].astype(np.int64)
        keys = s2 * Q + next_q[np.repeat(q, lengths), label_id[s2]]
        keys = np.unique(keys[~seen[keys]])
        count += keys.size
        if count > limit:
            raise MDPError(f"the product has more than max_states={limit} states")
        seen[keys] = True
        levels.append(keys)
        frontier = keys
    return np.concatenate(levels)


def _reachable_by_graph(
    adj: sp.csr_matrix,
    keys0: np.ndarray,
    next_q: np.ndarray,
    label_id: np.ndarray,
    stop_q: np.ndarray,
) -> np.ndarray:
    """Reachable pair keys ``s*Q + q`` by one breadth-first search in C over all pairs.

    Builds the pair graph for every non-stopping q (``Q_live * nnz(adj)`` edges)
    plus a virtual source pointing at the initial pairs, then runs
    :func:`scipy.sparse.csgraph.breadth_first_order`. Fast when that graph fits.
    """
    S, Q = adj.shape[0], next_q.shape[0]
    source = S * Q
    src_s = np.repeat(np.arange(S, dtype=np.int64), np.diff(adj.indptr))
    dst_s = adj.indices.astype(np.int64)
    dst_label = label_id[dst_s]
    rows = [np.full(keys0.size, source, dtype=np.int64)]
    cols = [keys0]
    for q in np.flatnonzero(~stop_q):
        rows.append(src_s * Q + q)
        cols.append(dst_s * Q + next_q[q, dst_label])
    del src_s, dst_s, dst_label
    row = np.concatenate(rows)
    col = np.concatenate(cols)
    del rows, cols
    dtype = np.int32 if source < np.iinfo(np.int32).max else np.int64
    graph = sp.csr_matrix(
        (np.ones(row.size, dtype=np.int8), (row.astype(dtype), col.astype(dtype))),
        shape=(source + 1, source + 1),
    )
    del row, col
    order = csgraph.breadth_first_order(graph, source, directed=True, return_predecessors=False)
    return order[1:].astype(np.int64)


def _product_transitions(
    T: sp.csr_matrix,
    states: np.ndarray,
    absorbing: np.ndarray,
    index: np.ndarray,
    next_q: np.ndarray,
    label_id: np.ndarray,
) -> sp.csr_matrix:
    """The product's CSR ``(N*A, N)``: MDP rows copied per DFA state, absorbing self-loops.

    Needs ``states`` sorted by ``(q, s)``, so that the rows of one DFA state are
    contiguous. For a fixed q the product column of an MDP entry ``s -> s'``
    depends on ``s'`` alone (``index[s', delta(q, L(s'))]``): each DFA state's
    rows are one C row gather of ``T`` plus one column remap, and the blocks are
    concatenated in order.
    """
    S = T.shape[1]
    A = T.shape[0] // S
    Q = next_q.shape[0]
    N = states.shape[0]
    ps, pq = states[:, 0], states[:, 1]
    bounds = np.searchsorted(pq, np.arange(Q + 1))  # states of q: bounds[q]:bounds[q+1]
    data, indices, indptr = [], [], [np.zeros(1, dtype=np.int64)]
    nnz = 0
    for q in range(Q):
        lo, hi = int(bounds[q]), int(bounds[q + 1])
        if lo == hi:
            continue
        if absorbing[lo]:  # the whole q is success or failure: self-loops
            xs = np.arange(lo, hi, dtype=np.int64)
            data.append(np.ones(xs.size * A))
            indices.append(np.repeat(xs, A))
            indptr.append(nnz + np.arange(1, xs.size * A + 1, dtype=np.int64))
        else:
            rows = T[(ps[lo:hi, None] * A + np.arange(A)).ravel()]  # MDP columns s'
            col_map = index[np.arange(S, dtype=np.int64) * Q + next_q[q, label_id]]  # s' -> x'
            data.append(rows.data)
            indices.append(col_map[rows.indices])
            indptr.append(nnz + rows.indptr[1:].astype(np.int64))
        nnz = int(indptr[-1][-1])
    idx_dtype = np.int32 if max(nnz, N) < np.iinfo(np.int32).max else np.int64
    out = sp.csr_matrix(
        (
            np.concatenate(data),
            np.concatenate(indices).astype(idx_dtype),
            np.concatenate(indptr).astype(idx_dtype),
        ),
        shape=(N * A, N),
    )
    out.sort_indices()
    return out


def product(
    mdp: FiniteMDP,
    task: Any,
    *,
    max_states: int | None = None,
    unknown_labels: UnknownLabels = "error",
) -> ProductMDP:
    """Builds the product of ``mdp`` with ``task`` on the pairs reachable from rho's support.

    Args:
        mdp: the MDP.
        task: a compiled task (``.dfa`` and ``.letter``) or a bare DFA.
        max_states: stop with an error when the product grows beyond this many
            states (None: no limit besides memory).
        unknown_labels: what to do when ``task.letter`` rejects an MDP label
            (:class:`~automata.errors.LabelError`, e.g. a name that is no atom):
            ``"error"`` (default) raises naming the first MDP state with that
            label; ``"warn"`` and ``"ignore"`` drop the names the task rejects
            one by one (with one warning listing them, or silently). A label
            that is wrong as a whole (two atoms of an exclusive task) raises
            under every setting.

    Returns:
        The :class:`ProductMDP`.

    Raises:
        LabelError: for a label the task rejects (see ``unknown_labels``).
        MDPError: when the product exceeds ``max_states``, or ``S * |Q|`` is too
            large to index; a ``max_states`` that is not a positive integer or None.

    Example:
        A two-state chain whose second state is the goal, with ``F goal``:

        >>> from automata.dfa import DFA
        >>> from automata.guards import Guard
        >>> g = Guard.atom("goal")
        >>> dfa = DFA(atoms=("goal",), exclusive=False,
        ...           edges=(((~g, 0), (g, 1)), ((g | ~g, 1),)), accepting=frozenset({1}))
        >>> mdp = FiniteMDP.from_dense([[[0, 1]], [[0, 1]]], [1, 0], [None, "goal"])
        >>> prod = product(mdp, dfa)
        >>> prod.num_states, prod.state_of(0), prod.state_of(1), prod.success.tolist()
        (2, (0, 0), (1, 1), [False, True])
    """
    if unknown_labels not in ("error", "warn", "ignore"):
        raise ValueError(
            f"unknown_labels must be 'error', 'warn' or 'ignore', got {unknown_labels!r}"
        )
    dfa = _dfa_of(task)
    S, A, Q = mdp.num_states, mdp.num_actions, int(dfa.num_states)
    num_pairs = S * Q
    if num_pairs > MAX_PAIRS:
        raise MDPError(f"S*|Q| = {S}*{Q} pairs is more than this builder indexes ({MAX_PAIRS})")
    if max_states is None:
        limit = int(np.iinfo(np.int64).max)
    elif isinstance(max_states, bool | np.bool_) or not isinstance(max_states, int | np.integer):
        raise MDPError(f"max_states must be a positive integer or None, got {max_states!r}")
    elif max_states < 1:
        raise MDPError(f"max_states must be a positive integer or None, got {max_states}")
    else:
        limit = int(max_states)

    label_id, distinct = _label_table(mdp.labels)
    letters = _letters(task, distinct, label_id, unknown_labels)
    # next_q[q, k] = delta(q, letter of the k-th distinct label)
    next_q = np.array(
        [[dfa.step(q, letter) for letter in letters] for q in range(Q)], dtype=np.int64
    ).reshape(Q, len(letters))
    accepting = np.zeros(Q, dtype=bool)
    accepting[list(dfa.accepting)] = True
    trap = np.zeros(Q, dtype=bool)
    trap[list(dfa.traps)] = True
    stop_q = accepting | trap

    T = mdp.transitions
    # adj: row s lists the union over actions of the successors of s
    row_of_entry = np.repeat(np.arange(S * A, dtype=np.int64) // A, np.diff(T.indptr))
    adj = sp.csr_matrix((np.ones(T.nnz, dtype=np.int8), (row_of_entry, T.indices)), shape=(S, S))
    del row_of_entry
    adj.sum_duplicates()

    s0 = np.flatnonzero(mdp.initial > 0)
    keys0 = s0 * Q + next_q[dfa.initial, label_id[s0]]  # distinct, ascending by s0
    if int((~stop_q).sum()) * adj.nnz <= GRAPH_EDGE_BUDGET:
        all_keys = _reachable_by_graph(adj, keys0, next_q, label_id, stop_q)
    else:
        all_keys = _reachable_by_levels(adj, keys0, next_q, label_id, stop_q, limit)
    del adj
    count = all_keys.size
    # number the product states by (q, s): the rows of one DFA state are contiguous
    all_keys = np.sort((all_keys % Q) * S + all_keys // Q)
    all_keys = (all_keys % S) * Q + all_keys // S
    if count > limit:
        raise MDPError(f"the product has more than max_states={max_states} states")
    index_dtype = np.int32 if num_pairs < np.iinfo(np.int32).max else np.int64
    index = np.full(num_pairs, -1, dtype=index_dtype)  # index[s*Q + q] = product index or -1
    index[all_keys] = np.arange(count)
    N = count
    ps, pq = np.divmod(all_keys, Q)
    states = np.stack([ps, pq], axis=1)
    absorbing = stop_q[pq]

    transitions = _product_transitions(mdp.transitions, states, absorbing, index, next_q, label_id)
    for part in (transitions.data, transitions.indices, transitions.indptr):
        part.flags.writeable = False

    initial = np.zeros(N)
    initial[index[keys0]] = mdp.initial[s0]
    order = np.argsort(all_keys, kind="stable")
    return ProductMDP(
        mdp=mdp,
        dfa=dfa,
        num_states=N,
        num_actions=A,
        states=_readonly(states),
        transitions=transitions,
        initial=_readonly(initial),
        success=_readonly(accepting[pq]),
        failure=_readonly(trap[pq]),
        absorbing=_readonly(absorbing),
        gamma=mdp.gamma,
        _sorted_keys=_readonly(all_keys[order]),
        _sorted_index=_readonly(order.astype(np.int64)),
    )


__all__ = ["ProductMDP", "UnknownLabels", "letter_of", "product"]

"""Boolean operations, emptiness, inclusion and equivalence of DFAs — all by one product.

Every binary operation here is the same breadth-first search over the reachable
pairs of states of two DFAs (:func:`synchronous_product`; the MDP × task product is
:func:`automata.product`, another function); intersection, union, difference
and symmetric difference differ only in the acceptance test applied to a pair.
Complement is the difference from the language of all non-empty traces.
Results are minimized with :func:`automata.minimize.minimize`.

Two conventions matter (docs/semantics.md, Semantics 3 and CONTRACTS.md):

* **The empty trace is never accepted.** The product starts in a fresh
  *start* state that is never accepting and has the outgoing edges of the pair
  of initial states; so the complement of a language still excludes the empty
  trace, and a pair of initial states reached again after a non-empty trace is
  judged like any other pair.
* **Different alphabets are aligned.** The result's atoms are the union of
  both atom tuples (the first DFA's order, then the second's new atoms); it is
  exclusive only if both DFAs are. A letter over the union is read by each DFA
  through its own atoms (atoms it does not know are ignored, as LTLf ignores
  propositions a formula does not mention); a letter that breaks an exclusive
  DFA's at-most-one rule is not in its language (that DFA goes to a rejecting
  sink on it).

Example:
    >>> from automata.dfa import DFA
    >>> from automata.guards import Guard
    >>> a = Guard.atom("a")
    >>> # "a at some point" over atoms {a}
    >>> fa = DFA(atoms=("a",), exclusive=False,
    ...          edges=(((~a, 0), (a, 1)), ((a | ~a, 1),)), accepting=frozenset({1}))
    >>> shortest_accepted(complement(fa))
    [frozenset()]
    >>> equivalent(fa, complement(complement(fa))) is None
    True
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from automata.mdp import FiniteMDP
    from automata.product_mdp import UnknownLabels

from automata.dfa import DFA
from automata.guards import TRUE, Guard, exclusive_care
from automata.minimize import minimize

__all__ = [
    "DiffSummary",
    "align",
    "complement",
    "diff",
    "difference",
    "equivalent",
    "equivalent_on",
    "includes",
    "intersection",
    "is_empty",
    "shortest_accepted",
    "symmetric_difference",
    "synchronous_product",
    "union",
    "universal",
]

Letter = frozenset[str]
Trace = list[frozenset[str]]
AcceptTest = Callable[[bool, bool], bool]

_Pair = tuple[int | None, int | None]  # (state of a, state of b); None: the sink
_START: _Pair = (-1, -1)  # the fresh start state of a product (no DFA state is negative)


# --------------------------------------------------------------------------- alphabets


def _care(atoms: tuple[str, ...], exclusive: bool) -> Guard:
    return exclusive_care(atoms) if exclusive else TRUE


def align(a: DFA, b: DFA) -> tuple[tuple[str, ...], bool]:
    """The common alphabet of two DFAs: union of the atoms, exclusive iff both are.

    Args:
        a: first DFA; its atoms come first, in its order.
        b: second DFA; its atoms not in ``a`` follow, in its order.

    Returns:
        ``(atoms, exclusive)`` of the aligned alphabet.
    """
    atoms = tuple(a.atoms) + tuple(x for x in b.atoms if x not in a.atoms)
    return atoms, bool(a.exclusive and b.exclusive)


def _read_edges(dfa: DFA, care: Guard) -> tuple[tuple[tuple[Guard, int | None], ...], ...]:
    """The edges of ``dfa`` as read over a (larger) alphabet whose care set is ``care``.

    A target of ``None`` stands for the rejecting sink a letter outside
    ``dfa.care`` leads to (only possible when ``dfa`` is exclusive and the
    aligned alphabet is not).
    """
    outside = care & ~dfa.care
    rows = []
    for q in range(dfa.num_states):
        row: list[tuple[Guard, int | None]] = []
        for guard, target in dfa.edges[q]:
            g = guard & dfa.care & care if dfa.exclusive else guard & care
            if not g.is_false:
                row.append((g, target))
        if not outside.is_false:
            row.append((outside, None))
        rows.append(tuple(row))
    return tuple(rows)


# --------------------------------------------------------------------------- the product


def synchronous_product(a: DFA, b: DFA, accept: AcceptTest, *, minimal: bool = True) -> DFA:
    """The product of two DFAs: one breadth-first search over reachable pairs.

    States of the result are the pairs ``(p, q)`` reachable from the pair of
    initial states, plus a fresh start state (never accepting, docs/semantics.md
    Semantics 3). An edge from ``(p, q)`` to ``(p', q')`` carries the
    conjunction of the two guards; false conjunctions are dropped, so the
    result is complete and deterministic when ``a`` and ``b`` are. A pair is
    accepting iff ``accept(p in F_a, q in F_b)``.

    Args:
        a: first DFA.
        b: second DFA (alphabets are aligned, see :func:`align`).
        accept: the acceptance test on a pair, e.g. ``operator.and_``.
        minimal: minimize the result (default); ``False`` keeps the raw
            product, states numbered in BFS order, 0 the start state.

    Returns:
        The product DFA over the aligned alphabet.
    """
    atoms, exclusive = align(a, b)
    care = _care(atoms, exclusive)
    edges_a = _read_edges(a, care)
    edges_b = _read_edges(b, care)

    def acc(pair: _Pair) -> bool:
        if pair == _START:
            return False
        p, q = pair
        return accept(p is not None and p in a.accepting, q is not None and q in b.accepting)

    def out(pair: _Pair) -> list[tuple[Guard, _Pair]]:
        # A state of None is the rejecting sink of an exclusive DFA read
        # over a non-exclusive alphabet (see _read_edges): it loops on care.
        p, q = (a.initial, b.initial) if pair == _START else pair
        ra = edges_a[p] if p is not None else ((care, None),)
        rb = edges_b[q] if q is not None else ((care, None),)
        result = []
        for ga, ta in ra:
            for gb, tb in rb:
                g = ga & gb
                if not g.is_false:
                    result.append((g, (ta, tb)))
        return result

    index: dict[_Pair, int] = {_START: 0}
    order: list[_Pair] = [_START]
    rows: list[tuple[tuple[Guard, int], ...]] = []
    queue: deque[_Pair] = deque([_START])
    while queue:
        pair = queue.popleft()
        row_edges = []
        for g, target in out(pair):
            if target not in index:
                index[target] = len(order)
                order.append(target)
                queue.append(target)
            row_edges.append((g, index[target]))
        rows.append(tuple(row_edges))
    raw = DFA(
        atoms=atoms,
        exclusive=exclusive,
        edges=tuple(rows),
        accepting=frozenset(i for i, pair in enumerate(order) if acc(pair)),
        initial=0,
    )
    return minimize(raw) if minimal else raw


def universal(atoms: tuple[str, ...], exclusive: bool = False) -> DFA:
    """The DFA of all non-empty traces over an alphabet (two states).

    Args:
        atoms: the atoms of the alphabet.
        exclusive: whether at most one atom holds per letter.

    Returns:
        A minimal DFA: state 0 initial (rejecting), state 1 accepting sink.
    """
    care = _care(tuple(atoms), exclusive)
    return DFA(
        atoms=tuple(atoms),
        exclusive=exclusive,
        edges=(((care, 1),), ((care, 1),)),
        accepting=frozenset({1}),
        initial=0,
    )


# --------------------------------------------------------------------------- boolean operations


def intersection(a: DFA, b: DFA) -> DFA:
    """L(a) ∩ L(b), minimized, over the aligned alphabet."""
    return synchronous_product(a, b, lambda x, y: x and y)


def union(a: DFA, b: DFA) -> DFA:
    """L(a) ∪ L(b), minimized, over the aligned alphabet."""
    return synchronous_product(a, b, lambda x, y: x or y)


def difference(a: DFA, b: DFA) -> DFA:
    """L(a) \\ L(b), minimized, over the aligned alphabet."""
    return synchronous_product(a, b, lambda x, y: x and not y)


def symmetric_difference(a: DFA, b: DFA) -> DFA:
    """The traces accepted by exactly one of ``a`` and ``b``, minimized."""
    return synchronous_product(a, b, lambda x, y: x != y)


def complement(a: DFA) -> DFA:
    """All non-empty traces over ``a``'s alphabet that ``a`` rejects, minimized.

    The empty trace stays rejected (docs/semantics.md, Semantics 3): the complement is
    taken relative to the non-empty traces, not by flipping the initial state.
    """
    return difference(universal(a.atoms, a.exclusive), a)


# --------------------------------------------------------------------------- searches


def _pick(guard: Guard, dfa: DFA) -> Letter:
    """One letter of ``dfa``'s alphabet on which ``guard`` holds (fewest atoms first)."""
    g = guard & dfa.care
    # Prefer the letter with no atom, then one atom, as a person would write them.
    empty: Letter = frozenset()
    if g.evaluate(empty):
        return empty
    for atom in dfa.atoms:
        letter = frozenset({atom})
        if g.evaluate(letter):
            return letter
    picked = g.pick(dfa.atoms)
    if picked is None:  # pragma: no cover - guards of a valid DFA are non-false within care
        raise ValueError("an edge's guard is false within the alphabet's care set")
    return frozenset(picked)


def shortest_accepted(dfa: DFA) -> Trace | None:
    """A shortest trace the DFA accepts, or ``None`` if its language is empty.

    Breadth-first search from the initial state; the trace has one letter per
    edge followed, each the simplest letter of its guard (no atom, then single
    atoms, then any).

    Args:
        dfa: the automaton.

    Returns:
        A list of letters (non-empty) or ``None``.
    """
    parent: dict[int, tuple[int, Guard]] = {}
    seen = {dfa.initial}
    queue: deque[int] = deque([dfa.initial])
    goal = None
    while queue and goal is None:
        q = queue.popleft()
        for guard, target in dfa.edges[q]:
            if target in seen:
                continue
            seen.add(target)
            parent[target] = (q, guard)
            if target in dfa.accepting:
                goal = target
                break
            queue.append(target)
    if goal is None:
        return None
    trace: Trace = []
    q = goal
    while q in parent:
        prev, guard = parent[q]
        trace.append(_pick(guard, dfa))
        q = prev
    trace.reverse()
    return trace


def is_empty(dfa: DFA) -> bool:
    """Whether the DFA accepts no trace at all."""
    return shortest_accepted(dfa) is None


def equivalent(a: DFA, b: DFA) -> Trace | None:
    """Whether two DFAs accept the same traces.

    Args:
        a: first DFA.
        b: second DFA (alphabets are aligned, see :func:`align`).

    Returns:
        ``None`` if L(a) = L(b), otherwise a *shortest* trace accepted by
        exactly one of them (found by breadth-first search on the raw product,
        so no shorter distinguishing trace exists).
    """
    return shortest_accepted(synchronous_product(a, b, lambda x, y: x != y, minimal=False))


def equivalent_on(
    mdp: FiniteMDP,
    a: Any,
    b: Any,
    *,
    absorbing: bool = True,
    unknown_labels: UnknownLabels = "error",
) -> list[frozenset[str]] | None:
    """Whether two tasks are the same task *for this MDP*: they agree on every trace it makes.

    A trace the MDP can produce is the list of labels of the states of a run
    (docs/semantics.md, Semantics 1): it starts in a state with ``ρ(s) > 0`` and
    follows transitions of positive probability under some action. Two tasks
    that differ only on traces no policy can generate are the same task here,
    even when :func:`equivalent` tells them apart.

    With ``absorbing`` (the default) a trace ends where the product would end it
    (Semantics 5): nothing after the first position one of the tasks accepts is
    compared, so ``F a & G !b`` and ``!b U a`` are the same task. With
    ``absorbing=False`` every trace of the MDP is compared, including what
    follows acceptance.

    It is decided exactly by one breadth-first search over the reachable triples
    ``(s, q_a, q_b)`` of the MDP with both DFAs: a reachable triple where exactly
    one DFA accepts is a witness; a triple where both DFAs are in traps is not
    expanded (no continuation is accepted by either), nor, with ``absorbing``,
    one where either accepts.

    Args:
        mdp: an ``automata.FiniteMDP``.
        a: a task (``.dfa`` and ``.letter``, e.g. a ``spec.Task``) or a bare DFA.
        b: the same for the second task; each reads the MDP's labels through its
            own labeling map.
        absorbing: stop comparing a trace at its first accepted position.
        unknown_labels: ``"error"``, ``"warn"`` or ``"ignore"``, for MDP label names
            a task rejects, as :func:`automata.product`.

    Returns:
        ``None`` if the tasks agree on every such trace, otherwise a shortest
        trace (the MDP labels of the visited states) on which they disagree.

    Raises:
        LabelError: an MDP label a task rejects (see ``unknown_labels``).
        TypeError: ``a`` or ``b`` is neither a task nor a DFA.

    Example:
        >>> from automata.mdp import FiniteMDP
        >>> from automata.guards import Guard
        >>> g, x = Guard.atom("g"), Guard.atom("x")
        >>> # "F g" against "F g & G !x" on a chain s0 -> s1 (g) where x never holds
        >>> fg = DFA.from_table([{g: 1, "else": 0}, {"else": 1}], [1], ["g", "x"])
        >>> safe = intersection(fg, DFA.from_table([{x: 1, "else": 0}, {"else": 1}], [0], ["x"]))
        >>> mdp = FiniteMDP.from_dense([[[0, 1]], [[0, 1]]], [1, 0], [None, "g"])
        >>> equivalent_on(mdp, fg, safe) is None, equivalent(fg, safe) is None
        (True, False)
    """
    import numpy as np

    from automata.product_mdp import _dfa_of, letter_of

    if unknown_labels not in ("error", "warn", "ignore"):
        raise ValueError(
            f"unknown_labels must be 'error', 'warn' or 'ignore', got {unknown_labels!r}"
        )
    dfas = (_dfa_of(a), _dfa_of(b))
    ignored: set[str] = set()
    distinct: dict[frozenset[str], int] = {}
    label_id = [distinct.setdefault(label, len(distinct)) for label in mdp.labels]
    first = {k: label_id.index(k) for k in range(len(distinct))}

    def table(task: Any, dfa: DFA) -> list[list[int]]:
        """next_q[q][k]: the DFA state after q on the k-th distinct MDP label."""
        fn = getattr(task, "letter", dfa.letter)
        letters = [
            letter_of(fn, label, unknown_labels, partial(str, f"MDP state {first[k]}"), ignored)
            for k, label in enumerate(distinct)
        ]
        return [[dfa.step(q, x) for x in letters] for q in range(dfa.num_states)]

    next_a, next_b = table(a, dfas[0]), table(b, dfas[1])
    if ignored and unknown_labels == "warn":
        import warnings

        warnings.warn(
            f"MDP labels name events a task does not know, ignored: {sorted(ignored)}",
            stacklevel=2,
        )
    stop_a = [q in dfas[0].traps for q in range(dfas[0].num_states)]
    stop_b = [q in dfas[1].traps for q in range(dfas[1].num_states)]
    acc_a = [q in dfas[0].accepting for q in range(dfas[0].num_states)]
    acc_b = [q in dfas[1].accepting for q in range(dfas[1].num_states)]
    matrix = mdp.transitions
    A = mdp.num_actions
    successors: list[list[int] | None] = [None] * mdp.num_states  # filled on first visit

    Triple = tuple[int, int, int]
    parent: dict[Triple, Triple | None] = {}
    queue: deque[Triple] = deque()
    for s in np.flatnonzero(mdp.initial > 0).tolist():
        k = label_id[s]
        start = (s, next_a[dfas[0].initial][k], next_b[dfas[1].initial][k])
        if start not in parent:
            parent[start] = None
            queue.append(start)
    witness = None
    while queue:
        triple = queue.popleft()
        s, p, q = triple
        if acc_a[p] != acc_b[q]:
            witness = triple
            break
        if (stop_a[p] and stop_b[q]) or (absorbing and acc_a[p]):
            continue
        nxt_states = successors[s]
        if nxt_states is None:
            lo, hi = matrix.indptr[s * A], matrix.indptr[(s + 1) * A]
            nxt_states = np.unique(matrix.indices[lo:hi][matrix.data[lo:hi] > 0]).tolist()
            successors[s] = nxt_states
        row_a, row_b = next_a[p], next_b[q]
        for t in nxt_states:
            k = label_id[t]
            nxt = (t, row_a[k], row_b[k])
            if nxt not in parent:
                parent[nxt] = triple
                queue.append(nxt)
    if witness is None:
        return None
    trace: list[frozenset[str]] = []
    node: Triple | None = witness
    while node is not None:
        trace.append(mdp.labels[node[0]])
        node = parent[node]
    trace.reverse()
    return trace


def includes(a: DFA, b: DFA) -> bool:
    """Whether ``a`` includes ``b``: L(b) ⊆ L(a).

    Read it as "``a`` allows everything ``b`` allows". Note the direction: a
    weaker task includes a stronger one, e.g. ``includes(incomplete, complete)``
    holds for the seed's tasks.
    """
    return is_empty(difference(b, a))


# --------------------------------------------------------------------------- diff


@dataclass(frozen=True, slots=True)
class DiffSummary:
    """What differs between two DFAs, as the ``todirl diff`` command prints it.

    Attributes:
        states_a: number of states of ``a`` (minimized).
        states_b: number of states of ``b`` (minimized).
        only_a: a shortest trace accepted by ``a`` and rejected by ``b``, or ``None``.
        only_b: a shortest trace accepted by ``b`` and rejected by ``a``, or ``None``.
    """

    states_a: int
    states_b: int
    only_a: Trace | None
    only_b: Trace | None

    @property
    def equivalent(self) -> bool:
        """Whether the two languages are equal."""
        return self.only_a is None and self.only_b is None

    @property
    def relation(self) -> str:
        """``"equal"``, ``"a ⊂ b"``, ``"b ⊂ a"`` or ``"incomparable"``."""
        if self.equivalent:
            return "equal"
        if self.only_a is None:
            return "a ⊂ b"
        if self.only_b is None:
            return "b ⊂ a"
        return "incomparable"


def diff(a: DFA, b: DFA) -> DiffSummary:
    """Compare two DFAs: sizes and one shortest trace each way.

    Args:
        a: first DFA.
        b: second DFA.

    Returns:
        A :class:`DiffSummary`.
    """
    return DiffSummary(
        states_a=minimize(a).num_states,
        states_b=minimize(b).num_states,
        only_a=shortest_accepted(
            synchronous_product(a, b, lambda x, y: x and not y, minimal=False)
        ),
        only_b=shortest_accepted(
            synchronous_product(a, b, lambda x, y: y and not x, minimal=False)
        ),
    )

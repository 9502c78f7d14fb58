"""Boolean operations, emptiness, inclusion and equivalence of DFAs — all by one product.

Every binary operation here is the same breadth-first search over the reachable
pairs of states of two DFAs (:func:`product`); intersection, union, difference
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
    "includes",
    "intersection",
    "is_empty",
    "product",
    "shortest_accepted",
    "symmetric_difference",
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


def product(a: DFA, b: DFA, accept: AcceptTest, *, minimal: bool = True) -> DFA:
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
    return product(a, b, lambda x, y: x and y)


def union(a: DFA, b: DFA) -> DFA:
    """L(a) ∪ L(b), minimized, over the aligned alphabet."""
    return product(a, b, lambda x, y: x or y)


def difference(a: DFA, b: DFA) -> DFA:
    """L(a) \\ L(b), minimized, over the aligned alphabet."""
    return product(a, b, lambda x, y: x and not y)


def symmetric_difference(a: DFA, b: DFA) -> DFA:
    """The traces accepted by exactly one of ``a`` and ``b``, minimized."""
    return product(a, b, lambda x, y: x != y)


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
    return shortest_accepted(product(a, b, lambda x, y: x != y, minimal=False))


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
        only_a=shortest_accepted(product(a, b, lambda x, y: x and not y, minimal=False)),
        only_b=shortest_accepted(product(a, b, lambda x, y: y and not x, minimal=False)),
    )

"""Minimization: the reachable, minimal DFA of a language, states numbered from 0.

Moore's partition refinement. On alphabets small enough to tabulate (an
exclusive alphabet's n + 1 letters, or 2^n letters for n ≤ 12 atoms) each
round is a vectorised ``numpy.unique`` over rows ``(block, block[δ(q, σ)] for
σ)``; on larger alphabets the rounds work on guards instead: a state's
signature is its block and, per successor block, the union of the guards
leading there — hash-consed, so signatures compare by identity.

The result is numbered in breadth-first order from the initial state (which is
0), edges of a state sorted by target, so equal languages give identical DFAs
whatever the input numbering was.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from typing import TYPE_CHECKING

from automata.dfa import DFA
from automata.guards import FALSE, Guard

if TYPE_CHECKING:
    import numpy as np

_MAX_SMALL_LETTERS = 64
_MAX_SMALL_CELLS = 20_000
_MAX_TABLE_CELLS = 50_000_000
_MAX_POWERSET_ATOMS = 12


def reachable_states(dfa: DFA) -> list[int]:
    """The states reachable from the initial one, in breadth-first order."""
    order = [dfa.initial]
    seen = {dfa.initial}
    queue = deque(order)
    while queue:
        q = queue.popleft()
        for _, t in sorted(dfa.edges[q], key=lambda e: e[1]):
            if t not in seen:
                seen.add(t)
                order.append(t)
                queue.append(t)
    return order


def minimize(dfa: DFA) -> DFA:
    """The minimal complete DFA of ``dfa``'s language, reachable part only.

    Accepting states and the description of each block's first state (in
    breadth-first order) are kept. The initial state of the result is 0.
    """
    states = reachable_states(dfa)
    guards = {g for q in states for g, _ in dfa.edges[q]}
    num_letters = (len(dfa.atoms) + 1) if dfa.exclusive else (1 << len(dfa.atoms))
    if num_letters <= _MAX_SMALL_LETTERS and num_letters * len(states) <= _MAX_SMALL_CELLS:
        letters = dfa.letters()
        rows = {g: tuple(g.evaluate(x) for x in letters) for g in guards}
        first = {g: row.index(True) for g, row in rows.items()}
        return _quotient(dfa, states, _refine_small(dfa, states, rows), first.__getitem__)
    tabulate = (dfa.exclusive or len(dfa.atoms) <= _MAX_POWERSET_ATOMS) and (
        num_letters * len(states) <= _MAX_TABLE_CELLS
    )
    if tabulate:  # numpy is imported only on this path: small tasks never load it
        letters_of = _letter_indices(dfa, guards)
        block = _refine_table(dfa, states, letters_of, num_letters)
        first = {g: int(v.min()) for g, v in letters_of.items()}
        return _quotient(dfa, states, block, first.__getitem__)
    block = _refine_symbolic(dfa, states)
    return _quotient(dfa, states, block, lambda g: _first_letter(dfa, g))


def _refine_small(
    dfa: DFA, states: list[int], rows: dict[Guard, tuple[bool, ...]]
) -> dict[int, int]:
    """Moore's refinement in plain Python, for a few thousand table cells."""
    index = {q: i for i, q in enumerate(states)}
    width = len(next(iter(rows.values())))
    table = []
    for q in states:
        row = [0] * width
        for g, t in dfa.edges[q]:
            for letter, holds in enumerate(rows[g]):
                if holds:
                    row[letter] = index[t]
        table.append(row)
    block = [int(q in dfa.accepting) for q in states]
    count = len(set(block))
    while True:
        signatures: dict[tuple[int, ...], int] = {}
        block = [
            signatures.setdefault((block[i], *(block[t] for t in table[i])), len(signatures))
            for i in range(len(states))
        ]
        if len(signatures) == count:
            return {q: block[i] for i, q in enumerate(states)}
        count = len(signatures)


def _letter_indices(dfa: DFA, guards: set[Guard]) -> dict[Guard, np.ndarray]:
    """The letters on which each guard holds, as indices into a fixed order of letters.

    Exclusive alphabets: the order of ``dfa.letters()``. Otherwise letter ``m``
    is the set ``{atoms[i] : bit i of m}``, and a guard's letters are read off
    its BDD paths: a path fixing some atoms holds on every letter that agrees
    with it there, whatever the free atoms are.
    """
    import numpy as np

    if dfa.exclusive:
        letters = dfa.letters()
        return {
            g: np.flatnonzero(np.fromiter((g.evaluate(x) for x in letters), bool, len(letters)))
            for g in guards
        }
    n = len(dfa.atoms)
    spreads: dict[int, np.ndarray] = {}

    def spread(free: int) -> np.ndarray:
        # all sums of subsets of the free bits, e.g. free 0b101 -> [0, 1, 4, 5]
        out = spreads.get(free)
        if out is None:
            bits = [b for b in range(n) if free >> b & 1]
            count = np.arange(1 << len(bits), dtype=np.int64)
            out = np.zeros(1 << len(bits), dtype=np.int64)
            for j, b in enumerate(bits):
                out |= ((count >> j) & 1) << b
            spreads[free] = out
        return out

    full = (1 << n) - 1
    result = {}
    for g in guards:
        parts = [value + spread(full & ~mask) for mask, value in g.cube_bits(dfa.atoms)]
        result[g] = np.concatenate(parts) if len(parts) > 1 else parts[0]
    return result


def _refine_table(
    dfa: DFA, states: list[int], letters_of: dict[Guard, np.ndarray], num_letters: int
) -> dict[int, int]:
    import numpy as np

    index = {q: i for i, q in enumerate(states)}
    table = np.empty((len(states), num_letters), dtype=np.int64)
    for i, q in enumerate(states):
        for g, t in dfa.edges[q]:
            table[i, letters_of[g]] = index[t]
    block = np.fromiter((q in dfa.accepting for q in states), np.int64, len(states))
    count = len(np.unique(block))
    while True:
        signature = np.column_stack([block, block[table]])
        _, new_block = np.unique(signature, axis=0, return_inverse=True)
        new_block = new_block.reshape(-1)
        new_count = int(new_block.max()) + 1
        block = new_block
        if new_count == count:
            break
        count = new_count
    return {q: int(block[i]) for i, q in enumerate(states)}


def _refine_symbolic(dfa: DFA, states: list[int]) -> dict[int, int]:
    block = {q: int(q in dfa.accepting) for q in states}
    count = len(set(block.values()))
    while True:
        signatures: dict[tuple[int, frozenset[tuple[int, Guard]]], int] = {}
        new_block: dict[int, int] = {}
        for q in states:
            merged: dict[int, Guard] = {}
            for g, t in dfa.edges[q]:
                b = block[t]
                merged[b] = merged.get(b, FALSE) | g
            key = (block[q], frozenset(merged.items()))
            new_block[q] = signatures.setdefault(key, len(signatures))
        block = new_block
        if len(signatures) == count:
            return block
        count = len(signatures)


def _first_letter(dfa: DFA, guard: Guard) -> int:
    """The smallest letter, as a bitmask over ``dfa.atoms``, on which ``guard`` holds.

    The same order as the letter indices of the tabulated paths: exclusive
    letters are no atom (0), then ``atoms[i]`` alone (``1 << i``).
    """
    return min(value for _, value in (guard & dfa.care).cube_bits(dfa.atoms))


def _quotient(
    dfa: DFA, states: list[int], block: dict[int, int], first_letter: Callable[[Guard], int]
) -> DFA:
    # Number blocks breadth-first from the initial block, visiting a block's
    # successors in the order of the first letter each edge reads (a letter as
    # a bitmask over dfa.atoms; edges of a state are disjoint, so these
    # differ), so the result does not depend on the input's numbering.
    representative: dict[int, int] = {}
    for q in states:
        representative.setdefault(block[q], q)
    number: dict[int, int] = {block[dfa.initial]: 0}
    order = [block[dfa.initial]]
    queue = deque(order)
    merged_edges: dict[int, dict[int, Guard]] = {}
    while queue:
        b = queue.popleft()
        merged: dict[int, Guard] = {}
        keys: dict[int, int] = {}
        for g, t in dfa.edges[representative[b]]:
            tb = block[t]
            merged[tb] = merged.get(tb, FALSE) | g
            k = first_letter(g)
            keys[tb] = k if tb not in keys else min(keys[tb], k)
        merged_edges[b] = merged
        for tb in sorted(merged, key=keys.__getitem__):
            if tb not in number:
                number[tb] = len(order)
                order.append(tb)
                queue.append(tb)
    # The trap block (all states with an empty residual language are one block)
    # goes last, so the seed's task reads q0, q1, q2, q3 (winning), qf (failure).
    trap = next((b for b in order if representative[b] in dfa.traps), None)
    if trap is not None and order[-1] != trap and trap != order[0]:
        order.remove(trap)
        order.append(trap)
        number = {b: i for i, b in enumerate(order)}
    edges = tuple(
        tuple(sorted(((g, number[tb]) for tb, g in merged_edges[b].items()), key=lambda e: e[1]))
        for b in order
    )
    accepting = frozenset(number[block[q]] for q in states if q in dfa.accepting)
    descriptions = (
        None
        if dfa.descriptions is None
        else tuple(dfa.descriptions[representative[b]] for b in order)
    )
    return DFA._unchecked(dfa.atoms, dfa.exclusive, edges, accepting, 0, descriptions)


__all__ = ["minimize", "reachable_states"]

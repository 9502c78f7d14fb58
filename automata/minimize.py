"""Minimization: the reachable, minimal DFA of a language, states numbered from 0.

Partition refinement, chosen by the alphabet, not by size:

- :func:`refine`, Hopcroft's on the DFA's own edges, for guards over atoms: a
  splitter block ``S`` splits every block by the letters each of its states
  reads into ``S`` (the BDD disjunction of its guards into ``S``, hash-consed,
  so compared as ints), and only the smaller parts of a split are queued, so
  each edge is visited O(log n) times. No letter table is built, whatever the
  number of atoms.
- :func:`refine_letters`, Moore's on the successor table, for exclusive
  alphabets, whose n + 1 letters always tabulate (see there).

These replaced three refinements chosen by size constants (Hopcroft's on a
small table, Moore's on a numpy table for up to 12 atoms, Moore's on guards):
in one run over the automata of ``python -m benchmarks spec`` the pair was
faster on the large families (F-conj, G p1 & F, declare) and on a par elsewhere.

The result is numbered in breadth-first order from the initial state (which is
0), edges of a state sorted by target, so equal languages give identical DFAs
whatever the input numbering was.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Collection, Hashable
from operator import itemgetter
from typing import TYPE_CHECKING

from automata._deep import deep
from automata.dfa import DFA
from automata.guards import Guard, exclusive_letters_of, first_letters_of, node_of, node_or

if TYPE_CHECKING:
    import numpy as np


def reachable_states(dfa: DFA) -> list[int]:
    """The states reachable from the initial one, in breadth-first order."""
    order = [dfa.initial]
    seen = {dfa.initial}
    queue = deque(order)
    while queue:
        q = queue.popleft()
        for t in sorted([t for _, t in dfa.edges[q]]):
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
    return minimize_with_origins(dfa)[0]


def minimize_with_origins(dfa: DFA) -> tuple[DFA, tuple[int, ...]]:
    """:func:`minimize`, and for each state of the result the state of ``dfa`` it
    stands for: the first of its block in breadth-first order (whose description
    it keeps)."""
    states = reachable_states(dfa)
    guards = {g for q in states for g, _ in dfa.edges[q]}
    if dfa.exclusive:
        masks = exclusive_letters_of(guards, dfa.atoms)
        block = refine_letters(dfa, states, masks)
        # a mask's lowest bit is its first letter in the order of DFA.letters()
        first = {g: (m & -m).bit_length() if m else len(dfa.atoms) + 2 for g, m in masks.items()}

        def first_letters(q: int) -> list[int]:
            return [first[g] for g, _ in dfa.edges[q]]

    else:
        labels = {g: node_of(g) for g in guards}
        block = deep(refine, dfa, states, labels, node_or)  # BDD joins recurse once per atom

        first = {}

        def first_letters(q: int) -> list[int]:
            # found for the states whose order of successors matters only (two or more
            # not numbered yet; in F p1 & … & F p10 the initial state), each guard once
            edges = dfa.edges[q]
            new = [g for g, _ in edges if g not in first]
            if new:
                first.update(first_letters_of(new, dfa.atoms))
            return [first[g] for g, _ in edges]

    return _quotient(dfa, states, block, first_letters)


def refine(
    dfa: DFA,
    states: list[int],
    labels: dict[Guard, int],
    join: Callable[[int, int], int],
) -> dict[int, int]:
    """Hopcroft's partition refinement: the block of each state, equal iff equivalent.

    Args:
        dfa: the automaton.
        states: its states to refine (closed under successors).
        labels: per guard, a hashable value that is equal for guards of equal letters
            once joined (a letter mask, a BDD node).
        join: the union of two labels' letters (a disjoint union here: a state's edges
            are disjoint).

    Blocks start as accepting / rejecting, the smaller one queued. A splitter
    ``S`` taken from the queue maps each state with edges into ``S`` to the
    join of their labels (a state without one reads nothing into ``S``); a
    block whose states differ there is split into one part per value, the
    largest part keeps the block's number (and its place in the queue if it
    had one) and the others are queued. That suffices: a block stable under
    ``S`` and under all parts of ``S`` but one is stable under the last part
    too, since the letters into it are those into ``S`` minus those into the
    other parts.
    """
    index = {q: i for i, q in enumerate(states)}
    n = len(states)
    preds: list[list[tuple[int, int]]] = [[] for _ in range(n)]  # (state, label) into j
    for i, q in enumerate(states):
        for g, t in dfa.edges[q]:
            preds[index[t]].append((i, labels[g]))
    accepting = {i for i, q in enumerate(states) if q in dfa.accepting}
    members: list[set[int]] = [part for part in (accepting, set(range(n)) - accepting) if part]
    block = [0] * n
    for b, initial in enumerate(members):
        for i in initial:
            block[i] = b
    # Every state reads all letters into the whole set (the DFA is complete), so the
    # smaller initial block is the only splitter needed to start with.
    waiting = [min(range(len(members)), key=lambda b: len(members[b]))]
    while waiting and len(members) < n:  # n blocks: every state its own, nothing to split
        into: dict[int, int] = {}
        for j in tuple(members[waiting.pop()]):
            for i, label in preds[j]:
                old = into.get(i)
                into[i] = label if old is None else join(old, label)
        touched: dict[int, dict[Hashable, list[int]]] = {}
        for i, label in into.items():
            touched.setdefault(block[i], {}).setdefault(label, []).append(i)
        for b, by_label in touched.items():
            parts: list[Collection[int]] = list(by_label.values())
            whole = members[b]
            rest = len(whole) - sum(map(len, parts))  # states reading nothing into S
            if not rest and len(parts) == 1:
                continue
            largest = max(parts, key=len)
            moved: list[Collection[int]]
            if rest >= len(largest):  # the untouched states keep b: O(touched) work
                moved = parts
                for part in parts:
                    whole.difference_update(part)
            else:  # the largest part keeps b; the rest is no larger than the parts
                moved = [part for part in parts if part is not largest]
                if rest:
                    untouched = set(whole)
                    for part in parts:
                        untouched.difference_update(part)
                    moved.append(untouched)
                members[b] = set(largest)
            for part in moved:
                new = len(members)
                members.append(set(part))
                for i in part:
                    block[i] = new
                waiting.append(new)
    return {q: block[i] for i, q in enumerate(states)}


def refine_letters(dfa: DFA, states: list[int], masks: dict[Guard, int]) -> dict[int, int]:
    """Moore's refinement on the successor table of an exclusive alphabet, in numpy.

    An exclusive alphabet has n + 1 letters, so its table (a row of successors per
    state, ``masks`` giving each guard's letters as bits) is never much larger than
    its edges, and a round of Moore's — states keep a block iff they had one and
    their rows of successor blocks agree — costs a few numpy passes over it: on the
    exclusive families of ``python -m benchmarks spec`` that beats Hopcroft's
    O(m log n) visits in Python (:func:`refine`) even where it takes as many rounds
    as states. Rows are compared through a hash (a fixed random linear form,
    wrapping in 64 bits), the grouping then checked; on a collision the round
    groups the rows themselves.
    """
    import numpy as np

    index = {q: i for i, q in enumerate(states)}
    rows = []
    for q in states:
        row = [0] * (len(dfa.atoms) + 1)
        for g, t in dfa.edges[q]:
            m, j = masks[g], index[t]
            while m:
                low = m & -m
                row[low.bit_length() - 1] = j
                m ^= low
        rows.append(row)
    table = np.array(rows, dtype=np.int64).reshape(len(states), len(dfa.atoms) + 1)
    weights = _row_weights(table.shape[1] + 1)
    block = np.fromiter((q in dfa.accepting for q in states), np.int64, len(states))
    count = len(np.unique(block))
    while True:
        signature = block[table]
        hashed = signature.view(np.uint64) @ weights[1:] + block.view(np.uint64) * weights[0]
        _, first, new_block = np.unique(hashed, return_index=True, return_inverse=True)
        same = first[new_block]
        if not (np.array_equal(block[same], block) and np.array_equal(signature[same], signature)):
            full = np.column_stack([block, signature])
            new_block = np.unique(full, axis=0, return_inverse=True)[1]
        block = new_block.reshape(-1)
        new_count = int(block.max()) + 1
        if new_count == count:
            return dict(zip(states, block.tolist(), strict=True))
        count = new_count


def _row_weights(width: int) -> np.ndarray:
    """The coefficients of the rows' hash: fixed, though the result never depends on them."""
    import numpy as np

    return np.random.default_rng(0).integers(1, 1 << 63, size=width, dtype=np.uint64)


def _quotient(
    dfa: DFA,
    states: list[int],
    block: dict[int, int],
    first_letters: Callable[[int], list[int]],
) -> tuple[DFA, tuple[int, ...]]:
    """The automaton of the blocks, numbered canonically, and each block's first state.

    ``first_letters(q)`` gives the smallest letter of each of ``q``'s edges; it is
    called only for a state with two or more successor blocks not numbered yet.
    Blocks are numbered breadth-first from the initial block, visiting a
    block's successors in the order of the first letter each edge reads
    (edges of a state are disjoint, so these differ), so the result does not
    depend on the input's numbering.
    """
    representative: dict[int, int] = {}
    for q in states:
        representative.setdefault(block[q], q)
    number: dict[int, int] = {block[dfa.initial]: 0}
    order = [block[dfa.initial]]
    queue = deque(order)
    merged_edges: dict[int, dict[int, Guard]] = {}
    discrete = len(representative) == len(states)  # every block one state
    while queue:
        b = queue.popleft()
        q = representative[b]
        out = dfa.edges[q]
        merged = {block[t]: g for g, t in out} if discrete else {}
        if len(merged) != len(out):  # edges into one block: their guards joined
            merged = {}
            for g, t in out:
                tb = block[t]
                old = merged.get(tb)
                merged[tb] = g if old is None else old | g
        merged_edges[b] = merged
        new = [tb for tb in merged if tb not in number]
        if len(new) > 1:  # numbered in the order of the first letter each block reads
            first: dict[int, int] = {}
            for (_, t), k in zip(out, first_letters(q), strict=True):
                tb = block[t]
                first[tb] = min(first.get(tb, k), k)
            new.sort(key=first.__getitem__)
        for tb in new:
            number[tb] = len(order)
            order.append(tb)
            queue.append(tb)
    accepting_blocks = {block[q] for q in states if q in dfa.accepting}
    # The trap block (all states with an empty residual language are one block:
    # the rejecting block that only loops) goes last, so the seed's task reads
    # q0, q1, q2, q3 (winning), qf (failure).
    trap = next(
        (b for b in order if b not in accepting_blocks and merged_edges[b].keys() == {b}), None
    )
    if trap is not None and order[-1] != trap and trap != order[0]:
        order.remove(trap)
        order.append(trap)
        number = {b: i for i, b in enumerate(order)}
    second = itemgetter(1)
    edges = tuple(
        tuple(sorted([(g, number[tb]) for tb, g in merged_edges[b].items()], key=second))
        for b in order
    )
    accepting = frozenset(number[b] for b in accepting_blocks)
    origins = tuple(representative[b] for b in order)
    descriptions = None if dfa.descriptions is None else tuple(dfa.descriptions[q] for q in origins)
    traps = frozenset() if trap is None else frozenset({number[trap]})
    small = DFA._unchecked(dfa.atoms, dfa.exclusive, edges, accepting, 0, descriptions, traps)
    return small, origins


__all__ = ["minimize", "minimize_with_origins", "reachable_states", "refine", "refine_letters"]

"""Minimization: the reachable, minimal DFA of a language, states numbered from 0.

Partition refinement: Hopcroft's on a small table (a few thousand cells), Moore's
elsewhere. On alphabets small enough to tabulate (an
exclusive alphabet's n + 1 letters, or 2^n letters for n ≤ 12 atoms), where
the table is not much larger than the list of edges, each round groups the
rows ``(block, block[δ(q, σ)] for σ)`` in numpy, by a hash of each row that is
then checked; elsewhere the rounds work on guards instead: a state's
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
from automata.guards import Guard, cube_bits_of, first_letters_of

if TYPE_CHECKING:
    import numpy as np

_MAX_SMALL_LETTERS = 64
_MAX_SMALL_CELLS = 20_000
_MAX_TABLE_CELLS = 50_000_000
_MAX_POWERSET_ATOMS = 12
_FILL_CELLS = 1 << 22  # table cells filled per numpy call
# Tabulate only where the table has at most this many cells per edge: a round
# costs a few ns per cell in numpy, a symbolic round about a microsecond per
# edge in Python (measured: F p1 & … & F p10, 18 cells per edge, minimizes 1.4x
# faster tabulated; ordered sequences, 600 cells per edge, 12x faster symbolic).
_CELLS_PER_EDGE = 28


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
    return minimize_with_origins(dfa)[0]


def minimize_with_origins(dfa: DFA) -> tuple[DFA, tuple[int, ...]]:
    """:func:`minimize`, and for each state of the result the state of ``dfa`` it
    stands for: the first of its block in breadth-first order (whose description
    it keeps)."""
    states = reachable_states(dfa)
    guards = {g for q in states for g, _ in dfa.edges[q]}
    num_letters = (len(dfa.atoms) + 1) if dfa.exclusive else (1 << len(dfa.atoms))
    if num_letters <= _MAX_SMALL_LETTERS and num_letters * len(states) <= _MAX_SMALL_CELLS:
        letters = dfa.letters()
        rows = {g: tuple(g.evaluate(x) for x in letters) for g in guards}
        first = {g: row.index(True) for g, row in rows.items()}
        block = _refine_small(dfa, states, rows)
        return _quotient(dfa, states, block, lambda q: [first[g] for g, _ in dfa.edges[q]])
    cells = num_letters * len(states)
    tabulate = (
        (dfa.exclusive or len(dfa.atoms) <= _MAX_POWERSET_ATOMS)
        and cells <= _MAX_TABLE_CELLS
        and cells <= _CELLS_PER_EDGE * sum(len(dfa.edges[q]) for q in states)
    )
    if tabulate:  # numpy is imported only on this path: small tasks never load it
        table, firsts = _tabulate(dfa, states, guards)
        return _quotient(dfa, states, _refine_table(dfa, states, table), firsts.__getitem__)
    first = _first_letters(dfa, guards)
    block = _refine_symbolic(dfa, states)
    return _quotient(dfa, states, block, lambda q: [first[g] for g, _ in dfa.edges[q]])


def _refine_small(
    dfa: DFA, states: list[int], rows: dict[Guard, tuple[bool, ...]]
) -> dict[int, int]:
    """Hopcroft's refinement in plain Python, for a few thousand table cells.

    Moore's rounds cost a pass over the table each and a chain of n states needs n of
    them (``{a{1000}}``: a million cells visited); Hopcroft splits each block by the
    predecessors of a smaller half only, O(cells · log n) in all.
    """
    index = {q: i for i, q in enumerate(states)}
    width = len(next(iter(rows.values())))
    n = len(states)
    # preds[letter][j]: the states reading that letter into state j (indexed as states)
    preds: list[list[list[int]]] = [[[] for _ in range(n)] for _ in range(width)]
    for i, q in enumerate(states):
        for g, t in dfa.edges[q]:
            j = index[t]
            for letter, holds in enumerate(rows[g]):
                if holds:
                    preds[letter][j].append(i)
    accepting = [i for i, q in enumerate(states) if q in dfa.accepting]
    rejecting = [i for i, q in enumerate(states) if q not in dfa.accepting]
    members: list[set[int]] = [set(b) for b in (accepting, rejecting) if b]
    block = [0] * n
    for b, part in enumerate(members):
        for i in part:
            block[i] = b
    waiting = set(range(len(members)))
    while waiting:
        splitter = tuple(members[waiting.pop()])
        for letter in range(width):
            pred = preds[letter]
            touched: dict[int, set[int]] = {}
            for j in splitter:
                for i in pred[j]:
                    touched.setdefault(block[i], set()).add(i)
            for b, inside in touched.items():
                if len(inside) == len(members[b]):
                    continue
                outside = members[b] - inside
                small, large = (
                    (inside, outside) if len(inside) <= len(outside) else (outside, inside)
                )
                members[b] = large
                new = len(members)
                members.append(small)
                for i in small:
                    block[i] = new
                # b waiting: both halves must be; otherwise the smaller half suffices
                waiting.add(new)
    return {q: block[i] for i, q in enumerate(states)}


def _tabulate(
    dfa: DFA, states: list[int], guards: set[Guard]
) -> tuple[np.ndarray, dict[int, list[int]]]:
    """The successor table, and the first letter of every edge.

    Returns:
        ``table``, int64 of shape (len(states), number of letters), indexed as
        ``table[i, letter] = j``: state ``states[i]`` reads ``letter`` into
        ``states[j]``; and per state, the smallest letter of each of its edges
        (in the order of ``dfa.edges[q]``).

    Letters are indices into a fixed order. Exclusive alphabets: the order of
    ``dfa.letters()`` (no atom, then ``atoms[i]`` alone at ``i + 1``).
    Otherwise letter ``m`` is the set ``{atoms[i] : bit i of m}``, and a
    guard's letters are read off its BDD paths: a path fixing some atoms (its
    mask) holds on every letter that agrees with it there (its value),
    whatever the free atoms are, and its smallest letter is its value.
    """
    import numpy as np

    n = len(dfa.atoms)
    full = (1 << n) - 1
    if dfa.exclusive:  # each letter a path that fixes every atom
        letters = dfa.letters()
        paths = {g: [(full, i) for i, x in enumerate(letters) if g.evaluate(x)] for g in guards}
    else:
        paths = cube_bits_of(guards, dfa.atoms)
    index = {q: i for i, q in enumerate(states)}
    flat: list[int] = []  # (state, mask, value, target) per path of every edge
    counts: list[int] = []  # paths per edge
    for i, q in enumerate(states):
        for g, t in dfa.edges[q]:
            j = index[t]
            edge_paths = paths[g]
            counts.append(len(edge_paths))
            for mask, value in edge_paths:
                flat += (i, mask, value, j)
    rows = np.array(flat, dtype=np.int64).reshape(-1, 4)
    row, free, value, target = rows[:, 0], full ^ rows[:, 1], rows[:, 2], rows[:, 3]
    starts = np.cumsum(counts) - counts
    edge_firsts = np.minimum.reduceat(value, starts).tolist()
    firsts = {}
    k = 0
    for q in states:
        firsts[q] = edge_firsts[k : k + len(dfa.edges[q])]
        k += len(dfa.edges[q])
    # Fill the table by the number of free atoms of a path: 2^size letters each.
    size = np.zeros(len(free), dtype=np.int64)
    for b in range(n):
        size += (free >> b) & 1
    table = np.empty((len(states), (n + 1) if dfa.exclusive else (1 << n)), dtype=np.int64)
    for s in np.unique(size).tolist():
        chunk = max(1, _FILL_CELLS >> s)  # bounds the index arrays' memory
        everything = np.flatnonzero(size == s)
        for start in range(0, len(everything), chunk):
            sel = everything[start : start + chunk]
            frees, inverse = np.unique(free[sel], return_inverse=True)
            spread = _deposit(frees, s, n)[inverse.reshape(-1)]
            table[row[sel, None], value[sel, None] | spread] = target[sel, None]
    return table, firsts


def _deposit(frees: np.ndarray, size: int, n: int) -> np.ndarray:
    """Every subset of each mask's bits: ``out[f, j]`` puts bit ``r`` of ``j`` at the
    ``r``-th set bit of ``frees[f]`` (each mask has ``size`` of its ``n`` bits set).

    Returns:
        int64 of shape (len(frees), 2**size); e.g. mask 0b101 gives [0, 1, 4, 5].
    """
    import numpy as np

    j = np.arange(1 << size, dtype=np.int64)
    out = np.zeros((len(frees), 1 << size), dtype=np.int64)
    rank = np.zeros(len(frees), dtype=np.int64)
    for b in range(n):
        bit = (frees >> b) & 1
        out |= ((j >> rank[:, None]) & 1) * (bit << b)[:, None]
        rank += bit
    return out


def _refine_table(dfa: DFA, states: list[int], table: np.ndarray) -> dict[int, int]:
    """Moore's refinement on a successor table, a state's signature hashed.

    A round gives states the same block iff they had the same block and their
    rows of successor blocks are equal. Rows are compared through a hash (a
    random linear form, wrapping in 64 bits) and the grouping is then checked
    row by row; on a collision the round sorts the rows themselves.
    """
    import numpy as np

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
        new_block = new_block.reshape(-1)
        new_count = int(new_block.max()) + 1
        block = new_block
        if new_count == count:
            break
        count = new_count
    return dict(zip(states, block.tolist(), strict=True))


def _row_weights(width: int) -> np.ndarray:
    """The coefficients of the rows' hash: fixed, though the result never depends on them."""
    import numpy as np

    return np.random.default_rng(0).integers(1, 1 << 63, size=width, dtype=np.uint64)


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
                old = merged.get(b)
                merged[b] = g if old is None else old | g
            key = (block[q], frozenset(merged.items()))
            new_block[q] = signatures.setdefault(key, len(signatures))
        block = new_block
        if len(signatures) == count:
            return block
        count = len(signatures)


def _first_letters(dfa: DFA, guards: set[Guard]) -> dict[Guard, int]:
    """The smallest letter, as a bitmask over ``dfa.atoms``, on which each guard holds.

    The same order as the letter indices of the tabulated paths: exclusive
    letters are no atom (0), then ``atoms[i]`` alone (``1 << i``).
    """
    if not dfa.exclusive:  # every assignment is a letter
        return first_letters_of(guards, dfa.atoms)
    care = dfa.care
    within = {g: g & care for g in guards}
    first = first_letters_of(set(within.values()), dfa.atoms)
    return {g: first[h] for g, h in within.items()}


def _quotient(
    dfa: DFA,
    states: list[int],
    block: dict[int, int],
    first_letters: Callable[[int], list[int]],
) -> tuple[DFA, tuple[int, ...]]:
    """The automaton of the blocks, numbered canonically, and each block's first state.

    ``first_letters(q)`` gives the smallest letter of each of ``q``'s edges.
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
    while queue:
        b = queue.popleft()
        q = representative[b]
        merged: dict[int, Guard] = {}
        keys: dict[int, int] = {}
        for (g, t), k in zip(dfa.edges[q], first_letters(q), strict=True):
            tb = block[t]
            old = merged.get(tb)
            if old is None:
                merged[tb] = g
                keys[tb] = k
            else:
                merged[tb] = old | g
                keys[tb] = min(keys[tb], k)
        merged_edges[b] = merged
        for tb in sorted(merged, key=keys.__getitem__):
            if tb not in number:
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
    edges = tuple(
        tuple(sorted(((g, number[tb]) for tb, g in merged_edges[b].items()), key=lambda e: e[1]))
        for b in order
    )
    accepting = frozenset(number[b] for b in accepting_blocks)
    origins = tuple(representative[b] for b in order)
    descriptions = None if dfa.descriptions is None else tuple(dfa.descriptions[q] for q in origins)
    traps = frozenset() if trap is None else frozenset({number[trap]})
    small = DFA._unchecked(dfa.atoms, dfa.exclusive, edges, accepting, 0, descriptions, traps)
    return small, origins


__all__ = ["minimize", "minimize_with_origins", "reachable_states"]

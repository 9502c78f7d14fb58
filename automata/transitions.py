"""A DFA's transitions as one decision diagram shared by all its states.

A state's transition function maps each letter to a successor. Kept as a
multi-terminal BDD over the atoms — inner nodes test an atom, leaves name a
state — the functions of all states share their sub-diagrams: ``F p1 & … &
F pn`` has 3^n (state, successor) edges but n·2^(n-1) inner nodes, one per
distinct rest of a transition function. The compiler builds its automata in
this form (:meth:`spec.progression.Engine.diagram`), minimizes them here, and
hands the result to :class:`~automata.dfa.DFA` as :class:`SharedRows`, whose
rows of guarded edges are written out only when asked for.

Conventions of a :class:`Diagram`: inner node ids are ``>= 0``; a leaf with
payload ``x >= 0`` is the id ``~x`` (``< 0``). Variable ``v`` is ``atoms[v]``,
bit ``v`` of a letter mask, and a node's children test smaller variables
only: the highest atom is at the top. Then a depth-first walk that takes the
low (atom false) branch before the high one meets the leaves in increasing
order of the smallest letter mask that reaches them — the order in which
:func:`automata.minimize.minimize` numbers the successors of a state — so the
canonical numbering below is one walk over the shared diagram, each inner node
entered once.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence

from automata._deep import deep
from automata.guards import Guard, Letter, guard_of, holding_nodes, node_and, node_of, node_or

__all__ = ["Diagram", "DiagramFull", "SharedRows", "minimal_rows"]


class DiagramFull(Exception):
    """A :class:`Diagram` would pass its ``max_nodes``."""


class Diagram:
    """Hash-consed inner nodes ``(var, lo, hi)`` and leaf ids ``~payload``.

    Attributes:
        var, lo, hi: per inner node, its variable and its children (changed only in
            place, so callers may keep references).
        mk: ``mk(var, lo, hi)``, the node testing ``var`` (``lo`` if both agree).
            Raises :class:`DiagramFull` rather than create node ``max_nodes``.
    """

    __slots__ = ("hi", "lo", "mk", "var")

    var: list[int]
    lo: list[int]
    hi: list[int]
    mk: Callable[[int, int, int], int]

    def __init__(self, max_nodes: int) -> None:
        var: list[int] = []
        lo: list[int] = []
        hi: list[int] = []
        unique: dict[tuple[int, int, int], int] = {}

        def mk(v: int, low: int, high: int) -> int:
            if low == high:
                return low
            key = (v, low, high)
            node = unique.get(key)
            if node is None:
                node = len(var)
                if node >= max_nodes:
                    raise DiagramFull(max_nodes)
                var.append(v)
                lo.append(low)
                hi.append(high)
                unique[key] = node
            return node

        self.var, self.lo, self.hi, self.mk = var, lo, hi, mk

    def __len__(self) -> int:
        """The number of inner nodes."""
        return len(self.var)


def _reachable(lo: list[int], hi: list[int], roots: Sequence[int]) -> list[int]:
    """The inner nodes below ``roots``, ascending: children before parents (a node is
    made after its children, so its id is larger)."""
    seen: set[int] = set()
    stack = [r for r in roots if r >= 0]
    while stack:
        u = stack.pop()
        if u in seen:
            continue
        seen.add(u)
        for child in (lo[u], hi[u]):
            if child >= 0 and child not in seen:
                stack.append(child)
    return sorted(seen)


MOORE_IN_NUMPY = 256  # inner nodes from which a round runs in numpy: a numpy round
# costs a few calls per level whatever the size, a Python one a dictionary probe per
# node (``python -m benchmarks spec``: small formulas' median, F-conj 10)


def _moore(
    children: list[tuple[int, int, int]], root: list[int], accepting: Sequence[bool]
) -> tuple[list[int], list[int]]:
    """Moore's refinement on the shared diagram: each state's block, and its signature
    in the last round (a value ``b`` below the number of blocks means "every letter
    leads to block ``b``"; inner nodes' values come after the blocks').

    ``children[i]``: inner node ``i``'s variable and children, ascending (children
    first); a child or ``root[q]`` is an inner node's index or ``~state``.

    A round relabels the leaves by their states' blocks and hash-conses the diagram
    again from the bottom up: two states keep a block iff they had one and their
    relabelled diagrams are the same node (reduced and ordered, so the same function
    from letters to blocks). Rounds stop when no block splits. One algorithm, two
    loops: :func:`_moore_arrays` (level by level in numpy) for large diagrams,
    :func:`_moore_lists` for small ones (see ``MOORE_IN_NUMPY``).
    """
    run = _moore_arrays if len(children) >= MOORE_IN_NUMPY else _moore_lists
    return run(children, root, [0 if a else 1 for a in accepting])


def _initial_blocks(first: list[int]) -> tuple[list[int], int]:
    """Blocks numbered from 0 in order of first appearance, and their number."""
    number: dict[int, int] = {}
    return [number.setdefault(b, len(number)) for b in first], len(number)


def _moore_lists(
    children: list[tuple[int, int, int]], root: list[int], first: list[int]
) -> tuple[list[int], list[int]]:
    """:func:`_moore`'s rounds in Python: a dictionary interns ``(var, low, high)``."""
    block, count = _initial_blocks(first)
    while True:
        value: list[int] = []
        table: dict[tuple[int, int, int], int] = {}
        for v, low, high in children:
            a = value[low] if low >= 0 else block[~low]
            b = value[high] if high >= 0 else block[~high]
            value.append(a if a == b else count + table.setdefault((v, a, b), len(table)))
        signature = [value[r] if r >= 0 else block[~r] for r in root]
        pairs: dict[tuple[int, int], int] = {}
        new_block = [
            pairs.setdefault(pair, len(pairs)) for pair in zip(block, signature, strict=True)
        ]
        if len(pairs) == count:
            return block, signature
        block, count = new_block, len(pairs)


def _moore_arrays(
    children: list[tuple[int, int, int]], root: list[int], first: list[int]
) -> tuple[list[int], list[int]]:
    """:func:`_moore`'s rounds in numpy, one level (variable) at a time from the bottom."""
    import numpy as np  # here: importing the package stays light

    k, n = len(children), len(root)
    table = np.array(children, np.int64).reshape(k, 3)
    # values: inner nodes 0 … k-1, then the states' blocks at k + state
    low = np.where(table[:, 1] >= 0, table[:, 1], k + ~table[:, 1])
    high = np.where(table[:, 2] >= 0, table[:, 2], k + ~table[:, 2])
    levels_of = table[:, 0]
    order = np.argsort(levels_of, kind="stable")  # bottom variables first
    levels = np.split(order, np.flatnonzero(np.diff(levels_of[order])) + 1)
    roots = np.array(root, np.int64)
    roots = np.where(roots >= 0, roots, k + ~roots)
    start, count = _initial_blocks(first)
    block = np.array(start, np.int64)
    width = k + n + 1  # every value of a round is below it
    value = np.empty(k + n, np.int64)
    while True:
        value[k:] = block
        fresh = count  # inner values start above the blocks
        for level in levels:
            lows, highs = value[low[level]], value[high[level]]
            same = lows == highs
            value[level[same]] = lows[same]
            split = ~same
            keys, inverse = np.unique(lows[split] * width + highs[split], return_inverse=True)
            value[level[split]] = fresh + inverse.reshape(-1)
            fresh += len(keys)
        signature = value[roots]
        pairs, new_block = np.unique(block * (fresh + 1) + signature, return_inverse=True)
        if len(pairs) == count:
            return block.tolist(), signature.tolist()
        block, count = new_block.reshape(-1), len(pairs)


def minimal_rows(
    atoms: tuple[str, ...],
    diagram: Diagram,
    roots: Sequence[int],
    leaf_state: Callable[[int], int],
    accepting: Sequence[bool],
    nodes: Iterable[int] | None = None,
) -> tuple[SharedRows, frozenset[int], frozenset[int], tuple[int, ...]]:
    """The minimal DFA of states ``0 … n-1`` whose transitions are ``roots[q]`` in
    ``diagram`` (a leaf's payload names its state through ``leaf_state``), state 0
    initial, every state reachable from it. ``nodes``: the inner nodes below the
    roots, where the caller has them (found by a walk otherwise).

    Numbered as :func:`automata.minimize.minimize` numbers: breadth-first from the
    initial block, a block's new successors in the order of the smallest letter that
    reaches each, the trap (if any, and not initial) last. A block stands for its
    first state (the smallest number).

    Returns:
        ``(rows, accepting, traps, origins)``: the transitions, the accepting states
        and the trap of the minimal DFA, and each state's first original state.
    """
    nodes = _reachable(diagram.lo, diagram.hi, roots) if nodes is None else sorted(nodes)
    where = {u: i for i, u in enumerate(nodes)}
    var, lo, hi = diagram.var, diagram.lo, diagram.hi

    def ref(u: int) -> int:  # inner node -> its index; leaf -> ~its state
        return where[u] if u >= 0 else ~leaf_state(~u)

    children = [(var[u], ref(lo[u]), ref(hi[u])) for u in nodes]  # ascending: children first
    root = [ref(r) for r in roots]
    blocks, signature = _moore(children, root, accepting)
    first: dict[int, int] = {}
    for q, b in enumerate(blocks):
        first.setdefault(b, q)
    number = {blocks[0]: 0}
    order = [blocks[0]]
    entered = bytearray(len(children))
    for b in order:  # grows while it is walked: breadth-first
        stack = [root[first[b]]]
        while stack:
            u = stack.pop()
            if u < 0:
                target = blocks[~u]
                if target not in number:
                    number[target] = len(order)
                    order.append(target)
            elif not entered[u]:  # an entered node leads to numbered blocks only
                entered[u] = 1
                _, low, high = children[u]
                stack.append(high)
                stack.append(low)  # the low branch first: smaller letters
    blocks_accepting = {b for q, b in enumerate(blocks) if accepting[q]}
    trap = next((b for b in order if b not in blocks_accepting and signature[first[b]] == b), None)
    if trap is not None and trap != order[0] and order[-1] != trap:
        order.remove(trap)
        order.append(trap)
        number = {b: i for i, b in enumerate(order)}
    origins = tuple(first[b] for b in order)
    state_number = [number[b] for b in blocks]
    rows = SharedRows(atoms, children, [root[q] for q in origins], state_number)
    traps = frozenset() if trap is None else frozenset({number[trap]})
    return rows, frozenset(number[b] for b in blocks_accepting), traps, origins


class SharedRows:
    """The transitions of a DFA as a shared diagram (see the module docstring), with
    the :class:`~automata.dfa.Rows` methods: a row of guarded edges is written out on
    request, each diagram node's edges once; a step follows one path.

    Built by :func:`minimal_rows` from its node table (``children[i]``: node ``i``'s
    variable and children, each an index or ``~state`` of the automaton it minimized)
    and ``state_number`` (such a state's state in the DFA). Nodes whose branches now
    lead to one state stay (a row merges their guards).
    """

    __slots__ = ("_edges", "_hi", "_index", "_lo", "_names", "_roots", "_var", "num_states")

    def __init__(
        self,
        atoms: tuple[str, ...],
        children: list[tuple[int, int, int]],
        roots: list[int],
        state_number: list[int],
    ) -> None:
        def ref(u: int) -> int:
            return u if u >= 0 else ~state_number[~u]

        self._names = atoms
        self._index = {a: i for i, a in enumerate(atoms)}
        self._var = [v for v, _, _ in children]
        self._lo = [ref(low) for _, low, _ in children]
        self._hi = [ref(high) for _, _, high in children]
        self._roots = [ref(r) for r in roots]
        self._edges: dict[int, dict[int, Guard]] = {}  # node -> {target: guard}
        self.num_states = len(roots)

    def targets(self, q: int) -> tuple[int, ...]:
        """The successors of ``q``, ascending (one walk of its diagram, no guards)."""
        found: set[int] = set()
        seen: set[int] = set()
        stack = [self._roots[q]]
        lo, hi = self._lo, self._hi
        while stack:
            u = stack.pop()
            if u < 0:
                found.add(~u)
            elif u not in seen:
                seen.add(u)
                stack.append(lo[u])
                stack.append(hi[u])
        return tuple(sorted(found))

    def step(self, q: int, letter: Letter) -> int:
        """The successor of ``q`` on ``letter`` (a set of atoms of the alphabet)."""
        u = self._roots[q]
        if u >= 0:
            index = self._index
            mask = 0
            for atom in letter:
                mask |= 1 << index[atom]
            var, lo, hi = self._var, self._lo, self._hi
            while u >= 0:
                u = hi[u] if mask >> var[u] & 1 else lo[u]
        return ~u

    def row(self, q: int) -> tuple[tuple[Guard, int], ...]:
        """State ``q``'s edges, one per target, sorted by target."""
        u = self._roots[q]
        if u < 0:
            return ((guard_of(1), ~u),)
        with holding_nodes():
            edges = deep(self._node_edges, u)
        return tuple((edges[t], t) for t in sorted(edges))

    def release(self) -> None:
        """Forget the nodes' edges (every row is written out: the DFA holds them)."""
        self._edges.clear()

    def _node_edges(self, u: int) -> dict[int, Guard]:
        """Per target, the guard of the letters that lead from inner node ``u`` to it;
        memoised per node (as guards: bare node ids would not outlive the section)."""
        done = self._edges.get(u)
        if done is not None:
            return done
        atom = Guard.atom(self._names[self._var[u]])
        out: dict[int, int] = {}
        for child, literal in ((self._lo[u], node_of(~atom)), (self._hi[u], node_of(atom))):
            if child < 0:
                part = {~child: literal}
            else:
                below = self._node_edges(child).items()
                part = {t: node_and(literal, node_of(g)) for t, g in below}
            for t, g in part.items():
                old = out.get(t)
                out[t] = g if old is None else node_or(old, g)
        done = self._edges[u] = {t: guard_of(g) for t, g in out.items()}
        return done

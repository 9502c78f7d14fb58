"""Random small DFAs and a brute-force reference semantics, shared by the automata tests.

The reference reads a letter over any alphabet the way :mod:`automata.ops`
documents: a DFA sees the letter restricted to its own atoms, and a letter
that breaks an exclusive DFA's at-most-one rule sends it to a rejecting sink
(``None``). It never calls the code under test.
"""

from __future__ import annotations

from collections.abc import Iterable
from itertools import combinations, product

from hypothesis import strategies as st

from automata.dfa import DFA

Letter = frozenset[str]


def all_letters(atoms: Iterable[str], exclusive: bool) -> list[Letter]:
    atoms = list(atoms)
    if exclusive:
        return [frozenset(), *(frozenset({a}) for a in atoms)]
    return [frozenset(c) for k in range(len(atoms) + 1) for c in combinations(atoms, k)]


def ref_step(dfa: DFA, q: int | None, letter: Letter) -> int | None:
    """One step of the reference semantics (``None`` is the rejecting sink)."""
    if q is None:
        return None
    seen = letter & frozenset(dfa.atoms)
    if dfa.exclusive and len(seen) > 1:
        return None
    targets = [t for g, t in dfa.edges[q] if g.evaluate(seen)]
    assert len(targets) == 1, "a valid DFA has exactly one edge per letter"
    return targets[0]


def all_traces(letters: list[Letter], max_len: int) -> Iterable[tuple[Letter, ...]]:
    """Every trace of length 1..max_len over ``letters``."""
    for n in range(1, max_len + 1):
        yield from product(letters, repeat=n)


def language(dfa: DFA, letters: list[Letter], max_len: int) -> dict[tuple[Letter, ...], bool]:
    """Acceptance of every trace of length 1..max_len over ``letters`` (by extension)."""
    result: dict[tuple[Letter, ...], bool] = {}
    level: list[tuple[tuple[Letter, ...], int | None]] = [((), dfa.initial)]
    for _ in range(max_len):
        nxt = []
        for trace, q in level:
            for x in letters:
                t = ref_step(dfa, q, x)
                tr = (*trace, x)
                result[tr] = t is not None and t in dfa.accepting
                nxt.append((tr, t))
        level = nxt
    return result


@st.composite
def dfas(
    draw: st.DrawFn,
    atoms: tuple[str, ...] | None = None,
    exclusive: bool | None = None,
    max_states: int = 4,
    any_initial: bool = False,
) -> DFA:
    """A random complete DFA built with ``DFA.from_table``.

    By default the initial state is 0 and never accepting (as compiled tasks);
    ``any_initial`` draws the initial state, and lets it accept, too.
    """
    if atoms is None:
        pool = ["p", "q", "r"]
        k = draw(st.integers(1, 2))
        atoms = tuple(draw(st.permutations(pool))[:k])
    if exclusive is None:
        exclusive = draw(st.booleans())
    n = draw(st.integers(1, max_states))
    letters = all_letters(atoms, exclusive)
    table = [{x: draw(st.integers(0, n - 1)) for x in letters} for _ in range(n)]
    first = 0 if any_initial else 1
    accepting = [q for q in range(first, n) if draw(st.booleans())]
    initial = draw(st.integers(0, n - 1)) if any_initial else 0
    return DFA.from_table(table, accepting, atoms, exclusive=exclusive, initial=initial)

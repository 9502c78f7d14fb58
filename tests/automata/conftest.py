"""Random small DFAs for property tests (shared by the automata tests)."""

from __future__ import annotations

import itertools

from hypothesis import strategies as st

from automata.dfa import DFA


def all_traces(letters, max_len):
    """Every trace of length 1..max_len over ``letters``."""
    for n in range(1, max_len + 1):
        yield from itertools.product(letters, repeat=n)


@st.composite
def random_dfas(draw, max_states=5, atoms=("a", "b"), exclusive=None):
    """A random complete DFA from an explicit table (letter → successor per state)."""
    excl = draw(st.booleans()) if exclusive is None else exclusive
    n = draw(st.integers(1, max_states))
    probe = DFA.from_table([{"else": 0}], [], atoms, exclusive=excl)
    letters = probe.letters()
    table = [{x: draw(st.integers(0, n - 1)) for x in letters} for _ in range(n)]
    accepting = draw(st.sets(st.integers(0, n - 1)))
    initial = draw(st.integers(0, n - 1))
    return DFA.from_table(table, accepting, atoms, exclusive=excl, initial=initial)

"""The engine's canonical states: ``Engine.reduce`` against truth tables."""

from __future__ import annotations

import itertools

from hypothesis import given
from hypothesis import strategies as st

from spec.progression import Engine

VARS = 4
POINTS = list(itertools.product((0, 1), repeat=VARS))  # POINTS[i][v]: variable v at point i


def _bdd(engine: Engine, table: tuple[bool, ...]) -> int:
    """The BDD (over variables 0..VARS-1) of a truth table indexed like POINTS."""
    out = 0
    for point, value in zip(POINTS, table, strict=True):
        if value:
            minterm = 1
            for v, bit in enumerate(point):
                literal = engine._bnode(v, 0, 1)
                minterm = engine.band(minterm, literal if bit else engine.bnot(literal))
            out = engine.bor(out, minterm)
    return out


def _table(engine: Engine, u: int) -> tuple[bool, ...]:
    def value(u: int, point: tuple[int, ...]) -> bool:
        while u > 1:
            u = engine.bhi[u] if point[engine.bvar[u]] else engine.blo[u]
        return u == 1

    return tuple(value(u, p) for p in POINTS)


def _support(engine: Engine, u: int) -> set[int]:
    if u < 2:
        return set()
    return {engine.bvar[u]} | _support(engine, engine.blo[u]) | _support(engine, engine.bhi[u])


tables = st.tuples(*[st.booleans()] * len(POINTS))


@given(tables, tables, tables)
def test_reduce_is_equal_under_the_care_set_and_canonical(f, other, care):
    if not any(care):
        care = (True,) * len(POINTS)
    engine = Engine(())
    c = _bdd(engine, care)
    # g agrees with f where the care set holds, with other elsewhere
    g = tuple(fv if cv else ov for fv, ov, cv in zip(f, other, care, strict=True))
    reduced = engine.reduce(_bdd(engine, f), c)
    assert all(r == fv for r, fv, cv in zip(_table(engine, reduced), f, care, strict=True) if cv)
    assert engine.reduce(_bdd(engine, g), c) == reduced


def test_reduce_keeps_the_one_variable_of_a_chain_that_decides():
    # the care set is the chain x3 -> x2 -> x1 -> x0, as for p_k U φ_k+1 leaves
    engine = Engine(())
    x = [engine._bnode(v, 0, 1) for v in range(VARS)]
    care = 1
    for v in range(1, VARS):
        care = engine.band(care, engine.bor(engine.bnot(x[v]), x[v - 1]))
    stronger = engine.bor(x[2], x[3])  # x2 | x3 = x2 under the chain
    for f in (x[2], engine.band(x[0], stronger), engine.band(x[1], stronger)):
        assert _support(engine, engine.reduce(f, care)) == {2}

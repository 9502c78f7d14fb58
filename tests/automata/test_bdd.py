"""The BDD manager (automata.bdd) against truth tables, and the bound on the guards' one."""

from __future__ import annotations

import gc
import itertools

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import automata.guards as guards
import spec
from automata.bdd import BDD

VARS = 4
ALL = (1 << (1 << VARS)) - 1  # truth tables over 4 variables are 16-bit masks


def table(m: BDD, u: int) -> int:
    """Bit ``x`` of the result: the node's value on assignment ``x`` (bit i = variable i)."""
    out = 0
    for x in range(1 << VARS):
        node = u
        while node > 1:
            node = m.hi[node] if (x >> m.var[node]) & 1 else m.lo[node]
        out |= node << x
    return out


def var_table(i: int) -> int:
    return sum(1 << x for x in range(1 << VARS) if (x >> i) & 1)


# A formula is ("var", i) | ("const", b) | ("not", f) | (op, f, g) | ("ite", f, g, h)
formulas = st.recursive(
    st.one_of(
        st.tuples(st.just("var"), st.integers(0, VARS - 1)),
        st.tuples(st.just("const"), st.booleans()),
    ),
    lambda sub: st.one_of(
        st.tuples(st.just("not"), sub),
        st.tuples(st.sampled_from(["and", "or", "xor"]), sub, sub),
        st.tuples(st.just("ite"), sub, sub, sub),
    ),
    max_leaves=14,
)


def build(m: BDD, f: tuple) -> tuple[int, int]:
    """The node of ``f`` and, computed independently, its truth table."""
    match f:
        case ("var", i):
            return m.mk(i, 0, 1), var_table(i)
        case ("const", b):
            return int(b), ALL if b else 0
        case ("not", g):
            u, t = build(m, g)
            return m.not_(u), ALL ^ t
        case ("ite", g, h, k):
            (u, t), (v, s), (w, r) = build(m, g), build(m, h), build(m, k)
            return m.ite(u, v, w), (t & s) | (~t & r & ALL)
        case (op, g, h):
            (u, t), (v, s) = build(m, g), build(m, h)
            if op == "and":
                return m.and_(u, v), t & s
            if op == "or":
                return m.or_(u, v), t | s
            return m.xor(u, v), t ^ s
    raise AssertionError(f)


@pytest.mark.slow
@settings(max_examples=300, deadline=None)
@given(st.lists(formulas, min_size=1, max_size=5))
def test_operations_match_truth_tables_and_nodes_are_canonical(fs: list[tuple]) -> None:
    m = BDD()
    built = [build(m, f) for f in fs]
    for u, t in built:
        assert table(m, u) == t
    # hash-consing: equal functions are equal nodes, different ones different nodes
    for (u, t), (v, s) in itertools.combinations(built, 2):
        assert (u == v) == (t == s)
    # the tables stay reduced: no node with equal children, no two nodes alike
    triples = [(m.var[u], m.lo[u], m.hi[u]) for u in range(2, len(m))]
    assert all(lo != hi for _, lo, hi in triples)
    assert len(set(triples)) == len(triples)
    assert all(m.lo[u] < u and m.hi[u] < u for u in range(2, len(m)))


@pytest.mark.slow
@settings(max_examples=200, deadline=None)
@given(st.lists(formulas, min_size=2, max_size=6), st.data())
def test_compact_keeps_exactly_the_roots_functions(fs: list[tuple], data: st.DataObject) -> None:
    m = BDD()
    built = [build(m, f) for f in fs]
    kept = data.draw(st.lists(st.sampled_from(built), min_size=1, max_size=3))
    node_map, old_vars = m.compact(u for u, _ in kept)
    tested = {m.var[u] for u in range(2, len(m))}
    assert tested == set(range(len(old_vars)))  # variables renumbered densely, in order
    assert old_vars == sorted(old_vars)
    for u, t in kept:
        # the kept node now tests the renumbered variables: map its table back
        v = node_map[u]
        back = 0
        for x in range(1 << VARS):
            node = v
            while node > 1:
                node = m.hi[node] if (x >> old_vars[m.var[node]]) & 1 else m.lo[node]
            back |= node << x
        assert back == t
    reachable: set[int] = set()
    stack = [node_map[u] for u, _ in kept]
    while stack:
        u = stack.pop()
        if u > 1 and u not in reachable:
            reachable.add(u)
            stack += [m.lo[u], m.hi[u]]
    assert reachable == set(range(2, len(m)))  # nothing else survived
    # the unique table still hash-conses: rebuilding a kept node finds it
    for u in range(2, len(m)):
        assert m.mk(m.var[u], m.lo[u], m.hi[u]) == u


def test_deep_chain_compacts_iteratively() -> None:
    m = BDD()
    u = 1
    for v in reversed(range(5000)):  # a conjunction of 5000 variables, built bottom-up
        u = m.mk(v, 0, u)
    node_map, old_vars = m.compact([u])
    assert len(m) == 5002 and len(old_vars) == 5000 and node_map[u] == 5001


@pytest.mark.slow
def test_compiling_many_tasks_keeps_the_guard_manager_bounded(monkeypatch) -> None:
    """Tasks over ever new atoms, dropped after use: the process-wide manager is
    compacted at the start of a compilation once it has doubled, so it stays within
    a constant of what the live guards need; a guard kept all along keeps its meaning
    and stays the one object of its function."""
    monkeypatch.setattr(guards, "MIN_COLLECT_SIZE", 2_000)
    monkeypatch.setattr(guards, "_next_collect", 2_000)
    kept = spec.compile("a0 U (b0 & X c0)")
    kept_guards = {g for edges in kept.dfa.edges for g, _ in edges}
    traces = [[{"a0"}, {"b0"}, {"c0"}], [{"b0"}, {"a0"}], [{"a0"}, {"a0"}, {"b0"}, {"c0"}]]
    verdicts = [kept.dfa.accepts(t) for t in traces]
    gc.collect()
    sizes = []
    for i in range(1, 400):
        spec.compile(f"F x{i} & G(y{i} -> X z{i}) & (w{i} U x{i})")
        sizes.append(guards.manager_size())
    assert max(sizes) < 4 * guards.MIN_COLLECT_SIZE  # without compaction: 43 894 and growing
    assert len(guards._NAMES) < 400  # most of the 1 600 atoms used are forgotten
    assert [kept.dfa.accepts(t) for t in traces] == verdicts
    assert {g for edges in spec.compile("a0 U (b0 & X c0)").dfa.edges for g, _ in edges} == (
        kept_guards
    )

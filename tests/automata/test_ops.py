"""Boolean operations, emptiness, inclusion and equivalence against brute force."""

from __future__ import annotations

import operator

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from automata import ops
from automata.dfa import DFA
from automata.guards import Guard
from automata.minimize import minimize
from tests.automata._random_dfas import all_letters, dfas, language, ref_step

MAX_LEN = 4

OPS = {
    "intersection": (ops.intersection, operator.and_),
    "union": (ops.union, operator.or_),
    "difference": (ops.difference, lambda x, y: x and not y),
    "symmetric_difference": (ops.symmetric_difference, operator.ne),
}


def _alphabet(a: DFA, b: DFA) -> list[frozenset[str]]:
    atoms, exclusive = ops.align(a, b)
    return all_letters(atoms, exclusive)


def eventually(atom: str, atoms: tuple[str, ...] = ("a",), exclusive: bool = False) -> DFA:
    """F atom: state 0 waits, state 1 accepting sink."""
    return DFA.from_table(
        [{Guard.atom(atom): 1, "else": 0}, {"else": 1}], [1], atoms, exclusive=exclusive
    )


pairs = st.one_of(
    # same alphabet
    st.tuples(st.sampled_from([("p", "q"), ("p",)]), st.booleans()).flatmap(
        lambda ae: st.tuples(dfas(atoms=ae[0], exclusive=ae[1]), dfas(atoms=ae[0], exclusive=ae[1]))
    ),
    # any alphabets: different atoms, mixed exclusivity
    st.tuples(dfas(), dfas()),
)


@pytest.mark.parametrize("name", sorted(OPS))
@settings(max_examples=40, deadline=None)
@given(pair=pairs)
def test_boolean_operation_matches_brute_force(name: str, pair: tuple[DFA, DFA]) -> None:
    a, b = pair
    op, truth = OPS[name]
    result = op(a, b)
    letters = _alphabet(a, b)
    la, lb, lr = (language(d, letters, MAX_LEN) for d in (a, b, result))
    for trace, accepted in lr.items():
        assert accepted == truth(la[trace], lb[trace]), trace
    assert result == minimize(result)  # returned minimized


@settings(max_examples=60, deadline=None)
@given(a=dfas())
def test_complement_matches_brute_force_and_keeps_empty_trace_out(a: DFA) -> None:
    c = ops.complement(a)
    assert (c.atoms, c.exclusive) == (a.atoms, a.exclusive)
    letters = all_letters(a.atoms, a.exclusive)
    la, lc = language(a, letters, MAX_LEN), language(c, letters, MAX_LEN)
    assert all(lc[t] == (not la[t]) for t in la)
    assert not c.accepts([])
    assert c.initial not in c.accepting


def test_complement_of_a_language_that_returns_to_the_initial_state() -> None:
    # "last letter is a": the initial state is re-entered after `!a`, so a naive
    # complement (flip the accepting set) would accept the empty trace.
    a = Guard.atom("a")
    last_a = DFA.from_table([{a: 1, "else": 0}, {a: 1, "else": 0}], [1], ("a",))
    c = ops.complement(last_a)
    assert not c.accepts([])
    assert c.accepts([set()]) and c.accepts([{"a"}, set()])
    assert not c.accepts([{"a"}])
    # minimal: {nothing read yet, last was a} (rejecting) and {last was !a}
    assert c.num_states == 2 and c.initial not in c.accepting


@settings(max_examples=80, deadline=None)
@given(pair=pairs)
def test_equivalent_gives_a_shortest_distinguishing_trace(pair: tuple[DFA, DFA]) -> None:
    a, b = pair
    letters = _alphabet(a, b)
    la, lb = language(a, letters, MAX_LEN), language(b, letters, MAX_LEN)
    differing = [t for t in la if la[t] != lb[t]]
    trace = ops.equivalent(a, b)
    if trace is None:
        assert differing == []
        assert ops.equivalent(b, a) is None
        return
    # it really distinguishes ...
    qa: int | None = a.initial
    qb: int | None = b.initial
    for x in trace:
        qa, qb = ref_step(a, qa, x), ref_step(b, qb, x)
    assert (qa in a.accepting) != (qb in b.accepting)
    # ... its letters are letters of the aligned alphabet ...
    assert all(x in letters for x in trace)
    # ... and no shorter trace does
    shortest = min((len(t) for t in differing), default=None)
    if shortest is not None:
        assert len(trace) == shortest
    else:
        assert len(trace) > MAX_LEN


@settings(max_examples=60, deadline=None)
@given(a=dfas())
def test_shortest_accepted_and_is_empty(a: DFA) -> None:
    letters = all_letters(a.atoms, a.exclusive)
    la = language(a, letters, MAX_LEN)
    accepted = [t for t, ok in la.items() if ok]
    trace = ops.shortest_accepted(a)
    assert ops.is_empty(a) == (trace is None)
    if trace is None:
        assert accepted == []
        assert minimize(a).accepting == frozenset()
        return
    assert a.accepts(trace)
    if accepted:
        assert len(trace) == min(len(t) for t in accepted)


@pytest.mark.slow
@settings(max_examples=60, deadline=None)
@given(pair=pairs)
def test_includes_is_language_inclusion_of_the_second_in_the_first(pair: tuple[DFA, DFA]) -> None:
    a, b = pair
    letters = _alphabet(a, b)
    la, lb = language(a, letters, MAX_LEN), language(b, letters, MAX_LEN)
    if ops.includes(a, b):
        assert all(la[t] for t in lb if lb[t])
    else:
        # a witness in L(b) \ L(a) exists; it is the one diff reports
        witness = ops.diff(b, a).only_a
        assert witness is not None
        assert ops.includes(ops.union(a, b), b) and ops.includes(ops.union(a, b), a)
    assert ops.includes(ops.union(a, b), a)
    assert ops.includes(a, ops.intersection(a, b))


def test_includes_direction_on_a_hand_solved_pair() -> None:
    # F a & F b  ⊂  F a
    fa = eventually("a", ("a", "b"))
    fb = eventually("b", ("a", "b"))
    both = ops.intersection(fa, fb)
    assert ops.includes(fa, both)
    assert not ops.includes(both, fa)
    summary = ops.diff(fa, both)
    assert summary.only_b is None
    assert summary.only_a == [frozenset({"a"})]
    assert summary.relation == "b ⊂ a"
    assert (summary.states_a, summary.states_b) == (2, 4)


def test_laws_on_hand_built_automata() -> None:
    fa = eventually("a", ("a", "b"))
    fb = eventually("b", ("a", "b"))
    # De Morgan, double complement, x \ y = x ∩ ¬y
    assert (
        ops.equivalent(
            ops.complement(ops.union(fa, fb)),
            ops.intersection(ops.complement(fa), ops.complement(fb)),
        )
        is None
    )
    assert ops.equivalent(ops.complement(ops.complement(fa)), fa) is None
    assert ops.equivalent(ops.difference(fa, fb), ops.intersection(fa, ops.complement(fb))) is None
    assert ops.is_empty(ops.intersection(fa, ops.complement(fa)))
    universal = ops.union(fa, ops.complement(fa))
    assert ops.equivalent(universal, ops.universal(("a", "b"))) is None
    assert universal.num_states == 2
    # equal languages give identical minimal DFAs
    assert ops.union(fa, fb) == ops.union(fb, fa)


def test_alphabets_are_aligned() -> None:
    fa = eventually("a", ("a",))
    fb = eventually("b", ("b",))
    both = ops.intersection(fa, fb)
    assert both.atoms == ("a", "b") and not both.exclusive
    assert ops.shortest_accepted(both) == [frozenset({"a", "b"})]
    # exclusive only if both are
    xa = eventually("a", ("a",), exclusive=True)
    xb = eventually("b", ("b",), exclusive=True)
    xboth = ops.intersection(xa, xb)
    assert xboth.atoms == ("a", "b") and xboth.exclusive
    assert ops.shortest_accepted(xboth) == [frozenset({"a"}), frozenset({"b"})]
    # an exclusive DFA rejects letters with two of its atoms when read non-exclusively
    x2 = eventually("a", ("a", "b"), exclusive=True)
    mixed = ops.intersection(x2, fa)
    assert not mixed.exclusive
    assert not mixed.accepts([{"a", "b"}])
    assert mixed.accepts([{"a"}])


def test_equivalent_on_identical_and_on_distinct_sizes() -> None:
    fa = eventually("a")
    assert ops.equivalent(fa, fa) is None
    # a non-minimal copy of F a (state 2 duplicates state 1)
    a = Guard.atom("a")
    fat = DFA.from_table([{a: 1, "else": 0}, {"else": 2}, {"else": 1}], [1, 2], ("a",))
    assert ops.equivalent(fa, fat) is None
    assert ops.diff(fa, fat).equivalent and ops.diff(fa, fat).states_b == 2
    # "a now" vs "F a": differ first on [{}, {a}]
    now = DFA.from_table([{a: 1, "else": 2}, {"else": 1}, {"else": 2}], [1], ("a",))
    assert ops.equivalent(now, fa) == [frozenset(), frozenset({"a"})]

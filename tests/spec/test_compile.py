"""The compiler against the reference evaluator, brute-force minimality, known answers."""

from __future__ import annotations

import itertools

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import spec
from automata.errors import LabelError
from spec import ast, holds
from spec.errors import StateLimitError, UnknownNameError
from tests.spec.strategies import ATOMS, formulas, traces

FAST = settings(deadline=None, suppress_health_check=[HealthCheck.too_slow])


# ----------------------------------------------------------------------------- vs. holds


@pytest.mark.slow
@settings(FAST, max_examples=250)
@given(formulas(), st.lists(traces(), min_size=8, max_size=8))
def test_dfa_agrees_with_holds(formula, trace_list):
    task = spec.compile(ast.to_string(formula), atoms=ATOMS)
    for trace in trace_list:
        assert task.dfa.accepts(trace) == holds(formula, trace), (ast.to_string(formula), trace)


@pytest.mark.slow
@settings(FAST, max_examples=250)
@given(formulas(), st.lists(traces(exclusive=True), min_size=8, max_size=8))
def test_exclusive_dfa_agrees_with_holds(formula, trace_list):
    task = spec.compile(ast.to_string(formula), atoms=ATOMS, exclusive=True)
    for trace in trace_list:
        assert task.dfa.accepts(trace) == holds(formula, trace), (ast.to_string(formula), trace)


@pytest.mark.slow
def test_the_generated_formulas_reach_depth_six_and_every_operator() -> None:
    from tests.spec.strategies import depth

    seen_types: set[type] = set()
    deepest = 0

    @settings(max_examples=400, deadline=None, database=None)
    @given(formulas())
    def collect(formula):
        nonlocal deepest
        deepest = max(deepest, depth(formula))
        stack = [formula]
        while stack:
            node = stack.pop()
            seen_types.add(type(node))
            stack.extend(
                getattr(node, s) for s in node.__slots__ if hasattr(getattr(node, s), "__slots__")
            )

    collect()
    assert deepest >= 6
    wanted = {
        ast.Not,
        ast.And,
        ast.Or,
        ast.Implies,
        ast.Iff,
        ast.Next,
        ast.WeakNext,
        ast.Eventually,
        ast.Always,
        ast.Until,
        ast.Release,
        ast.WeakUntil,
        ast.Last,
        ast.Match,
        ast.Letter,
        ast.Concat,
        ast.Union,
        ast.Star,
        ast.Repeat,
    }
    assert wanted <= seen_types


# ----------------------------------------------------------------------------- minimality


def _letters(dfa):
    return dfa.letters()


def _moore_classes(dfa) -> int:
    """Naive Moore refinement written here: the number of equivalence classes."""
    letters = _letters(dfa)
    block = [int(q in dfa.accepting) for q in range(dfa.num_states)]
    while True:
        signature = [
            (block[q], *(block[dfa.step(q, x)] for x in letters)) for q in range(dfa.num_states)
        ]
        numbering = {s: i for i, s in enumerate(dict.fromkeys(signature))}
        refined = [numbering[s] for s in signature]
        if len(set(refined)) == len(set(block)):
            return len(set(refined))
        block = refined


def _reachable(dfa) -> set[int]:
    seen, todo = {0}, [0]
    while todo:
        q = todo.pop()
        for x in _letters(dfa):
            t = dfa.step(q, x)
            if t not in seen:
                seen.add(t)
                todo.append(t)
    return seen


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(formulas(atoms=("a", "b", "c"), max_leaves=6), st.booleans())
def test_compiled_dfas_are_minimal_reachable_and_start_non_accepting(formula, exclusive):
    dfa = spec.compile(ast.to_string(formula), atoms=("a", "b", "c"), exclusive=exclusive).dfa
    assert dfa.initial == 0 and 0 not in dfa.accepting
    assert _reachable(dfa) == set(range(dfa.num_states))
    assert _moore_classes(dfa) == dfa.num_states


@pytest.mark.slow
def test_no_two_states_accept_the_same_short_traces():
    """Brute force on a handful of formulas: every pair of states is told apart by a
    trace of length < n (enough for an n-state DFA, n ≤ 6 here)."""
    for text in ("a U (b & X c)", "G(a -> X b)", "{(a ; b)*} & F c", "F a & F b", "a R (b | X c)"):
        dfa = spec.compile(text, atoms=("a", "b", "c")).dfa
        assert dfa.num_states <= 6
        words = [
            w for k in range(dfa.num_states) for w in itertools.product(dfa.letters(), repeat=k)
        ]

        def signature(q, words=words, dfa=dfa):
            out = []
            for w in words:
                s = q
                for x in w:
                    s = dfa.step(s, x)
                out.append(s in dfa.accepting)
            return tuple(out)

        sigs = [signature(q) for q in range(dfa.num_states)]
        assert len(set(sigs)) == dfa.num_states, text


# ----------------------------------------------------------------------------- known answers


@pytest.mark.parametrize(
    ("formula", "states"),
    [
        ("a", 3),
        ("!a", 3),
        ("true", 2),
        ("false", 1),
        ("X a", 4),
        ("WX a", 4),
        ("last", 3),
        ("F a", 2),
        ("G a", 3),
        ("GF a", 2),
        ("FG a", 2),  # on finite traces both say: the last step has a
        ("a U b", 3),
        ("a R b", 4),
        ("a W b", 4),
        ("F a & F b", 4),
        ("F(a & F b)", 3),
        ("{a ; b}", 4),
        ("{(!a)* ; a ; true*}", 2),
        ("{a*}", 3),
    ],
)
def test_state_counts(formula, states):
    assert spec.compile(formula).dfa.num_states == states


def test_x_versus_wx_at_the_end_of_a_trace():
    strong, weak = spec.compile("X a").dfa, spec.compile("WX a").dfa
    assert not strong.accepts([set()]) and weak.accepts([set()])
    assert not strong.accepts([set(), set()]) and not weak.accepts([set(), set()])
    assert strong.accepts([set(), {"a"}]) and weak.accepts([set(), {"a"}])


def test_g_on_length_one_traces_and_the_empty_trace():
    dfa = spec.compile("G a").dfa
    assert dfa.accepts([{"a"}]) and not dfa.accepts([set()])
    for text in ("G a", "true", "WX a", "a R b", "{a*}", "last"):
        task = spec.compile(text)
        assert not task.dfa.accepts([]), text
        assert 0 not in task.dfa.accepting, text


def test_last_holds_only_at_the_last_step():
    dfa = spec.compile("F(a & last)").dfa
    assert dfa.accepts([set(), {"a"}])
    assert not dfa.accepts([{"a"}, set()])


def test_regex_and_ltl_combine():
    dfa = spec.compile("{(!O1)* ; O1 ; true*} & G !OB", exclusive=True).dfa
    assert dfa.accepts([None, "O1"]) and not dfa.accepts([None, "O1", "OB"])
    assert dfa.num_states == 3


def test_atoms_argument_orders_the_alphabet_and_rejects_unknown_names():
    task = spec.compile("F b", atoms=["a", "b", "c"])
    assert task.atoms == ("a", "b", "c") == task.dfa.atoms
    assert spec.compile("F b & G a").atoms == ("b", "a")  # order of appearance
    with pytest.raises(UnknownNameError):
        spec.compile("F d", atoms=["a", "b"])


def test_two_atoms_in_one_label_under_exclusive_is_a_label_error():
    task = spec.compile("F(O1 & F O2)", atoms=["O1", "O2", "O3"], exclusive=True)
    with pytest.raises(LabelError):
        task.dfa.accepts([{"O1", "O2"}])
    with pytest.raises(LabelError):
        task.dfa.accepts(["O4"])
    assert task.dfa.accepts(["O1", None, "O2"])


def test_exclusive_mode_has_few_edges_per_state():
    atoms = [f"p{i}" for i in range(1, 9)]
    formula = " & ".join(f"F {p}" for p in atoms)
    dfa = spec.compile(formula, exclusive=True).dfa
    assert dfa.num_states == 2**8
    assert max(len(e) for e in dfa.edges) <= 9  # n + 1 letters, never 2^n


def test_state_limit_is_a_clear_error():
    formula = " & ".join(f"F p{i}" for i in range(10))
    with pytest.raises(StateLimitError, match="more than 100 states"):
        spec.compile(formula, max_states=100)


def test_descriptions_are_residual_formulas():
    dfa = spec.compile("F a & G !b").dfa
    assert dfa.descriptions[0] == "F a & G !b"
    after_a = dfa.step(0, {"a"})
    assert dfa.descriptions[after_a] == "G !b"
    assert dfa.descriptions[dfa.step(0, {"b"})] == "false"


@pytest.mark.parametrize(
    "formula, descriptions",
    [
        (
            "p1 U (p2 U (p3 U p4))",
            ("p1 U p2 U p3 U p4", "p2 U p3 U p4", "p3 U p4", "true", "false"),
        ),
        (
            "F(p1 & F(p2 & F(p3 & F p4)))",
            (
                "F (p1 & F (p2 & F (p3 & F p4)))",
                "F (p2 & F (p3 & F p4))",
                "F (p3 & F p4)",
                "F p4",
                "true",
            ),
        ),
    ],
    ids=["until chain", "ordered sequence"],
)
def test_chain_states_are_one_leaf(formula, descriptions):
    # the leaves imply one another (p2 U … -> p1 U p2 U …, F(p1 & F x) -> F x): each
    # state is the one leaf that decides, not a combination of the chain
    assert spec.compile(formula).dfa.descriptions == descriptions

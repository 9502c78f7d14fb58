"""The DFA class: checked construction, letters, runs, traps."""

from __future__ import annotations

import re

import pytest

from automata.dfa import DFA, fingerprint_key
from automata.errors import AutomatonError, LabelError, SpecError
from automata.guards import TRUE, Guard

A, B = Guard.atom("a"), Guard.atom("b")


def eventually_a() -> DFA:
    # 0 --a--> 1 (accepting, absorbing); 0 --!a--> 0
    return DFA(("a", "b"), False, (((A, 1), (~A, 0)), ((TRUE, 1),)), frozenset({1}))


def test_run_and_accept_follow_the_trace_convention():
    dfa = eventually_a()
    assert dfa.run([]) == [0]
    assert dfa.run([{"b"}, {"a", "b"}, set()]) == [0, 0, 1, 1]
    assert dfa.accepts([{"a"}])
    assert not dfa.accepts([{"b"}, None])
    assert not dfa.accepts([])  # the empty trace is never accepted
    assert dfa.step(0, "a") == 1 and dfa.step(0, ["b"]) == 0


def test_traps_are_states_that_cannot_reach_acceptance():
    # 0 --a--> 2 (trap), 0 --!a--> 1 (accepting, absorbing)
    dfa = DFA(("a",), False, (((A, 2), (~A, 1)), ((TRUE, 1),), ((TRUE, 2),)), frozenset({1}))
    assert dfa.traps == frozenset({2})


@pytest.mark.parametrize(
    ("edges", "message", "state", "edge"),
    [
        ((((A, 0),),), "state 0 is not complete: no edge for letter {}", 0, None),  # !a missing
        ((((A, 0), (TRUE, 0)),), "state 0 has two edges to state 0", 0, 1),
        ((((TRUE, 1),), ((A | B, 0), (B, 1))), "state 1 is not deterministic", 1, 1),
        ((((TRUE, 1),), ((A | B, 0), (B, 1))), "on letter {b}", 1, 1),
        ((((A, 0), (A & ~A, 1), (~A, 1)), ((TRUE, 1),)), "false on every letter", 0, 1),
        ((((TRUE, 3),),), "not a state", 0, 0),
        ((((Guard.atom("zz") | ~Guard.atom("zz"), 0),),), None, None, None),  # TRUE: fine
    ],
)
def test_inconsistent_edges_are_rejected(edges, message, state, edge):
    """The error names the state and the edge (its index in the row), for readers
    that map them to a line."""
    if message is None:
        DFA(("a", "b"), False, edges, frozenset())
        return
    with pytest.raises(AutomatonError, match=re.escape(message)) as info:
        DFA(("a", "b"), False, edges, frozenset())
    assert (info.value.state, info.value.edge) == (state, edge)


def test_guard_on_foreign_atom_is_rejected():
    z = Guard.atom("z")
    with pytest.raises(AutomatonError, match="not in"):
        DFA(("a",), False, (((z, 0), (~z, 0)),), frozenset())


def test_exclusive_letters_and_label_errors():
    dfa = DFA.from_table([{"a": 1, "b": 0, None: 0}, {"else": 1}], [1], ["a", "b"], exclusive=True)
    assert dfa.letters() == [frozenset(), frozenset({"a"}), frozenset({"b"})]
    assert dfa.accepts(["b", None, "a"])
    with pytest.raises(LabelError, match="exclusive"):
        dfa.accepts([{"a", "b"}])
    with pytest.raises(SpecError, match="unknown atom"):
        dfa.step(0, "c")
    with pytest.raises(LabelError, match="not the string"):
        dfa.run("ab")


def test_from_table_completes_with_a_sink_on_request():
    with pytest.raises(AutomatonError, match="no successor"):
        DFA.from_table([{frozenset({"a"}): 0}], [0], ["a"])
    dfa = DFA.from_table([{frozenset({"a"}): 0}], [0], ["a"], complete=True)
    assert dfa.num_states == 2 and dfa.step(0, set()) == 1 and dfa.traps == frozenset({1})
    with pytest.raises(AutomatonError, match="listed twice"):
        DFA.from_table([{"a": 0, A: 0, "else": 0}], [], ["a"])


def test_fingerprint_distinguishes_structure():
    one = eventually_a()
    other = DFA(("a", "b"), False, (((B, 1), (~B, 0)), ((TRUE, 1),)), frozenset({1}))
    assert fingerprint_key(one) == fingerprint_key(eventually_a())
    assert fingerprint_key(one) != fingerprint_key(other)


def test_dfa_is_frozen():
    with pytest.raises(AttributeError):
        eventually_a().initial = 1

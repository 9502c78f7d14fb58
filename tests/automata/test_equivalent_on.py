"""``automata.ops.equivalent_on``: two tasks are the same task on the traces an MDP makes.

The reference is brute force: every run of the MDP up to a length, its trace read
letter by letter with the reference semantics of ``_random_dfas`` (never the code
under test), and ``equivalent`` itself on an MDP that can make every trace.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from automata.dfa import DFA
from automata.guards import Guard
from automata.mdp import FiniteMDP
from automata.ops import equivalent, equivalent_on, intersection
from tests.automata._cases import EventTask
from tests.automata._random_dfas import all_letters, dfas, ref_step

ATOMS = ("p", "q")
MAX_LEN = 6

a, b = Guard.atom("a"), Guard.atom("b")
F_A = DFA.from_table([{a: 1, "else": 0}, {"else": 1}], [1], ["a", "b"])  # F a
NEVER_B = DFA.from_table([{b: 1, "else": 0}, {"else": 1}], [0], ["a", "b"])  # G !b (from q0)
F_A_SAFE = intersection(F_A, NEVER_B)  # F a & G !b
B_UNTIL = DFA.from_table(  # !b U a
    [{a: 1, b & ~a: 2, "else": 0}, {"else": 1}, {"else": 2}], [1], ["a", "b"]
)


def chain(labels: list[str | None], loop_last: bool = True) -> FiniteMDP:
    """One action: s0 -> s1 -> ... -> s_{n-1} (-> itself); labels as given, rho = s0."""
    n = len(labels)
    P = np.zeros((n, 1, n))
    for s in range(n - 1):
        P[s, 0, s + 1] = 1.0
    P[n - 1, 0, n - 1 if loop_last else 0] = 1.0
    return FiniteMDP.from_dense(P, [1.0] + [0.0] * (n - 1), labels, gamma=0.9)


# --------------------------------------------------------------------------- hand cases


def test_a_constraint_the_mdp_cannot_break_is_no_constraint() -> None:
    mdp = chain([None, None, "a"])  # b never holds
    assert equivalent(F_A, F_A_SAFE) is not None
    assert equivalent_on(mdp, F_A, F_A_SAFE) is None


def test_a_reachable_violation_is_the_witness() -> None:
    mdp = chain([None, "b", "a"])  # b before a: F a accepts, F a & G !b does not
    assert equivalent_on(mdp, F_A, F_A_SAFE) == [frozenset(), frozenset({"b"}), frozenset({"a"})]


def test_after_acceptance_is_compared_only_when_asked() -> None:
    # a, then b: "F a & G !b" and "!b U a" both accept at a; afterwards only the first fails
    mdp = chain(["a", "b"])
    assert equivalent_on(mdp, F_A_SAFE, B_UNTIL) is None
    assert equivalent_on(mdp, F_A_SAFE, B_UNTIL, absorbing=False) == [
        frozenset({"a"}),
        frozenset({"b"}),
    ]


def test_only_states_with_positive_initial_probability_start_a_trace() -> None:
    P = np.zeros((2, 1, 2))
    P[0, 0, 0] = P[1, 0, 1] = 1.0  # two self-loops; s1 (b) is never a start
    mdp = FiniteMDP.from_dense(P, [1.0, 0.0], [None, "b"], gamma=0.9)
    assert equivalent_on(mdp, NEVER_B, F_A) is not None  # G !b accepts [{}] and F a does not
    never_a = DFA.from_table([{a: 1, "else": 0}, {"else": 1}], [0], ["a", "b"])
    assert equivalent_on(mdp, NEVER_B, never_a) is None


def test_labels_are_read_through_each_tasks_labeling_map() -> None:
    mdp = chain([None, "door", "goal"])
    via_event = EventTask(F_A, {"goal": frozenset({"a"}), "door": frozenset()})
    ignore_door = EventTask(F_A_SAFE, {"goal": frozenset({"a"}), "door": frozenset()})
    door_is_b = EventTask(F_A_SAFE, {"goal": frozenset({"a"}), "door": frozenset({"b"})})
    assert equivalent_on(mdp, via_event, ignore_door) is None
    assert equivalent_on(mdp, via_event, door_is_b) == [
        frozenset(),
        frozenset({"door"}),
        frozenset({"goal"}),
    ]


def test_unknown_labels_follow_the_products_policy() -> None:
    mdp = chain([None, "c", "a"])
    with pytest.raises(Exception, match="MDP state 1"):
        equivalent_on(mdp, F_A, F_A_SAFE)
    with pytest.warns(UserWarning, match="'c'"):
        assert equivalent_on(mdp, F_A, F_A_SAFE, unknown_labels="warn") is None
    with pytest.raises(ValueError, match="unknown_labels"):
        equivalent_on(mdp, F_A, F_A_SAFE, unknown_labels="drop")  # type: ignore[arg-type]  # not a policy, on purpose


# --------------------------------------------------------------------------- brute force


@st.composite
def mdps(draw: st.DrawFn, exclusive: bool) -> FiniteMDP:
    """A tiny MDP: 1-4 states, 1-2 actions, random supports, labels over ATOMS."""
    S = draw(st.integers(1, 4))
    A = draw(st.integers(1, 2))
    P = np.zeros((S, A, S))
    for s in range(S):
        for act in range(A):
            support = draw(st.lists(st.integers(0, S - 1), min_size=1, max_size=S, unique=True))
            P[s, act, support] = 1.0 / len(support)
    letters = all_letters(ATOMS, exclusive)
    labels = [sorted(letters[draw(st.integers(0, len(letters) - 1))]) for _ in range(S)]
    starts = draw(st.lists(st.integers(0, S - 1), min_size=1, max_size=S, unique=True))
    rho = np.zeros(S)
    rho[starts] = 1.0 / len(starts)
    return FiniteMDP.from_dense(P, rho, labels, gamma=0.9)


def brute_disagreements(
    mdp: FiniteMDP, x: DFA, y: DFA, absorbing: bool, max_len: int
) -> set[tuple[frozenset[str], ...]]:
    """Every trace of a run of length <= max_len on which exactly one DFA accepts."""
    dense = mdp.to_dense()
    found: set[tuple[frozenset[str], ...]] = set()
    # a run: (last MDP state, trace, state of x, state of y, stopped)
    level: list[tuple[int, tuple[frozenset[str], ...], int | None, int | None]] = []
    for s0 in np.flatnonzero(mdp.initial > 0):
        lab = mdp.labels[s0]
        level.append((int(s0), (lab,), ref_step(x, x.initial, lab), ref_step(y, y.initial, lab)))
    for _ in range(max_len):
        nxt = []
        for s, trace, p, q in level:
            in_x, in_y = p in x.accepting, q in y.accepting
            if in_x != in_y:
                found.add(trace)
            if absorbing and (in_x or in_y):
                continue
            for t in np.flatnonzero(dense[s].sum(axis=0) > 0):
                lab = mdp.labels[t]
                nxt.append((int(t), (*trace, lab), ref_step(x, p, lab), ref_step(y, q, lab)))
        level = nxt
    return found


@pytest.mark.slow
@settings(max_examples=150, deadline=None)
@given(data=st.data(), exclusive=st.booleans(), absorbing=st.booleans())
def test_agrees_with_enumerating_every_run(
    data: st.DataObject, exclusive: bool, absorbing: bool
) -> None:
    mdp = data.draw(mdps(exclusive))
    x = data.draw(dfas(atoms=ATOMS, exclusive=exclusive, max_states=3))
    y = data.draw(dfas(atoms=ATOMS, exclusive=exclusive, max_states=3))
    found = brute_disagreements(mdp, x, y, absorbing, MAX_LEN)
    witness = equivalent_on(mdp, x, y, absorbing=absorbing)
    if witness is None:
        assert not found
    else:
        assert len(witness) <= MAX_LEN or not found
        if len(witness) <= MAX_LEN:
            assert tuple(witness) in found  # a real run, on which the two disagree
        assert all(len(witness) <= len(t) for t in found)  # and a shortest one


@settings(max_examples=100, deadline=None)
@given(x=dfas(atoms=ATOMS, exclusive=False), y=dfas(atoms=ATOMS, exclusive=False))
def test_on_an_mdp_that_makes_every_trace_it_is_equivalence(x: DFA, y: DFA) -> None:
    letters = all_letters(ATOMS, exclusive=False)
    n = len(letters)
    P = np.full((n, 1, n), 1.0 / n)  # every state reaches every letter
    mdp = FiniteMDP.from_dense(P, np.full(n, 1.0 / n), [sorted(x) for x in letters], gamma=0.9)
    expected = equivalent(x, y)
    witness = equivalent_on(mdp, x, y, absorbing=False)
    assert (witness is None) == (expected is None)
    if witness is not None:
        assert expected is not None
        assert len(witness) == len(expected)  # both shortest
        assert x.accepts(witness) != y.accepts(witness)

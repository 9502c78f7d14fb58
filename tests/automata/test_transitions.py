"""The shared transition diagram: hash-consing, minimization and numbering against
automata.minimize on random DFAs, and the DFA whose rows it writes out on first use."""

from __future__ import annotations

import pickle
from dataclasses import FrozenInstanceError

import pytest
from hypothesis import given, settings

from automata import transitions
from automata.dfa import DFA
from automata.guards import Guard
from automata.minimize import minimize, reachable_states
from automata.transitions import Diagram, DiagramFull, SharedRows, minimal_rows
from tests.automata._random_dfas import dfas


def test_nodes_are_reduced_and_hash_consed_up_to_the_limit() -> None:
    diagram = Diagram(max_nodes=2)
    assert diagram.mk(0, ~3, ~3) == ~3  # both branches agree: no node
    a = diagram.mk(0, ~1, ~2)
    assert diagram.mk(0, ~1, ~2) == a and len(diagram) == 1
    b = diagram.mk(1, a, ~2)
    assert (diagram.var[b], diagram.lo[b], diagram.hi[b]) == (1, a, ~2)
    with pytest.raises(DiagramFull):
        diagram.mk(1, ~2, a)
    assert len(diagram) == 2


def _masks(letter: frozenset[str], atoms: tuple[str, ...]) -> int:
    return sum(1 << i for i, a in enumerate(atoms) if a in letter)


def _as_diagram(dfa: DFA) -> tuple[Diagram, list[int], list[int]]:
    """``dfa``'s reachable states (breadth-first, the initial one first) as roots of
    one diagram whose leaf payloads are those states' numbers."""
    states = reachable_states(dfa)
    number = {q: i for i, q in enumerate(states)}
    atoms = dfa.atoms
    by_mask = {_masks(x, atoms): x for x in dfa.letters()}
    diagram = Diagram(max_nodes=1 << 20)

    def build(q: int, v: int, mask: int) -> int:  # the highest atom on top
        if v < 0:
            return ~number[dfa.step(q, by_mask[mask])]
        return diagram.mk(v, build(q, v - 1, mask), build(q, v - 1, mask | 1 << v))

    return diagram, [build(q, len(atoms) - 1, 0) for q in states], states


@pytest.mark.parametrize("in_numpy", [False, True])
@settings(max_examples=150, deadline=None)
@given(dfa=dfas(exclusive=False, max_states=6, any_initial=True))
def test_minimal_rows_number_and_merge_as_minimize_does(dfa: DFA, in_numpy: bool) -> None:
    diagram, roots, states = _as_diagram(dfa)
    with pytest.MonkeyPatch.context() as patch:  # the rounds in numpy, or in Python
        patch.setattr(transitions, "MOORE_IN_NUMPY", 0 if in_numpy else 1 << 30)
        rows, accepting, traps, origins = minimal_rows(
            dfa.atoms, diagram, roots, lambda x: x, [q in dfa.accepting for q in states]
        )
    shared = DFA._unchecked(dfa.atoms, False, rows, accepting, 0, None, traps)
    reference = minimize(dfa)
    assert shared.edges == reference.edges  # the same states, numbering and guards
    assert shared.accepting == reference.accepting
    assert traps == reference.traps
    for q, origin in enumerate(origins):  # each state stands for the first of its block
        assert origin == min(o for o in range(len(states)) if _same(dfa, states[o], states[origin]))
        assert (states[origin] in dfa.accepting) == (q in accepting)


def _same(dfa: DFA, p: int, q: int) -> bool:
    """Whether states ``p`` and ``q`` accept the same words (pairs explored to a fixpoint)."""
    seen, stack = {(p, q)}, [(p, q)]
    while stack:
        x, y = stack.pop()
        if (x in dfa.accepting) != (y in dfa.accepting):
            return False
        for letter in dfa.letters():
            pair = (dfa.step(x, letter), dfa.step(y, letter))
            if pair not in seen:
                seen.add(pair)
                stack.append(pair)
    return True


@settings(max_examples=100, deadline=None)
@given(dfas(exclusive=False, max_states=6, any_initial=True))
def test_a_row_a_step_and_the_targets_agree_on_every_letter(dfa: DFA) -> None:
    diagram, roots, states = _as_diagram(dfa)
    rows, _, _, _ = minimal_rows(
        dfa.atoms, diagram, roots, lambda x: x, [q in dfa.accepting for q in states]
    )
    for q in range(rows.num_states):
        row = rows.row(q)
        assert [t for _, t in row] == sorted({t for _, t in row})
        assert rows.targets(q) == tuple(t for _, t in row)
        for letter in dfa.letters():
            (by_guard,) = [t for g, t in row if g.evaluate(letter)]
            assert rows.step(q, letter) == by_guard


def _lazy_dfa() -> tuple[DFA, DFA]:
    """One DFA with rows from a diagram, and the same with its edges given."""
    a = Guard.atom("a")
    eager = DFA(("a",), False, (((~a, 0), (a, 1)), ((a | ~a, 1),)), {1}, 0, ("wait", "done"))
    diagram = Diagram(max_nodes=8)
    roots = [diagram.mk(0, ~0, ~1), ~1]
    rows, accepting, traps, _ = minimal_rows(("a",), diagram, roots, lambda x: x, [False, True])
    assert isinstance(rows, SharedRows)
    lazy = DFA._unchecked(("a",), False, rows, accepting, 0, lambda: ("wait", "done"), traps)
    return lazy, eager


def test_a_dfa_with_rows_elsewhere_is_the_same_value() -> None:
    lazy, eager = _lazy_dfa()
    assert lazy.num_states == 2 and lazy.step(0, {"a"}) == 1 and lazy.targets(0) == (0, 1)
    assert lazy == eager and hash(lazy) == hash(eager) and repr(lazy) == repr(eager)
    assert lazy.descriptions == ("wait", "done") and lazy.traps == frozenset()
    again = pickle.loads(pickle.dumps(_lazy_dfa()[0]))
    assert again == eager and again.descriptions == eager.descriptions
    with pytest.raises(FrozenInstanceError):
        lazy.initial = 1  # type: ignore[misc]
    assert lazy != _lazy_dfa()[0].with_descriptions(None)  # the descriptions count

"""Dropping conjuncts of a task (spec.edit): the seed's incomplete task, and the errors."""

from __future__ import annotations

import pytest

from automata import ops
from automata.errors import SpecError
from spec import ast
from spec.compile import compile, loads
from spec.edit import conjuncts, drop_conjunct, drop_diff, without
from spec.parse import parse

SEED = """
exclusive atoms O1 O2 O3 OB
let safe = G !OB
task complete = F(O1 & F(O2 & F O3)) & safe
label lava -> OB
"""


def test_conjuncts_flatten_left_to_right() -> None:
    f = parse("(a & b) & (c & F d)")
    assert [ast.to_string(c) for c in conjuncts(f)] == ["a", "b", "c", "F d"]
    assert conjuncts(parse("a | b")) == [parse("a | b")]
    assert without(f, parse("b & c")) == parse("a & F d")


def test_dropping_never_ob_gives_the_seeds_incomplete_task() -> None:
    complete = loads(SEED)["complete"]
    incomplete, change = drop_diff(complete, "G !OB")
    reference = compile("F(O1 & F(O2 & F O3))", atoms=("O1", "O2", "O3", "OB"), exclusive=True)
    assert ops.equivalent(incomplete.dfa, reference.dfa) is None
    assert incomplete.exclusive and incomplete.atoms == complete.atoms
    assert incomplete.letter(["lava"]) == frozenset({"OB"})  # labeling kept
    assert (change.states_a, change.states_b) == (5, 4)
    assert change.relation == "a ⊂ b" and change.only_a is None
    # the witness is newly allowed, and no shorter one exists (O1, O2, O3 plus one OB)
    assert incomplete.dfa.accepts(change.only_b) and not complete.dfa.accepts(change.only_b)
    assert len(change.only_b) == 4 and frozenset({"OB"}) in change.only_b


def test_drop_by_position_and_by_tree_agree() -> None:
    complete = loads(SEED)["complete"]
    by_text = drop_conjunct(complete, "G !OB")
    by_pos = drop_conjunct(complete, 2)
    by_tree = drop_conjunct(complete, parse("G !OB"))
    assert by_text.dfa == by_pos.dfa == by_tree.dfa
    first = drop_conjunct(complete, 1)
    assert ops.equivalent(first.dfa, compile("G !OB", atoms=complete.atoms,
                                             exclusive=True).dfa) is None


@pytest.mark.parametrize(("conjunct", "words"), [
    ("G O1", "is not a conjunct"),
    ("F(O1 & F(O2 & F O3)) & G !OB", "leaves no formula"),
    (3, "there is no conjunct 3"),
    ("G !O9", "O9"),
    (2.5, "not float"),
], ids=["not-a-conjunct", "nothing-left", "bad-position", "unknown-atom", "bad-type"])
def test_drop_errors(conjunct: object, words: str) -> None:
    complete = loads(SEED)["complete"]
    with pytest.raises(SpecError, match=words):
        drop_conjunct(complete, conjunct)  # type: ignore[arg-type]

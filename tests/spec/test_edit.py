"""Dropping conjuncts of a task (spec.edit): the seed's incomplete task, and the errors."""

from __future__ import annotations

import dataclasses
from collections import Counter
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from automata import ops
from automata.errors import SpecError
from spec import ast
from spec.compile import compile, compile_formula, load, loads
from spec.edit import conjuncts, drop_conjunct, drop_diff, replace_with_true, without
from spec.parse import parse, parse_file
from tests.spec.strategies import formulas

SEED_FILE = Path(__file__).parents[2] / "examples" / "tasks" / "temporal_gridworld.task"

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
    assert change.only_b is not None
    assert incomplete.dfa.accepts(change.only_b) and not complete.dfa.accepts(change.only_b)
    assert len(change.only_b) == 4 and frozenset({"OB"}) in change.only_b


def test_drop_by_position_and_by_tree_agree() -> None:
    complete = loads(SEED)["complete"]
    by_text = drop_conjunct(complete, "G !OB")
    by_pos = drop_conjunct(complete, 2)
    by_tree = drop_conjunct(complete, parse("G !OB"))
    assert by_text.dfa == by_pos.dfa == by_tree.dfa
    first = drop_conjunct(complete, 1)
    assert (
        ops.equivalent(first.dfa, compile("G !OB", atoms=complete.atoms, exclusive=True).dfa)
        is None
    )


@pytest.mark.parametrize(
    ("conjunct", "words"),
    [
        ("G O1", "does not occur"),
        ("F(O1 & F(O2 & F O3)) & G !OB", "leaves no formula"),
        (3, "there is no conjunct 3"),
        ("G !O9", "O9"),
        (2.5, "not float"),
    ],
    ids=["not-a-conjunct", "nothing-left", "bad-position", "unknown-atom", "bad-type"],
)
def test_drop_errors(conjunct: object, words: str) -> None:
    complete = loads(SEED)["complete"]
    with pytest.raises(SpecError, match=words):
        drop_conjunct(complete, conjunct)  # type: ignore[arg-type]


def test_dropping_safety_inside_the_untils_gives_the_seeds_incomplete_task() -> None:
    tasks = load(SEED_FILE)
    definitions = {d.name: d.formula for d in parse_file(SEED_FILE.read_text()).definitions}
    edited, change = drop_diff(tasks["complete_lenient"], "safe", definitions=definitions)
    assert ops.equivalent(edited.dfa, tasks["incomplete"].dfa) is None
    assert edited.source == "F (O1 & F (O2 & F O3))"
    assert change.relation == "a ⊂ b"
    # the seed's complete task also fails on early O2/O3: dropping safety keeps that
    strict, change = drop_diff(tasks["complete"], "!OB")
    assert strict.source == "(!O2 & !O3) U (O1 & (!O3 U (O2 & F O3)))"
    assert change.only_a is None and change.only_b is not None
    assert frozenset({"OB"}) in change.only_b
    assert not ops.includes(strict.dfa, tasks["incomplete"].dfa)  # early O2 still fails


def test_replace_with_true_folds_constants() -> None:
    cases = {
        ("a U b", "a"): "F b",
        ("a & b & c", "a & c"): "b",
        ("G (a -> b)", "a"): "G b",
        ("!a | X b", "a"): "X b",
        ("a W b", "a"): "true",
        ("{a ; b*}", "b"): "{a ; true*}",
    }
    for (text, part), expected in cases.items():
        new, count = replace_with_true(parse(text), parse(part))
        assert count >= 1, (text, part)
        assert ast.to_string(new) == expected, (text, part)
    assert replace_with_true(parse("F a"), parse("b")) == (parse("F a"), 0)


def _substitute(node: object, part: ast.Formula) -> object:
    """Reference substitution by true, without any folding, of the occurrences that
    ``replace_with_true`` documents: a sub-tree equal to ``part`` and, when ``part`` is a
    conjunction, conjuncts of a conjunction that include ``part``'s as a multiset
    (``b & a`` and ``a & (b & c)`` hold ``a & b``)."""
    if node == part:
        return ast.Const(True)
    wanted = Counter(conjuncts(part))
    if isinstance(node, ast.And) and len(conjuncts(part)) > 1:
        have = Counter(conjuncts(node))
        if not wanted - have:  # every conjunct of part is there, as often
            rest = list((have - wanted).elements())
            if not rest:
                return ast.Const(True)
            conjunction = rest[0]
            for other in rest[1:]:
                conjunction = ast.And(conjunction, other)
            return _substitute(conjunction, part)
    if not dataclasses.is_dataclass(node) or isinstance(node, type):
        return node
    changes = {
        f.name: _substitute(getattr(node, f.name), part)
        for f in dataclasses.fields(node)
        if dataclasses.is_dataclass(getattr(node, f.name))
    }
    return dataclasses.replace(node, **changes) if changes else node


def _subtrees(node: object) -> list[ast.Formula]:
    found = [node] if isinstance(node, ast.Formula) else []
    if dataclasses.is_dataclass(node) and not isinstance(node, type):
        for f in dataclasses.fields(node):
            found += _subtrees(getattr(node, f.name))
    return found


@pytest.mark.slow
@settings(max_examples=40, deadline=None)
@given(data=st.data())
def test_folding_keeps_the_language_of_plain_substitution(data: st.DataObject) -> None:
    f = data.draw(formulas(("a", "b"), max_leaves=6))
    part = data.draw(st.sampled_from(_subtrees(f)))
    folded, count = replace_with_true(f, part)
    assert count >= 1
    plain = _substitute(f, part)
    assert isinstance(plain, ast.Formula)
    atoms = ("a", "b")
    assert ops.equivalent(compile_formula(folded, atoms), compile_formula(plain, atoms)) is None


def _atom_names(parts: list[ast.Formula]) -> list[str]:
    """The names of ``parts``, each of which must be an atom."""
    names = []
    for p in parts:
        assert isinstance(p, ast.Atom), p
        names.append(p.name)
    return names


def test_edits_of_a_conjunction_of_two_thousand_atoms() -> None:
    """A chain of 1 999 & is as deep: conjuncts, without and replace_with_true walk it
    without running out of frames (issue 14)."""
    names = [f"p{i}" for i in range(2_000)]
    formula = parse(" & ".join(names))
    parts = conjuncts(formula)
    assert _atom_names(parts) == names
    smaller = without(formula, ast.Atom("p7"))
    assert _atom_names(conjuncts(smaller)) == names[:7] + names[8:]
    replaced, count = replace_with_true(formula, ast.Atom("p1999"))
    assert count == 1
    assert _atom_names(conjuncts(replaced)) == names[:-1]

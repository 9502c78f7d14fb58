"""The DFA files and the task language's atom names: quoted atoms ("door open")
round-trip through JSON and HOA; wide exclusive alphabets are written in linear size."""

from __future__ import annotations

import json
import math
from typing import Literal

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import spec
from automata import ops
from automata.dfa import DFA
from automata.errors import FormatError
from automata.formats import from_hoa, from_json, to_hoa, to_json
from automata.guards import TRUE, Guard
from tests.automata._random_dfas import all_letters, dfas, language

# What the task language accepts in quotes: anything non-empty without '"' or a line
# break; the sampled ones look like the formats' own syntax.
TRICKY = ["door open", "true", "false", "t", "f", "0", "a\\b", "x & y", "!z", "@a", "é", " "]
OPERATORS = ["~", "!", "|", "||", "&", "&&", "(", ")"]  # quoted atoms spelled as operators
atom_names = st.one_of(
    st.sampled_from(TRICKY + OPERATORS),
    st.text(st.characters(exclude_characters='"\n', exclude_categories=["Cs"]), min_size=1),
)


@st.composite
def dfas_over_quoted_atoms(draw: st.DrawFn) -> DFA:
    atoms = tuple(draw(st.lists(atom_names, min_size=1, max_size=3, unique=True)))
    return draw(dfas(atoms=atoms, max_states=4))


@settings(max_examples=60, deadline=None)
@given(d=dfas_over_quoted_atoms(), style=st.sampled_from(["formula", "cubes"]))
def test_quoted_atoms_round_trip_through_json(d: DFA, style: Literal["formula", "cubes"]) -> None:
    text = to_json(d, guards=style)
    assert from_json(text) == d
    assert json.loads(text)["atoms"] == list(d.atoms)


@settings(max_examples=60, deadline=None)
@given(d=dfas_over_quoted_atoms())
def test_quoted_atoms_round_trip_through_hoa(d: DFA) -> None:
    assert from_hoa(to_hoa(d)) == d


def test_json_guards_quote_the_names_that_need_it() -> None:
    door = Guard.atom("door open")
    d = DFA(("door open", "O1"), True, (((door, 1), (~door, 0)), ((TRUE, 1),)), frozenset({1}))
    doc = json.loads(to_json(d))
    assert [e["guard"] for e in doc["states"][0]["edges"]] == ['"door open"', '!"door open"']
    doc["states"][0]["edges"][1]["guard"] = '!"door open" | "O1" & !O1'  # quoting is optional
    assert from_json(json.dumps(doc)) == d


def test_quoted_atoms_spelled_as_operators_are_atoms() -> None:
    # '!"~" | !"|"' was read as '!' '~' … and failed: a quoted "~" has the text of an
    # operator, and the guard parser compared texts, not kinds
    atoms = tuple(OPERATORS)
    g = Guard.atom("~") & ~Guard.atom("|") | Guard.atom("(") & Guard.atom("&&")
    d = DFA(atoms, False, (((g, 1), (~g, 0)), ((TRUE, 1),)), frozenset({1}))
    assert from_json(to_json(d, guards="formula")) == d
    doc = json.loads(to_json(d))
    doc["states"][0]["edges"][0]["guard"] = '("~" & !"|") || ("(" && "&&")'
    assert from_json(json.dumps(doc)) == d


def test_a_task_with_quoted_atoms_is_saved_and_read_back() -> None:
    task = spec.loads('task t = F "door open" & G !"x & y"\n')["t"]
    assert from_json(to_json(task.dfa)) == task.dfa
    assert ops.equivalent(from_hoa(to_hoa(task.dfa)), task.dfa) is None


@pytest.mark.parametrize(
    ("reader", "text"),
    [
        (from_json, '"x & y"'),
        (from_json, '"door open'),
    ],
)
def test_a_guard_naming_an_unknown_or_unclosed_quoted_atom_is_located(reader, text) -> None:
    d = DFA(("door open",), False, (((TRUE, 1),), ((TRUE, 1),)), frozenset({1}))
    doc = json.loads(to_json(d))
    doc["states"][0]["edges"][0]["guard"] = text
    with pytest.raises(FormatError, match="column 1"):
        reader(json.dumps(doc))


def test_hoa_names_with_quotes_or_line_breaks_are_refused() -> None:
    text = to_hoa(DFA(("a",), False, (((TRUE, 1),), ((TRUE, 1),)), frozenset({1})))
    for bad in ('"a\\"b"', '"a\nb"', '""'):
        with pytest.raises(FormatError, match="not an atom name"):
            from_hoa(text.replace('"a"', bad, 1))


# --------------------------------------------------------------------------- wide


def wide(n: int) -> DFA:
    """``F(a0 & F a1) & G !b`` over ``n`` exclusive atoms (the rest distractors), with
    the small guards a compiler gives it."""
    atoms = tuple(f"w{n}_{i}" for i in range(n))
    a0, a1, b = (Guard.atom(atoms[i]) for i in range(3))
    rows = (
        ((a0, 1), (b, 3), (~a0 & ~b, 0)),
        ((a1, 2), (b, 3), (~a1 & ~b, 1)),
        ((TRUE, 2),),
        ((TRUE, 3),),
    )
    return DFA(atoms, True, rows, frozenset({2}))


def test_hoa_of_a_wide_exclusive_alphabet_grows_as_n_log_n() -> None:
    """Counted, not timed: the text of n atoms (their names, the at-most-one alias,
    the labels) stays within a constant times n log n symbols, and doubling n about
    doubles it. Sums of products of the letters made it n² (ratio 4), and took
    minutes at 1 000 atoms."""
    sizes = {}
    for n in (32, 64, 128, 256):
        text = to_hoa(wide(n))
        body = text.split("--BODY--")[1]
        header_aps = sum(len(f' "w{n}_{i}"') for i in range(n))
        sizes[n] = len(text) - header_aps
        assert len(body) < 40 * n  # labels: each edge names its atoms or the others
        assert sizes[n] < 20 * n * math.log2(n)
    for n in (32, 64, 128):
        assert sizes[2 * n] / sizes[n] < 2.4


@pytest.mark.parametrize("n", [2, 3, 4])
def test_a_reader_that_ignores_exclusive_sees_the_same_language(n: int) -> None:
    """Without ``todirl-exclusive`` the labels still hold only on letters of at most
    one atom: the DFA over all subsets rejects every other letter, like the reference
    semantics of an exclusive DFA (a letter of two atoms sends it to a sink)."""
    if n >= 3:
        d = wide(n)
    else:
        u = Guard.atom("u")
        d = DFA(("u", "v"), True, (((u, 1), (~u, 0)), ((TRUE, 1),)), frozenset({1}))
    text = to_hoa(d).replace(" todirl-exclusive", "")
    foreign = from_hoa(text)
    assert not foreign.exclusive
    letters = all_letters(d.atoms, exclusive=False)
    assert language(foreign, letters, 3) == language(d, letters, 3)


@settings(max_examples=40, deadline=None)
@given(d=dfas(exclusive=True, atoms=("p", "q", "r", "s"), max_states=4))
def test_exclusive_hoa_reads_back_exactly(d: DFA) -> None:
    assert from_hoa(to_hoa(d)) == d
    assert ops.equivalent(from_hoa(to_hoa(d, alive="alive")), d) is None

"""JSON, HOA and networkx: exact round trips, foreign HOA input, and readable load errors."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
import tracemalloc
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any, Literal

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from automata import ops
from automata._boolexpr import Token, parse
from automata.dfa import DFA
from automata.errors import FormatError, SpecError
from automata.formats import (
    from_hoa,
    from_json,
    from_networkx,
    load,
    to_hoa,
    to_json,
    to_networkx,
)
from automata.guards import FALSE, TRUE, Guard
from tests.automata._random_dfas import all_letters, dfas, language

_CONST = {"true": TRUE, "false": FALSE}


def _resolve(tok: Token) -> Guard:
    return _CONST[tok.text] if tok.text in _CONST else Guard.atom(tok.text)


@st.composite
def described_dfas(draw: st.DrawFn) -> DFA:
    d = draw(dfas(max_states=5))
    if draw(st.booleans()):
        texts = st.text(alphabet='ab "\\\n{}é&|', max_size=6)
        d = d.with_descriptions([draw(texts) for _ in range(d.num_states)])
    return d


@settings(max_examples=80, deadline=None)
@given(d=described_dfas(), style=st.sampled_from(["formula", "cubes"]))
def test_json_round_trip_is_exact(d: DFA, style: Literal["formula", "cubes"]) -> None:
    text = to_json(d, guards=style)
    assert from_json(text) == d
    assert json.loads(text)["format"] == "todirl-dfa"


@settings(max_examples=80, deadline=None)
@given(d=described_dfas())
def test_hoa_round_trip_is_exact(d: DFA) -> None:
    back = from_hoa(to_hoa(d, name="random"))
    assert back == d
    assert back.descriptions == d.descriptions


@settings(max_examples=40, deadline=None)
@given(d=dfas(max_states=5))
def test_networkx_round_trip_and_attributes(d: DFA) -> None:
    g = to_networkx(d)
    assert from_networkx(g) == d
    assert g.number_of_nodes() == d.num_states
    assert g.number_of_edges() == d.num_edges
    for q in range(d.num_states):
        assert g.nodes[q]["accepting"] == (q in d.accepting)
        assert g.nodes[q]["initial"] == (q == d.initial)
        assert g.nodes[q]["trap"] == (q in d.traps)
    for q, t, data in g.edges(data=True):
        assert data["guard_obj"] is d.guard(q, t)
        # the readable string means the same as the guard on every letter
        readable = parse(data["guard"], _resolve)
        for x in all_letters(d.atoms, d.exclusive):
            assert readable.evaluate(x) == data["guard_obj"].evaluate(x)


def test_hoa_of_an_exclusive_dfa_is_deterministic_for_tools_that_ignore_the_header() -> None:
    o1 = Guard.atom("O1")
    # guards written loosely (TRUE outside care) on purpose
    d = DFA(("O1", "O2"), True, (((o1, 1), (~o1, 0)), ((TRUE, 1),)), frozenset({1}))
    text = to_hoa(d)
    assert " todirl-exclusive" in text
    plain = from_hoa(text.replace(" todirl-exclusive", ""))
    assert not plain.exclusive
    # same language on all 2^AP letters: a letter with both atoms is rejected
    assert not plain.accepts([{"O1", "O2"}])
    assert plain.accepts([set(), {"O1"}])
    back = from_hoa(text)
    assert back.exclusive and ops.equivalent(back, d) is None
    assert all((g & d.care) is back.guard(q, t) for q in range(2) for g, t in d.edges[q])


SPOT_TRANSITION_BASED = """HOA: v1
name: "F(a & X b)"
States: 2
Start: 0
AP: 2 "a" "b"
acc-name: Buchi
Acceptance: 1 Inf(0)
properties: trans-labels explicit-labels trans-acc deterministic
--BODY--
State: 0
[!0] 0
[0] 1
State: 1
[0&1] 1 {0}
[!0&1] 0 {0}
[0&!1] 1
[!0&!1] 0
--END--
"""


def test_hoa_transition_based_acceptance_means_the_last_edge_is_marked() -> None:
    d = from_hoa(SPOT_TRANSITION_BASED)
    assert d.atoms == ("a", "b")
    letters = all_letters(("a", "b"), False)
    lang = language(d, letters, 4)
    for trace, accepted in lang.items():
        # accepted iff the last two letters are a then b
        expected = len(trace) >= 2 and "a" in trace[-2] and "b" in trace[-1]
        assert accepted == expected, trace


INCOMPLETE_WITH_EXTRAS = """HOA: v1 /* a comment */
States: 3
Start: 0
AP: 2 "O1" "O2"
Alias: @one 0 & !1
Alias: @two !0 & 1
acc-name: Buchi
Acceptance: 1 Inf(0)
tool: "hand" "1.0"
--BODY--
State: 0 "waiting"
[@one] 1
[!0 & !1] 0
State: [!1] 1
[0] 1
[!0] 2
State: 2 {0}
[t] 2
--END--
"""


def test_hoa_incomplete_aliases_state_labels_comments() -> None:
    d = from_hoa(INCOMPLETE_WITH_EXTRAS, file="x.hoa")
    assert d.num_states == 4  # a rejecting sink was added for the missing letters
    assert d.descriptions == ("waiting", "", "", "")
    assert d.accepts([{"O1"}, set()])  # 0 -O1-> 1 -(!O2 & t)-> 2
    assert not d.accepts([{"O2"}])  # no edge: sink
    assert not d.accepts([{"O1"}, {"O2"}])  # state label !1 blocks both edges: sink
    assert d.traps == frozenset({3})


def test_hoa_accepting_start_state_is_split_off() -> None:
    text = """HOA: v1
States: 1
Start: 0
AP: 1 "a"
Acceptance: 1 Inf(0)
--BODY--
State: 0 {0}
[t] 0
--END--
"""
    d = from_hoa(text)
    assert not d.accepts([]) and d.accepts([set()]) and d.accepts([{"a"}, {"a"}])
    assert d.initial not in d.accepting
    assert ops.equivalent(d, ops.universal(("a",))) is None


HOA_OK = """HOA: v1
States: 2
Start: 0
AP: 1 "a"
Acceptance: 1 Inf(0)
--BODY--
State: 0
[0] 1
[!0] 0
State: 1 {0}
[t] 1
--END--
"""


def _edit(old: str, new: str) -> str:
    assert old in HOA_OK
    return HOA_OK.replace(old, new)


HOA_ERRORS = [
    ("not-hoa", "hello", 1, "starts with 'HOA: v1'"),
    ("version", _edit("HOA: v1", "HOA: v2"), 1, "version v1"),
    ("two-starts", _edit("Start: 0", "Start: 0\nStart: 1"), 4, "one initial state"),
    ("conj-start", _edit("Start: 0", "Start: 0 & 1"), 3, "one state"),
    ("ap-count", _edit('AP: 1 "a"', 'AP: 2 "a"'), 4, "announces 2"),
    (
        "acceptance",
        _edit("Acceptance: 1 Inf(0)", "Acceptance: 2 Inf(0) & Inf(1)"),
        5,
        "unsupported acceptance",
    ),
    ("no-acceptance", _edit("Acceptance: 1 Inf(0)\n", ""), 5, "missing 'Acceptance:'"),
    ("unknown-upper", _edit("--BODY--", "Foo: 1\n--BODY--"), 6, "unknown header 'Foo'"),
    ("bad-ap-index", _edit("[0] 1", "[3] 1"), 8, "AP index 3"),
    ("bad-label", _edit("[0] 1", "[0 &] 1"), 8, "bad label"),
    ("unclosed-label", _edit("[0] 1", "[0 1"), 8, "not closed"),
    ("target-range", _edit("[0] 1", "[0] 7"), 8, "out of range"),
    ("nondeterministic", _edit("[!0] 0", "[t] 0"), 9, "not deterministic"),
    ("implicit", _edit("[t] 1", "1"), 11, "implicit labels"),
    ("alternation", _edit("[0] 1", "[0] 1&0"), 8, "alternating"),
    ("acc-set", _edit("State: 1 {0}", "State: 1 {3}"), 10, "set 3"),
    ("twice", _edit("State: 1 {0}", "State: 0"), 10, "defined twice"),
    ("no-end", _edit("--END--\n", ""), 11, "missing --END--"),
    ("garbage", _edit("[!0] 0", "[!0] 0 $"), 9, "unexpected text"),
]


@pytest.mark.parametrize(
    ("text", "line", "words"), [r[1:] for r in HOA_ERRORS], ids=[r[0] for r in HOA_ERRORS]
)
def test_hoa_errors_name_the_problem_and_the_line(text: str, line: int, words: str) -> None:
    with pytest.raises(FormatError) as info:
        from_hoa(text, file="bad.hoa")
    err = info.value
    assert isinstance(err, SpecError)
    assert words in str(err)
    assert err.line == line
    assert str(err).startswith("bad.hoa, line")


def test_hoa_ok_baseline_loads() -> None:
    d = from_hoa(HOA_OK)
    assert d.accepts([set(), {"a"}]) and not d.accepts([set()])


# Every message in full, with its column: what the parser was reading and what it found.
HOA_MESSAGES = [
    (
        "label-operand",
        _edit("[0] 1", "[0 &] 1"),
        8,
        5,
        "bad label: expected a formula after '&', found ']'",
    ),
    (
        "label-paren",
        _edit("[0] 1", "[(0] 1"),
        8,
        4,
        "bad label: missing ')' to close the '(' at column 2, found ']'",
    ),
    (
        "label-rpar",
        _edit("[0] 1", "[0)] 1"),
        8,
        3,
        "bad label: unbalanced ')': there is no '(' to close",
    ),
    (
        "label-two",
        _edit("[0] 1", "[0 1] 1"),
        8,
        4,
        "bad label: expected '&', '|' or ']' after a complete formula, found '1'",
    ),
    (
        "label-word",
        _edit("[0] 1", "[x] 1"),
        8,
        2,
        "bad label: expected a formula after '[', found 'x'",
    ),
    ("unclosed", _edit("[0] 1", "[0 1"), 8, 1, "a label '[' is not closed by ']'"),
    (
        "ap-index",
        _edit("[0] 1", "[3] 1"),
        8,
        2,
        "bad label: AP index 3 out of range (AP: 1 propositions)",
    ),
    ("unknown-alias", _edit("[0] 1", "[@b] 1"), 8, 2, "bad label: unknown alias @b"),
    (
        "alias-operand",
        _edit("--BODY--", "Alias: @a 0 &\n--BODY--"),
        6,
        1,
        "bad label: expected a formula after '&', found '--BODY--'",
    ),
    (
        "nested",
        _edit("[0] 1", "[" + "!" * 2_001 + "0] 1"),
        8,
        2_002,
        "bad label: nested too deeply: more than 2000 '!' and '(' inside one another",
    ),
    (
        "states-word",
        _edit("States: 2", "States: x"),
        2,
        9,
        "'States:' takes one integer; found 'x'",
    ),
    (
        "states-empty",
        _edit("States: 2", "States:"),
        2,
        1,
        "'States:' takes one integer; found 'Start:'",
    ),
    ("no-start", _edit("Start: 0\n", ""), 5, 1, "missing 'Start:' header"),
    (
        "ap-word",
        _edit('AP: 1 "a"', "AP: 1 a"),
        4,
        7,
        "'AP:' names must be quoted strings; found 'a'",
    ),
    (
        "fin",
        _edit("Acceptance: 1 Inf(0)", "Acceptance: 1 Fin(0)"),
        5,
        13,
        "unsupported acceptance '1 Fin(0)': a finite-word DFA is written 'Acceptance: 1 Inf(0)' "
        "(set 0 marks final states)",
    ),
    (
        "header-values",
        _edit("--BODY--", 'tool: "x" (\n--BODY--'),
        6,
        11,
        "header 'tool:' takes integers, strings, identifiers, t or f; found '('",
    ),
    (
        "edge-target",
        _edit("[0] 1", "[0] x"),
        8,
        5,
        "expected an edge target (an integer), found 'x'",
    ),
    (
        "state-number",
        _edit("State: 0", "State: x"),
        7,
        8,
        "expected a state number (an integer), found 'x'",
    ),
    (
        "edge",
        _edit("[0] 1", "[0] 1 x"),
        8,
        7,
        "expected an edge '[label] target' or 'State:', found 'x'",
    ),
    ("aborted", _edit("[0] 1", "[0 --ABORT--] 1"), 8, 4, "the automaton was aborted (--ABORT--)"),
    ("missing-end", _edit("--END--\n", ""), 11, None, "missing --END--"),
]


@pytest.mark.parametrize(
    ("text", "line", "column", "message"),
    [r[1:] for r in HOA_MESSAGES],
    ids=[r[0] for r in HOA_MESSAGES],
)
def test_hoa_errors_say_where_and_what_was_expected(
    text: str, line: int, column: int | None, message: str
) -> None:
    with pytest.raises(FormatError) as info:
        from_hoa(text, file="bad.hoa")
    err = info.value
    assert (err.line, err.column, err.message) == (line, column, f"HOA: {message}")
    if column is not None and column <= 100:  # the line, and a caret under the column
        source = text.split("\n")[line - 1]
        assert str(err).splitlines()[1:] == [f"    {source}", "    " + " " * (column - 1) + "^"]


# ----------------------------------------------------------------------------- labels


Formula = tuple[Any, ...]


@st.composite
def _formulas(draw: st.DrawFn, aliases: int) -> Formula:
    """A label as a tree: ("ap", i), ("t",), ("f",), ("alias", j), ("!", x), ("&", xs)
    or ("|", xs) over three APs and ``aliases`` aliases."""
    leaves = [st.tuples(st.just("ap"), st.integers(0, 2)), st.just(("t",)), st.just(("f",))]
    if aliases:
        leaves.append(st.tuples(st.just("alias"), st.integers(0, aliases - 1)))
    return draw(
        st.recursive(
            st.one_of(leaves),
            lambda sub: st.one_of(
                st.tuples(st.just("!"), sub),
                st.tuples(st.sampled_from(["&", "|"]), st.lists(sub, min_size=2, max_size=3)),
            ),
            max_leaves=8,
        )
    )


_LEVEL = {"|": 0, "&": 1, "!": 2}  # | binds weakest; leaves are level 3


def _hoa_text(tree: Formula, draw: Callable[[st.SearchStrategy[Any]], Any]) -> str:
    """``tree`` written in HOA syntax with only the parentheses precedence needs (and
    some more), and random spaces, line breaks and comments between the tokens."""
    gap = st.sampled_from(["", " ", "  ", "\n", " /* [x] */ "])

    def write(node: Formula, level: int) -> str:
        kind, *rest = node
        if kind == "ap":
            text = str(rest[0])
        elif kind == "alias":
            text = f"@x{rest[0]}"
        elif kind in ("t", "f"):
            text = kind
        elif kind == "!":
            text = "!" + draw(gap) + write(rest[0], 2)
        else:
            text = (draw(gap) + kind + draw(gap)).join(write(x, _LEVEL[kind] + 1) for x in rest[0])
        own = _LEVEL.get(kind, 3)
        if own < level or draw(st.integers(0, 9)) == 0:
            text = "(" + draw(gap) + text + draw(gap) + ")"
        return text

    return write(tree, 0)


def _holds(tree: Formula, letter: frozenset[int], alias_values: list[bool]) -> bool:
    kind, *rest = tree
    if kind == "ap":
        return rest[0] in letter
    if kind == "alias":
        return alias_values[rest[0]]
    if kind in ("t", "f"):
        return kind == "t"
    if kind == "!":
        return not _holds(rest[0], letter, alias_values)
    values = [_holds(x, letter, alias_values) for x in rest[0]]
    return all(values) if kind == "&" else any(values)


@settings(max_examples=40, deadline=None)
@given(data=st.data())
def test_hoa_labels_mean_what_their_formula_says(data: st.DataObject) -> None:
    """Random labels from the grammar (precedence ! > & > |, aliases, comments anywhere)
    read into the guard a direct evaluation of the formula gives, on every letter."""
    aliases = [data.draw(_formulas(0)) for _ in range(data.draw(st.integers(0, 2)))]
    label = data.draw(_formulas(len(aliases)))
    written = _hoa_text(label, data.draw)
    header = "".join(f"Alias: @x{j} {_hoa_text(a, data.draw)}\n" for j, a in enumerate(aliases))
    text = (
        f'HOA: v1\nStates: 2\nStart: 0\nAP: 3 "p0" "p1" "p2"\n{header}'
        "Acceptance: 1 Inf(0)\n--BODY--\n"
        f"State: 0\n[{written}] 1\n[!({written})] 0\nState: 1 {{0}}\n[t] 1\n--END--\n"
    )
    d = from_hoa(text)
    for bits in range(8):
        letter = frozenset(i for i in range(3) if bits >> i & 1)
        alias_values = [_holds(a, letter, []) for a in aliases]
        assert d.accepts([{f"p{i}" for i in letter}]) == _holds(label, letter, alias_values)


def test_reading_hoa_loads_lark_and_importing_automata_does_not() -> None:
    code = (
        "import sys, automata, automata.formats; print('lark' in sys.modules);"
        " automata.formats.from_hoa(sys.stdin.read()); print('lark' in sys.modules)"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], input=HOA_OK, capture_output=True, text=True, check=True
    )
    assert out.stdout.split() == ["False", "True"]


def _doc(**changes: object) -> str:
    base: dict[str, object] = {
        "format": "todirl-dfa",
        "version": 1,
        "atoms": ["a"],
        "exclusive": False,
        "initial": 0,
        "accepting": [1],
        "states": [
            {"edges": [{"guard": "a", "target": 1}, {"guard": "!a", "target": 0}]},
            {"edges": [{"guard": "true", "target": 1}]},
        ],
    }
    base.update(changes)
    return json.dumps(base)


def _edges(*rows: list[dict[str, object]]) -> list[dict[str, object]]:
    return [{"edges": r} for r in rows]


JSON_ERRORS = [
    ("syntax", "{", "not valid JSON"),
    ("not-object", "[]", "JSON object"),
    ("format", _doc(format="dot"), "'format' must be"),
    ("version", _doc(version=9), "unsupported 'version'"),
    ("missing", json.dumps({"format": "todirl-dfa", "version": 1}), "missing field"),
    ("unknown-field", _doc(colour="red"), "unknown field"),
    ("dup-atoms", _doc(atoms=["a", "a"]), "more than once"),
    ("bad-atom", _doc(atoms=['a"b']), "is not an atom name"),
    ("empty-atom", _doc(atoms=[""]), "is not an atom name"),
    ("exclusive", _doc(exclusive="yes"), "'exclusive' must be"),
    ("initial", _doc(initial=5), "'initial' must be"),
    ("accepting", _doc(accepting=[9]), "'accepting': 9"),
    ("initial-accepting", _doc(accepting=[0, 1]), "empty trace"),
    (
        "unknown-atom",
        _doc(
            states=_edges(
                [{"guard": "b", "target": 1}, {"guard": "!b", "target": 0}],
                [{"guard": "true", "target": 1}],
            )
        ),
        "unknown atom 'b'",
    ),
    (
        "bad-formula",
        _doc(
            states=_edges(
                [{"guard": "a &", "target": 1}, {"guard": "!a", "target": 0}],
                [{"guard": "true", "target": 1}],
            )
        ),
        "column 4",
    ),
    (
        "target",
        _doc(
            states=_edges(
                [{"guard": "a", "target": 3}, {"guard": "!a", "target": 0}],
                [{"guard": "true", "target": 1}],
            )
        ),
        "'target' must be",
    ),
    (
        "overlap",
        _doc(
            states=_edges(
                [{"guard": "a", "target": 1}, {"guard": "true", "target": 0}],
                [{"guard": "true", "target": 1}],
            )
        ),
        "not deterministic",
    ),
    (
        "incomplete",
        _doc(states=_edges([{"guard": "a", "target": 1}], [{"guard": "true", "target": 1}])),
        "not complete",
    ),
    (
        "both-guards",
        _doc(
            states=_edges(
                [{"guard": "a", "cubes": [], "target": 1}, {"guard": "!a", "target": 0}],
                [{"guard": "true", "target": 1}],
            )
        ),
        "exactly one",
    ),
    (
        "bad-cube",
        _doc(
            states=_edges(
                [{"cubes": [{"a": 1}], "target": 1}, {"guard": "!a", "target": 0}],
                [{"guard": "true", "target": 1}],
            )
        ),
        "true or false",
    ),
    (
        "two-edges",
        _doc(
            states=_edges(
                [{"guard": "a", "target": 1}, {"guard": "!a", "target": 1}],
                [{"guard": "true", "target": 1}],
            )
        ),
        "two edges",
    ),
]


@pytest.mark.parametrize(
    ("text", "words"), [r[1:] for r in JSON_ERRORS], ids=[r[0] for r in JSON_ERRORS]
)
def test_json_errors_name_the_problem(text: str, words: str) -> None:
    with pytest.raises(FormatError) as info:
        from_json(text, file="bad.json")
    assert words in str(info.value)
    assert str(info.value).startswith("bad.json")


def test_json_baseline_and_cubes_form() -> None:
    d = from_json(_doc())
    assert d.accepts([set(), {"a"}])
    cubes = _doc(
        states=_edges(
            [{"cubes": [{"a": True}], "target": 1}, {"cubes": [{"a": False}], "target": 0}],
            [{"cubes": [{}], "target": 1}],
        )
    )
    assert from_json(cubes) == d


@settings(max_examples=40, deadline=None)
@given(d=described_dfas())
def test_hoa_alive_encoding_round_trip(d: DFA) -> None:
    text = to_hoa(d, alive="alive")
    assert from_hoa(text) == d  # the todirl-alive property: the last AP is alive
    assert from_hoa(text.replace(" todirl-alive", ""), alive="alive") == d


def test_hoa_alive_encoding_of_a_hand_written_spot_style_automaton() -> None:
    # F a in Spot's finite-word encoding: the trace may end (!alive) once a was seen
    text = """HOA: v1
States: 3
Start: 0
AP: 2 "a" "alive"
acc-name: Buchi
Acceptance: 1 Inf(0)
--BODY--
State: 0
[!0&1] 0
[0&1] 1
State: 1
[1] 1
[!1] 2
State: 2 {0}
[!1] 2
--END--
"""
    d = from_hoa(text, alive="alive")
    assert d.atoms == ("a",) and d.num_states == 2
    a = Guard.atom("a")
    fa = DFA.from_table([{a: 1, "else": 0}, {"else": 1}], [1], ("a",))
    assert ops.equivalent(d, fa) is None
    with pytest.raises(FormatError, match="not among the APs"):
        from_hoa(text, alive="live")
    with pytest.raises(ValueError, match="new atom name"):
        to_hoa(fa, alive="a")


def test_hoa_header_form_of_the_exclusive_marker_is_read_too() -> None:
    o1 = Guard.atom("O1")
    d = DFA.from_table([{o1: 1, "else": 0}, {"else": 1}], [1], ("O1", "O2"), exclusive=True)
    text = (
        to_hoa(d)
        .replace(" todirl-exclusive", "")
        .replace("--BODY--", "todirl-exclusive: t\n--BODY--")
    )
    assert from_hoa(text) == d


@pytest.mark.slow
@settings(max_examples=30, deadline=None)
@given(d=described_dfas(), alive=st.booleans())
def test_an_independent_hoa_parser_reads_our_output(d: DFA, alive: bool) -> None:
    """hoa-utils (whitemech's Lark grammar of HOA v1) agrees on states, APs and edges."""
    hoa_parsers = pytest.importorskip("hoa.parsers")
    text = to_hoa(d, alive="alive" if alive else None)
    aut = hoa_parsers.HOAParser()(text)
    assert aut.header.nb_states == d.num_states + alive
    assert tuple(aut.header.propositions) == (*d.atoms, *(["alive"] if alive else []))
    edges = sum(len(v) for v in aut.body.state2edges.values())
    assert edges == d.num_edges + len(d.accepting) * alive + alive


# ----------------------------------------------------------------------------- hostile files


def _small_dfa() -> DFA:
    a, b = Guard.atom("a"), Guard.atom("b")
    return DFA.from_table(
        [{a & ~b: 1, b: 2, "else": 0}, {b: 2, "else": 1}, {"else": 2}], [1], ("a", "b")
    )


def test_json_nested_past_the_stack_is_a_format_error():
    with pytest.raises(FormatError, match="nested too deeply"):
        from_json("[" * 100_000 + "]" * 100_000)


def test_json_numbers_past_the_digit_limit_are_format_errors():
    text = to_json(_small_dfa()).replace('"initial": 0', '"initial": ' + "7" * 5_000)
    with pytest.raises(FormatError, match="more digits"):
        from_json(text)


def test_guards_nested_past_the_limit_name_their_column():
    text = to_json(_small_dfa()).replace('"guard": "', '"guard": "' + "!" * 2_500, 1)
    with pytest.raises(FormatError, match="column 2001: nested too deeply") as info:
        from_json(text)
    assert len(str(info.value)) < 300  # the 2 500-character guard is clipped


def test_deeply_parenthesised_guards_within_the_limit_read():
    g = parse("(" * 1_500 + "a" + ")" * 1_500, lambda tok: Guard.atom(tok.text))
    assert g is Guard.atom("a")


@pytest.mark.slow
def test_the_guard_tokenizer_is_linear():
    resolve = {"a": Guard.atom("a")}.__getitem__
    short, long = "a | " * 10_000 + "a", "a | " * 80_000 + "a"
    start = time.process_time()  # CPU time: other load on the machine does not count
    assert parse(short, lambda tok: resolve(tok.text)) is Guard.atom("a")
    small = time.process_time() - start
    start = time.process_time()
    assert parse(long, lambda tok: resolve(tok.text)) is Guard.atom("a")
    large = time.process_time() - start
    # 8x the text costs 8x if linear; text[pos:] copies made it 64x: 30 is between
    assert large < 30 * small + 0.5


@contextmanager
def _peak_memory() -> Iterator[list[int]]:
    """The peak of Python's and numpy's allocations inside the block, in bytes (``[peak]``,
    filled on exit)."""
    peak = [0]
    tracemalloc.start()
    try:
        yield peak
        peak[0] = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


@pytest.fixture
def hoa_parser_built() -> None:
    """Read one HOA file first: the parser (Lark and its LALR tables) is built on the
    first read of a process, a fixed cost that no input's counts size."""
    from_hoa(HOA_OK)


@pytest.mark.usefixtures("hoa_parser_built")
@pytest.mark.parametrize(
    ("edit", "words"),
    [
        (("States: 3", "States: 100000000"), "100000000 states"),
        (("Start: 0", "Start: " + "9" * 5_000), "5000 digits"),
        (("States: 3\n", ""), None),  # the count may be left out
    ],
)
def test_hoa_counts_are_not_trusted_before_the_states_are_read(edit, words):
    text = to_hoa(_small_dfa()).replace(*edit)
    with _peak_memory() as peak:
        if words is None:
            assert from_hoa(text).num_states == 3
        else:
            with pytest.raises(FormatError, match=words):
                from_hoa(text)
    assert peak[0] < 2**20, peak  # nothing sized by the count: 10^8 states would be GBs


@pytest.mark.usefixtures("hoa_parser_built")
def test_hoa_state_and_start_numbers_of_a_billion_are_refused_at_once():
    base = to_hoa(_small_dfa()).replace("States: 3\n", "")
    for text in (
        base.replace("Start: 0", "Start: 1000000000"),
        base.replace("State: 2", "State: 1000000000"),
    ):
        with _peak_memory() as peak, pytest.raises(FormatError, match="1000000001 states"):
            from_hoa(text)
        assert peak[0] < 2**20, peak  # nothing sized by the number


def test_hoa_labels_nested_past_the_limit_are_format_errors():
    text = to_hoa(_small_dfa()).replace("[", "[" + "(" * 3_000, 1)
    with pytest.raises(FormatError, match="nested too deeply"):
        from_hoa(text)


def test_load_refuses_fifos_devices_and_folders(tmp_path):
    fifo = tmp_path / "pipe.json"
    os.mkfifo(fifo)
    folder = tmp_path / "d.hoa"
    folder.mkdir()
    for path, words in ((fifo, "a FIFO"), (folder, "a directory")):
        with pytest.raises(FormatError, match=words):
            load(path)


@pytest.mark.parametrize(
    ("rows", "words"),
    [
        (
            ([{"guard": "true", "target": 1}], [{"guard": "a", "target": 1}]),
            "state 1 is not complete: no edge for letter {}",
        ),
        (
            (
                [{"guard": "true", "target": 1}],
                [{"guard": "a", "target": 0}, {"guard": "true", "target": 1}],
            ),
            "state 1 is not deterministic: the edge to 1 overlaps an earlier edge on letter {a}",
        ),
        (
            ([{"guard": "a & !a", "target": 0}, {"guard": "true", "target": 1}], []),
            "state 0: the edge to 0 has a guard that is false on every letter",
        ),
    ],
    ids=["incomplete", "overlap", "false-guard"],
)
def test_json_rows_are_checked_by_the_dfa_and_name_the_state(rows, words) -> None:
    rows = tuple(r or [{"guard": "true", "target": 1}] for r in rows)
    with pytest.raises(FormatError) as info:
        from_json(_doc(states=_edges(*rows)), file="rows.json")
    assert str(info.value) == f"rows.json: not a valid DFA: {words}"


def test_networkx_rows_are_checked_and_name_the_state() -> None:
    a = Guard.atom("a")
    d = DFA(("a",), False, (((a, 1), (~a, 0)), ((TRUE, 1),)), frozenset({1}))
    graph = to_networkx(d)
    graph.edges[0, 0]["guard_obj"] = TRUE  # now overlaps the edge to 1 on {a}
    with pytest.raises(FormatError, match=r"state 0 is not deterministic.*letter \{a\}"):
        from_networkx(graph)

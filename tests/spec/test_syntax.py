"""Formulas pasted from Spot and ltlf2dfa: each ``syntax=`` reads that tool's conventions.

The reference is independent of the parser: formulas are written here as fully
parenthesised trees (tuples), evaluated on traces by ``evaluate`` straight from
the LTLf semantics (docs/semantics.md), and printed in each tool's
minimal-parenthesis style by ``Printer`` from that tool's precedence table (Spot's
Bison precedence declarations, ltlf2dfa's Lark grammar, our spec/task.lark). A reading that grouped,
nested or spelled one operator differently would fail the table or the property.
"""

from __future__ import annotations

import importlib
import itertools
import random
import re
import warnings
from dataclasses import dataclass
from typing import TypeAlias

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import spec
from spec import ast
from spec.diagnostics import AmbiguousSyntaxWarning, TrivialTaskWarning, trivial_verdict
from spec.errors import TaskSyntaxError, UnknownNameError
from spec.parse import Syntax

# ----------------------------------------------------------------------------- the reference

# A tree: an atom name (str), True / False, ("last",), (op, arg) or (op, left, right).
# X is the strong next and WX the weak one whatever a tool spells them.
UNARY = ("!", "X", "WX", "F", "G")
BINARY = ("&", "|", "xor", "->", "<->", "U", "R", "W", "M")
Tree: TypeAlias = "str | bool | tuple[str, *tuple[Tree, ...]]"


def evaluate(tree: Tree, trace: tuple[frozenset[str], ...], i: int = 0) -> bool:
    """trace, i |= tree on a finite non-empty trace (a direct reading of the semantics)."""
    n = len(trace)

    def at(node: Tree, j: int) -> bool:
        return evaluate(node, trace, j)

    if isinstance(tree, bool):
        return tree
    if isinstance(tree, str):
        return tree in trace[i]
    op, *args = tree
    if op == "last":
        return i == n - 1
    if op == "!":
        return not at(args[0], i)
    if op == "X":
        return i + 1 < n and at(args[0], i + 1)
    if op == "WX":
        return i + 1 >= n or at(args[0], i + 1)
    if op == "F":
        return any(at(args[0], j) for j in range(i, n))
    if op == "G":
        return all(at(args[0], j) for j in range(i, n))
    left, right = args
    if op == "&":
        return at(left, i) and at(right, i)
    if op == "|":
        return at(left, i) or at(right, i)
    if op == "xor":
        return at(left, i) != at(right, i)
    if op == "->":
        return not at(left, i) or at(right, i)
    if op == "<->":
        return at(left, i) == at(right, i)
    until = any(at(right, j) and all(at(left, k) for k in range(i, j)) for j in range(i, n))
    if op == "U":
        return until
    if op == "W":
        return until or all(at(left, j) for j in range(i, n))
    if op == "R":  # right holds up to and including the first step where left holds
        return all(at(right, j) or any(at(left, k) for k in range(i, j)) for j in range(i, n))
    if op == "M":  # ... and left does hold at some step
        return any(
            at(left, j) and at(right, j) and all(at(right, k) for k in range(i, j))
            for j in range(i, n)
        )
    raise ValueError(op)


def traces(atoms: tuple[str, ...], max_len: int = 3):
    letters = [
        frozenset(c) for r in range(len(atoms) + 1) for c in itertools.combinations(atoms, r)
    ]
    for length in range(1, max_len + 1):
        yield from itertools.product(letters, repeat=length)


def atoms_of(tree: Tree) -> tuple[str, ...]:
    if isinstance(tree, str):
        return (tree,)
    if isinstance(tree, tuple):
        return tuple(dict.fromkeys(a for arg in tree[1:] for a in atoms_of(arg)))
    return ()


def assert_reads_as(text: str, syntax: Syntax, tree: Tree) -> None:
    """``text`` under ``syntax`` accepts exactly the traces (length ≤ 3) that satisfy
    ``tree``: through the compiled DFA and through ``spec.holds`` on the parsed AST."""
    atoms = atoms_of(tree)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", spec.SpecWarning)
        task = spec.compile(text, atoms=atoms, syntax=syntax)
        parsed = spec.parse(text, atoms=atoms, syntax=syntax)
    for trace in traces(atoms):
        expected = evaluate(tree, trace)
        assert task.dfa.accepts(list(trace)) == expected, (text, syntax, trace)
        assert spec.holds(parsed, trace) == expected, (text, syntax, trace)


# ----------------------------------------------------------------------------- the table

a, b, c = "a", "b", "c"

# (syntax, what users paste, what it means there, fully parenthesised)
TABLE = [
    # X: strong here and in ltlf2dfa, weak in Spot's LTLf (X[!] strong)
    ("todirl", "X a", ("X", a)),
    ("ltlf2dfa", "X a", ("X", a)),
    ("spot", "X a", ("WX", a)),
    ("spot", "X[!] a", ("X", a)),
    ("spot", "X [!]a", ("X", a)),
    ("ltlf2dfa", "WX a", ("WX", a)),
    ("todirl", "N a", ("WX", a)),
    # -> and <-> mixed: Spot one right-associative level, ours <-> looser
    ("todirl", "a -> b <-> c", ("<->", ("->", a, b), c)),
    ("spot", "a -> b <-> c", ("->", a, ("<->", b, c))),
    ("spot", "a <-> b -> c", ("<->", a, ("->", b, c))),
    ("todirl", "a <-> b -> c", ("<->", a, ("->", b, c))),
    ("ltlf2dfa", "a -> b <-> c", ("<->", ("->", a, b), c)),
    # chains: ltlf2dfa folds -> to the left and reads <-> chains as "all equal"
    ("todirl", "a -> b -> c", ("->", a, ("->", b, c))),
    ("spot", "a -> b -> c", ("->", a, ("->", b, c))),
    ("ltlf2dfa", "a -> b -> c", ("->", ("->", a, b), c)),
    ("todirl", "a <-> b <-> c", ("<->", ("<->", a, b), c)),
    ("spot", "a <-> b <-> c", ("<->", a, ("<->", b, c))),
    ("ltlf2dfa", "a <-> b <-> c", ("&", ("<->", a, b), ("<->", b, c))),
    # R and U: one level here and in Spot, R tighter than U in ltlf2dfa
    ("todirl", "a R b U c", ("R", a, ("U", b, c))),
    ("spot", "a R b U c", ("R", a, ("U", b, c))),
    ("ltlf2dfa", "a R b U c", ("U", ("R", a, b), c)),
    ("ltlf2dfa", "a U b R c", ("U", a, ("R", b, c))),
    ("ltlf2dfa", "a U b U c", ("U", a, ("U", b, c))),
    ("ltlf2dfa", "a R b R c", ("R", a, ("R", b, c))),
    ("spot", "a U b W c", ("U", a, ("W", b, c))),
    # words: GFa is G F a in Spot, an atom here; constants ignore case there
    ("spot", "GFa", ("G", ("F", a))),
    ("spot", "Fa U b", ("U", ("F", a), b)),
    ("spot", "XXa", ("WX", ("WX", a))),
    ("spot", "G(a -> Fb)", ("G", ("->", a, ("F", b)))),
    ("ltlf2dfa", "G(a -> F(b))", ("G", ("->", a, ("F", b)))),
    ("ltlf2dfa", "GF(a)", ("G", ("F", a))),
    ("todirl", "GFa", "GFa"),
    ("todirl", "Fa", "Fa"),
    ("todirl", "True", "True"),
    ("spot", "True U a", ("U", True, a)),
    ("spot", "TRUE & a", a),
    ("spot", "FALSE | a", a),
    ("spot", "1 U a", ("U", True, a)),
    ("ltlf2dfa", "True U a", ("U", True, a)),
    ("ltlf2dfa", "FALSE | a", a),
    ("ltlf2dfa", "F LAST & a", ("&", ("F", ("last",)), a)),
    ("ltlf2dfa", "a U Last", ("U", a, ("last",))),
    ("spot", "last", "last"),  # Spot has no last: an atom
    # pasted operators we now read: xor / ^ and M (strong release), W, V, Spin's [] <>
    ("todirl", "a xor b", ("xor", a, b)),
    ("todirl", "a ^ b", ("xor", a, b)),
    ("todirl", "a | b xor c", ("|", a, ("xor", b, c))),
    ("todirl", "a xor b & c", ("xor", a, ("&", b, c))),
    ("todirl", "a xor b xor c", ("xor", ("xor", a, b), c)),
    ("spot", "a | b xor c & a", ("|", a, ("xor", b, ("&", c, a)))),
    ("spot", "a ^ b", ("xor", a, b)),
    ("todirl", "a M b", ("M", a, b)),
    ("spot", "a M b", ("M", a, b)),
    ("todirl", "a M b U c", ("M", a, ("U", b, c))),
    ("todirl", "F a M b", ("M", ("F", a), b)),
    ("spot", "a V b", ("R", a, b)),
    ("spot", "[](a -> <>b)", ("G", ("->", a, ("F", b)))),
    ("spot", "()a", ("WX", a)),
    ("spot", "a --> b", ("->", a, b)),
    ("spot", "a <--> b", ("<->", a, b)),
    ("spot", "a /\\ b \\/ c", ("|", ("&", a, b), c)),
    ("spot", "a * b | c", ("|", ("&", a, b), c)),
    ("spot", "a && b * c U a", ("&", a, ("&", b, ("U", c, a)))),
    ("spot", "a Ub", ("U", a, b)),  # after an atom, Spot's scanner reads U as the operator
    ("spot", "!a U b", ("U", ("!", a), b)),
    ("ltlf2dfa", "!a U b", ("U", ("!", a), b)),
    ("ltlf2dfa", "~a R b", ("R", ("!", a), b)),
    ("ltlf2dfa", "a => b <=> c", ("<->", ("->", a, b), c)),
    # quoted atoms
    ("todirl", '"door open" U b', ("U", "door open", b)),
    ("spot", 'G !"door open"', ("G", ("!", "door open"))),
    ("ltlf2dfa", 'F("Door" & b)', ("F", ("&", "Door", b))),
]


@pytest.mark.parametrize(("syntax", "text", "tree"), TABLE, ids=[f"{s}:{t}" for s, t, _ in TABLE])
def test_the_table_holds_trace_by_trace(syntax, text, tree):
    assert_reads_as(text, syntax, tree)


@pytest.mark.filterwarnings("ignore::spec.diagnostics.SpecWarning")
def test_the_issues_formulas_have_three_readings():
    # the same text, three meanings: what the table pins down, seen from one formula
    readings = {
        s: spec.compile("a -> b <-> c", atoms="a b c", syntax=s).dfa
        for s in ("todirl", "spot", "ltlf2dfa")
    }
    assert readings["todirl"] == readings["ltlf2dfa"]
    assert readings["todirl"] != readings["spot"]
    x = {s: spec.holds("X a", [{"a"}], syntax=s) for s in ("todirl", "spot", "ltlf2dfa")}
    assert x == {"todirl": False, "spot": True, "ltlf2dfa": False}


# ----------------------------------------------------------------------------- printing


@dataclass(frozen=True)
class Printer:
    """A tool's minimal-parenthesis style: each binary operator's level (higher binds
    tighter) and associativity ("left", "right", or "none": never chained)."""

    levels: dict[str, tuple[int, str]]
    spell: dict[str, str]  # operator -> how the tool writes it
    glue_unary: bool  # write unary operators against their operand (Spot's GFa)
    true: str
    false: str
    last: str | None  # None: the tool has no `last`

    def text(self, tree: Tree) -> str:
        return self._print(tree)[0]

    def _print(self, tree: Tree) -> tuple[str, int]:
        top = 100
        if isinstance(tree, bool):
            return (self.true if tree else self.false), top
        if isinstance(tree, str):
            return (tree if re.fullmatch(r"[a-z][a-z0-9_]*", tree) else f'"{tree}"'), top
        op, *args = tree
        if op == "last":
            assert self.last is not None
            return self.last, top
        if len(args) == 1:
            inner, level = self._print(args[0])
            inner = inner if level >= top - 1 else f"({inner})"
            spelled = self.spell.get(op, op)
            # glued (Spot's GFa) unless a digit follows: Spot's X1 is an atom
            glue = (self.glue_unary and not inner[0].isdigit()) or inner.startswith("(")
            return spelled + ("" if glue else " ") + inner, top - 1
        level, assoc = self.levels[op]
        (left, left_level), (right, right_level) = (self._print(x) for x in args)
        if left_level < level or (left_level == level and assoc != "left"):
            left = f"({left})"
        if right_level < level or (right_level == level and assoc != "right"):
            right = f"({right})"
        return f"{left} {self.spell.get(op, op)} {right}", level


# spec/task.lark: <-> (left) < -> (right) < | < xor < & < U R W M (right) < unary
TODIRL = Printer(
    levels={
        "<->": (1, "left"),
        "->": (2, "right"),
        "|": (3, "left"),
        "xor": (4, "left"),
        "&": (5, "left"),
        **{op: (6, "right") for op in "URWM"},
    },
    spell={},
    glue_unary=False,
    true="true",
    false="false",
    last="last",
)
# Spot's Bison grammar: %right -> <->; %left |; %left xor; %left &; %right U R W M; unary
SPOT = Printer(
    levels={
        "<->": (1, "right"),
        "->": (1, "right"),
        "|": (3, "left"),
        "xor": (4, "left"),
        "&": (5, "left"),
        **{op: (6, "right") for op in "URWM"},
    },
    spell={"X": "X[!]", "WX": "X"},
    glue_unary=True,
    true="1",
    false="0",
    last=None,
)
# ltlf2dfa's Lark grammar: <-> (n-ary "all equal": never chained here) < -> (folded left)
# < | < & < U (right) < R (right) < unary; no xor, W, M
LTLF2DFA = Printer(
    levels={
        "<->": (1, "none"),
        "->": (2, "left"),
        "|": (3, "left"),
        "&": (4, "left"),
        "U": (5, "right"),
        "R": (6, "right"),
    },
    spell={},
    glue_unary=False,
    true="true",
    false="false",
    last="last",
)
PRINTERS = {"todirl": TODIRL, "spot": SPOT, "ltlf2dfa": LTLF2DFA}
OPERATORS = {
    "todirl": (UNARY, BINARY),
    "spot": (UNARY, BINARY),
    "ltlf2dfa": (UNARY, ("&", "|", "->", "<->", "U", "R")),
}


def trees(syntax: str) -> st.SearchStrategy[Tree]:
    unary, binary = OPERATORS[syntax]
    leaves: list[Tree] = [a, b, c, True, False]
    if PRINTERS[syntax].last is not None:
        leaves.append(("last",))

    def extend(inner: st.SearchStrategy[Tree]) -> st.SearchStrategy[Tree]:
        pair = st.tuples(st.sampled_from(binary), inner, inner)
        return st.one_of(
            st.tuples(st.sampled_from(unary), inner),
            pair,
            # binary operators nested in binary ones, where grouping and chaining differ
            st.tuples(st.sampled_from(binary), pair, inner),
            st.tuples(st.sampled_from(binary), inner, pair),
        )

    return st.recursive(st.sampled_from(leaves), extend, max_leaves=7)


SHORT_TRACES = list(traces(("a", "b", "c"), max_len=2))


@pytest.mark.slow
@pytest.mark.parametrize("syntax", ["todirl", "spot", "ltlf2dfa"])
def test_printing_minimally_in_a_tools_style_and_reading_back_keeps_the_meaning(syntax):
    printer = PRINTERS[syntax]

    @settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
    @given(trees(syntax), st.randoms(use_true_random=False))
    def check(tree, rng):
        text = printer.text(tree)
        atoms = ("a", "b", "c")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", spec.SpecWarning)
            task = spec.compile(text, atoms=atoms, syntax=syntax)
        longer = [
            tuple(
                frozenset(x for x in atoms if rng.random() < 0.5) for _ in range(rng.randint(3, 5))
            )
            for _ in range(8)
        ]
        for trace in [*SHORT_TRACES, *longer]:  # every trace of 1 or 2 steps, and some longer
            assert task.dfa.accepts(list(trace)) == evaluate(tree, trace), (text, trace)

    check()


def test_the_printers_parenthesise_what_the_tools_group_otherwise():
    # the printers are part of the reference: pin their style on the issue's forms
    implies_iff = ("->", a, ("<->", b, c))
    assert SPOT.text(implies_iff) == "a -> b <-> c"
    assert TODIRL.text(implies_iff) == "a -> (b <-> c)"
    assert LTLF2DFA.text(("->", ("->", a, b), c)) == "a -> b -> c"
    assert LTLF2DFA.text(("<->", ("<->", a, b), c)) == "(a <-> b) <-> c"
    assert LTLF2DFA.text(("U", ("R", a, b), c)) == "a R b U c"
    assert SPOT.text(("G", ("F", a))) == "GFa"
    assert SPOT.text(("X", ("WX", a))) == "X[!]Xa"


# ----------------------------------------------------------------------------- task files


def test_a_syntax_statement_reads_the_whole_file_in_that_syntax():
    text = """
    # pasted from Spot
    syntax spot
    atoms a b c
    let safe = G !c
    task t = (a -> b <-> c) & safe
    task u = X a
    """
    tasks = spec.loads(text)
    assert tasks["t"].syntax == "spot"
    assert tasks["t"].formula == spec.parse("(a -> (b <-> c)) & G !c")
    assert tasks["u"].formula == ast.WeakNext(ast.Atom("a"))
    # the option is the default of a file without the statement; the statement wins
    assert spec.loads("task u = X a", syntax="spot")["u"].formula == ast.WeakNext(ast.Atom("a"))
    with_statement = "syntax ltlf2dfa\ntask u = X a"
    assert spec.loads(with_statement, syntax="spot")["u"].formula == ast.Next(ast.Atom("a"))


def test_syntax_files_load_from_disk(tmp_path):
    path = tmp_path / "pasted.task"
    path.write_text("syntax ltlf2dfa\ntask t = a R b U c\n", encoding="utf-8")
    (task,) = spec.load(path).values()
    assert task.syntax == "ltlf2dfa"
    assert task.formula == spec.parse("(a R b) U c")
    assert spec.load(path, syntax="spot")["t"].syntax == "ltlf2dfa"


@pytest.mark.parametrize(
    ("text", "words", "where"),
    [
        ("syntax foo\ntask t = a", "unknown syntax 'foo'", (1, 8)),
        ("atoms a\nsyntax spot\ntask t = a", "must be the first statement", (2, 1)),
        ("syntax\ntask t = a", "expected a syntax after 'syntax'", (1, 7)),
    ],
)
def test_bad_syntax_statements(text, words, where):
    with pytest.raises(TaskSyntaxError) as info:
        spec.loads(text)
    assert words in info.value.message
    assert (info.value.line, info.value.column) == where


def test_an_unknown_syntax_option_is_a_spec_error():
    with pytest.raises(spec.SpecError, match="unknown syntax 'Spot'"):
        spec.compile("F a", syntax="Spot")  # type: ignore[arg-type]


def test_quoted_atoms_in_declarations_labels_and_formulas():
    tasks = spec.loads(
        'atoms "door open" b\nlabel "the door" -> "door open"\ntask t = F "door open" & G !b'
    )
    task = tasks["t"]
    assert task.atoms == ("door open", "b")
    assert task.dfa.accepts([task.letter("the door")])
    assert not task.dfa.accepts([task.letter(["the door", "b"])])
    # printed back in quotes, and read back the same
    text = ast.to_string(task.formula)
    assert text == 'F "door open" & G !b'
    assert spec.parse(text) == task.formula
    assert spec.parse('"task" | "F"') == ast.Or(ast.Atom("task"), ast.Atom("F"))
    assert ast.to_string(spec.parse('"task" | "F"')) == '"task" | "F"'
    with pytest.raises(UnknownNameError):
        spec.parse('"door" U b', atoms=["b"])
    with pytest.raises(TaskSyntaxError, match="cannot be empty"):
        spec.parse('F ""')


def test_a_quoted_name_is_an_atom_never_a_definition():
    tf = spec.parse_file('let safe = G !b\ntask t = "safe" & safe')
    assert tf.tasks[0].formula == ast.And(ast.Atom("safe"), ast.Always(ast.Not(ast.Atom("b"))))


# ----------------------------------------------------------------------------- words of each tool


@pytest.mark.parametrize(
    ("text", "tree"),
    [
        ("F1 U G2", ("U", "F1", "G2")),  # F, G, X followed by a digit start an atom
        ("XFp1", ("WX", ("F", "p1"))),
        ("true_x | falsey", ("|", "true_x", "falsey")),
        ("aUb", "aUb"),  # one word: an atom
        ("WX | N", ("|", "WX", "N")),  # no such operators in Spot
        ("p.q & _r", ("&", "p.q", "_r")),
    ],
)
def test_spot_reads_words_as_its_scanner_does(text, tree):
    assert_reads_as(text, "spot", tree)


@pytest.mark.parametrize(
    ("syntax", "text", "words"),
    [
        ("spot", "Falsey", "unexpected"),  # False, then y: two formulas in a row
        ("spot", "U & a", "keyword"),
        ("spot", "{a ; b}", "SERE"),
        ("spot", "X[2] a", "X[n]"),
        ("spot", "xor", "keyword"),
        ("ltlf2dfa", "Fa", "write 'F a'"),
        ("ltlf2dfa", "G Xa", "write 'X a'"),
        ("ltlf2dfa", "F O1", 'write "O1" in quotes'),
        ("ltlf2dfa", "a & 1", "no constants 1 and 0"),
        ("ltlf2dfa", "a W b", "no operator 'W'"),
        ("ltlf2dfa", "a xor b", "no operator 'xor'"),
        ("ltlf2dfa", "trueish", "unexpected"),  # true, then ish, as ltlf2dfa's lexer
        ("ltlf2dfa", "{a}", "no regular expressions"),
    ],
)
def test_what_a_tool_does_not_read_is_a_located_error(syntax, text, words):
    with pytest.raises(TaskSyntaxError) as info:
        spec.parse(text, syntax=syntax)
    assert words in info.value.message, info.value.message
    assert info.value.line == 1 and info.value.column is not None


# ----------------------------------------------------------------------------- warnings


def _warned(text: str, **options) -> list[spec.SpecWarning]:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        spec.compile(text, **options)
    return [w.message for w in caught if isinstance(w.message, spec.SpecWarning)]


@pytest.mark.parametrize(
    ("text", "column"),
    [
        ("a -> b <-> c", 8),
        ("a -> b -> c", 8),
        ("a <-> b <-> c", 9),
        ("G(a => b <=> c) & F d", 10),
        ("(a -> b) & (c -> d -> a)", 20),
    ],
)
def test_unparenthesised_arrow_chains_warn_where_the_second_arrow_is(text, column):
    (warning,) = _warned(text, atoms="a b c d")
    assert isinstance(warning, AmbiguousSyntaxWarning)
    assert "read here as" in warning.message and "add parentheses" in warning.message
    assert (warning.line, warning.column) == (1, column)
    assert str(warning).splitlines()[-1] == " " * (3 + column) + "^"


@pytest.mark.parametrize(
    "text",
    [
        *("(a -> b) <-> c", "a -> (b -> c)", "(a -> b) & (c <-> d)", "G(a -> F b)", "F a & G b"),
        "a <-> b -> c",  # a chain, but all three tools read a <-> (b -> c)
    ],
)
def test_parenthesised_forms_do_not_warn(text):
    assert _warned(text, atoms="a b c d") == []


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("GFa", "Spot reads it as 'G F a'"),
        ("Fa & b", "Spot reads it as 'F a'"),
        ("XXp", "'X X p'"),
        ("True U b", "the constant 'true'"),
        ("F LAST", "the constant 'last'"),
    ],
)
def test_undeclared_names_the_tools_read_otherwise_warn(text, words):
    (warning,) = _warned(text)
    assert isinstance(warning, AmbiguousSyntaxWarning)
    assert words in warning.message
    assert warning.line == 1 and warning.column is not None


def test_no_name_warning_when_the_atoms_are_declared_or_quoted_or_foreign():
    assert _warned("GFa & True", atoms=["GFa", "True"]) == []
    assert _warned('"GFa" U F1') == []
    assert _warned("GFa", syntax="spot") == []
    with pytest.raises(UnknownNameError, match="did you mean the constant 'true'"):
        spec.compile("True U b", atoms=["b"])


def test_a_chain_warning_spells_out_each_tools_grouping():
    (warning,) = _warned("a -> b <-> c")
    assert warning.message == (
        "an unparenthesised chain of '->' and '<->': read here as (a -> b) <-> c; "
        "Spot reads a -> (b <-> c); ltlf2dfa reads (a -> b) <-> c: add parentheses"
    )
    (warning,) = _warned("a <-> b <-> c")
    assert "ltlf2dfa reads (a <-> b) & (b <-> c)" in warning.message
    # todirl and Spot agree; ltlf2dfa cannot read O1: no one is misled
    assert _warned("O1 -> O2 -> O3") == []


def test_a_chain_warning_reads_the_chain_once_per_syntax(monkeypatch):
    # the readings are parsed without looking for chains again (no recursion)
    parse_module = importlib.import_module("spec.parse")
    calls = []
    original = parse_module._parse_formula

    def counted(*args, **kwargs):
        calls.append(args[2])
        return original(*args, **kwargs)

    monkeypatch.setattr(parse_module, "_parse_formula", counted)
    _warned("a -> b -> c")
    assert calls == ["todirl", "todirl", "spot", "ltlf2dfa"]


def test_warnings_can_be_errors():
    with warnings.catch_warnings():
        warnings.simplefilter("error", AmbiguousSyntaxWarning)
        with pytest.raises(AmbiguousSyntaxWarning):
            spec.compile("a -> b -> c")


def test_a_chain_in_a_task_file_warns_with_its_line():
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        spec.loads("atoms a b c\nlabel x -> a\ntask t = a -> b <-> c\ntask u = (a -> b) <-> c")
    chains = [w.message for w in caught if isinstance(w.message, AmbiguousSyntaxWarning)]
    assert [(w.line, w.column) for w in chains] == [(3, 17)]


@pytest.mark.parametrize(
    ("text", "verdict"),
    [
        ("a & !a", "unsatisfiable"),
        ("F a & G !a", "unsatisfiable"),
        ("X false", "unsatisfiable"),
        ("a | !a", "valid"),
        ("F true", "valid"),
        ("G a -> F a", "valid"),
        ("F a", None),
        ("X true", None),  # needs a second step
        ("WX false", None),  # only the one-step traces
    ],
)
@pytest.mark.filterwarnings("ignore::spec.diagnostics.SpecWarning")
def test_unsatisfiable_and_valid_tasks_warn(text, verdict):
    task_warnings = [w for w in _warned(text, atoms="a") if isinstance(w, TrivialTaskWarning)]
    assert trivial_verdict(spec.compile(text, atoms="a").dfa) == verdict
    if verdict is None:
        assert task_warnings == []
    else:
        (warning,) = task_warnings
        assert verdict in warning.message
    # the verdict agrees with the reference on every short trace
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", spec.SpecWarning)
        answers = {spec.holds(text, trace) for trace in traces(("a",))}
    assert answers == {"unsatisfiable": {False}, "valid": {True}}.get(verdict, {False, True})


def test_trivial_tasks_of_a_file_warn_by_name():
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        spec.loads("atoms a\ntask fine = F a\ntask never = a & !a", file="t.task")
    (warning,) = [w.message for w in caught if isinstance(w.message, TrivialTaskWarning)]
    assert "task 'never' is unsatisfiable" in str(warning)
    assert warning.file == "t.task"


# ----------------------------------------------------------------------------- end-of-input errors


@pytest.mark.parametrize(
    ("syntax", "text", "message", "column"),
    [
        ("todirl", "X", "expected a formula after 'X'", 2),
        ("todirl", "F a &", "expected a formula after '&'", 6),
        ("todirl", "G(a -> F b", "missing ')'", 11),
        ("todirl", "a xor", "expected a formula after 'xor'", 6),
        ("todirl", "{a ; b", "missing '}' at the end of the regular expression", 7),
        ("spot", "X", "expected a formula after 'X'", 2),
        ("spot", "G(a -> Fb", "missing ')'", 10),
        ("spot", "a -->", "expected a formula after '-->'", 6),
        ("ltlf2dfa", "a U", "expected a formula after 'U'", 4),
        ("ltlf2dfa", "G(a -> F(b)", "missing ')'", 12),
    ],
)
def test_the_end_of_the_input_is_named_for_what_is_missing(syntax, text, message, column):
    with pytest.raises(TaskSyntaxError) as info:
        spec.parse(text, syntax=syntax)
    err = info.value
    assert err.message == message
    assert (err.line, err.column) == (1, column)
    assert str(err).splitlines() == [
        f"line 1, column {column}: {message}",
        f"    {text}",
        " " * (3 + column) + "^",
    ]


@pytest.mark.parametrize(
    ("text", "fix", "column"),
    [
        ("a V b", "write 'R'", 3),
        ("a --> b", "write '->'", 3),
        ("[](a -> b)", "write 'G'", 1),
        ("F <>a", "write 'F'", 3),
        ("a /\\ b", "write '&'", 3),
        ("a <--> b", "write '<->'", 3),
    ],
)
def test_spot_spellings_in_todirl_syntax_name_the_fix(text, fix, column):
    with pytest.raises(TaskSyntaxError) as info:
        spec.parse(text)
    assert "is Spot's spelling: " + fix in info.value.message
    assert "syntax spot" in info.value.message
    assert (info.value.line, info.value.column) == (1, column)
    assert spec.parse(text, syntax="spot") is not None  # and Spot's syntax reads it


def _formula_rows():
    from spec.parse import SYNTAX_ERRORS

    for message, snippets in SYNTAX_ERRORS:
        for snippet in snippets:
            if snippet.startswith("task t = ") and not message.endswith("'='"):
                formula = snippet.removeprefix("task t = ")
                yield pytest.param(message, formula, id=f"{message[:24]}|{formula}")


@pytest.mark.parametrize(("message", "formula"), list(_formula_rows()))
def test_one_formula_gets_the_words_of_the_error_table_too(message, formula):
    # spec.parse reads one formula (another start symbol, another parser without
    # positions): the table's rows for a task's formula hold there as well
    with pytest.raises(TaskSyntaxError) as info:
        spec.parse(formula)
    pattern = re.escape(message).replace(re.escape("{op}"), "[^']+")
    assert re.fullmatch(pattern, info.value.message), (info.value.message, message)
    assert info.value.line is not None and "^" in str(info.value)


# ----------------------------------------------------------------------------- fuzzing

SOUP = [
    *("a", "b", "F1", "GFa", "True", "LAST", '"x y"', "xor", "^", "M", "V", "X[!]"),
    *("F", "G", "X", "WX", "U", "R", "W", "!", "&", "|", "->", "-->", "<->", "<-->"),
    *("(", ")", "[]", "<>", "()", "*", "+", "/\\", "\\/", "{", "}", ";", "1", "0"),
]


@pytest.mark.parametrize("syntax", ["todirl", "spot", "ltlf2dfa"])
def test_seeded_token_soup_in_every_syntax_is_an_answer_or_a_spec_error(syntax):
    rng = random.Random(14)
    answers = 0
    for _ in range(400):
        text = " ".join(rng.choice(SOUP) for _ in range(rng.randint(1, 9)))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", spec.SpecWarning)
            try:
                task = spec.compile(text, max_states=500, syntax=syntax)
            except spec.SpecError as err:
                assert err.line is None or err.column is not None, text
                continue
        answers += 1
        trace = [frozenset(task.atoms[:1]), frozenset()]
        assert task.dfa.accepts(trace) == spec.holds(task.formula, trace), text
    assert answers > 0

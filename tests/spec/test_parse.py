"""The parser: precedence, synonyms, round trips, and every error row in words with a caret."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import spec
from spec import ast
from spec.ast import (
    Always,
    And,
    Atom,
    Const,
    Eventually,
    Iff,
    Implies,
    Last,
    Match,
    Next,
    Not,
    Or,
    Release,
    Until,
    WeakNext,
    WeakUntil,
)
from spec.errors import (
    DefinitionCycleError,
    DuplicateNameError,
    EmptySpecError,
    EncodingError,
    SpecError,
    TaskSyntaxError,
    UnknownNameError,
)
from spec.parse import SYNTAX_ERRORS, parse, parse_file
from tests.spec.strategies import formulas

ROOT = Path(__file__).resolve().parents[2]
a, b, c = Atom("a"), Atom("b"), Atom("c")


# ----------------------------------------------------------------------------- the grammar


def test_the_language_page_shows_the_grammar_byte_for_byte():
    page = (ROOT / "docs" / "task-language.md").read_text(encoding="utf-8")
    grammar = (ROOT / "spec" / "task.lark").read_text(encoding="utf-8")
    blocks = re.findall(r"```lark\n(.*?)```", page, flags=re.S)
    assert blocks, "docs/task-language.md has no ```lark block"
    assert grammar in blocks


@pytest.mark.parametrize(
    ("text", "tree"),
    [
        ("!a U b", Until(Not(a), b)),  # unary binds tighter than U
        ("a U b U c", Until(a, Until(b, c))),  # U is right-associative
        ("a & b U c", And(a, Until(b, c))),  # U binds tighter than &
        ("a | b & c", Or(a, And(b, c))),
        ("a -> b -> c", Implies(a, Implies(b, c))),  # -> is right-associative
        ("a <-> b -> c", Iff(a, Implies(b, c))),  # <-> is loosest
        ("a | b -> c", Implies(Or(a, b), c)),
        ("GF a", Always(Eventually(a))),
        ("G F a", Always(Eventually(a))),
        ("F(a)", Eventually(a)),
        ("F a", Eventually(a)),
        ("XX a", Next(Next(a))),
        ("X[!] a", Next(a)),
        ("WX a", WeakNext(a)),
        ("N a", WeakNext(a)),
        ("a R b", Release(a, b)),
        ("a W b", WeakUntil(a, b)),
        ("F a U b", Until(Eventually(a), b)),
        ("~a && b || c => d <=> e", Iff(Implies(Or(And(Not(a), b), c), Atom("d")), Atom("e"))),
        ("true U false", Until(Const(True), Const(False))),
        ("1 | 0", Or(Const(True), Const(False))),
        ("last", Last()),
        ("Fa", Atom("Fa")),  # a word that is not only F G X letters is a name
        ("O1 & OB", And(Atom("O1"), Atom("OB"))),
        (
            "{(!a)* ; a ; true*}",
            Match(
                ast.Concat(
                    ast.Concat(ast.Star(ast.Letter(Not(a))), ast.Letter(a)),
                    ast.Star(ast.Letter(Const(True))),
                )
            ),
        ),
        (
            "{a & !b ; c+ | c?}",
            Match(
                ast.Union(
                    ast.Concat(ast.Letter(And(a, Not(b))), ast.Repeat(ast.Letter(c), 1, None)),
                    ast.Repeat(ast.Letter(c), 0, 1),
                )
            ),
        ),
        (
            "{a{2,3}} & {b{2}} | {c{1,}} | {c{,4}}",
            Or(
                Or(
                    And(
                        Match(ast.Repeat(ast.Letter(a), 2, 3)),
                        Match(ast.Repeat(ast.Letter(b), 2, 2)),
                    ),
                    Match(ast.Repeat(ast.Letter(c), 1, None)),
                ),
                Match(ast.Repeat(ast.Letter(c), 0, 4)),
            ),
        ),
        ("!{a*} -> G !b", Implies(Not(Match(ast.Star(ast.Letter(a)))), Always(Not(b)))),
        ("a # a comment\n & b", And(a, b)),
    ],
)
def test_precedence_and_synonyms(text, tree):
    assert parse(text) == tree


@pytest.mark.slow
@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(formulas())
def test_printing_round_trips(formula):
    assert parse(ast.to_string(formula)) == formula


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(formulas(), formulas())
def test_printing_with_a_memo_prints_shared_subtrees_alike(
    left: ast.Formula, right: ast.Formula
) -> None:
    # trees that share subtrees (the same objects), printed through one memo
    memo: ast.Printed = {}
    for tree in (left, ast.Until(left, right), ast.Not(ast.And(right, left)), right):
        assert ast.to_string(tree, memo=memo) == ast.to_string(tree)


def test_task_file_statements():
    tf = parse_file(
        """
        # the seed's objects
        exclusive atoms O1, O2 O3 OB
        let safe = G !OB
        let goal = F O3
        task t = goal & safe
        label red, "red cell" -> O1
        ignore DB
        ignore *
        """
    )
    assert tf.atoms == ("O1", "O2", "O3", "OB")
    assert tf.exclusive
    assert [d.name for d in tf.definitions] == ["safe", "goal"]
    (task,) = tf.tasks
    assert task.formula == And(Eventually(Atom("O3")), Always(Not(Atom("OB"))))
    assert task.source == "goal & safe"
    assert tf.bindings == (ast.Binding("red", ("O1",)), ast.Binding("red cell", ("O1",)))
    assert tf.ignored == ("DB",)
    assert tf.ignore_unknown


def test_definitions_may_come_in_any_order_and_inside_regexes():
    tf = parse_file("task t = {ok* ; a} & always\nlet always = G ok\nlet ok = !b")
    assert tf.tasks[0].formula == And(
        Match(ast.Concat(ast.Star(ast.Letter(Not(b))), ast.Letter(a))), Always(Not(b))
    )


# ----------------------------------------------------------------------------- error table


def _rows():
    for message, snippets in SYNTAX_ERRORS:
        for snippet in snippets:
            yield pytest.param(message, snippet, id=f"{message[:30]}|{snippet}")


@pytest.mark.parametrize(("message", "snippet"), list(_rows()))
def test_every_row_of_the_error_table(message, snippet):
    with pytest.raises(TaskSyntaxError) as info:
        parse_file(snippet)
    err = info.value
    pattern = re.escape(message).replace(re.escape("{op}"), "[^']+")
    assert re.fullmatch(pattern, err.message), (err.message, message)
    assert err.line is not None and err.column is not None
    assert err.source_line is not None
    assert "^" in str(err)


def test_expected_formula_after_and_points_after_the_operator():
    with pytest.raises(TaskSyntaxError) as info:
        parse_file("atoms a b\ntask t = F a &\ntask u = b")
    err = info.value
    assert err.message == "expected a formula after '&'"
    assert (err.line, err.column) == (2, 15)
    assert str(err).splitlines() == [
        "line 2, column 15: expected a formula after '&'",
        "    task t = F a &",
        "                  ^",
    ]


def test_errors_name_the_file(tmp_path):
    path = tmp_path / "bad.task"
    path.write_text("task t = (a & b\n", encoding="utf-8")
    with pytest.raises(TaskSyntaxError) as info:
        spec.load(path)
    assert info.value.file == str(path)
    assert str(info.value).startswith(f"{path}, line 1")


@pytest.mark.parametrize(
    ("text", "error", "words"),
    [
        ("atoms a b\ntask t = F c", UnknownNameError, "unknown name 'c'"),
        ("exclusive atoms a b\ntask t = F c", UnknownNameError, "exclusive set must be declared"),
        ("atoms a b\ntask t = Fa", UnknownNameError, "did you mean 'F a'?"),
        ("let x = F x\ntask t = x", DefinitionCycleError, "definition 'x' refers to itself"),
        ("let x = y\nlet y = x | a\ntask t = x", DefinitionCycleError, "x -> y -> x"),
        ("task t = a\ntask t = b", DuplicateNameError, "task 't' is defined twice"),
        ("let s = a\nlet s = b\ntask t = s", DuplicateNameError, "'s' is defined twice"),
        ("atoms a a\ntask t = a", DuplicateNameError, "atom 'a' is declared twice"),
        ("atoms a\natoms b\ntask t = a", DuplicateNameError, "declared twice"),
        ("atoms a\nlet a = G a\ntask t = a", DuplicateNameError, "both an atom and a definition"),
        ("label x -> a\nlabel x -> b\ntask t = a", DuplicateNameError, "bound twice"),
        ("atoms a b\nlabel x -> c\ntask t = a", UnknownNameError, "not a declared atom"),
        ("exclusive atoms a b\nlabel x -> a b\ntask t = a", SpecError, "exclusive"),
        ("", EmptySpecError, "empty file"),
        ("  # only a comment\n", EmptySpecError, "empty file"),
        ("atoms a b\nlet s = a", EmptySpecError, "no task"),
        ("task t = task", TaskSyntaxError, "expected a formula after '='"),
        ("let task = a", TaskSyntaxError, "expected a name after 'let'"),
        ("atoms a F\ntask t = a", TaskSyntaxError, "'F' is a keyword"),
        ("let s = G a\ntask t = {s ; a}", TaskSyntaxError, "must be propositional"),
        ("task t = {a & b*}", TaskSyntaxError, "'&' inside a regular expression joins letters"),
        ("task t = {!(a ; b)}", TaskSyntaxError, "negates a letter"),
        ("task t = {a{3,2}}", TaskSyntaxError, "lower bound exceeds"),
        ("task t = {a{5000}}", TaskSyntaxError, "too large"),
        ("task t = a @ b", TaskSyntaxError, "unexpected character '@'"),
        ("task t = a == b", TaskSyntaxError, "'==' is not an operator"),
        ('label "lava -> a\ntask t = a', TaskSyntaxError, "unterminated string"),
    ],
)
def test_bad_input_is_a_spec_error_in_words(text, error, words):
    with pytest.raises(error) as info:
        parse_file(text)
    assert words in str(info.value)


@pytest.mark.parametrize(
    ("formula", "line", "column"),
    [
        ("F {(a ; b) & c}", 1, 5),  # the parenthesised operand, from its '('
        ("G {!(a ; b)}", 1, 6),
        ("\n  F {a & b*}", 2, 10),
    ],
)
def test_formula_errors_inside_a_regex_point_at_the_operand(formula, line, column):
    # one formula is parsed without tree positions; such errors still have them
    with pytest.raises(TaskSyntaxError) as info:
        parse(formula)
    assert (info.value.line, info.value.column) == (line, column)
    assert str(info.value).endswith(formula.splitlines()[-1] + "\n" + " " * (3 + column) + "^")


def test_non_utf8_file_is_an_encoding_error(tmp_path):
    path = tmp_path / "latin1.task"
    path.write_bytes("task t = F caf\xe9\n".encode("latin-1"))
    with pytest.raises(EncodingError) as info:
        spec.load(path)
    assert "not UTF-8" in str(info.value)
    assert info.value.file == str(path)
    assert (info.value.line, info.value.column) == (1, 15)  # the 15th character


def test_missing_file_is_a_spec_error(tmp_path):
    with pytest.raises(SpecError, match="cannot read"):
        spec.load(tmp_path / "nope.task")


def test_parse_rejects_empty_and_non_strings():
    with pytest.raises(EmptySpecError):
        parse("   ")
    with pytest.raises(SpecError):
        parse(42)  # type: ignore[arg-type]


# ----------------------------------------------------------------------------- fuzzing

TOKENS = [
    "a",
    "b",
    "O1",
    "F",
    "G",
    "X",
    "WX",
    "N",
    "U",
    "R",
    "W",
    "last",
    "true",
    "false",
    "!",
    "~",
    "&",
    "&&",
    "|",
    "||",
    "->",
    "=>",
    "<->",
    "<=>",
    "(",
    ")",
    "{",
    "}",
    ";",
    "*",
    "+",
    "?",
    "{2}",
    "{1,2}",
    "X[!]",
    "GF",
    "task",
    "let",
    "atoms",
    "exclusive",
    "label",
    "ignore",
    "=",
    ",",
    '"x"',
    "#c\n",
    "\n",
    "0",
    "1",
    "@",
    "[",
    "]",
]


def _outcome(fn, text):
    try:
        fn(text)
    except SpecError:
        return "error"
    return "ok"


@settings(max_examples=300, deadline=None)
@given(st.text(max_size=40))
def test_random_strings_raise_only_spec_errors(text):
    _outcome(spec.loads, text)
    _outcome(lambda t: spec.compile(t, max_states=500), text)


@pytest.mark.slow
@settings(max_examples=400, deadline=None)
@given(st.lists(st.sampled_from(TOKENS), max_size=14))
def test_random_token_soup_raises_only_spec_errors(tokens):
    text = " ".join(tokens)
    _outcome(lambda t: spec.loads("task t = " + t, max_states=500), text)
    _outcome(spec.loads, text)
    _outcome(lambda t: spec.compile(t, max_states=500), text)


def test_deep_nesting_is_a_spec_error_not_a_crash():
    for text in ("(" * 5000 + "a" + ")" * 5000, "!" * 5000 + "a", "X " * 3000 + "a"):
        assert _outcome(lambda t: spec.compile(t, max_states=10_000), text) in ("ok", "error")


def test_one_parser_instance_however_it_is_asked_for():
    """The error table names LR states of one parser instance: asking by position or by
    keyword must give the same one (two instances may number their states apart when one
    is loaded from Lark's cache file another process wrote, and the table then matched
    nothing: 'unexpected ')' after '&'' instead of "expected a formula after '&'")."""
    from spec.parse import _parser

    assert _parser(True) is _parser(positions=True, syntax="todirl") is _parser(1, "todirl")
    assert _parser(False) is not _parser(True)

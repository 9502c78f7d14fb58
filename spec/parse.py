"""Parse task files and formulas (Lark, LALR) into the typed AST of ``spec.ast``.

Every Lark exception is caught here and turned into a ``SpecError`` subclass
that names the file, line and column, shows the line with a caret, and says
what was expected in words. The words come from ``SYNTAX_ERRORS``: a table of
bad snippets, each row's message used for every error that leaves the parser
in the same state as one of the row's snippets (Lark's ``match_examples``).

Three readings (``syntax=``, or a file's first statement ``syntax NAME``):
``"todirl"`` (``spec/task.lark``), ``"spot"`` (``spec/spot.lark``) and
``"ltlf2dfa"`` (``spec/ltlf2dfa.lark``), each tool's precedence, associativity,
next operator and words exactly (docs/syntax-compatibility.md). The foreign
operators are desugared here into the nodes of ``spec.ast``: ``a xor b`` is
``!(a <-> b)``, ``a M b`` is ``b U (a & b)``, ltlf2dfa's ``a <-> b <-> c`` is
``(a <-> b) & (b <-> c)``. In todirl's own syntax the forms the tools read
differently draw an ``AmbiguousSyntaxWarning`` (``spec.diagnostics``).
"""

from __future__ import annotations

import itertools
import re
import warnings
from collections.abc import Callable, Iterable
from functools import cache
from pathlib import Path
from typing import Any, Literal

import lark
from lark import Token, Tree

from automata._deep import deep
from spec import ast
from spec.diagnostics import AmbiguousSyntaxWarning
from spec.errors import (
    DefinitionCycleError,
    DuplicateNameError,
    EmptySpecError,
    EncodingError,
    LabelError,
    SpecError,
    TaskSyntaxError,
    UnknownNameError,
)
from spec.limits import check_nesting, check_text_size

__all__ = ["SYNTAXES", "SYNTAX_ERRORS", "Syntax", "file_syntax", "parse", "parse_file", "read_text"]

MAX_REPEAT = 1000  # the largest bound allowed in r{m,n}

Syntax = Literal["todirl", "spot", "ltlf2dfa"]
SYNTAXES: tuple[str, ...] = ("todirl", "spot", "ltlf2dfa")

# The statement words, reserved in every syntax.
STATEMENT_WORDS = frozenset(["atoms", "exclusive", "let", "task", "label", "ignore", "syntax"])

# Reserved words: no atom or definition may be named like one (unless quoted).
KEYWORDS = ast.RESERVED_WORDS

# Words each syntax reads as something other than a name. Spot's scanner makes a
# lone U R V W M (or xor) an operator wherever it stands; ltlf2dfa's cannot lex
# such a word as a name at all.
_RESERVED: dict[str, frozenset[str]] = {
    "todirl": KEYWORDS,
    "spot": STATEMENT_WORDS | frozenset(["U", "R", "V", "W", "M", "xor", "X", "F", "G"]),
    "ltlf2dfa": STATEMENT_WORDS
    | frozenset(["U", "R", "G", "F", "X", "WX", "true", "false", "last"]),
}

# ----------------------------------------------------------------------------- the parser


_GRAMMAR_DIR = Path(__file__).resolve().parent
_GRAMMAR_FILES = {"todirl": "task.lark", "spot": "spot.lark", "ltlf2dfa": "ltlf2dfa.lark"}


@cache
def grammar(syntax: str = "todirl") -> str:
    """The grammar of a syntax (the text of ``spec/task.lark`` for todirl's own)."""
    return (_GRAMMAR_DIR / _GRAMMAR_FILES[syntax]).read_text(encoding="utf-8")


_STATEMENT_TOKENS = ("EXCLUSIVE", "ATOMS", "LET", "TASK", "LABEL", "IGNORE", "SYNTAX")


class _ReservedWords:
    """A Lark post-lexer that keeps every keyword a keyword in every context.

    Lark's contextual lexer would otherwise read ``task`` as a name where no
    statement can start (``task t = a & task u = b``); reserving the words
    makes that error say "expected a formula after '&'".
    """

    def __init__(self, always_accept: tuple[str, ...]) -> None:
        self.always_accept = always_accept

    def process(self, stream: Iterable[Token]) -> Iterable[Token]:
        return stream


_ALWAYS_ACCEPT: dict[str, tuple[str, ...]] = {
    "todirl": (
        *_STATEMENT_TOKENS,
        *("TRUE", "FALSE", "LAST", "F", "G", "X", "WX", "N", "U", "R", "W", "M", "XOR"),
    ),
    "spot": _STATEMENT_TOKENS,
    "ltlf2dfa": _STATEMENT_TOKENS,
}


def _parser(positions: bool = True, syntax: str = "todirl") -> lark.Lark:
    """The LALR parser of a syntax. With ``positions``, every tree carries its line and
    column (``meta``), which only errors and task sources read: one formula is parsed
    without them (no position bookkeeping per node), and again with them if an error
    must point into it.

    One instance per (positions, syntax) and process, however it is asked for: the error
    table (:func:`_example_errors`) names LR states, and two instances of one grammar
    may number them apart (a table built here and one loaded from Lark's cache file,
    which another process may have written with other set orders).
    """
    return _build_parser(bool(positions), str(syntax))


@cache
def _build_parser(positions: bool, syntax: str) -> lark.Lark:
    """:func:`_parser`, built once per (positions, syntax)."""
    return lark.Lark(
        grammar(syntax),
        parser="lalr",
        lexer="contextual",
        start=["start", "formula"],
        propagate_positions=positions,
        postlex=_ReservedWords(_ALWAYS_ACCEPT[syntax]),
        import_paths=[str(_GRAMMAR_DIR)],
        cache=True,  # LALR tables cached in the temp dir: not rebuilt in every process
    )


# ----------------------------------------------------------------------------- syntax error table

# (message, bad snippets). "{op}" in a message is replaced by the token just
# before the error. Snippets are whole files; the tests check every row.
SYNTAX_ERRORS: tuple[tuple[str, tuple[str, ...]], ...] = (
    (
        "expected a formula after '{op}'",
        (
            "task t = a &",
            "task t = a |",
            "task t = a ->",
            "task t = a <->",
            "task t = a U",
            "task t = a R",
            "task t = a W",
            "task t = a M",
            "task t = a xor",
            "task t = a ^",
            "task t = a & )",
            "task t = a | )",
            "task t = !",
            "task t = X",
            "task t = F",
            "task t = G",
            "task t = WX",
            "task t = N",
            "task t = GF",
            "task t = X[!]",
            "task t = (",
            "task t = ! )",
            "task t = F )",
            "task t = a & }",
            "task t = a U )",
        ),
    ),
    (
        "expected a formula after '='",
        ("task t =", "let s =", "task t = )", "let s = )"),
    ),
    ("expected a name after '{op}'", ("task = a", "task", "let = a", "let")),
    (
        "expected '=' after the name (write: task name = formula)",
        ("task t F a", "task t", "let s G a", "let s"),
    ),
    ("missing ')'", ("task t = (a & b", "task t = F(a", "task t = (a b", "task t = G(a -> F b")),
    ("unbalanced ')': there is no '(' to close", ("task t = a)", "task t = (a))")),
    (
        "two formulas in a row: expected an operator (such as & | -> U) between them",
        ("task t = a b", "task t = F a G b", "task t = (a) (b)", "task t = a !b"),
    ),
    (
        "expected a statement: atoms, exclusive atoms, let, task, label or ignore",
        ("a", "F a", "= a", "t = a", "(a)"),
    ),
    ("expected 'atoms' after 'exclusive'", ("exclusive", "exclusive O1")),
    ("expected atom names after 'atoms'", ("atoms", "atoms task t = a", "atoms = a")),
    (
        "missing '}' at the end of the regular expression",
        ("task t = {a ; b", "task t = {a", "task t = {a*", "task t = {a b}"),
    ),
    (
        "expected a regular expression after '{op}'",
        (
            "task t = {a ;}",
            "task t = {a | }",
            "task t = {}",
            "task t = {a & }",
            "task t = {!}",
            "task t = {(}",
            "task t = {a ; ;}",
        ),
    ),
    (
        "'{' cannot open a regular expression inside another; group with parentheses",
        ("task t = {a ; {b}}", "task t = {{a}}"),
    ),
    (
        "expected a repetition count: {m}, {m,}, {,n} or {m,n} with whole numbers",
        ("task t = {a{}}", "task t = {a{x}}", "task t = {a{1,x}}", "task t = {a{1 2}}"),
    ),
    (
        "expected atom names after '->' in a label binding",
        ("label lava ->", "label lava -> task t = a"),
    ),
    (
        "expected '->' and the atoms the label makes true (write: label name -> atom)",
        ("label lava", "label lava OB = a", "label lava task t = a"),
    ),
    ("expected label names (or '*') after 'ignore'", ("ignore", "ignore task t = a")),
    ("expected a label name after 'label'", ("label", "label -> OB")),
    ("expected a syntax after 'syntax': todirl, spot or ltlf2dfa", ("syntax", "syntax task t = a")),
)

# The rows that hold for one formula too (``parse``): the snippets of a task's formula.
_FORMULA_PREFIX = "task t = "


_TOKEN_RE = re.compile(
    r'\s+|#[^\n]*|"[^"\n]*"|<-->|<->|<=>|-->|->|=>|&&|\|\||/\\|\\/|\[\]|<>|'
    r"X\s*\[!\]|[A-Za-z_.][A-Za-z0-9_.]*|[0-9]+|."
)


def _token_before(text: str, pos: int) -> tuple[str, int] | None:
    """The last token (text, end offset) that ends at or before ``pos``, comments skipped."""
    last: tuple[str, int] | None = None
    for match in _TOKEN_RE.finditer(text, 0, pos):
        piece = match.group()
        if piece.isspace() or piece.startswith("#"):
            continue
        last = (piece, match.end())
    return last


def _line_col(text: str, pos: int) -> tuple[int, int]:
    line = text.count("\n", 0, pos) + 1
    column = pos - (text.rfind("\n", 0, pos) + 1) + 1
    return line, column


def _source_line(text: str, line: int) -> str:
    lines = text.splitlines() or [""]
    return lines[line - 1] if 0 < line <= len(lines) else ""


def _match_examples(
    err: lark.exceptions.UnexpectedInput, start: str, positions: bool = True
) -> str | None:
    """The ``SYNTAX_ERRORS`` message whose snippets fail in the parser state of ``err``.

    Like Lark's ``UnexpectedInput.match_examples`` (same parser state and the same
    set of acceptable tokens; an example failing on the very same token wins),
    written out here because Lark's own version crashes while logging a mismatch.
    """
    state = getattr(err, "state", None)
    if state is None:
        return None
    accepts = getattr(err, "accepts", None)
    token = getattr(err, "token", None)
    candidate = None
    # the same LR state (the stack below it may differ: errors in a later statement
    # match the one-statement snippets of the table)
    for message, position, other_accepts, other_token in _example_errors(start, positions):
        if position != state.position or other_accepts != accepts:
            continue
        if token is not None and other_token == token:
            return message
        candidate = candidate or message
    return candidate


@cache
def _example_errors(
    start: str, positions: bool = True
) -> tuple[tuple[str, int, object, object], ...]:
    """(message, LR state, acceptable tokens, failing token) of every snippet of the table
    (for ``start="formula"``: of the snippets of one task's formula, prefix removed), in
    the numbering of the parser with or without ``positions`` (the two number apart)."""
    rows = []
    for message, examples in SYNTAX_ERRORS:
        for example in examples:
            if start == "formula":
                if not example.startswith(_FORMULA_PREFIX) or message.endswith("'='"):
                    continue
                example = example[len(_FORMULA_PREFIX) :]
            try:
                _parser(positions).parse(example, start=start)
            except lark.exceptions.UnexpectedInput as other:
                other_state = getattr(other, "state", None)
                if other_state is not None:
                    rows.append(
                        (
                            message,
                            other_state.position,
                            getattr(other, "accepts", None),
                            getattr(other, "token", None),
                        )
                    )
    return tuple(rows)


def _describe(token: Token | None) -> str:
    if token is None or token.type == "$END":
        return "the end of the input"
    return f"'{token}'"


def _syntax_error(
    err: lark.exceptions.UnexpectedInput,
    text: str,
    file: str | None,
    start: str,
    syntax: str = "todirl",
    positions: bool = True,
) -> SpecError:
    """Translate a Lark exception into a ``TaskSyntaxError`` with words and a caret."""
    pos = getattr(err, "pos_in_stream", None)
    token = getattr(err, "token", None)
    if isinstance(token, Token) and token.start_pos is not None:
        pos = token.start_pos
    at_end = token is not None and token.type == "$END"
    if pos is None or at_end:
        pos = len(text.rstrip())
        at_end = True
    if isinstance(err, lark.exceptions.UnexpectedCharacters):
        char = text[pos] if pos < len(text) else ""
        if char == '"':
            message = "unterminated string: a label name in quotes must end on the same line"
        else:
            message = _foreign_character(text, pos, syntax) or (
                f"unexpected character {char!r}: not part of the task language"
            )
    else:
        label = None
        if isinstance(token, Token) and token.type != "$END":
            label = _foreign_character(text, pos, syntax)  # a word the syntax cannot read
        if label is None and syntax == "todirl":
            label = _match_examples(err, start, positions)
        expected = getattr(err, "expected", None) or set()
        if text.startswith("==", pos):
            label = "'==' is not an operator: write '<->' for 'if and only if'"
        elif (
            label is None
            and isinstance(token, Token)
            and str(token) in _RESERVED[syntax]
            and "NAME" in expected
        ):
            label = f"'{token}' is a keyword of the language and cannot be used as a name"
        before = _token_before(text, pos)
        if label is None and at_end:
            label = _at_end(text, before)
        if label is not None:
            message = label.replace("{op}", before[0] if before else "")
            if " after '" in label and before is not None:
                pos = before[1]  # point just after the operator that lacks its operand
        else:
            message = f"unexpected {_describe(token)}"
            if before is not None:
                message += f" after '{before[0]}'"
    line, column = _line_col(text, pos)
    return TaskSyntaxError(
        message, file=file, line=line, column=column, source_line=_source_line(text, line)
    )


# What stands before the end of a formula that lacks its operand (every syntax's).
_OPERATORS = frozenset(
    [
        "&",
        "&&",
        "|",
        "||",
        "^",
        "->",
        "=>",
        "-->",
        "<->",
        "<=>",
        "<-->",
        "!",
        "~",
        "/\\",
        "\\/",
        "+",
        "*",
        "(",
        "=",
        "[]",
        "<>",
        "()",
        "U",
        "R",
        "W",
        "M",
        "V",
        "X",
        "F",
        "G",
        "WX",
        "N",
        "xor",
    ]
)


_BRACKETS = {"(": "(", ")": "(", "{": "{", "}": "{"}


def _at_end(text: str, before: tuple[str, int] | None) -> str | None:
    """Words for an input that ends too early, when no row of the table says more:
    after an operator, a formula is missing; otherwise an open '(' or '{'."""
    if before is None:
        return None
    last = before[0]
    if last in _OPERATORS or re.fullmatch(r"[FGX]+|X\s*\[!\]", last):
        return "expected a formula after '{op}'"
    depth = {"(": 0, "{": 0}
    for match in _TOKEN_RE.finditer(text):
        piece = match.group()
        if piece in _BRACKETS:
            opening = _BRACKETS[piece]
            depth[opening] += 1 if piece == opening else -1
    if depth["("] > 0:
        return "missing ')'"
    if depth["{"] > 0:
        return "missing '}' at the end of the regular expression"
    return None


# Spot's spellings that todirl's syntax lacks, and what to write instead.
_SPOT_SPELLINGS = {
    "-->": "'->'",
    "<-->": "'<->'",
    "/\\": "'&'",
    "\\/": "'|'",
    "[]": "'G'",
    "<>": "'F'",
    "V": "'R'",
}


def _foreign_character(text: str, pos: int, syntax: str) -> str | None:
    """What a character that the syntax has no use for means in another one, or None."""
    if pos >= len(text):
        return None
    char = text[pos]
    word = re.match(r"[A-Za-z0-9_.]+", text[pos:])
    if syntax == "todirl":
        spelling = word.group() if word is not None else text[pos : pos + 4]
        for spot, ours in _SPOT_SPELLINGS.items():
            if spelling == spot or (word is None and spelling.startswith(spot)):
                return (
                    f"'{spot}' is Spot's spelling: write {ours}, or start the file with "
                    "'syntax spot' (or pass syntax=\"spot\") to read Spot's syntax"
                )
        return None
    if syntax == "spot":
        if char in "{;:":
            return (
                f"'{char}': Spot's SERE operators ({{...}}, ;, :) are not read by syntax "
                "spot (Spot's {r} is not todirl's {r}); write the formula in todirl syntax"
            )
        if char == "[":
            return (
                "Spot's X[n], F[n..m] and G[n..m] are not read by syntax spot: write "
                "them out (X X a; X(a | X a))"
            )
        return None
    if syntax == "ltlf2dfa":
        if word is not None and word.group() in ("xor", "M", "W", "N", "V"):
            return (
                f"ltlf2dfa has no operator '{word.group()}' (only ! & | -> <-> X WX F G U R "
                "and last): write the formula in todirl or Spot syntax"
            )
        if char == "{":
            return "ltlf2dfa has no regular expressions: write {...} in todirl syntax"
        if word is not None and char.isdigit():
            return "ltlf2dfa has no constants 1 and 0: write true or false"
        if word is not None and char.isupper():
            name = word.group()
            if re.match(r"(WX|[UGFXR])[a-z]", name):
                return (
                    f"ltlf2dfa reads '{name}' as neither an operator nor an atom: an "
                    "operator letter must not be followed by a lower-case letter; "
                    f"write '{name[: 2 if name.startswith('WX') else 1]} "
                    f"{name[2 if name.startswith('WX') else 1 :]}'"
                )
            return (
                f"'{name}' is not an ltlf2dfa atom (atoms are lower case: [a-z][a-z0-9_]*); "
                f'write "{name}" in quotes for an atom of that name'
            )
    return None


def _lark_parse(
    text: str, file: str | None, start: str, positions: bool = True, syntax: str = "todirl"
) -> Tree:
    check_text_size(text, file, whole_file=start == "start")
    try:
        tree = _parser(positions, syntax).parse(text, start=start)
    except lark.exceptions.UnexpectedInput as err:
        raise _syntax_error(err, text, file, start, syntax, positions) from None
    except lark.exceptions.LarkError as err:  # pragma: no cover - any other Lark failure
        raise TaskSyntaxError(f"cannot parse: {err}", file=file) from None
    except RecursionError:
        raise TaskSyntaxError("the input is nested too deeply", file=file) from None
    check_nesting(tree, text, file)
    return tree


# ----------------------------------------------------------------------------- tree -> AST


class _NoPositions(Exception):
    """An error must point into a tree that was parsed without positions."""


class _Builder:
    """Turns Lark trees into AST nodes (names left unresolved as ``ast.Name``; a quoted
    name keeps its quotes there, so that it resolves to an atom, never a definition)."""

    def __init__(self, text: str, file: str | None, syntax: str = "todirl") -> None:
        self.text = text
        self.file = file
        self.syntax = syntax
        self.reserved = _RESERVED[syntax]

    def error(self, cls: type[SpecError], message: str, line: int, column: int) -> SpecError:
        return cls(
            message,
            file=self.file,
            line=line,
            column=column,
            source_line=_source_line(self.text, line),
        )

    def at(self, node: Tree | Token, cls: type[SpecError], message: str) -> SpecError:
        if isinstance(node, Token):
            return self.error(cls, message, node.line or 1, node.column or 1)
        if node.meta.empty:  # tokens always have positions, trees only when asked
            raise _NoPositions
        return self.error(cls, message, node.meta.line, node.meta.column)

    def check_name(self, token: Token) -> None:
        if str(token) in self.reserved:
            reading = "" if self.syntax == "todirl" else f" (syntax {self.syntax})"
            raise self.at(
                token,
                TaskSyntaxError,
                f"'{token}' is a keyword of the language{reading} and cannot be used as a "
                f'name; write "{token}" in quotes for an atom of that name',
            )

    # -- formulas

    def formula(self, tree: Tree) -> ast.Formula:
        kind = tree.data
        kids: list[Any] = tree.children
        if kind == "name":
            token = kids[0]
            self.check_name(token)
            return ast.Name(str(token), token.line, token.column)
        if kind == "quoted":
            token = kids[0]
            if len(str(token)) == 2:
                raise self.at(token, TaskSyntaxError, 'an atom name in quotes cannot be empty ("")')
            return ast.Name(str(token), token.line, token.column)
        if kind == "true":
            return ast.Const(True)
        if kind == "false":
            return ast.Const(False)
        if kind == "last":
            return ast.Last()
        if kind == "not_":
            return ast.Not(self.formula(kids[1]))
        if kind == "unop":
            return _UNARY[kids[0].type](self.formula(kids[1]))
        if kind == "strong_next":
            return ast.Next(self.formula(kids[-1]))
        if kind == "chain":
            node = self.formula(kids[1])
            for op in reversed(str(kids[0])):
                node = _UNARY[op](node)
            return node
        if kind in _BINARY_RULES:
            left, op, right = kids
            cls = _BINARY_RULES[kind] if kind not in ("binary", "arrow") else _BINARY[op.type]
            return cls(self.formula(left), self.formula(right))
        if kind == "xor":  # a xor b = !(a <-> b)
            return ast.Not(ast.Iff(self.formula(kids[0]), self.formula(kids[2])))
        if kind in _CHAINS:  # ltlf2dfa's n-ary operators: operands between the operators
            return _CHAINS[kind]([self.formula(k) for k in kids[::2]])
        if kind == "match":
            return ast.Match(self.regex(kids[0]))
        raise self.at(tree, TaskSyntaxError, f"unexpected construct {kind!r}")  # pragma: no cover

    # -- regular expressions

    def regex(self, tree: Tree) -> ast.Regex:
        kind = tree.data
        kids: list[Any] = tree.children
        if kind in ("name", "true", "false"):
            return ast.Letter(self.formula(tree))
        if kind == "r_union":
            return ast.Union(self.regex(kids[0]), self.regex(kids[2]))
        if kind == "r_concat":
            return ast.Concat(self.regex(kids[0]), self.regex(kids[1]))
        if kind == "r_and":
            left, right = self.regex(kids[0]), self.regex(kids[2])
            for side, node in ((left, kids[0]), (right, kids[2])):
                if not isinstance(side, ast.Letter):
                    raise self.at(
                        node,
                        TaskSyntaxError,
                        "'&' inside a regular expression joins letters (one step each), "
                        "not sequences; use & outside the braces: {r1} & {r2}",
                    )
            return ast.Letter(ast.And(left.formula, right.formula))  # type: ignore[union-attr]
        if kind == "r_not":
            arg = self.regex(kids[1])
            if not isinstance(arg, ast.Letter):
                raise self.at(
                    kids[1],
                    TaskSyntaxError,
                    "'!' inside a regular expression negates a letter (one step), "
                    "not a sequence; use ! outside the braces: !{r}",
                )
            return ast.Letter(ast.Not(arg.formula))
        if kind == "r_star":
            return ast.Star(self.regex(kids[0]))
        if kind == "r_plus":
            return ast.Repeat(self.regex(kids[0]), 1, None)
        if kind == "r_optional":
            return ast.Repeat(self.regex(kids[0]), 0, 1)
        counts = [self.count(k) for k in kids[1:]]
        if kind == "r_exactly":
            low, high = counts[0], counts[0]
        elif kind == "r_at_least":
            low, high = counts[0], None
        elif kind == "r_at_most":
            low, high = 0, counts[0]
        else:
            low, high = counts
            if low > high:
                raise self.at(
                    kids[1],
                    TaskSyntaxError,
                    f"empty repetition {{{low},{high}}}: the lower bound exceeds the upper one",
                )
        return ast.Repeat(self.regex(kids[0]), low, high)

    def count(self, token: Token) -> int:
        text = str(token).lstrip("0") or "0"
        if len(text) > len(str(MAX_REPEAT)) or int(text) > MAX_REPEAT:  # int() has a digit limit
            shown = text if len(text) <= 12 else f"{text[:12]}... ({len(text)} digits)"
            raise self.at(
                token,
                TaskSyntaxError,
                f"repetition count {shown} is too large (at most {MAX_REPEAT})",
            )
        return int(text)


def _strong_release(left: ast.Formula, right: ast.Formula) -> ast.Formula:
    """``left M right`` (Spot's strong release) = ``right U (left & right)``."""
    return ast.Until(right, ast.And(left, right))


# Operators by token type: todirl's (the letters; OPCHAIN reads its letters here too),
# Spot's (S_*: its X is the weak next) and ltlf2dfa's (L_*).
_UNARY: dict[str, Callable[[ast.Formula], ast.Formula]] = {
    "X": ast.Next,
    "WX": ast.WeakNext,
    "N": ast.WeakNext,
    "F": ast.Eventually,
    "G": ast.Always,
    "S_X": ast.WeakNext,
    "S_F": ast.Eventually,
    "S_G": ast.Always,
    "L_NEXT": ast.Next,
    "L_WEAK_NEXT": ast.WeakNext,
    "L_EVENTUALLY": ast.Eventually,
    "L_ALWAYS": ast.Always,
}
_BINARY_RULES: dict[str, Any] = {
    "iff": ast.Iff,
    "implies": ast.Implies,
    "or_": ast.Or,
    "and_": ast.And,
    "binary": None,  # by the operator: _BINARY
    "arrow": None,
}
_BINARY: dict[str, Callable[[ast.Formula, ast.Formula], ast.Formula]] = {
    "U": ast.Until,
    "R": ast.Release,
    "W": ast.WeakUntil,
    "M": _strong_release,
    "S_U": ast.Until,
    "S_R": ast.Release,
    "S_W": ast.WeakUntil,
    "S_M": _strong_release,
    "IMPLIES": ast.Implies,
    "S_IMPLIES": ast.Implies,
    "S_IFF": ast.Iff,
}


def _fold_left(cls: Callable[[ast.Formula, ast.Formula], ast.Formula]) -> Any:
    def fold(operands: list[ast.Formula]) -> ast.Formula:
        node = operands[0]
        for operand in operands[1:]:
            node = cls(node, operand)
        return node

    return fold


def _fold_right(cls: Callable[[ast.Formula, ast.Formula], ast.Formula]) -> Any:
    def fold(operands: list[ast.Formula]) -> ast.Formula:
        node = operands[-1]
        for operand in reversed(operands[:-1]):
            node = cls(operand, node)
        return node

    return fold


def _all_equal(operands: list[ast.Formula]) -> ast.Formula:
    """ltlf2dfa's ``a <-> b <-> c``: all operands have the same value, i.e.
    ``(a <-> b) & (b <-> c)`` (for two operands, ``a <-> b``)."""
    pairs = [ast.Iff(x, y) for x, y in itertools.pairwise(operands)]
    return _fold_left(ast.And)(pairs)


# ltlf2dfa's n-ary rules, as ltlf2dfa translates its n-ary nodes: -> folds to the left,
# U and R to the right, <-> means "all equal"; & and | are associative.
_CHAINS: dict[str, Callable[[list[ast.Formula]], ast.Formula]] = {
    "all_equal": _all_equal,
    "implies_left": _fold_left(ast.Implies),
    "or_n": _fold_left(ast.Or),
    "and_n": _fold_left(ast.And),
    "until_right": _fold_right(ast.Until),
    "release_right": _fold_right(ast.Release),
}


# ----------------------------------------------------------------------------- name resolution


class _Resolver:
    """Replaces ``Name`` nodes by atoms or by the (resolved) definitions they name."""

    def __init__(
        self,
        builder: _Builder,
        atoms: tuple[str, ...] | None,
        exclusive: bool,
        definitions: dict[str, tuple[ast.Formula, Token]],
    ) -> None:
        self.builder = builder
        self.checked: set[str] = set()  # undeclared names looked at for a warning
        self.atoms = atoms
        self.atom_set = frozenset(atoms) if atoms is not None else None
        self.exclusive = exclusive
        self.raw = definitions
        self.done: dict[str, ast.Formula] = {}
        self.stack: list[str] = []

    def definition(self, name: str) -> ast.Formula:
        if name in self.done:
            return self.done[name]
        raw, token = self.raw[name]
        if name in self.stack:
            cycle = [*self.stack[self.stack.index(name) :], name]
            if len(cycle) == 2:
                message = f"definition '{name}' refers to itself"
            else:
                message = "definitions refer to each other in a cycle: " + " -> ".join(cycle)
            raise self.builder.at(token, DefinitionCycleError, message)
        self.stack.append(name)
        resolved = self.resolve(raw)
        self.stack.pop()
        self.done[name] = resolved
        return resolved

    def name(self, node: ast.Name, in_regex: bool) -> ast.Formula:
        if node.name.startswith('"'):  # a quoted name: always an atom
            name = node.name[1:-1]
            if self.atom_set is None or name in self.atom_set:
                return ast.Atom(name)
            raise self.builder.error(UnknownNameError, self.unknown(name), node.line, node.column)
        if node.name in self.raw:
            resolved = self.definition(node.name)
            if in_regex and not ast.is_propositional(resolved):
                raise self.builder.error(
                    SpecError if False else TaskSyntaxError,
                    f"'{node.name}' is a temporal formula; a letter of a regular expression "
                    "must be propositional (atoms, true, false, ! & |)",
                    node.line,
                    node.column,
                )
            return resolved
        if self.atom_set is None:
            if self.builder.syntax == "todirl" and node.name not in self.checked:
                self.warn_name(node)
            return ast.Atom(node.name)
        if node.name in self.atom_set:
            return ast.Atom(node.name)
        raise self.builder.error(UnknownNameError, self.unknown(node.name), node.line, node.column)

    def warn_name(self, node: ast.Name) -> None:
        """Warn of an undeclared name that Spot or ltlf2dfa would not read as one atom:
        an operator chain (``GFa``: Spot reads G F a) or a constant in another case
        (``True``: true in both)."""
        name = node.name
        self.checked.add(name)
        if name.lower() in ("true", "false", "last"):
            readers = "ltlf2dfa reads" if name.lower() == "last" else "Spot and ltlf2dfa read"
            message = (
                f"'{name}' is read as an atom named {name}; {readers} it as the constant "
                f"'{name.lower()}': write '{name.lower()}' for the constant, or declare the "
                f"atoms (atoms {name} ...) to keep the atom"
            )
        elif name[0] in "FGX" and not (len(name) > 1 and name[1].isdigit()):
            ops = re.match(r"[FGX]*", name).group()  # type: ignore[union-attr]
            rest = name[len(ops) :]
            spot = " ".join([*ops, rest]) if rest else " ".join(ops)
            message = (
                f"'{name}' is read as an atom named {name}; Spot reads it as '{spot}': "
                f"write '{spot}' for the operators, or declare the atoms (atoms {name} "
                f'...) or write "{name}" in quotes to keep the atom'
            )
        else:
            return
        builder = self.builder
        warnings.warn(
            AmbiguousSyntaxWarning(
                message,
                file=builder.file,
                line=node.line,
                column=node.column,
                source_line=_source_line(builder.text, node.line),
            ),
            stacklevel=5,
        )

    def unknown(self, name: str) -> str:
        kind = "exclusive atoms" if self.exclusive else "atoms"
        assert self.atoms is not None
        message = (
            f"unknown name '{name}': not one of the declared {kind} "
            f"({', '.join(self.atoms) or 'none'}) nor a definition"
        )
        if self.exclusive:
            message += "; every atom of an exclusive set must be declared"
        known = self.atom_set | set(self.raw) if self.atom_set is not None else set(self.raw)
        if len(name) > 1 and name[0] in "FGX" and name[1:] in known:
            message += f"; did you mean '{name[0]} {name[1:]}'?"
        elif name.lower() in ("true", "false", "last") and name != name.lower():
            message += f"; did you mean the constant '{name.lower()}'?"
        return message

    def resolve(self, node: ast.Formula, in_regex: bool = False) -> ast.Formula:
        if isinstance(node, ast.Name):
            return self.name(node, in_regex)
        if isinstance(node, (ast.Atom, ast.Const, ast.Last)):
            return node
        if isinstance(node, ast.Match):
            return ast.Match(self.regex(node.regex))
        if isinstance(node, (ast.Not, ast.Next, ast.WeakNext, ast.Eventually, ast.Always)):
            return type(node)(self.resolve(node.arg, in_regex))
        return type(node)(
            self.resolve(node.left, in_regex),  # type: ignore[union-attr,call-arg]
            self.resolve(node.right, in_regex),
        )  # type: ignore[union-attr]

    def regex(self, node: ast.Regex) -> ast.Regex:
        if isinstance(node, ast.Letter):
            return ast.Letter(self.resolve(node.formula, in_regex=True))
        if isinstance(node, (ast.Concat, ast.Union)):
            return type(node)(self.regex(node.left), self.regex(node.right))
        if isinstance(node, ast.Star):
            return ast.Star(self.regex(node.arg))
        return ast.Repeat(self.regex(node.arg), node.low, node.high)


# ----------------------------------------------------------------------------- public API


def read_text(data: bytes, file: str | None = None) -> str:
    """Decode a task file's bytes as UTF-8 (a leading BOM is allowed).

    Raises:
        EncodingError: the bytes are not UTF-8, with the line and column of the first bad byte.
    """
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as err:
        good = data[: err.start].decode("utf-8", errors="replace")
        line, column = _line_col(good, len(good))
        raise EncodingError(
            f"not UTF-8 text: byte 0x{data[err.start]:02x} cannot be decoded",
            file=file,
            line=line,
            column=column,
        ) from None


def check_syntax(syntax: object) -> str:
    """``syntax`` itself if it names a syntax (``SYNTAXES``), else a ``SpecError``."""
    if syntax not in SYNTAXES:
        raise SpecError(f"unknown syntax {syntax!r}: use one of {', '.join(SYNTAXES)}")
    return syntax  # type: ignore[return-value]


def parse(
    formula: str, *, atoms: Iterable[str] | None = None, syntax: Syntax = "todirl"
) -> ast.Formula:
    """Parse one formula (no ``task``/``let`` statements) into an AST.

    Args:
        formula: e.g. ``"F(O1 & F O2) & G !OB"``.
        atoms: if given, the only names allowed; otherwise every name is an atom.
        syntax: whose conventions to read it with: ``"todirl"`` (ours), ``"spot"`` or
            ``"ltlf2dfa"`` (docs/syntax-compatibility.md).

    Returns:
        The formula's AST, with ``ast.Atom`` leaves.

    Raises:
        SpecError: a syntax error or an unknown name, with line, column and caret.

    Warns:
        AmbiguousSyntaxWarning: in todirl's syntax, a form that Spot or ltlf2dfa read
            otherwise (an unparenthesised chain of -> and <->, an undeclared name such
            as ``GFa`` or ``True``).

    >>> parse("!a U b")
    Until(left=Not(arg=Atom(name='a')), right=Atom(name='b'))
    >>> parse("a -> b <-> c", syntax="spot")
    Implies(left=Atom(name='a'), right=Iff(left=Atom(name='b'), right=Atom(name='c')))
    """
    if not isinstance(formula, str):
        raise SpecError(f"a formula must be a string, not {type(formula).__name__}")
    check_syntax(syntax)
    if not formula.strip() or not re.sub(r"#[^\n]*", "", formula).strip():
        raise EmptySpecError("empty formula: nothing to compile")
    return _parse_formula(formula, None if atoms is None else tuple(atoms), syntax)


def _parse_formula(
    formula: str, declared: tuple[str, ...] | None, syntax: str, *, chains: bool = True
) -> ast.Formula:
    """``parse`` once its arguments are checked; ``chains``: warn of -> / <-> chains
    (off where a chain warning reads a chain in each syntax)."""
    builder = _Builder(formula, None, syntax)
    tree = _lark_parse(formula, None, "formula", positions=False, syntax=syntax)
    if syntax == "todirl" and chains:
        _warn_arrow_chains(builder, 0, len(formula))

    def build() -> ast.Formula:
        try:
            raw = builder.formula(tree)
        except _NoPositions:  # raises the error again, now with its line and column
            raw = builder.formula(_lark_parse(formula, None, "formula", syntax=syntax))
        return _Resolver(builder, declared, False, {}).resolve(raw)

    try:
        return deep(build)  # nesting up to spec.limits.MAX_NESTING
    except RecursionError:
        raise TaskSyntaxError("the formula is nested too deeply") from None


_ARROWS = frozenset(["->", "=>", "<->", "<=>"])


def _warn_arrow_chains(builder: _Builder, start: int, end: int) -> None:
    """Warn at each unparenthesised chain of -> and <-> in ``text[start:end]`` (one
    formula of todirl's syntax). These are the loosest operators, so two of them in
    the same parentheses are always one chain, which the tools group differently."""
    text = builder.text
    if text.find("->", start, end) < 0 and text.find("=>", start, end) < 0:  # the usual case
        return
    # per open parenthesis: [arrows seen, where the group starts, the second arrow]
    groups: list[list[Any]] = [[0, start, None]]
    for match in _TOKEN_RE.finditer(text, start, end):
        piece = match.group()
        if piece in ("(", "{"):
            groups.append([0, match.end(), None])
        elif piece in (")", "}") and len(groups) > 1:
            _, begin, second = groups.pop()
            _warn_chain(builder, begin, second, match.start())
        elif piece in _ARROWS:
            groups[-1][0] += 1
            if groups[-1][0] == 2:
                groups[-1][2] = match.start()
    while groups:
        _, begin, second = groups.pop()
        _warn_chain(builder, begin, second, end)


def _warn_chain(builder: _Builder, start: int, second: int | None, end: int) -> None:
    """The warning for one group ``text[start:end]`` whose second arrow is at ``second``:
    how todirl, Spot and ltlf2dfa each group it (those that can read the group). None
    if they all read it alike (``a <-> b -> c``)."""
    if second is None:
        return
    text = builder.text
    chain = " ".join(re.sub(r"#[^\n]*", " ", text[start:end]).split())
    readings, trees = [], []
    for syntax, who in (
        ("todirl", "read here as"),
        ("spot", "Spot reads"),
        ("ltlf2dfa", "ltlf2dfa reads"),
    ):
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", AmbiguousSyntaxWarning)
                tree = _parse_formula(chain, None, syntax, chains=False)
        except SpecError:
            continue  # a group that tool cannot read (its words, a regex)
        readings.append(f"{who} {_grouped(tree)}")
        trees.append(tree)
    if all(tree == trees[0] for tree in trees):
        return
    line, column = _line_col(text, second)
    warnings.warn(
        AmbiguousSyntaxWarning(
            f"an unparenthesised chain of '->' and '<->': {'; '.join(readings)}: add parentheses",
            file=builder.file,
            line=line,
            column=column,
            source_line=_source_line(text, line),
        ),
        stacklevel=5,
    )


def _grouped(node: ast.Formula) -> str:
    """``node`` printed with parentheses around every ->, <-> and & of arrows in it."""
    if isinstance(node, (ast.Implies, ast.Iff)) or (
        isinstance(node, ast.And) and isinstance(node.left, ast.Iff)  # ltlf2dfa's all equal
    ):
        op = {ast.Implies: "->", ast.Iff: "<->", ast.And: "&"}[type(node)]
        sides = []
        for side in (node.left, node.right):
            text = _grouped(side)
            sides.append(f"({text})" if isinstance(side, (ast.Implies, ast.Iff, ast.And)) else text)
        return f"{sides[0]} {op} {sides[1]}"
    return ast.to_string(node)


_SYNTAX_STATEMENT = re.compile(r"(?:\s|#[^\n]*)*syntax\b\s*([^\s#]*)")


def file_syntax(text: str, default: Syntax = "todirl", file: str | None = None) -> str:
    """The syntax a task file's formulas are read with: its first statement's
    ``syntax NAME`` if it has one, else ``default``.

    Raises:
        TaskSyntaxError: ``syntax`` followed by a name that is not a syntax.
    """
    check_syntax(default)
    match = _SYNTAX_STATEMENT.match(text)
    if match is None:
        return default
    name = match.group(1)
    if not name or name in STATEMENT_WORDS:  # the parser says what is missing
        return default
    if name not in SYNTAXES:
        line, column = _line_col(text, match.start(1))
        raise TaskSyntaxError(
            f"unknown syntax '{name}': write syntax todirl, syntax spot or syntax ltlf2dfa",
            file=file,
            line=line,
            column=column,
            source_line=_source_line(text, line),
        )
    return name


def _clean_source(text: str) -> str:
    return " ".join(re.sub(r"#[^\n]*", " ", text).split())


def parse_file(text: str, file: str | None = None, *, syntax: Syntax = "todirl") -> ast.TaskFile:
    """Parse the text of a ``.task`` file into a ``TaskFile`` with resolved names.

    Args:
        text: the file's text.
        file: its name, for error messages.
        syntax: the syntax of its formulas unless its first statement is ``syntax NAME``
            (see :func:`parse`).

    Raises:
        SpecError: syntax errors, unknown names, cyclic or duplicate definitions, duplicate
            tasks, an empty file, bad label bindings; each with file, line, column and caret.

    Warns:
        AmbiguousSyntaxWarning: as :func:`parse`.
    """
    if not isinstance(text, str):
        raise SpecError(f"a task file's text must be a string, not {type(text).__name__}")
    if not re.sub(r"#[^\n]*", "", text).strip():
        raise EmptySpecError("empty file: no atoms, definitions or tasks", file=file)
    syntax = file_syntax(text, syntax, file)  # type: ignore[assignment]
    tree = _lark_parse(text, file, "start", syntax=syntax)
    builder = _Builder(text, file, syntax)
    try:
        return deep(_file, tree, text, builder)  # nesting up to spec.limits.MAX_NESTING
    except RecursionError:
        raise TaskSyntaxError("the file is nested too deeply", file=file) from None


def _file(tree: Tree, text: str, builder: _Builder) -> ast.TaskFile:
    atoms: tuple[str, ...] | None = None
    exclusive = False
    definitions: dict[str, tuple[ast.Formula, Token]] = {}
    tasks: list[tuple[Token, ast.Formula, str]] = []
    task_names: set[str] = set()
    bindings: dict[str, tuple[tuple[str, ...], Token]] = {}
    ignored: dict[str, Token] = {}
    ignore_unknown = False
    statements: list[Any] = tree.children
    for index, stmt in enumerate(statements):
        kind = stmt.data
        if kind == "atoms_decl":
            if atoms is not None:
                raise builder.at(
                    stmt, DuplicateNameError, "atoms are declared twice; declare them once"
                )
            exclusive = str(stmt.children[0]) == "exclusive"
            names = stmt.children[-1].children
            seen: set[str] = set()
            for token in names:
                if token.type != "STRING":
                    builder.check_name(token)
                atom = _label_name(token)
                if atom in seen or not atom:
                    problem = "is declared twice" if atom else "has an empty name"
                    raise builder.at(token, DuplicateNameError, f"atom '{atom}' {problem}")
                seen.add(atom)
            atoms = tuple(_label_name(t) for t in names)
        elif kind == "syntax_decl":
            token = stmt.children[1]
            if index != 0:
                raise builder.at(
                    stmt,
                    TaskSyntaxError,
                    "'syntax' must be the first statement of the file (it says how all "
                    "of the file's formulas read)",
                )
            if str(token) not in SYNTAXES:  # pragma: no cover - file_syntax refused it
                raise builder.at(token, TaskSyntaxError, f"unknown syntax '{token}'")
        elif kind in ("let_decl", "task_decl"):
            _, name_token, body = stmt.children
            if builder.syntax == "todirl":
                _warn_arrow_chains(builder, body.meta.start_pos, body.meta.end_pos)
            formula = builder.formula(body)
            if kind == "let_decl":
                builder.check_name(name_token)
                if str(name_token) in definitions:
                    raise builder.at(
                        name_token, DuplicateNameError, f"'{name_token}' is defined twice"
                    )
                definitions[str(name_token)] = (formula, name_token)
            else:
                end = (
                    statements[index + 1].meta.start_pos
                    if index + 1 < len(statements)
                    else len(text)
                )
                raw = text[name_token.end_pos : end].lstrip()
                source = _clean_source(raw[1:] if raw.startswith("=") else raw)
                if str(name_token) in task_names:
                    raise builder.at(
                        name_token, DuplicateNameError, f"task '{name_token}' is defined twice"
                    )
                tasks.append((name_token, formula, source))
                task_names.add(str(name_token))
        elif kind == "label_decl":
            labels = stmt.children[1].children
            targets = tuple(_label_name(t) for t in stmt.children[3].children)
            for token in labels:
                label = _label_name(token)
                if label in bindings or label in ignored:
                    raise builder.at(token, DuplicateNameError, f"label '{label}' is bound twice")
                bindings[label] = (targets, stmt.children[3].children[0])
        elif kind == "ignore_decl":
            if isinstance(stmt.children[1], Token) and stmt.children[1].type == "STAR":
                ignore_unknown = True
                continue
            for token in stmt.children[1].children:
                label = _label_name(token)
                if label in bindings or label in ignored:
                    raise builder.at(token, DuplicateNameError, f"label '{label}' is bound twice")
                ignored[label] = token
    if not tasks:
        raise EmptySpecError(
            "no task in the file: write at least one 'task name = formula'", file=builder.file
        )
    if atoms is not None:
        for name, (_, token) in definitions.items():
            if name in atoms:
                raise builder.at(
                    token, DuplicateNameError, f"'{name}' is both an atom and a definition"
                )
    resolver = _Resolver(builder, atoms, exclusive, definitions)
    resolved_defs = tuple(ast.Definition(n, resolver.definition(n)) for n in definitions)
    resolved_tasks = tuple(
        ast.TaskDef(str(token), resolver.resolve(formula), source)
        for token, formula, source in tasks
    )
    resolved_bindings = []
    for label, (targets, token) in bindings.items():
        for target in targets:
            if atoms is not None and target not in atoms:
                raise builder.at(
                    token,
                    UnknownNameError,
                    f"label '{label}' is bound to '{target}', which is not a "
                    f"declared atom ({', '.join(atoms)})",
                )
        if exclusive and len(set(targets)) > 1:
            raise builder.at(
                token,
                LabelError,
                f"label '{label}' makes {len(set(targets))} atoms true, but the "
                "atoms are exclusive (at most one per step)",
            )
        resolved_bindings.append(ast.Binding(label, tuple(dict.fromkeys(targets))))
    return ast.TaskFile(
        atoms=atoms,
        exclusive=exclusive,
        definitions=resolved_defs,
        tasks=resolved_tasks,
        bindings=tuple(resolved_bindings),
        ignored=tuple(ignored),
        ignore_unknown=ignore_unknown,
    )


def _label_name(token: Token) -> str:
    text = str(token)
    return text[1:-1] if token.type == "STRING" else text

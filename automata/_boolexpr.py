"""A small parser for propositional formulas: the guards of the JSON reader.

Grammar (``|`` binds weakest, then ``&``, then ``!``)::

    expr   := conj ( ("|" | "||") conj )*
    conj   := unary ( ("&" | "&&") unary )*
    unary  := ("!" | "~") unary | "(" expr ")" | NAME | QUOTED | INT | "@" NAME

What a NAME, QUOTED name (``"door open"``: any characters but ``"`` and a line
break, as the task language's quoted atoms), INT or ``@alias`` means is up to the
caller (``resolve``): JSON guards read atom names and ``true``/``false``, and name
an INT or an alias in their error. (HOA labels have their own grammar,
``automata/formats/hoa.lark``, nested at most ``MAX_NESTING`` deep too.) Errors carry
the 1-based column of the offending token. A flat run of ``|`` or ``&`` is combined
in one balanced fold (:func:`~automata.guards.disjunction`), so ``0 | 1 | … | 999``
costs n steps, not n².
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass

from automata._deep import deep
from automata.guards import Guard, conjunction, disjunction

__all__ = ["MAX_NESTING", "ExprError", "Token", "parse", "tokenize"]

_TOKEN = re.compile(
    r"\s*(?:(?P<op>&&|\|\||[&|!~()])|(?P<alias>@[0-9A-Za-z_\-]+)"
    r"|(?P<int>\d+)|(?P<name>[A-Za-z_][A-Za-z0-9_.']*)|(?P<quoted>\"[^\"\n]*\")|(?P<bad>\S)|$)"
)
MAX_NESTING = 2_000
"""The deepest nesting of ``!`` and parentheses a formula may have."""


class ExprError(ValueError):
    """A formula that does not parse; ``column`` is 1-based within the formula."""

    def __init__(self, message: str, column: int) -> None:
        super().__init__(message)
        self.message = message
        self.column = column


@dataclass(frozen=True, slots=True)
class Token:
    """One token: its kind (``op``, ``alias``, ``int``, ``name``, ``quoted``, ``end``), its
    text (a ``quoted`` token's without the quotes), its column."""

    kind: str
    text: str
    column: int


def tokenize(text: str) -> list[Token]:
    """Split a formula into tokens, ending with an ``end`` token.

    Raises:
        ExprError: on a character that starts no token.
    """
    tokens: list[Token] = []
    append = tokens.append
    for m in _TOKEN.finditer(text):  # one pass: linear in the text
        kind = m.lastgroup
        if kind == "bad":
            raise ExprError(f"unexpected character {m.group(kind)!r}", m.start(kind) + 1)
        if kind == "quoted":
            append(Token(kind, m.group(kind)[1:-1], m.start(kind) + 1))
        elif kind is not None:
            append(Token(kind, m.group(kind), m.start(kind) + 1))
    tokens.append(Token("end", "", len(text) + 1))
    return tokens


Resolver = Callable[[Token], Guard]


def parse(text: str, resolve: Resolver) -> Guard:
    """Parse a propositional formula into a guard.

    Args:
        text: the formula.
        resolve: maps a ``name``, ``quoted``, ``int`` or ``alias`` token to its guard; it
            raises :class:`ExprError` for a token it does not know.

    Returns:
        The guard the formula denotes.

    Raises:
        ExprError: the formula is malformed, nested deeper than ``MAX_NESTING``, or
            names something unknown.
    """
    # as deep as the nesting (4 frames a level) and the guards' BDDs (a frame per atom)
    return deep(_parse, text, resolve)


def _is_op(tok: Token, texts: tuple[str, ...]) -> bool:
    """Whether ``tok`` is one of the operators ``texts`` (a quoted atom ``"~"`` or
    ``"|"`` has that text too, and is an atom)."""
    return tok.kind == "op" and tok.text in texts


def _parse(text: str, resolve: Resolver) -> Guard:
    tokens = tokenize(text)
    pos = 0

    def peek() -> Token:
        return tokens[pos]

    def advance() -> Token:
        nonlocal pos
        tok = tokens[pos]
        pos += 1
        return tok

    def expr() -> Guard:
        terms = [conj()]
        while _is_op(peek(), ("|", "||")):
            advance()
            terms.append(conj())
        return terms[0] if len(terms) == 1 else disjunction(terms)

    def conj() -> Guard:
        factors = [unary()]
        while _is_op(peek(), ("&", "&&")):
            advance()
            factors.append(unary())
        return factors[0] if len(factors) == 1 else conjunction(factors)

    depth = 0

    def unary() -> Guard:
        nonlocal depth
        tok = advance()
        if _is_op(tok, ("!", "~", "(")):
            depth += 1
            if depth > MAX_NESTING:
                raise ExprError(
                    f"nested too deeply: more than {MAX_NESTING} '!' and '(' inside one another",
                    tok.column,
                )
            g = ~unary() if tok.text != "(" else _group(tok)
            depth -= 1
            return g
        if tok.kind in ("name", "quoted", "int", "alias"):
            return resolve(tok)
        if tok.kind == "end":
            raise ExprError("expected a formula, found the end", tok.column)
        raise ExprError(f"expected a formula, found {tok.text!r}", tok.column)

    def _group(tok: Token) -> Guard:
        g = expr()
        close = advance()
        if not _is_op(close, (")",)):
            raise ExprError(f"expected ')' to close the '(' at column {tok.column}", close.column)
        return g

    g = expr()
    rest = peek()
    if rest.kind != "end":
        raise ExprError(f"unexpected {rest.text!r} after a complete formula", rest.column)
    return g

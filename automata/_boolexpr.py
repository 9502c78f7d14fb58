"""A small parser for propositional formulas, shared by the JSON and HOA readers.

Grammar (``|`` binds weakest, then ``&``, then ``!``)::

    expr   := conj ( ("|" | "||") conj )*
    conj   := unary ( ("&" | "&&") unary )*
    unary  := ("!" | "~") unary | "(" expr ")" | NAME | INT | "@" NAME

What a NAME, INT or ``@alias`` means is up to the caller (``resolve``): atom
names and ``true``/``false`` in JSON guards; AP indices, ``t``/``f`` and
aliases in HOA labels. Errors carry the 1-based column of the offending token.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass

from automata.guards import Guard

__all__ = ["ExprError", "Token", "parse", "tokenize"]

_TOKEN = re.compile(
    r"\s*(?:(?P<op>&&|\|\||[&|!~()])|(?P<alias>@[0-9A-Za-z_\-]+)"
    r"|(?P<int>\d+)|(?P<name>[A-Za-z_][A-Za-z0-9_.']*))"
)


class ExprError(ValueError):
    """A formula that does not parse; ``column`` is 1-based within the formula."""

    def __init__(self, message: str, column: int) -> None:
        super().__init__(message)
        self.message = message
        self.column = column


@dataclass(frozen=True, slots=True)
class Token:
    """One token: its kind (``op``, ``alias``, ``int``, ``name``, ``end``), text, column."""

    kind: str
    text: str
    column: int


def tokenize(text: str) -> list[Token]:
    """Split a formula into tokens, ending with an ``end`` token.

    Raises:
        ExprError: on a character that starts no token.
    """
    tokens: list[Token] = []
    pos = 0
    while pos < len(text):
        if text[pos:].strip() == "":
            break
        m = _TOKEN.match(text, pos)
        if m is None or m.end() == pos:
            col = pos + len(text[pos:]) - len(text[pos:].lstrip()) + 1
            raise ExprError(f"unexpected character {text[col - 1]!r}", col)
        kind = m.lastgroup or "op"
        start = m.start(kind)
        tokens.append(Token(kind, m.group(kind), start + 1))
        pos = m.end()
    tokens.append(Token("end", "", len(text) + 1))
    return tokens


Resolver = Callable[[Token], Guard]


def parse(text: str, resolve: Resolver) -> Guard:
    """Parse a propositional formula into a guard.

    Args:
        text: the formula.
        resolve: maps a ``name``, ``int`` or ``alias`` token to its guard; it
            raises :class:`ExprError` for a token it does not know.

    Returns:
        The guard the formula denotes.

    Raises:
        ExprError: the formula is malformed or names something unknown.
    """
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
        g = conj()
        while peek().text in ("|", "||"):
            advance()
            g = g | conj()
        return g

    def conj() -> Guard:
        g = unary()
        while peek().text in ("&", "&&"):
            advance()
            g = g & unary()
        return g

    def unary() -> Guard:
        tok = advance()
        if tok.text in ("!", "~"):
            return ~unary()
        if tok.text == "(":
            g = expr()
            close = advance()
            if close.text != ")":
                raise ExprError(
                    f"expected ')' to close the '(' at column {tok.column}", close.column
                )
            return g
        if tok.kind in ("name", "int", "alias"):
            return resolve(tok)
        if tok.kind == "end":
            raise ExprError("expected a formula, found the end", tok.column)
        raise ExprError(f"expected a formula, found {tok.text!r}", tok.column)

    g = expr()
    rest = peek()
    if rest.kind != "end":
        raise ExprError(f"unexpected {rest.text!r} after a complete formula", rest.column)
    return g

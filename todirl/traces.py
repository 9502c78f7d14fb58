"""Traces as people type them on the command line, and back.

Syntax (``todirl check --trace``): letters separated by ``;``; a letter is atom
names separated by ``,`` or ``&``, optionally in braces; ``{}``, ``none`` or an
empty piece is the letter with no atom. A name that is not an identifier is
written in double quotes, as in task files (``"door open"``). So
``'O1; {}; O2 & "door open"'`` is three steps. ``format_trace`` writes the same
syntax, so a trace printed by ``todirl equiv`` can be pasted into ``todirl check``.
"""

from __future__ import annotations

import re
from collections.abc import Callable

from automata.errors import LabelError

__all__ = ["format_letter", "format_trace", "parse_trace"]

_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
# a quoted name, or a run of anything but quotes and the given separators
_PIECES = {sep: re.compile(rf'"[^"\n]*"|[^"{sep}]+|[{sep}]|"') for sep in (";", ",&")}
Letter = frozenset[str]


def _split(text: str, separators: str, what: str) -> list[str]:
    """``text`` split at ``separators`` outside double quotes (quotes kept)."""
    parts = [""]
    for match in _PIECES[separators].finditer(text):
        piece = match.group()
        if piece == '"':
            raise LabelError(
                f"{what}: a quoted name must end with '\"' on the same line: {text.strip()!r}"
            )
        if len(piece) == 1 and piece in separators:
            parts.append("")
        else:
            parts[-1] += piece
    return parts


def parse_trace(text: str, letter: Callable[[list[str]], Letter] | None = None) -> list[Letter]:
    """Parse ``"O1; O2, O3; {}"`` into letters.

    Args:
        text: the trace text.
        letter: turns one step's names into a letter and validates them
            (e.g. ``task.letter`` or ``dfa.letter``); by default the names
            themselves.

    Returns:
        One letter per step (at least one).

    Raises:
        LabelError: an empty trace, a malformed name, or what ``letter`` raises
            (unknown atom, two atoms under an exclusive alphabet), with the step.
    """
    if not text.strip():
        raise LabelError(
            'the trace is empty: give at least one letter, e.g. "O1; O2" '
            "(write {} for a step where no atom holds)"
        )
    letters = []
    for step, piece in enumerate(_split(text, ";", "the trace"), start=1):
        body = piece.strip()
        if body.startswith("{") and body.endswith("}"):
            body = body[1:-1].strip()
        names = []
        if body.lower() not in ("", "none"):
            for raw in _split(body, ",&", f"step {step}"):
                name = raw.strip()
                if len(name) > 2 and name[0] == name[-1] == '"':
                    name = name[1:-1]
                elif not _NAME.match(name):
                    raise LabelError(
                        f"step {step} ({piece.strip()}): {name!r} is not an atom name; "
                        "separate steps with ';' and atoms with ',' or '&', and write a "
                        'name that is not an identifier in quotes ("door open")'
                    )
                names.append(name)
        try:
            letters.append(frozenset(names) if letter is None else frozenset(letter(names)))
        except LabelError as err:
            raise LabelError(f"step {step} ({piece.strip() or '{}'}): {err.message}") from None
    return letters


def format_letter(letter: Letter, order: tuple[str, ...] = ()) -> str:
    """``{}`` for no atom, else the atoms joined by `` & `` (in ``order``, then sorted);
    a name that is not an identifier in quotes."""
    if not letter:
        return "{}"
    rank = {a: i for i, a in enumerate(order)}
    names = sorted(letter, key=lambda a: (rank.get(a, len(rank)), a))
    return " & ".join(a if _NAME.match(a) and a.lower() != "none" else f'"{a}"' for a in names)


def format_trace(trace: list[Letter], order: tuple[str, ...] = ()) -> str:
    """The trace in the syntax :func:`parse_trace` reads: ``O1; {}; O2``."""
    return "; ".join(format_letter(x, order) for x in trace)

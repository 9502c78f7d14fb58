"""The task language's size limits, checked where the input is read.

Inside these limits every input compiles (or fails on its own merits, such as
``max_states``); beyond them it is refused at once with a located ``SpecError``
instead of a ``RecursionError``, a hang or a read without end. README's task
language section states them:

- a formula nests at most ``MAX_NESTING`` operators deep (``a & b & … & z`` is one
  level per ``&``; parentheses alone add none);
- a formula given as a string (``spec.compile``, ``spec.parse``), and a ``let`` or
  ``task`` statement of a task file (comments aside), has at most ``MAX_FORMULA_CHARS``
  characters, and a task file at most ``MAX_FILE_BYTES`` bytes;
- a task file is a regular file (a FIFO or a device would block or never end);
- repetition bounds ``r{m,n}`` are at most ``spec.parse.MAX_REPEAT``.
"""

from __future__ import annotations

import os
import re

from lark import Token, Tree

from automata._reading import read_input_file
from spec.errors import SpecError, TaskSyntaxError

__all__ = [
    "MAX_FILE_BYTES",
    "MAX_FORMULA_CHARS",
    "MAX_NESTING",
    "check_nesting",
    "check_text_size",
    "read_task_file",
]

MAX_NESTING = 2_000
MAX_FORMULA_CHARS = 100_000
MAX_FILE_BYTES = 4 << 20


def check_text_size(text: str, file: str | None, whole_file: bool) -> None:
    """Refuse a formula over ``MAX_FORMULA_CHARS`` characters or a file's text over
    ``MAX_FILE_BYTES``, or a file with a ``let`` or ``task`` statement over
    ``MAX_FORMULA_CHARS`` characters besides its comments (before parsing: Lark reads
    about 100 000 tokens a second, so a 1 MB formula in a file took 9 s to refuse).

    Raises:
        SpecError: the text is too long, with both sizes (a statement: with its line,
            column and source line).
    """
    if whole_file:
        if len(text) > MAX_FILE_BYTES:  # characters: at least one byte each
            raise SpecError(
                f"the task file is too large: {len(text)} characters, at most "
                f"{MAX_FILE_BYTES} bytes",
                file=file,
            )
        if len(text) > MAX_FORMULA_CHARS:  # else no statement can be too long
            _check_statement_sizes(text, file)
    elif len(text) > MAX_FORMULA_CHARS:
        raise SpecError(
            f"the formula is too long: {len(text)} characters, at most {MAX_FORMULA_CHARS}",
            file=file,
        )


# What starts a statement, as Lark's lexer sees it: strings and comments first, so that
# a keyword inside them starts nothing. Over-eager splits (a keyword where the grammar
# would reject it) only make the pieces shorter: the file then goes to Lark as before.
_STATEMENT_START = re.compile(
    r'"[^"\n]*"|#[^\n]*|(?<![A-Za-z0-9_.])(exclusive|atoms|let|task|label|ignore|syntax)'
    r"(?![A-Za-z0-9_.])"
)


def _check_statement_sizes(text: str, file: str | None) -> None:
    """Refuse the first ``let`` or ``task`` statement over ``MAX_FORMULA_CHARS``
    characters, comments not counted (one pass over the text, no parsing)."""
    start, keyword, comments = 0, None, 0

    def check(end: int) -> None:
        if keyword in ("let", "task") and end - start - comments > MAX_FORMULA_CHARS:
            line = text.count("\n", 0, start) + 1
            line_start = text.rfind("\n", 0, start) + 1
            line_end = text.find("\n", start)
            raise SpecError(
                f"the {keyword} statement is too long: {end - start - comments} characters "
                f"(comments aside), at most {MAX_FORMULA_CHARS} for a formula "
                "(spec.limits.MAX_FORMULA_CHARS; split it into 'let' definitions)",
                file=file,
                line=line,
                column=start - line_start + 1,
                source_line=text[line_start : line_end if line_end >= 0 else len(text)],
            )

    for match in _STATEMENT_START.finditer(text):
        if match.group(1) is None:
            if match.group(0).startswith("#"):
                comments += match.end() - match.start()
            continue
        check(match.start())
        start, keyword, comments = match.start(), match.group(1), 0
    check(len(text))


def check_nesting(tree: Tree, text: str, file: str | None) -> None:
    """Refuse a parse tree nested deeper than ``MAX_NESTING`` levels, at the first token
    of the subtree that goes too deep (an iterative walk: no recursion on the tree).

    Raises:
        TaskSyntaxError: with the line and column of that token.
    """
    # a file's formulas sit under the file and their statement: those levels are free
    stack: list[tuple[Tree | Token, int]] = [(tree, -2 if tree.data == "start" else 0)]
    while stack:
        node, depth = stack.pop()
        if not isinstance(node, Tree):
            continue
        if depth > MAX_NESTING:
            token = _first_token(node)
            line = token.line if token is not None and token.line else None
            column = token.column if token is not None and token.column else None
            lines = text.splitlines()
            source = lines[line - 1] if line is not None and line <= len(lines) else None
            raise TaskSyntaxError(
                f"the formula is nested too deeply: more than {MAX_NESTING} operators "
                "inside one another (split it with 'let' definitions or parentheses "
                "that balance a long chain)",
                file=file,
                line=line,
                column=column,
                source_line=source,
            )
        # a chain of unary operators written as one word (GFX a) nests once per letter
        head = node.children[0] if node.data == "chain" else None
        step = len(head) if isinstance(head, Token) else 1
        stack.extend((child, depth + step) for child in node.children)


def _first_token(tree: Tree) -> Token | None:
    """The leftmost token under ``tree`` (tokens carry positions even when trees don't)."""
    stack: list[Tree | Token] = [tree]
    while stack:
        node = stack.pop()
        if isinstance(node, Token):
            return node
        stack.extend(reversed(node.children))
    return None


def read_task_file(path: str | os.PathLike[str]) -> bytes:
    """The bytes of a task file: a regular file of at most ``MAX_FILE_BYTES`` bytes
    (FIFOs, devices and directories refused before they are read).

    Raises:
        SpecError: the file cannot be read, is not a regular file, or is too large.
    """
    return read_input_file(path, limit=MAX_FILE_BYTES, what="task file")

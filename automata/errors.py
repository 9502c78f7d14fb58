"""The root of every todirl error, its located input-error branch, and the automata
layer's own errors.

Hierarchy (``todirl.Error`` is :class:`TodirlError`)::

    TodirlError                      every error todirl raises on purpose
    ├── SpecError (ValueError)       a mistake in what a user wrote, located: file,
    │   │                            line, column and the line with a caret
    │   ├── LabelError, FormatError  (here); spec.errors' task-language errors
    ├── AutomatonError (ValueError)  a DFA built from inconsistent parts (state, edge)
    ├── MDPError (ValueError)        an MDP given with wrong shapes or probabilities
    ├── RenderError (RuntimeError)   automata.render: ``dot`` failed or is missing
    ├── LayoutError (ValueError)     irl.models: a product that does not fit a model
    ├── GridLayoutError (ValueError) gridworld.layouts: objects that do not give the categories
    ├── DemonstrationsError, CheckpointError (ValueError)   irl.demos, irl.checkpoint

The root lives in ``automata``, the lowest layer, so that ``spec``, ``irl`` and
``gridworld`` can subclass it without importing one another; each class keeps
its builtin base, so ``except ValueError`` (or ``RuntimeError``) still catches
it. The command line catches :class:`TodirlError` once: one line, exit 2.
``SpecError`` lives here (not in ``spec``) because ``automata`` also reads what
users write — traces, DFA files in JSON or HOA — and must not import ``spec``.
"""

from __future__ import annotations


class TodirlError(Exception):
    """The root of every error todirl raises on purpose (``todirl.Error``).

    Anything else escaping a todirl function — a ``TypeError`` from the
    standard library, say — is a bug to report, not a mistake in the input.
    """


class SpecError(TodirlError, ValueError):
    """A mistake in something a user wrote: a task file, a trace, a DFA file.

    Args:
        message: what is wrong, in words ("expected a formula after '&'").
        file: the file name, if the input came from a file.
        line: 1-based line of the mistake.
        column: 1-based column of the mistake.
        source_line: the text of that line, drawn with a caret under ``column``.
    """

    def __init__(
        self,
        message: str,
        *,
        file: str | None = None,
        line: int | None = None,
        column: int | None = None,
        source_line: str | None = None,
    ) -> None:
        self.message = message
        self.file = file
        self.line = line
        self.column = column
        self.source_line = source_line
        super().__init__(self._render())

    def _render(self) -> str:
        where = []
        if self.file is not None:
            where.append(str(self.file))
        if self.line is not None:
            where.append(f"line {self.line}")
            if self.column is not None:
                where.append(f"column {self.column}")
        text = f"{', '.join(where)}: {self.message}" if where else self.message
        if self.source_line is not None:
            source, column = _window(self.source_line.rstrip(), self.column)
            text += f"\n    {source}"
            if column is not None:
                text += "\n    " + " " * (column - 1) + "^"
        return text


_WIDTH = 100  # the most characters of a source line drawn under a message


def _window(line: str, column: int | None) -> tuple[str, int | None]:
    """A long source line cut to ``_WIDTH`` characters around ``column`` (marked with
    ``...``), and the caret's column in what is drawn."""
    if len(line) <= _WIDTH:
        return line, column
    at = min(max(column or 1, 1), len(line) + 1)
    start = max(0, min(at - 1 - _WIDTH // 2, len(line) - _WIDTH))
    piece = line[start : start + _WIDTH]
    prefix = "..." if start > 0 else ""
    suffix = "..." if start + _WIDTH < len(line) else ""
    return prefix + piece + suffix, None if column is None else at - start + len(prefix)


class LabelError(SpecError):
    """A label that is not a letter of the alphabet (unknown atom, two atoms under exclusive)."""


class FormatError(SpecError):
    """A DFA file (JSON, HOA) that does not describe a valid automaton."""


class AutomatonError(TodirlError, ValueError):
    """A DFA built from inconsistent parts (overlapping or missing guards, bad targets).

    Args:
        message: what is wrong.
        state: the state whose row is wrong, where one is.
        edge: the index of the wrong edge in that row, where one is.
    """

    def __init__(self, message: str, *, state: int | None = None, edge: int | None = None):
        self.state = state
        self.edge = edge
        super().__init__(message)


class MDPError(TodirlError, ValueError):
    """An MDP given with wrong shapes, probabilities that are not distributions, or bad labels."""

"""The task language's errors: one subclass of ``SpecError`` per kind of mistake.

Every error carries, where known, the file, line, column and the offending
line, and ``str(err)`` draws a caret under the column (see ``automata.errors``).
"""

from __future__ import annotations

from automata.errors import LabelError, SpecError

__all__ = [
    "DefinitionCycleError",
    "DuplicateNameError",
    "EmptySpecError",
    "EncodingError",
    "LabelError",
    "SpecError",
    "StateLimitError",
    "TaskSyntaxError",
    "UnknownNameError",
]


class TaskSyntaxError(SpecError):
    """The text does not follow the grammar (``spec/task.lark``)."""


class UnknownNameError(SpecError):
    """A name that is neither a declared atom nor a definition."""


class DefinitionCycleError(SpecError):
    """A ``let`` definition that refers to itself, directly or through others."""


class DuplicateNameError(SpecError):
    """Two tasks, two definitions or two atoms with the same name, or a name used twice over."""


class EmptySpecError(SpecError):
    """A file (or formula) with nothing in it, or a file without any task."""


class EncodingError(SpecError):
    """A file that is not valid UTF-8 text."""


class StateLimitError(SpecError):
    """A formula whose automaton has more states than the configured limit."""

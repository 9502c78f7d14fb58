"""Warnings of the task language: what compiles, but likely not as meant.

Each warning carries the file, line and column like ``SpecError`` and renders
the same way (caret included), so the CLI prints both alike. Python's
``warnings`` machinery filters them: ``warnings.simplefilter("error",
spec.SpecWarning)`` turns them into exceptions, ``"ignore"`` silences them.
"""

from __future__ import annotations

import warnings

from automata.dfa import DFA
from automata.errors import SpecError

__all__ = ["AmbiguousSyntaxWarning", "SpecWarning", "TrivialTaskWarning", "warn_if_trivial"]


class SpecWarning(UserWarning):
    """The root of the task language's warnings.

    Args:
        message: what is suspicious, and the fix.
        file: where, as in ``SpecError``: the file,
        line: the line,
        column: the column,
        source_line: and that line's text.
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
        # the one renderer of located messages: SpecError's
        rendered = SpecError(
            message, file=file, line=line, column=column, source_line=source_line
        ).args[0]
        super().__init__(rendered)


class AmbiguousSyntaxWarning(SpecWarning):
    """A form of todirl's syntax that Spot or ltlf2dfa read with another meaning
    (docs/syntax-compatibility.md): an unparenthesised chain of ``->`` and ``<->``,
    an undeclared name that is an operator chain (``GFa``) or a constant in another
    case (``True``)."""


class TrivialTaskWarning(SpecWarning):
    """A task that no trace satisfies, or that every non-empty trace satisfies."""


def trivial_verdict(dfa: DFA) -> str | None:
    """``"unsatisfiable"``, ``"valid"`` (every non-empty trace accepted) or None.

    The DFA is minimal and complete with state 0 initial and not accepting: it
    accepts nothing iff it has no accepting state, and every non-empty trace iff
    every letter leads from state 0 to one accepting state that loops on every letter.
    """
    if not dfa.accepting:
        return "unsatisfiable"
    if dfa.num_states != 2:  # valid: the initial state and the accepting sink, no other
        return None
    targets = dfa.targets(0)  # one row each: a compiled DFA writes out no others
    if len(targets) == 1:
        (sink,) = targets
        if sink in dfa.accepting and dfa.targets(sink) == (sink,):
            return "valid"
    return None


def warn_if_trivial(name: str, dfa: DFA, *, file: str | None = None, stacklevel: int = 3) -> None:
    """Warn (``TrivialTaskWarning``) if the task ``name`` is unsatisfiable or valid."""
    verdict = trivial_verdict(dfa)
    if verdict == "unsatisfiable":
        message = (
            f"task '{name}' is unsatisfiable: no trace satisfies it (its automaton has "
            "no accepting state), so every run of it fails"
        )
    elif verdict == "valid":
        message = (
            f"task '{name}' is valid: every non-empty trace satisfies it (its automaton "
            "accepts after the first step whatever happens), so it constrains nothing"
        )
    else:
        return
    warnings.warn(TrivialTaskWarning(message, file=file), stacklevel=stacklevel)

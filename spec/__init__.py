"""The task language: parse `.task` files (LTLf and regexes) and compile them to minimal DFAs."""

from automata.errors import SpecError
from spec.compile import compile, load, loads
from spec.diagnostics import AmbiguousSyntaxWarning, SpecWarning, TrivialTaskWarning
from spec.holds import holds
from spec.parse import SYNTAXES, parse, parse_file
from spec.task import Task

__all__ = [
    "SYNTAXES",
    "AmbiguousSyntaxWarning",
    "SpecError",
    "SpecWarning",
    "Task",
    "TrivialTaskWarning",
    "compile",
    "holds",
    "load",
    "loads",
    "parse",
    "parse_file",
]

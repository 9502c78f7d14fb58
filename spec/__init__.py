"""The task language: parse `.task` files (LTLf and regular expressions) and compile them to DFAs."""

from automata.errors import SpecError

__all__ = ["SpecError"]

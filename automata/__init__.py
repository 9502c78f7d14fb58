"""Minimal complete DFAs with symbolic guards, finite MDPs and their products (no torch here)."""

from automata.errors import AutomatonError, FormatError, LabelError, MDPError, SpecError

__all__ = ["AutomatonError", "FormatError", "LabelError", "MDPError", "SpecError"]

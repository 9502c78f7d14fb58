"""Minimal complete DFAs with symbolic guards, finite MDPs and their products (no torch here)."""

from automata.errors import AutomatonError, FormatError, LabelError, MDPError, SpecError
from automata.mdp import FiniteMDP
from automata.product import ProductMDP, product

__all__ = [
    "AutomatonError",
    "FiniteMDP",
    "FormatError",
    "LabelError",
    "MDPError",
    "ProductMDP",
    "SpecError",
    "product",
]

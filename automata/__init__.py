"""Minimal complete DFAs with symbolic guards, finite MDPs and their products (no torch here)."""

from automata.dfa import DFA
from automata.errors import AutomatonError, FormatError, LabelError, MDPError, SpecError
from automata.guards import FALSE, TRUE, Guard, exclusive_care
from automata.mdp import FiniteMDP
from automata.minimize import minimize
from automata.product import ProductMDP, product

__all__ = [
    "DFA",
    "FALSE",
    "TRUE",
    "AutomatonError",
    "FiniteMDP",
    "FormatError",
    "Guard",
    "LabelError",
    "MDPError",
    "ProductMDP",
    "SpecError",
    "exclusive_care",
    "minimize",
    "product",
]

"""Minimal complete DFAs with symbolic guards, finite MDPs and their products (no torch here)."""

from automata.dfa import DFA
from automata.errors import AutomatonError, FormatError, LabelError, MDPError, SpecError
from automata.formats import from_hoa, from_json, to_hoa, to_json, to_networkx
from automata.guards import FALSE, TRUE, Guard, exclusive_care
from automata.mdp import FiniteMDP
from automata.minimize import minimize
from automata.ops import (
    complement,
    difference,
    equivalent,
    includes,
    intersection,
    is_empty,
    shortest_accepted,
    symmetric_difference,
    union,
)
from automata.product import ProductMDP, product
from automata.render import to_dot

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
    "complement",
    "difference",
    "equivalent",
    "exclusive_care",
    "from_hoa",
    "from_json",
    "includes",
    "intersection",
    "is_empty",
    "minimize",
    "product",
    "shortest_accepted",
    "symmetric_difference",
    "to_dot",
    "to_hoa",
    "to_json",
    "to_networkx",
    "union",
]

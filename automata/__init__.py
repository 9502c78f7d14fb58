"""Minimal complete DFAs with symbolic guards, finite MDPs and their products (no torch here).

The DFA core is imported eagerly; the MDP layer (scipy), the operations, the
formats and the renderer on first use, so that ``import automata`` — and with
it ``todirl compile`` — stays fast. (The MDP × task product lives in
``automata.product_mdp``, so that ``automata.product`` is only ever the function;
the DFA × DFA one is ``automata.ops.synchronous_product``. ``automata.minimize`` is
the module: minimise with ``automata.minimize.minimize(dfa)``.)
"""

from importlib import import_module
from typing import TYPE_CHECKING, Any

from automata.dfa import DFA
from automata.errors import (
    AutomatonError,
    FormatError,
    LabelError,
    MDPError,
    SpecError,
    TodirlError,
)
from automata.guards import FALSE, TRUE, Guard, exclusive_care

if TYPE_CHECKING:
    from automata.formats import from_hoa, from_json, to_hoa, to_json, to_networkx
    from automata.mdp import FiniteMDP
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
    from automata.product_mdp import ProductMDP, product
    from automata.render import to_dot

_LAZY = {
    "FiniteMDP": "automata.mdp",
    "ProductMDP": "automata.product_mdp",
    "product": "automata.product_mdp",
    "from_hoa": "automata.formats",
    "from_json": "automata.formats",
    "to_hoa": "automata.formats",
    "to_json": "automata.formats",
    "to_networkx": "automata.formats",
    "complement": "automata.ops",
    "difference": "automata.ops",
    "equivalent": "automata.ops",
    "includes": "automata.ops",
    "intersection": "automata.ops",
    "is_empty": "automata.ops",
    "shortest_accepted": "automata.ops",
    "symmetric_difference": "automata.ops",
    "union": "automata.ops",
    "to_dot": "automata.render",
}


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'automata' has no attribute {name!r}")
    value = getattr(import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(__all__)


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
    "TodirlError",
    "complement",
    "difference",
    "equivalent",
    "exclusive_care",
    "from_hoa",
    "from_json",
    "includes",
    "intersection",
    "is_empty",
    "product",
    "shortest_accepted",
    "symmetric_difference",
    "to_dot",
    "to_hoa",
    "to_json",
    "to_networkx",
    "union",
]

"""One name, one thing: the package's names for its operations and modules."""

from __future__ import annotations

import importlib
import types

import automata
from automata import ops
from automata.dfa import DFA
from automata.guards import TRUE, Guard


def test_import_automata_minimize_gives_the_module() -> None:
    module = importlib.import_module("automata.minimize")
    assert isinstance(module, types.ModuleType)
    assert automata.minimize is module  # not shadowed by the function of the same name
    assert callable(module.minimize)


def test_the_dfa_product_and_the_mdp_product_have_different_names() -> None:
    assert not hasattr(ops, "product")
    a = Guard.atom("a")
    dfa = DFA(("a",), False, (((a, 1), (~a, 0)), ((TRUE, 1),)), frozenset({1}))
    both = ops.synchronous_product(dfa, dfa, lambda x, y: x and y)
    assert ops.equivalent(both, dfa) is None
    assert automata.product.__module__ == "automata.product_mdp"

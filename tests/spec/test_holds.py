"""The reference evaluator on hand-checked traces, one or more per operator."""

from __future__ import annotations

import pytest

from spec import holds

E: frozenset[str] = frozenset()  # the empty letter


def L(*atoms: str) -> frozenset[str]:
    return frozenset(atoms)


A, B, AB = L("a"), L("b"), L("a", "b")


@pytest.mark.parametrize(
    ("formula", "trace", "expected"),
    [
        ("a", [A, E], True),
        ("a", [E, A], False),
        ("!a", [E], True),
        ("a & b", [AB], True),
        ("a & b", [A], False),
        ("a | b", [B], True),
        ("a -> b", [E], True),
        ("a -> b", [A], False),
        ("a <-> b", [E], True),
        ("a <-> b", [A], False),
        # X is strong, WX weak: they differ exactly at the last step.
        ("X a", [E, A], True),
        ("X a", [E], False),
        ("X a", [E, E], False),
        ("WX a", [E], True),
        ("WX a", [E, E], False),
        ("WX a", [E, A], True),
        ("N a", [E], True),
        ("X[!] a", [E], False),
        ("!X a", [E], True),
        ("!WX a", [E], False),
        ("X true", [E], False),
        ("WX false", [E], True),
        ("WX false", [E, E], False),
        ("last", [E], True),
        ("last", [E, E], False),
        ("X last", [E, E], True),
        ("F a", [E, E, A], True),
        ("F a", [E, E], False),
        ("G a", [A], True),  # G on a length-1 trace: only the one step
        ("G a", [A, A, E], False),
        ("G X true", [E, E], False),
        ("G WX true", [E, E], True),
        ("F last", [E, E, E], True),  # every finite trace has a last step
        ("a U b", [A, A, B], True),
        ("a U b", [A, A], False),
        ("a U b", [B], True),
        ("a U b", [A, E, B], False),
        ("a W b", [A, A], True),
        ("a W b", [A, E], False),
        ("a R b", [B, B], True),  # b to the end: released never needed
        ("a R b", [B, AB, E], True),
        ("a R b", [B, E, AB], False),
        ("a R b", [A], False),
        ("GF a", [E, A], True),
        ("GF a", [A, E], False),
        ("FG a", [E, A, A], True),
        # Regexes match the whole trace from the current step.
        ("{a ; b}", [A, B], True),
        ("{a ; b}", [A, B, E], False),
        ("{(!a)* ; a ; true*}", [E, E, A, E], True),
        ("{(!a)* ; a ; true*}", [E, E], False),
        ("{a+}", [A, A, A], True),
        ("{a?}", [A], True),
        ("{a?}", [A, A], False),
        ("{a{2,3}}", [A], False),
        ("{a{2,3}}", [A, A, A], True),
        ("{a{2,3}}", [A] * 4, False),
        ("{a{2,}}", [A] * 5, True),
        ("{a{,2}}", [A] * 3, False),
        ("{a{2}}", [A, A], True),
        ("{a | b ; b}", [B, B], True),
        ("{(a | b) ; b}", [A, B], True),
        ("{a*}", [E], False),
        ("{true*}", [E, E], True),
        ("{false*}", [E], False),
        ("X {a ; b}", [E, A, B], True),
        ("F {a ; b}", [E, E, A, B], True),
        ("!{a ; b}", [A, B], False),
        ("{a ; b} & G !c", [A, B], True),
        ("{true{0}}", [E], False),  # ε never matches a non-empty suffix
    ],
)
def test_semantics(formula, trace, expected):
    assert holds(formula, trace) is expected


def test_the_empty_trace_satisfies_nothing():
    for formula in ("true", "G a", "WX a", "a R b", "!a", "{a*}"):
        assert holds(formula, []) is False


def test_labels_may_be_names_or_none():
    assert holds("F O1", [None, "O1"])
    assert not holds("F O1", [None, "O2"])

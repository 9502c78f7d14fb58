"""Guards against a direct evaluation of random boolean formulas."""

from __future__ import annotations

import itertools
import pickle
import subprocess
import sys

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from automata.guards import (
    FALSE,
    TRUE,
    Guard,
    conjunction,
    disjunction,
    exclusive_care,
    exclusive_letters_of,
    first_letters_of,
)

ATOMS = ("a", "b", "c", "d")

# A formula is a nested tuple: ("atom", name) | ("const", v) | ("not", f) | (op, f, g)
formulas = st.recursive(
    st.sampled_from([("atom", a) for a in ATOMS] + [("const", True), ("const", False)]),
    lambda sub: st.one_of(
        st.tuples(st.just("not"), sub),
        st.tuples(st.sampled_from(["and", "or", "xor"]), sub, sub),
    ),
    max_leaves=12,
)


def value(f: tuple, letter: frozenset[str]) -> bool:
    match f:
        case ("atom", name):
            return name in letter
        case ("const", v):
            return v
        case ("not", g):
            return not value(g, letter)
        case ("and", g, h):
            return value(g, letter) and value(h, letter)
        case ("or", g, h):
            return value(g, letter) or value(h, letter)
        case ("xor", g, h):
            return value(g, letter) != value(h, letter)
    raise AssertionError(f)


def build(f: tuple) -> Guard:
    match f:
        case ("atom", name):
            return Guard.atom(name)
        case ("const", v):
            return TRUE if v else FALSE
        case ("not", g):
            return ~build(g)
        case ("and", g, h):
            return build(g) & build(h)
        case ("or", g, h):
            return build(g) | build(h)
        case ("xor", g, h):
            return build(g) ^ build(h)
    raise AssertionError(f)


ALL_LETTERS = [frozenset(c) for k in range(5) for c in itertools.combinations(ATOMS, k)]


@settings(max_examples=300, deadline=None)
@given(formulas)
def test_guard_agrees_with_direct_evaluation(f):
    g = build(f)
    truth = [value(f, x) for x in ALL_LETTERS]
    assert [g.evaluate(x) for x in ALL_LETTERS] == truth
    assert g.count(ATOMS) == sum(truth)
    assert set(g.letters(ATOMS)) == {x for x, t in zip(ALL_LETTERS, truth, strict=True) if t}
    table = g.truth_table(ATOMS)
    for m in range(16):
        letter = frozenset(a for i, a in enumerate(ATOMS) if m >> i & 1)
        assert bool(table[m]) == value(f, letter)
    for m in range(16):
        hits = [mask for mask, v in g.cube_bits(ATOMS) if m & mask == v]
        assert len(hits) == bool(table[m])  # the paths are disjoint and cover the guard
    if any(truth):  # the smallest letter, as a bit mask over ATOMS
        order = ATOMS[::-1]  # another atom order than the variables'
        first = first_letters_of([g], order)[g]
        assert first == min(
            sum(1 << i for i, a in enumerate(order) if a in x) for x in ALL_LETTERS if g.evaluate(x)
        )
    order = ATOMS[::-1]
    exclusive = [frozenset(), *(frozenset({a}) for a in order)]  # bit k: exclusive[k]
    mask = exclusive_letters_of([g], order)[g]
    assert mask == sum(1 << k for k, x in enumerate(exclusive) if value(f, x))
    picked = g.pick()
    assert (picked is None) == (not any(truth))
    if picked is not None:
        assert g.evaluate(picked)


@settings(max_examples=300, deadline=None)
@given(formulas, formulas)
def test_equal_functions_are_the_same_object(f, h):
    g1, g2 = build(f), build(h)
    same = all(value(f, x) == value(h, x) for x in ALL_LETTERS)
    assert (g1 is g2) == same
    assert (g1 == g2) == same


@settings(max_examples=200, deadline=None)
@given(formulas, st.sampled_from([None, "exclusive"]))
def test_formula_text_is_equal_on_the_care_set(f, care_kind):
    """The rendered formula, parsed back by Python's eval, agrees with the guard on every letter."""
    g = build(f)
    care = exclusive_care(ATOMS) if care_kind else TRUE
    text = g.to_formula(care=care, atoms=ATOMS)
    expr = text.replace("!", " not ").replace("&", " and ").replace("|", " or ")
    for x in ALL_LETTERS:
        if not care.evaluate(x):
            continue
        env = {a: a in x for a in ATOMS} | {"true": True, "false": False}
        assert eval(expr, {}, env) == g.evaluate(x), (text, sorted(x))


def test_formula_text_reads_well():
    a, b, c = (Guard.atom(n) for n in "abc")
    assert (a & ~b).to_formula() == "a & !b"
    assert TRUE.to_formula() == "true" and FALSE.to_formula() == "false"
    care = exclusive_care(["a", "b", "c"])
    # under exclusivity, "a and not b" is just "a"; "no atom" needs every atom negated
    assert (a & ~b & ~c).to_formula(care=care) == "a"
    assert (~a & ~b & ~c).to_formula(care=care) == "!a & !b & !c"
    assert (~a & care).to_formula(care=care) == "!a"


def test_exclusive_care_is_at_most_one():
    care = exclusive_care(ATOMS)
    assert sorted(map(sorted, care.letters(ATOMS))) == sorted([[]] + [[a] for a in ATOMS])


def test_canonical_text_ignores_the_process_variable_order():
    """The same function built in a process that met the atoms in the other order."""
    code = (
        "from automata.guards import Guard as G\n"
        "y, x = G.atom('y_first'), G.atom('x_second')\n"
        "print((x & ~y).canonical(['x_second', 'y_first']))"
    )
    other = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    x, y = Guard.atom("x_second"), Guard.atom("y_first")
    assert other.stdout.strip() == (x & ~y).canonical(["x_second", "y_first"])
    assert (x & ~y).canonical(["x_second", "y_first"]) != (~x & y).canonical(
        ["x_second", "y_first"]
    )


def test_pickle_round_trip_is_hash_consed():
    a, b = Guard.atom("a"), Guard.atom("b")
    g = (a & ~b) | (~a & b)
    assert pickle.loads(pickle.dumps(g)) is g
    assert disjunction([a, b]) is a | b and conjunction([a, b]) is a & b


def test_guards_have_no_truth_value_and_are_immutable():
    with pytest.raises(TypeError):
        bool(Guard.atom("a"))
    with pytest.raises(AttributeError):
        Guard.atom("a")._node = 3
    with pytest.raises(TypeError):
        Guard()


# ----------------------------------------------------------------------------- many atoms


@pytest.mark.slow
def test_guards_over_fifteen_hundred_atoms_do_not_run_out_of_frames():
    """A BDD path has a variable per atom: the operations recurse 1 500 deep, past
    Python's default limit, and are retried on a deep stack (issue 14)."""
    names = [f"wide{i}" for i in range(1500)]
    atoms = [Guard.atom(n) for n in names]
    every = conjunction(atoms)
    some = disjunction(atoms)
    assert every.implies(some) and not some.implies(every)
    assert (~every | every).is_true
    assert (every ^ every).is_false
    assert every.evaluate(set(names)) and not every.evaluate(set(names[1:]))
    assert some.evaluate({names[-1]}) and not some.evaluate(set())
    assert every.support == frozenset(names)
    care = exclusive_care(names)
    assert care.evaluate({names[7]}) and not care.evaluate({names[7], names[8]})
    assert (some & care).count(names) == 1500  # exactly one atom true
    assert (~some).to_formula() == " & ".join(f"!{n}" for n in sorted(names))
    assert every.restrict({names[0]: True}).support == frozenset(names[1:])

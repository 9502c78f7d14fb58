"""Minimization against brute force: same language, no equivalent states, canonical numbering."""

from __future__ import annotations

import random

import pytest
from hypothesis import given, settings

from automata.dfa import DFA
from automata.minimize import minimize, minimize_with_origins, reachable_states
from tests.automata._random_dfas import all_traces, dfas

MAX_LEN = 5


def language(dfa: DFA) -> set[tuple]:
    return {t for t in all_traces(dfa.letters(), MAX_LEN) if dfa.accepts(list(t))}


def naive_equivalent_pairs(dfa: DFA) -> set[tuple[int, int]]:
    """Pairs of distinct states with the same residual language (traces up to n letters)."""
    n = dfa.num_states
    letters = dfa.letters()

    def accepts_from(q, trace):
        for x in trace:
            q = dfa.step(q, x)
        return q in dfa.accepting

    traces = [(), *list(all_traces(letters, n))]
    sig = {q: tuple(accepts_from(q, t) for t in traces) for q in range(n)}
    return {(p, q) for p in range(n) for q in range(p + 1, n) if sig[p] == sig[q]}


@pytest.mark.slow
@settings(max_examples=150, deadline=None)
@given(dfas(atoms=("a", "b"), max_states=5, any_initial=True))
def test_minimize_keeps_the_language_and_leaves_no_equivalent_states(dfa):
    small = minimize(dfa)
    assert language(small) == language(dfa)
    assert small.initial == 0
    # numbered breadth-first, except the trap, which goes last wherever it was found
    found = [q for q in reachable_states(small) if q not in small.traps]
    assert found == [q for q in range(small.num_states) if q not in small.traps]
    assert small.num_states == len(reachable_states(small))
    assert naive_equivalent_pairs(small) == set()
    assert small.num_states <= len(reachable_states(dfa))


@settings(max_examples=60, deadline=None)
@given(dfas(atoms=("a", "b"), max_states=5, any_initial=True))
def test_minimize_is_canonical_under_renumbering(dfa):
    rng = random.Random(dfa.num_states)
    perm = list(range(dfa.num_states))
    rng.shuffle(perm)
    renamed = DFA(
        dfa.atoms,
        dfa.exclusive,
        tuple(  # states renumbered, and each state's edges in another order
            tuple(rng.sample([(g, perm[t]) for g, t in dfa.edges[q]], len(dfa.edges[q])))
            for q in sorted(range(dfa.num_states), key=perm.__getitem__)
        ),
        frozenset(perm[q] for q in dfa.accepting),
        perm[dfa.initial],
    )
    assert minimize(renamed) == minimize(dfa)


def test_minimize_merges_the_known_redundant_copies():
    # "some a, then anything": states 1 and 2 are both accepting sinks
    table = [{"else": 0, frozenset({"a"}): 1}, {"else": 2}, {"else": 1}]
    dfa = DFA.from_table(table, [1, 2], ["a"])
    small = minimize(dfa)
    assert small.num_states == 2 and small.accepting == frozenset({1})


def test_symbolic_refinement_on_a_large_alphabet_agrees():
    # 14 atoms: too many to tabulate 2^14 letters per state alongside a big table is fine,
    # but 20 atoms forces the symbolic path; language: "p0 at step one" with redundant copies
    atoms = [f"p{i}" for i in range(20)]
    from automata.guards import TRUE, Guard

    p0 = Guard.atom("p0")
    edges = (((p0, 1), (~p0, 3)), ((TRUE, 2),), ((TRUE, 1),), ((TRUE, 3),))
    dfa = DFA(tuple(atoms), False, edges, frozenset({1, 2}))
    small = minimize(dfa)
    assert small.num_states == 3
    assert small.accepts([{"p0"}, {"p5"}]) and not small.accepts([{"p1"}])


def residual_classes(dfa: DFA, states: list[int]) -> list[list[int]]:
    """States grouped by their residual language, by brute force: two states of an
    n-state DFA with different languages differ on a trace of fewer than n letters."""
    letters = dfa.letters()
    traces = [(), *all_traces(letters, max(len(states) - 1, 0))]

    def accepts_from(q, trace):
        for x in trace:
            q = dfa.step(q, x)
        return q in dfa.accepting

    groups: dict[tuple, list[int]] = {}
    for q in states:
        groups.setdefault(tuple(accepts_from(q, t) for t in traces), []).append(q)
    return sorted(sorted(g) for g in groups.values())


@pytest.mark.slow
@settings(max_examples=150, deadline=None)
@given(dfas(atoms=("a", "b"), max_states=6, any_initial=True))
def test_refinement_finds_exactly_the_equivalence_classes(dfa):
    """Hopcroft's blocks are the residual-language classes (exclusive alphabets read
    their guards as letter masks, others as BDD nodes: both drawn here)."""
    states = reachable_states(dfa)
    small, origins = minimize_with_origins(dfa)
    classes = residual_classes(dfa, states)
    assert small.num_states == len(classes)
    # each result state stands for one class, its first state in breadth-first order
    order = {q: k for k, q in enumerate(states)}
    assert sorted(origins, key=order.__getitem__) == sorted(
        (min(c, key=order.__getitem__) for c in classes), key=order.__getitem__
    )
    assert language(small) == language(dfa)


@settings(max_examples=60, deadline=None)
@given(dfas(atoms=("a", "b"), max_states=6, any_initial=True))
def test_the_trap_is_numbered_last(dfa):
    small = minimize(dfa)
    if small.traps and small.num_states > 1 and small.initial not in small.traps:
        assert small.traps == frozenset({small.num_states - 1})


@settings(max_examples=30, deadline=None)
@given(dfas(atoms=("a", "b", "c"), exclusive=True, max_states=6, any_initial=True))
def test_letter_table_refinement_survives_hash_collisions(dfa):
    """With every row hashed alike, Moore's rounds fall back to grouping rows: the
    same blocks as Hopcroft's on guards."""
    import importlib

    import numpy as np

    from automata.guards import exclusive_letters_of, node_of, node_or

    module = importlib.import_module("automata.minimize")  # the package's name is the function
    states = reachable_states(dfa)
    guards = {g for q in states for g, _ in dfa.edges[q]}
    masks = exclusive_letters_of(guards, dfa.atoms)
    real = module._row_weights
    module._row_weights = lambda width: np.zeros(width, dtype=np.uint64)
    try:
        colliding = module.refine_letters(dfa, states, masks)
    finally:
        module._row_weights = real
    # Hopcroft on guards restricted to the letters of the alphabet
    care = dfa.care
    labels = {g: node_of(g & care) for g in guards}
    hopcroft = module.refine(dfa, states, labels, node_or)

    def partition(block):
        groups = {}
        for q, b in block.items():
            groups.setdefault(b, set()).add(q)
        return sorted(map(sorted, groups.values()))

    assert partition(colliding) == partition(hopcroft) == residual_classes(dfa, states)

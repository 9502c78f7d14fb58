"""The compiler's two explorations agree: the shared diagram (automata.transitions) and
the partitions it falls back to give the same minimal DFA, numbering included."""

from __future__ import annotations

import importlib
import warnings
from collections.abc import Callable

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import spec
from automata.dfa import DFA
from automata.transitions import DiagramFull
from spec import ast, progression
from spec.errors import StateLimitError
from tests.spec.strategies import ATOMS, formulas

compile_module = importlib.import_module("spec.compile")  # the module, not spec.compile


def _both(formula: ast.Formula, monkeypatch: pytest.MonkeyPatch) -> tuple[DFA, DFA]:
    """The DFA of ``formula`` over ``ATOMS`` by the shared diagram and by partitions."""
    explore = compile_module._explore_shared
    used: list[bool] = []

    def counted(*args: object, **kwargs: object) -> object:
        used.append(True)
        return explore(*args, **kwargs)

    with monkeypatch.context() as patch, warnings.catch_warnings():
        warnings.simplefilter("ignore")  # trivial formulas warn
        patch.setattr(compile_module, "_explore_shared", counted)
        shared = compile_module.compile_formula(formula, ATOMS)
        patch.setattr(compile_module, "_explore_shared", _full)
        partitions = compile_module.compile_formula(formula, ATOMS)
    assert used == [True]
    return shared, partitions


def _count_partitions(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    """A list that gets an entry each time the compiler explores by partitions."""
    calls: list[int] = []
    explore = compile_module._explore_partitions

    def counted(*args: object, **kwargs: object) -> object:
        calls.append(1)
        return explore(*args, **kwargs)

    monkeypatch.setattr(compile_module, "_explore_partitions", counted)
    return calls


def _full(*args: object, **kwargs: object) -> None:
    raise DiagramFull(0)


@settings(max_examples=150, deadline=None)
@given(formulas(max_leaves=8))
def test_the_shared_diagram_and_the_partitions_build_the_same_dfa(formula: ast.Formula) -> None:
    with pytest.MonkeyPatch.context() as monkeypatch:
        shared, partitions = _both(formula, monkeypatch)
    assert shared.edges == partitions.edges  # states, numbering and guards
    assert shared.accepting == partitions.accepting
    assert shared.traps == partitions.traps
    for q in range(shared.num_states):
        for letter in shared.letters():
            assert shared.step(q, letter) == partitions.step(q, letter)


def test_a_full_diagram_hands_over_to_the_partitions(monkeypatch: pytest.MonkeyPatch) -> None:
    text = " & ".join(f"F p{i}" for i in range(6))
    reference = spec.compile(text).dfa
    calls = _count_partitions(monkeypatch)
    monkeypatch.setattr(compile_module, "DIAGRAM_NODES", 20)  # 6·2^5 inner nodes needed
    monkeypatch.setattr(compile_module, "DIAGRAM_NODES_PER_STATE", 0)
    again = spec.compile(text).dfa
    assert calls == [1] and again == reference and again.num_states == 64


def test_past_the_state_limit_the_partitions_speak() -> None:
    # the shared exploration gives up; the partitions name the state with too many
    # successors, as before
    with pytest.raises(spec.SpecError, match="the initial state alone has more than 50 successors"):
        spec.compile("F a & F b & F c & F d & F e & F f", max_states=50)


def test_descriptions_are_written_on_first_use_and_name_the_first_state() -> None:
    dfa = spec.compile("F a & F b").dfa
    assert dfa.descriptions == ("F a & F b", "F b", "F a", "true")
    assert dfa.num_states == 4 and dfa.targets(0) == (0, 1, 2, 3)


@pytest.mark.parametrize("join", [" & ", " | "])
def test_a_run_of_literals_is_one_cube_not_a_copy_per_literal(
    monkeypatch: pytest.MonkeyPatch, join: str
) -> None:
    # a conjunction (disjunction) of 400 atoms in the order written: the last atom is at
    # the bottom of the state BDD and the top of the diagram. Literal by literal that
    # copied the diagram below at each step (80 000 nodes); as one cube, a few per atom.
    n = 400
    text = join.join(f"a{i}" for i in range(n))
    partitions = _count_partitions(monkeypatch)
    monkeypatch.setattr(compile_module, "DIAGRAM_NODES", 4 * n)
    monkeypatch.setattr(compile_module, "DIAGRAM_NODES_PER_STATE", 0)
    dfa = spec.compile(text).dfa
    assert partitions == [] and dfa.num_states == 3
    everything = frozenset(f"a{i}" for i in range(n))
    one_less = everything - {"a123"}
    assert dfa.accepts([everything]) and dfa.accepts([one_less]) == (join == " | ")
    assert dfa.accepts([frozenset({"a7"})]) == (join == " | ") and not dfa.accepts([set()])


def test_a_state_with_more_new_results_than_the_limit_hands_over_early(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # F p0 & … & F p15: the first step has 2^16 successors, more than max_states = 1000.
    # The diagram stops once the state being expanded has made 1000 results it had not
    # seen (each a successor, or a sub-conjunction's), and the partitions raise the
    # located error; without that budget it makes all 2^16 first (the node budget
    # raised out of the way).
    made: list[int] = []
    result_leaf = progression.Engine._result_leaf

    def counted(self: progression.Engine, res: int) -> int:
        made.append(res)
        return result_leaf(self, res)

    monkeypatch.setattr(progression.Engine, "_result_leaf", counted)
    text = " & ".join(f"F p{i}" for i in range(16))
    with pytest.raises(StateLimitError, match="initial state alone has more than 1000"):
        spec.compile(text, max_states=1_000)
    assert len(set(made)) <= 1_001
    made.clear()
    monkeypatch.setattr(progression.Engine, "expanding", lambda self, results: None)
    monkeypatch.setattr(compile_module, "DIAGRAM_NODES", 1 << 30)
    with pytest.raises(StateLimitError):
        spec.compile(text, max_states=1_000)
    assert len(set(made)) >= (1 << 16) - 1  # all but "true", which needs no new leaf


@settings(max_examples=80, deadline=None)
@given(formula=formulas(max_leaves=8), nodes=st.integers(1, 40))
def test_a_handover_part_way_through_gives_the_same_dfa(formula: ast.Formula, nodes: int) -> None:
    # the diagram full after a few states: the partitions start again from scratch
    reference = _quiet(compile_module.compile_formula, formula, ATOMS)
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(compile_module, "DIAGRAM_NODES", nodes)
        patch.setattr(compile_module, "DIAGRAM_NODES_PER_STATE", 0)
        again = _quiet(compile_module.compile_formula, formula, ATOMS)
    assert again.edges == reference.edges and again.accepting == reference.accepting
    assert again.traps == reference.traps


def _quiet(fn: Callable[..., DFA], *args: object) -> DFA:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # trivial formulas warn
        return fn(*args)


def test_the_state_limit_counts_the_states_explored_on_the_diagram(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # F p1 & … & F p4 explores its 16 states (all minimal) on the diagram at a limit of
    # 16, and at 15 the partitions say the limit is passed
    partitions = _count_partitions(monkeypatch)
    text = " & ".join(f"F p{i}" for i in range(1, 5))
    assert spec.compile(text, max_states=16).dfa.num_states == 16 and partitions == []
    with pytest.raises(StateLimitError, match="more than 15 states"):
        spec.compile(text, max_states=15)
    assert partitions == [1]


@pytest.mark.parametrize("n", [6, 8])
def test_a_g_moves_down_its_chain_so_its_conjunctions_are_states(n: int) -> None:
    # G p1 & F p2 & … & F pn: every state keeps G p1. With the G moved down the chain
    # the diagram is F p2 & … & F pn's with a p1 test above each of its 2^(n-1) leaves
    # and the n - 1 F-only roots (no more); joined at the top instead, the F-only
    # conjunctions of every tail are built as well (about twice the nodes)
    sizes: list[int] = []
    forget = progression.Engine.forget_progression

    def recorded(self: progression.Engine) -> None:
        if self.shared is not None:
            sizes.append(len(self.shared))
        forget(self)

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(progression.Engine, "forget_progression", recorded)
        spec.compile(" & ".join(["G p1", *(f"F p{i}" for i in range(2, n + 1))]))
        spec.compile(" & ".join(f"F p{i}" for i in range(2, n + 1)))
    with_g, alone = sizes
    assert with_g <= alone + 2 ** (n - 1) + n


def test_progress_counts_on_once_after_a_handover(monkeypatch: pytest.MonkeyPatch) -> None:
    # X^1999 a: 2 002 states in a chain, each a new result (a state BDD node of its own):
    # the diagram's budget is spent after about 1 500 of them, and the partitions
    # explore from the start; the reports go on from where they were
    reports: list[tuple[int, int]] = []
    monkeypatch.setattr(compile_module, "DIAGRAM_NODES", 1_500)
    monkeypatch.setattr(compile_module, "DIAGRAM_NODES_PER_STATE", 0)
    partitions = _count_partitions(monkeypatch)
    text = "X " * 1_999 + "a"
    task = compile_module.compile(text, progress=lambda *r: reports.append(r[1:]))
    assert task.dfa.num_states == 2_002 and partitions == [1]
    assert [explored for explored, _ in reports] == [1_000, 2_000]

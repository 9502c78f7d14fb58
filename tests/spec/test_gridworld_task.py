"""The seed's grid-world tasks: exactly Table 3's 5 states, and 4 for the incomplete one."""

from __future__ import annotations

from pathlib import Path

import pytest

import spec
from automata.errors import LabelError

TASK_FILE = Path(__file__).resolve().parents[2] / "examples" / "tasks" / "temporal_gridworld.task"
LETTERS = (None, "O1", "O2", "O3", "OB")


@pytest.fixture(scope="module")
def tasks():
    return spec.load(TASK_FILE)


def table(dfa, q):
    return {letter: dfa.step(q, letter) for letter in LETTERS}


def test_the_file_declares_exclusive_atoms(tasks):
    assert {"complete", "incomplete"} <= set(tasks)
    for task in tasks.values():
        assert task.atoms == ("O1", "O2", "O3", "OB")
        assert task.exclusive and task.dfa.exclusive


def test_complete_task_has_table_3s_five_states(tasks):
    dfa = tasks["complete"].dfa
    assert dfa.num_states == 5
    q0 = dfa.initial
    q1 = dfa.step(q0, "O1")
    q2 = dfa.step(q1, "O2")
    q3 = dfa.step(q2, "O3")
    qf = dfa.step(q0, "OB")
    assert len({q0, q1, q2, q3, qf}) == 5
    assert dfa.accepting == {q3}
    assert dfa.traps == {qf}
    # q0: none of O1, O2, O3, OB reached. O2 or O3 before O1 is failure.
    assert table(dfa, q0) == {None: q0, "O1": q1, "O2": qf, "O3": qf, "OB": qf}
    # q1: O1 reached, O2 and O3 never. O3 before O2 is failure; O1 again changes nothing.
    assert table(dfa, q1) == {None: q1, "O1": q1, "O2": q2, "O3": qf, "OB": qf}
    # q2: O1 then O2 reached, O3 never.
    assert table(dfa, q2) == {None: q2, "O1": q2, "O2": q2, "O3": q3, "OB": qf}
    # q3 winning and qf failure are absorbing.
    assert table(dfa, q3) == dict.fromkeys(LETTERS, q3)
    assert table(dfa, qf) == dict.fromkeys(LETTERS, qf)


def test_incomplete_task_has_four_states_and_never_fails(tasks):
    dfa = tasks["incomplete"].dfa
    assert dfa.num_states == 4
    q0 = dfa.initial
    q1 = dfa.step(q0, "O1")
    q2 = dfa.step(q1, "O2")
    q3 = dfa.step(q2, "O3")
    assert len({q0, q1, q2, q3}) == 4
    assert dfa.accepting == {q3}
    assert dfa.traps == frozenset()
    # OB "does not transition"; nor do out-of-turn objects.
    assert table(dfa, q0) == {None: q0, "O1": q1, "O2": q0, "O3": q0, "OB": q0}
    assert table(dfa, q1) == {None: q1, "O1": q1, "O2": q2, "O3": q1, "OB": q1}
    assert table(dfa, q2) == {None: q2, "O1": q2, "O2": q2, "O3": q3, "OB": q2}
    assert table(dfa, q3) == dict.fromkeys(LETTERS, q3)


def test_lenient_reading_ignores_early_objects(tasks):
    dfa = tasks["complete_lenient"].dfa
    assert dfa.num_states == 5
    q0 = dfa.initial
    assert dfa.step(q0, "O2") == q0 and dfa.step(q0, "O3") == q0
    assert dfa.step(q0, "OB") in dfa.traps


def test_traces_of_the_seed(tasks):
    complete = tasks["complete"]
    assert complete.dfa.accepts([None, "O1", None, "O2", "O1", "O3"])
    assert complete.dfa.accepts(["O1", "O2", "O3", "OB"])  # won before OB
    assert not complete.dfa.accepts(["O1", "OB", "O2", "O3"])
    assert not complete.dfa.accepts(["O2", "O1", "O2", "O3"])
    assert tasks["incomplete"].dfa.accepts(["O2", "O1", "OB", "O2", "O3"])


def test_two_atoms_in_one_label_is_a_label_error(tasks):
    with pytest.raises(LabelError, match="exclusive"):
        tasks["complete"].dfa.accepts([{"O1", "O2"}])


def test_labeling_map_of_the_file(tasks):
    task = tasks["complete"]
    assert task.letter(["DB"]) == frozenset()  # 'ignore DB'
    assert task.letter("O1") == frozenset({"O1"})
    assert task.step(0, ["O1"]) == task.dfa.step(0, "O1")
    with pytest.raises(LabelError, match="neither an atom"):
        task.letter(["lava"])


def test_states_are_described_by_their_residual_formulas(tasks):
    dfa = tasks["complete"].dfa
    q1 = dfa.step(0, "O1")
    q2 = dfa.step(q1, "O2")
    text = dict(
        zip(
            ("q0", "q1", "q2", "q3", "qf"),
            (dfa.descriptions[q] for q in (0, q1, q2, dfa.step(q2, "O3"), dfa.step(0, "OB"))),
            strict=True,
        )
    )
    assert text == {
        "q0": "(!O2 & !O3 & !OB) U (O1 & ((!O3 & !OB) U (O2 & (!OB U O3))))",
        "q1": "(!O3 & !OB) U (O2 & (!OB U O3))",  # O2 before O3, never OB
        "q2": "!OB U O3",
        "q3": "true",
        "qf": "false",
    }
    assert tasks["incomplete"].dfa.descriptions == (
        "F (O1 & F (O2 & F O3))",
        "F (O2 & F O3)",
        "F O3",
        "true",
    )

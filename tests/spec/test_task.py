"""Task files with several tasks, label bindings and the labeling policy."""

from __future__ import annotations

import pytest

import spec
from automata.errors import LabelError
from spec import Task


def test_several_tasks_share_definitions_and_bindings():
    tasks = spec.loads(
        """
        atoms goal, lava, key
        let safe = G !lava
        task reach = F goal & safe
        task keyed = F(key & F goal) & safe
        label "hot lava", magma -> lava
        label door -> key
        ignore grass
        """
    )
    assert list(tasks) == ["reach", "keyed"]
    reach, keyed = tasks["reach"], tasks["keyed"]
    assert isinstance(reach, Task)
    assert reach.source == "F goal & safe"
    assert reach.atoms == ("goal", "lava", "key")
    assert reach.dfa.num_states == 3 and keyed.dfa.num_states == 4
    assert reach.labeling == {
        "hot lava": {"lava"},
        "magma": {"lava"},
        "door": {"key"},
        "grass": frozenset(),
    }
    assert reach.letter(["magma", "goal"]) == {"lava", "goal"}
    assert reach.letter(["grass"]) == frozenset()
    assert reach.letter(None) == frozenset()
    q = reach.step(0, ["goal"])
    assert q in reach.accepting
    assert reach.step(0, ["hot lava"]) in reach.traps
    with pytest.raises(LabelError):
        reach.letter(["water"])
    with pytest.raises(AttributeError):  # frozen
        reach.name = "other"  # type: ignore[misc]


def test_ignore_star_ignores_unknown_labels():
    (task,) = spec.loads("task t = F a\nignore *").values()
    assert task.letter(["a", "anything"]) == {"a"}


def test_exclusive_labels_may_not_make_two_atoms_true():
    (task,) = spec.loads("exclusive atoms a b\nlabel both_a -> a\ntask t = F a").values()
    assert task.letter("both_a") == {"a"}
    with pytest.raises(LabelError, match="exclusive"):
        task.letter(["both_a", "b"])


def test_compile_returns_a_task_with_properties():
    task = spec.compile("F(a & X b)")
    assert task.name == "task" and task.source == "F(a & X b)"
    assert task.accepting == task.dfa.accepting
    assert task.traps == task.dfa.traps
    assert task.letter(["a"]) == {"a"}


def test_state_limit_in_a_file_names_the_task():
    text = "task wide = " + " & ".join(f"F p{i}" for i in range(8))
    with pytest.raises(spec.SpecError, match="task 'wide'"):
        spec.loads(text, max_states=50)

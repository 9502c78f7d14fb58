"""gridworld_tasks: the task file's tasks, or an error — never a silent stand-in."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

import spec
from gridworld import tasks as gridworld_tasks_module
from gridworld.tasks import TASK_NAMES, gridworld_tasks


def test_the_experiments_get_the_compiled_tasks_of_the_file() -> None:
    tasks = gridworld_tasks()
    assert tuple(tasks) == TASK_NAMES
    assert all(isinstance(task, spec.Task) for task in tasks.values())
    assert tasks["complete"].dfa.num_states == 5
    assert tasks["incomplete"].dfa.num_states == 4


def test_a_missing_task_file_is_an_error(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setattr(gridworld_tasks_module, "TASK_FILE", tmp_path / "gone.task")
    with pytest.raises(FileNotFoundError, match=r"gone\.task"):
        gridworld_tasks()


def test_a_task_file_that_does_not_compile_is_an_error(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    path = tmp_path / "bad.task"
    path.write_text("atoms O1 O2 O3 OB\ntask complete = F (O1 &\n", encoding="utf-8")
    monkeypatch.setattr(gridworld_tasks_module, "TASK_FILE", path)
    with pytest.raises(spec.SpecError, match=r"bad\.task"):
        gridworld_tasks()


def test_a_task_file_without_both_tasks_is_an_error(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    path = tmp_path / "half.task"
    path.write_text("atoms O1 O2 O3 OB\ntask complete = F O1\n", encoding="utf-8")
    monkeypatch.setattr(gridworld_tasks_module, "TASK_FILE", path)
    with pytest.raises(KeyError, match="incomplete"):
        gridworld_tasks()


def test_a_spec_that_does_not_import_is_an_error(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "spec", None)  # `import spec` raises ImportError
    with pytest.raises(ImportError):
        gridworld_tasks()

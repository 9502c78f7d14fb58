"""The CLI shows the task language's warnings (ambiguous forms, trivial tasks) on stderr."""

from __future__ import annotations

from pathlib import Path

from click.testing import CliRunner

from todirl.cli import main


def _run(*args: object):
    return CliRunner().invoke(main, [str(a) for a in args], catch_exceptions=False)


def test_compile_prints_each_warning_with_its_caret_and_still_answers(tmp_path: Path) -> None:
    path = tmp_path / "pasted.task"
    path.write_text("atoms a b c\ntask t = a -> b <-> c\n", encoding="utf-8")
    result = _run("compile", path)
    assert result.exit_code == 0
    lines = result.stderr.splitlines()
    assert lines[0].startswith(f"Warning: {path}, line 2, column 17: an unparenthesised chain")
    assert lines[1:3] == ["    task t = a -> b <-> c", " " * 20 + "^"]
    assert "states    3" in result.stdout  # the answer is printed as usual


def test_a_trivial_task_is_named_in_any_syntax(tmp_path: Path) -> None:
    path = tmp_path / "never.task"
    path.write_text("syntax spot\natoms a\ntask never = a & !a\n", encoding="utf-8")
    result = _run("check", path, "--trace", "a")
    assert "Warning: " in result.stderr
    assert "task 'never' is unsatisfiable" in result.stderr
    assert result.exit_code == 1  # rejected, as the task says


def test_clean_files_print_no_warning(tmp_path: Path) -> None:
    path = tmp_path / "fine.task"
    path.write_text("atoms a b c\ntask t = (a -> b) <-> c\n", encoding="utf-8")
    result = _run("compile", path)
    assert result.exit_code == 0
    assert "Warning" not in result.stderr

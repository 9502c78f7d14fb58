"""A task with quoted atoms ("door open") saved as a DFA file and used from the command
line: the files keep the names, and traces naming them are read against either file."""

from __future__ import annotations

from click.testing import CliRunner

from todirl.cli import main


def _run(*args: object) -> tuple[int, str]:
    result = CliRunner().invoke(main, [str(a) for a in args], catch_exceptions=False)
    return result.exit_code, result.output


def test_quoted_atoms_survive_json_and_hoa_files(tmp_path) -> None:
    task = tmp_path / "q.task"
    task.write_text('task t = F "door open" & G !"x & y"\n', encoding="utf-8")
    for suffix in ("json", "hoa"):
        assert _run("compile", task, "-o", tmp_path / f"q.{suffix}")[0] == 0
    assert _run("equiv", tmp_path / "q.json", tmp_path / "q.hoa")[0] == 0
    assert _run("equiv", task, tmp_path / "q.hoa")[0] == 0
    for suffix in ("json", "hoa"):
        path = tmp_path / f"q.{suffix}"
        assert _run("check", path, "--trace", '{}; "door open"')[0] == 0
        code, output = _run("check", path, "--trace", '"x & y"; "door open"')
        assert code == 1 and "trap" in output

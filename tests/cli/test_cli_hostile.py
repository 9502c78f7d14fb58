"""Hostile input to the command line: exit code 2 and one line ``Error: ...``, never a
traceback; a reader that goes away ends the output quietly (issue 14)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

import spec
from automata import formats
from spec.limits import MAX_NESTING
from todirl.cli import main

_PYTHON_TODIRL = (sys.executable, "-c", "from todirl.cli import main; main()")
HOSTILE = {
    "deep.task": "atoms a\ntask t = " + "X " * (MAX_NESTING + 5) + "a\n",
    "parens.task": "atoms a\ntask t = " + "(" * 49_990 + "a" + ")" * 49_990 + "\n",
    "long_or.task": "atoms a\ntask t = " + " | ".join(["a"] * (MAX_NESTING + 10)) + "\n",
    "nested.json": "[" * 100_000 + "]" * 100_000,
}


def _dfa_files(tmp_path: Path) -> dict[str, Path]:
    dfa = spec.compile("F a & G !b").dfa
    text, hoa = formats.to_json(dfa), formats.to_hoa(dfa)
    bad = {
        **HOSTILE,
        "digits.json": text.replace('"initial": 0', '"initial": ' + "9" * 5_000),
        "guard.json": text.replace('"guard": "', '"guard": "' + "(" * 3_000, 1),
        "states.hoa": hoa.replace("States: 3", "States: 100000000"),
        "start.hoa": hoa.replace("States: 3\n", "").replace("Start: 0", "Start: 1000000000"),
        "label.hoa": hoa.replace("[", "[" + "!" * 5_000, 1),
        "digits.hoa": hoa.replace("Start: 0", "Start: " + "9" * 5_000),
    }
    paths = {}
    for name, body in bad.items():
        paths[name] = tmp_path / name
        paths[name].write_text(body)
    return paths


def _run(*args: object) -> tuple[int, str]:
    result = CliRunner().invoke(main, [str(a) for a in args], catch_exceptions=True)
    assert result.exception is None or isinstance(result.exception, SystemExit), (
        f"{args}: {result.exception!r}"
    )
    return result.exit_code, result.stderr


def _one_line_error(code: int, err: str) -> str:
    lines = [line for line in err.splitlines() if line.strip()]
    assert code == 2, err
    assert lines and lines[0].startswith("Error: "), err
    assert "Traceback" not in err
    # the message is one line; a located error may add its source line and caret
    assert len(lines) <= 3 and all(len(line) < 400 for line in lines), err
    return lines[0]


@pytest.mark.slow
@pytest.mark.parametrize(
    "name",
    [
        "deep.task",
        "long_or.task",
        "nested.json",
        "digits.json",
        "guard.json",
        "states.hoa",
        "start.hoa",
        "label.hoa",
        "digits.hoa",
    ],
)
def test_bad_files_in_compile_check_and_equiv(tmp_path, name):
    path = _dfa_files(tmp_path)[name]
    good = tmp_path / "good.task"
    good.write_text("atoms a b\ntask t = F a & G !b\n")
    for args in (
        ("compile", path),
        ("check", path, "--trace", "a"),
        ("equiv", path, good),
        ("equiv", good, path),
    ):
        _one_line_error(*_run(*args))


@pytest.mark.slow
def test_a_parenthesised_formula_within_the_limits_compiles(tmp_path):
    path = tmp_path / "ok.task"
    path.write_text(HOSTILE["parens.task"])
    code, _ = _run("check", path, "--trace", "a")
    assert code == 0


def test_devices_fifos_and_folders_are_refused(tmp_path):
    fifo = tmp_path / "pipe.task"
    os.mkfifo(fifo)
    for target, words in ((fifo, "a FIFO"), ("/dev/zero", "a device")):
        line = _one_line_error(*_run("compile", target))
        assert words in line


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (("--out", "{plain}/sub"), "cannot make the folder"),
        (("--out", "{plain}"), "a file of that name exists"),
        (("--out", "/proc/x"), "cannot make the folder"),
        (("--seed", "-1"), "--seed must be"),
        (("--seed", str(2**70)), "--seed must be"),
    ],
)
def test_demo_options_are_checked_before_the_run(tmp_path, args, words):
    plain = tmp_path / "plainfile"
    plain.write_text("")
    line = _one_line_error(*_run("demo", *(a.format(plain=plain) for a in args)))
    assert words in line


def test_a_closed_pipe_ends_the_output_quietly(tmp_path):
    task = tmp_path / "big.task"
    task.write_text("atoms a\ntask t = {a{1000}}\n")  # 3 MB of descriptions
    read, write = os.pipe()
    os.close(read)  # the reader (head) has gone before we write
    try:
        done = subprocess.run(
            [*_PYTHON_TODIRL, "compile", str(task), "--descriptions"],
            stdout=write,
            stderr=subprocess.PIPE,
            text=True,
            timeout=120,
        )
    finally:
        os.close(write)
    assert done.stderr == ""
    assert done.returncode == 128 + 13  # as a tool killed by SIGPIPE

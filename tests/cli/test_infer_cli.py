"""``todirl infer``: ranked clauses with their evidence, and ``--write new|append``."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner, Result

import spec
from automata.mdp import FiniteMDP
from automata.ops import equivalent_on
from tests.irl.test_infer import LABELS, expert, grid
from todirl.cli import main

TEXT = "exclusive atoms goal bad rare\nlet target = goal\ntask given = F target\n"


@pytest.fixture(scope="module")
def files(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("infer")
    mdp = grid(LABELS)
    truth = spec.compile("F goal & G !bad", atoms=("goal", "bad", "rare"), exclusive=True)
    paths = {"mdp": folder / "grid.npz", "demos": folder / "demos.npz"}
    mdp.save(paths["mdp"])
    expert(mdp, truth, 20).save(paths["demos"])
    other = FiniteMDP.from_dense(np.ones((2, 1, 2)) / 2, [1, 0], [None, "goal"], gamma=0.9)
    paths["other"] = folder / "other.npz"
    other.save(paths["other"])
    return paths


def run(task_file: Path, files: dict[str, Path], *extra: str, mdp: str = "mdp") -> Result:
    args = ["infer", str(task_file), "--task", "given", "--mdp", str(files[mdp])]
    args += ["--demos", str(files["demos"]), "--max-clauses", "1", *extra]
    return CliRunner().invoke(main, args)


@pytest.mark.slow
def test_prints_the_ranked_clauses_and_writes_a_new_file(
    tmp_path: Path, files: dict[str, Path]
) -> None:
    task_file = tmp_path / "grid.task"
    task_file.write_text(TEXT)
    result = run(task_file, files, "--write", "new")
    assert result.exit_code == 0, result.output
    lines = result.output.splitlines()
    header = next(i for i, line in enumerate(lines) if line.lstrip().startswith("#"))
    assert lines[header + 1].split()[0] == "1" and lines[header + 1].endswith("G !bad")
    assert "0/20" in lines[header + 1]
    assert task_file.read_text() == TEXT  # the user's file is untouched
    new = tmp_path / "grid.inferred.task"
    assert f"wrote task given_inferred to {new}" in result.output
    written = new.read_text()
    assert written.startswith(TEXT) and "task given_inferred = (F target) & G !bad" in written
    tasks = spec.load(new)
    truth = spec.loads("exclusive atoms goal bad rare\ntask t = F goal & G !bad")["t"]
    assert equivalent_on(grid(LABELS), tasks["given_inferred"], truth) is None
    again = run(task_file, files, "--write", "new")  # never over an existing file
    assert again.exit_code == 2 and "exists" in again.output


@pytest.mark.slow
def test_append_keeps_the_users_text_and_refuses_a_second_time(
    tmp_path: Path, files: dict[str, Path]
) -> None:
    task_file = tmp_path / "grid.task"
    task_file.write_text(TEXT.rstrip("\n"))  # no newline at the end of the file
    result = run(task_file, files, "--write", "append", "--top", "1")
    assert result.exit_code == 0, result.output
    rows = [line for line in result.output.splitlines() if "/20 " in line]  # table rows
    assert [row.split()[0] for row in rows] == ["1"]
    text = task_file.read_text()
    assert text.startswith(TEXT.rstrip("\n") + "\n") and set(spec.load(task_file)) == {
        "given",
        "given_inferred",
    }
    again = run(task_file, files, "--write", "append")
    assert again.exit_code == 2 and "already has a task 'given_inferred'" in again.output


@pytest.mark.parametrize(
    ("extra", "mdp", "message"),
    [
        ((), "other", "out of range [0, 2) of this MDP"),
        (("--template", "G ($a -> F $z)"), "mdp", "unknown placeholder $z"),
        (("--out", "x.task"), "mdp", "--out names the file of --write new"),
    ],
    ids=["other-mdp", "template", "out-without-new"],
)
def test_bad_input_exits_2_with_the_reason(
    tmp_path: Path, files: dict[str, Path], extra: tuple[str, ...], mdp: str, message: str
) -> None:
    task_file = tmp_path / "grid.task"
    task_file.write_text(TEXT)
    result = run(task_file, files, *extra, mdp=mdp)
    assert result.exit_code == 2 and message in result.output, result.output


def test_an_unknown_task_is_named(tmp_path: Path, files: dict[str, Path]) -> None:
    task_file = tmp_path / "grid.task"
    task_file.write_text(TEXT)
    args = ["infer", str(task_file), "-t", "nope", "--mdp", str(files["mdp"])]
    result = CliRunner().invoke(main, [*args, "--demos", str(files["demos"])])
    assert result.exit_code == 2 and "has no task 'nope'; it has given" in result.output

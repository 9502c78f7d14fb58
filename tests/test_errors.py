"""One error root: every error class of the project is a ``todirl.Error``, keeps its
builtin base, and reaches the command line as one line with exit code 2."""

from __future__ import annotations

import ast
import importlib
from pathlib import Path

import click
import pytest
from click.testing import CliRunner

import todirl
from automata.errors import FormatError, SpecError, TodirlError
from todirl.cli import main

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("spec", "automata", "irl", "gridworld", "transfer", "todirl")
# Not todirl errors, on purpose: the guard parser's ExprError never leaves the readers
# (they turn it into a located FormatError); UserError is click's own exception;
# StopRecording is how a policy ends a recording, not a mistake; TooManySuccessors
# is how the progression engine stops a state's expansion early (spec.compile turns
# it into the located StateLimitError); DiagramFull is how the shared transition
# diagram hands a compilation over to the partitions (never reaches a user); and
# private classes (spec.parse._NoPositions) are signals caught inside their module.
NOT_ROOTED = {
    ("automata._boolexpr", "ExprError"),
    ("todirl.commands", "UserError"),
    ("irl.recording", "StopRecording"),  # a signal that ends a recording, as StopIteration
    ("spec.progression", "TooManySuccessors"),  # a signal: compile raises StateLimitError
    ("automata.transitions", "DiagramFull"),  # a signal: compile explores by partitions
}


def _error_classes() -> list[tuple[str, str]]:
    """(module, class) of every class defined in the packages whose bases name an
    Error or Exception, found in the source (so a new one cannot be missed)."""
    found = []
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            module = ".".join(path.relative_to(ROOT).with_suffix("").parts)
            module = module.removesuffix(".__init__")
            for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
                if isinstance(node, ast.ClassDef) and any(
                    ast.unparse(b).endswith(("Error", "Exception")) for b in node.bases
                ):
                    found.append((module, node.name))
    return found


ERRORS = [e for e in _error_classes() if e not in NOT_ROOTED and not e[1].startswith("_")]


def test_the_source_scan_finds_the_known_families() -> None:
    names = {name for _, name in ERRORS}
    assert {"SpecError", "FormatError", "AutomatonError", "MDPError", "LayoutError"} <= names
    assert "GridLayoutError" in names
    assert {"CheckpointError", "DemonstrationsError", "RenderError", "TaskSyntaxError"} <= names
    assert set(NOT_ROOTED) <= set(_error_classes())


@pytest.mark.parametrize(("module", "name"), ERRORS, ids=[f"{m}.{n}" for m, n in ERRORS])
def test_every_project_error_is_a_todirl_error(module: str, name: str) -> None:
    cls = getattr(importlib.import_module(module), name)
    assert issubclass(cls, TodirlError)
    if cls is not TodirlError:  # each keeps its builtin base: `except ValueError` still works
        assert issubclass(cls, ValueError) or issubclass(cls, RuntimeError)


def test_todirl_error_is_the_root_and_input_errors_are_located() -> None:
    assert todirl.Error is TodirlError
    assert not issubclass(TodirlError, ValueError)  # the root claims no builtin meaning
    err = FormatError("bad label", file="a.hoa", line=3, column=7, source_line="[0 &] 1")
    assert isinstance(err, SpecError) and isinstance(err, todirl.Error)
    assert (err.file, err.line, err.column) == ("a.hoa", 3, 7)
    assert str(err).splitlines()[0] == "a.hoa, line 3, column 7: bad label"


def _instance(module: str, name: str) -> TodirlError:
    cls = getattr(importlib.import_module(module), name)
    if name == "DotNotFoundError":
        return cls(f"{name} happened", Path("x.dot"))
    return cls(f"{name} happened")


@pytest.mark.parametrize(("module", "name"), ERRORS, ids=[f"{m}.{n}" for m, n in ERRORS])
def test_the_command_line_prints_each_as_one_line_and_exits_2(module: str, name: str) -> None:
    error = _instance(module, name)

    @click.command("raise-it")
    def raise_it() -> None:
        raise error

    main.add_command(raise_it)
    try:
        result = CliRunner().invoke(main, ["raise-it"])
    finally:
        main.commands.pop("raise-it")
    assert result.exit_code == 2, result.output
    assert result.output == f"Error: {name} happened\n"
